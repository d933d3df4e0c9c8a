//! The scene file form (docs/SCENES.md): a [`Scene`] that may also hold
//! generators (blocks of grains, cloths, ropes, random fills, lists of
//! particles), pins and per-particle settings by selector, and leave out
//! every field that has a default. [`SceneFile::expand`] turns it into the
//! explicit [`Scene`] through the same [`SceneBuilder`] methods a program
//! would call, so a file and the builder give the same particles and bars.
//!
//! Particle numbering: the `particles` section first, then each generator
//! in order; a generator's particles are consecutive.

use crate::builder::{Lattice, SceneBuilder};
pub use crate::json_style::{compact_json, file_style};
use crate::plan::{Item, SceneError};
use crate::scene::*;
pub use crate::scene_json::FileCollider;
use glam::{DVec3, UVec3};
use serde::{Deserialize, Serialize};

/// A scene as written in a file: explicit lists plus generators, pins and
/// per-particle settings by selector. Every section may be left out.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneFile {
    /// Explicit particles, numbered first.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub particles: Option<Particles>,
    /// Generators, expanded in order after the explicit particles.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub generators: Vec<Generator>,
    /// Particles pinned (inverse mass 0), applied after `set`.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub pin: Vec<Selector>,
    /// Per-particle values by selector, applied in order.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub set: Vec<Assign>,
    /// Bars beside the generators' (numbered after them).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub bars: Vec<Bar>,
    /// Particle–point bars.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub anchors: Vec<Anchor>,
    /// Particle–shape bars.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub guides: Vec<Guide>,
    /// Environment colliders, each with an optional own material.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub colliders: Vec<FileCollider>,
    /// Gravity and damping.
    #[serde(default)]
    pub forces: Forces,
    /// Particle–particle collisions: on when left out ([`Collisions::in_file`]).
    #[serde(default = "Collisions::in_file")]
    pub collisions: Collisions,
    /// Solver settings.
    #[serde(default)]
    pub solver: Solver,
    /// Friction and restitution (none when left out).
    #[serde(default, skip_serializing_if = "Material::is_none")]
    pub material: Material,
}

impl Default for SceneFile {
    fn default() -> Self {
        SceneFile {
            particles: None,
            generators: Vec::new(),
            pin: Vec::new(),
            set: Vec::new(),
            bars: Vec::new(),
            anchors: Vec::new(),
            guides: Vec::new(),
            colliders: Vec::new(),
            forces: Forces::default(),
            collisions: Collisions::in_file(),
            solver: Solver::default(),
            material: Material::default(),
        }
    }
}

fn yes() -> bool {
    true
}
fn one() -> f64 {
    1.0
}
fn uniform_half() -> Attribute {
    Attribute::Uniform(0.5)
}
fn uniform_one() -> Attribute {
    Attribute::Uniform(1.0)
}
fn is_zero(v: &DVec3) -> bool {
    *v == DVec3::ZERO
}
fn is_zero_u64(v: &u64) -> bool {
    *v == 0
}

