//! The collider stage over a run of slots (docs/MODEL.md §6.3, with the
//! collider friction of §3.2 (E12b)): what every CPU backend runs, on its
//! whole state (serial), its chunks (rayon) or its rank's pieces (MPI).

use super::{collide_one, Model};
use crate::real::{Real, Vector};
use crate::scene::{Attribute, Collider};
use crate::Side;

/// Applies every collider, in scene order, to every free slot of a run,
/// in place: `x`, `d` are the slots `off .. off + x.len()` of the state
/// (`radius`, `inv_mass` indexed by slot), `user(i)` is slot i's user index
/// (it seeds the coincident fallback normal), and only slots with
/// `active(i)` are moved.
///
/// Colliders act on one particle each, so the loop runs collider by
/// collider over the run — per particle the same corrections in the same
/// order as [`super::collide_particle_with`], bit for bit — with each
/// collider's shape matched once per run instead of once per particle, and
/// an inside box with one radius for all (the granular box's walls) clamped
/// by [`InsideBox`] from bounds computed once.
pub fn collide_run<R: Real>(
    (x, d): (&mut [R::V], &mut [R::V]),
    off: usize,
    (radius, inv_mass): (&Attribute<R>, &Attribute<R>),
    model: &Model<R>,
    user: impl Fn(usize) -> u32,
    active: impl Fn(usize) -> bool,
) {
    let free = |i: usize| active(i) && inv_mass.get(i) > R::ZERO;
    for (k, c) in model.colliders.iter().enumerate() {
        let friction = model.collider_friction.get(k).copied().flatten();
        let run = x.iter_mut().zip(d.iter_mut()).enumerate();
        match (c, friction, radius) {
            (
                Collider::Box {
                    min,
                    max,
                    side: Side::Inside,
                },
                None,
                Attribute::Uniform(r),
            ) => {
                let b = InsideBox::new(*min, *max, *r);
                for (i, (x, d)) in run {
                    if free(off + i) {
                        let dx = b.target(*x) - *x;
                        *x += dx;
                        *d += dx;
                    }
                }
            }
            _ => {
                for (i, (x, d)) in run {
                    let s = off + i;
                    if free(s) {
                        collide_one(x, d, radius.get(s), c, user(s), friction);
                    }
                }
            }
        }
    }
}

/// An inside box for particles of one radius r: per axis the interval
/// [min + r, max − r] the centre is clamped into, or the mid-plane where
/// the box is thinner than the particle — the operations of
/// [`crate::math::collider_correction`]'s inside box (docs/MODEL.md §6.3), with the
/// bounds, which do not depend on the particle, computed once.
#[derive(Clone, Copy, Debug)]
pub struct InsideBox<V: Vector> {
    lo: V,
    hi: V,
    mid: V,
    fits: [bool; 3],
}

impl<V: Vector> InsideBox<V> {
    /// The box `min`–`max` for particles of radius `r`.
    pub fn new(min: V, max: V, r: V::S) -> Self {
        let two = V::S::ONE + V::S::ONE;
        let (lo, hi) = (
            V::new(min.get(0) + r, min.get(1) + r, min.get(2) + r),
            V::new(max.get(0) - r, max.get(1) - r, max.get(2) - r),
        );
        let mid = |a: usize| (min.get(a) + max.get(a)) / two;
        InsideBox {
            lo,
            hi,
            mid: V::new(mid(0), mid(1), mid(2)),
            fits: [0, 1, 2].map(|a| lo.get(a) <= hi.get(a)),
        }
    }

    /// Where the centre `x` is held: each coordinate clamped into its
    /// interval. Written as two compare-and-selects rather than the general
    /// form's `max(lo).min(hi)` (IEEE maxNum/minNum, several instructions
    /// each without AVX-512): the same value for every x — a NaN
    /// coordinate goes to lo, as maxNum sends it (the stage's x and d are
    /// NaN either way, through `target − x`) — except possibly the sign of
    /// a zero, which `target − x` and `x + (target − x)` then erase (lo =
    /// min + r is never −0 for r > 0), so the stage's x and d keep the
    /// general form's bits (tests/collide_run.rs checks both).
    #[inline(always)]
    pub fn target(&self, x: V) -> V {
        let axis = |a: usize| {
            if self.fits[a] {
                let (v, lo, hi) = (x.get(a), self.lo.get(a), self.hi.get(a));
                let v = if v >= lo { v } else { lo };
                if v > hi {
                    hi
                } else {
                    v
                }
            } else {
                self.mid.get(a)
            }
        };
        V::new(axis(0), axis(1), axis(2))
    }
}
