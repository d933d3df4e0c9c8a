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
    s.substeps = 4;
    s.iterations = 2;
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
    s.iterations = 16;
    s.order = Order::Jacobi;
    b.build()
}

/// A rope of `links` bars, 0.1 long each, pinned at its first particle and
/// starting horizontal; 60 Hz, 1 substep, `iterations` Gauss–Seidel
/// iterations.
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
    b.solver().iterations = iterations;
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
    b.collisions(GridStrategy::LinkedCells);
    b.damping(0.999);
    let s = b.solver();
    s.substeps = 2;
    s.iterations = 8;
    b.build()
}

#[cfg(test)]
mod tests {
    use super::*;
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
