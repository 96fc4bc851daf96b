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
use serde::{Deserialize, Serialize};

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

/// Mean and covariance of the filter. Serialized as plain arrays, the covariance row-major.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Belief {
    #[serde(with = "as_arrays::vector")]
    pub s: StateVec,
    #[serde(with = "as_arrays::row_major")]
    pub p: StateMat,
}

/// Serde of a belief as plain arrays, the covariance row-major, whatever nalgebra's own layout.
mod as_arrays {
    use super::{StateMat, StateVec, N};
    use serde::{Deserialize, Deserializer, Serialize, Serializer};

    pub mod vector {
        use super::*;
        pub fn serialize<S: Serializer>(v: &StateVec, s: S) -> Result<S::Ok, S::Error> {
            <[f64; N]>::from(*v).serialize(s)
        }
        pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<StateVec, D::Error> {
            Ok(StateVec::from(<[f64; N]>::deserialize(d)?))
        }
    }

    pub mod row_major {
        use super::*;
        pub fn serialize<S: Serializer>(m: &StateMat, s: S) -> Result<S::Ok, S::Error> {
            let rows: [[f64; N]; N] = std::array::from_fn(|i| std::array::from_fn(|j| m[(i, j)]));
            rows.serialize(s)
        }
        pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<StateMat, D::Error> {
            let rows = <[[f64; N]; N]>::deserialize(d)?;
            Ok(StateMat::from_fn(|i, j| rows[i][j]))
        }
    }
}

impl Belief {
    /// True when every number of the mean and covariance is finite.
    pub fn is_finite(&self) -> bool {
        self.s.iter().chain(self.p.iter()).all(|v| v.is_finite())
    }
}

/// `(sin, cos)` of the heading of `s`: computed once for the rate and the Jacobian at a state.
fn heading_sin_cos(s: &StateVec) -> (f64, f64) {
    s[ITH].sin_cos()
}

