//! Solver state at a chosen precision, built from a [`Plan`]: shared by the
//! CPU backends so they start from bit-identical data.

use crate::plan::Plan;
use crate::real::{Real, Vector};
use crate::scene::{Attribute, Collider, ConvertPrecision, GuideShape, Order};

pub use colliders::{collide_run, InsideBox};

mod colliders;

/// The map between state slots and user indices of a backend's state:
/// the identity unless the grid keeps the state in cell order
/// ([`crate::cells::Grid::slots`]).
#[derive(Clone, Copy, Debug, Default)]
pub struct Slots<'a> {
    /// Slot → user index (`None`: the identity).
    pub user_of: Option<&'a [u32]>,
    /// User index → slot (`None`: the identity).
    pub slot_of: Option<&'a [u32]>,
}

impl Slots<'_> {
    /// The slot holding user particle `user`.
    #[inline]
    pub fn slot(self, user: u32) -> usize {
        self.slot_of
            .map_or(user as usize, |s| s[user as usize] as usize)
    }
    /// The user index of slot `slot`.
    #[inline]
    pub fn user(self, slot: usize) -> u32 {
        self.user_of.map_or(slot as u32, |u| u[slot])
    }
}

/// Per-particle state: structure of arrays.
#[derive(Clone, Debug)]
pub struct State<R: Real> {
    /// Positions x_t.
    pub x: Vec<R::V>,
    /// Displacements d = x_t − x_{t−h} (docs/MODEL.md §1).
    pub disp: Vec<R::V>,
    /// Radii (stored once when uniform).
    pub radius: Attribute<R>,
    /// Inverse masses (stored once when uniform); 0 = pinned.
    pub inv_mass: Attribute<R>,
    /// The solver origin (docs/MODEL.md §7.1): `x` holds positions minus
    /// this point; [`State::read`] adds it back.
    pub origin: glam::DVec3,
}

impl<R: Real> State<R> {
    /// Initial state of a plan: `d = v·h` for initial velocity v (docs/MODEL.md §1).
    pub fn new(plan: &Plan) -> Self {
        let p = &plan.scene().particles;
        let h = plan.h();
        let origin = plan.origin();
        // x − origin is exact in f64 (docs/MODEL.md §7.1); one rounding to R.
        let x = p
            .positions
            .iter()
            .map(|v| R::V::from_dvec3(*v - origin))
            .collect();
        let d = if p.velocities.is_empty() {
            vec![R::V::ZERO; p.len()]
        } else {
            p.velocities
                .iter()
                .enumerate()
                .map(|(i, v)| {
                    // Pinned particles do not move, whatever velocity is given.
                    if p.inv_mass.get(i) == 0.0 {
                        R::V::ZERO
                    } else {
                        R::V::from_dvec3(*v * h)
                    }
                })
                .collect()
        };
        State {
            x,
            disp: d,
            radius: p.radius.map(R::from_f64),
            inv_mass: p.inv_mass.map(R::from_f64),
            origin,
        }
    }

    /// Number of particles.
    pub fn len(&self) -> usize {
        self.x.len()
    }

    /// True when empty.
    pub fn is_empty(&self) -> bool {
        self.x.is_empty()
    }

    /// Moves particles to kinematic targets (already checked with
    /// [`crate::backend::check_kinematic`]; user indices, mapped to state
    /// slots by `slots`): each displacement becomes the move, so contacts
    /// and metrics see the velocity.
    pub fn apply_kinematic(&mut self, targets: &[(u32, glam::DVec3)], slots: Slots) {
        for &(i, p) in targets {
            let k = slots.slot(i);
            let new = R::V::from_dvec3(p - self.origin);
            self.disp[k] = new - self.x[k];
            self.x[k] = new;
        }
    }

    /// Writes positions (`displacements` false; the origin added back) or
    /// displacements in the user's order into `out` (length checked by the
    /// caller).
    pub fn read(&self, displacements: bool, slots: Slots, out: &mut [glam::DVec3]) {
        let (src, shift) = if displacements {
            (&self.disp, glam::DVec3::ZERO)
        } else {
            (&self.x, self.origin)
        };
        for (user, o) in out.iter_mut().enumerate() {
            *o = src[slots.slot(user as u32)].to_dvec3() + shift;
        }
    }

    /// Replaces positions and displacements from the user's order (already
    /// checked with [`crate::validate::check_state`]), the inverse of
    /// [`State::read`]: slot `slots.slot(i)` gets particle `i`. Values read
    /// from a state of the same precision convert back exactly when the
    /// solver origin is zero; with a shifted origin (docs/MODEL.md §7.1),
    /// `(x + o) − o` is exact in f64 unless x is far below o's spacing.
    pub fn write(&mut self, x: &[glam::DVec3], d: &[glam::DVec3], slots: Slots) {
        for (user, (xi, di)) in x.iter().zip(d).enumerate() {
            let k = slots.slot(user as u32);
            // Relative to the solver origin, as in `new` (docs/MODEL.md §7.1).
            self.x[k] = R::V::from_dvec3(*xi - self.origin);
            self.disp[k] = R::V::from_dvec3(*di);
        }
    }

