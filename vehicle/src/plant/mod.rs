//! The plant: state (pose, twist, integrator memory), parameters and tolerances, advanced over a
//! communication step with the drive held constant.

use std::cell::Cell;

use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};

use crate::dynamics::{
    forces, icr_offset, sin_cos_near, slip_angle, track_speeds, twist_rate, Drive, ForceModel, Forces,
};
use crate::integrator::{integrate, IntegratorError, Memory, SplitState, SplitSystem, StepStats, Tolerances};
use crate::params::{PlantParams, TerrainParams};
use crate::planar::{PlanarState, Pose, Twist};
use crate::sensors::{
    accelerometer_integrands, accelerometer_readings, channel, gps_position, gps_sample_at,
    mean_accelerometer_readings, steady_accelerometer_readings, step_mean_noise_std, step_means, time_tick, with_noise,
    GpsHold, SensorParams, StepMeans, GPS_INSTANT_TOL,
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
    /// GPS fixes taken since the start (see [`Plant::gps_fixes`]).
    pub gps_fixes: u64,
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
    /// Pose and twist of C (`twist.v` is the `v` of eqs. 19 and 33).
    pub planar: PlanarState,
    /// Slip angle atan(v_lat/v), rad (eq. 1a).
    pub alpha: f64,
    /// Course angle theta + alpha, rad.
    pub beta: f64,
    /// ICR offset u = -v_lat/omega (regularised), m (eq. 13).
    pub u_icr: f64,
    /// Forces and track slips for the drive the outputs were asked for (eqs. 2, 23-27). Without
    /// lateral slip `f_y` is the constraint force that keeps v_lat = 0.
    pub forces: Forces,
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
    /// GPS fixes taken since the start, the one in `gps` the last ([`Plant::gps_fixes`]).
    pub gps_fixes: u64,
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
        let tw = Twist { v: v[0], v_lat: v[1], omega: v[2] };
        let r = self.model.twist_rate(&tw, &self.drive);
        Vector3::new(r.v, if self.lateral_slip { r.v_lat } else { 0.0 }, r.omega)
    }
    fn fast_jacobian(&self, v: &Vector3<f64>, _f0: &Vector3<f64>) -> (Matrix3<f64>, u64) {
        let j = self.model.twist_jacobian(&Twist { v: v[0], v_lat: v[1], omega: v[2] }, &self.drive);
        (self.constrained_jacobian(&j), 0)
    }
    fn fast_rate_and_jacobian(&self, v: &Vector3<f64>) -> (Vector3<f64>, Matrix3<f64>, u64) {
        let (r, j) = self.model.twist_rate_and_jacobian(&Twist { v: v[0], v_lat: v[1], omega: v[2] }, &self.drive);
        (Vector3::new(r.v, if self.lateral_slip { r.v_lat } else { 0.0 }, r.omega), self.constrained_jacobian(&j), 1)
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
        accelerometer_integrands(&Twist { v: v[0], v_lat: v[1], omega: v[2] })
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
            gps_fixes: 1,
            last_step: None,
        };
        Self { params, tol, lateral_slip: true, sensors: SensorParams::default(), state }
    }

    /// Starts the run at time `t0`, s: sets the current and start times and takes GPS sample 0 at the
    /// current pose, the first fix (call after setting the initial pose, before the first `advance`).
    pub fn set_start_time(&mut self, t0: f64) {
        self.state.time = t0;
        self.state.start_time = t0;
        self.state.gps_hold = GpsHold { index: 0, pose: self.state.pose };
        self.state.gps_fixes = 1;
    }

    /// The ground changes under the running plant: `terrain` replaces `params.terrain` from the
    /// next [`Plant::advance`] on, if the parameters with it pass [`PlantParams::validate`] (else
    /// the error says which is out of its range and the plant is left as it was). The pose, the
    /// twist and the sensors' memory of the last step are kept; the integrator's memory is not
    /// carried over the jump in the forces: the next internal step starts from the proposal that
    /// follows a jump of the drive ([`PlantState::h_restart`]) with a fresh Jacobian. The terrain
    /// already in force changes nothing (not even the integrator's memory).
    pub fn set_terrain(&mut self, terrain: TerrainParams) -> Result<(), String> {
        if terrain == self.params.terrain {
            return Ok(());
        }
        let params = PlantParams { terrain, ..self.params };
        params.validate()?;
        self.params = params;
        self.state.h_next = self.state.h_restart;
        self.state.jacobian = None;
        Ok(())
    }

    /// GPS fixes taken since the start, counting the one taken at the start: with `gps_period > 0`
    /// the index of the sample held plus 1 (the samples of the clock [`gps_sample_at`]); with
    /// `gps_period = 0`, where a fresh fix is taken at every communication point, 1 plus the number
    /// of steps of positive length. It changes exactly when the GPS reading is a new fix
    /// (saturating at `u64::MAX`).
    pub fn gps_fixes(&self) -> u64 {
        self.state.gps_fixes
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
            v: [s.twist.v, s.twist.v_lat, s.twist.omega],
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
        let (t, period) = (s.time, self.sensors.gps_period);
        let t_end = t + h;
        let (hold, stats) = self.integrate_to_gps_sample(&sys, &mut y, &mut mem, h)?;
        let twist = Twist { v: y.v[0], v_lat: y.v[1], omega: y.v[2] };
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
            start_time: s.start_time,
            gps_hold: hold,
            gps_fixes: if period > 0.0 {
                hold.index.saturating_add(1)
            } else if h > 0.0 {
                s.gps_fixes.saturating_add(1)
            } else {
                s.gps_fixes
            },
            last_step,
        };
        Ok(stats)
    }

    /// Integrates `y` over the step of length `h` from the state's time, split at the last GPS sample
    /// instant inside it (`gps_period > 0`), if any; returns the GPS sample then held and the work.
    fn integrate_to_gps_sample(
        &self,
        sys: &PlantSystem,
        y: &mut SplitState,
        mem: &mut Memory,
        h: f64,
    ) -> Result<(GpsHold, StepStats), PlantError> {
        let s = &self.state;
        let (t, t0, period) = (s.time, s.start_time, self.sensors.gps_period);
        let run = |y: &mut SplitState, mem: &mut Memory, h: f64| {
            integrate(sys, y, mem, h, &self.tol).map_err(PlantError::Integration)
        };
        let sample = gps_sample_at(t + h, t0, period);
        if !(period > 0.0 && sample.index > s.gps_hold.index) {
            return Ok((s.gps_hold, run(y, mem, h)?));
        }
        // Only the last sample instant inside the step matters for the held output: split there.
        let first = (sample.time - t).clamp(0.0, h);
        let slack = GPS_INSTANT_TOL * period;
        let index = sample.index;
        if first <= slack {
            // the instant is (within rounding) the start of the step
            let hold = GpsHold { index, pose: pose_of(y) };
            Ok((hold, run(y, mem, h)?))
        } else if h - first <= slack {
            // ... or its end
            let stats = run(y, mem, h)?;
            Ok((GpsHold { index, pose: pose_of(y) }, stats))
        } else {
            let mut stats = run(y, mem, first)?;
            let hold = GpsHold { index, pose: pose_of(y) };
            // the second part continues the first (no jump there): keep the first part's restart
            let h_restart = mem.h_restart;
            stats.add(&run(y, mem, h - first)?);
            mem.h_restart = h_restart;
            Ok((hold, stats))
        }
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
        // Without lateral slip F_y is the constraint force that keeps v_lat = 0.
        let f_y = if self.lateral_slip { f.f_y } else { p.vehicle.m * s.twist.omega * s.twist.v };
        PlantOutputs {
            planar: PlanarState { pose: s.pose, twist: s.twist },
            alpha,
            beta: s.pose.theta + alpha,
            u_icr: icr_offset(&s.twist),
            forces: Forces { f_y, ..f },
            v_l,
            v_r,
            acc,
            gps,
            enc,
            gps_fixes: s.gps_fixes,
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
    fn sensor_readings_with(&self, known: Option<(&Drive, &Forces)>) -> ([[f64; 2]; 3], [f64; 2], [f64; 2]) {
        let p = &self.params;
        let s = &self.state;
        let sn = &self.sensors;
        let tick = time_tick(s.time);
        let (mut acc, w) = match &s.last_step {
            None => (
                steady_accelerometer_readings(&s.twist, &sn.mounting.acc_positions),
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
                        rate.v_lat = 0.0;
                    }
                    accelerometer_readings(&s.twist, &rate, &sn.mounting.acc_positions)
                } else {
                    mean_accelerometer_readings(&last.means, &sn.mounting.acc_positions)
                };
                (acc, encoder_speeds(p, &s.twist, &last.drive, &f))
            }
        };
        // a mean over a step of several of the accelerometers' samples averages their noise
        let acc_std = match &s.last_step {
            Some(last) if !sn.acc_point_sample => {
                step_mean_noise_std(sn.acc_noise_std, sn.acc_sample_period, last.means.h)
            }
            _ => sn.acc_noise_std,
        };
        for (a, ch) in acc.iter_mut().zip(channel::ACC.iter()) {
            for axis in 0..2 {
                a[axis] = with_noise(a[axis], acc_std, sn.seed, ch[axis], tick);
            }
        }
        let (gps_pose, gps_tick) =
            if sn.gps_period > 0.0 { (s.gps_hold.pose, s.gps_hold.index) } else { (s.pose, tick) };
        let g = gps_position(&gps_pose, &sn.mounting.gps_lever_arm);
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

/// The time derivative of the plant's state `(pose, twist)` of `planar` under the forces `f` at
/// that state (those of [`Plant::outputs`], for the drive acting): the pose rate of eq. (5) and the
/// twist rate of eq. (20), with `v_lat' = 0` under the lateral constraint (`lateral_slip` false,
/// where `f.f_y` is the constraint force). These are the equations the plant's integrator solves
/// ([`PlantSystem`]), bit for bit: what an importer's own solver integrates under FMI Model
/// Exchange.
pub fn state_rate(p: &PlantParams, lateral_slip: bool, planar: &PlanarState, f: &Forces) -> (Pose, Twist) {
    let pose = crate::dynamics::pose_rate(&planar.pose, &planar.twist);
    let mut twist = twist_rate(p, &planar.twist, f);
    if !lateral_slip {
        twist.v_lat = 0.0;
    }
    (pose, twist)
}

/// The pose in the integrator's state.
fn pose_of(y: &SplitState) -> Pose {
    Pose { x: y.pos[0], y: y.pos[1], theta: y.angle }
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
pub fn encoder_speeds(p: &PlantParams, twist: &Twist, drive: &Drive, f: &Forces) -> [f64; 2] {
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
            assert_eq!(plant.state.twist.v_lat, 0.0);
        }
        let out = plant.outputs(&drive);
        let p = PlantParams::default();
        let wong = p.terrain.mu_t * p.weight() * p.vehicle.l / 4.0;
        assert!(out.planar.twist.omega > 0.1);
        assert!(
            ((out.forces.f_l - out.forces.f_r) * p.vehicle.b / 2.0 - wong).abs() < 1e-3 * wong,
            "{} vs {wong}",
            (out.forces.f_l - out.forces.f_r) * p.vehicle.b / 2.0
        );
        assert!(
            (out.forces.f_y - p.vehicle.m * out.planar.twist.omega * out.planar.twist.v).abs()
                < 1e-9 * out.forces.f_y.abs()
        );
        assert_eq!(out.u_icr, 0.0);
    }
}

