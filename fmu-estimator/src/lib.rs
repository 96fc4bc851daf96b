//! `TrackedVehicleEstimator.fmu`: the sensing system of the paper's section
//! 3.1 as an FMI 2.0 Co-Simulation unit.
//!
//! Glue only: the strapdown and the filter are in the `estimation` crate, the
//! C ABI in `fmi2`.
//!
//! **Timing (no direct feedthrough).** `fmi2DoStep(t, h)` consumes the
//! readings set before it, taken at `t`: it propagates the filter from the
//! previous communication point to `t` with them, corrects it, and sets the
//! outputs to the estimate extrapolated to `t + h`. Outputs never depend on
//! inputs set at the same communication point, so a Jacobi master and an
//! ordered master feed the controller the same estimate. In initialization
//! mode the outputs are the prior at the GPS inputs then set (position from
//! the antenna, heading `theta0`); they stay so until the first step.

use estimation::{
    AccModel, Estimate, Estimator, FilterSettings, GpsFix, InitialState, LateralAid, Readings, SensorGeometry,
};
use fmi2::{Context, Model, ModelError, ModelInfo, Variable};
use fmu_common::bind;
use serde::{Deserialize, Serialize};
use vehicle::sensors::{gps_sample_at, gps_sample_time, GpsSample};
use vehicle::{PlantParams, SensorParams};

/// The model of the accelerometer readings: the plant's `acc_point_sample` (false: means over the
/// last step) and, with point samples, `hold_end_readings` (hold each over the step that ends at it,
/// or interpolate).
fn acc_model(point_sample: bool, hold_end: bool) -> AccModel {
    match (point_sample, hold_end) {
        (false, _) => AccModel::StepMean,
        (true, true) => AccModel::PointHold,
        (true, false) => AccModel::PointLinear,
    }
}

/// Raw inputs at the current communication point.
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize)]
pub struct Inputs {
    pub acc: [[f64; 2]; 3],
    pub gps: [f64; 2],
    pub enc: [f64; 2],
    /// Input `gps_valid`: 0 while the receiver has no fix (a dropout).
    pub gps_valid: f64,
    /// Input `gps_fix_count`: the plant's count of GPS fixes ([`GPS_FIX_COUNT_UNCONNECTED`] when not
    /// connected): a count n > 0 names the plant's fix n, the sample of index n - 1.
    pub gps_fix_count: i32,
}

/// The start value of the input `gps_fix_count`: not connected (so is any negative value).
pub const GPS_FIX_COUNT_UNCONNECTED: i32 = -1;

/// One estimator instance.
#[derive(Clone, Serialize, Deserialize)]
pub struct TrackedVehicleEstimator {
    /// The sensor group shared with the plant (mounting, noise figures, `acc_point_sample`; the
    /// plant's `seed` is not a parameter here).
    pub sensors: SensorParams,
    /// Sprocket radius `r` and tread `b` for the encoders, m.
    pub sprocket_radius: f64,
    pub tread: f64,
    /// Parameter `hold_end_readings`.
    pub hold_end_readings: bool,
    pub init: InitialState,
    pub use_encoders: bool,
    /// Process noise densities (see `FilterSettings`).
    pub accel_psd: f64,
    pub yaw_accel_psd: f64,
    /// The lateral-velocity aid from the footprint friction, when `use_lateral_aid`.
    pub use_lateral_aid: bool,
    pub lateral_aid: LateralAid,
    /// Slip model of the encoders (see `FilterSettings`).
    pub slip_std: f64,
    pub slip_corr_time: f64,
    pub inputs: Inputs,
    /// The outputs: the prior in initialization mode, then the estimate at the end of the last step.
    pub out: Estimate,
    /// GPS fixes the filter has used since `fmi2ExitInitializationMode` (the local `gps_fixes_used`).
    pub gps_fixes_used: u64,
    /// Parameter `h_design`: the longest communication step whose estimate is extrapolated to the
    /// step's end, s ([`DESIGN_STEP`] by default).
    pub h_design: f64,
    /// Output `step_beyond_design`: a step longer than `h_design` has been taken.
    pub step_beyond_design: bool,
    /// Output `state_age`: how long before the communication point the estimate stands, s (0 up to
    /// `h_design`, the step beyond it).
    pub state_age: f64,
}

/// The default of `h_design`, s: the longest step whose estimate is extrapolated over the step,
/// from readings that end at its start, to the step's end. In a closed loop that step is when the
/// commands change what the readings show, and the readings held cannot know it: extrapolated
/// so, the paper's turn (8 m/s on the 10 m circle) is 0.59 cm from its path at 1 and 2 ms, 11 cm
/// at 4 ms and 1.45 m at 10 ms with exact sensors. Beyond it the estimate is the posterior at the
/// step's start (output `state_age` = the step), which the controller carries to the step's end
/// with the commands it knows acted.
pub const DESIGN_STEP: f64 = 0.002;

