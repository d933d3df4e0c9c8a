//! The solver's named options: the grid strategy, the relaxation order
//! and the precision, with the names scene files, the command line and
//! messages use. Re-exported by [`crate::scene`]; they depend on nothing
//! else of the crate, so error messages ([`crate::json_style::file_style`])
//! can spell them without reaching into the scene model.

use serde::{Deserialize, Serialize};

/// How the uniform grid (docs/MODEL.md §5) is built and searched. Named
/// `linked`, `multi`, `sorted` and `auto` (the default) in scene files, on the command line and
/// in messages ([`GridStrategy::name`]); `linked_cells`, `linked-cells`
/// and `LinkedCells` (likewise for the others) are read as aliases.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum GridStrategy {
    /// The dissertation's method 1 (its figure 4, docs/MODEL.md §5): insert by centre into a `head`
    /// array plus an auxiliary `next` array of size N; test the 27
    /// neighbour cells.
    #[serde(
        rename = "linked",
        alias = "linked_cells",
        alias = "linked-cells",
        alias = "LinkedCells"
    )]
    LinkedCells,
    /// The dissertation's method 2 (docs/MODEL.md §5): insert in every cell the bounding box touches;
    /// test only inside a cell, each pair once (lower-corner rule).
    #[serde(
        rename = "multi",
        alias = "multi_cell",
        alias = "multi-cell",
        alias = "MultiCell"
    )]
    MultiCell,
    /// Counting sort of particles by cell into start/count arrays.
    #[serde(
        rename = "sorted",
        alias = "sorted_cells",
        alias = "sorted-cells",
        alias = "SortedCells"
    )]
    SortedCells,
    /// The default: each backend resolves it when it is created to the
    /// strategy measured fastest there ([`crate::Capabilities::auto_grid`]:
    /// `SortedCells` on the CPU backends, `LinkedCells` on the GPU). The
    /// backend's [`crate::Backend::settings`] holds the resolved strategy
    /// ([`crate::Plan::grid`]); a scene that names a strategy gets exactly
    /// that one or an `Unsupported` error.
    Auto,
}

impl Default for GridStrategy {
    /// [`GridStrategy::Auto`].
    fn default() -> Self {
        GridStrategy::Auto
    }
}

impl GridStrategy {
    /// The name used in scene files, on the command line and in messages.
    pub fn name(self) -> &'static str {
        match self {
            GridStrategy::LinkedCells => "linked",
            GridStrategy::MultiCell => "multi",
            GridStrategy::SortedCells => "sorted",
            GridStrategy::Auto => "auto",
        }
    }
}

impl std::fmt::Display for GridStrategy {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl GridStrategy {
    /// The concrete strategies (every one but [`GridStrategy::Auto`]).
    pub const ALL: [GridStrategy; 3] = [
        GridStrategy::LinkedCells,
        GridStrategy::MultiCell,
        GridStrategy::SortedCells,
    ];
}

/// Order in which the relaxation applies constraint corrections (docs/MODEL.md §4).
/// Named `gauss-seidel`, `jacobi`, `coloured` and `auto` in scene files, on
/// the command line and in messages ([`Order::name`]); `gauss_seidel`,
/// `GaussSeidel` and `colored` are read as aliases.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Order {
    /// In place, one constraint after another (serial; converges fastest).
    #[serde(alias = "gauss_seidel", alias = "GaussSeidel")]
    GaussSeidel,
    /// Per stage, every correction from the same positions, summed per
    /// particle and scaled by ω (÷ count with averaging).
    Jacobi,
    /// Bars in colour batches that share no particle, each batch in place;
    /// the other stages as Jacobi.
    #[serde(alias = "colored")]
    Coloured,
    /// The default: each backend resolves it when it is created to the best
    /// order it runs ([`crate::Capabilities::auto_order`]: Gauss–Seidel on
    /// the serial backend, `Coloured` on the parallel ones). The backend's
    /// [`crate::Backend::settings`] holds the resolved order, so what ran is
    /// visible; a scene that names an order gets exactly that order or an
    /// `Unsupported` error.
    Auto,
}

impl Order {
    /// The concrete orders (every one but [`Order::Auto`]).
    pub const ALL: [Order; 3] = [Order::GaussSeidel, Order::Jacobi, Order::Coloured];
    /// The name used in scene files and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Order::GaussSeidel => "gauss-seidel",
            Order::Jacobi => "jacobi",
            Order::Coloured => "coloured",
            Order::Auto => "auto",
        }
    }
}

impl std::fmt::Display for Order {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// Floating-point precision of the solver state.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Precision {
    /// 32-bit floats (every backend).
    F32,
    /// 64-bit floats (the reference precision).
    F64,
}

impl std::fmt::Display for Precision {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl Precision {
    /// `f32` or `f64`.
    pub fn name(self) -> &'static str {
        match self {
            Precision::F32 => "f32",
            Precision::F64 => "f64",
        }
    }
    /// The largest finite value (`f32::MAX` or `f64::MAX`), in f64.
    pub fn max_value(self) -> f64 {
        match self {
            Precision::F32 => f32::MAX as f64,
            Precision::F64 => f64::MAX,
        }
    }
    /// The smallest positive normal value (`MIN_POSITIVE`), in f64.
    pub fn min_positive(self) -> f64 {
        match self {
            Precision::F32 => f32::MIN_POSITIVE as f64,
            Precision::F64 => f64::MIN_POSITIVE,
        }
    }
    /// The longest coordinate or length a scene may hold in this precision,
    /// L = √(MAX / 3) / 1024 (≈ 1.04e16 m in f32, ≈ 7.6e150 m in f64): a
    /// vector whose components are sums of up to 1024 values of magnitude
    /// ≤ L has a finite squared length, so squared distances across the
    /// scene (coordinates within ±L differ by at most 2L), x + d, summed
    /// Jacobi corrections and (r_a + r_b)² never overflow (docs/MODEL.md §7).
    pub fn max_length(self) -> f64 {
        (self.max_value() / 3.0).sqrt() / 1024.0
    }
    /// The shortest radius this precision carries, √MIN_POSITIVE · 1024
    /// (≈ 1.1e-16 m in f32, ≈ 1.5e-151 m in f64): its square and the
    /// squares of small multiples of it are normal numbers, so contact
    /// tests `|x_b − x_a|² < (r_a + r_b)²` do not underflow to 0.
    pub fn min_length(self) -> f64 {
        self.min_positive().sqrt() * 1024.0
    }
}
