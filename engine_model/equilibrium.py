"""The static equilibrium a run can start from (``simulate(..., initial="static")``).

A model with a drive starts a run from its file's ``<em:initial>`` positions, by default
every deflection zero or what the file's author computed. ``static_equilibrium`` instead
solves the static force balance of the free joints at ``t_start``, as EXCITE or VALDYN
start a run:

    Q(q) = g + sum_l tau_l_mean e_l - sum_j F_j(q) g_j(q) - sum_s (p_s + k_s q_s) e_s
           + sum_i F_film,i(q) = 0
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
- each journal's static film force F_film,i on its x, y joints: the short-bearing force
  (physics/journal.py, film_force, as the right-hand side applies it) at the journal's
  position with no deviation velocity, the gear at its nominal speed, held beyond the
  eccentricity limit; its dry contact (deflection e = |(x, y)|, clearance c, along -e_r)
  an element as the others;
- no damping (a static balance); a run started there has every joint at its nominal
  speed (``System.omega_nominal``: the drives' mean speeds, kinematically compatible).

g_j = d(d_j)/dq is the element's line-of-action row on its active flank plus the cam term
slope_j e_cam. Solved by Newton's method with the analytic stiffness
K = sum_j k_j f_j g_j^T g_j + diag(k_s) (the cam curvature and a varying stiffness's slope
left out of K, not of Q), plus each journal's 2 x 2 block on its x, y joints: the film's
linearised stiffness (film_coefficients' (r, t) matrix turned to x, y; not symmetric:
cross-coupled) and, in contact, the dry contact's k u u^T + F / e (1 - u u^T); the contact
states fixed in each solve and then corrected (an element pulling on its flank changes
flank, or lets go if one-sided; an apart one-sided element that overlaps closes) until they
agree with the forces. Units: the model's (rad, m, N m, N).

Journals start where the closed form puts them (a centred journal's film has a weak
cross-coupled stiffness and no force): under the load W each carries when held centred
(held_journal_loads), at the eccentricity eps(W) and the attitude from the load line, in
the sense of rotation; where W exceeds what the film carries at the eccentricity limit,
or without a film, on its bushing (e = c, its contact closed). A Newton step that would
take a journal with its contact apart beyond the limit (where the held film has no radial
stiffness) is halved until it does not, unless the rest of the train pushes the journal
harder than the film can carry there: then it goes onto the bushing; one that Newton
takes off the bushing goes back where its film carries its push. A loaded dry journal rests on its
contact; an unloaded one stays where the file puts it.

``static_start(sys, t_start)`` returns the System whose nominal motion starts at that
equilibrium (q0 moved by it, so the deviation state still starts at 0).
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np

from .errors import EngineModelError
from .physics.contact import contact_state
from .physics.journal import film_coefficients, journal_deflection, static_eccentricity
from .physics.tables import periodic_spline_mean
from .rhs import RightHandSide, journal_film_forces, kinematics, stiffness_factors
from .system import System

MAX_STATE_ROUNDS = 50
MAX_NEWTON = 30
STEP_TOL = 1e-13          # rad or m: Newton has converged when no joint moves more
RESIDUAL_RTOL = 1e-9      # residual / force scale accepted at the end
HELD_STIFFNESS = 1e13     # N/m: the spring that holds a journal centred (held_journal_loads)
MAX_HALVINGS = 60         # of a Newton step that would take a journal off its film
CENTRE_EPS = 1e-9         # the eccentricity ratio the film's stiffness is taken at in the centre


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


def held_journal_loads(sys: System, t_start: float = 0.0) -> np.ndarray:
    """(njournal, 2): the force (N, on x and y) the rest of the train puts on each journal in
    the static equilibrium of the mean loads with every journal held centred by a stiff
    spring (HELD_STIFFNESS on x and y, in place of its film: it moves the journal by
    W / HELD_STIFFNESS, below a nanometre for kilonewtons, so the tooth forces are those of
    a centred journal): W = HELD_STIFFNESS (x, y)."""
    dofs = np.concatenate([sys.journal_x_dof, sys.journal_y_dof])
    held = dataclasses.replace(
        sys, spring_dof=np.concatenate([sys.spring_dof, dofs]),
        spring_stiffness=np.concatenate([sys.spring_stiffness,
                                         np.full(len(dofs), HELD_STIFFNESS)]),
        spring_damping=np.concatenate([sys.spring_damping, np.zeros(len(dofs))]),
        spring_preload=np.concatenate([sys.spring_preload, np.zeros(len(dofs))]),
        journal_viscosity=np.zeros(len(sys.journal_element)))
    phi, _ = _solve(held, float(t_start), place_journals=False)
    q = sys.q0 + sys.omega_nominal * t_start + phi
    return HELD_STIFFNESS * np.column_stack([q[sys.journal_x_dof], q[sys.journal_y_dof]])


def journal_film_stiffness(sys: System, q: np.ndarray, omega: np.ndarray) -> np.ndarray:
    """(njournal, 2, 2): K = -dF/d(x, y) (N/m) of each journal's static film (no deviation
    velocity, the journal turning at omega, rad/s) at the joint positions q (nv,), the force
    film_force gives there: film_coefficients' (r, t) matrix turned to (x, y),
    K_xy = R K_rt R^T with R = [e_r e_t] (its columns: a step along e_r changes eps, one
    along e_t turns the force with the line of centres). Beyond the eccentricity limit the
    film force is held along the line of centres: no radial column, and the turning column
    (F_t / e, -F_r / e) of the held force over the actual e. At the centre the limit
    eps -> 0, where K is finite and the same in every frame (the cross-coupled
    K0 omega pi / (4 c)): film_coefficients at CENTRE_EPS. 0 without a film or speed."""
    out = np.zeros((len(sys.journal_element), 2, 2))
    for i, (jx, jy) in enumerate(zip(sys.journal_x_dof, sys.journal_y_dof)):
        if sys.journal_viscosity[i] == 0.0 or omega[i] == 0.0:
            continue
        c, limit = sys.journal_clearance[i], sys.journal_eccentricity_limit[i]
        e, _, ux, uy = journal_deflection(q[jx], q[jy], 0.0, 0.0)
        eps = e / c
        K, _ = film_coefficients(min(max(eps, CENTRE_EPS), limit), omega[i],
                                 **journal_film(sys, i))
        if eps > limit:
            K[:, 0] = 0.0
            K[:, 1] *= limit / eps
        R = np.array([[ux, -uy], [uy, ux]])
        out[i] = R @ K @ R.T
    return out


def journal_film(sys: System, i: int) -> dict:
    """Journal i's film numbers as physics/journal.py's functions take them (SI)."""
    return dict(viscosity=float(sys.journal_viscosity[i]), length=float(sys.journal_length[i]),
                diameter=float(sys.journal_diameter[i]),
                clearance=float(sys.journal_clearance[i]))


def _stiffness(sys: System, state: np.ndarray, k, free: np.ndarray) -> np.ndarray:
    """K = sum_j k_j f_j g_j^T g_j + diag(k_s) + the journals' on the free joints (N m/rad,
    N/m)."""
    G = np.where((state < 0)[:, None], sys.mesh_jacobian_back, sys.mesh_jacobian).copy()
    for j in np.flatnonzero(sys.mesh_cam_dof >= 0):
        G[j, sys.mesh_cam_dof[j]] += k.cam_slope[j]
    f, _ = stiffness_factors(sys, k.q)
    kj = np.where(state != 0, sys.mesh_stiffness * f, 0.0)
    K = (G.T * kj) @ G
    np.add.at(K, (sys.spring_dof, sys.spring_dof), sys.spring_stiffness)
    if sys.has_journals:
        film = journal_film_stiffness(sys, k.q, k.v[sys.journal_rotation_dof])
        for i, j in enumerate(sys.journal_element):
            block = film[i]
            if state[j] != 0:         # the dry contact -F u: k u u^T + F / e (1 - u u^T)
                u = np.array([k.journal_ux[i], k.journal_uy[i]])
                e = k.d[j]
                spring = sys.mesh_stiffness[j] * (e - sys.mesh_half_backlash[j])
                block = (block + sys.mesh_stiffness[j] * np.outer(u, u)
                         + spring / e * (np.eye(2) - np.outer(u, u)))
            dofs = [sys.journal_x_dof[i], sys.journal_y_dof[i]]
            K[np.ix_(dofs, dofs)] += block
    return K[np.ix_(free, free)]


def _journal_start(sys: System, t: float, x: np.ndarray, state: np.ndarray) -> None:
    """Newton's start for the journals (module docstring), in place: each placed by
    _place_for under the load it carries centred (held_journal_loads)."""
    loads = held_journal_loads(sys, t)
    omega = kinematics(sys, t, x).v[sys.journal_rotation_dof]
    for i in range(len(sys.journal_element)):
        _place_for(sys, i, loads[i], omega[i], x, state, t)


def _place_for(sys: System, i: int, load: np.ndarray, omega: float, x: np.ndarray,
               state: np.ndarray, t: float) -> bool:
    """Journal i placed, in place, where the closed form puts it under the steady force
    ``load`` (N, x and y) at film speed omega, its dry contact apart; on the bushing (e = c,
    the contact closed) where the load exceeds the film's at the eccentricity limit (then
    along the held film's attitude at the limit), or without a film (e = c + W / k).
    Without a load a dry journal stays where it is, one with a film goes to the centre.
    True if it is on the bushing."""
    j = sys.journal_element[i]
    size = float(np.hypot(*load))
    film = sys.journal_viscosity[i] != 0.0 and omega != 0.0
    c, limit = sys.journal_clearance[i], sys.journal_eccentricity_limit[i]
    if size == 0.0:
        if not film:
            return False
        e = turn = 0.0
    elif film:
        eps, attitude = static_eccentricity(size, omega, **journal_film(sys, i))
        if eps > limit:
            eps, attitude = 1.0, math.atan2(math.pi * math.sqrt(1 - limit ** 2), 4 * limit)
        e, turn = eps * c, math.copysign(attitude, omega)
    else:
        e, turn = c + size / sys.mesh_stiffness[j], 0.0
    state[j] = 1 if e >= c else 0
    ux, uy = load / size if size else (1.0, 0.0)
    cos, sin = math.cos(turn), math.sin(turn)
    for dof, at in ((sys.journal_x_dof[i], cos * ux - sin * uy),
                    (sys.journal_y_dof[i], sin * ux + cos * uy)):
        x[dof] = e * at - (sys.q0[dof] + sys.omega_nominal[dof] * t)
    return bool(state[j])


def _keep_on_film(sys: System, state: np.ndarray, k, Q: np.ndarray, x: np.ndarray,
                  free: np.ndarray, step: np.ndarray, t: float):
    """Newton's step, halved until no journal with its dry contact apart leaves its film's
    range eps <= limit (beyond it the held film has no radial stiffness), except a journal
    the rest of the train pushes harder than its film can carry at the limit: that one is
    placed on the bushing instead (_place_for, under that push); and one that Newton took
    off the bushing (its contact closed, e < c: no contact force, the law never pulls) is
    placed where its film carries the push. Returns (step, the journals whose step was
    held, whether one was placed)."""
    fx, fy = journal_film_forces(sys, k.q, k.v)
    base = sys.q0 + sys.omega_nominal * t
    full = np.zeros(sys.nv)
    full[free] = step
    scale, limited, placed = 1.0, [], False
    for i, j in enumerate(sys.journal_element):
        omega = k.v[sys.journal_rotation_dof[i]]
        if sys.journal_viscosity[i] == 0.0 or omega == 0.0:
            continue
        jx, jy = sys.journal_x_dof[i], sys.journal_y_dof[i]
        push = np.array([Q[jx] - fx[i], Q[jy] - fy[i]])   # the rest of the train's, if apart
        if state[j] != 0:
            if k.d[j] < sys.journal_clearance[i]:
                _place_for(sys, i, push, omega, x, state, t)
                placed = True
            continue
        reach = sys.journal_eccentricity_limit[i] * sys.journal_clearance[i]

        def beyond(f):
            return np.hypot(base[jx] + x[jx] + f * full[jx],
                            base[jy] + x[jy] + f * full[jy]) > reach
        if not beyond(scale):
            continue
        if static_eccentricity(float(np.hypot(*push)), omega, **journal_film(sys, i))[0] \
                > sys.journal_eccentricity_limit[i]:
            placed = _place_for(sys, i, push, omega, x, state, t)
            continue
        for _ in range(MAX_HALVINGS):
            if not beyond(scale):
                break
            scale *= 0.5
        limited.append(i)
    return step * scale, limited, placed


def static_equilibrium(sys: System, t_start: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """The free joints' static equilibrium at ``t_start`` under the mean loads (module
    docstring). Returns (phi, state): the deviation from the nominal position
    q0 + omega t_start of every joint (rad or m, 0 for the drives), and each element's
    contact state there. Raises EngineModelError if there is none or it does not converge."""
    return _solve(sys, float(t_start), place_journals=True)


def _solve(sys: System, t: float, place_journals: bool) -> tuple[np.ndarray, np.ndarray]:
    """static_equilibrium, the journals started by _journal_start or where the file puts
    them (held_journal_loads, whose springs hold them)."""
    st = _static_system(sys)
    nv = sys.nv
    free = np.setdiff1d(np.arange(nv), sys.drive_dof)
    x = np.zeros(sys.nstate)          # every joint at its nominal speed
    k = kinematics(st, t, x)
    # start: position-implied states, every two-sided element with backlash on a flank
    state = np.where(st.mesh_switching,
                     contact_state(k.d, k.d_back, st.mesh_half_backlash, st.mesh_two_sided,
                                   st.mesh_drive_flank), 1)
    state = np.where((state == 0) & st.mesh_two_sided, 1, state).astype(np.int8)
    if st.has_journals and place_journals:
        _journal_start(st, t, x, state)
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
            limited, placed = (), False
            if st.has_journals:
                step, limited, placed = _keep_on_film(st, state, k, Q, x, free, step, t)
            if placed:                    # a journal onto its bushing or off it
                rhs.state = state
                continue
            x[free] += step
            small = np.max(np.abs(step)) <= STEP_TOL * (1 + np.max(np.abs(x[free])))
            if small and not limited:
                break
        else:
            if limited:
                i = limited[0]
                raise EngineModelError(
                    f"static equilibrium: journal '{st.mesh_names[st.journal_element[i]]}' "
                    f"is held at its eccentricity limit "
                    f"{st.journal_eccentricity_limit[i]:g}: Newton's method did not "
                    f"converge in {MAX_NEWTON} iterations")
            raise EngineModelError(f"static equilibrium: Newton's method did not converge in "
                                   f"{MAX_NEWTON} iterations")
        k, F, Q, *_ = rhs.forces(t, x)
        spring = np.where(state != 0, F, 0.0)
        pulls = st.mesh_switching & (state != 0) & (spring * state < 0)
        if st.has_journals:               # a dry contact's law never pulls: its spring tells
            je = st.journal_element
            pulls[je] = (state[je] != 0) & (k.d[je] < st.mesh_half_backlash[je])
        onto = np.where(st.mesh_drive_flank | st.mesh_two_sided, 1, -1)   # the flank it can touch
        closes = st.mesh_switching & (state == 0) & np.where(
            onto > 0, k.d > st.mesh_half_backlash, k.d_back < -st.mesh_half_backlash)
        if not (pulls.any() or closes.any()):
            scale = max(1.0, np.max(np.abs(F)) * np.max(np.abs(st.mesh_jacobian), initial=0.0),
                        np.max(np.abs(st.load_torque), initial=0.0),
                        np.max(np.abs(F[st.journal_element]), initial=0.0),
                        np.max(np.abs(journal_film_forces(st, k.q, k.v)), initial=0.0))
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


def journal_loads(sys: System, t_start: float = 0.0) -> np.ndarray:
    """(njournal, 2): the force (N, on x and y) the rest of the train puts on each journal
    at the static equilibrium at ``t_start``, the one its film and dry contact carry there
    (film F and contact force F_c along -e_r: W = F_c e_r - F)."""
    phi, state = static_equilibrium(sys, t_start)
    x = np.zeros(sys.nstate)
    x[:sys.nv] = phi
    k, F, *_ = RightHandSide(_static_system(sys), state).forces(float(t_start), x)
    fx, fy = journal_film_forces(sys, k.q, k.v)
    contact = F[sys.journal_element]
    return np.column_stack([contact * k.journal_ux - fx, contact * k.journal_uy - fy])


def static_start(sys: System, t_start: float = 0.0) -> System:
    """``sys`` with its nominal motion moved to the static equilibrium at ``t_start``: q0 +
    phi, so that a run's deviation state starts at 0 there, and every joint at its nominal
    speed (the kinematically compatible omega_nom, 0 for prismatic joints) instead of the
    file's initial velocities."""
    phi, _ = static_equilibrium(sys, t_start)
    q0 = np.asarray(sys.q0 + phi)
    q0.setflags(write=False)
    return dataclasses.replace(sys, q0=q0, v0=sys.omega_nominal)
