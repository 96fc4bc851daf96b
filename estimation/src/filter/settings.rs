//! What the filter is told: sensor geometry, noise figures, the model of the accelerometer readings,
//! the initial belief; what it is given at each communication point (readings); what it returns.

use serde::{Deserialize, Serialize};
use vehicle::{PlanarState, SensorMounting};

/// Floor applied to a zero (or tiny) accelerometer noise std, m/s^2.
pub const ACC_STD_FLOOR: f64 = 1e-3;
/// Floor applied to a zero (or tiny) GPS noise std, m.
pub const GPS_STD_FLOOR: f64 = 1e-3;
/// Floor applied to a zero (or tiny) encoder noise std, rad/s.
pub const ENC_STD_FLOOR: f64 = 1e-3;

/// Sensor geometry: the plant's parameters of the same meaning (the mounting is the plant's own
/// type).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SensorGeometry {
    /// Body-frame accelerometer mounting points and GPS antenna lever arm relative to C, m.
    pub mounting: SensorMounting,
    /// Sprocket radius r, m.
    pub sprocket_radius: f64,
    /// Tread b (track centre distance), m.
    pub tread: f64,
}

impl Default for SensorGeometry {
    fn default() -> Self {
        Self { mounting: SensorMounting::default(), sprocket_radius: 0.5, tread: 1.1 }
    }
}

impl SensorGeometry {
    /// Err naming the first non-finite or out-of-range value: the mounting by the plant's own check
    /// ([`SensorMounting::validate`]), then `r` and `b`.
    pub fn validate(&self) -> Result<(), String> {
        self.mounting.validate()?;
        for (name, v) in [("sprocket radius (r)", self.sprocket_radius), ("tread (b)", self.tread)] {
            if !v.is_finite() {
                return Err(format!("{name} must be finite, got {v}"));
            }
        }
        if self.sprocket_radius <= 0.0 || self.tread <= 0.0 {
            return Err(format!(
                "sprocket radius r and tread b must be > 0, got r = {}, b = {}",
                self.sprocket_radius, self.tread
            ));
        }
        Ok(())
    }
}

/// What the accelerometer readings at a communication point stand for.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum AccModel {
    /// The mean specific force over the communication step that ends at the reading (a delta-v
    /// IMU: velocity increment over the sample interval divided by it). Exact for the linear terms
    /// of the mechanisation whatever happens inside the step.
    #[default]
    StepMean,
    /// An instantaneous sample at the communication point, taken under the drive that acted up to
    /// it (the left limit), and held over the step that ends at it.
    PointHold,
    /// An instantaneous sample of a smooth motion: interpolated linearly between consecutive
    /// readings.
    PointLinear,
}

/// Noise settings and models of the filter. Stds below their floor are raised to it (see `*_FLOOR`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FilterSettings {
    /// Accelerometer white noise std per axis and sample, m/s^2 (floor [`ACC_STD_FLOOR`]).
    pub acc_std: f64,
    /// The accelerometers' own sample period, s: a [`AccModel::StepMean`] reading over a longer
    /// interval averages several samples ([`vehicle::step_mean_noise_std`]); 0: one sample's noise
    /// at every interval.
    pub acc_sample_period: f64,
    /// GPS white noise std per axis, m (floor [`GPS_STD_FLOOR`]).
    pub gps_std: f64,
    /// Encoder white noise std, rad/s (floor [`ENC_STD_FLOOR`]).
    pub enc_std: f64,
    /// What the accelerometer readings stand for.
    pub acc_model: AccModel,
    /// PSD of unmodelled body acceleration (process noise on v, v_lat), m^2/s^3, over intervals of
    /// [`PSD_FULL_INTERVAL`] and longer (shorter ones: [`FilterSettings::psd_share`] of it).
    pub accel_psd: f64,
    /// PSD of unmodelled yaw acceleration (process noise on omega), rad^2/s^3, as `accel_psd`.
    pub yaw_accel_psd: f64,
    /// Stationary std of each track's slip ratio (a first-order Gauss-Markov state).
    pub slip_std: f64,
    /// Correlation time of the slip, s (0: white).
    pub slip_corr_time: f64,
    /// Use the encoders at all.
    pub use_encoders: bool,
    /// Use the strapdown's `theta_dot^2` as a yaw-rate magnitude measurement (only where it carries
    /// information: `|omega|` well clear of zero, see [`YAW_RATE_MAGNITUDE_MIN`]).
    pub use_yaw_rate_magnitude: bool,
    /// Vehicle-model aid for the lateral velocity (`None`: not used).
    pub lateral_aid: Option<LateralAid>,
    /// When the encoders are not fused with slip states (`use_encoders` false) and both sprockets
    /// turn slowly (track speed below [`crate::filter::LOW_SPEED`]), read them as the track speeds:
    /// at low speed the tractive forces are small and so is the slip (of the order of 1e-4 on hard
    /// ground), so the reading's white noise is its error; at a standstill this pins the twist to
    /// zero (a zero-velocity update). A reading more than 4 sigma off the filter (a track sliding
    /// past a slow sprocket) is not used.
    pub low_speed_encoders: bool,
}

