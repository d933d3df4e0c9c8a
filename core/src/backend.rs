//! The [`Backend`] trait, capabilities, errors and step statistics.

use crate::plan::{Plan, SceneError, Stage};
use crate::scene::{GridStrategy, Order, Precision};
use glam::DVec3;
use std::time::Duration;

/// What a backend can run. [`Capabilities::check`] turns a plan option the
/// backend lacks into [`BackendError::Unsupported`].
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Capabilities {
    /// The backend's name (`cpu`, `rayon`, `gpu`).
    pub backend: &'static str,
    /// Supported state precisions.
    pub precisions: Vec<Precision>,
    /// Supported relaxation orders.
    pub orders: Vec<Order>,
    /// Supported grid strategies.
    pub strategies: Vec<GridStrategy>,
    /// Whether it runs on more than one core or on a device.
    pub parallel: bool,
}

impl Capabilities {
    /// Every option: what the serial reference backend supports.
    pub fn everything(backend: &'static str, parallel: bool) -> Self {
        Capabilities {
            backend,
            precisions: vec![Precision::F32, Precision::F64],
            orders: Order::ALL.to_vec(),
            strategies: GridStrategy::ALL.to_vec(),
            parallel,
        }
    }

    /// `Ok` when every option the plan uses is supported, else the first
    /// unsupported one.
    pub fn check(&self, plan: &Plan) -> Result<(), BackendError> {
        let s = plan.scene();
        let unsupported = |option: String| BackendError::Unsupported {
            backend: self.backend,
            option,
        };
        if !self.precisions.contains(&s.solver.precision) {
            return Err(unsupported(format!("precision {:?}", s.solver.precision)));
        }
        if plan.stages().relaxes() && !self.orders.contains(&s.solver.order) {
            return Err(unsupported(format!("order {:?}", s.solver.order)));
        }
        if plan.stages().has(Stage::Grid) && !self.strategies.contains(&s.collisions.strategy) {
            return Err(unsupported(format!(
                "grid strategy {:?}",
                s.collisions.strategy
            )));
        }
        Ok(())
    }
}

/// Errors a backend returns. Never a panic.
#[derive(Debug, thiserror::Error)]
pub enum BackendError {
    /// The backend lacks an option the plan uses; it never substitutes another.
    #[error("backend `{backend}` does not support {option}")]
    Unsupported {
        /// The backend.
        backend: &'static str,
        /// The option, e.g. `precision F64`.
        option: String,
    },
    /// Invalid input given to the backend (an index out of range, a NaN
    /// target, a buffer of the wrong length).
    #[error(transparent)]
    Input(#[from] SceneError),
    /// The scene exceeds a device limit.
    #[error("backend `{backend}`: {what} needs {needed}, but the device allows at most {limit}")]
    Limit {
        /// The backend.
        backend: &'static str,
        /// What is too large (e.g. `particle buffer`).
        what: String,
        /// The size needed.
        needed: u64,
        /// The device limit.
        limit: u64,
    },
    /// There is no device the backend can run on (no GPU adapter); the
    /// message says how to get one. Test suites report this as *not run*
    /// unless [`device_required`] says a device must be there.
    #[error("backend `{backend}`: {message}")]
    NoDevice {
        /// The backend.
        backend: &'static str,
        /// What is missing and how to get it.
        message: String,
    },
    /// The device (GPU) failed while in use.
    #[error("backend `{backend}`: {message}")]
    Device {
        /// The backend.
        backend: &'static str,
        /// What went wrong and how to fix it.
        message: String,
    },
}

/// Statistics of the last [`Backend::step`] call (summed over its steps).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct StepStats {
    /// Steps taken.
    pub steps: u64,
    /// Substeps taken.
    pub substeps: u64,
    /// Times each stage ran (indexed by [`Stage::index`]); relaxation stages
    /// count once per iteration.
    pub stage_runs: [u64; 7],
    /// Wall time per stage (indexed by [`Stage::index`]); zero where a
    /// backend cannot time stages separately (documented by the backend).
    pub stage_time: [Duration; 7],
    /// Wall time of the whole call.
    pub total_time: Duration,
    /// Candidate pairs whose distance was tested.
    pub pair_tests: u64,
    /// Contacts resolved (overlapping pairs projected), over all iterations.
    pub contacts: u64,
    /// Bytes held by the grid (0 when the plan has none).
    pub grid_bytes: usize,
}

