//! The parallel pipeline at one precision (DESIGN §3).

use crate::grid::Grid;
use particula_core::graph::{colour_bars, Csr};
use particula_core::grid::{cell_hash, offset, HALF_NEIGHBOURS};
use particula_core::math::{guide_correction, integrate, pair_corrections, point_correction};
use particula_core::state::{collide_particle, run_substep, Model, State};
use particula_core::{Order, Plan, Real, Stage, Stages, StepStats, Vector};
use rayon::prelude::*;
use std::marker::PhantomData;
use std::sync::atomic::{AtomicU32, AtomicU64, Ordering::Relaxed};

/// Particles per parallel work item: large enough that scheduling costs
/// little next to the work, small enough to balance two to many cores.
const CHUNK: usize = 2048;

/// Batches (bars, anchored particles) below this size run on the calling
/// thread: a parallel dispatch costs more than the work.
const SERIAL_BELOW: usize = 2048;

/// Shared mutable access to `x` and `d` for writes at *distinct* indices
/// from several threads.
///
/// Rayon's safe splitting gives each task a contiguous slice; a colour batch
/// or a list of anchored particles touches scattered particles instead.
/// Callers guarantee that no index is written by two tasks of one parallel
/// operation, and that nothing else reads or writes those indices meanwhile.
#[derive(Clone, Copy)]
struct Disjoint<'a, V> {
    x: *mut V,
    d: *mut V,
    len: usize,
    _life: PhantomData<&'a mut [V]>,
}

// SAFETY: `Disjoint` is only a pair of pointers into slices borrowed mutably
// for 'a; every use (below) writes disjoint indices per task, so sharing it
// between threads cannot create a data race. V: Send is required because
// values are written from other threads.
unsafe impl<V: Send> Send for Disjoint<'_, V> {}
// SAFETY: as above.
unsafe impl<V: Send> Sync for Disjoint<'_, V> {}

impl<'a, V: Vector> Disjoint<'a, V> {
    fn new(x: &'a mut [V], d: &'a mut [V]) -> Self {
        assert_eq!(x.len(), d.len());
        Disjoint {
            x: x.as_mut_ptr(),
            d: d.as_mut_ptr(),
            len: x.len(),
            _life: PhantomData,
        }
    }

    /// Reads x\[i\].
    ///
    /// # Safety
    /// No other task writes index `i` during the parallel operation.
    #[inline]
    unsafe fn x(&self, i: usize) -> V {
        assert!(i < self.len);
        // SAFETY: in bounds (checked); no concurrent writer by the contract.
        unsafe { *self.x.add(i) }
    }

    /// Adds `dx` to x\[i\] and d\[i\].
    ///
    /// # Safety
    /// No other task reads or writes index `i` during the parallel operation.
    #[inline]
    unsafe fn add(&self, i: usize, dx: V) {
        assert!(i < self.len);
        // SAFETY: in bounds (checked); exclusive access to i by the contract.
        unsafe {
            *self.x.add(i) += dx;
            *self.d.add(i) += dx;
        }
    }
}

/// Per-particle constraint lists (CSR) for the anchor and guide gathers:
/// the particles that have at least one, ascending, and each one's items in
/// scene order (the serial order of accumulation).
#[derive(Debug)]
struct Gather {
    particles: Vec<u32>,
    csr: Csr,
}

impl Gather {
    fn new(
        n: usize,
        owners: impl Iterator<Item = u32> + Clone,
        free: impl Fn(usize) -> bool,
    ) -> Self {
        let csr = Csr::build(n, owners.enumerate().map(|(k, p)| (p, k as u32)));
        let particles = (0..n)
            .filter(|&p| free(p) && !csr.row(p).is_empty())
            .map(|p| p as u32)
            .collect();
        Gather { particles, csr }
    }
}

