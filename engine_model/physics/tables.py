"""Periodic cubic splines (tables of torque, speed, lift or stiffness factor vs angle) and
the cubic Hermite extremes of the graze check.

A table of one period has knots k_0 < ... < k_n (rad) and per interval i the coefficients
c0..c3 (highest power first): y = ((c0 dx + c1) dx + c2) dx + c3, dx = u - k_i, where
u = k_0 + mod(theta - k_0, k_n - k_0) and i = bisect_right(knots, u) - 1 clipped to
[0, n - 1]. The numpy forms take ``knots`` (n + 1,) and ``coefficients`` (4, n); the
compiled twin reads the knots at ``knots[ks: ks + n + 1]`` and interval i's coefficients at
``coef[cs + 4 i: cs + 4 i + 4]`` of flat buffers (compiled/pack.py's layout).
"""
from __future__ import annotations

import numpy as np

from .jit import compiled


def periodic_interval(knots: np.ndarray, angle: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Interval index i and offset dx (rad) of each angle, wrapped into the period."""
    period = knots[-1] - knots[0]
    u = np.fmod(angle - knots[0], period)   # np.mod(., period) bit for bit (period > 0,
    u = np.where(u < 0, u + period, u) + 0.0    # +0.0 for a zero) at two thirds of its cost
    i = np.searchsorted(knots, knots[0] + u, side="right") - 1
    i = np.minimum(np.maximum(i, 0), len(knots) - 2)      # np.clip, at a third of its cost
    return i, knots[0] + u - knots[i]


def _cubic_value(c, dx):
    return ((c[0] * dx + c[1]) * dx + c[2]) * dx + c[3]


def _cubic_slope(c, dx):
    return (3 * c[0] * dx + 2 * c[1]) * dx + c[2]


def _pieces(knots: np.ndarray, coefficients: np.ndarray, angle: np.ndarray):
    """The coefficients (4, ...) of each angle's interval and its offset dx (rad)."""
    i, dx = periodic_interval(knots, angle)
    return coefficients[:, i], dx


def periodic_spline_eval(knots: np.ndarray, coefficients: np.ndarray,
                         angle: np.ndarray) -> np.ndarray:
    """y(angle), in the table's units."""
    return _cubic_value(*_pieces(knots, coefficients, angle))


def periodic_spline_slope(knots: np.ndarray, coefficients: np.ndarray,
                          angle: np.ndarray) -> np.ndarray:
    """dy/dangle, in the table's units per rad."""
    return _cubic_slope(*_pieces(knots, coefficients, angle))


def periodic_spline_eval_slope(knots: np.ndarray, coefficients: np.ndarray,
                               angle: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(periodic_spline_eval, periodic_spline_slope) with one interval search."""
    c, dx = _pieces(knots, coefficients, angle)
    return _cubic_value(c, dx), _cubic_slope(c, dx)


def periodic_spline_mean(knots: np.ndarray, coefficients: np.ndarray) -> float:
    """Mean over one period: the exact integral of the cubic pieces,
    sum (c0 h^4/4 + c1 h^3/3 + c2 h^2/2 + c3 h), over the period."""
    h = np.diff(knots)
    c = coefficients
    integral = np.sum(c[0] * h**4 / 4 + c[1] * h**3 / 3 + c[2] * h**2 / 2 + c[3] * h)
    return float(integral / (knots[-1] - knots[0]))


@compiled(inline=True)
def periodic_spline_jit(knots, ks, n, coef, cs, rate, theta):
    """periodic_spline_eval and periodic_spline_slope at one angle: (y, dy/dangle). ``rate``
    = n / period (intervals per radian) only guesses the interval, which the search then
    finds exactly, so it needs no exact value. The buffer indices are >= 0 and taken as
    unsigned (np.uint64): numba then leaves out the wraparound of negative indices."""
    at0 = np.uint64(ks)
    k0 = knots[at0]
    period = knots[at0 + np.uint64(n)] - k0
    u = theta - k0                             # np.mod(u, period), bit for bit:
    if u < 0.0:
        if u >= -period:                       # fmod(u, p) = u, then u + p
            u = u + period
        else:
            u = np.mod(u, period)
    elif u >= period:
        if u < 2 * period:                     # fmod(u, p) = u - p, exact (Sterbenz)
            u = u - period
        else:
            u = np.mod(u, period)
    at = k0 + u
    # bisect_right(knots, at) - 1 clipped to [0, n - 1]: guessed from the mean spacing
    # (tables are mostly even grids), then walked to
    i = int(u * rate)
    if i > n - 1:
        i = n - 1
    if i < 0:
        i = 0
    walked = 0
    while i < n - 1 and knots[np.uint64(ks + i + 1)] <= at and walked < 4:
        i += 1
        walked += 1
    while i > 0 and knots[np.uint64(ks + i)] > at and walked < 4:
        i -= 1
        walked += 1
    if walked == 4:                            # an uneven grid: bisect
        lo, hi = 0, n + 1
        while lo < hi:
            mid = (lo + hi) // 2
            if at < knots[ks + mid]:
                hi = mid
            else:
                lo = mid + 1
        i = min(max(lo - 1, 0), n - 1)
    dx = at - knots[np.uint64(ks + i)]
    c = np.uint64(cs + 4 * i)
    c0 = coef[c]
    c1 = coef[c + np.uint64(1)]
    c2 = coef[c + np.uint64(2)]
    c3 = coef[c + np.uint64(3)]
    return ((c0 * dx + c1) * dx + c2) * dx + c3, (3 * c0 * dx + 2 * c1) * dx + c2


def hermite_extremes(d0, d1, r0, r1, h):
    """Max and min of the cubic Hermite through (d0, r0) and (d1, r1) on [0, h] (d in m,
    r in m/s, h in s), where they are (as fractions of the step; 1.0 or 0.0 where an end is
    the extreme), and its max and min on (0, h] (the end and the interior extrema, not the
    start: the end of the step before, whose guards were checked there): the graze check
    of the event location compares the latter with the guards and samples at the former."""
    a = 2 * d0 + h * r0 - 2 * d1 + h * r1
    b = -3 * d0 - 2 * h * r0 + 3 * d1 - h * r1
    c = h * r0
    hi = np.maximum(d0, d1)
    lo = np.minimum(d0, d1)
    s_hi = np.where(d1 >= d0, 1.0, 0.0)
    s_lo = 1.0 - s_hi
    reach_hi = reach_lo = d1 + 0.0 * d0
    with np.errstate(divide="ignore", invalid="ignore"):
        disc = np.sqrt(np.maximum(b * b - 3 * a * c, 0.0))
        for sign in (1.0, -1.0):
            s = np.where(np.abs(a) > 1e-300, (-b + sign * disc) / (3 * a),
                         np.where(np.abs(b) > 1e-300, -c / (2 * b), 0.5))
            inside = (s > 0) & (s < 1)
            s = np.where(inside, s, 0.0)
            p = ((a * s + b) * s + c) * s + d0
            s_hi, s_lo = np.where(p > hi, s, s_hi), np.where(p < lo, s, s_lo)
            hi, lo = np.maximum(hi, p), np.minimum(lo, p)
            p_inside = np.where(inside, p, d1)
            reach_hi, reach_lo = np.maximum(reach_hi, p_inside), np.minimum(reach_lo, p_inside)
    return hi, lo, s_hi, s_lo, reach_hi, reach_lo


def hermite_gap(d0, d1, r0, r1, a0, a1, h):
    """Largest distance (m) on [0, h] between the cubic Hermite through (d, r) at both ends
    and the quintic through (d, r, a) at both ends (a in m/s^2): an estimate of the cubic's
    own interpolation error, which the graze check adds to its margin. The two differ by
    D(s) = s^2 (1 - s)^2 (alpha + beta s) with D''(0) = 2 alpha = h^2 a0 - H''(0) and
    D''(1) = 2 (alpha + beta) = h^2 a1 - H''(1) (H the cubic, s = t / h), so
    |D| <= max(|alpha|, |alpha + beta|) / 16."""
    step = d1 - d0
    curve0 = h * h * a0 - (6 * step - h * (4 * r0 + 2 * r1))
    curve1 = h * h * a1 - (-6 * step + h * (2 * r0 + 4 * r1))
    return np.maximum(np.abs(curve0), np.abs(curve1)) / 32


# the graze check's margin on a step: its fixed margin (m, a fraction of the backlash), or
# where the cubic's own error is known (hermite_gap) GAP_SAFETY times that error plus
# GAP_FLOOR of the fixed margin, whichever is smaller
GAP_SAFETY = 2.0
GAP_FLOOR = 1e-3


def graze_margin(margin, gap):
    """The margin (m) of the graze check on a step: ``gap`` NaN keeps ``margin``."""
    return np.fmin(margin, GAP_SAFETY * gap + GAP_FLOOR * margin)


@compiled()
def graze_margin_jit(margin, gap):
    """graze_margin for one element."""
    adaptive = GAP_SAFETY * gap + GAP_FLOOR * margin
    return adaptive if adaptive < margin else margin


@compiled()
def hermite_gap_jit(d0, d1, r0, r1, a0, a1, h):
    """hermite_gap for one element."""
    step = d1 - d0
    curve0 = h * h * a0 - (6 * step - h * (4 * r0 + 2 * r1))
    curve1 = h * h * a1 - (-6 * step + h * (2 * r0 + 4 * r1))
    return max(abs(curve0), abs(curve1)) / 32


@compiled()
def hermite_extremes_jit(d0, d1, r0, r1, h):
    """hermite_extremes for one element: (hi, lo, s_hi, s_lo, reach_hi, reach_lo)."""
    a = 2 * d0 + h * r0 - 2 * d1 + h * r1
    b = -3 * d0 - 2 * h * r0 + 3 * d1 - h * r1
    c = h * r0
    hi = max(d0, d1)
    lo = min(d0, d1)
    s_hi = 1.0 if d1 >= d0 else 0.0
    s_lo = 1.0 - s_hi
    reach_hi = d1
    reach_lo = d1
    disc = np.sqrt(max(b * b - 3 * a * c, 0.0))
    for sign in (1.0, -1.0):
        if abs(a) > 1e-300:
            s = (-b + sign * disc) / (3 * a)
        elif abs(b) > 1e-300:
            s = -c / (2 * b)
        else:
            s = 0.5
        inside = s > 0 and s < 1
        if not inside:
            s = 0.0
        p = ((a * s + b) * s + c) * s + d0
        if p > hi:
            s_hi = s
        if p < lo:
            s_lo = s
        hi = max(hi, p)
        lo = min(lo, p)
        if inside:
            reach_hi = max(reach_hi, p)
            reach_lo = min(reach_lo, p)
    return hi, lo, s_hi, s_lo, reach_hi, reach_lo
