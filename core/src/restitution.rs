//! Restitution (docs/MODEL.md §3.3): a velocity-level correction of the
//! displacement once per substep, after the relaxation (Müller et al. 2020,
//! "Detailed Rigid Body Simulation with Extended Position Based Dynamics",
//! §3.5). [`Restitution`] keeps each particle's predicted displacement (the
//! integration's, before any projection) and sets the normal relative
//! displacement of every contact that the prediction violated to `−e` times
//! its predicted approach, when that approach was faster than 2·|g|·h.

use crate::cells::Grid;
use crate::math::{collider_correction, normal_or_fallback, restitution_change};
use crate::real::{Real, Vector};
use crate::state::{Model, State};
use crate::Plan;

/// The restitution stage's data: the coefficient, the threshold and the
/// predicted displacements of the current substep (state order).
#[derive(Clone, Debug)]
pub struct Restitution<R: Real> {
    /// Predicted displacement per slot: `d` after integration.
    pub predicted: Vec<R::V>,
    /// The coefficient e.
    e: R,
    /// The approach (a displacement per substep) above which a contact
    /// bounces: 2·|g|·h², twice what gravity adds in one substep, so a
    /// particle resting on a floor or a pile (approach g·h² per substep)
    /// stays inelastic (Müller et al. 2020 §3.5 use the same 2·|g|·h).
    threshold: R,
}

impl<R: Real> Restitution<R> {
    /// The stage of `plan`, or `None` when it has no
    /// [`crate::Stage::Restitution`].
    pub fn new(plan: &Plan) -> Option<Self> {
        if !plan.stages().has(crate::Stage::Restitution) {
            return None;
        }
        let s = plan.scene();
        let h = plan.h();
        Some(Restitution {
            predicted: vec![R::V::ZERO; plan.len()],
            e: R::from_f64(s.material.restitution),
            threshold: R::from_f64(2.0 * s.forces.gravity.length() * h * h),
        })
    }

    /// Bytes held.
    pub fn bytes(&self) -> usize {
        self.predicted.capacity() * std::mem::size_of::<R::V>()
    }

    /// Records the predicted displacements: called after integration and
    /// again after a grid build (which may reorder the state).
    pub fn save(&mut self, disp: &[R::V]) {
        self.predicted.clear();
        self.predicted.extend_from_slice(disp);
    }

    /// The predicted position of slot `i`: where integration put it,
    /// `x − d + d_pred` (d is the whole move of the substep, (E12)).
    #[inline]
    fn predicted_x(&self, x: &[R::V], d: &[R::V], i: usize) -> R::V {
        x[i] - d[i] + self.predicted[i]
    }

    /// The stage (docs/MODEL.md §3.3, (E12c)): particle–particle contacts
    /// (with a grid), in the grid's pair order, then every collider on
    /// every free slot in scene order, each with its own coefficient
    /// ([`Model::collider_restitution`]). Serial: each correction changes the
    /// displacement the next one reads, so the order is part of the
    /// result, and every CPU backend runs this one function.
    pub fn run(&self, grid: Option<&Grid<R>>, state: &mut State<R>, model: &Model<R>) {
        // The contacts bounce with the scene's e; the stage may be there for
        // a collider's own material only (e = 0 here: nothing to do).
        if let Some(g) = grid.filter(|_| self.e != R::ZERO) {
            self.contacts(g, state);
        }
        self.colliders(grid, state, model);
    }

    /// Pairs overlapping at their predicted positions: the relative normal
    /// displacement `(d_b − d_a)·n` set to `−e·(p_b − p_a)·n` (p the
    /// predicted displacements), the change split by inverse mass as in
    /// (E10), so momentum is kept.
    fn contacts(&self, grid: &Grid<R>, state: &mut State<R>) {
        let sl = grid.slots();
        let State {
            x,
            disp: d,
            radius,
            inv_mass,
            ..
        } = state;
        let p = &self.predicted;
        grid.for_each_pair(|a, b| {
            let (wa, wb) = (inv_mass.get(a), inv_mass.get(b));
            let ws = wa + wb;
            let rest = radius.get(a) + radius.get(b);
            let delta = self.predicted_x(x, d, b) - self.predicted_x(x, d, a);
            if ws <= R::ZERO || delta.length_squared() >= rest * rest {
                return;
            }
            let (n, _) = normal_or_fallback(x[b] - x[a], sl.user(a), sl.user(b));
            let before = (p[b] - p[a]).dot(n);
            let after = (d[b] - d[a]).dot(n);
            let c = restitution_change(before, after, self.e, self.threshold) / ws;
            if c != R::ZERO {
                d[a] -= n * (wa * c);
                d[b] += n * (wb * c);
            }
        });
    }

    /// Each collider the predicted position violated: the normal part of
    /// `d` along the collider's normal there set to `−e` times the
    /// predicted one, e the collider's ([`Model::collider_restitution`];
    /// the collider is at rest and of infinite mass).
    fn colliders(&self, grid: Option<&Grid<R>>, state: &mut State<R>, model: &Model<R>) {
        let sl = crate::cells::slots(grid);
        let State {
            x,
            disp: d,
            radius,
            inv_mass,
            ..
        } = state;
        for i in 0..x.len() {
            if inv_mass.get(i) <= R::ZERO {
                continue;
            }
            let xp = self.predicted_x(x, d, i);
            for (c, &e) in model.colliders.iter().zip(&model.collider_restitution) {
                // A collider of e = 0 is skipped: inelastic, as without the
                // stage (its own material may set 0 under a scene's e > 0).
                if e == R::ZERO {
                    continue;
                }
                let cp = collider_correction(xp, radius.get(i), c, sl.user(i));
                let l2 = cp.length_squared();
                if !(l2 > R::ZERO && l2.is_finite()) {
                    continue;
                }
                let n = cp / l2.sqrt();
                let before = self.predicted[i].dot(n);
                let after = d[i].dot(n);
                d[i] += n * restitution_change(before, after, e, self.threshold);
            }
        }
    }
}
