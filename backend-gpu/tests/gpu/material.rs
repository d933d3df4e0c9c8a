//! Friction and restitution (`src/stages/material.rs`, docs/MODEL.md
//! §3.2–§3.3): a plan without them builds exactly the frictionless
//! pipelines and buffers, one with them the extra ones; agreement with the
//! serial reference on contacts, every collider kind and every grid
//! strategy, each with its degraded twin (the GPU run without the option
//! against the reference with it must leave the bound); and the momentum
//! particle–particle friction keeps in a Jacobi pass.

use crate::colliders::every_shape_scene;
use crate::passes::{host_contacts, mass_sum, one_jacobi_substep};
use crate::{agree_steps, TOL_CHAIN, TOL_GRANULAR};
use particula_core::glam::DVec3;
use particula_core::{scenes, Backend, Collider, GridStrategy, Material, Scene, SceneBuilder};
use particula_cpu::CpuBackend;
use particula_gpu::GpuBackend;
use particula_testkit::{agreement, plan, Tolerance};
use std::collections::BTreeSet;

/// The coefficients of the friction runs (sliding and sticking both occur
/// in a settling pile at these values).
const FRICTION: Material = Material {
    static_friction: 0.5,
    kinetic_friction: 0.4,
    restitution: 0.0,
};

/// `s` with material `m`.
fn with(mut s: Scene, m: Material) -> Scene {
    s.material = m;
    s
}

/// The pipelines and buffers a plan builds.
fn built(s: &Scene) -> (Vec<&'static str>, BTreeSet<&'static str>) {
    let g = GpuBackend::new(&plan(s)).unwrap();
    let buffers = g.buffers().iter().map(|b| b.name).collect();
    (g.pipelines(), buffers)
}

