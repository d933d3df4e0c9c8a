//! The library chooses the settings: [`tune`] runs a short calibration of
//! the user's own scene on the user's backend over the solver's
//! speed/accuracy knobs — substeps, iterations, order, averaging — and
//! returns the cheapest settings that meet a [`Target`], with the figures
//! measured.
//!
//! Cost is the machine-independent work per simulated second
//! ([`crate::metrics::Cost::work_per_s`]: pair tests, constraint projections and particle
//! integrations), so the choice is the same on every machine and in every
//! run. Candidates are tried in ascending order of a lower bound on that
//! work (the projections and integrations a setting performs whatever the
//! state, see [`Settings::work_bound`]); the search stops when the bound of
//! the next candidate is no less than the work of the best one found, so
//! the answer is the cheapest of all candidates as measured, without
//! running every one.
//!
//! ```
//! use particula_core::{scenes, tune::{Settings, Target}};
//! let rope = scenes::rope(20, 8);
//! let target = Target { max_strain: 0.01, ..Target::default() };
//! // 5 substep counts × 6 iteration counts × (Gauss–Seidel, Jacobi and
//! // coloured with and without averaging)
//! assert_eq!(Settings::candidates(&rope).len(), 5 * 6 * 5);
//! // with a backend crate (see `particula::tune`):
//! // let tuned = tune(&rope, &target, boxed::<particula_cpu::CpuBackend>)?;
//! # let _ = target;
//! ```

use crate::metrics::{run_measured, RunOptions, RunResult};
use crate::plan::{Plan, SceneError};
use crate::scene::{Order, Scene};
use crate::{Backend, BackendError};

/// What [`tune`] and [`Target::run`] create backends with: a function from
/// a plan to a boxed backend ([`boxed`] makes one from a backend type).
pub type BackendFactory<'a> = dyn Fn(&Plan) -> Result<Box<dyn Backend>, BackendError> + 'a;

/// The accuracy a user asks for. Every bound defaults to infinity (no
/// bound); a run that is not [`crate::metrics::Stability::Stable`] never
/// meets a target.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Target {
    /// Largest bar strain |L − L0| / L0 over the run.
    pub max_strain: f64,
    /// Largest penetration, overlap / smaller radius, over the run.
    pub max_penetration: f64,
    /// Largest collider violation over the run (m).
    pub max_collider_violation: f64,
    /// Largest anchor or guide error over the run (m).
    pub max_anchor_error: f64,
    /// Largest RMS speed of free particles at the end (m/s): how still a
    /// pile must be.
    pub max_residual_speed: f64,
    /// Simulated seconds of each calibration run (default 1). The maxima
    /// are over this window only: choose one that contains the scene's
    /// worst moment (a swing, an impact, a pile still settling), or the
    /// settings may miss the target later in a longer run.
    pub duration: f64,
}

impl Default for Target {
    fn default() -> Self {
        Target {
            max_strain: f64::INFINITY,
            max_penetration: f64::INFINITY,
            max_collider_violation: f64::INFINITY,
            max_anchor_error: f64::INFINITY,
            max_residual_speed: f64::INFINITY,
            duration: 1.0,
        }
    }
}

impl Target {
    /// Whether a measured run meets every bound (and is stable).
    pub fn met_by(&self, r: &RunResult) -> bool {
        let s = &r.summary;
        s.stability.is_stable()
            && s.strain_max <= self.max_strain
            && s.penetration_max <= self.max_penetration
            && s.collider_violation_max <= self.max_collider_violation
            && s.anchor_error_max <= self.max_anchor_error
            && s.residual_speed <= self.max_residual_speed
    }

    /// Runs `scene` with `settings` for `duration` simulated seconds on a
    /// backend from `backend`, measuring every step (the calibration run,
    /// also the check of a result run for longer).
    pub fn run(
        &self,
        scene: &Scene,
        settings: &Settings,
        duration: f64,
        backend: &BackendFactory,
    ) -> Result<RunResult, BackendError> {
        let plan = settings.apply(scene).validate()?;
        let steps = (duration / plan.scene().solver.dt).ceil().max(1.0) as u32;
        let mut b = backend(&plan)?;
        run_measured(
            b.as_mut(),
            &plan,
            &RunOptions {
                steps,
                sample_every: 1,
                at_rest: self.max_residual_speed.is_finite(),
                keep: false,
            },
            None,
        )
    }

