// The collider hook of colliders.wgsl without friction: nothing (the
// frictionless model of docs/MODEL.md §6.3).

fn after_collider(x: ptr<function, vec3<f32>>, d: ptr<function, vec3<f32>>, dx: vec3<f32>, k: u32) {
}
