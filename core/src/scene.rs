//! The scene model: particles, constraints, colliders, forces,
//! collision and solver settings. Everything is serde-(de)serialisable; scene
//! files are JSON ([`Scene::from_json_str`], [`Scene::from_json_file`]).
//!
//! The scene is stored in f64. Backends convert it to the precision the
//! solver settings ask for when they are created.

use glam::DVec3;
use serde::{Deserialize, Serialize};

pub use crate::material::Material;
pub use crate::options::{GridStrategy, Order, Precision};

/// A per-particle attribute stored once when it is the same for every
/// particle (memory and bandwidth follow the scene, docs/MODEL.md §1).
///
/// In a scene file a number is a uniform value (`"radius": 0.25`) and a
/// list holds one value per particle (`"radius": [0.2, 0.3]`); the tagged
/// forms `{"uniform": x}` and `{"per_particle": [...]}` are read too.
#[derive(Clone, Debug, PartialEq)]
pub enum Attribute<T = f64> {
    /// One value for every particle.
    Uniform(T),
    /// One value per particle (length must equal the particle count).
    PerParticle(Vec<T>),
}

impl<T: Copy> Attribute<T> {
    /// The value of particle `i`.
    ///
    /// # Panics
    /// For `PerParticle` when `i` is out of range (validated scenes never are).
    #[inline]
    pub fn get(&self, i: usize) -> T {
        match self {
            Attribute::Uniform(v) => *v,
            Attribute::PerParticle(v) => v[i],
        }
    }

    /// Converts every value with `f`.
    pub fn map<U>(&self, f: impl Fn(T) -> U) -> Attribute<U> {
        match self {
            Attribute::Uniform(v) => Attribute::Uniform(f(*v)),
            Attribute::PerParticle(v) => Attribute::PerParticle(v.iter().map(|x| f(*x)).collect()),
        }
    }

    /// Whether the value is stored once for all particles.
    pub fn is_uniform(&self) -> bool {
        matches!(self, Attribute::Uniform(_))
    }

    /// Bytes used by the stored values.
    pub fn bytes(&self) -> usize {
        match self {
            Attribute::Uniform(_) => std::mem::size_of::<T>(),
            Attribute::PerParticle(v) => std::mem::size_of_val(v.as_slice()),
        }
    }
}

/// The particles: state and attributes. In a file every field may be left
/// out: no positions, no velocities (at rest), radius 0.5 m, inverse mass
/// 1 /kg (docs/SCENES.md).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Particles {
    /// Initial positions (m).
    pub positions: Vec<DVec3>,
    /// Initial velocities (m/s); empty means every particle starts at rest.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub velocities: Vec<DVec3>,
    /// Radii (m), > 0.
    pub radius: Attribute,
    /// Inverse masses (1/kg), >= 0; 0 pins the particle.
    pub inv_mass: Attribute,
}

impl Default for Particles {
    fn default() -> Self {
        Particles {
            positions: Vec::new(),
            velocities: Vec::new(),
            radius: Attribute::Uniform(0.5),
            inv_mass: Attribute::Uniform(1.0),
        }
    }
}

impl Particles {
    /// Number of particles.
    pub fn len(&self) -> usize {
        self.positions.len()
    }
    /// True when there are no particles.
    pub fn is_empty(&self) -> bool {
        self.positions.is_empty()
    }
}

/// A rigid bar: keeps two particles at a fixed distance (docs/MODEL.md §3).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Bar {
    /// First particle.
    pub a: u32,
    /// Second particle (must differ from `a`).
    pub b: u32,
    /// Rest length (m); `None` takes the initial distance.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub length: Option<f64>,
}

/// A rigid bar from a particle to a fixed point.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Anchor {
    /// The particle.
    pub particle: u32,
    /// The fixed point (m).
    pub point: DVec3,
    /// Distance kept (m); `None` takes the initial distance.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub distance: Option<f64>,
}

