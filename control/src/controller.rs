//! The tracking controller of the paper's Fig. 4 as a sampled-data system:
//! at each sample it evaluates the law on the fed-back state ([`Controller::evaluate`]),
//! between samples it advances its integral and derivative filter
//! ([`Controller::advance`]).
//!
//! Everything beyond the paper's law is an [`Options`] switch, so that
//! [`Options::paper`] runs eq. (42) verbatim and [`Options::engineered`]
//! adds what a real plant with slip and traction limits needs (docs/model.md §8).

use crate::actuation::{sprocket_command, ActuatorLimits, TrackCommand};
use crate::deficit::{DeficitObserver, DeficitSettings, DEFICIT_MAX};
use crate::friction::{friction_per_unit_mu, lateral_specific_force, FrictionObserver, OMEGA_MIN};
use crate::law::*;
use crate::pacing::{ground_pace, next_pace, paced_sample, target_pace, Pace, Pacing, LOOK_AHEAD_SAMPLES, NO_LIMIT};
use crate::reference::{Circle, RefSample, WaypointPath};
use nalgebra::Vector2;
use serde::{Deserialize, Serialize};
use vehicle::terramechanics::{sprocket_speed_for_slip, traction_force};
use vehicle::{rotate, PlanarState, PlantParams, Pose, Twist};

/// How far [`Controller::reference_slip`] looks ahead, in the slip's longest lag `c |omega|`
/// at the reference's peak yaw rate: what lies further ahead weighs less than `exp(-6)`.
const SLIP_PREVIEW_LAGS: f64 = 6.0;

/// Intervals of [`slip_angle_lead`]'s look-ahead.
const SLIP_PREVIEW_NODES: usize = 16;

/// Smallest `1 - slip_max` the rate bound divides by.
const FULL_SLIP_MARGIN: f64 = 1e-3;

/// The reference motion.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum Reference {
    /// Eq. (35) with constant twist: a circle, or a straight line when omega = 0.
    Circle(Circle),
    /// Straight edges between waypoints joined by smooth turns, at a cruise speed.
    Waypoints(WaypointPath),
}

impl Reference {
    pub fn sample(&self, t: f64) -> RefSample {
        match self {
            Reference::Circle(c) => c.sample(t),
            Reference::Waypoints(w) => w.sample(t),
        }
    }

    /// The reference twist `(v, omega)` at time `t`, as [`Reference::sample`] gives it.
    pub fn twist(&self, t: f64) -> (f64, f64) {
        match self {
            Reference::Circle(c) => c.twist(t),
            Reference::Waypoints(w) => w.twist(t),
        }
    }

    /// The largest reference speed and yaw rate, m/s and rad/s.
    pub fn peak_twist(&self) -> (f64, f64) {
        match self {
            Reference::Circle(c) => (c.v.abs(), c.omega.abs()),
            Reference::Waypoints(w) => (w.peak_speed(), w.peak_speed() * w.peak_curvature()),
        }
    }
}

/// Limits on the auxiliary twist command (38), so that the dynamic loop is
/// never asked for what the terrain cannot give.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct TwistLimits {
    /// |v_c| bound, m/s.
    pub v_max: f64,
    /// |omega_c| bound, rad/s.
    pub omega_max: f64,
    /// |v_c omega_c| bound: the lateral acceleration of the commanded turn, m/s^2.
    pub lateral_accel_max: f64,
    /// |v_c| may exceed the reference speed by at most this to make up an
    /// along-track lag, m/s.
    pub catch_up_speed: f64,
    /// Largest angle at which the law steers back towards the path, rad: the
    /// lateral error enters eq. (38) through `e2_max tanh(e2 / e2_max)` with
    /// `k_y e2_max = k_theta sin(approach_angle_max)`. Without it a lateral
    /// error large against `k_theta / k_y` asks the vehicle to turn beyond a
    /// right angle and it circles.
    pub approach_angle_max: f64,
}

/// A setting of the law that can be switched off without losing its value: `value` is kept
/// while `on` is false, so switching it back on restores it.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Switch<T> {
    pub on: bool,
    pub value: T,
}

impl<T: Copy> Switch<T> {
    /// The setting switched on at `value`.
    pub const fn on(value: T) -> Self {
        Switch { on: true, value }
    }

    /// The same value, switched off.
    pub const fn off(self) -> Self {
        Switch { on: false, value: self.value }
    }

    /// `Some(value)` when on, `None` when off.
    pub fn get(&self) -> Option<T> {
        self.on.then_some(self.value)
    }
}

/// What is added to the paper's law; each can be switched off. The values of [`Options::engineered`]
/// are the controller FMU's parameter start values.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Options {
    /// Largest slip the controller asks for (off: up to full slip, the paper's law verbatim); see
    /// [`ActuatorLimits::slip_max`].
    pub slip_max: Switch<f64>,
    /// Largest sprocket speed magnitude, rad/s (off: unlimited).
    pub sprocket_speed_max: Switch<f64>,
    /// Freeze the integral of eq. (42) while an actuator limit is active.
    pub anti_windup: bool,
    /// On: the derivative term uses the analytic `v_c'` minus a first-order filtered derivative of
    /// the measured twist (time constant `value`, s), so steps are not differentiated. Off:
    /// backward difference of `e_v` over the sample (the paper's `k_d e_v'` verbatim).
    pub derivative_filter: Switch<f64>,
    /// Limits on the kinematic command (38).
    pub twist_limits: Switch<TwistLimits>,
    /// Speed below which the slip angle fades out of the heading error, m/s
    /// (see [`slip_angle`]).
    pub v_alpha: f64,
    /// Limit the kinematic gains below the course response's
    /// right-half-plane zero (see [`slip_limited_gains`]).
    pub gain_limit: Switch<GainMargins>,
    /// Invert the slip law at the track speeds predicted for the end of the
    /// sample instead of the measured ones.
    pub predict_track_speed: bool,
    /// Feed the reference speed forward along the course: `v_c = v_r cos(alpha) cos(e3/L) + k_x e1`
    /// instead of eq. (38)'s `v_r cos(e3/L) + k_x e1`. A vehicle that slides sideways at
    /// `v_lat` moves at `|v_C| = v / cos(alpha)`, so the paper's `v_c` drives it `v_r / cos(alpha)`
    /// fast along its course; the law then holds it back with a steady along-track lag `e1`, whose
    /// reference point, ahead on the curve, turns the heading error `e3` by `e1 / R`, which the
    /// lateral term balances with a steady lateral offset `e2 = -k_theta sin(e3/L) / k_y`
    /// (1.5 cm in the paper's turn with the limited gains).
    pub course_speed: bool,
    /// On a path, the reference slip angle the vehicle must slide at to follow the reference's
    /// turn while its rate changes: the course's steady slip angle
    /// ([`reference_course_slip_angle`]) plus its look-ahead departure ([`slip_angle_lead`]), in
    /// the heading error (36) (see [`Options::slip_weight`]), and its rate fed forward into the
    /// yaw command, `omega_c = omega_r - alpha_r' + ...` (eq. 38 has `omega_r`). The heading
    /// error holds the heading at `theta_r - alpha_r`, whose rate is `omega_r - alpha_r'`:
    /// without the term the law makes `alpha_r'` up through its lateral and heading errors
    /// wherever the turn rate changes (1.2 cm at each corner apex of the waypoint path,
    /// docs/model.md §11.1). A circle is not changed: its turn rate is constant (where pacing
    /// changes it, the pace's own changes are feedback, with no preview to take them from).
    pub slip_preview: bool,
    /// On: the track speeds at which the slip law is inverted are
    /// the fed-back twist through a complementary filter (time constant
    /// `value`, s) driven by the acceleration the law asked for, instead of
    /// the fed-back twist itself. The slip is so stiff (dF/ds of the order of
    /// 1e7 N) that a sprocket speed computed from the measured track speed
    /// makes the track follow the measurement within one sample: any
    /// latency or error of the fed-back state (an estimator, a Jacobi
    /// master's delay) then returns one sample later as a velocity error, and
    /// the loop rings at half the sample rate.
    pub track_speed_filter: Switch<f64>,
    /// Evaluate the Coulomb terms f~1, f~2 of the model at the commanded
    /// twist `(v_c, omega_c)` instead of the measured one, so that a model
    /// that overestimates friction cannot kick the vehicle through zero
    /// yaw rate ("desired compensation").
    pub friction_at_command: bool,
    /// On: the heading error (36) corrects the heading by `w alpha + (1 - w) alpha_r`, the
    /// measured slip angle weighted by `value = w` in [0, 1] plus the rest of the reference turn's
    /// steady one ([`reference_slip_angle`]); off: by the measured `alpha` alone (`w = 1`). The
    /// course `theta + alpha` answers a yaw-rate change through a right-half-plane zero, the
    /// heading `theta + alpha / 2` through none: at `w = 1/2` the linearised lateral loop
    /// `s^3 + (a + (1 - 2w) V_t) s^2 + (a V_t - V_y) s + a V_y` (docs/model.md §11) is no longer
    /// damped down by the heading gain, and the margins of [`GainMargins::default`] are chosen
    /// for it (damping 0.52 in the paper's turn, against 0.26 with `w = 1` at margins 2.5 / 3.5).
    /// `alpha_r` comes from the controller's model: a plant with 20 % more lateral friction
    /// slides at a 17 % smaller angle and the paper's turn then ends 16 cm off the path (7 cm with
    /// `w = 1`).
    pub slip_weight: Switch<f64>,
    /// On: where the ground cannot carry the turn the reference asks for (more lateral
    /// acceleration than a margin of `mu_t g`), the reference's timing yields and the path is
    /// followed at the speed the ground carries (see [`crate::pacing`]); off: the reference's own
    /// timing always.
    pub pacing: Switch<Pacing>,
    /// Learn the ground's lateral friction from the fed-back twist ([`crate::friction`]), for a
    /// controller without an estimator to tell it; see [`Controller::learnt_friction`].
    pub learn_friction: bool,
    /// On: ask for the yaw acceleration the vehicle has withheld from the model's promise as well,
    /// less a dead band ([`crate::deficit`]); off: eq. (42)'s acceleration.
    pub deficit_observer: Switch<DeficitSettings>,
}

