//! Scene files are strict and round-trip: unknown names are refused with the
//! nearest known one, every parse error has a position, non-finite numbers
//! are refused when writing as when reading, and a scene written and read
//! back is equal.

use glam::DVec3;
use particula_core::*;

const PARTICLES: &str = r#""particles": {"positions": [[0, 0, 0]], "radius": {"uniform": 0.5}, "inv_mass": {"uniform": 1}}"#;

#[test]
fn unknown_names_are_refused_with_the_nearest_known_one() {
    // (what is misspelt, JSON after the particles, unknown, nearest)
    let cases = [
        (
            "solver field",
            r#""solver": {"dt": 0.01, "substep": 4}"#,
            "substep",
            "substeps",
        ),
        ("top-level field", r#""solvr": {}"#, "solvr", "solver"),
        (
            "forces field",
            r#""forces": {"gravity": [0, -9.81, 0], "dampng": 1}"#,
            "dampng",
            "damping",
        ),
        (
            "collider field",
            r#""colliders": [{"kind": "plane", "point": [0, 0, 0], "nromal": [0, 1, 0]}]"#,
            "nromal",
            "normal",
        ),
        (
            "guide shape field",
            r#""guides": [{"particle": 0, "shape": {"kind": "line", "point": [0, 0, 0], "dir": [1, 0, 0]}}]"#,
            "dir",
            "direction",
        ),
        (
            "bar field",
            r#""bars": [{"a": 0, "b": 0, "lenght": 1}]"#,
            "lenght",
            "length",
        ),
        (
            "order variant",
            r#""solver": {"order": "gauss-seidl"}"#,
            "gauss-seidl",
            "gauss-seidel",
        ),
        (
            "collider kind",
            r#""colliders": [{"kind": "spher", "center": [0, 0, 0], "radius": 1, "side": "inside"}]"#,
            "spher",
            "sphere",
        ),
    ];
    for (name, rest, unknown, nearest) in cases {
        let text = format!("{{{PARTICLES},\n {rest}}}");
        let e = Scene::from_json_str(&text).expect_err(name);
        let LoadError::Parse {
            line,
            column,
            message,
            nearest: hint,
            ..
        } = &e
        else {
            panic!("{name}: {e}")
        };
        assert_eq!(hint.as_deref(), Some(nearest), "{name}: {e}");
        assert!(
            message.starts_with(&format!("`{unknown}`, expected `{nearest}`"))
                || message.contains(&format!("`{unknown}`, expected `{nearest}`")),
            "{name}: {message}"
        );
        assert_eq!(*line, 2, "{name}: the error is on the second line");
        assert!(*column > 1, "{name}");
    }
    // A right spelling still parses (the strictness is not over-broad).
    let solver = r#""solver": {"dt": 0.01, "substeps": 4, "iterations": 2, "order": "jacobi",
        "omega": 1, "averaging": true, "precision": "f32"}"#;
    let text = format!("{{{PARTICLES}, {solver}}}");
    assert_eq!(
        Scene::from_json_str(&text).unwrap().solver.substeps,
        Some(4)
    );
}

#[test]
fn non_utf8_files_say_the_byte_offset() {
    let mut bytes = format!("{{\n  {PARTICLES}\n}}").into_bytes();
    bytes.insert(5, 0xff);
    let path = std::env::temp_dir().join(format!("particula-bad-utf8-{}.json", std::process::id()));
    std::fs::write(&path, &bytes).unwrap();
    let e = Scene::from_json_file(&path).unwrap_err();
    std::fs::remove_file(&path).unwrap();
    match e {
        LoadError::Encoding {
            offset,
            line,
            column,
            ref origin,
        } => {
            assert_eq!((offset, line, column), (5, 2, 4), "{e}");
            assert!(origin.contains("particula-bad-utf8"));
        }
        other => panic!("{other}"),
    }
}

