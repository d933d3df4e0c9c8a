//! The serial pipeline at one precision (DESIGN §3).

use crate::grid::Grid;
use particula_core::graph::{colour_bars, Csr};
use particula_core::math::{guide_correction, pair_corrections, point_correction};
use particula_core::state::{collide_particle, integrate_all, run_substep, Model, State};
use particula_core::{Order, Plan, Real, Stage, StepStats, Vector};

/// Per-particle Jacobi accumulator: summed correction, constraint count,
/// and the list of particles touched (so a stage that touches few
/// particles costs little in a large scene).
#[derive(Debug, Default)]
struct Accum<V> {
    sum: Vec<V>,
    count: Vec<u32>,
    touched: Vec<u32>,
}

impl<V: Vector> Accum<V> {
    fn new(n: usize) -> Self {
        Accum {
            sum: vec![V::ZERO; n],
            count: vec![0; n],
            touched: Vec::new(),
        }
    }
    #[inline]
    fn add(&mut self, i: u32, dx: V) {
        let k = i as usize;
        if self.count[k] == 0 {
            self.touched.push(i);
        }
        self.sum[k] += dx;
        self.count[k] += 1;
    }
}

/// Serial simulation state at precision `R`.
#[derive(Debug)]
pub struct Sim<R: Real> {
    pub(crate) state: State<R>,
    model: Model<R>,
    grid: Option<Grid<R>>,
    colours: Option<Csr>,
    acc: Option<Accum<R::V>>,
    stages: particula_core::Stages,
}

impl<R: Real> Sim<R> {
    pub fn new(plan: &Plan) -> Self {
        let state = State::<R>::new(plan);
        let model = Model::<R>::new(plan);
        let stages = plan.stages();
        let n = state.len();
        let strategy = plan.scene().collisions.strategy;
        // Memory follows the plan: a grid only with contacts, colours only
        // for the coloured order with bars, Jacobi buffers only when a
        // Jacobi stage can run.
        let grid = model.cell.map(|c| Grid::new(strategy, n, c));
        let colours = (model.order == Order::Coloured && stages.has(Stage::Bars))
            .then(|| colour_bars(n, &model.bar_pairs()));
        let jacobi_stages = [Stage::Bars, Stage::Anchors, Stage::Guides, Stage::Contacts]
            .into_iter()
            .filter(|s| stages.has(*s))
            .any(|s| match model.order {
                Order::GaussSeidel => false,
                Order::Jacobi => true,
                Order::Coloured => s != Stage::Bars,
            });
        let acc = jacobi_stages.then(|| Accum::new(n));
        Sim {
            state,
            model,
            grid,
            colours,
            acc,
            stages,
        }
    }

    /// Bytes held by the grid.
    pub fn grid_bytes(&self) -> usize {
        self.grid.as_ref().map_or(0, |g| g.bytes())
    }

    /// Applies the accumulated Jacobi corrections (x and d), then clears.
    fn apply_jacobi(&mut self) {
        apply_jacobi(&mut self.state, &mut self.acc, &self.model);
    }

    /// One substep: integrate, grid, `iterations` relaxation sweeps.
    pub fn substep(&mut self, stats: &mut StepStats) {
        run_substep(
            self.stages,
            self.model.iterations,
            stats,
            |stage, stats| match stage {
                Stage::Integrate => integrate_all(&mut self.state, &self.model),
                Stage::Grid => {
                    if let Some(g) = self.grid.as_mut() {
                        g.build(&self.state.x, &self.state.radius);
                    }
                }
                Stage::Bars => self.bars(),
                Stage::Anchors => self.anchors(),
                Stage::Guides => self.guides(),
                Stage::Contacts => self.contacts(stats),
                Stage::Colliders => self.colliders(),
            },
        );
    }

    /// Every collider on every free particle, in place.
    fn colliders(&mut self) {
        let State {
            x,
            d,
            radius,
            inv_mass,
        } = &mut self.state;
        for i in 0..x.len() {
            if inv_mass.get(i) > R::ZERO {
                collide_particle(
                    &mut x[i],
                    &mut d[i],
                    radius.get(i),
                    &self.model.colliders,
                    i as u32,
                );
            }
        }
    }