/// The longest interval, s, over which a step mean averages the lateral aid's error (see
/// `FilterSettings::aid_over`). Measured, not derived: with the aid averaged over the whole step,
/// tramming at 50 ms with noisy sensors is 0.91 cm from its path at the median and 2.52 cm at
/// worst over 32 seeds, with it averaged over 10 ms at most 0.80 / 1.83 cm (20 ms: 0.96 /
/// 1.88 cm), the paper's turn at 20 ms 4.12 and 4.13 cm at worst over 16 seeds (not averaged at
/// all, 5.8 cm).
pub const AID_AVERAGING_MAX: f64 = 0.01;

/// The interval, s, from which the process noise's PSDs ([`FilterSettings::accel_psd`],
/// [`FilterSettings::yaw_accel_psd`]) apply in full; over a shorter interval they shrink in
/// proportion ([`FilterSettings::psd_share`]). Measured, not derived: the noisy three-FMU loop
/// over 50 seeds at a 1 ms step has the pose's NEES 2.54 (waypoint path) and 2.62 (tramming) for
/// 3 with the full PSDs (1e-7), 2.79 and 2.84 with a tenth of them, and the waypoint path's worst
/// run 2.00-2.02 cm with the full PSDs, 1.93-1.96 cm with a tenth, on every ground from 0.6 to 1.0;
/// at 10-50 ms the full PSDs hold the host-step goals, and a tenth of them (tramming at 20 ms:
/// 2.24 cm from 5 s at worst of 16 seeds, 1.93 in full) or a linear growth past 10 ms (tramming at 50 ms,
/// 5e-7: 2.14 cm at worst of 32 seeds, 1.46 in full) do not (these two measured by hand with the
/// PSDs set per step; the rest by the estimation and terrain studies before and after).
pub const PSD_FULL_INTERVAL: f64 = 0.01;

/// Smallest `|omega|`, rad/s, at which the `theta_dot^2` update is applied (besides three of the
/// filter's own standard deviations): below it the update's gradient `2 omega` carries almost no
/// information and cannot tell the sign.
pub const YAW_RATE_MAGNITUDE_MIN: f64 = 0.05;

/// The footprint friction of the plant (eq. 25) read backwards: while the instantaneous centre lies
/// on the footprint (`|u| < l/2`), the measured lateral specific force is
/// `a_Cy = 2 sgn(omega) mu_t g u / l`, so `v_lat = -u omega = -a_Cy l |omega| / (2 mu_t g)`; once the
/// whole footprint slides (`|u| >= l/2`) it is `|a_Cy| = mu_t g`.
///
/// The ground's `mu_t` is a state of the filter (a random walk from the prior `mu_t`, `mu_t_std`),
/// learnt from what the two relations and the kinematics (GPS course against heading) must agree
/// on; `mu_t_std = 0` holds it at `mu_t`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct LateralAid {
    /// Lateral friction coefficient mu_t (Table 1): the prior mean of the filter's `mu_t`.
    pub mu_t: f64,
    /// Prior std of the ground's mu_t (0: mu_t is known and not learnt); also the largest std the
    /// filter's mu_t may drift to where nothing informs it.
    pub mu_t_std: f64,
    /// Std of the random walk of mu_t over one second, 1/sqrt(s): how fast the ground changes
    /// under the vehicle as a rule.
    pub mu_t_rate_std: f64,
    /// The same while the aid disagrees with the filter's mu_t ([`Consistency::ground_change`]):
    /// how fast the filter lets mu_t follow a change of the ground, 1/sqrt(s).
    pub mu_t_change_std: f64,
    /// The physical range of mu_t: the filter's mean is held inside it (see [`LateralAid::range`]).
    pub mu_t_range: [f64; 2],
    /// Gravity, m/s^2.
    pub g: f64,
    /// Track contact length l, m.
    pub l: f64,
    /// Std of the model's lateral velocity independent of its size (unmodelled lateral forces), m/s.
    pub std: f64,
    /// Std of the model's lateral velocity relative to its size (what the state mu_t does not
    /// explain: the footprint's load distribution, l).
    pub rel_std: f64,
    /// Used only while `|u| <= fraction * l/2` ...
    pub fraction: f64,
    /// ... and `|omega| >= omega_min`, rad/s.
    pub omega_min: f64,
}

