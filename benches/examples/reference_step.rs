//! A hand-written reference of particula's granular-box step, timed side by
//! side with particula's rayon and cpu backends: the measuring stick of
//! the contact work (docs/MODEL.md §5.4).
//!
//! The scene is [`particula_core::scenes::granular_box`] (the contacts
//! bench's builder: radius 0.5, unit inverse mass, 60 Hz, 4 substeps,
//! Jacobi with shared-divisor averaging, ω = 1, f32) with damping
//! 0.999 per substep (δ = 0.999⁴ per step, docs/MODEL.md (E5)). The
//! reference computes the same model — (E4) integration, the Jacobi
//! contact gather (E13)–(E15) with c_i recounted every pass, then the box
//! clamp of §6.3, k times per substep — but written for this machine:
//!
//! - structure of arrays (x, y, z and the displacement apart), counting-
//!   sorted by cell each substep (cell edge 2r, x fastest), an empty
//!   padding layer round the grid so no neighbour index needs a test;
//! - merged rows: every particle is also stored (as entries) in the three
//!   merged rows (y − 1, z), (y, z), (y + 1, z), each interleaving, x by x,
//!   the cells (x, y − 1), (x, y), (x, y + 1); a particle's 27 neighbour
//!   cells are then 3 contiguous entry ranges;
//! - 8 lanes at a time with a mask for a range's tail (entries padded by
//!   8), one partial sum per lane reduced once per particle;
//! - 1/L from an inverse square root refined by Newton steps to f32
//!   rounding, one per pair: AVX2 intrinsics where the CPU has them
//!   (`rsqrtps`, 12 bits, plus one step), else portable 8-lane loops (the
//!   bit-level estimate and three steps);
//! - two passes per iteration: the counts, written straight into the
//!   entries of the particle; the gather with the box clamp fused,
//!   writing the new positions into a second set of entries (a double
//!   buffer), so no fill pass and no candidate list;
//! - the rayon pool's threads (`RAYON_NUM_THREADS=2` on the 2-core
//!   machine), one piece per thread per pass.
//!
//! It skips what the granular box does not need: per-particle radii and
//! masses, pinned particles, coincident centres (a pair closer than
//! 10⁻¹⁵ m contributes nothing), friction, restitution, the depenetration
//! limit. Its results agree with particula's in distribution, not bits
//! (other rounding: rsqrt, a different visit order; at k = 1 the pile sits
//! on plain Jacobi's stability edge, docs/MODEL.md §4.3, so compare k ≥ 2).
//!
//! Prints one Markdown table: ms/step of a settled window (the last
//! `REF_TIMED` of `REF_STEPS` steps, default 100 of 300), max penetration
//! (overlap / r, [`particula_core::measure`] on each end state) and mean
//! speed |d|/h.
//!
//! ```text
//! RAYON_NUM_THREADS=2 cargo run --release -p particula-benches --example reference_step
//! ```
//!
//! ## Measured (2026-12-25, lanes4)
//!
//! One shared 2-core AMD EPYC (AVX-512; the reference ran its AVX2 lanes,
//! particula its dispatched AVX-512 variant), load average 7–9 from four
//! other engineers' builds the whole time: wall times are inflated and
//! noisy (the same binary varied 13–25 ms/step at 10⁴, k = 2, minutes
//! apart), the two-thread columns most, since the second core was
//! rarely free. Read the ratios of one row. Full settings: 300 steps, the
//! last 100 timed. ms/step, the library as on main (a96d3df):
//!
//! | N | k | particula rayon (2 threads) | particula cpu | reference (2 threads) | rayon / ref | cpu / ref | max penetration of r (rayon / cpu / ref) | mean speed m/s |
//! |---:|---:|---:|---:|---:|---:|---:|---|---|
//! | 10⁴ | 1 | 8.15 | 6.41 | 6.74 | 1.21 | 0.95 | 0.0697 / 0.0697 / 0.0699 | 0.189 / 0.189 / 0.195 |
//! | 10⁴ | 2 | 25.5 | 12.9 | 21.8 | 1.17 | 0.59 | 0.0531 / 0.0531 / 0.0413 | 0.176 / 0.176 / 0.179 |
//! | 10⁴ | 4 | 27.3 | 22.1 | 26.8 | 1.02 | 0.82 | 0.0198 / 0.0198 / 0.0196 | 0.156 / 0.156 / 0.171 |
//! | 5·10⁴ | 1 | 60.9 | 45.9 | 57.7 | 1.06 | 0.80 | 0.1402 / 0.1402 / 0.1393 | 0.223 / 0.223 / 0.227 |
//! | 5·10⁴ | 2 | 81.6 | 52.3 | 52.0 | 1.57 | 1.01 | 0.0789 / 0.0789 / 0.0904 | 0.189 / 0.189 / 0.188 |
//! | 5·10⁴ | 4 | 142 | 127 | 144 | 0.98 | 0.88 | 0.0459 / 0.0459 / 0.0429 | 0.175 / 0.175 / 0.163 |
//!
//! The same with one thread (`RAYON_NUM_THREADS=1`, particula cpu against
//! the reference on one core), another run:
//!
//! | N | k | particula cpu | reference (1 thread) | cpu / ref |
//! |---:|---:|---:|---:|---:|
//! | 10⁴ | 1 | 13.6 | 13.1 | 1.04 |
//! | 10⁴ | 2 | 13.6 | 13.7 | 0.99 |
//! | 10⁴ | 4 | 24.8 | 22.7 | 1.09 |
//! | 5·10⁴ | 1 | 44.7 | 49.8 | 0.90 |
//! | 5·10⁴ | 2 | 75.4 | 74.7 | 1.01 |
//! | 5·10⁴ | 4 | 130 | 67.0 | 1.94 |
//!
//! The physics agree: at k = 2 and 4 the max penetrations are 2–5 % of
//! 2r for all three and within 0.6 % of 2r of each other (particula's two
//! backends bit for bit, the reference by its own rounding); mean speeds
//! within 10 %. On this machine particula's serial lane pass is as fast
//! per core as the hand-written step (cpu / ref 0.9–1.1, one outlier),
//! so the 2.9–4.2× gap measured before the lanes is closed per
//! core; the two-thread columns say nothing reliable about rayon's
//! scaling here (both parallel codes mostly ran on one free core).
//!
//! Where the serial time goes (perf, particula cpu, 10⁴, k = 2, 200
//! steps): the lane gather 47 %, the counts 14 %, the merged rows 7.4 %
//! and their ranges 4.9 %, the collider stage 9.5 % (a box clamp through
//! the general collider code, 173 instructions per particle-pass under
//! callgrind at 10³, which the reference pays inside its gather), the grid
//! build 7.3 %, the entry fills 3.3 %. The reference: gather 54 %, counts
//! 18 %, its sort, rows and integration 23 %.
//!
//! `REF_STRATEGIES=1 REF_STEPS=150 REF_TIMED=50`, rayon on 2 threads, same
//! machine and load (docs/MODEL.md §4.7: `Auto` resolves to SortedCells on
//! the CPU backends):
//!
//! | scene | SortedCells | LinkedCells | MultiCell | Linked / Sorted | Multi / Sorted |
//! |---|---:|---:|---:|---:|---:|
//! | demo | 17.5 | 64.7 | 151 | 3.70 | 8.65 |
//! | granular box 10⁴ | 15.5 | 236 | 478 | 15.3 | 31.0 |
//!
//! and the cpu contact stage from its own timer (the demo's default order
//! is Gauss–Seidel; a pair test is one unordered candidate pair, counted
//! once on every path, which the Jacobi lanes evaluate three times: twice
//! in the gather, once in the counts):
//!
//! | scene | order | µs/pass | ns/particle-pass | ns/pair test |
//! |---|---|---:|---:|---:|
//! | demo | auto (Gauss–Seidel) | 506 | 319 | 18.8 |
//! | demo | Jacobi (lanes) | 504 | 317 | 18.3 |
//! | granular box 10⁴ | Jacobi (lanes) | 1 311 | 131 | 10.0 |
//!
//! ## Measured again, on an idle machine (2026-12-25, after the lanes4 runs)
//!
//! The same 2-core AMD EPYC (AVX-512; KVM, 1 MB L2 per core, 32 MB L3),
//! nobody else's builds (load 1.2–1.8), the library as on 55cd54f. Two
//! runs, 2 threads, ms/step (first run / second run):
//!
//! | N | k | particula rayon | particula cpu | reference | rayon / ref | cpu / ref |
//! |---:|---:|---:|---:|---:|---:|---:|
//! | 10⁴ | 1 | 5.86 / 5.32 | 6.24 / 4.30 | 5.30 / 4.71 | 1.10 / 1.13 | 1.18 / 0.91 |
//! | 10⁴ | 2 | 9.82 / 8.37 | 12.6 / 7.86 | 9.31 / 6.53 | 1.05 / 1.28 | 1.36 / 1.20 |
//! | 10⁴ | 4 | 14.1 / 14.9 | 13.3 / 13.0 | 11.8 / 11.4 | 1.20 / 1.30 | 1.13 / 1.14 |
//! | 5·10⁴ | 1 | 19.0 / 28.1 | 33.0 / 30.6 | 27.0 / 27.5 | 0.70 / 1.02 | 1.22 / 1.11 |
//! | 5·10⁴ | 2 | 32.4 / 44.8 | 41.1 / 39.1 | 40.8 / 33.8 | 0.79 / 1.33 | 1.01 / 1.16 |
//! | 5·10⁴ | 4 | 57.8 / 52.3 | 90.2 / 88.2 | 57.3 / 46.3 | 1.01 / 1.13 | 1.57 / 1.91 |
//! | 10⁵ | 1 | — / 55.4 | — / 52.1 | — / 55.5 | — / 1.00 | — / 0.94 |
//! | 10⁵ | 2 | — / 53.7 | — / 71.1 | — / 54.1 | — / 0.99 | — / 1.32 |
//! | 10⁵ | 4 | — / 82.2 | — / 124 | — / 69.2 | — / 1.19 | — / 1.79 |
//!
//! One thread (`RAYON_NUM_THREADS=1`, REF_RUN=cpu,reference): cpu / ref
//! 1.06, 1.16, 1.28 at 10⁴ and 0.98, 1.23, 1.19 at 5·10⁴ (k = 1, 2, 4;
//! 3.52 / 3.33, 6.63 / 5.71, 11.4 / 8.85, 21.8 / 22.2, 40.7 / 33.1, 64.7 /
//! 54.4 ms). The reference on one thread is faster than on two at 10⁴
//! (3.33 against 4.71–5.30 ms at k = 1): on this machine a second thread
//! does not pay at that size for the hand-written step either, so the
//! rayon columns are not a scaling result.
//!
//! Max penetration (of r) over 6 jittered starts at 10⁴ and 4 at 5·10⁴
//! (`REF_SEEDS`, 300 steps, cpu; rayon has the same bits), mean ± sd,
//! particula / reference: 10⁴ k = 1 0.0690 ± 0.0072 / 0.0663 ± 0.0030,
//! k = 2 0.0384 ± 0.0039 / 0.0372 ± 0.0037, k = 4 0.0195 ± 0.0037 /
//! 0.0216 ± 0.0023; 5·10⁴ k = 1 0.137 ± 0.007 / 0.142 ± 0.010, k = 2
//! 0.080 ± 0.007 / 0.091 ± 0.007, k = 4 0.051 ± 0.005 / 0.042 ± 0.006.
//! Equal within the spread over seeds except 5·10⁴, k = 4 (particula
//! higher by 2.3 standard errors of the difference) and k = 2 (lower by
//! 2.2): the two differ in rounding and visit order only.
//!
//! Knobs: `REF_N` (sizes, default `10000,50000`), `REF_K` (default
//! `1,2,4`), `REF_STEPS`, `REF_TIMED`, `REF_RUN` (which columns, default
//! `rayon,cpu,reference`), `REF_ISA=portable` (the portable lanes on an
//! AVX2 machine); `REF_SEEDS=m` instead prints the max penetration of particula and the
//! reference over m jittered starts (mean ± sd, range); `REF_STRATEGIES=1` instead times particula rayon on the
//! demo and the granular box with each grid strategy.

