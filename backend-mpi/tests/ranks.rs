//! The MPI backend against the serial backend, under
//! `mpirun --oversubscribe -np 1|2|3|4|8`, run by `cargo test` with a custom
//! harness (`libtest-mimic`): each `ranksN_LAYOUT::CASE` (LAYOUT `slabs`,
//! `auto` blocks, or `2x2x2` at 8 ranks) comes from one mpirun of this same
//! test binary per ranks and layout (`PARTICULA_MPI_CASE=cases`,
//! `PARTICULA_MPI_LAYOUT=LAYOUT`); every rank runs every case on
//! particula-mpi and rank 0 compares each result with particula-cpu bit for
//! bit (Jacobi: docs/MODEL.md §4.2 makes each particle's sum independent of
//! how the particles are split, so the tolerance is zero).
//!
//! `ranks1x2threads_auto::CASE` and `ranks2x2threads_auto::CASE` run with
//! `PARTICULA_MPI_THREADS=2` (threads inside a rank: integration, grid
//! build, contact gather and colliders in chunks on the rank's pool), the
//! same bits demanded, and check that two threads ran. (Integration
//! reading the inverse mass of the chunk-relative index fails `cloth`.)
//!
//! The friction cases (`box_sideways_friction`,
//! `box_friction_linked_mixed_f32`, `demo_friction`) demand the same bits
//! with friction (docs/MODEL.md §3.2): ghosts that did not carry their
//! displacements fail all three at 2 ranks. The restitution cases
//! (`box_restitution`, `box_restitution_friction_linked_mixed_f32`) demand
//! the same bits with restitution (docs/MODEL.md §3.3, the Jacobi order's
//! gather); their twins `ranks2_slabs::twin::CASE` run them with the
//! ghosts' predicted displacements zeroed
//! (`PARTICULA_MPI_DEGRADE_GHOST_PREDICTED`) and must fail. `cloth_sideways` swings a
//! cloth across the boundaries, its particles migrating with their bars
//! and anchors (the distributed plan): migrants that left their bars
//! behind fail it and the `demo_*` cases at 2 ranks.
//!
//! `messages_neighbours_only` runs a resting cube of particles at 8 ranks
//! (2 × 2 × 2 blocks) and 27 ranks (3 × 3 × 3): every rank's messages per
//! substep must be the same multiple of its face-neighbour count at both
//! sizes (neighbour exchanges only; an all-to-all would send P − 1 per
//! call), so the corner ranks send as many at 27 ranks as at 8. With
//! `PARTICULA_MPI_DEGRADE_ALL_TO_ALL=1` (migration always all-to-all) it
//! fails.
//!
//! `conformanceP::SCENARIO` (and `conformanceP::agreement::SCENARIO`), P =
//! 1 and 2, run the whole conformance suite (particula-conformance) on the
//! MPI backend at P ranks, in one mpirun per P: the scenario's checks, and
//! agreement with particula-cpu over the scenario's first steps demanded
//! bit for bit. Scenarios whose options the backend lacks (Gauss–Seidel,
//! the coloured order, `MultiCell`) are reported *ignored* with the reason.
//! (At 2 ranks the suite took 24 s on the shared 2-core machine at load
//! 14 — the substeps' persistent state made the reduced set this was
//! meant to be unnecessary; `TIME name seconds` lines on stderr give each
//! scenario's share, `PARTICULA_MPI_SCENARIOS=a,b` runs only those.)
//!
//! Built without `--cfg particula_mpi`, or without `mpirun` on the PATH,
//! the cases are reported *ignored* with the reason — and fail instead
//! where `particula_testkit::device_required()` holds (CI).

use glam::{DVec3, UVec3};
use libtest_mimic::{Arguments, Completion, Failed, Trial};
use particula_conformance::harness::{agreement, run_scenario, verdict, TestVerdict as Verdict};
use particula_core::{
    scenes, Attribute, Backend, BackendError, CellSize, Collider, GridStrategy, MassSums, Material,
    Order, Plan, Precision, Scene, SceneBuilder, Side,
};
use particula_cpu::CpuBackend;
use particula_mpi::MpiBackend;
use particula_testkit::{first_difference, missing_device};
use std::collections::HashMap;
use std::process::Command;
use std::sync::OnceLock;

/// Ranks the conformance suite runs on: the whole suite at each.
const CONFORMANCE_RANKS: [usize; 2] = [1, 2];

