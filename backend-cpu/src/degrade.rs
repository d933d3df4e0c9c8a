//! Standard regressions of the serial solver, for the conformance suite's
//! degradation matrix: each is the change a careless edit of the solver
//! would make (a correction scaled, a pass dropped, damping doubled, a
//! correction left out of the velocity, the wrong Jacobi divisor), switched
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
use particula_core::math::{pair_corrections, PairEnd, PairKind};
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
}

impl Degradation {
    /// Every standard regression, in report order.
    pub const ALL: [Degradation; 9] = [
        Degradation::ContactWeak,
        Degradation::ContactStrong,
        Degradation::BarWeak,
        Degradation::BarStrong,
        Degradation::OmegaHalf,
        Degradation::SkipPasses,
        Degradation::DampingTwice,
        Degradation::NoDisplacement,
        Degradation::PerParticleDivisor,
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

/// One Jacobi contact pass with the per-particle divisor of
/// [`Degradation::PerParticleDivisor`]: every pair's corrections from the
/// positions at the start of the pass, summed per particle and applied
/// with ω·s / c_i (c_i the particle's contacts in the pass, s the
/// contact factor) under averaging, ω·s without; added to x and, through
/// [`particula_core::contact::apply`], to d (docs/MODEL.md §4.2–§4.3 with
/// the divisor made wrong).
#[allow(clippy::too_many_arguments)]
pub(crate) fn per_particle_contacts<R: Real>(
    grid: &Grid<R>,
    state: &mut State<R>,
    user: impl Fn(usize) -> u32,
    omega: R,
    averaging: bool,
    max_sep: R,
    stats: &mut StepStats,
) {
    let n = state.len();
    let mut sum: Vec<R::V> = vec![R::V::ZERO; n];
    let mut count = vec![0u32; n];
    let mut contacts = 0u64;
    {
        let State {
            x,
            radius,
            inv_mass,
            ..
        } = &*state;
        stats.pair_tests += grid.for_each_pair(|a, b| {
            if let Some((da, db)) = pair_corrections(
                PairKind::Contact,
                PairEnd::new(x[a], inv_mass.get(a), user(a)),
                PairEnd::new(x[b], inv_mass.get(b), user(b)),
                radius.get(a) + radius.get(b),
            ) {
                sum[a] += da;
                sum[b] += db;
                count[a] += 1;
                count[b] += 1;
                contacts += 1;
            }
        });
    }
    stats.contacts += contacts;
    for (s, &c) in sum.iter_mut().zip(&count) {
        let div = if averaging && c > 1 {
            R::from_f64(c as f64)
        } else {
            R::ONE
        };
        *s = *s * (omega / div);
    }
    particula_core::contact::apply(&mut state.x, &mut state.disp, &sum, max_sep);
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
