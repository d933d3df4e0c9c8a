//! The speed/accuracy sweep (`cargo run -p particula-benches --release
//! --bin trade`): every scene of [`scenes`] run over the solver's knobs —
//! substeps, iterations, order, ω, averaging, precision, grid strategy —
//! on every compiled backend, each run measured by
//! [`particula_core::metrics::run_measured`] against a reference
//! trajectory or the analytic answer; one CSV row per run ([`csv`]), SVG
//! charts of error against cost with the Pareto front ([`charts`]) and the
//! findings of TRADE.md computed from the rows ([`findings`]).

pub mod charts;
pub mod csv;
pub mod findings;
pub mod scenes;

use particula_core::glam::DVec3;
use particula_core::metrics::{run_measured, RunOptions, RunResult};
use particula_core::{Backend, BackendError, GridStrategy, Order, Plan, Precision, Scene};
use scenes::{Reference, SceneId, SweepScene};
use std::collections::BTreeMap;

/// A backend of the sweep: an entry of the facade's registry
/// ([`particula::REGISTRY`], compared and ordered by its place there).
#[derive(Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct BackendId(usize);

impl std::fmt::Debug for BackendId {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl BackendId {
    /// Every backend compiled into this build.
    pub fn all() -> Vec<BackendId> {
        particula::compiled_backends()
            .into_iter()
            .filter_map(BackendId::parse)
            .collect()
    }

    /// The registry entry called `name`, for the sweep's own choices (the
    /// serial reference, the parallel runs); a name the registry lacks is
    /// a mistake in this file.
    pub fn named(name: &str) -> BackendId {
        BackendId::parse(name).unwrap_or_else(|| panic!("`{name}` is not in particula::REGISTRY"))
    }

    /// Its registry name.
    pub fn name(self) -> &'static str {
        particula::REGISTRY[self.0].0
    }

    /// The backend named `s` (compiled in or not).
    pub fn parse(s: &str) -> Option<BackendId> {
        particula::REGISTRY
            .iter()
            .position(|(name, _)| *name == s)
            .map(BackendId)
    }

    /// Creates this backend for `plan` (through [`particula::backend`]; a
    /// backend not compiled in is [`BackendError::Unsupported`]).
    pub fn create(self, plan: &Plan) -> Result<Box<dyn Backend>, BackendError> {
        match particula::backend(self.name(), plan) {
            Ok(b) => Ok(b),
            Err(particula::ChooseError::Backend(e)) => Err(e),
            Err(e) => Err(BackendError::Unsupported {
                backend: self.name(),
                option: e.to_string(),
            }),
        }
    }
}

/// The knobs of one run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Knobs {
    /// The backend.
    pub backend: BackendId,
    /// Relaxation order (always named explicitly).
    pub order: Order,
    /// Substeps per step.
    pub substeps: u32,
    /// Iterations per substep.
    pub iterations: u32,
    /// ω of the Jacobi stages.
    pub omega: f64,
    /// Constraint averaging of the Jacobi stages.
    pub averaging: bool,
    /// State precision.
    pub precision: Precision,
    /// Grid strategy (piles only).
    pub strategy: GridStrategy,
}

impl Knobs {
    /// `scene` with these knobs.
    pub fn apply(&self, scene: &Scene) -> Scene {
        let mut s = scene.clone();
        let v = &mut s.solver;
        v.order = self.order;
        v.substeps = Some(self.substeps);
        v.iterations = Some(self.iterations);
        v.omega = self.omega;
        v.averaging = self.averaging;
        v.precision = self.precision;
        s.collisions.strategy = self.strategy;
        s
    }
}

/// Lower-case name of an order (`gauss-seidel`, `jacobi`, `coloured`): the
/// scene files' name, [`Order::name`].
pub fn order_name(o: Order) -> &'static str {
    o.name()
}

/// Lower-case name of a grid strategy (`linked`, `multi`, `sorted`): the
/// scene files' name, [`GridStrategy::name`].
pub fn strategy_name(s: GridStrategy) -> &'static str {
    s.name()
}

/// Substep counts beyond the main grid run on the projectile and the
/// pendulum (Gauss–Seidel, 1 iteration, f32 and f64) for finding (d).
pub const PRECISION_SUBSTEPS: [u32; 4] = [32, 64, 128, 256];

