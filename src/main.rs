//! `cargo run --release`: runs the demo scene (every stage: a cloth falling
//! on a pile of spheres in a box, around a ball and a capsule, a chain on an
//! anchor and a bead on a circle guide) and prints a summary.
//!
//! Usage: `particula [--steps N]` (default 300 steps at 60 Hz).

use particula::{measure, scenes, Backend, Stage};
use std::process::ExitCode;

fn main() -> ExitCode {
    let mut steps: u32 = 300;
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--steps" => match args.next().and_then(|v| v.parse().ok()) {
                Some(v) if v > 0 => steps = v,
                _ => {
                    eprintln!("error: --steps needs a positive integer");
                    return ExitCode::from(2);
                }
            },
            "-h" | "--help" => {
                println!("usage: particula [--steps N]   runs the demo scene and prints a summary");
                return ExitCode::SUCCESS;
            }
            other => {
                eprintln!("error: unknown argument `{other}` (try --help)");
                return ExitCode::from(2);
            }
        }
    }
    match run(steps) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}

fn run(steps: u32) -> Result<(), Box<dyn std::error::Error>> {
    let scene = scenes::demo();
    let plan = scene.validate()?;
    let mut sim = particula::cpu::CpuBackend::new(&plan)?;
    let s = plan.scene();
    println!("particula demo — backend {}", sim.name());
    println!(
        "  particles {}  bars {}  anchors {}  guides {}  colliders {}",
        plan.len(),
        s.bars.len(),
        s.anchors.len(),
        s.guides.len(),
        s.colliders.len()
    );
    println!(
        "  dt {:.4} s  substeps {}  iterations {}  order {:?}  grid {:?} (cell {:.3} m)",
        s.solver.dt,
        s.solver.substeps,
        s.solver.iterations,
        s.solver.order,
        s.collisions.strategy,
        plan.cell_size().unwrap_or(0.0)
    );
    sim.step(steps)?;
    let st = sim.stats().clone();
    let n = plan.len();
    let mut x = vec![glam::DVec3::ZERO; n];
    let mut d = vec![glam::DVec3::ZERO; n];
    sim.read_positions(&mut x)?;
    sim.read_displacements(&mut d)?;
    let m = measure(&plan, &x, &d)?;
    println!(
        "  steps {}  simulated {:.2} s  {:.3} ms/step",
        st.steps,
        sim.time(),
        st.time_per_step().as_secs_f64() * 1e3
    );
    let stages: Vec<String> = Stage::ALL
        .iter()
        .filter(|s| st.ran(**s))
        .map(|s| {
            format!(
                "{} {:.3}",
                s.name(),
                st.time(*s).as_secs_f64() * 1e3 / st.steps as f64
            )
        })
        .collect();
    println!("  ms/step by stage: {}", stages.join(", "));
    println!(
        "  pair tests/step {}  contacts/step {}  grid {} KiB",
        st.pair_tests / st.steps,
        st.contacts / st.steps,
        st.grid_bytes / 1024
    );
    println!(
        "  max strain {:.3} %  rms strain {:.3} %  max penetration {:.3} % of a radius  max collider violation {:.2e} m",
        m.bar_strain_max * 100.0,
        m.bar_strain_rms * 100.0,
        m.penetration_max * 100.0,
        m.collider_violation_max
    );
    println!(
        "  anchor error {:.2e} m  guide error {:.2e} m  max speed {:.3} m/s  finite {}",
        m.anchor_error_max, m.guide_error_max, m.max_speed, m.finite
    );
    if !m.finite {
        return Err("the simulation produced a NaN or infinity".into());
    }
    Ok(())
}
