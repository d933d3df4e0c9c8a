//! A live stability watch: fed the state of a running backend every few
//! steps, it says the moment a run stops being physical — a NaN or
//! infinity, a blow-up (a speed beyond the scene's free-fall bound, or
//! energy gained beyond what the start and rounding allow), a collapse (a
//! contact deeper than a radius), or boiling (a pile that should come to
//! rest keeps moving without losing energy) — with
//! the step, what was seen and what to change. It classifies with the same
//! [`Stability`] as a measured run ([`crate::metrics::run_measured`]) and
//! builds on its [`Tracker`], so the figures are the same.
//!
//! A passive scene with zero restitution (docs/MODEL.md §3.1, §6.3) only
//! loses energy to its contacts and damping; energy and speed beyond those
//! bounds come from the solver (too few substeps for the stack depth, a
//! Jacobi pass over-correcting), never from the physics.
//!
//! ```
//! use particula_core::{scenes, watch::Watch, Stability};
//! let plan = scenes::rope(10, 8).validate().unwrap();
//! let mut w = Watch::new(&plan).unwrap();
//! // Feed it the state read back from any backend after some steps, e.g.
//! // `w.observe(&mut *backend, steps)?`; here the unchanged start:
//! let x = plan.scene().particles.positions.clone();
//! let d = vec![particula_core::glam::DVec3::ZERO; x.len()];
//! assert!(w.add(10, 10.0 * plan.h(), &x, &d).unwrap().is_none());
//! assert_eq!(w.stability(), Stability::Stable);
//! ```

use crate::metrics::{Stability, Summary, Tracker};
use crate::plan::{Plan, SceneError};
use crate::scene::Precision;
use crate::{Backend, BackendError};
use glam::DVec3;
use std::fmt;

/// Simulated seconds a should-rest scene must keep moving above the boiling
/// speed, without losing energy, to be called [`Stability::Boiling`]: a
/// settling pile of zero restitution loses energy at every impact
/// (docs/MODEL.md §6.3), so over half a second — many collision times of a
/// grain falling its own radius, √(2r/g) ≈ 0.1 s at r = 5 cm — it must
/// lose some; one that gains energy for that long is driven by the solver.
pub const BOIL_WINDOW: f64 = 0.5;

/// Overlap / smaller radius beyond which a run is a
/// [`Stability::Collapse`] (unless it started so): the centre of the
/// smaller particle is inside the other, where the pair projection
/// (docs/MODEL.md §3) may push them through each other rather than apart.
pub const COLLAPSE_PENETRATION: f64 = 1.0;

/// What the watch saw, the step it saw it, and what to change.
#[derive(Clone, Debug, PartialEq)]
pub struct Event {
    /// Steps since the watch started at which the state was seen (the end
    /// of the `step` call that produced it).
    pub step: u64,
    /// Simulated time since the watch started (s).
    pub time: f64,
    /// How the run is unstable (never [`Stability::Stable`]).
    pub stability: Stability,
    /// What was measured against which bound.
    pub detail: String,
    /// The substep count advised instead of the scene's.
    pub substeps: u32,
}

impl Event {
    /// What to change, in the scene file's terms (`solver.substeps`); a
    /// program prints its own flags from [`Event::substeps`].
    pub fn advice(&self) -> String {
        format!(
            "add substeps: solver.substeps = {} (or a smaller dt)",
            self.substeps
        )
    }
}

impl fmt::Display for Event {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{} at step {} (t = {:.3} s): {}; {}",
            self.stability.name(),
            self.step,
            self.time,
            self.detail,
            self.advice()
        )
    }
}

/// The live watch over one run; see the module documentation. Its energy
/// bound is for a passive scene: pinned particles moved by
/// [`Backend::set_kinematic`] do work on the others, which it would call a
/// blow-up.
#[derive(Clone, Debug)]
pub struct Watch {
    plan: Plan,
    tracker: Tracker,
    should_rest: bool,
    energy_allowance: f64,
    /// Start of the current boiling window: time and energy per unit mass.
    window: Option<(f64, f64)>,
    event: Option<Event>,
    t0: Option<f64>,
}

impl Watch {
    /// A watch over a run of `plan` from its initial state.
    pub fn new(plan: &Plan) -> Result<Self, SceneError> {
        let tracker = Tracker::new(plan, false)?;
        Ok(Self::with_tracker(plan, tracker))
    }