/// A file entry that expands to particles (and bars) through the builder.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "kind", deny_unknown_fields)]
pub enum Generator {
    /// Explicit particles, like the `particles` section.
    Particles {
        /// A name for selectors (`{"of": name}`).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        name: Option<String>,
        /// Positions (m).
        positions: Vec<DVec3>,
        /// Velocities (m/s); empty: at rest.
        #[serde(default, skip_serializing_if = "Vec::is_empty")]
        velocities: Vec<DVec3>,
        /// Radius (m): one number or one per particle; default 0.5.
        #[serde(default = "uniform_half")]
        radius: Attribute,
        /// Inverse mass (1/kg): one number or one per particle; default 1.
        #[serde(default = "uniform_one")]
        inv_mass: Attribute,
    },
    /// A lattice of grains ([`SceneBuilder::lattice`]): x fastest, then z,
    /// then y, so a `count` below the number of sites leaves the top layer
    /// partly filled.
    Block {
        /// A name for selectors.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        name: Option<String>,
        /// The first site (m).
        min: DVec3,
        /// Sites along x, y, z.
        counts: UVec3,
        /// Distance between neighbouring sites (m).
        spacing: f64,
        /// Grain radius (m); default half the spacing (touching grains).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        radius: Option<f64>,
        /// Inverse mass (1/kg); default 1.
        #[serde(default = "one")]
        inv_mass: f64,
        /// Largest random offset per axis (m); default none.
        #[serde(default, skip_serializing_if = "is_zero")]
        jitter: DVec3,
        /// Seed of the offsets; default 0.
        #[serde(default, skip_serializing_if = "is_zero_u64")]
        seed: u64,
        /// At most this many grains; default every site.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        count: Option<u32>,
    },
    /// A cloth ([`SceneBuilder::cloth`]): particle (i, j) at
    /// `origin + i·u + j·v`, number `first + j·counts[0] + i`, with
    /// structural bars and, when `shear`, both diagonals of every quad.
    Cloth {
        /// A name for selectors (parts `u0`, `u1`, `v0`, `v1`, `u0v0`, …).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        name: Option<String>,
        /// Particle (0, 0) (m).
        origin: DVec3,
        /// From particle (i, j) to (i + 1, j) (m).
        u: DVec3,
        /// From particle (i, j) to (i, j + 1) (m).
        v: DVec3,
        /// Particles along u and v.
        counts: [u32; 2],
        /// Radius (m); default 0.4 × the shorter of |u| and |v|.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        radius: Option<f64>,
        /// Inverse mass (1/kg); default 1.
        #[serde(default = "one")]
        inv_mass: f64,
        /// Shear bars across each quad; default true.
        #[serde(default = "yes")]
        shear: bool,
    },
    /// A rope or chain ([`SceneBuilder::rope`]): `links` bars from `start`
    /// to `end`, `links + 1` particles.
    #[serde(alias = "chain")]
    Rope {
        /// A name for selectors (parts `start`, `end`).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        name: Option<String>,
        /// The first particle (m).
        start: DVec3,
        /// The last particle (m).
        end: DVec3,
        /// Number of bars.
        links: u32,
        /// Radius (m); default 0.4 × the link length.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        radius: Option<f64>,
        /// Inverse mass (1/kg); default 1.
        #[serde(default = "one")]
        inv_mass: f64,
        /// Pins the first particle; default false.
        #[serde(default)]
        pin_start: bool,
    },
    /// Particles at uniformly random positions in `[min, max)`
    /// ([`SceneBuilder::random_fill`]).
    Random {
        /// A name for selectors.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        name: Option<String>,
        /// The box's lower corner (m).
        min: DVec3,
        /// The box's upper corner (m).
        max: DVec3,
        /// Number of particles.
        count: u32,
        /// Radius (m): one number, or `[lo, hi]` for radii uniform in it.
        radius: RadiusRange,
        /// Inverse mass (1/kg); default 1.
        #[serde(default = "one")]
        inv_mass: f64,
        /// Seed; default 0.
        #[serde(default)]
        seed: u64,
    },
}

/// A radius or a range of radii.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(untagged, expecting = "a radius in metres or a range [lo, hi]")]
pub enum RadiusRange {
    /// One radius.
    One(f64),
    /// Radii uniform in `[lo, hi]`.
    Range([f64; 2]),
}

/// Which particles an entry of `pin` or `set` means: a number (one
/// particle), or an object with exactly one of `indices`, `range`, `of`
/// (with an optional `part`) and `region`.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(untagged)]
pub enum Selector {
    /// One particle by number.
    Index(u32),
    /// By list, range, generator part or region.
    Where(Select),
}

