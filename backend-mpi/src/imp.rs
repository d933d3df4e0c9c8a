//! The backend over rsmpi (built with `--cfg particula_mpi`).

use crate::comm::Comm;
use crate::domain::{Counters, Dom};
use crate::{Mpi, MpiStats, NAME};
use glam::DVec3;
use mpi::topology::Communicator;
use particula_core::pipeline::run_steps;
use particula_core::{BackendError, Plan, Precision, StepStats};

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

enum Doms {
    F32(Dom<f32>),
    F64(Dom<f64>),
}

macro_rules! with_dom {
    ($d:expr, $s:ident => $body:expr) => {
        match $d {
            Doms::F32($s) => $body,
            Doms::F64($s) => $body,
        }
    };
}

pub struct Inner {
    plan: Plan,
    dom: Doms,
    stats: StepStats,
    mpi_stats: MpiStats,
    time: f64,
}

/// FNV-1a of the scene file: every rank must run the same plan.
fn fingerprint(plan: &Plan) -> Result<u64, BackendError> {
    let json = plan.scene().to_json()?;
    Ok(json.bytes().fold(0xcbf2_9ce4_8422_2325u64, |h, b| {
        (h ^ b as u64).wrapping_mul(0x0000_0100_0000_01b3)
    }))
}

pub fn new(plan: &Plan) -> Result<Inner, BackendError> {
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
    let dom = match plan.scene().solver.precision {
        Precision::F32 => Doms::F32(Dom::new(plan, comm)),
        Precision::F64 => Doms::F64(Dom::new(plan, comm)),
    };
    Ok(Inner {
        plan: plan.clone(),
        dom,
        stats: StepStats::default(),
        mpi_stats: MpiStats::default(),
        time: 0.0,
    })
}

pub fn plan(i: &Inner) -> &Plan {
    &i.plan
}

pub fn step(i: &mut Inner, steps: u32) -> Result<(), BackendError> {
    let plan = &i.plan;
    let (stats, mpi_stats) = with_dom!(&mut i.dom, d => {
        d.counters = Counters::default();
        let c = &mut d.comm;
        (c.bytes, c.halo_bytes, c.messages, c.collectives) = (0, 0, 0, 0);
        c.wait = std::time::Duration::ZERO;
        let mut stats = run_steps(plan, steps, |st| d.substep(st));
        let c = &d.comm;
        let k = d.counters;
        let mut sums = [
            stats.pair_tests as i64,
            stats.contacts as i64,
            c.bytes as i64,
            c.halo_bytes as i64,
            c.messages as i64,
            k.migrated as i64,
            k.rebalances as i64,
            k.ghosts as i64,
            c.wait.as_nanos() as i64,
        ];
        let collectives = c.collectives;
        d.comm.sum(&mut sums);
        stats.pair_tests = sums[0] as u64;
        stats.contacts = sums[1] as u64;
        let size = d.comm.size;
        (stats, MpiStats {
            ranks: size,
            bytes: sums[2] as u64,
            halo_bytes: sums[3] as u64,
            messages: sums[4] as u64,
            collectives,
            migrated: sums[5] as u64,
            // every rank counts each rebalance
            rebalances: sums[6] as u64 / size as u64,
            ghosts: sums[7] as u64,
            max_owned: k.max_owned,
            min_owned: k.min_owned,
            comm_nanos: sums[8] as u64,
        })
    });
    i.stats = stats;
    i.mpi_stats = mpi_stats;
    i.time += i.plan.scene().solver.dt * steps as f64;
    Ok(())
}

pub fn read(i: &mut Inner, displacements: bool, out: &mut [DVec3]) -> Result<(), BackendError> {
    with_dom!(&mut i.dom, d => d.read(displacements, out));
    Ok(())
}

pub fn set_kinematic(i: &mut Inner, targets: &[(u32, DVec3)]) {
    with_dom!(&mut i.dom, d => d.set_kinematic(targets));
}

pub fn write_state(i: &mut Inner, x: &[DVec3], d: &[DVec3]) -> Result<(), BackendError> {
    with_dom!(&mut i.dom, s => s.write_state(x, d));
    Ok(())
}

pub fn stats(i: &Inner) -> &StepStats {
    &i.stats
}

pub fn mpi_stats(i: &Inner) -> &MpiStats {
    &i.mpi_stats
}

pub fn time(i: &Inner) -> f64 {
    i.time
}

pub fn set_time(i: &mut Inner, time: f64) {
    i.time = time;
}
