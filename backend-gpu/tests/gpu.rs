//! Device tests of particula-gpu: agreement with the serial reference
//! (`particula_cpu::CpuBackend`, Jacobi and coloured, f32), errors, the
//! plan-driven allocation and the contact counts of the three grids.
//!
//! A custom harness (`libtest-mimic`, `harness = false`): without an adapter
//! every test is reported as *ignored* with the reason; with `CI` set
//! (anything but empty, `false`, `0`) or `PARTICULA_REQUIRE_GPU=1` a missing
//! adapter fails it.
//! All tests share one device (created once per process by the crate).

use particula_core::glam::DVec3;
use particula_core::{
    scenes, Backend, BackendError, Collider, GridStrategy, GuideShape, Order, Plan, Precision,
    Scene, SceneBuilder, Side, Stage, StepStats,
};
use particula_cpu::CpuBackend;
use particula_gpu::{GpuBackend, GpuOptions};

use libtest_mimic::{Arguments, Completion, Failed, Trial};
use particula_core::backend::missing_device;

/// Runs every test as a trial: without an adapter each is reported as
/// *ignored* with the reason (or failed when a device is required:
/// `particula_core::backend::missing_device`).
fn main() {
    let args = Arguments::from_args();
    private_runtime_dir();
    let device = particula_gpu::adapter();
    match &device {
        Ok(a) => eprintln!("particula-gpu tests: adapter {a}"),
        Err(e) => eprintln!("particula-gpu tests: no adapter: {e}"),
    }
    let missing = device.err().map(|e| e.to_string());
    let tests: &[(&str, fn())] = &[
        (
            "agrees_with_cpu_on_rope_jacobi",
            agrees_with_cpu_on_rope_jacobi,
        ),
        (
            "agrees_with_cpu_on_cloth_jacobi_and_coloured",
            agrees_with_cpu_on_cloth_jacobi_and_coloured,
        ),
        (
            "agrees_with_cpu_on_granular_box_every_strategy",
            agrees_with_cpu_on_granular_box_every_strategy,
        ),
        (
            "agrees_with_cpu_without_averaging",
            agrees_with_cpu_without_averaging,
        ),
        (
            "agrees_with_cpu_on_collision_cloth_every_strategy",
            agrees_with_cpu_on_collision_cloth_every_strategy,
        ),
        (
            "agrees_with_cpu_on_every_stage_and_shape",
            agrees_with_cpu_on_every_stage_and_shape,
        ),
        (
            "strategies_find_the_same_contacts",
            strategies_find_the_same_contacts,
        ),
        (
            "oversize_scene_is_a_limit_error",
            oversize_scene_is_a_limit_error,
        ),
        (
            "set_kinematic_moves_pinned_and_rejects_free_particles",
            set_kinematic_moves_pinned_and_rejects_free_particles,
        ),
        (
            "pipelines_and_buffers_follow_the_plan",
            pipelines_and_buffers_follow_the_plan,
        ),
        ("read_stats_synchronises", read_stats_synchronises),
        (
            "empty_and_single_particle_scenes_run",
            empty_and_single_particle_scenes_run,
        ),
        (
            "sorted_cells_scan_handles_many_blocks",
            sorted_cells_scan_handles_many_blocks,
        ),
        (
            "sorted_cells_runs_are_reproducible",
            sorted_cells_runs_are_reproducible,
        ),
        (
            "averaging_keeps_the_momentum_of_a_dense_cluster",
            averaging_keeps_the_momentum_of_a_dense_cluster,
        ),
        (
            "three_spheres_in_a_line_keep_zero_momentum",
            three_spheres_in_a_line_keep_zero_momentum,
        ),
        (
            "multi_cell_finds_contacts_formed_during_the_iterations",
            multi_cell_finds_contacts_formed_during_the_iterations,
        ),
        (
            "averaging_keeps_the_momentum_of_jacobi_bars",
            averaging_keeps_the_momentum_of_jacobi_bars,
        ),
        (
            "write_state_resumes_a_run_and_rejects_bad_input",
            write_state_resumes_a_run_and_rejects_bad_input,
        ),
    ];
    // Checked before any device is touched: runs everywhere.
    let mut trials = vec![Trial::test("f64_and_gauss_seidel_are_unsupported", || {
        f64_and_gauss_seidel_are_unsupported();
        Ok(())
    })];
    trials.extend(tests.iter().map(|&(name, test)| {
        let missing = missing.clone();
        Trial::ignorable_test(name, move || match missing {
            None => {
                test();
                Ok(Completion::Completed)
            }
            Some(e) => match missing_device(format!("no GPU adapter: {e}")) {
                Ok(why) => Ok(Completion::ignored_with(why)),
                Err(failure) => Err(Failed::from(failure)),
            },
        })
    }));
    libtest_mimic::run(&args, trials).exit();
}

/// lavapipe warns when XDG_RUNTIME_DIR is unset; give it a private dir.
fn private_runtime_dir() {
    if std::env::var_os("XDG_RUNTIME_DIR").is_some() {
        return;
    }
    let dir = std::env::temp_dir().join(format!("particula-xdg-{}", std::process::id()));
    if std::fs::create_dir_all(&dir).is_ok() {
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            // Best effort: lavapipe only warns about the permissions.
            let _ = std::fs::set_permissions(&dir, std::fs::Permissions::from_mode(0o700));
        }
        std::env::set_var("XDG_RUNTIME_DIR", &dir);
    }
}

fn run<B: Backend>(plan: &Plan, steps: u32) -> (Vec<DVec3>, Vec<DVec3>, StepStats) {
    let mut b =
        B::new(plan).unwrap_or_else(|e| panic!("{} backend: {e}", std::any::type_name::<B>()));
    b.step(steps).unwrap();
    let mut x = vec![DVec3::ZERO; plan.len()];
    let mut d = vec![DVec3::ZERO; plan.len()];
    // A read of state synchronises, so the statistics are the step's.
    b.read_positions(&mut x).unwrap();
    b.read_displacements(&mut d).unwrap();
    let stats = b.read_stats().unwrap();
    (x, d, stats)
}

fn max_err(a: &[DVec3], b: &[DVec3]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(p, q)| (*p - *q).abs().max_element())
        .fold(0.0, f64::max)
}

/// Runs `scene` 10 steps on both backends and checks max |x_gpu − x_cpu|
/// (and the displacements) against `tol`; returns the error.
fn agree(name: &str, scene: &Scene, tol: f64) -> f64 {
    agree_steps(name, scene, 10, tol)
}

