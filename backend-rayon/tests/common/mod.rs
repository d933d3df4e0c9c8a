//! The helpers the integration tests share: particula-testkit's, under the
//! names these suites use (each suite uses some of them).

#[allow(unused_imports)]
pub use particula_testkit::{max_diff, plan, read, run, same_bits};

/// Runs `f` on a rayon pool of `threads` threads.
#[allow(dead_code)]
pub fn in_pool<T: Send>(threads: usize, f: impl FnOnce() -> T + Send) -> T {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap()
        .install(f)
}