/// Every conformance scenario and its agreement on this rank; rank 0
/// prints one `VERDICT name KIND message` line per test.
fn conformance_worker() -> Result<String, String> {
    let _mpi = particula_mpi::init().map_err(|e| e.to_string())?;
    let mut lines = Vec::new();
    // Only these scenarios when PARTICULA_MPI_SCENARIOS (a comma-separated
    // list of names) is set: for timing one by hand.
    let only: Option<Vec<String>> = std::env::var("PARTICULA_MPI_SCENARIOS")
        .ok()
        .map(|v| v.split(',').map(str::to_string).collect());
    for s in particula_conformance::scenarios::all() {
        if only
            .as_ref()
            .is_some_and(|o| !o.iter().any(|n| n == s.name))
        {
            continue;
        }
        let t = std::time::Instant::now();
        let run = verdict(&run_scenario::<MpiBackend>(s), false);
        let agree = verdict(&agreement::<MpiBackend>(s, Some(0.0)), false);
        if particula_mpi::rank() == 0 {
            eprintln!("TIME {} {:.2}", s.name, t.elapsed().as_secs_f64());
        }
        for (name, v) in [
            (s.name.to_string(), run),
            (format!("agreement::{}", s.name), agree),
        ] {
            let (kind, msg) = match v {
                Verdict::Pass(m) => ("PASS", m),
                Verdict::NotRun(m) => ("NOTRUN", m),
                Verdict::Fail(m) => ("FAIL", m),
            };
            lines.push(format!(
                "VERDICT {name} {kind} {}",
                msg.replace('\n', " / ")
            ));
        }
    }
    Ok(if particula_mpi::rank() == 0 {
        format!("the conformance suite\n{}", lines.join("\n"))
    } else {
        String::new()
    })
}

/// Test name → (PASS | NOTRUN | FAIL, message), or why mpirun failed.
type Verdicts = Result<HashMap<String, (String, String)>, String>;

/// The suite's verdicts from one mpirun at `np` ranks, shared by its tests.
fn conformance_verdicts(np: usize) -> Verdicts {
    static V: OnceLock<std::sync::Mutex<HashMap<usize, Verdicts>>> = OnceLock::new();
    let runs = V.get_or_init(Default::default);
    let mut runs = runs.lock().unwrap_or_else(|e| e.into_inner());
    runs.entry(np)
        .or_insert_with(|| {
            let (ok, text) = mpirun(np, "conformance", "auto")?;
            let map = parse_verdicts(&text);
            if !ok || map.is_empty() {
                return Err(format!("mpirun -np {np} failed:\n{text}"));
            }
            Ok(map)
        })
        .clone()
}

fn conformance_trial(np: usize, name: &str) -> Result<Completion, Failed> {
    if let Some(c) = not_here() {
        return c;
    }
    let map = conformance_verdicts(np)?;
    match map.get(name) {
        Some((k, _)) if k == "PASS" => Ok(Completion::Completed),
        Some((k, m)) if k == "NOTRUN" => Ok(Completion::ignored_with(m.clone())),
        Some((_, m)) => Err(m.clone().into()),
        None => Err(format!("no verdict for {name}").into()),
    }
}

/// A case: its scene, steps, and what the decomposition must have done at
/// more than one rank (particles migrated, boundaries rebalanced).
struct Case {
    name: &'static str,
    scene: fn() -> Scene,
    steps: u32,
    migrates: bool,
    rebalances: bool,
}

/// Two radii and three inverse masses, per particle.
fn mixed(mut s: Scene) -> Scene {
    let n = s.particles.positions.len();
    s.particles.radius = Attribute::PerParticle((0..n).map(|i| [0.5, 0.4][i % 2]).collect());
    s.particles.inv_mass = Attribute::PerParticle((0..n).map(|i| [1.0, 2.0, 0.5][i % 3]).collect());
    s
}

fn jacobi(mut s: Scene) -> Scene {
    s.solver.order = Order::Jacobi;
    s
}

