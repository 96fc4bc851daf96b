//! `TrackedVehiclePlant.fmu`: the vehicle of the paper as an FMI 2.0
//! Co-Simulation unit.
//!
//! This crate is glue only: the physics is in the `vehicle` crate, the C ABI
//! in `fmi2`. What is here: the variables (their names are the interface the
//! controller and the estimator connect to), how each maps onto the physics'
//! parameter and state structs, and the step.

use fmi2::logging::Num;
use fmi2::model_description::{DefaultExperiment, EnumerationItem, SimpleType};
use fmi2::{Model, ModelInfo, Variable};
use serde::{Deserialize, Serialize};
use vehicle::{Drive, Plant, PlantOutputs, PlantParams, Pose, SensorParams, StepStats, Tolerances, Twist};

/// How the plant is actuated (parameter `actuation`, an Enumeration of type [`ACTUATION`]).
pub const ACTUATION_SPROCKET_SPEEDS: i32 = 0;
pub const ACTUATION_TRACTIVE_FORCES: i32 = 1;

/// The declared type of `actuation`: its items keep the values 0 and 1 the Integer had.
pub const ACTUATION: SimpleType = SimpleType {
    name: "Actuation",
    description: "How the plant is driven",
    items: &[
        EnumerationItem {
            name: "sprocket_speed",
            value: ACTUATION_SPROCKET_SPEEDS,
            description:
                "sprocket angular velocities omega_l_cmd, omega_r_cmd (the tracks slip under the traction law)",
        },
        EnumerationItem {
            name: "force",
            value: ACTUATION_TRACTIVE_FORCES,
            description: "tractive forces F_l_cmd, F_r_cmd",
        },
    ],
};

/// Default sprocket commands, rad/s: the paper's steady turn (8 m/s, -0.8 rad/s, a clockwise
/// circle of 10 m), so that the default experiment shows the vehicle turning. The right sprocket
/// runs faster: r (omega_l + omega_r)/2 = 8 m/s, r (omega_l - omega_r)/b = -0.8 rad/s, before slip.
pub const DEFAULT_OMEGA_L_CMD: f64 = 15.12;
pub const DEFAULT_OMEGA_R_CMD: f64 = 16.88;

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
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Commands {
    pub omega_l: f64,
    pub omega_r: f64,
    pub f_l: f64,
    pub f_r: f64,
}

impl Default for Commands {
    /// The start values: the paper's steady turn in sprocket speeds, no forces.
    fn default() -> Self {
        Commands { omega_l: DEFAULT_OMEGA_L_CMD, omega_r: DEFAULT_OMEGA_R_CMD, f_l: 0.0, f_r: 0.0 }
    }
}

/// One plant instance: parameters, inputs, the running plant and its outputs.
#[derive(Clone, Serialize, Deserialize)]
pub struct TrackedVehiclePlant {
    /// The parameters in force (`params.vehicle.inertia` resolved from `inertia_setting`).
    pub params: PlantParams,
    /// Parameter `I` as set: 0 derives the inertia from m, l and b.
    pub inertia_setting: f64,
    pub tolerances: Tolerances,
    pub actuation: i32,
    /// See `vehicle::Plant::lateral_slip`.
    pub lateral_slip: bool,
    pub initial: InitialState,
    /// Sensor geometry, sampling and noise (parameters `acc*_p*`, `gps_p*`, `*_noise_std`, `gps_period`,
    /// `seed`, `acc_point_sample`).
    pub sensors: SensorParams,
    /// Start time of the run, s (set by `fmi2ExitInitializationMode`).
    pub start_time: f64,
    pub cmd: Commands,
    /// `None` until `fmi2ExitInitializationMode`: until then the state
    /// follows the initial-state parameters.
    pub plant: Option<Plant>,
    pub out: PlantOutputs,
    /// Work of the internal integrator summed over all communication steps since
    /// `fmi2ExitInitializationMode` (the `diag_*` local variables).
    pub work: StepStats,
}

impl TrackedVehiclePlant {
    /// The largest communication step the plant accepts, s: its integrator takes at most
    /// `max_steps_per_call` internal steps of at most `h_max` per call, so a longer step fails
    /// whatever the inputs; it is refused at once instead of after spending that budget.
    pub fn largest_step(&self) -> f64 {
        self.tolerances.max_steps_per_call as f64 * self.tolerances.h_max
    }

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
        plant.sensors = self.sensors;
        plant.set_start_time(self.start_time);
        plant
    }
}

