//! Per-collider materials (docs/MODEL.md §3.2–§3.3) on the CPU backends:
//! each collider's coefficients come from one definition in core
//! (`Model::collider_friction`, `collider_restitution`), so a collider
//! whose own material equals the scene's runs the scene's bits, one whose
//! own material is zero runs the frictionless collider, and rayon is
//! bit-identical to serial with colliders of different materials.

mod common;
use common::*;
use particula_core::{scenes, Material, Order, Scene, Stage};
use particula_cpu::CpuBackend;
use particula_rayon::RayonBackend;

const ROUGH: Material = Material {
    static_friction: 0.6,
    kinetic_friction: 0.4,
    restitution: 0.3,
};

/// The cloth on a sphere over a floor, `order`, scene material `m`, and
/// each collider's own `own[k]`.
fn cloth(order: Order, m: Material, own: &[Option<Material>]) -> Scene {
    let mut s = scenes::cloth_sphere(12);
    s.solver.order = order;
    s.material = m;
    s.collider_materials = own.to_vec();
    s
}

fn bits(a: &Scene, b: &Scene, what: &str) {
    let (xa, da, _) = run::<CpuBackend>(&plan(a), 30);
    let (xb, db, _) = run::<CpuBackend>(&plan(b), 30);
    assert!(
        same_bits(&xa, &xb) && same_bits(&da, &db),
        "{what}: {:e} m",
        max_diff(&xa, &xb)
    );
}

#[test]
fn an_own_material_equal_to_the_scenes_runs_the_scenes_bits() {
    // Particle contacts off where the scenes' contact materials differ,
    // so that only the colliders' coefficients are compared.
    let no_contacts = |mut s: Scene| {
        s.collisions.enabled = false;
        s
    };
    for order in [Order::GaussSeidel, Order::Jacobi, Order::Coloured] {
        let scene_wide = cloth(order, ROUGH, &[]);
        let own = cloth(order, ROUGH, &[Some(ROUGH), Some(ROUGH)]);
        bits(&scene_wide, &own, &format!("{order}: own = scene's"));
        // The same coefficients given only to the colliders.
        let only_colliders = no_contacts(cloth(order, Material::default(), &[Some(ROUGH); 2]));
        assert!(plan(&only_colliders).stages().has(Stage::Restitution));
        let what = format!("{order}: colliders only");
        bits(&no_contacts(scene_wide), &only_colliders, &what);
        // Zero own materials under a rough scene: the frictionless model.
        let none = no_contacts(cloth(order, Material::default(), &[]));
        let zero = no_contacts(cloth(order, ROUGH, &[Some(Material::default()); 2]));
        assert_eq!(plan(&none).stages(), plan(&zero).stages());
        bits(&none, &zero, &format!("{order}: own zero"));
    }
}

#[test]
fn an_own_material_changes_the_run_and_rayon_matches_serial() {
    let sticky = Material::default().with_friction(1.5);
    for order in [Order::Jacobi, Order::Coloured] {
        // The sphere sticky, the floor the scene's: different from the
        // scene-wide run, and rayon bit-identical to serial.
        let s = cloth(order, ROUGH, &[Some(sticky)]);
        let (xa, da, _) = run::<CpuBackend>(&plan(&s), 30);
        let (xb, db, _) = run::<RayonBackend>(&plan(&s), 30);
        assert!(
            same_bits(&xa, &xb) && same_bits(&da, &db),
            "{order}: rayon differs from serial by {:e} m",
            max_diff(&xa, &xb)
        );
        let (xw, _, _) = run::<CpuBackend>(&plan(&cloth(order, ROUGH, &[])), 30);
        assert!(
            max_diff(&xa, &xw) > 1e-4,
            "{order}: the sphere's own material changed nothing ({:e} m)",
            max_diff(&xa, &xw)
        );
    }
}
