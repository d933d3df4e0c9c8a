// SortedCells (docs/MODEL.md §5): counting sort of particles by cell key
// (histogram with atomic ranks, a three-pass exclusive prefix scan,
// scatter), then each key's slots put in particle-index order (`settle`,
// `order`) so the result does not depend on the order in which the atomics
// were served: the contact sums are then reproducible run to run. Positions
// are gathered into sorted order before each contact search (memory
// locality, Green 2008).
//
// The key layout is chosen on the device at every build, as the CPU's
// `particula_core::cells::Layout` (docs/MODEL.md §5): the particles' cell
// bounding box is reduced (`bounds`) and, when it has at most
// `P.dense_cap` = DENSE_CELLS_PER_PARTICLE·N + 64 cells (`box_finish`), a
// cell's key is its linear index in the box, x fastest (dense: a
// particle's 27 neighbour cells are 9 contiguous slot ranges, rows of
// three cells along x, and no cell check is needed); else its hash
// `cell_hash` (hashed, with the cell check of every lookup). Every kernel
// reads the choice from the buffer, so it is uniform per dispatch and no
// host readback is needed.

// [0, T): particles per key; [T, 2T): key starts; [2T, 2T + G): block
// sums of the scan (G = ceil(T / 512)); then the box words (`box_base`).
// T = P.table is the larger of the hash table and P.dense_cap; a build
// uses the first `keys().count` of each part.
@group(1) @binding(0) var<storage, read_write> buckets: array<atomic<u32>>;
// Per particle: xyz its cell, w its rank inside its key (count to
// scatter); per slot after `settle`: xyz the cell, w the particle (settled
// order).
@group(1) @binding(1) var<storage, read_write> pcell: array<vec4<i32>>;

struct Slot {
    // Position (gathered before each contact search).
    x: vec4<f32>,
    // xyz: cell coordinates, w: particle index.
    c: vec4<i32>,
}
@group(1) @binding(2) var<storage, read_write> slots: array<Slot>;

const SCAN_WG: u32 = 256u;
const SCAN_BLOCK: u32 = 512u;
var<workgroup> sh: array<u32, 256>;

// The box words after the block sums: [0, 3) the lowest cell, [3, 6) the
// highest (biased, see `biased`, for atomicMin / atomicMax), 6 the keys in
// use, 7 whether the layout is dense (1) or hashed (0).
fn box_base() -> u32 {
    return 2u * P.table + (P.table + SCAN_BLOCK - 1u) / SCAN_BLOCK;
}

// A cell coordinate as a u32 of the same order (i32 minimum to 0).
fn biased(v: vec3<i32>) -> vec3<u32> {
    return bitcast<vec3<u32>>(v) ^ vec3<u32>(0x80000000u);
}

fn box_corner(at: u32) -> vec3<u32> {
    return vec3<u32>(atomicLoad(&buckets[at]), atomicLoad(&buckets[at + 1u]),
                     atomicLoad(&buckets[at + 2u]));
}

// The key layout of this build (written by `box_finish`).
struct Keys {
    // Keys in use: cells of the box (dense) or buckets of the hash table.
    count: u32,
    dense: bool,
    // Lowest cell and cells per axis of the box (dense only).
    lo: vec3<i32>,
    dims: vec3<i32>,
}

fn keys() -> Keys {
    let b = box_base();
    let lo = box_corner(b);
    var k: Keys;
    k.count = atomicLoad(&buckets[b + 6u]);
    k.dense = atomicLoad(&buckets[b + 7u]) != 0u;
    k.lo = bitcast<vec3<i32>>(lo ^ vec3<u32>(0x80000000u));
    k.dims = bitcast<vec3<i32>>(box_corner(b + 3u) - lo + vec3<u32>(1u));
    return k;
}

// Cell c's key: its linear index in the box, x fastest (dense), or its
// hash (particula_core::cells::Sorted::key_of).
fn key_of(k: Keys, c: vec3<i32>) -> u32 {
    if (k.dense) {
        let l = c - k.lo;
        return bitcast<u32>((l.z * k.dims.y + l.y) * k.dims.x + l.x);
    }
    return cell_hash(c);
}

var<workgroup> wlo: array<atomic<u32>, 3>;
var<workgroup> whi: array<atomic<u32>, 3>;

