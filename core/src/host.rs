//! The generic host of the CPU-side backends: one [`Backend`]
//! implementation, one precision dispatch, for every backend whose stages
//! run on the host (serial, rayon, MPI).
//!
//! A backend supplies its stages at one precision, over the state it owns,
//! as a [`HostState`] (for f32 and for f64: usually one generic type, e.g.
//! `particula_cpu::SerialState<R: Real>`), and names them in
//! an [`Engine`]; [`Host<E>`] does the rest — resolving and checking the
//! plan against the engine's [`Capabilities`], choosing the precision,
//! checking every argument of the [`Backend`] calls, running the pipeline
//! ([`crate::pipeline::run_steps`]), keeping the statistics and the
//! simulated time. So `particula_cpu::CpuBackend` is
//! `Host<particula_cpu::Serial>`, and a new CPU-side backend writes its
//! stages and nothing else.
//!
//! The GPU backend implements [`Backend`] itself: its state lives on the
//! device and a step is encoded into command buffers, not run here.

use crate::backend::{check_kinematic, check_time};
use crate::pipeline::run_steps;
use crate::settings::Settings;
use crate::sums::MassSums;
use crate::validate::{check_len, check_state};
use crate::{Backend, BackendError, Capabilities, Plan, Precision, StepStats};
use glam::DVec3;

/// Which state vector a read copies out.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Field {
    /// Positions (the solver origin added back, docs/MODEL.md §7.1).
    Positions,
    /// Displacements d = x_t − x_{t−h} (docs/MODEL.md §2).
    Displacements,
}

impl Field {
    /// The name an error about this field uses.
    pub fn name(self) -> &'static str {
        match self {
            Field::Positions => "positions",
            Field::Displacements => "displacements",
        }
    }
}

/// The state of a [`Host`] backend at one precision, with the stages that
/// run over it. Every
/// argument has been checked by [`Host`] before a call reaches it.
pub trait HostState: Sized {
    /// Statistics of this backend's own beyond [`StepStats`] (`()` when
    /// none), as of the last step; [`Host::backend_stats`] returns them.
    type Extra;
    /// Builds the state for a plan already resolved and checked against
    /// the engine's capabilities; an error for what only this backend
    /// limits (a size, an uninitialised runtime).
    fn new(plan: &Plan) -> Result<Self, BackendError>;
    /// One substep of the pipeline: [`crate::pipeline::run_substep`] with
    /// this backend's stages.
    fn substep(&mut self, stats: &mut StepStats);
    /// Called before the substeps of a [`Backend::step`] call (e.g. to
    /// reset the backend's own counters).
    fn begin_step(&mut self) {}
    /// Called after them, with the call's statistics (e.g. to sum counts
    /// over processes); may add to `stats`.
    fn end_step(&mut self, _stats: &mut StepStats) {}
    /// Bytes held by the grid and the contact buffers
    /// ([`StepStats::grid_bytes`]).
    fn grid_bytes(&self) -> usize;
    /// Bytes held by the particle state.
    fn state_bytes(&self) -> usize;
    /// Copies `field` of every particle, in the user's order, into `out`
    /// (its length is the particle count).
    fn read(&mut self, field: Field, out: &mut [DVec3]);
    /// Moves kinematic targets (user indices; checked by
    /// [`check_kinematic`]).
    fn set_kinematic(&mut self, targets: &[(u32, DVec3)]);
    /// Replaces positions and displacements (user order; checked by
    /// [`check_state`]).
    fn write_state(&mut self, positions: &[DVec3], displacements: &[DVec3]);
    /// The backend's own statistics of the last step.
    fn extra(&self) -> &Self::Extra;
    /// The inverse mass of particle `i` (user index, in range), as the
    /// state holds it: asked by a [`Host`] that keeps no plan
    /// ([`Engine::KEEPS_PLAN`] false) for the error naming a free particle
    /// given a kinematic target. `None` (the default): the state does not
    /// answer, and the Host keeps the plan.
    fn inv_mass(&mut self, _i: u32) -> Option<f64> {
        None
    }
    /// The state's [`MassSums`] with substep `h` and `gravity`, from the
    /// masses the state holds, added in the user's order: asked by a
    /// [`Host`] that keeps no plan. `None` (the default): as
    /// [`HostState::inv_mass`].
    fn mass_sums(&mut self, _h: f64, _gravity: DVec3) -> Option<MassSums> {
        None
    }
}

/// A CPU-side backend: its name, what it supports, and its stages at each
/// precision.
pub trait Engine: 'static {
    /// The backend's name ([`Backend::name`]).
    const NAME: &'static str;
    /// The stages in f32.
    type F32: HostState;
    /// The stages in f64 (with the same own statistics as in f32).
    type F64: HostState<Extra = <Self::F32 as HostState>::Extra>;
    /// What the backend supports.
    fn supported() -> Capabilities;
    /// Whether its [`Host`] keeps the whole plan after set-up (true, the
    /// default: the argument checks and [`Backend::mass_sums`] read it).
    /// False for a distributed engine, whose ranks must hold no array over
    /// the whole scene: the Host then keeps only the plan's [`Settings`],
    /// and its states answer [`HostState::inv_mass`] and
    /// [`HostState::mass_sums`].
    const KEEPS_PLAN: bool = true;
}

/// The state at the plan's precision.
enum Precisions<A, B> {
    F32(A),
    F64(B),
}

