//! A path of straight segments between waypoints, joined at each interior waypoint by a corner
//! whose curvature rises and falls smoothly, driven from rest to rest.
//!
//! A drill rig trams along straight lines joined by turns. Each corner replaces the vertex of
//! the polygon by a curve tangent to both edges, with the curvature profile
//! `kappa(sigma) = kappa_m sin^2(pi sigma / L)` over its length `L`: zero at both ends (so the
//! curvature is continuous where the corner meets the straight edges, and so is its derivative:
//! the reference yaw acceleration `omega_r'` of eq. 39 never jumps), largest, `1 / turn_radius`,
//! at the apex. The heading turns by `kappa_m L / 2 = Delta`, the corner's deflection, which
//! fixes `L = 2 |Delta| turn_radius`. The curve is symmetric about the vertex's bisector and lies
//! inside the angle the two edges make: the path never leaves the polygon's corridor, never
//! overshoots between collinear waypoints, and passes the interior waypoints on the inside of
//! each turn.

use super::parse::parse_points;
use super::profile::SpeedProfile;
use super::quadrature::gauss_legendre;
use super::RefSample;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// Geometry of the path at one arc length.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct PathPoint {
    pub x: f64,
    pub y: f64,
    /// Unwrapped tangent heading, rad.
    pub theta: f64,
    /// Signed curvature, 1/m (> 0 turning counter-clockwise).
    pub kappa: f64,
    /// d kappa / d s, 1/m^2 (continuous along the whole path).
    pub dkappa_ds: f64,
}

/// The serialised form of a [`WaypointPath`]: its construction inputs
/// (deserialisation rebuilds and re-validates the path).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct WaypointPathSpec {
    pub points: Vec<(f64, f64)>,
    pub cruise_speed: f64,
    pub accel: f64,
    pub turn_radius: f64,
}

/// Minimum distance between consecutive waypoints, m.
pub const MIN_WAYPOINT_SPACING: f64 = 1e-6;

/// Smallest radius of curvature of the corners by default, m.
pub const DEFAULT_TURN_RADIUS: f64 = 2.5;

/// Largest deflection at a waypoint, rad (170 deg): a sharper turn doubles back on the edge it
/// came along, and its corner would reach arbitrarily far from the vertex.
pub const MAX_DEFLECTION: f64 = 170.0 * PI / 180.0;

/// Sub-intervals of a corner at whose ends the position is tabulated.
const CORNER_NODES: usize = 16;

/// A corner: deflection `turn` (rad, > 0 counter-clockwise) over the length `length`, starting at
/// arc length `s0`, at `(x0, y0)` with heading `theta0`.
#[derive(Clone, Debug, PartialEq)]
struct Corner {
    s0: f64,
    length: f64,
    theta0: f64,
    turn: f64,
    /// Position at the `CORNER_NODES + 1` equally spaced nodes, the first the corner's start.
    nodes: Vec<(f64, f64)>,
}

impl Corner {
    /// Peak curvature `kappa_m`, 1/m (signed).
    fn kappa_m(&self) -> f64 {
        2.0 * self.turn / self.length
    }

    /// Heading at `sigma` into the corner.
    fn theta(&self, sigma: f64) -> f64 {
        let l = self.length;
        self.theta0 + self.kappa_m() * (sigma / 2.0 - l / (4.0 * PI) * (2.0 * PI * sigma / l).sin())
    }

    /// `(kappa, dkappa/ds)` at `sigma`.
    fn curvature(&self, sigma: f64) -> (f64, f64) {
        let (k, u) = (self.kappa_m(), PI * sigma / self.length);
        (k * u.sin().powi(2), k * PI / self.length * (2.0 * u).sin())
    }

    /// Displacement from `sigma = a` to `sigma = b` (16-point Gauss-Legendre: the integrand turns
    /// by at most `2 |turn| / CORNER_NODES` over an interval, far inside the rule's reach).
    fn displacement(&self, a: f64, b: f64) -> (f64, f64) {
        let (xs, ws) = gauss_legendre();
        let (mid, half) = ((a + b) / 2.0, (b - a) / 2.0);
        xs.iter().zip(ws).fold((0.0, 0.0), |(dx, dy), (x, w)| {
            let (s, c) = self.theta(mid + half * x).sin_cos();
            (dx + w * half * c, dy + w * half * s)
        })
    }

