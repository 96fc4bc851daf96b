//! `TrackedVehiclePlant.fmu`: the vehicle of the paper as an FMI 2.0
//! Co-Simulation unit.
//!
//! This crate is glue only: the physics is in the `vehicle` crate, the C ABI
//! in `fmi2`. What is here: the variables (their names are the interface the
//! controller and the estimator connect to), how each maps onto the physics'
//! parameter and state structs, and the step.

use fmi2::logging::Num;
use fmi2::model_description::{EnumerationItem, SimpleType, Variability};
use fmi2::{Context, ContinuousState, Model, ModelError, ModelInfo, Variable};
use fmu_common::bind;
use serde::{Deserialize, Serialize};
use vehicle::{state_rate, Drive, Plant, PlantOutputs, PlantParams, Pose, SensorParams, StepStats, Tolerances, Twist};

/// How the plant is actuated (parameter `actuation`, an Enumeration of type [`ACTUATION`]).
pub const ACTUATION_SPROCKET_SPEEDS: i32 = 0;
pub const ACTUATION_TRACTIVE_FORCES: i32 = 1;

/// The declared type of `actuation`: its items keep the values 0 and 1 the Integer had.
pub const ACTUATION: SimpleType = SimpleType::new("Actuation", "How the plant is driven", ACTUATION_ITEMS);
const ACTUATION_ITEMS: &[EnumerationItem] = &[
    EnumerationItem::new(
        "sprocket_speed",
        ACTUATION_SPROCKET_SPEEDS,
        "sprocket angular velocities omega_l_cmd, omega_r_cmd (the tracks slip under the traction law)",
    ),
    EnumerationItem::new("force", ACTUATION_TRACTIVE_FORCES, "tractive forces F_l_cmd, F_r_cmd"),
];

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

/// The parameters that may change during a run (variability `tunable`): the terrain's `mu_t`,
/// `mu_l`, `c`, `phi` and `K`, the ground under the tracks. Set between steps, they act from the
/// next `fmi2DoStep` on ([`vehicle::Plant::set_terrain`]); the FMU state carries the values in
/// force. The controller and the estimator keep their own terrain models, fixed.
pub const TUNABLE_TERRAIN: [&str; 5] =
    [fmu_common::MU_T.name, fmu_common::MU_L.name, fmu_common::C.name, fmu_common::PHI.name, fmu_common::K.name];

/// The plant's log category: the work of the internal integrator at each communication step.
pub const LOG_INTEGRATOR: &str = "logIntegrator";

/// One plant instance: parameters, inputs and outputs. The running plant (`vehicle::Plant`) is
/// the engine the FMI layer holds ([`Model::Running`]).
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
    pub cmd: Commands,
    /// The outputs: of the running plant, or in initialization mode of the plant the initial-state
    /// parameters start.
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

    /// The plant at the initial-state parameters, its clock starting at `start_time`, s.
    fn initial_plant(&self, start_time: f64) -> Plant {
        let i = &self.initial;
        let mut plant = Plant::new(
            self.params,
            self.tolerances,
            Pose { x: i.x0, y: i.y0, theta: i.theta0 },
            Twist { v: i.v0, v_lat: 0.0, omega: i.omega0 },
        );
        plant.lateral_slip = self.lateral_slip;
        plant.sensors = self.sensors;
        plant.set_start_time(start_time);
        plant
    }
}

/// A count (of the integrator's work, [`StepStats`], or of GPS fixes) as an Integer, saturating at `i32::MAX`.
fn saturating(count: u64) -> i32 {
    i32::try_from(count).unwrap_or(i32::MAX)
}

/// Range of the initial position, m (UTM coordinates fit).
const POS_MIN: Option<f64> = Some(-1e7);
const POS_MAX: Option<f64> = Some(1e7);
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

/// Parameter `seed`: the seed of the sensor noise.
fn seed() -> Variable<TrackedVehiclePlant> {
    Variable::integer_parameter(
        "seed",
        "Seed of the sensor noise (same seed, same noise, whatever the communication step)",
        |s: &TrackedVehiclePlant| s.sensors.seed.min(i32::MAX as u64) as i32,
        |s, v| s.sensors.seed = v.max(0) as u64,
    )
    .range(Some(0.0), Some(f64::from(i32::MAX)))
}

