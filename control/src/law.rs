//! The tracking law as pure functions: pose error (eq. 36) and its rate
//! (eq. 37), the Kanayama kinematic command (eq. 38) and its rate (eq. 39),
//! the reduced dynamic model (eq. 31) and the modified PID computed-torque
//! law (eq. 42) with its Lyapunov function (eq. 44).
//!
//! Twists are homogeneous (docs/model.md §2): `[v, L omega]`, both in m/s, with
//! `L = sqrt(I/m)` the radius of gyration and `v` the body-frame forward
//! velocity of C (the `v` for which eq. 19 holds).

use crate::reference::RefSample;
use nalgebra::{Matrix2, Vector2};
use serde::{Deserialize, Serialize};
use vehicle::friction::{lateral_friction, longitudinal_resistance};
use vehicle::{PlanarState, PlantParams};

/// The gains of eqs. (38) and (42); defaults are the paper's (section 4).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Gains {
    pub k_x: f64,
    pub k_y: f64,
    pub k_theta: f64,
    pub k_p: f64,
    pub k_i: f64,
    pub k_d: f64,
}

impl Default for Gains {
    fn default() -> Self {
        Gains { k_x: 12.0, k_y: 6.3, k_theta: 3.3, k_p: 36.0, k_i: 30.0, k_d: 16.0 }
    }
}

/// Rates of the fed-back twist `(v', v_lat', omega')`, estimated by the caller.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TwistRate {
    pub v_dot: f64,
    pub v_lat_dot: f64,
    pub omega_dot: f64,
}

/// `a` wrapped into (-pi, pi].
pub fn wrap_angle(a: f64) -> f64 {
    let w = a.sin().atan2(a.cos());
    if w == -std::f64::consts::PI {
        std::f64::consts::PI
    } else {
        w
    }
}

/// Slip angle of eq. (1a) as the controller uses it:
/// `alpha = atan(v_lat / sqrt(v^2 + v_alpha^2))`. It is `atan(v_lat / v)`
/// when moving (`|v| >> v_alpha`), but stays small and smooth at standstill,
/// where the direction of a vanishing velocity means nothing and would
/// otherwise swing the slip-corrected heading `beta` by up to 90 degrees.
pub fn slip_angle(v: f64, v_lat: f64, v_alpha: f64) -> f64 {
    (v_lat / (v * v + v_alpha * v_alpha).sqrt()).atan()
}

/// Time derivative of [`slip_angle`] from the twist and its rate, rad/s.
pub fn slip_angle_rate(v: f64, v_lat: f64, v_alpha: f64, rate: &TwistRate) -> f64 {
    let n2 = v * v + v_alpha * v_alpha;
    if n2 == 0.0 {
        return 0.0;
    }
    let n = n2.sqrt();
    let s = v_lat / n;
    let s_dot = rate.v_lat_dot / n - v_lat * v * rate.v_dot / (n2 * n);
    s_dot / (1.0 + s * s)
}

/// Floor of `omega^2` in the instantaneous-centre offset, (rad/s)^2.
const OMEGA_EPS2: f64 = 1e-12;

/// Instantaneous-centre offset `u = -v_lat / omega` (eq. 13), regularised at
/// `omega = 0` and limited to the footprint `|u| <= l/2`, where the reduced
/// model (31) and the friction closed forms hold; and its rate.
pub fn icr_offset_and_rate(v_lat: f64, omega: f64, rate: &TwistRate, half_length: f64) -> (f64, f64) {
    let d = omega * omega + OMEGA_EPS2;
    let u = -v_lat * omega / d;
    if u.abs() >= half_length {
        return (u.clamp(-half_length, half_length), 0.0);
    }
    let u_dot =
        -(rate.v_lat_dot * omega + v_lat * rate.omega_dot) / d + v_lat * omega * 2.0 * omega * rate.omega_dot / (d * d);
    (u, u_dot)
}

/// The right-half-plane zero of the course response, rad/s.
///
/// Linearise the lateral dynamics `m (v_lat' + omega v) = F_y` with the
/// footprint friction `F_y = -2 mu_t W v_lat / (l |omega|)` (eq. 25 with
/// `u = -v_lat/omega`) about a steady turn. A change of yaw rate `dw` moves
/// the direction of C's velocity, `beta = theta + alpha`, as
/// `d(beta') = (a - s)/(a + s) dw` with `a = 2 mu_t g / (l |omega|)`: at first
/// the vehicle slides outwards and its course turns the wrong way. A loop
/// that steers the course (the kinematic law 38) must stay well below `a`
/// (about 3.9 rad/s in the paper's 8 m/s, 10 m turn; 31 rad/s at 1 m/s).
pub fn course_response_zero(p: &PlantParams, omega: f64) -> f64 {
    2.0 * p.terrain.mu_t * p.terrain.g / (p.vehicle.l * omega.abs().max(1e-9))
}

/// Slip angle of the reference twist in a steady turn, and its rate, as
/// [`slip_angle`] computes it: the reference speed `v_r` is the speed along
/// the course, split as `v = v_r cos(alpha)`, `v_lat = v_r sin(alpha)`, where
/// the footprint friction of eq. (25) balances the centripetal force,
/// `m omega v = F_y`, at the instantaneous-centre offset (eq. 13)
/// `u = v |omega| l / (2 mu_t g)`, so `tan(alpha) = -omega |omega| l / (2 mu_t g)`
/// whatever the speed; with `|u|` held within the footprint's half length.
/// In the paper's turn (8 m/s, -0.8 rad/s) it is 0.201 rad.
pub fn reference_slip_angle(p: &PlantParams, r: &RefSample, v_alpha: f64) -> (f64, f64) {
    let (v, v_lat, rate) = steady_turn_split(p, r);
    (slip_angle(v, v_lat, v_alpha), slip_angle_rate(v, v_lat, v_alpha, &rate))
}