fn cases() -> Vec<Case> {
    vec![
        Case {
            name: "box_sorted",
            scene: || scenes::granular_box(400, GridStrategy::SortedCells),
            steps: 40,
            migrates: false,
            rebalances: false,
        },
        Case {
            name: "box_sorted_averaging",
            scene: || {
                let mut s = scenes::granular_box(400, GridStrategy::SortedCells);
                s.solver.averaging = !s.solver.averaging;
                s
            },
            steps: 40,
            migrates: false,
            rebalances: false,
        },
        Case {
            name: "box_linked",
            scene: || scenes::granular_box(400, GridStrategy::LinkedCells),
            steps: 40,
            migrates: false,
            rebalances: false,
        },
        Case {
            name: "box_f32",
            scene: || {
                let mut s = scenes::granular_box(400, GridStrategy::SortedCells);
                s.solver.precision = Precision::F32;
                s
            },
            steps: 40,
            migrates: false,
            rebalances: false,
        },
        // Gravity across both horizontal axes: the pile slides across the
        // block boundaries (migration) and into a corner (rebalancing).
        Case {
            name: "box_sideways",
            scene: || {
                let mut s = scenes::granular_box(400, GridStrategy::SortedCells);
                s.forces.gravity = DVec3::new(-9.81, 0.0, -9.81);
                s
            },
            steps: 90,
            migrates: true,
            rebalances: true,
        },
        // The sliding pile with a radius and an inverse mass per particle
        // (two sizes, three masses): the attributes travel with the
        // migrants and ghosts (a rank holds only its own particles' and
        // ghosts'), so a migrant or ghost that arrived with another
        // particle's attributes changes the bits.
        Case {
            name: "box_sideways_mixed",
            scene: || {
                let mut s = scenes::granular_box(400, GridStrategy::SortedCells);
                s.forces.gravity = DVec3::new(-9.81, 0.0, -9.81);
                mixed(s)
            },
            steps: 90,
            migrates: true,
            rebalances: true,
        },
        // Bars (cloth, chain), anchors, a guide, colliders and contacts,
        // with bars and contacts across slab boundaries.
        Case {
            name: "demo_linked",
            scene: || jacobi(scenes::demo()),
            steps: 30,
            migrates: false,
            rebalances: false,
        },
        Case {
            name: "demo_sorted_averaging",
            scene: || {
                let mut s = jacobi(scenes::demo());
                s.collisions.strategy = GridStrategy::SortedCells;
                s.solver.averaging = true;
                s
            },
            steps: 30,
            migrates: false,
            rebalances: false,
        },
        // Two overlapping blocks 5 000 m apart in one box: the serial grid's cell box
        // is far above 4 cells per particle, so it hashes the cells and its
        // cell order is by bucket, while a rank's own grid may be dense.
        Case {
            name: "sparse_hashed",
            scene: || {
                let mut b = SceneBuilder::new();
                // In shuffled user order, so the serial state's order inside
                // a cell soon differs from the user's.
                let mut rng = particula_core::rng::SplitMix64::new(7);
                let mut ps: Vec<DVec3> = Vec::new();
                for x in [0.0, 5000.0] {
                    for k in 0..512u32 {
                        let c = UVec3::new(k % 8, (k / 8) % 8, k / 64).as_dvec3();
                        ps.push(DVec3::new(x, 2.0, 0.0) + c * 0.42);
                    }
                }
                b.collider(Collider::Box {
                    min: DVec3::new(-1.0, 0.0, -1.0),
                    max: DVec3::new(5005.0, 20.0, 4.0),
                    side: Side::Inside,
                });
                for i in (1..ps.len()).rev() {
                    ps.swap(i, (rng.next_f64() * (i + 1) as f64) as usize);
                }
                for p in ps {
                    b.particle(p, 0.25, 1.0);
                }
                b.collisions(GridStrategy::SortedCells);
                b.gravity(DVec3::new(0.0, -9.81, 3.0));
                let s = b.solver();
                s.order = Order::Jacobi;
                s.averaging = true;
                s.iterations = Some(4);
                let mut scene = b.build();
                // Cells of 3 diameters hold a dozen particles each, so the
                // order inside a cell decides the gathers' sums.
                scene.collisions.cell_size = CellSize::Fixed(1.5);
                scene
            },
            steps: 60,
            migrates: false,
            rebalances: false,
        },
        Case {
            name: "cloth",
            scene: || scenes::cloth(12),
            steps: 30,
            migrates: false,
            rebalances: false,
        },
        // Friction (docs/MODEL.md §3.2): the gather reads the partners'
        // displacements, so a ghost must carry its own (a ghost whose
        // displacement is zero, or stale by one stage, changes the bits of
        // every particle in contact across a boundary); the box collider's
        // friction reads the own particle's. Averaging on, sorted cells
        // (with friction the candidate list's gather, not the lanes). At
        // μ_s = 0.6 the pile holds against the sideways pull, so nothing
        // migrates here; the next case's does.
        Case {
            name: "box_sideways_friction",
            scene: || {
                let mut s = scenes::granular_box(400, GridStrategy::SortedCells);
                s.forces.gravity = DVec3::new(-9.81, 0.0, -9.81);
                s.material = Material {
                    static_friction: 0.6,
                    kinetic_friction: 0.4,
                    restitution: 0.0,
                };
                s.solver.averaging = true;
                s
            },
            steps: 90,
            migrates: false,
            rebalances: false,
        },
        // Friction with linked cells, no averaging, per-particle radii and
        // masses (the friction split by inverse mass reads the ghosts'
        // attributes), f32.
        Case {
            name: "box_friction_linked_mixed_f32",
            scene: || {
                let mut s = scenes::granular_box(400, GridStrategy::LinkedCells);
                s.forces.gravity = DVec3::new(-4.0, 0.0, -9.81);
                s.material = Material::default().with_friction(0.5);
                s.solver.precision = Precision::F32;
                mixed(s)
            },
            steps: 60,
            migrates: true,
            rebalances: false,
        },
        // The cloth swung sideways across the block boundaries: its
        // particles migrate with their bars and anchors (the distributed
        // plan), and bars whose ends are on two ranks are held by both.
        Case {
            name: "cloth_sideways",
            scene: || {
                let mut s = scenes::cloth(12);
                s.forces.gravity = DVec3::new(-9.81, -9.81, -9.81);
                s
            },
            steps: 60,
            migrates: true,
            rebalances: false,
        },
        // Friction on the cloth and chain of the demo (bars, anchors, a
        // guide and colliders besides the contacts).
        Case {
            name: "demo_friction",
            scene: || {
                let mut s = jacobi(scenes::demo());
                s.material = Material::default().with_friction(0.5);
                s
            },
            steps: 30,
            migrates: false,
            rebalances: false,
        },
        // Restitution (docs/MODEL.md §3.3): the contacts' changes gathered
        // per particle from the displacements before the stage, so a ghost
        // supplies its relaxed and its predicted displacement (those of
        // its record); the box's colliders bounce the own particles. The
        // grains fall onto the pile and each other at up to ~2 m/s, far
        // above the threshold 2·|g|·h (0.33 m/s at 60 Hz), so contacts
        // across the boundaries bounce.
        Case {
            name: "box_restitution",
            scene: || {
                let mut s = jacobi(scenes::granular_box(400, GridStrategy::SortedCells));
                s.material = Material {
                    restitution: 0.6,
                    ..Material::default()
                };
                s.solver.averaging = true;
                s
            },
            steps: 60,
            migrates: false,
            rebalances: false,
        },
        // Restitution with friction, linked cells, per-particle radii and
        // masses (the split by inverse mass reads the ghosts'), f32, pulled
        // sideways so that particles migrate.
        Case {
            name: "box_restitution_friction_linked_mixed_f32",
            scene: || {
                let mut s = jacobi(scenes::granular_box(400, GridStrategy::LinkedCells));
                s.forces.gravity = DVec3::new(-4.0, 0.0, -9.81);
                s.material = Material {
                    restitution: 0.5,
                    ..Material::default().with_friction(0.3)
                };
                s.solver.precision = Precision::F32;
                mixed(s)
            },
            steps: 60,
            migrates: true,
            rebalances: false,
        },
    ]
}

