//! docs/SCENES.md cannot drift from the code: every JSON example on the
//! page is read from it (as CommonMark), must be a complete file of under
//! 40 lines, parse, validate and equal — particle for particle, bar for bar,
//! setting for setting — the scene the builder calls below make (or the
//! standard scene it names). Then `particula validate` and `particula run
//! --steps 10` run on the file and on that reference, and the runs must
//! reach the same state (same hash) with the same figures.

use particula::glam::{DVec3, UVec3};
use particula::{
    scenes, Collider, Collisions, GridStrategy, GuideShape, Material, Scene, SceneBuilder, Side,
};
use pulldown_cmark::{CodeBlockKind, Event, Parser, Tag, TagEnd};
use std::path::Path;
use std::process::Command;

/// `(example name, JSON)` of every ```` ```json example=NAME ```` block.
fn examples(md: &str) -> Vec<(String, String)> {
    let mut out = Vec::new();
    let mut current: Option<(String, String)> = None;
    for ev in Parser::new(md) {
        match ev {
            Event::Start(Tag::CodeBlock(CodeBlockKind::Fenced(info))) => {
                let mut words = info.split_whitespace();
                if words.next() == Some("json") {
                    let name = words
                        .find_map(|w| w.strip_prefix("example="))
                        .unwrap_or_else(|| panic!("a JSON block without `example=NAME`: {info}"));
                    current = Some((name.to_string(), String::new()));
                }
            }
            Event::Text(t) => {
                if let Some((_, text)) = current.as_mut() {
                    text.push_str(&t);
                }
            }
            Event::End(TagEnd::CodeBlock) => out.extend(current.take()),
            _ => {}
        }
    }
    out
}

fn floor() -> Collider {
    Collider::Plane {
        point: DVec3::ZERO,
        normal: DVec3::Y,
    }
}

/// The scene each example must be, built without the file layer.
fn reference(name: &str) -> Scene {
    let on = Collisions::in_file().strategy;
    let mut b = SceneBuilder::new();
    match name {
        "ball" => {
            b.particle(DVec3::Y, 0.1, 1.0);
            b.collider(floor());
            b.collisions(on);
        }
        "rubber_floor" => {
            // The file's block generator fills x fastest, then z, then y
            // (the layers from the floor up).
            for (y, z, x) in
                (0..3).flat_map(|y| (0..3).flat_map(move |z| (0..3).map(move |x| (y, z, x))))
            {
                b.particle(DVec3::new(x as f64, y as f64, z as f64) + 0.5, 0.5, 1.0);
            }
            let rubber = Material {
                static_friction: 0.8,
                kinetic_friction: 0.6,
                restitution: 0.3,
            };
            b.collider_with_material(floor(), rubber);
            b.collider(Collider::Plane {
                point: DVec3::new(-1.0, 0.0, 0.0),
                normal: DVec3::X,
            });
            b.collisions(on);
        }
        "granular_box_20000" => return scenes::granular_box(20_000, GridStrategy::SortedCells),
        "cloth_on_sphere" => {
            let r = b.cloth(
                DVec3::new(-0.95, 1.6, -0.95),
                DVec3::new(0.1, 0.0, 0.0),
                DVec3::new(0.0, 0.0, 0.1),
                20,
                20,
                0.04,
                1.0,
                true,
            );
            b.pin(r.start).pin(r.start + 19);
            b.collider(Collider::Sphere {
                center: DVec3::new(0.0, 0.6, 0.0),
                radius: 0.6,
                side: Side::Outside,
            });
            b.collider(floor());
            b.collisions(on).damping(0.995);
            b.solver().substeps = Some(2);
            b.solver().iterations = Some(12);
        }
        "chain_from_anchor" => {
            // Default radius: 0.4 × the 0.1 m link.
            let r = b.rope(
                DVec3::new(0.0, 2.0, 0.0),
                DVec3::new(2.0, 2.0, 0.0),
                20,
                0.4 * 2.0 / 20.0,
                1.0,
                false,
            );
            b.anchor(r.start, DVec3::new(0.0, 2.2, 0.0));
            b.collider(floor());
            b.collisions(on);
            b.solver().substeps = Some(2);
            b.solver().iterations = Some(16);
        }
        "bead_on_guide" => {
            let a = b.particle(DVec3::new(1.0, 1.2, 0.0), 0.1, 1.0);
            let c = b.particle(DVec3::new(0.0, 2.0, 1.0), 0.1, 1.0);
            b.guide(
                a,
                GuideShape::Circle {
                    center: DVec3::new(0.0, 1.2, 0.0),
                    normal: DVec3::Z,
                    radius: 1.0,
                },
                0.0,
            );
            b.guide(
                c,
                GuideShape::Line {
                    point: DVec3::new(0.0, 2.0, 1.0),
                    direction: DVec3::new(1.0, -0.5, 0.0),
                },
                0.0,
            );
            b.solver().substeps = Some(4);
        }
        "kinematic_paddle" => {
            // The paddle: radius half the spacing, pinned.
            let paddle = b.block(DVec3::ZERO, UVec3::new(12, 1, 4), 0.2, 0.1, 0.0);
            // Grains filled x fastest, then z, then y, with their jitter.
            let grains = b.lattice(&particula::builder::Lattice {
                min: DVec3::new(0.3, 0.5, 0.1),
                counts: UVec3::new(6, 4, 2),
                spacing: 0.25,
                radius: 0.1,
                inv_mass: 1.0,
                jitter: DVec3::new(0.01, 0.0, 0.01),
                seed: 7,
                count: None,
            });
            assert_eq!(paddle.len(), 48);
            for i in grains {
                let x = b.position(i).unwrap();
                if x.cmpge(DVec3::new(0.0, 1.0, 0.0)).all()
                    && x.cmple(DVec3::new(1.0, 2.0, 1.0)).all()
                {
                    b.inv_mass(i, 0.25);
                }
            }
            b.collisions(on);
            b.solver().substeps = Some(2);
            b.solver().iterations = Some(8);
        }
        other => panic!("docs/SCENES.md has an example `{other}` this test does not know"),
    }
    b.build()
}

