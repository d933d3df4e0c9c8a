//! Validation: `Scene::validate` turns a scene into a [`Plan`] or a
//! [`SceneError`].
//!
//! Validation refuses, with the item, index, field, value and rule:
//! - builder mistakes recorded by [`crate::SceneBuilder`] (an index past the
//!   end, a block beyond the particle limit);
//! - scenes beyond the size [`crate::Limits`] or whose [`crate::MemoryEstimate`] exceeds
//!   the memory limit, before anything is allocated;
//! - values the solver's precision cannot carry (docs/MODEL.md §7): points,
//!   displacements v·h and a·h² beyond ±[`Precision::max_length`] (so every
//!   squared distance across the scene stays finite), radii below
//!   [`Precision::min_length`], inverse masses that round to 0 or overflow
//!   w_a + w_b, h² outside the normal range, degenerate normals;
//! - more than [`crate::limits::MAX_SWEEPS_PER_STEP`] substeps × iterations.

pub use crate::error::check_len;
use crate::error::{Item, SceneError};
use crate::limits::*;
use crate::memory::MemoryEstimate;
use crate::plan::{scene_origin, Plan, PlanData, Stage, Stages, AUTO_CELL_MARGIN};
use crate::rules::{attribute, collider, guide_shape, ItemCheck};
use crate::scene::*;
use glam::DVec3;
use std::sync::Arc;

/// Human-readable bytes (three significant digits).
fn bytes(b: u64) -> String {
    const UNITS: [&str; 5] = ["B", "KB", "MB", "GB", "TB"];
    let mut x = b as f64;
    let mut u = 0;
    while x >= 1000.0 && u + 1 < UNITS.len() {
        x /= 1000.0;
        u += 1;
    }
    if u == 0 {
        format!("{b} B")
    } else {
        format!("{x:.3} {}", UNITS[u])
    }
}

/// Normalises plane normals, line directions and circle normals in place
/// (f64; validation has checked their lengths).
fn normalise(scene: &mut Scene) {
    for g in &mut scene.guides {
        match &mut g.shape {
            GuideShape::Plane { normal, .. } | GuideShape::Circle { normal, .. } => {
                *normal = normal.normalize()
            }
            GuideShape::Line { direction, .. } => *direction = direction.normalize(),
            GuideShape::Segment { .. } | GuideShape::Polyline { .. } => {}
        }
    }
    for c in &mut scene.colliders {
        if let Collider::Plane { normal, .. } = c {
            *normal = normal.normalize();
        }
    }
}

/// What validation derives, before the plan is assembled.
struct Checked {
    stages: Stages,
    bar_rest: Vec<f64>,
    anchor_distance: Vec<f64>,
    cell_size: Option<f64>,
    max_radius: f64,
    memory: MemoryEstimate,
    chosen: crate::advice::Chosen,
}

/// The size checks: counts against `limits`, then the memory estimate —
/// before validation allocates anything.
fn check_size(scene: &Scene, limits: &Limits) -> Result<MemoryEstimate, SceneError> {
    let n = scene.len();
    let max_n = limits.particles();
    let memory = MemoryEstimate::for_settings(scene, scene.solver.order, scene.collisions.strategy);
    if n > max_n {
        return Err(SceneError::new(
            Item::Scene,
            None,
            "particles.positions",
            n,
            format!(
                "asks for {n} particles, which needs ≈ {} (plan and host structures); at most {max_n} particles are allowed (Limits::max_particles)",
                bytes(memory.total())
            ),
        ));
    }
    let points: usize = scene
        .guides
        .iter()
        .map(|g| match &g.shape {
            GuideShape::Polyline { points, .. } => points.len(),
            _ => 0,
        })
        .sum();
    let items = scene.bars.len()
        + scene.anchors.len()
        + scene.guides.len()
        + scene.colliders.len()
        + points;
    if items > limits.max_items {
        return Err(SceneError::new(
            Item::Scene,
            None,
            "bars + anchors + guides + colliders",
            items,
            format!(
                "asks for {items} items, which needs ≈ {}; at most {} are allowed (Limits::max_items)",
                bytes(memory.total()),
                limits.max_items
            ),
        ));
    }
    if memory.total() > limits.max_bytes {
        return Err(SceneError::new(
            Item::Scene,
            None,
            "memory",
            memory.total(),
            format!(
                "{n} particles and {items} items need ≈ {} (plan {}, the backends' shared state {}); at most {} are allowed (Limits::max_bytes)",
                bytes(memory.total()),
                bytes(memory.plan),
                bytes(memory.host),
                bytes(limits.max_bytes)
            ),
        ));
    }
    Ok(memory)
}