/// The object form of a [`Selector`]; exactly one field is given (`part`
/// only with `of`).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Select {
    /// These particle numbers.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub indices: Option<Vec<u32>>,
    /// Particles `start` to `end − 1`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub range: Option<[u32; 2]>,
    /// The particles of the generator with this name.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub of: Option<String>,
    /// A named part of that generator (default `all`): a cloth's edges
    /// `u0`, `u1`, `v0`, `v1` and corners `u0v0`, `u1v0`, `u0v1`, `u1v1`; a
    /// rope's `start` and `end`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub part: Option<String>,
    /// The particles whose initial position is in this box (bounds included).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub region: Option<Region>,
}

/// An axis-aligned box of a region selector.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Region {
    /// Lower corner (m).
    pub min: DVec3,
    /// Upper corner (m).
    pub max: DVec3,
}

impl<'de> Deserialize<'de> for Selector {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        use serde::de::{self, value};
        struct SelectorVisitor;
        impl<'de> de::Visitor<'de> for SelectorVisitor {
            type Value = Selector;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str(
                    "a particle number or an object with one of `indices`, `range`, `of` (and `part`), `region`",
                )
            }
            fn visit_u64<E: de::Error>(self, v: u64) -> Result<Selector, E> {
                u32::try_from(v)
                    .map(Selector::Index)
                    .map_err(|_| E::invalid_value(de::Unexpected::Unsigned(v), &self))
            }
            fn visit_map<A: de::MapAccess<'de>>(self, map: A) -> Result<Selector, A::Error> {
                Select::deserialize(value::MapAccessDeserializer::new(map)).map(Selector::Where)
            }
        }
        d.deserialize_any(SelectorVisitor)
    }
}

impl From<u32> for Selector {
    fn from(i: u32) -> Self {
        Selector::Index(i)
    }
}

impl Selector {
    /// The particles of generator `name`, or its `part`.
    pub fn of(name: &str, part: &str) -> Selector {
        Selector::Where(Select {
            of: Some(name.into()),
            part: (part != "all").then(|| part.into()),
            ..Select::default()
        })
    }
    /// Particles `start..end`.
    pub fn range(start: u32, end: u32) -> Selector {
        Selector::Where(Select {
            range: Some([start, end]),
            ..Select::default()
        })
    }
}

/// Per-particle values for the particles a selector picks.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Assign {
    /// The particles.
    pub select: Selector,
    /// Their radius (m).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub radius: Option<f64>,
    /// Their inverse mass (1/kg).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub inv_mass: Option<f64>,
    /// Their initial velocity (m/s).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub velocity: Option<DVec3>,
}

/// What a generator made: its particle numbers and the shape the parts
/// are named after.
struct Made {
    name: Option<String>,
    first: u32,
    end: u32,
    shape: Shape,
}

enum Shape {
    Plain,
    Cloth { nu: u32, nv: u32 },
    Rope,
}

impl Made {
    /// The numbers of part `part`, or the part names this generator has.
    fn part(&self, part: &str) -> Result<Vec<u32>, &'static str> {
        let (a, e) = (self.first, self.end);
        if a == e {
            return if part == "all" {
                Ok(Vec::new())
            } else {
                Err("all")
            };
        }
        match (&self.shape, part) {
            (_, "all") => Ok((a..e).collect()),
            (Shape::Rope, "start") => Ok(vec![a]),
            (Shape::Rope, "end") => Ok(vec![e - 1]),
            (Shape::Cloth { nu, nv }, p) => {
                let (nu, nv) = (*nu, *nv);
                let id = |i: u32, j: u32| a + j * nu + i;
                let (cu, cv) = (nu - 1, nv - 1);
                Ok(match p {
                    "u0" => (0..nv).map(|j| id(0, j)).collect(),
                    "u1" => (0..nv).map(|j| id(cu, j)).collect(),
                    "v0" => (0..nu).map(|i| id(i, 0)).collect(),
                    "v1" => (0..nu).map(|i| id(i, cv)).collect(),
                    "u0v0" => vec![id(0, 0)],
                    "u1v0" => vec![id(cu, 0)],
                    "u0v1" => vec![id(0, cv)],
                    "u1v1" => vec![id(cu, cv)],
                    _ => return Err("all, u0, u1, v0, v1, u0v0, u1v0, u0v1, u1v1"),
                })
            }
            (Shape::Rope, _) => Err("all, start, end"),
            (Shape::Plain, _) => Err("all"),
        }
    }
}

