//! The lateral loop of the paper's turn (docs/model.md §11), two ways.
//!
//! 1. The linearised course loop: with the kinematic law (38) about the steady turn, a perfect
//!    inner loop and the footprint friction of eq. (25), the lateral error obeys
//!    `s^3 + (a + (1 - 2 w) V_t) s^2 + (a V_t - V_y) s + a V_y = 0`, `a` the right-half-plane
//!    zero ([`course_response_zero`]), `V_t = v k_theta`, `V_y = v^2 k_y` and `w` the weight of
//!    the measured slip angle in the heading error. Its roots are computed here from the gains
//!    the law itself uses in the paper's turn ([`slip_limited_gains`] at the default margins) and
//!    compared with the poles §11 prints, for this design and for the 0.4.0 one.
//! 2. The simulated loop: the controller (engineered, perfect state feedback, one step of
//!    latency at 1 ms) and the vehicle crate's plant in the paper's turn; at 5 s a copy of the
//!    loop has the vehicle moved 5 cm outwards. The difference of the two runs' distances to
//!    the circle is the loop's answer to the offset (the same for 2 cm: linear); a fit of
//!    damped modes to it gives the decay rate and period that §11 compares with the linear
//!    model's.

use control::controller::{Controller, Options, Reference, Sample};
use control::law::{course_response_zero, reference_slip_angle, slip_angle, slip_limited_gains, GainMargins, Gains};
use control::reference::Circle;
use nalgebra::{Complex, Matrix3, Vector3};
use vehicle::{Drive, Plant, PlantParams, Pose, Tolerances, Twist};

/// The paper's turn: 8 m/s at -0.8 rad/s, the circle of radius 10 m about (0, -10).
const V_R: f64 = 8.0;
const OMEGA_R: f64 = -0.8;

/// Roots of `s^3 + c2 s^2 + c1 s + c0` (the eigenvalues of the companion matrix), the complex
/// pair first (positive imaginary part first), then the real root.
fn cubic_roots(c2: f64, c1: f64, c0: f64) -> [Complex<f64>; 3] {
    let companion = Matrix3::new(-c2, -c1, -c0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0);
    let mut r: Vec<Complex<f64>> = companion.complex_eigenvalues().iter().copied().collect();
    r.sort_by(|a, b| b.im.abs().total_cmp(&a.im.abs()).then(b.im.total_cmp(&a.im)));
    [r[0], r[1], r[2]]
}

/// The poles of the linearised lateral loop: the cubic of docs/model.md §11 for the plant's zero
/// `a`, the heading and lateral bandwidths `v_t`, `v_y` and the slip-angle weight `w`.
fn lateral_poles(a: f64, v_t: f64, v_y: f64, w: f64) -> [Complex<f64>; 3] {
    cubic_roots(a + (1.0 - 2.0 * w) * v_t, a * v_t - v_y, a * v_y)
}

/// Damping ratio of a complex pole.
fn damping(p: Complex<f64>) -> f64 {
    -p.re / p.norm()
}

/// `V_t`, `V_y` of the gains the law uses in the paper's turn at the given margins.
fn bandwidths(margins: &GainMargins) -> (f64, f64) {
    let g = slip_limited_gains(&Gains::default(), &PlantParams::default(), V_R, OMEGA_R, margins);
    (V_R * g.k_theta, V_R * V_R * g.k_y)
}

fn assert_pole(p: Complex<f64>, re: f64, im: f64, what: &str) {
    // the printed poles have two decimals
    assert!((p.re - re).abs() <= 0.006 && (p.im - im).abs() <= 0.006, "{what}: {p} printed as {re} + {im} j");
}

