//! The WGSL kernels and their one composition step.
//!
//! Every `.wgsl` file sits beside the stage module that drives it
//! (`backend-gpu/src/stages/*.wgsl`) and is loaded with `include_str!`.
//! WGSL has no include directive, so [`ShaderModule::source`] is the only
//! place where files are joined, in this order:
//!
//! 1. `common.wgsl`: the group-0 state bindings, `Params` and the
//!    per-particle math mirroring `particula_core::math` (docs/MODEL.md
//!    §2–§6);
//! 2. modules of a plan with friction or restitution only (the `+material`
//!    variants): `material.wgsl` (the material uniform, the displacement
//!    copies and the friction and restitution math, docs/MODEL.md
//!    §3.2–§3.3);
//! 3. grid modules only: `counters.wgsl` (statistics counters),
//!    `counts_avg.wgsl` or `counts_none.wgsl` (the contact counts of
//!    constraint averaging, docs/MODEL.md §4.3, or none), `contacts.wgsl`
//!    (the contact gather, §4.2), `grid_plain.wgsl` or `grid_material.wgsl`
//!    (the pair projection without or with friction, and the restitution
//!    kernel), `grid.wgsl` (the kernels every grid strategy shares, §5) and
//!    for LinkedCells and MultiCell `grid_lists.wgsl` (their bucket lists);
//!    point-constraint modules only: `point.wgsl` (the row kernel anchors
//!    and guides share, §6);
//! 4. the stage's own file, and after it the stage's hooks where it has
//!    them (`colliders_plain.wgsl` or `colliders_material.wgsl`).
//!
//! Each shared file is therefore included exactly once per module, and a
//! stage file may use anything declared before it (WGSL resolves module
//! names in any order, so shared kernels may also call hooks that a later
//! file defines, as `grid.wgsl`, `contacts.wgsl`, `point.wgsl` and
//! `colliders.wgsl` do).

const COMMON: &str = include_str!("stages/common.wgsl");
const COUNTERS: &str = include_str!("stages/counters.wgsl");
const CONTACTS: &str = include_str!("stages/contacts.wgsl");
const COUNTS_AVG: &str = include_str!("stages/counts_avg.wgsl");
const COUNTS_NONE: &str = include_str!("stages/counts_none.wgsl");
const GRID: &str = include_str!("stages/grid.wgsl");
const GRID_LISTS: &str = include_str!("stages/grid_lists.wgsl");
const POINT: &str = include_str!("stages/point.wgsl");
const MATERIAL: &str = include_str!("stages/material.wgsl");
const GRID_PLAIN: &str = include_str!("stages/grid_plain.wgsl");
const GRID_MATERIAL: &str = include_str!("stages/grid_material.wgsl");

/// What a module includes between `common.wgsl` and its kernel file.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Parts {
    /// Nothing (per-particle and bar kernels).
    Plain,
    /// `material.wgsl` (friction and restitution).
    Material,
    /// Grid counters, the contact gather and the shared grid kernels.
    Grid {
        /// With the averaging counts buffer (group 1, binding 3).
        averaging: bool,
        /// With the bucket lists of `grid_lists.wgsl`.
        lists: bool,
        /// With friction and restitution (`material.wgsl`,
        /// `grid_material.wgsl`; else `grid_plain.wgsl`).
        material: bool,
    },
    /// The row kernel of point constraints.
    Point,
}

/// A shader module: its name, what it includes, its kernel source (and the
/// hooks after it) and its entry points.
#[derive(Clone, Copy, Debug)]
pub struct ShaderModule {
    /// File stem under `src/stages/` (with `+averaging` for the variant of a
    /// grid module that binds the contact counts, `+material` for the
    /// variant with friction and restitution).
    pub name: &'static str,
    parts: Parts,
    kernel: &'static str,
    /// The stage's hooks, composed after the kernel (empty: none).
    tail: &'static str,
    /// Entry points (compute kernels) in the module.
    pub entry_points: &'static [&'static str],
}

impl ShaderModule {
    /// The full WGSL source handed to the device: the files of the
    /// composition (see the module documentation) joined by newlines.
    pub fn source(&self) -> String {
        let mut files = vec![COMMON];
        match self.parts {
            Parts::Plain => {}
            Parts::Material => files.push(MATERIAL),
            Parts::Grid {
                averaging,
                lists,
                material,
            } => {
                let counts = if averaging { COUNTS_AVG } else { COUNTS_NONE };
                if material {
                    files.push(MATERIAL);
                }
                let hooks = if material { GRID_MATERIAL } else { GRID_PLAIN };
                files.extend_from_slice(&[COUNTERS, counts, CONTACTS, hooks, GRID]);
                if lists {
                    files.push(GRID_LISTS);
                }
            }
            Parts::Point => files.push(POINT),
        }
        files.push(self.kernel);
        if !self.tail.is_empty() {
            files.push(self.tail);
        }
        files.join("\n")
    }
}