impl Default for LateralAid {
    fn default() -> Self {
        LateralAid {
            mu_t: 0.8,
            mu_t_std: 0.2,
            mu_t_rate_std: 0.001,
            mu_t_change_std: 0.03,
            mu_t_range: [0.2, 1.5],
            g: 9.81,
            l: 5.0,
            std: 0.01,
            rel_std: 0.02,
            fraction: 0.9,
            omega_min: 0.0,
        }
    }
}

impl LateralAid {
    /// Err naming the first non-finite or out-of-range value.
    pub fn validate(&self) -> Result<(), String> {
        for (name, v) in [
            ("mu_t", self.mu_t),
            ("g", self.g),
            ("l", self.l),
            ("lateral_aid_std", self.std),
            ("fraction", self.fraction),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(format!("lateral aid: {name} must be finite and > 0, got {v}"));
            }
        }
        for (name, v) in [
            ("omega_min", self.omega_min),
            ("lateral_aid_rel_std", self.rel_std),
            ("mu_t_prior_std", self.mu_t_std),
            ("mu_t_rate_std", self.mu_t_rate_std),
            ("mu_t_change_std", self.mu_t_change_std),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(format!("lateral aid: {name} must be finite and >= 0, got {v}"));
            }
        }
        let [lo, hi] = self.mu_t_range;
        if !(lo.is_finite() && hi.is_finite() && 0.0 < lo && 0.0 < hi) {
            return Err(format!("lateral aid: the range of mu_t [{lo}, {hi}] must be finite and > 0"));
        }
        Ok(())
    }

    /// The range the filter's mu_t is held in: the smallest holding both ends of `mu_t_range` and
    /// the prior `mu_t` (so a prior outside the range, or ends given in the wrong order, still
    /// make one).
    pub fn range(&self) -> [f64; 2] {
        let [a, b] = self.mu_t_range;
        [a.min(b).min(self.mu_t), a.max(b).max(self.mu_t)]
    }

    /// True when the filter learns mu_t.
    pub fn learns(&self) -> bool {
        self.mu_t_std > 0.0
    }
}

impl FilterSettings {
    /// Settings matched to the plant's sensor noise parameters (`acc_noise_std`, `gps_noise_std`,
    /// `enc_noise_std`), with the defaults of the estimator FMU for the rest.
    pub fn from_sensor_noise(acc_std: f64, gps_std: f64, enc_std: f64) -> Self {
        Self {
            acc_std,
            acc_sample_period: vehicle::ACC_SAMPLE_PERIOD,
            gps_std,
            enc_std,
            acc_model: AccModel::StepMean,
            accel_psd: 1e-7,
            yaw_accel_psd: 1e-7,
            slip_std: 0.05,
            slip_corr_time: 0.1,
            use_encoders: true,
            use_yaw_rate_magnitude: true,
            lateral_aid: None,
            low_speed_encoders: true,
        }
    }

    /// Checks every number is finite and non-negative.
    pub fn validate(&self) -> Result<(), String> {
        for (name, v) in [
            ("acc_std", self.acc_std),
            ("acc_sample_period", self.acc_sample_period),
            ("gps_std", self.gps_std),
            ("enc_std", self.enc_std),
            ("accel_psd", self.accel_psd),
            ("yaw_accel_psd", self.yaw_accel_psd),
            ("slip_std", self.slip_std),
            ("slip_corr_time", self.slip_corr_time),
        ] {
            if !v.is_finite() || v < 0.0 {
                return Err(format!("filter setting {name} must be finite and >= 0, got {v}"));
            }
        }
        if let Some(aid) = &self.lateral_aid {
            aid.validate()?;
        }
        Ok(())
    }

