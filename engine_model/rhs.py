"""The right-hand side of the hybrid system on flat arrays, for fixed contact states.

State x = [phi (nv), w (nv), W_in, W_diss]: deviations from the nominal motion
(q = q0 + omega_nom t + phi, v = omega_nom + w), the work done on the train by loads and
drives, and the energy its dampers took out. A driven joint's velocity follows its table;
its slot in w is unused and stays 0. Every function accepts one state (nstate,) or a batch
(n, nstate) so that the same formulas serve the integrator and the post-processing.
"""
from __future__ import annotations

from dataclasses import dataclass

from bisect import bisect_right

import numpy as np

from .contact import mesh_dissipated_power, mesh_force, select_flank, spring_force
from .kinematics import Kinematics
from .system import System
from .tables import periodic_spline_eval, periodic_spline_slope


@dataclass
class Kinematic:
    """Joint coordinates and velocities, and each contact element's deflection and rate on
    its drive and back flanks, for given states; ``cam_slope`` is d(deflection)/d(cam angle)
    of the cam term (0 without a cam)."""
    q: np.ndarray
    v: np.ndarray
    d: np.ndarray
    d_back: np.ndarray
    rate: np.ndarray
    rate_back: np.ndarray
    cam_slope: np.ndarray

    def selected(self, state: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return select_flank(state, self.d, self.d_back), select_flank(state, self.rate,
                                                                      self.rate_back)


def load_torques(sys: System, q: np.ndarray, t: np.ndarray | float = 0.0) -> np.ndarray:
    """tau_l = scale_l * T_l(q[dof_l] - phase_l) for every load, shape (..., nload);
    time harmonics use t (s)."""
    out = np.empty(q.shape[:-1] + (len(sys.load_names),))
    t = np.asarray(t, float)
    for l in range(len(sys.load_names)):
        theta = q[..., sys.load_angle_dof[l]] - sys.load_phase[l]
        kind = sys.load_kind[l]
        if kind == 0:
            value = np.full(theta.shape, sys.load_torque[l])
        elif kind == 1:
            value = periodic_spline_eval(sys.load_knots[l], sys.load_coefficients[l], theta)
        else:
            value = np.full(theta.shape, sys.load_torque[l])
            for order, amplitude, phase, in_time in sys.load_harmonics[l]:
                angle = 2 * np.pi * order * t if in_time else order * theta
                value = value + amplitude * np.cos(angle - phase)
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


def stiffness_factors(sys: System, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Stiffness factor f and df/dtheta of each element (1 and 0 where constant)."""
    f = np.ones(q.shape[:-1] + (sys.nmesh,))
    slope = np.zeros_like(f)
    for j in np.flatnonzero(sys.mesh_kvar_dof >= 0):
        theta = q[..., sys.mesh_kvar_dof[j]]
        f[..., j] = periodic_spline_eval(sys.mesh_kvar_knots[j], sys.mesh_kvar_coefficients[j],
                                         theta)
        slope[..., j] = periodic_spline_slope(sys.mesh_kvar_knots[j],
                                              sys.mesh_kvar_coefficients[j], theta)
    return f, slope


def kinematics(sys: System, t: np.ndarray | float, x: np.ndarray) -> Kinematic:
    nv = sys.nv
    t = np.asarray(t, float)[..., None]
    phi, w = x[..., :nv], x[..., nv:2 * nv]
    q = sys.q0 + sys.omega_nominal * t + phi
    v = sys.omega_nominal + w
    if len(sys.drive_dof):
        vd, _ = drive_motion(sys, q)
        v[..., sys.drive_dof] = vd
    d = phi @ sys.mesh_jacobian.T + sys.mesh_offset + sys.mesh_drift * t
    rate = v @ sys.mesh_jacobian.T
    d_back = phi @ sys.mesh_jacobian_back.T + sys.mesh_offset_back + sys.mesh_drift_back * t
    rate_back = v @ sys.mesh_jacobian_back.T
    slope = np.zeros(d.shape)
    for j in np.flatnonzero(sys.mesh_cam_dof >= 0):
        theta = q[..., sys.mesh_cam_dof[j]] - sys.mesh_cam_phase[j]
        knots, coef = sys.mesh_cam_knots[j], sys.mesh_cam_coefficients[j]
        lift = sys.mesh_cam_scale[j] * periodic_spline_eval(knots, coef, theta)
        slope[..., j] = sys.mesh_cam_scale[j] * periodic_spline_slope(knots, coef, theta)
        extra = slope[..., j] * v[..., sys.mesh_cam_dof[j]]
        d[..., j] += lift
        d_back[..., j] += lift
        rate[..., j] += extra
        rate_back[..., j] += extra
    return Kinematic(q, v, d, d_back, rate, rate_back, slope)


def element_forces(sys: System, state: np.ndarray, k: Kinematic):
    """Force F, spring part F_s, stiffness factor and its slope, and the selected
    deflection and rate of every contact element (batch; ``state`` broadcasts)."""
    d, rate = k.selected(state)
    f, f_slope = stiffness_factors(sys, k.q)
    stiffness = sys.mesh_stiffness * f
    F = mesh_force(state, d, rate, stiffness, sys.mesh_damping, sys.mesh_half_backlash,
                   sys.mesh_law)
    Fs = spring_force(state, d, stiffness, sys.mesh_half_backlash)
    return F, Fs, f, f_slope, d, rate


class _ScalarTable:
    """A periodic spline for one scalar angle at a time (plain Python floats: faster than
    numpy for single values); the same formula as tables.periodic_spline_eval."""

    def __init__(self, knots: np.ndarray, coefficients: np.ndarray):
        self.k0 = float(knots[0])
        self.period = float(knots[-1] - knots[0])
        self.knots = [float(k) for k in knots]
        self.c = [list(map(float, row)) for row in coefficients]
        self.last = len(self.knots) - 2

    def __call__(self, theta: float) -> tuple[float, float]:
        u = self.k0 + (theta - self.k0) % self.period
        i = min(max(bisect_right(self.knots, u) - 1, 0), self.last)
        dx = u - self.knots[i]
        c0, c1, c2, c3 = self.c[0][i], self.c[1][i], self.c[2][i], self.c[3][i]
        return ((c0 * dx + c1) * dx + c2) * dx + c3, (3 * c0 * dx + 2 * c1) * dx + c2


class NonFiniteDerivative(ArithmeticError):
    """The right-hand side produced inf or NaN (raised so that a stepper cannot loop on it)."""

    def __init__(self, t: float, index: int):
        super().__init__(t, index)
        self.t, self.index = t, index


class RightHandSide:
    """f(t, x) for the contact states in ``self.state`` (changed only between segments).

    ``__call__`` is the lean single-state path used by the stepper; ``forces`` and
    ``accelerations`` are the batch path used for outputs. Both use the formulas of
    contact.py; tests check that they agree.
    """

    def __init__(self, sys: System, state: np.ndarray):
        self.sys = sys
        self.nfev = 0
        self._kin = None if sys.constant_mass else Kinematics.from_system(sys)
        self._tables = [(_ScalarTable(sys.load_knots[l], sys.load_coefficients[l])
                         if sys.load_kind[l] == 1 else None) for l in range(len(sys.load_names))]
        self._drive_tables = [_ScalarTable(k, c) if k is not None else None
                              for k, c in zip(sys.drive_knots, sys.drive_coefficients)]
        self._constant_load = np.zeros(sys.nv)
        for l in range(len(sys.load_names)):
            if sys.load_kind[l] == 0:
                self._constant_load[sys.load_dof[l]] += sys.load_scale[l] * sys.load_torque[l]
        self._varying = [l for l in range(len(sys.load_names)) if sys.load_kind[l] != 0]
        self._any_limited = bool(np.any(sys.mesh_law == 1))
        self._limited = sys.mesh_law == 1
        self._general = bool(sys.has_varying_stiffness)      # the lean path: drives, cams too
        self._cams = [(int(j), int(sys.mesh_cam_dof[j]), float(sys.mesh_cam_scale[j]),
                       float(sys.mesh_cam_phase[j]),
                       _ScalarTable(sys.mesh_cam_knots[j], sys.mesh_cam_coefficients[j]))
                      for j in np.flatnonzero(sys.mesh_cam_dof >= 0)]
        self._drives = [(int(sys.drive_dof[p]), float(sys.drive_speed[p]),
                         float(sys.drive_scale[p]), self._drive_tables[p])
                        for p in range(len(sys.drive_dof))]
        self.state = state

    @property
    def state(self) -> np.ndarray:
        return self._state

    @state.setter
    def state(self, value) -> None:
        self._state = np.array(value, np.int8)
        sys = self.sys
        self._on = (self._state != 0).astype(float)
        self._shift = self._state * sys.mesh_half_backlash
        self._k_on = self._on * sys.mesh_stiffness
        self._c_on = self._on * sys.mesh_damping
        back = (self._state < 0)[:, None]
        self._G = np.where(back, sys.mesh_jacobian_back, sys.mesh_jacobian)
        self._offset = np.where(self._state < 0, sys.mesh_offset_back, sys.mesh_offset)
        self._drift = np.where(self._state < 0, sys.mesh_drift_back, sys.mesh_drift)

    def forces(self, t, x):
        """Generalized forces and the pieces of the power balance (batch path)."""
        sys = self.sys
        k = kinematics(sys, t, x)
        state = self.state
        F, Fs, f, f_slope, d, rate = element_forces(sys, state, k)
        G_active = np.where((state < 0)[:, None], sys.mesh_jacobian_back, sys.mesh_jacobian)
        Q = np.broadcast_to(sys.gravity_force, k.q.shape).copy() - F @ G_active
        for j in np.flatnonzero(sys.mesh_cam_dof >= 0):
            Q[..., sys.mesh_cam_dof[j]] -= F[..., j] * k.cam_slope[..., j]
        for j in np.flatnonzero(sys.mesh_kvar_dof >= 0):
            delta = np.where(state[j] != 0, d[..., j] - state[j] * sys.mesh_half_backlash[j], 0.0)
            Q[..., sys.mesh_kvar_dof[j]] -= 0.5 * sys.mesh_stiffness[j] * f_slope[..., j] * delta ** 2
        b = sys.spring_dof
        vb = k.v[..., b]
        for i, dof in enumerate(b):
            Q[..., dof] -= (sys.spring_preload[i] + sys.spring_stiffness[i] * k.q[..., dof]
                            + sys.spring_damping[i] * vb[..., i])
        tau = load_torques(sys, k.q, t)
        for l, dof in enumerate(sys.load_dof):
            Q[..., dof] += tau[..., l]
        p_load = np.sum(tau * k.v[..., sys.load_dof], axis=-1)
        p_diss = (np.sum(sys.spring_damping * vb * vb, axis=-1)
                  + np.sum(mesh_dissipated_power(F, Fs, rate), axis=-1))
        return k, F, Q, p_load, p_diss

    def accelerations(self, t, x, k, Q):
        """Joint accelerations and the drive torques (what each drive must supply)."""
        sys = self.sys
        if sys.constant_mass:
            M = sys.mass_matrix
        else:
            M = self._kin.mass_matrix(k.q)
            Q = (Q - sys.gravity_force + self._kin.gravity_force(k.q)
                 - self._kin.velocity_force(k.q, k.v))
        if not len(sys.drive_dof):
            a = Q @ (sys.mass_inverse.T if sys.constant_mass else np.linalg.inv(M).T)
            return a, np.zeros(Q.shape[:-1] + (0,))
        _, a_p = drive_motion(sys, k.q)
        f, p = sys.free_dof, sys.drive_dof
        a = np.empty_like(Q)
        a[..., p] = a_p
        if sys.constant_mass:
            a[..., f] = (Q[..., f] - a_p @ sys.free_drive_mass.T) @ sys.free_mass_inverse.T
        else:
            Mff, Mfp = M[np.ix_(f, f)], M[np.ix_(f, p)]
            a[..., f] = np.linalg.solve(Mff, Q[..., f] - Mfp @ a_p)
        tau_drive = a @ M[:, p] - Q[..., p]
        return a, tau_drive

    def batch(self, t, x) -> np.ndarray:
        """f for one state or many, through the batch path."""
        sys = self.sys
        k, F, Q, p_load, p_diss = self.forces(t, x)
        a, tau_drive = self.accelerations(t, x, k, Q)
        nv = sys.nv
        dx = np.empty_like(x)
        dx[..., :nv] = k.v - sys.omega_nominal
        dx[..., nv:2 * nv] = a
        dx[..., nv + sys.drive_dof] = 0.0
        dx[..., 2 * nv] = p_load + np.sum(tau_drive * k.v[..., sys.drive_dof], axis=-1)
        dx[..., 2 * nv + 1] = p_diss
        return dx

    def __call__(self, t: float, x: np.ndarray) -> np.ndarray:
        dx = self._evaluate(t, x)
        if not np.isfinite(dx).all():
            with np.errstate(all="ignore"):
                Q = self.forces(t, x)[2]          # name the joint whose force went bad
            bad = np.flatnonzero(~np.isfinite(Q))
            index = int(bad[0]) if bad.size else int(np.flatnonzero(~np.isfinite(dx))[0])
            raise NonFiniteDerivative(float(t), index)
        return dx

    def _evaluate(self, t: float, x: np.ndarray) -> np.ndarray:
        self.nfev += 1
        sys = self.sys
        if not sys.constant_mass or self._general:
            return self.batch(t, x)
        nv = sys.nv
        phi, w = x[:nv], x[nv:2 * nv]
        q = sys.q0 + sys.omega_nominal * t + phi
        v = sys.omega_nominal + w
        a_p = np.zeros(len(self._drives))
        for i, (dof, speed, scale, table) in enumerate(self._drives):
            v[dof] = speed
            if table is not None:
                value, slope = table(float(q[dof]))
                v[dof] += scale * value
                a_p[i] = scale * slope * v[dof]
        G = self._G
        d = G @ phi + self._offset + self._drift * t
        rate = G @ v
        cam_slope = []
        for j, dof, scale, phase, table in self._cams:
            value, slope = table(float(q[dof]) - phase)
            d[j] += scale * value
            rate[j] += scale * slope * v[dof]
            cam_slope.append(scale * slope)
        spring = self._k_on * (d - self._shift)
        F = spring + self._c_on * rate
        if self._any_limited:
            F = np.where(self._limited & (self._state > 0), np.maximum(F, 0.0),
                         np.where(self._limited & (self._state < 0), np.minimum(F, 0.0), F))
        Q = sys.gravity_force + self._constant_load - F @ G
        for (j, dof, *_), slope in zip(self._cams, cam_slope):
            Q[dof] -= F[j] * slope
        b = sys.spring_dof
        vb = v[b]
        Q[b] -= sys.spring_preload + sys.spring_stiffness * q[b] + sys.spring_damping * vb
        p_load = float(self._constant_load @ v)
        for l in self._varying:
            dof = sys.load_dof[l]
            theta = float(q[sys.load_angle_dof[l]]) - sys.load_phase[l]
            if self._tables[l] is not None:
                value = self._tables[l](theta)[0]
            else:
                value = sys.load_torque[l]
                for order, amplitude, phase, in_time in sys.load_harmonics[l]:
                    angle = 2 * np.pi * order * t if in_time else order * theta
                    value += amplitude * np.cos(angle - phase)
            tau = sys.load_scale[l] * value
            Q[dof] += tau
            p_load += tau * float(v[dof])
        dx = np.empty_like(x)
        dx[:nv] = w
        if self._drives:
            dx[sys.drive_dof] = v[sys.drive_dof] - sys.omega_nominal[sys.drive_dof]
            f, p = sys.free_dof, sys.drive_dof
            a = np.empty(nv)
            a[p] = a_p
            a[f] = sys.free_mass_inverse @ (Q[f] - sys.free_drive_mass @ a_p)
            dx[nv:2 * nv] = a
            dx[nv + p] = 0.0
            p_load += float((sys.mass_matrix[p] @ a - Q[p]) @ v[p])   # drive torque x speed
        else:
            dx[nv:2 * nv] = sys.mass_inverse @ Q
        dx[2 * nv] = p_load
        dx[2 * nv + 1] = float(sys.spring_damping @ (vb * vb)) + float((F - spring) @ rate)
        return dx