    /// A watch over a run of `plan` from the state `backend` holds now (a
    /// resumed run's); simulated time counts from the backend's time now.
    /// `plan` is the caller's copy of the plan the backend was created
    /// with (a backend keeps only its settings).
    pub fn start(backend: &mut dyn Backend, plan: &Plan) -> Result<Self, BackendError> {
        let plan = backend.settings().resolve(plan)?;
        let (x, d) = backend.read_state()?;
        let tracker = Tracker::from_state(&plan, false, &x, &d)?;
        let mut w = Self::with_tracker(&plan, tracker);
        w.t0 = Some(backend.time());
        Ok(w)
    }

    fn with_tracker(plan: &Plan, tracker: Tracker) -> Self {
        let s = plan.scene();
        let g = s.forces.gravity.length();
        let m0 = tracker.initial();
        let p = &s.particles;
        let (rmin, rmax) = (0..p.len())
            .map(|i| p.radius.get(i))
            .fold((f64::INFINITY, 0.0f64), |(a, b), r| (a.min(r), b.max(r)));
        let extent = crate::metrics::extent(s, &s.particles.positions);
        // The largest initial constraint violation (m): an overlap, a
        // particle inside a collider, a stretched bar, a misplaced anchor.
        // Projecting it out in one substep moves a particle by that much,
        // which Verlet turns into a speed of depth / h (docs/MODEL.md §2).
        let rest = plan.bar_rest().iter().fold(0.0f64, |a, r| a.max(*r));
        let depth = (m0.penetration_max * rmax)
            .max(m0.collider_violation_max)
            .max(m0.bar_strain_max * rest.max(1.0))
            .max(m0.anchor_error_max)
            .max(m0.guide_error_max);
        let h = plan.h();
        let layers = if rmin.is_finite() && rmin > 0.0 {
            extent / (2.0 * rmin)
        } else {
            1.0
        };
        let eps = match s.solver.precision {
            Precision::F32 => f32::EPSILON as f64,
            Precision::F64 => f64::EPSILON,
        };
        // Energy per unit mass a passive run may gain (J/kg): lifting the
        // mean particle by one diameter (a pile reshuffling its top layer),
        // plus resolving the initial violations — lifting every layer of a
        // stack by the depth and the burst ½ (depth / h)² they give — plus
        // the rounding of the stored positions, g · extent · ε per
        // particle, far exceeded (×64) so rounding is never a blow-up.
        let energy_allowance = g * (2.0 * rmax + layers * depth)
            + 0.5 * (depth / h).powi(2)
            + 64.0 * eps * (g * extent + m0.max_speed.powi(2))
            + 1e-12;
        Watch {
            plan: plan.clone(),
            tracker,
            should_rest: should_rest(plan),
            energy_allowance,
            window: None,
            event: None,
            t0: None,
        }
    }

    /// Energy per unit free mass (J/kg) a run may gain before it is a
    /// [`Stability::BlowUp`].
    pub fn energy_allowance(&self) -> f64 {
        self.energy_allowance
    }

    /// The speed (m/s) beyond which a run is a [`Stability::BlowUp`]
    /// ([`Tracker::speed_limit`]).
    pub fn speed_limit(&self) -> f64 {
        self.tracker.speed_limit()
    }

    /// Whether the watch expects this scene to come to rest (and so can
    /// call it [`Stability::Boiling`]): see [`should_rest`].
    pub fn should_rest(&self) -> bool {
        self.should_rest
    }

    /// Reads the state of `backend` (`steps` steps since the watch started)
    /// and adds it: [`Watch::add`].
    pub fn observe(
        &mut self,
        backend: &mut dyn Backend,
        steps: u64,
    ) -> Result<Option<Event>, BackendError> {
        let (x, d) = backend.read_state()?;
        let t0 = *self.t0.get_or_insert(0.0);
        Ok(self.add(steps, backend.time() - t0, &x, &d)?)
    }

