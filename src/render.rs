//! A small software renderer for pictures of a state, so frames are drawn
//! on a machine without a GPU: spheres shaded by their normal and darkened
//! with depth, bars as lines, colliders and guides outlined, from an
//! orthographic or a perspective camera, with a depth buffer. PNG output
//! with the `png` crate, animated GIF with the `gif` crate (a fixed
//! 6 × 6 × 6 colour cube, no quantisation pass).

use glam::DVec3;
use particula::{Collider, GuideShape, Plan};
use std::path::Path;

/// How the camera projects.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Projection {
    /// Parallel rays: sizes do not change with depth.
    Orthographic,
    /// A pinhole camera with a 40° vertical field of view.
    Perspective,
}

/// A camera looking at `target` from `eye`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    /// Where it is.
    pub eye: DVec3,
    /// What it looks at.
    pub target: DVec3,
    /// The projection.
    pub projection: Projection,
    /// Half the visible height at the target (orthographic), m.
    pub half_height: f64,
    /// Vertical field of view (perspective), radians.
    pub fov_y: f64,
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
}

/// An RGB image, row-major from the top left.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Image {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// 3 bytes per pixel.
    pub rgb: Vec<u8>,
}

/// The background colour at row `y` of `h` (a vertical gradient).
fn background(y: u32, h: u32) -> [u8; 3] {
    let t = y as f64 / h.max(1) as f64;
    let c = |a: f64, b: f64| (a + (b - a) * t) as u8;
    [c(28.0, 12.0), c(32.0, 14.0), c(44.0, 20.0)]
}

/// The bounds of what a plan shows: its initial positions and every
/// bounded collider.
fn bounds(plan: &Plan) -> (DVec3, DVec3) {
    let s = plan.scene();
    let (mut lo, mut hi) = (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY));
    let mut add = |p: DVec3, r: f64| {
        lo = lo.min(p - r);
        hi = hi.max(p + r);
    };
    for (i, p) in s.particles.positions.iter().enumerate() {
        add(*p, s.particles.radius.get(i));
    }
    for c in &s.colliders {
        match c {
            Collider::Box { min, max, .. } => {
                add(*min, 0.0);
                add(*max, 0.0);
            }
            Collider::Sphere { center, radius, .. } => add(*center, *radius),
            Collider::Capsule { a, b, radius } => {
                add(*a, *radius);
                add(*b, *radius);
            }
            Collider::Plane { .. } => {}
        }
    }
    if !lo.is_finite() {
        return (DVec3::splat(-1.0), DVec3::splat(1.0));
    }
    (lo, hi)
}

impl Camera {
    /// A camera that frames the plan's scene (its initial positions and
    /// bounded colliders) from the front, a little above and to the right.
    pub fn fit(plan: &Plan, projection: Projection, width: u32, height: u32) -> Camera {
        let (lo, hi) = bounds(plan);
        let target = (lo + hi) * 0.5;
        let radius = ((hi - lo).length() * 0.5).max(1e-3);
        let dir = DVec3::new(0.45, 0.5, 1.0).normalize();
        let fov_y = 40f64.to_radians();
        let aspect = width as f64 / height.max(1) as f64;
        // Fit the bounding sphere in the shorter side of the view.
        let fit = radius * 1.08 / aspect.min(1.0);
        let dist = (fit / (fov_y * 0.5).tan()).max(radius * 1.5);
        Camera {
            eye: target + dir * dist,
            target,
            projection,
            half_height: fit,
            fov_y,
            width: width.max(1),
            height: height.max(1),
        }
    }

    /// The camera's right, up and forward unit vectors.
    fn basis(&self) -> (DVec3, DVec3, DVec3) {
        let f = (self.target - self.eye).normalize_or(DVec3::NEG_Z);
        let r = f.cross(DVec3::Y).normalize_or(DVec3::X);
        (r, r.cross(f), f)
    }

    /// Pixel coordinates, depth along the view and pixels per metre at
    /// `p`; `None` behind a perspective camera.
    fn project(&self, p: DVec3, basis: (DVec3, DVec3, DVec3)) -> Option<(f64, f64, f64, f64)> {
        let (r, u, f) = basis;
        let q = p - self.eye;
        let z = q.dot(f);
        let half = self.height as f64 * 0.5;
        let scale = match self.projection {
            Projection::Orthographic => half / self.half_height,
            Projection::Perspective => {
                if z <= 1e-6 {
                    return None;
                }
                half / ((self.fov_y * 0.5).tan() * z)
            }
        };
        Some((
            self.width as f64 * 0.5 + q.dot(r) * scale,
            half - q.dot(u) * scale,
            z,
            scale,
        ))
    }
}

