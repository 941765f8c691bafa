"""The static equilibrium a run can start from (``simulate(..., initial="static")``).

A model with a drive starts a run from its file's ``<em:initial>`` positions, by default
every deflection zero or what the file's author computed. ``static_equilibrium`` instead
solves the static force balance of the free joints at ``t_start``, as EXCITE or VALDYN
start a run:

    Q(q) = g + sum_l tau_l_mean e_l - sum_j F_j(q) g_j(q) - sum_s (p_s + k_s q_s) e_s = 0
    F_j  = k_j f_j(q) (d_j(q) - s_j b_j)   for an element in contact (s_j = +-1), 0 apart

on the free joints (every joint but the drives), with

- the drives held where the nominal motion puts them at ``t_start`` (q0 + omega t_start);
- every load at its cycle mean tau_l_mean (N m or N): a table's exact spline mean, a
  harmonic load's mean term, a constant as it is;
- tooth meshes and joint-space contacts non-linear with their backlash or clearance: each
  element on the flank its static force presses (F_j s_j >= 0), or apart (one-sided
  elements only); d_j includes the cam lift at the start position (rad -> m through the
  cam table), so the valve groups' cam forces at the start load the camshaft;
- springs and bearings with their preloads p_s and stiffness k_s; gravity g at q0;
- no damping (a static balance); a run started there has every joint at its nominal
  speed (``System.omega_nominal``: the drives' mean speeds, kinematically compatible).

g_j = d(d_j)/dq is the element's line-of-action row on its active flank plus the cam term
slope_j e_cam. Solved by Newton's method with the analytic stiffness
K = sum_j k_j f_j g_j^T g_j + diag(k_s) (the cam curvature and a varying stiffness's slope
left out of K, not of Q), the contact states fixed in each solve and then corrected
(an element pulling on its flank changes flank, or lets go if one-sided; an apart one-sided
element that overlaps closes) until they agree with the forces. Units: the model's
(rad, m, N m, N).

``static_start(sys, t_start)`` returns the System whose nominal motion starts at that
equilibrium (q0 moved by it, so the deviation state still starts at 0).
"""
from __future__ import annotations

import dataclasses

import numpy as np

from .errors import EngineModelError
from .physics.contact import contact_state
from .physics.tables import periodic_spline_mean
from .rhs import RightHandSide, kinematics, stiffness_factors
from .system import System

MAX_STATE_ROUNDS = 50
MAX_NEWTON = 30
STEP_TOL = 1e-13          # rad or m: Newton has converged when no joint moves more
RESIDUAL_RTOL = 1e-9      # residual / force scale accepted at the end


def load_means(sys: System) -> np.ndarray:
    """Each load's mean over its period, before its scale (N m or N)."""
    out = np.array(sys.load_torque, float)
    for l, kind in enumerate(sys.load_kind):
        if kind == 1:
            out[l] = periodic_spline_mean(sys.load_knots[l], sys.load_coefficients[l])
        elif kind == 2:       # an order-0 harmonic is a constant too
            for order, amplitude, phase, in_time in sys.load_harmonics[l]:
                if order == 0:
                    out[l] += amplitude * np.cos(phase)
    return out


def _static_system(sys: System) -> System:
    """The same system without dampers and with every load at its mean."""
    zeros = np.zeros(len(sys.load_names), int)
    return dataclasses.replace(
        sys, mesh_damping=np.zeros(sys.nmesh), spring_damping=np.zeros(len(sys.spring_dof)),
        load_kind=zeros, load_torque=load_means(sys),
        load_harmonics=tuple(np.zeros((0, 4)) for _ in sys.load_names))


def _stiffness(sys: System, state: np.ndarray, k, free: np.ndarray) -> np.ndarray:
    """K = sum_j k_j f_j g_j^T g_j + diag(k_s) on the free joints (N m/rad, N/m)."""
    G = np.where((state < 0)[:, None], sys.mesh_jacobian_back, sys.mesh_jacobian).copy()
    for j in np.flatnonzero(sys.mesh_cam_dof >= 0):
        G[j, sys.mesh_cam_dof[j]] += k.cam_slope[j]
    f, _ = stiffness_factors(sys, k.q)
    kj = np.where(state != 0, sys.mesh_stiffness * f, 0.0)
    K = (G.T * kj) @ G
    np.add.at(K, (sys.spring_dof, sys.spring_dof), sys.spring_stiffness)
    return K[np.ix_(free, free)]