/// What the sweep runs.
#[derive(Clone, Debug, PartialEq)]
pub struct Config {
    /// Scenes to run.
    pub scenes: Vec<SceneId>,
    /// Backends to run (GPU runs are a small subset unless `gpu_all`).
    pub backends: Vec<BackendId>,
    /// Substep counts of the main grid.
    pub substeps: Vec<u32>,
    /// Iteration counts of the main grid.
    pub iterations: Vec<u32>,
    /// ω values tried besides 1 (Jacobi orders, a few settings).
    pub omegas: Vec<f64>,
    /// Run the GPU backend on every run the CPU backends make instead of
    /// a subset (on a software adapter: slow).
    pub gpu_all: bool,
    /// Largest substeps × iterations on the piles (their runs cost ~10⁴
    /// contacts per iteration).
    pub pile_max_sweeps: u32,
    /// Largest substeps × iterations on the 64² cloth (1.6·10⁴ bars per
    /// sweep).
    pub cloth_max_sweeps: u32,
    /// Particles of the piles.
    pub pile_n: u32,
    /// Scale factor on every scene's run length (1 = the default steps).
    pub duration: f64,
}

impl Default for Config {
    /// The default sweep: every scene, every backend, substeps
    /// {1, 2, 4, 8, 16} × iterations {1, 2, 4, 8, 16, 32} (piles up to
    /// 8 sweeps per step, the 64² cloth up to 64), ω ∈ {1, 1.5}.
    fn default() -> Self {
        Config {
            scenes: SceneId::ALL.to_vec(),
            backends: BackendId::all(),
            substeps: vec![1, 2, 4, 8, 16],
            iterations: vec![1, 2, 4, 8, 16, 32],
            omegas: vec![1.5],
            gpu_all: false,
            pile_max_sweeps: 8,
            cloth_max_sweeps: 64,
            pile_n: 10_000,
            duration: 1.0,
        }
    }
}

impl Config {
    /// The largest substeps × iterations of the main grid on scene `id`.
    pub fn max_sweeps(&self, id: SceneId) -> u32 {
        match id {
            SceneId::PileShallow
            | SceneId::PileDeep
            | SceneId::GranularBox
            | SceneId::GranularBoxFriction => self.pile_max_sweeps,
            SceneId::Cloth64 => self.cloth_max_sweeps,
            _ => u32::MAX,
        }
    }
}

/// One planned run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RunSpec {
    /// The scene.
    pub scene: SceneId,
    /// The knobs.
    pub knobs: Knobs,
}

