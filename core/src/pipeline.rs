//! The pipeline, defined once (docs/MODEL.md §2–§6): the step and substep
//! drivers every CPU-side backend runs (serial, rayon, MPI), and the order
//! of the stages.
//!
//! A step of `dt` is `substeps` substeps of h = dt / substeps. A substep
//! is [`Stage::Integrate`] and [`Stage::Grid`] once, then `iterations`
//! sweeps over the relaxation stages in this order: [`Stage::Bars`],
//! [`Stage::Anchors`], [`Stage::Guides`], [`Stage::Contacts`],
//! [`Stage::Colliders`] — each only if the plan has it
//! ([`crate::Plan::stages`]). A backend supplies the work of one stage;
//! these drivers time it and count it in [`StepStats`], so every backend
//! reports stages the same way. The GPU backend encodes the same order
//! into its command buffers (particula-gpu).
//!
//! To add a stage: a [`Stage`] variant (and [`Stage::COUNT`]), its place in
//! [`RELAXATION`] or before it, the rule that puts it in a plan
//! (`validate.rs`), and its work in every backend.

use crate::{Stage, Stages, StepStats};

/// The relaxation stages, in the order one iteration runs them.
pub const RELAXATION: [Stage; 5] = [
    Stage::Bars,
    Stage::Anchors,
    Stage::Guides,
    Stage::Contacts,
    Stage::Colliders,
];

/// Runs `steps` steps of the plan's `substeps` substeps each, calling
/// `substep` for every one, and returns the statistics of the call (steps,
/// substeps, total time, plus whatever `substep` recorded). The CPU
/// backends' `Backend::step` is this loop.
pub fn run_steps(substeps: u32, steps: u32, mut substep: impl FnMut(&mut StepStats)) -> StepStats {
    let start = std::time::Instant::now();
    let mut stats = StepStats::default();
    for _ in 0..steps {
        for _ in 0..substeps {
            substep(&mut stats);
        }
    }
    stats.steps = steps as u64;
    stats.substeps = steps as u64 * substeps as u64;
    stats.total_time = start.elapsed();
    stats
}

/// One substep of the pipeline (docs/MODEL.md §8) in order: integrate and grid
/// once, then `iterations` sweeps over the relaxation stages (bars,
/// anchors, guides, contacts, colliders), each only if the plan has it.
/// `run(stage, stats)` does the work of one stage; this loop times it and
/// counts it in `stats`, so every CPU backend reports stages the same way.
/// After the sweeps, [`Stage::Restitution`] once, if the plan has it
/// (docs/MODEL.md §3.3).
pub fn run_substep(
    stages: Stages,
    iterations: u32,
    stats: &mut StepStats,
    mut run: impl FnMut(Stage, &mut StepStats),
) {
    let mut timed = |stage: Stage, stats: &mut StepStats| {
        let t = std::time::Instant::now();
        run(stage, stats);
        stats.stage_runs[stage.index()] += 1;
        stats.stage_time[stage.index()] += t.elapsed();
    };
    for stage in [Stage::Integrate, Stage::Grid] {
        if stages.has(stage) {
            timed(stage, stats);
        }
    }
    if !stages.relaxes() {
        return;
    }
    for _ in 0..iterations {
        for stage in RELAXATION {
            if stages.has(stage) {
                timed(stage, stats);
            }
        }
    }
    if stages.has(Stage::Restitution) {
        timed(Stage::Restitution, stats);
    }
}
