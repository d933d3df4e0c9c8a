//! The three grid strategies of DESIGN §4 (seed §3.2), built in parallel.
//!
//! All three hash cell coordinates `floor(x / cell)` into
//! [`table_size`]`(N)` buckets ([`particula_core::grid`]), so the world is
//! unbounded, and compare the stored cell coordinates on every lookup so two
//! cells that share a bucket never mix.
//!
//! Searches are per particle ([`Grid::for_each_partner`]): the relaxation
//! gathers each particle's corrections itself, so the search reports every
//! candidate partner `j ≠ p` of particle `p` exactly once (each unordered
//! pair is therefore seen twice, once from each side).
//!
//! | strategy | build | order inside a bucket |
//! |---|---|---|
//! | `LinkedCells` | `head[bucket]` exchanged atomically, `next[N]` | thread interleaving (varies run to run) |
//! | `SortedCells` | parallel counting sort | ascending particle index (deterministic) |
//! | `MultiCell` | parallel counting sort of (particle, cell) entries | ascending (particle, corner) (deterministic) |

use particula_core::glam::IVec3;
use particula_core::grid::{cell_hash, offset, table_size, NEIGHBOURS, NONE};
use particula_core::scene::{Attribute, GridStrategy};
use particula_core::{Real, Vector};
use rayon::prelude::*;
use std::sync::atomic::{AtomicU32, Ordering::Relaxed};

/// Particles per parallel work item in grid passes.
const CHUNK: usize = 4096;

/// The 27 neighbour offsets in search order: the cell itself, its 13
/// forward neighbours (`HALF_NEIGHBOURS`, the serial backend's walk), then
/// the 13 backward ones.
const WALK: [IVec3; 27] = {
    let mut out = [IVec3::ZERO; 27];
    let mut i = 0;
    while i < 27 {
        out[i] = NEIGHBOURS[(13 + i) % 27];
        i += 1;
    }
    out
};

/// The serial-order key of pair (`p`, `j`) found in `WALK[k]` (see
/// [`Grid::for_each_partner`]).
#[inline]
fn serial_key(p: usize, j: usize, k: usize, seq: &mut u64) -> u64 {
    if (1..14).contains(&k) || (k == 0 && j > p) {
        *seq += 1;
        ((p as u64) << 32) | *seq
    } else {
        (j as u64) << 32
    }
}

/// Largest particle count `MultiCell` accepts: at most 8 entries per
/// particle must fit in a `u32` entry index.
pub const MULTI_MAX_PARTICLES: usize = (u32::MAX / 8) as usize;

/// A parallel grid for one of the three strategies.
#[derive(Debug)]
pub enum Grid<R: Real> {
    /// Seed method 1 and figure 4: `head[bucket]` + auxiliary `next[N]`.
    Linked(Linked<R>),
    /// Counting sort of particles by bucket.
    Sorted(Sorted<R>),
    /// Seed method 2: insertion in every touched cell, lower-corner rule.
    Multi(Multi<R>),
}

/// Linked cells (seed figure 4), built concurrently: every particle `i`
/// prepends itself to its bucket's list with one atomic exchange,
/// `next[i] = head[b].swap(i)`. No allocation per step.
///
/// The lists are correct whatever the interleaving, but their order (who
/// swapped first) depends on thread scheduling: a gather over a list sums a
/// particle's contact corrections in that order, so float rounding — and
/// thus the state after many steps — can differ in the last bits from run to
/// run. Use `SortedCells` where bit reproducibility matters.
#[derive(Debug)]
pub struct Linked<R: Real> {
    inv_cell: R,
    mask: u32,
    head: Vec<AtomicU32>,
    next: Vec<u32>,
    cell: Vec<IVec3>,
}

/// Counting sort by bucket (DESIGN §4, Green 2008): an atomic histogram, a
/// parallel exclusive scan, an atomic scatter, then each bucket's slice
/// sorted by particle index. The result is the stable counting sort,
/// independent of thread count and interleaving.
///
/// Particle data is not reordered: the gather visits particles in index
/// order and reads neighbours through the sorted index list (see the crate
/// docs for the measurement behind this choice).
#[derive(Debug)]
pub struct Sorted<R: Real> {
    inv_cell: R,
    mask: u32,
    /// Bucket starts, length buckets + 1.
    start: Vec<u32>,
    /// Histogram, then scatter cursors.
    count: Vec<AtomicU32>,
    /// Particle indices sorted by bucket (ascending index inside a bucket).
    sorted: Vec<AtomicU32>,
    cell: Vec<IVec3>,
    bucket: Vec<u32>,
}

