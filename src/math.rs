//! Transcendental functions for the simulation core, and the number type of its equations.
//!
//! `f64::sin` and friends call the platform's C library natively and Rust's own port in the browser;
//! they may differ in the last bit. The core uses the `libm` crate's instead ([`DetMath`]), and for
//! the attitude's sines and cosines its own polynomial ([`sin_cos`]), so a scenario gives the same
//! bits natively and in the WASM demo (`sqrt` and the arithmetic operators are exact everywhere).
//!
//! [`Real`] is the number type the closed loop's equations are written over: `f64` for one run,
//! [`lanes::F64x4`] for four samples of a sweep at once.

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
pub mod rng;

pub use rng::SplitMix64;

/// 1/n! for the Taylor polynomials of [`sin_cos_kernel`] (n! is exact in `f64` up to 22!, so each
/// coefficient is the correctly rounded quotient).
const fn inv_factorial(n: u32) -> f64 {
    let mut f = 1.0;
    let mut k = 2;
    while k <= n {
        f *= k as f64;
        k += 1;
    }
    1.0 / f
}

/// sin x and cos x for |x| <= pi/4 by their Taylor polynomials through x^17 and x^16 (the first
/// omitted term is below 1e-18 of the value there), in any number type: the lanes of a sweep's
/// batch evaluate it side by side. Errors stay within about an ulp: `sin x = x + x z S(z)` adds the
/// small correction last, and `cos x = 1 - z/2 + z^2 C(z)` keeps the rounding error of `1 - z/2`
/// (exact by Sterbenz's lemma for w in [1/2, 2]) and adds it back.
#[inline(always)]
pub fn sin_cos_kernel<T: Real>(x: T) -> (T, T) {
    /// S(z): the coefficients of x^17, x^15, ..., x^3, highest first.
    const S: [f64; 8] = [
        inv_factorial(17),
        -inv_factorial(15),
        inv_factorial(13),
        -inv_factorial(11),
        inv_factorial(9),
        -inv_factorial(7),
        inv_factorial(5),
        -inv_factorial(3),
    ];
    /// C(z): the coefficients of x^16, x^14, ..., x^4, highest first.
    const C: [f64; 7] = [
        inv_factorial(16),
        -inv_factorial(14),
        inv_factorial(12),
        -inv_factorial(10),
        inv_factorial(8),
        -inv_factorial(6),
        inv_factorial(4),
    ];
    let z = x * x;
    let mut s = T::splat(S[0]);
    for k in S.iter().skip(1) {
        s = s * z + T::splat(*k);
    }
    // Below 2^-27, x^3/6 is under half an ulp of x: sin x = x (which keeps the sign of -0).
    let sin = T::select(x.abs().lt(T::splat(7.450580596923828e-9)), x, x + x * z * s);
    let mut q = T::splat(C[0]);
    for k in C.iter().skip(1) {
        q = q * z + T::splat(*k);
    }
    let hz = T::splat(0.5) * z;
    let w = T::one() - hz;
    let cos = w + (((T::one() - w) - hz) + z * z * q);
    (sin, cos)
}

/// atan(k/8) for k = 0, 1, ..., 8 as `hi + lo` (to about 1e-33), for [`atan`].
const ATAN_EIGHTHS_HI: [f64; 9] = [
    0.0,
    0.12435499454676144,
    0.24497866312686414,
    0.35877067027057225,
    0.4636476090008061,
    0.5585993153435624,
    0.6435011087932844,
    0.7188299996216245,
    std::f64::consts::FRAC_PI_4,
];
const ATAN_EIGHTHS_LO: [f64; 9] = [
    0.0,
    -3.1253241424539383e-18,
    1.0698755618734451e-17,
    -2.4623815582638635e-17,
    2.2698777452961687e-17,
    -5.4556305485916264e-18,
    1.5834785051444286e-17,
    -2.1478388444456983e-17,
    3.061616997868383e-17,
];

