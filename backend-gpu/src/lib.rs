//! # particula-gpu
//!
//! The wgpu compute backend of particula: the pipeline of docs/MODEL.md §2–§6
//! (integrate, grid, relaxation of bars, anchors, guides, contacts and
//! colliders over substeps and iterations) in WGSL compute kernels
//! (`backend-gpu/src/stages/*.wgsl`), mirroring `particula_core::math`.
//!
//! ```no_run
//! use particula_core::{scenes, Backend, GridStrategy};
//! use particula_gpu::GpuBackend;
//! let plan = scenes::granular_box(1000, GridStrategy::SortedCells).validate().unwrap();
//! let mut gpu = GpuBackend::new(&plan).unwrap();
//! gpu.step(60).unwrap(); // encoded and submitted, nothing read back
//! let mut x = vec![particula_core::glam::DVec3::ZERO; plan.len()];
//! gpu.read_positions(&mut x).unwrap(); // the explicit synchronisation
//! ```
//!
//! ## What runs where
//!
//! - [`Backend::step`] encodes every step of the call into command buffers
//!   and submits them without reading anything back. [`Backend::read_positions`],
//!   [`Backend::read_displacements`], [`Backend::read_stats`] and
//!   [`GpuBackend::wait`] are the synchronisation points.
//! - Only the pipelines and buffers the [`Plan`] needs are created
//!   ([`GpuBackend::pipelines`], [`GpuBackend::buffers`]): no grid without
//!   [`Stage::Grid`], no bar pass without bars, and so on.
//! - Supported: f32 ([`Precision::F64`] is [`BackendError::Unsupported`]),
//!   [`Order::Jacobi`] and [`Order::Coloured`] ([`Order::GaussSeidel`] is
//!   serial only: `Unsupported` when the plan relaxes anything), every grid
//!   strategy, friction and restitution (docs/MODEL.md §3.2–§3.3).
//!
//! ## Layout
//!
//! `buffers` plans and creates every device buffer of the plan (the data);
//! `stages/` has one module per pipeline stage beside its `.wgsl` file
//! (`integrate`, `grid` with `contacts` and `counters`, `bars`, `point`
//! for anchors and guides, `colliders`, `kinematic`), each owning its
//! pipelines and bind groups; [`shaders`] is the one place where WGSL
//! files are composed.
//!
//! ## Kernels
//!
//! - Jacobi stages that couple particles (bars by gather over the CSR
//!   adjacency, contacts) read one position buffer and write the other
//!   (ping-pong), one invocation per particle summing its corrections
//!   (`pair_correction_a`, the bit-exact mirror of the reference's pair
//!   scatter; docs/MODEL.md §4.2). With constraint averaging each pair's
//!   correction is divided by max(c_a, c_b, 1), shared by both partners
//!   (§4.3), so every pair stays mass-balanced: contact counts c_i come from
//!   a counting pass (`counts.*`, buffer `grid.counts`) before every contact
//!   pass; bar counts are static and ride at the end of the bar adjacency.
//!   Anchors and guides (one particle each) keep `Model::jacobi_scale(c_i)`.
//!   No float atomics.
//! - Stages that act on one particle at a time (integrate, anchors, guides,
//!   colliders, coloured bar batches) work in place.
//! - Friction and restitution (docs/MODEL.md §3.2–§3.3) come with the
//!   `+material` variants of the grid and collider modules and their
//!   buffers (`material`, `disp.prev`, `restitution.predicted`); a plan
//!   with μ_s = μ_k = e = 0 builds none of them, so its pipelines, buffers
//!   and arithmetic are the frictionless model's. With friction every
//!   contact pass first copies `disp` to `disp.prev` (`snapshot.*`), from
//!   which the gather reads both partners' displacements of the previous
//!   iterate (`pair_corrections_friction`); colliders add their friction
//!   in place (`collider_friction`). Restitution saves the prediction after
//!   integration (`restitution.save`) and after the iterations writes the
//!   predicted positions into the back buffer (`restitution.predict`),
//!   walks the grid over them (`restitution.contacts.*`: each particle sums
//!   its side of every violated pair's change from the displacements before
//!   the walk, so the pair keeps its momentum — a Jacobi gather where the
//!   CPU backends apply the pairs one after another; the two agree whenever
//!   a particle has at most one such contact) and then applies the
//!   colliders' restitution in place (`restitution.colliders`, per particle
//!   and in scene order as on the CPU).
//! - Grid: `LinkedCells` (clear + `atomicExchange` on bucket heads, `next`
//!   per particle, walks capped at N), `SortedCells` (histogram with atomic
//!   ranks, three-pass prefix scan, scatter, each bucket then put in
//!   particle-index order so sums are reproducible; positions gathered into sorted
//!   order before each search), `MultiCell` (up to 8 entries per particle,
//!   lower-corner rule, rebuilt from the current positions before every
//!   contact pass so contacts formed during the iterations are found).
//!   Cells are hashed exactly as `particula_core::grid`.
//!
//! Results agree with the serial reference within f32 rounding, not bit for
//! bit: the order in which a particle's contact corrections are summed
//! depends on the (atomic) grid build order, and the device's `sqrt`,
//! division, `sin`/`cos` and fused multiply–adds may round differently. With
//! `LinkedCells` and `MultiCell` two runs on one GPU need not agree bit for
//! bit either when a particle has three or more contacts (the list order is
//! set by the atomics); `SortedCells` settles every bucket into
//! particle-index order, so its runs are reproducible. (On Mesa's lavapipe
//! the tests measured bit-identical results to the serial reference on the
//! rope, cloth and granular box.)
//!
//! ## Device
//!
//! One device per process is created on first use and shared by every
//! backend ([`adapter`] and [`limits`] describe it). The adapter is chosen
//! by wgpu from the environment: `WGPU_BACKEND=vulkan|gl|metal|dx12`,
//! `WGPU_ADAPTER_NAME`, `WGPU_POWER_PREF`. The device is created with the
//! adapter's own limits (the defaults would cap storage bindings), and every
//! buffer is checked against them before anything is allocated. Without an
//! adapter, [`BackendError::NoDevice`] says how to get one (a GPU driver, or
//! Mesa's lavapipe: `apt-get install mesa-vulkan-drivers`). wgpu validation
//! and out-of-memory errors are caught with error scopes and a lost device
//! is recorded by a callback; both become [`BackendError::Device`].