/// Every run of `config`, scene by scene (duplicates removed).
pub fn plan_runs(config: &Config) -> Vec<RunSpec> {
    let mut out: Vec<RunSpec> = Vec::new();
    let has = |b: BackendId| config.backends.contains(&b);
    for &id in &config.scenes {
        let mut push = |knobs: Knobs| {
            let spec = RunSpec { scene: id, knobs };
            if has(knobs.backend) && !out.contains(&spec) {
                out.push(spec);
            }
        };
        let base = Knobs {
            backend: BackendId::named("cpu"),
            order: Order::GaussSeidel,
            substeps: 1,
            iterations: 1,
            omega: 1.0,
            averaging: true,
            precision: Precision::F32,
            strategy: GridStrategy::SortedCells,
        };
        let grid: Vec<(u32, u32)> = match id {
            // Nothing to relax: the iterations do nothing.
            SceneId::Projectile => config.substeps.iter().map(|&s| (s, 1)).collect(),
            // 4·10⁵ bars per sweep: a corner of the grid.
            SceneId::Cloth256 => vec![(1, 4), (1, 16), (4, 4), (4, 1), (16, 1)],
            _ => {
                let mut g = Vec::new();
                for &s in &config.substeps {
                    for &i in &config.iterations {
                        if s * i <= config.max_sweeps(id) {
                            g.push((s, i));
                        }
                    }
                }
                g
            }
        };
        let relaxes = id != SceneId::Projectile;
        let bars = matches!(id, SceneId::Rope | SceneId::Cloth64 | SceneId::Cloth256);
        let mut orders = vec![(Order::GaussSeidel, true)];
        if relaxes {
            orders.push((Order::Jacobi, true));
            orders.push((Order::Jacobi, false));
        }
        if bars {
            orders.push((Order::Coloured, true));
            orders.push((Order::Coloured, false));
        }
        let big = id == SceneId::Cloth256;
        // The main grid: every order and averaging, f32, serial (the
        // 256² cloth on rayon only, and without Gauss–Seidel: serial
        // sweeps of 4·10⁵ bars are the slow corner).
        for &(substeps, iterations) in &grid {
            for &(order, averaging) in &orders {
                if big && order == Order::GaussSeidel {
                    continue;
                }
                let k = Knobs {
                    order,
                    substeps,
                    iterations,
                    averaging,
                    backend: if big {
                        BackendId::named("rayon")
                    } else {
                        BackendId::named("cpu")
                    },
                    ..base
                };
                push(k);
                // The parallel backends run the Jacobi orders; results are
                // bit-identical to serial in Jacobi, so rayon is run for the
                // averaged ones (on the piles a few): the time is the
                // question.
                let pile_point = [(1, 1), (4, 1), (4, 2), (8, 1)].contains(&(substeps, iterations));
                if order != Order::GaussSeidel && averaging && !big && (!id.is_pile() || pile_point)
                {
                    push(Knobs {
                        backend: BackendId::named("rayon"),
                        ..k
                    });
                }
                let small = matches!(id, SceneId::Rope | SceneId::Cloth64)
                    && [(1, 16), (4, 4), (16, 1)].contains(&(substeps, iterations));
                if order != Order::GaussSeidel && averaging && (config.gpu_all || small) {
                    push(Knobs {
                        backend: BackendId::named("gpu"),
                        ..k
                    });
                }
                // f64: Gauss–Seidel and averaged Jacobi on the scenes with
                // a trajectory reference (finding d).
                if !id.is_pile() && !big && averaging && order != Order::Coloured {
                    push(Knobs {
                        precision: Precision::F64,
                        ..k
                    });
                }
            }
        }
        // Finding (d): where f32's rounding overtakes the discretisation
        // error, the small scenes at many more substeps.
        if matches!(id, SceneId::Projectile | SceneId::Pendulum) {
            for substeps in PRECISION_SUBSTEPS {
                for precision in [Precision::F32, Precision::F64] {
                    push(Knobs {
                        substeps,
                        iterations: 1,
                        precision,
                        ..base
                    });
                }
            }
        }
        // ω: over-relaxed Jacobi on a few settings.
        if relaxes && !big {
            for &omega in &config.omegas {
                for &(substeps, iterations) in &[(1u32, 4u32), (1, 16), (4, 4)] {
                    if substeps * iterations > config.max_sweeps(id) {
                        continue;
                    }
                    for averaging in [true, false] {
                        push(Knobs {
                            order: Order::Jacobi,
                            substeps,
                            iterations,
                            omega,
                            averaging,
                            ..base
                        });
                    }
                }
            }
        }
        // What a backend lacks is a row too, marked not run: Gauss–Seidel
        // on the parallel backends, f64 on the GPU.
        if matches!(id, SceneId::Rope | SceneId::Cloth64) {
            for backend in [BackendId::named("rayon"), BackendId::named("gpu")] {
                push(Knobs {
                    backend,
                    substeps: 4,
                    iterations: 4,
                    ..base
                });
            }
            push(Knobs {
                backend: BackendId::named("gpu"),
                order: Order::Jacobi,
                substeps: 4,
                iterations: 4,
                precision: Precision::F64,
                ..base
            });
        }
        // Grid strategies on the shallow pile, at the scene's default
        // setting (serial: the strategies differ in the search, not in
        // the contacts found).
        if id == SceneId::PileShallow {
            for strategy in GridStrategy::ALL {
                push(Knobs {
                    order: Order::Jacobi,
                    substeps: 4,
                    iterations: 2,
                    strategy,
                    ..base
                });
            }
        }
        if id.is_pile() && (config.gpu_all || id == SceneId::PileShallow) {
            push(Knobs {
                backend: BackendId::named("gpu"),
                order: Order::Jacobi,
                substeps: 4,
                iterations: 2,
                ..base
            });
        }
    }
    out
}

/// How a run ended.
#[derive(Clone, Debug, PartialEq)]
pub enum Outcome {
    /// Measured.
    Ran(RunResult),
    /// Not run: the backend lacks an option, or has no device (the reason).
    NotRun(String),
    /// The backend failed (the message).
    Failed(String),
}

/// One row of the CSV.
#[derive(Clone, Debug, PartialEq)]
pub struct Row {
    /// The run.
    pub spec: RunSpec,
    /// Particles.
    pub n: usize,
    /// Steps run (of dt = 1/60 s).
    pub steps: u32,
    /// What the trajectory error is against (`run 64x64`, `analytic`, `none`).
    pub reference: String,
    /// The scene's length scale (m) for relative errors.
    pub scale: f64,
    /// The result.
    pub outcome: Outcome,
}

impl Row {
    /// The measured result, if it ran.
    pub fn result(&self) -> Option<&RunResult> {
        match &self.outcome {
            Outcome::Ran(r) => Some(r),
            _ => None,
        }
    }
    /// Largest trajectory error over samples divided by the scene's scale.
    pub fn rel_error(&self) -> Option<f64> {
        let r = self.result()?;
        r.summary.trajectory.map(|t| t.max / self.scale)
    }
}

