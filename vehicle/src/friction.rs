//! Regularised Coulomb friction: longitudinal motion resistance (eq. 24) and lateral friction force
//! and moment (eqs. 25, 27 as corrected in docs/model.md §4), integrated over the track footprint.

/// Regularised Coulomb sign `clamp(s / width, -1, 1)` (docs/model.md §7); the plain sign (0 at 0) if `width <= 0`.
#[inline]
pub fn ramp_sign(s: f64, width: f64) -> f64 {
    if width > 0.0 {
        // the reciprocal of the (constant) width is off the critical path of s
        (s * (1.0 / width)).clamp(-1.0, 1.0)
    } else if s > 0.0 {
        1.0
    } else if s < 0.0 {
        -1.0
    } else {
        0.0
    }
}

/// Longitudinal motion resistance of one track, N (eq. 24): `mu_l (W/2) ramp_sign(V)`, signed along
/// the track's own longitudinal velocity `track_speed` (m/s); it is subtracted from the tractive force.
#[inline]
pub fn longitudinal_resistance(track_speed: f64, mu_l: f64, weight: f64, v_fric: f64) -> f64 {
    mu_l * 0.5 * weight * ramp_sign(track_speed, v_fric)
}

/// Lateral friction force `F_y` (N) and its moment `M_z` about C (N m) acting ON the vehicle (eqs. 25, 27
/// corrected): line load `-(mu_t W/(2l)) ramp_sign(v_lat + omega x)` on each of the two tracks, body
/// x in [-l/2, l/2].
///
/// The integrand is piecewise linear in x with kinks where the slip velocity `v_lat + omega x`
/// reaches `±v_fric`; the footprint is split there into (at most) a saturated rear piece, the ramp
/// and a saturated front piece, and each piece is integrated exactly (a saturated piece carries the
/// sign of the slip at its footprint end, so a sharp sign, `v_fric = 0`, is handled too). No
/// division by omega: the kinks are located by linear interpolation between the footprint ends
/// (clamped to the footprint), which is only done when the slip velocity differs between the ends.
/// `v_lat` in m/s (lateral velocity of C), `omega` in rad/s, `l` in m, `weight` in N.
#[inline]
pub fn lateral_friction(v_lat: f64, omega: f64, l: f64, mu_t: f64, weight: f64, v_fric: f64) -> (f64, f64) {
    let (f, m, _) = lateral_friction_with_slopes(v_lat, omega, l, mu_t, weight, v_fric);
    (f, m)
}

/// [`lateral_friction`] together with its partial derivatives
/// `[[dF_y/dv_lat, dF_y/domega], [dM_z/dv_lat, dM_z/domega]]` (from the ramp piece of the footprint).
#[inline(always)]
pub fn lateral_friction_with_slopes(
    v_lat: f64,
    omega: f64,
    l: f64,
    mu_t: f64,
    weight: f64,
    v_fric: f64,
) -> (f64, f64, [[f64; 2]; 2]) {
    let q = mu_t * weight / l; // line load of both tracks together, N/m
    let half = 0.5 * l;
    let width = v_fric.max(0.0);
    let ga = v_lat - omega * half; // slip velocity at the rear end x = -l/2
    let gb = v_lat + omega * half; // and at the front end x = +l/2
                                   // The ramp as fractions [t1, t2] of the footprint, x = -l/2 + t l: saturated behind t1 (with the
                                   // sign of ga) and ahead of t2 (with the sign of gb).
    let (t1, t2) = if ga == gb {
        // the same slip everywhere: all on the ramp, or all saturated (as a rear piece)
        if width > 0.0 && ga.abs() < width {
            (0.0, 1.0)
        } else {
            (1.0, 1.0)
        }
    } else {
        // where the slip reaches -width and +width (the ends differ, so the quotient is defined;
        // max/min rather than clamp: two instructions on the plant's hot path)
        #[allow(clippy::manual_clamp)]
        let at = |level: f64| ((level - ga) / (gb - ga)).max(0.0).min(1.0);
        let (ta, tb) = (at(-width), at(width));
        (ta.min(tb), ta.max(tb))
    };
    // saturated pieces: force sign * length, moment sign * length * midpoint
    let (rear, front) = (t1 * l, (1.0 - t2) * l);
    let sign = |g: f64| f64::from(u8::from(g > 0.0)) - f64::from(u8::from(g < 0.0)); // 0 at 0
    let (s_rear, s_front) = (sign(ga), sign(gb));
    let mut force = s_rear * rear + s_front * front;
    let mut moment = s_rear * rear * (-half + 0.5 * rear) + s_front * front * (half - 0.5 * front);
    // the ramp: ramp_sign = g(x) / width, linear in x; integrals of 1, x, x^2 over it, / width
    let (mut i0, mut i1, mut i2) = (0.0, 0.0, 0.0);
    let dx = (t2 - t1) * l;
    if width > 0.0 && dx > 0.0 {
        let xm = -half + 0.5 * (t1 + t2) * l;
        let gm = v_lat + omega * xm;
        let r = dx * (1.0 / width);
        let spread = dx * dx * (1.0 / 12.0); // integral of (x - xm)^2 over the ramp, / dx
        force += r * gm;
        moment += r * (xm * gm + omega * spread);
        i0 = r;
        i1 = r * xm;
        i2 = r * (xm * xm + spread);
    }
    (-q * force, -q * moment, [[-q * i0, -q * i1], [-q * i1, -q * i2]])
}