impl Options {
    /// Eq. (42) exactly as printed: no limits, no anti-windup, raw derivative (every switch off,
    /// the values of [`Options::engineered`] kept).
    pub fn paper() -> Self {
        let e = Self::engineered();
        Options {
            slip_max: e.slip_max.off(),
            sprocket_speed_max: e.sprocket_speed_max.off(),
            anti_windup: false,
            derivative_filter: e.derivative_filter.off(),
            twist_limits: e.twist_limits.off(),
            v_alpha: 0.3,
            gain_limit: e.gain_limit.off(),
            predict_track_speed: false,
            course_speed: false,
            slip_preview: false,
            track_speed_filter: e.track_speed_filter.off(),
            friction_at_command: false,
            slip_weight: e.slip_weight.off(),
            pacing: e.pacing.off(),
            learn_friction: false,
            deficit_observer: e.deficit_observer.off(),
        }
    }

    /// The default of the FMU: works on the real plant with the paper's gains.
    pub fn engineered() -> Self {
        Options {
            slip_max: Switch::on(0.2),
            sprocket_speed_max: Switch::on(40.0),
            anti_windup: true,
            derivative_filter: Switch::on(0.02),
            twist_limits: Switch::on(TwistLimits {
                v_max: 12.0,
                omega_max: 1.5,
                lateral_accel_max: 7.0,
                catch_up_speed: 1.0,
                // 0.9 rad: a steeper approach overshoots the path (tramming from 2.2 m off: 1.0 cm
                // past t = 5 s at 0.9 rad, 1.5 cm at 1.0, 2.0 cm at 1.05; 6.2 cm at 1.0 on
                // terrain with 20 % less lateral friction than the controller's model, 1.2 at 0.9)
                approach_angle_max: 0.9,
            }),
            v_alpha: 0.3,
            gain_limit: Switch::on(GainMargins::default()),
            predict_track_speed: true,
            course_speed: true,
            slip_preview: true,
            track_speed_filter: Switch::on(0.02),
            friction_at_command: true,
            slip_weight: Switch::on(0.5),
            pacing: Switch::on(Pacing::default()),
            learn_friction: false,
            deficit_observer: Switch::on(DeficitSettings::default()),
        }
    }

    /// The actuation limits in force.
    pub fn actuator(&self) -> ActuatorLimits {
        ActuatorLimits { slip_max: self.slip_max.get(), sprocket_speed_max: self.sprocket_speed_max.get() }
    }
}

/// Memory between samples.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ControllerState {
    /// `int e_v dt`, m.
    pub integral: Vector2<f64>,
    /// Low-passed `(v, v_lat, omega)` of the derivative filter.
    pub filtered: [f64; 3],
    /// The previous sample's `(v, v_lat, omega)`, `e_v` and step, for backward differences.
    pub previous: Option<([f64; 3], Vector2<f64>, f64)>,
    /// The track-speed filter's prediction of `(v, omega)` for the coming sample.
    pub track_twist: Option<[f64; 2]>,
    /// Where the reference is followed at the coming sample (with pacing on; `None` before the
    /// first sample).
    pub pace: Option<Pace>,
    /// What the fed-back twist tells of the ground (with `learn_friction`).
    pub friction: FrictionObserver,
    /// The rate the output that acted over the sample before the one acting now gave (the
    /// `applied` of the previous [`Controller::step_with_latency`]): what carries a fed-back
    /// state a sample old.
    pub before: Option<ActedRate>,
    /// The acceleration the plant withholds (with `deficit_observer`).
    pub deficit: DeficitObserver,
}

/// Everything the controller computes at one sample.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ControlOutput {
    pub reference: RefSample,
    /// Pose error (36), `e3` in m (homogeneous; `e3 / L` in rad).
    pub e: [f64; 3],
    /// Auxiliary twist command (38) after any twist limit: m/s and rad/s.
    pub v_c: f64,
    pub omega_c: f64,
    /// Homogeneous twist error `[v_c - v, L (omega_c - omega)]`, m/s.
    pub e_v: Vector2<f64>,
    /// Instantaneous-centre offset used by the model, m.
    pub u: f64,
    /// Track forces demanded by eq. (42), before any limit, N.
    pub f_l_demand: f64,
    pub f_r_demand: f64,
    pub left: TrackCommand,
    pub right: TrackCommand,
    /// Lyapunov function (44), J.
    pub lyapunov: f64,
    pub twist_limited: bool,
    /// `(v, omega)` at which the slip law was inverted, and the acceleration
    /// the law asked for over the coming sample, m/s2 and rad/s2.
    pub track_twist: [f64; 2],
    pub track_accel: [f64; 2],
    /// The `(v', omega')` the commanded track forces give on the reduced model once the traction
    /// and speed limits have acted (`track_accel` while no limit acts), m/s2 and rad/s2.
    pub limited_accel: [f64; 2],
    /// Where the reference was followed (pacing on; else the reference's own timing, pace 1).
    pub pace: Pace,
    /// The reference is followed slower than its own timing, because the ground cannot carry its
    /// turn (or could not, and the lag is not yet made up).
    pub speed_limited: bool,
    /// The yaw acceleration deficit the law made up (`deficit_observer`; else 0), rad/s2.
    pub deficit: f64,
}

impl ControlOutput {
    pub fn actuator_limited(&self) -> bool {
        self.left.traction_limited || self.right.traction_limited || self.left.speed_limited || self.right.speed_limited
    }
}

/// One evaluation of the law: its time, the feedback it was evaluated for and what it computed.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Sample {
    /// Time the output applies from, s.
    pub t: f64,
    pub feedback: PlanarState,
    pub out: ControlOutput,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Controller {
    /// The vehicle and terrain the controller believes in.
    pub model: PlantParams,
    pub gains: Gains,
    pub options: Options,
    pub reference: Reference,
    /// The gains in use: `gains`, limited by `options.gain_limit` for this
    /// reference (fixed at construction).
    pub effective_gains: Gains,
    /// Largest |omega_c| the gain limit allows (see [`yaw_rate_cap`]), rad/s.
    pub omega_c_cap: f64,
    pub state: ControllerState,
}

/// What the kinematic stage of the law hands to the dynamic one.
struct KinematicCommand {
    reference: RefSample,
    pace: Pace,
    /// Pose error (36), `e3` in m.
    e: [f64; 3],
    v_c: f64,
    omega_c: f64,
    v_c_dot: f64,
    omega_c_dot: f64,
    twist_limited: bool,
}

