"""The right-hand side of the hybrid system on flat arrays, for fixed contact states.

State x = [phi (nv), w (nv), W_in, W_diss]: deviations from the nominal motion
(q = q0 + omega_nom tau + phi, v = omega_nom r + w, with tau = t and r = 1 but in a run-up,
where they follow the ramp: physics/loads.py ramp_clock), the work done on the train by loads and
drives, and the energy its dampers took out. A driven joint's velocity follows its table;
its slot in w is unused and stays 0. Every function accepts one state (nstate,) or a batch
(n, nstate) so that the same formulas serve the integrator and the post-processing.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from .physics.contact import (backlash_damping_force, cam_lift, contact_dissipated_power,
                              contact_force, select_flank, spring_force, stiffness_variation_force)
from .physics.journal import film_force, journal_deflection
from .physics.loads import drive_motion, load_torques, ramp_clock
from .physics.planar_block import block_solve, planar_block, planar_block_jit
from .physics.tables import periodic_spline_eval_slope
from .kinematics import Kinematics
from .system import System

__all__ = ["Kinematic", "NonFiniteDerivative", "RightHandSide", "block_terms", "drive_motion",
           "contact_accelerations", "element_accelerations", "element_forces",
           "flank_accelerations", "joint_accelerations", "journal_film_forces",
           "kinematics", "load_torques", "stiffness_factors"]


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
    journal_ux: np.ndarray | None = None     # (..., njournal): e_r, the dry contact's line
    journal_uy: np.ndarray | None = None
    drive_acceleration: np.ndarray | None = None   # (..., ndrive): from the drives' tables

    def selected(self, state: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return select_flank(state, self.d, self.d_back), select_flank(state, self.rate,
                                                                      self.rate_back)


@dataclass(frozen=True)
class _Layout:
    """What the right-hand side looks up in every call, found once per System: elements
    with a cam and with a stiffness variation, the deflection offsets, and whether every
    spring sits on its own joint (then the spring forces go in as one indexed update)."""
    cams: np.ndarray
    kvars: np.ndarray
    offset: np.ndarray
    offset_back: np.ndarray
    springs_distinct: bool


@lru_cache(maxsize=16)       # System is frozen and hashed by identity
def _layout(sys: System) -> _Layout:
    return _Layout(np.flatnonzero(sys.mesh_cam_dof >= 0), np.flatnonzero(sys.mesh_kvar_dof >= 0),
                   sys.mesh_offset, sys.mesh_offset_back,
                   len(set(sys.spring_dof.tolist())) == len(sys.spring_dof))


def stiffness_factors(sys: System, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Stiffness factor f and df/dtheta of each element (1 and 0 where constant; read-only
    when no element varies)."""
    shape = q.shape[:-1] + (sys.nmesh,)
    if not len(_layout(sys).kvars):
        return np.broadcast_to(1.0, shape), np.broadcast_to(0.0, shape)
    f = np.ones(shape)
    slope = np.zeros_like(f)
    for j in _layout(sys).kvars:
        theta = q[..., sys.mesh_kvar_dof[j]]
        f[..., j], slope[..., j] = periodic_spline_eval_slope(
            sys.mesh_kvar_knots[j], sys.mesh_kvar_coefficients[j], theta)
    return f, slope


