//! Property tests (proptest) over random valid scenes and random invalid
//! input, bounded to a few seconds: validation never panics, every refusal
//! names a field, an accepted scene never turns into NaN or infinity in its
//! precision, and scene files round-trip.
//!
//! "Never NaN" is checked by running a few substeps of core's shared
//! pipeline math on the accepted scene (integration, docs/MODEL.md §2; bar,
//! contact, anchor, guide and collider projections, §3 and §6, in
//! Gauss–Seidel order, §4.1) in the scene's precision. Every backend calls
//! the same per-particle functions.

use glam::DVec3;
use particula_core::math::{
    guide_correction, pair_corrections, point_correction, PairEnd, PairKind,
};
use particula_core::state::{collide_particle, integrate_all, Model, State};
use particula_core::*;
use proptest::prelude::*;
use proptest::test_runner::Config;

fn vec3(r: f64) -> impl Strategy<Value = DVec3> {
    (-r..r, -r..r, -r..r).prop_map(|(x, y, z)| DVec3::new(x, y, z))
}

/// A direction of length 0.01…100 (validation normalises it).
fn direction() -> impl Strategy<Value = DVec3> {
    (vec3(1.0), 0.01..100.0f64).prop_map(|(v, l)| v.try_normalize().unwrap_or(DVec3::Y) * l)
}

fn shape() -> impl Strategy<Value = GuideShape> {
    prop_oneof![
        (vec3(10.0), direction()).prop_map(|(point, normal)| GuideShape::Plane { point, normal }),
        (vec3(10.0), direction())
            .prop_map(|(point, direction)| GuideShape::Line { point, direction }),
        (vec3(10.0), vec3(10.0)).prop_map(|(a, b)| GuideShape::Segment { a, b }),
        (vec3(10.0), direction(), 0.1..5.0f64).prop_map(|(center, normal, radius)| {
            GuideShape::Circle {
                center,
                normal,
                radius,
            }
        }),
        (prop::collection::vec(vec3(10.0), 2..5), any::<bool>())
            .prop_map(|(points, closed)| GuideShape::Polyline { points, closed }),
    ]
}

fn side() -> impl Strategy<Value = Side> {
    prop_oneof![Just(Side::Inside), Just(Side::Outside)]
}

fn collider() -> impl Strategy<Value = Collider> {
    prop_oneof![
        (vec3(50.0), direction()).prop_map(|(point, normal)| Collider::Plane { point, normal }),
        (vec3(50.0), vec3(10.0), side()).prop_map(|(min, size, side)| Collider::Box {
            min,
            max: min + size.abs() + DVec3::splat(0.1),
            side,
        }),
        (vec3(50.0), 0.1..20.0f64, side()).prop_map(|(center, radius, side)| Collider::Sphere {
            center,
            radius,
            side,
        }),
        (vec3(50.0), vec3(50.0), 0.1..5.0f64).prop_map(|(a, b, radius)| Collider::Capsule {
            a,
            b,
            radius
        }),
    ]
}

fn solver() -> impl Strategy<Value = Solver> {
    (
        1e-4..0.1f64,
        1u32..8,
        1u32..12,
        prop_oneof![
            Just(Order::GaussSeidel),
            Just(Order::Jacobi),
            Just(Order::Coloured)
        ],
        0.1..=2.0f64,
        any::<bool>(),
        prop_oneof![Just(Precision::F32), Just(Precision::F64)],
    )
        .prop_map(
            |(dt, substeps, iterations, order, omega, averaging, precision)| Solver {
                dt,
                substeps: Some(substeps),
                iterations: Some(iterations),
                order,
                omega,
                averaging,
                precision,
            },
        )
}