#[test]
fn every_parse_error_has_a_position() {
    let cases = [
        "",
        "{",
        "{\"particles\": 3}",
        "[1, 2]",
        "{\"particles\": {\"positions\": [[0, 0]], \"radius\": {\"uniform\": 1}, \"inv_mass\": {\"uniform\": 1}}}",
        "{\"particles\": {\"positions\": [[1e400, 0, 0]], \"radius\": {\"uniform\": 1}, \"inv_mass\": {\"uniform\": 1}}}",
        "{\"particles\": {\"positions\": [[NaN, 0, 0]], \"radius\": {\"uniform\": 1}, \"inv_mass\": {\"uniform\": 1}}}",
        "{\"particles\": {\"positions\": [[null, 0, 0]], \"radius\": {\"uniform\": 1}, \"inv_mass\": {\"uniform\": 1}}}",
    ];
    for text in cases {
        match Scene::from_json_str(text) {
            Err(LoadError::Parse { line, .. }) => assert!(line >= 1, "{text}"),
            other => panic!("{text}: {other:?}"),
        }
    }
}

/// A scene using every field and every shape.
fn everything() -> Scene {
    let mut s = scenes::demo();
    s.guides.insert(
        0,
        Guide {
            particle: 0,
            shape: GuideShape::Polyline {
                points: vec![DVec3::ZERO, DVec3::X, DVec3::new(0.1, 0.2, 0.3)],
                closed: true,
            },
            distance: 0.25,
        },
    );
    s.guides.push(Guide {
        particle: 1,
        shape: GuideShape::Segment {
            a: DVec3::ZERO,
            b: DVec3::new(1.0 / 3.0, 0.0, 0.0),
        },
        distance: 0.0,
    });
    s.bars.push(Bar {
        a: 0,
        b: 1,
        length: Some(std::f64::consts::PI),
    });
    s.collisions.cell_size = CellSize::Fixed(3.0);
    s.particles.velocities = (0..s.len()).map(|i| DVec3::splat(i as f64 * 0.1)).collect();
    s.particles.inv_mass =
        Attribute::PerParticle((0..s.len()).map(|i| 1.0 / (1.0 + i as f64)).collect());
    s.solver.precision = Precision::F64;
    s
}

#[test]
fn scenes_written_and_read_back_are_equal() {
    let mut scenes = vec![
        ("demo + every shape".to_string(), everything()),
        (
            "granular_box".into(),
            scenes::granular_box(64, GridStrategy::MultiCell),
        ),
        ("cloth".into(), scenes::cloth(6)),
        ("rope".into(), scenes::rope(10, 4)),
        ("empty".into(), Scene::default()),
    ];
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenes");
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "json") {
            scenes.push((
                path.display().to_string(),
                Scene::from_json_file(&path).unwrap(),
            ));
        }
    }
    assert!(scenes.len() >= 8, "the files in scenes/ were not found");
    for (name, s) in scenes {
        let text = s.to_json().unwrap();
        let back = Scene::from_json_str(&text).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(back, s, "{name}");
        // And the writer is stable: the text read back writes the same text.
        assert_eq!(back.to_json().unwrap(), text, "{name}");
    }
}