/// The engine of a run (held by the FMI layer from `fmi2ExitInitializationMode` on): the filter
/// and the GPS samples it has used.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EstimatorRun {
    pub estimator: Estimator,
    /// Index of the last GPS sample the filter has used.
    pub last_gps_sample: Option<u64>,
}

impl TrackedVehicleEstimator {
    fn settings(&self) -> FilterSettings {
        let noise = &self.sensors;
        let mut s = FilterSettings::from_sensor_noise(noise.acc_noise_std, noise.gps_noise_std, noise.enc_noise_std);
        s.acc_model = acc_model(noise.acc_point_sample, self.hold_end_readings);
        s.acc_sample_period = noise.acc_sample_period;
        s.use_encoders = self.use_encoders;
        s.accel_psd = self.accel_psd;
        s.yaw_accel_psd = self.yaw_accel_psd;
        s.lateral_aid = self.use_lateral_aid.then_some(self.lateral_aid);
        s.slip_std = self.slip_std;
        s.slip_corr_time = self.slip_corr_time;
        s
    }

    /// The sensor geometry the filter is told: the shared mounting points, `r` and `b`.
    fn geometry(&self) -> SensorGeometry {
        SensorGeometry { mounting: self.sensors.mounting, sprocket_radius: self.sprocket_radius, tread: self.tread }
    }

    fn build(&self) -> Result<Estimator, String> {
        Estimator::new(self.geometry(), self.settings(), self.init.clone())
    }

    /// The GPS sample at the inputs at time `t` of a run started at `start`: its index and age, s;
    /// `None` before the plant's first fix. With the input `gps_fix_count` connected (a count n
    /// from 1 to `i32::MAX - 1`) the sample is the plant's fix n, index n - 1, taken at
    /// `start + (n - 1) gps_period` (at `t` when `gps_period = 0`); a count of 0 means no fix yet.
    /// Not connected (a negative count) or saturated (`i32::MAX`), the sample is rebuilt from the
    /// plant's own clock, [`gps_sample_at`], which names the same samples when both run from the
    /// same start time with the same `gps_period`.
    fn gps_sample(&self, t: f64, start: f64) -> Option<(u64, f64)> {
        let period = self.sensors.gps_period;
        let sample = match self.inputs.gps_fix_count {
            0 => return None,
            n if n > 0 && n < i32::MAX => {
                let index = (n - 1) as u64;
                let time = if period > 0.0 { gps_sample_time(index, start, period) } else { t };
                GpsSample { index, time }
            }
            _ => gps_sample_at(t, start, period),
        };
        Some((sample.index, (t - sample.time).max(0.0)))
    }

    /// The readings at time `t` of a run started at `start`: a GPS fix only when its sample is new
    /// (not `last_gps_sample`) and the receiver has one; with the index of that fresh sample.
    fn readings(&self, t: f64, start: f64, last_gps_sample: Option<u64>) -> (Readings, Option<u64>) {
        let sample = self.gps_sample(t, start).filter(|&(k, _)| last_gps_sample != Some(k));
        let fresh = sample.filter(|_| self.inputs.gps_valid > 0.5);
        let gps = fresh.map(|(_, age)| GpsFix { position: self.inputs.gps, age });
        (Readings { acc: self.inputs.acc, gps, enc: self.inputs.enc }, fresh.map(|(k, _)| k))
    }
}

/// An output of the estimate, without direct feedthrough; in initialization mode it is the prior
/// placed at the GPS inputs.
fn estimate(output: Variable<TrackedVehicleEstimator>) -> Variable<TrackedVehicleEstimator> {
    output.depends_on(&[]).initially_depends_on(&["gps_x", "gps_y"])
}

/// The inputs: the plant's sensor outputs, the GPS validity flag and the plant's count of GPS fixes.
pub const INPUTS: &[&str] = &[
    "acc1_x",
    "acc1_y",
    "acc2_x",
    "acc2_y",
    "acc3_x",
    "acc3_y",
    "gps_x",
    "gps_y",
    "enc_l",
    "enc_r",
    "gps_valid",
    "gps_fix_count",
];
const NONNEG: Option<f64> = Some(0.0);
const NONE: Option<f64> = None;

impl Model for TrackedVehicleEstimator {
    type Running = EstimatorRun;

    fn info() -> ModelInfo {
        fmu_common::model_info(
            "TrackedVehicleEstimator",
            "Pose and twist of a tracked vehicle from a gyroscope-free IMU (three biaxial accelerometers, least-squares strapdown), GPS and track encoders, fused by an extended Kalman filter",
        )
    }