def kinematics(sys: System, t: np.ndarray | float, x: np.ndarray) -> Kinematic:
    nv = sys.nv
    time = np.asarray(t, float)
    tau, ratio, _ = ramp_clock(sys.ramp, time[..., None])
    phi, w = x[..., :nv], x[..., nv:2 * nv]
    q = sys.q0 + sys.omega_nominal * tau + phi
    v = sys.omega_nominal * ratio + w
    drive_a = None
    if len(sys.drive_dof):
        vd, drive_a = drive_motion(sys, q, time)
        v[..., sys.drive_dof] = vd
    lay = _layout(sys)
    d = phi @ sys.mesh_jacobian.T + lay.offset + sys.mesh_drift * tau
    rate = v @ sys.mesh_jacobian.T
    d_back = phi @ sys.mesh_jacobian_back.T + lay.offset_back + sys.mesh_drift_back * tau
    rate_back = v @ sys.mesh_jacobian_back.T
    slope = np.zeros(d.shape)
    for j in lay.cams:
        theta = q[..., sys.mesh_cam_dof[j]] - sys.mesh_cam_phase[j]
        knots, coef = sys.mesh_cam_knots[j], sys.mesh_cam_coefficients[j]
        lift, slope[..., j], extra = cam_lift(sys.mesh_cam_scale[j],
                                              *periodic_spline_eval_slope(knots, coef, theta),
                                              v[..., sys.mesh_cam_dof[j]])
        d[..., j] += lift
        d_back[..., j] += lift
        rate[..., j] += extra
        rate_back[..., j] += extra
    ux = uy = None
    if sys.has_journals:                  # the dry contacts' deflection e and rate e'
        e, e_rate, ux, uy = _journal_deflection(q[..., sys.journal_x_dof],
                                                q[..., sys.journal_y_dof],
                                                v[..., sys.journal_x_dof],
                                                v[..., sys.journal_y_dof])
        d[..., sys.journal_element] += e
        d_back[..., sys.journal_element] += e
        rate[..., sys.journal_element] += e_rate
        rate_back[..., sys.journal_element] += e_rate
    return Kinematic(q, v, d, d_back, rate, rate_back, slope, ux, uy, drive_a)


def joint_accelerations(sys: System, t, k: Kinematic, f: np.ndarray) -> np.ndarray:
    """The joints' accelerations d(omega_nom r + w)/dt (..., nv) at samples (t, x) from
    f(t, x) and the kinematics k there (the drives' from their tables)."""
    nv = sys.nv
    _, _, ratio_rate = ramp_clock(sys.ramp, np.asarray(t, float)[..., None])
    a = f[..., nv:2 * nv] + sys.omega_nominal * ratio_rate
    if len(sys.drive_dof):
        a[..., sys.drive_dof] = k.drive_acceleration
    return a


