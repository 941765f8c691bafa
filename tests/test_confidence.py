"""Intervals over measured cycles (issue 16), checked on synthetic data with a known mean.

Coverage: of 200 intervals at 95 %, the number that contain the true mean is binomial(200,
0.95): mean 190, sd sqrt(200 x 0.95 x 0.05) = 3.08. The tests accept 181..198 (about
+-3 sd; a fixed seed makes each run the same draw, so the test is deterministic, and the band
is what a correct interval passes with probability > 0.997 for any seed). A plain t interval
on AR(1) data with rho = 0.6 covers only about 70 % (its variance is too small by (1 + rho)/(1
- rho) = 4; measured here: 133 of 200), which the same band rejects; the corrected one
covers 187 of 200.
"""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats

from engine_model.confidence import (MIN_CYCLES, difference, enough_cycles, interval,
                                     lag1_autocorrelation, rank, share_best)

LOW, HIGH = 181, 198


def ar1(rng, n, rho, mean=10.0, sd=0.3):
    x = np.empty(n)
    x[0] = rng.normal() * sd
    for i in range(1, n):
        x[i] = rho * x[i - 1] + rng.normal() * sd * math.sqrt(1 - rho ** 2)
    return mean + x


def test_the_interval_is_students_t_for_independent_cycles():
    x = np.array([2.31, 2.18, 2.40, 2.27, 2.35, 2.22, 2.29, 2.33])
    iv = interval(x, correlated=False)
    half = stats.t.ppf(0.975, 7) * x.std(ddof=1) / math.sqrt(8)
    assert iv.mean == pytest.approx(x.mean(), rel=1e-15)
    assert iv.half_width == pytest.approx(half, rel=1e-12)
    assert iv.contains(x.mean()) and iv.n == 8


def test_the_quantile_is_scipy_stats_t_bit_for_bit():
    """confidence takes Student's quantile from scipy.special (scipy.stats costs a sweep's
    driver 0.4-0.8 s of CPU to import); stats.t.ppf computes it with the same function, so
    the values must be equal exactly, also for the fractional n_eff - 1 of correlated cycles."""
    import subprocess
    import sys
    from engine_model.confidence import t_quantile
    dof = np.concatenate([np.linspace(0.05, 60, 2401), [1e-6, 1e3, 1e6, np.inf]])
    for p in (0.9, 0.95, 0.975, 0.995):
        assert np.array_equal(t_quantile(p, dof), stats.t.ppf(p, dof))
    code = ("import sys, engine_model.confidence, engine_model.sweep; "
            "print('scipy.stats' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.split()
    assert out == ["False"]


@pytest.mark.parametrize("n", [4, 8, 30])
def test_about_95_percent_of_200_intervals_contain_the_mean(n):
    rng = np.random.default_rng(1234 + n)
    hits = sum(interval(rng.normal(10.0, 0.3, n)).contains(10.0) for _ in range(200))
    assert LOW <= hits <= HIGH


def test_correlated_cycles_widen_the_interval_and_keep_the_coverage():
    rng = np.random.default_rng(99)
    samples = [ar1(rng, 40, 0.6) for _ in range(200)]
    plain = sum(interval(s, correlated=False).contains(10.0) for s in samples)
    corrected = sum(interval(s).contains(10.0) for s in samples)
    assert plain < LOW                       # the plain interval is too narrow here
    assert LOW <= corrected <= HIGH
    assert lag1_autocorrelation(ar1(rng, 5000, 0.6)) == pytest.approx(0.6, abs=0.05)


def test_cycles_auto_stops_by_its_rule():
    rng = np.random.default_rng(5)
    values = list(rng.normal(1.0, 0.05, 2))
    assert not enough_cycles(values, 0.05, 50)             # below MIN_CYCLES
    while not enough_cycles(values, 0.02, 50):
        values.append(rng.normal(1.0, 0.05))
    n = len(values)
    assert n >= MIN_CYCLES
    assert interval(values).relative_half_width <= 0.02
    assert interval(values[:-1]).relative_half_width > 0.02 or n - 1 < MIN_CYCLES
    assert enough_cycles(list(rng.normal(1, 10, 7)), 0.01, 7)   # max_cycles reached


def test_rankings_say_which_cases_cannot_be_told_apart():
    rng = np.random.default_rng(7)
    samples = {0: rng.normal(1.00, 0.03, 12), 24: rng.normal(1.005, 0.03, 12),
               48: rng.normal(1.30, 0.03, 12)}
    ranked = rank(samples)
    assert [r.label for r in ranked][-1] == 48
    by = {r.label: r for r in ranked}
    assert by[48].distinct_from_best
    assert not by[24].distinct_from_best or not by[0].distinct_from_best
    d, lo, hi = difference(samples[48], samples[0])
    assert lo > 0 and lo < d < hi


def test_share_of_builds_in_which_each_case_is_best():
    builds = [{"a": 1.0, "b": 2.0}, {"a": 3.0, "b": 2.0}, {"a": 0.5, "b": 2.0}, {}]
    assert share_best(builds) == {"a": 2 / 3, "b": 1 / 3}


def test_bad_input_is_refused():
    with pytest.raises(ValueError, match="at least 2 values, got 1"):
        interval([1.0])
    with pytest.raises(ValueError, match="finite values"):
        interval([1.0, float("nan")])
