//! The restitution of contacts as an order-free gather (docs/MODEL.md §3.3,
//! (E12d)) on the CPU backends: rayon gives the serial backend's bits at
//! 1, 2 and 8 threads (core's one function over any cut of the slots).
//! (Its momentum: `tests/material.rs`.)

mod common;
use common::*;
use particula_core::{scenes, GridStrategy, Material, Order, Stage};
use particula_cpu::CpuBackend;
use particula_rayon::RayonBackend;

/// 2 000 grains (four contact chunks of 512 slots) settling with e = 0.5,
/// with and without friction, every grid, Jacobi and coloured: the same
/// bits as serial at 1, 2 and 8 threads.
#[test]
fn rayon_restitution_matches_serial_at_1_2_and_8_threads() {
    for grid in [
        GridStrategy::SortedCells,
        GridStrategy::LinkedCells,
        GridStrategy::MultiCell,
    ] {
        for (order, mu) in [(Order::Jacobi, 0.0), (Order::Coloured, 0.4)] {
            let mut s = scenes::granular_box(2000, grid);
            s.solver.order = order;
            s.material = Material {
                restitution: 0.5,
                ..Material::default().with_friction(mu)
            };
            let p = plan(&s);
            assert!(p.stages().has(Stage::Restitution));
            let (xs, ds, _) = run::<CpuBackend>(&p, 15);
            for t in [1, 2, 8] {
                let (x, d, _) = in_pool(t, || run::<RayonBackend>(&p, 15));
                assert!(
                    same_bits(&xs, &x) && same_bits(&ds, &d),
                    "{grid} {order} μ {mu}, {t} threads: {:e} m from serial",
                    max_diff(&xs, &x)
                );
            }
        }
    }
}