/// atan x, branch-free in any number type (the lanes of a sweep's batch evaluate it side by side;
/// the attitude resolution, eq. 82, takes two per evaluation). |x| > 1 is reflected,
/// `atan x = pi/2 - atan(1/x)`; then `atan b = atan c + atan t` with `c` the nearest eighth and
/// `t = (b - c) / (1 + b c)` (|t| <= 1/16, `b - c` exact by Sterbenz's lemma), except below 3/32,
/// where `c = 0` (so that atan c never cancels most of atan t); atan t by its Taylor polynomial
/// through t^15 (the first omitted term is below 1e-17 of it).
#[inline(always)]
pub fn atan<T: Real>(x: T) -> T {
    /// The coefficients of t^15, t^13, ..., t^3, highest first.
    const P: [f64; 7] = [
        -1.0 / 15.0,
        1.0 / 13.0,
        -1.0 / 11.0,
        1.0 / 9.0,
        -1.0 / 7.0,
        1.0 / 5.0,
        -1.0 / 3.0,
    ];
    const PIO2_HI: f64 = std::f64::consts::FRAC_PI_2;
    const PIO2_LO: f64 = 6.123233995736766e-17;
    const ROUND: f64 = 6755399441055744.0;
    let one = T::one();
    let a = x.abs();
    let reflected = one.lt(a);
    // (1/a only where a lane needs it: the same bits, no division otherwise.)
    let b = if T::all(!reflected) {
        a
    } else {
        T::select(reflected, one / a, a)
    };
    let polynomial = |t: T| {
        let z = t * t;
        let mut p = T::splat(P[0]);
        for coefficient in P.iter().skip(1) {
            p = p * z + T::splat(*coefficient);
        }
        t + t * z * p
    };
    let small = b.lt(T::splat(0.09375));
    let (direct, complement) = if T::all(small) {
        // c = 0 in every lane: t = b, atan c = 0 (what the general branch computes then).
        let atan_b = polynomial(b);
        (atan_b, T::splat(PIO2_HI) + (T::splat(PIO2_LO) - atan_b))
    } else {
        // The nearest eighth, k / 8 (k = 0..=8; NaN stays NaN and looks up entry 0).
        let nearest = (b * T::splat(8.0) + T::splat(ROUND)) - T::splat(ROUND);
        let k = T::select(small, T::zero(), nearest);
        let c = k * T::splat(0.125);
        let atan_t = polynomial((b - c) / (one + b * c));
        let (hi, lo) = (k.lookup(&ATAN_EIGHTHS_HI), k.lookup(&ATAN_EIGHTHS_LO));
        (
            hi + (lo + atan_t),
            (T::splat(PIO2_HI) - hi) + (T::splat(PIO2_LO) - (lo + atan_t)),
        )
    };
    T::select(reflected, complement, direct).copysign(x)
}

/// pi/4, the largest |x| [`sin_cos_kernel`] takes.
pub const FRAC_PI_4: f64 = std::f64::consts::FRAC_PI_4;

/// sin x and cos x: [`sin_cos_kernel`] after a Cody–Waite reduction by pi/2 (pi/2 in three
/// parts of 33, 33 and 53 bits, so that `n` times each of the first two is exact for the
/// |n| < 2^20 allowed here); beyond |x| = 2^19 (far outside any angle of the closed loop) libm's.
/// The closed loop's attitude trigonometry ([`Real::sin_cos`]) uses it, because the lanes of a
/// sweep can evaluate the kernel together and so give the bits of a run.
#[inline]
pub fn sin_cos(x: f64) -> (f64, f64) {
    if x.abs() <= FRAC_PI_4 {
        return sin_cos_kernel(x);
    }
    // (NaN and infinities go to libm too.)
    if x.abs() < 524288.0 {
        return reduced_sin_cos(x);
    }
    x.dsin_cos()
}

