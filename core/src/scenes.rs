//! Standard scenes shared by the demo, the tests, the conformance suite and
//! the benches, so every backend is measured on the same input.

use crate::builder::SceneBuilder;
use crate::rng::SplitMix64;
use crate::scene::*;
use glam::{DVec3, UVec3};

/// A granular box: `n` particles of radius 0.5 in a lattice
/// (spacing 1.02, a 0.01 jitter to break symmetry) over a square floor about
/// √n/… wide so the pile is a few tens of layers high, inside a box
/// collider, gravity on, particle–particle collisions with `strategy`,
/// 4 substeps at 60 Hz, 2 Jacobi iterations with averaging (the setting
/// that holds at 10⁵ particles; see the `contacts` bench).
pub fn granular_box(n: u32, strategy: GridStrategy) -> Scene {
    let r = 0.5;
    let spacing = 1.02;
    // Footprint side (in particles) ≈ n^(1/3) · 2, so the column is about
    // a quarter as high as it is wide.
    let side = ((n as f64).cbrt() * 2.0).ceil().max(1.0) as u32;
    let layers = n.div_ceil(side * side).max(1);
    let mut b = SceneBuilder::new();
    let mut rng = SplitMix64::new(0x5eed);
    let mut k = 0;
    'fill: for y in 0..layers {
        for z in 0..side {
            for x in 0..side {
                if k == n {
                    break 'fill;
                }
                let jitter = DVec3::new(rng.range(-0.01, 0.01), 0.0, rng.range(-0.01, 0.01));
                let p = DVec3::new(x as f64, y as f64, z as f64) * spacing
                    + DVec3::splat(r + 0.01)
                    + jitter;
                b.particle(p, r, 1.0);
                k += 1;
            }
        }
    }
    let width = side as f64 * spacing + 2.0 * r;
    b.collider(Collider::Box {
        min: DVec3::ZERO,
        max: DVec3::new(width, layers as f64 * spacing * 4.0 + 10.0, width),
        side: Side::Inside,
    });
    b.collisions(strategy);
    let s = b.solver();
    s.dt = 1.0 / 60.0;
    s.substeps = Some(4);
    s.iterations = Some(2);
    s.order = Order::Jacobi;
    b.build()
}

/// A cloth of `n × n` particles, 0.1 apart, hanging from its two top
/// corners (pinned), with structural and shear bars; no particle–particle
/// collisions (so no grid). 60 Hz, 1 substep, 16 Jacobi iterations.
pub fn cloth(n: u32) -> Scene {
    let mut b = SceneBuilder::new();
    let r = b.cloth(
        DVec3::new(0.0, 0.0, 0.0),
        DVec3::new(0.1, 0.0, 0.0),
        DVec3::new(0.0, 0.0, 0.1),
        n,
        n,
        0.04,
        1.0,
        true,
    );
    b.pin(r.start);
    b.pin(r.start + n - 1);
    let s = b.solver();
    s.iterations = Some(16);
    s.order = Order::Jacobi;
    b.build()
}

/// A rope of `links` bars, 0.1 long each, pinned at its first particle and
/// starting horizontal; 60 Hz, 1 substep, `iterations` iterations in the
/// default order ([`Order::Auto`]: Gauss–Seidel on the serial backend).
pub fn rope(links: u32, iterations: u32) -> Scene {
    let mut b = SceneBuilder::new();
    b.rope(
        DVec3::ZERO,
        DVec3::new(0.1 * links as f64, 0.0, 0.0),
        links,
        0.04,
        1.0,
        true,
    );
    b.solver().iterations = Some(iterations);
    b.build()
}

/// The demo of `cargo run --release`, using every stage: a 24 × 24 cloth
/// falling on a pile of 1 000 spheres in a box, around a solid ball, a
/// capsule across the box, a 10-link chain hanging from an anchor, and a
/// bead kept on a circle guide.
pub fn demo() -> Scene {
    let mut b = SceneBuilder::new();
    // The pile: 10 × 10 × 10 spheres of radius 0.25.
    b.block(
        DVec3::new(1.0, 0.3, 1.0),
        UVec3::new(10, 10, 10),
        0.52,
        0.25,
        1.0,
    );
    // The cloth above it: radius 0.1, spacing 0.25 (not touching at rest).
    b.cloth(
        DVec3::new(0.5, 7.0, 0.5),
        DVec3::new(0.25, 0.0, 0.0),
        DVec3::new(0.0, 0.0, 0.25),
        24,
        24,
        0.1,
        4.0,
        true,
    );
    // A chain hanging from an anchor in a corner.
    let chain = b.rope(
        DVec3::new(6.5, 8.0, 6.5),
        DVec3::new(6.5, 5.5, 6.5),
        10,
        0.1,
        1.0,
        false,
    );
    b.anchor(chain.start, DVec3::new(6.5, 8.25, 6.5));
    // A bead on a horizontal circle.
    let bead = b.particle(DVec3::new(5.5, 6.0, 3.5), 0.15, 1.0);
    b.velocity(bead, DVec3::new(0.0, 0.0, 2.0));
    b.guide(
        bead,
        GuideShape::Circle {
            center: DVec3::new(3.5, 6.0, 3.5),
            normal: DVec3::Y,
            radius: 2.0,
        },
        0.0,
    );
    b.collider(Collider::Box {
        min: DVec3::ZERO,
        max: DVec3::new(7.0, 12.0, 7.0),
        side: Side::Inside,
    });
    b.collider(Collider::Sphere {
        center: DVec3::new(3.5, 3.5, 3.5),
        radius: 1.0,
        side: Side::Outside,
    });
    b.collider(Collider::Capsule {
        a: DVec3::new(0.0, 1.0, 5.8),
        b: DVec3::new(7.0, 1.0, 5.8),
        radius: 0.3,
    });
    b.collisions(GridStrategy::Auto);
    b.damping(0.999);
    let s = b.solver();
    s.substeps = Some(2);
    s.iterations = Some(8);
    b.build()
}

