//! The plant: state (pose, twist, integrator memory), parameters and tolerances, advanced over a
//! communication step with the drive held constant.

use std::cell::Cell;

use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};

use crate::dynamics::{
    forces, icr_offset, sin_cos_near, slip_angle, track_speeds, twist_rate, Drive, ForceModel, Pose, Twist,
};
use crate::integrator::{integrate, IntegratorError, Memory, SplitState, SplitSystem, StepStats, Tolerances};
use crate::params::PlantParams;
use crate::sensors::{
    accelerometer_integrands, accelerometer_readings, channel, gps_position, gps_sample_index,
    mean_accelerometer_readings, steady_accelerometer_readings, step_means, time_tick, with_noise, GpsHold,
    SensorParams, StepMeans, GPS_INSTANT_TOL,
};
use crate::terramechanics::sprocket_speed_for_slip;

/// Complete dynamic state of the plant; cloning or (de)serialising it and continuing reproduces a run
/// bit for bit.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct PlantState {
    pub pose: Pose,
    pub twist: Twist,
    /// Proposed next internal step of the integrator, s (the first try when the drive is held).
    pub h_next: f64,
    /// First internal step to try when the drive has changed since the last step, s (see
    /// [`Memory::h_restart`]).
    pub h_restart: f64,
    /// Integrator memory: last Newton contraction estimate.
    pub newton_eta: f64,
    /// Integrator memory: the Jacobian of the last internal step, when the next may reuse it (see
    /// [`Memory::jacobian`]).
    pub jacobian: Option<[[f64; 3]; 3]>,
    /// Simulation time of this state, s (drives the sensor noise ticks and the GPS sample instants).
    pub time: f64,
    /// Start time of the run, s: GPS sample k is taken at `start_time + k gps_period`.
    pub start_time: f64,
    /// The GPS sample currently held (sample-and-hold, `gps_period > 0`).
    pub gps_hold: GpsHold,
    /// The last communication step as the accelerometers and encoders read it: its drive and its
    /// means. `None` before the first step (of length > 0): the sensors then read the current twist
    /// held steady, independently of any drive.
    pub last_step: Option<LastStep>,
}

/// The last communication step, as the sensors read it.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct LastStep {
    /// The drive held over the step (the encoders and the point-sampled accelerometers read under it).
    pub drive: Drive,
    /// Means over the step of `a_C`, `omega'` and `omega^2` (the mean accelerometer readings).
    pub means: StepMeans,
}

/// A tracked-vehicle plant: parameters, tolerances and state.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Plant {
    pub params: PlantParams,
    pub tol: Tolerances,
    /// `true` (default): the lateral velocity is a state under the footprint
    /// friction (eq. 20b). `false`: the nonholonomic constraint (13) with
    /// `u = 0` is enforced, `v_lat = 0` at all times (a lateral constraint
    /// force takes whatever is needed), which is the reduced model (33) in
    /// its unicycle case: the model the paper's law was designed on.
    pub lateral_slip: bool,
    /// Sensor geometry and noise (default: exact sensors, see [`SensorParams`]).
    pub sensors: SensorParams,
    pub state: PlantState,
}

/// Why `advance` failed; the state is then unchanged.
#[derive(Clone, Debug, PartialEq)]
pub enum PlantError {
    /// Parameters or tolerances out of range.
    InvalidParameters(String),
    /// A non-finite drive or step size, or a non-finite state.
    InvalidInput(String),
    /// The integrator gave up (step too small, too many steps, non-finite values).
    Integration(IntegratorError),
}

impl std::fmt::Display for PlantError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            PlantError::InvalidParameters(s) => write!(f, "invalid parameters: {s}"),
            PlantError::InvalidInput(s) => write!(f, "invalid input: {s}"),
            PlantError::Integration(e) => write!(f, "integration failed: {e}"),
        }
    }
}

impl std::error::Error for PlantError {}

/// Everything an observer of the plant may want at one instant (SI units, radians).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PlantOutputs {
    /// Inertial position of C, m, and heading, rad.
    pub x: f64,
    pub y: f64,
    pub theta: f64,
    /// Longitudinal body velocity vx, m/s (the `v` of eq. 19 / 33).
    pub v: f64,
    /// Lateral body velocity vy, m/s.
    pub v_lat: f64,
    /// Yaw rate, rad/s.
    pub omega: f64,
    /// Slip angle atan(vy/vx), rad (eq. 1a).
    pub alpha: f64,
    /// Course angle theta + alpha, rad.
    pub beta: f64,
    /// ICR offset u = -vy/omega (regularised), m (eq. 13).
    pub u_icr: f64,
    /// Track slips (eq. 2, normalised).
    pub sigma_l: f64,
    pub sigma_r: f64,
    /// Tractive forces, N.
    pub f_l: f64,
    pub f_r: f64,
    /// Longitudinal resistances, N.
    pub r_l: f64,
    pub r_r: f64,
    /// Lateral friction force, N, and moment about C, N m.
    pub f_y: f64,
    pub m_z: f64,
    /// Track longitudinal speeds, m/s.
    pub v_l: f64,
    pub v_r: f64,
    /// Accelerometer readings: body-frame specific force at the three mounting points, m/s^2 (with
    /// noise): its mean over the last communication step, or its value now when
    /// `acc_point_sample`; before the first step, that of the current twist held steady.
    pub acc: [[f64; 2]; 3],
    /// GPS antenna position (held sample when `gps_period > 0`, with noise), m.
    pub gps: [f64; 2],
    /// Encoder readings: left and right sprocket angular velocities, rad/s (with noise), under the
    /// drive of the last step; before the first step, those of the current twist without slip.
    pub enc: [f64; 2],
}

/// The plant's equations in the integrator's split form, for a held drive.
pub struct PlantSystem<'a> {
    pub model: ForceModel<'a>,
    /// See [`Plant::lateral_slip`].
    pub lateral_slip: bool,
    pub drive: Drive,
    /// A heading with its sine and cosine, from which those of the nearby stage headings follow
    /// ([`sin_cos_near`]); NaN until the first position rate.
    heading: Cell<(f64, f64, f64)>,
}

impl<'a> PlantSystem<'a> {
    /// The plant's equations for the parameters of `model` under `drive`.
    pub fn new(model: ForceModel<'a>, drive: Drive, lateral_slip: bool) -> Self {
        Self { model, lateral_slip, drive, heading: Cell::new((f64::NAN, f64::NAN, f64::NAN)) }
    }

    /// `(sin, cos)` of the heading `theta`: rotated from the cached heading when near it, else
    /// evaluated (and cached).
    fn sin_cos(&self, theta: f64) -> (f64, f64) {
        let (t0, s0, c0) = self.heading.get();
        sin_cos_near(theta, t0, s0, c0).unwrap_or_else(|| {
            let (s, c) = theta.sin_cos();
            self.heading.set((theta, s, c));
            (s, c)
        })
    }

    /// The Jacobian of the twist rate as a matrix, with the lateral row zeroed under the lateral
    /// constraint.
    fn constrained_jacobian(&self, j: &[[f64; 3]; 3]) -> Matrix3<f64> {
        Matrix3::from_fn(|r, c| if r == 1 && !self.lateral_slip { 0.0 } else { j[r][c] })
    }
}

impl SplitSystem for PlantSystem<'_> {
    #[inline(always)]
    fn fast_rate(&self, v: &Vector3<f64>) -> Vector3<f64> {
        let tw = Twist { vx: v[0], vy: v[1], omega: v[2] };
        let r = self.model.twist_rate(&tw, &self.drive);
        Vector3::new(r.vx, if self.lateral_slip { r.vy } else { 0.0 }, r.omega)
    }
    fn fast_jacobian(&self, v: &Vector3<f64>, _f0: &Vector3<f64>) -> (Matrix3<f64>, u64) {
        let j = self.model.twist_jacobian(&Twist { vx: v[0], vy: v[1], omega: v[2] }, &self.drive);
        (self.constrained_jacobian(&j), 0)
    }
    fn fast_rate_and_jacobian(&self, v: &Vector3<f64>) -> (Vector3<f64>, Matrix3<f64>, u64) {
        let (r, j) = self.model.twist_rate_and_jacobian(&Twist { vx: v[0], vy: v[1], omega: v[2] }, &self.drive);
        (Vector3::new(r.vx, if self.lateral_slip { r.vy } else { 0.0 }, r.omega), self.constrained_jacobian(&j), 1)
    }
    #[inline]
    fn angle_rate(&self, v: &Vector3<f64>) -> f64 {
        v[2]
    }
    /// The rotation of eq. (4) (see [`crate::dynamics::pose_rate`]), with the sine and cosine of the
    /// stage heading rotated from those of a nearby heading ([`sin_cos_near`]).
    #[inline]
    fn position_rate(&self, v: &Vector3<f64>, angle: f64) -> [f64; 2] {
        let (s, c) = self.sin_cos(angle);
        [v[0] * c - v[1] * s, v[0] * s + v[1] * c]
    }
    /// The accelerometer integrands at the stage values, which carry the lateral constraint when it is on.
    #[inline]
    fn quadrature_rate(&self, v: &Vector3<f64>) -> [f64; 3] {
        accelerometer_integrands(&Twist { vx: v[0], vy: v[1], omega: v[2] })
    }
}

impl Plant {
    /// A plant at the given initial pose and twist.
    pub fn new(params: PlantParams, tol: Tolerances, pose: Pose, twist: Twist) -> Self {
        let mem = Memory::new(tol.h_initial);
        let gps_hold = GpsHold { index: 0, pose };
        let state = PlantState {
            pose,
            twist,
            h_next: mem.h_next,
            h_restart: mem.h_restart,
            newton_eta: mem.eta,
            jacobian: mem.jacobian,
            time: 0.0,
            start_time: 0.0,
            gps_hold,
            last_step: None,
        };
        Self { params, tol, lateral_slip: true, sensors: SensorParams::default(), state }
    }

