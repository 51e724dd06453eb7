//! Elementary functions of the loop, the same bits with and without `std`.
//!
//! `sin`, `cos` and `tanh` are the crate's own (`lane::sine`, `lane::tanh`: FreeBSD msun's and
//! Cephes' algorithms over exact operations only), not the platform's: the std build (glibc's
//! libm) and the no_std build (the libm crate) gave different bits, and a batch lane must equal
//! its single run. `sqrt` and `round` are exact in IEEE 754 (correctly rounded, resp. exact), so
//! the platform's and libm's agree and stay.

/// sin x within 1 ulp (T-eq. 56).
#[inline(always)]
pub fn sin(x: f64) -> f64 {
    crate::lane::sin(x)
}

/// cos x within 1 ulp (T-eq. 56).
#[inline(always)]
pub fn cos(x: f64) -> f64 {
    crate::lane::cos(x)
}

/// tanh x (T-eq. 57).
#[inline(always)]
pub fn tanh(x: f64) -> f64 {
    crate::lane::tanh(x)
}

#[cfg(feature = "std")]
#[inline(always)]
pub fn sqrt(x: f64) -> f64 {
    x.sqrt()
}
#[cfg(not(feature = "std"))]
#[inline(always)]
pub fn sqrt(x: f64) -> f64 {
    libm::sqrt(x)
}

#[cfg(feature = "std")]
#[inline(always)]
pub fn round(x: f64) -> f64 {
    x.round()
}
#[cfg(not(feature = "std"))]
#[inline(always)]
pub fn round(x: f64) -> f64 {
    libm::round(x)
}
