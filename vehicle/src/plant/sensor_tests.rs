//! The plant's sensors: accelerometers (point samples and means over the step), GPS sample
//! and hold, encoders, noise.

use super::tests::*;
use super::*;
use crate::dynamics::twist_rate;
use crate::sensors::gps_sample_index;
use crate::sensors::SensorMounting;

// ---- sensors ----

fn sensor_plant(sensors: SensorParams) -> Plant {
    let mut p = plant_at(Twist::default());
    p.sensors = sensors;
    p
}

#[test]
fn s1_steady_turn_accelerometers_are_constant_and_match_the_closed_form() {
    let d = turn_drive(8.0, 0.8);
    let mut p = plant_at(Twist::default());
    run(&mut p, d, 15.0, 1e-3);
    let first = p.outputs(&d);
    for _ in 0..500 {
        p.advance(&d, 1e-3).unwrap();
        let o = p.outputs(&d);
        for i in 0..3 {
            for ax in 0..2 {
                assert!((o.acc[i][ax] - first.acc[i][ax]).abs() < 1e-6, "{:?} vs {:?}", o.acc, first.acc);
            }
        }
    }
    // steady: a_C = (-omega v_lat, omega v), a_i = a_C - omega^2 r_i
    let o = p.outputs(&d);
    let (w, v, v_lat) = (o.planar.twist.omega, o.planar.twist.v, o.planar.twist.v_lat);
    for (a, r) in o.acc.iter().zip(p.sensors.mounting.acc_positions.iter()) {
        let want = [-w * v_lat - w * w * r[0], w * v - w * w * r[1]];
        assert!((a[0] - want[0]).abs() < 1e-5 && (a[1] - want[1]).abs() < 1e-5, "{a:?} vs {want:?}");
    }
    // the mean over the centred triangle is a_C; its lateral part is the centripetal F_y / m
    let mean_y = o.acc.iter().map(|a| a[1]).sum::<f64>() / 3.0;
    assert!((mean_y - o.forces.f_y / PlantParams::default().vehicle.m).abs() < 1e-6 * mean_y.abs());
    // encoders read the commanded sprocket speeds exactly
    let Drive::SprocketSpeeds { omega_l, omega_r } = d else { unreachable!() };
    assert_eq!(o.enc, [omega_l, omega_r]);
    assert_eq!(o.gps, [o.planar.pose.x, o.planar.pose.y]);
}

#[test]
fn s2_point_sampled_accelerometers_use_the_plant_accelerations_also_without_lateral_slip() {
    let d = sprockets(14.0, 11.0);
    for lateral in [true, false] {
        let mut p = sensor_plant(SensorParams { acc_point_sample: true, ..SensorParams::default() });
        p.state.twist = Twist { v: 2.0, v_lat: 0.0, omega: 0.1 };
        p.lateral_slip = lateral;
        run(&mut p, d, 0.3, 1e-3);
        // body-frame acceleration of C from the velocity change over a short step
        let before = p.state;
        let o = p.outputs(&d);
        let hh = 1e-6;
        p.advance(&d, hh).unwrap();
        let after = p.state;
        let rate = Twist {
            v: (after.twist.v - before.twist.v) / hh,
            v_lat: (after.twist.v_lat - before.twist.v_lat) / hh,
            omega: (after.twist.omega - before.twist.omega) / hh,
        };
        let want = crate::sensors::accelerometer_readings(&before.twist, &rate, &p.sensors.mounting.acc_positions);
        for i in 0..3 {
            for ax in 0..2 {
                assert!(
                    (o.acc[i][ax] - want[i][ax]).abs() < 1e-3 * want[i][ax].abs().max(1.0),
                    "lateral {lateral}: {:?} vs {want:?}",
                    o.acc
                );
            }
        }
        if !lateral {
            assert!((o.acc.iter().map(|a| a[1]).sum::<f64>() / 3.0 - before.twist.omega * before.twist.v).abs() < 1e-9);
        }
    }
}

#[test]
fn s3_force_drive_encoders_invert_the_developed_slip() {
    let pr = PlantParams::default();
    let d = Drive::TractiveForces { f_l: 30_000.0, f_r: 20_000.0 };
    let mut p = plant_at(Twist { v: 3.0, v_lat: 0.0, omega: 0.0 });
    run(&mut p, d, 0.5, 1e-3);
    let o = p.outputs(&d);
    let (r, e) = (pr.vehicle.r, pr.reg.v_eps);
    for (w, vt, sigma) in [(o.enc[0], o.v_l, o.forces.sigma_l), (o.enc[1], o.v_r, o.forces.sigma_r)] {
        assert!(w.is_finite() && w > 0.0);
        // slip_ratio(enc, V) reproduces the developed slip, and so the commanded force through eq. 23
        let back = crate::terramechanics::slip_ratio(w, vt, r, e);
        assert!((back - sigma).abs() < 1e-12, "{back} vs {sigma}");
    }
    assert!(o.enc[0] > o.enc[1]);
}

