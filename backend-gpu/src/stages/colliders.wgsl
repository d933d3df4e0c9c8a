// Environment colliders (docs/MODEL.md §6.3;
// particula_core::math::collider_correction, state::collide_particle): per
// free particle, each collider in scene order, applied in place, the
// correction added to d too, then `after_collider` (colliders_plain.wgsl:
// nothing; colliders_material.wgsl: collider k's friction, docs/MODEL.md
// §3.2), composed after this file.

struct Collider {
    // Plane: point / normal; box: min / max; sphere: center / –;
    // capsule: a / b.
    a: vec4<f32>,
    b: vec4<f32>,
    // 0 plane, 1 box, 2 sphere, 3 capsule.
    kind: u32,
    // 0 inside, 1 outside.
    side: u32,
    radius: f32,
    pad: u32,
}
@group(1) @binding(0) var<storage, read> colliders: array<Collider>;

fn collider_correction(x: vec3<f32>, r: f32, c: Collider, index: u32) -> vec3<f32> {
    switch c.kind {
        case 0u: {
            let nrm = c.b.xyz;
            let nl = sqrt(dot3(nrm, nrm));
            let s = dot3(x - c.a.xyz, nrm) / nl - r;
            if (s < 0.0) {
                return nrm * (-s / nl);
            }
            return vec3<f32>(0.0);
        }
        case 1u: {
            let mn = c.a.xyz;
            let mx = c.b.xyz;
            if (c.side == 0u) {
                var goal = x;
                for (var axis = 0u; axis < 3u; axis++) {
                    let lo = mn[axis] + r;
                    let hi = mx[axis] - r;
                    if (lo <= hi) {
                        goal[axis] = min(max(x[axis], lo), hi);
                    } else {
                        goal[axis] = (mn[axis] + mx[axis]) / 2.0;
                    }
                }
                return goal - x;
            }
            let q = max(min(x, mx), mn);
            let delta = x - q;
            let l2 = dot3(delta, delta);
            if (l2 > TINY_L2) {
                let l = sqrt(l2);
                if (l < r) {
                    return delta * ((r - l) / l);
                }
                return vec3<f32>(0.0);
            }
            // Centre inside the box: out through the nearest face.
            var best_axis = 0u;
            var best_push = 0.0;
            var best_depth = bitcast<f32>(0x7f800000u);
            for (var axis = 0u; axis < 3u; axis++) {
                let to_min = x[axis] - mn[axis];
                let to_max = mx[axis] - x[axis];
                if (to_min < best_depth) {
                    best_depth = to_min;
                    best_axis = axis;
                    best_push = -(to_min + r);
                }
                if (to_max < best_depth) {
                    best_depth = to_max;
                    best_axis = axis;
                    best_push = to_max + r;
                }
            }
            var out = vec3<f32>(0.0);
            out[best_axis] = best_push;
            return out;
        }
        case 2u: {
            let f = normal_or_fallback(x - c.a.xyz, index, NONE);
            if (c.side == 0u) {
                let limit = max(c.radius - r, 0.0);
                if (f.w > limit) {
                    return f.xyz * (limit - f.w);
                }
                return vec3<f32>(0.0);
            }
            let limit = c.radius + r;
            if (f.w < limit) {
                return f.xyz * (limit - f.w);
            }
            return vec3<f32>(0.0);
        }
        default: {
            let q = closest_on_segment(x, c.a.xyz, c.b.xyz);
            let f = normal_or_fallback(x - q, index, NONE);
            let limit = c.radius + r;
            if (f.w < limit) {
                return f.xyz * (limit - f.w);
            }
            return vec3<f32>(0.0);
        }
    }
}

@compute @workgroup_size(64)
fn collide(id: Invocation) {
    let i = free_particle(id);
    if (i == NONE) {
        return;
    }
    let at = attr_of(i);
    var x = x_out[i].xyz;
    var disp_i = disp[i].xyz;
    let nc = arrayLength(&colliders);
    for (var k = 0u; k < nc; k++) {
        let dx = collider_correction(x, at.x, colliders[k], i);
        x += dx;
        disp_i += dx;
        after_collider(&x, &disp_i, dx, k);
    }
    x_out[i] = vec4<f32>(x, 0.0);
    disp[i] = vec4<f32>(disp_i, 0.0);
}
