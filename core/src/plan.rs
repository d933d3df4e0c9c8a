//! Validation (`Scene::validate`) and the [`Plan`]: the stages a scene needs,
//! and nothing else.
//!
//! Validation refuses, with the item, index, field, value and rule:
//! - builder mistakes recorded by [`crate::SceneBuilder`] (an index past the
//!   end, a block beyond the particle limit);
//! - scenes beyond the size [`Limits`] or whose [`MemoryEstimate`] exceeds
//!   the memory limit, before anything is allocated;
//! - values the solver's precision cannot carry (docs/MODEL.md §7): points,
//!   displacements v·h and a·h² beyond ±[`Precision::max_length`] (so every
//!   squared distance across the scene stays finite), radii below
//!   [`Precision::min_length`], inverse masses that round to 0 or overflow
//!   w_a + w_b, h² outside the normal range, degenerate normals;
//! - more than [`MAX_SWEEPS_PER_STEP`] substeps × iterations.

use crate::memory::MemoryEstimate;
use crate::scene::*;
use glam::DVec3;
use std::fmt;
use std::sync::Arc;

/// The kind of scene item an error is about.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Item {
    /// A particle.
    Particle,
    /// A bar.
    Bar,
    /// An anchor.
    Anchor,
    /// A guide.
    Guide,
    /// A collider.
    Collider,
    /// The forces.
    Forces,
    /// The collision settings.
    Collisions,
    /// The solver settings.
    Solver,
    /// The scene as a whole.
    Scene,
    /// A generator of a scene file (docs/SCENES.md).
    Generator,
}

impl fmt::Display for Item {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Item::Particle => "particle",
            Item::Bar => "bar",
            Item::Anchor => "anchor",
            Item::Guide => "guide",
            Item::Collider => "collider",
            Item::Forces => "forces",
            Item::Collisions => "collisions",
            Item::Solver => "solver",
            Item::Scene => "scene",
            Item::Generator => "generator",
        })
    }
}

/// An invalid scene: names the item, its index, the field, the value and the
/// rule it breaks.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{item}{} field `{field}` = {value}: {rule}", index.map(|i| format!(" {i}:")).unwrap_or_else(|| ":".into()))]
pub struct SceneError {
    /// The kind of item.
    pub item: Item,
    /// Its index, for items in a list.
    pub index: Option<usize>,
    /// The field (e.g. `radius`, `b`, `normal`).
    pub field: String,
    /// The offending value, printed.
    pub value: String,
    /// The rule broken.
    pub rule: String,
}

impl SceneError {
    /// Builds an error.
    pub fn new(
        item: Item,
        index: Option<usize>,
        field: impl Into<String>,
        value: impl fmt::Debug,
        rule: impl Into<String>,
    ) -> Self {
        SceneError {
            item,
            index,
            field: field.into(),
            value: crate::scene_file::file_style(&format!("{value:?}")),
            rule: rule.into(),
        }
    }
}

/// A pipeline stage (docs/MODEL.md §2–§6).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Stage {
    /// Verlet integration with damping (docs/MODEL.md §2).
    Integrate,
    /// Grid build (docs/MODEL.md §5).
    Grid,
    /// Particle–particle bars.
    Bars,
    /// Particle–point anchors.
    Anchors,
    /// Particle–shape guides.
    Guides,
    /// Particle–particle contacts.
    Contacts,
    /// Environment colliders.
    Colliders,
}

impl Stage {
    /// How many stages there are: the length of per-stage arrays
    /// ([`crate::StepStats::stage_runs`]).
    pub const COUNT: usize = 7;
    /// All stages in pipeline order.
    pub const ALL: [Stage; Stage::COUNT] = [
        Stage::Integrate,
        Stage::Grid,
        Stage::Bars,
        Stage::Anchors,
        Stage::Guides,
        Stage::Contacts,
        Stage::Colliders,
    ];
    /// Dense index (0..[`Stage::COUNT`]) for per-stage arrays.
    pub fn index(self) -> usize {
        self as usize
    }
    /// Lower-case name.
    pub fn name(self) -> &'static str {
        match self {
            Stage::Integrate => "integrate",
            Stage::Grid => "grid",
            Stage::Bars => "bars",
            Stage::Anchors => "anchors",
            Stage::Guides => "guides",
            Stage::Contacts => "contacts",
            Stage::Colliders => "colliders",
        }
    }
}

