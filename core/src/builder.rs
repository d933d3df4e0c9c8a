//! Scene builders: lattice blocks, ropes, cloth, random fills.
//!
//! Mistakes never panic: a method given a particle index past the end, or
//! asked for more particles than [`Limits::max_particles`] allows, records
//! the first such error, adds nothing, and the built scene carries it —
//! [`Scene::validate`] and [`Scene::to_json`] report it as a
//! [`SceneError`] naming the method, the index or count, and the rule. The
//! particle limit is checked before anything is allocated.

use crate::plan::{Item, Limits, SceneError};
use crate::rng::SplitMix64;
use crate::scene::*;
use glam::{DVec3, UVec3};
use std::ops::Range;

/// Bytes the builder holds per particle (position, velocity, radius,
/// inverse mass in f64).
const BUILDER_BYTES_PER_PARTICLE: u64 = 24 + 24 + 8 + 8;

/// A lattice of grains for [`SceneBuilder::lattice`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Lattice {
    /// The first site (m).
    pub min: DVec3,
    /// Sites along x, y and z.
    pub counts: UVec3,
    /// Distance between neighbouring sites (m).
    pub spacing: f64,
    /// Radius of every grain (m).
    pub radius: f64,
    /// Inverse mass of every grain (1/kg).
    pub inv_mass: f64,
    /// Largest random offset per axis (m); zero: exact sites.
    pub jitter: DVec3,
    /// Seed of the offsets.
    pub seed: u64,
    /// At most this many grains (the lower layers first); `None`: every site.
    pub count: Option<u32>,
}

/// Builds a [`Scene`] piece by piece. Attributes equal for every particle
/// are stored once by [`SceneBuilder::build`].
#[derive(Clone, Debug, Default)]
pub struct SceneBuilder {
    positions: Vec<DVec3>,
    velocities: Vec<DVec3>,
    radius: Vec<f64>,
    inv_mass: Vec<f64>,
    scene: Scene,
    limits: Limits,
}

impl SceneBuilder {
    /// An empty scene with default forces and solver settings and the
    /// default [`Limits`].
    pub fn new() -> Self {
        Self::default()
    }

    /// An empty scene whose particle count is bounded by `limits` instead
    /// of the default (validate the result with [`Scene::validate_with`]
    /// and the same limits).
    pub fn with_limits(limits: Limits) -> Self {
        SceneBuilder {
            limits,
            ..Self::default()
        }
    }

    /// The first mistake recorded so far (also carried by the built scene).
    pub fn error(&self) -> Option<&SceneError> {
        self.scene.builder_error()
    }

    /// Records a mistake (only the first is kept); the built scene carries
    /// it and fails validation.
    pub(crate) fn record(&mut self, e: SceneError) {
        self.scene.record_builder_error(e);
    }

    /// The scene's lists and settings beside the particles (bars, anchors,
    /// guides, colliders, forces, collisions, solver), for the scene-file
    /// expansion.
    pub(crate) fn rest_mut(&mut self) -> &mut Scene {
        &mut self.scene
    }

    /// Whether `more` particles fit under the limit; records an error
    /// naming `method` and the request when they do not.
    fn room(&mut self, method: &str, field: &str, value: impl std::fmt::Debug, more: u64) -> bool {
        let have = self.positions.len() as u64;
        let max = self.limits.particles() as u64;
        if have.saturating_add(more) <= max {
            return true;
        }
        let needs = more.saturating_mul(BUILDER_BYTES_PER_PARTICLE);
        self.record(SceneError::new(
            Item::Scene,
            None,
            field,
            value,
            format!(
                "SceneBuilder::{method} asks for {more} more particles (the builder has {have}), \
                 which need {needs} B in the builder alone; at most {max} particles are allowed \
                 (Limits::max_particles)"
            ),
        ));
        false
    }

