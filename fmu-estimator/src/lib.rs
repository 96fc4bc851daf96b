//! `TrackedVehicleEstimator.fmu`: the sensing system of the paper's section
//! 3.1 as an FMI 2.0 Co-Simulation unit.
//!
//! Glue only: the strapdown and the filter are in the `estimation` crate, the
//! C ABI in `fmi2`. The outputs at a communication point are the estimate
//! corrected with the readings at that point (direct feedthrough);
//! `fmi2DoStep` commits that correction and predicts over the step.

use estimation::{Estimate, Estimator, FilterSettings, InitialState, LateralAid, Readings, SensorGeometry};
use fmi2::model_description::DefaultExperiment;
use fmi2::{Model, ModelInfo, Variable};
use serde::{Deserialize, Serialize};

/// The sensor figures shared with the plant (same names and defaults).
#[derive(Clone, Copy, Debug, Serialize, Deserialize)]
pub struct SensorNoise {
    pub acc_noise_std: f64,
    pub gps_noise_std: f64,
    pub gps_period: f64,
    pub enc_noise_std: f64,
}

/// One estimator instance.
#[derive(Clone, Serialize, Deserialize)]
pub struct TrackedVehicleEstimator {
    pub geometry: SensorGeometry,
    pub noise: SensorNoise,
    pub init: InitialState,
    pub use_encoders: bool,
    pub hold_end_readings: bool,
    /// Process noise densities (see `FilterSettings`).
    pub accel_psd: f64,
    pub yaw_accel_psd: f64,
    /// The lateral-velocity aid from the footprint friction, when `use_lateral_aid`.
    pub use_lateral_aid: bool,
    pub lateral_aid: LateralAid,
    /// Slip model of the encoders (see `FilterSettings`).
    pub slip_std: f64,
    pub slip_corr_time: f64,
    pub readings: Readings,
    /// `None` until `fmi2ExitInitializationMode`.
    pub estimator: Option<Estimator>,
    pub start_time: f64,
    pub time: f64,
    /// Index of the last GPS sample the filter has used.
    pub last_gps_sample: Option<i64>,
    /// Input `gps_valid`: 0 while the receiver has no fix (a dropout).
    pub gps_valid: f64,
    pub out: Estimate,
}

impl TrackedVehicleEstimator {
    fn settings(&self) -> FilterSettings {
        let mut s = FilterSettings::from_sensor_noise(
            self.noise.acc_noise_std,
            self.noise.gps_noise_std,
            self.noise.enc_noise_std,
        );
        s.use_encoders = self.use_encoders;
        s.hold_end_readings = self.hold_end_readings;
        s.accel_psd = self.accel_psd;
        s.yaw_accel_psd = self.yaw_accel_psd;
        s.lateral_aid = self.use_lateral_aid.then_some(self.lateral_aid);
        s.slip_std = self.slip_std;
        s.slip_corr_time = self.slip_corr_time;
        s
    }

    /// Index of the GPS sample held at the current time (the plant samples at
    /// `start + k gps_period`; every point when the period is 0).
    fn gps_sample(&self) -> i64 {
        if self.noise.gps_period > 0.0 {
            ((self.time - self.start_time) / self.noise.gps_period + 1e-9).floor() as i64
        } else {
            (((self.time - self.start_time) * 1e6).round()) as i64
        }
    }

    fn readings_now(&self) -> Readings {
        let fresh = self.last_gps_sample != Some(self.gps_sample());
        Readings { gps_new: fresh && self.gps_valid > 0.5, ..self.readings.clone() }
    }
}

/// A Real parameter bound to a place in the model: `name, unit, min, max, description, s => s.place`.
macro_rules! parameter {
    ($name:literal, $unit:expr, $lo:expr, $hi:expr, $desc:literal, $s:ident => $place:expr) => {
        Variable::parameter(
            $name,
            $desc,
            $unit,
            |$s: &TrackedVehicleEstimator| $place,
            |$s: &mut TrackedVehicleEstimator, v| $place = v,
        )
        .range($lo, $hi)
    };
}

