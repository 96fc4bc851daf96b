//! Measurement updates of the filter: sequential scalar EKF updates in Joseph form.

use super::model::{Belief, StateMat, IMU, IS, ITH, IV, IVL, IW, IX, IY, N};
use nalgebra::{Matrix2, SMatrix, SVector, Vector2};
use vehicle::{perp, rotate};

/// Scalar EKF update for `z - h(s) = innov` with row `hrow` and measurement variance `var`
/// (Joseph form, expanded for a scalar measurement: `(I - k h) P (I - k h)^T + k var k^T =
/// P - k (P h^T)^T - (P h^T) k^T + (h P h^T + var) k k^T`, O(N^2)). Returns the normalised
/// innovation squared `innov^2 / S`, or `None` (and no change) when the innovation variance is not
/// positive and finite.
pub fn scalar_update(b: &mut Belief, hrow: &[f64; N], innov: f64, var: f64) -> Option<f64> {
    let h = SVector::<f64, N>::from_row_slice(hrow);
    let ph = cov_times(&b.p, hrow);
    let sv = h.dot(&ph) + var;
    if !(sv.is_finite() && sv > 0.0 && innov.is_finite()) {
        return None;
    }
    let k = ph / sv;
    b.s += k * innov;
    // the upper triangle, mirrored: a symmetric covariance (every update and propagation keeps it
    // so) stays exactly symmetric
    for i in 0..N {
        for j in i..N {
            let x = b.p[(i, j)] + sv * k[i] * k[j] - k[i] * ph[j] - ph[i] * k[j];
            b.p[(i, j)] = x;
            b.p[(j, i)] = x;
        }
    }
    Some(innov * innov / sv)
}

/// `P h^T`, summed as nalgebra's `P * h` sums (over the columns in ascending order), skipping the
/// zeros of `h`: a measurement row has two to six nonzeros of nine.
fn cov_times(p: &StateMat, hrow: &[f64; N]) -> SVector<f64, N> {
    let mut ph = SVector::<f64, N>::zeros();
    for (k, &hk) in hrow.iter().enumerate() {
        if hk != 0.0 {
            for i in 0..N {
                ph[i] += p[(i, k)] * hk;
            }
        }
    }
    ph
}

/// Innovation variance `h P h^T + var` of a scalar measurement, summed as nalgebra's
/// `(h * P) * h^T` sums, skipping the zeros of `h` (for the symmetric `P`, `(h P)_j` is
/// [`cov_times`]'s entry `j`, its terms in the same order).
fn innovation_variance(b: &Belief, hrow: &[f64; N], var: f64) -> f64 {
    let hp = cov_times(&b.p, hrow);
    let mut hph = 0.0;
    for (j, &hj) in hrow.iter().enumerate() {
        if hj != 0.0 {
            hph += hp[j] * hj;
        }
    }
    hph + var
}

/// The strapdown's squared yaw rate `z` against the model: `omega^2` for a point sample, the mean
/// of `omega^2` over the step `dt` for a step mean (omega linear in time, rising by `d_omega` over
/// the step: `omega^2 - omega d_omega + d_omega^2 / 3` with omega at the end). Applied only where it
/// carries information: `|omega|` above `omega_min` and three of the filter's own standard
/// deviations, so it never decides the sign near a zero crossing. Returns whether it was applied.
pub fn yaw_rate_magnitude(b: &mut Belief, z: f64, d_omega: f64, var: f64, omega_min: f64) -> bool {
    let w = b.s[IW];
    let sd = b.p[(IW, IW)].max(0.0).sqrt();
    if w.abs() < omega_min.max(3.0 * sd) {
        return false;
    }
    let model = w * w - w * d_omega + d_omega * d_omega / 3.0;
    let mut hrow = [0.0; N];
    hrow[IW] = 2.0 * w - d_omega;
    scalar_update(b, &hrow, z - model, var).is_some()
}

/// Normalisation of the slip ratio, the plant's: `(r w - V) / max(|r w|, |V|, floor)`; returns
/// the normaliser and its derivative with respect to `V`.
fn slip_normaliser(rw: f64, track_speed: f64, floor: f64) -> (f64, f64) {
    let (a, v) = (rw.abs(), track_speed.abs());
    if v >= a && v >= floor {
        (v, track_speed.signum())
    } else {
        (a.max(floor), 0.0)
    }
}

