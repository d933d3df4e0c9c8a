//! Standard regressions of the serial solver, for the conformance suite's
//! degradation matrix: each is the change a careless edit of the solver
//! would make (a correction scaled, a pass dropped, damping doubled, a
//! correction left out of the velocity, the wrong Jacobi divisor, friction
//! or restitution weakened), switched
//! on at run time for the [`crate::CpuBackend`]s created inside
//! [`with`] on the calling thread.
//!
//! Compiled in only with the `degrade` feature (enabled by
//! particula-conformance's dev-dependencies and its `degradations`
//! feature). Without it [`COMPILED`] is false, [`with`] refuses, and the
//! serial backend's hooks are constants (`× 1`, `false`) the compiler
//! removes; with it and no degradation active they are the same constants
//! read once per backend, so results stay bit-identical to the rayon
//! backend either way (`x · 1 = x` exactly in IEEE arithmetic).

use particula_core::cells::Grid;
use particula_core::math::{
    collider_correction, collider_friction, friction_correction, normal_or_fallback,
    pair_corrections, tangential, Friction, PairEnd, PairKind,
};
use particula_core::state::{Model, State};
use particula_core::{Real, StepStats, Vector};

/// Whether the hooks are compiled in (the `degrade` feature).
pub const COMPILED: bool = cfg!(feature = "degrade");

/// One standard regression of the serial solver (docs/MODEL.md §2–§4).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Degradation {
    /// Particle–particle contact corrections × 0.8 (every order).
    ContactWeak,
    /// Contact corrections × 1.25.
    ContactStrong,
    /// Bar corrections × 0.8 (every order).
    BarWeak,
    /// Bar corrections × 1.25.
    BarStrong,
    /// Jacobi relaxation factor ω = 0.5 whatever the scene says (the
    /// Jacobi and coloured stages use ω; Gauss–Seidel ignores it).
    OmegaHalf,
    /// Every other relaxation pass skipped: passes are counted over the
    /// whole run and the odd ones dropped, so one iteration per substep
    /// relaxes on every other substep only.
    SkipPasses,
    /// Damping applied twice per substep: δ_h² instead of δ_h (§2).
    DampingTwice,
    /// Contact corrections not fed into the displacement d (§3: every
    /// correction also enters d): x moves, the velocity does not change.
    NoDisplacement,
    /// Jacobi averaging with each particle's own divisor ω / c_i instead
    /// of the pair's shared ω / max(c_i, c_j) (§4.3), for contacts and
    /// bars: the pair's corrections no longer balance, momentum drifts.
    PerParticleDivisor,
    /// Friction corrections × 0.8 (docs/MODEL.md §3.2: (E12a) of every
    /// contact and (E12b) of every collider, in every order), the normal
    /// projections unchanged: a factor slipped into the tangential term,
    /// as [`Degradation::ContactWeak`] is one in the normal term.
    FrictionWeak,
    /// Restitution's correction × 0.8 (docs/MODEL.md §3.3, (E12c)): the
    /// change the stage makes to the displacements scaled, so a contact's
    /// normal relative displacement becomes 0.8·(−e·before) + 0.2·after
    /// instead of −e·before. Chosen over e × 0.8 because it is the same
    /// kind of edit as the other correction factors (a factor on what a
    /// stage adds, not on a scene constant the user could have set), and
    /// it is what a wrong weight in the stage's split would do; after a
    /// relaxation that resolved the contact `after` ≈ 0, so the two
    /// differ little (e × 0.8 would be caught alike).
    RestitutionWeak,
}

impl Degradation {
    /// Every standard regression, in report order.
    pub const ALL: [Degradation; 11] = [
        Degradation::ContactWeak,
        Degradation::ContactStrong,
        Degradation::BarWeak,
        Degradation::BarStrong,
        Degradation::OmegaHalf,
        Degradation::SkipPasses,
        Degradation::DampingTwice,
        Degradation::NoDisplacement,
        Degradation::PerParticleDivisor,
        Degradation::FrictionWeak,
        Degradation::RestitutionWeak,
    ];

    /// Short label for reports (`contact×0.8`, `ω=0.5`, …).
    pub fn label(self) -> &'static str {
        match self {
            Degradation::ContactWeak => "contact×0.8",
            Degradation::ContactStrong => "contact×1.25",
            Degradation::BarWeak => "bar×0.8",
            Degradation::BarStrong => "bar×1.25",
            Degradation::OmegaHalf => "ω=0.5",
            Degradation::SkipPasses => "skip½passes",
            Degradation::DampingTwice => "damping×2",
            Degradation::NoDisplacement => "contact∉d",
            Degradation::PerParticleDivisor => "ω/c_i",
            Degradation::FrictionWeak => "friction×0.8",
            Degradation::RestitutionWeak => "restitution×0.8",
        }
    }

    /// The factor on contact corrections.
    fn contact_scale(self) -> f64 {
        match self {
            Degradation::ContactWeak => 0.8,
            Degradation::ContactStrong => 1.25,
            _ => 1.0,
        }
    }

    /// The factor on bar corrections.
    fn bar_scale(self) -> f64 {
        match self {
            Degradation::BarWeak => 0.8,
            Degradation::BarStrong => 1.25,
            _ => 1.0,
        }
    }
}

