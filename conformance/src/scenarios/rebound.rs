//! Restitution: a particle dropped on a plane rebounds to e²·h, a pair
//! colliding head-on separates at e times its approach speed, and a particle
//! resting on the floor stays at rest.

use super::common::*;
use particula_core::Material;

/// The coefficient of restitution.
const E: f64 = 0.5;
/// Drop height of the lowest point above the floor (m).
const DROP: f64 = 1.0;
const RADIUS: f64 = 0.1;
/// The pair: masses 1 and 3 at +2 and −2 m/s along x, high above the floor.
const PAIR_Y: f64 = 20.0;

pub(super) fn rebound_with(e: f64) -> Scene {
    let mut b = SceneBuilder::new();
    b.particle(DVec3::new(0.0, DROP + RADIUS, 0.0), RADIUS, 1.0);
    b.particle(DVec3::new(2.0, RADIUS, 0.0), RADIUS, 1.0);
    let p = b.particle(DVec3::new(4.0, PAIR_Y, 0.0), RADIUS, 1.0);
    let q = b.particle(DVec3::new(5.0, PAIR_Y, 0.0), RADIUS, 1.0 / 3.0);
    b.velocity(p, DVec3::new(2.0, 0.0, 0.0));
    b.velocity(q, DVec3::new(-2.0, 0.0, 0.0));
    b.collider(Collider::Plane {
        point: DVec3::ZERO,
        normal: DVec3::Y,
    });
    b.collisions(GridStrategy::LinkedCells);
    b.material(Material {
        restitution: e,
        ..Material::default()
    });
    jacobi(&mut b);
    b.solver().substeps = Some(4);
    b.solver().iterations = Some(2);
    b.build()
}

pub(super) fn rebound_scene() -> Scene {
    rebound_with(E)
}

/// 60 steps (1 s, h = 1/240 s), the heights read after every step.
/// * Drop: the highest point after the bounce is e²·h (continuous: impact
///   at v = √(2gh), rebound at e·v). Bound, from the discretisation: the
///   impact substep's predicted position is up to v·h below the floor, so
///   the speed restitution sees is that of a fall up to v·h longer (height
///   e²·(h + v·h)); the displacement form's speed is that of the half
///   substep, off by g·h, shifting the apex by e·v·h; and reading once per
///   step dt misses the apex by at most ½·g·dt². Together
///   (e² + e)·v·h + ½·g·dt² + g·h² ≈ 0.015 m on 0.25 m: e⁴·h (restitution
///   applied twice) or e·h would fail, as the twin (e = 0: no rebound) does.
///   Restitution's correction 20 % weaker (restitution×0.8: the stage's
///   change Δ of (E12c) times 0.8) leaves the normal displacement at
///   v + 0.8·(−e·v̄ − v) = 0.8·e·|v̄| − 0.2·y₀, where v̄ is the impact
///   substep's predicted displacement and v = −y₀ what the plane's
///   projection left of it (y₀: the height of the lowest point at the
///   substep's start, 0 ≤ y₀ < |v̄|). So it rebounds at
///   (0.8·e·|v̄| − 0.2·y₀)/h, between (0.8·e − 0.2)·v and 0.8·e·v: apex
///   between (0.8e − 0.2)²·h = 0.04 m and (0.8·e)²·h = 0.16 m, at least
///   0.09 m off, six times the bound. Here the discrete fall (Verlet from
///   rest, h = 1/240 s) reaches the plane in substep 108 with
///   |v̄|/h = 4.4145 m/s and y₀ = 0.866·|v̄|, so the rebound is
///   1.0010 m/s and the apex 0.0490 m — what is measured (0.049 m); the
///   correct stage gives 2.2072 m/s (e·|v̄|/h), apex 0.2437 m.
/// * Head-on pair (masses 1 and 3, ±2 m/s, no force along x): the relative
///   normal speed after is e times the approach, split by inverse mass, so
///   v₁ = v_cm − e·u·m₂/(m₁+m₂) = −2.5 m/s and v₂ = −0.5 m/s, with
///   v_cm = −1 m/s. Exact up to f32 rounding of d (ε·|d|, ≈ 1e-7 m/s) and
///   of the positions entering d/h (spacing(20 m)/h ≈ 4e-4 m/s): 1e-3 m/s.
///   restitution×0.8 leaves a relative speed of 0.8·e·u: v₁ = −2.2, v₂ =
///   −0.6 m/s, 0.3 and 0.1 m/s off, a hundred times the bound.
/// * Resting particle: its approach per substep, g·h², is below the
///   threshold 2·g·h², so it stays inelastic: height within
///   N·spacing(r) + g·h² of r, speed below g·h + 1e-3 m/s.
pub(super) fn rebound(ctx: &mut Ctx<'_>) -> Result<Checks, Interrupted> {
    let scene = ctx.pick(rebound_scene(), rebound_with(0.0));
    let mut sim = ctx.sim(&scene)?;
    let h = h_of(&scene);
    let dt = scene.solver.dt;
    let g = 9.81;
    let steps = ctx.scenario.steps;
    let mut apex = f64::NEG_INFINITY;
    let mut bounced = false;
    let mut rest_dev = 0.0f64;
    for _ in 0..steps {
        sim.step(1)?;
        let (x, d) = sim.state()?;
        if d[0].y > 0.0 {
            bounced = true;
        }
        if bounced {
            apex = apex.max(x[0].y - RADIUS);
        }
        rest_dev = rest_dev.max((x[1].y - RADIUS).abs());
    }
    let (x, d) = sim.state()?;
    let e = eps(sim.plan());
    let v = (2.0 * g * DROP).sqrt();
    let mut c = Checks::new();
    let tol = (E * E + E) * v * h + 0.5 * g * dt * dt + g * h * h;
    c.near("rebound apex above the floor (m)", apex, E * E * DROP, tol);
    let n = (steps * counts(&scene).0) as f64;
    c.le(
        "resting particle: |height − r| (m)",
        rest_dev,
        n * spacing(e, 2.0 * RADIUS) + g * h * h,
    );
    c.le(
        "resting particle: speed (m/s)",
        d[1].length() / h,
        g * h + 1e-3,
    );
    let (v1, v2) = (d[2].x / h, d[3].x / h);
    c.near("pair: v_x of mass 1 after (m/s)", v1, -2.5, 1e-3);
    c.near("pair: v_x of mass 3 after (m/s)", v2, -0.5, 1e-3);
    c.that("pair separated", x[3].x - x[2].x > 2.0 * RADIUS, || {
        format!("distance {}", x[3].x - x[2].x)
    });
    c.key((apex - E * E * DROP).abs());
    Ok(c)
}

/// The scenario's metadata: what it shows, its twin, what it must catch
/// and how it is run (the table is [`crate::scenarios::all`]).
pub const SCENARIO: Scenario = Scenario {
    name: "rebound",
    twin: "restitution off (e = 0): nothing rebounds",
    must_catch: &[Degradation::RestitutionWeak],
    summary: "restitution e = 0.5: a drop from 1 m rebounds to e²·h, a head-on pair (masses 1, 3) leaves at e times its approach, a resting particle stays at rest",
    metric: "|apex - e²h| (m)",
    scene: rebound_scene,
    steps: 60,
    ensemble: None,
    check: rebound,
    agreement_tol: 1e-5,
};
