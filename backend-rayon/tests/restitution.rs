//! The restitution of contacts as an order-free gather (docs/MODEL.md §3.3,
//! (E12d)) on the CPU backends: rayon gives the serial backend's bits at
//! 1, 2 and 8 threads (core's one function over any cut of the slots), and
//! the gather keeps momentum in a dense cluster where particles have many
//! contacts at once.

mod common;
use common::*;
use particula_core::glam::DVec3;
use particula_core::{measure, scenes, GridStrategy, Material, Order, SceneBuilder, Stage};
use particula_cpu::CpuBackend;
use particula_rayon::RayonBackend;

fn in_pool<T: Send>(threads: usize, f: impl FnOnce() -> T + Send) -> T {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap()
        .install(f)
}

/// 2 000 grains (four contact chunks of 512 slots) settling with e = 0.5,
/// with and without friction, every grid, Jacobi and coloured: the same
/// bits as serial at 1, 2 and 8 threads.
#[test]
fn rayon_restitution_matches_serial_at_1_2_and_8_threads() {
    for grid in [GridStrategy::SortedCells, GridStrategy::LinkedCells, GridStrategy::MultiCell] {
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

/// A dense cluster of unequal masses (1, 2, 3) with random velocities, no
/// gravity (threshold 0: every approach bounces) and no colliders, Jacobi
/// with e = 0.8: each pair's two sides of (E12d) cancel bit for bit, so the
/// momentum changes only by the rounding of the sums and of x, d (f32):
/// |ΔP| ≤ 1e-5·Σ m|v| as for Jacobi friction. The cluster does bounce: it
/// ends with more kinetic energy than the inelastic run.
#[test]
fn jacobi_restitution_keeps_momentum() {
    let mut b = SceneBuilder::new();
    let mut k = 0u32;
    for i in 0..6 {
        for j in 0..6 {
            for l in 0..6 {
                let x = DVec3::new(i as f64, j as f64, l as f64) * 1.05;
                let p = b.particle(x, 0.5, 1.0 / (1.0 + (k % 3) as f64));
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
    b.material(Material {
        restitution: 0.8,
        ..Material::default()
    });
    b.solver().order = Order::Jacobi;
    b.solver().averaging = true;
    let s = b.build();
    let p = plan(&s);
    let (x0, d0, _) = run::<CpuBackend>(&p, 0);
    let (x1, d1, _) = run::<CpuBackend>(&p, 30);
    let m0 = measure(&p, &x0, &d0).unwrap();
    let m1 = measure(&p, &x1, &d1).unwrap();
    let scale: f64 = (0..s.len())
        .map(|i| s.particles.velocities[i].length() / s.particles.inv_mass.get(i))
        .sum();
    let dp = (m1.momentum - m0.momentum).length();
    assert!(dp <= 1e-5 * scale, "|ΔP| = {dp:e}, bound {:e}", 1e-5 * scale);
    let mut dull = s.clone();
    dull.material = Material::default();
    let pd = plan(&dull);
    let (xd, dd, _) = run::<CpuBackend>(&pd, 30);
    let md = measure(&pd, &xd, &dd).unwrap();
    assert!(
        m1.kinetic > md.kinetic,
        "kinetic energy with e = 0.8 {} J, inelastic {} J",
        m1.kinetic,
        md.kinetic
    );
}
