//! Error-controlled, L-stable, stiffly accurate SDIRK of order 4 with an embedded order-3 solution
//! (Hairer & Wanner, Solving ODEs II, Table IV.6.5, "SDIRK4", gamma = 1/4), specialised to the
//! structure of the plant:
//!
//! * a 3-component "fast" part `v' = f(v)` (the twist), autonomous, stiff: solved per stage by
//!   simplified Newton with `W = I - h gamma J`;
//! * an "angle" `a' = g(v)` and a 2-component "position" `p' = q(v, a)` (the pose), whose stage
//!   equations are explicit once the fast stage is known (angle first, then position);
//! * three quadratures `Q' = w(v)` (integrals of functions of the fast part, e.g. what a sensor
//!   averages over a step), also explicit: `Q_1 = Q_0 + h sum_i b_i w(Y_i)` from the stage values
//!   `Y_i` of the fast part, the order-4 weights and no error estimate.
//!
//! The error estimate `y - yhat` has its fast part filtered by `W^{-1}` (Hairer's trick for stiff
//! components); its weighted RMS norm over the six components of the fast part, the angle and the
//! position drives a standard step-size controller. The quadratures take no part in it, nor in any
//! other decision: adding them changes neither the steps nor the other components, bit for bit.
//!
//! Work per internal step: the fast rate at the start of the step with, when needed, its Jacobian
//! (one evaluation of both together; the Jacobian of the step before is reused while its Newton
//! iterations contracted fast, [`JACOBIAN_REUSE_THETA`], and within a call the rate at the start is
//! then the last stage rate of the step before, which is stiffly accurate), the inverse of `W` (once
//! per step size), then the Newton iterations of the five stages. Each stage starts from a
//! predictor that is already one (free) Newton step: the known points of the step, and for the
//! first two stages those of the step before in the same call, are extrapolated to the node of the
//! new stage ([`PREDICTOR`]), values and rates alike, and corrected by `W^{-1}` times the residual
//! of the extrapolated point. In smooth stretches that is accurate to the Newton tolerance, and
//! one iteration per stage suffices.
//!
//! The inputs of the system are held over each call and usually jump between calls (a
//! co-simulation drive): the jump excites the fast part, whose transient then decays within the
//! call. The step that follows a jump is therefore smaller than those at the end of the call, and
//! [`Memory`] keeps both proposals: `h_next` (continue) and `h_restart` (the proposal after the
//! first step of the last call, to try first after the next jump).

use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};

/// Diagonal coefficient gamma of the SDIRK tableau.
pub const GAMMA: f64 = 0.25;
/// Nodes c_i.
pub const C: [f64; 5] = [0.25, 0.75, 11.0 / 20.0, 0.5, 1.0];
/// Strictly lower part of A (row i holds a_ij, j < i); the diagonal is GAMMA.
pub const A: [[f64; 4]; 5] = [
    [0.0, 0.0, 0.0, 0.0],
    [0.5, 0.0, 0.0, 0.0],
    [17.0 / 50.0, -1.0 / 25.0, 0.0, 0.0],
    [371.0 / 1360.0, -137.0 / 2720.0, 15.0 / 544.0, 0.0],
    [25.0 / 24.0, -49.0 / 48.0, 125.0 / 16.0, -85.0 / 12.0],
];
/// Weights of the order-4 solution (= last row of A with gamma: stiffly accurate).
pub const B: [f64; 5] = [25.0 / 24.0, -49.0 / 48.0, 125.0 / 16.0, -85.0 / 12.0, 0.25];
/// Weights of the embedded order-3 solution.
pub const BHAT: [f64; 5] = [59.0 / 48.0, -17.0 / 96.0, 225.0 / 32.0, -85.0 / 12.0, 0.0];

/// Integration tolerances and limits.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Tolerances {
    /// Relative tolerance (default 1e-8).
    pub rtol: f64,
    /// Absolute tolerance, in the units of each state component (default 1e-9).
    pub atol: f64,
    /// Smallest internal step, s, below which the integration fails (default 1e-14).
    pub h_min: f64,
    /// First internal step tried by a fresh plant, s (default 1e-5).
    pub h_initial: f64,
    /// Largest internal step (and step proposal), s (default 1.0).
    pub h_max: f64,
    /// Maximum number of internal step attempts per call (default 200 000).
    pub max_steps_per_call: u64,
}

