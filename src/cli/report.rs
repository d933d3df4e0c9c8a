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
    /// Steps between the sampled states (on average).
    pub sample_every: u64,
    pub hash: u64,
    pub total_steps: u64,
}

/// `x` with four significant digits, trailing zeros dropped (`0.01667`,
/// `296.8`, `60`); below 1e-3 or from 1e6 on in scientific notation
/// (`2.500e-5`).
pub fn num(x: f64) -> String {
    let a = x.abs();
    if x == 0.0 || !x.is_finite() {
        return format!("{x}");
    }
    if !(1e-3..1e6).contains(&a) {
        return format!("{x:.3e}");
    }
    let digits = (3 - a.log10().floor() as i32).max(0) as usize;
    let s = format!("{x:.digits$}");
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}

/// `1 particle`, `2 particles`, `0 particles`.
pub fn count(n: usize, noun: &str) -> String {
    if n == 1 {
        format!("1 {noun}")
    } else {
        format!("{n} {noun}s")
    }
}

/// The parts of a scene: `1 particle, 3 bars, 2 colliders` (kinds with none
/// left out, except particles).
fn parts(plan: &Plan) -> String {
    let s = plan.scene();
    let mut p = vec![count(plan.len(), "particle")];
    for (n, noun) in [
        (s.bars.len(), "bar"),
        (s.anchors.len(), "anchor"),
        (s.guides.len(), "guide"),
        (s.colliders.len(), "collider"),
    ] {
        if n > 0 {
            p.push(count(n, noun));
        }
    }
    p.join(", ")
}

/// The one-line account `particula validate` prints: the parts, the
/// stages, contacts on or off (with the grid strategy), and the order and
/// grid a backend resolves `auto` to, when `resolved` names one.
pub fn account(plan: &Plan, resolved: Option<(&str, &Plan)>) -> String {
    let s = plan.scene();
    let stages: Vec<&str> = plan.stages().iter().map(|st| st.name()).collect();
    let contacts = if plan.stages().has(Stage::Contacts) {
        let grid = s.collisions.strategy;
        match resolved.map(|(_, p)| p.grid()) {
            Some(g) if g != grid => format!("contacts on (grid {grid} → {g})"),
            _ => format!("contacts on (grid {grid})"),
        }
    } else if s.collisions.enabled {
        "contacts on, but no particle can touch another".to_string()
    } else {
        "contacts off".to_string()
    };
    let asked = s.solver.order;
    let order = match resolved.map(|(_, p)| p.order()) {
        Some(ran) if ran != asked => format!("order {asked} → {ran}"),
        _ => format!("order {asked}"),
    };
    let on = resolved.map_or(String::new(), |(name, _)| format!(" on backend {name}"));
    // The counts the backend runs (chosen again for its order) or, without
    // one, what validation chose.
    let ran = resolved.map_or(plan, |(_, p)| p);
    let c = ran.chosen();
    format!(
        "{}; stages {}; {contacts}; {order}{on}; dt {} s, {}, {}, {}",
        parts(plan),
        stages.join(", "),
        num(s.solver.dt),
        count_text(ran.substeps(), c.substeps.as_ref(), "substep"),
        count_text(ran.iterations(), c.iterations.as_ref(), "iteration"),
        s.solver.precision
    )
}

/// The order a scene asked for and the one the backend runs.
fn order_text(plan: &Plan, sim: &dyn Backend) -> String {
    let asked = plan.scene().solver.order;
    let ran = sim.settings().order();
    if asked == ran {
        ran.to_string()
    } else {
        format!("{asked} → {ran}")
    }
}

/// The grid strategy a scene asked for and the one the backend runs
/// (`auto → sorted`), or `contacts off`.
fn grid_text(plan: &Plan, sim: &dyn Backend) -> String {
    let asked = plan.scene().collisions.strategy;
    let ran = sim.settings().grid();
    if !plan.stages().has(Stage::Grid) {
        "contacts off".to_string()
    } else if asked == ran {
        format!("{ran}")
    } else {
        format!("{asked} → {ran}")
    }
}

/// Substeps or iterations: `2 substeps`, or `substeps auto → 4 (why)`
/// where the scene left them unset.
fn count_text(n: u32, chosen: Option<&particula::advice::Choice>, noun: &str) -> String {
    match chosen {
        Some(_) => format!("{noun}s {}", count_value(n, chosen)),
        None => count(n as usize, noun),
    }
}

/// The value alone: `2`, or `auto → 4 (why)`.
fn count_value(n: u32, chosen: Option<&particula::advice::Choice>) -> String {
    match chosen {
        Some(c) => format!("auto → {} ({})", c.value, c.why),
        None => n.to_string(),
    }
}