/// The gains in use and the largest `|omega_c|` they allow: `gains` limited by
/// `options.gain_limit` for the peak twist of `reference` on the ground of `model`.
fn limited_gains(model: &PlantParams, gains: &Gains, options: &Options, reference: &Reference) -> (Gains, f64) {
    match options.gain_limit.get() {
        Some(margins) => {
            let (v_r, omega_r) = reference.peak_twist();
            let g = slip_limited_gains(gains, model, v_r, omega_r, &margins);
            (g, yaw_rate_cap(&g, model, v_r, &margins))
        }
        None => (*gains, f64::INFINITY),
    }
}

/// The share of the ground's grip `mu_t g` (m/s2) a turn of lateral acceleration `lateral_accel`
/// (m/s2, `v_ref |omega_ref|`) leaves for the loop's corrections, `1 - |lateral_accel| / (mu_t g)`,
/// at least 0.
pub fn grip_share(lateral_accel: f64, grip: f64) -> f64 {
    if grip > 0.0 {
        (1.0 - lateral_accel.abs() / grip).max(0.0)
    } else {
        0.0
    }
}

/// The velocity-loop gain (1/s) the law uses at a communication step of `h` seconds, for the
/// gain `k_p` set, the along-track gain `k_x` (1/s) and a reference turn of lateral acceleration
/// `lateral_accel` on ground of grip `mu_t g` (m/s2), of share `S` ([`grip_share`]):
///
/// - `k_p` itself while `h k_p <= S` (bit for bit: up to 5.1 ms in the paper's turn, 27 ms
///   tramming);
/// - beyond, `S / h`: the gain that keeps `h k_p` at the share. With one step of latency the law's
///   correction of a twist error arrives a step late, and the loop rings at `|z|^2 = h k_p`
///   (docs/model.md §14.1); in a turn only the share `S` of the traction is left for that
///   ringing, and a ringing larger than it saturates the traction on alternate steps and locks
///   into a limit cycle (the paper's turn at 10 ms with `k_p` 36: 16 cm off, the track forces
///   demanded 3.5 times the traction limit). That the bound is `h k_p <= S` is measured, not
///   derived: the paper's turn (`S` = 0.185) holds at `h k_p` = 0.18 (10 and 20 ms) and is lost at
///   0.24; the former design step `S / k_p` was found on 10 m to 20 m circles at 4 to 8 m/s;
/// - but not below half the along-track gain, `k_x / 2` (the velocity loop must stay faster than
///   the kinematic loop it serves: the paper's turn at 50 ms with `k_p` 3.7 is lost).
///
/// Up to the design step [`largest_design_step`], `S / max(S k_p, k_x / 2)`, this is `S / h` at
/// least [`velocity_gain_floor`]. Beyond it the gain keeps falling as `S / h`: a floor of `S k_p`
/// there would put `h k_p(h)` past 1, where the loop with one step of latency is unstable, held
/// only by the rate limit of the sprocket commands (tramming at 50 ms with the estimator and
/// noisy sensors at `k_p` 35.5: 1.65 cm median, 7.0 cm worst over 16 seeds; at `S / h` = 19.7:
/// docs/host-step.md).
///
/// A turn at or beyond the grip (`S = 0`) has no design step and keeps `k_p`.
pub fn scheduled_velocity_gain(k_p: f64, k_x: f64, h: f64, lateral_accel: f64, grip: f64) -> f64 {
    let share = grip_share(lateral_accel, grip);
    if share == 0.0 || h * k_p <= share {
        k_p
    } else {
        (share / h).max((k_x / 2.0).min(k_p))
    }
}

/// The lowest gain [`scheduled_velocity_gain`] lowers `k_p` to, 1/s: `max(S k_p, k_x / 2)` for
/// the grip share `S`, and never above `k_p`.
pub fn velocity_gain_floor(k_p: f64, k_x: f64, share: f64) -> f64 {
    (share * k_p).max(k_x / 2.0).min(k_p)
}

/// The largest communication step, s, at which the loop tracks as designed, for the velocity
/// gain `k_p` and along-track gain `k_x` (1/s) and a reference turn of lateral acceleration
/// `lateral_accel` (m/s2) on ground of grip `mu_t g` (m/s2): the step at which the scheduled gain
/// ([`scheduled_velocity_gain`]) reaches its floor, `h_max = S / max(S k_p, k_x / 2)`, `S` the
/// grip share. Within it `h k_p(h) <= S`; beyond it the floor holds and `h k_p(h)` exceeds the
/// share.
///
/// The paper's gains give `1 / k_p` = 27.8 ms in the paper's turn (8 m/s, 10 m radius, `mu_t`
/// 0.8: 20 ms tracks to 0.2 cm, 40 ms is lost) and tramming at 1 m/s on the same circle. Before the
/// schedule it was `S / k_p`, 5.1 ms and 27 ms. A turn at or beyond the grip gives 0.
pub fn largest_design_step(k_p: f64, k_x: f64, lateral_accel: f64, grip: f64) -> f64 {
    let share = grip_share(lateral_accel, grip);
    share / velocity_gain_floor(k_p, k_x, share).max(f64::MIN_POSITIVE)
}

/// Samples a first-order filter of the controller spans at least, beyond its own time constant:
/// a filtered rate of a sampled (and, from an estimator, noisy) twist averages over a few samples.
pub const FILTER_SAMPLES: f64 = 8.0;
/// Largest stretch of a filter's time constant at coarse samples: twice its own, well within the
/// velocity loop's time `1/k_p(h)` (54 ms in the paper's turn at 10 ms, 108 ms at 20 ms).
pub const FILTER_STRETCH_MAX: f64 = 2.0;

/// The time constant, s, a first-order filter of time constant `tau` (s) has at samples of `h`
/// seconds: `tau` while it spans [`FILTER_SAMPLES`] samples (up to 2.5 ms with the default 20 ms),
/// beyond that `FILTER_SAMPLES h`, at most [`FILTER_STRETCH_MAX`] `tau`.
pub fn sampled_time_constant(tau: f64, h: f64) -> f64 {
    tau.max((FILTER_SAMPLES * h).min(FILTER_STRETCH_MAX * tau))
}

/// The gain `1 - exp(-dt / tau)` of a first-order low-pass of time constant `tau` over an interval
/// `dt` (both s): exact for an input held over the interval.
pub fn low_pass_gain(dt: f64, tau: f64) -> f64 {
    -(-dt / tau).exp_m1()
}

/// The `(v', omega')` an output gives the fed-back twist over the sample it acts, for carrying a
/// state across that sample.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum ActedRate {
    /// This rate, m/s2 and rad/s2.
    Model([f64; 2]),
    /// The fed-back state's own measured rate: an actuator limit holds the output back.
    Measured,
}

impl ActedRate {
    /// The rate the law asked for, measured while any actuator limit acts.
    pub fn commanded(out: &ControlOutput) -> Self {
        if out.actuator_limited() {
            ActedRate::Measured
        } else {
            ActedRate::Model(out.track_accel)
        }
    }

    /// The rate its limited forces give on the reduced model ([`ControlOutput::limited_accel`]),
    /// measured only while a sprocket speed limit acts (which the forces do not show).
    pub fn limited(out: &ControlOutput) -> Self {
        if out.left.speed_limited || out.right.speed_limited {
            ActedRate::Measured
        } else {
            ActedRate::Model(out.limited_accel)
        }
    }
}

fn twist_of(fb: &PlanarState) -> [f64; 3] {
    [fb.twist.v, fb.twist.v_lat, fb.twist.omega]
}

impl Controller {
    pub fn new(model: PlantParams, gains: Gains, options: Options, reference: Reference) -> Self {
        let (effective_gains, omega_c_cap) = limited_gains(&model, &gains, &options, &reference);
        Controller { model, gains, options, reference, effective_gains, omega_c_cap, state: ControllerState::default() }
    }

    /// Takes `mu_t` as the ground's lateral friction from now on: in the reference turn's slip
    /// angle, the friction feed-forward of the reduced model and the gain limits below the sliding
    /// vehicle's right-half-plane zero, which are derived anew. Nothing changes when `mu_t` is the
    /// one in use.
    pub fn set_lateral_friction(&mut self, mu_t: f64) {
        if mu_t != self.model.terrain.mu_t {
            self.model.terrain.mu_t = mu_t;
            (self.effective_gains, self.omega_c_cap) =
                limited_gains(&self.model, &self.gains, &self.options, &self.reference);
        }
    }

