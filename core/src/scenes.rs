//! Standard scenes shared by the demo, the tests, the conformance suite and
//! the benches, so every backend is measured on the same input.
//!
//! Each is written once, as a [`SceneFile`] (generators, selectors and
//! settings, the form `particula scenes --write` writes and docs/SCENES.md
//! describes), and expanded through the [`crate::SceneBuilder`]; the files
//! under `scenes/` are these, and a test checks they still are.

use crate::rng::SplitMix64;
use crate::scene::*;
use crate::scene_file::{Generator, SceneFile, Selector};
use glam::{DVec3, UVec3};

/// Contacts on with `strategy` and the default cell size.
fn contacts(strategy: GridStrategy) -> Collisions {
    Collisions {
        enabled: true,
        strategy,
        ..Collisions::default()
    }
}

/// Solver settings at 60 Hz with `substeps` and `iterations`, the rest default.
fn solver(substeps: u32, iterations: u32) -> Solver {
    Solver {
        substeps: Some(substeps),
        iterations: Some(iterations),
        ..Solver::default()
    }
}

/// Explicit particles of one radius and inverse mass.
fn particles(name: &str, positions: Vec<DVec3>, radius: f64, inv_mass: f64) -> Generator {
    Generator::Particles {
        name: Some(name.into()),
        positions,
        velocities: Vec::new(),
        radius: Attribute::Uniform(radius),
        inv_mass: Attribute::Uniform(inv_mass),
    }
}

/// Colliders without materials of their own, as a file lists them.
fn shapes(c: Vec<Collider>) -> Vec<crate::scene_file::FileCollider> {
    c.into_iter().map(Into::into).collect()
}

fn floor() -> Collider {
    Collider::Plane {
        point: DVec3::ZERO,
        normal: DVec3::Y,
    }
}

/// A granular box: `n` particles of radius 0.5 in a lattice
/// (spacing 1.02, a 0.01 jitter to break symmetry) over a square floor about
/// √n/… wide so the pile is a few tens of layers high, inside a box
/// collider, gravity on, particle–particle collisions with `strategy`,
/// 4 substeps at 60 Hz, 2 Jacobi iterations with averaging (the setting
/// that holds at 10⁵ particles; see the `contacts` bench).
pub fn granular_box(n: u32, strategy: GridStrategy) -> Scene {
    granular_box_file(n, strategy).expand()
}

/// [`granular_box`] as a scene file: one `block` generator.
pub fn granular_box_file(n: u32, strategy: GridStrategy) -> SceneFile {
    let r = 0.5;
    let spacing = 1.02;
    // Footprint side (in particles) ≈ n^(1/3) · 2, so the column is about
    // a quarter as high as it is wide.
    let side = ((n as f64).cbrt() * 2.0).ceil().max(1.0) as u32;
    let layers = n.div_ceil(side * side).max(1);
    let width = side as f64 * spacing + 2.0 * r;
    SceneFile {
        generators: vec![Generator::Block {
            name: Some("grains".into()),
            min: DVec3::splat(r + 0.01),
            counts: UVec3::new(side, layers, side),
            spacing,
            radius: Some(r),
            inv_mass: 1.0,
            jitter: DVec3::new(0.01, 0.0, 0.01),
            seed: 0x5eed,
            count: (n < side * side * layers).then_some(n),
        }],
        colliders: shapes(vec![Collider::Box {
            min: DVec3::ZERO,
            max: DVec3::new(width, layers as f64 * spacing * 4.0 + 10.0, width),
            side: Side::Inside,
        }]),
        collisions: contacts(strategy),
        solver: Solver {
            order: Order::Jacobi,
            ..solver(4, 2)
        },
        ..SceneFile::default()
    }
}

/// A cloth of `n × n` particles, 0.1 apart, hanging from its two top
/// corners (pinned), with structural and shear bars; no particle–particle
/// collisions (so no grid). 60 Hz, 1 substep, 16 Jacobi iterations.
pub fn cloth(n: u32) -> Scene {
    SceneFile {
        generators: vec![Generator::Cloth {
            name: Some("cloth".into()),
            origin: DVec3::ZERO,
            u: DVec3::new(0.1, 0.0, 0.0),
            v: DVec3::new(0.0, 0.0, 0.1),
            counts: [n, n],
            radius: Some(0.04),
            inv_mass: 1.0,
            shear: true,
        }],
        pin: vec![Selector::of("cloth", "u0v0"), Selector::of("cloth", "u1v0")],
        collisions: Collisions::default(),
        solver: Solver {
            order: Order::Jacobi,
            ..solver(1, 16)
        },
        ..SceneFile::default()
    }
    .expand()
}