/// Outcome of one encoder update.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EncoderUpdate {
    /// Normalised innovation squared before any slip re-acquisition.
    pub nis: f64,
    /// True when the innovation exceeded the gate and the slip state was re-acquired.
    pub slip_jump: bool,
}

/// Encoder `k` (0 left, 1 right) reading the sprocket's track speed `rw = r w_k`, m/s, against the
/// model `rw = V_k + s_k max(|rw|, |V_k|, floor)` (the plant's slip ratio `s_k` solved for the
/// sprocket speed), `V_l = v + (b/2) omega`, `V_r = v - (b/2) omega`; `var` the reading's white
/// noise. When the normalised innovation exceeds `gate` the slip has jumped (the drive changed
/// abruptly, or the track broke loose): the slip's variance is raised by the square of the slip
/// change that explains the innovation before the update, so the slip absorbs the jump and the
/// twist does not.
pub fn encoder(b: &mut Belief, k: usize, rw: f64, half_tread: f64, var: f64, floor: f64, gate: f64) -> EncoderUpdate {
    let sign = if k == 0 { 1.0 } else { -1.0 };
    let is = IS[k];
    let track = b.s[IV] + sign * half_tread * b.s[IW];
    let (n, dn) = slip_normaliser(rw, track, floor);
    let slip = b.s[is];
    let mut hrow = [0.0; N];
    hrow[IV] = 1.0 + slip * dn;
    hrow[IW] = sign * half_tread * (1.0 + slip * dn);
    hrow[is] = n;
    let innov = rw - track - slip * n;
    let nis = innov * innov / innovation_variance(b, &hrow, var);
    let slip_jump = nis > gate;
    if slip_jump {
        b.p[(is, is)] += (innov / n).powi(2);
    }
    scalar_update(b, &hrow, innov, var);
    EncoderUpdate { nis, slip_jump }
}

/// Encoder `k` (0 left, 1 right) of a slowly turning sprocket read as its track's speed:
/// `rw = V_k` with `V_l = v + (b/2) omega`, `V_r = v - (b/2) omega`, variance `var`. Skipped (returns
/// false) when the normalised innovation exceeds `gate`.
pub fn slow_track(b: &mut Belief, k: usize, rw: f64, half_tread: f64, var: f64, gate: f64) -> bool {
    let sign = if k == 0 { 1.0 } else { -1.0 };
    let mut hrow = [0.0; N];
    hrow[IV] = 1.0;
    hrow[IW] = sign * half_tread;
    let innov = rw - b.s[IV] - sign * half_tread * b.s[IW];
    innov * innov / innovation_variance(b, &hrow, var) <= gate && scalar_update(b, &hrow, innov, var).is_some()
}

/// Antenna lever arm in the inertial frame `R(theta) r_g` and its derivative with respect to theta.
pub fn lever(theta: f64, arm: [f64; 2]) -> ([f64; 2], [f64; 2]) {
    let l = rotate(theta, arm.into());
    (l.into(), perp(l).into())
}

/// Normalised innovation squared of a GPS fix (100 sigma) beyond which the fix is not an
/// observation of the believed position but of a position the filter never knew: the first
/// readings were not the vehicle's (an importer that steps before it propagates, so the first fix
/// reads 0, 0), or the vehicle was moved. The position is then re-acquired from the fix.
pub const GPS_REACQUIRE_NIS: f64 = 1e4;

