//! A cloth hanging from two corners: pinned corners exact, bounded strain.

use super::*;

/// The cloth scenario's scene (`scenes::cloth(8)` with 4 substeps).
pub fn cloth_scene() -> Scene {
    let mut s = scenes::cloth(8);
    s.solver.substeps = Some(4);
    s
}

/// `scenes::cloth(8)` with 4 substeps: 8×8 particles 0.1 m apart,
/// structural and shear bars, pinned at two corners, 16 Jacobi iterations
/// (with averaging) per substep at 60 Hz, 120 steps, strain sampled every
/// 10 steps.
/// * The two pinned corners stay exactly where they were (w = 0 is never
///   moved: tolerance 0).
/// * Max strain ≤ 4·[`bar_stretch`] with load 32 (each corner holds half
///   the cloth), c = 8 (the bar count of an interior particle, the largest
///   divisor), 3 bars at a corner sharing the load, ℓ = 0.1 m: 0.91%·4 =
///   3.6%. The factor 4 covers what the one-bar argument leaves out: the
///   load reaches the corner bars through a sheet that hangs folded and
///   inclined (not straight down a column), so the corner bars pull at an
///   angle and carry more than their share. A converged run (f64, 64
///   iterations) leaves 0.7%; half the iterations (the twin) doubles the
///   estimate and must fail.
/// * RMS strain ≤ a third of that (the strain concentrates at the two
///   corners; the other ≈ 200 bars carry less).
/// * No NaN.
pub(super) fn cloth(ctx: &mut Ctx<'_>) -> Result<Checks, Stop> {
    let mut scene = cloth_scene();
    if ctx.degraded {
        scene.solver.iterations = Some(super::counts(&scene).1 / 2);
    }
    let mut sim = ctx.sim(&scene)?;
    let mut c = Checks::new();
    let (mut smax, mut srms) = (0.0f64, 0.0f64);
    for _ in 0..ctx.scenario.steps / 10 {
        sim.step(10)?;
        let m = sim.metrics()?;
        smax = smax.max(m.bar_strain_max);
        srms = srms.max(m.bar_strain_rms);
        if !m.finite && c.ok() {
            c.that("finite", false, || "NaN or infinity in the state".into());
        }
    }
    let x = sim.positions()?;
    for i in [0usize, 7] {
        let x0 = rounded(&scene, scene.particles.positions[i]);
        c.that(&format!("pinned corner {i} unmoved"), x[i] == x0, || {
            format!("moved to {} from {x0}", x[i])
        });
    }
    let sv = &cloth_scene().solver;
    let bound = 4.0
        * bar_stretch(
            scene.forces.gravity.length() * sv.h() * sv.h(),
            32.0,
            8.0,
            3.0,
            sv.omega,
            super::counts(&cloth_scene()).1,
            0.1,
        );
    c.le("max bar strain", smax, bound);
    c.le("rms bar strain", srms, bound / 3.0);
    c.key(smax);
    Ok(c)
}
