//! particula-rayon against the serial reference (particula-cpu): agreement,
//! determinism across thread counts, convergence of coloured bars, errors,
//! and the plan-driven absence of a grid.

mod common;
use common::*;
use particula_core::glam::DVec3;
use particula_core::{
    measure, scenes, Backend, BackendError, GridStrategy, Order, Precision, Scene, SceneBuilder,
    Stage,
};
use particula_cpu::CpuBackend;
use particula_rayon::RayonBackend;

/// Agreement tolerance with serial Jacobi after 10 steps, in metres, for
/// f32. Every value is computed by the same core functions on the same
/// inputs, and every per-particle sum is added in the serial backend's
/// order (see the crate docs), so the results are in fact bit-identical
/// (asserted separately below). The tolerance is what the test would still
/// accept if a summation order changed: positions here are at most ~40 m,
/// where an f32 ulp is ~4e-6 m; a reordered sum moves a correction by about
/// one ulp per relaxation pass, and 10 steps run at most 4 × 2 × 10 = 80
/// contact passes or 160 bar passes — bounded by ~1e-4 m before the
/// (chaotic) pile amplifies it, which 10 steps are too few for.
const TOL_F32: f64 = 1e-4;
/// The same for f64 (ulp ~7e-15 m at 40 m).
const TOL_F64: f64 = 1e-10;

fn jacobi(mut s: Scene) -> Scene {
    s.solver.order = Order::Jacobi;
    s
}

fn agree(name: &str, s: &Scene, steps: u32) {
    let p = plan(s);
    let (xa, da, sa) = run::<CpuBackend>(&p, steps);
    let (xb, db, sb) = run::<RayonBackend>(&p, steps);
    let tol = match s.solver.precision {
        Precision::F32 => TOL_F32,
        Precision::F64 => TOL_F64,
    };
    let (dx, ddisp) = (max_diff(&xa, &xb), max_diff(&da, &db));
    println!("{name}: max |Δx| = {dx:e} m, max |Δd| = {ddisp:e} m");
    assert!(
        dx <= tol && ddisp <= tol,
        "{name}: {dx:e} / {ddisp:e} above {tol:e}"
    );
    assert!(
        same_bits(&xa, &xb) && same_bits(&da, &db),
        "{name}: within tolerance but not bit-identical to serial (did a summation order change?)"
    );
    assert_eq!(sa.stage_runs, sb.stage_runs, "{name}: stage runs");
    assert_eq!(sa.pair_tests, sb.pair_tests, "{name}: pair tests");
    assert_eq!(sa.contacts, sb.contacts, "{name}: contacts");
    assert_eq!((sa.steps, sa.substeps), (sb.steps, sb.substeps));
}

#[test]
fn jacobi_matches_serial_on_rope_and_cloth() {
    agree("rope(50)", &jacobi(scenes::rope(50, 16)), 10);
    agree("cloth(32)", &jacobi(scenes::cloth(32)), 10);
}

#[test]
fn jacobi_matches_serial_on_granular_box_every_strategy() {
    for strategy in GridStrategy::ALL {
        agree(
            &format!("granular_box(3000, {strategy:?})"),
            &scenes::granular_box(3000, strategy),
            10,
        );
    }
    // Longer, once the pile is dense: still bit-identical.
    agree(
        "granular_box(2000, SortedCells) × 60",
        &scenes::granular_box(2000, GridStrategy::SortedCells),
        60,
    );
}

#[test]
fn jacobi_matches_serial_on_demo_with_every_stage() {
    // Anchors, guides, colliders of every kind, bars and contacts at once
    // (the pile lands on the ball between steps 6 and 10: 20 steps).
    agree("demo", &jacobi(scenes::demo()), 20);
}

#[test]
fn f64_matches_serial() {
    let mut s = scenes::granular_box(2000, GridStrategy::LinkedCells);
    s.solver.precision = Precision::F64;
    agree("granular_box f64", &s, 10);
    let mut c = jacobi(scenes::cloth(24));
    c.solver.precision = Precision::F64;
    agree("cloth f64", &c, 10);
}

#[test]
fn substeps_match_serial() {
    let mut s = jacobi(scenes::cloth(16));
    s.solver.substeps = Some(3);
    agree("cloth 3 substeps", &s, 5);
}

#[test]
fn coloured_bars_match_serial_coloured() {
    for (name, mut s) in [("rope", scenes::rope(40, 8)), ("cloth", scenes::cloth(48))] {
        s.solver.order = Order::Coloured;
        let p = plan(&s);
        let (xa, da, _) = run::<CpuBackend>(&p, 10);
        let (xb, db, _) = run::<RayonBackend>(&p, 10);
        // Bars of one colour share no particle: order inside a batch cannot
        // matter, so this is exact.
        assert!(same_bits(&xa, &xb) && same_bits(&da, &db), "{name}");
    }
}

