//! The summary table and JSON of a run, and the comparison table.

use particula::{Backend, Order, Plan, Stage, StepStats};
use serde_json::json;
use std::fmt::Write;

/// What a finished run reports.
pub struct Run<'a> {
    pub label: &'a str,
    pub plan: &'a Plan,
    pub sim: &'a mut dyn Backend,
    pub stats: &'a StepStats,
    /// The library's summary of the run's sampled states
    /// (`particula::metrics::Tracker`): the same figures, under the same
    /// names, as a library user gets.
    pub summary: &'a particula::Summary,
    /// Steps between the sampled states.
    pub sample_every: u64,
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

/// The grid strategy a scene asked for and the one the backend runs.
fn grid_text(plan: &Plan, sim: &dyn Backend) -> String {
    let asked = plan.scene().collisions.strategy;
    let ran = sim.plan().grid();
    if !plan.stages().has(Stage::Grid) {
        format!("{} (no collisions: none built)", asked.name())
    } else if asked == ran {
        ran.name().to_string()
    } else {
        format!("{} → {}", asked.name(), ran.name())
    }
}

/// Substeps or iterations: the number, or `auto → n (why)` where the scene
/// left it unset.
fn count_text(n: u32, chosen: Option<&particula::advice::Choice>) -> String {
    match chosen {
        Some(c) => format!("auto → {} ({})", c.value, c.why),
        None => n.to_string(),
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
    // What the backend runs: its plan has the resolved order and grid, and
    // the counts chosen for that order.
    let ran = sim.plan();
    let c = ran.chosen();
    println!(
        "  dt {} s, substeps {}, iterations {}, order {}, grid {}, {}",
        s.solver.dt,
        count_text(ran.substeps(), c.substeps.as_ref()),
        count_text(ran.iterations(), c.iterations.as_ref()),
        order_text(plan, sim),
        grid_text(plan, sim),
        s.solver.precision.name()
    );
}

/// A run's summary.
pub struct Summary {
    rows: Vec<(String, String)>,
    json: serde_json::Value,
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
        let m = r.summary;
        let s = r.plan.scene();
        let ran_plan = r.sim.plan().clone();
        let chosen = ran_plan.chosen();
        let mut rows = vec![
            ("scene".to_string(), r.label.to_string()),
            ("backend".into(), r.sim.name().to_string()),
            ("particles".into(), r.plan.len().to_string()),
            (
                "steps".into(),
                format!("{} (total {})", st.steps, r.total_steps),
            ),
            ("simulated time".into(), format!("{:.3} s", r.sim.time())),
            (
                "substeps".into(),
                count_text(ran_plan.substeps(), chosen.substeps.as_ref()),
            ),
            (
                "iterations".into(),
                count_text(ran_plan.iterations(), chosen.iterations.as_ref()),
            ),
            ("order".into(), order_text(r.plan, r.sim)),
            ("grid".into(), grid_text(r.plan, r.sim)),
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
        let over = format!(
            "max over {} states (every {} steps) / final",
            m.samples, r.sample_every
        );
        rows.extend([
            ("pair tests/s".into(), format!("{pair_rate:.3e}")),
            (
                "strain".into(),
                format!(
                    "{:.3} % / {:.3} % ({over})",
                    100.0 * m.strain_max,
                    100.0 * m.strain_final
                ),
            ),
            (
                "penetration".into(),
                format!(
                    "{:.3} % / {:.3} % of a radius ({over})",
                    100.0 * m.penetration_max,
                    100.0 * m.penetration_final
                ),
            ),
            (
                "energy drift".into(),
                format!(
                    "{:+.4e} J/kg, {:+.3} % of the energy exchanged (docs/MODEL.md §2.3)",
                    m.energy_drift,
                    100.0 * m.energy_drift_relative
                ),
            ),
            (
                "stages run".into(),
                ran.iter().map(|s| s.name()).collect::<Vec<_>>().join(", "),
            ),
            ("state hash".into(), format!("{:016x}", r.hash)),
        ]);
        let choice = |c: Option<&particula::advice::Choice>| {
            c.map(|c| json!({"value": c.value, "why": c.why}))
        };
        let json = json!({
            "scene": r.label,
            "backend": r.sim.name(),
            "particles": r.plan.len(),
            "steps": st.steps,
            "total_steps": r.total_steps,
            "time": r.sim.time(),
            "substeps": ran_plan.substeps(),
            "substeps_auto": choice(chosen.substeps.as_ref()),
            "iterations": ran_plan.iterations(),
            "iterations_auto": choice(chosen.iterations.as_ref()),
            "order": s.solver.order.name(),
            "order_run": r.sim.plan().order().name(),
            "grid": s.collisions.strategy.name(),
            "grid_run": r.sim.plan().grid().name(),
            "precision": s.solver.precision.name(),
            "ms_per_step": secs * 1e3 / steps,
            "ms_per_step_by_stage": stage_ms.iter().map(|(s, ms)| (s.name().to_string(), json!(ms))).collect::<serde_json::Map<_, _>>(),
            "pair_tests": st.pair_tests,
            "pair_tests_per_s": pair_rate,
            "contacts": st.contacts,
            "samples": m.samples,
            "sample_every": r.sample_every,
            "strain_max": m.strain_max,
            "strain_final": m.strain_final,
            "penetration_max": m.penetration_max,
            "penetration_final": m.penetration_final,
            "energy_drift": m.energy_drift,
            "energy_drift_relative": m.energy_drift_relative,
            "stages_run": ran.iter().map(|s| s.name()).collect::<Vec<_>>(),
            "finite": m.stability != particula::Stability::NonFinite,
            "state_hash": format!("{:016x}", r.hash),
        });
        Summary { rows, json }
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