#[test]
fn non_finite_values_are_refused_when_writing() {
    type Case = (
        &'static str,
        fn(&mut Scene),
        Item,
        Option<usize>,
        &'static str,
    );
    let cases: Vec<Case> = vec![
        (
            "position",
            |s| s.particles.positions[3].z = f64::NAN,
            Item::Particle,
            Some(3),
            "position",
        ),
        (
            "velocity",
            |s| s.particles.velocities[1].x = f64::INFINITY,
            Item::Particle,
            Some(1),
            "velocity",
        ),
        (
            "inverse mass",
            |s| s.particles.inv_mass = Attribute::PerParticle(vec![f64::NAN; s.len()]),
            Item::Particle,
            Some(0),
            "inv_mass",
        ),
        (
            "radius",
            |s| s.particles.radius = Attribute::Uniform(f64::NEG_INFINITY),
            Item::Particle,
            None,
            "radius",
        ),
        (
            "bar length",
            |s| s.bars[0].length = Some(f64::NAN),
            Item::Bar,
            Some(0),
            "length",
        ),
        (
            "anchor point",
            |s| s.anchors[0].point.y = f64::NAN,
            Item::Anchor,
            Some(0),
            "point",
        ),
        (
            "guide distance",
            |s| s.guides[0].distance = f64::INFINITY,
            Item::Guide,
            Some(0),
            "distance",
        ),
        (
            "polyline point",
            |s| {
                if let GuideShape::Polyline { points, .. } = &mut s.guides[0].shape {
                    points[2].x = f64::NAN;
                }
            },
            Item::Guide,
            Some(0),
            "shape.points",
        ),
        (
            "gravity",
            |s| s.forces.gravity.x = f64::NAN,
            Item::Forces,
            None,
            "gravity",
        ),
        (
            "damping",
            |s| s.forces.damping = f64::NAN,
            Item::Forces,
            None,
            "damping",
        ),
        (
            "cell size",
            |s| s.collisions.cell_size = CellSize::Fixed(f64::INFINITY),
            Item::Collisions,
            None,
            "cell_size",
        ),
        ("dt", |s| s.solver.dt = f64::NAN, Item::Solver, None, "dt"),
        (
            "omega",
            |s| s.solver.omega = f64::INFINITY,
            Item::Solver,
            None,
            "omega",
        ),
    ];
    assert!(everything().to_json().is_ok());
    for (name, break_it, item, index, field) in cases {
        let mut s = everything();
        break_it(&mut s);
        let e = s.to_json().expect_err(name);
        assert_eq!(
            (e.item, e.index, e.field.as_str()),
            (item, index, field),
            "{name}: {e}"
        );
    }
    // Each guide and collider shape reports its own field.
    let mut s = everything();
    for c in &mut s.colliders {
        match c {
            Collider::Sphere { radius, .. } | Collider::Capsule { radius, .. } => {
                *radius = f64::NAN
            }
            Collider::Plane { normal, .. } => normal.x = f64::NAN,
            Collider::Box { min, .. } => min.x = f64::NAN,
        }
    }
    let e = s.to_json().unwrap_err();
    assert_eq!((e.item, e.index), (Item::Collider, Some(0)), "{e}");
}

fn parse(text: &str) -> Scene {
    Scene::from_json_str(text).unwrap_or_else(|e| panic!("{text}: {e}"))
}

