//! Reference motions for trajectory tracking (eq. 35 of the paper).
//!
//! A reference gives, at time `t`, the reference pose `(x_r, y_r, theta_r)`,
//! the reference twist `(v_r, omega_r)` and the twist's time derivatives.
//! Kinematics (eq. 35): `x' = v cos(theta)`, `y' = v sin(theta)`,
//! `theta' = omega` (omega > 0 counter-clockwise). SI units throughout.
//!
//! * [`Circle`]: constant `v_r`, `omega_r`, closed form (a straight line when
//!   `omega_r = 0`, with no cancellation for `omega_r -> 0`).
//! * [`WaypointPath`]: a natural cubic spline through waypoints (parametrised
//!   by cumulative chord length), driven along its arc length with a
//!   trapezoidal (or triangular) speed profile, from rest to rest.
//!
//! Both `sample` functions are pure functions of `t`, allocation-free, and
//! cheap (the waypoint lookup is a binary search plus a few Newton steps of a
//! 16-node Gauss-Legendre quadrature).

use serde::{Deserialize, Serialize};
use std::f64::consts::PI;
use std::sync::OnceLock;

/// The reference at one instant. `Default` is all zeros.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct RefSample {
    /// Reference position, m.
    pub x: f64,
    /// Reference position, m.
    pub y: f64,
    /// Reference heading, rad, continuous (unwrapped) in time.
    pub theta: f64,
    /// Reference forward speed, m/s.
    pub v: f64,
    /// Reference yaw rate, rad/s (= d theta / dt).
    pub omega: f64,
    /// d v / dt, m/s^2.
    pub v_dot: f64,
    /// d omega / dt, rad/s^2.
    pub omega_dot: f64,
}

impl RefSample {
    fn nan() -> Self {
        RefSample {
            x: f64::NAN,
            y: f64::NAN,
            theta: f64::NAN,
            v: f64::NAN,
            omega: f64::NAN,
            v_dot: f64::NAN,
            omega_dot: f64::NAN,
        }
    }
}

// ---------------------------------------------------------------------------
// Circle (eq. 35 with constant v_r, omega_r)
// ---------------------------------------------------------------------------

/// Eq. (35) with constant `v_r = v`, `omega_r = omega`, starting at
/// `(x0, y0, theta0)` at `t = 0`: a circle of radius `|v/omega|` (or a straight
/// line when `omega = 0`). Valid for every `t`, including `t < 0`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Circle {
    pub x0: f64,
    pub y0: f64,
    pub theta0: f64,
    pub v: f64,
    pub omega: f64,
}

/// `sin(u)/u`, accurate for all `u` (series near 0).
fn sinc(u: f64) -> f64 {
    if u.abs() < 1e-4 {
        let u2 = u * u;
        1.0 - u2 / 6.0 * (1.0 - u2 / 20.0)
    } else {
        u.sin() / u
    }
}

impl Circle {
    /// The paper's scenario reference (section 4): from the origin, heading
    /// +x, `v_r = 8 m/s`, `omega_r = -0.8 rad/s` (clockwise circle of radius
    /// 10 m centred at (0, -10)).
    pub fn paper() -> Self {
        Circle { x0: 0.0, y0: 0.0, theta0: 0.0, v: 8.0, omega: -0.8 }
    }

    /// Exact closed form:
    /// `theta = theta0 + omega t`,
    /// `x = x0 + v t sinc(omega t / 2) cos(theta0 + omega t / 2)`,
    /// `y = y0 + v t sinc(omega t / 2) sin(theta0 + omega t / 2)`
    /// (equal to `(v/omega)(sin theta - sin theta0)` etc., without the
    /// cancellation for small `omega`).
    pub fn sample(&self, t: f64) -> RefSample {
        let half = 0.5 * self.omega * t;
        let chord = self.v * t * sinc(half);
        let mid = self.theta0 + half;
        RefSample {
            x: self.x0 + chord * mid.cos(),
            y: self.y0 + chord * mid.sin(),
            theta: self.theta0 + self.omega * t,
            v: self.v,
            omega: self.omega,
            v_dot: 0.0,
            omega_dot: 0.0,
        }
    }

    /// Centre of the circle, `None` for a straight line (`omega = 0`).
    pub fn centre(&self) -> Option<(f64, f64)> {
        if self.omega == 0.0 {
            return None;
        }
        let r = self.v / self.omega;
        Some((self.x0 - r * self.theta0.sin(), self.y0 + r * self.theta0.cos()))
    }

    /// Radius `|v / omega|` (infinite for a straight line).
    pub fn radius(&self) -> f64 {
        (self.v / self.omega).abs()
    }
}

// ---------------------------------------------------------------------------
// Gauss-Legendre quadrature
// ---------------------------------------------------------------------------

const GL_N: usize = 16;

/// Nodes on [-1, 1] and weights of the 16-point Gauss-Legendre rule, computed
/// once by Newton iteration on P_16.
fn gauss_legendre() -> &'static ([f64; GL_N], [f64; GL_N]) {
    static GL: OnceLock<([f64; GL_N], [f64; GL_N])> = OnceLock::new();
    GL.get_or_init(|| {
        let n = GL_N;
        let mut xs = [0.0; GL_N];
        let mut ws = [0.0; GL_N];
        for i in 0..n {
            let mut x = (PI * (i as f64 + 0.75) / (n as f64 + 0.5)).cos();
            let mut dp = 1.0;
            for _ in 0..100 {
                let (mut p0, mut p1) = (1.0, x);
                for k in 2..=n {
                    let kf = k as f64;
                    let p2 = ((2.0 * kf - 1.0) * x * p1 - (kf - 1.0) * p0) / kf;
                    p0 = p1;
                    p1 = p2;
                }
                dp = n as f64 * (x * p1 - p0) / (x * x - 1.0);
                let dx = p1 / dp;
                x -= dx;
                if dx.abs() < 1e-16 {
                    break;
                }
            }
            xs[i] = x;
            ws[i] = 2.0 / ((1.0 - x * x) * dp * dp);
        }
        (xs, ws)
    })
}

// ---------------------------------------------------------------------------
// Waypoint path
// ---------------------------------------------------------------------------

/// Geometry of the path at one arc length.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct PathPoint {
    pub x: f64,
    pub y: f64,
    /// Unwrapped tangent heading, rad.
    pub theta: f64,
    /// Signed curvature, 1/m (> 0 turning counter-clockwise).
    pub kappa: f64,
    /// d kappa / d s, 1/m^2 (discontinuous at interior waypoints: the spline
    /// is C2, not C3).
    pub dkappa_ds: f64,
}

/// The serialised form of a [`WaypointPath`]: its construction inputs
/// (deserialisation rebuilds and re-validates the path).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct WaypointPathSpec {
    pub points: Vec<(f64, f64)>,
    pub cruise_speed: f64,
    pub accel: f64,
}

/// One cubic segment in local parameter `tau in [0, h]`:
/// `x = ax + bx tau + cx tau^2 + dx tau^3`, same for y.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Segment {
    h: f64,
    cx: [f64; 4],
    cy: [f64; 4],
}

