//! Planar rigid-body dynamics of the skid-steered vehicle: track speeds, forces of section 2.3 and the
//! body-frame Newton-Euler equations (eq. 20 as corrected in docs/model.md §3).
//!
//! Sign convention (paper, docs/model.md §1): x_B forward, y_B to the left of x_B in the usual x-y plane,
//! yaw counter-clockwise. The track called "left" sits at body `y = -b/2`, so it runs faster when the
//! yaw rate is positive: `V_l = v + (b/2) omega`, `V_r = v - (b/2) omega`, and a left track
//! running faster turns the vehicle towards increasing theta.

use serde::{Deserialize, Serialize};

use crate::friction::{lateral_friction, lateral_friction_with_slopes, longitudinal_resistance};
use crate::params::PlantParams;
use crate::planar::{rotate, Pose, Twist};
use crate::terramechanics::{
    slip_for_traction, slip_ratio, slip_ratio_track_speed_slope, traction_force, traction_force_slope,
};

/// What drives the tracks during a step.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum Drive {
    /// Sprocket angular speeds, rad/s; the tractive forces follow from the slip (eqs. 2, 23).
    SprocketSpeeds { omega_l: f64, omega_r: f64 },
    /// Tractive forces applied as commanded, N, unlimited (the paper's ideal loop).
    TractiveForces { f_l: f64, f_r: f64 },
}

impl Drive {
    /// True when both commands are finite.
    pub fn is_finite(&self) -> bool {
        match *self {
            Drive::SprocketSpeeds { omega_l, omega_r } => omega_l.is_finite() && omega_r.is_finite(),
            Drive::TractiveForces { f_l, f_r } => f_l.is_finite() && f_r.is_finite(),
        }
    }
}

/// All forces on the vehicle at one instant (N, N m) and the track slips.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Forces {
    /// Tractive forces of the left and right tracks, N (eq. 23).
    pub f_l: f64,
    pub f_r: f64,
    /// Longitudinal resistances, N, signed along each track's velocity (eq. 24).
    pub r_l: f64,
    pub r_r: f64,
    /// Lateral friction force on the vehicle, N (eq. 25).
    pub f_y: f64,
    /// Lateral friction moment on the vehicle about C, N m (eq. 27, corrected sign).
    pub m_z: f64,
    /// Slip ratios of the left and right tracks (eq. 2, normalised to [-1, 1]).
    pub sigma_l: f64,
    pub sigma_r: f64,
}

/// Longitudinal speeds of the left and right track centre lines, m/s: `v ± (b/2) omega` (eq. 2).
pub fn track_speeds(twist: &Twist, b: f64) -> (f64, f64) {
    let d = 0.5 * b * twist.omega;
    (twist.v + d, twist.v - d)
}

/// Forces of section 2.3 (eqs. 22-27) for the given twist and drive.
pub fn forces(p: &PlantParams, twist: &Twist, drive: &Drive) -> Forces {
    ForceModel::new(p).forces(twist, drive)
}

/// The force laws with the derived constants (W, F_m) precomputed, for repeated evaluation.
#[derive(Clone, Copy, Debug)]
pub struct ForceModel<'a> {
    pub params: &'a PlantParams,
    /// Weight W, N.
    pub weight: f64,
    /// Maximum traction per track F_m, N (eq. 22).
    pub f_max: f64,
}

impl<'a> ForceModel<'a> {
    /// Precomputes W and F_m.
    pub fn new(params: &'a PlantParams) -> Self {
        Self { params, weight: params.weight(), f_max: params.max_traction() }
    }

    /// Forces of section 2.3 (eqs. 22-27), including the slips (for a force drive they are obtained
    /// by inverting eq. 23, ±1 when saturated).
    pub fn forces(&self, twist: &Twist, drive: &Drive) -> Forces {
        let mut f = self.forces_no_sigma(twist, drive);
        if let Drive::TractiveForces { f_l, f_r } = *drive {
            let (l, k) = (self.params.vehicle.l, self.params.terrain.k);
            f.sigma_l = slip_for_traction(f_l, self.f_max, l, k).slip;
            f.sigma_r = slip_for_traction(f_r, self.f_max, l, k).slip;
        }
        f
    }

