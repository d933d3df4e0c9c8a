//! conformance/README.md's scenario table stays true to the code: one row
//! per scenario, its "degraded twin" column is the scenario's
//! [`Scenario::twin`](particula_conformance::Scenario::twin) and its "must
//! catch" column the labels of its
//! [`Scenario::must_catch`](particula_conformance::Scenario::must_catch)
//! (`—` when none).

use particula_conformance::scenarios;

/// The table's rows: cells split on the unescaped `|`.
fn rows(readme: &str) -> Vec<Vec<String>> {
    readme
        .lines()
        .filter(|l| l.starts_with("| "))
        .map(|l| {
            let mut cells = Vec::new();
            let mut cell = String::new();
            let mut escaped = false;
            for ch in l.trim().chars() {
                match ch {
                    '|' if !escaped => cells.push(std::mem::take(&mut cell).trim().to_string()),
                    _ => cell.push(ch),
                }
                escaped = ch == '\\';
            }
            // Drop the empty cell before the first `|`.
            cells.remove(0);
            cells
        })
        .filter(|c| c.len() == 5)
        .collect()
}

#[test]
fn readme_table_matches_the_scenarios() {
    let readme = include_str!("../README.md");
    let rows = rows(readme);
    let mut problems = Vec::new();
    for s in scenarios::all() {
        let found: Vec<_> = rows.iter().filter(|r| r[0] == s.name).collect();
        let [row] = found.as_slice() else {
            problems.push(format!(
                "{}: {} rows in the table, not 1",
                s.name,
                found.len()
            ));
            continue;
        };
        if row[3] != s.twin {
            problems.push(format!(
                "{}: twin column {:?}, the code says {:?}",
                s.name, row[3], s.twin
            ));
        }
        let labels: Vec<&str> = s.must_catch.iter().map(|d| d.label()).collect();
        let want = if labels.is_empty() {
            "—".to_string()
        } else {
            labels.join(", ")
        };
        if row[4] != want {
            problems.push(format!(
                "{}: must-catch column {:?}, the code says {:?}",
                s.name, row[4], want
            ));
        }
    }
    assert!(
        problems.is_empty(),
        "README table out of date:\n{}",
        problems.join("\n")
    );
}
