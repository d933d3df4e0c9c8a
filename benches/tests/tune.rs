//! `tune` on a rope and a granular box (serial backend): the settings it
//! returns meet the target when run twice as long as the calibration, and
//! the most expensive of the cheaper settings it tried does not (a run
//! twice as long contains the calibration run: the same deterministic
//! steps, so its maxima can only be larger).

use particula_core::tune::{boxed, tune, Settings, Target, TuneError};
use particula_core::{scenes, Scene};
use particula_cpu::CpuBackend;

fn check(scene: &Scene, target: Target) -> Settings {
    let tuned = tune(scene, &target, boxed::<CpuBackend>).unwrap();
    assert!(target.met_by(&tuned.figures));
    let full = 2.0 * target.duration;
    let run = target
        .run(scene, &tuned.settings, full, &boxed::<CpuBackend>)
        .unwrap();
    assert!(
        target.met_by(&run),
        "{:?} in full: {:?}",
        tuned.settings,
        run.summary
    );
    // The nearest cheaper point of the sweep, run in full, misses.
    let (cheaper, _) = tuned
        .cheaper()
        .max_by(|a, b| a.1.cost.work_per_s().total_cmp(&b.1.cost.work_per_s()))
        .expect("cheaper settings were tried");
    let run = target
        .run(scene, cheaper, full, &boxed::<CpuBackend>)
        .unwrap();
    assert!(
        !target.met_by(&run),
        "cheaper {cheaper:?} meets the target: {:?}",
        run.summary
    );
    // Every cheaper trial missed the target in calibration.
    assert!(tuned.cheaper().all(|(_, r)| !target.met_by(r)));
    tuned.settings
}

#[test]
fn tune_rope_to_one_percent_strain() {
    // Damped (δ = 0.98 per step) so its worst moment, the first swing, is
    // inside the calibration: undamped, it whips harder on later swings.
    let mut rope = scenes::rope(20, 8);
    rope.forces.damping = 0.98;
    let s = check(
        &rope,
        Target {
            max_strain: 0.01,
            ..Target::default()
        },
    );
    assert!(s.substeps * s.iterations > 1, "{s:?}");
}

#[test]
fn tune_granular_box_to_five_percent_penetration() {
    // A deep pile of 500 spheres in close packing: holding it at rest.
    check(
        &particula_benches::trade::scenes::deep_pile(500),
        Target {
            max_penetration: 0.05,
            duration: 1.0,
            ..Target::default()
        },
    );
}

#[test]
fn unreachable_and_invalid_targets_are_errors() {
    let rope = scenes::rope(4, 8);
    let e = tune(
        &rope,
        &Target {
            max_strain: f64::NAN,
            ..Target::default()
        },
        boxed::<CpuBackend>,
    )
    .unwrap_err();
    assert!(e.to_string().contains("target.max_strain"), "{e}");
    // A strain of 0 is beyond any finite number of iterations in f32.
    let e = tune(
        &rope,
        &Target {
            max_strain: 0.0,
            duration: 0.1,
            ..Target::default()
        },
        boxed::<CpuBackend>,
    )
    .unwrap_err();
    assert!(
        matches!(e, TuneError::Unreachable { tried, .. } if tried > 0),
        "{e}"
    );
}

#[test]
fn parallel_tuning_gives_the_serial_answer_and_failing_trials_stop_early() {
    use particula_core::tune::{tune_with, Tuning};
    use std::sync::atomic::{AtomicUsize, Ordering};
    let mut rope = scenes::rope(20, 8);
    rope.forces.damping = 0.98;
    let target = Target {
        max_strain: 0.01,
        ..Target::default()
    };
    let one = tune(&rope, &target, boxed::<CpuBackend>).unwrap();
    let calls = AtomicUsize::new(0);
    let count = |_: usize, _: usize| {
        calls.fetch_add(1, Ordering::SeqCst);
    };
    let two = tune_with(
        &rope,
        &target,
        boxed::<CpuBackend>,
        &Tuning {
            threads: 2,
            progress: Some(&count),
        },
    )
    .unwrap();
    assert_eq!(one.settings, two.settings);
    assert_eq!(one.figures.cost.work(), two.figures.cost.work());
    assert_eq!(calls.load(Ordering::SeqCst), two.trials.len());
    // The chosen settings ran the whole window; trials that missed stopped
    // the step they exceeded the strain, short of it.
    let full = (target.duration / rope.solver.dt).ceil() as usize;
    assert_eq!(one.figures.summary.samples, full);
    let missed: Vec<_> = one
        .trials
        .iter()
        .filter(|t| !t.met)
        .filter_map(|t| t.outcome.as_ref().ok())
        .collect();
    assert!(!missed.is_empty());
    for r in &missed {
        assert!(r.summary.strain_max > target.max_strain, "{:?}", r.summary);
        assert!(r.summary.samples < full, "{:?}", r.summary);
    }
}
