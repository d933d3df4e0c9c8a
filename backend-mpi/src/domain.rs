//! One rank's part of the decomposition at precision `R`: its own
//! particles plus ghosts, the block boundaries, and the substep of
//! docs/MODEL.md §2–§6 run with core's code on that local state (see the
//! crate documentation for the order that makes it bit-identical).
//!
//! The local arrays, the grid, the contact buffers and the accumulator
//! persist between substeps: while a rank's set of particles is unchanged
//! (no ghosts, no migrants: one rank, or a rank without neighbours) the grid
//! is rebuilt in place from the state it left in cell order, as the serial
//! backend's; otherwise the arrays are updated in place (compacted,
//! appended, permuted through scratch), the grid is reset (its slot labels
//! changed) and the contact buffers are resized and rebuilt after the
//! grid's build. Nothing here is sized by the whole scene's particle count
//! after set-up: the bars and anchors held are those of the own particles
//! (they migrate with them), the guides and colliders the scene's.

use crate::comm::Comm;
use crate::threads::{Pool, Runs};
use crate::Layout;
use glam::{DVec3, IVec3};
use particula_core::cells::Grid;
use particula_core::contact::{bar_counts, bar_scale, Accum, JacobiContacts};
use particula_core::math::integrate;
use particula_core::pipeline::run_substep;
use particula_core::state::{collide_run, Model, SolverAnchor, State};
use particula_core::{Attribute, GridStrategy, Plan, Stage, Stages, StepStats, Vector};

mod balance;
mod bytes;
mod constraints;
mod exchange;
mod restitution;
mod sums;
mod wire;

use balance::{choose_dims, Blocks};
use constraints::{BarRec, LocalMap};
use restitution::RankRestitution;
use wire::take_u32;
pub use wire::Wire;

/// Set (to anything), migration always goes all-to-all (P − 1 messages a
/// rank): the regression `tests/ranks.rs`'s `messages_neighbours_only`
/// must catch. Not for use.
pub const DEGRADE_ALL_TO_ALL: &str = "PARTICULA_MPI_DEGRADE_ALL_TO_ALL";

/// Per-step counters of one rank (summed over ranks when reported).
#[derive(Clone, Copy, Debug, Default)]
pub struct Counters {
    pub migrated: u64,
    pub rebalances: u64,
    pub ghosts: u64,
    pub max_owned: u64,
    pub min_owned: u64,
}

/// One halo refresh stage: positions of `send[k]` (slots) go to
/// `peers_out[k]`, those of `recv[k]` come from `peers_in[k]`.
#[derive(Debug, Default)]
struct Halo {
    peers_out: Vec<usize>,
    send: Vec<Vec<u32>>,
    peers_in: Vec<usize>,
    recv: Vec<Vec<u32>>,
    sendbuf: Vec<Vec<u8>>,
    recvbuf: Vec<Vec<u8>>,
}

impl Halo {
    fn clear(&mut self) {
        self.peers_out.clear();
        self.send.clear();
        self.peers_in.clear();
        self.recv.clear();
    }
    fn is_empty(&self) -> bool {
        self.peers_out.is_empty() && self.peers_in.is_empty()
    }
    /// The lists (arrival indices) mapped to slots, and buffers sized.
    fn map_to_slots(&mut self, slot: &[u32], vb: usize) {
        for l in self.send.iter_mut().chain(self.recv.iter_mut()) {
            for k in l.iter_mut() {
                *k = slot[*k as usize];
            }
        }
        self.sendbuf.resize_with(self.send.len(), Vec::new);
        self.recvbuf.resize_with(self.recv.len(), Vec::new);
        for (b, l) in self.recvbuf.iter_mut().zip(&self.recv) {
            b.clear();
            b.resize(l.len() * vb, 0);
        }
    }
}