fn check_solver(scene: &Scene) -> Result<(), SceneError> {
    let sv = &scene.solver;
    let prec = sv.precision;
    let s = ItemCheck::at(Item::Solver, None, prec);
    if !(sv.dt.is_finite() && sv.dt > 0.0) {
        return Err(s.err("dt", sv.dt, "must be finite and > 0"));
    }
    // Unset counts were chosen before these checks (crate::advice::choose).
    let (substeps, iterations) = (sv.substeps.unwrap_or(1), sv.iterations.unwrap_or(0));
    if substeps == 0 {
        return Err(s.err("substeps", substeps, "must be >= 1"));
    }
    if u64::from(substeps) > MAX_SWEEPS_PER_STEP {
        return Err(s.err(
            "substeps",
            substeps,
            &format!("must be at most {MAX_SWEEPS_PER_STEP} (MAX_SWEEPS_PER_STEP)"),
        ));
    }
    let sweeps = u64::from(substeps) * u64::from(iterations);
    if sweeps > MAX_SWEEPS_PER_STEP {
        return Err(s.err(
            "iterations",
            iterations,
            &format!(
                "substeps × iterations = {substeps} × {iterations} = {sweeps} relaxation sweeps per step; at most {MAX_SWEEPS_PER_STEP} (MAX_SWEEPS_PER_STEP)"
            ),
        ));
    }
    // h² enters a·h² (docs/MODEL.md §2) and v·h the initial displacement:
    // it must be a normal, finite number of the precision.
    let h = sv.h();
    let h2 = h * h;
    if !(prec.min_positive()..=prec.max_value()).contains(&h2) {
        return Err(s.err(
            "dt",
            sv.dt,
            &format!(
                "h = dt / substeps = {h:e} s: h² = {h2:e} must be within [{:.3e}, {:.3e}] in {} (a·h², docs/MODEL.md §2)",
                prec.min_positive(),
                prec.max_value(),
                prec.name()
            ),
        ));
    }
    if !(sv.omega.is_finite() && sv.omega > 0.0 && sv.omega <= 2.0) {
        return Err(s.err("omega", sv.omega, "must be in (0, 2]"));
    }
    Ok(())
}

fn check_forces(scene: &Scene) -> Result<(), SceneError> {
    let prec = scene.solver.precision;
    let f = ItemCheck::at(Item::Forces, None, prec);
    let g = scene.forces.gravity;
    if !g.is_finite() {
        return Err(f.err("gravity", g, "must be finite (no NaN or infinity)"));
    }
    if g.abs().max_element() > prec.max_value() {
        return Err(f.err(
            "gravity",
            g,
            &format!(
                "must be representable in {} (|g| ≤ {:.3e})",
                prec.name(),
                prec.max_value()
            ),
        ));
    }
    // The pipeline adds a·h² to every displacement each substep
    // (docs/MODEL.md §2): a length, so the length range applies, and a
    // non-zero component must not round to 0.
    let h = scene.solver.h();
    let gh2 = g * (h * h);
    if gh2.abs().max_element() > prec.max_length() {
        return Err(f.err(
            "gravity",
            g,
            &format!(
                "g·h² = {gh2} m per substep (h = {h:e} s) exceeds ±{:.3e} m in {}",
                prec.max_length(),
                prec.name()
            ),
        ));
    }
    for k in 0..3 {
        if g[k] != 0.0 && gh2[k].abs() < prec.min_positive() {
            return Err(f.err(
                "gravity",
                g,
                &format!(
                    "g·h² = {gh2} m per substep: a non-zero component rounds to 0 or a subnormal in {} (use 0, or a longer dt)",
                    prec.name()
                ),
            ));
        }
    }
    let dmp = scene.forces.damping;
    if !(dmp.is_finite() && (0.0..=1.0).contains(&dmp)) {
        return Err(f.err("damping", dmp, "must be in [0, 1] (docs/MODEL.md §2)"));
    }
    Ok(())
}

