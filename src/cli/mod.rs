//! The command line: arguments (clap), the subcommands and their output.

mod args;
mod preflight;
mod report;
mod tune;

use crate::render::{Camera, GifWriter, Projection};
use crate::save::{read_state, state_hash, Snapshot};
pub use args::Cli;
use args::Cmd;
use args::{CameraArg, CompareArgs, Output, ResumeArgs, RunArgs, TuneArgs};
use particula::{scenes, Backend, LoadError, Order, Plan, Scene, StepStats};
use report::{Run, Summary};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Duration;

type Error = Box<dyn std::error::Error>;

/// Runs the command line; `bare`: the program was given no arguments.
pub fn main(cli: Cli, bare: bool) -> Result<ExitCode, Error> {
    match cli.cmd {
        None => {
            let mut run = cli.run;
            if bare {
                // The bare demo's own picture is rewritten on every run.
                run.out.picture = Some(PathBuf::from("particula-demo.png"));
                run.out.force = true;
            }
            cmd_run(run)
        }
        Some(Cmd::Run(run)) => cmd_run(run),
        Some(Cmd::Resume(r)) => cmd_resume(r),
        Some(Cmd::Validate { file, strict }) => cmd_validate(&file, strict),
        Some(Cmd::Tune(t)) => cmd_tune(t),
        Some(Cmd::Compare(c)) => cmd_compare(c),
        Some(Cmd::Scenes { write, force }) => cmd_scenes(write.as_deref(), force),
    }
}

/// A built-in scene by name, or a scene file. A parse error is shown as
/// `file:line:column`, the message, and the offending line with a caret.
fn load_scene(name: &str) -> Result<Scene, Error> {
    if let Some(s) = scenes::builtin(name) {
        return Ok(s);
    }
    let path = Path::new(name);
    if !path.exists() {
        let names: Vec<&str> = scenes::BUILTINS.iter().map(|b| b.0).collect();
        return Err(format!(
            "`{name}` is neither a built-in scene nor a file: the built-ins are {} (`particula scenes` describes them; `particula scenes --write DIR` writes them as files to start from)",
            names.join(", ")
        )
        .into());
    }
    Scene::from_json_file(path).map_err(|e| show_load_error(path, e).into())
}

fn show_load_error(path: &Path, e: LoadError) -> String {
    match &e {
        LoadError::Parse { line, column, .. } | LoadError::Encoding { line, column, .. } => {
            let text = std::fs::read(path).unwrap_or_default();
            let text = String::from_utf8_lossy(&text);
            let src = text.lines().nth(line.saturating_sub(1)).unwrap_or("");
            // Show at most 100 characters of the line, around the column.
            let col = column.saturating_sub(1);
            let start = col.saturating_sub(60);
            let shown: String = src.chars().skip(start).take(100).collect();
            let what = match &e {
                LoadError::Parse { message, .. } => message.clone(),
                _ => e.to_string(),
            };
            format!(
                "{}:{line}:{column}: {what}\n  {shown}\n  {}^",
                path.display(),
                " ".repeat(col - start)
            )
        }
        LoadError::Io { .. } => e.to_string(),
    }
}

fn validate(scene: Scene, origin: &str) -> Result<Plan, Error> {
    scene
        .validate()
        .map_err(|e| format!("{origin}: invalid scene: {e}").into())
}

/// Prints the suspicious things of a start on stderr
/// ([`particula::core::warnings`]); with `strict` they are an error.
fn warn_start(plan: &Plan, origin: &str, strict: bool) -> Result<(), Error> {
    const SHOWN: usize = 5;
    let (list, total) = particula::core::warnings::start_warnings(plan, SHOWN)?;
    for w in &list {
        eprintln!("warning: {origin}: {w}");
    }
    if total > list.len() {
        eprintln!(
            "warning: {origin}: … and {} more suspicious pairs or particles",
            total - list.len()
        );
    }
    if strict && total > 0 {
        return Err(format!(
            "{origin}: --strict: the start is suspicious ({total} warning(s) above; the first: {})",
            particula::core::warnings::as_error(&list[0])
        )
        .into());
    }
    Ok(())
}

fn cmd_validate(file: &str, strict: bool) -> Result<ExitCode, Error> {
    let scene = load_scene(file)?;
    let plan = validate(scene, file)?;
    let name = particula::default_backend();
    let resolved = particula::backend(name, &plan).ok();
    warn_start(&plan, file, strict)?;
    println!(
        "{file}: valid — {}",
        report::account(
            &plan,
            resolved
                .as_deref()
                .and_then(|b| b.settings().resolve(&plan).ok())
                .as_ref()
                .map(|p| (name, p))
        )
    );
    Ok(ExitCode::SUCCESS)
}

