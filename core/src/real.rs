//! Precision abstraction: the same physics code runs in `f32` (with
//! [`glam::Vec3`]) and `f64` (with [`glam::DVec3`]).

use glam::{DVec3, IVec3, Vec3};
use std::fmt::Debug;
use std::ops::{Add, AddAssign, Div, Mul, MulAssign, Neg, Sub, SubAssign};

/// A scalar type the solver can run in: `f32` or `f64`.
pub trait Real:
    Copy
    + Send
    + Sync
    + Debug
    + Default
    + PartialOrd
    + PartialEq
    + 'static
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + AddAssign
    + SubAssign
    + MulAssign
{
    /// The matching 3-vector type.
    type V: Vector<S = Self> + crate::scene::HasScalar<Scalar = Self>;
    /// 0.
    const ZERO: Self;
    /// 1.
    const ONE: Self;
    /// Squared distance below which two points count as coincident and a
    /// deterministic normal is used instead of `delta / |delta|`
    /// ([`crate::math::coincident_normal`]). Chosen so that `1 / sqrt(TINY_L2)`
    /// is far from overflow and far above the subnormal range: 1e-30 for f32
    /// (|delta| < 1e-15), 1e-200 for f64.
    const TINY_L2: Self;
    /// Converts from f64 (rounding to nearest for f32).
    fn from_f64(v: f64) -> Self;
    /// Converts to f64 (exact).
    fn to_f64(self) -> f64;
    /// Square root.
    fn sqrt(self) -> Self;
    /// Largest integer not greater than `self`, as i32, saturating at the
    /// i32 range (NaN maps to 0). Used for grid cell coordinates.
    fn floor_i32(self) -> i32;
    /// `max` that ignores NaN as `f32::max` does.
    fn max(self, other: Self) -> Self;
    /// `min` that ignores NaN as `f32::min` does.
    fn min(self, other: Self) -> Self;
    /// Absolute value.
    fn abs(self) -> Self;
    /// Sine and cosine.
    fn sin_cos(self) -> (Self, Self);
    /// True when neither NaN nor infinite.
    fn is_finite(self) -> bool;
}

/// A 3-vector of [`Real`]s (implemented for [`Vec3`] and [`DVec3`]).
pub trait Vector:
    Copy
    + Send
    + Sync
    + Debug
    + Default
    + PartialEq
    + 'static
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<<Self as Vector>::S, Output = Self>
    + Div<<Self as Vector>::S, Output = Self>
    + Neg<Output = Self>
    + AddAssign
    + SubAssign
{
    /// The scalar type.
    type S: Real<V = Self>;
    /// The zero vector.
    const ZERO: Self;
    /// Builds from components.
    fn new(x: Self::S, y: Self::S, z: Self::S) -> Self;
    /// From f64 components (rounding for f32).
    fn from_dvec3(v: DVec3) -> Self;
    /// To f64 components (exact).
    fn to_dvec3(self) -> DVec3;
    /// Dot product.
    fn dot(self, o: Self) -> Self::S;
    /// Cross product.
    fn cross(self, o: Self) -> Self;
    /// Component-wise minimum.
    fn min(self, o: Self) -> Self;
    /// Component-wise maximum.
    fn max(self, o: Self) -> Self;
    /// Component-wise clamp (`lo <= hi` assumed).
    fn clamp(self, lo: Self, hi: Self) -> Self;
    /// All three components equal to `s`.
    fn splat(s: Self::S) -> Self;
    /// Component `i` (0, 1, 2).
    fn get(self, i: usize) -> Self::S;
    /// Returns a copy with component `i` set to `s`.
    fn with(self, i: usize, s: Self::S) -> Self;
    /// Squared length.
    #[inline]
    fn length_squared(self) -> Self::S {
        self.dot(self)
    }
    /// Length.
    #[inline]
    fn length(self) -> Self::S {
        self.dot(self).sqrt()
    }
    /// Cell coordinates `floor(self * inv_cell)` per component (saturating).
    #[inline]
    fn cell(self, inv_cell: Self::S) -> IVec3 {
        IVec3::new(
            (self.get(0) * inv_cell).floor_i32(),
            (self.get(1) * inv_cell).floor_i32(),
            (self.get(2) * inv_cell).floor_i32(),
        )
    }
}