    /// Starts the run at time `t0`, s: sets the current and start times and takes GPS sample 0 at the
    /// current pose (call after setting the initial pose, before the first `advance`).
    pub fn set_start_time(&mut self, t0: f64) {
        self.state.time = t0;
        self.state.start_time = t0;
        self.state.gps_hold = GpsHold { index: 0, pose: self.state.pose };
    }

    /// Integrates the plant over `[t, t + h]` (h in s) with `drive` held constant, and records the
    /// step for the sensors ([`PlantState::last_step`]; a step of length 0 records nothing). On error
    /// the state is left exactly as it was before the call.
    pub fn advance(&mut self, drive: &Drive, h: f64) -> Result<StepStats, PlantError> {
        self.params.validate().map_err(PlantError::InvalidParameters)?;
        self.tol.validate().map_err(PlantError::InvalidParameters)?;
        if !drive.is_finite() {
            return Err(PlantError::InvalidInput(format!("drive {drive:?} is not finite")));
        }
        if !(h.is_finite() && h >= 0.0) {
            return Err(PlantError::InvalidInput(format!("communication step {h} must be finite and >= 0")));
        }
        self.sensors.validate().map_err(PlantError::InvalidParameters)?;
        let s = &self.state;
        // The quadratures start from 0 and run over the whole step, across internal steps and the GPS split.
        let mut y = SplitState {
            v: [s.twist.vx, s.twist.vy, s.twist.omega],
            angle: s.pose.theta,
            pos: [s.pose.x, s.pose.y],
            quad: [0.0; 3],
        };
        // A drive that jumped (or a first step) restarts the step-size sequence from the proposal
        // that followed the last jump; a held drive continues where the last step ended.
        let held = matches!(&s.last_step, Some(last) if same_drive(&last.drive, drive));
        let h_first = if held { s.h_next } else { s.h_restart };
        let mut mem = Memory { h_next: h_first, h_restart: s.h_restart, eta: s.newton_eta, jacobian: s.jacobian };
        let sys = PlantSystem::new(ForceModel::new(&self.params), *drive, self.lateral_slip);
        let (t, t0, period) = (s.time, s.start_time, self.sensors.gps_period);
        let t_end = t + h;
        let mut hold = s.gps_hold;
        let k_end = gps_sample_index(t_end, t0, period);
        let pose_of = |y: &SplitState| Pose { x: y.pos[0], y: y.pos[1], theta: y.angle };
        let mut stats = StepStats::default();
        if period > 0.0 && k_end > hold.index {
            // Only the last sample instant inside the step matters for the held output: split there.
            let t_k = t0 + k_end as f64 * period;
            let first = (t_k - t).clamp(0.0, h);
            let slack = GPS_INSTANT_TOL * period;
            if first <= slack {
                // the instant is (within rounding) the start of the step
                hold = GpsHold { index: k_end, pose: pose_of(&y) };
                stats = integrate(&sys, &mut y, &mut mem, h, &self.tol).map_err(PlantError::Integration)?;
            } else if h - first <= slack {
                // ... or its end
                stats = integrate(&sys, &mut y, &mut mem, h, &self.tol).map_err(PlantError::Integration)?;
                hold = GpsHold { index: k_end, pose: pose_of(&y) };
            } else {
                stats.add(&integrate(&sys, &mut y, &mut mem, first, &self.tol).map_err(PlantError::Integration)?);
                hold = GpsHold { index: k_end, pose: pose_of(&y) };
                // the second part continues the first (no jump there): keep the first part's restart
                let h_restart = mem.h_restart;
                stats.add(&integrate(&sys, &mut y, &mut mem, h - first, &self.tol).map_err(PlantError::Integration)?);
                mem.h_restart = h_restart;
            }
        } else {
            stats = integrate(&sys, &mut y, &mut mem, h, &self.tol).map_err(PlantError::Integration)?;
        }
        let twist = Twist { vx: y.v[0], vy: y.v[1], omega: y.v[2] };
        let last_step = if h > 0.0 {
            Some(LastStep { drive: *drive, means: step_means(&s.twist, &twist, &y.quad, h) })
        } else {
            s.last_step
        };
        self.state = PlantState {
            pose: pose_of(&y),
            twist,
            h_next: mem.h_next,
            h_restart: mem.h_restart,
            newton_eta: mem.eta,
            jacobian: mem.jacobian,
            time: t_end,
            start_time: t0,
            gps_hold: hold,
            last_step,
        };
        Ok(stats)
    }

    /// Outputs at the current state: forces and slips for the given drive; the sensor readings from the
    /// state alone (the last step's drive and means, see [`Plant::sensor_readings`]), never from `drive`.
    pub fn outputs(&self, drive: &Drive) -> PlantOutputs {
        let p = &self.params;
        let s = &self.state;
        let f = forces(p, &s.twist, drive);
        let (v_l, v_r) = track_speeds(&s.twist, p.vehicle.b);
        let alpha = slip_angle(&s.twist);
        let (acc, gps, enc) = self.sensor_readings_with(Some((drive, &f)));
        PlantOutputs {
            x: s.pose.x,
            y: s.pose.y,
            theta: s.pose.theta,
            v: s.twist.vx,
            v_lat: s.twist.vy,
            omega: s.twist.omega,
            alpha,
            beta: s.pose.theta + alpha,
            u_icr: icr_offset(&s.twist),
            sigma_l: f.sigma_l,
            sigma_r: f.sigma_r,
            f_l: f.f_l,
            f_r: f.f_r,
            r_l: f.r_l,
            r_r: f.r_r,
            // Without lateral slip F_y is the constraint force that keeps v_lat = 0.
            f_y: if self.lateral_slip { f.f_y } else { p.vehicle.m * s.twist.omega * s.twist.vx },
            m_z: f.m_z,
            v_l,
            v_r,
            acc,
            gps,
            enc,
        }
    }

    /// Sensor readings (accelerometers, GPS, encoders) at the current state and time, noise included.
    ///
    /// They depend on the state only, never on a drive about to act: after a step, the accelerometers
    /// read the step's mean specific force (or, with `acc_point_sample`, the specific force now under
    /// the step's drive) and the encoders the sprocket speeds of the step's drive; before the first
    /// step both read the current twist held steady (zero rates, zero slip).
    pub fn sensor_readings(&self) -> ([[f64; 2]; 3], [f64; 2], [f64; 2]) {
        self.sensor_readings_with(None)
    }

    /// [`Plant::sensor_readings`], reusing the forces `known.1` at the current state when `known.0` is
    /// the last step's drive.
    fn sensor_readings_with(
        &self,
        known: Option<(&Drive, &crate::dynamics::Forces)>,
    ) -> ([[f64; 2]; 3], [f64; 2], [f64; 2]) {
        let p = &self.params;
        let s = &self.state;
        let sn = &self.sensors;
        let tick = time_tick(s.time);
        let (mut acc, w) = match &s.last_step {
            None => (
                steady_accelerometer_readings(&s.twist, &sn.acc_positions),
                steady_encoder_speeds(&s.twist, p.vehicle.b, p.vehicle.r),
            ),
            Some(last) => {
                let f = match known {
                    Some((d, f)) if same_drive(d, &last.drive) => *f,
                    _ => forces(p, &s.twist, &last.drive),
                };
                let acc = if sn.acc_point_sample {
                    // The plant's own accelerations (eq. 20), with the lateral constraint when it is on.
                    let mut rate = twist_rate(p, &s.twist, &f);
                    if !self.lateral_slip {
                        rate.vy = 0.0;
                    }
                    accelerometer_readings(&s.twist, &rate, &sn.acc_positions)
                } else {
                    mean_accelerometer_readings(&last.means, &sn.acc_positions)
                };
                (acc, encoder_speeds(p, &s.twist, &last.drive, &f))
            }
        };
        for (a, ch) in acc.iter_mut().zip(channel::ACC.iter()) {
            for axis in 0..2 {
                a[axis] = with_noise(a[axis], sn.acc_noise_std, sn.seed, ch[axis], tick);
            }
        }
        let (gps_pose, gps_tick) =
            if sn.gps_period > 0.0 { (s.gps_hold.pose, s.gps_hold.index) } else { (s.pose, tick) };
        let g = gps_position(&gps_pose, &sn.gps_offset);
        let gps = [
            with_noise(g[0], sn.gps_noise_std, sn.seed, channel::GPS_X, gps_tick),
            with_noise(g[1], sn.gps_noise_std, sn.seed, channel::GPS_Y, gps_tick),
        ];
        let enc = [
            with_noise(w[0], sn.enc_noise_std, sn.seed, channel::ENC_L, tick),
            with_noise(w[1], sn.enc_noise_std, sn.seed, channel::ENC_R, tick),
        ];
        (acc, gps, enc)
    }
}

/// True when `a` and `b` are the same drive bit for bit (so that forces computed for one hold for the other).
fn same_drive(a: &Drive, b: &Drive) -> bool {
    match (*a, *b) {
        (Drive::SprocketSpeeds { omega_l: a1, omega_r: a2 }, Drive::SprocketSpeeds { omega_l: b1, omega_r: b2 })
        | (Drive::TractiveForces { f_l: a1, f_r: a2 }, Drive::TractiveForces { f_l: b1, f_r: b2 }) => {
            a1.to_bits() == b1.to_bits() && a2.to_bits() == b2.to_bits()
        }
        _ => false,
    }
}

/// Noise-free encoder readings of the twist held steady without slip: `[V_l, V_r] / r`, rad/s.
pub fn steady_encoder_speeds(twist: &Twist, b: f64, r: f64) -> [f64; 2] {
    let (v_l, v_r) = track_speeds(twist, b);
    [v_l / r, v_r / r]
}

