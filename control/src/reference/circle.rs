//! Eq. (35) with a constant twist: a circle, or a straight line.

use super::RefSample;
use serde::{Deserialize, Serialize};

/// Eq. (35) with constant `v_r = v`, `omega_r = omega`, starting at
/// `(x0, y0, theta0)` at `t = 0`: a circle of radius `|v/omega|` (or a straight
/// line when `omega = 0`). Valid for every `t`, including `t < 0`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Circle {
    pub x0: f64,
    pub y0: f64,
    pub theta0: f64,
    pub v: f64,
    pub omega: f64,
}

/// `sin(u)/u`, accurate for all `u` (series near 0).
fn sinc(u: f64) -> f64 {
    if u.abs() < 1e-4 {
        let u2 = u * u;
        1.0 - u2 / 6.0 * (1.0 - u2 / 20.0)
    } else {
        u.sin() / u
    }
}

impl Circle {
    /// The paper's scenario reference (section 4): from the origin, heading
    /// +x, `v_r = 8 m/s`, `omega_r = -0.8 rad/s` (clockwise circle of radius
    /// 10 m centred at (0, -10)).
    pub fn paper() -> Self {
        Circle { x0: 0.0, y0: 0.0, theta0: 0.0, v: 8.0, omega: -0.8 }
    }

    /// Exact closed form:
    /// `theta = theta0 + omega t`,
    /// `x = x0 + v t sinc(omega t / 2) cos(theta0 + omega t / 2)`,
    /// `y = y0 + v t sinc(omega t / 2) sin(theta0 + omega t / 2)`
    /// (equal to `(v/omega)(sin theta - sin theta0)` etc., without the
    /// cancellation for small `omega`).
    pub fn sample(&self, t: f64) -> RefSample {
        let half = 0.5 * self.omega * t;
        let chord = self.v * t * sinc(half);
        let mid = self.theta0 + half;
        RefSample {
            x: self.x0 + chord * mid.cos(),
            y: self.y0 + chord * mid.sin(),
            theta: self.theta0 + self.omega * t,
            v: self.v,
            omega: self.omega,
            v_dot: 0.0,
            omega_dot: 0.0,
        }
    }

    /// The reference twist `(v, omega)` at time `t`: [`Circle::sample`]'s (constant).
    pub fn twist(&self, _t: f64) -> (f64, f64) {
        (self.v, self.omega)
    }

    /// Centre of the circle, `None` for a straight line (`omega = 0`).
    pub fn centre(&self) -> Option<(f64, f64)> {
        if self.omega == 0.0 {
            return None;
        }
        let r = self.v / self.omega;
        Some((self.x0 - r * self.theta0.sin(), self.y0 + r * self.theta0.cos()))
    }