/// Simulation state at precision `R`.
#[derive(Debug)]
pub struct Sim<R: Real> {
    pub(crate) state: State<R>,
    model: Model<R>,
    stages: Stages,
    grid: Option<Grid<R>>,
    /// Buffers of the contact pass.
    contact: Option<ContactBuffers<R::V>>,
    /// Bar colour batches (coloured order).
    colours: Option<Csr>,
    /// Jacobi bars: free particle → slots `2k` (end a of bar k) or
    /// `2k + 1` (end b) of its incident bars that can act (w_a + w_b > 0),
    /// in bar order.
    bar_refs: Csr,
    /// Free particles with at least one such slot, ascending (Jacobi bars).
    bar_particles: Vec<u32>,
    /// Both corrections of every bar in the current pass, by slot.
    bar_d: Vec<R::V>,
    anchors: Option<Gather>,
    guides: Option<Gather>,
    /// Whether the grid's copy of the positions is current (just built).
    fresh: bool,
}

impl<R: Real> Sim<R> {
    /// State, model and the buffers the plan needs, nothing more.
    pub fn new(plan: &Plan) -> Self {
        let state = State::<R>::new(plan);
        let model = Model::<R>::new(plan);
        let stages = plan.stages();
        let n = state.len();
        let strategy = plan.scene().collisions.strategy;
        let free: Vec<bool> = (0..n).map(|i| state.inv_mass.get(i) > R::ZERO).collect();
        let grid = if stages.has(Stage::Contacts) {
            model.cell.map(|c| Grid::new(strategy, n, c))
        } else {
            None
        };
        let contact = grid.as_ref().map(|_| ContactBuffers::new(n));
        let has_bars = stages.has(Stage::Bars);
        let colours = (has_bars && model.order == Order::Coloured)
            .then(|| colour_bars(n, &model.bar_pairs()));
        let jacobi_bars = has_bars && model.order == Order::Jacobi;
        let (bar_refs, bar_particles, bar_d) = if jacobi_bars {
            // A bar with both ends pinned never acts (pair_corrections
            // returns None exactly when w_a + w_b <= 0, a constant).
            let w = |i: u32| state.inv_mass.get(i as usize);
            let slots = model
                .bars
                .iter()
                .enumerate()
                .filter(|(_, b)| w(b.a) + w(b.b) > R::ZERO)
                .flat_map(|(k, b)| [(b.a, 2 * k as u32), (b.b, 2 * k as u32 + 1)])
                .filter(|&(p, _)| free[p as usize]);
            let refs = Csr::build(n, slots);
            let ps = (0..n)
                .filter(|&p| !refs.row(p).is_empty())
                .map(|p| p as u32)
                .collect();
            (refs, ps, vec![R::V::ZERO; 2 * model.bars.len()])
        } else {
            (Csr::default(), Vec::new(), Vec::new())
        };
        let anchors = stages
            .has(Stage::Anchors)
            .then(|| Gather::new(n, model.anchors.iter().map(|a| a.particle), |p| free[p]));
        let guides = stages
            .has(Stage::Guides)
            .then(|| Gather::new(n, model.guides.iter().map(|g| g.particle), |p| free[p]));
        Sim {
            state,
            model,
            stages,
            grid,
            contact,
            colours,
            bar_refs,
            bar_particles,
            bar_d,
            anchors,
            guides,
            fresh: false,
        }
    }

    /// Bytes held by the grid (0 without one).
    pub fn grid_bytes(&self) -> usize {
        self.grid.as_ref().map_or(0, |g| g.bytes()) + self.contact.as_ref().map_or(0, |c| c.bytes())
    }

    /// One substep: integrate, grid, `iterations` relaxation sweeps.
    pub fn substep(&mut self, stats: &mut StepStats) {
        run_substep(
            self.stages,
            self.model.iterations,
            stats,
            |stage, stats| match stage {
                Stage::Integrate => self.integrate(),
                Stage::Grid => {
                    if let Some(g) = self.grid.as_mut() {
                        g.build(&self.state.x, &self.state.radius);
                        self.fresh = true;
                    }
                }
                Stage::Bars => match self.model.order {
                    Order::Coloured => self.bars_coloured(),
                    _ => self.bars_jacobi(),
                },
                Stage::Anchors => self.anchors(),
                Stage::Guides => self.guides(),
                Stage::Contacts => self.contacts(stats),
                Stage::Colliders => self.colliders(),
            },
        );
    }