#[cfg(test)]
mod tests {
    use super::*;

    const L: f64 = 5.0;
    const MU: f64 = 0.8;
    const W: f64 = 3700.0 * 9.81;

    #[test]
    fn ramp_sign_table() {
        let cases = [
            (0.0, 0.01, 0.0),
            (0.005, 0.01, 0.5),
            (-0.005, 0.01, -0.5),
            (0.02, 0.01, 1.0),
            (-1e9, 0.01, -1.0),
            (1e308, 1e-300, 1.0),
            (3.0, 0.0, 1.0),
            (-3.0, 0.0, -1.0),
            (0.0, 0.0, 0.0),
        ];
        for (s, w, want) in cases {
            assert_eq!(ramp_sign(s, w), want, "s={s} w={w}");
        }
    }

    #[test]
    fn longitudinal_resistance_table() {
        let cases = [(8.0, 0.6 * W / 2.0), (-8.0, -0.6 * W / 2.0), (0.0, 0.0), (0.005, 0.5 * 0.6 * W / 2.0)];
        for (v, want) in cases {
            let got = longitudinal_resistance(v, 0.6, W, 0.01);
            assert!((got - want).abs() < 1e-9, "v={v}");
        }
    }

    /// Brute-force midpoint integration of the line load, independent of the kink splitting.
    fn brute(v_lat: f64, omega: f64, w: f64) -> (f64, f64) {
        let n = 200_000;
        let dx = L / n as f64;
        let (mut f, mut m) = (0.0, 0.0);
        for j in 0..n {
            let x = -L / 2.0 + (j as f64 + 0.5) * dx;
            let g = v_lat + omega * x;
            let s = (g / w).clamp(-1.0, 1.0);
            f -= MU * W / L * s * dx;
            m -= MU * W / L * s * x * dx;
        }
        (f, m)
    }

    #[test]
    fn sharp_limit_matches_eq25_and_corrected_eq27() {
        let w = 1e-12;
        for &omega in &[0.1, 0.8, 3.0, -0.1, -0.8, -3.0] {
            for j in -24..=24 {
                let u = j as f64 * 0.1; // |u| < l/2
                let v_lat = -u * omega;
                let (fy, mz) = lateral_friction(v_lat, omega, L, MU, W, w);
                let sg = f64::signum(omega);
                let fy_25 = 2.0 * sg * MU * u * W / L;
                let mz_27 = sg * MU * (W / L) * (u * u - L * L / 4.0);
                assert!((fy - fy_25).abs() <= 1e-6, "u={u} w={omega}: {fy} vs {fy_25}");
                assert!((mz - mz_27).abs() <= 1e-6, "u={u} w={omega}: {mz} vs {mz_27}");
                if omega > 0.0 {
                    assert!(mz < 0.0, "must oppose rotation");
                }
            }
        }
        // Wong's spin resistance at u = 0
        let (fy, mz) = lateral_friction(0.0, 1.0, L, MU, W, 1e-12);
        assert!(fy.abs() < 1e-6);
        assert!((mz + MU * W * L / 4.0).abs() < 1e-6);
    }