/// A shape a guide keeps a particle on (or at a distance from): the dissertation's
/// rigid bar to "a plane or a curve". Curves are anything with a
/// closest-point query ([`crate::math::closest_on_guide`]).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "kind", deny_unknown_fields)]
pub enum GuideShape<V = DVec3>
where
    V: HasScalar,
{
    /// The plane through `point` with normal `normal` (need not be unit).
    Plane {
        /// A point on the plane.
        point: V,
        /// The normal; the guide distance is measured along it (signed side).
        normal: V,
    },
    /// The infinite line through `point` along `direction`.
    Line {
        /// A point on the line.
        point: V,
        /// The direction (need not be unit, must be non-zero).
        direction: V,
    },
    /// The segment from `a` to `b`.
    Segment {
        /// One end.
        a: V,
        /// The other end.
        b: V,
    },
    /// The circle of `radius` around `center` in the plane with `normal`.
    Circle {
        /// The centre.
        center: V,
        /// The normal of the circle's plane (non-zero).
        normal: V,
        /// The radius (> 0).
        radius: <V as HasScalar>::Scalar,
    },
    /// A polyline through `points` (at least 2), closed back to the first
    /// point when `closed`.
    Polyline {
        /// The vertices.
        points: Vec<V>,
        /// Whether the last vertex connects to the first.
        #[serde(default)]
        closed: bool,
    },
}

/// Maps a vector type to its scalar (lets shape types be generic over
/// precision while the scene itself is f64).
pub trait HasScalar {
    /// The scalar type.
    type Scalar: Copy + std::fmt::Debug + PartialEq + Serialize + for<'de> Deserialize<'de>;
}
impl HasScalar for DVec3 {
    type Scalar = f64;
}
impl HasScalar for glam::Vec3 {
    type Scalar = f32;
}

/// Keeps a particle on (distance 0) or at `distance` from a [`GuideShape`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Guide {
    /// The particle.
    pub particle: u32,
    /// The shape.
    pub shape: GuideShape,
    /// Distance kept from the shape (m), >= 0. For a plane it is the signed
    /// offset along the plane's normal.
    #[serde(default)]
    pub distance: f64,
}

/// Which side of a closed collider particles are kept on.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Side {
    /// Particles stay inside (a container).
    Inside,
    /// Particles stay outside (a solid obstacle).
    Outside,
}

impl std::fmt::Display for Side {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Side::Inside => "inside",
            Side::Outside => "outside",
        })
    }
}

/// An environment collider (docs/MODEL.md §6.3).
/// Particles are projected out along the surface normal at their position,
/// with their radius taken into account.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "kind", deny_unknown_fields)]
pub enum Collider<V = DVec3>
where
    V: HasScalar,
{
    /// The half-space on the side `normal` points to is free; the other is solid.
    Plane {
        /// A point on the plane.
        point: V,
        /// The normal pointing into the free side (non-zero).
        normal: V,
    },
    /// An axis-aligned box, as a container or an obstacle.
    Box {
        /// The minimum corner.
        min: V,
        /// The maximum corner (> `min` on every axis).
        max: V,
        /// Which side particles are kept on.
        side: Side,
    },
    /// A sphere, as a container or an obstacle.
    Sphere {
        /// The centre.
        center: V,
        /// The radius (> 0).
        radius: <V as HasScalar>::Scalar,
        /// Which side particles are kept on.
        side: Side,
    },
    /// A solid capsule (segment `a`–`b` swept by `radius`): particles stay outside.
    Capsule {
        /// One end of the axis.
        a: V,
        /// The other end of the axis.
        b: V,
        /// The radius (> 0).
        radius: <V as HasScalar>::Scalar,
    },
}

/// External forces. In a file each field may be left out: gravity
/// `[0, -9.81, 0]`, damping 1 (none).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Forces {
    /// Constant acceleration (m/s²).
    pub gravity: DVec3,
    /// Damping factor δ of docs/MODEL.md §2, in [0, 1]: 1 keeps all momentum, 0
    /// keeps none. It is the factor per base step `dt`; with s substeps each
    /// substep applies δ^(1/s) ([`Forces::damping_per_substep`]), so the
    /// model does not depend on the substep count (docs/MODEL.md §2).
    pub damping: f64,
}

