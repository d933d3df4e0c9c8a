//! Friction and restitution (docs/MODEL.md §3.2, §3.3) on the CPU
//! backends: rayon bit-identical to serial with both on, in every order it
//! runs and on every grid; a scene whose material is all zero runs exactly
//! the frictionless, inelastic model and plans no extra stage; Jacobi
//! friction keeps momentum.

mod common;
use common::*;
use particula_core::glam::DVec3;
use particula_core::{measure, scenes, GridStrategy, Material, Order, Scene, SceneBuilder, Stage};
use particula_cpu::CpuBackend;
use particula_rayon::RayonBackend;

fn with(mut s: Scene, order: Order, m: Material) -> Scene {
    s.solver.order = order;
    s.material = m;
    s
}

const ROUGH: Material = Material {
    static_friction: 0.6,
    kinetic_friction: 0.4,
    restitution: 0.3,
};

/// Serial and rayon run the same core functions in the same order
/// (contacts: the Jacobi gather with friction; colliders per particle;
/// restitution one serial pass), so the bits agree.
#[test]
fn rayon_matches_serial_bit_for_bit_with_friction_and_restitution() {
    for grid in GridStrategy::ALL {
        if grid == GridStrategy::Auto {
            continue;
        }
        for order in [Order::Jacobi, Order::Coloured] {
            let s = with(scenes::granular_box(300, grid), order, ROUGH);
            let p = plan(&s);
            assert!(p.stages().has(Stage::Restitution));
            let (xa, da, sa) = run::<CpuBackend>(&p, 20);
            let (xb, db, sb) = run::<RayonBackend>(&p, 20);
            assert!(
                same_bits(&xa, &xb) && same_bits(&da, &db),
                "{grid} {order}: rayon differs from serial by {:e} m",
                max_diff(&xa, &xb)
            );
            assert_eq!(sa.stage_runs, sb.stage_runs);
            assert_eq!(sa.contacts, sb.contacts);
        }
    }
    // The cloth on a sphere: bars, collider friction, no grid.
    let s = with(scenes::cloth_sphere(12), Order::Jacobi, ROUGH);
    let p = plan(&s);
    let (xa, _, _) = run::<CpuBackend>(&p, 30);
    let (xb, _, _) = run::<RayonBackend>(&p, 30);
    assert!(
        same_bits(&xa, &xb),
        "cloth_sphere: {:e} m",
        max_diff(&xa, &xb)
    );
}

/// A scene with μ_s = μ_k = e = 0 written out is the scene without the
/// section: the same stages (no restitution) and the same bits, on every
/// order and backend; the file form drops the all-zero section. The
/// comparison bites: μ = 10⁻³ changes the bits.
#[test]
fn all_zero_material_is_the_frictionless_model_bit_for_bit() {
    let zero = Material::default();
    for (name, base) in [
        (
            "granular_box",
            scenes::granular_box(300, GridStrategy::SortedCells),
        ),
        ("cloth_sphere", scenes::cloth_sphere(12)),
        ("hourglass", scenes::hourglass(200)),
    ] {
        let json = base.to_json().expect("the scene writes");
        assert!(
            !json.contains("material"),
            "{name}: an all-zero material is not written"
        );
        let explicit = json.replacen(
            '{',
            "{\"material\": {\"static_friction\": 0, \"kinetic_friction\": 0, \"restitution\": 0},",
            1,
        );
        let read = Scene::from_json_str(&explicit).expect("the scene with its material reads");
        for order in [Order::GaussSeidel, Order::Jacobi, Order::Coloured] {
            let (a, b) = (
                with(base.clone(), order, zero),
                with(read.clone(), order, zero),
            );
            let (pa, pb) = (plan(&a), plan(&b));
            assert_eq!(pa.stages(), pb.stages(), "{name} {order}");
            assert!(!pb.stages().has(Stage::Restitution));
            let (xa, da, _) = run::<CpuBackend>(&pa, 60);
            let (xb, db, _) = run::<CpuBackend>(&pb, 60);
            assert!(same_bits(&xa, &xb) && same_bits(&da, &db), "{name} {order}");
            let rough = plan(&with(
                base.clone(),
                order,
                Material::default().with_friction(1e-3),
            ));
            let (xc, _, _) = run::<CpuBackend>(&rough, 60);
            assert!(
                !same_bits(&xa, &xc),
                "{name} {order}: friction 1e-3 changed nothing"
            );
        }
    }
}

/// The cluster ([`cluster`]) with material `m`, 30 steps on the serial
/// backend: asserts its momentum is kept, |ΔP| ≤ 1e-5·Σ m|v| (f32 rounding
/// of x, d and w, as in the conformance `momentum_jacobi`), and returns
/// its kinetic energy at the end, and that of the same run with no material.
fn cluster_keeps_momentum(m: Material) -> (f64, f64) {
    let s = cluster(m);
    let p = plan(&s);
    let (x0, d0, _) = run::<CpuBackend>(&p, 0);
    let (x1, d1, _) = run::<CpuBackend>(&p, 30);
    let m0 = measure(&p, &x0, &d0).unwrap();
    let m1 = measure(&p, &x1, &d1).unwrap();
    let scale: f64 = (0..s.len())
        .map(|i| s.particles.velocities[i].length() / s.particles.inv_mass.get(i))
        .sum();
    let dp = (m1.momentum - m0.momentum).length();
    assert!(
        dp <= 1e-5 * scale,
        "{m:?}: |ΔP| = {dp:e}, bound {:e}",
        1e-5 * scale
    );
    let mut plain = s.clone();
    plain.material = Material::default();
    let pp = plan(&plain);
    let (xs, ds, _) = run::<CpuBackend>(&pp, 30);
    (m1.kinetic, measure(&pp, &xs, &ds).unwrap().kinetic)
}