impl std::fmt::Display for Degradation {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.label())
    }
}

/// Returned by [`with`] when the hooks are not compiled in.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct NotCompiled;

impl std::fmt::Display for NotCompiled {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(
            "the serial backend's degradation hooks are not compiled in \
             (build with particula-cpu's `degrade` feature, e.g. \
             `--features degradations` on particula-conformance)",
        )
    }
}

impl std::error::Error for NotCompiled {}

#[cfg(feature = "degrade")]
thread_local! {
    static ACTIVE: std::cell::Cell<Option<Degradation>> = const { std::cell::Cell::new(None) };
}

/// Runs `f` with `d` active for every serial backend created inside it on
/// this thread (the backend reads it once, when created), and restores
/// the previous setting afterwards, also when `f` panics.
pub fn with<T>(d: Degradation, f: impl FnOnce() -> T) -> Result<T, NotCompiled> {
    #[cfg(feature = "degrade")]
    {
        struct Restore(Option<Degradation>);
        impl Drop for Restore {
            fn drop(&mut self) {
                ACTIVE.with(|a| a.set(self.0));
            }
        }
        let _restore = Restore(ACTIVE.with(|a| a.replace(Some(d))));
        Ok(f())
    }
    #[cfg(not(feature = "degrade"))]
    {
        let _ = (d, f);
        Err(NotCompiled)
    }
}

/// The degradation a serial backend runs with, read once when it is
/// created; a constant no-op without the `degrade` feature.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct Knobs {
    #[cfg(feature = "degrade")]
    active: Option<Degradation>,
    /// Relaxation passes counted so far (for [`Degradation::SkipPasses`]).
    #[cfg(feature = "degrade")]
    passes: u64,
}

impl Knobs {
    /// Reads the thread's active degradation.
    pub(crate) fn read() -> Self {
        Knobs {
            #[cfg(feature = "degrade")]
            active: ACTIVE.with(|a| a.get()),
            #[cfg(feature = "degrade")]
            passes: 0,
        }
    }

    #[inline(always)]
    fn is(&self, _d: Degradation) -> bool {
        #[cfg(feature = "degrade")]
        {
            self.active == Some(_d)
        }
        #[cfg(not(feature = "degrade"))]
        {
            false
        }
    }

    #[inline(always)]
    fn active(&self) -> Option<Degradation> {
        #[cfg(feature = "degrade")]
        {
            self.active
        }
        #[cfg(not(feature = "degrade"))]
        {
            None
        }
    }

    /// Changes the model's constants: ω = 0.5 ([`Degradation::OmegaHalf`]),
    /// δ_h² ([`Degradation::DampingTwice`]).
    pub(crate) fn model<R: Real>(&self, model: &mut Model<R>) {
        if self.is(Degradation::OmegaHalf) {
            model.omega = R::from_f64(0.5);
        }
        if self.is(Degradation::DampingTwice) {
            model.damping = model.damping * model.damping;
        }
    }

    /// The factor on contact corrections (1 unless degraded).
    #[inline(always)]
    pub(crate) fn contact<R: Real>(&self) -> R {
        match self.active() {
            Some(d) => R::from_f64(d.contact_scale()),
            None => R::ONE,
        }
    }

    /// The factor on bar corrections (1 unless degraded).
    #[inline(always)]
    pub(crate) fn bar<R: Real>(&self) -> R {
        match self.active() {
            Some(d) => R::from_f64(d.bar_scale()),
            None => R::ONE,
        }
    }

    /// Whether Jacobi averaging uses each particle's own divisor.
    #[inline(always)]
    pub(crate) fn per_particle(&self) -> bool {
        self.is(Degradation::PerParticleDivisor)
    }

    /// The factor on friction corrections, `Some(0.8)` under
    /// [`Degradation::FrictionWeak`] (then the contacts and colliders run
    /// [`contacts`] and [`colliders`]), else `None`.
    #[inline(always)]
    pub(crate) fn friction_weak<R: Real>(&self) -> Option<R> {
        self.is(Degradation::FrictionWeak).then(|| R::from_f64(0.8))
    }

    /// Under [`Degradation::RestitutionWeak`], the displacements before
    /// the restitution stage, for [`Knobs::weaken_restitution`].
    #[inline(always)]
    pub(crate) fn before_restitution<R: Real>(&self, state: &State<R>) -> Option<Vec<R::V>> {
        self.is(Degradation::RestitutionWeak)
            .then(|| state.disp.clone())
    }