    fn new(s0: f64, start: (f64, f64), theta0: f64, turn: f64, turn_radius: f64) -> Corner {
        let length = 2.0 * turn.abs() * turn_radius;
        let mut corner = Corner { s0, length, theta0, turn, nodes: Vec::with_capacity(CORNER_NODES + 1) };
        let step = length / CORNER_NODES as f64;
        let mut p = start;
        corner.nodes.push(p);
        for k in 0..CORNER_NODES {
            let (dx, dy) = corner.displacement(k as f64 * step, (k + 1) as f64 * step);
            p = (p.0 + dx, p.1 + dy);
            corner.nodes.push(p);
        }
        corner
    }

    /// Distance from the corner's ends to the vertex it replaces, m: the corner is symmetric, so
    /// its chord `D` and the two edges of length `d` from the vertex close a triangle,
    /// `D . t_in = d (1 + cos(turn))` with `t_in` the incoming direction.
    fn setback(turn: f64, turn_radius: f64) -> f64 {
        let probe = Corner::new(0.0, (0.0, 0.0), 0.0, turn, turn_radius);
        probe.nodes[CORNER_NODES].0 / (1.0 + turn.cos())
    }

    fn point(&self, sigma: f64) -> PathPoint {
        let step = self.length / CORNER_NODES as f64;
        let k = ((sigma / step) as usize).min(CORNER_NODES - 1);
        let (x0, y0) = self.nodes[k];
        let (dx, dy) = self.displacement(k as f64 * step, sigma);
        let (kappa, dkappa_ds) = self.curvature(sigma);
        PathPoint { x: x0 + dx, y: y0 + dy, theta: self.theta(sigma), kappa, dkappa_ds }
    }
}

/// A straight piece from `(x0, y0)` with heading `theta` (unwrapped), starting at arc length `s0`.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Line {
    s0: f64,
    x0: f64,
    y0: f64,
    theta: f64,
}

#[derive(Clone, Debug, PartialEq)]
enum Piece {
    Line(Line),
    Corner(Corner),
}

impl Piece {
    fn s0(&self) -> f64 {
        match self {
            Piece::Line(l) => l.s0,
            Piece::Corner(c) => c.s0,
        }
    }

    fn point(&self, s: f64) -> PathPoint {
        match self {
            Piece::Line(l) => {
                let (sn, cs) = l.theta.sin_cos();
                let d = s - l.s0;
                PathPoint { x: l.x0 + d * cs, y: l.y0 + d * sn, theta: l.theta, kappa: 0.0, dkappa_ds: 0.0 }
            }
            Piece::Corner(c) => c.point(s - c.s0),
        }
    }
}

/// Straight segments between waypoints joined by smooth corners (see the module documentation),
/// driven from rest at the first waypoint to rest at the last one with a trapezoidal speed
/// profile along the arc length.
///
/// Time: `t <= 0` stands at the first point (heading of the first edge, all rates 0);
/// `0 < t < duration()` moves; `t >= duration()` stands at the last point (heading of the last
/// edge, all rates 0). A NaN `t` gives an all-NaN sample.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "WaypointPathSpec", into = "WaypointPathSpec")]
pub struct WaypointPath {
    points: Vec<(f64, f64)>,
    cruise_speed: f64,
    accel: f64,
    turn_radius: f64,
    pieces: Vec<Piece>,
    theta_end: f64,
    profile: SpeedProfile,
}

/// Wrap an angle difference to (-pi, pi].
#[inline]
fn wrap(d: f64) -> f64 {
    d - 2.0 * PI * (d / (2.0 * PI)).round()
}

/// Checks the construction inputs; returns the edges' lengths.
fn validate(points: &[(f64, f64)], cruise_speed: f64, accel: f64, turn_radius: f64) -> Result<Vec<f64>, String> {
    if !(cruise_speed.is_finite() && cruise_speed > 0.0) {
        return Err(format!("cruise_speed must be finite and > 0, got {cruise_speed}"));
    }
    if !(accel.is_finite() && accel > 0.0) {
        return Err(format!("accel must be finite and > 0, got {accel}"));
    }
    if !(turn_radius.is_finite() && turn_radius > 0.0) {
        return Err(format!("turn_radius must be finite and > 0, got {turn_radius}"));
    }
    if points.len() < 2 {
        return Err(format!("a waypoint path needs at least 2 points, got {}", points.len()));
    }
    for (i, &(x, y)) in points.iter().enumerate() {
        if !(x.is_finite() && y.is_finite()) {
            return Err(format!("waypoint {} ({x}, {y}) has a non-finite coordinate", i + 1));
        }
    }
    points
        .windows(2)
        .enumerate()
        .map(|(i, w)| {
            let (p, q) = (w[0], w[1]);
            let d = (q.0 - p.0).hypot(q.1 - p.1);
            if d.is_finite() && d >= MIN_WAYPOINT_SPACING {
                Ok(d)
            } else {
                Err(format!(
                    "waypoints {} ({}, {}) and {} ({}, {}) are {d:e} m apart (consecutive points must be at least \
                     {MIN_WAYPOINT_SPACING:e} m apart and the distance finite)",
                    i + 1,
                    p.0,
                    p.1,
                    i + 2,
                    q.0,
                    q.1
                ))
            }
        })
        .collect()
}