/// A GPS fix taken `age` s ago at the antenna, against the model
/// `p - age * p' + R(theta - age omega) r_g` (the pose extrapolated back to the fix's instant, to
/// first order). Returns the fix's normalised innovation squared (2 degrees of freedom), computed
/// jointly before the two sequential scalar updates. Beyond [`GPS_REACQUIRE_NIS`] the position
/// is re-acquired instead: placed at the fix (lever arm removed), with the fix's variance and no
/// correlation with the rest of the state, which is kept.
pub fn gps(b: &mut Belief, fix: [f64; 2], age: f64, arm: [f64; 2], var: f64) -> f64 {
    let rows = |b: &Belief| -> ([f64; 2], [[f64; N]; 2]) {
        let th = b.s[ITH] - age * b.s[IW];
        let (l, dl) = lever(th, arm);
        let (sn, c) = b.s[ITH].sin_cos();
        let (v, vl) = (b.s[IV], b.s[IVL]);
        let vel = [v * c - vl * sn, v * sn + vl * c];
        let dvel_dth = [-v * sn - vl * c, v * c - vl * sn];
        let dvel_dv = [c, sn];
        let dvel_dvl = [-sn, c];
        let mut pred = [0.0; 2];
        let mut h = [[0.0; N]; 2];
        for axis in 0..2 {
            pred[axis] = b.s[[IX, IY][axis]] - age * vel[axis] + l[axis];
            h[axis][[IX, IY][axis]] = 1.0;
            h[axis][ITH] = dl[axis] - age * dvel_dth[axis];
            h[axis][IV] = -age * dvel_dv[axis];
            h[axis][IVL] = -age * dvel_dvl[axis];
            h[axis][IW] = -age * dl[axis];
        }
        (pred, h)
    };
    let (pred, h) = rows(b);
    let hm = SMatrix::<f64, 2, N>::from_fn(|i, j| h[i][j]);
    let s = hm * b.p * hm.transpose() + Matrix2::identity() * var;
    let nu = Vector2::new(fix[0] - pred[0], fix[1] - pred[1]);
    let nis = s.try_inverse().map_or(f64::NAN, |si| (nu.transpose() * si * nu)[(0, 0)]);
    if nis > GPS_REACQUIRE_NIS {
        for (axis, i) in [IX, IY].into_iter().enumerate() {
            b.s[i] += nu[axis];
            for j in 0..N {
                b.p[(i, j)] = 0.0;
                b.p[(j, i)] = 0.0;
            }
            b.p[(i, i)] = var;
        }
        return nis;
    }
    for axis in 0..2 {
        let (pred, h) = rows(b);
        scalar_update(b, &h[axis], fix[axis] - pred[axis], var);
    }
    nis
}

/// What [`lateral_aid`] made of one reading.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum AidUse {
    /// Not applied: the yaw rate is below the aid's `omega_min`, or the reading lies between the
    /// two regimes (the instantaneous centre near the footprint's end).
    Skipped,
    /// The instantaneous centre lies on the footprint: the lateral velocity from the friction.
    Footprint,
    /// The whole footprint slides: the friction coefficient from the lateral specific force.
    FullSlide,
}

/// The lateral aid: the footprint friction (eq. 25) read backwards, with the filter's own mu_t
/// (`aid.mu_t` when it is not learnt). While the filter's kinematic centre `-v_lat / omega` lies
/// beyond the footprint's end (by three of its standard deviations, on the side of the lateral
/// force), the whole footprint slides and `|a_Cy| = mu_t g` (only read when mu_t is learnt); else,
/// while the centre the lateral force gives, `u = a_Cy l sgn(omega) / (2 mu_t g)`, lies well
/// inside the footprint, `v_lat = -a_Cy l |omega| / (2 mu_t g)`. `acc_y_var` is the variance of the strapdown's
/// `a_Cy`.
/// Returns what it made of the reading, and the normalised innovation squared of the update
/// (NaN where skipped).
pub fn lateral_aid(b: &mut Belief, a_cy: f64, aid: &super::LateralAid, acc_y_var: f64) -> (AidUse, f64) {
    let w = b.s[IW];
    let mu_t = b.s[IMU];
    let u = a_cy * aid.l / (2.0 * mu_t * aid.g) * w.signum();
    if w.abs() < aid.omega_min {
        return (AidUse::Skipped, f64::NAN);
    }
    let mut hrow = [0.0; N];
    // the kinematic centre beyond the footprint's end by three of its standard deviations, on the
    // side the lateral force says: the whole footprint slides, whatever mu_t the filter believes
    let u_kinematic = -b.s[IVL] / w;
    let u_std = b.p[(IVL, IVL)].max(0.0).sqrt() / w.abs();
    if aid.learns() && u_kinematic * u > 0.0 && u_kinematic.abs() - 3.0 * u_std > aid.l / 2.0 {
        hrow[IMU] = aid.g;
        let var = acc_y_var + (aid.rel_std * mu_t * aid.g).powi(2);
        return match scalar_update(b, &hrow, a_cy.abs() - mu_t * aid.g, var) {
            Some(nis) => (AidUse::FullSlide, nis),
            None => (AidUse::Skipped, f64::NAN),
        };
    }
    if u.abs() > aid.fraction * aid.l / 2.0 {
        return (AidUse::Skipped, f64::NAN);
    }
    let gain = aid.l * w.abs() / (2.0 * mu_t * aid.g);
    let model = -a_cy * gain;
    // the row of v_lat - model(omega, mu_t): the model is proportional to |omega| and to 1/mu_t,
    // and both are states, so both are in the row (without omega's term, the filter took the
    // yaw rate's error for the aid's and the pose's NEES read optimistic)
    hrow[IVL] = 1.0;
    hrow[IW] = -model / w;
    hrow[IMU] = model / mu_t;
    let var = aid.std * aid.std + (aid.rel_std * model).powi(2) + gain * gain * acc_y_var;
    match scalar_update(b, &hrow, model - b.s[IVL], var) {
        Some(nis) => (AidUse::Footprint, nis),
        None => (AidUse::Skipped, f64::NAN),
    }
}