    /// Estimated rate of the fed-back twist: filtered derivative, or backward
    /// difference, or zero before the first step.
    fn twist_rate(&self, fb: &PlanarState) -> TwistRate {
        let now = twist_of(fb);
        let rate: [f64; 3] = match (self.options.derivative_filter.get(), self.state.previous) {
            (_, None) => [0.0; 3],
            (Some(tau), Some((_, _, h))) => {
                let tau = sampled_time_constant(tau, h);
                std::array::from_fn(|k| (now[k] - self.state.filtered[k]) / tau)
            }
            (None, Some((prev, _, h))) => std::array::from_fn(|k| (now[k] - prev[k]) / h),
        };
        TwistRate { v_dot: rate[0], v_lat_dot: rate[1], omega_dot: rate[2] }
    }

    /// The law at time `t` for the fed-back state `fb`: the kinematic stage (eqs. 35-39), then the
    /// dynamic one (eqs. 31, 42 and the inversion of the traction and slip laws).
    pub fn evaluate(&self, t: f64, fb: &PlanarState) -> ControlOutput {
        let rate = self.twist_rate(fb);
        let k = self.kinematic_stage(t, fb, &rate);
        self.dynamic_stage(fb, &rate, &k)
    }

    /// Reference, pose error (36) and the auxiliary twist command (38) with its rate (39), after
    /// the twist limits.
    fn kinematic_stage(&self, t: f64, fb: &PlanarState, rate: &TwistRate) -> KinematicCommand {
        let g = &self.effective_gains;
        let big_l = self.model.gyration_length();
        let alpha = slip_angle(fb.twist.v, fb.twist.v_lat, self.options.v_alpha);
        let alpha_dot = slip_angle_rate(fb.twist.v, fb.twist.v_lat, self.options.v_alpha, rate);
        let (r, pace) = self.followed_reference(t);
        // The slip angle the heading error (36) corrects for: measured, or blended with the
        // reference turn's (see Options::slip_weight).
        let reference_slip = self.reference_slip(&r, &pace);
        let (alpha_e, alpha_e_dot) = match self.options.slip_weight.get() {
            Some(w) => {
                let (alpha_r, alpha_r_dot) = reference_slip;
                (w * alpha + (1.0 - w) * alpha_r, w * alpha_dot + (1.0 - w) * alpha_r_dot)
            }
            None => (alpha, alpha_dot),
        };
        let e = pose_error(&r, fb, alpha_e, big_l);
        let e_dot = pose_error_rate(&r, fb, &e, alpha_e_dot, big_l);
        // The errors the kinematic law sees: the lateral one bounded when the
        // twist is limited (see TwistLimits::approach_angle_max).
        let (mut e_k, mut e_k_dot) = (e, e_dot);
        if let Some(lim) = self.options.twist_limits.get() {
            let e2_max = g.k_theta * lim.approach_angle_max.sin() / g.k_y.max(1e-12);
            let th = (e[1] / e2_max).tanh();
            e_k[1] = e2_max * th;
            e_k_dot[1] = (1.0 - th * th) * e_dot[1];
        }
        let (mut v_c, mut omega_c) = kinematic_command(&r, &e_k, g, big_l);
        let (mut v_c_dot, mut omega_c_dot) = kinematic_command_rate(&r, &e_k, &e_k_dot, g, big_l);
        if self.previews_slip() {
            omega_c -= reference_slip.1;
        }
        if self.options.course_speed {
            let (dv, dv_dot) = course_speed_correction(&r, &e_k, &e_k_dot, alpha, alpha_dot, big_l);
            v_c += dv;
            v_c_dot += dv_dot;
        }
        let mut twist_limited = false;
        // Turning has priority over speed: the yaw command corrects the
        // lateral and heading errors, and an along-track error can be made
        // up later. So the speed yields to the lateral-acceleration limit,
        // not the turn.
        let omega_max = self.omega_c_cap.min(self.options.twist_limits.get().map_or(f64::INFINITY, |l| l.omega_max));
        if omega_c.abs() > omega_max {
            omega_c = omega_max.copysign(omega_c);
            omega_c_dot = 0.0;
            twist_limited = true;
        }
        if let Some(lim) = self.options.twist_limits.get() {
            let v_max = lim
                .v_max
                .min(r.v.abs() + lim.catch_up_speed)
                .min(self.lateral_accel_max(&lim) / omega_c.abs().max(1e-9));
            if v_c.abs() > v_max {
                v_c = v_max.copysign(v_c);
                v_c_dot = 0.0;
                twist_limited = true;
            }
        }
        KinematicCommand { reference: r, pace, e, v_c, omega_c, v_c_dot, omega_c_dot, twist_limited }
    }

    /// Whether [`Options::slip_preview`] acts: on a path (a circle is left as it was).
    fn previews_slip(&self) -> bool {
        self.options.slip_preview && matches!(self.reference, Reference::Waypoints(_))
    }

    /// The reference turn's slip angle and its rate, rad and rad/s, for the followed reference `r`
    /// at `pace`: on a circle the steady one of [`reference_slip_angle`]; with
    /// [`Options::slip_preview`] on a path, the course's own ([`reference_course_slip_angle`]:
    /// a path's yaw rate `v_r kappa` vanishes with its speed, so the fade towards standstill is
    /// not needed, where a circle may turn on the spot) plus its departure while the turn rate
    /// changes ([`slip_angle_lead`], over the reference's yaw rate ahead as followed at the
    /// current pace).
    fn reference_slip(&self, r: &RefSample, pace: &Pace) -> (f64, f64) {
        let path = match &self.reference {
            Reference::Waypoints(path) if self.previews_slip() => path,
            _ => return reference_slip_angle(&self.model, r, self.options.v_alpha),
        };
        let (alpha_r, alpha_r_dot) = reference_course_slip_angle(&self.model, r);
        let c = slip_coefficient(&self.model);
        let (_, omega_peak) = self.reference.peak_twist();
        let horizon = SLIP_PREVIEW_LAGS * c * omega_peak * pace.pace.max(1.0);
        let ahead = |sigma: f64| pace.pace * path.twist(pace.ref_time + pace.pace * sigma).1;
        let (delta, delta_dot) = slip_angle_lead(c, ahead, horizon, SLIP_PREVIEW_NODES);
        (alpha_r + delta, alpha_r_dot + delta_dot)
    }

    /// The bound of the commanded turn's lateral acceleration `|v_c omega_c|`: the twist limit's,
    /// and with pacing on at most the margin of the ground's `mu_t g` that the reference may ask
    /// for too.
    fn lateral_accel_max(&self, lim: &TwistLimits) -> f64 {
        match self.options.pacing.get() {
            Some(p) => lim.lateral_accel_max.min(p.friction_margin * self.model.terrain.mu_t * self.model.terrain.g),
            None => lim.lateral_accel_max,
        }
    }

    /// The reference as followed at controller time `t`, and where: at its own timing, or (pacing
    /// on) at the reference time and pace of the memory, the turn ahead checked against the ground.
    fn followed_reference(&self, t: f64) -> (RefSample, Pace) {
        let Some(pacing) = self.options.pacing.get() else {
            let own = Pace { time: t, ref_time: t, pace: 1.0, pace_rate: 0.0, ground_pace: NO_LIMIT };
            return (self.reference.sample(t), own);
        };
        let mut pace =
            self.state.pace.unwrap_or(Pace { time: t, ref_time: t, pace: 1.0, pace_rate: 0.0, ground_pace: 1.0 });
        let r = self.reference.sample(pace.ref_time);
        pace.ground_pace = self.ground_pace_ahead(&r, pace.ref_time, pace.pace, &pacing);
        if self.state.pace.is_none() {
            pace.pace = pace.ground_pace.min(1.0);
        }
        (paced_sample(&r, pace.pace, pace.pace_rate), pace)
    }

    /// The largest pace the ground carries over the reference ahead of `ref_time` (where it is
    /// `now`), within the distance in which the pace can be brought down from `pace`
    /// ([`LOOK_AHEAD_SAMPLES`] samples).
    fn ground_pace_ahead(&self, now: &RefSample, ref_time: f64, pace: f64, pacing: &Pacing) -> f64 {
        let (v_peak, _) = self.reference.peak_twist();
        let (mu_t, g) = (self.model.terrain.mu_t, self.model.terrain.g);
        let carried = |(v, omega): (f64, f64)| ground_pace(v, omega, mu_t, g, pacing.friction_margin);
        // braking the along-path speed pace v_peak at `accel` takes pace v_peak / accel seconds,
        // in which the reference time advances by about pace times that
        let horizon = pace * pace * v_peak / pacing.accel.max(1e-9);
        let dt = horizon / (LOOK_AHEAD_SAMPLES - 1) as f64;
        (1..LOOK_AHEAD_SAMPLES)
            .map(|k| carried(self.reference.twist(ref_time + k as f64 * dt)))
            .fold(carried((now.v, now.omega)), f64::min)
    }

