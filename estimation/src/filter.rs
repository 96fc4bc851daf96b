//! Extended Kalman filter for the pose and twist of C (paper section 3.1).
//!
//! State `[x, y, theta, v, v_lat, omega, s_l, s_r, mu_t]`: pose and body-frame twist of C, the slip
//! ratio of each track and the ground's lateral friction coefficient. The strapdown accelerations
//! are *inputs* of the process model (see [`model`]); the slips are first-order Gauss-Markov
//! processes (`slip_std`, `slip_corr_time`), so the encoders enter with their white noise only;
//! mu_t is a random walk held in its physical range (see [`LateralAid`]), learnt through the
//! lateral aid.
//!
//! **Timing.** [`Estimator::update`] takes the readings of one communication point `t`: it
//! propagates the posterior from the previous point to `t` with those readings (a step mean covers
//! exactly that interval, see [`AccModel`]), corrects it, and commits it. [`Estimator::predict`]
//! extrapolates the posterior to a later time with the last readings held, without changing it:
//! that is what a co-simulation unit without direct feedthrough outputs at the end of its step.
//! No reading is ever used before it is given, and the result of a call depends only on the
//! readings passed so far, never on when they are read back.
//!
//! Corrections, in this order (sequential scalar updates, Joseph form, see [`measure`]):
//! * the strapdown's `theta_dot^2` (the magnitude of the yaw rate), only where `|omega|` is well
//!   clear of zero, so it never decides the sign (the integrated `theta_ddot` and the encoders do);
//! * the encoders, `r w_k = V_k + s_k max(|r w_k|, |V_k|, v_eps)` (the plant's slip ratio solved
//!   for the sprocket speed); an innovation beyond 4 sigma is a slip jump, absorbed by the slip;
//! * at low speed, when the encoders are not fused with slip states, the encoders as track speeds;
//! * the lateral aid, when enabled: the lateral velocity, or at full sliding mu_t, from the
//!   footprint friction;
//! * a GPS fix, with the antenna's lever arm and the fix's age.
//!
//! **Consistency.** The covariance it reports is tested with [`crate::consistency`] (Bar-Shalom's
//! NEES test over independent runs): on the synthetic manoeuvres of its tests the pose passes (64
//! runs of 42 s), and the test rejects the same runs' covariance multiplied by 0.8 or 1.25. The
//! terrain state `mu_t` is conservative by design (its NEES about 0.26 for 1 on the paper's turn
//! in the three-FMU loop): its random walk anticipates ground that changes, and the lateral aid's
//! model-error terms cover mismatches the matched plant does not have.

pub mod measure;
pub mod model;
mod settings;

pub use model::{max_interval, MAX_SUBSTEP, MAX_SUBSTEPS};
pub use settings::{
    drift_bound, ema_chi_square_bound, health_bound, standard_normal_quantile, AccModel, Consistency, Estimate,
    FilterSettings, GpsFix, InitialState, LateralAid, Readings, SensorGeometry, ACC_NIS_WINDOW, ACC_STD_FLOOR,
    AID_AVERAGING_MAX, AID_NIS_WINDOW, DRIFT_WINDOW, ENC_STD_FLOOR, GPS_STD_FLOOR, HEALTH_FALSE_ALARM, NIS_WINDOW,
    PSD_FULL_INTERVAL, YAW_RATE_MAGNITUDE_MIN,
};

use crate::strapdown::{Strapdown, StrapdownSolution};
use model::{Belief, Inputs, Moments, ProcessNoise, StateMat, StateVec, IMU, IS, ITH, IV, IVL, IW, IX, IY};
use nalgebra::SMatrix;
use serde::{Deserialize, Serialize};
use vehicle::{PlanarState, Pose, Twist};

/// Std of the position before any GPS fix when no initial position is given, m.
pub const UNKNOWN_POSITION_STD: f64 = 1e3;
/// Normalised innovation squared above which an encoder reading is taken as a slip jump (4 sigma).
pub const SLIP_JUMP_GATE: f64 = 16.0;
/// Sprocket track speed `r w` below which the encoders are read as track speeds (without slip)
/// when they are not fused with slip states, m/s (see [`FilterSettings::low_speed_encoders`]).
pub const LOW_SPEED: f64 = 0.05;
/// Std added to a slow track's encoder reading for the slip and the model, m/s.
pub const LOW_SPEED_SLIP_FLOOR: f64 = 1e-3;
/// Readings may be stamped this much before the posterior's time (rounding of accumulated
/// communication times), s.
const TIME_TOLERANCE: f64 = 1e-9;

