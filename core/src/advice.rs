//! Substep advice (docs/MODEL.md §4.6): how many substeps a scene's speeds
//! need so that no particle moves more than [`MAX_MOVE_FRACTION`] of its
//! radius per substep, and how far a running state is from that limit.
//!
//! Contacts and colliders are resolved at discrete instants: a particle
//! that moves less than a fraction f < 1 of its radius per substep cannot
//! carry its centre through a surface it did not touch at the previous
//! instant (a thin wall, another particle), so it cannot tunnel, and the
//! overlap found at impact is at most f·r. Faster than that, contacts can be
//! missed; this module says when, the solver does not substitute anything.

use crate::plan::{Item, Plan, SceneError};
use glam::DVec3;

/// The largest move per substep, as a fraction of the particle's own
/// radius, that [`Plan::substep_advice`] plans for: ½ bounds the overlap at
/// impact by half a radius and keeps a centre from crossing a wall of any
/// thickness (docs/MODEL.md §4.6).
pub const MAX_MOVE_FRACTION: f64 = 0.5;

/// What a plan's speeds need.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SubstepAdvice {
    /// Substeps per step that keep every free particle's move at most
    /// [`MAX_MOVE_FRACTION`] of its radius (at least 1).
    pub needed: u32,
    /// The scene's substeps.
    pub configured: u32,
    /// The particle that needs them (`None` without a free particle).
    pub particle: Option<usize>,
    /// Its speed bound (m/s): initial speed plus what gravity adds in one
    /// step, |v| + |g|·dt.
    pub speed: f64,
    /// Its radius (m).
    pub radius: f64,
}

impl SubstepAdvice {
    /// Whether the scene's substeps are enough.
    pub fn sufficient(&self) -> bool {
        self.configured >= self.needed
    }
}

/// How far a state is from the limit: the largest move per substep, as a
/// fraction of the particle's radius, and which particle.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SubstepMotion {
    /// max |d_i| / r_i over free particles (0 for none): d is the move of
    /// the last substep (docs/MODEL.md §1).
    pub max_fraction: f64,
    /// The particle with it.
    pub particle: Option<usize>,
}

impl SubstepMotion {
    /// Whether some particle moved more than [`MAX_MOVE_FRACTION`] of its
    /// radius in the last substep: contacts may have been missed.
    pub fn exceeded(&self) -> bool {
        self.max_fraction > MAX_MOVE_FRACTION
    }
}

/// Substeps so that a particle of `radius` at `speed` moves at most
/// [`MAX_MOVE_FRACTION`]·radius per substep of a step `dt`: ⌈speed·dt /
/// (f·r)⌉, at least 1, saturating at `u32::MAX`.
pub fn substeps_for(speed: f64, radius: f64, dt: f64) -> u32 {
    let s = (speed * dt / (MAX_MOVE_FRACTION * radius)).ceil();
    if s.is_nan() || s < 1.0 {
        1
    } else if s >= u32::MAX as f64 {
        u32::MAX
    } else {
        s as u32
    }
}

impl Plan {
    /// The substeps this scene's speeds need (docs/MODEL.md §4.6): for every
    /// free particle, its initial speed plus what gravity adds in one step,
    /// |v| + |g|·dt, against [`MAX_MOVE_FRACTION`] of its radius. Speeds the
    /// scene gains later (a long fall, a contact burst) are not known here:
    /// check a running state with [`Plan::substep_motion`], or ask for a
    /// known top speed with [`substeps_for`].
    pub fn substep_advice(&self) -> SubstepAdvice {
        let s = self.scene();
        let p = &s.particles;
        let dt = s.solver.dt;
        let boost = s.forces.gravity.length() * dt;
        let mut best = SubstepAdvice {
            needed: 1,
            configured: s.solver.substeps,
            particle: None,
            speed: 0.0,
            radius: 0.0,
        };
        let mut worst = -1.0f64;
        for i in 0..p.len() {
            if p.inv_mass.get(i) == 0.0 {
                continue;
            }
            let v = p.velocities.get(i).map_or(0.0, |v| v.length()) + boost;
            let r = p.radius.get(i);
            let ratio = v / r;
            if ratio > worst {
                worst = ratio;
                best.particle = Some(i);
                best.speed = v;
                best.radius = r;
                best.needed = substeps_for(v, r, dt);
            }
        }
        best
    }

    /// The largest move of the last substep, as a fraction of each free
    /// particle's radius, from displacements `d` in the user's order (as
    /// [`crate::Backend::read_displacements`] gives them).
    pub fn substep_motion(&self, d: &[DVec3]) -> Result<SubstepMotion, SceneError> {
        let p = &self.scene().particles;
        if d.len() != p.len() {
            return Err(SceneError::new(
                Item::Scene,
                None,
                "displacements",
                d.len(),
                format!("buffer length must equal the particle count {}", p.len()),
            ));
        }
        let mut m = SubstepMotion {
            max_fraction: 0.0,
            particle: None,
        };
        for (i, di) in d.iter().enumerate() {
            if p.inv_mass.get(i) == 0.0 {
                continue;
            }
            let f = di.length() / p.radius.get(i);
            // NaN counts as exceeded: it is larger than any limit.
            if f > m.max_fraction || f.is_nan() {
                m.max_fraction = if f.is_nan() { f64::INFINITY } else { f };
                m.particle = Some(i);
            }
        }
        Ok(m)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::SceneBuilder;

    #[test]
    fn advice_is_the_smallest_count_that_keeps_the_move_within_the_fraction() {
        // 10 m/s, r = 0.1, dt = 1/60 plus g·dt = 0.1635 m/s: 10.1635 / 60 /
        // 0.05 = 3.39 → 4 substeps; 3 would move 0.0565 m > 0.05 m.
        let mut b = SceneBuilder::new();
        let i = b.particle(DVec3::ZERO, 0.1, 1.0);
        b.velocity(i, DVec3::new(10.0, 0.0, 0.0));
        let plan = b.build().validate().unwrap();
        let a = plan.substep_advice();
        assert_eq!(a.needed, 4);
        assert!(!a.sufficient());
        let dt = plan.scene().solver.dt;
        assert!(a.speed * dt / 4.0 <= MAX_MOVE_FRACTION * 0.1);
        assert!(a.speed * dt / 3.0 > MAX_MOVE_FRACTION * 0.1);
    }

    #[test]
    fn motion_names_the_fastest_free_particle_and_nan_exceeds() {
        let mut b = SceneBuilder::new();
        b.particle(DVec3::ZERO, 0.1, 1.0);
        let pinned = b.particle(DVec3::X, 0.1, 1.0);
        b.pin(pinned);
        b.particle(DVec3::Y, 0.2, 1.0);
        let plan = b.build().validate().unwrap();
        let d = [
            DVec3::splat(0.01),
            DVec3::splat(9.0),
            DVec3::new(0.0, 0.15, 0.0),
        ];
        let m = plan.substep_motion(&d).unwrap();
        assert_eq!(m.particle, Some(2));
        assert!((m.max_fraction - 0.75).abs() < 1e-12 && m.exceeded());
        let m = plan
            .substep_motion(&[DVec3::NAN, DVec3::ZERO, DVec3::ZERO])
            .unwrap();
        assert!(m.exceeded());
        assert!(plan.substep_motion(&d[..2]).is_err());
    }
}