    /// Whether `i` is a particle added so far; records an error naming
    /// `method` when it is not.
    fn index_ok(&mut self, method: &str, i: u32) -> bool {
        let n = self.positions.len();
        if (i as usize) < n {
            return true;
        }
        self.record(SceneError::new(
            Item::Particle,
            Some(i as usize),
            "index",
            i,
            format!("SceneBuilder::{method}: particle index out of range (the builder has {n} particles)"),
        ));
        false
    }

    /// Adds one particle; returns its index. Beyond the particle limit it
    /// records an error, adds nothing and returns `u32::MAX`.
    pub fn particle(&mut self, position: DVec3, radius: f64, inv_mass: f64) -> u32 {
        if !self.room("particle", "particles", self.positions.len() + 1, 1) {
            return u32::MAX;
        }
        self.push(position, radius, inv_mass)
    }

    fn push(&mut self, position: DVec3, radius: f64, inv_mass: f64) -> u32 {
        self.positions.push(position);
        self.velocities.push(DVec3::ZERO);
        self.radius.push(radius);
        self.inv_mass.push(inv_mass);
        (self.positions.len() - 1) as u32
    }

    /// Sets the initial velocity of particle `i` (an index past the end is
    /// recorded as an error).
    pub fn velocity(&mut self, i: u32, v: DVec3) -> &mut Self {
        if self.index_ok("velocity", i) {
            self.velocities[i as usize] = v;
        }
        self
    }

    /// Pins particle `i` (inverse mass 0; an index past the end is recorded
    /// as an error).
    pub fn pin(&mut self, i: u32) -> &mut Self {
        if self.index_ok("pin", i) {
            self.inv_mass[i as usize] = 0.0;
        }
        self
    }

    /// Sets the inverse mass of particle `i` (an index past the end is
    /// recorded as an error).
    pub fn inv_mass(&mut self, i: u32, w: f64) -> &mut Self {
        if self.index_ok("inv_mass", i) {
            self.inv_mass[i as usize] = w;
        }
        self
    }

    /// Sets the radius of particle `i` (an index past the end is recorded
    /// as an error).
    pub fn radius(&mut self, i: u32, r: f64) -> &mut Self {
        if self.index_ok("radius", i) {
            self.radius[i as usize] = r;
        }
        self
    }

    /// Position of particle `i` as built so far; `None` past the end.
    pub fn position(&self, i: u32) -> Option<DVec3> {
        self.positions.get(i as usize).copied()
    }

    /// Number of particles so far.
    pub fn len(&self) -> usize {
        self.positions.len()
    }

    /// True when no particle was added.
    pub fn is_empty(&self) -> bool {
        self.positions.is_empty()
    }

    /// A bar between `a` and `b` with the current distance as rest length.
    pub fn bar(&mut self, a: u32, b: u32) -> &mut Self {
        self.scene.bars.push(Bar { a, b, length: None });
        self
    }

    /// An anchor holding particle `i` at its current distance from `point`.
    pub fn anchor(&mut self, i: u32, point: DVec3) -> &mut Self {
        self.scene.anchors.push(Anchor {
            particle: i,
            point,
            distance: None,
        });
        self
    }

    /// A guide keeping particle `i` at `distance` from `shape`.
    pub fn guide(&mut self, i: u32, shape: GuideShape, distance: f64) -> &mut Self {
        self.scene.guides.push(Guide {
            particle: i,
            shape,
            distance,
        });
        self
    }

    /// Adds a collider (its particle contacts take the scene's material).
    pub fn collider(&mut self, c: Collider) -> &mut Self {
        self.scene.colliders.push(c);
        self
    }

    /// Adds a collider with its own friction and restitution, which replace
    /// the scene's [`SceneBuilder::material`] for the contacts of particles
    /// with it (docs/MODEL.md §3.2, §3.3; [`Scene::collider_materials`]);
    /// validation checks the values.
    pub fn collider_with_material(&mut self, c: Collider, m: Material) -> &mut Self {
        let k = self.scene.colliders.len();
        self.scene.colliders.push(c);
        self.scene.collider_materials.resize(k, None);
        self.scene.collider_materials.push(Some(m));
        self
    }

