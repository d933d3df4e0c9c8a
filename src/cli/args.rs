//! The command line's arguments (clap derive): the subcommands, their
//! options, and the settings that override a scene's.

use super::tune;
use clap::{Args, Parser, Subcommand, ValueEnum};
use particula::{GridStrategy, Order, Precision, Scene};
use std::path::PathBuf;

/// Particle physics after Venetillo (2007): run a scene on any backend,
/// with pictures, save and resume.
#[derive(Parser, Debug)]
#[command(name = "particula", version, args_conflicts_with_subcommands = true)]
#[command(
    after_help = "With no subcommand, `particula [SCENE] [OPTIONS]` is `particula run`; with no arguments at all it runs the demo and writes particula-demo.png."
)]
pub struct Cli {
    #[command(subcommand)]
    pub(crate) cmd: Option<Cmd>,
    #[command(flatten)]
    pub(crate) run: RunArgs,
}

#[derive(Subcommand, Debug)]
pub(crate) enum Cmd {
    /// Runs a scene (a built-in name or a scene file) and prints a summary.
    Run(RunArgs),
    /// Continues a run saved with `--save`, bit-identically.
    Resume(ResumeArgs),
    /// Parses and validates a scene file; a non-zero exit code if it is bad.
    Validate {
        /// The scene file (JSON), or a built-in name.
        file: String,
        /// Suspicious starts (overlaps, particles inside colliders) are
        /// errors, not warnings.
        #[arg(long)]
        strict: bool,
    },
    /// Finds the cheapest settings that meet an accuracy target on a
    /// backend, by short calibration runs of the scene itself.
    Tune(TuneArgs),
    /// Runs a scene on several backends side by side.
    Compare(CompareArgs),
    /// Lists the built-in scenes, or writes them as scene files.
    Scenes {
        /// Writes every built-in as DIR/NAME.json (docs/SCENES.md describes
        /// the format).
        #[arg(long, value_name = "DIR")]
        write: Option<PathBuf>,
        /// With `--write`, replaces files that exist already.
        #[arg(long, requires = "write")]
        force: bool,
    },
}

#[derive(Args, Debug, Clone)]
pub(crate) struct RunArgs {
    /// A built-in scene (`particula scenes` lists them) or a scene file.
    #[arg(default_value = "demo")]
    pub(crate) scene: String,
    /// The backend: cpu, rayon or gpu (those compiled in); default cpu
    /// (serial Gauss–Seidel: the most accurate per unit of work).
    #[arg(long)]
    pub(crate) backend: Option<String>,
    #[command(flatten)]
    pub(crate) settings: Settings,
    /// Tunes first to this accuracy target, then runs with the settings
    /// found: `strain=1%,penetration=5%` (keys strain, penetration,
    /// duration in s of the calibration, default 1).
    #[arg(long, value_name = "SPEC", value_parser = tune::parse_target)]
    pub(crate) target: Option<particula::Target>,
    #[command(flatten)]
    pub(crate) out: Output,
}

#[derive(Args, Debug, Clone)]
pub(crate) struct TuneArgs {
    /// A built-in scene or a scene file.
    #[arg(default_value = "demo")]
    pub(crate) scene: String,
    /// The backend to tune for (default the fastest compiled CPU backend).
    #[arg(long)]
    pub(crate) backend: Option<String>,
    /// Largest bar strain over the calibration, e.g. `1%` or `0.01`.
    #[arg(long, value_parser = tune::parse_fraction)]
    pub(crate) max_strain: Option<f64>,
    /// Largest penetration (overlap / smaller radius), e.g. `5%`.
    #[arg(long, value_parser = tune::parse_fraction)]
    pub(crate) max_penetration: Option<f64>,
    /// Simulated seconds of each calibration run: it should contain the
    /// scene's worst moment.
    #[arg(long, default_value_t = 1.0)]
    pub(crate) duration: f64,
    /// Time step of one step (s).
    #[arg(long)]
    pub(crate) dt: Option<f64>,
    /// Writes the scene with the settings found.
    #[arg(long, value_name = "FILE")]
    pub(crate) write: Option<PathBuf>,
    /// Overwrites an existing `--write` file.
    #[arg(long)]
    pub(crate) force: bool,
    /// No progress bar.
    #[arg(long)]
    pub(crate) no_progress: bool,
}