    /// Bytes held by the particle state (x, d and the attributes).
    pub fn bytes(&self) -> usize {
        std::mem::size_of_val(self.x.as_slice())
            + std::mem::size_of_val(self.disp.as_slice())
            + self.radius.bytes()
            + self.inv_mass.bytes()
    }
}

/// A bar resolved to the solver precision.
#[derive(Clone, Copy, Debug)]
pub struct SolverBar<R: Real> {
    /// First particle.
    pub a: u32,
    /// Second particle.
    pub b: u32,
    /// Rest length.
    pub rest: R,
}

impl<R: Real> SolverBar<R> {
    /// The bar's corrections `(Δx_a, Δx_b)` for end positions `xa`, `xb`
    /// and inverse masses `wa`, `wb`: the equality pair projection of
    /// docs/MODEL.md §3 ([`crate::math::pair_corrections`]); `None` when
    /// both ends are pinned.
    #[inline]
    pub fn corrections(&self, xa: R::V, xb: R::V, wa: R, wb: R) -> Option<(R::V, R::V)> {
        crate::math::pair_corrections(
            crate::math::PairKind::Bar,
            crate::math::PairEnd::new(xa, wa, self.a),
            crate::math::PairEnd::new(xb, wb, self.b),
            self.rest,
        )
    }
}

/// An anchor resolved to the solver precision.
#[derive(Clone, Copy, Debug)]
pub struct SolverAnchor<R: Real> {
    /// The particle.
    pub particle: u32,
    /// The fixed point.
    pub point: R::V,
    /// Distance kept.
    pub distance: R,
}

/// A guide resolved to the solver precision.
#[derive(Clone, Debug)]
pub struct SolverGuide<R: Real> {
    /// The particle.
    pub particle: u32,
    /// The shape.
    pub shape: GuideShape<R::V>,
    /// Distance kept.
    pub distance: R,
}

/// Everything constant during a run, resolved to the solver precision.
#[derive(Clone, Debug)]
pub struct Model<R: Real> {
    /// Bars.
    pub bars: Vec<SolverBar<R>>,
    /// Anchors.
    pub anchors: Vec<SolverAnchor<R>>,
    /// Guides.
    pub guides: Vec<SolverGuide<R>>,
    /// Colliders.
    pub colliders: Vec<Collider<R::V>>,
    /// a·h² per substep (docs/MODEL.md §2).
    pub accel_h2: R::V,
    /// Damping per substep δ_h = δ^(h/dt) (docs/MODEL.md §2).
    pub damping: R,
    /// Jacobi relaxation factor ω.
    pub omega: R,
    /// Constraint averaging in Jacobi stages.
    pub averaging: bool,
    /// Relaxation order.
    pub order: Order,
    /// Iterations per substep.
    pub iterations: u32,
    /// Substeps per step.
    pub substeps: u32,
    /// Grid cell edge, when there is a grid.
    pub cell: Option<R>,
    /// The largest separating displacement a contact pass may leave per
    /// substep: the scene's maximum depenetration speed × h, +∞ without one
    /// (docs/MODEL.md §4.5).
    pub max_separation: R,
    /// Friction of particle–particle contacts (docs/MODEL.md §3.2), the
    /// scene's material; `None` without: the frictionless code runs, bit
    /// for bit as before.
    pub friction: Option<crate::math::Friction<R>>,
    /// Friction of each collider's contacts, by collider index: its own
    /// material's or the scene's ([`crate::Scene::collider_material`]).
    /// Empty when no collider has friction, so frictionless colliders run
    /// their frictionless code ([`collide_particle_with`]).
    pub collider_friction: Vec<Option<crate::math::Friction<R>>>,
    /// Restitution coefficient e of each collider's contacts, by collider
    /// index (its own material's or the scene's; docs/MODEL.md §3.3).
    pub collider_restitution: Vec<R>,
}

impl<R: Real> Model<R> {
    /// Resolves a plan.
    pub fn new(plan: &Plan) -> Self {
        let s = plan.scene();
        let h = plan.h();
        let origin = plan.origin();
        Model {
            bars: s
                .bars
                .iter()
                .zip(plan.bar_rest())
                .map(|(b, &rest)| SolverBar {
                    a: b.a,
                    b: b.b,
                    rest: R::from_f64(rest),
                })
                .collect(),
            anchors: s
                .anchors
                .iter()
                .zip(plan.anchor_distance())
                .map(|(a, &d)| SolverAnchor {
                    particle: a.particle,
                    point: R::V::from_dvec3(a.point - origin),
                    distance: R::from_f64(d),
                })
                .collect(),
            guides: s
                .guides
                .iter()
                .map(|g| SolverGuide {
                    particle: g.particle,
                    shape: g.shape.convert_from(origin),
                    distance: R::from_f64(g.distance),
                })
                .collect(),
            colliders: s.colliders.iter().map(|c| c.convert_from(origin)).collect(),
            accel_h2: R::V::from_dvec3(s.forces.gravity * (h * h)),
            damping: R::from_f64(plan.damping_per_substep()),
            omega: R::from_f64(s.solver.omega),
            averaging: s.solver.averaging,
            order: plan.order(),
            iterations: plan.iterations(),
            substeps: plan.substeps(),
            cell: plan.cell_size().map(R::from_f64),
            max_separation: R::from_f64(
                s.collisions
                    .max_depenetration_speed
                    .map_or(f64::INFINITY, |v| v * h),
            ),
            friction: crate::math::Friction::of(&s.material),
            collider_friction: collider_friction(s),
            collider_restitution: (0..s.colliders.len())
                .map(|k| R::from_f64(s.collider_material(k).restitution))
                .collect(),
        }
    }

