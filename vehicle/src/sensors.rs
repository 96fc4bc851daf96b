//! The plant's sensors (paper section 3.1): three biaxial accelerometers, a GPS antenna with a lever
//! arm and sample-and-hold, two sprocket encoders; white Gaussian noise that is reproducible from a
//! seed and independent of the communication step.
//!
//! Accelerometers read the body-frame specific force on level ground at their mounting point r_i,
//! `f_i = a_C + omega' E r_i - omega^2 r_i` with `a_C = (v' - omega v_lat, v_lat' + omega v)` and
//! `E = [[0, -1], [1, 0]]` ([`specific_force`]). A real IMU delivers the mean of `f_i` over its sample
//! interval (delta-v divided by the interval), which is what the plant outputs by default: the means
//! of `a_C`, `omega'` and `omega^2` over the last communication step ([`StepMeans`], [`step_means`],
//! [`mean_accelerometer_readings`]), so that fast transients inside a step are not aliased.
//! `acc_point_sample` switches to the value of `f_i` at the communication point instead
//! ([`accelerometer_readings`]). Before the first step the readings are those of the current twist
//! held steady ([`steady_accelerometer_readings`]).
//!
//! Noise scheme: every channel (see [`channel`]) draws its sample at integer `tick` from a
//! counter-based generator `hash(seed, channel, tick)` plus Box-Muller, so a reading depends only on
//! (seed, channel, tick), never on how many steps led there. `tick` is the sample time quantised to
//! whole microseconds ([`time_tick`]) for the accelerometers, the encoders and an unsampled GPS
//! (`gps_period = 0`), and the GPS sample index `k` when `gps_period > 0`.

use nalgebra::Vector2;
use serde::{Deserialize, Serialize};

use crate::planar::{Pose, Twist};

/// Channel ids of the noise generator: one independent white sequence each.
pub mod channel {
    /// Accelerometer i (0-based), axis x (0) or y (1): `ACC[i][axis]`.
    pub const ACC: [[u64; 2]; 3] = [[0, 1], [2, 3], [4, 5]];
    pub const GPS_X: u64 = 6;
    pub const GPS_Y: u64 = 7;
    pub const ENC_L: u64 = 8;
    pub const ENC_R: u64 = 9;
}

/// Sine of the smallest angle of the accelerometer triangle (2 area / longest side^2, up to a factor)
/// below which the points count as collinear.
pub const COLLINEAR_TOL: f64 = 1e-6;
/// Distance, m, below which two accelerometer mounting points count as coincident.
pub const COINCIDENT_TOL: f64 = 1e-6;

/// Default accelerometer mounting points, body frame relative to C, m: an equilateral triangle of
/// circumradius 0.5 m centred on C (the plant's and the estimator's default layout).
pub const DEFAULT_ACC_POSITIONS: [[f64; 2]; 3] =
    [[0.0, 0.5], [-0.4330127018922193, -0.25], [0.4330127018922193, -0.25]];

/// Checks that three accelerometer mounting points (body frame, m) span the plane, as the
/// least-squares strapdown (docs/model.md §10) needs: every coordinate finite, no two points within
/// [`COINCIDENT_TOL`] of each other, the triangle not (nearly) collinear ([`COLLINEAR_TOL`]). The
/// error names the parameters (`acc1_px` ... `acc3_py`).
pub fn check_acc_geometry(p: &[[f64; 2]; 3]) -> Result<(), String> {
    for (i, r) in p.iter().enumerate() {
        for (axis, x) in ["px", "py"].iter().zip(r.iter()) {
            if !x.is_finite() {
                return Err(format!("accelerometer mounting point acc{}_{axis} = {x} must be finite (m)", i + 1));
            }
        }
    }
    let d = |i: usize, j: usize| (p[i][0] - p[j][0]).hypot(p[i][1] - p[j][1]);
    if !(d(0, 1) > COINCIDENT_TOL) && !(d(0, 2) > COINCIDENT_TOL) {
        return Err(format!(
            "accelerometers 1, 2 and 3 are coincident: all at (acc1_px, acc1_py) = ({}, {}) (need three distinct, non-collinear points)",
            p[0][0], p[0][1]
        ));
    }
    let mut longest: f64 = 0.0;
    for (i, j) in [(0, 1), (0, 2), (1, 2)] {
        let d = d(i, j);
        if !(d > COINCIDENT_TOL) {
            return Err(format!(
                "accelerometers {a} and {b} coincide: (acc{a}_px, acc{a}_py) = ({}, {}) and (acc{b}_px, acc{b}_py) = ({}, {}) are {d} m apart (need > {COINCIDENT_TOL} m)",
                p[i][0], p[i][1], p[j][0], p[j][1],
                a = i + 1,
                b = j + 1
            ));
        }
        longest = longest.max(d);
    }
    let cross = (p[1][0] - p[0][0]) * (p[2][1] - p[0][1]) - (p[1][1] - p[0][1]) * (p[2][0] - p[0][0]);
    if !(cross.abs() > COLLINEAR_TOL * longest * longest) {
        return Err(format!(
            "accelerometers 1, 2, 3 at (acc1_px, acc1_py) = ({}, {}), (acc2_px, acc2_py) = ({}, {}), (acc3_px, acc3_py) = ({}, {}) are (nearly) collinear: the estimator needs a non-degenerate triangle",
            p[0][0], p[0][1], p[1][0], p[1][1], p[2][0], p[2][1]
        ));
    }
    Ok(())
}