/// `[1, 2.5, 0]`: a vector as a file writes it.
pub fn show_vec(v: DVec3) -> String {
    format!("[{}, {}, {}]", v.x, v.y, v.z)
}

impl SceneFile {
    /// The explicit scene: generators expanded through [`SceneBuilder`], then
    /// `set` and `pin` applied. A mistake (an unknown generator name or part,
    /// a selector past the last particle, a list of the wrong length) is
    /// recorded in the scene and reported by [`Scene::validate`] with the
    /// entry, field and value.
    pub fn expand(self) -> Scene {
        let plain = self.generators.is_empty() && self.pin.is_empty() && self.set.is_empty();
        let mut b = SceneBuilder::new();
        if plain {
            let rest = b.rest_mut();
            rest.particles = self.particles.unwrap_or_default();
        } else {
            let mut made = Vec::new();
            if let Some(p) = &self.particles {
                made.push(add_particles(&mut b, None, p, "particles"));
            }
            for (k, g) in self.generators.iter().enumerate() {
                made.push(generate(&mut b, k, g));
            }
            for (k, a) in self.set.iter().enumerate() {
                let field = format!("set[{k}].select");
                let Some(ids) = resolve(&mut b, &made, &a.select, &field) else {
                    continue;
                };
                for i in ids {
                    if let Some(r) = a.radius {
                        b.radius(i, r);
                    }
                    if let Some(w) = a.inv_mass {
                        b.inv_mass(i, w);
                    }
                    if let Some(v) = a.velocity {
                        b.velocity(i, v);
                    }
                }
            }
            for (k, s) in self.pin.iter().enumerate() {
                if let Some(ids) = resolve(&mut b, &made, s, &format!("pin[{k}]")) {
                    for i in ids {
                        b.pin(i);
                    }
                }
            }
        }
        let rest = b.rest_mut();
        rest.bars.extend(self.bars);
        rest.anchors = self.anchors;
        rest.guides = self.guides;
        let (shapes, mut own): (Vec<_>, Vec<_>) = self
            .colliders
            .into_iter()
            .map(|c| (c.shape, c.material))
            .unzip();
        // The canonical form: no trailing `None` (`Scene::collider_materials`).
        while own.last() == Some(&None) {
            own.pop();
        }
        rest.colliders = shapes;
        rest.collider_materials = own;
        rest.forces = self.forces;
        rest.collisions = self.collisions;
        rest.solver = self.solver;
        rest.material = self.material;
        if plain {
            let particles = std::mem::take(&mut rest.particles);
            let mut s = b.into_scene();
            s.particles = particles;
            s
        } else {
            b.into_scene()
        }
    }

    /// The file as JSON in the compact layout of [`compact_json`].
    pub fn to_json(&self) -> String {
        compact_json(self)
    }
}

/// A [`Scene`] is read as a [`SceneFile`] (every field it may leave out,
/// generators and selectors) and expanded; the explicit form a scene is
/// written in is one such file.
impl<'de> Deserialize<'de> for Scene {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Scene, D::Error> {
        SceneFile::deserialize(d).map(Scene::from)
    }
}

impl From<SceneFile> for Scene {
    fn from(f: SceneFile) -> Scene {
        f.expand()
    }
}

impl From<Scene> for SceneFile {
    /// The explicit scene as a file with no generators.
    fn from(s: Scene) -> SceneFile {
        let colliders = crate::scene_json::file_colliders(&s);
        SceneFile {
            particles: Some(s.particles),
            bars: s.bars,
            anchors: s.anchors,
            guides: s.guides,
            colliders,
            forces: s.forces,
            collisions: s.collisions,
            solver: s.solver,
            material: s.material,
            ..SceneFile::default()
        }
    }
}