impl Default for Tolerances {
    fn default() -> Self {
        Self { rtol: 1e-8, atol: 1e-9, h_min: 1e-14, h_initial: 1e-5, h_max: 1.0, max_steps_per_call: 200_000 }
    }
}

impl Tolerances {
    /// Checks all tolerances are finite and positive.
    pub fn validate(&self) -> Result<(), String> {
        // checked at every step: the values alone first (NaN fails every comparison), the names
        // only to report
        let positive = |x: f64| x > 0.0 && x <= f64::MAX;
        let ok = positive(self.rtol)
            && positive(self.atol)
            && positive(self.h_min)
            && positive(self.h_initial)
            && positive(self.h_max)
            && self.h_max >= self.h_min
            && self.max_steps_per_call > 0;
        if ok {
            return Ok(());
        }
        for (name, x) in [
            ("rtol", self.rtol),
            ("atol", self.atol),
            ("h_min", self.h_min),
            ("h_initial", self.h_initial),
            ("h_max", self.h_max),
        ] {
            if !(x.is_finite() && x > 0.0) {
                return Err(format!("tolerance {name} = {x} must be finite and > 0"));
            }
        }
        if self.h_max < self.h_min {
            return Err(format!("tolerance h_max = {} must be >= h_min = {}", self.h_max, self.h_min));
        }
        if self.max_steps_per_call == 0 {
            return Err("tolerance max_steps_per_call must be >= 1".into());
        }
        Ok(())
    }
}

/// Work counters of one call.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct StepStats {
    /// Accepted internal steps.
    pub steps: u64,
    /// Steps rejected by the error test.
    pub rejections: u64,
    /// Steps abandoned because Newton did not converge (step halved).
    pub newton_failures: u64,
    /// Evaluations of the fast right-hand side (including those for Jacobians).
    pub rhs_evals: u64,
    /// Jacobian evaluations.
    pub jacobian_evals: u64,
    /// Newton iterations, over all stages of all attempted steps.
    pub newton_iterations: u64,
    /// LU factorisations (here: inversions) of the iteration matrix `I - h gamma J`.
    pub factorisations: u64,
}

impl StepStats {
    /// Adds the counters of `o`.
    pub fn add(&mut self, o: &StepStats) {
        self.steps += o.steps;
        self.rejections += o.rejections;
        self.newton_failures += o.newton_failures;
        self.rhs_evals += o.rhs_evals;
        self.jacobian_evals += o.jacobian_evals;
        self.newton_iterations += o.newton_iterations;
        self.factorisations += o.factorisations;
    }
}

/// Why an integration failed.
#[derive(Clone, Debug, PartialEq)]
pub enum IntegratorError {
    /// A state, step or input value was NaN or infinite.
    NonFinite(String),
    /// The step size fell below `h_min`.
    StepTooSmall { h: f64, t: f64 },
    /// More than `max_steps_per_call` attempts.
    TooManySteps { t: f64, steps: u64 },
}

impl std::fmt::Display for IntegratorError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            IntegratorError::NonFinite(s) => write!(f, "non-finite value: {s}"),
            IntegratorError::StepTooSmall { h, t } => {
                write!(f, "step size {h:e} s below h_min at {t:e} s into the communication step")
            }
            IntegratorError::TooManySteps { t, steps } => {
                write!(f, "more than {steps} internal steps; stopped at {t:e} s into the communication step")
            }
        }
    }
}

impl std::error::Error for IntegratorError {}

/// A system of the split structure described in the module documentation.
pub trait SplitSystem {
    /// Rate of the fast (stiff, autonomous) part.
    fn fast_rate(&self, v: &Vector3<f64>) -> Vector3<f64>;
    /// Jacobian of `fast_rate` at `v` given `f0 = fast_rate(v)`; returns the number of extra RHS
    /// evaluations it used. Default: forward differences.
    fn fast_jacobian(&self, v: &Vector3<f64>, f0: &Vector3<f64>) -> (Matrix3<f64>, u64) {
        (fd_jacobian(|x| self.fast_rate(x), v, f0), 3)
    }
    /// `fast_rate(v)` and its Jacobian at `v` together, with the number of RHS evaluations used
    /// (including the rate itself). Default: [`SplitSystem::fast_rate`], then
    /// [`SplitSystem::fast_jacobian`]; a system that shares work between the two overrides it.
    fn fast_rate_and_jacobian(&self, v: &Vector3<f64>) -> (Vector3<f64>, Matrix3<f64>, u64) {
        let f = self.fast_rate(v);
        let (j, n) = self.fast_jacobian(v, &f);
        (f, j, n + 1)
    }
    /// Rate of the angle; depends on the fast part only.
    fn angle_rate(&self, v: &Vector3<f64>) -> f64;
    /// Rates of the two position components; depend on the fast part and the angle.
    fn position_rate(&self, v: &Vector3<f64>, angle: f64) -> [f64; 2];
    /// Integrands of the three quadratures; depend on the fast part only. Default: none (zeros).
    fn quadrature_rate(&self, _v: &Vector3<f64>) -> [f64; 3] {
        [0.0; 3]
    }
}