    /// Integration (seed eq. 7), every free particle, in parallel.
    fn integrate(&mut self) {
        let State { x, d, inv_mass, .. } = &mut self.state;
        let (a, damping) = (self.model.accel_h2, self.model.damping);
        let inv_mass = &*inv_mass;
        x.par_chunks_mut(CHUNK)
            .zip(d.par_chunks_mut(CHUNK))
            .enumerate()
            .for_each(|(c, (xs, ds))| {
                for (k, (x, d)) in xs.iter_mut().zip(ds).enumerate() {
                    if inv_mass.get(c * CHUNK + k) > R::ZERO {
                        integrate(x, d, a, damping);
                    }
                }
            });
    }

    /// Colliders: each free particle, each collider in scene order, in place.
    fn colliders(&mut self) {
        let State {
            x,
            d,
            radius,
            inv_mass,
        } = &mut self.state;
        let (radius, inv_mass) = (&*radius, &*inv_mass);
        let colliders = &self.model.colliders;
        x.par_chunks_mut(CHUNK)
            .zip(d.par_chunks_mut(CHUNK))
            .enumerate()
            .for_each(|(c, (xs, ds))| {
                for (k, (x, d)) in xs.iter_mut().zip(ds).enumerate() {
                    let i = c * CHUNK + k;
                    if inv_mass.get(i) > R::ZERO {
                        collide_particle(x, d, radius.get(i), colliders, i as u32);
                    }
                }
            });
    }

    /// Jacobi bars in two parallel phases: every bar's pair of corrections
    /// is computed once (`pair_corrections`, as the serial scatter), then
    /// each particle sums its incident bars' corrections in bar order — the
    /// order in which the serial backend accumulates them, so the result is
    /// bit-identical to it.
    fn bars_jacobi(&mut self) {
        let State { x, d, inv_mass, .. } = &mut self.state;
        let (bars, model) = (&self.model.bars, &self.model);
        let (xr, inv_mass) = (&*x, &*inv_mass);
        // Plain loops inside fixed chunks: the compiler inlines the math
        // and the core overlaps the square roots and divisions of
        // neighbouring bars.
        self.bar_d
            .par_chunks_mut(2 * CHUNK)
            .enumerate()
            .for_each(|(c, out)| {
                for (o, b) in out.chunks_exact_mut(2).zip(&bars[c * CHUNK..]) {
                    let (a, bb) = (b.a as usize, b.b as usize);
                    if let Some((da, db)) = b.corrections(xr[a], xr[bb], inv_mass) {
                        o[0] = da;
                        o[1] = db;
                    }
                }
            });
        let (bar_d, refs) = (&self.bar_d, &self.bar_refs);
        per_particle(x, d, &self.bar_particles, |p, _| {
            let row = &refs.items[refs.offsets[p] as usize..refs.offsets[p + 1] as usize];
            let mut sum = R::V::ZERO;
            for &slot in row {
                sum += bar_d[slot as usize];
            }
            Some(sum * model.jacobi_scale(row.len() as u32))
        });
    }

    /// Coloured bars: batch after batch, each batch's bars in parallel, in
    /// place and unscaled — bit-identical to the serial coloured order,
    /// since bars of one batch share no particle.
    fn bars_coloured(&mut self) {
        let colours = self
            .colours
            .as_ref()
            .expect("colours exist for the coloured order");
        let State { x, d, inv_mass, .. } = &mut self.state;
        let inv_mass = &*inv_mass;
        let bars = &self.model.bars;
        let shared = Disjoint::new(x, d);
        let project = |k: u32| {
            let b = &bars[k as usize];
            let (a, bb) = (b.a as usize, b.b as usize);
            // SAFETY: within one colour batch no two bars share a particle
            // (colour_bars' contract, checked by its tests), so this task is
            // the only one reading or writing a and bb while the batch runs.
            unsafe {
                if let Some((da, db)) = b.corrections(shared.x(a), shared.x(bb), inv_mass) {
                    shared.add(a, da);
                    shared.add(bb, db);
                }
            }
        };
        for c in 0..colours.rows() {
            let row = colours.row(c);
            if row.len() < SERIAL_BELOW {
                row.iter().for_each(|&k| project(k));
            } else {
                row.par_iter()
                    .with_min_len(CHUNK / 4)
                    .for_each(|&k| project(k));
            }
        }
    }

