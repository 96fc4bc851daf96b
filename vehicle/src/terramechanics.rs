//! Track-terrain interaction: slip ratio (eq. 2), Janosi-Hanamoto traction law (eq. 23) and their
//! exact inverses. Shared by the plant and the controller (docs/model.md §5).

/// Gap `1 - |i|` used by [`sprocket_speed_for_slip`] when full slip `|i| = 1` cannot be reached at a
/// finite sprocket speed (track speed `V` of the same sign as the slip); the returned sprocket speed
/// is then `V / (r FULL_SLIP_GAP)`, the largest one that is still distinguishable from `|i| = 1`.
pub const FULL_SLIP_GAP: f64 = f64::EPSILON;

/// Below this `z` the traction shape uses its Taylor series (cancellation-free).
const SERIES_LIMIT: f64 = 0.5;

/// `1/(n+1)!` with alternating signs: coefficients of `f(z) = sum_{n>=1} (-1)^(n+1) z^n / (n+1)!`.
const F_SERIES: [f64; 15] = [
    1.0 / 2.0,
    -1.0 / 6.0,
    1.0 / 24.0,
    -1.0 / 120.0,
    1.0 / 720.0,
    -1.0 / 5040.0,
    1.0 / 40320.0,
    -1.0 / 362880.0,
    1.0 / 3628800.0,
    -1.0 / 39916800.0,
    1.0 / 479001600.0,
    -1.0 / 6227020800.0,
    1.0 / 87178291200.0,
    -1.0 / 1307674368000.0,
    1.0 / 20922789888000.0,
];

/// Slip ratio `i = (r w - V) / max(|r w|, |V|, v_eps)` clamped to [-1, 1]: eq. (2) `1 - V/(r w)` when
/// driving, `r w / V - 1` when braking; odd, continuous, C1 at zero slip, 0 at standstill.
/// `sprocket_speed` in rad/s, `track_speed` and `v_eps` in m/s, `r` in m.
#[inline]
pub fn slip_ratio(sprocket_speed: f64, track_speed: f64, r: f64, v_eps: f64) -> f64 {
    let a = r * sprocket_speed;
    let d = a.abs().max(track_speed.abs()).max(v_eps);
    if !(d > 0.0) {
        return 0.0;
    }
    ((a - track_speed) / d).clamp(-1.0, 1.0)
}

/// Partial derivative of [`slip_ratio`] with respect to the track speed `V`, per (m/s); 0 where the
/// ratio is clamped at ±1 (one-sided value at the kinks of the max).
#[inline]
pub fn slip_ratio_track_speed_slope(sprocket_speed: f64, track_speed: f64, r: f64, v_eps: f64) -> f64 {
    let a = r * sprocket_speed;
    let (aa, av) = (a.abs(), track_speed.abs());
    let d = aa.max(av).max(v_eps);
    if !(d > 0.0) || (a - track_speed).abs() >= d {
        return 0.0;
    }
    if d == aa {
        -1.0 / aa
    } else if d == av {
        -a / (track_speed * av)
    } else {
        -1.0 / v_eps
    }
}

/// Sprocket speed (rad/s) that gives slip ratio `i` at track speed `track_speed` (m/s): the exact
/// inverse of [`slip_ratio`] for |i| < 1.
///
/// `i` is clamped to [-1, 1]. Full slip `i = 1` is reached at a finite speed only for `V <= 0`
/// (and `i = -1` only for `V >= 0`); there the smallest-magnitude sprocket speed achieving it is
/// returned (e.g. `w = v_eps / r` for `i = 1`, `V = 0`; `w = 0` for `i = -1`, `V >= v_eps`).
/// Otherwise (`i = 1`, `V > 0`) it needs `w -> inf`: the finite limit `V / (r FULL_SLIP_GAP)` is
/// returned and the caller must apply its own sprocket-speed limit. The result is always finite.
pub fn sprocket_speed_for_slip(i: f64, track_speed: f64, r: f64, v_eps: f64) -> f64 {
    // Odd symmetry: w(i, V) = -w(-i, -V); reduce to V >= 0.
    let (i, v, sign) = if track_speed < 0.0 {
        (-i.clamp(-1.0, 1.0), -track_speed, -1.0)
    } else {
        (i.clamp(-1.0, 1.0), track_speed.abs(), 1.0)
    };
    let e = v_eps.max(0.0);
    // Surface speed a = r w. Branches of the max in the denominator (slip_ratio is nondecreasing in a):
    let a = if v >= e {
        if i <= 0.0 {
            v * (1.0 + i) // denominator |V| (braking)
        } else {
            v / (1.0 - i).max(FULL_SLIP_GAP) // denominator |a| (driving)
        }
    } else if i <= 1.0 - v / e {
        v + i * e // denominator v_eps (near standstill)
    } else {
        v / (1.0 - i).max(FULL_SLIP_GAP) // denominator |a|
    };
    let w = sign * a.clamp(-f64::MAX, f64::MAX) / r;
    if w.is_finite() {
        w
    } else if w.is_nan() {
        0.0
    } else {
        w.clamp(-f64::MAX, f64::MAX)
    }
}