    /// As [`ForceModel::forces`] but without inverting the traction law for a force drive (sigma = 0
    /// then); the dynamics do not need it.
    #[inline(always)]
    pub fn forces_no_sigma(&self, twist: &Twist, drive: &Drive) -> Forces {
        let p = self.params;
        let v = &p.vehicle;
        let t = &p.terrain;
        let w = self.weight;
        let fm = self.f_max;
        let (vl, vr) = track_speeds(twist, v.b);
        let (f_l, f_r, sigma_l, sigma_r) = match *drive {
            Drive::SprocketSpeeds { omega_l, omega_r } => {
                let sl = slip_ratio(omega_l, vl, v.r, p.reg.v_eps);
                let sr = slip_ratio(omega_r, vr, v.r, p.reg.v_eps);
                (traction_force(sl, fm, v.l, t.k), traction_force(sr, fm, v.l, t.k), sl, sr)
            }
            Drive::TractiveForces { f_l, f_r } => (f_l, f_r, 0.0, 0.0),
        };
        let r_l = longitudinal_resistance(vl, t.mu_l, w, p.reg.v_fric);
        let r_r = longitudinal_resistance(vr, t.mu_l, w, p.reg.v_fric);
        let (f_y, m_z) = lateral_friction(twist.v_lat, twist.omega, v.l, t.mu_t, w, p.reg.v_fric);
        Forces { f_l, f_r, r_l, r_r, f_y, m_z, sigma_l, sigma_r }
    }

    /// Twist rate (eq. 20 corrected, see [`twist_rate`]) for the given twist and drive.
    #[inline(always)]
    pub fn twist_rate(&self, twist: &Twist, drive: &Drive) -> Twist {
        twist_rate(self.params, twist, &self.forces_no_sigma(twist, drive))
    }

    /// Analytic Jacobian d(twist rate)/d(v, v_lat, omega), rows (v', v_lat', omega'); one-sided at the
    /// kinks of the regularised laws.
    pub fn twist_jacobian(&self, twist: &Twist, drive: &Drive) -> [[f64; 3]; 3] {
        self.twist_rate_and_jacobian(twist, drive).1
    }

    /// [`ForceModel::twist_rate`] and [`ForceModel::twist_jacobian`] at the same twist, sharing the
    /// track speeds, the slips and the footprint integration (the rate is the same, bit for bit).
    pub fn twist_rate_and_jacobian(&self, twist: &Twist, drive: &Drive) -> (Twist, [[f64; 3]; 3]) {
        let p = self.params;
        let v = &p.vehicle;
        let t = &p.terrain;
        let w = self.weight;
        let fm = self.f_max;
        let (vl, vr) = track_speeds(twist, v.b);
        // tractive forces and their slopes along the track speeds
        let (f_l, f_r, dfl, dfr) = match *drive {
            Drive::SprocketSpeeds { omega_l, omega_r } => {
                let e = p.reg.v_eps;
                let sl = slip_ratio(omega_l, vl, v.r, e);
                let sr = slip_ratio(omega_r, vr, v.r, e);
                (
                    traction_force(sl, fm, v.l, t.k),
                    traction_force(sr, fm, v.l, t.k),
                    traction_force_slope(sl, fm, v.l, t.k) * slip_ratio_track_speed_slope(omega_l, vl, v.r, e),
                    traction_force_slope(sr, fm, v.l, t.k) * slip_ratio_track_speed_slope(omega_r, vr, v.r, e),
                )
            }
            Drive::TractiveForces { f_l, f_r } => (f_l, f_r, 0.0, 0.0),
        };
        let wf = p.reg.v_fric;
        let r_l = longitudinal_resistance(vl, t.mu_l, w, wf);
        let r_r = longitudinal_resistance(vr, t.mu_l, w, wf);
        let (f_y, m_z, lj) = lateral_friction_with_slopes(twist.v_lat, twist.omega, v.l, t.mu_t, w, wf);
        let forces = Forces { f_l, f_r, r_l, r_r, f_y, m_z, sigma_l: 0.0, sigma_r: 0.0 };
        let dr = |vt: f64| if wf > 0.0 && vt.abs() < wf { t.mu_l * 0.5 * w / wf } else { 0.0 };
        let a_l = dfl - dr(vl);
        let a_r = dfr - dr(vr);
        let hb = 0.5 * v.b;
        let (inv_m, inv_i) = (1.0 / v.m, 1.0 / v.inertia);
        let jacobian = [
            [(a_l + a_r) * inv_m, twist.omega, hb * (a_l - a_r) * inv_m + twist.v_lat],
            [-twist.omega, lj[0][0] * inv_m, lj[0][1] * inv_m - twist.v],
            [hb * (a_l - a_r) * inv_i, lj[1][0] * inv_i, (hb * hb * (a_l + a_r) + lj[1][1]) * inv_i],
        ];
        (twist_rate(p, twist, &forces), jacobian)
    }
}

