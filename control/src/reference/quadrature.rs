//! The 16-point Gauss-Legendre rule the waypoint path measures its arc length with.

use std::f64::consts::PI;
use std::sync::OnceLock;

pub(super) const GL_N: usize = 16;

/// Nodes on [-1, 1] and weights of the 16-point Gauss-Legendre rule, computed
/// once by Newton iteration on P_16.
pub(super) fn gauss_legendre() -> &'static ([f64; GL_N], [f64; GL_N]) {
    static GL: OnceLock<([f64; GL_N], [f64; GL_N])> = OnceLock::new();
    GL.get_or_init(|| {
        let n = GL_N;
        let mut xs = [0.0; GL_N];
        let mut ws = [0.0; GL_N];
        for i in 0..n {
            let mut x = (PI * (i as f64 + 0.75) / (n as f64 + 0.5)).cos();
            let mut dp = 1.0;
            for _ in 0..100 {
                let (mut p0, mut p1) = (1.0, x);
                for k in 2..=n {
                    let kf = k as f64;
                    let p2 = ((2.0 * kf - 1.0) * x * p1 - (kf - 1.0) * p0) / kf;
                    p0 = p1;
                    p1 = p2;
                }
                dp = n as f64 * (x * p1 - p0) / (x * x - 1.0);
                let dx = p1 / dp;
                x -= dx;
                if dx.abs() < 1e-16 {
                    break;
                }
            }
            xs[i] = x;
            ws[i] = 2.0 / ((1.0 - x * x) * dp * dp);
        }
        (xs, ws)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f64, b: f64, tol: f64) -> bool {
        (a - b).abs() <= tol
    }

    // ----- quadrature -----

    #[test]
    fn reference_gauss_legendre_is_exact_to_degree_31() {
        let (xs, ws) = gauss_legendre();
        for deg in 0..=31 {
            let num: f64 = xs.iter().zip(ws).map(|(x, w)| w * x.powi(deg)).sum();
            let exact = if deg % 2 == 1 { 0.0 } else { 2.0 / (deg as f64 + 1.0) };
            assert!(close(num, exact, 1e-14), "degree {deg}: {num} vs {exact}");
        }
    }
}