/// Derivatives of the position w.r.t. the spline parameter.
struct Derivs {
    x: f64,
    y: f64,
    x1: f64,
    y1: f64,
    x2: f64,
    y2: f64,
    x3: f64,
    y3: f64,
}

impl Segment {
    #[inline]
    fn velocity(&self, tau: f64) -> (f64, f64) {
        let (a, b) = (&self.cx, &self.cy);
        (a[1] + tau * (2.0 * a[2] + tau * 3.0 * a[3]), b[1] + tau * (2.0 * b[2] + tau * 3.0 * b[3]))
    }

    #[inline]
    fn speed(&self, tau: f64) -> f64 {
        let (dx, dy) = self.velocity(tau);
        dx.hypot(dy)
    }

    #[inline]
    fn raw_heading(&self, tau: f64) -> f64 {
        let (dx, dy) = self.velocity(tau);
        dy.atan2(dx)
    }

    #[inline]
    fn derivs(&self, tau: f64) -> Derivs {
        let (a, b) = (&self.cx, &self.cy);
        let (x1, y1) = self.velocity(tau);
        Derivs {
            x: a[0] + tau * (a[1] + tau * (a[2] + tau * a[3])),
            y: b[0] + tau * (b[1] + tau * (b[2] + tau * b[3])),
            x1,
            y1,
            x2: 2.0 * a[2] + 6.0 * a[3] * tau,
            y2: 2.0 * b[2] + 6.0 * b[3] * tau,
            x3: 6.0 * a[3],
            y3: 6.0 * b[3],
        }
    }

    /// Arc length from `t0` to `t1` by one 16-node Gauss-Legendre rule.
    #[inline]
    fn arc_length(&self, t0: f64, t1: f64) -> f64 {
        let (xs, ws) = gauss_legendre();
        let half = 0.5 * (t1 - t0);
        let mid = 0.5 * (t1 + t0);
        let mut sum = 0.0;
        for i in 0..GL_N {
            sum += ws[i] * self.speed(mid + half * xs[i]);
        }
        sum * half
    }
}

/// An entry of the arc-length table: the parameter interval `[tau0, tau1]` of
/// segment `seg`, which starts at arc length `s0` and ends at `s1`, with the
/// unwrapped heading `theta0` at its start. The heading changes by less than
/// ~1 rad inside a cell, so the unwrapped heading at any point of the cell is
/// `theta0 + wrap(atan2(y', x') - theta0)`.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Cell {
    seg: usize,
    tau0: f64,
    tau1: f64,
    s0: f64,
    s1: f64,
    theta0: f64,
}

/// Trapezoidal (or triangular) speed profile along the arc length.
#[derive(Clone, Copy, Debug, PartialEq)]
struct SpeedProfile {
    length: f64,
    accel: f64,
    /// Peak speed: the cruise speed, or `sqrt(accel * length)` if smaller.
    v_peak: f64,
    /// End of the acceleration phase.
    t1: f64,
    /// Start of the deceleration phase.
    t2: f64,
    /// Arrival time.
    t_end: f64,
}