/// The set of stages a plan runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub struct Stages(u8);

impl Stages {
    /// Whether `s` is in the set.
    pub fn has(self, s: Stage) -> bool {
        self.0 & (1 << s.index()) != 0
    }
    /// Adds `s`.
    pub fn insert(&mut self, s: Stage) {
        self.0 |= 1 << s.index();
    }
    /// The stages in pipeline order.
    pub fn iter(self) -> impl Iterator<Item = Stage> {
        Stage::ALL.into_iter().filter(move |s| self.has(*s))
    }
    /// Whether any relaxation stage (bars … colliders) is present.
    pub fn relaxes(self) -> bool {
        [
            Stage::Bars,
            Stage::Anchors,
            Stage::Guides,
            Stage::Contacts,
            Stage::Colliders,
        ]
        .into_iter()
        .any(|s| self.has(s))
    }
}

/// A validated scene and the stages it needs. Created only by
/// [`Scene::validate`] (or [`Scene::into_plan`]); every backend is created
/// from one. Cloning is cheap: the scene and the derived data sit behind one
/// [`Arc`], so a backend keeping its own `Plan` copies a pointer, not the
/// scene.
///
/// The plan's scene is the validated scene with plane normals, line
/// directions and circle normals normalised once in f64 (a backend in f32
/// then gets unit vectors instead of rounding a long or short one).
#[derive(Clone, Debug, PartialEq)]
pub struct Plan {
    data: Arc<PlanData>,
    /// The relaxation order the backend runs: the scene's, or what a
    /// backend resolved [`Order::Auto`] to ([`Plan::with_order`]).
    order: Order,
    /// The grid strategy the backend runs: the scene's, or what a backend
    /// resolved [`GridStrategy::Auto`] to ([`Plan::with_grid`]).
    grid: GridStrategy,
    /// Substeps and iterations run: the scene's, or chosen
    /// ([`Plan::chosen`]).
    counts: (u32, u32),
    /// What was chosen for unset counts, and why.
    chosen: Arc<crate::advice::Chosen>,
}

#[derive(Debug, PartialEq)]
struct PlanData {
    scene: Scene,
    stages: Stages,
    bar_rest: Vec<f64>,
    anchor_distance: Vec<f64>,
    cell_size: Option<f64>,
    max_radius: f64,
    origin: DVec3,
    memory: MemoryEstimate,
}