/// Friction coefficients finite and ≥ 0, restitution in [0, 1]
/// (docs/MODEL.md §3.2, §3.3), for the scene's material and each
/// collider's own (reported as `colliders[k]`, field `material.…`). Any
/// μ ≥ 0 is physical (rubber on rubber exceeds 1); e > 1 would add energy
/// at every bounce.
fn check_material(scene: &Scene) -> Result<(), SceneError> {
    let prec = scene.solver.precision;
    check_coefficients(
        &ItemCheck::at(Item::Material, None, prec),
        "",
        &scene.material,
    )?;
    let n = scene.colliders.len();
    if scene.collider_materials.len() > n {
        return Err(ItemCheck::at(Item::Collider, Some(n), prec).err(
            "material",
            scene.collider_materials[n],
            &format!(
                "has no collider: the scene has {n} (collider_materials is longer than colliders)"
            ),
        ));
    }
    for (k, m) in scene.collider_materials.iter().enumerate() {
        if let Some(m) = m {
            check_coefficients(
                &ItemCheck::at(Item::Collider, Some(k), prec),
                "material.",
                m,
            )?;
        }
    }
    Ok(())
}

/// One material's rules, its fields named `prefix` + field.
fn check_coefficients(c: &ItemCheck, prefix: &str, m: &Material) -> Result<(), SceneError> {
    for (field, v) in [
        ("static_friction", m.static_friction),
        ("kinetic_friction", m.kinetic_friction),
    ] {
        if !(v.is_finite() && v >= 0.0) {
            let field = format!("{prefix}{field}");
            return Err(c.err(&field, v, "must be finite and >= 0 (docs/MODEL.md §3.2)"));
        }
    }
    let e = m.restitution;
    if !(e.is_finite() && (0.0..=1.0).contains(&e)) {
        let field = format!("{prefix}restitution");
        return Err(c.err(&field, e, "must be in [0, 1] (docs/MODEL.md §3.3)"));
    }
    Ok(())
}

impl Scene {
    /// Checks every rule with the default [`Limits`] and returns the
    /// [`Plan`] of stages this scene needs, or the first rule broken. Never
    /// panics; the scene is not changed. The plan holds one copy of the
    /// scene (use [`Scene::into_plan`] to move it instead).
    pub fn validate(&self) -> Result<Plan, SceneError> {
        self.validate_with(&Limits::default())
    }

    /// [`Scene::validate`] with explicit size limits.
    pub fn validate_with(&self, limits: &Limits) -> Result<Plan, SceneError> {
        self.clone().into_plan_with(limits)
    }

    /// Validates with the default [`Limits`] and moves the scene into the
    /// plan without copying it. On error the scene is dropped; use
    /// [`Scene::validate`] to keep it.
    pub fn into_plan(self) -> Result<Plan, SceneError> {
        self.into_plan_with(&Limits::default())
    }

    fn into_plan_with(mut self, limits: &Limits) -> Result<Plan, SceneError> {
        let checked = self.check(limits)?;
        Ok(Plan::assemble(self, checked))
    }

