//! Tests of the serial reference pipeline.

use approx::assert_relative_eq;
use glam::{DVec3, UVec3};
use particula_core::cells::Grid;
use particula_core::grid::table_size;
use particula_core::metrics::contact_pairs;
use particula_core::scene::*;
use particula_core::{measure, scenes, Backend, BackendError, SceneBuilder, Stage};
use particula_cpu::CpuBackend;

use particula_testkit::{plan, read, run, stepped};

#[test]
fn free_fall_is_exact_for_constant_acceleration() {
    // Displacement-form Verlet (docs/MODEL.md §2, δ = 1) under constant g from
    // rest gives d_n = n g h² and x_n = x_0 + g h² n(n+1)/2 exactly (up to
    // f64 rounding of ~n ulps: tolerance 1e-12 relative).
    for substeps in [1, 4] {
        let mut b = SceneBuilder::new();
        b.particle(DVec3::new(0.0, 100.0, 0.0), 0.1, 1.0);
        b.velocity(0, DVec3::new(1.0, 2.0, 0.0));
        b.solver().precision = Precision::F64;
        b.solver().substeps = Some(substeps);
        let s = b.build();
        let n = 120 * substeps as u64;
        let (x, d, _) = run::<CpuBackend>(&plan(&s), 120);
        let h = s.solver.h();
        let g = s.forces.gravity;
        let nf = n as f64;
        let expect = DVec3::new(0.0, 100.0, 0.0)
            + DVec3::new(1.0, 2.0, 0.0) * h * nf
            + g * h * h * nf * (nf + 1.0) / 2.0;
        assert_relative_eq!(x[0], expect, max_relative = 1e-12);
        assert_relative_eq!(
            d[0],
            DVec3::new(1.0, 2.0, 0.0) * h + g * h * h * nf,
            max_relative = 1e-12
        );
    }
}

#[test]
fn far_from_origin_f32_still_falls() {
    // docs/MODEL.md §2: at x = 1000 under gravity at 600 Hz the textbook form
    // x_t - x_{t-h} cancels in f32; the displacement form keeps it.
    let mut b = SceneBuilder::new();
    b.particle(DVec3::new(1000.0, 1000.0, 1000.0), 0.1, 1.0);
    b.solver().dt = 1.0 / 600.0;
    let (x, _, _) = run::<CpuBackend>(&plan(&b.build()), 600);
    // After 1 s: ≈ 4.9 m of fall; f32 at 1000 has ulp 6e-5, so 1e-3 relative.
    let fall = 1000.0 - x[0].y;
    assert_relative_eq!(fall, 9.81 * 601.0 / 600.0 / 2.0, max_relative = 1e-3);
}

#[test]
fn damping_decays_geometrically() {
    let mut b = SceneBuilder::new();
    b.particle(DVec3::ZERO, 0.1, 1.0);
    b.velocity(0, DVec3::new(1.0, 0.0, 0.0));
    b.gravity(DVec3::ZERO).damping(0.9);
    b.solver().precision = Precision::F64;
    let (_, d, _) = run::<CpuBackend>(&plan(&b.build()), 10);
    assert_relative_eq!(d[0].x, 0.9f64.powi(10) / 60.0, max_relative = 1e-12);
}

fn random_scene(n: u32, seed: u64, far: f64) -> Scene {
    let mut b = SceneBuilder::new();
    b.random_fill(
        DVec3::splat(-4.0),
        DVec3::splat(4.0),
        n,
        (0.1, 0.5),
        1.0,
        seed,
    );
    // A cluster far outside any nominal bounds, in every octant.
    b.random_fill(
        DVec3::new(far, -far, far),
        DVec3::new(far + 3.0, -far + 3.0, far + 3.0),
        n / 4,
        (0.05, 0.4),
        1.0,
        seed + 1,
    );
    b.random_fill(
        DVec3::splat(-far - 3.0),
        DVec3::splat(-far),
        n / 4,
        (0.2, 0.2),
        1.0,
        seed + 2,
    );
    b.build()
}

