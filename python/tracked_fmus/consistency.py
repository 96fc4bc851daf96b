"""The NEES consistency test of a filter over independent Monte Carlo runs,
as Bar-Shalom, Li & Kirubarajan, *Estimation with Applications to Tracking
and Navigation* (2001), section 5.4, build it; the same test as the Rust
crate's `estimation::consistency` (see its documentation for the pass rule's
reasoning).

The NEES of a state of dimension n at time k of run i,
`eps_i(k) = e' P^-1 e`, is chi-square(n) when the filter's covariance P is
its error's. Its average over N independent runs at one time is
chi-square(n N) / N: mean n, inside the two-sided 95 % band `chi2_band` at
95 % of the times. `evaluate` takes the NEES series of the runs (an N x K
array, the same K times in each run, in time order) and reports the band and
the fraction of times inside it (below, above), and the time average of the
run average with a confidence interval from B batch means (consecutive
batches, each long compared with the errors' correlation time; Student t
with B - 1 degrees of freedom), and the lag-1 correlation of the batch means
(near 0 when the batches are long enough), and the same time average's
interval from the N runs' own time averages (independent whatever the
correlation time). The test's interval is the wider of the two: where a run's
NEES stays high or low over longer than a batch (over the 8 s runs of the
paper's turn in the three-FMU loop the batch-means interval is half as wide
as the runs show), the batch means alone would reject a matched filter.

Pass rule (`Report.verdict`): consistent when the time average's interval
(`Report.interval`, 99 % by default) holds n and at least 85 % of the times lie inside the band;
an interval wholly above n is "optimistic" (the covariance too small), wholly
below "conservative" (too large); an interval holding n with too few times
inside is optimistic or conservative by the side more times fall out of the
band. Quantiles are exact (inverses of the regularised incomplete gamma and
beta functions, to a relative 1e-10), not Wilson-Hilferty.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

CONSISTENT, CONSERVATIVE, OPTIMISTIC = "consistent", "conservative", "optimistic"


def nees(err, cov):
    """NEES `e' P^-1 e` of errors `err` (K x n) with covariances `cov` (K x n x n)."""
    err, cov = np.asarray(err, float), np.asarray(cov, float)
    return np.einsum("ki,ki->k", err, np.linalg.solve(cov, err[..., None])[..., 0])


def regularised_gamma(a: float, x: float) -> float:
    """The regularised lower incomplete gamma function P(a, x): its series
    below x = a + 1, the continued fraction of Q = 1 - P above (modified Lentz)."""
    if x <= 0.0:
        return 0.0
    front = math.exp(a * math.log(x) - x - math.lgamma(a))
    if x < a + 1.0:
        term = total = 1.0 / a
        ap = a
        for _ in range(10_000):
            ap += 1.0
            term *= x / ap
            total += term
            if abs(term) < abs(total) * 1e-16:
                break
        return min(1.0, total * front)
    tiny = 1e-300
    b = x + 1.0 - a
    c, d = 1.0 / tiny, 1.0 / b
    h = d
    for i in range(1, 10_000):
        an = -i * (i - a)
        b += 2.0
        d = an * d + b
        d = tiny if abs(d) < tiny else d
        c = b + an / c
        c = tiny if abs(c) < tiny else c
        d = 1.0 / d
        delta = d * c
        h *= delta
        if abs(delta - 1.0) < 1e-16:
            break
    return max(0.0, 1.0 - front * h)


def chi2_cdf(x: float, dof: float) -> float:
    return regularised_gamma(dof / 2.0, x / 2.0)


def chi2_quantile(p: float, dof: float) -> float:
    """The chi-square(dof) quantile at 0 < p < 1 (bisection in the logarithm)."""
    lo, hi = math.log(1e-300), math.log(dof + 100.0 * math.sqrt(2.0 * dof) + 1000.0)
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if chi2_cdf(math.exp(mid), dof) < p:
            lo = mid
        else:
            hi = mid
        if hi - lo < 1e-13:
            break
    return math.exp(0.5 * (lo + hi))


def chi2_band(dof: int, runs: int, coverage: float = 0.95) -> tuple[float, float]:
    """The two-sided `coverage` band of the average of `runs` independent
    chi-square(dof) samples: chi-square(dof runs) quantiles / runs."""
    k, tail = dof * runs, (1.0 - coverage) / 2.0
    return chi2_quantile(tail, k) / runs, chi2_quantile(1.0 - tail, k) / runs


def regularised_beta(a: float, b: float, x: float) -> float:
    """The regularised incomplete beta function I_x(a, b) (continued fraction)."""
    if x <= 0.0:
        return 0.0
    if x >= 1.0:
        return 1.0
    front = math.exp(math.lgamma(a + b) - math.lgamma(a) - math.lgamma(b) + a * math.log(x) + b * math.log(1.0 - x))

    def cf(a, b, x):
        tiny = 1e-300
        qab, qap, qam = a + b, a + 1.0, a - 1.0
        c, d = 1.0, 1.0 - qab * x / qap
        d = 1.0 / (tiny if abs(d) < tiny else d)
        h = d
        for m in range(1, 10_000):
            m2 = 2 * m
            for aa in (m * (b - m) * x / ((qam + m2) * (a + m2)), -(a + m) * (qab + m) * x / ((a + m2) * (qap + m2))):
                d = 1.0 + aa * d
                d = 1.0 / (tiny if abs(d) < tiny else d)
                c = 1.0 + aa / c
                c = tiny if abs(c) < tiny else c
                delta = d * c
                h *= delta
            if abs(delta - 1.0) < 1e-16:
                break
        return h

    if x < (a + 1.0) / (a + b + 2.0):
        return front * cf(a, b, x) / a
    return 1.0 - front * cf(b, a, 1.0 - x) / b


def t_cdf(t: float, dof: float) -> float:
    tail = 0.5 * regularised_beta(dof / 2.0, 0.5, dof / (dof + t * t))
    return 1.0 - tail if t >= 0 else tail


def t_quantile(p: float, dof: float) -> float:
    """Student's t(dof) quantile at 0 < p < 1 (bisection)."""
    if p < 0.5:
        return -t_quantile(1.0 - p, dof)
    lo, hi = 0.0, 1.0
    while t_cdf(hi, dof) < p:
        hi *= 2.0
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if t_cdf(mid, dof) < p:
            lo = mid
        else:
            hi = mid
        if hi - lo < 1e-12 * max(hi, 1.0):
            break
    return 0.5 * (lo + hi)