/// A random valid scene of 1…12 particles using every item kind.
fn scene() -> impl Strategy<Value = Scene> {
    (1usize..12).prop_flat_map(|n| {
        let idx = 0..n as u32;
        let particles = (
            prop::collection::vec(vec3(100.0), n),
            prop::option::of(prop::collection::vec(vec3(10.0), n)),
            prop_oneof![
                (0.01..1.0f64).prop_map(Attribute::Uniform),
                prop::collection::vec(0.01..1.0f64, n).prop_map(Attribute::PerParticle),
            ],
            prop_oneof![
                (0.1..10.0f64).prop_map(Attribute::Uniform),
                prop::collection::vec(prop_oneof![Just(0.0), 0.1..10.0f64], n)
                    .prop_map(Attribute::PerParticle),
            ],
        );
        let items = (
            prop::collection::vec(
                (idx.clone(), idx.clone(), prop::option::of(0.0..5.0f64)),
                0..8,
            ),
            prop::collection::vec(
                (idx.clone(), vec3(100.0), prop::option::of(0.0..5.0f64)),
                0..3,
            ),
            prop::collection::vec((idx, shape(), 0.0..2.0f64), 0..3),
            prop::collection::vec(collider(), 0..3),
        );
        let settings = (
            vec3(20.0),
            0.0..=1.0f64,
            any::<bool>(),
            prop_oneof![
                Just(GridStrategy::LinkedCells),
                Just(GridStrategy::MultiCell),
                Just(GridStrategy::SortedCells)
            ],
            prop_oneof![
                Just(CellSize::Auto),
                (2.0..5.0f64).prop_map(CellSize::Fixed)
            ],
            solver(),
        );
        (particles, items, settings).prop_map(
            move |(
                (positions, velocities, radius, inv_mass),
                (bars, anchors, guides, colliders),
                (gravity, damping, enabled, strategy, cell_size, solver),
            )| {
                let mut s = Scene::default();
                s.particles = Particles {
                    positions,
                    velocities: velocities.unwrap_or_default(),
                    radius,
                    inv_mass,
                };
                s.bars = bars
                    .into_iter()
                    .filter(|(a, b, _)| a != b)
                    .map(|(a, b, length)| Bar { a, b, length })
                    .collect();
                s.anchors = anchors
                    .into_iter()
                    .map(|(particle, point, distance)| Anchor {
                        particle,
                        point,
                        distance,
                    })
                    .collect();
                s.guides = guides
                    .into_iter()
                    .map(|(particle, shape, distance)| Guide {
                        particle,
                        shape,
                        distance,
                    })
                    .collect();
                s.colliders = colliders;
                s.forces = Forces { gravity, damping };
                s.collisions = Collisions {
                    enabled,
                    strategy,
                    cell_size,
                    max_depenetration_speed: None,
                };
                s.solver = solver;
                s
            },
        )
    })
}

/// `steps` substeps of the shared pipeline math in precision `R`, serial
/// Gauss–Seidel; returns whether every position and displacement stayed
/// finite.
fn stays_finite<R: Real>(plan: &Plan, substeps: usize) -> bool {
    let mut st = State::<R>::new(plan);
    let model = Model::<R>::new(plan);
    let n = st.len();
    let collide = plan.stages().has(Stage::Contacts);
    let free = |st: &State<R>, i: usize| st.inv_mass.get(i) > R::ZERO;
    let add = |st: &mut State<R>, i: usize, dx: R::V| {
        st.x[i] += dx;
        st.disp[i] += dx;
    };
    for _ in 0..substeps {
        integrate_all(&mut st, &model);
        for _ in 0..model.iterations {
            for b in &model.bars {
                let (a, bb) = (b.a as usize, b.b as usize);
                if let Some((da, db)) =
                    b.corrections(st.x[a], st.x[bb], st.inv_mass.get(a), st.inv_mass.get(bb))
                {
                    add(&mut st, a, da);
                    add(&mut st, bb, db);
                }
            }
            for a in &model.anchors {
                let i = a.particle as usize;
                if free(&st, i) {
                    let dx = point_correction(st.x[i], a.point, a.distance, a.particle);
                    add(&mut st, i, dx);
                }
            }
            for g in &model.guides {
                let i = g.particle as usize;
                if free(&st, i) {
                    let dx = guide_correction(st.x[i], &g.shape, g.distance, g.particle);
                    add(&mut st, i, dx);
                }
            }
            if collide {
                for i in 0..n {
                    for j in i + 1..n {
                        let r = st.radius.get(i) + st.radius.get(j);
                        let (wi, wj) = (st.inv_mass.get(i), st.inv_mass.get(j));
                        let c = pair_corrections(
                            PairKind::Contact,
                            PairEnd::new(st.x[i], wi, i as u32),
                            PairEnd::new(st.x[j], wj, j as u32),
                            r,
                        );
                        if let Some((di, dj)) = c {
                            add(&mut st, i, di);
                            add(&mut st, j, dj);
                        }
                    }
                }
            }
            for i in 0..n {
                if free(&st, i) {
                    let r = st.radius.get(i);
                    let (mut x, mut d) = (st.x[i], st.disp[i]);
                    collide_particle(&mut x, &mut d, r, &model.colliders, i as u32);
                    st.x[i] = x;
                    st.disp[i] = d;
                }
            }
        }
    }
    st.x.iter()
        .chain(&st.disp)
        .all(|v| v.to_dvec3().is_finite())
}

fn accepted_stays_finite(plan: &Plan) -> bool {
    match plan.scene().solver.precision {
        Precision::F32 => stays_finite::<f32>(plan, 4),
        Precision::F64 => stays_finite::<f64>(plan, 4),
    }
}