#![warn(missing_docs)]

mod buffers;
mod context;
mod memory;
pub mod shaders;
mod stages;

pub use context::{adapter, limits, AdapterSummary};
pub use memory::{memory, INFO};

use buffers::{check_limits, BufferPlan, Buffers};
use context::{context, Context, NAME};
use particula_core::backend::{check_kinematic, check_time};
use particula_core::cells::Layout;
use particula_core::glam::DVec3;
use particula_core::host::Field;
use particula_core::settings::Settings;
use particula_core::state::State;
use particula_core::validate::{check_len, check_state};
use particula_core::MassSums;
use particula_core::{
    Backend, BackendError, Capabilities, GridStrategy, Order, Plan, Precision, Stage, StepStats,
};
use stages::bars::Bars;
use stages::common::{v4s, DISPLACEMENTS, POSITIONS};
use stages::counters::read_buffer;
use stages::grid::Grid;
use stages::kinematic::Kinematic;
use stages::restitution::Restitution;
use stages::{Cursor, InPlace, Setup};
use std::collections::HashMap;
use std::sync::Arc;
use std::time::Instant;

/// Options of [`GpuBackend::with_options`].
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct GpuOptions {
    /// A cap on the size of any one buffer (bytes), below the device's own
    /// `max_buffer_size` / `max_storage_buffer_binding_size` (a memory
    /// budget). `None`: the device's limits.
    pub max_buffer_bytes: Option<u64>,
    /// SortedCells: always key cells by hash (the layout for sparse
    /// scenes), never by their index in the particles' cell box (the dense
    /// layout, chosen on the device when the box is compact; docs/MODEL.md
    /// §5). Both give the same results bit for bit; a switch for comparing
    /// them (tests, `examples/gpu_bench.rs`). Default `false`.
    pub hashed_cells: bool,
}