    /// Sets gravity.
    pub fn gravity(&mut self, g: DVec3) -> &mut Self {
        self.scene.forces.gravity = g;
        self
    }

    /// Sets the damping factor δ (docs/MODEL.md §2).
    pub fn damping(&mut self, d: f64) -> &mut Self {
        self.scene.forces.damping = d;
        self
    }

    /// Sets the friction and restitution of every contact and collider
    /// (docs/MODEL.md §3.2, §3.3); validation checks the values.
    pub fn material(&mut self, m: Material) -> &mut Self {
        self.scene.material = m;
        self
    }

    /// Turns particle–particle collisions on with a grid strategy.
    pub fn collisions(&mut self, strategy: GridStrategy) -> &mut Self {
        self.scene.collisions.enabled = true;
        self.scene.collisions.strategy = strategy;
        self
    }

    /// Mutable access to the solver settings.
    pub fn solver(&mut self) -> &mut Solver {
        &mut self.scene.solver
    }

    /// A lattice block of `counts` particles from `min`, `spacing` apart.
    pub fn block(
        &mut self,
        min: DVec3,
        counts: UVec3,
        spacing: f64,
        radius: f64,
        inv_mass: f64,
    ) -> Range<u32> {
        let start = self.len() as u32;
        let total = u64::from(counts.x)
            .saturating_mul(u64::from(counts.y))
            .saturating_mul(u64::from(counts.z));
        if !self.room("block", "counts", counts, total) {
            return start..start;
        }
        for k in 0..counts.z {
            for j in 0..counts.y {
                for i in 0..counts.x {
                    let p = min + DVec3::new(i as f64, j as f64, k as f64) * spacing;
                    self.push(p, radius, inv_mass);
                }
            }
        }
        start..self.len() as u32
    }

