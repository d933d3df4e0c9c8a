//! # particula-rayon
//!
//! particula's pipeline (DESIGN §3, after chapter 3 of Venetillo 2007) on
//! all cores with [rayon]: the same results as the serial reference
//! backend (`particula-cpu`) run with `Order::Jacobi` or `Order::Coloured`.
//!
//! * **Integration and colliders** run per particle in parallel, with the
//!   shared math of `particula_core::math` / `particula_core::state`.
//! * **Grid** (only when the plan has particle–particle contacts): built in
//!   parallel for all three strategies — `LinkedCells` with an atomic
//!   exchange on the cell heads, `SortedCells` by a parallel counting sort,
//!   `MultiCell` by a parallel counting sort of (particle, cell) entries
//!   with the lower-corner rule ([`grid`]).
//! * **Jacobi stages** (bars, anchors, guides, contacts) are per-particle
//!   *gathers*: each particle computes its own corrections from the
//!   positions at the stage start, so no two threads ever write one
//!   particle and no atomics on floats are needed. Each correction is the
//!   exact mirror of the serial scatter (`pair_correction_a`), and
//!   corrections are summed in the serial backend's order, so bars,
//!   anchors, guides and `SortedCells` contacts give **bit-identical**
//!   results to serial Jacobi. `LinkedCells` and `MultiCell` contacts sum
//!   some corrections in a different order (float rounding, ~1 ulp per
//!   step, growing with the chaos of a granular pile).
//! * **Coloured bars**: colour batches (`particula_core::graph::colour_bars`,
//!   computed once) in sequence, the bars of one batch in parallel and in
//!   place — bit-identical to serial coloured.
//! * `Order::GaussSeidel` is inherently serial: [`RayonBackend::new`]
//!   returns `BackendError::Unsupported` for a plan that relaxes anything
//!   with it.
//!
//! ## Determinism
//!
//! With `SortedCells` (and for scenes without contacts) the state after any
//! number of steps is bit-identical run to run and for every thread count:
//! every value is computed by one task with a fixed order of operations.
//! With `LinkedCells` the order of a cell's list depends on which thread's
//! atomic exchange came first; the contact gather sums a particle's
//! higher-index partners in list order, so float rounding — and after many
//! steps of a chaotic pile, visibly the trajectories — varies from run to
//! run. `MultiCell` is deterministic (its entries are counting-sorted) but
//! sums in a different order from the serial backend.
//!
//! ## Statistics
//!
//! `stage_time` is wall time per stage (all threads); `pair_tests` and
//! `contacts` count each unordered pair once, as the serial backend does,
//! although the gather tests each pair from both sides.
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

pub mod grid;
mod sim;

use particula_core::backend::{check_kinematic, check_len};
use particula_core::glam::DVec3;
use particula_core::scene::GridStrategy;
use particula_core::{
    Backend, BackendError, Capabilities, Order, Plan, Precision, Stage, StepStats, Vector,
};
use rayon::prelude::*;
use sim::Sim;
use std::time::Instant;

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

fn read<V: Vector>(src: &[V], out: &mut [DVec3]) {
    out.par_iter_mut()
        .zip(src.par_iter())
        .with_min_len(4096)
        .for_each(|(o, v)| *o = v.to_dvec3());
}

fn kinematic<V: Vector>(x: &mut [V], d: &mut [V], targets: &[(u32, DVec3)]) {
    for &(i, p) in targets {
        let k = i as usize;
        let new = V::from_dvec3(p);
        d[k] = new - x[k];
        x[k] = new;
    }
}

impl Backend for RayonBackend {
    fn new(plan: &Plan) -> Result<Self, BackendError> {
        Self::supported().check(plan)?;
        if plan.stages().has(Stage::Grid)
            && plan.scene().collisions.strategy == GridStrategy::MultiCell
            && plan.len() > grid::MULTI_MAX_PARTICLES
        {
            return Err(BackendError::Limit {
                backend: "rayon",
                what: "MultiCell grid particles".into(),
                needed: plan.len() as u64,
                limit: grid::MULTI_MAX_PARTICLES as u64,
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
        let start = Instant::now();
        let mut stats = StepStats::default();
        let substeps = self.plan.scene().solver.substeps;
        with_sim!(&mut self.inner, s => {
            for _ in 0..steps {
                for _ in 0..substeps {
                    s.substep(&mut stats);
                }
            }
            stats.grid_bytes = s.grid_bytes();
        });
        stats.steps = steps as u64;
        stats.substeps = steps as u64 * substeps as u64;
        stats.total_time = start.elapsed();
        self.stats = stats;
        self.time += self.plan.scene().solver.dt * steps as f64;
        Ok(())
    }

    fn read_positions(&mut self, out: &mut [DVec3]) -> Result<(), BackendError> {
        check_len(out.len(), self.plan.len(), "positions")?;
        with_sim!(&self.inner, s => read(&s.state.x, out));
        Ok(())
    }

    fn read_displacements(&mut self, out: &mut [DVec3]) -> Result<(), BackendError> {
        check_len(out.len(), self.plan.len(), "displacements")?;
        with_sim!(&self.inner, s => read(&s.state.d, out));
        Ok(())
    }

    fn set_kinematic(&mut self, targets: &[(u32, DVec3)]) -> Result<(), BackendError> {
        check_kinematic(&self.plan, targets)?;
        with_sim!(&mut self.inner, s => kinematic(&mut s.state.x, &mut s.state.d, targets));
        Ok(())
    }

    fn stats(&self) -> &StepStats {
        &self.stats
    }

    fn time(&self) -> f64 {
        self.time
    }
}