/// Coloured bars against serial Gauss–Seidel per iteration on a hanging
/// rope (max bar strain after 30 and 120 steps, 4…32 iterations).
///
/// Measured: coloured is *not* as fast as Gauss–Seidel here — its strain is
/// 1.9–2.0× Gauss–Seidel's at every iteration count. The rope's greedy
/// colouring is red–black (even bars, then odd bars), and the serial
/// Gauss–Seidel sweep runs from the pinned end outward, so one sweep
/// carries the pin's correction down the whole chain, while a red–black
/// sweep carries it two links. Coloured does converge clearly faster than
/// Jacobi. The test asserts what holds: coloured < Jacobi, and coloured
/// within 2.1× of Gauss–Seidel.
#[test]
fn coloured_bars_converge_between_jacobi_and_gauss_seidel() {
    for k in [4u32, 8, 16, 32] {
        for steps in [30u32, 120] {
            let strain = |order: Order, rayon: bool| {
                let mut s = scenes::rope(100, k);
                s.solver.order = order;
                let p = plan(&s);
                let (x, d, _) = if rayon {
                    run::<RayonBackend>(&p, steps)
                } else {
                    run::<CpuBackend>(&p, steps)
                };
                let m = measure(&p, &x, &d).unwrap();
                assert!(m.finite);
                m.bar_strain_max
            };
            let gs = strain(Order::GaussSeidel, false);
            let col = strain(Order::Coloured, true);
            let jac = strain(Order::Jacobi, true);
            println!("k {k:2} steps {steps:3}: GS {gs:.3e}  coloured {col:.3e}  Jacobi {jac:.3e}  coloured/GS {:.2}", col / gs);
            assert!(col < jac, "coloured should beat Jacobi: {col} vs {jac}");
            assert!(col <= 2.1 * gs, "coloured/GS = {}", col / gs);
        }
    }
}

#[test]
fn bit_identical_for_1_2_and_8_threads_and_run_to_run() {
    for strategy in GridStrategy::ALL {
        // 20 000 particles: about ten work units per pass, so the atomic
        // grid builds and reference scatters really interleave.
        let p = plan(&scenes::granular_box(20_000, strategy));
        let go = |t: usize| in_pool(t, || run::<RayonBackend>(&p, 25));
        let (x1, d1, s1) = go(1);
        for (t, rep) in [(2, 0), (8, 0), (2, 1), (8, 1)] {
            let (x, d, s) = go(t);
            assert!(
                same_bits(&x1, &x) && same_bits(&d1, &d),
                "{strategy:?}: {t} threads (repeat {rep}) differ from 1 thread by {:e}",
                max_diff(&x1, &x)
            );
            assert_eq!((s1.pair_tests, s1.contacts), (s.pair_tests, s.contacts));
        }
    }
    // Bars and coloured bars too.
    for order in [Order::Jacobi, Order::Coloured] {
        let mut s = scenes::cloth(64);
        s.solver.order = order;
        let p = plan(&s);
        let (a, _, _) = in_pool(1, || run::<RayonBackend>(&p, 10));
        let (b, _, _) = in_pool(8, || run::<RayonBackend>(&p, 10));
        assert!(same_bits(&a, &b), "{order:?}");
    }
}

#[test]
fn gauss_seidel_is_unsupported_when_anything_relaxes() {
    let mut rope = scenes::rope(10, 4);
    rope.solver.order = Order::GaussSeidel;
    let p = plan(&rope);
    match RayonBackend::new(&p) {
        Err(BackendError::Unsupported { backend, option }) => {
            assert_eq!(backend, "rayon");
            assert!(option.contains("gauss-seidel"), "{option}");
        }
        other => panic!("expected Unsupported, got {other:?}"),
    }
    let caps = RayonBackend::supported();
    assert_eq!(caps.orders, vec![Order::Jacobi, Order::Coloured]);
    assert!(caps.parallel);
    // Nothing to relax: the order is irrelevant and the plan runs.
    let mut b = SceneBuilder::new();
    b.particle(DVec3::ZERO, 0.1, 1.0);
    let p = plan(&b.build());
    assert_eq!(p.scene().solver.order, Order::Auto);
    let mut sim = RayonBackend::new(&p).unwrap();
    assert_eq!(sim.settings().order(), Order::Coloured);
    sim.step(60).unwrap();
    let (x, _, _) = read(&mut sim);
    assert!(
        (x[0].y + 0.5 * 9.81).abs() < 0.1,
        "free fall for 1 s: {}",
        x[0].y
    );
}

