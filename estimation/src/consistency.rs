//! The NEES consistency test of a filter over independent Monte Carlo runs, as Bar-Shalom, Li &
//! Kirubarajan, *Estimation with Applications to Tracking and Navigation* (2001), section 5.4,
//! build it.
//!
//! The normalised estimation error squared of a state of dimension `n` at time `k` of run `i`,
//! `eps_i(k) = e_i(k)' P_i(k)^-1 e_i(k)` ([`nees`]), is chi-square with `n` degrees of freedom when
//! the filter's covariance `P` is the covariance of its error `e` (and the error is Gaussian and
//! zero-mean). Its average over `N` independent runs at one time, `eps_bar(k)`, is then
//! chi-square(`n N`) divided by `N`: mean `n`, and inside the two-sided 95 % band
//! [`chi_square_band`] at 95 % of the times `k`. [`NeesTest::evaluate`] takes the NEES series of
//! the runs (run by run, the same time samples in each) and reports
//!
//! * the band, and the fraction of times at which `eps_bar(k)` lies inside it (and below, above);
//! * the time average of `eps_bar(k)` with a confidence interval that accounts for the
//!   autocorrelation of the errors: the time samples are split into `B` consecutive batches
//!   (each long compared with the correlation time of the errors), and the interval is the
//!   Student t interval of the `B` batch means (the method of batch means); the lag-1
//!   correlation of the batch means is reported to check that they are close to independent;
//! * the same time average's Student t interval from the `N` runs' own time averages, which are
//!   independent whatever the correlation time. The test's interval is the wider of the two:
//!   where a run's NEES stays high or low over longer than a batch (over 8 s runs of the
//!   three-FMU loop the batch-means interval is half as wide as the runs show), the batch means
//!   alone would reject a matched filter;
//! * a [`Verdict`].
//!
//! **The pass rule** ([`NeesReport::verdict`]): the filter is consistent when the time average's
//! interval ([`NeesReport::interval`], at `ci_level`, 99 % by default) holds `n` *and* at least
//! `min_fraction_inside` (85 % by default) of the times lie inside the per-time band. An interval
//! wholly above `n` is [`Verdict::Optimistic`] (the covariance too small), wholly below
//! [`Verdict::Conservative`] (too large); an interval holding `n` with too few times inside the
//! band is [`Verdict::Optimistic`] or [`Verdict::Conservative`] by the side more times fall out
//! of it. The time average is the sharper of the two criteria (a covariance scaled by `c` moves
//! it to `n / c`); the fraction catches a NEES right on average but wrong in its spread. Both
//! criteria's false-alarm rates are small (the 99 % interval; 85 % against an expected 95 %), so a
//! matched filter passes, and the number of runs and the length of the series decide which
//! scalings are rejected: the time average's interval has a half-width of about
//! `t_(B-1) sqrt(2 n / (N T_eff))`, `T_eff` the number of independent times in a run (with at
//! least two runs; one run has the batch-means interval only).
//!
//! Quantiles are exact (the inverse of the regularised incomplete gamma and beta functions, to a
//! relative 1e-10), not Wilson-Hilferty: the band must hold for `n N` as small as 1.

use nalgebra::{SMatrix, SVector};

/// The NEES `e' P^-1 e` of an error `e` with the covariance `P` the filter reports (`None` when
/// `P` is not positive definite).
pub fn nees<const D: usize>(error: [f64; D], cov: [[f64; D]; D]) -> Option<f64> {
    let p = SMatrix::<f64, D, D>::from_fn(|i, j| cov[i][j]);
    let e = SVector::<f64, D>::from(error);
    let chol = p.cholesky()?;
    let v = chol.solve(&e);
    Some(e.dot(&v))
}

/// Natural logarithm of the gamma function for `x > 0` (Lanczos, g = 7, 9 terms; relative error
/// below 1e-14).
pub fn ln_gamma(x: f64) -> f64 {
    const C: [f64; 9] = [
        0.999_999_999_999_809_9,
        676.520_368_121_885_1,
        -1_259.139_216_722_402_8,
        771.323_428_777_653_1,
        -176.615_029_162_140_6,
        12.507_343_278_686_905,
        -0.138_571_095_265_720_12,
        9.984_369_578_019_572e-6,
        1.505_632_735_149_311_6e-7,
    ];
    if x < 0.5 {
        // reflection
        let pi = std::f64::consts::PI;
        return (pi / (pi * x).sin()).ln() - ln_gamma(1.0 - x);
    }
    let x = x - 1.0;
    let mut a = C[0];
    let t = x + 7.5;
    for (i, c) in C.iter().enumerate().skip(1) {
        a += c / (x + i as f64);
    }
    0.5 * (2.0 * std::f64::consts::PI).ln() + (x + 0.5) * t.ln() - t + a.ln()
}

