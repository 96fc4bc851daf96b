//! Extended Kalman filter for the pose and twist of C (paper section 3.1).
//!
//! State `s = [x, y, theta, v, v_lat, omega]`. The strapdown accelerations are *inputs* of the
//! process model (a mechanisation, as in an INS), so neither `a_C` nor `theta_ddot` is a state:
//!
//! ```text
//! x' = v cos(theta) - v_lat sin(theta)    v'     = a_Cx + omega v_lat
//! y' = v sin(theta) + v_lat cos(theta)    v_lat' = a_Cy - omega v
//! theta' = omega                          omega' = theta_ddot
//! ```
//!
//! Prediction over a step uses the readings at *both* ends of the step: the model is integrated
//! by classical RK4 with the inputs interpolated linearly between the two samples (local error
//! O(h^3) from the interpolation, O(h^5) from RK4). The readings at the end of a step are only known
//! at the next call, so the prediction of `step(readings_k, h_k)` is completed lazily by the next
//! `estimate`/`step` call with `readings_{k+1}` (see [`Estimator::step`]).
//!
//! Corrections (sequential scalar EKF updates, Joseph form):
//! * `theta_dot^2` from the strapdown, model `omega^2`: the magnitude of the yaw rate, the sign
//!   coming from the state (which integrates `theta_ddot`), so zero crossings are followed;
//! * GPS `(x, y) + R(theta) r_g`, only when the caller flags a new sample;
//! * encoders `r w_l = v + (b/2) omega`, `r w_r = v - (b/2) omega`, with a measurement
//!   uncertainty that covers the unknown slip (`slip_std * |r w|` plus a floor). Slip is not a
//!   state: it is not observable from the encoders alone, it varies fast in hard manoeuvres, and
//!   the accelerometer + GPS solution is far more accurate than any slip model, so the
//!   encoders only bound the velocity drift in a long GPS outage.

use crate::strapdown::{Strapdown, StrapdownSolution, DEFAULT_ACC_POSITIONS};
use nalgebra::{SMatrix, SVector};
use serde::{Deserialize, Serialize};

type Vec6 = SVector<f64, 6>;
type Mat6 = SMatrix<f64, 6, 6>;

/// Floor applied to a zero (or tiny) accelerometer noise std, m/s^2.
pub const ACC_STD_FLOOR: f64 = 1e-3;
/// Floor applied to a zero (or tiny) GPS noise std, m.
pub const GPS_STD_FLOOR: f64 = 1e-3;
/// Floor applied to a zero (or tiny) encoder noise std, rad/s.
pub const ENC_STD_FLOOR: f64 = 1e-3;
/// Longest internal integration sub-step, s (a long communication step is subdivided).
const MAX_SUBSTEP: f64 = 0.005;

const IX: usize = 0;
const IY: usize = 1;
const ITH: usize = 2;
const IV: usize = 3;
const IVL: usize = 4;
const IW: usize = 5;

/// Sensor geometry: the plant's parameters of the same meaning.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SensorGeometry {
    /// Body-frame accelerometer mounting points relative to C, m.
    pub acc_positions: [[f64; 2]; 3],
    /// Body-frame GPS antenna lever arm relative to C, m.
    pub gps_lever_arm: [f64; 2],
    /// Sprocket radius r, m.
    pub sprocket_radius: f64,
    /// Tread b (track centre distance), m.
    pub tread: f64,
}

impl Default for SensorGeometry {
    fn default() -> Self {
        Self { acc_positions: DEFAULT_ACC_POSITIONS, gps_lever_arm: [0.0, 0.0], sprocket_radius: 0.5, tread: 1.1 }
    }
}