/// Output `gps_fix_count`: the plant's side of the GPS protocol with the estimator (appended after
/// every other variable, so that the value references declared before it keep their values).
fn gps_fix_count() -> Variable<TrackedVehiclePlant> {
    bind!(
        Variable::integer_output(
            "gps_fix_count",
            "Number of GPS fixes taken since initialization, the one in gps_x, gps_y the last: 1 from \
         initialization (the fix taken at the start time), then with gps_period > 0 the index k + 1 of the \
         sample held (sample k is taken at startTime + k gps_period; a communication point short of an \
         instant by at most 1e-6 gps_period has reached it), with gps_period = 0 one more at the end of \
         every step of positive length (a fresh fix at every communication point). It changes exactly when \
         gps_x, gps_y become a new fix (connect it to the estimator's gps_fix_count); saturates at 2147483647",
        ),
        |s: TrackedVehiclePlant| saturating(s.out.gps_fixes)
    )
    .depends_on(NO_DEPS)
}

/// The continuous states of Model Exchange, in the order of the state vector: the pose and twist
/// outputs, each with its derivative variable (the `der_*` locals) and its nominal
/// value (the magnitude of the paper's turn: positions of 10 m, speeds of 1 m/s, a lateral
/// velocity of 0.1 m/s, angles and yaw rates of 1).
pub const CONTINUOUS_STATES: [ContinuousState; 6] = [
    ContinuousState { state: "x", derivative: "der_x", nominal: 10.0 },
    ContinuousState { state: "y", derivative: "der_y", nominal: 10.0 },
    ContinuousState { state: "theta", derivative: "der_theta", nominal: 1.0 },
    ContinuousState { state: "v", derivative: "der_v", nominal: 1.0 },
    ContinuousState { state: "v_lat", derivative: "der_v_lat", nominal: 0.1 },
    ContinuousState { state: "omega", derivative: "der_omega", nominal: 1.0 },
];

/// The time derivative of the pose and twist in `s.out`, under the forces there (those of the
/// drive acting): `[x', y', theta', v', v_lat', omega']`.
fn rates(s: &TrackedVehiclePlant) -> [f64; 6] {
    let (p, t) = state_rate(&s.params, s.lateral_slip, &s.out.planar, &s.out.forces);
    [p.x, p.y, p.theta, t.v, t.v_lat, t.omega]
}

/// The state derivatives (Real locals, appended after every other variable so that the value
/// references declared before keep their values): under Model Exchange the derivatives of the
/// continuous states ([`CONTINUOUS_STATES`]); under Co-Simulation readable too, the rates at the
/// communication point under the inputs set. In initialization mode they depend on the commands
/// and the parameters (`InitialUnknowns`).
#[rustfmt::skip]
fn state_derivatives() -> Vec<Variable<TrackedVehiclePlant>> {
    let variables = vec![
        Variable::local("der_x", "Time derivative of x (Model Exchange: of the continuous state x): v cos theta - v_lat sin theta", Some("m/s"), |s| rates(s)[0]),
        Variable::local("der_y", "Time derivative of y (Model Exchange: of the continuous state y): v sin theta + v_lat cos theta", Some("m/s"), |s| rates(s)[1]),
        Variable::local("der_theta", "Time derivative of theta (Model Exchange: of the continuous state theta): omega", Some("rad/s"), |s| rates(s)[2]),
        Variable::local("der_v", "Time derivative of v (Model Exchange: of the continuous state v), eq. 20 under the inputs set", Some("m/s2"), |s| rates(s)[3]),
        Variable::local("der_v_lat", "Time derivative of v_lat (Model Exchange: of the continuous state v_lat), eq. 20 under the inputs set; 0 with lateral_slip = false", Some("m/s2"), |s| rates(s)[4]),
        Variable::local("der_omega", "Time derivative of omega (Model Exchange: of the continuous state omega), eq. 20 under the inputs set", Some("rad/s2"), |s| rates(s)[5]),
    ];
    variables.into_iter().map(|v| v.initially_depends_on(COMMANDS)).collect()
}

/// The four command inputs.
const COMMANDS: &[&str] = &["omega_l_cmd", "omega_r_cmd", "F_l_cmd", "F_r_cmd"];