/// A Real parameter bound to a field of the model.
macro_rules! parameter {
    ($name:literal, $unit:expr, $lo:expr, $hi:expr, $desc:literal, $($field:ident).+) => {
        Variable::parameter($name, $desc, $unit, |s: &TrackedVehiclePlant| s.$($field).+, |s: &mut TrackedVehiclePlant, v| s.$($field).+ = v)
            .range($lo, $hi)
    };
    ($name:literal, $unit:expr, $lo:expr, $hi:expr, $desc:literal, $($field:ident).+ $([$i:literal])+) => {
        Variable::parameter($name, $desc, $unit, |s: &TrackedVehiclePlant| s.$($field).+$([$i])+, |s: &mut TrackedVehiclePlant, v| s.$($field).+$([$i])+ = v)
            .range($lo, $hi)
    };
}

/// A Real output bound to a field of the cached outputs.
macro_rules! output {
    ($name:literal, $unit:expr, $desc:literal, $field:ident, [$($dep:literal),*]) => {
        Variable::output($name, $desc, $unit, |s: &TrackedVehiclePlant| s.out.$field).depends_on(&[$($dep),*])
    };
}

/// A read-only Integer local variable reporting one counter of the integrator's work ([`StepStats`]),
/// summed over the run (saturating at `i32::MAX`).
macro_rules! diagnostic {
    ($name:literal, $desc:literal, $field:ident) => {
        Variable::integer_local($name, $desc, |s: &TrackedVehiclePlant| {
            i32::try_from(s.work.$field).unwrap_or(i32::MAX)
        })
    };
}

/// A Real output bound to an element of the cached sensor outputs.
macro_rules! sensor_output {
    ($name:literal, $unit:expr, $desc:literal, $field:ident $([$i:literal])+, $deps:expr) => {
        Variable::output($name, $desc, $unit, |s: &TrackedVehiclePlant| s.out.$field$([$i])+).depends_on($deps)
    };
}

/// Range of the initial position, m (UTM coordinates fit).
const POS_MIN: Option<f64> = Some(-1e7);
const POS_MAX: Option<f64> = Some(1e7);
/// Range of the sensors' body-frame mounting coordinates, m.
const MOUNT_MIN: Option<f64> = Some(-100.0);
const MOUNT_MAX: Option<f64> = Some(100.0);
/// Outputs that depend on no input directly: the pose and twist, and the
/// sensors. The sensors read the last communication step (the accelerometers
/// its mean specific force, or the specific force at the communication point
/// under the step's drive; the encoders the step's sprocket speeds) and,
/// before the first step, the initial twist held steady. So a reading never
/// depends on a command set at the same point, also at initialisation, and
/// plant -> estimator -> controller -> plant is not an algebraic loop.
const NO_DEPS: &[&str] = &[];

