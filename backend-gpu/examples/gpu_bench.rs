//! The GPU contact benchmark: the granular box
//! (`particula_core::scenes::granular_box`) at 10⁵, 10⁶ and 10⁷ particles,
//! every grid strategy, k = 1, 2, 4 Jacobi iterations, one table:
//! N, strategy, k, ms/step (device-synchronised), particle-steps per second,
//! candidate pair tests per second (each unordered pair once), the largest
//! penetration at the end (overlap / smaller radius, `particula_core::metrics`)
//! and the adapter. A size the device cannot hold prints the backend's
//! error in its row.
//!
//! `cargo run --release -p particula-gpu --example gpu_bench`; environment:
//! `PARTICULA_BENCH_N` (comma-separated sizes, default `100000,1000000,10000000`),
//! `PARTICULA_BENCH_K` (default `1,2,4`), `PARTICULA_BENCH_WARM` (steps run
//! before timing so the pile settles, default 200), `PARTICULA_BENCH_STEPS`
//! (timed steps, default 100), `PARTICULA_BENCH_STRATEGY` (run only the
//! strategies whose name contains it, e.g. `Sorted`),
//! `PARTICULA_BENCH_MAX_BUFFER_BYTES` (a cap on
//! any one buffer, [`particula_gpu::GpuOptions::max_buffer_bytes`]; default
//! the device's limits), `PARTICULA_BENCH_LAYOUT=hashed` (SortedCells keys
//! cells by hash even where the dense layout would be chosen,
//! [`particula_gpu::GpuOptions::hashed_cells`]; the `layout` column says
//! which one the last build used). On a software adapter the figures only
//! show that it runs. `backend-gpu/bench-on-gpu.sh` runs this after the tests.
//!
//! SortedCells' dense cell-key layout (docs/MODEL.md §5), measured on the
//! software adapter: lavapipe (llvmpipe, LLVM 15.0.6, 256 bits; Mesa
//! 22.3.6), AMD EPYC, 2 cores with AVX-512 shared with another job's
//! builds (load 3–4), so rows varied up to 2× between repetitions: the
//! least of 3 (10⁴) or 2 (10⁵) interleaved runs of each column, ms/step,
//! `PARTICULA_BENCH_WARM=20 PARTICULA_BENCH_STEPS=10
//! PARTICULA_BENCH_STRATEGY=Sorted`. Before: the hashed-only kernels
//! (main at 55cd54f); after: the layout chosen on the device (dense for
//! the granular box) and, the same build, hashed keys forced
//! (`PARTICULA_BENCH_LAYOUT=hashed`: the box reduction's cost without the
//! dense walk). The largest penetration is the same in every column
//! (0.0459, 0.0219, 0.0121 of r at 10⁴; 0.1164, 0.0519 at 10⁵): the two
//! layouts give the same bits.
//!
//! |   N | k | before | after, dense | after, hashed forced | before / dense |
//! |----:|--:|-------:|-------------:|---------------------:|---------------:|
//! | 10⁴ | 1 |   98.6 |         39.3 |                105.1 |           2.5× |
//! | 10⁴ | 2 |  199.0 |         77.1 |                200.0 |           2.6× |
//! | 10⁴ | 4 |  356.9 |        139.1 |                376.1 |           2.6× |
//! | 10⁵ | 1 |  805.0 |        736.5 |               1303.9 |           1.1× |
//! | 10⁵ | 2 | 2101.8 |       1445.0 |               2338.0 |           1.5× |

use particula_core::cells::Layout;
use particula_core::glam::DVec3;
use particula_core::metrics::measure;
use particula_core::{scenes, Backend, GridStrategy};
use particula_gpu::{GpuBackend, GpuOptions};
use std::time::Instant;

fn list(var: &str, default: &str) -> Vec<u32> {
    let text = std::env::var(var).unwrap_or_else(|_| default.to_string());
    text.split(',')
        .map(|s| {
            s.trim()
                .parse()
                .unwrap_or_else(|e| panic!("{var}: `{s}` is not a count: {e}"))
        })
        .collect()
}