/// Noise settings of the filter. Stds below their floor are raised to it (see `*_FLOOR`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FilterSettings {
    /// Accelerometer white noise std per axis, m/s^2 (floor [`ACC_STD_FLOOR`]).
    pub acc_std: f64,
    /// GPS white noise std per axis, m (floor [`GPS_STD_FLOOR`]).
    pub gps_std: f64,
    /// Encoder white noise std, rad/s (floor [`ENC_STD_FLOOR`]).
    pub enc_std: f64,
    /// PSD of unmodelled body acceleration (process noise on v, v_lat), m^2/s^3.
    pub accel_psd: f64,
    /// PSD of unmodelled yaw acceleration (process noise on omega), rad^2/s^3.
    pub yaw_accel_psd: f64,
    /// Std of the track slip as a fraction of the encoder track speed `r w` (covers sigma_l, sigma_r).
    pub slip_std: f64,
    /// Additional absolute std of the encoder track speeds, m/s (slip at low speed, hard acceleration).
    pub track_speed_floor: f64,
    /// Correlation time of the slip error, s: slip is a slowly varying bias, not white noise, so its
    /// variance per sample is scaled by `slip_corr_time / h` (h the sample interval); otherwise a
    /// thousand encoder samples per second would "average out" a bias they cannot average out.
    pub slip_corr_time: f64,
    /// Use the encoders at all.
    pub use_encoders: bool,
    /// Use the strapdown's `theta_dot^2` as a yaw-rate magnitude measurement.
    pub use_yaw_rate_magnitude: bool,
    /// Hold the readings at the END of each step over the step (for sensors
    /// read at a communication point under the drive that acted up to it,
    /// the left limit: the end reading belongs to the step's drive, the start
    /// reading to the previous one). `false`: interpolate linearly between
    /// the readings at both ends (instantaneous samples of a smooth motion).
    pub hold_end_readings: bool,
    /// Vehicle-model aid for the lateral velocity, which GPS and encoders
    /// hardly see (a heading error and a lateral-velocity error of
    /// `v dtheta` give the same track over the ground). `None`: not used.
    pub lateral_aid: Option<LateralAid>,
}

/// The footprint friction of the plant (eq. 25) read backwards: while the
/// instantaneous centre lies on the footprint (`|u| < l/2`), the measured
/// lateral specific force is `a_Cy = 2 sgn(omega) mu_t g u / l`, so
/// `v_lat = -u omega = -a_Cy l |omega| / (2 mu_t g)`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct LateralAid {
    /// Lateral friction coefficient mu_t (Table 1).
    pub mu_t: f64,
    /// Gravity, m/s^2.
    pub g: f64,
    /// Track contact length l, m.
    pub l: f64,
    /// Std of the model's lateral velocity (model mismatch), m/s.
    pub std: f64,
    /// Used only while `|u| <= fraction * l/2` and `|omega| >= omega_min`.
    pub fraction: f64,
    pub omega_min: f64,
}

impl Default for LateralAid {
    fn default() -> Self {
        LateralAid { mu_t: 0.8, g: 9.81, l: 5.0, std: 0.02, fraction: 0.9, omega_min: 0.05 }
    }
}

impl FilterSettings {
    /// Settings matched to the plant's sensor noise parameters (`acc_noise_std`, `gps_noise_std`, `enc_noise_std`).
    pub fn from_sensor_noise(acc_std: f64, gps_std: f64, enc_std: f64) -> Self {
        Self {
            acc_std,
            gps_std,
            enc_std,
            accel_psd: 1e-6,
            yaw_accel_psd: 1e-6,
            slip_std: 0.02,
            track_speed_floor: 0.02,
            slip_corr_time: 1.0,
            use_encoders: true,
            use_yaw_rate_magnitude: true,
            hold_end_readings: false,
            lateral_aid: None,
        }
    }

    /// Checks every number is finite and non-negative.
    pub fn validate(&self) -> Result<(), String> {
        for (name, v) in [
            ("acc_std", self.acc_std),
            ("gps_std", self.gps_std),
            ("enc_std", self.enc_std),
            ("accel_psd", self.accel_psd),
            ("yaw_accel_psd", self.yaw_accel_psd),
            ("slip_std", self.slip_std),
            ("track_speed_floor", self.track_speed_floor),
            ("slip_corr_time", self.slip_corr_time),
        ] {
            if !v.is_finite() || v < 0.0 {
                return Err(format!("filter setting {name} must be finite and >= 0, got {v}"));
            }
        }
        Ok(())
    }

    fn acc_var(&self) -> f64 {
        self.acc_std.max(ACC_STD_FLOOR).powi(2)
    }
    fn gps_var(&self) -> f64 {
        self.gps_std.max(GPS_STD_FLOOR).powi(2)
    }
    fn enc_var(&self) -> f64 {
        self.enc_std.max(ENC_STD_FLOOR).powi(2)
    }
}

