//! Four `f64` lanes: four samples of a sweep flown by one instruction stream (`quadsim sweep`'s
//! batches, src/sim/batch.rs).
//!
//! Each operation is the `f64` operation applied to every lane, written as a loop over the four
//! lanes that the compiler turns into vector instructions (two SSE2 instructions, or one AVX
//! instruction where the batch runs in an AVX2 build of its step). No fused multiply-add, no
//! reassociation: a lane gives the bits of the scalar code. The transcendental functions call
//! libm once per lane, like the scalar code.

use std::ops::{
    Add, AddAssign, BitAnd, BitOr, Div, DivAssign, Mul, MulAssign, Neg, Not, Sub, SubAssign,
};

use super::{DetMath, Real};

/// Number of lanes.
pub const LANES: usize = 4;

/// Four `f64` lanes.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
#[repr(C, align(32))]
pub struct F64x4(pub [f64; LANES]);

/// Four comparison flags.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub struct Mask4(pub [bool; LANES]);

impl F64x4 {
    /// The lanes from a function of the lane index.
    #[inline(always)]
    pub fn from_fn(f: impl FnMut(usize) -> f64) -> Self {
        Self(std::array::from_fn(f))
    }

    /// Lane `i`.
    #[inline(always)]
    pub fn lane(self, i: usize) -> f64 {
        self.0[i]
    }

    #[inline(always)]
    fn map(self, f: impl Fn(f64) -> f64) -> Self {
        Self([f(self.0[0]), f(self.0[1]), f(self.0[2]), f(self.0[3])])
    }

    #[inline(always)]
    fn zip(self, o: Self, f: impl Fn(f64, f64) -> f64) -> Self {
        Self([
            f(self.0[0], o.0[0]),
            f(self.0[1], o.0[1]),
            f(self.0[2], o.0[2]),
            f(self.0[3], o.0[3]),
        ])
    }

    #[inline(always)]
    fn compare(self, o: Self, f: impl Fn(f64, f64) -> bool) -> Mask4 {
        Mask4([
            f(self.0[0], o.0[0]),
            f(self.0[1], o.0[1]),
            f(self.0[2], o.0[2]),
            f(self.0[3], o.0[3]),
        ])
    }
}

macro_rules! lane_op {
    ($trait:ident, $method:ident, $assign:ident, $assign_method:ident, $op:tt) => {
        impl $trait for F64x4 {
            type Output = F64x4;
            #[inline(always)]
            fn $method(self, o: F64x4) -> F64x4 {
                self.zip(o, |a, b| a $op b)
            }
        }
        impl $assign for F64x4 {
            #[inline(always)]
            fn $assign_method(&mut self, o: F64x4) {
                *self = self.zip(o, |a, b| a $op b);
            }
        }
    };
}

lane_op!(Add, add, AddAssign, add_assign, +);
lane_op!(Sub, sub, SubAssign, sub_assign, -);
lane_op!(Mul, mul, MulAssign, mul_assign, *);
lane_op!(Div, div, DivAssign, div_assign, /);

impl Neg for F64x4 {
    type Output = F64x4;
    #[inline(always)]
    fn neg(self) -> F64x4 {
        self.map(|a| -a)
    }
}

impl num_traits::Zero for F64x4 {
    #[inline(always)]
    fn zero() -> Self {
        Self([0.0; LANES])
    }
    #[inline(always)]
    fn is_zero(&self) -> bool {
        self.0.iter().all(|v| *v == 0.0)
    }
}

impl num_traits::One for F64x4 {
    #[inline(always)]
    fn one() -> Self {
        Self([1.0; LANES])
    }
}

impl BitAnd for Mask4 {
    type Output = Mask4;
    #[inline(always)]
    fn bitand(self, o: Mask4) -> Mask4 {
        let (a, b) = (self.0, o.0);
        Mask4([a[0] & b[0], a[1] & b[1], a[2] & b[2], a[3] & b[3]])
    }
}

impl BitOr for Mask4 {
    type Output = Mask4;
    #[inline(always)]
    fn bitor(self, o: Mask4) -> Mask4 {
        let (a, b) = (self.0, o.0);
        Mask4([a[0] | b[0], a[1] | b[1], a[2] | b[2], a[3] | b[3]])
    }
}

impl Not for Mask4 {
    type Output = Mask4;
    #[inline(always)]
    fn not(self) -> Mask4 {
        Mask4([!self.0[0], !self.0[1], !self.0[2], !self.0[3]])
    }
}

