"""Confidence on near-chaotic answers: intervals over measured cycles, stopping rules, rankings.

The rattle of a timing train repeats only statistically: one cycle's impact impulse scatters by
a few per cent around the long-run mean (docs/rattle.md). Each case therefore yields one value
per measured cycle, and every answer is a mean with its interval:

    mean  x_bar = sum x_i / n,    sd  s = sqrt(sum (x_i - x_bar)^2 / (n - 1))
    95 % interval  x_bar +- t_{0.975, n_eff - 1} s / sqrt(n_eff)

with n_eff = n (1 - rho) / (1 + rho) when the lag-1 autocorrelation rho of successive cycles
is positive (an AR(1) variance correction: correlated cycles carry less information), else n.
Sources: Student's t interval (e.g. Montgomery & Runger, Applied Statistics, 6th ed., 8.2);
the AR(1) effective sample size (Bayley & Hammersley 1946; Zwiers & von Storch 1995).
Two cases are told apart when Welch's interval for the difference of their means excludes 0.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
# scipy.stats.t.ppf is special.stdtrit (the same bits, tested); scipy.stats itself costs a sweep's
# driver 0.4-0.8 s of CPU to import, taken from the workers while they run
from scipy.special import stdtrit

CONFIDENCE = 0.95
MIN_CYCLES = 3          # below it no standard deviation worth the name


def t_quantile(p, dof):
    """Student's t quantile of probability ``p`` with ``dof`` degrees of freedom (which may be
    fractional): scipy.stats.t.ppf's own function."""
    return stdtrit(dof, p)


@dataclass(frozen=True)
class Interval:
    """A mean over n cycles with its two-sided confidence interval (same unit as the data)."""
    mean: float
    sd: float
    n: int
    n_effective: float
    low: float
    high: float
    confidence: float = CONFIDENCE

    @property
    def half_width(self) -> float:
        return 0.5 * (self.high - self.low)

    @property
    def relative_half_width(self) -> float:
        """half width over |mean| (inf for a zero mean)"""
        return self.half_width / abs(self.mean) if self.mean else math.inf

    def contains(self, value: float) -> bool:
        return self.low <= value <= self.high

    def __str__(self) -> str:
        return (f"{self.mean:.6g} +- {self.half_width:.3g} ({self.confidence:.0%}, "
                f"n = {self.n})")


def lag1_autocorrelation(x: np.ndarray) -> float:
    """rho_1 = sum (x_i - m)(x_{i+1} - m) / sum (x_i - m)^2 (0 for fewer than 3 values)."""
    x = np.asarray(x, float)
    if len(x) < 3:
        return 0.0
    d = x - x.mean()
    den = float(d @ d)
    return float(d[:-1] @ d[1:]) / den if den > 0 else 0.0


def interval(values, confidence: float = CONFIDENCE, correlated: bool = True) -> Interval:
    """The mean of per-cycle values with its interval; ``correlated`` applies the AR(1)
    correction (off: the plain t interval for independent cycles)."""
    x = np.asarray(values, float)
    if x.ndim != 1 or len(x) < 2:
        raise ValueError(f"an interval needs at least 2 values, got {x.size}")
    if not np.all(np.isfinite(x)):
        raise ValueError("an interval needs finite values")
    if not 0.0 < confidence < 1.0:
        raise ValueError(f"confidence must be in (0, 1), got {confidence!r}")
    n = len(x)
    mean, sd = float(x.mean()), float(x.std(ddof=1))
    rho = lag1_autocorrelation(x) if correlated else 0.0
    n_eff = n * (1 - rho) / (1 + rho) if rho > 0 else float(n)
    n_eff = max(min(n_eff, float(n)), 2.0)
    half = float(t_quantile(0.5 + confidence / 2, n_eff - 1)) * sd / math.sqrt(n_eff)
    return Interval(mean, sd, n, n_eff, mean - half, mean + half, confidence)


def enough_cycles(values, target: float, max_cycles: int,
                  confidence: float = CONFIDENCE) -> bool:
    """The stopping rule of ``--cycles auto``: stop once at least MIN_CYCLES cycles give an
    interval whose half width is at most ``target`` times |mean|, or at ``max_cycles``."""
    n = len(values)
    if n >= max_cycles:
        return True
    if n < MIN_CYCLES:
        return False
    return interval(values, confidence).relative_half_width <= target


def difference(a, b, confidence: float = CONFIDENCE) -> tuple[float, float, float]:
    """Welch's interval for mean(a) - mean(b): (difference, low, high)."""
    ia, ib = interval(a, confidence), interval(b, confidence)
    va, vb = ia.sd ** 2 / ia.n_effective, ib.sd ** 2 / ib.n_effective
    se = math.sqrt(va + vb)
    if se == 0:
        d = ia.mean - ib.mean
        return d, d, d
    dof = (va + vb) ** 2 / (va ** 2 / (ia.n_effective - 1) + vb ** 2 / (ib.n_effective - 1))
    half = float(t_quantile(0.5 + confidence / 2, dof)) * se
    d = ia.mean - ib.mean
    return d, d - half, d + half


@dataclass(frozen=True)
class Ranked:
    label: object
    interval: Interval
    distinct_from_best: bool      # Welch's interval of (this - best) excludes 0


def rank(samples: dict, confidence: float = CONFIDENCE) -> list[Ranked]:
    """Cases from quietest to loudest by mean, each said to be told apart from the best or
    not at this confidence."""
    if not samples:
        return []
    intervals = {k: interval(v, confidence) for k, v in samples.items()}
    order = sorted(intervals, key=lambda k: intervals[k].mean)
    best = order[0]
    out = []
    for k in order:
        if k == best:
            out.append(Ranked(k, intervals[k], False))
            continue
        _, low, _ = difference(samples[k], samples[best], confidence)
        out.append(Ranked(k, intervals[k], low > 0))
    return out


def share_best(builds: list[dict]) -> dict:
    """Over sampled builds (each a dict case -> mean value), the share in which each case is
    the quietest (a tolerance study's answer to "is the best phase still best?")."""
    counts: dict = {}
    for build in builds:
        if build:
            best = min(build, key=build.get)
            counts[best] = counts.get(best, 0) + 1
    total = sum(counts.values())
    return {k: counts[k] / total for k in sorted(counts, key=counts.get, reverse=True)} \
        if total else {}