#[test]
fn set_kinematic_checks_and_moves_pinned_particles() {
    let p = plan(&jacobi(scenes::rope(5, 4)));
    let mut sim = RayonBackend::new(&p).unwrap();
    sim.step(2).unwrap();
    let (x0, d0, _) = read(&mut sim);
    let bad = [
        vec![(1u32, DVec3::ONE)],                     // a free particle
        vec![(99u32, DVec3::ONE)],                    // out of range
        vec![(0u32, DVec3::new(f64::NAN, 0.0, 0.0))], // not finite
        vec![(0u32, DVec3::ONE), (1u32, DVec3::ONE)], // one bad target of two
    ];
    for targets in bad {
        assert!(
            matches!(sim.set_kinematic(&targets), Err(BackendError::Input(_))),
            "{targets:?}"
        );
        let (x, d, _) = read(&mut sim);
        assert!(
            same_bits(&x, &x0) && same_bits(&d, &d0),
            "state changed by rejected {targets:?}"
        );
    }
    let target = DVec3::new(0.0, 0.25, 0.0);
    sim.set_kinematic(&[(0, target)]).unwrap();
    let (x, d, _) = read(&mut sim);
    assert_eq!(x[0], target);
    assert_eq!(d[0], target - x0[0]);
    // Buffers of the wrong length are errors too.
    assert!(sim.read_positions(&mut [DVec3::ZERO; 2]).is_err());
    assert!(sim.read_displacements(&mut []).is_err());
}

#[test]
fn no_collisions_no_grid() {
    let p = plan(&jacobi(scenes::cloth(32)));
    assert!(!p.stages().has(Stage::Grid));
    let mut sim = RayonBackend::new(&p).unwrap();
    assert_eq!(sim.read_stats().unwrap().grid_bytes, 0);
    sim.step(3).unwrap();
    let s = sim.read_stats().unwrap();
    assert_eq!(s.grid_bytes, 0);
    assert!(!s.ran(Stage::Grid) && !s.ran(Stage::Contacts));
    assert_eq!(s.stages_run(), vec![Stage::Integrate, Stage::Bars]);
    assert_eq!(s.stage_runs[Stage::Bars.index()], 3 * 16);
    assert_eq!((s.pair_tests, s.contacts), (0, 0));

    // With collisions: a grid, built once per substep.
    let p = plan(&scenes::granular_box(500, GridStrategy::SortedCells));
    let mut sim = RayonBackend::new(&p).unwrap();
    assert!(sim.read_stats().unwrap().grid_bytes > 0);
    sim.step(2).unwrap();
    let s = sim.read_stats().unwrap();
    assert_eq!(s.stage_runs[Stage::Grid.index()], 2 * 4);
    assert_eq!(s.stage_runs[Stage::Contacts.index()], 2 * 4 * 2);
    assert!(s.pair_tests > 0 && s.grid_bytes > 0);
    assert!(s.total_time >= s.time(Stage::Contacts));
}

#[test]
fn empty_single_and_all_pinned_scenes_run() {
    let empty = plan(&SceneBuilder::new().build());
    let mut sim = RayonBackend::new(&empty).unwrap();
    sim.step(3).unwrap();
    assert_eq!(sim.read_stats().unwrap().steps, 3);
    assert!((sim.time() - 3.0 / 60.0).abs() < 1e-12);

    let mut b = SceneBuilder::new();
    b.block(
        DVec3::ZERO,
        particula_core::glam::UVec3::new(4, 4, 4),
        0.5,
        0.3,
        0.0,
    );
    b.collisions(GridStrategy::MultiCell);
    b.solver().order = Order::Jacobi;
    let p = plan(&b.build());
    let (x0, _, _) = {
        let mut sim = RayonBackend::new(&p).unwrap();
        read(&mut sim)
    };
    let (x, d, _) = run::<RayonBackend>(&p, 5);
    assert!(same_bits(&x, &x0), "pinned particles never move");
    assert!(d.iter().all(|v| *v == DVec3::ZERO));
}

#[test]
fn coincident_particles_stay_finite_and_match_serial() {
    let mut b = SceneBuilder::new();
    for _ in 0..50 {
        b.particle(DVec3::new(1.0, 1.0, 1.0), 0.1, 1.0);
    }
    b.collisions(GridStrategy::SortedCells);
    b.solver().order = Order::Jacobi;
    agree("50 coincident", &b.build(), 10);
}