fn grid_pairs<R: particula_core::Real>(
    s: &Scene,
    strategy: GridStrategy,
) -> (Vec<(u32, u32)>, u64) {
    use particula_core::Vector;
    let plan = {
        let mut s = s.clone();
        s.collisions.enabled = true;
        s.validate().unwrap()
    };
    let mut state = particula_core::state::State::<R>::new(&plan);
    let mut g = Grid::<R>::new(
        strategy,
        state.len(),
        R::from_f64(plan.cell_size().unwrap()),
    );
    g.build(&mut state);
    let (x, radius) = (&state.x, &state.radius);
    let sl = g.slots();
    let mut pairs = Vec::new();
    let mut seen = std::collections::HashSet::new();
    let tests = g.for_each_pair(|i, j| {
        assert!(i < j);
        let (a, b) = (sl.user(i).min(sl.user(j)), sl.user(i).max(sl.user(j)));
        assert!(
            seen.insert((a, b)),
            "{strategy:?} tested pair ({a}, {b}) twice"
        );
        let r = radius.get(i) + radius.get(j);
        if (x[j] - x[i]).length_squared() < r * r {
            pairs.push((a, b));
        }
    });
    pairs.sort_unstable();
    (pairs, tests)
}

#[test]
fn grid_strategies_find_identical_contact_sets() {
    for (seed, far) in [(1u64, 1.0e3), (2, 1.0e5), (3, 7.5e4)] {
        let s = random_scene(600, seed, far);
        // The reference: a hash map of cells in f64, independent of the grids.
        let reference = contact_pairs(&s.particles.positions, &s.particles.radius).unwrap();
        assert!(reference.len() > 100, "the scene must have many contacts");
        let mut tests = Vec::new();
        for strategy in GridStrategy::ALL {
            let (pairs, t) = grid_pairs::<f64>(&s, strategy);
            assert_eq!(pairs, reference, "{strategy:?} (f64, seed {seed})");
            tests.push(t);
        }
        // MultiCell tests only pairs whose boxes intersect: fewer false tests
        // than insertion by centre (docs/MODEL.md §5: the dissertation's methods 1 and 2).
        assert!(
            tests[1] < tests[0],
            "multi-cell tests {} vs linked {}",
            tests[1],
            tests[0]
        );
        assert_eq!(tests[0], tests[2], "linked and sorted test the same pairs");
    }
    // f32 near the origin: the same set again.
    let s = random_scene(400, 9, 50.0);
    let reference = contact_pairs(&s.particles.positions, &s.particles.radius).unwrap();
    for strategy in GridStrategy::ALL {
        assert_eq!(
            grid_pairs::<f32>(&s, strategy).0,
            reference,
            "{strategy:?} f32"
        );
    }
}

#[test]
fn grid_memory_is_linear_in_n() {
    let s = random_scene(1000, 4, 100.0);
    let n = s.len();
    let g = Grid::<f32>::new(GridStrategy::LinkedCells, n, 1.0);
    // head (table) + next (N) + cell coordinates (N): the dissertation's auxiliary array.
    assert_eq!(g.bytes(), table_size(n) * 4 + n * 4 + n * 12);
}

#[test]
fn pinned_particles_never_move() {
    let mut s = scenes::cloth(6);
    s.collisions.enabled = true;
    s.particles.radius = Attribute::Uniform(0.05);
    let (x, _, _) = run::<CpuBackend>(&plan(&s), 200);
    for i in [0usize, 5] {
        assert_eq!(x[i], s.particles.positions[i], "pinned particle {i} moved");
    }
    assert!(x[30].y < -0.1, "the free cloth hangs");
}