    fn new() -> Self {
        let defaults = FilterSettings::default();
        // The parameters shared with the plant start at the plant's defaults.
        let vehicle = PlantParams::default();
        let terrain = vehicle.terrain;
        TrackedVehicleEstimator {
            sensors: SensorParams::default(),
            sprocket_radius: vehicle.vehicle.r,
            tread: vehicle.vehicle.b,
            hold_end_readings: true,
            init: InitialState::default(),
            // Off by default: a slip ratio modelled as zero-mean noise biases the
            // yaw rate in a steady turn, where the inner track brakes (measured
            // in the loop: heading RMS 1.1 deg with, 0.45 without, at 1 m/s).
            use_encoders: false,
            accel_psd: defaults.accel_psd,
            yaw_accel_psd: defaults.yaw_accel_psd,
            use_lateral_aid: true,
            lateral_aid: LateralAid { mu_t: terrain.mu_t, g: terrain.g, l: vehicle.vehicle.l, ..LateralAid::default() },
            slip_std: defaults.slip_std,
            slip_corr_time: defaults.slip_corr_time,
            inputs: Inputs { gps_valid: 1.0, gps_fix_count: GPS_FIX_COUNT_UNCONNECTED, ..Inputs::default() },
            out: Estimate::default(),
            gps_fixes_used: 0,
            h_design: DESIGN_STEP,
            step_beyond_design: false,
            state_age: 0.0,
        }
    }