impl StepStats {
    /// Whether `stage` ran at least once.
    pub fn ran(&self, stage: Stage) -> bool {
        self.stage_runs[stage.index()] > 0
    }
    /// Stages that ran, in pipeline order.
    pub fn stages_run(&self) -> Vec<Stage> {
        Stage::ALL.into_iter().filter(|s| self.ran(*s)).collect()
    }
    /// Time spent in `stage`.
    pub fn time(&self, stage: Stage) -> Duration {
        self.stage_time[stage.index()]
    }
    /// Wall time per step (zero when no step ran).
    pub fn time_per_step(&self) -> Duration {
        if self.steps == 0 {
            Duration::ZERO
        } else {
            self.total_time / self.steps as u32
        }
    }
}

/// A simulation backend: runs a [`Plan`]'s pipeline (docs/MODEL.md §2–§6).
///
/// Implementations: particula-cpu (serial reference, every option),
/// particula-rayon (all cores), particula-gpu (wgpu compute).
pub trait Backend {
    /// Creates the backend for a validated plan, or
    /// [`BackendError::Unsupported`] for an option it lacks.
    fn new(plan: &Plan) -> Result<Self, BackendError>
    where
        Self: Sized;
    /// The backend's name.
    fn name(&self) -> &'static str;
    /// What it supports.
    fn capabilities(&self) -> Capabilities;
    /// The plan it runs.
    fn plan(&self) -> &Plan;
    /// Advances `steps` steps of `dt` each.
    fn step(&mut self, steps: u32) -> Result<(), BackendError>;
    /// Copies positions into `out` (length = particle count), in f64.
    fn read_positions(&mut self, out: &mut [DVec3]) -> Result<(), BackendError>;
    /// Copies displacements d = x_t − x_{t−h} into `out`; velocity is d / h.
    fn read_displacements(&mut self, out: &mut [DVec3]) -> Result<(), BackendError>;
    /// Moves pinned particles (inverse mass 0) to new positions; their
    /// displacement becomes the move, so contacts see their velocity.
    /// A free particle, an index out of range or repeated, or a non-finite target is an
    /// error naming it, and nothing is changed.
    fn set_kinematic(&mut self, targets: &[(u32, DVec3)]) -> Result<(), BackendError>;
    /// Statistics of the last `step` call.
    fn stats(&self) -> &StepStats;
    /// Simulated time since creation (s).
    fn time(&self) -> f64;
}

/// Whether a missing device must fail tests rather than skip them: true
/// when `CI` is set to anything but empty, `false` (any case) or `0` — CI
/// services set `CI=true`, `CI=1` or `CI=yes` — or when
/// `PARTICULA_REQUIRE_GPU=1`.
pub fn device_required() -> bool {
    let ci = std::env::var("CI").is_ok_and(|v| {
        let v = v.trim();
        !(v.is_empty() || v.eq_ignore_ascii_case("false") || v == "0")
    });
    ci || std::env::var("PARTICULA_REQUIRE_GPU").is_ok_and(|v| v == "1")
}

/// Checks a read buffer's length.
pub fn check_len(out_len: usize, n: usize, field: &str) -> Result<(), BackendError> {
    if out_len == n {
        Ok(())
    } else {
        Err(SceneError::new(
            crate::plan::Item::Scene,
            None,
            field,
            out_len,
            format!("buffer length must equal the particle count {n}"),
        )
        .into())
    }
}

/// Validates kinematic targets against a plan: every index in range and
/// given once, every particle pinned, every target finite. Shared by all backends so they
/// reject exactly the same input.
pub fn check_kinematic(plan: &Plan, targets: &[(u32, DVec3)]) -> Result<(), BackendError> {
    crate::plan::check_kinematic_targets(plan, targets).map_err(BackendError::from)
}