    /// Anchors (a Jacobi stage): each anchored particle sums its anchors'
    /// corrections in scene order; they read only its own position, so the
    /// update is done in place.
    fn anchors(&mut self) {
        let g = self.anchors.as_ref().expect("anchor lists exist");
        let anchors = &self.model.anchors;
        own_position_stage(&mut self.state, &self.model, g, |k, xp| {
            let a = &anchors[k as usize];
            point_correction(xp, a.point, a.distance, a.particle)
        });
    }

    /// Guides (a Jacobi stage), as anchors.
    fn guides(&mut self) {
        let g = self.guides.as_ref().expect("guide lists exist");
        let guides = &self.model.guides;
        own_position_stage(&mut self.state, &self.model, g, |k, xp| {
            let gd = &guides[k as usize];
            guide_correction(xp, &gd.shape, gd.distance, gd.particle)
        });
    }

    /// Contacts (a Jacobi stage) as a per-particle gather over the grid:
    /// every particle reads the positions of the stage start (`x`) and
    /// writes its new position into `x_new`; then the buffers swap.
    ///
    /// Contacts (a Jacobi stage) in two parallel phases, reproducing the
    /// serial scatter's order of accumulation (so results are bit-identical
    /// to serial Jacobi for every strategy, and independent of threads):
    ///
    /// 1. *Find*: work units (chunks of visiting particles, or of buckets
    ///    for `MultiCell`) enumerate their pairs as the serial backend does
    ///    — each unordered pair once, from the half neighbourhood — and
    ///    record every projected pair `(a, b, Δx_a, Δx_b)` from
    ///    `pair_corrections`, computed once per pair. A visitor's contacts
    ///    are sorted by the search's serial-order key, so the records, unit
    ///    after unit, are in exactly the serial order.
    /// 2. *Apply*: a counting sort by particle (histogram, scan, scatter of
    ///    record references) transposes the records; each particle sorts
    ///    its few references by record order, sums them in that order
    ///    (the serial accumulation), scales by `jacobi_scale(count)` and
    ///    updates x and d in place.
    ///
    /// Statistics count each unordered pair once, as the serial backend.
    fn contacts(&mut self, stats: &mut StepStats) {
        let grid = self.grid.as_mut().expect("a grid exists when contacts run");
        if !self.fresh {
            grid.refresh(&self.state.x);
        }
        self.fresh = false;
        let grid = &*grid;
        let cs = self
            .contact
            .as_mut()
            .expect("contact buffers exist with a grid");
        let State {
            x,
            d,
            radius,
            inv_mass,
        } = &mut self.state;
        let (xr, radius, inv_mass, model) = (&*x, &*radius, &*inv_mass, &self.model);
        let n = xr.len();
        let project = |i: u32, j: u32, xi: R::V, xj: R::V| {
            let (a, b) = (i as usize, j as usize);
            let rest = radius.get(a) + radius.get(b);
            pair_corrections(xi, xj, inv_mass.get(a), inv_mass.get(b), rest, true, i, j)
        };

        // Phase 1: find, unit by unit.
        let units = if grid.per_particle() {
            n.div_ceil(CHUNK)
        } else {
            grid.buckets().div_ceil(CHUNK)
        };
        if cs.recs.len() < units {
            cs.recs.resize_with(units, Vec::new);
        }
        let tests: u64 = cs.recs[..units]
            .par_iter_mut()
            .enumerate()
            .map(|(u, out)| {
                out.clear();
                let mut tests = 0u64;
                let lo = u * CHUNK;
                if let Some((start, packed, cell, mask)) = grid.sorted_parts() {
                    // The same walk as Grid::for_each_forward, written out so
                    // the overlap test stays in registers (the hot loop).
                    let mut mine: Vec<(u64, Rec<R::V>)> = Vec::new();
                    for p in lo..(lo + CHUNK).min(n) {
                        mine.clear();
                        let (xp, rp) = (xr[p], radius.get(p));
                        let cp = cell[p];
                        for (k, &o) in HALF_NEIGHBOURS.iter().enumerate() {
                            let c = offset(cp, o);
                            let b = cell_hash(c, mask) as usize;
                            for e in &packed[start[b] as usize..start[b + 1] as usize] {
                                let j = e.idx;
                                let up = j as usize > p;
                                if (k > 0 || up) && e.cell == c {
                                    tests += 1;
                                    let (a, b, xa, xb) = if up {
                                        (p as u32, j, xp, e.x)
                                    } else {
                                        (j, p as u32, e.x, xp)
                                    };
                                    let rest = rp + radius.get(j as usize);
                                    // pair_corrections' own inequality test
                                    // (operands in its order), then the call.
                                    if (xb - xa).length_squared() < rest * rest {
                                        let (ra, rb) =
                                            (radius.get(a as usize), radius.get(b as usize));
                                        if let Some((da, db)) = project_contact(
                                            xa,
                                            xb,
                                            inv_mass.get(a as usize),
                                            inv_mass.get(b as usize),
                                            ra + rb,
                                            a,
                                            b,
                                        ) {
                                            mine.push((
                                                ((k as u64) << 32) | j as u64,
                                                Rec { a, b, da, db },
                                            ));
                                        }
                                    }
                                }
                            }
                        }
                        if mine.len() > 1 {
                            mine.sort_unstable_by_key(|e| e.0);
                        }
                        out.extend(mine.iter().map(|e| e.1));
                    }
                } else if grid.per_particle() {
                    let mut mine: Vec<(u64, Rec<R::V>)> = Vec::new();
                    for p in lo..(lo + CHUNK).min(n) {
                        mine.clear();
                        let xp = xr[p];
                        grid.for_each_forward(p, xr, |j, key, xj| {
                            tests += 1;
                            let (a, b) = ((p as u32).min(j), (p as u32).max(j));
                            let (xa, xb) = if j > p as u32 { (xp, xj) } else { (xj, xp) };
                            if let Some((da, db)) = project(a, b, xa, xb) {
                                mine.push((key, Rec { a, b, da, db }));
                            }
                        });
                        if mine.len() > 1 {
                            mine.sort_unstable_by_key(|e| e.0);
                        }
                        out.extend(mine.iter().map(|e| e.1));
                    }
                } else {
                    for b in lo..(lo + CHUNK).min(grid.buckets()) {
                        grid.for_each_bucket_pair(b, |i, j| {
                            tests += 1;
                            if let Some((da, db)) = project(i, j, xr[i as usize], xr[j as usize]) {
                                out.push(Rec { a: i, b: j, da, db });
                            }
                        });
                    }
                }
                tests
            })
            .sum();
        let recs = &cs.recs[..units];
        let contacts: usize = recs.iter().map(Vec::len).sum();
        stats.pair_tests += tests;
        stats.contacts += contacts as u64;
        if contacts == 0 {
            return;
        }

        // Phase 2: transpose by particle (free particles only, as serial).
        let free = |i: u32| inv_mass.get(i as usize) > R::ZERO;
        // `count` is all zero here: new, or reset by the last apply pass.
        let count = &cs.count;
        recs.par_iter().for_each(|u| {
            for r in u {
                if free(r.a) {
                    count[r.a as usize].fetch_add(1, Relaxed);
                }
                if free(r.b) {
                    count[r.b as usize].fetch_add(1, Relaxed);
                }
            }
        });
        crate::grid::scan(&cs.count, &mut cs.start);
        let total = cs.start[n] as usize;
        if cs.refs.len() < total {
            let more = total - cs.refs.len();
            cs.refs.extend((0..more).map(|_| AtomicU64::new(0)));
        }
        let (count, refs) = (&cs.count, &cs.refs);
        recs.par_iter().enumerate().for_each(|(u, v)| {
            for (k, r) in v.iter().enumerate() {
                // Reference = record order (unit, index) and side.
                let key = ((u as u64) << 32) | ((k as u64) << 1);
                if free(r.a) {
                    let slot = count[r.a as usize].fetch_add(1, Relaxed);
                    refs[slot as usize].store(key, Relaxed);
                }
                if free(r.b) {
                    let slot = count[r.b as usize].fetch_add(1, Relaxed);
                    refs[slot as usize].store(key | 1, Relaxed);
                }
            }
        });
        let (start, count) = (&cs.start, &cs.count);
        x.par_chunks_mut(CHUNK)
            .zip(d.par_chunks_mut(CHUNK))
            .enumerate()
            .for_each_init(Vec::new, |buf: &mut Vec<u64>, (c, (xs, ds))| {
                for (k, (xp, dp)) in xs.iter_mut().zip(ds).enumerate() {
                    let p = c * CHUNK + k;
                    // Reset the cursor for the next pass (saves a pass).
                    count[p].store(0, Relaxed);
                    let (s, e) = (start[p] as usize, start[p + 1] as usize);
                    if s == e {
                        continue;
                    }
                    buf.clear();
                    buf.extend(refs[s..e].iter().map(|a| a.load(Relaxed)));
                    if buf.len() > 1 {
                        buf.sort_unstable();
                    }
                    let mut sum = R::V::ZERO;
                    for &key in buf.iter() {
                        let r = &recs[(key >> 32) as usize][((key & 0xffff_ffff) >> 1) as usize];
                        sum += if key & 1 == 0 { r.da } else { r.db };
                    }
                    let dx = sum * model.jacobi_scale(buf.len() as u32);
                    *xp += dx;
                    *dp += dx;
                }
            });
    }
}