/// Permutes `v` so that `v_new[s] = v_old[order[s]]`, through `tmp`.
fn permute<T: Copy>(v: &mut Vec<T>, order: &[u32], tmp: &mut Vec<T>) {
    tmp.clear();
    tmp.extend(order.iter().map(|&k| v[k as usize]));
    std::mem::swap(v, tmp);
}

/// Keeps the entries of `v` where `keep` holds, in order.
fn retain_by<T: Copy>(v: &mut Vec<T>, keep: &[bool]) {
    let mut w = 0;
    for r in 0..v.len() {
        if keep[r] {
            v[w] = v[r];
            w += 1;
        }
    }
    v.truncate(w);
}

/// One rank's state.
pub struct Dom<R: Wire> {
    /// The world communicator and this rank's traffic counters.
    pub comm: Comm,
    /// The plan's constants at precision `R` (forces, constraints, solver).
    model: Model<R>,
    /// The stages a substep runs.
    stages: Stages,
    /// The grid strategy, `None` without contacts.
    strategy: Option<GridStrategy>,
    /// The cell edge (blocks are whole cells) and its inverse.
    cell_size: R,
    inv_cell: R,
    /// Particles in the whole scene.
    particles: usize,
    /// The bars with an own end, in the scene's order, each with its
    /// averaging scale (the distributed plan: they travel with their
    /// particles, see `constraints`).
    bars: Vec<BarRec<R>>,
    /// Whether the bars were scaled by the shared divisor (averaging).
    bar_averaging: bool,
    /// The anchors of the own particles, in the scene's order (scene
    /// index, anchor): they travel with their particles.
    anchors: Vec<(u32, SolverAnchor<R>)>,
    /// Whether the scene has anchors (on any rank).
    scene_anchors: bool,
    /// Ghost layers in cells ([`crate::halo_cells`]; 0 without contacts).
    halo_layers: i64,
    /// The decomposition: blocks per axis and their boundaries.
    blocks: Blocks,
    /// This rank's block (its coordinates among the blocks).
    block: [usize; 3],
    /// Face neighbours per axis: (below, above).
    face_neighbours: [[Option<usize>; 2]; 3],
    /// Local state in slot order: own particles and ghosts.
    state: State<R>,
    /// Per slot: the particle's user index (its index in the scene).
    user: Vec<u32>,
    /// Per slot: whether this rank owns the particle (else a ghost).
    is_own: Vec<bool>,
    /// Core's grid over the own and ghost particles.
    grid: Option<Grid<R>>,
    /// The local state's user indices and own flags in the order the grid
    /// was created with (its slot labels).
    grid_user: Vec<u32>,
    grid_is_own: Vec<bool>,
    /// Core's Jacobi contact buffers (candidate lists, counts, corrections).
    contact_buffers: Option<JacobiContacts<R>>,
    /// Maximal slot ranges of one kind: (start, end, own).
    kind_runs: Vec<(usize, usize, bool)>,
    /// The staged refreshes along x, y, z, then the bars' far ends.
    refreshes: [Halo; 4],
    /// Whether this substep's set of local particles is the last one's.
    same_set: bool,
    /// Migration always all-to-all: the degraded case that shows the
    /// neighbours-only message test bites ([`DEGRADE_ALL_TO_ALL`]).
    force_all_to_all: bool,
    /// Cells of the own particles (migration and rebalancing).
    own_cells: Vec<IVec3>,
    /// Scratch: the local slots sorted by user index.
    by_user: Vec<u32>,
    /// Scratch: which own particles stay in a migration.
    kept: Vec<bool>,
    /// Scratch copies for the permutations.
    scratch_vectors: Vec<R::V>,
    scratch_u32: Vec<u32>,
    scratch_bools: Vec<bool>,
    scratch_scalars: Vec<R>,
    /// Whether a stage moved particles since the ghosts were refreshed.
    ghosts_stale: bool,
    /// Whether the ghosts carry their displacements (with friction, which
    /// reads the partners' displacements, docs/MODEL.md §3.2, and with the
    /// restitution of contacts, §3.3).
    ghost_disp: bool,
    /// The restitution stage (docs/MODEL.md §3.3), with the plan's.
    restitution: Option<RankRestitution<R>>,
    /// This substep's bars with an own end: (index in `bars`, slot of a,
    /// slot of b).
    local_bars: Vec<(u32, u32, u32)>,
    /// This substep's anchors (index in `anchors`) and guides (scene
    /// index) of own particles: (index, slot).
    local_anchors: Vec<(u32, u32)>,
    local_guides: Vec<(u32, u32)>,
    /// The grid's labels of the local constraints' slots (bars' two ends,
    /// then anchors, then guides), with a permuting grid: while the set is
    /// unchanged their slots are the grid's slots of these labels.
    constraint_labels: Vec<u32>,
    /// The Jacobi accumulator of bars, anchors and guides, for up to
    /// `accum_len` slots (usize::MAX before the first substep).
    accum: Accum<R::V>,
    accum_len: usize,
    /// This step's counters (migrants, rebalances, ghosts, own counts).
    pub counters: Counters,
    /// The run's totals of the last step (every rank holds the same).
    pub mpi_stats: crate::MpiStats,
    /// The rank's threads (the per-particle passes run on them).
    pool: Pool,
}