/// What `b` has beyond `a` (and asserts `a` ⊆ `b`, order kept).
fn extra<'a>(what: &str, a: &[&'a str], b: &[&'a str]) -> BTreeSet<&'a str> {
    let mut rest = b.iter();
    for name in a {
        assert!(
            rest.any(|x| x == name),
            "{what}: `{name}` missing or out of order in {b:?}"
        );
    }
    let a: BTreeSet<_> = a.iter().copied().collect();
    b.iter().copied().filter(|x| !a.contains(x)).collect()
}

fn frictionless_plans_build_no_material_stage() {
    // The same scene with μ = e = 0, with friction, and with restitution:
    // the frictionless plan has none of the material names (so it is the
    // plan of the frictionless model: same modules, pipelines, buffers), the
    // others exactly theirs on top of it.
    let friction_pipes = |s: &str| BTreeSet::from([format!("snapshot.{s}")]);
    for st in GridStrategy::ALL {
        for averaging in [true, false] {
            let mut base = every_shape_scene();
            base.collisions.strategy = st;
            base.solver.averaging = averaging;
            let name = format!("every shape, {st:?}, averaging {averaging}");
            let (p0, b0) = built(&base);
            for n in &p0 {
                assert!(
                    !n.contains("snapshot") && !n.contains("restitution"),
                    "{name}: frictionless plan builds `{n}`"
                );
            }
            for b in [
                "material",
                "disp.prev",
                "restitution.predicted",
                "colliders.material",
            ] {
                assert!(
                    !b0.contains(b),
                    "{name}: frictionless plan has buffer `{b}`"
                );
            }
            let s = st.name();
            let (p1, b1) = built(&with(base.clone(), FRICTION));
            let e1: BTreeSet<String> = extra(&name, &p0, &p1)
                .iter()
                .map(|x| x.to_string())
                .collect();
            assert_eq!(e1, friction_pipes(s), "{name}: friction pipelines");
            let eb1: BTreeSet<_> = b1.difference(&b0).copied().collect();
            assert_eq!(
                eb1,
                BTreeSet::from(["material", "disp.prev", "colliders.material"]),
                "{name}"
            );
            let bounce = Material {
                restitution: 0.5,
                ..Material::default()
            };
            let (p2, b2) = built(&with(base.clone(), bounce));
            let e2: BTreeSet<String> = extra(&name, &p0, &p2)
                .iter()
                .map(|x| x.to_string())
                .collect();
            let want: BTreeSet<String> = [
                format!("snapshot.{s}"),
                format!("restitution.contacts.{s}"),
                "restitution.save".into(),
                "restitution.predict".into(),
                "restitution.colliders".into(),
            ]
            .into();
            assert_eq!(e2, want, "{name}: restitution pipelines");
            let eb2: BTreeSet<_> = b2.difference(&b0).copied().collect();
            assert_eq!(
                eb2,
                BTreeSet::from([
                    "material",
                    "disp.prev",
                    "restitution.predicted",
                    "colliders.material"
                ]),
                "{name}"
            );
        }
    }
}

/// The agreement of the GPU with the reference on `scene` over `steps`
/// (`agree_steps`), and its degraded twin: the GPU running `twin` (the
/// scene without the option) against the reference running `scene` must
/// leave the same bound, so the bound is tight enough to see the option.
fn agree_and_twin(name: &str, scene: &Scene, twin: &Scene, steps: u32, tol: f64) {
    agree_steps(name, scene, steps, tol);
    let mut c = CpuBackend::new(&plan(scene)).unwrap();
    let mut g = GpuBackend::new(&plan(twin)).unwrap();
    let a = agreement(&mut c, &mut g, steps, Tolerance::abs(tol)).unwrap();
    eprintln!(
        "[twin] {name}: without the option the GPU is {:.3e} m off (bound {tol:.0e})",
        a.worst()
    );
    assert!(
        a.first_failure.is_some(),
        "{name}: the twin without the option fits the bound ({:.3e} m)",
        a.worst()
    );
}

// Bounds. Friction and restitution add a few roundings per contact and
// substep to the frictionless pass (a tangential part, a square root, a
// division, a min; restitution two dot products and a product), each a few
// ulps of the displacement, the same class as the normal projection's, so
// the bounds are the frictionless ones of main.rs: 1e-3 m for the settling
// granular box (pairs within rounding of touching switch in or out) and
// every shape, 1e-4 m for isolated collisions (a few contact substeps each,
// then ballistic: the ulps of d carried over ≤ 160 substeps, ~1e-7 m).
// Steps: the granular box makes its first floor contacts by step 10 of
// `agree`; the collisions below happen between steps 10 and 25.

fn friction_agrees_with_cpu_on_granular_box_every_strategy() {
    for st in GridStrategy::ALL {
        for averaging in [true, false] {
            let mut s = with(scenes::granular_box(500, st), FRICTION);
            s.solver.averaging = averaging;
            let twin = with(s.clone(), Material::default());
            let name = format!("granular_box(500, {st:?}), friction, averaging {averaging}");
            agree_and_twin(&name, &s, &twin, 20, TOL_GRANULAR);
        }
    }
}

fn friction_agrees_with_cpu_on_every_collider() {
    // Every collider kind (both sides), anchors, guides and contacts, with
    // friction on every contact and collider.
    for st in GridStrategy::ALL {
        let mut s = with(every_shape_scene(), FRICTION);
        s.collisions.strategy = st;
        let twin = with(s.clone(), Material::default());
        agree_and_twin(
            &format!("every shape, {st:?}, friction"),
            &s,
            &twin,
            20,
            TOL_GRANULAR,
        );
    }
}

/// Isolated collisions with friction and restitution: six glancing pairs
/// (masses 1 and 2, ±2 m/s, contact normals 0°–37° off the motion) high up,
/// and four particles dropped 0.5 m onto a plane tilted by 20° (first
/// contact after ≈ 0.3 s, approach 3 m/s ≫ the threshold 2·g·h).
/// Every particle has at most one contact at a time (the gather and the
/// Gauss–Seidel sweep would agree here too).
fn collisions(st: GridStrategy, m: Material) -> Scene {
    let mut b = SceneBuilder::new();
    let r = 0.25;
    for k in 0..6 {
        let z = 2.0 * k as f64;
        let off = 0.06 * k as f64;
        let p = b.particle(DVec3::new(-0.6, 3.0, z), r, 1.0);
        let q = b.particle(DVec3::new(0.6, 3.0 + off, z), r, 0.5);
        b.velocity(p, DVec3::new(2.0, 0.0, 0.0));
        b.velocity(q, DVec3::new(-2.0, 0.0, 0.0));
    }
    let t = 20f64.to_radians();
    let n = DVec3::new(t.sin(), t.cos(), 0.0);
    for k in 0..4 {
        let x = 4.0 + 1.5 * k as f64;
        // The plane's height at x is −tan θ·x; the particle's centre r + 0.5
        // m above it along the normal.
        let on = DVec3::new(x, -t.tan() * x, 3.0 * k as f64);
        b.particle(on + n * (r + 0.5), r, 1.0);
    }
    b.collider(Collider::Plane {
        point: DVec3::ZERO,
        normal: n,
    });
    isolated(b, st, m)
}

/// The collision scenes' settings: grid `st`, material `m`, Jacobi,
/// 4 substeps × 2 iterations.
fn isolated(mut b: SceneBuilder, st: GridStrategy, m: Material) -> Scene {
    b.collisions(st);
    b.material(m);
    let s = b.solver();
    s.order = particula_core::Order::Jacobi;
    s.substeps = Some(4);
    s.iterations = Some(2);
    b.build()
}

fn friction_and_restitution_agree_with_cpu_on_collisions() {
    let both = Material {
        static_friction: 0.4,
        kinetic_friction: 0.3,
        restitution: 0.5,
    };
    let bounce = Material {
        restitution: 0.5,
        ..Material::default()
    };
    for st in GridStrategy::ALL {
        for (what, m) in [
            ("friction", FRICTION),
            ("restitution", bounce),
            ("both", both),
        ] {
            let s = collisions(st, m);
            let twin = collisions(st, Material::default());
            let name = format!("collisions, {st:?}, {what}");
            agree_and_twin(&name, &s, &twin, 30, TOL_CHAIN);
        }
    }
}

/// Simultaneous contacts, where the Jacobi order's restitution is the
/// gather of docs/MODEL.md §3.3 (E12d) on both backends: five rows of three
/// particles high up (masses 1, 2, 0.5), the outer two at ±2 m/s towards
/// the middle one at rest, equal gaps, so both contacts of the middle one
/// form in the same substep (rows 1–4 offset sideways: oblique normals);
/// and restitution on the settling granular box, many contacts a particle.
fn restitution_gather_agrees_with_cpu_on_simultaneous_contacts() {
    let bounce = Material {
        restitution: 0.5,
        ..Material::default()
    };
    let rows = |st: GridStrategy, m: Material| {
        let mut b = SceneBuilder::new();
        let r = 0.25;
        for k in 0..5 {
            let z = 2.0 * k as f64;
            let off = 0.05 * k as f64;
            let a = b.particle(DVec3::new(-1.2, 3.0 + off, z), r, 1.0);
            b.particle(DVec3::new(0.0, 3.0, z), r, 0.5);
            let c = b.particle(DVec3::new(1.2, 3.0 - off, z), r, 2.0);
            b.velocity(a, DVec3::new(2.0, 0.0, 0.0));
            b.velocity(c, DVec3::new(-2.0, 0.0, 0.0));
        }
        isolated(b, st, m)
    };
    for st in GridStrategy::ALL {
        let (s, twin) = (rows(st, bounce), rows(st, Material::default()));
        agree_and_twin(
            &format!("rows of three, {st:?}, restitution"),
            &s,
            &twin,
            30,
            TOL_CHAIN,
        );
        let mut s = with(scenes::granular_box(500, st), bounce);
        s.solver.order = particula_core::Order::Jacobi;
        let twin = with(s.clone(), Material::default());
        let name = format!("granular_box(500, {st:?}), restitution");
        agree_and_twin(&name, &s, &twin, 20, TOL_GRANULAR);
    }
}

/// `s` with collider `k` given material `ms[k % ms.len()]` (its own,
/// replacing the scene's for that collider, docs/MODEL.md §3.2–§3.3).
fn own_materials(mut s: Scene, ms: &[Material]) -> Scene {
    s.collider_materials = (0..s.colliders.len())
        .map(|k| Some(ms[k % ms.len()]))
        .collect();
    s
}

fn collider_materials_agree_with_cpu() {
    // Every collider its own coefficients (frictionless, sticky, sliding,
    // bouncy) under the scene's friction, so each collider's slot of the
    // coefficient buffer is read: the twin, the scene's material for every
    // collider, must leave the bound.
    let own = [
        Material::default(),
        Material::default().with_friction(1.2),
        Material {
            static_friction: 0.1,
            kinetic_friction: 0.05,
            restitution: 0.0,
        },
    ];
    for st in GridStrategy::ALL {
        let mut base = with(every_shape_scene(), FRICTION);
        base.collisions.strategy = st;
        let s = own_materials(base.clone(), &own);
        agree_and_twin(
            &format!("every shape, {st:?}, own collider friction"),
            &s,
            &base,
            20,
            TOL_GRANULAR,
        );
        // The tilted plane of `collisions` bouncing with its own e (the
        // scene's 0: the stage is there for the collider only, the contacts
        // stay inelastic) against the scene-wide e = 0 twin.
        let bounce = Material {
            restitution: 0.7,
            ..Material::default()
        };
        let base = collisions(st, Material::default());
        let s = own_materials(base.clone(), &[bounce]);
        agree_and_twin(
            &format!("collisions, {st:?}, own plane restitution"),
            &s,
            &base,
            30,
            TOL_CHAIN,
        );
    }
}

fn friction_keeps_the_momentum_of_a_jacobi_pass() {
    // A dense cluster (volume fraction ≈ 0.9) with random velocities up to
    // 1 m/s, no gravity, one Jacobi substep per step: every pass's friction
    // corrections oppose the pairs' slips. Pair by pair the two sides are
    // mirrors (the slip and the normal change sign, docs/MODEL.md §3.2),
    // split by inverse mass and scaled by the shared divisor (E14), so the
    // momentum Σ d_i/w_i stays constant up to rounding. Bound per step, as
    // passes.rs bounds the normal part: ε·Σ_i (c_i + 6)·Σ_j (δ_ij + |d_i −
    // d_j|)/w_i (each term of a particle's sum, normal ≤ the overlap δ_ij
    // and friction ≤ the relative displacement, is a mirror of its
    // partner's up to a few roundings relative to itself, and the gather's
    // sum adds c_i roundings) + √3·ε·Σ_i |d'_i|/w_i (the rounding of
    // d' = d + Δ). It bites:
    // a pass whose friction broke the mirror (one side only, or a
    // per-particle divisor) would move the momentum by about Σ_i |Δ_f,i|/w_i,
    // which the test requires to be 10³ × the bound.
    let eps = f32::EPSILON as f64;
    for st in GridStrategy::ALL {
        for averaging in [true, false] {
            let mut b = SceneBuilder::new();
            b.random_fill(DVec3::ZERO, DVec3::splat(2.0), 150, (0.15, 0.3), 1.0, 7);
            for i in 0..150u32 {
                let u = ((i as u64 * 2654435761) % 1000) as f64 / 1000.0;
                b.inv_mass(i, 0.2 * 25f64.powf(u));
                let a = i as f64 * 2.399;
                b.velocity(i, DVec3::new(a.cos(), a.sin(), (a * 0.7).cos()) * 0.6);
            }
            b.collisions(st);
            b.material(FRICTION);
            one_jacobi_substep(&mut b, 1, averaging);
            let s = b.build();
            let name = format!("friction cluster, {st:?}, averaging {averaging}");
            let p = plan(&s);
            let st32 = particula_core::state::State::<f32>::new(&p);
            let n = p.len();
            let r: Vec<f64> = (0..n).map(|i| st32.radius.get(i) as f64).collect();
            let w: Vec<f64> = (0..n).map(|i| st32.inv_mass.get(i) as f64).collect();
            // The frictionless twin on the same positions, for the
            // friction's own share of the corrections.
            let mut g = GpuBackend::new(&p).unwrap();
            let mut g0 = GpuBackend::new(&plan(&with(s.clone(), Material::default()))).unwrap();
            let (mut x, mut d, mut d1, mut d0) = (
                vec![DVec3::ZERO; n],
                vec![DVec3::ZERO; n],
                vec![DVec3::ZERO; n],
                vec![DVec3::ZERO; n],
            );
            let mut x0 = vec![DVec3::ZERO; n];
            for step in 0..3 {
                g.read_positions(&mut x).unwrap();
                g.read_displacements(&mut d).unwrap();
                // The twin restarts from the friction run's state each step.
                g0.write_state(&x, &d).unwrap();
                let y: Vec<DVec3> = (0..n).map(|i| x[i] + d[i]).collect();
                let pairs = host_contacts(&y, &r, &w);
                let mut c = vec![0u32; n];
                let mut terms = vec![0.0f64; n];
                for &(i, j, rest) in &pairs {
                    c[i] += 1;
                    c[j] += 1;
                    let t = rest - (y[j] - y[i]).length() + (d[i] - d[j]).length();
                    terms[i] += t;
                    terms[j] += t;
                }
                g.step(1).unwrap();
                g0.step(1).unwrap();
                g.read_displacements(&mut d1).unwrap();
                g0.read_displacements(&mut d0).unwrap();
                g0.read_positions(&mut x0).unwrap();
                let bound: f64 = (0..n)
                    .map(|i| {
                        eps * ((c[i] + 6) as f64 * terms[i] + d1[i].length() * 3f64.sqrt()) / w[i]
                    })
                    .sum();
                let dp = (mass_sum(&d1, &w) - mass_sum(&d, &w)).length();
                let fric: f64 = (0..n).map(|i| (d1[i] - d0[i]).length() / w[i]).sum();
                eprintln!(
                    "[momentum] {name}, step {step}: {} contacts, |ΔP| = {dp:.3e} (bound {bound:.3e}), friction's Σ|Δ_f|/w = {fric:.3e}",
                    pairs.len()
                );
                assert!(!pairs.is_empty(), "{name}: no contacts");
                assert!(
                    dp <= bound,
                    "{name}, step {step}: |ΔP| {dp:.3e} > {bound:.3e}"
                );
                assert!(
                    fric > 1e3 * bound,
                    "{name}, step {step}: friction's share {fric:.3e} is not 10³ × the bound {bound:.3e}"
                );
            }
        }
    }
}

/// This module's device tests, for the harness in `main.rs`.
pub(crate) const TESTS: &[(&str, fn())] = &[
    (
        "frictionless_plans_build_no_material_stage",
        frictionless_plans_build_no_material_stage,
    ),
    (
        "friction_agrees_with_cpu_on_granular_box_every_strategy",
        friction_agrees_with_cpu_on_granular_box_every_strategy,
    ),
    (
        "friction_agrees_with_cpu_on_every_collider",
        friction_agrees_with_cpu_on_every_collider,
    ),
    (
        "friction_and_restitution_agree_with_cpu_on_collisions",
        friction_and_restitution_agree_with_cpu_on_collisions,
    ),
    (
        "restitution_gather_agrees_with_cpu_on_simultaneous_contacts",
        restitution_gather_agrees_with_cpu_on_simultaneous_contacts,
    ),
    (
        "friction_keeps_the_momentum_of_a_jacobi_pass",
        friction_keeps_the_momentum_of_a_jacobi_pass,
    ),
    (
        "collider_materials_agree_with_cpu",
        collider_materials_agree_with_cpu,
    ),
];
