//! The [`Backend`] trait, capabilities, errors and step statistics.

use crate::error::SceneError;
use crate::plan::{Plan, Stage};
use crate::scene::{GridStrategy, Order, Precision};
use crate::settings::Settings;
use crate::sums::MassSums;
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
    /// The strategy this backend runs for [`GridStrategy::Auto`]: the one
    /// measured fastest on its kind of hardware
    /// ([`crate::advice::auto_grid`]); it must be in `strategies`.
    pub auto_grid: GridStrategy,
    /// Whether it runs on more than one core or on a device.
    pub parallel: bool,
    /// Whether it runs friction (`material.static_friction`,
    /// `kinetic_friction` > 0; docs/MODEL.md §3.2).
    pub friction: bool,
    /// Whether it runs restitution (`material.restitution` > 0;
    /// docs/MODEL.md §3.3).
    pub restitution: bool,
}

impl Capabilities {
    /// Every option: what the serial reference backend supports.
    pub fn everything(backend: &'static str, parallel: bool) -> Self {
        Capabilities {
            backend,
            precisions: vec![Precision::F32, Precision::F64],
            orders: Order::ALL.to_vec(),
            strategies: GridStrategy::ALL.to_vec(),
            auto_grid: crate::advice::auto_grid(crate::memory::Hardware::Cpu),
            parallel,
            friction: true,
            restitution: true,
        }
    }

    /// The order this backend runs for [`Order::Auto`]: Gauss–Seidel where
    /// it is supported (it converges fastest per iteration, docs/MODEL.md
    /// §4.1, §4.7), else `Coloured` (bars in place batch by batch, the rest Jacobi),
    /// else `Jacobi`.
    pub fn auto_order(&self) -> Order {
        [Order::GaussSeidel, Order::Coloured, Order::Jacobi]
            .into_iter()
            .find(|o| self.orders.contains(o))
            .unwrap_or(Order::Jacobi)
    }

    /// The strategy this backend runs for [`GridStrategy::Auto`]:
    /// [`Capabilities::auto_grid`] where supported, else the first
    /// supported strategy.
    pub fn auto_grid(&self) -> GridStrategy {
        if self.strategies.contains(&self.auto_grid) {
            self.auto_grid
        } else {
            self.strategies
                .first()
                .copied()
                .unwrap_or(GridStrategy::SortedCells)
        }
    }

    /// The plan this backend runs: `plan` with [`Order::Auto`] replaced by
    /// [`Capabilities::auto_order`] and [`GridStrategy::Auto`] by
    /// [`Capabilities::auto_grid`] (any other value unchanged), after
    /// [`Capabilities::check`]. A backend's [`Backend::settings`] are made
    /// from this plan, so what is run is visible ([`Settings::order`],
    /// [`Settings::grid`]).
    pub fn resolve(&self, plan: &Plan) -> Result<Plan, BackendError> {
        let mut plan = plan.clone();
        if plan.order() == Order::Auto {
            let order = self.auto_order();
            // Counts the scene left unset were chosen for Gauss–Seidel;
            // another order needs its own (docs/MODEL.md §4.6).
            if let Some(c) = crate::advice::recount(&plan, order) {
                plan = plan.with_chosen(c);
            }
            plan = plan.with_order(order);
        }
        if plan.grid() == GridStrategy::Auto {
            plan = plan.with_grid(self.auto_grid());
        }
        self.check(&plan)?;
        Ok(plan)
    }

    /// The order and grid strategy this backend runs `plan` in: what
    /// [`Capabilities::resolve`] sets, without its checks (for the memory
    /// estimates of plans that leave either `Auto`).
    pub fn settings(&self, plan: &Plan) -> (Order, GridStrategy) {
        let order = match plan.order() {
            Order::Auto => self.auto_order(),
            o => o,
        };
        let grid = match plan.grid() {
            GridStrategy::Auto => self.auto_grid(),
            g => g,
        };
        (order, grid)
    }