/// Slip angle alpha = atan(v_lat/v) (eq. 1a), 0 at rest: the plant's own definition.
pub fn slip_angle(v: f64, v_lat: f64) -> f64 {
    vehicle::dynamics::slip_angle(&Twist { v, v_lat, omega: 0.0 })
}

/// Strapdown solution as process inputs `[a_Cx, a_Cy, theta_ddot]`.
fn inputs(sol: &StrapdownSolution) -> Inputs {
    [sol.a_c[0], sol.a_c[1], sol.theta_ddot]
}

/// The estimator: the EKF and what it has seen, serializable for FMU state saving.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Estimator {
    geometry: SensorGeometry,
    settings: FilterSettings,
    init: InitialState,
    strapdown: Strapdown,
    /// Posterior mean and covariance at `time` (meaningful once `time` is set).
    posterior: Belief,
    /// Time of the posterior, s; `None` before the first readings.
    time: Option<f64>,
    /// Strapdown solution of the last readings.
    last: StrapdownSolution,
    consistency: Consistency,
    updates: u64,
}

impl Estimator {
    /// Builds the estimator; the position is taken from `init` or, if `None`, from the first fix.
    pub fn new(geometry: SensorGeometry, settings: FilterSettings, init: InitialState) -> Result<Self, String> {
        let strapdown = Strapdown::new(geometry.mounting.acc_positions)?;
        geometry.validate()?;
        settings.validate()?;
        init.validate()?;
        let last = StrapdownSolution { a_c: [0.0; 2], theta_ddot: 0.0, theta_dot_sq: 0.0, residual_norm: 0.0 };
        Ok(Self {
            geometry,
            settings,
            init,
            strapdown,
            posterior: Belief { s: StateVec::zeros(), p: StateMat::zeros() },
            time: None,
            last,
            consistency: Consistency::default(),
            updates: 0,
        })
    }

    /// The sensor geometry.
    pub fn geometry(&self) -> &SensorGeometry {
        &self.geometry
    }
    /// The filter settings.
    pub fn settings(&self) -> &FilterSettings {
        &self.settings
    }
    /// The strapdown array.
    pub fn strapdown(&self) -> &Strapdown {
        &self.strapdown
    }
    /// Time of the posterior, s (`None` before the first readings).
    pub fn time(&self) -> Option<f64> {
        self.time
    }
    /// Number of readings processed.
    pub fn updates(&self) -> u64 {
        self.updates
    }
    /// True once readings have been processed.
    pub fn is_initialised(&self) -> bool {
        self.time.is_some()
    }

    /// The belief before any readings: at `init.position`, else at the antenna fix `fix` with the
    /// lever arm removed (its heading uncertainty mapped through the lever arm), else unknown.
    fn prior(&self, fix: Option<[f64; 2]>) -> Belief {
        let i = &self.init;
        let gps_var = self.settings.gps_var();
        let (pos, pos_var, arm_var) = match (i.position, fix) {
            (Some(p), _) => {
                let sd = if i.position_std > 0.0 { i.position_std } else { gps_var.sqrt() };
                (p, sd * sd, false)
            }
            (None, Some(f)) => {
                let (l, _) = measure::lever(i.theta, self.geometry.mounting.gps_lever_arm);
                ([f[0] - l[0], f[1] - l[1]], gps_var, true)
            }
            (None, None) => ([0.0; 2], UNKNOWN_POSITION_STD.powi(2), false),
        };
        let mut s = StateVec::zeros();
        s[IX] = pos[0];
        s[IY] = pos[1];
        s[ITH] = i.theta;
        s[IV] = i.twist[0];
        s[IVL] = i.twist[1];
        s[IW] = i.twist[2];
        let tw = i.twist_std.max(1e-6).powi(2);
        let th = i.theta_std.max(1e-9).powi(2);
        let sv = self.settings.slip_var();
        let aid = self.friction_model();
        s[IMU] = aid.mu_t;
        let mv = aid.mu_t_std.powi(2);
        let mut p = StateMat::from_diagonal(&StateVec::from([pos_var, pos_var, th, tw, tw, tw, sv, sv, mv]));
        if arm_var {
            // C = antenna - R(theta) r_g: the heading's uncertainty moves C along dR r_g
            let (_, dl) = measure::lever(i.theta, self.geometry.mounting.gps_lever_arm);
            for a in 0..2 {
                for c in 0..2 {
                    p[(a, c)] += dl[a] * dl[c] * th;
                }
                p[(a, ITH)] = -dl[a] * th;
                p[(ITH, a)] = -dl[a] * th;
            }
        }
        Belief { s, p }
    }

