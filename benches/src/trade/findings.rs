//! The four findings of TRADE.md, computed from the sweep's rows (so they
//! are regenerated with the CSV): (a) the decay of the error with
//! Gauss–Seidel iterations, (b) substeps against iterations at equal
//! sweeps, (c) plain Jacobi, two iterations and averaging on the deep pile,
//! (d) f32 against f64.

use super::scenes::SceneId;
use super::{BackendId, Row};
use particula_core::{GridStrategy, Order, Precision};
use std::fmt::Write as _;

/// The serial, ω = 1, sorted-cells row of `scene` with these knobs.
pub fn find(
    rows: &[Row],
    scene: SceneId,
    order: Order,
    substeps: u32,
    iterations: u32,
    averaging: bool,
    precision: Precision,
) -> Option<&Row> {
    rows.iter().find(|r| {
        let k = &r.spec.knobs;
        r.spec.scene == scene
            && k.backend == BackendId::named("cpu")
            && k.order == order
            && k.substeps == substeps
            && k.iterations == iterations
            && (k.averaging == averaging || order == Order::GaussSeidel)
            && k.precision == precision
            && k.omega == 1.0
            && k.strategy == GridStrategy::SortedCells
    })
}

/// Least-squares line y = a + b x; returns (a, b, R²).
pub fn fit(xs: &[f64], ys: &[f64]) -> (f64, f64, f64) {
    let n = xs.len() as f64;
    let (mx, my) = (xs.iter().sum::<f64>() / n, ys.iter().sum::<f64>() / n);
    let sxy: f64 = xs.iter().zip(ys).map(|(x, y)| (x - mx) * (y - my)).sum();
    let sxx: f64 = xs.iter().map(|x| (x - mx) * (x - mx)).sum();
    let syy: f64 = ys.iter().map(|y| (y - my) * (y - my)).sum();
    let b = sxy / sxx;
    let r2 = if syy > 0.0 {
        sxy * sxy / (sxx * syy)
    } else {
        1.0
    };
    (my - b * mx, b, r2)
}

fn e3(v: Option<f64>) -> String {
    v.map(|v| format!("{v:.3e}")).unwrap_or_else(|| "—".into())
}

fn stab(r: Option<&Row>) -> String {
    match r.map(|r| &r.outcome) {
        Some(super::Outcome::Ran(x)) => x.summary.stability.name().into(),
        Some(super::Outcome::NotRun(_)) => "not run".into(),
        Some(super::Outcome::Failed(_)) => "failed".into(),
        None => "—".into(),
    }
}

/// Finding (a): error against Gauss–Seidel iterations at one substep,
/// with a geometric fit (ln e = a + n ln ρ) and a power fit
/// (ln e = a − p ln n) and their R².
pub fn decay(rows: &[Row], out: &mut String) {
    let _ = writeln!(
        out,
        "### (a) Error against Gauss–Seidel iterations (1 substep)\n"
    );
    for scene in [SceneId::Rope, SceneId::Cloth64] {
        for prec in [Precision::F32, Precision::F64] {
            let pts: Vec<(u32, &Row)> = [1, 2, 4, 8, 16, 32]
                .into_iter()
                .filter_map(|i| {
                    find(rows, scene, Order::GaussSeidel, 1, i, true, prec).map(|r| (i, r))
                })
                .collect();
            if pts.len() < 3 {
                continue;
            }
            let _ = writeln!(
                out,
                "{} ({}): | iterations | strain max | ratio | traj. error / L | ratio |\n|---:|---:|---:|---:|---:|",
                scene.name(),
                prec.name()
            );
            let mut prev: Option<(f64, f64)> = None;
            let (mut ns, mut ls, mut es) = (Vec::new(), Vec::new(), Vec::new());
            for (i, r) in &pts {
                let s = r.result().map(|x| x.summary.strain_max);
                let e = r.rel_error();
                let ratio = |a: Option<f64>, b: Option<f64>| match (a, b) {
                    (Some(a), Some(b)) if b > 0.0 => format!("{:.3}", a / b),
                    _ => "—".into(),
                };
                let _ = writeln!(
                    out,
                    "| {i} | {} | {} | {} | {} |",
                    e3(s),
                    ratio(s, prev.map(|p| p.0)),
                    e3(e),
                    ratio(e, prev.map(|p| p.1)),
                );
                if let Some(s) = s.filter(|s| *s > 0.0) {
                    ns.push(*i as f64);
                    ls.push((*i as f64).ln());
                    es.push(s.ln());
                }
                prev = Some((s.unwrap_or(f64::NAN), e.unwrap_or(f64::NAN)));
            }
            if es.len() >= 3 {
                let (_, b_geo, r2_geo) = fit(&ns, &es);
                let (_, b_pow, r2_pow) = fit(&ls, &es);
                let _ = writeln!(
                    out,
                    "\nstrain fits: geometric ρ = {:.3} per iteration (R² = {:.3}); power law p = {:.2} (strain ∝ n^−p, R² = {:.3})\n",
                    b_geo.exp(),
                    r2_geo,
                    -b_pow,
                    r2_pow
                );
            }
        }
    }
}

