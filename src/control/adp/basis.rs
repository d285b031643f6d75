//! Critic activation functions phi_c(e) (eqs. 36, 75, 89) as sums of sparse monomials.
//!
//! Every basis term depends on at most two error components, so the gradient nabla phi_c is a
//! matrix with at most two non-zeros per row. The critics never form the dense N×6 matrix.

use crate::math::Real;

/// The non-zero entries `(d/de_i, d/de_j)` of each of a basis' N terms' gradients at one error.
pub type Gradients<T, const N: usize> = [(T, T); N];

/// One basis term `e_i^a * e_j^b` (with `b = 0` it depends on `e_i` alone).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Monomial {
    /// Index of the first error component.
    pub i: u8,
    /// Its power (1..=4).
    pub a: u8,
    /// Index of the second error component (ignored when `b = 0`).
    pub j: u8,
    /// Its power (0..=3).
    pub b: u8,
}

impl Monomial {
    /// `e_i^2`.
    pub const fn square(i: u8) -> Self {
        Self {
            i,
            a: 2,
            j: i,
            b: 0,
        }
    }
    /// `e_i * e_j`.
    pub const fn cross(i: u8, j: u8) -> Self {
        Self { i, a: 1, j, b: 1 }
    }
    /// `e_i^a e_j^b`.
    pub const fn new(i: u8, a: u8, j: u8, b: u8) -> Self {
        Self { i, a, j, b }
    }

    /// The value of the term at `e`.
    #[inline]
    pub fn value(&self, e: &[f64; 6]) -> f64 {
        let xi = pow(e[self.i as usize], self.a);
        if self.b == 0 {
            xi
        } else {
            xi * pow(e[self.j as usize], self.b)
        }
    }

    /// The non-zero entries of the term's gradient, `(d/de_i, d/de_j)` (the second is 0 for a
    /// single-variable term), from a table `pw[i][k] = e_i^k` (k = 0..=4) computed once per
    /// evaluation for all terms.
    #[inline(always)]
    pub fn gradient_from_powers<T: Real>(&self, pw: &[[T; 5]; 6]) -> (T, T) {
        let (i, j) = (self.i as usize, self.j as usize);
        let (a, b) = (self.a as usize, self.b as usize);
        if b == 0 {
            (T::splat(a as f64) * pw[i][a - 1], T::zero())
        } else {
            (
                T::splat(a as f64) * pw[i][a - 1] * pw[j][b],
                T::splat(b as f64) * pw[i][a] * pw[j][b - 1],
            )
        }
    }

    /// Human-readable name using the given component names.
    pub fn label(&self, names: &[&str; 6]) -> String {
        let p = |n: &str, k: u8| {
            if k == 1 {
                n.to_string()
            } else {
                format!("{n}^{k}")
            }
        };
        if self.b == 0 {
            p(names[self.i as usize], self.a)
        } else {
            format!(
                "{}·{}",
                p(names[self.i as usize], self.a),
                p(names[self.j as usize], self.b)
            )
        }
    }
}

/// The table `pw[i][k] = e_i^k`, k = 0..=4.
#[inline(always)]
pub fn power_table<T: Real>(e: &[T; 6]) -> [[T; 5]; 6] {
    let mut pw = [[T::one(); 5]; 6];
    for (row, x) in pw.iter_mut().zip(e) {
        row[1] = *x;
        row[2] = *x * *x;
        row[3] = row[2] * *x;
        row[4] = row[2] * row[2];
    }
    pw
}

#[inline]
fn pow(x: f64, k: u8) -> f64 {
    match k {
        0 => 1.0,
        1 => x,
        2 => x * x,
        3 => x * x * x,
        _ => {
            let x2 = x * x;
            x2 * x2
        }
    }
}

/// A critic basis: its terms and the three products of its sparse gradient `nabla phi_c` (N×6, at
/// most two non-zeros per row) that the critic needs.
///
/// `[Monomial; N]` implements it with loops over the terms; [`PositionBasis`] and
/// [`AttitudeBasis`] implement it with the terms fixed at compile time, so that every index and
/// power is a constant and the code is straight-line (the closed loop's hot path).
pub trait Basis<const N: usize> {
    /// The terms.
    fn terms(&self) -> &[Monomial; N];
    /// The non-zero entries `(d/de_i, d/de_j)` of every term's gradient at `e`.
    fn gradients<T: Real>(&self, e: &[T; 6]) -> [(T, T); N];
    /// `nabla phi_c^T w` (a 6-vector) from the gradients.
    fn gradient_transpose_times<T: Real>(&self, grads: &[(T, T); N], w: &[T]) -> [T; 6];
    /// `nabla phi_c v` (an N-vector) from the gradients.
    fn gradient_times<T: Real>(&self, grads: &[(T, T); N], v: &[T; 6]) -> [T; N];
}