/// The regularised lower incomplete gamma function `P(a, x)`, `a > 0`, `x >= 0` (its series below
/// `x = a + 1`, the continued fraction of `Q = 1 - P` above; relative error near 1e-15).
pub fn regularised_gamma(a: f64, x: f64) -> f64 {
    if x <= 0.0 {
        return 0.0;
    }
    let ln_front = a * x.ln() - x - ln_gamma(a);
    if x < a + 1.0 {
        let (mut term, mut sum, mut ap) = (1.0 / a, 1.0 / a, a);
        for _ in 0..10_000 {
            ap += 1.0;
            term *= x / ap;
            sum += term;
            if term.abs() < sum.abs() * 1e-16 {
                break;
            }
        }
        (sum * ln_front.exp()).min(1.0)
    } else {
        // modified Lentz
        let tiny = 1e-300;
        let mut b = x + 1.0 - a;
        let mut c = 1.0 / tiny;
        let mut d = 1.0 / b;
        let mut h = d;
        for i in 1..10_000 {
            let an = -(i as f64) * (i as f64 - a);
            b += 2.0;
            d = an * d + b;
            if d.abs() < tiny {
                d = tiny;
            }
            c = b + an / c;
            if c.abs() < tiny {
                c = tiny;
            }
            d = 1.0 / d;
            let delta = d * c;
            h *= delta;
            if (delta - 1.0).abs() < 1e-16 {
                break;
            }
        }
        (1.0 - ln_front.exp() * h).max(0.0)
    }
}

/// The chi-square distribution function of `dof` degrees of freedom at `x`.
pub fn chi_square_cdf(x: f64, dof: f64) -> f64 {
    regularised_gamma(dof / 2.0, x / 2.0)
}

/// The quantile of the chi-square distribution of `dof > 0` degrees of freedom at probability
/// `0 < p < 1`: the inverse of [`chi_square_cdf`] (bisection in the logarithm, to a relative
/// 1e-12).
pub fn chi_square_quantile(p: f64, dof: f64) -> f64 {
    assert!(p > 0.0 && p < 1.0 && dof > 0.0, "chi-square quantile of p = {p}, dof = {dof}");
    let (mut lo, mut hi) = (1e-300f64.ln(), (dof + 100.0 * (2.0 * dof).sqrt() + 1000.0).ln());
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if chi_square_cdf(mid.exp(), dof) < p {
            lo = mid;
        } else {
            hi = mid;
        }
        if hi - lo < 1e-13 {
            break;
        }
    }
    (0.5 * (lo + hi)).exp()
}

/// The two-sided `coverage` band of the average of `runs` independent chi-square samples of `dof`
/// degrees of freedom: the quantiles of chi-square(`dof runs`) at `(1 -+ coverage) / 2`, divided
/// by `runs` (Bar-Shalom et al., eq. 5.4.2-7).
pub fn chi_square_band(dof: usize, runs: usize, coverage: f64) -> [f64; 2] {
    let k = (dof * runs) as f64;
    let tail = (1.0 - coverage) / 2.0;
    [chi_square_quantile(tail, k) / runs as f64, chi_square_quantile(1.0 - tail, k) / runs as f64]
}

/// The regularised incomplete beta function `I_x(a, b)` (the continued fraction, Numerical
/// Recipes' `betacf`, on the side where it converges fast).
pub fn regularised_beta(a: f64, b: f64, x: f64) -> f64 {
    if x <= 0.0 {
        return 0.0;
    }
    if x >= 1.0 {
        return 1.0;
    }
    let ln_front = ln_gamma(a + b) - ln_gamma(a) - ln_gamma(b) + a * x.ln() + b * (1.0 - x).ln();
    let cf = |a: f64, b: f64, x: f64| {
        let tiny = 1e-300;
        let (qab, qap, qam) = (a + b, a + 1.0, a - 1.0);
        let mut c = 1.0;
        let mut d = 1.0 - qab * x / qap;
        if d.abs() < tiny {
            d = tiny;
        }
        d = 1.0 / d;
        let mut h = d;
        // one term of the modified Lentz recursion: the factor it multiplies `h` by
        let mut term = |aa: f64| {
            d = 1.0 + aa * d;
            if d.abs() < tiny {
                d = tiny;
            }
            c = 1.0 + aa / c;
            if c.abs() < tiny {
                c = tiny;
            }
            d = 1.0 / d;
            d * c
        };
        for m in 1..10_000 {
            let m = m as f64;
            let m2 = 2.0 * m;
            h *= term(m * (b - m) * x / ((qam + m2) * (a + m2)));
            let delta = term(-(a + m) * (qab + m) * x / ((a + m2) * (qap + m2)));
            h *= delta;
            if (delta - 1.0).abs() < 1e-16 {
                break;
            }
        }
        h
    };
    if x < (a + 1.0) / (a + b + 2.0) {
        ln_front.exp() * cf(a, b, x) / a
    } else {
        1.0 - ln_front.exp() * cf(b, a, 1.0 - x) / b
    }
}

