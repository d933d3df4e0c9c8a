//! Accuracy metrics, computed in f64 from state read back from
//! any backend, by code independent of every backend's grid: the contact
//! search here is a plain hash map of cells, a reference for the grids.

use crate::error::check_len;
use crate::plan::{Item, Plan, SceneError};
use crate::scene::Attribute;
use glam::DVec3;
use std::collections::HashMap;

/// Accuracy and conservation measures of one state.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Metrics {
    /// Largest bar strain |L − L0| / L0 (bars of rest length 0 use |L|).
    pub bar_strain_max: f64,
    /// RMS bar strain.
    pub bar_strain_rms: f64,
    /// Largest anchor error | |x − p| − distance | (m).
    pub anchor_error_max: f64,
    /// Largest guide error (m).
    pub guide_error_max: f64,
    /// Overlapping particle pairs.
    pub contacts: usize,
    /// Largest overlap / smaller radius over overlapping pairs.
    pub penetration_max: f64,
    /// Mean overlap / smaller radius over overlapping pairs (0 without).
    pub penetration_mean: f64,
    /// Largest collider violation (m): how far a particle is inside a collider.
    pub collider_violation_max: f64,
    /// Kinetic energy Σ ½ m |d/h|² over free particles (J): at the half
    /// substep t − h/2, where d/h is the velocity (docs/MODEL.md §2.1).
    pub kinetic: f64,
    /// Potential energy Σ −m g·(x − d/2) over free particles (J): at the
    /// same half substep as [`Metrics::kinetic`], so that their sum is
    /// constant for exact free fall (docs/MODEL.md §2.3).
    pub potential: f64,
    /// Momentum Σ m d/h over free particles (kg·m/s).
    pub momentum: DVec3,
    /// Largest speed |d| / h (m/s).
    pub max_speed: f64,
    /// Whether every position and displacement is finite.
    pub finite: bool,
}

impl Metrics {
    /// Kinetic plus potential energy.
    pub fn energy(&self) -> f64 {
        self.kinetic + self.potential
    }
}

pub use crate::sums::{max_nan, MassSums};

/// Every overlapping pair (i < j, |x_i − x_j| < r_i + r_j), sorted, found
/// with a hash map of cells of edge 2·max radius. A reference contact set
/// independent of the backends' grids. A per-particle `radius` whose length
/// differs from `x`'s, or more than `u32::MAX` positions, is an error.
pub fn contact_pairs(x: &[DVec3], radius: &Attribute) -> Result<Vec<(u32, u32)>, SceneError> {
    let n = x.len();
    if let Attribute::PerParticle(r) = radius {
        check_len("radius", r.len(), n)?;
    }
    if n > u32::MAX as usize {
        return Err(SceneError::new(
            Item::Scene,
            None,
            "positions",
            n,
            "at most u32::MAX positions (indices are u32)",
        ));
    }
    let rmax = (0..n).map(|i| radius.get(i)).fold(0.0, f64::max);
    if n < 2 || !(rmax > 0.0 && rmax.is_finite()) {
        return Ok(Vec::new());
    }
    let inv = 1.0 / (2.0 * rmax);
    let key = |p: DVec3| {
        let c = (p * inv).floor();
        (c.x as i64, c.y as i64, c.z as i64)
    };
    let mut cells: HashMap<(i64, i64, i64), Vec<u32>> = HashMap::new();
    for (i, p) in x.iter().enumerate() {
        cells.entry(key(*p)).or_default().push(i as u32);
    }
    let mut out = Vec::new();
    for (i, p) in x.iter().enumerate() {
        let (cx, cy, cz) = key(*p);
        for o in crate::grid::NEIGHBOURS {
            // Cells of coordinates beyond ±2⁶³ cells saturate; a neighbour
            // past the end does not exist (no overflow, no cell visited twice).
            let (Some(kx), Some(ky), Some(kz)) = (
                cx.checked_add(o.x as i64),
                cy.checked_add(o.y as i64),
                cz.checked_add(o.z as i64),
            ) else {
                continue;
            };
            if let Some(list) = cells.get(&(kx, ky, kz)) {
                for &j in list {
                    if (j as usize) > i {
                        let r = radius.get(i) + radius.get(j as usize);
                        if (x[j as usize] - *p).length_squared() < r * r {
                            out.push((i as u32, j));
                        }
                    }
                }
            }
        }
    }
    out.sort_unstable();
    Ok(out)
}

