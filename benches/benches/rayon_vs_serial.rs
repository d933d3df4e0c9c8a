//! Serial against rayon, Jacobi, same settings: the granular box
//! at N = 10⁴, 10⁵, 10⁶ and the 256 × 256 cloth, side by side.
//!
//! First prints a table (N, ms/step serial, ms/step rayon, ratio) timed
//! directly (best of `PARTICULA_BENCH_REPS`, default 3), then runs the same
//! cases under criterion with small sample counts. `PARTICULA_BENCH_MAX_N`
//! limits N (default 10⁶; e.g. `PARTICULA_BENCH_MAX_N=100000`), and
//! `PARTICULA_BENCH_TABLE=0` skips the table.
//!
//! ```text
//! PARTICULA_BENCH_MAX_N=100000 cargo bench -p particula-benches --bench rayon_vs_serial
//! ```

use criterion::{BenchmarkId, Criterion, SamplingMode, Throughput};
use particula_benches::rayon_vs_serial::{cases, format_table, max_n, reps, table};
use particula_core::Backend;
use particula_cpu::CpuBackend;
use particula_rayon::RayonBackend;
use std::time::Duration;

fn bench_backend<B: Backend>(
    c: &mut criterion::BenchmarkGroup<'_, criterion::measurement::WallTime>,
    label: &str,
    case: &particula_benches::rayon_vs_serial::Case,
) {
    // One persistent simulation per backend: every iteration is one more
    // step of the same run (the pile settles as the bench goes on, the same
    // way for both backends).
    let mut sim = B::new(&case.plan).expect("backend");
    sim.step(1).expect("step");
    c.bench_function(BenchmarkId::new(label, case.n), |b| {
        b.iter(|| sim.step(1).expect("step"))
    });
}

fn main() {
    let cases = cases(max_n());
    if std::env::var("PARTICULA_BENCH_TABLE").map_or(true, |v| v != "0") {
        println!("{}", format_table(&table(&cases, reps())));
    }
    let mut c = Criterion::default()
        .sample_size(10)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(3))
        .configure_from_args();
    for case in &cases {
        let mut g = c.benchmark_group(format!("rayon_vs_serial/{}", case.name));
        g.sample_size(10);
        g.sampling_mode(SamplingMode::Flat);
        g.throughput(Throughput::Elements(case.n as u64));
        bench_backend::<CpuBackend>(&mut g, "serial", case);
        bench_backend::<RayonBackend>(&mut g, "rayon", case);
        g.finish();
    }
    c.final_summary();
}
