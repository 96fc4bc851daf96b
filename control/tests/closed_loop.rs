//! The control law closed around the reduced model (eq. 31) as plant, in
//! continuous time (RK4, small steps), with the derivative term's implicit
//! equation solved exactly: the closed-loop twist error obeys eq. (43), the
//! Lyapunov function (44) never increases and falls at the rate of eq. (46);
//! and the full backstepping loop converges onto the paper's circle.

use control::law::*;
use control::reference::Circle;
use nalgebra::{Matrix2, Vector2};
use vehicle::{PlanarState, PlantParams, Pose, Twist};

type State = [f64; 7]; // x, y, theta, v, omega, int e_v (2)

/// The fed-back state of `y` (no lateral velocity).
fn feedback(y: &State) -> PlanarState {
    PlanarState { pose: Pose { x: y[0], y: y[1], theta: y[2] }, twist: Twist { v: y[3], v_lat: 0.0, omega: y[4] } }
}

fn inverse(a: &Matrix2<f64>) -> Matrix2<f64> {
    a.try_inverse().expect("invertible")
}

/// Closes eq. (42) around eq. (31) exactly: the law needs e_v' = v_c' - ups',
/// and ups' depends on the law's output. Both are linear, so solve
/// `(1 + k_d M^-1) w = A + k_d v_c' + k_d M^-1 (C ups + f)` for w = B tau,
/// then ups' = M^-1 (w - C ups - f).
fn closed_loop_rate(
    model: &ReducedModel,
    ups: &Vector2<f64>,
    command: &Vector2<f64>,
    command_dot: &Vector2<f64>,
    integral: &Vector2<f64>,
    g: &Gains,
) -> (Vector2<f64>, Vector2<f64>) {
    let e_v = command - ups;
    let a = computed_torque(model, command, command_dot, &e_v, integral, &Vector2::zeros(), g);
    let m_inv = inverse(&model.mass);
    let f = model.f1 + model.f2;
    let c_ups_f = model.coriolis * ups + f;
    let rhs = a + command_dot * g.k_d + m_inv * c_ups_f * g.k_d;
    let lhs = Matrix2::identity() + m_inv * g.k_d;
    let w = inverse(&lhs) * rhs;
    let ups_dot = m_inv * (w - c_ups_f);
    (ups_dot, e_v)
}

fn rk4(y: &State, dt: f64, f: &impl Fn(f64, &State) -> State, t: f64) -> State {
    let k1 = f(t, y);
    let mid = |k: &State, s: f64| -> State { std::array::from_fn(|i| y[i] + s * k[i]) };
    let k2 = f(t + dt / 2.0, &mid(&k1, dt / 2.0));
    let k3 = f(t + dt / 2.0, &mid(&k2, dt / 2.0));
    let k4 = f(t + dt, &mid(&k3, dt));
    std::array::from_fn(|i| y[i] + dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]))
}

/// A time-varying instantaneous-centre offset, inside the footprint.
fn u_of(t: f64) -> (f64, f64) {
    (0.8 * (0.5 * t).sin(), 0.4 * (0.5 * t).cos())
}

/// A smooth twist command with known derivative: homogeneous `[v_c, L omega_c]`.
fn command_of(t: f64, big_l: f64) -> (Vector2<f64>, Vector2<f64>) {
    (Vector2::new(5.0 + t.sin(), big_l * 0.5 * (0.7 * t).cos()), Vector2::new(t.cos(), -big_l * 0.35 * (0.7 * t).sin()))
}