impl Plan {
    /// The validated scene (normals and directions unit length).
    pub fn scene(&self) -> &Scene {
        &self.data.scene
    }
    /// The stages this scene needs.
    pub fn stages(&self) -> Stages {
        self.data.stages
    }
    /// Rest length of every bar (given, or the initial distance).
    pub fn bar_rest(&self) -> &[f64] {
        &self.data.bar_rest
    }
    /// Distance kept by every anchor (given, or the initial distance).
    pub fn anchor_distance(&self) -> &[f64] {
        &self.data.anchor_distance
    }
    /// The grid cell edge, when the plan has a grid.
    pub fn cell_size(&self) -> Option<f64> {
        self.data.cell_size
    }
    /// The largest particle radius (0 for an empty scene).
    pub fn max_radius(&self) -> f64 {
        self.data.max_radius
    }
    /// The solver's origin (docs/MODEL.md §7.1): backends store every
    /// position, point and shape as its offset from this point, and add it
    /// back when they report positions, so a scene far from the world's
    /// origin keeps the precision it has near it. Zero unless the particles'
    /// centre lies more than [`ORIGIN_SHIFT_EXTENTS`] extents from the
    /// world's origin; see [`scene_origin`].
    pub fn origin(&self) -> DVec3 {
        self.data.origin
    }
    /// Number of particles.
    pub fn len(&self) -> usize {
        self.data.scene.len()
    }
    /// True for a scene without particles.
    pub fn is_empty(&self) -> bool {
        self.data.scene.is_empty()
    }
    /// The integration step h = dt / substeps ([`Plan::substeps`]).
    pub fn h(&self) -> f64 {
        self.data.scene.solver.dt / self.substeps() as f64
    }
    /// Substeps per step: the scene's, or, where it left them unset, what
    /// validation chose from the scene ([`Plan::chosen`], docs/MODEL.md
    /// §4.6). The plan's scene holds the same value.
    pub fn substeps(&self) -> u32 {
        self.counts.0
    }
    /// Relaxation iterations per substep: the scene's, or what validation
    /// chose where it left them unset ([`Plan::chosen`]).
    pub fn iterations(&self) -> u32 {
        self.counts.1
    }
    /// What was chosen for the counts the scene left unset, and why
    /// (docs/MODEL.md §4.6): by validation, for the scene's order
    /// ([`Order::Auto`] as Gauss–Seidel), and again by a backend that
    /// resolves `Auto` to another order ([`Plan::with_chosen`]). The plan's
    /// scene holds validation's choice; what runs is [`Plan::substeps`] and
    /// [`Plan::iterations`].
    pub fn chosen(&self) -> &crate::advice::Chosen {
        &self.chosen
    }
    /// This plan with the unset counts chosen as `chosen` says (how a
    /// backend that resolves [`Order::Auto`] chooses them for its order,
    /// [`crate::advice::recount`]); counts the scene set are kept. More
    /// substeps only shorten h, which every rule of validation on h
    /// (v·h, g·h² within the length range) still meets.
    pub fn with_chosen(&self, chosen: crate::advice::Chosen) -> Plan {
        let mut p = self.clone();
        if let Some(c) = &chosen.substeps {
            p.counts.0 = c.value;
        }
        if let Some(c) = &chosen.iterations {
            p.counts.1 = c.value;
        }
        p.chosen = Arc::new(chosen);
        p
    }
    /// The damping factor applied per substep, δ_h = δ^(h/dt) (docs/MODEL.md
    /// §2): the scene's δ is per base step dt, so s substeps of δ_h damp
    /// exactly as one step of δ and the substep count — a speed/accuracy
    /// knob — does not change the model. δ = 0 and δ = 1 are kept exactly.
    pub fn damping_per_substep(&self) -> f64 {
        self.data.scene.forces.damping_per_substep(self.substeps())
    }
    /// Bytes this plan and core's host structures need for it (see
    /// [`MemoryEstimate`]; a backend's own figure is its
    /// [`crate::BackendInfo::memory`]); computed from the scene's counts
    /// before validation allocated anything.
    pub fn memory_estimate(&self) -> MemoryEstimate {
        let s = &self.data.scene;
        if self.order == s.solver.order && self.grid == s.collisions.strategy {
            self.data.memory
        } else {
            MemoryEstimate::for_settings(s, self.order, self.grid)
        }
    }
    /// This plan with the relaxation order `order` (how a backend resolves
    /// [`Order::Auto`]): the same scene and derived data behind the same
    /// [`Arc`] (nothing is copied), [`Plan::order`] set, the memory estimate
    /// computed for that order.
    pub fn with_order(&self, order: Order) -> Plan {
        Plan {
            order,
            ..self.clone()
        }
    }
    /// This plan with the grid strategy `grid` (how a backend resolves
    /// [`GridStrategy::Auto`]), as [`Plan::with_order`].
    pub fn with_grid(&self, grid: GridStrategy) -> Plan {
        Plan {
            grid,
            ..self.clone()
        }
    }
    /// The grid strategy this plan runs: the scene's
    /// `collisions.strategy`, or, on a plan a backend resolved, what
    /// [`GridStrategy::Auto`] became there ([`Plan::with_grid`]).
    pub fn grid(&self) -> GridStrategy {
        self.grid
    }
    /// The relaxation order this plan runs: the scene's `solver.order`, or,
    /// on a plan a backend resolved, what [`Order::Auto`] became there
    /// ([`Plan::with_order`]; the scene itself keeps `Auto`).
    pub fn order(&self) -> Order {
        self.order
    }
    /// Checks kinematic targets ([`crate::Backend::set_kinematic`]) against
    /// this plan: see [`check_kinematic_targets`].
    pub fn check_kinematic(&self, targets: &[(u32, DVec3)]) -> Result<(), SceneError> {
        check_kinematic_targets(self, targets)
    }
}