    /// The computed-torque law (42) on the reduced model (31) for the command `k`, its track
    /// forces, and the sprocket speeds that develop them (the inverted traction and slip laws).
    fn dynamic_stage(&self, fb: &PlanarState, rate: &TwistRate, k: &KinematicCommand) -> ControlOutput {
        let p = &self.model;
        let g = &self.sample_gains();
        let big_l = p.gyration_length();
        let tw = &fb.twist;
        let (u, u_dot) = icr_offset_and_rate(tw.v_lat, tw.omega, rate, p.vehicle.l / 2.0);
        let command = Vector2::new(k.v_c, big_l * k.omega_c);
        let deficit = self.options.deficit_observer.get().map_or(0.0, |d| self.state.deficit.credited(d.band));
        let command_dot = Vector2::new(k.v_c_dot, big_l * (k.omega_c_dot + deficit));
        let e_v = command - Vector2::new(tw.v, big_l * tw.omega);
        let e_v_dot = match (self.options.derivative_filter.get(), self.state.previous) {
            (Some(_), _) => command_dot - Vector2::new(rate.v_dot, big_l * rate.omega_dot),
            (None, Some((_, prev, h))) => (e_v - prev) / h,
            (None, None) => Vector2::zeros(),
        };
        let mut model = reduced_model(p, tw.v, tw.omega, u, u_dot);
        if self.options.friction_at_command {
            let at_command = reduced_model(p, k.v_c, k.omega_c, u, u_dot);
            model.f1 = at_command.f1;
            model.f2 = at_command.f2;
        }
        let w = computed_torque(&model, &command, &command_dot, &e_v, &self.state.integral, &e_v_dot, g);
        let (f_l, f_r) = track_forces(&model, &w);
        let track_accel = [command_dot[0] + g.k_p * e_v[0], (command_dot[1] + g.k_p * e_v[1]) / big_l];
        let (track_twist, v_track, w_track) = self.track_speeds(fb, &track_accel);
        let half_b = p.vehicle.b / 2.0;
        let actuator = self.options.actuator();
        let left = sprocket_command(p, f_l, v_track + half_b * w_track, &actuator);
        let right = sprocket_command(p, f_r, v_track - half_b * w_track, &actuator);
        let limited_accel = limited_track_accel(&model, &track_accel, [left.force - f_l, right.force - f_r]);
        ControlOutput {
            reference: k.reference,
            pace: k.pace,
            speed_limited: k.pace.pace < 1.0,
            e: k.e,
            v_c: k.v_c,
            omega_c: k.omega_c,
            e_v,
            u,
            f_l_demand: f_l,
            f_r_demand: f_r,
            left,
            right,
            lyapunov: lyapunov(&model, &e_v, &self.state.integral, g),
            twist_limited: k.twist_limited,
            track_twist,
            track_accel,
            limited_accel,
            deficit,
        }
    }

    /// Track speeds at which the slip law is inverted: measured now, or
    /// predicted for the end of the coming sample from the acceleration
    /// the law asks for (the sprocket speed is held over the sample while
    /// the track speed moves, which near standstill is most of the story).
    /// Returns the filtered `(v, omega)` the prediction starts from, and the forward speed and yaw
    /// rate the inversion uses.
    fn track_speeds(&self, fb: &PlanarState, track_accel: &[f64; 2]) -> ([f64; 2], f64, f64) {
        let (v, omega) = (fb.twist.v, fb.twist.omega);
        let (mut v_track, mut w_track) = (v, omega);
        if let (Some(tau), Some(pred), Some((_, _, h))) =
            (self.options.track_speed_filter.get(), self.state.track_twist, self.state.previous)
        {
            let a = low_pass_gain(h, sampled_time_constant(tau, h));
            v_track = pred[0] + a * (v - pred[0]);
            w_track = pred[1] + a * (omega - pred[1]);
        }
        let track_twist = [v_track, w_track];
        if let (true, Some((_, _, h))) = (self.options.predict_track_speed, self.state.previous) {
            let h = self.extrapolation_horizon(h);
            v_track += h * track_accel[0];
            w_track += h * track_accel[1];
        }
        (track_twist, v_track, w_track)
    }

    /// The feedback `fb` measured at the start of a sample, carried `h` seconds ahead while the
    /// output `applied` acts: the forward speed and yaw rate at the acceleration the law asked for
    /// (at the measured rate while an actuator limit holds it back), the lateral velocity at its
    /// measured rate, the pose along the mean twist (midpoint rule).
    pub fn predict_feedback(&self, fb: &PlanarState, applied: &ControlOutput, h: f64) -> PlanarState {
        self.carry(fb, ActedRate::commanded(applied), h)
    }

    /// The feedback `fb` carried `h` seconds ahead at the rate `acted` of the output acting:
    /// [`Controller::predict_feedback`]'s carry.
    pub fn carry(&self, fb: &PlanarState, acted: ActedRate, h: f64) -> PlanarState {
        let rate = self.twist_rate(fb);
        let [a_v, a_w] = match acted {
            ActedRate::Model(accel) => accel,
            ActedRate::Measured => [rate.v_dot, rate.omega_dot],
        };
        let (tw, pose) = (&fb.twist, &fb.pose);
        let ht = self.extrapolation_horizon(h);
        let twist = Twist { v: tw.v + ht * a_v, v_lat: tw.v_lat + ht * rate.v_lat_dot, omega: tw.omega + ht * a_w };
        let mean = Twist {
            v: (tw.v + twist.v) / 2.0,
            v_lat: (tw.v_lat + twist.v_lat) / 2.0,
            omega: (tw.omega + twist.omega) / 2.0,
        };
        let velocity = rotate(pose.theta + h * mean.omega / 2.0, mean.velocity());
        let pose = Pose { x: pose.x + h * velocity.x, y: pose.y + h * velocity.y, theta: pose.theta + h * mean.omega };
        PlanarState { pose, twist }
    }

    /// One sample of the controller with one sample of computation latency, as a digital
    /// controller runs: `applied` is the output acting over the coming `h` seconds (computed at
    /// the previous sample), `fb` the feedback measured now. The memory is advanced over the
    /// sample `applied` covers, the feedback carried to the end of it
    /// ([`Controller::predict_feedback`]) and the law evaluated there: the result applies from
    /// `applied.t + h` on and depends only on feedback measured before it. At a step beyond
    /// [`Controller::largest_design_step`] the sprocket commands are held within
    /// [`Controller::sprocket_rate_bound`] of those of `applied`.
    ///
    /// `age`, s: how long before now the state `fb` stands (0: it is the state now; an estimator
    /// that does not extrapolate over the step gives a step). An older state is first carried over
    /// `age` with the output that acted before `applied`, and both carries then take the rates
    /// their limited forces give on the reduced model: a rate measured `age` ago says nothing of
    /// the limits acting since.
    pub fn step_with_latency(&mut self, applied: &Sample, fb: &PlanarState, h: f64, age: f64) -> Sample {
        self.advance(h, &applied.feedback, &applied.out);
        // Beyond the design step the sprocket commands are rate-limited and held over a sample in
        // which the track speed moves: the model's promise for the sample is no measure of the
        // plant (the paper's turn at 50 ms with noisy sensors: 0.2 to 2 m off with it).
        let limited = ActedRate::limited(&applied.out);
        let beyond_design = h > self.largest_design_step();
        if let (Some(settings), false) = (self.options.deficit_observer.get(), beyond_design) {
            let deficit = &mut self.state.deficit;
            deficit.measure(applied.t - age, fb.twist.omega, settings.tau, DEFICIT_MAX);
            let promised = match limited {
                ActedRate::Model([_, omega_dot]) if !applied.out.actuator_limited() => Some(omega_dot),
                _ => None,
            };
            deficit.acts(applied.t, promised);
        }
        let before = self.state.before.replace(limited);
        let (now, acting) = if age > 0.0 {
            (before.map_or(*fb, |b| self.carry(fb, b, age)), limited)
        } else {
            (*fb, ActedRate::commanded(&applied.out))
        };
        let fb = &now;
        let feedback = self.carry(fb, acting, h);
        let t = applied.t + h;
        let mut out = self.evaluate(t, &feedback);
        // Beyond the design step only: at the design step the start from rest asks for a faster
        // sprocket change than the bound (0.004 to 1.5 rad/s in the first millisecond of the
        // paper's run, the law inverting the slip at the track speed it predicts at the commanded
        // acceleration), and the runs within the design steps are kept as they were.
        if beyond_design {
            self.limit_sprocket_rate(&mut out, &applied.out, [fb, &feedback], h);
        }
        Sample { t, feedback, out }
    }

