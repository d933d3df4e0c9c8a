//! A tiny sweep (rope and projectile, a few knobs, the serial backend):
//! the CSV and the SVG charts are written, and the orderings physics
//! guarantees hold — more Gauss–Seidel iterations give less rope strain
//! (each iteration projects every bar onto its rest length; docs/MODEL.md
//! §4), and the projectile's error is the Verlet lag ½ g h t exactly.
//! A backend that ignores the iteration count fails the first check.

use particula_benches::trade::{self, scenes::SceneId, BackendId, Config, Row};
use particula_core::tune::{BackendFactory, Settings, Target};
use particula_core::{Backend, BackendError, Order, Plan, Precision, StepStats};
use std::path::PathBuf;

fn tiny() -> Config {
    Config {
        scenes: vec![SceneId::Rope, SceneId::Projectile],
        backends: vec![BackendId::named("cpu")],
        substeps: vec![1, 2, 4],
        iterations: vec![1, 4, 16],
        omegas: vec![],
        duration: 0.5,
        ..Config::default()
    }
}

fn out_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("particula-trade-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Whether each value is strictly below the one before.
fn strictly_decreasing(v: &[f64]) -> bool {
    v.windows(2).all(|w| w[1] < w[0])
}

fn rope_gs_strain(rows: &[Row], substeps: u32, iterations: &[u32]) -> Vec<f64> {
    iterations
        .iter()
        .map(|&i| {
            trade::findings::find(
                rows,
                SceneId::Rope,
                Order::GaussSeidel,
                substeps,
                i,
                true,
                Precision::F64,
            )
            .and_then(Row::result)
            .map(|r| r.summary.strain_max)
            .expect("rope run")
        })
        .collect()
}

#[test]
fn tiny_sweep_writes_csv_and_charts_and_orders_hold() {
    let config = tiny();
    let mut calls = 0;
    let rows = trade::sweep(&config, |_, _, _| calls += 1);
    assert_eq!(
        calls,
        rows.len() + config.scenes.len(),
        "progress per run + per reference"
    );
    assert!(
        rows.iter().all(|r| r.result().is_some()),
        "every tiny run ran"
    );

    // CSV: a header and one row per run, every row with every column.
    let dir = out_dir("tiny");
    let csv = trade::csv::to_csv(&rows);
    std::fs::write(dir.join("trade.csv"), &csv).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(lines[0], trade::csv::COLUMNS.join(","));
    assert_eq!(lines.len(), rows.len() + 1);
    for l in &lines[1..] {
        assert_eq!(l.split(',').count(), trade::csv::COLUMNS.len(), "{l}");
    }

    // Charts: rope (error, error in ms, strain) and projectile (error,
    // error in ms), each an SVG document with a Pareto front.
    let charts = trade::charts::all(&dir, &rows).unwrap();
    assert_eq!(charts.len(), 5, "{charts:?}");
    for p in &charts {
        let svg = std::fs::read_to_string(p).unwrap();
        assert!(svg.trim_start().starts_with("<svg"), "{}", p.display());
        assert!(svg.contains("Pareto front"), "{}", p.display());
        assert!(svg.trim_end().ends_with("</svg>"), "{}", p.display());
    }

    // More Gauss–Seidel iterations, less strain, at every substep count.
    for s in [1, 2, 4] {
        let strain = rope_gs_strain(&rows, s, &[1, 4, 16]);
        assert!(strictly_decreasing(&strain), "{s} substeps: {strain:?}");
    }

    // Projectile: x_n = x₀ + n v h + g h² n(n+1)/2 against ½ g t², an error
    // of ½ |g| h t, largest at the end t = T; f64 rounding over ≤ 10⁴
    // additions of ~10 m is ~1e-12 m, so 1e-9 relative is generous.
    let t_end = 30.0 / 60.0;
    for s in [1, 2, 4] {
        let r = trade::findings::find(
            &rows,
            SceneId::Projectile,
            Order::GaussSeidel,
            s,
            1,
            true,
            Precision::F64,
        )
        .unwrap();
        let err = r.result().unwrap().summary.trajectory.unwrap().max;
        let h = 1.0 / 60.0 / s as f64;
        let expected = 0.5 * 9.81 * h * t_end;
        assert!(
            ((err - expected) / expected).abs() < 1e-9,
            "{s} substeps: {err} vs {expected}"
        );
    }
    std::fs::remove_dir_all(dir).ok();
}

/// The serial backend created with one iteration whatever the plan asks:
/// a solver that ignores the iteration knob.
struct OneIteration(
    particula_cpu::CpuBackend,
    particula_core::settings::Settings,
);

impl Backend for OneIteration {
    fn new(plan: &Plan) -> Result<Self, BackendError> {
        let mut s = plan.scene().clone();
        s.solver.iterations = Some(1);
        let inner = particula_cpu::CpuBackend::new(&s.validate()?)?;
        Ok(OneIteration(inner, plan.settings()))
    }
    fn name(&self) -> &'static str {
        "one-iteration"
    }
    fn capabilities(&self) -> particula_core::Capabilities {
        self.0.capabilities()
    }
    fn settings(&self) -> &particula_core::settings::Settings {
        &self.1
    }
    fn step(&mut self, steps: u32) -> Result<(), BackendError> {
        self.0.step(steps)
    }
    fn read_positions(
        &mut self,
        out: &mut [particula_core::glam::DVec3],
    ) -> Result<(), BackendError> {
        self.0.read_positions(out)
    }
    fn read_displacements(
        &mut self,
        out: &mut [particula_core::glam::DVec3],
    ) -> Result<(), BackendError> {
        self.0.read_displacements(out)
    }
    fn set_kinematic(
        &mut self,
        targets: &[(u32, particula_core::glam::DVec3)],
    ) -> Result<(), BackendError> {
        self.0.set_kinematic(targets)
    }
    fn write_state(
        &mut self,
        positions: &[particula_core::glam::DVec3],
        displacements: &[particula_core::glam::DVec3],
    ) -> Result<(), BackendError> {
        self.0.write_state(positions, displacements)
    }
    fn set_time(&mut self, time: f64) -> Result<(), BackendError> {
        self.0.set_time(time)
    }
    fn read_stats(&mut self) -> Result<StepStats, BackendError> {
        self.0.read_stats()
    }
    fn time(&self) -> f64 {
        self.0.time()
    }
}

#[test]
fn the_iteration_ordering_check_catches_a_solver_ignoring_iterations() {
    let rope = trade::scenes::build(SceneId::Rope, 0).scene;
    let strain = |factory: &BackendFactory| {
        [1, 4, 16]
            .map(|iterations| {
                let s = Settings {
                    substeps: 1,
                    iterations,
                    order: Order::GaussSeidel,
                    averaging: true,
                };
                Target::default()
                    .run(&rope, &s, 0.5, factory)
                    .unwrap()
                    .summary
                    .strain_max
            })
            .to_vec()
    };
    let good = strain(&particula_core::tune::boxed::<particula_cpu::CpuBackend>);
    assert!(strictly_decreasing(&good), "{good:?}");
    let bad = strain(&particula_core::tune::boxed::<OneIteration>);
    assert!(!strictly_decreasing(&bad), "the check must fail: {bad:?}");
}