/// Values that break something somewhere: non-finite, beyond f32, beyond
/// the squared-length range, tiny, negative, zero.
const NASTY: [f64; 14] = [
    f64::NAN,
    f64::INFINITY,
    f64::NEG_INFINITY,
    f64::MAX,
    1e300,
    1e39,
    1e20,
    -1.0,
    0.0,
    1e-50,
    5e-324,
    -0.0,
    1e17,
    -1e16,
];

/// Writes `v` into the `k`-th numeric slot (mod the slots the scene has).
fn poke(s: &mut Scene, k: usize, v: f64) -> &'static str {
    let n = s.len();
    let slots = 16;
    match k % slots {
        0 => {
            s.particles.positions[k % n].x = v;
            "position"
        }
        1 => {
            s.particles.velocities = vec![DVec3::ZERO; n];
            s.particles.velocities[k % n].y = v;
            "velocity"
        }
        2 => {
            s.particles.radius = Attribute::Uniform(v);
            "radius"
        }
        3 => {
            let mut w: Vec<f64> = (0..n).map(|i| s.particles.inv_mass.get(i)).collect();
            w[k % n] = v;
            s.particles.inv_mass = Attribute::PerParticle(w);
            "inv_mass"
        }
        4 => {
            s.forces.gravity.z = v;
            "gravity"
        }
        5 => {
            s.forces.damping = v;
            "damping"
        }
        6 => {
            s.solver.dt = v;
            "dt"
        }
        7 => {
            s.solver.omega = v;
            "omega"
        }
        8 => {
            s.collisions.enabled = true;
            s.collisions.cell_size = CellSize::Fixed(v);
            "cell_size"
        }
        9 => {
            s.anchors.push(Anchor {
                particle: 0,
                point: DVec3::new(0.0, v, 0.0),
                distance: None,
            });
            "point"
        }
        10 => {
            s.anchors.push(Anchor {
                particle: 0,
                point: DVec3::ZERO,
                distance: Some(v),
            });
            "distance"
        }
        11 => {
            s.colliders.push(Collider::Plane {
                point: DVec3::ZERO,
                normal: DVec3::new(0.0, v, 0.0),
            });
            "normal"
        }
        12 => {
            s.guides.push(Guide {
                particle: 0,
                shape: GuideShape::Line {
                    point: DVec3::ZERO,
                    direction: DVec3::new(v, 0.0, 0.0),
                },
                distance: 0.0,
            });
            "shape.direction"
        }
        13 => {
            s.colliders.push(Collider::Sphere {
                center: DVec3::ZERO,
                radius: v,
                side: Side::Outside,
            });
            "radius"
        }
        14 => {
            if n > 1 {
                s.bars.push(Bar {
                    a: 0,
                    b: 1,
                    length: Some(v),
                });
                "length"
            } else {
                s.particles.positions[0].z = v;
                "position"
            }
        }
        _ => {
            s.guides.push(Guide {
                particle: 0,
                shape: GuideShape::Plane {
                    point: DVec3::ZERO,
                    normal: DVec3::Y,
                },
                distance: v,
            });
            "distance"
        }
    }
}

/// 256 cases from a fixed seed, so `cargo test` (and CI) is reproducible;
/// `PROPTEST_RNG_SEED=<u64>` explores another part of the input space
/// (the fuzz example, `core/examples/fuzz_scenes.rs`, explores at random).
fn config() -> Config {
    let seed = std::env::var("PROPTEST_RNG_SEED")
        .ok()
        .and_then(|v| v.trim().parse().ok())
        .unwrap_or(0x5eed_2026);
    Config {
        cases: 256,
        failure_persistence: None,
        rng_seed: proptest::test_runner::RngSeed::Fixed(seed),
        ..Config::default()
    }
}

