//! A granular box on the MPI backend, timed: the scaling measurements of
//! SCALING.md.
//!
//! ```text
//! RUSTFLAGS="--cfg particula_mpi" cargo build --release -p particula-benches --features mpi --example mpi_box
//! mpirun --oversubscribe -np 2 target/release/examples/mpi_box 100000 10
//! target/release/examples/mpi_box 100000 10 --cpu     # particula-cpu, same scene
//! mpirun -np 1 target/release/examples/mpi_box 100000 4 --against-cpu 3
//! ```
//!
//! Arguments: particles (total), timed steps, optional `--per-rank` (the
//! count is per rank: weak scaling), `--cpu` (the serial backend, no
//! MPI), `--cloth` (instead of the box, a cloth of about that many
//! particles, √N × √N, with its bars: what a rank holds of the scene's
//! constraints) or `--against-cpu ROUNDS` (one rank only: particula-cpu and the MPI
//! backend on the same scene in one process, timed in alternating rounds,
//! each round's s/step and the ratio mpi / cpu printed, then the ratio of
//! the two sums). Two untimed steps come first. Rank 0 prints one table
//! row, then one line with the bytes of the user's plan ([`plan_bytes`]:
//! what every rank held while the backend kept the plan; this program
//! drops its copy once the backend is created, so no rank holds it while
//! stepping) and of what the backend keeps of it (its settings). The
//! layout comes from `PARTICULA_MPI_LAYOUT` (`auto`, `slabs`, `2x2x2`, …;
//! pass it to every rank with `mpirun -x PARTICULA_MPI_LAYOUT`), the
//! threads per rank from `PARTICULA_MPI_THREADS` (a count, or `auto`).

use particula::mpi as particula_mpi;
use particula_core::{scenes, Backend, GridStrategy, Plan};
use std::time::Instant;

fn usage() -> ! {
    eprintln!(
        "usage: mpi_box PARTICLES STEPS [--per-rank | --cpu | --cloth | --against-cpu ROUNDS]"
    );
    std::process::exit(2)
}

fn timed<B: Backend>(sim: &mut B, steps: u32) -> f64 {
    sim.step(2).expect("warm-up steps");
    let t = Instant::now();
    sim.step(steps).expect("steps");
    t.elapsed().as_secs_f64() / steps as f64
}

fn plan(n: u32) -> Plan {
    scenes::granular_box(n, GridStrategy::SortedCells)
        .validate()
        .expect("the granular box validates")
}

/// A cloth of about `n` particles (⌈√n⌉ per side) with its bars.
fn cloth(n: u32) -> Plan {
    let side = (n as f64).sqrt().ceil() as u32;
    scenes::cloth(side.max(2))
        .validate()
        .expect("the cloth validates")
}

