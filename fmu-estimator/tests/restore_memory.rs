//! A restored estimator continues exactly, and only with all of its memory: the continuation
//! after a restore that resets any one part of it (the filter's mean or covariance, the last
//! strapdown solution, the consistency monitor, the count of GPS fixes and the last GPS sample
//! used) differs from that of the intact restore; and so does one that resets or moves any single
//! field of it, each found in the engine's serde form, apart from those each correction writes
//! before it reads them. What the FMU-state round trips of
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
        self.try_run(n).unwrap()
    }

    /// [`Loop::run`], or the first step the estimator refuses.
    fn try_run(&mut self, n: usize) -> Result<Vec<(Estimate, u64)>, String> {
        (0..n)
            .map(|_| {
                let t = self.k as f64 * H;
                self.read_sensors();
                self.estimator.do_step(t, H).map_err(|e| format!("{e:?}"))?;
                self.plant.advance(&DRIVE, H).unwrap();
                self.k += 1;
                Ok((self.estimator.out, self.estimator.gps_fixes_used))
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
    ("filter mean", "/estimator/posterior/s", false, false),
    ("filter covariance", "/estimator/posterior/p", false, false),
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

/// The parts of the engine its parameters build, which a restore checks against them (the
/// parameters are in the FMU state too): not memory.
const BUILT_FROM_PARAMETERS: &[&str] =
    &["/estimator/settings", "/estimator/geometry", "/estimator/init", "/estimator/strapdown"];

/// The engine with the field at `path` (JSON pointer) moved off its value: each number `x` to
/// `2 x + 1`, each Boolean negated (a reset to zero would leave a field that is zero unchanged).
fn perturbed(run: &EstimatorRun, path: &str) -> EstimatorRun {
    fn moved(value: &Value) -> Value {
        match value {
            Value::Number(x) if x.is_u64() => Value::from(2 * x.as_u64().unwrap() + 1),
            Value::Number(x) => Value::from(2.0 * x.as_f64().unwrap() + 1.0),
            Value::Bool(b) => Value::Bool(!b),
            Value::Array(items) => Value::Array(items.iter().map(moved).collect()),
            Value::Object(fields) => Value::Object(fields.iter().map(|(k, v)| (k.clone(), moved(v))).collect()),
            other => other.clone(),
        }
    }
    let mut json = serde_json::to_value(run).unwrap();
    let field = json.pointer_mut(path).unwrap_or_else(|| panic!("no field {path}"));
    *field = moved(field);
    serde_json::from_value(json).unwrap()
}

/// Every field of the engine's serde form down to `depth` levels, as JSON pointers.
fn leaves(value: &Value, path: String, depth: usize, out: &mut Vec<String>) {
    match value {
        Value::Object(fields) if depth > 0 => {
            fields.iter().for_each(|(k, v)| leaves(v, format!("{path}/{k}"), depth - 1, out));
        }
        _ => out.push(path),
    }
}

/// Fields of the memory that each correction writes before it reads them (the last strapdown
/// residual and its weight in the running mean; of the last strapdown solution, what the next
/// readings' interpolation does not use): an FMU state carries them, and they carry nothing.
const WRITTEN_BEFORE_READ: &[&str] = &[
    "/estimator/consistency/acc_nis",
    "/estimator/consistency/acc_nis_weight",
    "/estimator/last/residual_norm",
    "/estimator/last/theta_dot_sq",
];

#[test]
fn every_field_of_the_memory_is_needed_by_the_continuation() {
    // The table above names the parts; here each of their fields one by one, found in the serde
    // form itself, so that a field added to the memory later is caught without a new row: reset
    // to zero or moved off its value alone, it changes the continuation (or has the next step refused) in one of
    // the two loops, or it belongs to what the parameters build, or it is written before it is
    // read (and then moving it changes nothing, checked too).
    let runs = [false, true].map(|point_linear| saved_and_continued(point_linear, 2050));
    let memory = runs[0].0.estimator.running.as_ref().unwrap();
    let mut fields = Vec::new();
    leaves(&serde_json::to_value(memory).unwrap(), String::new(), 3, &mut fields);
    let memory_fields: Vec<&String> =
        fields.iter().filter(|f| !BUILT_FROM_PARAMETERS.iter().any(|p| f.starts_with(p))).collect();
    assert!(memory_fields.len() >= 16, "{memory_fields:?}");
    for path in memory_fields {
        let changes = runs.iter().any(|(saved, uninterrupted)| {
            let memory = saved.estimator.running.as_ref().unwrap();
            [without(memory, path, false), perturbed(memory, path)].into_iter().any(|run| {
                let mut restored = saved.clone();
                restored.estimator.running = Some(run);
                restored.try_run(300).map_or(true, |continued| differences(&continued, uninterrupted) > 0)
            })
        });
        let scratch = WRITTEN_BEFORE_READ.contains(&path.as_str());
        assert!(changes != scratch, "{path}: a restore that moves it alone changes the continuation: {changes}");
    }
}
