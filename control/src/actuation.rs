//! From demanded tractive forces to sprocket-speed commands: the traction law
//! inverted (eq. 23), then the slip definition (eqs. 2a, 2b), with the very
//! functions the plant uses, so that on a plant that matches the model the
//! demanded force is what the track develops.

use serde::{Deserialize, Serialize};
use vehicle::terramechanics::{slip_for_traction, sprocket_speed_for_slip, traction_force};
use vehicle::PlantParams;

/// Limits of one track's actuation.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ActuatorLimits {
    /// Largest slip the controller asks for (`None`: up to full slip, the
    /// paper's law verbatim). The traction curve is flat near full slip, so
    /// forces beyond `F(slip_max)` are clipped to it.
    pub slip_max: Option<f64>,
    /// Largest sprocket speed magnitude, rad/s (`None`: unlimited).
    pub sprocket_speed_max: Option<f64>,
}

/// One track's command and what limited it.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TrackCommand {
    /// The demanded force after the `slip_max` clip (beyond the terrain's
    /// limit when `traction_limited` says so), N.
    pub force: f64,
    /// Slip ratio that develops it.
    pub slip: f64,
    /// Sprocket angular velocity command, rad/s.
    pub sprocket_speed: f64,
    /// The demanded force was beyond what the terrain (or `slip_max`) gives.
    pub traction_limited: bool,
    /// The sprocket speed was clipped to its limit.
    pub speed_limited: bool,
}

/// The sprocket speed that makes a track moving at `track_speed` (m/s)
/// develop `force` (N), within `limits`.
pub fn sprocket_command(p: &PlantParams, force: f64, track_speed: f64, limits: &ActuatorLimits) -> TrackCommand {
    let f_max = p.max_traction();
    let (l, k) = (p.vehicle.l, p.terrain.k);
    let mut demanded = force;
    let mut traction_limited = false;
    if let Some(s_max) = limits.slip_max {
        let cap = traction_force(s_max, f_max, l, k);
        if demanded.abs() > cap {
            demanded = cap.copysign(demanded);
            traction_limited = true;
        }
    }
    let slip = slip_for_traction(demanded, f_max, l, k);
    traction_limited |= slip.saturated;
    let mut w = sprocket_speed_for_slip(slip.slip, track_speed, p.vehicle.r, p.reg.v_eps);
    let mut speed_limited = false;
    if let Some(w_max) = limits.sprocket_speed_max {
        if w.abs() > w_max {
            w = w_max.copysign(w);
            speed_limited = true;
        }
    }
    TrackCommand { force: demanded, slip: slip.slip, sprocket_speed: w, traction_limited, speed_limited }
}

#[cfg(test)]
mod tests {
    use super::*;
    use vehicle::terramechanics::slip_ratio;

    #[test]
    fn commands_develop_the_demanded_force_on_a_matching_plant() {
        // Round trip through the plant's own laws: sprocket speed -> slip -> force.
        let p = PlantParams::default();
        let free = ActuatorLimits { slip_max: None, sprocket_speed_max: None };
        for force in [-9e4, -1e4, -10.0, 0.0, 5.0, 2e3, 5e4, 1.1e5] {
            for v in [-3.0, -0.004, 0.0, 0.003, 2.0, 8.0] {
                let cmd = sprocket_command(&p, force, v, &free);
                assert!(!cmd.traction_limited);
                let i = slip_ratio(cmd.sprocket_speed, v, p.vehicle.r, p.reg.v_eps);
                let developed = traction_force(i, p.max_traction(), p.vehicle.l, p.terrain.k);
                assert!((developed - force).abs() < 1e-6 * (1.0 + force.abs()), "F {force}, V {v}: {developed}");
            }
        }
    }

    #[test]
    fn limits_clip_and_say_so() {
        let p = PlantParams::default();
        let limits = ActuatorLimits { slip_max: Some(0.2), sprocket_speed_max: Some(30.0) };
        let cap = traction_force(0.2, p.max_traction(), p.vehicle.l, p.terrain.k);
        let cmd = sprocket_command(&p, 1e7, 8.0, &limits);
        assert!(cmd.traction_limited && (cmd.force - cap).abs() < 1e-9 && (cmd.slip - 0.2).abs() < 1e-9);
        // Without a slip cap the demanded force passes (for the ideal loop), flagged.
        assert!((cmd.sprocket_speed - 8.0 / (0.8 * p.vehicle.r)).abs() < 1e-9);
        let cmd = sprocket_command(&p, -1e7, 8.0, &limits);
        assert!(cmd.traction_limited && cmd.force < 0.0);
        let fast = sprocket_command(&p, 5e4, 20.0, &limits);
        assert!(fast.speed_limited && fast.sprocket_speed == 30.0);
        // Beyond the terrain's limit even without a slip cap.
        let free = ActuatorLimits { slip_max: None, sprocket_speed_max: None };
        assert!(sprocket_command(&p, 1e7, 0.0, &free).traction_limited);
    }
}
