//! The contact stage at scale: the granular box
//! ([`particula_core::scenes::granular_box`], SortedCells, radius 0.5,
//! 60 Hz, 4 substeps, Jacobi with averaging, f32) at N = 10³ … 10⁶ and
//! k = 1, 2, 4 iterations, every backend compiled into the facade
//! (`particula::backends()`: cpu, rayon and gpu here; a backend that cannot
//! start, e.g. without a GPU adapter, prints why) side by side in one run;
//! `PARTICULA_BENCH_BACKENDS=cpu,rayon` runs only those named (the GPU
//! backend ignores the kernel knob: its rows repeat one kernel). Prints one
//! Markdown table: ms/step, ns per particle-step,
//! pair tests per second per core, max penetration (overlap / radius, of
//! the state after the timed steps) and memory per particle (state + grid
//! and contact buffers, from the backends' own accounting).
//!
//! Each case is first run for a warm-up (the pile falls and settles:
//! `warm_steps(N)`), then timed; the backends run the same plan from
//! the same start, alternately, best of `PARTICULA_BENCH_REPS` (default 1).
//! Sizes 10³, 10⁴, 5·10⁴, 10⁵, 10⁶; knobs: `PARTICULA_BENCH_MAX_N` (default 10⁶), `PARTICULA_BENCH_MIN_N`
//! (default 10³), `PARTICULA_BENCH_K` (e.g. `2` or `1,2,4`, the default),
//! `PARTICULA_BENCH_WARM` (warm-up steps, overriding the default policy);
//! `PARTICULA_BENCH_ONE_CELL=1` runs only the 10⁴-particles-in-one-cell
//! case and prints the memory held.
//!
//! ```text
//! PARTICULA_BENCH_MAX_N=100000 cargo bench -p particula-benches --bench contacts
//! ```
//!
//! ## The lane pass against the candidate list (docs/MODEL.md §5.3, §5.4)
//!
//! `PARTICULA_BENCH_KERNELS=list,lanes` runs both kernels alternately in
//! each round of one run (`PARTICULA_KERNEL`, read when the backends build
//! their buffers); rows are labelled by kernel.
//!
//! callgrind, granular box at 10³, 120 warm-up + 60 timed steps, serial
//! and rayon (2 threads) in one process, whole run (one shared 2-core AMD
//! EPYC, AVX2 variant dispatched), the first lane kernel:
//!
//! | k | list | lanes over 9 rows (before) | lanes over 3 merged rows |
//! |---:|---:|---:|---:|
//! | 1 | 2.99·10⁹ | — | 2.48·10⁹ |
//! | 2 | 4.22·10⁹ | 7.94·10⁹ | 4.19·10⁹ |
//! | 4 | 6.66·10⁹ | — | 7.61·10⁹ |
//!
//! About a quarter of that lane gather's instructions were the chunk
//! iteration (`div_ceil`, zipped `chunks_exact`), and its count pass cost
//! 680 instructions per particle-pass. The kernel now walks each range
//! with a plain indexed loop over the padded entries (one bounds check per
//! array and chunk). callgrind again, serial only (`particula-cpu`'s
//! `throughput` example, `STRATEGY=SortedCells WARM=120 STEPS=60 ITER=k`,
//! 10³ particles, whole run; same machine):
//!
//! | k | list | lanes, zipped chunks | lanes, indexed loop | lanes / list |
//! |---:|---:|---:|---:|---:|
//! | 1 | 1.472·10⁹ | 1.215·10⁹ | 1.028·10⁹ | 0.70 |
//! | 2 | 2.092·10⁹ | 2.064·10⁹ | 1.691·10⁹ | 0.81 |
//! | 4 | 3.331·10⁹ | 3.764·10⁹ | 3.017·10⁹ | 0.91 |
//!
//! The lanes now win at every k, so they are the default
//! (`Kernel::Lanes`; `PARTICULA_KERNEL=list` selects the list). Per
//! particle-pass at k = 4 (2.88·10⁶ particle-passes): the whole contact
//! pass 823 instructions against the list's 932; in it the gather 494 (was
//! 1 200 with serial and rayon together), the counts 187 (was 680), the
//! entry copies about 70; the merged-row build costs 289 per particle and
//! grid build (208·10⁶ over 720 builds: 20 % of the run at k = 1), the
//! next thing to cut, with the entry copies (a double buffer written by
//! the gather would drop them, but the colliders move the particles
//! between two contact passes).
//!
//! Wall time, `PARTICULA_BENCH_KERNELS=list,lanes`, one run, list and
//! lanes alternating in each case, on the same shared machine at load
//! average 7.8–9.9 (four other engineers compiling): ms/step, cpu | rayon
//! (2 threads). Rayon barely beats serial here because the cores were
//! taken; read the list/lanes ratio of a row, not the values.
//!
//! | N | k | list cpu | lanes cpu | list rayon | lanes rayon |
//! |---:|---:|---:|---:|---:|---:|
//! | 10³ | 1 | 1.74 | 1.30 | 2.37 | 1.58 |
//! | 10³ | 2 | 2.64 | 1.72 | 3.86 | 2.79 |
//! | 10³ | 4 | 3.86 | 5.59 | 6.26 | 22.6 |
//! | 10⁴ | 1 | 83.9 | 41.8 | 116 | 69.0 |
//! | 10⁴ | 2 | 123 | 85.5 | 154 | 131 |
//! | 10⁴ | 4 | 211 | 139 | 294 | 199 |
//! | 5·10⁴ | 1 | 356 | 190 | 370 | 134 |
//! | 5·10⁴ | 2 | 432 | 335 | 503 | 506 |
//! | 5·10⁴ | 4 | 752 | 615 | 727 | 643 |
//! | 10⁵ | 1 | 491 | 425 | 526 | 454 |
//! | 10⁵ | 2 | 898 | 740 | 728 | 747 |
//! | 10⁵ | 4 | 944 | 1 346 | 1 273 | 1 105 |
//!
//! Max penetrations within 15 % of each other, one run each (the kernels differ
//! by rounding, §5.4); bytes per particle 185 (list) against 240–248 (lanes).
//!
//! ## Rerun: merged rows kept across builds, dispatched lanes (§5.4)
//!
//! After the merged rows are kept when a grid build leaves every cell's
//! slot run unchanged and are written by index (callgrind, serial, 10³,
//! 120 + 60 steps, whole run: k = 1 1.030·10⁹ → 0.964·10⁹, k = 4
//! 3.024·10⁹ → 2.957·10⁹ instructions). One run,
//! `PARTICULA_BENCH_MAX_N=100000 PARTICULA_BENCH_REPS=2
//! PARTICULA_BENCH_BACKENDS=cpu,rayon PARTICULA_BENCH_KERNELS=list,lanes`,
//! best of 2, list and lanes alternating in each case; one shared 2-core
//! AMD EPYC (AVX-512, so the AVX-512 variant ran) at load average 8 (other
//! engineers building): rayon (2 threads) gained nothing over serial
//! because the second core was taken; read a row's list/lanes ratio. ms/step:
//!
//! | N | k | cpu list | cpu lanes | rayon list | rayon lanes | ns/particle-step, lanes cpu / rayon | pair tests/s/core, lanes cpu / rayon |
//! |---:|---:|---:|---:|---:|---:|---:|---:|
//! | 10³ | 1 | 1.15 | 0.52 | 1.44 | 0.93 | 516 / 932 | 6.74·10⁷ / 1.86·10⁷ |
//! | 10³ | 2 | 1.61 | 0.81 | 2.38 | 1.61 | 812 / 1612 | 8.50·10⁷ / 2.14·10⁷ |
//! | 10³ | 4 | 2.48 | 1.41 | 4.2 | 3.1 | 1414 / 3101 | 9.75·10⁷ / 2.22·10⁷ |
//! | 10⁴ | 1 | 16.3 | 7.44 | 15.6 | 11.8 | 744 / 1177 | 7.10·10⁷ / 2.24·10⁷ |
//! | 10⁴ | 2 | 24.6 | 10.8 | 29.2 | 14.6 | 1081 / 1464 | 9.70·10⁷ / 3.58·10⁷ |
//! | 10⁴ | 4 | 50.4 | 20.9 | 57 | 27.1 | 2088 / 2714 | 1.01·10⁸ / 3.87·10⁷ |
//! | 5·10⁴ | 1 | 79.7 | 40.4 | 84.5 | 44.8 | 808 / 896 | 6.06·10⁷ / 2.73·10⁷ |
//! | 5·10⁴ | 2 | 98 | 57.9 | 107 | 49.7 | 1158 / 994 | 8.50·10⁷ / 4.95·10⁷ |
//! | 5·10⁴ | 4 | 97.8 | 55.5 | 109 | 71.8 | 1109 / 1436 | 1.79·10⁸ / 6.90·10⁷ |
//! | 10⁵ | 1 | 108 | 62.5 | 115 | 65.3 | 624 / 653 | 7.85·10⁷ / 3.76·10⁷ |
//! | 10⁵ | 2 | 153 | 117 | 162 | 119 | 1170 / 1189 | 8.27·10⁷ / 4.07·10⁷ |
//! | 10⁵ | 4 | 251 | 187 | 295 | 203 | 1866 / 2029 | 1.04·10⁸ / 4.77·10⁷ |
//!
//! The lanes win every row: 1.3–2.4× on cpu, 1.3–2.2× on rayon. Max
//! penetration (of r, list / lanes): 10³ 0.036 / 0.028, 0.023 / 0.018,
//! 0.011 / 0.010 at k = 1, 2, 4; 10⁴ 0.066 / 0.066, 0.039 / 0.034,
//! 0.018 / 0.020; 10⁵ 0.127 / 0.127, 0.072 / 0.072, 0.058 / 0.058 (one run
//! each; the kernels differ by rounding). Bytes per particle 185–186
//! (list) against 230–257 (lanes, with the copy of the cell starts the
//! merged rows were built from).
//!
//! ## Rerun beside the hand-written reference (lanes4)
//!
//! `PARTICULA_BENCH_MAX_N=100000 PARTICULA_BENCH_BACKENDS=cpu,rayon
//! RAYON_NUM_THREADS=2`, best of 1, the library as on main (a96d3df: this
//! session's one library change, below, measured worse and was dropped, so
//! before = after); one shared 2-core AMD EPYC (AVX-512 variant ran) at
//! load average 7.8–8.8 (other engineers' builds): rayon's second thread
//! rarely had a core, so read rayon's columns as an upper bound. The
//! reference column is benches/examples/reference_step.rs on the same
//! machine, another run (its one-thread table, ms/step of the last 100 of
//! 300 steps, damping 0.999 per substep).
//!
//! | N | k | cpu ms/step | rayon ms/step | ns/particle-step cpu / rayon | pair tests/s/core cpu / rayon | reference, 1 thread | max penetration (of r) |
//! |---:|---:|---:|---:|---:|---:|---:|---:|
//! | 10³ | 1 | 0.98 | 1.33 | 983 / 1 332 | 3.53·10⁷ / 1.30·10⁷ | | 0.0284 |
//! | 10³ | 2 | 1.13 | 1.95 | 1 134 / 1 947 | 6.09·10⁷ / 1.77·10⁷ | | 0.0177 |
//! | 10³ | 4 | 1.85 | 5.62 | 1 846 / 5 616 | 7.47·10⁷ / 1.23·10⁷ | | 0.0095 |
//! | 10⁴ | 1 | 8.63 | 11.8 | 863 / 1 180 | 6.12·10⁷ / 2.24·10⁷ | 13.1 | 0.0659 |
//! | 10⁴ | 2 | 13.2 | 20.6 | 1 316 / 2 059 | 7.97·10⁷ / 2.55·10⁷ | 13.7 | 0.0340 |
//! | 10⁴ | 4 | 24.5 | 41.9 | 2 450 / 4 194 | 8.58·10⁷ / 2.51·10⁷ | 22.7 | 0.0200 |
//! | 5·10⁴ | 1 | 43.4 | 46.0 | 867 / 920 | 5.64·10⁷ / 2.66·10⁷ | 49.8 | 0.1528 |
//! | 5·10⁴ | 2 | 69.7 | 74.4 | 1 393 / 1 488 | 7.06·10⁷ / 3.31·10⁷ | 74.7 | 0.1178 |
//! | 5·10⁴ | 4 | 124 | 134 | 2 471 / 2 672 | 8.02·10⁷ / 3.71·10⁷ | 67.0 | 0.0716 |
//! | 10⁵ | 1 | 83.2 | 91.6 | 832 / 916 | 5.90·10⁷ / 2.68·10⁷ | | 0.1271 |
//! | 10⁵ | 2 | 152 | 270 | 1 515 / 2 696 | 6.39·10⁷ / 1.80·10⁷ | | 0.0719 |
//! | 10⁵ | 4 | 258 | 386 | 2 585 / 3 861 | 7.48·10⁷ / 2.51·10⁷ | | 0.0581 |
//!
//! (cpu and rayon bit for bit: the same penetrations.) The cpu cost per
//! particle-step is flat within 1.18× (k = 1), 1.34× (k = 2) and 1.40×
//! (k = 4) from 10³ to 10⁵ (10⁶ not run: the shared disk filled up). callgrind, 10³, k = 2, 180 steps, whole step (both AVX2
//! under valgrind): particula cpu 1.691·10⁹ instructions, the reference
//! 1.148·10⁹ (1.47×): particula's gather 775·10⁶ against 435·10⁶ (a
//! correctly rounded sqrt and division, the pair-test and contact
//! counters and the friction and coincident checks per chunk), its
//! counts 270·10⁶ against 236·10⁶, its collider stage 249·10⁶ (the
//! reference clamps in its gather), grid build 142·10⁶ and merged rows
//! with ranges 139·10⁶.
//!
//! Tried and dropped: the colliders fused into the lane gather (a
//! per-particle closure after each particle's apply, the same bits, one
//! sweep and one rayon join fewer per iteration). callgrind, 10³, k = 2,
//! whole run: 1.726·10⁹ against 1.703·10⁹ instructions (+1.3 %: the dyn
//! call per particle and a costlier gather loop outweigh the sweep); wall,
//! cpu, 5·10⁴, k = 2, alternating three times: 112 / 82 / 138 ms against
//! 78 / 71 / 126 unfused. The collider stage's cost is the general
//! collider code (173 instructions per particle-pass for a box clamp),
//! not its sweep.
//!
//! ## Rerun: the collider run (docs/MODEL.md §6.3), 10³ … 10⁶
//!
//! The collider stage now runs collider by collider over a run of slots
//! with the inside box's bounds computed once (the same bits). Before
//! (55cd54f) and after in one session, alternated twice (before, after,
//! before, after; 10⁶ once each), `RAYON_NUM_THREADS=2
//! PARTICULA_BENCH_BACKENDS=cpu,rayon`, one 2-core AMD EPYC (AVX-512
//! variant), otherwise idle (load 0.8–1.7); ms/step, the lesser of two
//! runs (10⁶: one run, 4 warm-up steps, so a pile still falling):
//!
//! | N | k | cpu before | cpu after | rayon before | rayon after | ns/particle-step after, cpu / rayon | pair tests/s/core after, cpu / rayon |
//! |---:|---:|---:|---:|---:|---:|---:|---:|
//! | 10³ | 1 | 0.32 | 0.29 | 0.67 | 0.63 | 293 / 633 | 1.2·10⁸ / 2.7·10⁷ |
//! | 10³ | 2 | 0.54 | 0.44 | 1.10 | 1.15 | 443 / 1 147 | 1.6·10⁸ / 3.0·10⁷ |
//! | 10³ | 4 | 0.94 | 0.79 | 2.02 | 2.10 | 785 / 2 102 | 1.8·10⁸ / 3.3·10⁷ |
//! | 10⁴ | 1 | 4.21 | 3.88 | 3.99 | 5.72 | 388 / 572 | 1.4·10⁸ / 4.6·10⁷ |
//! | 10⁴ | 2 | 6.85 | 5.93 | 6.90 | 5.86 | 593 / 586 | 1.8·10⁸ / 9.0·10⁷ |
//! | 10⁴ | 4 | 12.7 | 11.2 | 12.2 | 11.4 | 1 124 / 1 137 | 1.9·10⁸ / 9.2·10⁷ |
//! | 5·10⁴ | 1 | 21.7 | 19.8 | 22.8 | 21.0 | 396 / 420 | 1.2·10⁸ / 5.8·10⁷ |
//! | 5·10⁴ | 2 | 36.2 | 33.2 | 25.5 | 28.1 | 664 / 562 | 1.5·10⁸ / 8.8·10⁷ |
//! | 5·10⁴ | 4 | 65.7 | 57.6 | 53.6 | 47.7 | 1 152 / 954 | 1.7·10⁸ / 1.0·10⁸ |
//! | 10⁵ | 1 | 46.9 | 44.5 | 43.2 | 43.6 | 445 / 436 | 1.1·10⁸ / 5.6·10⁷ |
//! | 10⁵ | 2 | 82.9 | 67.1 | 62.4 | 54.7 | 671 / 547 | 1.4·10⁸ / 8.9·10⁷ |
//! | 10⁵ | 4 | 132 | 121 | 91.2 | 85.3 | 1 210 / 853 | 1.6·10⁸ / 1.1·10⁸ |
//! | 10⁶ | 1 | 587 | 515 | 330 | 482 | 515 / 482 | 9.5·10⁷ / 5.1·10⁷ |
//! | 10⁶ | 2 | 881 | 757 | 676 | 522 | 757 / 522 | 1.3·10⁸ / 9.4·10⁷ |
//! | 10⁶ | 4 | 1 688 | 1 487 | 1 150 | 913 | 1 487 / 913 | 1.3·10⁸ / 1.1·10⁸ |
//!
//! (ns per particle-step and pair tests per second per core of the
//! lesser after run; the same penetrations before and after, cpu = rayon.)
//! After/before 0.77–1.46, median 0.91 over the 30 rows (the 1.46 is the
//! single 10⁶ rayon k = 1 run; rows vary up to ±30 % between rounds). The
//! cpu cost per particle-step rises 1.76× (k = 1), 1.71× (k = 2) and
//! 1.89× (k = 4) from 10³ to 10⁶ — 1.28–1.33× from 10⁴ to 10⁶: 10³ lives
//! in the 1 MB L2 of a core (230 bytes per particle), 10⁶ (184 MB) far outside the
//! 32 MB L3. perf at 10⁶, cpu, k = 2, shares of the step: the lane gather
//! about 54 %, counts 16 %, the entry copies 5 %, grid build and sort 6 %,
//! colliders 3 %. Rayon on two threads: cpu time / rayon time 0.94–1.63 from 5·10⁴ up (the
//! hand-written reference itself gains nothing from a second thread on
//! this machine at 10⁴: benches/examples/reference_step.rs).