/// Where the sensors sit on the body, body frame relative to C, m: the plant's sensor geometry and
/// the one the estimator is told (the one accelerometer-geometry type of the workspace, checked by
/// [`check_acc_geometry`], default layout [`DEFAULT_ACC_POSITIONS`]).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct SensorMounting {
    /// Mounting points r_i of the three biaxial accelerometers, m.
    pub acc_positions: [[f64; 2]; 3],
    /// GPS antenna lever arm r_g, m.
    pub gps_lever_arm: [f64; 2],
}

impl Default for SensorMounting {
    fn default() -> Self {
        Self { acc_positions: DEFAULT_ACC_POSITIONS, gps_lever_arm: [0.0, 0.0] }
    }
}

impl SensorMounting {
    /// True when every coordinate is finite (checked at every step: no names, see
    /// [`SensorMounting::check_finite`] for the error).
    fn is_finite(&self) -> bool {
        let [[a, b], [c, d], [e, f]] = self.acc_positions;
        let [g, h] = self.gps_lever_arm;
        // a NaN or an infinity makes the sum non-finite (so can an overflow: the checks below decide)
        (a + b + c + d + e + f + g + h).abs() <= f64::MAX
    }

    /// Err naming the first non-finite coordinate (`acc1_px` ... `acc3_py`, `gps_px`, `gps_py`).
    pub fn check_finite(&self) -> Result<(), String> {
        for (i, p) in self.acc_positions.iter().enumerate() {
            for (axis, x) in ["px", "py"].iter().zip(p.iter()) {
                if !x.is_finite() {
                    return Err(format!("acc{}_{axis} = {x} must be finite (m)", i + 1));
                }
            }
        }
        for (axis, x) in ["gps_px", "gps_py"].iter().zip(self.gps_lever_arm.iter()) {
            if !x.is_finite() {
                return Err(format!("{axis} = {x} must be finite (m)"));
            }
        }
        Ok(())
    }

    /// [`SensorMounting::check_finite`], then [`check_acc_geometry`] of the accelerometer triangle.
    pub fn validate(&self) -> Result<(), String> {
        self.check_finite()?;
        check_acc_geometry(&self.acc_positions)
    }
}

/// Sensor geometry, sampling and imperfections (the plant's sensor parameters).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct SensorParams {
    /// Where the accelerometers and the GPS antenna are mounted.
    pub mounting: SensorMounting,
    /// Accelerometer noise standard deviation per axis and sample, m/s^2.
    pub acc_noise_std: f64,
    /// The accelerometers' own sample period, s. A mean reading over a communication step `h`
    /// longer than it averages `h / acc_sample_period` samples, and its noise falls to
    /// [`step_mean_noise_std`]; 0: one sample's noise whatever the step (the noise of a point sample
    /// with `acc_point_sample`, always).
    pub acc_sample_period: f64,
    /// GPS noise standard deviation per axis, m.
    pub gps_noise_std: f64,
    /// GPS sample period, s; 0 = a fresh sample at every communication point.
    pub gps_period: f64,
    /// Encoder noise standard deviation, rad/s.
    pub enc_noise_std: f64,
    /// Seed of the noise generator (same seed, same noise).
    pub seed: u64,
    /// `false` (default, what a real IMU delivers): each accelerometer reads the mean specific force
    /// over the last communication step (delta-v over the step divided by its length). `true`: the
    /// specific force at the communication point (a point sample, under the drive of the last step),
    /// which aliases the plant's fast slip transients.
    pub acc_point_sample: bool,
}

/// The default accelerometer sample period, s: 1 kHz, the design step of the loop.
pub const ACC_SAMPLE_PERIOD: f64 = 1e-3;

/// Relative tolerance of [`step_mean_noise_std`]'s comparison of an interval with the sample period.
pub const SAMPLE_PERIOD_TOL: f64 = 1e-9;

/// The noise std of the mean of white samples of std `sample_std` taken every `sample_period` over
/// an interval `h` (all s): `sample_std sqrt(sample_period / h)` when `h` spans more than one
/// sample, else one sample's `sample_std` (also for `sample_period` 0: no averaging). An interval
/// within [`SAMPLE_PERIOD_TOL`] of one period is one sample: an interval taken as a difference of
/// accumulated times reads the same as the step itself.
pub fn step_mean_noise_std(sample_std: f64, sample_period: f64, h: f64) -> f64 {
    if sample_period > 0.0 && h > sample_period * (1.0 + SAMPLE_PERIOD_TOL) {
        sample_std * (sample_period / h).sqrt()
    } else {
        sample_std
    }
}

