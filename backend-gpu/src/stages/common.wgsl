// Shared declarations and per-particle math of particula-gpu. Every kernel
// file is compiled with this file prepended. The functions mirror
// particula_core::math and particula_core::grid operation for operation
// (f32, wrapping u32 arithmetic for hashes): the pair projection of
// docs/MODEL.md §3, the cell keys of §5.2 and the point corrections of §6.

const WG: u32 = 64u;
const NONE: u32 = 0xffffffffu;
// particula_core::Real::TINY_L2 for f32.
const TINY_L2: f32 = 1e-30;

struct Params {
    n: u32,
    mask: u32,
    uniform_attr: u32,
    averaging: u32,
    accel_h2: vec4<f32>,
    damping: f32,
    omega: f32,
    cell: f32,
    inv_cell: f32,
    // Buckets of the grid's tables: the hash table (mask + 1), for
    // SortedCells at least dense_cap (its keys may be dense).
    table: u32,
    walk_cap: u32,
    // The largest separating displacement a contact pass may leave per
    // substep (docs/MODEL.md §4.5); negative: no limit.
    max_sep: f32,
    // SortedCells: the most cells of a dense key box, DENSE_CELLS_PER_PARTICLE·N
    // + 64 (docs/MODEL.md §5; 0: always hashed).
    dense_cap: u32,
}

// Group 0: the particle state. `x_in` is read, `x_out` written; the host swaps
// two position buffers between them (ping-pong) for Jacobi gathers and
// binds the current buffer as `x_out` for kernels that work in place.
@group(0) @binding(0) var<uniform> P: Params;
@group(0) @binding(1) var<storage, read> x_in: array<vec4<f32>>;
@group(0) @binding(2) var<storage, read_write> x_out: array<vec4<f32>>;
@group(0) @binding(3) var<storage, read_write> disp: array<vec4<f32>>;
// (radius, inverse mass); one entry when both are uniform.
@group(0) @binding(4) var<storage, read> attr: array<vec2<f32>>;

fn attr_of(i: u32) -> vec2<f32> {
    return attr[select(i, 0u, P.uniform_attr != 0u)];
}

// The builtins every compute entry point takes.
struct Invocation {
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
    @builtin(local_invocation_index) lid: u32,
}

// Linear workgroup index of a (possibly 2-D) dispatch.
fn group_index(id: Invocation) -> u32 {
    return id.wid.y * id.nwg.x + id.wid.x;
}

// Linear invocation index of a (possibly 2-D) dispatch of WG-wide groups.
fn linear_index(id: Invocation) -> u32 {
    return group_index(id) * WG + id.lid;
}

// The particle of invocation `id` when it is free (w > 0), else NONE
// (beyond n, or pinned): the per-particle kernels that skip pinned ones.
fn free_particle(id: Invocation) -> u32 {
    let i = linear_index(id);
    if (i >= P.n || !(attr_of(i).y > 0.0)) {
        return NONE;
    }
    return i;
}

fn dot3(a: vec3<f32>, b: vec3<f32>) -> f32 {
    return a.x * b.x + a.y * b.y + a.z * b.z;
}

// particula_core::math::hash_u32.
fn hash_u32(v: u32) -> u32 {
    let state = v * 747796405u + 2891336453u;
    let word = ((state >> ((state >> 28u) + 4u)) ^ state) * 277803737u;
    return (word >> 22u) ^ word;
}

// particula_core::math::coincident_normal (in f32; the reference evaluates
// it in f64 and rounds, so the two agree to a few ulps).
fn coincident_normal(a: u32, b: u32) -> vec3<f32> {
    var lo = a;
    var hi = b;
    var sgn = 1.0;
    if (a > b) {
        lo = b;
        hi = a;
        sgn = -1.0;
    }
    let h = hash_u32(lo ^ hash_u32(hi));
    let z = 1.0 - 2.0 * (f32(h & 0xffffu) + 0.5) / 65536.0;
    let phi = 6.2831853071795864 * f32(h >> 16u) / 65536.0;
    let r = sqrt(max(1.0 - z * z, 0.0));
    return vec3<f32>(r * cos(phi), r * sin(phi), z) * sgn;
}