proptest! {
    #![proptest_config(config())]

    /// Random valid scenes validate, never turn into NaN in their
    /// precision, and their files read back equal.
    #[test]
    fn valid_scenes_validate_stay_finite_and_round_trip(s in scene()) {
        let plan = s.validate().map_err(|e| TestCaseError::fail(e.to_string()))?;
        prop_assert!(accepted_stays_finite(&plan));
        let text = s.to_json().map_err(|e| TestCaseError::fail(e.to_string()))?;
        let back = Scene::from_json_str(&text).map_err(|e| TestCaseError::fail(e.to_string()))?;
        prop_assert_eq!(&back, &s);
        for c in &plan.scene().colliders {
            if let Collider::Plane { normal, .. } = c {
                // Normalised in f64: 1 to a few ulps of f64.
                prop_assert!((normal.length() - 1.0).abs() < 1e-15);
            }
        }
    }

    /// One nasty value anywhere: never a panic; a refusal names a field
    /// and leaves the scene unchanged; an acceptance stays finite and
    /// round-trips; a non-finite value is always refused, by validation and
    /// by the writer.
    #[test]
    fn nasty_values_are_refused_or_harmless(
        s in scene(),
        k in 0usize..1000,
        v in prop::sample::select(NASTY.to_vec()),
    ) {
        let mut s = s;
        let field = poke(&mut s, k, v);
        let before = format!("{s:?}");
        match s.validate() {
            Err(e) => {
                prop_assert!(!e.field.is_empty() && e.to_string().contains(&e.field));
                prop_assert_eq!(format!("{s:?}"), before);
            }
            Ok(plan) => {
                prop_assert!(v.is_finite(), "{} = {} accepted", field, v);
                prop_assert!(accepted_stays_finite(&plan), "{} = {} went non-finite", field, v);
            }
        }
        match s.to_json() {
            Ok(text) => {
                prop_assert!(v.is_finite());
                let back = Scene::from_json_str(&text).map_err(|e| TestCaseError::fail(e.to_string()))?;
                prop_assert_eq!(back, s);
            }
            Err(e) => {
                prop_assert!(!v.is_finite());
                prop_assert_eq!(e.field.as_str(), field);
            }
        }
    }

    /// Indices past the end: validation names the item's index field; the
    /// builder records the mistake instead of panicking.
    #[test]
    fn bad_indices_are_named(s in scene(), extra in 0u32..1000, which in 0usize..3) {
        let n = s.len() as u32;
        let bad = n + extra;
        let mut s = s;
        let (item, field) = match which {
            0 => {
                s.bars.push(Bar { a: 0, b: bad, length: None });
                (Item::Bar, "b")
            }
            1 => {
                s.anchors.push(Anchor { particle: bad, point: DVec3::ZERO, distance: None });
                (Item::Anchor, "particle")
            }
            _ => {
                s.guides.push(Guide {
                    particle: bad,
                    shape: GuideShape::Segment { a: DVec3::ZERO, b: DVec3::X },
                    distance: 0.0,
                });
                (Item::Guide, "particle")
            }
        };
        let e = s.validate().err().ok_or_else(|| TestCaseError::fail("accepted"))?;
        prop_assert_eq!((e.item, e.field.as_str()), (item, field));

        let mut b = SceneBuilder::new();
        b.block(DVec3::ZERO, glam::UVec3::new(n, 1, 1), 1.0, 0.4, 1.0);
        match which {
            0 => { b.pin(bad); }
            1 => { b.velocity(bad, DVec3::X); }
            _ => { b.inv_mass(bad, 2.0); }
        }
        prop_assert_eq!(b.position(bad), None);
        let e = b.build().validate().err().ok_or_else(|| TestCaseError::fail("accepted"))?;
        prop_assert_eq!((e.item, e.index, e.field.as_str()), (Item::Particle, Some(bad as usize), "index"));
    }

    /// Mutated scene files: never a panic; a parse error has a position;
    /// whatever parses either validates and stays finite or is refused with
    /// a named field.
    #[test]
    fn mutated_files_never_panic(
        s in scene(),
        edits in prop::collection::vec((any::<prop::sample::Index>(), 0u8..4, prop::sample::select(
            b"{}[],:\"0123456789.eE-+ntfaxyz_\xff".to_vec())), 1..6),
    ) {
        let mut bytes = s.to_json().map_err(|e| TestCaseError::fail(e.to_string()))?.into_bytes();
        for (at, kind, c) in edits {
            let i = at.index(bytes.len().max(1)).min(bytes.len());
            match kind {
                0 if i < bytes.len() => { bytes.remove(i); }
                1 => bytes.insert(i, c),
                2 if i < bytes.len() => bytes[i] = c,
                _ => {
                    // Duplicate a short run (repeats a key or a value).
                    let end = (i + 12).min(bytes.len());
                    let run = bytes[i..end].to_vec();
                    bytes.splice(i..i, run);
                }
            }
        }
        match Scene::from_json_bytes(&bytes) {
            Err(LoadError::Parse { line, column, .. }) => prop_assert!(line >= 1 && column <= bytes.len() + 1),
            Err(LoadError::Encoding { offset, .. }) => prop_assert!(bytes[offset] >= 0x80),
            Err(LoadError::Io { .. }) => prop_assert!(false, "no I/O here"),
            Ok(parsed) => match parsed.validate() {
                Ok(plan) => prop_assert!(accepted_stays_finite(&plan)),
                Err(e) => prop_assert!(!e.field.is_empty()),
            },
        }
    }
}
