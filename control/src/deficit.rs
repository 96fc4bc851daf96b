//! The yaw acceleration the vehicle withholds from the law: a disturbance observer on the velocity
//! loop.
//!
//! The computed-torque law (42) asks the reduced model for an acceleration and inverts the traction
//! law (23) for the slip that develops its forces. Where the ground's traction (`c`, `phi`, `K`) or
//! the mass differ from the controller's model, that slip develops other forces, and the vehicle
//! turns otherwise than asked. The paper's law meets such a deficit only through `k_p e_v`: its
//! integral gain `k_i` acts in newtons per metre, far too weak to matter. A steady deficit leaves a
//! steady yaw-rate error, which the kinematic law balances with a lateral offset on a turn: with
//! perfect feedback the paper's turn on ground of `mu_t` 1.0 whose `c` and `phi` are 20 % above the
//! model and `K` 20 % below (and 5 % more mass) is 3.7 cm off its path from 8 s, 0.25 cm with the
//! observer.
//!
//! An integral of `e_v` at the acceleration level would remove the offset too, but it sits inside
//! the velocity loop that the kinematic law is designed to see as fast and flat. Tried, it cost the
//! loop on matched ground what it gained on the mismatched (and lost the paper's turn at 50 ms).
//!
//! The observer compares the yaw rate the model promised over each sample (the acceleration the
//! limited track forces give on the reduced model) with the yaw rate the fed-back twist shows over
//! it, and low-passes the difference. The law asks for that much more, less a dead band. What is
//! made up raises the promise and, on the model, what the vehicle does alike, so their difference
//! does not depend on it: there is no loop through the observer's own estimate. On a plant that
//! matches the model the deficit is only what the fed-back state's own errors make of it; the dead
//! band keeps most of that part out (see [`DeficitSettings::band`]).

use crate::controller::low_pass_gain;
use serde::{Deserialize, Serialize};

/// How the observer is set.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct DeficitSettings {
    /// Time constant of the low-pass, s.
    pub tau: f64,
    /// The dead band, rad/s2: a deficit this small is what the fed-back state's own errors make.
    /// On the paper's turn with the estimator and noisy sensors, on ground the model matches,
    /// nothing is credited after the first 1.1 s (50 seeds). At 1 m/s the estimate's speed errors,
    /// through the stiff slip law, make more of it: up to 0.05 rad/s2 is credited on the tramming
    /// circle and the waypoint path, at no cost to their distance to the path. What a traction
    /// mismatch withholds is larger: with perfect feedback on `mu_t` 1.0, 0.46 rad/s2 where `c`
    /// and `phi` are 20 % above the model and `K` 20 % below, 0.09 where they are the other way.
    pub band: f64,
}

impl Default for DeficitSettings {
    fn default() -> Self {
        DeficitSettings { tau: 1.0, band: 0.03 }
    }
}

/// Largest deficit the observer holds, rad/s2: twice what the worst traction of
/// [`DeficitSettings::band`] withholds. Beyond it the plant is not the model, and the deficit
/// would not be a correction.
pub const DEFICIT_MAX: f64 = 1.0;

/// The samples kept to line the measured rates up with the outputs that acted over them (a
/// fed-back state may be one sample old).
const ACTED_KEPT: usize = 3;

/// The observer's memory.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct DeficitObserver {
    /// The low-passed deficit: the yaw acceleration the model promised less the one the vehicle
    /// showed, rad/s2.
    pub deficit: f64,
    /// The previous measurement: its time, s, and its yaw rate, rad/s.
    measured: Option<(f64, f64)>,
    /// The outputs that acted last, newest first: the time each started to act, s, and the yaw
    /// acceleration it promised, rad/s2 (`None` where an actuator limit held it back, so that what
    /// it gave is not known).
    acted: [Option<(f64, Option<f64>)>; ACTED_KEPT],
}

impl DeficitObserver {
    /// Takes the yaw rate `omega` (rad/s) measured at time `t` (s). The deficit of the sample since
    /// the previous measurement moves the estimate with time constant `tau` (s), if the output that
    /// acted over that sample is known and was not limited. The estimate is then held within
    /// `[-cap, cap]` (rad/s2).
    pub fn measure(&mut self, t: f64, omega: f64, tau: f64, cap: f64) {
        if let Some((t_prev, prev)) = self.measured {
            let dt = t - t_prev;
            let promised = self.acted.iter().flatten().find(|(start, _)| same_time(*start, t_prev));
            if let (true, Some((_, Some(rate)))) = (dt > 0.0, promised) {
                let a = low_pass_gain(dt, tau);
                let sample = rate - (omega - prev) / dt;
                self.deficit = (self.deficit + a * (sample - self.deficit)).clamp(-cap, cap);
            }
        }
        self.measured = Some((t, omega));
    }

