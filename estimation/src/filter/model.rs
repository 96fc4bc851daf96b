//! The process model of the filter and its propagation over a time interval.
//!
//! State `s = [x, y, theta, v, v_lat, omega, s_l, s_r, mu_t]`; the strapdown's body-frame
//! acceleration `a_C` and yaw acceleration are *inputs* (a mechanisation, as in an INS), the slips
//! are first-order Gauss-Markov processes and the ground's lateral friction coefficient a random
//! walk:
//!
//! ```text
//! x' = v cos(theta) - v_lat sin(theta)    v'     = a_Cx + omega v_lat
//! y' = v sin(theta) + v_lat cos(theta)    v_lat' = a_Cy - omega v
//! theta' = omega                          omega' = theta_ddot
//! s_l' = -s_l / tau + w_l                 s_r'   = -s_r / tau + w_r
//! mu_t' = w_mu
//! ```

use nalgebra::{SMatrix, SVector};

/// Dimension of the state.
pub const N: usize = 9;
pub type StateVec = SVector<f64, N>;
pub type StateMat = SMatrix<f64, N, N>;

pub const IX: usize = 0;
pub const IY: usize = 1;
pub const ITH: usize = 2;
pub const IV: usize = 3;
pub const IVL: usize = 4;
pub const IW: usize = 5;
/// Slip of the left and right track.
pub const IS: [usize; 2] = [6, 7];
/// Lateral friction coefficient of the ground, mu_t (the footprint friction of eq. 25).
pub const IMU: usize = 8;
/// The kinematic states `x .. omega` come first, then the `NX` states whose process is a decay or
/// a random walk (the slips, mu_t).
const NK: usize = 6;
const NX: usize = N - NK;

/// Longest internal propagation sub-step, s (a longer interval is subdivided).
pub const MAX_SUBSTEP: f64 = 0.005;
/// Most sub-steps one propagation may take: bounds the work of one call.
pub const MAX_SUBSTEPS: usize = 2000;

/// Longest interval one propagation accepts, s (`MAX_SUBSTEP * MAX_SUBSTEPS`).
pub fn max_interval() -> f64 {
    MAX_SUBSTEP * MAX_SUBSTEPS as f64
}

/// Strapdown inputs of the process model: `[a_Cx, a_Cy, theta_ddot]`.
pub type Inputs = [f64; 3];

/// Mean and covariance of the filter.
#[derive(Clone, Debug, PartialEq)]
pub struct Belief {
    pub s: StateVec,
    pub p: StateMat,
}

impl Belief {
    /// True when every number of the mean and covariance is finite.
    pub fn is_finite(&self) -> bool {
        self.s.iter().chain(self.p.iter()).all(|v| v.is_finite())
    }
}

/// Rate of the kinematic part (the slips are handled exactly, see [`propagate`]).
fn rate(s: &StateVec, u: &Inputs) -> StateVec {
    let (sn, c) = s[ITH].sin_cos();
    let (v, vl, w) = (s[IV], s[IVL], s[IW]);
    let mut d = StateVec::zeros();
    d[IX] = v * c - vl * sn;
    d[IY] = v * sn + vl * c;
    d[ITH] = w;
    d[IV] = u[0] + w * vl;
    d[IVL] = u[1] - w * v;
    d[IW] = u[2];
    d
}

/// Jacobian of [`rate`] with respect to the kinematic states `x .. omega` (the rates of those depend
/// on nothing else; the slips and mu_t are handled apart, see [`propagate`]).
fn kinematic_jacobian(s: &StateVec) -> SMatrix<f64, NK, NK> {
    let (sn, c) = s[ITH].sin_cos();
    let (v, vl, w) = (s[IV], s[IVL], s[IW]);
    let mut f = SMatrix::<f64, NK, NK>::zeros();
    f[(IX, ITH)] = -v * sn - vl * c;
    f[(IX, IV)] = c;
    f[(IX, IVL)] = -sn;
    f[(IY, ITH)] = v * c - vl * sn;
    f[(IY, IV)] = sn;
    f[(IY, IVL)] = c;
    f[(ITH, IW)] = 1.0;
    f[(IV, IVL)] = w;
    f[(IV, IW)] = vl;
    f[(IVL, IV)] = -w;
    f[(IVL, IW)] = -v;
    f
}