fn cmd_scenes(write: Option<&Path>, force: bool) -> Result<ExitCode, Error> {
    let Some(dir) = write else {
        for (name, about) in scenes::BUILTINS {
            let s = scenes::builtin(name).expect("listed");
            println!(
                "{name:<15} {:>15}  {about}",
                report::count(s.len(), "particle")
            );
        }
        return Ok(ExitCode::SUCCESS);
    };
    let paths: Vec<PathBuf> = scenes::BUILTINS
        .iter()
        .map(|(name, _)| dir.join(format!("{name}.json")))
        .collect();
    let existing: Vec<String> = paths
        .iter()
        .filter(|p| p.exists())
        .map(|p| p.display().to_string())
        .collect();
    if !force && !existing.is_empty() {
        return Err(format!(
            "not writing the built-ins: {} exist{} already (add --force to replace {}, or choose another folder)",
            existing.join(", "),
            if existing.len() == 1 { "s" } else { "" },
            if existing.len() == 1 { "it" } else { "them" }
        )
        .into());
    }
    std::fs::create_dir_all(dir).map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
    for ((name, _), path) in scenes::BUILTINS.iter().zip(&paths) {
        let file = scenes::builtin_file(name).expect("listed");
        std::fs::write(path, file.to_json())
            .map_err(|e| format!("cannot write {}: {e}", path.display()))?;
        println!("wrote {}", path.display());
    }
    Ok(ExitCode::SUCCESS)
}

fn cmd_run(a: RunArgs) -> Result<ExitCode, Error> {
    check_outputs(&a.out)?;
    let beat = preflight::Heartbeat::start(a.out.no_progress || a.out.json);
    beat.set(format!("loading and validating {}", a.scene));
    let mut scene = a.settings.apply(load_scene(&a.scene)?);
    let mut plan = validate(scene.clone(), &a.scene)?;
    warn_start(&plan, &a.scene, a.out.strict)?;
    let name = a.backend.as_deref().unwrap_or(particula::default_backend());
    if let Some(target) = &a.target {
        beat.set("tuning");
        let quiet = a.out.no_progress || a.out.json;
        let (tuned, secs) = tune::run_tune(&scene, target, name, quiet)?;
        eprint!("{}", tune::describe(&tuned, target, secs));
        scene = tuned.scene;
        plan = validate(scene.clone(), &a.scene)?;
    }
    preflight::memory(&plan, name, a.out.force)?;
    beat.set(format!(
        "creating backend `{name}` for {} particles",
        plan.len()
    ));
    let sim = particula::backend(name, &plan)?;
    execute(Job {
        beat,
        label: a.scene.clone(),
        scene,
        plan,
        sim,
        first_step: 0,
        steps: a.settings.steps,
        out: a.out,
    })
}

fn cmd_resume(a: ResumeArgs) -> Result<ExitCode, Error> {
    check_outputs(&a.out)?;
    let beat = preflight::Heartbeat::start(a.out.no_progress || a.out.json);
    beat.set(format!("reading {}", a.file.display()));
    let snap = Snapshot::read(&a.file)?;
    let origin = a.file.display().to_string();
    let plan = validate(snap.scene.clone(), &origin)?;
    let name = a.backend.as_deref().unwrap_or(&snap.backend);
    preflight::memory(&plan, name, a.out.force)?;
    beat.set(format!("creating backend `{name}`"));
    let mut sim = particula::backend(name, &plan)?;
    snap.restore(sim.as_mut())?;
    execute(Job {
        beat,
        label: format!("{origin} (from step {})", snap.steps),
        scene: snap.scene,
        plan,
        sim,
        first_step: snap.steps,
        steps: a.steps,
        out: a.out,
    })
}

/// Every output path of a run checked before any work ([`preflight`]).
fn check_outputs(out: &Output) -> Result<(), Error> {
    if out.every == 0 {
        return Err("--every must be at least 1 (steps between frames)".into());
    }
    let files = [
        ("--save", &out.save),
        ("--picture", &out.picture),
        ("--gif", &out.gif),
    ];
    for (flag, path) in files {
        if let Some(p) = path {
            preflight::output_file(flag, p, out.force)?;
        }
    }
    if let Some(dir) = &out.frames {
        preflight::frames_folder(dir, out.force)?;
    }
    Ok(())
}

struct Job {
    beat: preflight::Heartbeat,
    label: String,
    scene: Scene,
    plan: Plan,
    sim: Box<dyn Backend>,
    first_step: u64,
    steps: u32,
    out: Output,
}

