use super::*;
use crate::consistency::{nees, NeesTest, Verdict};
use crate::testsim::{mean_acc, point_acc, readings, slip, trajectory, Noise, Paper, Profile, Rng, Slalom, Truth};
use vehicle::SensorMounting;

const H: f64 = 1e-3;
const N_STEPS: usize = 10_000;
const NOISY: Noise = Noise { acc: 0.02, gps: 0.02, enc: 0.01 };
/// Seeds of the many-seed tests: eight consecutive ones, none chosen.
const SEEDS: [u64; 8] = [101, 102, 103, 104, 105, 106, 107, 108];

/// One open-loop run of the estimator against a synthetic truth.
#[derive(Clone)]
struct Run {
    gps_every: usize,
    noise: Noise,
    seed: u64,
    dropout: Option<(f64, f64)>,
    geometry: SensorGeometry,
    init: InitialState,
    acc_model: AccModel,
    tweak: fn(&mut FilterSettings),
    /// Number of 1 ms steps.
    steps: usize,
}

impl Default for Run {
    fn default() -> Self {
        Run {
            gps_every: 100,
            noise: Noise::default(),
            seed: 7,
            dropout: None,
            geometry: SensorGeometry::default(),
            init: InitialState::default(),
            acc_model: AccModel::StepMean,
            tweak: |_| {},
            steps: N_STEPS,
        }
    }
}

/// Per-sample truth and posterior.
type Trace = Vec<(Truth, Estimate)>;

fn run<P: Profile>(p: &P, cfg: &Run) -> Trace {
    let truth = trajectory(p, H, cfg.steps);
    let mut settings = FilterSettings::from_sensor_noise(cfg.noise.acc, cfg.noise.gps, cfg.noise.enc);
    settings.acc_model = cfg.acc_model;
    (cfg.tweak)(&mut settings);
    let mut est = Estimator::new(cfg.geometry.clone(), settings, cfg.init.clone()).unwrap();
    let mut rng = Rng::new(cfg.seed);
    let mut out = Vec::with_capacity(cfg.steps + 1);
    for (k, tr) in truth.iter().enumerate() {
        let dropped = cfg.dropout.is_some_and(|(a, b)| tr.t >= a && tr.t < b);
        let acc = match cfg.acc_model {
            AccModel::StepMean if k > 0 => mean_acc(p, &cfg.geometry, tr.t, H),
            _ => point_acc(&cfg.geometry, tr),
        };
        let r = readings(&cfg.geometry, tr, acc, &cfg.noise, &mut rng, k % cfg.gps_every == 0 && !dropped);
        est.update(tr.t, &r).unwrap();
        out.push((*tr, est.posterior()));
    }
    out
}

fn pos_err(s: &(Truth, Estimate)) -> f64 {
    (s.1.planar.pose.x - s.0.planar.pose.x).hypot(s.1.planar.pose.y - s.0.planar.pose.y)
}
fn heading_err(s: &(Truth, Estimate)) -> f64 {
    s.1.planar.pose.theta - s.0.planar.pose.theta
}
fn yaw_rate_err(s: &(Truth, Estimate)) -> f64 {
    s.1.planar.twist.omega - s.0.planar.twist.omega
}

fn max_abs(tr: &Trace, t0: f64, f: impl Fn(&(Truth, Estimate)) -> f64) -> f64 {
    tr.iter().filter(|s| s.0.t >= t0).map(|s| f(s).abs()).fold(0.0, f64::max)
}

fn rms(tr: &Trace, t0: f64, t1: f64, f: impl Fn(&(Truth, Estimate)) -> f64) -> f64 {
    let sel: Vec<f64> = tr.iter().filter(|s| s.0.t >= t0 && s.0.t <= t1).map(|s| f(s).powi(2)).collect();
    (sel.iter().sum::<f64>() / sel.len() as f64).sqrt()
}

