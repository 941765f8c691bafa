"""External loads and prescribed drives.

A load l acts on joint ``load_dof[l]`` with tau = scale * T(theta), theta = q[angle_dof] -
phase (rad), and T either constant, a periodic table T(theta) or harmonics
T = mean + sum a_r cos(order_r theta - phase_r) (in angle) or a_r cos(2 pi f_r t - phase_r)
(in time, f_r in Hz); N m on a rotation, N on a prismatic joint. Its power on the train is
tau v[load_dof]. A drive p prescribes its joint's speed v = speed + scale * T(theta)
(rad/s; T a periodic table of the joint's own angle, or none) and so its acceleration
a = dv/dt = scale T'(theta) v.

Run-ups (a linear ramp of the drive's mean speed, ``System.ramp`` = (t0, duration S,
ratio n1/n0, n0 in rpm)): the nominal rotation follows the ramp, q_nom = q0 + omega_nom
tau(t) with tau' = r(t) = n(t)/n0 = 1 + (n1/n0 - 1)(t - t0)/S on [t0, t0 + S] (``ramp_clock``),
so the state stays a small deviation. A drive then prescribes v = r speed + scale T(theta, n)
and a = r' speed + scale (dT/dtheta v + dT/dn dn/dt); a load tau = scale T(theta, n). T(., n)
is linear in n between the tables of the speed grid (``System.speed_grid``, rpm) that
bracket n (``speed_weight``): T = T_i + alpha (T_i+1 - T_i), equal tables giving T_i bit
for bit. Without a ramp tau = t, r = 1, r' = 0 exactly, and every formula reduces to the
constant-speed one bit for bit.

Harmonic rows are (order or Hz, amplitude, phase, in_time): ``System.load_harmonics[l]`` as
tuples for the numpy form, rows of 4 in a flat buffer for the compiled twin.
"""
from __future__ import annotations

import numpy as np

from ..system import System
from .jit import compiled
from .tables import periodic_spline_eval, periodic_spline_eval_slope

CONSTANT, TABLE, HARMONIC = 0, 1, 2    # System.load_kind


def harmonic_value(mean: float, harmonics, theta: np.ndarray, t: np.ndarray | float) -> np.ndarray:
    """mean + sum a cos(angle - phase), angle = order theta or 2 pi f t."""
    value = np.full(np.shape(theta), mean)
    for order, amplitude, phase, in_time in harmonics:
        angle = 2 * np.pi * order * t if in_time else order * theta
        value = value + amplitude * np.cos(angle - phase)
    return value


@compiled(inline=True)
def harmonic_value_jit(mean, rows, base, start, stop, theta, t):
    """harmonic_value with the rows start .. stop - 1 of the flat buffer ``rows``, row r at
    rows[base + 4 r: base + 4 r + 4]."""
    value = mean
    for r in range(start, stop):
        h = base + 4 * r
        order = rows[h]
        if rows[h + 3] != 0.0:
            angle = 2 * np.pi * order * t
        else:
            angle = order * theta
        value = value + rows[h + 1] * np.cos(angle - rows[h + 2])
    return value


def ramp_clock(ramp: np.ndarray, t: np.ndarray | float):
    """Nominal time tau (s), speed ratio r = n / n0 = dtau/dt and dr/dt (1/s) at time t of
    the ramp (t0, duration, ratio, n0_rpm); duration 0: no ramp (tau = t, and r = 1.0,
    r' = 0.0 as plain floats: nothing to allocate in every right-hand side)."""
    t = np.asarray(t, float)
    t0, duration, ratio = float(ramp[0]), float(ramp[1]), float(ramp[2])
    if duration <= 0.0:
        return t, 1.0, 0.0
    slope = (ratio - 1.0) / duration
    u = np.minimum(np.maximum(t - t0, 0.0), duration)
    after = np.maximum(t - t0 - duration, 0.0)
    tau = t + slope * u * u * 0.5 + (ratio - 1.0) * after
    inside = (t - t0 > 0.0) & (t - t0 < duration)
    return tau, 1.0 + slope * u, np.where(inside, slope, 0.0)


@compiled(inline=True)
def ramp_clock_jit(t0, duration, ratio, t):
    """ramp_clock at one time: (tau, r, r')."""
    if duration <= 0.0:
        return t, 1.0, 0.0
    slope = (ratio - 1.0) / duration
    u = min(max(t - t0, 0.0), duration)
    after = max(t - t0 - duration, 0.0)
    tau = t + slope * u * u * 0.5 + (ratio - 1.0) * after
    rate = slope if (t - t0 > 0.0 and t - t0 < duration) else 0.0
    return tau, 1.0 + slope * u, rate


def speed_weight(grid: np.ndarray, n: np.ndarray):
    """Interval i of the ascending speed grid (rpm) that holds n (rpm), the weight alpha of
    grid[i + 1] and dalpha/dn (1/rpm); 0, 0.0, 0.0 with fewer than two speeds."""
    if len(grid) < 2:
        return 0, 0.0, 0.0
    n = np.asarray(n, float)
    i = np.minimum(np.maximum(np.searchsorted(grid, n, side="right") - 1, 0), len(grid) - 2)
    width = grid[i + 1] - grid[i]
    return i, (n - grid[i]) / width, 1.0 / width