/// `sum_n c[n] z^n` for the 15 coefficients of the traction series, by Estrin's scheme: the same
/// polynomial as Horner's rule, in four levels of independent products instead of a chain of
/// fifteen (the evaluation sits on the critical path of every right-hand side of the plant).
#[inline]
fn series_15(c: &[f64; 15], z: f64) -> f64 {
    let z2 = z * z;
    let z4 = z2 * z2;
    let z8 = z4 * z4;
    let p = |a: usize| c[a] + c[a + 1] * z;
    let lo = (p(0) + p(2) * z2) + (p(4) + p(6) * z2) * z4;
    let hi = (p(8) + p(10) * z2) + (p(12) + c[14] * z2) * z4;
    lo + hi * z8
}

/// Coefficients `(n + 1) F_SERIES[n]` of the series of the slope `f'(z)`.
const F_SLOPE_SERIES: [f64; 15] = {
    let mut c = [0.0; 15];
    let mut n = 0;
    while n < 15 {
        c[n] = F_SERIES[n] * (n + 1) as f64;
        n += 1;
    }
    c
};

/// Janosi-Hanamoto shape `f(z) = 1 - (1 - e^-z)/z` (eq. 23 with `z = i l / K`), f(0) = 0, accurate to
/// ~1e-15 relative (Taylor series below z = 0.5); extended oddly, `f(-z) = -f(z)`, for z < 0.
#[inline]
pub fn traction_shape(z: f64) -> f64 {
    let a = z.abs();
    let f = if a < SERIES_LIMIT { series_15(&F_SERIES, a) * a } else { 1.0 + (-a).exp_m1() / a };
    if z < 0.0 {
        -f
    } else {
        f
    }
}

/// Derivative `f'(z) = (1 - e^-z (1 + z)) / z^2` of [`traction_shape`] (even in z), f'(0) = 1/2.
#[inline]
pub fn traction_shape_slope(z: f64) -> f64 {
    let z = z.abs();
    if z < SERIES_LIMIT {
        series_15(&F_SLOPE_SERIES, z)
    } else {
        (-(-z).exp_m1() - z * (-z).exp()) / (z * z)
    }
}

/// Tractive force of one track, N: eq. (23) made odd, `sgn(i) F_m f(|i| l / K)`, with the slip `i`
/// clamped to [-1, 1]; `f_max` = F_m (eq. 22) in N, `l` and `k` in m.
#[inline]
pub fn traction_force(i: f64, f_max: f64, l: f64, k: f64) -> f64 {
    f_max * traction_shape(i.clamp(-1.0, 1.0) * (l / k))
}

/// Slope dF/di of [`traction_force`], N per unit slip (0 outside |i| <= 1); `F_m l / (2K)` at i = 0.
#[inline]
pub fn traction_force_slope(i: f64, f_max: f64, l: f64, k: f64) -> f64 {
    if i.abs() > 1.0 {
        return 0.0;
    }
    f_max * (l / k) * traction_shape_slope(i * (l / k))
}

/// Result of inverting the traction law: the slip, and whether the demanded force was saturated.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct TractionSlip {
    /// Slip ratio in [-1, 1]; ±1 when saturated.
    pub slip: f64,
    /// True when |force| >= |traction_force(±1)|: the force is not reachable and `slip` is ±1.
    pub saturated: bool,
}