/// Discrete process noise of the kinematic block over `dt` to second order,
/// `Qc dt + (F Qc + Qc F^T) dt^2/2 + F Qc F^T dt^3/3`, where the continuous noise `Qc` is `inputs`
/// on the block `v, v_lat, omega` (the noise enters through the inputs alone).
fn kinematic_process_noise(f: &SMatrix<f64, NK, NK>, inputs: &SMatrix<f64, 3, 3>, dt: f64) -> SMatrix<f64, NK, NK> {
    let f_in = f.fixed_columns::<3>(IV);
    let fq = f_in * inputs; // F Qc: its three nonzero columns
    let mut qd = fq * f_in.transpose() * (dt.powi(3) / 3.0);
    let mut block = qd.fixed_view_mut::<3, 3>(IV, IV);
    block += inputs * dt;
    for c in 0..3 {
        for r in 0..NK {
            let x = fq[(r, c)] * (dt * dt / 2.0);
            qd[(r, IV + c)] += x;
            qd[(IV + c, r)] += x;
        }
    }
    qd
}

/// Linear interpolation of the inputs at fraction `t` of an interval.
pub fn lerp(u0: &Inputs, u1: &Inputs, t: f64) -> Inputs {
    [0, 1, 2].map(|i| u0[i] + (u1[i] - u0[i]) * t)
}

