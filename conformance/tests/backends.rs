//! One test per backend × scenario (`cpu::free_fall`, `rayon::pendulum`, …)
//! and one cross-backend agreement test per backend
//! (`rayon::agreement_with_cpu`). Backends other than cpu are compiled in
//! with the cargo features `rayon` and `gpu`.

// The serial reference: supports every option, so a not-run case is a
// failure; against itself it must agree bit for bit (determinism).
particula_conformance::backend_tests!(
    cpu,
    particula_cpu::CpuBackend,
    strict = true,
    agreement_tol = Some(0.0)
);

#[cfg(feature = "rayon")]
particula_conformance::backend_tests!(
    rayon,
    particula_rayon::RayonBackend,
    strict = false,
    agreement_tol = None
);

#[cfg(feature = "gpu")]
particula_conformance::backend_tests!(
    gpu,
    particula_gpu::GpuBackend,
    strict = false,
    agreement_tol = None
);