/// [`sin_cos`] for pi/4 < |x| < 2^19.
#[inline]
fn reduced_sin_cos(x: f64) -> (f64, f64) {
    // pi/2 = PIO2_1 + PIO2_2 + PIO2_3 to 1e-37 (the first two have 33 significant bits).
    const PIO2_1: f64 = 1.5707963267341256;
    const PIO2_2: f64 = 6.077100506303966e-11;
    const PIO2_3: f64 = 2.0222662487959506e-21;
    // Round to the nearest integer: adding 1.5 * 2^52 leaves no fraction bits.
    const ROUND: f64 = 6755399441055744.0;
    let n = (x * std::f64::consts::FRAC_2_PI + ROUND) - ROUND;
    let r = ((x - n * PIO2_1) - n * PIO2_2) - n * PIO2_3;
    let (s, c) = sin_cos_kernel(r);
    match (n as i64) & 3 {
        0 => (s, c),
        1 => (c, -s),
        2 => (-s, -c),
        _ => (-c, s),
    }
}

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
    /// (sin x, cos x): [`sin_cos`] (not libm's: the lanes evaluate its polynomial together).
    fn sin_cos(self) -> (Self, Self);
    /// cos x.
    fn cos(self) -> Self;
    /// atan x: [`atan`] (not libm's: the lanes evaluate it together).
    fn atan(self) -> Self;
    /// sqrt x (exact everywhere).
    fn sqrt(self) -> Self;
    /// |x|.
    fn abs(self) -> Self;
    /// `f64::max`.
    fn max(self, other: Self) -> Self;
    /// `f64::clamp`.
    fn clamp(self, lo: Self, hi: Self) -> Self;
    /// |self| with the sign of `sign`.
    fn copysign(self, sign: Self) -> Self;
    /// `table[self]` for a whole number `self` (NaN: entry 0; beyond the table: its last entry).
    fn lookup(self, table: &[f64]) -> Self;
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
        sin_cos(self)
    }
    #[inline(always)]
    fn cos(self) -> f64 {
        self.dcos()
    }
    #[inline(always)]
    fn atan(self) -> f64 {
        atan(self)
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
    fn copysign(self, sign: f64) -> f64 {
        f64::copysign(self, sign)
    }
    #[inline(always)]
    fn lookup(self, table: &[f64]) -> f64 {
        table[(self as usize).min(table.len() - 1)]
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

#[cfg(test)]
mod tests {
    use super::*;

    /// Distance in units in the last place between two finite doubles of one sign.
    fn ulps(a: f64, b: f64) -> u64 {
        if a == b {
            return 0;
        }
        assert_eq!(a.is_sign_negative(), b.is_sign_negative(), "{a} vs {b}");
        a.to_bits().abs_diff(b.to_bits())
    }

    /// [`sin_cos`] is faithfully rounded: within one ulp of libm's (itself within an ulp of the
    /// true value; two faithful roundings of one number are at most an ulp apart), over the
    /// kernel's range, the reduced range of any attitude, and far out; exact at 0.
    #[test]
    fn sin_cos_is_within_an_ulp_of_libm() {
        let mut worst = 0;
        // A fixed low-discrepancy walk through each range (no test randomness).
        for (range, n) in [(FRAC_PI_4, 200_000), (4.0, 200_000), (1e4, 100_000)] {
            for k in 0..n {
                let u = (k as f64 * 0.618_033_988_749_894_9).fract() * 2.0 - 1.0;
                let x = u * range;
                let (s, c) = sin_cos(x);
                let (ls, lc) = libm::sincos(x);
                for (mine, theirs) in [(s, ls), (c, lc)] {
                    worst = worst.max(ulps(mine, theirs));
                }
            }
        }
        assert!(worst <= 1, "{worst} ulps from libm");
        // pi/2's three parts add up to it (to 1e-37; checked in f64 as the sum's rounding).
        let (s, c) = sin_cos(std::f64::consts::FRAC_PI_2);
        assert_eq!((s, c), libm::sincos(std::f64::consts::FRAC_PI_2));
        assert_eq!(sin_cos(0.0), (0.0, 1.0));
        assert!(sin_cos(-0.0).0.is_sign_negative());
        assert!(sin_cos(f64::NAN).0.is_nan() && sin_cos(f64::INFINITY).1.is_nan());
        assert_eq!(sin_cos(1e7), libm::sincos(1e7), "far out: libm's");
    }

    /// [`atan`] is faithfully rounded too: within one ulp of libm's, near 0, around every
    /// breakpoint of its reduction, past 1 and far out; odd, exact at 0 and the infinities.
    #[test]
    fn atan_is_within_an_ulp_of_libm() {
        let mut worst = 0;
        for (range, n) in [
            (0.1, 100_000),
            (1.2, 400_000),
            (40.0, 200_000),
            (1e12, 50_000),
        ] {
            for k in 0..n {
                let u = (k as f64 * 0.618_033_988_749_894_9).fract() * 2.0 - 1.0;
                let x = u * range;
                worst = worst.max(ulps(atan(x), libm::atan(x)));
            }
        }
        assert!(worst <= 1, "{worst} ulps from libm");
        for x in [0.5f64, 0.0625, 0.1875, 1.0, 7.0 / 16.0] {
            assert!(ulps(atan(x), libm::atan(x)) <= 1, "{x}");
            assert_eq!(atan(-x), -atan(x));
        }
        assert!(atan(-0.0).is_sign_negative() && atan(0.0) == 0.0);
        assert_eq!(atan(f64::INFINITY), std::f64::consts::FRAC_PI_2);
        assert_eq!(atan(f64::NEG_INFINITY), -std::f64::consts::FRAC_PI_2);
        assert!(atan(f64::NAN).is_nan());
    }
}