/// Relative margin added to the automatic cell size (the largest diameter,
/// docs/MODEL.md §5) so that rounding in `floor(x / cell)` can never put two
/// touching particles two cells apart: the rounding error of `x / cell` is a
/// few ulps, far below 1e-4 cells for |x| / cell < 1e3 in f32 and far beyond
/// in f64.
pub const AUTO_CELL_MARGIN: f64 = 1e-4;

/// Hard ceiling on the particle count: indices are u32 and `u32::MAX` is
/// the "no particle" marker of the linked-cell lists. [`Limits`] may be
/// raised up to this, never beyond.
pub const MAX_INDEXABLE_PARTICLES: usize = (u32::MAX - 1) as usize;

/// The default largest particle count, 2²⁴ = 16 777 216 ([`Limits`]).
/// At this size the serial backend alone needs, in f32 ([`crate::memory::host_bytes`]),
/// 0.40 GB without contacts, 0.74 GB with linked or sorted cells and
/// 5.7 GB with multi-cell contacts, and the plan another 0.40–1.07 GB: more
/// than a test run or a desktop simulation should take without a deliberate
/// choice; the benches stop at 10⁶. Raise it with [`Limits::max_particles`]
/// on a large machine.
pub const MAX_PARTICLES: usize = 1 << 24;

/// The default largest number of bars, anchors, guides, colliders and
/// polyline vertices together, 2²⁶: a shear cloth has about four bars per
/// particle, so this admits one of [`MAX_PARTICLES`].
pub const MAX_ITEMS: usize = 1 << 26;

/// The default memory ceiling, 2³⁵ B = 32 GiB: validation refuses a scene
/// whose plan plus core's host structures ([`MemoryEstimate::total`])
/// would need more, before anything is allocated.
pub const MAX_BYTES: u64 = 1 << 35;

/// The largest substeps × iterations per step, 2²⁰. A step runs that many
/// relaxation sweeps over every constraint, so at 2²⁰ one step of a
/// 10⁴-particle scene is ~10¹⁰ projections (hours on the serial backend):
/// a larger product is a typo (`u32::MAX` used to pass), not a setting.
/// Substeps alone are bounded by the same number (iterations 0 still runs
/// the substeps); h = dt / substeps is checked on its own (h² must be a
/// normal, finite number of the precision).
pub const MAX_SWEEPS_PER_STEP: u64 = 1 << 20;

/// Shortest and longest accepted length of a plane normal, line direction
/// or circle normal (before normalisation). Inside [1e-12, 1e12] the
/// squared length (1e-24 … 1e24) and its products with coordinates stay
/// well inside f32's normal range; outside it the vector is a unit mistake
/// or the remains of a degenerate computation (in f32 a plane normal of
/// length 1e20 or 1e-30 had no effect: its square over- or underflows).
/// Validation normalises accepted vectors once in f64, so backends get unit
/// vectors.
pub const NORMAL_LENGTH_RANGE: (f64, f64) = (1e-12, 1e12);

/// Size limits checked by [`Scene::validate_with`] and
/// [`crate::SceneBuilder`] before anything large is allocated.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Limits {
    /// Largest particle count (default [`MAX_PARTICLES`]; at most
    /// [`MAX_INDEXABLE_PARTICLES`]).
    pub max_particles: usize,
    /// Largest number of bars + anchors + guides + colliders + polyline
    /// vertices (default [`MAX_ITEMS`]).
    pub max_items: usize,
    /// Largest [`MemoryEstimate::total`] in bytes (default [`MAX_BYTES`]).
    pub max_bytes: u64,
}

impl Default for Limits {
    fn default() -> Self {
        Limits {
            max_particles: MAX_PARTICLES,
            max_items: MAX_ITEMS,
            max_bytes: MAX_BYTES,
        }
    }
}

impl Limits {
    /// The particle limit actually applied (never above the index range).
    pub fn particles(&self) -> usize {
        self.max_particles.min(MAX_INDEXABLE_PARTICLES)
    }
}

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

struct V {
    item: Item,
    index: Option<usize>,
    prec: Precision,
}

