//! The co-simulation systems shipped as SSP archives, declared once: their
//! instances, their connections and their parameter sets.
//!
//! The Python package reads its wiring from here too ([`wiring_json`], generated into
//! `python/tracked_fmus/wiring.json` and checked by a test). The connections: the plant's state straight into the controller
//! (`TrackedVehicleLoop`, perfect state feedback), or the plant's sensors and
//! its count of GPS fixes into the estimator and the estimate, with what it
//! has learnt of the ground, into the controller (`TrackedVehicleSystem`); the
//! controller's commands into the plant in both.
//! Each parameter set is one of the scenarios; the first is the archive's
//! default (`SystemStructure.ssd`), the others are its variants.

/// The state the plant outputs and the estimator estimates: the controller's inputs.
pub const STATE: [&str; 6] = ["x", "y", "theta", "v", "v_lat", "omega"];

/// The plant's sensor outputs: the estimator's measurement inputs.
pub const SENSORS: [&str; 10] =
    ["acc1_x", "acc1_y", "acc2_x", "acc2_y", "acc3_x", "acc3_y", "gps_x", "gps_y", "enc_l", "enc_r"];

/// The plant's count of GPS fixes (an Integer): the estimator's input that tells a fresh fix from
/// one held, wired after the sensors.
pub const GPS_FIXES: [&str; 1] = ["gps_fix_count"];

/// What the estimator learns of the ground: the controller's input that replaces its own `mu_t`,
/// wired after the state.
pub const TERRAIN: [&str; 1] = ["mu_t_est"];

/// How long before the communication point the estimate stands: the controller's input that
/// carries an estimate a step old (at steps beyond the estimator's `h_design`) to the step's end,
/// wired last.
pub const STATE_AGE: [&str; 1] = ["state_age"];

/// The controller's commands: sprocket speeds and tractive forces, the plant's inputs.
pub const COMMANDS: [&str; 4] = ["omega_l_cmd", "omega_r_cmd", "F_l_cmd", "F_r_cmd"];

/// Communication step of every system, s.
pub const STEP_SIZE: f64 = 1e-3;

/// The paper's start (section 4): the vehicle at [-1, -2, 0] at rest.
const PAPER_START: [(&str, f64); 3] = [("x0", -1.0), ("y0", -2.0), ("theta0", 0.0)];

/// Drill-rig tramming: 1 m/s on a 10 m circle, clockwise.
const TRAMMING_REFERENCE: [(&str, f64); 2] = [("v_ref", 1.0), ("omega_ref", -0.1)];

/// The noise figures of the estimator's noisy scenarios, set in the plant and
/// in the estimator (accelerometers and GPS 0.02, GPS at 10 Hz, encoders 0.01).
const SENSOR_NOISE: [(&str, f64); 4] =
    [("acc_noise_std", 0.02), ("gps_noise_std", 0.02), ("gps_period", 0.1), ("enc_noise_std", 0.01)];

/// The plant's noise seed in the noisy scenarios (the estimator has none).
const NOISE_SEED: i32 = 1;

/// One FMU instance of a system.
#[derive(Clone, Debug, PartialEq)]
pub struct Instance {
    /// The component's name in the SSD (and the driver's instance name).
    pub name: &'static str,
    /// The FMU's model identifier: its archive is `resources/<model>.fmu`.
    pub model: &'static str,
}

/// An output of one instance into an input of another.
#[derive(Clone, Debug, PartialEq)]
pub struct Connection {
    pub start_element: &'static str,
    pub start_connector: &'static str,
    pub end_element: &'static str,
    pub end_connector: &'static str,
}

/// A parameter value, typed as in the model description.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Value {
    Real(f64),
    Integer(i32),
}

impl Value {
    /// The SSP/FMI base type: `Real` or `Integer`.
    pub fn type_name(&self) -> &'static str {
        match self {
            Value::Real(_) => "Real",
            Value::Integer(_) => "Integer",
        }
    }

    /// The value as an XML attribute (`xs:double`, `xs:int`);
    /// a Real is written in the shortest form that reads back exactly.
    pub fn text(&self) -> String {
        match self {
            Value::Real(v) => format!("{v}"),
            Value::Integer(v) => v.to_string(),
        }
    }
}

/// One parameter of one instance.
#[derive(Clone, Debug, PartialEq)]
pub struct Parameter {
    pub instance: &'static str,
    pub name: &'static str,
    pub value: Value,
}

