//! # particula-rayon
//!
//! particula's pipeline (docs/MODEL.md §2–§6, after chapter 3 of
//! Venetillo 2007) on all cores with [rayon]: the same results, bit for
//! bit, as the serial reference backend (`particula-cpu`) run with
//! `Order::Jacobi` or `Order::Coloured`.
//!
//! * **Integration, colliders, anchors and guides** run per particle in
//!   parallel, with the shared math of `particula_core::math` /
//!   `particula_core::state`.
//! * **Grid** (only when the plan has particle–particle contacts): core's
//!   one implementation (`particula_core::cells`), the same for both CPU
//!   backends; with `SortedCells` the state is permuted into cell order and
//!   the per-particle passes of the build (cells, keys, permutations) run
//!   in parallel; the counting sort is serial.
//! * **Jacobi contacts** are core's per-particle gather
//!   (`particula_core::contact::ContactPass`, docs/MODEL.md §4.2) over
//!   chunks of particles in parallel: each chunk reads the previous
//!   iterate and writes only its own particles' corrections, then every
//!   particle applies its own. With averaging, the counts c_i are a
//!   parallel pass of their own (shared divisor ω / max(c_a, c_b),
//!   §4.3). With `SortedCells`, the per-substep candidate list is built in
//!   parallel too. No per-contact records, no atomics, no sorting.
//! * **Jacobi bars**: every bar's pair of corrections once, then each
//!   particle sums its bars in bar order (a precomputed particle → bar-slot
//!   list), as the serial backend accumulates them.
//! * **Coloured bars**: colour batches (`particula_core::graph::colour_bars`,
//!   computed once) in sequence, the bars of one batch in parallel and in
//!   place — bit-identical to serial coloured.
//! * `Order::GaussSeidel` is inherently serial: [`RayonBackend::new`]
//!   returns `BackendError::Unsupported` for a plan that relaxes anything
//!   with it (through `Capabilities::check`).
//!
//! ## Determinism
//!
//! The state after any number of steps is bit-identical to the serial
//! backend, run to run and for every thread count, for every strategy,
//! f32 and f64 (tested with 1, 2 and 8 threads): every value is computed by
//! the same core function, in the same order, by one task; how particles
//! are split among threads never enters a sum.
//!
//! ## Statistics
//!
//! `stage_time` is wall time per stage (all threads); `pair_tests` (the
//! distance tests performed, each unordered pair once per pass) and
//! `contacts` equal the serial backend's. `grid_bytes` includes the contact
//! buffers; it is 0 for a plan without contacts, which builds no grid.
//!
//! ## Performance
//!
//! See ARCHITECTURE.md and the `contacts` and `rayon_vs_serial` benches in
//! particula-benches; `examples/speed.rs` prints per-stage times.
//!
//! ```
//! use particula_core::{scenes, Backend, GridStrategy};
//! use particula_rayon::RayonBackend;
//! let plan = scenes::granular_box(1000, GridStrategy::SortedCells).validate().unwrap();
//! let mut sim = RayonBackend::new(&plan).unwrap();
//! sim.step(5).unwrap();
//! let mut x = vec![particula_core::glam::DVec3::ZERO; plan.len()];
//! sim.read_positions(&mut x).unwrap();
//! assert!(x.iter().all(|p| p.is_finite()));
//! ```

#![warn(missing_docs)]

mod sim;

use particula_core::backend::{check_kinematic, check_len, check_state, check_time};
use particula_core::glam::DVec3;
use particula_core::pipeline::run_steps;
use particula_core::scene::GridStrategy;
use particula_core::{
    Backend, BackendError, Capabilities, Order, Plan, Precision, Stage, StepStats, Vector,
};
use rayon::prelude::*;
use sim::Sim;

enum Inner {
    F32(Sim<f32>),
    F64(Sim<f64>),
}

macro_rules! with_sim {
    ($inner:expr, $s:ident => $body:expr) => {
        match $inner {
            Inner::F32($s) => $body,
            Inner::F64($s) => $body,
        }
    };
}

/// The rayon backend: the particula pipeline on every core of the current
/// rayon thread pool (the global one, or the pool whose
/// [`rayon::ThreadPool::install`] a call runs in).
pub struct RayonBackend {
    plan: Plan,
    inner: Inner,
    stats: StepStats,
    time: f64,
}

impl std::fmt::Debug for RayonBackend {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RayonBackend")
            .field("particles", &self.plan.len())
            .field("time", &self.time)
            .finish()
    }
}