fn agree_steps(name: &str, scene: &Scene, steps: u32, tol: f64) -> f64 {
    let plan = scene.validate().unwrap();
    let (xc, dc, sc) = run::<CpuBackend>(&plan, steps);
    let (xg, dg, sg) = run::<GpuBackend>(&plan, steps);
    assert!(
        xg.iter().all(|v| v.is_finite()),
        "{name}: non-finite GPU positions"
    );
    let ex = max_err(&xg, &xc);
    let ed = max_err(&dg, &dc);
    eprintln!(
        "[agreement] {name}: N = {}, {steps} steps, max |x_gpu - x_cpu| = {ex:.3e}, max |d_gpu - d_cpu| = {ed:.3e} (tolerance {tol:.0e}); contacts cpu {} gpu {}",
        plan.len(),
        sc.contacts,
        sg.contacts
    );
    assert!(ex <= tol, "{name}: positions differ by {ex:e} > {tol:e}");
    assert!(
        ed <= tol,
        "{name}: displacements differ by {ed:e} > {tol:e}"
    );
    assert_eq!(sg.steps, sc.steps);
    assert_eq!(sg.substeps, sc.substeps);
    assert_eq!(sg.stage_runs, sc.stage_runs, "{name}: stage runs");
    ex
}

// Tolerances. Both backends compute in f32 from bit-identical initial data
// (`State::<f32>::new`) with the same formulas, but not bit for bit: the
// device may fuse multiply–adds and rounds sqrt/division to within a few
// ulps (Vulkan allows 2.5 ulp for division), and a particle's contact
// corrections are summed in grid-build order, which is set by atomics on the
// GPU. Each such difference is a few ulps of the coordinate (|x| ≲ 30 m:
// ulp ≈ 2e-6 m), and relaxation contracts errors rather than amplifying them
// over 10 steps. Constraint chains (rope, cloth: 16 Jacobi iterations per
// step, 10 steps) accumulate ~10³ such roundings: 1e-4 m is two orders
// above the observed error yet 400× below the 0.04 m particle radius. The
// granular box is contact-dominated (pairs that just touch in one backend
// but not the other switch a projection on or off), so it gets 1e-3 m,
// still 500× below its radius of 0.5 m.
const TOL_CHAIN: f64 = 1e-4;
const TOL_GRANULAR: f64 = 1e-3;

fn jacobi(mut s: Scene) -> Scene {
    s.solver.order = Order::Jacobi;
    s
}

fn agrees_with_cpu_on_rope_jacobi() {
    agree("rope(40), Jacobi", &jacobi(scenes::rope(40, 16)), TOL_CHAIN);
}

fn agrees_with_cpu_on_cloth_jacobi_and_coloured() {
    agree("cloth(16), Jacobi", &scenes::cloth(16), TOL_CHAIN);
    let mut s = scenes::cloth(16);
    s.solver.order = Order::Coloured;
    agree("cloth(16), Coloured", &s, TOL_CHAIN);
    let mut s = scenes::rope(40, 16);
    s.solver.order = Order::Coloured;
    agree("rope(40), Coloured", &s, TOL_CHAIN);
}

fn agrees_with_cpu_on_granular_box_every_strategy() {
    for st in GridStrategy::ALL {
        agree(
            &format!("granular_box(1500, {st:?})"),
            &scenes::granular_box(1500, st),
            TOL_GRANULAR,
        );
    }
}

fn agrees_with_cpu_without_averaging() {
    // Without constraint averaging a Jacobi pass is x + ω·Σ Δx in every
    // backend (docs/MODEL.md §4.2–4.3), so the agreement does not depend on
    // the averaging rule. (MultiCell is left to the every-strategy tests:
    // it rebuilds its insertion before every contact pass.)
    // (The cloth diverges under plain Jacobi with ω = 1 — up to 8 bars per
    // particle, each correction applied in full — so the bar case is a rope.)
    let mut s = jacobi(scenes::rope(40, 16));
    s.solver.averaging = false;
    agree("rope(40), Jacobi, no averaging", &s, TOL_CHAIN);
    for st in [GridStrategy::LinkedCells, GridStrategy::SortedCells] {
        let mut s = scenes::granular_box(1500, st);
        s.solver.averaging = false;
        agree(
            &format!("granular_box(1500, {st:?}), no averaging"),
            &s,
            TOL_GRANULAR,
        );
    }
}

fn agrees_with_cpu_on_collision_cloth_every_strategy() {
    // The cloth with particle–particle collisions on: bars, pins and a grid.
    for st in GridStrategy::ALL {
        let mut s = scenes::cloth(12);
        s.collisions.enabled = true;
        s.collisions.strategy = st;
        agree(&format!("cloth(12) + collisions, {st:?}"), &s, TOL_CHAIN);
    }
}

/// Every guide shape and every collider kind, anchors, per-particle radii
/// and masses, on both sides of every closed collider.
fn every_shape_scene() -> Scene {
    let mut b = SceneBuilder::new();
    b.random_fill(
        DVec3::new(-3.0, 0.5, -3.0),
        DVec3::new(3.0, 6.0, 3.0),
        150,
        (0.1, 0.25),
        1.0,
        7,
    );
    for i in (0..150).step_by(7) {
        b.inv_mass(i, 0.5);
    }
    let g = |i: u32| i + 150;
    for k in 0..10u32 {
        b.particle(
            DVec3::new(k as f64 * 0.3 - 1.5, 7.0, 0.2 * k as f64),
            0.1,
            1.0,
        );
    }
    b.anchor(g(0), DVec3::new(-1.5, 8.0, 0.0));
    b.anchor(g(0), DVec3::new(-1.0, 8.0, 0.0));
    b.anchor(g(1), DVec3::new(0.0, 7.5, 0.0));
    b.guide(
        g(2),
        GuideShape::Plane {
            point: DVec3::new(0.0, 7.0, 0.0),
            normal: DVec3::new(0.0, 2.0, 0.5),
        },
        0.1,
    );
    b.guide(
        g(3),
        GuideShape::Line {
            point: DVec3::new(0.0, 7.0, 0.0),
            direction: DVec3::new(1.0, 0.2, 0.0),
        },
        0.0,
    );
    b.guide(
        g(4),
        GuideShape::Segment {
            a: DVec3::new(-1.0, 7.0, 0.0),
            b: DVec3::new(1.0, 7.5, 1.0),
        },
        0.05,
    );
    b.guide(
        g(5),
        GuideShape::Circle {
            center: DVec3::new(0.0, 7.0, 0.0),
            normal: DVec3::Y,
            radius: 1.2,
        },
        0.0,
    );
    b.guide(
        g(6),
        GuideShape::Polyline {
            points: vec![
                DVec3::new(-2.0, 7.0, 0.0),
                DVec3::new(0.0, 6.5, 1.0),
                DVec3::new(2.0, 7.0, 0.0),
            ],
            closed: true,
        },
        0.0,
    );
    b.guide(
        g(7),
        GuideShape::Polyline {
            points: vec![DVec3::new(-2.0, 7.2, 0.5), DVec3::new(2.0, 7.2, 0.5)],
            closed: false,
        },
        0.0,
    );
    b.guide(
        g(7),
        GuideShape::Plane {
            point: DVec3::new(0.0, 0.0, 0.5),
            normal: DVec3::Z,
        },
        0.0,
    );
    b.bar(g(8), g(9));
    b.pin(g(9));
    b.collider(Collider::Box {
        min: DVec3::new(-4.0, 0.0, -4.0),
        max: DVec3::new(4.0, 12.0, 4.0),
        side: Side::Inside,
    });
    b.collider(Collider::Plane {
        point: DVec3::new(0.0, 0.3, 0.0),
        normal: DVec3::new(0.1, 1.0, 0.0),
    });
    b.collider(Collider::Sphere {
        center: DVec3::new(0.0, 1.0, 0.0),
        radius: 1.0,
        side: Side::Outside,
    });
    b.collider(Collider::Sphere {
        center: DVec3::new(0.0, 4.0, 0.0),
        radius: 9.0,
        side: Side::Inside,
    });
    b.collider(Collider::Box {
        min: DVec3::new(1.5, 0.0, 1.5),
        max: DVec3::new(2.5, 1.0, 2.5),
        side: Side::Outside,
    });
    b.collider(Collider::Capsule {
        a: DVec3::new(-3.0, 1.0, -2.0),
        b: DVec3::new(3.0, 1.5, -2.0),
        radius: 0.4,
    });
    b.collisions(GridStrategy::MultiCell);
    b.damping(0.99);
    let s = b.solver();
    s.order = Order::Jacobi;
    s.substeps = Some(2);
    s.iterations = Some(4);
    b.build()
}