/// Forward-difference Jacobian of `f` at `v` (`f0 = f(v)`), with increments `sqrt(eps) max(|v_j|, 1e-2)`
/// signed like `v_j` (so that mirror-image states see mirror-image increments).
pub fn fd_jacobian<F: Fn(&Vector3<f64>) -> Vector3<f64>>(f: F, v: &Vector3<f64>, f0: &Vector3<f64>) -> Matrix3<f64> {
    let mut j = Matrix3::zeros();
    for c in 0..3 {
        let mut d = f64::EPSILON.sqrt() * v[c].abs().max(1e-2);
        if v[c] < 0.0 {
            d = -d;
        }
        let mut x = *v;
        x[c] += d;
        let d = x[c] - v[c];
        let col = (f(&x) - f0) / d;
        j.set_column(c, &col);
    }
    j
}

/// State of a split system: fast part, angle, position, and the quadratures.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct SplitState {
    pub v: [f64; 3],
    pub angle: f64,
    pub pos: [f64; 2],
    /// Running integrals of [`SplitSystem::quadrature_rate`]; outside the error control.
    pub quad: [f64; 3],
}

impl SplitState {
    /// True when the fast part, the angle and the position are finite (the quadratures are not checked).
    fn is_finite(&self) -> bool {
        self.v.iter().chain(self.pos.iter()).all(|x| x.is_finite()) && self.angle.is_finite()
    }
}

/// Integrator memory carried from call to call (part of the plant state).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Memory {
    /// Proposed next internal step, s: the first try of the next call.
    pub h_next: f64,
    /// Proposal that followed the first accepted step of the last call, s. A caller whose inputs
    /// jumped since the last call tries it first (it sets `h_next` to it): the first step after a
    /// jump meets the fast transient the jump excites, and is typically smaller than the steps
    /// that end a call.
    pub h_restart: f64,
    /// Last Newton contraction estimate theta/(1-theta).
    pub eta: f64,
    /// The Jacobian of the last step, when its Newton iterations contracted fast enough for the
    /// next step to reuse it (see [`JACOBIAN_REUSE_THETA`]); `None` to evaluate a fresh one.
    pub jacobian: Option<[[f64; 3]; 3]>,
}

impl Memory {
    /// Memory of a fresh integration whose first step is `h` (s).
    pub fn new(h: f64) -> Self {
        Self { h_next: h, h_restart: h, eta: 1.0, jacobian: None }
    }
}

/// Result of one attempted step.
#[derive(Clone, Copy, Debug)]
pub struct Attempt {
    /// Order-4 solution.
    pub y1: SplitState,
    /// Weighted RMS norm of the (filtered) error estimate; accept when <= 1.
    pub err: f64,
    /// Its stages, for the predictors of the next step.
    pub stages: Stages,
    /// Largest Newton contraction measured over its stages (0 when every stage converged at the
    /// first iteration).
    pub theta: f64,
}

/// The fast parts of the known points of a step: its size, and the values and rates of its start
/// (index 0: `y0`, `f0`) and of its stages (index `j + 1`: `Y_j`, `k_j`). Those of the last accepted
/// step of a call seed the Newton predictors of the first two stages of the next step (the inputs
/// are the same within a call).
#[derive(Clone, Copy, Debug)]
pub struct Stages {
    /// Step size, s.
    pub h: f64,
    pub values: [Vector3<f64>; 6],
    pub rates: [Vector3<f64>; 6],
}

