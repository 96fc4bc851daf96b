//! The controller at the communication step the host chooses, with perfect state feedback: the
//! FMU (through the FMI layer's `Harness`) against `vehicle::Plant`, stepped as a master does
//! (docs/host-step.md). Within the design step `h_max` the paper's turn holds its path to 5 cm
//! from t = 5 s, and tramming (circle and waypoint path) to 2 cm from t = 10 s up to 50 ms; beyond
//! `h_max` the step is taken, said, and the commands stay finite, within their limits and do not
//! flip between them.

use fmi2::harness::Harness;
use fmi2::Model;
use tracked_vehicle_controller::{TrackedVehicleController, TRAJECTORY_WAYPOINTS};
use vehicle::{Drive, Plant, PlantParams, Pose, Tolerances, Twist};

/// The paper's start: (-1, -2) heading 0 at rest.
const START: Pose = Pose { x: -1.0, y: -2.0, theta: 0.0 };

#[derive(Clone, Copy, Debug)]
enum Scenario {
    /// 8 m/s on the 10 m circle (scenario B), 10 s, checked from 5 s.
    PaperTurn,
    /// 1 m/s on the 10 m circle (scenario C), 20 s, checked from 10 s.
    TrammingCircle,
    /// 1 m/s along the bench waypoint path (scenario C), 90 s, checked from 10 s.
    Waypoints,
}

impl Scenario {
    fn t_end(self) -> f64 {
        match self {
            Scenario::PaperTurn => 10.0,
            Scenario::TrammingCircle => 20.0,
            Scenario::Waypoints => 90.0,
        }
    }

    fn t_from(self) -> f64 {
        match self {
            Scenario::PaperTurn => 5.0,
            _ => 10.0,
        }
    }

    fn controller(self) -> TrackedVehicleController {
        let mut c = <TrackedVehicleController as Model>::new();
        match self {
            Scenario::PaperTurn => {}
            Scenario::TrammingCircle => {
                c.settings.circle.v = 1.0;
                c.settings.circle.omega = -0.1;
            }
            Scenario::Waypoints => {
                c.settings.circle.v = 1.0;
                c.settings.trajectory = TRAJECTORY_WAYPOINTS;
            }
        }
        c
    }
}

/// What a run at one step gives.
#[derive(Debug)]
struct Run {
    /// Largest distance of C to the path from the scenario's check time on, m.
    distance: f64,
    /// The controller's `h_max` at the end, s.
    h_max: f64,
    step_beyond_design: bool,
    /// Largest change of a sprocket command from one step to the next, rad/s.
    largest_command_change: f64,
    /// Largest sprocket command magnitude, rad/s.
    largest_command: f64,
    all_finite: bool,
}

/// Distance of `p` to the polyline `line`, m.
fn distance_to_polyline(p: (f64, f64), line: &[(f64, f64)]) -> f64 {
    line.windows(2)
        .map(|w| {
            let ((ax, ay), (bx, by)) = (w[0], w[1]);
            let (dx, dy) = (bx - ax, by - ay);
            let len2 = dx * dx + dy * dy;
            let s = if len2 > 0.0 { (((p.0 - ax) * dx + (p.1 - ay) * dy) / len2).clamp(0.0, 1.0) } else { 0.0 };
            (p.0 - ax - s * dx).hypot(p.1 - ay - s * dy)
        })
        .fold(f64::INFINITY, f64::min)
}

fn run(scenario: Scenario, h: f64) -> Run {
    let mut plant = Plant::new(PlantParams::default(), Tolerances::default(), START, Twist::default());
    let mut controller = Harness::new(scenario.controller());
    controller.model.feedback = plant.outputs(&Drive::SprocketSpeeds { omega_l: 0.0, omega_r: 0.0 }).planar;
    controller.exit_initialization(0.0).unwrap();
    let reference = match scenario {
        Scenario::Waypoints => {
            let r = controller.running.as_ref().unwrap().controller.reference.clone();
            let n = (scenario.t_end() / 0.01) as usize + 1;
            (0..n)
                .map(|k| {
                    let s = r.sample(k as f64 * 0.01);
                    (s.x, s.y)
                })
                .collect()
        }
        _ => vec![],
    };
    let n = (scenario.t_end() / h).round() as usize;
    let mut result = Run {
        distance: 0.0,
        h_max: 0.0,
        step_beyond_design: false,
        largest_command_change: 0.0,
        largest_command: 0.0,
        all_finite: true,
    };
    let mut before = (0.0, 0.0);
    for k in 0..n {
        let t = k as f64 * h;
        let out = controller.model.out;
        let drive = Drive::SprocketSpeeds { omega_l: out.left.sprocket_speed, omega_r: out.right.sprocket_speed };
        controller.model.feedback = plant.outputs(&drive).planar;
        controller.do_step(t, h).unwrap();
        controller.outputs_at(t + h);
        plant.advance(&drive, h).unwrap();
        let out = controller.model.out;
        let now = (out.left.sprocket_speed, out.right.sprocket_speed);
        result.all_finite &= now.0.is_finite() && now.1.is_finite();
        result.largest_command = result.largest_command.max(now.0.abs()).max(now.1.abs());
        if k > 0 {
            result.largest_command_change =
                result.largest_command_change.max((now.0 - before.0).abs()).max((now.1 - before.1).abs());
        }
        before = now;
        if t + h >= scenario.t_from() - 1e-9 {
            let c = plant.outputs(&drive).planar.pose;
            let d = match scenario {
                Scenario::Waypoints => distance_to_polyline((c.x, c.y), &reference),
                _ => ((c.x - 0.0).hypot(c.y + 10.0) - 10.0).abs(),
            };
            result.distance = result.distance.max(d);
        }
    }
    result.h_max = controller.model.h_max;
    result.step_beyond_design = controller.model.step_beyond_design;
    result
}