/// Multi-cell insertion (seed method 2) with the lower-corner rule of
/// DESIGN §4: particles `i` and `j`, both inserted in cell `c`, are partners
/// in `c` only if their bounding boxes intersect and the lower corner of the
/// intersection, `max(lo_i, lo_j)`, lies in `c` — unique, so a pair is never
/// reported twice and no table of tested pairs is needed.
#[derive(Debug)]
pub struct Multi<R: Real> {
    inv_cell: R,
    mask: u32,
    /// Bucket starts into `entries`, length buckets + 1.
    start: Vec<u32>,
    count: Vec<AtomicU32>,
    /// Per-particle entries in particle order: (bucket, particle, cell).
    scratch: Vec<(u32, u32, IVec3)>,
    /// Scratch indices sorted by bucket.
    order: Vec<AtomicU32>,
    /// (particle, cell) entries sorted by bucket.
    entries: Vec<(u32, IVec3)>,
    lo: Vec<R::V>,
    hi: Vec<R::V>,
}

fn bytes<T>(v: &Vec<T>) -> usize {
    v.capacity() * std::mem::size_of::<T>()
}

fn atomics(n: usize, v: u32) -> Vec<AtomicU32> {
    (0..n).map(|_| AtomicU32::new(v)).collect()
}

/// Parallel exclusive scan of `count` into `start` (length `count.len() + 1`),
/// then `count[b] = start[b]` (the scatter cursors).
fn scan(count: &[AtomicU32], start: &mut [u32]) {
    let m = count.len();
    const BLOCK: usize = 1 << 14;
    // Block sums, a short serial scan over blocks, then each block in parallel.
    let sums: Vec<u32> = count
        .par_chunks(BLOCK)
        .map(|c| c.iter().map(|a| a.load(Relaxed)).sum())
        .collect();
    let mut base = Vec::with_capacity(sums.len());
    let mut acc = 0u32;
    for s in &sums {
        base.push(acc);
        acc += s;
    }
    start[m] = acc;
    start[..m]
        .par_chunks_mut(BLOCK)
        .zip(count.par_chunks(BLOCK))
        .zip(base.par_iter())
        .for_each(|((st, c), &b)| {
            let mut a = b;
            for (s, k) in st.iter_mut().zip(c) {
                *s = a;
                let v = k.load(Relaxed);
                k.store(a, Relaxed);
                a += v;
            }
        });
}

/// Sorts every bucket's slice of `sorted` (delimited by `start`) ascending.
fn sort_buckets(start: &[u32], sorted: &[AtomicU32]) {
    let m = start.len() - 1;
    (0..m).into_par_iter().with_min_len(CHUNK).for_each_init(Vec::new, |buf: &mut Vec<u32>, b| {
        let (s, e) = (start[b] as usize, start[b + 1] as usize);
        if e - s < 2 {
            return;
        }
        buf.clear();
        buf.extend(sorted[s..e].iter().map(|a| a.load(Relaxed)));
        buf.sort_unstable();
        for (a, &v) in sorted[s..e].iter().zip(buf.iter()) {
            a.store(v, Relaxed);
        }
    });
}

fn zero(count: &[AtomicU32]) {
    count.par_chunks(CHUNK).for_each(|c| c.iter().for_each(|a| a.store(0, Relaxed)));
}

/// The cells a bounding box `[lo, hi]` touches (cell edge ≥ diameter: at
/// most 2 per axis, 8 in all), z-major then y then x, lower corner first.
#[inline]
fn box_cells(c0: IVec3, c1: IVec3, mut f: impl FnMut(IVec3)) {
    let nz = if c1.z != c0.z { 2 } else { 1 };
    let ny = if c1.y != c0.y { 2 } else { 1 };
    let nx = if c1.x != c0.x { 2 } else { 1 };
    for cz in [c0.z, c1.z].into_iter().take(nz) {
        for cy in [c0.y, c1.y].into_iter().take(ny) {
            for cx in [c0.x, c1.x].into_iter().take(nx) {
                f(IVec3::new(cx, cy, cz));
            }
        }
    }
}

/// The lower-corner rule (DESIGN §4): whether the pair (`i`, `j`), both in
/// cell `c`, is tested in `c`. The corner `max(lo_i, lo_j)` is
/// componentwise one of the boxes' own lower corners, so its cell comes out
/// with exactly the rounding used at insertion.
#[inline]
fn owns_pair<V: Vector>(li: V, hi_i: V, lj: V, hj: V, c: IVec3, inv_cell: V::S) -> bool {
    for a in 0..3 {
        if li.get(a) > hj.get(a) || lj.get(a) > hi_i.get(a) {
            return false;
        }
    }
    li.max(lj).cell(inv_cell) == c
}