/// Lagrange weights at `c` of the three nodes `nodes` (distinct).
fn lagrange3(c: f64, nodes: [f64; 3]) -> [f64; 3] {
    let [a, b, d] = nodes;
    [
        (c - b) * (c - d) / ((a - b) * (a - d)),
        (c - a) * (c - d) / ((b - a) * (b - d)),
        (c - a) * (c - b) / ((d - a) * (d - b)),
    ]
}

/// Newton starting values: stage `i` extrapolates the known points of the step with Lagrange
/// weights in the nodes, `sum_j w_j P_j` for both the fast values and their rates. Point 0 is the
/// start of the step (node 0, value `y0`, rate `f0`), point `j + 1` stage `j` (node `C[j]`, value
/// `Y_j`, rate `k_j`). Each stage uses the (up to three) points nearest to its node: stage 0 the
/// start alone, stage 1 the line through the start and stage 0, stages 2-4 the parabola through
/// their three nearest points. Entries are (point, weight); the weights of a stage sum to 1.
///
/// After an accepted step of the same call, stages 0 and 1 reach back to the stages of the step
/// before, at their nodes `(C[j] - 1) h_prev / h` on this step's scale: stage 0 takes the parabola
/// through the start and stages 1 and 2 of the step before, stage 1 the parabola through stage 0,
/// the start and stage 1 of the step before (see [`attempt_step`]).
pub const PREDICTOR: [&[(usize, f64)]; 5] = [
    &[(0, 1.0)],
    &[(1, 3.0), (0, -2.0)],
    &[(2, 11.0 / 25.0), (1, 22.0 / 25.0), (0, -8.0 / 25.0)],
    &[(3, 25.0 / 24.0), (1, 1.0 / 12.0), (2, -1.0 / 8.0)],
    &[(2, 4.5), (3, -12.5), (4, 9.0)],
];

#[inline]
fn sc(atol: f64, rtol: f64, a: f64, b: f64) -> f64 {
    atol + rtol * a.abs().max(b.abs())
}

/// Newton tolerance in the scaled norm (Hairer's choice).
fn newton_tol(rtol: f64) -> f64 {
    (10.0 * f64::EPSILON / rtol).max(0.03f64.min(rtol.sqrt()))
}

const MAX_NEWTON: usize = 8;

/// The contraction estimate a step starts its Newton iterations with, from the last one: `eta^0.75`
/// (at least `eps^0.75`), a little larger than the last estimate, as a safety (Hairer uses the power
/// 0.8; 0.75 is `sqrt(eta sqrt(eta))`, two square roots instead of a `pow`, and slightly stricter).
fn eta_at_step_start(eta: f64) -> f64 {
    let e = eta.max(f64::EPSILON);
    (e * e.sqrt()).sqrt()
}

/// One SDIRK4 step of size `h` from `y0` (`f0 = fast_rate(y0.v)`, to the Newton tolerance; `winv =
/// (I - h gamma J)^{-1}`), with the stages of the previous step, when it ended at `y0` under the
/// same inputs, as `previous` (see [`PREDICTOR`]). Returns `None` when Newton fails to converge or
/// produces non-finite values.
#[allow(clippy::too_many_arguments)]
pub fn attempt_step<S: SplitSystem>(
    sys: &S,
    y0: &SplitState,
    f0: &Vector3<f64>,
    winv: &Matrix3<f64>,
    h: f64,
    tol: &Tolerances,
    eta: &mut f64,
    stats: &mut StepStats,
    previous: Option<&Stages>,
) -> Option<Attempt> {
    let v0 = Vector3::new(y0.v[0], y0.v[1], y0.v[2]);
    let hg = h * GAMMA;
    let mut step = StepInProgress {
        sys,
        y0,
        winv,
        h,
        hg,
        inv_hg: 1.0 / hg,
        ntol: newton_tol(tol.rtol),
        // weights of the scaled RMS norm of the Newton corrections: n^2 = sum (dz_c w_c)^2
        wn: Vector3::from_fn(|c, _| 1.0 / ((tol.atol + tol.rtol * v0[c].abs()) * 3f64.sqrt())),
        previous,
        st: Stages { h, values: [v0; 6], rates: [*f0; 6] },
        ka: [0.0; 5],
        kp: [[0.0; 2]; 5],
        kq: [[0.0; 3]; 5],
        ang: y0.angle,
        pos: y0.pos,
        eta: eta_at_step_start(*eta),
        theta: 0.0,
        stats,
    };
    // the stages one by one (a constant index each, so that the tableau folds into the code)
    let solved = step.stage(0) && step.stage(1) && step.stage(2) && step.stage(3) && step.stage(4);
    *eta = step.eta;
    let theta = step.theta;
    if !solved {
        return None;
    }
    let StepInProgress { st, ka, kp, kq, ang, pos, .. } = step;
    // Quadratures with the order-4 weights.
    let mut quad = y0.quad;
    for c in 0..3 {
        quad[c] += h * (0..5).map(|i| B[i] * kq[i][c]).sum::<f64>();
    }
    // Stiffly accurate: the solution is the last stage.
    let z = st.values[5];
    let y1 = SplitState { v: [z[0], z[1], z[2]], angle: ang, pos, quad };
    if !y1.is_finite() {
        return None;
    }
    let mut ev = Vector3::zeros();
    let mut ea = 0.0;
    let mut ep = [0.0; 2];
    for i in 0..5 {
        let d = h * (B[i] - BHAT[i]);
        ev += st.rates[i + 1] * d;
        ea += d * ka[i];
        ep[0] += d * kp[i][0];
        ep[1] += d * kp[i][1];
    }
    let ev = winv * ev;
    let (rt, at) = (tol.rtol, tol.atol);
    let mut s = 0.0;
    for c in 0..3 {
        s += (ev[c] / sc(at, rt, y0.v[c], y1.v[c])).powi(2);
    }
    s += (ea / sc(at, rt, y0.angle, y1.angle)).powi(2);
    s += (ep[0] / sc(at, rt, y0.pos[0], y1.pos[0])).powi(2);
    s += (ep[1] / sc(at, rt, y0.pos[1], y1.pos[1])).powi(2);
    let err = (s / 6.0).sqrt();
    if !err.is_finite() {
        return None;
    }
    Some(Attempt { y1, err, stages: st, theta })
}