    /// The largest change of a track's sprocket command over a step of `h` seconds that the
    /// track can follow, rad/s, for a track moving at up to `track_speed` (m/s) now (`None`
    /// without `slip_max`, whose full-slip range is unbounded): the jump across the whole
    /// commanded slip range `[-slip_max, slip_max]` at the track speed the step can reach (the
    /// slip is so stiff that the track develops any slip within the sample), plus the change of
    /// the track speed itself over the step at the traction limit's acceleration, the force at
    /// `slip_max` of both tracks in the combination that accelerates one track most
    /// (`2 F/m + F b^2 / (2 I)`). A command that moves faster asks for a slip or an
    /// acceleration the ground does not give.
    pub fn sprocket_rate_bound(&self, track_speed: f64, h: f64) -> Option<f64> {
        let s_max = self.options.slip_max.get()?;
        let p = &self.model;
        let (r, v_eps) = (p.vehicle.r, p.reg.v_eps);
        let force = traction_force(s_max, p.max_traction(), p.vehicle.l, p.terrain.k);
        let accel = force * (2.0 / p.vehicle.m + p.vehicle.b * p.vehicle.b / (2.0 * p.vehicle.inertia));
        let reach = track_speed.abs() + accel * h;
        let swing = sprocket_speed_for_slip(s_max, reach, r, v_eps) - sprocket_speed_for_slip(-s_max, reach, r, v_eps);
        Some(swing.abs() + accel * h / (r * (1.0 - s_max).max(FULL_SLIP_MARGIN)))
    }

    /// Holds each sprocket command of `out` within [`Controller::sprocket_rate_bound`] of the
    /// command `previous` that acted over the step, at the larger of the track speeds of the
    /// fed-back and the predicted twist in `states`; a command so held says `speed_limited`.
    fn limit_sprocket_rate(
        &self,
        out: &mut ControlOutput,
        previous: &ControlOutput,
        states: [&PlanarState; 2],
        h: f64,
    ) {
        let half_b = self.model.vehicle.b / 2.0;
        let speed =
            |sign: f64| states.iter().map(|s| (s.twist.v + sign * half_b * s.twist.omega).abs()).fold(0.0, f64::max);
        for (track, before, sign) in [(&mut out.left, &previous.left, 1.0), (&mut out.right, &previous.right, -1.0)] {
            let Some(bound) = self.sprocket_rate_bound(speed(sign), h) else { return };
            let change = track.sprocket_speed - before.sprocket_speed;
            if change.abs() > bound {
                track.sprocket_speed = before.sprocket_speed + bound.copysign(change);
                track.speed_limited = true;
            }
        }
    }

    /// The ground's lateral friction learnt from the fed-back twist, once the turns have told it
    /// (`None` without `learn_friction`, or before).
    pub fn learnt_friction(&self) -> Option<f64> {
        self.options.learn_friction.then(|| self.state.friction.ground()).flatten()
    }

    /// The reference's peak lateral acceleration on the ground the law takes (with pacing on, at
    /// most the share `friction_margin` of `mu_t g` the followed reference may ask for) and that
    /// grip `mu_t g`, m/s2.
    fn peak_lateral_accel_and_grip(&self) -> (f64, f64) {
        let (v_peak, omega_peak) = self.reference.peak_twist();
        let grip = self.model.terrain.mu_t * self.model.terrain.g;
        let mut lateral_accel = v_peak * omega_peak;
        if let Some(p) = self.options.pacing.get() {
            lateral_accel = lateral_accel.min(p.friction_margin * grip);
        }
        (lateral_accel, grip)
    }

    /// The largest communication step the loop is designed for, s: [`largest_design_step`] for
    /// the gains in use and the reference's peak lateral acceleration on the ground the law takes.
    pub fn largest_design_step(&self) -> f64 {
        let (lateral_accel, grip) = self.peak_lateral_accel_and_grip();
        largest_design_step(self.effective_gains.k_p, self.effective_gains.k_x, lateral_accel, grip)
    }

    /// The velocity gain the law uses at a communication step of `h` seconds
    /// ([`scheduled_velocity_gain`] of `k_p` in use for the reference's turn on the ground the law
    /// takes): `k_p` itself while `h k_p` is within the grip share the turn leaves.
    pub fn velocity_gain(&self, h: f64) -> f64 {
        let (lateral_accel, grip) = self.peak_lateral_accel_and_grip();
        scheduled_velocity_gain(self.effective_gains.k_p, self.effective_gains.k_x, h, lateral_accel, grip)
    }

    /// The gains the law uses at the coming sample: those in use, the velocity gain scheduled by
    /// the step of the sample the memory was last advanced over (unscheduled before the first).
    fn sample_gains(&self) -> Gains {
        match self.state.previous {
            Some((_, _, h)) => Gains { k_p: self.velocity_gain(h), ..self.effective_gains },
            None => self.effective_gains,
        }
    }

    /// How far over a step of `h` seconds the fed-back twist is extrapolated at the rates the law
    /// estimates or asks for (the predicted feedback, the track speeds of the slip inversion and
    /// of the track-speed filter): `h`, but no further than the velocity loop's own time
    /// `1/k_p(h)` ([`Controller::velocity_gain`] at the step; beyond it an extrapolation at `k_p e_v` runs past the command it converges to) nor half
    /// the filter time constants `tau_d`, `tau_v` (a rate filtered over `tau` says nothing of the
    /// motion beyond it, and a filter fed its own extrapolation over `H` diverges once
    /// `(1 - exp(-h/tau)) (1 + H/tau) > 2`; at `H <= tau/2` it never does). Up to 10 ms with the
    /// default gains and filters this is `h` itself.
    fn extrapolation_horizon(&self, h: f64) -> f64 {
        let mut cap = 1.0 / self.velocity_gain(h);
        if let Some(tau) = self.options.derivative_filter.get() {
            cap = cap.min(sampled_time_constant(tau, h) / 2.0);
        }
        if let Some(tau) = self.options.track_speed_filter.get() {
            cap = cap.min(sampled_time_constant(tau, h) / 2.0);
        }
        h.min(cap)
    }