/// The one precision dispatch: runs `$body` with `$s` bound to the f32 or
/// the f64 state.
macro_rules! dispatch {
    ($sim:expr, $s:ident => $body:expr) => {
        match $sim {
            Precisions::F32($s) => $body,
            Precisions::F64($s) => $body,
        }
    };
}

/// A CPU-side backend: an [`Engine`]'s stages driven by the one pipeline
/// (see the module documentation).
pub struct Host<E: Engine> {
    settings: Settings,
    /// The resolved plan, where the engine keeps it ([`Engine::KEEPS_PLAN`]).
    plan: Option<Plan>,
    sim: Precisions<E::F32, E::F64>,
    stats: StepStats,
    time: f64,
}

impl<E: Engine> std::fmt::Debug for Host<E> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Host")
            .field("backend", &E::NAME)
            .field("particles", &self.settings.len())
            .field("time", &self.time)
            .finish()
    }
}

impl<E: Engine> Host<E> {
    /// What the backend supports ([`Engine::supported`]).
    pub fn supported() -> Capabilities {
        E::supported()
    }

    /// Bytes held by the particle state (positions, displacements, radius
    /// and inverse mass, the latter two once when uniform).
    pub fn state_bytes(&self) -> usize {
        dispatch!(&self.sim, s => s.state_bytes())
    }

    /// The backend's own statistics of the last [`Backend::step`] call
    /// ([`HostState::Extra`]).
    pub fn backend_stats(&self) -> &<E::F32 as HostState>::Extra {
        dispatch!(&self.sim, s => s.extra())
    }

    fn read(&mut self, field: Field, out: &mut [DVec3]) -> Result<(), BackendError> {
        check_len(field.name(), out.len(), self.settings.len())?;
        dispatch!(&mut self.sim, s => s.read(field, out));
        Ok(())
    }
}

impl<E: Engine> Backend for Host<E> {
    fn new(plan: &Plan) -> Result<Self, BackendError> {
        let plan = E::supported().resolve(plan)?;
        let sim = match plan.scene().solver.precision {
            Precision::F32 => Precisions::F32(E::F32::new(&plan)?),
            Precision::F64 => Precisions::F64(E::F64::new(&plan)?),
        };
        let stats = StepStats {
            grid_bytes: dispatch!(&sim, s => s.grid_bytes()),
            state_bytes: dispatch!(&sim, s => s.state_bytes()),
            ..StepStats::default()
        };
        Ok(Host {
            settings: plan.settings(),
            plan: E::KEEPS_PLAN.then_some(plan),
            sim,
            stats,
            time: 0.0,
        })
    }

    fn name(&self) -> &'static str {
        E::NAME
    }

    fn capabilities(&self) -> Capabilities {
        E::supported()
    }

    fn settings(&self) -> &Settings {
        &self.settings
    }

    fn mass_sums(&mut self) -> Result<MassSums, BackendError> {
        if let Some(plan) = self.plan.clone() {
            let (x, d) = self.read_state()?;
            return Ok(MassSums::of(&plan, &x, &d)?);
        }
        let (h, g) = (self.settings.h(), self.settings.gravity());
        dispatch!(&mut self.sim, s => s.mass_sums(h, g)).ok_or_else(|| BackendError::Unsupported {
            backend: E::NAME,
            option: "mass sums (this backend's state does not compute them)".into(),
        })
    }

    fn step(&mut self, steps: u32) -> Result<(), BackendError> {
        let substeps = self.settings.substeps();
        self.stats = dispatch!(&mut self.sim, s => {
            s.begin_step();
            let mut stats = run_steps(substeps, steps, |st| s.substep(st));
            s.end_step(&mut stats);
            stats.grid_bytes = s.grid_bytes();
            stats.state_bytes = s.state_bytes();
            stats
        });
        self.time += self.settings.dt() * steps as f64;
        Ok(())
    }

    fn read_positions(&mut self, out: &mut [DVec3]) -> Result<(), BackendError> {
        self.read(Field::Positions, out)
    }

    fn read_displacements(&mut self, out: &mut [DVec3]) -> Result<(), BackendError> {
        self.read(Field::Displacements, out)
    }

    fn set_kinematic(&mut self, targets: &[(u32, DVec3)]) -> Result<(), BackendError> {
        match &self.plan {
            Some(plan) => check_kinematic(plan, targets)?,
            None => {
                let sim = &mut self.sim;
                self.settings.check_kinematic(targets, |i| {
                    dispatch!(&mut *sim, s => s.inv_mass(i)).unwrap_or(f64::NAN)
                })?
            }
        }
        dispatch!(&mut self.sim, s => s.set_kinematic(targets));
        Ok(())
    }

    fn read_stats(&mut self) -> Result<StepStats, BackendError> {
        Ok(self.stats.clone())
    }

    fn time(&self) -> f64 {
        self.time
    }

    fn write_state(
        &mut self,
        positions: &[DVec3],
        displacements: &[DVec3],
    ) -> Result<(), BackendError> {
        match &self.plan {
            Some(plan) => check_state(plan, positions, displacements)?,
            None => self.settings.check_state(positions, displacements)?,
        }
        dispatch!(&mut self.sim, s => s.write_state(positions, displacements));
        Ok(())
    }

    fn set_time(&mut self, time: f64) -> Result<(), BackendError> {
        check_time(time)?;
        self.time = time;
        Ok(())
    }
}
