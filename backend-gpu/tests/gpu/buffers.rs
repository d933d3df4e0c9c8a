//! The device buffers and pipelines of a plan (`src/buffers.rs`,
//! `src/stages/mod.rs`): what a plan allocates, the device's limits, and
//! what the backend refuses before touching the device.

use particula_core::glam::DVec3;
use particula_core::{scenes, Backend, BackendError, GridStrategy, Order, Precision, Stage};
use particula_gpu::{GpuBackend, GpuOptions};

pub(crate) fn f64_and_gauss_seidel_are_unsupported() {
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
        ..Default::default()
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

/// This module's device tests, for the harness in `main.rs`.
pub(crate) const TESTS: &[(&str, fn())] = &[
    (
        "oversize_scene_is_a_limit_error",
        oversize_scene_is_a_limit_error,
    ),
    (
        "pipelines_and_buffers_follow_the_plan",
        pipelines_and_buffers_follow_the_plan,
    ),
];
