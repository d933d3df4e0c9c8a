//! Stability at the extremes (DESIGN §8) on the serial backend: no NaN or
//! infinity ever appears, energy does not grow without bound, and bad input
//! is an error. Where accuracy degrades the assertion states by how much.

use glam::DVec3;
use particula_core::scene::*;
use particula_core::{measure, scenes, Backend, Metrics, SceneBuilder};
use particula_cpu::CpuBackend;

fn run(scene: &Scene, steps: u32) -> Metrics {
    let plan = scene.validate().unwrap();
    let mut b = CpuBackend::new(&plan).unwrap();
    b.step(steps).unwrap();
    let mut x = vec![DVec3::ZERO; plan.len()];
    let mut d = vec![DVec3::ZERO; plan.len()];
    b.read_positions(&mut x).unwrap();
    b.read_displacements(&mut d).unwrap();
    let m = measure(&plan, &x, &d).unwrap();
    assert!(m.finite, "non-finite state");
    m
}

#[test]
fn time_steps_from_1e_6_to_0_1() {
    for dt in [1e-6, 1e-3, 1.0 / 60.0, 0.1] {
        let mut s = scenes::granular_box(100, GridStrategy::SortedCells);
        s.solver.dt = dt;
        let m = run(&s, 30);
        // Nothing escapes the box at any dt (projection is unconditionally
        // stable; large dt only makes the pile bouncier).
        assert!(
            m.collider_violation_max < 1e-4,
            "dt {dt}: {}",
            m.collider_violation_max
        );
    }
}

#[test]
fn damping_zero_and_one() {
    for damping in [0.0, 1.0] {
        let mut s = scenes::rope(10, 8);
        s.forces.damping = damping;
        let m = run(&s, 200);
        // δ = 0 forgets all velocity each step: the rope creeps down (speed
        // ≈ g·h = 0.16 m/s plus what the bar corrections carry) and never
        // swings; δ = 1 swings at metres per second.
        if damping == 0.0 {
            assert!(m.max_speed < 0.5, "speed {}", m.max_speed);
        } else {
            assert!(m.max_speed > 1.0, "speed {}", m.max_speed);
        }
        // Energy is bounded by the initial potential energy drop: the
        // rope cannot gain energy (kinetic ≤ what the fall of the whole rope
        // by its length could give).
        assert!(m.kinetic < 11.0 * 9.81 * 1.0, "kinetic {}", m.kinetic);
    }
}

#[test]
fn radii_from_1e_4_to_1e3() {
    for r in [1e-4, 1e3] {
        let mut b = SceneBuilder::new();
        b.block(DVec3::ZERO, glam::UVec3::new(4, 4, 4), 1.9 * r, r, 1.0);
        b.gravity(DVec3::ZERO).collisions(GridStrategy::LinkedCells);
        let s = b.build();
        let m = run(&s, 30);
        // Packed 5 % closer than touching: separated to under 1 % of a radius.
        assert!(
            m.penetration_max < 0.01,
            "radius {r}: {}",
            m.penetration_max
        );
    }
}

#[test]
fn positions_1e6_from_the_origin() {
    let mut b = SceneBuilder::new();
    b.particle(DVec3::new(1e6, 1e6, -1e6), 0.5, 1.0);
    b.particle(DVec3::new(1e6 + 0.8, 1e6, -1e6), 0.5, 1.0);
    b.gravity(DVec3::ZERO).collisions(GridStrategy::MultiCell);
    for p in [Precision::F32, Precision::F64] {
        let mut s = b.build();
        s.solver.precision = p;
        let m = run(&s, 5);
        // f32 at 1e6 has an ulp of 0.0625: the pair still separates, to
        // within that ulp (12.5 % of a radius); f64 exactly.
        let tol = if p == Precision::F32 { 0.125 } else { 1e-9 };
        assert!(m.penetration_max <= tol, "{p:?}: {}", m.penetration_max);
    }
}

#[test]
fn mass_ratio_one_to_a_million() {
    let mut b = SceneBuilder::new();
    let heavy = b.particle(DVec3::ZERO, 0.5, 1e-6);
    let light = b.particle(DVec3::new(0.5, 0.0, 0.0), 0.5, 1.0);
    b.gravity(DVec3::ZERO).collisions(GridStrategy::SortedCells);
    b.solver().precision = Precision::F64;
    let s = b.build();
    let plan = s.validate().unwrap();
    let mut be = CpuBackend::new(&plan).unwrap();
    be.step(1).unwrap();
    let mut x = vec![DVec3::ZERO; 2];
    be.read_positions(&mut x).unwrap();
    // Correction 0.5 split 1e-6 : 1 by inverse mass.
    assert!((x[heavy as usize].x + 0.5e-6 / (1.0 + 1e-6)).abs() < 1e-12);
    assert!((x[light as usize].x - (0.5 + 0.5 / (1.0 + 1e-6))).abs() < 1e-12);
}

#[test]
fn ten_thousand_particles_in_one_cell_and_all_coincident() {
    // spread 0: all 10 000 at one point (coincident: the hashed fallback
    // normals must spread them); 0.4: all inside one cell of edge 1.
    for spread in [0.0f64, 0.4] {
        let mut b = SceneBuilder::new();
        b.random_fill(
            DVec3::ZERO,
            DVec3::splat(spread),
            10_000,
            (0.5, 0.5),
            1.0,
            3,
        );
        b.gravity(DVec3::ZERO).collisions(GridStrategy::LinkedCells);
        b.solver().iterations = 1;
        let m = run(&b.build(), 2);
        assert!(m.max_speed.is_finite());
    }
}

#[test]
fn thousand_link_chain_stays_finite_and_bounded() {
    let m = run(&scenes::rope(1000, 8), 60);
    // A 1000-link chain with 8 iterations is very soft (PBD stiffness falls
    // with chain length): record, don't hide, that the strain is large, but
    // bounded — each bar under 100 %.
    assert!(m.bar_strain_max < 1.0, "strain {}", m.bar_strain_max);
}

#[test]
fn every_particle_pinned_single_particle_and_empty_scene() {
    let mut s = scenes::granular_box(50, GridStrategy::MultiCell);
    s.particles.inv_mass = Attribute::Uniform(0.0);
    s.solver.precision = Precision::F64;
    let plan = s.validate().unwrap();
    let mut b = CpuBackend::new(&plan).unwrap();
    b.step(10).unwrap();
    let mut x = vec![DVec3::ZERO; plan.len()];
    b.read_positions(&mut x).unwrap();
    assert_eq!(x, s.particles.positions);

    let mut one = SceneBuilder::new();
    one.particle(DVec3::ZERO, 0.5, 1.0);
    one.collisions(GridStrategy::LinkedCells);
    run(&one.build(), 10);

    let empty = Scene::default();
    let plan = empty.validate().unwrap();
    let mut b = CpuBackend::new(&plan).unwrap();
    b.step(10).unwrap();
    b.read_positions(&mut []).unwrap();
    assert_eq!(b.stats().stages_run(), vec![]);
}