// The cell bounding box of the positions: a workgroup reduction, then one
// atomic per axis and workgroup (the box was reset by `clear`).
@compute @workgroup_size(64)
fn bounds(id: Invocation) {
    let i = linear_index(id);
    if (id.lid < 3u) {
        atomicStore(&wlo[id.lid], 0xffffffffu);
        atomicStore(&whi[id.lid], 0u);
    }
    workgroupBarrier();
    if (i < P.n) {
        let c = biased(cell_of(x_in[i].xyz));
        atomicMin(&wlo[0], c.x);
        atomicMin(&wlo[1], c.y);
        atomicMin(&wlo[2], c.z);
        atomicMax(&whi[0], c.x);
        atomicMax(&whi[1], c.y);
        atomicMax(&whi[2], c.z);
    }
    workgroupBarrier();
    if (id.lid < 3u) {
        let b = box_base();
        atomicMin(&buckets[b + id.lid], atomicLoad(&wlo[id.lid]));
        atomicMax(&buckets[b + 3u + id.lid], atomicLoad(&whi[id.lid]));
    }
}

// The layout of this build: dense when the box has at most P.dense_cap
// cells (the CPU's criterion, particula_core::cells::DENSE_CELLS_PER_PARTICLE;
// P.dense_cap ≤ P.table, so the dense keys fit the buffers), else hashed.
@compute @workgroup_size(64)
fn box_finish(id: Invocation) {
    if (id.lid != 0u) {
        return;
    }
    let b = box_base();
    let lo = box_corner(b);
    let hi = box_corner(b + 3u);
    var dense = P.n > 0u && all(hi >= lo);
    var cells = 0u;
    if (dense) {
        // Cells per axis; each product is tested by a division, so none
        // overflows u32.
        let d = hi - lo + vec3<u32>(1u);
        let cap = P.dense_cap;
        dense = all(d != vec3<u32>(0u)) && d.x <= cap && d.y <= cap / d.x && d.z <= cap / (d.x * d.y);
        cells = d.x * d.y * d.z;
    }
    atomicStore(&buckets[b + 6u], select(P.mask + 1u, cells, dense));
    atomicStore(&buckets[b + 7u], u32(dense));
}

@compute @workgroup_size(64)
fn count(id: Invocation) {
    let i = linear_index(id);
    if (i >= P.n) {
        return;
    }
    let c = cell_of(x_in[i].xyz);
    let rank = atomicAdd(&buckets[key_of(keys(), c)], 1u);
    pcell[i] = vec4<i32>(c, bitcast<i32>(rank));
}

fn bucket_count(b: u32, used: u32) -> u32 {
    if (b < used) {
        return atomicLoad(&buckets[b]);
    }
    return 0u;
}

// Inclusive Hillis–Steele scan of sh[0..256) (uniform control flow).
fn scan_shared(t: u32) {
    for (var off = 1u; off < SCAN_WG; off = off * 2u) {
        workgroupBarrier();
        var v = sh[t];
        if (t >= off) {
            v += sh[t - off];
        }
        workgroupBarrier();
        sh[t] = v;
    }
    workgroupBarrier();
}

@compute @workgroup_size(256)
fn scan_reduce(id: Invocation) {
    let t = id.lid;
    let g = group_index(id);
    let e = g * SCAN_BLOCK + 2u * t;
    let used = keys().count;
    sh[t] = bucket_count(e, used) + bucket_count(e + 1u, used);
    scan_shared(t);
    let blocks = (used + SCAN_BLOCK - 1u) / SCAN_BLOCK;
    if (t == SCAN_WG - 1u && g < blocks) {
        atomicStore(&buckets[2u * P.table + g], sh[t]);
    }
}

// One workgroup: exclusive scan of the block sums in place.
@compute @workgroup_size(256)
fn scan_blocks(id: Invocation) {
    let t = id.lid;
    let blocks = (keys().count + SCAN_BLOCK - 1u) / SCAN_BLOCK;
    let per = (blocks + SCAN_WG - 1u) / SCAN_WG;
    let base = 2u * P.table;
    var s = 0u;
    for (var k = 0u; k < per; k++) {
        let g = t * per + k;
        if (g < blocks) {
            s += atomicLoad(&buckets[base + g]);
        }
    }
    sh[t] = s;
    scan_shared(t);
    var run = sh[t] - s;
    for (var k = 0u; k < per; k++) {
        let g = t * per + k;
        if (g < blocks) {
            let v = atomicLoad(&buckets[base + g]);
            atomicStore(&buckets[base + g], run);
            run += v;
        }
    }
}

@compute @workgroup_size(256)
fn scan_apply(id: Invocation) {
    let t = id.lid;
    let g = group_index(id);
    let used = keys().count;
    let blocks = (used + SCAN_BLOCK - 1u) / SCAN_BLOCK;
    let e = g * SCAN_BLOCK + 2u * t;
    let a = bucket_count(e, used);
    let b = bucket_count(e + 1u, used);
    sh[t] = a + b;
    scan_shared(t);
    if (g >= blocks) {
        return;
    }
    let start = atomicLoad(&buckets[2u * P.table + g]) + sh[t] - (a + b);
    if (e < used) {
        atomicStore(&buckets[P.table + e], start);
    }
    if (e + 1u < used) {
        atomicStore(&buckets[P.table + e + 1u], start + a);
    }
}

