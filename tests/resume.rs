//! Save and resume through `Backend::write_state` is bit-identical: 200
//! steps straight equal 100 steps, a read of the state, a fresh backend
//! given that state, and 100 more steps — bit for bit, on every CPU backend,
//! grid strategy and precision. The scene is a small demo that runs every
//! stage (bars, anchors, guides, contacts, colliders), so every order of
//! summation the pipeline has is exercised.

use particula::glam::{DVec3, UVec3};
use particula::{Backend, Collider, GridStrategy, GuideShape, Plan, Precision, SceneBuilder, Side};
use particula_testkit::{first_difference, same_bits};

/// A pile of 5 × 5 × 5 spheres in a box around a ball, a 10 × 10 cloth
/// falling on it, a chain on an anchor and a bead on a circle.
fn plan(strategy: GridStrategy, precision: Precision) -> Plan {
    let mut b = SceneBuilder::new();
    b.block(
        DVec3::new(0.6, 0.3, 0.6),
        UVec3::new(5, 5, 5),
        0.52,
        0.25,
        1.0,
    );
    b.cloth(
        DVec3::new(0.3, 3.5, 0.3),
        DVec3::new(0.25, 0.0, 0.0),
        DVec3::new(0.0, 0.0, 0.25),
        10,
        10,
        0.1,
        4.0,
        true,
    );
    let chain = b.rope(
        DVec3::new(3.0, 4.0, 3.0),
        DVec3::new(3.0, 3.0, 3.0),
        5,
        0.1,
        1.0,
        false,
    );
    b.anchor(chain.start, DVec3::new(3.0, 4.2, 3.0));
    let bead = b.particle(DVec3::new(2.5, 3.0, 1.7), 0.15, 1.0);
    b.velocity(bead, DVec3::new(0.0, 0.0, 2.0));
    b.guide(
        bead,
        GuideShape::Circle {
            center: DVec3::new(1.7, 3.0, 1.7),
            normal: DVec3::Y,
            radius: 0.8,
        },
        0.0,
    );
    b.collider(Collider::Box {
        min: DVec3::ZERO,
        max: DVec3::new(3.5, 6.0, 3.5),
        side: Side::Inside,
    });
    b.collider(Collider::Sphere {
        center: DVec3::new(1.7, 1.6, 1.7),
        radius: 0.5,
        side: Side::Outside,
    });
    b.collider(Collider::Capsule {
        a: DVec3::new(0.0, 0.5, 3.0),
        b: DVec3::new(3.5, 0.5, 3.0),
        radius: 0.2,
    });
    b.collisions(strategy);
    b.solver().substeps = Some(2);
    let mut s = b.build();
    s.solver.precision = precision;
    let p = s.validate().expect("the scene is valid");
    assert_eq!(p.stages().iter().count(), 7, "every stage runs");
    p
}

fn state(sim: &mut dyn Backend) -> (Vec<DVec3>, Vec<DVec3>) {
    let n = sim.settings().len();
    let (mut x, mut d) = (vec![DVec3::ZERO; n], vec![DVec3::ZERO; n]);
    sim.read_positions(&mut x).unwrap();
    sim.read_displacements(&mut d).unwrap();
    (x, d)
}

/// Runs 200 steps straight and 100 + resume + 100; returns where the two
/// states first differ in any bit (the test kit's one bit comparison), or
/// `None`.
fn differing<B: Backend>(plan: &Plan) -> Option<String> {
    let mut straight = B::new(plan).unwrap();
    straight.step(200).unwrap();
    let (xs, ds) = state(&mut straight);

    let mut first = B::new(plan).unwrap();
    first.step(100).unwrap();
    let (x, d) = state(&mut first);
    let t = first.time();
    drop(first);
    let mut resumed = B::new(plan).unwrap();
    resumed.write_state(&x, &d).unwrap();
    resumed.set_time(t).unwrap();
    resumed.step(100).unwrap();
    let (xr, dr) = state(&mut resumed);
    assert_eq!(resumed.time(), straight.time());
    assert!(xs.iter().all(|p| p.is_finite()));
    // The run moved: a resume that ignored the written state would differ.
    assert!(!same_bits(&x, &xs));
    first_difference("x", &xs, &xr).or_else(|| first_difference("d", &ds, &dr))
}

fn check_all<B: Backend>(name: &str) {
    let mut bad = Vec::new();
    for strategy in GridStrategy::ALL {
        for precision in [Precision::F32, Precision::F64] {
            if let Some(why) = differing::<B>(&plan(strategy, precision)) {
                bad.push(format!("{name} {strategy:?} {precision:?}: {why}"));
            }
        }
    }
    assert!(bad.is_empty(), "{bad:#?}");
}

#[test]
fn cpu_resume_is_bit_identical() {
    check_all::<particula::cpu::CpuBackend>("cpu");
}

#[cfg(feature = "rayon")]
#[test]
fn rayon_resume_is_bit_identical() {
    check_all::<particula::rayon::RayonBackend>("rayon");
}

/// The degraded twin: resuming from a state written back with one bit of
/// one position flipped does not give the straight run's bits, so the
/// comparison above can fail.
#[test]
fn a_one_bit_change_is_detected() {
    let plan = plan(GridStrategy::SortedCells, Precision::F64);
    let mut straight = particula::cpu::CpuBackend::new(&plan).unwrap();
    straight.step(20).unwrap();
    let (xs, _) = state(&mut straight);
    let mut first = particula::cpu::CpuBackend::new(&plan).unwrap();
    first.step(10).unwrap();
    let (mut x, d) = state(&mut first);
    x[0].x = f64::from_bits(x[0].x.to_bits() ^ 1);
    let mut resumed = particula::cpu::CpuBackend::new(&plan).unwrap();
    resumed.write_state(&x, &d).unwrap();
    resumed.step(10).unwrap();
    let (xr, _) = state(&mut resumed);
    assert!(!same_bits(&xs, &xr));
}

/// Bad input to `write_state` is an error naming the particle and field,
/// and changes nothing.
#[test]
fn write_state_rejects_bad_input_and_changes_nothing() {
    let plan = plan(GridStrategy::LinkedCells, Precision::F32);
    let mut sim = particula::cpu::CpuBackend::new(&plan).unwrap();
    sim.step(5).unwrap();
    let (x, d) = state(&mut sim);
    let mut bad = x.clone();
    bad[7].y = f64::NAN;
    let e = sim.write_state(&bad, &d).unwrap_err().to_string();
    assert!(e.contains("particle 7") && e.contains("position"), "{e}");
    let e = sim.write_state(&x[1..], &d).unwrap_err().to_string();
    assert!(
        e.contains("positions") && e.contains("particle count"),
        "{e}"
    );
    let mut far = d.clone();
    far[3].z = 1e30; // beyond f32's length range
    let e = sim.write_state(&x, &far).unwrap_err().to_string();
    assert!(
        e.contains("particle 3") && e.contains("displacement"),
        "{e}"
    );
    assert!(sim.set_time(-1.0).is_err() && sim.set_time(f64::NAN).is_err());
    assert_eq!(state(&mut sim), (x, d));
}
