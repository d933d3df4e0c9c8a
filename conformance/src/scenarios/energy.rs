//! Energy never grows in a closed system: spheres thrown at each other in
//! free space, no gravity, δ = 1 (docs/MODEL.md §2–§4).

use crate::harness::{Ctx, Stop};
use crate::scenario::{eps, Checks};
use glam::{DVec3, UVec3};
use particula_core::rng::SplitMix64;
use particula_core::{GridStrategy, Order, Scene, SceneBuilder};

const R: f64 = 0.2;

/// 64 spheres (r = 0.2) on a 4×4×4 lattice 0.42 m apart (no overlap at the
/// start), random velocities up to 3 m/s per axis, no gravity, no walls,
/// δ = 1, SortedCells, Jacobi with ω and averaging as given, 2 substeps ×
/// 16 iterations. The argument of [`check`] needs each substep to remove
/// the overlap its own approach created: with averaging, a pair in a
/// cluster of c contacts moves by ω/max(c_a, c_b) of its overlap per pass
/// (docs/MODEL.md §4.3), so a residual of (1 − 1/c)^k is left after k
/// passes and resolved — as new velocity — in the next substep. With c ≤ 3
/// here, 4 passes leave 20 % (measured: one step's growth 1.2·10³ × the
/// rounding allowance), 16 leave 0.15 %, below what the allowance sees.
pub fn scene(omega: f64, averaging: bool) -> Scene {
    let mut b = SceneBuilder::new();
    let ids = b.block(DVec3::splat(0.5), UVec3::splat(4), 0.42, R, 1.0);
    let mut rng = SplitMix64::new(2701);
    for i in ids {
        let v = DVec3::new(
            rng.range(-3.0, 3.0),
            rng.range(-3.0, 3.0),
            rng.range(-3.0, 3.0),
        );
        b.velocity(i, v);
    }
    b.damping(1.0);
    b.gravity(DVec3::ZERO);
    b.collisions(GridStrategy::SortedCells);
    let s = b.solver();
    s.order = Order::Jacobi;
    s.omega = omega;
    s.averaging = averaging;
    s.substeps = Some(2);
    s.iterations = Some(16);
    b.build()
}

/// Steps of the run.
pub const STEPS: u32 = 120;

/// The kinetic energy `E = Σ ½·m·|d/h|²` (no gravity: the whole energy)
/// never grows from one step to the next beyond rounding, with constraint
/// averaging on and off. Why: integration without forces and δ = 1 leaves
/// `d` unchanged; a contact projection (zero restitution, docs/MODEL.md §3.1)
/// moves a pair apart along n by no more than its overlap, which the pair's
/// own approach created within the substep, so it removes relative normal
/// velocity and never adds it (ω ≤ 1: never beyond the touching distance).
/// Rounding: each of the k Jacobi passes of a substep adds a correction to
/// `d` (relative error ε/2 of |d|), changing ½m|v|² by up to ε·k·½m|v|²;
/// over s substeps, with a factor 2, the allowance per step is
/// `2·s·k·ε·E` (2·2·4·1.2e-7 = 1.9e-6 of E here).
/// Over the run E must also have fallen (collisions are inelastic).
///
/// Twin: ω = 2 — every correction doubled, so a pair is pushed apart to
/// as far beyond touching as it was inside: a position-level bounce that
/// injects energy wherever several contacts add up (averaging off).
pub fn check(ctx: &mut Ctx<'_>) -> Result<Checks, Stop> {
    let omega = ctx.pick(1.0, 2.0);
    let mut c = Checks::new();
    let mut worst = f64::NEG_INFINITY;
    for averaging in [true, false] {
        let scene = scene(omega, averaging);
        let mut sim = ctx.sim(&scene)?;
        let e = eps(sim.plan());
        let (substeps, iterations) = super::counts(&scene);
        let rel = 2.0 * (substeps * iterations) as f64 * e;
        let e0 = sim.metrics()?.kinetic;
        let mut prev = e0;
        let mut contacts = 0;
        let (mut growth, mut at) = (f64::NEG_INFINITY, 0);
        for step in 1..=STEPS {
            sim.step(1)?;
            contacts += sim.read_stats()?.contacts;
            let now = sim.metrics()?.kinetic;
            let g = (now - prev) / (rel * prev);
            if g > growth {
                growth = g;
                at = step;
            }
            prev = now;
        }
        worst = worst.max(growth);
        let label = format!("averaging {}", if averaging { "on" } else { "off" });
        c.that(&format!("{label}: contacts happened"), contacts > 0, || {
            "no contact in the run".into()
        });
        c.le(
            &format!("{label}: largest step growth of E / rounding allowance (step {at})"),
            growth,
            1.0,
        );
        c.le(&format!("{label}: E(end) / E(0)"), prev / e0, 1.0);
    }
    c.key(worst);
    Ok(c)
}