fn agrees_with_cpu_on_every_stage_and_shape() {
    let s = every_shape_scene();
    let plan = s.validate().unwrap();
    assert_eq!(plan.stages().iter().count(), 7);
    for st in GridStrategy::ALL {
        let mut s = s.clone();
        s.collisions.strategy = st;
        agree(&format!("every stage and shape, {st:?}"), &s, TOL_GRANULAR);
    }
    // (Measured on the demo's earlier layout, whose pile started in
    // contact around the ball; the pile now starts above it and its first
    // contacts form between steps 6 and 10, 77 at step 10.)
    // The demo's dense pile around a sphere collider is chaotic under
    // constraint averaging: a pair that touches by one ulp in one backend
    // and not the other changes a particle's constraint count, hence the
    // ω/count divisor of all its other corrections — a jump, not a rounding.
    // On lavapipe the backends agree bit for bit for 2 steps, first differ
    // by one ulp at step 3 and by ~1e-2 m at step 10. So: tight agreement
    // before the divergence, and after 10 steps a bound of 0.05 m (a fifth
    // of the pile's radius 0.25 m) that catches wrong physics, not chaos.
    let demo = jacobi(scenes::demo());
    agree_steps("demo, Jacobi", &demo, 2, TOL_CHAIN);
    agree_steps("demo, Jacobi", &demo, 10, 0.05);
}

fn strategies_find_the_same_contacts() {
    // One substep, one iteration: contacts are found on the integrated
    // positions, which are identical everywhere, so the counts must match
    // exactly (later iterations depend on rounding).
    let mut b = SceneBuilder::new();
    b.random_fill(DVec3::ZERO, DVec3::splat(6.0), 600, (0.15, 0.3), 1.0, 42);
    b.pin(3);
    b.pin(10);
    b.collisions(GridStrategy::LinkedCells);
    let s = b.solver();
    s.order = Order::Jacobi;
    s.substeps = Some(1);
    s.iterations = Some(1);
    let base = b.build();
    let mut counts = Vec::new();
    for st in GridStrategy::ALL {
        let mut s = base.clone();
        s.collisions.strategy = st;
        let plan = s.validate().unwrap();
        let (_, _, g) = run::<GpuBackend>(&plan, 1);
        let (_, _, c) = run::<CpuBackend>(&plan, 1);
        eprintln!(
            "[contacts] {st:?}: gpu contacts {} pair tests {}; cpu contacts {} pair tests {}",
            g.contacts, g.pair_tests, c.contacts, c.pair_tests
        );
        assert!(g.contacts > 100, "the scene must have many contacts");
        assert_eq!(
            g.contacts, c.contacts,
            "{st:?}: contact count differs from the CPU's"
        );
        // The CPU's SortedCells tests a per-substep candidate list after one
        // search of the cells (docs/MODEL.md §5), so its pair-test count is
        // its own; the two cell-walking strategies test the same pairs.
        if st != GridStrategy::SortedCells {
            assert_eq!(
                g.pair_tests, c.pair_tests,
                "{st:?}: pair tests differ from the CPU's"
            );
        }
        counts.push(g.contacts);
    }
    assert!(
        counts.windows(2).all(|w| w[0] == w[1]),
        "strategies disagree: {counts:?}"
    );
}

fn f64_and_gauss_seidel_are_unsupported() {
    // Needs no adapter: checked before the device is touched.
    let mut f64 = scenes::cloth(4);
    f64.solver.precision = Precision::F64;
    let mut gauss_seidel = scenes::rope(10, 4);
    gauss_seidel.solver.order = Order::GaussSeidel;
    for (s, what) in [(f64, "f64"), (gauss_seidel, "gauss-seidel")] {
        let e = GpuBackend::new(&s.validate().unwrap())
            .err()
            .unwrap_or_else(|| panic!("{what} must be refused"));
        assert!(matches!(e, BackendError::Unsupported { .. }), "{e}");
        assert!(e.to_string().contains(what), "{e}");
    }
}