/// Measures a state (`x`, `d`, read back from a backend) against its plan.
/// Buffers whose length differs from the plan's particle count are an
/// error naming the buffer; non-finite state is measured (with
/// [`Metrics::finite`] false), never a panic.
pub fn measure(plan: &Plan, x: &[DVec3], d: &[DVec3]) -> Result<Metrics, SceneError> {
    check_len("positions", x.len(), plan.len())?;
    check_len("displacements", d.len(), plan.len())?;
    let s = plan.scene();
    let p = &s.particles;
    let h = plan.h();
    let mut m = Metrics {
        finite: x.iter().chain(d).all(|v| v.is_finite()),
        ..Metrics::default()
    };

    let mut sq = 0.0;
    for (b, &rest) in s.bars.iter().zip(plan.bar_rest()) {
        let l = x[b.a as usize].distance(x[b.b as usize]);
        let strain = if rest > 0.0 {
            (l - rest).abs() / rest
        } else {
            l
        };
        m.bar_strain_max = max_nan(m.bar_strain_max, strain);
        sq += strain * strain;
    }
    if !s.bars.is_empty() {
        m.bar_strain_rms = (sq / s.bars.len() as f64).sqrt();
    }
    for (a, &dist) in s.anchors.iter().zip(plan.anchor_distance()) {
        let e = (x[a.particle as usize].distance(a.point) - dist).abs();
        m.anchor_error_max = max_nan(m.anchor_error_max, e);
    }
    for g in &s.guides {
        let xi = x[g.particle as usize];
        let e = crate::math::guide_correction(xi, &g.shape, g.distance, g.particle).length();
        m.guide_error_max = max_nan(m.guide_error_max, e);
    }

    let pairs = contact_pairs(x, &p.radius)?;
    let mut pen_sum = 0.0;
    for &(i, j) in &pairs {
        let (ri, rj) = (p.radius.get(i as usize), p.radius.get(j as usize));
        let overlap = ri + rj - x[i as usize].distance(x[j as usize]);
        let pen = overlap / ri.min(rj);
        m.penetration_max = max_nan(m.penetration_max, pen);
        pen_sum += pen;
    }
    m.contacts = pairs.len();
    if !pairs.is_empty() {
        m.penetration_mean = pen_sum / pairs.len() as f64;
    }
    // A NaN position has no distance to anyone, so the pair search cannot
    // see it: the penetration of such a state is unknown, NaN.
    if x.iter().any(|v| v.is_nan()) {
        m.penetration_max = f64::NAN;
        m.penetration_mean = f64::NAN;
    }

    let mut sums = MassSums::default();
    for i in 0..p.len() {
        let r = p.radius.get(i);
        for c in &s.colliders {
            let v = crate::math::collider_correction(x[i], r, c, i as u32).length();
            m.collider_violation_max = max_nan(m.collider_violation_max, v);
        }
        sums.add(p.inv_mass.get(i), x[i], d[i], h, s.forces.gravity);
    }
    m.kinetic = sums.kinetic;
    m.potential = sums.potential;
    m.momentum = sums.momentum;
    m.max_speed = sums.max_speed;
    Ok(m)
}

/// Distance of a state's positions from a reference state's (m): the
/// trajectory error of a run against a reference run sampled at the same
/// time, or against an analytic answer.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct TrajectoryError {
    /// Largest |x_i − x_ref,i| over particles.
    pub max: f64,
    /// RMS of |x_i − x_ref,i| over particles.
    pub rms: f64,
}

/// The trajectory error of `x` against `reference` (same length, else an
/// error naming the buffer). Non-finite positions give an infinite error.
pub fn trajectory_error(x: &[DVec3], reference: &[DVec3]) -> Result<TrajectoryError, SceneError> {
    check_len("reference", reference.len(), x.len())?;
    let mut e = TrajectoryError::default();
    let mut sq = 0.0;
    for (a, b) in x.iter().zip(reference) {
        let d = a.distance(*b);
        let d = if d.is_finite() { d } else { f64::INFINITY };
        e.max = e.max.max(d);
        sq += d * d;
    }
    if !x.is_empty() {
        e.rms = (sq / x.len() as f64).sqrt();
    }
    Ok(e)
}