/// `c = l / (2 mu_t g)`, s^2: the steady slip of the footprint friction (eq. 25) is
/// `tan(alpha) = -c omega |omega|`, and `c |omega|` the lag of its lateral balance (the inverse of
/// [`course_response_zero`]).
pub fn slip_coefficient(p: &PlantParams) -> f64 {
    p.vehicle.l / (2.0 * p.terrain.mu_t * p.terrain.g)
}

/// `tan(alpha)` of the reference twist's steady turn and its rate: `-c omega |omega|`.
fn steady_slip_tangent(p: &PlantParams, r: &RefSample) -> (f64, f64) {
    let c = slip_coefficient(p);
    (-r.omega * r.omega.abs() * c, -2.0 * r.omega.abs() * r.omega_dot * c)
}

/// The reference twist split as in a steady turn (see [`reference_slip_angle`]): `(v, v_lat)`
/// and their rates.
fn steady_turn_split(p: &PlantParams, r: &RefSample) -> (f64, f64, TwistRate) {
    let (tan, tan_dot) = steady_slip_tangent(p, r);
    let secant = (1.0 + tan * tan).sqrt();
    let (cos, sin) = (1.0 / secant, tan / secant);
    let angle_dot = tan_dot / (1.0 + tan * tan);
    let v = r.v * cos;
    let v_dot = r.v_dot * cos - r.v * sin * angle_dot;
    let (mut v_lat, mut v_lat_dot) = (r.v * sin, r.v_dot * sin + r.v * cos * angle_dot);
    let u_max = 0.5 * p.vehicle.l;
    if v_lat.abs() > u_max * r.omega.abs() {
        let u = u_max.copysign(v);
        (v_lat, v_lat_dot) = (-r.omega * u, -r.omega_dot * u);
    }
    (v, v_lat, TwistRate { v_dot, v_lat_dot, omega_dot: r.omega_dot })
}

/// Slip angle of the reference twist in a steady turn, and its rate, as the course sees it:
/// `alpha = atan(v_lat / |v|)` of [`reference_slip_angle`]'s split, not faded towards
/// standstill by `v_alpha` (the reference's speed is known; the fade is for a measured
/// velocity), so `tan(alpha) = -omega |omega| l / (2 mu_t g)` at any speed (at zero speed its
/// limit), but where `|u|` is held within the footprint's half length as there.
pub fn reference_course_slip_angle(p: &PlantParams, r: &RefSample) -> (f64, f64) {
    if r.v == 0.0 {
        // the limit as the speed vanishes: the free turn's angle
        let (tan, tan_dot) = steady_slip_tangent(p, r);
        return (tan.atan(), tan_dot / (1.0 + tan * tan));
    }
    let (v, v_lat, rate) = steady_turn_split(p, r);
    (slip_angle(v, v_lat, 0.0), slip_angle_rate(v, v_lat, 0.0, &rate))
}

/// How far the slip angle of a vehicle whose course follows a turn of changing rate departs
/// from the steady one, and the rate of that departure: `(delta, delta')`, rad and rad/s.
///
/// On the footprint friction's linear range (eq. 25 with `u = -v_lat / omega`, small slip
/// angles, constant speed) the lateral balance `m (v_lat' + omega v) = F_y` of a vehicle whose
/// course `theta + alpha` turns at the reference's rate `omega_r` is algebraic: `alpha =
/// -c omega_r |omega|`, `c = l / (2 mu_t g)`, at the yaw rate `omega = omega_r - alpha'`. So
/// `alpha' = omega_r + alpha / (c |omega_r|)`, and with `alpha = alpha_s + delta`, `alpha_s =
/// -c omega_r |omega_r|` the steady slip of [`reference_slip_angle`],
/// `delta' = delta / (c |omega_r|) - alpha_s'`. Forward in time that equation is unstable (it is
/// the inverse of the course response, whose zero [`course_response_zero`] lies in the right
/// half-plane); its one bounded solution looks ahead, and is integrated here backwards from
/// `horizon` s ahead (where `delta` is taken at its quasi-steady value `c |omega_r| alpha_s'`;
/// what it misses there weighs about `exp(-horizon / (c |omega_r|))`) over `nodes` intervals
/// that widen quadratically (the rate at the start needs the finest), on each the rate
/// `omega_ahead` at its ends (`omega_ahead(sigma)`, the reference's yaw rate `sigma` s ahead,
/// rad/s) and the exact solution for a constant lag `c |omega_r|` and a constant `alpha_s'`
/// (`c` is [`slip_coefficient`]). A turn of constant rate gives `(0, 0)` exactly, and so does
/// `omega_ahead(0) = 0`; on a ramp `omega_r = k t` the solution is
/// `delta = -2 c^2 k^3 t^2 / (1 - 2 c k)`.
pub fn slip_angle_lead(c: f64, omega_ahead: impl Fn(f64) -> f64, horizon: f64, nodes: usize) -> (f64, f64) {
    // where the reference does not turn the balance gives alpha = 0 whatever lies ahead (and
    // alpha_s = 0, alpha' = 0): no departure, and no work on a path's straight edges
    if horizon.is_nan() || horizon <= 0.0 || nodes == 0 || omega_ahead(0.0) == 0.0 {
        return (0.0, 0.0);
    }
    let steady = |w: f64| -c * w * w.abs();
    let node = |k: usize| horizon * (k as f64 / nodes as f64).powi(2);
    let (mut delta, mut w_end) = (0.0, omega_ahead(horizon));
    for k in (0..nodes).rev() {
        let dt = node(k + 1) - node(k);
        let w = omega_ahead(node(k));
        // on [k dt, (k + 1) dt]: delta' = delta / lag - forcing, forcing * lag the particular solution
        let forcing = (steady(w_end) - steady(w)) / dt;
        let lag = c * 0.5 * (w.abs() + w_end.abs());
        if k == nodes - 1 {
            // at the horizon, delta's quasi-steady value (delta' small against delta / lag)
            delta = forcing * lag;
        }
        let decay = if lag > 0.0 { (-dt / lag).exp() } else { 0.0 };
        let departure = (delta - forcing * lag) * decay;
        if k == 0 {
            let rate = if lag > 0.0 { departure / lag } else { 0.0 };
            return (forcing * lag + departure, rate);
        }
        delta = forcing * lag + departure;
        w_end = w;
    }
    unreachable!("nodes > 0")
}

