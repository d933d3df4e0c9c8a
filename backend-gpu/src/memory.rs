//! This backend's entry in the facade's registry and its memory estimate,
//! beside the buffers it allocates (`buffers.rs`, `stages/*.rs`).

use crate::context::NAME;
use crate::stages::grid::{dense_cap, BOX_WORDS, SCAN_BLOCK};
use crate::GpuBackend;
use particula_core::memory::{Counts, MULTI_CELLS};
use particula_core::{BackendInfo, GridStrategy, Order, Plan};

/// This backend's entry in the facade's registry (`particula::backends()`):
/// its name, capabilities, memory estimate and constructor.
pub const INFO: BackendInfo = BackendInfo {
    name: NAME,
    summary: "the pipeline in WGSL compute shaders on wgpu (f32)",
    capabilities: GpuBackend::supported,
    memory,
    new: BackendInfo::boxed::<GpuBackend>,
    describe: || match crate::adapter() {
        Ok(a) => format!(
            "adapter {} ({}, {}, driver {})",
            a.name, a.backend, a.device_type, a.driver
        ),
        Err(e) => format!("no usable adapter: {e}"),
    },
};

/// Device bytes the GPU backend allocates at creation for `plan` (f32,
/// vectors padded to 16 B): two position buffers and the displacements,
/// 8 B of attributes per particle, the grid of the strategy, bars 16 B
/// (+ adjacency 4 B per end and per particle for Jacobi; SortedCells' key
/// tables cover the larger of the hash table and a dense cell box of
/// 4·N + 64 cells), anchors 16 B + a
/// row, guides 64 B + a row, polyline points 16 B, colliders 48 B, 64 B of
/// parameters; for the order and grid it resolves the plan to.
pub fn memory(plan: &Plan) -> u64 {
    let (order, grid) = GpuBackend::supported().settings(plan);
    let c = Counts::of(plan.scene());
    let (n, m) = (c.n, c.table);
    let jacobi = order != Order::GaussSeidel;
    let coloured = order == Order::Coloured;
    let grid = match grid {
        _ if !c.contacts => 0,
        GridStrategy::LinkedCells => 4 * m + 16 * n,
        GridStrategy::SortedCells => {
            // Keys for the larger of the hash table and a dense box
            // (stages/grid.rs `buffers`).
            let t = m.max(dense_cap(n as usize) as u64);
            4 * (2 * t + t.div_ceil(SCAN_BLOCK as u64) + BOX_WORDS) + 48 * n
        }
        GridStrategy::MultiCell | GridStrategy::Auto => 4 * m + n * (MULTI_CELLS * 16 + 32),
    };
    64 + n * (3 * 16 + 8)
        + grid
        + c.bars * 16
        + if jacobi && !coloured {
            4 * (n + 1 + 2 * c.bars)
        } else {
            0
        }
        + c.anchors * 20
        + c.guides * 68
        + c.points * 16
        + c.colliders * 48
}
