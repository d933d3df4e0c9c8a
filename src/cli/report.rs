//! The summary table and JSON of a run, and the comparison table.

use particula::{Backend, Metrics, Order, Plan, Stage, StepStats};
use serde_json::json;
use std::fmt::Write;

/// What a finished run reports.
pub struct Run<'a> {
    pub label: &'a str,
    pub plan: &'a Plan,
    pub sim: &'a mut dyn Backend,
    pub stats: &'a StepStats,
    pub start: &'a Metrics,
    pub end: &'a Metrics,
    pub hash: u64,
    pub total_steps: u64,
}

/// The order a scene asked for and the one the backend runs.
fn order_text(plan: &Plan, sim: &dyn Backend) -> String {
    let asked = plan.scene().solver.order;
    let ran = sim.plan().order();
    if asked == ran {
        ran.name().to_string()
    } else {
        format!("{} → {}", asked.name(), ran.name())
    }
}

/// The lines printed before a run.
pub fn header(label: &str, plan: &Plan, sim: &dyn Backend) {
    let s = plan.scene();
    println!(
        "particula: {label} on backend {} — {} particles, {} bars, {} anchors, {} guides, {} colliders",
        sim.name(),
        plan.len(),
        s.bars.len(),
        s.anchors.len(),
        s.guides.len(),
        s.colliders.len()
    );
    println!(
        "  dt {} s, {} substeps, {} iterations, order {}, grid {:?}, {}",
        s.solver.dt,
        s.solver.substeps,
        s.solver.iterations,
        order_text(plan, sim),
        s.collisions.strategy,
        s.solver.precision.name()
    );
}

/// A run's summary.
pub struct Summary {
    rows: Vec<(String, String)>,
    json: serde_json::Value,
}

/// Relative energy change (E_end − E_start) / |E_start| (absolute when E_start = 0).
fn drift(a: f64, b: f64) -> f64 {
    if a == 0.0 {
        b - a
    } else {
        (b - a) / a.abs()
    }
}

impl Summary {
    pub fn new(r: Run<'_>) -> Summary {
        let st = r.stats;
        let steps = st.steps.max(1) as f64;
        let secs = st.total_time.as_secs_f64();
        let ran: Vec<Stage> = st.stages_run();
        let stage_ms: Vec<(Stage, f64)> = ran
            .iter()
            .map(|s| (*s, st.time(*s).as_secs_f64() * 1e3 / steps))
            .collect();
        let pair_rate = if secs > 0.0 {
            st.pair_tests as f64 / secs
        } else {
            0.0
        };
        let energy_drift = drift(r.start.energy(), r.end.energy());
        let s = r.plan.scene();
        let mut rows = vec![
            ("scene".to_string(), r.label.to_string()),
            ("backend".into(), r.sim.name().to_string()),
            ("particles".into(), r.plan.len().to_string()),
            (
                "steps".into(),
                format!("{} (total {})", st.steps, r.total_steps),
            ),
            ("simulated time".into(), format!("{:.3} s", r.sim.time())),
            ("order".into(), order_text(r.plan, r.sim)),
            ("precision".into(), s.solver.precision.name().to_string()),
            ("ms/step".into(), format!("{:.3}", secs * 1e3 / steps)),
        ];
        let timed = stage_ms.iter().any(|(_, ms)| *ms > 0.0);
        rows.push((
            "ms/step by stage".into(),
            if timed {
                stage_ms
                    .iter()
                    .map(|(s, ms)| format!("{} {ms:.3}", s.name()))
                    .collect::<Vec<_>>()
                    .join(", ")
            } else {
                "not timed by this backend".into()
            },
        ));
        rows.extend([
            ("pair tests/s".into(), format!("{pair_rate:.3e}")),
            (
                "max strain".into(),
                format!("{:.3} %", 100.0 * r.end.bar_strain_max),
            ),
            (
                "max penetration".into(),
                format!("{:.3} % of a radius", 100.0 * r.end.penetration_max),
            ),
            (
                "energy drift".into(),
                format!(
                    "{:+.3} % ({:.4e} → {:.4e} J)",
                    100.0 * energy_drift,
                    r.start.energy(),
                    r.end.energy()
                ),
            ),
            (
                "stages run".into(),
                ran.iter().map(|s| s.name()).collect::<Vec<_>>().join(", "),
            ),
            ("state hash".into(), format!("{:016x}", r.hash)),
        ]);
        let json = json!({
            "scene": r.label,
            "backend": r.sim.name(),
            "particles": r.plan.len(),
            "steps": st.steps,
            "total_steps": r.total_steps,
            "time": r.sim.time(),
            "order": s.solver.order.name(),
            "order_run": r.sim.plan().order().name(),
            "precision": s.solver.precision.name(),
            "grid": format!("{:?}", s.collisions.strategy),
            "ms_per_step": secs * 1e3 / steps,
            "ms_per_step_by_stage": stage_ms.iter().map(|(s, ms)| (s.name().to_string(), json!(ms))).collect::<serde_json::Map<_, _>>(),
            "pair_tests": st.pair_tests,
            "pair_tests_per_s": pair_rate,
            "contacts": st.contacts,
            "max_strain": r.end.bar_strain_max,
            "max_penetration": r.end.penetration_max,
            "energy_start": r.start.energy(),
            "energy_end": r.end.energy(),
            "energy_drift": energy_drift,
            "stages_run": ran.iter().map(|s| s.name()).collect::<Vec<_>>(),
            "finite": r.end.finite,
            "state_hash": format!("{:016x}", r.hash),
        });
        Summary { rows, json }
    }