struct Canvas {
    w: i64,
    h: i64,
    rgb: Vec<u8>,
    depth: Vec<f64>,
}

impl Canvas {
    fn put(&mut self, x: i64, y: i64, z: f64, c: [u8; 3]) {
        if x < 0 || y < 0 || x >= self.w || y >= self.h {
            return;
        }
        let k = (y * self.w + x) as usize;
        if z < self.depth[k] {
            self.depth[k] = z;
            self.rgb[3 * k..3 * k + 3].copy_from_slice(&c);
        }
    }

    /// A line from `a` to `b` (pixel x, y, depth), depth-tested.
    fn line(&mut self, a: (f64, f64, f64), b: (f64, f64, f64), c: [u8; 3]) {
        let steps = (b.0 - a.0)
            .abs()
            .max((b.1 - a.1).abs())
            .ceil()
            .clamp(1.0, 1e5) as usize;
        for k in 0..=steps {
            let t = k as f64 / steps as f64;
            let x = a.0 + (b.0 - a.0) * t;
            let y = a.1 + (b.1 - a.1) * t;
            let z = a.2 + (b.2 - a.2) * t;
            self.put(x.round() as i64, y.round() as i64, z, c);
        }
    }
}

/// Draws the state `x` (user order, as `read_positions` gives it) of
/// `plan` from `cam`: shaded particles, then bars and anchors as lines,
/// collider and guide outlines.
pub fn render(plan: &Plan, x: &[DVec3], cam: &Camera) -> Image {
    let mut canvas = Canvas::background(cam);
    let pen = Pen {
        cam,
        basis: cam.basis(),
    };
    draw_particles(&mut canvas, &pen, plan, x);
    draw_links(&mut canvas, &pen, plan, x);
    let (lo, hi) = bounds(plan);
    let outline = Outline {
        lo,
        hi,
        extent: (hi - lo).length().max(1.0),
    };
    draw_colliders(&mut canvas, &pen, plan, &outline);
    draw_guides(&mut canvas, &pen, plan, &outline);
    Image {
        width: cam.width,
        height: cam.height,
        rgb: canvas.rgb,
    }
}

/// The camera and its basis: projects scene points and draws lines.
struct Pen<'a> {
    cam: &'a Camera,
    basis: (DVec3, DVec3, DVec3),
}

impl Pen<'_> {
    fn point(&self, p: DVec3) -> Option<(f64, f64, f64)> {
        self.cam
            .project(p, self.basis)
            .map(|(a, b, c, _)| (a, b, c))
    }

    /// The segment `a`–`b`, where both ends are in front of the camera.
    fn seg(&self, canvas: &mut Canvas, a: DVec3, b: DVec3, c: [u8; 3]) {
        if let (Some(a), Some(b)) = (self.point(a), self.point(b)) {
            canvas.line(a, b, c);
        }
    }

    /// The polyline through `pts`.
    fn poly(&self, canvas: &mut Canvas, pts: &[DVec3], c: [u8; 3]) {
        for w2 in pts.windows(2) {
            self.seg(canvas, w2[0], w2[1], c);
        }
    }
}

/// The scene's bounds, for outlines of unbounded shapes (planes, lines).
struct Outline {
    lo: DVec3,
    hi: DVec3,
    extent: f64,
}

/// A circle of `radius` around `center` in the plane of `normal`, as a
/// closed polyline of 96 segments.
fn circle(center: DVec3, normal: DVec3, radius: f64) -> Vec<DVec3> {
    let n = normal.normalize_or(DVec3::Y);
    let u = n.any_orthonormal_vector();
    let v = n.cross(u);
    (0..=96)
        .map(|k| {
            let a = std::f64::consts::TAU * k as f64 / 96.0;
            center + (u * a.cos() + v * a.sin()) * radius
        })
        .collect()
}