    /// Adds the state after `step` steps, at simulated time `t` (s) since
    /// the start. Returns the event when this state is the first unstable
    /// one (later states keep the first classification).
    pub fn add(
        &mut self,
        step: u64,
        t: f64,
        x: &[DVec3],
        d: &[DVec3],
    ) -> Result<Option<Event>, SceneError> {
        self.tracker.add(&self.plan, t, x, d, None)?;
        if self.event.is_some() {
            return Ok(None);
        }
        let s = self.tracker.summary();
        let found = match s.stability {
            Stability::NonFinite => Some((
                Stability::NonFinite,
                "a position or displacement became NaN or infinite".to_string(),
            )),
            Stability::BlowUp => Some((
                Stability::BlowUp,
                format!(
                    "a particle moves at {:.3e} m/s, beyond the scene's free-fall bound {:.3e} m/s",
                    s.max_speed,
                    self.tracker.speed_limit()
                ),
            )),
            _ if s.energy_drift > self.energy_allowance => Some((
                Stability::BlowUp,
                format!(
                    "energy rose by {:.3e} J/kg, beyond the {:.3e} J/kg the start and rounding allow",
                    s.energy_drift, self.energy_allowance
                ),
            )),
            _ if s.penetration_max > COLLAPSE_PENETRATION
                && s.penetration_max > self.tracker.initial().penetration_max =>
            {
                Some((
                    Stability::Collapse,
                    format!(
                        "a contact overlaps by {:.0} % of the smaller radius: particles pass through each other",
                        100.0 * s.penetration_max
                    ),
                ))
            }
            _ => self.boiling(t, x, d),
        };
        Ok(found.map(|(stability, detail)| {
            let now = self.plan.substeps().max(1);
            let factor = if stability == Stability::Boiling {
                2
            } else {
                4
            };
            let e = Event {
                step,
                time: t,
                stability,
                detail,
                substeps: now.saturating_mul(factor),
            };
            self.event = Some(e.clone());
            e
        }))
    }

    /// The boiling check of one state: RMS speed above
    /// [`Tracker::boil_speed`], not a coherent motion (a slide or a fall:
    /// the mean velocity is under half the RMS speed), and no energy lost
    /// over [`BOIL_WINDOW`].
    fn boiling(&mut self, t: f64, x: &[DVec3], d: &[DVec3]) -> Option<(Stability, String)> {
        if !self.should_rest {
            return None;
        }
        let _ = x;
        let p = &self.plan.scene().particles;
        let h = self.plan.h();
        let (mut mass, mut mom, mut ke) = (0.0, DVec3::ZERO, 0.0);
        for (i, di) in d.iter().enumerate() {
            let w = p.inv_mass.get(i);
            if w > 0.0 {
                let v = *di / h;
                mass += 1.0 / w;
                mom += v / w;
                ke += v.length_squared() / w;
            }
        }
        if mass <= 0.0 {
            return None;
        }
        let rms = (ke / mass).sqrt();
        let mean = (mom / mass).length();
        let energy = self.tracker.summary().energy_drift;
        if rms <= self.tracker.boil_speed() || mean > 0.5 * rms {
            self.window = None;
            return None;
        }
        let (t_start, e_start) = *self.window.get_or_insert((t, energy));
        if t - t_start < BOIL_WINDOW {
            return None;
        }
        if energy >= e_start {
            Some((
                Stability::Boiling,
                format!(
                    "the pile still moves at an RMS speed of {rms:.3e} m/s (at rest below {:.3e} m/s) and gained {:.3e} J/kg over the last {:.2} s",
                    self.tracker.boil_speed(),
                    energy - e_start,
                    t - t_start
                ),
            ))
        } else {
            // It lost energy: settling. Start a new window here.
            self.window = Some((t, energy));
            None
        }
    }

    /// The classification so far.
    pub fn stability(&self) -> Stability {
        self.event
            .as_ref()
            .map_or(Stability::Stable, |e| e.stability)
    }

    /// The first unstable state seen, if any.
    pub fn event(&self) -> Option<&Event> {
        self.event.as_ref()
    }

    /// The figures over the states added so far, with the watch's
    /// classification.
    pub fn summary(&self) -> Summary {
        let mut s = self.tracker.summary().clone();
        s.stability = self.stability();
        s
    }
}