/// A Real input bound to a place in the readings.
macro_rules! reading {
    ($name:literal, $unit:expr, $desc:literal, $s:ident => $place:expr) => {
        Variable::input(
            $name,
            $desc,
            $unit,
            |$s: &TrackedVehicleEstimator| $place,
            |$s: &mut TrackedVehicleEstimator, v| $place = v,
        )
    };
}

/// A Real output of the estimate.
macro_rules! output {
    ($name:literal, $unit:expr, $desc:literal, $field:ident) => {
        Variable::output($name, $desc, $unit, |s: &TrackedVehicleEstimator| s.out.$field).depends_on(INPUTS)
    };
}

const INPUTS: &[&str] =
    &["acc1_x", "acc1_y", "acc2_x", "acc2_y", "acc3_x", "acc3_y", "gps_x", "gps_y", "enc_l", "enc_r", "gps_valid"];
const NONNEG: Option<f64> = Some(0.0);
const NONE: Option<f64> = None;

impl Model for TrackedVehicleEstimator {
    fn info() -> ModelInfo {
        ModelInfo {
            model_name: "TrackedVehicleEstimator",
            model_identifier: "TrackedVehicleEstimator",
            description: "Pose and twist of a tracked vehicle from a gyroscope-free IMU (three biaxial accelerometers, least-squares strapdown), GPS and track encoders, fused by an extended Kalman filter",
            author: "tracked-fmus developers",
            version: env!("CARGO_PKG_VERSION"),
            default_experiment: DefaultExperiment { start_time: 0.0, stop_time: 10.0, step_size: 1e-3 },
        }
    }

    fn new() -> Self {
        let mut s = TrackedVehicleEstimator {
            geometry: SensorGeometry::default(),
            noise: SensorNoise { acc_noise_std: 0.0, gps_noise_std: 0.0, gps_period: 0.0, enc_noise_std: 0.0 },
            init: InitialState::default(),
            use_encoders: true,
            hold_end_readings: true,
            // Tuned in the closed loop on the plant (the paper's scenario and
            // tramming): the plant's slip transients are faster than a 1 ms
            // sample resolves, and a small process noise then trusts the
            // integrated accelerations too long.
            accel_psd: 0.1,
            yaw_accel_psd: 0.1,
            use_lateral_aid: true,
            lateral_aid: LateralAid::default(),
            slip_std: FilterSettings::default().slip_std,
            slip_corr_time: FilterSettings::default().slip_corr_time,
            readings: Readings { acc: [[0.0; 2]; 3], gps: [0.0; 2], gps_new: true, enc: [0.0; 2] },
            estimator: None,
            start_time: 0.0,
            time: 0.0,
            last_gps_sample: None,
            gps_valid: 1.0,
            out: Estimate::default(),
        };
        s.update_outputs();
        s
    }