/// The lines printed before a run.
pub fn header(label: &str, plan: &Plan, sim: &dyn Backend) {
    let s = plan.scene();
    println!(
        "particula: {label} on backend {} — {}",
        sim.name(),
        parts(plan)
    );
    // What the backend runs: its plan has the resolved order and grid, and
    // the counts chosen for that order.
    let ran = sim.settings();
    let c = ran.chosen();
    println!(
        "  dt {} s, {}, {}, order {}, {}, {}",
        num(s.solver.dt),
        count_text(ran.substeps(), c.substeps.as_ref(), "substep"),
        count_text(ran.iterations(), c.iterations.as_ref(), "iteration"),
        order_text(plan, sim),
        if plan.stages().has(Stage::Grid) {
            format!("grid {}", grid_text(plan, sim))
        } else {
            grid_text(plan, sim)
        },
        s.solver.precision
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
        let ran_plan = r.sim.settings().clone();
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
                count_value(ran_plan.substeps(), chosen.substeps.as_ref()),
            ),
            (
                "iterations".into(),
                count_value(ran_plan.iterations(), chosen.iterations.as_ref()),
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
            "max over {} states (about every {} steps) / final",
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
            "order_run": r.sim.settings().order().name(),
            "grid": s.collisions.strategy.name(),
            "grid_run": r.sim.settings().grid().name(),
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
        "{label}: {}, {}, {} (positions compared with the first backend that ran)\n",
        count(plan.len(), "particle"),
        count(steps as usize, "step"),
        plan.scene().solver.precision.name()
    );
    // Eight columns; no cell may hold a bare `|` (it would split the cell):
    // the norm is written ‖Δx‖ and reasons are escaped by `cell`.
    let _ = writeln!(
        t,
        "| backend | order | ms/step | speed-up | max ‖Δx‖ vs reference (m) | max strain | max penetration | state hash |"
    );
    let _ = writeln!(t, "|---|---|---:|---:|---:|---:|---:|---|");
    let base = rows
        .iter()
        .find(|r| r.note.is_none())
        .map(|r| r.ms_per_step);
    for r in rows {
        match &r.note {
            Some(why) => {
                let _ = writeln!(
                    t,
                    "| {} | not run: {} | | | | | | |",
                    cell(&r.backend),
                    cell(why)
                );
            }
            None => {
                let speed = base.map_or(1.0, |b| b / r.ms_per_step.max(1e-12));
                let (rname, diff) = r.diff.clone().unwrap_or_default();
                let _ = writeln!(
                    t,
                    "| {} | {} | {} | {speed:.2}× | {diff:.3e} ({}) | {:.3} % | {:.3} % | {:016x} |",
                    cell(&r.backend),
                    r.order.map_or("", |o| o.name()),
                    num(r.ms_per_step),
                    cell(&rname),
                    100.0 * r.strain,
                    100.0 * r.penetration,
                    r.hash
                );
            }
        }
    }
    t
}

/// `text` for a Markdown table cell: `|` escaped, line breaks as spaces.
fn cell(text: &str) -> String {
    text.replace('|', "\\|").replace(['\n', '\r'], " ")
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

#[cfg(test)]
mod tests {
    use super::*;
    use pulldown_cmark::{Event, Options, Parser, Tag, TagEnd};

    /// The cells of every row of the Markdown tables in `md`, as a
    /// CommonMark (GFM tables) parser reads them.
    fn table_rows(md: &str) -> Vec<Vec<String>> {
        let mut rows = Vec::new();
        let mut cells: Vec<String> = Vec::new();
        let mut in_cell = false;
        for ev in Parser::new_ext(md, Options::ENABLE_TABLES) {
            match ev {
                Event::Start(Tag::TableCell) => {
                    in_cell = true;
                    cells.push(String::new());
                }
                Event::End(TagEnd::TableCell) => in_cell = false,
                Event::End(TagEnd::TableHead) | Event::End(TagEnd::TableRow) => {
                    rows.push(std::mem::take(&mut cells))
                }
                Event::Text(t) | Event::Code(t) if in_cell => {
                    cells.last_mut().expect("in a cell").push_str(&t)
                }
                _ => {}
            }
        }
        rows
    }

    #[test]
    fn compare_is_one_valid_markdown_table() {
        let plan = particula::scenes::bead_wire(3).validate().unwrap();
        let rows = vec![
            CompareRow {
                backend: "cpu".into(),
                order: Some(Order::Coloured),
                ms_per_step: 0.123456,
                diff: Some(("cpu".into(), 0.0)),
                strain: 0.01,
                penetration: 0.02,
                hash: 0xabcdef,
                note: None,
            },
            CompareRow::not_run("gpu", "no adapter | try --backend cpu\nor rayon".into()),
        ];
        let md = compare("bead_wire", &plan, 20, &rows);
        let parsed = table_rows(&md);
        assert_eq!(parsed.len(), 3, "a header and two rows: {md}\n{parsed:?}");
        for r in &parsed {
            assert_eq!(
                r.len(),
                8,
                "every row has the header's 8 cells: {r:?}\n{md}"
            );
        }
        assert_eq!(parsed[0][4], "max ‖Δx‖ vs reference (m)");
        assert_eq!(parsed[1][0], "cpu");
        assert_eq!(parsed[1][2], "0.1235", "ms/step to 4 significant digits");
        // The `|` in the reason stays inside its cell.
        assert_eq!(
            parsed[2][1],
            "not run: no adapter | try --backend cpu or rayon"
        );
        // The old header, with a bare `|` in a cell, is caught by the same
        // check: 10 header cells against an 8-column separator is no table.
        let broken = md.replace("max ‖Δx‖", "max |Δx|");
        let bad = table_rows(&broken);
        assert!(
            bad.len() != 3 || bad.iter().any(|r| r.len() != 8),
            "{bad:?}"
        );
    }

    #[test]
    fn numbers_and_plurals() {
        assert_eq!(num(1.0 / 60.0), "0.01667");
        assert_eq!(num(296.8187), "296.8");
        assert_eq!(num(60.0), "60");
        assert_eq!(num(0.5), "0.5");
        assert_eq!(num(2.5e-5), "2.500e-5");
        assert_eq!(count(1, "particle"), "1 particle");
        assert_eq!(count(0, "particle"), "0 particles");
        assert_eq!(count(4096, "particle"), "4096 particles");
    }
}