/// A device buffer the backend created (see [`GpuBackend::buffers`]).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct BufferInfo {
    /// Its name, e.g. `positions.0`, `grid.head`, `bars`.
    pub name: &'static str,
    /// Its size in bytes.
    pub bytes: u64,
    /// Whether it belongs to the grid (counted in [`StepStats::grid_bytes`]).
    pub grid: bool,
}

/// The stages a plan runs, each `None` when the plan lacks it.
struct Pipeline {
    integrate: Option<InPlace>,
    grid: Option<Grid>,
    bars: Option<Bars>,
    anchors: Option<InPlace>,
    guides: Option<InPlace>,
    colliders: Option<InPlace>,
    restitution: Option<Restitution>,
    kinematic: Option<Kinematic>,
}

impl Pipeline {
    /// Builds the stages of `setup` over `buffers`.
    fn new(ctx: &Context, buffers: &Buffers, setup: &Setup) -> Result<Self, BackendError> {
        // Stage `s` built by `make` when the plan has it.
        fn build<T>(
            s: Stage,
            make: fn(&Context, &Buffers, &Setup) -> Result<T, BackendError>,
            (ctx, buffers, setup): (&Context, &Buffers, &Setup),
        ) -> Result<Option<T>, BackendError> {
            setup
                .stages
                .has(s)
                .then(|| make(ctx, buffers, setup))
                .transpose()
        }
        let a = (ctx, buffers, setup);
        Ok(Pipeline {
            integrate: build(Stage::Integrate, stages::integrate::stage, a)?,
            grid: build(Stage::Grid, Grid::new, a)?,
            bars: build(Stage::Bars, Bars::new, a)?,
            anchors: build(Stage::Anchors, stages::point::anchors, a)?,
            guides: build(Stage::Guides, stages::point::guides, a)?,
            colliders: build(Stage::Colliders, stages::colliders::stage, a)?,
            restitution: build(Stage::Restitution, Restitution::new, a)?,
            kinematic: None,
        })
    }

    /// Records one substep: integration (and restitution's save of the
    /// prediction) and the grid build, then per iteration the stages of
    /// `particula_core::pipeline::RELAXATION` in its order, then
    /// restitution (docs/MODEL.md §8).
    fn encode_substep(
        &self,
        pass: &mut wgpu::ComputePass<'_>,
        cursor: &mut Cursor<'_>,
        iterations: u32,
    ) {
        if let Some(s) = &self.integrate {
            s.encode(pass, cursor);
        }
        if let Some(r) = &self.restitution {
            r.encode_save(pass, cursor);
        }
        if let Some(g) = &self.grid {
            g.encode(pass, cursor);
        }
        for _ in 0..iterations {
            // The relaxation order is core's, defined once.
            for stage in particula_core::pipeline::RELAXATION {
                match stage {
                    Stage::Bars => self.bars.as_ref().map(|s| s.encode(pass, cursor)),
                    Stage::Anchors => self.anchors.as_ref().map(|s| s.encode(pass, cursor)),
                    Stage::Guides => self.guides.as_ref().map(|s| s.encode(pass, cursor)),
                    Stage::Contacts => self.grid.as_ref().map(|g| g.encode_contacts(pass, cursor)),
                    Stage::Colliders => self.colliders.as_ref().map(|s| s.encode(pass, cursor)),
                    Stage::Integrate | Stage::Grid | Stage::Restitution => None,
                };
            }
        }
        if let Some(r) = &self.restitution {
            r.encode(pass, cursor, self.grid.as_ref());
        }
    }