impl<R: Wire> Dom<R> {
    /// Every rank's part of the plan's initial state (no communication:
    /// every rank holds the plan and cuts it the same way).
    pub fn build(plan: &Plan, comm: Comm, layout: Layout, threads: usize) -> Result<Self, String> {
        let pool = Pool::new(threads)?;
        let full = State::<R>::new(plan);
        let model = Model::<R>::new(plan);
        let stages = plan.stages();
        let n = full.len();
        let pos = &plan.scene().particles.positions;
        let (lo, hi) = pos.iter().fold(
            (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)),
            |(lo, hi), p| (lo.min(*p), hi.max(*p)),
        );
        let ext = if n > 0 { hi - lo } else { DVec3::ZERO };
        let strategy = stages.has(Stage::Grid).then_some(plan.grid());
        // Blocks are whole cells; without a grid, layers of 1/(8·ranks) of
        // the extent (only their balance matters then).
        let cell = model.cell.unwrap_or_else(|| {
            let e = ext.max_element() / (8 * comm.size) as f64;
            R::from_f64(if e > 0.0 && e.is_finite() { e } else { 1.0 })
        });
        let inv_cell = R::ONE / cell;
        let halo = if stages.has(Stage::Contacts) {
            crate::halo_cells(plan)
        } else {
            0
        };
        let cells: Vec<IVec3> = full.x.iter().map(|&p| p.cell(inv_cell)).collect();
        let extent: [i64; 3] = std::array::from_fn(|a| {
            let lo = cells.iter().map(|c| c[a] as i64).min().unwrap_or(0);
            let hi = cells.iter().map(|c| c[a] as i64).max().unwrap_or(0);
            hi - lo + 1
        });
        let dims = choose_dims(layout, comm.size, extent, halo.max(1))?;
        let blocks = Blocks::from_cells(dims, &cells, halo.max(1));
        let coord = blocks.coords_of(comm.rank);
        let nb = std::array::from_fn(|a| {
            let at = |k: usize| {
                let mut c = coord;
                c[a] = k;
                blocks.rank_of(c)
            };
            [
                (coord[a] > 0).then(|| at(coord[a] - 1)),
                (coord[a] + 1 < dims[a]).then(|| at(coord[a] + 1)),
            ]
        });
        let mine: Vec<usize> = (0..n)
            .filter(|&i| blocks.rank_of(blocks.coords(cells[i])) == comm.rank)
            .collect();
        let local_attr = |a: &Attribute<R>, ids: &[usize]| match a {
            Attribute::Uniform(v) => Attribute::Uniform(*v),
            Attribute::PerParticle(v) => {
                Attribute::PerParticle(ids.iter().map(|&i| v[i]).collect())
            }
        };
        let st = State {
            x: mine.iter().map(|&i| full.x[i]).collect(),
            disp: mine.iter().map(|&i| full.disp[i]).collect(),
            radius: local_attr(&full.radius, &mine),
            inv_mass: local_attr(&full.inv_mass, &mine),
            origin: full.origin,
        };
        // The distributed plan: this rank keeps the bars and anchors of its
        // own particles only (each bar with its averaging scale, computed
        // here from the scene's counts, constant over a run); the scene's
        // lists, counts and ownership flags are dropped after set-up.
        let has_bars = stages.has(Stage::Bars);
        let bar_averaging = has_bars && model.averaging;
        let (bars, anchors) = {
            let mut is_mine = vec![false; n];
            for &i in &mine {
                is_mine[i] = true;
            }
            let counts = bar_averaging.then(|| bar_counts(n, &model.bar_pairs(), &full.inv_mass));
            let bars: Vec<BarRec<R>> = if has_bars {
                (model.bars.iter().enumerate())
                    .filter(|(_, b)| is_mine[b.a as usize] || is_mine[b.b as usize])
                    .map(|(k, &bar)| BarRec {
                        k: k as u32,
                        bar,
                        scale: bar_scale(counts.as_deref(), model.omega, bar.a, bar.b),
                    })
                    .collect()
            } else {
                Vec::new()
            };
            let anchors: Vec<(u32, SolverAnchor<R>)> = (model.anchors.iter().enumerate())
                .filter(|(_, a)| is_mine[a.particle as usize])
                .map(|(k, &a)| (k as u32, a))
                .collect();
            (bars, anchors)
        };
        let scene_anchors = !model.anchors.is_empty();
        let mut model = model;
        model.bars = Vec::new();
        model.anchors = Vec::new();
        drop(full);
        let own_n = mine.len();
        Ok(Dom {
            comm,
            stages,
            strategy,
            cell_size: cell,
            inv_cell,
            particles: n,
            bars,
            bar_averaging,
            anchors,
            scene_anchors,
            halo_layers: halo,
            blocks,
            block: coord,
            face_neighbours: nb,
            state: st,
            user: mine.iter().map(|&i| i as u32).collect(),
            is_own: vec![true; own_n],
            grid: None,
            grid_user: Vec::new(),
            grid_is_own: Vec::new(),
            contact_buffers: None,
            kind_runs: vec![(0, own_n, true)],
            refreshes: Default::default(),
            same_set: false,
            force_all_to_all: std::env::var_os(DEGRADE_ALL_TO_ALL).is_some(),
            own_cells: Vec::new(),
            by_user: Vec::new(),
            kept: Vec::new(),
            scratch_vectors: Vec::new(),
            scratch_u32: Vec::new(),
            scratch_bools: Vec::new(),
            scratch_scalars: Vec::new(),
            ghosts_stale: false,
            ghost_disp: model.friction.is_some() || restitution::ghosts_need_disp(stages),
            restitution: RankRestitution::new(plan),
            local_bars: Vec::new(),
            local_anchors: Vec::new(),
            local_guides: Vec::new(),
            constraint_labels: Vec::new(),
            accum: Accum::default(),
            accum_len: usize::MAX,
            counters: Counters::default(),
            mpi_stats: crate::MpiStats::default(),
            model,
            pool,
        })
    }

    /// Bytes this rank holds in its grid and contact buffers.
    pub fn grid_bytes(&self) -> usize {
        self.grid.as_ref().map_or(0, |g| g.bytes())
            + self.contact_buffers.as_ref().map_or(0, |b| b.bytes())
            + self.restitution.as_ref().map_or(0, |r| r.bytes())
    }

    /// Bytes this rank holds in its particle state (own and ghosts).
    pub fn state_bytes(&self) -> usize {
        self.state.bytes()
    }

    /// The blocks per axis.
    pub fn dims(&self) -> [usize; 3] {
        self.blocks.dims
    }

    /// This rank's face neighbours.
    pub fn neighbours(&self) -> usize {
        self.face_neighbours.iter().flatten().flatten().count()
    }

    /// One substep (docs/MODEL.md §2–§6) on this rank.
    pub fn substep(&mut self, stats: &mut StepStats) {
        let had_ghosts = self.compact();
        self.same_set = !had_ghosts;
        let stages = self.stages;
        let grid_stage = stages.has(Stage::Grid);
        run_substep(
            stages,
            self.model.iterations,
            stats,
            |stage, stats| match stage {
                Stage::Integrate => {
                    self.integrate();
                    if !grid_stage {
                        self.decompose();
                        self.save_predicted();
                    }
                }
                Stage::Grid => {
                    self.decompose();
                    self.save_predicted();
                }
                Stage::Bars => {
                    self.refresh();
                    self.bars();
                    self.ghosts_stale = true;
                }
                Stage::Anchors => {
                    self.anchors();
                    self.ghosts_stale = true;
                }
                Stage::Guides => {
                    self.guides();
                    self.ghosts_stale = true;
                }
                Stage::Contacts => {
                    self.refresh();
                    self.contacts(stats);
                    self.ghosts_stale = true;
                }
                Stage::Colliders => {
                    self.colliders();
                    self.ghosts_stale = true;
                }
                Stage::Restitution => self.restitution(),
            },
        );
    }

    /// Drops the ghosts in place, keeping the own particles in slot order;
    /// returns whether there were any.
    fn compact(&mut self) -> bool {
        if self.is_own.iter().all(|&o| o) {
            return false;
        }
        let keep = std::mem::take(&mut self.is_own);
        retain_by(&mut self.state.x, &keep);
        retain_by(&mut self.state.disp, &keep);
        retain_by(&mut self.user, &keep);
        // Integration reads the inverse masses (pinned particles stay).
        for attr in [&mut self.state.radius, &mut self.state.inv_mass] {
            if let Attribute::PerParticle(v) = attr {
                retain_by(v, &keep);
            }
        }
        self.is_own = keep;
        self.is_own.retain(|&o| o);
        true
    }

    /// Migration, rebalancing, ghosts and the local grid (the state holds
    /// only own particles, integrated).
    fn decompose(&mut self) {
        let inv = self.inv_cell;
        self.own_cells.clear();
        if self.comm.size > 1 {
            self.own_cells
                .extend(self.state.x.iter().map(|p| p.cell(inv)));
        }
        let all = self.balance();
        let moved = if self.comm.size == 1 {
            false
        } else if all {
            self.migrate_all()
        } else {
            self.migrate_staged()
        };
        self.same_set &= !moved;
        if moved && self.migrants_carry_constraints() {
            self.settle_constraints();
        }
        for h in &mut self.refreshes {
            h.clear();
        }
        if self.comm.size > 1 {
            self.exchange_ghosts();
            self.bar_ends();
        }
        let own_n = self.is_own.iter().filter(|&&o| o).count();
        self.counters.ghosts += (self.user.len() - own_n) as u64;
        self.same_set &= self.user.len() == own_n && self.refreshes.iter().all(Halo::is_empty);
        let slot = self.order_local_state();
        let vb = self.ghost_state_bytes();
        for h in &mut self.refreshes {
            h.map_to_slots(&slot, vb);
        }
        self.ghosts_stale = false;
        self.local_constraints();
    }

    /// The serial state's order: by user index (the serial grids keep a
    /// cell's particles in user order), then core's grid, the contact
    /// buffers and the own/ghost runs for it. While the set is unchanged
    /// (`self.same_set`), the grid persists and sorts the state it left in
    /// cell order, as the serial backend's does. Returns arrival index →
    /// slot (empty while the set is unchanged).
    fn order_local_state(&mut self) -> Vec<u32> {
        let total = self.user.len();
        let reuse = self.same_set && self.grid.is_some() && self.grid_user.len() == total;
        let mut slot = Vec::new();
        if !reuse {
            self.by_user.clear();
            self.by_user.extend(0..total as u32);
            let gid = &self.user;
            self.by_user.sort_unstable_by_key(|&k| gid[k as usize]);
            permute(&mut self.state.x, &self.by_user, &mut self.scratch_vectors);
            permute(
                &mut self.state.disp,
                &self.by_user,
                &mut self.scratch_vectors,
            );
            permute(&mut self.user, &self.by_user, &mut self.scratch_u32);
            permute(&mut self.is_own, &self.by_user, &mut self.scratch_bools);
            // Per-particle attributes came with the particles (migrants
            // and ghosts carry them).
            for attr in [&mut self.state.radius, &mut self.state.inv_mass] {
                if let Attribute::PerParticle(v) = attr {
                    permute(v, &self.by_user, &mut self.scratch_scalars);
                }
            }
            slot = vec![0u32; total];
            for (s, &k) in self.by_user.iter().enumerate() {
                slot[k as usize] = s as u32;
            }
            if let Some(strategy) = self.strategy {
                // The grid keeps its buffers (a reset is `Grid::new`'s
                // state), and so do the contact buffers: the lanes' rows
                // and the candidate list are rebuilt after every grid
                // build (`grid_rebuilt`), the counts are resized here.
                match self.grid.as_mut() {
                    Some(g) => g.reset(total),
                    None => self.grid = Some(Grid::new(strategy, total, self.cell_size)),
                }
                let sorted = strategy == GridStrategy::SortedCells;
                match self.contact_buffers.as_mut() {
                    Some(b) => {
                        if let Some(c) = b.counts.as_mut() {
                            c.clear();
                            c.resize(total, 0);
                        }
                        // The list kernel's list is sized for its slots.
                        if self.grid_user.len() != total {
                            b.list = None;
                        }
                    }
                    None if self.stages.has(Stage::Contacts) => {
                        let mut b = JacobiContacts::new(
                            total,
                            self.model.averaging,
                            sorted.then_some(self.cell_size),
                        );
                        // With friction the gather reads the partners'
                        // displacements (docs/MODEL.md §3.2): the ghosts'
                        // arrive and are refreshed with their positions.
                        b.friction = self.model.friction;
                        self.contact_buffers = Some(b);
                    }
                    None => {}
                }
            }
            self.grid_user.clone_from(&self.user);
            self.grid_is_own.clone_from(&self.is_own);
        }
        if let Some(grid) = self.grid.as_mut() {
            grid.build_with(&mut self.state, &self.pool);
            if let Some(b) = self.contact_buffers.as_mut() {
                b.grid_rebuilt();
            }
            if let Some((user_of, _)) = grid.permutation() {
                self.user.clear();
                self.user
                    .extend(user_of.iter().map(|&u| self.grid_user[u as usize]));
                self.is_own.clear();
                self.is_own
                    .extend(user_of.iter().map(|&u| self.grid_is_own[u as usize]));
                if !reuse {
                    // sorted index → slot
                    self.scratch_u32.clear();
                    self.scratch_u32.resize(total, 0);
                    for (s, &u) in user_of.iter().enumerate() {
                        self.scratch_u32[u as usize] = s as u32;
                    }
                    for v in slot.iter_mut() {
                        *v = self.scratch_u32[*v as usize];
                    }
                }
            }
        }
        if !reuse {
            self.kind_runs.clear();
            for s in 0..total {
                match self.kind_runs.last_mut() {
                    Some(r) if r.2 == self.is_own[s] => r.1 = s + 1,
                    _ => self.kind_runs.push((s, s + 1, self.is_own[s])),
                }
            }
        }
        slot
    }

    /// The Jacobi contact gather of docs/MODEL.md §4.2 with core's
    /// [`ContactPass`] over the own slots; counts and candidate lists over
    /// the ghosts too (their counts are the divisors' c_j).
    fn contacts(&mut self, stats: &mut StepStats) {
        let grid = self.grid.as_ref().expect("a grid exists when contacts run");
        let buf = self.contact_buffers.as_mut().expect("contact buffers");
        let (omega, max_sep) = (self.model.omega, self.model.max_separation);
        let runs = Runs {
            runs: &self.kind_runs,
            pool: &self.pool,
        };
        let user_of = Some(self.user.as_slice());
        buf.pass(&runs, grid, &mut self.state, user_of, omega, max_sep, stats);
    }

    /// Verlet with damping (docs/MODEL.md §2) of every free slot, in
    /// chunks on the rank's threads (per particle: the same bits as core's
    /// `integrate_all`).
    fn integrate(&mut self) {
        let State {
            x, disp, inv_mass, ..
        } = &mut self.state;
        let (a, damping) = (self.model.accel_h2, self.model.damping);
        let inv_mass = &*inv_mass;
        self.pool.each_pair(x, disp, |off, x, d| {
            for (k, (x, d)) in x.iter_mut().zip(d).enumerate() {
                if inv_mass.get(off + k) > R::ZERO {
                    integrate(x, d, a, damping);
                }
            }
        });
    }

    /// Every collider (docs/MODEL.md §6.3, with friction §3.2 when the
    /// plan has it) on every free own slot, in chunks on the rank's
    /// threads (per particle: what the serial backend runs).
    fn colliders(&mut self) {
        let (gid, own, model) = (&self.user, &self.is_own, &self.model);
        let State {
            x,
            disp,
            radius,
            inv_mass,
            ..
        } = &mut self.state;
        let attrs = (&*radius, &*inv_mass);
        self.pool.each_pair(x, disp, |off, x, d| {
            collide_run((x, d), off, attrs, model, |i| gid[i], |i| own[i]);
        });
    }

    /// Threads this rank runs on.
    pub fn threads(&self) -> usize {
        self.pool.threads()
    }

    /// Every particle's position (or displacement) in user order, on every
    /// rank.
    pub fn read(&mut self, displacements: bool, out: &mut [DVec3]) {
        let mut b = Vec::new();
        for s in 0..self.user.len() {
            if self.is_own[s] {
                b.extend_from_slice(&self.user[s].to_le_bytes());
                // Positions are held relative to the plan's origin
                // (docs/MODEL.md §7.1).
                let v = if displacements {
                    self.state.disp[s].to_dvec3()
                } else {
                    self.state.x[s].to_dvec3() + self.state.origin
                };
                for a in 0..3 {
                    b.extend_from_slice(&v[a].to_le_bytes());
                }
            }
        }
        let (all, _) = self.comm.all_gather_parts(&b);
        for r in all.chunks_exact(28) {
            let g = take_u32(r) as usize;
            let f = |k: usize| f64::from_le_bytes(r[4 + 8 * k..12 + 8 * k].try_into().expect("8"));
            out[g] = DVec3::new(f(0), f(1), f(2));
        }
    }

    /// Moves own pinned particles (targets already checked).
    pub fn set_kinematic(&mut self, targets: &[(u32, DVec3)]) {
        let local = LocalMap::of(&self.user);
        for &(i, p) in targets {
            if let Some(s) = local.get(i).filter(|&s| self.is_own[s as usize]) {
                let s = s as usize;
                let new = R::V::from_dvec3(p - self.state.origin);
                self.state.disp[s] = new - self.state.x[s];
                self.state.x[s] = new;
            }
        }
        self.ghosts_stale = true;
    }

    /// Overwrites the own particles' state (arrays checked, user order).
    pub fn write_state(&mut self, positions: &[DVec3], displacements: &[DVec3]) {
        for s in 0..self.user.len() {
            if self.is_own[s] {
                let g = self.user[s] as usize;
                self.state.x[s] = R::V::from_dvec3(positions[g] - self.state.origin);
                self.state.disp[s] = R::V::from_dvec3(displacements[g]);
            }
        }
        self.ghosts_stale = true;
    }
}