impl V {
    fn at(item: Item, index: Option<usize>, prec: Precision) -> Self {
        V { item, index, prec }
    }
    fn err(&self, field: &str, value: impl fmt::Debug, rule: &str) -> SceneError {
        SceneError::new(self.item, self.index, field, value, rule)
    }
    /// A point or displacement: finite, and every component within the
    /// precision's length range ([`Precision::max_length`]).
    fn vec(&self, field: &str, v: DVec3) -> Result<(), SceneError> {
        if !v.is_finite() {
            return Err(self.err(field, v, "must be finite (no NaN or infinity)"));
        }
        let l = self.prec.max_length();
        if v.abs().max_element() > l {
            return Err(self.err(
                field,
                v,
                &format!(
                    "every component must be within ±{l:.3e} m in {}: beyond, squared distances across the scene overflow (docs/MODEL.md §7)",
                    self.prec.name()
                ),
            ));
        }
        Ok(())
    }
    /// A plane normal, line direction or circle normal: length within
    /// [`NORMAL_LENGTH_RANGE`]. Returns the length.
    fn direction(&self, field: &str, v: DVec3) -> Result<f64, SceneError> {
        if !v.is_finite() {
            return Err(self.err(field, v, "must be finite (no NaN or infinity)"));
        }
        let l = v.length();
        let (lo, hi) = NORMAL_LENGTH_RANGE;
        if l == 0.0 {
            return Err(self.err(field, v, "must be non-zero"));
        }
        if !(lo..=hi).contains(&l) {
            return Err(self.err(
                field,
                v,
                &format!("length {l:e} is degenerate: must be in [{lo:e}, {hi:e}] (it is normalised in f64)"),
            ));
        }
        Ok(l)
    }
    /// A length (m), >= 0 and at most [`Precision::max_length`].
    fn length(&self, field: &str, v: f64) -> Result<(), SceneError> {
        if !(v.is_finite() && v >= 0.0) {
            return Err(self.err(field, v, "must be finite and >= 0"));
        }
        self.at_most_length(field, v)
    }
    fn at_most_length(&self, field: &str, v: f64) -> Result<(), SceneError> {
        let l = self.prec.max_length();
        if v > l {
            return Err(self.err(
                field,
                v,
                &format!(
                    "must be at most {l:.3e} m in {}: beyond, its square overflows (docs/MODEL.md §7)",
                    self.prec.name()
                ),
            ));
        }
        Ok(())
    }
    /// A positive length: > 0 and within the length range.
    fn positive(&self, field: &str, v: f64) -> Result<(), SceneError> {
        if !(v.is_finite() && v > 0.0) {
            return Err(self.err(field, v, "must be finite and > 0"));
        }
        self.at_most_length(field, v)
    }
    /// A radius: positive, and its square a normal number of the precision.
    fn radius(&self, field: &str, v: f64) -> Result<(), SceneError> {
        self.positive(field, v)?;
        let lo = self.prec.min_length();
        if v < lo {
            return Err(self.err(
                field,
                v,
                &format!(
                    "must be at least {lo:.3e} m in {}: below, (r_a + r_b)² is subnormal or 0 and contacts are lost",
                    self.prec.name()
                ),
            ));
        }
        Ok(())
    }
    /// An inverse mass: 0 (pinned) or within [MIN_POSITIVE, MAX / 4] of the
    /// precision.
    fn inv_mass(&self, field: &str, w: f64) -> Result<(), SceneError> {
        if !(w.is_finite() && w >= 0.0) {
            return Err(self.err(field, w, "must be finite and >= 0"));
        }
        if w == 0.0 {
            return Ok(());
        }
        let (lo, hi) = (self.prec.min_positive(), self.prec.max_value() / 4.0);
        if w < lo {
            return Err(self.err(
                field,
                w,
                &format!(
                    "non-zero but below {lo:.3e}, it rounds to 0 or a subnormal in {} and the particle would be pinned: use 0 to pin it",
                    self.prec.name()
                ),
            ));
        }
        if w > hi {
            return Err(self.err(
                field,
                w,
                &format!(
                    "must be at most {hi:.3e} in {}: beyond, w_a + w_b of a pair overflows (docs/MODEL.md §3)",
                    self.prec.name()
                ),
            ));
        }
        Ok(())
    }
    fn particle(&self, field: &str, i: u32, n: usize) -> Result<(), SceneError> {
        if (i as usize) < n {
            Ok(())
        } else {
            Err(self.err(
                field,
                i,
                &format!("particle index out of range (the scene has {n} particles)"),
            ))
        }
    }
}