    /// Advances the memory over one sample of `h` seconds after `evaluate`
    /// gave `out` for `fb`.
    pub fn advance(&mut self, h: f64, fb: &PlanarState, out: &ControlOutput) {
        if self.options.learn_friction && fb.twist.omega.abs() >= OMEGA_MIN {
            let rate = self.twist_rate(fb);
            let f = friction_per_unit_mu(fb.twist.v_lat, fb.twist.omega, &self.model);
            self.state.friction.update(f, lateral_specific_force(&fb.twist, rate.v_lat_dot), h);
        }
        let frozen = self.options.anti_windup && out.actuator_limited();
        if !frozen {
            for k in 0..2 {
                self.state.integral[k] += h * out.e_v[k];
            }
        }
        let now = twist_of(fb);
        match (self.options.derivative_filter.get(), self.state.previous) {
            (Some(tau), Some(_)) => {
                let a = low_pass_gain(h, sampled_time_constant(tau, h));
                for (filtered, now) in self.state.filtered.iter_mut().zip(now) {
                    *filtered += a * (now - *filtered);
                }
            }
            _ => self.state.filtered = now,
        }
        self.state.previous = Some((now, out.e_v, h));
        self.state.pace = self.options.pacing.get().map(|pacing| {
            let p = out.pace;
            let (v_peak, _) = self.reference.peak_twist();
            let target = target_pace(p.ground_pace, p.time - p.ref_time, &pacing);
            let pace = next_pace(p.pace, target, h, v_peak, pacing.accel);
            Pace {
                time: p.time + h,
                ref_time: p.ref_time + h * (p.pace + pace) / 2.0,
                pace,
                pace_rate: if h > 0.0 { (pace - p.pace) / h } else { 0.0 },
                ground_pace: p.ground_pace,
            }
        });
        let ht = self.extrapolation_horizon(h);
        self.state.track_twist = self
            .options
            .track_speed_filter
            .get()
            .map(|_| [out.track_twist[0] + ht * out.track_accel[0], out.track_twist[1] + ht * out.track_accel[1]]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn controller() -> Controller {
        let circle = Circle { x0: 0.0, y0: 0.0, theta0: 0.0, v: 8.0, omega: -0.8 };
        Controller::new(PlantParams::default(), Gains::default(), Options::engineered(), Reference::Circle(circle))
    }

    /// The pose and twist after `h` s of constant forward and yaw acceleration `acc`, lateral
    /// velocity held, integrated finely (RK4, 1000 steps).
    fn exact(fb: &PlanarState, acc: [f64; 2], h: f64) -> PlanarState {
        let n = 1000;
        let dt = h / n as f64;
        let tw = fb.twist;
        let rate = |s: &[f64; 4], t: f64| {
            let (v, w) = (tw.v + acc[0] * t, tw.omega + acc[1] * t);
            let (sn, c) = s[2].sin_cos();
            [v * c - tw.v_lat * sn, v * sn + tw.v_lat * c, w, 0.0]
        };
        let mut s = [fb.pose.x, fb.pose.y, fb.pose.theta, 0.0];
        for k in 0..n {
            let t = k as f64 * dt;
            let k1 = rate(&s, t);
            let k2 = rate(&std::array::from_fn(|i| s[i] + dt / 2.0 * k1[i]), t + dt / 2.0);
            let k3 = rate(&std::array::from_fn(|i| s[i] + dt / 2.0 * k2[i]), t + dt / 2.0);
            let k4 = rate(&std::array::from_fn(|i| s[i] + dt * k3[i]), t + dt);
            s = std::array::from_fn(|i| s[i] + dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]));
        }
        PlanarState {
            pose: Pose { x: s[0], y: s[1], theta: s[2] },
            twist: Twist { v: tw.v + acc[0] * h, v_lat: tw.v_lat, omega: tw.omega + acc[1] * h },
        }
    }

    #[test]
    fn the_velocity_gain_is_the_one_set_up_to_the_old_design_step_and_then_keeps_h_k_p_at_the_grip_share() {
        let Gains { k_p, k_x, .. } = Gains::default();
        let grip = 0.8 * 9.81;
        let paper = 8.0 * 0.8;
        let share = 1.0 - paper / grip;
        // up to S / k_p (5.1 ms in the paper's turn) the gain set, bit for bit
        for h in [1e-3, 2e-3, 5e-3, share / k_p] {
            assert_eq!(scheduled_velocity_gain(k_p, k_x, h, paper, grip).to_bits(), k_p.to_bits(), "{h}");
        }
        // beyond, h k_p(h) = S: 18.5 at 10 ms, 9.2 at 20 ms
        for h in [1e-2, 2e-2, 2.7e-2] {
            let g = scheduled_velocity_gain(k_p, k_x, h, paper, grip);
            assert!((h * g - share).abs() < 1e-12, "{h}: {g}");
        }
        // the floor of the design step, max(S k_p, k_x / 2), is reached at h_max = 1 / k_p; beyond
        // it S / h goes on down to k_x / 2 (6 from 30.7 ms on)
        assert_eq!(velocity_gain_floor(k_p, k_x, share), share * k_p);
        for h in [2.8e-2, 3e-2] {
            let g = scheduled_velocity_gain(k_p, k_x, h, paper, grip);
            assert!((h * g - share).abs() < 1e-12 && g < share * k_p, "{h}: {g}");
        }
        assert_eq!(scheduled_velocity_gain(k_p, k_x, 0.1, paper, grip), k_x / 2.0);
        // tramming (1 m/s at 0.1 rad/s): nearly the whole grip is left, the gain is the one set up
        // to S / k_p = 27.4 ms, then S / h: h k_p(h) stays below 1
        let tramming = 1.0 * 0.1;
        let s_tramming = grip_share(tramming, grip);
        assert_eq!(scheduled_velocity_gain(k_p, k_x, 2e-2, tramming, grip), k_p);
        let g = scheduled_velocity_gain(k_p, k_x, 5e-2, tramming, grip);
        assert!((5e-2 * g - s_tramming).abs() < 1e-12, "{g}");
        // a slippery turn: the floor is half the along-track gain
        assert_eq!(velocity_gain_floor(k_p, k_x, 0.1), k_x / 2.0);
        // a gain set below the floor is never raised; a turn beyond the grip keeps the gain
        assert_eq!(scheduled_velocity_gain(4.0, k_x, 0.1, paper, grip), 4.0);
        assert_eq!(scheduled_velocity_gain(k_p, k_x, 0.1, 1.1 * grip, grip), k_p);
    }

    #[test]
    fn the_design_step_is_where_the_scheduled_gain_reaches_its_floor() {
        let Gains { k_p, k_x, .. } = Gains::default();
        let grip = 0.8 * 9.81;
        assert_eq!(largest_design_step(k_p, k_x, 0.0, grip), 1.0 / k_p, "no turn: h k_p < 1");
        // the paper's turn (8 m/s at 0.8 rad/s) and tramming (1 m/s at 0.1 rad/s): 1 / k_p, 27.8 ms
        for lateral_accel in [8.0 * 0.8, -6.4, 1.0 * 0.1] {
            let h_max = largest_design_step(k_p, k_x, lateral_accel, grip);
            assert!((h_max - 1.0 / k_p).abs() < 1e-15, "{lateral_accel}: {h_max}");
            let share = grip_share(lateral_accel, grip);
            let at = scheduled_velocity_gain(k_p, k_x, h_max, lateral_accel, grip);
            assert!((h_max * at - share).abs() < 1e-12, "h k_p(h) reaches the share at h_max");
        }
        assert_eq!(largest_design_step(k_p, k_x, 1.1 * grip, grip), 0.0, "a turn the ground cannot carry");
        // the controller's: its reference's peak twist on its ground, the turn capped by pacing
        let c = controller();
        assert!((c.largest_design_step() - 1.0 / k_p).abs() < 1e-15);
        assert_eq!(c.velocity_gain(1e-3), k_p);
        assert!((c.velocity_gain(1e-2) * 1e-2 - grip_share(6.4, grip)).abs() < 1e-12);
        let mut slippery = controller();
        slippery.set_lateral_friction(0.6);
        // pacing caps the turn at 0.9 mu_t g: a share of 0.1, the floor k_x / 2, h_max 16.7 ms
        let capped = largest_design_step(k_p, k_x, 0.9 * 0.6 * 9.81, 0.6 * 9.81);
        assert!((capped - 0.1 / (k_x / 2.0)).abs() < 1e-12, "{capped}");
        assert!((slippery.largest_design_step() - capped).abs() < 1e-15);
        let mut unpaced = slippery.clone();
        unpaced.options.pacing = unpaced.options.pacing.off();
        assert_eq!(unpaced.largest_design_step(), 0.0);
    }

    #[test]
    fn the_sprocket_rate_bound_admits_the_slip_swing_and_stops_a_flip_across_the_range() {
        let c = controller();
        let p = &c.model;
        // at 1 m/s and 1 ms: the jump from slip_max to -slip_max (0.9 rad/s), and what the
        // traction's acceleration adds in a millisecond
        let swing = (1.0 / 0.8 - 0.8) / p.vehicle.r;
        let b = c.sprocket_rate_bound(1.0, 1e-3).unwrap();
        assert!(b > swing && b < swing + 0.3, "{b} against {swing}");
        // at 8 m/s and 100 ms: less than half the 80 rad/s of a flip between the sprocket limits
        let b = c.sprocket_rate_bound(8.0, 0.1).unwrap();
        assert!(b > 8.0 * 0.45 / p.vehicle.r && b < 40.0, "{b}");
        // and a step beyond the design step holds a command that would flip
        let mut c = controller();
        let fb = PlanarState { twist: Twist { v: 8.0, ..Twist::default() }, ..PlanarState::default() };
        let mut out = c.evaluate(0.0, &fb);
        out.left.sprocket_speed = 40.0;
        out.right.sprocket_speed = -40.0;
        let applied = Sample { t: 0.0, feedback: fb, out };
        let next = c.step_with_latency(&applied, &fb, 0.1, 0.0);
        let bound = |tw: f64| c.sprocket_rate_bound(tw, 0.1).unwrap();
        assert!((next.out.left.sprocket_speed - 40.0).abs() <= bound(20.0));
        assert!((next.out.right.sprocket_speed + 40.0).abs() <= bound(20.0));
        // without slip_max the slip range is unbounded: no bound
        let mut paper = controller();
        paper.options.slip_max = paper.options.slip_max.off();
        assert_eq!(paper.sprocket_rate_bound(1.0, 1e-3), None);
    }