impl SpeedProfile {
    fn new(length: f64, cruise: f64, accel: f64) -> Self {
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
    fn eval(&self, t: f64) -> (f64, f64, f64) {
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
    fn time_at(&self, s: f64) -> f64 {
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

/// A smooth (C2) path through waypoints, driven from rest at the first point
/// to rest at the last one with a trapezoidal speed profile.
///
/// Geometry: natural cubic spline in x and y, parametrised by cumulative
/// chord length (zero curvature at both ends). Arc length by adaptive
/// 16-node Gauss-Legendre quadrature (error far below 1e-9 m).
///
/// Time: `t <= 0` stands at the first point (heading of the start tangent,
/// all rates 0); `0 < t < duration()` moves; `t >= duration()` stands at the
/// last point (heading of the end tangent, all rates 0). A NaN `t` gives an
/// all-NaN sample.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "WaypointPathSpec", into = "WaypointPathSpec")]
pub struct WaypointPath {
    points: Vec<(f64, f64)>,
    cruise_speed: f64,
    accel: f64,
    segments: Vec<Segment>,
    cells: Vec<Cell>,
    /// Arc length at each waypoint.
    knot_s: Vec<f64>,
    theta_start: f64,
    theta_end: f64,
    profile: SpeedProfile,
}

/// Wrap an angle difference to (-pi, pi].
#[inline]
fn wrap(d: f64) -> f64 {
    d - 2.0 * PI * (d / (2.0 * PI)).round()
}

/// Minimum distance between consecutive waypoints, m.
pub const MIN_WAYPOINT_SPACING: f64 = 1e-6;

/// Natural cubic spline second derivatives at the knots (Thomas algorithm).
fn natural_second_derivatives(u_step: &[f64], p: &[f64]) -> Vec<f64> {
    let n = p.len();
    let mut m = vec![0.0; n];
    if n < 3 {
        return m;
    }
    // Unknowns m[1..n-1]; row i: h[i-1] m[i-1] + 2(h[i-1]+h[i]) m[i] + h[i] m[i+1] = rhs.
    let k = n - 2;
    let mut diag = vec![0.0; k];
    let mut rhs = vec![0.0; k];
    for j in 0..k {
        let i = j + 1;
        let (h0, h1) = (u_step[i - 1], u_step[i]);
        diag[j] = 2.0 * (h0 + h1);
        rhs[j] = 6.0 * ((p[i + 1] - p[i]) / h1 - (p[i] - p[i - 1]) / h0);
    }
    // Forward elimination (sub-diagonal of row j is u_step[j], super-diagonal u_step[j+1]).
    for j in 1..k {
        let w = u_step[j] / diag[j - 1];
        diag[j] -= w * u_step[j];
        rhs[j] -= w * rhs[j - 1];
    }
    let mut sol = vec![0.0; k];
    sol[k - 1] = rhs[k - 1] / diag[k - 1];
    for j in (0..k - 1).rev() {
        sol[j] = (rhs[j] - u_step[j + 1] * sol[j + 1]) / diag[j];
    }
    m[1..n - 1].copy_from_slice(&sol);
    m
}

impl WaypointPath {
    /// Builds the path. Errors (never panics) on: fewer than 2 points,
    /// non-finite coordinates, consecutive points closer than
    /// [`MIN_WAYPOINT_SPACING`], non-finite or non-positive `cruise_speed` /
    /// `accel`, and spline tangents that (nearly) vanish (the path doubles
    /// back on itself, e.g. `A, B, A`).
    pub fn new(points: &[(f64, f64)], cruise_speed: f64, accel: f64) -> Result<Self, String> {
        if !(cruise_speed.is_finite() && cruise_speed > 0.0) {
            return Err(format!("cruise_speed must be finite and > 0, got {cruise_speed}"));
        }
        if !(accel.is_finite() && accel > 0.0) {
            return Err(format!("accel must be finite and > 0, got {accel}"));
        }
        if points.len() < 2 {
            return Err(format!("a waypoint path needs at least 2 points, got {}", points.len()));
        }
        for (i, &(x, y)) in points.iter().enumerate() {
            if !(x.is_finite() && y.is_finite()) {
                return Err(format!("waypoint {} ({x}, {y}) has a non-finite coordinate", i + 1));
            }
        }
        let n = points.len();
        let mut h = Vec::with_capacity(n - 1);
        for i in 0..n - 1 {
            let (p, q) = (points[i], points[i + 1]);
            let d = (q.0 - p.0).hypot(q.1 - p.1);
            if d.is_nan() || d < MIN_WAYPOINT_SPACING || !d.is_finite() {
                return Err(format!(
                    "waypoints {} ({}, {}) and {} ({}, {}) are {d:e} m apart (consecutive points must be at least {MIN_WAYPOINT_SPACING:e} m apart and the distance finite)",
                    i + 1, p.0, p.1, i + 2, q.0, q.1
                ));
            }
            h.push(d);
        }
        let xs: Vec<f64> = points.iter().map(|p| p.0).collect();
        let ys: Vec<f64> = points.iter().map(|p| p.1).collect();
        let mx = natural_second_derivatives(&h, &xs);
        let my = natural_second_derivatives(&h, &ys);
        let coeffs = |p: &[f64], m: &[f64], i: usize| -> [f64; 4] {
            let hi = h[i];
            [
                p[i],
                (p[i + 1] - p[i]) / hi - hi * (2.0 * m[i] + m[i + 1]) / 6.0,
                0.5 * m[i],
                (m[i + 1] - m[i]) / (6.0 * hi),
            ]
        };
        let segments: Vec<Segment> =
            (0..n - 1).map(|i| Segment { h: h[i], cx: coeffs(&xs, &mx, i), cy: coeffs(&ys, &my, i) }).collect();

        // Reject (near) cusps: the tangent direction would be undefined.
        const MIN_PARAM_SPEED: f64 = 1e-6; // |dr/du|, dimensionless (chord parameter)
        const PROBES: usize = 256;
        for (i, seg) in segments.iter().enumerate() {
            for k in 0..=PROBES {
                let tau = seg.h * k as f64 / PROBES as f64;
                let sp = seg.speed(tau);
                if sp.is_nan() || sp < MIN_PARAM_SPEED {
                    return Err(format!(
                        "the spline tangent vanishes between waypoints {} and {} (the path doubles back on itself); add or move waypoints",
                        i + 1,
                        i + 2
                    ));
                }
            }
        }

        // Adaptive arc-length table.
        let mut cells: Vec<Cell> = Vec::new();
        let mut knot_s = Vec::with_capacity(n);
        let mut s = 0.0;
        let mut theta = segments[0].raw_heading(0.0);
        let theta_start = theta;
        knot_s.push(0.0);
        const INITIAL_CELLS: usize = 4;
        const MAX_HEADING_STEP: f64 = 0.5; // rad, between start, middle and end of a cell
        for (i, seg) in segments.iter().enumerate() {
            let min_width = seg.h * 2f64.powi(-40);
            // Stack of intervals still to process, in reverse order so the
            // cells come out in increasing tau.
            let mut stack: Vec<(f64, f64)> = (0..INITIAL_CELLS)
                .rev()
                .map(|k| {
                    let a = seg.h * k as f64 / INITIAL_CELLS as f64;
                    let b = if k + 1 == INITIAL_CELLS { seg.h } else { seg.h * (k + 1) as f64 / INITIAL_CELLS as f64 };
                    (a, b)
                })
                .collect();
            while let Some((a, b)) = stack.pop() {
                let m = 0.5 * (a + b);
                let whole = seg.arc_length(a, b);
                let halves = seg.arc_length(a, m) + seg.arc_length(m, b);
                let tol = 1e-13_f64.max(1e-15 * whole.abs());
                let (ha, hm, hb) = (seg.raw_heading(a), seg.raw_heading(m), seg.raw_heading(b));
                let smooth_heading = wrap(hm - ha).abs() < MAX_HEADING_STEP && wrap(hb - hm).abs() < MAX_HEADING_STEP;
                if (whole - halves).abs() <= tol && smooth_heading {
                    theta += wrap(ha - theta);
                    cells.push(Cell { seg: i, tau0: a, tau1: b, s0: s, s1: s + whole, theta0: theta });
                    s += whole;
                } else if b - a < min_width {
                    return Err(format!(
                        "cannot resolve the arc length of the spline between waypoints {} and {} (nearly a cusp); add or move waypoints",
                        i + 1,
                        i + 2
                    ));
                } else {
                    stack.push((m, b));
                    stack.push((a, m));
                }
            }
            knot_s.push(s);
        }
        let last = *segments.last().unwrap();
        let cell = *cells.last().unwrap();
        let theta_end = cell.theta0 + wrap(last.raw_heading(last.h) - cell.theta0);
        let length = s;
        if !(length.is_finite() && length > 0.0) {
            return Err(format!("the path length is not a positive finite number ({length})"));
        }
        Ok(WaypointPath {
            points: points.to_vec(),
            cruise_speed,
            accel,
            segments,
            cells,
            knot_s,
            theta_start,
            theta_end,
            profile: SpeedProfile::new(length, cruise_speed, accel),
        })
    }

    /// Parses `"x1,y1; x2,y2; ..."`: pairs separated by `;` or newlines,
    /// the two coordinates of a pair by `,` or whitespace; blank pairs and
    /// surrounding spaces are ignored. Then as [`WaypointPath::new`].
    pub fn parse(text: &str, cruise_speed: f64, accel: f64) -> Result<Self, String> {
        Self::new(&parse_points(text)?, cruise_speed, accel)
    }

    /// The reference at time `t` (see the type's documentation for `t <= 0`
    /// and `t >= duration()`). Allocation-free; O(log n) lookup.
    pub fn sample(&self, t: f64) -> RefSample {
        if t.is_nan() {
            return RefSample::nan();
        }
        let (s, v, v_dot) = self.profile.eval(t);
        let g = self.geometry_at(s);
        RefSample {
            x: g.x,
            y: g.y,
            theta: g.theta,
            v,
            omega: v * g.kappa,
            v_dot,
            omega_dot: v_dot * g.kappa + v * v * g.dkappa_ds,
        }
    }

    /// Geometry at arc length `s` (clamped to `[0, length()]`; NaN gives NaN).
    pub fn geometry_at(&self, s: f64) -> PathPoint {
        if s.is_nan() {
            return PathPoint { x: f64::NAN, y: f64::NAN, theta: f64::NAN, kappa: f64::NAN, dkappa_ds: f64::NAN };
        }
        let length = self.profile.length;
        if s >= length {
            let seg = self.segments.last().unwrap();
            let (x, y) = *self.points.last().unwrap();
            let (kappa, dkappa_ds) = curvature(&seg.derivs(seg.h));
            return PathPoint { x, y, theta: self.theta_end, kappa, dkappa_ds };
        }
        if s <= 0.0 {
            let seg = &self.segments[0];
            let (x, y) = self.points[0];
            let (kappa, dkappa_ds) = curvature(&seg.derivs(0.0));
            return PathPoint { x, y, theta: self.theta_start, kappa, dkappa_ds };
        }
        // Binary search for the cell containing s.
        let idx = self.cells.partition_point(|c| c.s0 <= s).saturating_sub(1);
        let cell = &self.cells[idx];
        let seg = &self.segments[cell.seg];
        let tau = invert_arc_length(seg, cell, s - cell.s0);
        let d = seg.derivs(tau);
        let (kappa, dkappa_ds) = curvature(&d);
        let theta = cell.theta0 + wrap(d.y1.atan2(d.x1) - cell.theta0);
        PathPoint { x: d.x, y: d.y, theta, kappa, dkappa_ds }
    }

    /// Total arc length, m.
    pub fn length(&self) -> f64 {
        self.profile.length
    }

    /// Time to reach the last point, s.
    pub fn duration(&self) -> f64 {
        self.profile.t_end
    }

    /// The waypoints, as given.
    pub fn points(&self) -> &[(f64, f64)] {
        &self.points
    }

    /// Arc length at each waypoint (first 0, last `length()`).
    pub fn waypoint_arc_lengths(&self) -> &[f64] {
        &self.knot_s
    }

    /// The first time at which arc length `s` is reached (clamped to the path).
    pub fn time_at_arc_length(&self, s: f64) -> f64 {
        self.profile.time_at(s)
    }

    /// Peak speed actually reached: `cruise_speed`, or `sqrt(accel * length)`
    /// for a path too short to reach it (triangular profile).
    pub fn peak_speed(&self) -> f64 {
        self.profile.v_peak
    }

    /// Times at which the acceleration phase ends and the deceleration phase
    /// begins (equal for a triangular profile); `v_dot` jumps there.
    pub fn profile_switch_times(&self) -> (f64, f64) {
        (self.profile.t1, self.profile.t2)
    }

    pub fn cruise_speed(&self) -> f64 {
        self.cruise_speed
    }

    pub fn accel(&self) -> f64 {
        self.accel
    }
}

impl TryFrom<WaypointPathSpec> for WaypointPath {
    type Error = String;
    fn try_from(spec: WaypointPathSpec) -> Result<Self, String> {
        WaypointPath::new(&spec.points, spec.cruise_speed, spec.accel)
    }
}

impl From<WaypointPath> for WaypointPathSpec {
    fn from(p: WaypointPath) -> Self {
        WaypointPathSpec { points: p.points, cruise_speed: p.cruise_speed, accel: p.accel }
    }
}

/// `(kappa, dkappa/ds)` from the parameter derivatives.
#[inline]
fn curvature(d: &Derivs) -> (f64, f64) {
    let q = d.x1 * d.x1 + d.y1 * d.y1;
    if q.is_nan() || q <= 0.0 {
        return (0.0, 0.0);
    }
    let sp = q.sqrt();
    let num = d.x1 * d.y2 - d.y1 * d.x2;
    let num1 = d.x1 * d.y3 - d.y1 * d.x3;
    let dot = d.x1 * d.x2 + d.y1 * d.y2;
    let q15 = q * sp;
    let kappa = num / q15;
    let dkappa_dtau = num1 / q15 - 3.0 * num * dot / (q15 * q);
    (kappa, dkappa_dtau / sp)
}

/// Parameter `tau` in `[cell.tau0, cell.tau1]` at arc length `ds` from the
/// cell start: Newton on `L(tau0, tau) - ds` with bisection safeguard.
#[inline]
fn invert_arc_length(seg: &Segment, cell: &Cell, ds: f64) -> f64 {
    let (mut lo, mut hi) = (cell.tau0, cell.tau1);
    let cell_len = cell.s1 - cell.s0;
    if ds <= 0.0 {
        return lo;
    }
    if ds >= cell_len {
        return hi;
    }
    let mut tau = lo + (hi - lo) * (ds / cell_len);
    for _ in 0..60 {
        let f = seg.arc_length(cell.tau0, tau) - ds;
        if f == 0.0 {
            break;
        }
        if f > 0.0 {
            hi = tau;
        } else {
            lo = tau;
        }
        let newton = tau - f / seg.speed(tau);
        // Newton converges quadratically: once the step is this small the
        // error after taking it is far below rounding.
        if (newton - tau).abs() <= 1e-10 * (1.0 + tau.abs()) {
            tau = newton.clamp(cell.tau0, cell.tau1);
            break;
        }
        tau = if newton > lo && newton < hi { newton } else { 0.5 * (lo + hi) };
        if hi - lo <= 1e-15 * (1.0 + tau.abs()) {
            break;
        }
    }
    tau
}

/// Parses waypoint text into pairs (see [`WaypointPath::parse`]).
pub fn parse_points(text: &str) -> Result<Vec<(f64, f64)>, String> {
    let mut out = Vec::new();
    for raw in text.split([';', '\n']) {
        let pair = raw.trim();
        if pair.is_empty() {
            continue;
        }
        let k = out.len() + 1;
        let tokens: Vec<&str> = if pair.contains(',') {
            pair.split(',').map(str::trim).collect()
        } else {
            pair.split_whitespace().collect()
        };
        if tokens.len() != 2 {
            return Err(format!(
                "waypoint pair {k} ('{pair}'): expected 2 coordinates 'x,y' or 'x y', found {}",
                tokens.len()
            ));
        }
        let mut xy = [0.0; 2];
        for (c, (tok, name)) in tokens.iter().zip(["x", "y"]).enumerate() {
            if tok.is_empty() {
                return Err(format!("waypoint pair {k} ('{pair}'): the {name} coordinate is empty"));
            }
            let val: f64 = tok.parse().map_err(|_| {
                format!("waypoint pair {k} ('{pair}'): cannot parse the {name} coordinate '{tok}' as a number")
            })?;
            if !val.is_finite() {
                return Err(format!("waypoint pair {k} ('{pair}'): the {name} coordinate '{tok}' is not finite"));
            }
            xy[c] = val;
        }
        out.push((xy[0], xy[1]));
    }
    Ok(out)
}

// ---------------------------------------------------------------------------
// Tests
// ---------------------------------------------------------------------------

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f64, b: f64, tol: f64) -> bool {
        (a - b).abs() <= tol
    }

    // ----- quadrature -----

    #[test]
    fn reference_gauss_legendre_is_exact_to_degree_31() {
        let (xs, ws) = gauss_legendre();
        for deg in 0..=31 {
            let num: f64 = xs.iter().zip(ws).map(|(x, w)| w * x.powi(deg)).sum();
            let exact = if deg % 2 == 1 { 0.0 } else { 2.0 / (deg as f64 + 1.0) };
            assert!(close(num, exact, 1e-14), "degree {deg}: {num} vs {exact}");
        }
    }

    // ----- Circle -----

    #[test]
    fn reference_sinc_is_accurate_across_the_series_switch() {
        for &u in &[0.0, 1e-300, 1e-12, 1e-6, 3e-5, 9.999e-5, 1e-4, 1.0001e-4, 1e-3, 0.5, 3.0, -2e-5, -7.0] {
            let want = if u == 0.0 { 1.0 } else { f64::sin(u) / u };
            assert!(close(sinc(u), want, 2e-16), "sinc({u}) = {} vs {want}", sinc(u));
        }
    }

    fn circles() -> Vec<Circle> {
        vec![
            Circle::paper(),
            Circle { x0: 1.0, y0: -2.0, theta0: 0.7, v: 3.0, omega: 0.4 },
            Circle { x0: -5.0, y0: 4.0, theta0: -2.5, v: -2.0, omega: 1.3 },
            Circle { x0: 0.0, y0: 0.0, theta0: 1.0, v: 5.0, omega: 0.0 },
            Circle { x0: 0.0, y0: 0.0, theta0: 1.0, v: 5.0, omega: 1e-12 },
            Circle { x0: 2.0, y0: 3.0, theta0: 3.0, v: 1.0, omega: 1e-5 },
        ]
    }

    #[test]
    fn reference_circle_satisfies_eq35() {
        let h = 1e-5;
        for c in circles() {
            for k in -20..=60 {
                let t = 0.37 * k as f64;
                let (p, m, s) = (c.sample(t + h), c.sample(t - h), c.sample(t));
                let dx = (p.x - m.x) / (2.0 * h);
                let dy = (p.y - m.y) / (2.0 * h);
                let dth = (p.theta - m.theta) / (2.0 * h);
                assert!(close(dx, s.v * s.theta.cos(), 1e-7), "{c:?} t={t}: x' {dx}");
                assert!(close(dy, s.v * s.theta.sin(), 1e-7), "{c:?} t={t}: y' {dy}");
                assert!(close(dth, s.omega, 1e-7), "{c:?} t={t}: theta' {dth}");
                assert_eq!((s.v, s.omega, s.v_dot, s.omega_dot), (c.v, c.omega, 0.0, 0.0));
            }
            let s0 = c.sample(0.0);
            assert_eq!((s0.x, s0.y, s0.theta), (c.x0, c.y0, c.theta0));
        }
    }

    #[test]
    fn reference_circle_zero_omega_is_a_line_and_tiny_omega_agrees() {
        let line = Circle { x0: 1.0, y0: 2.0, theta0: 0.3, v: 4.0, omega: 0.0 };
        let tiny = Circle { omega: 1e-12, ..line.clone() };
        for k in 0..=100 {
            let t = 0.1 * k as f64;
            let a = line.sample(t);
            assert!(close(a.x, 1.0 + 4.0 * t * 0.3f64.cos(), 1e-12));
            assert!(close(a.y, 2.0 + 4.0 * t * 0.3f64.sin(), 1e-12));
            assert_eq!(a.theta, 0.3);
            let b = tiny.sample(t);
            // Exact deviation of the tiny-omega circle from the line is
            // ~ v omega t^2 / 2 <= 2e-10 * ... m here: well below 1e-12 * scale.
            let tol = 1e-12 * (1.0 + 4.0 * t) + 0.5 * 4.0 * 1e-12 * t * t;
            assert!(close(a.x, b.x, tol) && close(a.y, b.y, tol), "t={t}: {a:?} vs {b:?}");
            assert!(close(a.theta, b.theta, 1e-12 * t + 1e-15));
        }
        assert_eq!(line.centre(), None);
        assert!(line.radius().is_infinite());
    }

    #[test]
    fn reference_circle_small_omega_matches_naive_formula() {
        // Away from the cancellation regime the sinc form equals the textbook one.
        for &w in &[1e-3, 0.1, -0.8, 2.0] {
            let c = Circle { x0: 0.5, y0: -0.5, theta0: 0.9, v: 8.0, omega: w };
            for k in 0..50 {
                let t = 0.2 * k as f64;
                let s = c.sample(t);
                let th = c.theta0 + w * t;
                let x = c.x0 + c.v / w * (th.sin() - c.theta0.sin());
                let y = c.y0 - c.v / w * (th.cos() - c.theta0.cos());
                let tol = 1e-12 * (c.v / w).abs().max(1.0) * 10.0;
                assert!(close(s.x, x, tol) && close(s.y, y, tol), "w={w} t={t}");
            }
        }
    }

    #[test]
    fn reference_paper_circle_centre_and_radius() {
        let c = Circle::paper();
        let (cx, cy) = c.centre().unwrap();
        assert!(close(cx, 0.0, 1e-12) && close(cy, -10.0, 1e-12));
        assert!(close(c.radius(), 10.0, 1e-12));
        for k in 0..=1000 {
            let s = c.sample(0.01 * k as f64);
            let r = s.x.hypot(s.y + 10.0);
            assert!(close(r, 10.0, 1e-10), "t={}: r={r}", 0.01 * k as f64);
        }
        // Clockwise: after a quarter period (t = pi/2 / 0.8) the vehicle is at (10, -10).
        let q = c.sample(PI / 2.0 / 0.8);
        assert!(close(q.x, 10.0, 1e-10) && close(q.y, -10.0, 1e-10));
        assert!(close(q.theta, -PI / 2.0, 1e-12));
    }

    // ----- WaypointPath -----

    fn circle_points(r: f64, a0: f64, a1: f64, n: usize) -> Vec<(f64, f64)> {
        (0..n)
            .map(|i| {
                let a = a0 + (a1 - a0) * i as f64 / (n - 1) as f64;
                (r * a.cos(), r * a.sin())
            })
            .collect()
    }

    fn test_paths() -> Vec<(&'static str, WaypointPath)> {
        vec![
            (
                "zigzag",
                WaypointPath::new(&[(0.0, 0.0), (10.0, 5.0), (20.0, -3.0), (25.0, 8.0), (15.0, 20.0)], 3.0, 0.8)
                    .unwrap(),
            ),
            ("two", WaypointPath::new(&[(1.0, 1.0), (-4.0, 6.0)], 2.0, 0.5).unwrap()),
            ("arc", WaypointPath::new(&circle_points(10.0, 0.0, PI, 13), 2.5, 1.0).unwrap()),
            ("loop", WaypointPath::new(&circle_points(5.0, 0.0, 3.0 * PI, 25), 2.0, 1.0).unwrap()),
            ("short", WaypointPath::new(&[(0.0, 0.0), (0.5, 0.2), (1.0, 0.0)], 5.0, 1.0).unwrap()),
            (
                "uneven",
                WaypointPath::new(&[(0.0, 0.0), (0.1, 0.05), (8.0, 1.0), (8.3, 1.2), (30.0, -10.0)], 4.0, 1.5).unwrap(),
            ),
        ]
    }

    #[test]
    fn reference_path_passes_through_waypoints() {
        for (name, p) in test_paths() {
            let ss = p.waypoint_arc_lengths();
            assert_eq!(ss.len(), p.points().len());
            assert_eq!(ss[0], 0.0);
            assert_eq!(*ss.last().unwrap(), p.length());
            for (i, (&s, &(x, y))) in ss.iter().zip(p.points()).enumerate() {
                let g = p.geometry_at(s);
                assert!(close(g.x, x, 1e-9) && close(g.y, y, 1e-9), "{name} waypoint {i}: {g:?} vs ({x},{y})");
                let r = p.sample(p.time_at_arc_length(s));
                assert!(close(r.x, x, 1e-9) && close(r.y, y, 1e-9), "{name} waypoint {i} via time: {r:?}");
            }
        }
    }

    #[test]
    fn reference_path_arc_length_is_accurate() {
        // Independent check: composite 16-node GL with 2000 sub-intervals per segment.
        for (name, p) in test_paths() {
            let mut total = 0.0;
            for (i, seg) in p.segments.iter().enumerate() {
                let m = 2000;
                let mut len = 0.0;
                for k in 0..m {
                    len += seg.arc_length(seg.h * k as f64 / m as f64, seg.h * (k + 1) as f64 / m as f64);
                }
                total += len;
                let table = p.knot_s[i + 1] - p.knot_s[i];
                assert!(close(table, len, 1e-10), "{name} segment {i}: {table} vs {len}");
            }
            assert!(close(p.length(), total, 1e-9), "{name}: {} vs {total}", p.length());
            // Arc length inversion: distance along the curve between nearby
            // samples ~ their chord.
            let n = 2000;
            for k in 0..n {
                let (s0, s1) = (p.length() * k as f64 / n as f64, p.length() * (k + 1) as f64 / n as f64);
                let (a, b) = (p.geometry_at(s0), p.geometry_at(s1));
                let chord = (b.x - a.x).hypot(b.y - a.y);
                let ds = s1 - s0;
                // chord = ds (1 - kappa^2 ds^2 / 24 + ...)
                let kap = a.kappa.abs().max(b.kappa.abs());
                assert!(
                    close(chord, ds, ds * ds * ds * kap * kap / 12.0 + 1e-11),
                    "{name} k={k}: chord {chord} ds {ds}"
                );
            }
        }
        let line = WaypointPath::new(&[(0.0, 0.0), (3.0, 4.0)], 1.0, 1.0).unwrap();
        assert!(close(line.length(), 5.0, 1e-13));
    }

    #[test]
    fn reference_path_position_derivative_is_heading_times_speed() {
        let h = 1e-5;
        for (name, p) in test_paths() {
            let n = 400;
            for k in 0..=n {
                let t = -1.0 + (p.duration() + 2.0) * k as f64 / n as f64;
                // s(t) is only C1 at the profile switches: FD error O(a h) there.
                let (t1, t2) = p.profile_switch_times();
                if [0.0, t1, t2, p.duration()].iter().any(|&tk| (t - tk).abs() <= 2.0 * h) {
                    continue;
                }
                let (a, b, s) = (p.sample(t - h), p.sample(t + h), p.sample(t));
                let dx = (b.x - a.x) / (2.0 * h);
                let dy = (b.y - a.y) / (2.0 * h);
                let tol = 1e-6 * (1.0 + s.v);
                assert!(close(dx, s.v * s.theta.cos(), tol), "{name} t={t}: x' {dx} vs {}", s.v * s.theta.cos());
                assert!(close(dy, s.v * s.theta.sin(), tol), "{name} t={t}: y' {dy} vs {}", s.v * s.theta.sin());
            }
        }
    }

    #[test]
    fn reference_path_rates_match_finite_differences() {
        let h = 1e-5;
        for (name, p) in test_paths() {
            let (t1, t2) = p.profile_switch_times();
            let kinks = [0.0, t1, t2, p.duration()];
            let ss = p.waypoint_arc_lengths();
            let n = 500;
            let mut checked = 0;
            for k in 0..=n {
                let t = -1.0 + (p.duration() + 2.0) * k as f64 / n as f64;
                let (a, b, s) = (p.sample(t - h), p.sample(t + h), p.sample(t));
                let tol = 1e-5 * (1.0 + s.omega.abs() + s.v);
                // theta is C1 in t everywhere.
                let dth = (b.theta - a.theta) / (2.0 * h);
                assert!(close(dth, s.omega, tol), "{name} t={t}: theta' {dth} vs omega {}", s.omega);
                if kinks.iter().any(|&tk| (t - tk).abs() <= 2.0 * h) {
                    continue;
                }
                let dv = (b.v - a.v) / (2.0 * h);
                assert!(close(dv, s.v_dot, 1e-6), "{name} t={t}: v' {dv} vs {}", s.v_dot);
                // dkappa/ds jumps at interior waypoints (C2 spline).
                let (sa, sb) = (p.profile.eval(t - h).0, p.profile.eval(t + h).0);
                if ss.iter().any(|&sk| sa - 1e-9 <= sk && sk <= sb + 1e-9) {
                    continue;
                }
                let dw = (b.omega - a.omega) / (2.0 * h);
                assert!(close(dw, s.omega_dot, tol), "{name} t={t}: omega' {dw} vs {}", s.omega_dot);
                checked += 1;
            }
            assert!(checked > n / 3, "{name}: only {checked} points checked");
        }
    }

    #[test]
    fn reference_path_spline_through_circle_points() {
        // (radius, angle span, points, length rel tol, curvature rel tol)
        let cases = [
            // Measured: 1.2e-4 / 2.0e-2 (coarse: natural end conditions reach the middle).
            (10.0, PI / 2.0, 10, 3e-4, 4e-2),
            (10.0, PI / 2.0, 20, 3e-5, 1.5e-3),
            (10.0, PI, 25, 5e-5, 3e-3),
            (3.0, 1.5 * PI, 40, 3e-5, 3e-3),
            (100.0, PI / 3.0, 20, 1.5e-5, 1e-3),
        ];
        for &(r, span, n, ltol, ktol) in &cases {
            let pts = circle_points(r, 0.3, 0.3 + span, n);
            let p = WaypointPath::new(&pts, 1.0, 1.0).unwrap();
            let exact = r * span;
            assert!(((p.length() - exact) / exact).abs() < ltol, "R={r} span={span}: {} vs {exact}", p.length());
            // Middle third: curvature ~ 1/R (counter-clockwise, positive).
            for k in 0..=20 {
                let s = p.length() * (1.0 / 3.0 + k as f64 / 60.0);
                let g = p.geometry_at(s);
                assert!(((g.kappa * r) - 1.0).abs() < ktol, "R={r} span={span} s={s}: kappa {}", g.kappa);
                assert!(close(g.x.hypot(g.y), r, r * ktol));
            }
        }
    }

    #[test]
    fn reference_path_two_points_is_a_straight_segment() {
        let cases = [
            ((0.0, 0.0), (3.0, 4.0)),
            ((1.0, 1.0), (-4.0, 6.0)),
            ((2.0, 0.0), (-5.0, -1e-3)),
            ((0.0, 0.0), (0.0, -2.0)),
        ];
        for &(a, b) in &cases {
            let p = WaypointPath::new(&[a, b], 1.5, 0.7).unwrap();
            let heading = (b.1 - a.1).atan2(b.0 - a.0);
            let len = (b.0 - a.0).hypot(b.1 - a.1);
            assert!(close(p.length(), len, 1e-12));
            for k in 0..=50 {
                let t = p.duration() * k as f64 / 50.0;
                let s = p.sample(t);
                assert!(close(s.theta, heading, 1e-12), "{a:?}->{b:?}: theta {}", s.theta);
                assert_eq!((s.omega, s.omega_dot), (0.0, 0.0));
                // On the segment.
                let cross = (s.x - a.0) * (b.1 - a.1) - (s.y - a.1) * (b.0 - a.0);
                assert!(close(cross / len, 0.0, 1e-12));
                let g = p.geometry_at(len * k as f64 / 50.0);
                assert_eq!(g.kappa, 0.0);
            }
        }
    }

    #[test]
    fn reference_path_loop_heading_is_unwrapped() {
        // (turns, counter-clockwise?)
        for &(turns, ccw) in &[(1.5, true), (2.25, false), (1.0, true)] {
            let span = 2.0 * PI * turns * if ccw { 1.0 } else { -1.0 };
            let n = (24.0 * turns) as usize + 1;
            let pts = circle_points(5.0, 0.0, span, n);
            let p = WaypointPath::new(&pts, 2.0, 1.0).unwrap();
            let th0 = p.sample(0.0).theta;
            let th1 = p.sample(p.duration()).theta;
            // The natural end conditions bend the end tangents a little.
            assert!(close(th1 - th0, span, 0.25), "turns={turns}: heading grows by {}", th1 - th0);
            // Between interior waypoints the tangent follows the circle's.
            let ss = p.waypoint_arc_lengths();
            let (i, j) = (6, n - 7);
            let dth = p.geometry_at(ss[j]).theta - p.geometry_at(ss[i]).theta;
            let want = span * (j - i) as f64 / (n - 1) as f64;
            assert!(close(dth, want, 1e-3), "turns={turns}: interior heading change {dth} vs {want}");
            // Continuous and monotone along the path.
            let mut prev = th0;
            for k in 1..=2000 {
                let th = p.geometry_at(p.length() * k as f64 / 2000.0).theta;
                let d = th - prev;
                assert!(d.abs() < 0.05, "jump {d} at k={k}");
                assert!(if ccw { d > -1e-9 } else { d < 1e-9 }, "non-monotone at k={k}");
                prev = th;
            }
            // Pure function of t: sampling out of order gives the same answer.
            let t = 0.7 * p.duration();
            let a = p.sample(t);
            let _ = p.sample(0.1);
            let _ = p.sample(p.duration());
            assert_eq!(a, p.sample(t));
        }
    }

    #[test]
    fn reference_path_stops_exactly_at_the_end() {
        for (name, p) in test_paths() {
            let (xe, ye) = *p.points().last().unwrap();
            for &dt in &[0.0, 1e-9, 1.0, 1e6] {
                let s = p.sample(p.duration() + dt);
                assert_eq!((s.x, s.y), (xe, ye), "{name}");
                assert_eq!((s.v, s.omega, s.v_dot, s.omega_dot), (0.0, 0.0, 0.0, 0.0), "{name}");
            }
            let s = p.sample(f64::INFINITY);
            assert_eq!((s.x, s.y, s.v), (xe, ye, 0.0));
            // Just before the end: slow, close, decelerating.
            let e = 1e-3;
            let s = p.sample(p.duration() - e);
            assert!(close(s.v, p.accel() * e, 1e-9), "{name}: v {}", s.v);
            assert_eq!(s.v_dot, -p.accel());
            assert!((s.x - xe).hypot(s.y - ye) <= 0.5 * p.accel() * e * e * (1.0 + 1e-6));
            // Heading continuous into the stand-still.
            assert!(close(s.theta, p.sample(p.duration()).theta, 1e-3));
            // Before start: at rest at the first point.
            let (x0, y0) = p.points()[0];
            for &t in &[0.0, -1.0, f64::NEG_INFINITY] {
                let s = p.sample(t);
                assert_eq!((s.x, s.y, s.v, s.omega, s.v_dot, s.omega_dot), (x0, y0, 0.0, 0.0, 0.0, 0.0));
            }
            assert!(p.sample(f64::NAN).x.is_nan());
        }
    }

    #[test]
    fn reference_path_speed_profiles() {
        // (points, cruise, accel, triangular?)
        type Case<'a> = (&'a [(f64, f64)], f64, f64, bool);
        let cases: [Case; 4] = [
            (&[(0.0, 0.0), (100.0, 0.0)], 5.0, 1.0, false),
            (&[(0.0, 0.0), (10.0, 0.0)], 5.0, 1.0, true),
            (&[(0.0, 0.0), (1.0, 0.0)], 10.0, 1.0, true),
            (&[(0.0, 0.0), (25.0, 0.0)], 5.0, 1.0, false), // exactly reaches cruise
        ];
        for &(pts, vc, a, tri) in &cases {
            let p = WaypointPath::new(pts, vc, a).unwrap();
            let l = p.length();
            let (t1, t2) = p.profile_switch_times();
            if tri {
                let vp = (a * l).sqrt();
                assert!(vp < vc);
                assert!(close(p.peak_speed(), vp, 1e-12));
                assert!(close(p.duration(), 2.0 * (l / a).sqrt(), 1e-12));
                assert_eq!(t1, t2);
                assert!(close(p.sample(p.duration() / 2.0).v, vp, 1e-9));
            } else {
                assert_eq!(p.peak_speed(), vc);
                assert!(close(p.duration(), l / vc + vc / a, 1e-12));
                assert!(close(p.sample(0.5 * (t1 + t2)).v, vc, 1e-12));
            }
            let mut vmax: f64 = 0.0;
            let n = 10000;
            for k in 0..=n {
                let t = p.duration() * k as f64 / n as f64;
                let s = p.sample(t);
                vmax = vmax.max(s.v);
                assert!(s.v >= 0.0 && s.v <= vc * (1.0 + 1e-12));
                assert!(s.v_dot.abs() <= a);
                // Arc length covered: x on a straight line along +x.
                let (sx, _, _) = p.profile.eval(t);
                assert!(close(s.x, sx, 1e-9));
                assert!(close(p.time_at_arc_length(sx), t, 1e-6), "time_at inverse at t={t}");
            }
            assert!(close(vmax, p.peak_speed(), 1e-3 * vc));
            assert!(close(p.sample(t1 * 0.5).v, a * t1 * 0.5, 1e-12));
        }
    }

    #[test]
    fn reference_path_validation_errors() {
        let ok = [(0.0, 0.0), (1.0, 0.0)];
        type Case = (Vec<(f64, f64)>, f64, f64, &'static str);
        let cases: Vec<Case> = vec![
            (vec![], 1.0, 1.0, "at least 2 points"),
            (vec![(1.0, 2.0)], 1.0, 1.0, "at least 2 points"),
            (vec![(0.0, 0.0), (f64::NAN, 1.0)], 1.0, 1.0, "non-finite"),
            (vec![(0.0, 0.0), (1.0, f64::INFINITY)], 1.0, 1.0, "non-finite"),
            (vec![(0.0, 0.0), (1.0, 1.0), (1.0, 1.0)], 1.0, 1.0, "waypoints 2"),
            (vec![(0.0, 0.0), (1.0, 1.0), (1.0, 1.0 + 1e-7)], 1.0, 1.0, "apart"),
            (vec![(0.0, 0.0), (1.0, 0.0), (0.0, 0.0)], 1.0, 1.0, "doubles back"),
            (vec![(-1e308, 0.0), (1e308, 0.0)], 1.0, 1.0, "finite"),
            (ok.to_vec(), 0.0, 1.0, "cruise_speed"),
            (ok.to_vec(), -1.0, 1.0, "cruise_speed"),
            (ok.to_vec(), f64::NAN, 1.0, "cruise_speed"),
            (ok.to_vec(), f64::INFINITY, 1.0, "cruise_speed"),
            (ok.to_vec(), 1.0, 0.0, "accel"),
            (ok.to_vec(), 1.0, -2.0, "accel"),
            (ok.to_vec(), 1.0, f64::NAN, "accel"),
        ];
        for (pts, vc, a, msg) in cases {
            match WaypointPath::new(&pts, vc, a) {
                Ok(_) => panic!("{pts:?} {vc} {a}: accepted"),
                Err(e) => assert!(e.contains(msg), "{pts:?}: error '{e}' lacks '{msg}'"),
            }
        }
        // Points exactly 1e-6 apart are fine; non-consecutive duplicates too.
        assert!(WaypointPath::new(&[(0.0, 0.0), (1e-6, 0.0)], 1.0, 1.0).is_ok());
        assert!(WaypointPath::new(&[(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0), (0.0, 0.0), (1.0, 0.0)], 1.0, 1.0)
            .is_ok());
    }

    #[test]
    fn reference_parse_round_trip_and_formats() {
        let pts = vec![(0.0, 0.0), (1.25, -3.5), (1e-3, 7.0 / 3.0), (-42.0, 0.1 + 0.2), (5e10, -1e-10)];
        let text = pts.iter().map(|(x, y)| format!("{x},{y}")).collect::<Vec<_>>().join("; ");
        let p = WaypointPath::parse(&text, 2.0, 1.0).unwrap();
        assert_eq!(p.points(), &pts[..]);
        assert_eq!(p, WaypointPath::new(&pts, 2.0, 1.0).unwrap());
        let cases: [(&str, &[(f64, f64)]); 6] = [
            ("0,0;1,1", &[(0.0, 0.0), (1.0, 1.0)]),
            ("  0 , 0 ;  1 ,  1  ;", &[(0.0, 0.0), (1.0, 1.0)]),
            ("0 0\n1 1\n\n  2\t3  \n", &[(0.0, 0.0), (1.0, 1.0), (2.0, 3.0)]),
            ("0,0\r\n1.5e1, -2\r\n", &[(0.0, 0.0), (15.0, -2.0)]),
            (";;0 0;\n;1 1;;\n", &[(0.0, 0.0), (1.0, 1.0)]),
            ("-1,+2\n3 4; 5,6", &[(-1.0, 2.0), (3.0, 4.0), (5.0, 6.0)]),
        ];
        for (text, want) in cases {
            assert_eq!(parse_points(text).unwrap(), want, "{text:?}");
            assert_eq!(WaypointPath::parse(text, 1.0, 1.0).unwrap().points(), want);
        }
        // Serde form is the spec; rebuilding from it gives an equal path.
        let spec: WaypointPathSpec = p.clone().into();
        assert_eq!(WaypointPath::try_from(spec).unwrap(), p);
        let bad = WaypointPathSpec { points: vec![(0.0, 0.0)], cruise_speed: 1.0, accel: 1.0 };
        assert!(WaypointPath::try_from(bad).is_err());
    }

    #[test]
    fn reference_parse_errors() {
        let cases = [
            ("0,0; a,1", "pair 2", "'a'"),
            ("0,0; 1,b", "pair 2", "y coordinate 'b'"),
            ("0,0; 1", "pair 2", "found 1"),
            ("0,0,0; 1,1", "pair 1", "found 3"),
            ("0 0 0\n1 1", "pair 1", "found 3"),
            ("0,0; ,1", "pair 2", "x coordinate is empty"),
            ("0,0\n1,", "pair 2", "y coordinate is empty"),
            ("0,0; 1;2", "pair 2", "found 1"),
            ("0,0; inf,1", "pair 2", "not finite"),
            ("0,0; 1,NaN", "pair 2", "not finite"),
            ("0,0; 1,2; 3x,4", "pair 3", "'3x'"),
            ("", "at least 2 points", ""),
            ("  \n ; \n", "at least 2 points", ""),
            ("3,4", "at least 2 points", ""),
            ("1,1; 1,1", "waypoints 1", "apart"),
        ];
        for (text, m1, m2) in cases {
            match WaypointPath::parse(text, 1.0, 1.0) {
                Ok(_) => panic!("{text:?} accepted"),
                Err(e) => assert!(e.contains(m1) && e.contains(m2), "{text:?}: '{e}' lacks '{m1}'/'{m2}'"),
            }
        }
        assert!(WaypointPath::parse("0,0;1,1", 0.0, 1.0).unwrap_err().contains("cruise_speed"));
    }

    // ----- performance -----

    mod alloc_count {
        use std::alloc::{GlobalAlloc, Layout, System};
        use std::cell::Cell;

        pub struct Counting;
        std::thread_local! {
            pub static COUNT: Cell<usize> = const { Cell::new(0) };
        }
        unsafe impl GlobalAlloc for Counting {
            unsafe fn alloc(&self, l: Layout) -> *mut u8 {
                let _ = COUNT.try_with(|c| c.set(c.get() + 1));
                System.alloc(l)
            }
            unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
                System.dealloc(p, l)
            }
            unsafe fn realloc(&self, p: *mut u8, l: Layout, n: usize) -> *mut u8 {
                let _ = COUNT.try_with(|c| c.set(c.get() + 1));
                System.realloc(p, l, n)
            }
        }
        #[global_allocator]
        static GLOBAL: Counting = Counting;

        pub fn count() -> usize {
            COUNT.with(|c| c.get())
        }
    }

    #[test]
    fn reference_sample_is_cheap_and_allocation_free() {
        let pts: Vec<(f64, f64)> = (0..2000)
            .map(|i| {
                let u = i as f64 * 0.5;
                (u * 3.0, 10.0 * (0.3 * u).sin())
            })
            .collect();
        let p = WaypointPath::new(&pts, 5.0, 1.0).unwrap();
        let c = Circle::paper();
        let _ = p.sample(1.0); // initialise the quadrature table
        let n = 100_000;
        let before = alloc_count::count();
        let start = std::time::Instant::now();
        let mut acc = 0.0;
        for k in 0..n {
            let t = p.duration() * (k as f64 * 0.618_033_988_749).fract();
            let s = p.sample(t);
            acc += s.x + s.omega_dot + c.sample(t).y;
        }
        let per = start.elapsed().as_secs_f64() / n as f64;
        let allocs = alloc_count::count() - before;
        assert!(acc.is_finite());
        assert_eq!(allocs, 0, "sample allocated {allocs} times");
        // One control step is 1 ms; a sample must take a tiny fraction of it.
        assert!(per < 20e-6, "sample takes {:.2} us", per * 1e6);
        eprintln!("WaypointPath::sample + Circle::sample: {:.3} us, {} cells", per * 1e6, p.cells.len());
    }
}
