//! [`MassSums`]: the sums of a state that need every particle's mass, and
//! the NaN-carrying maximum every metric folds with ([`max_nan`]); shared by
//! [`crate::metrics`] and the backends' [`crate::Backend::mass_sums`].

use crate::error::{check_len, SceneError};
use crate::plan::Plan;
use glam::DVec3;

/// The larger of `a` and `b`, NaN when either is NaN: the maximum every
/// metric here folds with, so a state containing NaN never reads as a
/// small value (`f64::max` returns the other operand and would drop it).
#[inline]
pub fn max_nan(a: f64, b: f64) -> f64 {
    if a.is_nan() || b.is_nan() {
        f64::NAN
    } else {
        a.max(b)
    }
}

/// The sums of a state over its free particles that need every particle's
/// mass ([`crate::Metrics::kinetic`], [`crate::Metrics::potential`], [`crate::Metrics::momentum`],
/// [`crate::Metrics::max_speed`]), added particle by particle in the user's order
/// ([`MassSums::add`]): [`crate::measure`] adds them so, and so does a backend
/// asked for them ([`crate::Backend::mass_sums`]; particula-mpi gathers
/// its ranks' particles in user order first), so both give the same bits
/// for the same state and masses.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct MassSums {
    /// Kinetic energy Σ ½ m |d/h|² (J), as [`crate::Metrics::kinetic`].
    pub kinetic: f64,
    /// Potential energy Σ −m g·(x − d/2) (J), as [`crate::Metrics::potential`].
    pub potential: f64,
    /// Momentum Σ m d/h (kg·m/s), as [`crate::Metrics::momentum`].
    pub momentum: DVec3,
    /// Largest speed |d| / h (m/s) of a free particle, as [`crate::Metrics::max_speed`].
    pub max_speed: f64,
}

impl MassSums {
    /// Adds a particle of inverse mass `w` (skipped when pinned, w = 0) at
    /// position `x` with displacement `d`, substep `h`, under `gravity`.
    #[inline]
    pub fn add(&mut self, w: f64, x: DVec3, d: DVec3, h: f64, gravity: DVec3) {
        if w > 0.0 {
            let mass = 1.0 / w;
            let v = d / h;
            self.kinetic += 0.5 * mass * v.length_squared();
            // At t − h/2, the time of the velocity d/h (docs/MODEL.md §2.3).
            self.potential -= mass * gravity.dot(x - 0.5 * d);
            self.momentum += v * mass;
            self.max_speed = max_nan(self.max_speed, v.length());
        }
    }

    /// The kinetic plus the potential energy.
    pub fn energy(&self) -> f64 {
        self.kinetic + self.potential
    }

    /// The sums of the state `x`, `d` of `plan` (lengths checked as
    /// [`crate::measure`] checks them).
    pub fn of(plan: &Plan, x: &[DVec3], d: &[DVec3]) -> Result<MassSums, SceneError> {
        check_len("positions", x.len(), plan.len())?;
        check_len("displacements", d.len(), plan.len())?;
        let s = plan.scene();
        let (h, g) = (plan.h(), s.forces.gravity);
        let mut sums = MassSums::default();
        for i in 0..plan.len() {
            sums.add(s.particles.inv_mass.get(i), x[i], d[i], h, g);
        }
        Ok(sums)
    }
}