/// The error of [x, y, theta] at one sample, and its covariance from the posterior's stds and
/// covariances.
fn pose_error(s: &(Truth, Estimate)) -> ([f64; 3], [[f64; 3]; 3]) {
    let e = &s.1;
    let p = [
        [e.std_x.powi(2), e.cov_x_y, e.cov_x_theta],
        [e.cov_x_y, e.std_y.powi(2), e.cov_y_theta],
        [e.cov_x_theta, e.cov_y_theta, e.std_theta.powi(2)],
    ];
    let d = [
        e.planar.pose.x - s.0.planar.pose.x,
        e.planar.pose.y - s.0.planar.pose.y,
        e.planar.pose.theta - s.0.planar.pose.theta,
    ];
    (d, p)
}

#[test]
fn scenario_is_the_papers() {
    let truth = trajectory(&Paper, H, N_STEPS);
    let last = truth.last().unwrap();
    assert!((last.planar.twist.v - 8.0).abs() < 0.01 && (last.planar.twist.omega + 0.8).abs() < 0.01, "{last:?}");
    let max_vl = truth.iter().map(|t| t.planar.twist.v_lat.abs()).fold(0.0, f64::max);
    let max_w = truth.iter().map(|t| t.planar.twist.omega.abs()).fold(0.0, f64::max);
    assert!(max_vl > 1.5 && max_vl < 1.7 && max_w > 0.75 && max_w < 1.1, "{max_vl} {max_w}");
    assert!(
        truth.iter().any(|t| t.planar.twist.omega > 0.2) && truth.iter().any(|t| t.planar.twist.omega < -0.2),
        "yaw rate changes sign"
    );
}

#[test]
fn noise_free_within_1mm_and_1mrad() {
    // (accelerometer model, gps every n steps, lever arm, position tolerance)
    let cases = [
        (AccModel::StepMean, 1usize, [0.0, 0.0], 1e-4),
        (AccModel::StepMean, 100, [0.0, 0.0], 1e-4),
        (AccModel::StepMean, 100, [-1.5, 0.4], 1e-4),
        (AccModel::PointLinear, 100, [0.0, 0.0], 1e-3),
        (AccModel::PointLinear, 1, [0.7, -0.3], 1e-3),
        (AccModel::PointHold, 100, [0.0, 0.0], 5e-3),
    ];
    for (acc_model, every, arm) in cases.map(|c| (c.0, c.1, c.2)) {
        let tol = cases.iter().find(|c| c.0 == acc_model && c.1 == every && c.2 == arm).unwrap().3;
        let cfg = Run {
            gps_every: every,
            acc_model,
            geometry: SensorGeometry {
                mounting: SensorMounting { gps_lever_arm: arm, ..SensorMounting::default() },
                ..Default::default()
            },
            ..Default::default()
        };
        for (name, tr) in [("paper", run(&Paper, &cfg)), ("slalom", run(&Slalom, &cfg))] {
            let (p, th, w) =
                (max_abs(&tr, 0.0, pos_err), max_abs(&tr, 0.0, heading_err), max_abs(&tr, 0.0, yaw_rate_err));
            println!("{name} {acc_model:?} gps every {every} arm {arm:?}: max pos {p:.2e} m, heading {th:.2e} rad, omega {w:.2e} rad/s");
            assert!(p < tol && th < 1e-3, "{name} {acc_model:?} gps every {every} arm {arm:?}: pos {p}, heading {th}");
        }
    }
}

#[test]
fn noisy_rms_within_the_goals_on_every_seed() {
    // goals over [2, 10] s: position 2 cm, heading 0.5 deg, yaw rate 0.02 rad/s
    for seed in SEEDS {
        for (name, tr) in [
            ("paper", run(&Paper, &Run { noise: NOISY, seed, ..Default::default() })),
            ("slalom", run(&Slalom, &Run { noise: NOISY, seed, ..Default::default() })),
        ] {
            let (p, th, w) =
                (rms(&tr, 2.0, 10.0, pos_err), rms(&tr, 2.0, 10.0, heading_err), rms(&tr, 2.0, 10.0, yaw_rate_err));
            println!("{name} seed {seed}: rms pos {p:.2e} m, heading {:.3} deg, omega {w:.2e} rad/s", th.to_degrees());
            assert!(p < 0.02 && th.to_degrees() < 0.5 && w < 0.02, "{name} seed {seed}: {p} {th} {w}");
        }
    }
}

