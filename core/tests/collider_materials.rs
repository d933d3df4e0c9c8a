//! Per-collider materials (docs/SCENES.md `colliders`, docs/MODEL.md §3.2,
//! §3.3): a collider's own material in files, the builder and validation,
//! and the stages it plans.

use glam::DVec3;
use particula_core::*;

fn floor() -> Collider {
    Collider::Plane {
        point: DVec3::ZERO,
        normal: DVec3::Y,
    }
}

fn wall() -> Collider {
    Collider::Plane {
        point: DVec3::new(-1.0, 0.0, 0.0),
        normal: DVec3::X,
    }
}

const RUBBER: Material = Material {
    static_friction: 0.8,
    kinetic_friction: 0.6,
    restitution: 0.3,
};

/// A particle over a floor and a wall; `floor_material` given to the floor.
fn scene(floor_material: Option<Material>, scene_material: Material) -> Scene {
    let mut b = SceneBuilder::new();
    b.particle(DVec3::new(0.0, 1.0, 0.0), 0.1, 1.0);
    match floor_material {
        Some(m) => b.collider_with_material(floor(), m),
        None => b.collider(floor()),
    };
    b.collider(wall());
    b.material(scene_material);
    b.build()
}

#[test]
fn a_collider_material_is_written_on_the_collider_and_read_back_equal() {
    let s = scene(Some(RUBBER), Material::default());
    assert_eq!(s.collider_materials, vec![Some(RUBBER)]);
    assert_eq!(*s.collider_material(0), RUBBER);
    assert_eq!(*s.collider_material(1), Material::default());
    let text = s.to_json().unwrap();
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    assert_eq!(v["colliders"][0]["material"]["kinetic_friction"], 0.6);
    assert!(v["colliders"][1].get("material").is_none(), "{text}");
    assert!(v.get("material").is_none(), "{text}");
    let back = Scene::from_json_str(&text).unwrap();
    assert_eq!(back, s);
    assert_eq!(back.to_json().unwrap(), text);
    // A material on the second collider only: the first entry is None.
    let mut b = SceneBuilder::new();
    b.particle(DVec3::Y, 0.1, 1.0);
    b.collider(floor()).collider_with_material(wall(), RUBBER);
    let s = b.build();
    assert_eq!(s.collider_materials, vec![None, Some(RUBBER)]);
    assert_eq!(Scene::from_json_str(&s.to_json().unwrap()).unwrap(), s);
}

#[test]
fn a_file_collider_material_takes_defaults_and_refuses_unknown_fields() {
    let text = r#"{"particles": {"positions": [[0, 1, 0]]},
        "colliders": [{"kind": "plane", "point": [0, 0, 0], "normal": [0, 1, 0],
                       "material": {"restitution": 0.5}}]}"#;
    let s = Scene::from_json_str(text).unwrap();
    assert_eq!(
        s.collider_materials,
        vec![Some(Material {
            restitution: 0.5,
            ..Material::default()
        })]
    );
    let bad = text.replace("\"restitution\"", "\"restitutoin\"");
    let e = Scene::from_json_str(&bad).unwrap_err().to_string();
    assert!(e.contains("restitutoin"), "{e}");
    let bad = text.replace("\"material\"", "\"materail\"");
    let e = Scene::from_json_str(&bad).unwrap_err().to_string();
    assert!(e.contains("materail"), "{e}");
}

#[test]
fn bad_collider_coefficients_name_the_collider_field_and_value() {
    let cases = [
        (
            "material.static_friction",
            Material {
                static_friction: f64::NAN,
                ..RUBBER
            },
            "NaN",
        ),
        (
            "material.kinetic_friction",
            Material {
                kinetic_friction: -0.5,
                ..RUBBER
            },
            "-0.5",
        ),
        (
            "material.restitution",
            Material {
                restitution: 1.5,
                ..RUBBER
            },
            "1.5",
        ),
        (
            "material.restitution",
            Material {
                restitution: -0.1,
                ..RUBBER
            },
            "-0.1",
        ),
    ];
    for (field, m, value) in cases {
        let mut s = scene(None, Material::default());
        s.collider_materials = vec![None, Some(m)];
        let e = s.validate().unwrap_err();
        assert_eq!(
            (e.item, e.index, e.field.as_str()),
            (Item::Collider, Some(1), field)
        );
        assert_eq!(e.value, value, "{e}");
        let shown = e.to_string();
        assert!(
            shown.contains("collider 1") && shown.contains(field),
            "{shown}"
        );
    }
    // More entries than colliders.
    let mut s = scene(None, Material::default());
    s.collider_materials = vec![None, None, Some(RUBBER)];
    let e = s.validate().unwrap_err();
    assert_eq!((e.item, e.index), (Item::Collider, Some(2)), "{e}");
}

#[test]
fn restitution_is_planned_iff_some_contact_or_collider_bounces() {
    let bouncy = Material {
        restitution: 0.5,
        ..Material::default()
    };
    let plans = |floor, scene_m| scene(floor, scene_m).validate().unwrap().stages();
    // None anywhere, or a frictional floor only: no restitution.
    assert!(!plans(None, Material::default()).has(Stage::Restitution));
    let sticky = Material::default().with_friction(0.5);
    assert!(!plans(Some(sticky), Material::default()).has(Stage::Restitution));
    // Only the floor bounces.
    assert!(plans(Some(bouncy), Material::default()).has(Stage::Restitution));
    // The scene bounces, the floor overrides with 0, the wall keeps the scene's.
    assert!(plans(Some(Material::default()), bouncy).has(Stage::Restitution));
    // The scene bounces but every collider overrides with 0 and there are
    // no contacts: nothing bounces.
    let mut s = scene(Some(Material::default()), bouncy);
    s.collider_materials = vec![Some(Material::default()), Some(Material::default())];
    assert!(!s.validate().unwrap().stages().has(Stage::Restitution));
    // The same stages with and without an own material equal to nothing.
    assert_eq!(
        plans(None, Material::default()),
        plans(Some(Material::default()), Material::default())
    );
}

#[test]
fn the_model_resolves_each_colliders_coefficients() {
    use particula_core::state::Model;
    let sticky = Material::default().with_friction(0.5);
    // Frictionless everywhere: no per-collider friction list at all.
    let plan = scene(None, Material::default()).validate().unwrap();
    let m = Model::<f64>::new(&plan);
    assert!(m.collider_friction.is_empty() && m.friction.is_none());
    assert_eq!(m.collider_restitution, vec![0.0, 0.0]);
    // The floor's own, the wall the scene's.
    let plan = scene(Some(RUBBER), sticky).validate().unwrap();
    let m = Model::<f64>::new(&plan);
    let f = |k: usize| m.collider_friction[k].map(|f| (f.stat, f.kinetic));
    assert_eq!((f(0), f(1)), (Some((0.8, 0.6)), Some((0.5, 0.5))));
    assert_eq!(m.collider_restitution, vec![0.3, 0.0]);
    // A frictionless floor under a frictional scene.
    let plan = scene(Some(Material::default()), sticky).validate().unwrap();
    let m = Model::<f64>::new(&plan);
    assert_eq!(m.collider_friction[0], None);
    assert!(m.collider_friction[1].is_some());
}