macro_rules! impl_real {
    ($t:ty, $v:ty, $tiny:expr) => {
        impl Real for $t {
            type V = $v;
            const ZERO: Self = 0.0;
            const ONE: Self = 1.0;
            const TINY_L2: Self = $tiny;
            #[inline]
            fn from_f64(v: f64) -> Self {
                v as $t
            }
            #[inline]
            fn to_f64(self) -> f64 {
                self as f64
            }
            #[inline]
            fn sqrt(self) -> Self {
                <$t>::sqrt(self)
            }
            #[inline]
            fn floor_i32(self) -> i32 {
                // floor without a libm call (baseline x86-64 has no
                // rounding instruction): truncate, then step down when the
                // truncation rounded a negative value up. `as` saturates
                // and maps NaN to 0: never UB, never a panic; the step is
                // saturating too. Exact: trunc(v) is representable.
                let t = self as i32;
                t.saturating_sub(((t as $t) > self) as i32)
            }
            #[inline]
            fn max(self, other: Self) -> Self {
                <$t>::max(self, other)
            }
            #[inline]
            fn min(self, other: Self) -> Self {
                <$t>::min(self, other)
            }
            #[inline]
            fn abs(self) -> Self {
                <$t>::abs(self)
            }
            #[inline]
            fn sin_cos(self) -> (Self, Self) {
                <$t>::sin_cos(self)
            }
            #[inline]
            fn is_finite(self) -> bool {
                <$t>::is_finite(self)
            }
        }

        impl Vector for $v {
            type S = $t;
            const ZERO: Self = <$v>::ZERO;
            #[inline]
            fn new(x: $t, y: $t, z: $t) -> Self {
                <$v>::new(x, y, z)
            }
            #[inline]
            fn from_dvec3(v: DVec3) -> Self {
                <$v>::new(v.x as $t, v.y as $t, v.z as $t)
            }
            #[inline]
            fn to_dvec3(self) -> DVec3 {
                DVec3::new(self.x as f64, self.y as f64, self.z as f64)
            }
            #[inline]
            fn dot(self, o: Self) -> $t {
                <$v>::dot(self, o)
            }
            #[inline]
            fn cross(self, o: Self) -> Self {
                <$v>::cross(self, o)
            }
            #[inline]
            fn min(self, o: Self) -> Self {
                <$v>::min(self, o)
            }
            #[inline]
            fn max(self, o: Self) -> Self {
                <$v>::max(self, o)
            }
            #[inline]
            fn clamp(self, lo: Self, hi: Self) -> Self {
                <$v>::max(<$v>::min(self, hi), lo)
            }
            #[inline]
            fn splat(s: $t) -> Self {
                <$v>::splat(s)
            }
            #[inline]
            fn get(self, i: usize) -> $t {
                self[i]
            }
            #[inline]
            fn with(mut self, i: usize, s: $t) -> Self {
                self[i] = s;
                self
            }
        }
    };
}

impl_real!(f32, Vec3, 1e-30);
impl_real!(f64, DVec3, 1e-200);

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn floor_i32_saturates_and_maps_nan_to_zero() {
        assert_eq!(1e20f32.floor_i32(), i32::MAX);
        assert_eq!((-1e20f64).floor_i32(), i32::MIN);
        assert_eq!(f32::NAN.floor_i32(), 0);
        assert_eq!((-0.5f64).floor_i32(), -1);
        for v in [
            -3.0f32,
            -2.5,
            -1e-30,
            -0.0,
            0.0,
            0.999_999_9,
            7.5,
            16_777_217.0,
            -3e9,
            3e9,
        ] {
            assert_eq!(v.floor_i32(), (v.floor() as i32), "{v}");
        }
    }

    #[test]
    fn cell_coordinates_floor_per_component() {
        let c = Vec3::new(1.5, -0.25, 3.0).cell(1.0);
        assert_eq!(c, IVec3::new(1, -1, 3));
    }
}