#[test]
fn the_linearised_lateral_loop_has_the_poles_model_md_prints() {
    let p = PlantParams::default();
    let a = course_response_zero(&p, OMEGA_R);
    assert!((a - 3.92).abs() < 0.005, "a = {a}");

    // This design: margins 1.5 and 2.8, w = 1/2.
    let (v_t, v_y) = bandwidths(&GainMargins::default());
    assert!((v_t - 2.62).abs() < 0.005 && (v_y - 1.96).abs() < 0.005, "V_t {v_t}, V_y {v_y}");
    let [c, _, real] = lateral_poles(a, v_t, v_y, 0.5);
    assert_pole(c, -1.11, 1.81, "w = 1/2, complex pole");
    assert_pole(real, -1.71, 0.0, "w = 1/2, real pole");
    assert!((damping(c) - 0.52).abs() < 0.005, "damping {}", damping(c));
    // the 3.5 s period
    assert!((2.0 * std::f64::consts::PI / c.im - 3.5).abs() < 0.05);
    // a 30 % lower (ground more slippery than the controller's model): the gains stay, the plant's zero moves
    let [c, _, _] = lateral_poles(0.7 * a, v_t, v_y, 0.5);
    assert!((damping(c) - 0.31).abs() < 0.005, "damping with a 30 % low: {}", damping(c));

    // The 0.4.0 design: margins 2.5 and 3.5, w = 1.
    let (v_t, v_y) = bandwidths(&GainMargins { heading: 2.5, lateral: 3.5, yaw: 1.0 });
    assert!((v_t - 1.57).abs() < 0.005 && (v_y - 1.26).abs() < 0.005, "0.4.0: V_t {v_t}, V_y {v_y}");
    let [c, _, real] = lateral_poles(a, v_t, v_y, 1.0);
    assert_pole(c, -0.48, 1.82, "0.4.0, complex pole");
    assert_pole(real, -1.39, 0.0, "0.4.0, real pole");
    assert!((damping(c) - 0.26).abs() < 0.005, "0.4.0 damping {}", damping(c));
    let [c, _, _] = lateral_poles(0.7 * a, v_t, v_y, 1.0);
    assert!((damping(c) - 0.01).abs() < 0.005, "0.4.0 damping with a 30 % low: {}", damping(c));
}

#[test]
fn with_the_measured_slip_angle_alone_no_gains_decay_faster_than_one_per_second() {
    // w = 1: the slowest root's decay rate, maximised over V_t in (0, a) (beyond, the s^2
    // coefficient a - V_t is negative) and sqrt(V_y) in (0, a): a grid, then grids shrunk about
    // the best point. §11: at best 1.02 1/s.
    let a = course_response_zero(&PlantParams::default(), OMEGA_R);
    let decay =
        |v_t: f64, v_y: f64| lateral_poles(a, v_t, v_y, 1.0).iter().map(|p| -p.re).fold(f64::INFINITY, f64::min);
    let n = 100;
    let (mut centre, mut span) = ([0.5 * a, 0.5 * a], [0.5 * a, 0.5 * a]);
    let mut best = (0.0, centre);
    for _ in 0..6 {
        for i in 0..=n {
            for j in 0..=n {
                let q = [i, j].map(|m| m as f64 / n as f64 * 2.0 - 1.0);
                let (v_t, root_v_y) = (centre[0] + span[0] * q[0], centre[1] + span[1] * q[1]);
                if v_t > 0.0 && v_t < a && root_v_y > 0.0 {
                    let d = decay(v_t, root_v_y * root_v_y);
                    if d > best.0 {
                        best = (d, [v_t, root_v_y]);
                    }
                }
            }
        }
        centre = best.1;
        span = span.map(|s| s * 0.1);
    }
    assert!((best.0 - 1.02).abs() < 0.005, "best decay with w = 1: {} 1/s at V_t, sqrt(V_y) = {:?}", best.0, best.1);
}

