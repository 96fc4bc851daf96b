//! The plant: state (pose, twist, integrator memory), parameters and tolerances, advanced over a
//! communication step with the drive held constant.

use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};

use crate::dynamics::{forces, icr_offset, pose_rate, slip_angle, track_speeds, Drive, ForceModel, Pose, Twist};
use crate::integrator::{integrate, IntegratorError, Memory, SplitState, SplitSystem, StepStats, Tolerances};
use crate::params::PlantParams;

/// Complete dynamic state of the plant; cloning or (de)serialising it and continuing reproduces a run
/// bit for bit.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct PlantState {
    pub pose: Pose,
    pub twist: Twist,
    /// Proposed next internal step of the integrator, s.
    pub h_next: f64,
    /// Integrator memory: last Newton contraction estimate.
    pub newton_eta: f64,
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
}

/// The plant's equations in the integrator's split form, for a held drive.
pub struct PlantSystem<'a> {
    pub model: ForceModel<'a>,
    /// See [`Plant::lateral_slip`].
    pub lateral_slip: bool,
    pub drive: Drive,
}

impl SplitSystem for PlantSystem<'_> {
    #[inline]
    fn fast_rate(&self, v: &Vector3<f64>) -> Vector3<f64> {
        let tw = Twist { vx: v[0], vy: v[1], omega: v[2] };
        let r = self.model.twist_rate(&tw, &self.drive);
        Vector3::new(r.vx, if self.lateral_slip { r.vy } else { 0.0 }, r.omega)
    }
    fn fast_jacobian(&self, v: &Vector3<f64>, _f0: &Vector3<f64>) -> (Matrix3<f64>, u64) {
        let j = self.model.twist_jacobian(&Twist { vx: v[0], vy: v[1], omega: v[2] }, &self.drive);
        (Matrix3::from_fn(|r, c| if r == 1 && !self.lateral_slip { 0.0 } else { j[r][c] }), 0)
    }
    #[inline]
    fn angle_rate(&self, v: &Vector3<f64>) -> f64 {
        v[2]
    }
    #[inline]
    fn position_rate(&self, v: &Vector3<f64>, angle: f64) -> [f64; 2] {
        let r = pose_rate(&Pose { x: 0.0, y: 0.0, theta: angle }, &Twist { vx: v[0], vy: v[1], omega: v[2] });
        [r.x, r.y]
    }
}

impl Plant {
    /// A plant at the given initial pose and twist.
    pub fn new(params: PlantParams, tol: Tolerances, pose: Pose, twist: Twist) -> Self {
        let h_next = tol.h_initial;
        Self { params, tol, lateral_slip: true, state: PlantState { pose, twist, h_next, newton_eta: 1.0 } }
    }

    /// Integrates the plant over `[t, t + h]` (h in s) with `drive` held constant. On error the state
    /// is left exactly as it was before the call.
    pub fn advance(&mut self, drive: &Drive, h: f64) -> Result<StepStats, PlantError> {
        self.params.validate().map_err(PlantError::InvalidParameters)?;
        self.tol.validate().map_err(PlantError::InvalidParameters)?;
        if !drive.is_finite() {
            return Err(PlantError::InvalidInput(format!("drive {drive:?} is not finite")));
        }
        if !(h.is_finite() && h >= 0.0) {
            return Err(PlantError::InvalidInput(format!("communication step {h} must be finite and >= 0")));
        }
        let s = &self.state;
        let mut y = SplitState {
            v: [s.twist.vx, s.twist.vy, s.twist.omega],
            angle: s.pose.theta,
            pos: [s.pose.x, s.pose.y],
        };
        let mut mem = Memory { h_next: s.h_next, eta: s.newton_eta };
        let sys = PlantSystem { model: ForceModel::new(&self.params), drive: *drive, lateral_slip: self.lateral_slip };
        let stats = integrate(&sys, &mut y, &mut mem, h, &self.tol).map_err(PlantError::Integration)?;
        self.state = PlantState {
            pose: Pose { x: y.pos[0], y: y.pos[1], theta: y.angle },
            twist: Twist { vx: y.v[0], vy: y.v[1], omega: y.v[2] },
            h_next: mem.h_next,
            newton_eta: mem.eta,
        };
        Ok(stats)
    }

    /// Outputs at the current state for the given drive.
    pub fn outputs(&self, drive: &Drive) -> PlantOutputs {
        let p = &self.params;
        let s = &self.state;
        let f = forces(p, &s.twist, drive);
        let (v_l, v_r) = track_speeds(&s.twist, p.vehicle.b);
        let alpha = slip_angle(&s.twist);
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
        assert!(((out.f_l - out.f_r) * p.vehicle.b / 2.0 - wong).abs() < 1e-3 * wong, "{} vs {wong}", (out.f_l - out.f_r) * p.vehicle.b / 2.0);
        assert!((out.f_y - p.vehicle.m * out.omega * out.v).abs() < 1e-9 * out.f_y.abs());
        assert_eq!(out.u_icr, 0.0);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dynamics::{kinetic_energy, twist_rate};
    use crate::terramechanics::{slip_for_traction, sprocket_speed_for_slip};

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
        eprintln!("t3: v {} omega {} R {radius}: u {} vs {u_want} rel {:e}; F_y {} vs m omega vx {}", o.v, o.omega, o.u_icr, (o.u_icr - u_want) / u_want, o.f_y, m * o.omega * o.v);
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
            [s.pose.x, s.pose.y, s.pose.theta, s.twist.vx, s.twist.vy, s.twist.omega, s.h_next, s.newton_eta]
                .map(f64::to_bits)
        };
        assert_eq!(bits(&p.state), bits(&restored.state));
        assert_eq!(bits(&p.state), bits(&cloned.state));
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
        assert!(matches!(p.advance(&Drive::TractiveForces { f_l: f64::INFINITY, f_r: 0.0 }, 1e-3), Err(PlantError::InvalidInput(_))));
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
}