/// The state of a step while its stages are solved (see [`attempt_step`]).
struct StepInProgress<'a, S> {
    sys: &'a S,
    y0: &'a SplitState,
    winv: &'a Matrix3<f64>,
    h: f64,
    hg: f64,
    inv_hg: f64,
    ntol: f64,
    wn: Vector3<f64>,
    previous: Option<&'a Stages>,
    /// The known points: the start, then the stages solved so far.
    st: Stages,
    /// Angle, position and quadrature rates of the stages solved so far.
    ka: [f64; 5],
    kp: [[f64; 2]; 5],
    kq: [[f64; 3]; 5],
    /// Angle and position of the last stage solved.
    ang: f64,
    pos: [f64; 2],
    /// Newton contraction estimate.
    eta: f64,
    /// Largest contraction measured so far.
    theta: f64,
    stats: &'a mut StepStats,
}

impl<S: SplitSystem> StepInProgress<'_, S> {
    /// Solves stage `i` (the stages before it solved); false when Newton fails.
    #[inline(always)]
    fn stage(&mut self, i: usize) -> bool {
        let (h, hg) = (self.h, self.hg);
        let y0 = self.y0;
        let mut base = self.st.values[0];
        let mut base_a = y0.angle;
        let mut base_p = y0.pos;
        for (j, a_ij) in A[i][..i].iter().enumerate() {
            let a = h * a_ij;
            base += self.st.rates[j + 1] * a;
            base_a += a * self.ka[j];
            base_p[0] += a * self.kp[j][0];
            base_p[1] += a * self.kp[j][1];
        }
        let mut z = self.predictor(i, &base);
        // Newton in squared norms (the common path needs no square root): converged when
        // eta n <= ntol, with eta the contraction estimate theta / (1 - theta)
        let ntol = self.ntol;
        let mut prev2 = 0.0;
        let mut converged = false;
        for it in 0..MAX_NEWTON {
            let fz = self.sys.fast_rate(&z);
            self.stats.rhs_evals += 1;
            self.stats.newton_iterations += 1;
            let dz = self.winv * (base + fz * hg - z);
            z += dz;
            let n2 = dz.component_mul(&self.wn).norm_squared();
            if !n2.is_finite() {
                return false;
            }
            if it > 0 {
                let theta = (n2 / prev2).sqrt();
                if theta >= 0.99 {
                    return false;
                }
                self.eta = theta / (1.0 - theta);
                self.theta = self.theta.max(theta);
                // predicted error after the remaining iterations still too large: give up early
                if theta.powi((MAX_NEWTON - 1 - it) as i32) / (1.0 - theta) * n2.sqrt() > ntol {
                    return false;
                }
            }
            if self.eta * self.eta * n2 <= ntol * ntol || n2 == 0.0 {
                converged = true;
                break;
            }
            prev2 = n2;
        }
        if !converged {
            return false;
        }
        self.st.values[i + 1] = z;
        self.st.rates[i + 1] = (z - base) * self.inv_hg;
        self.ka[i] = self.sys.angle_rate(&z);
        self.ang = base_a + hg * self.ka[i];
        self.kp[i] = self.sys.position_rate(&z, self.ang);
        self.pos = [base_p[0] + hg * self.kp[i][0], base_p[1] + hg * self.kp[i][1]];
        self.kq[i] = self.sys.quadrature_rate(&z);
        true
    }

    /// Newton starting value of stage `i` (stage equation `z = base + h gamma f(z)`): the known
    /// points extrapolated to its node (value x, rate r), then one Newton step from there.
    #[inline(always)]
    fn predictor(&self, i: usize, base: &Vector3<f64>) -> Vector3<f64> {
        let st = &self.st;
        let (mut x, mut r) = (Vector3::zeros(), Vector3::zeros());
        match self.previous {
            Some(prev) if i < 2 => {
                // the parabola through the nearest points, two of them stages of the previous step
                // (its stage j at node (C[j] - 1) h_prev / h of this one)
                let back = |j: usize| (C[j] - 1.0) * prev.h / self.h;
                let (nodes, p) = if i == 0 {
                    ([0.0, back(1), back(2)], [(st, 0), (prev, 2), (prev, 3)])
                } else {
                    ([C[0], 0.0, back(1)], [(st, 1), (st, 0), (prev, 2)])
                };
                for (w, (s, p)) in lagrange3(C[i], nodes).into_iter().zip(p) {
                    x += s.values[p] * w;
                    r += s.rates[p] * w;
                }
            }
            _ => {
                for &(p, w) in PREDICTOR[i] {
                    x += st.values[p] * w;
                    r += st.rates[p] * w;
                }
            }
        }
        x + self.winv * (base + r * self.hg - x)
    }
}