impl Default for FilterSettings {
    fn default() -> Self {
        Self::from_sensor_noise(0.0, 0.0, 0.0)
    }
}

/// Initial conditions of the filter.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct InitialState {
    /// Initial position of C, m; `None`: taken from the first GPS fix (lever arm removed).
    pub position: Option<[f64; 2]>,
    /// Std of `position` when given, m (0: the GPS std).
    pub position_std: f64,
    /// Initial heading, rad.
    pub theta: f64,
    /// Std of the initial heading, rad.
    pub theta_std: f64,
    /// Initial twist (v, v_lat, omega), m/s, m/s, rad/s (default at rest).
    pub twist: [f64; 3],
    /// Std of the initial twist components, m/s or rad/s.
    pub twist_std: f64,
}

impl Default for InitialState {
    fn default() -> Self {
        Self { position: None, position_std: 0.0, theta: 0.0, theta_std: 0.01, twist: [0.0; 3], twist_std: 0.01 }
    }
}

impl InitialState {
    /// Checks every number is finite and the stds non-negative.
    pub fn validate(&self) -> Result<(), String> {
        let mut vals = vec![("theta", self.theta), ("theta_std", self.theta_std), ("position_std", self.position_std)];
        vals.push(("twist_std", self.twist_std));
        for (k, t) in ["v", "v_lat", "omega"].iter().zip(self.twist) {
            vals.push((k, t));
        }
        if let Some(p) = self.position {
            vals.push(("x", p[0]));
            vals.push(("y", p[1]));
        }
        for (name, v) in vals {
            if !v.is_finite() {
                return Err(format!("initial {name} must be finite, got {v}"));
            }
        }
        for (name, v) in
            [("theta_std", self.theta_std), ("position_std", self.position_std), ("twist_std", self.twist_std)]
        {
            if v < 0.0 {
                return Err(format!("initial {name} must be >= 0, got {v}"));
            }
        }
        Ok(())
    }
}

/// Sensor readings at one communication point.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Readings {
    /// Accelerometer readings (specific force, body frame), m/s^2.
    pub acc: [[f64; 2]; 3],
    /// GPS antenna position, m (sample-and-hold).
    pub gps: [f64; 2],
    /// True when `gps` is a new sample (only then is it used).
    pub gps_new: bool,
    /// Sprocket angular velocities `[w_l, w_r]`, rad/s.
    pub enc: [f64; 2],
}

impl Readings {
    /// Err naming the first non-finite reading.
    pub fn validate(&self) -> Result<(), String> {
        for (i, a) in self.acc.iter().enumerate() {
            for (k, v) in a.iter().enumerate() {
                if !v.is_finite() {
                    return Err(format!("accelerometer reading acc{}_{} is not finite: {v}", i + 1, ["x", "y"][k]));
                }
            }
        }
        for (name, v) in
            [("gps_x", self.gps[0]), ("gps_y", self.gps[1]), ("enc_l", self.enc[0]), ("enc_r", self.enc[1])]
        {
            if !v.is_finite() {
                return Err(format!("reading {name} is not finite: {v}"));
            }
        }
        Ok(())
    }
}

/// Estimated pose and twist of C at one instant.
#[derive(Default, Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Estimate {
    /// Position of C, m.
    pub x: f64,
    /// Position of C, m.
    pub y: f64,
    /// Heading, rad (continuous, not wrapped).
    pub theta: f64,
    /// Body-frame forward velocity of C, m/s.
    pub v: f64,
    /// Body-frame lateral velocity of C, m/s.
    pub v_lat: f64,
    /// Yaw rate, rad/s.
    pub omega: f64,
    /// Yaw acceleration (strapdown least squares at this instant), rad/s^2.
    pub theta_ddot: f64,
    /// Slip angle atan(v_lat/v), rad; 0 at rest (same definition as the plant's).
    pub alpha: f64,
    /// Std of x, m.
    pub std_x: f64,
    /// Std of y, m.
    pub std_y: f64,
    /// Std of theta, rad.
    pub std_theta: f64,
    /// Std of v, m/s.
    pub std_v: f64,
    /// Std of omega, rad/s.
    pub std_omega: f64,
    /// Strapdown least-squares residual norm at this instant, m/s^2.
    pub acc_residual: f64,
}