    fn variables() -> Vec<Variable<Self>> {
        let m = Some("m");
        let ms = Some("m/s");
        let ms2 = Some("m/s2");
        let rad = Some("rad");
        let rads = Some("rad/s");
        let mut vars = vec![
            // Inputs: the plant's sensor outputs.
            bind!(Variable::input("acc1_x", "Accelerometer 1 reading, body x (specific force; see acc_point_sample)", ms2), |s: Self| &mut s.inputs.acc[0][0]),
            bind!(Variable::input("acc1_y", "Accelerometer 1 reading, body y", ms2), |s: Self| &mut s.inputs.acc[0][1]),
            bind!(Variable::input("acc2_x", "Accelerometer 2 reading, body x", ms2), |s: Self| &mut s.inputs.acc[1][0]),
            bind!(Variable::input("acc2_y", "Accelerometer 2 reading, body y", ms2), |s: Self| &mut s.inputs.acc[1][1]),
            bind!(Variable::input("acc3_x", "Accelerometer 3 reading, body x", ms2), |s: Self| &mut s.inputs.acc[2][0]),
            bind!(Variable::input("acc3_y", "Accelerometer 3 reading, body y", ms2), |s: Self| &mut s.inputs.acc[2][1]),
            bind!(Variable::input("gps_x", "GPS antenna position, inertial x (held between samples)", m), |s: Self| &mut s.inputs.gps[0]),
            bind!(Variable::input("gps_y", "GPS antenna position, inertial y (held between samples)", m), |s: Self| &mut s.inputs.gps[1]),
            bind!(Variable::input("enc_l", "Left track encoder: sprocket angular velocity", rads), |s: Self| &mut s.inputs.enc[0]),
            bind!(Variable::input("enc_r", "Right track encoder: sprocket angular velocity", rads), |s: Self| &mut s.inputs.enc[1]),
            bind!(Variable::input("gps_valid", "1 while the GPS has a fix, 0 during a dropout (the GPS inputs are then ignored and the filter dead-reckons)", None), |s: Self| &mut s.inputs.gps_valid)
                .range(Some(0.0), Some(1.0)),
            // Outputs: the estimate at the end of the last step (same meaning as the plant's outputs).
            estimate(bind!(Variable::output("x", "Estimated inertial x of the centre of mass C", m), |s: Self| s.out.planar.pose.x)),
            estimate(bind!(Variable::output("y", "Estimated inertial y of C", m), |s: Self| s.out.planar.pose.y)),
            estimate(bind!(Variable::output("theta", "Estimated heading (continuous, not wrapped)", rad), |s: Self| s.out.planar.pose.theta)),
            estimate(bind!(Variable::output("v", "Estimated body-frame forward velocity of C", ms), |s: Self| s.out.planar.twist.v)),
            estimate(bind!(Variable::output("v_lat", "Estimated body-frame lateral velocity of C", ms), |s: Self| s.out.planar.twist.v_lat)),
            estimate(bind!(Variable::output("omega", "Estimated yaw rate", rads), |s: Self| s.out.planar.twist.omega)),
            estimate(bind!(Variable::output("theta_ddot", "Yaw acceleration of the last readings (strapdown least squares)", Some("rad/s2")), |s: Self| s.out.theta_ddot)),
            estimate(bind!(Variable::output("alpha", "Estimated slip angle atan(v_lat / v)", rad), |s: Self| s.out.alpha)),
            estimate(bind!(Variable::output("slip_l", "Estimated slip ratio of the left track (the plant's sigma_l)", None), |s: Self| s.out.slip[0])),
            estimate(bind!(Variable::output("slip_r", "Estimated slip ratio of the right track (the plant's sigma_r)", None), |s: Self| s.out.slip[1])),
            estimate(bind!(Variable::output("std_x", "Standard deviation of the x estimate", m), |s: Self| s.out.std_x)),
            estimate(bind!(Variable::output("std_y", "Standard deviation of the y estimate", m), |s: Self| s.out.std_y)),
            estimate(bind!(Variable::output("std_theta", "Standard deviation of the heading estimate", rad), |s: Self| s.out.std_theta)),
            estimate(bind!(Variable::output("std_v", "Standard deviation of the v estimate", ms), |s: Self| s.out.std_v)),
            estimate(bind!(Variable::output("std_omega", "Standard deviation of the yaw-rate estimate", rads), |s: Self| s.out.std_omega)),
            estimate(bind!(Variable::output("cov_x_y", "Covariance of the x and y estimates (with std_x, std_y, std_theta and the two below: the pose covariance)", Some("m2")), |s: Self| s.out.cov_x_y)),
            estimate(bind!(Variable::output("cov_x_theta", "Covariance of the x and heading estimates", Some("m.rad")), |s: Self| s.out.cov_x_theta)),
            estimate(bind!(Variable::output("cov_y_theta", "Covariance of the y and heading estimates", Some("m.rad")), |s: Self| s.out.cov_y_theta)),
            estimate(bind!(Variable::output("nis_gps", "Running mean of the normalised innovation squared of the GPS fixes over about 20 fixes (2 when the filter's model matches the sensors)", None), |s: Self| s.out.consistency.gps_nis_mean)),
            estimate(bind!(Variable::output("nis_enc", "Running mean of the normalised innovation squared of the encoders over about 20 s (1 when the filter's model matches the sensors; slip jumps raise it)", None), |s: Self| s.out.consistency.enc_nis_mean)),
            estimate(bind!(Variable::output("health", "Consistency of the readings with the filter's model: the largest of the running mean of the GPS innovations (nis_gps), of the strapdown residual (acc_nis) and of mu_t_drift, each over the bound it exceeds with probability 1e-9 in a matched run. Below 1: the std_* outputs describe the error. Above 1: a parameter that must equal the plant's does not (sensor mounting, noise figures, mu_t, l, g), the ground changes faster than mu_t_rate_std lets mu_t_est follow, or a sensor is faulty; the estimate is then not to be trusted", None), |s: Self| s.out.consistency.health())),
            estimate(bind!(Variable::output("acc_nis", "Running mean over about 0.1 s of the normalised strapdown residual |a - A z|^2 / acc_noise_std^2 (2 when the three accelerometers agree with their mounting and noise figure)", None), |s: Self| s.out.consistency.acc_nis_mean)),
            estimate(bind!(Variable::output("acc_residual", "Residual norm of the strapdown least-squares fit of the last readings (consistency of the three accelerometers)", ms2), |s: Self| s.out.acc_residual)),
            // Parameters: the sensor group, r and b (declared with the plant's: same names, defaults and ranges).
        ];
        vars.extend(fmu_common::sensor_geometry());
        vars.extend([
            bind!(fmu_common::R.bind(), |s: Self| &mut s.sprocket_radius),
            bind!(fmu_common::B.bind(), |s: Self| &mut s.tread),
            fmu_common::acc_point_sample(),
            bind!(Variable::boolean_parameter("hold_end_readings", "With acc_point_sample: true holds each reading over the step that ends at it (the plant's samples are taken under the drive that acted up to the communication point); false interpolates linearly between consecutive readings"), |s: Self| &mut s.hold_end_readings),
        ]);
        vars.extend(fmu_common::sensor_figures());
        vars.extend([
            // Parameters: the filter's models.
            bind!(Variable::parameter("accel_psd", "Process noise: PSD of unmodelled body acceleration, m^2/s^3, between readings 10 ms or more apart; closer readings take it in proportion to their interval", None), |s: Self| &mut s.accel_psd).range(NONNEG, NONE),
            bind!(Variable::parameter("yaw_accel_psd", "Process noise: PSD of unmodelled yaw acceleration, rad^2/s^3, scaled with the interval as accel_psd", None), |s: Self| &mut s.yaw_accel_psd).range(NONNEG, NONE),
            bind!(Variable::boolean_parameter("use_encoders", "Fuse the track encoders (each track's slip ratio is a Gauss-Markov state of the filter). Off by default: a zero-mean slip model biases the yaw rate in a steady turn, where the inner track brakes"), |s: Self| &mut s.use_encoders),
            bind!(Variable::parameter("slip_std", "Encoders: stationary standard deviation of each track's slip ratio (a first-order Gauss-Markov state)", None), |s: Self| &mut s.slip_std).range(NONNEG, NONE),
            bind!(Variable::parameter("slip_corr_time", "Encoders: correlation time of the slip ratio (0: white)", Some("s")), |s: Self| &mut s.slip_corr_time).range(NONNEG, NONE),
            bind!(Variable::boolean_parameter("use_lateral_aid", "Aid the lateral velocity with the footprint friction read backwards: v_lat = -a_Cy l |omega| / (2 mu_t g) while the instantaneous centre lies on the footprint (eq. 25); on by default: it makes the heading observable at tramming speed (a heading error and a lateral-velocity error of v dtheta give the same track over the ground); it assumes the terrain's mu_t, g and l, so a terrain mismatch biases it within lateral_aid_std"), |s: Self| &mut s.use_lateral_aid),
            bind!(fmu_common::MU_T_DIVISOR.bind(), |s: Self| &mut s.lateral_aid.mu_t),
            bind!(fmu_common::G.bind(), |s: Self| &mut s.lateral_aid.g),
            bind!(fmu_common::L.bind(), |s: Self| &mut s.lateral_aid.l),
            bind!(Variable::parameter("lateral_aid_std", "Uncertainty of the lateral aid independent of its size (unmodelled lateral forces)", ms), |s: Self| &mut s.lateral_aid.std).range(Some(1e-9), NONE),
            bind!(Variable::parameter("lateral_aid_rel_std", "Uncertainty of the lateral aid relative to the lateral velocity it predicts: what the state mu_t does not explain (how the load spreads over the footprint, unmodelled lateral forces)", None), |s: Self| &mut s.lateral_aid.rel_std).range(Some(0.0), NONE),
            // Parameters: initialisation (the position comes from the first GPS fix).
            bind!(fmu_common::THETA0.bind(), |s: Self| &mut s.init.theta),
            bind!(Variable::parameter("theta0_std", "Standard deviation of the initial heading", rad), |s: Self| &mut s.init.theta_std).range(Some(1e-9), Some(1e3)),
            bind!(fmu_common::V0.bind(), |s: Self| &mut s.init.twist[0]),
            bind!(fmu_common::OMEGA0.bind(), |s: Self| &mut s.init.twist[2]),
        ]);
        vars.extend(gps_protocol());
        vars.extend(friction_learning());
        // Appended last, so that the value references of every earlier variable stay.
        vars.extend(design_step());
        vars.push(
            bind!(Variable::output("state_age", "How long before the communication point the estimate stands: 0 after a step up to h_design (the estimate is extrapolated to the step's end), the step after a longer one (the posterior at its start). Wire it to the controller's input of the same name", Some("s")), |s: Self| s.state_age)
                .depends_on(&[]),
        );
        vars.push(estimate(bind!(Variable::output("mu_t_drift", "Whether the ground moves faster than mu_t's random walk (mu_t_rate_std) lets mu_t_est follow: the running mean over about 1 s of the corrections the readings make to mu_t_est, squared, over the variance it has where the ground wanders as that walk says (chi-square of one degree of freedom there, mean 1; 0 while mu_t is not learnt, and at steps longer than 10 ms, where the aid's error is the same from one reading to the next). Above its 1e-9 bound, about 37, mu_t_std no longer describes the error of mu_t_est, and health exceeds 1: set mu_t_rate_std to how fast the ground changes", None), |s: TrackedVehicleEstimator| s.out.consistency.mu_t_drift())));
        vars
    }