#[test]
fn overlapping_equal_particles_separate_symmetrically() {
    for order in Order::ALL {
        for strategy in GridStrategy::ALL {
            let mut b = SceneBuilder::new();
            b.particle(DVec3::new(-0.3, 1.0, 2.0), 0.5, 1.0);
            b.particle(DVec3::new(0.3, 1.0, 2.0), 0.5, 1.0);
            b.gravity(DVec3::ZERO).collisions(strategy);
            b.solver().order = order;
            b.solver().precision = Precision::F64;
            let s = b.build();
            let plan = s.validate().unwrap();
            let mut be = CpuBackend::new(&plan).unwrap();
            be.step(1).unwrap();
            let mut x = vec![DVec3::ZERO; 2];
            let mut d = vec![DVec3::ZERO; 2];
            be.read_positions(&mut x).unwrap();
            be.read_displacements(&mut d).unwrap();
            // One projection separates them exactly: 0.2 overlap, 0.1 each.
            assert_relative_eq!(x[0], DVec3::new(-0.5, 1.0, 2.0), epsilon = 1e-12);
            assert_relative_eq!(x[1], DVec3::new(0.5, 1.0, 2.0), epsilon = 1e-12);
            let m = measure(&plan, &x, &d).unwrap();
            assert!(
                m.momentum.length() < 1e-12,
                "{order:?}: momentum {}",
                m.momentum
            );
            assert_eq!(be.read_stats().unwrap().contacts, 1);
            // Apart now: they keep moving apart with equal, opposite speeds.
            be.step(5).unwrap();
            be.read_positions(&mut x).unwrap();
            assert_relative_eq!(x[0].x, -x[1].x, epsilon = 1e-12);
        }
    }
}

#[test]
fn coincident_cluster_separates_without_nan() {
    let mut b = SceneBuilder::new();
    for _ in 0..50 {
        b.particle(DVec3::new(1.0, 2.0, 3.0), 0.1, 1.0);
    }
    b.gravity(DVec3::ZERO).collisions(GridStrategy::SortedCells);
    b.solver().iterations = Some(10);
    let s = b.build();
    let (x, d, _) = run::<CpuBackend>(&plan(&s), 60);
    let m = measure(&s.validate().unwrap(), &x, &d).unwrap();
    assert!(m.finite);
    assert!(m.penetration_max < 0.5, "penetration {}", m.penetration_max);
}

fn rope_strain(order: Order, iterations: u32) -> f64 {
    let mut s = scenes::rope(20, iterations);
    s.solver.order = order;
    s.forces.damping = 0.98;
    let p = plan(&s);
    let mut b = stepped::<CpuBackend>(&p, 300);
    let (x, d, _) = read(&mut b);
    measure(&b.settings().resolve(&p).unwrap(), &x, &d)
        .unwrap()
        .bar_strain_max
}

#[test]
fn rope_strain_bound_and_jacobi_needs_more_iterations() {
    // A 20-link hanging rope (unit masses, 60 Hz, δ = 0.98) after 5 s. Its
    // steady strain is set by the iteration count (PBD is softer with fewer
    // iterations). Measured max strain (f32, this build):
    //   iterations      8      16      32      64      128
    //   Gauss–Seidel  6.0 %   2.8 %   1.3 %   0.57 %  0.23 %
    //   Coloured     11.7 %   5.5 %   2.6 %   1.1 %   0.45 %
    //   Jacobi       24.6 %  12.0 %   5.8 %   2.7 %   1.3 %
    // Bound 3.5 % for Gauss–Seidel at 16: above the measured 2.8 % by f32
    // and platform slack, below what 8 iterations or a broken projection give.
    let gs = rope_strain(Order::GaussSeidel, 16);
    assert!(gs < 0.035, "Gauss–Seidel 16 iterations: strain {gs}");
    let jac = rope_strain(Order::Jacobi, 16);
    assert!(
        jac > gs,
        "Jacobi {jac} should be worse than Gauss–Seidel {gs} at equal iterations"
    );
    // Jacobi needs more iterations for the same strain.
    let needed = [32, 64, 128, 256]
        .into_iter()
        .find(|&k| rope_strain(Order::Jacobi, k) <= gs);
    assert!(
        matches!(needed, Some(k) if k > 16),
        "Jacobi reached {gs} at {needed:?}"
    );
    // Coloured bars (red–black on a rope) sit between the two: in-place
    // within a batch like Gauss–Seidel, but a sweep carries a correction
    // only two links down the rope where the chain-ordered Gauss–Seidel
    // sweep carries it all the way.
    let col = rope_strain(Order::Coloured, 16);
    assert!(
        gs < col && col < jac,
        "coloured {col}, Gauss–Seidel {gs}, Jacobi {jac}"
    );
}

