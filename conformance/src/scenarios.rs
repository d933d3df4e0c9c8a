//! The scenarios: the table ([`all`]) lists them in report order; each
//! scenario is its own module (`scenarios/NAME.rs`) stating its scene, its
//! steps, its checks with the tolerance of each and why, and its metadata
//! (`SCENARIO`: degraded twin, must-catch degradations, ensemble, key
//! metric). Shared helpers are in [`common`].
//!
//! Conventions: y is up, gravity is −9.81 m/s² along y unless a scene says
//! otherwise, state is f32 (every backend has it), and the relaxation order
//! is Jacobi (every backend has it) except where a scenario is about
//! Gauss–Seidel. `ε` is the machine epsilon of the state precision.
//!
//! Rounding bound used by the ballistic scenarios (docs/MODEL.md §2, §7):
//! one step rounds `d` once (`d ← δ·d + a·h²`, relative ε/2) and `x` once
//! (`x ← x + d`, half the float spacing at |x|), so after n steps the error
//! in `d` is at most n·ε·|d|max and the error in `x` at most
//! n·spacing(|x|max) + n²·ε·|d|max (each step's `d` error is carried into
//! every later `x`; one full spacing per step is a factor 2 over the worst
//! case), plus ε·(distance travelled) for rounding the constant a·h² once.
//! [`ballistic_tolerance`] is that bound. For the particle falling along y
//! at y = 1000 m in f32 (spacing 6.1e-5 m) it is 60·6.1e-5 ≈ 3.7e-3 m
//! after 60 steps; the displacement's own bound, 61·ε·|d| ≈ 1.2e-6 m, is
//! what the displacement form buys — the textbook x_t − x_{t−h} would carry
//! one spacing (6e-5 m) of error into every step's velocity.

//!
//! Cross-backend agreement tolerances (`agreement_tol`, 10 steps of the
//! primary scene in f32 Jacobi, positions and displacements, plus a rounding
//! allowance 2·steps·ε·|value| added by the harness): 1e-5 m for pure
//! integration (the same two additions per step; only fused multiply–adds
//! can differ); 1e-6 m for `unequal_masses` (one projection); 1e-4 m for
//! constraints (normalisations: device sqrt and division may round
//! differently, and relaxation iterates them); 1e-3 m for contact-rich
//! scenes (a GPU sums a particle's contact corrections in grid-build order,
//! and a pair within rounding of touching may switch in or out). Measured:
//! rayon is bit-identical to cpu everywhere; the gpu backend on llvmpipe is
//! bit-identical except `sphere_container` (6e-8 m), `grid_strategies`
//! (1e-6 m) and `dense_cluster` (4e-6 m).

pub mod bead_circle;
pub mod bead_plane;
pub mod catenary;
pub mod cloth;
pub mod collider_friction;
pub mod collider_restitution;
pub mod common;
pub mod damping;
pub mod damping_extremes;
pub mod degenerate;
pub mod dense_cluster;
pub mod energy_closed;
pub mod extremes;
pub mod far_from_origin;
pub mod forming_contact;
pub mod free_fall;
pub mod friction_pair;
pub mod granular_pile;
pub mod grid_strategies;
pub mod head_on;
pub mod in_box;
pub mod incline_cloth;
pub mod incline_friction;
pub mod incline_pair;
pub mod long_chain;
pub mod mass_ratio;
pub mod momentum;
pub mod momentum_coloured;
pub mod momentum_gauss_seidel;
pub mod momentum_jacobi;
pub mod one_cell_crowd;
pub mod overlapped_start;
pub mod pendulum;
pub mod pinned;
pub mod projectile;
pub mod radii;
pub mod rebound;
pub mod rope_convergence;
pub mod rope_gauss_seidel;
pub mod slope;
pub mod sphere_container;
pub mod substep_convergence;
pub mod thin_wall;
pub mod time_steps;
pub mod unequal_masses;

use crate::scenario::Scenario;
pub use common::{ballistic_tolerance, masses_ignored, spacing};

/// Every scenario, in report order.
pub fn all() -> &'static [Scenario] {
    &SCENARIOS
}

/// The scenario called `name`.
pub fn by_name(name: &str) -> Option<&'static Scenario> {
    all().iter().find(|s| s.name == name)
}

/// The scenarios' names, in report order (the same list as [`all`]).
pub fn names() -> Vec<&'static str> {
    all().iter().map(|s| s.name).collect()
}

/// Each scenario's metadata, declared in its own file (`scenarios/NAME.rs`).
static SCENARIOS: [Scenario; 41] = [
    free_fall::SCENARIO,
    far_from_origin::SCENARIO,
    projectile::SCENARIO,
    damping::SCENARIO,
    pendulum::SCENARIO,
    catenary::SCENARIO,
    cloth::SCENARIO,
    head_on::SCENARIO,
    unequal_masses::SCENARIO,
    pinned::SCENARIO,
    in_box::SCENARIO,
    sphere_container::SCENARIO,
    bead_circle::SCENARIO,
    bead_plane::SCENARIO,
    granular_pile::SCENARIO,
    dense_cluster::SCENARIO,
    grid_strategies::SCENARIO,
    rope_convergence::SCENARIO,
    momentum_jacobi::SCENARIO,
    momentum_coloured::SCENARIO,
    momentum_gauss_seidel::SCENARIO,
    energy_closed::SCENARIO,
    forming_contact::SCENARIO,
    substep_convergence::SCENARIO,
    rope_gauss_seidel::SCENARIO,
    time_steps::SCENARIO,
    damping_extremes::SCENARIO,
    radii::SCENARIO,
    overlapped_start::SCENARIO,
    mass_ratio::SCENARIO,
    one_cell_crowd::SCENARIO,
    long_chain::SCENARIO,
    degenerate::SCENARIO,
    thin_wall::SCENARIO,
    incline_friction::SCENARIO,
    rebound::SCENARIO,
    friction_pair::SCENARIO,
    incline_pair::SCENARIO,
    incline_cloth::SCENARIO,
    collider_friction::SCENARIO,
    collider_restitution::SCENARIO,
];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_are_unique_and_every_scenario_has_a_twin() {
        let names = names();
        let mut sorted = names.clone();
        sorted.sort_unstable();
        sorted.dedup();
        assert_eq!(sorted.len(), names.len(), "duplicate scenario names");
        for s in all() {
            assert!(!s.twin.is_empty(), "{} has no degraded twin", s.name);
            assert!(by_name(s.name).is_some());
        }
    }
}