/// How far below [`course_response_zero`] the kinematic loops stay.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct GainMargins {
    /// `v_r k_theta <= a / heading` (heading-loop crossover).
    pub heading: f64,
    /// `v_r sqrt(k_y) <= a / lateral` (lateral-error natural frequency).
    pub lateral: f64,
    /// `v_r k_theta <= a(omega_c) / yaw` even at the largest yaw-rate command
    /// (see [`yaw_rate_cap`]).
    pub yaw: f64,
}

impl Default for GainMargins {
    fn default() -> Self {
        GainMargins { heading: 1.5, lateral: 2.8, yaw: 1.0 }
    }
}

/// The kinematic gains of eq. (38) limited so that, for a reference at speed
/// `v_r` turning at up to `omega_r`, the course loops stay below the
/// right-half-plane zero; gains already below the limits are kept.
pub fn slip_limited_gains(g: &Gains, p: &PlantParams, v_r: f64, omega_r: f64, m: &GainMargins) -> Gains {
    let a = course_response_zero(p, omega_r);
    let v = v_r.abs().max(1e-9);
    Gains { k_theta: g.k_theta.min(a / (m.heading * v)), k_y: g.k_y.min((a / (m.lateral * v)).powi(2)), ..*g }
}

/// Pose error in the body frame, eq. (36): `[e1, e2, e3]` with
/// `e3 = L (theta_r - beta)`, `beta = theta + alpha`, the heading difference
/// wrapped into (-pi, pi].
pub fn pose_error(r: &RefSample, fb: &PlanarState, alpha: f64, gyration: f64) -> [f64; 3] {
    let pose = &fb.pose;
    let (s, c) = pose.theta.sin_cos();
    let (dx, dy) = (r.x - pose.x, r.y - pose.y);
    [c * dx + s * dy, -s * dx + c * dy, gyration * wrap_angle(r.theta - (pose.theta + alpha))]
}

/// Rate of the pose error, eq. (37) written with the body-frame twist:
/// `e1' = omega e2 + v_r cos(theta_r - theta) - v`,
/// `e2' = -omega e1 + v_r sin(theta_r - theta) - v_lat`,
/// `e3' = L (omega_r - omega - alpha')`.
pub fn pose_error_rate(r: &RefSample, fb: &PlanarState, e: &[f64; 3], alpha_dot: f64, gyration: f64) -> [f64; 3] {
    let (d, tw) = (r.theta - fb.pose.theta, &fb.twist);
    [
        tw.omega * e[1] + r.v * d.cos() - tw.v,
        -tw.omega * e[0] + r.v * d.sin() - tw.v_lat,
        gyration * (r.omega - tw.omega - alpha_dot),
    ]
}

/// Kanayama's auxiliary twist command, eq. (38): `(v_c, omega_c)`.
pub fn kinematic_command(r: &RefSample, e: &[f64; 3], g: &Gains, gyration: f64) -> (f64, f64) {
    let a = e[2] / gyration;
    (r.v * a.cos() + g.k_x * e[0], r.omega + r.v * (g.k_y * e[1] + g.k_theta * a.sin()))
}

/// Time derivative of the command, eq. (39) (eq. 40 when the reference twist
/// is constant), from the analytic error rate: `(v_c', omega_c')`.
pub fn kinematic_command_rate(r: &RefSample, e: &[f64; 3], e_dot: &[f64; 3], g: &Gains, gyration: f64) -> (f64, f64) {
    let a = e[2] / gyration;
    let (s, c) = a.sin_cos();
    (
        r.v_dot * c - r.v * s * e_dot[2] / gyration + g.k_x * e_dot[0],
        r.omega_dot
            + r.v_dot * (g.k_y * e[1] + g.k_theta * s)
            + r.v * (g.k_y * e_dot[1] + g.k_theta * c * e_dot[2] / gyration),
    )
}

/// What the course-speed feedforward adds to eq. (38)'s `v_c` and to its rate: `v_r cos(e3/L)`
/// becomes `v_r cos(e3/L) cos(alpha)`, the body-frame forward speed that moves C at `v_r` along
/// a course sliding at the slip angle `alpha` (see `Options::course_speed` in the controller).
pub fn course_speed_correction(
    r: &RefSample,
    e: &[f64; 3],
    e_dot: &[f64; 3],
    alpha: f64,
    alpha_dot: f64,
    gyration: f64,
) -> (f64, f64) {
    let (s, c) = (e[2] / gyration).sin_cos();
    let (sa, ca) = alpha.sin_cos();
    let feed = r.v * c;
    let feed_dot = r.v_dot * c - r.v * s * e_dot[2] / gyration;
    (feed * (ca - 1.0), feed_dot * (ca - 1.0) - feed * sa * alpha_dot)
}

