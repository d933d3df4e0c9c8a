// Friction and restitution (docs/MODEL.md §3.2–§3.3), composed after
// common.wgsl into the modules of a plan whose material has them: the
// material uniform, the two displacement copies these passes read, and
// the math mirroring particula_core::math operation for operation (f32):
// `tangential`, `friction_correction` (E12a), `collider_friction` (E12b),
// `pair_corrections_friction` and `restitution_change` (E12c).

struct Material {
    // Static and kinetic coefficients μ_s, μ_k (Friction::of: the scene's
    // values rounded once to f32).
    mu_s: f32,
    mu_k: f32,
    // Restitution coefficient e and the approach per substep above which a
    // contact bounces, 2·|g|·h² (core::restitution::Restitution).
    e: f32,
    threshold: f32,
}

@group(1) @binding(4) var<uniform> M: Material;
// The displacements of the previous iterate (copied before a contact pass
// with friction and before the restitution of contacts): a gather reads its
// partners' d here while each invocation writes its own `disp`.
@group(1) @binding(5) var<storage, read_write> dprev: array<vec4<f32>>;
// The substep's predicted displacements (d after integration) when the
// plan has restitution.
@group(1) @binding(6) var<storage, read_write> pred: array<vec4<f32>>;

// The largest finite f32 (`is_finite` of the reference: WGSL may assume no
// infinities, so a finite value is one not above this).
const F32_MAX: f32 = 0x1.fffffep+127f;

// Material::has_friction.
fn has_friction() -> bool {
    return M.mu_s != 0.0 || M.mu_k != 0.0;
}

// particula_core::math::tangential: v − (v·n)·n.
fn tangential(v: vec3<f32>, n: vec3<f32>) -> vec3<f32> {
    return v - n * dot3(v, n);
}

// particula_core::math::friction_correction (E12a) with the material's
// coefficients (contacts: the scene's).
fn friction_correction(slip: vec3<f32>, depth: f32) -> vec3<f32> {
    return friction_correction_mu(slip, depth, M.mu_s, M.mu_k);
}

// particula_core::math::friction_correction (E12a): −slip when |slip| <
// μ_s·depth (static), else −slip·min(μ_k·depth/|slip|, 1); zero without
// slip or depth.
fn friction_correction_mu(slip: vec3<f32>, depth: f32, mu_s: f32, mu_k: f32) -> vec3<f32> {
    let s2 = dot3(slip, slip);
    if (!(s2 > 0.0 && s2 <= F32_MAX && depth > 0.0)) {
        return vec3<f32>(0.0);
    }
    let l = sqrt(s2);
    if (l < mu_s * depth) {
        return -slip;
    }
    let k = min(mu_k * depth / l, 1.0);
    return slip * (-k);
}

// particula_core::math::collider_friction (E12b) with a collider's
// coefficients μ_s, μ_k: the collider is the partner of infinite mass at
// rest, normal dx/|dx|, depth |dx|, slip the tangential part of the
// particle's displacement d.
fn collider_friction(d: vec3<f32>, dx: vec3<f32>, mu_s: f32, mu_k: f32) -> vec3<f32> {
    let l2 = dot3(dx, dx);
    if (!(l2 > 0.0 && l2 <= F32_MAX)) {
        return vec3<f32>(0.0);
    }
    let depth = sqrt(l2);
    let n = dx / depth;
    return friction_correction_mu(tangential(d, n), depth, mu_s, mu_k);
}

// particula_core::math::pair_corrections_friction (contacts only): the
// normal projection of pair_corrections plus the friction correction of
// the relative slip tangential(d_a − d_b, n), both split by inverse mass.
fn pair_corrections_friction(xa_: vec3<f32>, xb_: vec3<f32>, wa: f32, wb: f32,
                             da: vec3<f32>, db: vec3<f32>, rest: f32,
                             a: u32, b: u32) -> PairOut {
    var out: PairOut;
    out.ok = false;
    out.da = vec3<f32>(0.0);
    out.db = vec3<f32>(0.0);
    let delta = xb_ - xa_;
    if (dot3(delta, delta) >= rest * rest) {
        return out;
    }
    let ws = wa + wb;
    if (ws <= 0.0) {
        return out;
    }
    let nl = normal_or_fallback(delta, a, b);
    let c = (nl.w - rest) / ws;
    let t = friction_correction(tangential(da - db, nl.xyz), rest - nl.w) / ws;
    out.ok = true;
    out.da = nl.xyz * (wa * c) + t * wa;
    out.db = nl.xyz * (-(wb * c)) - t * wb;
    return out;
}

// particula_core::math::restitution_change (E12c) with the material's e
// (contacts: the scene's).
fn restitution_change(before: f32, after: f32) -> f32 {
    return restitution_change_e(before, after, M.e);
}

// particula_core::math::restitution_change (E12c): what to add to the
// normal relative displacement `after` so that it becomes −e·before, when
// the predicted approach −before exceeds the threshold; else 0.
fn restitution_change_e(before: f32, after: f32, e: f32) -> f32 {
    if (-before > M.threshold) {
        return -(e * before) - after;
    }
    return 0.0;
}