    fn process_noise(&self, interval: f64) -> ProcessNoise {
        let s = &self.settings;
        let uc = self.strapdown.unit_covariance();
        // the readings' white noise as a PSD: its variance times the interval it stands for
        // (the readings held over an interval stand for one as long: at a constant step the same)
        let var = s.acc_var_over(interval);
        let mut q = SMatrix::<f64, 3, 3>::from_fn(|i, j| uc[i][j] * var * interval);
        let share = FilterSettings::psd_share(interval);
        q[(0, 0)] += s.accel_psd * share;
        q[(1, 1)] += s.accel_psd * share;
        q[(2, 2)] += s.yaw_accel_psd * share;
        let aid = self.friction_model();
        let rate = if self.consistency.ground_change { aid.mu_t_change_std } else { aid.mu_t_rate_std };
        let mu_t_psd = if aid.learns() { rate * rate } else { 0.0 };
        ProcessNoise { inputs: q, slip_var: s.slip_var(), slip_tau: s.slip_corr_time, mu_t_psd }
    }

    /// The footprint-friction model of the filter's mu_t: the lateral aid's, or (aid off) the
    /// default one held at its prior.
    fn friction_model(&self) -> LateralAid {
        self.settings.lateral_aid.unwrap_or(LateralAid { mu_t_std: 0.0, ..LateralAid::default() })
    }

    /// The estimate before any readings, at the antenna position `gps` (or `init.position`), for
    /// time `t`.
    pub fn initial_estimate(&self, t: f64, gps: [f64; 2]) -> Estimate {
        self.prior_estimate(t, Some(gps))
    }

    /// Processes the readings taken at time `t`, s: propagates the posterior from the previous
    /// readings' time to `t` (the first readings initialise it), corrects it and commits it. On
    /// `Err` nothing changes: non-finite readings, readings older than the posterior, an interval
    /// longer than [`max_interval`], or a non-finite result (readings far out of range).
    pub fn update(&mut self, t: f64, r: &Readings) -> Result<(), String> {
        let next = self.posterior_after(t, r)?;
        self.commit(next);
        Ok(())
    }

    /// [`Estimator::update`] with the readings taken at `t`, then [`Estimator::predict`] to
    /// `t_out`: the step of a unit without direct feedthrough. On `Err` of either nothing changes.
    pub fn step(&mut self, t: f64, r: &Readings, t_out: f64) -> Result<Estimate, String> {
        let next = self.posterior_after(t, r)?;
        let out = self.extrapolate(&next, t_out)?;
        self.commit(next);
        Ok(out)
    }

    /// What [`Estimator::update`] commits, without committing it.
    fn posterior_after(&self, t: f64, r: &Readings) -> Result<Posterior, String> {
        r.validate()?;
        if !t.is_finite() {
            return Err(format!("time of the readings {t} is not finite"));
        }
        let sol = self.strapdown.solve(&r.acc);
        let u1 = inputs(&sol);
        let (mut b, dt) = match self.time {
            None => (self.prior(r.gps.map(|f| f.position)), 0.0),
            Some(t0) => {
                let dt = interval(t0, t, "readings taken at")?;
                let u0 = match self.settings.acc_model {
                    AccModel::StepMean | AccModel::PointHold => u1,
                    AccModel::PointLinear => inputs(&self.last),
                };
                let mut b = self.posterior.clone();
                model::propagate_in_place(&mut b, &u0, &u1, dt, &self.process_noise(dt))?;
                (b, dt)
            }
        };
        let consistency = self.correct(&mut b, &sol, r, dt);
        if !b.is_finite() {
            return Err(format!("the estimate at t = {t} s became non-finite (readings far out of range?)"));
        }
        Ok(Posterior { t, belief: b, last: sol, consistency })
    }

    fn commit(&mut self, next: Posterior) {
        self.posterior = next.belief;
        self.time = Some(next.t);
        self.last = next.last;
        self.consistency = next.consistency;
        self.updates += 1;
    }