    #[test]
    fn predicted_feedback_is_the_kinematics_to_third_order() {
        let c = controller();
        let fb = PlanarState {
            pose: Pose { x: 1.0, y: -2.0, theta: 0.3 },
            twist: Twist { v: 7.8, v_lat: 1.6, omega: -0.8 },
        };
        // (commanded accelerations, m/s2 and rad/s2): cruising, braking in a tightening turn
        for acc in [[0.0, 0.0], [-2.0, -1.5]] {
            let applied = ControlOutput { track_accel: acc, ..ControlOutput::default() };
            let error = |h: f64| {
                let (p, e) = (c.predict_feedback(&fb, &applied, h), exact(&fb, acc, h));
                assert!(
                    (p.twist.v - e.twist.v).abs() < 1e-12
                        && (p.twist.omega - e.twist.omega).abs() < 1e-12
                        && p.twist.v_lat == e.twist.v_lat
                );
                (p.pose.x - e.pose.x).hypot(p.pose.y - e.pose.y) + 10.0 * (p.pose.theta - e.pose.theta).abs()
            };
            // a 10 ms step at 8 m/s turning at 0.8 rad/s: chord against arc, v h (omega h)^2 / 24
            let (e1, e2) = (error(1e-2), error(5e-3));
            assert!(e1 < 1e-5, "{acc:?}: pose error {e1} over 10 ms");
            // third order: halving the step divides the error by 8
            assert!(e2 < e1 / 6.0 || e1 < 1e-13, "{acc:?}: {e1} -> {e2}");
        }
    }

    #[test]
    fn the_deficit_observer_learns_within_the_design_step_only() {
        // A yaw rate that falls short of what the law promised, sample after sample.
        let run = |h: f64| {
            let mut c = controller();
            let mut fb = PlanarState { pose: Pose { x: -1.0, y: -2.0, theta: 0.0 }, ..PlanarState::default() };
            fb.twist = Twist { v: 8.0, v_lat: 0.0, omega: -0.8 };
            let mut applied = Sample { t: 0.0, feedback: fb, out: c.evaluate(0.0, &fb) };
            for _ in 0..20 {
                applied = c.step_with_latency(&applied, &fb, h, 0.0);
                fb.twist.omega += 0.5 * h; // the vehicle turns more slowly than promised
            }
            (c.largest_design_step(), c.state.deficit.deficit)
        };
        let (h_max, _) = run(1e-3);
        assert!(h_max > 2e-3 && h_max < 0.05, "{h_max}");
        assert!(run(1e-3).1.abs() > 0.0, "learns at 1 ms");
        assert_eq!(run(0.05).1, 0.0, "nothing beyond the design step");
    }

    #[test]
    fn a_step_with_latency_evaluates_the_law_at_the_predicted_feedback_of_the_next_sample() {
        let mut c = controller();
        let fb0 = PlanarState { pose: Pose { x: -1.0, y: -2.0, theta: 0.0 }, ..PlanarState::default() };
        let applied = Sample { t: 0.0, feedback: fb0, out: c.evaluate(0.0, &fb0) };
        let fb = PlanarState { twist: Twist { v: 0.01, ..fb0.twist }, ..fb0 };
        let mut reference = c.clone();
        let next = c.step_with_latency(&applied, &fb, 1e-3, 0.0);
        reference.advance(1e-3, &fb0, &applied.out);
        let predicted = reference.predict_feedback(&fb, &applied.out, 1e-3);
        assert_eq!(next.t, 1e-3);
        assert_eq!(next.feedback, predicted);
        assert_eq!(next.out, reference.evaluate(1e-3, &predicted));
        assert_eq!(c.state.before, Some(ActedRate::limited(&applied.out)), "the rate that acted is kept");
        reference.state.before = c.state.before;
        // The deficit observer holds its first measurement and the output acting: nothing learnt.
        assert_eq!(c.state.deficit.deficit, 0.0);
        reference.state.deficit = c.state.deficit;
        assert_eq!(c.state, reference.state, "the memory advanced over the applied sample");
    }

    #[test]
    fn a_state_older_than_the_sample_is_carried_over_its_age_with_the_output_that_acted_then() {
        let h = 1e-2;
        let fb0 = PlanarState { pose: Pose { x: -1.0, y: -2.0, theta: 0.0 }, ..PlanarState::default() };
        let fb1 = PlanarState { twist: Twist { v: 0.05, omega: -0.01, ..fb0.twist }, ..fb0 };
        let fb2 = PlanarState { twist: Twist { v: 0.12, omega: -0.03, ..fb0.twist }, ..fb0 };
        // (age of fb2; how the state fb2 is carried before the sample's own prediction)
        for age in [0.0, h, 0.5 * h] {
            let mut c = controller();
            let first = Sample { t: 0.0, feedback: fb0, out: c.evaluate(0.0, &fb0) };
            let second = c.step_with_latency(&first, &fb1, h, age);
            let mut reference = c.clone();
            let third = c.step_with_latency(&second, &fb2, h, age);
            reference.advance(h, &second.feedback, &second.out);
            let (carried, acting) = if age > 0.0 {
                let carried = reference.carry(&fb2, ActedRate::limited(&first.out), age);
                (carried, ActedRate::limited(&second.out))
            } else {
                (fb2, ActedRate::commanded(&second.out))
            };
            let predicted = reference.carry(&carried, acting, h);
            assert_eq!(third.feedback, predicted, "age {age}");
            if age > 0.0 {
                // the older state is carried forward: the speed it reached under the first output
                assert!(third.feedback.twist.v != reference.predict_feedback(&fb2, &second.out, h).twist.v);
            }
        }
    }

    #[test]
    fn a_new_ground_is_the_controller_built_on_it_and_the_same_ground_changes_nothing() {
        let mut c = controller();
        let before = c.clone();
        c.set_lateral_friction(c.model.terrain.mu_t);
        assert_eq!(c, before);
        for mu_t in [0.55, 0.7, 0.96] {
            c.set_lateral_friction(mu_t);
            let mut model = PlantParams::default();
            model.terrain.mu_t = mu_t;
            let built = Controller::new(model, c.gains, c.options, c.reference.clone());
            assert_eq!(c, built, "mu_t {mu_t}");
        }
        // less friction, a nearer right-half-plane zero: lower gains
        let (mut low, mut high) = (controller(), controller());
        low.set_lateral_friction(0.6);
        high.set_lateral_friction(1.0);
        assert!(low.effective_gains.k_theta < high.effective_gains.k_theta);
    }

    #[test]
    fn the_reference_yields_where_the_ground_cannot_carry_its_turn() {
        // the paper's turn (6.4 m/s^2) on 0.6 (0.9 mu_t g = 5.3 m/s^2): the pace falls to
        // sqrt(5.3 / 6.4) at 1/8 per second (1 m/s^2 at 8 m/s), and the memory says where
        let mut c = controller();
        c.set_lateral_friction(0.6);
        let fb = PlanarState::default();
        let want = (0.9 * 0.6 * 9.81 / 6.4f64).sqrt();
        let first = c.evaluate(0.0, &fb);
        assert!(first.speed_limited && (first.pace.pace - want).abs() < 1e-12, "starts at the ground's pace");
        let (mut t, mut out) = (0.0, first);
        for _ in 0..1000 {
            c.advance(1e-3, &fb, &out);
            t += 1e-3;
            out = c.evaluate(t, &fb);
        }
        assert!((out.pace.pace - want).abs() < 1e-12 && out.speed_limited);
        assert!((out.pace.ref_time - want * t).abs() < 1e-9, "{} against {}", out.pace.ref_time, want * t);
        assert!((out.reference.v - want * 8.0).abs() < 1e-12);
        // the ground comes back: the pace rises at most 1/8 per second, beyond 1 to make up the lag
        c.set_lateral_friction(0.8);
        for _ in 0..3000 {
            c.advance(1e-3, &fb, &out);
            t += 1e-3;
            out = c.evaluate(t, &fb);
        }
        assert!(out.pace.pace > 1.0 && out.pace.pace <= 1.1 + 1e-12, "catching up: {}", out.pace.pace);
        assert!(!out.speed_limited);
    }
}