/// Slip angle alpha = atan(v_lat/v) (eq. 1a), 0 at rest: the plant's own definition.
pub fn slip_angle(v: f64, v_lat: f64) -> f64 {
    vehicle::dynamics::slip_angle(&vehicle::Twist { vx: v, vy: v_lat, omega: 0.0 })
}

/// Process model `s' = f(s, u)`, `u = [a_Cx, a_Cy, theta_ddot]` (body-frame Newton kinematics).
fn process(s: &Vec6, u: &[f64; 3]) -> Vec6 {
    let (c, sn) = (s[ITH].cos(), s[ITH].sin());
    let (v, vl, w) = (s[IV], s[IVL], s[IW]);
    Vec6::new(v * c - vl * sn, v * sn + vl * c, w, u[0] + w * vl, u[1] - w * v, u[2])
}

/// Jacobian `df/ds` of [`process`].
fn process_jacobian(s: &Vec6) -> Mat6 {
    let (c, sn) = (s[ITH].cos(), s[ITH].sin());
    let (v, vl, w) = (s[IV], s[IVL], s[IW]);
    let mut f = Mat6::zeros();
    f[(IX, ITH)] = -v * sn - vl * c;
    f[(IX, IV)] = c;
    f[(IX, IVL)] = -sn;
    f[(IY, ITH)] = v * c - vl * sn;
    f[(IY, IV)] = sn;
    f[(IY, IVL)] = c;
    f[(ITH, IW)] = 1.0;
    f[(IV, IVL)] = w;
    f[(IV, IW)] = vl;
    f[(IVL, IV)] = -w;
    f[(IVL, IW)] = -v;
    f
}

/// Linear interpolation of the inputs at fraction `t` of the step.
fn lerp(u0: &[f64; 3], u1: &[f64; 3], t: f64) -> [f64; 3] {
    [0, 1, 2].map(|i| u0[i] + (u1[i] - u0[i]) * t)
}

/// One RK4 step of [`process`] over `h` with inputs linear from `u0` to `u1`.
fn rk4(s: &Vec6, u0: &[f64; 3], u1: &[f64; 3], h: f64) -> Vec6 {
    let um = lerp(u0, u1, 0.5);
    let k1 = process(s, u0);
    let k2 = process(&(s + k1 * (h / 2.0)), &um);
    let k3 = process(&(s + k2 * (h / 2.0)), &um);
    let k4 = process(&(s + k3 * h), u1);
    s + (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (h / 6.0)
}

/// Strapdown solution as process inputs `[a_Cx, a_Cy, theta_ddot]`.
fn inputs(sol: &StrapdownSolution) -> [f64; 3] {
    [sol.a_c[0], sol.a_c[1], sol.theta_ddot]
}

/// Step pending completion: the inputs at its start and its length.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
struct Pending {
    inputs: [f64; 3],
    h: f64,
}

/// Mean and covariance of the filter.
#[derive(Clone, Debug, PartialEq)]
struct Belief {
    s: Vec6,
    p: Mat6,
}

/// The estimator: EKF on `[x, y, theta, v, v_lat, omega]`, serializable for FMU state saving.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Estimator {
    geometry: SensorGeometry,
    settings: FilterSettings,
    init: InitialState,
    strapdown: Strapdown,
    /// Committed posterior mean at `time` (meaningful once `initialised`).
    state: [f64; 6],
    /// Committed posterior covariance, row-major.
    cov: [[f64; 6]; 6],
    initialised: bool,
    pending: Option<Pending>,
    time: f64,
    steps: u64,
}