/// The contact projection, out of line so the search loop stays small.
#[inline(never)]
fn project_contact<V: Vector>(
    xa: V,
    xb: V,
    wa: V::S,
    wb: V::S,
    rest: V::S,
    a: u32,
    b: u32,
) -> Option<(V, V)> {
    pair_corrections(xa, xb, wa, wb, rest, true, a, b)
}

/// A projected contact: particles a < b and their corrections.
#[derive(Clone, Copy, Debug)]
struct Rec<V> {
    a: u32,
    b: u32,
    da: V,
    db: V,
}

/// Buffers of the contact pass, kept between passes (no allocation once
/// warm).
#[derive(Debug)]
struct ContactBuffers<V> {
    /// Records per work unit.
    recs: Vec<Vec<Rec<V>>>,
    /// Per-particle reference counts, then scatter cursors.
    count: Vec<AtomicU32>,
    /// Per-particle reference starts (length N + 1).
    start: Vec<u32>,
    /// References (unit << 32 | index << 1 | side), grouped by particle.
    refs: Vec<AtomicU64>,
}

impl<V> ContactBuffers<V> {
    fn new(n: usize) -> Self {
        ContactBuffers {
            recs: Vec::new(),
            count: (0..n).map(|_| AtomicU32::new(0)).collect(),
            start: vec![0; n + 1],
            refs: Vec::new(),
        }
    }