/// A rope of `links` bars, 0.1 long each, pinned at its first particle and
/// starting horizontal; 60 Hz, 1 substep, `iterations` iterations in the
/// default order ([`Order::Auto`]: Gauss–Seidel on the serial backend); no
/// particle–particle collisions.
pub fn rope(links: u32, iterations: u32) -> Scene {
    SceneFile {
        generators: vec![Generator::Rope {
            name: None,
            start: DVec3::ZERO,
            end: DVec3::new(0.1 * links as f64, 0.0, 0.0),
            links,
            radius: Some(0.04),
            inv_mass: 1.0,
            pin_start: true,
        }],
        collisions: Collisions::default(),
        solver: solver(1, iterations),
        ..SceneFile::default()
    }
    .expand()
}

/// The demo of `cargo run --release`, using every stage: a pile of 1 000
/// spheres pouring onto a solid ball and a capsule across a box, a 24 × 24
/// cloth falling on it, a 10-link chain hanging from an anchor, and a
/// bead kept on a circle guide.
pub fn demo() -> Scene {
    demo_file().expand()
}

fn demo_file() -> SceneFile {
    // Particle numbers: the pile 0..1000, the cloth 1000..1576, the chain
    // 1576..1587, the bead 1587.
    let (pile, cloth, links) = (1000, 24 * 24, 10);
    let chain = pile + cloth;
    let bead = chain + links + 1;
    SceneFile {
        generators: vec![
            // The pile: 10 × 10 × 10 spheres of radius 0.25, starting just
            // above the ball (top at y = 2.5) and the capsule, so that no
            // sphere starts inside a collider; it pours around both.
            Generator::Block {
                name: Some("pile".into()),
                min: DVec3::new(1.0, 2.8, 1.0),
                counts: UVec3::splat(10),
                spacing: 0.52,
                radius: Some(0.25),
                inv_mass: 1.0,
                jitter: DVec3::ZERO,
                seed: 0,
                count: None,
            },
            // The cloth above it (the pile's top is at y = 7.73): radius
            // 0.1, spacing 0.25 (not touching at rest).
            Generator::Cloth {
                name: Some("cloth".into()),
                origin: DVec3::new(0.5, 8.3, 0.5),
                u: DVec3::new(0.25, 0.0, 0.0),
                v: DVec3::new(0.0, 0.0, 0.25),
                counts: [24, 24],
                radius: Some(0.1),
                inv_mass: 4.0,
                shear: true,
            },
            // A chain hanging from an anchor in a corner.
            Generator::Rope {
                name: Some("chain".into()),
                start: DVec3::new(6.5, 8.0, 6.5),
                end: DVec3::new(6.5, 5.5, 6.5),
                links,
                radius: Some(0.1),
                inv_mass: 1.0,
                pin_start: false,
            },
            // A bead on a horizontal circle above the cloth.
            Generator::Particles {
                name: Some("bead".into()),
                positions: vec![DVec3::new(5.5, 9.5, 3.5)],
                velocities: vec![DVec3::new(0.0, 0.0, 2.0)],
                radius: Attribute::Uniform(0.15),
                inv_mass: Attribute::Uniform(1.0),
            },
        ],
        anchors: vec![Anchor {
            particle: chain,
            point: DVec3::new(6.5, 8.25, 6.5),
            distance: None,
        }],
        guides: vec![Guide {
            particle: bead,
            shape: GuideShape::Circle {
                center: DVec3::new(3.5, 9.5, 3.5),
                normal: DVec3::Y,
                radius: 2.0,
            },
            distance: 0.0,
        }],
        colliders: shapes(vec![
            Collider::Box {
                min: DVec3::ZERO,
                max: DVec3::new(7.0, 12.0, 7.0),
                side: Side::Inside,
            },
            Collider::Sphere {
                center: DVec3::new(3.5, 1.5, 3.5),
                radius: 1.0,
                side: Side::Outside,
            },
            Collider::Capsule {
                a: DVec3::new(0.0, 1.0, 5.8),
                b: DVec3::new(7.0, 1.0, 5.8),
                radius: 0.3,
            },
        ]),
        forces: Forces {
            damping: 0.999,
            ..Forces::default()
        },
        collisions: contacts(GridStrategy::Auto),
        // No counts: the library chooses them (docs/MODEL.md §4.6), as it
        // does for a user's scene without a solver section.
        solver: Solver::default(),
        ..SceneFile::default()
    }
}

