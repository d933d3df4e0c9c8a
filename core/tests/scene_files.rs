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
            r#""solver": {"order": "gauss_seidl"}"#,
            "gauss_seidl",
            "gauss_seidel",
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
