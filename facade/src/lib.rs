//! # particula
//!
//! A particle-system physics library after chapter 3 of J. S. Venetillo's
//! 2007 PUC-Rio master's dissertation on GPU particle simulation; the model
//! it implements, every equation and its sources, is `docs/MODEL.md`.
//! This facade re-exports [`particula_core`] and the backends enabled by
//! Cargo features: `cpu` and `rayon` (default), `gpu`; [`backend()`] picks
//! one by name at run time. The `particula` program (pictures, state files,
//! the command line) is the workspace root's package `particula-cli`.

pub use particula_core as core;
/// `particula::tune`: the cheapest settings meeting a target (core::tune).
pub use particula_core::tune::{tune, Target, Tuned};
pub use particula_core::*;

#[cfg(feature = "cpu")]
pub use particula_cpu as cpu;
#[cfg(feature = "gpu")]
pub use particula_gpu as gpu;
#[cfg(feature = "mpi")]
pub use particula_mpi as mpi;
#[cfg(feature = "rayon")]
pub use particula_rayon as rayon;

/// Every backend name [`backend()`] knows, with the Cargo feature that
/// builds it (the same name).
pub const BACKENDS: [&str; 3] = ["cpu", "rayon", "gpu"];

/// The backends compiled into this build, in [`BACKENDS`] order.
pub fn compiled_backends() -> Vec<&'static str> {
    let compiled = [
        cfg!(feature = "cpu"),
        cfg!(feature = "rayon"),
        cfg!(feature = "gpu"),
    ];
    BACKENDS
        .into_iter()
        .zip(compiled)
        .filter_map(|(name, on)| on.then_some(name))
        .collect()
}

/// The default backend of a program: `cpu` (serial, Gauss–Seidel) where it
/// is compiled in, else `rayon`, else `gpu`. On the demo, side by side on
/// the 2-core development machine (TRADE.md, "The defaults"), the serial
/// backend's Gauss–Seidel reaches about a tenth of the penetration the
/// parallel backends' coloured order does (9.8 % against 100 % of a radius
/// at 2 × 8) at a similar cost per step, and rayon's two threads do not buy
/// that back; a user with many cores asks for `rayon` by name. The GPU
/// backend is chosen only by name: on a machine without a GPU its adapter
/// is a software one, slower than the CPU backends.
pub fn default_backend() -> &'static str {
    let c = compiled_backends();
    ["cpu", "rayon", "gpu"]
        .into_iter()
        .find(|b| c.contains(b))
        .unwrap_or("cpu")
}

/// Why [`backend()`] gave no backend.
#[derive(Debug, thiserror::Error)]
pub enum ChooseError {
    /// A backend this build knows but was compiled without.
    #[error("backend `{name}` is not compiled in (this build has {}): build with `--features {name}` (for the program: `cargo run --release --features {name} -- …`)", compiled.join(", "))]
    NotCompiled {
        /// The name asked for.
        name: String,
        /// The backends compiled in.
        compiled: Vec<&'static str>,
    },
    /// A name no build knows.
    #[error("unknown backend `{name}`: the backends are {} (this build has {}; the others are Cargo features of the `particula` package)", BACKENDS.join(", "), compiled.join(", "))]
    Unknown {
        /// The name asked for.
        name: String,
        /// The backends compiled in.
        compiled: Vec<&'static str>,
    },
    /// The backend refused the plan (an option it lacks, a device limit,
    /// no device); the message says what it supports.
    #[error(transparent)]
    Backend(#[from] BackendError),
}

/// Creates the backend called `name` (`cpu`, `rayon`, `gpu`) for `plan`:
/// the run-time choice of a program that takes the backend from its user.
/// A name not compiled in, or unknown, is an error that lists the compiled
/// names and the feature that builds the missing one.
///
/// ```
/// let plan = particula::scenes::rope(10, 8).validate().unwrap();
/// let mut sim = particula::backend("cpu", &plan).unwrap();
/// sim.step(5).unwrap();
/// let e = particula::backend("quantum", &plan).err().unwrap().to_string();
/// assert!(e.contains("cpu"), "{e}");
/// ```
pub fn backend(name: &str, plan: &Plan) -> Result<Box<dyn Backend>, ChooseError> {
    let compiled = compiled_backends();
    let missing = || {
        if BACKENDS.contains(&name) {
            ChooseError::NotCompiled {
                name: name.to_string(),
                compiled: compiled.clone(),
            }
        } else {
            ChooseError::Unknown {
                name: name.to_string(),
                compiled: compiled.clone(),
            }
        }
    };
    match name {
        #[cfg(feature = "cpu")]
        "cpu" => Ok(Box::new(cpu::CpuBackend::new(plan)?)),
        #[cfg(feature = "rayon")]
        "rayon" => Ok(Box::new(rayon::RayonBackend::new(plan)?)),
        #[cfg(feature = "gpu")]
        "gpu" => Ok(Box::new(gpu::GpuBackend::new(plan)?)),
        _ => Err(missing()),
    }
}

/// The README's example, compiled and run as a doctest so it stays true.
#[doc = include_str!("../../README.md")]
#[cfg(doctest)]
pub struct ReadmeDoctests;