impl Default for SensorParams {
    fn default() -> Self {
        Self {
            mounting: SensorMounting::default(),
            acc_noise_std: 0.0,
            acc_sample_period: ACC_SAMPLE_PERIOD,
            gps_noise_std: 0.0,
            gps_period: 0.0,
            enc_noise_std: 0.0,
            seed: 0,
            acc_point_sample: false,
        }
    }
}

impl SensorParams {
    /// Checks every value is finite, the noise figures and the GPS period >= 0; the error names the parameter.
    pub fn validate(&self) -> Result<(), String> {
        // checked at every step: the values alone first (NaN fails every comparison), the names
        // only to report
        let finite = self.mounting.is_finite();
        let nonneg = |x: f64| (0.0..=f64::MAX).contains(&x);
        if finite
            && nonneg(self.acc_noise_std)
            && nonneg(self.acc_sample_period)
            && nonneg(self.gps_noise_std)
            && nonneg(self.gps_period)
            && nonneg(self.enc_noise_std)
        {
            return Ok(());
        }
        self.mounting.check_finite()?;
        for (name, x) in [
            ("acc_noise_std (m/s^2)", self.acc_noise_std),
            ("acc_sample_period (s)", self.acc_sample_period),
            ("gps_noise_std (m)", self.gps_noise_std),
            ("gps_period (s)", self.gps_period),
            ("enc_noise_std (rad/s)", self.enc_noise_std),
        ] {
            if !(x.is_finite() && x >= 0.0) {
                return Err(format!("{name} = {x} must be finite and >= 0"));
            }
        }
        Ok(())
    }

    /// [`SensorParams::validate`], then [`check_acc_geometry`] of the accelerometer triangle.
    pub fn validate_geometry(&self) -> Result<(), String> {
        self.validate()?;
        check_acc_geometry(&self.mounting.acc_positions)
    }
}

/// Body-frame specific force `a_C + omega_dot E r_i - omega_sq r_i` at each mounting point r_i, m/s^2.
pub fn specific_force(a_c: [f64; 2], omega_dot: f64, omega_sq: f64, positions: &[[f64; 2]; 3]) -> [[f64; 2]; 3] {
    positions.map(|r| [a_c[0] - omega_dot * r[1] - omega_sq * r[0], a_c[1] + omega_dot * r[0] - omega_sq * r[1]])
}

/// Point sample of the accelerometers at `twist` with twist derivative `rate` (as from `twist_rate`).
///
/// The body-frame specific force on level ground at each mounting point:
/// `a_i = a_C + omega' E r_i - omega^2 r_i`, `a_C = (v' - omega v_lat, v_lat' + omega v)`.
pub fn accelerometer_readings(twist: &Twist, rate: &Twist, positions: &[[f64; 2]; 3]) -> [[f64; 2]; 3] {
    let a_c = [rate.v - twist.omega * twist.v_lat, rate.v_lat + twist.omega * twist.v];
    specific_force(a_c, rate.omega, twist.omega * twist.omega, positions)
}

/// Accelerometer readings of `twist` held steady: `a_C = (-omega v_lat, omega v)`, `a_i = a_C - omega^2 r_i`.
pub fn steady_accelerometer_readings(twist: &Twist, positions: &[[f64; 2]; 3]) -> [[f64; 2]; 3] {
    accelerometer_readings(twist, &Twist::default(), positions)
}

/// Means over one sample interval of the rigid-body terms the accelerometers read (SI units).
///
/// Over `[t_0, t_0 + h]`: `a_c` is the mean of `a_C = (v' - omega v_lat, v_lat' + omega v)`, m/s^2,
/// `omega_dot` the mean of `omega'`, rad/s^2, `omega_sq` the mean of `omega^2`, rad^2/s^2; the mean
/// reading at r_i is then `a_c + omega_dot E r_i - omega_sq r_i` ([`mean_accelerometer_readings`]).
/// These are the four unknowns of the stacked accelerometer equations, averaged over the interval.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct StepMeans {
    /// Length of the interval, s.
    pub h: f64,
    /// Mean of a_C (body frame), m/s^2.
    pub a_c: [f64; 2],
    /// Mean yaw acceleration, rad/s^2.
    pub omega_dot: f64,
    /// Mean squared yaw rate, rad^2/s^2.
    pub omega_sq: f64,
}

/// Means over a step of length `h` > 0 from the end twists and the step integrals of [`accelerometer_integrands`].
pub fn step_means(start: &Twist, end: &Twist, integrals: &[f64; 3], h: f64) -> StepMeans {
    let [w_vy, w_vx, w2] = *integrals;
    StepMeans {
        h,
        a_c: [(end.v - start.v - w_vy) / h, (end.v_lat - start.v_lat + w_vx) / h],
        omega_dot: (end.omega - start.omega) / h,
        omega_sq: w2 / h,
    }
}

/// Mean accelerometer readings over an interval: the specific force of the means `m`, m/s^2.
pub fn mean_accelerometer_readings(m: &StepMeans, positions: &[[f64; 2]; 3]) -> [[f64; 2]; 3] {
    specific_force(m.a_c, m.omega_dot, m.omega_sq, positions)
}