/// One scenario: the values to set before initialisation and its length.
#[derive(Clone, Debug, PartialEq)]
pub struct ParameterSet {
    /// Also the variant's SSD name (`<name>.ssd`) and the SSV files' prefix.
    pub name: &'static str,
    pub description: &'static str,
    /// The default experiment's stop time, s (start 0).
    pub stop_time: f64,
    pub parameters: Vec<Parameter>,
}

impl ParameterSet {
    /// The parameters of one instance, in declaration order.
    pub fn of<'a>(&'a self, instance: &'a str) -> impl Iterator<Item = &'a Parameter> + 'a {
        self.parameters.iter().filter(move |p| p.instance == instance)
    }
}

/// A system of connected FMU instances and its scenarios.
#[derive(Clone, Debug, PartialEq)]
pub struct System {
    /// The archive's base name (`<name>.ssp`) and the SSD's name.
    pub name: &'static str,
    pub description: &'static str,
    pub instances: Vec<Instance>,
    pub connections: Vec<Connection>,
    /// Outputs (instance, variable) listed as connectors though they may
    /// drive nothing: what importers that record only connectors record.
    pub observed: Vec<(&'static str, &'static str)>,
    /// The first is the default (`SystemStructure.ssd`).
    pub parameter_sets: Vec<ParameterSet>,
}

/// Every system the packaging writes.
pub fn all() -> Vec<System> {
    vec![state_feedback_loop(), estimated_loop()]
}

/// Plant and controller, the plant's state fed back as it is.
pub fn state_feedback_loop() -> System {
    System {
        name: "TrackedVehicleLoop",
        description: "Tracked vehicle under the trajectory-tracking controller with perfect state feedback: \
                      plant -> controller (state) -> plant (commands)",
        instances: vec![PLANT, CONTROLLER],
        connections: [links("plant", "controller", &STATE), links("controller", "plant", &COMMANDS)].concat(),
        observed: truth(),
        parameter_sets: scenarios(false),
    }
}

/// Plant, estimator and controller: the controller acts on the estimate.
pub fn estimated_loop() -> System {
    System {
        name: "TrackedVehicleSystem",
        description: "Tracked vehicle, state estimator and trajectory-tracking controller: \
                      plant -> estimator (sensors) -> controller (state estimate) -> plant (commands)",
        instances: vec![PLANT, ESTIMATOR, CONTROLLER],
        connections: [
            links("plant", "estimator", &SENSORS),
            links("plant", "estimator", &GPS_FIXES),
            links("estimator", "controller", &STATE),
            links("estimator", "controller", &TERRAIN),
            links("controller", "plant", &COMMANDS),
            links("estimator", "controller", &STATE_AGE),
        ]
        .concat(),
        observed: truth(),
        parameter_sets: scenarios(true),
    }
}

const PLANT: Instance = Instance { name: "plant", model: "TrackedVehiclePlant" };
const ESTIMATOR: Instance = Instance { name: "estimator", model: "TrackedVehicleEstimator" };
const CONTROLLER: Instance = Instance { name: "controller", model: "TrackedVehicleController" };

/// The plant's true state, the figure every run is judged by.
fn truth() -> Vec<(&'static str, &'static str)> {
    STATE.iter().map(|&s| ("plant", s)).collect()
}

/// `from.v -> to.v` for every `v` of `signals` (same name at both ends).
fn links(from: &'static str, to: &'static str, signals: &[&'static str]) -> Vec<Connection> {
    signals
        .iter()
        .map(|&s| Connection { start_element: from, start_connector: s, end_element: to, end_connector: s })
        .collect()
}

/// `instance.name = value` for each real pair.
fn reals<'a>(instance: &'static str, values: &'a [(&'static str, f64)]) -> impl Iterator<Item = Parameter> + 'a {
    values.iter().map(move |&(name, v)| Parameter { instance, name, value: Value::Real(v) })
}