    /// Whether figures so far already exceed a bound that can only grow
    /// (the maxima; the residual speed is an end-of-run figure).
    fn exceeded(&self, s: &crate::metrics::Summary) -> bool {
        s.strain_max > self.max_strain
            || s.penetration_max > self.max_penetration
            || s.collider_violation_max > self.max_collider_violation
            || s.anchor_error_max > self.max_anchor_error
    }

    /// One calibration run of [`tune`]: as [`Target::run`] over
    /// [`Target::duration`], stopped the step the run fails or exceeds a
    /// bound ([`Summary::samples`](crate::metrics::Summary::samples) says
    /// how far it went).
    fn calibrate(
        &self,
        scene: &Scene,
        settings: &Settings,
        backend: &BackendFactory,
    ) -> Result<RunResult, BackendError> {
        use crate::metrics::{Cost, Tracker};
        let plan = settings.apply(scene).validate()?;
        let steps = (self.duration / plan.scene().solver.dt).ceil().max(1.0) as u32;
        let mut b = backend(&plan)?;
        let mut tracker = Tracker::new(&plan, self.max_residual_speed.is_finite())?;
        let mut cost = Cost::default();
        let n = plan.len();
        let (mut x, mut d) = (vec![glam::DVec3::ZERO; n], vec![glam::DVec3::ZERO; n]);
        let t0 = b.time();
        for _ in 0..steps {
            let clock = std::time::Instant::now();
            b.step(1)?;
            b.read_positions(&mut x)?;
            b.read_displacements(&mut d)?;
            cost.compute_ms += clock.elapsed().as_secs_f64() * 1e3;
            cost.add(&plan, &b.read_stats()?);
            tracker.add(&plan, b.time() - t0, &x, &d, None)?;
            if tracker.failed() || self.exceeded(tracker.summary()) {
                break;
            }
        }
        Ok(RunResult {
            summary: tracker.finish(),
            cost,
            trajectory: Vec::new(),
        })
    }

    fn check(&self) -> Result<(), SceneError> {
        let fields = [
            ("max_strain", self.max_strain),
            ("max_penetration", self.max_penetration),
            ("max_collider_violation", self.max_collider_violation),
            ("max_anchor_error", self.max_anchor_error),
            ("max_residual_speed", self.max_residual_speed),
        ];
        for (field, v) in fields {
            if v.is_nan() || v < 0.0 {
                return Err(target_error(field, v, "must be >= 0 (infinity: no bound)"));
            }
        }
        if !(self.duration.is_finite() && self.duration > 0.0) {
            return Err(target_error(
                "duration",
                self.duration,
                "must be finite and > 0",
            ));
        }
        Ok(())
    }
}

fn target_error(field: &str, v: f64, rule: &str) -> SceneError {
    SceneError::new(
        crate::plan::Item::Solver,
        None,
        format!("target.{field}"),
        v,
        rule,
    )
}

/// The speed/accuracy knobs [`tune`] chooses (the scene's dt, ω and
/// precision are kept).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Settings {
    /// Substeps per step.
    pub substeps: u32,
    /// Relaxation iterations per substep.
    pub iterations: u32,
    /// Relaxation order.
    pub order: Order,
    /// Constraint averaging (Jacobi stages only).
    pub averaging: bool,
}

impl Settings {
    /// Substep counts tried.
    pub const SUBSTEPS: [u32; 5] = [1, 2, 4, 8, 16];
    /// Iteration counts tried.
    pub const ITERATIONS: [u32; 6] = [1, 2, 4, 8, 16, 32];

    /// `scene` with these settings.
    pub fn apply(&self, scene: &Scene) -> Scene {
        let mut s = scene.clone();
        s.solver.substeps = Some(self.substeps);
        s.solver.iterations = Some(self.iterations);
        s.solver.order = self.order;
        s.solver.averaging = self.averaging;
        s
    }

    /// Every candidate for `scene`: substeps × iterations × order, with and
    /// without averaging for the Jacobi orders. The coloured order differs
    /// from Jacobi only in bars, so it is a candidate only with bars; and
    /// averaging only matters where a particle has several corrections of a
    /// Jacobi stage, which every candidate scene may have.
    pub fn candidates(scene: &Scene) -> Vec<Settings> {
        let mut out = Vec::new();
        for substeps in Self::SUBSTEPS {
            for iterations in Self::ITERATIONS {
                for order in Order::ALL {
                    if order == Order::Coloured && scene.bars.is_empty() {
                        continue;
                    }
                    let averaging: &[bool] = if order == Order::GaussSeidel {
                        &[scene.solver.averaging]
                    } else {
                        &[false, true]
                    };
                    for &averaging in averaging {
                        out.push(Settings {
                            substeps,
                            iterations,
                            order,
                            averaging,
                        });
                    }
                }
            }
        }
        out
    }

