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
use crate::scene::Attribute;
use crate::schedule::{Schedule, Whole};
use crate::state::{Model, State};
use crate::{Order, Plan};
use std::ops::Range;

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
    /// Whether contacts take the order-free gather (Jacobi and coloured
    /// orders) rather than the serial sweep (Gauss–Seidel).
    gather: bool,
    /// The gather's change per slot (empty in the Gauss–Seidel order).
    change: Vec<R::V>,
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
        let gather = plan.order() != Order::GaussSeidel;
        // The gather's buffer only where contacts bounce: a stage planned for
        // a collider's own e alone (the scene's e = 0) never gathers.
        let contacts = plan.stages().has(crate::Stage::Contacts) && s.material.has_restitution();
        Some(Restitution {
            predicted: vec![R::V::ZERO; plan.len()],
            e: R::from_f64(s.material.restitution),
            threshold: R::from_f64(2.0 * s.forces.gravity.length() * h * h),
            gather,
            change: vec![R::V::ZERO; if gather && contacts { plan.len() } else { 0 }],
        })
    }

    /// Bytes held.
    pub fn bytes(&self) -> usize {
        (self.predicted.capacity() + self.change.capacity()) * std::mem::size_of::<R::V>()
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

    /// The stage on one process, all slots at once ([`Self::run_with`]
    /// with [`Whole`] and the grid's slot labels).
    pub fn run(&mut self, grid: Option<&Grid<R>>, state: &mut State<R>, model: &Model<R>) {
        let user_of = crate::cells::slots(grid).user_of;
        self.run_with(&Whole, grid, state, model, user_of);
    }

    /// The stage (docs/MODEL.md §3.3, (E12c)), written once for every CPU
    /// backend: particle–particle contacts (with a grid), then every
    /// collider on every free own slot in scene order. Contacts in the
    /// Gauss–Seidel order are one serial sweep in the grid's pair order,
    /// each change read by the next ([`Self::sweep`]); in the Jacobi and
    /// coloured orders every particle gathers its side of each of its
    /// contacts, all computed from the displacements before the stage
    /// ([`Self::gather_change`]), so any cut of the slots by `schedule` —
    /// one piece, rayon chunks, an MPI rank's own runs (whose ghosts carry
    /// their displacements and predicted displacements) — gives the same
    /// bits. `user_of` maps slots to user indices (the coincident-pair
    /// normal); `None` when they are the same.
    pub fn run_with<S: Schedule>(
        &mut self,
        schedule: &S,
        grid: Option<&Grid<R>>,
        state: &mut State<R>,
        model: &Model<R>,
        user_of: Option<&[u32]>,
    ) {
        let n = state.x.len();
        let mut change = std::mem::take(&mut self.change);
        // The contacts bounce with the scene's e; the stage may be there for
        // a collider's own material only (e = 0 here: no contact changes).
        let gathered = match grid.filter(|_| self.e != R::ZERO) {
            Some(g) if self.gather => {
                change.resize(n, R::V::ZERO);
                let st = &*state;
                schedule.run(
                    n,
                    change.as_mut_slice(),
                    |r, out, own| {
                        if own {
                            self.gather_change(g, st, user_of, r, out);
                        }
                    },
                    |_, _| (),
                    (),
                );
                true
            }
            Some(g) => {
                self.sweep(g, state, user_of);
                false
            }
            None => false,
        };
        // The gathered changes added, then each collider on the own
        // particle alone (order-free: it reads and writes slot i only).
        let State {
            x,
            disp,
            radius,
            inv_mass,
            ..
        } = state;
        let (x, radius, inv_mass) = (&*x, &*radius, &*inv_mass);
        let ch = gathered.then_some(change.as_slice());
        schedule.run(
            n,
            (disp.as_mut_slice(), ch),
            |r, (d, ch), own| {
                if !own {
                    return;
                }
                let start = r.start;
                for i in r {
                    let k = i - start;
                    if let Some(c) = ch {
                        if c[k] != R::V::ZERO {
                            d[k] += c[k];
                        }
                    }
                    let id = user_of.map_or(i as u32, |u| u[i]);
                    self.collider_particle(
                        x[i],
                        &mut d[k],
                        self.predicted[i],
                        radius,
                        inv_mass,
                        i,
                        id,
                        model,
                    );
                }
            },
            |_, _| (),
            (),
        );
        self.change = change;
    }

    /// The order-free restitution of contacts (docs/MODEL.md §3.3):
    /// writes `out[i − range.start]` = particle i's change, the sum over
    /// its candidates j in the grid's order of its side of every pair that
    /// overlaps at the predicted positions, `−n·w_i·c_ij` with
    /// `c_ij = restitution_change((p_j − p_i)·n, (d_j − d_i)·n) / (w_i + w_j)`
    /// and n the unit normal from i to j at the current centres — every
    /// term read from the displacements before the stage. Pair (j, i)
    /// gives j exactly `+n·w_j·c_ij` (n, both differences and so c are
    /// mirrored bit for bit), so each pair keeps its momentum. Pinned
    /// particles get 0.
    pub fn gather_change(
        &self,
        grid: &Grid<R>,
        state: &State<R>,
        user_of: Option<&[u32]>,
        range: Range<usize>,
        out: &mut [R::V],
    ) {
        for (o, i) in out.iter_mut().zip(range) {
            let wi = state.inv_mass.get(i);
            let mut sum = R::V::ZERO;
            if wi > R::ZERO {
                grid.for_each_candidate(i, |j| {
                    if let Some((n, c)) = self.pair_change(state, user_of, i, j) {
                        sum -= n * (wi * c);
                    }
                });
            }
            *o = sum;
        }
    }

    /// The change of pair (a, b) if the prediction violated it and it
    /// bounces: the unit normal n from a to b at the current centres and
    /// `c = Δ/(w_a + w_b)` of (E12c) (not zero), from the displacements in
    /// `state` and the predicted ones. (b, a) gives −n and the same c, bit
    /// for bit: every operand is mirrored exactly.
    #[inline]
    fn pair_change(
        &self,
        state: &State<R>,
        user_of: Option<&[u32]>,
        a: usize,
        b: usize,
    ) -> Option<(R::V, R)> {
        let State {
            x,
            disp: d,
            radius,
            inv_mass,
            ..
        } = state;
        let p = &self.predicted;
        let ws = inv_mass.get(a) + inv_mass.get(b);
        let rest = radius.get(a) + radius.get(b);
        let delta = self.predicted_x(x, d, b) - self.predicted_x(x, d, a);
        if ws <= R::ZERO || delta.length_squared() >= rest * rest {
            return None;
        }
        let id = |k: usize| user_of.map_or(k as u32, |u| u[k]);
        let (n, _) = normal_or_fallback(x[b] - x[a], id(a), id(b));
        let before = (p[b] - p[a]).dot(n);
        let after = (d[b] - d[a]).dot(n);
        let c = restitution_change(before, after, self.e, self.threshold) / ws;
        (c != R::ZERO).then_some((n, c))
    }

    /// Contacts in the Gauss–Seidel order: pairs overlapping at their
    /// predicted positions, in the grid's pair order, the relative normal
    /// displacement `(d_b − d_a)·n` set to `−e·(p_b − p_a)·n` (p the
    /// predicted displacements), the change split by inverse mass as in
    /// (E10), so momentum is kept; each change is read by the next pair.
    fn sweep(&self, grid: &Grid<R>, state: &mut State<R>, user_of: Option<&[u32]>) {
        grid.for_each_pair(|a, b| {
            if let Some((n, c)) = self.pair_change(state, user_of, a, b) {
                let (wa, wb) = (state.inv_mass.get(a), state.inv_mass.get(b));
                state.disp[a] -= n * (wa * c);
                state.disp[b] += n * (wb * c);
            }
        });
    }

    /// Each collider the predicted position of free slot `i` violated:
    /// the normal part of its displacement `d` along the collider's normal
    /// there set to `−e` times the predicted one `p`, e the collider's
    /// ([`Model::collider_restitution`]; the collider is at rest and of
    /// infinite mass). `x` is the slot's current position,
    /// `id` its user index.
    #[allow(clippy::too_many_arguments)]
    #[inline]
    fn collider_particle(
        &self,
        x: R::V,
        d: &mut R::V,
        p: R::V,
        radius: &Attribute<R>,
        inv_mass: &Attribute<R>,
        i: usize,
        id: u32,
        model: &Model<R>,
    ) {
        if inv_mass.get(i) <= R::ZERO {
            return;
        }
        let xp = x - *d + p;
        for (c, &e) in model.colliders.iter().zip(&model.collider_restitution) {
            // A collider of e = 0 is skipped: inelastic, as without the
            // stage (its own material may set 0 under a scene's e > 0).
            if e == R::ZERO {
                continue;
            }
            let cp = collider_correction(xp, radius.get(i), c, id);
            let l2 = cp.length_squared();
            if !(l2 > R::ZERO && l2.is_finite()) {
                continue;
            }
            let n = cp / l2.sqrt();
            let before = p.dot(n);
            let after = d.dot(n);
            *d += n * restitution_change(before, after, e, self.threshold);
        }
    }
}