/// The built-in scenes of the `particula` program, by name, with a
/// one-line description: [`builtin`] builds one.
pub const BUILTINS: [(&str, &str); 7] = [
    ("demo", "a cloth falling on a pile of 1 000 spheres in a box, a ball, a capsule, a chain on an anchor, a bead on a circle (every stage)"),
    ("cloth_sphere", "a 32 × 32 cloth draping over a solid ball onto the floor"),
    ("rope_bridge", "a plank bridge of two sagging ropes pinned at both ends, with balls dropped on it"),
    ("hourglass", "1 000 grains running through the neck of an hourglass of pinned wall particles"),
    ("bead_wire", "eight beads sliding and colliding on a vertical circular wire"),
    ("pendulum_chain", "five chains released from horizontal, swinging into each other"),
    ("granular_box", "4 096 spheres settling in a box (the benchmark pile)"),
];

/// The built-in scene `name` (see [`BUILTINS`]), or `None`.
pub fn builtin(name: &str) -> Option<Scene> {
    Some(match name {
        "demo" => demo(),
        "cloth_sphere" => cloth_sphere(32),
        "rope_bridge" => rope_bridge(24),
        "hourglass" => hourglass(1000),
        "bead_wire" => bead_wire(8),
        "pendulum_chain" => pendulum_chain(5, 16),
        "granular_box" => granular_box(4096, GridStrategy::SortedCells),
        _ => return None,
    })
}

/// A cloth of `n × n` particles (radius 0.04, 0.1 apart, structural and
/// shear bars) 1.6 m above the floor, falling onto a solid ball of radius
/// 0.6 and draping over it onto the floor; cloth–cloth contacts on
/// (SortedCells). 60 Hz, 2 substeps, 12 iterations, default order.
pub fn cloth_sphere(n: u32) -> Scene {
    let mut b = SceneBuilder::new();
    let side = 0.1 * (n.max(2) - 1) as f64;
    b.cloth(
        DVec3::new(-side / 2.0, 1.6, -side / 2.0),
        DVec3::new(0.1, 0.0, 0.0),
        DVec3::new(0.0, 0.0, 0.1),
        n,
        n,
        0.04,
        1.0,
        true,
    );
    b.collider(Collider::Sphere {
        center: DVec3::new(0.0, 0.6, 0.0),
        radius: 0.6,
        side: Side::Outside,
    });
    b.collider(Collider::Plane {
        point: DVec3::ZERO,
        normal: DVec3::Y,
    });
    b.collisions(GridStrategy::SortedCells);
    b.damping(0.995);
    let s = b.solver();
    s.substeps = Some(2);
    s.iterations = Some(12);
    b.build()
}

/// A rope bridge: a deck of `links + 1` × 6 particles (radius 0.08, 1 m
/// wide) spanning 4 m between pinned end rows and sagging 0.4 m (a
/// parabola), held by bars along, across and diagonally; six balls (radius
/// 0.15, twice as heavy) dropped on it from about 1 m. Contacts on
/// (LinkedCells), 60 Hz, 2 substeps, 16 iterations, default order.
pub fn rope_bridge(links: u32) -> Scene {
    let links = links.max(2);
    let (span, sag, width, across) = (4.0, 0.4, 1.0, 6u32);
    let mut b = SceneBuilder::new();
    let id = |i: u32, j: u32| j * (links + 1) + i;
    for j in 0..across {
        for i in 0..=links {
            let t = i as f64 / links as f64;
            let y = 2.0 - sag * (1.0 - (2.0 * t - 1.0).powi(2));
            let z = width * j as f64 / (across - 1) as f64;
            b.particle(DVec3::new(span * t, y, z), 0.08, 1.0);
        }
    }
    for j in 0..across {
        for i in 0..=links {
            if i < links {
                b.bar(id(i, j), id(i + 1, j));
            }
            if j + 1 < across {
                b.bar(id(i, j), id(i, j + 1));
                if i < links {
                    b.bar(id(i, j), id(i + 1, j + 1));
                }
            }
        }
        b.pin(id(0, j));
        b.pin(id(links, j));
    }
    for k in 0..6 {
        let x = 0.9 + 0.45 * k as f64;
        let z = 0.3 + 0.4 * (k % 2) as f64;
        b.particle(DVec3::new(x, 2.6 + 0.2 * k as f64, z), 0.15, 0.5);
    }
    b.collider(Collider::Plane {
        point: DVec3::ZERO,
        normal: DVec3::Y,
    });
    b.collisions(GridStrategy::LinkedCells);
    b.damping(0.995);
    let s = b.solver();
    s.substeps = Some(2);
    s.iterations = Some(16);
    b.build()
}