/// The built-in scenes of the `particula` program, by name, with a
/// one-line description: [`builtin`] builds one.
pub const BUILTINS: [(&str, &str); 7] = [
    ("demo", "1 000 spheres pouring onto a ball and a capsule in a box, a cloth falling on them, a chain on an anchor, a bead on a circle (every stage)"),
    ("cloth_sphere", "a 32 × 32 cloth draping over a solid ball onto the floor"),
    ("rope_bridge", "a plank bridge of two sagging ropes pinned at both ends, with balls dropped on it"),
    ("hourglass", "1 000 grains running through the neck of an hourglass of pinned wall particles"),
    ("bead_wire", "eight beads sliding and colliding on a vertical circular wire"),
    ("pendulum_chain", "five chains released from horizontal, swinging into each other"),
    ("granular_box", "4 096 spheres settling in a box (the benchmark pile)"),
];

/// The built-in scene `name` (see [`BUILTINS`]), or `None`.
pub fn builtin(name: &str) -> Option<Scene> {
    builtin_file(name).map(SceneFile::expand)
}

/// The built-in scene `name` as a scene file (what `particula scenes
/// --write` writes), or `None`.
pub fn builtin_file(name: &str) -> Option<SceneFile> {
    Some(match name {
        "demo" => demo_file(),
        "cloth_sphere" => cloth_sphere_file(32),
        "rope_bridge" => rope_bridge_file(24),
        "hourglass" => hourglass_file(1000),
        "bead_wire" => bead_wire_file(8),
        "pendulum_chain" => pendulum_chain_file(5, 16),
        "granular_box" => granular_box_file(4096, GridStrategy::SortedCells),
        _ => return None,
    })
}

/// A cloth of `n × n` particles (radius 0.04, 0.1 apart, structural and
/// shear bars) 1.6 m above the floor, falling onto a solid ball of radius
/// 0.6 and draping over it onto the floor; cloth–cloth contacts on
/// (SortedCells). 60 Hz, 2 substeps, 12 iterations, default order.
pub fn cloth_sphere(n: u32) -> Scene {
    cloth_sphere_file(n).expand()
}

fn cloth_sphere_file(n: u32) -> SceneFile {
    let side = 0.1 * (n.max(2) - 1) as f64;
    SceneFile {
        generators: vec![Generator::Cloth {
            name: Some("cloth".into()),
            origin: DVec3::new(-side / 2.0, 1.6, -side / 2.0),
            u: DVec3::new(0.1, 0.0, 0.0),
            v: DVec3::new(0.0, 0.0, 0.1),
            counts: [n, n],
            radius: Some(0.04),
            inv_mass: 1.0,
            shear: true,
        }],
        colliders: shapes(vec![
            Collider::Sphere {
                center: DVec3::new(0.0, 0.6, 0.0),
                radius: 0.6,
                side: Side::Outside,
            },
            floor(),
        ]),
        forces: Forces {
            damping: 0.995,
            ..Forces::default()
        },
        collisions: contacts(GridStrategy::SortedCells),
        solver: solver(2, 12),
        ..SceneFile::default()
    }
}

/// A rope bridge: a deck of `links + 1` × 6 particles (radius 0.08, 1 m
/// wide) spanning 4 m between pinned end rows and sagging 0.4 m (a
/// parabola), held by bars along, across and diagonally; six balls (radius
/// 0.15, twice as heavy) dropped on it from about 1 m. Contacts on
/// (LinkedCells), 60 Hz, 2 substeps, 16 iterations, default order.
pub fn rope_bridge(links: u32) -> Scene {
    rope_bridge_file(links).expand()
}

