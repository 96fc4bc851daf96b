//! A restored controller continues exactly, and only with all of its memory: the continuation
//! after a restore that resets any one field of the law's memory (integral, derivative filter,
//! previous sample, track-speed filter, the pace of the reference, the friction it has learnt,
//! the yaw acceleration its deficit observer makes up)
//! or the evaluation acting over the coming step differs from that of the intact restore; and so
//! does one that resets or moves any single field of the engine, each found in its serde form,
//! apart from the listed fields that are not memory. What the FMU-state round trips of
//! `tests/test_fmu_state_roundtrip.py` rely on to catch a restore that drops a field.
//!
//! Found on the way: `state.track_twist` and `state.pace` are rebuilt at the start of every step
//! from the evaluation acting over that step, so the track-speed filter's and the pacing's memory
//! in an FMU state is that evaluation's filtered twist and acceleration, and its pace and
//! reference time (checked below).

use control::controller::ControlOutput;
use fmi2::harness::Harness;
use fmi2::Model;
use serde_json::Value;
use tracked_vehicle_controller::{ControllerRun, TrackedVehicleController};
use vehicle::{Drive, Plant, PlantParams, Pose, Tolerances, Twist};

const H: f64 = 1e-3;

/// The controller and the vehicle it drives, stepped as a master does (the plant under the
/// command the controller output at the communication point).
#[derive(Clone)]
struct Loop {
    controller: Harness<TrackedVehicleController>,
    plant: Plant,
    k: usize,
    /// The communication step, s.
    h: f64,
    /// Feed the controller the state of the previous point, and tell it so (`state_age` = `h`),
    /// as the estimator does beyond its `h_design`.
    aged: bool,
}

impl Loop {
    /// From the paper's start (-1, -2, 0) at rest on ground of `mu_t`, at step `h`, the controller
    /// as `setup` leaves it (then initialised).
    fn new(mu_t: f64, h: f64, aged: bool, setup: impl FnOnce(&mut TrackedVehicleController)) -> Self {
        let mut params = PlantParams::default();
        params.terrain.mu_t = mu_t;
        let plant = Plant::new(params, Tolerances::default(), Pose { x: -1.0, y: -2.0, theta: 0.0 }, Twist::default());
        let mut controller = Harness::new(<TrackedVehicleController as Model>::new());
        setup(&mut controller);
        controller.feedback = plant.outputs(&Drive::SprocketSpeeds { omega_l: 0.0, omega_r: 0.0 }).planar;
        controller.exit_initialization(0.0).unwrap();
        if aged {
            controller.state_age = h;
        }
        Loop { controller, plant, k: 0, h, aged }
    }

    /// Tramming at 1 m/s on a 10 m circle.
    fn tramming() -> Self {
        Loop::new(0.8, H, false, |c| {
            c.settings.circle.v = 1.0;
            c.settings.circle.omega = -0.1;
        })
    }

    /// The paper's turn at a 10 ms step, the controller fed the state a step old and told so: the
    /// carry over the state's age is at work.
    fn aged_turn() -> Self {
        Loop::new(0.8, 1e-2, true, |_| {})
    }

    /// The paper's turn (8 m/s on the 10 m circle) on ground of `mu_t` 0.6, which cannot carry
    /// it, with the controller told 0.8 and learning the ground from the fed-back twist
    /// (`learn_mu_t`): the pace of the reference and the friction observer are both at work.
    fn slippery_turn() -> Self {
        Loop::new(0.6, H, false, |c| {
            assert!(c.settings.options.pacing.on, "pacing is on by default");
            c.settings.options.learn_friction = true;
        })
    }

    /// The paper's turn on ground whose traction is 20 % below the controller's model (`c` and
    /// `phi`): the deficit observer is at work.
    fn weak_traction() -> Self {
        let mut system = Loop::new(0.8, H, false, |_| {});
        let mut params = PlantParams::default();
        (params.terrain.c, params.terrain.phi) = (0.8 * params.terrain.c, 0.8 * params.terrain.phi);
        system.plant =
            Plant::new(params, Tolerances::default(), Pose { x: -1.0, y: -2.0, theta: 0.0 }, Twist::default());
        system
    }

    fn drive(out: &ControlOutput) -> Drive {
        Drive::SprocketSpeeds { omega_l: out.left.sprocket_speed, omega_r: out.right.sprocket_speed }
    }