    /// The lateral aid of a reading over the interval `dt`, s: its model uncertainties
    /// (`std`, `rel_std`), stated for one accelerometer sample, are those of the mean of the samples
    /// the reading averages within [`AID_AVERAGING_MAX`], as the reading's own noise
    /// ([`FilterSettings::acc_var_over`]): up to it the aid weighs as much per second whatever the
    /// step; beyond it its error is the model's own, which a longer mean does not average away.
    pub(crate) fn aid_over(&self, aid: &LateralAid, dt: f64) -> LateralAid {
        let f = self.averaged_over(dt.min(AID_AVERAGING_MAX));
        LateralAid { std: aid.std * f, rel_std: aid.rel_std * f, ..*aid }
    }

    /// The variance of a reading over the interval `dt`, s, that it stands for (a step mean
    /// averages the samples within it; 0 for the first reading, one sample).
    pub(crate) fn acc_var_over(&self, dt: f64) -> f64 {
        (self.acc_std.max(ACC_STD_FLOOR) * self.averaged_over(dt)).powi(2)
    }

    /// The share of one accelerometer sample's noise std left in a reading over the interval `dt`,
    /// s: [`vehicle::step_mean_noise_std`] of a unit std for a step mean, 1 for a point sample.
    fn averaged_over(&self, dt: f64) -> f64 {
        match self.acc_model {
            AccModel::StepMean => vehicle::step_mean_noise_std(1.0, self.acc_sample_period, dt),
            AccModel::PointHold | AccModel::PointLinear => 1.0,
        }
    }

    /// The share of the process noise's PSDs that applies over the interval `dt`, s: `dt` over
    /// [`PSD_FULL_INTERVAL`], at most 1. The unmodelled acceleration is what the model misses over
    /// one interval between readings, and a shorter interval misses less.
    pub fn psd_share(dt: f64) -> f64 {
        (dt / PSD_FULL_INTERVAL).min(1.0)
    }

    pub(crate) fn gps_var(&self) -> f64 {
        self.gps_std.max(GPS_STD_FLOOR).powi(2)
    }
    pub(crate) fn enc_var(&self) -> f64 {
        self.enc_std.max(ENC_STD_FLOOR).powi(2)
    }
    /// Variance of the slip states (their stationary variance, floored so the filter stays
    /// well-posed with `slip_std = 0`).
    pub(crate) fn slip_var(&self) -> f64 {
        self.slip_std.max(1e-4).powi(2)
    }
}

impl Default for FilterSettings {
    fn default() -> Self {
        Self::from_sensor_noise(0.0, 0.0, 0.0)
    }
}

/// Initial belief of the filter.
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
        let mut vals = vec![
            ("theta", self.theta),
            ("theta_std", self.theta_std),
            ("position_std", self.position_std),
            ("twist_std", self.twist_std),
        ];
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

/// A GPS fix delivered with a set of readings.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct GpsFix {
    /// Antenna position, m.
    pub position: [f64; 2],
    /// Time since the fix was taken, s (>= 0): a sample-and-hold receiver delivers a fix taken at
    /// its own sample instant, which need not be the communication point.
    pub age: f64,
}

/// Sensor readings at one communication point.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Readings {
    /// Accelerometer readings (specific force, body frame), m/s^2; see [`AccModel`].
    pub acc: [[f64; 2]; 3],
    /// A new GPS fix, or `None` when the receiver has none (between samples, or in a dropout).
    pub gps: Option<GpsFix>,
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
        let fix = self.gps.as_ref();
        let vals = [
            ("enc_l", Some(self.enc[0])),
            ("enc_r", Some(self.enc[1])),
            ("gps_x", fix.map(|f| f.position[0])),
            ("gps_y", fix.map(|f| f.position[1])),
            ("GPS fix age", fix.map(|f| f.age)),
        ];
        for (name, v) in vals {
            let Some(v) = v else { continue }; // (no fix: nothing to check)
            if !v.is_finite() {
                return Err(format!("reading {name} is not finite: {v}"));
            }
        }
        if let Some(fix) = &self.gps {
            if fix.age < 0.0 {
                return Err(format!("GPS fix age must be >= 0, got {}", fix.age));
            }
        }
        Ok(())
    }
}