#[test]
fn partial_sections_and_bare_values_take_the_documented_defaults() {
    // A uniform radius as a number; inverse mass, velocities, forces and
    // solver left out; a collisions section with one field.
    let s = parse(
        r#"{"particles": {"positions": [[0, 0, 0], [1, 0, 0]], "radius": 0.25},
            "collisions": {"enabled": true}}"#,
    );
    assert_eq!(s.particles.radius, Attribute::Uniform(0.25));
    assert_eq!(s.particles.inv_mass, Attribute::Uniform(1.0));
    assert!(s.particles.velocities.is_empty());
    assert_eq!(s.forces, Forces::default());
    assert_eq!(s.solver, Solver::default());
    assert_eq!(s.collisions, Collisions::in_file());
    // A per-particle list is a list; the tagged forms of older files too.
    let s = parse(r#"{"particles": {"positions": [[0, 0, 0], [1, 0, 0]], "radius": [0.1, 0.2]}}"#);
    assert_eq!(s.particles.radius, Attribute::PerParticle(vec![0.1, 0.2]));
    let s = parse(r#"{"particles": {"positions": [[0, 0, 0]], "radius": {"uniform": 0.3}}}"#);
    assert_eq!(s.particles.radius, Attribute::Uniform(0.3));
    // Leaving collisions out means contacts on (a granular file collides);
    // `"enabled": false` turns them off; other fields keep their defaults.
    let grains = r#""particles": {"positions": [[0, 0, 0], [0.5, 0, 0]], "radius": 0.5}"#;
    let s = parse(&format!("{{{grains}}}"));
    assert!(s.collisions.enabled);
    let p = s.validate().unwrap();
    assert!(p.stages().has(Stage::Contacts), "{:?}", p.stages());
    let s = parse(&format!(
        r#"{{{grains}, "collisions": {{"enabled": false}}}}"#
    ));
    assert!(!s.collisions.enabled);
    assert!(!s.validate().unwrap().stages().has(Stage::Contacts));
    let s = parse(&format!(
        r#"{{{grains}, "collisions": {{"cell_size": 2}}, "solver": {{"substeps": 4}}}}"#
    ));
    assert!(s.collisions.enabled);
    assert_eq!(s.collisions.cell_size, CellSize::Fixed(2.0));
    assert_eq!(s.solver.substeps, Some(4));
    assert_eq!(s.solver.iterations, Solver::default().iterations);
    // A wrong type says what was expected.
    let e = Scene::from_json_str(r#"{"particles": {"positions": [], "radius": "big"}}"#)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("a number (one value for every particle) or a list of numbers"),
        "{e}"
    );
    let e = Scene::from_json_str(r#"{"collisions": {"cell_size": "large"}}"#)
        .unwrap_err()
        .to_string();
    assert!(e.contains("`large`") && e.contains("auto"), "{e}");
}

#[test]
fn each_option_has_one_name_in_files_messages_and_display() {
    let json = |v: &dyn erased::Ser| v.json();
    for o in Order::ALL.into_iter().chain([Order::Auto]) {
        assert_eq!(json(&o), format!("\"{}\"", o.name()));
        assert_eq!(o.to_string(), o.name());
        let back: Order = serde_json::from_str(&json(&o)).unwrap();
        assert_eq!(back, o);
    }
    for g in GridStrategy::ALL {
        assert_eq!(json(&g), format!("\"{}\"", g.name()));
        assert_eq!(g.to_string(), g.name());
    }
    assert_eq!(Order::GaussSeidel.name(), "gauss-seidel");
    assert_eq!(GridStrategy::MultiCell.name(), "multi");
    // The other spellings are read as aliases.
    for (alias, want) in [
        ("gauss_seidel", Order::GaussSeidel),
        ("GaussSeidel", Order::GaussSeidel),
        ("colored", Order::Coloured),
    ] {
        let o: Order = serde_json::from_str(&format!("\"{alias}\"")).unwrap();
        assert_eq!(o, want, "{alias}");
    }
    for (alias, want) in [
        ("multi_cell", GridStrategy::MultiCell),
        ("multi-cell", GridStrategy::MultiCell),
        ("MultiCell", GridStrategy::MultiCell),
        ("sorted_cells", GridStrategy::SortedCells),
        ("linked_cells", GridStrategy::LinkedCells),
    ] {
        let g: GridStrategy = serde_json::from_str(&format!("\"{alias}\"")).unwrap();
        assert_eq!(g, want, "{alias}");
    }
    // Errors print vectors as files write them, not as `DVec3(0.0, 2.0, 2.0)`.
    let e = parse(
        r#"{"particles": {"positions": [[0, 1, 0]]},
            "colliders": [{"kind": "plane", "point": [0, 2, 2], "normal": [0, 0, 0]}]}"#,
    )
    .validate()
    .unwrap_err()
    .to_string();
    assert!(e.contains("[0, 0, 0]") && !e.contains("DVec3"), "{e}");
    assert_eq!(
        particula_core::scene_file::file_style("DVec3(0.0, 2.5, -1.0) and GaussSeidel"),
        "[0, 2.5, -1] and gauss-seidel"
    );
}

/// `serde_json::to_string` behind a trait object, for the loop above.
mod erased {
    pub trait Ser {
        fn json(&self) -> String;
    }
    impl<T: serde::Serialize> Ser for T {
        fn json(&self) -> String {
            serde_json::to_string(self).unwrap()
        }
    }
}

#[test]
fn generators_expand_exactly_as_the_builder_does() {
    // A cloth pinned at two corners, a rope, a block and a random fill, in
    // one file, against the same builder calls.
    let s = parse(
        r#"{
      "particles": {"positions": [[9, 9, 9]], "radius": 0.3},
      "generators": [
        {"kind": "cloth", "name": "sheet", "origin": [0, 2, 0], "u": [0.1, 0, 0], "v": [0, 0, 0.1],
         "counts": [5, 4], "radius": 0.04},
        {"kind": "rope", "name": "rope", "start": [0, 3, 0], "end": [1, 3, 0], "links": 10,
         "pin_start": true},
        {"kind": "block", "min": [2, 0, 2], "counts": [3, 2, 4], "spacing": 0.5, "radius": 0.2,
         "inv_mass": 2},
        {"kind": "random", "min": [0, 0, 0], "max": [1, 1, 1], "count": 7, "radius": [0.1, 0.2],
         "seed": 3}
      ],
      "pin": [{"of": "sheet", "part": "u0v1"}, {"of": "sheet", "part": "u1v1"}],
      "collisions": {"enabled": false}
    }"#,
    );
    let mut b = SceneBuilder::new();
    b.particle(DVec3::splat(9.0), 0.3, 1.0);
    let sheet = b.cloth(
        DVec3::new(0.0, 2.0, 0.0),
        DVec3::new(0.1, 0.0, 0.0),
        DVec3::new(0.0, 0.0, 0.1),
        5,
        4,
        0.04,
        1.0,
        true,
    );
    // Default rope radius: 0.4 × the link length.
    b.rope(
        DVec3::new(0.0, 3.0, 0.0),
        DVec3::new(1.0, 3.0, 0.0),
        10,
        0.4 * 1.0 / 10.0,
        1.0,
        true,
    );
    // The block fills x fastest, then z, then y.
    for y in 0..2 {
        for z in 0..4 {
            for x in 0..3 {
                b.particle(
                    DVec3::new(x as f64, y as f64, z as f64) * 0.5 + DVec3::new(2.0, 0.0, 2.0),
                    0.2,
                    2.0,
                );
            }
        }
    }
    b.random_fill(DVec3::ZERO, DVec3::ONE, 7, (0.1, 0.2), 1.0, 3);
    b.pin(sheet.start + 3 * 5);
    b.pin(sheet.start + 3 * 5 + 4);
    assert_eq!(s, b.build());
    // The rope's radius default is what the docs say (a bug here would
    // have passed above only with the same mistake in the reference).
    assert!((s.particles.radius.get(21) - 0.04).abs() < 1e-15);
}

