"""External loads and prescribed drives.

A load l acts on joint ``load_dof[l]`` with tau = scale * T(theta), theta = q[angle_dof] -
phase (rad), and T either constant, a periodic table T(theta) or harmonics
T = mean + sum a_r cos(order_r theta - phase_r) (in angle) or a_r cos(2 pi f_r t - phase_r)
(in time, f_r in Hz); N m on a rotation, N on a prismatic joint. Its power on the train is
tau v[load_dof]. A drive p prescribes its joint's speed v = speed + scale * T(theta)
(rad/s; T a periodic table of the joint's own angle, or none) and so its acceleration
a = dv/dt = scale T'(theta) v.

Harmonic rows are (order or Hz, amplitude, phase, in_time): ``System.load_harmonics[l]`` as
tuples for the numpy form, rows of 4 in a flat buffer for the compiled twin.
"""
from __future__ import annotations

import numpy as np

from ..system import System
from .jit import compiled
from .tables import periodic_spline_eval, periodic_spline_slope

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


def load_torques(sys: System, q: np.ndarray, t: np.ndarray | float = 0.0) -> np.ndarray:
    """tau_l = scale_l * T_l(q[angle_dof_l] - phase_l) for every load, shape (..., nload);
    time harmonics use t (s)."""
    out = np.empty(q.shape[:-1] + (len(sys.load_names),))
    t = np.asarray(t, float)
    for l in range(len(sys.load_names)):
        theta = q[..., sys.load_angle_dof[l]] - sys.load_phase[l]
        kind = sys.load_kind[l]
        if kind == CONSTANT:
            value = np.full(theta.shape, sys.load_torque[l])
        elif kind == TABLE:
            value = periodic_spline_eval(sys.load_knots[l], sys.load_coefficients[l], theta)
        else:
            value = harmonic_value(sys.load_torque[l], sys.load_harmonics[l], theta, t)
        out[..., l] = sys.load_scale[l] * value
    return out


def drive_motion(sys: System, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Velocity and acceleration of each driven joint, shape (..., ndrive)."""
    n = len(sys.drive_dof)
    v = np.empty(q.shape[:-1] + (n,))
    a = np.zeros_like(v)
    for p in range(n):
        theta = q[..., sys.drive_dof[p]]
        v[..., p] = sys.drive_speed[p]
        if sys.drive_knots[p] is not None:
            knots, coef = sys.drive_knots[p], sys.drive_coefficients[p]
            v[..., p] += sys.drive_scale[p] * periodic_spline_eval(knots, coef, theta)
            a[..., p] = sys.drive_scale[p] * periodic_spline_slope(knots, coef, theta) * v[..., p]
    return v, a


@compiled(inline=True)
def drive_motion_jit(speed, scale, value, slope):
    """drive_motion of one drive from its table's value and slope at its angle: (v, a)."""
    v = speed + scale * value
    return v, scale * slope * v