/// The reduced model of eq. (31) at one state: `M~ v' + C~ v + f~1 + f~2 = B~ tau`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ReducedModel {
    /// `m diag(1, 1 + u^2/L^2)`.
    pub mass: Matrix2<f64>,
    /// `m [[0, u omega/L], [-u omega/L, u u'/L^2]]`.
    pub coriolis: Matrix2<f64>,
    /// `[[1, 1], [b/2L, -b/2L]]`.
    pub input: Matrix2<f64>,
    /// Longitudinal resistances `[R_l + R_r, (R_l - R_r) b/2L]` (eq. 24, each opposing its track).
    pub f1: Vector2<f64>,
    /// Lateral friction about the instantaneous centre `[0, (u F_y - M_z)/L]`: for
    /// `|u| < l/2`, `sgn(omega) mu_t W (u^2 + l^2/4)/(L l)` (docs/model.md §4).
    pub f2: Vector2<f64>,
    /// The instantaneous-centre offset it was built with, m.
    pub u: f64,
    /// Radius of gyration `L`, m.
    pub gyration: f64,
}

/// Eq. (31) at the fed-back twist `(v, omega)` with instantaneous-centre
/// offset `u` and its rate `u_dot`, for the controller's own parameters.
pub fn reduced_model(p: &PlantParams, v: f64, omega: f64, u: f64, u_dot: f64) -> ReducedModel {
    let m = p.vehicle.m;
    let big_l = p.gyration_length();
    let half_b = p.vehicle.b / 2.0;
    let w = p.weight();
    let (v_l, v_r) = (v + half_b * omega, v - half_b * omega);
    let r_l = longitudinal_resistance(v_l, p.terrain.mu_l, w, p.reg.v_fric);
    let r_r = longitudinal_resistance(v_r, p.terrain.mu_l, w, p.reg.v_fric);
    // Lateral slip velocity of C implied by the constraint (13).
    let (f_y, m_z) = lateral_friction(-u * omega, omega, p.vehicle.l, p.terrain.mu_t, w, p.reg.v_fric);
    ReducedModel {
        mass: Matrix2::new(m, 0.0, 0.0, m * (1.0 + u * u / (big_l * big_l))),
        coriolis: Matrix2::new(0.0, m * u * omega / big_l, -m * u * omega / big_l, m * u * u_dot / (big_l * big_l)),
        input: Matrix2::new(1.0, 1.0, half_b / big_l, -half_b / big_l),
        f1: Vector2::new(r_l + r_r, (r_l - r_r) * half_b / big_l),
        f2: Vector2::new(0.0, (u * f_y - m_z) / big_l),
        u,
        gyration: big_l,
    }
}

/// `a x`, each row summed left to right (`a00 x0 + a01 x1`): the evaluation order the law's results
/// are reproduced with, bit for bit.
pub fn mat_vec(a: &Matrix2<f64>, x: &Vector2<f64>) -> Vector2<f64> {
    Vector2::new(a[(0, 0)] * x[0] + a[(0, 1)] * x[1], a[(1, 0)] * x[0] + a[(1, 1)] * x[1])
}

/// The modified PID computed-torque law, eq. (42): the generalized force
/// `B~ tau = M~(v_c' + k_p e_v) + C~ v_c + f~1 + f~2 + k_p e_v + k_i int(e_v) + k_d e_v'`.
pub fn computed_torque(
    model: &ReducedModel,
    v_c: &Vector2<f64>,
    v_c_dot: &Vector2<f64>,
    e_v: &Vector2<f64>,
    e_v_int: &Vector2<f64>,
    e_v_dot: &Vector2<f64>,
    g: &Gains,
) -> Vector2<f64> {
    let accel = v_c_dot + e_v * g.k_p;
    let inertial = mat_vec(&model.mass, &accel);
    let coriolis = mat_vec(&model.coriolis, v_c);
    Vector2::from_fn(|k, _| {
        inertial[k] + coriolis[k] + model.f1[k] + model.f2[k] + g.k_p * e_v[k] + g.k_i * e_v_int[k] + g.k_d * e_v_dot[k]
    })
}

/// The track forces `tau = [F_l, F_r]` with `B~ tau = w`: `B~` is constant
/// and invertible, `F_l = (w1 + (2L/b) w2)/2`, `F_r = (w1 - (2L/b) w2)/2`.
pub fn track_forces(model: &ReducedModel, w: &Vector2<f64>) -> (f64, f64) {
    let lever = 1.0 / model.input[(1, 0)];
    ((w[0] + lever * w[1]) / 2.0, (w[0] - lever * w[1]) / 2.0)
}

/// The twist rate `(v', omega')` of `demanded` (m/s2, rad/s2) changed by the track-force changes
/// `delta_force` (N, left and right, what the limits took from the demanded forces) on the reduced
/// model (31): `M~^-1 B delta_force`, its yaw part divided by `L` (the model is homogeneous).
pub fn limited_track_accel(model: &ReducedModel, demanded: &[f64; 2], delta_force: [f64; 2]) -> [f64; 2] {
    let dw = mat_vec(&model.input, &Vector2::from(delta_force));
    [demanded[0] + dw[0] / model.mass[(0, 0)], demanded[1] + dw[1] / model.mass[(1, 1)] / model.gyration]
}

