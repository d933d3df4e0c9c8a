//! A particle on a rigid anchor: length kept, large-angle period.

use super::*;

pub(super) const PENDULUM_L: f64 = 1.0;
pub(super) const PENDULUM_THETA0: f64 = std::f64::consts::FRAC_PI_3;

pub(super) fn pendulum_scene() -> Scene {
    let mut b = SceneBuilder::new();
    let (s, co) = PENDULUM_THETA0.sin_cos();
    let i = b.particle(DVec3::new(PENDULUM_L * s, -PENDULUM_L * co, 0.0), 0.05, 1.0);
    b.anchor(i, DVec3::ZERO);
    jacobi(&mut b);
    let sv = b.solver();
    sv.substeps = 32;
    sv.iterations = 1;
    b.build()
}

/// A particle on a rigid 1 m anchor (a bar to a fixed point) released at
/// rest from 60°, 32 substeps at 60 Hz (h = 1/1920 s), one iteration (the
/// projection onto a sphere is exact in one). Sampled every step for 300
/// steps (5 s ≈ 2.3 periods).
///
/// * Length kept: | |x| − L | ≤ 1e-5 m at every sample (f32 normalisation
///   leaves a few ε·L ≈ 4e-7 m; 1e-5 is 25× that).
/// * Period, from all zero crossings of x (linear interpolation between
///   samples; x(t) is nearly linear there; consecutive crossings are half a
///   period apart), against the exact large-angle period
///   T = 4√(L/g)·K(sin(θ0/2)) = 2.15287 s: within 0.6%. The integrator's
///   own phase error is O((ωh)²) ≈ 1e-6; the position projection loses
///   energy at first order in h (the radial part of each step's motion is
///   removed from the velocity), so the amplitude shrinks and the period
///   with it: measured on cpu −1.6%, −0.86%, −0.45%, −0.23%, −0.12% at 4, 8,
///   16, 32, 64 substeps. 0.6% is 2.5× the expected error at 32 substeps and
///   still rejects the small-angle period 2π√(L/g) = 2.006 s (−6.8%).
/// * Amplitude in the last period: at least 95% of θ0 (measured ≈ 98%).
pub(super) fn pendulum(ctx: &mut Ctx<'_>) -> Result<Checks, Stop> {
    let mut scene = pendulum_scene();
    if ctx.degraded {
        // Twin: 4 substeps (period error ≈ −1.6%, beyond the 0.6% bound).
        scene.solver.substeps = 4;
    }
    let mut sim = ctx.sim(&scene)?;
    let dt = scene.solver.dt;
    let steps = ctx.scenario.steps;
    let mut c = Checks::new();
    let mut prev_x = sim.positions()?[0].x;
    let mut crossings = Vec::new();
    let mut worst_len = 0.0f64;
    let mut last_period_max_angle = 0.0f64;
    let exact = reference::pendulum_period(PENDULUM_L, 9.81, PENDULUM_THETA0);
    let t_end = steps as f64 * dt;
    for k in 1..=steps {
        sim.step(1)?;
        let p = sim.positions()?[0];
        worst_len = worst_len.max((p.length() - PENDULUM_L).abs());
        if (prev_x < 0.0) != (p.x < 0.0) {
            let f = -prev_x / (p.x - prev_x);
            crossings.push((k as f64 - 1.0 + f) * dt);
        }
        if k as f64 * dt > t_end - exact {
            last_period_max_angle = last_period_max_angle.max(p.x.atan2(-p.y).abs());
        }
        prev_x = p.x;
    }
    c.le("max | |x| - L | (m)", worst_len, 1e-5);
    let err = if crossings.len() >= 3 {
        let period =
            2.0 * (crossings[crossings.len() - 1] - crossings[0]) / (crossings.len() - 1) as f64;
        let rel = (period - exact) / exact;
        c.le(
            &format!("period {period:.5} s vs exact {exact:.5} s: |relative error|"),
            rel.abs(),
            0.006,
        );
        rel.abs()
    } else {
        c.that("at least three zero crossings", false, || {
            format!("found {}", crossings.len())
        });
        f64::NAN
    };
    c.ge(
        "amplitude in the last period / θ0",
        last_period_max_angle / PENDULUM_THETA0,
        0.95,
    );
    c.key(err);
    Ok(c)
}