    /// Pipeline names in pipeline order.
    fn names(&self) -> Vec<&'static str> {
        let mut out = Vec::new();
        self.integrate.iter().for_each(|s| s.names(&mut out));
        self.grid.iter().for_each(|s| s.names(&mut out));
        self.bars.iter().for_each(|s| s.names(&mut out));
        for s in [&self.anchors, &self.guides, &self.colliders]
            .into_iter()
            .flatten()
        {
            s.names(&mut out);
        }
        self.restitution.iter().for_each(|s| s.names(&mut out));
        self.kinematic.iter().for_each(|s| s.names(&mut out));
        out
    }
}

/// The wgpu compute backend (see the crate documentation).
///
/// Statistics: [`StepStats::pair_tests`] and [`StepStats::contacts`] are
/// counted on the device with 64-bit (two u32) atomic counters and read
/// back only by a synchronisation: [`Backend::read_stats`] or a read of
/// state. [`StepStats::stage_time`] is
/// always zero: stages run back to back on the device without timestamps.
/// [`StepStats::total_time`] runs from the start of `step` until the first
/// synchronisation after it found the device idle (so it includes the
/// device's execution when `read_stats` is called right after `step`).
pub struct GpuBackend {
    plan: Plan,
    /// What [`Backend::settings`] returns (made from `plan`).
    settings: Settings,
    ctx: Arc<Context>,
    n: u32,
    substeps: u32,
    iterations: u32,
    dt: f64,
    steps_done: u64,
    /// The time given to [`Backend::set_time`] (0 until then); `time()` is
    /// this plus `steps_done · dt`.
    time_base: f64,
    strategy: Option<GridStrategy>,
    buffers: Buffers,
    pipeline: Pipeline,
    /// Index of the position buffer holding the current positions.
    front: usize,
    readback: Option<wgpu::Buffer>,
    /// The host-side statistics of the last `step` call, not yet completed
    /// by the device counters (`None` once synchronised).
    pending: Option<StepStats>,
    step_start: Option<Instant>,
    /// The statistics as of the last synchronisation.
    stats: StepStats,
}

impl GpuBackend {
    /// Creates the backend with [`GpuOptions`].
    ///
    /// Errors: [`BackendError::Unsupported`] for f64 or Gauss–Seidel
    /// (checked before any device is touched), [`BackendError::Device`]
    /// when there is no adapter (the message says how to get one) or wgpu
    /// reports an error, [`BackendError::Limit`] when a buffer would exceed
    /// the device's limits or [`GpuOptions::max_buffer_bytes`] (checked
    /// before anything is allocated).
    pub fn with_options(plan: &Plan, options: &GpuOptions) -> Result<Self, BackendError> {
        let plan = &Self::supported().resolve(plan)?;
        let ctx = context()?;
        ctx.check_alive()?;
        let setup = Setup::new(plan, &ctx.limits, options.hashed_cells);
        let plans = Self::buffer_plans(&setup);
        check_limits(
            &plans,
            &ctx.limits,
            options,
            plan.len(),
            stages::grid::storage_per_stage(&setup),
        )?;
        let buffers = Buffers::new(&ctx, plans, stages::common::bind_state)?;
        let pipeline = Pipeline::new(&ctx, &buffers, &setup)?;
        let s = plan.scene();
        let stats = StepStats {
            grid_bytes: buffers.grid_bytes() as usize,
            state_bytes: buffers.state_bytes() as usize,
            ..Default::default()
        };
        Ok(GpuBackend {
            plan: plan.clone(),
            settings: plan.settings(),
            ctx,
            n: setup.n,
            substeps: plan.substeps(),
            iterations: plan.iterations(),
            dt: s.solver.dt,
            steps_done: 0,
            time_base: 0.0,
            strategy: setup.strategy,
            buffers,
            pipeline,
            front: 0,
            readback: None,
            pending: None,
            step_start: None,
            stats,
        })
    }

