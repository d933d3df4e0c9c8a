//! The command line: arguments (clap), the subcommands and their output.

mod report;

use clap::{Args, Parser, Subcommand, ValueEnum};
use particula::render::{Camera, GifWriter, Projection};
use particula::save::{read_state, state_hash, Snapshot};
use particula::{
    scenes, Backend, GridStrategy, LoadError, Order, Plan, Precision, Scene, StepStats,
};
use report::{Run, Summary};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Duration;

type Error = Box<dyn std::error::Error>;

/// Particle physics after Venetillo (2007): run a scene on any backend,
/// with pictures, save and resume.
#[derive(Parser, Debug)]
#[command(name = "particula", version, args_conflicts_with_subcommands = true)]
#[command(
    after_help = "With no subcommand, `particula [SCENE] [OPTIONS]` is `particula run`; with no arguments at all it runs the demo and writes particula-demo.png."
)]
pub struct Cli {
    #[command(subcommand)]
    cmd: Option<Cmd>,
    #[command(flatten)]
    run: RunArgs,
}

#[derive(Subcommand, Debug)]
enum Cmd {
    /// Runs a scene (a built-in name or a scene file) and prints a summary.
    Run(RunArgs),
    /// Continues a run saved with `--save`, bit-identically.
    Resume(ResumeArgs),
    /// Parses and validates a scene file; a non-zero exit code if it is bad.
    Validate {
        /// The scene file (JSON), or a built-in name.
        file: String,
    },
    /// Runs a scene on several backends side by side.
    Compare(CompareArgs),
    /// Lists the built-in scenes, or writes them as scene files.
    Scenes {
        /// Writes every built-in as DIR/NAME.json.
        #[arg(long, value_name = "DIR")]
        write: Option<PathBuf>,
    },
}

#[derive(Args, Debug, Clone)]
struct RunArgs {
    /// A built-in scene (`particula scenes` lists them) or a scene file.
    #[arg(default_value = "demo")]
    scene: String,
    /// The backend: cpu, rayon or gpu (those compiled in); default cpu
    /// (serial Gauss–Seidel: the most accurate per unit of work).
    #[arg(long)]
    backend: Option<String>,
    #[command(flatten)]
    settings: Settings,
    #[command(flatten)]
    out: Output,
}

#[derive(Args, Debug, Clone)]
struct ResumeArgs {
    /// A state file written by `particula run --save FILE`.
    file: PathBuf,
    /// The backend (default: the one that saved the file).
    #[arg(long)]
    backend: Option<String>,
    /// Steps to run from the saved state.
    #[arg(long, default_value_t = 300)]
    steps: u32,
    #[command(flatten)]
    out: Output,
}

#[derive(Args, Debug, Clone)]
struct CompareArgs {
    /// A built-in scene or a scene file.
    #[arg(default_value = "demo")]
    scene: String,
    /// `all` (every compiled backend) or a comma-separated list.
    #[arg(long, default_value = "all")]
    backend: String,
    #[command(flatten)]
    settings: Settings,
    /// Prints the comparison as JSON.
    #[arg(long)]
    json: bool,
}

/// Settings that override the scene's.
#[derive(Args, Debug, Clone, Default)]
struct Settings {
    /// Steps to run.
    #[arg(long, default_value_t = 300)]
    steps: u32,
    /// Time step of one step (s).
    #[arg(long)]
    dt: Option<f64>,
    /// Substeps per step.
    #[arg(long)]
    substeps: Option<u32>,
    /// Relaxation iterations per substep.
    #[arg(long)]
    iterations: Option<u32>,
    /// Relaxation order (`auto`: the backend's best).
    #[arg(long, value_enum)]
    order: Option<OrderArg>,
    /// Grid strategy for particle–particle collisions.
    #[arg(long, value_enum)]
    grid: Option<GridArg>,
    /// Precision of the solver state.
    #[arg(long, value_enum)]
    precision: Option<PrecisionArg>,
}

/// What a run writes.
#[derive(Args, Debug, Clone)]
struct Output {
    /// Prints the summary as one JSON object (with the state's hash).
    #[arg(long)]
    json: bool,
    /// No progress bar.
    #[arg(long)]
    no_progress: bool,
    /// Writes PNG frames DIR/frame_00000.png, … every `--every` steps.
    #[arg(long, value_name = "DIR")]
    frames: Option<PathBuf>,
    /// Steps between frames (PNG and GIF).
    #[arg(long, default_value_t = 10, value_name = "K")]
    every: u32,
    /// Writes an animated GIF of the frames.
    #[arg(long, value_name = "FILE")]
    gif: Option<PathBuf>,
    /// Writes a PNG of the final state.
    #[arg(long, value_name = "FILE")]
    picture: Option<PathBuf>,
    /// Camera projection of the pictures.
    #[arg(long, value_enum, default_value_t = CameraArg::Perspective)]
    camera: CameraArg,
    /// Picture size, WIDTHxHEIGHT.
    #[arg(long, default_value = "640x480", value_parser = parse_size)]
    size: (u32, u32),
    /// Saves the final state (positions, displacements, time, step count,
    /// scene and settings) for `particula resume`.
    #[arg(long, value_name = "FILE")]
    save: Option<PathBuf>,
}

