//! Per-collider restitution (docs/MODEL.md §3.3): particles dropped from
//! 1 m on two box floors, each with its own coefficient over the scene's,
//! rebound to e₁²·h and e₂²·h; a particle resting on the bouncier floor
//! stays at rest.

use super::collider_friction::boxes_on_jacobi;
use super::common::*;
use particula_core::Material;

const RADIUS: f64 = 0.1;
/// Drop height of the lowest point above the floors (m).
const DROP: f64 = 1.0;
/// The scene's coefficient, and the two floors' own.
const E_SCENE: f64 = 0.3;
const E_FLOORS: [f64; 2] = [0.5, 0.8];

/// Two box floors (tops at y = 0; x in [−1, 1] and [2, 4]), a particle
/// dropped over the middle of each and one resting on the second. `own`:
/// the floors carry their coefficients (false: the twin, the scene's
/// e = 0.3 for both).
pub(super) fn collider_restitution_with(own: bool) -> Scene {
    let mut b = SceneBuilder::new();
    b.particle(DVec3::new(0.0, DROP + RADIUS, 0.0), RADIUS, 1.0);
    b.particle(DVec3::new(3.0, DROP + RADIUS, 0.0), RADIUS, 1.0);
    b.particle(DVec3::new(3.5, RADIUS, 0.5), RADIUS, 1.0);
    b.material(Material {
        restitution: E_SCENE,
        ..Material::default()
    });
    let floors = [0.0, 3.0].map(|x| {
        (
            DVec3::new(x - 1.0, -1.0, -1.0),
            DVec3::new(x + 1.0, 0.0, 1.0),
        )
    });
    let floors = [0, 1].map(|k| {
        let m = Material {
            restitution: E_FLOORS[k],
            ..Material::default()
        };
        (floors[k].0, floors[k].1, m)
    });
    boxes_on_jacobi(b, &floors, own)
}

pub(super) fn collider_restitution_scene() -> Scene {
    collider_restitution_with(true)
}

/// 60 steps (1 s, h = 1/240 s), the heights read after every step.
/// * Drops: the highest point after the bounce on floor k is e_k²·h, with
///   `rebound`'s discretisation bound for each e: (e² + e)·v·h (the
///   impact substep's predicted position up to v·h below the floor, the
///   displacement form's half-substep speed) + ½·g·dt² (apex read once per
///   step) + g·h², ≈ 0.015 m for e = 0.5 and 0.028 m for e = 0.8. The
///   second bounce (e⁴·h) is lower, so the highest point is the first's.
/// * Resting particle on the e = 0.8 floor: its approach per substep, g·h²,
///   is below the threshold 2·g·h², so it stays inelastic: height within
///   N·spacing(r) + g·h² of r.
///
/// The twin (the floors' coefficients ignored, the scene's e = 0.3 used)
/// rebounds both to 0.09 m, 0.16 and 0.55 m below their answers, and
/// fails both drop checks.
pub(super) fn collider_restitution(ctx: &mut Ctx<'_>) -> Result<Checks, Interrupted> {
    let scene = collider_restitution_with(!ctx.degraded);
    let mut sim = ctx.sim(&scene)?;
    let h = h_of(&scene);
    let dt = scene.solver.dt;
    let g = 9.81;
    let steps = ctx.steps();
    let mut apex = [f64::NEG_INFINITY; 2];
    let mut bounced = [false; 2];
    let mut rest_dev = 0.0f64;
    for _ in 0..steps {
        sim.step(1)?;
        let (x, d) = sim.state()?;
        for k in 0..2 {
            bounced[k] |= d[k].y > 0.0;
            if bounced[k] {
                apex[k] = apex[k].max(x[k].y - RADIUS);
            }
        }
        rest_dev = rest_dev.max((x[2].y - RADIUS).abs());
    }
    let e = eps(sim.plan());
    let v = (2.0 * g * DROP).sqrt();
    let mut c = Checks::new();
    let mut worst = 0.0f64;
    for (k, ek) in E_FLOORS.into_iter().enumerate() {
        let tol = (ek * ek + ek) * v * h + 0.5 * g * dt * dt + g * h * h;
        let want = ek * ek * DROP;
        c.near(
            &format!("rebound apex above floor {k} (own e = {ek}) (m)"),
            apex[k],
            want,
            tol,
        );
        worst = max_nan(worst, (apex[k] - want).abs());
    }
    let n = (steps * counts(&scene).0) as f64;
    c.le(
        "resting particle: |height − r| (m)",
        rest_dev,
        n * spacing(e, 2.0 * RADIUS) + g * h * h,
    );
    c.key(worst);
    Ok(c)
}

/// The scenario's metadata: what it shows, its twin, what it must catch
/// and how it is run (the table is [`crate::scenarios::all`]).
pub const SCENARIO: Scenario = Scenario {
    name: "collider_restitution",
    twin: "the floors' own coefficients ignored (the scene's e = 0.3 for both): both rebound to 0.09 m",
    must_catch: &[Degradation::RestitutionWeak],
    summary: "drops from 1 m on two box floors with their own e = 0.5 and 0.8 (scene e = 0.3) rebound to e²·h each; a particle resting on a floor stays at rest",
    metric: "max |apex - e²h| (m)",
    scene: collider_restitution_scene,
    steps: 60,
    ensemble: None,
    check: collider_restitution,
    agreement_tol: 1e-5,
};