/// Noise-free encoder readings (left, right sprocket speeds, rad/s): the commanded speeds for a
/// sprocket drive; for a force drive, the sprocket speed that would produce the developed slip
/// (`f.sigma_*`, eq. 23 inverted) at the track's speed (eq. 2 inverted), i.e. what an encoder would
/// read if the force were produced by that slip (very large, but finite, when the force saturates).
pub fn encoder_speeds(p: &PlantParams, twist: &Twist, drive: &Drive, f: &crate::dynamics::Forces) -> [f64; 2] {
    match *drive {
        Drive::SprocketSpeeds { omega_l, omega_r } => [omega_l, omega_r],
        Drive::TractiveForces { .. } => {
            let (v_l, v_r) = track_speeds(twist, p.vehicle.b);
            let (r, e) = (p.vehicle.r, p.reg.v_eps);
            [sprocket_speed_for_slip(f.sigma_l, v_l, r, e), sprocket_speed_for_slip(f.sigma_r, v_r, r, e)]
        }
    }
}

#[cfg(test)]
mod lateral_constraint_tests {
    use super::*;

    #[test]
    fn without_lateral_slip_the_vehicle_turns_about_c_like_a_unicycle() {
        // Reduced model (33) with u = 0: no sideways velocity ever, and in a
        // steady turn the turning moment balances Wong's full mu_t W l / 4 plus
        // the resistances' moment (both tracks forward: none).
        let mut plant = Plant::new(PlantParams::default(), Tolerances::default(), Pose::default(), Twist::default());
        plant.lateral_slip = false;
        let drive = Drive::SprocketSpeeds { omega_l: 17.5, omega_r: 14.5 };
        for _ in 0..5000 {
            plant.advance(&drive, 1e-3).unwrap();
            assert_eq!(plant.state.twist.vy, 0.0);
        }
        let out = plant.outputs(&drive);
        let p = PlantParams::default();
        let wong = p.terrain.mu_t * p.weight() * p.vehicle.l / 4.0;
        assert!(out.omega > 0.1);
        assert!(
            ((out.f_l - out.f_r) * p.vehicle.b / 2.0 - wong).abs() < 1e-3 * wong,
            "{} vs {wong}",
            (out.f_l - out.f_r) * p.vehicle.b / 2.0
        );
        assert!((out.f_y - p.vehicle.m * out.omega * out.v).abs() < 1e-9 * out.f_y.abs());
        assert_eq!(out.u_icr, 0.0);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dynamics::{kinetic_energy, twist_rate};
    use crate::terramechanics::slip_for_traction;

    fn plant_at(twist: Twist) -> Plant {
        Plant::new(PlantParams::default(), Tolerances::default(), Pose::default(), twist)
    }

    fn run(p: &mut Plant, drive: Drive, t_end: f64, h: f64) -> StepStats {
        let n = (t_end / h).round() as usize;
        let mut total = StepStats::default();
        for _ in 0..n {
            total.add(&p.advance(&drive, h).unwrap());
        }
        total
    }

    fn sprockets(l: f64, r: f64) -> Drive {
        Drive::SprocketSpeeds { omega_l: l, omega_r: r }
    }

    /// Eq. (23) as printed (driving, i > 0).
    fn naive_eq23(i: f64, fm: f64, l: f64, k: f64) -> f64 {
        fm * (1.0 - k / (i * l) * (1.0 - (-i * l / k).exp()))
    }

    fn bisect(f: impl Fn(f64) -> f64, mut lo: f64, mut hi: f64) -> f64 {
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            if f(mid) > 0.0 {
                hi = mid;
            } else {
                lo = mid;
            }
        }
        0.5 * (lo + hi)
    }

    #[test]
    fn t1_straight_run_settles_at_traction_equal_resistance() {
        let mut p = plant_at(Twist::default());
        let w = 16.0;
        run(&mut p, sprockets(w, w), 5.0, 1e-3);
        let pr = PlantParams::default();
        let (fm, l, k) = (pr.max_traction(), pr.vehicle.l, pr.terrain.k);
        let target = pr.terrain.mu_l * pr.weight() / 2.0;
        let s_star = bisect(|s| naive_eq23(s, fm, l, k) - target, 1e-12, 1.0);
        let v_star = pr.vehicle.r * w * (1.0 - s_star);
        let tw = p.state.twist;
        eprintln!("t1: vx {} vs closed form {v_star} (s* = {s_star}), rel {:e}", tw.vx, (tw.vx - v_star) / v_star);
        assert!(((tw.vx - v_star) / v_star).abs() < 1e-6, "vx {} vs {v_star}", tw.vx);
        assert!(tw.vy.abs() < 1e-12 && tw.omega.abs() < 1e-12, "{tw:?}");
        assert!(p.state.pose.y.abs() < 1e-9 && p.state.pose.theta.abs() < 1e-12);
    }

    #[test]
    fn t2_spin_in_place_moment_balance() {
        let mut p = plant_at(Twist::default());
        let d = sprockets(4.0, -4.0);
        run(&mut p, d, 5.0, 1e-3);
        let o = p.outputs(&d);
        let pr = PlantParams::default();
        let (w, l, b) = (pr.weight(), pr.vehicle.l, pr.vehicle.b);
        let want = pr.terrain.mu_t * w * l / 4.0 + pr.terrain.mu_l * w * b / 2.0;
        let got = (o.f_l - o.f_r) * b / 2.0;
        eprintln!("t2: (F_l - F_r) b/2 = {got} vs {want}, rel {:e}; omega {}", (got - want) / want, o.omega);
        assert!(((got - want) / want).abs() < 1e-3, "{got} vs {want}");
        assert!(o.v.abs() < 1e-9 && o.v_lat.abs() < 1e-9 && o.u_icr.abs() < 1e-6, "{o:?}");
        assert!(o.omega > 0.0, "left forward, right backward turns towards +theta");
    }

    /// Sprocket speeds for the steady turn at vx, omega (chosen with the crate's inverses; the checks
    /// below do not depend on how the input was found).
    fn turn_drive(vx: f64, omega: f64) -> Drive {
        let pr = PlantParams::default();
        let (m, g, l, b) = (pr.vehicle.m, pr.terrain.g, pr.vehicle.l, pr.vehicle.b);
        let (w, mu_t) = (pr.weight(), pr.terrain.mu_t);
        let u = vx * omega.abs() * l / (2.0 * mu_t * g);
        let vy = -u * omega;
        let sum = pr.terrain.mu_l * w - m * omega * vy;
        let diff = mu_t * w / l * (l * l / 4.0 - u * u) / (b / 2.0) * omega.signum();
        let (fl, fr) = ((sum + diff) / 2.0, (sum - diff) / 2.0);
        let (fm, k, r, e) = (pr.max_traction(), pr.terrain.k, pr.vehicle.r, pr.reg.v_eps);
        let (vl, vr) = (vx + b / 2.0 * omega, vx - b / 2.0 * omega);
        let sl = slip_for_traction(fl, fm, l, k).slip;
        let sr = slip_for_traction(fr, fm, l, k).slip;
        sprockets(sprocket_speed_for_slip(sl, vl, r, e), sprocket_speed_for_slip(sr, vr, r, e))
    }

    #[test]
    fn t3_steady_turn_icr_offset_slip_angle_lateral_balance() {
        let d = turn_drive(8.0, 0.8);
        let mut p = plant_at(Twist::default());
        run(&mut p, d, 15.0, 1e-3);
        let o = p.outputs(&d);
        let pr = PlantParams::default();
        let (m, g, l, mu_t) = (pr.vehicle.m, pr.terrain.g, pr.vehicle.l, pr.terrain.mu_t);
        assert!((o.v - 8.0).abs() < 0.1 && (o.omega - 0.8).abs() < 0.02, "{o:?}");
        let radius = o.v.hypot(o.v_lat) / o.omega.abs();
        assert!((radius - 10.0).abs() < 0.5, "R = {radius}");
        let u_want = o.v * o.omega.abs() * l / (2.0 * mu_t * g);
        eprintln!(
            "t3: v {} omega {} R {radius}: u {} vs {u_want} rel {:e}; F_y {} vs m omega vx {}",
            o.v,
            o.omega,
            o.u_icr,
            (o.u_icr - u_want) / u_want,
            o.f_y,
            m * o.omega * o.v
        );
        assert!(((o.u_icr - u_want) / u_want).abs() < 1e-3, "u {} vs {u_want}", o.u_icr);
        assert!(o.u_icr > 0.0 && o.u_icr < l / 2.0, "ICR ahead of C, inside the footprint");
        assert!((o.alpha - (o.v_lat / o.v).atan()).abs() < 1e-12);
        assert!(o.alpha < 0.0, "CG slides outward (to -y for a left turn)");
        let fy_want = m * o.omega * o.v;
        assert!(((o.f_y - fy_want) / fy_want).abs() < 1e-6, "{} vs {fy_want}", o.f_y);
        // the path follows the rotation matrix of eq. (4): position increments over a short step match
        // (vx cos th - vy sin th, vx sin th + vy cos th) at the mid-step heading, course angle theta + alpha
        let before = p.state;
        let hh = 1e-4;
        p.advance(&d, hh).unwrap();
        let after = p.state;
        let th = 0.5 * (before.pose.theta + after.pose.theta);
        let (vx, vy) = (before.twist.vx, before.twist.vy);
        let xd = (after.pose.x - before.pose.x) / hh;
        let yd = (after.pose.y - before.pose.y) / hh;
        assert!((xd - (vx * th.cos() - vy * th.sin())).abs() < 1e-6, "x rate {xd}");
        assert!((yd - (vx * th.sin() + vy * th.cos())).abs() < 1e-6, "y rate {yd}");
        let course = yd.atan2(xd);
        let beta = th + o.alpha;
        let dc = (course - beta + std::f64::consts::PI).rem_euclid(2.0 * std::f64::consts::PI) - std::f64::consts::PI;
        assert!(dc.abs() < 1e-6, "course {course} vs beta {beta}");
        // settled
        let rate = twist_rate(&pr, &p.state.twist, &forces(&pr, &p.state.twist, &d));
        assert!(rate.vx.abs() < 1e-6 && rate.vy.abs() < 1e-6 && rate.omega.abs() < 1e-6, "{rate:?}");
    }