    fn start(&mut self, ctx: &Context) -> Result<EstimatorRun, ModelError> {
        let estimator = self.build().map_err(ModelError::Error)?;
        self.out = estimator.initial_estimate(ctx.time(), self.inputs.gps);
        self.gps_fixes_used = 0;
        self.state_age = 0.0;
        Ok(EstimatorRun { estimator, last_gps_sample: None })
    }

    /// The filter the parameters build (`None` if they do not), for the prior of initialization mode.
    fn preview(&self, _ctx: &Context) -> Option<EstimatorRun> {
        self.build().ok().map(|estimator| EstimatorRun { estimator, last_gps_sample: None })
    }

    /// The prior placed at the GPS inputs (the default estimate if the parameters build no filter).
    fn initial_outputs(&mut self, preview: Option<&EstimatorRun>, ctx: &Context) {
        self.out = preview.map(|r| r.estimator.initial_estimate(ctx.start_time(), self.inputs.gps)).unwrap_or_default();
    }

    fn do_step(&mut self, run: &mut EstimatorRun, ctx: &Context, step: f64) -> Result<(), ModelError> {
        if step > estimation::max_interval() {
            return Err(ModelError::Error(format!(
                "the largest communication step this estimator accepts is {} s",
                estimation::max_interval()
            )));
        }
        let time = ctx.time();
        let (readings, sample) = self.readings(time, ctx.start_time(), run.last_gps_sample);
        // beyond h_design the posterior at the readings' time, which the controller carries over
        // the step
        let beyond = step > self.h_design;
        self.out = run.estimator.step(time, &readings, if beyond { time } else { time + step })?;
        self.state_age = if beyond { step } else { 0.0 };
        if sample.is_some() {
            run.last_gps_sample = sample;
            self.gps_fixes_used = self.gps_fixes_used.saturating_add(1);
        }
        self.step_beyond_design |= beyond;
        Ok(())
    }
    // Outputs change only in initialization mode (the prior at the GPS inputs) and at steps:
    // `update_outputs` has nothing to do.
}