/// Holds the filter's mu_t inside the aid's physical range, and its variance at most the prior's
/// (where nothing informs it, the random walk's variance stops growing there).
pub fn bound_friction(b: &mut Belief, aid: &super::LateralAid) {
    let [lo, hi] = aid.range();
    b.s[IMU] = b.s[IMU].clamp(lo, hi);
    let cap = aid.mu_t_std * aid.mu_t_std;
    let var = b.p[(IMU, IMU)];
    if var > cap {
        // scaling the row and column keeps the covariance positive semi-definite
        let k = (cap / var).sqrt();
        for j in 0..N {
            b.p[(IMU, j)] *= k;
            b.p[(j, IMU)] *= k;
        }
        b.p[(IMU, IMU)] = cap;
    }
}

#[cfg(test)]
mod tests {
    use super::super::model::{StateMat, StateVec};
    use super::*;

    fn belief(s: [f64; N], var: f64) -> Belief {
        Belief { s: StateVec::from(s), p: StateMat::identity() * var }
    }

    #[test]
    fn the_sparse_row_products_give_nalgebras_numbers() {
        // rows as the updates build them: one, two, three and six nonzeros
        let b = crate::filter::model::tests::random_belief(11);
        let rows = [
            [0.0, 0.0, 0.0, 0.0, 0.0, 1.7, 0.0, 0.0, 0.0],
            [0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, -0.3],
            [0.0, 0.0, 0.0, 1.01, 0.0, 0.56, 0.4, 0.0, 0.0],
            [1.0, 0.0, 0.2, -0.01, 0.02, -0.1, 0.0, 0.0, 0.0],
        ];
        for hrow in rows {
            let h = SVector::<f64, N>::from_row_slice(&hrow);
            let hv = SMatrix::<f64, 1, N>::from_row_slice(&hrow);
            assert_eq!(cov_times(&b.p, &hrow), b.p * h);
            assert_eq!(innovation_variance(&b, &hrow, 0.25), (hv * b.p * hv.transpose())[(0, 0)] + 0.25);
        }
    }

    #[test]
    fn scalar_update_is_the_textbook_one() {
        // prior x ~ N(1, 4), measurement z = 3 with var 1: posterior mean 1 + 4/5 * 2, var 4/5
        let mut b = belief([1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.8], 4.0);
        let mut h = [0.0; N];
        h[IX] = 1.0;
        let nis = scalar_update(&mut b, &h, 2.0, 1.0).unwrap();
        assert!((b.s[IX] - 2.6).abs() < 1e-12 && (b.p[(IX, IX)] - 0.8).abs() < 1e-12);
        assert!((nis - 0.8).abs() < 1e-12);
        assert!(scalar_update(&mut b, &h, f64::NAN, 1.0).is_none());
    }