/// Normalised innovations of the last measurements, and their running means (consistency
/// monitoring: for a filter whose model matches the sensors the means are the degrees of freedom,
/// 2 for a GPS fix and 1 for an encoder).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Consistency {
    /// NIS of the last GPS fix (2 degrees of freedom).
    pub gps_nis: f64,
    /// Exponentially weighted mean of the GPS NIS over about [`NIS_WINDOW`] fixes.
    pub gps_nis_mean: f64,
    /// Mean NIS of the two encoders at the last update (1 degree of freedom each).
    pub enc_nis: f64,
    /// Exponentially weighted mean of the encoder NIS over about [`NIS_WINDOW`] s.
    pub enc_nis_mean: f64,
    /// Number of GPS fixes used.
    pub gps_fixes: u64,
    /// Normalised strapdown residual of the last readings, `|a - A z|^2 / acc_std^2`
    /// (2 degrees of freedom: six readings, four unknowns).
    pub acc_nis: f64,
    /// Exponentially weighted mean of the strapdown residual over about [`ACC_NIS_WINDOW`] s.
    pub acc_nis_mean: f64,
    /// Weight of the last reading in `acc_nis_mean` (the interval over [`ACC_NIS_WINDOW`]).
    pub acc_nis_weight: f64,
    /// Exponentially weighted mean over about [`AID_NIS_WINDOW`] s of the lateral aid's NIS (1
    /// degree of freedom; below 1 where the aid's model-error terms exceed what the plant shows).
    pub aid_nis_mean: f64,
    /// True while `aid_nis_mean` exceeds the bound a matched run exceeds with probability
    /// [`HEALTH_FALSE_ALARM`] ([`ema_chi_square_bound`]): the footprint friction no longer agrees
    /// with the filter's mu_t, and mu_t is let move at `mu_t_change_std`.
    pub ground_change: bool,
    /// Exponentially weighted mean over about [`DRIFT_WINDOW`] s of the corrections of mu_t, one
    /// per set of readings (the change of its mean that the readings made).
    pub mu_t_drift_mean: f64,
    /// The variance that mean has where the ground wanders as the filter's random walk says: the
    /// same weights, squared, on the variance each set of readings took from mu_t's (where the
    /// model holds, the corrections are independent, each of variance what its update took).
    pub mu_t_drift_var: f64,
}

/// Length of the NIS running means: GPS fixes, or seconds for the encoders.
pub const NIS_WINDOW: f64 = 20.0;
/// Length of the running mean of the strapdown residual, s.
pub const ACC_NIS_WINDOW: f64 = 0.1;
/// Length of the running mean of the lateral aid's NIS, s.
pub const AID_NIS_WINDOW: f64 = 0.2;

/// Length of the running mean of mu_t's corrections ([`Consistency::mu_t_drift`]), s.
pub const DRIFT_WINDOW: f64 = 1.0;

/// False-alarm probability per evaluation of each monitor of [`Consistency::health`].
pub const HEALTH_FALSE_ALARM: f64 = 1e-9;

/// The bound [`Consistency::mu_t_drift`] (chi-square of one degree of freedom where the ground
/// wanders as the filter's random walk says) exceeds with probability [`HEALTH_FALSE_ALARM`].
pub fn drift_bound() -> f64 {
    static BOUND: std::sync::OnceLock<f64> = std::sync::OnceLock::new();
    *BOUND.get_or_init(|| standard_normal_quantile(1.0 - HEALTH_FALSE_ALARM / 2.0).powi(2))
}

/// The bound that an exponentially weighted mean (weight `w` per sample) of chi-square samples of
/// `dof` degrees of freedom exceeds with probability `alpha` (the mean matched to a scaled
/// chi-square of `dof (2 - w) / w` degrees of freedom, Wilson-Hilferty quantile).
pub fn ema_chi_square_bound(dof: f64, w: f64, alpha: f64) -> f64 {
    ema_chi_square_bound_at(dof, w, standard_normal_quantile(1.0 - alpha))
}