/// The cases the degraded twin ([`particula_mpi::DEGRADE_GHOST_PREDICTED`]:
/// ghosts without predicted displacements) must fail at 2 ranks.
const RESTITUTION_CASES: [&str; 2] = [
    "box_restitution",
    "box_restitution_friction_linked_mixed_f32",
];

fn plan(c: &Case) -> Plan {
    (c.scene)().validate().expect("case scenes validate")
}

fn read(b: &mut dyn Backend, n: usize) -> (Vec<DVec3>, Vec<DVec3>) {
    let (mut x, mut d) = (vec![DVec3::ZERO; n], vec![DVec3::ZERO; n]);
    b.read_positions(&mut x).expect("read");
    b.read_displacements(&mut d).expect("read");
    (x, d)
}

/// One rank of a case under mpirun (MPI initialised); returns rank 0's
/// verdict.
fn run_case(case: &Case) -> Result<String, String> {
    let rank = particula_mpi::rank();
    let plan = plan(case);
    let n = plan.len();
    let mut sim = MpiBackend::new(&plan).map_err(|e| e.to_string())?;
    // Two calls, with a write-back of the state in between (must change
    // nothing), so state survives between calls.
    sim.step(case.steps / 2).map_err(|e| e.to_string())?;
    let (x, d) = read(&mut sim, n);
    sim.write_state(&x, &d).map_err(|e| e.to_string())?;
    let mut migrated = sim.backend_stats().migrated;
    let mut rebalances = sim.backend_stats().rebalances;
    sim.step(case.steps - case.steps / 2)
        .map_err(|e| e.to_string())?;
    migrated += sim.backend_stats().migrated;
    rebalances += sim.backend_stats().rebalances;
    let (x, d) = read(&mut sim, n);
    let ms = sim.backend_stats().clone();
    // The distributed plan: the backend keeps no plan, so its energy and
    // momentum are a gather in user order (collective), and the argument
    // checks' errors come from its settings and the particles' owners
    // (collective too): a free particle's target, one out of range, a NaN.
    let sums = sim.mass_sums().map_err(|e| e.to_string())?;
    let w = |i: &u32| plan.scene().particles.inv_mass.get(*i as usize);
    let free = (0..n as u32).find(|i| w(i) > 0.0);
    let pinned = (0..n as u32).find(|i| w(i) == 0.0);
    let bad_calls: Vec<Vec<(u32, DVec3)>> = [
        free.map(|i| vec![(i, DVec3::ONE)]),
        Some(vec![(n as u32, DVec3::ONE)]),
        pinned.map(|i| vec![(i, DVec3::NAN)]),
    ]
    .into_iter()
    .flatten()
    .collect();
    let mpi_errors: Vec<String> = (bad_calls.iter())
        .map(|t| {
            sim.set_kinematic(t)
                .map_or_else(|e| e.to_string(), |_| "ok".into())
        })
        .collect();
    if rank != 0 {
        return Ok(String::new());
    }
    let mut cpu = CpuBackend::new(&plan).map_err(|e| e.to_string())?;
    cpu.step(case.steps / 2).map_err(|e| e.to_string())?;
    cpu.step(case.steps - case.steps / 2)
        .map_err(|e| e.to_string())?;
    let (cx, cd) = read(&mut cpu, n);
    let mut errors: Vec<String> = [
        first_difference("positions (mpi against cpu)", &x, &cx),
        first_difference("displacements (mpi against cpu)", &d, &cd),
    ]
    .into_iter()
    .flatten()
    .collect();
    // The serial sums of the serial state with the scene's masses (the
    // cases' masses 1, 2, 0.5 and the scenes' are exact in f32, so the
    // state's masses are the scene's): the same bits.
    let serial = MassSums::of(&cpu.settings().resolve(&plan).expect("same plan"), &cx, &cd)
        .map_err(|e| e.to_string())?;
    if sums != serial || sums != cpu.mass_sums().map_err(|e| e.to_string())? {
        errors.push(format!("mass sums {sums:?}, serial {serial:?}"));
    }
    for (t, got) in bad_calls.iter().zip(&mpi_errors) {
        let want = cpu
            .set_kinematic(t)
            .map_or_else(|e| e.to_string(), |_| "ok".into());
        if *got != want || want == "ok" {
            errors.push(format!("set_kinematic({t:?}): mpi `{got}`, cpu `{want}`"));
        }
    }
    // The run must have been non-trivial: particles moved.
    if x == plan.scene().particles.positions {
        errors.push("nothing moved".into());
    }
    // The threads asked for ran (the hybrid cases).
    let asked = std::env::var(particula_mpi::THREADS_VAR).ok();
    if let Some(t) = asked.and_then(|t| t.parse::<usize>().ok()) {
        if ms.threads != t {
            errors.push(format!("{} threads ran, {t} asked for", ms.threads));
        }
    }
    if ms.ranks > 1 {
        if case.migrates && migrated == 0 {
            errors.push("no particle migrated".into());
        }
        // At 8 ranks the per-axis quantiles of a pile in a corner need not
        // lower the largest block (tensor-product boundaries), and a
        // rebalance that does not is refused.
        if case.rebalances && rebalances == 0 && ms.ranks <= 4 {
            errors.push("the blocks were never rebalanced".into());
        }
        if ms.halo_bytes == 0 || ms.messages == 0 {
            errors.push("no halo exchanged".into());
        }
    }
    let summary = format!(
        "{} ranks × {} threads, {n} particles, {} steps: migrated {migrated}, rebalances {rebalances}, \
         halo {} B and {} messages in the last call",
        ms.ranks, ms.threads, case.steps, ms.halo_bytes, ms.messages
    );
    if errors.is_empty() {
        Ok(summary)
    } else {
        Err(format!("{summary}\n{}", errors.join("\n")))
    }
}

