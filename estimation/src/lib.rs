//! Pose and twist estimation of a tracked vehicle on level ground (paper section 3.1).
//!
//! Sensors: three biaxial accelerometers forming a gyroscope-free IMU (ref. \[39\], planar case),
//! a GPS antenna at a body lever arm and two sprocket encoders. Conventions are the plant's
//! (see the plant's documentation): SI units, body x forward / y left, yaw counter-clockwise,
//! `E = [[0, -1], [1, 0]]`, `R(theta) = [[c, -s], [s, c]]`, twist `(v, v_lat, omega)` of the
//! centre of mass C in the body frame, left track at body `y = -b/2` so `V_l = v + (b/2) omega`.
//!
//! * [`strapdown`]: least-squares solution of the accelerometer equations for
//!   `[a_Cx, a_Cy, theta_ddot, theta_dot^2]`.
//! * [`filter`]: an extended Kalman filter on `[x, y, theta, v, v_lat, omega, s_l, s_r]` (pose,
//!   twist, track slips) driven by the strapdown accelerations and corrected by `theta_dot^2`,
//!   the encoders and GPS.
//! * [`consistency`]: the NEES test of a filter's covariance over independent runs (Bar-Shalom,
//!   Li & Kirubarajan, section 5.4): the per-time band, the fraction of times inside it, the
//!   time average with its batch-means interval, a verdict.

pub mod consistency;
pub mod filter;
pub mod strapdown;

#[cfg(test)]
mod testsim;

pub use filter::{
    max_interval, slip_angle, AccModel, Consistency, Estimate, Estimator, FilterSettings, GpsFix, InitialState,
    LateralAid, Readings, SensorGeometry, ACC_STD_FLOOR, ENC_STD_FLOOR, GPS_STD_FLOOR,
};
pub use strapdown::{Strapdown, StrapdownSolution};