impl Forces {
    /// δ_h = δ^(1/substeps): the per-substep factor whose `substeps`-th
    /// power is the scene's δ per base step (docs/MODEL.md §2). The terminal
    /// speed g·h/(1 − δ_h) then tends to g·dt/(s·(1 − δ^(1/s))) → g·dt/(−ln δ)
    /// as s grows, one trajectory instead of one per substep count.
    pub fn damping_per_substep(&self, substeps: u32) -> f64 {
        let s = substeps.max(1);
        if s == 1 || self.damping == 0.0 || self.damping == 1.0 {
            self.damping
        } else {
            self.damping.powf(1.0 / s as f64)
        }
    }
}

impl Default for Forces {
    fn default() -> Self {
        Forces {
            gravity: DVec3::new(0.0, -9.81, 0.0),
            damping: 1.0,
        }
    }
}

/// Grid cell edge length. In a scene file `"auto"` or a number of metres
/// (`{"fixed": x}` is read too).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum CellSize {
    /// The largest particle diameter (docs/MODEL.md §5).
    Auto,
    /// A fixed edge (m), at least the largest diameter.
    Fixed(f64),
}

/// Particle–particle collision settings.
///
/// In a scene file every field may be left out, and so may the whole
/// section: a file's particles collide unless it says
/// `"collisions": {"enabled": false}` ([`Collisions::in_file`]). A
/// [`crate::SceneBuilder`] starts with contacts off
/// ([`Collisions::default`]) and turns them on with `collisions(strategy)`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default = "Collisions::in_file")]
pub struct Collisions {
    /// Whether particles collide with each other. Off: no grid is built.
    pub enabled: bool,
    /// The grid strategy (a file without the field: [`GridStrategy::Auto`]).
    #[serde(default)]
    pub strategy: GridStrategy,
    /// The cell edge.
    pub cell_size: CellSize,
    /// The largest speed (m/s) at which a contact may push particles apart
    /// (docs/MODEL.md §4.5): a contact correction still moves the positions
    /// fully, but of what it adds to the displacement, the part separating
    /// the particle along the correction is limited to this speed × h. Keeps
    /// scenes that start overlapped from bursting apart. `None` (the
    /// default): no limit, the dissertation's projection unchanged.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_depenetration_speed: Option<f64>,
}

impl Default for Collisions {
    fn default() -> Self {
        Collisions {
            enabled: false,
            strategy: GridStrategy::Auto,
            cell_size: CellSize::Auto,
            max_depenetration_speed: None,
        }
    }
}

impl Collisions {
    /// What a scene file means by a missing section or field: contacts on,
    /// with the default strategy and cell size. A user who writes particles
    /// with radii expects them to collide; leaving the section out must not
    /// silently turn contacts off.
    pub fn in_file() -> Self {
        Collisions {
            enabled: true,
            ..Collisions::default()
        }
    }
}

/// Solver settings: the speed/accuracy knobs. In a file each field may be
/// left out and takes its value from [`Solver::default`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Solver {
    /// Time step of one `step` (s), > 0.
    pub dt: f64,
    /// Substeps per step (>= 1); each integrates with h = dt / substeps.
    /// `None` (the default, a file without the field): chosen from the
    /// scene at validation ([`crate::Plan::substeps`], docs/MODEL.md §4.6).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub substeps: Option<u32>,
    /// Relaxation iterations per substep (>= 1 when there is anything to
    /// relax). `None` (the default): chosen from the scene at validation
    /// ([`crate::Plan::iterations`], docs/MODEL.md §4.6).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub iterations: Option<u32>,
    /// Relaxation order.
    pub order: Order,
    /// Relaxation factor ω for Jacobi stages, in (0, 2].
    pub omega: f64,
    /// Constraint averaging for Jacobi stages (docs/MODEL.md §4.3): pair
    /// stages scale each pair's corrections by the shared ω / max(c_a, c_b),
    /// one-particle stages scale a particle's sum by ω / c_i, c = the number
    /// of constraints acting on the particle.
    pub averaging: bool,
    /// State precision.
    pub precision: Precision,
}