#[test]
fn the_reference_slip_angle_and_the_steady_offset_its_shortfall_leaves() {
    // §11: alpha_r is 0.201 rad in the paper's turn; the controller's slip angle, faded at
    // standstill by v_alpha, falls short of atan(v_lat / v) at 8 m/s, and the kinematic law's
    // steady state (k_y e2 + k_theta sin(e3 / L) = 0) turns that heading error into a lateral
    // offset of k_theta / k_y times it.
    let p = PlantParams::default();
    let circle = Circle { x0: 0.0, y0: 0.0, theta0: 0.0, v: V_R, omega: OMEGA_R };
    let v_alpha = Options::engineered().v_alpha;
    let (alpha_r, _) = reference_slip_angle(&p, &circle.sample(0.0), v_alpha);
    assert!((alpha_r - 0.201).abs() < 0.0005, "alpha_r {alpha_r}");
    // the footprint balance's slip angle, C at 8 m/s along its course
    let exact = (OMEGA_R * OMEGA_R * p.vehicle.l / (2.0 * p.terrain.mu_t * p.terrain.g)).atan();
    let (v, v_lat) = (V_R * exact.cos(), V_R * exact.sin());
    let shortfall = exact - slip_angle(v, v_lat, v_alpha);
    assert!((shortfall - 1.4e-4).abs() < 0.05e-4, "slip-angle shortfall {shortfall} rad");
    let g = slip_limited_gains(&Gains::default(), &p, V_R, OMEGA_R, &GainMargins::default());
    let lever = g.k_theta / g.k_y;
    assert!((lever - 10.7).abs() < 0.05, "k_theta / k_y = {lever} m");
    // 1.5 mm of the 1.8 mm the paper's turn ends with (`tracked-fmus study design`)
    assert!((lever * shortfall - 1.5e-3).abs() < 0.05e-3, "offset {} m", lever * shortfall);
}

/// The communication step, s.
const H: f64 = 1e-3;

/// The controller and the plant in the loop, perfect state feedback, stepped as a master does.
#[derive(Clone)]
struct Loop {
    controller: Controller,
    applied: Sample,
    plant: Plant,
    k: usize,
}

impl Loop {
    /// The paper's run: from (-1, -2, 0) at rest onto the circle, the FMUs' defaults.
    fn paper() -> Self {
        let circle = Circle { x0: 0.0, y0: 0.0, theta0: 0.0, v: V_R, omega: OMEGA_R };
        let controller =
            Controller::new(PlantParams::default(), Gains::default(), Options::engineered(), Reference::Circle(circle));
        let pose = Pose { x: -1.0, y: -2.0, theta: 0.0 };
        let plant = Plant::new(PlantParams::default(), Tolerances::default(), pose, Twist::default());
        let feedback = plant.outputs(&Drive::SprocketSpeeds { omega_l: 0.0, omega_r: 0.0 }).planar;
        let applied = Sample { t: 0.0, feedback, out: controller.evaluate(0.0, &feedback) };
        Loop { controller, applied, plant, k: 0 }
    }

    /// `n` steps; the signed distance of C to the circle (outwards positive) after each.
    fn run(&mut self, n: usize) -> Vec<f64> {
        (0..n)
            .map(|_| {
                let out = &self.applied.out;
                let drive =
                    Drive::SprocketSpeeds { omega_l: out.left.sprocket_speed, omega_r: out.right.sprocket_speed };
                let feedback = self.plant.outputs(&drive).planar;
                self.applied = self.controller.step_with_latency(&self.applied, &feedback, H, 0.0);
                self.plant.advance(&drive, H).expect("plant step");
                self.k += 1;
                self.distance()
            })
            .collect()
    }

    fn distance(&self) -> f64 {
        let p = self.plant.state.pose;
        p.x.hypot(p.y + V_R / OMEGA_R.abs()) - V_R / OMEGA_R.abs()
    }
}

/// Least-squares fit of `exp(-sigma t) (A cos(w t) + B sin(w t)) + C exp(-rho t)` to `(t, d)` for
/// given `(sigma, w, rho)`: the residual's sum of squares (the amplitudes are linear).
fn residual(t: &[f64], d: &[f64], sigma: f64, w: f64, rho: f64) -> f64 {
    let basis =
        |t: f64| Vector3::new((-sigma * t).exp() * (w * t).cos(), (-sigma * t).exp() * (w * t).sin(), (-rho * t).exp());
    let (mut ata, mut atb) = (Matrix3::zeros(), Vector3::zeros());
    for (&t, &d) in t.iter().zip(d) {
        let b = basis(t);
        ata += b * b.transpose();
        atb += b * d;
    }
    let Some(x) = ata.try_inverse().map(|inv| inv * atb) else { return f64::INFINITY };
    t.iter().zip(d).map(|(&t, &d)| (basis(t).dot(&x) - d).powi(2)).sum()
}