impl RayonBackend {
    /// What this backend supports: f32 and f64, Jacobi and coloured orders
    /// (not Gauss–Seidel, which is serial), every grid strategy.
    pub fn supported() -> Capabilities {
        Capabilities {
            backend: "rayon",
            precisions: vec![Precision::F32, Precision::F64],
            orders: vec![Order::Jacobi, Order::Coloured],
            strategies: GridStrategy::ALL.to_vec(),
            parallel: true,
        }
    }

    /// Bytes held by the particle state (positions, displacements, radius
    /// and inverse mass, the latter two once when uniform).
    pub fn state_bytes(&self) -> usize {
        with_sim!(&self.inner, s => s.state.bytes())
    }
}

/// Threads of the rayon pool a call made here would run on (the global
/// pool, or the pool being installed).
pub fn threads() -> usize {
    rayon::current_num_threads()
}

/// Writes positions (`shift` = the solver origin, docs/MODEL.md §7.1) or
/// displacements (`shift` = 0) in the user's order, in parallel.
fn read<V: Vector>(src: &[V], shift: DVec3, sl: particula_core::cells::Slots, out: &mut [DVec3]) {
    out.par_iter_mut()
        .enumerate()
        .with_min_len(4096)
        .for_each(|(user, o)| *o = src[sl.slot(user as u32)].to_dvec3() + shift);
}

impl Backend for RayonBackend {
    fn new(plan: &Plan) -> Result<Self, BackendError> {
        let plan = &Self::supported().resolve(plan)?;
        if plan.stages().has(Stage::Grid)
            && plan.scene().collisions.strategy == GridStrategy::MultiCell
            && plan.len() > particula_core::cells::MULTI_MAX_PARTICLES
        {
            return Err(BackendError::Limit {
                backend: "rayon",
                what: "MultiCell grid particles".into(),
                needed: plan.len() as u64,
                limit: particula_core::cells::MULTI_MAX_PARTICLES as u64,
            });
        }
        let inner = match plan.scene().solver.precision {
            Precision::F32 => Inner::F32(Sim::new(plan)),
            Precision::F64 => Inner::F64(Sim::new(plan)),
        };
        let stats = StepStats {
            grid_bytes: with_sim!(&inner, s => s.grid_bytes()),
            ..StepStats::default()
        };
        Ok(RayonBackend {
            plan: plan.clone(),
            inner,
            stats,
            time: 0.0,
        })
    }

    fn name(&self) -> &'static str {
        "rayon"
    }

    fn capabilities(&self) -> Capabilities {
        Self::supported()
    }

    fn plan(&self) -> &Plan {
        &self.plan
    }

    fn step(&mut self, steps: u32) -> Result<(), BackendError> {
        let plan = &self.plan;
        self.stats = with_sim!(&mut self.inner, s => {
            let mut stats = run_steps(plan, steps, |st| s.substep(st));
            stats.grid_bytes = s.grid_bytes();
            stats
        });
        self.time += self.plan.scene().solver.dt * steps as f64;
        Ok(())
    }

    fn read_positions(&mut self, out: &mut [DVec3]) -> Result<(), BackendError> {
        check_len(out.len(), self.plan.len(), "positions")?;
        with_sim!(&self.inner, s => read(&s.state.x, s.state.origin, s.slots(), out));
        Ok(())
    }

    fn read_displacements(&mut self, out: &mut [DVec3]) -> Result<(), BackendError> {
        check_len(out.len(), self.plan.len(), "displacements")?;
        with_sim!(&self.inner, s => read(&s.state.d, DVec3::ZERO, s.slots(), out));
        Ok(())
    }

    fn set_kinematic(&mut self, targets: &[(u32, DVec3)]) -> Result<(), BackendError> {
        check_kinematic(&self.plan, targets)?;
        with_sim!(&mut self.inner, s => s.kinematic(targets));
        Ok(())
    }

    fn stats(&self) -> &StepStats {
        &self.stats
    }

    fn time(&self) -> f64 {
        self.time
    }

    fn write_state(
        &mut self,
        positions: &[DVec3],
        displacements: &[DVec3],
    ) -> Result<(), BackendError> {
        check_state(&self.plan, positions, displacements)?;
        with_sim!(&mut self.inner, s => s.write_state(positions, displacements));
        Ok(())
    }

    fn set_time(&mut self, time: f64) -> Result<(), BackendError> {
        check_time(time)?;
        self.time = time;
        Ok(())
    }
}
