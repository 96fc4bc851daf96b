use super::*;
use crate::testsim::{readings, trajectory, Noise, Paper, Profile, Rng, Slalom, Truth};

const H: f64 = 1e-3;
const N: usize = 10_000;

/// One closed-loop-free run of the estimator against a synthetic truth.
struct Run {
    gps_every: usize,
    noise: Noise,
    seed: u64,
    dropout: Option<(f64, f64)>,
    geometry: SensorGeometry,
    init: InitialState,
    tweak: fn(&mut FilterSettings),
}

impl Default for Run {
    fn default() -> Self {
        Run {
            gps_every: 1,
            noise: Noise::default(),
            seed: 7,
            dropout: None,
            geometry: SensorGeometry::default(),
            init: InitialState::default(),
            tweak: |_| {},
        }
    }
}

/// Per-sample errors: (t, position error, heading error, yaw-rate error, v error, estimate).
type Sample = (f64, f64, f64, f64, f64, Estimate);
type Trace = Vec<Sample>;

fn run<P: Profile>(p: &P, cfg: &Run) -> Trace {
    let truth = trajectory(p, H, N);
    let mut settings = FilterSettings::from_sensor_noise(cfg.noise.acc, cfg.noise.gps, cfg.noise.enc);
    (cfg.tweak)(&mut settings);
    let mut est = Estimator::new(cfg.geometry.clone(), settings, cfg.init.clone()).unwrap();
    let mut rng = Rng::new(cfg.seed);
    let mut held = [0.0; 2];
    let mut out = Vec::with_capacity(N + 1);
    for (k, tr) in truth.iter().enumerate() {
        let dropped = cfg.dropout.is_some_and(|(a, b)| tr.t >= a && tr.t < b);
        let new = k % cfg.gps_every == 0 && !dropped;
        let (r, fix) = readings(&cfg.geometry, tr, &cfg.noise, &mut rng, if new { None } else { Some(held) });
        held = fix;
        let e = est.estimate(&r);
        if k % 997 == 0 {
            assert_eq!(est.estimate(&r), e, "estimate() must be pure");
        }
        out.push(errors(tr, &e));
        if k < N {
            est.step(&r, H).unwrap();
        }
    }
    out
}

fn errors(tr: &Truth, e: &Estimate) -> Sample {
    (tr.t, (e.x - tr.x).hypot(e.y - tr.y), e.theta - tr.theta, e.omega - tr.omega, e.v - tr.v, *e)
}

fn max_abs(tr: &Trace, f: impl Fn(&Sample) -> f64) -> f64 {
    tr.iter().map(|s| f(s).abs()).fold(0.0, f64::max)
}

fn rms(tr: &Trace, t0: f64, t1: f64, f: impl Fn(&Sample) -> f64) -> f64 {
    let sel: Vec<f64> = tr.iter().filter(|s| s.0 >= t0 && s.0 <= t1).map(|s| f(s).powi(2)).collect();
    (sel.iter().sum::<f64>() / sel.len() as f64).sqrt()
}

#[test]
fn scenario_is_the_papers() {
    let truth = trajectory(&Paper, H, N);
    let last = truth.last().unwrap();
    assert!((last.v - 8.0).abs() < 0.01 && (last.omega + 0.8).abs() < 0.01, "{last:?}");
    let max_vl = truth.iter().map(|t| t.v_lat.abs()).fold(0.0, f64::max);
    let max_w = truth.iter().map(|t| t.omega.abs()).fold(0.0, f64::max);
    assert!(max_vl > 1.5 && max_vl < 1.7 && max_w > 0.75 && max_w < 1.1, "{max_vl} {max_w}");
    assert!(truth.iter().any(|t| t.omega > 0.2) && truth.iter().any(|t| t.omega < -0.2), "yaw rate changes sign");
}

#[test]
fn noise_free_within_1mm_and_1mrad() {
    // (gps every n steps, lever arm)
    let cases = [(1usize, [0.0, 0.0]), (100, [0.0, 0.0]), (100, [-1.5, 0.4]), (1, [0.7, -0.3])];
    for (every, arm) in cases {
        let cfg = Run {
            gps_every: every,
            geometry: SensorGeometry { gps_lever_arm: arm, ..Default::default() },
            ..Default::default()
        };
        for (name, tr) in [("paper", run(&Paper, &cfg)), ("slalom", run(&Slalom, &cfg))] {
            let (p, th, w) = (max_abs(&tr, |s| s.1), max_abs(&tr, |s| s.2), max_abs(&tr, |s| s.3));
            println!("{name} gps every {every} arm {arm:?}: max pos {p:.2e} m, heading {th:.2e} rad, omega {w:.2e} rad/s, v {:.2e}", max_abs(&tr, |s| s.4));
            assert!(p < 1e-3 && th < 1e-3, "{name} gps every {every} arm {arm:?}: pos {p}, heading {th}");
        }
    }
}

