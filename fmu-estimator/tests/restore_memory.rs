//! A restored estimator continues exactly, and only with all of its memory: the continuation
//! after a restore that resets any one part of it (the filter's mean or covariance, the last
//! strapdown solution, the consistency monitor, the count of GPS fixes and the last GPS sample
//! used) differs from that of the intact restore. What the FMU-state round trips of
//! `tests/test_fmu_state_roundtrip.py` rely on to catch a restore that drops a field.
//!
//! The filter's fields are private, so each is reset through the engine's serde form (JSON: each
//! number 0, each option empty), the form FMU states are written from.

use estimation::Estimate;
use fmi2::harness::Harness;
use fmi2::Model;
use serde_json::Value;
use tracked_vehicle_estimator::{EstimatorRun, TrackedVehicleEstimator};
use vehicle::{Drive, Plant, PlantParams, Pose, SensorParams, Tolerances, Twist};

const H: f64 = 1e-3;

/// The noisy sensors of the closed-loop scenarios: acc 0.02 m/s^2, GPS 0.02 m at 10 Hz, encoders
/// 0.01 rad/s.
fn noisy() -> SensorParams {
    SensorParams {
        acc_noise_std: 0.02,
        gps_noise_std: 0.02,
        gps_period: 0.1,
        enc_noise_std: 0.01,
        seed: 1,
        ..SensorParams::default()
    }
}

/// The estimator reading a vehicle that trams on a turn (sprocket speeds held), both stepped as a
/// master does, with the plant's count of GPS fixes wired.
#[derive(Clone)]
struct Loop {
    estimator: Harness<TrackedVehicleEstimator>,
    plant: Plant,
    k: usize,
}

const DRIVE: Drive = Drive::SprocketSpeeds { omega_l: 2.6, omega_r: 3.0 };

impl Loop {
    /// `point_linear`: point samples of the accelerometers, interpolated linearly between
    /// consecutive readings (`acc_point_sample` on, `hold_end_readings` off), the one model of the
    /// readings under which the filter reads its last strapdown solution again.
    fn new(point_linear: bool) -> Self {
        let mut plant = Plant::new(
            PlantParams::default(),
            Tolerances::default(),
            Pose { x: -1.0, y: -2.0, theta: 0.0 },
            Twist::default(),
        );
        plant.sensors = SensorParams { acc_point_sample: point_linear, ..noisy() };
        let mut estimator = Harness::new(<TrackedVehicleEstimator as Model>::new());
        estimator.sensors.acc_point_sample = point_linear;
        estimator.hold_end_readings = !point_linear;
        let SensorParams { acc_noise_std, gps_noise_std, gps_period, enc_noise_std, .. } = noisy();
        (estimator.sensors.acc_noise_std, estimator.sensors.gps_noise_std) = (acc_noise_std, gps_noise_std);
        (estimator.sensors.gps_period, estimator.sensors.enc_noise_std) = (gps_period, enc_noise_std);
        let mut system = Loop { estimator, plant, k: 0 };
        system.read_sensors();
        system.estimator.exit_initialization(0.0).unwrap();
        system
    }

    fn read_sensors(&mut self) {
        let out = self.plant.outputs(&DRIVE);
        let inputs = &mut self.estimator.inputs;
        (inputs.acc, inputs.gps, inputs.enc) = (out.acc, out.gps, out.enc);
        inputs.gps_fix_count = i32::try_from(out.gps_fixes).unwrap();
    }

    /// `n` communication steps; the estimate and the count of fixes used at each new point.
    fn run(&mut self, n: usize) -> Vec<(Estimate, u64)> {
        (0..n)
            .map(|_| {
                let t = self.k as f64 * H;
                self.read_sensors();
                self.estimator.do_step(t, H).unwrap();
                self.plant.advance(&DRIVE, H).unwrap();
                self.k += 1;
                (self.estimator.out, self.estimator.gps_fixes_used)
            })
            .collect()
    }
}