/// [`ema_chi_square_bound`] at the health monitors' [`HEALTH_FALSE_ALARM`], its normal quantile
/// computed once (the monitors ask for the bound at every step).
pub fn health_bound(dof: f64, w: f64) -> f64 {
    static HEALTH_Z: std::sync::OnceLock<f64> = std::sync::OnceLock::new();
    let z = *HEALTH_Z.get_or_init(|| standard_normal_quantile(1.0 - HEALTH_FALSE_ALARM));
    ema_chi_square_bound_at(dof, w, z)
}

/// [`ema_chi_square_bound`] for the standard normal quantile `z` of the false-alarm probability.
fn ema_chi_square_bound_at(dof: f64, w: f64, z: f64) -> f64 {
    let nu = dof * (2.0 - w) / w;
    let q = nu * (1.0 - 2.0 / (9.0 * nu) + z * (2.0 / (9.0 * nu)).sqrt()).powi(3);
    q / nu * dof
}

/// Quantile of the standard normal distribution (Acklam's rational approximation, relative error
/// below 1.2e-9).
pub fn standard_normal_quantile(p: f64) -> f64 {
    const A: [f64; 6] = [
        -3.969683028665376e1,
        2.209460984245205e2,
        -2.759285104469687e2,
        1.38357751867269e2,
        -3.066479806614716e1,
        2.506628277459239,
    ];
    const B: [f64; 5] =
        [-5.447609879822406e1, 1.615858368580409e2, -1.556989798598866e2, 6.680131188771972e1, -1.328068155288572e1];
    const C: [f64; 6] = [
        -7.784894002430293e-3,
        -3.223964580411365e-1,
        -2.400758277161838,
        -2.549732539343734,
        4.374664141464968,
        2.938163982698783,
    ];
    const D: [f64; 4] = [7.784695709041462e-3, 3.224671290700398e-1, 2.445134137142996, 3.754408661907416];
    let tail = |q: f64| {
        (((((C[0] * q + C[1]) * q + C[2]) * q + C[3]) * q + C[4]) * q + C[5])
            / ((((D[0] * q + D[1]) * q + D[2]) * q + D[3]) * q + 1.0)
    };
    if p < 0.02425 {
        tail((-2.0 * p.ln()).sqrt())
    } else if p > 1.0 - 0.02425 {
        -tail((-2.0 * (1.0 - p).ln()).sqrt())
    } else {
        let q = p - 0.5;
        let r = q * q;
        (((((A[0] * r + A[1]) * r + A[2]) * r + A[3]) * r + A[4]) * r + A[5]) * q
            / (((((B[0] * r + B[1]) * r + B[2]) * r + B[3]) * r + B[4]) * r + 1.0)
    }
}

impl Consistency {
    /// The running mean of mu_t's corrections, squared, over the variance it has where the ground
    /// wanders as the filter's random walk says: chi-square of one degree of freedom there (mean
    /// 1), and larger where the readings keep moving mu_t the same way, faster than the walk
    /// lets it follow. 0 while mu_t is not learnt, and between readings further apart than
    /// [`AID_AVERAGING_MAX`] (there the aid's error is the same from one reading to the next, and
    /// the corrections are not independent).
    pub fn mu_t_drift(&self) -> f64 {
        if self.mu_t_drift_var > 0.0 {
            self.mu_t_drift_mean * self.mu_t_drift_mean / self.mu_t_drift_var
        } else {
            0.0
        }
    }

    /// Takes the correction `delta` of mu_t's mean by one set of readings, and `taken`, the
    /// variance the readings took from mu_t's, into the running mean of weight `w`.
    pub(crate) fn record_mu_t_correction(&mut self, delta: f64, taken: f64, w: f64) {
        self.mu_t_drift_mean += w * (delta - self.mu_t_drift_mean);
        self.mu_t_drift_var = (1.0 - w).powi(2) * self.mu_t_drift_var + w * w * taken.max(0.0);
    }