    /// Every rule, in order: builder errors, sizes (before any allocation),
    /// then the substeps and iterations the scene left unset are chosen
    /// ([`crate::advice::choose`], written into this copy of the scene),
    /// then solver, forces, particles, items, collisions, stages.
    ///
    /// Values are checked in the scene's precision (docs/MODEL.md §7): every
    /// point and displacement within ±[`Precision::max_length`], radii in
    /// [[`Precision::min_length`], `max_length`], inverse masses 0 or within
    /// [MIN_POSITIVE, MAX / 4], h² normal and finite, a·h² and v·h within
    /// the length range, normals of reasonable length.
    fn check(&mut self, limits: &Limits) -> Result<Checked, SceneError> {
        if let Some(e) = self.builder_error() {
            return Err(e.clone());
        }
        let memory = check_size(self, limits)?;
        let chosen = crate::advice::choose(self);
        check_solver(self)?;
        check_forces(self)?;
        check_material(self)?;
        self.check_particles()?;
        let (bar_rest, anchor_distance) = self.check_constraints()?;
        let p = &self.particles;
        let max_radius = (0..p.len()).map(|i| p.radius.get(i)).fold(0.0f64, f64::max);
        let (stages, cell_size) = self.stages_and_cell(max_radius)?;
        Ok(Checked {
            stages,
            bar_rest,
            anchor_distance,
            cell_size,
            max_radius,
            memory,
            chosen,
        })
    }

    /// Positions, initial velocities (their displacement v·h must fit the
    /// precision), radii and inverse masses.
    fn check_particles(&self) -> Result<(), SceneError> {
        let prec = self.solver.precision;
        let p = &self.particles;
        let n = p.len();
        for (i, x) in p.positions.iter().enumerate() {
            ItemCheck::at(Item::Particle, Some(i), prec).vec("position", *x)?;
        }
        let h = self.solver.h();
        if !p.velocities.is_empty() {
            if p.velocities.len() != n {
                return Err(SceneError::new(
                    Item::Particle,
                    None,
                    "velocities",
                    p.velocities.len(),
                    format!("must be empty or have one entry per particle ({n})"),
                ));
            }
            for (i, v) in p.velocities.iter().enumerate() {
                let c = ItemCheck::at(Item::Particle, Some(i), prec);
                if !v.is_finite() {
                    return Err(c.err("velocity", *v, "must be finite (no NaN or infinity)"));
                }
                // The initial displacement d = v·h (docs/MODEL.md §1) is a
                // length the pipeline adds to x.
                let d = *v * h;
                if d.abs().max_element() > prec.max_length() {
                    return Err(c.err(
                        "velocity",
                        *v,
                        &format!(
                            "v·h = {d} m per substep (h = {h:e} s) exceeds ±{:.3e} m in {}",
                            prec.max_length(),
                            prec.name()
                        ),
                    ));
                }
            }
        }
        attribute("radius", &p.radius, n, prec, |v, f, x| v.radius(f, x))?;
        attribute("inv_mass", &p.inv_mass, n, prec, |v, f, x| v.inv_mass(f, x))?;

        Ok(())
    }

    /// Bars, anchors, guides and colliders; returns the bars' rest lengths
    /// and the anchors' distances (given, or the initial ones).
    fn check_constraints(&self) -> Result<(Vec<f64>, Vec<f64>), SceneError> {
        let prec = self.solver.precision;
        let p = &self.particles;
        let n = p.len();
        let mut bar_rest = Vec::with_capacity(self.bars.len());
        for (i, b) in self.bars.iter().enumerate() {
            let v = ItemCheck::at(Item::Bar, Some(i), prec);
            v.particle("a", b.a, n)?;
            v.particle("b", b.b, n)?;
            if b.a == b.b {
                return Err(v.err("b", b.b, "a bar must join two different particles"));
            }
            let rest = match b.length {
                Some(l) => {
                    v.length("length", l)?;
                    l
                }
                None => p.positions[b.a as usize].distance(p.positions[b.b as usize]),
            };
            bar_rest.push(rest);
        }
        let mut anchor_distance = Vec::with_capacity(self.anchors.len());
        for (i, a) in self.anchors.iter().enumerate() {
            let v = ItemCheck::at(Item::Anchor, Some(i), prec);
            v.particle("particle", a.particle, n)?;
            v.vec("point", a.point)?;
            let d = match a.distance {
                Some(d) => {
                    v.length("distance", d)?;
                    d
                }
                None => p.positions[a.particle as usize].distance(a.point),
            };
            anchor_distance.push(d);
        }
        for (i, g) in self.guides.iter().enumerate() {
            let v = ItemCheck::at(Item::Guide, Some(i), prec);
            v.particle("particle", g.particle, n)?;
            guide_shape(&v, &g.shape)?;
            v.length("distance", g.distance)?;
        }
        for (i, c) in self.colliders.iter().enumerate() {
            collider(&ItemCheck::at(Item::Collider, Some(i), prec), c)?;
        }
        Ok((bar_rest, anchor_distance))
    }