    /// Every buffer the plan's stages need, state first.
    fn buffer_plans(setup: &Setup) -> Vec<BufferPlan> {
        let has = |s: Stage| setup.stages.has(s);
        let mut plans = stages::common::buffers(setup);
        plans.extend(stages::grid::buffers(setup));
        if has(Stage::Bars) {
            plans.extend(stages::bars::buffers(setup));
        }
        if has(Stage::Anchors) {
            plans.extend(stages::point::anchor_buffers(setup));
        }
        if has(Stage::Guides) {
            plans.extend(stages::point::guide_buffers(setup));
        }
        if has(Stage::Colliders) {
            plans.extend(stages::colliders::buffers(setup));
        }
        plans.extend(stages::material::buffers(setup));
        plans
    }

    /// The capabilities (the same constructor name as the CPU backends'):
    /// f32, the Jacobi and coloured orders, every grid strategy, friction
    /// and restitution.
    pub fn supported() -> Capabilities {
        Capabilities {
            backend: NAME,
            precisions: vec![Precision::F32],
            orders: vec![Order::Jacobi, Order::Coloured],
            strategies: GridStrategy::ALL.to_vec(),
            auto_grid: particula_core::advice::auto_grid(particula_core::Hardware::Gpu),
            parallel: true,
            friction: true,
            restitution: true,
        }
    }