/// The distribution function of Student's t with `dof` degrees of freedom at `t`.
pub fn student_t_cdf(t: f64, dof: f64) -> f64 {
    let tail = 0.5 * regularised_beta(dof / 2.0, 0.5, dof / (dof + t * t));
    if t >= 0.0 {
        1.0 - tail
    } else {
        tail
    }
}

/// The quantile of Student's t with `dof > 0` degrees of freedom at `0 < p < 1` (bisection of
/// [`student_t_cdf`], to 1e-12).
pub fn student_t_quantile(p: f64, dof: f64) -> f64 {
    assert!(p > 0.0 && p < 1.0 && dof > 0.0, "t quantile of p = {p}, dof = {dof}");
    if p < 0.5 {
        return -student_t_quantile(1.0 - p, dof);
    }
    let (mut lo, mut hi) = (0.0, 1.0);
    while student_t_cdf(hi, dof) < p {
        hi *= 2.0;
    }
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if student_t_cdf(mid, dof) < p {
            lo = mid;
        } else {
            hi = mid;
        }
        if hi - lo < 1e-12 * hi.max(1.0) {
            break;
        }
    }
    0.5 * (lo + hi)
}

/// What the test decides.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Verdict {
    /// The NEES is chi-square(n) as it should be: the reported covariance is the error's.
    Consistent,
    /// The NEES is too small: the reported covariance is larger than the error's (safe, but the
    /// estimate is better than the filter says).
    Conservative,
    /// The NEES is too large: the reported covariance is smaller than the error's.
    Optimistic,
}

/// The settings of the test (see the module's pass rule).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NeesTest {
    /// Dimension `n` of the state whose NEES is tested.
    pub dof: usize,
    /// Coverage of the per-time band (0.95).
    pub coverage: f64,
    /// Number of batches `B` of the time average's batch-means interval.
    pub batches: usize,
    /// Confidence level of that interval (0.99).
    pub ci_level: f64,
    /// Least fraction of the times at which the run average must lie inside the band (0.85).
    pub min_fraction_inside: f64,
}

impl NeesTest {
    /// The test of a state of dimension `dof` with `batches` batches and the default levels.
    pub fn new(dof: usize, batches: usize) -> Self {
        Self { dof, coverage: 0.95, batches, ci_level: 0.99, min_fraction_inside: 0.85 }
    }

