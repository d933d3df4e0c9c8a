mod common;
use common::*;
use particula_core::{scenes, GridStrategy, Order, Precision};
use particula_cpu::CpuBackend;
use particula_rayon::RayonBackend;

#[test]
fn explore() {
    for strat in GridStrategy::ALL {
        for prec in [Precision::F32, Precision::F64] {
            let mut s = scenes::granular_box(3000, strat);
            s.solver.precision = prec;
            let p = plan(&s);
            for steps in [1, 10, 60] {
                let (xa, _, sa) = run::<CpuBackend>(&p, steps);
                let (xb, _, sb) = run::<RayonBackend>(&p, steps);
                println!("{strat:?} {prec:?} {steps}: max diff {:e} bits {} tests {} {} contacts {} {}", max_diff(&xa, &xb), same_bits(&xa, &xb), sa.pair_tests, sb.pair_tests, sa.contacts, sb.contacts);
            }
        }
    }
}
