//! Scene files: JSON in and out of the scene model ([`crate::scene`]).
//! Reading ([`Scene::from_json_str`], [`Scene::from_json_bytes`],
//! [`Scene::from_json_file`]) refuses unknown fields with the nearest known
//! name and reports every error with its line and column ([`LoadError`]);
//! writing ([`Scene::to_json`]) refuses a number JSON cannot hold. The
//! compact forms of [`Attribute`] (a number or a list) and [`CellSize`]
//! (`"auto"` or a number) are their serde implementations here.

use crate::scene::{
    Anchor, Attribute, Bar, CellSize, Collider, Collisions, Forces, Guide, GuideShape, Material,
    Particles, Scene, Solver,
};
use glam::DVec3;
use serde::{Deserialize, Serialize};

/// A collider as a scene file writes it: the shape's fields (`kind` and
/// its own) and, optionally, a `material` of its own that replaces the
/// scene's for the contacts of particles with it ([`Scene::collider_materials`]).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FileCollider {
    /// The shape.
    #[serde(flatten)]
    pub shape: Collider,
    /// Its own friction and restitution (`None`: the scene's).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub material: Option<Material>,
}

impl From<Collider> for FileCollider {
    fn from(shape: Collider) -> Self {
        FileCollider {
            shape,
            material: None,
        }
    }
}

/// The colliders of `s` with their own materials, as a file holds them.
pub(crate) fn file_colliders(s: &Scene) -> Vec<FileCollider> {
    s.colliders
        .iter()
        .enumerate()
        .map(|(k, c)| FileCollider {
            shape: c.clone(),
            material: s.collider_materials.get(k).copied().flatten(),
        })
        .collect()
}

/// The explicit form (docs/SCENES.md): every list and section of the
/// scene, the colliders with their own materials; empty lists and a
/// material of all zeros left out.
impl Serialize for Scene {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        #[derive(Serialize)]
        struct Out<'a> {
            particles: &'a Particles,
            #[serde(skip_serializing_if = "<[_]>::is_empty")]
            bars: &'a [Bar],
            #[serde(skip_serializing_if = "<[_]>::is_empty")]
            anchors: &'a [Anchor],
            #[serde(skip_serializing_if = "<[_]>::is_empty")]
            guides: &'a [Guide],
            #[serde(skip_serializing_if = "Vec::is_empty")]
            colliders: Vec<FileCollider>,
            forces: &'a Forces,
            collisions: &'a Collisions,
            solver: &'a Solver,
            #[serde(skip_serializing_if = "Material::is_none")]
            material: &'a Material,
        }
        Out {
            particles: &self.particles,
            bars: &self.bars,
            anchors: &self.anchors,
            guides: &self.guides,
            colliders: file_colliders(self),
            forces: &self.forces,
            collisions: &self.collisions,
            solver: &self.solver,
            material: &self.material,
        }
        .serialize(s)
    }
}

impl<T: Serialize> Serialize for Attribute<T> {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            Attribute::Uniform(v) => v.serialize(s),
            Attribute::PerParticle(v) => v.serialize(s),
        }
    }
}

impl<'de, T: Deserialize<'de>> Deserialize<'de> for Attribute<T> {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        use serde::de::{self, value, IntoDeserializer};
        /// The tagged form older files use.
        #[derive(Deserialize)]
        #[serde(rename_all = "snake_case", deny_unknown_fields)]
        enum Tagged<T> {
            Uniform(T),
            PerParticle(Vec<T>),
        }
        struct AttributeVisitor<T>(std::marker::PhantomData<T>);
        impl<'de, T: Deserialize<'de>> de::Visitor<'de> for AttributeVisitor<T> {
            type Value = Attribute<T>;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str(
                    "a number (one value for every particle) or a list of numbers (one per particle)",
                )
            }
            fn visit_f64<E: de::Error>(self, v: f64) -> Result<Self::Value, E> {
                T::deserialize(v.into_deserializer()).map(Attribute::Uniform)
            }
            fn visit_u64<E: de::Error>(self, v: u64) -> Result<Self::Value, E> {
                T::deserialize(v.into_deserializer()).map(Attribute::Uniform)
            }
            fn visit_i64<E: de::Error>(self, v: i64) -> Result<Self::Value, E> {
                T::deserialize(v.into_deserializer()).map(Attribute::Uniform)
            }
            fn visit_seq<A: de::SeqAccess<'de>>(self, seq: A) -> Result<Self::Value, A::Error> {
                Vec::<T>::deserialize(value::SeqAccessDeserializer::new(seq))
                    .map(Attribute::PerParticle)
            }
            fn visit_map<A: de::MapAccess<'de>>(self, map: A) -> Result<Self::Value, A::Error> {
                Ok(
                    match Tagged::<T>::deserialize(value::MapAccessDeserializer::new(map))? {
                        Tagged::Uniform(v) => Attribute::Uniform(v),
                        Tagged::PerParticle(v) => Attribute::PerParticle(v),
                    },
                )
            }
        }
        d.deserialize_any(AttributeVisitor(std::marker::PhantomData))
    }
}