impl<R: Real> Grid<R> {
    /// An empty grid for `n` particles and cell edge `cell`.
    pub fn new(strategy: GridStrategy, n: usize, cell: R) -> Self {
        let inv_cell = R::ONE / cell;
        let m = table_size(n);
        let mask = (m - 1) as u32;
        match strategy {
            GridStrategy::LinkedCells => Grid::Linked(Linked {
                inv_cell,
                mask,
                head: atomics(m, NONE),
                next: vec![NONE; n],
                cell: vec![IVec3::ZERO; n],
            }),
            GridStrategy::SortedCells => Grid::Sorted(Sorted {
                inv_cell,
                mask,
                start: vec![0; m + 1],
                count: atomics(m, 0),
                sorted: atomics(n, 0),
                cell: vec![IVec3::ZERO; n],
                bucket: vec![0; n],
            }),
            GridStrategy::MultiCell => Grid::Multi(Multi {
                inv_cell,
                mask,
                start: vec![0; m + 1],
                count: atomics(m, 0),
                scratch: Vec::with_capacity(n),
                order: Vec::with_capacity(n),
                entries: Vec::with_capacity(n),
                lo: vec![R::V::ZERO; n],
                hi: vec![R::V::ZERO; n],
            }),
        }
    }

    /// Bytes held (capacities of every array).
    pub fn bytes(&self) -> usize {
        match self {
            Grid::Linked(g) => bytes(&g.head) + bytes(&g.next) + bytes(&g.cell),
            Grid::Sorted(g) => {
                bytes(&g.start) + bytes(&g.count) + bytes(&g.sorted) + bytes(&g.cell) + bytes(&g.bucket)
            }
            Grid::Multi(g) => {
                bytes(&g.start)
                    + bytes(&g.count)
                    + bytes(&g.scratch)
                    + bytes(&g.order)
                    + bytes(&g.entries)
                    + bytes(&g.lo)
                    + bytes(&g.hi)
            }
        }
    }

    /// Rebuilds the grid from positions and radii, in parallel.
    pub fn build(&mut self, x: &[R::V], radius: &Attribute<R>) {
        match self {
            Grid::Linked(g) => {
                let (inv, mask) = (g.inv_cell, g.mask);
                g.head
                    .par_chunks(CHUNK)
                    .for_each(|c| c.iter().for_each(|a| a.store(NONE, Relaxed)));
                let head = &g.head;
                g.cell
                    .par_iter_mut()
                    .zip(g.next.par_iter_mut())
                    .zip(x.par_iter())
                    .enumerate()
                    .with_min_len(CHUNK)
                    .for_each(|(i, ((c, next), p))| {
                        *c = p.cell(inv);
                        // Prepend i: the list stays well formed under any
                        // interleaving (each swap links i to the previous head).
                        *next = head[cell_hash(*c, mask) as usize].swap(i as u32, Relaxed);
                    });
            }
            Grid::Sorted(g) => {
                let (inv, mask) = (g.inv_cell, g.mask);
                zero(&g.count);
                let count = &g.count;
                g.cell
                    .par_iter_mut()
                    .zip(g.bucket.par_iter_mut())
                    .zip(x.par_iter())
                    .with_min_len(CHUNK)
                    .for_each(|((c, b), p)| {
                        *c = p.cell(inv);
                        *b = cell_hash(*c, mask);
                        count[*b as usize].fetch_add(1, Relaxed);
                    });
                scan(&g.count, &mut g.start);
                let (count, sorted) = (&g.count, &g.sorted);
                g.bucket.par_iter().enumerate().with_min_len(CHUNK).for_each(|(i, &b)| {
                    let slot = count[b as usize].fetch_add(1, Relaxed);
                    sorted[slot as usize].store(i as u32, Relaxed);
                });
                sort_buckets(&g.start, &g.sorted);
            }
            Grid::Multi(g) => {
                let (inv, mask) = (g.inv_cell, g.mask);
                g.lo
                    .par_iter_mut()
                    .zip(g.hi.par_iter_mut())
                    .zip(x.par_iter())
                    .enumerate()
                    .with_min_len(CHUNK)
                    .for_each(|(i, ((lo, hi), p))| {
                        let r = R::V::splat(radius.get(i));
                        *lo = *p - r;
                        *hi = *p + r;
                    });
                // Entries in particle order (par_extend keeps it).
                g.scratch.clear();
                let (lo, hi) = (&g.lo, &g.hi);
                g.scratch.par_extend((0..x.len()).into_par_iter().with_min_len(CHUNK).flat_map_iter(|i| {
                    let mut out = [(0u32, 0u32, IVec3::ZERO); 8];
                    let mut k = 0;
                    box_cells(lo[i].cell(inv), hi[i].cell(inv), |c| {
                        out[k] = (cell_hash(c, mask), i as u32, c);
                        k += 1;
                    });
                    out.into_iter().take(k)
                }));
                zero(&g.count);
                let count = &g.count;
                g.scratch
                    .par_iter()
                    .with_min_len(CHUNK)
                    .for_each(|e| {
                        count[e.0 as usize].fetch_add(1, Relaxed);
                    });
                scan(&g.count, &mut g.start);
                let total = g.scratch.len();
                g.order.truncate(total);
                if g.order.len() < total {
                    g.order.extend((g.order.len()..total).map(|_| AtomicU32::new(0)));
                }
                let (count, order) = (&g.count, &g.order);
                g.scratch.par_iter().enumerate().with_min_len(CHUNK).for_each(|(k, e)| {
                    let slot = count[e.0 as usize].fetch_add(1, Relaxed);
                    order[slot as usize].store(k as u32, Relaxed);
                });
                sort_buckets(&g.start, &g.order);
                let scratch = &g.scratch;
                g.entries.clear();
                g.entries.par_extend(g.order.par_iter().map(|k| {
                    let e = scratch[k.load(Relaxed) as usize];
                    (e.1, e.2)
                }));
            }
        }
    }