@compiled(inline=True)
def speed_weight_jit(grid, start, count, n):
    """speed_weight of one speed, the grid at grid[start: start + count]: (i, alpha,
    dalpha/dn)."""
    if count < 2:
        return 0, 0.0, 0.0
    i = 0
    while i < count - 2 and grid[start + i + 1] <= n:
        i += 1
    width = grid[start + i + 1] - grid[start + i]
    return i, (n - grid[start + i]) / width, 1.0 / width


@compiled(inline=True)
def speed_blend_jit(value, slope, value_next, slope_next, alpha):
    """T = T_i + alpha (T_i+1 - T_i) and its slope in angle."""
    return value + alpha * (value_next - value), slope + alpha * (slope_next - slope)


def _ramp_speed(sys: System, t):
    """(tau, r, r', i, alpha, dalpha/dt) of ``sys``'s ramp at t (arrays of t's shape)."""
    tau, r, rate = ramp_clock(sys.ramp, t)
    i, alpha, per_rpm = speed_weight(sys.speed_grid, sys.ramp[3] * r)
    return tau, r, rate, i, alpha, per_rpm * sys.ramp[3] * rate


def _speed_table(tables, i, alpha, theta, slope: bool):
    """T(theta, n) of a table given per grid speed (and dT/dtheta, dT/dalpha): each sample
    from the two tables around its speed."""
    i, alpha = np.broadcast_to(i, theta.shape), np.broadcast_to(alpha, theta.shape)
    value, value_next = np.empty(theta.shape), np.empty(theta.shape)
    s, s_next = np.zeros(theta.shape), np.zeros(theta.shape)
    for g in np.unique(i):
        at = i == g
        for (knots, coef), v, sl in ((tables[g], value, s), (tables[g + 1], value_next, s_next)):
            if slope:
                v[at], sl[at] = periodic_spline_eval_slope(knots, coef, theta[at])
            else:
                v[at] = periodic_spline_eval(knots, coef, theta[at])
    return (value + alpha * (value_next - value), s + alpha * (s_next - s),
            value_next - value)


def _speed_tables(sys: System, kind: str, index: int):
    tables = getattr(sys, f"{kind}_speed_tables")
    return tables[index] if tables and len(sys.speed_grid) > 1 else None


def load_torques(sys: System, q: np.ndarray, t: np.ndarray | float = 0.0) -> np.ndarray:
    """tau_l = scale_l * T_l(q[angle_dof_l] - phase_l) for every load, shape (..., nload);
    time harmonics use t (s); a run-up's tables are those of the drive's speed at t."""
    out = np.empty(q.shape[:-1] + (len(sys.load_names),))
    t = np.asarray(t, float)
    _, _, _, i, alpha, _ = _ramp_speed(sys, t)
    for l in range(len(sys.load_names)):
        theta = q[..., sys.load_angle_dof[l]] - sys.load_phase[l]
        kind = sys.load_kind[l]
        if kind == CONSTANT:
            value = np.full(theta.shape, sys.load_torque[l])
        elif (tables := _speed_tables(sys, "load", l)) is not None:
            value = _speed_table(tables, i, alpha, theta, False)[0]
        elif kind == TABLE:
            value = periodic_spline_eval(sys.load_knots[l], sys.load_coefficients[l], theta)
        else:
            value = harmonic_value(sys.load_torque[l], sys.load_harmonics[l], theta, t)
        out[..., l] = sys.load_scale[l] * value
    return out


def drive_motion(sys: System, q: np.ndarray, t: np.ndarray | float = 0.0
                 ) -> tuple[np.ndarray, np.ndarray]:
    """Velocity and acceleration of each driven joint at time t (s), shape (..., ndrive)."""
    n = len(sys.drive_dof)
    v = np.empty(q.shape[:-1] + (n,))
    a = np.empty_like(v)
    _, r, rate, i, alpha, alpha_rate = _ramp_speed(sys, np.asarray(t, float))
    for p in range(n):
        theta = q[..., sys.drive_dof[p]]
        value = slope = value_rate = np.zeros(theta.shape)
        if (tables := _speed_tables(sys, "drive", p)) is not None:
            value, slope, step = _speed_table(tables, i, alpha, theta, True)
            value_rate = step * alpha_rate
        elif sys.drive_knots[p] is not None:
            knots, coef = sys.drive_knots[p], sys.drive_coefficients[p]
            value, slope = periodic_spline_eval_slope(knots, coef, theta)
        speed, scale = sys.drive_speed[p], sys.drive_scale[p]
        v[..., p] = speed * r + scale * value
        a[..., p] = speed * rate + (scale * slope * v[..., p] + scale * value_rate)
    return v, a


@compiled(inline=True)
def drive_motion_jit(speed, scale, value, slope, ratio, ratio_rate, value_rate):
    """drive_motion of one drive from its table's value, slope in angle and rate in time
    (dT/dn dn/dt) at its angle, and the ramp's speed ratio and its rate: (v, a)."""
    v = speed * ratio + scale * value
    return v, speed * ratio_rate + (scale * slope * v + scale * value_rate)