impl Serialize for CellSize {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            CellSize::Auto => s.serialize_str("auto"),
            CellSize::Fixed(c) => s.serialize_f64(*c),
        }
    }
}

impl<'de> Deserialize<'de> for CellSize {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        use serde::de;
        struct CellSizeVisitor;
        impl<'de> de::Visitor<'de> for CellSizeVisitor {
            type Value = CellSize;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("`\"auto\"` or a cell edge in metres")
            }
            fn visit_f64<E: de::Error>(self, v: f64) -> Result<CellSize, E> {
                Ok(CellSize::Fixed(v))
            }
            fn visit_u64<E: de::Error>(self, v: u64) -> Result<CellSize, E> {
                Ok(CellSize::Fixed(v as f64))
            }
            fn visit_i64<E: de::Error>(self, v: i64) -> Result<CellSize, E> {
                Ok(CellSize::Fixed(v as f64))
            }
            fn visit_str<E: de::Error>(self, v: &str) -> Result<CellSize, E> {
                match v {
                    "auto" => Ok(CellSize::Auto),
                    _ => Err(E::unknown_variant(v, &["auto"])),
                }
            }
            fn visit_map<A: de::MapAccess<'de>>(self, mut map: A) -> Result<CellSize, A::Error> {
                match map.next_key::<String>()?.as_deref() {
                    Some("fixed") => Ok(CellSize::Fixed(map.next_value()?)),
                    Some(k) => Err(de::Error::unknown_field(k, &["fixed"])),
                    None => Err(de::Error::invalid_length(0, &self)),
                }
            }
        }
        d.deserialize_any(CellSizeVisitor)
    }
}
/// A scene file that could not be read or parsed.
#[derive(Debug, thiserror::Error)]
pub enum LoadError {
    /// The file could not be read.
    #[error("cannot read scene file {path}: {source}")]
    Io {
        /// The path.
        path: String,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The file is not UTF-8 text.
    #[error("scene {origin} is not UTF-8: invalid byte at offset {offset} (line {line}, column {column})")]
    Encoding {
        /// The file path, or `<bytes>`.
        origin: String,
        /// 0-based byte offset of the first invalid byte.
        offset: usize,
        /// 1-based line of that byte.
        line: usize,
        /// 1-based column (in bytes) of that byte.
        column: usize,
    },
    /// The text is not a valid scene.
    #[error("scene {origin} does not parse at line {line}, column {column}: {message}")]
    Parse {
        /// The file path, or `<string>`.
        origin: String,
        /// 1-based line.
        line: usize,
        /// 1-based column.
        column: usize,
        /// serde's message (names the field and the expected type); for an
        /// unknown field or variant it leads with the nearest known name.
        message: String,
        /// For an unknown field or variant, the nearest known name.
        nearest: Option<String>,
    },
}

/// For serde's "unknown field `x`, expected one of `a`, `b`" (or variant),
/// the unknown name and the nearest expected one: the highest Jaro–Winkler
/// similarity (the measure clap uses for its suggestions; it favours a
/// shared prefix, so `dir` suggests `direction` rather than the
/// fewer-edits-away `point`), ties to the first listed.
fn nearest_name(message: &str) -> Option<(String, String, Vec<String>)> {
    let rest = message
        .strip_prefix("unknown field `")
        .or_else(|| message.strip_prefix("unknown variant `"))?;
    let (name, rest) = rest.split_once('`')?;
    let expected = rest.split_once("expected")?.1;
    // The names only: the other spellings serde also accepts are left out
    // of the list and the suggestion.
    let known: Vec<&str> = expected
        .split('`')
        .skip(1)
        .step_by(2)
        .filter(|k| !ALIASES.contains(k))
        .collect();
    let mut best: Option<(&str, f64)> = None;
    for &k in &known {
        let score = strsim::jaro_winkler(name, k);
        if best.is_none_or(|(_, b)| score > b) {
            best = Some((k, score));
        }
    }
    let (best, _) = best?;
    let known = known.iter().map(|k| format!("`{k}`")).collect();
    Some((name.to_string(), best.to_string(), known))
}

/// The spellings read beside the names (serde aliases of [`Order`],
/// [`GridStrategy`] and the `chain` generator).
const ALIASES: &[&str] = &[
    "GaussSeidel",
    "gauss_seidel",
    "colored",
    "LinkedCells",
    "linked-cells",
    "linked_cells",
    "MultiCell",
    "multi-cell",
    "multi_cell",
    "SortedCells",
    "sorted-cells",
    "sorted_cells",
    "chain",
];

/// 1-based line and column (in bytes) of byte `offset` of `bytes`.
fn line_column(bytes: &[u8], offset: usize) -> (usize, usize) {
    let before = &bytes[..offset.min(bytes.len())];
    let line = before.iter().filter(|&&b| b == b'\n').count() + 1;
    let column = offset
        - before
            .iter()
            .rposition(|&b| b == b'\n')
            .map_or(0, |p| p + 1)
        + 1;
    (line, column)
}

impl Scene {
    /// Parses a scene from JSON text. Unknown fields are refused with the
    /// nearest known name; every error has a line and column.
    pub fn from_json_str(text: &str) -> Result<Scene, LoadError> {
        Self::parse(text, "<string>")
    }

