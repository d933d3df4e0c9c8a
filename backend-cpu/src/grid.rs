//! The three grid strategies of DESIGN §4, serial (seed §3.2).
//!
//! All three hash cell coordinates into `table_size(N)` buckets
//! ([`particula_core::grid`]) so the world is unbounded, and compare stored
//! cell coordinates on every lookup so cells sharing a bucket never mix.
//! Every strategy reports each candidate pair once, as `(i, j)` with i < j.
//! `LinkedCells` and `SortedCells` walk the cell and its 13 forward
//! neighbours ([`HALF_NEIGHBOURS`]), half of the 27, to find each pair once.

use glam::IVec3;
use particula_core::grid::{cell_hash, offset, table_size, HALF_NEIGHBOURS, NONE};
use particula_core::scene::{Attribute, GridStrategy};
use particula_core::{Real, Vector};

/// A built grid.
#[derive(Debug)]
pub enum Grid<R: Real> {
    /// Seed method 1, figure 4: `head[bucket]` + auxiliary `next[N]`.
    Linked(Linked<R>),
    /// Seed method 2: insertion in every touched cell, lower-corner rule.
    Multi(Multi<R>),
    /// Counting sort by cell.
    Sorted(Sorted<R>),
}

/// Linked cells (seed figure 4).
///
/// The seed appends to a cell's list by walking it (particle 5 in the cell,
/// 9 at `aux[5]`, 13 at `aux[9]`); this prepends instead (`next[i] =
/// head[c]; head[c] = i`), the same two arrays with O(1) insertion — and the
/// same structure the parallel backends build with an atomic exchange on
/// `head`. Only the order inside a list differs.
#[derive(Debug)]
pub struct Linked<R: Real> {
    inv_cell: R,
    mask: u32,
    head: Vec<u32>,
    next: Vec<u32>,
    cell: Vec<IVec3>,
}

/// Multi-cell insertion with the lower-corner rule (DESIGN §4): a pair is
/// tested only in the cell holding the lower corner of the intersection of
/// the two bounding boxes, which both particles touch and which is unique —
/// no table of tested pairs (the seed's) is needed.
#[derive(Debug)]
pub struct Multi<R: Real> {
    inv_cell: R,
    mask: u32,
    /// Bucket starts into `entries`, length buckets + 1.
    start: Vec<u32>,
    /// (particle, cell) entries sorted by bucket.
    entries: Vec<(u32, IVec3)>,
    lo: Vec<R::V>,
    hi: Vec<R::V>,
    scratch: Vec<(u32, u32, IVec3)>,
}

/// Counting sort of particle indices by bucket (stable: within a bucket by
/// index, so the result is deterministic).
#[derive(Debug)]
pub struct Sorted<R: Real> {
    inv_cell: R,
    mask: u32,
    start: Vec<u32>,
    sorted: Vec<u32>,
    cell: Vec<IVec3>,
}