/// Rate of the kinematic part (the slips are handled exactly, see [`propagate`]), with `sc` the
/// [`heading_sin_cos`] of `s`.
fn rate(s: &StateVec, sc: (f64, f64), u: &Inputs) -> StateVec {
    let (sn, c) = sc;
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
/// on nothing else; the slips and mu_t are handled apart, see [`propagate`]), with `sc` the
/// [`heading_sin_cos`] of `s`.
fn kinematic_jacobian(s: &StateVec, sc: (f64, f64)) -> SMatrix<f64, NK, NK> {
    let (sn, c) = sc;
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

/// `a * b` with the numbers of nalgebra's `a * b` (each entry summed over the inner index in
/// ascending order), in a loop the compiler inlines and vectorises at these small fixed sizes,
/// where nalgebra's generic product is an out-of-line call.
#[inline(always)]
fn mul<const R: usize, const K: usize, const C: usize>(
    a: &SMatrix<f64, R, K>,
    b: &SMatrix<f64, K, C>,
) -> SMatrix<f64, R, C> {
    let mut out = SMatrix::<f64, R, C>::zeros();
    for j in 0..C {
        for k in 0..K {
            let bkj = b[(k, j)];
            for i in 0..R {
                out[(i, j)] += a[(i, k)] * bkj;
            }
        }
    }
    out
}

/// `a * b^T` with `b` sparse, summed as nalgebra's `a * b.transpose()` sums (see [`mul`]),
/// skipping the products with an exact zero of `b` (a zero result may differ in sign): a fraction
/// of the work for the transition and the Jacobian, which are sparse.
#[inline(always)]
fn mul_transpose_sparse<const R: usize, const K: usize, const C: usize>(
    a: &SMatrix<f64, R, K>,
    b: &SMatrix<f64, C, K>,
) -> SMatrix<f64, R, C> {
    let mut out = SMatrix::<f64, R, C>::zeros();
    for j in 0..C {
        for k in 0..K {
            let bjk = b[(j, k)];
            if bjk != 0.0 {
                for i in 0..R {
                    out[(i, j)] += a[(i, k)] * bjk;
                }
            }
        }
    }
    out
}

/// Discrete process noise of the kinematic block over `dt` to second order,
/// `Qc dt + (F Qc + Qc F^T) dt^2/2 + F Qc F^T dt^3/3`, where the continuous noise `Qc` is `inputs`
/// on the block `v, v_lat, omega` (the noise enters through the inputs alone).
fn kinematic_process_noise(f: &SMatrix<f64, NK, NK>, inputs: &SMatrix<f64, 3, 3>, dt: f64) -> SMatrix<f64, NK, NK> {
    let f_in = f.fixed_columns::<3>(IV).into_owned();
    let fq = mul(&f_in, inputs); // F Qc: its three nonzero columns
    let mut qd = mul_transpose_sparse(&fq, &f_in) * (dt.powi(3) / 3.0);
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
/// `sc` is the [`heading_sin_cos`] of `s`.
fn rk4(s: &StateVec, sc: (f64, f64), u0: &Inputs, u1: &Inputs, h: f64) -> StateVec {
    let um = lerp(u0, u1, 0.5);
    let k1 = rate(s, sc, u0);
    let at = |s: StateVec, u: &Inputs| rate(&s, heading_sin_cos(&s), u);
    let k2 = at(s + k1 * (h / 2.0), &um);
    let k3 = at(s + k2 * (h / 2.0), &um);
    let k4 = at(s + k3 * h, u1);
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

/// How a propagation over an interval is cut into sub-steps, with what each sub-step applies to
/// the slips and mu_t.
struct Plan {
    /// Number of sub-steps.
    n: usize,
    /// Length of each, s.
    dt: f64,
    /// Decay of each slip over a sub-step.
    decay: f64,
    /// The transition of the slips and mu_t over a sub-step (diagonal): the slips' decay, mu_t's 1.
    d: SVector<f64, NX>,
    /// Their process noise over a sub-step (diagonal).
    qx: SVector<f64, NX>,
}

impl Plan {
    /// The plan over `h` >= 0 s, `None` for `h = 0`; Err when `h` is not finite and >= 0 or needs
    /// more than [`MAX_SUBSTEPS`] sub-steps.
    fn over(h: f64, q: &ProcessNoise) -> Result<Option<Self>, String> {
        if !(h.is_finite() && h >= 0.0) {
            return Err(format!("propagation interval {h} s must be finite and >= 0"));
        }
        if h == 0.0 {
            return Ok(None);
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
        Ok(Some(Self { n, dt, decay, d, qx }))
    }
}

/// The kinematic block over one sub-step: the mean at its end (slips and mu_t as at its start),
/// the [`heading_sin_cos`] there, the transition and the process noise.
struct KinematicStep {
    s1: StateVec,
    sc1: (f64, f64),
    phi: SMatrix<f64, NK, NK>,
    qd: SMatrix<f64, NK, NK>,
}

/// Sub-step `k` of `plan` from `s` (with `sc` its [`heading_sin_cos`]), inputs linear from `u0`
/// to `u1` over the whole interval: RK4 mean, the transition `I + F dt + F^2 dt^2 / 2` of the
/// Jacobian averaged over the sub-step's ends, second-order process noise.
fn kinematic_step(
    s: &StateVec,
    sc: (f64, f64),
    k: usize,
    plan: &Plan,
    u0: &Inputs,
    u1: &Inputs,
    q: &ProcessNoise,
) -> KinematicStep {
    let (n, dt) = (plan.n, plan.dt);
    let ua = lerp(u0, u1, k as f64 / n as f64);
    let ub = lerp(u0, u1, (k + 1) as f64 / n as f64);
    let s1 = rk4(s, sc, &ua, &ub, dt);
    let sc1 = heading_sin_cos(&s1);
    let f = (kinematic_jacobian(s, sc) + kinematic_jacobian(&s1, sc1)) * 0.5;
    let phi = SMatrix::<f64, NK, NK>::identity() + f * dt + mul(&f, &f) * (dt * dt / 2.0);
    let qd = kinematic_process_noise(&f, &q.inputs, dt);
    KinematicStep { s1, sc1, phi, qd }
}

/// The slips of `s1` decayed from those of `s` over a sub-step.
fn decay_slips(s1: &mut StateVec, s: &StateVec, plan: &Plan) {
    for i in IS {
        s1[i] = s[i] * plan.decay;
    }
}

/// Propagates `b` over `h` >= 0 s with inputs linear from `u0` to `u1` (RK4 mean, second-order
/// transition matrix and process noise for the kinematic block, exact Gauss-Markov slips, an exact
/// random walk of mu_t), in at most [`MAX_SUBSTEPS`] sub-steps. Err when `h` needs more.
pub fn propagate(b: &Belief, u0: &Inputs, u1: &Inputs, h: f64, q: &ProcessNoise) -> Result<Belief, String> {
    let mut out = b.clone();
    propagate_in_place(&mut out, u0, u1, h, q)?;
    Ok(out)
}

/// [`propagate`] applied to `b` in place (on `Err` `b` is unchanged).
pub fn propagate_in_place(b: &mut Belief, u0: &Inputs, u1: &Inputs, h: f64, q: &ProcessNoise) -> Result<(), String> {
    let Some(plan) = Plan::over(h, q)? else {
        return Ok(());
    };
    let mut sc = heading_sin_cos(&b.s);
    for k in 0..plan.n {
        substep(b, &mut sc, k, &plan, u0, u1, q);
    }
    Ok(())
}

/// Sub-step `k` of `plan` applied to `b` in place, `sc` the [`heading_sin_cos`] of its mean
/// (then of the new one).
fn substep(b: &mut Belief, sc: &mut (f64, f64), k: usize, plan: &Plan, u0: &Inputs, u1: &Inputs, q: &ProcessNoise) {
    let Belief { s, p } = b;
    let KinematicStep { mut s1, sc1, phi, qd } = kinematic_step(s, *sc, k, plan, u0, u1, q);
    let (d, qx) = (&plan.d, &plan.qx);
    let pkk = p.fixed_view::<NK, NK>(0, 0).into_owned();
    let pkx = p.fixed_view::<NK, NX>(0, NK).into_owned();
    let new_kk = mul_transpose_sparse(&mul(&phi, &pkk), &phi) + qd;
    // times the diagonal of the decays: each column by its own
    let mut new_kx = mul(&phi, &pkx);
    for (j, dj) in d.iter().enumerate() {
        new_kx.column_mut(j).iter_mut().for_each(|x| *x *= dj);
    }
    p.fixed_view_mut::<NK, NK>(0, 0).copy_from(&new_kk);
    p.fixed_view_mut::<NK, NX>(0, NK).copy_from(&new_kx);
    p.fixed_view_mut::<NX, NK>(NK, 0).copy_from(&new_kx.transpose());
    for i in 0..NX {
        for j in 0..NX {
            p[(NK + i, NK + j)] *= d[i] * d[j];
        }
        p[(NK + i, NK + i)] += qx[i];
    }
    decay_slips(&mut s1, s, plan);
    symmetrise(p);
    *s = s1;
    *sc = sc1;
}

/// What an estimate reports of a belief: the mean, the variances and the covariances of the pose.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Moments {
    pub s: StateVec,
    /// The diagonal of the covariance.
    pub var: StateVec,
    /// Covariances of (x, y), (x, theta) and (y, theta).
    pub pose_cov: [f64; 3],
}

/// The pairs of [`Moments::pose_cov`].
const POSE_PAIRS: [(usize, usize); 3] = [(IX, IY), (IX, ITH), (IY, ITH)];

impl Moments {
    /// The moments of `b`.
    pub fn of(b: &Belief) -> Self {
        Self { s: b.s, var: b.p.diagonal(), pose_cov: POSE_PAIRS.map(|(i, j)| b.p[(i, j)]) }
    }

    /// True when every number is finite.
    pub fn is_finite(&self) -> bool {
        self.s.iter().chain(self.var.iter()).chain(self.pose_cov.iter()).all(|v| v.is_finite())
    }
}

/// The [`Moments`] of [`propagate`]'s result, the same numbers, without the covariance entries
/// they do not report (the last sub-step computes only those): what an output extrapolated to the
/// end of a step needs.
pub fn propagate_moments(b: &Belief, u0: &Inputs, u1: &Inputs, h: f64, q: &ProcessNoise) -> Result<Moments, String> {
    let Some(plan) = Plan::over(h, q)? else {
        return Ok(Moments::of(b));
    };
    // the sub-steps before the last in full, on a copy (none at one sub-step, a step of 5 ms or less)
    let mut before = None;
    let mut sc = heading_sin_cos(&b.s);
    for k in 0..plan.n - 1 {
        let copy = before.get_or_insert_with(|| b.clone());
        substep(copy, &mut sc, k, &plan, u0, u1, q);
    }
    let Belief { s, p } = before.as_ref().unwrap_or(b);
    let KinematicStep { mut s1, phi, qd, .. } = kinematic_step(s, sc, plan.n - 1, &plan, u0, u1, q);
    decay_slips(&mut s1, s, &plan);
    // the entries (i, j) of phi P_kk phi^T + qd that are reported, summed as `substep` sums them
    let m = mul(&phi, &p.fixed_view::<NK, NK>(0, 0).into_owned());
    #[inline(always)]
    fn entry(
        m: &SMatrix<f64, NK, NK>,
        phi: &SMatrix<f64, NK, NK>,
        qd: &SMatrix<f64, NK, NK>,
        i: usize,
        j: usize,
    ) -> f64 {
        let mut x = 0.0;
        for k in 0..NK {
            if phi[(j, k)] != 0.0 {
                x += m[(i, k)] * phi[(j, k)];
            }
        }
        x + qd[(i, j)]
    }
    let kk = |i: usize, j: usize| entry(&m, &phi, &qd, i, j);
    let mut var = StateVec::zeros();
    for i in 0..NK {
        var[i] = kk(i, i); // symmetrised: (a + a) / 2 = a
    }
    for i in 0..NX {
        var[NK + i] = p[(NK + i, NK + i)] * (plan.d[i] * plan.d[i]) + plan.qx[i];
    }
    let pose_cov = POSE_PAIRS.map(|(i, j)| (kk(i, j) + kk(j, i)) * 0.5);
    Ok(Moments { s: s1, var, pose_cov })
}

/// `(p + p^T) / 2` in place: each pair of mirrored entries replaced by their mean (a diagonal
/// entry stays as it is, as `(a + a) / 2 = a`).
fn symmetrise(p: &mut StateMat) {
    for i in 0..N {
        for j in i + 1..N {
            let x = (p[(i, j)] + p[(j, i)]) * 0.5;
            p[(i, j)] = x;
            p[(j, i)] = x;
        }
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::testsim::Rng;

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

    /// A random belief: a mean of order one and a positive definite covariance `a a^T + I/10`
    /// (normal numbers of [`Rng`], the test simulator's generator).
    pub(crate) fn random_belief(seed: u64) -> Belief {
        let mut r = Rng::new(seed);
        let s = StateVec::from_fn(|_, _| r.gauss());
        let a = StateMat::from_fn(|_, _| r.gauss());
        Belief { s, p: a * a.transpose() + StateMat::identity() * 0.1 }
    }

    #[test]
    fn the_inlined_products_give_nalgebras_numbers() {
        // a left factor with the zeros of the Jacobian, of the transition and none
        let mut r = Rng::new(7);
        let dense = SMatrix::<f64, NK, NK>::from_fn(|_, _| r.gauss());
        let f = kinematic_jacobian(&random_belief(1).s, (0.3f64.sin(), 0.3f64.cos()));
        let phi = SMatrix::<f64, NK, NK>::identity() + f * 1e-3 + f * f * 5e-7;
        let b = SMatrix::<f64, NK, NK>::from_fn(|_, _| r.gauss());
        for a in [f, phi, dense] {
            assert_eq!(mul(&a, &b), a * b);
            assert_eq!(mul_transpose_sparse(&b, &a), b * a.transpose());
        }
    }

    #[test]
    fn the_reported_moments_are_those_of_the_full_propagation() {
        // (interval, inputs at its ends): one sub-step as at a 1 ms step, two and three
        let q = ProcessNoise {
            inputs: SMatrix::<f64, 3, 3>::from_fn(|i, j| if i == j { 1e-3 } else { 2e-4 }),
            slip_var: 4e-3,
            slip_tau: 0.1,
            mu_t_psd: 1e-4,
        };
        for (seed, h) in [(1, 1e-3), (2, 2e-3), (3, 0.008), (4, 0.014), (5, 0.0)] {
            let b = random_belief(seed);
            let (u0, u1) = ([0.4, -3.0, 0.2], [0.5, -3.2, 0.1]);
            let full = propagate(&b, &u0, &u1, h, &q).unwrap();
            assert_eq!(propagate_moments(&b, &u0, &u1, h, &q).unwrap(), Moments::of(&full), "h = {h}");
        }
    }
}
