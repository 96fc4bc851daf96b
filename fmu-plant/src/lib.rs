//! `TrackedVehiclePlant.fmu`: the vehicle of the paper as an FMI 2.0
//! Co-Simulation unit.
//!
//! This crate is glue only: the physics is in the `vehicle` crate, the C ABI
//! in `fmi2`. What is here: the variables (names fixed by INTERFACE.md), how
//! each maps onto the physics' parameter and state structs, and the step.

use fmi2::model_description::DefaultExperiment;
use fmi2::{Model, ModelInfo, Variable};
use serde::{Deserialize, Serialize};
use vehicle::{Drive, Plant, PlantOutputs, PlantParams, Pose, Tolerances, Twist};

/// How the plant is actuated (parameter `actuation`).
pub const ACTUATION_SPROCKET_SPEEDS: i32 = 0;
pub const ACTUATION_TRACTIVE_FORCES: i32 = 1;

/// The initial pose and twist (parameters `x0` ... `omega0`).
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize)]
pub struct InitialState {
    pub x0: f64,
    pub y0: f64,
    pub theta0: f64,
    pub v0: f64,
    pub omega0: f64,
}

/// The four command inputs, held over each communication step.
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize)]
pub struct Commands {
    pub omega_l: f64,
    pub omega_r: f64,
    pub f_l: f64,
    pub f_r: f64,
}

/// One plant instance: parameters, inputs, the running plant and its outputs.
#[derive(Clone, Serialize, Deserialize)]
pub struct TrackedVehiclePlant {
    pub params: PlantParams,
    pub tolerances: Tolerances,
    pub actuation: i32,
    /// See `vehicle::Plant::lateral_slip`.
    pub lateral_slip: bool,
    pub initial: InitialState,
    pub cmd: Commands,
    /// `None` until `fmi2ExitInitializationMode`: until then the state
    /// follows the initial-state parameters.
    pub plant: Option<Plant>,
    pub out: PlantOutputs,
}

impl TrackedVehiclePlant {
    fn drive(&self) -> Drive {
        if self.actuation == ACTUATION_TRACTIVE_FORCES {
            Drive::TractiveForces { f_l: self.cmd.f_l, f_r: self.cmd.f_r }
        } else {
            Drive::SprocketSpeeds { omega_l: self.cmd.omega_l, omega_r: self.cmd.omega_r }
        }
    }

    fn initial_plant(&self) -> Plant {
        let i = &self.initial;
        let mut plant = Plant::new(
            self.params,
            self.tolerances,
            Pose { x: i.x0, y: i.y0, theta: i.theta0 },
            Twist { vx: i.v0, vy: 0.0, omega: i.omega0 },
        );
        plant.lateral_slip = self.lateral_slip;
        plant
    }
}

/// A Real parameter bound to a field of the model.
macro_rules! parameter {
    ($name:literal, $unit:expr, $lo:expr, $hi:expr, $desc:literal, $($field:ident).+) => {
        Variable::parameter($name, $desc, $unit, |s: &TrackedVehiclePlant| s.$($field).+, |s: &mut TrackedVehiclePlant, v| s.$($field).+ = v)
            .range($lo, $hi)
    };
}

/// A Real output bound to a field of the cached outputs.
macro_rules! output {
    ($name:literal, $unit:expr, $desc:literal, $field:ident, [$($dep:literal),*]) => {
        Variable::output($name, $desc, $unit, |s: &TrackedVehiclePlant| s.out.$field).depends_on(&[$($dep),*])
    };
}

const NONE: Option<f64> = None;

impl fmu_common::HasPlantParams for TrackedVehiclePlant {
    fn plant_params(&self) -> &PlantParams {
        &self.params
    }
    fn plant_params_mut(&mut self) -> &mut PlantParams {
        &mut self.params
    }
}

impl Model for TrackedVehiclePlant {
    fn info() -> ModelInfo {
        ModelInfo {
            model_name: "TrackedVehiclePlant",
            model_identifier: "TrackedVehiclePlant",
            description: "Tracked vehicle skid-steering on hard ground with slip (Zou, Angeles & Hassani 2018): body-frame Newton-Euler, Janosi-Hanamoto traction, Coulomb resistance and lateral friction",
            author: "tracked-fmus developers",
            version: env!("CARGO_PKG_VERSION"),
            default_experiment: DefaultExperiment { start_time: 0.0, stop_time: 10.0, step_size: 1e-3 },
        }
    }

