//! The critic network of a subsystem: approximate optimal feedback input (eqs. 42, 75, 89) and the
//! weight-update law with the stabilising switch (eqs. 45–46, 76, 90).
//!
//! Both subsystems have the input matrix `g = [0_3; G]` with `G` diagonal (`G = I/m` for position,
//! `G = I^-1` for attitude), so `g^T v = G v[3..6]` and `Xi = g R^-1 g^T` only touches the rate rows.

use super::basis::{Basis, Monomial};
use crate::math::Real;

/// Eq. 42 (75, 89): `U_E = -1/2 R^-1 g^T nabla phi_c^T W` over a basis, for the input matrix's
/// diagonal `input_gain` (G) and R's diagonal `r`, in any number type (the lanes of a sweep's
/// batch run it too).
#[inline(always)]
pub fn feedback_input<T: Real, const N: usize>(
    basis: &impl Basis<N>,
    e: &[T; 6],
    w: &[T],
    input_gain: &[T; 3],
    r: &[T; 3],
) -> [T; 3] {
    feedback_with_gradients(basis, e, w, input_gain, r).0
}

/// [`feedback_input`] and the basis gradients' non-zero entries at `e` it was computed from (what
/// the HJB residual and the learning law need too: [`residual_given`]).
#[inline(always)]
pub fn feedback_with_gradients<T: Real, const N: usize>(
    basis: &impl Basis<N>,
    e: &[T; 6],
    w: &[T],
    input_gain: &[T; 3],
    r: &[T; 3],
) -> ([T; 3], [(T, T); N]) {
    let grads = basis.gradients(e);
    let grad = basis.gradient_transpose_times(&grads, w);
    let mut u = [T::zero(); 3];
    for k in 0..3 {
        u[k] = T::splat(-0.5) * input_gain[k] * grad[k + 3] / r[k];
    }
    (u, grads)
}

/// The numbers of a critic that its feedback and HJB residual read, in any number type.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CriticNumbers<T: Real = f64> {
    /// Diagonal of G (the rate rows of the input matrix g).
    pub input_gain: [T; 3],
    /// Diagonal of R.
    pub r: [T; 3],
    /// Diagonal of Q.
    pub q: [T; 6],
    /// alpha_3 of the stabilising switch (eq. 46).
    pub alpha_3: T,
}

/// What [`residual_given`] computes besides the residual's inputs.
#[derive(Clone, Copy, Debug)]
pub struct CriticResidual<T: Real, const N: usize> {
    /// `sigma = nabla phi_c (f_e + g U_E)`.
    pub sigma: [T; N],
    /// `Xi nabla J = g R^-1 g^T e` (rate rows only).
    pub xi_grad_j: [T; 6],
    /// The HJB residual e_c (eq. 43).
    pub hjb_residual: T,
    /// The stabilising switch Pi (eq. 46).
    pub pi: T::Mask,
}

/// A critic's HJB residual `e_c = e^T Q e + W^T sigma + U_E^T R U_E` (eq. 43) with
/// `sigma = nabla phi_c (f_e + g U_E)`, and the stabilising switch: Pi = 0 iff
/// `nabla J^T (f_e + g U_E) + alpha_3 nabla J^T g g^T nabla J < 0` with `J = 1/2 e^T e` (eq. 46), at
/// error `e` with nominal drift `f_e` (eq. 27), from the feedback U_E (eq. 42) and the basis
/// gradients that [`feedback_with_gradients`] gave at `e`. In any number type (a sweep's lanes
/// compute the residuals of their recorded steps with it).
#[inline(always)]
pub fn residual_given<T: Real, const N: usize>(
    basis: &impl Basis<N>,
    grads: &[(T, T); N],
    u: &[T; 3],
    e: &[T; 6],
    f_e: &[T; 6],
    w: &[T],
    c: &CriticNumbers<T>,
) -> CriticResidual<T, N> {
    // Nominal closed-loop error rate f_e + g U_E.
    let mut e_dot = *f_e;
    for k in 0..3 {
        e_dot[k + 3] += c.input_gain[k] * u[k];
    }
    // Xi nabla J = g R^-1 g^T e (rate rows only).
    let mut xi_grad_j = [T::zero(); 6];
    let mut gt_grad_j_sq = T::zero();
    for k in 0..3 {
        let gk = c.input_gain[k];
        xi_grad_j[k + 3] = gk * gk * e[k + 3] / c.r[k];
        gt_grad_j_sq += (gk * e[k + 3]) * (gk * e[k + 3]);
    }
    let mut state_cost = T::zero();
    let mut input_cost = T::zero();
    let mut lyapunov_rate = T::zero();
    for k in 0..6 {
        state_cost += c.q[k] * e[k] * e[k];
        lyapunov_rate += e[k] * e_dot[k];
    }
    for k in 0..3 {
        input_cost += c.r[k] * u[k] * u[k];
    }
    let pi = (lyapunov_rate + c.alpha_3 * gt_grad_j_sq).ge(T::zero());
    let sigma = basis.gradient_times(grads, &e_dot);
    let mut w_sigma = T::zero();
    for (s, wk) in sigma.iter().zip(w) {
        w_sigma += *wk * *s;
    }
    CriticResidual {
        sigma,
        xi_grad_j,
        hjb_residual: state_cost + w_sigma + input_cost,
        pi,
    }
}