/// The communication steps the estimator is designed for, and what it says beyond them.
#[rustfmt::skip]
fn design_step() -> Vec<Variable<TrackedVehicleEstimator>> {
    vec![
        bind!(Variable::parameter("h_design", "The longest communication step whose estimate is extrapolated to the step's end, from readings that end at the step's start (2 ms: in a closed loop the commands change over the step, which the readings cannot know; so extrapolated, the paper's turn at 8 m/s is 11 cm off its path at 4 ms, 1.4 m at 10 ms). After a longer step the estimate is the posterior at the step's start, and the output state_age says how old it is: a controller carries it to the step's end with the commands it knows acted (this project's controller through its input state_age)", Some("s")), |s: TrackedVehicleEstimator| &mut s.h_design).range(Some(1e-6), Some(estimation::max_interval())),
        bind!(Variable::boolean_output("step_beyond_design", "True once a communication step longer than h_design was taken (from then on the estimate of such a step is the posterior at its start; see state_age)"), |s: TrackedVehicleEstimator| s.step_beyond_design).depends_on(&[]),
    ]
}

/// The GPS protocol with the plant: the input `gps_fix_count` and the local `gps_fixes_used`
/// (appended after every other variable, so that the value references declared before keep
/// their values).
fn gps_protocol() -> Vec<Variable<TrackedVehicleEstimator>> {
    vec![
        bind!(
            Variable::integer_input(
                "gps_fix_count",
                "The plant's gps_fix_count: GPS fixes taken since initialization, the one in gps_x, gps_y the \
             last. The inputs are a fresh fix when the count differs from the one last used (and gps_valid \
             is 1); fix n was taken at startTime + (n - 1) gps_period (at the communication point when \
             gps_period = 0), which gives its age; 0: no fix yet. -1 (the start value): not connected, and \
             so is 2147483647 (the plant's count saturated): the fixes are then told from \
             the plant's clock rebuilt from this unit's own time (sample k at startTime + k gps_period, a \
             communication point short of an instant by at most 1e-6 gps_period having reached it; with \
             gps_period = 0 a fresh fix at every communication point at least a microsecond after the \
             last), the same fixes when both units start together with the same gps_period",
            ),
            |s: TrackedVehicleEstimator| &mut s.inputs.gps_fix_count
        )
        .range(Some(f64::from(GPS_FIX_COUNT_UNCONNECTED)), None),
        Variable::integer_local(
            "gps_fixes_used",
            "Diagnostic: GPS fixes the filter has used since initialization (fresh fixes while gps_valid is \
             1; saturates at 2147483647)",
            |s: &TrackedVehicleEstimator| i32::try_from(s.gps_fixes_used).unwrap_or(i32::MAX),
        ),
    ]
}

