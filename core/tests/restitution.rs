//! The restitution of contacts (docs/MODEL.md §3.3) in its two forms, on
//! hand-set displacements: a lone pair gives the two-body answer in both
//! (E12c), bit for bit the same; a particle struck from both sides at once
//! gets the order-free gather's answer (E12d) in the Jacobi order and the
//! serial sweep's in Gauss–Seidel, each derived by hand below.

use particula_core::cells::Grid;
use particula_core::glam::DVec3;
use particula_core::restitution::Restitution;
use particula_core::state::{Model, State};
use particula_core::{GridStrategy, Material, Order, Plan, SceneBuilder};

const E: f64 = 0.5;
/// The predicted approach of each struck pair, per substep (m).
const V: f64 = 0.1;

/// Particles of radius 0.5 at `xs` on the x axis, no gravity (threshold
/// 0: every approach bounces), restitution E, in `order`.
fn plan(xs: &[f64], order: Order) -> Plan {
    let mut b = SceneBuilder::new();
    for &x in xs {
        b.particle(DVec3::new(x, 0.0, 0.0), 0.5, 1.0);
    }
    b.collisions(GridStrategy::SortedCells);
    b.gravity(DVec3::ZERO).material(Material {
        restitution: E,
        ..Material::default()
    });
    b.solver().order = order;
    b.build().validate().expect("the scene validates")
}

/// The stage on the plan's particles with predicted displacements `p`
/// (along x) and relaxed displacements 0 (the relaxation stopped every
/// approach: v = 0 in (E12c)); returns the displacements after it, in user
/// order.
fn stage(xs: &[f64], p: &[f64], order: Order) -> Vec<f64> {
    let plan = plan(xs, order);
    let mut state = State::<f64>::new(&plan);
    let model = Model::<f64>::new(&plan);
    let mut grid = Grid::new(plan.grid(), state.len(), model.cell.expect("contacts"));
    grid.build(&mut state);
    let sl = grid.slots();
    let pred: Vec<DVec3> = (0..state.len())
        .map(|s| DVec3::new(p[sl.user(s) as usize], 0.0, 0.0))
        .collect();
    state.disp.iter_mut().for_each(|d| *d = DVec3::ZERO);
    let mut r = Restitution::<f64>::new(&plan).expect("e > 0 plans the stage");
    r.save(&pred);
    r.run(Some(&grid), &mut state, &model);
    let sl = grid.slots();
    (0..xs.len())
        .map(|u| state.disp[sl.slot(u as u32)].x)
        .collect()
}

/// One pair approaching at V: (E12c) sets its separation to e·V, split
/// equally (equal masses): −e·V/2 and +e·V/2, in both orders and the
/// same bits; the momentum (Σ d) stays 0.
#[test]
fn a_lone_pair_is_the_two_body_answer_in_both_orders() {
    let (xs, p) = ([-0.45, 0.45], [V / 2.0, -V / 2.0]);
    let jacobi = stage(&xs, &p, Order::Jacobi);
    let gs = stage(&xs, &p, Order::GaussSeidel);
    assert_eq!(jacobi, gs, "gather and sweep agree on one contact");
    let want = [-E * V / 2.0, E * V / 2.0];
    for (got, want) in jacobi.iter().zip(want) {
        // One rounding of e·V/(w_a + w_b)·w: within 4 ulp of 0.025.
        assert!((got - want).abs() < 1e-16, "{got} vs {want}");
    }
    assert_eq!(jacobi[0] + jacobi[1], 0.0);
}

/// b at rest struck by a from the left and c from the right, each
/// approaching at V: the gather computes both pairs from v = 0, each
/// change e·V split in halves, so b's halves cancel (it stays at 0) and a,
/// c leave at ∓e·V/2. The sweep does (a, b) first — a −e·V/2, b +e·V/2 —
/// then (b, c) reads b's new d: v = −e·V/2, Δ = e·V + e·V/2, split in
/// halves: b −e·V/4 in all, c +3e·V/4. Both keep Σ d = 0.
#[test]
fn a_particle_struck_from_both_sides_differs_between_the_forms() {
    let xs = [-0.95, 0.0, 0.95];
    let p = [V, 0.0, -V];
    let jacobi = stage(&xs, &p, Order::Jacobi);
    let gs = stage(&xs, &p, Order::GaussSeidel);
    let tol = 1e-16;
    let close =
        |got: &[f64], want: [f64; 3]| got.iter().zip(want).all(|(g, w)| (g - w).abs() < tol);
    let ev = E * V;
    assert!(
        close(&jacobi, [-ev / 2.0, 0.0, ev / 2.0]),
        "gather: {jacobi:?}"
    );
    assert_eq!(jacobi[1], 0.0, "b's two halves cancel exactly");
    assert!(
        close(&gs, [-ev / 2.0, -ev / 4.0, 3.0 * ev / 4.0]),
        "sweep: {gs:?}"
    );
    for d in [&jacobi, &gs] {
        assert!(d.iter().sum::<f64>().abs() < tol, "momentum {d:?}");
    }
}
