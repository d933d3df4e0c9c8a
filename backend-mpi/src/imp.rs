//! The backend over rsmpi (built with `--cfg particula_mpi`).

use crate::comm::Comm;
pub use crate::domain::Dom;
use crate::domain::{Counters, Wire};
use crate::{Mpi, MpiStats, NAME};
use glam::DVec3;
use mpi::topology::Communicator;
use particula_core::host::{self, Field};
use particula_core::{BackendError, Plan, StepStats};

/// The MPI environment (finalised on drop).
pub struct Session(#[allow(dead_code)] mpi::environment::Universe);

pub fn init() -> Result<Mpi, BackendError> {
    match mpi::initialize() {
        Some(u) => Ok(Mpi {
            session: Session(u),
        }),
        None => Err(BackendError::Device {
            backend: NAME,
            message: "MPI is already initialised in this process (call particula_mpi::init once)"
                .into(),
        }),
    }
}

pub fn rank_size() -> (usize, usize) {
    if mpi::environment::is_initialized() && !mpi::environment::is_finalized() {
        let w = mpi::topology::SimpleCommunicator::world();
        (w.rank() as usize, w.size() as usize)
    } else {
        (0, 1)
    }
}

/// FNV-1a of the scene file: every rank must run the same plan.
fn fingerprint(plan: &Plan) -> Result<u64, BackendError> {
    let json = plan.scene().to_json()?;
    Ok(json.bytes().fold(0xcbf2_9ce4_8422_2325u64, |h, b| {
        (h ^ b as u64).wrapping_mul(0x0000_0100_0000_01b3)
    }))
}

/// The checks before a rank builds its domain: MPI is running and every
/// rank holds rank 0's plan (a collective call).
fn world_for(plan: &Plan) -> Result<Comm, BackendError> {
    if !mpi::environment::is_initialized() || mpi::environment::is_finalized() {
        return Err(BackendError::NoDevice {
            backend: NAME,
            message: "MPI is not initialised: call particula_mpi::init() first \
                      and start the program with mpirun"
                .into(),
        });
    }
    let mut comm = Comm::world();
    // Rank 0's plan is the run's: every rank checks it holds the same.
    let mine = fingerprint(plan)?;
    let mut root = mine.to_le_bytes().to_vec();
    comm.broadcast(&mut root);
    let mut bad = [(root != mine.to_le_bytes()) as i64];
    comm.sum(&mut bad);
    if bad[0] > 0 {
        return Err(BackendError::Device {
            backend: NAME,
            message: format!(
                "{} of {} ranks were given a different plan from rank 0's",
                bad[0], comm.size
            ),
        });
    }
    Ok(comm)
}

impl<R: Wire> host::HostState for Dom<R> {
    type Extra = MpiStats;

    fn new(plan: &Plan) -> Result<Self, BackendError> {
        let layout = crate::layout()?;
        let asked = crate::threads()?;
        let mut comm = world_for(plan)?;
        let threads = match asked {
            Some(t) => t,
            None => crate::threads::default_threads(comm.ranks_on_node()),
        };
        Dom::build(plan, comm, layout, threads).map_err(|m| BackendError::Unsupported {
            backend: NAME,
            option: m,
        })
    }

    fn substep(&mut self, stats: &mut StepStats) {
        Dom::substep(self, stats)
    }

    fn begin_step(&mut self) {
        self.counters = Counters::default();
        let c = &mut self.comm;
        (c.bytes, c.halo_bytes, c.messages, c.collectives) = (0, 0, 0, 0);
        c.wait = std::time::Duration::ZERO;
    }

    /// Sums the counts of every rank (a collective call), so that every
    /// rank returns the run's totals.
    fn end_step(&mut self, stats: &mut StepStats) {
        let c = &self.comm;
        let k = self.counters;
        let sums = [
            stats.pair_tests as i64,
            stats.contacts as i64,
            c.bytes as i64,
            c.halo_bytes as i64,
            c.messages as i64,
            k.migrated as i64,
            k.rebalances as i64,
            k.ghosts as i64,
            c.wait.as_nanos() as i64,
            self.block_bytes() as i64,
        ];
        // One reduction: the counts, then the block's bytes by part.
        let parts = self.block_parts();
        let mut sums: Vec<i64> = (sums.into_iter())
            .chain(parts.iter().map(|&b| b as i64))
            .collect();
        let (collectives, rank_messages) = (c.collectives, c.messages);
        self.comm.sum(&mut sums);
        stats.pair_tests = sums[0] as u64;
        stats.contacts = sums[1] as u64;
        let size = self.comm.size;
        self.mpi_stats = MpiStats {
            ranks: size,
            bytes: sums[2] as u64,
            halo_bytes: sums[3] as u64,
            messages: sums[4] as u64,
            rank_messages,
            neighbours: self.neighbours(),
            blocks: self.dims(),
            threads: self.threads(),
            collectives,
            migrated: sums[5] as u64,
            // every rank counts each rebalance
            rebalances: sums[6] as u64 / size as u64,
            ghosts: sums[7] as u64,
            max_owned: k.max_owned,
            min_owned: k.min_owned,
            comm_nanos: sums[8] as u64,
            block_bytes: sums[9] as u64,
            block_parts: std::array::from_fn(|k| sums[10 + k] as u64),
            scene_bytes: self.scene_bytes() as u64,
        };
    }

    fn grid_bytes(&self) -> usize {
        Dom::grid_bytes(self)
    }

    fn state_bytes(&self) -> usize {
        Dom::state_bytes(self)
    }

    /// Gathers every rank's particles into `out` on every rank (a
    /// collective call).
    fn read(&mut self, field: Field, out: &mut [DVec3]) {
        Dom::read(self, field == Field::Displacements, out)
    }

    fn set_kinematic(&mut self, targets: &[(u32, DVec3)]) {
        Dom::set_kinematic(self, targets)
    }

    fn write_state(&mut self, positions: &[DVec3], displacements: &[DVec3]) {
        Dom::write_state(self, positions, displacements)
    }

    fn extra(&self) -> &MpiStats {
        &self.mpi_stats
    }

    /// The owner's value, on every rank (a collective call).
    fn inv_mass(&mut self, i: u32) -> Option<f64> {
        Some(Dom::inv_mass(self, i))
    }

    /// Gathered in user order and added alike on every rank (a
    /// collective call).
    fn mass_sums(&mut self, h: f64, gravity: DVec3) -> Option<particula_core::MassSums> {
        Some(Dom::mass_sums(self, h, gravity))
    }
}