    /// Records that an output promising the yaw acceleration `rate` (rad/s2; `None`: held back by
    /// a limit) acts from time `t` (s).
    pub fn acts(&mut self, t: f64, rate: Option<f64>) {
        self.acted.rotate_right(1);
        self.acted[0] = Some((t, rate));
    }

    /// The deficit the law makes up: the estimate less the dead band `band` (rad/s2), and 0
    /// inside it.
    pub fn credited(&self, band: f64) -> f64 {
        dead_band(self.deficit, band)
    }
}

/// `x` moved towards 0 by `band`, and 0 within `band` of it.
pub fn dead_band(x: f64, band: f64) -> f64 {
    if x > band {
        x - band
    } else if x < -band {
        x + band
    } else {
        0.0
    }
}

/// Two sample times are the same instant (they come from the same sums of steps, up to rounding).
fn same_time(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-9 * (1.0 + a.abs().max(b.abs()))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A vehicle that realises `share` of every yaw acceleration asked, with the law asking
    /// `target + credited`. The observer sees `(1 - share) asked`; at its fixed point the vehicle
    /// realises `target` itself without a dead band, and `band` short of it where the shortfall is
    /// larger than the band (inside the band nothing is credited: at most `band` short).
    #[test]
    fn a_steady_shortfall_is_made_up_up_to_the_dead_band() {
        let (h, tau, target) = (1e-3, 0.5, -0.4);
        for band in [0.0, 0.03] {
            for share in [0.8, 0.9, 0.95, 1.0, 1.1, 1.25] {
                let mut obs = DeficitObserver::default();
                let (mut t, mut omega) = (0.0, 0.5);
                for _ in 0..20_000 {
                    obs.measure(t, omega, tau, 10.0);
                    let asked = target + obs.credited(band);
                    obs.acts(t, Some(asked));
                    omega += h * share * asked;
                    t += h;
                }
                let short = (share * (target + obs.credited(band)) - target).abs();
                let beyond_band = ((1.0 - share) * target).abs() > band;
                let want = if beyond_band { band } else { ((1.0 - share) * target).abs() };
                assert!((short - want).abs() < 1e-9, "band {band}, share {share}: short by {short}, want {want}");
                if share == 1.0 {
                    assert!(obs.deficit.abs() < 1e-9, "{}", obs.deficit);
                }
            }
        }
    }

    #[test]
    fn a_limited_or_unknown_sample_teaches_nothing_and_the_cap_holds() {
        let mut obs = DeficitObserver::default();
        obs.measure(0.0, 0.0, 0.5, 1.0);
        obs.acts(0.0, None);
        obs.measure(0.001, -1.0, 0.5, 1.0);
        assert_eq!(obs.deficit, 0.0);
        // No output recorded for the sample that starts at 0.001.
        obs.measure(0.002, -2.0, 0.5, 1.0);
        assert_eq!(obs.deficit, 0.0);
        // A promise far beyond what happened: held at the cap.
        obs.acts(0.002, Some(1e6));
        obs.measure(0.003, -2.0, 1e-6, 0.5);
        assert_eq!(obs.deficit, 0.5);
    }

    #[test]
    fn a_state_a_sample_old_is_lined_up_with_the_output_that_acted_then() {
        // Outputs act from 0, 1 and 2 ms promising 0, 5 and 0 rad/s2. The measurement at 1 ms
        // closes the sample from 0 to 1 ms (no measurement before it), the one at 2 ms the sample
        // from 1 to 2 ms, whose output promised 5 rad/s2; the yaw rate did rise by 5 mrad/s.
        let mut obs = DeficitObserver::default();
        obs.acts(0.0, Some(0.0));
        obs.acts(0.001, Some(5.0));
        obs.measure(0.001, 0.0, 0.5, 10.0);
        obs.acts(0.002, Some(0.0));
        obs.measure(0.002, 0.005, 0.5, 10.0);
        assert!(obs.deficit.abs() < 1e-12, "{}", obs.deficit);
    }

    #[test]
    fn the_dead_band_table() {
        for (x, band, want) in [(0.5, 0.1, 0.4), (-0.5, 0.1, -0.4), (0.05, 0.1, 0.0), (-0.1, 0.1, 0.0), (0.2, 0.0, 0.2)]
        {
            assert!((dead_band(x, band) - want).abs() < 1e-15, "{x} {band}");
        }
    }
}