#[test]
fn the_granular_box_block_is_the_benchmark_pile() {
    // The pile the benches measured before it became a `block` generator:
    // layers along y, x fastest, jitter 0.01 in x and z from seed 0x5eed.
    for n in [7u32, 1234, 4096] {
        let (r, spacing) = (0.5, 1.02);
        let side = ((n as f64).cbrt() * 2.0).ceil().max(1.0) as u32;
        let layers = n.div_ceil(side * side).max(1);
        let mut rng = particula_core::rng::SplitMix64::new(0x5eed);
        let mut want = Vec::new();
        'fill: for y in 0..layers {
            for z in 0..side {
                for x in 0..side {
                    if want.len() == n as usize {
                        break 'fill;
                    }
                    let jitter = DVec3::new(rng.range(-0.01, 0.01), 0.0, rng.range(-0.01, 0.01));
                    want.push(
                        DVec3::new(x as f64, y as f64, z as f64) * spacing
                            + DVec3::splat(r + 0.01)
                            + jitter,
                    );
                }
            }
        }
        let s = scenes::granular_box(n, GridStrategy::SortedCells);
        assert_eq!(s.particles.positions, want, "n = {n}");
    }
}

#[test]
fn selectors_pick_indices_ranges_parts_and_regions() {
    let head = r#""generators": [
        {"kind": "particles", "name": "row", "positions": [[0, 0, 0], [1, 0, 0], [2, 0, 0], [3, 0, 0]], "radius": 0.1},
        {"kind": "cloth", "name": "sheet", "origin": [0, 5, 0], "u": [1, 0, 0], "v": [0, 0, 1], "counts": [3, 2]},
        {"kind": "chain", "name": "chain", "start": [0, 9, 0], "end": [0, 8, 0], "links": 2}
      ], "collisions": {"enabled": false}"#;
    let pinned = |rest: &str| -> Vec<usize> {
        let s = parse(&format!("{{{head}, {rest}}}"));
        s.validate().unwrap_or_else(|e| panic!("{rest}: {e}"));
        (0..s.len())
            .filter(|&i| s.particles.inv_mass.get(i) == 0.0)
            .collect()
    };
    // Particles: row 0..4, sheet 4..10 ((i, j) = 4 + 3j + i), chain 10..13.
    assert_eq!(pinned(r#""pin": [2, {"indices": [0, 3]}]"#), [0, 2, 3]);
    assert_eq!(pinned(r#""pin": [{"range": [1, 3]}]"#), [1, 2]);
    assert_eq!(pinned(r#""pin": [{"of": "sheet", "part": "u1v0"}]"#), [6]);
    assert_eq!(
        pinned(r#""pin": [{"of": "sheet", "part": "v1"}]"#),
        [7, 8, 9]
    );
    assert_eq!(pinned(r#""pin": [{"of": "sheet", "part": "u0"}]"#), [4, 7]);
    assert_eq!(pinned(r#""pin": [{"of": "chain", "part": "end"}]"#), [12]);
    assert_eq!(pinned(r#""pin": [{"of": "row"}]"#), [0, 1, 2, 3]);
    assert_eq!(
        pinned(r#""pin": [{"region": {"min": [0.5, -1, -1], "max": [2, 1, 1]}}]"#),
        [1, 2]
    );
    // `set` gives per-particle values; `pin` applies after it.
    let s = parse(&format!(
        r#"{{{head}, "set": [{{"select": {{"of": "row"}}, "inv_mass": 0.5, "velocity": [0, 1, 0]}},
                        {{"select": 1, "radius": 0.2}}], "pin": [3]}}"#
    ));
    assert_eq!(s.particles.inv_mass.get(0), 0.5);
    assert_eq!(s.particles.inv_mass.get(3), 0.0);
    assert_eq!(s.particles.inv_mass.get(4), 1.0);
    assert_eq!(s.particles.radius.get(1), 0.2);
    assert_eq!(s.particles.velocities[2], DVec3::Y);
    assert!(s.particles.velocities[5] == DVec3::ZERO);
    // Mistakes name the entry, the field and what would be right.
    let refused = |rest: &str| -> String {
        let s = parse(&format!("{{{head}, {rest}}}"));
        s.validate().expect_err(rest).to_string()
    };
    let e = refused(r#""pin": [0, {"of": "shet"}]"#);
    assert!(e.contains("pin[1].of") && e.contains("sheet, chain"), "{e}");
    let e = refused(r#""pin": [{"of": "sheet", "part": "corner"}]"#);
    assert!(e.contains("pin[0].part") && e.contains("u1v1"), "{e}");
    let e = refused(r#""pin": [13]"#);
    assert!(e.contains("pin[0]") && e.contains("13 particles"), "{e}");
    let e = refused(r#""pin": [{"range": [2, 20]}]"#);
    assert!(e.contains("pin[0].range") && e.contains("[2, 20]"), "{e}");
    let e = refused(r#""set": [{"select": {"indices": [1], "range": [0, 1]}, "radius": 1}]"#);
    assert!(
        e.contains("set[0].select") && e.contains("exactly one"),
        "{e}"
    );
    let e =
        refused(r#""particles": {"positions": [[0, 0, 0], [1, 1, 1]], "radius": [0.1, 0.2, 0.3]}"#);
    assert!(
        e.contains("particles.radius") && e.contains("3 values for 2"),
        "{e}"
    );
}

#[test]
fn every_file_under_scenes_is_the_builtin_of_its_name() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenes");
    let mut seen = Vec::new();
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_none_or(|e| e != "json") {
            continue;
        }
        let name = path.file_stem().unwrap().to_string_lossy().into_owned();
        let regen = "regenerate with `particula scenes --write scenes --force`";
        let file = Scene::from_json_file(&path).unwrap();
        let builtin = scenes::builtin(&name)
            .unwrap_or_else(|| panic!("{}: no built-in of this name", path.display()));
        // The same particles, constraints and settings after expansion.
        assert_eq!(file, builtin, "{name}: {regen}");
        // And the file is exactly what `scenes --write` writes now.
        let text = std::fs::read_to_string(&path).unwrap();
        assert_eq!(
            text,
            scenes::builtin_file(&name).unwrap().to_json(),
            "{name}: {regen}"
        );
        seen.push(name);
    }
    seen.sort();
    let mut names: Vec<String> = scenes::BUILTINS.iter().map(|b| b.0.to_string()).collect();
    names.sort();
    assert_eq!(seen, names, "one file per built-in");
    // The compact form: the 4 096-grain box is a generator, not a list.
    let text = std::fs::read_to_string(dir.join("granular_box.json")).unwrap();
    assert!(text.lines().count() < 40, "{text}");
}
