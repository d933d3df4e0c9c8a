//! The scenarios. Each one states its scene, its steps, its checks with the
//! tolerance of each and why, and the key metric it records.
//!
//! Conventions: y is up, gravity is −9.81 m/s² along y unless a scene says
//! otherwise, state is f32 (every backend has it), and the relaxation order
//! is Jacobi (every backend has it) except where a scenario is about
//! Gauss–Seidel. `ε` is the machine epsilon of the state precision.
//!
//! Rounding bound used by the ballistic scenarios (docs/MODEL.md §2, §7):
//! one step rounds `d` once (`d ← δ·d + a·h²`, relative ε/2) and `x` once
//! (`x ← x + d`, half the float spacing at |x|), so after n steps the error
//! in `d` is at most n·ε·|d|max and the error in `x` at most
//! n·spacing(|x|max) + n²·ε·|d|max (each step's `d` error is carried into
//! every later `x`; one full spacing per step is a factor 2 over the worst
//! case), plus ε·(distance travelled) for rounding the constant a·h² once.
//! [`ballistic_tolerance`] is that bound. For the particle falling along y
//! at y = 1000 m in f32 (spacing 6.1e-5 m) it is 60·6.1e-5 ≈ 3.7e-3 m
//! after 60 steps; the displacement's own bound, 61·ε·|d| ≈ 1.2e-6 m, is
//! what the displacement form buys — the textbook x_t − x_{t−h} would carry
//! one spacing (6e-5 m) of error into every step's velocity.

//!
//! Cross-backend agreement tolerances (`agreement_tol`, 10 steps of the
//! primary scene in f32 Jacobi, positions and displacements, plus a rounding
//! allowance 2·steps·ε·|value| added by the harness): 1e-5 m for pure
//! integration (the same two additions per step; only fused multiply–adds
//! can differ); 1e-6 m for `unequal_masses` (one projection); 1e-4 m for
//! constraints (normalisations: device sqrt and division may round
//! differently, and relaxation iterates them); 1e-3 m for contact-rich
//! scenes (a GPU sums a particle's contact corrections in grid-build order,
//! and a pair within rounding of touching may switch in or out). Measured:
//! rayon is bit-identical to cpu everywhere; the gpu backend on llvmpipe is
//! bit-identical except `sphere_container` (6e-8 m), `grid_strategies`
//! (1e-6 m) and `dense_cluster` (4e-6 m).

use crate::harness::{Ctx, Stop};
use crate::reference;
use crate::scenario::{eps, Checks, Scenario};
use glam::{DVec3, UVec3};
use particula_core::metrics::contact_pairs;
use particula_core::rng::SplitMix64;
use particula_core::{
    scenes, Attribute, Collider, GridStrategy, GuideShape, Order, Precision, Scene, SceneBuilder,
    Side,
};

/// Every scenario, in report order.
pub fn all() -> &'static [Scenario] {
    &SCENARIOS
}

/// The scenario called `name`.
pub fn by_name(name: &str) -> Option<&'static Scenario> {
    all().iter().find(|s| s.name == name)
}

/// The scenarios' names, in report order (the same list as [`all`]; the
/// test macro [`crate::backend_tests!`] checks that it covers all of them).
pub fn names() -> Vec<&'static str> {
    all().iter().map(|s| s.name).collect()
}

static SCENARIOS: [Scenario; 24] = [
    Scenario {
        name: "free_fall",
        twin: "one substep more (h = dt/2): the bound must resolve the integrator's ½·g·h·t offset",
        summary: "particles at rest under gravity, at y = 10 m and y = 1000 m (f32 spacing 6e-5 m): exact discrete free fall",
        metric: "max |x - x_exact| (m)",
        scene: free_fall_scene,
        steps: 60,
        check: free_fall,
        agreement_tol: 1e-5,
    },
    Scenario {
        name: "projectile",
        twin: "4 substeps instead of 3",
        summary: "particles thrown with initial velocities, 3 substeps: exact discrete parabola",
        metric: "max |x - x_exact| (m)",
        scene: projectile_scene,
        steps: 90,
        check: projectile,
        agreement_tol: 1e-5,
    },
    Scenario {
        name: "damping",
        twin: "2 substeps instead of 1 (same δ per base step)",
        summary: "δ = 0.95 without gravity (geometric decay) and with gravity (terminal velocity): exact",
        metric: "max |x - x_exact| (m)",
        scene: damping_scene,
        steps: 60,
        check: damping,
        agreement_tol: 1e-5,
    },
    Scenario {
        name: "pendulum",
        twin: "4 substeps instead of 32",
        summary: "particle on a 1 m anchor released at 60°: length kept, period against 4√(L/g)·K(sin 30°)",
        metric: "period error (relative)",
        scene: pendulum_scene,
        steps: 300,
        check: pendulum,
        agreement_tol: 1e-4,
    },
    Scenario {
        name: "catenary",
        twin: "15 iterations instead of 30",
        summary: "16-link chain, 3 m long, pinned 2 m apart, settles onto the catenary",
        metric: "max |y - y_catenary| / span",
        scene: catenary_scene,
        steps: 120,
        check: catenary,
        agreement_tol: 1e-4,
    },
    Scenario {
        name: "cloth",
        twin: "8 iterations instead of 16",
        summary: "8×8 cloth (structural + shear bars) hanging from two corners: bounded strain",
        metric: "max bar strain",
        scene: cloth_scene,
        steps: 120,
        check: cloth,
        agreement_tol: 1e-4,
    },
    Scenario {
        name: "head_on",
        twin: "masses ignored (every free particle mass 1)",
        summary: "two head-on collisions (±5 m/s; masses 1 and 3 at 6 and −1 m/s): no overlap, momentum kept, symmetric, inelastic",
        metric: "|ΔP| (kg·m/s)",
        scene: head_on_scene,
        steps: 60,
        check: head_on,
        agreement_tol: 1e-4,
    },
    Scenario {
        name: "unequal_masses",
        twin: "masses ignored (every free particle mass 1)",
        summary: "overlapping contact and a bar 0.5 m too short between masses 1 and 4: corrections split 4:1 by inverse mass",
        metric: "max correction error (m)",
        scene: unequal_masses_scene,
        steps: 1,
        check: unequal_masses,
        agreement_tol: 1e-6,
    },
    Scenario {
        name: "pinned",
        twin: "the post not pinned but 1000× heavier (w = 1e-3)",
        summary: "pinned cloth row, pinned post hit by falling spheres, pinned particle given a velocity: none moves",
        metric: "max pinned displacement (m)",
        scene: pinned_scene,
        steps: 120,
        check: pinned,
        agreement_tol: 1e-4,
    },
    Scenario {
        name: "in_box",
        twin: "box collider 1e-5 m larger on every side",
        summary: "8 fast particles (up to 30 m/s) in a 2 m box collider: none ever leaves",
        metric: "max box violation (m)",
        scene: in_box_scene,
        steps: 300,
        check: in_box,
        agreement_tol: 1e-4,
    },
    Scenario {
        name: "sphere_container",
        twin: "1 iteration instead of 4",
        summary: "40 colliding spheres dropped inside a sphere collider: all stay inside, overlaps bounded",
        metric: "max penetration / r",
        scene: sphere_container_scene,
        steps: 120,
        check: sphere_container,
        agreement_tol: 1e-3,
    },
    Scenario {
        name: "bead_circle",
        twin: "1 substep instead of 8",
        summary: "bead on a horizontal circle guide, 2 m/s: stays on it, keeps its speed, travels v·t",
        metric: "max guide error (m)",
        scene: bead_circle_scene,
        steps: 120,
        check: bead_circle,
        agreement_tol: 1e-4,
    },
    Scenario {
        name: "bead_plane",
        twin: "2 substeps instead of 1",
        summary: "bead on a 30° plane guide slides with g·sin 30°: exact discrete free fall along the plane",
        metric: "max |x - x_exact| (m)",
        scene: bead_plane_scene,
        steps: 60,
        check: bead_plane,
        agreement_tol: 1e-5,
    },
    Scenario {
        name: "granular_pile",
        twin: "1 iteration instead of 2",
        summary: "128 spheres (r = 0.5) settle into a pile in a box, 4 substeps, 2 Jacobi iterations with averaging",
        metric: "max penetration / r",
        scene: granular_pile_scene,
        steps: 240,
        check: granular_pile,
        agreement_tol: 1e-3,
    },
    Scenario {
        name: "dense_cluster",
        twin: "1 step instead of 120 (not yet separated)",
        summary: "60 spheres (r = 0.5) in one grid cell, 5 of them coincident: they separate, no NaN",
        metric: "max penetration / r",
        scene: dense_cluster_scene,
        steps: 120,
        check: dense_cluster,
        agreement_tol: 1e-3,
    },
    Scenario {
        name: "grid_strategies",
        twin: "constraint averaging off",
        summary: "200 overlapping spheres: every grid strategy finds the reference contact set (metrics::contact_pairs)",
        metric: "max |x - x_reference_jacobi| (m)",
        scene: grid_scene,
        steps: 5,
        check: grid_strategies,
        agreement_tol: 1e-4,
    },
    Scenario {
        name: "rope_convergence",
        twin: "ω = 0.25 instead of 1 for Jacobi",
        summary: "20-link falling rope: Jacobi and coloured reach 1% strain, coloured in no more iterations, Jacobi within 4× coloured",
        metric: "Jacobi / coloured iterations to 1% strain",
        scene: rope_scene,
        steps: 30,
        check: rope_convergence,
        agreement_tol: 1e-4,
    },
    Scenario {
        name: "momentum_jacobi",
        twin: "masses ignored in the unequal-mass runs",
        summary: "dense 40-sphere cluster with bars, no gravity, Jacobi, averaging on/off, equal/unequal masses: momentum and centre of mass kept",
        metric: "max |ΔP| / bound",
        scene: momentum_scene,
        steps: momentum::STEPS,
        check: momentum_jacobi,
        agreement_tol: 1e-3,
    },
    Scenario {
        name: "momentum_coloured",
        twin: "masses ignored in the unequal-mass runs",
        summary: "the momentum cluster under the coloured order",
        metric: "max |ΔP| / bound",
        scene: momentum_scene,
        steps: momentum::STEPS,
        check: momentum_coloured,
        agreement_tol: 1e-3,
    },
    Scenario {
        name: "momentum_gauss_seidel",
        twin: "masses ignored in the unequal-mass runs",
        summary: "the momentum cluster under Gauss–Seidel (serial backends only)",
        metric: "max |ΔP| / bound",
        scene: momentum_scene,
        steps: momentum::STEPS,
        check: momentum_gauss_seidel,
        agreement_tol: 1e-3,
    },
    Scenario {
        name: "energy_closed",
        twin: "ω = 2 (over-relaxed contacts)",
        summary: "64 spheres thrown at each other, no gravity, δ = 1, averaging on/off: energy never grows from step to step",
        metric: "max step growth of E / rounding allowance",
        scene: energy_scene,
        steps: energy::STEPS,
        check: energy::check,
        agreement_tol: 1e-3,
    },
    Scenario {
        name: "forming_contact",
        twin: "1 iteration instead of 2",
        summary: "A overlaps B, C 0.05 m beyond B, 2 iterations: every grid strategy resolves the contact that forms (B–C)",
        metric: "max |x - x_reference| (m)",
        scene: forming_scene,
        steps: 1,
        check: forming_contact::check,
        agreement_tol: 1e-4,
    },
    Scenario {
        name: "substep_convergence",
        twin: "damping not converted per substep (δ per substep)",
        summary: "damped projectile with 1, 2, 4, 8 substeps: one trajectory, spread halving (O(h))",
        metric: "|x_4 - x_8| (m)",
        scene: substeps_scene,
        steps: substeps::STEPS,
        check: substeps::check,
        agreement_tol: 1e-5,
    },
    Scenario {
        name: "rope_gauss_seidel",
        twin: "the Gauss–Seidel run done with Jacobi",
        summary: "20-link falling rope: Gauss–Seidel reaches 1% strain in fewer iterations than Jacobi (serial backends only)",
        metric: "Jacobi / GS iterations to 1% strain",
        scene: rope_scene,
        steps: 30,
        check: rope_gauss_seidel,
        agreement_tol: 1e-4,
    },
];

