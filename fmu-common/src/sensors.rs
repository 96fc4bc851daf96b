//! The sensor group: the accelerometer and GPS mounting geometry, the noise figures and what the
//! accelerometer readings stand for. The plant simulates these sensors and the estimator must be
//! told the same figures, so both bind these declarations to the `SensorParams` they hold.

use crate::RealParam;
use fmi2::Variable;
use vehicle::params::Bounds;
use vehicle::SensorParams;

/// A model that carries the sensor group (the plant's sensors, the estimator's model of them).
pub trait HasSensors {
    fn sensors(&self) -> &SensorParams;
    fn sensors_mut(&mut self) -> &mut SensorParams;
}

/// Range of the body-frame mounting coordinates, m.
const MOUNT: Bounds = Bounds { min: -100.0, max: 100.0 };

const fn mount(name: &'static str, description: &'static str) -> RealParam {
    RealParam { name, unit: Some("m"), bounds: MOUNT, description }
}

/// The mounting coordinates: accelerometers 1 to 3 (x, y each), then the GPS antenna.
pub const GEOMETRY: [RealParam; 8] = [
    mount("acc1_px", "Body-frame x of accelerometer 1 relative to C"),
    mount("acc1_py", "Body-frame y of accelerometer 1 relative to C"),
    mount("acc2_px", "Body-frame x of accelerometer 2 relative to C"),
    mount("acc2_py", "Body-frame y of accelerometer 2 relative to C"),
    mount("acc3_px", "Body-frame x of accelerometer 3 relative to C"),
    mount("acc3_py", "Body-frame y of accelerometer 3 relative to C"),
    mount("gps_px", "Body-frame x of the GPS antenna relative to C (lever arm)"),
    mount("gps_py", "Body-frame y of the GPS antenna relative to C (lever arm)"),
];

pub const ACC_NOISE_STD: RealParam = RealParam {
    name: "acc_noise_std",
    unit: Some("m/s2"),
    bounds: Bounds { min: 0.0, max: 1e3 },
    description: "Accelerometer noise standard deviation, white, each axis (the estimator's filter floors it at 1e-3)",
};
pub const ACC_SAMPLE_PERIOD: RealParam = RealParam {
    name: "acc_sample_period",
    unit: Some("s"),
    bounds: Bounds { min: 0.0, max: 1e3 },
    description: "The accelerometers' own sample period (default 1e-3, 1 kHz). acc_noise_std is the noise of one sample: a reading over a communication step h longer than this period is the mean of h / acc_sample_period samples, with noise acc_noise_std sqrt(acc_sample_period / h); at steps up to it, and for a point sample (acc_point_sample), one sample's noise. 0: one sample's noise at every step",
};
pub const GPS_NOISE_STD: RealParam = RealParam {
    name: "gps_noise_std",
    unit: Some("m"),
    bounds: Bounds { min: 0.0, max: 1e4 },
    description: "GPS noise standard deviation, white, each axis (one draw per GPS sample; the estimator's filter floors it at 1e-3)",
};
pub const GPS_PERIOD: RealParam = RealParam {
    name: "gps_period",
    unit: Some("s"),
    bounds: Bounds { min: 0.0, max: 1e6 },
    description: "GPS sample period (sample-and-hold, sample 0 at the start time); 0 = a fresh sample at every communication point",
};
pub const ENC_NOISE_STD: RealParam = RealParam {
    name: "enc_noise_std",
    unit: Some("rad/s"),
    bounds: Bounds { min: 0.0, max: 1e3 },
    description: "Encoder noise standard deviation, white, each track (the estimator's filter floors it at 1e-3)",
};

/// The sensor parameter declared by `$decl` bound to a place in the model's `SensorParams`.
macro_rules! sensor {
    ($decl:expr, $($place:tt)+) => {
        $decl.bind(|s: &M| s.sensors().$($place)+, |s: &mut M, v| s.sensors_mut().$($place)+ = v)
    };
}

/// `acc1_px` ... `acc3_py`, `gps_px`, `gps_py`: where the sensors are mounted, m.
pub fn sensor_geometry<M: HasSensors + 'static>() -> Vec<Variable<M>> {
    let [a1x, a1y, a2x, a2y, a3x, a3y, gx, gy] = GEOMETRY;
    vec![
        sensor!(a1x, mounting.acc_positions[0][0]),
        sensor!(a1y, mounting.acc_positions[0][1]),
        sensor!(a2x, mounting.acc_positions[1][0]),
        sensor!(a2y, mounting.acc_positions[1][1]),
        sensor!(a3x, mounting.acc_positions[2][0]),
        sensor!(a3y, mounting.acc_positions[2][1]),
        sensor!(gx, mounting.gps_lever_arm[0]),
        sensor!(gy, mounting.gps_lever_arm[1]),
    ]
}

/// `acc_noise_std`, `acc_sample_period`, `gps_noise_std`, `gps_period`, `enc_noise_std`: the noise
/// figures and the sample periods.
pub fn sensor_figures<M: HasSensors + 'static>() -> Vec<Variable<M>> {
    vec![
        sensor!(ACC_NOISE_STD, acc_noise_std),
        sensor!(ACC_SAMPLE_PERIOD, acc_sample_period),
        sensor!(GPS_NOISE_STD, gps_noise_std),
        sensor!(GPS_PERIOD, gps_period),
        sensor!(ENC_NOISE_STD, enc_noise_std),
    ]
}

/// `acc_point_sample`: what an accelerometer reading stands for.
pub fn acc_point_sample<M: HasSensors + 'static>() -> Variable<M> {
    Variable::boolean_parameter(
        "acc_point_sample",
        "false (default, what a real IMU delivers): each accelerometer reads the mean specific force over the last communication step, i.e. the velocity change over the step divided by its length, so the plant's fast slip transients are not aliased; true: the specific force at the communication point (a point sample under the drive of the last step). The estimator must be told the plant's value",
        |s: &M| s.sensors().acc_point_sample,
        |s: &mut M, v| s.sensors_mut().acc_point_sample = v,
    )
}
