//! # particula-testkit
//!
//! What particula's test suites share, written once: running a plan for n
//! steps ([`run`], [`stepped`]) and reading the state back ([`read`]);
//! comparing two runs bit for bit ([`first_difference`], [`same_bits`]) or
//! by their largest difference ([`max_diff`]); two backends stepped side by
//! side against a tolerance ([`agreement`]); and the device-required policy
//! ([`missing_device`], [`device_required`], [`device_trial`]): whether a
//! test that finds no GPU adapter or MPI runtime is *not run* or fails.
//!
//! A dev-dependency only: no library crate of particula depends on it, so
//! the environment variables it reads (`CI`, `PARTICULA_REQUIRE_GPU`) are
//! test policy, not part of any backend's behaviour.

#![warn(missing_docs)]

use libtest_mimic::{Completion, Failed, Trial};
use particula_core::glam::DVec3;
use particula_core::{Backend, BackendError, Plan, Scene, StepStats};

/// Validates `scene`; panics with the validation error (a test's scene is
/// meant to be valid).
pub fn plan(scene: &Scene) -> Plan {
    scene
        .validate()
        .unwrap_or_else(|e| panic!("the test's scene is invalid: {e}"))
}

/// A fresh backend `B` for `plan`, stepped `steps` times; panics naming the
/// backend type on an error.
pub fn stepped<B: Backend>(plan: &Plan, steps: u32) -> B {
    let name = std::any::type_name::<B>();
    let mut b = B::new(plan).unwrap_or_else(|e| panic!("{name}: {e}"));
    b.step(steps)
        .unwrap_or_else(|e| panic!("{name}: step({steps}): {e}"));
    b
}

/// Runs `steps` steps on a fresh backend `B` and returns its positions,
/// displacements and the statistics of the call ([`read`]).
pub fn run<B: Backend>(plan: &Plan, steps: u32) -> (Vec<DVec3>, Vec<DVec3>, StepStats) {
    read(&mut stepped::<B>(plan, steps))
}

/// Positions, displacements (user order, f64) and the statistics of the
/// last step call. The state is read first: on a device backend a read
/// synchronises, so the statistics are the finished step's.
pub fn read<B: Backend + ?Sized>(b: &mut B) -> (Vec<DVec3>, Vec<DVec3>, StepStats) {
    let (x, d) = b
        .read_state()
        .unwrap_or_else(|e| panic!("{}: read_state: {e}", b.name()));
    let stats = b
        .read_stats()
        .unwrap_or_else(|e| panic!("{}: read_stats: {e}", b.name()));
    (x, d, stats)
}

/// The largest distance |a_i − b_i| over two lists of vectors; a NaN or
/// infinite difference counts as infinite (so a diverged run never
/// "agrees"). Panics when the lengths differ.
pub fn max_diff(a: &[DVec3], b: &[DVec3]) -> f64 {
    assert_eq!(a.len(), b.len(), "max_diff of lists of different lengths");
    a.iter()
        .zip(b)
        .map(|(p, q)| distance(*p, *q))
        .fold(0.0, f64::max)
}

/// |p − q|, with NaN read as infinite.
/// Whether a difference `e` is outside its allowance: also when the
/// allowance is NaN (a NaN reference value), so a NaN never passes.
fn outside(e: f64, allowed: f64) -> bool {
    e > allowed || allowed.is_nan()
}

fn distance(p: DVec3, q: DVec3) -> f64 {
    let e = p.distance(q);
    if e.is_nan() {
        f64::INFINITY
    } else {
        e
    }
}

