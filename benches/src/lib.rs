//! Shared helpers for particula's benches.
//!
//! [`rayon_vs_serial`]: the scenes, timing and table of the
//! `rayon_vs_serial` criterion bench. [`trade`]: the speed/accuracy sweep
//! of the `trade` binary.

#![warn(missing_docs)]

pub mod trade;

pub mod rayon_vs_serial {
    //! Serial (`particula-cpu`) against rayon (`particula-rayon`) on the
    //! same plans, Jacobi order, same settings: the granular box
    //! ([`particula_core::scenes::granular_box`], `SortedCells`) at
    //! N = 10⁴, 10⁵, 10⁶ and the 256 × 256 cloth
    //! ([`particula_core::scenes::cloth`], no contacts, so no grid).
    //!
    //! `PARTICULA_BENCH_MAX_N` limits N (default 10⁶);
    //! `PARTICULA_BENCH_REPS` sets the table's repeats (default 3, best of).

    use particula_core::{scenes, Backend, GridStrategy, Order, Plan};
    use particula_cpu::CpuBackend;
    use particula_rayon::RayonBackend;
    use std::time::Instant;

    /// A benchmark case.
    #[derive(Clone, Debug)]
    pub struct Case {
        /// Short name (`granular_box`, `cloth`).
        pub name: &'static str,
        /// Particle count.
        pub n: usize,
        /// The plan both backends run.
        pub plan: Plan,
    }

    /// The largest N to run: `PARTICULA_BENCH_MAX_N`, default 10⁶.
    pub fn max_n() -> usize {
        std::env::var("PARTICULA_BENCH_MAX_N")
            .ok()
            .and_then(|v| v.trim().replace('_', "").parse().ok())
            .unwrap_or(1_000_000)
    }

    /// Repeats for the table (best of): `PARTICULA_BENCH_REPS`, default 3.
    pub fn reps() -> usize {
        std::env::var("PARTICULA_BENCH_REPS")
            .ok()
            .and_then(|v| v.parse().ok())
            .unwrap_or(3)
            .max(1)
    }

    /// The cases up to `max_n` particles: granular boxes (10⁴, 10⁵, 10⁶)
    /// and the 256 × 256 cloth (65 536 particles), all in Jacobi order.
    pub fn cases(max_n: usize) -> Vec<Case> {
        let mut out = Vec::new();
        for n in [10_000u32, 100_000, 1_000_000] {
            if n as usize <= max_n {
                let s = scenes::granular_box(n, GridStrategy::SortedCells);
                debug_assert_eq!(s.solver.order, Order::Jacobi);
                out.push(Case {
                    name: "granular_box",
                    n: n as usize,
                    plan: s.validate().expect("standard scene"),
                });
            }
        }
        if 256 * 256 <= max_n {
            let mut s = scenes::cloth(256);
            s.solver.order = Order::Jacobi;
            out.push(Case {
                name: "cloth",
                n: 256 * 256,
                plan: s.validate().expect("standard scene"),
            });
        }
        out
    }

    /// Steps timed per measurement: about 2·10⁶ particle-steps, 2 to 20.
    pub fn steps_for(n: usize) -> u32 {
        (2_000_000 / n.max(1)).clamp(2, 20) as u32
    }

    /// Wall milliseconds per step of backend `B` on `plan`: one warm-up
    /// step, then `steps` timed steps from the same initial state.
    pub fn ms_per_step<B: Backend>(plan: &Plan, steps: u32) -> f64 {
        let mut b = B::new(plan).expect("backend");
        b.step(1).expect("step");
        let t = Instant::now();
        b.step(steps).expect("step");
        t.elapsed().as_secs_f64() * 1e3 / steps as f64
    }

    /// One row of the side-by-side table.
    #[derive(Clone, Debug)]
    pub struct Row {
        /// Case name.
        pub name: &'static str,
        /// Particle count.
        pub n: usize,
        /// Serial ms/step (best of the repeats).
        pub serial_ms: f64,
        /// Rayon ms/step (best of the repeats).
        pub rayon_ms: f64,
    }

    impl Row {
        /// Serial time over rayon time.
        pub fn ratio(&self) -> f64 {
            self.serial_ms / self.rayon_ms
        }
    }

    /// Times every case on both backends, alternating serial and rayon
    /// `reps` times and keeping the best of each (the machine may be
    /// shared; the best time is the least disturbed).
    pub fn table(cases: &[Case], reps: usize) -> Vec<Row> {
        cases
            .iter()
            .map(|c| {
                let steps = steps_for(c.n);
                let (mut s, mut r) = (f64::INFINITY, f64::INFINITY);
                for _ in 0..reps.max(1) {
                    s = s.min(ms_per_step::<CpuBackend>(&c.plan, steps));
                    r = r.min(ms_per_step::<RayonBackend>(&c.plan, steps));
                }
                Row {
                    name: c.name,
                    n: c.n,
                    serial_ms: s,
                    rayon_ms: r,
                }
            })
            .collect()
    }

    /// The table as text (Markdown): N, ms/step serial, ms/step rayon, ratio.
    pub fn format_table(rows: &[Row]) -> String {
        let mut out = format!(
            "rayon vs serial, Jacobi, {} rayon threads\n\n| scene | N | ms/step serial | ms/step rayon | ratio |\n|---|---:|---:|---:|---:|\n",
            particula_rayon::threads()
        );
        for r in rows {
            out += &format!(
                "| {} | {} | {:.2} | {:.2} | {:.2} |\n",
                r.name,
                r.n,
                r.serial_ms,
                r.rayon_ms,
                r.ratio()
            );
        }
        out
    }
}