/// Integrands of the accelerometer quadratures at `twist`: (omega v_lat, omega v, omega^2), see [`step_means`].
pub fn accelerometer_integrands(twist: &Twist) -> [f64; 3] {
    [twist.omega * twist.v_lat, twist.omega * twist.v, twist.omega * twist.omega]
}

/// Inertial antenna position `(x, y) + R(theta) r_g` for the lever arm `r_g`, m.
pub fn gps_position(pose: &Pose, lever_arm: &[f64; 2]) -> [f64; 2] {
    pose.point(Vector2::from(*lever_arm)).into()
}

/// Noise tick of a time-sampled channel: the time in whole microseconds (saturating, never panics).
pub fn time_tick(t: f64) -> u64 {
    // `as` saturates and maps NaN to 0; negative times wrap to distinct ticks.
    ((t * 1e6).round() as i64) as u64
}

/// SplitMix64 finaliser: a bijective 64-bit mixing function.
fn mix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Standard normal sample for (seed, channel, tick): counter-based hash plus Box-Muller; |z| < 8.6.
pub fn standard_normal(seed: u64, channel: u64, tick: u64) -> f64 {
    let key = mix(mix(mix(seed) ^ channel.wrapping_mul(0xD1B5_4A32_D192_ED03)) ^ tick);
    let a = mix(key ^ 0x1);
    let b = mix(key ^ 0x2);
    let u1 = ((a >> 11) as f64 + 1.0) * (1.0 / (1u64 << 53) as f64); // (0, 1]
    let u2 = (b >> 11) as f64 * (1.0 / (1u64 << 53) as f64); // [0, 1)
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

/// `value` plus white Gaussian noise of standard deviation `std` on (seed, channel, tick); exactly
/// `value` when `std` is 0 (or not positive).
pub fn with_noise(value: f64, std: f64, seed: u64, channel: u64, tick: u64) -> f64 {
    if !(std > 0.0) {
        return value;
    }
    value + std * standard_normal(seed, channel, tick)
}

/// The GPS sample held between sample instants: its index k and the pose of C at `t_k`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct GpsHold {
    /// Sample index k: the sample was taken at `t_k = start_time + k gps_period`.
    pub index: u64,
    /// Pose of C at `t_k` (the antenna position follows with the lever arm at output time).
    pub pose: Pose,
}

/// Fraction of a GPS period by which a time may fall short of a sample instant and still count as
/// having reached it (absorbs the rounding of accumulated communication times).
pub const GPS_INSTANT_TOL: f64 = 1e-6;

/// Index of the last GPS sample instant `t_k = t0 + k period <= t` (with [`GPS_INSTANT_TOL`]); 0
/// before the start or when `period` is not positive. See [`gps_sample_at`], the clock that also
/// covers `period = 0`.
pub fn gps_sample_index(t: f64, t0: f64, period: f64) -> u64 {
    if !(period > 0.0) {
        return 0;
    }
    let k = ((t - t0) / period + GPS_INSTANT_TOL).floor();
    if k > 0.0 {
        k as u64 // saturates for huge values
    } else {
        0
    }
}

/// One GPS sample of the clock [`gps_sample_at`]: its index and the time it was taken.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GpsSample {
    /// Sample index k: 0 for the sample taken at the start of the run.
    pub index: u64,
    /// When the sample was taken, s ([`gps_sample_time`]; with `period = 0`, the time asked about).
    pub time: f64,
}

/// When GPS sample `k` of a run started at `t0` is taken, s: `t0 + k period`.
pub fn gps_sample_time(k: u64, t0: f64, period: f64) -> f64 {
    t0 + k as f64 * period
}