    /// Adds the run's stability class (and, when not stable, what the
    /// watch saw, the step, and what to change: `advice`, in the program's
    /// flags) to the table and the JSON, with the time the watch took.
    pub fn with_stability(
        mut self,
        class: particula::Stability,
        event: Option<(&particula::core::watch::Event, String)>,
        watch_time: std::time::Duration,
    ) -> Self {
        let text = match &event {
            Some((_, advice)) => advice.clone(),
            None => class.name().to_string(),
        };
        let ms = watch_time.as_secs_f64() * 1e3;
        self.rows.push((
            "stability".into(),
            format!("{text} (watch: {ms:.1} ms in all)"),
        ));
        self.json["stability"] = json!(class.name());
        self.json["watch_ms"] = json!(ms);
        self.json["stability_event"] = match event {
            Some((e, advice)) => json!({
                "class": e.stability.name(),
                "step": e.step,
                "time": e.time,
                "detail": e.detail,
                "substeps_advised": e.substeps,
                "message": advice,
            }),
            None => serde_json::Value::Null,
        };
        self
    }

    /// A two-column text table.
    pub fn table(&self) -> String {
        let w = self.rows.iter().map(|r| r.0.len()).max().unwrap_or(0);
        let mut t = String::new();
        for (k, v) in &self.rows {
            let _ = writeln!(t, "  {k:<w$}  {v}");
        }
        t
    }

    /// One JSON object.
    pub fn json(&self) -> String {
        self.json.to_string()
    }
}

/// One backend's line in `particula compare`.
pub struct CompareRow {
    pub backend: String,
    pub order: Option<Order>,
    pub ms_per_step: f64,
    /// The reference backend and the largest position difference from it (m).
    pub diff: Option<(String, f64)>,
    pub strain: f64,
    pub penetration: f64,
    pub hash: u64,
    /// Why it did not run.
    pub note: Option<String>,
}

impl CompareRow {
    pub fn not_run(backend: &str, why: String) -> Self {
        CompareRow {
            backend: backend.to_string(),
            order: None,
            ms_per_step: 0.0,
            diff: None,
            strain: 0.0,
            penetration: 0.0,
            hash: 0,
            note: Some(why),
        }
    }
}

/// The comparison as a Markdown table.
pub fn compare(label: &str, plan: &Plan, steps: u32, rows: &[CompareRow]) -> String {
    let mut t = String::new();
    let _ = writeln!(
        t,
        "{label}: {} particles, {steps} steps, {} (positions compared with the first backend that ran)\n",
        plan.len(),
        plan.scene().solver.precision.name()
    );
    let _ = writeln!(
        t,
        "| backend | order | ms/step | speed-up | max |Δx| vs reference (m) | max strain | max penetration | state hash |"
    );
    let _ = writeln!(t, "|---|---|---:|---:|---:|---:|---:|---|");
    let base = rows
        .iter()
        .find(|r| r.note.is_none())
        .map(|r| r.ms_per_step);
    for r in rows {
        match &r.note {
            Some(why) => {
                let _ = writeln!(t, "| {} | not run: {why} | | | | | | |", r.backend);
            }
            None => {
                let speed = base.map_or(1.0, |b| b / r.ms_per_step.max(1e-12));
                let (rname, diff) = r.diff.clone().unwrap_or_default();
                let _ = writeln!(
                    t,
                    "| {} | {} | {:.3} | {speed:.2}× | {diff:.3e} ({rname}) | {:.3} % | {:.3} % | {:016x} |",
                    r.backend,
                    r.order.map_or("", |o| o.name()),
                    r.ms_per_step,
                    100.0 * r.strain,
                    100.0 * r.penetration,
                    r.hash
                );
            }
        }
    }
    t
}

/// The comparison as JSON.
pub fn compare_json(label: &str, plan: &Plan, steps: u32, rows: &[CompareRow]) -> String {
    json!({
        "scene": label,
        "particles": plan.len(),
        "steps": steps,
        "backends": rows.iter().map(|r| json!({
            "backend": r.backend,
            "ran": r.note.is_none(),
            "not_run": r.note,
            "order_run": r.order.map(|o| o.name()),
            "ms_per_step": r.ms_per_step,
            "reference": r.diff.as_ref().map(|d| d.0.clone()),
            "max_position_difference": r.diff.as_ref().map(|d| d.1),
            "max_strain": r.strain,
            "max_penetration": r.penetration,
            "state_hash": format!("{:016x}", r.hash),
        })).collect::<Vec<_>>(),
    })
    .to_string()
}