/// One classical RK4 step of [`rate`] over `h` with inputs linear from `u0` to `u1`.
fn rk4(s: &StateVec, u0: &Inputs, u1: &Inputs, h: f64) -> StateVec {
    let um = lerp(u0, u1, 0.5);
    let k1 = rate(s, u0);
    let k2 = rate(&(s + k1 * (h / 2.0)), &um);
    let k3 = rate(&(s + k2 * (h / 2.0)), &um);
    let k4 = rate(&(s + k3 * h), u1);
    s + (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (h / 6.0)
}

/// Noise of the propagation.
#[derive(Clone, Copy, Debug)]
pub struct ProcessNoise {
    /// Continuous-time PSD of the inputs `[a_Cx, a_Cy, theta_ddot]` (reading noise and unmodelled
    /// accelerations), per unit time.
    pub inputs: SMatrix<f64, 3, 3>,
    /// Stationary variance of each slip.
    pub slip_var: f64,
    /// Correlation time of the slips, s (0: white).
    pub slip_tau: f64,
    /// PSD of the random walk of mu_t, 1/s (0: mu_t stays as it is believed).
    pub mu_t_psd: f64,
}

/// Propagates `b` over `h` >= 0 s with inputs linear from `u0` to `u1` (RK4 mean, second-order
/// transition matrix and process noise for the kinematic block, exact Gauss-Markov slips, an exact
/// random walk of mu_t), in at most [`MAX_SUBSTEPS`] sub-steps. Err when `h` needs more.
pub fn propagate(b: &Belief, u0: &Inputs, u1: &Inputs, h: f64, q: &ProcessNoise) -> Result<Belief, String> {
    if !(h.is_finite() && h >= 0.0) {
        return Err(format!("propagation interval {h} s must be finite and >= 0"));
    }
    if h == 0.0 {
        return Ok(b.clone());
    }
    if h > max_interval() {
        return Err(format!("propagation interval {h} s exceeds the longest accepted, {} s", max_interval()));
    }
    let n = ((h / MAX_SUBSTEP).ceil() as usize).clamp(1, MAX_SUBSTEPS);
    let dt = h / n as f64;
    let decay = if q.slip_tau > 0.0 { (-dt / q.slip_tau).exp() } else { 0.0 };
    let slip_q = q.slip_var * (1.0 - decay * decay);
    // The transition is block diagonal: the kinematic block (x .. omega, whose rates depend on
    // neither the slips nor mu_t) and the diagonal of the slips' decay and mu_t's 1.
    let d = SVector::<f64, NX>::from([decay, decay, 1.0]);
    let qx = SVector::<f64, NX>::from([slip_q, slip_q, q.mu_t_psd * dt]);
    let (mut s, mut p) = (b.s, b.p);
    for k in 0..n {
        let ua = lerp(u0, u1, k as f64 / n as f64);
        let ub = lerp(u0, u1, (k + 1) as f64 / n as f64);
        let mut s1 = rk4(&s, &ua, &ub, dt);
        let f = (kinematic_jacobian(&s) + kinematic_jacobian(&s1)) * 0.5;
        let phi = SMatrix::<f64, NK, NK>::identity() + f * dt + f * f * (dt * dt / 2.0);
        let qd = kinematic_process_noise(&f, &q.inputs, dt);
        let pkk = p.fixed_view::<NK, NK>(0, 0).into_owned();
        let pkx = p.fixed_view::<NK, NX>(0, NK).into_owned();
        let new_kk = phi * pkk * phi.transpose() + qd;
        let new_kx = phi * pkx * SMatrix::<f64, NX, NX>::from_diagonal(&d);
        p.fixed_view_mut::<NK, NK>(0, 0).copy_from(&new_kk);
        p.fixed_view_mut::<NK, NX>(0, NK).copy_from(&new_kx);
        p.fixed_view_mut::<NX, NK>(NK, 0).copy_from(&new_kx.transpose());
        for i in 0..NX {
            for j in 0..NX {
                p[(NK + i, NK + j)] *= d[i] * d[j];
            }
            p[(NK + i, NK + i)] += qx[i];
        }
        for i in IS {
            s1[i] = s[i] * decay;
        }
        p = (p + p.transpose()) * 0.5;
        s = s1;
    }
    Ok(Belief { s, p })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn quiet() -> ProcessNoise {
        ProcessNoise { inputs: SMatrix::zeros(), slip_var: 0.0, slip_tau: 1.0, mu_t_psd: 0.0 }
    }

    #[test]
    fn constant_inputs_integrate_to_the_closed_forms() {
        // (inputs, initial twist, h): straight acceleration, steady turn, yaw acceleration from rest
        let cases: [(Inputs, [f64; 3], f64); 3] = [
            ([1.5, 0.0, 0.0], [2.0, 0.0, 0.0], 2.0),
            ([0.0, 4.0, 0.0], [8.0, 0.0, 0.5], 3.0),
            ([0.0, 0.0, 0.4], [0.0; 3], 1.5),
        ];
        for (u, tw, h) in cases {
            let mut s = StateVec::zeros();
            s[IV] = tw[0];
            s[IVL] = tw[1];
            s[IW] = tw[2];
            let b = Belief { s, p: StateMat::zeros() };
            let out = propagate(&b, &u, &u, h, &quiet()).unwrap();
            let (v, w) = (out.s[IV], out.s[IW]);
            if u[2] != 0.0 {
                assert!((w - u[2] * h).abs() < 1e-12 && (out.s[ITH] - u[2] * h * h / 2.0).abs() < 1e-12);
            } else if tw[2] != 0.0 {
                // steady circle: a_C = omega v towards the centre keeps the body twist constant
                assert!((v - 8.0).abs() < 1e-9 && out.s[IVL].abs() < 1e-9, "{out:?}");
                let radius = 8.0 / 0.5;
                let (x, y) = (out.s[IX], out.s[IY]);
                assert!((x.hypot(y - radius) - radius).abs() < 1e-8, "on the circle: {x} {y}");
            } else {
                assert!((v - (2.0 + 1.5 * h)).abs() < 1e-12 && (out.s[IX] - (2.0 * h + 0.75 * h * h)).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn slips_decay_and_their_variance_tends_to_the_stationary_one() {
        let mut s = StateVec::zeros();
        s[IS[0]] = 0.3;
        let b = Belief { s, p: StateMat::zeros() };
        let q = ProcessNoise { slip_var: 0.02f64.powi(2), ..quiet() };
        let out = propagate(&b, &[0.0; 3], &[0.0; 3], 3.0, &q).unwrap();
        assert!((out.s[IS[0]] - 0.3 * (-3.0f64).exp()).abs() < 1e-12);
        let want = q.slip_var * (1.0 - (-6.0f64).exp());
        assert!((out.p[(IS[1], IS[1])] - want).abs() < 1e-12 * want.max(1.0), "{} vs {want}", out.p[(IS[1], IS[1])]);
    }

    #[test]
    fn bounded_work() {
        let b = Belief { s: StateVec::zeros(), p: StateMat::identity() };
        for h in [1e300, f64::INFINITY, f64::NAN, -1.0, max_interval() * 1.0001] {
            assert!(propagate(&b, &[0.0; 3], &[0.0; 3], h, &quiet()).is_err(), "{h}");
        }
        assert!(propagate(&b, &[0.0; 3], &[0.0; 3], max_interval(), &quiet()).is_ok());
    }

    #[test]
    fn the_ground_is_a_random_walk() {
        // mu_t keeps its mean; its variance grows by the PSD times the interval, exactly
        let mut s = StateVec::zeros();
        s[IMU] = 0.7;
        let b = Belief { s, p: StateMat::zeros() };
        let q = ProcessNoise { mu_t_psd: 1e-4, ..quiet() };
        let out = propagate(&b, &[0.0; 3], &[0.0; 3], 2.5, &q).unwrap();
        assert_eq!(out.s[IMU], 0.7);
        assert!((out.p[(IMU, IMU)] - 2.5e-4).abs() < 1e-15, "{}", out.p[(IMU, IMU)]);
    }
}