/// The default mounting with the GPS antenna at `arm`.
fn lever_arm(arm: [f64; 2]) -> SensorMounting {
    SensorMounting { gps_lever_arm: arm, ..SensorMounting::default() }
}

#[test]
fn s4_gps_lever_arm_rotates_with_the_plant_heading() {
    let d = sprockets(4.0, -4.0);
    let mut p = sensor_plant(SensorParams { mounting: lever_arm([1.5, -0.5]), ..SensorParams::default() });
    for _ in 0..200 {
        p.advance(&d, 5e-3).unwrap();
        let o = p.outputs(&d);
        let (s, c) = o.planar.pose.theta.sin_cos();
        let want = [o.planar.pose.x + 1.5 * c + 0.5 * s, o.planar.pose.y + 1.5 * s - 0.5 * c];
        assert!((o.gps[0] - want[0]).abs() < 1e-12 && (o.gps[1] - want[1]).abs() < 1e-12);
    }
    assert!(p.state.pose.theta > 1.0, "must have turned");
}

fn gps_run(h: f64, period: f64, t_end: f64, noise: f64) -> Vec<(u64, [f64; 2], f64, [f64; 2])> {
    // (index, held value, time, exact current antenna position) after every step
    let d = turn_drive(8.0, 0.8);
    let mut p = sensor_plant(SensorParams {
        gps_period: period,
        mounting: lever_arm([0.8, 0.3]),
        gps_noise_std: noise,
        seed: 3,
        ..SensorParams::default()
    });
    p.state.twist = Twist { v: 6.0, v_lat: 0.0, omega: 0.5 };
    let n = (t_end / h).round() as usize;
    let mut v = Vec::with_capacity(n);
    for _ in 0..n {
        p.advance(&d, h).unwrap();
        let o = p.outputs(&d);
        v.push((
            p.state.gps_hold.index,
            o.gps,
            p.state.time,
            gps_position(&p.state.pose, &p.sensors.mounting.gps_lever_arm),
        ));
    }
    v
}

#[test]
fn s5_gps_sample_and_hold_is_exact_and_step_independent() {
    let period = 0.05;
    let a = gps_run(1e-3, period, 1.0, 0.0);
    let b = gps_run(7e-4, period, 1.0, 0.0);
    // holds exactly between samples; index = floor(t / period)
    for run in [&a, &b] {
        for w in run.windows(2) {
            if w[0].0 == w[1].0 {
                assert_eq!(w[0].1, w[1].1, "held value changed without a new sample");
            } else {
                assert_eq!(w[1].0, w[0].0 + 1);
            }
        }
        for (k, _, t, _) in run.iter() {
            assert_eq!(*k, (t / period + 1e-6).floor() as u64, "t {t}");
        }
    }
    // with h = 1e-3 the sample instants are communication points: the held value is the position there
    for (k, g, t, exact) in a.iter() {
        if ((t / period) - *k as f64).abs() < 1e-6 {
            assert!((g[0] - exact[0]).abs() < 1e-12 && (g[1] - exact[1]).abs() < 1e-12);
        }
    }
    // the same sample index holds the same value whatever the step
    let mut compared = 0;
    let mut dev: f64 = 0.0;
    for (k, g, _, _) in b.iter() {
        if let Some((_, ga, _, _)) = a.iter().find(|x| x.0 == *k) {
            dev = dev.max((g[0] - ga[0]).abs()).max((g[1] - ga[1]).abs());
            compared += 1;
        }
    }
    eprintln!("s5: max deviation of held GPS between h = 1e-3 and 7e-4: {dev:e} m over {compared} steps");
    assert!(compared > 1000 && dev < 1e-9, "{dev}");
    assert!(a.last().unwrap().0 >= 19 && b.last().unwrap().0 >= 19);
}

#[test]
fn s6_gps_noise_is_per_sample_and_step_independent() {
    let a = gps_run(1e-3, 0.1, 0.6, 0.5);
    let b = gps_run(2.5e-3, 0.1, 0.6, 0.5);
    let c = gps_run(1e-3, 0.1, 0.6, 0.0);
    for (k, g, _, _) in b.iter() {
        let ga = a.iter().find(|x| x.0 == *k).unwrap().1;
        assert!((g[0] - ga[0]).abs() < 1e-9 && (g[1] - ga[1]).abs() < 1e-9);
    }
    // noisy held values are also constant between samples, and differ from the exact ones
    for w in a.windows(2) {
        if w[0].0 == w[1].0 {
            assert_eq!(w[0].1, w[1].1);
        }
    }
    let diff = a.iter().zip(c.iter()).map(|(x, y)| (x.1[0] - y.1[0]).abs()).fold(0.0, f64::max);
    assert!(diff > 0.05, "{diff}");
}

