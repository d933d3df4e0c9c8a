//! The collider stage over runs of slots (`state::collide_run`,
//! docs/MODEL.md §6.3) against its per-particle definition
//! (`state::collide_particle_with`): the same bits for every collider
//! shape, with and without collider friction (§3.2 (E12b)), uniform and
//! per-particle radii, pinned and inactive slots, whole or cut into runs
//! at any offsets (the rayon chunks, the MPI pieces).

use glam::DVec3;
use particula_core::rng::SplitMix64;
use particula_core::state::{collide_particle_with, collide_run, InsideBox, Model, State};
use particula_core::*;

const N: usize = 400;

/// Particles scattered over [-1.5, 6.5]³ round a box [0, 5]³ (inside,
/// outside every face and corner), every 17th pinned, with the colliders:
/// the box (inside), a box thinner than the particles on y (held at its
/// mid-plane), a sphere obstacle, a plane and a capsule.
fn plan(uniform_radius: bool, box_friction: bool) -> Plan {
    let mut rng = SplitMix64::new(7);
    let mut b = SceneBuilder::new();
    for i in 0..N {
        let p = DVec3::new(
            rng.range(-1.5, 6.5),
            rng.range(-1.5, 6.5),
            rng.range(-1.5, 6.5),
        );
        let r = if uniform_radius {
            0.5
        } else {
            rng.range(0.2, 0.7)
        };
        b.particle(p, r, if i % 17 == 0 { 0.0 } else { 1.0 });
    }
    let inside = Collider::Box {
        min: DVec3::ZERO,
        max: DVec3::splat(5.0),
        side: Side::Inside,
    };
    if box_friction {
        b.collider_with_material(inside, Material::default().with_friction(0.4));
    } else {
        b.collider(inside);
    }
    b.collider(Collider::Box {
        min: DVec3::new(-1.0, 2.0, -1.0),
        max: DVec3::new(6.0, 2.3, 6.0),
        side: Side::Inside,
    });
    // With r = 0.5 its lower bounds min + r are exactly 0 (signed zeros).
    b.collider(Collider::Box {
        min: DVec3::splat(-0.5),
        max: DVec3::splat(5.5),
        side: Side::Inside,
    });
    b.collider(Collider::Sphere {
        center: DVec3::splat(2.5),
        radius: 1.0,
        side: Side::Outside,
    });
    b.collider(Collider::Plane {
        point: DVec3::new(0.0, 0.5, 0.0),
        normal: DVec3::new(0.1, 1.0, 0.0),
    });
    b.collider(Collider::Capsule {
        a: DVec3::new(1.0, 1.0, 1.0),
        b: DVec3::new(4.0, 1.0, 4.0),
        radius: 0.4,
    });
    b.build().validate().expect("valid scene")
}

/// Random displacements (the friction reads the slip), then the two forms
/// on copies of one state: returns (per particle, by runs) positions and
/// displacements.
/// Positions and displacements of a state.
type Xd<V> = (Vec<V>, Vec<V>);

fn both<R: Real>(plan: &Plan, cuts: &[usize]) -> [Xd<R::V>; 2] {
    let model = Model::<R>::new(plan);
    let mut s = State::<R>::new(plan);
    let mut rng = SplitMix64::new(11);
    for d in &mut s.disp {
        let c = |rng: &mut SplitMix64| R::from_f64(rng.range(-0.05, 0.05));
        *d = R::V::new(c(&mut rng), c(&mut rng), c(&mut rng));
    }
    // Signed zeros and a NaN coordinate: the inside box's compare-and-
    // select clamp must keep the general form's bits there too.
    for (i, v) in [(2, -0.0), (3, 0.0), (4, -0.0), (6, f64::NAN)] {
        let p = s.x[i];
        s.x[i] = R::V::new(
            R::from_f64(v),
            p.get(1),
            R::from_f64(if v.is_nan() { 1.0 } else { v }),
        );
    }
    let active = |i: usize| i % 23 != 5;
    let user = |i: usize| (i * 7 % N) as u32;
    let (mut x, mut d) = (s.x.clone(), s.disp.clone());
    for i in 0..N {
        if active(i) && s.inv_mass.get(i) > R::ZERO {
            let (c, f) = (&model.colliders, &model.collider_friction);
            collide_particle_with(&mut x[i], &mut d[i], s.radius.get(i), c, user(i), f);
        }
    }
    let mut bounds = vec![0];
    bounds.extend_from_slice(cuts);
    bounds.push(N);
    for w in bounds.windows(2) {
        let (a, b) = (w[0], w[1]);
        let run = (&mut s.x[a..b], &mut s.disp[a..b]);
        collide_run(run, a, (&s.radius, &s.inv_mass), &model, user, active);
    }
    [(x, d), (s.x, s.disp)]
}

fn bits<V: Vector>(v: &[V]) -> Vec<u64> {
    v.iter()
        .flat_map(|p| (0..3).map(move |a| p.get(a).to_f64().to_bits()))
        .collect()
}

fn check<R: Real>(uniform: bool, friction: bool) {
    let p = plan(uniform, friction);
    for cuts in [&[][..], &[1, 64, 65, 333][..]] {
        let [(x0, d0), (x1, d1)] = both::<R>(&p, cuts);
        assert_eq!(
            bits(&x0),
            bits(&x1),
            "x: uniform {uniform}, friction {friction}, cuts {cuts:?}"
        );
        assert_eq!(
            bits(&d0),
            bits(&d1),
            "d: uniform {uniform}, friction {friction}, cuts {cuts:?}"
        );
        // The stage did something: most particles started outside the
        // free region of some collider.
        let s = State::<R>::new(&p);
        let moved = (0..N)
            .filter(|&i| bits(&x1[i..i + 1]) != bits(&s.x[i..i + 1]))
            .count();
        assert!(moved > N / 2, "only {moved} of {N} moved");
    }
}

#[test]
fn runs_equal_the_per_particle_definition_bit_for_bit() {
    for uniform in [true, false] {
        for friction in [false, true] {
            check::<f32>(uniform, friction);
            check::<f64>(uniform, friction);
        }
    }
}

#[test]
fn the_inside_box_clamps_into_min_plus_r_max_minus_r_or_holds_the_mid_plane() {
    // Analytic: the centre clamped into [min + r, max − r] on each axis,
    // the mid-plane (0.5 + 0.9)/2 = 0.7 where the box (0.4 thick on y) is
    // thinner than the particle's diameter (docs/MODEL.md §6.3).
    let b = InsideBox::new(DVec3::new(0.0, 0.5, 0.0), DVec3::new(4.0, 0.9, 4.0), 0.5);
    assert_eq!(
        b.target(DVec3::new(-3.0, 7.0, 2.0)),
        DVec3::new(0.5, 0.7, 2.0)
    );
    assert_eq!(
        b.target(DVec3::new(9.0, 0.6, 3.6)),
        DVec3::new(3.5, 0.7, 3.5)
    );
    assert_eq!(
        b.target(DVec3::new(1.0, -1.0, 0.5)),
        DVec3::new(1.0, 0.7, 0.5)
    );
}