pub mod energy;
pub mod forming_contact;
pub mod momentum;
pub mod substeps;

fn momentum_scene() -> Scene {
    momentum::scene(Order::Jacobi, true, true)
}
fn momentum_jacobi(ctx: &mut Ctx<'_>) -> Result<Checks, Stop> {
    momentum::check(ctx, Order::Jacobi)
}
fn momentum_coloured(ctx: &mut Ctx<'_>) -> Result<Checks, Stop> {
    momentum::check(ctx, Order::Coloured)
}
fn momentum_gauss_seidel(ctx: &mut Ctx<'_>) -> Result<Checks, Stop> {
    momentum::check(ctx, Order::GaussSeidel)
}
fn energy_scene() -> Scene {
    energy::scene(1.0, true)
}
fn forming_scene() -> Scene {
    forming_contact::scene(GridStrategy::MultiCell, 2)
}
fn substeps_scene() -> Scene {
    substeps::scene(4, substeps::DELTA)
}

// ---------------------------------------------------------------- helpers

/// The "masses ignored" twin: every free particle gets inverse mass 1
/// (pinned ones stay pinned), as a backend keeping only a pinned flag would.
pub fn masses_ignored(scene: &Scene) -> Scene {
    let mut s = scene.clone();
    let w: Vec<f64> = (0..s.len())
        .map(|i| {
            if s.particles.inv_mass.get(i) > 0.0 {
                1.0
            } else {
                0.0
            }
        })
        .collect();
    s.particles.inv_mass = Attribute::PerParticle(w);
    s
}

fn jacobi(b: &mut SceneBuilder) {
    b.solver().order = Order::Jacobi;
}

/// The state a backend starts from: the scene's positions rounded to the
/// state precision.
fn rounded(scene: &Scene, x: DVec3) -> DVec3 {
    match scene.solver.precision {
        Precision::F32 => x.as_vec3().as_dvec3(),
        Precision::F64 => x,
    }
}

/// The worst-case rounding bound of the module docs, for `n` integration
/// steps with positions up to `x_max`, displacements up to `d_max` and a
/// distance travelled `travel`.
pub fn ballistic_tolerance(eps: f64, n: u64, x_max: f64, d_max: f64, travel: f64) -> f64 {
    let n = n as f64;
    n * spacing(eps, x_max) + eps * (n * n * d_max + travel) + 1e-12
}

/// The spacing of floating-point numbers at `x` (one ulp: 2^⌊log₂ x⌋·ε,
/// between ε·x/2 and ε·x). A rounding of `x ← x + d` errs by at most half
/// of it; the bound uses one full spacing per step (a factor 2).
pub fn spacing(eps: f64, x: f64) -> f64 {
    if x > 0.0 {
        x.log2().floor().exp2() * eps
    } else {
        0.0
    }
}

fn initial_velocity(scene: &Scene, i: usize) -> DVec3 {
    scene
        .particles
        .velocities
        .get(i)
        .copied()
        .unwrap_or(DVec3::ZERO)
}