use particula_core::glam::DVec3;
use particula_core::{measure, scenes, Attribute, Backend, Collider, GridStrategy, Plan, Side};
use particula_cpu::CpuBackend;
use particula_rayon::RayonBackend;
use rayon::prelude::*;
use std::ops::Range;
use std::time::Instant;

/// Lanes per chunk (one AVX2 register of f32).
const L: usize = 8;
/// No entry (a particle in the first or last interior cell row has no
/// entry in the merged row beyond it).
const NONE: u32 = u32::MAX;

/// A raw pointer a pass shares between threads: every element it writes
/// through belongs to exactly one particle of exactly one piece.
#[derive(Clone, Copy)]
struct Shared<T>(*mut T);
unsafe impl<T> Send for Shared<T> {}
unsafe impl<T> Sync for Shared<T> {}
impl<T> Shared<T> {
    fn of(v: &mut [T]) -> Self {
        Shared(v.as_mut_ptr())
    }
    /// # Safety
    /// `i` in bounds, and no other thread touches element `i` in this pass.
    #[inline(always)]
    unsafe fn write(self, i: usize, v: T) {
        unsafe { self.0.add(i).write(v) }
    }
    /// # Safety
    /// As [`Shared::write`].
    #[inline(always)]
    unsafe fn read(self, i: usize) -> T {
        unsafe { self.0.add(i).read() }
    }
}