#[test]
fn s7_noise_reproducible_step_independent_and_exact_at_zero() {
    // Point samples, whose exact values do not depend on the step (the means do: see s13).
    let d = turn_drive(8.0, 0.8);
    let point = SensorParams { acc_point_sample: true, ..SensorParams::default() };
    let noisy = SensorParams { acc_noise_std: 0.2, gps_noise_std: 0.5, enc_noise_std: 0.1, seed: 11, ..point };
    let at_one = |sensors: SensorParams, h: f64| {
        let mut p = sensor_plant(sensors);
        run(&mut p, d, 1.0, h);
        (p.outputs(&d), p)
    };
    let (o1, p1) = at_one(noisy, 1e-3);
    let (o2, _) = at_one(noisy, 1e-4);
    let (o3, _) = at_one(noisy, 1e-3);
    let (o4, _) = at_one(SensorParams { seed: 12, ..noisy }, 1e-3);
    let (clean, _) = at_one(point, 1e-3);
    assert_eq!(time_tick(p1.state.time), 1_000_000);
    let flat = |o: &PlantOutputs| {
        [
            o.acc[0][0],
            o.acc[0][1],
            o.acc[1][0],
            o.acc[1][1],
            o.acc[2][0],
            o.acc[2][1],
            o.gps[0],
            o.gps[1],
            o.enc[0],
            o.enc[1],
        ]
    };
    assert_eq!(flat(&o1), flat(&o3), "same seed, same values");
    for (x, y) in flat(&o1).iter().zip(flat(&o2).iter()) {
        assert!((x - y).abs() < 1e-6, "step-independent: {x} vs {y}");
    }
    for ((x, y), z) in flat(&o1).iter().zip(flat(&o4).iter()).zip(flat(&clean).iter()) {
        assert_ne!(x, y, "different seed, different values");
        assert_ne!(x, z, "noise present");
    }
    // zero std: exactly the noise-free readings, computed independently
    let mut p = plant_at(Twist::default());
    run(&mut p, d, 1.0, 1e-3);
    let f = forces(&p.params, &p.state.twist, &d);
    let rate = twist_rate(&p.params, &p.state.twist, &f);
    let acc =
        crate::sensors::accelerometer_readings(&p.state.twist, &rate, &SensorParams::default().mounting.acc_positions);
    assert_eq!(clean.acc, acc);
    assert_eq!(clean.gps, [p.state.pose.x, p.state.pose.y]);
    // the physics does not depend on the noise
    assert_eq!(
        (o1.planar.pose.x, o1.planar.pose.y, o1.planar.pose.theta),
        (clean.planar.pose.x, clean.planar.pose.y, clean.planar.pose.theta)
    );
}

#[test]
fn s8_output_noise_statistics_over_many_ticks() {
    let std = 0.3;
    // (step, s; accelerometer sample period, s; point samples; the accelerometers' expected std):
    // a mean reading averages the samples within the step, a point sample is one
    let cases = [
        (1e-3, 1e-3, false, std),
        (1e-2, 1e-3, false, std * 0.1f64.sqrt()),
        (2e-2, 5e-3, false, std * 0.5),
        (1e-2, 1e-3, true, std),
        (1e-2, 0.0, false, std),
        (5e-4, 1e-3, false, std),
    ];
    for (h, period, point, acc_std) in cases {
        let sensors = SensorParams {
            acc_noise_std: std,
            acc_sample_period: period,
            acc_point_sample: point,
            enc_noise_std: std,
            seed: 99,
            ..SensorParams::default()
        };
        let [acc, enc] = noise_stds(sensors, h);
        for (c, sd) in acc.iter().enumerate() {
            assert!((sd - acc_std).abs() < 0.05 * acc_std, "h {h} period {period} point {point}: acc {c}: std {sd}");
        }
        for sd in enc.iter().take(2) {
            assert!((sd - std).abs() < 0.05 * std, "h {h}: encoder std {sd}");
        }
    }
}

/// The sample stds of the six accelerometer axes and the two encoders over 20 000 steps of `h` at
/// rest (where their exact readings are 0); the means are checked to be 0 within 5 standard errors.
fn noise_stds(sensors: SensorParams, h: f64) -> [[f64; 6]; 2] {
    let mut p = sensor_plant(sensors);
    let d = sprockets(0.0, 0.0); // at rest: exact readings are 0 (acc) and 0 (enc)
    let n = 20_000;
    let mut sums = [0.0f64; 8];
    let mut sq = [0.0f64; 8];
    for _ in 0..n {
        p.advance(&d, h).unwrap();
        let o = p.outputs(&d);
        let v = [o.acc[0][0], o.acc[0][1], o.acc[1][0], o.acc[1][1], o.acc[2][0], o.acc[2][1], o.enc[0], o.enc[1]];
        for c in 0..8 {
            sums[c] += v[c];
            sq[c] += v[c] * v[c];
        }
    }
    let mut out = [[0.0; 6]; 2];
    for c in 0..8 {
        let mean = sums[c] / n as f64;
        let sd = (sq[c] / n as f64 - mean * mean).sqrt();
        assert!(mean.abs() < 5.0 * sd / (n as f64).sqrt(), "channel {c}: mean {mean}");
        out[c / 6][c % 6] = sd;
    }
    out
}