use particula::BackendInfo;
use particula_core::{measure, scenes, GridStrategy, Plan};
use std::time::Instant;

/// The backends to run: every one compiled into the facade
/// (`particula::REGISTRY`, the one list of names), or those named in
/// `PARTICULA_BENCH_BACKENDS` (comma-separated). With each, the number
/// of cores it uses: the rayon pool's threads for a parallel one, 1 for a
/// serial one.
fn chosen_backends() -> Vec<(&'static BackendInfo, usize)> {
    let wanted: Option<Vec<String>> = std::env::var("PARTICULA_BENCH_BACKENDS")
        .ok()
        .map(|v| v.split(',').map(|b| b.trim().to_string()).collect());
    particula::backends()
        .into_iter()
        .filter(|info| {
            wanted
                .as_ref()
                .is_none_or(|w| w.iter().any(|b| b == info.name))
        })
        .map(|info| {
            let parallel = (info.capabilities)().parallel;
            (
                info,
                if parallel {
                    particula_rayon::threads()
                } else {
                    1
                },
            )
        })
        .collect()
}

fn env_usize(name: &str, default: usize) -> usize {
    std::env::var(name)
        .ok()
        .and_then(|v| v.trim().replace('_', "").parse().ok())
        .unwrap_or(default)
}

/// Warm-up steps before timing: 2 s of simulated time (the pile has
/// landed and mostly settled) up to 10⁴ particles, less above, where a
/// step costs more than the settling is worth on a 2-core machine.
fn warm_steps(n: usize) -> u32 {
    if let Ok(w) = std::env::var("PARTICULA_BENCH_WARM") {
        if let Ok(w) = w.parse() {
            return w;
        }
    }
    match n {
        0..=10_000 => 120,
        10_001..=100_000 => 30,
        _ => 4,
    }
}

