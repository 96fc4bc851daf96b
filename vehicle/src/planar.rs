//! The planar vocabulary shared by the plant, the controller and the estimator: the pose of C, the
//! body-frame twist, the two together, and the rotation of a body-frame vector by the heading.
//!
//! Conventions (paper, docs/model.md §1): x_B forward, y_B to the left, yaw counter-clockwise; the
//! twist is `(v, v_lat, omega)`, the body-frame velocity of C and the yaw rate, named as the FMI
//! variables are; `R(theta) = [[c, -s], [s, c]]` takes body-frame vectors to the inertial frame
//! (eq. 4).

use nalgebra::Vector2;
use serde::{Deserialize, Serialize};

/// Inertial position of C (m) and heading theta (rad).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Pose {
    pub x: f64,
    pub y: f64,
    pub theta: f64,
}

/// Body-frame velocity of C (`v` forward, `v_lat` lateral, m/s) and yaw rate `omega` (rad/s).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Twist {
    /// Forward velocity of C, m/s (the `v` of eqs. 19 and 33).
    pub v: f64,
    /// Lateral velocity of C, m/s.
    pub v_lat: f64,
    /// Yaw rate, rad/s.
    pub omega: f64,
}

/// Pose and twist of C at one instant: the state the plant integrates, the controller is fed back
/// and the estimator estimates.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PlanarState {
    pub pose: Pose,
    pub twist: Twist,
}

/// `R(theta) r`: the body-frame vector `r` in the inertial frame (eq. 4), e.g. a lever arm or the
/// velocity of C.
#[inline]
pub fn rotate(theta: f64, r: Vector2<f64>) -> Vector2<f64> {
    let (s, c) = theta.sin_cos();
    Vector2::new(c * r.x - s * r.y, s * r.x + c * r.y)
}

/// `E r` with `E = [[0, -1], [1, 0]]`: `r` turned by +90 degrees (so `d/dtheta R(theta) r` is
/// `E R(theta) r`).
#[inline]
pub fn perp(r: Vector2<f64>) -> Vector2<f64> {
    Vector2::new(-r.y, r.x)
}

impl Pose {
    /// Inertial position of C, m.
    pub fn position(&self) -> Vector2<f64> {
        Vector2::new(self.x, self.y)
    }

    /// Inertial position of the body point at body-frame offset `r` from C, m: `(x, y) + R(theta) r`.
    pub fn point(&self, r: Vector2<f64>) -> Vector2<f64> {
        self.position() + rotate(self.theta, r)
    }

    /// True when every component is finite.
    pub fn is_finite(&self) -> bool {
        self.x.is_finite() && self.y.is_finite() && self.theta.is_finite()
    }
}

impl Twist {
    /// Body-frame velocity of C `(v, v_lat)`, m/s.
    pub fn velocity(&self) -> Vector2<f64> {
        Vector2::new(self.v, self.v_lat)
    }

    /// True when every component is finite.
    pub fn is_finite(&self) -> bool {
        self.v.is_finite() && self.v_lat.is_finite() && self.omega.is_finite()
    }
}

impl PlanarState {
    /// True when every component of the pose and the twist is finite.
    pub fn is_finite(&self) -> bool {
        self.pose.is_finite() && self.twist.is_finite()
    }

    /// Inertial velocity of C, m/s: `R(theta) (v, v_lat)` (eq. 5).
    pub fn inertial_velocity(&self) -> Vector2<f64> {
        rotate(self.pose.theta, self.twist.velocity())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::FRAC_PI_2;

    #[test]
    fn rotation_takes_body_axes_to_the_heading() {
        let r = rotate(FRAC_PI_2, Vector2::new(1.0, 0.5));
        assert!((r.x + 0.5).abs() < 1e-15 && (r.y - 1.0).abs() < 1e-15, "{r:?}");
        assert_eq!(rotate(0.0, Vector2::new(2.0, -3.0)), Vector2::new(2.0, -3.0));
        assert_eq!(perp(Vector2::new(2.0, -3.0)), Vector2::new(3.0, 2.0));
        let pose = Pose { x: 10.0, y: -2.0, theta: FRAC_PI_2 };
        let p = pose.point(Vector2::new(1.0, 0.5));
        assert!((p.x - 9.5).abs() < 1e-14 && (p.y + 1.0).abs() < 1e-14, "{p:?}");
    }

    #[test]
    fn finiteness_covers_every_component() {
        let ok =
            PlanarState { pose: Pose { x: 1.0, y: 2.0, theta: 3.0 }, twist: Twist { v: 4.0, v_lat: 5.0, omega: 6.0 } };
        assert!(ok.is_finite());
        for k in 0..6 {
            let mut s = ok;
            let slot = [
                &mut s.pose.x,
                &mut s.pose.y,
                &mut s.pose.theta,
                &mut s.twist.v,
                &mut s.twist.v_lat,
                &mut s.twist.omega,
            ];
            *slot.into_iter().nth(k).unwrap() = f64::NAN;
            assert!(!s.is_finite(), "component {k}");
        }
        let v = PlanarState { pose: Pose { theta: FRAC_PI_2, ..Pose::default() }, twist: Twist { v: 2.0, ..ok.twist } };
        let w = v.inertial_velocity();
        assert!((w.x + 5.0).abs() < 1e-14 && (w.y - 2.0).abs() < 1e-14, "{w:?}");
    }
}