fn bytes<T>(v: &Vec<T>) -> usize {
    v.capacity() * std::mem::size_of::<T>()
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
                head: vec![NONE; m],
                next: vec![NONE; n],
                cell: vec![IVec3::ZERO; n],
            }),
            GridStrategy::MultiCell => Grid::Multi(Multi {
                inv_cell,
                mask,
                start: vec![0; m + 1],
                entries: Vec::with_capacity(n),
                lo: vec![R::V::ZERO; n],
                hi: vec![R::V::ZERO; n],
                scratch: Vec::with_capacity(n),
            }),
            GridStrategy::SortedCells => Grid::Sorted(Sorted {
                inv_cell,
                mask,
                start: vec![0; m + 1],
                sorted: vec![0; n],
                cell: vec![IVec3::ZERO; n],
            }),
        }
    }

    /// Bytes held.
    pub fn bytes(&self) -> usize {
        match self {
            Grid::Linked(g) => bytes(&g.head) + bytes(&g.next) + bytes(&g.cell),
            Grid::Multi(g) => {
                bytes(&g.start)
                    + bytes(&g.entries)
                    + bytes(&g.lo)
                    + bytes(&g.hi)
                    + bytes(&g.scratch)
            }
            Grid::Sorted(g) => bytes(&g.start) + bytes(&g.sorted) + bytes(&g.cell),
        }
    }

    /// Rebuilds from positions and radii.
    pub fn build(&mut self, x: &[R::V], radius: &Attribute<R>) {
        match self {
            Grid::Linked(g) => {
                g.head.fill(NONE);
                for (i, p) in x.iter().enumerate() {
                    let c = p.cell(g.inv_cell);
                    g.cell[i] = c;
                    let b = cell_hash(c, g.mask) as usize;
                    g.next[i] = g.head[b];
                    g.head[b] = i as u32;
                }
            }
            Grid::Sorted(g) => {
                g.start.fill(0);
                for (i, p) in x.iter().enumerate() {
                    let c = p.cell(g.inv_cell);
                    g.cell[i] = c;
                    g.start[cell_hash(c, g.mask) as usize + 1] += 1;
                }
                for b in 0..g.start.len() - 1 {
                    g.start[b + 1] += g.start[b];
                }
                // Scatter in index order (stable within a bucket), using the
                // starts as write cursors, then shift them back into place.
                let m = g.start.len() - 1;
                for i in 0..x.len() {
                    let b = cell_hash(g.cell[i], g.mask) as usize;
                    let slot = g.start[b];
                    g.sorted[slot as usize] = i as u32;
                    g.start[b] += 1;
                }
                for b in (1..=m).rev() {
                    g.start[b] = g.start[b - 1];
                }
                g.start[0] = 0;
            }
            Grid::Multi(g) => {
                g.scratch.clear();
                for (i, p) in x.iter().enumerate() {
                    let r = R::V::splat(radius.get(i));
                    let (lo, hi) = (*p - r, *p + r);
                    g.lo[i] = lo;
                    g.hi[i] = hi;
                    let (c0, c1) = (lo.cell(g.inv_cell), hi.cell(g.inv_cell));
                    // Cell edge >= diameter: at most 2 cells per axis.
                    for cz in [c0.z, c1.z]
                        .into_iter()
                        .take(if c1.z != c0.z { 2 } else { 1 })
                    {
                        for cy in [c0.y, c1.y]
                            .into_iter()
                            .take(if c1.y != c0.y { 2 } else { 1 })
                        {
                            for cx in
                                [c0.x, c1.x]
                                    .into_iter()
                                    .take(if c1.x != c0.x { 2 } else { 1 })
                            {
                                let c = IVec3::new(cx, cy, cz);
                                g.scratch.push((cell_hash(c, g.mask), i as u32, c));
                            }
                        }
                    }
                }
                g.start.fill(0);
                for e in &g.scratch {
                    g.start[e.0 as usize + 1] += 1;
                }
                for b in 0..g.start.len() - 1 {
                    g.start[b + 1] += g.start[b];
                }
                g.entries.clear();
                g.entries.resize(g.scratch.len(), (0, IVec3::ZERO));
                let m = g.start.len() - 1;
                for e in &g.scratch {
                    let slot = &mut g.start[e.0 as usize];
                    g.entries[*slot as usize] = (e.1, e.2);
                    *slot += 1;
                }
                for b in (1..=m).rev() {
                    g.start[b] = g.start[b - 1];
                }
                g.start[0] = 0;
            }
        }
    }

    /// Calls `f(i, j)` (i < j) for every candidate pair and returns how many
    /// there were (the pair tests).
    pub fn for_each_pair(&self, mut f: impl FnMut(u32, u32)) -> u64 {
        let mut tests = 0u64;
        match self {
            Grid::Linked(g) => {
                let n = g.next.len();
                for i in 0..n {
                    let ci = g.cell[i];
                    for (k, &o) in HALF_NEIGHBOURS.iter().enumerate() {
                        let c = offset(ci, o);
                        let mut j = g.head[cell_hash(c, g.mask) as usize];
                        // A list never holds more than N particles: cap the
                        // walk so a corrupted list can never loop forever.
                        let mut walked = 0;
                        while j != NONE && walked < n {
                            if (k > 0 || j as usize > i) && g.cell[j as usize] == c {
                                tests += 1;
                                f((i as u32).min(j), (i as u32).max(j));
                            }
                            j = g.next[j as usize];
                            walked += 1;
                        }
                    }
                }
            }
            Grid::Sorted(g) => {
                for i in 0..g.cell.len() {
                    let ci = g.cell[i];
                    for (k, &o) in HALF_NEIGHBOURS.iter().enumerate() {
                        let c = offset(ci, o);
                        let b = cell_hash(c, g.mask) as usize;
                        for &j in &g.sorted[g.start[b] as usize..g.start[b + 1] as usize] {
                            if (k > 0 || j as usize > i) && g.cell[j as usize] == c {
                                tests += 1;
                                f((i as u32).min(j), (i as u32).max(j));
                            }
                        }
                    }
                }
            }
            Grid::Multi(g) => {
                for b in 0..g.start.len() - 1 {
                    let bucket = &g.entries[g.start[b] as usize..g.start[b + 1] as usize];
                    for (k, &(i, c)) in bucket.iter().enumerate() {
                        for &(j, cj) in &bucket[k + 1..] {
                            if cj != c {
                                continue;
                            }
                            let (i, j) = (i.min(j), i.max(j));
                            if owns_pair(&g.lo, &g.hi, i, j, c, g.inv_cell) {
                                tests += 1;
                                f(i, j);
                            }
                        }
                    }
                }
            }
        }
        tests
    }
}

/// The lower-corner rule of DESIGN §4: particles `i` and `j`, both inserted
/// in cell `c`, are tested in `c` only if their bounding boxes intersect and
/// the lower corner of the intersection, max(lo_i, lo_j), lies in `c`. That
/// corner is componentwise one of the two boxes' own lower corners, so its
/// cell is computed with exactly the same rounding as at insertion.
#[inline]
pub fn owns_pair<V: Vector>(lo: &[V], hi: &[V], i: u32, j: u32, c: IVec3, inv_cell: V::S) -> bool {
    let (li, hi_i, lj, hj) = (
        lo[i as usize],
        hi[i as usize],
        lo[j as usize],
        hi[j as usize],
    );
    for a in 0..3 {
        if li.get(a) > hj.get(a) || lj.get(a) > hi_i.get(a) {
            return false;
        }
    }
    li.max(lj).cell(inv_cell) == c
}