    /// Parses a scene from bytes that should be UTF-8 JSON; invalid UTF-8 is
    /// reported with its byte offset ([`LoadError::Encoding`]).
    pub fn from_json_bytes(bytes: &[u8]) -> Result<Scene, LoadError> {
        Self::parse_bytes(bytes, "<bytes>")
    }

    /// Reads and parses a JSON scene file.
    pub fn from_json_file(path: impl AsRef<std::path::Path>) -> Result<Scene, LoadError> {
        let path = path.as_ref();
        let bytes = std::fs::read(path).map_err(|source| LoadError::Io {
            path: path.display().to_string(),
            source,
        })?;
        Self::parse_bytes(&bytes, &path.display().to_string())
    }

    fn parse_bytes(bytes: &[u8], origin: &str) -> Result<Scene, LoadError> {
        match std::str::from_utf8(bytes) {
            Ok(text) => Self::parse(text, origin),
            Err(e) => {
                let offset = e.valid_up_to();
                let (line, column) = line_column(bytes, offset);
                Err(LoadError::Encoding {
                    origin: origin.to_string(),
                    offset,
                    line,
                    column,
                })
            }
        }
    }

    fn parse(text: &str, origin: &str) -> Result<Scene, LoadError> {
        serde_json::from_str(text).map_err(|e| {
            let full = e.to_string();
            // serde_json appends " at line L column C"; the position is kept
            // in its own fields.
            let suffix = format!(" at line {} column {}", e.line(), e.column());
            let bare = full.strip_suffix(&suffix).unwrap_or(&full).to_string();
            let (message, nearest) = match nearest_name(&bare) {
                Some((name, best, known)) => {
                    let kind = if bare.starts_with("unknown field") {
                        "field"
                    } else {
                        "variant"
                    };
                    let known = known.join(", ");
                    (
                        format!("unknown {kind} `{name}`, expected `{best}` (known: {known})"),
                        Some(best),
                    )
                }
                None => (bare, None),
            };
            LoadError::Parse {
                origin: origin.to_string(),
                line: e.line(),
                column: e.column(),
                message,
                nearest,
            }
        })
    }

    /// Serialises the scene as pretty JSON, which [`Scene::from_json_str`]
    /// reads back equal. A non-finite number (JSON has none: it would be
    /// written as `null`, which cannot be read back) or a recorded builder
    /// mistake is refused with the item, index and field.
    pub fn to_json(&self) -> Result<String, crate::error::SceneError> {
        if let Some(e) = self.builder_error() {
            return Err(e.clone());
        }
        self.check_finite()?;
        Ok(crate::json_style::compact_json(self))
    }