impl Estimator {
    /// Builds the estimator; the position is taken from `init` or, if `None`, from the first readings.
    pub fn new(geometry: SensorGeometry, settings: FilterSettings, init: InitialState) -> Result<Self, String> {
        let strapdown = Strapdown::new(geometry.acc_positions)?;
        for (name, v) in [
            ("gps lever arm x", geometry.gps_lever_arm[0]),
            ("gps lever arm y", geometry.gps_lever_arm[1]),
            ("sprocket radius", geometry.sprocket_radius),
            ("tread", geometry.tread),
        ] {
            if !v.is_finite() {
                return Err(format!("{name} must be finite, got {v}"));
            }
        }
        if geometry.sprocket_radius <= 0.0 || geometry.tread <= 0.0 {
            return Err(format!(
                "sprocket radius and tread must be > 0, got r = {}, b = {}",
                geometry.sprocket_radius, geometry.tread
            ));
        }
        settings.validate()?;
        init.validate()?;
        let mut est = Self {
            geometry,
            settings,
            init,
            strapdown,
            state: [0.0; 6],
            cov: [[0.0; 6]; 6],
            initialised: false,
            pending: None,
            time: 0.0,
            steps: 0,
        };
        if let Some(p) = est.init.position {
            let sd = if est.init.position_std > 0.0 { est.init.position_std } else { est.settings.gps_var().sqrt() };
            let b = est.prior(p, sd * sd, Mat6::zeros());
            est.commit(&b);
            est.initialised = true;
        }
        Ok(est)
    }

    /// The sensor geometry.
    pub fn geometry(&self) -> &SensorGeometry {
        &self.geometry
    }
    /// The filter settings.
    pub fn settings(&self) -> &FilterSettings {
        &self.settings
    }
    /// The strapdown array.
    pub fn strapdown(&self) -> &Strapdown {
        &self.strapdown
    }
    /// Time since the first step, s (sum of the committed step lengths).
    pub fn time(&self) -> f64 {
        self.time
    }
    /// Number of committed steps.
    pub fn steps(&self) -> u64 {
        self.steps
    }
    /// True once the position has been initialised (from `init` or the first readings).
    pub fn is_initialised(&self) -> bool {
        self.initialised
    }

    /// Prior belief at a position with variance `pos_var` (plus `extra` covariance).
    fn prior(&self, pos: [f64; 2], pos_var: f64, extra: Mat6) -> Belief {
        let i = &self.init;
        let s = Vec6::new(pos[0], pos[1], i.theta, i.twist[0], i.twist[1], i.twist[2]);
        let tw = i.twist_std.max(1e-6).powi(2);
        let p = Mat6::from_diagonal(&Vec6::new(pos_var, pos_var, i.theta_std.max(1e-9).powi(2), tw, tw, tw)) + extra;
        Belief { s, p }
    }

    fn belief(&self) -> Belief {
        Belief { s: Vec6::from(self.state), p: Mat6::from_fn(|i, j| self.cov[i][j]) }
    }

    fn commit(&mut self, b: &Belief) {
        self.state = b.s.into();
        for i in 0..6 {
            for j in 0..6 {
                self.cov[i][j] = b.p[(i, j)];
            }
        }
    }

    /// Antenna lever arm in the inertial frame `R(theta) r_g` and its theta-derivative.
    fn lever(&self, theta: f64) -> ([f64; 2], [f64; 2]) {
        let (c, s) = (theta.cos(), theta.sin());
        let [gx, gy] = self.geometry.gps_lever_arm;
        ([c * gx - s * gy, s * gx + c * gy], [-s * gx - c * gy, c * gx - s * gy])
    }

    /// Belief at the current instant after predicting the pending step and correcting with `readings`.
    fn corrected(&self, readings: &Readings) -> Result<(Belief, StrapdownSolution), String> {
        readings.validate()?;
        let sol = self.strapdown.solve(&readings.acc);
        let u1 = inputs(&sol);
        let mut fresh = false;
        let mut b = if self.initialised {
            self.belief()
        } else {
            // first GPS fix: C = antenna - R(theta0) r_g, heading uncertainty mapped through the lever arm
            let (l, dl) = self.lever(self.init.theta);
            let mut extra = Mat6::zeros();
            let tv = self.init.theta_std.powi(2);
            for i in 0..2 {
                for j in 0..2 {
                    extra[(i, j)] = dl[i] * dl[j] * tv;
                }
                extra[(i, ITH)] = -dl[i] * tv;
                extra[(ITH, i)] = -dl[i] * tv;
            }
            fresh = true;
            self.prior([readings.gps[0] - l[0], readings.gps[1] - l[1]], self.settings.gps_var(), extra)
        };
        let mut dt = None;
        if let Some(pend) = &self.pending {
            b = self.predict(&b, &pend.inputs, &u1, pend.h);
            dt = Some(pend.h);
        }
        self.correct(&mut b, &sol, readings, !fresh, dt);
        Ok((b, sol))
    }

