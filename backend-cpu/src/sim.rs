//! The serial pipeline at one precision (docs/MODEL.md §2–§6).

use particula_core::cells::{slots, Grid, Slots};
use particula_core::contact::Accum;
use particula_core::contact::{bar_counts, bar_scale, JacobiContacts, Whole};
use particula_core::graph::{colour_bars, Csr};
use particula_core::host::{self, Field};
use particula_core::math::{guide_correction, point_correction};
use particula_core::pipeline::run_substep;
use particula_core::restitution::Restitution;
use particula_core::state::{collide_all, integrate_all, Model, State};
use particula_core::{BackendError, Order, Plan, Real, Stage, StepStats};

use crate::degrade::{self, Knobs, Pass};

/// The serial stages and their state at precision `R`: the
/// [`host::HostState`] of [`crate::Serial`].
#[derive(Debug)]
pub struct SerialState<R: Real> {
    pub(crate) state: State<R>,
    model: Model<R>,
    grid: Option<Grid<R>>,
    colours: Option<Csr>,
    acc: Option<Accum<R::V>>,
    jacobi_contacts: Option<JacobiContacts<R>>,
    /// The restitution stage's predicted displacements (docs/MODEL.md §3.3).
    restitution: Option<Restitution<R>>,
    /// c_i of Jacobi bars under averaging (user indices).
    bar_counts: Option<Vec<u32>>,
    stages: particula_core::Stages,
    /// Whether the grid was built from the current positions.
    fresh: bool,
    /// The test-only regression it runs with (`crate::degrade`).
    dg: Knobs,
}

impl<R: Real> host::HostState for SerialState<R> {
    type Extra = ();

    fn new(plan: &Plan) -> Result<Self, BackendError> {
        let state = State::<R>::new(plan);
        let mut model = Model::<R>::new(plan);
        let dg = Knobs::read();
        dg.model(&mut model);
        let stages = plan.stages();
        let n = state.len();
        let strategy = plan.grid();
        // Memory follows the plan: a grid only with contacts, colours only
        // for the coloured order with bars, Jacobi buffers only when a
        // Jacobi stage can run.
        let grid = model.cell.map(|c| Grid::new(strategy, n, c));
        let has_bars = stages.has(Stage::Bars);
        let colours = (model.order == Order::Coloured && has_bars)
            .then(|| colour_bars(n, &model.bar_pairs()));
        let gs = model.order == Order::GaussSeidel;
        let jacobi_bars = has_bars && model.order == Order::Jacobi;
        let singles = stages.has(Stage::Anchors) || stages.has(Stage::Guides);
        let acc = (!gs && (jacobi_bars || singles)).then(|| Accum::new(n));
        let sorted = strategy == particula_core::GridStrategy::SortedCells;
        let jacobi_contacts = (!gs && stages.has(Stage::Contacts)).then(|| {
            let mut c = JacobiContacts::new(n, model.averaging, model.cell.filter(|_| sorted));
            c.friction = model.friction;
            c
        });
        let bar_counts = (jacobi_bars && model.averaging)
            .then(|| bar_counts(n, &model.bar_pairs(), &state.inv_mass));
        Ok(SerialState {
            state,
            model,
            grid,
            colours,
            acc,
            jacobi_contacts,
            restitution: Restitution::new(plan),
            bar_counts,
            stages,
            fresh: false,
            dg,
        })
    }

    /// One substep: integrate, grid, `iterations` relaxation sweeps.
    fn substep(&mut self, stats: &mut StepStats) {
        run_substep(
            self.stages,
            self.dg.passes(self.model.iterations),
            stats,
            |stage, stats| match stage {
                Stage::Integrate => {
                    integrate_all(&mut self.state, &self.model);
                    if let Some(r) = self.restitution.as_mut() {
                        r.save(&self.state.disp);
                    }
                }
                Stage::Grid => {
                    if let Some(g) = self.grid.as_mut() {
                        g.build(&mut self.state);
                        self.fresh = true;
                        if let Some(b) = self.jacobi_contacts.as_mut() {
                            b.grid_rebuilt();
                        }
                        if let Some(r) = self.restitution.as_mut() {
                            r.save(&self.state.disp);
                        }
                    }
                }
                Stage::Bars => self.bars(),
                Stage::Anchors => self.anchors(),
                Stage::Guides => self.guides(),
                Stage::Contacts => {
                    let saved = self.dg.save_disp(&self.state);
                    self.contacts(stats);
                    self.dg.restore_disp(saved, &mut self.state);
                }
                Stage::Colliders => self.colliders(),
                Stage::Restitution => {
                    if let Some(r) = self.restitution.as_mut() {
                        let before = self.dg.before_restitution(&self.state);
                        r.run(self.grid.as_ref(), &mut self.state, &self.model);
                        self.dg.weaken_restitution(before, &mut self.state);
                    }
                }
            },
        );
    }