/// Lyapunov function of eq. (44):
/// `V = 1/2 e_v^T (M~ + k_d 1) e_v + 1/2 k_i |int(e_v)|^2`, J.
pub fn lyapunov(model: &ReducedModel, e_v: &Vector2<f64>, e_v_int: &Vector2<f64>, g: &Gains) -> f64 {
    let me = mat_vec(&model.mass, e_v);
    0.5 * (e_v[0] * (me[0] + g.k_d * e_v[0]) + e_v[1] * (me[1] + g.k_d * e_v[1]))
        + 0.5 * g.k_i * (e_v_int[0] * e_v_int[0] + e_v_int[1] * e_v_int[1])
}

/// The largest yaw-rate command for which the course loop with gain
/// `k_theta` at speed `v_r` stays below the right-half-plane zero of the
/// turn it makes: `a(omega) = 2 mu_t g / (l |omega|) >= yaw v_r k_theta`.
/// A transient that turns faster than the reference moves the zero down with
/// it; at 1 m/s with the paper's gains this caps the yaw rate at 0.8 rad/s.
pub fn yaw_rate_cap(g: &Gains, p: &PlantParams, v_r: f64, m: &GainMargins) -> f64 {
    2.0 * p.terrain.mu_t * p.terrain.g / (p.vehicle.l * m.yaw * v_r.abs().max(1e-9) * g.k_theta.max(1e-12))
}

#[cfg(test)]
mod tests {
    use super::*;
    use vehicle::{Pose, Twist};

    fn params() -> PlantParams {
        PlantParams::default()
    }

    #[test]
    fn reduced_model_friction_matches_the_corrected_closed_form() {
        // docs/model.md §4: f~2 = sgn(omega) mu_t W (u^2 + l^2/4) / (L l) for |u| < l/2,
        // resisting (positive for omega > 0) at u = 0 - not (3u^2 - l^2/4) as printed.
        let mut p = params();
        p.reg.v_fric = 1e-9;
        let (mu_t, w, l, big_l) = (p.terrain.mu_t, p.weight(), p.vehicle.l, p.gyration_length());
        for (omega, u) in [(0.8, 0.0), (0.8, 1.2), (0.8, -2.0), (-0.5, 0.7), (-2.0, -1.9)] {
            let model = reduced_model(&p, 5.0, omega, u, 0.0);
            let expected = omega.signum() * mu_t * w * (u * u + l * l / 4.0) / (big_l * l);
            assert!(
                (model.f2[1] - expected).abs() < 1e-6 * expected.abs(),
                "omega {omega}, u {u}: {} vs {expected}",
                model.f2[1]
            );
            assert_eq!(model.f2[0], 0.0);
        }
    }

    #[test]
    fn track_forces_invert_the_input_matrix() {
        let model = reduced_model(&params(), 3.0, 0.4, 0.5, 0.1);
        for w in [[1000.0, 0.0], [0.0, 500.0], [-2e4, 3e4]].map(Vector2::from) {
            let (f_l, f_r) = track_forces(&model, &w);
            let back = mat_vec(&model.input, &Vector2::new(f_l, f_r));
            let tol = 1e-12 * (1.0 + w[0].abs() + w[1].abs());
            assert!((back[0] - w[0]).abs() < tol && (back[1] - w[1]).abs() < tol, "{w:?} -> {back:?}");
        }
        // Positive generalized yaw force = left track pushes harder (sign convention).
        let (f_l, f_r) = track_forces(&model, &Vector2::new(0.0, 100.0));
        assert!(f_l > 0.0 && f_r < 0.0);
    }

    #[test]
    fn limited_track_accel_is_newton_on_the_force_taken_away() {
        // u = 0: the reduced model is the rigid body, m v' = F_l + F_r, I omega' = (F_l - F_r) b/2
        let p = params();
        let model = reduced_model(&p, 3.0, 0.4, 0.0, 0.0);
        let (m, inertia, b) = (p.vehicle.m, p.vehicle.inertia, p.vehicle.b);
        let demanded = [0.3, -0.2];
        // (force changes left, right; the change of v' and omega' Newton gives)
        let cases = [
            ([0.0, 0.0], [0.0, 0.0]),
            ([1000.0, 1000.0], [2000.0 / m, 0.0]),
            ([1000.0, -1000.0], [0.0, 1000.0 * b / inertia]),
            ([-500.0, 0.0], [-500.0 / m, -250.0 * b / inertia]),
        ];
        for (delta, want) in cases {
            let got = limited_track_accel(&model, &demanded, delta);
            for k in 0..2 {
                let err = got[k] - demanded[k] - want[k];
                assert!(err.abs() < 1e-12 * (1.0 + want[k].abs()), "{delta:?}: {got:?}, want change {want:?}");
            }
        }
        assert_eq!(limited_track_accel(&model, &demanded, [0.0, 0.0]), demanded);
    }

    #[test]
    fn mass_derivative_minus_twice_coriolis_is_skew_symmetric_along_a_trajectory() {
        // Eq. (32): d/dt M~ - 2 C~ is skew-symmetric. Along u(t) = 1.5 sin(t),
        // omega(t) = 0.8 cos(0.3 t), with d/dt M~ by central differences.
        let p = params();
        let u = |t: f64| 1.5 * t.sin();
        let u_dot = |t: f64| 1.5 * t.cos();
        let omega = |t: f64| 0.8 * (0.3 * t).cos();
        for t in [0.0, 0.4, 1.3, 2.9] {
            let h = 1e-6;
            let m_plus = reduced_model(&p, 5.0, omega(t + h), u(t + h), 0.0).mass;
            let m_minus = reduced_model(&p, 5.0, omega(t - h), u(t - h), 0.0).mass;
            let c = reduced_model(&p, 5.0, omega(t), u(t), u_dot(t)).coriolis;
            let d = (m_plus - m_minus) / (2.0 * h) - 2.0 * c;
            let scale = p.vehicle.m;
            for i in 0..2 {
                for j in 0..2 {
                    assert!((d[(i, j)] + d[(j, i)]).abs() < 1e-6 * scale, "t {t}: D = {d:?}");
                }
            }
            assert!(d[(0, 1)].abs() > 1e-3 * scale || omega(t) * u(t) == 0.0, "skew part present");
        }
    }

