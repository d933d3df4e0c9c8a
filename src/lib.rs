//! # particula
//!
//! A particle-system physics library after Venetillo (2007), chapter 3.
//! This facade re-exports [`particula_core`] and the backends enabled by
//! Cargo features: `cpu` (default), `rayon`, `gpu`.

pub use particula_core as core;
pub use particula_core::*;

#[cfg(feature = "cpu")]
pub use particula_cpu as cpu;
#[cfg(feature = "gpu")]
pub use particula_gpu as gpu;
#[cfg(feature = "mpi")]
pub use particula_mpi as mpi;
#[cfg(feature = "rayon")]
pub use particula_rayon as rayon;

/// The README's example, compiled and run as a doctest so it stays true.
#[doc = include_str!("../README.md")]
#[cfg(doctest)]
pub struct ReadmeDoctests;