    /// Bar endpoints as pairs (for colouring and adjacency).
    pub fn bar_pairs(&self) -> Vec<(u32, u32)> {
        self.bars.iter().map(|b| (b.a, b.b)).collect()
    }

    /// The Jacobi scale for a particle whose summed correction came from
    /// `count` constraints: ω / count with averaging (Macklin et al. 2014, docs/MODEL.md §4.3,
    /// constraint averaging), ω without.
    #[inline]
    pub fn jacobi_scale(&self, count: u32) -> R {
        if self.averaging && count > 1 {
            self.omega / R::from_f64(count as f64)
        } else {
            self.omega
        }
    }
}

/// Integrates every free particle over one substep (docs/MODEL.md §2, displacement
/// form): the serial loop; parallel backends call [`crate::math::integrate`]
/// per particle the same way.
pub fn integrate_all<R: Real>(state: &mut State<R>, model: &Model<R>) {
    let State {
        x,
        disp: d,
        inv_mass,
        ..
    } = state;
    for i in 0..x.len() {
        if inv_mass.get(i) > R::ZERO {
            crate::math::integrate(&mut x[i], &mut d[i], model.accel_h2, model.damping);
        }
    }
}

/// The friction of each collider of `s` ([`Model::collider_friction`]):
/// empty when none has any.
fn collider_friction<R: Real>(s: &crate::Scene) -> Vec<Option<crate::math::Friction<R>>> {
    let f: Vec<_> = (0..s.colliders.len())
        .map(|k| crate::math::Friction::of(s.collider_material(k)))
        .collect();
    if f.iter().all(Option::is_none) {
        Vec::new()
    } else {
        f
    }
}

/// Applies every collider (docs/MODEL.md §6.3) to every free slot `i`
/// with `active(i)`, in place, serially; `user(i)` is the slot's user
/// index (it seeds the coincident fallback normal). [`collide_run`] on
/// the whole state.
pub fn collide_all<R: Real>(
    state: &mut State<R>,
    model: &Model<R>,
    user: impl Fn(usize) -> u32,
    active: impl Fn(usize) -> bool,
) {
    let State {
        x,
        disp,
        radius,
        inv_mass,
        ..
    } = state;
    collide_run((x, disp), 0, (radius, inv_mass), model, user, active);
}

/// Applies every collider to particle `i` in order (in place), adding each
/// correction to its displacement too (docs/MODEL.md §3). Colliders act on one
/// particle each, so this is the same in every order and every backend.
#[inline]
pub fn collide_particle<R: Real>(
    x: &mut R::V,
    d: &mut R::V,
    r: R,
    colliders: &[Collider<R::V>],
    i: u32,
) {
    collide_particle_with(x, d, r, colliders, i, &[])
}

/// [`collide_particle`] with friction (docs/MODEL.md §3.2, (E12b)): after
/// collider `k`'s correction, the friction correction of the particle's
/// slip against it ([`crate::math::collider_friction`]) with coefficients
/// `friction[k]` ([`Model::collider_friction`]). Where that is `None` or
/// past the end (`&[]`: no collider has friction) the arithmetic is
/// [`collide_particle`]'s, the frictionless model.
#[inline]
pub fn collide_particle_with<R: Real>(
    x: &mut R::V,
    d: &mut R::V,
    r: R,
    colliders: &[Collider<R::V>],
    i: u32,
    friction: &[Option<crate::math::Friction<R>>],
) {
    for (k, c) in colliders.iter().enumerate() {
        collide_one(x, d, r, c, i, friction.get(k).copied().flatten());
    }
}

/// One collider's correction of particle `i` (in place, added to its
/// displacement too), then, with `friction`, the friction correction of
/// its slip against it (docs/MODEL.md §6.3, §3.2 (E12b)): the step of
/// [`collide_particle_with`] and of [`collide_run`]'s general loop.
#[inline]
pub(crate) fn collide_one<R: Real>(
    x: &mut R::V,
    d: &mut R::V,
    r: R,
    c: &Collider<R::V>,
    i: u32,
    friction: Option<crate::math::Friction<R>>,
) {
    let dx = crate::math::collider_correction(*x, r, c, i);
    *x += dx;
    *d += dx;
    if let Some(f) = friction {
        let fx = crate::math::collider_friction(*d, dx, f);
        *x += fx;
        *d += fx;
    }
}