    /// A lower bound on [`crate::metrics::Cost::work_per_s`] of these settings on `scene`:
    /// the integrations and the bar, anchor, guide and collider projections
    /// every substep and iteration performs whatever the state (pair tests
    /// and contacts only add to it).
    pub fn work_bound(&self, scene: &Scene) -> f64 {
        let n = scene.len() as f64;
        let per_iteration = (scene.bars.len() + scene.anchors.len() + scene.guides.len()) as f64
            + n * scene.colliders.len() as f64;
        let s = self.substeps as f64;
        (s * n + s * self.iterations as f64 * per_iteration) / scene.solver.dt
    }
}

/// One calibration run.
#[derive(Clone, Debug)]
pub struct Trial {
    /// The settings tried.
    pub settings: Settings,
    /// What was measured, or why it was not run (an unsupported order).
    pub outcome: Result<RunResult, String>,
    /// Whether it met the target.
    pub met: bool,
}

/// The result of [`tune`].
#[derive(Clone, Debug)]
pub struct Tuned {
    /// The cheapest settings that meet the target.
    pub settings: Settings,
    /// The scene with them applied.
    pub scene: Scene,
    /// Its calibration figures.
    pub figures: RunResult,
    /// Every calibration run, in the order tried.
    pub trials: Vec<Trial>,
}

impl Tuned {
    /// Trials that were measured and cost less than the chosen settings
    /// (none of them met the target).
    pub fn cheaper(&self) -> impl Iterator<Item = (&Settings, &RunResult)> {
        let w = self.figures.cost.work_per_s();
        self.trials.iter().filter_map(move |t| match &t.outcome {
            Ok(r) if r.cost.work_per_s() < w => Some((&t.settings, r)),
            _ => None,
        })
    }
}

/// Why [`tune`] found nothing.
#[derive(Debug, thiserror::Error)]
pub enum TuneError {
    /// The scene or target is invalid.
    #[error(transparent)]
    Scene(#[from] SceneError),
    /// The backend failed (other than an unsupported option, which is
    /// skipped).
    #[error(transparent)]
    Backend(#[from] BackendError),
    /// No candidate met the target.
    #[error("no settings up to {max_substeps} substeps × {max_iterations} iterations meet the target ({tried} calibration runs; {unsupported} not run: unsupported by the backend)")]
    Unreachable {
        /// Calibration runs measured.
        tried: usize,
        /// Candidates the backend does not support.
        unsupported: usize,
        /// Largest substep count tried.
        max_substeps: u32,
        /// Largest iteration count tried.
        max_iterations: u32,
        /// Every calibration run.
        trials: Vec<Trial>,
    },
}

/// Boxes a backend type's constructor, for [`tune`]'s factory argument:
/// `tune(&scene, &target, boxed::<CpuBackend>)`.
pub fn boxed<B: Backend + 'static>(plan: &Plan) -> Result<Box<dyn Backend>, BackendError> {
    Ok(Box::new(B::new(plan)?))
}

/// How [`tune_with`] runs its calibration.
#[derive(Clone, Copy)]
pub struct Tuning<'a> {
    /// Calibration runs at a time, each on its own thread with its own
    /// backend (1: one after another). More than one only pays with a
    /// backend that uses one core (`cpu`); a parallel backend already uses
    /// them all.
    pub threads: usize,
    /// Called after every calibration run with (runs finished, candidates
    /// in all); the search usually stops long before the last candidate.
    pub progress: Option<&'a (dyn Fn(usize, usize) + Sync)>,
}

impl Default for Tuning<'_> {
    fn default() -> Self {
        Tuning {
            threads: 1,
            progress: None,
        }
    }
}

/// Runs a calibration of `scene` (its dt, ω, precision, forces and items
/// kept) on backends made by `backend` and returns the settings of least
/// machine-independent work per simulated second that meet `target` over
/// [`Target::duration`] simulated seconds, with the measured figures.
/// Candidates the backend does not support ([`BackendError::Unsupported`])
/// are skipped and listed; other backend errors are returned. One
/// calibration run at a time: [`tune_with`] runs several in parallel.
pub fn tune<F>(scene: &Scene, target: &Target, backend: F) -> Result<Tuned, TuneError>
where
    F: Fn(&Plan) -> Result<Box<dyn Backend>, BackendError> + Sync,
{
    tune_with(scene, target, backend, &Tuning::default())
}