/// The `(sigma, w, rho)` of the best fit: a grid, then grids shrunk about the best point.
fn fit_modes(t: &[f64], d: &[f64]) -> (f64, f64, f64, f64) {
    let (mut centre, mut span) = ([1.5, 2.0, 2.5], [1.4, 1.5, 2.4]);
    let mut best = (f64::INFINITY, centre);
    for _ in 0..8 {
        let n = 12;
        for i in 0..=n {
            for j in 0..=n {
                for k in 0..=n {
                    let at = |c: f64, s: f64, m: usize| c + s * (2.0 * m as f64 / n as f64 - 1.0);
                    let q = [at(centre[0], span[0], i), at(centre[1], span[1], j), at(centre[2], span[2], k)];
                    if q.iter().any(|&v| v <= 0.0) {
                        continue;
                    }
                    let r = residual(t, d, q[0], q[1], q[2]);
                    if r < best.0 {
                        best = (r, q);
                    }
                }
            }
        }
        centre = best.1;
        span = span.map(|s| s * 0.4);
    }
    let total: f64 = d.iter().map(|d| d * d).sum();
    (best.1[0], best.1[1], best.1[2], (best.0 / total).sqrt())
}

/// The loop's answer to moving the vehicle `offset` metres outwards at 5 s of the paper's turn:
/// the difference of the distances to the circle, from 0.3 s on (past the fast modes of the inner
/// loops), every 10 ms; and the fitted `(sigma, w, rho, misfit)` of [`fit_modes`].
fn answer_to_offset(offset: f64) -> (f64, f64, f64, f64) {
    let mut base = Loop::paper();
    base.run(5000);
    let mut moved = base.clone();
    let pose = &mut moved.plant.state.pose;
    let radial = (pose.y + V_R / OMEGA_R.abs()).atan2(pose.x);
    (pose.x, pose.y) = (pose.x + offset * radial.cos(), pose.y + offset * radial.sin());
    let steps = 6000;
    let d: Vec<f64> = base.run(steps).iter().zip(moved.run(steps)).map(|(b, m)| m - b).collect();
    let (t, d): (Vec<f64>, Vec<f64>) = d
        .iter()
        .enumerate()
        .filter(|(k, _)| (k + 1) % 10 == 0 && k + 1 >= 300)
        .map(|(k, &d)| ((k + 1) as f64 * H, d))
        .unzip();
    fit_modes(&t, &d)
}

#[test]
fn the_simulated_loop_answers_a_lateral_offset_as_the_linear_model_predicts() {
    // The paper's run to 5 s (on its circle by then), then the same loop with the vehicle 5 cm outwards.
    let (sigma, w, rho, misfit) = answer_to_offset(0.05);
    let period = 2.0 * std::f64::consts::PI / w;
    eprintln!("simulated loop: decay {sigma:.3} 1/s, period {period:.3} s, real mode {rho:.3} 1/s, relative misfit {misfit:.4}");
    assert!(misfit < 0.05, "three modes do not describe the answer (relative misfit {misfit})");
    // The linear model: -1.11 +- 1.81 j (a 3.47 s period) and -1.71. It leaves out the inner
    // loops, the along-track error and the latency, so it is held to 30 % in the decay and 15 %
    // in the period; and the loop must decay faster than any gains could make it with the
    // measured slip angle alone (w = 1: at best 1.02 1/s, the test above), which is what the
    // weight 1/2 is for.
    assert!((sigma - 1.11).abs() < 0.3 * 1.11, "decay {sigma} 1/s against the linear model's 1.11");
    assert!(sigma > 1.02, "decay {sigma} 1/s: no faster than the w = 1 design could be");
    assert!((period - 3.47).abs() < 0.15 * 3.47, "period {period} s against the linear model's 3.47");
    assert!((rho - 1.71).abs() < 0.3 * 1.71, "real mode {rho} 1/s against the linear model's 1.71");
    // The answer is linear in the offset: 2 cm gives the same modes (to 2 %).
    let (sigma_2, w_2, rho_2, _) = answer_to_offset(0.02);
    eprintln!(
        "2 cm: decay {sigma_2:.3} 1/s, period {:.3} s, real mode {rho_2:.3} 1/s",
        2.0 * std::f64::consts::PI / w_2
    );
    for (a, b) in [(sigma, sigma_2), (w, w_2), (rho, rho_2)] {
        assert!((a - b).abs() < 0.02 * a, "5 cm {a}, 2 cm {b}");
    }
}