    #[test]
    fn pose_error_rate_is_the_derivative_of_the_pose_error() {
        // Move reference and vehicle along known motions; compare eq. (37) with
        // central differences of eq. (36).
        let big_l = 1.48;
        let reference = |t: f64| {
            // A circle that starts at (0, 1) heading 0.3 rad (eq. 35 integrated).
            let (v, w, th0) = (8.0, -0.8, 0.3);
            let th = th0 + w * t;
            let (x, y) = ((v / w) * (th.sin() - f64::sin(th0)), 1.0 - (v / w) * (th.cos() - f64::cos(th0)));
            RefSample { x, y, theta: th, v, omega: w, v_dot: 0.0, omega_dot: 0.0 }
        };
        let vehicle = |t: f64| {
            // Body twist (v, v_lat, omega) and its integral, with a slip angle that varies.
            let theta = 0.1 + 0.5 * t;
            let (v, v_lat) = (3.0 + t, -0.4 * t);
            PlanarState { pose: Pose { x: 2.0 * t, y: -t, theta }, twist: Twist { v, v_lat, omega: 0.5 } }
        };
        // Make the vehicle's pose consistent with its twist: x' = v cos - v_lat sin etc.
        // (build it by integrating the twist numerically on a fine grid).
        let n = 200_000;
        let t_end = 1.0;
        let dt = t_end / n as f64;
        let mut pose = (0.0, 0.0, 0.1);
        let mut samples = Vec::with_capacity(n + 1);
        for k in 0..=n {
            let t = k as f64 * dt;
            let f = vehicle(t);
            samples.push(PlanarState { pose: Pose { x: pose.0, y: pose.1, theta: pose.2 }, ..f });
            let (s, c) = pose.2.sin_cos();
            let tw = f.twist;
            pose.0 += dt * (tw.v * c - tw.v_lat * s);
            pose.1 += dt * (tw.v * s + tw.v_lat * c);
            pose.2 += dt * tw.omega;
        }
        let at = |k: usize| {
            let fb = samples[k];
            let alpha = slip_angle(fb.twist.v, fb.twist.v_lat, 0.3);
            pose_error(&reference(k as f64 * dt), &fb, alpha, big_l)
        };
        for k in [50_000usize, 100_000, 150_000] {
            let t = k as f64 * dt;
            let fb = samples[k];
            let rate = TwistRate { v_dot: 1.0, v_lat_dot: -0.4, omega_dot: 0.0 };
            let alpha_dot = slip_angle_rate(fb.twist.v, fb.twist.v_lat, 0.3, &rate);
            let e = at(k);
            let analytic = pose_error_rate(&reference(t), &fb, &e, alpha_dot, big_l);
            let (ep, em) = (at(k + 1), at(k - 1));
            for i in 0..3 {
                let numeric = (ep[i] - em[i]) / (2.0 * dt);
                assert!(
                    (numeric - analytic[i]).abs() < 1e-4 * (1.0 + analytic[i].abs()),
                    "e{} at t {t}: {numeric} vs {}",
                    i + 1,
                    analytic[i]
                );
            }
        }
    }

    #[test]
    fn kinematic_command_rate_is_the_derivative_of_the_command() {
        let g = Gains::default();
        let big_l = 1.48;
        let r = |t: f64| RefSample {
            x: 0.0,
            y: 0.0,
            theta: 0.0,
            v: 8.0 + 0.5 * t,
            omega: -0.8 + 0.1 * t,
            v_dot: 0.5,
            omega_dot: 0.1,
        };
        let e = |t: f64| [0.3 * t.sin(), 0.2 - 0.1 * t * t, 0.4 * (2.0 * t).cos()];
        let e_dot = |t: f64| [0.3 * t.cos(), -0.2 * t, -0.8 * (2.0 * t).sin()];
        for t in [0.1, 0.7, 1.9] {
            let h = 1e-6;
            let (vp, wp) = kinematic_command(&r(t + h), &e(t + h), &g, big_l);
            let (vm, wm) = kinematic_command(&r(t - h), &e(t - h), &g, big_l);
            let (dv, dw) = kinematic_command_rate(&r(t), &e(t), &e_dot(t), &g, big_l);
            assert!(((vp - vm) / (2.0 * h) - dv).abs() < 1e-6, "v_c' at {t}");
            assert!(((wp - wm) / (2.0 * h) - dw).abs() < 1e-6, "omega_c' at {t}");
        }
    }