    #[test]
    fn yaw_rate_magnitude_is_skipped_near_zero_and_never_flips_the_sign() {
        // (omega prior, its std, z, applied)
        let cases =
            [(0.01, 0.001, 0.04, false), (0.3, 0.2, 0.09, false), (0.3, 0.01, 0.09, true), (-0.5, 0.01, 0.36, true)];
        for (w, sd, z, applied) in cases {
            let mut s = [0.0; N];
            s[IW] = w;
            let mut b = belief(s, sd * sd);
            assert_eq!(yaw_rate_magnitude(&mut b, z, 0.0, 1e-6, 0.05), applied, "{w} {sd}");
            assert_eq!(b.s[IW].signum(), w.signum());
            if applied {
                assert!((b.s[IW].abs() - z.sqrt()).abs() < 0.01, "{}", b.s[IW]);
            }
        }
    }

    #[test]
    fn step_mean_yaw_rate_model_is_the_mean_of_a_linear_ramp() {
        // omega from 0.2 to 0.6 over the step: mean of omega^2 = (0.2^2 + 0.2 * 0.6 + 0.6^2) / 3
        let mut s = [0.0; N];
        s[IW] = 0.6;
        let mut b = belief(s, 1e-10);
        let z = (0.04 + 0.12 + 0.36) / 3.0;
        yaw_rate_magnitude(&mut b, z, 0.4, 1e-6, 0.05);
        assert!((b.s[IW] - 0.6).abs() < 1e-9, "an exact reading leaves an exact state: {}", b.s[IW]);
    }

    #[test]
    fn encoder_reads_the_plants_slip_definition() {
        // (v, omega, slip, side): the plant's slip ratio solved for the sprocket speed
        let cases = [(2.0, 0.0, 0.05, 0), (2.0, 0.5, -0.1, 1), (0.0, 0.0, 0.0, 0), (3.0, -0.4, 0.2, 0)];
        for (v, w, slip, k) in cases {
            let track = v + if k == 0 { 0.55 } else { -0.55 } * w;
            // rw with (rw - V) / max(|rw|, |V|, 0.01) = slip
            let rw = if slip >= 0.0 { track / (1.0 - slip) } else { track * (1.0 + slip) };
            let mut s = [0.0; N];
            s[IV] = v;
            s[IW] = w;
            s[IS[k]] = slip;
            let mut b = belief(s, 1e-8);
            let u = encoder(&mut b, k, rw, 0.55, 1e-6, 0.01, 16.0);
            assert!(u.nis < 1e-12 && !u.slip_jump, "{v} {w} {slip}: {u:?}");
        }
    }

    #[test]
    fn a_slip_jump_moves_the_slip_not_the_twist() {
        let mut s = [0.0; N];
        s[IV] = 1.0;
        let mut b = belief(s, 0.0);
        b.p[(IV, IV)] = 1e-6;
        b.p[(IS[0], IS[0])] = 4e-4;
        // the sprocket suddenly runs 25 % faster than the track
        let u = encoder(&mut b, 0, 1.0 / 0.8, 0.55, 1e-6, 0.01, 16.0);
        assert!(u.slip_jump && u.nis > 16.0);
        assert!((b.s[IV] - 1.0).abs() < 1e-3 && (b.s[IS[0]] - 0.2).abs() < 0.01, "{:?}", b.s);
    }

    #[test]
    fn a_slow_track_reads_its_speed_unless_it_slides() {
        // (v, omega, side, r w, applied): exact readings change nothing; a track sliding past a
        // still sprocket (4 cm/s against 1 mm/s noise) is not used
        let cases = [(0.02, 0.01, 0, 0.02 + 0.55 * 0.01, true), (0.0, 0.0, 1, 0.0, true), (0.04, 0.0, 0, 0.0, false)];
        for (v, w, k, rw, applied) in cases {
            let mut s = [0.0; N];
            s[IV] = v;
            s[IW] = w;
            let mut b = belief(s, 1e-8);
            assert_eq!(slow_track(&mut b, k, rw, 0.55, 1e-6, 16.0), applied, "{v} {w} {k} {rw}");
            assert!((b.s[IV] - v).abs() < 1e-12 && (b.s[IW] - w).abs() < 1e-12, "{:?}", b.s);
        }
        // a still sprocket pins a drifting yaw-rate estimate to zero
        let mut s = [0.0; N];
        s[IW] = 0.01;
        let mut b = belief(s, 1e-4);
        for k in [0, 1] {
            slow_track(&mut b, k, 0.0, 0.55, 1e-8, 16.0);
        }
        assert!(b.s[IW].abs() < 1e-3, "{}", b.s[IW]);
    }