    /// Predicts over `h` with inputs linear from `u0` to `u1` (RK4 mean, second-order covariance).
    fn predict(&self, b: &Belief, u0: &[f64; 3], u1: &[f64; 3], h: f64) -> Belief {
        if h <= 0.0 {
            return b.clone();
        }
        let n = (h / MAX_SUBSTEP).ceil().max(1.0) as usize;
        let dt = h / n as f64;
        // input noise: sampled white noise of the strapdown solution as a PSD (var * sample interval)
        let acc_var = self.settings.acc_var();
        let uc = self.strapdown.unit_covariance();
        let mut qu = SMatrix::<f64, 3, 3>::from_fn(|i, j| uc[i][j] * acc_var * h);
        qu[(0, 0)] += self.settings.accel_psd;
        qu[(1, 1)] += self.settings.accel_psd;
        qu[(2, 2)] += self.settings.yaw_accel_psd;
        let mut qc = Mat6::zeros();
        qc.fixed_view_mut::<3, 3>(3, 3).copy_from(&qu);
        let (mut s, mut p) = (b.s, b.p);
        for k in 0..n {
            let (ua, ub) = if self.settings.hold_end_readings {
                (*u1, *u1)
            } else {
                (lerp(u0, u1, k as f64 / n as f64), lerp(u0, u1, (k + 1) as f64 / n as f64))
            };
            let s1 = rk4(&s, &ua, &ub, dt);
            let f = (process_jacobian(&s) + process_jacobian(&s1)) * 0.5;
            let phi = Mat6::identity() + f * dt + f * f * (dt * dt / 2.0);
            let fq = f * qc;
            let qd = qc * dt + (fq + fq.transpose()) * (dt * dt / 2.0) + f * qc * f.transpose() * (dt.powi(3) / 3.0);
            p = phi * p * phi.transpose() + qd;
            p = (p + p.transpose()) * 0.5;
            s = s1;
        }
        Belief { s, p }
    }

    /// Sequential scalar updates: |theta_dot|^2, GPS (if new and `use_gps`), encoders (sample interval `dt`).
    fn correct(&self, b: &mut Belief, sol: &StrapdownSolution, r: &Readings, use_gps: bool, dt: Option<f64>) {
        if self.settings.use_yaw_rate_magnitude {
            let w = b.s[IW];
            // z >= -omega^2 keeps the (Newton-like) update from flipping the sign of omega on noise
            let z = sol.theta_dot_sq.max(-w * w);
            let mut hrow = [0.0; 6];
            hrow[IW] = 2.0 * w;
            let var = self.settings.acc_var() * self.strapdown.unit_covariance()[3][3];
            scalar_update(b, &hrow, z - w * w, var);
        }
        if use_gps && r.gps_new {
            for axis in 0..2 {
                let (l, dl) = self.lever(b.s[ITH]);
                let pred = b.s[axis] + l[axis];
                let mut hrow = [0.0; 6];
                hrow[axis] = 1.0;
                hrow[ITH] = dl[axis];
                scalar_update(b, &hrow, r.gps[axis] - pred, self.settings.gps_var());
            }
        }
        if let Some(aid) = self.settings.lateral_aid {
            let w = b.s[IW];
            let u = sol.a_c[1] * aid.l / (2.0 * aid.mu_t * aid.g) * w.signum();
            if w.abs() >= aid.omega_min && u.abs() <= aid.fraction * aid.l / 2.0 {
                let gain = aid.l * w.abs() / (2.0 * aid.mu_t * aid.g);
                let z = -sol.a_c[1] * gain;
                let mut hrow = [0.0; 6];
                hrow[IVL] = 1.0;
                let var =
                    aid.std * aid.std + gain * gain * self.settings.acc_var() * self.strapdown.unit_covariance()[1][1];
                scalar_update(b, &hrow, z - b.s[IVL], var);
            }
        }
        if self.settings.use_encoders {
            let rr = self.geometry.sprocket_radius;
            let half_b = self.geometry.tread / 2.0;
            // colour of the slip error: inflate by correlation time / sample interval (>= 1)
            let colour = dt.map_or(1.0, |h| (self.settings.slip_corr_time / h).max(1.0));
            for (k, sign) in [(0usize, 1.0), (1usize, -1.0)] {
                let z = rr * r.enc[k];
                let pred = b.s[IV] + sign * half_b * b.s[IW];
                let mut hrow = [0.0; 6];
                hrow[IV] = 1.0;
                hrow[IW] = sign * half_b;
                let var = rr * rr * self.settings.enc_var()
                    + colour * ((self.settings.slip_std * z).powi(2) + self.settings.track_speed_floor.powi(2));
                scalar_update(b, &hrow, z - pred, var);
            }
        }
    }

