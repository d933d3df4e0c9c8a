//! Validation (`Scene::validate`) and the [`Plan`]: the stages a scene needs,
//! and nothing else (DESIGN §5).

use crate::scene::*;
use glam::DVec3;
use std::fmt;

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
            value: format!("{value:?}"),
            rule: rule.into(),
        }
    }
}

/// A pipeline stage (DESIGN §3).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Stage {
    /// Verlet integration with damping (seed eq. 7).
    Integrate,
    /// Grid build (seed §3.2).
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
    /// All stages in pipeline order.
    pub const ALL: [Stage; 7] = [
        Stage::Integrate,
        Stage::Grid,
        Stage::Bars,
        Stage::Anchors,
        Stage::Guides,
        Stage::Contacts,
        Stage::Colliders,
    ];
    /// Dense index (0..7) for per-stage arrays.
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
/// [`Scene::validate`]; every backend is created from one.
#[derive(Clone, Debug, PartialEq)]
pub struct Plan {
    scene: Scene,
    stages: Stages,
    bar_rest: Vec<f64>,
    anchor_distance: Vec<f64>,
    cell_size: Option<f64>,
    max_radius: f64,
}

impl Plan {
    /// The validated scene.
    pub fn scene(&self) -> &Scene {
        &self.scene
    }
    /// The stages this scene needs.
    pub fn stages(&self) -> Stages {
        self.stages
    }
    /// Rest length of every bar (given, or the initial distance).
    pub fn bar_rest(&self) -> &[f64] {
        &self.bar_rest
    }
    /// Distance kept by every anchor (given, or the initial distance).
    pub fn anchor_distance(&self) -> &[f64] {
        &self.anchor_distance
    }
    /// The grid cell edge, when the plan has a grid.
    pub fn cell_size(&self) -> Option<f64> {
        self.cell_size
    }
    /// The largest particle radius (0 for an empty scene).
    pub fn max_radius(&self) -> f64 {
        self.max_radius
    }
    /// Number of particles.
    pub fn len(&self) -> usize {
        self.scene.len()
    }
    /// True for a scene without particles.
    pub fn is_empty(&self) -> bool {
        self.scene.is_empty()
    }
    /// The integration step h = dt / substeps.
    pub fn h(&self) -> f64 {
        self.scene.solver.h()
    }
    /// The damping factor applied per substep, δ_h = δ^(h/dt) (docs/MODEL.md
    /// §2): the scene's δ is per base step dt, so s substeps of δ_h damp
    /// exactly as one step of δ and the substep count — a speed/accuracy
    /// knob — does not change the model. δ = 0 and δ = 1 are kept exactly.
    pub fn damping_per_substep(&self) -> f64 {
        self.scene
            .forces
            .damping_per_substep(self.scene.solver.substeps)
    }
}

/// Relative margin added to the automatic cell size (the largest diameter,
/// seed §3.2) so that rounding in `floor(x / cell)` can never put two
/// touching particles two cells apart: the rounding error of `x / cell` is a
/// few ulps, far below 1e-4 cells for |x| / cell < 1e3 in f32 and far beyond
/// in f64.
pub const AUTO_CELL_MARGIN: f64 = 1e-4;

/// Largest particle count: indices are u32 and `u32::MAX` is the "no
/// particle" marker of the linked-cell lists.
pub const MAX_PARTICLES: usize = (u32::MAX - 1) as usize;

fn finite3(v: DVec3) -> bool {
    v.is_finite()
}

struct V<'a> {
    item: Item,
    index: Option<usize>,
    _p: std::marker::PhantomData<&'a ()>,
}

impl V<'_> {
    fn at(item: Item, index: Option<usize>) -> Self {
        V {
            item,
            index,
            _p: std::marker::PhantomData,
        }
    }
    fn err(&self, field: &str, value: impl fmt::Debug, rule: &str) -> SceneError {
        SceneError::new(self.item, self.index, field, value, rule)
    }
    fn vec(&self, field: &str, v: DVec3) -> Result<(), SceneError> {
        if finite3(v) {
            Ok(())
        } else {
            Err(self.err(field, v, "must be finite (no NaN or infinity)"))
        }
    }
    fn nonzero(&self, field: &str, v: DVec3) -> Result<(), SceneError> {
        self.vec(field, v)?;
        if v.length_squared() > 0.0 {
            Ok(())
        } else {
            Err(self.err(field, v, "must be non-zero"))
        }
    }
    fn positive(&self, field: &str, v: f64) -> Result<(), SceneError> {
        if v.is_finite() && v > 0.0 {
            Ok(())
        } else {
            Err(self.err(field, v, "must be finite and > 0"))
        }
    }
    fn non_negative(&self, field: &str, v: f64) -> Result<(), SceneError> {
        if v.is_finite() && v >= 0.0 {
            Ok(())
        } else {
            Err(self.err(field, v, "must be finite and >= 0"))
        }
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
    check: impl Fn(&V, &str, f64) -> Result<(), SceneError>,
) -> Result<(), SceneError> {
    match a {
        Attribute::Uniform(v) => check(&V::at(Item::Particle, None), field, *v),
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
                check(&V::at(Item::Particle, Some(i)), field, *v)?;
            }
            Ok(())
        }
    }
}

