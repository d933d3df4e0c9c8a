//! The parallel pipeline at one precision (DESIGN §3).

use crate::grid::Grid;
use particula_core::graph::{bar_adjacency, colour_bars, Csr};
use particula_core::math::{guide_correction, integrate, pair_correction_a, pair_corrections, point_correction};
use particula_core::state::{collide_particle, Model, State};
use particula_core::{Order, Plan, Real, Stage, Stages, StepStats, Vector};
use rayon::prelude::*;
use std::marker::PhantomData;
use std::time::Instant;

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
    fn new(n: usize, owners: impl Iterator<Item = u32> + Clone, free: impl Fn(usize) -> bool) -> Self {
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
    /// The second position buffer of the contact gather (x is read, this is
    /// written, then they swap).
    x_new: Vec<R::V>,
    /// Bar colour batches (coloured order).
    colours: Option<Csr>,
    /// Particle → incident bars (Jacobi bars).
    bar_adj: Option<Csr>,
    /// Free particles with at least one bar, ascending (Jacobi bars).
    bar_particles: Vec<u32>,
    /// Their gathered corrections (Jacobi bars).
    bar_delta: Vec<R::V>,
    anchors: Option<Gather>,
    guides: Option<Gather>,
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
        let x_new = if grid.is_some() { vec![R::V::ZERO; n] } else { Vec::new() };
        let has_bars = stages.has(Stage::Bars);
        let colours = (has_bars && model.order == Order::Coloured).then(|| colour_bars(n, &model.bar_pairs()));
        let (bar_adj, bar_particles) = if has_bars && model.order == Order::Jacobi {
            let adj = bar_adjacency(n, &model.bar_pairs());
            let ps = (0..n)
                .filter(|&p| free[p] && !adj.row(p).is_empty())
                .map(|p| p as u32)
                .collect();
            (Some(adj), ps)
        } else {
            (None, Vec::new())
        };
        let bar_delta = vec![R::V::ZERO; bar_particles.len()];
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
            x_new,
            colours,
            bar_adj,
            bar_particles,
            bar_delta,
            anchors,
            guides,
        }
    }

    /// Bytes held by the grid (0 without one).
    pub fn grid_bytes(&self) -> usize {
        self.grid.as_ref().map_or(0, |g| g.bytes()) + std::mem::size_of_val(self.x_new.as_slice())
    }

    fn timed(stats: &mut StepStats, stage: Stage, t: Instant) {
        stats.stage_runs[stage.index()] += 1;
        stats.stage_time[stage.index()] += t.elapsed();
    }

    /// One substep: integrate, grid, `iterations` relaxation sweeps.
    pub fn substep(&mut self, stats: &mut StepStats) {
        if self.stages.has(Stage::Integrate) {
            let t = Instant::now();
            self.integrate();
            Self::timed(stats, Stage::Integrate, t);
        }
        if let Some(g) = self.grid.as_mut() {
            let t = Instant::now();
            g.build(&self.state.x, &self.state.radius);
            Self::timed(stats, Stage::Grid, t);
        }
        if !self.stages.relaxes() {
            return;
        }
        for _ in 0..self.model.iterations {
            if self.stages.has(Stage::Bars) {
                let t = Instant::now();
                match self.model.order {
                    Order::Coloured => self.bars_coloured(),
                    _ => self.bars_jacobi(),
                }
                Self::timed(stats, Stage::Bars, t);
            }
            if self.stages.has(Stage::Anchors) {
                let t = Instant::now();
                self.anchors();
                Self::timed(stats, Stage::Anchors, t);
            }
            if self.stages.has(Stage::Guides) {
                let t = Instant::now();
                self.guides();
                Self::timed(stats, Stage::Guides, t);
            }
            if self.stages.has(Stage::Contacts) {
                let t = Instant::now();
                self.contacts(stats);
                Self::timed(stats, Stage::Contacts, t);
            }
            if self.stages.has(Stage::Colliders) {
                let t = Instant::now();
                self.colliders();
                Self::timed(stats, Stage::Colliders, t);
            }
        }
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
        let State { x, d, radius, inv_mass } = &mut self.state;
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

    /// Jacobi bars as a per-particle gather over the incident bars, in bar
    /// order — the order in which the serial backend accumulates them, so
    /// the sums (and the result) are bit-identical to it.
    fn bars_jacobi(&mut self) {
        let adj = self.bar_adj.as_ref().expect("bar adjacency exists for Jacobi bars");
        let State { x, d, inv_mass, .. } = &mut self.state;
        let (bars, model) = (&self.model.bars, &self.model);
        let xr = &*x;
        let inv_mass = &*inv_mass;
        let gather = |p: u32| -> R::V {
            let pu = p as usize;
            let mut sum = R::V::ZERO;
            let mut count = 0u32;
            for &k in adj.row(pu) {
                let b = &bars[k as usize];
                let (a, bb) = (b.a as usize, b.b as usize);
                let (wa, wb) = (inv_mass.get(a), inv_mass.get(bb));
                // The b side is the exact mirror of pair_corrections' second value.
                let dx = if b.a == p {
                    pair_correction_a(xr[a], xr[bb], wa, wb, b.rest, false, b.a, b.b)
                } else {
                    pair_correction_a(xr[bb], xr[a], wb, wa, b.rest, false, b.b, b.a)
                };
                if let Some(dx) = dx {
                    sum += dx;
                    count += 1;
                }
            }
            if count == 0 {
                R::V::ZERO
            } else {
                sum * model.jacobi_scale(count)
            }
        };
        let ps = &self.bar_particles;
        if ps.len() < SERIAL_BELOW {
            for (dst, &p) in self.bar_delta.iter_mut().zip(ps) {
                *dst = gather(p);
            }
        } else {
            self.bar_delta
                .par_iter_mut()
                .zip(ps.par_iter())
                .with_min_len(CHUNK)
                .for_each(|(dst, &p)| *dst = gather(p));
        }
        apply_list(x, d, ps, &self.bar_delta);
    }

    /// Coloured bars: batch after batch, each batch's bars in parallel, in
    /// place and unscaled — bit-identical to the serial coloured order,
    /// since bars of one batch share no particle.
    fn bars_coloured(&mut self) {
        let colours = self.colours.as_ref().expect("colours exist for the coloured order");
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
                if let Some((da, db)) = pair_corrections(
                    shared.x(a),
                    shared.x(bb),
                    inv_mass.get(a),
                    inv_mass.get(bb),
                    b.rest,
                    false,
                    b.a,
                    b.b,
                ) {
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
                row.par_iter().with_min_len(CHUNK / 4).for_each(|&k| project(k));
            }
        }
    }

    /// Anchors (a Jacobi stage): each anchored particle sums its anchors'
    /// corrections in scene order; they read only its own position, so the
    /// update is done in place.
    fn anchors(&mut self) {
        let g = self.anchors.as_ref().expect("anchor lists exist");
        let anchors = &self.model.anchors;
        let model = &self.model;
        per_particle(&mut self.state.x, &mut self.state.d, &g.particles, |p, xp| {
            let mut sum = R::V::ZERO;
            let row = g.csr.row(p);
            for &k in row {
                let a = &anchors[k as usize];
                sum += point_correction(xp, a.point, a.distance, a.particle);
            }
            sum * model.jacobi_scale(row.len() as u32)
        });
    }

    /// Guides (a Jacobi stage), as anchors.
    fn guides(&mut self) {
        let g = self.guides.as_ref().expect("guide lists exist");
        let guides = &self.model.guides;
        let model = &self.model;
        per_particle(&mut self.state.x, &mut self.state.d, &g.particles, |p, xp| {
            let mut sum = R::V::ZERO;
            let row = g.csr.row(p);
            for &k in row {
                let gd = &guides[k as usize];
                sum += guide_correction(xp, &gd.shape, gd.distance, gd.particle);
            }
            sum * model.jacobi_scale(row.len() as u32)
        });
    }

    /// Contacts (a Jacobi stage) as a per-particle gather over the grid:
    /// every particle reads the positions of the stage start (`x`) and
    /// writes its new position into `x_new`; then the buffers swap.
    ///
    /// Corrections are summed in the order the serial backend's scatter
    /// accumulates them (the keys of [`Grid::for_each_partner`]), so with
    /// `SortedCells` and `MultiCell` the result is bit-identical to serial
    /// Jacobi; with `LinkedCells` it is too unless two particles of one
    /// cell were inserted by different threads in the other order.
    ///
    /// Statistics count each unordered pair once, from its lower index.
    fn contacts(&mut self, stats: &mut StepStats) {
        let grid = self.grid.as_ref().expect("a grid exists when contacts run");
        let State { x, d, radius, inv_mass } = &mut self.state;
        let (xr, radius, inv_mass, model) = (&*x, &*radius, &*inv_mass, &self.model);
        let (tests, contacts) = self
            .x_new
            .par_chunks_mut(CHUNK)
            .zip(d.par_chunks_mut(CHUNK))
            .enumerate()
            .map(|(c, (xn, dc))| {
                // Corrections with their serial-order keys.
                let mut found: Vec<(u64, R::V)> = Vec::with_capacity(32);
                let (mut tests, mut contacts) = (0u64, 0u64);
                for (k, (xo, dp)) in xn.iter_mut().zip(dc).enumerate() {
                    let p = c * CHUNK + k;
                    let (xp, wp, rp) = (xr[p], inv_mass.get(p), radius.get(p));
                    let free = wp > R::ZERO;
                    found.clear();
                    grid.for_each_partner(p, |j, key| {
                        let ju = j as usize;
                        let up = ju > p;
                        tests += up as u64;
                        let rest = rp + radius.get(ju);
                        if let Some(dx) =
                            pair_correction_a(xp, xr[ju], wp, inv_mass.get(ju), rest, true, p as u32, j)
                        {
                            contacts += up as u64;
                            if free {
                                found.push((key, dx));
                            }
                        }
                    });
                    *xo = if found.is_empty() {
                        xp
                    } else {
                        found.sort_unstable_by_key(|e| e.0);
                        let mut sum = R::V::ZERO;
                        for e in &found {
                            sum += e.1;
                        }
                        let dx = sum * model.jacobi_scale(found.len() as u32);
                        *dp += dx;
                        xp + dx
                    };
                }
                (tests, contacts)
            })
            .reduce(|| (0, 0), |a, b| (a.0 + b.0, a.1 + b.1));
        std::mem::swap(x, &mut self.x_new);
        stats.pair_tests += tests;
        stats.contacts += contacts;
    }
}