/// Runs a scene without constraints for the given step counts and compares
/// every particle with the closed-form integrator result (`damped` when
/// δ < 1, `discrete_free_fall` otherwise). Returns the largest position error.
fn ballistic(
    ctx: &mut Ctx<'_>,
    scene: &Scene,
    checkpoints: &[u32],
    c: &mut Checks,
) -> Result<f64, Stop> {
    // The twin runs with one more substep per step; the reference below is
    // always the primary scene's (h = dt / its substeps).
    let mut run = scene.clone();
    if ctx.degraded {
        run.solver.substeps += 1;
    }
    let mut sim = ctx.sim(&run)?;
    let h = scene.solver.h();
    let e = eps(sim.plan());
    let g = scene.forces.gravity;
    // Per substep: δ_h = δ^(h/dt) (docs/MODEL.md §2).
    let delta = scene.forces.damping_per_substep(scene.solver.substeps);
    let substeps = scene.solver.substeps as u64;
    let mut done = 0;
    let mut worst = 0.0f64;
    for &at in checkpoints {
        sim.step(at - done)?;
        done = at;
        let n = at as u64 * substeps;
        let (x, d) = sim.state()?;
        for (i, (xi, di)) in x.iter().zip(&d).enumerate() {
            let x0 = rounded(scene, scene.particles.positions[i]);
            let v0 = initial_velocity(scene, i);
            let (xr, dr) = if delta < 1.0 {
                reference::damped(x0, v0, g, h, delta, n)
            } else {
                reference::discrete_free_fall(x0, v0, g, h, n)
            };
            let x_max = x0.abs().max_element().max(xr.abs().max_element());
            let d_max = (v0.length() * h).max(dr.length());
            let travel = xr.distance(x0);
            let tol_x = ballistic_tolerance(e, n, x_max, d_max, travel);
            let tol_d = e * (n as f64 + 1.0) * d_max + 1e-15;
            let err = xi.distance(xr);
            worst = worst.max(err);
            c.near(
                &format!("particle {i} step {at}: |x - x_exact|"),
                err,
                0.0,
                tol_x,
            );
            c.near(
                &format!("particle {i} step {at}: |d - d_exact|"),
                di.distance(dr),
                0.0,
                tol_d,
            );
        }
    }
    Ok(worst)
}

// ---------------------------------------------------------------- free fall

fn free_fall_scene() -> Scene {
    let mut b = SceneBuilder::new();
    b.particle(DVec3::new(0.0, 10.0, 0.0), 0.1, 1.0);
    // Far from the origin, falling along the axis it is far on: the
    // displacement form keeps the velocity exact where the textbook
    // x_t − x_{t−h} cancels in f32 (docs/MODEL.md §2).
    b.particle(DVec3::new(0.0, 1000.0, 0.0), 0.1, 1.0);
    jacobi(&mut b);
    b.build()
}

/// Free fall from rest, compared with the exact discrete result
/// (`reference::discrete_free_fall`) after 10 and 60 steps, tolerance
/// [`ballistic_tolerance`]. Also checks that the offset from the continuous
/// ½·g·t² is the integrator's known ½·g·h·t (within the same tolerance plus
/// ε·½gt²): a backend must reproduce this integrator, not the continuous law.
fn free_fall(ctx: &mut Ctx<'_>) -> Result<Checks, Stop> {
    let scene = free_fall_scene();
    let mut c = Checks::new();
    let worst = ballistic(ctx, &scene, &[10, 60], &mut c)?;
    // The O(h) offset from the continuous solution, on particle 0.
    let mut run = scene.clone();
    run.solver.substeps += u32::from(ctx.degraded);
    let mut sim = ctx.sim(&run)?;
    sim.step(60)?;
    let y = sim.positions()?[0].y;
    let (h, t, g) = (scene.solver.h(), 60.0 * scene.solver.h(), -9.81);
    let cont = reference::continuous_free_fall(
        DVec3::new(0.0, 10.0, 0.0),
        DVec3::ZERO,
        scene.forces.gravity,
        t,
    )
    .y;
    let tol = ballistic_tolerance(eps(sim.plan()), 60, 10.0, 0.17, 5.0) + 1e-6;
    c.near(
        "offset from continuous ½gt² (m)",
        y - cont,
        0.5 * g * h * t,
        tol,
    );
    c.key(worst);
    Ok(c)
}

// ---------------------------------------------------------------- projectile

fn projectile_scene() -> Scene {
    let mut b = SceneBuilder::new();
    for (p, v) in [
        (DVec3::ZERO, DVec3::new(3.0, 4.0, 0.0)),
        (DVec3::new(1.0, 2.0, -1.0), DVec3::new(-2.0, 8.0, 1.0)),
        (DVec3::new(-5.0, 0.5, 2.0), DVec3::new(0.0, 0.0, -5.0)),
    ] {
        let i = b.particle(p, 0.1, 1.0);
        b.velocity(i, v);
    }
    jacobi(&mut b);
    b.solver().substeps = 3;
    b.build()
}

/// Initial velocities with 3 substeps per step (so h = dt/3 and n counts
/// substeps), compared with the exact discrete parabola after 1, 30 and 90
/// steps; tolerance [`ballistic_tolerance`].
fn projectile(ctx: &mut Ctx<'_>) -> Result<Checks, Stop> {
    let mut c = Checks::new();
    let worst = ballistic(ctx, &projectile_scene(), &[1, 30, 90], &mut c)?;
    c.key(worst);
    Ok(c)
}

// ---------------------------------------------------------------- damping

const DAMPING: f64 = 0.95;

fn damping_scene() -> Scene {
    let mut b = SceneBuilder::new();
    let i = b.particle(DVec3::new(0.0, 1.0, 0.0), 0.1, 1.0);
    b.velocity(i, DVec3::new(2.0, 0.0, -1.0));
    let j = b.particle(DVec3::new(3.0, 0.0, 0.0), 0.1, 1.0);
    b.velocity(j, DVec3::new(0.0, -4.0, 0.0));
    b.gravity(DVec3::ZERO);
    b.damping(DAMPING);
    jacobi(&mut b);
    b.build()
}

/// δ = 0.95 per step. Without gravity the displacement decays as δⁿ·d0 and
/// the particle stops at x0 + d0·δ/(1 − δ); with gravity the velocity tends
/// to the terminal g·h/(1 − δ). Both against the closed form
/// (`reference::damped`) with [`ballistic_tolerance`] (which also covers δ
/// rounded to f32: relative n·ε/2 in δⁿ). Also checks the decay ratio
/// |d_n|/|d_0| = δⁿ to 2·n·ε relative (δ's own rounding, n·ε/2, plus one
/// rounding of the product per step, n·ε/2, times a margin of 2).
fn damping(ctx: &mut Ctx<'_>) -> Result<Checks, Stop> {
    let mut c = Checks::new();
    let scene = damping_scene();
    let mut worst = ballistic(ctx, &scene, &[10, 60], &mut c)?;
    // The ratio, on particle 0 after 60 steps (the twin: one more substep).
    let mut run = scene.clone();
    run.solver.substeps += u32::from(ctx.degraded);
    let mut sim = ctx.sim(&run)?;
    sim.step(60)?;
    let d = sim.displacements()?[0];
    let d0 = DVec3::new(2.0, 0.0, -1.0) * scene.solver.h();
    let e = eps(sim.plan());
    c.near(
        "|d_60|/|d_0| against δ^60",
        d.length() / d0.length(),
        DAMPING.powi(60),
        2.0 * 60.0 * e * DAMPING.powi(60),
    );
    // With gravity: terminal velocity.
    let mut g = scene.clone();
    g.forces.gravity = DVec3::new(0.0, -9.81, 0.0);
    worst = worst.max(ballistic(ctx, &g, &[60, 300], &mut c)?);
    let mut run = g.clone();
    run.solver.substeps += u32::from(ctx.degraded);
    let mut sim = ctx.sim(&run)?;
    sim.step(300)?;
    let h = g.solver.h();
    let v = sim.displacements()?[1].y / h;
    let terminal = -9.81 * h / (1.0 - DAMPING);
    // v_n = terminal + δⁿ·(v0 − terminal): after 300 steps δ^300 ≈ 2e-7 of
    // the initial difference is left. Rounding of d is damped too: at most
    // (ε/2)·|d|/(1 − δ) = 10·ε·|d| ≈ 1.2e-6 relative; 1e-5 relative allows 8×.
    let v0 = -4.0;
    c.near(
        "velocity after 300 steps (m/s) against terminal g·h/(1−δ)",
        v,
        terminal,
        1e-5 * terminal.abs() + DAMPING.powi(300) * (v0 - terminal).abs(),
    );
    c.key(worst);
    Ok(c)
}

// ---------------------------------------------------------------- pendulum

