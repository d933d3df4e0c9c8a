//! [`Settings`]: what a backend keeps of its [`Plan`] after set-up — the
//! counts, the step, the options it resolved, the stages, the origin and
//! the facts the argument checks of [`crate::Backend`] read — without the
//! scene's per-item arrays (positions, radii, masses, bars, anchors,
//! guides). A distributed backend (particula-mpi) keeps only these, so no
//! rank holds an array over the whole scene after set-up; a caller that
//! needs the whole plan (metrics, saving, a reference run) keeps its own
//! copy and gets the plan the backend runs with [`Settings::resolve`].

use crate::error::{check_len, SceneError};
use crate::plan::{Plan, Stages};
use crate::scene::{Attribute, GridStrategy, Order, Precision};
use glam::DVec3;
use std::sync::Arc;

/// Which particles are pinned (inverse mass 0), as the kinematic check
/// ([`Settings::check_kinematic`]) reads it: the uniform inverse mass, or
/// the sorted indices of the pinned particles (as many entries as pinned
/// particles, not as particles).
#[derive(Clone, Debug, PartialEq)]
pub enum Pinned {
    /// Every particle has this inverse mass.
    Uniform(f64),
    /// Per-particle inverse masses: the pinned particles, ascending.
    Indices(Vec<u32>),
}

/// What a backend keeps of the plan it runs after set-up (see the module
/// documentation); [`crate::Backend::settings`] returns it. Made by
/// [`Plan::settings`] from a plan a backend resolved.
#[derive(Clone, Debug, PartialEq)]
pub struct Settings {
    particles: usize,
    precision: Precision,
    dt: f64,
    order: Order,
    grid: GridStrategy,
    counts: (u32, u32),
    chosen: Arc<crate::chosen::Chosen>,
    stages: Stages,
    origin: DVec3,
    gravity: DVec3,
    pinned: Pinned,
}

impl Plan {
    /// What a backend keeps of this plan after set-up ([`Settings`]).
    pub fn settings(&self) -> Settings {
        let s = self.scene();
        let pinned = match &s.particles.inv_mass {
            Attribute::Uniform(w) => Pinned::Uniform(*w),
            Attribute::PerParticle(w) => Pinned::Indices(
                (w.iter().enumerate())
                    .filter(|(_, w)| **w == 0.0)
                    .map(|(i, _)| i as u32)
                    .collect(),
            ),
        };
        Settings {
            particles: self.len(),
            precision: s.solver.precision,
            dt: s.solver.dt,
            order: self.order,
            grid: self.grid,
            counts: self.counts,
            chosen: self.chosen.clone(),
            stages: self.stages(),
            origin: self.origin(),
            gravity: s.forces.gravity,
            pinned,
        }
    }
}

impl Settings {
    /// Number of particles of the whole scene.
    pub fn len(&self) -> usize {
        self.particles
    }
    /// True for a scene without particles.
    pub fn is_empty(&self) -> bool {
        self.particles == 0
    }
    /// The state precision.
    pub fn precision(&self) -> Precision {
        self.precision
    }
    /// The base step dt (s).
    pub fn dt(&self) -> f64 {
        self.dt
    }
    /// The integration step h = dt / substeps ([`Plan::h`]).
    pub fn h(&self) -> f64 {
        self.dt / self.substeps() as f64
    }
    /// Substeps per step run ([`Plan::substeps`]).
    pub fn substeps(&self) -> u32 {
        self.counts.0
    }
    /// Relaxation iterations per substep run ([`Plan::iterations`]).
    pub fn iterations(&self) -> u32 {
        self.counts.1
    }
    /// The relaxation order run ([`Plan::order`]).
    pub fn order(&self) -> Order {
        self.order
    }
    /// The grid strategy run ([`Plan::grid`]).
    pub fn grid(&self) -> GridStrategy {
        self.grid
    }
    /// What was chosen for the counts the scene left unset ([`Plan::chosen`]).
    pub fn chosen(&self) -> &crate::chosen::Chosen {
        &self.chosen
    }
    /// The stages run ([`Plan::stages`]).
    pub fn stages(&self) -> Stages {
        self.stages
    }
    /// The solver's origin ([`Plan::origin`], docs/MODEL.md §7.1).
    pub fn origin(&self) -> DVec3 {
        self.origin
    }
    /// Gravity (m/s²), as [`crate::MassSums`]' potential energy reads it.
    pub fn gravity(&self) -> DVec3 {
        self.gravity
    }
    /// Bytes these settings hold (the struct, the pinned indices and the
    /// choice's texts): what a backend that keeps no plan holds of it.
    pub fn bytes(&self) -> usize {
        let pinned = match &self.pinned {
            Pinned::Uniform(_) => 0,
            Pinned::Indices(p) => p.capacity() * 4,
        };
        let c = &self.chosen;
        let why = |x: &Option<crate::chosen::Choice>| x.as_ref().map_or(0, |c| c.why.capacity());
        std::mem::size_of::<Self>()
            + pinned
            + std::mem::size_of::<crate::chosen::Chosen>()
            + why(&c.substeps)
            + why(&c.iterations)
            + c.needs.as_ref().map_or(0, |n| n.speed.1.capacity())
    }
    /// Which particles are pinned.
    pub fn pinned(&self) -> &Pinned {
        &self.pinned
    }

