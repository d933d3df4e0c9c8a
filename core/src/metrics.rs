//! Accuracy metrics, computed in f64 from state read back from
//! any backend, by code independent of every backend's grid: the contact
//! search here is a plain hash map of cells, a reference for the grids.

use crate::plan::{Item, Plan, SceneError};
use crate::scene::Attribute;
use glam::DVec3;
use std::collections::HashMap;

/// Accuracy and conservation measures of one state.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Metrics {
    /// Largest bar strain |L − L0| / L0 (bars of rest length 0 use |L|).
    pub bar_strain_max: f64,
    /// RMS bar strain.
    pub bar_strain_rms: f64,
    /// Largest anchor error | |x − p| − distance | (m).
    pub anchor_error_max: f64,
    /// Largest guide error (m).
    pub guide_error_max: f64,
    /// Overlapping particle pairs.
    pub contacts: usize,
    /// Largest overlap / smaller radius over overlapping pairs.
    pub penetration_max: f64,
    /// Mean overlap / smaller radius over overlapping pairs (0 without).
    pub penetration_mean: f64,
    /// Largest collider violation (m): how far a particle is inside a collider.
    pub collider_violation_max: f64,
    /// Kinetic energy Σ ½ m |d/h|² over free particles (J).
    pub kinetic: f64,
    /// Potential energy Σ −m g·x over free particles (J).
    pub potential: f64,
    /// Momentum Σ m d/h over free particles (kg·m/s).
    pub momentum: DVec3,
    /// Largest speed |d| / h (m/s).
    pub max_speed: f64,
    /// Whether every position and displacement is finite.
    pub finite: bool,
}

impl Metrics {
    /// Kinetic plus potential energy.
    pub fn energy(&self) -> f64 {
        self.kinetic + self.potential
    }
}

/// A buffer whose length must equal the particle count.
fn check_len(field: &str, len: usize, n: usize) -> Result<(), SceneError> {
    if len == n {
        Ok(())
    } else {
        Err(SceneError::new(
            Item::Scene,
            None,
            field,
            len,
            format!("buffer length must equal the particle count {n}"),
        ))
    }
}

/// Every overlapping pair (i < j, |x_i − x_j| < r_i + r_j), sorted, found
/// with a hash map of cells of edge 2·max radius. A reference contact set
/// independent of the backends' grids. A per-particle `radius` whose length
/// differs from `x`'s, or more than `u32::MAX` positions, is an error.
pub fn contact_pairs(x: &[DVec3], radius: &Attribute) -> Result<Vec<(u32, u32)>, SceneError> {
    let n = x.len();
    if let Attribute::PerParticle(r) = radius {
        check_len("radius", r.len(), n)?;
    }
    if n > u32::MAX as usize {
        return Err(SceneError::new(
            Item::Scene,
            None,
            "positions",
            n,
            "at most u32::MAX positions (indices are u32)",
        ));
    }
    let rmax = (0..n).map(|i| radius.get(i)).fold(0.0, f64::max);
    if n < 2 || !(rmax > 0.0 && rmax.is_finite()) {
        return Ok(Vec::new());
    }
    let inv = 1.0 / (2.0 * rmax);
    let key = |p: DVec3| {
        let c = (p * inv).floor();
        (c.x as i64, c.y as i64, c.z as i64)
    };
    let mut cells: HashMap<(i64, i64, i64), Vec<u32>> = HashMap::new();
    for (i, p) in x.iter().enumerate() {
        cells.entry(key(*p)).or_default().push(i as u32);
    }
    let mut out = Vec::new();
    for (i, p) in x.iter().enumerate() {
        let (cx, cy, cz) = key(*p);
        for o in crate::grid::NEIGHBOURS {
            // Cells of coordinates beyond ±2⁶³ cells saturate; a neighbour
            // past the end does not exist (no overflow, no cell visited twice).
            let (Some(kx), Some(ky), Some(kz)) = (
                cx.checked_add(o.x as i64),
                cy.checked_add(o.y as i64),
                cz.checked_add(o.z as i64),
            ) else {
                continue;
            };
            if let Some(list) = cells.get(&(kx, ky, kz)) {
                for &j in list {
                    if (j as usize) > i {
                        let r = radius.get(i) + radius.get(j as usize);
                        if (x[j as usize] - *p).length_squared() < r * r {
                            out.push((i as u32, j));
                        }
                    }
                }
            }
        }
    }
    out.sort_unstable();
    Ok(out)
}

/// Measures a state (`x`, `d`, read back from a backend) against its plan.
/// Buffers whose length differs from the plan's particle count are an
/// error naming the buffer; non-finite state is measured (with
/// [`Metrics::finite`] false), never a panic.
pub fn measure(plan: &Plan, x: &[DVec3], d: &[DVec3]) -> Result<Metrics, SceneError> {
    check_len("positions", x.len(), plan.len())?;
    check_len("displacements", d.len(), plan.len())?;
    let s = plan.scene();
    let p = &s.particles;
    let h = plan.h();
    let mut m = Metrics {
        finite: x.iter().chain(d).all(|v| v.is_finite()),
        ..Metrics::default()
    };

    let mut sq = 0.0;
    for (b, &rest) in s.bars.iter().zip(plan.bar_rest()) {
        let l = x[b.a as usize].distance(x[b.b as usize]);
        let strain = if rest > 0.0 {
            (l - rest).abs() / rest
        } else {
            l
        };
        m.bar_strain_max = m.bar_strain_max.max(strain);
        sq += strain * strain;
    }
    if !s.bars.is_empty() {
        m.bar_strain_rms = (sq / s.bars.len() as f64).sqrt();
    }
    for (a, &dist) in s.anchors.iter().zip(plan.anchor_distance()) {
        let e = (x[a.particle as usize].distance(a.point) - dist).abs();
        m.anchor_error_max = m.anchor_error_max.max(e);
    }
    for g in &s.guides {
        let xi = x[g.particle as usize];
        let e = crate::math::guide_correction(xi, &g.shape, g.distance, g.particle).length();
        m.guide_error_max = m.guide_error_max.max(e);
    }

    let pairs = contact_pairs(x, &p.radius)?;
    let mut pen_sum = 0.0;
    for &(i, j) in &pairs {
        let (ri, rj) = (p.radius.get(i as usize), p.radius.get(j as usize));
        let overlap = ri + rj - x[i as usize].distance(x[j as usize]);
        let pen = overlap / ri.min(rj);
        m.penetration_max = m.penetration_max.max(pen);
        pen_sum += pen;
    }
    m.contacts = pairs.len();
    if !pairs.is_empty() {
        m.penetration_mean = pen_sum / pairs.len() as f64;
    }

    for i in 0..p.len() {
        let r = p.radius.get(i);
        for c in &s.colliders {
            let v = crate::math::collider_correction(x[i], r, c, i as u32).length();
            m.collider_violation_max = m.collider_violation_max.max(v);
        }
        let w = p.inv_mass.get(i);
        if w > 0.0 {
            let mass = 1.0 / w;
            let v = d[i] / h;
            m.kinetic += 0.5 * mass * v.length_squared();
            m.potential -= mass * s.forces.gravity.dot(x[i]);
            m.momentum += v * mass;
            m.max_speed = m.max_speed.max(v.length());
        }
    }
    Ok(m)
}