    #[test]
    fn course_speed_correction_rate_is_its_derivative_and_it_vanishes_without_slip() {
        // e3 / L, v_r, alpha and their rates moving linearly in time
        let at = |t: f64| {
            let r = RefSample { v: 8.0 + 0.5 * t, v_dot: 0.5, ..RefSample::default() };
            let e = [0.0, 0.0, 2.0 * (0.1 - 0.3 * t)];
            let e_dot = [0.0, 0.0, 2.0 * -0.3];
            (r, e, e_dot, 0.2 + 0.4 * t, 0.4)
        };
        let h = 1e-6;
        for t in [0.0, 0.3, 1.0] {
            let (r, e, ed, a, ad) = at(t);
            let (_, rate) = course_speed_correction(&r, &e, &ed, a, ad, 2.0);
            let f = |t: f64| {
                let (r, e, ed, a, ad) = at(t);
                course_speed_correction(&r, &e, &ed, a, ad, 2.0).0
            };
            let numeric = (f(t + h) - f(t - h)) / (2.0 * h);
            assert!((rate - numeric).abs() < 1e-6, "{t}: {rate} vs {numeric}");
        }
        let (r, e, ed, _, _) = at(0.5);
        assert_eq!(course_speed_correction(&r, &e, &ed, 0.0, 0.0, 2.0), (0.0, 0.0));
        // 8 m/s sliding at 0.2 rad: the forward speed that keeps |v_C| = 8 m/s
        let (r, e, ed, _, _) = at(0.0);
        let (dv, _) = course_speed_correction(&r, &[0.0; 3], &ed, 0.2, 0.0, 2.0);
        assert!(((r.v + dv) / 0.2f64.cos() - r.v).abs() < 1e-12, "{dv} {e:?}");
    }

    #[test]
    fn reference_slip_angle_is_the_steady_footprint_balance() {
        let p = params();
        // l / (2 mu_t g) of the default vehicle and terrain, s^2
        let c = 5.0 / (2.0 * 0.8 * 9.81);
        // The steady turn at course speed v_r: tan(alpha) = -omega |omega| c, v = v_r cos(alpha),
        // v_lat = v_r sin(alpha), unless |v_lat / omega| would leave the footprint (l/2 = 2.5 m).
        let free = |v_r: f64, omega: f64| {
            let a = (-omega * omega.abs() * c).atan();
            (v_r * a.cos(), v_r * a.sin())
        };
        let cases = [
            (8.0, -0.8, free(8.0, -0.8)), // clockwise: C slides out to the left
            (8.0, 0.8, free(8.0, 0.8)),
            (1.0, -0.1, free(1.0, -0.1)),
            (-2.0, 0.5, free(-2.0, 0.5)),
            (8.0, -3.0, (8.0 * (-9.0 * c).atan().cos(), 3.0 * 2.5)), // at the footprint's end
            (8.0, 0.0, (8.0, 0.0)),
            (0.0, 0.5, (0.0, 0.0)),
        ];
        for (v_r, omega, (v, v_lat)) in cases {
            let r = RefSample { v: v_r, omega, ..Default::default() };
            let (alpha, alpha_dot) = reference_slip_angle(&p, &r, 0.3);
            let want = (v_lat / (v * v + 0.09f64).sqrt()).atan();
            assert!((alpha - want).abs() < 1e-12, "v_r {v_r} omega {omega}: {alpha} vs {want}");
            assert_eq!(alpha_dot, 0.0, "a constant reference twist has a constant slip angle");
        }
        // The paper's turn: 0.201 rad, as the plant's steady turn (atan(v_lat / v) = 0.2012 rad).
        let paper = RefSample { v: 8.0, omega: -0.8, ..Default::default() };
        assert!((reference_slip_angle(&p, &paper, 0.3).0 - 0.2010).abs() < 2e-4);
        // The rate is the derivative along a reference whose speed and yaw rate change.
        let at = |t: f64| RefSample {
            v: 2.0 + 0.5 * t,
            omega: -0.1 - 0.05 * t,
            v_dot: 0.5,
            omega_dot: -0.05,
            ..Default::default()
        };
        for t in [0.0, 1.0, 3.0] {
            let h = 1e-5;
            let numeric =
                (reference_slip_angle(&p, &at(t + h), 0.3).0 - reference_slip_angle(&p, &at(t - h), 0.3).0) / (2.0 * h);
            let analytic = reference_slip_angle(&p, &at(t), 0.3).1;
            assert!((numeric - analytic).abs() < 1e-8 * analytic.abs().max(1e-3), "t {t}: {numeric} vs {analytic}");
        }
    }

    #[test]
    fn gains_are_limited_only_where_sliding_makes_the_course_lag() {
        let p = params();
        let g = Gains::default();
        // The paper's turn: a = 2 0.8 9.81 / (5 0.8) = 3.924 rad/s.
        let a = course_response_zero(&p, -0.8);
        assert!((a - 3.924).abs() < 1e-9);
        let fast = slip_limited_gains(&g, &p, 8.0, -0.8, &GainMargins::default());
        // margins 1.5 and 2.8: k_theta = a / (1.5 * 8), k_y = (a / (2.8 * 8))^2
        assert!((fast.k_theta - a / 12.0).abs() < 1e-12 && (fast.k_y - (a / 22.4).powi(2)).abs() < 1e-12);
        assert_eq!((fast.k_x, fast.k_p, fast.k_i, fast.k_d), (g.k_x, g.k_p, g.k_i, g.k_d));
        // Tramming at 1 m/s on the same circle: the paper's gains stand.
        assert_eq!(slip_limited_gains(&g, &p, 1.0, -0.1, &GainMargins::default()), g);
        // A straight line never limits.
        assert_eq!(slip_limited_gains(&g, &p, 8.0, 0.0, &GainMargins::default()), g);
        // The yaw-rate cap keeps the zero above the heading loop at the cap:
        // a(cap) = yaw v_r k_theta.
        for (v_r, gains) in [(8.0, fast), (1.0, g)] {
            let cap = yaw_rate_cap(&gains, &p, v_r, &GainMargins::default());
            let a = course_response_zero(&p, cap);
            assert!((a - 1.0 * v_r * gains.k_theta).abs() < 1e-9 * a);
        }
        // 2 mu_t g / (l yaw v_r k_theta) = 15.696 / (5 * 1.0 * 1.0 * 3.3)
        assert!((yaw_rate_cap(&g, &p, 1.0, &GainMargins::default()) - 0.95127).abs() < 1e-4);
    }

