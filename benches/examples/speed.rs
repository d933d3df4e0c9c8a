//! Serial vs rayon ms/step on the granular box and the cloth, with the
//! rayon per-stage times: `cargo run --release -p particula-benches
//! --example speed -- 10000 100000`.

use particula_core::{scenes, Backend, GridStrategy, Order, Plan, Stage};
use particula_cpu::CpuBackend;
use particula_rayon::RayonBackend;
use std::time::Instant;

fn ms_per_step<B: Backend>(plan: &Plan, steps: u32) -> (f64, B) {
    let mut b = B::new(plan).unwrap();
    // WARM=k: k warm-up steps (a settled, contact-heavy pile), default 1.
    let warm = std::env::var("WARM")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(1);
    b.step(warm).unwrap();
    let t = Instant::now();
    b.step(steps).unwrap();
    (t.elapsed().as_secs_f64() * 1e3 / steps as f64, b)
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    // `only serial N...` / `only rayon N...`: one backend (for perf stat).
    if args.first().map(String::as_str) == Some("only") {
        let which = args[1].clone();
        for a in &args[2..] {
            let plan = if a == "cloth" {
                let mut c = scenes::cloth(256);
                c.solver.order = Order::Jacobi;
                c.validate().unwrap()
            } else {
                scenes::granular_box(a.parse().unwrap(), GridStrategy::SortedCells)
                    .validate()
                    .unwrap()
            };
            let steps = (2_000_000 / plan.len().max(1)).clamp(2, 50) as u32;
            let ms = if which == "serial" {
                ms_per_step::<CpuBackend>(&plan, steps).0
            } else {
                ms_per_step::<RayonBackend>(&plan, steps).0
            };
            println!("{which} {a}: {ms:.2} ms/step");
        }
        return;
    }
    let ns: Vec<u32> = args.iter().map(|a| a.parse().unwrap()).collect();
    println!("threads {}", rayon::current_num_threads());
    let mut cases: Vec<(String, Plan)> = ns
        .iter()
        .map(|&n| {
            (
                format!("granular {n}"),
                scenes::granular_box(n, GridStrategy::SortedCells)
                    .validate()
                    .unwrap(),
            )
        })
        .collect();
    let mut c = scenes::cloth(256);
    c.solver.order = Order::Jacobi;
    cases.push(("cloth 256".into(), c.validate().unwrap()));
    for (name, plan) in cases {
        let steps = (2_000_000 / plan.len().max(1)).clamp(2, 50) as u32;
        // Interleaved repeats, best of each: the machine is shared.
        let reps: usize = std::env::var("REPS")
            .ok()
            .and_then(|v| v.parse().ok())
            .unwrap_or(3);
        let (mut s, mut cpu) = ms_per_step::<CpuBackend>(&plan, steps);
        let (mut r, mut ray) = ms_per_step::<RayonBackend>(&plan, steps);
        for _ in 1..reps {
            let (s2, c2) = ms_per_step::<CpuBackend>(&plan, steps);
            if s2 < s {
                (s, cpu) = (s2, c2);
            }
            let (r2, b2) = ms_per_step::<RayonBackend>(&plan, steps);
            if r2 < r {
                (r, ray) = (r2, b2);
            }
        }
        println!(
            "{name:>16}: serial {s:8.2} ms  rayon {r:8.2} ms  ratio {:.2}",
            s / r
        );
        for st in Stage::ALL {
            let (a, b) = (
                cpu.read_stats().unwrap().time(st),
                ray.read_stats().unwrap().time(st),
            );
            if cpu.read_stats().unwrap().ran(st) {
                println!(
                    "    {:>10} serial {:8.2} rayon {:8.2} ms/step",
                    st.name(),
                    a.as_secs_f64() * 1e3 / steps as f64,
                    b.as_secs_f64() * 1e3 / steps as f64
                );
            }
        }
    }
}