/// Settings of one critic.
#[derive(Clone, Debug, PartialEq)]
pub struct CriticSettings<const N: usize> {
    /// The activation functions phi_c.
    pub basis: [Monomial; N],
    /// Diagonal of Q (state cost).
    pub q: [f64; 6],
    /// Diagonal of R (input cost).
    pub r: [f64; 3],
    /// Diagonal of G (the rate rows of the input matrix g).
    pub input_gain: [f64; 3],
    /// Learning rate alpha_i1 of the gradient term.
    pub alpha_1: f64,
    /// Learning rate alpha_i2 of the stabilising term.
    pub alpha_2: f64,
    /// alpha_3 of the stabilising switch (eq. 46).
    pub alpha_3: f64,
    /// Projection floor: a weight at or below it may not decrease further (None: no projection).
    pub weight_floor: Option<f64>,
    /// Per-term learning-rate scale `d_k^2` of the rate-scaled basis (see
    /// [`regressor_scales`]); all 1 for the paper's law.
    pub term_rate: [f64; N],
}

/// The scales `d_k = s_i^a s_j^b` of the basis terms `e_i^a e_j^b` when the error components are
/// scaled as `e_i -> s_i e_i = e_i / e_ref,i` (not in the paper).
///
/// The critic `V = W^T phi(e)` written over the scaled error is `V = W~^T phi(S e)` with
/// `W_k = d_k W~_k`. The paper's law (eq. 45) applied to `W~` is, in the paper's monomials,
/// `W_k' = d_k^2 (paper's right-hand side, with sigma^T sigma -> sum_k d_k^2 sigma_k^2 in the
/// normalisation)`: a per-term learning rate. Scaling each error by its typical magnitude brings
/// the regressor to `|sigma~| ~ 1`, where the normalisation `(1 + sigma~^T sigma~)^2` works as
/// designed, and balances terms whose regressors differ by orders of magnitude (the attitude critic's
/// angle² and rate² terms). The weights, the value function, the feedback and the HJB residual stay
/// in the paper's monomials.
pub fn regressor_scales<const N: usize>(
    basis: &[Monomial; N],
    error_reference: Option<&[f64; 6]>,
) -> [f64; N] {
    let mut d = [1.0; N];
    let Some(e_ref) = error_reference else {
        return d;
    };
    // Only the quadratic terms are rescaled: the higher-order terms keep the paper's rate, so they
    // cannot soak up the quadratic part along the near-collinear pairs (e_i^2, e_i^4) of small errors.
    for (m, dk) in basis
        .iter()
        .zip(d.iter_mut())
        .filter(|(m, _)| m.a + m.b == 2)
    {
        let s_i = 1.0 / e_ref[m.i as usize];
        let s_j = 1.0 / e_ref[m.j as usize];
        *dk = s_i.powi(m.a as i32) * if m.b == 0 { 1.0 } else { s_j.powi(m.b as i32) };
    }
    d
}

/// What a critic computes at one instant.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct CriticEvaluation {
    /// The approximate optimal feedback input U_E (eq. 42).
    pub feedback: [f64; 3],
    /// The HJB residual e_c (eq. 43).
    pub hjb_residual: f64,
    /// The stabilising switch Pi (eq. 46).
    pub pi: bool,
}

impl<const N: usize> CriticSettings<N> {
    /// Eq. 42 (75, 89): `U_E = -1/2 R^-1 g^T nabla phi_c^T W`, over a given basis.
    #[inline(always)]
    pub fn feedback_input_in(&self, basis: &impl Basis<N>, e: &[f64; 6], w: &[f64]) -> [f64; 3] {
        feedback_input(basis, e, w, &self.input_gain, &self.r)
    }

