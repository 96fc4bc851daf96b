//! `TrackedVehicleController.fmu`: the paper's tracking controller as an FMI
//! 2.0 Co-Simulation unit.
//!
//! Glue only: the law is in the `control` crate, the C ABI in `fmi2`. The
//! controller is a digital controller with one communication step of
//! computation latency: `fmi2DoStep(t, h)` takes the state set before it,
//! carries it to `t + h` and evaluates the law there; the outputs at `t + h`
//! are that evaluation. No output depends on an input in step mode, so a
//! Jacobi master and an ordered one produce the identical run. In
//! initialization mode the outputs are the law at the state set then (the
//! command for the first step).

use control::controller::{ControlOutput, Controller, Options, Reference, Sample};
use control::law::Gains;
use control::reference::{Circle, WaypointPath};
use fmi2::model_description::{EnumerationItem, SimpleType};
use fmi2::{Context, Model, ModelError, ModelInfo, Variable};
use fmu_common::bind;
use serde::{Deserialize, Serialize};
use vehicle::{PlanarState, PlantParams};

/// Which reference (parameter `trajectory`, an Enumeration of type [`TRAJECTORY`]).
pub const TRAJECTORY_CIRCLE: i32 = 0;
pub const TRAJECTORY_WAYPOINTS: i32 = 1;

/// The declared type of `trajectory`: its items keep the values 0 and 1 the Integer had.
pub const TRAJECTORY: SimpleType =
    SimpleType::new("Trajectory", "The reference the controller tracks", TRAJECTORY_ITEMS);
const TRAJECTORY_ITEMS: &[EnumerationItem] = &[
    EnumerationItem::new(
        "circle",
        TRAJECTORY_CIRCLE,
        "eq. (35) with constant v_ref, omega_ref (a straight line for omega_ref = 0)",
    ),
    EnumerationItem::new(
        "waypoints",
        TRAJECTORY_WAYPOINTS,
        "straight edges between the waypoints joined by smooth turns (turn_radius), at v_ref",
    ),
];

/// A bench of blast holes: two rows 10 m apart, driven as a U.
pub const DEFAULT_WAYPOINTS: &str = "0,0; 12,0; 24,0; 30,5; 24,10; 12,10; 0,10";

/// The FMU's parameters beyond gains and vehicle: the reference, and the law's options held as
/// `control::Options` itself (its [`Options::engineered`] values are the start values).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Settings {
    pub trajectory: i32,
    pub circle: Circle,
    pub waypoints: String,
    pub path_accel: f64,
    pub turn_radius: f64,
    pub options: Options,
}

impl Default for Settings {
    fn default() -> Self {
        Settings {
            trajectory: TRAJECTORY_CIRCLE,
            circle: Circle { x0: 0.0, y0: 0.0, theta0: 0.0, v: 8.0, omega: -0.8 },
            waypoints: DEFAULT_WAYPOINTS.to_string(),
            path_accel: 0.5,
            turn_radius: control::reference::DEFAULT_TURN_RADIUS,
            options: Options::engineered(),
        }
    }
}

impl Settings {
    fn reference(&self) -> Result<Reference, String> {
        match self.trajectory {
            TRAJECTORY_WAYPOINTS => {
                WaypointPath::parse(&self.waypoints, self.circle.v, self.path_accel, self.turn_radius)
                    .map(Reference::Waypoints)
                    .map_err(|e| format!("waypoints: {e}"))
            }
            _ => Ok(Reference::Circle(self.circle.clone())),
        }
    }
}

/// The smallest and largest lateral friction the law takes (it divides by it): the parameter
/// `mu_t`'s range.
const MU_T_SMALLEST: f64 = fmu_common::MU_T_DIVISOR.bounds.min;
const MU_T_LARGEST: f64 = fmu_common::MU_T_DIVISOR.bounds.max;

/// The oldest fed-back state the controller takes (input `state_age`), s.
pub const STATE_AGE_MAX: f64 = 1.0;

/// One controller instance.
#[derive(Clone, Serialize, Deserialize)]
pub struct TrackedVehicleController {
    /// The controller's model of the vehicle (`model.vehicle.inertia` resolved from `inertia_setting`).
    pub model: PlantParams,
    /// Parameter `I` as set: 0 derives the inertia from m, l and b.
    pub inertia_setting: f64,
    pub gains: Gains,
    pub settings: Settings,
    pub feedback: PlanarState,
    /// Input `mu_t_est`: the ground's lateral friction as an estimator has learnt it; 0 (its start
    /// value, what an unconnected input keeps) leaves the parameter `mu_t` in force.
    pub mu_t_est: f64,
    /// Input `state_age`: how long before the communication point the fed-back state stands, s
    /// (0, the start value: the state at the communication point).
    pub state_age: f64,
    /// The ground's lateral friction the running law takes (output `mu_t_used`).
    pub mu_t_used: f64,
    /// What the outputs show: the law at the feedback set (initialization
    /// mode), then the evaluation acting over the coming step.
    pub out: ControlOutput,
    /// The gains in use (outputs `k_theta_eff`, `k_y_eff`): as set in initialization mode, then
    /// those of the running controller (after `limit_gains`).
    pub effective_gains: Gains,
    /// Output `h_max`: the largest communication step the loop is designed for, s
    /// ([`Controller::largest_design_step`]).
    pub h_max: f64,
    /// Output `step_beyond_design`: a step longer than `h_max` has been taken (and said, once).
    pub step_beyond_design: bool,
}

/// The engine of a run (held by the FMI layer from `fmi2ExitInitializationMode` on): the law with
/// its memory, and the evaluation acting over the coming step (the one-step latency).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ControllerRun {
    pub controller: Controller,
    pub applied: Sample,
}