fn oversize_scene_is_a_limit_error() {
    let plan = scenes::granular_box(1000, GridStrategy::MultiCell)
        .validate()
        .unwrap();
    let opts = GpuOptions {
        max_buffer_bytes: Some(64 * 1024),
    };
    match GpuBackend::with_options(&plan, &opts) {
        Err(BackendError::Limit {
            needed,
            limit,
            what,
            ..
        }) => {
            eprintln!("[limit] refused: {what} needs {needed} > {limit}");
            assert!(needed > limit && limit == 64 * 1024);
        }
        Err(e) => panic!("expected a Limit error, got {e}"),
        Ok(_) => panic!("expected a Limit error"),
    }
    // The same plan under the device's own limits is accepted.
    GpuBackend::new(&plan).unwrap();

    // A scene beyond the device's own storage binding limit: MultiCell
    // entries take 128 bytes per particle, so limit / 128 + 1 particles
    // need a larger binding (e.g. a 128 MiB limit: 1 048 577 particles; a
    // 4 GiB one: 33 554 433). Always built on the host, whatever the
    // device: the backend must refuse it before allocating anything.
    let l = particula_gpu::limits().unwrap();
    let limit = l.max_storage_buffer_binding_size.min(l.max_buffer_size);
    eprintln!(
        "[limit] device max_storage_buffer_binding_size {} max_buffer_size {}",
        l.max_storage_buffer_binding_size, l.max_buffer_size
    );
    let n = limit / 128 + 1;
    let limits = particula_core::plan::Limits {
        max_particles: (n as usize).max(particula_core::plan::Limits::default().max_particles),
        max_bytes: u64::MAX,
        ..Default::default()
    };
    // A cube of n particles (or a little more), built under the same raised
    // limits: the standard scenes' builder keeps the default particle limit.
    let side = (n as f64).cbrt().ceil() as u32;
    let mut b = particula_core::SceneBuilder::with_limits(limits);
    b.block(
        DVec3::ZERO,
        particula_core::glam::UVec3::splat(side),
        1.02,
        0.5,
        1.0,
    );
    b.collisions(GridStrategy::MultiCell);
    b.solver().order = Order::Jacobi;
    let plan = b.build().validate_with(&limits).unwrap();
    let n = plan.len() as u64;
    match GpuBackend::new(&plan) {
        Err(BackendError::Limit {
            what,
            needed,
            limit: l2,
            ..
        }) => {
            eprintln!("[limit] N = {n} refused by the device limit: {what} needs {needed} > {l2}");
            assert_eq!(l2, limit);
        }
        Err(e) => panic!("expected a Limit error, got {e}"),
        Ok(_) => panic!("N = {n} should exceed the device limit {limit}"),
    }
}

fn set_kinematic_moves_pinned_and_rejects_free_particles() {
    let plan = scenes::cloth(6).validate().unwrap();
    let mut g = GpuBackend::new(&plan).unwrap();
    let mut c = CpuBackend::new(&plan).unwrap();
    // Particle 1 is free: rejected, nothing changed.
    let e = g
        .set_kinematic(&[(0, DVec3::ONE), (1, DVec3::ONE)])
        .unwrap_err();
    assert!(matches!(e, BackendError::Input(_)), "{e}");
    assert!(g.set_kinematic(&[(0, DVec3::NAN)]).is_err());
    assert!(g.set_kinematic(&[(1000, DVec3::ZERO)]).is_err());
    let mut x = vec![DVec3::ZERO; plan.len()];
    g.read_positions(&mut x).unwrap();
    assert_eq!(x[0], plan.scene().particles.positions[0]);
    // Pinned 0 and 5 move; the displacement is the move.
    let t = [
        (0, DVec3::new(0.0, 0.1, 0.0)),
        (5, DVec3::new(0.5, 0.1, 0.0)),
    ];
    g.set_kinematic(&t).unwrap();
    c.set_kinematic(&t).unwrap();
    let mut d = vec![DVec3::ZERO; plan.len()];
    g.read_positions(&mut x).unwrap();
    g.read_displacements(&mut d).unwrap();
    assert!((x[0] - t[0].1).length() < 1e-6 && (x[5] - t[1].1).length() < 1e-6);
    assert!((d[0] - DVec3::new(0.0, 0.1, 0.0)).length() < 1e-6);
    assert!(g.pipelines().contains(&"kinematic"));
    g.step(5).unwrap();
    c.step(5).unwrap();
    let mut xc = vec![DVec3::ZERO; plan.len()];
    g.read_positions(&mut x).unwrap();
    c.read_positions(&mut xc).unwrap();
    let e = max_err(&x, &xc);
    eprintln!("[kinematic] after 5 steps max |x_gpu - x_cpu| = {e:.3e}");
    assert!(e < TOL_CHAIN);
    // Wrong buffer length: an error, not a panic.
    assert!(g.read_positions(&mut x[..3]).is_err());
}

fn pipelines_and_buffers_follow_the_plan() {
    // No collisions: no grid buffers or pipelines, grid_bytes 0.
    let plan = scenes::cloth(8).validate().unwrap();
    let mut g = GpuBackend::new(&plan).unwrap();
    eprintln!("[plan] cloth pipelines {:?}", g.pipelines());
    assert_eq!(g.pipelines(), vec!["integrate", "bars.gather"]);
    // Averaging without contacts: the bar counts ride in the adjacency, no
    // contact counts buffer.
    assert!(plan.scene().solver.averaging);
    assert!(!g.buffers().iter().any(|b| b.name == "grid.counts"));
    assert!(g
        .buffers()
        .iter()
        .all(|b| !b.grid && !b.name.starts_with("grid")));
    assert!(!g
        .buffers()
        .iter()
        .any(|b| b.name.starts_with("colliders") || b.name.starts_with("anchors")));
    g.step(1).unwrap();
    let stats = g.read_stats().unwrap();
    assert_eq!(stats.grid_bytes, 0);
    assert!(!stats.ran(Stage::Grid) && !stats.ran(Stage::Contacts));
    assert_eq!(stats.pair_tests, 0);

    let mut s = scenes::cloth(8);
    s.solver.order = Order::Coloured;
    let g = GpuBackend::new(&s.validate().unwrap()).unwrap();
    assert_eq!(g.pipelines(), vec!["integrate", "bars.coloured"]);
    assert!(g.buffers().iter().any(|b| b.name == "bars.batches"));

    for (st, want) in [
        (GridStrategy::LinkedCells, vec!["grid.head", "grid.cells"]),
        (
            GridStrategy::SortedCells,
            vec!["grid.buckets", "grid.cells", "grid.slots"],
        ),
        (
            GridStrategy::MultiCell,
            vec!["grid.head", "grid.entries", "grid.bounds"],
        ),
    ] {
        let plan = scenes::granular_box(300, st).validate().unwrap();
        let mut g = GpuBackend::new(&plan).unwrap();
        eprintln!("[plan] granular {st:?} pipelines {:?}", g.pipelines());
        let names: Vec<_> = g.buffers().iter().map(|b| b.name).collect();
        for w in want {
            assert!(names.contains(&w), "{st:?}: missing {w} in {names:?}");
        }
        assert!(!g.pipelines().iter().any(|p| p.starts_with("bars")));
        assert!(g.pipelines().iter().any(|p| p.starts_with("contacts")));
        assert!(g.pipelines().contains(&"colliders"));
        g.step(1).unwrap();
        let gb = g.read_stats().unwrap().grid_bytes;
        let sum: u64 = g
            .buffers()
            .iter()
            .filter(|b| b.grid && b.name != "grid.counters.read")
            .map(|b| b.bytes)
            .sum();
        assert_eq!(gb as u64, sum);
        assert!(gb > 0);
        // Constraint averaging (on in the granular box): the counting pass
        // and its buffer of N counts; without averaging neither.
        let short = match st {
            GridStrategy::LinkedCells => "linked",
            GridStrategy::SortedCells => "sorted",
            GridStrategy::MultiCell => "multi",
            GridStrategy::Auto => unreachable!("GridStrategy::ALL is the concrete strategies"),
        };
        let counts = |g: &GpuBackend| g.buffers().into_iter().find(|b| b.name == "grid.counts");
        assert!(plan.scene().solver.averaging);
        assert_eq!(counts(&g).map(|b| b.bytes), Some(4 * plan.len() as u64));
        assert!(g.pipelines().contains(&format!("counts.{short}").as_str()));
        let mut s = scenes::granular_box(300, st);
        s.solver.averaging = false;
        let g = GpuBackend::new(&s.validate().unwrap()).unwrap();
        assert!(counts(&g).is_none(), "{st:?}: counts without averaging");
        assert!(!g.pipelines().iter().any(|p| p.starts_with("counts")));
    }
}