/// Every finite particle as a depth-buffered disc shaded as a sphere lit
/// from the upper left; pinned particles grey, nearer ones brighter.
fn draw_particles(canvas: &mut Canvas, pen: &Pen, plan: &Plan, x: &[DVec3]) {
    let (cam, basis) = (pen.cam, pen.basis);
    let (w, h) = (canvas.w, canvas.h);
    let s = plan.scene();
    // Depth range of the particles, for the depth shading.
    let zs: Vec<f64> = x
        .iter()
        .filter_map(|p| cam.project(*p, basis).map(|q| q.2))
        .collect();
    let (zmin, zmax) = zs
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &z| {
            (a.min(z), b.max(z))
        });
    let zspan = (zmax - zmin).max(1e-9);
    // Light from the upper left, towards the scene (camera coordinates).
    let light = DVec3::new(-0.45, 0.6, 0.66).normalize();
    for (i, p) in x.iter().enumerate() {
        if !p.is_finite() {
            continue;
        }
        let Some((px, py, z, scale)) = cam.project(*p, basis) else {
            continue;
        };
        let r = s.particles.radius.get(i);
        let rp = (r * scale).max(0.7);
        let pinned = s.particles.inv_mass.get(i) == 0.0;
        let base = if pinned {
            [0.55, 0.6, 0.7]
        } else {
            [0.95, 0.62, 0.25]
        };
        // Nearer is brighter: from 1 at the nearest particle to 0.45 at the
        // farthest.
        let fade = 1.0 - 0.55 * ((z - zmin) / zspan).clamp(0.0, 1.0);
        let (x0, x1) = ((px - rp).floor() as i64, (px + rp).ceil() as i64);
        let (y0, y1) = ((py - rp).floor() as i64, (py + rp).ceil() as i64);
        if x1 < 0 || y1 < 0 || x0 >= w || y0 >= h {
            continue;
        }
        for yy in y0.max(0)..=y1.min(h - 1) {
            for xx in x0.max(0)..=x1.min(w - 1) {
                let dx = (xx as f64 + 0.5 - px) / rp;
                let dy = (yy as f64 + 0.5 - py) / rp;
                let q = dx * dx + dy * dy;
                if q > 1.0 {
                    continue;
                }
                let nz = (1.0 - q).sqrt();
                // Camera coordinates: x right, y up, z towards the viewer.
                let n = DVec3::new(dx, -dy, nz);
                let lambert = n.dot(light).max(0.0);
                let shade = (0.22 + 0.78 * lambert) * fade;
                let c = base.map(|b| (255.0 * (b * shade).min(1.0)) as u8);
                canvas.put(xx, yy, z - nz * r, c);
            }
        }
    }
}

/// Bars and anchors as lines.
fn draw_links(canvas: &mut Canvas, pen: &Pen, plan: &Plan, x: &[DVec3]) {
    let s = plan.scene();
    for bar in &s.bars {
        let (a, b) = (bar.a as usize, bar.b as usize);
        if a < x.len() && b < x.len() {
            pen.seg(canvas, x[a], x[b], [235, 235, 220]);
        }
    }
    for a in &s.anchors {
        if (a.particle as usize) < x.len() {
            pen.seg(canvas, a.point, x[a.particle as usize], [200, 200, 255]);
        }
    }
}