/// The integrator's tolerances and the diagnostics of its work (a declaration table, one line each).
#[rustfmt::skip]
fn numerics_and_diagnostics() -> Vec<Variable<TrackedVehiclePlant>> {
    vec![
        // Parameters: regularisation and numerics.
        bind!(Variable::parameter("rtol", "Relative tolerance of the internal SDIRK4 integrator", None), |s: TrackedVehiclePlant| &mut s.tolerances.rtol).range(Some(1e-14), Some(1e-2)),
        bind!(Variable::parameter("atol", "Absolute tolerance of the internal SDIRK4 integrator (units of each state)", None), |s: TrackedVehiclePlant| &mut s.tolerances.atol).range(Some(1e-16), Some(1.0)),
        // Locals: work of the internal integrator since initialisation (diagnostics, read-only).
        bind!(Variable::integer_local("diag_steps", "Diagnostic: accepted internal SDIRK4 steps since initialisation"), |s: TrackedVehiclePlant| saturating(s.work.steps)),
        bind!(Variable::integer_local("diag_rejections", "Diagnostic: internal steps rejected by the error test since initialisation"), |s: TrackedVehiclePlant| saturating(s.work.rejections)),
        bind!(Variable::integer_local("diag_newton_failures", "Diagnostic: internal steps abandoned because Newton did not converge, since initialisation"), |s: TrackedVehiclePlant| saturating(s.work.newton_failures)),
        bind!(Variable::integer_local("diag_newton_iterations", "Diagnostic: Newton iterations (all stages of all attempted internal steps) since initialisation"), |s: TrackedVehiclePlant| saturating(s.work.newton_iterations)),
        bind!(Variable::integer_local("diag_jacobian_evals", "Diagnostic: Jacobian evaluations of the twist dynamics since initialisation"), |s: TrackedVehiclePlant| saturating(s.work.jacobian_evals)),
        bind!(Variable::integer_local("diag_factorisations", "Diagnostic: factorisations of the Newton iteration matrix I - h gamma J since initialisation"), |s: TrackedVehiclePlant| saturating(s.work.factorisations)),
        bind!(Variable::integer_local("diag_rhs_evals", "Diagnostic: evaluations of the twist dynamics since initialisation"), |s: TrackedVehiclePlant| saturating(s.work.rhs_evals)),
    ]
}

impl fmu_common::HasSensors for TrackedVehiclePlant {
    fn sensors(&self) -> &SensorParams {
        &self.sensors
    }
    fn sensors_mut(&mut self) -> &mut SensorParams {
        &mut self.sensors
    }
}

impl Model for TrackedVehiclePlant {
    /// The plant being integrated, from `fmi2ExitInitializationMode` on.
    type Running = Plant;