/// Timed steps: about 10⁶ particle-steps, 2 to 60.
fn timed_steps(n: usize) -> u32 {
    (1_000_000 / n.max(1)).clamp(2, 60) as u32
}

struct Run {
    ms: f64,
    pair_tests: u64,
    penetration: f64,
    bytes: usize,
}

/// Steps the backend `info` on `plan` (warm-up, then timed steps); `None`
/// where it cannot run here (its error is printed, e.g. no GPU adapter).
fn run(info: &BackendInfo, plan: &Plan) -> Option<Run> {
    let n = plan.len();
    let mut b = match (info.new)(plan) {
        Ok(b) => b,
        Err(e) => {
            eprintln!("{}: {e}", info.name);
            return None;
        }
    };
    b.step(warm_steps(n)).expect("step");
    let steps = timed_steps(n);
    let t = Instant::now();
    b.step(steps).expect("step");
    let ms = t.elapsed().as_secs_f64() * 1e3 / steps as f64;
    let (mut x, mut d) = (vec![Default::default(); n], vec![Default::default(); n]);
    b.read_positions(&mut x).expect("read");
    b.read_displacements(&mut d).expect("read");
    let m = measure(plan, &x, &d).expect("buffers of the plan's length");
    let st = b.read_stats().expect("stats");
    Some(Run {
        ms,
        pair_tests: st.pair_tests,
        penetration: m.penetration_max,
        bytes: st.grid_bytes + st.state_bytes,
    })
}