/// Sums the statistics of several `step` calls.
fn add_stats(acc: &mut StepStats, s: &StepStats) {
    acc.steps += s.steps;
    acc.substeps += s.substeps;
    for k in 0..acc.stage_runs.len() {
        acc.stage_runs[k] += s.stage_runs[k];
        acc.stage_time[k] += s.stage_time[k];
    }
    acc.total_time += s.total_time;
    acc.pair_tests += s.pair_tests;
    acc.contacts += s.contacts;
    acc.grid_bytes = acc.grid_bytes.max(s.grid_bytes);
}

struct Pictures {
    cam: Camera,
    frames: Option<PathBuf>,
    gif: Option<GifWriter>,
    written: u32,
}

impl Pictures {
    /// Draws the state after `step` steps in all (counted from the start of
    /// the saved run too, so a resumed run continues the frame numbers):
    /// frame number `step / every`.
    fn frame(&mut self, plan: &Plan, sim: &mut dyn Backend, number: u64) -> Result<(), Error> {
        let (x, _) = read_state(sim)?;
        let img = crate::render::render(plan, &x, &self.cam);
        if let Some(dir) = &self.frames {
            let path = dir.join(format!("frame_{number:05}.png"));
            img.write_png(&path)?;
        }
        if let Some(g) = self.gif.as_mut() {
            g.add(&img)?;
        }
        self.written += 1;
        Ok(())
    }
}

