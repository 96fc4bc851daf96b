//! The pace at which the reference is followed: where the ground cannot carry the turn the
//! reference asks for, its timing yields and its path does not.
//!
//! The controller follows the reference at a *reference time* `tau` that advances at the *pace*
//! `sigma = d tau / dt` (1: the reference's own timing). The path is the same at any pace; its
//! twist scales with the pace ([`paced_sample`]), so the lateral acceleration of a turn scales
//! with its square. The pace falls where the turn ahead would ask for more than a margin of the
//! ground's lateral friction ([`ground_pace`]), and rises back, beyond 1 while there is a lag to
//! make up, where it can; it changes no faster than an along-path acceleration allows.

use crate::reference::RefSample;
use serde::{Deserialize, Serialize};

/// How the reference's timing yields to the ground.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Pacing {
    /// Fraction of the ground's lateral friction `mu_t g` a turn may ask for as lateral
    /// acceleration (below 1: the yaw moment a turn needs grows steeply as the instantaneous
    /// centre nears the footprint's end, and the tracks' traction runs out first).
    pub friction_margin: f64,
    /// Along-path acceleration with which the pace changes, m/s^2.
    pub accel: f64,
    /// Time in which a lag behind the reference's timing is made up where the ground allows, s.
    pub catch_up_time: f64,
    /// Largest pace beyond 1 while making up a lag (as a speed: `catch_up_speed / v_ref`).
    pub catch_up_pace: f64,
}

impl Default for Pacing {
    fn default() -> Self {
        Pacing { friction_margin: 0.9, accel: 1.0, catch_up_time: 2.0, catch_up_pace: 0.1 }
    }
}

/// Where the reference is followed: at controller time `time`, the reference time `ref_time`,
/// the pace and its rate over the coming sample.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Pace {
    /// Controller time, s.
    pub time: f64,
    /// Reference time, s.
    pub ref_time: f64,
    /// `d ref_time / dt`.
    pub pace: f64,
    /// `d pace / dt`, 1/s.
    pub pace_rate: f64,
    /// The largest pace the ground carries over the look-ahead (1 when it carries the reference's
    /// own timing, and above when the reference is slower than the ground allows, up to
    /// [`NO_LIMIT`]).
    pub ground_pace: f64,
}

/// What [`ground_pace`] returns where the reference asks for no lateral acceleration.
pub const NO_LIMIT: f64 = 1e6;

/// Number of reference samples over the braking horizon at which the turn ahead is checked.
pub const LOOK_AHEAD_SAMPLES: usize = 8;

/// The largest pace at which a reference point moving at `v` m/s and turning at `omega` rad/s asks
/// for at most `margin mu_t g` of lateral acceleration: the lateral acceleration `v omega` scales
/// with the pace squared, so `pace = sqrt(margin mu_t g / |v omega|)` ([`NO_LIMIT`] for a straight).
pub fn ground_pace(v: f64, omega: f64, mu_t: f64, g: f64, margin: f64) -> f64 {
    let lateral = (v * omega).abs();
    let carried = margin * mu_t * g;
    if lateral * NO_LIMIT * NO_LIMIT <= carried {
        NO_LIMIT
    } else {
        (carried / lateral).sqrt()
    }
}

/// The reference sample `r` (taken at the reference time) as followed at `pace` changing at
/// `pace_rate`: the same pose, the twist times the pace, and the twist's rate by the chain rule,
/// `d/dt (pace v(tau)) = pace^2 v'(tau) + pace' v(tau)`.
pub fn paced_sample(r: &RefSample, pace: f64, pace_rate: f64) -> RefSample {
    RefSample {
        v: pace * r.v,
        omega: pace * r.omega,
        v_dot: pace * pace * r.v_dot + pace_rate * r.v,
        omega_dot: pace * pace * r.omega_dot + pace_rate * r.omega,
        ..*r
    }
}

/// The pace the controller aims at: the ground's limit, and within it 1, or up to
/// `1 + catch_up_pace` while the reference time lags the controller's by `lag` s.
pub fn target_pace(ground: f64, lag: f64, p: &Pacing) -> f64 {
    let catch_up = (lag.max(0.0) / p.catch_up_time.max(1e-9)).min(p.catch_up_pace);
    ground.min(1.0 + catch_up)
}

