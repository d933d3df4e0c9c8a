//! Kinds of hardware, and the grid strategy `Auto` resolves to on each:
//! a fact of measurement, below the advice rules and the memory estimate
//! that both read it.

use crate::options::GridStrategy;

/// Kinds of hardware a grid strategy is chosen for
/// ([`crate::advice::auto_grid`]): not backends, which say their own
/// choice in [`crate::Capabilities::auto_grid`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Hardware {
    /// CPU cores (the serial, rayon and MPI backends).
    Cpu,
    /// A GPU (the wgpu backend).
    Gpu,
}

/// The grid strategy [`GridStrategy::Auto`] resolves to on a kind of
/// hardware (each backend names its own in [`crate::Capabilities::auto_grid`]): the one measured fastest there (TRADE.md, "Grid strategies").
/// On the CPU backends `SortedCells` (shallow pile, 10⁴ spheres, 4 × 2:
/// sorted 2 630 ms per simulated second against linked 9 010 and multi-cell
/// 17 100; the demo on rayon: contacts 10.5 ms/step against 87 with linked
/// cells). Remeasured with the lane pass (benches/examples/reference_step.rs,
/// `REF_STRATEGIES=1`, rayon on 2 threads of a shared 2-core AMD EPYC):
/// linked cells 3.7× and multi-cell 8.7× the sorted cells' ms/step on the
/// demo, 15× and 31× on the granular box of 10⁴ — neither within 1.5×, so
/// `Auto` never picks them on the CPU backends. On the GPU backend `LinkedCells`, the fastest of the three in the
/// only GPU measurement so far (a software device, Mesa lavapipe, granular
/// box 10⁴: 551 ms/step against 730 sorted and 1 260 multi-cell;
/// ARCHITECTURE.md) — to be remeasured on a hardware GPU with
/// `backend-gpu/bench-on-gpu.sh`.
pub fn auto_grid(kind: Hardware) -> GridStrategy {
    match kind {
        Hardware::Cpu => GridStrategy::SortedCells,
        Hardware::Gpu => GridStrategy::LinkedCells,
    }
}