/// Whether a scene should come to rest: gravity, something to rest on (a
/// collider), and nothing that swings or slides by design (no bars,
/// anchors or guides). Only such scenes can boil.
pub fn should_rest(plan: &Plan) -> bool {
    let s = plan.scene();
    s.forces.gravity.length() > 0.0
        && !s.colliders.is_empty()
        && s.bars.is_empty()
        && s.anchors.is_empty()
        && s.guides.is_empty()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::metrics::run_tests::pair;
    use crate::SceneBuilder;

    #[test]
    fn energy_beyond_the_allowance_is_a_blow_up_with_advice() {
        let plan = pair();
        let mut w = Watch::new(&plan).unwrap();
        let g = 9.81;
        // Both particles lifted by a height whose work per kg is just
        // under, then just over, the allowance.
        let lift = |k: f64| -> Vec<DVec3> {
            plan.scene()
                .particles
                .positions
                .iter()
                .map(|p| *p + DVec3::Y * k)
                .collect()
        };
        let below = 0.99 * w.energy_allowance() / g;
        let zero = [DVec3::ZERO; 2];
        assert!(w.add(1, plan.h(), &lift(below), &zero).unwrap().is_none());
        assert_eq!(w.stability(), Stability::Stable);
        let above = 1.01 * w.energy_allowance() / g;
        let e = w
            .add(2, 2.0 * plan.h(), &lift(above), &zero)
            .unwrap()
            .unwrap();
        assert_eq!(e.stability, Stability::BlowUp);
        assert_eq!(e.step, 2);
        assert!(e.detail.contains("energy"), "{e}");
        assert_eq!(e.substeps, 4 * plan.substeps());
        assert!(e.to_string().contains("add substeps"), "{e}");
        // The first event stays.
        assert!(w
            .add(3, 3.0 * plan.h(), &lift(0.0), &zero)
            .unwrap()
            .is_none());
        assert_eq!(w.event().unwrap().step, 2);
    }

    #[test]
    fn a_contact_deeper_than_a_radius_is_a_collapse() {
        let mut b = SceneBuilder::new();
        b.collisions(crate::GridStrategy::SortedCells);
        b.particle(DVec3::ZERO, 0.1, 1.0);
        b.particle(DVec3::new(0.5, 0.0, 0.0), 0.1, 1.0);
        let plan = b.build().validate().unwrap();
        let mut w = Watch::new(&plan).unwrap();
        let zero = [DVec3::ZERO; 2];
        // Overlap 0.2 − 0.11 = 0.09: 90 % of a radius, deep but not through.
        let x = [DVec3::ZERO, DVec3::new(0.11, 0.0, 0.0)];
        assert!(w.add(1, 0.1, &x, &zero).unwrap().is_none());
        // 0.2 − 0.09 = 0.11: 110 %, a centre inside the other particle.
        let x = [DVec3::ZERO, DVec3::new(0.09, 0.0, 0.0)];
        let e = w.add(2, 0.2, &x, &zero).unwrap().unwrap();
        assert_eq!((e.stability, e.step), (Stability::Collapse, 2));
    }

    #[test]
    fn nan_is_reported_the_step_it_appears() {
        let plan = pair();
        let mut w = Watch::new(&plan).unwrap();
        let x = plan.scene().particles.positions.clone();
        let zero = [DVec3::ZERO; 2];
        assert!(w.add(5, 0.1, &x, &zero).unwrap().is_none());
        let e = w
            .add(6, 0.2, &[DVec3::splat(f64::NAN); 2], &zero)
            .unwrap()
            .unwrap();
        assert_eq!((e.stability, e.step), (Stability::NonFinite, 6));
    }

    /// Two grains on a floor.
    fn floor_pair() -> Plan {
        let mut b = SceneBuilder::new();
        b.particle(DVec3::new(0.0, 0.1, 0.0), 0.1, 1.0);
        b.particle(DVec3::new(1.0, 0.1, 0.0), 0.1, 1.0);
        b.collider(crate::Collider::Plane {
            point: DVec3::ZERO,
            normal: DVec3::Y,
        });
        b.build().validate().unwrap()
    }

    #[test]
    fn a_pile_moving_without_losing_energy_boils_a_settling_one_does_not() {
        let plan = floor_pair();
        let h = plan.h();
        let x = plan.scene().particles.positions.clone();
        let w0 = Watch::new(&plan).unwrap();
        assert!(w0.should_rest());
        let v = 2.0 * w0.tracker.boil_speed();
        // Opposite velocities (no mean motion), kept for longer than the
        // window: boiling, reported once the window is full.
        let d = [DVec3::X * v * h, -DVec3::X * v * h];
        let mut w = w0.clone();
        let mut seen = None;
        for k in 0..=20u64 {
            let t = k as f64 * 0.05;
            if let Some(e) = w.add(k, t, &x, &d).unwrap() {
                seen = Some(e);
                break;
            }
        }
        let e = seen.expect("boiling reported");
        assert_eq!(e.stability, Stability::Boiling);
        assert!(e.time >= BOIL_WINDOW && e.time < BOIL_WINDOW + 0.1, "{e}");
        // The same speeds, slowing down (losing energy): settling, stable.
        let mut w = w0.clone();
        for k in 0..=20u64 {
            let f = 1.0 - 0.01 * k as f64;
            let d = [DVec3::X * v * f * h, -DVec3::X * v * f * h];
            assert!(w.add(k, k as f64 * 0.05, &x, &d).unwrap().is_none());
        }
        // The same speed in one direction (a slide): not boiling.
        let mut w = w0;
        let d = [DVec3::X * v * h, DVec3::X * v * h];
        for k in 0..=20u64 {
            assert!(w.add(k, k as f64 * 0.05, &x, &d).unwrap().is_none());
        }
        assert_eq!(w.stability(), Stability::Stable);
    }
}