/// Bytes of the per-item arrays of the user's scene (positions,
/// velocities, per-particle radii and inverse masses, bars with their rest
/// lengths, anchors and their distances, guides): what every rank held
/// while `Host` kept the plan (it keeps only its settings now).
fn plan_bytes(p: &Plan) -> usize {
    use particula_core::Attribute;
    let s = p.scene();
    let per = |a: &Attribute<f64>| match a {
        Attribute::PerParticle(v) => v.len() * 8,
        Attribute::Uniform(_) => 8,
    };
    s.particles.positions.len() * 24
        + s.particles.velocities.len() * 24
        + per(&s.particles.radius)
        + per(&s.particles.inv_mass)
        + std::mem::size_of_val(&s.bars[..])
        + p.bar_rest().len() * 8
        + std::mem::size_of_val(&s.anchors[..])
        + p.anchor_distance().len() * 8
        + std::mem::size_of_val(&s.guides[..])
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let (Some(n), Some(steps)) = (
        args.first().and_then(|a| a.parse::<u32>().ok()),
        args.get(1).and_then(|a| a.parse::<u32>().ok()),
    ) else {
        usage()
    };
    let flag = args.get(2).map(String::as_str);
    let header = || {
        println!(
            "| backend | ranks | threads | blocks | N | s/step | particle-steps/s | halo B/step | \
             messages/rank/substep | bytes/rank/substep | ghosts/substep | comm share | imbalance | \
             block B/rank | scene B/rank |"
        )
    };
    if flag == Some("--cpu") {
        let p = plan(n);
        let mut sim = particula_cpu::CpuBackend::new(&p).expect("cpu backend");
        let s = timed(&mut sim, steps);
        header();
        println!(
            "| cpu | 1 | 1 | – | {n} | {s:.4} | {:.3e} | – | – | – | – | – | – | – | – |",
            n as f64 / s
        );
        return;
    }
    let _mpi = match particula_mpi::init() {
        Ok(m) => m,
        Err(e) => {
            eprintln!("{e}");
            std::process::exit(2)
        }
    };
    let ranks = particula_mpi::size();
    if flag == Some("--against-cpu") {
        let rounds = args
            .get(3)
            .and_then(|a| a.parse::<u32>().ok())
            .unwrap_or_else(|| usage());
        against_cpu(n, steps, rounds);
        return;
    }
    let total = if flag == Some("--per-rank") {
        n * ranks as u32
    } else {
        n
    };
    let p = if flag == Some("--cloth") {
        cloth(total)
    } else {
        plan(total)
    };
    let n = p.len();
    let mut sim = particula_mpi::MpiBackend::new(&p).expect("mpi backend");
    let (user_plan, bars) = (plan_bytes(&p), p.scene().bars.len());
    // The program's own copy of the plan is dropped: from here on a rank
    // holds its block and the backend's settings only.
    drop(p);
    let s = timed(&mut sim, steps);
    let m = sim.backend_stats();
    let substeps = (steps * sim.settings().substeps()) as f64;
    // Communication time summed over ranks, over the ranks' wall time.
    let comm = m.comm_nanos as f64 * 1e-9 / (s * steps as f64 * ranks as f64);
    if particula_mpi::rank() == 0 {
        header();
        println!(
            "| mpi | {ranks} | {} | {}×{}×{} | {n} | {s:.4} | {:.3e} | {:.0} | {:.2} | {:.0} | {:.0} | {:.0} % | {:.3} | {:.0} | {} |",
            m.threads,
            m.blocks[0],
            m.blocks[1],
            m.blocks[2],
            n as f64 / s,
            m.halo_bytes as f64 / steps as f64,
            m.messages as f64 / substeps / ranks as f64,
            m.bytes as f64 / substeps / ranks as f64,
            m.ghosts as f64 / substeps,
            100.0 * comm,
            m.imbalance(n),
            m.block_bytes as f64 / ranks as f64,
            m.scene_bytes,
        );
        println!(
            "plan: {user_plan} B of per-item arrays in the program's plan ({bars} bars), \
             dropped after set-up; the backend keeps {} B of it (settings)",
            sim.settings().bytes()
        );
        let parts: Vec<String> = (particula_mpi::BLOCK_PARTS.iter())
            .zip(m.block_parts)
            .map(|(name, b)| format!("{name} {:.0}", b as f64 / ranks as f64))
            .collect();
        println!("block B/rank by part: {}", parts.join(", "));
    }
    // `sim` is dropped before `_mpi` (reverse declaration order): MPI is
    // finalised last.
}

/// particula-cpu and one MPI rank on the same scene in one process,
/// alternating rounds of `steps` timed steps (each sim warmed up by its
/// first round's two untimed steps), so that both see the same machine
/// load; prints a row per round and the ratio of the summed times.
fn against_cpu(n: u32, steps: u32, rounds: u32) {
    if particula_mpi::size() != 1 {
        eprintln!("--against-cpu runs on one rank (mpirun -np 1)");
        std::process::exit(2)
    }
    let p = plan(n);
    let mut cpu = particula_cpu::CpuBackend::new(&p).expect("cpu backend");
    let mut mpi = particula_mpi::MpiBackend::new(&p).expect("mpi backend");
    cpu.step(2).expect("warm-up steps");
    mpi.step(2).expect("warm-up steps");
    let time = |sim: &mut dyn Backend| {
        let t = Instant::now();
        sim.step(steps).expect("steps");
        t.elapsed().as_secs_f64() / steps as f64
    };
    println!("| N | round | cpu s/step | mpi 1 rank s/step | mpi / cpu |");
    println!("|---|---|---|---|---|");
    let (mut sc, mut sm) = (0.0, 0.0);
    for r in 0..rounds {
        // Alternate which runs first, so neither always follows the other.
        let (c, m) = if r % 2 == 0 {
            let c = time(&mut cpu);
            (c, time(&mut mpi))
        } else {
            let m = time(&mut mpi);
            (time(&mut cpu), m)
        };
        sc += c;
        sm += m;
        println!("| {n} | {} | {c:.4} | {m:.4} | {:.3} |", r + 1, m / c);
    }
    println!(
        "| {n} | all | {:.4} | {:.4} | **{:.3}** |",
        sc / rounds as f64,
        sm / rounds as f64,
        sm / sc
    );
    // The two runs must agree (same bits: the agreement tests' claim).
    let mut a = vec![Default::default(); p.len()];
    let mut b = a.clone();
    cpu.read_positions(&mut a).expect("read");
    mpi.read_positions(&mut b).expect("read");
    if a != b {
        eprintln!(
            "cpu and mpi positions differ after {} steps",
            2 + steps * rounds
        );
        std::process::exit(1)
    }
}