    /// Every number of the scene finite, else the first non-finite one.
    fn check_finite(&self) -> Result<(), crate::error::SceneError> {
        use crate::error::{Item, SceneError};
        let bad = |item, index, field: &str, value: &dyn std::fmt::Debug| {
            SceneError::new(
                item,
                index,
                field,
                value,
                "must be finite to be written (JSON has no NaN or infinity)",
            )
        };
        let vec = |item, index, field: &str, v: DVec3| {
            if v.is_finite() {
                Ok(())
            } else {
                Err(bad(item, index, field, &v))
            }
        };
        let num = |item, index, field: &str, v: f64| {
            if v.is_finite() {
                Ok(())
            } else {
                Err(bad(item, index, field, &v))
            }
        };
        let p = &self.particles;
        for (i, x) in p.positions.iter().enumerate() {
            vec(Item::Particle, Some(i), "position", *x)?;
        }
        for (i, v) in p.velocities.iter().enumerate() {
            vec(Item::Particle, Some(i), "velocity", *v)?;
        }
        for (field, a) in [("radius", &p.radius), ("inv_mass", &p.inv_mass)] {
            match a {
                Attribute::Uniform(v) => num(Item::Particle, None, field, *v)?,
                Attribute::PerParticle(vs) => {
                    for (i, v) in vs.iter().enumerate() {
                        num(Item::Particle, Some(i), field, *v)?;
                    }
                }
            }
        }
        for (i, b) in self.bars.iter().enumerate() {
            if let Some(l) = b.length {
                num(Item::Bar, Some(i), "length", l)?;
            }
        }
        for (i, a) in self.anchors.iter().enumerate() {
            vec(Item::Anchor, Some(i), "point", a.point)?;
            if let Some(d) = a.distance {
                num(Item::Anchor, Some(i), "distance", d)?;
            }
        }
        for (i, g) in self.guides.iter().enumerate() {
            let at = Some(i);
            let v = |f: &str, x: DVec3| vec(Item::Guide, at, f, x);
            match &g.shape {
                GuideShape::Plane { point, normal } => {
                    v("shape.point", *point)?;
                    v("shape.normal", *normal)?;
                }
                GuideShape::Line { point, direction } => {
                    v("shape.point", *point)?;
                    v("shape.direction", *direction)?;
                }
                GuideShape::Segment { a, b } => {
                    v("shape.a", *a)?;
                    v("shape.b", *b)?;
                }
                GuideShape::Circle {
                    center,
                    normal,
                    radius,
                } => {
                    v("shape.center", *center)?;
                    v("shape.normal", *normal)?;
                    num(Item::Guide, at, "shape.radius", *radius)?;
                }
                GuideShape::Polyline { points, .. } => {
                    for q in points {
                        v("shape.points", *q)?;
                    }
                }
            }
            num(Item::Guide, at, "distance", g.distance)?;
        }
        for (i, c) in self.colliders.iter().enumerate() {
            let at = Some(i);
            let v = |f: &str, x: DVec3| vec(Item::Collider, at, f, x);
            match c {
                Collider::Plane { point, normal } => {
                    v("point", *point)?;
                    v("normal", *normal)?;
                }
                Collider::Box { min, max, .. } => {
                    v("min", *min)?;
                    v("max", *max)?;
                }
                Collider::Sphere { center, radius, .. } => {
                    v("center", *center)?;
                    num(Item::Collider, at, "radius", *radius)?;
                }
                Collider::Capsule { a, b, radius } => {
                    v("a", *a)?;
                    v("b", *b)?;
                    num(Item::Collider, at, "radius", *radius)?;
                }
            }
            if let Some(Some(m)) = self.collider_materials.get(i) {
                num(
                    Item::Collider,
                    at,
                    "material.static_friction",
                    m.static_friction,
                )?;
                num(
                    Item::Collider,
                    at,
                    "material.kinetic_friction",
                    m.kinetic_friction,
                )?;
                num(Item::Collider, at, "material.restitution", m.restitution)?;
            }
        }
        for (field, v) in [
            ("static_friction", self.material.static_friction),
            ("kinetic_friction", self.material.kinetic_friction),
            ("restitution", self.material.restitution),
        ] {
            num(Item::Material, None, field, v)?;
        }
        vec(Item::Forces, None, "gravity", self.forces.gravity)?;
        num(Item::Forces, None, "damping", self.forces.damping)?;
        if let CellSize::Fixed(c) = self.collisions.cell_size {
            num(Item::Collisions, None, "cell_size", c)?;
        }
        num(Item::Solver, None, "dt", self.solver.dt)?;
        num(Item::Solver, None, "omega", self.solver.omega)?;
        Ok(())
    }
}
