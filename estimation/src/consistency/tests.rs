use super::*;
use crate::testsim::Rng;

#[test]
fn chi_square_quantiles_match_the_tables() {
    // (p, dof, quantile) from the standard tables (Abramowitz & Stegun 26.4; six significant digits)
    let table = [
        (0.025, 1.0, 9.820_69e-4),
        (0.975, 1.0, 5.023_89),
        (0.025, 3.0, 0.215_795),
        (0.975, 3.0, 9.348_40),
        (0.025, 8.0, 2.179_73),
        (0.975, 8.0, 17.534_5),
        (0.025, 24.0, 12.401_1),
        (0.975, 24.0, 39.364_1),
        (0.005, 30.0, 13.786_7),
        (0.995, 30.0, 53.672_0),
    ];
    for (p, k, q) in table {
        let got = chi_square_quantile(p, k);
        assert!((got / q - 1.0).abs() < 2e-5, "chi2({k}) at {p}: {got} vs {q}");
        assert!((chi_square_cdf(got, k) - p).abs() < 1e-10 * p.max(1e-3), "{p} {k}");
    }
    // the band of the average of 8 runs of 3 degrees of freedom: chi2(24)/8
    let [lo, hi] = chi_square_band(3, 8, 0.95);
    assert!((lo - 12.4011 / 8.0).abs() < 1e-4 && (hi - 39.3641 / 8.0).abs() < 1e-4, "{lo} {hi}");
}

#[test]
fn t_quantiles_match_the_tables() {
    for (p, k, q) in [(0.975, 1.0, 12.7062), (0.975, 4.0, 2.776_45), (0.995, 9.0, 3.249_84), (0.995, 19.0, 2.860_93)] {
        let got = student_t_quantile(p, k);
        assert!((got / q - 1.0).abs() < 2e-5, "t({k}) at {p}: {got} vs {q}");
        assert!((student_t_quantile(1.0 - p, k) + got).abs() < 1e-12);
    }
}

#[test]
fn nees_of_a_known_error() {
    // P = diag(4, 1, 0.25): e = (2, 1, 0.5) is one sigma along each axis
    let p = [[4.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 0.25]];
    assert!((nees([2.0, 1.0, 0.5], p).unwrap() - 3.0).abs() < 1e-12);
    assert!(nees([1.0, 0.0], [[1.0, 2.0], [2.0, 1.0]]).is_none(), "not positive definite");
}

/// Runs of exact Gaussian errors of covariance `p` (AR(1) in time with coefficient `a`: a
/// correlation time of `-1/ln a` samples), and their NEES against `scale * p`.
fn synthetic(rng: &mut Rng, runs: usize, samples: usize, a: f64, scales: &[f64]) -> Vec<Vec<Vec<f64>>> {
    let p = [[4e-4, 1e-4, 2e-4], [1e-4, 2.5e-4, -1e-4], [2e-4, -1e-4, 3e-4]];
    let l = SMatrix::<f64, 3, 3>::from_fn(|i, j| p[i][j]).cholesky().unwrap().l();
    let mut out = vec![Vec::with_capacity(runs); scales.len()];
    for _ in 0..runs {
        let mut e = l * SVector::<f64, 3>::from_fn(|_, _| rng.gauss());
        let mut series = vec![Vec::with_capacity(samples); scales.len()];
        for _ in 0..samples {
            for (s, c) in scales.iter().enumerate() {
                series[s].push(nees(e.into(), p.map(|r| r.map(|v| v * c))).unwrap());
            }
            e = a * e + (1.0 - a * a).sqrt() * l * SVector::<f64, 3>::from_fn(|_, _| rng.gauss());
        }
        for (s, v) in series.into_iter().enumerate() {
            out[s].push(v);
        }
    }
    out
}