    /// The health of the estimate: the largest of the running means of the GPS innovations and
    /// of the strapdown residual, each divided by the bound it exceeds with probability
    /// [`HEALTH_FALSE_ALARM`] when the filter's model matches the sensors, and of
    /// [`Consistency::mu_t_drift`] over [`drift_bound`]. Below 1: consistent. Above 1: the
    /// readings disagree with the model (a mounting, noise figure, terrain or sensor fault, or
    /// ground that changes faster than mu_t's random walk), and the filter's own standard
    /// deviations no longer describe its error.
    pub fn health(&self) -> f64 {
        static GPS_BOUND: std::sync::OnceLock<f64> = std::sync::OnceLock::new();
        let gps = *GPS_BOUND.get_or_init(|| health_bound(2.0, 1.0 / NIS_WINDOW));
        let gps_health = if self.gps_fixes >= NIS_WINDOW as u64 { self.gps_nis_mean / gps } else { 0.0 };
        let acc_health =
            if self.acc_nis_weight > 0.0 { self.acc_nis_mean / health_bound(2.0, self.acc_nis_weight) } else { 0.0 };
        gps_health.max(acc_health).max(self.mu_t_drift() / drift_bound())
    }
}

/// Estimated pose and twist of C at one instant, with the filter's own uncertainty.
#[derive(Default, Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Estimate {
    /// Time the estimate refers to, s.
    pub t: f64,
    /// Pose of C, m and rad (heading continuous, not wrapped), and its body-frame twist, m/s and
    /// rad/s.
    pub planar: PlanarState,
    /// Yaw acceleration from the last readings (strapdown least squares), rad/s^2.
    pub theta_ddot: f64,
    /// Slip angle atan(v_lat/v), rad; 0 at rest (same definition as the plant's).
    pub alpha: f64,
    /// Estimated slip ratios of the left and right track.
    pub slip: [f64; 2],
    /// The ground's lateral friction coefficient mu_t and its std.
    pub mu_t: f64,
    pub std_mu_t: f64,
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
    /// Covariances of (x, y), (x, theta), (y, theta): with the stds, the full covariance of the
    /// pose, m^2, m rad, m rad.
    pub cov_x_y: f64,
    pub cov_x_theta: f64,
    pub cov_y_theta: f64,
    /// Strapdown least-squares residual norm of the last readings, m/s^2.
    pub acc_residual: f64,
    /// Consistency monitoring.
    pub consistency: Consistency,
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testsim::Rng;

    #[test]
    fn the_process_noise_grows_with_the_interval_up_to_its_full_psd() {
        // (interval s, share of the PSDs): in proportion up to PSD_FULL_INTERVAL, in full beyond
        for (dt, share) in [(0.0, 0.0), (1e-3, 0.1), (2e-3, 0.2), (5e-3, 0.5), (1e-2, 1.0), (2e-2, 1.0), (0.1, 1.0)] {
            assert!((FilterSettings::psd_share(dt) - share).abs() < 1e-12, "{dt}: {}", FilterSettings::psd_share(dt));
        }
    }

    #[test]
    fn normal_quantiles_match_the_tables() {
        // (p, quantile) from the standard tables
        for (p, q) in [(0.5, 0.0), (0.975, 1.959963985), (0.001, -3.090232306), (1.0 - 1e-6, 4.753424309)] {
            assert!((standard_normal_quantile(p) - q).abs() < 1e-6, "{p}: {}", standard_normal_quantile(p));
        }
    }

    #[test]
    fn ema_bound_is_exceeded_at_its_rate_by_a_running_mean_of_chi_square_samples() {
        // w = 1: the chi-square quantile itself, -2 ln(alpha) for 2 degrees of freedom
        let exact = -2.0 * 1e-3f64.ln();
        assert!((ema_chi_square_bound(2.0, 1.0, 1e-3) / exact - 1.0).abs() < 0.03);
        // a running mean over 20 samples of chi-square(2) samples, two million of them
        let (w, alpha) = (0.05, 1e-3);
        let bound = ema_chi_square_bound(2.0, w, alpha);
        let mut rng = Rng::new(7);
        let (mut mean, mut above, n) = (2.0, 0usize, 2_000_000);
        for _ in 0..n {
            let sample = rng.gauss().powi(2) + rng.gauss().powi(2);
            mean += w * (sample - mean);
            above += (mean > bound) as usize;
        }
        let rate = above as f64 / n as f64;
        assert!(rate > alpha / 3.0 && rate < alpha * 3.0, "bound {bound}: exceeded at rate {rate}");
    }

    #[test]
    fn the_health_bound_is_the_general_bound_at_the_health_false_alarm() {
        // (dof, weight): the GPS, accelerometer and aid monitors' kinds
        for (dof, w) in [(2.0, 1.0 / NIS_WINDOW), (2.0, 0.01), (1.0, 1e-6), (1.0, 1.0)] {
            assert_eq!(health_bound(dof, w), ema_chi_square_bound(dof, w, HEALTH_FALSE_ALARM), "{dof} {w}");
        }
    }

    #[test]
    fn health_is_the_worse_monitor_over_its_bound_and_ignores_the_first_fixes() {
        let gps = ema_chi_square_bound(2.0, 1.0 / NIS_WINDOW, HEALTH_FALSE_ALARM);
        let acc = ema_chi_square_bound(2.0, 0.01, HEALTH_FALSE_ALARM);
        let c = Consistency {
            gps_nis_mean: gps,
            gps_fixes: 100,
            acc_nis_mean: acc / 2.0,
            acc_nis_weight: 0.01,
            ..Default::default()
        };
        assert!((c.health() - 1.0).abs() < 1e-12);
        let c = Consistency { gps_fixes: 3, gps_nis_mean: 1e3, ..c };
        assert!((c.health() - 0.5).abs() < 1e-12, "{}", c.health());
        // mu_t's drift over its bound, where it is the worse monitor
        let drifting = Consistency { mu_t_drift_mean: 2.0, mu_t_drift_var: 2.0 / drift_bound(), ..c };
        assert!((drifting.mu_t_drift() / drift_bound() - 2.0).abs() < 1e-12);
        assert!((drifting.health() - 2.0).abs() < 1e-12, "{}", drifting.health());
        // nothing learnt (no variance taken): no drift
        assert_eq!(Consistency { mu_t_drift_mean: 1.0, ..c }.mu_t_drift(), 0.0);
    }

    #[test]
    fn the_drift_bound_is_the_chi_square_quantile_of_the_health_false_alarm() {
        // chi-square(1) exceeds q with probability erfc(sqrt(q / 2)): 1e-9 at q = 37.3245 (tables)
        assert!((drift_bound() - 37.3245).abs() < 1e-3, "{}", drift_bound());
    }

    #[test]
    fn the_drift_of_corrections_as_the_model_says_is_chi_square_and_of_one_way_ones_far_above() {
        // corrections as the filter's model has them: independent, each normal of the variance
        // its update took (here varying over four decades, as while mu_t is learnt): mu_t_drift
        // is chi-square of one degree of freedom at every step, mean 1
        // (a window of 50 samples: 20 000 windows in a million)
        let mut rng = Rng::new(11);
        let (mut c, mut sum, mut above, n) = (Consistency::default(), 0.0, 0usize, 1_000_000);
        for k in 0..n {
            let taken = 1e-8 * 10f64.powf(4.0 * ((k as f64) * 1e-4).sin().abs());
            c.record_mu_t_correction(taken.sqrt() * rng.gauss(), taken, if k == 0 { 1.0 } else { 0.02 });
            sum += c.mu_t_drift();
            above += (c.mu_t_drift() > 6.635) as usize; // chi-square(1) exceeds 6.635 with probability 0.01
        }
        let mean = sum / n as f64;
        assert!((mean - 1.0).abs() < 0.05, "mean {mean}");
        let rate = above as f64 / n as f64;
        assert!(rate > 0.004 && rate < 0.02, "above the 1 % quantile at rate {rate}");
        // corrections that keep one sign, one standard deviation each: the ground moves faster
        // than the walk lets mu_t follow; within three windows (at 1 ms, from the first
        // correction's full weight) the drift exceeds its bound
        let w = 1e-3 / DRIFT_WINDOW;
        let mut c = Consistency::default();
        for k in 0..(3.0 * DRIFT_WINDOW / 1e-3) as usize {
            c.record_mu_t_correction(1e-4, 1e-8, if k == 0 { 1.0 } else { w });
        }
        assert!(c.mu_t_drift() > drift_bound(), "{}", c.mu_t_drift());
        assert!(c.health() > 1.0);
    }
}