#[derive(Args, Debug, Clone)]
pub(crate) struct ResumeArgs {
    /// A state file written by `particula run --save FILE`.
    pub(crate) file: PathBuf,
    /// The backend (default: the one that saved the file).
    #[arg(long)]
    pub(crate) backend: Option<String>,
    /// Steps to run from the saved state.
    #[arg(long, default_value_t = 300)]
    pub(crate) steps: u32,
    #[command(flatten)]
    pub(crate) out: Output,
}

#[derive(Args, Debug, Clone)]
pub(crate) struct CompareArgs {
    /// A built-in scene or a scene file.
    #[arg(default_value = "demo")]
    pub(crate) scene: String,
    /// `all` (every compiled backend) or a comma-separated list.
    #[arg(long, default_value = "all")]
    pub(crate) backend: String,
    #[command(flatten)]
    pub(crate) settings: Settings,
    /// Prints the comparison as JSON.
    #[arg(long)]
    pub(crate) json: bool,
}

/// Settings that override the scene's.
#[derive(Args, Debug, Clone, Default)]
pub(crate) struct Settings {
    /// Steps to run.
    #[arg(long, default_value_t = 300)]
    pub(crate) steps: u32,
    /// Time step of one step (s).
    #[arg(long)]
    pub(crate) dt: Option<f64>,
    /// Substeps per step.
    #[arg(long)]
    pub(crate) substeps: Option<u32>,
    /// Relaxation iterations per substep.
    #[arg(long)]
    pub(crate) iterations: Option<u32>,
    /// Relaxation order (`auto`: the backend's best).
    #[arg(long, value_enum)]
    pub(crate) order: Option<OrderArg>,
    /// Grid strategy for particle–particle collisions.
    #[arg(long, value_enum)]
    pub(crate) grid: Option<GridArg>,
    /// Precision of the solver state.
    #[arg(long, value_enum)]
    pub(crate) precision: Option<PrecisionArg>,
    /// Friction coefficient of every contact and of every collider without
    /// its own material: sets the scene's `material.static_friction` and
    /// `kinetic_friction` to MU (docs/MODEL.md §3.2; 0: frictionless).
    #[arg(long, value_name = "MU", allow_negative_numbers = true)]
    pub(crate) friction: Option<f64>,
    /// Coefficient of restitution e in [0, 1] of every contact and of every
    /// collider without its own material (`material.restitution`,
    /// docs/MODEL.md §3.3; 0: inelastic).
    #[arg(long, value_name = "E", allow_negative_numbers = true)]
    pub(crate) restitution: Option<f64>,
}

/// What a run writes.
#[derive(Args, Debug, Clone)]
pub(crate) struct Output {
    /// Prints the summary as one JSON object (with the state's hash).
    #[arg(long)]
    pub(crate) json: bool,
    /// No progress bar (a line on stderr still says what runs when a step
    /// takes long).
    #[arg(long)]
    pub(crate) no_progress: bool,
    /// Exits non-zero unless the run is stable (and makes suspicious
    /// starts errors).
    #[arg(long)]
    pub(crate) strict: bool,
    /// Overwrites existing output files and frames, and runs even when the
    /// memory estimate exceeds what the machine has available.
    #[arg(long)]
    pub(crate) force: bool,
    /// Writes PNG frames DIR/frame_00000.png, … every `--every` steps.
    #[arg(long, value_name = "DIR")]
    pub(crate) frames: Option<PathBuf>,
    /// Steps between frames (PNG and GIF).
    #[arg(long, default_value_t = 10, value_name = "K")]
    pub(crate) every: u32,
    /// Writes an animated GIF of the frames.
    #[arg(long, value_name = "FILE")]
    pub(crate) gif: Option<PathBuf>,
    /// Writes a PNG of the final state.
    #[arg(long, value_name = "FILE")]
    pub(crate) picture: Option<PathBuf>,
    /// Camera projection of the pictures.
    #[arg(long, value_enum, default_value_t = CameraArg::Perspective)]
    pub(crate) camera: CameraArg,
    /// Picture size, WIDTHxHEIGHT.
    #[arg(long, default_value = "640x480", value_parser = parse_size)]
    pub(crate) size: (u32, u32),
    /// Saves the final state (positions, displacements, time, step count,
    /// scene and settings) for `particula resume`.
    #[arg(long, value_name = "FILE")]
    pub(crate) save: Option<PathBuf>,
}