fn rope_bridge_file(links: u32) -> SceneFile {
    let links = links.max(2);
    let (span, sag, width, across) = (4.0, 0.4, 1.0, 6u32);
    let id = |i: u32, j: u32| j * (links + 1) + i;
    let mut deck = Vec::new();
    for j in 0..across {
        for i in 0..=links {
            let t = i as f64 / links as f64;
            let y = 2.0 - sag * (1.0 - (2.0 * t - 1.0).powi(2));
            let z = width * j as f64 / (across - 1) as f64;
            deck.push(DVec3::new(span * t, y, z));
        }
    }
    let mut bars = Vec::new();
    let mut bar = |a, b| bars.push(Bar { a, b, length: None });
    let mut ends = Vec::new();
    for j in 0..across {
        for i in 0..=links {
            if i < links {
                bar(id(i, j), id(i + 1, j));
            }
            if j + 1 < across {
                bar(id(i, j), id(i, j + 1));
                if i < links {
                    bar(id(i, j), id(i + 1, j + 1));
                }
            }
        }
        ends.extend([id(0, j), id(links, j)]);
    }
    let balls = (0..6)
        .map(|k| {
            let x = 0.9 + 0.45 * k as f64;
            let z = 0.3 + 0.4 * (k % 2) as f64;
            DVec3::new(x, 2.6 + 0.2 * k as f64, z)
        })
        .collect();
    SceneFile {
        generators: vec![
            particles("deck", deck, 0.08, 1.0),
            particles("balls", balls, 0.15, 0.5),
        ],
        pin: vec![Selector::Where(crate::scene_file::Select {
            indices: Some(ends),
            ..Default::default()
        })],
        bars,
        colliders: shapes(vec![floor()]),
        forces: Forces {
            damping: 0.995,
            ..Forces::default()
        },
        collisions: contacts(GridStrategy::LinkedCells),
        solver: solver(2, 16),
        ..SceneFile::default()
    }
}

/// A granular hourglass: two cones of pinned wall particles (radius 0.07,
/// rings 0.15 apart) meeting at a neck of radius 0.3, closed below by the
/// floor; `grains` grains of radius 0.06 fill the upper bulb and run
/// through the neck. Contacts on (SortedCells), 60 Hz, 4 substeps, 4
/// iterations, default order.
pub fn hourglass(grains: u32) -> Scene {
    hourglass_file(grains).expand()
}

fn hourglass_file(grains: u32) -> SceneFile {
    let (neck, slope, half) = (0.3, 0.6, 1.5);
    // The wall's profile: radius neck + slope·|y| around the y axis, the
    // neck at y = half above the floor.
    let wall = |y: f64| neck + slope * (y - half).abs();
    let mut walls = Vec::new();
    let mut y = 0.0;
    while y <= 2.0 * half + 0.6 + 1e-9 {
        // Wall particles of radius 0.07 at most 0.15 apart: they do not
        // overlap, and the holes between them (radius < 0.04) hold grains.
        let r = wall(y) + 0.07;
        let count = ((std::f64::consts::TAU * r) / 0.15).ceil() as u32;
        for k in 0..count {
            let a = std::f64::consts::TAU * (k as f64 + 0.5 * (y / 0.15).round()) / count as f64;
            walls.push(DVec3::new(r * a.cos(), y, r * a.sin()));
        }
        y += 0.15;
    }
    // Grains on a lattice inside the upper cone, from just above the neck.
    let spacing = 0.125;
    let mut rng = SplitMix64::new(0x0a55);
    let mut fill = Vec::new();
    let mut y = half + 0.35;
    'fill: while y < 2.0 * half + 0.5 {
        let r = wall(y) - 0.08;
        let m = (r / spacing).floor() as i32;
        for i in -m..=m {
            for k in -m..=m {
                let (x, z) = (i as f64 * spacing, k as f64 * spacing);
                if x * x + z * z > r * r {
                    continue;
                }
                if fill.len() == grains as usize {
                    break 'fill;
                }
                let j = DVec3::new(rng.range(-0.005, 0.005), 0.0, rng.range(-0.005, 0.005));
                fill.push(DVec3::new(x, y, z) + j);
            }
        }
        y += spacing;
    }
    SceneFile {
        generators: vec![
            particles("walls", walls, 0.07, 0.0),
            particles("grains", fill, 0.06, 1.0),
        ],
        colliders: shapes(vec![floor()]),
        collisions: contacts(GridStrategy::SortedCells),
        solver: solver(4, 4),
        ..SceneFile::default()
    }
}

