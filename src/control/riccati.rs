//! Riccati solutions of the linearised error systems: the weights an exact critic converges to.
//!
//! Both subsystems' error dynamics linearise to three decoupled axes of the form
//! `e_pos' = e_rate`, `e_rate' = -a e_rate + b u`, with cost `q_pos e_pos² + q_rate e_rate² + r u²`.
//! For the position subsystem this is exact (a = k/m, b = 1/m); for the attitude subsystem it is the
//! small-angle linearisation (a = 0, b = 1/I).

/// The stabilising solution `P = [[p11, p12], [p12, p22]]` of the 2×2 continuous algebraic Riccati
/// equation `A^T P + P A - P B r^-1 B^T P + Q = 0` with `A = [[0, 1], [0, -a]]`, `B = [0, b]^T`,
/// `Q = diag(q_pos, q_rate)`. Closed form; returns `None` for non-positive weights or gain.
pub fn axis_care(a: f64, b: f64, q_pos: f64, q_rate: f64, r: f64) -> Option<[f64; 3]> {
    if !(q_pos > 0.0 && q_rate >= 0.0 && r > 0.0 && b != 0.0 && a.is_finite()) {
        return None;
    }
    let s = b * b / r;
    // (1,1): q_pos - s p12² = 0.
    let p12 = (q_pos / s).sqrt();
    // (2,2): 2 p12 - 2 a p22 - s p22² + q_rate = 0, positive root.
    let p22 = (-a + (a * a + s * (2.0 * p12 + q_rate)).sqrt()) / s;
    // (1,2): p11 - a p12 - s p12 p22 = 0.
    let p11 = a * p12 + s * p12 * p22;
    Some([p11, p12, p22])
}

/// The 6×6 block-diagonal-by-axis Riccati matrix P of an error `e = [pos(3), rate(3)]` whose axes obey
/// [`axis_care`], with `q = diag(Q)` and `r = diag(R)`.
pub fn error_riccati(
    a: [f64; 3],
    b: [f64; 3],
    q: &[f64; 6],
    r: &[f64; 3],
) -> Option<[[f64; 6]; 6]> {
    let mut p = [[0.0; 6]; 6];
    for axis in 0..3 {
        let [p11, p12, p22] = axis_care(a[axis], b[axis], q[axis], q[axis + 3], r[axis])?;
        p[axis][axis] = p11;
        p[axis][axis + 3] = p12;
        p[axis + 3][axis] = p12;
        p[axis + 3][axis + 3] = p22;
    }
    Some(p)
}