    fn new() -> Self {
        let mut s = TrackedVehiclePlant {
            params: PlantParams::default(),
            tolerances: Tolerances::default(),
            actuation: ACTUATION_SPROCKET_SPEEDS,
            lateral_slip: true,
            initial: InitialState::default(),
            cmd: Commands::default(),
            plant: None,
            out: PlantOutputs::default(),
        };
        s.update_outputs();
        s
    }

    fn variables() -> Vec<Variable<Self>> {
        let m = Some("m");
        let rad = Some("rad");
        let ms = Some("m/s");
        let rads = Some("rad/s");
        let n = Some("N");
        let mut variables = vec![
            // Inputs.
            Variable::input("omega_l_cmd", "Left sprocket angular velocity command (actuation = 0)", rads, |s: &Self| s.cmd.omega_l, |s, v| s.cmd.omega_l = v),
            Variable::input("omega_r_cmd", "Right sprocket angular velocity command (actuation = 0)", rads, |s: &Self| s.cmd.omega_r, |s, v| s.cmd.omega_r = v),
            Variable::input("F_l_cmd", "Left tractive force command (actuation = 1)", n, |s: &Self| s.cmd.f_l, |s, v| s.cmd.f_l = v),
            Variable::input("F_r_cmd", "Right tractive force command (actuation = 1)", n, |s: &Self| s.cmd.f_r, |s, v| s.cmd.f_r = v),
            // Outputs: pose and twist of C.
            output!("x", m, "Inertial x of the centre of mass C", x, []),
            output!("y", m, "Inertial y of the centre of mass C", y, []),
            output!("theta", rad, "Heading: angle from the inertial x axis to the body x axis (positive when the left track runs faster)", theta, []),
            output!("v", ms, "Body-frame forward velocity of C", v, []),
            output!("v_lat", ms, "Body-frame lateral velocity of C (positive towards body +y)", v_lat, []),
            output!("omega", rads, "Yaw rate theta_dot", omega, []),
            output!("alpha", rad, "Slip angle atan(v_lat / v) (eq. 1a)", alpha, []),
            output!("beta", rad, "Direction of travel theta + alpha (eq. 36)", beta, []),
            output!("u_icr", m, "Offset of the instantaneous centre ahead of C, -v_lat/omega (eq. 13), regularised at omega = 0", u_icr, []),
            // Outputs: track-terrain interaction.
            output!("sigma_l", None, "Left track slip ratio (eq. 2a; in [-1, 1], negative when braking)", sigma_l, ["omega_l_cmd", "F_l_cmd"]),
            output!("sigma_r", None, "Right track slip ratio (eq. 2b; in [-1, 1], negative when braking)", sigma_r, ["omega_r_cmd", "F_r_cmd"]),
            output!("F_l", n, "Tractive force developed by the left track (eq. 23)", f_l, ["omega_l_cmd", "F_l_cmd"]),
            output!("F_r", n, "Tractive force developed by the right track (eq. 23)", f_r, ["omega_r_cmd", "F_r_cmd"]),
            output!("R_l", n, "Longitudinal motion resistance of the left track (eq. 24), opposing its motion", r_l, []),
            output!("R_r", n, "Longitudinal motion resistance of the right track (eq. 24), opposing its motion", r_r, []),
            output!("F_y", n, "Lateral friction force on the vehicle (eq. 25)", f_y, []),
            output!("M_z", Some("N.m"), "Lateral friction moment on the vehicle about C (eq. 27, sign corrected: opposes rotation)", m_z, []),
            output!("V_l", ms, "Forward speed of the left track, v + (b/2) omega", v_l, []),
            output!("V_r", ms, "Forward speed of the right track, v - (b/2) omega", v_r, []),
            // Parameters: actuation.
            Variable::integer_parameter("actuation", "0: sprocket speeds drive the tracks through slip (Fig. 4); 1: commanded tractive forces act directly (the paper's ideal loop)", |s: &Self| s.actuation, |s, v| s.actuation = v)
                .range(Some(0.0), Some(1.0)),
            Variable::boolean_parameter("lateral_slip", "true: the vehicle slides sideways under the footprint friction (eq. 20b, default); false: the nonholonomic constraint (13) with u = 0 holds exactly, v_lat = 0 (the reduced model 33 the paper's controller was designed on)", |s: &Self| s.lateral_slip, |s, v| s.lateral_slip = v),
            // Parameters: initial state.
            parameter!("x0", m, NONE, NONE, "Initial x of C", initial.x0),
            parameter!("y0", m, NONE, NONE, "Initial y of C", initial.y0),
            parameter!("theta0", rad, NONE, NONE, "Initial heading", initial.theta0),
            parameter!("v0", ms, NONE, NONE, "Initial forward velocity", initial.v0),
            parameter!("omega0", rads, NONE, NONE, "Initial yaw rate", initial.omega0),
            // Parameters: regularisation and numerics.
            parameter!("rtol", None, Some(1e-14), Some(1e-2), "Relative tolerance of the internal SDIRK4 integrator", tolerances.rtol),
            parameter!("atol", None, Some(1e-16), Some(1.0), "Absolute tolerance of the internal SDIRK4 integrator (units of each state)", tolerances.atol),
        ];
        variables.extend(fmu_common::plant_parameters());
        variables
    }