/// Body-frame Newton-Euler (eq. 20, corrected per docs/model.md §3):
/// `m (v' - omega v_lat) = F_l + F_r - R_l - R_r`, `m (v_lat' + omega v) = F_y`,
/// `I omega' = (F_l - F_r) b/2 - (R_l - R_r) b/2 + M_z`.
///
/// Moment of the resistances: `R_l` acts along -x at `y = -b/2`, moment `y Fx - ... = (-b/2)(-(-R_l))`
/// i.e. `-R_l b/2`; `R_r` at `y = +b/2` gives `+R_r b/2`. When both tracks roll forward (R_l = R_r)
/// this vanishes as in eq. (26); in a spin in place it adds `-mu_l W b/2` against the rotation.
pub fn twist_rate(p: &PlantParams, twist: &Twist, f: &Forces) -> Twist {
    let v = &p.vehicle;
    let half_b = 0.5 * v.b;
    // the reciprocals do not depend on the state: off the critical path of the evaluation
    let (inv_m, inv_i) = (1.0 / v.m, 1.0 / v.inertia);
    // Sums grouped so that the left/right mirror image is reproduced bit for bit.
    let fx = (f.f_l + f.f_r) - (f.r_l + f.r_r);
    let mz = (f.f_l - f.f_r) * half_b - (f.r_l - f.r_r) * half_b + f.m_z;
    Twist { v: fx * inv_m + twist.omega * twist.v_lat, v_lat: f.f_y * inv_m - twist.omega * twist.v, omega: mz * inv_i }
}

/// Pose rates (eq. 5 with the rotation matrix of eq. 4): `x' = v cos th - v_lat sin th`,
/// `y' = v sin th + v_lat cos th`, `theta' = omega`.
pub fn pose_rate(pose: &Pose, twist: &Twist) -> Pose {
    let r = rotate(pose.theta, twist.velocity());
    Pose { x: r.x, y: r.y, theta: twist.omega }
}

/// Largest heading difference, rad, over which [`sin_cos_near`] applies.
pub const NEAR_HEADING: f64 = 0.03;

/// `(sin theta, cos theta)` from `(s0, c0) = (sin theta0, cos theta0)` of a heading `theta0` within
/// [`NEAR_HEADING`] of `theta`, by the addition theorem with the Taylor series of the difference
/// (to within rounding: the first omitted terms are below 1e-17); `None` when farther (or NaN).
/// Cheaper than `sin_cos` when many nearby headings are rotated, as the stages of a step are.
#[inline]
pub fn sin_cos_near(theta: f64, theta0: f64, s0: f64, c0: f64) -> Option<(f64, f64)> {
    let d = theta - theta0;
    if !(d.abs() <= NEAR_HEADING) {
        return None;
    }
    let d2 = d * d;
    let sd = d * (1.0 + d2 * (-1.0 / 6.0 + d2 * (1.0 / 120.0 - d2 * (1.0 / 5040.0))));
    let cd = 1.0 + d2 * (-0.5 + d2 * (1.0 / 24.0 - d2 * (1.0 / 720.0)));
    Some((s0 * cd + c0 * sd, c0 * cd - s0 * sd))
}

/// Slip angle alpha = atan(v_lat/v), rad (eq. 1a); 0 at v = v_lat = 0, ±pi/2 at v = 0. For v < 0 it
/// is measured from the -x_B direction (the direction of travel when reversing).
pub fn slip_angle(twist: &Twist) -> f64 {
    if twist.v == 0.0 && twist.v_lat == 0.0 {
        0.0
    } else {
        (twist.v_lat / twist.v).atan()
    }
}

/// Offset of the instantaneous centre of rotation along x_B, m (eq. 13): `u = -v_lat/omega`, regularised
/// as `-v_lat omega / (omega^2 + 1e-12)` so it stays finite (and tends to 0) as omega -> 0.
pub fn icr_offset(twist: &Twist) -> f64 {
    -twist.v_lat * twist.omega / (twist.omega * twist.omega + 1e-12)
}