/// Whether a run stayed physical. A passive scene with zero restitution
/// (docs/MODEL.md §3.1) loses energy unless it starts overlapped or a
/// Jacobi pass over-corrects, so speed far beyond free fall, or a pile that should be at rest still moving, is an artefact of
/// the settings — a result to record, never a crash.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Stability {
    /// Finite, no blow-up, at rest where it should be.
    Stable,
    /// A position or displacement became NaN or infinite.
    NonFinite,
    /// A particle exceeded [`Tracker::speed_limit`]: energy came from the
    /// solver, not from gravity.
    BlowUp,
    /// A scene that should come to rest still has an RMS speed above
    /// [`Tracker::boil_speed`] at the end.
    Boiling,
    /// A contact overlaps by more than the smaller radius (a centre inside
    /// the other particle): particles passed through each other, a pile
    /// collapsed into itself ([`crate::watch::Watch`] reports it).
    Collapse,
}

impl Stability {
    /// Lower-case name (`stable`, `nan`, `blow-up`, `boiling`, `collapse`).
    pub fn name(self) -> &'static str {
        match self {
            Stability::Stable => "stable",
            Stability::NonFinite => "nan",
            Stability::BlowUp => "blow-up",
            Stability::Boiling => "boiling",
            Stability::Collapse => "collapse",
        }
    }
    /// Whether the run is [`Stability::Stable`].
    pub fn is_stable(self) -> bool {
        self == Stability::Stable
    }
}

/// A run's accuracy, conservation and stability figures: maxima over the
/// sampled states, drifts at the last sample.
#[derive(Clone, Debug, PartialEq)]
pub struct Summary {
    /// States measured.
    pub samples: usize,
    /// Largest bar strain over samples.
    pub strain_max: f64,
    /// Bar strain of the last sample.
    pub strain_final: f64,
    /// Largest RMS bar strain over samples.
    pub strain_rms: f64,
    /// Largest anchor or guide error over samples (m).
    pub anchor_error_max: f64,
    /// Largest penetration (overlap / smaller radius) over samples.
    pub penetration_max: f64,
    /// Largest penetration of the last sample.
    pub penetration_final: f64,
    /// Mean over samples of the mean penetration of overlapping pairs.
    pub penetration_mean: f64,
    /// Largest collider violation over samples (m).
    pub collider_violation_max: f64,
    /// Energy change (E − E₀) per unit free mass at the last sample (J/kg),
    /// E at the half substep ([`Metrics::energy`], docs/MODEL.md §2.3):
    /// independent of where the origin is, zero for exact free fall up to
    /// rounding; negative is dissipation.
    pub energy_drift: f64,
    /// [`Summary::energy_drift`] relative to the energy the run had to
    /// exchange: per unit mass, |g|·H₀ (H₀ the free particles' initial
    /// extent along gravity) plus the largest kinetic energy over the
    /// samples (docs/MODEL.md §2.3); 0 when both are 0.
    pub energy_drift_relative: f64,
    /// Momentum change not due to gravity, |P − P₀ − M g t| / M, at the last
    /// sample (m/s): the impulse the solver added (pins and colliders add
    /// some by design).
    pub momentum_drift: f64,
    /// RMS speed of free particles at the last sample (m/s): the residual
    /// speed of a pile that should be at rest.
    pub residual_speed: f64,
    /// Largest particle speed over samples (m/s).
    pub max_speed: f64,
    /// Trajectory error against the reference, maxima over samples; `None`
    /// without a reference.
    pub trajectory: Option<TrajectoryError>,
    /// Stable or how not.
    pub stability: Stability,
}

/// Extent of a scene in state `x`: the diagonal of the bounding box of the
/// particles and the anchor points (a pendulum falls by its anchor's
/// distance); 0 without particles.
pub(crate) fn extent(s: &crate::scene::Scene, x: &[DVec3]) -> f64 {
    if x.is_empty() {
        return 0.0;
    }
    let (lo, hi) = x.iter().chain(s.anchors.iter().map(|a| &a.point)).fold(
        (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)),
        |(lo, hi), x| (lo.min(*x), hi.max(*x)),
    );
    lo.distance(hi)
}

/// Accumulates [`Summary`] figures over the states of one run.
#[derive(Clone, Debug)]
pub struct Tracker {
    initial: Metrics,
    mass: f64,
    gravity: DVec3,
    speed_limit: f64,
    boil_speed: f64,
    at_rest: bool,
    /// |g|·H₀ per unit mass (J/kg), see [`Summary::energy_drift_relative`].
    fall_energy: f64,
    /// Largest kinetic energy per unit mass over samples (J/kg).
    kinetic_max: f64,
    summary: Summary,
    penetration_mean_sum: f64,
    last_rms_speed: f64,
}