/// The paper's scenario, tramming and the paper's scenario with noisy
/// sensors; `estimator`: whether the system has one (it starts from the
/// plant's heading and, with noisy sensors, knows their noise figures).
fn scenarios(estimator: bool) -> Vec<ParameterSet> {
    vec![
        scenario(
            "paper",
            "The paper's scenario: from [-1, -2, 0] onto the 10 m circle at 8 m/s, exact sensors",
            10.0,
            estimator,
            &[],
            false,
        ),
        scenario(
            "tramming",
            "Drill-rig tramming: from [-1, -2, 0] at 1 m/s on the 10 m circle, exact sensors",
            20.0,
            estimator,
            &TRAMMING_REFERENCE,
            false,
        ),
        scenario(
            "noisy",
            "The paper's scenario with noisy sensors (accelerometers and GPS 0.02, GPS at 10 Hz, \
                           encoders 0.01, seed 1)",
            10.0,
            estimator,
            &[],
            true,
        ),
    ]
}

/// One scenario's parameters: the plant's start (and noise), the
/// estimator's initial heading (and noise figures), the controller's reference.
fn scenario(
    name: &'static str,
    description: &'static str,
    stop_time: f64,
    estimator: bool,
    reference: &[(&'static str, f64)],
    noisy: bool,
) -> ParameterSet {
    let mut parameters: Vec<Parameter> = reals("plant", &PAPER_START).collect();
    if noisy {
        parameters.extend(reals("plant", &SENSOR_NOISE));
        parameters.push(Parameter { instance: "plant", name: "seed", value: Value::Integer(NOISE_SEED) });
    }
    if estimator {
        let heading = PAPER_START.iter().find(|(n, _)| *n == "theta0").map_or(0.0, |&(_, v)| v);
        parameters.extend(reals("estimator", &[("theta0", heading)]));
        if noisy {
            parameters.extend(reals("estimator", &SENSOR_NOISE));
        }
    }
    parameters.extend(reals("controller", reference));
    ParameterSet { name, description, stop_time, parameters }
}

/// The wiring as the Python package reads it (`python/tracked_fmus/wiring.json`, generated from
/// this table and checked by the test `the_python_packages_wiring_is_this_table`): the signal
/// groups by name, and each system's connections as `[from, output, to, input]`.
pub fn wiring_json() -> String {
    let groups: [(&str, &[&str]); 6] = [
        ("STATE", &STATE),
        ("SENSORS", &SENSORS),
        ("GPS_FIXES", &GPS_FIXES),
        ("TERRAIN", &TERRAIN),
        ("COMMANDS", &COMMANDS),
        ("STATE_AGE", &STATE_AGE),
    ];
    let groups: serde_json::Map<String, serde_json::Value> =
        groups.into_iter().map(|(name, signals)| (name.to_string(), serde_json::json!(signals))).collect();
    let systems: serde_json::Map<String, serde_json::Value> = all()
        .iter()
        .map(|system| {
            let links: Vec<[&str; 4]> = system
                .connections
                .iter()
                .map(|c| [c.start_element, c.start_connector, c.end_element, c.end_connector])
                .collect();
            (system.name.to_string(), serde_json::json!(links))
        })
        .collect();
    let wiring = serde_json::json!({
        "generated_by": "packaging/src/systems.rs (wiring_json)",
        "groups": groups,
        "systems": systems,
    });
    serde_json::to_string_pretty(&wiring).expect("the wiring is plain JSON") + "\n"
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::HashSet;

    fn pairs(system: &System) -> Vec<(&'static str, &'static str, &'static str, &'static str)> {
        system
            .connections
            .iter()
            .map(|c| (c.start_element, c.start_connector, c.end_element, c.end_connector))
            .collect()
    }

    /// The Python package's copy of the wiring, generated from this table: after a change,
    /// `package-fmus wiring > python/tracked_fmus/wiring.json` (or this test with
    /// TRACKED_FMUS_WRITE_WIRING=1) writes it.
    #[test]
    fn the_python_packages_wiring_is_this_table() {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../python/tracked_fmus/wiring.json");
        if std::env::var_os("TRACKED_FMUS_WRITE_WIRING").is_some() {
            std::fs::write(&path, wiring_json()).unwrap();
        }
        let committed = std::fs::read_to_string(&path).unwrap_or_default();
        assert!(
            committed == wiring_json(),
            "{} is not the wiring of packaging/src/systems.rs: regenerate it with \
             `cargo run -p packaging -- wiring > python/tracked_fmus/wiring.json`",
            path.display()
        );
    }

    #[test]
    fn the_loop_feeds_the_state_back_and_the_commands_forward() {
        let c = pairs(&state_feedback_loop());
        assert_eq!(c.len(), STATE.len() + COMMANDS.len());
        assert_eq!(c[0], ("plant", "x", "controller", "x"));
        assert_eq!(c[STATE.len()], ("controller", "omega_l_cmd", "plant", "omega_l_cmd"));
        assert!(c.contains(&("controller", "F_r_cmd", "plant", "F_r_cmd")));
    }

    #[test]
    fn the_system_runs_sensors_through_the_estimator() {
        let c = pairs(&estimated_loop());
        assert_eq!(
            c.len(),
            SENSORS.len() + GPS_FIXES.len() + STATE.len() + TERRAIN.len() + COMMANDS.len() + STATE_AGE.len()
        );
        assert!(c.contains(&("plant", "gps_x", "estimator", "gps_x")));
        assert_eq!(c[SENSORS.len()], ("plant", "gps_fix_count", "estimator", "gps_fix_count"), "after the sensors");
        assert!(c.contains(&("estimator", "omega", "controller", "omega")));
        let after_state = SENSORS.len() + GPS_FIXES.len() + STATE.len();
        assert_eq!(c[after_state], ("estimator", "mu_t_est", "controller", "mu_t_est"), "after the state");
        assert_eq!(c[c.len() - 1], ("estimator", "state_age", "controller", "state_age"), "last");
        assert!(!c.iter().any(|&(from, _, to, _)| from == "plant" && to == "controller"));
    }

    #[test]
    fn the_plants_state_is_observed_in_both() {
        for system in all() {
            assert_eq!(system.observed, STATE.map(|s| ("plant", s)), "{}", system.name);
        }
    }

    #[test]
    fn every_input_is_driven_once_by_an_instance_of_the_system() {
        for system in all() {
            let names: HashSet<_> = system.instances.iter().map(|i| i.name).collect();
            assert_eq!(names.len(), system.instances.len(), "{}: instance names repeat", system.name);
            let mut inputs = HashSet::new();
            for c in &system.connections {
                assert!(names.contains(c.start_element) && names.contains(c.end_element), "{c:?}");
                assert!(
                    inputs.insert((c.end_element, c.end_connector)),
                    "{}: {c:?} drives a driven input",
                    system.name
                );
            }
        }
    }

    #[test]
    fn the_default_set_is_the_papers_scenario_with_exact_sensors() {
        for system in all() {
            let default = &system.parameter_sets[0];
            assert_eq!((default.name, default.stop_time), ("paper", 10.0));
            let plant: Vec<_> = default.of("plant").map(|p| (p.name, p.value)).collect();
            assert_eq!(plant, [("x0", Value::Real(-1.0)), ("y0", Value::Real(-2.0)), ("theta0", Value::Real(0.0))]);
            assert_eq!(default.of("controller").count(), 0, "the paper's scenario keeps the controller's defaults");
        }
    }

    #[test]
    fn the_noisy_sets_seed_only_the_plant() {
        let system = estimated_loop();
        let noisy = system.parameter_sets.iter().find(|s| s.name == "noisy").unwrap();
        assert_eq!(noisy.of("plant").find(|p| p.name == "seed").map(|p| p.value), Some(Value::Integer(1)));
        assert!(noisy.of("estimator").all(|p| p.name != "seed"));
        let noise = |i| noisy.of(i).filter(|p| p.name.ends_with("_std") || p.name == "gps_period").count();
        assert_eq!((noise("plant"), noise("estimator")), (4, 4));
    }

    #[test]
    fn tramming_sets_the_reference_and_runs_twenty_seconds() {
        for system in all() {
            let tramming = system.parameter_sets.iter().find(|s| s.name == "tramming").unwrap();
            assert_eq!(tramming.stop_time, 20.0);
            let controller: Vec<_> = tramming.of("controller").map(|p| (p.name, p.value)).collect();
            assert_eq!(controller, [("v_ref", Value::Real(1.0)), ("omega_ref", Value::Real(-0.1))]);
        }
    }

    #[test]
    fn values_are_written_in_their_shortest_exact_form() {
        assert_eq!(Value::Real(-1.0).text(), "-1");
        assert_eq!(Value::Real(0.02).text(), "0.02");
        assert_eq!(Value::Real(STEP_SIZE).text(), "0.001");
        assert_eq!(Value::Integer(1).text(), "1");
    }
}