    /// `n` communication steps; the controller's outputs at each new point.
    fn run(&mut self, n: usize) -> Vec<ControlOutput> {
        let h = self.h;
        (0..n)
            .map(|_| {
                let t = self.k as f64 * h;
                let drive = Self::drive(&self.controller.out);
                let now = self.plant.outputs(&drive).planar;
                if !self.aged || self.k == 0 {
                    self.controller.feedback = now;
                }
                self.controller.do_step(t, h).unwrap();
                self.controller.outputs_at(t + h);
                self.plant.advance(&drive, h).unwrap();
                if self.aged {
                    // what the next point is given: this point's state
                    self.controller.feedback = now;
                }
                self.k += 1;
                self.controller.out
            })
            .collect()
    }
}

/// Each part of the controller's memory, and the restore that resets it to its default.
#[allow(clippy::type_complexity)]
const FIELDS: &[(&str, fn(&mut ControllerRun))] = &[
    // The pace of the reference between samples: like the track-speed filter's, the pace and the
    // reference time of the evaluation acting over the coming step, from which each step's first
    // act rebuilds `state.pace`.
    ("pace of the reference", |r| r.applied.out.pace = Default::default()),
    ("friction observer", |r| r.controller.state.friction = Default::default()),
    ("integral", |r| r.controller.state.integral = Default::default()),
    ("derivative filter state", |r| r.controller.state.filtered = Default::default()),
    ("previous sample", |r| r.controller.state.previous = None),
    // The track-speed filter's memory between samples: the filtered twist and the acceleration of
    // the evaluation acting over the coming step, from which each step's first act (advancing the
    // memory over the sample that evaluation covers) rebuilds `state.track_twist`.
    ("track-speed filter (its filtered twist)", |r| r.applied.out.track_twist = Default::default()),
    ("track-speed filter (the acceleration it predicts with)", |r| r.applied.out.track_accel = Default::default()),
    ("deficit observer", |r| r.controller.state.deficit = Default::default()),
    ("evaluation acting over the coming step", |r| r.applied = Default::default()),
];

/// How many of the samples of two continuations differ.
fn differences(a: &[ControlOutput], b: &[ControlOutput]) -> usize {
    assert_eq!(a.len(), b.len());
    a.iter().zip(b).filter(|(x, y)| x != y).count()
}

#[test]
fn a_restore_that_resets_any_one_field_of_the_memory_changes_the_continuation() {
    let loops = [
        ("tramming", Loop::tramming()),
        ("slippery turn", Loop::slippery_turn()),
        ("weak traction", Loop::weak_traction()),
    ];
    for (name, mut system) in loops {
        system.run(2000); // mid-run: 2 s into the turn-in
        let saved = system.clone();
        let uninterrupted = system.run(300);
        let mut intact = saved.clone();
        assert_eq!(differences(&intact.run(300), &uninterrupted), 0, "{name}: the intact restore continues exactly");
        let memory = saved.controller.running.as_ref().unwrap();
        assert!(memory.controller.state.previous.is_some() && memory.controller.state.track_twist.is_some());
        let learning = memory.controller.learnt_friction().is_some();
        let slowed = memory.controller.state.pace.is_some_and(|p| p.pace < 0.99);
        let slippery = name == "slippery turn";
        assert_eq!((learning, slowed), (slippery, slippery), "{name}: pacing and learning at work");
        let band = memory.controller.options.deficit_observer.get().unwrap().band;
        let making_up = memory.controller.state.deficit.credited(band) != 0.0;
        assert_eq!(making_up, name == "weak traction", "{name}: the deficit observer at work");
        for (field, reset) in FIELDS {
            let mut restored = saved.clone();
            let run = restored.controller.running.as_mut().unwrap();
            reset(run);
            if !slippery && (field.starts_with("pace") || field.starts_with("friction")) {
                // idle on ground that carries the reference's own timing (pace 1, reference time =
                // time, which is also what a reset restarts from), and nothing is learnt
                let p = memory.controller.state.pace.unwrap();
                assert!(p.pace == 1.0 && p.ref_time == p.time && !learning, "{name}: {field} is idle: {p:?}");
                continue;
            }
            if !making_up && field.starts_with("deficit") {
                // idle where the model's traction is the plant's: inside its dead band
                continue;
            }
            assert!(run != memory, "{name}: {field}: the reset changes the memory");
            let n = differences(&restored.run(300), &uninterrupted);
            assert!(n > 0, "{name}: a restore without the {field} continues unchanged");
        }
        // `state.track_twist` and `state.pace` themselves are rebuilt from the evaluation acting
        // over the coming step before they are read: the copies in an FMU state carry nothing the
        // rows above do not.
        let mut restored = saved.clone();
        let state = &mut restored.controller.running.as_mut().unwrap().controller.state;
        (state.track_twist, state.pace) = (None, None);
        assert_eq!(differences(&restored.run(300), &uninterrupted), 0, "{name}");
    }
}