fn generator_error(k: usize, field: &str, value: impl std::fmt::Debug, rule: String) -> SceneError {
    SceneError::new(Item::Generator, Some(k), field, value, rule)
}

/// Adds explicit particles; a per-particle list of the wrong length is
/// recorded against `what` (`particles` or `generators[k]`).
fn add_particles(b: &mut SceneBuilder, name: Option<&String>, p: &Particles, what: &str) -> Made {
    let first = b.len() as u32;
    let n = p.positions.len();
    let mut ok = true;
    for (field, len) in [
        ("radius", per_particle_len(&p.radius)),
        ("inv_mass", per_particle_len(&p.inv_mass)),
        ("velocities", Some(p.velocities.len()).filter(|&l| l != 0)),
    ] {
        if let Some(len) = len.filter(|&l| l != n) {
            ok = false;
            b.record(SceneError::new(
                Item::Scene,
                None,
                format!("{what}.{field}"),
                len,
                format!("has {len} values for {n} positions (give one number for all, or one per position)"),
            ));
        }
    }
    if ok {
        for (i, x) in p.positions.iter().enumerate() {
            let id = b.particle(*x, p.radius.get(i), p.inv_mass.get(i));
            if id == u32::MAX {
                break;
            }
            if let Some(v) = p.velocities.get(i) {
                b.velocity(id, *v);
            }
        }
    }
    Made {
        name: name.cloned(),
        first,
        end: b.len() as u32,
        shape: Shape::Plain,
    }
}

fn per_particle_len(a: &Attribute) -> Option<usize> {
    match a {
        Attribute::Uniform(_) => None,
        Attribute::PerParticle(v) => Some(v.len()),
    }
}

/// Expands generator `k`.
fn generate(b: &mut SceneBuilder, k: usize, g: &Generator) -> Made {
    let first = b.len() as u32;
    let (name, shape) = match g {
        Generator::Particles {
            name,
            positions,
            velocities,
            radius,
            inv_mass,
        } => {
            let p = Particles {
                positions: positions.clone(),
                velocities: velocities.clone(),
                radius: radius.clone(),
                inv_mass: inv_mass.clone(),
            };
            return add_particles(b, name.as_ref(), &p, &format!("generators[{k}]"));
        }
        Generator::Block {
            name,
            min,
            counts,
            spacing,
            radius,
            inv_mass,
            jitter,
            seed,
            count,
        } => {
            if !(spacing.is_finite() && *spacing > 0.0) {
                b.record(generator_error(
                    k,
                    "spacing",
                    spacing,
                    "must be finite and > 0".into(),
                ));
            }
            b.lattice(&Lattice {
                min: *min,
                counts: *counts,
                spacing: *spacing,
                radius: radius.unwrap_or(0.5 * spacing),
                inv_mass: *inv_mass,
                jitter: *jitter,
                seed: *seed,
                count: *count,
            });
            (name, Shape::Plain)
        }
        Generator::Cloth {
            name,
            origin,
            u,
            v,
            counts: [nu, nv],
            radius,
            inv_mass,
            shear,
        } => {
            let r = radius.unwrap_or(0.4 * u.length().min(v.length()));
            b.cloth(*origin, *u, *v, *nu, *nv, r, *inv_mass, *shear);
            (name, Shape::Cloth { nu: *nu, nv: *nv })
        }
        Generator::Rope {
            name,
            start,
            end,
            links,
            radius,
            inv_mass,
            pin_start,
        } => {
            if *links == 0 {
                b.record(generator_error(
                    k,
                    "links",
                    links,
                    "a rope needs at least 1 link".into(),
                ));
                return Made {
                    name: name.clone(),
                    first,
                    end: first,
                    shape: Shape::Rope,
                };
            }
            let r = radius.unwrap_or(0.4 * start.distance(*end) / *links as f64);
            b.rope(*start, *end, *links, r, *inv_mass, *pin_start);
            (name, Shape::Rope)
        }
        Generator::Random {
            name,
            min,
            max,
            count,
            radius,
            inv_mass,
            seed,
        } => {
            let r = match radius {
                RadiusRange::One(r) => (*r, *r),
                RadiusRange::Range([lo, hi]) => (*lo, *hi),
            };
            b.random_fill(*min, *max, *count, r, *inv_mass, *seed);
            (name, Shape::Plain)
        }
    };
    Made {
        name: name.clone(),
        first,
        end: b.len() as u32,
        shape,
    }
}