/// Seeds of the NEES tests: 64 consecutive ones, none chosen.
const NEES_SEEDS: std::ops::Range<u64> = 1000..1064;
/// The NEES tests' runs last 42 s; they sample every 10 ms over [2, 42] s, in 10 batches of 4 s.
/// The pose error's NEES is correlated over about a second (autocorrelation 0.4 at 1 s, 0.15 at
/// 2 s on both profiles): batches of 0.5 s would leave the batch means correlated (lag-1 0.6) and
/// the interval three times too narrow. 32 runs of 40 s put the time average's standard
/// deviation near 0.1, so that 0.8 P (3.75) and 1.25 P (2.4) fall outside the 99 % interval.
const NEES_STEPS: usize = 42_000;
const NEES_EVERY: usize = 10;
const NEES_BATCHES: usize = 10;

/// The pose error and the pose covariance the filter reports, at each NEES sample of a run.
type PoseSamples = Vec<([f64; 3], [[f64; 3]; 3])>;

/// The pose errors and covariances of each seed's noisy run of `p` (every [`NEES_EVERY`] steps
/// from t = 2 s), computed once per profile and shared by the NEES tests.
fn pose_samples<P: Profile>(p: &P, cache: &'static std::sync::OnceLock<Vec<PoseSamples>>) -> &'static [PoseSamples] {
    cache.get_or_init(|| {
        NEES_SEEDS
            .map(|seed| {
                let tr = run(p, &Run { noise: NOISY, seed, steps: NEES_STEPS, ..Default::default() });
                tr.iter().step_by(NEES_EVERY).filter(|s| s.0.t >= 2.0 - 1e-9).map(pose_error).collect()
            })
            .collect()
    })
}

static PAPER_NEES: std::sync::OnceLock<Vec<PoseSamples>> = std::sync::OnceLock::new();
static SLALOM_NEES: std::sync::OnceLock<Vec<PoseSamples>> = std::sync::OnceLock::new();

/// The NEES series of the runs against the reported covariance multiplied by `scale`.
fn pose_nees(runs: &[PoseSamples], scale: f64) -> Vec<Vec<f64>> {
    runs.iter()
        .map(|r| {
            r.iter()
                .map(|(e, p)| nees(*e, p.map(|row| row.map(|v| v * scale))).expect("a positive definite covariance"))
                .collect()
        })
        .collect()
}

#[test]
fn nees_of_the_pose_passes_the_consistency_test() {
    let test = NeesTest::new(3, NEES_BATCHES);
    for (name, runs) in [("paper", pose_samples(&Paper, &PAPER_NEES)), ("slalom", pose_samples(&Slalom, &SLALOM_NEES))]
    {
        let r = test.evaluate(&pose_nees(runs, 1.0));
        println!("{name}: {r}");
        assert_eq!(r.verdict(), Verdict::Consistent, "{name}: {r}");
    }
}

#[test]
fn nees_test_rejects_the_pose_covariance_scaled_by_0_8_or_1_25() {
    // the same runs, the covariance the test reads multiplied by 0.8 (optimistic) or 1.25
    // (conservative): the test's verdict must be "fail", on the right side
    let test = NeesTest::new(3, NEES_BATCHES);
    for (name, runs) in [("paper", pose_samples(&Paper, &PAPER_NEES)), ("slalom", pose_samples(&Slalom, &SLALOM_NEES))]
    {
        let (small, large) = (test.evaluate(&pose_nees(runs, 0.8)), test.evaluate(&pose_nees(runs, 1.25)));
        println!("{name} 0.8 P: {small}\n{name} 1.25 P: {large}");
        assert_eq!(small.verdict(), Verdict::Optimistic, "{name} 0.8 P: {small}");
        assert_eq!(large.verdict(), Verdict::Conservative, "{name} 1.25 P: {large}");
    }
}

#[test]
fn yaw_rate_sign_through_zero_crossings() {
    let truth = trajectory(&Slalom, H, N_STEPS);
    let crossings =
        truth.windows(2).filter(|w| w[0].planar.twist.omega.signum() != w[1].planar.twist.omega.signum()).count();
    assert!(crossings >= 3, "{crossings}");
    let mut cases = vec![("exact".to_string(), Run::default(), 1e-3)];
    for seed in SEEDS {
        cases.push((format!("noisy seed {seed}"), Run { noise: NOISY, seed, ..Default::default() }, 0.02));
    }
    for (name, cfg, tol) in cases {
        let tr = run(&Slalom, &cfg);
        for s in &tr {
            if s.0.planar.twist.omega.abs() > 0.05 {
                assert_eq!(
                    s.1.planar.twist.omega.signum(),
                    s.0.planar.twist.omega.signum(),
                    "{name} t = {}: {} vs {}",
                    s.0.t,
                    s.1.planar.twist.omega,
                    s.0.planar.twist.omega
                );
            }
        }
        let w = max_abs(&tr, 0.0, yaw_rate_err);
        println!("{name} slalom: max omega error {w:.2e}");
        assert!(w < tol, "{name}: {w}");
    }
}

#[test]
fn gps_dropout_degrades_gracefully_and_recovers() {
    for seed in SEEDS {
        let cfg = Run { noise: NOISY, seed, dropout: Some((4.0, 6.0)), ..Default::default() };
        let tr = run(&Paper, &cfg);
        let at = |t: f64| tr.iter().find(|s| s.0.t >= t - 1e-9).unwrap().1;
        let during = tr.iter().filter(|s| s.0.t >= 4.0 && s.0.t < 6.0).map(pos_err).fold(0.0, f64::max);
        let after = rms(&tr, 7.0, 10.0, pos_err);
        let sd = |e: Estimate| e.std_x.hypot(e.std_y);
        let (sd4, sd6, sd8) = (sd(at(4.0)), sd(at(5.999)), sd(at(8.0)));
        println!("seed {seed} dropout: max pos err {during:.3e} m, rms after {after:.3e} m, std {sd4:.2e} -> {sd6:.2e} -> {sd8:.2e}");
        assert!(during < 0.1 && after < 0.02, "seed {seed}: {during} {after}");
        assert!(sd6 > 2.0 * sd4 && sd8 < sd6, "seed {seed}: {sd4} {sd6} {sd8}");
    }
}

#[test]
fn unknown_initial_heading_aligns_while_moving() {
    // 20 deg off with theta0_std 0.6 rad: heading error < 1 deg from t = 6 s
    for seed in SEEDS {
        let init = InitialState { theta: 20f64.to_radians(), theta_std: 0.6, ..Default::default() };
        let tr = run(&Paper, &Run { noise: NOISY, seed, init, ..Default::default() });
        let late = max_abs(&tr, 6.0, heading_err).to_degrees();
        println!("seed {seed}: initial heading 20 deg off: max heading error after 6 s {late:.3} deg");
        assert!(late < 1.0, "seed {seed}: {late}");
    }
}

#[test]
fn slip_states_follow_the_track_slip() {
    // exact sensors: after the start the estimated slips are the synthetic tracks' slips
    let tr = run(&Paper, &Run::default());
    let worst = tr
        .iter()
        .filter(|s| s.0.t >= 2.0)
        .map(|s| (s.1.slip[0] - slip(&s.0)).abs().max((s.1.slip[1] - 0.8 * slip(&s.0)).abs()))
        .fold(0.0, f64::max);
    println!("slip error after 2 s: {worst:.2e}");
    assert!(worst < 1e-3, "{worst}");
}

#[test]
fn prediction_is_pure_and_close_to_the_truth_one_step_ahead() {
    let truth = trajectory(&Paper, H, 3000);
    let mut est =
        Estimator::new(SensorGeometry::default(), FilterSettings::default(), InitialState::default()).unwrap();
    let mut twin = est.clone();
    let mut rng = Rng::new(3);
    let mut worst: f64 = 0.0;
    for (k, tr) in truth.iter().enumerate() {
        let acc = if k > 0 {
            mean_acc(&Paper, &SensorGeometry::default(), tr.t, H)
        } else {
            point_acc(&SensorGeometry::default(), tr)
        };
        let r = readings(&SensorGeometry::default(), tr, acc, &Noise::default(), &mut rng, k % 100 == 0);
        est.update(tr.t, &r).unwrap();
        let p = est.predict(tr.t + H).unwrap();
        // step = update, then predict; predict does not change the estimator
        assert_eq!(twin.step(tr.t, &r, tr.t + H).unwrap(), p);
        assert_eq!(est, twin, "predict must not change the estimator");
        if let Some(next) = truth.get(k + 1) {
            worst = worst.max((p.planar.pose.x - next.planar.pose.x).hypot(p.planar.pose.y - next.planar.pose.y));
        }
    }
    println!("one-step prediction: worst position error {worst:.2e} m");
    assert!(worst < 1e-4, "{worst}");
}

fn rest_readings() -> Readings {
    Readings { acc: [[0.0; 2]; 3], gps: Some(GpsFix { position: [3.0, -2.0], age: 0.0 }), enc: [0.0; 2] }
}

#[test]
fn first_fix_initialises() {
    let g = SensorGeometry {
        mounting: SensorMounting { gps_lever_arm: [1.0, 0.0], ..SensorMounting::default() },
        ..Default::default()
    };
    let init = InitialState { theta: std::f64::consts::FRAC_PI_2, ..Default::default() };
    let mut est = Estimator::new(g, FilterSettings::default(), init).unwrap();
    assert!(!est.is_initialised());
    // antenna 1 m ahead, heading +y: C is 1 m behind the antenna in -y
    let e = est.initial_estimate(0.0, [3.0, -2.0]);
    assert!((e.planar.pose.x - 3.0).abs() < 1e-9 && (e.planar.pose.y + 3.0).abs() < 1e-9, "{e:?}");
    assert_eq!(e.alpha, 0.0);
    est.update(0.0, &rest_readings()).unwrap();
    assert!(est.is_initialised());
    let e2 = est.posterior();
    assert!((e2.planar.pose.x - 3.0).abs() < 1e-9 && (e2.planar.pose.y + 3.0).abs() < 1e-9, "{e2:?}");
    // the placing fix is not used twice: the position std is the GPS std
    assert!((e2.std_y - GPS_STD_FLOOR).abs() < 1e-12, "{}", e2.std_y);
    est.update(H, &Readings { gps: None, ..rest_readings() }).unwrap();
    assert!((est.posterior().planar.pose.x - 3.0).abs() < 1e-9);
}

#[test]
fn errors_on_bad_input_change_nothing() {
    let mut est =
        Estimator::new(SensorGeometry::default(), FilterSettings::default(), InitialState::default()).unwrap();
    est.update(0.0, &rest_readings()).unwrap();
    let before = est.clone();
    let far = Readings { acc: [[1e300, -1e300], [1e300, 1e300], [-1e300, 1e300]], ..rest_readings() };
    let cases: [(f64, Readings, &str); 7] = [
        (H, Readings { acc: [[0.0, f64::NAN], [0.0; 2], [0.0; 2]], ..rest_readings() }, "not finite"),
        (
            H,
            Readings { gps: Some(GpsFix { position: [f64::INFINITY, 0.0], age: 0.0 }), ..rest_readings() },
            "not finite",
        ),
        (H, Readings { gps: Some(GpsFix { position: [0.0, 0.0], age: -1.0 }), ..rest_readings() }, "age"),
        (H, Readings { enc: [0.0, f64::NAN], ..rest_readings() }, "not finite"),
        (-1.0, rest_readings(), "older"),
        (1e300, rest_readings(), "longest accepted"),
        (H, far, "non-finite"),
    ];
    for (t, r, why) in cases {
        let e = est.update(t, &r).unwrap_err();
        assert!(e.contains(why), "{why}: {e}");
        assert_eq!(est, before);
    }
    assert!(est.predict(-1.0).is_err() && est.predict(1e300).is_err());
    // a step whose prediction fails commits nothing either
    assert!(est.step(H, &Readings { gps: None, ..rest_readings() }, 1e300).is_err());
    assert_eq!(est, before);
    let geo = SensorGeometry {
        mounting: SensorMounting { acc_positions: [[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]], ..SensorMounting::default() },
        ..Default::default()
    };
    assert!(Estimator::new(geo, FilterSettings::default(), InitialState::default()).unwrap_err().contains("collinear"));
    let s = FilterSettings { gps_std: -1.0, ..Default::default() };
    assert!(Estimator::new(SensorGeometry::default(), s, InitialState::default()).unwrap_err().contains("gps_std"));
    let i = InitialState { theta: f64::NAN, ..Default::default() };
    assert!(Estimator::new(SensorGeometry::default(), FilterSettings::default(), i).is_err());
    let g = SensorGeometry { tread: 0.0, ..Default::default() };
    assert!(Estimator::new(g, FilterSettings::default(), InitialState::default()).is_err());
}

#[test]
fn long_steps_and_long_outage_stay_finite_and_honest() {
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
        r.enc = [0.01 * rng.gauss(), 0.01 * rng.gauss()];
        if k > 0 {
            r.gps = None;
        }
        est.update(k as f64 * 0.1, &r).unwrap();
    }
    let e = est.posterior();
    assert!(e.planar.pose.x.is_finite() && e.std_x > 0.0 && (e.planar.pose.x - 3.0).abs() < 5.0 * e.std_x, "{e:?}");
}

