//! One rank's part of the decomposition at precision `R`: its own
//! particles plus ghosts, the slab boundaries, and the substep of
//! docs/MODEL.md §2–§6 run with core's code on that local state (see the
//! crate documentation for the order that makes it bit-identical).

use crate::comm::Comm;
use glam::{DVec3, IVec3};
use particula_core::cells::Grid;
use particula_core::contact::{
    bar_counts, bar_scale, split_pieces, Accum, JacobiBuffers, Schedule, SlotParts,
};
use particula_core::math::{guide_correction, point_correction};
use particula_core::pipeline::run_substep;
use particula_core::state::{collide_all, integrate_all, Model, State};
use particula_core::{Attribute, GridStrategy, Plan, Real, Stage, Stages, StepStats, Vector};

const NONE: u32 = u32::MAX;

/// Largest number of layers in the load histogram of a rebalance; layers
/// beyond the window count in its last bin (their slab is then the last).
const HISTOGRAM_BINS: i64 = 1 << 16;

/// Rebalance when the largest slab would hold more than this factor of the
/// mean count.
pub const REBALANCE_ABOVE: f64 = 1.1;

/// A scalar as bytes on the wire (little-endian, bit-exact).
pub trait Wire: Real {
    /// Bytes per scalar.
    const BYTES: usize;
    /// Appends the scalar.
    fn put(self, out: &mut Vec<u8>);
    /// Reads a scalar from the start of `b`.
    fn take(b: &[u8]) -> Self;
}

impl Wire for f32 {
    const BYTES: usize = 4;
    fn put(self, out: &mut Vec<u8>) {
        out.extend_from_slice(&self.to_le_bytes());
    }
    fn take(b: &[u8]) -> Self {
        f32::from_le_bytes(b[..4].try_into().expect("4 bytes"))
    }
}

impl Wire for f64 {
    const BYTES: usize = 8;
    fn put(self, out: &mut Vec<u8>) {
        out.extend_from_slice(&self.to_le_bytes());
    }
    fn take(b: &[u8]) -> Self {
        f64::from_le_bytes(b[..8].try_into().expect("8 bytes"))
    }
}

fn put_v<R: Wire>(v: R::V, out: &mut Vec<u8>) {
    for a in 0..3 {
        v.get(a).put(out);
    }
}

fn take_v<R: Wire>(b: &[u8]) -> R::V {
    let k = R::BYTES;
    R::V::new(R::take(b), R::take(&b[k..]), R::take(&b[2 * k..]))
}

fn take_u32(b: &[u8]) -> u32 {
    u32::from_le_bytes(b[..4].try_into().expect("4 bytes"))
}

/// Slab boundaries at the particle-count quantiles of a layer histogram
/// starting at layer `lo`: rank r owns layers `[b[r], b[r + 1])`.
fn quantile_bounds(hist: &[i64], lo: i64, size: usize) -> Vec<i64> {
    let total: i64 = hist.iter().sum();
    let mut b = vec![i64::MIN; size + 1];
    b[size] = i64::MAX;
    let (mut acc, mut layer) = (0i64, 0usize);
    for (k, bound) in b.iter_mut().enumerate().take(size).skip(1) {
        // First layer L with count(layers < L) ≥ k·total/size (rounded up).
        let target = (k as u64 * total as u64).div_ceil(size as u64) as i64;
        while acc < target && layer < hist.len() {
            acc += hist[layer];
            layer += 1;
        }
        *bound = lo + layer as i64;
    }
    b
}

fn histogram(layers: impl Iterator<Item = i64>, lo: i64, bins: usize) -> Vec<i64> {
    let mut h = vec![0i64; bins];
    for l in layers {
        h[(l - lo).clamp(0, bins as i64 - 1) as usize] += 1;
    }
    h
}

