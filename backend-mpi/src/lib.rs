//! # particula-mpi
//!
//! The MPI backend: the pipeline of docs/MODEL.md §2–§6 on many processes
//! by spatial domain decomposition with ghost (halo) particles, as
//! LAMMPS, LIGGGHTS and HOOMD-blue run on clusters, over the `mpi` crate
//! (rsmpi) and the system's MPI library (Debian: OpenMPI).
//!
//! Every rank constructs the same [`Plan`] (an MPI program is one binary
//! started `-np` times: each rank reads the same scene); [`particula_core::Backend::new`]
//! checks that rank 0's plan is the one every rank holds. The scene's
//! domain is cut into P = Px × Py × Pz blocks of whole cells ([`Layout`]:
//! by default the factorisation with the least halo surface for the
//! scene's extent; slabs, 1 × 1 × P along the longest axis, on request;
//! [`set_layout`] or the variable [`LAYOUT_VAR`]); the boundaries along
//! each axis are shared by every block of that row (a tensor-product grid,
//! as LAMMPS's `balance shift`), and each rank owns the particles whose cell
//! lies in its block.
//!
//! ## A substep on one rank
//!
//! 1. *Integrate* its own particles (per particle, docs/MODEL.md §2).
//! 2. *Decompose*: one reduction gives the largest and smallest own counts
//!    and whether any particle left for a block beyond the neighbouring
//!    ones. When the largest block holds more than 10 % above the mean
//!    count, the boundaries of every cut axis are moved to the
//!    particle-count quantiles of that axis's global layer histogram
//!    (rebalancing; skipped when it would not lower the largest count).
//!    Migrants go to their new owner in three stages, x, y then z, each to
//!    the face neighbour below or above (so an edge or corner neighbour is
//!    two or three hops); after a rebalance or for a far migrant, in one
//!    all-to-all. The ghosts are exchanged in the same staged form: along
//!    each axis, every particle held before that stage (own, and ghosts of
//!    the earlier axes) within [`halo_cells`] cells of the block's face
//!    goes to that face's neighbour (two cells under averaging, so that the
//!    contact counts `c_j` of the first ghost layer, which the divisor
//!    ω / max(c_i, c_j) of docs/MODEL.md §4.3 reads, are computed from
//!    complete neighbourhoods). Interior blocks are kept at least that
//!    thick, so a rank then holds exactly its block grown by the halo,
//!    edges and corners included, from its ≤ 6 face neighbours. The far end
//!    of a bar with one end here that the halo does not bring is requested
//!    from every rank (an all-gather, only when some rank misses one).
//! 3. *Grid*: core's grid ([`particula_core::cells::Grid`]) is built over
//!    the own and ghost particles, in the global order described below.
//!    The local arrays, grid and buffers persist: a rank whose set of
//!    particles did not change (one rank, or no neighbours) rebuilds its
//!    grid in place, as the serial backend does; otherwise the arrays are
//!    updated in place, the grid is reset and the contact buffers resized.
//!    A rank holds no array over the whole scene's particles: radii and
//!    inverse masses given per particle travel with the migrants and
//!    ghosts, and the user index → slot lookups of the constraints go
//!    through a map of the rank's own and ghost particles. The rank holds
//!    the bars with an own end and the anchors of its own particles (a
//!    distributed plan: they travel with the migrants; a bar whose ends
//!    are on two ranks is held by both, each adding its own end's side
//!    from the same two positions and the same averaging scale, computed
//!    once at set-up); the guides and colliders are still the whole
//!    scene's on every rank. [`Host`] keeps only the plan's
//!    [`particula_core::settings::Settings`] (counts, step, options,
//!    stages, the pinned particles' indices): a free particle's inverse
//!    mass for an error is asked of its owner, and
//!    [`particula_core::Backend::mass_sums`] gathers the own particles in
//!    user order and adds them alike on every rank (the serial sum's
//!    bits). The plan a program builds to create the backend is its own,
//!    to drop after [`particula_core::Backend::new`].
//! 4. *Relaxation*: the Jacobi iterations of core's code ([`ContactPass`],
//!    the bar, anchor and guide corrections) on the own particles; before
//!    every stage that reads neighbours (bars, contacts) the ghosts'
//!    positions are refreshed from their owners when they changed, along
//!    the same stages (x, y, z: a ghost is refreshed before it is
//!    forwarded). With friction (docs/MODEL.md §3.2) the gather also reads
//!    the partners' displacements: the ghosts then carry theirs, in their
//!    records and in every refresh.
//!
//! ## Same bits as the serial backend
//!
//! With Jacobi, particle i's correction is a sum over its candidates in the
//! order the serial grid visits them (docs/MODEL.md §4.2): the 27
//! neighbour cells in z-major order, and inside a cell the order of the
//! serial state. With `SortedCells` that state is permuted into cell order
//! at every substep with the particles of a cell in user order
//! (`core::cells`), and with `LinkedCells` the state is in user order. So
//! each rank sorts its own and ghost particles by user index before core's
//! grid sorts them by cell, and every cell's particles are in the serial
//! order — whatever the layout (dense or hashed) of the rank's grid: a
//! gather visits the 27 cells in the same order in both. Bars,
//! anchors and guides sum per particle in the scene's order, which each rank
//! keeps. The agreement test (`tests/ranks.rs`) checks the bits against
//! particula-cpu at 1, 2, 3, 4 and 8 ranks, in slabs and blocks.
//!
//! Supported: Jacobi (with ω and averaging), `SortedCells` and
//! `LinkedCells`, f32 and f64, friction and restitution. Restitution of
//! contacts in the Jacobi order is a gather per particle from the
//! displacements before the stage (docs/MODEL.md §3.3), like the contact
//! gather: the ghosts carry their displacements (records and refreshes),
//! and the displacements right after the decomposition are the predicted
//! ones. Gauss–Seidel and the coloured order are
//! serial sweeps and `MultiCell` re-inserts particles by their moving boxes
//! during the iterations: those return [`BackendError::Unsupported`].
//!
//! ## Building without MPI
//!
//! rsmpi's build script needs the MPI library and headers, so the `mpi`
//! dependency is only built with the configuration flag `particula_mpi`:
//!
//! ```text
//! apt-get install libopenmpi-dev openmpi-bin libclang-dev
//! RUSTFLAGS="--cfg particula_mpi" cargo test --workspace
//! ```
//!
//! `.ci/run` installs OpenMPI and sets the flag. Without it the crate still
//! compiles, [`particula_core::Backend::new`] returns [`BackendError::NoDevice`] saying
//! what to install and how to enable it, and the crate's tests report
//! *not run* (ignored, with that reason) — unless
//! `particula_testkit::device_required` holds (CI), where they fail.
//!
//! ## Running
//!
//! The program initialises MPI once with [`init`] (and keeps the returned
//! [`Mpi`] alive until it is done), then creates backends as usual:
//!
//! ```no_run
//! use particula_core::{scenes, Backend, GridStrategy};
//! let _mpi = particula_mpi::init().unwrap();
//! let plan = scenes::granular_box(1000, GridStrategy::SortedCells).validate().unwrap();
//! let mut sim = particula_mpi::MpiBackend::new(&plan).unwrap();
//! sim.step(10).unwrap();
//! ```
//!
//! started as `mpirun -np 4 ./program` (the benches crate's example
//! `mpi_box`).
//!
//! ## Threads inside a rank
//!
//! Each rank runs its block's per-particle passes — integration, the
//! grid build's cells, keys and permutations, the Jacobi contact gather
//! (its own and ghost runs cut into chunks) and the colliders — on a
//! private rayon pool of [`threads`] threads ([`THREADS_VAR`] or
//! [`set_threads`]; by default the cores this process may use divided by
//! the ranks on its node, at least 1, so that ranks × threads do not
//! oversubscribe the node). Every chunk writes only its own particles and
//! reads the previous iterate, so the bits are the same for every thread
//! count (tested at 1 and 2 ranks × 2 threads). Bars, anchors, guides
//! and the exchanges run on the calling thread.
//!
//! [`Plan`]: particula_core::Plan
//! [`ContactPass`]: particula_core::contact::ContactPass