/// 10⁴ particles in one cell (radius 0.5 inside a cube of edge 0.9): the
/// worst case of the candidate list (every list overflows and the gather
/// searches the cell), which must stay O(N) in memory. One step, one
/// substep, one iteration; prints the bytes the backends hold.
fn one_cell() {
    let mut b = particula_core::SceneBuilder::new();
    b.random_fill(
        particula_core::glam::DVec3::ZERO,
        particula_core::glam::DVec3::splat(0.9),
        10_000,
        (0.5, 0.5),
        1.0,
        7,
    );
    b.gravity(particula_core::glam::DVec3::ZERO)
        .collisions(GridStrategy::SortedCells);
    let s = b.solver();
    s.order = particula_core::Order::Jacobi;
    s.substeps = Some(1);
    s.iterations = Some(1);
    let plan = b.build().validate().expect("valid scene");
    for (info, _) in chosen_backends() {
        let t = Instant::now();
        let mut sim = match (info.new)(&plan) {
            Ok(sim) => sim,
            Err(e) => {
                println!("10 000 particles in one cell, {}: {e}", info.name);
                continue;
            }
        };
        sim.step(1).expect("step");
        let st = sim.read_stats().expect("stats");
        println!(
            "10 000 particles in one cell, {}: {:.1} MB held, {} contacts, {:.2} s for one step",
            info.name,
            (st.grid_bytes + st.state_bytes) as f64 / 1e6,
            st.contacts,
            t.elapsed().as_secs_f64()
        );
    }
}