/// Slip ratio that produces `force` (N): inverse of [`traction_force`] over |i| <= 1 (eq. 23);
/// forces at or beyond `traction_force(±1)` saturate to slip ±1 with `saturated = true`.
///
/// Solves `f(z)/(1 - f(z)) = y/(1 - y)`, `y = |F|/F_m` (convex and increasing in z), by Newton from
/// an upper bound (monotone convergence) with a bisection safeguard; round trip exact to ~1e-13.
pub fn slip_for_traction(force: f64, f_max: f64, l: f64, k: f64) -> TractionSlip {
    let sgn = if force < 0.0 { -1.0 } else { 1.0 };
    if force == 0.0 || force.is_nan() {
        return TractionSlip { slip: 0.0, saturated: false };
    }
    if !(f_max > 0.0) {
        return TractionSlip { slip: sgn, saturated: true };
    }
    let z_full = l / k;
    let y = force.abs() / f_max;
    if !(z_full > 0.0) || !z_full.is_finite() || y >= traction_shape(z_full) {
        return TractionSlip { slip: sgn, saturated: true };
    }
    // psi(z) = f/(1-f), psi(z) >= z - 1 and psi(z) >= z/2 bound the root from above.
    let target = y / (1.0 - y);
    let mut lo = 0.0f64;
    let mut hi = (target + 1.0).min(2.0 * target).min(z_full);
    let mut z = hi;
    for _ in 0..200 {
        let f = traction_shape(z);
        let g = f / (1.0 - f) - target;
        if g == 0.0 {
            break;
        }
        if g > 0.0 {
            hi = z;
        } else {
            lo = z;
        }
        let dg = traction_shape_slope(z) / ((1.0 - f) * (1.0 - f));
        let mut z_new = z - g / dg;
        if !(z_new > lo && z_new < hi) {
            z_new = 0.5 * (lo + hi);
        }
        let done = (z_new - z).abs() <= 2.0 * f64::EPSILON * z || hi - lo <= 2.0 * f64::EPSILON * hi;
        z = z_new;
        if done {
            break;
        }
    }
    TractionSlip { slip: sgn * (z / z_full).min(1.0), saturated: false }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::PlantParams;

    fn consts() -> (f64, f64, f64) {
        let p = PlantParams::default();
        (p.max_traction(), p.vehicle.l, p.terrain.k)
    }

    /// Eq. (23) exactly as printed, valid for i > 0.
    fn naive_eq23(i: f64, fm: f64, l: f64, k: f64) -> f64 {
        fm * (1.0 - k / (i * l) * (1.0 - (-i * l / k).exp()))
    }

    #[test]
    fn traction_matches_naive_eq23() {
        let (fm, l, k) = consts();
        let n = 20_000;
        for j in 0..=n {
            // log grid over [1e-4, 1]
            let i = 10f64.powf(-4.0 + 4.0 * j as f64 / n as f64);
            let exact = naive_eq23(i, fm, l, k);
            let got = traction_force(i, fm, l, k);
            // the naive formula itself loses ~eps/z^2 relative to cancellation (1 - e^-z, then 1 - q)
            let z = i * l / k;
            let tol = (1e-14 + 4.0 * f64::EPSILON / (z * z)) * exact.abs();
            assert!((got - exact).abs() <= tol, "i={i}: {got} vs {exact}");
        }
    }

    #[test]
    fn shape_series_agrees_with_exact_formula_near_the_switch() {
        // Where both are accurate (z around the switch point 0.5), both branches agree to 1e-15.
        for j in 0..=1000 {
            let z = 0.3 + 0.5 * j as f64 / 1000.0;
            let series = {
                let mut acc = 0.0;
                let mut fact = 1.0;
                for n in 1..30 {
                    fact *= n as f64 + 1.0;
                    let sign = if n % 2 == 1 { 1.0 } else { -1.0 };
                    acc += sign * z.powi(n) / fact;
                }
                acc
            };
            let exact = 1.0 - (1.0 - (-z).exp()) / z;
            let got = traction_shape(z);
            assert!((series - exact).abs() <= 2e-15 * exact, "z={z}");
            assert!((got - series).abs() <= 2e-15 * series, "z={z}: {got} vs {series}");
        }
        // Very small z: f ~ z/2 - z^2/6.
        for &z in &[1e-300f64, 1e-20, 1e-10, 1e-5, 1e-3] {
            let want = z / 2.0 - z * z / 6.0 + z.powi(3) / 24.0 - z.powi(4) / 120.0 + z.powi(5) / 720.0;
            assert!((traction_shape(z) - want).abs() <= 1e-15 * want, "z={z}");
            let dwant = 0.5 - z / 3.0 + z * z / 8.0 - z.powi(3) / 30.0 + z.powi(4) / 144.0;
            assert!((traction_shape_slope(z) - dwant).abs() <= 1e-15 * dwant);
        }
        assert_eq!(traction_shape(0.0), 0.0);
        assert_eq!(traction_shape_slope(0.0), 0.5);
        assert!((traction_shape(1e6) - (1.0 - 1e-6)).abs() < 1e-16);
    }

    #[test]
    fn slope_matches_finite_difference() {
        let (fm, l, k) = consts();
        for j in -100..=100 {
            let i = j as f64 / 100.0 * 0.999;
            let h = 1e-7;
            let fd = (traction_force(i + h, fm, l, k) - traction_force(i - h, fm, l, k)) / (2.0 * h);
            let an = traction_force_slope(i, fm, l, k);
            assert!((fd - an).abs() <= 1e-5 * an.abs() + 1e-3, "i={i}: {fd} vs {an}");
        }
        assert!((traction_force_slope(0.0, fm, l, k) - fm * l / (2.0 * k)).abs() < 1e-6);
    }

    #[test]
    fn traction_is_odd_and_monotone_and_bounded() {
        let (fm, l, k) = consts();
        let mut prev = f64::NEG_INFINITY;
        for j in -20_000..=20_000 {
            let i = j as f64 / 20_000.0;
            let f = traction_force(i, fm, l, k);
            assert_eq!(f, -traction_force(-i, fm, l, k));
            assert!(f >= prev, "not monotone at {i}");
            assert!(f.abs() < fm);
            prev = f;
        }
        // beyond |i| = 1 it is clamped
        assert_eq!(traction_force(3.0, fm, l, k), traction_force(1.0, fm, l, k));
    }

    #[test]
    fn traction_round_trip_over_whole_slip_range() {
        let (fm, l, k) = consts();
        let mut slips: Vec<f64> = (-4000..=4000).map(|j| j as f64 / 4000.0 * 0.99999).collect();
        for e in 1..300 {
            let s = 10f64.powf(-(e as f64) / 10.0);
            slips.push(s);
            slips.push(-s);
            slips.push(1.0 - s);
            slips.push(-(1.0 - s));
        }
        for &i in &slips {
            if i.abs() >= 1.0 {
                continue;
            }
            let f = traction_force(i, fm, l, k);
            let back = slip_for_traction(f, fm, l, k);
            if f.abs() >= traction_force(1.0, fm, l, k) {
                assert!(back.saturated);
                continue;
            }
            assert!(!back.saturated, "i={i}");
            let slope = traction_force_slope(i, fm, l, k);
            // force round trip to 1e-13 relative; slip to the conditioning fm*eps/slope
            assert!((traction_force(back.slip, fm, l, k) - f).abs() <= 1e-13 * f.abs() + 1e-300, "i={i}");
            let tol = 1e-12 * i.abs() + 8.0 * f64::EPSILON * f.abs() / slope;
            assert!((back.slip - i).abs() <= tol, "i={i}: back {}", back.slip);
        }
        // Forces: direct grid, including braking.
        for j in -1000..=1000 {
            let f = j as f64 / 1000.0 * 0.99 * fm;
            let s = slip_for_traction(f, fm, l, k);
            if s.saturated {
                assert!(f.abs() >= traction_force(1.0, fm, l, k));
                continue;
            }
            assert!((traction_force(s.slip, fm, l, k) - f).abs() <= 1e-12 * f.abs());
        }
    }

    #[test]
    fn traction_saturation() {
        let (fm, l, k) = consts();
        let f1 = traction_force(1.0, fm, l, k);
        for (f, slip) in [(f1, 1.0), (-f1, -1.0), (fm, 1.0), (-2.0 * fm, -1.0), (1e300, 1.0)] {
            let s = slip_for_traction(f, fm, l, k);
            assert!(s.saturated);
            assert_eq!(s.slip, slip);
        }
        assert_eq!(slip_for_traction(0.0, fm, l, k), TractionSlip { slip: 0.0, saturated: false });
        // zero maximum force: anything but zero saturates
        assert!(slip_for_traction(1.0, 0.0, l, k).saturated);
        let s = slip_for_traction(f1 * (1.0 - 1e-12), fm, l, k);
        assert!(!s.saturated && s.slip > 0.99 && s.slip <= 1.0);
    }

    fn speeds() -> Vec<f64> {
        vec![
            -20.0, -8.0, -1.0, -0.02, -0.0100001, -0.01, -0.005, -1e-6, -0.0, 0.0, 1e-6, 0.005, 0.01, 0.0100001, 0.02,
            1.0, 8.0, 20.0,
        ]
    }

    #[test]
    fn slip_ratio_cases() {
        let (r, e) = (0.5, 0.01);
        // driving: eq. (2) 1 - V/(r w)
        assert!((slip_ratio(16.0, 7.0, r, e) - (1.0 - 7.0 / 8.0)).abs() < 1e-15);
        // braking: r w / V - 1
        assert!((slip_ratio(10.0, 8.0, r, e) - (5.0 / 8.0 - 1.0)).abs() < 1e-15);
        assert_eq!(slip_ratio(0.0, 0.0, r, e), 0.0);
        assert_eq!(slip_ratio(0.0, 0.0, r, 0.0), 0.0);
        assert_eq!(slip_ratio(-16.0, -7.0, r, e), -slip_ratio(16.0, 7.0, r, e));
        assert_eq!(slip_ratio(10.0, -8.0, r, e), 1.0);
        assert_eq!(slip_ratio(-10.0, 8.0, r, e), -1.0);
        // near standstill: denominator v_eps
        assert!((slip_ratio(0.004, 0.001, r, e) - (0.002 - 0.001) / 0.01).abs() < 1e-15);
        // C1 at zero slip: one-sided slopes agree (d i / d w = r / V)
        for &v in &[8.0, 0.5, -3.0] {
            let w0 = v / r;
            let h = 1e-7 * w0.abs();
            let up = (slip_ratio(w0 + h, v, r, e) - slip_ratio(w0, v, r, e)) / h;
            let dn = (slip_ratio(w0, v, r, e) - slip_ratio(w0 - h, v, r, e)) / h;
            assert!((up - dn).abs() <= 1e-6 * up.abs(), "{up} {dn}");
            assert!((up - r / v.abs()).abs() <= 1e-6 * up.abs());
        }
    }

    #[test]
    fn slip_ratio_monotone_and_continuous_in_sprocket_speed() {
        let (r, e) = (0.5, 0.01);
        for &v in &speeds() {
            let mut prev = -1.0;
            let n = 40_001;
            for j in 0..n {
                let w = -50.0 + 100.0 * j as f64 / (n - 1) as f64;
                let w = w * w.abs() / 50.0; // dense near zero
                let i = slip_ratio(w, v, r, e);
                assert!(i >= prev - 1e-15, "V={v} w={w}");
                assert!(i - prev < 0.05 || j == 0, "jump at V={v} w={w}");
                prev = i;
            }
        }
    }

    #[test]
    fn sprocket_speed_round_trip() {
        let (r, e) = (0.5, 0.01);
        let mut slips: Vec<f64> = (-2000..=2000).map(|j| j as f64 / 2000.0).collect();
        for p in 1..16 {
            let s = 10f64.powi(-p);
            slips.extend([s, -s, 1.0 - s, -(1.0 - s)]);
        }
        for &v in &speeds() {
            for &i in &slips {
                let w = sprocket_speed_for_slip(i, v, r, e);
                assert!(w.is_finite());
                let back = slip_ratio(w, v, r, e);
                if i.abs() < 1.0 {
                    assert!((back - i).abs() <= 1e-12, "V={v} i={i}: w={w} back={back}");
                } else {
                    let reachable = (i > 0.0 && v <= 0.0) || (i < 0.0 && v >= 0.0);
                    if reachable {
                        assert_eq!(back, i, "V={v} i={i}");
                        // smallest magnitude: shrinking |w| leaves full slip
                        let w2 = w - i * 1e-9;
                        assert!(slip_ratio(w2, v, r, e).abs() < 1.0, "V={v} i={i} w={w}");
                    } else {
                        assert!((back - i).abs() <= 1e-15, "V={v} i={i} back={back}");
                        assert!((w - v / (r * FULL_SLIP_GAP)).abs() <= 1e-6 * w.abs());
                    }
                }
            }
            // w -> i -> w for |i| < 1
            for j in -300..=300 {
                let w = j as f64 / 10.0 + 0.013;
                let i = slip_ratio(w, v, r, e);
                let w2 = sprocket_speed_for_slip(i, v, r, e);
                if i.abs() < 1.0 - 1e-3 {
                    assert!((w2 - w).abs() <= 1e-11 * w.abs().max(1.0), "V={v} w={w}: {w2}");
                } else if i.abs() < 1.0 {
                    // ill-conditioned near full slip: check in the slip instead
                    assert!((slip_ratio(w2, v, r, e) - i).abs() <= 4.0 * f64::EPSILON, "V={v} w={w}");
                }
            }
        }
        // odd symmetry of the inverse
        assert_eq!(sprocket_speed_for_slip(0.3, 2.0, r, e), -sprocket_speed_for_slip(-0.3, -2.0, r, e));
        assert_eq!(sprocket_speed_for_slip(0.0, 0.0, r, e), 0.0);
        assert!(sprocket_speed_for_slip(1.0, 1e300, r, e).is_finite());
    }
}