    #[test]
    fn t4_rest_with_zero_commands_stays_exactly_zero() {
        for d in [sprockets(0.0, 0.0), Drive::TractiveForces { f_l: 0.0, f_r: 0.0 }] {
            let mut p = plant_at(Twist::default());
            run(&mut p, d, 10.0, 1e-3);
            let s = p.state;
            for x in [s.pose.x, s.pose.y, s.pose.theta, s.twist.vx, s.twist.vy, s.twist.omega] {
                assert_eq!(x, 0.0);
            }
            assert!(s.h_next.is_finite() && s.h_next <= p.tol.h_max);
        }
    }

    #[test]
    fn t5_mirror_image() {
        let mut a = plant_at(Twist::default());
        let mut b = plant_at(Twist::default());
        run(&mut a, sprockets(17.0, 13.0), 2.0, 1e-3);
        run(&mut b, sprockets(13.0, 17.0), 2.0, 1e-3);
        let (sa, sb) = (a.state, b.state);
        let close = |x: f64, y: f64| (x - y).abs() <= 1e-9 * x.abs().max(1.0);
        assert!(close(sa.pose.x, sb.pose.x));
        assert!(close(sa.pose.y, -sb.pose.y));
        assert!(close(sa.pose.theta, -sb.pose.theta));
        assert!(close(sa.twist.vx, sb.twist.vx));
        assert!(close(sa.twist.vy, -sb.twist.vy));
        assert!(close(sa.twist.omega, -sb.twist.omega));
        assert!(sa.pose.theta.abs() > 0.1, "the run must actually turn");
    }

    #[test]
    fn t6_left_faster_turns_towards_positive_theta() {
        let mut p = plant_at(Twist::default());
        let d = sprockets(12.0, 8.0);
        run(&mut p, d, 1.0, 1e-3);
        assert!(p.state.twist.omega > 0.0 && p.state.pose.theta > 0.0);
        assert!(p.state.pose.y > 0.0, "a left turn (theta increasing) bends the path towards +y");
        let o = p.outputs(&d);
        assert!(o.v_l > o.v_r && o.f_l > o.f_r);
    }

    #[test]
    fn t7_coasting_dissipates_energy() {
        let pr = PlantParams::default();
        let mut p = plant_at(Twist { vx: 5.0, vy: 1.0, omega: 0.7 });
        let d = Drive::TractiveForces { f_l: 0.0, f_r: 0.0 };
        let mut e_prev = kinetic_energy(&pr, &p.state.twist);
        let e0 = e_prev;
        for _ in 0..3000 {
            p.advance(&d, 1e-3).unwrap();
            let e = kinetic_energy(&pr, &p.state.twist);
            assert!(e <= e_prev * (1.0 + 1e-12) + 1e-12, "energy grew: {e_prev} -> {e}");
            e_prev = e;
        }
        assert!(e_prev < 1e-3 * e0, "the vehicle should (nearly) stop: {e_prev}");
    }

    fn rel_close(a: &PlantState, b: &PlantState, tol: f64) -> Result<(), String> {
        let va = [a.pose.x, a.pose.y, a.pose.theta, a.twist.vx, a.twist.vy, a.twist.omega];
        let vb = [b.pose.x, b.pose.y, b.pose.theta, b.twist.vx, b.twist.vy, b.twist.omega];
        let dev = va.iter().zip(vb.iter()).map(|(x, y)| (x - y).abs() / x.abs().max(1.0)).fold(0.0, f64::max);
        eprintln!("max relative deviation {dev:e}");
        for (x, y) in va.iter().zip(vb.iter()) {
            if (x - y).abs() > tol * x.abs().max(1.0) {
                return Err(format!("{va:?} vs {vb:?}"));
            }
        }
        Ok(())
    }

    #[test]
    fn t8_communication_step_independence() {
        let scenarios = [
            ("straight", Twist::default(), sprockets(16.0, 16.0)),
            ("turn", Twist::default(), turn_drive(8.0, 0.8)),
            ("spin", Twist::default(), sprockets(4.0, -4.0)),
        ];
        for (name, tw, d) in scenarios {
            let mut reference = plant_at(tw);
            run(&mut reference, d, 2.0, 1e-3);
            for h in [1e-4, 1e-2, 0.1] {
                let mut p = plant_at(tw);
                run(&mut p, d, 2.0, h);
                rel_close(&reference.state, &p.state, 1e-6).unwrap_or_else(|e| panic!("{name} h={h}: {e}"));
            }
            // 1e-5 over a shorter run
            let mut a = plant_at(tw);
            let mut b = plant_at(tw);
            run(&mut a, d, 0.2, 1e-3);
            run(&mut b, d, 0.2, 1e-5);
            rel_close(&a.state, &b.state, 1e-6).unwrap_or_else(|e| panic!("{name} h=1e-5: {e}"));
        }
    }

    #[test]
    fn t10_a_held_drive_continues_the_step_sequence_a_changed_one_restarts_it() {
        let d = turn_drive(8.0, 0.8);
        let mut p = plant_at(Twist::default());
        run(&mut p, d, 15.0, 1e-3);
        // steady: one internal step per communication step, its proposal beyond 1 ms
        assert_eq!(p.advance(&d, 1e-3).unwrap().steps, 1);
        assert!(p.state.h_next > 1e-3 && p.state.h_restart > 1e-3, "{:?}", p.state);
        p.state.h_restart = 1e-5;
        let mut held = p.clone();
        assert_eq!(held.advance(&d, 1e-3).unwrap().steps, 1, "held: continues with h_next");
        let Drive::SprocketSpeeds { omega_l, omega_r } = d else { unreachable!() };
        let nudged = sprockets(omega_l + 1e-9, omega_r);
        let stats = p.advance(&nudged, 1e-3).unwrap();
        assert!(stats.steps >= 3, "changed: restarts from h_restart = 1e-5 ({stats:?})");
        assert!(p.state.h_restart > 1e-5);
    }

    #[test]
    fn t12_a_reused_jacobian_never_changes_the_result_beyond_the_tolerance() {
        // Jacobians carried over communication steps, also across changes of the model under them
        let mut p = plant_at(Twist::default());
        let d = sprockets(17.0, 13.0);
        run(&mut p, d, 2.0, 1e-3);
        assert!(p.state.jacobian.is_some());
        for change in 0..3 {
            let mut a = p.clone();
            match change {
                0 => {}
                1 => a.lateral_slip = false,
                _ => a.params.vehicle.m *= 2.0,
            }
            let mut b = a.clone();
            b.state.jacobian = None;
            let (sa, sb) = (run(&mut a, d, 0.2, 1e-3), run(&mut b, d, 0.2, 1e-3));
            eprintln!("t12 change {change}: with the reused Jacobian {sa:?}, without {sb:?}");
            rel_close(&a.state, &b.state, 1e-8).unwrap_or_else(|e| panic!("change {change}: {e}"));
        }
    }

    #[test]
    fn t9_clone_and_serde_round_trip_continue_bit_identically() {
        let d = turn_drive(8.0, 0.8);
        let mut p = plant_at(Twist::default());
        run(&mut p, d, 0.5, 1e-3);
        let bytes = postcard::to_stdvec(&p).unwrap();
        let mut restored: Plant = postcard::from_bytes(&bytes).unwrap();
        let mut cloned = p.clone();
        assert_eq!(restored, p);
        for _ in 0..500 {
            let s1 = p.advance(&d, 1e-3).unwrap();
            let s2 = restored.advance(&d, 1e-3).unwrap();
            let s3 = cloned.advance(&d, 1e-3).unwrap();
            assert_eq!(s1, s2);
            assert_eq!(s1, s3);
        }
        let bits = |s: &PlantState| {
            let m = s.last_step.expect("a step was taken").means;
            [
                s.pose.x,
                s.pose.y,
                s.pose.theta,
                s.twist.vx,
                s.twist.vy,
                s.twist.omega,
                s.h_next,
                s.h_restart,
                s.newton_eta,
                m.h,
                m.a_c[0],
                m.a_c[1],
                m.omega_dot,
                m.omega_sq,
            ]
            .map(f64::to_bits)
        };
        assert_eq!(bits(&p.state), bits(&restored.state));
        assert_eq!(bits(&p.state), bits(&cloned.state));
        assert_eq!(p.state.last_step.map(|l| l.drive), Some(d));
    }

    #[test]
    fn t11_ideal_loop_acceleration_and_work() {
        let pr = PlantParams::default();
        // the moment (F_l - F_r) b/2 must beat Wong's mu_t W l/4 = 36 kN m, or the yaw sticks
        let (fl, fr) = (80_000.0, 5_000.0);
        let d = Drive::TractiveForces { f_l: fl, f_r: fr };
        // direct: at a state with omega = 0, vx' = (F_l + F_r - R_l - R_r)/m
        let tw0 = Twist { vx: 3.0, vy: 0.0, omega: 0.0 };
        let mut p = plant_at(tw0);
        let hh = 1e-6;
        p.advance(&d, hh).unwrap();
        let r = pr.terrain.mu_l * pr.weight() / 2.0;
        let ax = (fl + fr - 2.0 * r) / pr.vehicle.m;
        let ax_num = (p.state.twist.vx - tw0.vx) / hh;
        assert!((ax_num - ax).abs() < 1e-4 * ax.abs(), "{ax_num} vs {ax}");
        let o = p.outputs(&d);
        assert_eq!((o.f_l, o.f_r), (fl, fr));
        // work: kinetic energy change equals the integrated power of all external forces
        let mut p = plant_at(tw0);
        let dt = 1e-4;
        let power = |p: &Plant| {
            let o = p.outputs(&d);
            o.f_l * o.v_l + o.f_r * o.v_r - o.r_l * o.v_l - o.r_r * o.v_r + o.f_y * o.v_lat + o.m_z * o.omega
        };
        let e0 = kinetic_energy(&pr, &p.state.twist);
        let mut work = 0.0;
        let mut p_prev = power(&p);
        for _ in 0..20_000 {
            p.advance(&d, dt).unwrap();
            let pw = power(&p);
            work += 0.5 * (p_prev + pw) * dt;
            p_prev = pw;
        }
        let de = kinetic_energy(&pr, &p.state.twist) - e0;
        assert!(p.state.twist.omega.abs() > 0.1, "the unequal forces must turn the vehicle");
        assert!((de - work).abs() < 1e-5 * work.abs(), "dE {de} vs work {work}");
    }