impl TrackedVehicleController {
    fn build(&self) -> Result<Controller, String> {
        Ok(Controller::new(self.model, self.gains, self.settings.options, self.settings.reference()?))
    }

    /// The ground's lateral friction the law takes: the input `mu_t_est` when it is set (> 0,
    /// held in the parameter's range), else what `controller` has learnt of it from the fed-back
    /// twist (`learn_mu_t`), else the parameter `mu_t`.
    fn lateral_friction(&self, controller: Option<&Controller>) -> f64 {
        if self.mu_t_est > 0.0 {
            self.mu_t_est.clamp(MU_T_SMALLEST, MU_T_LARGEST)
        } else {
            controller.and_then(Controller::learnt_friction).unwrap_or(self.model.terrain.mu_t)
        }
    }
}

impl fmu_common::HasPlantParams for TrackedVehicleController {
    fn plant_params(&self) -> &PlantParams {
        &self.model
    }
    fn plant_params_mut(&mut self) -> &mut PlantParams {
        &mut self.model
    }
    fn inertia_setting(&self) -> f64 {
        self.inertia_setting
    }
    fn inertia_setting_mut(&mut self) -> &mut f64 {
        &mut self.inertia_setting
    }
}

/// Checks that the commands and every other output of an evaluation are finite: a command the
/// plant cannot take (a huge fed-back state, gains at the end of their range) fails the call
/// instead of reaching the plant, and so does a diagnostic output that overflowed (the demanded
/// force before the traction limit, the Lyapunov function) behind finite commands.
fn finite_commands(out: &control::controller::ControlOutput) -> Result<(), String> {
    let commands = [
        ("omega_l_cmd", out.left.sprocket_speed),
        ("omega_r_cmd", out.right.sprocket_speed),
        ("F_l_cmd", out.left.force),
        ("F_r_cmd", out.right.force),
    ];
    if let Some((name, x)) = commands.iter().find(|(_, x)| !x.is_finite()) {
        return Err(format!("the command {name} = {x} is not finite"));
    }
    let r = &out.reference;
    let outputs = [
        ("x_ref", r.x),
        ("y_ref", r.y),
        ("theta_ref", r.theta),
        ("v_ref_t", r.v),
        ("omega_ref_t", r.omega),
        ("e1", out.e[0]),
        ("e2", out.e[1]),
        ("e3", out.e[2]),
        ("v_c", out.v_c),
        ("omega_c", out.omega_c),
        ("e_v1", out.e_v[0]),
        ("e_v2", out.e_v[1]),
        ("u_model", out.u),
        ("F_l_demand", out.f_l_demand),
        ("F_r_demand", out.f_r_demand),
        ("sigma_l_cmd", out.left.slip),
        ("sigma_r_cmd", out.right.slip),
        ("lyapunov_V", out.lyapunov),
    ];
    match outputs.iter().find(|(_, x)| !x.is_finite()) {
        Some((name, x)) => Err(format!("the output {name} = {x} is not finite behind finite commands")),
        None => Ok(()),
    }
}

/// Where a non-finite number of a step came from, for the message of the discarded step: the
/// fed-back state, the controller's own prediction of it over the step or its memory (at a step
/// beyond `h_max` the message says so), or else the law's arithmetic on large numbers.
fn non_finite_cause(
    feedback: &PlanarState,
    applied: &Sample,
    controller: &Controller,
    step: f64,
    h_max: f64,
) -> String {
    let beyond = if step > h_max {
        format!(
            " at a communication step of {} s, beyond the h_max = {} s this controller is designed for",
            fmi2::logging::Num(step),
            fmi2::logging::Num(h_max)
        )
    } else {
        String::new()
    };
    let huge = |s: &PlanarState| {
        fmi2::finite::all_finite("", s).is_err()
            || [s.twist.v, s.twist.v_lat, s.twist.omega].iter().any(|x| x.abs() > 1e6)
    };
    if huge(feedback) {
        format!(
            "the fed-back state (v = {}, v_lat = {}, omega = {}) is beyond what the law's arithmetic carries{beyond}",
            feedback.twist.v, feedback.twist.v_lat, feedback.twist.omega
        )
    } else if huge(&applied.feedback) {
        format!("the controller's prediction of the feedback over the step diverged (v = {}, omega = {}) from a moderate fed-back state{beyond}", applied.feedback.twist.v, applied.feedback.twist.omega)
    } else if fmi2::finite::all_finite("memory", &controller.state).is_err() {
        format!("the controller's memory (integral, filters) overflowed{beyond}")
    } else {
        format!("the law overflowed at a moderate fed-back and predicted state (check the gains){beyond}")
    }
}

/// An output computed from the last evaluation of the law: it depends on no input in step mode
/// (the one-step latency), and in initialization mode on the fed-back state ([`INPUTS`]).
fn law(output: Variable<TrackedVehicleController>) -> Variable<TrackedVehicleController> {
    output.depends_on(&[]).initially_depends_on(INPUTS)
}

/// What the outputs depend on in initialization mode (the law at the state set then).
const INPUTS: &[&str] = &["x", "y", "theta", "v", "v_lat", "omega"];
/// Range of the gains: from 0 (or a small positive value where the law divides by the gain) to
/// far beyond any useful tuning, but finite, so that the commands stay finite.
const GAIN_MIN: Option<f64> = Some(1e-6);
const GAIN_MAX: Option<f64> = Some(1e4);

fn flag(b: bool) -> f64 {
    if b {
        1.0
    } else {
        0.0
    }
}