/// The orders by the names of `Order::name` (files, messages), with the
/// other spellings as aliases.
#[derive(ValueEnum, Clone, Copy, Debug)]
pub(crate) enum OrderArg {
    Auto,
    #[value(alias = "gauss_seidel", alias = "GaussSeidel")]
    GaussSeidel,
    Jacobi,
    #[value(alias = "colored")]
    Coloured,
}

/// The grid strategies by the names of `GridStrategy::name`, with the
/// other spellings as aliases.
#[derive(ValueEnum, Clone, Copy, Debug)]
pub(crate) enum GridArg {
    #[value(alias = "linked_cells", alias = "linked-cells", alias = "LinkedCells")]
    Linked,
    #[value(alias = "multi_cell", alias = "multi-cell", alias = "MultiCell")]
    Multi,
    #[value(alias = "sorted_cells", alias = "sorted-cells", alias = "SortedCells")]
    Sorted,
    /// The backend chooses (`GridStrategy::Auto`).
    Auto,
}

#[derive(ValueEnum, Clone, Copy, Debug)]
pub(crate) enum PrecisionArg {
    F32,
    F64,
}

#[derive(ValueEnum, Clone, Copy, Debug)]
pub(crate) enum CameraArg {
    Orthographic,
    Perspective,
}

impl OrderArg {
    pub(crate) fn order(self) -> Order {
        match self {
            OrderArg::Auto => Order::Auto,
            OrderArg::GaussSeidel => Order::GaussSeidel,
            OrderArg::Jacobi => Order::Jacobi,
            OrderArg::Coloured => Order::Coloured,
        }
    }
}

impl GridArg {
    pub(crate) fn strategy(self) -> GridStrategy {
        match self {
            GridArg::Linked => GridStrategy::LinkedCells,
            GridArg::Multi => GridStrategy::MultiCell,
            GridArg::Sorted => GridStrategy::SortedCells,
            GridArg::Auto => GridStrategy::Auto,
        }
    }
}

pub(crate) fn parse_size(s: &str) -> Result<(u32, u32), String> {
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
    pub(crate) fn apply(&self, mut s: Scene) -> Scene {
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
            s.solver.order = o.order();
        }
        if let Some(g) = self.grid {
            s.collisions.strategy = g.strategy();
        }
        if let Some(p) = self.precision {
            s.solver.precision = match p {
                PrecisionArg::F32 => Precision::F32,
                PrecisionArg::F64 => Precision::F64,
            };
        }
        // Checked with the scene (validation names `material` and the field).
        if let Some(mu) = self.friction {
            s.material = s.material.with_friction(mu);
        }
        if let Some(e) = self.restitution {
            s.material.restitution = e;
        }
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn command_line_values_are_the_scene_file_names() {
        for o in OrderArg::value_variants() {
            let v = o.to_possible_value().unwrap();
            assert_eq!(v.get_name(), o.order().name());
        }
        for g in GridArg::value_variants() {
            let v = g.to_possible_value().unwrap();
            assert_eq!(v.get_name(), g.strategy().name());
        }
        // The old spellings are accepted.
        assert!(OrderArg::from_str("gauss_seidel", false).is_ok());
        assert!(GridArg::from_str("multi_cell", false).is_ok());
    }
}