#[test]
fn s9_clone_and_serde_carry_time_gps_hold_and_last_step_bit_identically() {
    let d = turn_drive(8.0, 0.8);
    let other = sprockets(3.0, -2.0);
    // (point samples?, time run before the round trip: 0 = before the first step)
    for (point, t_before) in [(false, 0.5), (true, 0.5), (false, 0.0), (true, 0.0)] {
        let mut p = sensor_plant(SensorParams {
            gps_period: 0.033,
            gps_noise_std: 0.1,
            acc_noise_std: 0.1,
            seed: 5,
            acc_point_sample: point,
            ..SensorParams::default()
        });
        run(&mut p, d, t_before, 1e-3);
        let bytes = postcard::to_stdvec(&p).unwrap();
        let mut restored: Plant = postcard::from_bytes(&bytes).unwrap();
        let mut cloned = p.clone();
        assert_eq!(restored, p);
        assert_eq!(postcard::to_stdvec(&restored).unwrap(), bytes, "the serialised form (bits) is the same");
        assert_eq!(restored.state.last_step.is_some(), t_before > 0.0);
        let out = |q: &Plant| postcard::to_stdvec(&q.outputs(&other)).unwrap();
        assert_eq!(out(&p), out(&restored));
        for _ in 0..300 {
            p.advance(&d, 7e-4).unwrap();
            restored.advance(&d, 7e-4).unwrap();
            cloned.advance(&d, 7e-4).unwrap();
        }
        assert_eq!(restored, p);
        let bytes = postcard::to_stdvec(&p).unwrap();
        assert_eq!(postcard::to_stdvec(&restored).unwrap(), bytes);
        assert_eq!(postcard::to_stdvec(&cloned).unwrap(), bytes);
        assert_eq!(out(&p), out(&restored));
        assert_eq!(out(&p), out(&cloned));
    }
}

// ---- accelerometer means over the step (the default) ----

/// Point sample of the accelerometers at `p`'s state under the drive `d` acting now (the physics
/// of `accelerometer_readings`, checked in `sensors` against the second derivative of a point).
fn point_sample(p: &Plant, d: &Drive) -> [[f64; 2]; 3] {
    let f = forces(&p.params, &p.state.twist, d);
    let mut rate = twist_rate(&p.params, &p.state.twist, &f);
    if !p.lateral_slip {
        rate.v_lat = 0.0;
    }
    crate::sensors::accelerometer_readings(&p.state.twist, &rate, &p.sensors.mounting.acc_positions)
}

/// Composite Simpson over `n` (even) equal sub-intervals of `h`: `(h / 3n) (g_0 + 4 g_1 + 2 g_2 + ... + g_n)`.
fn simpson(samples: &[f64], h: f64) -> f64 {
    let n = samples.len() - 1;
    assert!(samples.len() >= 3 && samples.len() % 2 == 1, "an even number of sub-intervals");
    let inner: f64 = samples[1..n].iter().enumerate().map(|(j, g)| if j % 2 == 0 { 4.0 * g } else { 2.0 * g }).sum();
    h / (3.0 * n as f64) * (samples[0] + inner + samples[n])
}

/// Time series of `f(plant)` at `n + 1` equally spaced points over a fine run of `h` from `p`'s
/// state, and the plant at the end.
fn fine_run<T>(p: &Plant, d: &Drive, h: f64, n: usize, f: impl Fn(&Plant) -> T) -> (Vec<T>, Plant) {
    let mut q = p.clone();
    let mut v = Vec::with_capacity(n + 1);
    v.push(f(&q));
    for _ in 0..n {
        q.advance(d, h / n as f64).unwrap();
        v.push(f(&q));
    }
    (v, q)
}

/// Mean accelerometer readings of one step of `h` from `p`'s state, and the plant at its end.
fn mean_over(p: &Plant, d: &Drive, h: f64) -> ([[f64; 2]; 3], Plant) {
    let mut q = p.clone();
    q.sensors.acc_point_sample = false;
    q.advance(d, h).unwrap();
    (q.sensor_readings().0, q)
}

/// Composite-Simpson error allowed on the reference average, m/s^2. Simpson is only second order
/// across the kinks of the regularised Coulomb laws (in the first step from rest the track speed
/// passes v_fric); with >= 20 000 sub-intervals the average of the rate reproduces the fine run's
/// own velocity change to < 1e-8 m/s^2, and this floor leaves a factor 10.
const SIMPSON_FLOOR: f64 = 1e-7;