impl Default for Solver {
    fn default() -> Self {
        Solver {
            dt: 1.0 / 60.0,
            substeps: None,
            iterations: None,
            order: Order::Auto,
            omega: 1.0,
            averaging: true,
            precision: Precision::F32,
        }
    }
}

impl Solver {
    /// The integration step h = dt / substeps of the substeps set here
    /// (`None`: dt, one substep). What runs is [`crate::Plan::h`], from the
    /// substeps validation chose when they are unset.
    pub fn h(&self) -> f64 {
        self.dt / self.substeps.unwrap_or(1).max(1) as f64
    }
}

/// A complete scene, every generator expanded. It is written as this
/// explicit form and read as a scene file (`crate::scene_file`, which may
/// also hold generators, pins and per-particle settings by selector, and
/// leave out any field that has a default; docs/SCENES.md): its
/// `Deserialize` lives there, beside the format it reads.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Scene {
    /// The particles.
    pub particles: Particles,
    /// Particle–particle rigid bars.
    pub bars: Vec<Bar>,
    /// Particle–point rigid bars.
    pub anchors: Vec<Anchor>,
    /// Particle–shape rigid bars.
    pub guides: Vec<Guide>,
    /// Environment colliders.
    pub colliders: Vec<Collider>,
    /// Each collider's own material, by collider index: entry `k`, when
    /// `Some`, replaces [`Scene::material`] for the contacts of particles
    /// with collider `k` (a rubber floor under a frictionless pile, an ice
    /// ramp). Shorter than `colliders` (empty: none has its own), the
    /// colliders past its end use the scene's; written in a file as the
    /// collider's `material` field (docs/SCENES.md). See
    /// [`Scene::collider_material`].
    pub collider_materials: Vec<Option<Material>>,
    /// Gravity and damping.
    pub forces: Forces,
    /// Particle–particle collisions (on when a file leaves them out).
    pub collisions: Collisions,
    /// Solver settings.
    pub solver: Solver,
    /// Friction and restitution of contacts, and of every collider without
    /// its own (none by default: the dissertation's frictionless, fully
    /// damped model).
    pub material: Material,
    /// The first mistake a [`crate::SceneBuilder`] recorded; validation
    /// and writing report it. Never part of a scene file.
    builder_error: Option<Box<crate::error::SceneError>>,
}

impl Scene {
    /// The material of particle contacts with collider `k`: its own
    /// ([`Scene::collider_materials`]) or else the scene's.
    pub fn collider_material(&self, k: usize) -> &Material {
        match self.collider_materials.get(k) {
            Some(Some(m)) => m,
            _ => &self.material,
        }
    }

    /// Whether any contact or collider has friction: the scene's material,
    /// or a collider's own (docs/MODEL.md §3.2).
    pub fn uses_friction(&self) -> bool {
        self.material.has_friction() || self.own_materials().any(|m| m.has_friction())
    }

    /// The colliders' own materials that are set.
    pub fn own_materials(&self) -> impl Iterator<Item = &Material> {
        self.collider_materials.iter().flatten()
    }

    /// The first builder mistake recorded in this scene, if any.
    pub fn builder_error(&self) -> Option<&crate::error::SceneError> {
        self.builder_error.as_deref()
    }

    /// Records a builder mistake (only the first is kept).
    pub(crate) fn record_builder_error(&mut self, e: crate::error::SceneError) {
        if self.builder_error.is_none() {
            self.builder_error = Some(Box::new(e));
        }
    }