impl fmu_common::HasPlantParams for TrackedVehiclePlant {
    fn plant_params(&self) -> &PlantParams {
        &self.params
    }
    fn plant_params_mut(&mut self) -> &mut PlantParams {
        &mut self.params
    }
    fn inertia_setting(&self) -> f64 {
        self.inertia_setting
    }
    fn inertia_setting_mut(&mut self) -> &mut f64 {
        &mut self.inertia_setting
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
            copyright: fmi2::COPYRIGHT,
            license: fmi2::LICENSE,
            default_experiment: DefaultExperiment { start_time: 0.0, stop_time: 10.0, step_size: 1e-3 },
        }
    }

    fn new() -> Self {
        let mut s = TrackedVehiclePlant {
            params: PlantParams::default(),
            inertia_setting: fmu_common::INERTIA_DERIVED,
            tolerances: Tolerances::default(),
            actuation: ACTUATION_SPROCKET_SPEEDS,
            lateral_slip: true,
            initial: InitialState::default(),
            sensors: SensorParams::default(),
            start_time: 0.0,
            cmd: Commands::default(),
            plant: None,
            out: PlantOutputs::default(),
            work: StepStats::default(),
        };
        fmu_common::HasPlantParams::sync_inertia(&mut s);
        s.update_outputs();
        s
    }

    fn variables() -> Vec<Variable<Self>> {
        let m = Some("m");
        let rad = Some("rad");
        let ms = Some("m/s");
        let rads = Some("rad/s");
        let n = Some("N");
        let ms2 = Some("m/s2");
        let mut variables = vec![
            // Inputs.
            Variable::input("omega_l_cmd", "Left sprocket angular velocity command (actuation = 0); the start value 15.12 rad/s with omega_r_cmd = 16.88 rad/s is the paper's steady turn (8 m/s, -0.8 rad/s)", rads, |s: &Self| s.cmd.omega_l, |s, v| s.cmd.omega_l = v),
            Variable::input("omega_r_cmd", "Right sprocket angular velocity command (actuation = 0); start value: see omega_l_cmd", rads, |s: &Self| s.cmd.omega_r, |s, v| s.cmd.omega_r = v),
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
            // Outputs: sensors (exact unless the noise parameters are set).
            sensor_output!("acc1_x", ms2, "Reading of accelerometer 1, body-frame x axis: specific force on level ground, mean over the last communication step (acc_point_sample = true: value at the communication point); before the first step, that of the initial twist held steady", acc[0][0], NO_DEPS),
            sensor_output!("acc1_y", ms2, "Reading of accelerometer 1, body-frame y axis: specific force on level ground, mean over the last communication step (acc_point_sample = true: value at the communication point); before the first step, that of the initial twist held steady", acc[0][1], NO_DEPS),
            sensor_output!("acc2_x", ms2, "Reading of accelerometer 2, body-frame x axis: specific force on level ground, mean over the last communication step (acc_point_sample = true: value at the communication point); before the first step, that of the initial twist held steady", acc[1][0], NO_DEPS),
            sensor_output!("acc2_y", ms2, "Reading of accelerometer 2, body-frame y axis: specific force on level ground, mean over the last communication step (acc_point_sample = true: value at the communication point); before the first step, that of the initial twist held steady", acc[1][1], NO_DEPS),
            sensor_output!("acc3_x", ms2, "Reading of accelerometer 3, body-frame x axis: specific force on level ground, mean over the last communication step (acc_point_sample = true: value at the communication point); before the first step, that of the initial twist held steady", acc[2][0], NO_DEPS),
            sensor_output!("acc3_y", ms2, "Reading of accelerometer 3, body-frame y axis: specific force on level ground, mean over the last communication step (acc_point_sample = true: value at the communication point); before the first step, that of the initial twist held steady", acc[2][1], NO_DEPS),
            sensor_output!("gps_x", m, "GPS antenna inertial x: x + (R(theta) [gps_px, gps_py])_x, held over gps_period, with noise", gps[0], NO_DEPS),
            sensor_output!("gps_y", m, "GPS antenna inertial y: y + (R(theta) [gps_px, gps_py])_y, held over gps_period, with noise", gps[1], NO_DEPS),
            sensor_output!("enc_l", rads, "Left track encoder: sprocket angular velocity over the last communication step (actuation = 1: the speed that produces the developed slip); before the first step, the initial track speed / r (no slip)", enc[0], NO_DEPS),
            sensor_output!("enc_r", rads, "Right track encoder: sprocket angular velocity over the last communication step (actuation = 1: the speed that produces the developed slip); before the first step, the initial track speed / r (no slip)", enc[1], NO_DEPS),
            // Parameters: actuation.
            Variable::enumeration_parameter("actuation", "sprocket_speed (0, default): sprocket speeds drive the tracks through slip (Fig. 4); force (1): commanded tractive forces act directly (the paper's ideal loop)", ACTUATION, |s: &Self| s.actuation, |s, v| s.actuation = v),
            Variable::boolean_parameter("lateral_slip", "true: the vehicle slides sideways under the footprint friction (eq. 20b, default); false: the nonholonomic constraint (13) with u = 0 holds exactly, v_lat = 0 (the reduced model 33 the paper's controller was designed on)", |s: &Self| s.lateral_slip, |s, v| s.lateral_slip = v),
            // Parameters: initial state.
            parameter!("x0", m, POS_MIN, POS_MAX, "Initial x of C", initial.x0),
            parameter!("y0", m, POS_MIN, POS_MAX, "Initial y of C", initial.y0),
            parameter!("theta0", rad, Some(-1e3), Some(1e3), "Initial heading", initial.theta0),
            parameter!("v0", ms, Some(-100.0), Some(100.0), "Initial forward velocity", initial.v0),
            parameter!("omega0", rads, Some(-100.0), Some(100.0), "Initial yaw rate", initial.omega0),
            // Parameters: sensors.
            parameter!("acc_noise_std", ms2, Some(0.0), Some(1e3), "Accelerometer noise standard deviation, white, each axis", sensors.acc_noise_std),
            parameter!("gps_noise_std", m, Some(0.0), Some(1e4), "GPS noise standard deviation, white, each axis (one draw per GPS sample)", sensors.gps_noise_std),
            parameter!("gps_period", Some("s"), Some(0.0), Some(1e6), "GPS sample period (sample-and-hold, sample 0 at the start time); 0 = a fresh sample at every communication point", sensors.gps_period),
            parameter!("enc_noise_std", rads, Some(0.0), Some(1e3), "Encoder noise standard deviation, white, each track", sensors.enc_noise_std),
            Variable::boolean_parameter("acc_point_sample", "false (default, what a real IMU delivers): each accelerometer reads the mean specific force over the last communication step, i.e. the velocity change over the step divided by its length, so the plant's fast slip transients are not aliased; true: the specific force at the communication point (a point sample under the drive of the last step)", |s: &Self| s.sensors.acc_point_sample, |s, v| s.sensors.acc_point_sample = v),
            Variable::integer_parameter("seed", "Seed of the sensor noise (same seed, same noise, whatever the communication step)", |s: &Self| s.sensors.seed.min(i32::MAX as u64) as i32, |s, v| s.sensors.seed = v.max(0) as u64)
                .range(Some(0.0), Some(f64::from(i32::MAX))),
            parameter!("acc1_px", m, MOUNT_MIN, MOUNT_MAX, "Body-frame x of accelerometer 1 relative to C", sensors.acc_positions[0][0]),
            parameter!("acc1_py", m, MOUNT_MIN, MOUNT_MAX, "Body-frame y of accelerometer 1 relative to C", sensors.acc_positions[0][1]),
            parameter!("acc2_px", m, MOUNT_MIN, MOUNT_MAX, "Body-frame x of accelerometer 2 relative to C", sensors.acc_positions[1][0]),
            parameter!("acc2_py", m, MOUNT_MIN, MOUNT_MAX, "Body-frame y of accelerometer 2 relative to C", sensors.acc_positions[1][1]),
            parameter!("acc3_px", m, MOUNT_MIN, MOUNT_MAX, "Body-frame x of accelerometer 3 relative to C", sensors.acc_positions[2][0]),
            parameter!("acc3_py", m, MOUNT_MIN, MOUNT_MAX, "Body-frame y of accelerometer 3 relative to C", sensors.acc_positions[2][1]),
            parameter!("gps_px", m, MOUNT_MIN, MOUNT_MAX, "Body-frame x of the GPS antenna relative to C (lever arm)", sensors.gps_offset[0]),
            parameter!("gps_py", m, MOUNT_MIN, MOUNT_MAX, "Body-frame y of the GPS antenna relative to C (lever arm)", sensors.gps_offset[1]),
            // Parameters: regularisation and numerics.
            parameter!("rtol", None, Some(1e-14), Some(1e-2), "Relative tolerance of the internal SDIRK4 integrator", tolerances.rtol),
            parameter!("atol", None, Some(1e-16), Some(1.0), "Absolute tolerance of the internal SDIRK4 integrator (units of each state)", tolerances.atol),
            // Locals: work of the internal integrator since initialisation (diagnostics, read-only).
            diagnostic!("diag_steps", "Diagnostic: accepted internal SDIRK4 steps since initialisation", steps),
            diagnostic!("diag_rejections", "Diagnostic: internal steps rejected by the error test since initialisation", rejections),
            diagnostic!("diag_newton_failures", "Diagnostic: internal steps abandoned because Newton did not converge, since initialisation", newton_failures),
            diagnostic!("diag_newton_iterations", "Diagnostic: Newton iterations (all stages of all attempted internal steps) since initialisation", newton_iterations),
            diagnostic!("diag_jacobian_evals", "Diagnostic: Jacobian evaluations of the twist dynamics since initialisation", jacobian_evals),
            diagnostic!("diag_factorisations", "Diagnostic: factorisations of the Newton iteration matrix I - h gamma J since initialisation", factorisations),
            diagnostic!("diag_rhs_evals", "Diagnostic: evaluations of the twist dynamics since initialisation", rhs_evals),
        ];
        variables.extend(fmu_common::plant_parameters());
        variables
    }

    fn exit_initialization(&mut self, start_time: f64) -> Result<(), String> {
        self.params.validate()?;
        self.tolerances.validate()?;
        self.sensors.validate_geometry()?;
        if !start_time.is_finite() {
            return Err(format!("start time {start_time} must be finite"));
        }
        self.start_time = start_time;
        self.plant = Some(self.initial_plant());
        self.work = StepStats::default();
        Ok(())
    }

    fn do_step(&mut self, _time: f64, step: f64) -> Result<(), fmi2::StepError> {
        let largest = self.largest_step();
        if step > largest {
            let (n, h_max) = (self.tolerances.max_steps_per_call, self.tolerances.h_max);
            return Err(fmi2::StepError::Refused(format!(
                "communicationStepSize {} exceeds the largest communication step this plant accepts, {} s \
                 (its integrator takes at most {n} internal steps of at most {} s per call)",
                Num(step),
                Num(largest),
                Num(h_max)
            )));
        }
        let drive = self.drive();
        let plant = self.plant.as_mut().ok_or("the plant is not initialised")?;
        let stats = plant.advance(&drive, step).map_err(|e| e.to_string())?;
        self.work.add(&stats);
        Ok(())
    }

    /// A restored state (`fmi2SetFMUstate`, `fmi2DeSerializeFMUstate`): every number finite, the
    /// parameters passing the checks of `fmi2ExitInitializationMode`, and a running plant that
    /// carries exactly these parameters, with positive step proposals.
    fn validate_state(&self) -> Result<(), String> {
        fmi2::finite::all_finite("plant", self)?;
        self.params.validate()?;
        self.tolerances.validate()?;
        self.sensors.validate()?;
        let Some(plant) = &self.plant else { return Ok(()) };
        self.sensors.validate_geometry()?;
        if plant.params != self.params
            || plant.tol != self.tolerances
            || plant.sensors != self.sensors
            || plant.lateral_slip != self.lateral_slip
        {
            return Err("the running plant's parameters differ from the FMU's parameters".into());
        }
        let st = &plant.state;
        if !(st.h_next > 0.0 && st.h_restart > 0.0 && st.newton_eta >= 0.0) {
            return Err(format!(
                "the integrator memory (h_next {}, h_restart {}, newton_eta {}) must be positive",
                st.h_next, st.h_restart, st.newton_eta
            ));
        }
        if !(st.time >= st.start_time) || st.start_time != self.start_time {
            return Err(format!("the plant's time {} is before its start time {}", st.time, st.start_time));
        }
        Ok(())
    }

    fn update_outputs(&mut self) {
        let drive = self.drive();
        // The plant's sensor readings depend on its state only (see NO_DEPS); the drive enters the
        // forces and slips.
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
    use fmi2::model_description::{rules, Causality, StartValue, TypeAttributes};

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
            r#"<Real unit="kg.m2" start="0" min="0" max="1000000000"/>"#,
            r#"copyright="Copyright (c) 2026 the tracked-vehicle-fmu contributors""#,
            r#"license="MIT OR Apache-2.0""#,
            r#"<Enumeration declaredType="Actuation" start="0"/>"#,
            r#"<Item name="sprocket_speed" value="0""#,
            r#"<Item name="force" value="1""#,
        ] {
            assert!(md.contains(needle), "{needle}");
        }
        // I = 0 derives the inertia: with Table 1 it is the 8081.4 kg m^2 of before, bit for bit
        let s = <TrackedVehiclePlant as Model>::new();
        assert_eq!(s.params.vehicle.inertia.to_bits(), 8_081.416_666_666_667_f64.to_bits());
        assert_eq!(s.params, PlantParams::default());
    }

    /// Sets a Real variable by name through its declared setter, as `fmi2SetReal` does.
    fn set(s: &mut TrackedVehiclePlant, name: &str, value: f64) {
        let vars = TrackedVehiclePlant::variables();
        let v = vars.iter().find(|v| v.name == name).unwrap_or_else(|| panic!("{name} missing"));
        match v.access {
            fmi2::variables::Access::Real { set: Some(set), .. } => set(s, value),
            _ => panic!("{name} is not a settable Real"),
        }
    }

    fn get(s: &TrackedVehiclePlant, name: &str) -> f64 {
        let vars = TrackedVehiclePlant::variables();
        let v = vars.iter().find(|v| v.name == name).unwrap_or_else(|| panic!("{name} missing"));
        match v.access {
            fmi2::variables::Access::Real { get, .. } => get(s),
            _ => panic!("{name} is not a Real"),
        }
    }

    #[test]
    fn the_yaw_inertia_follows_m_l_b_unless_set() {
        let mut s = <TrackedVehiclePlant as Model>::new();
        assert_eq!(get(&s, "I"), 0.0);
        set(&mut s, "m", 4440.0);
        let derived = 4440.0 * (5.0f64 * 5.0 + 1.1 * 1.1) / 12.0;
        assert_eq!(get(&s, "I_effective"), derived);
        set(&mut s, "l", 4.0); // in any order
        assert_eq!(get(&s, "I_effective"), 4440.0 * (16.0 + 1.21) / 12.0);
        set(&mut s, "I", 9000.0);
        assert_eq!(get(&s, "I_effective"), 9000.0);
        set(&mut s, "m", 3000.0);
        assert_eq!(get(&s, "I_effective"), 9000.0, "a set inertia is used as is");
        set(&mut s, "I", 0.0);
        assert_eq!(get(&s, "I_effective"), 3000.0 * (16.0 + 1.21) / 12.0);
        // below the accepted positive inertia (but not 0): refused at initialisation, naming I
        set(&mut s, "I", 1e-6);
        assert!(s.exit_initialization(0.0).unwrap_err().contains("yaw inertia I"));
    }

    /// Yaw rate after `t` s of a pure turning moment from rest (tractive forces, no friction).
    fn yaw_rate_under_a_moment(edit: impl Fn(&mut TrackedVehiclePlant)) -> f64 {
        let mut s = <TrackedVehiclePlant as Model>::new();
        s.actuation = ACTUATION_TRACTIVE_FORCES;
        s.cmd = Commands { omega_l: 0.0, omega_r: 0.0, f_l: 1e4, f_r: -1e4 };
        set(&mut s, "mu_t", 0.0);
        set(&mut s, "mu_l", 0.0);
        edit(&mut s);
        s.exit_initialization(0.0).unwrap();
        for k in 0..10 {
            s.do_step(k as f64 * 1e-3, 1e-3).unwrap();
        }
        s.update_outputs();
        s.out.omega
    }

    #[test]
    fn a_heavier_vehicle_turns_slower_under_the_same_moment() {
        // omega(t) = (F_l - F_r) (b/2) t / I: the yaw acceleration scales with 1/I = 12/(m (l^2 + b^2))
        let light = yaw_rate_under_a_moment(|_| {});
        let heavy = yaw_rate_under_a_moment(|s| set(s, "m", 4440.0));
        let want = 2e4 * 0.55 * 0.01 / (3700.0 * (25.0 + 1.21) / 12.0);
        assert!((light - want).abs() < 1e-9 * want, "{light} vs {want}");
        assert!((heavy / light - 3700.0 / 4440.0).abs() < 1e-9, "{heavy} / {light}");
        let fixed = yaw_rate_under_a_moment(|s| {
            set(s, "I", 8_081.416_666_666_667);
            set(s, "m", 4440.0);
        });
        assert!((fixed - light).abs() < 1e-9 * light, "I set: the mass does not change it");
    }

    #[test]
    fn sensor_variables_are_declared_with_their_dependencies() {
        let md = fmi2::description::model_description::<TrackedVehiclePlant>();
        let find =
            |name: &str| md.variables.iter().find(|v| v.name == name).unwrap_or_else(|| panic!("{name} missing"));
        let cmds: Vec<u32> =
            ["omega_l_cmd", "omega_r_cmd", "F_l_cmd", "F_r_cmd"].iter().map(|n| find(n).value_reference).collect();
        for name in ["acc1_x", "acc1_y", "acc2_x", "acc2_y", "acc3_x", "acc3_y", "enc_l", "enc_r"] {
            let v = find(name);
            assert_eq!(v.causality, Causality::Output, "{name}");
            // Read under the drive of the last step: no direct feedthrough.
            assert_eq!(v.output_dependencies, Some(vec![]), "{name}");
            assert!(!cmds.is_empty());
        }
        for name in ["gps_x", "gps_y"] {
            assert_eq!(find(name).causality, Causality::Output);
            assert_eq!(find(name).output_dependencies, Some(vec![]), "{name}");
        }
        // Mean over the step by default; the description says what each value means.
        let point = find("acc_point_sample");
        assert_eq!(point.causality, Causality::Parameter);
        assert!(matches!(point.attributes, TypeAttributes::Boolean));
        assert_eq!(point.start, Some(StartValue::Boolean(false)));
        for needle in ["false", "true", "mean", "real IMU", "divided by its length", "point sample"] {
            assert!(point.description.contains(needle), "{needle}: {}", point.description);
        }
        assert!(!<TrackedVehiclePlant as Model>::new().sensors.acc_point_sample);
        for name in [
            "acc_noise_std",
            "gps_noise_std",
            "gps_period",
            "enc_noise_std",
            "seed",
            "acc1_px",
            "acc1_py",
            "acc2_px",
            "acc2_py",
            "acc3_px",
            "acc3_py",
            "gps_px",
            "gps_py",
        ] {
            assert_eq!(find(name).causality, Causality::Parameter, "{name}");
        }
        let xml = fmi2::model_description::to_xml(&md);
        for needle in
            [r#"start="0.4330127018922193""#, r#"start="-0.4330127018922193""#, r#"start="-0.25""#, r#"unit="m/s2""#]
        {
            assert!(xml.contains(needle), "{needle}");
        }
    }

    fn initialised(f: impl Fn(&mut TrackedVehiclePlant)) -> Result<TrackedVehiclePlant, String> {
        let mut s = <TrackedVehiclePlant as Model>::new();
        f(&mut s);
        s.exit_initialization(0.0).map(|_| s)
    }

    #[test]
    fn degenerate_accelerometer_geometry_is_rejected_at_initialization() {
        type Case = (fn(&mut TrackedVehiclePlant), &'static str);
        let cases: [Case; 3] = [
            (|s| s.sensors.acc_positions[1] = s.sensors.acc_positions[0], "coincide"),
            (|s| s.sensors.acc_positions = [[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]], "collinear"),
            (|s| s.sensors.gps_period = -1.0, "gps_period"),
        ];
        for (f, what) in cases {
            let e = initialised(f).err().expect("must be rejected");
            assert!(e.contains(what) && (e.contains("acc") || e.contains("gps")), "{e}");
        }
        assert!(initialised(|_| {}).is_ok());
    }

    /// The sensor outputs (accelerometers, encoders) as bits.
    fn sensor_bits(s: &TrackedVehiclePlant) -> ([[u64; 2]; 3], [u64; 2]) {
        (s.out.acc.map(|a| a.map(f64::to_bits)), s.out.enc.map(f64::to_bits))
    }

    /// Command sets that must not move the sensor outputs at a given instant: (actuation, commands).
    const COMMANDS: [(i32, Commands); 4] = [
        (ACTUATION_SPROCKET_SPEEDS, Commands { omega_l: 17.0, omega_r: 13.0, f_l: 0.0, f_r: 0.0 }),
        (ACTUATION_SPROCKET_SPEEDS, Commands { omega_l: -30.0, omega_r: 4.0, f_l: 5e4, f_r: 0.0 }),
        (ACTUATION_TRACTIVE_FORCES, Commands { omega_l: 0.0, omega_r: 0.0, f_l: 1e5, f_r: -1e5 }),
        (ACTUATION_TRACTIVE_FORCES, Commands { omega_l: 9.0, omega_r: 9.0, f_l: 0.0, f_r: 0.0 }),
    ];

    #[test]
    fn sensor_readings_before_the_first_step_do_not_depend_on_the_commands() {
        for point in [false, true] {
            for (v0, omega0) in [(0.0, 0.0), (5.0, 0.7), (-2.0, -1.2)] {
                let mut s = <TrackedVehiclePlant as Model>::new();
                s.initial.v0 = v0;
                s.initial.omega0 = omega0;
                s.sensors.acc_point_sample = point;
                // in initialization mode (no plant yet), then initialised but before the first step
                for initialised in [false, true] {
                    if initialised {
                        s.exit_initialization(0.0).unwrap();
                    }
                    let mut first = None;
                    for (actuation, cmd) in COMMANDS {
                        (s.actuation, s.cmd) = (actuation, cmd);
                        s.update_outputs();
                        let bits = sensor_bits(&s);
                        assert_eq!(*first.get_or_insert(bits), bits, "v0 {v0} omega0 {omega0} {cmd:?}");
                    }
                    // the initial twist held steady: a_i = (0, omega v0) - omega^2 r_i, enc = V_track / r
                    let p = &s.params.vehicle;
                    for (a, r) in s.out.acc.iter().zip(s.sensors.acc_positions.iter()) {
                        let want = [-omega0 * omega0 * r[0], omega0 * v0 - omega0 * omega0 * r[1]];
                        assert!((a[0] - want[0]).abs() < 1e-14 && (a[1] - want[1]).abs() < 1e-14, "{a:?} vs {want:?}");
                    }
                    let enc = [(v0 + 0.5 * p.b * omega0) / p.r, (v0 - 0.5 * p.b * omega0) / p.r];
                    assert!((s.out.enc[0] - enc[0]).abs() < 1e-14 && (s.out.enc[1] - enc[1]).abs() < 1e-14);
                }
                // after a step, the readings are those of the step, whatever is commanded next
                s.cmd = COMMANDS[0].1;
                s.actuation = ACTUATION_SPROCKET_SPEEDS;
                s.do_step(0.0, 1e-3).unwrap();
                s.update_outputs();
                let after = sensor_bits(&s);
                assert_eq!(s.out.enc, [17.0, 13.0]);
                for (actuation, cmd) in COMMANDS {
                    (s.actuation, s.cmd) = (actuation, cmd);
                    s.update_outputs();
                    assert_eq!(sensor_bits(&s), after, "{cmd:?}");
                }
            }
        }
    }

    #[test]
    fn diagnostics_count_the_integrator_work_since_initialisation() {
        let md = fmi2::description::model_description::<TrackedVehiclePlant>();
        let names = [
            "diag_steps",
            "diag_rejections",
            "diag_newton_failures",
            "diag_newton_iterations",
            "diag_jacobian_evals",
            "diag_factorisations",
            "diag_rhs_evals",
        ];
        for name in names {
            let v = md.variables.iter().find(|v| v.name == name).unwrap_or_else(|| panic!("{name} missing"));
            assert_eq!(v.causality, Causality::Local, "{name}");
            assert!(matches!(v.attributes, TypeAttributes::Integer { .. }), "{name}: a count, without a unit");
            assert!(v.description.starts_with("Diagnostic"), "{name}");
        }
        let mut s = initialised(|s| {
            s.cmd.omega_l = 17.0;
            s.cmd.omega_r = 14.0;
        })
        .unwrap();
        assert_eq!(s.work, StepStats::default());
        for k in 0..100 {
            s.do_step(k as f64 * 1e-3, 1e-3).unwrap();
        }
        let w = s.work;
        assert!(w.steps >= 100 && w.newton_iterations >= 5 * w.steps, "{w:?}");
        assert!(w.rhs_evals >= w.newton_iterations && w.factorisations >= w.steps, "{w:?}");
        s.exit_initialization(0.0).unwrap();
        assert_eq!(s.work, StepStats::default(), "a new run counts from zero");
    }

    #[test]
    fn steps_produce_sensor_outputs_and_state_round_trips() {
        let mut s = initialised(|s| {
            s.cmd.omega_l = 17.0;
            s.cmd.omega_r = 14.0;
            s.sensors.gps_period = 0.1;
            s.sensors.gps_noise_std = 0.2;
            s.sensors.acc_noise_std = 0.05;
            s.sensors.seed = 4;
        })
        .unwrap();
        let mut t = 0.0;
        for _ in 0..500 {
            s.do_step(t, 1e-3).unwrap();
            t += 1e-3;
        }
        s.update_outputs();
        let plant = s.plant.as_ref().unwrap();
        assert!((plant.state.time - 0.5).abs() < 1e-12);
        assert_eq!(plant.state.gps_hold.index, 5);
        let o = s.out;
        assert_eq!(o.enc, [17.0, 14.0]);
        for x in o.acc.iter().flatten().chain(o.gps.iter()) {
            assert!(x.is_finite());
        }
        let mut copy = s.clone();
        for _ in 0..50 {
            s.do_step(t, 1e-3).unwrap();
            copy.do_step(t, 1e-3).unwrap();
            t += 1e-3;
        }
        s.update_outputs();
        copy.update_outputs();
        assert_eq!(s.out, copy.out);
    }
}
