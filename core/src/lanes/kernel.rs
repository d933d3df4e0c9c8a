//! The lane kernels of [`super::LanePass`] (docs/MODEL.md §5.4): the
//! counts c_i and the gather with the apply fused, [`LANES`] candidates of
//! a merged range at a time, written once as portable code and compiled
//! again through `multiversion` for AVX-512 and AVX2.

use super::friction::{term, Fric};
use super::runs::coincident_terms;
use super::{at, reduce, Col, Divisor, LanePass, Out, LANES};
use crate::math::contact_displacement;
use crate::real::{Real, Vector};
use crate::schedule::PassCounts;
use multiversion::multiversion;
use std::ops::Range;

#[multiversion(targets("x86_64+avx512f+avx512vl+avx512bw+avx512dq", "x86_64+avx2+fma",))]
pub(super) fn count_dispatched<R: Real, A: Col<R>, B: Col<R>>(
    p: &LanePass<'_, R>,
    range: Range<usize>,
    x: &[R::V],
    out: &mut [R],
    rad: A,
    w: B,
) {
    count_body(p, range, x, out, rad, w)
}

#[multiversion(targets("x86_64+avx512f+avx512vl+avx512bw+avx512dq", "x86_64+avx2+fma",))]
pub(super) fn gather_dispatched<R: Real, C: Divisor<R>, A: Col<R>, B: Col<R>, F: Fric<R>>(
    p: &LanePass<'_, R>,
    range: Range<usize>,
    cf: (C, F),
    out: Out<'_, R::V>,
    rad: A,
    w: B,
) -> PassCounts {
    gather_body(p, range, cf, out, rad, w)
}

/// Lane numbers, for the masks (32-bit, the width of the f32 lanes).
const IOTA: [i32; LANES] = [0, 1, 2, 3, 4, 5, 6, 7];

#[inline(always)]
pub(super) fn count_body<R: Real, A: Col<R>, B: Col<R>>(
    p: &LanePass<'_, R>,
    range: Range<usize>,
    x: &[R::V],
    out: &mut [R],
    rad: A,
    w: B,
) {
    let (xs, ys, zs, slots) = (p.x, p.y, p.z, p.rows.slot.as_slice());
    for (o, i) in out.iter_mut().zip(range) {
        let (xi, yi, zi) = (x[i].get(0), x[i].get(1), x[i].get(2));
        let (ri, wi, me) = (rad.one(i), w.one(i), i as u32);
        let mut c = [0u32; LANES];
        for &(s0, s1) in &p.ranges[i] {
            let (mut s, s1) = (s0 as usize, s1 as usize);
            while s < s1 {
                let end = (s1 - s) as i32;
                let (xj, yj, zj, sl) = (at(xs, s), at(ys, s), at(zs, s), at(slots, s));
                let (rj, wj) = (rad.lanes(s), w.lanes(s));
                for l in 0..LANES {
                    let (dx, dy, dz) = (xj[l] - xi, yj[l] - yi, zj[l] - zi);
                    // The operands of Vector::dot: (x² + y²) + z².
                    let l2 = dx * dx + dy * dy + dz * dz;
                    let rest = ri + rj[l];
                    let hit = (IOTA[l] < end)
                        & (sl[l] != me)
                        & (l2 < rest * rest)
                        & (wi + wj[l] > R::ZERO);
                    c[l] += hit as u32;
                }
                s += LANES;
            }
        }
        *o = R::from_f64(c.iter().sum::<u32>() as f64);
    }
}