/// One set of entries: SoA positions (padded by [`L`]).
#[derive(Default)]
struct Entries {
    x: Vec<f32>,
    y: Vec<f32>,
    z: Vec<f32>,
}

/// The reference's state, in cell order.
struct Reference {
    r: f32,
    damp: f32,
    g_h2: [f32; 3],
    /// The box clamp: min + r and max − r per axis.
    lo: [f32; 3],
    hi: [f32; 3],
    portable: bool,
    x: [Vec<f32>; 3],
    d: [Vec<f32>; 3],
    id: Vec<u32>,
    // sort scratch
    key: Vec<u32>,
    xs: [Vec<f32>; 3],
    ds: [Vec<f32>; 3],
    ids: Vec<u32>,
    cstart: Vec<u32>,
    mstart: Vec<u32>,
    /// Per slot: its 3 entry indices ([`NONE`]: none) and its 3 ranges.
    ent: Vec<[u32; 3]>,
    rng: Vec<[(u32, u32); 3]>,
    /// Entry → slot (padding: [`NONE`]).
    eslot: Vec<u32>,
    /// Per entry: 0.5 / max(c, 1) of its particle (the shared divisor's
    /// half, (E14) with w = 1, ω = 1).
    ec: Vec<f32>,
    hslot: Vec<f32>,
    cur: Entries,
    next: Entries,
}

impl Reference {
    fn new(plan: &Plan, portable: bool) -> Result<Self, String> {
        let s = plan.scene();
        let (Attribute::Uniform(r), Attribute::Uniform(w)) =
            (&s.particles.radius, &s.particles.inv_mass)
        else {
            return Err("reference: particles.radius and inv_mass must be uniform".into());
        };
        if *w != 1.0 || !s.solver.averaging || s.solver.omega != 1.0 {
            return Err(format!(
                "reference: needs inv_mass 1, averaging, omega 1 (got {w}, {}, {})",
                s.solver.averaging, s.solver.omega
            ));
        }
        let [Collider::Box {
            min,
            max,
            side: Side::Inside,
        }] = s.colliders.as_slice()
        else {
            return Err("reference: colliders must be one box, inside".into());
        };
        let h = plan.h();
        let g = s.forces.gravity * h * h;
        let n = plan.len();
        let p = &s.particles.positions;
        let r = *r as f32;
        let v = |f: fn(DVec3) -> f64| p.iter().map(|q| f(*q) as f32).collect::<Vec<_>>();
        let lo = [min.x as f32 + r, min.y as f32 + r, min.z as f32 + r];
        let hi = [max.x as f32 - r, max.y as f32 - r, max.z as f32 - r];
        Ok(Reference {
            r,
            damp: s.forces.damping_per_substep(plan.substeps()) as f32,
            g_h2: [g.x as f32, g.y as f32, g.z as f32],
            lo,
            hi,
            portable,
            x: [v(|q| q.x), v(|q| q.y), v(|q| q.z)],
            d: [vec![0.0; n], vec![0.0; n], vec![0.0; n]],
            id: (0..n as u32).collect(),
            key: vec![0; n],
            xs: Default::default(),
            ds: Default::default(),
            ids: vec![0; n],
            cstart: Vec::new(),
            mstart: Vec::new(),
            ent: vec![[NONE; 3]; n],
            rng: vec![[(0, 0); 3]; n],
            eslot: Vec::new(),
            ec: Vec::new(),
            hslot: vec![0.0; n],
            cur: Entries::default(),
            next: Entries::default(),
        })
    }

    fn n(&self) -> usize {
        self.id.len()
    }

    fn step(&mut self, substeps: u32, k: u32) {
        for _ in 0..substeps {
            self.integrate();
            self.sort_and_rows();
            for _ in 0..k {
                self.count();
                self.gather();
                std::mem::swap(&mut self.cur, &mut self.next);
            }
        }
    }

    /// (E4): d ← δ_h·d + g·h², x ← x + d, in parallel pieces.
    fn integrate(&mut self) {
        let (damp, g) = (self.damp, self.g_h2);
        for (a, &ga) in g.iter().enumerate() {
            let piece = pieces(self.n());
            self.x[a]
                .par_chunks_mut(piece)
                .zip(self.d[a].par_chunks_mut(piece))
                .for_each(|(x, d)| {
                    for (x, d) in x.iter_mut().zip(d) {
                        *d = *d * damp + ga;
                        *x += *d;
                    }
                });
        }
    }

