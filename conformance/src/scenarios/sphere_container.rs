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
    s.substeps = Some(2);
    s.iterations = Some(4);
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
///   iterations, with the divisor 4 of a random packing (each sphere nested
///   on three below, carrying one above; a stacked column would have 2):
///   4 × 0.0182·r = 0.073·r. The factor 4 covers the bowl's
///   inclined contacts and the maximum over ≈ 100 contacts (see
///   granular_pile, whose deeper, wider packing needs 10). A converged run
///   (f64, 8 substeps × 16 iterations) leaves 5e-4·r; 1 substep (the
///   twin: h doubled, estimate ×4) must fail. (One iteration instead of 4
///   is not a usable twin under the shared divisor: it measures 0.071·r,
///   inside the bound — the settled overlap there is set by impacts more
///   than by the static load the estimate models.)
pub(super) fn sphere_container(ctx: &mut Ctx<'_>) -> Result<Checks, Stop> {
    let mut scene = sphere_container_scene();
    scene.solver.substeps = Some(ctx.pick(2, 1));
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
            super::counts(&sphere_container_scene()).1,
            0.15,
            // Random spheres nest in the hollows of the ones below.
            4.0,
        );
    c.le("max penetration / r", m.penetration_max, bound);
    c.key(m.penetration_max);
    Ok(c)
}