#[test]
#[allow(clippy::type_complexity)]
fn encoder_ablation_report() {
    // not a requirement: how much the encoders (slip treated as coloured noise) cost or help
    let noise = Noise { acc: 0.02, gps: 0.02, enc: 0.01 };
    let cases: [(&str, fn(&mut FilterSettings)); 2] =
        [("with encoders", |_| {}), ("without encoders", |s| s.use_encoders = false)];
    for (name, tweak) in cases {
        for (label, cfg) in [
            ("exact, gps 0.1 s", Run { gps_every: 100, tweak, ..Default::default() }),
            ("noisy, gps 0.1 s", Run { gps_every: 100, noise, seed: 1, tweak, ..Default::default() }),
            (
                "noisy, 2 s dropout",
                Run { gps_every: 100, noise, seed: 1, dropout: Some((4.0, 6.0)), tweak, ..Default::default() },
            ),
        ] {
            let tr = run(&Paper, &cfg);
            println!(
                "{name}, {label}: max pos {:.2e} m, rms pos [2,10] {:.2e} m, max heading {:.2e} rad, max v {:.2e} m/s",
                max_abs(&tr, |s| s.1),
                rms(&tr, 2.0, 10.0, |s| s.1),
                max_abs(&tr, |s| s.2),
                max_abs(&tr, |s| s.4)
            );
        }
    }
}

#[test]
fn noisy_rms_within_budget() {
    let noise = Noise { acc: 0.02, gps: 0.02, enc: 0.01 };
    for seed in [1u64, 2, 3] {
        let cfg = Run { gps_every: 100, noise, seed, ..Default::default() };
        let tr = run(&Paper, &cfg);
        let (p, th, w) = (rms(&tr, 2.0, 10.0, |s| s.1), rms(&tr, 2.0, 10.0, |s| s.2), rms(&tr, 2.0, 10.0, |s| s.3));
        println!(
            "noisy seed {seed}: rms pos {p:.2e} m, heading {:.3} deg, omega {w:.2e} rad/s, v {:.2e} m/s",
            th.to_degrees(),
            rms(&tr, 2.0, 10.0, |s| s.4)
        );
        assert!(p < 0.02 && th.to_degrees() < 0.5 && w < 0.02, "seed {seed}: {p} {th} {w}");
    }
}

#[test]
fn yaw_rate_sign_through_zero_crossings() {
    let noise = Noise { acc: 0.02, gps: 0.02, enc: 0.01 };
    for (name, cfg) in [("exact", Run::default()), ("noisy", Run { gps_every: 100, noise, ..Default::default() })] {
        let tr = run(&Slalom, &cfg);
        let truth = trajectory(&Slalom, H, N);
        let crossings = truth.windows(2).filter(|w| w[0].omega.signum() != w[1].omega.signum()).count();
        assert!(crossings >= 3, "{crossings}");
        for (s, t) in tr.iter().zip(&truth) {
            if t.omega.abs() > 0.05 {
                assert_eq!(s.5.omega.signum(), t.omega.signum(), "{name} t = {}: {} vs {}", s.0, s.5.omega, t.omega);
            }
        }
        let w = max_abs(&tr, |s| s.3);
        println!("{name} slalom: max omega error {w:.2e}");
        assert!(w < if name == "exact" { 1e-4 } else { 0.05 }, "{name}: {w}");
    }
}

#[test]
fn gps_dropout_degrades_gracefully_and_recovers() {
    let noise = Noise { acc: 0.02, gps: 0.02, enc: 0.01 };
    let cfg = Run { gps_every: 100, noise, dropout: Some((4.0, 6.0)), ..Default::default() };
    let tr = run(&Paper, &cfg);
    let at = |t: f64| tr.iter().find(|s| s.0 >= t - 1e-9).unwrap();
    let during = tr.iter().filter(|s| s.0 >= 4.0 && s.0 < 6.0).map(|s| s.1).fold(0.0, f64::max);
    let after = rms(&tr, 7.0, 10.0, |s| s.1);
    let (sd4, sd6, sd8) = (
        at(4.0).5.std_x.hypot(at(4.0).5.std_y),
        at(5.999).5.std_x.hypot(at(5.999).5.std_y),
        at(8.0).5.std_x.hypot(at(8.0).5.std_y),
    );
    println!("dropout: max pos err during {during:.3e} m, rms after {after:.3e} m, pos std {sd4:.2e} -> {sd6:.2e} -> {sd8:.2e}");
    assert!(during < 0.1, "{during}");
    assert!(after < 0.02, "{after}");
    assert!(sd6 > 2.0 * sd4 && sd8 < sd6, "{sd4} {sd6} {sd8}");
}

#[test]
fn wrong_initial_heading_converges() {
    // 3 deg off with a matching std: the turn and the acceleration make heading observable through GPS
    let init = InitialState { theta: 0.05, theta_std: 0.1, ..Default::default() };
    let cfg = Run { gps_every: 100, init, ..Default::default() };
    let tr = run(&Paper, &cfg);
    let late = tr.iter().filter(|s| s.0 > 5.0).map(|s| s.2.abs()).fold(0.0, f64::max);
    println!("initial heading 0.05 rad off: max heading error after 5 s {late:.2e}");
    assert!(late < 2e-3, "{late}");
}

