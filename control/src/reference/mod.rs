//! Reference motions for trajectory tracking (eq. 35 of the paper).
//!
//! A reference gives, at time `t`, the reference pose `(x_r, y_r, theta_r)`,
//! the reference twist `(v_r, omega_r)` and the twist's time derivatives.
//! Kinematics (eq. 35): `x' = v cos(theta)`, `y' = v sin(theta)`,
//! `theta' = omega` (omega > 0 counter-clockwise). SI units throughout.
//!
//! * [`Circle`]: constant `v_r`, `omega_r`, closed form (a straight line when
//!   `omega_r = 0`, with no cancellation for `omega_r -> 0`).
//! * [`WaypointPath`]: straight edges between waypoints joined by turns whose
//!   curvature rises and falls smoothly (smallest radius `turn_radius`),
//!   driven along its arc length with a trapezoidal (or triangular) speed
//!   profile, from rest to rest.
//!
//! Both `sample` functions are pure functions of `t`, allocation-free, and
//! cheap (the waypoint lookup is a binary search plus, inside a turn, one
//! 16-node Gauss-Legendre quadrature of the tangent).

use serde::{Deserialize, Serialize};

mod circle;
mod parse;
mod path;
mod profile;
mod quadrature;

pub use circle::Circle;
pub use parse::parse_points;
pub use path::{PathPoint, WaypointPath, WaypointPathSpec, DEFAULT_TURN_RADIUS, MAX_DEFLECTION, MIN_WAYPOINT_SPACING};

/// The reference at one instant. `Default` is all zeros.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct RefSample {
    /// Reference position, m.
    pub x: f64,
    /// Reference position, m.
    pub y: f64,
    /// Reference heading, rad, continuous (unwrapped) in time.
    pub theta: f64,
    /// Reference forward speed, m/s.
    pub v: f64,
    /// Reference yaw rate, rad/s (= d theta / dt).
    pub omega: f64,
    /// d v / dt, m/s^2.
    pub v_dot: f64,
    /// d omega / dt, rad/s^2.
    pub omega_dot: f64,
}

impl RefSample {
    pub(crate) fn nan() -> Self {
        RefSample {
            x: f64::NAN,
            y: f64::NAN,
            theta: f64::NAN,
            v: f64::NAN,
            omega: f64::NAN,
            v_dot: f64::NAN,
            omega_dot: f64::NAN,
        }
    }
}
