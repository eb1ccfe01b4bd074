//! The numeric types a [`Graph`](crate::Graph) can carry as capacities.

use std::fmt::{Debug, Display};
use std::ops::{Add, AddAssign, Neg, Sub, SubAssign};

/// A capacity type: integers (exact) or floats.
///
/// Saturation is tested with `== ZERO`. For floats this is exact when a
/// residual is reduced by the bottleneck it itself set (IEEE `x − x = 0`);
/// residuals that end up as tiny positive numbers only cost extra
/// iterations, never a wrong cut. Integer sums must not overflow: keep the
/// total capacity below `i64::MAX`.
pub trait Capacity:
    Copy
    + PartialOrd
    + Add<Output = Self>
    + Sub<Output = Self>
    + Neg<Output = Self>
    + AddAssign
    + SubAssign
    + Debug
    + Display
    + Send
    + Sync
    + 'static
{
    /// Zero.
    const ZERO: Self;
    /// Whether the value is a usable number (not NaN or infinite).
    fn is_finite(self) -> bool;
    /// The value as `f64`.
    fn to_f64(self) -> f64;
    /// The integer `v` in this type, if it is represented exactly.
    fn from_i64_exact(v: i64) -> Option<Self>;
}

macro_rules! int_capacity {
    ($($t:ty),*) => {$(
        impl Capacity for $t {
            const ZERO: Self = 0;
            #[inline]
            fn is_finite(self) -> bool { true }
            #[inline]
            fn to_f64(self) -> f64 { self as f64 }
            #[inline]
            fn from_i64_exact(v: i64) -> Option<Self> { <$t>::try_from(v).ok() }
        }
    )*};
}
int_capacity!(i32, i64);

macro_rules! float_capacity {
    ($($t:ty, $mant:expr);*) => {$(
        impl Capacity for $t {
            const ZERO: Self = 0.0;
            #[inline]
            fn is_finite(self) -> bool { <$t>::is_finite(self) }
            #[inline]
            fn to_f64(self) -> f64 { self as f64 }
            #[inline]
            fn from_i64_exact(v: i64) -> Option<Self> {
                // Integers up to 2^mantissa bits are exact in binary floats.
                (v.unsigned_abs() <= 1u64 << $mant).then_some(v as $t)
            }
        }
    )*};
}
float_capacity!(f32, 24; f64, 53);