@dataclass(frozen=True)
class Report:
    dof: int
    runs: int
    samples: int
    band: tuple[float, float]
    fraction_inside: float
    fraction_below: float
    fraction_above: float
    time_mean: float
    time_mean_ci: tuple[float, float]
    run_mean_ci: tuple[float, float]
    batch_lag1_correlation: float
    min_fraction_inside: float

    @property
    def interval(self) -> tuple[float, float]:
        """The pass rule's interval: the wider of the batch-means and the runs' intervals."""
        return min(self.time_mean_ci[0], self.run_mean_ci[0]), max(self.time_mean_ci[1], self.run_mean_ci[1])

    @property
    def verdict(self) -> str:
        n = self.dof
        lo, hi = self.interval
        if lo > n:
            return OPTIMISTIC
        if hi < n:
            return CONSERVATIVE
        if self.fraction_inside < self.min_fraction_inside:
            return OPTIMISTIC if self.fraction_above >= self.fraction_below else CONSERVATIVE
        return CONSISTENT

    @property
    def passes(self) -> bool:
        return self.verdict == CONSISTENT

    def __str__(self) -> str:
        (lo, hi), (blo, bhi), (rlo, rhi) = self.interval, self.time_mean_ci, self.run_mean_ci
        return (f"NEES (n = {self.dof}, N = {self.runs}, {self.samples} times): time average {self.time_mean:.3f} "
                f"[{lo:.3f}, {hi:.3f}] (batch means [{blo:.3f}, {bhi:.3f}], lag-1 corr. "
                f"{self.batch_lag1_correlation:.2f}; runs [{rlo:.3f}, {rhi:.3f}]); band "
                f"[{self.band[0]:.3f}, {self.band[1]:.3f}]: inside {100 * self.fraction_inside:.1f} %, below "
                f"{100 * self.fraction_below:.1f} %, above {100 * self.fraction_above:.1f} %: {self.verdict}")


def evaluate(runs, dof: int, batches: int, coverage: float = 0.95, ci_level: float = 0.99,
             min_fraction_inside: float = 0.85) -> Report:
    """The test on `runs[i, k]`, the NEES of run i at time sample k."""
    runs = np.asarray(runs, float)
    n_runs, samples = runs.shape
    if batches < 2 or samples < batches:
        raise ValueError(f"NEES test: {samples} samples in {batches} batches")
    average = runs.mean(axis=0)
    band = chi2_band(dof, n_runs, coverage)
    below, above = int(np.sum(average < band[0])), int(np.sum(average > band[1]))
    length = samples // batches
    means = average[samples - length * batches:].reshape(batches, length).mean(axis=1)
    mean, var = float(means.mean()), float(means.var(ddof=1))
    lag1 = float(np.sum((means[:-1] - mean) * (means[1:] - mean)) / ((batches - 1) * var)) if var > 0 else 0.0
    p = 0.5 + ci_level / 2.0
    half = t_quantile(p, batches - 1) * math.sqrt(var / batches)
    # the runs' own time averages over the same samples: independent
    run_means = runs[:, samples - length * batches:].mean(axis=1)
    run_half = t_quantile(p, n_runs - 1) * float(run_means.std(ddof=1)) / math.sqrt(n_runs) if n_runs >= 2 else 0.0
    return Report(dof, n_runs, samples, band, (samples - below - above) / samples, below / samples, above / samples,
                  mean, (mean - half, mean + half), (mean - run_half, mean + run_half), lag1, min_fraction_inside)
