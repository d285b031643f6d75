//! Solutions computed independently of the library, for tests to compare its results against.

/// Stabilising solution `[p11, p12, p22]` of the 2x2 Riccati equation of
/// `e' = [0 1; 0 -a] e + [0; b] u`, cost `q_pos e1² + q_rate e2² + r u²`, by Newton-Kleinman:
/// each step solves a Lyapunov equation by vectorisation.
pub fn kleinman(a: f64, b: f64, q_pos: f64, q_rate: f64, r: f64) -> [f64; 3] {
    use nalgebra::{Matrix2, Matrix4, RowVector2, Vector2, Vector4};
    let am = Matrix2::new(0.0, 1.0, 0.0, -a);
    let bm = Vector2::new(0.0, b);
    let q = Matrix2::new(q_pos, 0.0, 0.0, q_rate);
    // u = -(e1 + e2) / b stabilises.
    let mut k = RowVector2::new(1.0 / b, 1.0 / b);
    let mut p = Matrix2::zeros();
    for _ in 0..60 {
        let ac = am - bm * k;
        let rhs = -(q + k.transpose() * r * k);
        let i2 = Matrix2::identity();
        let l: Matrix4<f64> = i2.kronecker(&ac.transpose()) + ac.transpose().kronecker(&i2);
        let v = Vector4::new(rhs[(0, 0)], rhs[(1, 0)], rhs[(0, 1)], rhs[(1, 1)]);
        let sol = l.lu().solve(&v).expect("Lyapunov equation solvable");
        p = Matrix2::new(sol[0], sol[2], sol[1], sol[3]);
        k = (bm.transpose() * p) / r;
    }
    [p[(0, 0)], p[(0, 1)], p[(1, 1)]]
}