/// One row: ms/step, particle-steps/s, pair tests/s, max penetration and
/// SortedCells' key layout; or the error that stopped it.
fn row(
    n: u32,
    st: GridStrategy,
    k: u32,
    warm: u32,
    steps: u32,
    options: &GpuOptions,
) -> Result<([f64; 4], &'static str), String> {
    let mut scene = scenes::granular_box(n, st);
    scene.solver.iterations = Some(k);
    let plan = scene.validate().map_err(|e| e.to_string())?;
    let mut gpu = GpuBackend::with_options(&plan, options).map_err(|e| e.to_string())?;
    if warm > 0 {
        gpu.step(warm).map_err(|e| e.to_string())?;
    }
    gpu.wait().map_err(|e| e.to_string())?;
    let t = Instant::now();
    gpu.step(steps).map_err(|e| e.to_string())?;
    gpu.wait().map_err(|e| e.to_string())?;
    let secs = t.elapsed().as_secs_f64();
    let tests = gpu.read_stats().map_err(|e| e.to_string())?.pair_tests as f64;
    let mut x = vec![DVec3::ZERO; plan.len()];
    let mut d = vec![DVec3::ZERO; plan.len()];
    gpu.read_positions(&mut x).map_err(|e| e.to_string())?;
    gpu.read_displacements(&mut d).map_err(|e| e.to_string())?;
    let m = measure(&plan, &x, &d).map_err(|e| e.to_string())?;
    if !m.finite {
        return Err("non-finite state".into());
    }
    let per = secs / steps as f64;
    let layout = match gpu.read_cell_layout().map_err(|e| e.to_string())? {
        Some(Layout::Dense { .. }) => "dense",
        Some(Layout::Hashed { .. }) => "hashed",
        None => "-",
    };
    Ok((
        [
            per * 1e3,
            plan.len() as f64 / per,
            tests / secs,
            m.penetration_max,
        ],
        layout,
    ))
}

fn main() {
    let sizes = list("PARTICULA_BENCH_N", "100000,1000000,10000000");
    let ks = list("PARTICULA_BENCH_K", "1,2,4");
    let warm = list("PARTICULA_BENCH_WARM", "200")[0];
    let steps = list("PARTICULA_BENCH_STEPS", "100")[0].max(1);
    let options = GpuOptions {
        hashed_cells: match std::env::var("PARTICULA_BENCH_LAYOUT").as_deref() {
            Ok("hashed") => true,
            Ok("") | Ok("auto") | Err(_) => false,
            Ok(v) => panic!("PARTICULA_BENCH_LAYOUT: `{v}` is neither `auto` nor `hashed`"),
        },
        max_buffer_bytes: std::env::var("PARTICULA_BENCH_MAX_BUFFER_BYTES")
            .ok()
            .map(|v| {
                v.trim().parse().unwrap_or_else(|e| {
                    panic!("PARTICULA_BENCH_MAX_BUFFER_BYTES: `{v}` is not a byte count: {e}")
                })
            }),
    };
    let only = std::env::var("PARTICULA_BENCH_STRATEGY").unwrap_or_default();
    let adapter = match particula_gpu::adapter() {
        Ok(a) => a,
        Err(e) => {
            println!("no adapter: {e}");
            std::process::exit(1);
        }
    };
    println!(
        "granular box, 60 Hz, 4 substeps, Jacobi with averaging; {warm} steps to settle, \
         then {steps} timed steps{}",
        if adapter.is_software() {
            " — SOFTWARE adapter: the figures only show that it runs"
        } else {
            ""
        }
    );
    println!(
        "{:>9} | {:<11} | {:>1} | {:>10} | {:>16} | {:>16} | {:>9} | {:<6} | adapter",
        "N", "strategy", "k", "ms/step", "particle-steps/s", "pair tests/s", "max pen/r", "layout"
    );
    println!("{}", "-".repeat(109));
    for &n in &sizes {
        for st in GridStrategy::ALL {
            if !format!("{st:?}").contains(&only) {
                continue;
            }
            for &k in &ks {
                match row(n, st, k, warm, steps, &options) {
                    Ok(([ms, ps, pt, pen], layout)) => println!(
                        "{n:>9} | {:<11} | {k} | {ms:>10.3} | {ps:>16.3e} | {pt:>16.3e} | {pen:>9.4} | {layout:<6} | {}",
                        format!("{st:?}"),
                        adapter.name
                    ),
                    Err(e) => println!(
                        "{n:>9} | {:<11} | {k} | not run: {e} | {}",
                        format!("{st:?}"),
                        adapter.name
                    ),
                }
            }
        }
    }
}
