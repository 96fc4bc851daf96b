//! Pose and twist estimation of a tracked vehicle on level ground (paper section 3.1).
//!
//! Sensors: three biaxial accelerometers forming a gyroscope-free IMU (ref. [39], planar case),
//! a GPS antenna at a body lever arm and two sprocket encoders. Conventions are the plant's
//! (`MODEL_NOTES.md` sections 1-3): SI units, body x forward / y left, yaw counter-clockwise,
//! `E = [[0, -1], [1, 0]]`, `R(theta) = [[c, -s], [s, c]]`, twist `(v, v_lat, omega)` of the
//! centre of mass C in the body frame, left track at body `y = -b/2` so `V_l = v + (b/2) omega`.
//!
//! * [`strapdown`]: least-squares solution of the accelerometer equations for
//!   `[a_Cx, a_Cy, theta_ddot, theta_dot^2]`.
//! * [`filter`]: an extended Kalman filter on `[x, y, theta, v, v_lat, omega]` driven by the
//!   strapdown accelerations and corrected by `theta_dot^2`, GPS and encoders.

pub mod filter;
pub mod strapdown;

#[cfg(test)]
mod testsim;

pub use filter::{
    slip_angle, Estimate, Estimator, FilterSettings, InitialState, LateralAid, Readings, SensorGeometry, ACC_STD_FLOOR,
    ENC_STD_FLOOR, GPS_STD_FLOOR,
};
pub use strapdown::{Strapdown, StrapdownSolution, DEFAULT_ACC_POSITIONS};