/// The ground's lateral friction as a state of the filter: what it learns (outputs, appended after
/// the variables of earlier versions so that their value references stay) and how it may move.
fn friction_learning() -> Vec<Variable<TrackedVehicleEstimator>> {
    vec![
        estimate(bind!(Variable::output("mu_t_est", "Lateral friction coefficient of the ground as the filter has learnt it from the turns (the footprint friction against the GPS course and the accelerometers): wire it into the controller's input of the same name. It stays at mu_t on straight runs, where nothing informs it, and its std then grows towards mu_t_prior_std", None), |s: TrackedVehicleEstimator| s.out.mu_t)),
        estimate(bind!(Variable::output("mu_t_std", "Standard deviation of mu_t_est", None), |s: TrackedVehicleEstimator| s.out.std_mu_t)),
        bind!(Variable::parameter("mu_t_prior_std", "Prior standard deviation of the ground's mu_t about the parameter mu_t, and the largest it may grow to where nothing informs it (0: mu_t is known exactly and not learnt)", None), |s: TrackedVehicleEstimator| &mut s.lateral_aid.mu_t_std).range(NONNEG, Some(1.0)),
        bind!(Variable::parameter("mu_t_rate_std", "Random walk of the ground's mu_t: the standard deviation it may change by over one second, 1/sqrt(s) (how fast the ground may change; over T seconds it is mu_t_rate_std sqrt(T))", None), |s: TrackedVehicleEstimator| &mut s.lateral_aid.mu_t_rate_std).range(NONNEG, Some(1.0)),
        bind!(Variable::parameter("mu_t_change_std", "The random walk of mu_t while the lateral aid disagrees with the filter's mu_t (nis_aid above the bound a matched run exceeds with probability 1e-9, about 1.5 at a 1 ms step): how fast the filter lets mu_t follow a change of the ground, 1/sqrt(s)", None), |s: TrackedVehicleEstimator| &mut s.lateral_aid.mu_t_change_std).range(NONNEG, Some(1.0)),
        estimate(bind!(Variable::output("nis_aid", "Running mean over about 0.2 s of the normalised innovation squared of the lateral aid (at most 1 in a matched run, far below where the aid's model-error terms dominate; above its 1e-9 bound, about 1.5 at a 1 ms step, the filter takes the ground to have changed and lets mu_t_est move at mu_t_change_std)", None), |s: TrackedVehicleEstimator| s.out.consistency.aid_nis_mean)),
        bind!(Variable::parameter("mu_t_min", "Smallest mu_t the filter may learn (the physical range of the ground; the range always holds the prior mu_t)", None), |s: TrackedVehicleEstimator| &mut s.lateral_aid.mu_t_range[0]).range(Some(1e-3), NONE),
        bind!(Variable::parameter("mu_t_max", "Largest mu_t the filter may learn", None), |s: TrackedVehicleEstimator| &mut s.lateral_aid.mu_t_range[1]).range(Some(1e-3), NONE),
    ]
}

impl fmu_common::HasSensors for TrackedVehicleEstimator {
    fn sensors(&self) -> &SensorParams {
        &self.sensors
    }
    fn sensors_mut(&mut self) -> &mut SensorParams {
        &mut self.sensors
    }
}

fmi2::export_fmi2!(TrackedVehicleEstimator);
fmi3::export_fmi3!(TrackedVehicleEstimator);

#[cfg(test)]
mod tests {
    use super::*;
    use fmi2::harness::Harness;
    use fmi2::model_description::{rules, Causality};

    #[test]
    fn description_reads_back_and_writes_the_same_bytes() {
        let md = fmi2::description::model_description::<TrackedVehicleEstimator>();
        assert_eq!(fmi2::model_description::check_round_trip(&md), Ok(()));
    }

    #[test]
    fn description_is_valid_and_has_the_interface_names() {
        let md = fmi2::description::model_description::<TrackedVehicleEstimator>();
        assert_eq!(rules::check(&md), Vec::<String>::new());
        let names: Vec<&str> = md.variables.iter().map(|v| v.name.as_str()).collect();
        let fixed = ["x", "y", "theta", "v", "v_lat", "omega", "theta_ddot", "acc1_px", "acc3_py", "gps_px", "gps_py"];
        let shared =
            ["acc_noise_std", "acc_sample_period", "gps_noise_std", "gps_period", "enc_noise_std", "acc_point_sample"];
        for name in INPUTS.iter().chain(&fixed).chain(&shared).chain(&["theta0", "theta0_std"]) {
            assert!(names.contains(name), "{name} missing");
        }
    }

    #[test]
    fn no_output_depends_on_an_input() {
        let md = fmi2::description::model_description::<TrackedVehicleEstimator>();
        for v in md.variables.iter().filter(|v| v.causality == Causality::Output) {
            assert_eq!(v.output_dependencies, Some(vec![]), "{}", v.name);
        }
    }

    fn initialised() -> Harness<TrackedVehicleEstimator> {
        let mut s = Harness::new(<TrackedVehicleEstimator as Model>::new());
        s.inputs.gps = [3.0, -2.0];
        s.exit_initialization(0.0).unwrap();
        s
    }

    #[test]
    fn outputs_change_at_steps_only() {
        let mut s = initialised();
        assert_eq!(
            (s.out.planar.pose.x, s.out.planar.pose.y),
            (3.0, -2.0),
            "the prior at the GPS inputs of initialization mode"
        );
        // inputs set at the communication point do not reach the outputs before the step
        s.inputs.gps = [4.0, -2.0];
        s.update_outputs();
        assert_eq!((s.out.planar.pose.x, s.out.planar.pose.y), (3.0, -2.0));
        s.do_step(0.0, 1e-3).unwrap();
        assert_eq!(
            (s.out.planar.pose.x, s.out.planar.pose.y, s.out.t),
            (4.0, -2.0, 1e-3),
            "first fix, predicted to the step's end"
        );
    }