/// Every case on this rank, one `VERDICT name PASS|FAIL message` line
/// each from rank 0.
fn cases_worker() -> Result<String, String> {
    let _mpi = particula_mpi::init().map_err(|e| e.to_string())?;
    let mut lines = Vec::new();
    for c in cases() {
        let (kind, msg) = match run_case(&c) {
            Ok(m) => ("PASS", m),
            Err(m) => ("FAIL", m),
        };
        lines.push(format!(
            "VERDICT {} {kind} {}",
            c.name,
            msg.replace('\n', " / ")
        ));
    }
    Ok(if particula_mpi::rank() == 0 {
        format!("the cases\n{}", lines.join("\n"))
    } else {
        String::new()
    })
}

/// A cube of 12 × 12 × 12 particles at rest, one per cell, no gravity:
/// the blocks stay balanced (no rebalancing, no migrant), so every message
/// is a neighbour exchange.
fn resting_cube() -> Plan {
    let mut b = SceneBuilder::new();
    for k in 0..12u32.pow(3) {
        let c = UVec3::new(k % 12, (k / 12) % 12, k / 144).as_dvec3();
        b.particle(c + DVec3::splat(0.5), 0.5, 1.0);
    }
    b.collisions(GridStrategy::SortedCells);
    b.gravity(DVec3::ZERO);
    let s = b.solver();
    s.order = Order::Jacobi;
    s.averaging = true;
    s.iterations = Some(2);
    let mut scene = b.build();
    scene.collisions.cell_size = CellSize::Fixed(1.0);
    scene.validate().expect("the cube validates")
}