#[derive(ValueEnum, Clone, Copy, Debug)]
enum OrderArg {
    Auto,
    GaussSeidel,
    Jacobi,
    Coloured,
}

#[derive(ValueEnum, Clone, Copy, Debug)]
enum GridArg {
    Linked,
    Multi,
    Sorted,
}

#[derive(ValueEnum, Clone, Copy, Debug)]
enum PrecisionArg {
    F32,
    F64,
}

#[derive(ValueEnum, Clone, Copy, Debug)]
enum CameraArg {
    Orthographic,
    Perspective,
}

fn parse_size(s: &str) -> Result<(u32, u32), String> {
    let bad = || format!("`{s}` is not WIDTHxHEIGHT with each side 16 to 8192 (e.g. 640x480)");
    let (w, h) = s.split_once(['x', 'X']).ok_or_else(bad)?;
    let (w, h): (u32, u32) = (w.parse().map_err(|_| bad())?, h.parse().map_err(|_| bad())?);
    if (16..=8192).contains(&w) && (16..=8192).contains(&h) {
        Ok((w, h))
    } else {
        Err(bad())
    }
}

impl Settings {
    /// The scene with these settings applied.
    fn apply(&self, mut s: Scene) -> Scene {
        if let Some(dt) = self.dt {
            s.solver.dt = dt;
        }
        if let Some(v) = self.substeps {
            s.solver.substeps = Some(v);
        }
        if let Some(v) = self.iterations {
            s.solver.iterations = Some(v);
        }
        if let Some(o) = self.order {
            s.solver.order = match o {
                OrderArg::Auto => Order::Auto,
                OrderArg::GaussSeidel => Order::GaussSeidel,
                OrderArg::Jacobi => Order::Jacobi,
                OrderArg::Coloured => Order::Coloured,
            };
        }
        if let Some(g) = self.grid {
            s.collisions.strategy = match g {
                GridArg::Linked => GridStrategy::LinkedCells,
                GridArg::Multi => GridStrategy::MultiCell,
                GridArg::Sorted => GridStrategy::SortedCells,
            };
        }
        if let Some(p) = self.precision {
            s.solver.precision = match p {
                PrecisionArg::F32 => Precision::F32,
                PrecisionArg::F64 => Precision::F64,
            };
        }
        s
    }
}

