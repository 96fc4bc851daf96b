//! The ground's lateral friction learnt from the fed-back twist, for a controller that has no
//! estimator to tell it (perfect state feedback).
//!
//! The footprint friction (eq. 25) is proportional to `mu_t`: the body-lateral specific force of
//! C is `a_Cy = mu_t f(v_lat, omega)`, `f` the friction per unit `mu_t` and unit mass
//! ([`friction_per_unit_mu`]), in the footprint regime and at full sliding alike. The twist gives
//! `a_Cy = v_lat' + omega v` (the kinematics of eq. 20), so `mu_t` is the least-squares slope of
//! `a_Cy` on `f`, with exponential forgetting ([`FrictionObserver`]). Straight runs carry no
//! information (`f` is about 0 there) and leave the estimate where it was.

use serde::{Deserialize, Serialize};
use vehicle::{friction::lateral_friction, PlantParams, Twist};

/// Lateral specific force of C per unit `mu_t`, m/s^2: the plant's footprint friction at `mu_t = 1`
/// for a unit mass (weight `g`).
pub fn friction_per_unit_mu(v_lat: f64, omega: f64, p: &PlantParams) -> f64 {
    lateral_friction(v_lat, omega, p.vehicle.l, 1.0, p.terrain.g, p.reg.v_fric).0
}

/// Body-lateral specific force of C from the twist and its rate, `v_lat' + omega v`, m/s^2.
pub fn lateral_specific_force(twist: &Twist, v_lat_dot: f64) -> f64 {
    v_lat_dot + twist.omega * twist.v
}

/// Least squares of `a_Cy = mu_t f` with exponential forgetting: the sums of `f^2` and `f a_Cy`,
/// each sample weighted by its interval.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct FrictionObserver {
    /// `sum f^2 dt`, m^2/s^3.
    pub sum_ff: f64,
    /// `sum f a_Cy dt`, m^2/s^3.
    pub sum_fa: f64,
}

/// Forgetting time of the observer, s: the ground it reports is that of the last few seconds.
pub const FORGETTING_TIME: f64 = 1.0;
/// `sum f^2 dt` from which the slope is taken, m^2/s^3: a tenth of a second of a turn whose
/// footprint friction is 1 m/s^2 per unit mu_t (the paper's turn gives about 8).
pub const INFORMATIVE: f64 = 0.1;
/// The range of the ground's mu_t the observer reports.
pub const MU_T_RANGE: [f64; 2] = [0.1, 2.0];
/// Smallest `|omega|` at which a sample is taken, rad/s (near a straight, `f` is the Coulomb ramp
/// of the lateral velocity alone and carries the noise of the fed-back `v_lat`).
pub const OMEGA_MIN: f64 = 0.05;

impl FrictionObserver {
    /// Takes the sample `(f, a_Cy)` over `h` s.
    pub fn update(&mut self, f: f64, a_cy: f64, h: f64) {
        if !(f.is_finite() && a_cy.is_finite() && h > 0.0) {
            return;
        }
        let keep = (-h / FORGETTING_TIME).exp();
        self.sum_ff = keep * self.sum_ff + h * f * f;
        self.sum_fa = keep * self.sum_fa + h * f * a_cy;
    }

    /// The slope `mu_t`, once the samples inform it (clamped to `[lo, hi]`); `None` before.
    pub fn mu_t(&self, lo: f64, hi: f64) -> Option<f64> {
        (self.sum_ff >= INFORMATIVE).then(|| (self.sum_fa / self.sum_ff).clamp(lo, hi))
    }

    /// [`FrictionObserver::mu_t`] in the physical range [`MU_T_RANGE`].
    pub fn ground(&self) -> Option<f64> {
        self.mu_t(MU_T_RANGE[0], MU_T_RANGE[1])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_friction_per_unit_mu_is_the_footprint_law_in_both_regimes() {
        let p = PlantParams::default();
        let (l, g) = (p.vehicle.l, p.terrain.g);
        // (v_lat, omega): the paper's steady turn, a tighter one, full sliding both ways
        for (v_lat, omega) in [(1.6f64, -0.8f64), (-0.5, 0.4), (6.0, -0.8), (-3.0, 0.5)] {
            let u = -v_lat / omega;
            let want = if u.abs() < l / 2.0 { 2.0 * omega.signum() * g * u / l } else { -g * v_lat.signum() };
            let f = friction_per_unit_mu(v_lat, omega, &p);
            assert!((f - want).abs() < 1e-9 * g, "{v_lat} {omega}: {f} against {want}");
        }
    }

    #[test]
    fn the_observer_finds_the_slope_and_forgets_an_old_ground() {
        let mut o = FrictionObserver::default();
        assert_eq!(o.mu_t(0.2, 1.5), None);
        // a turn on mu_t 0.7 for 3 s, then on 0.9 for 5 s, f varying
        for k in 0..3000 {
            let f = 3.0 + (k as f64 * 0.01).sin();
            o.update(f, 0.7 * f, 1e-3);
        }
        assert!((o.mu_t(0.2, 1.5).unwrap() - 0.7).abs() < 1e-12);
        for k in 0..5000 {
            let f = 3.0 + (k as f64 * 0.01).cos();
            o.update(f, 0.9 * f, 1e-3);
        }
        // after five forgetting times, within e^-5 of the new ground
        let mu = o.mu_t(0.2, 1.5).unwrap();
        assert!((mu - 0.9).abs() < 0.2 * (-5.0f64).exp(), "{mu}");
        // bad samples are ignored, the range holds
        let before = o;
        o.update(f64::NAN, 1.0, 1e-3);
        o.update(1.0, f64::INFINITY, 1e-3);
        o.update(1.0, 1.0, 0.0);
        assert_eq!(o, before);
        assert_eq!(o.mu_t(0.2, 0.5), Some(0.5));
    }
}
