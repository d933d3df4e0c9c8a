//! Compares the two bar methods on a cloth: Jacobi gather over the CSR
//! adjacency (one dispatch per iteration) against coloured batches (one
//! dispatch per colour per iteration), alternating runs to average out
//! machine noise: `cargo run --release -p particula-gpu --example bar_methods [side] [steps] [rounds]`.

use particula_core::{scenes, Backend, Order};
use particula_gpu::GpuBackend;
use std::time::Instant;

fn main() {
    let arg = |k: usize, d: u32| {
        std::env::args()
            .nth(k)
            .and_then(|a| a.parse().ok())
            .unwrap_or(d)
    };
    let (side, steps, rounds) = (arg(1, 100), arg(2, 5), arg(3, 4));
    match particula_gpu::adapter() {
        Ok(a) => println!("adapter: {a}"),
        Err(e) => return println!("no adapter: {e}"),
    }
    let mut backends: Vec<(Order, GpuBackend)> = [Order::Jacobi, Order::Coloured]
        .into_iter()
        .map(|o| {
            let mut s = scenes::cloth(side);
            s.solver.order = o;
            let plan = s.validate().expect("valid scene");
            let mut g = GpuBackend::new(&plan).expect("backend");
            g.step(1).expect("step");
            g.wait().expect("wait");
            (o, g)
        })
        .collect();
    let bars = scenes::cloth(side).bars.len();
    let mut best = [f64::INFINITY; 2];
    for _ in 0..rounds {
        for (k, (_, g)) in backends.iter_mut().enumerate() {
            let t = Instant::now();
            g.step(steps).expect("step");
            g.wait().expect("wait");
            best[k] = best[k].min(t.elapsed().as_secs_f64() / steps as f64);
        }
    }
    for (k, (o, g)) in backends.iter().enumerate() {
        println!(
            "cloth {side}x{side} ({bars} bars, 16 iterations) {o:?}: best {:.2} ms/step, pipelines {:?}",
            best[k] * 1e3,
            g.pipelines()
        );
    }
}