const SAFETY: f64 = 0.9;
const FAC_MIN: f64 = 0.2;
const FAC_MAX: f64 = 5.0;
/// A step reuses the Jacobian of the step before when the Newton iterations of that one contracted
/// at least this fast (Hairer's criterion, whose default is 1e-3; the plant's slip transients change
/// the Jacobian within a millisecond, and 3e-4 balances the evaluations saved against the extra
/// iterations). A Newton failure with a reused Jacobian is retried with a fresh one.
pub const JACOBIAN_REUSE_THETA: f64 = 3e-4;
/// A step up to this factor longer than the proposal lands on the end of the span rather than
/// leaving a second, short step (the proposal carries the safety factor 0.9 and the error test
/// still decides; a retry after a rejection is never stretched).
const LANDING_STRETCH: f64 = 1.1;

/// Advances `y` over a span of `span` seconds (the communication step) with error-controlled internal
/// steps, landing exactly on the end. `mem.h_next` is used as the first try and updated with the
/// proposal for the next call, `mem.h_restart` with the proposal after the first step, and
/// `mem.jacobian` with the Jacobian the next call may reuse. On error `y` and `mem` are left
/// untouched.
pub fn integrate<S: SplitSystem>(
    sys: &S,
    y: &mut SplitState,
    mem: &mut Memory,
    span: f64,
    tol: &Tolerances,
) -> Result<StepStats, IntegratorError> {
    if !span.is_finite() || span < 0.0 {
        return Err(IntegratorError::NonFinite(format!("communication step {span} must be finite and >= 0")));
    }
    if !y.is_finite() {
        return Err(IntegratorError::NonFinite(format!("state {y:?}")));
    }
    tol.validate().map_err(IntegratorError::NonFinite)?;
    if span == 0.0 {
        return Ok(StepStats::default());
    }
    let mut run = Integration::start(sys, y, mem, span, tol);
    run.advance_to_end()?;
    run.finish(y, mem);
    Ok(run.stats)
}