fn guide_shape(v: &V, s: &GuideShape) -> Result<(), SceneError> {
    match s {
        GuideShape::Plane { point, normal } => {
            v.vec("shape.point", *point)?;
            v.nonzero("shape.normal", *normal)
        }
        GuideShape::Line { point, direction } => {
            v.vec("shape.point", *point)?;
            v.nonzero("shape.direction", *direction)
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
            v.nonzero("shape.normal", *normal)?;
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
            v.nonzero("normal", *normal)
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

impl Scene {
    /// Checks every rule and returns the [`Plan`] of stages this scene needs,
    /// or the first rule broken. Never panics; the scene is not changed.
    pub fn validate(&self) -> Result<Plan, SceneError> {
        let p = &self.particles;
        let n = p.len();
        if n > MAX_PARTICLES {
            return Err(SceneError::new(
                Item::Scene,
                None,
                "particles.positions",
                n,
                format!("at most {MAX_PARTICLES} particles"),
            ));
        }
        for (i, x) in p.positions.iter().enumerate() {
            V::at(Item::Particle, Some(i)).vec("position", *x)?;
        }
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
                V::at(Item::Particle, Some(i)).vec("velocity", *v)?;
            }
        }
        attribute("radius", &p.radius, n, |v, f, x| v.positive(f, x))?;
        attribute("inv_mass", &p.inv_mass, n, |v, f, x| v.non_negative(f, x))?;

        let mut bar_rest = Vec::with_capacity(self.bars.len());
        for (i, b) in self.bars.iter().enumerate() {
            let v = V::at(Item::Bar, Some(i));
            v.particle("a", b.a, n)?;
            v.particle("b", b.b, n)?;
            if b.a == b.b {
                return Err(v.err("b", b.b, "a bar must join two different particles"));
            }
            let rest = match b.length {
                Some(l) => {
                    v.non_negative("length", l)?;
                    l
                }
                None => p.positions[b.a as usize].distance(p.positions[b.b as usize]),
            };
            bar_rest.push(rest);
        }
        let mut anchor_distance = Vec::with_capacity(self.anchors.len());
        for (i, a) in self.anchors.iter().enumerate() {
            let v = V::at(Item::Anchor, Some(i));
            v.particle("particle", a.particle, n)?;
            v.vec("point", a.point)?;
            let d = match a.distance {
                Some(d) => {
                    v.non_negative("distance", d)?;
                    d
                }
                None => p.positions[a.particle as usize].distance(a.point),
            };
            anchor_distance.push(d);
        }
        for (i, g) in self.guides.iter().enumerate() {
            let v = V::at(Item::Guide, Some(i));
            v.particle("particle", g.particle, n)?;
            guide_shape(&v, &g.shape)?;
            v.non_negative("distance", g.distance)?;
        }
        for (i, c) in self.colliders.iter().enumerate() {
            collider(&V::at(Item::Collider, Some(i)), c)?;
        }

        let f = V::at(Item::Forces, None);
        f.vec("gravity", self.forces.gravity)?;
        let dmp = self.forces.damping;
        if !(dmp.is_finite() && (0.0..=1.0).contains(&dmp)) {
            return Err(f.err("damping", dmp, "must be in [0, 1] (seed eq. 7)"));
        }

        let s = V::at(Item::Solver, None);
        let sv = &self.solver;
        s.positive("dt", sv.dt)?;
        if sv.substeps == 0 {
            return Err(s.err("substeps", sv.substeps, "must be >= 1"));
        }
        if !(sv.omega.is_finite() && sv.omega > 0.0 && sv.omega <= 2.0) {
            return Err(s.err("omega", sv.omega, "must be in (0, 2]"));
        }

        let max_radius = (0..n).map(|i| p.radius.get(i)).fold(0.0f64, f64::max);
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
        let mut cell_size = None;
        if self.collisions.enabled && n > 1 {
            let cell = match self.collisions.cell_size {
                CellSize::Auto => 2.0 * max_radius * (1.0 + AUTO_CELL_MARGIN),
                CellSize::Fixed(c) => {
                    let v = V::at(Item::Collisions, None);
                    v.positive("cell_size", c)?;
                    if c < 2.0 * max_radius {
                        return Err(v.err(
                            "cell_size",
                            c,
                            &format!(
                                "must be at least the largest diameter {} (seed §3.2), or contacts are missed",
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
        if stages.relaxes() && sv.iterations == 0 {
            return Err(s.err(
                "iterations",
                0,
                "must be >= 1 when the scene has constraints, contacts or colliders",
            ));
        }
        Ok(Plan {
            scene: self.clone(),
            stages,
            bar_rest,
            anchor_distance,
            cell_size,
            max_radius,
        })
    }
}