/// Every rank prints `MSG rank neighbours messages substeps` for two steps
/// of the resting cube.
fn messages_worker() -> Result<String, String> {
    let _mpi = particula_mpi::init().map_err(|e| e.to_string())?;
    let plan = resting_cube();
    let mut sim = MpiBackend::new(&plan).map_err(|e| e.to_string())?;
    sim.step(1).map_err(|e| e.to_string())?;
    sim.step(2).map_err(|e| e.to_string())?;
    let m = sim.backend_stats();
    if m.rebalances > 0 || m.migrated > 0 {
        return Err(format!("the resting cube rebalanced or migrated: {m:?}"));
    }
    println!(
        "MSG {} {} {} {} {:?}",
        particula_mpi::rank(),
        m.neighbours,
        m.rank_messages,
        2 * plan.substeps(),
        m.blocks
    );
    Ok(if particula_mpi::rank() == 0 {
        "messages".into()
    } else {
        String::new()
    })
}

/// (rank, neighbours, messages per substep) of every rank of one run.
fn message_counts(np: usize, layout: &str) -> Result<Vec<(usize, u64, u64)>, String> {
    let (ok, text) = mpirun(np, "messages", layout)?;
    if !ok {
        return Err(format!("mpirun -np {np}:\n{text}"));
    }
    let mut v: Vec<(usize, u64, u64)> = text
        .lines()
        .filter_map(|l| l.strip_prefix("MSG "))
        .filter_map(|l| {
            let f: Vec<u64> = l
                .split(' ')
                .take(4)
                .filter_map(|x| x.parse().ok())
                .collect();
            (f.len() == 4 && f[3] > 0 && f[2] % f[3] == 0)
                .then(|| (f[0] as usize, f[1], f[2] / f[3]))
        })
        .collect();
    v.sort_unstable();
    if v.len() != np {
        return Err(format!(
            "expected {np} MSG lines (whole messages per substep):\n{text}"
        ));
    }
    Ok(v)
}

fn messages_trial() -> Result<Completion, Failed> {
    if let Some(c) = not_here() {
        return c;
    }
    let at8 = message_counts(8, "2x2x2")?;
    let at27 = message_counts(27, "3x3x3")?;
    // Messages per substep per neighbour: one constant for every rank of
    // both runs (migration, ghosts and each refresh: one message per face
    // neighbour).
    let per = |&(_, nb, m): &(usize, u64, u64)| (nb > 0 && m % nb == 0).then(|| m / nb);
    let k = per(&at8[0]).ok_or_else(|| format!("rank 0 at 8: {:?}", at8[0]))?;
    let mut errors = Vec::new();
    for (np, v) in [(8, &at8), (27, &at27)] {
        for r in v.iter() {
            if per(r) != Some(k) {
                errors.push(format!(
                    "{np} ranks, rank {}: {} neighbours, {} messages per substep (expected {} × {k})",
                    r.0, r.1, r.2, r.1
                ));
            }
        }
    }
    // A corner block has 3 neighbours at both sizes: the same count.
    if at8[0].2 != at27[0].2 || at8[0].1 != 3 || at27[0].1 != 3 {
        errors.push(format!(
            "corner rank: {:?} at 8, {:?} at 27",
            at8[0], at27[0]
        ));
    }
    if at27[13].1 != 6 {
        errors.push(format!(
            "the centre block at 27 has {} neighbours",
            at27[13].1
        ));
    }
    if errors.is_empty() {
        Ok(Completion::Completed)
    } else {
        Err(errors.join("\n").into())
    }
}

