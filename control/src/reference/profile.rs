//! The trapezoidal (or triangular) speed profile a waypoint path is driven with.

/// Trapezoidal (or triangular) speed profile along the arc length.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct SpeedProfile {
    pub(super) length: f64,
    pub(super) accel: f64,
    /// Peak speed: the cruise speed, or `sqrt(accel * length)` if smaller.
    pub(super) v_peak: f64,
    /// End of the acceleration phase.
    pub(super) t1: f64,
    /// Start of the deceleration phase.
    pub(super) t2: f64,
    /// Arrival time.
    pub(super) t_end: f64,
}

impl SpeedProfile {
    pub(super) fn new(length: f64, cruise: f64, accel: f64) -> Self {
        let d_acc = cruise * cruise / (2.0 * accel);
        if 2.0 * d_acc <= length {
            let t1 = cruise / accel;
            let t2 = t1 + (length - 2.0 * d_acc) / cruise;
            SpeedProfile { length, accel, v_peak: cruise, t1, t2, t_end: t2 + t1 }
        } else {
            let v_peak = (accel * length).sqrt();
            let t1 = v_peak / accel;
            SpeedProfile { length, accel, v_peak, t1, t2: t1, t_end: 2.0 * t1 }
        }
    }

    /// `(s, s', s'')` at time `t` (`t` not NaN).
    #[inline]
    pub(super) fn eval(&self, t: f64) -> (f64, f64, f64) {
        let a = self.accel;
        if t <= 0.0 {
            (0.0, 0.0, 0.0)
        } else if t < self.t1 {
            (0.5 * a * t * t, a * t, a)
        } else if t < self.t2 {
            let d1 = 0.5 * a * self.t1 * self.t1;
            (d1 + self.v_peak * (t - self.t1), self.v_peak, 0.0)
        } else if t < self.t_end {
            let r = self.t_end - t;
            (self.length - 0.5 * a * r * r, a * r, -a)
        } else {
            (self.length, 0.0, 0.0)
        }
    }

    /// Inverse of `s(t)` on `[0, length]` (the first time `s` is reached).
    pub(super) fn time_at(&self, s: f64) -> f64 {
        let a = self.accel;
        let s = s.clamp(0.0, self.length);
        let d1 = 0.5 * a * self.t1 * self.t1;
        let d2 = d1 + self.v_peak * (self.t2 - self.t1);
        if s <= d1 {
            (2.0 * s / a).sqrt()
        } else if s <= d2 {
            self.t1 + (s - d1) / self.v_peak
        } else {
            self.t_end - (2.0 * (self.length - s).max(0.0) / a).sqrt()
        }
    }
}