impl WaypointPath {
    /// Builds the path. Errors (never panics) on: fewer than 2 points, non-finite coordinates,
    /// consecutive points closer than [`MIN_WAYPOINT_SPACING`], non-finite or non-positive
    /// `cruise_speed` / `accel` / `turn_radius`, a waypoint where the path turns by more than
    /// [`MAX_DEFLECTION`] (it doubles back, e.g. `A, B, A`), and an edge too short for the corners
    /// at its two ends at this `turn_radius`.
    pub fn new(points: &[(f64, f64)], cruise_speed: f64, accel: f64, turn_radius: f64) -> Result<Self, String> {
        let lengths = validate(points, cruise_speed, accel, turn_radius)?;
        let heading: Vec<f64> = points.windows(2).map(|w| (w[1].1 - w[0].1).atan2(w[1].0 - w[0].0)).collect();
        // Deflection and setback at each waypoint (none at the two ends).
        let mut turn = vec![0.0; points.len()];
        let mut setback = vec![0.0; points.len()];
        for i in 1..points.len() - 1 {
            turn[i] = wrap(heading[i] - heading[i - 1]);
            if turn[i].abs() > MAX_DEFLECTION {
                return Err(format!(
                    "the path turns by {:.1} deg at waypoint {} ({}, {}): at most {:.0} deg (it doubles back)",
                    turn[i].abs().to_degrees(),
                    i + 1,
                    points[i].0,
                    points[i].1,
                    MAX_DEFLECTION.to_degrees()
                ));
            }
            if turn[i] != 0.0 {
                setback[i] = Corner::setback(turn[i], turn_radius);
            }
        }
        for (k, &len) in lengths.iter().enumerate() {
            let need = setback[k] + setback[k + 1];
            if need > len * (1.0 + 1e-12) {
                return Err(format!(
                    "waypoints {} and {} are {len:.4} m apart, but the turns at their ends need {need:.4} m at \
                     turn_radius {turn_radius} m: move them apart or reduce turn_radius",
                    k + 1,
                    k + 2
                ));
            }
        }
        let (mut pieces, mut s, mut theta) = (Vec::new(), 0.0, heading[0]);
        for (k, &len) in lengths.iter().enumerate() {
            let (sn, cs) = heading[k].sin_cos();
            let start = (points[k].0 + setback[k] * cs, points[k].1 + setback[k] * sn);
            pieces.push(Piece::Line(Line { s0: s, x0: start.0, y0: start.1, theta }));
            s += (len - setback[k] - setback[k + 1]).max(0.0);
            if turn[k + 1] != 0.0 {
                let b = setback[k + 1];
                let entry = (points[k + 1].0 - b * cs, points[k + 1].1 - b * sn);
                let corner = Corner::new(s, entry, theta, turn[k + 1], turn_radius);
                s += corner.length;
                theta += turn[k + 1];
                pieces.push(Piece::Corner(corner));
            }
        }
        Ok(WaypointPath {
            points: points.to_vec(),
            cruise_speed,
            accel,
            turn_radius,
            pieces,
            theta_end: theta,
            profile: SpeedProfile::new(s, cruise_speed, accel),
        })
    }

    /// Parses `"x1,y1; x2,y2; ..."` (pairs separated by `;` or newlines,
    /// coordinates by `,` or whitespace) and builds the path.
    pub fn parse(text: &str, cruise_speed: f64, accel: f64, turn_radius: f64) -> Result<Self, String> {
        WaypointPath::new(&parse_points(text)?, cruise_speed, accel, turn_radius)
    }

    /// The reference at time `t` (see the type's documentation).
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