#[cfg(test)]
mod state_rate_tests {
    use super::*;

    /// [`state_rate`] at the outputs' forces is what the integrator integrates, bit for bit, under
    /// either drive and with or without the lateral constraint.
    #[test]
    fn state_rate_is_the_integrated_system_bit_for_bit() {
        let pose = Pose { x: 1.5, y: -2.0, theta: 0.7 };
        let twist = Twist { v: 6.0, v_lat: 0.2, omega: -0.6 };
        let drives = [
            Drive::SprocketSpeeds { omega_l: 15.12, omega_r: 16.88 },
            Drive::TractiveForces { f_l: 2000.0, f_r: 3500.0 },
        ];
        for lateral_slip in [true, false] {
            for drive in drives {
                let mut plant = Plant::new(PlantParams::default(), Tolerances::default(), pose, twist);
                plant.lateral_slip = lateral_slip;
                let out = plant.outputs(&drive);
                let (p, t) = state_rate(&plant.params, lateral_slip, &out.planar, &out.forces);
                let sys = PlantSystem::new(ForceModel::new(&plant.params), drive, lateral_slip);
                let v = Vector3::new(twist.v, twist.v_lat, twist.omega);
                let rate = sys.fast_rate(&v);
                let pos = sys.position_rate(&v, pose.theta);
                let got = [p.x, p.y, p.theta, t.v, t.v_lat, t.omega].map(f64::to_bits);
                let want = [pos[0], pos[1], sys.angle_rate(&v), rate[0], rate[1], rate[2]].map(f64::to_bits);
                assert_eq!(got, want, "lateral_slip {lateral_slip}, {drive:?}");
            }
        }
    }
}

#[cfg(test)]
mod sensor_tests;
#[cfg(test)]
mod tests;