impl Tracker {
    /// Starts tracking a run of `plan` from its initial state. With
    /// `at_rest`, the scene should come to rest (a pile) and an RMS speed
    /// above [`Tracker::boil_speed`] at the end is [`Stability::Boiling`].
    pub fn new(plan: &Plan, at_rest: bool) -> Result<Self, SceneError> {
        let p = &plan.scene().particles;
        let h = plan.h();
        let d0: Vec<DVec3> = if p.velocities.is_empty() {
            vec![DVec3::ZERO; p.positions.len()]
        } else {
            p.velocities.iter().map(|v| *v * h).collect()
        };
        Self::from_state(plan, at_rest, &p.positions, &d0)
    }

    /// Starts tracking a run of `plan` from the state `x0`, `d0` (a resumed
    /// run's, read back from a backend) instead of the scene's initial one.
    pub fn from_state(
        plan: &Plan,
        at_rest: bool,
        x0: &[DVec3],
        d0: &[DVec3],
    ) -> Result<Self, SceneError> {
        let s = plan.scene();
        let p = &s.particles;
        let initial = measure(plan, x0, d0)?;
        let mass: f64 = (0..p.len())
            .map(|i| p.inv_mass.get(i))
            .filter(|w| *w > 0.0)
            .map(|w| 1.0 / w)
            .sum();
        let g = s.forces.gravity.length();
        let extent = extent(s, x0);
        let v0 = d0.iter().map(|d| d.length() / plan.h()).fold(0.0, f64::max);
        // A passive scene's fastest particle has at most its initial speed
        // plus the free-fall speed √(2 g H) over the scene's extent H
        // (energy conservation, plus one step g·dt of Verlet lag); ten times
        // that cannot come from gravity.
        let speed_limit = 10.0 * (v0 + (2.0 * g * extent).sqrt() + g * s.solver.dt) + 1e-9;
        // A settled particle falls at most g·h² per substep before it is
        // projected back, a speed of g·h; 0.1 √(2 g r) (lifting by a tenth
        // of a radius's worth of energy, r the smallest radius) is far above
        // that at every accepted h and far below a particle hopping
        // out of its place.
        let r = (0..p.len())
            .map(|i| p.radius.get(i))
            .fold(f64::INFINITY, f64::min);
        // The free particles' initial extent along gravity.
        let (mut lo_g, mut hi_g) = (f64::INFINITY, f64::NEG_INFINITY);
        if g > 0.0 {
            let down = s.forces.gravity / g;
            for (i, x) in x0.iter().enumerate() {
                if p.inv_mass.get(i) > 0.0 {
                    lo_g = lo_g.min(x.dot(down));
                    hi_g = hi_g.max(x.dot(down));
                }
            }
        }
        let fall_energy = if hi_g >= lo_g { g * (hi_g - lo_g) } else { 0.0 };
        let kinetic_max = if mass > 0.0 {
            initial.kinetic / mass
        } else {
            0.0
        };
        let boil_speed = if r.is_finite() {
            0.1 * (2.0 * g * r).sqrt()
        } else {
            f64::INFINITY
        };
        Ok(Tracker {
            initial,
            mass,
            gravity: s.forces.gravity,
            speed_limit,
            boil_speed,
            at_rest,
            fall_energy,
            kinetic_max,
            summary: Summary {
                samples: 0,
                strain_max: 0.0,
                strain_final: 0.0,
                strain_rms: 0.0,
                anchor_error_max: 0.0,
                penetration_max: 0.0,
                penetration_final: 0.0,
                penetration_mean: 0.0,
                collider_violation_max: 0.0,
                energy_drift: 0.0,
                energy_drift_relative: 0.0,
                momentum_drift: 0.0,
                residual_speed: 0.0,
                max_speed: 0.0,
                trajectory: None,
                stability: Stability::Stable,
            },
            penetration_mean_sum: 0.0,
            last_rms_speed: 0.0,
        })
    }

    /// The speed (m/s) above which a run is a [`Stability::BlowUp`].
    pub fn speed_limit(&self) -> f64 {
        self.speed_limit
    }

    /// The final RMS speed (m/s) above which a pile is
    /// [`Stability::Boiling`].
    pub fn boil_speed(&self) -> f64 {
        self.boil_speed
    }

    /// The figures so far (stability as classified so far, without the
    /// end-of-run [`Stability::Boiling`] check of [`Tracker::finish`]).
    pub fn summary(&self) -> &Summary {
        &self.summary
    }