    fn grid_bytes(&self) -> usize {
        self.grid.as_ref().map_or(0, |g| g.bytes())
            + self.jacobi_contacts.as_ref().map_or(0, |g| g.bytes())
            + self.restitution.as_ref().map_or(0, |r| r.bytes())
    }

    fn state_bytes(&self) -> usize {
        self.state.bytes()
    }

    fn read(&mut self, field: Field, out: &mut [glam::DVec3]) {
        let slots = slots(self.grid.as_ref());
        self.state.read(field == Field::Displacements, slots, out);
    }

    fn set_kinematic(&mut self, targets: &[(u32, glam::DVec3)]) {
        self.state
            .apply_kinematic(targets, slots(self.grid.as_ref()));
    }

    /// The grid is rebuilt from the new state by the next substep.
    fn write_state(&mut self, x: &[glam::DVec3], disp: &[glam::DVec3]) {
        self.state.write(x, disp, slots(self.grid.as_ref()));
        self.fresh = false;
    }

    fn extra(&self) -> &() {
        &()
    }
}

impl<R: Real> SerialState<R> {
    /// Every collider on every free particle, in place.
    fn colliders(&mut self) {
        let sl = slots(self.grid.as_ref());
        if let Some(kf) = self.dg.friction_weak() {
            if !self.model.collider_friction.is_empty() {
                return degrade::colliders(&mut self.state, &self.model, |i| sl.user(i), kf);
            }
        }
        collide_all(&mut self.state, &self.model, |i| sl.user(i), |_| true);
    }

    /// Bars: Gauss–Seidel in place, Jacobi accumulated (each bar's pair of
    /// corrections scaled by the shared divisor under averaging,
    /// docs/MODEL.md §4.3), or colour batches in place (§4.4).
    fn bars(&mut self) {
        let sl = slots(self.grid.as_ref());
        let State {
            x,
            disp: d,
            inv_mass,
            ..
        } = &mut self.state;
        let bars = &self.model.bars;
        let kb = self.dg.bar::<R>();
        let apply_bar = |x: &mut [R::V], d: &mut [R::V], k: usize| {
            let b = &bars[k];
            let (a, bb) = (sl.slot(b.a), sl.slot(b.b));
            if let Some((da, db)) = b.corrections(x[a], x[bb], inv_mass.get(a), inv_mass.get(bb)) {
                let (da, db) = (da * kb, db * kb);
                x[a] += da;
                d[a] += da;
                x[bb] += db;
                d[bb] += db;
            }
        };
        match self.model.order {
            Order::GaussSeidel => {
                for k in 0..bars.len() {
                    apply_bar(x, d, k);
                }
            }
            Order::Coloured => {
                let colours = self
                    .colours
                    .as_ref()
                    .expect("colours exist for the coloured order");
                for c in 0..colours.rows() {
                    for &k in colours.row(c) {
                        apply_bar(x, d, k as usize);
                    }
                }
            }
            Order::Jacobi => {
                let acc = self.acc.as_mut().expect("Jacobi buffers");
                let omega = self.model.omega;
                for b in bars {
                    let (a, bb) = (sl.slot(b.a), sl.slot(b.b));
                    let (wa, wb) = (inv_mass.get(a), inv_mass.get(bb));
                    if let Some((da, db)) = b.corrections(x[a], x[bb], wa, wb) {
                        let s = bar_scale(self.bar_counts.as_deref(), omega, b.a, b.b) * kb;
                        let (sa, sb) = match (&self.bar_counts, self.dg.per_particle()) {
                            (Some(c), true) => (
                                bar_scale(Some(c), omega, b.a, b.a) * kb,
                                bar_scale(Some(c), omega, b.b, b.b) * kb,
                            ),
                            _ => (s, s),
                        };
                        if wa > R::ZERO {
                            acc.add(a, da * sa);
                        }
                        if wb > R::ZERO {
                            acc.add(bb, db * sb);
                        }
                    }
                }
                // Averaging scaled each bar already; otherwise ω here.
                let post = if self.bar_counts.is_some() {
                    R::ONE
                } else {
                    omega
                };
                acc.apply(x, d, |_| post);
            }
            Order::Auto => unreachable!("Order::Auto is resolved when the backend is created"),
        }
    }