fn particula(args: &[&str]) -> (bool, String, String) {
    let o = Command::new(env!("CARGO_BIN_EXE_particula"))
        .args(args)
        .output()
        .expect("the binary runs");
    (
        o.status.success(),
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

fn run_json(file: &Path) -> serde_json::Value {
    let f = file.to_str().unwrap();
    let (ok, out, err) = particula(&["run", f, "--steps", "10", "--backend", "cpu", "--json"]);
    assert!(ok, "{f}: {err}");
    serde_json::from_str(out.trim()).unwrap_or_else(|e| panic!("{f}: {e}: {out}"))
}

#[test]
fn every_example_in_scenes_md_is_the_scene_it_describes() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let md = std::fs::read_to_string(root.join("docs/SCENES.md")).unwrap();
    let found = examples(&md);
    let names: Vec<&str> = found.iter().map(|e| e.0.as_str()).collect();
    for want in [
        "granular_box_20000",
        "cloth_on_sphere",
        "chain_from_anchor",
        "bead_on_guide",
        "kinematic_paddle",
        "rubber_floor",
    ] {
        assert!(
            names.contains(&want),
            "SCENES.md lost the example {want}: {names:?}"
        );
    }
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("scenes_doc");
    std::fs::create_dir_all(&dir).unwrap();
    for (name, text) in &found {
        let lines = text.lines().count();
        assert!(lines < 40, "{name}: {lines} lines");
        let scene = Scene::from_json_str(text).unwrap_or_else(|e| panic!("{name}: {e}"));
        scene.validate().unwrap_or_else(|e| panic!("{name}: {e}"));
        let want = reference(name);
        assert_eq!(
            scene, want,
            "{name}: the file is not the scene it describes"
        );

        let file = dir.join(format!("{name}.json"));
        std::fs::write(&file, text).unwrap();
        let f = file.to_str().unwrap();
        let (ok, out, err) = particula(&["validate", f]);
        assert!(ok, "{name}: {err}");
        assert!(
            out.contains(&format!("valid — {}", count(want.len()))),
            "{name}: {out}"
        );

        // Run the file and the reference, written by the library in its
        // explicit form: the same figures and the same final state.
        let explicit = dir.join(format!("{name}.reference.json"));
        std::fs::write(&explicit, want.to_json().unwrap()).unwrap();
        let (a, b) = (run_json(&file), run_json(&explicit));
        assert_eq!(a["particles"], want.len(), "{name}");
        assert_eq!(a["finite"], true, "{name}");
        for k in [
            "particles",
            "stages_run",
            "max_strain",
            "max_penetration",
            "energy_end",
            "state_hash",
        ] {
            assert_eq!(a[k], b[k], "{name}: {k}");
        }
    }
    // The comparison bites: the cloth pinned at the wrong corner is not
    // the scene the page describes.
    let (_, cloth) = found.iter().find(|e| e.0 == "cloth_on_sphere").unwrap();
    let wrong = Scene::from_json_str(&cloth.replace("u1v0", "u1v1")).unwrap();
    assert_ne!(wrong, reference("cloth_on_sphere"));
}

fn count(n: usize) -> String {
    if n == 1 {
        "1 particle".into()
    } else {
        format!("{n} particles")
    }
}

#[test]
fn the_example_reader_finds_blocks_and_refuses_unnamed_ones() {
    let md = "text\n\n```json example=a\n{}\n```\n\n```rust\nfn x() {}\n```\n";
    assert_eq!(examples(md), [("a".to_string(), "{}\n".to_string())]);
    let unnamed = std::panic::catch_unwind(|| examples("```json\n{}\n```\n"));
    assert!(
        unnamed.is_err(),
        "a JSON block without a name must fail the test"
    );
}