impl TrackedVehicleController {
    /// The inputs (the fed-back state) and the outputs, in the order of their value references.
    #[rustfmt::skip]
    fn io_variables() -> Vec<Variable<Self>> {
        let m = Some("m");
        let ms = Some("m/s");
        let rad = Some("rad");
        let rads = Some("rad/s");
        let n = Some("N");
        vec![
            // Inputs: the fed-back state.
            bind!(Variable::input("x", "Fed-back inertial x of C", m), |s: Self| &mut s.feedback.pose.x),
            bind!(Variable::input("y", "Fed-back inertial y of C", m), |s: Self| &mut s.feedback.pose.y),
            bind!(Variable::input("theta", "Fed-back heading", rad), |s: Self| &mut s.feedback.pose.theta),
            bind!(Variable::input("v", "Fed-back body-frame forward velocity of C", ms), |s: Self| &mut s.feedback.twist.v),
            bind!(Variable::input("v_lat", "Fed-back body-frame lateral velocity of C", ms), |s: Self| &mut s.feedback.twist.v_lat),
            bind!(Variable::input("omega", "Fed-back yaw rate", rads), |s: Self| &mut s.feedback.twist.omega),
            // Outputs: commands.
            law(bind!(Variable::output("omega_l_cmd", "Left sprocket angular velocity command (traction law and slip inverted, eqs. 23, 2a)", rads), |s: Self| s.out.left.sprocket_speed)),
            law(bind!(Variable::output("omega_r_cmd", "Right sprocket angular velocity command (eqs. 23, 2b)", rads), |s: Self| s.out.right.sprocket_speed)),
            law(bind!(Variable::output("F_l_cmd", "Left tractive force of eq. (42), after the traction limit when it is on", n), |s: Self| s.out.left.force)),
            law(bind!(Variable::output("F_r_cmd", "Right tractive force of eq. (42), after the traction limit when it is on", n), |s: Self| s.out.right.force)),
            // Outputs: reference and errors.
            law(bind!(Variable::output("x_ref", "Reference x (eq. 35)", m), |s: Self| s.out.reference.x)),
            law(bind!(Variable::output("y_ref", "Reference y (eq. 35)", m), |s: Self| s.out.reference.y)),
            law(bind!(Variable::output("theta_ref", "Reference heading (eq. 35)", rad), |s: Self| s.out.reference.theta)),
            law(bind!(Variable::output("v_ref_t", "Reference speed at this instant", ms), |s: Self| s.out.reference.v)),
            law(bind!(Variable::output("omega_ref_t", "Reference yaw rate at this instant", rads), |s: Self| s.out.reference.omega)),
            law(bind!(Variable::output("e1", "Forward pose error in the body frame (eq. 36)", m), |s: Self| s.out.e[0])),
            law(bind!(Variable::output("e2", "Lateral pose error in the body frame (eq. 36)", m), |s: Self| s.out.e[1])),
            law(bind!(Variable::output("e3", "Heading error theta_ref - beta, beta = theta + alpha (eq. 36 divided by L)", rad), |s: Self| s.out.e[2] / s.model.gyration_length())),
            law(bind!(Variable::output("v_c", "Auxiliary forward velocity command (eq. 38)", ms), |s: Self| s.out.v_c)),
            law(bind!(Variable::output("omega_c", "Auxiliary yaw-rate command (eq. 38)", rads), |s: Self| s.out.omega_c)),
            // Outputs: what a user tuning it wants to see.
            law(bind!(Variable::output("e_v1", "Twist error v_c - v (eq. 41)", ms), |s: Self| s.out.e_v[0])),
            law(bind!(Variable::output("e_v2", "Homogeneous twist error L (omega_c - omega) (eq. 41)", ms), |s: Self| s.out.e_v[1])),
            law(bind!(Variable::output("u_model", "Instantaneous-centre offset used in the reduced model, limited to |u| <= l/2", m), |s: Self| s.out.u)),
            law(bind!(Variable::output("F_l_demand", "Left tractive force demanded by eq. (42) before any limit", n), |s: Self| s.out.f_l_demand)),
            law(bind!(Variable::output("F_r_demand", "Right tractive force demanded by eq. (42) before any limit", n), |s: Self| s.out.f_r_demand)),
            law(bind!(Variable::output("sigma_l_cmd", "Slip ratio the left command asks for", None), |s: Self| s.out.left.slip)),
            law(bind!(Variable::output("sigma_r_cmd", "Slip ratio the right command asks for", None), |s: Self| s.out.right.slip)),
            law(bind!(Variable::output("lyapunov_V", "Lyapunov function of eq. (44)", Some("J")), |s: Self| s.out.lyapunov)),
            law(bind!(Variable::output("traction_limited", "1 while a demanded force exceeds the traction limit, else 0", None), |s: Self| flag(s.out.left.traction_limited || s.out.right.traction_limited))),
            law(bind!(Variable::output("sprocket_limited", "1 while a sprocket command is clipped to omega_sprocket_max, else 0", None), |s: Self| flag(s.out.left.speed_limited || s.out.right.speed_limited))),
            law(bind!(Variable::output("twist_limited", "1 while the kinematic command (38) is clipped by the twist limits, else 0", None), |s: Self| flag(s.out.twist_limited))),
        ]
    }
}