/// Reference trajectories, one per scene that has one.
pub type References = BTreeMap<SceneId, Vec<Vec<DVec3>>>;

/// The run options of a scene (its steps scaled by `duration`).
pub fn options(s: &SweepScene, duration: f64, keep: bool) -> RunOptions {
    RunOptions {
        steps: ((s.steps as f64 * duration).round() as u32).max(1),
        sample_every: s.sample_every,
        at_rest: s.id.at_rest(),
        keep,
    }
}

/// The reference trajectory of `s` at the sample times of its runs.
pub fn reference(s: &SweepScene, duration: f64) -> Result<Option<Vec<Vec<DVec3>>>, BackendError> {
    let opts = options(s, duration, true);
    match s.reference {
        Reference::None => Ok(None),
        Reference::Analytic => Ok(scenes::analytic(
            s.id,
            &s.scene,
            &opts.sample_times(s.scene.solver.dt),
        )),
        Reference::Run {
            substeps,
            iterations,
        } => {
            let k = Knobs {
                backend: BackendId::named("cpu"),
                order: Order::GaussSeidel,
                substeps,
                iterations,
                omega: 1.0,
                averaging: true,
                precision: Precision::F64,
                strategy: s.scene.collisions.strategy,
            };
            let plan = k.apply(&s.scene).validate()?;
            let mut b = particula_cpu::CpuBackend::new(&plan)?;
            Ok(Some(run_measured(&mut b, &plan, &opts, None)?.trajectory))
        }
    }
}

/// The `reference` column: `run SxI`, `analytic` or `none`.
pub fn reference_name(r: Reference) -> String {
    match r {
        Reference::None => "none".into(),
        Reference::Analytic => "analytic".into(),
        Reference::Run {
            substeps,
            iterations,
        } => format!("run {substeps}x{iterations}"),
    }
}

/// Runs one spec.
pub fn run_one(
    spec: &RunSpec,
    s: &SweepScene,
    reference: Option<&[Vec<DVec3>]>,
    duration: f64,
) -> Row {
    let outcome = (|| {
        let plan = match spec.knobs.apply(&s.scene).validate() {
            Ok(p) => p,
            Err(e) => return Outcome::Failed(e.to_string()),
        };
        let mut b = match spec.knobs.backend.create(&plan) {
            Ok(b) => b,
            Err(e @ (BackendError::Unsupported { .. } | BackendError::NoDevice { .. })) => {
                return Outcome::NotRun(e.to_string())
            }
            Err(e) => return Outcome::Failed(e.to_string()),
        };
        match run_measured(b.as_mut(), &plan, &options(s, duration, false), reference) {
            Ok(r) => Outcome::Ran(r),
            Err(e) => Outcome::Failed(e.to_string()),
        }
    })();
    Row {
        spec: *spec,
        n: s.scene.len(),
        steps: options(s, duration, false).steps,
        reference: reference_name(s.reference),
        scale: s.scale,
        outcome,
    }
}

/// Runs the sweep: references first, then every run of [`plan_runs`];
/// `progress(done, total, label)` is called before each run.
pub fn sweep(config: &Config, mut progress: impl FnMut(usize, usize, &str)) -> Vec<Row> {
    let specs = plan_runs(config);
    let mut ids: Vec<SceneId> = Vec::new();
    for spec in &specs {
        if !ids.contains(&spec.scene) {
            ids.push(spec.scene);
        }
    }
    let total = specs.len() + ids.len();
    let mut built: BTreeMap<SceneId, SweepScene> = BTreeMap::new();
    let mut refs: References = BTreeMap::new();
    for (k, &id) in ids.iter().enumerate() {
        progress(k, total, &format!("{} reference", id.name()));
        let s = scenes::build(id, config.pile_n);
        match reference(&s, config.duration) {
            Ok(Some(r)) => {
                refs.insert(id, r);
            }
            Ok(None) => {}
            Err(e) => eprintln!("{}: reference failed: {e}", id.name()),
        }
        built.insert(id, s);
    }
    specs
        .iter()
        .enumerate()
        .map(|(k, spec)| {
            progress(ids.len() + k, total, &label(spec));
            run_one(
                spec,
                &built[&spec.scene],
                refs.get(&spec.scene).map(Vec::as_slice),
                config.duration,
            )
        })
        .collect()
}

/// A short label of a run for the progress bar.
pub fn label(spec: &RunSpec) -> String {
    let k = &spec.knobs;
    format!(
        "{} {} {} {}x{} ω{} avg={} {}",
        spec.scene.name(),
        k.backend.name(),
        order_name(k.order),
        k.substeps,
        k.iterations,
        k.omega,
        k.averaging,
        k.precision.name()
    )
}