/// The table of figures (not a test: `cargo test --profile ci -p fmu-controller --test host_step
/// -- --ignored --nocapture table`).
#[test]
#[ignore]
fn table() {
    let steps: Vec<f64> = std::env::var("STEPS")
        .map(|s| s.split(',').map(|x| x.parse().unwrap()).collect())
        .unwrap_or_else(|_| vec![1e-3, 2e-3, 5e-3, 1e-2, 2e-2, 5e-2, 1e-1]);
    let which = std::env::var("SCEN").unwrap_or_else(|_| "ptw".into());
    for (key, scenario) in [('p', Scenario::PaperTurn), ('t', Scenario::TrammingCircle), ('w', Scenario::Waypoints)] {
        if !which.contains(key) {
            continue;
        }
        for &h in &steps {
            let r = run(scenario, h);
            println!(
                "{scenario:?} h = {:5.1} ms: {:8.3} cm, h_max {:.2} ms, beyond {}, dw max {:.2}, finite {}",
                h * 1e3,
                r.distance * 100.0,
                r.h_max * 1e3,
                r.step_beyond_design,
                r.largest_command_change,
                r.all_finite
            );
        }
    }
}

/// The goals of docs/host-step.md, m.
const PAPER_GOAL: f64 = 0.05;
const TRAMMING_GOAL: f64 = 0.02;
/// The sprocket speed limit (`omega_sprocket_max`), rad/s.
const SPROCKET_MAX: f64 = 40.0;

#[test]
fn the_papers_turn_holds_its_path_within_5_cm_at_steps_up_to_20_ms() {
    for h in [1e-3, 2e-3, 5e-3, 1e-2, 2e-2] {
        let r = run(Scenario::PaperTurn, h);
        assert!(r.all_finite, "{h}");
        assert!(r.distance < PAPER_GOAL, "h = {h}: {} m off the path", r.distance);
        assert!(h <= r.h_max && !r.step_beyond_design, "h = {h} within h_max = {}", r.h_max);
    }
}

#[test]
fn tramming_holds_its_path_within_2_cm_at_steps_up_to_50_ms() {
    for scenario in [Scenario::TrammingCircle, Scenario::Waypoints] {
        for h in [1e-2, 2e-2, 5e-2] {
            let r = run(scenario, h);
            assert!(r.all_finite, "{scenario:?} {h}");
            assert!(r.distance < TRAMMING_GOAL, "{scenario:?} at h = {h}: {} m off the path", r.distance);
            // 50 ms is beyond the design step (27.8 ms): said, and tracked all the same
            assert_eq!(r.step_beyond_design, h > r.h_max, "{scenario:?} {h}");
        }
    }
}

#[test]
fn beyond_the_design_step_the_commands_stay_finite_within_their_limits_and_do_not_flip() {
    for (scenario, h) in [(Scenario::PaperTurn, 5e-2), (Scenario::PaperTurn, 1e-1), (Scenario::TrammingCircle, 1e-1)] {
        let r = run(scenario, h);
        assert!(r.step_beyond_design && h > r.h_max, "{scenario:?} {h}");
        assert!(r.all_finite && r.largest_command <= SPROCKET_MAX, "{scenario:?} {h}: {r:?}");
        // a flip between the limits changes a command by 80 rad/s; the rate limit keeps every
        // change below the sprocket limit itself
        assert!(r.largest_command_change < SPROCKET_MAX, "{scenario:?} {h}: {r:?}");
    }
}