    /// The stages the scene needs (docs/MODEL.md §8) and the grid's cell
    /// size, with the collision and iteration rules.
    fn stages_and_cell(&self, max_radius: f64) -> Result<(Stages, Option<f64>), SceneError> {
        let prec = self.solver.precision;
        let n = self.particles.len();
        let p = &self.particles;
        let mut stages = Stages::default();
        let any_free = (0..n).any(|i| p.inv_mass.get(i) > 0.0);
        if any_free {
            stages.insert(Stage::Integrate);
        }
        if !self.bars.is_empty() {
            stages.insert(Stage::Bars);
        }
        if !self.anchors.is_empty() {
            stages.insert(Stage::Anchors);
        }
        if !self.guides.is_empty() {
            stages.insert(Stage::Guides);
        }
        if !self.colliders.is_empty() && n > 0 {
            stages.insert(Stage::Colliders);
        }
        // A fixed cell size is checked even where no grid is built (no
        // collisions, or fewer than two particles): a NaN in the scene must
        // not pass silently and turn up when the scene is edited later.
        if let CellSize::Fixed(c) = self.collisions.cell_size {
            ItemCheck::at(Item::Collisions, None, prec).positive("cell_size", c)?;
        }
        if let Some(v) = self.collisions.max_depenetration_speed {
            // A speed > 0; its displacement per substep, v·h, is a length
            // the pipeline compares with (docs/MODEL.md §4.5).
            let c = ItemCheck::at(Item::Collisions, None, prec);
            c.positive("max_depenetration_speed", v)?;
            c.positive("max_depenetration_speed", v * self.solver.h())?;
        }
        let mut cell_size = None;
        if self.collisions.enabled && n > 1 {
            let cell = match self.collisions.cell_size {
                CellSize::Auto => 2.0 * max_radius * (1.0 + AUTO_CELL_MARGIN),
                CellSize::Fixed(c) => {
                    let v = ItemCheck::at(Item::Collisions, None, prec);
                    v.positive("cell_size", c)?;
                    if c < 2.0 * max_radius {
                        return Err(v.err(
                            "cell_size",
                            c,
                            &format!(
                                "must be at least the largest diameter {} (docs/MODEL.md §5), or contacts are missed",
                                2.0 * max_radius
                            ),
                        ));
                    }
                    c
                }
            };
            stages.insert(Stage::Grid);
            stages.insert(Stage::Contacts);
            cell_size = Some(cell);
        }
        // Restitution is a velocity correction after the relaxation, only
        // where there is something to bounce off (docs/MODEL.md §3.3).
        // A collider's own material replaces the scene's for its contacts,
        // so the stage is needed where contacts or some collider bounce.
        let colliders = stages.has(Stage::Colliders);
        let bounces = (stages.has(Stage::Contacts) && self.material.has_restitution())
            || (colliders
                && (0..self.colliders.len()).any(|k| self.collider_material(k).has_restitution()));
        if bounces && stages.has(Stage::Integrate) {
            stages.insert(Stage::Restitution);
        }
        if stages.relaxes() && self.solver.iterations == Some(0) {
            return Err(ItemCheck::at(Item::Solver, None, prec).err(
                "iterations",
                0,
                "must be >= 1 when the scene has constraints, contacts or colliders",
            ));
        }
        Ok((stages, cell_size))
    }
}

