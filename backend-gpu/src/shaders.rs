//! The WGSL kernels (`backend-gpu/shaders/*.wgsl`), loaded with
//! `include_str!`. Each module is `common.wgsl` (declarations and the
//! per-particle math mirroring `particula_core::math`); for grid kernels
//! then the statistics counters, the contact-count accessors
//! (`counts_avg.wgsl` with constraint averaging, `counts_none.wgsl`
//! without) and the contact gather (`contacts.wgsl`); then the kernel file.

const COMMON: &str = include_str!("../shaders/common.wgsl");
const COUNTERS: &str = include_str!("../shaders/counters.wgsl");
const CONTACTS: &str = include_str!("../shaders/contacts.wgsl");
const COUNTS_AVG: &str = include_str!("../shaders/counts_avg.wgsl");
const COUNTS_NONE: &str = include_str!("../shaders/counts_none.wgsl");

/// What a module includes between `common.wgsl` and its kernel file.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Parts {
    /// Nothing (per-particle and bar kernels).
    Plain,
    /// Grid counters and the contact gather, without averaging counts.
    Grid,
    /// Grid counters and the contact gather with the averaging counts
    /// buffer (group 1, binding 3).
    GridAveraging,
}

/// A shader module: its name, what it includes, its kernel source and its
/// entry points.
#[derive(Clone, Copy, Debug)]
pub struct ShaderModule {
    /// File stem under `shaders/` (with `+averaging` for the variant of a
    /// grid module that binds the contact counts).
    pub name: &'static str,
    parts: Parts,
    kernel: &'static str,
    /// Entry points (compute kernels) in the module.
    pub entry_points: &'static [&'static str],
}

impl ShaderModule {
    /// The full WGSL source handed to the device.
    pub fn source(&self) -> String {
        let mut s = String::new();
        s.push_str(COMMON);
        s.push('\n');
        if self.parts != Parts::Plain {
            s.push_str(COUNTERS);
            s.push('\n');
            s.push_str(if self.parts == Parts::GridAveraging {
                COUNTS_AVG
            } else {
                COUNTS_NONE
            });
            s.push('\n');
            s.push_str(CONTACTS);
            s.push('\n');
        }
        s.push_str(self.kernel);
        s
    }
}

macro_rules! module {
    ($name:literal, $parts:expr, [$($ep:literal),*]) => {
        module!(label $name, file $name, $parts, [$($ep),*])
    };
    (label $label:expr, file $name:literal, $parts:expr, [$($ep:literal),*]) => {
        ShaderModule {
            name: $label,
            parts: $parts,
            kernel: include_str!(concat!("../shaders/", $name, ".wgsl")),
            entry_points: &[$($ep),*],
        }
    };
}

pub(crate) const INTEGRATE: ShaderModule = module!("integrate", Parts::Plain, ["integrate"]);

macro_rules! grid_modules {
    ($plain:ident, $avg:ident, $name:literal, [$($ep:literal),*]) => {
        pub(crate) const $plain: ShaderModule = module!($name, Parts::Grid, [$($ep),*]);
        pub(crate) const $avg: ShaderModule =
            module!(label concat!($name, "+averaging"), file $name, Parts::GridAveraging, [$($ep),*]);
    };
}

grid_modules!(
    GRID_LINKED,
    GRID_LINKED_AVG,
    "grid_linked",
    ["clear", "insert", "contact_counts", "contacts"]
);
grid_modules!(
    GRID_SORTED,
    GRID_SORTED_AVG,
    "grid_sorted",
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
        "contact_counts",
        "contacts"
    ]
);
grid_modules!(
    GRID_MULTI,
    GRID_MULTI_AVG,
    "grid_multi",
    ["clear", "insert", "contact_counts", "contacts"]
);
pub(crate) const BARS: ShaderModule = module!("bars", Parts::Plain, ["coloured", "gather"]);
pub(crate) const POINT: ShaderModule = module!("point", Parts::Plain, ["anchor", "guide"]);
pub(crate) const COLLIDERS: ShaderModule = module!("colliders", Parts::Plain, ["collide"]);
pub(crate) const KINEMATIC: ShaderModule = module!("kinematic", Parts::Plain, ["kinematic"]);

/// Every shader module of the backend (for validation without a device,
/// e.g. with naga in the tests).
pub fn modules() -> &'static [ShaderModule] {
    &[
        INTEGRATE,
        GRID_LINKED,
        GRID_LINKED_AVG,
        GRID_SORTED,
        GRID_SORTED_AVG,
        GRID_MULTI,
        GRID_MULTI_AVG,
        BARS,
        POINT,
        COLLIDERS,
        KINEMATIC,
    ]
}