fn execute(mut job: Job) -> Result<ExitCode, Error> {
    let out = &job.out;
    let sim = job.sim.as_mut();
    let (w, h) = out.size;
    let projection = match out.camera {
        CameraArg::Orthographic => Projection::Orthographic,
        CameraArg::Perspective => Projection::Perspective,
    };
    let cam = Camera::fit(&job.plan, projection, w, h);
    let mut pictures = None;
    if out.frames.is_some() || out.gif.is_some() {
        if let Some(dir) = &out.frames {
            std::fs::create_dir_all(dir)
                .map_err(|e| format!("cannot create the frames folder {}: {e}", dir.display()))?;
        }
        let gif = match &out.gif {
            Some(p) => Some(GifWriter::create(
                p,
                w,
                h,
                gif_delay(job.scene.solver.dt, out.every),
            )?),
            None => None,
        };
        pictures = Some(Pictures {
            cam,
            frames: out.frames.clone(),
            gif,
            written: 0,
        });
    }
    // The stability watch also gives the summary's figures: maxima over
    // the states it samples (after the first step, every `sample` steps and
    // the last: a fixed grid, so the figures do not depend on the machine's
    // speed) and final values.
    let mut watch = particula::Watch::start(sim, &job.plan)?;
    // Time spent reading the state back and checking it (not in ms/step).
    let mut watch_time = Duration::ZERO;
    if !out.json {
        report::header(&job.label, &job.plan, sim);
    }
    let first = job.first_step;
    let every = out.every as u64;
    // A resumed run starts where the saved run drew its last frame: it is
    // not drawn twice.
    if let Some(p) = pictures.as_mut().filter(|_| first == 0) {
        p.frame(&job.plan, sim, 0)?;
    }
    let steps = job.steps as u64;
    let bar = if out.json || out.no_progress {
        indicatif::ProgressBar::hidden()
    } else {
        let b = indicatif::ProgressBar::new(steps);
        b.set_style(
            indicatif::ProgressStyle::with_template(
                "{bar:40} {pos}/{len} steps  {rate}  ETA {eta}",
            )
            .expect("a valid template")
            .with_key(
                "rate",
                |s: &indicatif::ProgressState, w: &mut dyn std::fmt::Write| {
                    let _ = write!(w, "{} steps/s", report::num(s.per_sec()));
                },
            ),
        );
        b.enable_steady_tick(Duration::from_millis(500));
        b
    };
    let tick = (steps / 100).max(1);
    // The watch's grid: a multiple of the progress tick, ≤ WATCH_SAMPLES.
    let sample = steps.div_ceil(WATCH_SAMPLES).div_ceil(tick) * tick;
    let mut acc = StepStats::default();
    let mut done = 0u64;
    while done < steps {
        let mut next = ((done / tick + 1) * tick).min(steps);
        if pictures.is_some() {
            // The next step number (counted from the saved run's start) on
            // the frame grid.
            let at = first + done;
            next = next.min((at / every + 1) * every - first);
        }
        if done == 0 {
            // The first step alone: its time gives the run's estimate.
            next = 1;
        }
        job.beat
            .set(format!("running steps {}–{next} of {steps}", done + 1));
        let clock = std::time::Instant::now();
        sim.step((next - done) as u32)?;
        add_stats(&mut acc, &sim.read_stats()?);
        if done == 0 && steps > 1 {
            preflight::time_estimate(clock.elapsed(), steps);
        }
        done = next;
        // The watch reads the state back and measures it (a contact
        // search) on its fixed grid of steps, and always at the end.
        let due = done == steps || done == 1 || done % sample == 0;
        let seen = if due {
            let watching = std::time::Instant::now();
            let seen = watch.observe(sim, done)?;
            watch_time += watching.elapsed();
            seen
        } else {
            None
        };
        if let Some(e) = seen {
            bar.suspend(|| eprintln!("particula: unstable: {}", cli_advice(&e)));
        }
        if let Some(p) = pictures.as_mut() {
            if (first + done) % every == 0 {
                p.frame(&job.plan, sim, (first + done) / every)?;
            }
        }
        bar.set_position(done);
    }
    bar.finish_and_clear();
    job.beat.set("writing the outputs");
    let (x, d) = read_state(sim)?;
    let run = watch.summary();
    if let Some(path) = &out.picture {
        crate::render::render(&job.plan, &x, &cam).write_png(path)?;
    }
    let frames = pictures.as_ref().map_or(0, |p| p.written);
    if let Some(path) = &out.save {
        // The counts the backend ran, chosen or not: a resume on another
        // backend keeps the step h the saved displacements were made with.
        let mut scene = job.scene.clone();
        scene.solver.substeps = Some(sim.settings().substeps());
        scene.solver.iterations = Some(sim.settings().iterations());
        let snap = Snapshot::capture(sim, &scene, job.first_step + steps)?;
        snap.write(path)?;
    }
    let event = watch.event().cloned();
    let summary = Summary::new(Run {
        label: &job.label,
        plan: &job.plan,
        sim,
        stats: &acc,
        summary: &run,
        sample_every: sample,
        hash: state_hash(&x, &d),
        total_steps: job.first_step + steps,
    })
    .with_stability(
        watch.stability(),
        event.as_ref().map(|e| (e, cli_advice(e))),
        watch_time,
    );
    if out.json {
        println!("{}", summary.json());
    } else {
        print!("{}", summary.table());
        let mut wrote = Vec::new();
        if let Some(p) = &out.picture {
            wrote.push(format!("picture {}", p.display()));
        }
        if let Some(dir) = &out.frames {
            wrote.push(format!(
                "{} in {}",
                report::count(frames as usize, "frame"),
                dir.display()
            ));
        }
        if let Some(g) = &out.gif {
            wrote.push(format!(
                "GIF {} ({}, {} s each)",
                g.display(),
                report::count(frames as usize, "frame"),
                report::num(f64::from(gif_delay(job.scene.solver.dt, out.every)) / 100.0)
            ));
        }
        if let Some(s) = &out.save {
            wrote.push(format!(
                "state {} (continue with `particula resume {}`)",
                s.display(),
                s.display()
            ));
        }
        if !wrote.is_empty() {
            println!("wrote {}", wrote.join(", "));
        }
    }
    if run.stability == particula::Stability::NonFinite {
        return Err(
            "the simulation produced a NaN or infinity (try more substeps or a smaller --dt)"
                .into(),
        );
    }
    match &event {
        Some(e) if out.strict => {
            Err(format!("--strict: the run was not stable: {}", cli_advice(e)).into())
        }
        _ => Ok(ExitCode::SUCCESS),
    }
}

/// Most states the stability watch samples in a run besides the first
/// step and the last: each sample is a read-back and a contact search
/// (`particula::measure`), about as costly as a step of a light scene, so
/// a run pays at most this many.
const WATCH_SAMPLES: u64 = 32;

/// A watch event with the advice in this program's flags.
fn cli_advice(e: &particula::core::watch::Event) -> String {
    format!(
        "{} at step {} (t = {:.3} s): {}; add substeps: --substeps {} (or a smaller --dt)",
        e.stability.name(),
        e.step,
        e.time,
        e.detail,
        e.substeps
    )
}