fn attribute(
    field: &str,
    a: &Attribute,
    n: usize,
    prec: Precision,
    check: impl Fn(&V, &str, f64) -> Result<(), SceneError>,
) -> Result<(), SceneError> {
    match a {
        Attribute::Uniform(v) => check(&V::at(Item::Particle, None, prec), field, *v),
        Attribute::PerParticle(vs) => {
            if vs.len() != n {
                return Err(SceneError::new(
                    Item::Particle,
                    None,
                    field,
                    vs.len(),
                    format!("per-particle list length must equal the particle count {n}"),
                ));
            }
            for (i, v) in vs.iter().enumerate() {
                check(&V::at(Item::Particle, Some(i), prec), field, *v)?;
            }
            Ok(())
        }
    }
}

fn guide_shape(v: &V, s: &GuideShape) -> Result<(), SceneError> {
    match s {
        GuideShape::Plane { point, normal } => {
            v.vec("shape.point", *point)?;
            v.direction("shape.normal", *normal).map(|_| ())
        }
        GuideShape::Line { point, direction } => {
            v.vec("shape.point", *point)?;
            v.direction("shape.direction", *direction).map(|_| ())
        }
        GuideShape::Segment { a, b } => {
            v.vec("shape.a", *a)?;
            v.vec("shape.b", *b)
        }
        GuideShape::Circle {
            center,
            normal,
            radius,
        } => {
            v.vec("shape.center", *center)?;
            v.direction("shape.normal", *normal)?;
            v.positive("shape.radius", *radius)
        }
        GuideShape::Polyline { points, .. } => {
            if points.len() < 2 {
                return Err(v.err(
                    "shape.points",
                    points.len(),
                    "a polyline needs at least 2 points",
                ));
            }
            for p in points {
                v.vec("shape.points", *p)?;
            }
            Ok(())
        }
    }
}