    /// The reference twist `(v, omega)` at time `t`: [`WaypointPath::sample`]'s, bit for bit,
    /// without the pose (no quadrature: what a look-ahead over the turns ahead needs).
    pub fn twist(&self, t: f64) -> (f64, f64) {
        if t.is_nan() {
            return (f64::NAN, f64::NAN);
        }
        let (s, v, _) = self.profile.eval(t);
        (v, v * self.curvature_at(s))
    }

    /// Curvature at arc length `s`, 1/m: [`WaypointPath::geometry_at`]'s `kappa`.
    fn curvature_at(&self, s: f64) -> f64 {
        if s.is_nan() {
            return f64::NAN;
        }
        if s >= self.profile.length {
            return 0.0;
        }
        let s = s.max(0.0);
        match &self.pieces[self.piece_index(s)] {
            Piece::Line(_) => 0.0,
            Piece::Corner(c) => c.curvature(s - c.s0).0,
        }
    }

    /// The piece that holds arc length `s` (within `[0, length())`).
    fn piece_index(&self, s: f64) -> usize {
        self.pieces.partition_point(|p| p.s0() <= s).saturating_sub(1)
    }

    /// Geometry at arc length `s` (clamped to `[0, length()]`; NaN gives NaN).
    pub fn geometry_at(&self, s: f64) -> PathPoint {
        if s.is_nan() {
            return PathPoint { x: f64::NAN, y: f64::NAN, theta: f64::NAN, kappa: f64::NAN, dkappa_ds: f64::NAN };
        }
        if s >= self.profile.length {
            let (x, y) = *self.points.last().expect("validated: at least 2 points");
            return PathPoint { x, y, theta: self.theta_end, kappa: 0.0, dkappa_ds: 0.0 };
        }
        let s = s.max(0.0);
        self.pieces[self.piece_index(s)].point(s)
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

    /// The first time at which arc length `s` is reached (clamped to the path).
    pub fn time_at_arc_length(&self, s: f64) -> f64 {
        self.profile.time_at(s)
    }

    /// Peak speed actually reached: `cruise_speed`, or `sqrt(accel * length)`
    /// for a path too short to reach it (triangular profile).
    pub fn peak_speed(&self) -> f64 {
        self.profile.v_peak
    }

    /// Largest curvature of the path, 1/m: `1 / turn_radius`, or 0 for a straight path.
    pub fn peak_curvature(&self) -> f64 {
        if self.pieces.iter().any(|p| matches!(p, Piece::Corner(_))) {
            1.0 / self.turn_radius
        } else {
            0.0
        }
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

    pub fn turn_radius(&self) -> f64 {
        self.turn_radius
    }
}

impl TryFrom<WaypointPathSpec> for WaypointPath {
    type Error = String;
    fn try_from(spec: WaypointPathSpec) -> Result<Self, String> {
        WaypointPath::new(&spec.points, spec.cruise_speed, spec.accel, spec.turn_radius)
    }
}

impl From<WaypointPath> for WaypointPathSpec {
    fn from(p: WaypointPath) -> Self {
        WaypointPathSpec { points: p.points, cruise_speed: p.cruise_speed, accel: p.accel, turn_radius: p.turn_radius }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f64, b: f64, tol: f64) -> bool {
        (a - b).abs() <= tol
    }

    /// The bench of blast holes the controller drives by default.
    const BENCH: [(f64, f64); 7] =
        [(0.0, 0.0), (12.0, 0.0), (24.0, 0.0), (30.0, 5.0), (24.0, 10.0), (12.0, 10.0), (0.0, 10.0)];

    fn polygon(n: usize, r: f64, turns: f64) -> Vec<(f64, f64)> {
        (0..n).map(|i| 2.0 * PI * turns * i as f64 / (n - 1) as f64).map(|a| (r * a.cos(), r * a.sin())).collect()
    }

    fn test_paths() -> Vec<(&'static str, WaypointPath)> {
        let zigzag = [(0.0, 0.0), (10.0, 5.0), (20.0, -3.0), (25.0, 8.0), (15.0, 20.0)];
        vec![
            ("bench", WaypointPath::new(&BENCH, 1.0, 0.5, DEFAULT_TURN_RADIUS).unwrap()),
            ("zigzag", WaypointPath::new(&zigzag, 3.0, 0.8, 2.0).unwrap()),
            ("two", WaypointPath::new(&[(1.0, 1.0), (-4.0, 6.0)], 2.0, 0.5, 1.0).unwrap()),
            ("loop", WaypointPath::new(&polygon(25, 5.0, 1.5), 2.0, 1.0, 0.5).unwrap()),
            ("short", WaypointPath::new(&[(0.0, 0.0), (0.5, 0.2), (1.0, 0.0)], 5.0, 1.0, 0.3).unwrap()),
            (
                "clockwise",
                WaypointPath::new(&[(0.0, 0.0), (5.0, 0.0), (5.0, -5.0), (0.0, -5.0)], 1.0, 1.0, 1.0).unwrap(),
            ),
        ]
    }

    /// Arc lengths at which the pieces meet.
    fn joints(p: &WaypointPath) -> Vec<f64> {
        p.pieces.iter().map(Piece::s0).skip(1).collect()
    }

    #[test]
    fn the_path_starts_and_ends_at_the_end_waypoints_and_its_straight_parts_lie_on_the_edges() {
        for (name, p) in test_paths() {
            let (first, last) = (p.points()[0], *p.points().last().unwrap());
            let g0 = p.geometry_at(0.0);
            assert_eq!((g0.x, g0.y), first, "{name}");
            // Rounding along the pieces, then exactly the last point.
            let g1 = p.geometry_at(p.length() * (1.0 - 1e-15));
            assert!(close(g1.x, last.0, 1e-9) && close(g1.y, last.1, 1e-9), "{name}: {g1:?}");
            for k in 0..=4000 {
                let g = p.geometry_at(p.length() * k as f64 / 4000.0);
                if g.kappa != 0.0 {
                    continue;
                }
                let on_an_edge = p.points().windows(2).any(|w| {
                    let (a, b) = (w[0], w[1]);
                    let (ex, ey, len) = (b.0 - a.0, b.1 - a.1, (b.0 - a.0).hypot(b.1 - a.1));
                    let along = ((g.x - a.0) * ex + (g.y - a.1) * ey) / len;
                    let off = ((g.x - a.0) * ey - (g.y - a.1) * ex) / len;
                    off.abs() < 1e-9 && along > -1e-9 && along < len + 1e-9
                });
                assert!(on_an_edge, "{name}: straight point {g:?} off the polygon");
            }
        }
    }

    #[test]
    fn each_corner_stays_inside_the_triangle_of_its_vertex_and_tangent_points() {
        for (name, p) in test_paths() {
            let corners = p.pieces.iter().filter_map(|piece| match piece {
                Piece::Corner(c) => Some(c),
                Piece::Line(_) => None,
            });
            for c in corners {
                let (t1, t2) = (c.nodes[0], p.geometry_at(c.s0 + c.length));
                // The vertex: where the incoming and outgoing edges meet.
                let d = Corner::setback(c.turn, p.turn_radius());
                let v = (t1.0 + d * c.theta0.cos(), t1.1 + d * c.theta0.sin());
                let tri = [t1, v, (t2.x, t2.y)];
                for k in 1..100 {
                    let g = c.point(c.length * k as f64 / 100.0);
                    let side = |a: (f64, f64), b: (f64, f64)| (b.0 - a.0) * (g.y - a.1) - (b.1 - a.1) * (g.x - a.0);
                    let s = [side(tri[0], tri[1]), side(tri[1], tri[2]), side(tri[2], tri[0])];
                    let inside = s.iter().all(|&x| x * c.turn.signum() >= -1e-12);
                    assert!(inside, "{name}: corner point {g:?} outside {tri:?}");
                }
            }
        }
    }

    #[test]
    fn collinear_waypoints_give_a_straight_line_with_no_overshoot() {
        let p = WaypointPath::new(&BENCH, 1.0, 0.5, DEFAULT_TURN_RADIUS).unwrap();
        for k in 0..=10_000 {
            let g = p.geometry_at(p.length() * k as f64 / 10_000.0);
            // The bench lies in 0 <= y <= 10, x <= 30: so does the path (a spline through the
            // waypoints dips to y = -0.76 m after the second one).
            assert!(g.y >= -1e-12 && g.y <= 10.0 + 1e-12 && g.x <= 30.0, "{g:?}");
            if g.x <= 24.0 - Corner::setback(5.0_f64.atan2(6.0), DEFAULT_TURN_RADIUS) && g.y < 5.0 {
                assert_eq!((g.y, g.theta, g.kappa), (0.0, 0.0, 0.0), "{g:?}");
            }
        }
    }

    #[test]
    fn position_heading_curvature_and_its_rate_are_consistent_and_continuous_in_arc_length() {
        let h = 1e-5;
        for (name, p) in test_paths() {
            let n = 3000;
            for k in 1..n {
                let s = p.length() * k as f64 / n as f64;
                let (a, b, g) = (p.geometry_at(s - h), p.geometry_at(s + h), p.geometry_at(s));
                assert!(close((b.x - a.x) / (2.0 * h), g.theta.cos(), 1e-8), "{name} s={s}: x'");
                assert!(close((b.y - a.y) / (2.0 * h), g.theta.sin(), 1e-8), "{name} s={s}: y'");
                assert!(close((b.theta - a.theta) / (2.0 * h), g.kappa, 1e-7), "{name} s={s}: theta'");
                let kap_m = 1.0 / p.turn_radius();
                let dk_max = PI * kap_m / (2.0 * 0.1_f64.to_radians() * p.turn_radius());
                assert!(
                    close((b.kappa - a.kappa) / (2.0 * h), g.dkappa_ds, 1e-6 * (1.0 + dk_max)),
                    "{name} s={s}: kappa'"
                );
                assert!(g.kappa.abs() <= kap_m * (1.0 + 1e-12), "{name} s={s}: kappa {}", g.kappa);
            }
            // Across every joint of a line and a corner: position, heading, curvature and its
            // rate continuous.
            for s in joints(&p) {
                let e = 1e-9;
                let (a, b) = (p.geometry_at(s - e), p.geometry_at(s + e));
                assert!((b.x - a.x).hypot(b.y - a.y) <= 2.0 * e + 1e-12, "{name} s={s}: position jumps");
                assert!(close(a.theta, b.theta, 1e-9), "{name} s={s}: heading jumps");
                assert!(close(a.kappa, b.kappa, 1e-9) && close(a.dkappa_ds, b.dkappa_ds, 1e-6), "{name} s={s}");
            }
        }
    }

    #[test]
    fn the_corner_setback_matches_an_independent_quadrature_and_the_peak_curvature_is_one_over_the_radius() {
        // Trapezoidal rule with a million steps over the closed-form heading of the corner.
        for &turn in &[0.3, PI / 2.0, -2.0, 2.9] {
            let r = 2.5;
            let l = 2.0 * turn.abs() * r;
            let km = 2.0 * turn / l;
            let n = 1_000_000;
            let theta = |s: f64| km * (s / 2.0 - l / (4.0 * PI) * (2.0 * PI * s / l).sin());
            let (mut x, mut y) = (0.0, 0.0);
            for k in 0..n {
                let (a, b) = (theta(l * k as f64 / n as f64), theta(l * (k + 1) as f64 / n as f64));
                x += 0.5 * (a.cos() + b.cos()) * l / n as f64;
                y += 0.5 * (a.sin() + b.sin()) * l / n as f64;
            }
            let d = x / (1.0 + turn.cos());
            assert!(close(Corner::setback(turn, r), d, 1e-9), "turn {turn}: {} vs {d}", Corner::setback(turn, r));
            // The end of the corner is on the outgoing edge, `d` past the vertex.
            assert!(close(x, d + d * turn.cos(), 1e-9) && close(y, d * turn.sin(), 1e-9), "turn {turn}");
            let c = Corner::new(0.0, (0.0, 0.0), 0.0, turn, r);
            assert!(close(c.curvature(l / 2.0).0.abs(), 1.0 / r, 1e-15));
        }
        assert_eq!(WaypointPath::new(&[(0.0, 0.0), (9.0, 0.0)], 1.0, 1.0, 1.0).unwrap().peak_curvature(), 0.0);
        assert_eq!(WaypointPath::new(&BENCH, 1.0, 0.5, 2.5).unwrap().peak_curvature(), 0.4);
    }

    #[test]
    fn sampled_rates_are_the_time_derivatives() {
        let h = 1e-5;
        for (name, p) in test_paths() {
            let (t1, t2) = p.profile_switch_times();
            let kinks = [0.0, t1, t2, p.duration()];
            let n = 500;
            for k in 0..=n {
                let t = -1.0 + (p.duration() + 2.0) * k as f64 / n as f64;
                if kinks.iter().any(|&tk| (t - tk).abs() <= 2.0 * h) {
                    continue;
                }
                let (a, b, s) = (p.sample(t - h), p.sample(t + h), p.sample(t));
                let tol = 1e-5 * (1.0 + s.omega.abs() + s.v);
                assert!(close((b.x - a.x) / (2.0 * h), s.v * s.theta.cos(), tol), "{name} t={t}: x'");
                assert!(close((b.y - a.y) / (2.0 * h), s.v * s.theta.sin(), tol), "{name} t={t}: y'");
                assert!(close((b.theta - a.theta) / (2.0 * h), s.omega, tol), "{name} t={t}: theta'");
                assert!(close((b.v - a.v) / (2.0 * h), s.v_dot, 1e-6), "{name} t={t}: v'");
                // C1 curvature: omega' is continuous, so central differences hold everywhere.
                assert!(
                    close((b.omega - a.omega) / (2.0 * h), s.omega_dot, 1e-4 * (1.0 + s.omega_dot.abs())),
                    "{name} t={t}: omega'"
                );
            }
        }
    }

    #[test]
    fn the_twist_alone_is_the_sampled_twist_bit_for_bit() {
        for (name, p) in test_paths() {
            let n = 2000;
            for k in 0..=n {
                let t = -1.0 + (p.duration() + 2.0) * k as f64 / n as f64;
                let s = p.sample(t);
                assert_eq!(p.twist(t), (s.v, s.omega), "{name} t={t}");
            }
            let (v, w) = p.twist(f64::NAN);
            assert!(v.is_nan() && w.is_nan(), "{name}: NaN time");
        }
    }

    #[test]
    fn a_loop_keeps_its_heading_unwrapped_and_monotone() {
        for &(turns, ccw) in &[(1.5, true), (2.25, false)] {
            let pts: Vec<(f64, f64)> = polygon((24.0 * turns) as usize + 1, 5.0, turns)
                .into_iter()
                .map(|(x, y)| if ccw { (x, y) } else { (x, -y) })
                .collect();
            let p = WaypointPath::new(&pts, 2.0, 1.0, 0.5).unwrap();
            let span = (p.sample(p.duration()).theta - p.sample(0.0).theta) * if ccw { 1.0 } else { -1.0 };
            // The first and last edges are chords of the circle: the heading turns by the
            // circle's angle less one step of the polygon.
            let step = 2.0 * PI / 24.0;
            assert!(close(span, 2.0 * PI * turns - step, 1e-9), "turns {turns}: {span}");
            let mut prev = p.geometry_at(0.0).theta;
            for k in 1..=2000 {
                let th = p.geometry_at(p.length() * k as f64 / 2000.0).theta;
                assert!(if ccw { th >= prev - 1e-12 } else { th <= prev + 1e-12 }, "non-monotone at {k}");
                prev = th;
            }
        }
    }

    #[test]
    fn the_reference_stands_still_before_the_start_and_after_the_end() {
        for (name, p) in test_paths() {
            let (xe, ye) = *p.points().last().unwrap();
            for &dt in &[0.0, 1e-9, 1.0, 1e6, f64::INFINITY] {
                let s = p.sample(p.duration() + dt);
                assert_eq!((s.x, s.y), (xe, ye), "{name}");
                assert_eq!((s.v, s.omega, s.v_dot, s.omega_dot), (0.0, 0.0, 0.0, 0.0), "{name}");
            }
            let e = 1e-3;
            let s = p.sample(p.duration() - e);
            assert!(close(s.v, p.accel() * e, 1e-9), "{name}: v {}", s.v);
            assert!((s.x - xe).hypot(s.y - ye) <= 0.5 * p.accel() * e * e * (1.0 + 1e-6) + 1e-12, "{name}");
            let (x0, y0) = p.points()[0];
            for &t in &[0.0, -1.0, f64::NEG_INFINITY] {
                let s = p.sample(t);
                assert_eq!((s.x, s.y, s.v, s.omega, s.v_dot, s.omega_dot), (x0, y0, 0.0, 0.0, 0.0, 0.0));
            }
            assert!(p.sample(f64::NAN).x.is_nan());
        }
    }

    #[test]
    fn speed_profiles_are_trapezoids_or_triangles_along_the_arc_length() {
        // (length of a straight path, cruise, accel, triangular?)
        for &(l, vc, a, tri) in
            &[(100.0, 5.0, 1.0, false), (10.0, 5.0, 1.0, true), (1.0, 10.0, 1.0, true), (25.0, 5.0, 1.0, false)]
        {
            let p = WaypointPath::new(&[(0.0, 0.0), (l, 0.0)], vc, a, 1.0).unwrap();
            let (t1, t2) = p.profile_switch_times();
            if tri {
                let vp = (a * l).sqrt();
                assert!(close(p.peak_speed(), vp, 1e-12) && close(p.duration(), 2.0 * (l / a).sqrt(), 1e-12));
                assert_eq!(t1, t2);
            } else {
                assert_eq!(p.peak_speed(), vc);
                assert!(close(p.duration(), l / vc + vc / a, 1e-12));
            }
            for k in 0..=2000 {
                let t = p.duration() * k as f64 / 2000.0;
                let s = p.sample(t);
                assert!(s.v >= 0.0 && s.v <= vc * (1.0 + 1e-12) && s.v_dot.abs() <= a);
                assert!(close(p.time_at_arc_length(s.x), t, 1e-6), "time_at inverse at t={t}");
            }
        }
        let bench = WaypointPath::new(&BENCH, 1.0, 0.5, DEFAULT_TURN_RADIUS).unwrap();
        // Chord lengths of fine samples add up to the length.
        let n = 200_000;
        let chords: f64 = (0..n)
            .map(|k| {
                let (a, b) = (
                    bench.geometry_at(bench.length() * k as f64 / n as f64),
                    bench.geometry_at(bench.length() * (k + 1) as f64 / n as f64),
                );
                (b.x - a.x).hypot(b.y - a.y)
            })
            .sum();
        assert!(close(chords, bench.length(), 1e-8), "{chords} vs {}", bench.length());
    }

    #[test]
    fn bad_paths_are_refused_with_a_message_naming_the_cause() {
        let ok = [(0.0, 0.0), (1.0, 0.0)];
        type Case = (Vec<(f64, f64)>, f64, f64, f64, &'static str);
        let cases: Vec<Case> = vec![
            (vec![], 1.0, 1.0, 1.0, "at least 2 points"),
            (vec![(1.0, 2.0)], 1.0, 1.0, 1.0, "at least 2 points"),
            (vec![(0.0, 0.0), (f64::NAN, 1.0)], 1.0, 1.0, 1.0, "non-finite"),
            (vec![(0.0, 0.0), (1.0, f64::INFINITY)], 1.0, 1.0, 1.0, "non-finite"),
            (vec![(0.0, 0.0), (1.0, 1.0), (1.0, 1.0)], 1.0, 1.0, 1.0, "waypoints 2"),
            (vec![(0.0, 0.0), (1.0, 1.0), (1.0, 1.0 + 1e-7)], 1.0, 1.0, 1.0, "apart"),
            (vec![(0.0, 0.0), (1.0, 0.0), (0.0, 0.0)], 1.0, 1.0, 1.0, "doubles back"),
            (vec![(0.0, 0.0), (1.0, 0.0), (0.0, 0.01)], 1.0, 1.0, 1e-3, "doubles back"),
            (vec![(-1e308, 0.0), (1e308, 0.0)], 1.0, 1.0, 1.0, "finite"),
            (vec![(0.0, 0.0), (2.0, 0.0), (2.0, 2.0), (0.0, 2.0)], 1.0, 1.0, 1.0, "turn_radius 1 m"),
            (ok.to_vec(), 0.0, 1.0, 1.0, "cruise_speed"),
            (ok.to_vec(), f64::NAN, 1.0, 1.0, "cruise_speed"),
            (ok.to_vec(), f64::INFINITY, 1.0, 1.0, "cruise_speed"),
            (ok.to_vec(), 1.0, -2.0, 1.0, "accel"),
            (ok.to_vec(), 1.0, f64::NAN, 1.0, "accel"),
            (ok.to_vec(), 1.0, 1.0, 0.0, "turn_radius"),
            (ok.to_vec(), 1.0, 1.0, f64::INFINITY, "turn_radius"),
        ];
        for (pts, vc, a, r, msg) in cases {
            match WaypointPath::new(&pts, vc, a, r) {
                Ok(_) => panic!("{pts:?} {vc} {a} {r}: accepted"),
                Err(e) => assert!(e.contains(msg), "{pts:?}: error '{e}' lacks '{msg}'"),
            }
        }
        // Points exactly 1e-6 apart are fine; so is a closed square with corners that fit.
        assert!(WaypointPath::new(&[(0.0, 0.0), (1e-6, 0.0)], 1.0, 1.0, 1.0).is_ok());
        let square = [(0.0, 0.0), (2.0, 0.0), (2.0, 2.0), (0.0, 2.0), (0.0, 0.0), (2.0, 0.0)];
        assert!(WaypointPath::new(&square, 1.0, 1.0, 0.5).is_ok());
    }
}