    /// Evaluates the critic at error `e` with drift `f_e` of the nominal error system (eq. 27), and
    /// writes the weight derivative of eq. 45 (76, 90) into `w_dot` when `learn` is set:
    ///
    /// `W_dot = -alpha_1 sigma / (sigma^T sigma + 1)^2 e_c + alpha_2 / 2 Pi nabla phi_c Xi nabla J`
    /// (with [`CriticSettings::term_rate`] not all 1, each term's rate is scaled by `d_k^2` and
    /// `sigma^T sigma` becomes `sum d_k^2 sigma_k^2`: see [`regressor_scales`]),
    /// with `sigma = nabla phi_c (f_e + g U_E)`, `e_c = e^T Q e + W^T sigma + U_E^T R U_E` (which equals
    /// eq. 43), `J = 1/2 e^T e` so `nabla J = e`, and Pi = 0 iff
    /// `nabla J^T (f_e + g U_E) + alpha_3 nabla J^T g g^T nabla J < 0`.
    ///
    /// The gradient rows of the basis are computed once, sparsely (two entries per term).
    #[inline]
    pub fn evaluate(
        &self,
        e: &[f64; 6],
        f_e: &[f64; 6],
        w: &[f64],
        learn: bool,
        w_dot: &mut [f64],
    ) -> CriticEvaluation {
        self.evaluate_with(e, f_e, w, learn, true, w_dot)
    }

    /// [`CriticSettings::evaluate`]; with `residual` false and `learn` false only the feedback input is
    /// computed (the HJB residual and Pi are reported as 0).
    #[inline]
    pub fn evaluate_with(
        &self,
        e: &[f64; 6],
        f_e: &[f64; 6],
        w: &[f64],
        learn: bool,
        residual: bool,
        w_dot: &mut [f64],
    ) -> CriticEvaluation {
        self.evaluate_in(&self.basis, e, f_e, w, learn, residual, w_dot)
    }

    /// [`CriticSettings::evaluate_with`] over a given basis (the `const` bases unroll). With
    /// `learn` and `residual` both false, `f_e` is not read.
    #[inline(always)]
    pub fn evaluate_in(
        &self,
        basis: &impl Basis<N>,
        e: &[f64; 6],
        f_e: &[f64; 6],
        w: &[f64],
        learn: bool,
        residual: bool,
        w_dot: &mut [f64],
    ) -> CriticEvaluation {
        if !learn && !residual {
            w_dot.iter_mut().for_each(|d| *d = 0.0);
            return CriticEvaluation {
                feedback: self.feedback_input_in(basis, e, w),
                hjb_residual: 0.0,
                pi: false,
            };
        }
        let (u, grads) = feedback_with_gradients(basis, e, w, &self.input_gain, &self.r);
        self.evaluate_from(basis, grads, u, e, f_e, w, learn, w_dot)
    }

    /// The HJB residual, the switch and (with `learn`) the weight derivative of
    /// [`CriticSettings::evaluate_in`], from the feedback `u` and the gradients `grads` that
    /// [`feedback_with_gradients`] gave at `e` (the controller computed them for its input).
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    pub fn evaluate_from(
        &self,
        basis: &impl Basis<N>,
        grads: [(f64, f64); N],
        u: [f64; 3],
        e: &[f64; 6],
        f_e: &[f64; 6],
        w: &[f64],
        learn: bool,
        w_dot: &mut [f64],
    ) -> CriticEvaluation {
        let r = residual_given(
            basis,
            &grads,
            &u,
            e,
            f_e,
            w,
            &CriticNumbers {
                input_gain: self.input_gain,
                r: self.r,
                q: self.q,
                alpha_3: self.alpha_3,
            },
        );
        let CriticResidual {
            sigma,
            xi_grad_j,
            hjb_residual,
            pi,
        } = r;
        // |d sigma|^2 = sum d_k^2 sigma_k^2 (d_k = 1 for the paper's law).
        let mut sigma_sq = 0.0;
        for (s, r) in sigma.iter().zip(&self.term_rate) {
            sigma_sq += r * s * s;
        }

        if learn {
            let norm = sigma_sq + 1.0;
            let gain = self.alpha_1 * hjb_residual / (norm * norm);
            // The stabilising term alpha_2 / 2 Pi nabla phi_c Xi nabla J.
            let floor = self.weight_floor.unwrap_or(f64::NEG_INFINITY);
            // The projection: a weight at the floor may not decrease further.
            let project = |v: f64, wk: f64| if wk <= floor && v < 0.0 { 0.0 } else { v };
            if pi {
                let stab = 0.5 * self.alpha_2;
                let phi_xi = basis.gradient_times(&grads, &xi_grad_j);
                for ((((s, p), wk), r), d) in sigma
                    .iter()
                    .zip(&phi_xi)
                    .zip(w)
                    .zip(&self.term_rate)
                    .zip(w_dot.iter_mut())
                {
                    *d = project(r * (-gain * s + stab * p), *wk);
                }
            } else {
                for (((s, wk), r), d) in sigma
                    .iter()
                    .zip(w)
                    .zip(&self.term_rate)
                    .zip(w_dot.iter_mut())
                {
                    *d = project(r * (-gain * s), *wk);
                }
            }
        } else {
            w_dot.iter_mut().for_each(|d| *d = 0.0);
        }
        CriticEvaluation {
            feedback: u,
            hjb_residual,
            pi,
        }
    }
}