impl Real for F64x4 {
    type Mask = Mask4;
    #[inline(always)]
    fn splat(v: f64) -> Self {
        Self([v; LANES])
    }
    #[inline(always)]
    fn sin_cos(self) -> (Self, Self) {
        let small = self.0.iter().all(|x| x.abs() <= super::FRAC_PI_4);
        if small {
            // The kernel in every lane at once: what `super::sin_cos` computes for each.
            super::sin_cos_kernel(self)
        } else {
            let [a, b, c, d] = self.0.map(super::sin_cos);
            (Self([a.0, b.0, c.0, d.0]), Self([a.1, b.1, c.1, d.1]))
        }
    }
    #[inline(always)]
    fn cos(self) -> Self {
        let [a, b, c, d] = self.0;
        Self([a.dcos(), b.dcos(), c.dcos(), d.dcos()])
    }
    #[inline(always)]
    fn atan(self) -> Self {
        super::atan(self)
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        self.map(f64::sqrt)
    }
    #[inline(always)]
    fn abs(self) -> Self {
        self.map(f64::abs)
    }
    #[inline(always)]
    fn max(self, o: Self) -> Self {
        self.zip(o, f64::max)
    }
    #[inline(always)]
    fn clamp(self, lo: Self, hi: Self) -> Self {
        let (x, l, h) = (self.0, lo.0, hi.0);
        Self([
            x[0].clamp(l[0], h[0]),
            x[1].clamp(l[1], h[1]),
            x[2].clamp(l[2], h[2]),
            x[3].clamp(l[3], h[3]),
        ])
    }
    #[inline(always)]
    fn copysign(self, sign: Self) -> Self {
        self.zip(sign, f64::copysign)
    }
    #[inline(always)]
    fn lookup(self, table: &[f64]) -> Self {
        let [a, b, c, d] = self.0.map(|k| table[(k as usize).min(table.len() - 1)]);
        Self([a, b, c, d])
    }
    #[inline(always)]
    fn lt(self, o: Self) -> Mask4 {
        self.compare(o, |a, b| a < b)
    }
    #[inline(always)]
    fn le(self, o: Self) -> Mask4 {
        self.compare(o, |a, b| a <= b)
    }
    #[inline(always)]
    fn ge(self, o: Self) -> Mask4 {
        self.compare(o, |a, b| a >= b)
    }
    #[inline(always)]
    fn ne(self, o: Self) -> Mask4 {
        self.compare(o, |a, b| a != b)
    }
    #[inline(always)]
    fn all(mask: Mask4) -> bool {
        mask.0.iter().all(|b| *b)
    }
    #[inline(always)]
    fn select(mask: Mask4, a: Self, b: Self) -> Self {
        let (m, a, b) = (mask.0, a.0, b.0);
        let pick = |k: usize| if m[k] { a[k] } else { b[k] };
        Self([pick(0), pick(1), pick(2), pick(3)])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every operation of a lane equals the `f64` operation on that lane's values, bit for bit,
    /// including signed zeros, infinities and NaN.
    #[test]
    fn each_lane_computes_the_bits_of_the_scalar_operation() {
        let a = F64x4([1.5, -0.0, f64::INFINITY, 1e-310]);
        let b = F64x4([-2.25, 0.0, 3.0, f64::NAN]);
        let same = |v: F64x4, f: &dyn Fn(usize) -> f64| {
            for i in 0..LANES {
                assert_eq!(v.0[i].to_bits(), f(i).to_bits(), "lane {i}");
            }
        };
        same(a + b, &|i| a.0[i] + b.0[i]);
        same(a - b, &|i| a.0[i] - b.0[i]);
        same(a * b, &|i| a.0[i] * b.0[i]);
        same(a / b, &|i| a.0[i] / b.0[i]);
        same(-a, &|i| -a.0[i]);
        same(Real::sqrt(a), &|i| a.0[i].sqrt());
        same(Real::atan(a), &|i| crate::math::atan(a.0[i]));
        same(Real::sin_cos(a).0, &|i| crate::math::sin_cos(a.0[i]).0);
        same(Real::sin_cos(a).1, &|i| crate::math::sin_cos(a.0[i]).1);
        // Every lane on the kernels' short paths (no reduction, no eighth).
        let near_zero = F64x4([0.01, -0.05, 20.0, -0.0]);
        same(Real::atan(near_zero), &|i| {
            crate::math::atan(near_zero.0[i])
        });
        same(Real::sin_cos(near_zero).0, &|i| {
            crate::math::sin_cos(near_zero.0[i]).0
        });
        let small = F64x4([0.5, -0.0, -0.78, 1e-300]);
        same(Real::atan(small), &|i| crate::math::atan(small.0[i]));
        same(Real::sin_cos(small).0, &|i| {
            crate::math::sin_cos(small.0[i]).0
        });
        same(Real::sin_cos(small).1, &|i| {
            crate::math::sin_cos(small.0[i]).1
        });
        same(Real::max(a, b), &|i| a.0[i].max(b.0[i]));
        let lo = F64x4::splat(-1.0);
        let hi = F64x4::splat(1.0);
        same(Real::clamp(a, lo, hi), &|i| a.0[i].clamp(-1.0, 1.0));
        let m = Real::lt(a, b);
        same(F64x4::select(m, a, b), &|i| {
            if a.0[i] < b.0[i] { a.0[i] } else { b.0[i] }
        });
    }
}