/// The pace after `h` s: from `pace` towards `target`, changing the along-path speed `pace v_peak`
/// by at most `accel h` (`v_peak` the reference's largest speed, m/s).
pub fn next_pace(pace: f64, target: f64, h: f64, v_peak: f64, accel: f64) -> f64 {
    let step = accel * h / v_peak.max(1e-9);
    pace + (target - pace).clamp(-step, step)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_ground_pace_caps_the_lateral_acceleration_at_the_margin() {
        // (v, omega, mu_t, margin): the paper's turn on four grounds, a straight, a tramming turn
        let cases = [
            (8.0, -0.8, 0.8, 0.9),
            (8.0, -0.8, 0.6, 0.9),
            (8.0, 0.8, 0.55, 0.85),
            (8.0, -0.8, 0.72, 1.0),
            (8.0, 0.0, 0.8, 0.9),
            (1.0, -0.1, 0.6, 0.9),
        ];
        for (v, w, mu, margin) in cases {
            let pace = ground_pace(v, w, mu, 9.81, margin);
            if w == 0.0 {
                assert_eq!(pace, NO_LIMIT);
                continue;
            }
            // at that pace the turn asks for exactly the margin of mu_t g
            let lateral = (pace * v) * (pace * w).abs();
            assert!((lateral - margin * mu * 9.81).abs() < 1e-12, "{v} {w} {mu}: {lateral}");
        }
        // the paper's turn needs 6.4 m/s^2: carried at 0.8 with the margin, not at 0.6
        assert!(ground_pace(8.0, -0.8, 0.8, 9.81, 0.9) > 1.0);
        assert!(ground_pace(8.0, -0.8, 0.6, 9.81, 0.9) < 0.92);
    }

    #[test]
    fn a_paced_sample_is_the_chain_rule_of_the_warped_reference() {
        // a reference v(tau) = 2 + tau, omega(tau) = 0.3 tau followed at tau(t) = t + 0.1 t^2: the
        // paced twist against the derivative of the warped motion, by central differences
        let sample =
            |tau: f64| RefSample { v: 2.0 + tau, omega: 0.3 * tau, v_dot: 1.0, omega_dot: 0.3, ..Default::default() };
        let (tau, dtau, ddtau) = (|t: f64| t + 0.1 * t * t, |t: f64| 1.0 + 0.2 * t, 0.2);
        let t = 1.5;
        let p = paced_sample(&sample(tau(t)), dtau(t), ddtau);
        let warped_v = |t: f64| dtau(t) * sample(tau(t)).v;
        let warped_w = |t: f64| dtau(t) * sample(tau(t)).omega;
        let d = 1e-5;
        assert!((p.v - warped_v(t)).abs() < 1e-12 && (p.omega - warped_w(t)).abs() < 1e-12);
        assert!((p.v_dot - (warped_v(t + d) - warped_v(t - d)) / (2.0 * d)).abs() < 1e-7);
        assert!((p.omega_dot - (warped_w(t + d) - warped_w(t - d)) / (2.0 * d)).abs() < 1e-7);
        // at pace 1 and no change, the sample itself, bit for bit
        let r = sample(0.7);
        assert_eq!(paced_sample(&r, 1.0, 0.0), r);
    }

    #[test]
    fn the_pace_aims_at_the_ground_and_makes_up_a_lag_where_it_can() {
        let p = Pacing::default();
        // (ground, lag, target)
        let cases = [
            (NO_LIMIT, 0.0, 1.0),
            (0.9, 0.0, 0.9),
            (0.9, 5.0, 0.9),
            (NO_LIMIT, 0.1, 1.05),
            (NO_LIMIT, 9.0, 1.1),
            (1.02, 9.0, 1.02),
        ];
        for (ground, lag, want) in cases {
            assert!((target_pace(ground, lag, &p) - want).abs() < 1e-12, "{ground} {lag}");
        }
        // rate limited: at 8 m/s and 1 m/s^2 the pace moves by at most 1/8 per second
        assert!((next_pace(1.0, 0.5, 0.01, 8.0, 1.0) - (1.0 - 0.01 / 8.0)).abs() < 1e-15);
        assert_eq!(next_pace(1.0, 1.0 - 1e-5, 0.01, 8.0, 1.0), 1.0 - 1e-5);
    }
}