/// Finding (b): n substeps of one iteration against one substep of n
/// iterations (the same number of sweeps).
pub fn small_steps(rows: &[Row], out: &mut String) {
    let _ = writeln!(
        out,
        "### (b) n substeps × 1 iteration against 1 substep × n iterations\n\n| scene | order | prec | n | strain n×1 | strain 1×n | error/L n×1 | error/L 1×n | work n×1 / 1×n | ms n×1 / 1×n |\n|---|---|---|---:|---:|---:|---:|---:|---:|---:|"
    );
    for scene in [SceneId::Rope, SceneId::Cloth64, SceneId::Pendulum] {
        for (order, avg) in [(Order::GaussSeidel, true), (Order::Jacobi, true)] {
            for prec in [Precision::F64, Precision::F32] {
                for n in [2, 4, 8, 16] {
                    let (Some(a), Some(b)) = (
                        find(rows, scene, order, n, 1, avg, prec),
                        find(rows, scene, order, 1, n, avg, prec),
                    ) else {
                        continue;
                    };
                    let (Some(ra), Some(rb)) = (a.result(), b.result()) else {
                        continue;
                    };
                    let strain = |r: &particula_core::RunResult| {
                        if scene == SceneId::Pendulum {
                            r.summary.anchor_error_max
                        } else {
                            r.summary.strain_max
                        }
                    };
                    let _ = writeln!(
                        out,
                        "| {} | {} | {} | {n} | {} | {} | {} | {} | {:.2} | {:.2} |",
                        scene.name(),
                        super::order_name(order),
                        prec.name(),
                        e3(Some(strain(ra))),
                        e3(Some(strain(rb))),
                        e3(a.rel_error()),
                        e3(b.rel_error()),
                        ra.cost.work_per_s() / rb.cost.work_per_s(),
                        ra.cost.ms_per_s() / rb.cost.ms_per_s(),
                    );
                }
            }
        }
    }
    let _ = writeln!(
        out,
        "\n(pendulum: the strain columns are the anchor error in m)\n"
    );
}

/// Finding (c): the piles in Jacobi at 4 substeps: one plain iteration,
/// two plain iterations, one and two with averaging.
pub fn piles(rows: &[Row], out: &mut String) {
    let _ = writeln!(
        out,
        "### (c) Piles, Jacobi, 4 substeps\n\n| scene | N | iterations | averaging | stability | penetration max | penetration mean | residual speed (m/s) | energy drift (J/kg) | ms per s |\n|---|---:|---:|---|---|---:|---:|---:|---:|---:|"
    );
    for scene in [
        SceneId::PileDeep,
        SceneId::PileShallow,
        SceneId::GranularBox,
    ] {
        for (i, avg) in [(1, false), (2, false), (1, true), (2, true)] {
            let r = find(rows, scene, Order::Jacobi, 4, i, avg, Precision::F32);
            let res = r.and_then(Row::result);
            let _ = writeln!(
                out,
                "| {} | {} | {i} | {avg} | {} | {} | {} | {} | {} | {} |",
                scene.name(),
                r.map(|r| r.n.to_string()).unwrap_or_default(),
                stab(r),
                e3(res.map(|x| x.summary.penetration_max)),
                e3(res.map(|x| x.summary.penetration_mean)),
                e3(res.map(|x| x.summary.residual_speed)),
                e3(res.map(|x| x.summary.energy_drift)),
                res.map(|x| format!("{:.0}", x.cost.ms_per_s()))
                    .unwrap_or_default(),
            );
        }
    }
    for scene in [
        SceneId::PileDeep,
        SceneId::PileShallow,
        SceneId::GranularBox,
    ] {
        let pen = |i, avg| {
            find(rows, scene, Order::Jacobi, 4, i, avg, Precision::F32)
                .and_then(Row::result)
                .filter(|r| r.summary.stability.is_stable())
                .map(|r| (r.summary.penetration_max, r.summary.penetration_mean))
        };
        if let (Some(a), Some(p)) = (pen(1, true), pen(2, false)) {
            let _ = writeln!(
                out,
                "\n{}: averaging at 1 iteration / plain at 2 iterations: penetration max × {:.2}, mean × {:.2}",
                scene.name(),
                a.0 / p.0,
                a.1 / p.1
            );
        }
    }
    let _ = writeln!(out);
}