#![warn(missing_docs)]

#[cfg(not(particula_mpi))]
use glam::DVec3;
use particula_core::host::{Engine, Host};
#[cfg(not(particula_mpi))]
use particula_core::StepStats;
use particula_core::{BackendError, Capabilities, Plan};

#[cfg(particula_mpi)]
mod comm;
#[cfg(particula_mpi)]
mod domain;
#[cfg(particula_mpi)]
mod imp;
#[cfg(particula_mpi)]
mod threads;
#[cfg(not(particula_mpi))]
mod imp {
    //! Built without MPI: nothing can be created.
    use super::*;
    use particula_core::host::{self, Field};

    pub fn init() -> Result<Mpi, BackendError> {
        Err(super::not_built())
    }

    /// Never constructed.
    pub enum Session {}

    /// The engine's state in a build without MPI: uninhabited, its
    /// constructor is the error saying how to build with MPI.
    pub struct Dom<R>(std::convert::Infallible, std::marker::PhantomData<R>);

    impl<R> host::HostState for Dom<R> {
        type Extra = MpiStats;
        fn new(_: &Plan) -> Result<Self, BackendError> {
            Err(super::not_built())
        }
        fn substep(&mut self, _: &mut StepStats) {
            match self.0 {}
        }
        fn grid_bytes(&self) -> usize {
            match self.0 {}
        }
        fn state_bytes(&self) -> usize {
            match self.0 {}
        }
        fn read(&mut self, _: Field, _: &mut [DVec3]) {
            match self.0 {}
        }
        fn set_kinematic(&mut self, _: &[(u32, DVec3)]) {
            match self.0 {}
        }
        fn write_state(&mut self, _: &[DVec3], _: &[DVec3]) {
            match self.0 {}
        }
        fn extra(&self) -> &MpiStats {
            match self.0 {}
        }
    }
}