/// Per-step counters of one rank (summed over ranks when reported).
#[derive(Clone, Copy, Debug, Default)]
pub struct Counters {
    pub migrated: u64,
    pub rebalances: u64,
    pub ghosts: u64,
    pub max_owned: u64,
    pub min_owned: u64,
}

/// One rank's state.
pub struct Dom<R: Wire> {
    pub comm: Comm,
    model: Model<R>,
    stages: Stages,
    /// The grid strategy, `None` without contacts.
    strategy: Option<GridStrategy>,
    cell: R,
    inv_cell: R,
    n: usize,
    /// Radius and inverse mass of every particle (user order).
    radius: Attribute<R>,
    inv_mass: Attribute<R>,
    bar_counts: Option<Vec<u32>>,
    /// Bars incident to each particle (CSR over user indices).
    inc_start: Vec<u32>,
    inc: Vec<u32>,
    axis: usize,
    halo: i64,
    bounds: Vec<i64>,
    /// Local state in slot order: own particles and ghosts.
    st: State<R>,
    gid: Vec<u32>,
    own: Vec<bool>,
    /// User index → local slot (own and ghost), NONE elsewhere.
    slot_of: Vec<u32>,
    grid: Option<Grid<R>>,
    buf: Option<JacobiBuffers<R>>,
    /// Maximal slot ranges of one kind: (start, end, own).
    runs: Vec<(usize, usize, bool)>,
    peers_out: Vec<usize>,
    send_slots: Vec<Vec<u32>>,
    peers_in: Vec<usize>,
    recv_slots: Vec<Vec<u32>>,
    sendbuf: Vec<Vec<u8>>,
    recvbuf: Vec<Vec<u8>>,
    dirty: bool,
    local_bars: Vec<(u32, u32, u32)>,
    local_anchors: Vec<(u32, u32)>,
    local_guides: Vec<(u32, u32)>,
    acc: Accum<R::V>,
    pub counters: Counters,
    /// The run's totals of the last step (every rank holds the same).
    pub mpi_stats: crate::MpiStats,
}

