//! The WGSL kernels (`backend-gpu/shaders/*.wgsl`), loaded with
//! `include_str!`. Each module is `common.wgsl` (declarations and the
//! per-particle math mirroring `particula_core::math`), the statistics
//! counters for grid kernels, then the kernel file.

const COMMON: &str = include_str!("../shaders/common.wgsl");
const COUNTERS: &str = include_str!("../shaders/counters.wgsl");

/// A shader module: its name, whether the grid counters are part of it, its
/// kernel source and its entry points.
#[derive(Clone, Copy, Debug)]
pub struct ShaderModule {
    /// File stem under `shaders/`.
    pub name: &'static str,
    counters: bool,
    kernel: &'static str,
    /// Entry points (compute kernels) in the module.
    pub entry_points: &'static [&'static str],
}

impl ShaderModule {
    /// The full WGSL source handed to the device.
    pub fn source(&self) -> String {
        let mut s = String::with_capacity(COMMON.len() + COUNTERS.len() + self.kernel.len() + 2);
        s.push_str(COMMON);
        s.push('\n');
        if self.counters {
            s.push_str(COUNTERS);
            s.push('\n');
        }
        s.push_str(self.kernel);
        s
    }
}

macro_rules! module {
    ($name:literal, $counters:expr, [$($ep:literal),*]) => {
        ShaderModule {
            name: $name,
            counters: $counters,
            kernel: include_str!(concat!("../shaders/", $name, ".wgsl")),
            entry_points: &[$($ep),*],
        }
    };
}

pub(crate) const INTEGRATE: ShaderModule = module!("integrate", false, ["integrate"]);
pub(crate) const GRID_LINKED: ShaderModule =
    module!("grid_linked", true, ["clear", "insert", "contacts"]);
pub(crate) const GRID_SORTED: ShaderModule = module!(
    "grid_sorted",
    true,
    [
        "clear",
        "count",
        "scan_reduce",
        "scan_blocks",
        "scan_apply",
        "scatter",
        "settle",
        "order",
        "gather",
        "contacts"
    ]
);
pub(crate) const GRID_MULTI: ShaderModule =
    module!("grid_multi", true, ["clear", "insert", "contacts"]);
pub(crate) const BARS: ShaderModule = module!("bars", false, ["coloured", "gather"]);
pub(crate) const POINT: ShaderModule = module!("point", false, ["anchor", "guide"]);
pub(crate) const COLLIDERS: ShaderModule = module!("colliders", false, ["collide"]);
pub(crate) const KINEMATIC: ShaderModule = module!("kinematic", false, ["kinematic"]);

/// Every shader module of the backend (for validation without a device,
/// e.g. with naga in the tests).
pub fn modules() -> &'static [ShaderModule] {
    &[
        INTEGRATE,
        GRID_LINKED,
        GRID_SORTED,
        GRID_MULTI,
        BARS,
        POINT,
        COLLIDERS,
        KINEMATIC,
    ]
}