    /// Calls `f(j, key)` once for every candidate partner `j ≠ p` of
    /// particle `p`: every particle in the 27 cells around `p`'s cell
    /// (`LinkedCells`, `SortedCells`), or every particle sharing a cell with
    /// `p` that owns the pair there by the lower-corner rule (`MultiCell`).
    ///
    /// `key` ranks the pair by when the serial backend's scatter
    /// (`particula-cpu`) meets it, so that a gather summing a particle's
    /// corrections in ascending key adds them in the serial order:
    /// * `LinkedCells`, `SortedCells`: the serial walk visits particles in
    ///   ascending order, each one's own cell (partners above it) and then
    ///   its 13 forward neighbours (`HALF_NEIGHBOURS`). A pair met while
    ///   visiting `j` gets `j << 32`; one met while visiting `p` gets
    ///   `p << 32 | n` for the n-th such partner in walk order (this search
    ///   walks the own cell, the forward cells, then the 13 backward ones).
    /// * `MultiCell`: the serial loop takes buckets in order and pairs of
    ///   entries inside a bucket in entry order, so a pair ranks by the
    ///   slot of `j`'s entry.
    ///
    /// With `SortedCells` and `MultiCell` the order of entries inside a
    /// bucket is the serial one; `LinkedCells` lists are ordered by the
    /// interleaving of the parallel build instead.
    #[inline]
    pub fn for_each_partner(&self, p: usize, mut f: impl FnMut(u32, u64)) {
        match self {
            Grid::Linked(g) => {
                let n = g.next.len();
                let cp = g.cell[p];
                let mut seq = 0u64;
                for (k, &o) in WALK.iter().enumerate() {
                    let c = offset(cp, o);
                    let mut j = g.head[cell_hash(c, g.mask) as usize].load(Relaxed);
                    // A list never holds more than N particles: the cap makes
                    // a corrupted list impossible to loop on forever.
                    let mut walked = 0;
                    while j != NONE && walked < n {
                        let ju = j as usize;
                        if ju != p && g.cell[ju] == c {
                            f(j, serial_key(p, ju, k, &mut seq));
                        }
                        j = g.next[ju];
                        walked += 1;
                    }
                }
            }
            Grid::Sorted(g) => {
                let cp = g.cell[p];
                let mut seq = 0u64;
                for (k, &o) in WALK.iter().enumerate() {
                    let c = offset(cp, o);
                    let b = cell_hash(c, g.mask) as usize;
                    let (s, e) = (g.start[b] as usize, g.start[b + 1] as usize);
                    for a in &g.sorted[s..e] {
                        let j = a.load(Relaxed);
                        let ju = j as usize;
                        if ju != p && g.cell[ju] == c {
                            f(j, serial_key(p, ju, k, &mut seq));
                        }
                    }
                }
            }
            Grid::Multi(g) => {
                let (lp, hp) = (g.lo[p], g.hi[p]);
                box_cells(lp.cell(g.inv_cell), hp.cell(g.inv_cell), |c| {
                    let b = cell_hash(c, g.mask) as usize;
                    let (s, e) = (g.start[b] as usize, g.start[b + 1] as usize);
                    for (slot, &(j, cj)) in (s..e).zip(&g.entries[s..e]) {
                        let ju = j as usize;
                        if ju != p && cj == c && owns_pair(lp, hp, g.lo[ju], g.hi[ju], c, g.inv_cell) {
                            f(j, slot as u64);
                        }
                    }
                });
            }
        }
    }

    /// Particle indices in bucket order, for tests (`SortedCells` only).
    #[cfg(test)]
    pub fn sorted_order(&self) -> Option<(Vec<u32>, Vec<u32>)> {
        match self {
            Grid::Sorted(g) => Some((g.start.clone(), g.sorted.iter().map(|a| a.load(Relaxed)).collect())),
            _ => None,
        }
    }
}