/// The particle numbers selector `s` (at `field`) picks, or `None` after
/// recording why it picks nothing valid.
fn resolve(b: &mut SceneBuilder, made: &[Made], s: &Selector, field: &str) -> Option<Vec<u32>> {
    let n = b.len() as u32;
    let fail = |b: &mut SceneBuilder, f: &str, value: &dyn std::fmt::Debug, rule: String| {
        b.record(SceneError::new(Item::Scene, None, f, value, rule));
        None
    };
    let sel = match s {
        Selector::Index(i) => {
            let ids = vec![*i];
            return check_range(b, ids, n, field);
        }
        Selector::Where(sel) => sel,
    };
    let given = [
        sel.indices.is_some(),
        sel.range.is_some(),
        sel.of.is_some(),
        sel.region.is_some(),
    ];
    if given.iter().filter(|g| **g).count() != 1 || (sel.part.is_some() && sel.of.is_none()) {
        let keys: Vec<&str> = ["indices", "range", "of", "region"]
            .iter()
            .zip(given)
            .filter(|(_, g)| *g)
            .map(|(k, _)| *k)
            .collect();
        return fail(
            b,
            field,
            &keys,
            "give exactly one of `indices`, `range`, `of` (with an optional `part`) or `region`"
                .into(),
        );
    }
    if let Some(ids) = &sel.indices {
        return check_range(b, ids.clone(), n, field);
    }
    if let Some([start, end]) = sel.range {
        if start > end || end > n {
            return fail(
                b,
                &format!("{field}.range"),
                &format_args!("[{start}, {end}]"),
                format!("must be [start, end] with start <= end <= {n} (the number of particles)"),
            );
        }
        return Some((start..end).collect());
    }
    if let Some(name) = &sel.of {
        let names: Vec<&str> = made.iter().filter_map(|m| m.name.as_deref()).collect();
        let Some(m) = made.iter().find(|m| m.name.as_deref() == Some(name)) else {
            return fail(
                b,
                &format!("{field}.of"),
                name,
                format!(
                    "no generator has this name (named generators: {})",
                    if names.is_empty() {
                        "none".to_string()
                    } else {
                        names.join(", ")
                    }
                ),
            );
        };
        let part = sel.part.as_deref().unwrap_or("all");
        return match m.part(part) {
            Ok(ids) => Some(ids),
            Err(known) => fail(
                b,
                &format!("{field}.part"),
                &part,
                format!("generator `{name}` has the parts {known}"),
            ),
        };
    }
    let r = sel.region.expect("one field is given");
    Some(
        (0..n)
            .filter(|&i| {
                let x = b.position(i).expect("i < n");
                x.cmpge(r.min).all() && x.cmple(r.max).all()
            })
            .collect(),
    )
}

fn check_range(b: &mut SceneBuilder, ids: Vec<u32>, n: u32, field: &str) -> Option<Vec<u32>> {
    if let Some(&i) = ids.iter().find(|&&i| i >= n) {
        b.record(SceneError::new(
            Item::Scene,
            None,
            field,
            i,
            format!(
                "particle number past the last one (the scene has {n} particles, numbered from 0)"
            ),
        ));
        return None;
    }
    Some(ids)
}
