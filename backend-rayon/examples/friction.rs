//! Friction's measured effect on granular scenes (docs/MODEL.md §3.2):
//! the granular box's residual mean speed with and without friction, and a
//! rough angle of repose of a pile poured from a column, as tables.
//!
//! `cargo run -p particula-rayon --release --example friction [N_BOX] [N_PILE]`
//!
//! `… --example friction -- --cost [N_BOX] [ROUNDS]` prints instead what
//! friction costs on the granular box: μ = 0 and μ = 0.3 with the lane pass
//! (docs/MODEL.md §5.4, the default) and with the candidate list's gather
//! (§5.3, `PARTICULA_KERNEL=list`), alternated round by round in one
//! process, best ms/step of ROUNDS (default 5) runs of 300 steps each.
//!
//! The angle: grains of radius r released from a narrow lattice column
//! over a plane floor settle into a pile; the surface height h(ρ) is the
//! highest grain centre in each ring of width 2r around the pile's axis,
//! and the angle is atan of minus the least-squares slope of h(ρ) over the
//! rings between 20 % and 80 % of the pile's reach (the outermost ring
//! holding a grain). Particles in this model do not rotate, so they
//! cannot roll: the piles stand like those of spheres with strong rolling
//! resistance, not like free-rolling frictional spheres.

mod common;

use common::run;
use particula_core::glam::DVec3;
use particula_core::{scenes, Collider, GridStrategy, Material, Order, Scene, SceneBuilder};

fn pile(n: u32, r: f64) -> Scene {
    let side = 6u32;
    let layers = n.div_ceil(side * side);
    let mut b = SceneBuilder::new();
    let s = 2.05 * r;
    let mut k = 0;
    'fill: for j in 0..layers {
        for i in 0..side {
            for l in 0..side {
                if k == n {
                    break 'fill;
                }
                // A small stagger so the column does not stand as a crystal.
                let jit = 0.02 * r * (((k * 7919) % 13) as f64 / 13.0 - 0.5);
                let p = DVec3::new(
                    (i as f64 - 2.5) * s + jit,
                    r + 0.5 + j as f64 * s,
                    (l as f64 - 2.5) * s - jit,
                );
                b.particle(p, r, 1.0);
                k += 1;
            }
        }
    }
    b.collider(Collider::Plane {
        point: DVec3::ZERO,
        normal: DVec3::Y,
    });
    b.collisions(GridStrategy::SortedCells);
    b.solver().order = Order::Jacobi;
    b.solver().substeps = Some(4);
    b.solver().iterations = Some(4);
    b.build()
}

/// (angle in degrees, pile height, reach).
fn repose(x: &[DVec3], r: f64) -> (f64, f64, f64) {
    let c = x.iter().fold(DVec3::ZERO, |a, p| a + *p) / x.len() as f64;
    let rho = |p: &DVec3| ((p.x - c.x).powi(2) + (p.z - c.z).powi(2)).sqrt();
    let w = 2.0 * r;
    let reach = x.iter().map(rho).fold(0.0, f64::max);
    let bins = (reach / w).ceil() as usize + 1;
    let mut top = vec![f64::NEG_INFINITY; bins];
    for p in x {
        let k = (rho(p) / w) as usize;
        top[k] = top[k].max(p.y);
    }
    let pts: Vec<(f64, f64)> = (0..bins)
        .map(|k| ((k as f64 + 0.5) * w, top[k]))
        .filter(|(q, h)| h.is_finite() && *q >= 0.2 * reach && *q <= 0.8 * reach)
        .collect();
    let m = pts.len() as f64;
    let (sx, sy) = pts.iter().fold((0.0, 0.0), |a, p| (a.0 + p.0, a.1 + p.1));
    let (mx, my) = (sx / m, sy / m);
    let (num, den) = pts.iter().fold((0.0, 0.0), |a, p| {
        (a.0 + (p.0 - mx) * (p.1 - my), a.1 + (p.0 - mx).powi(2))
    });
    let slope = if den > 0.0 { num / den } else { 0.0 };
    let height = x.iter().map(|p| p.y).fold(0.0, f64::max) - r;
    ((-slope).atan().to_degrees(), height, reach)
}