    /// Radius `|v / omega|` (infinite for a straight line).
    pub fn radius(&self) -> f64 {
        (self.v / self.omega).abs()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    fn close(a: f64, b: f64, tol: f64) -> bool {
        (a - b).abs() <= tol
    }

    // ----- Circle -----

    #[test]
    fn reference_sinc_is_accurate_across_the_series_switch() {
        for &u in &[0.0, 1e-300, 1e-12, 1e-6, 3e-5, 9.999e-5, 1e-4, 1.0001e-4, 1e-3, 0.5, 3.0, -2e-5, -7.0] {
            let want = if u == 0.0 { 1.0 } else { f64::sin(u) / u };
            assert!(close(sinc(u), want, 2e-16), "sinc({u}) = {} vs {want}", sinc(u));
        }
    }

    fn circles() -> Vec<Circle> {
        vec![
            Circle::paper(),
            Circle { x0: 1.0, y0: -2.0, theta0: 0.7, v: 3.0, omega: 0.4 },
            Circle { x0: -5.0, y0: 4.0, theta0: -2.5, v: -2.0, omega: 1.3 },
            Circle { x0: 0.0, y0: 0.0, theta0: 1.0, v: 5.0, omega: 0.0 },
            Circle { x0: 0.0, y0: 0.0, theta0: 1.0, v: 5.0, omega: 1e-12 },
            Circle { x0: 2.0, y0: 3.0, theta0: 3.0, v: 1.0, omega: 1e-5 },
        ]
    }

    #[test]
    fn reference_circle_satisfies_eq35() {
        let h = 1e-5;
        for c in circles() {
            for k in -20..=60 {
                let t = 0.37 * k as f64;
                let (p, m, s) = (c.sample(t + h), c.sample(t - h), c.sample(t));
                let dx = (p.x - m.x) / (2.0 * h);
                let dy = (p.y - m.y) / (2.0 * h);
                let dth = (p.theta - m.theta) / (2.0 * h);
                assert!(close(dx, s.v * s.theta.cos(), 1e-7), "{c:?} t={t}: x' {dx}");
                assert!(close(dy, s.v * s.theta.sin(), 1e-7), "{c:?} t={t}: y' {dy}");
                assert!(close(dth, s.omega, 1e-7), "{c:?} t={t}: theta' {dth}");
                assert_eq!((s.v, s.omega, s.v_dot, s.omega_dot), (c.v, c.omega, 0.0, 0.0));
            }
            let s0 = c.sample(0.0);
            assert_eq!((s0.x, s0.y, s0.theta), (c.x0, c.y0, c.theta0));
        }
    }

    #[test]
    fn reference_circle_zero_omega_is_a_line_and_tiny_omega_agrees() {
        let line = Circle { x0: 1.0, y0: 2.0, theta0: 0.3, v: 4.0, omega: 0.0 };
        let tiny = Circle { omega: 1e-12, ..line.clone() };
        for k in 0..=100 {
            let t = 0.1 * k as f64;
            let a = line.sample(t);
            assert!(close(a.x, 1.0 + 4.0 * t * 0.3f64.cos(), 1e-12));
            assert!(close(a.y, 2.0 + 4.0 * t * 0.3f64.sin(), 1e-12));
            assert_eq!(a.theta, 0.3);
            let b = tiny.sample(t);
            // Exact deviation of the tiny-omega circle from the line is
            // ~ v omega t^2 / 2 <= 2e-10 * ... m here: well below 1e-12 * scale.
            let tol = 1e-12 * (1.0 + 4.0 * t) + 0.5 * 4.0 * 1e-12 * t * t;
            assert!(close(a.x, b.x, tol) && close(a.y, b.y, tol), "t={t}: {a:?} vs {b:?}");
            assert!(close(a.theta, b.theta, 1e-12 * t + 1e-15));
        }
        assert_eq!(line.centre(), None);
        assert!(line.radius().is_infinite());
    }

    #[test]
    fn reference_circle_small_omega_matches_naive_formula() {
        // Away from the cancellation regime the sinc form equals the textbook one.
        for &w in &[1e-3, 0.1, -0.8, 2.0] {
            let c = Circle { x0: 0.5, y0: -0.5, theta0: 0.9, v: 8.0, omega: w };
            for k in 0..50 {
                let t = 0.2 * k as f64;
                let s = c.sample(t);
                let th = c.theta0 + w * t;
                let x = c.x0 + c.v / w * (th.sin() - c.theta0.sin());
                let y = c.y0 - c.v / w * (th.cos() - c.theta0.cos());
                let tol = 1e-12 * (c.v / w).abs().max(1.0) * 10.0;
                assert!(close(s.x, x, tol) && close(s.y, y, tol), "w={w} t={t}");
            }
        }
    }

    #[test]
    fn reference_paper_circle_centre_and_radius() {
        let c = Circle::paper();
        let (cx, cy) = c.centre().unwrap();
        assert!(close(cx, 0.0, 1e-12) && close(cy, -10.0, 1e-12));
        assert!(close(c.radius(), 10.0, 1e-12));
        for k in 0..=1000 {
            let s = c.sample(0.01 * k as f64);
            let r = s.x.hypot(s.y + 10.0);
            assert!(close(r, 10.0, 1e-10), "t={}: r={r}", 0.01 * k as f64);
        }
        // Clockwise: after a quarter period (t = pi/2 / 0.8) the vehicle is at (10, -10).
        let q = c.sample(PI / 2.0 / 0.8);
        assert!(close(q.x, 10.0, 1e-10) && close(q.y, -10.0, 1e-10));
        assert!(close(q.theta, -PI / 2.0, 1e-12));
    }
}