    /// Counting sort by cell (edge 2r over the particles' bounding box, a
    /// padding layer round it), the merged-row offsets, every particle's
    /// entries and ranges.
    fn sort_and_rows(&mut self) {
        let n = self.n();
        let cell = 2.0 * self.r;
        let bb = |v: &[f32]| {
            v.iter()
                .fold((f32::MAX, f32::MIN), |(a, b), &x| (a.min(x), b.max(x)))
        };
        let (bx, by, bz) = (bb(&self.x[0]), bb(&self.x[1]), bb(&self.x[2]));
        let org = [bx.0, by.0, bz.0];
        let inv = 1.0 / cell;
        // The same rounding as `cell_of` below, so the largest coordinate
        // lands in the last interior cell.
        let dim = |b: (f32, f32)| ((b.1 - b.0) * inv) as usize + 3;
        let (nx, ny, nz) = (dim(bx), dim(by), dim(bz));
        let cells = nx * ny * nz;
        let (sx, sxy) = (nx, nx * ny);
        let cell_of = |x: f32, y: f32, z: f32| {
            let c = |v: f32, o: f32| ((v - o) * inv) as usize + 1;
            c(x, org[0]) + sx * c(y, org[1]) + sxy * c(z, org[2])
        };
        self.cstart.clear();
        self.cstart.resize(cells + 2, 0);
        for i in 0..n {
            let c = cell_of(self.x[0][i], self.x[1][i], self.x[2][i]);
            self.key[i] = c as u32;
            self.cstart[c + 2] += 1;
        }
        for c in 1..cells + 2 {
            self.cstart[c] += self.cstart[c - 1];
        }
        // cstart[c + 1] is the write cursor of cell c; after the scatter,
        // cstart[c] is its start and cstart[c + 1] its end.
        for a in 0..3 {
            self.xs[a].resize(n, 0.0);
            self.ds[a].resize(n, 0.0);
        }
        for i in 0..n {
            let c = self.key[i] as usize;
            let t = self.cstart[c + 1] as usize;
            self.cstart[c + 1] += 1;
            for a in 0..3 {
                self.xs[a][t] = self.x[a][i];
                self.ds[a][t] = self.d[a][i];
            }
            self.ids[t] = self.id[i];
        }
        std::mem::swap(&mut self.x, &mut self.xs);
        std::mem::swap(&mut self.d, &mut self.ds);
        std::mem::swap(&mut self.id, &mut self.ids);
        let cs = &self.cstart;
        let count = |c: usize| (cs[c + 1] - cs[c]) as usize;
        // Block (x, y, z) of merged row (y, z): cells (x, y − 1), (x, y),
        // (x, y + 1); only interior (y, z) rows are read.
        self.mstart.clear();
        self.mstart.resize(cells + 1, 0);
        let mut m = 0usize;
        for z in 0..nz {
            for y in 0..ny {
                for x in 0..nx {
                    let c = x + sx * y + sxy * z;
                    self.mstart[c] = m as u32;
                    let interior = (1..ny - 1).contains(&y) && (1..nz - 1).contains(&z);
                    if interior {
                        m += count(c - sx) + count(c) + count(c + sx);
                    }
                }
            }
        }
        self.mstart[cells] = m as u32;
        let len = m + L;
        for e in [&mut self.cur, &mut self.next] {
            for v in [&mut e.x, &mut e.y, &mut e.z] {
                v.clear();
                v.resize(len, 0.0);
            }
        }
        self.eslot.clear();
        self.eslot.resize(len, NONE);
        self.ec.clear();
        self.ec.resize(len, 0.0);
        let ms = &self.mstart;
        for c in 0..cells {
            let (c0, c1) = (cs[c] as usize, cs[c + 1] as usize);
            if c0 == c1 {
                continue;
            }
            let y = (c / sx) % ny;
            // The three blocks holding cell c, and c's offset in each.
            let block = [
                (y > 1).then(|| ms[c - sx] as usize + count(c - 2 * sx) + count(c - sx)),
                Some(ms[c] as usize + count(c - sx)),
                (y + 2 < ny).then(|| ms[c + sx] as usize),
            ];
            for (k, i) in (c0..c1).enumerate() {
                let mut ent = [NONE; 3];
                for (e, b) in ent.iter_mut().zip(block) {
                    if let Some(b) = b {
                        let e0 = b + k;
                        *e = e0 as u32;
                        self.cur.x[e0] = self.x[0][i];
                        self.cur.y[e0] = self.x[1][i];
                        self.cur.z[e0] = self.x[2][i];
                        self.eslot[e0] = i as u32;
                    }
                }
                self.ent[i] = ent;
                let r = |dz: isize| {
                    let c = (c as isize + dz * sxy as isize) as usize;
                    (ms[c - 1], ms[c + 2])
                };
                self.rng[i] = [r(-1), r(0), r(1)];
            }
        }
    }

    /// c_i per slot (E14), written as 0.5 / max(c_i, 1) into the slot's
    /// entries.
    fn count(&mut self) {
        let n = self.n();
        let (ec, hs) = (Shared::of(&mut self.ec), Shared::of(&mut self.hslot));
        let this = &*self;
        let run = |r: Range<usize>| {
            #[cfg(target_arch = "x86_64")]
            if !this.portable && is_x86_feature_detected!("avx2") {
                // SAFETY: the CPU has AVX2 (checked above); `count_body`'s
                // writes are the own slots' entries.
                return unsafe { count_avx2(this, r, ec, hs) };
            }
            count_body(this, r, ec, hs)
        };
        (0..threads())
            .into_par_iter()
            .for_each(|t| run(piece(n, t)));
    }

    /// The Jacobi gather (E13)/(E15) with the box clamp (§6.3) fused:
    /// reads `cur`, writes the own slots and their `next` entries.
    fn gather(&mut self) {
        let n = self.n();
        let out = Out {
            x: [0, 1, 2].map(|a| Shared::of(&mut self.x[a])),
            d: [0, 1, 2].map(|a| Shared::of(&mut self.d[a])),
            e: [
                Shared::of(&mut self.next.x),
                Shared::of(&mut self.next.y),
                Shared::of(&mut self.next.z),
            ],
        };
        let this = &*self;
        let run = |r: Range<usize>| {
            #[cfg(target_arch = "x86_64")]
            if !this.portable && is_x86_feature_detected!("avx2") {
                // SAFETY: AVX2 checked; writes are the own slots and entries.
                return unsafe { gather_avx2(this, r, out) };
            }
            gather_body(this, r, out, Newton3)
        };
        (0..threads())
            .into_par_iter()
            .for_each(|t| run(piece(n, t)));
    }

    /// The state in user order (for [`measure`]).
    fn read(&self) -> (Vec<DVec3>, Vec<DVec3>) {
        let n = self.n();
        let (mut x, mut d) = (vec![DVec3::ZERO; n], vec![DVec3::ZERO; n]);
        for i in 0..n {
            let u = self.id[i] as usize;
            let v = |a: &[Vec<f32>; 3]| DVec3::new(a[0][i] as f64, a[1][i] as f64, a[2][i] as f64);
            x[u] = v(&self.x);
            d[u] = v(&self.d);
        }
        (x, d)
    }
}

fn threads() -> usize {
    rayon::current_num_threads()
}

/// Slots per piece: one piece per thread.
fn pieces(n: usize) -> usize {
    n.div_ceil(threads()).max(1)
}