// particula_core::math::normal_or_fallback: (n, |delta|).
fn normal_or_fallback(delta: vec3<f32>, a: u32, b: u32) -> vec4<f32> {
    let l2 = dot3(delta, delta);
    if (l2 > TINY_L2) {
        let l = sqrt(l2);
        return vec4<f32>(delta / l, l);
    }
    return vec4<f32>(coincident_normal(a, b), 0.0);
}

struct PairOut {
    ok: bool,
    da: vec3<f32>,
    db: vec3<f32>,
}

// particula_core::math::pair_corrections.
fn pair_corrections(xa_: vec3<f32>, xb_: vec3<f32>, wa: f32, wb: f32, rest: f32,
                    inequality: bool, a: u32, b: u32) -> PairOut {
    var out: PairOut;
    out.ok = false;
    out.da = vec3<f32>(0.0);
    out.db = vec3<f32>(0.0);
    let delta = xb_ - xa_;
    if (inequality && dot3(delta, delta) >= rest * rest) {
        return out;
    }
    let ws = wa + wb;
    if (ws <= 0.0) {
        return out;
    }
    let nl = normal_or_fallback(delta, a, b);
    let c = (nl.w - rest) / ws;
    out.ok = true;
    out.da = nl.xyz * (wa * c);
    out.db = nl.xyz * (-(wb * c));
    return out;
}

// particula_core::math::point_correction.
fn point_correction(x: vec3<f32>, point: vec3<f32>, distance: f32, index: u32) -> vec3<f32> {
    let nl = normal_or_fallback(point - x, index, NONE);
    return nl.xyz * (nl.w - distance);
}

// particula_core::math::closest_on_segment.
fn closest_on_segment(x: vec3<f32>, a: vec3<f32>, b: vec3<f32>) -> vec3<f32> {
    let ab = b - a;
    let l2 = dot3(ab, ab);
    if (l2 <= TINY_L2) {
        return a;
    }
    let t = min(max(dot3(x - a, ab) / l2, 0.0), 1.0);
    return a + ab * t;
}

// Model::jacobi_scale: ω / c_i for the constraints on one particle only
// (anchors, guides; docs/MODEL.md §4.3). Pair stages (contacts, Jacobi
// bars) use the divisor shared by both partners instead.
fn jacobi_scale(count: u32) -> f32 {
    if (P.averaging != 0u && count > 1u) {
        return P.omega / f32(count);
    }
    return P.omega;
}

// Real::floor_i32: floor, saturating at the i32 range, NaN to 0.
fn floor_i32(v: f32) -> i32 {
    let f = floor(v);
    if (!(f == f)) {
        return 0;
    }
    if (f >= 2147483648.0) {
        return 2147483647;
    }
    if (f < -2147483648.0) {
        return -2147483647 - 1;
    }
    return i32(f);
}

// Vector::cell: floor(x * inv_cell) per component.
fn cell_of(x: vec3<f32>) -> vec3<i32> {
    return vec3<i32>(floor_i32(x.x * P.inv_cell), floor_i32(x.y * P.inv_cell),
                     floor_i32(x.z * P.inv_cell));
}

// particula_core::grid::cell_hash: (x + 19 349 663·y + 83 492 791·z) mod 2^32,
// masked (linear in x: cells adjacent along x share cache lines). Any hash
// would be correct (every lookup compares cell coordinates); this one
// mirrors the core's exactly.
fn cell_hash(c: vec3<i32>) -> u32 {
    let h = bitcast<u32>(c.x) + bitcast<u32>(c.y) * 19349663u + bitcast<u32>(c.z) * 83492791u;
    return h & P.mask;
}

// particula_core::grid::NEIGHBOURS[k]: z-major offsets in {-1, 0, 1}³.
fn neighbour(k: u32) -> vec3<i32> {
    return vec3<i32>(i32(k % 3u) - 1, i32((k / 3u) % 3u) - 1, i32(k / 9u) - 1);
}

fn same_cell(a: vec3<i32>, b: vec3<i32>) -> bool {
    return all(a == b);
}