impl TrackedVehicleController {
    /// How the reference's timing yields to the ground: parameters and what a user sees of it
    /// (appended after the variables of earlier versions, so that their value references stay).
    #[rustfmt::skip]
    fn pacing_variables() -> Vec<Variable<Self>> {
        vec![
            bind!(Variable::boolean_parameter("pace_to_ground", "Where the ground cannot carry the turn the reference asks for (more lateral acceleration than friction_margin mu_t g, mu_t the input mu_t_est or the parameter), follow the path at the speed the ground carries: the reference's timing yields, the path does not; the lag is made up where the ground allows (off: the reference's own timing always)"), |s: Self| &mut s.settings.options.pacing.on),
            bind!(Variable::parameter("friction_margin", "pace_to_ground: the fraction of mu_t g a turn may ask for as lateral acceleration", None), |s: Self| &mut s.settings.options.pacing.value.friction_margin).range(Some(1e-3), Some(1.0)),
            bind!(Variable::boolean_parameter("learn_mu_t", "With the input mu_t_est unconnected (0), learn the ground's lateral friction from the fed-back twist: the least-squares slope of the lateral specific force v_lat' + omega v on the footprint friction per unit mu_t, forgetting over about 1 s, used once a turn has informed it (for perfect state feedback; off: the parameter mu_t)"), |s: Self| &mut s.settings.options.learn_friction),
            bind!(Variable::parameter("pace_accel", "pace_to_ground: the along-path acceleration with which the speed yields and comes back", Some("m/s2")), |s: Self| &mut s.settings.options.pacing.value.accel).range(Some(1e-3), Some(100.0)),
            law(bind!(Variable::boolean_output("speed_limited", "pace_to_ground: true while the reference is followed slower than its own timing, because the ground cannot carry its turn (or could not, and the lag is not yet made up)"), |s: Self| s.out.speed_limited)),
            law(bind!(Variable::output("v_allowed", "The speed the ground carries on the reference ahead, at most the reference's own speed (pace_to_ground; else the reference's speed)", Some("m/s")), |s: Self| s.out.pace.ground_pace.min(1.0) * (s.out.reference.v / s.out.pace.pace.max(1e-12)).abs())),
            bind!(Variable::output("mu_t_used", "The ground's lateral friction the law takes: the input mu_t_est, or what learn_mu_t has learnt, or the parameter mu_t", None), |s: Self| s.mu_t_used).depends_on(&[]),
            law(bind!(Variable::output("t_ref", "The reference time followed: the time itself, or behind it by the lag that slowing for the ground left (pace_to_ground)", Some("s")), |s: Self| s.out.pace.ref_time)),
        ]
    }
}

impl TrackedVehicleController {
    /// The acceleration deficit observer (appended last, so that the value references of every
    /// earlier variable stay).
    #[rustfmt::skip]
    fn deficit_variables() -> Vec<Variable<Self>> {
        vec![
            bind!(Variable::boolean_parameter("observe_deficit", "Observe the yaw acceleration the vehicle withholds from what the law's model promised (a traction law or a mass other than the model's) and ask for that much more, less deficit_band: the promised yaw acceleration of each sample less the one the fed-back yaw rate shows over it, low-passed with tau_deficit (off: eq. 42's acceleration, whose integral gain k_i acts in N/m and meets a steady deficit only through k_p e_v, which the kinematic law turns into a lateral offset on a turn: 3.7 cm on the paper's turn with perfect feedback on mu_t 1.0 whose c and phi are 20 % above the model and K 20 % below, 0.25 cm with it). Not beyond the design step h_max, where the commands are rate-limited and the model's promise for a step is no measure of the plant"), |s: Self| &mut s.settings.options.deficit_observer.on),
            bind!(Variable::parameter("tau_deficit", "observe_deficit: the observer's time constant", Some("s")), |s: Self| &mut s.settings.options.deficit_observer.value.tau).range(Some(1e-3), Some(1e3)),
            bind!(Variable::parameter("deficit_band", "observe_deficit: the dead band, what the fed-back state's own errors make of the deficit on ground the model matches: on the paper's turn with the estimator and noisy sensors nothing is credited after the first 1.1 s; at 1 m/s up to 0.05 rad/s2 is, at no cost to the path. A traction 20 % off the model withholds 0.09-0.46 rad/s2", Some("rad/s2")), |s: Self| &mut s.settings.options.deficit_observer.value.band).range(Some(0.0), Some(10.0)),
            law(bind!(Variable::output("yaw_accel_deficit", "observe_deficit: the yaw acceleration the law makes up, what the vehicle withheld from its model beyond deficit_band (0 while off)", Some("rad/s2")), |s: Self| s.out.deficit)),
        ]
    }
}

impl Model for TrackedVehicleController {
    type Running = ControllerRun;

    fn info() -> ModelInfo {
        fmu_common::model_info(
            "TrackedVehicleController",
            "Trajectory tracking of a tracked vehicle: Kanayama kinematic law backstepped into a modified PID computed-torque controller, with slip (Zou, Angeles & Hassani 2018)",
        )
    }

    fn new() -> Self {
        let mut s = TrackedVehicleController {
            model: PlantParams::default(),
            inertia_setting: fmu_common::INERTIA_DERIVED,
            gains: Gains::default(),
            settings: Settings::default(),
            feedback: PlanarState::default(),
            mu_t_est: 0.0,
            state_age: 0.0,
            mu_t_used: PlantParams::default().terrain.mu_t,
            out: ControlOutput::default(),
            effective_gains: Gains::default(),
            h_max: 0.0,
            step_beyond_design: false,
        };
        fmu_common::HasPlantParams::sync_inertia(&mut s);
        s
    }

