//! Per-collider friction (docs/MODEL.md §3.2): two particles on two box
//! colliders under gravity tilted by 40°, each box with its own material
//! over the scene's: on the "rubber" box (μ_s = μ_k = 1 > tan 40°) the
//! particle sticks, on the "ice" box (μ_s = μ_k = 0.1) it slides with
//! a = g·(sin θ − 0.1·cos θ), while the scene's material (μ_s = 0.6,
//! μ_k = 0.4, `scenarios/slope.rs`) would make both slide alike.

use super::common::*;
use super::slope::{MU_K, MU_S, SLIDE_DEG};
use particula_core::Material;

const RADIUS: f64 = 0.1;
/// The rubber box's coefficients: μ_s above tan 40° = 0.839, so it sticks.
const MU_RUBBER: f64 = 1.0;
/// The ice box's coefficients: the particle slides, faster than on the
/// scene's material.
const MU_ICE: f64 = 0.1;

/// The scene: gravity g·(sin θ, −cos θ, 0) (down the "slope" is +x), a
/// rubber box with its top at y = 0 and an ice box with its top at y = −2
/// under it, a particle resting on each (0.9 m from the other box, so
/// each particle touches only its own). `own`: the boxes carry their
/// materials (false: the twin, the scene's material for both).
pub(super) fn collider_friction_with(own: bool) -> Scene {
    let g = 9.81;
    let t = SLIDE_DEG.to_radians();
    let mut b = SceneBuilder::new();
    b.particle(DVec3::new(0.0, RADIUS, 0.0), RADIUS, 1.0);
    b.particle(DVec3::new(0.0, -2.0 + RADIUS, 0.0), RADIUS, 1.0);
    b.gravity(DVec3::new(g * t.sin(), -g * t.cos(), 0.0));
    b.material(Material {
        static_friction: MU_S,
        kinetic_friction: MU_K,
        restitution: 0.0,
    });
    let boxes = [
        (
            DVec3::new(-1.0, -1.0, -1.0),
            DVec3::new(4.0, 0.0, 1.0),
            MU_RUBBER,
        ),
        (
            DVec3::new(-1.0, -3.0, -1.0),
            DVec3::new(4.0, -2.0, 1.0),
            MU_ICE,
        ),
    ];
    let boxes = boxes.map(|(min, max, mu)| (min, max, Material::default().with_friction(mu)));
    boxes_on_jacobi(b, &boxes, own)
}

/// Adds each obstacle box `(min, max, material)`, with its own material
/// when `own` (else the scene's), and builds the scene with Jacobi, 4
/// substeps × 2 iterations: what `collider_friction` and
/// `collider_restitution` share.
pub(super) fn boxes_on_jacobi(
    mut b: SceneBuilder,
    boxes: &[(DVec3, DVec3, Material)],
    own: bool,
) -> Scene {
    for &(min, max, m) in boxes {
        let c = Collider::Box {
            min,
            max,
            side: Side::Outside,
        };
        if own {
            b.collider_with_material(c, m);
        } else {
            b.collider(c);
        }
    }
    jacobi(&mut b);
    b.solver().substeps = Some(4);
    b.solver().iterations = Some(2);
    b.build()
}

pub(super) fn collider_friction_scene() -> Scene {
    collider_friction_with(true)
}

/// 60 steps (1 s, h = 1/240 s). Each box top is a plane of normal +y
/// under gravity tilted by θ: per substep (docs/MODEL.md §3.2) the
/// integration moves a resting particle g·h² along the tilted gravity, the
/// box removes the normal part (depth g·cos θ·h²) and the box's friction
/// compares the slip g·sin θ·h² with μ_s·depth — `incline_friction`'s
/// discretisation with the slope's coefficients replaced by each box's.
/// * Ice (μ = 0.1, tan θ > μ_s): the particle slides s_N = a·h²·N(N+1)/2
///   along +x, a = g·(sin θ − μ_k·cos θ) = 5.55 m/s², Verlet's exact answer
///   for a constant acceleration, within [`ballistic_tolerance`] for N
///   substeps with positions up to 3 m (its coordinates), and the same
///   bound for the continuous ½·a·t² plus the integrator's ½·a·h·t.
/// * Rubber (μ_s = 1 > tan θ): moved ≤ N·(3·spacing(0.2 m) + 4ε·g·h²),
///   `incline_friction`'s sticking bound (three roundings of x per
///   substep, the cancelled slip's rounding).
///
/// The twin (the boxes' materials ignored, the scene's μ_s = 0.6, μ_k =
/// 0.4 used) slides both at a = 3.30 m/s²: 1.66 m instead of 2.79 m on
/// ice, 1.66 m instead of 0 on rubber, and fails both checks.
pub(super) fn collider_friction(ctx: &mut Ctx<'_>) -> Result<Checks, Interrupted> {
    let scene = collider_friction_with(!ctx.degraded);
    let steps = ctx.steps();
    let g = 9.81;
    let mut sim = ctx.sim(&scene)?;
    let x0 = sim.positions()?.to_vec();
    sim.step(steps)?;
    let x = sim.positions()?.to_vec();
    let h = h_of(&scene);
    let n = (steps * counts(&scene).0) as f64;
    let t = SLIDE_DEG.to_radians();
    let a = g * (t.sin() - MU_ICE * t.cos());
    let exact = a * h * h * n * (n + 1.0) / 2.0;
    let time = n * h;
    let e = eps(sim.plan());
    let tol = ballistic_tolerance(e, n as u64, 3.0, a * time * h, exact);
    let mut c = Checks::new();
    let s = x[1].x - x0[1].x;
    c.near("ice box: slide distance along +x (m)", s, exact, tol);
    c.near(
        "ice box: slide distance − ½·a·t² (m), the integrator's ½·a·h·t",
        s - 0.5 * a * time * time,
        0.5 * a * h * time,
        tol,
    );
    let moved = x[0].distance(x0[0]);
    let bound = n * (3.0 * spacing(e, 2.0 * RADIUS) + 4.0 * e * g * h * h);
    c.le("rubber box: sticking particle moved (m)", moved, bound);
    c.key((s - exact).abs());
    Ok(c)
}

/// The scenario's metadata: what it shows, its twin, what it must catch
/// and how it is run (the table is [`crate::scenarios::all`]).
pub const SCENARIO: Scenario = Scenario {
    name: "collider_friction",
    twin: "the colliders' own materials ignored (the scene's μ_s = 0.6, μ_k = 0.4 for both boxes): both particles slide alike",
    must_catch: &[Degradation::FrictionWeak],
    summary: "gravity tilted 40°, a particle on a rubber box (own μ = 1) sticks and one on an ice box (own μ = 0.1) slides at g(sin θ − μ_k cos θ), under a scene material of μ_s = 0.6, μ_k = 0.4",
    metric: "|s - s_exact| (m)",
    scene: collider_friction_scene,
    steps: 60,
    ensemble: None,
    check: collider_friction,
    agreement_tol: 1e-5,
};