/// The GPS clock, the one place that decides which sample is held at time `t` of a run started
/// at `t0`, s, with sample period `period`, s:
///
/// - `period > 0`: sample k is taken at [`gps_sample_time`] `t0 + k period` and held until the
///   next; the sample held at `t` is [`gps_sample_index`] (a time short of an instant by at most
///   [`GPS_INSTANT_TOL`] periods has reached it), 0 before the start.
/// - `period` 0 (or not positive): a fresh sample at every communication point, taken at `t`. The
///   clock does not know the communication points, so it names the sample at `t` by its noise
///   tick from the start, [`time_tick`]`(t - t0)`: points less than half a microsecond apart
///   read as one sample.
///
/// The plant holds its GPS output by it; an estimator that is not told the plant's count of
/// fixes rebuilds the same samples from its own time with it.
pub fn gps_sample_at(t: f64, t0: f64, period: f64) -> GpsSample {
    if period > 0.0 {
        let index = gps_sample_index(t, t0, period);
        GpsSample { index, time: gps_sample_time(index, t0, period) }
    } else {
        GpsSample { index: time_tick(t - t0), time: t }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const DEFAULT: [[f64; 2]; 3] = [[0.0, 0.5], [-0.4330127018922193, -0.25], [0.4330127018922193, -0.25]];

    fn close(a: f64, b: f64, tol: f64) -> bool {
        (a - b).abs() <= tol * a.abs().max(b.abs()).max(1.0)
    }

    #[test]
    fn default_geometry_is_an_equilateral_triangle_centred_on_c() {
        let p = SensorParams::default();
        assert_eq!(p.mounting.acc_positions, DEFAULT);
        for r in p.mounting.acc_positions {
            assert!(close(r[0].hypot(r[1]), 0.5, 1e-15));
        }
        let sum = p.mounting.acc_positions.iter().fold([0.0, 0.0], |s, r| [s[0] + r[0], s[1] + r[1]]);
        assert!(sum[0].abs() < 1e-15 && sum[1].abs() < 1e-15);
        p.validate_geometry().unwrap();
    }

    #[test]
    fn the_noise_of_a_step_mean_falls_as_the_root_of_the_samples_it_averages() {
        // (sample std, sample period, interval, std of the mean)
        let ms = 1e-3;
        let cases = [
            (0.02, ms, ms, 0.02),
            (0.02, ms, 10.0 * ms, 0.02 / 10f64.sqrt()),
            (0.02, ms, 4.0 * ms, 0.01),
            (0.02, 5.0 * ms, 20.0 * ms, 0.01),
            // one sample at most: shorter steps, no period, the rounding of accumulated times
            (0.02, ms, 0.5 * ms, 0.02),
            (0.02, 0.0, 10.0 * ms, 0.02),
            (0.02, ms, 0.003 - 0.002, 0.02),
            (0.0, ms, 10.0 * ms, 0.0),
        ];
        for (std, period, h, want) in cases {
            let got = step_mean_noise_std(std, period, h);
            assert!((got - want).abs() <= 1e-15, "{std} {period} {h}: {got} vs {want}");
        }
        assert_eq!(step_mean_noise_std(0.02, ms, 1e-3).to_bits(), 0.02f64.to_bits());
    }

    #[test]
    fn validation_names_the_parameter() {
        type Case = (fn(&mut SensorParams), &'static str);
        let cases: Vec<Case> = vec![
            (|p| p.acc_noise_std = -1.0, "acc_noise_std"),
            (|p| p.acc_sample_period = f64::NAN, "acc_sample_period"),
            (|p| p.acc_sample_period = -1e-3, "acc_sample_period"),
            (|p| p.gps_noise_std = f64::NAN, "gps_noise_std"),
            (|p| p.gps_period = -0.1, "gps_period"),
            (|p| p.enc_noise_std = f64::INFINITY, "enc_noise_std"),
            (|p| p.mounting.acc_positions[1][1] = f64::NAN, "acc2_py"),
            (|p| p.mounting.gps_lever_arm[0] = f64::INFINITY, "gps_px"),
        ];
        for (f, name) in cases {
            let mut p = SensorParams::default();
            f(&mut p);
            let e = p.validate().unwrap_err();
            assert!(e.contains(name), "{e}");
        }
    }

    #[test]
    fn degenerate_geometry_is_rejected_with_the_parameter_names() {
        let cases: [([[f64; 2]; 3], &str, &str); 4] = [
            ([[0.0, 0.0], [0.0, 0.0], [1.0, 0.0]], "coincide", "acc2_px"),
            ([[0.0, 0.0], [1.0, 1.0], [1.0, 1.0]], "coincide", "acc3_py"),
            ([[0.0, 0.0], [1.0, 1.0], [2.0, 2.0]], "collinear", "acc3_px"),
            ([[-1.0, 0.0], [0.0, 1e-9], [1.0, 0.0]], "collinear", "acc1_px"),
        ];
        for (pos, what, name) in cases {
            let p = SensorParams {
                mounting: SensorMounting { acc_positions: pos, ..SensorMounting::default() },
                ..SensorParams::default()
            };
            let e = p.validate_geometry().unwrap_err();
            assert!(e.contains(what) && e.contains(name), "{e}");
        }
        let mounting =
            SensorMounting { acc_positions: [[1.0, 0.0], [0.0, 1.0], [0.0, 0.0]], ..SensorMounting::default() };
        let ok = SensorParams { mounting, ..SensorParams::default() };
        ok.validate_geometry().unwrap();
    }

    #[test]
    fn pure_spin_and_straight_acceleration_closed_forms() {
        // (twist, rate, expected reading at r as a function of r)
        let w = 0.9;
        let spin = Twist { v: 0.0, v_lat: 0.0, omega: w };
        let still = Twist::default();
        for r in DEFAULT.iter().chain([[2.0, -3.0], [0.0, 0.0]].iter()) {
            let a = accelerometer_readings(&spin, &still, &[*r; 3]);
            assert!(close(a[0][0], -w * w * r[0], 1e-15) && close(a[0][1], -w * w * r[1], 1e-15), "{a:?}");
            // straight line, accelerating: a_C everywhere
            let a = accelerometer_readings(
                &Twist { v: 3.0, v_lat: 0.0, omega: 0.0 },
                &Twist { v: 1.5, v_lat: -0.2, omega: 0.0 },
                &[*r; 3],
            );
            assert_eq!(a[2], [1.5, -0.2]);
            // yaw acceleration from rest: tangential omega' E r
            let a = accelerometer_readings(&still, &Twist { v: 0.0, v_lat: 0.0, omega: 2.0 }, &[*r; 3]);
            assert_eq!(a[1], [-2.0 * r[1], 2.0 * r[0]]);
        }
        // steady circle at C: a_C = omega x v points to the centre
        let a = accelerometer_readings(&Twist { v: 8.0, v_lat: 0.0, omega: -0.8 }, &still, &[[0.0, 0.0]; 3]);
        assert!(close(a[0][1], -6.4, 1e-15) && a[0][0] == 0.0);
    }

    /// Analytic planar trajectory: C(t), theta(t).
    fn traj(t: f64) -> ([f64; 2], f64) {
        let c =
            [3.0 * t + 0.4 * t * t + 0.5 * (1.3 * t).sin(), -1.0 + 2.0 * t - 0.3 * t * t * t + 0.2 * (0.7 * t).cos()];
        let th = 0.3 + 0.8 * t - 0.25 * t * t + 0.1 * (2.0 * t).sin();
        (c, th)
    }

    fn rot_t(th: f64, v: [f64; 2]) -> [f64; 2] {
        let (s, c) = th.sin_cos();
        [c * v[0] + s * v[1], -s * v[0] + c * v[1]]
    }

    /// Twist of the analytic trajectory at t, by central differences.
    fn twist_at(t: f64, d: f64) -> Twist {
        let (cp, thp) = traj(t + d);
        let (cm, thm) = traj(t - d);
        let (_, th) = traj(t);
        let v = rot_t(th, [(cp[0] - cm[0]) / (2.0 * d), (cp[1] - cm[1]) / (2.0 * d)]);
        Twist { v: v[0], v_lat: v[1], omega: (thp - thm) / (2.0 * d) }
    }

    #[test]
    fn general_motion_matches_the_second_derivative_of_the_mounting_point() {
        let r = [[0.7, -0.4], [-1.2, 0.9], [0.0, 2.0]];
        for t in [0.0, 0.37, 1.1, 2.5] {
            let d = 1e-3;
            let tw = twist_at(t, 1e-5);
            let (tp, tm) = (twist_at(t + d, 1e-5), twist_at(t - d, 1e-5));
            let rate = Twist {
                v: (tp.v - tm.v) / (2.0 * d),
                v_lat: (tp.v_lat - tm.v_lat) / (2.0 * d),
                omega: (tp.omega - tm.omega) / (2.0 * d),
            };
            let got = accelerometer_readings(&tw, &rate, &r);
            let (_, th) = traj(t);
            for (i, ri) in r.iter().enumerate() {
                let p = |tt: f64| {
                    let (c, th) = traj(tt);
                    let (s, co) = th.sin_cos();
                    [c[0] + co * ri[0] - s * ri[1], c[1] + s * ri[0] + co * ri[1]]
                };
                let h = 1e-3;
                let (pp, p0, pm) = (p(t + h), p(t), p(t - h));
                let acc = [(pp[0] - 2.0 * p0[0] + pm[0]) / (h * h), (pp[1] - 2.0 * p0[1] + pm[1]) / (h * h)];
                let want = rot_t(th, acc);
                for ax in 0..2 {
                    assert!(
                        (got[i][ax] - want[ax]).abs() < 1e-4,
                        "t {t} point {i} axis {ax}: {} vs {}",
                        got[i][ax],
                        want[ax]
                    );
                }
            }
        }
    }

    #[test]
    fn steady_readings_closed_form() {
        // (twist, r, expected a_i = (-omega v_lat - omega^2 rx, omega v - omega^2 ry))
        let cases = [
            (Twist::default(), [0.3, -0.2], [0.0, 0.0]),
            (Twist { v: 8.0, v_lat: 0.0, omega: -0.8 }, [0.0, 0.0], [0.0, -6.4]),
            (Twist { v: 0.0, v_lat: 0.0, omega: 2.0 }, [0.5, -1.0], [-2.0, 4.0]),
            (Twist { v: 3.0, v_lat: 0.4, omega: 0.5 }, [1.0, 2.0], [-0.2 - 0.25, 1.5 - 0.5]),
        ];
        for (tw, r, want) in cases {
            let a = steady_accelerometer_readings(&tw, &[r; 3]);
            assert!(close(a[0][0], want[0], 1e-15) && close(a[0][1], want[1], 1e-15), "{tw:?}: {a:?} vs {want:?}");
        }
    }

    /// Composite Simpson over `n` (even) sub-intervals of [0, h] of `g`.
    fn simpson(g: impl Fn(f64) -> f64, h: f64, n: usize) -> f64 {
        let s: f64 = (1..n).map(|j| g(j as f64 * h / n as f64) * if j % 2 == 1 { 4.0 } else { 2.0 }).sum();
        h / (3.0 * n as f64) * (g(0.0) + s + g(h))
    }

    #[test]
    fn step_means_are_the_time_average_of_point_samples() {
        // Analytic twists: v = a0 + a1 t + a2 t^2, v_lat = c0 + c1 sin(3 t), omega = w0 + al t + be t^3.
        // Reference: the point samples of `accelerometer_readings` with the exact rates, averaged by
        // Simpson (10 000 sub-intervals: error < 1e-13 for these smooth functions). The integrals fed
        // to `step_means`, as the integrator supplies them, come from the antiderivatives (Simpson
        // for the one non-polynomial product).
        let r = [[0.7, -0.4], [-1.2, 0.9], [0.0, 2.0]];
        let cases: [([f64; 8], f64); 4] = [
            ([0.0, 1.5, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0], 1e-3), // straight acceleration from rest
            ([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 2.0, 0.0], 1e-2), // constant yaw acceleration from rest
            ([8.0, -0.3, 0.2, -0.6, 0.4, -0.8, 0.5, 3.0], 0.1), // everything at once
            ([2.0, 0.5, -1.0, 0.3, -0.2, 0.9, -1.1, -2.0], 1.0),
        ];
        for ([a0, a1, a2, c0, c1, w0, al, be], h) in cases {
            let tw = |t: f64| Twist {
                v: a0 + a1 * t + a2 * t * t,
                v_lat: c0 + c1 * (3.0 * t).sin(),
                omega: w0 + al * t + be * t * t * t,
            };
            let rate = |t: f64| Twist {
                v: a1 + 2.0 * a2 * t,
                v_lat: 3.0 * c1 * (3.0 * t).cos(),
                omega: al + 3.0 * be * t * t,
            };
            let integral = |g: &dyn Fn(f64) -> f64| simpson(g, h, 10_000);
            // antiderivatives of omega v_lat, omega v, omega^2 over [0, h]
            let w_int = |t: f64| w0 * t + al * t * t / 2.0 + be * t.powi(4) / 4.0;
            let i_wvy = c0 * w_int(h) + c1 * simpson(|t| (w0 + al * t + be * t * t * t) * (3.0 * t).sin(), h, 10_000);
            let i_wvx = {
                // polynomial product, term by term: sum of (coefficient) t^(n+1)/(n+1)
                let wv = [
                    (w0 * a0, 0),
                    (w0 * a1 + al * a0, 1),
                    (w0 * a2 + al * a1, 2),
                    (al * a2 + be * a0, 3),
                    (be * a1, 4),
                    (be * a2, 5),
                ];
                wv.iter().map(|(c, n)| c * h.powi(n + 1) / (n + 1) as f64).sum::<f64>()
            };
            let i_w2 = {
                let w2 = [
                    (w0 * w0, 0),
                    (2.0 * w0 * al, 1),
                    (al * al, 2),
                    (2.0 * w0 * be, 3),
                    (2.0 * al * be, 4),
                    (be * be, 6),
                ];
                w2.iter().map(|(c, n)| c * h.powi(n + 1) / (n + 1) as f64).sum::<f64>()
            };
            let m = step_means(&tw(0.0), &tw(h), &[i_wvy, i_wvx, i_w2], h);
            assert_eq!(m.h, h);
            let got = mean_accelerometer_readings(&m, &r);
            for (i, (ri, gi)) in r.iter().zip(got.iter()).enumerate() {
                for (ax, g) in gi.iter().enumerate() {
                    let want = integral(&|t| accelerometer_readings(&tw(t), &rate(t), &[*ri; 3])[0][ax]) / h;
                    assert!(close(*g, want, 1e-11), "h {h} point {i} axis {ax}: {g} vs {want}");
                }
            }
        }
    }

    #[test]
    fn gps_lever_arm_rotates_with_the_heading() {
        let off = [1.0, 0.5];
        let cases = [
            (0.0, [11.0, -1.5]),
            (std::f64::consts::FRAC_PI_2, [9.5, -1.0]),
            (std::f64::consts::PI, [9.0, -2.5]),
            (-std::f64::consts::FRAC_PI_2, [10.5, -3.0]),
        ];
        for (th, want) in cases {
            let g = gps_position(&Pose { x: 10.0, y: -2.0, theta: th }, &off);
            assert!((g[0] - want[0]).abs() < 1e-14 && (g[1] - want[1]).abs() < 1e-14, "theta {th}: {g:?} vs {want:?}");
        }
        assert_eq!(gps_position(&Pose { x: 1.0, y: 2.0, theta: 0.7 }, &[0.0, 0.0]), [1.0, 2.0]);
    }

    #[test]
    fn noise_is_reproducible_independent_per_channel_and_exact_at_zero_std() {
        assert_eq!(standard_normal(7, 3, 1000), standard_normal(7, 3, 1000));
        assert_ne!(standard_normal(7, 3, 1000), standard_normal(8, 3, 1000));
        assert_ne!(standard_normal(7, 3, 1000), standard_normal(7, 4, 1000));
        assert_ne!(standard_normal(7, 3, 1000), standard_normal(7, 3, 1001));
        for v in [0.0, -0.0, 1.5, -3.25e7] {
            let got = with_noise(v, 0.0, 1, 2, 3);
            assert_eq!(got.to_bits(), f64::to_bits(v));
        }
        assert_eq!(time_tick(1.0), 1_000_000);
        assert_eq!(time_tick(0.999_999_999_7), 1_000_000);
        assert_eq!(time_tick(f64::NAN), 0);
        let _ = time_tick(f64::INFINITY);
        let _ = time_tick(-1e300);
    }

    #[test]
    fn noise_statistics() {
        let n = 200_000u64;
        for (seed, ch) in [(0u64, channel::ACC[0][0]), (42, channel::GPS_Y), (u64::MAX, channel::ENC_R)] {
            let (mut s1, mut s2, mut cross, mut prev) = (0.0, 0.0, 0.0, 0.0);
            for k in 0..n {
                let z = standard_normal(seed, ch, k);
                assert!(z.is_finite() && z.abs() < 9.0);
                s1 += z;
                s2 += z * z;
                cross += z * prev;
                prev = z;
            }
            let nf = n as f64;
            let mean = s1 / nf;
            let std = (s2 / nf - mean * mean).sqrt();
            // 5-sigma bounds: mean ~ 1/sqrt(n) = 0.0022, std ~ 1/sqrt(2n) = 0.0016
            assert!(mean.abs() < 0.012, "seed {seed} ch {ch}: mean {mean}");
            assert!((std - 1.0).abs() < 0.01, "seed {seed} ch {ch}: std {std}");
            assert!((cross / nf).abs() < 0.012, "lag-1 correlation {}", cross / nf);
        }
        // channels are uncorrelated with each other
        let c: f64 =
            (0..n).map(|k| standard_normal(5, channel::GPS_X, k) * standard_normal(5, channel::GPS_Y, k)).sum::<f64>()
                / n as f64;
        assert!(c.abs() < 0.012, "cross-channel correlation {c}");
        // scaled
        let std = 0.3;
        let s2: f64 = (0..n).map(|k| (with_noise(2.0, std, 9, 1, k) - 2.0).powi(2)).sum::<f64>() / n as f64;
        assert!((s2.sqrt() - std).abs() < 0.01 * std, "{}", s2.sqrt());
    }

    #[test]
    fn gps_sample_index_table() {
        for (t, t0, period, want) in [
            (0.0, 0.0, 0.1, 0),
            (0.0999, 0.0, 0.1, 0),
            (0.1, 0.0, 0.1, 1),
            (0.1 + 0.2 - 0.3 + 0.3 - 1e-15, 0.0, 0.1, 3),
            (0.35, 0.0, 0.1, 3),
            (2.0, 1.0, 0.5, 2),
            (0.5, 1.0, 0.5, 0),
            (5.0, 0.0, 0.0, 0),
            (f64::NAN, 0.0, 0.1, 0),
            (1e300, 0.0, 1e-300, u64::MAX),
        ] {
            assert_eq!(gps_sample_index(t, t0, period), want, "t {t} t0 {t0} period {period}");
        }
    }

    #[test]
    fn gps_clock_table() {
        // (t, t0, period, index, time taken)
        let tol = GPS_INSTANT_TOL;
        for (t, t0, period, index, time) in [
            // on the instants and between them
            (0.0, 0.0, 0.1, 0, 0.0),
            (0.05, 0.0, 0.1, 0, 0.0),
            (0.1, 0.0, 0.1, 1, 0.1),
            (0.25, 0.0, 0.1, 2, 0.2),
            // a time short of an instant by less than the tolerance has reached it, by more has not
            (0.1 - 0.5 * tol * 0.1, 0.0, 0.1, 1, 0.1),
            (0.1 - 2.0 * tol * 0.1, 0.0, 0.1, 0, 0.0),
            (0.3 - 1e-15, 0.0, 0.1, 3, 0.30000000000000004),
            // a start time not 0: the samples are counted from it
            (2.0, 2.0, 0.1, 0, 2.0),
            (2.1 - 1e-9, 2.0, 0.1, 1, 2.1),
            (2.35, 2.0, 0.1, 3, 2.3),
            (1.5, 2.0, 0.1, 0, 2.0),
            // a period that is not a multiple of the step
            (0.04, 0.0, 0.033, 1, 0.033),
            (0.07, 0.0, 0.033, 2, 0.066),
            // period 0: the sample at t, named by its microsecond tick from the start
            (0.0, 0.0, 0.0, 0, 0.0),
            (1e-3, 0.0, 0.0, 1000, 1e-3),
            (2.5, 2.0, 0.0, 500_000, 2.5),
            (2.5 + 4e-7, 2.0, 0.0, 500_000, 2.5 + 4e-7),
        ] {
            let s = gps_sample_at(t, t0, period);
            assert_eq!(s.index, index, "t {t} t0 {t0} period {period}");
            assert!((s.time - time).abs() < 1e-12, "t {t} t0 {t0} period {period}: taken at {}", s.time);
            if period > 0.0 {
                assert_eq!(s.index, gps_sample_index(t, t0, period));
                assert_eq!(s.time.to_bits(), gps_sample_time(s.index, t0, period).to_bits());
            }
        }
    }
}