/// `value` with every number 0, every Boolean false and every option empty (`null`).
fn cleared(value: &Value) -> Value {
    match value {
        Value::Number(_) => Value::from(0),
        Value::Bool(_) => Value::Bool(false),
        Value::Array(items) => Value::Array(items.iter().map(cleared).collect()),
        Value::Object(fields) => Value::Object(fields.iter().map(|(k, v)| (k.clone(), cleared(v))).collect()),
        other => other.clone(),
    }
}

/// The engine with the field at `path` (JSON pointer) reset: numbers 0, or `None` for an option.
fn without(run: &EstimatorRun, path: &str, to_none: bool) -> EstimatorRun {
    let mut json = serde_json::to_value(run).unwrap();
    let field = json.pointer_mut(path).unwrap_or_else(|| panic!("no field {path}"));
    *field = if to_none { Value::Null } else { cleared(field) };
    serde_json::from_value(json).unwrap()
}

/// How many of the samples of two continuations differ.
fn differences(a: &[(Estimate, u64)], b: &[(Estimate, u64)]) -> usize {
    assert_eq!(a.len(), b.len());
    a.iter().zip(b).filter(|(x, y)| x != y).count()
}

/// (what, JSON pointer into the engine, reset to `None` rather than to zeros, with point samples
/// interpolated linearly, see [`Loop::new`]).
const FIELDS: &[(&str, &str, bool, bool)] = &[
    ("filter mean", "/estimator/state", false, false),
    ("filter covariance", "/estimator/cov", false, false),
    ("time of the posterior", "/estimator/time", true, false),
    ("last strapdown solution", "/estimator/last", false, true),
    ("consistency monitor", "/estimator/consistency", false, false),
    ("consistency monitor's count of GPS fixes", "/estimator/consistency/gps_fixes", false, false),
    ("count of corrections", "/estimator/updates", false, false),
    ("last GPS sample used", "/last_gps_sample", true, false),
];

/// The loop after `steps` steps, and its continuation over 300 more.
fn saved_and_continued(point_linear: bool, steps: usize) -> (Loop, Vec<(Estimate, u64)>) {
    let mut system = Loop::new(point_linear);
    system.run(steps);
    let saved = system.clone();
    (saved, system.run(300))
}

#[test]
fn a_restore_that_resets_any_one_field_of_the_memory_changes_the_continuation() {
    // mid-run, half a GPS period after the fix of t = 2 s
    let runs = [false, true].map(|point_linear| saved_and_continued(point_linear, 2050));
    for (saved, uninterrupted) in &runs {
        let memory = saved.estimator.running.clone().unwrap();
        // the serde form holds every bit: an unchanged round trip restores the very engine
        let round_trip: EstimatorRun = serde_json::from_value(serde_json::to_value(&memory).unwrap()).unwrap();
        assert!(round_trip == memory);
        let mut intact = saved.clone();
        intact.estimator.running = Some(round_trip);
        assert_eq!(differences(&intact.run(300), uninterrupted), 0, "the intact restore continues exactly");
    }
    for (field, path, to_none, point_linear) in FIELDS {
        let (saved, uninterrupted) = &runs[usize::from(*point_linear)];
        let memory = saved.estimator.running.as_ref().unwrap();
        let run = without(memory, path, *to_none);
        assert!(run != *memory, "{field}: the reset changes the memory");
        let mut restored = saved.clone();
        restored.estimator.running = Some(run);
        let n = differences(&restored.run(300), uninterrupted);
        assert!(n > 0, "a restore without the {field} continues unchanged");
    }
    // the count of fixes used, in the model (the local gps_fixes_used)
    let (saved, uninterrupted) = &runs[0];
    let mut restored = saved.clone();
    restored.estimator.gps_fixes_used = 0;
    assert!(differences(&restored.run(300), uninterrupted) > 0);
}