#[test]
fn standing_still_the_heading_does_not_drift() {
    // Without slip states the still sprockets are read as track speeds: at rest with noisy
    // accelerometers the yaw-rate random walk is pinned to zero, and so the heading stays put.
    let mut settings = FilterSettings::from_sensor_noise(0.02, 0.02, 0.01);
    settings.use_encoders = false;
    for (low_speed, bound) in [(true, 0.1f64), (false, f64::INFINITY)] {
        settings.low_speed_encoders = low_speed;
        let mut est = Estimator::new(SensorGeometry::default(), settings.clone(), InitialState::default()).unwrap();
        let mut rng = Rng::new(9);
        let mut r = rest_readings();
        for k in 0..20_000 {
            r.acc = [0, 1, 2].map(|_| [0.02 * rng.gauss(), 0.02 * rng.gauss()]);
            r.enc = [0.01 * rng.gauss(), 0.01 * rng.gauss()];
            r.gps = (k % 100 == 0)
                .then_some(GpsFix { position: [3.0 + 0.02 * rng.gauss(), -2.0 + 0.02 * rng.gauss()], age: 0.0 });
            est.update(k as f64 * H, &r).unwrap();
        }
        let e = est.posterior();
        println!(
            "20 s at rest, low-speed encoders {low_speed}: heading {:.3} deg (std {:.3} deg)",
            e.planar.pose.theta.to_degrees(),
            e.std_theta.to_degrees()
        );
        assert!(
            e.planar.pose.theta.to_degrees().abs() < bound && e.planar.pose.theta.abs() < 4.0 * e.std_theta,
            "{e:?}"
        );
    }
}

#[test]
fn serde_round_trip_preserves_the_filter() {
    let g = SensorGeometry::default();
    let mut est = Estimator::new(g.clone(), FilterSettings::default(), InitialState::default()).unwrap();
    let truth = trajectory(&Paper, H, 500);
    let mut rng = Rng::new(1);
    for (k, tr) in truth[..400].iter().enumerate() {
        est.update(tr.t, &readings(&g, tr, point_acc(&g, tr), &Noise::default(), &mut rng, k % 10 == 0)).unwrap();
    }
    let bytes = postcard::to_allocvec(&est).unwrap();
    let mut back: Estimator = postcard::from_bytes(&bytes).unwrap();
    assert_eq!(back, est);
    let r = readings(&g, &truth[400], point_acc(&g, &truth[400]), &Noise::default(), &mut rng, true);
    est.update(truth[400].t, &r).unwrap();
    back.update(truth[400].t, &r).unwrap();
    assert_eq!(back, est);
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
