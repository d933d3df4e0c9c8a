//! A granular pile settling in a box: penetration from the settings, energy.

use super::*;

pub(super) const PILE_W: f64 = 4.3;

/// The granular-pile scenario's scene (4×8×4 spheres in a box).
pub fn granular_pile_scene() -> Scene {
    granular_pile_seeded(PILE_SEED)
}

/// The seed of the primary scene's jitter.
pub const PILE_SEED: u64 = 0x9111e;

/// [`granular_pile_scene`] with the jitter drawn from `seed`.
pub fn granular_pile_seeded(seed: u64) -> Scene {
    let mut b = SceneBuilder::new();
    let mut rng = SplitMix64::new(seed);
    let ids = b.block(DVec3::splat(0.52), UVec3::new(4, 8, 4), 1.05, 0.5, 1.0);
    let mut s = b.build();
    for i in ids {
        let p = &mut s.particles.positions[i as usize];
        p.x += rng.range(-0.02, 0.02);
        p.z += rng.range(-0.02, 0.02);
    }
    s.colliders.push(Collider::Box {
        min: DVec3::ZERO,
        max: DVec3::new(PILE_W, 30.0, PILE_W),
        side: Side::Inside,
    });
    s.collisions.enabled = true;
    s.collisions.strategy = GridStrategy::SortedCells;
    s.solver.substeps = Some(4);
    s.solver.iterations = Some(2);
    s.solver.order = Order::Jacobi;
    s
}

/// Layers of the pile.
pub(super) const PILE_LAYERS: f64 = 8.0;

/// The residual overlap a resting column keeps under Jacobi relaxation with
/// averaging, from the scene's own settings (docs/MODEL.md §2, §4.2–§4.3):
/// each substep gravity moves every sphere down by g·h², and the contacts
/// must push each back up by as much over k iterations. A contact between
/// layers j and j+1 of an L-layer column carries the L−1−j layers above
/// it, and a load-bearing pair whose spheres have `divisor` = max(c_a, c_b)
/// contacts gets ω/divisor·½ of its overlap per iteration (the shared
/// divisor of docs/MODEL.md §4.3, equal masses), so at rest the overlaps
/// grow linearly downward, o_j = 2·divisor·g·h²·(L−1−j)/(ω·k), and the
/// bottom one is o_0 = 2·divisor·g·h²·(L−1)/(ω·k). In a stacked column
/// (one sphere above, one below) the divisor is 2; a sphere nested in the
/// hollow of three below it and carrying one above has 4. Returned as a
/// fraction of r.
pub fn column_overlap(
    g: f64,
    h: f64,
    layers: f64,
    omega: f64,
    k: u32,
    r: f64,
    divisor: f64,
) -> f64 {
    2.0 * divisor * g * h * h * (layers - 1.0) / (omega * k as f64) / r
}

/// A column of 4×8×4 spheres (r = 0.5, jittered) in a 4.3 m wide box,
/// gravity, 4 substeps at 60 Hz, 2 Jacobi iterations with constraint
/// averaging, 240 steps (4 s) to settle.
/// * None escapes: every centre inside the box shrunk by r, to 1e-5 m.
/// * Max penetration ≤ 10·[`column_overlap`] = 10 × 0.0049·r = 0.049·r.
///   The 1-D column estimate (0.0049·r here) is the mean load path; in a
///   3-D random packing the load runs along contacts inclined to the
///   vertical (normal overlap = vertical / cos θ) and concentrates on a few
///   force chains, and the maximum over ≈ 500 contacts sits in that tail:
///   a factor 10 allows cos θ ≈ 0.5 and a chain carrying 5× the mean load.
///   The pile never quite rests (frictionless, δ = 1), so more iterations
///   converge slowly (8 iterations: 0.021·r); a converged run (8 substeps ×
///   32 Gauss–Seidel iterations) is below 1e-3·r. One iteration (the twin,
///   estimate doubled) must exceed the bound.
/// * No NaN; energy never grows: E(end) ≤ E(0) + 1e-4·|E(0)| (position
///   projections only remove energy, see the `energy_closed` scenario;
///   the allowance is f32 rounding of PE = Σ m·g·y over 240·4 substeps).
pub(super) fn granular_pile(ctx: &mut Ctx<'_>) -> Result<Checks, Stop> {
    let scene = granular_pile_scene();
    let mut run = scene.clone();
    run.solver.iterations = Some(ctx.pick(2, 1));
    let mut sim = ctx.sim(&run)?;
    let e0 = sim.metrics()?.energy();
    sim.step(ctx.scenario.steps)?;
    let m = sim.metrics()?;
    let r = 0.5;
    let x = sim.positions()?;
    let lo = DVec3::splat(r);
    let hi = DVec3::new(PILE_W - r, 30.0 - r, PILE_W - r);
    let out = x
        .iter()
        .map(|p| (lo - *p).max(*p - hi).max_element().max(0.0))
        .fold(0.0, f64::max);
    let s = &scene.solver;
    let bound = 10.0
        * column_overlap(
            scene.forces.gravity.length(),
            s.h(),
            PILE_LAYERS,
            s.omega,
            super::counts(&scene).1,
            r,
            // A jittered cubic lattice settles into stacked columns.
            2.0,
        );
    let mut c = Checks::new();
    c.that("finite", m.finite, || "NaN or infinity in the state".into());
    c.le("max distance outside the box (m)", out, 1e-5);
    c.le("max penetration / r", m.penetration_max, bound);
    c.le("E(end) - E(0) (J)", m.energy() - e0, 1e-4 * e0.abs());
    c.key(m.penetration_max);
    Ok(c)
}