    /// A lattice of grains: `counts` sites `spacing` apart from `min`, filled
    /// layer by layer along y (x fastest, then z, then y), each position
    /// moved by a uniform random offset in `[-jitter, jitter]` per axis (drawn
    /// x, y, z from [`SplitMix64`] seeded with `seed`, an axis with jitter 0
    /// draws nothing), stopping after `count` particles when given. The
    /// scene file's `block` generator and [`crate::scenes::granular_box`].
    pub fn lattice(&mut self, l: &Lattice) -> Range<u32> {
        let start = self.len() as u32;
        let sites = u64::from(l.counts.x)
            .saturating_mul(u64::from(l.counts.y))
            .saturating_mul(u64::from(l.counts.z));
        let total = l.count.map_or(sites, |c| sites.min(u64::from(c)));
        if !self.room("lattice", "counts", l.counts, total) {
            return start..start;
        }
        let mut rng = SplitMix64::new(l.seed);
        let mut draw = |j: f64| if j > 0.0 { rng.range(-j, j) } else { 0.0 };
        let mut k = 0u64;
        'fill: for y in 0..l.counts.y {
            for z in 0..l.counts.z {
                for x in 0..l.counts.x {
                    if k == total {
                        break 'fill;
                    }
                    let jitter = DVec3::new(draw(l.jitter.x), draw(l.jitter.y), draw(l.jitter.z));
                    let p = DVec3::new(x as f64, y as f64, z as f64) * l.spacing + l.min + jitter;
                    self.push(p, l.radius, l.inv_mass);
                    k += 1;
                }
            }
        }
        start..self.len() as u32
    }

    /// A rope of `links` bars from `start` to `end` (`links + 1` particles),
    /// the first particle pinned when `pin_start`.
    pub fn rope(
        &mut self,
        start: DVec3,
        end: DVec3,
        links: u32,
        radius: f64,
        inv_mass: f64,
        pin_start: bool,
    ) -> Range<u32> {
        let first = self.len() as u32;
        if !self.room("rope", "links", links, u64::from(links) + 1) {
            return first..first;
        }
        for k in 0..=links {
            let t = k as f64 / links.max(1) as f64;
            self.push(start.lerp(end, t), radius, inv_mass);
        }
        for k in 0..links {
            self.bar(first + k, first + k + 1);
        }
        if pin_start {
            self.pin(first);
        }
        first..self.len() as u32
    }

    /// A cloth of `nu × nv` particles from `origin` along `u` and `v`
    /// (vectors between neighbours), with structural bars and, when `shear`,
    /// both diagonals of every quad. Particle (i, j) is `start + j·nu + i`.
    #[allow(clippy::too_many_arguments)]
    pub fn cloth(
        &mut self,
        origin: DVec3,
        u: DVec3,
        v: DVec3,
        nu: u32,
        nv: u32,
        radius: f64,
        inv_mass: f64,
        shear: bool,
    ) -> Range<u32> {
        let first = self.len() as u32;
        if !self.room("cloth", "nu × nv", (nu, nv), u64::from(nu) * u64::from(nv)) {
            return first..first;
        }
        for j in 0..nv {
            for i in 0..nu {
                self.push(origin + u * i as f64 + v * j as f64, radius, inv_mass);
            }
        }
        let id = |i: u32, j: u32| first + j * nu + i;
        for j in 0..nv {
            for i in 0..nu {
                if i + 1 < nu {
                    self.bar(id(i, j), id(i + 1, j));
                }
                if j + 1 < nv {
                    self.bar(id(i, j), id(i, j + 1));
                }
                if shear && i + 1 < nu && j + 1 < nv {
                    self.bar(id(i, j), id(i + 1, j + 1));
                    self.bar(id(i + 1, j), id(i, j + 1));
                }
            }
        }
        first..self.len() as u32
    }

    /// `count` particles at uniformly random positions in the box
    /// `[min, max)`, radii uniform in `radius` (a range; equal ends give one
    /// radius), reproducible from `seed`. Overlaps are allowed: the
    /// relaxation separates them.
    pub fn random_fill(
        &mut self,
        min: DVec3,
        max: DVec3,
        count: u32,
        radius: (f64, f64),
        inv_mass: f64,
        seed: u64,
    ) -> Range<u32> {
        let first = self.len() as u32;
        if !self.room("random_fill", "count", count, u64::from(count)) {
            return first..first;
        }
        let mut rng = SplitMix64::new(seed);
        for _ in 0..count {
            let p = DVec3::new(
                rng.range(min.x, max.x),
                rng.range(min.y, max.y),
                rng.range(min.z, max.z),
            );
            let r = if radius.1 > radius.0 {
                rng.range(radius.0, radius.1)
            } else {
                radius.0
            };
            self.push(p, r, inv_mass);
        }
        first..self.len() as u32
    }

    /// The scene; radius and inverse mass are stored once when uniform, and
    /// velocities dropped when all zero. A recorded mistake
    /// ([`SceneBuilder::error`]) travels with it and fails validation.
    pub fn build(&self) -> Scene {
        self.clone().into_scene()
    }

    /// [`SceneBuilder::build`] without copying the particle lists.
    pub fn into_scene(self) -> Scene {
        fn compress(v: Vec<f64>, default: f64) -> Attribute {
            match v.first() {
                None => Attribute::Uniform(default),
                Some(&f) if v.iter().all(|x| x.to_bits() == f.to_bits()) => Attribute::Uniform(f),
                Some(_) => Attribute::PerParticle(v),
            }
        }
        let mut s = self.scene;
        s.particles = Particles {
            positions: self.positions,
            velocities: if self.velocities.iter().all(|v| *v == DVec3::ZERO) {
                Vec::new()
            } else {
                self.velocities
            },
            radius: compress(self.radius, 0.5),
            inv_mass: compress(self.inv_mass, 1.0),
        };
        s
    }
}