    fn variables() -> Vec<Variable<Self>> {
        let m = Some("m");
        let ms = Some("m/s");
        let rad = Some("rad");
        let rads = Some("rad/s");
        let mut vars = Self::io_variables();
        vars.extend([
            // Parameters: gains (section 4).
            bind!(Variable::parameter("k_x", "Kinematic gain on the forward error (eq. 38)", Some("1/s")), |s: Self| &mut s.gains.k_x).range(Some(0.0), GAIN_MAX),
            bind!(Variable::parameter("k_y", "Kinematic gain on the lateral error, 1/m^2 (eq. 38)", None), |s: Self| &mut s.gains.k_y).range(GAIN_MIN, GAIN_MAX),
            bind!(Variable::parameter("k_theta", "Kinematic gain on the heading error, 1/m (eq. 38)", None), |s: Self| &mut s.gains.k_theta).range(GAIN_MIN, GAIN_MAX),
            bind!(Variable::parameter("k_p", "Proportional gain of the computed-torque law (eq. 42)", Some("1/s")), |s: Self| &mut s.gains.k_p).range(Some(0.0), GAIN_MAX),
            bind!(Variable::parameter("k_i", "Integral gain of the computed-torque law (eq. 42), N/m", None), |s: Self| &mut s.gains.k_i).range(Some(0.0), GAIN_MAX),
            bind!(Variable::parameter("k_d", "Derivative gain of the computed-torque law (eq. 42)", Some("kg")), |s: Self| &mut s.gains.k_d).range(Some(0.0), GAIN_MAX),
            // Parameters: reference.
            bind!(Variable::enumeration_parameter("trajectory", "circle (0, default): eq. (35) with constant v_ref, omega_ref (a circle; a straight line for omega_ref = 0); waypoints (1): straight edges between the waypoints joined by smooth turns of radius turn_radius, at v_ref", TRAJECTORY), |s: Self| &mut s.settings.trajectory),
            bind!(Variable::parameter("v_ref", "Reference speed v_r (eq. 35); cruise speed on a waypoint path", ms), |s: Self| &mut s.settings.circle.v).range(Some(-50.0), Some(50.0)),
            bind!(Variable::parameter("omega_ref", "Reference yaw rate omega_r (eq. 35)", rads), |s: Self| &mut s.settings.circle.omega).range(Some(-10.0), Some(10.0)),
            bind!(Variable::parameter("x_ref0", "Reference x at t = 0 (eq. 35)", m), |s: Self| &mut s.settings.circle.x0).range(Some(-1e7), Some(1e7)),
            bind!(Variable::parameter("y_ref0", "Reference y at t = 0 (eq. 35)", m), |s: Self| &mut s.settings.circle.y0).range(Some(-1e7), Some(1e7)),
            bind!(Variable::parameter("theta_ref0", "Reference heading at t = 0 (eq. 35)", rad), |s: Self| &mut s.settings.circle.theta0).range(Some(-1e3), Some(1e3)),
            Variable::string_parameter("waypoints", "Waypoints of the path (trajectory = 1): 'x1,y1; x2,y2; ...' in m", |s: &Self| s.settings.waypoints.clone(), |s, text| {
                WaypointPath::parse(text, 1.0, 1.0, 1e-3)?;
                s.settings.waypoints = text.to_string();
                Ok(())
            }),
            bind!(Variable::parameter("path_accel", "Acceleration and deceleration of the speed profile along a waypoint path", Some("m/s2")), |s: Self| &mut s.settings.path_accel).range(Some(1e-3), Some(100.0)),
            bind!(Variable::parameter("turn_radius", "Smallest radius of curvature of the waypoint path (trajectory = waypoints): straight edges between the waypoints, joined at each by a turn whose curvature rises smoothly to 1/turn_radius and falls back; a waypoint path whose edges are too short for its turns is refused", Some("m")), |s: Self| &mut s.settings.turn_radius).range(Some(1e-3), Some(1e4)),
            // Parameters: engineering beyond the paper (each can be switched off).
            bind!(Variable::boolean_parameter("limit_traction", "Clip demanded forces to the traction at slip_max (off: the paper's law verbatim)"), |s: Self| &mut s.settings.options.slip_max.on),
            bind!(Variable::parameter("slip_max", "Largest slip ratio commanded when limit_traction is on", None), |s: Self| &mut s.settings.options.slip_max.value).range(Some(1e-6), Some(1.0)),
            bind!(Variable::boolean_parameter("limit_sprocket_speed", "Clip sprocket commands to omega_sprocket_max"), |s: Self| &mut s.settings.options.sprocket_speed_max.on),
            bind!(Variable::parameter("omega_sprocket_max", "Sprocket speed limit when limit_sprocket_speed is on", rads), |s: Self| &mut s.settings.options.sprocket_speed_max.value).range(Some(1e-6), Some(1e4)),
            bind!(Variable::boolean_parameter("anti_windup", "Freeze the integral term while an actuator limit is active"), |s: Self| &mut s.settings.options.anti_windup),
            bind!(Variable::boolean_parameter("filter_derivative", "Derivative term from the analytic v_c' and a filtered derivative of the measured twist (off: backward difference of e_v)"), |s: Self| &mut s.settings.options.derivative_filter.on),
            bind!(Variable::parameter("tau_d", "Time constant of the derivative filter", Some("s")), |s: Self| &mut s.settings.options.derivative_filter.value).range(Some(1e-6), Some(1e3)),
            bind!(Variable::boolean_parameter("limit_twist", "Clip the kinematic command (38) to v_c_max, omega_c_max and a_lat_max"), |s: Self| &mut s.settings.options.twist_limits.on),
            bind!(Variable::parameter("v_c_max", "Limit of |v_c|", ms), |s: Self| &mut s.settings.options.twist_limits.value.v_max).range(Some(0.0), Some(100.0)),
            bind!(Variable::parameter("omega_c_max", "Limit of |omega_c|", rads), |s: Self| &mut s.settings.options.twist_limits.value.omega_max).range(Some(0.0), Some(100.0)),
            bind!(Variable::boolean_parameter("predict_track_speed", "Invert the slip law (eq. 2) at the track speeds predicted for the end of the sample, not the measured ones"), |s: Self| &mut s.settings.options.predict_track_speed),
            bind!(Variable::boolean_parameter("course_speed", "Feed the reference speed forward along the course, v_c = v_r cos(alpha) cos(e3/L) + k_x e1 (off: eq. 38's v_r cos(e3/L) + k_x e1, which drives a vehicle sliding at the slip angle alpha 1/cos(alpha) too fast along its course and leaves a steady along-track lag and lateral offset on a curve)"), |s: Self| &mut s.settings.options.course_speed),
            bind!(Variable::boolean_parameter("filter_track_speed", "Invert the slip law at the fed-back twist through a complementary filter driven by the acceleration the law asks for (time constant tau_v), not at the fed-back twist itself: the slip is so stiff that the track follows the sprocket within a sample, so latency or noise in the fed-back speed would return as a speed error one sample later"), |s: Self| &mut s.settings.options.track_speed_filter.on),
            bind!(Variable::parameter("tau_v", "Time constant of the track-speed filter", Some("s")), |s: Self| &mut s.settings.options.track_speed_filter.value).range(Some(1e-6), Some(1e3)),
            bind!(Variable::boolean_parameter("friction_at_command", "Evaluate the Coulomb terms f~1, f~2 of eq. (42) at the commanded twist (v_c, omega_c) instead of the measured one"), |s: Self| &mut s.settings.options.friction_at_command),
            bind!(Variable::boolean_parameter("limit_gains", "Limit k_theta and k_y so that the course loops stay below the right-half-plane zero a = 2 mu_t g / (l |omega_ref|) of the sliding vehicle (off: the gains as set)"), |s: Self| &mut s.settings.options.gain_limit.on),
            bind!(Variable::parameter("heading_margin", "limit_gains: v_ref k_theta <= a / heading_margin", None), |s: Self| &mut s.settings.options.gain_limit.value.heading).range(Some(1.0), Some(1e3)),
            bind!(Variable::parameter("lateral_margin", "limit_gains: v_ref sqrt(k_y) <= a / lateral_margin", None), |s: Self| &mut s.settings.options.gain_limit.value.lateral).range(Some(1.0), Some(1e3)),
            bind!(Variable::parameter("yaw_margin", "limit_gains: |omega_c| capped so that a(omega_c) >= yaw_margin v_ref k_theta", None), |s: Self| &mut s.settings.options.gain_limit.value.yaw).range(Some(1.0), Some(1e3)),
            bind!(Variable::boolean_parameter("weigh_slip", "Correct the heading in the heading error (36) by slip_weight alpha + (1 - slip_weight) alpha_r, the measured slip angle weighted and the rest the steady slip angle alpha_r of the reference turn on the footprint friction of the controller's model (off: by the measured alpha alone, as eq. 36). The course theta + alpha answers a yaw-rate change through a right-half-plane zero, theta + alpha/2 through none; the default margins of limit_gains are chosen for slip_weight = 0.5 (with weigh_slip off, use heading_margin 2.5 and lateral_margin 3.5)"), |s: Self| &mut s.settings.options.slip_weight.on),
            bind!(Variable::parameter("slip_weight", "weigh_slip: weight of the measured slip angle in the heading error", None), |s: Self| &mut s.settings.options.slip_weight.value).range(Some(0.0), Some(1.0)),
            bind!(Variable::output("k_theta_eff", "Heading gain in use (k_theta after limit_gains)", None), |s: Self| s.effective_gains.k_theta).depends_on(&[]),
            bind!(Variable::output("k_y_eff", "Lateral gain in use (k_y after limit_gains)", None), |s: Self| s.effective_gains.k_y).depends_on(&[]),
            bind!(Variable::parameter("v_alpha", "Speed below which the slip angle fades out of the heading error: alpha = atan(v_lat / sqrt(v^2 + v_alpha^2))", ms), |s: Self| &mut s.settings.options.v_alpha).range(Some(1e-6), Some(100.0)),
            bind!(Variable::parameter("a_lat_max", "Limit of |v_c omega_c|, the commanded lateral acceleration", Some("m/s2")), |s: Self| &mut s.settings.options.twist_limits.value.lateral_accel_max).range(Some(0.0), Some(1e3)),
            bind!(Variable::parameter("catch_up_speed", "limit_twist: |v_c| <= |v_ref| + catch_up_speed while making up an along-track lag", ms), |s: Self| &mut s.settings.options.twist_limits.value.catch_up_speed).range(Some(0.0), Some(100.0)),
            bind!(Variable::parameter("approach_angle_max", "limit_twist: largest angle at which the law steers back to the path (the lateral error enters eq. 38 through e2_max tanh(e2/e2_max))", rad), |s: Self| &mut s.settings.options.twist_limits.value.approach_angle_max).range(Some(1e-3), Some(std::f64::consts::FRAC_PI_2)),
        ]);
        vars.extend(fmu_common::plant_parameters());
        // The law divides by mu_t (the zero of the sliding vehicle, a = 2 mu_t g / (l |omega|)).
        fmu_common::narrow(&mut vars, &fmu_common::MU_T_DIVISOR);
        // Appended after the variables of earlier versions, so that their value references stay.
        vars.extend(Self::pacing_variables());
        vars.push(
            bind!(Variable::input("mu_t_est", "Lateral friction coefficient of the ground as an estimator has learnt it (the estimator's output of the same name): the law takes it in place of the parameter mu_t, in the reference turn's slip angle, the friction feed-forward and the gain limits. 0, the start value, which an unconnected input keeps: the parameter mu_t", None), |s: Self| &mut s.mu_t_est)
                .range(Some(0.0), Some(MU_T_LARGEST)),
        );
        // Appended last, so that the value references of every earlier variable stay.
        vars.push(
            bind!(Variable::output("h_max", "The largest communication step the loop is designed for: S / max(S k_p, k_x/2), S = 1 - a_lat/(mu_t g) the share of the grip the reference's turn leaves (a_lat its peak lateral acceleration v_ref |omega_ref|, with pace_to_ground at most friction_margin mu_t g; mu_t the ground the law takes); 1/k_p = 27.8 ms with the paper's gains in any turn the ground carries with pacing. Beyond S/k_p the velocity gain is lowered to S/h, no lower than max(S k_p, k_x/2), and h_max is where it reaches that floor. A longer step is taken (the first one returns fmi2Warning once, and step_beyond_design turns true) with the sprocket commands rate-limited, but the tracking degrades", Some("s")), |s: Self| s.h_max)
                .depends_on(&[]),
        );
        vars.push(
            bind!(Variable::boolean_output("step_beyond_design", "True once a communication step longer than h_max was taken (the call that took the first returned fmi2Warning)"), |s: Self| s.step_beyond_design)
                .depends_on(&[]),
        );
        vars.push(
            bind!(Variable::input("state_age", "How long before the communication point the fed-back state stands (the estimator's output of the same name): the law first carries it over that time with the commands that acted then. 0, the start value, which an unconnected input keeps: the fed-back state is the state at the communication point (perfect state feedback, or the estimator at steps up to its h_design)", Some("s")), |s: Self| &mut s.state_age)
                .range(Some(0.0), Some(STATE_AGE_MAX)),
        );
        vars.push(
            bind!(Variable::boolean_parameter("slip_preview", "On a waypoint path, the reference slip angle the vehicle must slide at for its course to follow a turn whose rate changes (the corners), looking ahead along the path, in the heading error, and its rate alpha_r' fed forward into the yaw command: omega_c = omega_r - alpha_r' + ... (off: the steady slip of the current turn rate, and eq. 38's omega_r + ..., which make up alpha_r' through the lateral and heading errors: 1.2 cm off the path at each corner at 1 m/s, 0.05 cm with it). A circle is not changed"), |s: Self| &mut s.settings.options.slip_preview),
        );
        vars.extend(Self::deficit_variables());
        vars
    }