fn piece(n: usize, t: usize) -> Range<usize> {
    let p = pieces(n);
    (t * p).min(n)..((t + 1) * p).min(n)
}

#[derive(Clone, Copy)]
struct Out {
    x: [Shared<f32>; 3],
    d: [Shared<f32>; 3],
    e: [Shared<f32>; 3],
}

/// 8 lanes from entry `s` (entries are padded by [`L`]).
#[inline(always)]
fn at(v: &[f32], s: usize) -> &[f32; L] {
    v[s..s + L].try_into().expect("padded entries")
}

#[inline(always)]
fn at_u(v: &[u32], s: usize) -> &[u32; L] {
    v[s..s + L].try_into().expect("padded entries")
}

#[inline(always)]
fn count_body(p: &Reference, range: Range<usize>, ec: Shared<f32>, hs: Shared<f32>) {
    let (ex, ey, ez, es) = (&p.cur.x[..], &p.cur.y[..], &p.cur.z[..], &p.eslot[..]);
    let d2 = 4.0 * p.r * p.r;
    for i in range {
        let (xi, yi, zi, me) = (p.x[0][i], p.x[1][i], p.x[2][i], i as u32);
        let mut c = [0u32; L];
        for &(s0, s1) in &p.rng[i] {
            let (mut s, s1) = (s0 as usize, s1 as usize);
            while s < s1 {
                let end = (s1 - s) as u32;
                let (xj, yj, zj, sl) = (at(ex, s), at(ey, s), at(ez, s), at_u(es, s));
                for l in 0..L {
                    let (dx, dy, dz) = (xj[l] - xi, yj[l] - yi, zj[l] - zi);
                    let l2 = dx * dx + dy * dy + dz * dz;
                    c[l] += ((l as u32) < end) as u32 & (sl[l] != me) as u32 & (l2 < d2) as u32;
                }
                s += L;
            }
        }
        let h = 0.5 / (c.iter().sum::<u32>().max(1) as f32);
        // SAFETY: slot i and its entries belong to this piece only.
        unsafe { write_own(p, i, hs, ec, h) };
    }
}

/// An inverse square root of 8 lanes to f32 rounding.
trait Rsqrt: Copy {
    fn rsqrt(self, v: [f32; L]) -> [f32; L];
}

/// The bit-level estimate (relative error ≤ 3.5 %) and three Newton steps
/// (e → 1.5e²: 1.8·10⁻³, 4.7·10⁻⁶, 3·10⁻¹¹, below f32's 6·10⁻⁸).
#[derive(Clone, Copy)]
struct Newton3;

impl Rsqrt for Newton3 {
    #[inline(always)]
    fn rsqrt(self, v: [f32; L]) -> [f32; L] {
        let mut y = v.map(|a| f32::from_bits(0x5f37_59df - (a.to_bits() >> 1)));
        for _ in 0..3 {
            for l in 0..L {
                y[l] *= 1.5 - 0.5 * v[l] * y[l] * y[l];
            }
        }
        y
    }
}

#[inline(always)]
fn gather_body<Q: Rsqrt>(p: &Reference, range: Range<usize>, out: Out, q: Q) {
    let (ex, ey, ez, es, ec) = (
        &p.cur.x[..],
        &p.cur.y[..],
        &p.cur.z[..],
        &p.eslot[..],
        &p.ec[..],
    );
    let (d2, two_r) = (4.0 * p.r * p.r, 2.0 * p.r);
    // Closer than this: coincident, skipped (the reference's simplification).
    const TINY: f32 = 1e-30;
    for i in range {
        // SAFETY: slot i belongs to this piece only (read, then written below).
        let [xi, yi, zi] = out.x.map(|v| unsafe { v.read(i) });
        let (me, hi) = (i as u32, p.hslot[i]);
        let (mut sx, mut sy, mut sz) = ([0f32; L], [0f32; L], [0f32; L]);
        for &(s0, s1) in &p.rng[i] {
            let (mut s, s1) = (s0 as usize, s1 as usize);
            while s < s1 {
                let end = (s1 - s) as u32;
                let (xj, yj, zj, sl, hj) =
                    (at(ex, s), at(ey, s), at(ez, s), at_u(es, s), at(ec, s));
                let (mut dx, mut dy, mut dz, mut l2) = ([0f32; L], [0f32; L], [0f32; L], [0f32; L]);
                for l in 0..L {
                    (dx[l], dy[l], dz[l]) = (xj[l] - xi, yj[l] - yi, zj[l] - zi);
                    l2[l] = dx[l] * dx[l] + dy[l] * dy[l] + dz[l] * dz[l];
                }
                let inv = q.rsqrt(l2);
                for l in 0..L {
                    let touch = ((l as u32) < end) & (sl[l] != me) & (l2[l] < d2) & (l2[l] > TINY);
                    // (E10) with (E14): (L − 2r)/L · ½/max(c_i, c_j).
                    let f = (1.0 - two_r * inv[l]) * hi.min(hj[l]);
                    let f = if touch { f } else { 0.0 };
                    sx[l] += dx[l] * f;
                    sy[l] += dy[l] * f;
                    sz[l] += dz[l] * f;
                }
                s += L;
            }
        }
        let red = |v: [f32; L]| ((v[0] + v[1]) + (v[2] + v[3])) + ((v[4] + v[5]) + (v[6] + v[7]));
        let c = [red(sx), red(sy), red(sz)];
        // SAFETY: slot i and its entries are this piece's.
        unsafe { finish(p, i, [xi, yi, zi], c, out) };
    }
}

/// (E12) for slot `i` (old position `xi`, contact correction `c`), then
/// the box clamp (§6.3), its correction into d too; writes the slot and
/// its `next` entries.
///
/// # Safety
/// Slot `i` and its entries belong to the calling piece only.
#[inline(always)]
unsafe fn finish(p: &Reference, i: usize, xi: [f32; 3], c: [f32; 3], out: Out) {
    for a in 0..3 {
        let x1 = xi[a] + c[a];
        let x2 = x1.clamp(p.lo[a], p.hi[a]);
        unsafe {
            let d1 = out.d[a].read(i) + c[a];
            out.d[a].write(i, d1 + (x2 - x1));
            write_own(p, i, out.x[a], out.e[a], x2);
        }
    }
}

