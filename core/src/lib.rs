//! # particula-core
//!
//! The scene model, validation and [`Plan`], the [`Backend`] trait, and the
//! per-particle math every CPU backend shares, after chapter 3 of
//! J. S. Venetillo, *Simulação de partículas baseada em GPU com tratamento de
//! colisão* (PUC-Rio, 2007): Verlet integration with damping (docs/MODEL.md §2), a
//! uniform grid for particle–particle interference (docs/MODEL.md §5) and
//! relaxation of constraints and collisions (docs/MODEL.md §3).
//!
//! ```
//! use particula_core::{SceneBuilder, GridStrategy};
//! use glam::{DVec3, UVec3};
//! let mut b = SceneBuilder::new();
//! b.block(DVec3::ZERO, UVec3::new(4, 4, 4), 1.0, 0.5, 1.0);
//! b.collisions(GridStrategy::SortedCells);
//! let plan = b.build().validate().unwrap();
//! assert!(plan.stages().has(particula_core::Stage::Grid));
//! ```

#![warn(missing_docs)]

pub mod accum;
pub mod advice;
pub mod backend;
pub mod builder;
pub mod cells;
pub mod chosen;
pub mod contact;
pub mod error;
pub mod graph;
pub mod grid;
pub mod hardware;
pub mod host;
pub mod json_style;
pub mod lanes;
pub mod limits;
pub mod material;
pub mod math;
pub mod memory;
pub mod metrics;
pub mod options;
pub mod pipeline;
pub mod plan;
pub mod real;
pub mod restitution;
pub mod rng;
mod rules;
pub mod scene;
pub mod scene_file;
pub mod scene_json;
pub mod scenes;
pub mod schedule;
pub mod settings;
pub mod state;
pub mod sums;
pub mod tune;
pub mod validate;
pub mod warnings;
pub mod watch;

pub use advice::{SubstepAdvice, SubstepMotion, MAX_MOVE_FRACTION};
pub use backend::{Backend, BackendError, BackendInfo, Capabilities, StepStats};
pub use builder::SceneBuilder;
pub use glam;
pub use memory::{BackendKind, Hardware, MemoryEstimate};
pub use metrics::{
    measure, run_measured, MassSums, Metrics, RunOptions, RunResult, Stability, Summary,
};
pub use plan::{Item, Limits, Plan, SceneError, Stage, Stages, MAX_PARTICLES};
pub use real::{Real, Vector};
pub use scene::*;
pub use scene_file::{Assign, Generator, Region, SceneFile, Select, Selector};
pub use scene_json::LoadError;
pub use tune::{tune, Target, Tuned};
pub use watch::Watch;