impl<const N: usize> Basis<N> for [Monomial; N] {
    fn terms(&self) -> &[Monomial; N] {
        self
    }
    #[inline]
    fn gradients<T: Real>(&self, e: &[T; 6]) -> [(T, T); N] {
        let pw = power_table(e);
        let mut g = [(T::zero(), T::zero()); N];
        for (m, g) in self.iter().zip(g.iter_mut()) {
            *g = m.gradient_from_powers(&pw);
        }
        g
    }
    #[inline]
    fn gradient_transpose_times<T: Real>(&self, grads: &[(T, T); N], w: &[T]) -> [T; 6] {
        let mut out = [T::zero(); 6];
        for ((m, g), wk) in self.iter().zip(grads).zip(w) {
            out[m.i as usize] += *wk * g.0;
            if m.b != 0 {
                out[m.j as usize] += *wk * g.1;
            }
        }
        out
    }
    #[inline]
    fn gradient_times<T: Real>(&self, grads: &[(T, T); N], v: &[T; 6]) -> [T; N] {
        let mut out = [T::zero(); N];
        for ((m, g), o) in self.iter().zip(grads).zip(out.iter_mut()) {
            *o = g.0 * v[m.i as usize];
            if m.b != 0 {
                *o += g.1 * v[m.j as usize];
            }
        }
        out
    }
}

/// Implements [`Basis`] for a unit struct over a `const` term list, unrolled term by term (the
/// list of indices `0..N` is spelled out because `macro_rules!` cannot count).
macro_rules! static_basis {
    ($ty:ident, $terms:ident, $n:expr, [$($k:literal)*]) => {
        impl Basis<$n> for $ty {
            fn terms(&self) -> &[Monomial; $n] {
                &$terms
            }
            #[inline(always)]
            fn gradients<T: Real>(&self, e: &[T; 6]) -> [(T, T); $n] {
                let pw = power_table(e);
                [$({
                    const M: Monomial = $terms[$k];
                    M.gradient_from_powers(&pw)
                }),*]
            }
            #[inline(always)]
            fn gradient_transpose_times<T: Real>(&self, grads: &[(T, T); $n], w: &[T]) -> [T; 6] {
                // One weight per term (a single bounds check for all of them).
                let w = &w[..$n];
                let mut out = [T::zero(); 6];
                $({
                    const M: Monomial = $terms[$k];
                    out[M.i as usize] += w[$k] * grads[$k].0;
                    if M.b != 0 {
                        out[M.j as usize] += w[$k] * grads[$k].1;
                    }
                })*
                out
            }
            #[inline(always)]
            fn gradient_times<T: Real>(&self, grads: &[(T, T); $n], v: &[T; 6]) -> [T; $n] {
                [$({
                    const M: Monomial = $terms[$k];
                    if M.b == 0 {
                        grads[$k].0 * v[M.i as usize]
                    } else {
                        grads[$k].0 * v[M.i as usize] + grads[$k].1 * v[M.j as usize]
                    }
                }),*]
            }
        }
    };
}

/// [`POSITION_BASIS`] as a compile-time [`Basis`].
#[derive(Clone, Copy, Debug, Default)]
pub struct PositionBasis;

/// [`ATTITUDE_BASIS`] as a compile-time [`Basis`].
#[derive(Clone, Copy, Debug, Default)]
pub struct AttitudeBasis;

static_basis!(PositionBasis, POSITION_BASIS, 9, [0 1 2 3 4 5 6 7 8]);
static_basis!(
    AttitudeBasis,
    ATTITUDE_BASIS,
    33,
    [0 1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 29 30 31 32]
);

/// Names of the position error components e_1 (eq. 73).
pub const POSITION_ERROR_NAMES: [&str; 6] = ["ex", "ey", "ez", "evx", "evy", "evz"];
/// Names of the attitude error components e_2 (eq. 87).
pub const ATTITUDE_ERROR_NAMES: [&str; 6] = ["ephi", "etheta", "epsi", "ep", "eq", "er"];