/// The own slots' entries and slot value of a per-particle result.
///
/// # Safety
/// Slot `i` and its entries belong to the calling piece only.
#[inline(always)]
unsafe fn write_own(p: &Reference, i: usize, slot: Shared<f32>, entries: Shared<f32>, v: f32) {
    unsafe {
        slot.write(i, v);
        for &e in &p.ent[i] {
            if e != NONE {
                entries.write(e as usize, v);
            }
        }
    }
}

/// [`count_body`] in AVX2 intrinsics: the tail, self and overlap masks as
/// integer lanes, counted by subtracting the all-ones masks.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn count_avx2(p: &Reference, range: Range<usize>, ec: Shared<f32>, hs: Shared<f32>) {
    use std::arch::x86_64::*;
    let (ex, ey, ez, es) = (&p.cur.x[..], &p.cur.y[..], &p.cur.z[..], &p.eslot[..]);
    let iota = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
    let d2 = _mm256_set1_ps(4.0 * p.r * p.r);
    for i in range {
        let (xi, yi, zi) = (
            _mm256_set1_ps(p.x[0][i]),
            _mm256_set1_ps(p.x[1][i]),
            _mm256_set1_ps(p.x[2][i]),
        );
        let me = _mm256_set1_epi32(i as i32);
        let mut c = _mm256_setzero_si256();
        for &(s0, s1) in &p.rng[i] {
            let (mut s, s1) = (s0 as usize, s1 as usize);
            while s < s1 {
                // SAFETY: s < s1 <= entries − L (padded), so 8 lanes fit.
                unsafe {
                    let inside = _mm256_cmpgt_epi32(_mm256_set1_epi32((s1 - s) as i32), iota);
                    let sl = _mm256_loadu_si256(es.as_ptr().add(s) as *const __m256i);
                    let cand = _mm256_andnot_si256(_mm256_cmpeq_epi32(sl, me), inside);
                    let dx = _mm256_sub_ps(_mm256_loadu_ps(ex.as_ptr().add(s)), xi);
                    let dy = _mm256_sub_ps(_mm256_loadu_ps(ey.as_ptr().add(s)), yi);
                    let dz = _mm256_sub_ps(_mm256_loadu_ps(ez.as_ptr().add(s)), zi);
                    let l2 = _mm256_add_ps(
                        _mm256_add_ps(_mm256_mul_ps(dx, dx), _mm256_mul_ps(dy, dy)),
                        _mm256_mul_ps(dz, dz),
                    );
                    let hit = _mm256_and_si256(
                        cand,
                        _mm256_castps_si256(_mm256_cmp_ps::<_CMP_LT_OQ>(l2, d2)),
                    );
                    c = _mm256_sub_epi32(c, hit);
                }
                s += L;
            }
        }
        let mut v = [0i32; L];
        // SAFETY: 8 i32.
        unsafe { _mm256_storeu_si256(v.as_mut_ptr() as *mut __m256i, c) };
        let h = 0.5 / (v.iter().sum::<i32>().max(1) as f32);
        // SAFETY: slot i and its entries are this piece's.
        unsafe { write_own(p, i, hs, ec, h) };
    }
}

/// [`gather_body`] in AVX2 intrinsics, 1/L from `rsqrtps` (relative
/// error ≤ 1.5·2⁻¹²) and one Newton step (→ 3.4·10⁻⁸, f32 rounding).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn gather_avx2(p: &Reference, range: Range<usize>, out: Out) {
    use std::arch::x86_64::*;
    let (ex, ey, ez, es, ec) = (
        &p.cur.x[..],
        &p.cur.y[..],
        &p.cur.z[..],
        &p.eslot[..],
        &p.ec[..],
    );
    let iota = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
    let d2 = _mm256_set1_ps(4.0 * p.r * p.r);
    let two_r = _mm256_set1_ps(2.0 * p.r);
    let tiny = _mm256_set1_ps(1e-30);
    let (one, half, three_halves) = (
        _mm256_set1_ps(1.0),
        _mm256_set1_ps(0.5),
        _mm256_set1_ps(1.5),
    );
    for i in range {
        // SAFETY: slot i belongs to this piece only (read, then written).
        let xs = out.x.map(|v| unsafe { v.read(i) });
        let (xi, yi, zi) = (
            _mm256_set1_ps(xs[0]),
            _mm256_set1_ps(xs[1]),
            _mm256_set1_ps(xs[2]),
        );
        let me = _mm256_set1_epi32(i as i32);
        let hi = _mm256_set1_ps(p.hslot[i]);
        let (mut sx, mut sy, mut sz) = (
            _mm256_setzero_ps(),
            _mm256_setzero_ps(),
            _mm256_setzero_ps(),
        );
        for &(s0, s1) in &p.rng[i] {
            let (mut s, s1) = (s0 as usize, s1 as usize);
            while s < s1 {
                // SAFETY: s < s1 <= entries − L (padded), so 8 lanes fit.
                unsafe {
                    let inside = _mm256_cmpgt_epi32(_mm256_set1_epi32((s1 - s) as i32), iota);
                    let sl = _mm256_loadu_si256(es.as_ptr().add(s) as *const __m256i);
                    let cand = _mm256_castsi256_ps(_mm256_andnot_si256(
                        _mm256_cmpeq_epi32(sl, me),
                        inside,
                    ));
                    let dx = _mm256_sub_ps(_mm256_loadu_ps(ex.as_ptr().add(s)), xi);
                    let dy = _mm256_sub_ps(_mm256_loadu_ps(ey.as_ptr().add(s)), yi);
                    let dz = _mm256_sub_ps(_mm256_loadu_ps(ez.as_ptr().add(s)), zi);
                    let l2 = _mm256_add_ps(
                        _mm256_add_ps(_mm256_mul_ps(dx, dx), _mm256_mul_ps(dy, dy)),
                        _mm256_mul_ps(dz, dz),
                    );
                    let touch = _mm256_and_ps(
                        cand,
                        _mm256_and_ps(
                            _mm256_cmp_ps::<_CMP_LT_OQ>(l2, d2),
                            _mm256_cmp_ps::<_CMP_GT_OQ>(l2, tiny),
                        ),
                    );
                    if _mm256_movemask_ps(touch) == 0 {
                        s += L;
                        continue;
                    }
                    let y = _mm256_rsqrt_ps(l2);
                    let yy = _mm256_mul_ps(_mm256_mul_ps(half, l2), _mm256_mul_ps(y, y));
                    let y = _mm256_mul_ps(y, _mm256_sub_ps(three_halves, yy));
                    // (E10) with (E14): (1 − 2r/L) · ½/max(c_i, c_j).
                    let h = _mm256_min_ps(hi, _mm256_loadu_ps(ec.as_ptr().add(s)));
                    let f = _mm256_mul_ps(_mm256_sub_ps(one, _mm256_mul_ps(two_r, y)), h);
                    let f = _mm256_and_ps(f, touch);
                    sx = _mm256_add_ps(sx, _mm256_mul_ps(dx, f));
                    sy = _mm256_add_ps(sy, _mm256_mul_ps(dy, f));
                    sz = _mm256_add_ps(sz, _mm256_mul_ps(dz, f));
                }
                s += L;
            }
        }
        let lanes = |v: __m256| {
            let mut a = [0f32; L];
            // SAFETY: 8 f32.
            unsafe { _mm256_storeu_ps(a.as_mut_ptr(), v) };
            a
        };
        let red = |v: [f32; L]| ((v[0] + v[1]) + (v[2] + v[3])) + ((v[4] + v[5]) + (v[6] + v[7]));
        let c = [red(lanes(sx)), red(lanes(sy)), red(lanes(sz))];
        // SAFETY: slot i and its entries are this piece's.
        unsafe { finish(p, i, xs, c, out) };
    }
}