fn main() {
    if std::env::var("PARTICULA_BENCH_ONE_CELL").is_ok_and(|v| v == "1") {
        one_cell();
        return;
    }
    let (min_n, max_n) = (
        env_usize("PARTICULA_BENCH_MIN_N", 1_000),
        env_usize("PARTICULA_BENCH_MAX_N", 1_000_000),
    );
    let ks: Vec<u32> = std::env::var("PARTICULA_BENCH_K")
        .ok()
        .map(|v| v.split(',').filter_map(|k| k.trim().parse().ok()).collect())
        .unwrap_or_else(|| vec![1, 2, 4]);
    let reps = env_usize("PARTICULA_BENCH_REPS", 1).max(1);
    // The contact kernels to compare, alternately in each round
    // (`particula_core::contact::Kernel::from_env`).
    let kernels: Vec<String> = std::env::var("PARTICULA_BENCH_KERNELS")
        .unwrap_or_else(|_| "default".into())
        .split(',')
        .map(|k| k.trim().to_string())
        .collect();
    let threads = particula_rayon::threads();
    let backends = chosen_backends();
    println!(
        "granular box, SortedCells, 60 Hz, 4 substeps, Jacobi + averaging, f32; parallel backends on {threads} threads; \
         warm-up then timed steps (best of {reps})\n"
    );
    println!("| N | k | backend | ms/step | ns/particle-step | pair tests/s/core | max penetration (of r) | bytes/particle |");
    println!("|---:|---:|---|---:|---:|---:|---:|---:|");
    for n in [1_000usize, 10_000, 50_000, 100_000, 1_000_000] {
        if n < min_n || n > max_n {
            continue;
        }
        for &k in &ks {
            let mut s = scenes::granular_box(n as u32, GridStrategy::SortedCells);
            s.solver.iterations = Some(k);
            let plan = s.validate().expect("standard scene");
            // best[kernel][backend]: the fastest of the rounds.
            let mut best: Vec<Vec<Option<Run>>> = kernels
                .iter()
                .map(|_| backends.iter().map(|_| None).collect())
                .collect();
            for _ in 0..reps {
                for (kern, row) in kernels.iter().zip(best.iter_mut()) {
                    // Read by the backends when they build their buffers.
                    std::env::set_var("PARTICULA_KERNEL", kern);
                    for ((info, _), slot) in backends.iter().zip(row.iter_mut()) {
                        let Some(r) = run(info, &plan) else { continue };
                        if slot.as_ref().is_none_or(|s| r.ms < s.ms) {
                            *slot = Some(r);
                        }
                    }
                }
            }
            let steps = timed_steps(n) as f64;
            for (kern, row) in kernels.iter().zip(best) {
                for ((info, cores), r) in backends.iter().zip(row) {
                    let Some(r) = r else { continue };
                    println!(
                        "| {n} | {k} | {} {kern} | {:.2} | {:.1} | {:.3e} | {:.4} | {:.0} |",
                        info.name,
                        r.ms,
                        r.ms * 1e6 / n as f64,
                        r.pair_tests as f64 / steps / (r.ms * 1e-3) / *cores as f64,
                        r.penetration,
                        r.bytes as f64 / n as f64,
                    );
                }
            }
        }
    }
}
