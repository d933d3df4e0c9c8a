//! The three grid strategies of DESIGN §4 (seed §3.2), built in parallel.
//!
//! All three hash cell coordinates `floor(x / cell)` into
//! [`table_size`]`(N)` buckets ([`particula_core::grid`]), so the world is
//! unbounded, and compare the stored cell coordinates on every lookup so two
//! cells that share a bucket never mix.
//!
//! Pairs are enumerated as the serial backend (`particula-cpu`) does, so
//! the contact pass can reproduce its order of accumulation exactly:
//! `LinkedCells` and `SortedCells` per visiting particle over its own cell
//! and the 13 forward neighbour cells ([`Grid::for_each_forward`]),
//! `MultiCell` per bucket ([`Grid::for_each_bucket_pair`]).
//!
//! | strategy | parallel build | order inside a bucket |
//! |---|---|---|
//! | `LinkedCells` | `head[bucket]` exchanged atomically, `next[N]` | thread interleaving (varies run to run) |
//! | `SortedCells` | stable counting sort, one bucket range per thread, no atomics | ascending index: deterministic |
//! | `MultiCell` | the same counting sort of (particle, cell) entries, then each bucket sorted | ascending (particle, corner): deterministic |
//!
//! Where the order inside a bucket varies (`LinkedCells`),
//! [`Grid::for_each_forward`] hands out a key that restores the serial
//! order, so results never depend on it.

use particula_core::glam::IVec3;
use particula_core::grid::{cell_hash, offset, table_size, HALF_NEIGHBOURS, NONE};
use particula_core::scene::{Attribute, GridStrategy};
use particula_core::{Real, Vector};
use rayon::prelude::*;
use std::sync::atomic::{AtomicU32, Ordering::Relaxed};

/// Particles per parallel work item in grid passes.
const CHUNK: usize = 4096;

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
/// swapped first) depends on thread scheduling. Summing a particle's
/// contact corrections in list order would make float rounding — and,
/// in a chaotic pile, the trajectories — vary from run to run; the search
/// therefore keys each partner by its position in the *serial* list
/// (descending index) and the contact pass sums in key order.
#[derive(Debug)]
pub struct Linked<R: Real> {
    inv_cell: R,
    mask: u32,
    head: Vec<AtomicU32>,
    next: Vec<u32>,
    cell: Vec<IVec3>,
}

