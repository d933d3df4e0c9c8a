//! What the rayon examples share: one timed run of a scene.

use particula_core::glam::DVec3;
use particula_core::{Backend, Scene};
use particula_rayon::RayonBackend;
use std::time::Instant;

/// Positions, displacements, h and ms/step after `steps` steps of `scene`
/// on the rayon backend.
pub fn run(scene: &Scene, steps: u32) -> (Vec<DVec3>, Vec<DVec3>, f64, f64) {
    let plan = scene.validate().expect("valid scene");
    let mut b = RayonBackend::new(&plan).expect("rayon runs it");
    let t = Instant::now();
    b.step(steps).expect("steps");
    let ms = t.elapsed().as_secs_f64() * 1e3 / steps as f64;
    let n = plan.len();
    let (mut x, mut d) = (vec![DVec3::ZERO; n], vec![DVec3::ZERO; n]);
    b.read_positions(&mut x).unwrap();
    b.read_displacements(&mut d).unwrap();
    (x, d, plan.h(), ms)
}
