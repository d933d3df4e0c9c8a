//! Suspicious starts: a valid scene whose initial state the solver will
//! change abruptly in its first substep — coincident particles (no contact
//! normal, docs/MODEL.md §3), pairs overlapping deeply (the projection
//! pushes them apart at depth / h, docs/MODEL.md §2, §4.5), particles on the
//! wrong side of a collider (projected through it, docs/MODEL.md §6.3),
//! pinned particles overlapping each other (a contact no projection can
//! resolve: both inverse masses are 0). [`start_warnings`] lists them; it
//! never changes the scene. Warnings are not errors: a program prints them
//! (the `particula` program refuses to run with them under `--strict`).

use crate::plan::{Item, Plan, SceneError};
use std::fmt;

/// Overlap, as a fraction of the smaller radius, beyond which a pair (or a
/// particle's depth into a collider, as a fraction of its radius) is
/// suspicious: a tenth of a radius resolved in one substep is a separation
/// speed of 0.1 r / h, at r = 5 cm and h = 1/600 s already 3 m/s — the speed
/// of a fall of 45 cm, more than most scenes' grains ever reach.
pub const OVERLAP_FRACTION: f64 = 0.1;

/// Distance, as a fraction of the smaller radius, below which two particles
/// are coincident: their contact normal (x_i − x_j) / |x_i − x_j| is then
/// dominated by rounding (docs/MODEL.md §3).
pub const COINCIDENT_FRACTION: f64 = 1e-6;

/// What is suspicious.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Suspect {
    /// Two particles at (nearly) the same point.
    Coincident,
    /// Two particles overlapping by more than [`OVERLAP_FRACTION`].
    Overlap,
    /// Two pinned particles overlapping: nothing can separate them.
    PinnedOverlap,
    /// A particle on the solid side of a collider (outside an inside box,
    /// inside an obstacle) by more than [`OVERLAP_FRACTION`] of its radius.
    InCollider,
}

impl Suspect {
    /// Lower-case name (`coincident`, `overlap`, `pinned-overlap`,
    /// `in-collider`).
    pub fn name(self) -> &'static str {
        match self {
            Suspect::Coincident => "coincident",
            Suspect::Overlap => "overlap",
            Suspect::PinnedOverlap => "pinned-overlap",
            Suspect::InCollider => "in-collider",
        }
    }
}

/// One suspicious thing in a scene's initial state.
#[derive(Clone, Debug, PartialEq)]
pub struct Warning {
    /// What kind.
    pub kind: Suspect,
    /// The particle (the first of a pair).
    pub particle: u32,
    /// The other particle of a pair, or the collider's index.
    pub other: u32,
    /// Overlap / smaller radius (pairs), depth / radius (colliders), or
    /// distance / smaller radius (coincident).
    pub value: f64,
}

impl fmt::Display for Warning {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let (i, j, v) = (self.particle, self.other, 100.0 * self.value);
        match self.kind {
            Suspect::Coincident => write!(
                f,
                "particles {i} and {j} are coincident (distance {v:.2e} % of the smaller radius): their contact has no direction"
            ),
            Suspect::Overlap => write!(
                f,
                "particles {i} and {j} overlap by {v:.1} % of the smaller radius (more than {:.0} %): the first substep pushes them apart",
                100.0 * OVERLAP_FRACTION
            ),
            Suspect::PinnedOverlap => write!(
                f,
                "pinned particles {i} and {j} overlap by {v:.1} % of the smaller radius: nothing can separate them"
            ),
            Suspect::InCollider => write!(
                f,
                "particle {i} is {v:.1} % of its radius on the solid side of collider {j} (outside a container or inside an obstacle): the first substep moves it through"
            ),
        }
    }
}