    fn start(&mut self, ctx: &Context) -> Result<ControllerRun, ModelError> {
        self.model.validate().map_err(ModelError::Error)?;
        let mut controller = self.build().map_err(ModelError::Error)?;
        controller.set_lateral_friction(self.lateral_friction(None));
        let t = ctx.time();
        let out = controller.evaluate(t, &self.feedback);
        finite_commands(&out)
            .map_err(|e| ModelError::Error(format!("at the fed-back state set in initialization mode, {e}")))?;
        self.out = out;
        self.effective_gains = controller.effective_gains;
        self.mu_t_used = controller.model.terrain.mu_t;
        self.h_max = controller.largest_design_step();
        Ok(ControllerRun { controller, applied: Sample { t, feedback: self.feedback, out } })
    }

    /// The controller the parameters build (`None` if they do not), for the outputs of
    /// initialization mode.
    fn preview(&self, _ctx: &Context) -> Option<ControllerRun> {
        self.build().ok().map(|controller| ControllerRun { controller, applied: Sample::default() })
    }

    /// The law at the feedback set and the ground of the input `mu_t_est` (an input, so not in
    /// the cached preview) or the parameter; the default output if the parameters build no
    /// controller.
    fn initial_outputs(&mut self, preview: Option<&ControllerRun>, ctx: &Context) {
        self.mu_t_used = self.lateral_friction(None);
        (self.out, self.h_max) = preview
            .map(|r| {
                let mut controller = r.controller.clone();
                controller.set_lateral_friction(self.mu_t_used);
                (controller.evaluate(ctx.time(), &self.feedback), controller.largest_design_step())
            })
            .unwrap_or_default();
        self.effective_gains = self.gains;
    }

