//! A bead on a circle guide: on the circle, exact discrete path, speed.

use super::*;

pub(super) const BEAD_V: f64 = 2.0;

pub(super) const BEAD_CENTER: DVec3 = DVec3::new(0.0, 1.0, 0.0);

pub(super) fn bead_circle_scene() -> Scene {
    let mut b = SceneBuilder::new();
    let i = b.particle(DVec3::new(1.0, 1.0, 0.0), 0.05, 1.0);
    b.velocity(i, DVec3::new(0.0, 0.0, BEAD_V));
    b.guide(
        i,
        GuideShape::Circle {
            center: BEAD_CENTER,
            normal: DVec3::Y,
            radius: 1.0,
        },
        0.0,
    );
    jacobi(&mut b);
    let s = b.solver();
    s.substeps = 8;
    s.iterations = 1;
    b.build()
}

/// The bead's discrete motion in f64, written out independently of the
/// backends: per substep `d ← d + g·h²; x ← x + d`, then the projection onto
/// the unit circle around `BEAD_CENTER` in the plane y = 1 (the closest
/// point: drop the normal part, scale the in-plane part to the radius),
/// added to x and d. Returns x after `n` substeps.
pub fn bead_circle_reference(x0: DVec3, v0: DVec3, g: DVec3, h: f64, n: u64) -> DVec3 {
    let (mut x, mut d) = (x0, v0 * h);
    for _ in 0..n {
        d += g * (h * h);
        x += d;
        let q = x - BEAD_CENTER;
        let q = q - DVec3::Y * q.y;
        let target = BEAD_CENTER + q / q.length();
        let dx = target - x;
        x += dx;
        d += dx;
    }
    x
}

/// A bead on a horizontal circle guide (radius 1 m), 2 m/s along it,
/// gravity perpendicular to its plane, 8 substeps at 60 Hz, 120 steps
/// (2 s), sampled every step.
/// * On the circle: guide error ≤ 1e-5 m at every sample (the closest-point
///   projection is exact up to f32 rounding ≈ 1e-7 m).
/// * The exact discrete trajectory ([`bead_circle_reference`], in f64):
///   within 1e-3 m at the end in f32 (1e-9 m in f64). The motion along the
///   circle is neutrally stable, so rounding accumulates as a phase drift:
///   measured on cpu, the f32 run ends 3.1e-4 m from the reference after
///   960 substeps, while the f64 run matches it exactly; 1e-3 m is 3× the
///   f32 drift and 1/4 of one substep's travel, so a wrong projection (or a
///   wrong h) is still caught.
/// * Speed: position projection loses speed at second order per substep —
///   the chord that carries the velocity points off the circle by half the
///   step angle θ = v·h/R, and that part is projected away — about 1e-4
///   relative per substep here, ≈ 1.5% over the run (with 1 substep it is
///   11%). Speed must stay within [0.97, 1.001]·v0: never grow, never lose
///   more than twice that.
/// * Travel: arc covered (unwrapped angle × R) within 3% of v0·t.
pub(super) fn bead_circle(ctx: &mut Ctx<'_>) -> Result<Checks, Stop> {
    let scene = bead_circle_scene();
    let mut run = scene.clone();
    run.solver.substeps = ctx.pick(8, 1);
    let mut sim = ctx.sim(&run)?;
    // Velocity is d / h of the run; the reference uses the scene's own h.
    let h_run = run.solver.h();
    let h = scene.solver.h();
    let mut c = Checks::new();
    let mut worst = 0.0f64;
    let mut angle = 0.0f64;
    let mut prev = 0.0f64;
    let mut speed = BEAD_V;
    let mut max_speed = 0.0f64;
    for _ in 0..ctx.scenario.steps {
        sim.step(1)?;
        let m = sim.metrics()?;
        worst = worst.max(m.guide_error_max);
        let p = sim.positions()?[0];
        let a = p.z.atan2(p.x);
        let mut da = a - prev;
        if da > std::f64::consts::PI {
            da -= std::f64::consts::TAU;
        } else if da < -std::f64::consts::PI {
            da += std::f64::consts::TAU;
        }
        angle += da;
        prev = a;
        speed = sim.displacements()?[0].length() / h_run;
        max_speed = max_speed.max(speed);
    }
    let t = ctx.scenario.steps as f64 * scene.solver.dt;
    let n = ctx.scenario.steps as u64 * scene.solver.substeps as u64;
    let x0 = rounded(&scene, scene.particles.positions[0]);
    let xr = bead_circle_reference(x0, DVec3::new(0.0, 0.0, BEAD_V), scene.forces.gravity, h, n);
    let x = sim.positions()?[0];
    c.le("max guide error (m)", worst, 1e-5);
    let tol = if eps(sim.plan()) > 1e-10 { 1e-3 } else { 1e-9 };
    c.le("|x - x_exact_discrete| at the end (m)", x.distance(xr), tol);
    c.ge("final speed / v0", speed / BEAD_V, 0.97);
    c.le("max speed / v0", max_speed / BEAD_V, 1.001);
    c.near("arc travelled / (v0·t)", angle / (BEAD_V * t), 1.0, 0.03);
    c.key(worst);
    Ok(c)
}