fn cmd_tune(a: TuneArgs) -> Result<ExitCode, Error> {
    if let Some(p) = &a.write {
        preflight::output_file("--write", p, a.force)?;
    }
    let mut scene = load_scene(&a.scene)?;
    if let Some(dt) = a.dt {
        scene.solver.dt = dt;
    }
    let plan = validate(scene.clone(), &a.scene)?;
    warn_start(&plan, &a.scene, false)?;
    if a.max_strain.is_none() && a.max_penetration.is_none() {
        return Err(
            "tune needs a target: --max-strain (e.g. 1%) and/or --max-penetration (e.g. 5%)".into(),
        );
    }
    let target = particula::Target {
        max_strain: a.max_strain.unwrap_or(f64::INFINITY),
        max_penetration: a.max_penetration.unwrap_or(f64::INFINITY),
        duration: a.duration,
        ..particula::Target::default()
    };
    let name = a.backend.as_deref().unwrap_or(particula::default_backend());
    println!("particula: tuning {} on backend {name}", a.scene);
    let (tuned, secs) = tune::run_tune(&scene, &target, name, a.no_progress)?;
    print!("{}", tune::describe(&tuned, &target, secs));
    if let Some(p) = &a.write {
        std::fs::write(p, tuned.scene.to_json()?)
            .map_err(|e| format!("cannot write {}: {e}", p.display()))?;
        println!(
            "wrote {} (run it with `particula run {}`)",
            p.display(),
            p.display()
        );
    }
    Ok(ExitCode::SUCCESS)
}

/// The GIF frame delay in hundredths of a second: the simulated time
/// between frames, dt × `every`, so the animation plays in real time; at
/// least 2 (viewers show shorter delays as 10) and at most `u16::MAX`.
fn gif_delay(dt: f64, every: u32) -> u16 {
    let cs = (dt * f64::from(every) * 100.0).round();
    if cs.is_finite() {
        cs.clamp(2.0, f64::from(u16::MAX)) as u16
    } else {
        2
    }
}

fn cmd_compare(a: CompareArgs) -> Result<ExitCode, Error> {
    let mut scene = a.settings.apply(load_scene(&a.scene)?);
    // `auto` would resolve differently on each backend (Gauss–Seidel on
    // cpu, coloured on the parallel ones): compare them in one order that
    // every backend runs, so the differences are the backends' own.
    let common = scene.solver.order == Order::Auto;
    if common {
        scene.solver.order = Order::Coloured;
    }
    let plan = validate(scene, &a.scene)?;
    let names: Vec<String> = if a.backend == "all" {
        particula::compiled_backends()
            .into_iter()
            .map(String::from)
            .collect()
    } else {
        a.backend.split(',').map(|s| s.trim().to_string()).collect()
    };
    let steps = a.settings.steps;
    let mut rows = Vec::new();
    let mut reference: Option<(String, Vec<particula::glam::DVec3>)> = None;
    for name in &names {
        let mut sim = match particula::backend(name, &plan) {
            Ok(s) => s,
            Err(e) => {
                rows.push(report::CompareRow::not_run(name, e.to_string()));
                continue;
            }
        };
        let mut acc = StepStats::default();
        sim.step(steps)?;
        add_stats(&mut acc, &sim.read_stats()?);
        let (x, d) = read_state(sim.as_mut())?;
        let m = particula::measure(&plan, &x, &d)?;
        let time = if acc.steps == 0 {
            Duration::ZERO
        } else {
            acc.total_time / acc.steps as u32
        };
        if reference.is_none() {
            reference = Some((name.clone(), x.clone()));
        }
        let (ref_name, rx) = reference.as_ref().expect("set above");
        let diff = x
            .iter()
            .zip(rx)
            .map(|(a, b)| (*a - *b).length())
            .fold(0.0, f64::max);
        rows.push(report::CompareRow {
            backend: name.clone(),
            order: Some(sim.settings().order()),
            ms_per_step: time.as_secs_f64() * 1e3,
            diff: Some((ref_name.clone(), diff)),
            strain: m.bar_strain_max,
            penetration: m.penetration_max,
            hash: state_hash(&x, &d),
            note: None,
        });
    }
    if a.json {
        println!("{}", report::compare_json(&a.scene, &plan, steps, &rows));
    } else {
        if common {
            println!("order auto → coloured on every backend, so they run the same order (`--order` chooses another; gauss-seidel runs on cpu only)");
        }
        print!("{}", report::compare(&a.scene, &plan, steps, &rows));
    }
    Ok(if rows.iter().any(|r| r.note.is_none()) {
        ExitCode::SUCCESS
    } else {
        ExitCode::FAILURE
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gif_delay_is_the_simulated_time_between_frames() {
        assert_eq!(gif_delay(1.0 / 60.0, 6), 10);
        assert_eq!(gif_delay(1.0 / 60.0, 1), 2, "at least 2 hundredths");
        assert_eq!(gif_delay(1e9, 1), u16::MAX);
    }
}