/// [`tune`] with [`Tuning`] options. Each calibration run stops the step
/// it exceeds a bound of the target (the maxima over a run only grow, so
/// it cannot meet the target later), so only candidates that keep passing
/// run the whole [`Target::duration`]. With several threads, candidates
/// are taken in the same ascending order of [`Settings::work_bound`] and
/// each checks the stop rule against the best found so far; the answer is
/// the same as with one (the measured work of given settings is
/// deterministic, ties go to the earlier candidate), only more candidates
/// past the stop may have been run.
pub fn tune_with<F>(
    scene: &Scene,
    target: &Target,
    backend: F,
    tuning: &Tuning,
) -> Result<Tuned, TuneError>
where
    F: Fn(&Plan) -> Result<Box<dyn Backend>, BackendError> + Sync,
{
    use std::sync::atomic::{AtomicUsize, Ordering};
    use std::sync::Mutex;
    target.check()?;
    scene.validate()?;
    let mut candidates = Settings::candidates(scene);
    // Stable sort: ties keep fewer substeps first, Gauss–Seidel first.
    candidates.sort_by(|a, b| a.work_bound(scene).total_cmp(&b.work_bound(scene)));
    let total = candidates.len();
    let next = AtomicUsize::new(0);
    let finished = AtomicUsize::new(0);
    // The best met (work per s, candidate index), and every run's result.
    let best: Mutex<Option<(f64, usize)>> = Mutex::new(None);
    let results: Mutex<Vec<(usize, Trial)>> = Mutex::new(Vec::new());
    let failure: Mutex<Option<BackendError>> = Mutex::new(None);
    let worker = || loop {
        if failure.lock().expect("not poisoned").is_some() {
            return;
        }
        let k = next.fetch_add(1, Ordering::SeqCst);
        let Some(settings) = candidates.get(k).copied() else {
            return;
        };
        let bound = settings.work_bound(scene);
        if best
            .lock()
            .expect("not poisoned")
            .is_some_and(|(w, _)| bound >= w)
        {
            // Candidates are in ascending bound: every later one is
            // no cheaper either.
            return;
        }
        let trial = match target.calibrate(scene, &settings, &backend) {
            Ok(r) => {
                let met = target.met_by(&r);
                if met {
                    let w = r.cost.work_per_s();
                    let mut b = best.lock().expect("not poisoned");
                    if b.is_none_or(|(bw, bk)| (w, k) < (bw, bk)) {
                        *b = Some((w, k));
                    }
                }
                Trial {
                    settings,
                    outcome: Ok(r),
                    met,
                }
            }
            Err(BackendError::Unsupported { option, .. }) => Trial {
                settings,
                outcome: Err(format!("not run: unsupported {option}")),
                met: false,
            },
            Err(e) => {
                *failure.lock().expect("not poisoned") = Some(e);
                return;
            }
        };
        results.lock().expect("not poisoned").push((k, trial));
        let done = finished.fetch_add(1, Ordering::SeqCst) + 1;
        if let Some(p) = tuning.progress {
            p(done, total);
        }
    };
    let threads = tuning.threads.max(1);
    if threads == 1 {
        worker();
    } else {
        std::thread::scope(|s| {
            for _ in 0..threads {
                s.spawn(worker);
            }
        });
    }
    if let Some(e) = failure.into_inner().expect("not poisoned") {
        return Err(e.into());
    }
    let mut results = results.into_inner().expect("not poisoned");
    results.sort_by_key(|(k, _)| *k);
    let best_k = best.into_inner().expect("not poisoned").map(|(_, k)| k);
    let best = best_k.and_then(|bk| results.iter().position(|(k, _)| *k == bk));
    let trials: Vec<Trial> = results.into_iter().map(|(_, t)| t).collect();
    match best {
        Some(i) => {
            let t = &trials[i];
            let (settings, figures) = (t.settings, t.outcome.clone().expect("measured"));
            Ok(Tuned {
                settings,
                scene: settings.apply(scene),
                figures,
                trials,
            })
        }
        None => Err(TuneError::Unreachable {
            tried: trials.iter().filter(|t| t.outcome.is_ok()).count(),
            unsupported: trials.iter().filter(|t| t.outcome.is_err()).count(),
            max_substeps: *Settings::SUBSTEPS.last().expect("non-empty"),
            max_iterations: *Settings::ITERATIONS.last().expect("non-empty"),
            trials,
        }),
    }
}