/// How far the mean over a step of `h` may be from the reference average because the plant's own
/// trajectory is only as exact as its integrator: the integrals of the step err by what the end
/// states of the plant's step (`a`) and of the fine run (`b`) differ. The velocity changes enter
/// directly, the yaw rate's weighted by the lever arm |r|; the heading's error is that of the
/// integral of omega, which the quadratures weigh by |v| (omega v, omega v_lat) and 2 |omega| |r|
/// (omega^2); the position's error that of the integral of the velocity, weighed by |omega|.
/// A factor 2 of margin, plus `floor` (the reference's own error).
fn trajectory_bound(start: &Plant, a: &Plant, b: &Plant, h: f64, floor: f64) -> f64 {
    let (sa, sb) = (&a.state, &b.state);
    let tw = [start.state.twist, sa.twist];
    let v = tw.iter().map(|t| t.v.hypot(t.v_lat)).fold(0.0, f64::max);
    let w = tw.iter().map(|t| t.omega.abs()).fold(0.0, f64::max);
    let r = a.sensors.mounting.acc_positions.iter().map(|r| r[0].hypot(r[1])).fold(0.0, f64::max);
    let e_v = (sa.twist.v - sb.twist.v).abs() + (sa.twist.v_lat - sb.twist.v_lat).abs();
    let e_w = (sa.twist.omega - sb.twist.omega).abs();
    let e_th = (sa.pose.theta - sb.pose.theta).abs();
    let e_p = (sa.pose.x - sb.pose.x).hypot(sa.pose.y - sb.pose.y);
    2.0 * (e_v + r * e_w + (v + 2.0 * w * r) * e_th + w * e_p) / h + floor
}

/// Rounding allowed when two ways of averaging the same trajectory are compared, m/s^2.
const ROUNDING_FLOOR: f64 = 1e-9;

/// `[a_Cx, a_Cy, omega', omega^2]` from the readings of a triangle centred on C (sum of r_i = 0),
/// by projecting `a_i = a_C + omega' E r_i - omega^2 r_i` on 1, E r_i and r_i.
fn decompose(acc: &[[f64; 2]; 3], pos: &[[f64; 2]; 3]) -> [f64; 4] {
    let r2: f64 = pos.iter().map(|r| r[0] * r[0] + r[1] * r[1]).sum();
    let a_c = [acc.iter().map(|a| a[0]).sum::<f64>() / 3.0, acc.iter().map(|a| a[1]).sum::<f64>() / 3.0];
    let wd = acc.iter().zip(pos).map(|(a, r)| a[1] * r[0] - a[0] * r[1]).sum::<f64>() / r2;
    let w2 = -acc.iter().zip(pos).map(|(a, r)| a[0] * r[0] + a[1] * r[1]).sum::<f64>() / r2;
    [a_c[0], a_c[1], wd, w2]
}