    /// Applies the corrections of one set of readings covering the interval `dt` to `b`; returns
    /// the updated consistency monitor.
    fn correct(&self, b: &mut Belief, sol: &StrapdownSolution, r: &Readings, dt: f64) -> Consistency {
        let s = &self.settings;
        let uc = self.strapdown.unit_covariance();
        let mut c = self.consistency;
        let (mu_t_before, mu_t_var_before) = (b.s[IMU], b.p[(IMU, IMU)]);
        let acc_var = s.acc_var_over(dt);
        c.acc_nis = sol.residual_norm.powi(2) / acc_var;
        if self.updates == 0 {
            c.acc_nis_mean = 2.0; // the mean of a matched array: the running mean starts there
        } else {
            c.acc_nis_weight = (dt / ACC_NIS_WINDOW).clamp(0.0, 1.0);
            c.acc_nis_mean += c.acc_nis_weight * (c.acc_nis.min(1e6) - c.acc_nis_mean);
        }
        if s.use_yaw_rate_magnitude {
            let d_omega = if s.acc_model == AccModel::StepMean { sol.theta_ddot * dt } else { 0.0 };
            let var = acc_var * uc[3][3];
            measure::yaw_rate_magnitude(b, sol.theta_dot_sq, d_omega, var, YAW_RATE_MAGNITUDE_MIN);
        }
        if s.use_encoders {
            let floor = vehicle::Regularisation::default().v_eps;
            let rr = self.geometry.sprocket_radius;
            let var = rr * rr * s.enc_var();
            let mut nis = 0.0;
            for k in 0..2 {
                nis += measure::encoder(b, k, rr * r.enc[k], self.geometry.tread / 2.0, var, floor, SLIP_JUMP_GATE).nis;
            }
            c.enc_nis = nis / 2.0;
            let w = if self.updates == 0 { 1.0 } else { (dt / NIS_WINDOW).clamp(0.0, 1.0) };
            c.enc_nis_mean += w * (c.enc_nis.min(1e6) - c.enc_nis_mean);
        }
        if s.low_speed_encoders && !s.use_encoders {
            let rr = self.geometry.sprocket_radius;
            if r.enc.iter().all(|w| (rr * w).abs() < LOW_SPEED) {
                let var = rr * rr * s.enc_var() + LOW_SPEED_SLIP_FLOOR.powi(2);
                for k in 0..2 {
                    measure::slow_track(b, k, rr * r.enc[k], self.geometry.tread / 2.0, var, SLIP_JUMP_GATE);
                }
            }
        }
        if let Some(aid) = &s.lateral_aid {
            let aid = &s.aid_over(aid, dt);
            let (_, nis) = measure::lateral_aid(b, sol.a_c[1], aid, acc_var * uc[1][1]);
            measure::bound_friction(b, aid);
            let w = if self.updates == 0 { 1.0 } else { (dt / AID_NIS_WINDOW).clamp(0.0, 1.0) };
            if nis.is_finite() {
                c.aid_nis_mean += w * (nis.min(1e6) - c.aid_nis_mean);
            }
            // beyond what the aid's own noise explains (its chi-square bound at the false-alarm
            // rate of the health monitors)
            let bound = health_bound(1.0, w.max(1e-6));
            c.ground_change = aid.learns() && w > 0.0 && c.aid_nis_mean > bound;
        }
        // The first fix of a run without an initial position placed the prior: not used twice.
        let placed = self.time.is_none() && self.init.position.is_none();
        if let Some(fix) = r.gps.as_ref().filter(|_| !placed) {
            let nis = measure::gps(b, fix.position, fix.age, self.geometry.mounting.gps_lever_arm, s.gps_var());
            // A re-acquisition (see measure::gps) is not an innovation of the model: not averaged.
            if nis.is_finite() && nis <= measure::GPS_REACQUIRE_NIS {
                c.gps_nis = nis;
                c.gps_fixes += 1;
                let w = 1.0 / (c.gps_fixes as f64).min(NIS_WINDOW);
                c.gps_nis_mean += w * (nis.min(1e6) - c.gps_nis_mean);
            }
        }
        if c.ground_change || dt > AID_AVERAGING_MAX * (1.0 + 1e-9) {
            // mu_t catches up with a step of the ground at mu_t_change_std: the monitor of its
            // walk starts again once it has. Over intervals longer than the aid's averaging the
            // aid's error is the model's own, the same from one reading to the next, and the
            // corrections are not independent: the monitor does not apply there.
            c.mu_t_drift_mean = 0.0;
            c.mu_t_drift_var = 0.0;
        } else if s.lateral_aid.is_some_and(|aid| aid.learns()) {
            // every correction of mu_t by these readings (the aid's, and the GPS's through the
            // covariance), against the variance they took from it
            let w = if self.updates == 0 { 1.0 } else { (dt / DRIFT_WINDOW).clamp(0.0, 1.0) };
            c.record_mu_t_correction(b.s[IMU] - mu_t_before, mu_t_var_before - b.p[(IMU, IMU)], w);
        }
        c
    }