fn read_stats_synchronises() {
    // SortedCells is reproducible run to run, so two backends on one plan
    // count the same contacts.
    let plan = scenes::granular_box(1500, GridStrategy::SortedCells)
        .validate()
        .unwrap();
    let mut g = GpuBackend::new(&plan).unwrap();
    g.step(5).unwrap();
    // The device counters of the five steps, read back here.
    let s = g.read_stats().unwrap();
    assert_eq!(s.steps, 5);
    assert!(s.contacts > 0 && s.pair_tests >= s.contacts, "{s:?}");
    // A read of state synchronises alike, and read_stats after it returns
    // the same counts.
    let mut h = GpuBackend::new(&plan).unwrap();
    h.step(5).unwrap();
    h.read_positions(&mut vec![DVec3::ZERO; plan.len()])
        .unwrap();
    let t = h.read_stats().unwrap();
    assert_eq!((t.pair_tests, t.contacts), (s.pair_tests, s.contacts));
    // The next step's statistics are that step's alone.
    g.step(1).unwrap();
    let one = g.read_stats().unwrap();
    assert_eq!(one.steps, 1);
    // Counters restart at every step call: one step's candidate tests
    // are fewer than the five steps' (a counter carried over would hold
    // at least their total).
    assert_eq!(one.substeps * 5, s.substeps);
    assert!(one.pair_tests < s.pair_tests, "{one:?} vs {s:?}");
}

fn empty_and_single_particle_scenes_run() {
    let mut s = Scene::default();
    s.solver.order = Order::Jacobi;
    let plan = s.validate().unwrap();
    let mut g = GpuBackend::new(&plan).unwrap();
    g.step(3).unwrap();
    g.read_positions(&mut []).unwrap();
    assert_eq!(g.read_stats().unwrap().steps, 3);
    let mut b = SceneBuilder::new();
    b.particle(DVec3::new(0.0, 10.0, 0.0), 0.5, 1.0);
    b.collisions(GridStrategy::SortedCells);
    b.solver().order = Order::Jacobi;
    let plan = b.build().validate().unwrap();
    let (xg, _, _) = run::<GpuBackend>(&plan, 30);
    let (xc, _, _) = run::<CpuBackend>(&plan, 30);
    assert!(max_err(&xg, &xc) < 1e-5, "free fall {xg:?} vs {xc:?}");
    assert!(xg[0].y < 10.0);
}

fn sorted_cells_scan_handles_many_blocks() {
    // 140 000 particles: a table of 2^18 buckets, 512 scan blocks, so the
    // single-workgroup block scan loops (two blocks per invocation). One
    // substep and one iteration keep it cheap on a software adapter.
    let mut base = scenes::granular_box(140_000, GridStrategy::SortedCells);
    base.solver.substeps = Some(1);
    base.solver.iterations = Some(1);
    // Squeeze the lattice so that neighbours overlap from the start.
    for p in &mut base.particles.positions {
        *p *= 0.97;
    }
    let mut seen = Vec::new();
    for st in [GridStrategy::SortedCells, GridStrategy::LinkedCells] {
        let mut s = base.clone();
        s.collisions.strategy = st;
        let plan = s.validate().unwrap();
        let (xg, _, g) = run::<GpuBackend>(&plan, 1);
        let (xc, _, c) = run::<CpuBackend>(&plan, 1);
        let e = max_err(&xg, &xc);
        eprintln!(
            "[scan] {st:?}: N = {} gpu pair tests {} contacts {}; cpu {} {}; max |dx| {e:.3e}",
            plan.len(),
            g.pair_tests,
            g.contacts,
            c.pair_tests,
            c.contacts
        );
        assert!(g.contacts > 100_000);
        assert_eq!(g.contacts, c.contacts, "{st:?}");
        // The CPU's SortedCells counts its candidate-list tests (see
        // strategies_find_the_same_contacts); LinkedCells walks the cells.
        if st == GridStrategy::LinkedCells {
            assert_eq!(g.pair_tests, c.pair_tests, "{st:?}");
        }
        assert!(e <= TOL_GRANULAR, "{st:?}: {e}");
        seen.push((g.pair_tests, g.contacts));
    }
    assert_eq!(seen[0], seen[1]);
}

fn sorted_cells_runs_are_reproducible() {
    // SortedCells settles every bucket into particle-index order after the
    // atomic scatter, so a particle's contact sum has a fixed order and two
    // runs agree bit for bit, even in the demo's dense pile (20 steps: the
    // pile lands on the ball between steps 6 and 10).
    let mut s = jacobi(scenes::demo());
    s.collisions.strategy = GridStrategy::SortedCells;
    let plan = s.validate().unwrap();
    let (a, da, sa) = run::<GpuBackend>(&plan, 20);
    let (b, db, sb) = run::<GpuBackend>(&plan, 20);
    assert!(sa.contacts > 0, "no contacts in 20 steps");
    assert_eq!(a, b);
    assert_eq!(da, db);
    assert_eq!(sa.contacts, sb.contacts);
}

// ---- constraint averaging keeps momentum (docs/MODEL.md §4.3) ----------

