//! The grid (`src/stages/grid.rs`, docs/MODEL.md §5): the three strategies
//! find the same contacts as the serial reference, the sorted-cells scan
//! over many blocks, reproducible runs, contacts that form during the
//! iterations, a cloth with collisions in every strategy, and SortedCells'
//! choice of a dense or hashed cell-key layout.

use crate::passes::one_jacobi_substep;
use crate::{agree, jacobi, TOL_CHAIN, TOL_GRANULAR};
use particula_core::cells::{Layout, DENSE_CELLS_PER_PARTICLE};
use particula_core::glam::DVec3;
use particula_core::grid::table_size;
use particula_core::{scenes, Backend, GridStrategy, Order, SceneBuilder};
use particula_cpu::CpuBackend;
use particula_gpu::{GpuBackend, GpuOptions};
use particula_testkit::{max_diff, read, run};

fn agrees_with_cpu_on_collision_cloth_every_strategy() {
    // The cloth with particle–particle collisions on: bars, pins and a grid.
    for st in GridStrategy::ALL {
        let mut s = scenes::cloth(12);
        s.collisions.enabled = true;
        s.collisions.strategy = st;
        agree(&format!("cloth(12) + collisions, {st:?}"), &s, TOL_CHAIN);
    }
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

fn sorted_cells_scan_handles_many_blocks() {
    // 140 000 particles: hashed, a table of 2^18 buckets, 512 scan blocks;
    // dense (the compact box's own choice), one key per cell of the box,
    // over 256 blocks (asserted below); either way the single-workgroup
    // block scan loops (two blocks or more per invocation). One substep and
    // one iteration keep it cheap on a software adapter.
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
        let e = max_diff(&xg, &xc);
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
        if st == GridStrategy::SortedCells {
            // Both layouts over many blocks: the same bits.
            let mut dense = GpuBackend::new(&plan).unwrap();
            dense.step(1).unwrap();
            match dense.read_cell_layout().unwrap() {
                Some(Layout::Dense { dims, .. }) => {
                    let blocks = ((dims.x * dims.y * dims.z) as u32).div_ceil(512);
                    eprintln!("[scan] dense box {dims}: {blocks} scan blocks");
                    assert!(
                        blocks > 256,
                        "{blocks} blocks: the block scan would not loop"
                    );
                }
                other => panic!("the compact box must be dense, got {other:?}"),
            }
            let mut hashed = GpuBackend::with_options(
                &plan,
                &GpuOptions {
                    hashed_cells: true,
                    ..Default::default()
                },
            )
            .unwrap();
            hashed.step(1).unwrap();
            let (xh, _, h) = read(&mut hashed);
            assert!(matches!(
                hashed.read_cell_layout().unwrap(),
                Some(Layout::Hashed { .. })
            ));
            assert_eq!((h.pair_tests, h.contacts), (g.pair_tests, g.contacts));
            assert_eq!(xh, xg, "the hashed layout changed the bits");
        }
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
                max_diff(x, &finals[0].1) <= 8.0 * eps * 2.0,
                "{st:?}: positions differ from {:?}",
                finals[0].0
            );
        }
    }
}

/// Overlapping unordered pairs of `plan`'s initial positions by the cell
/// row of the second particle relative to the first one's, index
/// (dz + 1)·3 + dy + 1 (cells as the device computes them, f32
/// floor(x·(1/cell))): what a dense walk that skipped that row of three
/// cells would miss (the contact statistic counts each pair once, from its
/// lower index, so a pair is missed when the lower index skips the row).
fn contacts_by_row(plan: &particula_core::Plan) -> [u64; 9] {
    let p = &plan.scene().particles;
    let inv = 1.0 / plan.cell_size().unwrap() as f32;
    let cell = |x: DVec3| (x.as_vec3() * inv).floor().as_ivec3();
    let mut rows = [0u64; 9];
    let n = p.positions.len();
    for i in 0..n {
        for j in i + 1..n {
            let rest = p.radius.get(i) + p.radius.get(j);
            if p.positions[i].distance_squared(p.positions[j]) < rest * rest {
                let o = cell(p.positions[j]) - cell(p.positions[i]);
                assert!(o.abs().max_element() <= 1, "cells are at least a diameter");
                rows[((o.z + 1) * 3 + o.y + 1) as usize] += 1;
            }
        }
    }
    rows
}