/// Adds `delta[k]` to x and d of particle `list[k]` (a strictly ascending
/// list), in parallel when long.
fn apply_list<V: Vector>(x: &mut [V], d: &mut [V], list: &[u32], delta: &[V]) {
    debug_assert!(list.windows(2).all(|w| w[0] < w[1]));
    if list.len() < SERIAL_BELOW {
        for (&p, &dx) in list.iter().zip(delta) {
            x[p as usize] += dx;
            d[p as usize] += dx;
        }
        return;
    }
    let shared = Disjoint::new(x, d);
    list.par_iter().zip(delta.par_iter()).with_min_len(CHUNK).for_each(|(&p, &dx)| {
        // SAFETY: `list` is strictly ascending (built by filtering 0..n), so
        // every index is handled by exactly one task.
        unsafe { shared.add(p as usize, dx) }
    });
}

/// For each particle of a strictly ascending `list`, computes a correction
/// from its own position (`f(p, x_p)`) and adds it to x_p and d_p, in place.
fn per_particle<V: Vector>(x: &mut [V], d: &mut [V], list: &[u32], f: impl Fn(usize, V) -> V + Sync) {
    debug_assert!(list.windows(2).all(|w| w[0] < w[1]));
    if list.len() < SERIAL_BELOW {
        for &p in list {
            let p = p as usize;
            let dx = f(p, x[p]);
            x[p] += dx;
            d[p] += dx;
        }
        return;
    }
    let shared = Disjoint::new(x, d);
    list.par_iter().with_min_len(CHUNK).for_each(|&p| {
        let p = p as usize;
        // SAFETY: `list` is strictly ascending, so index p belongs to this
        // task alone; f reads only x_p.
        unsafe {
            let dx = f(p, shared.x(p));
            shared.add(p, dx);
        }
    });
}