/// Jacobi friction with averaging splits every pair's correction by
/// inverse mass and scales both sides by the shared divisor (E15), so a
/// dense cluster of unequal masses with no gravity and no colliders keeps
/// its momentum; and it ends with less kinetic energy than the same run
/// without friction.
#[test]
fn jacobi_friction_keeps_momentum() {
    let (rough, smooth) = cluster_keeps_momentum(Material::default().with_friction(0.5));
    assert!(
        rough < smooth,
        "kinetic energy with friction {rough} J, without {smooth} J"
    );
}

/// Jacobi restitution (the gather, docs/MODEL.md §3.3 (E12d)): each pair's
/// two sides cancel bit for bit, so the cluster — many contacts a particle
/// at once, no gravity (threshold 0: every approach bounces) — keeps its
/// momentum within the same rounding; and e = 0.8 does bounce: more
/// kinetic energy at the end than the inelastic run.
#[test]
fn jacobi_restitution_keeps_momentum() {
    let (bouncy, dull) = cluster_keeps_momentum(Material {
        restitution: 0.8,
        ..Material::default()
    });
    assert!(
        bouncy > dull,
        "kinetic energy with e = 0.8 {bouncy} J, inelastic {dull} J"
    );
}

/// A dense cluster of 6³ particles of inverse masses 1, 2, 3, spaced 1.05
/// (radius 0.5) with velocities of a few m/s in every direction, no
/// gravity, sorted cells, Jacobi with averaging, material `m`.
fn cluster(m: Material) -> Scene {
    let mut b = SceneBuilder::new();
    let mut k = 0u32;
    for i in 0..6 {
        for j in 0..6 {
            for l in 0..6 {
                let x = DVec3::new(i as f64, j as f64, l as f64) * 1.05;
                let p = b.particle(x, 0.5, 1.0 + (k % 3) as f64);
                let v = DVec3::new(
                    ((k * 7) % 5) as f64 - 2.0,
                    ((k * 3) % 7) as f64 - 3.0,
                    ((k * 11) % 3) as f64 - 1.0,
                );
                b.velocity(p, v);
                k += 1;
            }
        }
    }
    b.gravity(DVec3::ZERO);
    b.collisions(GridStrategy::SortedCells);
    b.material(m);
    b.solver().order = Order::Jacobi;
    b.solver().averaging = true;
    b.build()
}

/// Every order of the serial backend gives the Coulomb answer of the
/// conformance scenario `friction_pair` (docs/MODEL.md §3.2): a glancing
/// collision at α = 30°, u = 4 m/s, μ_k = 0.3 leaves the slip
/// u·(sin α − μ_k·cos α) = 0.961 m/s, within the normal's turn over the
/// impact, u·Δθ·(1 + μ_k) with Δθ = 2·u·sin α·h/(2r) (0.087 m/s); without
/// friction the slip stays near u·sin α = 2 m/s. Gauss–Seidel runs the pair
/// scatter with friction, Jacobi and Coloured the gather.
#[test]
fn glancing_collision_slip_is_coulomb_in_every_order() {
    let (r, u, mu) = (0.25, 4.0, 0.3);
    let scene = |order: Order, mu: f64| {
        let mut b = SceneBuilder::new();
        let p = b.particle(DVec3::new(-1.0, 0.0, 0.0), r, 1.0);
        let q = b.particle(DVec3::new(1.0, r, 0.0), r, 0.5);
        b.velocity(p, DVec3::new(u / 2.0, 0.0, 0.0));
        b.velocity(q, DVec3::new(-u / 2.0, 0.0, 0.0));
        b.gravity(DVec3::ZERO);
        b.collisions(GridStrategy::LinkedCells);
        b.material(Material::default().with_friction(mu));
        b.solver().order = order;
        b.solver().substeps = Some(8);
        b.solver().iterations = Some(2);
        b.build()
    };
    let h = 1.0 / 480.0;
    let (sin_a, cos_a) = (0.5f64, 0.75f64.sqrt());
    let tol = u * (2.0 * u * sin_a * h / (2.0 * r)) * (1.0 + mu);
    for order in [Order::GaussSeidel, Order::Jacobi, Order::Coloured] {
        for (m, want) in [(mu, u * (sin_a - mu * cos_a)), (0.0, u * sin_a)] {
            // μ_s = μ_k = μ: tan α = 0.58 > μ, so the contact slides.
            let (_, d, _) = run::<CpuBackend>(&plan(&scene(order, m)), 60);
            let slip = ((d[0] - d[1]) / h).length();
            assert!(
                (slip - want).abs() <= tol,
                "{order} μ = {m}: slip {slip} m/s, expected {want} ± {tol}"
            );
        }
    }
}