/// One Jacobi pass over the pair constraints `pairs` (i, j, L0) evaluated on
/// the host in f64 from the positions `y` the device sees: the §4.3 rule
/// (`new`), the per-particle ω/c_i rule it replaces (`old`), and for each
/// particle the per-component error bound of an f32 evaluation of `new`.
struct HostPass {
    new: Vec<DVec3>,
    old: Vec<DVec3>,
    /// Per particle: Σ over its terms of (c_i + 6)·(|t| + w_i/(w_i + w_j)·(L + r_i + r_j))·ω/D,
    /// per component (times ε it bounds the f32 rounding of `new`, below).
    err: Vec<DVec3>,
    /// Per particle: (c_i + 6)·Σ |t|·ω/D (times ε/w_i summed, it bounds the
    /// momentum the f32 rounding of the antisymmetric terms can leave).
    mom: Vec<DVec3>,
}

/// The contacts of a fresh grid build at `y`: every overlapping pair with
/// w_i + w_j > 0 (all pairs tested, so none is missed; the grids find every
/// overlapping pair at a build), L0 = r_i + r_j.
fn host_contacts(y: &[DVec3], r: &[f64], w: &[f64]) -> Vec<(usize, usize, f64)> {
    let mut pairs = Vec::new();
    for i in 0..y.len() {
        for j in i + 1..y.len() {
            let rest = r[i] + r[j];
            if (y[j] - y[i]).length_squared() < rest * rest && w[i] + w[j] > 0.0 {
                pairs.push((i, j, rest));
            }
        }
    }
    pairs
}

fn host_pass(
    y: &[DVec3],
    w: &[f64],
    pairs: &[(usize, usize, f64)],
    omega: f64,
    averaging: bool,
) -> HostPass {
    let n = y.len();
    // c_i (§4.3) over every particle; the old rule counted only at free ones.
    let mut c = vec![0u32; n];
    let mut c_free = vec![0u32; n];
    for &(i, j, _) in pairs {
        if w[i] + w[j] > 0.0 {
            c[i] += 1;
            c[j] += 1;
            c_free[i] += (w[i] > 0.0) as u32;
            c_free[j] += (w[j] > 0.0) as u32;
        }
    }
    let mut p = HostPass {
        new: vec![DVec3::ZERO; n],
        old: vec![DVec3::ZERO; n],
        err: vec![DVec3::ZERO; n],
        mom: vec![DVec3::ZERO; n],
    };
    let mut old_sum = vec![DVec3::ZERO; n];
    for &(i, j, rest) in pairs {
        if w[i] + w[j] <= 0.0 {
            continue;
        }
        // docs/MODEL.md §3: Δx_a = +w_a/(w_a + w_b)·(L − L0)·n.
        let delta = y[j] - y[i];
        let l = delta.length();
        let nrm = delta / l;
        let k = (l - rest) / (w[i] + w[j]);
        let (ti, tj) = (nrm * (w[i] * k), nrm * (-(w[j] * k)));
        // §4.3: s_ab = ω / max(c_a, c_b, 1), shared by both sides.
        let div = if averaging {
            c[i].max(c[j]).max(1) as f64
        } else {
            1.0
        };
        let s = omega / div;
        p.new[i] += ti * s;
        p.new[j] += tj * s;
        old_sum[i] += ti;
        old_sum[j] += tj;
        for (a, t, wo) in [(i, ti, w[j]), (j, tj, w[i])] {
            let wa = w[a];
            let kk = (c[a] + 6) as f64 * s;
            p.mom[a] += t.abs() * kk;
            if wa > 0.0 {
                p.err[a] += (t.abs() + DVec3::splat(wa / (wa + wo) * (l + rest))) * kk;
            }
        }
    }
    for i in 0..n {
        let scale = if averaging && c_free[i] > 1 {
            omega / c_free[i] as f64
        } else {
            omega
        };
        p.old[i] = old_sum[i] * scale;
    }
    p
}

/// Σ_i v_i / w_i over free particles (a momentum when v is a displacement).
fn mass_sum(v: &[DVec3], w: &[f64]) -> DVec3 {
    v.iter()
        .zip(w)
        .filter(|(_, w)| **w > 0.0)
        .map(|(v, w)| *v / *w)
        .sum()
}