/// Penetration (of r) and mean speed |d|/h of an end state.
fn outcome(plan: &Plan, x: &[DVec3], d: &[DVec3]) -> (f64, f64) {
    let m = measure(plan, x, d).expect("buffers of the plan's length");
    let speed = d.iter().map(|v| v.length()).sum::<f64>() / d.len() as f64 / plan.h();
    (m.penetration_max, speed)
}

struct Col {
    ms: f64,
    pen: f64,
    speed: f64,
}

fn particula<B: Backend>(plan: &Plan, steps: u32, timed: u32) -> Col {
    let mut b = B::new(plan).expect("backend");
    b.step(steps - timed).expect("step");
    let t = Instant::now();
    b.step(timed).expect("step");
    let ms = t.elapsed().as_secs_f64() * 1e3 / timed as f64;
    let n = plan.len();
    let (mut x, mut d) = (vec![DVec3::ZERO; n], vec![DVec3::ZERO; n]);
    b.read_positions(&mut x).expect("read");
    b.read_displacements(&mut d).expect("read");
    let (pen, speed) = outcome(plan, &x, &d);
    Col { ms, pen, speed }
}

fn reference(plan: &Plan, steps: u32, timed: u32, portable: bool) -> Col {
    let mut r = match Reference::new(plan, portable) {
        Ok(r) => r,
        Err(e) => panic!("{e}"),
    };
    let (s, k) = (plan.substeps(), plan.iterations());
    for _ in 0..steps - timed {
        r.step(s, k);
    }
    let t = Instant::now();
    for _ in 0..timed {
        r.step(s, k);
    }
    let ms = t.elapsed().as_secs_f64() * 1e3 / timed as f64;
    let (x, d) = r.read();
    let (pen, speed) = outcome(plan, &x, &d);
    Col { ms, pen, speed }
}

fn list<T: std::str::FromStr>(name: &str, default: &str) -> Vec<T> {
    std::env::var(name)
        .unwrap_or_else(|_| default.into())
        .split(',')
        .filter_map(|v| v.trim().replace('_', "").parse().ok())
        .collect()
}

/// `REF_STRATEGIES=1`: particula rayon on the demo and the granular box
/// (10⁴, the scene's k = 2) with each grid strategy, ms/step after
/// `REF_STEPS − REF_TIMED` warm-up steps, against SortedCells (what `Auto`
/// resolves to on the CPU backends, `particula_core::advice::auto_grid`).
fn strategies(steps: u32, timed: u32) {
    println!(
        "particula rayon, {} threads, ms/step over the last {timed} of {steps} steps\n",
        threads()
    );
    println!(
        "| scene | SortedCells | LinkedCells | MultiCell | Linked / Sorted | Multi / Sorted |"
    );
    println!("|---|---:|---:|---:|---:|---:|");
    type Make = fn() -> particula_core::Scene;
    let scenes: [(&str, Make); 2] = [
        ("demo", scenes::demo),
        ("granular box 10⁴", || {
            scenes::granular_box(10_000, GridStrategy::SortedCells)
        }),
    ];
    for (name, make) in scenes {
        let ms: Vec<f64> = [
            GridStrategy::SortedCells,
            GridStrategy::LinkedCells,
            GridStrategy::MultiCell,
        ]
        .into_iter()
        .map(|g| {
            let mut s = make();
            s.collisions.strategy = g;
            particula::<RayonBackend>(&s.validate().expect("standard scene"), steps, timed).ms
        })
        .collect();
        println!(
            "| {name} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} |",
            ms[0],
            ms[1],
            ms[2],
            ms[1] / ms[0],
            ms[2] / ms[0]
        );
    }
    println!("\nparticula cpu, the contact stage alone (its stage timer)\n");
    println!("| scene | order | µs/pass | ns/particle-pass | ns/pair test |");
    println!("|---|---|---:|---:|---:|");
    let box_plan = || {
        scenes::granular_box(10_000, GridStrategy::SortedCells)
            .validate()
            .expect("standard scene")
    };
    let mut jacobi_demo = scenes::demo();
    jacobi_demo.solver.order = particula_core::Order::Jacobi;
    for (name, order, plan) in [
        (
            "demo",
            "auto (Gauss–Seidel)",
            scenes::demo().validate().expect("demo"),
        ),
        (
            "demo",
            "Jacobi (lanes)",
            jacobi_demo.validate().expect("demo"),
        ),
        ("granular box 10⁴", "Jacobi (lanes)", box_plan()),
    ] {
        let [us, pp, pt] = contact_cost::<CpuBackend>(&plan, steps, timed);
        println!("| {name} | {order} | {us:.1} | {pp:.1} | {pt:.2} |");
    }
}