    /// Names of the compute pipelines created for this plan, in pipeline
    /// order (e.g. `integrate`, `grid.sorted.count`, `contacts.sorted`,
    /// `colliders`); `kinematic` is added on the first
    /// [`Backend::set_kinematic`].
    pub fn pipelines(&self) -> Vec<&'static str> {
        self.pipeline.names()
    }

    /// The device buffers created for this plan (readback and kinematic
    /// staging buffers appear once first used).
    pub fn buffers(&self) -> Vec<BufferInfo> {
        let mut out = self.buffers.infos().to_vec();
        let info = |name, b: &wgpu::Buffer, grid| BufferInfo {
            name,
            bytes: b.size(),
            grid,
        };
        if let Some(g) = &self.pipeline.grid {
            out.push(info("grid.counters.read", &g.counters.staging, true));
        }
        if let Some(r) = &self.readback {
            out.push(info("readback", r, false));
        }
        if let Some(t) = self
            .pipeline
            .kinematic
            .as_ref()
            .and_then(|k| k.targets.as_ref())
        {
            out.push(info("kinematic.targets", t, false));
        }
        out
    }

    /// The adapter the backend runs on.
    pub fn adapter(&self) -> &AdapterSummary {
        &self.ctx.summary
    }

    /// The grid strategy in use (`None` without [`Stage::Grid`]).
    pub fn strategy(&self) -> Option<GridStrategy> {
        self.strategy
    }

    /// SortedCells: the cell-key layout its last grid build chose on the
    /// device (docs/MODEL.md §5), [`Layout::Dense`] over the particles'
    /// cell box when it has at most `DENSE_CELLS_PER_PARTICLE`·N + 64 cells
    /// (and [`GpuOptions::hashed_cells`] is off), else [`Layout::Hashed`].
    /// Waits for the device. `None` for the other strategies, without a
    /// grid, or before the first step.
    pub fn read_cell_layout(&mut self) -> Result<Option<Layout>, BackendError> {
        self.sync()?;
        match &self.pipeline.grid {
            Some(g) if self.steps_done > 0 => g.read_layout(&self.ctx),
            _ => Ok(None),
        }
    }

    /// Blocks until the device has finished all submitted work (for
    /// timing: synchronise before reading the clock).
    pub fn wait(&self) -> Result<(), BackendError> {
        self.ctx.wait()
    }

    /// Completes the pending statistics of the last `step` with the device
    /// counters (waiting for the device); nothing to do when synchronised.
    fn sync(&mut self) -> Result<(), BackendError> {
        let Some(mut s) = self.pending.clone() else {
            return Ok(());
        };
        if s.steps > 0 {
            match &self.pipeline.grid {
                Some(g) => (s.pair_tests, s.contacts) = g.counters.read(&self.ctx)?,
                None => self.ctx.wait()?,
            }
            if let Some(t) = self.step_start {
                s.total_time = t.elapsed();
            }
        }
        self.stats = s;
        self.pending = None;
        Ok(())
    }

    fn read_vec(&mut self, field: Field, out: &mut [DVec3]) -> Result<(), BackendError> {
        check_len(field.name(), out.len(), self.plan.len())?;
        self.sync()?;
        if out.is_empty() {
            return Ok(());
        }
        let bytes = 16 * self.n as u64;
        if self.readback.is_none() {
            self.readback = Some(self.ctx.scoped("creating the readback buffer", || {
                self.ctx.device.create_buffer(&wgpu::BufferDescriptor {
                    label: Some("readback"),
                    size: bytes,
                    usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
                    mapped_at_creation: false,
                })
            })?);
        }
        let src = match field {
            Field::Positions => self.buffers.get(POSITIONS[self.front]),
            Field::Displacements => self.buffers.get(DISPLACEMENTS),
        };
        let staging = self.readback.as_ref().expect("created above");
        let data = read_buffer(&self.ctx, src, 0, staging, bytes)?;
        let v: &[[f32; 4]] = bytemuck::cast_slice(&data);
        // Positions are held relative to the plan's origin (docs/MODEL.md §7.1).
        let shift = match field {
            Field::Positions => self.plan.origin(),
            Field::Displacements => DVec3::ZERO,
        };
        for (o, p) in out.iter_mut().zip(v) {
            *o = DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64) + shift;
        }
        Ok(())
    }

    /// The host-side statistics of a `step(steps)` call (the device adds
    /// pair tests and contacts).
    fn host_stats(&self, steps: u32) -> StepStats {
        let mut stats = StepStats {
            grid_bytes: self.stats.grid_bytes,
            state_bytes: self.stats.state_bytes,
            ..Default::default()
        };
        stats.steps = steps as u64;
        stats.substeps = steps as u64 * self.substeps as u64;
        for st in self.plan.stages().iter() {
            stats.stage_runs[st.index()] = match st {
                Stage::Integrate | Stage::Grid | Stage::Restitution => stats.substeps,
                _ => stats.substeps * self.iterations as u64,
            };
        }
        stats
    }
}

impl Backend for GpuBackend {
    fn new(plan: &Plan) -> Result<Self, BackendError> {
        Self::with_options(plan, &GpuOptions::default())
    }