fn mean_cases() -> [(&'static str, Drive); 3] {
    [("straight", sprockets(16.0, 16.0)), ("turn-in", sprockets(17.0, 13.0)), ("spin", sprockets(4.0, -4.0))]
}

#[test]
fn s11_mean_reading_is_the_time_average_of_point_samples_on_a_fine_run() {
    const N: usize = 20_000; // sub-intervals: 5e-8 s (h = 1e-3) or 5e-7 s (h = 1e-2)
    let tight = Tolerances { rtol: 1e-11, atol: 1e-12, ..Tolerances::default() };
    for (name, d) in mean_cases() {
        for (h, tol) in [(1e-3, Tolerances::default()), (1e-2, Tolerances::default()), (1e-3, tight)] {
            // the step from rest and two steps later in the transient
            for t_start in [0.0, 0.05, 0.3] {
                let mut p = plant_at(Twist::default());
                p.tol = tol;
                run(&mut p, d, t_start, h);
                let (mean, coarse) = mean_over(&p, &d, h);
                let (series, fine) = fine_run(&p, &d, h, N, |q| point_sample(q, &d));
                let mut worst: f64 = 0.0;
                for i in 0..3 {
                    for ax in 0..2 {
                        let g: Vec<f64> = series.iter().map(|a| a[i][ax]).collect();
                        let want = simpson(&g, h) / h;
                        worst = worst.max((mean[i][ax] - want).abs());
                    }
                }
                let bound = trajectory_bound(&p, &coarse, &fine, h, SIMPSON_FLOOR);
                eprintln!(
                    "s11 {name} h {h} rtol {} t {t_start}: |mean - Simpson| {worst:e} m/s^2 ({:.2} of the bound)",
                    tol.rtol,
                    worst / bound
                );
                assert!(worst <= bound, "{name} h {h} t {t_start}: {worst:e} > {bound:e}");
            }
        }
    }
}

#[test]
fn s12_means_are_additive_over_consecutive_steps() {
    for (name, d) in mean_cases() {
        for h in [1e-3, 1e-2] {
            for t_start in [0.0, 0.05, 0.3] {
                let mut p = plant_at(Twist::default());
                run(&mut p, d, t_start, h);
                let (one, coarse) = mean_over(&p, &d, h);
                let mut q = p.clone();
                let mut sum = [[0.0; 2]; 3];
                for _ in 0..10 {
                    q.advance(&d, h / 10.0).unwrap();
                    let m = q.sensor_readings().0;
                    for i in 0..3 {
                        for ax in 0..2 {
                            sum[i][ax] += m[i][ax] / 10.0;
                        }
                    }
                }
                let worst = (0..6).map(|k| (one[k / 2][k % 2] - sum[k / 2][k % 2]).abs()).fold(0.0, f64::max);
                let bound = trajectory_bound(&p, &coarse, &q, h, ROUNDING_FLOOR);
                eprintln!("s12 {name} h {h} t {t_start}: |mean(h) - mean of 10 x h/10| {worst:e} (bound {bound:e})");
                assert!(worst <= bound, "{name} h {h} t {t_start}: {worst:e} > {bound:e}");
            }
        }
    }
}

#[test]
fn s13_steady_turn_mean_equals_point_sample_equals_closed_form_and_noise_is_the_same() {
    let d = turn_drive(8.0, 0.8);
    let mut p = plant_at(Twist::default());
    run(&mut p, d, 15.0, 1e-3);
    for h in [1e-3, 1e-2] {
        let mut m = p.clone();
        m.advance(&d, h).unwrap();
        let mut pt = m.clone();
        pt.sensors.acc_point_sample = true;
        let (mean, point) = (m.outputs(&d).acc, pt.outputs(&d).acc);
        // steady: a_C = (-omega v_lat, omega v), a_i = a_C - omega^2 r_i
        let Twist { v, v_lat, omega: w } = m.state.twist;
        for (i, r) in m.sensors.mounting.acc_positions.iter().enumerate() {
            let want = [-w * v_lat - w * w * r[0], w * v - w * w * r[1]];
            for ax in 0..2 {
                // settled: the twist rates are < 1e-6 (t3), which bounds both deviations
                assert!((mean[i][ax] - want[ax]).abs() < 1e-5, "h {h}: mean {mean:?} vs {want:?}");
                assert!((point[i][ax] - want[ax]).abs() < 1e-5, "h {h}: point {point:?} vs {want:?}");
                assert!((mean[i][ax] - point[i][ax]).abs() < 1e-6, "h {h}: {mean:?} vs {point:?}");
            }
        }
        // noise: the same draw (channel, tick of t_k) in both modes, one per reading; the mean of
        // h / 1 ms samples has sqrt(1 ms / h) of a sample's noise, the point sample all of it
        let noisy = SensorParams { acc_noise_std: 0.1, seed: 21, ..m.sensors };
        let (mut mn, mut pn) = (m.clone(), pt.clone());
        mn.sensors = noisy;
        pn.sensors = SensorParams { acc_point_sample: true, ..noisy };
        let (mean_n, point_n) = (mn.outputs(&d).acc, pn.outputs(&d).acc);
        for i in 0..3 {
            for ax in 0..2 {
                let draw = 0.1 * crate::sensors::standard_normal(21, channel::ACC[i][ax], time_tick(m.state.time));
                let averaged = draw * (1e-3 / h).sqrt();
                assert!((mean_n[i][ax] - mean[i][ax] - averaged).abs() < 1e-14);
                assert!((point_n[i][ax] - point[i][ax] - draw).abs() < 1e-14);
            }
        }
    }
}

#[test]
fn s14_pure_moment_tangential_part_of_the_mean_is_the_yaw_rate_change_over_h() {
    // F_l = -F_r from rest: no net force, the vehicle spins up about C (a_C = 0) with a yaw
    // acceleration that is constant once the Coulomb ramps are passed.
    let d = Drive::TractiveForces { f_l: 60_000.0, f_r: -60_000.0 };
    for h in [1e-3f64, 1e-2] {
        let mut p = plant_at(Twist::default());
        let pos = p.sensors.mounting.acc_positions;
        let n = (0.5 / h).round() as usize;
        let mut worst_radial: f64 = 0.0;
        let mut w_prev = 0.0;
        for k in 0..n {
            let w0 = p.state.twist.omega;
            p.advance(&d, h).unwrap();
            let w1 = p.state.twist.omega;
            let acc = p.sensor_readings().0;
            let [ax, ay, wd, w2] = decompose(&acc, &pos);
            assert!(ax.abs() < 1e-9 && ay.abs() < 1e-9, "h {h} step {k}: a_C = ({ax}, {ay})");
            let want = (w1 - w0) / h;
            assert!((wd - want).abs() < 1e-9 * want.abs().max(1.0), "h {h} step {k}: {wd} vs {want}");
            // the reading itself: a_C + (delta omega / h) E r_i - mean(omega^2) r_i
            for (a, r) in acc.iter().zip(pos.iter()) {
                let t = [a[0] + w2 * r[0], a[1] + w2 * r[1]];
                assert!((t[0] + want * r[1]).abs() < 1e-9 && (t[1] - want * r[0]).abs() < 1e-9, "{a:?}");
            }
            // radial part: the mean of omega^2 for a linear omega(t) is (w0^2 + w0 w1 + w1^2)/3; a
            // curvature omega'' = beta adds -omega_bar beta h^2 / 6, with beta h^2 estimated by the
            // second difference of omega over the last two steps (past 0.1 s, when the yaw
            // acceleration has settled; a factor 2 of margin)
            if k as f64 * h >= 0.1 {
                let lin = (w0 * w0 + w0 * w1 + w1 * w1) / 3.0;
                let curvature = 0.5 * (w0 + w1).abs() * (w1 - 2.0 * w0 + w_prev).abs() / 6.0;
                worst_radial = worst_radial.max((w2 - lin).abs());
                assert!((w2 - lin).abs() <= 2.0 * curvature + 1e-12, "h {h} step {k}: {w2} vs {lin} ({curvature:e})");
            }
            w_prev = w0;
        }
        let spun = p.state.twist.omega;
        eprintln!("s14 h {h}: omega {spun} after 0.5 s, mean omega^2 vs linear-omega closed form {worst_radial:e}");
        assert!(spun > 0.5, "{spun}");
    }
}

#[test]
fn s15_before_the_first_step_readings_are_the_steady_twist_whatever_the_commands() {
    let pr = PlantParams::default();
    let (b, rad) = (pr.vehicle.b, pr.vehicle.r);
    let drives = [
        sprockets(17.0, 13.0),
        sprockets(0.0, 0.0),
        sprockets(-40.0, 25.0),
        Drive::TractiveForces { f_l: 1e5, f_r: -1e5 },
        Drive::TractiveForces { f_l: 0.0, f_r: 0.0 },
    ];
    let twists = [
        Twist::default(),
        Twist { v: 5.0, v_lat: 0.0, omega: 0.7 },
        Twist { v: -2.0, v_lat: 0.0, omega: -1.2 },
        Twist { v: 3.0, v_lat: 0.4, omega: 0.5 },
    ];
    for tw in twists {
        for point in [false, true] {
            for noise in [0.0, 0.3] {
                let sensors = SensorParams {
                    acc_point_sample: point,
                    acc_noise_std: noise,
                    enc_noise_std: noise,
                    seed: 2,
                    ..SensorParams::default()
                };
                let mut p = sensor_plant(sensors);
                p.state.twist = tw;
                p.set_start_time(2.5);
                // a step of length 0 is no step
                p.advance(&drives[0], 0.0).unwrap();
                assert_eq!(p.state.last_step, None);
                let first = p.outputs(&drives[0]);
                for d in drives {
                    let o = p.outputs(&d);
                    let bits = |o: &PlantOutputs| (o.acc.map(|a| a.map(f64::to_bits)), o.enc.map(f64::to_bits));
                    assert_eq!(bits(&o), bits(&first), "{tw:?} {d:?}: the commands must not matter");
                }
                let (acc, _, enc) = p.sensor_readings();
                assert_eq!((acc, enc), (first.acc, first.enc));
                let Twist { v, v_lat, omega: w } = tw;
                let tick = time_tick(2.5);
                for (i, r) in p.sensors.mounting.acc_positions.iter().enumerate() {
                    let want = [-w * v_lat - w * w * r[0], w * v - w * w * r[1]];
                    for ax in 0..2 {
                        let draw = noise * crate::sensors::standard_normal(2, channel::ACC[i][ax], tick);
                        assert!((acc[i][ax] - draw - want[ax]).abs() < 1e-14, "{tw:?}: {acc:?} vs {want:?}");
                    }
                }
                let want = [(v + 0.5 * b * w) / rad, (v - 0.5 * b * w) / rad];
                let draws =
                    [channel::ENC_L, channel::ENC_R].map(|c| noise * crate::sensors::standard_normal(2, c, tick));
                for s in 0..2 {
                    assert!((enc[s] - draws[s] - want[s]).abs() < 1e-14, "{tw:?}: {enc:?} vs {want:?}");
                }
            }
        }
    }
}

#[test]
fn s16_without_lateral_slip_the_mean_lateral_part_at_c_is_the_mean_of_omega_vx() {
    const N: usize = 20_000;
    let d = sprockets(14.0, 11.0);
    for h in [1e-3, 1e-2] {
        for t_start in [0.0, 0.05, 0.3] {
            let mut p = plant_at(Twist { v: 2.0, v_lat: 0.0, omega: 0.1 });
            p.lateral_slip = false;
            run(&mut p, d, t_start, h);
            let (mean, coarse) = mean_over(&p, &d, h);
            assert_eq!(coarse.state.twist.v_lat, 0.0);
            let (w_vx, fine) = fine_run(&p, &d, h, N, |q| q.state.twist.omega * q.state.twist.v);
            let want = simpson(&w_vx, h) / h;
            let [_, ay, _, _] = decompose(&mean, &p.sensors.mounting.acc_positions);
            let bound = trajectory_bound(&p, &coarse, &fine, h, SIMPSON_FLOOR);
            eprintln!("s16 h {h} t {t_start}: mean a_Cy {ay} vs mean omega v {want}, |diff| {:e}", (ay - want).abs());
            assert!((ay - want).abs() <= bound, "h {h} t {t_start}: {ay} vs {want} (bound {bound:e})");
        }
    }
}

#[test]
fn s17_turn_in_point_samples_alias_the_means_telescope() {
    // Sprockets 17/13 from rest, 1 ms steps: the yaw sticks until the turning moment beats the
    // footprint friction and breaks loose near 0.11 s. Over windows [t_a, t_b], the yaw
    // acceleration read from the accelerometers (projection over the triangle, as a least-squares
    // strapdown does), summed over the steps, against the change of the yaw rate.
    let d = sprockets(17.0, 13.0);
    let h = 1e-3;
    let mut p = plant_at(Twist::default());
    let pos = p.sensors.mounting.acc_positions;
    let (mut omega, mut wd_mean, mut wd_point) = (vec![0.0], vec![], vec![]);
    let (mut max_diff, mut max_at) = (0.0f64, 0.0);
    for _ in 0..500 {
        p.advance(&d, h).unwrap();
        let mean = p.sensor_readings().0;
        let mut q = p.clone();
        q.sensors.acc_point_sample = true;
        let point = q.sensor_readings().0;
        omega.push(p.state.twist.omega);
        wd_mean.push(decompose(&mean, &pos)[2]);
        wd_point.push(decompose(&point, &pos)[2]);
        for k in 0..6 {
            let diff = (mean[k / 2][k % 2] - point[k / 2][k % 2]).abs();
            if diff > max_diff {
                (max_diff, max_at) = (diff, p.state.time);
            }
        }
    }
    eprintln!("s17: max |point - mean| {max_diff:.3} m/s^2 at t = {max_at:.3} s");
    for (a, b) in [(0, 100), (100, 110), (100, 120), (110, 130), (100, 300), (0, 500)] {
        let truth = omega[b] - omega[a];
        let sum_mean: f64 = wd_mean[a..b].iter().sum::<f64>() * h;
        let sum_point: f64 = wd_point[a..b].iter().sum::<f64>() * h;
        eprintln!(
            "s17 [{:.2}, {:.2}] s: delta omega {truth:.6} rad/s; sum of yaw accelerations times h: \
             means {:.6} ({:.4}), point samples {:.6} ({:.4})",
            a as f64 * h,
            b as f64 * h,
            sum_mean,
            sum_mean / truth,
            sum_point,
            sum_point / truth
        );
        assert!((sum_mean - truth).abs() < 1e-9 * truth.abs().max(1.0), "{sum_mean} vs {truth}");
    }
}

#[test]
fn s10_start_time_and_bad_sensor_parameters() {
    let d = sprockets(10.0, 10.0);
    let mut p = sensor_plant(SensorParams { gps_period: 0.1, ..SensorParams::default() });
    p.state.pose = Pose { x: 1.0, y: 2.0, theta: 0.0 };
    p.set_start_time(5.0);
    assert_eq!(p.state.gps_hold, GpsHold { index: 0, pose: p.state.pose });
    assert_eq!(p.outputs(&d).gps, [1.0, 2.0]);
    run(&mut p, d, 0.25, 1e-3);
    assert!((p.state.time - 5.25).abs() < 1e-12);
    assert_eq!(p.state.gps_hold.index, 2);
    let mut q = p.clone();
    q.sensors.gps_period = -1.0;
    let q0 = q.clone();
    assert!(matches!(q.advance(&d, 1e-3), Err(PlantError::InvalidParameters(e)) if e.contains("gps_period")));
    assert_eq!(q, q0);
    // a failed step leaves the time and the hold untouched
    let mut q = p.clone();
    q.tol.max_steps_per_call = 1;
    let q0 = q.clone();
    assert!(q.advance(&sprockets(100.0, -100.0), 10.0).is_err());
    assert_eq!(q, q0);
    // huge step with a tiny period: one split, no hang
    let mut q = sensor_plant(SensorParams { gps_period: 1e-9, ..SensorParams::default() });
    q.advance(&d, 0.5).unwrap();
    assert_eq!(q.state.gps_hold.index, gps_sample_index(0.5, 0.0, 1e-9));
}