/// The contact stage's cost in the timed steps of `B` on `plan`: µs per
/// pass, ns per particle-pass and ns per pair test (each unordered
/// candidate pair counted once, on every backend), from the backend's own
/// stage timers.
fn contact_cost<B: Backend>(plan: &Plan, steps: u32, timed: u32) -> [f64; 3] {
    let mut b = B::new(plan).expect("backend");
    b.step(steps - timed).expect("step");
    b.step(timed).expect("step");
    let st = b.read_stats().expect("stats");
    let c = particula_core::Stage::Contacts.index();
    let ns = st.stage_time[c].as_secs_f64() * 1e9;
    let passes = st.stage_runs[c].max(1) as f64;
    [
        ns / passes / 1e3,
        ns / passes / plan.len() as f64,
        ns / st.pair_tests.max(1) as f64,
    ]
}

/// `REF_SEEDS=m`: the accuracy of particula (cpu; rayon has its bits) and
/// the reference as a distribution over m starts — the granular box with
/// each initial position moved by a seeded jitter of at most 0.005 m per
/// axis (the lattice's gaps are 0.02 m, so no pair starts in contact) —
/// max penetration (of r) of the end state: mean, standard deviation and
/// range over the seeds, per N and k. At k = 1 the pile sits on plain
/// Jacobi's stability edge (docs/MODEL.md §4.3) and one run says little.
fn seeds(sizes: &[u32], ks: &[u32], steps: u32, m: u64, portable: bool) {
    println!(
        "granular box, SortedCells, 60 Hz, 4 substeps, Jacobi + averaging, f32, damping 0.999 per substep; \
         {steps} steps; {m} jittered starts (seeds 1..={m}); max penetration of r at the end\n"
    );
    println!("| N | k | particula mean ± sd | [min, max] | reference mean ± sd | [min, max] | particula − reference (mean) |");
    println!("|---:|---:|---:|---|---:|---|---:|");
    let stats = |v: &[f64]| {
        let n = v.len() as f64;
        let mean = v.iter().sum::<f64>() / n;
        let sd = (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0).max(1.0)).sqrt();
        let (lo, hi) = v
            .iter()
            .fold((f64::MAX, f64::MIN), |(a, b), &x| (a.min(x), b.max(x)));
        (mean, sd, lo, hi)
    };
    for &n in sizes {
        for &k in ks {
            let (mut ours, mut theirs) = (Vec::new(), Vec::new());
            for seed in 1..=m {
                let mut s = scenes::granular_box(n, GridStrategy::SortedCells);
                s.solver.iterations = Some(k);
                s.forces.damping = 0.999f64.powi(s.solver.substeps.unwrap_or(1) as i32);
                let mut rng = particula_core::rng::SplitMix64::new(seed);
                for p in &mut s.particles.positions {
                    *p += DVec3::new(
                        rng.range(-0.005, 0.005),
                        rng.range(-0.005, 0.005),
                        rng.range(-0.005, 0.005),
                    );
                }
                let plan = s.validate().expect("jittered standard scene");
                ours.push(particula::<CpuBackend>(&plan, steps, 1).pen);
                theirs.push(reference(&plan, steps, 1, portable).pen);
            }
            let (a, b) = (stats(&ours), stats(&theirs));
            println!(
                "| {n} | {k} | {:.4} ± {:.4} | [{:.4}, {:.4}] | {:.4} ± {:.4} | [{:.4}, {:.4}] | {:+.4} |",
                a.0, a.1, a.2, a.3, b.0, b.1, b.2, b.3, a.0 - b.0
            );
        }
    }
}

fn main() {
    let sizes: Vec<u32> = list("REF_N", "10000,50000");
    let ks: Vec<u32> = list("REF_K", "1,2,4");
    let steps = list::<u32>("REF_STEPS", "300")[0];
    let timed = list::<u32>("REF_TIMED", "100")[0].min(steps - 1).max(1);
    let cols: Vec<String> = list("REF_RUN", "rayon,cpu,reference");
    let portable = std::env::var("REF_ISA").is_ok_and(|v| v == "portable");
    let has = |c: &str| cols.iter().any(|x| x == c);
    if std::env::var("REF_STRATEGIES").is_ok_and(|v| v == "1") {
        strategies(steps, timed);
        return;
    }
    if let Some(&m) = list::<u64>("REF_SEEDS", "").first() {
        seeds(&sizes, &ks, steps, m, portable);
        return;
    }
    println!(
        "granular box, SortedCells, 60 Hz, 4 substeps, Jacobi + averaging, f32, damping 0.999 per substep; \
         {threads} rayon threads; ms/step over the last {timed} of {steps} steps; reference lanes: {isa}\n",
        threads = threads(),
        isa = if portable || !cfg!(target_arch = "x86_64") {
            "portable"
        } else {
            "AVX2 where present"
        }
    );
    println!(
        "| N | k | particula rayon | particula cpu | reference | rayon / ref | cpu / ref | \
         max penetration of r (rayon / cpu / ref) | mean speed m/s (rayon / cpu / ref) |"
    );
    println!("|---:|---:|---:|---:|---:|---:|---:|---|---|");
    for &n in &sizes {
        for &k in &ks {
            let mut s = scenes::granular_box(n, GridStrategy::SortedCells);
            s.solver.iterations = Some(k);
            s.forces.damping = 0.999f64.powi(s.solver.substeps.unwrap_or(1) as i32);
            let plan = s.validate().expect("standard scene");
            let ray = has("rayon").then(|| particula::<RayonBackend>(&plan, steps, timed));
            let cpu = has("cpu").then(|| particula::<CpuBackend>(&plan, steps, timed));
            let re = has("reference").then(|| reference(&plan, steps, timed, portable));
            let f = |c: &Option<Col>, g: fn(&Col) -> f64, p: usize| {
                c.as_ref()
                    .map_or("—".to_string(), |c| format!("{:.p$}", g(c)))
            };
            let ratio = |a: &Option<Col>| match (a, &re) {
                (Some(a), Some(r)) => format!("{:.2}", a.ms / r.ms),
                _ => "—".into(),
            };
            println!(
                "| {n} | {k} | {} | {} | {} | {} | {} | {} / {} / {} | {} / {} / {} |",
                f(&ray, |c| c.ms, 2),
                f(&cpu, |c| c.ms, 2),
                f(&re, |c| c.ms, 2),
                ratio(&ray),
                ratio(&cpu),
                f(&ray, |c| c.pen, 4),
                f(&cpu, |c| c.pen, 4),
                f(&re, |c| c.pen, 4),
                f(&ray, |c| c.speed, 3),
                f(&cpu, |c| c.speed, 3),
                f(&re, |c| c.speed, 3),
            );
        }
    }
}