    /// Number of particles.
    pub fn len(&self) -> usize {
        self.particles.len()
    }

    /// True when the scene has no particles.
    pub fn is_empty(&self) -> bool {
        self.particles.is_empty()
    }
}

/// Converts a shape to another precision, as an offset from a solver
/// origin (docs/MODEL.md §7.1): points become `point − origin` (computed in
/// f64, then rounded once), directions, normals and radii are unchanged.
pub trait ConvertPrecision<T> {
    /// The value relative to `origin`, in the target precision.
    fn convert_from(&self, origin: DVec3) -> T;
    /// The value relative to the world's origin.
    fn convert(&self) -> T {
        self.convert_from(DVec3::ZERO)
    }
}

/// `v` in the solver precision `V`.
fn to_solver<V: crate::Vector>(v: DVec3) -> V {
    V::from_dvec3(v)
}

/// The point of the plane through `point` with unit `normal` nearest to
/// `origin`, as an offset from `origin`: the plane is the same set, but its
/// reference point is as small as it can be, so rounding it to f32 loses
/// no more than the plane's distance from the origin requires.
fn plane_point_nearest(point: DVec3, normal: DVec3, origin: DVec3) -> DVec3 {
    if origin == DVec3::ZERO {
        return point;
    }
    normal * (point - origin).dot(normal)
}

/// The point of the line through `point` along unit `direction` nearest to
/// `origin`, as an offset from `origin` (see [`plane_point_nearest`]).
fn line_point_nearest(point: DVec3, direction: DVec3, origin: DVec3) -> DVec3 {
    if origin == DVec3::ZERO {
        return point;
    }
    let p = point - origin;
    p - direction * p.dot(direction)
}

impl<V> ConvertPrecision<GuideShape<V>> for GuideShape
where
    V: crate::Vector + HasScalar<Scalar = <V as crate::Vector>::S>,
{
    fn convert_from(&self, o: DVec3) -> GuideShape<V> {
        use crate::Real;
        match self {
            GuideShape::Plane { point, normal } => GuideShape::Plane {
                point: to_solver(plane_point_nearest(*point, *normal, o)),
                normal: to_solver(*normal),
            },
            GuideShape::Line { point, direction } => GuideShape::Line {
                point: to_solver(line_point_nearest(*point, *direction, o)),
                direction: to_solver(*direction),
            },
            GuideShape::Segment { a, b } => GuideShape::Segment {
                a: to_solver(*a - o),
                b: to_solver(*b - o),
            },
            GuideShape::Circle {
                center,
                normal,
                radius,
            } => GuideShape::Circle {
                center: to_solver(*center - o),
                normal: to_solver(*normal),
                radius: <V as crate::Vector>::S::from_f64(*radius),
            },
            GuideShape::Polyline { points, closed } => GuideShape::Polyline {
                points: points.iter().map(|p| to_solver(*p - o)).collect(),
                closed: *closed,
            },
        }
    }
}

impl<V> ConvertPrecision<Collider<V>> for Collider
where
    V: crate::Vector + HasScalar<Scalar = <V as crate::Vector>::S>,
{
    fn convert_from(&self, o: DVec3) -> Collider<V> {
        use crate::Real;
        let s = <V as crate::Vector>::S::from_f64;
        match self {
            Collider::Plane { point, normal } => Collider::Plane {
                point: to_solver(plane_point_nearest(*point, *normal, o)),
                normal: to_solver(*normal),
            },
            Collider::Box { min, max, side } => Collider::Box {
                min: to_solver(*min - o),
                max: to_solver(*max - o),
                side: *side,
            },
            Collider::Sphere {
                center,
                radius,
                side,
            } => Collider::Sphere {
                center: to_solver(*center - o),
                radius: s(*radius),
                side: *side,
            },
            Collider::Capsule { a, b, radius } => Collider::Capsule {
                a: to_solver(*a - o),
                b: to_solver(*b - o),
                radius: s(*radius),
            },
        }
    }
}