    /// Bars: Gauss–Seidel in place, Jacobi accumulated, or colour batches
    /// in place (DESIGN §3).
    fn bars(&mut self) {
        let State { x, d, inv_mass, .. } = &mut self.state;
        let apply = |x: &mut [R::V], d: &mut [R::V], k: usize| {
            let b = &self.model.bars[k];
            let (a, bb) = (b.a as usize, b.b as usize);
            if let Some((da, db)) = b.corrections(x[a], x[bb], inv_mass) {
                x[a] += da;
                d[a] += da;
                x[bb] += db;
                d[bb] += db;
            }
        };
        match self.model.order {
            Order::GaussSeidel => {
                for k in 0..self.model.bars.len() {
                    apply(x, d, k);
                }
            }
            Order::Coloured => {
                let colours = self
                    .colours
                    .as_ref()
                    .expect("colours exist for the coloured order");
                for c in 0..colours.rows() {
                    for &k in colours.row(c) {
                        apply(x, d, k as usize);
                    }
                }
            }
            Order::Jacobi => {
                let acc = self.acc.as_mut().expect("Jacobi buffers");
                for b in &self.model.bars {
                    let (a, bb) = (b.a as usize, b.b as usize);
                    let (wa, wb) = (inv_mass.get(a), inv_mass.get(bb));
                    if let Some((da, db)) = b.corrections(x[a], x[bb], inv_mass) {
                        if wa > R::ZERO {
                            acc.add(b.a, da);
                        }
                        if wb > R::ZERO {
                            acc.add(b.b, db);
                        }
                    }
                }
                self.apply_jacobi();
            }
        }
    }

    fn gauss_seidel(&self) -> bool {
        self.model.order == Order::GaussSeidel
    }

    fn anchors(&mut self) {
        let model = &self.model;
        let items = model.anchors.iter().map(|a| {
            (a.particle, move |x: R::V| {
                point_correction(x, a.point, a.distance, a.particle)
            })
        });
        single_particle_stage(&mut self.state, &mut self.acc, model, items);
    }

    fn guides(&mut self) {
        let model = &self.model;
        let items = model.guides.iter().map(|g| {
            (g.particle, move |x: R::V| {
                guide_correction(x, &g.shape, g.distance, g.particle)
            })
        });
        single_particle_stage(&mut self.state, &mut self.acc, model, items);
    }

    /// Particle–particle contacts from the grid: inequality projections
    /// with rest r_i + r_j (seed §3.3, half to each for equal masses).
    fn contacts(&mut self, stats: &mut StepStats) {
        let gs = self.gauss_seidel();
        let grid = self.grid.as_ref().expect("a grid exists when contacts run");
        let State {
            x,
            d,
            radius,
            inv_mass,
        } = &mut self.state;
        let mut contacts = 0u64;
        if gs {
            stats.pair_tests += grid.for_each_pair(|i, j| {
                let (a, b) = (i as usize, j as usize);
                let rest = radius.get(a) + radius.get(b);
                if let Some((da, db)) = pair_corrections(
                    x[a],
                    x[b],
                    inv_mass.get(a),
                    inv_mass.get(b),
                    rest,
                    true,
                    i,
                    j,
                ) {
                    x[a] += da;
                    d[a] += da;
                    x[b] += db;
                    d[b] += db;
                    contacts += 1;
                }
            });
        } else {
            let acc = self.acc.as_mut().expect("Jacobi buffers");
            stats.pair_tests += grid.for_each_pair(|i, j| {
                let (a, b) = (i as usize, j as usize);
                let rest = radius.get(a) + radius.get(b);
                let (wa, wb) = (inv_mass.get(a), inv_mass.get(b));
                if let Some((da, db)) = pair_corrections(x[a], x[b], wa, wb, rest, true, i, j) {
                    if wa > R::ZERO {
                        acc.add(i, da);
                    }
                    if wb > R::ZERO {
                        acc.add(j, db);
                    }
                    contacts += 1;
                }
            });
            self.apply_jacobi();
        }
        stats.contacts += contacts;
    }
}

/// Applies the accumulated Jacobi corrections (x and d), then clears.
fn apply_jacobi<R: Real>(state: &mut State<R>, acc: &mut Option<Accum<R::V>>, model: &Model<R>) {
    let acc = acc
        .as_mut()
        .expect("Jacobi buffers exist when a Jacobi stage runs");
    let State { x, d, .. } = state;
    for &i in &acc.touched {
        let k = i as usize;
        let dx = acc.sum[k] * model.jacobi_scale(acc.count[k]);
        x[k] += dx;
        d[k] += dx;
        acc.sum[k] = R::V::ZERO;
        acc.count[k] = 0;
    }
    acc.touched.clear();
}

/// A stage of constraints on one particle each (anchors, guides): in place
/// for Gauss–Seidel, accumulated and applied for the other orders.
fn single_particle_stage<R: Real, F: Fn(R::V) -> R::V>(
    state: &mut State<R>,
    acc: &mut Option<Accum<R::V>>,
    model: &Model<R>,
    items: impl Iterator<Item = (u32, F)>,
) {
    let gs = model.order == Order::GaussSeidel;
    {
        let State { x, d, inv_mass, .. } = &mut *state;
        for (particle, correction) in items {
            let i = particle as usize;
            if inv_mass.get(i) <= R::ZERO {
                continue;
            }
            let dx = correction(x[i]);
            if gs {
                x[i] += dx;
                d[i] += dx;
            } else {
                acc.as_mut().expect("Jacobi buffers").add(particle, dx);
            }
        }
    }
    if !gs {
        apply_jacobi(state, acc, model);
    }
}