macro_rules! module {
    ($name:literal, $parts:expr, [$($ep:literal),*]) => {
        module!(label $name, file $name, $parts, [$($ep),*])
    };
    (label $label:expr, file $name:literal, $parts:expr, [$($ep:literal),*]) => {
        module!(label $label, file $name, tail "", $parts, [$($ep),*])
    };
    (label $label:expr, file $name:literal, tail $tail:expr, $parts:expr, [$($ep:literal),*]) => {
        ShaderModule {
            name: $label,
            parts: $parts,
            kernel: include_str!(concat!("stages/", $name, ".wgsl")),
            tail: $tail,
            entry_points: &[$($ep),*],
        }
    };
}

pub(crate) const INTEGRATE: ShaderModule = module!("integrate", Parts::Plain, ["integrate"]);

/// The four variants of a grid module: `[plain, +averaging]` and the
/// same `+material` (with the entry points `snapshot` and `restitution` of
/// grid_material.wgsl).
macro_rules! grid_modules {
    ($plain:ident, $mat:ident, $name:literal, lists: $lists:literal, [$($ep:literal),*]) => {
        pub(crate) const $plain: [ShaderModule; 2] = [
            module!(
                $name,
                Parts::Grid { averaging: false, lists: $lists, material: false },
                [$($ep),*]
            ),
            module!(
                label concat!($name, "+averaging"),
                file $name,
                Parts::Grid { averaging: true, lists: $lists, material: false },
                [$($ep),*]
            ),
        ];
        pub(crate) const $mat: [ShaderModule; 2] = [
            module!(
                label concat!($name, "+material"),
                file $name,
                Parts::Grid { averaging: false, lists: $lists, material: true },
                [$($ep,)* "snapshot", "restitution"]
            ),
            module!(
                label concat!($name, "+averaging+material"),
                file $name,
                Parts::Grid { averaging: true, lists: $lists, material: true },
                [$($ep,)* "snapshot", "restitution"]
            ),
        ];
    };
}

grid_modules!(
    GRID_LINKED,
    GRID_LINKED_MAT,
    "grid_linked",
    lists: true,
    ["clear", "insert", "contact_counts", "contacts"]
);
grid_modules!(
    GRID_SORTED,
    GRID_SORTED_MAT,
    "grid_sorted",
    lists: false,
    [
        "clear",
        "bounds",
        "box_finish",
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
    GRID_MULTI_MAT,
    "grid_multi",
    lists: true,
    ["clear", "insert", "contact_counts", "contacts"]
);
pub(crate) const BARS: ShaderModule = module!("bars", Parts::Plain, ["coloured", "gather"]);
pub(crate) const ANCHORS: ShaderModule = module!("anchors", Parts::Point, ["relax"]);
pub(crate) const GUIDES: ShaderModule = module!("guides", Parts::Point, ["relax"]);
pub(crate) const COLLIDERS: ShaderModule = module!(
    label "colliders",
    file "colliders",
    tail include_str!("stages/colliders_plain.wgsl"),
    Parts::Plain,
    ["collide"]
);
pub(crate) const COLLIDERS_MAT: ShaderModule = module!(
    label "colliders+material",
    file "colliders",
    tail include_str!("stages/colliders_material.wgsl"),
    Parts::Material,
    ["collide", "restitution"]
);
pub(crate) const RESTITUTION: ShaderModule =
    module!("restitution", Parts::Material, ["save", "predict"]);
pub(crate) const KINEMATIC: ShaderModule = module!("kinematic", Parts::Plain, ["kinematic"]);

/// Every shader module of the backend (for validation without a device,
/// e.g. with naga in the tests).
pub fn modules() -> &'static [ShaderModule] {
    &[
        INTEGRATE,
        GRID_LINKED[0],
        GRID_LINKED[1],
        GRID_LINKED_MAT[0],
        GRID_LINKED_MAT[1],
        GRID_SORTED[0],
        GRID_SORTED[1],
        GRID_SORTED_MAT[0],
        GRID_SORTED_MAT[1],
        GRID_MULTI[0],
        GRID_MULTI[1],
        GRID_MULTI_MAT[0],
        GRID_MULTI_MAT[1],
        BARS,
        ANCHORS,
        GUIDES,
        COLLIDERS,
        COLLIDERS_MAT,
        RESTITUTION,
        KINEMATIC,
    ]
}