/// The backend's name.
pub const NAME: &str = "mpi";

/// What a build without the `particula_mpi` configuration says.
#[cfg_attr(particula_mpi, allow(dead_code))]
fn not_built() -> BackendError {
    BackendError::NoDevice {
        backend: NAME,
        message: "particula-mpi was built without MPI: install OpenMPI \
                  (`apt-get install libopenmpi-dev openmpi-bin libclang-dev`) and build with \
                  RUSTFLAGS=\"--cfg particula_mpi\""
            .into(),
    }
}

/// Whether this build has MPI (`--cfg particula_mpi`).
pub const BUILT_WITH_MPI: bool = cfg!(particula_mpi);

/// The initialised MPI environment; MPI is finalised when it is dropped.
/// One per process ([`init`]).
pub struct Mpi {
    #[allow(dead_code)]
    session: imp::Session,
}

impl std::fmt::Debug for Mpi {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Mpi")
            .field("rank", &rank())
            .field("size", &size())
            .finish()
    }
}

/// Initialises MPI for this process (once; a second call is an error).
/// Without MPI in the build: [`BackendError::NoDevice`].
pub fn init() -> Result<Mpi, BackendError> {
    imp::init()
}

/// This process's rank (0 without MPI or before [`init`]).
pub fn rank() -> usize {
    #[cfg(particula_mpi)]
    {
        imp::rank_size().0
    }
    #[cfg(not(particula_mpi))]
    0
}

/// The number of ranks (1 without MPI or before [`init`]).
pub fn size() -> usize {
    #[cfg(particula_mpi)]
    {
        imp::rank_size().1
    }
    #[cfg(not(particula_mpi))]
    1
}