/// Counting sort by bucket (DESIGN §4, Green 2008), in parallel without
/// atomics: the bucket table is split into one contiguous range per unit;
/// each unit counts and places only the particles of its range, visiting
/// all particles in index order, so the sort is stable (ascending index
/// inside a bucket, the serial order) and the same for any thread count.
///
/// Particle data (position, cell, index) is gathered in bucket order
/// ([`Entry`]) for locality; the pass still visits particles in index order.
#[derive(Debug)]
pub struct Sorted<R: Real> {
    inv_cell: R,
    mask: u32,
    /// Bucket starts, length buckets + 1.
    start: Vec<u32>,
    /// Particle data gathered in bucket order for locality: a search reads
    /// one contiguous run per neighbour cell instead of an index, a cell
    /// and a position at three random places. Positions are refreshed at
    /// the start of every contact pass ([`Grid::refresh`]).
    packed: Vec<Entry<R::V>>,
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

/// A particle as stored in bucket order by `SortedCells`.
#[derive(Clone, Copy, Debug, Default)]
pub struct Entry<V> {
    /// Position at the start of the current contact pass.
    pub x: V,
    /// Cell coordinates.
    pub cell: IVec3,
    /// Particle index.
    pub idx: u32,
}

fn bytes<T>(v: &Vec<T>) -> usize {
    v.capacity() * std::mem::size_of::<T>()
}

fn atomics(n: usize, v: u32) -> Vec<AtomicU32> {
    (0..n).map(|_| AtomicU32::new(v)).collect()
}

/// Parallel exclusive scan of `count` into `start` (length `count.len() + 1`),
/// then `count[b] = start[b]` (the scatter cursors).
pub(crate) fn scan(count: &[AtomicU32], start: &mut [u32]) {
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
    (0..m)
        .into_par_iter()
        .with_min_len(CHUNK)
        .for_each_init(Vec::new, |buf: &mut Vec<u32>, b| {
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
    count
        .par_chunks(CHUNK)
        .for_each(|c| c.iter().for_each(|a| a.store(0, Relaxed)));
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
                packed: vec![Entry::default(); n],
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
                bytes(&g.start) + bytes(&g.packed) + bytes(&g.cell) + bytes(&g.bucket)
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
                g.cell
                    .par_iter_mut()
                    .zip(g.bucket.par_iter_mut())
                    .zip(x.par_iter())
                    .with_min_len(CHUNK)
                    .for_each(|((c, b), p)| {
                        *c = p.cell(inv);
                        *b = cell_hash(*c, mask);
                    });
                // A counting sort without atomics (a locked read-modify-write
                // per particle made the build slower than the serial one):
                // each unit owns a contiguous range of buckets, reads every
                // particle's bucket in index order and counts, then places,
                // only its own. Placing in index order makes the sort stable
                // — ascending index inside a bucket, the serial order — and
                // the result independent of the number of units.
                let m = g.start.len() - 1;
                let units = rayon::current_num_threads().clamp(1, 16).min(m);
                let span = m.div_ceil(units);
                let bucket = &g.bucket;
                let totals: Vec<u32> = g.start[..m]
                    .par_chunks_mut(span)
                    .enumerate()
                    .map(|(u, st)| {
                        let lo = u * span;
                        let len = st.len();
                        // Branch-free: buckets outside the range count into
                        // a sentinel slot (membership is a coin flip per
                        // particle, a branch would mispredict half the time).
                        let mut counts = vec![0u32; len + 1];
                        for &b in bucket {
                            counts[(b as usize).wrapping_sub(lo).min(len)] += 1;
                        }
                        let mut acc = 0u32;
                        for (s, &c) in st.iter_mut().zip(&counts) {
                            *s = acc;
                            acc += c;
                        }
                        acc
                    })
                    .collect();
                let mut bases = Vec::with_capacity(totals.len());
                let mut acc = 0u32;
                for &t in &totals {
                    bases.push(acc);
                    acc += t;
                }
                g.start[m] = acc;
                // Each unit's output: a disjoint slice of the packed entries.
                let mut rest: &mut [Entry<R::V>] = &mut g.packed[..];
                let mut outs = Vec::with_capacity(totals.len());
                for &t in &totals {
                    let (a, b) = std::mem::take(&mut rest).split_at_mut(t as usize);
                    outs.push(a);
                    rest = b;
                }
                let cell = &g.cell;
                g.start[..m]
                    .par_chunks_mut(span)
                    .zip(outs.into_par_iter())
                    .zip(bases.par_iter())
                    .enumerate()
                    .for_each(|(u, ((st, out), &base))| {
                        let lo = u * span;
                        let hi = lo + st.len();
                        // The local starts serve as cursors ...
                        for (i, &b) in bucket.iter().enumerate() {
                            let b = b as usize;
                            if (lo..hi).contains(&b) {
                                let slot = &mut st[b - lo];
                                out[*slot as usize] = Entry {
                                    x: x[i],
                                    cell: cell[i],
                                    idx: i as u32,
                                };
                                *slot += 1;
                            }
                        }
                        // ... and end as the next bucket's start: shift back
                        // and make them global.
                        for k in (1..st.len()).rev() {
                            st[k] = st[k - 1] + base;
                        }
                        st[0] = base;
                    });
            }
            Grid::Multi(g) => {
                let (inv, mask) = (g.inv_cell, g.mask);
                g.lo.par_iter_mut()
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
                g.scratch.par_extend(
                    (0..x.len())
                        .into_par_iter()
                        .with_min_len(CHUNK)
                        .flat_map_iter(|i| {
                            let mut out = [(0u32, 0u32, IVec3::ZERO); 8];
                            let mut k = 0;
                            box_cells(lo[i].cell(inv), hi[i].cell(inv), |c| {
                                out[k] = (cell_hash(c, mask), i as u32, c);
                                k += 1;
                            });
                            out.into_iter().take(k)
                        }),
                );
                zero(&g.count);
                let count = &g.count;
                g.scratch.par_iter().with_min_len(CHUNK).for_each(|e| {
                    count[e.0 as usize].fetch_add(1, Relaxed);
                });
                scan(&g.count, &mut g.start);
                let total = g.scratch.len();
                g.order.truncate(total);
                if g.order.len() < total {
                    g.order
                        .extend((g.order.len()..total).map(|_| AtomicU32::new(0)));
                }
                let (count, order) = (&g.count, &g.order);
                g.scratch
                    .par_iter()
                    .enumerate()
                    .with_min_len(CHUNK)
                    .for_each(|(k, e)| {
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

    /// Brings the positions stored with the grid up to date (`SortedCells`
    /// keeps a copy in bucket order); call before a contact pass.
    pub fn refresh(&mut self, x: &[R::V]) {
        if let Grid::Sorted(g) = self {
            g.packed
                .par_iter_mut()
                .with_min_len(CHUNK)
                .for_each(|e| e.x = x[e.idx as usize]);
        }
    }

    /// `SortedCells` internals for a specialised search loop: bucket
    /// starts, packed entries, per-particle cells and the bucket mask.
    #[allow(clippy::type_complexity)]
    pub fn sorted_parts(&self) -> Option<(&[u32], &[Entry<R::V>], &[IVec3], u32)> {
        match self {
            Grid::Sorted(g) => Some((&g.start, &g.packed, &g.cell, g.mask)),
            _ => None,
        }
    }

    /// Whether pairs are enumerated per visiting particle
    /// ([`Grid::for_each_forward`]) rather than per bucket
    /// ([`Grid::for_each_bucket_pair`], `MultiCell`).
    pub fn per_particle(&self) -> bool {
        !matches!(self, Grid::Multi(_))
    }

    /// Number of buckets (`MultiCell` work is split by bucket).
    pub fn buckets(&self) -> usize {
        match self {
            Grid::Linked(g) => g.head.len(),
            Grid::Sorted(g) => g.start.len() - 1,
            Grid::Multi(g) => g.count.len(),
        }
    }

    /// `LinkedCells`, `SortedCells`: calls `f(j, key)` for every candidate
    /// pair (p, j) that the serial backend's scatter meets while visiting
    /// `p` — partners `j > p` in `p`'s own cell and every particle of its 13
    /// forward neighbour cells (`HALF_NEIGHBOURS`), so each unordered pair
    /// is met from exactly one side.
    ///
    /// `key` ranks the partner in the serial walk order: neighbour cell
    /// first, then position inside the cell, which is ascending index for
    /// the serial `SortedCells` (a stable sort) and descending index for
    /// the serial `LinkedCells` (lists built by prepending in index order).
    /// The parallel builds leave the order inside a bucket to thread
    /// interleaving; sorting a particle's contacts by `key` restores the
    /// serial order, so results are deterministic and equal to serial.
    #[inline]
    pub fn for_each_forward(&self, p: usize, x: &[R::V], mut f: impl FnMut(u32, u64, R::V)) {
        match self {
            Grid::Linked(g) => {
                let n = g.next.len();
                let cp = g.cell[p];
                for (k, &o) in HALF_NEIGHBOURS.iter().enumerate() {
                    let c = offset(cp, o);
                    let mut j = g.head[cell_hash(c, g.mask) as usize].load(Relaxed);
                    // A list never holds more than N particles: the cap makes
                    // a corrupted list impossible to loop on forever.
                    let mut walked = 0;
                    while j != NONE && walked < n {
                        let ju = j as usize;
                        if (k > 0 || ju > p) && g.cell[ju] == c {
                            f(j, ((k as u64) << 32) | (u32::MAX - j) as u64, x[ju]);
                        }
                        j = g.next[ju];
                        walked += 1;
                    }
                }
            }
            Grid::Sorted(g) => {
                let cp = g.cell[p];
                for (k, &o) in HALF_NEIGHBOURS.iter().enumerate() {
                    let c = offset(cp, o);
                    let b = cell_hash(c, g.mask) as usize;
                    let (s, e) = (g.start[b] as usize, g.start[b + 1] as usize);
                    for e in &g.packed[s..e] {
                        if (k > 0 || e.idx as usize > p) && e.cell == c {
                            f(e.idx, ((k as u64) << 32) | e.idx as u64, e.x);
                        }
                    }
                }
            }
            Grid::Multi(_) => unreachable!("MultiCell pairs are enumerated per bucket"),
        }
    }

    /// `MultiCell`: calls `f(i, j)` (i < j) for every pair owned by bucket
    /// `b` (lower-corner rule), in the serial backend's order: entries in
    /// bucket order (counting-sorted by particle, then corner), each entry
    /// with the entries after it.
    #[inline]
    pub fn for_each_bucket_pair(&self, b: usize, mut f: impl FnMut(u32, u32)) {
        let Grid::Multi(g) = self else {
            unreachable!("only MultiCell pairs are enumerated per bucket")
        };
        let bucket = &g.entries[g.start[b] as usize..g.start[b + 1] as usize];
        for (k, &(i, c)) in bucket.iter().enumerate() {
            for &(j, cj) in &bucket[k + 1..] {
                if cj != c {
                    continue;
                }
                let (i, j) = (i.min(j), i.max(j));
                let (iu, ju) = (i as usize, j as usize);
                if owns_pair(g.lo[iu], g.hi[iu], g.lo[ju], g.hi[ju], c, g.inv_cell) {
                    f(i, j);
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use particula_core::glam::Vec3;

    /// A deterministic cloud: positions in a 12³ box (dense: many particles
    /// per cell), radii 0.2–0.5, a few exact duplicates and far outliers.
    fn cloud(n: usize) -> (Vec<Vec3>, Attribute<f32>) {
        let mut s = 0x1234_5678_u64;
        let mut next = || {
            s = s
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            (s >> 40) as f32 / (1u64 << 24) as f32
        };
        let mut x: Vec<Vec3> = (0..n)
            .map(|_| Vec3::new(next(), next(), next()) * 12.0 - 6.0)
            .collect();
        let r: Vec<f32> = (0..n).map(|_| 0.2 + 0.3 * next()).collect();
        x[7] = x[3];
        x[11] = Vec3::new(1e7, -3e6, 2e7);
        x[12] = Vec3::new(1e7, -3e6, 2e7);
        (x, Attribute::PerParticle(r))
    }

    fn brute(x: &[Vec3], r: &Attribute<f32>) -> Vec<(u32, u32)> {
        let mut out = vec![];
        for i in 0..x.len() {
            for j in i + 1..x.len() {
                let rest = r.get(i) + r.get(j);
                if (x[j] - x[i]).length_squared() < rest * rest {
                    out.push((i as u32, j as u32));
                }
            }
        }
        out
    }

    #[test]
    fn every_strategy_finds_each_overlapping_pair_exactly_once() {
        let (x, r) = cloud(3000);
        let expected = brute(&x, &r);
        assert!(expected.len() > 1000);
        for strategy in GridStrategy::ALL {
            let mut g = Grid::<f32>::new(strategy, x.len(), 1.0001);
            g.build(&x, &r);
            let mut pairs = vec![];
            if g.per_particle() {
                for p in 0..x.len() {
                    g.for_each_forward(p, &x, |j, _, xj| {
                        assert_eq!(xj, x[j as usize]);
                        pairs.push(((p as u32).min(j), (p as u32).max(j)));
                    });
                }
            } else {
                for b in 0..g.buckets() {
                    g.for_each_bucket_pair(b, |i, j| {
                        assert!(i < j);
                        pairs.push((i, j));
                    });
                }
            }
            let candidates = pairs.len();
            pairs.sort_unstable();
            pairs.dedup();
            assert_eq!(
                pairs.len(),
                candidates,
                "{strategy:?}: a pair reported twice"
            );
            let found: Vec<_> = pairs
                .into_iter()
                .filter(|&(i, j)| {
                    let rest = r.get(i as usize) + r.get(j as usize);
                    (x[j as usize] - x[i as usize]).length_squared() < rest * rest
                })
                .collect();
            assert_eq!(found, expected, "{strategy:?}");
            assert!(g.bytes() > 0);
        }
    }

    #[test]
    fn rebuilds_follow_moving_particles() {
        let (mut x, r) = cloud(500);
        for strategy in GridStrategy::ALL {
            let mut g = Grid::<f32>::new(strategy, x.len(), 1.0001);
            for round in 0..3 {
                for p in x.iter_mut() {
                    *p += Vec3::new(0.37, -0.21, 0.05) * round as f32;
                }
                g.build(&x, &r);
                g.refresh(&x);
                let mut n = 0;
                if g.per_particle() {
                    for p in 0..x.len() {
                        g.for_each_forward(p, &x, |j, _, _| {
                            let rest = r.get(p) + r.get(j as usize);
                            n += ((x[j as usize] - x[p]).length_squared() < rest * rest) as usize;
                        });
                    }
                } else {
                    for b in 0..g.buckets() {
                        g.for_each_bucket_pair(b, |i, j| {
                            let rest = r.get(i as usize) + r.get(j as usize);
                            n += ((x[j as usize] - x[i as usize]).length_squared() < rest * rest)
                                as usize;
                        });
                    }
                }
                assert_eq!(n, brute(&x, &r).len(), "{strategy:?} round {round}");
            }
        }
    }

    #[test]
    fn scan_is_exclusive_and_sets_cursors() {
        let count: Vec<AtomicU32> = (0..40_000u32).map(|i| AtomicU32::new(i % 3)).collect();
        let mut start = vec![0u32; count.len() + 1];
        scan(&count, &mut start);
        let mut acc = 0;
        for (i, c) in count.iter().enumerate() {
            assert_eq!(start[i], acc);
            assert_eq!(c.load(Relaxed), acc);
            acc += i as u32 % 3;
        }
        assert_eq!(start[count.len()], acc);
    }
}