    #[test]
    fn a_fix_a_hundred_sigma_off_re_acquires_the_position_and_keeps_the_rest() {
        let mut s = [0.0; N];
        s[IV] = 1.0;
        s[ITH] = 0.3;
        let mut b = belief(s, 1e-4);
        b.p[(IX, ITH)] = 1e-5;
        b.p[(ITH, IX)] = 1e-5;
        let nis = gps(&mut b, [-1.0, -2.0], 0.0, [0.0, 0.0], 4e-4);
        assert!(nis > GPS_REACQUIRE_NIS);
        assert_eq!((b.s[IX], b.s[IY]), (-1.0, -2.0));
        assert_eq!((b.p[(IX, IX)], b.p[(IX, ITH)], b.p[(ITH, IX)]), (4e-4, 0.0, 0.0));
        assert_eq!((b.s[ITH], b.s[IV], b.p[(ITH, ITH)]), (0.3, 1.0, 1e-4), "the rest is kept");
        // a fix 3 sigma off is an observation
        let mut b = belief(s, 1e-4);
        let nis = gps(&mut b, [0.03, 0.0], 0.0, [0.0, 0.0], 4e-4);
        assert!(nis < 10.0 && b.s[IX] > 0.0 && b.s[IX] < 0.03 && b.p[(IX, IX)] < 1e-4);
    }

    #[test]
    fn gps_with_lever_arm_and_age() {
        // vehicle at the origin heading +y at 2 m/s, antenna 1 m ahead; a fix 0.05 s old was taken
        // 0.1 m behind
        let mut s = [0.0; N];
        s[ITH] = std::f64::consts::FRAC_PI_2;
        s[IV] = 2.0;
        let mut b = belief(s, 1e-8);
        let nis = gps(&mut b, [0.0, 0.9], 0.05, [1.0, 0.0], 1e-6);
        assert!(nis < 1e-9, "{nis}");
        assert!(b.s[IX].abs() < 1e-9 && b.s[IY].abs() < 1e-9);
    }

    fn aid() -> super::super::LateralAid {
        super::super::LateralAid::default()
    }

    /// A belief in the paper's steady turn (v = 8, omega = -0.8) with v_lat known to `vl_var` and
    /// mu_t believed `mu` +- 0.2.
    fn turning(v_lat: f64, mu: f64, vl_var: f64) -> Belief {
        let mut b = belief([0.0, 0.0, 0.0, 8.0, v_lat, -0.8, 0.0, 0.0, mu], 1e-12);
        b.p[(IVL, IVL)] = vl_var;
        b.p[(IMU, IMU)] = 0.04;
        b
    }

    #[test]
    fn the_footprint_aid_learns_mu_t_from_a_known_lateral_velocity() {
        // a_Cy = omega v = -4 m/s^2 (5 m/s) on ground of mu_t 0.7: v_lat = -a_Cy l |omega| / (2 mu_t g)
        let (a_cy, mu_true) = (-4.0, 0.7);
        let v_lat = -a_cy * 5.0 * 0.8 / (2.0 * mu_true * 9.81);
        let mut b = turning(v_lat, 0.8, 1e-10);
        for _ in 0..200 {
            assert_eq!(lateral_aid(&mut b, a_cy, &aid(), 1e-6).0, AidUse::Footprint);
        }
        assert!((b.s[IMU] - mu_true).abs() < 1e-4, "{}", b.s[IMU]);
        assert!(b.p[(IMU, IMU)] < 1e-5);
    }