/// A granular hourglass: two cones of pinned wall particles (radius 0.07,
/// rings 0.15 apart) meeting at a neck of radius 0.3, closed below by the
/// floor; `grains` grains of radius 0.06 fill the upper bulb and run
/// through the neck. Contacts on (SortedCells), 60 Hz, 4 substeps, 4
/// iterations, default order.
pub fn hourglass(grains: u32) -> Scene {
    let mut b = SceneBuilder::new();
    let (neck, slope, half) = (0.3, 0.6, 1.5);
    // The wall's profile: radius neck + slope·|y| around the y axis, the
    // neck at y = half above the floor.
    let wall = |y: f64| neck + slope * (y - half).abs();
    let mut y = 0.0;
    while y <= 2.0 * half + 0.6 + 1e-9 {
        // Wall particles of radius 0.07 at most 0.15 apart: they do not
        // overlap, and the holes between them (radius < 0.04) hold grains.
        let r = wall(y) + 0.07;
        let count = ((std::f64::consts::TAU * r) / 0.15).ceil() as u32;
        for k in 0..count {
            let a = std::f64::consts::TAU * (k as f64 + 0.5 * (y / 0.15).round()) / count as f64;
            b.particle(DVec3::new(r * a.cos(), y, r * a.sin()), 0.07, 0.0);
        }
        y += 0.15;
    }
    // Grains on a lattice inside the upper cone, from just above the neck.
    let spacing = 0.125;
    let mut rng = SplitMix64::new(0x0a55);
    let mut n = 0;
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
                if n == grains {
                    break 'fill;
                }
                let j = DVec3::new(rng.range(-0.005, 0.005), 0.0, rng.range(-0.005, 0.005));
                b.particle(DVec3::new(x, y, z) + j, 0.06, 1.0);
                n += 1;
            }
        }
        y += spacing;
    }
    b.collider(Collider::Plane {
        point: DVec3::ZERO,
        normal: DVec3::Y,
    });
    b.collisions(GridStrategy::SortedCells);
    let s = b.solver();
    s.substeps = Some(4);
    s.iterations = Some(4);
    b.build()
}

/// `beads` beads (radius 0.1) on a vertical circular wire of radius 1,
/// started over its upper half: they slide down under gravity and collide
/// with each other on the wire (guides and contacts). 60 Hz, 4 substeps, 8
/// iterations, default order.
pub fn bead_wire(beads: u32) -> Scene {
    let mut b = SceneBuilder::new();
    let center = DVec3::new(0.0, 1.2, 0.0);
    for k in 0..beads {
        let a =
            std::f64::consts::PI * (0.1 + 0.8 * k as f64 / beads.max(2).saturating_sub(1) as f64);
        let p = b.particle(center + DVec3::new(a.cos(), a.sin(), 0.0), 0.1, 1.0);
        b.guide(
            p,
            GuideShape::Circle {
                center,
                normal: DVec3::Z,
                radius: 1.0,
            },
            0.0,
        );
    }
    b.collisions(GridStrategy::LinkedCells);
    let s = b.solver();
    s.substeps = Some(4);
    s.iterations = Some(8);
    b.build()
}

/// `chains` chains of `links` links (0.1 m, radius 0.045), each pinned at
/// its top end 0.2 m from the next and released from horizontal, so they
/// swing down and into each other (bars and contacts). 60 Hz, 2 substeps,
/// 16 iterations, default order.
pub fn pendulum_chain(chains: u32, links: u32) -> Scene {
    let mut b = SceneBuilder::new();
    for c in 0..chains {
        let z = 0.2 * c as f64;
        let dir = if c % 2 == 0 { 1.0 } else { -1.0 };
        let start = DVec3::new(0.0, 2.0, z);
        let end = start + DVec3::new(dir * 0.1 * links as f64, 0.0, 0.0);
        b.rope(start, end, links, 0.045, 1.0, true);
    }
    b.collider(Collider::Plane {
        point: DVec3::ZERO,
        normal: DVec3::Y,
    });
    b.collisions(GridStrategy::LinkedCells);
    let s = b.solver();
    s.substeps = Some(2);
    s.iterations = Some(16);
    b.build()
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