    fn variables() -> Vec<Variable<Self>> {
        let m = Some("m");
        let ms = Some("m/s");
        let ms2 = Some("m/s2");
        let rad = Some("rad");
        let rads = Some("rad/s");
        vec![
            // Inputs: the plant's sensor outputs.
            reading!("acc1_x", ms2, "Accelerometer 1 reading, body x (specific force)", s => s.readings.acc[0][0]),
            reading!("acc1_y", ms2, "Accelerometer 1 reading, body y", s => s.readings.acc[0][1]),
            reading!("acc2_x", ms2, "Accelerometer 2 reading, body x", s => s.readings.acc[1][0]),
            reading!("acc2_y", ms2, "Accelerometer 2 reading, body y", s => s.readings.acc[1][1]),
            reading!("acc3_x", ms2, "Accelerometer 3 reading, body x", s => s.readings.acc[2][0]),
            reading!("acc3_y", ms2, "Accelerometer 3 reading, body y", s => s.readings.acc[2][1]),
            reading!("gps_x", m, "GPS antenna position, inertial x (held between samples)", s => s.readings.gps[0]),
            reading!("gps_y", m, "GPS antenna position, inertial y (held between samples)", s => s.readings.gps[1]),
            reading!("enc_l", rads, "Left track encoder: sprocket angular velocity", s => s.readings.enc[0]),
            reading!("enc_r", rads, "Right track encoder: sprocket angular velocity", s => s.readings.enc[1]),
            Variable::input("gps_valid", "1 while the GPS has a fix, 0 during a dropout (the GPS inputs are then ignored and the filter dead-reckons)", None, |s: &Self| s.gps_valid, |s, v| s.gps_valid = v)
                .range(Some(0.0), Some(1.0)),
            // Outputs: the estimate (same meaning as the plant's outputs).
            output!("x", m, "Estimated inertial x of the centre of mass C", x),
            output!("y", m, "Estimated inertial y of C", y),
            output!("theta", rad, "Estimated heading (continuous, not wrapped)", theta),
            output!("v", ms, "Estimated body-frame forward velocity of C", v),
            output!("v_lat", ms, "Estimated body-frame lateral velocity of C", v_lat),
            output!("omega", rads, "Estimated yaw rate", omega),
            output!("theta_ddot", Some("rad/s2"), "Estimated yaw acceleration (strapdown least squares)", theta_ddot),
            output!("alpha", rad, "Estimated slip angle atan(v_lat / v)", alpha),
            output!("std_x", m, "Standard deviation of the x estimate", std_x),
            output!("std_y", m, "Standard deviation of the y estimate", std_y),
            output!("std_theta", rad, "Standard deviation of the heading estimate", std_theta),
            output!("acc_residual", ms2, "Residual norm of the strapdown least-squares fit (consistency of the three accelerometers)", acc_residual),
            // Parameters: sensor geometry (the plant's names and defaults).
            parameter!("acc1_px", m, NONE, NONE, "Accelerometer 1 mounting point, body x", s => s.geometry.acc_positions[0][0]),
            parameter!("acc1_py", m, NONE, NONE, "Accelerometer 1 mounting point, body y", s => s.geometry.acc_positions[0][1]),
            parameter!("acc2_px", m, NONE, NONE, "Accelerometer 2 mounting point, body x", s => s.geometry.acc_positions[1][0]),
            parameter!("acc2_py", m, NONE, NONE, "Accelerometer 2 mounting point, body y", s => s.geometry.acc_positions[1][1]),
            parameter!("acc3_px", m, NONE, NONE, "Accelerometer 3 mounting point, body x", s => s.geometry.acc_positions[2][0]),
            parameter!("acc3_py", m, NONE, NONE, "Accelerometer 3 mounting point, body y", s => s.geometry.acc_positions[2][1]),
            parameter!("gps_px", m, NONE, NONE, "GPS antenna lever arm, body x", s => s.geometry.gps_lever_arm[0]),
            parameter!("gps_py", m, NONE, NONE, "GPS antenna lever arm, body y", s => s.geometry.gps_lever_arm[1]),
            parameter!("r", m, Some(0.0), NONE, "Sprocket pitch radius (Table 1), for the encoders", s => s.geometry.sprocket_radius),
            parameter!("b", m, Some(0.0), NONE, "Tread (Table 1), for the encoders", s => s.geometry.tread),
            // Parameters: noise figures (the plant's names and defaults).
            parameter!("acc_noise_std", ms2, NONNEG, NONE, "Accelerometer white noise, each axis (floored at 1e-3 in the filter)", s => s.noise.acc_noise_std),
            parameter!("gps_noise_std", m, NONNEG, NONE, "GPS white noise, each axis (floored at 1e-3 in the filter)", s => s.noise.gps_noise_std),
            parameter!("gps_period", Some("s"), NONNEG, NONE, "GPS sample period (0: every communication point)", s => s.noise.gps_period),
            parameter!("enc_noise_std", rads, NONNEG, NONE, "Encoder white noise (floored at 1e-3 in the filter)", s => s.noise.enc_noise_std),
            Variable::boolean_parameter("hold_end_readings", "true: each reading stands for the step that ends at it (sensors read under the drive that acted up to the communication point, as the plant's are); false: interpolate linearly between consecutive readings", |s: &Self| s.hold_end_readings, |s, v| s.hold_end_readings = v),
            parameter!("accel_psd", None, NONNEG, NONE, "Process noise: PSD of unmodelled body acceleration, m^2/s^3", s => s.accel_psd),
            parameter!("yaw_accel_psd", None, NONNEG, NONE, "Process noise: PSD of unmodelled yaw acceleration, rad^2/s^3", s => s.yaw_accel_psd),
            Variable::boolean_parameter("use_lateral_aid", "Aid the lateral velocity with the footprint friction read backwards: v_lat = -a_Cy l |omega| / (2 mu_t g) while the instantaneous centre lies on the footprint (eq. 25)", |s: &Self| s.use_lateral_aid, |s, v| s.use_lateral_aid = v),
            parameter!("mu_t", None, Some(0.0), NONE, "Lateral friction coefficient for the lateral aid (Table 1)", s => s.lateral_aid.mu_t),
            parameter!("g", Some("m/s2"), Some(0.0), NONE, "Gravitational acceleration for the lateral aid", s => s.lateral_aid.g),
            parameter!("l", m, Some(0.0), NONE, "Track contact length for the lateral aid (Table 1)", s => s.lateral_aid.l),
            parameter!("lateral_aid_std", ms, Some(1e-9), NONE, "Uncertainty of the lateral aid (model mismatch)", s => s.lateral_aid.std),
            parameter!("slip_std", None, NONNEG, NONE, "Encoders: std of the track slip as a fraction of r w", s => s.slip_std),
            parameter!("slip_corr_time", Some("s"), NONNEG, NONE, "Encoders: correlation time of the slip error (its variance per sample is scaled by slip_corr_time / h)", s => s.slip_corr_time),
            Variable::boolean_parameter("use_encoders", "Fuse the track encoders (with an uncertainty that covers the slip)", |s: &Self| s.use_encoders, |s, v| s.use_encoders = v),
            // Parameters: initialisation (the position comes from the first GPS fix).
            parameter!("theta0", rad, NONE, NONE, "Initial heading", s => s.init.theta),
            parameter!("theta0_std", rad, Some(1e-9), NONE, "Standard deviation of the initial heading", s => s.init.theta_std),
            parameter!("v0", ms, NONE, NONE, "Initial forward velocity", s => s.init.twist[0]),
            parameter!("omega0", rads, NONE, NONE, "Initial yaw rate", s => s.init.twist[2]),
        ]
    }

