//! Both kernels of the Jacobi contact pass on `SortedCells` — the lanes
//! (docs/MODEL.md §5.4, `Kernel::Lanes`, the default) and the candidate
//! list (§5.3, `Kernel::List`, opt-in) — on the rayon backend against the
//! serial one: the same bits at 1, 2 and 8 threads, with and without
//! averaging, uniform and per-particle attributes. Its own test binary
//! with one test, because the kernel is chosen by `PARTICULA_KERNEL` when
//! the backends build their buffers: the one test sets it for each kernel
//! in turn, so no other test can see it change.

mod common;
use common::*;
use particula_core::glam::DVec3;
use particula_core::{scenes, GridStrategy, Scene, SceneBuilder};
use particula_cpu::CpuBackend;
use particula_rayon::RayonBackend;

fn select(name: &str, kernel: particula_core::contact::Kernel) {
    std::env::set_var("PARTICULA_KERNEL", name);
    assert_eq!(particula_core::contact::Kernel::from_env(), kernel);
}

/// A random cloud of spheres of several radii and masses, with gravity,
/// overlapping at the start (per-particle radii).
fn mixed_pile(n: u32) -> Scene {
    let mut b = SceneBuilder::new();
    b.random_fill(
        DVec3::ZERO,
        DVec3::new(6.0, 12.0, 6.0),
        n,
        (0.2, 0.35),
        1.0,
        3,
    );
    b.collisions(GridStrategy::SortedCells);
    let mut s = b.build();
    s.solver.order = particula_core::Order::Jacobi;
    s
}

fn serial_equals_rayon(name: &str, s: &Scene, steps: u32) {
    let p = plan(s);
    let (xs, ds, ss) = run::<CpuBackend>(&p, steps);
    assert!(ss.contacts > 0, "{name}: the scene must have contacts");
    for t in [1, 2, 8] {
        let (x, d, st) = in_pool(t, || run::<RayonBackend>(&p, steps));
        assert!(
            same_bits(&xs, &x) && same_bits(&ds, &d),
            "{name}: {t} threads differ from serial by {:e}",
            max_diff(&xs, &x)
        );
        assert_eq!((ss.pair_tests, ss.contacts), (st.pair_tests, st.contacts));
    }
}

#[test]
fn both_kernels_serial_and_rayon_are_bit_identical_at_1_2_and_8_threads() {
    use particula_core::contact::Kernel;
    for (name, kernel) in [("lanes", Kernel::Lanes), ("list", Kernel::List)] {
        select(name, kernel);
        for averaging in [true, false] {
            let mut s = scenes::granular_box(6_000, GridStrategy::SortedCells);
            s.solver.averaging = averaging;
            serial_equals_rayon(
                &format!("{name}: granular box, averaging {averaging}"),
                &s,
                20,
            );
        }
        serial_equals_rayon(&format!("{name}: mixed pile"), &mixed_pile(3_000), 30);
    }
}