/// How the scene's domain is cut among the ranks (see the crate
/// documentation): blocks of whole cells, P = Px × Py × Pz, with per-axis
/// boundaries shared by all blocks of a row (a tensor-product grid).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Layout {
    /// Px × Py × Pz chosen from the scene's extent in cells: the
    /// factorisation of P with the least halo surface per block among those
    /// whose blocks are at least [`halo_cells`] cells thick, counting an interior block's faces (the default).
    #[default]
    Auto,
    /// Slabs: P blocks along the axis of the largest extent, 1 across it.
    Slabs,
    /// These blocks along x, y and z; their product must be the number of
    /// ranks.
    Blocks([usize; 3]),
}

impl std::str::FromStr for Layout {
    type Err = String;
    /// `auto`, `slabs`, or `PxxPyxPz` (e.g. `2x2x2`).
    fn from_str(s: &str) -> Result<Self, String> {
        match s.trim() {
            "auto" => Ok(Layout::Auto),
            "slabs" => Ok(Layout::Slabs),
            t => {
                let d: Vec<usize> = t
                    .split('x')
                    .map(|v| v.trim().parse::<usize>())
                    .collect::<Result<_, _>>()
                    .map_err(|_| {
                        format!("layout `{s}` (it takes auto, slabs or PxxPyxPz, e.g. 2x2x2)")
                    })?;
                match d[..] {
                    [x, y, z] if x > 0 && y > 0 && z > 0 => Ok(Layout::Blocks([x, y, z])),
                    _ => Err(format!(
                        "layout `{s}` (it takes auto, slabs or PxxPyxPz with every count ≥ 1, e.g. 2x2x2)"
                    )),
                }
            }
        }
    }
}

/// The environment variable a program's [`Layout`] is read from when
/// [`set_layout`] was not called: `auto`, `slabs` or `PxxPyxPz`.
pub const LAYOUT_VAR: &str = "PARTICULA_MPI_LAYOUT";

static LAYOUT: std::sync::Mutex<Option<Layout>> = std::sync::Mutex::new(None);

/// Sets the [`Layout`] of the backends this process creates from now on
/// (every rank must set the same).
pub fn set_layout(layout: Layout) {
    *LAYOUT.lock().unwrap_or_else(|e| e.into_inner()) = Some(layout);
}

/// The layout backends are created with: [`set_layout`]'s, else
/// [`LAYOUT_VAR`]'s, else [`Layout::Auto`]. An unreadable variable is
/// [`BackendError::Unsupported`] naming it and its value.
pub fn layout() -> Result<Layout, BackendError> {
    if let Some(l) = *LAYOUT.lock().unwrap_or_else(|e| e.into_inner()) {
        return Ok(l);
    }
    match std::env::var(LAYOUT_VAR) {
        Ok(v) => v.parse().map_err(|m: String| BackendError::Unsupported {
            backend: NAME,
            option: format!("{m} given in {LAYOUT_VAR}"),
        }),
        Err(_) => Ok(Layout::Auto),
    }
}

/// The environment variable a rank's thread count is read from when
/// [`set_threads`] was not called: a positive integer, or `auto` (the
/// default: the cores this process may use divided by the ranks on its
/// node, at least 1, so that ranks × threads never exceed the cores).
pub const THREADS_VAR: &str = "PARTICULA_MPI_THREADS";

/// Set (to anything), every rank zeroes its ghosts' predicted
/// displacements in the restitution stage (docs/MODEL.md §3.3): the
/// degraded twin the restitution cases of `tests/ranks.rs` must fail. Not
/// for use.
pub const DEGRADE_GHOST_PREDICTED: &str = "PARTICULA_MPI_DEGRADE_GHOST_PREDICTED";

static THREADS: std::sync::Mutex<Option<Option<usize>>> = std::sync::Mutex::new(None);

