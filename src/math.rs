//! Transcendental functions for the simulation core, from the `libm` crate on every target.
//!
//! `f64::sin` and friends call the platform's C library natively and Rust's own port in the browser;
//! they may differ in the last bit. The core uses these instead, so a scenario gives the same bits
//! natively and in the WASM demo (`sqrt` and the arithmetic operators are exact everywhere).

/// Deterministic transcendental functions of `f64`.
pub trait DetMath: Sized {
    /// sin x.
    fn dsin(self) -> Self;
    /// cos x.
    fn dcos(self) -> Self;
    /// (sin x, cos x).
    fn dsin_cos(self) -> (Self, Self);
    /// atan x.
    fn datan(self) -> Self;
    /// atan2(self, x): the angle of the point (x, self).
    fn datan2(self, x: Self) -> Self;
    /// asin x.
    fn dasin(self) -> Self;
    /// e^x.
    fn dexp(self) -> Self;
    /// ln x.
    fn dln(self) -> Self;
}

impl DetMath for f64 {
    #[inline]
    fn dsin(self) -> f64 {
        libm::sin(self)
    }
    #[inline]
    fn dcos(self) -> f64 {
        libm::cos(self)
    }
    #[inline]
    fn dsin_cos(self) -> (f64, f64) {
        libm::sincos(self)
    }
    #[inline]
    fn datan(self) -> f64 {
        libm::atan(self)
    }
    #[inline]
    fn datan2(self, x: f64) -> f64 {
        libm::atan2(self, x)
    }
    #[inline]
    fn dasin(self) -> f64 {
        libm::asin(self)
    }
    #[inline]
    fn dexp(self) -> f64 {
        libm::exp(self)
    }
    #[inline]
    fn dln(self) -> f64 {
        libm::log(self)
    }
}