const PENDULUM_L: f64 = 1.0;
const PENDULUM_THETA0: f64 = std::f64::consts::FRAC_PI_3;

fn pendulum_scene() -> Scene {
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
fn pendulum(ctx: &mut Ctx<'_>) -> Result<Checks, Stop> {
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

// ---------------------------------------------------------------- catenary

const CHAIN_LINKS: u32 = 16;
const CHAIN_SPAN: f64 = 2.0;
const CHAIN_LENGTH: f64 = 3.0;

/// The catenary scenario's scene (16-link chain pinned 2 m apart, starting as a V).
pub fn catenary_scene() -> Scene {
    // Start as a V of two straight halves with equal links of length S/N
    // (so the rest lengths are exactly S/N), bottom at the middle.
    let n = CHAIN_LINKS;
    let half = CHAIN_SPAN / 2.0;
    let depth = ((CHAIN_LENGTH / 2.0).powi(2) - half * half).sqrt();
    let mut b = SceneBuilder::new();
    for k in 0..=n {
        let t = k as f64 / (n as f64 / 2.0);
        let p = if t <= 1.0 {
            DVec3::new(-half + half * t, -depth * t, 0.0)
        } else {
            DVec3::new(half * (t - 1.0), -depth * (2.0 - t), 0.0)
        };
        b.particle(p, 0.02, 1.0);
    }
    for k in 0..n {
        b.bar(k, k + 1);
    }
    b.pin(0);
    b.pin(n);
    // δ = 0.96 per substep, given per base step (4 substeps): 0.96⁴.
    b.damping(0.96f64.powi(4));
    jacobi(&mut b);
    let s = b.solver();
    s.substeps = 4;
    s.iterations = 30;
    b.build()
}

/// The stretch Jacobi relaxation leaves in a bar that carries `load`
/// particles' weight, from the settings (docs/MODEL.md §2, §4.2–§4.3):
/// each substep gravity moves every particle by g·h², and over k
/// iterations the bar must take that back from the particles it holds.
/// Against a pinned end (w = 0) the free particle takes the whole mass
/// share of the correction, scaled by the shared divisor ω/c, so per
/// iteration it moves ω·C/c and at rest k·ω·C/c = load·g·h²: strain
/// C/ℓ = c·load·g·h²/(ω·k·ℓ), spread over `bars` bars sharing the load.
/// `g_h2` is g·h² (m).
pub fn bar_stretch(g_h2: f64, load: f64, c: f64, bars: f64, omega: f64, k: u32, l: f64) -> f64 {
    c * load * g_h2 / (bars * omega * k as f64 * l)
}

/// A 16-link chain of length 3 m pinned at (±1, 0) starts as a V and settles
/// (δ = 0.96⁴ per step, 4 substeps, 30 Jacobi iterations, 120 steps = 2 s,
/// about 40 e-folding times of the damping).
///
/// References (f64): the catenary through both ends with the chain's
/// length, a and the lowest point solved by Newton's method with nalgebra
/// (`reference::Catenary::through`), and the exact equilibrium of the
/// discrete chain of equal joint masses (`reference::discrete_chain`).
/// * Strain ≤ 2·coth(1/a)·[`bar_stretch`] for an end bar: it holds half
///   the 15 free joints (load 7.5), its free joint has c = 2 bars, and its
///   tension exceeds the weight it holds by coth(x_end/a) (the catenary's
///   slope at the pin). The estimate is 0.045% × 1.08; the factor 2 covers
///   what the column argument leaves out (the neighbouring bar relaxing
///   the same joint). Half the iterations (the twin) doubles the estimate.
/// * Shape: a chain with every bar stretched by that bound is a catenary of
///   length L·(1 + strain bound); the difference of its lowest point from
///   the exact one, Δ, bounds the sag a stretch can cause. Max vertical
///   deviation of the joints from the catenary ≤ gap + 1.5·Δ, where gap is
///   the discrete chain's own deviation from the continuous catenary
///   (computed: 0.0013·span for 16 links — point masses at the joints are
///   not a uniform chain); every joint within 1.5·Δ of the discrete
///   equilibrium. The 1.5 covers incomplete settling (δ^480 ≈ 3e-9 of the
///   start is left: none) and the strain's uneven spread.
/// * At rest: max speed ≤ 0.01 m/s (the damping leaves 3e-9 of the
///   initial ≈ 3 m/s).
fn catenary(ctx: &mut Ctx<'_>) -> Result<Checks, Stop> {
    let mut scene = catenary_scene();
    scene.solver.iterations = ctx.pick(30, 15);
    let mut sim = ctx.sim(&scene)?;
    sim.step(ctx.scenario.steps)?;
    let m = sim.metrics()?;
    let x = sim.positions()?.to_vec();
    let half = CHAIN_SPAN / 2.0;
    let cat =
        reference::Catenary::through(-half, 0.0, half, 0.0, CHAIN_LENGTH).map_err(Stop::Error)?;
    let chain = reference::discrete_chain(
        (-half, 0.0),
        (half, 0.0),
        CHAIN_LINKS as usize,
        CHAIN_LENGTH / CHAIN_LINKS as f64,
    )
    .map_err(Stop::Error)?;
    let gap = chain
        .iter()
        .map(|p| (p.1 - cat.y(p.0)).abs())
        .fold(0.0, f64::max);
    let primary = catenary_scene();
    let sv = &primary.solver;
    let links = CHAIN_LENGTH / CHAIN_LINKS as f64;
    let strain_bound = 2.0
        * (half / cat.a).tanh().recip()
        * bar_stretch(
            primary.forces.gravity.length() * sv.h() * sv.h(),
            (CHAIN_LINKS - 1) as f64 / 2.0,
            2.0,
            1.0,
            sv.omega,
            sv.iterations,
            links,
        );
    let stretched =
        reference::Catenary::through(-half, 0.0, half, 0.0, CHAIN_LENGTH * (1.0 + strain_bound))
            .map_err(Stop::Error)?;
    let sag = (stretched.y(stretched.x0) - cat.y(cat.x0)).abs();
    let dev_cat = x
        .iter()
        .map(|p| (p.y - cat.y(p.x)).abs())
        .fold(0.0, f64::max);
    let dev_chain = x
        .iter()
        .zip(&chain)
        .map(|(p, q)| ((p.x - q.0).powi(2) + (p.y - q.1).powi(2)).sqrt())
        .fold(0.0, f64::max);
    let mut c = Checks::new();
    c.that("finite", m.finite, || "NaN or infinity in the state".into());
    c.le(
        "max |y - y_catenary| / span",
        dev_cat / CHAIN_SPAN,
        (gap + 1.5 * sag) / CHAIN_SPAN,
    );
    c.le(
        "max |x - x_discrete_equilibrium| / span",
        dev_chain / CHAIN_SPAN,
        1.5 * sag / CHAIN_SPAN,
    );
    c.le("max bar strain", m.bar_strain_max, strain_bound);
    c.le("max speed (m/s)", m.max_speed, 0.01);
    c.key(dev_cat / CHAIN_SPAN);
    Ok(c)
}

// ---------------------------------------------------------------- cloth

/// The cloth scenario's scene (`scenes::cloth(8)` with 4 substeps).
pub fn cloth_scene() -> Scene {
    let mut s = scenes::cloth(8);
    s.solver.substeps = 4;
    s
}

/// `scenes::cloth(8)` with 4 substeps: 8×8 particles 0.1 m apart,
/// structural and shear bars, pinned at two corners, 16 Jacobi iterations
/// (with averaging) per substep at 60 Hz, 120 steps, strain sampled every
/// 10 steps.
/// * The two pinned corners stay exactly where they were (w = 0 is never
///   moved: tolerance 0).
/// * Max strain ≤ 4·[`bar_stretch`] with load 32 (each corner holds half
///   the cloth), c = 8 (the bar count of an interior particle, the largest
///   divisor), 3 bars at a corner sharing the load, ℓ = 0.1 m: 0.91%·4 =
///   3.6%. The factor 4 covers what the one-bar argument leaves out: the
///   load reaches the corner bars through a sheet that hangs folded and
///   inclined (not straight down a column), so the corner bars pull at an
///   angle and carry more than their share. A converged run (f64, 64
///   iterations) leaves 0.7%; half the iterations (the twin) doubles the
///   estimate and must fail.
/// * RMS strain ≤ a third of that (the strain concentrates at the two
///   corners; the other ≈ 200 bars carry less).
/// * No NaN.
fn cloth(ctx: &mut Ctx<'_>) -> Result<Checks, Stop> {
    let mut scene = cloth_scene();
    if ctx.degraded {
        scene.solver.iterations /= 2;
    }
    let mut sim = ctx.sim(&scene)?;
    let mut c = Checks::new();
    let (mut smax, mut srms) = (0.0f64, 0.0f64);
    for _ in 0..ctx.scenario.steps / 10 {
        sim.step(10)?;
        let m = sim.metrics()?;
        smax = smax.max(m.bar_strain_max);
        srms = srms.max(m.bar_strain_rms);
        if !m.finite && c.ok() {
            c.that("finite", false, || "NaN or infinity in the state".into());
        }
    }
    let x = sim.positions()?;
    for i in [0usize, 7] {
        let x0 = rounded(&scene, scene.particles.positions[i]);
        c.that(&format!("pinned corner {i} unmoved"), x[i] == x0, || {
            format!("moved to {} from {x0}", x[i])
        });
    }
    let sv = &cloth_scene().solver;
    let bound = 4.0
        * bar_stretch(
            scene.forces.gravity.length() * sv.h() * sv.h(),
            32.0,
            8.0,
            3.0,
            sv.omega,
            sv.iterations,
            0.1,
        );
    c.le("max bar strain", smax, bound);
    c.le("rms bar strain", srms, bound / 3.0);
    c.key(smax);
    Ok(c)
}

// ---------------------------------------------------------------- head-on

fn head_on_scene() -> Scene {
    let mut b = SceneBuilder::new();
    // Pair A: symmetric, ±5 m/s.
    let a0 = b.particle(DVec3::new(-1.0, 0.0, 0.0), 0.25, 1.0);
    let a1 = b.particle(DVec3::new(1.0, 0.0, 0.0), 0.25, 1.0);
    b.velocity(a0, DVec3::new(5.0, 0.0, 0.0));
    b.velocity(a1, DVec3::new(-5.0, 0.0, 0.0));
    // Pair B, 5 m away: mass 1 at +6 m/s against mass 3 at −1 m/s, so
    // P = 3 kg·m/s and the common velocity after is P / 4 kg = 0.75 m/s.
    let b0 = b.particle(DVec3::new(-1.0, 0.0, 5.0), 0.25, 1.0);
    let b1 = b.particle(DVec3::new(1.0, 0.0, 5.0), 0.25, 1.0 / 3.0);
    b.velocity(b0, DVec3::new(6.0, 0.0, 0.0));
    b.velocity(b1, DVec3::new(-1.0, 0.0, 0.0));
    b.gravity(DVec3::ZERO);
    b.collisions(GridStrategy::LinkedCells);
    jacobi(&mut b);
    b.solver().iterations = 4;
    b.build()
}

/// Two head-on collisions of spheres (r = 0.25), no gravity, 60 steps
/// (contact at ≈ 0.15 s and 0.21 s): pair A equal masses at ±5 m/s, pair B
/// masses 1 and 3 at +6 and −1 m/s. Contacts have zero restitution
/// (seed §3.3), so the pairs end touching and moving together.
/// * No overlap after: max penetration ≤ 1e-4·r (touching pairs sit at
///   exactly 2r up to f32 rounding of positions ≈ 1e-7 m = 4e-7·r).
/// * Momentum: |P_end − P_0| ≤ 1e-5·Σ m|v0| = 1.9e-4 kg·m/s (the pair
///   corrections are opposite and weighted by inverse mass, so Σ m·Δx = 0;
///   only the rounding of x, d and w = 1/3 in f32 remains).
/// * Symmetry of pair A: |x_0 + x_1| ≤ 1e-5 m, both at rest (|v| ≤ 1e-3 m/s).
/// * Pair B moves together at 0.75 m/s (perfectly inelastic): |v − 0.75| ≤
///   1e-3 m/s (velocity d/h carries position rounding ≈ ε·|x|/h ≈ 2e-5 m/s).
///   A backend splitting corrections half-and-half whatever the masses
///   ends at 2.5 m/s and breaks momentum.
fn head_on(ctx: &mut Ctx<'_>) -> Result<Checks, Stop> {
    let scene = head_on_scene();
    let run = ctx.pick(scene.clone(), masses_ignored(&scene));
    let mut sim = ctx.sim(&run)?;
    let p0 = sim.metrics()?.momentum;
    sim.step(ctx.scenario.steps)?;
    let m = sim.metrics()?;
    let (x, d) = sim.state()?;
    let h = scene.solver.h();
    let mut c = Checks::new();
    c.le("max penetration / r", m.penetration_max, 1e-4);
    let dp = (m.momentum - p0).length();
    c.le("|P_end - P_0| (kg·m/s)", dp, 1e-5 * 19.0);
    c.le("pair A: |x_0 + x_1| (m)", (x[0] + x[1]).length(), 1e-5);
    c.le("pair A: |v_0| (m/s)", d[0].length() / h, 1e-3);
    c.le("pair A: |v_1| (m/s)", d[1].length() / h, 1e-3);
    c.le(
        "pair A: distance - 2r (m)",
        (x[0].distance(x[1]) - 0.5).abs(),
        1e-5,
    );
    for i in [2, 3] {
        c.near(
            &format!("pair B: v_x of particle {i} (m/s)"),
            d[i].x / h,
            0.75,
            1e-3,
        );
    }
    c.key(dp);
    Ok(c)
}

// ---------------------------------------------------------------- unequal masses

fn unequal_masses_scene() -> Scene {
    let mut b = SceneBuilder::new();
    // Contact: overlap 0.2 between r = 0.5 spheres of mass 1 (w = 1) and 4 (w = 0.25).
    b.particle(DVec3::ZERO, 0.5, 1.0);
    b.particle(DVec3::new(0.8, 0.0, 0.0), 0.5, 0.25);
    // A bar of rest length 1.5 held at 1.0 (0.5 m too short), same masses, 10 m away.
    b.particle(DVec3::new(0.0, 0.0, 10.0), 0.1, 1.0);
    b.particle(DVec3::new(1.0, 0.0, 10.0), 0.1, 0.25);
    b.bar(2, 3);
    b.gravity(DVec3::ZERO);
    b.collisions(GridStrategy::SortedCells);
    jacobi(&mut b);
    b.solver().iterations = 1;
    let mut s = b.build();
    s.bars[0].length = Some(1.5);
    s
}

/// One step, one iteration, no gravity: the contact (overlap 0.2 m) and the
/// bar (0.5 m too short) are each projected once. The correction splits by
/// inverse mass, Δx_a = −w_a/(w_a+w_b)·C·n: the light particle (w = 1)
/// moves 0.8·C, the heavy one (w = 0.25) 0.2·C.
/// * Each correction within 1e-6 m of exact (values ≈ 0.1 m; f32 rounding
///   ≈ 1e-8 m).
/// * The centre of mass does not move: ≤ 1e-6 m.
fn unequal_masses(ctx: &mut Ctx<'_>) -> Result<Checks, Stop> {
    let scene = unequal_masses_scene();
    let run = ctx.pick(scene.clone(), masses_ignored(&scene));
    let mut sim = ctx.sim(&run)?;
    sim.step(1)?;
    let x = sim.positions()?.to_vec();
    let x0: Vec<DVec3> = scene
        .particles
        .positions
        .iter()
        .map(|p| rounded(&scene, *p))
        .collect();
    let expected = [
        DVec3::new(-0.16, 0.0, 0.0),
        DVec3::new(0.04, 0.0, 0.0),
        DVec3::new(-0.4, 0.0, 0.0),
        DVec3::new(0.1, 0.0, 0.0),
    ];
    let mut c = Checks::new();
    let mut worst = 0.0f64;
    for i in 0..4 {
        let e = (x[i] - x0[i] - expected[i]).length();
        worst = worst.max(e);
        c.le(&format!("particle {i}: |Δx - Δx_exact| (m)"), e, 1e-6);
    }
    for (a, b) in [(0, 1), (2, 3)] {
        let com0 = x0[a] + x0[b] * 4.0;
        let com = x[a] + x[b] * 4.0;
        c.le(
            &format!("pair {a}-{b}: centre-of-mass shift (m)"),
            (com - com0).length() / 5.0,
            1e-6,
        );
    }
    c.key(worst);
    Ok(c)
}

// ---------------------------------------------------------------- pinned

fn pinned_scene() -> Scene {
    let mut b = SceneBuilder::new();
    let cloth = b.cloth(
        DVec3::new(0.0, 0.0, 0.0),
        DVec3::new(0.1, 0.0, 0.0),
        DVec3::new(0.0, -0.1, 0.0),
        6,
        6,
        0.04,
        1.0,
        false,
    );
    for i in 0..6 {
        b.pin(cloth.start + i);
    }
    // A pinned post and spheres falling on it.
    b.particle(DVec3::new(3.0, -2.0, 0.0), 0.3, 0.0);
    for k in 0..6 {
        b.particle(
            DVec3::new(
                3.0 + 0.05 * k as f64,
                -1.0 + 0.7 * k as f64,
                0.02 * k as f64,
            ),
            0.3,
            1.0,
        );
    }
    // A pinned particle given an initial velocity: it must still not move.
    let v = b.particle(DVec3::new(-3.0, 0.0, 0.0), 0.1, 1.0);
    b.velocity(v, DVec3::new(1.0, 2.0, 3.0));
    b.pin(v);
    b.collisions(GridStrategy::LinkedCells);
    jacobi(&mut b);
    b.build()
}

/// A 6×6 cloth with its top row pinned, a pinned post hit by six falling
/// spheres (contacts), and a pinned particle given an initial velocity;
/// gravity, 120 steps. Every pinned particle's position stays bit-identical
/// to its initial (f32-rounded) position and its displacement zero:
/// tolerance 0, because w = 0 gives exactly zero corrections and
/// integration skips it — any motion is a bug, not rounding.
fn pinned(ctx: &mut Ctx<'_>) -> Result<Checks, Stop> {
    let scene = pinned_scene();
    let mut run = scene.clone();
    if ctx.degraded {
        // Twin: the post (particle 36) 1000× heavier than a sphere, not pinned.
        let mut w: Vec<f64> = (0..run.len())
            .map(|i| run.particles.inv_mass.get(i))
            .collect();
        w[36] = 1e-3;
        run.particles.inv_mass = Attribute::PerParticle(w);
    }
    let mut sim = ctx.sim(&run)?;
    let mut c = Checks::new();
    let mut worst = 0.0f64;
    let pinned: Vec<usize> = (0..scene.len())
        .filter(|&i| scene.particles.inv_mass.get(i) == 0.0)
        .collect();
    let mut contacts = 0;
    for chunk in [1u32, 59, 60] {
        sim.step(chunk)?;
        contacts += sim.stats().contacts;
        let (x, d) = sim.state()?;
        for &i in &pinned {
            let x0 = rounded(&scene, scene.particles.positions[i]);
            worst = worst.max(x[i].distance(x0));
            c.that(
                &format!("pinned particle {i} unmoved"),
                x[i] == x0 && d[i] == DVec3::ZERO,
                || format!("x = {} (from {x0}), d = {}", x[i], d[i]),
            );
        }
    }
    // The spheres did hit the post (the scenario tests something).
    c.that("contacts happened", contacts > 0, || {
        "no contact was resolved in 120 steps".into()
    });
    c.key(worst);
    Ok(c)
}

// ---------------------------------------------------------------- box

const BOX_MAX: f64 = 2.0;

fn in_box_scene() -> Scene {
    let mut b = SceneBuilder::new();
    let mut rng = SplitMix64::new(7);
    for _ in 0..8 {
        let p = DVec3::new(
            rng.range(0.3, 1.7),
            rng.range(0.3, 1.7),
            rng.range(0.3, 1.7),
        );
        let v = DVec3::new(
            rng.range(-30.0, 30.0),
            rng.range(-30.0, 30.0),
            rng.range(-30.0, 30.0),
        );
        let i = b.particle(p, 0.1, 1.0);
        b.velocity(i, v);
    }
    b.collider(Collider::Box {
        min: DVec3::ZERO,
        max: DVec3::splat(BOX_MAX),
        side: Side::Inside,
    });
    jacobi(&mut b);
    b.solver().iterations = 1;
    b.build()
}

/// Eight particles (r = 0.1) with speeds up to 30 m/s (half a box per step)
/// in a 2 m box collider, gravity, 300 steps, checked every 5 steps: every
/// centre within [r, 2 − r] on every axis to 1e-6 m, and the collider
/// violation ≤ 1e-6 m. The box projection is a clamp, exact in f32 up to
/// rounding 2 − r (≈ 1e-7 m): colliders run last in each iteration, so any
/// escape is a bug.
fn in_box(ctx: &mut Ctx<'_>) -> Result<Checks, Stop> {
    let scene = in_box_scene();
    let mut run = scene.clone();
    if ctx.degraded {
        run.colliders[0] = Collider::Box {
            min: DVec3::splat(-1e-5),
            max: DVec3::splat(BOX_MAX + 1e-5),
            side: Side::Inside,
        };
    }
    let mut sim = ctx.sim(&run)?;
    let mut c = Checks::new();
    let mut worst = 0.0f64;
    let r = 0.1;
    for _ in 0..ctx.scenario.steps / 5 {
        sim.step(5)?;
        let m = sim.metrics()?;
        worst = worst.max(m.collider_violation_max);
        for (i, p) in sim.positions()?.iter().enumerate() {
            let out = (DVec3::splat(r) - *p)
                .max(*p - DVec3::splat(BOX_MAX - r))
                .max_element()
                .max(0.0);
            worst = worst.max(out);
            let inside = out <= 1e-6; // false for NaN
            if !inside && c.ok() {
                c.that(&format!("particle {i} inside the box"), false, || {
                    format!("at {p}, {out:.3e} m outside")
                });
            }
        }
        if !m.finite && c.ok() {
            c.that("finite", false, || "NaN or infinity in the state".into());
        }
    }
    c.le("max box violation (m)", worst, 1e-6);
    c.key(worst);
    Ok(c)
}

// ---------------------------------------------------------------- sphere container

const CONTAINER_R: f64 = 1.5;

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
fn sphere_container(ctx: &mut Ctx<'_>) -> Result<Checks, Stop> {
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

// ---------------------------------------------------------------- bead on a circle

const BEAD_V: f64 = 2.0;

const BEAD_CENTER: DVec3 = DVec3::new(0.0, 1.0, 0.0);

fn bead_circle_scene() -> Scene {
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
fn bead_circle(ctx: &mut Ctx<'_>) -> Result<Checks, Stop> {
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

// ---------------------------------------------------------------- bead on a plane

const INCLINE: f64 = std::f64::consts::FRAC_PI_6;

fn bead_plane_scene() -> Scene {
    let mut b = SceneBuilder::new();
    let i = b.particle(DVec3::new(0.0, 0.0, 0.0), 0.05, 1.0);
    let (s, co) = INCLINE.sin_cos();
    b.guide(
        i,
        GuideShape::Plane {
            point: DVec3::ZERO,
            normal: DVec3::new(-s, co, 0.0),
        },
        0.0,
    );
    jacobi(&mut b);
    b.solver().iterations = 1;
    b.build()
}

/// A bead kept on a frictionless 30° plane (a plane guide, distance 0),
/// from rest, 60 steps. Projection removes exactly the normal part of each
/// step's g·h² from x and from d, so the in-plane motion is the exact
/// discrete free fall with g_∥ = g − (g·n)n (|g_∥| = g·sin 30°); compared at
/// steps 10 and 60 with twice [`ballistic_tolerance`] (the projection adds
/// one rounding of x and d per step). Guide error ≤ 1e-5 m.
fn bead_plane(ctx: &mut Ctx<'_>) -> Result<Checks, Stop> {
    let scene = bead_plane_scene();
    let mut run = scene.clone();
    run.solver.substeps += u32::from(ctx.degraded);
    let mut sim = ctx.sim(&run)?;
    let h = scene.solver.h();
    let e = eps(sim.plan());
    let (s, co) = INCLINE.sin_cos();
    let n = DVec3::new(-s, co, 0.0);
    let g = scene.forces.gravity;
    let g_par = g - n * g.dot(n);
    let mut c = Checks::new();
    let mut worst = 0.0f64;
    let mut done = 0;
    for at in [10u32, 60] {
        sim.step(at - done)?;
        done = at;
        let m = sim.metrics()?;
        c.le(
            &format!("step {at}: guide error (m)"),
            m.guide_error_max,
            1e-5,
        );
        let x = sim.positions()?[0];
        let (xr, dr) = reference::discrete_free_fall(DVec3::ZERO, DVec3::ZERO, g_par, h, at as u64);
        let tol = 2.0
            * ballistic_tolerance(
                e,
                at as u64,
                xr.abs().max_element(),
                (g * h * h * at as f64).length(),
                xr.length(),
            );
        let err = x.distance(xr);
        worst = worst.max(err);
        c.near(&format!("step {at}: |x - x_exact|"), err, 0.0, tol);
        let d = sim.displacements()?[0];
        let tol_d = 2.0 * e * (at as f64 + 1.0) * dr.length() + 1e-15;
        c.near(
            &format!("step {at}: |d - d_exact|"),
            d.distance(dr),
            0.0,
            tol_d,
        );
    }
    c.key(worst);
    Ok(c)
}

// ---------------------------------------------------------------- granular pile

const PILE_W: f64 = 4.3;

/// The granular-pile scenario's scene (4×8×4 spheres in a box).
pub fn granular_pile_scene() -> Scene {
    let mut b = SceneBuilder::new();
    let mut rng = SplitMix64::new(0x9111e);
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
    s.solver.substeps = 4;
    s.solver.iterations = 2;
    s.solver.order = Order::Jacobi;
    s
}

/// Layers of the pile.
const PILE_LAYERS: f64 = 8.0;

/// The residual overlap a resting column keeps under Jacobi relaxation with
/// averaging, from the scene's own settings (docs/MODEL.md §2, §4.2–§4.3):
/// each substep gravity moves every sphere down by g·h², and the contacts
/// must push each back up by as much over k iterations. A contact between
/// layers j and j+1 of an L-layer column carries the L−1−j layers above
/// it, and an interior sphere (two contacts, divisor 2) gets ω/2·½ of the
/// overlap below it per iteration, so at rest the overlaps grow linearly
/// downward, o_j = 4·g·h²·(L−1−j)/(ω·k), and the bottom one is
/// o_0 = 4·g·h²·(L−1)/(ω·k). Returned as a fraction of r.
pub fn column_overlap(g: f64, h: f64, layers: f64, omega: f64, k: u32, r: f64) -> f64 {
    4.0 * g * h * h * (layers - 1.0) / (omega * k as f64) / r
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
fn granular_pile(ctx: &mut Ctx<'_>) -> Result<Checks, Stop> {
    let scene = granular_pile_scene();
    let mut run = scene.clone();
    run.solver.iterations = ctx.pick(2, 1);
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
            s.iterations,
            r,
        );
    let mut c = Checks::new();
    c.that("finite", m.finite, || "NaN or infinity in the state".into());
    c.le("max distance outside the box (m)", out, 1e-5);
    c.le("max penetration / r", m.penetration_max, bound);
    c.le("E(end) - E(0) (J)", m.energy() - e0, 1e-4 * e0.abs());
    c.key(m.penetration_max);
    Ok(c)
}

// ---------------------------------------------------------------- dense cluster

/// The dense-cluster scenario's scene (60 spheres in one grid cell, 5 coincident).
pub fn dense_cluster_scene() -> Scene {
    let mut b = SceneBuilder::new();
    b.random_fill(
        DVec3::splat(0.05),
        DVec3::splat(0.25),
        55,
        (0.5, 0.5),
        1.0,
        3,
    );
    let p0 = b.position(0);
    for _ in 0..5 {
        b.particle(p0, 0.5, 1.0);
    }
    b.gravity(DVec3::ZERO);
    b.damping(0.8);
    b.collisions(GridStrategy::MultiCell);
    jacobi(&mut b);
    let s = b.solver();
    s.substeps = 2;
    s.iterations = 8;
    b.build()
}

/// 60 spheres (r = 0.5) inside one 1 m grid cell (a 0.2 m cube), five of
/// them exactly on top of particle 0 (the deterministic coincident normal),
/// no gravity, δ = 0.8, MultiCell grid, 2 substeps × 8 Jacobi iterations,
/// 120 steps.
/// * Never NaN (checked after 1 step too: coincident centres are the
///   dangerous case).
/// * Separates: max penetration ≤ 1e-4·r at the end. Without gravity or
///   walls nothing presses the cluster together, and δ = 0.8 per step
///   leaves 0.8^120 ≈ 2e-12 of any velocity, so the converged answer is no
///   overlap at all; what may remain is f32 rounding of touching pairs
///   (ε·|x| ≈ 1e-7 m = 2e-7·r), 1e-4·r is 500× that. The coincident group
///   ends ≥ (2 − 1e-4)·r apart, the same bound. Twin: 1 step instead of
///   120 (initially ≈ 2·r overlap; after one step ≈ 0.36·r is left).
fn dense_cluster(ctx: &mut Ctx<'_>) -> Result<Checks, Stop> {
    let scene = dense_cluster_scene();
    let steps = ctx.pick(ctx.scenario.steps, 1);
    let mut sim = ctx.sim(&scene)?;
    let mut c = Checks::new();
    sim.step(1)?;
    let m1 = sim.metrics()?;
    c.that("finite after 1 step", m1.finite, || {
        "NaN or infinity in the state".into()
    });
    sim.step(steps - 1)?;
    let m = sim.metrics()?;
    let x = sim.positions()?.to_vec();
    c.that("finite", m.finite, || "NaN or infinity in the state".into());
    c.le("max penetration / r", m.penetration_max, 1e-4);
    let group = [0usize, 55, 56, 57, 58, 59];
    let mut closest = f64::INFINITY;
    for (k, &i) in group.iter().enumerate() {
        for &j in &group[k + 1..] {
            closest = closest.min(x[i].distance(x[j]));
        }
    }
    c.ge(
        "closest distance in the coincident group / r",
        closest / 0.5,
        2.0 - 1e-4,
    );
    c.key(m.penetration_max);
    Ok(c)
}

// ---------------------------------------------------------------- grid strategies

fn grid_scene_with(strategy: GridStrategy) -> Scene {
    let mut b = SceneBuilder::new();
    b.random_fill(DVec3::ZERO, DVec3::splat(4.0), 200, (0.3, 0.3), 1.0, 5);
    b.gravity(DVec3::ZERO);
    // δ = 0 and no gravity make integration the identity (d ← 0·d + 0,
    // x ← x + 0), so the state a step's relaxation starts from is exactly the
    // state read back after the previous step.
    b.damping(0.0);
    b.collisions(strategy);
    jacobi(&mut b);
    b.solver().iterations = 1;
    b.build()
}

fn grid_scene() -> Scene {
    grid_scene_with(GridStrategy::SortedCells)
}

/// Reference Jacobi contact step in f64: every overlapping pair of
/// `contact_pairs(x)` gives each particle −w_a/(w_a+w_b)·(L − L0)·n; a
/// particle's sum is divided by its contact count (averaging, ω = 1).
fn reference_contact_step(x: &[DVec3], r: f64, pairs: &[(u32, u32)]) -> Vec<DVec3> {
    let mut sum = vec![DVec3::ZERO; x.len()];
    let mut count = vec![0u32; x.len()];
    for &(i, j) in pairs {
        let (a, b) = (i as usize, j as usize);
        let delta = x[b] - x[a];
        let l = delta.length();
        let n = if l > 1e-15 { delta / l } else { DVec3::X };
        let corr = n * ((l - 2.0 * r) * 0.5);
        sum[a] += corr;
        sum[b] -= corr;
        count[a] += 1;
        count[b] += 1;
    }
    x.iter()
        .zip(sum.iter().zip(&count))
        .map(|(p, (s, &k))| if k > 0 { *p + *s / k as f64 } else { *p })
        .collect()
}

/// 200 spheres (r = 0.3) at random in a 4 m cube (≈ 290 overlapping pairs),
/// one Jacobi iteration per step, integration made the identity (δ = 0, no
/// gravity), 5 steps, for each grid strategy (LinkedCells, MultiCell,
/// SortedCells):
/// * Every step resolves exactly as many contacts (`StepStats::contacts`)
///   as the reference `metrics::contact_pairs` finds in the state before
///   the step (a pair exactly at 2r within f32 rounding could differ; with
///   random positions that has probability ~1e-6, and the seed is fixed).
/// * The positions after each step equal a reference Jacobi step computed
///   in f64 from that reference contact set, to 1e-5 m: a missing or extra
///   pair moves two particles by ~0.1 m, rounding moves them ≈ 1e-7 m.
/// * All three strategies end within 1e-5 m of each other.
fn grid_strategies(ctx: &mut Ctx<'_>) -> Result<Checks, Stop> {
    let mut c = Checks::new();
    let mut worst = 0.0f64;
    let mut finals: Vec<(GridStrategy, Vec<DVec3>)> = Vec::new();
    for strategy in GridStrategy::ALL {
        let mut scene = grid_scene_with(strategy);
        // Twin: averaging off (the reference step below always averages).
        scene.solver.averaging = !ctx.degraded;
        let radius = scene.particles.radius.clone();
        let mut sim = ctx.sim(&scene)?;
        for step in 1..=ctx.scenario.steps {
            let before = sim.positions()?.to_vec();
            let pairs = contact_pairs(&before, &radius);
            sim.step(1)?;
            let found = sim.stats().contacts;
            c.that(
                &format!("{strategy:?} step {step}: contacts resolved = reference count"),
                found == pairs.len() as u64,
                || {
                    format!(
                        "backend resolved {found}, contact_pairs finds {}",
                        pairs.len()
                    )
                },
            );
            let expected = reference_contact_step(&before, 0.3, &pairs);
            let after = sim.positions()?;
            let e = after
                .iter()
                .zip(&expected)
                .map(|(a, b)| a.distance(*b))
                .fold(0.0, f64::max);
            worst = worst.max(e);
            c.le(
                &format!("{strategy:?} step {step}: |x - x_reference_jacobi| (m)"),
                e,
                1e-5,
            );
        }
        finals.push((strategy, sim.positions()?.to_vec()));
    }
    for w in finals.windows(2) {
        let e = w[0]
            .1
            .iter()
            .zip(&w[1].1)
            .map(|(a, b)| a.distance(*b))
            .fold(0.0, f64::max);
        c.le(
            &format!("{:?} vs {:?}: final positions (m)", w[0].0, w[1].0),
            e,
            1e-5,
        );
    }
    c.key(worst);
    Ok(c)
}

// ---------------------------------------------------------------- rope convergence

fn rope_scene() -> Scene {
    scenes::rope(20, 16)
}

const ITERATION_LADDER: [u32; 10] = [1, 2, 4, 8, 16, 32, 64, 128, 256, 512];

fn iterations_to(
    ctx: &mut Ctx<'_>,
    order: Order,
    omega: f64,
    target: f64,
) -> Result<(Option<u32>, f64), Stop> {
    let mut last = f64::NAN;
    for k in ITERATION_LADDER {
        let mut scene = scenes::rope(20, k);
        scene.solver.order = order;
        scene.solver.omega = omega;
        let mut sim = ctx.sim(&scene)?;
        sim.step(ctx.scenario.steps)?;
        let m = sim.metrics()?;
        last = m.bar_strain_max;
        if m.finite && m.bar_strain_max <= target {
            return Ok((Some(k), last));
        }
    }
    Ok((None, last))
}

/// `scenes::rope(20, k)`: a 20-link rope pinned at one end, released
/// horizontal, 30 steps at 60 Hz (mid-swing, the hardest moment). For
/// Jacobi and coloured (every backend has both) the smallest k of 1, 2, 4,
/// …, 512 with max strain ≤ 1% after 30 steps.
/// * Both reach it (they converge).
/// * Coloured (bars in place, batch after batch: Gauss–Seidel convergence,
///   docs/MODEL.md §4.4) needs no more iterations than Jacobi.
/// * Jacobi reaches it within 4× the iterations coloured needs. For a
///   chain, Jacobi with averaging (ω/2 per interior bar, docs/MODEL.md §4.3)
///   has iteration matrix I − (ω/2)·L (L the chain's path Laplacian) while
///   Gauss–Seidel-like sweeps take one step of I − ω·L per sweep in the
///   symmetric split: the spectral radius gives Jacobi twice the iterations
///   for the same error reduction; 4× is that with a factor 2 for the ladder
///   (powers of 2). Halving ω (the twin) halves Jacobi's rate again and must
///   exceed it.
///
/// Gauss–Seidel is in [`rope_gauss_seidel`]'s scenario (not run on the
/// parallel backends, which refuse it).
fn rope_convergence(ctx: &mut Ctx<'_>) -> Result<Checks, Stop> {
    let target = 0.01;
    let omega = ctx.pick(1.0, 0.25);
    let (ja, ja_s) = iterations_to(ctx, Order::Jacobi, omega, target)?;
    let (co, co_s) = iterations_to(ctx, Order::Coloured, 1.0, target)?;
    let mut c = Checks::new();
    c.that("Jacobi reaches 1% strain", ja.is_some(), || {
        format!("strain {ja_s:.3e} at 512 iterations")
    });
    c.that("coloured reaches 1% strain", co.is_some(), || {
        format!("strain {co_s:.3e} at 512 iterations")
    });
    if let (Some(j), Some(k)) = (ja, co) {
        c.that(
            "coloured needs no more iterations than Jacobi",
            k <= j,
            || format!("coloured {k}, Jacobi {j}"),
        );
        c.le("Jacobi / coloured iterations", j as f64 / k as f64, 4.0);
        c.key(j as f64 / k as f64);
    }
    Ok(c)
}

/// The same rope: Gauss–Seidel reaches 1% strain in strictly fewer
/// iterations than Jacobi (docs/MODEL.md §4.1: each projection sees the
/// corrections before it). Twin: the Gauss–Seidel run done with Jacobi —
/// the two counts are then equal and the check must fail. Parallel
/// backends refuse Gauss–Seidel (`Unsupported`): *not run* there.
fn rope_gauss_seidel(ctx: &mut Ctx<'_>) -> Result<Checks, Stop> {
    let target = 0.01;
    let gs_order = ctx.pick(Order::GaussSeidel, Order::Jacobi);
    let (gs, gs_s) = iterations_to(ctx, gs_order, 1.0, target)?;
    let (ja, ja_s) = iterations_to(ctx, Order::Jacobi, 1.0, target)?;
    let mut c = Checks::new();
    c.that("Gauss–Seidel reaches 1% strain", gs.is_some(), || {
        format!("strain {gs_s:.3e} at 512 iterations")
    });
    c.that("Jacobi reaches 1% strain", ja.is_some(), || {
        format!("strain {ja_s:.3e} at 512 iterations")
    });
    if let (Some(g), Some(j)) = (gs, ja) {
        c.that(
            "Gauss–Seidel needs fewer iterations than Jacobi",
            g < j,
            || format!("GS {g}, Jacobi {j}"),
        );
        c.key(j as f64 / g as f64);
    }
    Ok(c)
}