    #[test]
    fn full_sideways_sliding_when_icr_outside_footprint() {
        // |u| >= l/2: every point slides the same way: F_y = -mu_t W sgn(v_lat),
        // M_z = -(mu_t W / l) sgn(v_lat) * integral of x over [-l/2, l/2] = 0.
        for &(v_lat, omega) in &[(1.0, 0.1), (1.0, -0.3), (-2.0, 0.5), (-0.5, 0.0), (3.0, 1.2)] {
            let (fy, mz) = lateral_friction(v_lat, omega, L, MU, W, 1e-12);
            assert!((fy + MU * W * f64::signum(v_lat)).abs() < 1e-6, "{v_lat} {omega}");
            assert!(mz.abs() < 1e-6, "{v_lat} {omega}: {mz}");
        }
    }

    #[test]
    fn whole_footprint_inside_ramp_is_viscous() {
        // |v_lat| + |omega| l/2 < w: s = (v_lat + omega x)/w everywhere:
        // F_y = -(mu_t W/l)(v_lat l / w) = -mu_t W v_lat / w, M_z = -(mu_t W/l) omega (l^3/12)/w.
        let w = 0.01;
        for &(v_lat, omega) in &[(0.001, 0.002), (-0.004, 0.001), (0.0, -0.003), (0.0049, 0.0)] {
            let (fy, mz) = lateral_friction(v_lat, omega, L, MU, W, w);
            let fy_want = -MU * W * v_lat / w;
            let mz_want = -MU * W * omega * L * L / (12.0 * w);
            assert!((fy - fy_want).abs() <= 1e-9 * W, "{fy} {fy_want}");
            assert!((mz - mz_want).abs() <= 1e-9 * W * L, "{mz} {mz_want}");
        }
    }

    #[test]
    fn agrees_with_brute_force_integration() {
        let w = 0.05;
        let cases = [
            (0.0, 0.0),
            (0.03, 0.0),
            (0.1, 0.0),
            (-1.6, 0.8),
            (0.01, 0.02),
            (0.04, -0.01),
            (1.0, 0.3),
            (-0.05, 0.03),
            (0.2, 0.1),
            (2.0, -0.8),
        ];
        for (v, om) in cases {
            let (fy, mz) = lateral_friction(v, om, L, MU, W, w);
            let (bf, bm) = brute(v, om, w);
            assert!((fy - bf).abs() <= 1e-5 * W, "{v} {om}: {fy} vs {bf}");
            assert!((mz - bm).abs() <= 1e-5 * W * L, "{v} {om}: {mz} vs {bm}");
        }
    }

    #[test]
    fn slopes_match_finite_differences() {
        let w = 0.05;
        for &(v, om) in &[(0.01, 0.02), (-1.6, 0.8), (0.2, 0.1), (0.03, 0.0), (0.0, 0.004), (1.0, 0.3)] {
            let (_, _, j) = lateral_friction_with_slopes(v, om, L, MU, W, w);
            let h = 1e-7;
            let fd = |dv: f64, dom: f64| {
                let (f1, m1) = lateral_friction(v + dv, om + dom, L, MU, W, w);
                let (f0, m0) = lateral_friction(v - dv, om - dom, L, MU, W, w);
                ((f1 - f0) / (2.0 * h), (m1 - m0) / (2.0 * h))
            };
            let (fv, mv) = fd(h, 0.0);
            let (fo, mo) = fd(0.0, h);
            let scale = MU * W / w * L * L;
            for (a, b) in [(j[0][0], fv), (j[0][1], fo), (j[1][0], mv), (j[1][1], mo)] {
                assert!((a - b).abs() <= 1e-6 * scale, "{v} {om}: {a} vs {b}");
            }
        }
    }

    #[test]
    fn odd_symmetry_and_dissipation() {
        for i in -20..=20 {
            for j in -20..=20 {
                let v = i as f64 * 0.037;
                let om = j as f64 * 0.051;
                let (f, m) = lateral_friction(v, om, L, MU, W, 0.01);
                let (f2, m2) = lateral_friction(-v, -om, L, MU, W, 0.01);
                assert_eq!(f, -f2);
                assert_eq!(m, -m2);
                assert!(f * v + m * om <= 1e-9, "friction must dissipate");
                assert!(f.is_finite() && m.is_finite());
            }
        }
        let (f, m) = lateral_friction(0.0, 0.0, L, MU, W, 0.01);
        assert_eq!((f, m), (0.0, 0.0));
        let (f, m) = lateral_friction(1e300, 1e300, L, MU, W, 0.01);
        assert!(f.is_finite() && m.is_finite());
    }
}
