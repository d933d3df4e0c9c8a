//! The suite must catch real bugs: two deliberately broken backends, each a
//! thin wrapper around the cpu reference that reproduces a bug a real
//! backend could have, and tests asserting that the suite FAILS on them.
//!
//! * `MassBlind` projects every pair "half to each" whatever the masses —
//!   the dissertation's equal-mass rule left in place of the mass-weighted
//!   one (docs/MODEL.md §3, (E10)), as a backend that keeps only a "pinned" flag instead of
//!   the inverse mass would. It runs the cpu backend on a copy of the scene
//!   whose free particles all have inverse mass 1.
//! * `SubstepsIgnored` integrates with h = dt and one relaxation pass per
//!   step whatever the scene's substep count — a kernel launched once per
//!   step instead of once per substep. It runs the cpu backend on a copy of
//!   the scene with `substeps = 1`.
//!
//! Both report the true plan from `plan()`; the harness measures against
//! the scenario's own scene in any case.

use glam::DVec3;
use particula_conformance::harness::{agreement, run_suite, ScenarioOutcome};
use particula_conformance::report::Report;
use particula_core::settings::Settings;
use particula_core::{Attribute, Backend, BackendError, Capabilities, Plan, Scene, StepStats};
use particula_cpu::CpuBackend;

/// A cpu backend run on a sabotaged copy of the scene.
struct Sabotaged<const BUG: u8> {
    settings: Settings,
    inner: CpuBackend,
}

const MASS_BLIND: u8 = 0;
const SUBSTEPS_IGNORED: u8 = 1;
/// Not a bug: a backend that supports nothing, to show that `Unsupported`
/// is reported as not run and never as a pass.
const REFUSES: u8 = 2;

type MassBlind = Sabotaged<MASS_BLIND>;
type SubstepsIgnored = Sabotaged<SUBSTEPS_IGNORED>;
type Refuses = Sabotaged<REFUSES>;

fn sabotage(bug: u8, scene: &Scene) -> Scene {
    let mut s = scene.clone();
    match bug {
        MASS_BLIND => {
            let w = &s.particles.inv_mass;
            s.particles.inv_mass = match w {
                Attribute::Uniform(v) => Attribute::Uniform(if *v > 0.0 { 1.0 } else { 0.0 }),
                Attribute::PerParticle(v) => Attribute::PerParticle(
                    v.iter().map(|w| if *w > 0.0 { 1.0 } else { 0.0 }).collect(),
                ),
            };
        }
        _ => s.solver.substeps = Some(1),
    }
    s
}

impl<const BUG: u8> Backend for Sabotaged<BUG> {
    fn new(plan: &Plan) -> Result<Self, BackendError> {
        if BUG == REFUSES {
            return Err(BackendError::Unsupported {
                backend: "refuses",
                option: "anything".into(),
            });
        }
        let broken = sabotage(BUG, plan.scene()).validate()?;
        Ok(Sabotaged {
            settings: plan.settings(),
            inner: CpuBackend::new(&broken)?,
        })
    }
    fn name(&self) -> &'static str {
        match BUG {
            MASS_BLIND => "mass-blind",
            _ => "substeps-ignored",
        }
    }
    fn capabilities(&self) -> Capabilities {
        self.inner.capabilities()
    }
    fn settings(&self) -> &Settings {
        &self.settings
    }
    fn step(&mut self, steps: u32) -> Result<(), BackendError> {
        self.inner.step(steps)
    }
    fn read_positions(&mut self, out: &mut [DVec3]) -> Result<(), BackendError> {
        self.inner.read_positions(out)
    }
    fn read_displacements(&mut self, out: &mut [DVec3]) -> Result<(), BackendError> {
        self.inner.read_displacements(out)
    }
    fn set_kinematic(&mut self, targets: &[(u32, DVec3)]) -> Result<(), BackendError> {
        self.inner.set_kinematic(targets)
    }
    fn read_stats(&mut self) -> Result<StepStats, BackendError> {
        self.inner.read_stats()
    }
    fn time(&self) -> f64 {
        self.inner.time()
    }
    fn write_state(&mut self, x: &[DVec3], d: &[DVec3]) -> Result<(), BackendError> {
        self.inner.write_state(x, d)
    }
    fn set_time(&mut self, time: f64) -> Result<(), BackendError> {
        self.inner.set_time(time)
    }
}

fn failed(report: &Report) -> Vec<&'static str> {
    report
        .rows
        .iter()
        .filter(|r| r.outcome.failed())
        .map(|r| r.scenario)
        .collect()
}

#[test]
fn suite_fails_on_a_mass_blind_backend() {
    let report = Report {
        rows: run_suite::<MassBlind>(),
    };
    println!("{}", report.text());
    let failed = failed(&report);
    assert!(
        !failed.is_empty(),
        "the suite passed a backend that ignores masses"
    );
    for must in ["unequal_masses", "head_on"] {
        assert!(
            failed.contains(&must),
            "{must} must catch a mass-blind backend; failed: {failed:?}"
        );
    }
    assert!(report
        .rows
        .iter()
        .all(|r| !matches!(r.outcome, ScenarioOutcome::NotRun(_))));
}

#[test]
fn suite_fails_on_a_backend_that_ignores_substeps() {
    let report = Report {
        rows: run_suite::<SubstepsIgnored>(),
    };
    println!("{}", report.text());
    let failed = failed(&report);
    for must in ["projectile", "pendulum", "bead_circle"] {
        assert!(
            failed.contains(&must),
            "{must} must catch ignored substeps; failed: {failed:?}"
        );
    }
    // The cross-backend agreement test catches it too.
    let s = particula_conformance::scenarios::by_name("projectile").unwrap();
    let r = agreement::<SubstepsIgnored>(s, None);
    println!("agreement on projectile: {}", r.outcome);
    assert!(r.outcome.failed());
}

#[test]
fn unsupported_is_not_run_and_never_a_pass() {
    let report = Report {
        rows: run_suite::<Refuses>(),
    };
    println!("{}", report.text());
    let t = report.tally();
    assert_eq!((t.pass, t.fail), (0, 0));
    assert_eq!(t.not_run, particula_conformance::scenarios::all().len());
    assert!(report
        .rows
        .iter()
        .all(|r| r.backend == "refuses" && r.metric.is_none()));
    assert!(!report.any_failed());
}