impl Plan {
    /// Checks kinematic targets ([`crate::Backend::set_kinematic`]) against
    /// this plan: see [`check_kinematic_targets`].
    pub fn check_kinematic(&self, targets: &[(u32, DVec3)]) -> Result<(), SceneError> {
        check_kinematic_targets(self, targets)
    }

    fn assemble(mut scene: Scene, c: Checked) -> Plan {
        normalise(&mut scene);
        let origin = scene_origin(&scene.particles.positions, c.max_radius);
        Plan {
            order: scene.solver.order,
            grid: scene.collisions.strategy,
            counts: (
                scene.solver.substeps.unwrap_or(1),
                scene.solver.iterations.unwrap_or(0),
            ),
            chosen: Arc::new(c.chosen),
            data: Arc::new(PlanData {
                scene,
                stages: c.stages,
                bar_rest: c.bar_rest,
                anchor_distance: c.anchor_distance,
                cell_size: c.cell_size,
                max_radius: c.max_radius,
                origin,
                memory: c.memory,
            }),
        }
    }
}

/// Validates kinematic targets against a plan: every index in range and
/// given once, every particle pinned, every target finite and within the
/// precision's length range (±[`Precision::max_length`], as positions are
/// at validation). Every backend's `set_kinematic` calls this (through
/// [`crate::backend::check_kinematic`]) so they reject exactly the same
/// input; nothing is allocated beyond a set of the given indices.
pub fn check_kinematic_targets(plan: &Plan, targets: &[(u32, DVec3)]) -> Result<(), SceneError> {
    let p = &plan.scene().particles;
    check_targets(p.len(), plan.scene().solver.precision, targets, |i| {
        p.inv_mass.get(i as usize)
    })
}

/// [`check_kinematic_targets`] over `n` particles in precision `prec`,
/// `inv_mass(i)` the inverse mass of particle i (asked only for indices in
/// range): what [`crate::settings::Settings::check_kinematic`] shares.
pub(crate) fn check_targets(
    n: usize,
    prec: Precision,
    targets: &[(u32, DVec3)],
    mut inv_mass: impl FnMut(u32) -> f64,
) -> Result<(), SceneError> {
    let mut seen = std::collections::HashSet::with_capacity(targets.len().min(n));
    for &(i, x) in targets {
        let v = ItemCheck::at(Item::Particle, Some(i as usize), prec);
        if i as usize >= n {
            return Err(v.err(
                "index",
                i,
                &format!("kinematic target out of range (the scene has {n} particles)"),
            ));
        }
        if !seen.insert(i) {
            return Err(v.err(
                "index",
                i,
                "kinematic target given more than once in one call",
            ));
        }
        let w = inv_mass(i);
        if w != 0.0 {
            return Err(v.err(
                "inv_mass",
                w,
                "kinematic targets are for pinned particles (inv_mass = 0)",
            ));
        }
        v.vec("kinematic position", x)?;
    }
    Ok(())
}

/// Checks a state given to [`crate::Backend::write_state`]: both slices as
/// long as the particle count, every position and displacement finite and
/// within the precision's length range (the rule of scene positions and of
/// [`check_kinematic_targets`]). A pinned particle may take any such
/// position and displacement: that is what `set_kinematic` leaves behind
/// (its displacement is its last move), so a saved state writes back as
/// it was read.
pub fn check_state(plan: &Plan, x: &[DVec3], d: &[DVec3]) -> Result<(), SceneError> {
    check_state_of(plan.len(), plan.scene().solver.precision, x, d)
}

/// [`check_state`] for `n` particles in precision `prec` (what
/// [`crate::settings::Settings::check_state`] shares).
pub(crate) fn check_state_of(
    n: usize,
    prec: Precision,
    x: &[DVec3],
    d: &[DVec3],
) -> Result<(), SceneError> {
    check_len("positions", x.len(), n)?;
    check_len("displacements", d.len(), n)?;
    for (i, (&xi, &di)) in x.iter().zip(d).enumerate() {
        let v = ItemCheck::at(Item::Particle, Some(i), prec);
        v.vec("position", xi)?;
        v.vec("displacement", di)?;
    }
    Ok(())
}