    /// Scales the stage's change of the displacements by 0.8:
    /// d = d_before + 0.8·(d − d_before).
    #[inline(always)]
    pub(crate) fn weaken_restitution<R: Real>(
        &self,
        before: Option<Vec<R::V>>,
        state: &mut State<R>,
    ) {
        if let Some(b) = before {
            let k = R::from_f64(0.8);
            for (d, b) in state.disp.iter_mut().zip(b) {
                *d = b + (*d - b) * k;
            }
        }
    }

    /// The relaxation passes of the next substep of `iterations`: all of
    /// them, or under [`Degradation::SkipPasses`] those with an even index
    /// counted over the whole run.
    #[inline(always)]
    pub(crate) fn passes(&mut self, iterations: u32) -> u32 {
        #[cfg(feature = "degrade")]
        if self.active == Some(Degradation::SkipPasses) {
            let first = self.passes;
            self.passes += iterations as u64;
            // Even indices in [first, first + iterations).
            return ((first + iterations as u64).div_ceil(2) - first.div_ceil(2)) as u32;
        }
        iterations
    }

    /// Under [`Degradation::NoDisplacement`], the displacements before a
    /// contact pass, for [`Knobs::restore_disp`].
    #[inline(always)]
    pub(crate) fn save_disp<R: Real>(&self, state: &State<R>) -> Option<Vec<R::V>> {
        self.is(Degradation::NoDisplacement)
            .then(|| state.disp.clone())
    }

    /// Puts back the displacements [`Knobs::save_disp`] kept.
    #[inline(always)]
    pub(crate) fn restore_disp<R: Real>(&self, saved: Option<Vec<R::V>>, state: &mut State<R>) {
        if let Some(d) = saved {
            state.disp = d;
        }
    }
}

/// How a degraded contact pass ([`contacts`]) runs: Gauss–Seidel in place,
/// or Jacobi with the shared divisor ω / max(c_a, c_b) or, under
/// [`Degradation::PerParticleDivisor`], each particle's own ω / c_i.
#[derive(Clone, Copy, Debug)]
pub(crate) enum Pass<R> {
    /// Each pair projected in place, in [`Grid::for_each_pair`]'s order.
    GaussSeidel,
    /// Every pair from the positions at the start of the pass.
    Jacobi {
        /// ω times the contact factor.
        omega: R,
        /// Averaging (docs/MODEL.md §4.3).
        averaging: bool,
        /// Each particle's own divisor instead of the pair's.
        per_particle: bool,
    },
}

/// A pair's corrections (Δx_a, Δx_b) with friction scaled by `kf`
/// (docs/MODEL.md §3, §3.2): the normal projection of [`pair_corrections`]
/// plus `kf` times (E12a)'s tangential correction, split by inverse mass
/// as [`particula_core::math::pair_corrections_friction`] does; without
/// friction the normal projection alone.
fn pair<R: Real>(
    a: PairEnd<R::V>,
    b: PairEnd<R::V>,
    (da, db): (R::V, R::V),
    rest: R,
    friction: Option<(Friction<R>, R)>,
) -> Option<(R::V, R::V)> {
    let (ca, cb) = pair_corrections(PairKind::Contact, a, b, rest)?;
    let Some((f, kf)) = friction else {
        return Some((ca, cb));
    };
    let (n, l) = normal_or_fallback(b.x - a.x, a.index, b.index);
    let t = friction_correction(tangential(da - db, n), rest - l, f) / (a.w + b.w) * kf;
    Some((ca + t * a.w, cb - t * b.w))
}