    fn exit_initialization(&mut self, _start_time: f64) -> Result<(), String> {
        self.params.validate()?;
        self.tolerances.validate()?;
        self.plant = Some(self.initial_plant());
        Ok(())
    }

    fn do_step(&mut self, _time: f64, step: f64) -> Result<(), String> {
        let drive = self.drive();
        let plant = self.plant.as_mut().ok_or("the plant is not initialised")?;
        plant.advance(&drive, step).map(|_| ()).map_err(|e| e.to_string())
    }

    fn update_outputs(&mut self) {
        let drive = self.drive();
        self.out = match &self.plant {
            Some(plant) => plant.outputs(&drive),
            None => self.initial_plant().outputs(&drive),
        };
    }
}

fmi2::export_fmi2!(TrackedVehiclePlant);

#[cfg(test)]
mod tests {
    use super::*;
    use fmi2::model_description::{rules, Causality};

    #[test]
    fn description_is_valid_and_has_the_interface_names() {
        let md = fmi2::description::model_description::<TrackedVehiclePlant>();
        assert_eq!(rules::check(&md), Vec::<String>::new());
        let names: Vec<(&str, Causality)> = md.variables.iter().map(|v| (v.name.as_str(), v.causality)).collect();
        for (name, causality) in [
            ("omega_l_cmd", Causality::Input),
            ("omega_r_cmd", Causality::Input),
            ("F_l_cmd", Causality::Input),
            ("F_r_cmd", Causality::Input),
            ("actuation", Causality::Parameter),
            ("m", Causality::Parameter),
            ("I", Causality::Parameter),
            ("r", Causality::Parameter),
            ("l", Causality::Parameter),
            ("h", Causality::Parameter),
            ("b", Causality::Parameter),
            ("K", Causality::Parameter),
            ("c", Causality::Parameter),
            ("phi", Causality::Parameter),
            ("mu_l", Causality::Parameter),
            ("mu_t", Causality::Parameter),
            ("g", Causality::Parameter),
            ("x0", Causality::Parameter),
            ("y0", Causality::Parameter),
            ("theta0", Causality::Parameter),
            ("v0", Causality::Parameter),
            ("omega0", Causality::Parameter),
            ("x", Causality::Output),
            ("y", Causality::Output),
            ("theta", Causality::Output),
            ("v", Causality::Output),
            ("v_lat", Causality::Output),
            ("omega", Causality::Output),
            ("alpha", Causality::Output),
            ("beta", Causality::Output),
            ("u_icr", Causality::Output),
            ("sigma_l", Causality::Output),
            ("sigma_r", Causality::Output),
            ("F_l", Causality::Output),
            ("F_r", Causality::Output),
        ] {
            assert!(names.contains(&(name, causality)), "{name} ({causality:?}) missing");
        }
    }

    #[test]
    fn table_1_defaults_are_the_start_values() {
        let md = fmi2::model_description::to_xml(&fmi2::description::model_description::<TrackedVehiclePlant>());
        for needle in [
            r#"name="m" valueReference"#,
            r#"start="3700""#,
            r#"start="0.67""#,
            r#"start="70000""#,
            r#"start="8081.416666666667""#,
        ] {
            assert!(md.contains(needle), "{needle}");
        }
    }
}