    /// Fallible form of [`Estimator::estimate`]: Err on non-finite readings.
    pub fn try_estimate(&self, readings: &Readings) -> Result<Estimate, String> {
        let (b, sol) = self.corrected(readings)?;
        Ok(self.to_estimate(&b, &sol))
    }

    /// Corrected estimate at the current time given the readings at this time (pure, repeatable).
    ///
    /// Non-finite readings: the committed estimate of the last step (its correction, no prediction).
    pub fn estimate(&self, readings: &Readings) -> Estimate {
        match self.try_estimate(readings) {
            Ok(e) => e,
            Err(_) => {
                let sol = StrapdownSolution { a_c: [0.0; 2], theta_ddot: 0.0, theta_dot_sq: 0.0, residual_norm: 0.0 };
                let b = if self.initialised {
                    self.belief()
                } else {
                    self.prior([0.0; 2], self.settings.gps_var(), Mat6::zeros())
                };
                self.to_estimate(&b, &sol)
            }
        }
    }

    fn to_estimate(&self, b: &Belief, sol: &StrapdownSolution) -> Estimate {
        let sd = |i: usize| b.p[(i, i)].max(0.0).sqrt();
        Estimate {
            x: b.s[IX],
            y: b.s[IY],
            theta: b.s[ITH],
            v: b.s[IV],
            v_lat: b.s[IVL],
            omega: b.s[IW],
            theta_ddot: sol.theta_ddot,
            alpha: slip_angle(b.s[IV], b.s[IVL]),
            std_x: sd(IX),
            std_y: sd(IY),
            std_theta: sd(ITH),
            std_v: sd(IV),
            std_omega: sd(IW),
            acc_residual: sol.residual_norm,
        }
    }

    /// Commits the correction with `readings` (taken at the current time), then starts the prediction
    /// over `h`; that prediction is completed with the next readings (trapezoidal inputs).
    pub fn step(&mut self, readings: &Readings, h: f64) -> Result<(), String> {
        if !h.is_finite() || h < 0.0 {
            return Err(format!("step size must be finite and >= 0, got {h}"));
        }
        let (b, sol) = self.corrected(readings)?;
        if !b.s.iter().chain(b.p.iter()).all(|v| v.is_finite()) {
            return Err("estimator state became non-finite (readings far out of range?)".to_string());
        }
        self.commit(&b);
        self.initialised = true;
        self.pending = if h > 0.0 { Some(Pending { inputs: inputs(&sol), h }) } else { None };
        self.time += h;
        self.steps += 1;
        Ok(())
    }
}

/// Scalar EKF update `z - h(s) = innov`, row `hrow`, variance `var` (Joseph form).
fn scalar_update(b: &mut Belief, hrow: &[f64; 6], innov: f64, var: f64) {
    let hv = SMatrix::<f64, 1, 6>::from_row_slice(hrow);
    let ph = b.p * hv.transpose();
    let sv = (hv * ph)[(0, 0)] + var;
    if sv.is_nan() || sv <= 0.0 || !sv.is_finite() || !innov.is_finite() {
        return;
    }
    let k = ph / sv;
    b.s += k * innov;
    let ikh = Mat6::identity() - k * hv;
    b.p = ikh * b.p * ikh.transpose() + k * k.transpose() * var;
    b.p = (b.p + b.p.transpose()) * 0.5;
}

#[cfg(test)]
mod tests;