#[test]
fn exact_gaussian_errors_pass_and_a_scaled_covariance_fails() {
    // 20 runs of 2000 samples with a correlation time of 10 samples, 20 batches of 100 samples
    let mut rng = Rng::new(11);
    let test = NeesTest::new(3, 20);
    let sets = synthetic(&mut rng, 20, 2000, 0.9, &[1.0, 0.8, 1.25]);
    let [matched, small, large] = [0, 1, 2].map(|s| test.evaluate(&sets[s]));
    println!("matched: {matched}\n0.8 P:   {small}\n1.25 P:  {large}");
    assert_eq!(matched.verdict(), Verdict::Consistent, "{matched}");
    assert!(matched.fraction_inside > 0.9 && matched.batch_lag1_correlation.abs() < 0.5, "{matched}");
    assert_eq!(small.verdict(), Verdict::Optimistic, "{small}");
    assert_eq!(large.verdict(), Verdict::Conservative, "{large}");
    // the time average of the NEES scales as 1 / c
    assert!((small.time_mean * 0.8 - matched.time_mean).abs() < 1e-9 * matched.time_mean);
}

#[test]
fn the_pass_rule_has_a_small_false_alarm_rate_and_rejects_the_scalings() {
    // 200 independent experiments of 20 runs x 1000 samples (correlation time 5 samples, 20
    // batches of 50): the matched covariance passes in at least 95 % of them (the two criteria's
    // false alarms, about 1 % and a few per cent), 0.8 P and 1.25 P fail in every one.
    let mut rng = Rng::new(12);
    let test = NeesTest::new(3, 20);
    let (mut passed, mut rejected, trials) = (0, [0, 0], 200);
    for _ in 0..trials {
        let sets = synthetic(&mut rng, 20, 1000, 0.8, &[1.0, 0.8, 1.25]);
        passed += test.evaluate(&sets[0]).passes() as usize;
        rejected[0] += (test.evaluate(&sets[1]).verdict() == Verdict::Optimistic) as usize;
        rejected[1] += (test.evaluate(&sets[2]).verdict() == Verdict::Conservative) as usize;
    }
    println!("matched passed {passed}/{trials}; 0.8 P rejected {}, 1.25 P {}", rejected[0], rejected[1]);
    assert!(passed as f64 >= 0.95 * trials as f64, "{passed}");
    assert_eq!(rejected, [trials, trials]);
}

#[test]
fn too_few_times_inside_the_band_fail_even_with_the_mean_right() {
    // half the times at n/3, half at 5n/3 (both outside the band): the time average is n, the
    // spread is wrong
    let runs: Vec<Vec<f64>> = (0..10).map(|_| (0..400).map(|k| if k % 2 == 0 { 1.0 } else { 5.0 }).collect()).collect();
    let r = NeesTest::new(3, 20).evaluate(&runs);
    assert!((r.time_mean - 3.0).abs() < 1e-12 && r.fraction_inside < 0.1, "{r}");
    assert_ne!(r.verdict(), Verdict::Consistent);
}

#[test]
fn errors_correlated_over_longer_than_a_batch_widen_the_interval_to_the_runs() {
    // correlation time 200 samples in runs of 1000, batches of 50: the batch means alone reject
    // the matched covariance in far more than the 1 % of their level (17 of 100 experiments); with
    // the runs' interval the false alarms stay near it (at most 5 of 100)
    let mut rng = Rng::new(13);
    let test = NeesTest::new(3, 20);
    let (mut batch_only_rejects, mut rejects, trials) = (0, 0, 100);
    for _ in 0..trials {
        let r = test.evaluate(&synthetic(&mut rng, 20, 1000, 0.995, &[1.0])[0]);
        let [lo, hi] = r.time_mean_ci;
        batch_only_rejects += !(lo <= 3.0 && 3.0 <= hi) as usize;
        let [lo, hi] = r.interval();
        rejects += !(lo <= 3.0 && 3.0 <= hi) as usize;
    }
    println!("batch means alone reject {batch_only_rejects}/{trials}, with the runs' interval {rejects}/{trials}");
    assert!(batch_only_rejects >= 10 && rejects <= 5, "{batch_only_rejects} {rejects}");
}