    fn do_step(&mut self, run: &mut ControllerRun, ctx: &Context, step: f64) -> Result<(), ModelError> {
        // What a discarded step puts back: the memory and the ground (the gains follow the ground,
        // so setting it back restores them; no copy of the whole controller at every step).
        let (memory, ground) = (run.controller.state, run.controller.model.terrain.mu_t);
        run.controller.set_lateral_friction(self.lateral_friction(Some(&run.controller)));
        let applied = run.controller.step_with_latency(&run.applied, &self.feedback, step, self.state_age);
        let h_max = run.controller.largest_design_step();
        // On a non-finite command the run keeps its state (the step is discarded), and the
        // message says where the non-finite number came from.
        if let Err(e) = finite_commands(&applied.out) {
            let cause = non_finite_cause(&self.feedback, &applied, &run.controller, step, h_max);
            run.controller.state = memory;
            run.controller.set_lateral_friction(ground);
            return Err(ModelError::Discard(format!("{e}: {cause}")));
        }
        run.applied = applied;
        if step > h_max && !self.step_beyond_design {
            self.step_beyond_design = true;
            ctx.warn(&format!(
                "communicationStepSize {} s is beyond the steps this controller is designed for, up to \
                 h_max = {} s for this reference and ground (S / max(S k_p, k_x/2), S = 1 - a_lat/(mu_t g): \
                 the step at which the velocity gain, lowered with the step to k_p = S/h, reaches its floor). \
                 The step is taken, with the sprocket commands rate-limited to what the traction can follow, \
                 so the commands stay bounded, but expect the tracking to degrade (centimetres to metres off \
                 the path, ringing on the traction limit); use a step of at most h_max s. Said once per \
                 instance: the output step_beyond_design stays true",
                fmi2::logging::Num(step),
                fmi2::logging::Num(h_max)
            ));
        }
        Ok(())
    }