/// Sets the threads each rank of the backends this process creates from
/// now on runs its block with (`None`: automatic, see [`THREADS_VAR`]).
/// More threads than cores is allowed and only slower; the results are
/// the same bits for every count.
pub fn set_threads(threads: Option<usize>) {
    *THREADS.lock().unwrap_or_else(|e| e.into_inner()) = Some(threads);
}

/// The threads per rank asked for: [`set_threads`]'s, else
/// [`THREADS_VAR`]'s, else automatic (`None`). An unreadable variable
/// (not `auto` nor an integer ≥ 1) is [`BackendError::Unsupported`]
/// naming it and its value.
pub fn threads() -> Result<Option<usize>, BackendError> {
    if let Some(t) = *THREADS.lock().unwrap_or_else(|e| e.into_inner()) {
        return Ok(t);
    }
    match std::env::var(THREADS_VAR) {
        Ok(v) => parse_threads(&v).map_err(|m| BackendError::Unsupported {
            backend: NAME,
            option: format!("{m} given in {THREADS_VAR}"),
        }),
        Err(_) => Ok(None),
    }
}

/// `auto` → `None`, a positive integer → that count.
fn parse_threads(v: &str) -> Result<Option<usize>, String> {
    match v.trim() {
        "auto" => Ok(None),
        t => match t.parse::<usize>() {
            Ok(n) if n >= 1 => Ok(Some(n)),
            _ => Err(format!(
                "threads `{v}` (it takes auto or a count of threads ≥ 1)"
            )),
        },
    }
}

/// The decomposition's own statistics of the last [`particula_core::Backend::step`] call,
/// summed over ranks (counts of the whole run, not per rank).
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct MpiStats {
    /// Ranks.
    pub ranks: usize,
    /// Bytes sent between ranks (halo refreshes, ghost and migration
    /// exchanges, reductions' payload not counted), all ranks.
    pub bytes: u64,
    /// Of which halo refreshes (positions of ghosts) per iteration.
    pub halo_bytes: u64,
    /// Messages sent, all ranks: point-to-point (neighbour exchanges and
    /// halo refreshes) and the size − 1 messages of every all-to-all or
    /// all-gather payload (the fallbacks for far migrants and bars' far
    /// ends); reductions not counted.
    pub messages: u64,
    /// Of [`MpiStats::messages`], those this rank sent (differs by rank).
    pub rank_messages: u64,
    /// This rank's neighbouring blocks (face neighbours, ≤ 6).
    pub neighbours: usize,
    /// The blocks per axis, Px × Py × Pz.
    pub blocks: [usize; 3],
    /// Threads this rank runs its block with ([`THREADS_VAR`]).
    pub threads: usize,
    /// Collective calls (all-to-all exchanges, reductions) per rank.
    pub collectives: u64,
    /// Particles that changed owner.
    pub migrated: u64,
    /// Times the block boundaries were moved.
    pub rebalances: u64,
    /// Ghost particles held, summed over ranks and substeps.
    pub ghosts: u64,
    /// Largest particle count owned by one rank at the last substep.
    pub max_owned: u64,
    /// Smallest particle count owned by one rank at the last substep.
    pub min_owned: u64,
    /// Time in communication calls (waiting for peers included), summed
    /// over ranks, in nanoseconds.
    pub comm_nanos: u64,
    /// Bytes the ranks allocated for their blocks at the end of the step,
    /// summed over ranks: each rank's own particles and ghosts with their
    /// attributes, their bars and anchors, grid, contact buffers, exchange lists and scratch — what
    /// divides by the ranks (÷ [`MpiStats::ranks`] for the mean per rank).
    pub block_bytes: u64,
    /// [`MpiStats::block_bytes`] by part, named by [`BLOCK_PARTS`], summed
    /// over ranks.
    pub block_parts: [u64; BLOCK_PARTS.len()],
    /// Bytes every rank holds for the whole scene's constraints (guides
    /// and colliders; the bars and anchors are distributed, in
    /// [`MpiStats::block_bytes`]) — what does not divide. [`Host`] keeps
    /// no plan on a rank (only its settings), so there is nothing more of
    /// the scene's per-item arrays; a program's own copy is its own.
    pub scene_bytes: u64,
}

