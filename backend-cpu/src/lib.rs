//! # particula-cpu
//!
//! The serial reference backend: the whole pipeline of docs/MODEL.md §2–§6 (seed
//! ch. 3) on one core, with every option — the three grid strategies
//! (`LinkedCells`, `MultiCell`, `SortedCells`), Gauss–Seidel, Jacobi (with ω
//! and constraint averaging) and coloured orders, substeps, f32 and f64.
//!
//! ```
//! use particula_core::{scenes, Backend, GridStrategy};
//! use particula_cpu::CpuBackend;
//! let plan = scenes::granular_box(64, GridStrategy::LinkedCells).validate().unwrap();
//! let mut sim = CpuBackend::new(&plan).unwrap();
//! sim.step(10).unwrap();
//! let mut x = vec![glam::DVec3::ZERO; plan.len()];
//! sim.read_positions(&mut x).unwrap();
//! assert!(x.iter().all(|p| p.is_finite()));
//! ```

#![warn(missing_docs)]

mod sim;

use glam::DVec3;
use particula_core::backend::{check_kinematic, check_len, check_state, check_time};
use particula_core::pipeline::run_steps;
use particula_core::{Backend, BackendError, Capabilities, Plan, Precision, StepStats};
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

/// The serial reference backend.
pub struct CpuBackend {
    plan: Plan,
    inner: Inner,
    stats: StepStats,
    time: f64,
}

impl std::fmt::Debug for CpuBackend {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("CpuBackend")
            .field("particles", &self.plan.len())
            .field("time", &self.time)
            .finish()
    }
}

impl CpuBackend {
    /// The capabilities: every option.
    pub fn supported() -> Capabilities {
        Capabilities::everything("cpu", false)
    }

    /// Bytes held by the particle state (positions, displacements, radius
    /// and inverse mass, the latter two once when uniform).
    pub fn state_bytes(&self) -> usize {
        with_sim!(&self.inner, s => s.state.bytes())
    }
}

impl Backend for CpuBackend {
    fn new(plan: &Plan) -> Result<Self, BackendError> {
        let plan = &Self::supported().resolve(plan)?;
        let inner = match plan.scene().solver.precision {
            Precision::F32 => Inner::F32(Sim::new(plan)),
            Precision::F64 => Inner::F64(Sim::new(plan)),
        };
        let stats = StepStats {
            grid_bytes: with_sim!(&inner, s => s.grid_bytes()),
            ..StepStats::default()
        };
        Ok(CpuBackend {
            plan: plan.clone(),
            inner,
            stats,
            time: 0.0,
        })
    }

    fn name(&self) -> &'static str {
        "cpu"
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
        with_sim!(&self.inner, s => s.state.read(false, s.slots(), out));
        Ok(())
    }

    fn read_displacements(&mut self, out: &mut [DVec3]) -> Result<(), BackendError> {
        check_len(out.len(), self.plan.len(), "displacements")?;
        with_sim!(&self.inner, s => s.state.read(true, s.slots(), out));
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