    #[test]
    fn the_course_slip_angle_is_the_steady_one_without_the_fade() {
        let p = params();
        // (v_r, omega, v_dot, omega_dot): forwards, backwards, clockwise, at the footprint's end
        for (v_r, omega, v_dot, omega_dot) in [
            (1.0, 0.4, 0.0, 0.1),
            (8.0, -0.8, 0.5, 0.0),
            (-2.0, 0.5, 0.0, -0.2),
            (8.0, -3.0, 0.0, 0.0),
            (1.0, 0.0, 1.0, 0.16),
        ] {
            let r = RefSample { v: v_r, omega, v_dot, omega_dot, ..Default::default() };
            let (course, course_dot) = reference_course_slip_angle(&p, &r);
            let (faded, faded_dot) = reference_slip_angle(&p, &r, 1e-9);
            assert!(
                (course - faded).abs() < 1e-12 && (course_dot - faded_dot).abs() < 1e-12,
                "v_r {v_r} omega {omega}"
            );
        }
        // Off the footprint's end it does not depend on the speed, down to standstill (its limit).
        let at = |v: f64| {
            reference_course_slip_angle(&p, &RefSample { v, omega: 0.4, omega_dot: 0.1, ..Default::default() })
        };
        let (one, one_dot) = at(1.0);
        assert!((one - (-0.16f64 * 5.0 / (2.0 * 0.8 * 9.81)).atan()).abs() < 1e-12);
        for v in [8.0, 1e-9, 0.0] {
            assert!((at(v).0 - one).abs() < 1e-12 && (at(v).1 - one_dot).abs() < 1e-12, "v {v}");
        }
    }

    #[test]
    fn the_slip_angle_lead_is_the_bounded_solution_of_the_course_balance() {
        let c = 0.3;
        // A turn of constant rate: none, exactly.
        for w in [0.0, 0.4, -0.8] {
            assert_eq!(slip_angle_lead(c, |_| w, 2.0, 16), (0.0, 0.0));
        }
        // A ramp omega_r = k t: delta = -2 c^2 k^3 t^2 / (1 - 2 c |k|), delta' = -4 c^2 k^3 t / (...).
        for k in [0.2f64, -0.2, 0.5] {
            for t in [1.0, 2.0, 4.0] {
                let d: f64 = 1.0 - 2.0 * c * k.abs();
                let (want, want_rate) = (-2.0 * c * c * k.powi(3) * t * t / d, -4.0 * c * c * k.powi(3) * t / d);
                // 16 intervals over six lags ahead as the controller takes them, within 2 %; and
                // converging, refined and looking further (a ramp's lag grows without end)
                for (nodes, horizon, tol) in [(16, 6.0 * c * k.abs() * (t + 3.0), 2e-2), (1024, 30.0, 2e-4)] {
                    let (delta, rate) = slip_angle_lead(c, |s| k * (t + s), horizon, nodes);
                    assert!((delta - want).abs() < tol * want.abs(), "k {k} t {t} nodes {nodes}: {delta} vs {want}");
                    assert!((rate - want_rate).abs() < tol * want_rate.abs(), "k {k} t {t}: {rate} vs {want_rate}");
                }
            }
        }
        // Along a corner of the waypoint path's shape (omega_r = 0.4 sin^2(pi t / 3) over 3 s),
        // looking past its end (where the slip vanishes, so nothing is cut off): the rate returned
        // is the derivative of the departure, and alpha_s + delta solves
        // alpha' = omega_r + alpha / (c |omega_r|).
        let omega =
            |t: f64| if (0.0..3.0).contains(&t) { 0.4 * (std::f64::consts::PI * t / 3.0).sin().powi(2) } else { 0.0 };
        let exact = |t: f64| slip_angle_lead(c, |s| omega(t + s), 4.0, 1024);
        let steady = |t: f64| -c * omega(t) * omega(t).abs();
        let (h, peak_rate) = (1e-4, 0.02);
        for t in [0.5, 1.0, 1.5, 2.2, 2.8] {
            let numeric = (exact(t + h).0 - exact(t - h).0) / (2.0 * h);
            let (delta, rate) = exact(t);
            assert!((numeric - rate).abs() < 1e-3 * rate.abs().max(1e-3), "t {t}: {numeric} vs {rate}");
            let alpha_dot = (steady(t + h) - steady(t - h)) / (2.0 * h) + rate;
            let balance = omega(t) + (steady(t) + delta) / (c * omega(t).abs());
            assert!((alpha_dot - balance).abs() < 1e-3 * alpha_dot.abs(), "t {t}: {alpha_dot} vs {balance}");
            // the controller's 16 intervals over six lags at the peak rate: within 2 % of the
            // largest departure (5.8e-3 rad) and of the largest rate
            let (d16, r16) = slip_angle_lead(c, |s| omega(t + s), 6.0 * c * 0.4, 16);
            assert!((d16 - delta).abs() < 2e-2 * 5.8e-3 && (r16 - rate).abs() < 2e-2 * peak_rate, "t {t}");
        }
    }

    #[test]
    fn angles_wrap_into_the_half_open_interval() {
        for (a, w) in [
            (0.0, 0.0),
            (3.5, 3.5 - 2.0 * std::f64::consts::PI),
            (-std::f64::consts::PI, std::f64::consts::PI),
            (7.0, 7.0 - 2.0 * std::f64::consts::PI),
        ] {
            assert!((wrap_angle(a) - w).abs() < 1e-12, "{a}");
        }
    }
}