/// Why MPI cases cannot run here, if they cannot.
fn missing_mpi() -> Option<String> {
    if !particula_mpi::BUILT_WITH_MPI {
        return MpiBackend::new(&plan(&cases()[0]))
            .err()
            .map(|e| e.to_string());
    }
    match Command::new("mpirun").arg("--version").output() {
        Ok(o) if o.status.success() => None,
        _ => Some("`mpirun` is not on the PATH (apt-get install openmpi-bin)".into()),
    }
}

/// `Some` verdict when MPI cannot run here: ignored, or failed where MPI
/// is required (CI).
fn not_here() -> Option<Result<Completion, Failed>> {
    missing_mpi().map(|why| match missing_device(why) {
        Ok(why) => Ok(Completion::ignored_with(why)),
        Err(failure) => Err(failure.into()),
    })
}

/// Runs this binary's `case` under `mpirun -np np` with the MPI layout
/// `layout`: (success, output).
fn mpirun(np: usize, case: &str, layout: &str) -> Result<(bool, String), String> {
    mpirun_threads(np, 1, case, layout)
}

/// [`mpirun`] with `threads` threads per rank ([`particula_mpi::THREADS_VAR`]).
fn mpirun_threads(
    np: usize,
    threads: usize,
    case: &str,
    layout: &str,
) -> Result<(bool, String), String> {
    mpirun_env(np, threads, case, layout, &[])
}

/// [`mpirun_threads`] with the variables `vars` set on every rank.
fn mpirun_env(
    np: usize,
    threads: usize,
    case: &str,
    layout: &str,
    vars: &[(&str, &str)],
) -> Result<(bool, String), String> {
    let exe = std::env::current_exe().map_err(|e| e.to_string())?;
    let mut cmd = Command::new("mpirun");
    for (k, v) in vars {
        cmd.args(["-x", k]).env(k, v);
    }
    let out = cmd
        // --timeout: a hung job fails the test instead of hanging cargo.
        .args([
            "--oversubscribe",
            "--timeout",
            "600",
            "-x",
            particula_mpi::LAYOUT_VAR,
            "-x",
            particula_mpi::THREADS_VAR,
            "-np",
            &np.to_string(),
        ])
        .arg(exe)
        .env("PARTICULA_MPI_CASE", case)
        .env(particula_mpi::LAYOUT_VAR, layout)
        .env(particula_mpi::THREADS_VAR, threads.to_string())
        // Containers and CI run as root; OpenMPI refuses without these.
        .env("OMPI_ALLOW_RUN_AS_ROOT", "1")
        .env("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1")
        .output()
        .map_err(|e| format!("cannot start mpirun: {e}"))?;
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    Ok((out.status.success(), text))
}