/// Runs `scene` (no gravity, δ = 1, 1 substep × 1 iteration, either
/// contacts or Jacobi bars, not both: every step is one integration, a
/// fresh grid and one pass) for `steps` steps on the GPU and checks each
/// pass against [`host_pass`]:
/// - every particle's correction equals the §4.3 rule within the f32
///   rounding bound ε·err_i + ε·|d'_i| (the device evaluates the same
///   formulas in f32 from the same f32 positions: each term has a few
///   roundings relative to |t| plus the rounding of L − (r_i + r_j), relative
///   to L + r_i + r_j; the gather's recursive sum adds c_i·ε·Σ|t|; writing
///   d' = d + Δ rounds by ε·|d'|);
/// - with `momentum`, the pass's momentum Σ Δ_i/w_i and the move of the
///   centre of mass are zero within ε·Σ (mom_i + |d'_i|)/w_i (the two sides
///   of a pair are bit-exact mirrors up to the products by w and the
///   division by D, so only those roundings and the sum's remain) and,
///   for the centre of mass, + ε·Σ |x'_i|/w_i (the rounding of x' = y + Δ);
/// - returns the largest ratio |P_old| / bound of the per-particle ω/c_i rule
///   on the same positions, and the number of particles whose old-rule
///   correction falls outside the bound (the degraded case).
fn check_passes(name: &str, scene: &Scene, steps: u32, momentum: bool) -> (f64, usize) {
    let eps = f32::EPSILON as f64;
    let plan = scene.validate().unwrap();
    let st = particula_core::state::State::<f32>::new(&plan);
    let n = plan.len();
    let r: Vec<f64> = (0..n).map(|i| st.radius.get(i) as f64).collect();
    let w: Vec<f64> = (0..n).map(|i| st.inv_mass.get(i) as f64).collect();
    let omega = scene.solver.omega as f32 as f64;
    let averaging = scene.solver.averaging;
    assert!(scene.bars.is_empty() || !scene.collisions.enabled);
    let bars: Vec<(usize, usize, f64)> = scene
        .bars
        .iter()
        .zip(plan.bar_rest())
        .map(|(b, &l0)| (b.a as usize, b.b as usize, l0 as f32 as f64))
        .collect();
    let mut g = GpuBackend::new(&plan).unwrap();
    let mut x = vec![DVec3::ZERO; n];
    let mut d = vec![DVec3::ZERO; n];
    let mut x1 = vec![DVec3::ZERO; n];
    let mut d1 = vec![DVec3::ZERO; n];
    let (mut worst_old, mut old_outside) = (0.0f64, 0usize);
    for step in 0..steps {
        g.read_positions(&mut x).unwrap();
        g.read_displacements(&mut d).unwrap();
        // The integrated positions of the pass, as the device forms them:
        // d·1 + 0 is exact, x + d one f32 addition (pinned: unchanged).
        let y: Vec<DVec3> = (0..n)
            .map(|i| {
                if w[i] > 0.0 {
                    let s = x[i].as_vec3() + d[i].as_vec3();
                    s.as_dvec3()
                } else {
                    x[i]
                }
            })
            .collect();
        let pairs = if scene.collisions.enabled {
            host_contacts(&y, &r, &w)
        } else {
            bars.clone()
        };
        let h = host_pass(&y, &w, &pairs, omega, averaging);
        g.step(1).unwrap();
        g.read_positions(&mut x1).unwrap();
        g.read_displacements(&mut d1).unwrap();
        let corr: Vec<DVec3> = (0..n).map(|i| d1[i] - d[i]).collect();
        let mut worst = 0.0f64;
        for i in 0..n {
            let b = h.err[i] * eps + d1[i].abs() * eps;
            let e = (corr[i] - h.new[i]).abs();
            assert!(
                e.cmple(b).all(),
                "{name}, pass {step}: particle {i} correction {:?} differs from the §4.3 rule {:?} by {e:?} > {b:?}",
                corr[i],
                h.new[i]
            );
            worst = worst.max((e / b.max(DVec3::splat(1e-300))).max_element());
            if !(corr[i] - h.old[i]).abs().cmple(b).all() {
                old_outside += 1;
            }
        }
        let total: f64 = h.new.iter().map(|v| v.abs().element_sum()).sum();
        eprintln!(
            "[averaging] {name}, pass {step}: Σ|Δ| = {total:.3e} m, per-particle error / bound ≤ {worst:.2}"
        );
        if momentum {
            let bound: DVec3 = (0..n)
                .filter(|&i| w[i] > 0.0)
                .map(|i| (h.mom[i] + d1[i].abs()) * (eps / w[i]))
                .sum();
            let p = mass_sum(&corr, &w);
            let p_old = mass_sum(&h.old, &w);
            let com = mass_sum(&(0..n).map(|i| x1[i] - y[i]).collect::<Vec<_>>(), &w);
            let com_bound = bound
                + (0..n)
                    .filter(|&i| w[i] > 0.0)
                    .map(|i| x1[i].abs() * (eps / w[i]))
                    .sum::<DVec3>();
            // Per component; a zero bound (a component no term has) is
            // exceeded by any non-zero momentum.
            let ratio_old = (0..3)
                .map(|k| match (p_old[k].abs(), bound[k]) {
                    (0.0, _) => 0.0,
                    (_, 0.0) => f64::INFINITY,
                    (a, b) => a / b,
                })
                .fold(0.0, f64::max);
            eprintln!(
                "[averaging] {name}, pass {step}: |momentum| {:.3e} (bound {:.3e}); \
                 mass-weighted centre move {:.3e} (bound {:.3e}); \
                 old ω/c_i rule {:.3e} = {ratio_old:.3e} × bound",
                p.abs().max_element(),
                bound.max_element(),
                com.abs().max_element(),
                com_bound.max_element(),
                p_old.abs().max_element()
            );
            assert!(
                p.abs().cmple(bound).all(),
                "{name}, pass {step}: momentum {p:?} exceeds the rounding bound {bound:?}"
            );
            assert!(
                com.abs().cmple(com_bound).all(),
                "{name}, pass {step}: centre of mass moved {com:?} > {com_bound:?}"
            );
            worst_old = worst_old.max(ratio_old);
        }
    }
    (worst_old, old_outside)
}

/// No gravity, no damping, one Jacobi substep of `iterations` with
/// `averaging`: a pass's corrections are then the only motion.
fn one_jacobi_substep(b: &mut SceneBuilder, iterations: u32, averaging: bool) {
    b.gravity(DVec3::ZERO);
    b.damping(1.0);
    let s = b.solver();
    s.order = Order::Jacobi;
    s.substeps = Some(1);
    s.iterations = Some(iterations);
    s.averaging = averaging;
}

/// A dense overlapping cluster without gravity or colliders: `count`
/// particles of radius 0.15–0.3 m at random in a 2 m box (volume fraction
/// ≈ 0.9, so most particles overlap several others), undamped, Jacobi.
fn cluster(count: u32, unequal: bool, pinned: bool, averaging: bool, st: GridStrategy) -> Scene {
    let mut b = SceneBuilder::new();
    b.random_fill(DVec3::ZERO, DVec3::splat(2.0), count, (0.15, 0.3), 1.0, 7);
    if unequal {
        // Inverse masses 0.2–5 (a 25:1 mass range), reproducible.
        for i in 0..count {
            let u = ((i as u64 * 2654435761) % 1000) as f64 / 1000.0;
            b.inv_mass(i, 0.2 * 25f64.powf(u));
        }
    }
    if pinned {
        for i in [0, 5, 17] {
            b.pin(i);
        }
    }
    b.collisions(st);
    one_jacobi_substep(&mut b, 1, averaging);
    b.build()
}

fn averaging_keeps_the_momentum_of_a_dense_cluster() {
    for st in GridStrategy::ALL {
        for (unequal, averaging) in [(false, true), (true, true), (true, false)] {
            let name = format!(
                "cluster(150, {st:?}, {} masses, averaging {averaging})",
                if unequal { "unequal" } else { "equal" }
            );
            let s = cluster(150, unequal, false, averaging, st);
            let (old_ratio, old_outside) = check_passes(&name, &s, 4, true);
            if averaging {
                // The degraded case: the per-particle ω/c_i rule on the same
                // positions leaves a momentum far outside the rounding bound
                // and corrections outside the per-particle bound.
                assert!(
                    old_ratio > 10.0,
                    "{name}: the old rule's momentum is only {old_ratio} × the bound"
                );
                assert!(old_outside > 0, "{name}: the old rule fits the bound");
            }
        }
        // Pinned particles count their contacts too (c_i over every
        // particle); momentum is not conserved against a pin, so only the
        // per-particle rule is checked.
        let name = format!("cluster(150, {st:?}, unequal masses, 3 pinned)");
        check_passes(&name, &cluster(150, true, true, true, st), 2, false);
    }
}

fn three_spheres_in_a_line_keep_zero_momentum() {
    // Equal spheres r = 0.5 at x = 0, 0.9, 1.6 (overlaps 0.1 and 0.3): the
    // middle one has two contacts. The ω/c_i rule moves them by −0.05,
    // −0.05, +0.15 (momentum +0.05 kg·m/s per unit mass); §4.3 by −0.025,
    // −0.05, +0.075 (zero).
    for st in GridStrategy::ALL {
        let mut b = SceneBuilder::new();
        for x in [0.0, 0.9, 1.6] {
            b.particle(DVec3::new(x, 0.0, 0.0), 0.5, 1.0);
        }
        b.collisions(st);
        one_jacobi_substep(&mut b, 1, true);
        let (old_ratio, old_outside) =
            check_passes(&format!("three in a line, {st:?}"), &b.build(), 3, true);
        assert!(old_ratio > 10.0 && old_outside > 0, "{st:?}: {old_ratio}");
    }
}

