//! # particula-conformance
//!
//! One scenario suite run against every particula backend (DESIGN §6, §7):
//! analytic references (free fall, projectile, damping, pendulum period,
//! catenary), constraint and contact invariants (pins, boxes, guides,
//! momentum, mass-weighted corrections, grid contact sets, convergence of
//! the relaxation orders), and cross-backend agreement with the serial cpu
//! reference.
//!
//! * [`scenarios::all`] — the scenarios; each documents its tolerances.
//! * [`harness::run_suite`] / [`harness::run_scenario`] — run them on any
//!   [`particula_core::Backend`]; a scenario ends [`Outcome::Pass`],
//!   [`Outcome::Fail`] or [`Outcome::NotRun`] (the backend returned
//!   `Unsupported`; never counted as a pass).
//! * [`harness::agreement`] — a backend against cpu over a short horizon.
//! * [`backends::registered`] — the backends compiled in (cpu always; rayon
//!   and gpu behind the cargo features of the same names).
//! * [`report`] — the table the `particula-conformance` program prints.
//! * [`backend_tests!`] — one `#[test]` per backend × scenario.
//!
//! ```no_run
//! use particula_conformance::harness::run_suite;
//! for r in run_suite::<particula_cpu::CpuBackend>() {
//!     println!("{} {} {:?}", r.scenario, r.outcome, r.metric);
//! }
//! ```

#![warn(missing_docs)]

pub mod backends;
pub mod harness;
pub mod reference;
pub mod report;
pub mod scenario;
pub mod scenarios;

pub use harness::{agreement, run_scenario, run_suite, Outcome, ScenarioResult};
pub use scenario::{Checks, Scenario};

/// Generates a test module `$module` with one `#[test]` per scenario
/// (named after the scenario, so the test is `$module::free_fall`, …) run
/// on backend `$backend`, plus `$module::agreement_with_cpu` (every
/// scenario's first 10 steps against the cpu reference) and
/// `$module::covers_every_scenario`.
///
/// `strict = true` turns a not-run case into a failure (for the cpu
/// reference, which must support every option); otherwise a not-run case
/// passes the test but prints `NOT RUN: …` past the output capture.
/// `agreement_tol = Some(0.0)` demands bit-identical agreement (cpu
/// against itself: determinism); `None` uses each scenario's tolerance.
///
/// ```
/// particula_conformance::backend_tests!(cpu, particula_cpu::CpuBackend, strict = true, agreement_tol = Some(0.0));
/// ```
#[macro_export]
macro_rules! backend_tests {
    ($module:ident, $backend:ty, strict = $strict:expr, agreement_tol = $tol:expr) => {
        mod $module {
            $crate::__scenario_tests!($backend, $strict;
                free_fall, projectile, damping, pendulum, catenary, cloth, head_on,
                unequal_masses, pinned, in_box, sphere_container, bead_circle, bead_plane,
                granular_pile, dense_cluster, grid_strategies, rope_convergence);

            #[test]
            fn agreement_with_cpu() {
                $crate::harness::expect_agreement::<$backend>($tol);
            }
        }
    };
}

/// Implementation detail of [`backend_tests!`].
#[doc(hidden)]
#[macro_export]
macro_rules! __scenario_tests {
    ($backend:ty, $strict:expr; $($name:ident),* $(,)?) => {
        $(
            #[test]
            fn $name() {
                let name = stringify!($name);
                $crate::harness::expect::<$backend>(name.trim_start_matches("r#"), $strict);
            }
        )*

        #[test]
        fn covers_every_scenario() {
            let listed: Vec<&str> = vec![$(stringify!($name).trim_start_matches("r#")),*];
            assert_eq!(listed, $crate::scenarios::names(), "backend_tests! must list every scenario, in order");
        }
    };
}