    fn info() -> ModelInfo {
        fmu_common::model_info(
            "TrackedVehiclePlant",
            "Tracked vehicle skid-steering on hard ground with slip (Zou, Angeles & Hassani 2018): body-frame Newton-Euler, Janosi-Hanamoto traction, Coulomb resistance and lateral friction",
        )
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
            cmd: Commands::default(),
            out: PlantOutputs::default(),
            work: StepStats::default(),
        };
        fmu_common::HasPlantParams::sync_inertia(&mut s);
        s
    }

    fn variables() -> Vec<Variable<Self>> {
        let m = Some("m");
        let rad = Some("rad");
        let ms = Some("m/s");
        let rads = Some("rad/s");
        let n = Some("N");
        let ms2 = Some("m/s2");
        // `reads_states`: the continuous states each output is a function of (with its inputs)
        // under Model Exchange, whatever the parameters: the track speeds `v -+ (b/2) omega` behind
        // the slips, tractive forces, resistances (their regularised sign) and encoders; the
        // footprint's slip velocities `v_lat -+ omega l/2` behind F_y and M_z; the accelerometers'
        // specific force of the twist held, `-omega v_lat - omega^2 r_x`, `omega v - omega^2 r_y`;
        // the GPS antenna through its lever arm, `[x, y] + R(theta) p`.
        let mut variables = vec![
            // Inputs.
            bind!(Variable::input("omega_l_cmd", "Left sprocket angular velocity command (actuation = 0); the start value 15.12 rad/s with omega_r_cmd = 16.88 rad/s is the paper's steady turn (8 m/s, -0.8 rad/s)", rads), |s: Self| &mut s.cmd.omega_l),
            bind!(Variable::input("omega_r_cmd", "Right sprocket angular velocity command (actuation = 0); start value: see omega_l_cmd", rads), |s: Self| &mut s.cmd.omega_r),
            bind!(Variable::input("F_l_cmd", "Left tractive force command (actuation = 1)", n), |s: Self| &mut s.cmd.f_l),
            bind!(Variable::input("F_r_cmd", "Right tractive force command (actuation = 1)", n), |s: Self| &mut s.cmd.f_r),
            // Outputs: pose and twist of C.
            bind!(Variable::output("x", "Inertial x of the centre of mass C", m), |s: Self| s.out.planar.pose.x).depends_on(&[]).reads_states(&["x"]),
            bind!(Variable::output("y", "Inertial y of the centre of mass C", m), |s: Self| s.out.planar.pose.y).depends_on(&[]).reads_states(&["y"]),
            bind!(Variable::output("theta", "Heading: angle from the inertial x axis to the body x axis (positive when the left track runs faster)", rad), |s: Self| s.out.planar.pose.theta).depends_on(&[]).reads_states(&["theta"]),
            bind!(Variable::output("v", "Body-frame forward velocity of C", ms), |s: Self| s.out.planar.twist.v).depends_on(&[]).reads_states(&["v"]),
            bind!(Variable::output("v_lat", "Body-frame lateral velocity of C (positive towards body +y)", ms), |s: Self| s.out.planar.twist.v_lat).depends_on(&[]).reads_states(&["v_lat"]),
            bind!(Variable::output("omega", "Yaw rate theta_dot", rads), |s: Self| s.out.planar.twist.omega).depends_on(&[]).reads_states(&["omega"]),
            bind!(Variable::output("alpha", "Slip angle atan(v_lat / v) (eq. 1a)", rad), |s: Self| s.out.alpha).depends_on(&[]).reads_states(&["v", "v_lat"]),
            bind!(Variable::output("beta", "Direction of travel theta + alpha (eq. 36)", rad), |s: Self| s.out.beta).depends_on(&[]).reads_states(&["theta", "v", "v_lat"]),
            bind!(Variable::output("u_icr", "Offset of the instantaneous centre ahead of C, -v_lat/omega (eq. 13), regularised at omega = 0", m), |s: Self| s.out.u_icr).depends_on(&[]).reads_states(&["v_lat", "omega"]),
            // Outputs: track-terrain interaction.
            bind!(Variable::output("sigma_l", "Left track slip ratio (eq. 2a; in [-1, 1], negative when braking)", None), |s: Self| s.out.forces.sigma_l).depends_on(&["omega_l_cmd", "F_l_cmd"]).reads_states(&["v", "omega"]),
            bind!(Variable::output("sigma_r", "Right track slip ratio (eq. 2b; in [-1, 1], negative when braking)", None), |s: Self| s.out.forces.sigma_r).depends_on(&["omega_r_cmd", "F_r_cmd"]).reads_states(&["v", "omega"]),
            bind!(Variable::output("F_l", "Tractive force developed by the left track (eq. 23)", n), |s: Self| s.out.forces.f_l).depends_on(&["omega_l_cmd", "F_l_cmd"]).reads_states(&["v", "omega"]),
            bind!(Variable::output("F_r", "Tractive force developed by the right track (eq. 23)", n), |s: Self| s.out.forces.f_r).depends_on(&["omega_r_cmd", "F_r_cmd"]).reads_states(&["v", "omega"]),
            bind!(Variable::output("R_l", "Longitudinal motion resistance of the left track (eq. 24), opposing its motion", n), |s: Self| s.out.forces.r_l).depends_on(&[]).reads_states(&["v", "omega"]),
            bind!(Variable::output("R_r", "Longitudinal motion resistance of the right track (eq. 24), opposing its motion", n), |s: Self| s.out.forces.r_r).depends_on(&[]).reads_states(&["v", "omega"]),
            bind!(Variable::output("F_y", "Lateral friction force on the vehicle (eq. 25)", n), |s: Self| s.out.forces.f_y).depends_on(&[]).reads_states(&["v_lat", "omega"]),
            bind!(Variable::output("M_z", "Lateral friction moment on the vehicle about C (eq. 27, sign corrected: opposes rotation)", Some("N.m")), |s: Self| s.out.forces.m_z).depends_on(&[]).reads_states(&["v_lat", "omega"]),
            bind!(Variable::output("V_l", "Forward speed of the left track, v + (b/2) omega", ms), |s: Self| s.out.v_l).depends_on(&[]).reads_states(&["v", "omega"]),
            bind!(Variable::output("V_r", "Forward speed of the right track, v - (b/2) omega", ms), |s: Self| s.out.v_r).depends_on(&[]).reads_states(&["v", "omega"]),
            // Outputs: sensors (exact unless the noise parameters are set).
            bind!(Variable::output("acc1_x", "Reading of accelerometer 1, body-frame x axis: specific force on level ground, mean over the last communication step (acc_point_sample = true: value at the communication point); before the first step, that of the initial twist held steady", ms2), |s: Self| s.out.acc[0][0]).depends_on(NO_DEPS).reads_states(&["v_lat", "omega"]),
            bind!(Variable::output("acc1_y", "Reading of accelerometer 1, body-frame y axis: specific force on level ground, mean over the last communication step (acc_point_sample = true: value at the communication point); before the first step, that of the initial twist held steady", ms2), |s: Self| s.out.acc[0][1]).depends_on(NO_DEPS).reads_states(&["v", "omega"]),
            bind!(Variable::output("acc2_x", "Reading of accelerometer 2, body-frame x axis: specific force on level ground, mean over the last communication step (acc_point_sample = true: value at the communication point); before the first step, that of the initial twist held steady", ms2), |s: Self| s.out.acc[1][0]).depends_on(NO_DEPS).reads_states(&["v_lat", "omega"]),
            bind!(Variable::output("acc2_y", "Reading of accelerometer 2, body-frame y axis: specific force on level ground, mean over the last communication step (acc_point_sample = true: value at the communication point); before the first step, that of the initial twist held steady", ms2), |s: Self| s.out.acc[1][1]).depends_on(NO_DEPS).reads_states(&["v", "omega"]),
            bind!(Variable::output("acc3_x", "Reading of accelerometer 3, body-frame x axis: specific force on level ground, mean over the last communication step (acc_point_sample = true: value at the communication point); before the first step, that of the initial twist held steady", ms2), |s: Self| s.out.acc[2][0]).depends_on(NO_DEPS).reads_states(&["v_lat", "omega"]),
            bind!(Variable::output("acc3_y", "Reading of accelerometer 3, body-frame y axis: specific force on level ground, mean over the last communication step (acc_point_sample = true: value at the communication point); before the first step, that of the initial twist held steady", ms2), |s: Self| s.out.acc[2][1]).depends_on(NO_DEPS).reads_states(&["v", "omega"]),
            bind!(Variable::output("gps_x", "GPS antenna inertial x: x + (R(theta) [gps_px, gps_py])_x, held over gps_period, with noise", m), |s: Self| s.out.gps[0]).depends_on(NO_DEPS).reads_states(&["x", "theta"]),
            bind!(Variable::output("gps_y", "GPS antenna inertial y: y + (R(theta) [gps_px, gps_py])_y, held over gps_period, with noise", m), |s: Self| s.out.gps[1]).depends_on(NO_DEPS).reads_states(&["y", "theta"]),
            bind!(Variable::output("enc_l", "Left track encoder: sprocket angular velocity over the last communication step (actuation = 1: the speed that produces the developed slip); before the first step, the initial track speed / r (no slip)", rads), |s: Self| s.out.enc[0]).depends_on(NO_DEPS).reads_states(&["v", "omega"]),
            bind!(Variable::output("enc_r", "Right track encoder: sprocket angular velocity over the last communication step (actuation = 1: the speed that produces the developed slip); before the first step, the initial track speed / r (no slip)", rads), |s: Self| s.out.enc[1]).depends_on(NO_DEPS).reads_states(&["v", "omega"]),
            // Parameters: actuation.
            bind!(Variable::enumeration_parameter("actuation", "sprocket_speed (0, default): sprocket speeds drive the tracks through slip (Fig. 4); force (1): commanded tractive forces act directly (the paper's ideal loop)", ACTUATION), |s: Self| &mut s.actuation),
            bind!(Variable::boolean_parameter("lateral_slip", "true: the vehicle slides sideways under the footprint friction (eq. 20b, default); false: the nonholonomic constraint (13) with u = 0 holds exactly, v_lat = 0 (the reduced model 33 the paper's controller was designed on)"), |s: Self| &mut s.lateral_slip),
            // Parameters: initial state.
            bind!(Variable::parameter("x0", "Initial x of C", m), |s: Self| &mut s.initial.x0).range(POS_MIN, POS_MAX),
            bind!(Variable::parameter("y0", "Initial y of C", m), |s: Self| &mut s.initial.y0).range(POS_MIN, POS_MAX),
            bind!(fmu_common::THETA0.bind(), |s: Self| &mut s.initial.theta0),
            bind!(fmu_common::V0.bind(), |s: Self| &mut s.initial.v0),
            bind!(fmu_common::OMEGA0.bind(), |s: Self| &mut s.initial.omega0),
            // Parameters: sensors (the group shared with the estimator, and the noise seed).
        ];
        variables.extend(fmu_common::sensor_figures());
        variables.push(fmu_common::acc_point_sample());
        variables.push(seed());
        variables.extend(fmu_common::sensor_geometry());
        variables.extend(numerics_and_diagnostics());
        variables.extend(fmu_common::plant_parameters());
        variables.push(gps_fix_count());
        variables.extend(state_derivatives());
        for v in variables.iter_mut().filter(|v| TUNABLE_TERRAIN.contains(&v.name)) {
            v.variability = Variability::Tunable;
        }
        variables
    }

    fn log_categories() -> &'static [(&'static str, &'static str)] {
        &[(LOG_INTEGRATOR, "The internal SDIRK4 integrator's work over each communication step (debug)")]
    }

    fn start(&mut self, ctx: &Context) -> Result<Plant, ModelError> {
        self.params.validate().map_err(ModelError::Error)?;
        self.tolerances.validate().map_err(ModelError::Error)?;
        self.sensors.validate_geometry().map_err(ModelError::Error)?;
        let start_time = ctx.time();
        if !start_time.is_finite() {
            return Err(ModelError::Error(format!("start time {start_time} must be finite")));
        }
        self.work = StepStats::default();
        Ok(self.initial_plant(start_time))
    }

    /// The plant at the initial-state parameters: before the first step its state follows them.
    fn preview(&self, ctx: &Context) -> Option<Plant> {
        Some(self.initial_plant(ctx.time()))
    }

    fn initial_outputs(&mut self, preview: Option<&Plant>, _ctx: &Context) {
        if let Some(plant) = preview {
            self.out = plant.outputs(&self.drive());
        }
    }

    /// A terrain parameter set between steps: checked as at initialization (the parameters as a
    /// whole), then the running plant drives on the new ground from the next step on.
    fn retune(&mut self, plant: &mut Plant, _ctx: &Context) -> Result<(), ModelError> {
        self.params.validate().map_err(ModelError::Error)?;
        plant.set_terrain(self.params.terrain).map_err(ModelError::Error)
    }

    fn do_step(&mut self, plant: &mut Plant, ctx: &Context, step: f64) -> Result<(), ModelError> {
        let largest = self.largest_step();
        if step > largest {
            let (n, h_max) = (self.tolerances.max_steps_per_call, self.tolerances.h_max);
            return Err(ModelError::Error(format!(
                "communicationStepSize {} exceeds the largest communication step this plant accepts, {} s \
                 (its integrator takes at most {n} internal steps of at most {} s per call)",
                Num(step),
                Num(largest),
                Num(h_max)
            )));
        }
        let stats = plant.advance(&self.drive(), step).map_err(|e| e.to_string())?;
        self.work.add(&stats);
        if ctx.logs(LOG_INTEGRATOR) {
            ctx.log(LOG_INTEGRATOR, &step_report(ctx.time(), step, &stats));
        }
        Ok(())
    }

    /// A restored state (`fmi2SetFMUstate`, `fmi2DeSerializeFMUstate`): every number finite, the
    /// parameters passing the checks of `fmi2ExitInitializationMode`, and a running plant that
    /// carries exactly these parameters, with positive step proposals.
    fn validate_state(&self, running: Option<&Plant>) -> Result<(), String> {
        fmi2::finite::all_finite("plant", self)?;
        self.params.validate()?;
        self.tolerances.validate()?;
        self.sensors.validate()?;
        let Some(plant) = running else { return Ok(()) };
        fmi2::finite::all_finite("plant.plant", plant)?;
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
        if !(st.time >= st.start_time) {
            return Err(format!("the plant's time {} is before its start time {}", st.time, st.start_time));
        }
        let held = st.gps_hold.index.saturating_add(1);
        if st.gps_fixes == 0 || (plant.sensors.gps_period > 0.0 && st.gps_fixes != held) {
            return Err(format!(
                "the plant's count of GPS fixes {} does not follow its GPS sample {}",
                st.gps_fixes, st.gps_hold.index
            ));
        }
        Ok(())
    }

    fn update_outputs(&mut self, plant: &Plant, _ctx: &Context) {
        // The plant's sensor readings depend on its state only (see NO_DEPS); the drive enters the
        // forces and slips.
        self.out = plant.outputs(&self.drive());
    }

    fn continuous_states() -> &'static [ContinuousState] {
        &CONTINUOUS_STATES
    }

    fn get_continuous_states(&self, plant: &Plant, x: &mut [f64]) {
        let (p, t) = (&plant.state.pose, &plant.state.twist);
        x.copy_from_slice(&[p.x, p.y, p.theta, t.v, t.v_lat, t.omega]);
    }

    /// The importer's solver sets the pose and twist; the integrator's memory is not used under
    /// Model Exchange.
    fn set_continuous_states(&mut self, plant: &mut Plant, x: &[f64]) -> Result<(), String> {
        plant.state.pose = Pose { x: x[0], y: x[1], theta: x[2] };
        plant.state.twist = Twist { v: x[3], v_lat: x[4], omega: x[5] };
        Ok(())
    }

    fn set_time(&mut self, plant: &mut Plant, time: f64) {
        plant.state.time = time;
    }

    /// From the outputs, which the layer has just brought up to date ([`Model::derivatives`]).
    fn derivatives(&self, _plant: &Plant, dx: &mut [f64]) {
        dx.copy_from_slice(&rates(self));
    }

    /// Under Model Exchange the sensors read the state now, exact: the accelerometers the specific
    /// force of the twist held steady (they depend on no input, as declared: the instantaneous
    /// specific force follows from `der_v`, `der_v_lat`, `der_omega`), the GPS the antenna now (no
    /// sample-and-hold), the encoders the track speeds over r (no slip); no noise. See
    /// `doc/model.html`, "Model Exchange".
    fn update_exchange_outputs(&mut self, plant: &Plant, _ctx: &Context) {
        self.out = exchange_view(plant).outputs(&self.drive());
    }
}

