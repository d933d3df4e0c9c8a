//! The backends compiled into this build, each registered with one line:
//! cpu always, rayon with the `rayon` feature, gpu with the `gpu` feature.

use crate::harness::{agreement, run_scenario, ScenarioResult};
use crate::scenario::Scenario;

/// Every backend name the program knows, compiled in or not.
pub const KNOWN: [&str; 3] = ["cpu", "rayon", "gpu"];

/// A backend the suite can run.
#[derive(Clone, Copy, Debug)]
pub struct Entry {
    /// Its name (`cpu`, `rayon`, `gpu`).
    pub name: &'static str,
    /// Runs a scenario on it.
    pub run: fn(&Scenario) -> ScenarioResult,
    /// Compares it with cpu over the scenario's first steps (scenario tolerance).
    pub agree: fn(&Scenario) -> ScenarioResult,
    /// Says what it runs on (for the gpu: the adapter), for the report.
    pub describe: fn() -> String,
}

fn entry<B: particula_core::Backend + 'static>(
    name: &'static str,
    describe: fn() -> String,
) -> Entry {
    fn agree_default<B: particula_core::Backend + 'static>(s: &Scenario) -> ScenarioResult {
        agreement::<B>(s, None)
    }
    Entry {
        name,
        run: run_scenario::<B>,
        agree: agree_default::<B>,
        describe,
    }
}

/// The backends compiled in, cpu first.
pub fn registered() -> Vec<Entry> {
    #[allow(unused_mut)]
    let mut v = vec![entry::<particula_cpu::CpuBackend>("cpu", || {
        "serial, one thread".into()
    })];
    #[cfg(feature = "rayon")]
    v.push(entry::<particula_rayon::RayonBackend>("rayon", || {
        let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
        format!("rayon thread pool ({cores} cores available)")
    }));
    #[cfg(feature = "gpu")]
    v.push(entry::<particula_gpu::GpuBackend>(
        "gpu",
        || match particula_gpu::adapter() {
            Ok(a) => format!(
                "adapter {} ({}, {}, driver {})",
                a.name, a.backend, a.device_type, a.driver
            ),
            Err(e) => format!("no usable adapter: {e}"),
        },
    ));
    v
}

/// The registered backend called `name`.
pub fn by_name(name: &str) -> Option<Entry> {
    registered().into_iter().find(|e| e.name == name)
}