fn collider(v: &V, c: &Collider) -> Result<(), SceneError> {
    match c {
        Collider::Plane { point, normal } => {
            v.vec("point", *point)?;
            v.direction("normal", *normal).map(|_| ())
        }
        Collider::Box { min, max, .. } => {
            v.vec("min", *min)?;
            v.vec("max", *max)?;
            if max.cmpgt(*min).all() {
                Ok(())
            } else {
                Err(v.err("max", *max, &format!("must exceed min {min} on every axis")))
            }
        }
        Collider::Sphere { center, radius, .. } => {
            v.vec("center", *center)?;
            v.positive("radius", *radius)
        }
        Collider::Capsule { a, b, radius } => {
            v.vec("a", *a)?;
            v.vec("b", *b)?;
            v.positive("radius", *radius)
        }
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
    let s = V::at(Item::Solver, None, prec);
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
    let f = V::at(Item::Forces, None, prec);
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
            V::at(Item::Particle, Some(i), prec).vec("position", *x)?;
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
                let c = V::at(Item::Particle, Some(i), prec);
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
            let v = V::at(Item::Bar, Some(i), prec);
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
            let v = V::at(Item::Anchor, Some(i), prec);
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
            let v = V::at(Item::Guide, Some(i), prec);
            v.particle("particle", g.particle, n)?;
            guide_shape(&v, &g.shape)?;
            v.length("distance", g.distance)?;
        }
        for (i, c) in self.colliders.iter().enumerate() {
            collider(&V::at(Item::Collider, Some(i), prec), c)?;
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
            V::at(Item::Collisions, None, prec).positive("cell_size", c)?;
        }
        if let Some(v) = self.collisions.max_depenetration_speed {
            // A speed > 0; its displacement per substep, v·h, is a length
            // the pipeline compares with (docs/MODEL.md §4.5).
            let c = V::at(Item::Collisions, None, prec);
            c.positive("max_depenetration_speed", v)?;
            c.positive("max_depenetration_speed", v * self.solver.h())?;
        }
        let mut cell_size = None;
        if self.collisions.enabled && n > 1 {
            let cell = match self.collisions.cell_size {
                CellSize::Auto => 2.0 * max_radius * (1.0 + AUTO_CELL_MARGIN),
                CellSize::Fixed(c) => {
                    let v = V::at(Item::Collisions, None, prec);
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
        if stages.relaxes() && self.solver.iterations == Some(0) {
            return Err(V::at(Item::Solver, None, prec).err(
                "iterations",
                0,
                "must be >= 1 when the scene has constraints, contacts or colliders",
            ));
        }
        Ok((stages, cell_size))
    }
}

impl Plan {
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

/// How many extents from the world's origin the particles' centre must lie
/// before [`scene_origin`] moves the solver's origin to it: nearer than
/// that, a shift gains at most log₂ 8 = 3 bits and would only change
/// results that are already as precise as the scene allows.
pub const ORIGIN_SHIFT_EXTENTS: f64 = 8.0;

/// The solver's origin for particles at `positions` with largest radius
/// `max_radius` (docs/MODEL.md §7.1).
///
/// The extent e is the largest side of the particles' bounding box, at
/// least one diameter (at least 2⁻⁶⁰ m for point particles). When the box's
/// centre c lies within [`ORIGIN_SHIFT_EXTENTS`]·e of the world's origin
/// (in every coordinate) the origin stays at zero. Otherwise it is c rounded
/// to a multiple of q = 2^⌈log₂ e⌉: a point with few significant bits, so
/// that `p − origin` is exact in f64 for every position p of the scene (p
/// and the origin are both multiples of p's spacing, and the difference is
/// smaller than p), and a state in f32 holds the correctly rounded offset,
/// at most 1.5·e from zero in every coordinate.
pub fn scene_origin(positions: &[DVec3], max_radius: f64) -> DVec3 {
    let Some(first) = positions.first() else {
        return DVec3::ZERO;
    };
    let (lo, hi) = positions
        .iter()
        .fold((*first, *first), |(lo, hi), p| (lo.min(*p), hi.max(*p)));
    let extent = (hi - lo)
        .max_element()
        .max(2.0 * max_radius)
        .max(f64::powi(2.0, -60));
    let centre = 0.5 * lo + 0.5 * hi;
    if centre.abs().max_element() <= ORIGIN_SHIFT_EXTENTS * extent {
        return DVec3::ZERO;
    }
    let q = extent.log2().ceil().exp2();
    (centre / q).round() * q
}

/// Validates kinematic targets against a plan: every index in range and
/// given once, every particle pinned, every target finite and within the
/// precision's length range (±[`Precision::max_length`], as positions are
/// at validation). Every backend's `set_kinematic` calls this (through
/// [`crate::backend::check_kinematic`]) so they reject exactly the same
/// input; nothing is allocated beyond a set of the given indices.
pub fn check_kinematic_targets(plan: &Plan, targets: &[(u32, DVec3)]) -> Result<(), SceneError> {
    let p = &plan.scene().particles;
    let prec = plan.scene().solver.precision;
    let mut seen = std::collections::HashSet::with_capacity(targets.len().min(p.len()));
    for &(i, x) in targets {
        let v = V::at(Item::Particle, Some(i as usize), prec);
        if i as usize >= p.len() {
            return Err(v.err(
                "index",
                i,
                &format!(
                    "kinematic target out of range (the scene has {} particles)",
                    p.len()
                ),
            ));
        }
        if !seen.insert(i) {
            return Err(v.err(
                "index",
                i,
                "kinematic target given more than once in one call",
            ));
        }
        let w = p.inv_mass.get(i as usize);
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
    let n = plan.len();
    let prec = plan.scene().solver.precision;
    for (field, len) in [("positions", x.len()), ("displacements", d.len())] {
        if len != n {
            return Err(SceneError::new(
                Item::Scene,
                None,
                field,
                len,
                format!("state length must equal the particle count {n}"),
            ));
        }
    }
    for (i, (&xi, &di)) in x.iter().zip(d).enumerate() {
        let v = V::at(Item::Particle, Some(i), prec);
        v.vec("position", xi)?;
        v.vec("displacement", di)?;
    }
    Ok(())
}