/// The state of one call of [`integrate`] between its internal steps.
struct Integration<'a, S> {
    sys: &'a S,
    tol: &'a Tolerances,
    /// Length of the span, s.
    span: f64,
    /// Time reached into the span, s.
    t: f64,
    /// State at `t`.
    y0: SplitState,
    /// Newton contraction estimate.
    eta: f64,
    /// Proposed next internal step, s.
    h: f64,
    /// Proposal after the first accepted step of this call (until then, that of the last call), s.
    h_restart: f64,
    /// Rate at `y0`, set at the start of every step (kept over rejections).
    f0: Vector3<f64>,
    /// Jacobian used for the iteration matrix of the steps from `y0`.
    j: Matrix3<f64>,
    /// The Jacobian the next step may reuse (that of the last step, when its Newton iterations contracted fast).
    reusable: Option<Matrix3<f64>>,
    /// True when `j` was evaluated at `y0` (false when reused from the step before).
    current: bool,
    /// True when `f0` and `j` are set for `y0`.
    fresh: bool,
    /// The stages of the last accepted step of this call.
    previous: Option<Stages>,
    /// True when the last attempt was rejected or failed.
    last_rejected: bool,
    /// Steps attempted in this call.
    attempts: u64,
    stats: StepStats,
}

impl<'a, S: SplitSystem> Integration<'a, S> {
    /// A call starting at `y` with the memory `mem` of the last one: the first step is `mem.h_next`
    /// (`tol.h_initial` when it is not a positive number), at most `tol.h_max`.
    fn start(sys: &'a S, y: &SplitState, mem: &Memory, span: f64, tol: &'a Tolerances) -> Self {
        let valid = |h: f64| h.is_finite() && h > 0.0;
        let eta = if mem.eta.is_finite() && mem.eta >= 0.0 { mem.eta } else { 1.0 };
        let h = if valid(mem.h_next) { mem.h_next } else { tol.h_initial };
        let h = h.min(tol.h_max);
        let h_restart = if valid(mem.h_restart) { mem.h_restart.min(tol.h_max) } else { h };
        Self {
            sys,
            tol,
            span,
            t: 0.0,
            y0: *y,
            eta,
            h,
            h_restart,
            f0: Vector3::zeros(),
            j: Matrix3::zeros(),
            reusable: mem.jacobian.map(|a| Matrix3::from_fn(|r, c| a[r][c])),
            current: false,
            fresh: false,
            previous: None,
            last_rejected: false,
            attempts: 0,
            stats: StepStats::default(),
        }
    }

    /// Takes internal steps until the end of the span is reached.
    fn advance_to_end(&mut self) -> Result<(), IntegratorError> {
        loop {
            let remaining = self.span - self.t;
            if remaining <= 0.0 {
                return Ok(());
            }
            self.attempts += 1;
            if self.attempts > self.tol.max_steps_per_call {
                return Err(IntegratorError::TooManySteps { t: self.t, steps: self.tol.max_steps_per_call });
            }
            let (h_step, landing) = self.step_size(remaining);
            if !landing && h_step < self.tol.h_min {
                return Err(IntegratorError::StepTooSmall { h: h_step, t: self.t });
            }
            if !self.fresh {
                self.evaluate_start()?;
            }
            match self.attempt(h_step) {
                Some(att) => self.conclude(&att, h_step, landing),
                None => self.newton_failed(h_step, remaining)?,
            }
        }
    }

    /// The size of the next step with `remaining` seconds left, and whether it lands on the end:
    /// the proposal, stretched to land (not after a rejection: the retry is shorter than the
    /// rejected step, so it makes progress) or halved to avoid a sliver at the end.
    fn step_size(&self, remaining: f64) -> (f64, bool) {
        let h = self.h;
        let landing = h * if self.last_rejected { 1.0 } else { LANDING_STRETCH } >= remaining;
        let h_step = if landing {
            remaining
        } else if h > 0.5 * remaining {
            0.5 * remaining // avoid a sliver at the end
        } else {
            h
        };
        (h_step, landing)
    }