#[test]
fn twist_error_obeys_eq_43_and_the_lyapunov_function_never_increases() {
    let p = PlantParams::default();
    let g = Gains::default();
    let big_l = p.gyration_length();
    let model_at = |t: f64, y: &State| {
        let (u, u_dot) = u_of(t);
        reduced_model(&p, y[3], y[4], u, u_dot)
    };
    let rate = |t: f64, y: &State| -> State {
        let model = model_at(t, y);
        let ups = Vector2::new(y[3], big_l * y[4]);
        let (command, command_dot) = command_of(t, big_l);
        let (ups_dot, e_v) = closed_loop_rate(&model, &ups, &command, &command_dot, &Vector2::new(y[5], y[6]), &g);
        [0.0, 0.0, y[4], ups_dot[0], ups_dot[1] / big_l, e_v[0], e_v[1]]
    };
    // Start with a large twist error: at rest, commanded 6 m/s and 0.5 rad/s.
    let mut y: State = [0.0; 7];
    let dt = 1e-4;
    let lyap = |t: f64, y: &State| {
        let (command, _) = command_of(t, big_l);
        let e_v = command - Vector2::new(y[3], big_l * y[4]);
        (lyapunov(&model_at(t, y), &e_v, &Vector2::new(y[5], y[6]), &g), e_v)
    };
    let (mut v_prev, _) = lyap(0.0, &y);
    let v0 = v_prev;
    let mut max_residual: f64 = 0.0;
    for k in 0..40_000 {
        let t = k as f64 * dt;
        // Eq. (43) at this instant: (M~ + k_d) e_v' + (C~ + k_p M~ + k_p) e_v + k_i int e_v = 0.
        let model = model_at(t, &y);
        let r = rate(t, &y);
        let (_, command_dot) = command_of(t, big_l);
        let (_, e_v) = lyap(t, &y);
        let e_v_dot = command_dot - Vector2::new(r[3], big_l * r[4]);
        let mk = model.mass + Matrix2::identity() * g.k_d;
        let ck = model.coriolis + model.mass * g.k_p + Matrix2::identity() * g.k_p;
        let a = mat_vec(&mk, &e_v_dot);
        let b = mat_vec(&ck, &e_v);
        for i in 0..2 {
            let residual = (a[i] + b[i] + g.k_i * y[5 + i]).abs() / (a[i].abs() + b[i].abs() + 1.0);
            max_residual = max_residual.max(residual);
        }
        // Eq. (46): V' = -e_v^T (k_p M~ + k_p) e_v <= 0.
        let expected_rate = -(e_v[0] * (g.k_p * model.mass[(0, 0)] + g.k_p) * e_v[0]
            + e_v[1] * (g.k_p * model.mass[(1, 1)] + g.k_p) * e_v[1]);
        y = rk4(&y, dt, &rate, t);
        let (v_now, _) = lyap(t + dt, &y);
        assert!(v_now <= v_prev * (1.0 + 1e-12) + 1e-12, "V grew at t = {t}: {v_prev} -> {v_now}");
        let numeric_rate = (v_now - v_prev) / dt;
        assert!(
            (numeric_rate - expected_rate).abs() <= 0.02 * expected_rate.abs() + 1e-6 * v0,
            "t = {t}: V' {numeric_rate} vs eq. 46 {expected_rate}"
        );
        v_prev = v_now;
    }
    assert!(max_residual < 1e-9, "eq. (43) residual {max_residual}");
    assert!(v_prev < 1e-4 * v0, "V fell from {v0} only to {v_prev}");
}

#[test]
fn backstepping_converges_onto_the_papers_circle() {
    // Unicycle case of the reduced model (u = 0, no sliding), where Kanayama's
    // kinematic law is known to be stable: from [-1, -2, 0] at rest onto the
    // circle of radius 10 m at 8 m/s, clockwise (omega_r = -0.8 rad/s).
    let mut p = PlantParams::default();
    p.reg.v_fric = 1e-3;
    let g = Gains::default();
    let big_l = p.gyration_length();
    let circle = Circle { x0: 0.0, y0: 0.0, theta0: 0.0, v: 8.0, omega: -0.8 };
    let rate = |t: f64, y: &State| -> State {
        let fb = feedback(y);
        let r = circle.sample(t);
        let e = pose_error(&r, &fb, 0.0, big_l);
        let e_dot = pose_error_rate(&r, &fb, &e, 0.0, big_l);
        let (v_c, omega_c) = kinematic_command(&r, &e, &g, big_l);
        let (v_c_dot, omega_c_dot) = kinematic_command_rate(&r, &e, &e_dot, &g, big_l);
        let model = reduced_model(&p, y[3], y[4], 0.0, 0.0);
        let (ups_dot, e_v) = closed_loop_rate(
            &model,
            &Vector2::new(y[3], big_l * y[4]),
            &Vector2::new(v_c, big_l * omega_c),
            &Vector2::new(v_c_dot, big_l * omega_c_dot),
            &Vector2::new(y[5], y[6]),
            &g,
        );
        let (s, c) = y[2].sin_cos();
        [y[3] * c, y[3] * s, y[4], ups_dot[0], ups_dot[1] / big_l, e_v[0], e_v[1]]
    };
    let mut y: State = [-1.0, -2.0, 0.0, 0.0, 0.0, 0.0, 0.0];
    let dt = 2e-5;
    let n = 500_000; // 10 s
    for k in 0..n {
        y = rk4(&y, dt, &rate, k as f64 * dt);
    }
    let t = n as f64 * dt;
    let r = circle.sample(t);
    let e = pose_error(&r, &feedback(&y), 0.0, big_l);
    assert!(e[0].abs() < 1e-3 && e[1].abs() < 1e-3 && e[2].abs() < 1e-3, "pose error at 10 s: {e:?}");
    let radius = (y[0].powi(2) + (y[1] + 10.0).powi(2)).sqrt();
    assert!((radius - 10.0).abs() < 1e-3, "distance from the circle's centre {radius}");
    assert!((y[3] - 8.0).abs() < 1e-3 && (y[4] + 0.8).abs() < 1e-3, "twist {} {}", y[3], y[4]);
}