/// The verdicts of every case from one mpirun per (ranks, threads per
/// rank, layout).
fn case_verdicts(np: usize, threads: usize, layout: &'static str) -> Verdicts {
    type Runs = HashMap<(usize, usize, &'static str), Verdicts>;
    static V: OnceLock<std::sync::Mutex<Runs>> = OnceLock::new();
    let runs = V.get_or_init(Default::default);
    let mut runs = runs.lock().unwrap_or_else(|e| e.into_inner());
    runs.entry((np, threads, layout))
        .or_insert_with(|| {
            let (ok, text) = mpirun_threads(np, threads, "cases", layout)?;
            let map = parse_verdicts(&text);
            if map.is_empty() {
                return Err(format!(
                    "mpirun -np {np} ({layout}) failed (ok {ok}):\n{text}"
                ));
            }
            Ok(map)
        })
        .clone()
}

/// `VERDICT name KIND message` lines.
fn parse_verdicts(text: &str) -> HashMap<String, (String, String)> {
    text.lines()
        .filter_map(|l| l.strip_prefix("VERDICT "))
        .filter_map(|l| {
            let mut it = l.splitn(3, ' ');
            Some((
                it.next()?.to_string(),
                (it.next()?.to_string(), it.next().unwrap_or("").to_string()),
            ))
        })
        .collect()
}

/// The degraded twin: at 2 ranks in slabs with the ghosts' predicted
/// displacements zeroed ([`particula_mpi::DEGRADE_GHOST_PREDICTED`]),
/// each restitution case must fail (bits differ from particula-cpu).
fn twin_trial(name: &str) -> Result<Completion, Failed> {
    if let Some(c) = not_here() {
        return c;
    }
    static V: OnceLock<Verdicts> = OnceLock::new();
    let map = V
        .get_or_init(|| {
            let vars = [(particula_mpi::DEGRADE_GHOST_PREDICTED, "1")];
            let (ok, text) = mpirun_env(2, 1, "cases", "slabs", &vars)?;
            let map = parse_verdicts(&text);
            if map.is_empty() {
                return Err(format!("mpirun -np 2 (twin) failed (ok {ok}):\n{text}"));
            }
            Ok(map)
        })
        .clone()?;
    match map.get(name) {
        Some((k, m)) if k == "FAIL" && m.contains("differ") => Ok(Completion::Completed),
        Some((k, m)) => Err(format!(
            "ghosts without predicted displacements: {k} (must fail with differing bits): {m}"
        )
        .into()),
        None => Err(format!("no verdict for {name}").into()),
    }
}

fn case_trial(
    np: usize,
    threads: usize,
    layout: &'static str,
    name: &str,
) -> Result<Completion, Failed> {
    if let Some(c) = not_here() {
        return c;
    }
    let map = case_verdicts(np, threads, layout)?;
    match map.get(name) {
        Some((k, _)) if k == "PASS" => Ok(Completion::Completed),
        Some((_, m)) => Err(format!("{np} ranks × {threads} threads, {layout}: {m}").into()),
        None => Err(format!("no verdict for {name}").into()),
    }
}

fn main() {
    if let Ok(case) = std::env::var("PARTICULA_MPI_CASE") {
        // A panicking rank must end the job (mpirun then stops the others)
        // rather than wait in MPI_Finalize for ranks that wait for it.
        let report = std::panic::take_hook();
        std::panic::set_hook(Box::new(move |info| {
            report(info);
            std::process::abort();
        }));
        let r = match case.as_str() {
            "conformance" => conformance_worker(),
            "messages" => messages_worker(),
            _ => cases_worker(),
        };
        let code = match r {
            Ok(s) if s.is_empty() => 0,
            Ok(s) => {
                println!("PASS {s}");
                0
            }
            Err(e) => {
                println!("FAIL {e}");
                1
            }
        };
        std::process::exit(code);
    }
    let args = Arguments::from_args();
    let mut trials = Vec::new();
    // Slabs (1 × 1 × P along the longest axis), the blocks chosen from the
    // extent, and 2 × 2 × 2 (edges and corners in all three axes); one
    // thread per rank at 2–8 ranks, and 2 threads at 1 rank and at 2 ranks
    // in blocks (the hybrid runs: threads inside a rank, same bits; in
    // place of the 1-thread runs of those two, to keep the test's time).
    let runs: [(usize, usize, &'static str); 10] = [
        (1, 2, "auto"),
        (2, 1, "slabs"),
        (2, 2, "auto"),
        (3, 1, "slabs"),
        (3, 1, "auto"),
        (4, 1, "slabs"),
        (4, 1, "auto"),
        (8, 1, "slabs"),
        (8, 1, "auto"),
        (8, 1, "2x2x2"),
    ];
    for (np, threads, layout) in runs {
        let prefix = match threads {
            1 => format!("ranks{np}_{layout}"),
            t => format!("ranks{np}x{t}threads_{layout}"),
        };
        for c in cases() {
            let name = c.name;
            trials.push(Trial::ignorable_test(
                format!("{prefix}::{name}"),
                move || case_trial(np, threads, layout, name),
            ));
        }
    }
    for name in RESTITUTION_CASES {
        trials.push(Trial::ignorable_test(
            format!("ranks2_slabs::twin::{name}"),
            move || twin_trial(name),
        ));
    }
    trials.push(Trial::ignorable_test(
        "messages_neighbours_only",
        messages_trial,
    ));
    for np in CONFORMANCE_RANKS {
        for s in particula_conformance::scenarios::all() {
            for name in [s.name.to_string(), format!("agreement::{}", s.name)] {
                trials.push(Trial::ignorable_test(
                    format!("conformance{np}::{name}"),
                    move || conformance_trial(np, &name),
                ));
            }
        }
    }
    // No MPI needed: options the backend lacks are refused before MPI is
    // touched, naming the option.
    trials.push(Trial::test("unsupported_options_are_refused", || {
        let mut refused = Vec::new();
        let box_ = || scenes::granular_box(50, GridStrategy::SortedCells);
        let mut gs = box_();
        gs.solver.order = Order::GaussSeidel;
        let mut col = jacobi(scenes::cloth(4));
        col.solver.order = Order::Coloured;
        let multi = scenes::granular_box(50, GridStrategy::MultiCell);
        for (s, option) in [(gs, "order"), (col, "order"), (multi, "strategy multi")] {
            match MpiBackend::new(&s.validate().map_err(|e| e.to_string())?) {
                Err(BackendError::Unsupported { option: o, .. }) if o.contains(option) => {
                    refused.push(o)
                }
                other => return Err(format!("expected Unsupported {option}, got {other:?}").into()),
            }
        }
        assert_eq!(refused.len(), 3);
        Ok(())
    }));
    libtest_mimic::run(&args, trials).exit();
}