    /// Evaluates the test on `runs[i][k]`, the NEES of run `i` at time sample `k` (every run has
    /// the same time samples, in time order). Panics when there are no runs, runs of different
    /// lengths, fewer than two batches or fewer time samples than batches.
    pub fn evaluate(&self, runs: &[Vec<f64>]) -> NeesReport {
        let n_runs = runs.len();
        assert!(n_runs > 0, "NEES test of no runs");
        let samples = runs[0].len();
        assert!(runs.iter().all(|r| r.len() == samples), "NEES test: runs of different lengths");
        assert!(
            self.batches >= 2 && samples >= self.batches,
            "NEES test: {samples} samples in {} batches",
            self.batches
        );
        let average: Vec<f64> = (0..samples).map(|k| runs.iter().map(|r| r[k]).sum::<f64>() / n_runs as f64).collect();
        let band = chi_square_band(self.dof, n_runs, self.coverage);
        let below = average.iter().filter(|&&a| a < band[0]).count();
        let above = average.iter().filter(|&&a| a > band[1]).count();
        let fraction = |c: usize| c as f64 / samples as f64;
        // B batches of equal length; the first `samples mod B` samples are left out
        let len = samples / self.batches;
        let skip = samples - len * self.batches;
        let means: Vec<f64> = average[skip..].chunks(len).map(|c| c.iter().sum::<f64>() / len as f64).collect();
        let b = means.len() as f64;
        let mean = means.iter().sum::<f64>() / b;
        let var = means.iter().map(|m| (m - mean).powi(2)).sum::<f64>() / (b - 1.0);
        let lag1 = if var > 0.0 {
            means.windows(2).map(|w| (w[0] - mean) * (w[1] - mean)).sum::<f64>() / ((b - 1.0) * var)
        } else {
            0.0
        };
        let p = 0.5 + self.ci_level / 2.0;
        let half = student_t_quantile(p, b - 1.0) * (var / b).sqrt();
        // the runs' own time averages over the same samples: independent
        let run_half = if n_runs >= 2 {
            let m: Vec<f64> = runs.iter().map(|r| r[skip..].iter().sum::<f64>() / (samples - skip) as f64).collect();
            let v = m.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n_runs as f64 - 1.0);
            student_t_quantile(p, n_runs as f64 - 1.0) * (v / n_runs as f64).sqrt()
        } else {
            0.0
        };
        NeesReport {
            dof: self.dof,
            runs: n_runs,
            samples,
            band,
            fraction_inside: fraction(samples - below - above),
            fraction_below: fraction(below),
            fraction_above: fraction(above),
            time_mean: mean,
            time_mean_ci: [mean - half, mean + half],
            run_mean_ci: [mean - run_half, mean + run_half],
            batch_lag1_correlation: lag1,
            min_fraction_inside: self.min_fraction_inside,
        }
    }
}

/// The outcome of [`NeesTest::evaluate`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NeesReport {
    /// Dimension `n` of the state.
    pub dof: usize,
    /// Number of runs `N`.
    pub runs: usize,
    /// Number of time samples.
    pub samples: usize,
    /// The per-time band of the run average, chi-square(n N)/N at the test's coverage.
    pub band: [f64; 2],
    /// Fraction of the times at which the run average lies inside the band, below it, above it.
    pub fraction_inside: f64,
    pub fraction_below: f64,
    pub fraction_above: f64,
    /// Time average of the run average (`n` for a consistent filter) and its batch-means
    /// confidence interval.
    pub time_mean: f64,
    pub time_mean_ci: [f64; 2],
    /// The same time average's interval from the runs' own time averages (`N - 1` degrees of
    /// freedom; the mean itself with one run).
    pub run_mean_ci: [f64; 2],
    /// Lag-1 correlation of the batch means (near 0 when the batches are long enough).
    pub batch_lag1_correlation: f64,
    /// The test's least fraction inside the band.
    pub min_fraction_inside: f64,
}

impl NeesReport {
    /// The interval of the pass rule: the wider of the batch-means and the runs' intervals.
    pub fn interval(&self) -> [f64; 2] {
        [self.time_mean_ci[0].min(self.run_mean_ci[0]), self.time_mean_ci[1].max(self.run_mean_ci[1])]
    }

    /// The verdict of the pass rule (see the module's documentation).
    pub fn verdict(&self) -> Verdict {
        let n = self.dof as f64;
        let [lo, hi] = self.interval();
        if lo > n {
            Verdict::Optimistic
        } else if hi < n {
            Verdict::Conservative
        } else if self.fraction_inside < self.min_fraction_inside {
            if self.fraction_above >= self.fraction_below {
                Verdict::Optimistic
            } else {
                Verdict::Conservative
            }
        } else {
            Verdict::Consistent
        }
    }

    /// True when the verdict is [`Verdict::Consistent`].
    pub fn passes(&self) -> bool {
        self.verdict() == Verdict::Consistent
    }
}

impl std::fmt::Display for NeesReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "NEES (n = {}, N = {}, {} times): time average {:.3} [{:.3}, {:.3}] (batch means [{:.3}, {:.3}], lag-1 \
             corr. {:.2}; runs [{:.3}, {:.3}]); band [{:.3}, {:.3}]: inside {:.1} %, below {:.1} %, above {:.1} %: {:?}",
            self.dof,
            self.runs,
            self.samples,
            self.time_mean,
            self.interval()[0],
            self.interval()[1],
            self.time_mean_ci[0],
            self.time_mean_ci[1],
            self.batch_lag1_correlation,
            self.run_mean_ci[0],
            self.run_mean_ci[1],
            self.band[0],
            self.band[1],
            100.0 * self.fraction_inside,
            100.0 * self.fraction_below,
            100.0 * self.fraction_above,
            self.verdict()
        )
    }
}

#[cfg(test)]
mod tests;