/// Runs the command line; `bare`: the program was given no arguments.
pub fn main(cli: Cli, bare: bool) -> Result<ExitCode, Error> {
    match cli.cmd {
        None => {
            let mut run = cli.run;
            if bare {
                run.out.picture = Some(PathBuf::from("particula-demo.png"));
            }
            cmd_run(run)
        }
        Some(Cmd::Run(run)) => cmd_run(run),
        Some(Cmd::Resume(r)) => cmd_resume(r),
        Some(Cmd::Validate { file }) => cmd_validate(&file),
        Some(Cmd::Compare(c)) => cmd_compare(c),
        Some(Cmd::Scenes { write }) => cmd_scenes(write.as_deref()),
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

fn cmd_validate(file: &str) -> Result<ExitCode, Error> {
    let scene = load_scene(file)?;
    let plan = validate(scene, file)?;
    let s = plan.scene();
    println!(
        "{file}: valid — {} particles, {} bars, {} anchors, {} guides, {} colliders; stages {}",
        plan.len(),
        s.bars.len(),
        s.anchors.len(),
        s.guides.len(),
        s.colliders.len(),
        plan.stages()
            .iter()
            .map(|st| st.name())
            .collect::<Vec<_>>()
            .join(", ")
    );
    Ok(ExitCode::SUCCESS)
}

fn cmd_scenes(write: Option<&Path>) -> Result<ExitCode, Error> {
    for (name, about) in scenes::BUILTINS {
        let s = scenes::builtin(name).expect("listed");
        match write {
            None => println!("{name:<15} {:>6} particles  {about}", s.len()),
            Some(dir) => {
                std::fs::create_dir_all(dir)
                    .map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
                let path = dir.join(format!("{name}.json"));
                std::fs::write(&path, s.to_json()?)
                    .map_err(|e| format!("cannot write {}: {e}", path.display()))?;
                println!("wrote {}", path.display());
            }
        }
    }
    Ok(ExitCode::SUCCESS)
}

fn cmd_run(a: RunArgs) -> Result<ExitCode, Error> {
    let scene = a.settings.apply(load_scene(&a.scene)?);
    let plan = validate(scene.clone(), &a.scene)?;
    let name = a.backend.as_deref().unwrap_or(particula::default_backend());
    let sim = particula::backend(name, &plan)?;
    execute(Job {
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
    let snap = Snapshot::read(&a.file)?;
    let origin = a.file.display().to_string();
    let plan = validate(snap.scene.clone(), &origin)?;
    let name = a.backend.as_deref().unwrap_or(&snap.backend);
    let mut sim = particula::backend(name, &plan)?;
    snap.restore(sim.as_mut())?;
    execute(Job {
        label: format!("{origin} (from step {})", snap.steps),
        scene: snap.scene,
        plan,
        sim,
        first_step: snap.steps,
        steps: a.steps,
        out: a.out,
    })
}

struct Job {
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
    fn frame(&mut self, plan: &Plan, sim: &mut dyn Backend) -> Result<(), Error> {
        let (x, _) = read_state(sim)?;
        let img = particula::render::render(plan, &x, &self.cam);
        if let Some(dir) = &self.frames {
            let path = dir.join(format!("frame_{:05}.png", self.written));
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
    if out.every == 0 {
        return Err("--every must be at least 1 (steps between frames)".into());
    }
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
            Some(p) => Some(GifWriter::create(p, w, h, 4)?),
            None => None,
        };
        pictures = Some(Pictures {
            cam,
            frames: out.frames.clone(),
            gif,
            written: 0,
        });
    }
    let (x0, d0) = read_state(sim)?;
    // The summary's figures: the library's, over the states sampled at
    // every progress tick (maxima over the run and final values).
    // (The backend's plan: its h is that of the counts it runs.)
    let ran = sim.plan().clone();
    let mut tracker = particula::metrics::Tracker::from_state(&ran, false, &x0, &d0)?;
    let t0 = sim.time();
    if !out.json {
        report::header(&job.label, &job.plan, sim);
    }
    if let Some(p) = pictures.as_mut() {
        p.frame(&job.plan, sim)?;
    }
    let steps = job.steps as u64;
    let bar = if out.json || out.no_progress {
        indicatif::ProgressBar::hidden()
    } else {
        let b = indicatif::ProgressBar::new(steps);
        b.set_style(
            indicatif::ProgressStyle::with_template(
                "{bar:40} {pos}/{len} steps  {per_sec}  ETA {eta}",
            )
            .expect("a valid template"),
        );
        b
    };
    let tick = (steps / 100).max(1);
    let every = out.every as u64;
    let mut acc = StepStats::default();
    let mut done = 0u64;
    while done < steps {
        let mut next = ((done / tick + 1) * tick).min(steps);
        if pictures.is_some() {
            next = next.min((done / every + 1) * every);
        }
        sim.step((next - done) as u32)?;
        add_stats(&mut acc, &sim.read_stats()?);
        done = next;
        let (x, d) = read_state(sim)?;
        tracker.add(&ran, sim.time() - t0, &x, &d, None)?;
        if let Some(p) = pictures.as_mut() {
            if done % every == 0 {
                p.frame(&job.plan, sim)?;
            }
        }
        bar.set_position(done);
    }
    bar.finish_and_clear();
    let (x, d) = read_state(sim)?;
    let run = tracker.finish();
    if let Some(path) = &out.picture {
        particula::render::render(&job.plan, &x, &cam).write_png(path)?;
    }
    let frames = pictures.as_ref().map_or(0, |p| p.written);
    if let Some(path) = &out.save {
        // The counts the backend ran, chosen or not: a resume on another
        // backend keeps the step h the saved displacements were made with.
        let mut scene = job.scene.clone();
        scene.solver.substeps = Some(ran.substeps());
        scene.solver.iterations = Some(ran.iterations());
        let snap = Snapshot::capture(sim, &scene, job.first_step + steps)?;
        snap.write(path)?;
    }
    let summary = Summary::new(Run {
        label: &job.label,
        plan: &job.plan,
        sim,
        stats: &acc,
        summary: &run,
        sample_every: tick,
        hash: state_hash(&x, &d),
        total_steps: job.first_step + steps,
    });
    if out.json {
        println!("{}", summary.json());
    } else {
        print!("{}", summary.table());
        let mut wrote = Vec::new();
        if let Some(p) = &out.picture {
            wrote.push(format!("picture {}", p.display()));
        }
        if let Some(dir) = &out.frames {
            wrote.push(format!("{frames} frames in {}", dir.display()));
        }
        if let Some(g) = &out.gif {
            wrote.push(format!("GIF {} ({frames} frames)", g.display()));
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
    if run.stability != particula::Stability::NonFinite {
        Ok(ExitCode::SUCCESS)
    } else {
        Err(
            "the simulation produced a NaN or infinity (try more substeps or a smaller --dt)"
                .into(),
        )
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
            order: Some(sim.plan().order()),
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