/// Collider outlines: box edges, sphere silhouette and equator, capsule
/// rims and sides, a grid patch of a plane under the scene.
fn draw_colliders(canvas: &mut Canvas, pen: &Pen, plan: &Plan, o: &Outline) {
    let outline = [120, 200, 255];
    let (lo, hi, extent) = (o.lo, o.hi, o.extent);
    for c in &plan.scene().colliders {
        match c {
            Collider::Box { min, max, .. } => {
                let corner = |k: u32| {
                    DVec3::new(
                        if k & 1 == 0 { min.x } else { max.x },
                        if k & 2 == 0 { min.y } else { max.y },
                        if k & 4 == 0 { min.z } else { max.z },
                    )
                };
                for a in 0..8u32 {
                    for bit in [1, 2, 4] {
                        if a & bit == 0 {
                            pen.poly(canvas, &[corner(a), corner(a | bit)], outline);
                        }
                    }
                }
            }
            Collider::Sphere { center, radius, .. } => {
                // The silhouette: a circle facing the camera, and the equator.
                let to_eye = pen.cam.eye - *center;
                pen.poly(canvas, &circle(*center, to_eye, *radius), outline);
                pen.poly(canvas, &circle(*center, DVec3::Y, *radius), outline);
            }
            Collider::Capsule { a, b, radius } => {
                let axis = *b - *a;
                pen.poly(canvas, &circle(*a, axis, *radius), outline);
                pen.poly(canvas, &circle(*b, axis, *radius), outline);
                let side = axis
                    .cross(pen.cam.eye - (*a + *b) * 0.5)
                    .normalize_or(DVec3::Y)
                    * *radius;
                pen.poly(canvas, &[*a + side, *b + side], outline);
                pen.poly(canvas, &[*a - side, *b - side], outline);
            }
            Collider::Plane { point, normal } => {
                // A square patch of the plane under the scene, with a grid.
                let n = normal.normalize_or(DVec3::Y);
                let centre = (lo + hi) * 0.5;
                let c0 = centre - n * (centre - *point).dot(n);
                let u = n.any_orthonormal_vector();
                let v = n.cross(u);
                let half = extent * 0.6;
                for k in 0..=8 {
                    let t = -half + 2.0 * half * k as f64 / 8.0;
                    let col = [70, 110, 140];
                    pen.poly(canvas, &[c0 + u * t - v * half, c0 + u * t + v * half], col);
                    pen.poly(canvas, &[c0 + v * t - u * half, c0 + v * t + u * half], col);
                }
            }
        }
    }
}

/// Guide shapes (planes are not drawn).
fn draw_guides(canvas: &mut Canvas, pen: &Pen, plan: &Plan, o: &Outline) {
    let guide = [160, 255, 160];
    let extent = o.extent;
    for g in &plan.scene().guides {
        match &g.shape {
            GuideShape::Circle {
                center,
                normal,
                radius,
            } => pen.poly(canvas, &circle(*center, *normal, *radius), guide),
            GuideShape::Segment { a, b } => pen.poly(canvas, &[*a, *b], guide),
            GuideShape::Polyline { points, closed } => {
                let mut pts = points.clone();
                if *closed && !points.is_empty() {
                    pts.push(points[0]);
                }
                pen.poly(canvas, &pts, guide)
            }
            GuideShape::Line { point, direction } => {
                let d = direction.normalize_or(DVec3::X) * extent;
                pen.poly(canvas, &[*point - d, *point + d], guide)
            }
            GuideShape::Plane { .. } => {}
        }
    }
}

impl Canvas {
    /// A canvas of the camera's size filled with the background gradient.
    fn background(cam: &Camera) -> Canvas {
        let (w, h) = (cam.width as i64, cam.height as i64);
        let mut canvas = Canvas {
            w,
            h,
            rgb: Vec::with_capacity((3 * w * h) as usize),
            depth: vec![f64::INFINITY; (w * h) as usize],
        };
        for y in 0..cam.height {
            let c = background(y, cam.height);
            for _ in 0..cam.width {
                canvas.rgb.extend_from_slice(&c);
            }
        }
        canvas
    }
}

impl Image {
    /// Pixels that differ from the background (what was drawn; the
    /// renderer's tests count them).
    #[cfg(test)]
    pub fn drawn_pixels(&self) -> usize {
        (0..self.height)
            .map(|y| {
                let bg = background(y, self.height);
                let row =
                    &self.rgb[(3 * y * self.width) as usize..(3 * (y + 1) * self.width) as usize];
                row.chunks_exact(3).filter(|c| *c != bg).count()
            })
            .sum()
    }

    /// Writes the image as a PNG file.
    pub fn write_png(&self, path: &Path) -> Result<(), RenderError> {
        let io = |source| RenderError::Io {
            path: path.display().to_string(),
            source,
        };
        let file = std::fs::File::create(path).map_err(io)?;
        let mut enc = png::Encoder::new(std::io::BufWriter::new(file), self.width, self.height);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        let encode = |e: png::EncodingError| RenderError::Encode {
            path: path.display().to_string(),
            message: e.to_string(),
        };
        let mut w = enc.write_header().map_err(encode)?;
        w.write_image_data(&self.rgb).map_err(encode)?;
        w.finish().map_err(encode)
    }

    /// The image in the 6 × 6 × 6 colour cube of [`palette`].
    fn indexed(&self) -> Vec<u8> {
        self.rgb
            .chunks_exact(3)
            .map(|c| {
                let q = |v: u8| ((v as u32 * 5 + 127) / 255) as u8;
                q(c[0]) * 36 + q(c[1]) * 6 + q(c[2])
            })
            .collect()
    }
}