impl<R: Wire> Dom<R> {
    /// Every rank's part of the plan's initial state (no communication:
    /// every rank holds the plan and cuts it the same way).
    pub fn build(plan: &Plan, comm: Comm) -> Self {
        let full = State::<R>::new(plan);
        let model = Model::<R>::new(plan);
        let stages = plan.stages();
        let n = full.len();
        let pos = &plan.scene().particles.positions;
        // The axis of the largest extent.
        let (lo, hi) = pos.iter().fold(
            (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)),
            |(lo, hi), p| (lo.min(*p), hi.max(*p)),
        );
        let ext = if n > 0 { hi - lo } else { DVec3::ZERO };
        let axis = if ext.x >= ext.y && ext.x >= ext.z {
            0
        } else if ext.y >= ext.z {
            1
        } else {
            2
        };
        let strategy = stages.has(Stage::Grid).then_some(plan.grid());
        // Slabs are whole cells; without a grid, layers of 1/(8·ranks) of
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
        let layer = |p: R::V| p.cell(inv_cell)[axis] as i64;
        let layers: Vec<i64> = full.x.iter().map(|&p| layer(p)).collect();
        let lmin = layers.iter().copied().min().unwrap_or(0);
        let lmax = layers.iter().copied().max().unwrap_or(0);
        let bins = (lmax - lmin + 1).clamp(1, HISTOGRAM_BINS) as usize;
        let bounds = quantile_bounds(
            &histogram(layers.iter().copied(), lmin, bins),
            lmin,
            comm.size,
        );
        let owner = |l: i64| bounds.partition_point(|&b| b <= l) - 1;
        let mine: Vec<usize> = (0..n).filter(|&i| owner(layers[i]) == comm.rank).collect();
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
        let has_bars = stages.has(Stage::Bars);
        let pairs = model.bar_pairs();
        let bar_counts =
            (has_bars && model.averaging).then(|| bar_counts(n, &pairs, &full.inv_mass));
        let (mut inc_start, mut inc) = (vec![0u32; n + 1], Vec::new());
        if has_bars {
            for &(a, b) in &pairs {
                inc_start[a as usize + 1] += 1;
                inc_start[b as usize + 1] += 1;
            }
            for i in 0..n {
                inc_start[i + 1] += inc_start[i];
            }
            inc = vec![0u32; inc_start[n] as usize];
            let mut fill = inc_start.clone();
            for (k, &(a, b)) in pairs.iter().enumerate() {
                for p in [a, b] {
                    inc[fill[p as usize] as usize] = k as u32;
                    fill[p as usize] += 1;
                }
            }
        }
        let mut slot_of = vec![NONE; n];
        for (s, &i) in mine.iter().enumerate() {
            slot_of[i] = s as u32;
        }
        let own_n = mine.len();
        Dom {
            comm,
            stages,
            strategy,
            cell,
            inv_cell,
            n,
            radius: full.radius,
            inv_mass: full.inv_mass,
            bar_counts,
            inc_start,
            inc,
            axis,
            halo,
            bounds,
            st,
            gid: mine.iter().map(|&i| i as u32).collect(),
            own: vec![true; own_n],
            slot_of,
            grid: None,
            buf: None,
            runs: vec![(0, own_n, true)],
            peers_out: Vec::new(),
            send_slots: Vec::new(),
            peers_in: Vec::new(),
            recv_slots: Vec::new(),
            sendbuf: Vec::new(),
            recvbuf: Vec::new(),
            dirty: false,
            local_bars: Vec::new(),
            local_anchors: Vec::new(),
            local_guides: Vec::new(),
            acc: Accum::default(),
            counters: Counters::default(),
            mpi_stats: crate::MpiStats::default(),
            model,
        }
    }

    /// Bytes this rank holds in its grid and contact buffers.
    pub fn grid_bytes(&self) -> usize {
        self.grid.as_ref().map_or(0, |g| g.bytes()) + self.buf.as_ref().map_or(0, |b| b.bytes())
    }

    /// Bytes this rank holds in its particle state (own and ghosts).
    pub fn state_bytes(&self) -> usize {
        self.st.bytes()
    }

    fn layer(&self, p: R::V) -> i64 {
        p.cell(self.inv_cell)[self.axis] as i64
    }

    fn owner(&self, l: i64) -> usize {
        self.bounds.partition_point(|&b| b <= l) - 1
    }

    /// One substep (docs/MODEL.md §2–§6) on this rank.
    pub fn substep(&mut self, stats: &mut StepStats) {
        self.compact();
        let stages = self.stages;
        let grid_stage = stages.has(Stage::Grid);
        run_substep(
            stages,
            self.model.iterations,
            stats,
            |stage, stats| match stage {
                Stage::Integrate => {
                    integrate_all(&mut self.st, &self.model);
                    if !grid_stage {
                        self.decompose();
                    }
                }
                Stage::Grid => self.decompose(),
                Stage::Bars => {
                    self.refresh();
                    self.bars();
                    self.dirty = true;
                }
                Stage::Anchors => {
                    self.anchors();
                    self.dirty = true;
                }
                Stage::Guides => {
                    self.guides();
                    self.dirty = true;
                }
                Stage::Contacts => {
                    self.refresh();
                    self.contacts(stats);
                    self.dirty = true;
                }
                Stage::Colliders => {
                    self.colliders();
                    self.dirty = true;
                }
            },
        );
    }

    /// Drops the ghosts, keeping the own particles in slot order.
    fn compact(&mut self) {
        if self.own.iter().all(|&o| o) {
            return;
        }
        let keep: Vec<usize> = (0..self.own.len()).filter(|&s| self.own[s]).collect();
        for &g in &self.gid {
            self.slot_of[g as usize] = NONE;
        }
        self.reorder(&keep);
        for (s, &g) in self.gid.iter().enumerate() {
            self.slot_of[g as usize] = s as u32;
        }
        self.runs = vec![(0, keep.len(), true)];
    }

    /// Replaces the local arrays by their entries at `order`.
    fn reorder(&mut self, order: &[usize]) {
        fn pick<T: Copy>(v: &[T], order: &[usize]) -> Vec<T> {
            order.iter().map(|&k| v[k]).collect()
        }
        self.st.x = pick(&self.st.x, order);
        self.st.disp = pick(&self.st.disp, order);
        self.gid = pick(&self.gid, order);
        self.own = pick(&self.own, order);
        self.st.radius = Self::global_attr(&self.radius, &self.gid);
        self.st.inv_mass = Self::global_attr(&self.inv_mass, &self.gid);
    }

    fn global_attr(a: &Attribute<R>, ids: &[u32]) -> Attribute<R> {
        match a {
            Attribute::Uniform(v) => Attribute::Uniform(*v),
            Attribute::PerParticle(v) => {
                Attribute::PerParticle(ids.iter().map(|&i| v[i as usize]).collect())
            }
        }
    }

    /// Migration, rebalancing, ghosts and the local grid (the state holds
    /// only own particles, integrated).
    fn decompose(&mut self) {
        let cells = self.balance();
        self.migrate(&cells);
        let (send, recv) = self.exchange_ghosts();
        let slot = self.order_local_state();
        self.halo_lists(&send, &recv, &slot);
        self.local_constraints();
    }

    /// The global cell box (the serial grid's layout decision) and the
    /// counts each slab would hold; moves the slab boundaries to the count
    /// quantiles when the largest slab is above [`REBALANCE_ABOVE`] × the
    /// mean and that helps. Returns the own particles' cells.
    fn balance(&mut self) -> Vec<IVec3> {
        let size = self.comm.size;
        let cells: Vec<IVec3> = self.st.x.iter().map(|p| p.cell(self.inv_cell)).collect();
        let axis = self.axis;
        // Global cell box (the serial grid's layout decision) and the
        // counts each slab would hold.
        let (mut lo, mut hi) = (IVec3::MAX, IVec3::MIN);
        for &c in &cells {
            lo = lo.min(c);
            hi = hi.max(c);
        }
        // (i64: a rank without particles has hi = i32::MIN, whose negation
        // overflows i32)
        let mut mins = [lo.x, lo.y, lo.z, hi.x, hi.y, hi.z].map(|v| v as i64);
        for m in &mut mins[3..] {
            *m = -*m;
        }
        self.comm.min(&mut mins);
        let (glo, ghi) = (
            IVec3::new(mins[0] as i32, mins[1] as i32, mins[2] as i32),
            IVec3::new(-mins[3] as i32, -mins[4] as i32, -mins[5] as i32),
        );
        let mut counts = vec![0i64; size];
        for c in &cells {
            counts[self.owner(c[axis] as i64)] += 1;
        }
        self.comm.sum(&mut counts);
        let max = counts.iter().copied().max().unwrap_or(0);
        if size > 1 && max as f64 > REBALANCE_ABOVE * self.n as f64 / size as f64 {
            let (l0, l1) = (glo[axis] as i64, ghi[axis] as i64);
            let bins = (l1 - l0 + 1).clamp(1, HISTOGRAM_BINS) as usize;
            let mut h = histogram(cells.iter().map(|c| c[axis] as i64), l0, bins);
            self.comm.sum(&mut h);
            let bounds = quantile_bounds(&h, l0, size);
            let mut balanced = vec![0i64; size];
            for (b, &c) in h.iter().enumerate() {
                balanced[bounds.partition_point(|&x| x <= l0 + b as i64) - 1] += c;
            }
            // Only when it helps: particles in too few layers cannot be
            // split further (every rank decides alike from the same sums).
            if balanced.iter().copied().max().unwrap_or(0) < max {
                self.bounds = bounds;
                self.counters.rebalances += 1;
                counts = balanced;
            }
        }
        self.counters.max_owned = counts.iter().copied().max().unwrap_or(0) as u64;
        self.counters.min_owned = counts.iter().copied().min().unwrap_or(0) as u64;
        cells
    }

    /// Migration: (user index, x, d) of every particle whose cell left the
    /// slab, to its new owner (`cells` from [`Dom::balance`]).
    fn migrate(&mut self, cells: &[IVec3]) {
        let (rank, size) = (self.comm.rank, self.comm.size);
        let own_n = self.st.len();
        let axis = self.axis;
        let rec = 4 + 6 * R::BYTES;
        let mut out = vec![Vec::new(); size];
        let mut keep = Vec::with_capacity(own_n);
        for (s, c) in cells.iter().enumerate() {
            let o = self.owner(c[axis] as i64);
            if o == rank {
                keep.push(s);
            } else {
                let b = &mut out[o];
                b.extend_from_slice(&self.gid[s].to_le_bytes());
                put_v::<R>(self.st.x[s], b);
                put_v::<R>(self.st.disp[s], b);
                self.slot_of[self.gid[s] as usize] = NONE;
                self.counters.migrated += 1;
            }
        }
        let (inbox, _) = self.comm.all_to_all(&out);
        self.reorder(&keep);
        for r in inbox.chunks_exact(rec) {
            self.gid.push(take_u32(r));
            self.st.x.push(take_v::<R>(&r[4..]));
            self.st.disp.push(take_v::<R>(&r[4 + 3 * R::BYTES..]));
            self.own.push(true);
        }
        for (s, &g) in self.gid.iter().enumerate() {
            self.slot_of[g as usize] = s as u32;
        }
    }

    /// Ghosts: the halo layers of every other slab, and the far ends of
    /// bars with one end on another rank (requested by that rank), appended
    /// after the own particles. Returns, per rank, the own slots sent to it
    /// and the arrival indices received from it.
    fn exchange_ghosts(&mut self) -> (Vec<Vec<u32>>, Vec<Vec<u32>>) {
        let (rank, size) = (self.comm.rank, self.comm.size);
        let own_n = self.gid.len();
        let mut send: Vec<Vec<u32>> = vec![Vec::new(); size];
        let h = self.halo;
        if h > 0 {
            for s in 0..own_n {
                let l = self.layer(self.st.x[s]);
                for (r, w) in self.bounds.windows(2).enumerate() {
                    let (b0, b1) = (w[0], w[1]);
                    if r != rank && b0 < b1 && b0.saturating_sub(h) <= l && l < b1.saturating_add(h)
                    {
                        send[r].push(s as u32);
                    }
                }
            }
        }
        if self.stages.has(Stage::Bars) {
            let mut req: Vec<u32> = Vec::new();
            for s in 0..own_n {
                let g = self.gid[s] as usize;
                for &k in &self.inc[self.inc_start[g] as usize..self.inc_start[g + 1] as usize] {
                    let b = &self.model.bars[k as usize];
                    let q = if b.a as usize == g { b.b } else { b.a };
                    if self.slot_of[q as usize] == NONE {
                        req.push(q);
                    }
                }
            }
            req.sort_unstable();
            req.dedup();
            let bytes: Vec<u8> = req.iter().flat_map(|q| q.to_le_bytes()).collect();
            let (all, starts) = self.comm.all_gather_parts(&bytes);
            for r in (0..size).filter(|&r| r != rank) {
                for q in all[starts[r]..starts[r + 1]].chunks_exact(4) {
                    let s = self.slot_of[take_u32(q) as usize];
                    if s != NONE {
                        send[r].push(s);
                    }
                }
            }
        }
        let grec = 4 + 3 * R::BYTES;
        let mut out = vec![Vec::new(); size];
        for (r, list) in send.iter_mut().enumerate() {
            list.sort_unstable();
            list.dedup();
            for &s in list.iter() {
                let s = s as usize;
                let b = &mut out[r];
                b.extend_from_slice(&self.gid[s].to_le_bytes());
                put_v::<R>(self.st.x[s], b);
            }
        }
        let (inbox, starts) = self.comm.all_to_all(&out);
        let mut recv: Vec<Vec<u32>> = vec![Vec::new(); size];
        for r in 0..size {
            for g in inbox[starts[r]..starts[r + 1]].chunks_exact(grec) {
                recv[r].push(self.gid.len() as u32);
                self.gid.push(take_u32(g));
                let x = take_v::<R>(&g[4..]);
                self.st.x.push(x);
                self.st.disp.push(R::V::ZERO);
                self.own.push(false);
            }
        }
        let total = self.gid.len();
        self.counters.ghosts += (total - own_n) as u64;
        (send, recv)
    }

    /// The serial state's order: by user index (the serial grids keep a
    /// cell's particles in user order), then core's grid, the contact
    /// buffers and the own/ghost runs for it. Returns arrival index → slot.
    fn order_local_state(&mut self) -> Vec<u32> {
        let total = self.gid.len();
        let mut order: Vec<usize> = (0..total).collect();
        order.sort_unstable_by_key(|&k| self.gid[k]);
        self.reorder(&order);
        // arrival index → slot
        let mut slot = vec![0u32; total];
        for (s, &k) in order.iter().enumerate() {
            slot[k] = s as u32;
        }
        if let Some(strategy) = self.strategy {
            let mut grid = Grid::new(strategy, total, self.cell);
            grid.build(&mut self.st);
            if let Some((user_of, _)) = grid.permutation() {
                let idx: Vec<usize> = user_of.iter().map(|&u| u as usize).collect();
                self.gid = idx.iter().map(|&k| self.gid[k]).collect();
                self.own = idx.iter().map(|&k| self.own[k]).collect();
                let mut inv = vec![0u32; total];
                for (s, &k) in idx.iter().enumerate() {
                    inv[k] = s as u32;
                }
                for v in slot.iter_mut() {
                    *v = inv[*v as usize];
                }
            }
            // The contact buffers for this local state.
            let sorted = strategy == GridStrategy::SortedCells;
            self.buf = self.stages.has(Stage::Contacts).then(|| {
                JacobiBuffers::new(total, self.model.averaging, sorted.then_some(self.cell))
            });
            self.grid = Some(grid);
        }
        for &g in &self.gid {
            self.slot_of[g as usize] = NONE;
        }
        for (s, &g) in self.gid.iter().enumerate() {
            self.slot_of[g as usize] = s as u32;
        }
        self.runs.clear();
        for s in 0..total {
            match self.runs.last_mut() {
                Some(r) if r.2 == self.own[s] => r.1 = s + 1,
                _ => self.runs.push((s, s + 1, self.own[s])),
            }
        }
        slot
    }

    /// Halo refresh lists (slots), peers in rank order, and their buffers.
    fn halo_lists(&mut self, send: &[Vec<u32>], recv: &[Vec<u32>], slot: &[u32]) {
        let size = self.comm.size;
        self.peers_out.clear();
        self.send_slots.clear();
        self.peers_in.clear();
        self.recv_slots.clear();
        for r in 0..size {
            if !send[r].is_empty() {
                self.peers_out.push(r);
                self.send_slots
                    .push(send[r].iter().map(|&k| slot[k as usize]).collect());
            }
            if !recv[r].is_empty() {
                self.peers_in.push(r);
                self.recv_slots
                    .push(recv[r].iter().map(|&k| slot[k as usize]).collect());
            }
        }
        let vb = 3 * R::BYTES;
        self.sendbuf = self
            .send_slots
            .iter()
            .map(|l| Vec::with_capacity(l.len() * vb))
            .collect();
        self.recvbuf = self
            .recv_slots
            .iter()
            .map(|l| vec![0u8; l.len() * vb])
            .collect();
        self.dirty = false;
    }

    /// This substep's bars, anchors and guides with an own particle, in the
    /// scene's order (each particle's sums then run in that order).
    fn local_constraints(&mut self) {
        let total = self.gid.len();
        self.local_bars.clear();
        if self.stages.has(Stage::Bars) {
            let mut ks: Vec<u32> = Vec::new();
            for s in 0..total {
                if self.own[s] {
                    let g = self.gid[s] as usize;
                    ks.extend_from_slice(
                        &self.inc[self.inc_start[g] as usize..self.inc_start[g + 1] as usize],
                    );
                }
            }
            ks.sort_unstable();
            ks.dedup();
            for k in ks {
                let b = &self.model.bars[k as usize];
                let (sa, sb) = (self.slot_of[b.a as usize], self.slot_of[b.b as usize]);
                self.local_bars.push((k, sa, sb));
            }
        }
        let own_slot = |p: u32| {
            let s = self.slot_of[p as usize];
            (s != NONE && self.own[s as usize]).then_some(s)
        };
        self.local_anchors = (self.model.anchors.iter().enumerate())
            .filter_map(|(k, a)| own_slot(a.particle).map(|s| (k as u32, s)))
            .collect();
        self.local_guides = (self.model.guides.iter().enumerate())
            .filter_map(|(k, g)| own_slot(g.particle).map(|s| (k as u32, s)))
            .collect();
        self.acc = Accum::new(total);
    }

    /// Refreshes the ghosts' positions from their owners when any stage
    /// moved particles since the last refresh.
    fn refresh(&mut self) {
        if !self.dirty || self.comm.size == 1 {
            self.dirty = false;
            return;
        }
        for (b, slots) in self.sendbuf.iter_mut().zip(&self.send_slots) {
            b.clear();
            for &s in slots {
                put_v::<R>(self.st.x[s as usize], b);
            }
        }
        self.comm.exchange(
            &self.peers_out,
            &self.sendbuf,
            &self.peers_in,
            &mut self.recvbuf,
        );
        let vb = 3 * R::BYTES;
        for (b, slots) in self.recvbuf.iter().zip(&self.recv_slots) {
            for (k, &s) in slots.iter().enumerate() {
                self.st.x[s as usize] = take_v::<R>(&b[k * vb..]);
            }
        }
        self.dirty = false;
    }

    /// Jacobi bars (docs/MODEL.md §4.3): each bar's pair of corrections
    /// from the previous iterate, scaled by the shared divisor under
    /// averaging; each rank adds the sides of its own particles.
    fn bars(&mut self) {
        let omega = self.model.omega;
        for k in 0..self.local_bars.len() {
            let (bk, sa, sb) = self.local_bars[k];
            let (sa, sb) = (sa as usize, sb as usize);
            let b = self.model.bars[bk as usize];
            let (wa, wb) = (self.st.inv_mass.get(sa), self.st.inv_mass.get(sb));
            if let Some((da, db)) = b.corrections(self.st.x[sa], self.st.x[sb], wa, wb) {
                let s = bar_scale(self.bar_counts.as_deref(), omega, b.a, b.b);
                if wa > R::ZERO && self.own[sa] {
                    self.acc.add(sa, da * s);
                }
                if wb > R::ZERO && self.own[sb] {
                    self.acc.add(sb, db * s);
                }
            }
        }
        // Averaging scaled each bar already; otherwise ω here.
        let post = if self.bar_counts.is_some() {
            R::ONE
        } else {
            omega
        };
        self.acc.apply(&mut self.st.x, &mut self.st.disp, |_| post);
    }

    fn anchors(&mut self) {
        for k in 0..self.local_anchors.len() {
            let (a, s) = self.local_anchors[k];
            let a = self.model.anchors[a as usize];
            let s = s as usize;
            if self.st.inv_mass.get(s) > R::ZERO {
                let dx = point_correction(self.st.x[s], a.point, a.distance, a.particle);
                self.acc.add(s, dx);
            }
        }
        let model = &self.model;
        self.acc
            .apply(&mut self.st.x, &mut self.st.disp, |c| model.jacobi_scale(c));
    }

    fn guides(&mut self) {
        for k in 0..self.local_guides.len() {
            let (g, s) = self.local_guides[k];
            let s = s as usize;
            if self.st.inv_mass.get(s) > R::ZERO {
                let g = &self.model.guides[g as usize];
                let dx = guide_correction(self.st.x[s], &g.shape, g.distance, g.particle);
                self.acc.add(s, dx);
            }
        }
        let model = &self.model;
        self.acc
            .apply(&mut self.st.x, &mut self.st.disp, |c| model.jacobi_scale(c));
    }

    /// The Jacobi contact gather of docs/MODEL.md §4.2 with core's
    /// [`ContactPass`] over the own slots; counts and candidate lists over
    /// the ghosts too (their counts are the divisors' c_j).
    fn contacts(&mut self, stats: &mut StepStats) {
        let grid = self.grid.as_ref().expect("a grid exists when contacts run");
        let buf = self.buf.as_mut().expect("contact buffers");
        let (omega, max_sep) = (self.model.omega, self.model.max_separation);
        let runs = Runs(&self.runs);
        let user_of = Some(self.gid.as_slice());
        buf.pass(&runs, grid, &mut self.st, user_of, omega, max_sep, stats);
    }

    fn colliders(&mut self) {
        let (gid, own) = (&self.gid, &self.own);
        collide_all(&mut self.st, &self.model, |i| gid[i], |i| own[i]);
    }

    /// Every particle's position (or displacement) in user order, on every
    /// rank.
    pub fn read(&mut self, displacements: bool, out: &mut [DVec3]) {
        let mut b = Vec::new();
        for s in 0..self.gid.len() {
            if self.own[s] {
                b.extend_from_slice(&self.gid[s].to_le_bytes());
                // Positions are held relative to the plan's origin
                // (docs/MODEL.md §7.1).
                let v = if displacements {
                    self.st.disp[s].to_dvec3()
                } else {
                    self.st.x[s].to_dvec3() + self.st.origin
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
        for &(i, p) in targets {
            let s = self.slot_of[i as usize];
            if s != NONE && self.own[s as usize] {
                let s = s as usize;
                let new = R::V::from_dvec3(p - self.st.origin);
                self.st.disp[s] = new - self.st.x[s];
                self.st.x[s] = new;
            }
        }
        self.dirty = true;
    }

    /// Overwrites the own particles' state (arrays checked, user order).
    pub fn write_state(&mut self, positions: &[DVec3], displacements: &[DVec3]) {
        for s in 0..self.gid.len() {
            if self.own[s] {
                let g = self.gid[s] as usize;
                self.st.x[s] = R::V::from_dvec3(positions[g] - self.st.origin);
                self.st.disp[s] = R::V::from_dvec3(displacements[g]);
            }
        }
        self.dirty = true;
    }
}

/// The contact stage's pieces on one rank: its runs of own and of ghost
/// slots, in slot order, on the calling thread. Ghost runs supply
/// candidates and counts only: the gather and the statistics cover the own
/// runs.
struct Runs<'a>(&'a [(usize, usize, bool)]);

impl Schedule for Runs<'_> {
    fn run<P: SlotParts, T: Send>(
        &self,
        _n: usize,
        parts: P,
        f: impl Fn(std::ops::Range<usize>, P, bool) -> T + Sync,
        combine: impl Fn(T, T) -> T + Sync,
        empty: T,
    ) -> T {
        let pieces = split_pieces(parts, self.0.iter().map(|&(s0, s1, _)| s0..s1));
        pieces
            .into_iter()
            .zip(self.0)
            .fold(empty, |acc, ((r, p), &(_, _, own))| {
                combine(acc, f(r, p, own))
            })
    }
}
