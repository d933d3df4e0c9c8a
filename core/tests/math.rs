//! Exact checks of the per-particle math every CPU backend shares
//! (`particula_core::math`), written to kill the mutants `cargo mutants
//! --file core/src/math.rs` found surviving core's own tests (see
//! conformance/README.md, "Mutation testing"): each value below is exact in
//! binary floating point, so each check is an equality.

use glam::DVec3;
use particula_core::math::{contact_displacement, integrate};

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