    #[test]
    fn bad_input_is_rejected_and_state_unchanged() {
        let mut p = plant_at(Twist { vx: 1.0, vy: 0.0, omega: 0.0 });
        run(&mut p, sprockets(3.0, 3.0), 0.1, 1e-3);
        let before = p.clone();
        assert!(matches!(p.advance(&sprockets(f64::NAN, 1.0), 1e-3), Err(PlantError::InvalidInput(_))));
        assert!(matches!(
            p.advance(&Drive::TractiveForces { f_l: f64::INFINITY, f_r: 0.0 }, 1e-3),
            Err(PlantError::InvalidInput(_))
        ));
        assert!(matches!(p.advance(&sprockets(1.0, 1.0), f64::NAN), Err(PlantError::InvalidInput(_))));
        assert!(matches!(p.advance(&sprockets(1.0, 1.0), -1e-3), Err(PlantError::InvalidInput(_))));
        assert_eq!(p, before);
        let mut q = p.clone();
        q.params.vehicle.m = -1.0;
        assert!(matches!(q.advance(&sprockets(1.0, 1.0), 1e-3), Err(PlantError::InvalidParameters(_))));
        let mut q = p.clone();
        q.state.twist.vx = f64::NAN;
        let q0 = q.clone();
        assert!(q.advance(&sprockets(1.0, 1.0), 1e-3).is_err());
        assert_eq!(format!("{q:?}"), format!("{q0:?}"));
        let mut q = p.clone();
        q.tol.rtol = 0.0;
        assert!(matches!(q.advance(&sprockets(1.0, 1.0), 1e-3), Err(PlantError::InvalidParameters(_))));
        let mut q = p.clone();
        q.tol.max_steps_per_call = 1;
        let q0 = q.clone();
        assert!(matches!(q.advance(&sprockets(100.0, -100.0), 10.0), Err(PlantError::Integration(_))));
        assert_eq!(q, q0);
    }

    #[test]
    fn extreme_but_finite_inputs_stay_finite() {
        for d in [sprockets(1e4, -1e4), sprockets(-300.0, 300.0), Drive::TractiveForces { f_l: 1e7, f_r: -1e7 }] {
            let mut p = plant_at(Twist::default());
            for _ in 0..100 {
                if p.advance(&d, 1e-2).is_err() {
                    break;
                }
            }
            let o = p.outputs(&d);
            for x in [o.x, o.y, o.theta, o.v, o.v_lat, o.omega, o.alpha, o.beta, o.u_icr, o.f_y, o.m_z] {
                assert!(x.is_finite(), "{o:?}");
            }
        }
    }

    // ---- sensors ----

    fn sensor_plant(sensors: SensorParams) -> Plant {
        let mut p = plant_at(Twist::default());
        p.sensors = sensors;
        p
    }

    #[test]
    fn s1_steady_turn_accelerometers_are_constant_and_match_the_closed_form() {
        let d = turn_drive(8.0, 0.8);
        let mut p = plant_at(Twist::default());
        run(&mut p, d, 15.0, 1e-3);
        let first = p.outputs(&d);
        for _ in 0..500 {
            p.advance(&d, 1e-3).unwrap();
            let o = p.outputs(&d);
            for i in 0..3 {
                for ax in 0..2 {
                    assert!((o.acc[i][ax] - first.acc[i][ax]).abs() < 1e-6, "{:?} vs {:?}", o.acc, first.acc);
                }
            }
        }
        // steady: a_C = (-omega vy, omega vx), a_i = a_C - omega^2 r_i
        let o = p.outputs(&d);
        let (w, vx, vy) = (o.omega, o.v, o.v_lat);
        for (a, r) in o.acc.iter().zip(p.sensors.acc_positions.iter()) {
            let want = [-w * vy - w * w * r[0], w * vx - w * w * r[1]];
            assert!((a[0] - want[0]).abs() < 1e-5 && (a[1] - want[1]).abs() < 1e-5, "{a:?} vs {want:?}");
        }
        // the mean over the centred triangle is a_C; its lateral part is the centripetal F_y / m
        let mean_y = o.acc.iter().map(|a| a[1]).sum::<f64>() / 3.0;
        assert!((mean_y - o.f_y / PlantParams::default().vehicle.m).abs() < 1e-6 * mean_y.abs());
        // encoders read the commanded sprocket speeds exactly
        let Drive::SprocketSpeeds { omega_l, omega_r } = d else { unreachable!() };
        assert_eq!(o.enc, [omega_l, omega_r]);
        assert_eq!(o.gps, [o.x, o.y]);
    }

    #[test]
    fn s2_point_sampled_accelerometers_use_the_plant_accelerations_also_without_lateral_slip() {
        let d = sprockets(14.0, 11.0);
        for lateral in [true, false] {
            let mut p = sensor_plant(SensorParams { acc_point_sample: true, ..SensorParams::default() });
            p.state.twist = Twist { vx: 2.0, vy: 0.0, omega: 0.1 };
            p.lateral_slip = lateral;
            run(&mut p, d, 0.3, 1e-3);
            // body-frame acceleration of C from the velocity change over a short step
            let before = p.state;
            let o = p.outputs(&d);
            let hh = 1e-6;
            p.advance(&d, hh).unwrap();
            let after = p.state;
            let rate = Twist {
                vx: (after.twist.vx - before.twist.vx) / hh,
                vy: (after.twist.vy - before.twist.vy) / hh,
                omega: (after.twist.omega - before.twist.omega) / hh,
            };
            let want = crate::sensors::accelerometer_readings(&before.twist, &rate, &p.sensors.acc_positions);
            for i in 0..3 {
                for ax in 0..2 {
                    assert!(
                        (o.acc[i][ax] - want[i][ax]).abs() < 1e-3 * want[i][ax].abs().max(1.0),
                        "lateral {lateral}: {:?} vs {want:?}",
                        o.acc
                    );
                }
            }
            if !lateral {
                assert!(
                    (o.acc.iter().map(|a| a[1]).sum::<f64>() / 3.0 - before.twist.omega * before.twist.vx).abs() < 1e-9
                );
            }
        }
    }

    #[test]
    fn s3_force_drive_encoders_invert_the_developed_slip() {
        let pr = PlantParams::default();
        let d = Drive::TractiveForces { f_l: 30_000.0, f_r: 20_000.0 };
        let mut p = plant_at(Twist { vx: 3.0, vy: 0.0, omega: 0.0 });
        run(&mut p, d, 0.5, 1e-3);
        let o = p.outputs(&d);
        let (r, e) = (pr.vehicle.r, pr.reg.v_eps);
        for (w, vt, sigma) in [(o.enc[0], o.v_l, o.sigma_l), (o.enc[1], o.v_r, o.sigma_r)] {
            assert!(w.is_finite() && w > 0.0);
            // slip_ratio(enc, V) reproduces the developed slip, and so the commanded force through eq. 23
            let back = crate::terramechanics::slip_ratio(w, vt, r, e);
            assert!((back - sigma).abs() < 1e-12, "{back} vs {sigma}");
        }
        assert!(o.enc[0] > o.enc[1]);
    }

    #[test]
    fn s4_gps_lever_arm_rotates_with_the_plant_heading() {
        let d = sprockets(4.0, -4.0);
        let mut p = sensor_plant(SensorParams { gps_offset: [1.5, -0.5], ..SensorParams::default() });
        for _ in 0..200 {
            p.advance(&d, 5e-3).unwrap();
            let o = p.outputs(&d);
            let (s, c) = o.theta.sin_cos();
            let want = [o.x + 1.5 * c + 0.5 * s, o.y + 1.5 * s - 0.5 * c];
            assert!((o.gps[0] - want[0]).abs() < 1e-12 && (o.gps[1] - want[1]).abs() < 1e-12);
        }
        assert!(p.state.pose.theta > 1.0, "must have turned");
    }

    fn gps_run(h: f64, period: f64, t_end: f64, noise: f64) -> Vec<(u64, [f64; 2], f64, [f64; 2])> {
        // (index, held value, time, exact current antenna position) after every step
        let d = turn_drive(8.0, 0.8);
        let mut p = sensor_plant(SensorParams {
            gps_period: period,
            gps_offset: [0.8, 0.3],
            gps_noise_std: noise,
            seed: 3,
            ..SensorParams::default()
        });
        p.state.twist = Twist { vx: 6.0, vy: 0.0, omega: 0.5 };
        let n = (t_end / h).round() as usize;
        let mut v = Vec::with_capacity(n);
        for _ in 0..n {
            p.advance(&d, h).unwrap();
            let o = p.outputs(&d);
            v.push((p.state.gps_hold.index, o.gps, p.state.time, gps_position(&p.state.pose, &p.sensors.gps_offset)));
        }
        v
    }

