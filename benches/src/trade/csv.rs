//! The sweep's CSV: one row per run, a header naming every column.

use super::{order_name, strategy_name, Outcome, Row};
use std::fmt::Write as _;

/// The columns, in order.
pub const COLUMNS: [&str; 34] = [
    "scene",
    "n",
    "backend",
    "order",
    "substeps",
    "iterations",
    "omega",
    "averaging",
    "precision",
    "strategy",
    "status",
    "stability",
    "steps",
    "simulated_s",
    "ms_per_s",
    "work_per_s",
    "pair_tests_per_s",
    "projections_per_s",
    "reference",
    "traj_err_max_m",
    "traj_err_rms_m",
    "traj_err_rel",
    "strain_max",
    "strain_rms",
    "penetration_max",
    "penetration_mean",
    "collider_violation_max_m",
    "anchor_error_max_m",
    "energy_drift_j_per_kg",
    "momentum_drift_m_per_s",
    "residual_speed_m_per_s",
    "max_speed_m_per_s",
    "samples",
    "note",
];

/// A field, quoted when it holds a comma, quote or newline (RFC 4180).
fn field(s: &str) -> String {
    if s.contains([',', '"', '\n']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

/// A number: `%.6e`, empty for "not measured".
fn num(v: Option<f64>) -> String {
    v.map(|v| format!("{v:.6e}")).unwrap_or_default()
}

/// The CSV text of `rows`.
pub fn to_csv(rows: &[Row]) -> String {
    let mut out = COLUMNS.join(",");
    out.push('\n');
    for r in rows {
        let k = &r.spec.knobs;
        let (status, note) = match &r.outcome {
            Outcome::Ran(_) => ("ran", String::new()),
            Outcome::NotRun(why) => ("not_run", why.clone()),
            Outcome::Failed(why) => ("failed", why.clone()),
        };
        let res = r.result();
        let s = res.map(|r| &r.summary);
        let c = res.map(|r| r.cost);
        let t = s.and_then(|s| s.trajectory);
        let cols: Vec<String> = vec![
            r.spec.scene.name().into(),
            r.n.to_string(),
            k.backend.name().into(),
            order_name(k.order).into(),
            k.substeps.to_string(),
            k.iterations.to_string(),
            k.omega.to_string(),
            k.averaging.to_string(),
            k.precision.name().into(),
            strategy_name(k.strategy).into(),
            status.into(),
            s.map(|s| s.stability.name().to_string())
                .unwrap_or_default(),
            r.steps.to_string(),
            num(c.map(|c| c.simulated)),
            num(c.map(|c| c.ms_per_s())),
            num(c.map(|c| c.work_per_s())),
            num(c.map(|c| c.pair_tests as f64 / c.simulated)),
            num(c.map(|c| c.projections as f64 / c.simulated)),
            r.reference.clone(),
            num(t.map(|t| t.max)),
            num(t.map(|t| t.rms)),
            num(r.rel_error()),
            num(s.map(|s| s.strain_max)),
            num(s.map(|s| s.strain_rms)),
            num(s.map(|s| s.penetration_max)),
            num(s.map(|s| s.penetration_mean)),
            num(s.map(|s| s.collider_violation_max)),
            num(s.map(|s| s.anchor_error_max)),
            num(s.map(|s| s.energy_drift)),
            num(s.map(|s| s.momentum_drift)),
            num(s.map(|s| s.residual_speed)),
            num(s.map(|s| s.max_speed)),
            s.map(|s| s.samples.to_string()).unwrap_or_default(),
            note,
        ];
        debug_assert_eq!(cols.len(), COLUMNS.len());
        let line: Vec<String> = cols.iter().map(|c| field(c)).collect();
        let _ = writeln!(out, "{}", line.join(","));
    }
    out
}