/// The parts of [`MpiStats::block_parts`], in its order: the local state
/// (positions, displacements, radii and inverse masses of the own
/// particles and ghosts); the grid and the contact buffers; the
/// bar/anchor/guide accumulator; the halo refresh lists and buffers; the
/// slots' user indices, own flags, cells and the grid's labels of them;
/// the scratch arrays of the compactions and permutations; the bars and
/// anchors held; the substep's local constraint lists.
pub const BLOCK_PARTS: [&str; 8] = [
    "state",
    "grid and contacts",
    "accumulator",
    "halo lists and buffers",
    "slot labels, flags and cells",
    "scratch",
    "bars and anchors",
    "local constraint lists",
];

impl MpiStats {
    /// Load imbalance at the last substep: largest owned count over the
    /// mean (1 = balanced).
    pub fn imbalance(&self, particles: usize) -> f64 {
        if particles == 0 || self.ranks == 0 {
            1.0
        } else {
            self.max_owned as f64 * self.ranks as f64 / particles as f64
        }
    }
}

/// The MPI backend (see the crate documentation): [`Distributed`]'s
/// stages on the generic [`Host`] (which implements
/// [`particula_core::Backend`]).
/// Every call is collective: every rank makes it, with the same arguments.
/// Reads gather every rank's particles into `out` on every rank (user
/// order), so that code run on all ranks takes the same branches;
/// `write_state` keeps each rank's own particles;
/// [`Host::backend_stats`] returns the decomposition's [`MpiStats`].
/// Errors of [`particula_core::Backend::new`]: `Unsupported` for Gauss–Seidel, the
/// coloured order and `MultiCell`, and for a [`Layout`] whose block count is
/// not the number of ranks or an unreadable [`LAYOUT_VAR`]; `NoDevice` without MPI in the build or
/// before [`init`]; `Device` when the ranks' plans differ.
pub type MpiBackend = Host<Distributed>;

/// The MPI engine: each rank runs the stages on its own block.
#[derive(Debug)]
pub struct Distributed;

impl Engine for Distributed {
    const NAME: &'static str = NAME;
    /// The distributed plan: after set-up a rank keeps the plan's
    /// [`particula_core::settings::Settings`] only, no array over the
    /// whole scene.
    const KEEPS_PLAN: bool = false;
    type F32 = imp::Dom<f32>;
    type F64 = imp::Dom<f64>;

    /// Jacobi; `SortedCells` and `LinkedCells`; f32 and f64.
    fn supported() -> Capabilities {
        use particula_core::{GridStrategy, Order, Precision};
        Capabilities {
            backend: NAME,
            precisions: vec![Precision::F32, Precision::F64],
            orders: vec![Order::Jacobi],
            strategies: vec![GridStrategy::SortedCells, GridStrategy::LinkedCells],
            // The serial grid of core on every rank, as the CPU backends.
            auto_grid: particula_core::advice::auto_grid(particula_core::BackendKind::Cpu),
            parallel: true,
            // Friction reads the partners' displacements: with friction
            // the ghosts carry theirs (sent and refreshed with the
            // positions), so the gather reads the serial bits. So does the
            // restitution of contacts, in the Jacobi order an order-free
            // gather (docs/MODEL.md §3.3): with it the ghosts carry their
            // displacements too, and those of their records are the
            // predicted ones.
            friction: true,
            restitution: true,
        }
    }
}

/// Ghost layers (in cells) a plan needs: 2 under averaging (the first
/// layer's contact counts need their own neighbours), else 1.
pub fn halo_cells(plan: &Plan) -> i64 {
    if plan.scene().solver.averaging {
        2
    } else {
        1
    }
}