/// The position critic basis (docs/paper.md §4.1, recovered from the printed W_c1):
/// `[ex², ex·evx, ey², ey·evy, ez², ez·evz, evx², evy², evz²]`.
pub const POSITION_BASIS: [Monomial; 9] = [
    Monomial::square(0),
    Monomial::cross(0, 3),
    Monomial::square(1),
    Monomial::cross(1, 4),
    Monomial::square(2),
    Monomial::cross(2, 5),
    Monomial::square(3),
    Monomial::square(4),
    Monomial::square(5),
];

/// The attitude critic basis, 33 terms. The first 12 are those the printed W_c2 fits
/// (docs/paper.md §4.2): `[ephi², ephi·ep, etheta², etheta·eq, epsi², epsi·er, ep², ep·eq, ep·er, eq², eq·er, er²]`.
/// The paper does not print the other 21; ours are the remaining 9 quadratic cross terms (so the
/// first 21 terms span every quadratic form of e_2) and 12 quartic terms that let the value
/// function bend at large errors: the fourth power of each component, the squared products of
/// each angle with its own rate, and each angle cubed times its own rate.
pub const ATTITUDE_BASIS: [Monomial; 33] = [
    // The 12 terms of the printed weights.
    Monomial::square(0),
    Monomial::cross(0, 3),
    Monomial::square(1),
    Monomial::cross(1, 4),
    Monomial::square(2),
    Monomial::cross(2, 5),
    Monomial::square(3),
    Monomial::cross(3, 4),
    Monomial::cross(3, 5),
    Monomial::square(4),
    Monomial::cross(4, 5),
    Monomial::square(5),
    // The remaining quadratic cross terms.
    Monomial::cross(0, 1),
    Monomial::cross(0, 2),
    Monomial::cross(1, 2),
    Monomial::cross(0, 4),
    Monomial::cross(0, 5),
    Monomial::cross(1, 3),
    Monomial::cross(1, 5),
    Monomial::cross(2, 3),
    Monomial::cross(2, 4),
    // Quartic terms.
    Monomial::new(0, 4, 0, 0),
    Monomial::new(1, 4, 1, 0),
    Monomial::new(2, 4, 2, 0),
    Monomial::new(3, 4, 3, 0),
    Monomial::new(4, 4, 4, 0),
    Monomial::new(5, 4, 5, 0),
    Monomial::new(0, 2, 3, 2),
    Monomial::new(1, 2, 4, 2),
    Monomial::new(2, 2, 5, 2),
    Monomial::new(0, 3, 3, 1),
    Monomial::new(1, 3, 4, 1),
    Monomial::new(2, 3, 5, 1),
];

/// The weight vector of a quadratic value function `V = e^T P e` in a basis, for the terms that are
/// quadratic (squares get `P_ii`, cross terms `2 P_ij`); other terms get 0.
pub fn weights_of_quadratic_form<const N: usize>(
    basis: &[Monomial; N],
    p: &[[f64; 6]; 6],
) -> [f64; N] {
    let mut w = [0.0; N];
    for (k, m) in basis.iter().enumerate() {
        let (i, j) = (m.i as usize, m.j as usize);
        w[k] = match (m.a, m.b) {
            (2, 0) => p[i][i],
            (1, 1) => p[i][j] + p[j][i],
            _ => 0.0,
        };
    }
    w
}
/// Largest deviation of the 21 quadratic attitude weights from the Riccati ones, relative to the
/// Riccati weight where it is non-zero and to the geometric mean of the two squares' weights
/// (the scale of a cross term) where the Riccati weight is zero.
pub fn quadratic_deviation(w: &[f64], riccati: &[f64; 33]) -> f64 {
    let square_weight = |i: u8| {
        ATTITUDE_BASIS
            .iter()
            .zip(riccati)
            .find(|(m, _)| m.a == 2 && m.b == 0 && m.i == i)
            .map_or(f64::NAN, |(_, r)| *r)
    };
    ATTITUDE_BASIS
        .iter()
        .zip(riccati)
        .zip(w)
        .filter(|((m, _), _)| m.a + m.b == 2)
        .map(|((m, r), w)| {
            let scale = if *r != 0.0 {
                r.abs()
            } else {
                (square_weight(m.i) * square_weight(m.j)).abs().sqrt()
            };
            (w - r).abs() / scale
        })
        .fold(0.0, f64::max)
}