    #[test]
    fn s5_gps_sample_and_hold_is_exact_and_step_independent() {
        let period = 0.05;
        let a = gps_run(1e-3, period, 1.0, 0.0);
        let b = gps_run(7e-4, period, 1.0, 0.0);
        // holds exactly between samples; index = floor(t / period)
        for run in [&a, &b] {
            for w in run.windows(2) {
                if w[0].0 == w[1].0 {
                    assert_eq!(w[0].1, w[1].1, "held value changed without a new sample");
                } else {
                    assert_eq!(w[1].0, w[0].0 + 1);
                }
            }
            for (k, _, t, _) in run.iter() {
                assert_eq!(*k, (t / period + 1e-6).floor() as u64, "t {t}");
            }
        }
        // with h = 1e-3 the sample instants are communication points: the held value is the position there
        for (k, g, t, exact) in a.iter() {
            if ((t / period) - *k as f64).abs() < 1e-6 {
                assert!((g[0] - exact[0]).abs() < 1e-12 && (g[1] - exact[1]).abs() < 1e-12);
            }
        }
        // the same sample index holds the same value whatever the step
        let mut compared = 0;
        let mut dev: f64 = 0.0;
        for (k, g, _, _) in b.iter() {
            if let Some((_, ga, _, _)) = a.iter().find(|x| x.0 == *k) {
                dev = dev.max((g[0] - ga[0]).abs()).max((g[1] - ga[1]).abs());
                compared += 1;
            }
        }
        eprintln!("s5: max deviation of held GPS between h = 1e-3 and 7e-4: {dev:e} m over {compared} steps");
        assert!(compared > 1000 && dev < 1e-9, "{dev}");
        assert!(a.last().unwrap().0 >= 19 && b.last().unwrap().0 >= 19);
    }

    #[test]
    fn s6_gps_noise_is_per_sample_and_step_independent() {
        let a = gps_run(1e-3, 0.1, 0.6, 0.5);
        let b = gps_run(2.5e-3, 0.1, 0.6, 0.5);
        let c = gps_run(1e-3, 0.1, 0.6, 0.0);
        for (k, g, _, _) in b.iter() {
            let ga = a.iter().find(|x| x.0 == *k).unwrap().1;
            assert!((g[0] - ga[0]).abs() < 1e-9 && (g[1] - ga[1]).abs() < 1e-9);
        }
        // noisy held values are also constant between samples, and differ from the exact ones
        for w in a.windows(2) {
            if w[0].0 == w[1].0 {
                assert_eq!(w[0].1, w[1].1);
            }
        }
        let diff = a.iter().zip(c.iter()).map(|(x, y)| (x.1[0] - y.1[0]).abs()).fold(0.0, f64::max);
        assert!(diff > 0.05, "{diff}");
    }

    #[test]
    fn s7_noise_reproducible_step_independent_and_exact_at_zero() {
        // Point samples, whose exact values do not depend on the step (the means do: see s13).
        let d = turn_drive(8.0, 0.8);
        let point = SensorParams { acc_point_sample: true, ..SensorParams::default() };
        let noisy = SensorParams { acc_noise_std: 0.2, gps_noise_std: 0.5, enc_noise_std: 0.1, seed: 11, ..point };
        let at_one = |sensors: SensorParams, h: f64| {
            let mut p = sensor_plant(sensors);
            run(&mut p, d, 1.0, h);
            (p.outputs(&d), p)
        };
        let (o1, p1) = at_one(noisy, 1e-3);
        let (o2, _) = at_one(noisy, 1e-4);
        let (o3, _) = at_one(noisy, 1e-3);
        let (o4, _) = at_one(SensorParams { seed: 12, ..noisy }, 1e-3);
        let (clean, _) = at_one(point, 1e-3);
        assert_eq!(time_tick(p1.state.time), 1_000_000);
        let flat = |o: &PlantOutputs| {
            [
                o.acc[0][0],
                o.acc[0][1],
                o.acc[1][0],
                o.acc[1][1],
                o.acc[2][0],
                o.acc[2][1],
                o.gps[0],
                o.gps[1],
                o.enc[0],
                o.enc[1],
            ]
        };
        assert_eq!(flat(&o1), flat(&o3), "same seed, same values");
        for (x, y) in flat(&o1).iter().zip(flat(&o2).iter()) {
            assert!((x - y).abs() < 1e-6, "step-independent: {x} vs {y}");
        }
        for ((x, y), z) in flat(&o1).iter().zip(flat(&o4).iter()).zip(flat(&clean).iter()) {
            assert_ne!(x, y, "different seed, different values");
            assert_ne!(x, z, "noise present");
        }
        // zero std: exactly the noise-free readings, computed independently
        let mut p = plant_at(Twist::default());
        run(&mut p, d, 1.0, 1e-3);
        let f = forces(&p.params, &p.state.twist, &d);
        let rate = twist_rate(&p.params, &p.state.twist, &f);
        let acc = crate::sensors::accelerometer_readings(&p.state.twist, &rate, &SensorParams::default().acc_positions);
        assert_eq!(clean.acc, acc);
        assert_eq!(clean.gps, [p.state.pose.x, p.state.pose.y]);
        // the physics does not depend on the noise
        assert_eq!((o1.x, o1.y, o1.theta), (clean.x, clean.y, clean.theta));
    }

    #[test]
    fn s8_output_noise_statistics_over_many_ticks() {
        let std = 0.3;
        let mut p =
            sensor_plant(SensorParams { acc_noise_std: std, enc_noise_std: std, seed: 99, ..SensorParams::default() });
        let d = sprockets(0.0, 0.0); // at rest: exact readings are 0 (acc) and 0 (enc)
        let n = 20_000;
        let mut sums = [0.0f64; 8];
        let mut sq = [0.0f64; 8];
        for _ in 0..n {
            p.advance(&d, 1e-3).unwrap();
            let o = p.outputs(&d);
            let v = [o.acc[0][0], o.acc[0][1], o.acc[1][0], o.acc[1][1], o.acc[2][0], o.acc[2][1], o.enc[0], o.enc[1]];
            for c in 0..8 {
                sums[c] += v[c];
                sq[c] += v[c] * v[c];
            }
        }
        for c in 0..8 {
            let mean = sums[c] / n as f64;
            let sd = (sq[c] / n as f64 - mean * mean).sqrt();
            assert!(mean.abs() < 5.0 * std / (n as f64).sqrt(), "channel {c}: mean {mean}");
            assert!((sd - std).abs() < 0.05 * std, "channel {c}: std {sd}");
        }
    }

    #[test]
    fn s9_clone_and_serde_carry_time_gps_hold_and_last_step_bit_identically() {
        let d = turn_drive(8.0, 0.8);
        let other = sprockets(3.0, -2.0);
        // (point samples?, time run before the round trip: 0 = before the first step)
        for (point, t_before) in [(false, 0.5), (true, 0.5), (false, 0.0), (true, 0.0)] {
            let mut p = sensor_plant(SensorParams {
                gps_period: 0.033,
                gps_noise_std: 0.1,
                acc_noise_std: 0.1,
                seed: 5,
                acc_point_sample: point,
                ..SensorParams::default()
            });
            run(&mut p, d, t_before, 1e-3);
            let bytes = postcard::to_stdvec(&p).unwrap();
            let mut restored: Plant = postcard::from_bytes(&bytes).unwrap();
            let mut cloned = p.clone();
            assert_eq!(restored, p);
            assert_eq!(postcard::to_stdvec(&restored).unwrap(), bytes, "the serialised form (bits) is the same");
            assert_eq!(restored.state.last_step.is_some(), t_before > 0.0);
            let out = |q: &Plant| postcard::to_stdvec(&q.outputs(&other)).unwrap();
            assert_eq!(out(&p), out(&restored));
            for _ in 0..300 {
                p.advance(&d, 7e-4).unwrap();
                restored.advance(&d, 7e-4).unwrap();
                cloned.advance(&d, 7e-4).unwrap();
            }
            assert_eq!(restored, p);
            let bytes = postcard::to_stdvec(&p).unwrap();
            assert_eq!(postcard::to_stdvec(&restored).unwrap(), bytes);
            assert_eq!(postcard::to_stdvec(&cloned).unwrap(), bytes);
            assert_eq!(out(&p), out(&restored));
            assert_eq!(out(&p), out(&cloned));
        }
    }

    // ---- accelerometer means over the step (the default) ----

    /// Point sample of the accelerometers at `p`'s state under the drive `d` acting now (the physics
    /// of `accelerometer_readings`, checked in `sensors` against the second derivative of a point).
    fn point_sample(p: &Plant, d: &Drive) -> [[f64; 2]; 3] {
        let f = forces(&p.params, &p.state.twist, d);
        let mut rate = twist_rate(&p.params, &p.state.twist, &f);
        if !p.lateral_slip {
            rate.vy = 0.0;
        }
        crate::sensors::accelerometer_readings(&p.state.twist, &rate, &p.sensors.acc_positions)
    }

    /// Composite Simpson over `n` (even) equal sub-intervals of `h`: `(h / 3n) (g_0 + 4 g_1 + 2 g_2 + ... + g_n)`.
    fn simpson(samples: &[f64], h: f64) -> f64 {
        let n = samples.len() - 1;
        assert!(samples.len() >= 3 && samples.len() % 2 == 1, "an even number of sub-intervals");
        let inner: f64 =
            samples[1..n].iter().enumerate().map(|(j, g)| if j % 2 == 0 { 4.0 * g } else { 2.0 * g }).sum();
        h / (3.0 * n as f64) * (samples[0] + inner + samples[n])
    }

    /// Time series of `f(plant)` at `n + 1` equally spaced points over a fine run of `h` from `p`'s
    /// state, and the plant at the end.
    fn fine_run<T>(p: &Plant, d: &Drive, h: f64, n: usize, f: impl Fn(&Plant) -> T) -> (Vec<T>, Plant) {
        let mut q = p.clone();
        let mut v = Vec::with_capacity(n + 1);
        v.push(f(&q));
        for _ in 0..n {
            q.advance(d, h / n as f64).unwrap();
            v.push(f(&q));
        }
        (v, q)
    }