/// Finding (d): f32 against f64 at the same settings (Gauss–Seidel): the
/// trajectory error of each against the f64 reference.
pub fn precision(rows: &[Row], out: &mut String) {
    let _ = writeln!(
        out,
        "### (d) f32 against f64 (Gauss–Seidel, serial)\n\n| scene | substeps × iterations | error/L f64 | error/L f32 | f32 / f64 |\n|---|---|---:|---:|---:|"
    );
    for scene in [
        SceneId::Projectile,
        SceneId::Pendulum,
        SceneId::Rope,
        SceneId::Cloth64,
    ] {
        let mut lines: Vec<(f64, String)> = Vec::new();
        for s in [1, 2, 4, 8, 16]
            .into_iter()
            .chain(super::PRECISION_SUBSTEPS)
        {
            for i in [1, 2, 4, 8, 16, 32] {
                let (Some(a), Some(b)) = (
                    find(rows, scene, Order::GaussSeidel, s, i, true, Precision::F64),
                    find(rows, scene, Order::GaussSeidel, s, i, true, Precision::F32),
                ) else {
                    continue;
                };
                let (Some(e64), Some(e32)) = (a.rel_error(), b.rel_error()) else {
                    continue;
                };
                lines.push((
                    e64,
                    format!(
                        "| {} | {s}×{i} | {e64:.3e} | {e32:.3e} | {:.3} |",
                        scene.name(),
                        e32 / e64
                    ),
                ));
            }
        }
        // Most accurate first: f32 matters where the ratio departs from 1.
        lines.sort_by(|a, b| a.0.total_cmp(&b.0));
        for (_, l) in lines.iter().take(8) {
            let _ = writeln!(out, "{l}");
        }
    }
    let _ = writeln!(
        out,
        "\n(the eight most accurate f64 settings of each scene)\n"
    ); // Settings stable in f64 and not in f32.
    let stable = |r: &Row| r.result().is_some_and(|x| x.summary.stability.is_stable());
    let mut split = Vec::new();
    for r in rows
        .iter()
        .filter(|r| r.spec.knobs.precision == Precision::F32)
    {
        let k = r.spec.knobs;
        let f64_twin = super::Knobs {
            precision: Precision::F64,
            ..k
        };
        let twin = rows
            .iter()
            .find(|t| t.spec.scene == r.spec.scene && t.spec.knobs == f64_twin);
        if twin.is_some_and(stable) && r.result().is_some() && !stable(r) {
            split.push(format!(
                "{} {} {} {}×{}: f32 {}, f64 stable",
                r.spec.scene.name(),
                k.backend.name(),
                super::order_name(k.order),
                k.substeps,
                k.iterations,
                stab(Some(r))
            ));
        }
    }
    if !split.is_empty() {
        let _ = writeln!(out, "Stable in f64, not in f32:\n");
        for l in split {
            let _ = writeln!(out, "- {l}");
        }
        let _ = writeln!(out);
    }
}

/// Every finding, as Markdown.
pub fn report(rows: &[Row]) -> String {
    let mut out = String::new();
    decay(rows, &mut out);
    small_steps(rows, &mut out);
    piles(rows, &mut out);
    precision(rows, &mut out);
    out
}
