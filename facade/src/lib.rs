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

#[cfg(feature = "cpu")]
const CPU: Option<&BackendInfo> = Some(&particula_cpu::INFO);
#[cfg(not(feature = "cpu"))]
const CPU: Option<&BackendInfo> = None;
#[cfg(feature = "rayon")]
const RAYON: Option<&BackendInfo> = Some(&particula_rayon::INFO);
#[cfg(not(feature = "rayon"))]
const RAYON: Option<&BackendInfo> = None;
#[cfg(feature = "gpu")]
const GPU: Option<&BackendInfo> = Some(&particula_gpu::INFO);
#[cfg(not(feature = "gpu"))]
const GPU: Option<&BackendInfo> = None;
#[cfg(feature = "mpi")]
const MPI: Option<&BackendInfo> = Some(&particula_mpi::INFO);
#[cfg(not(feature = "mpi"))]
const MPI: Option<&BackendInfo> = None;

/// The registry: every backend this library knows — its name, which is
/// also the Cargo feature that builds it — and, where that feature is on,
/// the backend crate's own [`BackendInfo`]. This is the one list of
/// backends: [`backend()`], the `particula` program, the conformance suite
/// and the benches all read it. In order of preference for
/// [`default_backend`].
pub const REGISTRY: [(&str, Option<&BackendInfo>); 4] =
    [("cpu", CPU), ("rayon", RAYON), ("gpu", GPU), ("mpi", MPI)];

/// Every backend name [`backend()`] knows, compiled in or not
/// ([`REGISTRY`] order).
pub fn known_backends() -> Vec<&'static str> {
    REGISTRY.iter().map(|(name, _)| *name).collect()
}

/// The backends compiled into this build, in [`REGISTRY`] order.
pub fn backends() -> Vec<&'static BackendInfo> {
    REGISTRY.iter().filter_map(|(_, info)| *info).collect()
}

/// The names of the backends compiled into this build, in [`REGISTRY`]
/// order.
pub fn compiled_backends() -> Vec<&'static str> {
    backends().iter().map(|b| b.name).collect()
}

/// The default backend of a program: the first compiled in [`REGISTRY`]
/// order, so `cpu` (serial, Gauss–Seidel) where it is compiled in, else
/// `rayon`, else `gpu`. On the demo, side by side on
/// the 2-core development machine (TRADE.md, "The defaults"), the serial
/// backend's Gauss–Seidel reaches about a tenth of the penetration the
/// parallel backends' coloured order does (9.8 % against 100 % of a radius
/// at 2 × 8) at a similar cost per step, and rayon's two threads do not buy
/// that back; a user with many cores asks for `rayon` by name. The GPU
/// backend is chosen only by name where a CPU backend is compiled: on a
/// machine without a GPU its adapter is a software one, slower than the
/// CPU backends.
pub fn default_backend() -> &'static str {
    compiled_backends().first().copied().unwrap_or("cpu")
}

/// The compiled backend called `name`, or why there is none (not compiled
/// in, or unknown; the error lists the compiled names and the feature
/// that builds a missing one).
pub fn backend_info(name: &str) -> Result<&'static BackendInfo, ChooseError> {
    match REGISTRY.iter().find(|(n, _)| *n == name) {
        Some((_, Some(info))) => Ok(info),
        Some((_, None)) => Err(ChooseError::NotCompiled {
            name: name.to_string(),
            compiled: compiled_backends(),
        }),
        None => Err(ChooseError::Unknown {
            name: name.to_string(),
            compiled: compiled_backends(),
        }),
    }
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
    #[error("unknown backend `{name}`: the backends are {} (this build has {}; the others are Cargo features of the `particula` package)", known_backends().join(", "), compiled.join(", "))]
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

/// Creates the backend called `name` (a [`REGISTRY`] name) for `plan`:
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
    Ok(backend_info(name)?.create(plan)?)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Each registry entry's name is the backend crate's own: a crate
    /// renamed, or an entry pointing at another crate's info, fails here.
    #[test]
    fn registry_names_are_the_backends_own() {
        for (name, info) in REGISTRY {
            if let Some(info) = info {
                assert_eq!(info.name, name);
                assert_eq!((info.capabilities)().backend, name);
            }
        }
        let mut names = known_backends();
        names.sort();
        names.dedup();
        assert_eq!(names.len(), REGISTRY.len(), "a name listed twice");
    }

    /// A compiled backend is created by name and reports that name; an
    /// unknown one is an error naming the compiled ones.
    #[test]
    fn backend_by_name_is_that_backend() {
        let plan = scenes::rope(6, 4).validate().unwrap();
        for info in backends()
            .into_iter()
            .filter(|b| b.name != "gpu" && b.name != "mpi")
        {
            let b = backend(info.name, &plan).unwrap();
            assert_eq!(b.capabilities().backend, info.name);
        }
        let e = backend("quantum", &plan).err().unwrap();
        assert!(matches!(e, ChooseError::Unknown { .. }), "{e}");
    }
}

/// The README's example, compiled and run as a doctest so it stays true.
#[doc = include_str!("../../README.md")]
#[cfg(doctest)]
pub struct ReadmeDoctests;
