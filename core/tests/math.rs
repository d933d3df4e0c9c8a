//! Exact checks of the per-particle math every CPU backend shares
//! (`particula_core::math`), written to kill the mutants `cargo mutants
//! --file core/src/math.rs` found surviving core's own tests (see
//! conformance/README.md, "Mutation testing"): each value below is exact in
//! binary floating point, so each check is an equality.

use glam::DVec3;
use particula_core::math::{
    coincident_normal, contact_displacement, integrate, normal_or_fallback, pair_correction_a,
    pair_corrections, point_correction, PairEnd, PairKind,
};

/// docs/MODEL.md §2: `d ← δ·d + a·h²; x ← x + d`, with δ = 0.5 and values
/// whose products and sums are exact.
#[test]
fn integrate_is_the_displacement_form_step() {
    let (mut x, mut d) = (DVec3::new(1.0, 1.0, 1.0), DVec3::new(2.0, -4.0, 8.0));
    integrate(&mut x, &mut d, DVec3::new(0.0, -1.0, 0.0), 0.5);
    assert_eq!(d, DVec3::new(1.0, -3.0, 4.0));
    assert_eq!(x, DVec3::new(2.0, -2.0, 5.0));
    // A second step carries the new d: d = 0.5·(1, −3, 4) + (0, −1, 0).
    integrate(&mut x, &mut d, DVec3::new(0.0, -1.0, 0.0), 0.5);
    assert_eq!(d, DVec3::new(0.5, -2.5, 2.0));
    assert_eq!(x, DVec3::new(2.5, -4.5, 7.0));
}

/// docs/MODEL.md §3 and §4.5: the correction enters d in full without a
/// limit; with one, only the separating component along the correction is
/// cut to `max_sep`, an approach is cancelled in full, tangential motion
/// kept, and a zero correction changes nothing.
#[test]
fn contact_displacement_adds_and_limits_only_separation() {
    let (d, c) = (DVec3::new(1.0, 0.0, 0.0), DVec3::new(0.0, 2.0, 0.0));
    // No limit: exactly d + c.
    assert_eq!(
        contact_displacement(d, c, f64::INFINITY),
        DVec3::new(1.0, 2.0, 0.0)
    );
    // Limit 0.5 per substep: the separating 2 along c is cut to 0.5, the
    // tangential 1 along x is kept.
    assert_eq!(contact_displacement(d, c, 0.5), DVec3::new(1.0, 0.5, 0.0));
    // Below the limit nothing is cut: d = (0, −3, 0) approaching, c = +2:
    // the sum −1 along c is an approach, kept as is.
    let approach = DVec3::new(0.0, -3.0, 0.0);
    assert_eq!(
        contact_displacement(approach, c, 0.5),
        DVec3::new(0.0, -1.0, 0.0)
    );
    // A zero correction with a limit returns d unchanged (no NaN normal).
    assert_eq!(contact_displacement(d, DVec3::ZERO, 0.5), d);
}

fn end(x: DVec3, w: f64, index: u32) -> PairEnd<DVec3> {
    PairEnd { x, w, index }
}

/// docs/MODEL.md §3: a bar's mass-weighted projection
/// `Δx_a = w_a/(w_a + w_b)·(L − ℓ)·n`, `Δx_b = −w_b/(w_a + w_b)·(L − ℓ)·n`
/// (n from a to b), here L = 4, ℓ = 2, w = 1 and 3: every value exact.
/// A stretched bar pulls both ends in; a compressed one pushes them out.
#[test]
fn pair_corrections_are_the_mass_weighted_projection() {
    let (a, b) = (
        end(DVec3::new(1.0, 0.0, 0.0), 1.0, 0),
        end(DVec3::new(5.0, 0.0, 0.0), 3.0, 1),
    );
    let both = pair_corrections(PairKind::Bar, a, b, 2.0);
    assert_eq!(
        both,
        Some((DVec3::new(0.5, 0.0, 0.0), DVec3::new(-1.5, 0.0, 0.0)))
    );
    assert_eq!(
        pair_correction_a(PairKind::Bar, a, b, 2.0),
        Some(DVec3::new(0.5, 0.0, 0.0))
    );
    // Compressed (ℓ = 6): (4 − 6)/4 = −0.5.
    assert_eq!(
        pair_corrections(PairKind::Bar, a, b, 6.0),
        Some((DVec3::new(-0.5, 0.0, 0.0), DVec3::new(1.5, 0.0, 0.0)))
    );
    // Both pinned: nothing to do.
    let (pa, pb) = (end(a.x, 0.0, 0), end(b.x, 0.0, 1));
    assert_eq!(pair_corrections(PairKind::Bar, pa, pb, 2.0), None);
}

/// docs/MODEL.md §3: a contact acts only while L < r_a + r_b (here
/// L = 4): apart (sum 3) or exactly touching (4) it does nothing;
/// overlapping (sum 5) it pushes apart by the mass-weighted overlap
/// (4 − 5)/4 = −0.25 per unit inverse mass.
#[test]
fn contact_acts_only_when_overlapping() {
    let (a, b) = (
        end(DVec3::new(1.0, 0.0, 0.0), 1.0, 0),
        end(DVec3::new(5.0, 0.0, 0.0), 3.0, 1),
    );
    assert_eq!(pair_corrections(PairKind::Contact, a, b, 3.0), None);
    assert_eq!(pair_corrections(PairKind::Contact, a, b, 4.0), None);
    assert_eq!(
        pair_corrections(PairKind::Contact, a, b, 5.0),
        Some((DVec3::new(-0.25, 0.0, 0.0), DVec3::new(0.75, 0.0, 0.0)))
    );
    assert_eq!(
        pair_correction_a(PairKind::Contact, a, b, 5.0),
        Some(DVec3::new(-0.25, 0.0, 0.0))
    );
}

/// The unit normal and length of a 3-4-5 delta (exact), and the coincident
/// fallback (a unit normal, length 0) for a zero delta.
#[test]
fn normal_or_fallback_normalises_or_falls_back() {
    let (n, l) = normal_or_fallback(DVec3::new(0.0, 3.0, 4.0), 0, 1);
    assert_eq!(l, 5.0);
    assert_eq!(n, DVec3::new(0.0, 3.0 / 5.0, 4.0 / 5.0));
    let (n0, l0) = normal_or_fallback(DVec3::ZERO, 0, 1);
    assert_eq!(l0, 0.0);
    assert_eq!(n0, coincident_normal::<DVec3>(0, 1));
    assert!((n0.length() - 1.0).abs() < 1e-12);
}

/// An anchor (docs/MODEL.md §6.1): a particle at distance 4 from the point,
/// kept at 1, moves 3 towards it.
#[test]
fn point_correction_moves_to_the_distance() {
    let x = DVec3::new(1.0, 0.0, 0.0);
    let c = point_correction(x, DVec3::new(1.0, 4.0, 0.0), 1.0, 0);
    assert_eq!(c, DVec3::new(0.0, 3.0, 0.0));
}