    /// The measures of the initial state.
    pub fn initial(&self) -> &Metrics {
        &self.initial
    }

    /// Whether the run already failed (NaN or blow-up): further samples
    /// cannot make it stable, so the caller may stop.
    pub fn failed(&self) -> bool {
        matches!(
            self.summary.stability,
            Stability::NonFinite | Stability::BlowUp
        )
    }

    /// Adds the state at simulated time `t` (s). With `reference` (the
    /// positions of the reference run, or the analytic answer, at `t`) the
    /// trajectory error is tracked too.
    pub fn add(
        &mut self,
        plan: &Plan,
        t: f64,
        x: &[DVec3],
        d: &[DVec3],
        reference: Option<&[DVec3]>,
    ) -> Result<(), SceneError> {
        let m = measure(plan, x, d)?;
        let s = &mut self.summary;
        s.samples += 1;
        if let Some(r) = reference {
            let e = trajectory_error(x, r)?;
            let t = s.trajectory.get_or_insert_with(TrajectoryError::default);
            t.max = t.max.max(e.max);
            t.rms = t.rms.max(e.rms);
        }
        if !m.finite {
            s.stability = Stability::NonFinite;
        }
        // NaN-propagating maxima: a NaN sample leaves NaN figures.
        s.strain_max = max_nan(s.strain_max, m.bar_strain_max);
        s.strain_rms = max_nan(s.strain_rms, m.bar_strain_rms);
        s.anchor_error_max = max_nan(
            max_nan(s.anchor_error_max, m.anchor_error_max),
            m.guide_error_max,
        );
        s.penetration_max = max_nan(s.penetration_max, m.penetration_max);
        s.strain_final = m.bar_strain_max;
        s.penetration_final = m.penetration_max;
        self.penetration_mean_sum += m.penetration_mean;
        s.penetration_mean = self.penetration_mean_sum / s.samples as f64;
        s.collider_violation_max = max_nan(s.collider_violation_max, m.collider_violation_max);
        s.max_speed = max_nan(s.max_speed, m.max_speed);
        if self.mass > 0.0 {
            s.energy_drift = (m.energy() - self.initial.energy()) / self.mass;
            self.kinetic_max = self.kinetic_max.max(m.kinetic / self.mass);
            let scale = self.fall_energy + self.kinetic_max;
            s.energy_drift_relative = if scale > 0.0 {
                s.energy_drift / scale
            } else {
                0.0
            };
            let impulse = self.gravity * (self.mass * t);
            s.momentum_drift = (m.momentum - self.initial.momentum - impulse).length() / self.mass;
            // Σ m v² = 2 KE, so the mass-weighted RMS speed is √(2 KE / M).
            self.last_rms_speed = (2.0 * m.kinetic / self.mass).sqrt();
        }
        s.residual_speed = self.last_rms_speed;
        if m.max_speed > self.speed_limit && s.stability == Stability::Stable {
            s.stability = Stability::BlowUp;
        }
        Ok(())
    }

    /// The summary; a scene that should be at rest and still moves faster
    /// than [`Tracker::boil_speed`] is [`Stability::Boiling`].
    pub fn finish(mut self) -> Summary {
        if self.at_rest
            && self.summary.stability == Stability::Stable
            && self.summary.residual_speed > self.boil_speed
        {
            self.summary.stability = Stability::Boiling;
        }
        self.summary
    }
}

/// What a run cost: wall time of the backend's `step` calls and state
/// read-backs (measurement excluded; a GPU backend finishes its queued
/// steps in the read-back) and the machine-independent work.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Cost {
    /// Simulated time (s).
    pub simulated: f64,
    /// Compute wall time (ms).
    pub compute_ms: f64,
    /// Candidate pair distance tests ([`crate::StepStats::pair_tests`]).
    pub pair_tests: u64,
    /// Constraint projections: bars, anchors and guides per iteration,
    /// contacts resolved, and particle–collider tests per iteration.
    pub projections: u64,
    /// Particle integrations (particles × substeps).
    pub integrations: u64,
}