    /// Mean accelerometer readings of one step of `h` from `p`'s state, and the plant at its end.
    fn mean_over(p: &Plant, d: &Drive, h: f64) -> ([[f64; 2]; 3], Plant) {
        let mut q = p.clone();
        q.sensors.acc_point_sample = false;
        q.advance(d, h).unwrap();
        (q.sensor_readings().0, q)
    }

    /// Composite-Simpson error allowed on the reference average, m/s^2. Simpson is only second order
    /// across the kinks of the regularised Coulomb laws (in the first step from rest the track speed
    /// passes v_fric); with >= 20 000 sub-intervals the average of the rate reproduces the fine run's
    /// own velocity change to < 1e-8 m/s^2, and this floor leaves a factor 10.
    const SIMPSON_FLOOR: f64 = 1e-7;

    /// How far the mean over a step of `h` may be from the reference average because the plant's own
    /// trajectory is only as exact as its integrator: the integrals of the step err by what the end
    /// states of the plant's step (`a`) and of the fine run (`b`) differ. The velocity changes enter
    /// directly, the yaw rate's weighted by the lever arm |r|; the heading's error is that of the
    /// integral of omega, which the quadratures weigh by |v| (omega vx, omega vy) and 2 |omega| |r|
    /// (omega^2); the position's error that of the integral of the velocity, weighed by |omega|.
    /// A factor 2 of margin, plus `floor` (the reference's own error).
    fn trajectory_bound(start: &Plant, a: &Plant, b: &Plant, h: f64, floor: f64) -> f64 {
        let (sa, sb) = (&a.state, &b.state);
        let tw = [start.state.twist, sa.twist];
        let v = tw.iter().map(|t| t.vx.hypot(t.vy)).fold(0.0, f64::max);
        let w = tw.iter().map(|t| t.omega.abs()).fold(0.0, f64::max);
        let r = a.sensors.acc_positions.iter().map(|r| r[0].hypot(r[1])).fold(0.0, f64::max);
        let e_v = (sa.twist.vx - sb.twist.vx).abs() + (sa.twist.vy - sb.twist.vy).abs();
        let e_w = (sa.twist.omega - sb.twist.omega).abs();
        let e_th = (sa.pose.theta - sb.pose.theta).abs();
        let e_p = (sa.pose.x - sb.pose.x).hypot(sa.pose.y - sb.pose.y);
        2.0 * (e_v + r * e_w + (v + 2.0 * w * r) * e_th + w * e_p) / h + floor
    }

    /// Rounding allowed when two ways of averaging the same trajectory are compared, m/s^2.
    const ROUNDING_FLOOR: f64 = 1e-9;

    /// `[a_Cx, a_Cy, omega', omega^2]` from the readings of a triangle centred on C (sum of r_i = 0),
    /// by projecting `a_i = a_C + omega' E r_i - omega^2 r_i` on 1, E r_i and r_i.
    fn decompose(acc: &[[f64; 2]; 3], pos: &[[f64; 2]; 3]) -> [f64; 4] {
        let r2: f64 = pos.iter().map(|r| r[0] * r[0] + r[1] * r[1]).sum();
        let a_c = [acc.iter().map(|a| a[0]).sum::<f64>() / 3.0, acc.iter().map(|a| a[1]).sum::<f64>() / 3.0];
        let wd = acc.iter().zip(pos).map(|(a, r)| a[1] * r[0] - a[0] * r[1]).sum::<f64>() / r2;
        let w2 = -acc.iter().zip(pos).map(|(a, r)| a[0] * r[0] + a[1] * r[1]).sum::<f64>() / r2;
        [a_c[0], a_c[1], wd, w2]
    }