/// Kinetic energy `m (v^2 + v_lat^2)/2 + I omega^2/2`, J.
pub fn kinetic_energy(p: &PlantParams, twist: &Twist) -> f64 {
    0.5 * p.vehicle.m * (twist.v * twist.v + twist.v_lat * twist.v_lat)
        + 0.5 * p.vehicle.inertia * twist.omega * twist.omega
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn track_speeds_left_is_faster_for_positive_yaw() {
        let (vl, vr) = track_speeds(&Twist { v: 2.0, v_lat: 0.3, omega: 1.0 }, 1.1);
        assert!((vl - 2.55).abs() < 1e-15 && (vr - 1.45).abs() < 1e-15);
        // rigid-body check: velocity of the point (0, -b/2) is v - omega * y = v + omega b/2
        let y_left = -0.55;
        assert!((vl - (2.0 - 1.0 * y_left)).abs() < 1e-15);
    }

    #[test]
    fn moments_from_lever_arms() {
        // Each force on its own: moment = x Fy - y Fx with the left track at y = -b/2.
        let p = PlantParams::default();
        let (b, inertia) = (p.vehicle.b, p.vehicle.inertia);
        let tw = Twist::default();
        let cases = [
            // (f_l, f_r, r_l, r_r, m_z, expected moment)
            (100.0, 0.0, 0.0, 0.0, 0.0, -(-b / 2.0) * 100.0),
            (0.0, 100.0, 0.0, 0.0, 0.0, -(b / 2.0) * 100.0),
            (0.0, 0.0, 100.0, 0.0, 0.0, -(-b / 2.0) * -100.0),
            (0.0, 0.0, 0.0, 100.0, 0.0, -(b / 2.0) * -100.0),
            (0.0, 0.0, 0.0, 0.0, 7.0, 7.0),
        ];
        for (f_l, f_r, r_l, r_r, m_z, want) in cases {
            let f = Forces { f_l, f_r, r_l, r_r, f_y: 0.0, m_z, sigma_l: 0.0, sigma_r: 0.0 };
            let rate = twist_rate(&p, &tw, &f);
            assert!((rate.omega * inertia - want).abs() < 1e-9, "{f:?}");
            let fx = f_l + f_r - r_l - r_r;
            assert!((rate.v * p.vehicle.m - fx).abs() < 1e-9);
        }
    }

    #[test]
    fn coriolis_terms() {
        let p = PlantParams::default();
        let tw = Twist { v: 3.0, v_lat: -1.0, omega: 0.5 };
        let rate = twist_rate(&p, &tw, &Forces::default());
        assert!((rate.v + 0.5).abs() < 1e-15);
        assert!((rate.v_lat + 0.5 * 3.0).abs() < 1e-15);
    }

    #[test]
    fn pose_rate_rotation() {
        let tw = Twist { v: 2.0, v_lat: 1.0, omega: 0.3 };
        let cases =
            [(0.0, (2.0, 1.0)), (std::f64::consts::FRAC_PI_2, (-1.0, 2.0)), (std::f64::consts::PI, (-2.0, -1.0))];
        for (th, (xd, yd)) in cases {
            let r = pose_rate(&Pose { x: 5.0, y: 6.0, theta: th }, &tw);
            assert!((r.x - xd).abs() < 1e-12 && (r.y - yd).abs() < 1e-12 && r.theta == 0.3);
        }
    }

    #[test]
    fn sin_cos_near_matches_sin_cos() {
        for theta0 in [-8.2, -1.0, 0.0, 0.3, 2.9, 1e3] {
            let (s0, c0) = f64::sin_cos(theta0);
            for j in -29..=29 {
                let theta = theta0 + j as f64 * 1e-3;
                let (s, c) = sin_cos_near(theta, theta0, s0, c0).expect("within reach");
                let (sw, cw) = theta.sin_cos();
                assert!((s - sw).abs() <= 4e-16 && (c - cw).abs() <= 4e-16, "{theta0} {j}: {s} {c} vs {sw} {cw}");
            }
            assert!(sin_cos_near(theta0 + 0.031, theta0, s0, c0).is_none());
            assert!(sin_cos_near(f64::NAN, theta0, s0, c0).is_none());
        }
    }

    #[test]
    fn forces_sprocket_and_ideal() {
        let p = PlantParams::default();
        let tw = Twist { v: 7.5, v_lat: 0.0, omega: 0.0 };
        let f = forces(&p, &tw, &Drive::SprocketSpeeds { omega_l: 16.0, omega_r: 16.0 });
        assert!((f.sigma_l - (1.0 - 7.5 / 8.0)).abs() < 1e-15);
        assert_eq!(f.f_l, f.f_r);
        assert!(f.f_l > 0.0);
        assert!((f.r_l - 0.6 * p.weight() / 2.0).abs() < 1e-9);
        let f = forces(&p, &tw, &Drive::TractiveForces { f_l: 5000.0, f_r: -1e9 });
        assert_eq!((f.f_l, f.f_r), (5000.0, -1e9));
        assert_eq!(f.sigma_r, -1.0);
        assert!(f.sigma_l > 0.0 && f.sigma_l < 0.01);
    }

    #[test]
    fn analytic_jacobian_matches_finite_differences() {
        let p = PlantParams::default();
        let fm = ForceModel::new(&p);
        let states = [
            Twist { v: 7.5, v_lat: 0.0, omega: 0.0 },
            Twist { v: 8.0, v_lat: -1.6, omega: 0.8 },
            Twist { v: 0.003, v_lat: 0.002, omega: -0.001 },
            Twist { v: 0.0, v_lat: 0.0, omega: 3.5 },
            Twist { v: -2.0, v_lat: 0.5, omega: -0.3 },
            Twist { v: 1.0, v_lat: 3.0, omega: 0.2 },
        ];
        let drives = [
            Drive::SprocketSpeeds { omega_l: 16.0, omega_r: 16.0 },
            Drive::SprocketSpeeds { omega_l: 18.0, omega_r: 14.0 },
            Drive::SprocketSpeeds { omega_l: 4.0, omega_r: -4.0 },
            Drive::SprocketSpeeds { omega_l: 0.01, omega_r: 0.0 },
            Drive::TractiveForces { f_l: 1000.0, f_r: -2000.0 },
        ];
        for tw in states {
            for d in drives {
                let j = fm.twist_jacobian(&tw, &d);
                let x = [tw.v, tw.v_lat, tw.omega];
                for c in 0..3 {
                    let h = 1e-7 * x[c].abs().max(0.1);
                    let mut xp = x;
                    let mut xm = x;
                    xp[c] += h;
                    xm[c] -= h;
                    let rp = fm.twist_rate(&Twist { v: xp[0], v_lat: xp[1], omega: xp[2] }, &d);
                    let rm = fm.twist_rate(&Twist { v: xm[0], v_lat: xm[1], omega: xm[2] }, &d);
                    let col = [
                        (rp.v - rm.v) / (2.0 * h),
                        (rp.v_lat - rm.v_lat) / (2.0 * h),
                        (rp.omega - rm.omega) / (2.0 * h),
                    ];
                    for r in 0..3 {
                        let scale = j[r].iter().fold(1.0f64, |a, b| a.max(b.abs()));
                        assert!(
                            (j[r][c] - col[r]).abs() <= 1e-4 * scale,
                            "{tw:?} {d:?} J[{r}][{c}] = {} vs {}",
                            j[r][c],
                            col[r]
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn fused_rate_and_jacobian_are_those_of_the_separate_functions() {
        let p = PlantParams::default();
        let fm = ForceModel::new(&p);
        for v in [-3.0, 0.0, 0.004, 7.9] {
            for (v_lat, omega) in [(0.0, 0.0), (1.6, -0.8), (-0.003, 0.002), (0.4, 2.5)] {
                let tw = Twist { v, v_lat, omega };
                for d in [
                    Drive::SprocketSpeeds { omega_l: 16.9, omega_r: 15.1 },
                    Drive::SprocketSpeeds { omega_l: 4.0, omega_r: -4.0 },
                    Drive::TractiveForces { f_l: 3e4, f_r: -1e3 },
                ] {
                    let (rate, j) = fm.twist_rate_and_jacobian(&tw, &d);
                    let bits = |t: Twist| [t.v, t.v_lat, t.omega].map(f64::to_bits);
                    assert_eq!(bits(rate), bits(fm.twist_rate(&tw, &d)), "{tw:?} {d:?}");
                    assert_eq!(j, fm.twist_jacobian(&tw, &d));
                }
            }
        }
    }

    #[test]
    fn slip_angle_and_icr() {
        let cases = [
            (Twist { v: 0.0, v_lat: 0.0, omega: 0.0 }, 0.0, 0.0),
            (Twist { v: 8.0, v_lat: -1.6, omega: 0.8 }, (-0.2f64).atan(), 2.0),
            (Twist { v: 1.0, v_lat: 0.5, omega: 0.0 }, 0.5f64.atan(), 0.0),
            (Twist { v: 0.0, v_lat: 1.0, omega: -1.0 }, std::f64::consts::FRAC_PI_2, 1.0),
        ];
        for (tw, alpha, u) in cases {
            assert!((slip_angle(&tw) - alpha).abs() < 1e-12, "{tw:?}");
            assert!((icr_offset(&tw) - u).abs() < 1e-9, "{tw:?}");
        }
    }
}