#[inline(always)]
pub(super) fn gather_body<R: Real, C: Divisor<R>, A: Col<R>, B: Col<R>, F: Fric<R>>(
    p: &LanePass<'_, R>,
    range: Range<usize>,
    (cs, fr): (C, F),
    out: Out<'_, R::V>,
    rad: A,
    w: B,
) -> PassCounts {
    let (xs, ys, zs, slots) = (p.x, p.y, p.z, p.rows.slot.as_slice());
    let omega = p.omega;
    let mut pc = PassCounts::default();
    let Out { x, d, max_sep } = out;
    for (k, i) in range.enumerate() {
        let (xi, yi, zi) = (x[k].get(0), x[k].get(1), x[k].get(2));
        // The particle's own displacement of the previous iterate (friction):
        // its slot is written only after its sum, below.
        let di = d[k];
        let (ri, wi, ci, me) = (rad.one(i), w.one(i), cs.one(i), i as u32);
        let free = wi > R::ZERO;
        // ω enters each pair's numerator under averaging, the sum otherwise.
        let wi_num = if C::AVERAGING { wi * omega } else { wi };
        let (mut sx, mut sy, mut sz) = ([R::ZERO; LANES], [R::ZERO; LANES], [R::ZERO; LANES]);
        let (mut tests, mut contacts) = ([0u32; LANES], [0u32; LANES]);
        let mut extra = R::V::ZERO;
        for &(s0, s1) in &p.ranges[i] {
            let (mut s, s1) = (s0 as usize, s1 as usize);
            while s < s1 {
                let end = (s1 - s) as i32;
                let (xj, yj, zj, sl) = (at(xs, s), at(ys, s), at(zs, s), at(slots, s));
                let (rj, wj, cj) = (rad.lanes(s), w.lanes(s), cs.lanes(s));
                let dj = fr.lanes(s);
                let (mut coincident, mut hits) = (false, 0u32);
                for l in 0..LANES {
                    let (dx, dy, dz) = (xj[l] - xi, yj[l] - yi, zj[l] - zi);
                    let l2 = dx * dx + dy * dy + dz * dz;
                    let rest = ri + rj[l];
                    let ws = wi + wj[l];
                    let inside = IOTA[l] < end;
                    // Padding entries hold u32::MAX: above every slot, and
                    // masked by `inside`.
                    let up = inside & (sl[l] > me);
                    let touch = inside & (sl[l] != me) & (l2 < rest * rest) & (ws > R::ZERO);
                    tests[l] += up as u32;
                    contacts[l] += (touch & up) as u32;
                    let apart = l2 > R::TINY_L2;
                    coincident |= touch & free & !apart;
                    // docs/MODEL.md §5.4: w_i(L − L0)s / ((w_i + w_j)L),
                    // one sqrt and one division; masked lanes may divide
                    // by zero, and are selected away.
                    let len = l2.sqrt();
                    let cmax = if C::AVERAGING { ci.max(cj[l]) } else { R::ONE };
                    let f = wi_num * (len - rest) / (ws * len * cmax);
                    let on = touch & free & apart;
                    let f = if on { f } else { R::ZERO };
                    sx[l] += dx * f;
                    sy[l] += dy * f;
                    sz[l] += dz * f;
                    hits |= (on as u32) << l;
                }
                if F::ON && hits != 0 {
                    // docs/MODEL.md §3.2 (E12a), super::friction: only the
                    // touching lanes (a few of 8), each term from the same
                    // operations as above, added after its normal term.
                    let mut m = hits;
                    while m != 0 {
                        let l = m.trailing_zeros() as usize;
                        m &= m - 1;
                        let (dx, dy, dz) = (xj[l] - xi, yj[l] - yi, zj[l] - zi);
                        let l2 = dx * dx + dy * dy + dz * dz;
                        let (rest, ws) = (ri + rj[l], wi + wj[l]);
                        let cmax = if C::AVERAGING { ci.max(cj[l]) } else { R::ONE };
                        let u = [
                            di.get(0) - dj[0][l],
                            di.get(1) - dj[1][l],
                            di.get(2) - dj[2][l],
                        ];
                        let g = wi_num / (ws * cmax);
                        let lr = (l2, l2.sqrt(), rest);
                        let t = term(u, [dx, dy, dz], lr, g, fr.coefficients());
                        sx[l] += t[0];
                        sy[l] += t[1];
                        sz[l] += t[2];
                    }
                }
                if coincident {
                    let (e1, xv) = (s1.min(s + LANES), R::V::new(xi, yi, zi));
                    extra += coincident_terms(p, (i, xv, di), s..e1, (&rad, &w, &cs), fr);
                }
                s += LANES;
            }
        }
        pc.tests += tests.iter().map(|&c| c as u64).sum::<u64>();
        pc.contacts += contacts.iter().map(|&c| c as u64).sum::<u64>();
        let mut c = R::V::new(reduce(sx), reduce(sy), reduce(sz)) + extra;
        if !C::AVERAGING {
            c = c * omega;
        }
        x[k] += c;
        d[k] = contact_displacement(d[k], c, max_sep);
    }
    pc
}
