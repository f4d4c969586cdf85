//! The float types the learner runs in (`f32`, `f64`), with `libm` maths so
//! that results are bit-identical on every platform.

use core::fmt::Debug;
use core::ops::{Add, AddAssign, Div, DivAssign, Mul, MulAssign, Neg, Sub, SubAssign};

/// A real scalar: `f64` on a PC, `f32` on a microcontroller FPU.
pub trait Real:
    Copy
    + PartialOrd
    + Debug
    + Default
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + AddAssign
    + SubAssign
    + MulAssign
    + DivAssign
    + Send
    + Sync
    + 'static
{
    /// 0.
    const ZERO: Self;
    /// 1.
    const ONE: Self;
    /// Largest finite value.
    const MAX: Self;
    /// Entries of ψ (firing × input) below this are set to zero in the
    /// sliding-mode consequent law: they change nothing, and their products
    /// would be subnormal (slow on x86). 1e-30 in `f64`, 1e-15 in `f32`.
    const TINY_PSI: Self;
    /// Entries of G below this (after a downdate) are set to zero, so that
    /// `G ψ` has no subnormal products: 0 (off) in `f64`, 1e-19 in `f32`.
    const TINY_G: Self;
    /// Conversion from `f64` (rounding for `f32`).
    fn from_f64(x: f64) -> Self;
    /// Conversion to `f64`.
    fn to_f64(self) -> f64;
    /// Square root.
    fn sqrt(self) -> Self;
    /// `e^x`.
    fn exp(self) -> Self;
    /// Natural logarithm.
    fn ln(self) -> Self;
    /// Absolute value.
    fn abs(self) -> Self;
    /// Whether neither NaN nor infinite.
    fn is_finite(self) -> bool;
    /// The larger of two (NaN-ignoring like `f64::max`).
    fn max(self, o: Self) -> Self;
    /// The smaller of two.
    fn min(self, o: Self) -> Self;
    /// Clamp into `[lo, hi]`.
    #[inline]
    fn clamp(self, lo: Self, hi: Self) -> Self {
        self.max(lo).min(hi)
    }
}

/// One impl per float type, each calling its own libm functions.
macro_rules! impl_real {
    ($t:ty, $tiny_psi:expr, $tiny_g:expr, $sqrt:path, $exp:path, $ln:path, $abs:path) => {
        impl Real for $t {
            const ZERO: Self = 0.0;
            const ONE: Self = 1.0;
            const MAX: Self = <$t>::MAX;
            const TINY_PSI: Self = $tiny_psi;
            const TINY_G: Self = $tiny_g;
            #[inline]
            fn from_f64(x: f64) -> Self {
                x as $t
            }
            #[inline]
            fn to_f64(self) -> f64 {
                self as f64
            }
            #[inline]
            fn sqrt(self) -> Self {
                $sqrt(self)
            }
            #[inline]
            fn exp(self) -> Self {
                $exp(self)
            }
            #[inline]
            fn ln(self) -> Self {
                $ln(self)
            }
            #[inline]
            fn abs(self) -> Self {
                $abs(self)
            }
            #[inline]
            fn is_finite(self) -> bool {
                <$t>::is_finite(self)
            }
            // IEEE maxNum/minNum (a NaN operand gives the other). On a CPU
            // without a min/max instruction (a Cortex-M4F) the core
            // methods are a libm call each, so there two comparisons do
            // it, as libm's fmax/fmin do.
            #[inline]
            fn max(self, o: Self) -> Self {
                #[cfg(any(target_arch = "x86_64", target_arch = "aarch64"))]
                return <$t>::max(self, o);
                #[cfg(not(any(target_arch = "x86_64", target_arch = "aarch64")))]
                return if self.is_nan() || self < o { o } else { self };
            }
            #[inline]
            fn min(self, o: Self) -> Self {
                #[cfg(any(target_arch = "x86_64", target_arch = "aarch64"))]
                return <$t>::min(self, o);
                #[cfg(not(any(target_arch = "x86_64", target_arch = "aarch64")))]
                return if self.is_nan() || o < self { o } else { self };
            }
        }
    };
}

impl_real!(f64, 1e-30, 0.0, libm::sqrt, libm::exp, libm::log, libm::fabs);
impl_real!(f32, 1e-15, 1e-19, libm::sqrtf, libm::expf, libm::logf, libm::fabsf);
