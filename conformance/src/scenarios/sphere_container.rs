//! Colliding spheres inside a sphere collider.

use super::*;

pub(super) const CONTAINER_R: f64 = 1.5;

/// The sphere-container scenario's scene (40 spheres inside a sphere collider).
pub fn sphere_container_scene() -> Scene {
    let mut b = SceneBuilder::new();
    b.random_fill(
        DVec3::splat(-0.8),
        DVec3::splat(0.8),
        40,
        (0.15, 0.15),
        1.0,
        11,
    );
    b.collider(Collider::Sphere {
        center: DVec3::ZERO,
        radius: CONTAINER_R,
        side: Side::Inside,
    });
    b.collisions(GridStrategy::SortedCells);
    jacobi(&mut b);
    let s = b.solver();
    s.substeps = 2;
    s.iterations = 4;
    b.build()
}

/// 40 spheres (r = 0.15), random and overlapping, fall inside a sphere
/// collider of radius 1.5; contacts, 2 substeps, 4 Jacobi iterations, 120
/// steps.
/// * All inside: |x| ≤ R − r + 1e-5 m (the sphere projection runs last in
///   every iteration; f32 rounding of |x| ≈ 1e-7 m).
/// * Overlaps after settling: max penetration ≤ 4·[`column_overlap`] for
///   a pile 3 layers deep (40 spheres of diameter 0.3 m fill the bottom of
///   the 1.35 m bowl of reachable centres to about 0.8 m) at 2 substeps × 4
///   iterations: 4 × 0.0091·r = 0.036·r. The factor 4 covers the bowl's
///   inclined contacts and the maximum over ≈ 100 contacts (see
///   granular_pile, whose deeper, wider packing needs 10). A converged run
///   (f64, 8 substeps × 16 iterations) leaves 5e-4·r; 1 iteration (the
///   twin, estimate ×4) must fail.
pub(super) fn sphere_container(ctx: &mut Ctx<'_>) -> Result<Checks, Stop> {
    let mut scene = sphere_container_scene();
    scene.solver.iterations = ctx.pick(4, 1);
    let mut sim = ctx.sim(&scene)?;
    sim.step(ctx.scenario.steps)?;
    let m = sim.metrics()?;
    let x = sim.positions()?;
    let outside = x
        .iter()
        .map(|p| (p.length() - (CONTAINER_R - 0.15)).max(0.0))
        .fold(0.0, f64::max);
    let mut c = Checks::new();
    c.that("finite", m.finite, || "NaN or infinity in the state".into());
    c.le("max |x| - (R - r) (m)", outside, 1e-5);
    c.le("collider violation (m)", m.collider_violation_max, 1e-5);
    let sv = &sphere_container_scene().solver;
    let bound = 4.0
        * column_overlap(
            scene.forces.gravity.length(),
            sv.h(),
            3.0,
            sv.omega,
            sv.iterations,
            0.15,
        );
    c.le("max penetration / r", m.penetration_max, bound);
    c.key(m.penetration_max);
    Ok(c)
}