    /// `Ok` when every option the plan uses is supported, else the first
    /// unsupported one, with what this backend supports instead and how to
    /// choose it. [`Order::Auto`] is supported by every backend.
    pub fn check(&self, plan: &Plan) -> Result<(), BackendError> {
        let s = plan.scene();
        let unsupported = |option: String| BackendError::Unsupported {
            backend: self.backend,
            option,
        };
        let list = |names: Vec<&str>| names.join(", ");
        if !self.precisions.contains(&s.solver.precision) {
            return Err(unsupported(format!(
                "precision {} (backend `{}` runs {}: set `solver.precision` in the scene, `--precision` on the command line, or use backend `cpu`, which runs f32 and f64)",
                s.solver.precision,
                self.backend,
                list(self.precisions.iter().map(|p| p.name()).collect())
            )));
        }
        let order = plan.order();
        if plan.stages().relaxes() && order != Order::Auto && !self.orders.contains(&order) {
            return Err(unsupported(format!(
                "order {} (backend `{}` runs {} and auto, which picks {} here: set `solver.order` in the scene, `--order` on the command line, or use backend `cpu`, which runs every order)",
                order,
                self.backend,
                list(self.orders.iter().map(|o| o.name()).collect()),
                self.auto_order().name()
            )));
        }
        let m = &s.material;
        if s.uses_friction() && !self.friction {
            // The scene's material, else the first collider's own with friction.
            let (what, f) = match s
                .collider_materials
                .iter()
                .position(|c| c.is_some_and(|c| c.has_friction()))
            {
                Some(k) if !m.has_friction() => {
                    (format!("colliders[{k}].material"), *s.collider_material(k))
                }
                _ => ("material".to_string(), *m),
            };
            return Err(unsupported(format!(
                "friction ({what}.static_friction = {}, kinetic_friction = {}; backend `{}` runs frictionless contacts only: set both to 0, or use backend `cpu`, `rayon`, `gpu` or `mpi`)",
                f.static_friction, f.kinetic_friction, self.backend
            )));
        }
        if plan.stages().has(Stage::Restitution) && !self.restitution {
            return Err(unsupported(format!(
                "restitution ({}; backend `{}` runs inelastic contacts only: set it to 0, or use backend `cpu`, `rayon`, `gpu` or `mpi`)",
                match s.collider_materials.iter().position(|c| c.is_some_and(|c| c.has_restitution())) {
                    Some(k) if !m.has_restitution() => format!("colliders[{k}].material.restitution = {}", s.collider_material(k).restitution),
                    _ => format!("material.restitution = {}", m.restitution),
                },
                self.backend
            )));
        }
        let grid = plan.grid();
        if plan.stages().has(Stage::Grid)
            && grid != GridStrategy::Auto
            && !self.strategies.contains(&grid)
        {
            return Err(unsupported(format!(
                "grid strategy {} (backend `{}` runs {} and auto: set `collisions.strategy` in the scene or `--grid` on the command line)",
                grid,
                self.backend,
                self.strategies
                    .iter()
                    .map(|g| g.name())
                    .collect::<Vec<_>>()
                    .join(", ")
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
        /// The option, then in parentheses what the backend supports
        /// instead and how to choose it, e.g. `order gauss_seidel (it runs
        /// jacobi, coloured, and auto, …)`.
        option: String,
    },
    /// Invalid input given to the backend (an index out of range, a NaN
    /// target, a buffer of the wrong length).
    #[error(transparent)]
    Input(#[from] SceneError),
    /// The scene exceeds a device limit.
    #[error("backend `{backend}`: {what} needs {needed}, but the device allows at most {limit} (use a smaller scene, another grid strategy, or another backend: `cpu` has no device limit)")]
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
    /// unless their policy (particula-testkit's `missing_device`: `CI`,
    /// `PARTICULA_REQUIRE_GPU`) says a device must be there.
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
    pub stage_runs: [u64; Stage::COUNT],
    /// Wall time per stage (indexed by [`Stage::index`]); zero where a
    /// backend cannot time stages separately (documented by the backend).
    pub stage_time: [Duration; Stage::COUNT],
    /// Wall time of the whole call.
    pub total_time: Duration,
    /// Candidate pairs whose distance was tested.
    pub pair_tests: u64,
    /// Contacts resolved (overlapping pairs projected), over all iterations.
    pub contacts: u64,
    /// Bytes held by the grid (0 when the plan has none).
    pub grid_bytes: usize,
    /// Bytes held besides the grid: on a CPU-side backend the particle
    /// state (positions, displacements, radius and inverse mass, the latter
    /// two once when uniform); on a device every other buffer it created.
    /// With [`StepStats::grid_bytes`] what a backend's memory estimate
    /// ([`BackendInfo::memory`]) must cover.
    pub state_bytes: usize,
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
    /// What it keeps of the plan it runs after set-up: the counts, step,
    /// resolved options, stages and the facts its argument checks read
    /// ([`Settings`]), not the scene's per-item arrays — a distributed
    /// backend holds no array over the whole scene. A caller that needs
    /// the whole plan keeps its own copy and gets the plan run with
    /// [`Settings::resolve`].
    fn settings(&self) -> &Settings;
    /// The sums over the free particles that need every particle's mass
    /// (kinetic and potential energy, momentum, largest speed:
    /// [`MassSums`]) of the current state, computed by the backend from
    /// the masses it holds, in the user's order, as [`crate::measure`]
    /// adds them (particula-mpi gathers its ranks' particles in user order
    /// and every rank adds them alike: the same bits on every rank and as
    /// the serial sum). `Unsupported` where a backend does not compute
    /// them (the default).
    fn mass_sums(&mut self) -> Result<MassSums, BackendError> {
        Err(BackendError::Unsupported {
            backend: self.name(),
            option: "mass sums (read the state and measure it against your plan: particula_core::MassSums::of)".into(),
        })
    }
    /// Advances `steps` steps of `dt` each.
    fn step(&mut self, steps: u32) -> Result<(), BackendError>;
    /// Copies positions into `out` (length = particle count), in f64.
    fn read_positions(&mut self, out: &mut [DVec3]) -> Result<(), BackendError>;
    /// Copies displacements d = x_t − x_{t−h} into `out`; velocity is d / h.
    fn read_displacements(&mut self, out: &mut [DVec3]) -> Result<(), BackendError>;
    /// Positions and displacements of every particle, in the user's order,
    /// in new vectors ([`Backend::read_positions`] and
    /// [`Backend::read_displacements`] fill the caller's).
    fn read_state(&mut self) -> Result<(Vec<DVec3>, Vec<DVec3>), BackendError> {
        let n = self.settings().len();
        let (mut x, mut d) = (vec![DVec3::ZERO; n], vec![DVec3::ZERO; n]);
        self.read_positions(&mut x)?;
        self.read_displacements(&mut d)?;
        Ok((x, d))
    }
    /// Moves pinned particles (inverse mass 0) to new positions; their
    /// displacement becomes the move, so contacts see their velocity.
    /// A free particle, an index out of range or repeated, or a non-finite target is an
    /// error naming it, and nothing is changed.
    fn set_kinematic(&mut self, targets: &[(u32, DVec3)]) -> Result<(), BackendError>;
    /// Statistics of the last `step` call. Synchronises with the device on
    /// a backend that runs asynchronously (particula-gpu reads its device
    /// counters back here, so this waits for the step to finish); on the
    /// CPU-side backends it is a copy. An error when a device read fails.
    fn read_stats(&mut self) -> Result<StepStats, BackendError>;
    /// Simulated time since creation (s), or since the time given to
    /// [`Backend::set_time`].
    fn time(&self) -> f64;
    /// Replaces the state: `positions` and `displacements` (d = x_t −
    /// x_{t−h}) of every particle in the user's order, as
    /// [`Backend::read_positions`] and [`Backend::read_displacements`]
    /// return them, so a state read and written back continues exactly as
    /// the run it came from (saving and resuming). Checked by
    /// [`crate::validate::check_state`] (lengths, finite values within the precision's
    /// range; a pinned particle may hold any such position and displacement,
    /// as `set_kinematic` leaves it); on error nothing is changed.
    fn write_state(
        &mut self,
        positions: &[DVec3],
        displacements: &[DVec3],
    ) -> Result<(), BackendError>;
    /// Sets the simulated time [`Backend::time`] reports (resuming a saved
    /// run); later steps add `dt` each. The physics does not depend on it.
    /// A negative or non-finite time is an error and changes nothing.
    fn set_time(&mut self, time: f64) -> Result<(), BackendError>;
}

/// What a backend crate says about itself: one value per backend crate
/// (its `INFO`), collected by the `particula` facade's registry
/// (`particula::backends()`), which every program, the conformance suite
/// and the benches run backends through.
#[derive(Clone, Copy, Debug)]
pub struct BackendInfo {
    /// The name programs choose it by (`--backend`), also its Cargo
    /// feature in the facade.
    pub name: &'static str,
    /// One line on what it is.
    pub summary: &'static str,
    /// What it can run.
    pub capabilities: fn() -> Capabilities,
    /// Bytes it allocates at creation for a plan, as it resolves the plan
    /// ([`Capabilities::resolve`]), from the plan's counts only and beside
    /// the code that allocates them; buffers that grow with the contacts
    /// found while stepping are not counted.
    pub memory: fn(&Plan) -> u64,
    /// Creates it for a plan.
    pub new: fn(&Plan) -> Result<Box<dyn Backend>, BackendError>,
    /// What it runs on here (threads, the GPU adapter), for reports.
    pub describe: fn() -> String,
}

impl BackendInfo {
    /// Creates the backend for `plan` ([`BackendInfo::new`]).
    pub fn create(&self, plan: &Plan) -> Result<Box<dyn Backend>, BackendError> {
        (self.new)(plan)
    }

    /// `B::new` boxed: the constructor of a backend type, for
    /// [`BackendInfo::new`].
    pub fn boxed<B: Backend + 'static>(plan: &Plan) -> Result<Box<dyn Backend>, BackendError> {
        Ok(Box::new(B::new(plan)?))
    }
}

/// Validates a time for [`Backend::set_time`]: finite and not negative.
pub fn check_time(time: f64) -> Result<(), BackendError> {
    if time.is_finite() && time >= 0.0 {
        Ok(())
    } else {
        Err(SceneError::new(
            crate::error::Item::Scene,
            None,
            "time",
            time,
            "simulated time must be finite and not negative",
        )
        .into())
    }
}

/// Validates kinematic targets against a plan: every index in range and
/// given once, every particle pinned, every target finite. Shared by all backends so they
/// reject exactly the same input.
pub fn check_kinematic(plan: &Plan, targets: &[(u32, DVec3)]) -> Result<(), BackendError> {
    crate::validate::check_kinematic_targets(plan, targets).map_err(BackendError::from)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenes;

    fn parallel() -> Capabilities {
        Capabilities {
            orders: vec![Order::Jacobi, Order::Coloured],
            ..Capabilities::everything("par", true)
        }
    }

    #[test]
    fn auto_resolves_to_the_best_supported_order_and_nothing_else_changes() {
        let plan = scenes::rope(10, 8).validate().unwrap();
        assert_eq!(plan.scene().solver.order, Order::Auto, "the default");
        let serial = Capabilities::everything("serial", false)
            .resolve(&plan)
            .unwrap();
        assert_eq!(serial.order(), Order::GaussSeidel);
        assert_eq!(
            serial.scene().solver.order,
            Order::Auto,
            "the scene keeps what was asked"
        );
        let par = parallel().resolve(&plan).unwrap();
        assert_eq!(par.order(), Order::Coloured);
        let jacobi_only = Capabilities {
            orders: vec![Order::Jacobi],
            ..parallel()
        };
        assert_eq!(jacobi_only.auto_order(), Order::Jacobi);
        // The rest of the plan is the same — the same scene, not a copy;
        // the memory estimate follows the order (colour batches for
        // Coloured, none for Gauss–Seidel).
        assert!(std::ptr::eq(par.scene(), plan.scene()));
        assert_eq!(par.bar_rest(), plan.bar_rest());
        assert_ne!(par.memory_estimate(), serial.memory_estimate());
        // An order the scene names is kept, or refused.
        let mut s = scenes::rope(10, 8);
        s.solver.order = Order::Jacobi;
        let p = s.validate().unwrap();
        assert_eq!(
            Capabilities::everything("serial", false)
                .resolve(&p)
                .unwrap()
                .scene()
                .solver
                .order,
            Order::Jacobi
        );
        s.solver.order = Order::GaussSeidel;
        let e = parallel()
            .resolve(&s.validate().unwrap())
            .unwrap_err()
            .to_string();
        for want in [
            "order gauss-seidel",
            "jacobi, coloured",
            "auto",
            "solver.order",
            "--order",
            "`cpu`",
        ] {
            assert!(e.contains(want), "`{want}` missing: {e}");
        }
    }

    #[test]
    fn precision_and_strategy_errors_say_what_is_supported() {
        let mut s = scenes::granular_box(8, crate::GridStrategy::MultiCell);
        s.solver.precision = Precision::F64;
        let caps = Capabilities {
            precisions: vec![Precision::F32],
            strategies: vec![crate::GridStrategy::LinkedCells],
            ..parallel()
        };
        let e = caps.check(&s.validate().unwrap()).unwrap_err().to_string();
        assert!(
            e.contains("precision f64") && e.contains("runs f32") && e.contains("--precision"),
            "{e}"
        );
        s.solver.precision = Precision::F32;
        let e = caps.check(&s.validate().unwrap()).unwrap_err().to_string();
        assert!(
            e.contains("strategy multi") && e.contains("runs linked") && e.contains("--grid"),
            "{e}"
        );
    }

    #[test]
    fn set_time_refuses_negative_and_nan() {
        assert!(check_time(0.0).is_ok() && check_time(12.5).is_ok());
        for t in [-1e-9, f64::NAN, f64::INFINITY] {
            assert!(check_time(t).unwrap_err().to_string().contains("time"));
        }
    }
}