#[test]
fn particles_dropped_in_a_box_never_leave() {
    for strategy in GridStrategy::ALL {
        let mut s = scenes::granular_box(300, strategy);
        s.solver.order = Order::GaussSeidel;
        let plan = s.validate().unwrap();
        let mut b = CpuBackend::new(&plan).unwrap();
        let mut x = vec![DVec3::ZERO; plan.len()];
        let Collider::Box { min, max, .. } = s.colliders[0] else {
            unreachable!()
        };
        for _ in 0..20 {
            b.step(6).unwrap();
            b.read_positions(&mut x).unwrap();
            for (i, p) in x.iter().enumerate() {
                // The centre stays ≥ r inside each wall, to f32 rounding.
                let inside = p.cmpge(min + 0.5 - 1e-4).all() && p.cmple(max - 0.5 + 1e-4).all();
                assert!(inside, "{strategy:?}: particle {i} at {p} left the box");
            }
        }
        let mut d = vec![DVec3::ZERO; plan.len()];
        b.read_displacements(&mut d).unwrap();
        let m = measure(&plan, &x, &d).unwrap();
        // Settled pile after 2 s with 2 iterations: overlaps stay under 20 %
        // of a radius (a missed contact stage gives ~100 %).
        assert!(
            m.penetration_max < 0.2,
            "{strategy:?}: penetration {}",
            m.penetration_max
        );
    }
}

#[test]
fn plan_stages_are_observable_in_stats() {
    // No collisions: no grid stage, no grid memory.
    let plan = scenes::cloth(8).validate().unwrap();
    let mut b = CpuBackend::new(&plan).unwrap();
    b.step(3).unwrap();
    let st = b.read_stats().unwrap();
    assert_eq!(st.stages_run(), vec![Stage::Integrate, Stage::Bars]);
    assert_eq!(st.grid_bytes, 0);
    assert_eq!(st.pair_tests, 0);
    assert_eq!(st.stage_runs[Stage::Bars.index()], 3 * 16);
    // The demo uses every stage and reports contacts (once its pile, which
    // starts 5 cm above the ball, has landed on it: 20 steps, 0.33 s); with
    // a restitution coefficient it also runs the restitution stage, once
    // per substep.
    let mut demo = scenes::demo();
    demo.material.restitution = 0.2;
    let plan = demo.validate().unwrap();
    let mut b = CpuBackend::new(&plan).unwrap();
    b.step(20).unwrap();
    let st = b.read_stats().unwrap();
    assert_eq!(st.stages_run(), Stage::ALL.to_vec());
    assert_eq!(st.stage_runs[Stage::Restitution.index()], st.substeps);
    assert!(st.grid_bytes > 0 && st.pair_tests > 0 && st.contacts > 0);
    assert!(st.pair_tests >= st.contacts);
    // Uniform attributes are stored once: x and d (2 × 12 bytes in f32)
    // per particle, one radius and one inverse mass.
    let plan = scenes::granular_box(64, GridStrategy::LinkedCells)
        .validate()
        .unwrap();
    let b = CpuBackend::new(&plan).unwrap();
    assert_eq!(b.state_bytes(), plan.len() * 24 + 8);
}

#[test]
fn f32_and_f64_agree_on_a_short_horizon() {
    let mut s = scenes::granular_box(200, GridStrategy::SortedCells);
    let (x32, _, _) = run::<CpuBackend>(&plan(&s), 10);
    s.solver.precision = Precision::F64;
    let (x64, _, _) = run::<CpuBackend>(&plan(&s), 10);
    let err = x32
        .iter()
        .zip(&x64)
        .map(|(a, b)| a.distance(*b))
        .fold(0.0, f64::max);
    // Positions ~10 m, f32 ulp ~1e-6; 40 substeps of contacts amplify that
    // by at most a few hundred: 1e-3 m, a 500th of a radius.
    assert!(err < 1e-3, "f32 vs f64: {err}");
}