/// The one bit-for-bit comparison: `None` when `a` and `b` hold the same
/// bits (every component, `to_bits`, so −0 ≠ +0 and NaNs compare by
/// payload), else a message naming `what`, how many entries differ and the
/// first one with both values.
pub fn first_difference(what: &str, a: &[DVec3], b: &[DVec3]) -> Option<String> {
    if a.len() != b.len() {
        return Some(format!("{what}: {} entries against {}", a.len(), b.len()));
    }
    let bits = |v: &DVec3| v.to_array().map(f64::to_bits);
    let differ = |(p, q): &(&DVec3, &DVec3)| bits(p) != bits(q);
    let first = a.iter().zip(b).position(|pq| differ(&pq))?;
    let count = a.iter().zip(b).filter(differ).count();
    Some(format!(
        "{what}: {count} of {} entries differ in their bits; first {first}: {:?} against {:?}",
        a.len(),
        a[first],
        b[first]
    ))
}

/// Whether `a` and `b` hold the same bits ([`first_difference`] is `None`).
pub fn same_bits(a: &[DVec3], b: &[DVec3]) -> bool {
    first_difference("", a, b).is_none()
}

/// What two backends may differ by in [`agreement`]: `abs` (m) plus `rel`
/// times the reference value's length (the rounding of values far from the
/// origin). Both zero demands bit-identical results.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Tolerance {
    /// Absolute allowance (m).
    pub abs: f64,
    /// Allowance relative to |reference value|.
    pub rel: f64,
}

impl Tolerance {
    /// An absolute tolerance only.
    pub fn abs(abs: f64) -> Self {
        Tolerance { abs, rel: 0.0 }
    }
    /// What a value of length `magnitude` may differ by.
    pub fn allowed(&self, magnitude: f64) -> f64 {
        self.abs + self.rel * magnitude
    }
}

/// The outcome of [`agreement`].
#[derive(Clone, Debug, PartialEq)]
pub struct Agreement {
    /// The largest position difference |x − x_ref| over every step (m).
    pub max_x: f64,
    /// The largest displacement difference |d − d_ref| over every step (m).
    pub max_d: f64,
    /// The first value outside the tolerance (step, particle, what, by how
    /// much), or `None` when every value of every step was inside it.
    pub first_failure: Option<String>,
}

impl Agreement {
    /// The larger of [`Agreement::max_x`] and [`Agreement::max_d`].
    pub fn worst(&self) -> f64 {
        self.max_x.max(self.max_d)
    }
}

/// Steps `reference` and `other` (built from the same plan) one step at a
/// time, `steps` times, and compares positions and displacements after
/// every step: each |v − v_ref| (NaN read as infinite) must be within
/// `tol.allowed(|v_ref|)`. Returns the largest differences and the first
/// value outside the tolerance; an error of either backend is returned.
pub fn agreement(
    reference: &mut dyn Backend,
    other: &mut dyn Backend,
    steps: u32,
    tol: Tolerance,
) -> Result<Agreement, BackendError> {
    let n = reference.settings().len();
    let (mut xr, mut xo) = (vec![DVec3::ZERO; n], vec![DVec3::ZERO; n]);
    let (mut dr, mut d_o) = (vec![DVec3::ZERO; n], vec![DVec3::ZERO; n]);
    let mut out = Agreement {
        max_x: 0.0,
        max_d: 0.0,
        first_failure: None,
    };
    for step in 1..=steps {
        reference.step(1)?;
        other.step(1)?;
        reference.read_positions(&mut xr)?;
        other.read_positions(&mut xo)?;
        reference.read_displacements(&mut dr)?;
        other.read_displacements(&mut d_o)?;
        for (what, a, b, worst) in [
            ("x", &xr, &xo, &mut out.max_x),
            ("d", &dr, &d_o, &mut out.max_d),
        ] {
            for (k, (p, q)) in a.iter().zip(b.iter()).enumerate() {
                let e = distance(*p, *q);
                *worst = worst.max(e);
                let allowed = tol.allowed(p.length());
                if outside(e, allowed) && out.first_failure.is_none() {
                    out.first_failure = Some(format!(
                        "step {step}, particle {k}: {what} of `{}` differs from `{}` by {e:.3e} m (allowed {allowed:.1e} m)",
                        other.name(),
                        reference.name()
                    ));
                }
            }
        }
    }
    Ok(out)
}