fn rest_readings() -> Readings {
    Readings { acc: [[0.0; 2]; 3], gps: [3.0, -2.0], gps_new: true, enc: [0.0; 2] }
}

#[test]
fn first_fix_initialises_and_estimate_is_pure() {
    let g = SensorGeometry { gps_lever_arm: [1.0, 0.0], ..Default::default() };
    let init = InitialState { theta: std::f64::consts::FRAC_PI_2, ..Default::default() };
    let est = Estimator::new(g, FilterSettings::default(), init).unwrap();
    assert!(!est.is_initialised());
    let r = rest_readings();
    let e = est.estimate(&r);
    // antenna 1 m ahead, heading +y: C is 1 m behind the antenna in -y
    assert!((e.x - 3.0).abs() < 1e-9 && (e.y + 3.0).abs() < 1e-9, "{e:?}");
    assert_eq!(e.alpha, 0.0);
    assert_eq!(est.estimate(&r), e);
    let mut s = est.clone();
    s.step(&r, H).unwrap();
    assert!(s.is_initialised());
    let e2 = s.estimate(&Readings { gps_new: false, ..r });
    assert!((e2.x - 3.0).abs() < 1e-9 && (e2.y + 3.0).abs() < 1e-9, "{e2:?}");
}

#[test]
fn errors_on_bad_input() {
    let mut est =
        Estimator::new(SensorGeometry::default(), FilterSettings::default(), InitialState::default()).unwrap();
    let bad = [
        Readings { acc: [[0.0, f64::NAN], [0.0; 2], [0.0; 2]], ..rest_readings() },
        Readings { gps: [f64::INFINITY, 0.0], ..rest_readings() },
        Readings { enc: [0.0, f64::NAN], ..rest_readings() },
    ];
    for r in bad {
        assert!(est.step(&r, H).unwrap_err().contains("not finite"));
        assert!(est.try_estimate(&r).is_err());
        let e = est.estimate(&r); // falls back, never panics
        assert!(e.x.is_finite());
    }
    assert!(est.step(&rest_readings(), f64::NAN).is_err());
    assert!(est.step(&rest_readings(), -1.0).is_err());
    let geo = SensorGeometry { acc_positions: [[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]], ..Default::default() };
    assert!(Estimator::new(geo, FilterSettings::default(), InitialState::default()).unwrap_err().contains("collinear"));
    let s = FilterSettings { gps_std: -1.0, ..Default::default() };
    assert!(Estimator::new(SensorGeometry::default(), s, InitialState::default()).unwrap_err().contains("gps_std"));
    let i = InitialState { theta: f64::NAN, ..Default::default() };
    assert!(Estimator::new(SensorGeometry::default(), FilterSettings::default(), i).is_err());
    let g = SensorGeometry { tread: 0.0, ..Default::default() };
    assert!(Estimator::new(g, FilterSettings::default(), InitialState::default()).is_err());
}

#[test]
fn long_steps_and_long_outage_stay_finite() {
    // 0.1 s communication steps, no GPS after the first fix for 60 s, at rest with noisy sensors
    let mut est = Estimator::new(
        SensorGeometry::default(),
        FilterSettings::from_sensor_noise(0.02, 0.02, 0.01),
        InitialState::default(),
    )
    .unwrap();
    let mut rng = Rng::new(5);
    let mut r = rest_readings();
    for k in 0..600 {
        r.acc = [[0.02 * rng.gauss(), 0.02 * rng.gauss()]; 3];
        r.gps_new = k == 0;
        est.step(&r, 0.1).unwrap();
    }
    let e = est.estimate(&r);
    assert!(e.x.is_finite() && e.std_x > 0.02 && (e.x - 3.0).abs() < 5.0 * e.std_x, "{e:?}");
}

#[test]
fn serde_round_trip_preserves_the_filter() {
    let mut est =
        Estimator::new(SensorGeometry::default(), FilterSettings::default(), InitialState::default()).unwrap();
    let truth = trajectory(&Paper, H, 500);
    let mut rng = Rng::new(1);
    for tr in &truth[..400] {
        let (r, _) = readings(est.geometry(), tr, &Noise::default(), &mut rng, None);
        est.step(&r, H).unwrap();
    }
    let bytes = postcard::to_allocvec(&est).unwrap();
    let back: Estimator = postcard::from_bytes(&bytes).unwrap();
    assert_eq!(back, est);
    let (r, _) = readings(est.geometry(), &truth[400], &Noise::default(), &mut rng, None);
    assert_eq!(back.estimate(&r), est.estimate(&r));
}

#[test]
fn slip_angle_table() {
    let cases = [
        (0.0, 0.0, 0.0),
        (1.0, 1.0, std::f64::consts::FRAC_PI_4),
        (8.0, -1.6, (-0.2f64).atan()),
        (0.0, 1.0, std::f64::consts::FRAC_PI_2),
        (-1.0, 1.0, -std::f64::consts::FRAC_PI_4),
    ];
    for (v, vl, a) in cases {
        assert!((slip_angle(v, vl) - a).abs() < 1e-15, "{v} {vl}");
    }
}