    fn name(&self) -> &'static str {
        NAME
    }

    fn capabilities(&self) -> Capabilities {
        Self::supported()
    }

    fn settings(&self) -> &Settings {
        &self.settings
    }

    fn mass_sums(&mut self) -> Result<MassSums, BackendError> {
        let (x, d) = self.read_state()?;
        Ok(MassSums::of(&self.plan, &x, &d)?)
    }

    fn step(&mut self, steps: u32) -> Result<(), BackendError> {
        let start = Instant::now();
        self.ctx.check_alive()?;
        let stats = self.host_stats(steps);
        let ctx = self.ctx.clone();
        let mut cursor = Cursor {
            state: &self.buffers.state.groups,
            max_groups: ctx.limits.max_compute_workgroups_per_dimension,
            front: self.front,
        };
        let pipeline = &self.pipeline;
        ctx.scoped("encoding and submitting steps", || {
            for k in 0..steps {
                let mut enc = ctx
                    .device
                    .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                        label: Some("step"),
                    });
                if k == 0 {
                    if let Some(g) = &pipeline.grid {
                        g.counters.clear(&mut enc);
                    }
                }
                {
                    let mut pass = enc.begin_compute_pass(&wgpu::ComputePassDescriptor {
                        label: Some("step"),
                        timestamp_writes: None,
                    });
                    for _ in 0..self.substeps {
                        pipeline.encode_substep(&mut pass, &mut cursor, self.iterations);
                    }
                }
                ctx.queue.submit([enc.finish()]);
                // Let wgpu recycle finished submissions without waiting (a
                // poll error resurfaces at the next synchronisation).
                let _ = ctx.device.poll(wgpu::PollType::Poll);
            }
        })?;
        self.front = cursor.front;
        self.steps_done += steps as u64;
        self.pending = Some(stats);
        self.step_start = Some(start);
        Ok(())
    }

    fn read_positions(&mut self, out: &mut [DVec3]) -> Result<(), BackendError> {
        self.read_vec(Field::Positions, out)
    }

    fn read_displacements(&mut self, out: &mut [DVec3]) -> Result<(), BackendError> {
        self.read_vec(Field::Displacements, out)
    }

    fn set_kinematic(&mut self, targets: &[(u32, DVec3)]) -> Result<(), BackendError> {
        check_kinematic(&self.plan, targets)?;
        if targets.is_empty() {
            return Ok(());
        }
        // Later targets for the same particle win (one invocation each).
        let mut last: HashMap<u32, usize> = HashMap::new();
        for (k, (i, _)) in targets.iter().enumerate() {
            last.insert(*i, k);
        }
        let data: Vec<[f32; 4]> = targets
            .iter()
            .enumerate()
            .filter(|(k, (i, _))| last[i] == *k)
            .map(|(_, (i, x))| {
                let x = *x - self.plan.origin();
                [x.x as f32, x.y as f32, x.z as f32, f32::from_bits(*i)]
            })
            .collect();
        if self.pipeline.kinematic.is_none() {
            self.pipeline.kinematic = Some(Kinematic::new(&self.ctx, &self.buffers)?);
        }
        let kinematic = self.pipeline.kinematic.as_mut().expect("created above");
        kinematic.apply(&self.ctx, &self.buffers.state.groups, self.front, &data)
    }

    /// Synchronises with the device (reading its statistics counters) and
    /// returns the statistics of the last [`Backend::step`] call; a read or
    /// device error is returned, never hidden.
    fn read_stats(&mut self) -> Result<StepStats, BackendError> {
        self.sync()?;
        Ok(self.stats.clone())
    }

    fn time(&self) -> f64 {
        self.time_base + self.steps_done as f64 * self.dt
    }

    fn write_state(
        &mut self,
        positions: &[DVec3],
        displacements: &[DVec3],
    ) -> Result<(), BackendError> {
        check_state(&self.plan, positions, displacements)?;
        if positions.is_empty() {
            return Ok(());
        }
        // The conversion of core's one state constructor and writer, then
        // the same packing as at creation.
        let mut state = State::<f32>::new(&self.plan);
        state.write(positions, displacements, Default::default());
        let (x, disp) = (v4s(&state.x), v4s(&state.disp));
        self.sync()?;
        let ctx = self.ctx.clone();
        let (xbuf, dbuf) = (
            self.buffers.get(POSITIONS[self.front]),
            self.buffers.get(DISPLACEMENTS),
        );
        ctx.scoped("writing the state", || {
            ctx.queue.write_buffer(xbuf, 0, bytemuck::cast_slice(&x));
            ctx.queue.write_buffer(dbuf, 0, bytemuck::cast_slice(&disp));
            ctx.queue.submit([]);
        })
    }

    fn set_time(&mut self, time: f64) -> Result<(), BackendError> {
        check_time(time)?;
        self.time_base = time;
        self.steps_done = 0;
        Ok(())
    }
}