    fn mean_cases() -> [(&'static str, Drive); 3] {
        [("straight", sprockets(16.0, 16.0)), ("turn-in", sprockets(17.0, 13.0)), ("spin", sprockets(4.0, -4.0))]
    }

    #[test]
    fn s11_mean_reading_is_the_time_average_of_point_samples_on_a_fine_run() {
        const N: usize = 20_000; // sub-intervals: 5e-8 s (h = 1e-3) or 5e-7 s (h = 1e-2)
        let tight = Tolerances { rtol: 1e-11, atol: 1e-12, ..Tolerances::default() };
        for (name, d) in mean_cases() {
            for (h, tol) in [(1e-3, Tolerances::default()), (1e-2, Tolerances::default()), (1e-3, tight)] {
                // the step from rest and two steps later in the transient
                for t_start in [0.0, 0.05, 0.3] {
                    let mut p = plant_at(Twist::default());
                    p.tol = tol;
                    run(&mut p, d, t_start, h);
                    let (mean, coarse) = mean_over(&p, &d, h);
                    let (series, fine) = fine_run(&p, &d, h, N, |q| point_sample(q, &d));
                    let mut worst: f64 = 0.0;
                    for i in 0..3 {
                        for ax in 0..2 {
                            let g: Vec<f64> = series.iter().map(|a| a[i][ax]).collect();
                            let want = simpson(&g, h) / h;
                            worst = worst.max((mean[i][ax] - want).abs());
                        }
                    }
                    let bound = trajectory_bound(&p, &coarse, &fine, h, SIMPSON_FLOOR);
                    eprintln!(
                        "s11 {name} h {h} rtol {} t {t_start}: |mean - Simpson| {worst:e} m/s^2 ({:.2} of the bound)",
                        tol.rtol,
                        worst / bound
                    );
                    assert!(worst <= bound, "{name} h {h} t {t_start}: {worst:e} > {bound:e}");
                }
            }
        }
    }

    #[test]
    fn s12_means_are_additive_over_consecutive_steps() {
        for (name, d) in mean_cases() {
            for h in [1e-3, 1e-2] {
                for t_start in [0.0, 0.05, 0.3] {
                    let mut p = plant_at(Twist::default());
                    run(&mut p, d, t_start, h);
                    let (one, coarse) = mean_over(&p, &d, h);
                    let mut q = p.clone();
                    let mut sum = [[0.0; 2]; 3];
                    for _ in 0..10 {
                        q.advance(&d, h / 10.0).unwrap();
                        let m = q.sensor_readings().0;
                        for i in 0..3 {
                            for ax in 0..2 {
                                sum[i][ax] += m[i][ax] / 10.0;
                            }
                        }
                    }
                    let worst = (0..6).map(|k| (one[k / 2][k % 2] - sum[k / 2][k % 2]).abs()).fold(0.0, f64::max);
                    let bound = trajectory_bound(&p, &coarse, &q, h, ROUNDING_FLOOR);
                    eprintln!(
                        "s12 {name} h {h} t {t_start}: |mean(h) - mean of 10 x h/10| {worst:e} (bound {bound:e})"
                    );
                    assert!(worst <= bound, "{name} h {h} t {t_start}: {worst:e} > {bound:e}");
                }
            }
        }
    }

    #[test]
    fn s13_steady_turn_mean_equals_point_sample_equals_closed_form_and_noise_is_the_same() {
        let d = turn_drive(8.0, 0.8);
        let mut p = plant_at(Twist::default());
        run(&mut p, d, 15.0, 1e-3);
        for h in [1e-3, 1e-2] {
            let mut m = p.clone();
            m.advance(&d, h).unwrap();
            let mut pt = m.clone();
            pt.sensors.acc_point_sample = true;
            let (mean, point) = (m.outputs(&d).acc, pt.outputs(&d).acc);
            // steady: a_C = (-omega vy, omega vx), a_i = a_C - omega^2 r_i
            let Twist { vx, vy, omega: w } = m.state.twist;
            for (i, r) in m.sensors.acc_positions.iter().enumerate() {
                let want = [-w * vy - w * w * r[0], w * vx - w * w * r[1]];
                for ax in 0..2 {
                    // settled: the twist rates are < 1e-6 (t3), which bounds both deviations
                    assert!((mean[i][ax] - want[ax]).abs() < 1e-5, "h {h}: mean {mean:?} vs {want:?}");
                    assert!((point[i][ax] - want[ax]).abs() < 1e-5, "h {h}: point {point:?} vs {want:?}");
                    assert!((mean[i][ax] - point[i][ax]).abs() < 1e-6, "h {h}: {mean:?} vs {point:?}");
                }
            }
            // noise: the same draw (channel, tick of t_k) in both modes, one per reading
            let noisy = SensorParams { acc_noise_std: 0.1, seed: 21, ..m.sensors };
            let (mut mn, mut pn) = (m.clone(), pt.clone());
            mn.sensors = noisy;
            pn.sensors = SensorParams { acc_point_sample: true, ..noisy };
            let (mean_n, point_n) = (mn.outputs(&d).acc, pn.outputs(&d).acc);
            for i in 0..3 {
                for ax in 0..2 {
                    let draw = 0.1 * crate::sensors::standard_normal(21, channel::ACC[i][ax], time_tick(m.state.time));
                    assert!((mean_n[i][ax] - mean[i][ax] - draw).abs() < 1e-14);
                    assert!((point_n[i][ax] - point[i][ax] - draw).abs() < 1e-14);
                }
            }
        }
    }

    #[test]
    fn s14_pure_moment_tangential_part_of_the_mean_is_the_yaw_rate_change_over_h() {
        // F_l = -F_r from rest: no net force, the vehicle spins up about C (a_C = 0) with a yaw
        // acceleration that is constant once the Coulomb ramps are passed.
        let d = Drive::TractiveForces { f_l: 60_000.0, f_r: -60_000.0 };
        for h in [1e-3f64, 1e-2] {
            let mut p = plant_at(Twist::default());
            let pos = p.sensors.acc_positions;
            let n = (0.5 / h).round() as usize;
            let mut worst_radial: f64 = 0.0;
            let mut w_prev = 0.0;
            for k in 0..n {
                let w0 = p.state.twist.omega;
                p.advance(&d, h).unwrap();
                let w1 = p.state.twist.omega;
                let acc = p.sensor_readings().0;
                let [ax, ay, wd, w2] = decompose(&acc, &pos);
                assert!(ax.abs() < 1e-9 && ay.abs() < 1e-9, "h {h} step {k}: a_C = ({ax}, {ay})");
                let want = (w1 - w0) / h;
                assert!((wd - want).abs() < 1e-9 * want.abs().max(1.0), "h {h} step {k}: {wd} vs {want}");
                // the reading itself: a_C + (delta omega / h) E r_i - mean(omega^2) r_i
                for (a, r) in acc.iter().zip(pos.iter()) {
                    let t = [a[0] + w2 * r[0], a[1] + w2 * r[1]];
                    assert!((t[0] + want * r[1]).abs() < 1e-9 && (t[1] - want * r[0]).abs() < 1e-9, "{a:?}");
                }
                // radial part: the mean of omega^2 for a linear omega(t) is (w0^2 + w0 w1 + w1^2)/3; a
                // curvature omega'' = beta adds -omega_bar beta h^2 / 6, with beta h^2 estimated by the
                // second difference of omega over the last two steps (past 0.1 s, when the yaw
                // acceleration has settled; a factor 2 of margin)
                if k as f64 * h >= 0.1 {
                    let lin = (w0 * w0 + w0 * w1 + w1 * w1) / 3.0;
                    let curvature = 0.5 * (w0 + w1).abs() * (w1 - 2.0 * w0 + w_prev).abs() / 6.0;
                    worst_radial = worst_radial.max((w2 - lin).abs());
                    assert!(
                        (w2 - lin).abs() <= 2.0 * curvature + 1e-12,
                        "h {h} step {k}: {w2} vs {lin} ({curvature:e})"
                    );
                }
                w_prev = w0;
            }
            let spun = p.state.twist.omega;
            eprintln!("s14 h {h}: omega {spun} after 0.5 s, mean omega^2 vs linear-omega closed form {worst_radial:e}");
            assert!(spun > 0.5, "{spun}");
        }
    }

    #[test]
    fn s15_before_the_first_step_readings_are_the_steady_twist_whatever_the_commands() {
        let pr = PlantParams::default();
        let (b, rad) = (pr.vehicle.b, pr.vehicle.r);
        let drives = [
            sprockets(17.0, 13.0),
            sprockets(0.0, 0.0),
            sprockets(-40.0, 25.0),
            Drive::TractiveForces { f_l: 1e5, f_r: -1e5 },
            Drive::TractiveForces { f_l: 0.0, f_r: 0.0 },
        ];
        let twists = [
            Twist::default(),
            Twist { vx: 5.0, vy: 0.0, omega: 0.7 },
            Twist { vx: -2.0, vy: 0.0, omega: -1.2 },
            Twist { vx: 3.0, vy: 0.4, omega: 0.5 },
        ];
        for tw in twists {
            for point in [false, true] {
                for noise in [0.0, 0.3] {
                    let sensors = SensorParams {
                        acc_point_sample: point,
                        acc_noise_std: noise,
                        enc_noise_std: noise,
                        seed: 2,
                        ..SensorParams::default()
                    };
                    let mut p = sensor_plant(sensors);
                    p.state.twist = tw;
                    p.set_start_time(2.5);
                    // a step of length 0 is no step
                    p.advance(&drives[0], 0.0).unwrap();
                    assert_eq!(p.state.last_step, None);
                    let first = p.outputs(&drives[0]);
                    for d in drives {
                        let o = p.outputs(&d);
                        let bits = |o: &PlantOutputs| (o.acc.map(|a| a.map(f64::to_bits)), o.enc.map(f64::to_bits));
                        assert_eq!(bits(&o), bits(&first), "{tw:?} {d:?}: the commands must not matter");
                    }
                    let (acc, _, enc) = p.sensor_readings();
                    assert_eq!((acc, enc), (first.acc, first.enc));
                    let Twist { vx, vy, omega: w } = tw;
                    let tick = time_tick(2.5);
                    for (i, r) in p.sensors.acc_positions.iter().enumerate() {
                        let want = [-w * vy - w * w * r[0], w * vx - w * w * r[1]];
                        for ax in 0..2 {
                            let draw = noise * crate::sensors::standard_normal(2, channel::ACC[i][ax], tick);
                            assert!((acc[i][ax] - draw - want[ax]).abs() < 1e-14, "{tw:?}: {acc:?} vs {want:?}");
                        }
                    }
                    let want = [(vx + 0.5 * b * w) / rad, (vx - 0.5 * b * w) / rad];
                    let draws =
                        [channel::ENC_L, channel::ENC_R].map(|c| noise * crate::sensors::standard_normal(2, c, tick));
                    for s in 0..2 {
                        assert!((enc[s] - draws[s] - want[s]).abs() < 1e-14, "{tw:?}: {enc:?} vs {want:?}");
                    }
                }
            }
        }
    }

    #[test]
    fn s16_without_lateral_slip_the_mean_lateral_part_at_c_is_the_mean_of_omega_vx() {
        const N: usize = 20_000;
        let d = sprockets(14.0, 11.0);
        for h in [1e-3, 1e-2] {
            for t_start in [0.0, 0.05, 0.3] {
                let mut p = plant_at(Twist { vx: 2.0, vy: 0.0, omega: 0.1 });
                p.lateral_slip = false;
                run(&mut p, d, t_start, h);
                let (mean, coarse) = mean_over(&p, &d, h);
                assert_eq!(coarse.state.twist.vy, 0.0);
                let (w_vx, fine) = fine_run(&p, &d, h, N, |q| q.state.twist.omega * q.state.twist.vx);
                let want = simpson(&w_vx, h) / h;
                let [_, ay, _, _] = decompose(&mean, &p.sensors.acc_positions);
                let bound = trajectory_bound(&p, &coarse, &fine, h, SIMPSON_FLOOR);
                eprintln!(
                    "s16 h {h} t {t_start}: mean a_Cy {ay} vs mean omega vx {want}, |diff| {:e}",
                    (ay - want).abs()
                );
                assert!((ay - want).abs() <= bound, "h {h} t {t_start}: {ay} vs {want} (bound {bound:e})");
            }
        }
    }

    #[test]
    fn s17_turn_in_point_samples_alias_the_means_telescope() {
        // Sprockets 17/13 from rest, 1 ms steps: the yaw sticks until the turning moment beats the
        // footprint friction and breaks loose near 0.11 s. Over windows [t_a, t_b], the yaw
        // acceleration read from the accelerometers (projection over the triangle, as a least-squares
        // strapdown does), summed over the steps, against the change of the yaw rate.
        let d = sprockets(17.0, 13.0);
        let h = 1e-3;
        let mut p = plant_at(Twist::default());
        let pos = p.sensors.acc_positions;
        let (mut omega, mut wd_mean, mut wd_point) = (vec![0.0], vec![], vec![]);
        let (mut max_diff, mut max_at) = (0.0f64, 0.0);
        for _ in 0..500 {
            p.advance(&d, h).unwrap();
            let mean = p.sensor_readings().0;
            let mut q = p.clone();
            q.sensors.acc_point_sample = true;
            let point = q.sensor_readings().0;
            omega.push(p.state.twist.omega);
            wd_mean.push(decompose(&mean, &pos)[2]);
            wd_point.push(decompose(&point, &pos)[2]);
            for k in 0..6 {
                let diff = (mean[k / 2][k % 2] - point[k / 2][k % 2]).abs();
                if diff > max_diff {
                    (max_diff, max_at) = (diff, p.state.time);
                }
            }
        }
        eprintln!("s17: max |point - mean| {max_diff:.3} m/s^2 at t = {max_at:.3} s");
        for (a, b) in [(0, 100), (100, 110), (100, 120), (110, 130), (100, 300), (0, 500)] {
            let truth = omega[b] - omega[a];
            let sum_mean: f64 = wd_mean[a..b].iter().sum::<f64>() * h;
            let sum_point: f64 = wd_point[a..b].iter().sum::<f64>() * h;
            eprintln!(
                "s17 [{:.2}, {:.2}] s: delta omega {truth:.6} rad/s; sum of yaw accelerations times h: \
                 means {:.6} ({:.4}), point samples {:.6} ({:.4})",
                a as f64 * h,
                b as f64 * h,
                sum_mean,
                sum_mean / truth,
                sum_point,
                sum_point / truth
            );
            assert!((sum_mean - truth).abs() < 1e-9 * truth.abs().max(1.0), "{sum_mean} vs {truth}");
        }
    }

    #[test]
    fn s10_start_time_and_bad_sensor_parameters() {
        let d = sprockets(10.0, 10.0);
        let mut p = sensor_plant(SensorParams { gps_period: 0.1, ..SensorParams::default() });
        p.state.pose = Pose { x: 1.0, y: 2.0, theta: 0.0 };
        p.set_start_time(5.0);
        assert_eq!(p.state.gps_hold, GpsHold { index: 0, pose: p.state.pose });
        assert_eq!(p.outputs(&d).gps, [1.0, 2.0]);
        run(&mut p, d, 0.25, 1e-3);
        assert!((p.state.time - 5.25).abs() < 1e-12);
        assert_eq!(p.state.gps_hold.index, 2);
        let mut q = p.clone();
        q.sensors.gps_period = -1.0;
        let q0 = q.clone();
        assert!(matches!(q.advance(&d, 1e-3), Err(PlantError::InvalidParameters(e)) if e.contains("gps_period")));
        assert_eq!(q, q0);
        // a failed step leaves the time and the hold untouched
        let mut q = p.clone();
        q.tol.max_steps_per_call = 1;
        let q0 = q.clone();
        assert!(q.advance(&sprockets(100.0, -100.0), 10.0).is_err());
        assert_eq!(q, q0);
        // huge step with a tiny period: one split, no hang
        let mut q = sensor_plant(SensorParams { gps_period: 1e-9, ..SensorParams::default() });
        q.advance(&d, 0.5).unwrap();
        assert_eq!(q.state.gps_hold.index, gps_sample_index(0.5, 0.0, 1e-9));
    }
}