/// `beads` beads (radius 0.1) on a vertical circular wire of radius 1,
/// started over its upper half: they slide down under gravity and collide
/// with each other on the wire (guides and contacts). 60 Hz, 4 substeps, 8
/// iterations, default order.
pub fn bead_wire(beads: u32) -> Scene {
    bead_wire_file(beads).expand()
}

fn bead_wire_file(beads: u32) -> SceneFile {
    let center = DVec3::new(0.0, 1.2, 0.0);
    let positions = (0..beads)
        .map(|k| {
            let a = std::f64::consts::PI
                * (0.1 + 0.8 * k as f64 / beads.max(2).saturating_sub(1) as f64);
            center + DVec3::new(a.cos(), a.sin(), 0.0)
        })
        .collect();
    let guides = (0..beads)
        .map(|k| Guide {
            particle: k,
            shape: GuideShape::Circle {
                center,
                normal: DVec3::Z,
                radius: 1.0,
            },
            distance: 0.0,
        })
        .collect();
    SceneFile {
        generators: vec![particles("beads", positions, 0.1, 1.0)],
        guides,
        collisions: contacts(GridStrategy::LinkedCells),
        solver: solver(4, 8),
        ..SceneFile::default()
    }
}

/// `chains` chains of `links` links (0.1 m, radius 0.045), each pinned at
/// its top end 0.2 m from the next and released from horizontal, so they
/// swing down and into each other (bars and contacts). 60 Hz, 2 substeps,
/// 16 iterations, default order.
pub fn pendulum_chain(chains: u32, links: u32) -> Scene {
    pendulum_chain_file(chains, links).expand()
}

fn pendulum_chain_file(chains: u32, links: u32) -> SceneFile {
    let generators = (0..chains)
        .map(|c| {
            let z = 0.2 * c as f64;
            let dir = if c % 2 == 0 { 1.0 } else { -1.0 };
            let start = DVec3::new(0.0, 2.0, z);
            Generator::Rope {
                name: Some(format!("chain{c}")),
                start,
                end: start + DVec3::new(dir * 0.1 * links as f64, 0.0, 0.0),
                links,
                radius: Some(0.045),
                inv_mass: 1.0,
                pin_start: true,
            }
        })
        .collect();
    SceneFile {
        generators,
        colliders: shapes(vec![floor()]),
        collisions: contacts(GridStrategy::LinkedCells),
        solver: solver(2, 16),
        ..SceneFile::default()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn builtins_validate_and_have_their_stages() {
        for (name, _) in BUILTINS {
            let s = builtin(name).unwrap_or_else(|| panic!("{name} is listed"));
            let p = s.validate().unwrap_or_else(|e| panic!("{name}: {e}"));
            assert!(
                p.stages().has(crate::Stage::Contacts),
                "{name} has contacts"
            );
        }
        assert!(builtin("no_such_scene").is_none());
        let has = |name: &str, stage| {
            builtin(name)
                .unwrap()
                .validate()
                .unwrap()
                .stages()
                .has(stage)
        };
        assert!(has("rope_bridge", crate::Stage::Bars));
        assert!(has("bead_wire", crate::Stage::Guides));
        assert!(has("cloth_sphere", crate::Stage::Colliders));
        let h = hourglass(1000);
        assert_eq!(h.particles.inv_mass.get(0), 0.0, "walls are pinned");
        let grains = (0..h.len()).filter(|&i| h.particles.inv_mass.get(i) > 0.0);
        assert_eq!(grains.count(), 1000);
    }

    #[test]
    fn standard_scenes_validate() {
        for s in [
            granular_box(1000, GridStrategy::SortedCells),
            granular_box(7, GridStrategy::LinkedCells),
            cloth(8),
            rope(20, 16),
            demo(),
        ] {
            s.validate().unwrap();
        }
        assert_eq!(granular_box(1234, GridStrategy::MultiCell).len(), 1234);
        assert_eq!(cloth(8).len(), 64);
        let d = demo().validate().unwrap();
        assert_eq!(d.stages().iter().count(), 7, "the demo uses every stage");
    }
}