    /// The committed posterior, with what came with it.
    fn committed(&self) -> Option<Posterior> {
        self.time.map(|t| Posterior {
            t,
            belief: self.posterior.clone(),
            last: self.last,
            consistency: self.consistency,
        })
    }

    /// The posterior at the time of the last readings (the prior at the origin before any).
    pub fn posterior(&self) -> Estimate {
        match self.time {
            Some(t) => self.to_estimate(t, &Moments::of(&self.posterior), &self.last, &self.consistency),
            None => self.prior_estimate(0.0, None),
        }
    }

    /// The posterior extrapolated to time `t` >= its own with the last readings held (pure: the
    /// posterior does not change). Err when the interval is negative or longer than
    /// [`max_interval`].
    pub fn predict(&self, t: f64) -> Result<Estimate, String> {
        match self.committed() {
            Some(p) => self.extrapolate(&p, t),
            None => Ok(self.prior_estimate(t, None)),
        }
    }

    /// `p` extrapolated to `t` with its readings held.
    fn extrapolate(&self, p: &Posterior, t: f64) -> Result<Estimate, String> {
        let dt = interval(p.t, t, "cannot predict back to")?;
        let u = inputs(&p.last);
        // (only what the estimate reports: the same numbers as `model::propagate`'s)
        let b = model::propagate_moments(&p.belief, &u, &u, dt, &self.process_noise(dt))?;
        if !b.is_finite() {
            return Err(format!("the prediction to t = {t} s is not finite"));
        }
        Ok(self.to_estimate(t, &b, &p.last, &p.consistency))
    }

    /// The prior (see [`Estimator::prior`]) as an estimate for time `t`.
    fn prior_estimate(&self, t: f64, fix: Option<[f64; 2]>) -> Estimate {
        self.to_estimate(t, &Moments::of(&self.prior(fix)), &self.last, &self.consistency)
    }

    fn to_estimate(&self, t: f64, b: &Moments, sol: &StrapdownSolution, consistency: &Consistency) -> Estimate {
        let sd = |i: usize| b.var[i].max(0.0).sqrt();
        Estimate {
            t,
            planar: PlanarState {
                pose: Pose { x: b.s[IX], y: b.s[IY], theta: b.s[ITH] },
                twist: Twist { v: b.s[IV], v_lat: b.s[IVL], omega: b.s[IW] },
            },
            theta_ddot: sol.theta_ddot,
            alpha: slip_angle(b.s[IV], b.s[IVL]),
            slip: [b.s[IS[0]], b.s[IS[1]]],
            mu_t: b.s[IMU],
            std_mu_t: sd(IMU),
            std_x: sd(IX),
            std_y: sd(IY),
            std_theta: sd(ITH),
            std_v: sd(IV),
            std_omega: sd(IW),
            cov_x_y: b.pose_cov[0],
            cov_x_theta: b.pose_cov[1],
            cov_y_theta: b.pose_cov[2],
            acc_residual: sol.residual_norm,
            consistency: *consistency,
        }
    }
}

/// A posterior with the readings it was corrected with (not yet, or already, committed).
struct Posterior {
    t: f64,
    belief: Belief,
    last: StrapdownSolution,
    consistency: Consistency,
}

/// The interval from `t0` to `t` >= `t0` (within the rounding of accumulated times), s; Err
/// naming `what` when `t` lies before `t0`.
fn interval(t0: f64, t: f64, what: &str) -> Result<f64, String> {
    let dt = t - t0;
    if dt < -TIME_TOLERANCE * t0.abs().max(1.0) {
        return Err(format!("{what} t = {t} s, older than the estimate at {t0} s"));
    }
    Ok(dt.max(0.0))
}

#[cfg(test)]
mod tests;