    #[test]
    fn the_footprint_aid_row_is_the_derivative_of_its_model() {
        // With a diagonal prior of equal variances, a scalar update moves each state by its row
        // entry times one common factor: the moves over v_lat's (whose entry is 1) are the row, to
        // hold against central differences of v_lat - model(omega, mu_t) in every state, turning
        // either way (a missing or mis-signed term fails)
        let (l, g) = (aid().l, aid().g);
        for (w, a_cy) in [(-0.8, 4.0), (0.6, -4.0)] {
            let f = |s: &StateVec| s[IVL] + a_cy * l * s[IW].abs() / (2.0 * s[IMU] * g);
            let before = belief([0.3, -0.2, 0.1, 8.0, 1.2, w, 0.01, -0.02, 0.75], 1e-4);
            let mut b = before.clone();
            assert_eq!(lateral_aid(&mut b, a_cy, &aid(), 1e-6).0, AidUse::Footprint);
            let moves = b.s - before.s;
            for i in 0..N {
                let (mut up, mut down) = (before.s, before.s);
                up[i] += 1e-6;
                down[i] -= 1e-6;
                let derivative = (f(&up) - f(&down)) / 2e-6;
                let row = moves[i] / moves[IVL];
                assert!(
                    (row - derivative).abs() < 1e-6 * derivative.abs().max(1.0),
                    "state {i}: {row} against {derivative}"
                );
            }
        }
    }

    #[test]
    fn at_full_sliding_the_aid_reads_mu_t_from_the_lateral_specific_force() {
        // the whole footprint slides (u = -v_lat / omega = 7.5 m > l/2): |a_Cy| = mu_t g
        let (mu_true, mu) = (0.55, 0.62);
        let mut b = turning(6.0, mu, 1e-4);
        let a_cy = -mu_true * 9.81;
        for _ in 0..100 {
            assert_eq!(lateral_aid(&mut b, a_cy, &aid(), 1e-4).0, AidUse::FullSlide);
        }
        assert!((b.s[IMU] - mu_true).abs() < 1e-3, "{}", b.s[IMU]);
        assert!((b.s[IVL] - 6.0).abs() < 1e-9, "the lateral velocity is not what it reads");
        // a ground known exactly (aid.mu_t_std = 0, its variance 0) is not read there
        let known = super::super::LateralAid { mu_t_std: 0.0, ..aid() };
        let mut b = turning(6.0, mu, 1e-4);
        b.p[(IMU, IMU)] = 0.0;
        assert_ne!(lateral_aid(&mut b, a_cy, &known, 1e-4).0, AidUse::FullSlide);
        assert_eq!(b.s[IMU], mu);
        // between the regimes (the centre from a_Cy beyond the fraction, the kinematic one inside
        // the footprint) nothing is read
        let mut b = turning(1.9, 0.58, 1e-4);
        let before = b.clone();
        let (used, nis) = lateral_aid(&mut b, a_cy, &aid(), 1e-4);
        assert!(used == AidUse::Skipped && nis.is_nan() && b == before);
    }

    #[test]
    fn the_friction_state_is_held_in_its_range_and_its_variance_at_the_prior() {
        let a = aid();
        let mut b = belief([0.0, 0.0, 0.0, 8.0, 1.0, -0.8, 0.0, 0.0, 1.9], 1e-2);
        b.p[(IMU, IMU)] = 0.5;
        b.p[(IMU, IVL)] = 0.05;
        b.p[(IVL, IMU)] = 0.05;
        bound_friction(&mut b, &a);
        assert_eq!(b.s[IMU], a.mu_t_range[1]);
        assert!((b.p[(IMU, IMU)] - a.mu_t_std.powi(2)).abs() < 1e-15);
        // the correlation is kept: the row and column are scaled alike
        let rho = |b: &Belief| b.p[(IMU, IVL)] / (b.p[(IMU, IMU)] * b.p[(IVL, IVL)]).sqrt();
        assert!((rho(&b) - 0.05 / (0.5f64 * 1e-2).sqrt()).abs() < 1e-12);
        assert!(b.p.symmetric_eigenvalues().iter().all(|&e| e > 0.0));
        b.s[IMU] = 0.0;
        bound_friction(&mut b, &a);
        assert_eq!(b.s[IMU], a.mu_t_range[0]);
    }
}