/// Fields of the engine that are not memory: what the outputs show until the next step (the
/// evaluation's diagnostics), rebuilt by each step's first act before they are read (see the test
/// above), or not read at all by the next step (the evaluation's time and the fed-back pose: the
/// pace carries the time, and the law reads the pose only at its own sample). An FMU state
/// carries them, and moving any one of them alone leaves the continuation as it was (checked).
const NOT_MEMORY: &[&str] = &[
    "/applied/feedback/pose",
    "/applied/out/e",
    "/applied/out/f_l_demand",
    "/applied/out/f_r_demand",
    "/applied/out/left/force",
    "/applied/out/left/slip",
    "/applied/out/left/sprocket_speed",
    "/applied/out/right/force",
    "/applied/out/right/slip",
    "/applied/out/right/sprocket_speed",
    "/applied/out/lyapunov",
    "/applied/out/omega_c",
    "/applied/out/v_c",
    "/applied/out/u",
    "/applied/out/pace/pace_rate",
    "/applied/out/reference",
    "/applied/out/speed_limited",
    "/applied/out/twist_limited",
    "/applied/out/deficit",
    "/controller/state/pace",
    "/controller/state/track_twist",
];

/// Every field of a serde form down to `depth` levels, as JSON pointers.
fn leaves(value: &Value, path: String, depth: usize, out: &mut Vec<String>) {
    match value {
        Value::Object(fields) if depth > 0 => {
            fields.iter().for_each(|(k, v)| leaves(v, format!("{path}/{k}"), depth - 1, out));
        }
        _ => out.push(path),
    }
}

/// `value` moved off itself: each number `x` to `2 x + 1`, each Boolean negated.
fn moved(value: &Value) -> Value {
    match value {
        Value::Number(x) => Value::from(2.0 * x.as_f64().unwrap() + 1.0),
        Value::Bool(b) => Value::Bool(!b),
        Value::Array(items) => Value::Array(items.iter().map(moved).collect()),
        Value::Object(fields) => Value::Object(fields.iter().map(|(k, v)| (k.clone(), moved(v))).collect()),
        other => other.clone(),
    }
}

/// `value` reset: each number 0, each Boolean false.
fn zeroed(value: &Value) -> Value {
    match value {
        Value::Number(_) => Value::from(0),
        Value::Bool(_) => Value::Bool(false),
        Value::Array(items) => Value::Array(items.iter().map(zeroed).collect()),
        Value::Object(fields) => Value::Object(fields.iter().map(|(k, v)| (k.clone(), zeroed(v))).collect()),
        other => other.clone(),
    }
}

#[test]
fn every_field_of_the_memory_is_needed_by_the_continuation() {
    // The table above names the parts of the memory; here each field of the engine one by one,
    // found in its serde form, so that a field added later is caught without a new row: reset
    // (zeros, or `None` for an option) or moved off its value alone, it changes the continuation
    // in one of the three loops, or it is one of `NOT_MEMORY`, where it changes nothing.
    let runs = [Loop::tramming(), Loop::slippery_turn(), Loop::aged_turn(), Loop::weak_traction()].map(|mut system| {
        system.run(2000);
        let saved = system.clone();
        let uninterrupted = system.run(300);
        (saved, uninterrupted)
    });
    let form = |saved: &Loop| serde_json::to_value(saved.controller.running.as_ref().unwrap()).unwrap();
    let mut fields = Vec::new();
    leaves(&form(&runs[1].0), String::new(), 4, &mut fields);
    let memory_fields: Vec<&String> =
        fields.iter().filter(|f| f.starts_with("/applied") || f.starts_with("/controller/state")).collect();
    assert!(memory_fields.len() >= 40, "{memory_fields:?}");
    for path in memory_fields {
        let changes = runs.iter().any(|(saved, uninterrupted)| {
            let json = form(saved);
            let field = json.pointer(path).unwrap();
            [zeroed(field), moved(field), Value::Null].into_iter().any(|value| {
                let mut edited = json.clone();
                *edited.pointer_mut(path).unwrap() = value;
                // a form the engine does not read back (null where no option is) is no restore
                serde_json::from_value::<ControllerRun>(edited).is_ok_and(|run| {
                    let mut restored = saved.clone();
                    restored.controller.running = Some(run);
                    differences(&restored.run(300), uninterrupted) > 0
                })
            })
        });
        let not_memory = NOT_MEMORY.iter().any(|p| path == p || path.starts_with(&format!("{p}/")));
        assert!(
            changes != not_memory,
            "{path}: a restore that resets or moves it alone changes the continuation: {changes}"
        );
    }
}