/// The plant as its sensors read it under Model Exchange: no noise, no GPS hold, no last
/// communication step (the readings of the state alone, [`Plant::sensor_readings`]).
fn exchange_view(plant: &Plant) -> Plant {
    let mut view = plant.clone();
    view.sensors.acc_noise_std = 0.0;
    view.sensors.gps_noise_std = 0.0;
    view.sensors.enc_noise_std = 0.0;
    view.sensors.gps_period = 0.0;
    view.state.last_step = None;
    view.state.gps_fixes = 1;
    view
}

/// The message of [`LOG_INTEGRATOR`] for the step from `t` by `h` s that took `stats`.
fn step_report(t: f64, h: f64, stats: &StepStats) -> String {
    format!(
        "step from t = {} by {} s: {} internal steps, {} rejected, {} Newton failures, {} Newton iterations, \
         {} Jacobians, {} factorisations, {} evaluations of the dynamics",
        Num(t),
        Num(h),
        stats.steps,
        stats.rejections,
        stats.newton_failures,
        stats.newton_iterations,
        stats.jacobian_evals,
        stats.factorisations,
        stats.rhs_evals
    )
}

fmi2::export_fmi2!(TrackedVehiclePlant);
fmi2::export_fmi2!(ModelExchange: TrackedVehiclePlant);
fmi3::export_fmi3!(TrackedVehiclePlant);

#[cfg(test)]
mod tests;
