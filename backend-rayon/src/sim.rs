//! The parallel pipeline at one precision (docs/MODEL.md §2–§6).

use particula_core::cells::{slots, Grid, Slots};
use particula_core::contact::{
    bar_counts, bar_scale, split_pieces, JacobiContacts, Schedule, SlotParts,
};
use particula_core::glam::DVec3;
use particula_core::graph::{colour_bars, Csr};
use particula_core::host::{self, Field};
use particula_core::math::{guide_correction, integrate, point_correction};
use particula_core::pipeline::run_substep;
use particula_core::restitution::Restitution;
use particula_core::state::{collide_run, Model, State};
use particula_core::{
    BackendError, GridStrategy, Order, Plan, Real, Stage, Stages, StepStats, Vector,
};
use rayon::prelude::*;
use std::marker::PhantomData;

/// Particles per parallel work item: large enough that scheduling costs
/// little next to the work, small enough to balance two to many cores.
const CHUNK: usize = 2048;

/// Particles per work item of the contact passes: a pass over 10⁴
/// particles splits into 20 items, so two to eight threads stay balanced
/// (2 048 gave 5 items, a 3 : 2 split on two threads).
const CONTACT_CHUNK: usize = 512;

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

/// The parallel stages and their state at precision `R`: the
/// [`host::HostState`] of [`crate::Parallel`].
#[derive(Debug)]
pub struct ParallelState<R: Real> {
    pub(crate) state: State<R>,
    model: Model<R>,
    stages: Stages,
    grid: Option<Grid<R>>,
    /// Buffers of the contact gather.
    jacobi_contacts: Option<JacobiContacts<R>>,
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
    /// c_i of Jacobi bars under averaging (user indices).
    bar_counts: Option<Vec<u32>>,
    anchors: Option<Gather>,
    guides: Option<Gather>,
    /// The restitution stage's predicted displacements (docs/MODEL.md §3.3).
    restitution: Option<Restitution<R>>,
    /// Whether the grid's copy of the positions is current (just built).
    fresh: bool,
}

impl<R: Real> host::HostState for ParallelState<R> {
    type Extra = ();

    /// State, model and the buffers the plan needs, nothing more.
    fn new(plan: &Plan) -> Result<Self, BackendError> {
        if plan.stages().has(Stage::Grid)
            && plan.grid() == GridStrategy::MultiCell
            && plan.len() > particula_core::cells::MULTI_MAX_PARTICLES
        {
            return Err(BackendError::Limit {
                backend: "rayon",
                what: "MultiCell grid particles".into(),
                needed: plan.len() as u64,
                limit: particula_core::cells::MULTI_MAX_PARTICLES as u64,
            });
        }
        let state = State::<R>::new(plan);
        let model = Model::<R>::new(plan);
        let stages = plan.stages();
        let n = state.len();
        let strategy = plan.grid();
        let free: Vec<bool> = (0..n).map(|i| state.inv_mass.get(i) > R::ZERO).collect();
        let grid = if stages.has(Stage::Contacts) {
            model.cell.map(|c| Grid::new(strategy, n, c))
        } else {
            None
        };
        let jacobi_contacts = model.cell.filter(|_| grid.is_some()).map(|c| {
            let mut j = JacobiContacts::new(
                n,
                model.averaging,
                (strategy == GridStrategy::SortedCells).then_some(c),
            );
            j.friction = model.friction;
            j
        });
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
        let bar_counts = (jacobi_bars && model.averaging)
            .then(|| bar_counts(n, &model.bar_pairs(), &state.inv_mass));
        let anchors = stages
            .has(Stage::Anchors)
            .then(|| Gather::new(n, model.anchors.iter().map(|a| a.particle), |p| free[p]));
        let guides = stages
            .has(Stage::Guides)
            .then(|| Gather::new(n, model.guides.iter().map(|g| g.particle), |p| free[p]));
        Ok(ParallelState {
            state,
            model,
            stages,
            grid,
            jacobi_contacts,
            colours,
            bar_refs,
            bar_particles,
            bar_d,
            bar_counts,
            anchors,
            guides,
            restitution: Restitution::new(plan),
            fresh: false,
        })
    }