@compute @workgroup_size(64)
fn scatter(id: Invocation) {
    let i = linear_index(id);
    if (i >= P.n) {
        return;
    }
    let pc = pcell[i];
    let s = atomicLoad(&buckets[P.table + key_of(keys(), pc.xyz)]) + bitcast<u32>(pc.w);
    slots[s].c = vec4<i32>(pc.xyz, bitcast<i32>(i));
}

// Each slot's final place: its key's start plus the number of slots of
// the key holding a smaller particle index (O(k) per slot for a key of k
// particles, the same order as the contact search over that key).
@compute @workgroup_size(64)
fn settle(id: Invocation) {
    let t = linear_index(id);
    if (t >= P.n) {
        return;
    }
    let me = slots[t].c;
    let i = bitcast<u32>(me.w);
    let b = key_of(keys(), me.xyz);
    let s0 = atomicLoad(&buckets[P.table + b]);
    let s1 = s0 + atomicLoad(&buckets[b]);
    var rank = 0u;
    for (var s = s0; s < s1; s++) {
        if (bitcast<u32>(slots[s].c.w) < i) {
            rank += 1u;
        }
    }
    pcell[s0 + rank] = me;
}

@compute @workgroup_size(64)
fn order(id: Invocation) {
    let t = linear_index(id);
    if (t >= P.n) {
        return;
    }
    slots[t].c = pcell[t];
}

// Positions into sorted order (before every contact search: earlier stages
// of the iteration move particles).
@compute @workgroup_size(64)
fn gather(id: Invocation) {
    let s = linear_index(id);
    if (s >= P.n) {
        return;
    }
    slots[s].x = x_in[bitcast<u32>(slots[s].c.w)];
}

// Walks sorted slot t's 27 neighbour cells: the counting pass (c of the
// slot into acc_n) or the contact gather (counts indexed by slot). Dense:
// 9 slot ranges [start(x − 1, y + dy, z + dz), end(x + 1, y + dy, z + dz))
// clamped to the box (particula_core::cells::Sorted::for_each_range);
// hashed: 27 buckets with the cell check. Both visit the cells in the same
// order (z, then y, then x, slots of a cell in particle order), so the
// per-particle sums do not depend on the layout.
fn visit(t: u32, counting: bool) {
    let me = slots[t];
    let i = bitcast<u32>(me.c.w);
    let xi = me.x.xyz;
    let ai = attr_of(i);
    let ci = own_count(t, counting);
    let k = keys();
    if (k.dense) {
        let l = me.c.xyz - k.lo;
        let x0 = max(l.x - 1, 0);
        let x1 = min(l.x + 1, k.dims.x - 1);
        for (var z = max(l.z - 1, 0); z <= min(l.z + 1, k.dims.z - 1); z++) {
            for (var y = max(l.y - 1, 0); y <= min(l.y + 1, k.dims.y - 1); y++) {
                let row = (z * k.dims.y + y) * k.dims.x;
                let s0 = atomicLoad(&buckets[P.table + bitcast<u32>(row + x0)]);
                let last = bitcast<u32>(row + x1);
                let s1 = atomicLoad(&buckets[P.table + last]) + atomicLoad(&buckets[last]);
                for (var s = s0; s < s1; s++) {
                    if (s != t) {
                        let o = slots[s];
                        acc_candidate(counting, i, xi, ai, ci, bitcast<u32>(o.c.w), o.x.xyz, s);
                    }
                }
            }
        }
        return;
    }
    for (var n = 0u; n < 27u; n++) {
        let c = me.c.xyz + neighbour(n);
        let b = cell_hash(c);
        let s0 = atomicLoad(&buckets[P.table + b]);
        let s1 = s0 + atomicLoad(&buckets[b]);
        for (var s = s0; s < s1; s++) {
            let o = slots[s];
            if (s != t && same_cell(o.c.xyz, c)) {
                acc_candidate(counting, i, xi, ai, ci, bitcast<u32>(o.c.w), o.x.xyz, s);
            }
        }
    }
}

// grid.wgsl hook of `clear`: key b holds no particles counted; the first
// invocation also empties the box for `bounds`.
fn clear_bucket(b: u32) {
    atomicStore(&buckets[b], 0u);
    if (b == 0u) {
        let base = box_base();
        for (var a = 0u; a < 3u; a++) {
            atomicStore(&buckets[base + a], 0xffffffffu);
            atomicStore(&buckets[base + 3u + a], 0u);
        }
    }
}

// grid.wgsl hook of `contacts`: sorted slot i's Jacobi result, written at its particle (one
// invocation per slot: neighbours are close in memory).
fn finish_item(i: u32) {
    acc_finish(bitcast<u32>(slots[i].c.w), slots[i].x.xyz);
}