    /// The plan these settings were made from, rebuilt from the caller's
    /// copy of the plan the backend was created with: `plan` with this
    /// backend's order, grid strategy and counts (what
    /// [`crate::Capabilities::resolve`] set), sharing `plan`'s scene. A
    /// plan with another particle count is an error naming it.
    pub fn resolve(&self, plan: &Plan) -> Result<Plan, SceneError> {
        check_len("plan particles", plan.len(), self.particles)?;
        Ok(Plan {
            order: self.order,
            grid: self.grid,
            counts: self.counts,
            chosen: self.chosen.clone(),
            ..plan.clone()
        })
    }

    /// Checks kinematic targets as [`crate::validate::check_kinematic_targets`]
    /// checks them against the plan (same order of checks, same errors):
    /// `free_inv_mass(i)` gives the inverse mass of a particle these
    /// settings know to be free (per-particle masses), for the error
    /// naming it; it is called only on that error's path.
    pub fn check_kinematic(
        &self,
        targets: &[(u32, DVec3)],
        mut free_inv_mass: impl FnMut(u32) -> f64,
    ) -> Result<(), SceneError> {
        crate::validate::check_targets(self.particles, self.precision, targets, |i| {
            match &self.pinned {
                Pinned::Uniform(w) => *w,
                Pinned::Indices(p) if p.binary_search(&i).is_ok() => 0.0,
                Pinned::Indices(_) => free_inv_mass(i),
            }
        })
    }

    /// Checks a state given to [`crate::Backend::write_state`] as
    /// [`crate::validate::check_state`] checks it against the plan.
    pub fn check_state(&self, x: &[DVec3], d: &[DVec3]) -> Result<(), SceneError> {
        crate::validate::check_state_of(self.particles, self.precision, x, d)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenes;

    /// The settings' checks give the plan's errors, word for word, on
    /// per-particle and uniform masses; the resolved plan is the
    /// backend's.
    #[test]
    fn settings_check_as_the_plan_checks() {
        let mut s = scenes::rope(6, 4);
        let n = s.particles.positions.len();
        s.particles.inv_mass =
            Attribute::PerParticle((0..n).map(|i| [0.0, 1.0, 0.5, 0.0, 2.0][i % 5]).collect());
        for scene in [s, scenes::rope(6, 4)] {
            let plan = scene.validate().unwrap();
            let st = plan.settings();
            let w = |i: u32| plan.scene().particles.inv_mass.get(i as usize);
            let cases: [Vec<(u32, DVec3)>; 5] = [
                vec![(0, DVec3::ONE)],
                vec![(9, DVec3::ONE)],
                vec![(0, DVec3::ONE), (0, DVec3::ZERO)],
                vec![(0, DVec3::ONE), (2, DVec3::ONE)],
                vec![(0, DVec3::NAN)],
            ];
            for t in &cases {
                let a =
                    crate::validate::check_kinematic_targets(&plan, t).map_err(|e| e.to_string());
                let b = st.check_kinematic(t, w).map_err(|e| e.to_string());
                assert_eq!(a, b, "{t:?}");
            }
            let n = plan.len();
            let (x, d) = (vec![DVec3::ZERO; n], vec![DVec3::ZERO; n]);
            let mut bad = x.clone();
            bad[3].y = f64::INFINITY;
            for (x, d) in [(&x, &d), (&bad, &d), (&x[..n - 1].to_vec(), &d)] {
                assert_eq!(
                    crate::validate::check_state(&plan, x, d).map_err(|e| e.to_string()),
                    st.check_state(x, d).map_err(|e| e.to_string())
                );
            }
        }
        let plan = scenes::rope(6, 4).validate().unwrap();
        let ran = crate::Capabilities {
            orders: vec![Order::Jacobi],
            ..crate::Capabilities::everything("par", true)
        }
        .resolve(&plan)
        .unwrap();
        let again = ran.settings().resolve(&plan).unwrap();
        assert_eq!(again, ran);
        assert_ne!(plan.order(), ran.order());
        let other = scenes::rope(7, 4).validate().unwrap();
        assert!(ran.settings().resolve(&other).is_err());
    }
}