    /// One substep: integrate, grid, `iterations` relaxation sweeps.
    fn substep(&mut self, stats: &mut StepStats) {
        run_substep(
            self.stages,
            self.model.iterations,
            stats,
            |stage, stats| match stage {
                Stage::Integrate => {
                    self.integrate();
                    if let Some(r) = self.restitution.as_mut() {
                        r.save(&self.state.disp);
                    }
                }
                Stage::Grid => {
                    if let Some(g) = self.grid.as_mut() {
                        g.build_with(&mut self.state, &ParChunks);
                        self.fresh = true;
                        if let Some(c) = self.jacobi_contacts.as_mut() {
                            c.grid_rebuilt();
                        }
                        if let Some(r) = self.restitution.as_mut() {
                            r.save(&self.state.disp);
                        }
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
                // Core's stage, as on the cpu backend: in the Jacobi and
                // coloured orders (the only ones here) an order-free gather
                // per particle, in chunks on the pool — the same bits as
                // the serial backend for any cut (docs/MODEL.md §3.3).
                Stage::Restitution => {
                    if let Some(r) = self.restitution.as_mut() {
                        let grid = self.grid.as_ref();
                        let user_of = particula_core::cells::slots(grid).user_of;
                        r.run_with(&ParContacts, grid, &mut self.state, &self.model, user_of);
                    }
                }
            },
        );
    }

    /// Bytes held by the grid and the contact buffers (0 without a grid).
    fn grid_bytes(&self) -> usize {
        self.grid.as_ref().map_or(0, |g| g.bytes())
            + self.jacobi_contacts.as_ref().map_or(0, |c| c.bytes())
            + self.restitution.as_ref().map_or(0, |r| r.bytes())
    }

    fn state_bytes(&self) -> usize {
        self.state.bytes()
    }

    /// In parallel, the solver origin added back to positions
    /// (docs/MODEL.md §7.1).
    fn read(&mut self, field: Field, out: &mut [DVec3]) {
        let (src, shift) = match field {
            Field::Positions => (&self.state.x, self.state.origin),
            Field::Displacements => (&self.state.disp, DVec3::ZERO),
        };
        let sl = slots(self.grid.as_ref());
        out.par_iter_mut()
            .enumerate()
            .with_min_len(4096)
            .for_each(|(user, o)| *o = src[sl.slot(user as u32)].to_dvec3() + shift);
    }

    fn set_kinematic(&mut self, targets: &[(u32, DVec3)]) {
        self.state
            .apply_kinematic(targets, slots(self.grid.as_ref()));
    }

    /// The grid is rebuilt from the new state by the next substep.
    fn write_state(&mut self, x: &[DVec3], disp: &[DVec3]) {
        self.state.write(x, disp, slots(self.grid.as_ref()));
        self.fresh = false;
    }

    fn extra(&self) -> &() {
        &()
    }
}

impl<R: Real> ParallelState<R> {
    /// Integration (docs/MODEL.md §2), every free particle, in parallel.
    fn integrate(&mut self) {
        let State {
            x,
            disp: d,
            inv_mass,
            ..
        } = &mut self.state;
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

    /// Colliders: each free particle, each collider in scene order, in
    /// place ([`collide_run`] per chunk).
    fn colliders(&mut self) {
        let State {
            x,
            disp: d,
            radius,
            inv_mass,
            ..
        } = &mut self.state;
        let attrs = (&*radius, &*inv_mass);
        let model = &self.model;
        let sl = slots(self.grid.as_ref());
        x.par_chunks_mut(CHUNK)
            .zip(d.par_chunks_mut(CHUNK))
            .enumerate()
            .for_each(|(c, run)| {
                collide_run(run, c * CHUNK, attrs, model, |i| sl.user(i), |_| true);
            });
    }

    /// Jacobi bars in two parallel phases: every bar's pair of corrections
    /// is computed once (`pair_corrections`, as the serial scatter, scaled
    /// by the shared divisor under averaging, docs/MODEL.md §4.3), then each
    /// particle sums its incident bars' corrections in bar order — the
    /// order in which the serial backend accumulates them, so the result is
    /// bit-identical to it.
    fn bars_jacobi(&mut self) {
        let sl = slots(self.grid.as_ref());
        let State {
            x,
            disp: d,
            inv_mass,
            ..
        } = &mut self.state;
        let (bars, model) = (&self.model.bars, &self.model);
        let (xr, inv_mass) = (&*x, &*inv_mass);
        let counts = self.bar_counts.as_deref();
        // Plain loops inside fixed chunks: the compiler inlines the math
        // and the core overlaps the square roots and divisions of
        // neighbouring bars.
        self.bar_d
            .par_chunks_mut(2 * CHUNK)
            .enumerate()
            .for_each(|(c, out)| {
                for (o, b) in out.chunks_exact_mut(2).zip(&bars[c * CHUNK..]) {
                    let (a, bb) = (sl.slot(b.a), sl.slot(b.b));
                    if let Some((da, db)) =
                        b.corrections(xr[a], xr[bb], inv_mass.get(a), inv_mass.get(bb))
                    {
                        let s = bar_scale(counts, model.omega, b.a, b.b);
                        o[0] = da * s;
                        o[1] = db * s;
                    }
                }
            });
        let (bar_d, refs) = (&self.bar_d, &self.bar_refs);
        // Averaging scaled each bar already; otherwise ω here.
        let post = if counts.is_some() {
            R::ONE
        } else {
            model.omega
        };
        per_particle(x, d, sl, &self.bar_particles, |p, _| {
            let row = &refs.items[refs.offsets[p] as usize..refs.offsets[p + 1] as usize];
            let mut sum = R::V::ZERO;
            for &slot in row {
                sum += bar_d[slot as usize];
            }
            Some(sum * post)
        });
    }

    /// Coloured bars: batch after batch, each batch's bars in parallel, in
    /// place and unscaled — bit-identical to the serial coloured order,
    /// since bars of one batch share no particle.
    fn bars_coloured(&mut self) {
        let sl = slots(self.grid.as_ref());
        let colours = self
            .colours
            .as_ref()
            .expect("colours exist for the coloured order");
        let State {
            x,
            disp: d,
            inv_mass,
            ..
        } = &mut self.state;
        let inv_mass = &*inv_mass;
        let bars = &self.model.bars;
        let shared = Disjoint::new(x, d);
        let project = |k: u32| {
            let b = &bars[k as usize];
            let (a, bb) = (sl.slot(b.a), sl.slot(b.b));
            // SAFETY: within one colour batch no two bars share a particle
            // (colour_bars' contract, checked by its tests), and the slot
            // map is a bijection, so this task is the only one reading or
            // writing slots a and bb while the batch runs.
            unsafe {
                let (wa, wb) = (inv_mass.get(a), inv_mass.get(bb));
                if let Some((da, db)) = b.corrections(shared.x(a), shared.x(bb), wa, wb) {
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
        let sl = slots(self.grid.as_ref());
        let g = self.anchors.as_ref().expect("anchor lists exist");
        let anchors = &self.model.anchors;
        own_position_stage(&mut self.state, sl, &self.model, g, |k, xp| {
            let a = &anchors[k as usize];
            point_correction(xp, a.point, a.distance, a.particle)
        });
    }

    /// Guides (a Jacobi stage), as anchors.
    fn guides(&mut self) {
        let sl = slots(self.grid.as_ref());
        let g = self.guides.as_ref().expect("guide lists exist");
        let guides = &self.model.guides;
        own_position_stage(&mut self.state, sl, &self.model, g, |k, xp| {
            let gd = &guides[k as usize];
            guide_correction(xp, &gd.shape, gd.distance, gd.particle)
        });
    }

    /// Contacts (a Jacobi stage) as the per-particle gather of
    /// docs/MODEL.md §4.2, run by core's [`ContactPass`] over chunks of
    /// particles in parallel: every chunk reads the previous iterate and
    /// writes only its own corrections, so the result is bit-identical to
    /// the serial backend for any thread count; then every particle applies
    /// its correction. With `SortedCells` the candidates come from the
    /// substep's candidate list (rebuilt, in parallel, on a new grid or when
    /// a particle drifted past the skin's guarantee), as in the serial
    /// backend.
    fn contacts(&mut self, stats: &mut StepStats) {
        let grid = self.grid.as_mut().expect("a grid exists when contacts run");
        if !self.fresh {
            grid.refresh(&self.state);
        }
        self.fresh = false;
        let grid = &*grid;
        let sl = grid.slots();
        let cs = self
            .jacobi_contacts
            .as_mut()
            .expect("contact buffers exist with a grid");
        let (omega, max_sep) = (self.model.omega, self.model.max_separation);
        cs.pass(
            &ParContacts,
            grid,
            &mut self.state,
            sl.user_of,
            omega,
            max_sep,
            stats,
        );
    }
}

/// The contact stage's pieces: chunks of [`CONTACT_CHUNK`] slots, in
/// parallel on the pool.
struct ParContacts;

impl Schedule for ParContacts {
    fn run<P: SlotParts, T: Send>(
        &self,
        n: usize,
        parts: P,
        f: impl Fn(std::ops::Range<usize>, P, bool) -> T + Sync,
        combine: impl Fn(T, T) -> T + Sync,
        empty: T,
    ) -> T {
        let chunks = (0..n.div_ceil(CONTACT_CHUNK))
            .map(|c| c * CONTACT_CHUNK..((c + 1) * CONTACT_CHUNK).min(n));
        split_pieces(parts, chunks)
            .into_par_iter()
            .map(|(r, p)| f(r, p, true))
            .reduce_with(&combine)
            .unwrap_or(empty)
    }
}

/// Grid-build passes over chunks of [`CHUNK`] particles in parallel.
struct ParChunks;

impl particula_core::cells::Chunks for ParChunks {
    fn each_mut<T: Send>(&self, data: &mut [T], f: impl Fn(usize, &mut [T]) + Sync) {
        data.par_chunks_mut(CHUNK)
            .enumerate()
            .for_each(|(c, chunk)| f(c * CHUNK, chunk));
    }
}

/// For each user particle of a strictly ascending `list`, computes a
/// correction from its own position (`f(p, x_p)`, p the user index) and
/// adds it to the particle's slot in x and d, in place (nothing when `f`
/// returns `None`).
fn per_particle<V: Vector>(
    x: &mut [V],
    d: &mut [V],
    sl: Slots,
    list: &[u32],
    f: impl Fn(usize, V) -> Option<V> + Sync,
) {
    debug_assert!(list.windows(2).all(|w| w[0] < w[1]));
    if list.len() < SERIAL_BELOW {
        for &p in list {
            let k = sl.slot(p);
            if let Some(dx) = f(p as usize, x[k]) {
                x[k] += dx;
                d[k] += dx;
            }
        }
        return;
    }
    let shared = Disjoint::new(x, d);
    list.par_iter().with_min_len(CHUNK).for_each(|&p| {
        let k = sl.slot(p);
        // SAFETY: `list` is strictly ascending and the slot map a
        // bijection, so slot k belongs to this task alone; f reads only x_k.
        unsafe {
            if let Some(dx) = f(p as usize, shared.x(k)) {
                shared.add(k, dx);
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
    sl: Slots,
    model: &Model<R>,
    g: &Gather,
    correction: impl Fn(u32, R::V) -> R::V + Sync,
) {
    per_particle(&mut state.x, &mut state.disp, sl, &g.particles, |p, xp| {
        let mut sum = R::V::ZERO;
        let row = g.csr.row(p);
        for &k in row {
            sum += correction(k, xp);
        }
        Some(sum * model.jacobi_scale(row.len() as u32))
    });
}