fn multi_cell_finds_contacts_formed_during_the_iterations() {
    // A (pinned) overlaps B by 0.25; C is 0.05 m beyond touching B. The
    // first iteration pushes B 0.25 along x onto C (overlap 0.2), a contact
    // whose bounding boxes did not intersect at the substep's grid build;
    // the second iteration must resolve it in every strategy.
    let eps = f32::EPSILON as f64;
    for averaging in [false, true] {
        let mut finals = Vec::new();
        for st in GridStrategy::ALL {
            for iterations in [1, 2] {
                let mut b = SceneBuilder::new();
                let a = b.particle(DVec3::ZERO, 0.5, 1.0);
                b.particle(DVec3::new(0.75, 0.0, 0.0), 0.5, 1.0);
                b.particle(DVec3::new(1.8, 0.0, 0.0), 0.5, 1.0);
                b.pin(a);
                b.collisions(st);
                one_jacobi_substep(&mut b, iterations, averaging);
                let plan = b.build().validate().unwrap();
                let (x, _, stats) = run::<GpuBackend>(&plan, 1);
                let overlap = 1.0 - (x[2] - x[1]).length();
                // A resolved contact leaves an overlap of a few roundings of
                // coordinates |x| ≤ 2 m: 8·ε·2 m.
                let bound = 8.0 * eps * 2.0;
                eprintln!(
                    "[multi] {st:?}, averaging {averaging}, {iterations} iteration(s): B–C overlap {overlap:.3e} (bound {bound:.1e}), contacts {}",
                    stats.contacts
                );
                if iterations == 1 {
                    // The degraded case: without a second pass the B–C
                    // contact stays (the first pass could not see it).
                    assert!(overlap > 0.1, "{st:?}: {overlap}");
                } else {
                    assert!(
                        overlap < bound,
                        "{st:?}, averaging {averaging}: B–C left overlapping by {overlap}"
                    );
                    finals.push((st, x, stats.contacts));
                }
            }
        }
        for (st, x, c) in &finals[1..] {
            assert_eq!(
                *c, finals[0].2,
                "{st:?}: contacts differ from {:?}",
                finals[0].0
            );
            assert!(
                max_err(x, &finals[0].1) <= 8.0 * eps * 2.0,
                "{st:?}: positions differ from {:?}",
                finals[0].0
            );
        }
    }
}

fn averaging_keeps_the_momentum_of_jacobi_bars() {
    // A free 8 × 8 cloth (no pins, no gravity) with jittered positions, so
    // every bar is stretched or compressed; unequal masses. Interior
    // particles have more bars than border ones, so the per-particle ω/c_i
    // rule breaks the pairs' balance and §4.3's shared divisor keeps it.
    let mut b = SceneBuilder::new();
    let side = 8u32;
    b.cloth(
        DVec3::ZERO,
        DVec3::X * 0.1,
        DVec3::Z * 0.1,
        side,
        side,
        0.02,
        1.0,
        true,
    );
    for i in 0..side * side {
        let u = ((i as u64 * 2654435761) % 1000) as f64 / 1000.0;
        b.inv_mass(i, 0.2 * 25f64.powf(u));
    }
    one_jacobi_substep(&mut b, 1, true);
    let mut scene = b.build();
    // Rest lengths of the regular lattice, then positions jittered by up
    // to ±0.015 m per component (bars of 0.1 and 0.14 m: strains ~20 %).
    let x0 = scene.particles.positions.clone();
    for bar in &mut scene.bars {
        bar.length = Some(x0[bar.a as usize].distance(x0[bar.b as usize]));
    }
    for (i, p) in scene.particles.positions.iter_mut().enumerate() {
        let u = ((i as u64 * 40503) % 997) as f64 / 997.0;
        *p += DVec3::new(
            (u * 7.0).fract() - 0.5,
            (u * 13.0).fract() - 0.5,
            (u * 29.0).fract() - 0.5,
        ) * 0.03;
    }
    assert!(scene.anchors.is_empty() && !scene.bars.is_empty());
    let (old_ratio, old_outside) = check_passes("free cloth(8), Jacobi bars", &scene, 3, true);
    assert!(
        old_ratio > 10.0 && old_outside > 0,
        "{old_ratio} {old_outside}"
    );
}

fn write_state_resumes_a_run_and_rejects_bad_input() {
    // Contacts (SortedCells, a Jacobi gather in particle order) and a box.
    let mut s = scenes::granular_box(200, GridStrategy::SortedCells);
    s.solver.order = Order::Jacobi;
    let plan = s.validate().unwrap();
    let (xs, ds, _) = run::<GpuBackend>(&plan, 20);
    let (x, d, _) = run::<GpuBackend>(&plan, 10);
    let mut g = GpuBackend::new(&plan).unwrap();
    // Bad input: an error naming the particle, nothing written.
    let mut bad = x.clone();
    bad[3].x = f64::NAN;
    let e = g.write_state(&bad, &d).unwrap_err().to_string();
    assert!(e.contains("particle 3") && e.contains("position"), "{e}");
    assert!(g.write_state(&x[1..], &d).is_err());
    let mut x0 = vec![DVec3::ZERO; plan.len()];
    g.read_positions(&mut x0).unwrap();
    let initial: Vec<DVec3> = plan
        .scene()
        .particles
        .positions
        .iter()
        .map(|p| p.as_vec3().as_dvec3())
        .collect();
    assert_eq!(x0, initial, "the refused writes changed nothing");
    // Written state reads back exactly (it came from f32) ...
    g.write_state(&x, &d).unwrap();
    g.set_time(10.0 * plan.scene().solver.dt).unwrap();
    let (mut xr, mut dr) = (vec![DVec3::ZERO; plan.len()], vec![DVec3::ZERO; plan.len()]);
    g.read_positions(&mut xr).unwrap();
    g.read_displacements(&mut dr).unwrap();
    assert_eq!((&xr, &dr), (&x, &d));
    // ... and continues as the straight run: every sum on the device is in
    // a fixed order, so 10 + 10 steps equal 20 bit for bit.
    g.step(10).unwrap();
    g.read_positions(&mut xr).unwrap();
    g.read_displacements(&mut dr).unwrap();
    assert_eq!(max_err(&xr, &xs), 0.0);
    assert_eq!(max_err(&dr, &ds), 0.0);
    assert!((g.time() - 20.0 * plan.scene().solver.dt).abs() < 1e-12);
}
