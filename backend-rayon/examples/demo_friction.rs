//! Whether friction makes the demo (`particula_core::scenes::demo`, what
//! `cargo run --release` runs) look right, measured: the demo at μ = 0
//! (as shipped) and with friction on every contact and collider, after
//! `STEPS` steps (default 600, 10 s), the pile's (particles 0..1000) and
//! the cloth's (1000..1576) mean and max speed, the pile's height, and the
//! cost per step, the settings alternated round by round in one process
//! (best of 3 rounds).
//!
//! `cargo run -p particula-rayon --profile test --example demo_friction [STEPS]`

mod common;

use common::run;
use particula_core::glam::DVec3;
use particula_core::{scenes, Material};

/// Mean and max speed |d|/h over `r`.
fn speeds(d: &[DVec3], h: f64, r: std::ops::Range<usize>) -> (f64, f64) {
    let n = r.len() as f64;
    let v: Vec<f64> = d[r].iter().map(|d| d.length() / h).collect();
    (
        v.iter().sum::<f64>() / n,
        v.iter().cloned().fold(0.0, f64::max),
    )
}

fn main() {
    let steps: u32 = std::env::args()
        .nth(1)
        .map_or(600, |s| s.parse().expect("STEPS"));
    let mus = [0.0, 0.3, 0.5];
    let mut best = [f64::INFINITY; 3];
    let mut rows = Vec::new();
    for round in 0..3 {
        for (k, &mu) in mus.iter().enumerate() {
            let mut s = scenes::demo();
            s.material = Material::default().with_friction(mu);
            let (x, d, h, ms) = run(&s, steps);
            best[k] = best[k].min(ms);
            if round == 0 {
                let pile = speeds(&d, h, 0..1000);
                let cloth = speeds(&d, h, 1000..1576);
                let top = x[..1000].iter().map(|p| p.y).fold(f64::MIN, f64::max);
                let mean_y = x[..1000].iter().map(|p| p.y).sum::<f64>() / 1000.0;
                rows.push((mu, pile, cloth, top, mean_y));
            }
        }
    }
    println!(
        "demo after {steps} steps (rayon, {} threads):",
        rayon::current_num_threads()
    );
    println!("| μ | pile mean / max speed (m/s) | cloth mean / max speed (m/s) | pile top / mean height (m) | ms/step (best of 3) |");
    println!("| --- | --- | --- | --- | --- |");
    for (k, (mu, p, c, top, mean_y)) in rows.iter().enumerate() {
        println!(
            "| {mu} | {:.4} / {:.3} | {:.4} / {:.3} | {top:.2} / {mean_y:.2} | {:.2} (×{:.2}) |",
            p.0,
            p.1,
            c.0,
            c.1,
            best[k],
            best[k] / best[0]
        );
    }
}