/// Whether a missing device (GPU adapter, MPI runtime) must fail tests
/// rather than leave them *not run*: true when `CI` is set to anything but
/// empty, `false` (any case) or `0` — CI services set `CI=true`, `CI=1` or
/// `CI=yes` — or when `PARTICULA_REQUIRE_GPU=1`.
pub fn device_required() -> bool {
    let ci = std::env::var("CI").is_ok_and(|v| {
        let v = v.trim();
        !(v.is_empty() || v.eq_ignore_ascii_case("false") || v == "0")
    });
    ci || std::env::var("PARTICULA_REQUIRE_GPU").is_ok_and(|v| v == "1")
}

/// A test's verdict when the device it needs is missing, the one rule every
/// suite follows: `Err` with a failure message where a device is required
/// ([`device_required`]), else `Ok` with the reason to report the test as
/// *not run* (ignored, never passed).
pub fn missing_device(why: impl std::fmt::Display) -> Result<String, String> {
    if device_required() {
        Err(format!(
            "a device is required here (CI set or PARTICULA_REQUIRE_GPU=1) but {why}"
        ))
    } else {
        Ok(why.to_string())
    }
}

/// A libtest-mimic trial that needs a device: runs `test` when `missing`
/// is `None`, else is reported as ignored with the reason, or fails where a
/// device is required ([`missing_device`]). `test` returns `Err` with a
/// message to fail (a panic fails it too).
pub fn device_trial(
    name: impl Into<String>,
    missing: Option<String>,
    test: impl FnOnce() -> Result<(), String> + Send + 'static,
) -> Trial {
    Trial::ignorable_test(name, move || match missing {
        None => test().map(|()| Completion::Completed).map_err(Failed::from),
        Some(why) => match missing_device(why) {
            Ok(why) => Ok(Completion::ignored_with(why)),
            Err(failure) => Err(Failed::from(failure)),
        },
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bits_tell_signed_zeros_and_single_ulps_apart() {
        let a = vec![DVec3::new(0.0, 1.0, 2.0); 3];
        assert_eq!(first_difference("x", &a, &a), None);
        let mut b = a.clone();
        b[1].x = -0.0;
        let why = first_difference("x", &a, &b).expect("−0 differs from +0 in bits");
        assert!(why.contains("1 of 3") && why.contains("first 1"), "{why}");
        b[1].x = 0.0;
        b[2].z = f64::from_bits(2f64.to_bits() + 1);
        assert!(!same_bits(&a, &b));
        assert!(first_difference("x", &a, &a[..2]).is_some());
    }

    #[test]
    fn max_diff_reads_nan_as_infinite() {
        let a = [DVec3::ZERO, DVec3::X];
        assert_eq!(max_diff(&a, &[DVec3::ZERO, DVec3::new(1.0, 0.5, 0.0)]), 0.5);
        // f64::max would drop the NaN and report 0: a diverged run agreeing.
        assert_eq!(max_diff(&a, &[DVec3::NAN, DVec3::X]), f64::INFINITY);
    }

    #[test]
    fn tolerance_adds_the_relative_part() {
        let t = Tolerance {
            abs: 1e-3,
            rel: 1e-6,
        };
        assert_eq!(t.allowed(0.0), 1e-3);
        assert!((t.allowed(1000.0) - 2e-3).abs() < 1e-15);
    }

    #[test]
    fn a_nan_never_agrees() {
        let t = Tolerance::abs(1e-3);
        assert!(!outside(1e-4, t.allowed(1.0)));
        assert!(outside(1e-2, t.allowed(1.0)));
        // Other backend NaN: its distance is infinite.
        assert!(outside(distance(DVec3::X, DVec3::NAN), t.allowed(1.0)));
        // Reference NaN: the allowance is NaN, still outside.
        assert!(outside(distance(DVec3::NAN, DVec3::X), t.allowed(f64::NAN)));
    }
}
