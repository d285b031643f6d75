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

pub mod lanes;

use std::fmt::Debug;
use std::ops::{BitAnd, BitOr, Not};

use nalgebra::{ClosedAddAssign, ClosedDivAssign, ClosedMulAssign, ClosedSubAssign};
use std::ops::Neg;

/// The number type of the closed loop's equations: `f64` for one run, [`lanes::F64x4`] for four
/// samples of a sweep at once (one sample per lane).
///
/// Every operation is the IEEE operation of `f64` applied lane by lane, and the transcendental
/// functions are [`DetMath`]'s, so a lane computes the same bits as the `f64` code on that lane's
/// values. Data-dependent choices are [`Real::select`]s on a [`Real::Mask`], so the code has no
/// branch that lanes could disagree on.
pub trait Real:
    nalgebra::Scalar
    + Copy
    + Default
    + Send
    + Sync
    + num_traits::Zero
    + num_traits::One
    + ClosedAddAssign
    + ClosedSubAssign
    + ClosedMulAssign
    + ClosedDivAssign
    + Neg<Output = Self>
{
    /// The result of a comparison: `bool` for `f64`, one flag per lane.
    type Mask: Copy
        + Debug
        + Default
        + PartialEq
        + Send
        + Sync
        + BitAnd<Output = Self::Mask>
        + BitOr<Output = Self::Mask>
        + Not<Output = Self::Mask>;
    /// Every lane equal to `v`.
    fn splat(v: f64) -> Self;
    /// (sin x, cos x).
    fn sin_cos(self) -> (Self, Self);
    /// cos x.
    fn cos(self) -> Self;
    /// atan x.
    fn atan(self) -> Self;
    /// sqrt x (exact everywhere).
    fn sqrt(self) -> Self;
    /// |x|.
    fn abs(self) -> Self;
    /// `f64::max`.
    fn max(self, other: Self) -> Self;
    /// `f64::clamp`.
    fn clamp(self, lo: Self, hi: Self) -> Self;
    /// `self < other`.
    fn lt(self, other: Self) -> Self::Mask;
    /// `self <= other`.
    fn le(self, other: Self) -> Self::Mask;
    /// `self >= other`.
    fn ge(self, other: Self) -> Self::Mask;
    /// `self != other`.
    fn ne(self, other: Self) -> Self::Mask;
    /// Whether every lane of the mask is set.
    fn all(mask: Self::Mask) -> bool;
    /// `if mask { a } else { b }`, lane by lane.
    fn select(mask: Self::Mask, a: Self, b: Self) -> Self;
}

impl Real for f64 {
    type Mask = bool;
    #[inline(always)]
    fn splat(v: f64) -> f64 {
        v
    }
    #[inline(always)]
    fn sin_cos(self) -> (f64, f64) {
        self.dsin_cos()
    }
    #[inline(always)]
    fn cos(self) -> f64 {
        self.dcos()
    }
    #[inline(always)]
    fn atan(self) -> f64 {
        self.datan()
    }
    #[inline(always)]
    fn sqrt(self) -> f64 {
        f64::sqrt(self)
    }
    #[inline(always)]
    fn abs(self) -> f64 {
        f64::abs(self)
    }
    #[inline(always)]
    fn max(self, other: f64) -> f64 {
        f64::max(self, other)
    }
    #[inline(always)]
    fn clamp(self, lo: f64, hi: f64) -> f64 {
        f64::clamp(self, lo, hi)
    }
    #[inline(always)]
    fn lt(self, other: f64) -> bool {
        self < other
    }
    #[inline(always)]
    fn le(self, other: f64) -> bool {
        self <= other
    }
    #[inline(always)]
    fn ge(self, other: f64) -> bool {
        self >= other
    }
    #[inline(always)]
    fn ne(self, other: f64) -> bool {
        self != other
    }
    #[inline(always)]
    fn all(mask: bool) -> bool {
        mask
    }
    #[inline(always)]
    fn select(mask: bool, a: f64, b: f64) -> f64 {
        if mask { a } else { b }
    }
}