/// The GIF palette: the 216 colours of the 6 × 6 × 6 cube.
fn palette() -> Vec<u8> {
    (0..216u32)
        .flat_map(|i| [i / 36, (i / 6) % 6, i % 6].map(|c| (c * 51) as u8))
        .collect()
}

/// Why a picture could not be written.
#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    /// The file could not be created or written.
    #[error("{path}: {source}")]
    Io {
        /// The path.
        path: String,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The encoder failed.
    #[error("{path}: {message}")]
    Encode {
        /// The path.
        path: String,
        /// The encoder's message.
        message: String,
    },
}

/// An animated GIF being written, one frame at a time.
pub struct GifWriter {
    path: String,
    enc: gif::Encoder<std::io::BufWriter<std::fs::File>>,
    width: u16,
    height: u16,
    delay: u16,
}

impl GifWriter {
    /// Creates `path` for frames of `width × height` (at most 65 535
    /// each), shown `delay` hundredths of a second each, looping.
    pub fn create(path: &Path, width: u32, height: u32, delay: u16) -> Result<Self, RenderError> {
        let p = path.display().to_string();
        let encode = |e: gif::EncodingError| RenderError::Encode {
            path: p.clone(),
            message: e.to_string(),
        };
        let (w, h) = (
            u16::try_from(width).map_err(|_| RenderError::Encode {
                path: p.clone(),
                message: format!("a GIF is at most 65535 pixels wide, not {width}"),
            })?,
            u16::try_from(height).map_err(|_| RenderError::Encode {
                path: p.clone(),
                message: format!("a GIF is at most 65535 pixels high, not {height}"),
            })?,
        );
        let file = std::fs::File::create(path).map_err(|source| RenderError::Io {
            path: p.clone(),
            source,
        })?;
        let mut enc =
            gif::Encoder::new(std::io::BufWriter::new(file), w, h, &palette()).map_err(encode)?;
        enc.set_repeat(gif::Repeat::Infinite).map_err(encode)?;
        Ok(GifWriter {
            path: p,
            enc,
            width: w,
            height: h,
            delay,
        })
    }

    /// Appends a frame (of the size given to [`GifWriter::create`]).
    pub fn add(&mut self, img: &Image) -> Result<(), RenderError> {
        if (img.width, img.height) != (self.width as u32, self.height as u32) {
            return Err(RenderError::Encode {
                path: self.path.clone(),
                message: format!(
                    "frame is {}×{}, the GIF {}×{}",
                    img.width, img.height, self.width, self.height
                ),
            });
        }
        let mut frame =
            gif::Frame::from_indexed_pixels(self.width, self.height, img.indexed(), None);
        frame.delay = self.delay;
        self.enc
            .write_frame(&frame)
            .map_err(|e| RenderError::Encode {
                path: self.path.clone(),
                message: e.to_string(),
            })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_sphere_is_drawn_where_it_is_and_shaded() {
        let mut b = particula::SceneBuilder::new();
        b.particle(DVec3::ZERO, 0.5, 1.0);
        b.particle(DVec3::new(3.0, 0.0, 0.0), 0.5, 1.0);
        let plan = b.build().validate().unwrap();
        for proj in [Projection::Orthographic, Projection::Perspective] {
            let cam = Camera::fit(&plan, proj, 160, 120);
            let img = render(&plan, &plan.scene().particles.positions, &cam);
            let drawn = img.drawn_pixels();
            // Two discs of radius 0.5 in a view fitted to a 4 m × 1 m box: a
            // few percent of the image, not nothing and not everything.
            assert!(drawn > 200 && drawn < 160 * 120 / 3, "{proj:?}: {drawn}");
            // Shaded: many distinct colours, not a flat fill.
            let mut colours: Vec<&[u8]> = img.rgb.chunks_exact(3).collect();
            colours.sort();
            colours.dedup();
            assert!(colours.len() > 30, "{proj:?}: {} colours", colours.len());
        }
        // Nothing in view: nothing drawn.
        let cam = Camera::fit(&plan, Projection::Orthographic, 160, 120);
        let far = vec![DVec3::splat(1e6); 2];
        assert_eq!(render(&plan, &far, &cam).drawn_pixels(), 0);
    }
}