/// Every suspicious thing in the initial state of `plan`, particles in
/// index order, at most `limit` of them (a scene generated wrongly may have
/// millions); the second value is how many there are in all. Pair checks
/// run only when particles collide ([`crate::Collisions::enabled`]); pairs
/// are found with [`crate::metrics::contact_pairs`].
pub fn start_warnings(plan: &Plan, limit: usize) -> Result<(Vec<Warning>, usize), SceneError> {
    let s = plan.scene();
    let p = &s.particles;
    let x = &p.positions;
    let mut out = Vec::new();
    let mut total = 0usize;
    let mut push = |w: Warning| {
        total += 1;
        if out.len() < limit {
            out.push(w);
        }
    };
    if s.collisions.enabled {
        for (i, j) in crate::metrics::contact_pairs(x, &p.radius)? {
            let (a, b) = (i as usize, j as usize);
            let rmin = p.radius.get(a).min(p.radius.get(b));
            let dist = x[a].distance(x[b]);
            let overlap = (p.radius.get(a) + p.radius.get(b) - dist) / rmin;
            let pinned = p.inv_mass.get(a) == 0.0 && p.inv_mass.get(b) == 0.0;
            let (kind, value) = if dist < COINCIDENT_FRACTION * rmin {
                (Suspect::Coincident, dist / rmin)
            } else if pinned {
                (Suspect::PinnedOverlap, overlap)
            } else if overlap > OVERLAP_FRACTION {
                (Suspect::Overlap, overlap)
            } else {
                continue;
            };
            push(Warning {
                kind,
                particle: i,
                other: j,
                value,
            });
        }
    }
    for (i, xi) in x.iter().enumerate() {
        // Colliders never move a pinned particle (docs/MODEL.md §6.3).
        if p.inv_mass.get(i) == 0.0 {
            continue;
        }
        let r = p.radius.get(i);
        for (k, c) in s.colliders.iter().enumerate() {
            let depth = crate::math::collider_correction(*xi, r, c, i as u32).length();
            if depth > OVERLAP_FRACTION * r {
                push(Warning {
                    kind: Suspect::InCollider,
                    particle: i as u32,
                    other: k as u32,
                    value: depth / r,
                });
            }
        }
    }
    Ok((out, total))
}

/// The first warning as an error (for a caller that makes warnings
/// errors), naming the particle, the field and the value.
pub fn as_error(w: &Warning) -> SceneError {
    SceneError::new(
        Item::Particle,
        Some(w.particle as usize),
        "positions",
        w.value,
        w.to_string(),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Collider, GridStrategy, SceneBuilder, Side};
    use glam::DVec3;

    #[test]
    fn each_suspicious_start_is_named_and_a_clean_one_is_not() {
        let mut b = SceneBuilder::new();
        b.collisions(GridStrategy::SortedCells);
        let r = 0.1;
        // 0, 1: touching exactly (fine). 2, 3: overlapping by 20 % of r.
        // 4, 5: coincident. 6, 7: pinned, overlapping 5 %. 8: outside the box.
        b.particle(DVec3::new(0.0, 0.5, 0.0), r, 1.0);
        b.particle(DVec3::new(0.2, 0.5, 0.0), r, 1.0);
        b.particle(DVec3::new(0.0, 0.5, 1.0), r, 1.0);
        b.particle(DVec3::new(0.18, 0.5, 1.0), r, 1.0);
        b.particle(DVec3::new(0.0, 0.5, 2.0), r, 1.0);
        b.particle(DVec3::new(0.0, 0.5, 2.0), r, 1.0);
        let a = b.particle(DVec3::new(0.0, 0.5, 3.0), r, 1.0);
        let c = b.particle(DVec3::new(0.195, 0.5, 3.0), r, 1.0);
        b.pin(a).pin(c);
        b.particle(DVec3::new(0.0, 0.5, 9.0), r, 1.0);
        b.collider(Collider::Box {
            min: DVec3::splat(-1.0),
            max: DVec3::new(1.0, 1.0, 4.0),
            side: Side::Inside,
        });
        let plan = b.build().validate().unwrap();
        let (w, total) = start_warnings(&plan, 100).unwrap();
        let kinds: Vec<(Suspect, u32, u32)> =
            w.iter().map(|w| (w.kind, w.particle, w.other)).collect();
        assert_eq!(
            kinds,
            vec![
                (Suspect::Overlap, 2, 3),
                (Suspect::Coincident, 4, 5),
                (Suspect::PinnedOverlap, 6, 7),
                (Suspect::InCollider, 8, 0),
            ]
        );
        assert_eq!(total, 4);
        assert!((w[0].value - 0.2).abs() < 1e-9, "{}", w[0]);
        assert!(w[3].to_string().contains("collider 0"), "{}", w[3]);
        // The limit keeps the count.
        let (w, total) = start_warnings(&plan, 1).unwrap();
        assert_eq!((w.len(), total), (1, 4));
        // An overlap just under the fraction is not suspicious.
        let mut b = SceneBuilder::new();
        b.collisions(GridStrategy::SortedCells);
        b.particle(DVec3::ZERO, r, 1.0);
        b.particle(
            DVec3::new(0.2 - 0.99 * OVERLAP_FRACTION * r, 0.0, 0.0),
            r,
            1.0,
        );
        let (w, _) = start_warnings(&b.build().validate().unwrap(), 100).unwrap();
        assert!(w.is_empty(), "{w:?}");
    }
}