    /// The evaluation acting over the coming step.
    fn update_outputs(&mut self, run: &ControllerRun, _ctx: &Context) {
        self.out = run.applied.out;
        self.effective_gains = run.controller.effective_gains;
        self.mu_t_used = run.controller.model.terrain.mu_t;
        self.h_max = run.controller.largest_design_step();
    }

    /// A restored state (`fmi2SetFMUstate`, `fmi2DeSerializeFMUstate`): every number of the
    /// parameters and the fed-back state finite, the vehicle model passing its checks, and, once
    /// initialised, a controller that is exactly the one these parameters build (reference path,
    /// limited gains, options: no crafted path length or inverted limit) with finite memory and
    /// a finite last evaluation.
    fn validate_state(&self, running: Option<&ControllerRun>) -> Result<(), String> {
        fmi2::finite::all_finite("model", &self.model)?;
        fmi2::finite::all_finite("inertia_setting", &self.inertia_setting)?;
        fmi2::finite::all_finite("gains", &self.gains)?;
        fmi2::finite::all_finite("settings", &self.settings)?;
        fmi2::finite::all_finite("feedback", &self.feedback)?;
        self.model.validate()?;
        let Some(ControllerRun { controller, applied }) = running else { return Ok(()) };
        fmi2::finite::all_finite("controller.state", &controller.state)?;
        fmi2::finite::all_finite("applied", applied)?;
        fmi2::finite::all_finite("out", &self.out)?;
        fmi2::finite::all_finite("effective_gains", &self.effective_gains)?;
        fmi2::finite::all_finite("h_max", &self.h_max)?;
        let mut expected = self.build()?;
        expected.state = controller.state;
        // the ground the last step took (the input mu_t_est, or the parameter): in range, like it
        let mu_t = controller.model.terrain.mu_t;
        if !(MU_T_SMALLEST..=MU_T_LARGEST).contains(&mu_t) {
            return Err(format!("the controller's mu_t {mu_t} lies outside [{MU_T_SMALLEST}, {MU_T_LARGEST}]"));
        }
        expected.set_lateral_friction(mu_t);
        if expected != *controller {
            return Err("the controller (reference, gains, options) differs from the one its parameters build".into());
        }
        Ok(())
    }
}

fmi2::export_fmi2!(TrackedVehicleController);
fmi3::export_fmi3!(TrackedVehicleController);

#[cfg(test)]
mod tests {
    use super::*;
    use fmi2::harness::Harness;
    use fmi2::model_description::rules;

    #[test]
    fn a_non_finite_command_fails_the_call() {
        let mut s = Harness::new(<TrackedVehicleController as Model>::new());
        s.exit_initialization(0.0).unwrap();
        s.do_step(0.0, 1e-3).unwrap();
        s.feedback.twist.v = -1e308;
        match s.do_step(1e-3, 1e-3) {
            Err(fmi2::ModelError::Discard(e)) => assert!(e.contains("not finite"), "{e}"),
            other => panic!("expected a discarded step, got {other:?}"),
        }
        let mut s = Harness::new(<TrackedVehicleController as Model>::new());
        s.feedback.twist.v = -1e308;
        let e = s.exit_initialization(0.0).unwrap_err();
        assert!(e.contains("not finite") && e.contains("initialization mode"), "{e}");
    }

    #[test]
    fn trajectory_is_an_enumeration_and_the_gains_are_bounded() {
        let md = fmi2::description::model_description::<TrackedVehicleController>();
        let find = |name: &str| md.variables.iter().find(|v| v.name == name).unwrap();
        assert!(matches!(
            &find("trajectory").attributes,
            fmi2::model_description::TypeAttributes::Enumeration { declared_type } if *declared_type == TRAJECTORY
        ));
        for gain in ["k_x", "k_y", "k_theta", "k_p", "k_i", "k_d"] {
            assert!(matches!(
                find(gain).attributes,
                fmi2::model_description::TypeAttributes::Real { max: Some(hi), .. } if hi <= 1e4
            ));
        }
        let xml = fmi2::model_description::to_xml(&md);
        assert!(xml.contains(r#"<Enumeration declaredType="Trajectory" start="0"/>"#));
        assert!(xml.contains(r#"<Item name="waypoints" value="1""#));
    }

    #[test]
    fn description_reads_back_and_writes_the_same_bytes() {
        let md = fmi2::description::model_description::<TrackedVehicleController>();
        assert_eq!(fmi2::model_description::check_round_trip(&md), Ok(()));
    }

    #[test]
    fn description_is_valid_and_has_the_interface_names() {
        let md = fmi2::description::model_description::<TrackedVehicleController>();
        assert_eq!(rules::check(&md), Vec::<String>::new());
        let names: Vec<&str> = md.variables.iter().map(|v| v.name.as_str()).collect();
        for name in [
            "x",
            "y",
            "theta",
            "v",
            "v_lat",
            "omega",
            "omega_l_cmd",
            "omega_r_cmd",
            "F_l_cmd",
            "F_r_cmd",
            "x_ref",
            "y_ref",
            "theta_ref",
            "e1",
            "e2",
            "e3",
            "v_c",
            "omega_c",
            "k_x",
            "k_y",
            "k_theta",
            "k_p",
            "k_i",
            "k_d",
            "v_ref",
            "omega_ref",
            "x_ref0",
            "y_ref0",
            "theta_ref0",
            "m",
            "I",
            "r",
            "l",
            "h",
            "b",
            "K",
            "c",
            "phi",
            "mu_l",
            "mu_t",
            "g",
        ] {
            assert!(names.contains(&name), "{name} missing");
        }
    }
}