fn sorted_cells_choose_dense_or_hashed_keys() {
    // A compact pile of 600 overlapping spheres (1000 cells of 0.6 m, ≤
    // 4·N + 64: dense keys), then the same pile with one more particle
    // 10^6 m away along x (over 10^6 cells: hashed keys). One substep and
    // one Jacobi iteration without gravity or damping, so contacts are found
    // on the initial positions: the contact count is exact (the overlapping
    // pairs) and must equal the CPU's; positions agree within the granular
    // tolerance. Forcing the hashed layout on the same plan must give the
    // same bits: both layouts walk the cells in the same order.
    for far in [false, true] {
        let mut b = SceneBuilder::new();
        b.random_fill(DVec3::ZERO, DVec3::splat(6.0), 600, (0.15, 0.3), 1.0, 42);
        if far {
            b.particle(DVec3::new(1.0e6, 0.0, 0.0), 0.2, 1.0);
        }
        b.collisions(GridStrategy::SortedCells);
        one_jacobi_substep(&mut b, 1, true);
        let plan = b.build().validate().unwrap();
        let n = plan.len() as u64;
        let step = |options: &GpuOptions| {
            let mut g = GpuBackend::with_options(&plan, options).unwrap();
            g.step(1).unwrap();
            let (x, d, stats) = read(&mut g);
            (x, d, stats, g.read_cell_layout().unwrap())
        };
        let (xg, dg, sg, layout) = step(&GpuOptions::default());
        let (xc, _, sc) = run::<CpuBackend>(&plan, 1);
        let rows = contacts_by_row(&plan);
        let pairs: u64 = rows.iter().sum();
        eprintln!(
            "[layout] far {far}: {layout:?}; gpu contacts {} pair tests {}, cpu contacts {}, overlapping pairs {pairs} by row {rows:?}",
            sg.contacts, sg.pair_tests, sc.contacts
        );
        match layout {
            Some(Layout::Dense { dims, .. }) if !far => {
                let cells = (dims.x * dims.y * dims.z) as u64;
                assert!(cells <= DENSE_CELLS_PER_PARTICLE * n + 64, "{dims}");
            }
            Some(Layout::Hashed { mask }) if far => {
                assert_eq!(mask as usize + 1, table_size(plan.len()));
            }
            other => panic!("far {far}: unexpected layout {other:?}"),
        }
        assert_eq!(sg.contacts, sc.contacts, "far {far}: contacts differ");
        assert_eq!(sg.contacts, pairs, "far {far}: not every overlapping pair");
        // The degraded twins: a walk dropping any one of the 9 rows (e.g.
        // only dy = 0) would miss that row's pairs, all present here.
        for (r, &missed) in rows.iter().enumerate() {
            assert!(
                missed > 0,
                "row {r} holds no contact: the check would not bite"
            );
        }
        let e = max_diff(&xg, &xc);
        assert!(e <= TOL_GRANULAR, "far {far}: max |dx| {e}");
        let hashed = step(&GpuOptions {
            hashed_cells: true,
            ..Default::default()
        });
        assert!(
            matches!(hashed.3, Some(Layout::Hashed { .. })),
            "{:?}",
            hashed.3
        );
        assert_eq!(hashed.0, xg, "far {far}: positions depend on the layout");
        assert_eq!(
            hashed.1, dg,
            "far {far}: displacements depend on the layout"
        );
        assert_eq!(
            (hashed.2.contacts, hashed.2.pair_tests),
            (sg.contacts, sg.pair_tests)
        );
    }
}

/// This module's device tests, for the harness in `main.rs`.
pub(crate) const TESTS: &[(&str, fn())] = &[
    (
        "agrees_with_cpu_on_collision_cloth_every_strategy",
        agrees_with_cpu_on_collision_cloth_every_strategy,
    ),
    (
        "strategies_find_the_same_contacts",
        strategies_find_the_same_contacts,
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
        "multi_cell_finds_contacts_formed_during_the_iterations",
        multi_cell_finds_contacts_formed_during_the_iterations,
    ),
    (
        "sorted_cells_choose_dense_or_hashed_keys",
        sorted_cells_choose_dense_or_hashed_keys,
    ),
];