    fn anchors(&mut self) {
        let model = &self.model;
        let items = model.anchors.iter().map(|a| {
            (a.particle, move |x: R::V| {
                point_correction(x, a.point, a.distance, a.particle)
            })
        });
        single_particle_stage(
            &mut self.state,
            slots(self.grid.as_ref()),
            &mut self.acc,
            model,
            items,
        );
    }

    fn guides(&mut self) {
        let model = &self.model;
        let items = model.guides.iter().map(|g| {
            (g.particle, move |x: R::V| {
                guide_correction(x, &g.shape, g.distance, g.particle)
            })
        });
        single_particle_stage(
            &mut self.state,
            slots(self.grid.as_ref()),
            &mut self.acc,
            model,
            items,
        );
    }

    /// Particle–particle contacts from the grid: inequality projections
    /// with rest r_i + r_j (half to each for equal masses;
    /// docs/MODEL.md §3). Gauss–Seidel scatters each pair in place; the
    /// other orders run the Jacobi gather of docs/MODEL.md §4.2
    /// ([`ContactPass`]).
    fn contacts(&mut self, stats: &mut StepStats) {
        let grid = self.grid.as_mut().expect("a grid exists when contacts run");
        if !self.fresh {
            grid.refresh(&self.state);
        }
        self.fresh = false;
        let grid = &*grid;
        let sl = grid.slots();
        let max_sep = self.model.max_separation;
        let k = self.dg.contact::<R>();
        let kf = self.dg.friction_weak::<R>();
        let jacobi = self.jacobi_contacts.is_some();
        if kf.is_some() || (jacobi && self.dg.per_particle()) {
            // The degraded passes (crate::degrade): friction × 0.8, or the
            // per-particle divisor (with the scene's friction at full
            // strength).
            let pass = if jacobi {
                Pass::Jacobi {
                    omega: self.model.omega,
                    averaging: self.model.averaging,
                    per_particle: self.dg.per_particle(),
                }
            } else {
                Pass::GaussSeidel
            };
            let friction = self.model.friction.map(|f| (f, kf.unwrap_or(R::ONE)));
            let st = &mut self.state;
            let user = |i| sl.user(i);
            return degrade::contacts(grid, st, user, (pass, k), friction, max_sep, stats);
        }
        if let Some(buf) = self.jacobi_contacts.as_mut() {
            let omega = self.model.omega * k;
            buf.pass(
                &Whole,
                grid,
                &mut self.state,
                sl.user_of,
                omega,
                max_sep,
                stats,
            );
            return;
        }
        // Gauss–Seidel: the range walk (bit for bit the pair walk), with
        // friction each pair's normal and tangential correction together
        // (docs/MODEL.md §3.2), in place.
        let friction = self.model.friction;
        let pc = grid.scatter_contacts(&mut self.state, sl, (k, friction), max_sep);
        stats.pair_tests += pc.tests;
        stats.contacts += pc.contacts;
    }
}

/// A stage of constraints on one particle each (anchors, guides): in place
/// for Gauss–Seidel, accumulated and applied with ω / c_i (averaging) or ω
/// for the other orders (docs/MODEL.md §4.3).
fn single_particle_stage<R: Real, F: Fn(R::V) -> R::V>(
    state: &mut State<R>,
    sl: Slots,
    acc: &mut Option<Accum<R::V>>,
    model: &Model<R>,
    items: impl Iterator<Item = (u32, F)>,
) {
    let gs = model.order == Order::GaussSeidel;
    let State {
        x,
        disp: d,
        inv_mass,
        ..
    } = state;
    for (particle, correction) in items {
        let i = sl.slot(particle);
        if inv_mass.get(i) <= R::ZERO {
            continue;
        }
        let dx = correction(x[i]);
        if gs {
            x[i] += dx;
            d[i] += dx;
        } else {
            acc.as_mut().expect("Jacobi buffers").add(i, dx);
        }
    }
    if !gs {
        acc.as_mut()
            .expect("Jacobi buffers")
            .apply(x, d, |c| model.jacobi_scale(c));
    }
}