/// This backend's entry in the facade's registry (`particula::backends()`):
/// its name, capabilities, memory estimate and constructor. The estimate is
/// core's host structures for the whole scene
/// ([`particula_core::memory::host_bytes`]), what one rank holding every
/// particle allocates (a block of p ranks holds about 1/p of it plus its
/// ghosts).
pub const INFO: particula_core::BackendInfo = particula_core::BackendInfo {
    name: NAME,
    summary: "3-D block (or slab) domain decomposition over MPI ranks (run under mpirun)",
    capabilities: <Distributed as Engine>::supported,
    memory: |plan| {
        let (order, grid) = <Distributed as Engine>::supported().settings(plan);
        particula_core::memory::host_bytes(plan.scene(), order, grid)
    },
    new: particula_core::BackendInfo::boxed::<MpiBackend>,
    describe: || format!("MPI rank {} of {}", rank(), size()),
};

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn layouts_parse_and_bad_ones_name_the_value() {
        assert_eq!("auto".parse::<Layout>(), Ok(Layout::Auto));
        assert_eq!("slabs".parse::<Layout>(), Ok(Layout::Slabs));
        assert_eq!("2x3x1".parse::<Layout>(), Ok(Layout::Blocks([2, 3, 1])));
        for bad in ["3x3", "2x0x2", "blocks", "2xx2"] {
            let e = bad.parse::<Layout>().unwrap_err();
            assert!(e.contains(&format!("`{bad}`")), "{e}");
        }
    }

    /// A grid reset to n particles after serving another set builds what a
    /// new grid for n builds: the same state order, permutation and
    /// candidate pairs (the MPI backend resets its grid when the ghosts
    /// change). Without the reset of `Sorted`'s permutation, or of the
    /// linked lists' heads, the builds differ.
    #[test]
    fn a_reset_grid_builds_what_a_new_one_builds() {
        use particula_core::cells::Grid;
        use particula_core::state::State;
        use particula_core::{scenes, GridStrategy};
        for strategy in [
            GridStrategy::SortedCells,
            GridStrategy::LinkedCells,
            GridStrategy::MultiCell,
        ] {
            let plan = |n| scenes::granular_box(n, strategy).validate().unwrap();
            let (big, small) = (plan(300), plan(40));
            let cell = 3.0f64;
            let mut fresh_state = State::<f64>::new(&big);
            let mut reset_state = State::<f64>::new(&big);
            // Crowded (spacing below a diameter), so that MultiCell's boxes
            // overlap too.
            for x in fresh_state.x.iter_mut().chain(reset_state.x.iter_mut()) {
                *x *= 0.5;
            }
            let mut other = State::<f64>::new(&small);
            let mut fresh = Grid::new(strategy, 300, cell);
            let mut reset = Grid::new(strategy, 40, cell);
            reset.build(&mut other);
            reset.build(&mut other);
            reset.reset(300);
            for _ in 0..2 {
                fresh.build(&mut fresh_state);
                reset.build(&mut reset_state);
                assert_eq!(fresh_state.x, reset_state.x, "{strategy:?}");
                assert_eq!(fresh.permutation(), reset.permutation(), "{strategy:?}");
                let pairs = |g: &Grid<f64>| {
                    let mut v = Vec::new();
                    g.for_each_pair(|i, j| v.push((i, j)));
                    for i in 0..300 {
                        g.for_each_candidate(i, |j| v.push((i, j)));
                    }
                    v
                };
                assert_eq!(pairs(&fresh), pairs(&reset), "{strategy:?}");
                assert!(!pairs(&fresh).is_empty(), "{strategy:?}");
            }
        }
    }

    #[test]
    fn thread_counts_parse_and_bad_ones_name_the_value() {
        assert_eq!(parse_threads("auto"), Ok(None));
        assert_eq!(parse_threads(" 3 "), Ok(Some(3)));
        for bad in ["0", "-1", "two", ""] {
            let e = parse_threads(bad).unwrap_err();
            assert!(e.contains(&format!("`{bad}`")), "{e}");
        }
    }
}