    /// Sets the rate `f0` and the Jacobian `j` at `y0`: a fresh evaluation of both, or the reusable
    /// Jacobian with the last stage rate of the step before (a rate evaluation after a call
    /// boundary). Fails when the rate is not finite.
    fn evaluate_start(&mut self) -> Result<(), IntegratorError> {
        let v = Vector3::from(self.y0.v);
        if let Some(old) = self.reusable {
            // within the call the last stage rate is the rate at y0 (stiffly accurate), to the
            // Newton tolerance, which is all the predictors need; after a call boundary the
            // inputs may have changed
            self.j = old;
            self.f0 = match &self.previous {
                Some(prev) => prev.rates[5],
                None => {
                    self.stats.rhs_evals += 1;
                    self.sys.fast_rate(&v)
                }
            };
            self.current = false;
        } else {
            let n;
            (self.f0, self.j, n) = self.sys.fast_rate_and_jacobian(&v);
            self.stats.rhs_evals += n;
            self.stats.jacobian_evals += 1;
            self.current = true;
        }
        let (f0, t) = (self.f0, self.t);
        if !(f0[0].is_finite() && f0[1].is_finite() && f0[2].is_finite()) {
            let at = if t == 0.0 { format!("at state {:?}", self.y0) } else { format!("at {t:e} s into the step") };
            return Err(IntegratorError::NonFinite(format!("right-hand side {f0:?} {at}")));
        }
        self.fresh = true;
        Ok(())
    }

    /// One step of size `h_step` from `y0` with the iteration matrix `I - h_step gamma j`; `None`
    /// when that matrix is singular or the step fails (see [`attempt_step`]).
    fn attempt(&mut self, h_step: f64) -> Option<Attempt> {
        let w = Matrix3::identity() - self.j * (h_step * GAMMA);
        self.stats.factorisations += 1;
        let winv = w.try_inverse()?;
        let (sys, tol, previous) = (self.sys, self.tol, self.previous.as_ref());
        attempt_step(sys, &self.y0, &self.f0, &winv, h_step, tol, &mut self.eta, &mut self.stats, previous)
    }

    /// After a failed attempt of `h_step` with `remaining` seconds left: retries first with a
    /// Jacobian of this point when the one used was reused, then with half the step. Fails when
    /// that half is below `h_min` (and not needed to avoid a sliver at the end).
    fn newton_failed(&mut self, h_step: f64, remaining: f64) -> Result<(), IntegratorError> {
        self.stats.newton_failures += 1;
        self.last_rejected = true;
        if !self.current {
            // first retry with a Jacobian of this point
            self.reusable = None;
            self.fresh = false;
            return Ok(());
        }
        self.h = 0.5 * h_step;
        if self.h < self.tol.h_min && self.h < 0.5 * remaining {
            return Err(IntegratorError::StepTooSmall { h: self.h, t: self.t });
        }
        Ok(())
    }

    /// Accepts the attempted step `att` of size `h_step` (moving to its end) when its error norm is
    /// at most 1, else rejects it, and sets the next proposal from the error norm (not grown right
    /// after a rejection; not shrunk by a step shortened to land on the end).
    fn conclude(&mut self, att: &Attempt, h_step: f64, landing: bool) {
        // err^(-1/4) as two square roots (the order-3 estimate scales as h^4)
        let fac = if att.err > 0.0 { SAFETY / att.err.sqrt().sqrt() } else { FAC_MAX };
        if att.err > 1.0 {
            self.stats.rejections += 1;
            self.h = h_step * fac.clamp(FAC_MIN, 1.0);
            self.last_rejected = true;
            return;
        }
        self.stats.steps += 1;
        self.t = if landing { self.span } else { self.t + h_step };
        self.y0 = att.y1;
        self.previous = Some(att.stages);
        self.fresh = false;
        self.reusable = (att.theta <= JACOBIAN_REUSE_THETA).then_some(self.j);
        let mut fac = fac.clamp(FAC_MIN, FAC_MAX);
        if self.last_rejected {
            fac = fac.min(1.0);
        }
        let h_new = h_step * fac;
        if self.stats.steps == 1 {
            // the first step of this call
            self.h_restart = h_new.min(self.tol.h_max);
        }
        // a step shortened to land on the end does not shrink the proposal
        let h = if h_step < self.h && fac >= 1.0 { h_new.max(self.h) } else { h_new };
        self.h = h.min(self.tol.h_max);
        self.last_rejected = false;
    }

    /// Writes the state reached into `y`, and the proposals, the contraction estimate and the
    /// reusable Jacobian into `mem`.
    fn finish(&self, y: &mut SplitState, mem: &mut Memory) {
        *y = self.y0;
        mem.h_next = self.h;
        mem.h_restart = self.h_restart;
        mem.eta = self.eta;
        // row by row (the matrix stores its columns)
        mem.jacobian = self.reusable.map(|m| m.transpose().into());
    }
}

#[cfg(test)]
mod tests;