def flank_accelerations(sys: System, a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """G a on the drive and back flanks (..., nmesh), m/s^2, from the joints' accelerations
    a (..., nv): every contact element's d'' but for its cam or journal terms."""
    return a @ sys.mesh_jacobian.T, a @ sys.mesh_jacobian_back.T


def contact_accelerations(sys: System, state: np.ndarray, k: Kinematic, a: np.ndarray
                          ) -> np.ndarray:
    """d'' (m/s^2) of every contact element on the flank of ``state`` at samples with the
    kinematics k and joint accelerations a: G a, plus a cam's term of d(slope * v)/dt,
    slope * a (slope' by difference; a journal's term is left out)."""
    acc = select_flank(state, *flank_accelerations(sys, a))
    for j in _layout(sys).cams:
        acc[..., j] += k.cam_slope[..., j] * a[..., sys.mesh_cam_dof[j]]
    return acc


def element_accelerations(sys: System, t: float, k: Kinematic, f: np.ndarray
                          ) -> tuple[np.ndarray, np.ndarray]:
    """d'' (m/s^2) of every contact element on its drive and back flanks at (t, x) from f(t, x)
    and the kinematics k there: G a with a the joints' accelerations (the drives' from their
    tables). NaN for elements whose deflection has a cam or journal term (not linear in q)."""
    acc, acc_back = flank_accelerations(sys, joint_accelerations(sys, t, k, f))
    nonlinear = sys.mesh_cam_dof >= 0
    if sys.has_journals:
        nonlinear = nonlinear.copy()
        nonlinear[sys.journal_element] = True
    return np.where(nonlinear, np.nan, acc), np.where(nonlinear, np.nan, acc_back)


_journal_deflection = np.vectorize(journal_deflection, otypes=[float] * 4)


def _one_film_force(x, y, vx, vy, omega, viscosity, length, diameter, clearance, limit):
    if viscosity == 0.0:
        return 0.0, 0.0
    return film_force(x, y, vx, vy, omega, viscosity=viscosity, length=length,
                      diameter=diameter, clearance=clearance, eccentricity_limit=limit)


_film_force = np.vectorize(_one_film_force, otypes=[float, float])


def journal_film_forces(sys: System, q: np.ndarray, v: np.ndarray
                        ) -> tuple[np.ndarray, np.ndarray]:
    """(F_x, F_y) of each journal's oil film (..., njournal), N (0 without a film), at joint
    positions q and velocities v (..., nv); its dissipated power is -(F_x v_x + F_y v_y)."""
    jx, jy = sys.journal_x_dof, sys.journal_y_dof
    return _film_force(q[..., jx], q[..., jy], v[..., jx], v[..., jy],
                       v[..., sys.journal_rotation_dof], sys.journal_viscosity,
                       sys.journal_length, sys.journal_diameter, sys.journal_clearance,
                       sys.journal_eccentricity_limit)


def element_forces(sys: System, state: np.ndarray, k: Kinematic):
    """Force F, spring part F_s, stiffness factor and its slope, and the selected
    deflection and rate of every contact element (batch; ``state`` broadcasts)."""
    d, rate = k.selected(state)
    f, f_slope = stiffness_factors(sys, k.q)
    stiffness = sys.mesh_stiffness * f if len(_layout(sys).kvars) else sys.mesh_stiffness
    F = contact_force(state, d, rate, stiffness, sys.mesh_damping, sys.mesh_half_backlash,
                      sys.mesh_law)
    Fs = spring_force(state, d, stiffness, sys.mesh_half_backlash)
    return F, Fs, f, f_slope, d, rate


def block_terms(sys: System, q: np.ndarray, v: np.ndarray):
    """(dofs, M_b, b, g) of each varying mass block (planar_block.py) at one configuration
    q and velocity v (nv,), or at many (..., nv): then M_b (..., n, n), b and g (..., n)."""
    blocks = sys.mass_blocks
    if q.ndim == 1:          # one state (the stepper): the twin, compiled where numba is
        return [(dof, *_one_block(flat, q[dof], v[dof])) for dof, flat in _flat_blocks(sys)]
    out = []
    for i in range(blocks.count):
        s = blocks.block(i)
        dof = blocks.dof[s]
        out.append((dof, *planar_block(blocks.parent[s], blocks.twist[s], blocks.mass[s],
                                       blocks.com[s], blocks.inertia[s], blocks.gravity[i],
                                       q[..., dof], v[..., dof])))
    return out


@lru_cache(maxsize=16)       # System is frozen and hashed by identity
def _flat_blocks(sys: System):
    """Per block: its dofs and planar_block_jit's flat arguments."""
    blocks = sys.mass_blocks
    out = []
    for i in range(blocks.count):
        s = blocks.block(i)
        flat = (np.ascontiguousarray(blocks.parent[s]),
                np.ascontiguousarray(blocks.twist[s]).ravel(),
                np.ascontiguousarray(blocks.mass[s]), np.ascontiguousarray(blocks.com[s]).ravel(),
                np.ascontiguousarray(blocks.inertia[s]), float(blocks.gravity[i, 0]),
                float(blocks.gravity[i, 1]))
        out.append((blocks.dof[s], flat))
    return out


def _one_block(flat, q, v):
    n = len(q)
    M, b, g = np.empty(n * n), np.empty(n), np.empty(n)
    planar_block_jit(n, *flat, np.ascontiguousarray(q), np.ascontiguousarray(v), M, b, g,
                     np.empty(12 * n))
    return M.reshape(n, n), b, g


def _block_accelerations(sys: System, k: Kinematic, Q: np.ndarray):
    """RightHandSide.accelerations where the varying part of M is planar blocks: the
    constant inverse elsewhere (M is block-diagonal, so the blocks' entries of the
    constant matrices meet only the blocks' rows), a solve of each block per state with
    Q_b + g_b - b (the blocks' gravity replaces the constant one at q0)."""
    terms = block_terms(sys, k.q, k.v)
    Q = np.array(Q, float)
    for dof, _, b, g in terms:
        Q[..., dof] += g - sys.gravity_force[dof] - b
    p = sys.drive_dof
    a = np.empty_like(Q)
    if len(p):
        _, a_p = drive_motion(sys, k.q)
        f = sys.free_dof
        a[..., p] = a_p
        a[..., f] = (Q[..., f] - a_p @ sys.free_drive_mass.T) @ sys.free_mass_inverse.T
        tau_drive = a @ sys.mass_matrix[:, p] - Q[..., p]
    else:
        a = Q @ sys.mass_inverse.T
        tau_drive = np.zeros(Q.shape[:-1] + (0,))
    driven = np.isin(np.arange(sys.nv), p)
    slot = np.full(sys.nv, -1)
    slot[p] = np.arange(len(p))
    for dof, M, _, _ in terms:
        free = ~driven[dof]
        for at in np.ndindex(Q.shape[:-1]):
            r = np.where(free, Q[at][dof], a[at][dof])
            a_b = block_solve(M[at], r, free)
            a[at + (dof,)] = a_b
            for j in np.flatnonzero(~free):
                tau_drive[at + (slot[dof[j]],)] = M[at][j] @ a_b - Q[at][dof[j]]
    return a, tau_drive


class NonFiniteDerivative(ArithmeticError):
    """The right-hand side produced inf or NaN (raised so that a stepper cannot loop on it)."""

    def __init__(self, t: float, index: int):
        super().__init__(t, index)
        self.t, self.index = t, index


class RightHandSide:
    """f(t, x) for the contact states in ``self.state`` (changed only between segments).

    One path for the stepper (``__call__``, one state) and the outputs (``batch``, many):
    the numpy reference forms of engine_model.physics; the compiled backend runs their
    compiled twins (compiled/dynamics.py).
    """

    def __init__(self, sys: System, state: np.ndarray):
        self.sys = sys
        self.nfev = 0
        # Pinocchio only where the varying part of M is not planar blocks (mass_blocks.py)
        self._kin = (None if sys.constant_mass or sys.mass_blocks is not None
                     else Kinematics.from_system(sys))
        self.state = state

    @property
    def state(self) -> np.ndarray:
        return self._state

    @state.setter
    def state(self, value) -> None:
        self._state = np.array(value, np.int8)
        self._G_active = np.where((self._state < 0)[:, None], self.sys.mesh_jacobian_back,
                                  self.sys.mesh_jacobian)

    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """M(q) of one configuration (the constant one when the mass does not depend on the
        configuration; with its varying blocks evaluated where they are planar)."""
        sys = self.sys
        if self._kin is not None:
            return self._kin.mass_matrix(q)
        if sys.constant_mass:
            return sys.mass_matrix
        M = np.array(sys.mass_matrix)
        for dof, Mb, _, _ in block_terms(sys, q, np.zeros_like(q)):
            M[np.ix_(dof, dof)] = Mb
        return M

    def kinetic_energy(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """v M(q) v / 2 of states (..., nv) (J)."""
        sys = self.sys
        if self._kin is not None:
            return np.array([0.5 * v_ @ self._kin.mass_matrix(q_) @ v_
                             for q_, v_ in zip(q.reshape(-1, sys.nv), v.reshape(-1, sys.nv))]
                            ).reshape(q.shape[:-1])
        kinetic = 0.5 * np.sum((v @ sys.mass_matrix) * v, axis=-1)
        if not sys.constant_mass:         # the blocks' M(q) in place of their M(q0)
            for dof, Mb, _, _ in block_terms(sys, q, v):
                vb = v[..., dof]
                Mb = Mb - sys.mass_matrix[np.ix_(dof, dof)]
                kinetic = kinetic + 0.5 * np.einsum("...i,...ij,...j->...", vb, Mb, vb)
        return kinetic

    def forces(self, t, x):
        """Generalized forces and the pieces of the power balance (batch path)."""
        sys = self.sys
        k = kinematics(sys, t, x)
        state = self.state
        F, Fs, f, f_slope, d, rate = element_forces(sys, state, k)
        lay = _layout(sys)
        acting = F + backlash_damping_force(state, rate, sys.mesh_damping_in_backlash)
        Q = sys.gravity_force - acting @ self._G_active
        for j in lay.cams:
            Q[..., sys.mesh_cam_dof[j]] -= acting[..., j] * k.cam_slope[..., j]
        p_film = 0.0
        if sys.has_journals:              # dry contact along e_r, the film on x and y
            jx, jy = sys.journal_x_dof, sys.journal_y_dof
            fx, fy = journal_film_forces(sys, k.q, k.v)
            contact = acting[..., sys.journal_element]
            for i in range(len(jx)):
                Q[..., jx[i]] += fx[..., i] - contact[..., i] * k.journal_ux[..., i]
                Q[..., jy[i]] += fy[..., i] - contact[..., i] * k.journal_uy[..., i]
            p_film = -(fx * k.v[..., jx] + fy * k.v[..., jy]).sum(axis=-1)
        for j in lay.kvars:
            Q[..., sys.mesh_kvar_dof[j]] -= stiffness_variation_force(
                state[j], d[..., j], sys.mesh_stiffness[j], f_slope[..., j],
                sys.mesh_half_backlash[j])
        b = sys.spring_dof
        vb = k.v[..., b]
        if lay.springs_distinct:
            Q[..., b] -= sys.spring_preload + sys.spring_stiffness * k.q[..., b] \
                + sys.spring_damping * vb
        else:
            for i, dof in enumerate(b):
                Q[..., dof] -= (sys.spring_preload[i] + sys.spring_stiffness[i] * k.q[..., dof]
                                + sys.spring_damping[i] * vb[..., i])
        tau = load_torques(sys, k.q, t)
        for l, dof in enumerate(sys.load_dof):
            Q[..., dof] += tau[..., l]
        p_load = (tau * k.v[..., sys.load_dof]).sum(axis=-1)
        p_diss = ((sys.spring_damping * vb * vb).sum(axis=-1)
                  + contact_dissipated_power(acting, Fs, rate).sum(axis=-1) + p_film)
        return k, F, Q, p_load, p_diss

    def accelerations(self, t, x, k, Q):
        """Joint accelerations and the drive torques (what each drive must supply)."""
        sys = self.sys
        if not sys.constant_mass and self._kin is None:
            return _block_accelerations(sys, k, Q)
        if sys.constant_mass:
            M = sys.mass_matrix
        else:
            M = self._kin.mass_matrix(k.q)
            Q = (Q - sys.gravity_force + self._kin.gravity_force(k.q)
                 - self._kin.velocity_force(k.q, k.v))
        if not len(sys.drive_dof):
            a = Q @ (sys.mass_inverse.T if sys.constant_mass else np.linalg.inv(M).T)
            return a, np.zeros(Q.shape[:-1] + (0,))
        _, a_p = drive_motion(sys, k.q, t)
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
        _, ratio, ratio_rate = ramp_clock(sys.ramp, np.asarray(t, float)[..., None])
        dx = np.empty_like(x)
        dx[..., :nv] = k.v - sys.omega_nominal * ratio
        dx[..., nv:2 * nv] = a - sys.omega_nominal * ratio_rate
        dx[..., nv + sys.drive_dof] = 0.0
        dx[..., 2 * nv] = p_load + np.sum(tau_drive * k.v[..., sys.drive_dof], axis=-1)
        dx[..., 2 * nv + 1] = p_diss
        return dx

    def __call__(self, t: float, x: np.ndarray) -> np.ndarray:
        """f(t, x) of one state for a scipy stepper (the batch path); NonFiniteDerivative
        when it is not finite."""
        self.nfev += 1
        dx = self.batch(t, x)
        if not np.isfinite(dx).all():
            with np.errstate(all="ignore"):
                Q = self.forces(t, x)[2]          # name the joint whose force went bad
            bad = np.flatnonzero(~np.isfinite(Q))
            index = int(bad[0]) if bad.size else int(np.flatnonzero(~np.isfinite(dx))[0])
            raise NonFiniteDerivative(float(t), index)
        return dx