/// A contact pass of the serial backend under [`Degradation::FrictionWeak`]
/// or [`Degradation::PerParticleDivisor`]: every pair of
/// [`Grid::for_each_pair`] with [`pair`]'s corrections (friction × `kf`,
/// `friction` the scene's coefficients and that factor), either in place
/// (Gauss–Seidel, corrections × `k`) or, for Jacobi, summed per particle
/// from the positions and displacements at the start of the pass and
/// applied with the divisor of `pass` (ω·k / max(c_a, c_b) per pair, or
/// ω·k / c_i per particle under averaging; ω·k without) through
/// [`particula_core::contact::apply`] (docs/MODEL.md §4.1–§4.3).
pub(crate) fn contacts<R: Real>(
    grid: &Grid<R>,
    state: &mut State<R>,
    user: impl Fn(usize) -> u32,
    (pass, k): (Pass<R>, R),
    friction: Option<(Friction<R>, R)>,
    max_sep: R,
    stats: &mut StepStats,
) {
    let n = state.len();
    let mut contacts = 0u64;
    let State {
        x,
        disp,
        radius,
        inv_mass,
        ..
    } = state;
    let ends = |x: &[R::V], a: usize, b: usize| {
        (
            PairEnd::new(x[a], inv_mass.get(a), user(a)),
            PairEnd::new(x[b], inv_mass.get(b), user(b)),
        )
    };
    let Pass::Jacobi {
        omega,
        averaging,
        per_particle,
    } = pass
    else {
        stats.pair_tests += grid.for_each_pair(|a, b| {
            let (ea, eb) = ends(x, a, b);
            let rest = radius.get(a) + radius.get(b);
            if let Some((da, db)) = pair(ea, eb, (disp[a], disp[b]), rest, friction) {
                let (da, db) = (da * k, db * k);
                x[a] += da;
                disp[a] = particula_core::math::contact_displacement(disp[a], da, max_sep);
                x[b] += db;
                disp[b] = particula_core::math::contact_displacement(disp[b], db, max_sep);
                contacts += 1;
            }
        });
        stats.contacts += contacts;
        return;
    };
    // c_i: the contacts of each particle in this pass (docs/MODEL.md §4.3).
    let mut count = vec![0u32; n];
    grid.for_each_pair(|a, b| {
        let (ea, eb) = ends(x, a, b);
        let rest = radius.get(a) + radius.get(b);
        if pair(ea, eb, (disp[a], disp[b]), rest, None).is_some() {
            count[a] += 1;
            count[b] += 1;
        }
    });
    let div = |c: u32| {
        if averaging && c > 1 {
            R::from_f64(c as f64)
        } else {
            R::ONE
        }
    };
    let mut sum: Vec<R::V> = vec![R::V::ZERO; n];
    stats.pair_tests += grid.for_each_pair(|a, b| {
        let (ea, eb) = ends(x, a, b);
        let rest = radius.get(a) + radius.get(b);
        if let Some((da, db)) = pair(ea, eb, (disp[a], disp[b]), rest, friction) {
            let (sa, sb) = if per_particle {
                (R::ONE, R::ONE)
            } else {
                let s = R::ONE / div(count[a].max(count[b]));
                (s, s)
            };
            sum[a] += da * sa;
            sum[b] += db * sb;
            contacts += 1;
        }
    });
    stats.contacts += contacts;
    for (s, &c) in sum.iter_mut().zip(&count) {
        let d = if per_particle { div(c) } else { R::ONE };
        *s = *s * (omega * k / d);
    }
    particula_core::contact::apply(x, disp, &sum, max_sep);
}

/// Every collider on every free particle, in place, with (E12b)'s friction
/// correction × `kf` (docs/MODEL.md §3.2; each collider's coefficients,
/// [`Model::collider_friction`], non-empty), under
/// [`Degradation::FrictionWeak`]: [`particula_core::state::collide_all`]
/// with the factor.
pub(crate) fn colliders<R: Real>(
    state: &mut State<R>,
    model: &Model<R>,
    user: impl Fn(usize) -> u32,
    kf: R,
) {
    let State {
        x,
        disp,
        radius,
        inv_mass,
        ..
    } = state;
    for i in 0..x.len() {
        if inv_mass.get(i) <= R::ZERO {
            continue;
        }
        for (c, f) in model.colliders.iter().zip(&model.collider_friction) {
            let dx = collider_correction(x[i], radius.get(i), c, user(i));
            x[i] += dx;
            disp[i] += dx;
            if let Some(f) = *f {
                let fx = collider_friction(disp[i], dx, f) * kf;
                x[i] += fx;
                disp[i] += fx;
            }
        }
    }
}

#[cfg(all(test, feature = "degrade"))]
mod tests {
    use super::*;

    #[test]
    fn skip_passes_keeps_even_indices() {
        let mut k = Knobs {
            active: Some(Degradation::SkipPasses),
            passes: 0,
        };
        // One iteration: 1, 0, 1, 0 …; three: 2, 1, 2 (indices 0–2, 3–5, 6–8).
        assert_eq!([k.passes(1), k.passes(1), k.passes(1)], [1, 0, 1]);
        let mut k = Knobs {
            active: Some(Degradation::SkipPasses),
            passes: 0,
        };
        assert_eq!([k.passes(3), k.passes(3), k.passes(3)], [2, 1, 2]);
        assert_eq!(Knobs::default().passes(3), 3);
    }

    #[test]
    fn with_restores_after_a_panic() {
        let r = std::panic::catch_unwind(|| {
            with(Degradation::BarWeak, || panic!("inside")).unwrap();
        });
        assert!(r.is_err());
        assert_eq!(Knobs::read().active, None);
        with(Degradation::BarWeak, || {
            assert_eq!(Knobs::read().bar::<f64>(), 0.8);
        })
        .unwrap();
        assert_eq!(Knobs::read().bar::<f64>(), 1.0);
    }
}
