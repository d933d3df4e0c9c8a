// Colliders with friction or restitution (docs/MODEL.md §3.2–§3.3;
// material.wgsl holds the math and the bindings): each collider's own
// coefficients, the hook of colliders.wgsl and the restitution of
// colliders.

// One collider's coefficients (particula_core::state::Model's
// collider_friction and collider_restitution at f32: its own material's
// or the scene's; μ_s = μ_k = 0 where it has no friction).
struct ColliderMaterial {
    mu_s: f32,
    mu_k: f32,
    e: f32,
    pad: f32,
}
@group(1) @binding(7) var<storage, read> collider_materials: array<ColliderMaterial>;

// particula_core::state::collide_particle_with: after collider k's
// correction dx, its friction correction (E12b) enters x and d, where
// collider k has friction.
fn after_collider(x: ptr<function, vec3<f32>>, d: ptr<function, vec3<f32>>, dx: vec3<f32>, k: u32) {
    let m = collider_materials[k];
    if (m.mu_s != 0.0 || m.mu_k != 0.0) {
        let fx = collider_friction(*d, dx, m.mu_s, m.mu_k);
        *x += fx;
        *d += fx;
    }
}

// particula_core::restitution::Restitution::colliders (E12c), in place:
// each collider of e > 0 that the predicted position x̃ = x − d + p
// violates sets the normal part of d along its correction direction there
// to −e times the predicted one (the collider is at rest and of infinite
// mass).
@compute @workgroup_size(64)
fn restitution(id: Invocation) {
    let i = free_particle(id);
    if (i == NONE) {
        return;
    }
    let at = attr_of(i);
    let p = pred[i].xyz;
    var d = disp[i].xyz;
    let xp = x_out[i].xyz - d + p;
    let nc = arrayLength(&colliders);
    for (var k = 0u; k < nc; k++) {
        let e = collider_materials[k].e;
        if (e == 0.0) {
            continue;
        }
        let cp = collider_correction(xp, at.x, colliders[k], i);
        let l2 = dot3(cp, cp);
        if (!(l2 > 0.0 && l2 <= F32_MAX)) {
            continue;
        }
        let n = cp / sqrt(l2);
        d += n * restitution_change_e(dot3(p, n), dot3(d, n), e);
    }
    disp[i] = vec4<f32>(d, 0.0);
}