#[test]
fn bad_runtime_input_is_an_error_not_a_panic() {
    let plan = scenes::rope(4, 4).validate().unwrap();
    let mut b = CpuBackend::new(&plan).unwrap();
    let mut short = vec![DVec3::ZERO; 2];
    let e = b.read_positions(&mut short).unwrap_err();
    assert!(e.to_string().contains("positions"), "{e}");
    let e = b.set_kinematic(&[(2, DVec3::ZERO)]).unwrap_err();
    assert!(
        e.to_string().contains("particle 2") && e.to_string().contains("inv_mass"),
        "{e}"
    );
    let e = b.set_kinematic(&[(9, DVec3::ZERO)]).unwrap_err();
    assert!(e.to_string().contains("out of range"), "{e}");
    let e = b
        .set_kinematic(&[(0, DVec3::ONE), (0, DVec3::ZERO)])
        .unwrap_err();
    assert!(e.to_string().contains("more than once"), "{e}");
    let e = b.set_kinematic(&[(0, DVec3::NAN)]).unwrap_err();
    assert!(matches!(e, BackendError::Input(_)), "{e}");
    // A valid kinematic move of the pinned end.
    b.set_kinematic(&[(0, DVec3::new(0.0, 1.0, 0.0))]).unwrap();
    let mut x = vec![DVec3::ZERO; 5];
    b.read_positions(&mut x).unwrap();
    assert_eq!(x[0], DVec3::new(0.0, 1.0, 0.0));
    b.step(1).unwrap();
    b.read_positions(&mut x).unwrap();
    assert_eq!(x[0], DVec3::new(0.0, 1.0, 0.0));
}

#[test]
fn guides_and_anchors_hold() {
    let mut b = SceneBuilder::new();
    let bead = b.particle(DVec3::new(2.0, 0.0, 0.0), 0.1, 1.0);
    b.velocity(bead, DVec3::new(0.0, 3.0, 1.0));
    b.guide(
        bead,
        GuideShape::Circle {
            center: DVec3::ZERO,
            normal: DVec3::Z,
            radius: 2.0,
        },
        0.0,
    );
    let p = b.particle(DVec3::new(0.0, -1.0, 5.0), 0.1, 1.0);
    b.velocity(p, DVec3::new(2.0, 0.0, 0.0));
    b.anchor(p, DVec3::new(0.0, 0.0, 5.0));
    b.solver().precision = Precision::F64;
    for order in Order::ALL {
        let mut s = b.build();
        s.solver.order = order;
        let p = plan(&s);
        let mut be = stepped::<CpuBackend>(&p, 120);
        let (x, d, _) = read(&mut be);
        let m = measure(&be.settings().resolve(&p).unwrap(), &x, &d).unwrap();
        assert!(
            m.guide_error_max < 1e-9 && m.anchor_error_max < 1e-9,
            "{order:?}: {m:?}"
        );
        assert!(
            x[0].distance(DVec3::new(2.0, 0.0, 0.0)) > 0.1,
            "the bead moved along the circle"
        );
    }
}

#[test]
fn block_builder_and_spheres_in_a_sphere() {
    let mut b = SceneBuilder::new();
    b.block(DVec3::splat(-1.0), UVec3::new(4, 4, 4), 0.6, 0.25, 1.0);
    b.collider(Collider::Sphere {
        center: DVec3::ZERO,
        radius: 2.0,
        side: Side::Inside,
    });
    b.collisions(GridStrategy::MultiCell);
    let p = plan(&b.build());
    let mut be = stepped::<CpuBackend>(&p, 180);
    let (x, d, _) = read(&mut be);
    let m = measure(&be.settings().resolve(&p).unwrap(), &x, &d).unwrap();
    for p in &x {
        assert!(p.length() <= 2.0 - 0.25 + 1e-4, "escaped to {p}");
    }
    assert!(m.penetration_max < 0.2, "{}", m.penetration_max);
}
