//! The defaults a user never chose (grid strategy, order, substeps and
//! iterations: chosen by the library and printed) and the honesty of the
//! summary (maxima over the run, energy drift independent of the origin).

use particula::glam::{DVec3, UVec3};
use particula::metrics::{run_measured, RunOptions};
use particula::{
    scenes, Backend, Collider, GridStrategy, Order, Plan, Precision, Scene, SceneBuilder, Side,
    Stability,
};
use std::path::{Path, PathBuf};
use std::process::Command;

fn dir(name: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join("defaults")
        .join(name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// `particula ARGS --json`, parsed.
fn cli_json(args: &[&str]) -> serde_json::Value {
    let o = Command::new(env!("CARGO_BIN_EXE_particula"))
        .args(args)
        .arg("--json")
        .output()
        .expect("the binary runs");
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(
        o.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    serde_json::from_str(out.trim()).unwrap_or_else(|e| panic!("{args:?}: {e}: {out}"))
}

fn cpu(plan: &Plan) -> Box<dyn Backend> {
    particula::backend("cpu", plan).unwrap()
}

/// `steps` steps of `plan` on backend `name`, sampled every `every`, not
/// expected to rest: the summary.
fn summary(plan: &Plan, name: &str, steps: u32, every: u32) -> particula::Summary {
    let mut sim = particula::backend(name, plan).unwrap();
    let o = RunOptions {
        steps,
        sample_every: every,
        at_rest: false,
        keep: false,
    };
    run_measured(sim.as_mut(), plan, &o, None).unwrap().summary
}

#[test]
fn the_demo_runs_on_the_grid_and_order_documented_for_each_backend() {
    // docs/MODEL.md §4.7 and advice::auto_grid: sorted cells on the CPU
    // backends; Gauss–Seidel on the serial one, coloured on rayon.
    let scene = scenes::demo();
    assert_eq!(scene.collisions.strategy, GridStrategy::Auto);
    assert_eq!(scene.solver.order, Order::Auto);
    let plan = scene.validate().unwrap();
    for (name, order) in [("cpu", Order::GaussSeidel), ("rayon", Order::Coloured)] {
        let sim = particula::backend(name, &plan).unwrap();
        assert_eq!(sim.settings().grid(), GridStrategy::SortedCells, "{name}");
        assert_eq!(sim.settings().order(), order, "{name}");
        // The user's scene keeps Auto; only the backend's plan is resolved.
        let ran = sim.settings().resolve(&plan).unwrap();
        assert_eq!(ran.scene().collisions.strategy, GridStrategy::Auto);
    }
    // The program's default run says the same in its JSON.
    let v = cli_json(&["run", "demo", "--steps", "1"]);
    assert_eq!(v["grid"], "auto");
    assert_eq!(v["grid_run"], "sorted");
    assert_eq!(v["order"], "auto");
    assert_eq!(v["backend"], particula::default_backend());
}

#[test]
fn every_builtin_starts_without_a_warning() {
    // A user who runs a built-in without choosing anything must not meet a
    // start the library itself calls suspicious (a particle inside a
    // collider, overlapping pairs): `run <builtin> --strict` would fail.
    for (name, _) in scenes::BUILTINS {
        let plan = scenes::builtin(name).unwrap().validate().unwrap();
        let (warnings, total) = particula::warnings::start_warnings(&plan, 3).unwrap();
        assert_eq!(total, 0, "{name}: {warnings:?}");
    }
}

#[test]
fn a_grid_a_backend_lacks_is_refused_and_auto_is_resolved_to_one_it_has() {
    // The MPI-like capability set (sorted and linked only): Auto resolves
    // to what the backend measured best among those it runs.
    let plan = scenes::granular_box(64, GridStrategy::Auto)
        .validate()
        .unwrap();
    let caps = particula::Capabilities {
        strategies: vec![GridStrategy::LinkedCells],
        ..particula::Capabilities::everything("test", false)
    };
    assert_eq!(
        caps.resolve(&plan).unwrap().grid(),
        GridStrategy::LinkedCells
    );
    let multi = scenes::granular_box(64, GridStrategy::MultiCell)
        .validate()
        .unwrap();
    let err = caps.resolve(&multi).unwrap_err().to_string();
    assert!(err.contains("multi") && err.contains("auto"), "{err}");
}

/// `layers` × `side`² spheres of radius 0.5 stacked straight up (1.05
/// diameters apart vertically, touching the box walls within 1 mm
/// sideways), no `solver` settings: substeps and iterations unset.
fn column(side: u32, layers: u32) -> Scene {
    let mut b = SceneBuilder::new();
    b.block(
        DVec3::new(0.5 + 1e-3, 0.5 + 1e-3, 0.5 + 1e-3),
        UVec3::new(side, layers, side),
        1.0 + 1e-3,
        0.5,
        1.0,
    );
    let w = side as f64 * (1.0 + 1e-3) + 1e-3;
    b.collider(Collider::Box {
        min: DVec3::ZERO,
        max: DVec3::new(w, 3.0 * layers as f64, w),
        side: Side::Inside,
    });
    b.collisions(GridStrategy::Auto);
    let s = b.build();
    assert_eq!((s.solver.substeps, s.solver.iterations), (None, None));
    s
}

fn settle(plan: &Plan, name: &str) -> particula::Summary {
    let mut sim = particula::backend(name, plan).unwrap();
    let o = RunOptions {
        steps: 60,
        sample_every: 5,
        at_rest: true,
        keep: false,
    };
    run_measured(sim.as_mut(), plan, &o, None).unwrap().summary
}

/// (E18a) of docs/MODEL.md §4.6 for a column of `layers` spheres of
/// radius 0.5 under 9.81 m/s²: L²·g·h²/k ≤ c·r.
fn meets_stack_rule(plan: &Plan, layers: u32, c: f64) -> bool {
    let h = plan.h();
    (layers as f64).powi(2) * 9.81 * h * h / plan.iterations() as f64 <= c * 0.5 * (1.0 + 1e-12)
}

#[test]
fn a_deep_column_with_default_settings_stays_at_rest() {
    // 3 × 3 × 50 spheres: 50 layers along gravity, no solver settings. The
    // counts come from (E18a), chosen per order: Gauss–Seidel on cpu, again
    // for coloured on rayon. At rest means the tracker's boiling limit,
    // 0.1·√(2 g r) RMS at the end (metrics::Tracker), and no blow-up; the
    // penetration a resting column keeps is bounded by what one substep's
    // fall g·h² adds down L layers over k iterations, L²·g·h²/k ≤ c·r
    // (≤ 10 % of r for Gauss–Seidel): 5 % is inside it.
    let scene = column(3, 50);
    let plan = scene.validate().unwrap();
    let c = plan.chosen();
    assert!(c.substeps.is_some() && c.iterations.is_some());
    assert!(meets_stack_rule(
        &plan,
        50,
        particula::advice::STACK_C_GAUSS_SEIDEL
    ));
    for name in ["cpu", "rayon"] {
        let sim = particula::backend(name, &plan).unwrap();
        let ran = sim.settings().resolve(&plan).unwrap();
        let (s, k) = (ran.substeps(), ran.iterations());
        if name == "rayon" {
            assert!(meets_stack_rule(
                &ran,
                50,
                particula::advice::STACK_C_JACOBI
            ));
            assert!(ran
                .chosen()
                .iterations
                .as_ref()
                .unwrap()
                .why
                .contains("coloured"));
        }
        let r = settle(&ran, name);
        assert_eq!(r.stability, Stability::Stable, "{name} {s}×{k}: {r:?}");
        assert!(r.penetration_max < 0.05, "{name} {s}×{k}: {r:?}");
    }
    // The old default, 1 substep × 8 iterations, on the same column: the
    // rule bites (this is what a scene without a solver section ran).
    let mut old = scene.clone();
    old.solver.substeps = Some(1);
    old.solver.iterations = Some(8);
    for name in ["cpu", "rayon"] {
        let r = settle(&old.validate().unwrap(), name);
        assert_ne!(
            r.stability,
            Stability::Stable,
            "1 × 8 held the column on {name}: {r:?}"
        );
    }
}

#[test]
fn counts_the_scene_sets_are_kept_and_a_shallow_scene_gets_the_base_counts() {
    let mut scene = column(3, 50);
    scene.solver.substeps = Some(3);
    let plan = scene.validate().unwrap();
    assert_eq!(plan.substeps(), 3);
    assert!(plan.chosen().substeps.is_none());
    // Iterations chosen around the given substeps: the fewest that meet
    // (E18a) with s = 3.
    let k = plan.iterations();
    let c = particula::advice::STACK_C_GAUSS_SEIDEL;
    assert!(meets_stack_rule(&plan, 50, c), "{k}");
    let h = plan.h();
    assert!(2500.0 * 9.81 * h * h / (k - 1) as f64 > c * 0.5, "{k}");
    // Two layers: the base 1 × 8.
    let plan = column(3, 2).validate().unwrap();
    assert_eq!((plan.substeps(), plan.iterations()), (1, 8));
    assert_eq!(plan.chosen().iterations.as_ref().unwrap().why, "base");
}

/// Three free particles, 1 m apart, thrown upward and sideways, nothing
/// but gravity, f64; `lift` added to every height.
fn free_fall(lift: f64) -> Plan {
    let mut b = SceneBuilder::new();
    for (i, v) in [(0.0, 3.0, 0.0), (1.0, 0.0, 2.0), (-2.0, 5.0, 1.0)]
        .into_iter()
        .enumerate()
    {
        let p = b.particle(DVec3::new(i as f64, lift, 0.0), 0.1, 1.0 + i as f64);
        b.velocity(p, DVec3::from(v));
    }
    let s = b.solver();
    s.precision = Precision::F64;
    s.substeps = Some(1);
    b.build().validate().unwrap()
}

#[test]
fn energy_drift_of_exact_free_fall_is_zero_and_does_not_depend_on_the_origin() {
    // (E9b) of docs/MODEL.md §2.3: the energy at the half substep is
    // constant for free fall. 300 steps in f64: positions up to ~500 m
    // carry ~1e-13 m of rounding each, g·x ~5e3 J/kg, so rounding alone
    // leaves ~1e-11 J/kg; 1e-8 J/kg is that with a margin.
    let run = |plan: &Plan| {
        let mut sim = cpu(plan);
        let o = RunOptions {
            steps: 300,
            sample_every: 10,
            at_rest: false,
            keep: false,
        };
        let r = run_measured(sim.as_mut(), plan, &o, None).unwrap();
        let mut x = vec![DVec3::ZERO; plan.len()];
        let mut d = x.clone();
        sim.read_positions(&mut x).unwrap();
        sim.read_displacements(&mut d).unwrap();
        (r.summary, x, d)
    };
    let low = free_fall(0.0);
    let (a, x, d) = run(&low);
    assert!(a.energy_drift.abs() < 1e-8, "{a:?}");
    assert!(a.energy_drift_relative.abs() < 1e-10, "{a:?}");
    // Degraded: the potential at the end of the move, −g·x instead of
    // −g·(x − d/2), drifts by ½ g·d per kg: ~4 J/kg after 5 s. The bound
    // above tells the two apart.
    let g = low.scene().forces.gravity;
    let p = &low.scene().particles;
    let mass: f64 = (0..3).map(|i| 1.0 / p.inv_mass.get(i)).sum();
    let lag: f64 = (0..3)
        .map(|i| 0.5 * g.dot(d[i]) / p.inv_mass.get(i))
        .sum::<f64>()
        / mass;
    assert!(lag.abs() > 1.0, "{lag}");
    assert!(x.iter().all(|x| x.is_finite()));
    // The same scene 1000 m higher: the same figures (to rounding at 1 km).
    let (b, _, _) = run(&free_fall(1000.0));
    assert!(b.energy_drift.abs() < 1e-8, "{b:?}");
    assert!((a.energy_drift_relative - b.energy_drift_relative).abs() < 1e-10);
}

#[test]
fn energy_drift_of_a_shifted_dissipative_scene_is_the_same_figure() {
    // A pile that loses energy: the drift is a difference of energies, the
    // shift adds −M·g·c to both ends. f64, so the two runs differ only by
    // the rounding of positions near 0 and near 1000 m (the solver origin
    // moves to the scene, docs/MODEL.md §7.1).
    let shifted = |lift: f64| {
        let mut s = column(2, 4);
        s.solver.precision = Precision::F64;
        for x in &mut s.particles.positions {
            x.y += lift;
        }
        for c in &mut s.colliders {
            if let Collider::Box { min, max, .. } = c {
                min.y += lift;
                max.y += lift;
            }
        }
        let plan = s.validate().unwrap();
        let mut sim = cpu(&plan);
        let o = RunOptions {
            steps: 60,
            sample_every: 6,
            at_rest: true,
            keep: false,
        };
        run_measured(sim.as_mut(), &plan, &o, None).unwrap().summary
    };
    let (a, b) = (shifted(0.0), shifted(1000.0));
    assert!(a.energy_drift < -0.01, "a settling pile dissipates: {a:?}");
    assert!(
        (a.energy_drift - b.energy_drift).abs() < 1e-6 * a.energy_drift.abs(),
        "{a:?} {b:?}"
    );
    assert!((a.energy_drift_relative - b.energy_drift_relative).abs() < 1e-6);
}

/// Three spheres of radius 0.5 on the x axis, the outer two thrown at the
/// middle one at `v` m/s, no gravity, Jacobi with averaging, one
/// iteration, damping 0.5 per step.
fn head_on(v: f64, gap: f64) -> Scene {
    let mut b = SceneBuilder::new();
    b.gravity(DVec3::ZERO);
    let a = b.particle(DVec3::new(-(1.0 + gap), 0.0, 0.0), 0.5, 1.0);
    b.particle(DVec3::ZERO, 0.5, 1.0);
    let c = b.particle(DVec3::new(1.0 + gap, 0.0, 0.0), 0.5, 1.0);
    b.velocity(a, DVec3::new(v, 0.0, 0.0));
    b.velocity(c, DVec3::new(-v, 0.0, 0.0));
    b.collisions(GridStrategy::Auto);
    b.damping(0.5);
    let s = b.solver();
    s.order = Order::Jacobi;
    s.averaging = true;
    s.substeps = Some(1);
    s.iterations = Some(1);
    s.precision = Precision::F64;
    b.build()
}

#[test]
fn the_summary_reports_the_maxima_over_the_run_not_the_final_state() {
    // At the first step the outer spheres move δ·v·h = 0.25 m (damping δ =
    // 0.5 acts on the first move too, docs/MODEL.md §2), overlapping the
    // middle one by o = 0.25 − gap = 0.2 m. One averaged Jacobi pass
    // (docs/MODEL.md §4.3): the middle sphere's two corrections cancel,
    // each outer one moves o/2 · ω/max(c_a, c_b) = o/4, leaving 3o/4 =
    // 0.15 m, 30 % of r, after the first step: the maximum over the run is
    // at least that. Damped, the spheres then come to rest and are pushed
    // apart: the final state is calm.
    let scene = head_on(30.0, 0.05);
    let d = dir("head_on");
    let file = d.join("head_on.json");
    std::fs::write(&file, scene.to_json().unwrap()).unwrap();
    let f = file.to_str().unwrap();
    let v = cli_json(&["run", f, "--steps", "100", "--backend", "cpu"]);
    let max = v["penetration_max"].as_f64().unwrap();
    let fin = v["penetration_final"].as_f64().unwrap();
    assert!(max >= 0.3 * (1.0 - 1e-9), "{v}");
    assert!(fin < 0.01 * max, "{v}");
    // The library's watch (what the program samples with) over every
    // step: its maximum is at least the program's, which samples a subset
    // of the same states, and the final figures are equal.
    let plan = scene.validate().unwrap();
    let mut sim = cpu(&plan);
    let mut w = particula::Watch::start(&mut *sim, &plan).unwrap();
    for step in 1..=100 {
        sim.step(1).unwrap();
        w.observe(&mut *sim, step).unwrap();
    }
    let s = w.summary();
    assert!(s.penetration_max >= max, "{} < {max}", s.penetration_max);
    assert_eq!(s.penetration_final, fin);
    assert_eq!(v["energy_drift"].as_f64().unwrap(), s.energy_drift);
}

/// A vertical chain of `links` bars 0.1 m long hanging from its pinned top
/// particle (radius 0.02, no collisions), no solver settings.
fn hanging_chain(links: u32) -> Scene {
    let mut b = SceneBuilder::new();
    b.rope(
        DVec3::ZERO,
        DVec3::new(0.0, -0.1 * links as f64, 0.0),
        links,
        0.02,
        1.0,
        true,
    );
    b.build()
}

#[test]
fn the_hanging_load_counts_what_hangs_from_the_most_loaded_bar() {
    // A chain pinned at its top: its top bar carries every free particle.
    for links in [1, 7, 20] {
        let (load, l) = particula::advice::hanging_load(&hanging_chain(links));
        assert_eq!(load, links, "{links}");
        assert!((l - 0.1).abs() < 1e-12, "{l}");
    }
    // Pinned at both ends: each half hangs from its own end (20 links: the
    // 19 free particles split 10 / 9 by the breadth-first search).
    let mut s = hanging_chain(20);
    s.particles.inv_mass = particula::Attribute::PerParticle(
        (0..=20)
            .map(|i| if i == 0 || i == 20 { 0.0 } else { 1.0 })
            .collect(),
    );
    assert_eq!(particula::advice::hanging_load(&s).0, 10);
    // Nothing held: nothing hangs; no gravity: no load.
    let mut s = hanging_chain(20);
    s.particles.inv_mass = particula::Attribute::Uniform(1.0);
    assert_eq!(particula::advice::hanging_load(&s), (0, 0.0));
    let mut s = hanging_chain(20);
    s.forces.gravity = DVec3::ZERO;
    assert_eq!(particula::advice::hanging_load(&s), (0, 0.0));
}

#[test]
fn a_hanging_chain_with_default_settings_keeps_the_strain_the_rule_allows() {
    // (E18b) of docs/MODEL.md §4.6: the counts keep α·W·g·h²/(k·ℓ) ≤ 1 %,
    // α the largest measured constant of the order (a bound on what chains
    // and corner-pinned cloths reach), so the chain's largest strain over
    // two seconds from rest stays within HANG_STRAIN on both orders.
    let scene = hanging_chain(20);
    let plan = scene.validate().unwrap();
    let why = &plan.chosen().substeps.as_ref().unwrap().why;
    assert!(why.contains("20 hanging"), "{why}");
    let strain = |plan: &Plan, name: &str| summary(plan, name, 120, 4).strain_max;
    for name in ["cpu", "rayon"] {
        let e = strain(&plan, name);
        assert!(e <= particula::advice::HANG_STRAIN, "{name}: {e}");
    }
    // What a scene without a solver section ran before the rule: 1 × 8,
    // ~9 % strain — the rule bites.
    let mut old = scene;
    old.solver.substeps = Some(1);
    old.solver.iterations = Some(8);
    let e = strain(&old.validate().unwrap(), "cpu");
    assert!(e > 4.0 * particula::advice::HANG_STRAIN, "{e}");
}

#[test]
fn the_fall_height_is_the_gaps_below_a_particle_down_to_the_floor() {
    // Particles of radius 0.1 in one column above a floor plane at y = 0:
    // the lowest 0.9 m above it (gap 0.8), the next touching it (no gap),
    // the top one 0.5 m higher (gap 0.3).
    let mut b = SceneBuilder::new();
    for y in [0.9, 1.1, 1.6] {
        b.particle(DVec3::new(0.0, y, 0.0), 0.1, 1.0);
    }
    b.collider(Collider::Plane {
        point: DVec3::ZERO,
        normal: DVec3::Y,
    });
    let s = b.build();
    let h = particula::advice::fall_heights(&s);
    for (got, want) in h.iter().zip([0.8, 0.8, 1.1]) {
        assert!((got - want).abs() < 1e-9, "{h:?}");
    }
    // Without a floor nothing stops the column: the three fall together.
    let mut s = s;
    s.colliders.clear();
    assert_eq!(particula::advice::fall_heights(&s), vec![0.0; 3]);
    // A pinned middle particle stops the one above it (gap 0.3).
    s.particles.inv_mass = particula::Attribute::PerParticle(vec![1.0, 0.0, 1.0]);
    let h = particula::advice::fall_heights(&s);
    for (got, want) in h.iter().zip([0.0, 0.0, 0.3]) {
        assert!((got - want).abs() < 1e-9, "{h:?}");
    }
}

#[test]
fn a_cloth_dropped_on_a_ball_with_default_settings_does_not_collapse() {
    // The built-in cloth_sphere without its solver counts: the cloth falls
    // 1.56 m to the floor, so (E18) with the fall speed √(2·g·Δh) asks for
    // substeps; the counts chosen from the initial speed alone (1 × 8)
    // let contacts pass through each other (the watch's collapse).
    let mut scene = scenes::builtin("cloth_sphere").unwrap();
    scene.solver.substeps = None;
    scene.solver.iterations = None;
    let run = |plan: &Plan| summary(plan, "cpu", 90, 3);
    let plan = scene.validate().unwrap();
    assert!(plan.substeps() > 1, "{:?}", plan.chosen());
    // Collapse is the watch's criterion (core::watch): a contact
    // overlapping by more than the smaller radius, a centre inside the
    // other particle.
    let r = run(&plan);
    assert_eq!(r.stability, Stability::Stable, "{r:?}");
    assert!(r.penetration_max < 1.0, "{r:?}");
    let mut old = scene;
    old.solver.substeps = Some(1);
    old.solver.iterations = Some(8);
    let r = run(&old.validate().unwrap());
    assert!(r.penetration_max > 1.0, "1 × 8 held: {r:?}");
}