def static_equilibrium(sys: System, t_start: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """The free joints' static equilibrium at ``t_start`` under the mean loads (module
    docstring). Returns (phi, state): the deviation from the nominal position
    q0 + omega t_start of every joint (rad or m, 0 for the drives), and each element's
    contact state there. Raises EngineModelError if there is none or it does not converge."""
    st = _static_system(sys)
    nv = sys.nv
    free = np.setdiff1d(np.arange(nv), sys.drive_dof)
    x = sys.initial_state()
    t = float(t_start)
    k = kinematics(st, t, x)
    # start: position-implied states, every two-sided element with backlash on a flank
    state = np.where(st.mesh_switching,
                     contact_state(k.d, k.d_back, st.mesh_half_backlash, st.mesh_two_sided,
                                   st.mesh_drive_flank), 1)
    state = np.where((state == 0) & st.mesh_two_sided, 1, state).astype(np.int8)
    rhs = RightHandSide(st, state)
    seen = set()
    for _ in range(MAX_STATE_ROUNDS):
        rhs.state = state
        for _ in range(MAX_NEWTON):
            k, F, Q, *_ = rhs.forces(t, x)
            K = _stiffness(st, state, k, free)
            r = Q[free]
            # a joint nothing holds stays where it is if nothing loads it either
            loose = ~np.any(K != 0, axis=1)
            if np.any(loose & (r != 0)):
                names = [st.joint_names[i] for i in free[loose & (r != 0)]]
                raise EngineModelError(f"no static equilibrium: nothing holds joint(s) "
                                       f"{', '.join(names)} against the mean loads")
            step = np.zeros(len(free))
            held = ~loose
            try:
                step[held] = np.linalg.solve(K[np.ix_(held, held)], r[held])
            except np.linalg.LinAlgError:
                raise EngineModelError("no static equilibrium: the stiffness matrix of the "
                                       "free joints is singular") from None
            x[free] += step
            if np.max(np.abs(step)) <= STEP_TOL * (1 + np.max(np.abs(x[free]))):
                break
        else:
            raise EngineModelError(f"static equilibrium: Newton's method did not converge in "
                                   f"{MAX_NEWTON} iterations")
        k, F, Q, *_ = rhs.forces(t, x)
        spring = np.where(state != 0, F, 0.0)
        pulls = st.mesh_switching & (state != 0) & (spring * state < 0)
        onto = np.where(st.mesh_drive_flank | st.mesh_two_sided, 1, -1)   # the flank it can touch
        closes = st.mesh_switching & (state == 0) & np.where(
            onto > 0, k.d > st.mesh_half_backlash, k.d_back < -st.mesh_half_backlash)
        if not (pulls.any() or closes.any()):
            scale = max(1.0, np.max(np.abs(F)) * np.max(np.abs(st.mesh_jacobian), initial=0.0),
                        np.max(np.abs(st.load_torque), initial=0.0))
            if np.max(np.abs(Q[free]), initial=0.0) > RESIDUAL_RTOL * scale:
                raise EngineModelError("static equilibrium: the force balance did not converge")
            phi = x[:nv].copy()
            return phi, state
        key = state.tobytes()
        if key in seen:
            break
        seen.add(key)
        new = state.copy()
        new[pulls & st.mesh_two_sided] *= -1
        new[pulls & ~st.mesh_two_sided] = 0
        new[closes] = onto[closes]
        state = new
    raise EngineModelError("static equilibrium: the contact states do not settle (no element "
                           "assignment balances the mean loads)")


def static_start(sys: System, t_start: float = 0.0) -> System:
    """``sys`` with its nominal motion moved to the static equilibrium at ``t_start``: q0 +
    phi, so that a run's deviation state starts at 0 there, and every joint at its nominal
    speed (the kinematically compatible omega_nom, 0 for prismatic joints) instead of the
    file's initial velocities."""
    phi, _ = static_equilibrium(sys, t_start)
    q0 = np.asarray(sys.q0 + phi)
    q0.setflags(write=False)
    return dataclasses.replace(sys, q0=q0, v0=sys.omega_nominal)