/// Friction's cost, lanes against the list, side by side (the module doc).
fn cost(n: u32, rounds: u32) {
    let threads = rayon::current_num_threads();
    println!("granular box ({n} grains r = 0.5, 4 substeps × 2 iterations, Jacobi with averaging, f32), rayon {threads} threads, best of {rounds} × 300 steps");
    println!("| kernel | μ = 0 (ms/step) | μ = 0.3 (ms/step) | friction's cost |");
    println!("|---|---:|---:|---:|");
    let cases = [("list", 0.0), ("list", 0.3), ("lanes", 0.0), ("lanes", 0.3)];
    let mut best = [f64::INFINITY; 4];
    for _ in 0..rounds {
        for (k, &(kernel, mu)) in cases.iter().enumerate() {
            // Read by the backend's contact buffers when it is created.
            std::env::set_var("PARTICULA_KERNEL", kernel);
            let mut s = scenes::granular_box(n, GridStrategy::SortedCells);
            s.material = Material::default().with_friction(mu);
            best[k] = best[k].min(run(&s, 300).3);
        }
    }
    std::env::remove_var("PARTICULA_KERNEL");
    for (row, name) in [(0, "list (§5.3)"), (2, "lanes (§5.4)")] {
        let (a, b) = (best[row], best[row + 1]);
        println!("| {name} | {a:.3} | {b:.3} | ×{:.3} |", b / a);
    }
}

fn main() {
    if std::env::args().any(|a| a == "--cost") {
        let v: Vec<u32> = std::env::args().filter_map(|a| a.parse().ok()).collect();
        return cost(
            v.first().copied().unwrap_or(2000),
            v.get(1).copied().unwrap_or(5),
        );
    }
    let args: Vec<u32> = std::env::args()
        .skip(1)
        .filter_map(|a| a.parse().ok())
        .collect();
    let n_box = args.first().copied().unwrap_or(2000);
    let n_pile = args.get(1).copied().unwrap_or(2000);
    let threads = rayon::current_num_threads();
    println!("machine: {threads} rayon threads; backend rayon, f32, Jacobi with averaging");
    println!();
    println!("granular box ({n_box} grains r = 0.5, 4 substeps × 2 iterations, 60 Hz): mean and max speed after the run");
    println!("| μ_s = μ_k | steps | mean speed (m/s) | max speed (m/s) | ms/step |");
    println!("|---|---|---|---|---|");
    for mu in [0.0, 0.3, 0.6] {
        let mut s = scenes::granular_box(n_box, GridStrategy::SortedCells);
        s.material = Material::default().with_friction(mu);
        let steps = 300;
        let (_, d, h, ms) = run(&s, steps);
        let v: Vec<f64> = d.iter().map(|d| d.length() / h).collect();
        let mean = v.iter().sum::<f64>() / v.len() as f64;
        let max = v.iter().copied().fold(0.0, f64::max);
        println!("| {mu} | {steps} | {mean:.4} | {max:.3} | {ms:.2} |");
    }
    println!();
    let r = 0.05;
    println!("pile poured from a 6 × 6 column ({n_pile} grains r = {r} m, 4 substeps × 4 iterations): after 5 s");
    println!("| μ_s = μ_k | angle (°) | height (m) | reach (m) | mean speed (m/s) | ms/step |");
    println!("|---|---|---|---|---|---|");
    for mu in [0.0, 0.2, 0.5, 1.0] {
        let mut s = pile(n_pile, r);
        s.material = Material::default().with_friction(mu);
        let (x, d, h, ms) = run(&s, 300);
        let (angle, height, reach) = repose(&x, r);
        let mean = d.iter().map(|d| d.length() / h).sum::<f64>() / d.len() as f64;
        println!("| {mu} | {angle:.1} | {height:.3} | {reach:.3} | {mean:.4} | {ms:.2} |");
    }
}