    fn exit_initialization(&mut self, start_time: f64) -> Result<(), String> {
        self.estimator = Some(Estimator::new(self.geometry.clone(), self.settings(), self.init.clone())?);
        self.start_time = start_time;
        self.time = start_time;
        self.last_gps_sample = None;
        Ok(())
    }

    fn do_step(&mut self, time: f64, step: f64) -> Result<(), String> {
        let readings = self.readings_now();
        let sample = self.gps_sample();
        let estimator = self.estimator.as_mut().ok_or("the estimator is not initialised")?;
        estimator.step(&readings, step)?;
        if readings.gps_new {
            self.last_gps_sample = Some(sample);
        }
        self.time = time + step;
        Ok(())
    }

    fn update_outputs(&mut self) {
        let readings = self.readings_now();
        self.out = match &self.estimator {
            Some(e) => e.estimate(&readings),
            None => Estimator::new(self.geometry.clone(), self.settings(), self.init.clone())
                .map(|e| e.estimate(&readings))
                .unwrap_or_default(),
        };
    }
}

fmi2::export_fmi2!(TrackedVehicleEstimator);

#[cfg(test)]
mod tests {
    use super::*;
    use fmi2::model_description::rules;

    #[test]
    fn description_is_valid_and_has_the_interface_names() {
        let md = fmi2::description::model_description::<TrackedVehicleEstimator>();
        assert_eq!(rules::check(&md), Vec::<String>::new());
        let names: Vec<&str> = md.variables.iter().map(|v| v.name.as_str()).collect();
        for name in INPUTS.iter().chain(&[
            "x",
            "y",
            "theta",
            "v",
            "v_lat",
            "omega",
            "theta_ddot",
            "acc1_px",
            "acc3_py",
            "gps_px",
            "gps_py",
            "acc_noise_std",
            "gps_noise_std",
            "gps_period",
            "enc_noise_std",
        ]) {
            assert!(names.contains(name), "{name} missing");
        }
    }
}