impl Cost {
    /// Adds the work of one `step` call of `plan` (its statistics); wall
    /// time is added by the caller to [`Cost::compute_ms`].
    pub fn add(&mut self, plan: &Plan, stats: &crate::StepStats) {
        use crate::plan::Stage;
        let s = plan.scene();
        let runs = |st: Stage| stats.stage_runs[st.index()];
        let n = plan.len() as u64;
        self.simulated += stats.steps as f64 * s.solver.dt;
        self.pair_tests += stats.pair_tests;
        self.projections += runs(Stage::Bars) * s.bars.len() as u64
            + runs(Stage::Anchors) * s.anchors.len() as u64
            + runs(Stage::Guides) * s.guides.len() as u64
            + runs(Stage::Colliders) * n * s.colliders.len() as u64
            + stats.contacts;
        self.integrations += runs(Stage::Integrate) * n;
    }
    /// Machine-independent work: pair tests + projections + integrations.
    pub fn work(&self) -> u64 {
        self.pair_tests + self.projections + self.integrations
    }
    /// Work per simulated second.
    pub fn work_per_s(&self) -> f64 {
        self.work() as f64 / self.simulated
    }
    /// Compute milliseconds per simulated second.
    pub fn ms_per_s(&self) -> f64 {
        self.compute_ms / self.simulated
    }
}

/// How [`run_measured`] runs and samples.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct RunOptions {
    /// Steps of `dt` to run.
    pub steps: u32,
    /// Steps between measured states (the last state is always measured).
    pub sample_every: u32,
    /// Whether the scene should come to rest ([`Stability::Boiling`]).
    pub at_rest: bool,
    /// Keep the positions of every sample ([`RunResult::trajectory`]), to
    /// serve as a reference for other runs.
    pub keep: bool,
}

impl RunOptions {
    /// The simulated times (s) of the samples of a run with `dt`.
    pub fn sample_times(&self, dt: f64) -> Vec<f64> {
        self.sample_steps()
            .into_iter()
            .map(|k| k as f64 * dt)
            .collect()
    }
    /// The step counts after which states are measured.
    pub fn sample_steps(&self) -> Vec<u32> {
        let every = self.sample_every.max(1);
        let mut out: Vec<u32> = (1..=self.steps / every).map(|k| k * every).collect();
        if out.last() != Some(&self.steps) && self.steps > 0 {
            out.push(self.steps);
        }
        out
    }
}

/// A measured run.
#[derive(Clone, Debug, PartialEq)]
pub struct RunResult {
    /// Accuracy, conservation and stability.
    pub summary: Summary,
    /// Compute time and work.
    pub cost: Cost,
    /// Positions at each sample (with [`RunOptions::keep`]; else empty).
    pub trajectory: Vec<Vec<DVec3>>,
}

/// Runs `backend` from its current state for `options.steps` steps,
/// measuring the state at every sample against its plan and, with
/// `reference` (positions at the same samples, e.g. a reference run's
/// [`RunResult::trajectory`] or an analytic answer), the trajectory error.
/// A run that becomes non-finite or blows up stops early and is reported
/// so in [`Summary::stability`]; backend errors are returned.
///
/// `plan` is the caller's copy of the plan the backend was created with (a
/// backend keeps only its [`crate::settings::Settings`]); the run is
/// measured against the plan the backend runs ([`crate::settings::Settings::resolve`]).
pub fn run_measured(
    backend: &mut dyn crate::Backend,
    plan: &Plan,
    options: &RunOptions,
    reference: Option<&[Vec<DVec3>]>,
) -> Result<RunResult, crate::BackendError> {
    let plan = backend.settings().resolve(plan)?;
    let n = plan.len();
    let mut tracker = Tracker::new(&plan, options.at_rest)?;
    let mut cost = Cost::default();
    let mut trajectory = Vec::new();
    let (mut x, mut d) = (vec![DVec3::ZERO; n], vec![DVec3::ZERO; n]);
    let t0 = backend.time();
    let mut done = 0;
    for (k, at) in options.sample_steps().into_iter().enumerate() {
        let clock = std::time::Instant::now();
        backend.step(at - done)?;
        backend.read_positions(&mut x)?;
        backend.read_displacements(&mut d)?;
        cost.compute_ms += clock.elapsed().as_secs_f64() * 1e3;
        cost.add(&plan, &backend.read_stats()?);
        done = at;
        let r = reference.and_then(|r| r.get(k)).map(Vec::as_slice);
        tracker.add(&plan, backend.time() - t0, &x, &d, r)?;
        if options.keep {
            trajectory.push(x.clone());
        }
        if tracker.failed() {
            break;
        }
    }
    Ok(RunResult {
        summary: tracker.finish(),
        cost,
        trajectory,
    })
}

#[cfg(test)]
pub(crate) mod run_tests;