    #[test]
    fn a_step_longer_than_the_budget_is_refused_and_a_blow_up_discarded() {
        let mut s = initialised();
        s.do_step(0.0, 1e-3).unwrap();
        let before = (s.out, s.running.clone());
        match s.do_step(1e-3, 1e300) {
            Err(ModelError::Error(m)) => {
                assert!(m.contains("largest communication step") && m.contains("10 s"), "{m}")
            }
            other => panic!("{other:?}"),
        }
        s.inputs.acc[2][1] = 1000.0;
        // extrapolated over 10 s (h_design raised to it) the readings blow the estimate up
        s.h_design = 10.0;
        assert!(matches!(s.do_step(1e-3, 10.0), Err(ModelError::Discard(_))));
        assert_eq!((s.out, s.running.clone()), before, "nothing changed");
        assert!(s.out.planar.pose.x.is_finite());
        // beyond h_design the estimate is the posterior at the step's start, which they leave finite
        s.h_design = DESIGN_STEP;
        s.do_step(1e-3, 10.0).unwrap();
        assert!(s.out.planar.pose.x.is_finite() && s.state_age == 10.0);
    }

    #[test]
    fn gps_samples_follow_the_plants_clock() {
        let mut s = Harness::new(<TrackedVehicleEstimator as Model>::new());
        s.sensors.gps_period = 0.1;
        s.exit_initialization(2.0).unwrap();
        let mut last = None;
        // (time, new sample expected, age)
        for (t, new, age) in
            [(2.0, true, 0.0), (2.05, false, 0.0), (2.1 - 1e-9, true, 0.0), (2.13, false, 0.0), (2.35, true, 0.05)]
        {
            let (r, k) = s.readings(t, 2.0, last);
            assert_eq!(r.gps.is_some(), new, "t = {t}");
            if let Some(fix) = r.gps {
                assert!((fix.age - age).abs() < 1e-6, "t = {t}: {}", fix.age);
                last = k;
            }
        }
        s.inputs.gps_valid = 0.0;
        assert!(s.readings(2.45, 2.0, last).0.gps.is_none(), "no fix in a dropout");
    }

    #[test]
    fn the_fix_count_and_the_plants_clock_tell_the_same_fresh_fixes_and_ages() {
        use vehicle::{Drive, Plant, Pose, Tolerances, Twist};
        let drive = Drive::SprocketSpeeds { omega_l: 17.0, omega_r: 14.0 };
        // (start time, gps_period, communication step): 33 ms is not a multiple of 10 ms
        for (start, period, h) in [(0.0, 0.1, 1e-3), (2.0, 0.1, 0.03), (0.0, 0.033, 0.01), (1.5, 0.0, 1e-3)] {
            let mut plant =
                Plant::new(PlantParams::default(), Tolerances::default(), Pose::default(), Twist::default());
            plant.sensors.gps_period = period;
            plant.set_start_time(start);
            let mut est = <TrackedVehicleEstimator as Model>::new();
            est.sensors.gps_period = period;
            let (mut counted_last, mut clock_last, mut used) = (None, None, 0);
            for k in 0..300 {
                // the master's communication point; the plant's time is the sum of its steps
                let t = start + k as f64 * h;
                let count = i32::try_from(plant.gps_fixes()).unwrap();
                est.inputs.gps_fix_count = count;
                let (counted, counted_fresh) = est.readings(t, start, counted_last);
                est.inputs.gps_fix_count = GPS_FIX_COUNT_UNCONNECTED;
                let (clock, clock_fresh) = est.readings(t, start, clock_last);
                let age = |r: &Readings| r.gps.map(|fix| fix.age.to_bits());
                assert_eq!(age(&counted), age(&clock), "start {start} period {period} t {t}: fresh and age");
                if counted_fresh.is_some() {
                    assert_eq!(counted_fresh, Some(count as u64 - 1), "fix n is sample n - 1");
                    (counted_last, used) = (counted_fresh, used + 1);
                }
                clock_last = clock_fresh.or(clock_last);
                assert_eq!(used, count, "start {start} period {period} t {t}: one fix used per plant fix");
                plant.advance(&drive, h).unwrap();
            }
        }
    }

    #[test]
    fn a_connected_count_decides_the_fixes_used() {
        let mut s = initialised();
        // (count at the communication point, fixes used after the step); 0: no fix yet
        for (k, (count, used)) in [(0, 0), (1, 1), (1, 1), (3, 2), (3, 2), (4, 3)].into_iter().enumerate() {
            s.inputs.gps_fix_count = count;
            s.do_step(k as f64 * 1e-3, 1e-3).unwrap();
            assert_eq!(s.gps_fixes_used, used, "step {k}");
        }
        s.inputs.gps_valid = 0.0;
        s.inputs.gps_fix_count = 5;
        s.do_step(6e-3, 1e-3).unwrap();
        assert_eq!(s.gps_fixes_used, 3, "none in a dropout");
        s.inputs.gps_valid = 1.0;
        s.do_step(7e-3, 1e-3).unwrap();
        assert_eq!(s.gps_fixes_used, 4, "the fix held over the dropout, once it ends");
    }
}