    fn bytes(&self) -> usize {
        self.recs
            .iter()
            .map(|v| v.capacity() * std::mem::size_of::<Rec<V>>())
            .sum::<usize>()
            + self.count.capacity() * 4
            + self.start.capacity() * 4
            + self.refs.capacity() * 8
    }
}

/// For each particle of a strictly ascending `list`, computes a correction
/// from its own position (`f(p, x_p)`) and adds it to x_p and d_p, in place
/// (nothing when `f` returns `None`).
fn per_particle<V: Vector>(
    x: &mut [V],
    d: &mut [V],
    list: &[u32],
    f: impl Fn(usize, V) -> Option<V> + Sync,
) {
    debug_assert!(list.windows(2).all(|w| w[0] < w[1]));
    if list.len() < SERIAL_BELOW {
        for &p in list {
            let p = p as usize;
            if let Some(dx) = f(p, x[p]) {
                x[p] += dx;
                d[p] += dx;
            }
        }
        return;
    }
    let shared = Disjoint::new(x, d);
    list.par_iter().with_min_len(CHUNK).for_each(|&p| {
        let p = p as usize;
        // SAFETY: `list` is strictly ascending, so index p belongs to this
        // task alone; f reads only x_p.
        unsafe {
            if let Some(dx) = f(p, shared.x(p)) {
                shared.add(p, dx);
            }
        }
    });
}

/// A Jacobi stage of constraints that read only their own particle
/// (anchors, guides): each listed particle sums `correction(k, x_p)` over its
/// constraints `k` in scene order, scales by `jacobi_scale(count)` and
/// updates itself in place.
fn own_position_stage<R: Real>(
    state: &mut State<R>,
    model: &Model<R>,
    g: &Gather,
    correction: impl Fn(u32, R::V) -> R::V + Sync,
) {
    per_particle(&mut state.x, &mut state.d, &g.particles, |p, xp| {
        let mut sum = R::V::ZERO;
        let row = g.csr.row(p);
        for &k in row {
            sum += correction(k, xp);
        }
        Some(sum * model.jacobi_scale(row.len() as u32))
    });
}
