"""The compiled hybrid integrator (numba): right-hand side, DOP853, events, recording.

The force laws, table evaluations and guards are not written here: they are the compiled
twins (``*_jit``) of engine_model/physics, imported and inlined; this file holds what reads
the packed model (pack.py) and the loop. numba's on-disk cache (``cache=True``) keys each
function's entry on its own file's time stamp and bytecode only, so an edit of a physics
twin would leave these functions' entries stale: `refresh_cache` (run on import) keeps a
digest of engine_model/physics/*.py beside this file's cache entries and removes them when
it differs (tests/test_physics_parity.py checks it).

The arithmetic follows the Python reference line by line, so that the two paths agree to
round-off (not to the bit: numpy's BLAS may sum in another order):
- the right-hand side is rhs.py's batch path (``RightHandSide.batch``) for constant mass;
- the stepper is scipy's DOP853 (scipy/integrate/_ivp/rk.py, common.py): the same
  coefficients (read from scipy), the error norm from the 5th and 3rd order estimates,
  SAFETY / MIN_FACTOR / MAX_FACTOR, rejections, ``select_initial_step`` and the 7th order
  dense output with its 3 extra stages;
- the event handling is integrate.py's: guards, the cubic Hermite graze check with its
  margin, the dense output sampled at 8 fixed fractions and at the Hermite extrema, Brent's
  method as scipy's brentq.c, the nudge past the root, classification from the position,
  chatter, the free-flight step cap, non-finite states and the ``_Recorder`` decimation.

Speed: the model is two flat buffers (pack.py), every array the loop hands down is a
`borrowed` view (a call then costs no atomic reference counting), the small helpers are
inlined, and the right-hand side and the stepper allocate nothing. Failures are returned
as status codes (numba cannot raise with data), and integrator.py writes integrate.py's
messages from them.
"""
from __future__ import annotations

import hashlib
from pathlib import Path

import numpy as np
from llvmlite import ir
from numba import njit, types
from numba.core import cgutils
from numba.extending import intrinsic
from scipy.integrate._ivp import dop853_coefficients as _dop

from ..physics.contact import (backlash_damping_force_jit, cam_lift_jit,
                               contact_dissipated_power_jit,
                               contact_force_jit, guards_jit, stiffness_variation_force_jit)
from ..physics.contact import contact_state_jit as contact_state
from ..physics.journal import film_force_jit, journal_deflection_jit
from ..physics.loads import (drive_motion_jit, harmonic_value_jit, ramp_clock_jit,
                             speed_blend_jit, speed_weight_jit)
from ..physics.planar_block import block_solve_jit, planar_block_jit
from ..physics.tables import graze_margin_jit as graze_margin
from ..physics.tables import hermite_extremes_jit as hermite_extremes
from ..physics.tables import hermite_gap_jit as hermite_gap
from ..physics.tables import periodic_spline_jit

PHYSICS_SOURCES = Path(__file__).resolve().parents[1] / "physics"

# --- DOP853 coefficients, as scipy has them ------------------------------------------
N_STAGES = _dop.N_STAGES                      # 12
N_EXT = _dop.N_STAGES_EXTENDED                # 16
N_POW = _dop.INTERPOLATOR_POWER               # 7
RK_A = np.ascontiguousarray(_dop.A, dtype=np.float64)
RK_B = np.ascontiguousarray(_dop.B, dtype=np.float64)
RK_C = np.ascontiguousarray(_dop.C, dtype=np.float64)
RK_E3 = np.ascontiguousarray(_dop.E3, dtype=np.float64)
RK_E5 = np.ascontiguousarray(_dop.E5, dtype=np.float64)
RK_D = np.ascontiguousarray(_dop.D, dtype=np.float64)
SAFETY = 0.9
MIN_FACTOR = 0.2
MAX_FACTOR = 10.0
ERROR_EXPONENT = -1.0 / (7 + 1)               # -1 / (error_estimator_order + 1)
INITIAL_EXPONENT = 1.0 / (7 + 1)
EPS = np.finfo(float).eps
BRENT_XTOL = 1e-15
BRENT_RTOL = 4 * EPS
BRENT_MAXITER = 100
SAMPLES = np.linspace(0.0, 1.0, 9)[1:]        # integrate._SAMPLES

# status codes of `integrate` (messages are written by the Python wrapper)
OK, MAX_STEPS, STEP_FAILED, NON_FINITE, CHATTER, NON_FINITE_RHS, INITIAL_NON_FINITE = range(7)
ABORTED = 7
# the loop's work, by kind (the ``tally`` it returns): rejected step attempts, steps held
# to the free-flight step cap (below max_step), steps whose dense output was built, suspect elements sampled, guard evaluations in the event search
# (samples and Brent), and the right-hand-side evaluations of the steps, of the dense
# outputs, at the contact changes (two each: before and after) and at the start; and the
# contact changes by what made their step suspect: a guard crossed at the step's end, the
# cubic's extreme across a guard, or only the margin (a graze)
(T_REJECTED, T_CAPPED, T_DENSE, T_SUSPECT, T_GUARD, T_FEV_STEP, T_FEV_DENSE, T_FEV_EVENT,
 T_FEV_START, T_EVENTS_END, T_EVENTS_CUBIC, T_EVENTS_MARGIN) = range(12)
TALLY_NAMES = ("rejected_steps", "capped_steps", "dense_outputs", "suspect_elements",
               "guard_evaluations", "fev_steps", "fev_dense", "fev_events", "fev_start",
               "events_end", "events_cubic", "events_margin")

# --- the packed model: two flat buffers (see pack.py) ----------------------------------
# I[0:9]: counts; I[9 + k]: where field k starts (in F for the float fields, in I for the
# int fields). Two plain arrays, not a tuple of fifty: every call passes two references,
# and one compiled specialisation serves every model.
NV, NMESH, NFREE, NDRIVE, NSPRING, NLOAD, NTABCOL, NGRID, NJOURNAL = range(9)
HEADER = 9
FLOAT_FIELDS = ("q0", "omega", "gravity", "minv_val", "mfp_val", "mp_val", "g_val", "gb_val",
                "offset", "offset_back", "drift", "drift_back", "stiffness", "damping", "half",
                "margin", "cam_scale", "cam_phase", "spring_k", "spring_c", "spring_p",
                "load_torque", "load_scale", "load_phase", "harm", "drive_speed",
                "drive_scale", "tab_knots", "tab_coef", "damping_apart", "journal", "ramp",
                "speed_grid", "block_f", "tab_rate")
INT_FIELDS = ("free_dof", "minv_ptr", "minv_idx", "mfp_ptr", "mfp_idx", "mp_ptr", "mp_idx",
              "g_ptr", "g_idx", "gb_ptr", "gb_idx", "law", "switching", "two_sided", "cam_dof",
              "cam_tab", "kvar_dof", "kvar_tab", "spring_dof", "load_dof", "load_angle_dof",
              "load_kind", "load_tab", "harm_ptr", "drive_dof", "drive_tab", "tab_nint",
              "tab_kstart", "tab_cstart", "drive_flank", "journal_of", "journal_dof",
              "drive_ntab", "load_ntab", "block_i")
(Q0, OMEGA, GRAVITY, MINV_VAL, MFP_VAL, MP_VAL, G_VAL, GB_VAL, OFFSET, OFFSET_BACK, DRIFT,
 DRIFT_BACK, STIFFNESS, DAMPING, HALF) = range(HEADER, HEADER + 15)
(MARGIN, CAM_SCALE, CAM_PHASE, SPRING_K, SPRING_C, SPRING_P, LOAD_TORQUE, LOAD_SCALE,
 LOAD_PHASE, HARM, DRIVE_SPEED, DRIVE_SCALE, TAB_KNOTS, TAB_COEF, DAMPING_APART,
 JOURNAL, RAMP, SPEED_GRID, BLOCK_F, TAB_RATE) = range(HEADER + 15, HEADER + 35)
(FREE_DOF, MINV_PTR, MINV_IDX, MFP_PTR, MFP_IDX, MP_PTR, MP_IDX, G_PTR, G_IDX, GB_PTR, GB_IDX,
 LAW, SWITCHING, TWO_SIDED, CAM_DOF) = range(HEADER + 35, HEADER + 50)
(CAM_TAB, KVAR_DOF, KVAR_TAB, SPRING_DOF, LOAD_DOF, LOAD_ANGLE_DOF, LOAD_KIND, LOAD_TAB,
 HARM_PTR, DRIVE_DOF, DRIVE_TAB, TAB_NINT, TAB_KSTART, TAB_CSTART, DRIVE_FLANK,
 JOURNAL_OF, JOURNAL_DOF, DRIVE_NTAB, LOAD_NTAB, BLOCK_I) = range(HEADER + 50, HEADER + 70)
N_HEADER = HEADER + 70
JOURNAL_FLOATS = 5           # at F[journal + 5 i]: clearance, viscosity (0: no film), length,
                             # diameter, eccentricity limit; I[journal_dof + 3 i]: x, y,
                             # rotation; I[journal_of + j]: element j's journal, or -1
# DRIVE_NTAB, LOAD_NTAB: tables per drive / load: the speed grid's, or 1
# TAB_RATE: per table its intervals per radian, n / period (the interval search's guess)

# the varying mass blocks (pack.py, physics/planar_block.py): I[block_i:] = nblock, the
# block pointers (nblock + 1), then per block joint its dof, parent in the block (-1: the
# base) and drive (-1: free); F[block_f:] = twists (3 per joint), centres of mass (2),
# masses, polar inertias, then the gravity in each block's plane (2 per block)

assert (TAB_RATE == HEADER + len(FLOAT_FIELDS) - 1
        and BLOCK_I == HEADER + len(FLOAT_FIELDS) + len(INT_FIELDS) - 1 == N_HEADER - 1)

# rows of the work array: q, v, generalized force Q, F G, accelerations, then per element
# force, spring force, deflection, rate, cam slope, stiffness-factor slope; drive
# accelerations; Q_f - M_fp a_p; per drive its table's value, slope and dvalue/dalpha
(W_Q, W_V, W_GQ, W_FG, W_A, W_F, W_FS, W_D, W_R, W_CS, W_KFS, W_AP, W_RF, W_DT, W_DS,
 W_DN) = range(16)
N_WORK = 16


@njit(cache=True, error_model="numpy")
def work_array(I):
    m = max(I[NV], I[NMESH], I[NDRIVE], 1)
    return np.zeros((N_WORK, m))


# --- borrowed arrays --------------------------------------------------------------------
@intrinsic
def borrowed(typingctx, array):
    """A view of ``array`` without its reference-counted owner (meminfo NULL).

    numba increments and decrements the (atomic) reference count of every array a
    function hands to another, in each call: for a right-hand side of small loops that
    costs more than the arithmetic. A borrowed view makes those operations no-ops; whoever
    borrows must keep the owner alive for as long as the view is used (`integrate` holds
    its owners in a tuple it touches at the end).
    """
    if not isinstance(array, types.Array):
        return None

    def codegen(context, builder, signature, args):
        src = context.make_array(signature.args[0])(context, builder, value=args[0])
        out = context.make_array(signature.return_type)(context, builder)
        out.meminfo = cgutils.get_null_value(src.meminfo.type)
        out.parent = cgutils.get_null_value(src.parent.type)
        out.nitems = src.nitems
        out.itemsize = src.itemsize
        out.data = src.data
        out.shape = src.shape
        out.strides = src.strides
        return out._getvalue()
    return array(array), codegen


@njit(cache=True, error_model="numpy")
def touch(owners):
    """Keeps ``owners`` alive up to this call."""
    return len(owners)


@njit(cache=True, error_model="numpy", inline="always")
def nn(i):
    """Index i (>= 0) as unsigned: numba then leaves out the wraparound of negative indices
    (three instructions per access) in the right-hand side's loops."""
    return np.uint64(i)


# --- tables ----------------------------------------------------------------------------
@njit(cache=True, error_model="numpy", inline="always")
def spline(F, I, tab, theta):
    """Value and slope of periodic table ``tab`` at ``theta`` (physics.tables)."""
    n = I[nn(I[TAB_NINT] + tab)]
    ks = I[TAB_KNOTS] + I[nn(I[TAB_KSTART] + tab)]
    cs = I[TAB_COEF] + 4 * I[nn(I[TAB_CSTART] + tab)]
    return periodic_spline_jit(F, ks, n, F, cs, F[nn(I[TAB_RATE] + tab)], theta)


@njit(cache=True, error_model="numpy", inline="always")
def speed_spline(F, I, tab, ntab, g, alpha, theta):
    """Value, slope and dvalue/dalpha of a table given per speed of the run-up's grid
    (``ntab`` tables from ``tab``; g, alpha from speed_weight_jit), or of one table."""
    value, slope = spline(F, I, tab + (g if ntab > 1 else 0), theta)
    if ntab < 2:
        return value, slope, 0.0
    value_next, slope_next = spline(F, I, tab + g + 1, theta)
    blended, blended_slope = speed_blend_jit(value, slope, value_next, slope_next, alpha)
    return blended, blended_slope, value_next - value


@njit(cache=True, error_model="numpy", inline="always")
def clock(F, I, t):
    """The ramp at t (physics.loads): nominal time, speed ratio, its rate, grid interval,
    weight and dweight/dt."""
    o = I[RAMP]
    tau, r, rate = ramp_clock_jit(F[o], F[o + 1], F[o + 2], t)
    g, alpha, per_rpm = speed_weight_jit(F, I[SPEED_GRID], I[NGRID], F[o + 3] * r)
    return tau, r, rate, g, alpha, per_rpm * F[o + 3] * rate


# --- kinematics and the right-hand side -------------------------------------------------
@njit(cache=True, error_model="numpy", inline="always")
def joint_motion(F, I, t, x, w):
    """q and v of every joint into the work rows W_Q, W_V (drives follow their tables), and
    each drive's table value, slope in angle and dvalue/dalpha at its angle into W_DT,
    W_DS, W_DN (for its acceleration in rhs); returns the clock at t (`clock`)."""
    nv = I[NV]
    oq0 = I[Q0]
    om = I[OMEGA]
    tau, r, rate, g, alpha, alpha_rate = clock(F, I, t)
    for i in range(nv):
        w[W_Q, nn(i)] = F[nn(oq0 + i)] + F[nn(om + i)] * tau + x[nn(i)]
        w[W_V, nn(i)] = F[nn(om + i)] * r + x[nn(nv + i)]
    odof, otab, ontab = I[DRIVE_DOF], I[DRIVE_TAB], I[DRIVE_NTAB]
    ospeed, oscale = I[DRIVE_SPEED], I[DRIVE_SCALE]
    for p in range(I[NDRIVE]):
        dof = I[odof + p]
        value, slope, step = 0.0, 0.0, 0.0
        tab = I[otab + p]
        if tab >= 0:
            value, slope, step = speed_spline(F, I, tab, I[ontab + p], g, alpha, w[W_Q, dof])
        speed, _ = drive_motion_jit(F[ospeed + p], F[oscale + p], value, 0.0, r, 0.0, 0.0)
        w[W_V, dof] = speed
        w[W_DT, p] = value
        w[W_DS, p] = slope
        w[W_DN, p] = step
    return tau, r, rate, g, alpha, alpha_rate


@njit(cache=True, error_model="numpy", inline="always")
def flank_row(F, I, j, back):
    """Where element j's Jacobian row on one flank lives (the CSR pointer, index and value
    offsets) and its deflection's offset (m) and drift (m/s): d = G_j x + offset + drift t."""
    if back:
        return (I[GB_PTR], I[GB_IDX], I[GB_VAL], F[I[OFFSET_BACK] + j],
                F[I[DRIFT_BACK] + j])
    return I[G_PTR], I[G_IDX], I[G_VAL], F[I[OFFSET] + j], F[I[DRIFT] + j]


@njit(cache=True, error_model="numpy", inline="always")
def mesh_fields(I):
    """The field offsets element_motion reads, read once per pass over the elements (a
    store into w may alias I for the compiler, which then reloads them per element)."""
    return (I[G_PTR], I[G_IDX], I[G_VAL], I[GB_PTR], I[GB_IDX], I[GB_VAL], I[OFFSET],
            I[OFFSET_BACK], I[DRIFT], I[DRIFT_BACK], I[CAM_DOF], I[CAM_TAB], I[CAM_PHASE],
            I[CAM_SCALE], I[JOURNAL_OF], I[JOURNAL_DOF])


@njit(cache=True, error_model="numpy", inline="always")
def element_motion(F, I, o, j, back, t, x, w):
    """Deflection, rate and cam slope of contact element j on one flank at nominal time t
    (joint_motion must have filled W_Q, W_V for the same time and x; o: mesh_fields), and
    the flank's Jacobian row: its CSR index and value offsets and entries start .. stop."""
    if back:
        ptr, idx, val, offset, drift = o[3], o[4], o[5], F[nn(o[7] + j)], F[nn(o[9] + j)]
    else:
        ptr, idx, val, offset, drift = o[0], o[1], o[2], F[nn(o[6] + j)], F[nn(o[8] + j)]
    start = I[nn(ptr + j)]
    stop = I[nn(ptr + j + 1)]
    d = 0.0
    rate = 0.0
    for k in range(start, stop):
        i = nn(I[nn(idx + k)])
        g = F[nn(val + k)]
        d += x[i] * g
        rate += w[W_V, i] * g
    d = d + offset + drift * t
    slope = 0.0
    cam = I[nn(o[10] + j)]
    if cam >= 0:
        value, s = spline(F, I, I[nn(o[11] + j)], w[W_Q, nn(cam)] - F[nn(o[12] + j)])
        lift, slope, extra = cam_lift_jit(F[nn(o[13] + j)], value, s, w[W_V, nn(cam)])
        d += lift
        rate += extra
    journal = I[nn(o[14] + j)]
    if journal >= 0:                           # a journal's dry contact: d = e
        jx = I[o[15] + 3 * journal]
        jy = I[o[15] + 3 * journal + 1]
        e, e_rate, _, _ = journal_deflection_jit(w[W_Q, jx], w[W_Q, jy], w[W_V, jx],
                                                 w[W_V, jy])
        d += e
        rate += e_rate
    return d, rate, slope, idx, val, start, stop


@njit(cache=True, error_model="numpy")
def kinematics(F, I, t, x, w, out):
    """out[0] d, out[1] d_back, out[2] rate, out[3] rate_back of every element (rhs.py
    `kinematics`)."""
    tau = joint_motion(F, I, t, x, w)[0]
    o = mesh_fields(I)
    for j in range(I[NMESH]):
        for flank in range(2):                 # 0 drive, 1 back
            d, r, _, _, _, _, _ = element_motion(F, I, o, j, flank == 1, tau, x, w)
            out[flank, j] = d
            out[2 + flank, j] = r


@njit(cache=True, error_model="numpy")
def kinematics_after_rhs(F, I, state, t, x, w, out):
    """`kinematics` at (t, x) right after ``rhs(F, I, state, t, x, ., w)``, bit for bit:
    that evaluation left W_Q, W_V (joint_motion at t, x) and each element's acting flank's
    deflection and rate (W_D, W_R, element_motion) in w, from the same arithmetic on the
    same arguments, so only the other flank is computed."""
    tau = clock(F, I, t)[0]
    o = mesh_fields(I)
    for j in range(I[NMESH]):
        back = state[j] < 0                    # the flank rhs evaluated (element_motion)
        acting = 1 if back else 0
        out[acting, j] = w[W_D, j]
        out[2 + acting, j] = w[W_R, j]
        d, r, _, _, _, _, _ = element_motion(F, I, o, j, not back, tau, x, w)
        out[1 - acting, j] = d
        out[3 - acting, j] = r


@njit(cache=True, error_model="numpy")
def element_accelerations(F, I, w, out):
    """out[0] d'', out[1] d''_back of every element from the joint accelerations W_A of the
    last rhs (rhs.py `element_accelerations`); NaN where a cam or journal term makes d
    nonlinear in q."""
    for j in range(I[NMESH]):
        if I[I[CAM_DOF] + j] >= 0 or I[I[JOURNAL_OF] + j] >= 0:
            out[0, j] = np.nan
            out[1, j] = np.nan
            continue
        for flank in range(2):
            ptr, idx, val, _, _ = flank_row(F, I, j, flank == 1)
            acc = 0.0
            for k in range(I[ptr + j], I[ptr + j + 1]):
                acc += w[W_A, I[idx + k]] * F[val + k]
            out[flank, j] = acc


@njit(cache=True, error_model="numpy", inline="always")
def journal_forces(F, I, w):
    """The journals' dry contact (element force W_F along -e_r) and oil film on their x, y
    joints into W_GQ (rhs.py `RightHandSide.forces`); returns the film's power -F . v."""
    p_film = 0.0
    oj, odof = I[JOURNAL], I[JOURNAL_DOF]
    for j in range(I[NMESH]):
        journal = I[I[JOURNAL_OF] + j]
        if journal < 0:
            continue
        jx = I[odof + 3 * journal]
        jy = I[odof + 3 * journal + 1]
        x, y, vx, vy = w[W_Q, jx], w[W_Q, jy], w[W_V, jx], w[W_V, jy]
        _, _, ux, uy = journal_deflection_jit(x, y, vx, vy)
        fx = 0.0
        fy = 0.0
        f = oj + JOURNAL_FLOATS * journal
        if F[f + 1] != 0.0:
            fx, fy = film_force_jit(x, y, vx, vy, w[W_V, I[odof + 3 * journal + 2]], F[f + 1],
                                    F[f + 2], F[f + 3], F[f], F[f + 4])
        w[W_GQ, jx] += fx - w[W_F, j] * ux
        w[W_GQ, jy] += fy - w[W_F, j] * uy
        p_film -= fx * vx + fy * vy
    return p_film


@njit(cache=True, error_model="numpy")
def mass_blocks(F, I, w):
    """The varying mass blocks (rhs.py `RightHandSide.accelerations`): Q_b += g_b - b
    (their constant gravity is packed as 0), a_f from M_b a = Q_b with the drives' a_p,
    into w; returns sum M_b[p, :] a_b v_p over the blocks' drives (pack.py zeroes their
    constant rows)."""
    ob = I[BLOCK_I]
    nblock = I[ob]
    if nblock == 0:
        return 0.0
    total = I[ob + 1 + nblock]
    odof = ob + 2 + nblock
    opar = odof + total
    odrv = opar + total
    of = I[BLOCK_F]
    power = 0.0
    for blk in range(nblock):
        start = I[ob + 1 + blk]
        n = I[ob + 2 + blk] - start
        q = np.empty(n)
        v = np.empty(n)
        free = np.empty(n, np.bool_)
        for k in range(n):
            dof = I[odof + start + k]
            q[k] = w[W_Q, dof]
            v[k] = w[W_V, dof]
            free[k] = I[odrv + start + k] < 0
        M = np.empty(n * n)
        b = np.empty(n)
        g = np.empty(n)
        planar_block_jit(n, I[opar + start: opar + start + n],
                         F[of + 3 * start: of + 3 * (start + n)],
                         F[of + 5 * total + start: of + 5 * total + start + n],
                         F[of + 3 * total + 2 * start: of + 3 * total + 2 * (start + n)],
                         F[of + 6 * total + start: of + 6 * total + start + n],
                         F[of + 7 * total + 2 * blk], F[of + 7 * total + 2 * blk + 1],
                         q, v, M, b, g, np.empty(12 * n))
        r = np.empty(n)
        for k in range(n):
            dof = I[odof + start + k]
            w[W_GQ, dof] += g[k] - b[k]
            r[k] = w[W_GQ, dof] if free[k] else w[W_A, dof]
        block_solve_jit(n, M, r, free, np.empty(n * n))
        for k in range(n):
            if free[k]:
                w[W_A, I[odof + start + k]] = r[k]
            else:
                acc = 0.0
                for l in range(n):
                    acc += M[k * n + l] * r[l]
                power += acc * v[k]
    return power


@njit(cache=True, error_model="numpy")
def rhs(F, I, state, t, x, out, w):
    """f(t, x) for the contact states ``state`` (rhs.py `RightHandSide.batch`) into out.
    Returns -1, or where f is not finite as RightHandSide.__call__ names it: the first
    non-finite generalized force, else the first non-finite entry of f."""
    nv = I[NV]
    nm = I[NMESH]
    t_nom, ratio, ratio_rate, g, alpha, alpha_rate = joint_motion(F, I, t, x, w)
    # element forces, and Q's share F G_active scattered in the same pass (field offsets
    # read once: stores into w may alias I for the compiler)
    for i in range(nv):
        w[W_FG, nn(i)] = 0.0
    o = mesh_fields(I)
    ohalf = I[HALF]
    ostiff = I[STIFFNESS]
    odamp = I[DAMPING]
    olaw = I[LAW]
    okvar = I[KVAR_DOF]
    okvar_tab = I[KVAR_TAB]
    oapart = I[DAMPING_APART]
    for j in range(nm):
        s = state[j]
        d, rate, slope, idx, val, start, stop = element_motion(F, I, o, j, s < 0, t_nom, x, w)
        f = 1.0
        f_slope = 0.0
        kvar = I[nn(okvar + j)]
        if kvar >= 0:
            f, f_slope = spline(F, I, I[nn(okvar_tab + j)], w[W_Q, nn(kvar)])
        k = F[nn(ostiff + j)] * f
        force, spring = contact_force_jit(s, d, rate, k, F[nn(odamp + j)], F[nn(ohalf + j)],
                                          I[nn(olaw + j)])
        force = force + backlash_damping_force_jit(s, rate, F[nn(oapart + j)])
        w[W_F, j] = force
        w[W_FS, j] = spring
        w[W_D, j] = d
        w[W_R, j] = rate
        w[W_CS, j] = slope
        w[W_KFS, j] = f_slope
        for e in range(start, stop):
            w[W_FG, nn(I[nn(idx + e)])] += force * F[nn(val + e)]
    og = I[GRAVITY]
    for i in range(nv):
        w[W_GQ, nn(i)] = F[nn(og + i)] - w[W_FG, nn(i)]
    ocam = I[CAM_DOF]
    for j in range(nm):
        cam = I[nn(ocam + j)]
        if cam >= 0:
            w[W_GQ, nn(cam)] -= w[W_F, j] * w[W_CS, j]
    p_film = journal_forces(F, I, w) if I[NJOURNAL] else 0.0
    for j in range(nm):
        kvar = I[nn(okvar + j)]
        if kvar >= 0:
            w[W_GQ, nn(kvar)] -= stiffness_variation_force_jit(state[j], w[W_D, j], F[ostiff + j],
                                                           w[W_KFS, j], F[ohalf + j])
    p_diss = 0.0
    osdof, osk, osc, osp = I[SPRING_DOF], I[SPRING_K], I[SPRING_C], I[SPRING_P]
    for i in range(I[NSPRING]):
        dof = nn(I[nn(osdof + i)])
        vb = w[W_V, dof]
        c = F[nn(osc + i)]
        w[W_GQ, dof] -= (F[nn(osp + i)] + F[nn(osk + i)] * w[W_Q, dof] + c * vb)
        p_diss += c * vb * vb
    for j in range(nm):
        p_diss += contact_dissipated_power_jit(w[W_F, nn(j)], w[W_FS, nn(j)], w[W_R, nn(j)])
    p_diss += p_film
    p_load = 0.0
    oangle, ophase, okind, otab = I[LOAD_ANGLE_DOF], I[LOAD_PHASE], I[LOAD_KIND], I[LOAD_TAB]
    otorque, oscale, odof = I[LOAD_TORQUE], I[LOAD_SCALE], I[LOAD_DOF]
    ontab, oharm = I[LOAD_NTAB], I[HARM_PTR]
    for l in range(I[NLOAD]):
        theta = w[W_Q, nn(I[nn(oangle + l)])] - F[nn(ophase + l)]
        kind = I[nn(okind + l)]
        if kind == 1:
            value, _, _ = speed_spline(F, I, I[nn(otab + l)], I[nn(ontab + l)], g, alpha,
                                       theta)
        elif kind == 2:
            value = harmonic_value_jit(F[nn(otorque + l)], F, I[HARM], I[nn(oharm + l)],
                                       I[nn(oharm + l + 1)], theta, t)
        else:
            value = F[nn(otorque + l)]
        tau = F[nn(oscale + l)] * value
        dof = nn(I[nn(odof + l)])
        w[W_GQ, dof] += tau
        p_load += tau * w[W_V, dof]
    # accelerations: a_p from the drive tables, a_f = M_ff^-1 (Q_f - M_fp a_p)
    nd = I[NDRIVE]
    for p in range(nd):
        dof = I[I[DRIVE_DOF] + p]
        _, a_p = drive_motion_jit(F[I[DRIVE_SPEED] + p], F[I[DRIVE_SCALE] + p], w[W_DT, p],
                                  w[W_DS, p], ratio, ratio_rate, w[W_DN, p] * alpha_rate)
        w[W_AP, p] = a_p
        w[W_A, dof] = a_p
    nf = I[NFREE]
    ofree = I[FREE_DOF]
    if nd:
        optr, oidx, oval = I[MFP_PTR], I[MFP_IDX], I[MFP_VAL]
        for r in range(nf):
            acc = 0.0
            for k in range(I[nn(optr + r)], I[nn(optr + r + 1)]):
                acc += w[W_AP, nn(I[nn(oidx + k)])] * F[nn(oval + k)]
            w[W_RF, nn(r)] = w[W_GQ, nn(I[nn(ofree + r)])] - acc
    else:
        for r in range(nf):
            w[W_RF, nn(r)] = w[W_GQ, nn(I[nn(ofree + r)])]
    optr, oidx, oval = I[MINV_PTR], I[MINV_IDX], I[MINV_VAL]
    for r in range(nf):
        acc = 0.0
        for k in range(I[nn(optr + r)], I[nn(optr + r + 1)]):
            acc += w[W_RF, nn(I[nn(oidx + k)])] * F[nn(oval + k)]
        w[W_A, nn(I[nn(ofree + r)])] = acc
    p_drive = 0.0                         # the varying blocks' a, their drives' M_p a v_p
    if I[I[BLOCK_I]]:
        p_drive = mass_blocks(F, I, w)
    optr, oidx, oval = I[MP_PTR], I[MP_IDX], I[MP_VAL]
    for p in range(nd):
        acc = 0.0
        for k in range(I[nn(optr + p)], I[nn(optr + p + 1)]):
            acc += w[W_A, nn(I[nn(oidx + k)])] * F[nn(oval + k)]
        dof = I[I[DRIVE_DOF] + p]
        p_drive += (acc - w[W_GQ, dof]) * w[W_V, dof]
    om = I[OMEGA]
    for i in range(nv):
        out[nn(i)] = w[W_V, nn(i)] - F[nn(om + i)] * ratio
        out[nn(nv + i)] = w[W_A, nn(i)] - F[nn(om + i)] * ratio_rate
    for p in range(nd):
        out[nv + I[I[DRIVE_DOF] + p]] = 0.0
    out[2 * nv] = p_load + p_drive
    out[2 * nv + 1] = p_diss
    finite = True
    for i in range(2 * nv + 2):
        finite &= np.isfinite(out[nn(i)])
    if finite:
        return -1
    for i in range(2 * nv + 2):
        if not np.isfinite(out[i]):
            for k in range(nv):
                if not np.isfinite(w[W_GQ, k]):
                    return k
            return i
    return -1


# --- contact states and guards (physics.contact) --------------------------------------
@njit(cache=True, error_model="numpy")
def guard_pair(F, I, j, s, d, d_back, hyst):
    """physics.contact.guards for element j in state s: (first, second)."""
    return guards_jit(s, d, d_back, F[I[HALF] + j], hyst, I[I[SWITCHING] + j],
                      I[I[TWO_SIDED] + j], I[I[DRIVE_FLANK] + j])


@njit(cache=True, error_model="numpy", inline="always")
def guard_reads(s, two_sided, drive_flank):
    """Whether the first and the second guard of a switching element in state s read a
    deflection (physics.contact.guards; else they are -inf whatever it is): the first reads
    the drive flank's (the back flank's in s = -1), the second the back flank's."""
    return s != 0 or two_sided or drive_flank, s == 0 and (two_sided or not drive_flank)


@njit(cache=True, error_model="numpy", inline="always")
def hermite_enclosure(d0, d1, r0, r1, h):
    """Bounds (lo, hi) of the cubic Hermite through (d0, r0) and (d1, r1) on [0, h] that
    contain hermite_extremes' computed reach: in the Hermite basis the cubic is a convex
    combination of d0, d1 plus h r0 s (1 - s)^2 - h r1 s^2 (1 - s), each weight at most
    4/27 (0.15 here) in magnitude; the slack, 1e-12 of the inputs' size, covers the
    rounding of hermite_extremes (a few ulp of it)."""
    m = 0.15 * (abs(h * r0) + abs(h * r1))
    slack = 1e-12 * (abs(d0) + abs(d1) + abs(h * r0) + abs(h * r1))
    return min(d0, d1) - m - slack, max(d0, d1) + m + slack


@njit(cache=True, error_model="numpy")
def step_cap(F, I, state, kin, frac, max_step):
    """integrate.py's step_cap: no free element crosses frac of its backlash in a step."""
    cap = np.inf
    found = False
    for j in range(I[NMESH]):
        if I[I[SWITCHING] + j] and I[I[TWO_SIDED] + j] and state[j] == 0:
            speed = max(max(abs(kin[2, j]), abs(kin[3, j])), 1e-300)
            value = frac * 2 * F[I[HALF] + j] / speed
            if not found or value < cap:
                cap = value
            found = True
    if not found:
        return max_step
    return cap if cap < max_step else max_step


# --- DOP853 ----------------------------------------------------------------------------
@njit(cache=True, error_model="numpy")
def rms_from_sum(x_sum, n):
    """scipy common.norm from the sum of squares: sqrt(sum) / sqrt(n)."""
    return np.sqrt(x_sum) / n ** 0.5


@njit(cache=True, error_model="numpy")
def select_initial_step(F, I, state, t0, y0, f0, t_bound, max_step, rtol, atol, y1, f1, w):
    """scipy common.select_initial_step for DOP853 (error estimator order 7). Returns the
    step and, if its evaluation of f is not finite, where (rhs) and when, else -1."""
    n = y0.shape[0]
    interval = abs(t_bound - t0)
    if interval == 0.0:
        return 0.0, -1, t0
    s0 = 0.0
    s1 = 0.0
    for i in range(n):
        scale = atol + abs(y0[i]) * rtol
        a = y0[i] / scale
        b = f0[i] / scale
        s0 += a * a
        s1 += b * b
    d0 = rms_from_sum(s0, n)
    d1 = rms_from_sum(s1, n)
    if d0 < 1e-5 or d1 < 1e-5:
        h0 = 1e-6
    else:
        h0 = 0.01 * d0 / d1
    if interval < h0:
        h0 = interval
    for i in range(n):
        y1[i] = y0[i] + h0 * f0[i]
    bad = rhs(F, I, state, t0 + h0, y1, f1, w)
    if bad >= 0:
        return 0.0, bad, t0 + h0
    s2 = 0.0
    for i in range(n):
        scale = atol + abs(y0[i]) * rtol
        c = (f1[i] - f0[i]) / scale
        s2 += c * c
    d2 = rms_from_sum(s2, n) / h0
    if d1 <= 1e-15 and d2 <= 1e-15:
        h1 = max(1e-6, h0 * 1e-3)
    else:
        h1 = (0.01 / (d2 if d2 > d1 else d1)) ** INITIAL_EXPONENT
    out = 100 * h0
    for value in (h1, interval, max_step):
        if value < out:
            out = value
    return out, -1, t0


@njit(cache=True, error_model="numpy", inline="always")
def stage_input(K, y, h, s, out):
    """out = y + h sum_{r<s} A[s, r] K[r]: the state at which Runge-Kutta stage s is
    evaluated (scipy's rk_step and _dense_output_impl). The stages are the outer loop and
    the components the inner one, so that the inner loop runs over contiguous rows and
    vectorises; each component still sums its terms in the order r = 0, 1, ..., so the
    result is bit for bit that of the component-by-component loop."""
    combine(K, RK_A[s], s, out)
    for i in range(y.shape[0]):
        out[i] = y[i] + out[i] * h


@njit(cache=True, error_model="numpy", inline="always")
def combine(K, coef, rows, out):
    """out = sum_{r < rows} coef[r] K[r] (summed in the order r = 0, 1, ...; starting from
    +0.0 as a scalar accumulator does). Four rows per pass over the components: each
    component still adds its terms one by one in that order (the same bits), with a
    quarter of the loads and stores of out."""
    n = out.shape[0]
    for i in range(n):
        out[i] = 0.0
    r = 0
    while r + 4 <= rows:
        c0, c1, c2, c3 = coef[r], coef[r + 1], coef[r + 2], coef[r + 3]
        k0, k1, k2, k3 = K[r], K[r + 1], K[r + 2], K[r + 3]
        for i in range(n):
            out[i] = (((out[i] + k0[i] * c0) + k1[i] * c1) + k2[i] * c2) + k3[i] * c3
        r += 4
    for q in range(r, rows):
        c = coef[q]
        row = K[q]
        for i in range(n):
            out[i] += row[i] * c


@njit(cache=True, error_model="numpy")
def dop853_step(F, I, state, t, y, f, h_abs, max_step, t_bound, rtol, atol, K, y_new, y_tmp, w):
    """One scipy RungeKutta._step_impl. Returns (code, t_new, h_abs, h, nfev, bad, t_bad):
    code OK (y_new holds the new state, K[12] its derivative), STEP_FAILED (step size
    underflow) or NON_FINITE_RHS (f at t_bad not finite where ``bad`` says)."""
    n = y.shape[0]
    min_step = 10 * abs(np.nextafter(t, np.inf) - t)
    if h_abs > max_step:
        h_abs = max_step
    elif h_abs < min_step:
        h_abs = min_step
    rejected = False
    nfev = 0
    while True:
        if h_abs < min_step:
            return STEP_FAILED, t, h_abs, 0.0, nfev, -1, t
        h = h_abs
        t_new = t + h
        if t_new - t_bound > 0:
            t_new = t_bound
        h = t_new - t
        h_abs = abs(h)
        for i in range(n):
            K[0, i] = f[i]
        for s in range(1, N_STAGES):
            stage_input(K, y, h, s, y_tmp)
            bad = rhs(F, I, state, t + RK_C[s] * h, y_tmp, K[s], w)
            nfev += 1
            if bad >= 0:
                return NON_FINITE_RHS, t, h_abs, h, nfev, bad, t + RK_C[s] * h
        combine(K, RK_B, N_STAGES, y_new)
        for i in range(n):
            y_new[i] = y[i] + h * y_new[i]
        bad = rhs(F, I, state, t + h, y_new, K[N_STAGES], w)
        nfev += 1
        if bad >= 0:
            return NON_FINITE_RHS, t, h_abs, h, nfev, bad, t + h
        # K[N_STAGES + 1], K[N_STAGES + 2]: scratch until dense_prepare fills them
        err5, err3 = K[N_STAGES + 1], K[N_STAGES + 2]
        combine(K, RK_E5, N_STAGES + 1, err5)
        combine(K, RK_E3, N_STAGES + 1, err3)
        e5 = 0.0
        e3 = 0.0
        for i in range(n):
            scale = atol + max(abs(y[i]), abs(y_new[i])) * rtol
            a5 = err5[i] / scale
            a3 = err3[i] / scale
            e5 += a5 * a5
            e3 += a3 * a3
        n5 = np.sqrt(e5)
        n3 = np.sqrt(e3)
        e5 = n5 * n5
        e3 = n3 * n3
        if e5 == 0 and e3 == 0:
            error_norm = 0.0
        else:
            error_norm = abs(h) * e5 / np.sqrt((e5 + 0.01 * e3) * n)
        if error_norm < 1:
            if error_norm == 0:
                factor = MAX_FACTOR
            else:
                factor = SAFETY * error_norm ** ERROR_EXPONENT
                if not factor < MAX_FACTOR:
                    factor = MAX_FACTOR
            if rejected and not factor < 1:
                factor = 1.0
            h_abs *= factor
            return OK, t_new, h_abs, h, nfev, -1, t_new
        factor = SAFETY * error_norm ** ERROR_EXPONENT
        if not factor > MIN_FACTOR:
            factor = MIN_FACTOR
        h_abs *= factor
        rejected = True


@njit(cache=True, error_model="numpy")
def dense_prepare(F, I, state, t_old, y_old, y, f, h, K, Fd, y_tmp, w):
    """DOP853._dense_output_impl: the 3 extra stages and the interpolant's rows Fd (7, n).
    Returns (nfev, bad, t_bad) as dop853_step."""
    n = y.shape[0]
    nfev = 0
    for s in range(N_STAGES + 1, N_EXT):
        stage_input(K, y_old, h, s, y_tmp)
        bad = rhs(F, I, state, t_old + RK_C[s] * h, y_tmp, K[s], w)
        nfev += 1
        if bad >= 0:
            return nfev, bad, t_old + RK_C[s] * h
    for r in range(N_POW - 3):                 # IEEE products commute: RK_D[r, s] K[s, i]
        row = Fd[3 + r]
        combine(K, RK_D[r], N_EXT, row)
        for i in range(n):
            row[i] = h * row[i]
    for i in range(n):
        delta = y[i] - y_old[i]
        f_old = K[0, i]
        Fd[0, i] = delta
        Fd[1, i] = h * f_old - delta
        Fd[2, i] = 2 * delta - h * (f[i] + f_old)
    return nfev, -1, t_old


@njit(cache=True, error_model="numpy")
def dense_component(Fd, y_old, xf, i):
    y = 0.0
    for r in range(N_POW):
        y += Fd[N_POW - 1 - r, i]
        if r % 2 == 0:
            y *= xf
        else:
            y *= 1 - xf
    return y + y_old[i]


@njit(cache=True, error_model="numpy")
def dense_state(Fd, y_old, t_old, h, t, out):
    xf = (t - t_old) / h
    for i in range(out.shape[0]):
        out[i] = dense_component(Fd, y_old, xf, i)


@njit(cache=True, error_model="numpy")
def dense_deflection(F, I, Fd, y_old, t_old, h, t, j, back):
    """Deflection of element j on one flank at time t of the dense output (only the
    components it needs are interpolated)."""
    xf = (t - t_old) / h
    ptr, idx, val, offset, drift = flank_row(F, I, j, back)
    tau, _, _, _, _, _ = clock(F, I, t)
    d = 0.0
    for k in range(I[ptr + j], I[ptr + j + 1]):
        d += dense_component(Fd, y_old, xf, I[idx + k]) * F[val + k]
    d = d + offset + drift * tau
    cam = I[I[CAM_DOF] + j]
    if cam >= 0:
        q = F[I[Q0] + cam] + F[I[OMEGA] + cam] * tau + dense_component(Fd, y_old, xf, cam)
        value, _ = spline(F, I, I[I[CAM_TAB] + j], q - F[I[CAM_PHASE] + j])
        lift, _, _ = cam_lift_jit(F[I[CAM_SCALE] + j], value, 0.0, 0.0)
        d += lift
    journal = I[I[JOURNAL_OF] + j]
    if journal >= 0:
        jx = I[I[JOURNAL_DOF] + 3 * journal]
        jy = I[I[JOURNAL_DOF] + 3 * journal + 1]
        qx = F[I[Q0] + jx] + F[I[OMEGA] + jx] * t + dense_component(Fd, y_old, xf, jx)
        qy = F[I[Q0] + jy] + F[I[OMEGA] + jy] * t + dense_component(Fd, y_old, xf, jy)
        e, _, _, _ = journal_deflection_jit(qx, qy, 0.0, 0.0)
        d += e
    return d


@njit(cache=True, error_model="numpy")
def dense_guard(F, I, Fd, y_old, t_old, h, t, j, s, which, hyst):
    """Guard ``which`` (0 first, 1 second) of element j in state s at dense time t."""
    first, second = guard_reads(s, I[I[TWO_SIDED] + j], I[I[DRIVE_FLANK] + j])
    if not (first if which == 0 else second):
        return -np.inf                         # guards_jit's value, whatever d is
    if which == 0:
        back = s < 0
    else:
        back = True
    d = dense_deflection(F, I, Fd, y_old, t_old, h, t, j, back)
    if back:
        first, second = guard_pair(F, I, j, s, d, d, hyst)
    else:
        first, second = guard_pair(F, I, j, s, d, -np.inf, hyst)
    return first if which == 0 else second


@njit(cache=True, error_model="numpy")
def brent(F, I, Fd, y_old, t_old, h, j, s, which, hyst, xa, xb, fa, fb, tally):
    """scipy.optimize.brentq (brentq.c) on dense_guard, fa = g(xa), fb = g(xb) given
    (tally[T_GUARD] counts its evaluations)."""
    xpre = xa
    xcur = xb
    fpre = fa
    fcur = fb
    xblk = 0.0
    fblk = 0.0
    spre = 0.0
    scur = 0.0
    if fpre == 0:
        return xpre
    if fcur == 0:
        return xcur
    for _ in range(BRENT_MAXITER):
        if fpre != 0 and fcur != 0 and (np.signbit(fpre) != np.signbit(fcur)):
            xblk = xpre
            fblk = fpre
            spre = scur = xcur - xpre
        if abs(fblk) < abs(fcur):
            xpre = xcur
            xcur = xblk
            xblk = xpre
            fpre = fcur
            fcur = fblk
            fblk = fpre
        delta = (BRENT_XTOL + BRENT_RTOL * abs(xcur)) / 2
        sbis = (xblk - xcur) / 2
        if fcur == 0 or abs(sbis) < delta:
            return xcur
        if abs(spre) > delta and abs(fcur) < abs(fpre):
            if xpre == xblk:
                stry = -fcur * (xcur - xpre) / (fcur - fpre)
            else:
                dpre = (fpre - fcur) / (xpre - xcur)
                dblk = (fblk - fcur) / (xblk - xcur)
                stry = -fcur * (fblk * dblk - fpre * dpre) / (dblk * dpre * (fblk - fpre))
            if 2 * abs(stry) < min(abs(spre), 3 * abs(sbis) - delta):
                spre = scur
                scur = stry
            else:
                spre = sbis
                scur = sbis
        else:
            spre = sbis
            scur = sbis
        xpre = xcur
        fpre = fcur
        if abs(scur) > delta:
            xcur += scur
        else:
            xcur += delta if sbis > 0 else -delta
        fcur = dense_guard(F, I, Fd, y_old, t_old, h, xcur, j, s, which, hyst)
        tally[T_GUARD] += 1
    return xcur


@njit(cache=True, error_model="numpy")
def locate(F, I, state, Fd, y_old, t_old, t_new, h, suspect, extra, n_extra, hyst, tally):
    """integrate._locate: the earliest guard crossing in (t_old, t_new] (found flag first).
    Each suspect element is sampled on its own grid, the fixed fractions and its own four
    Hermite extrema (extra[4 k: 4 k + 4] for the k-th suspect element), so the cost is
    linear in the number of suspect elements. tally counts the suspects and guard evaluations."""
    nm = I[NMESH]
    grid = np.empty(len(SAMPLES) + 4)
    span = t_new - t_old
    found = False
    best = t_new
    k = -1
    for j in range(nm):
        if not suspect[j]:
            continue
        k += 1
        tally[T_SUSPECT] += 1
        m = 0
        for i in range(len(SAMPLES) + 4):      # np.unique(concatenate(...)), own extrema
            value = SAMPLES[i] if i < len(SAMPLES) else extra[4 * k + i - len(SAMPLES)]
            if i >= len(SAMPLES) and not (value > 0 and value < 1):
                continue
            r = m                              # insertion sort, duplicates dropped
            duplicate = False
            while r > 0 and grid[r - 1] >= value:
                if grid[r - 1] == value:
                    duplicate = True
                    break
                r -= 1
            if duplicate:
                continue
            for q in range(m, r, -1):
                grid[q] = grid[q - 1]
            grid[r] = value
            m += 1
        s = state[j]
        a = t_old
        for r in range(m):
            if found and a >= best:            # no earlier root in this element
                break
            time = t_old + span * grid[r]
            g1 = dense_guard(F, I, Fd, y_old, t_old, h, time, j, s, 0, hyst)
            g2 = dense_guard(F, I, Fd, y_old, t_old, h, time, j, s, 1, hyst)
            tally[T_GUARD] += 2
            if g1 >= 0 or g2 >= 0:
                which = 0 if g1 >= 0 else 1
                ga = dense_guard(F, I, Fd, y_old, t_old, h, a, j, s, which, hyst)
                tally[T_GUARD] += 1
                if ga >= 0:
                    root = a
                else:
                    gb = g1 if which == 0 else g2
                    root = brent(F, I, Fd, y_old, t_old, h, j, s, which, hyst, a, time, ga,
                                 gb, tally)
                    step = max(abs(root), 1.0) * 4 * EPS
                    while dense_guard(F, I, Fd, y_old, t_old, h, root, j, s, which, hyst) \
                            < 0 and root < time:
                        tally[T_GUARD] += 1
                        root = min(time, root + step)
                        step *= 2
                if not found or root < best:
                    best = root
                    found = True
                break
            a = time
    return found, best


# --- recording -------------------------------------------------------------------------
@njit(cache=True, error_model="numpy")
def grow_rows(A, n, cap):
    B = np.empty((cap, A.shape[1]), A.dtype)
    for r in range(n):
        for c in range(A.shape[1]):
            B[r, c] = A[r, c]
    return B


@njit(cache=True, error_model="numpy")
def record(T, X, XD, S, n, t, x, xd, state):
    """Append one sample, doubling the buffers when full."""
    if n == T.shape[0]:
        cap = 2 * T.shape[0]
        T2 = np.empty(cap)
        for r in range(n):
            T2[r] = T[r]
        T = T2
        X = grow_rows(X, n, cap)
        XD = grow_rows(XD, n, cap)
        S = grow_rows(S, n, cap)
    T[n] = t
    for c in range(x.shape[0]):
        X[n, c] = x[c]
        XD[n, c] = xd[c]
    for c in range(state.shape[0]):
        S[n, c] = state[c]
    return T, X, XD, S, n + 1


@njit(cache=True, error_model="numpy")
def record_event(E, n, t, j, old, new, rate):
    if n == E.shape[0]:
        E = grow_rows(E, n, 2 * E.shape[0])
    E[n, 0] = t
    E[n, 1] = j
    E[n, 2] = old
    E[n, 3] = new
    E[n, 4] = rate
    return E, n + 1


@intrinsic
def call_sink(typingctx, address, T, X, XD, S, E, n, nev):
    """Call the C function at ``address`` (int32 f(double *T, double *X, double *XD,
    int8 *S, double *E, int64 n, int64 nev): C-contiguous rows from 0) and return its
    result. The address is an argument, not a constant: the function stays cacheable, and
    no object-mode block is compiled in each process (a Python callback, ctypes, takes the
    GIL itself)."""
    def codegen(context, builder, signature, args):
        byte_ptr = ir.IntType(8).as_pointer()
        fnty = ir.FunctionType(ir.IntType(32), [byte_ptr] * 5 + [ir.IntType(64)] * 2)
        fn = builder.inttoptr(args[0], fnty.as_pointer())
        data = [builder.bitcast(context.make_array(ty)(context, builder, value=v).data,
                                byte_ptr)
                for ty, v in zip(signature.args[1:6], args[1:6])]
        return builder.call(fn, data + [args[6], args[7]])
    return types.int32(address, T, X, XD, S, E, n, nev), codegen


@njit(cache=True, error_model="numpy")
def hand_out(sink, T, X, XD, S, n, E, nev):
    """Give samples 0 .. n-2 and every event to the C callback at address ``sink``
    (call_sink); the last sample stays (as row 0): the decimation compares with it, so a
    chunked run keeps what an unchunked keeps. Returns the new counts (1 sample, 0 events)
    and the callback's result (non-zero: it failed, the loop stops)."""
    failed = call_sink(sink, T, X, XD, S, E, n - 1, nev)
    T[0] = T[n - 1]
    for c in range(X.shape[1]):
        X[0, c] = X[n - 1, c]
        XD[0, c] = XD[n - 1, c]
    for c in range(S.shape[1]):
        S[0, c] = S[n - 1, c]
    return np.int64(1), np.int64(0), failed != 0


@njit(cache=True, error_model="numpy")
def copy(src, dst):
    for i in range(src.shape[0]):
        dst[i] = src[i]


# --- the hybrid loop -------------------------------------------------------------------
@njit(cache=True, error_model="numpy")
def unscalable_derivative(f, y, nv, rtol, atol):
    """integrate.unscalable_derivative: the first component (accelerations, then speeds,
    then the energies) whose f over atol + rtol |y| is not finite, or -1."""
    n = y.shape[0]
    for k in range(n):
        i = nv + k if k < nv else (k - nv if k < 2 * nv else k)
        if not np.isfinite(f[i] / (atol + rtol * abs(y[i]))):
            return i
    return -1


@njit(cache=True, error_model="numpy", nogil=True)
def integrate(F_in, I_in, x0, t_start, t_end, rtol, atol, max_step, hyst, cap_fraction,
              chatter_limit, chatter_window, max_steps, spacing, abort, progress, chunk=0,
              sink=0):
    """integrate.integrate in one compiled loop. Returns the recorded samples (buffers and
    their count), the events (t, mesh, from, to, rate; buffer and count), the status, the
    failure's time and index (a mesh for CHATTER, else a joint), the mesh that chattered
    (-1: none), the counts nsteps, nfev, segments and the tally of the work by kind
    (TALLY_NAMES). ``abort[0]`` set to non-zero by another thread ends the loop before its
    next step with ABORTED; ``progress[0]`` is the time reached, written beside that check
    (a progress bar's thread reads it). ``chunk`` > 0: before a step that could fill
    ``chunk`` samples, the buffers go to the C callback at address ``sink`` (hand_out) and
    the loop goes on with the same state: the results do not depend on it; a callback that
    fails ends the loop with ABORTED."""
    F = borrowed(F_in)                         # the caller owns F_in and I_in
    I = borrowed(I_in)
    nv = I[NV]
    nm = I[NMESH]
    n = x0.shape[0]
    owners = (work_array(I), np.zeros((2, 4, nm)), np.zeros((N_EXT, n)), np.zeros((N_POW, n)),
              np.zeros((7, n)), np.zeros(nm, np.int8), np.zeros(nm, np.bool_),
              np.zeros(4 * nm))
    w = borrowed(owners[0])
    kin = borrowed(owners[1])                  # [current, previous] kinematics
    acc = np.zeros((2, 2, nm))                 # [current, previous] element d'' (drive, back)
    K = borrowed(owners[2])
    Fd = borrowed(owners[3])
    vectors = borrowed(owners[4])
    y, y_old, y_new, y_tmp = vectors[0], vectors[1], vectors[2], vectors[3]
    f, f_tmp, x_e = vectors[4], vectors[5], vectors[6]
    copy(x0, y)
    state = borrowed(owners[5])
    suspect = borrowed(owners[6])
    extra = borrowed(owners[7])
    for j in range(nm):
        state[j] = 1
    new_state = np.ones(nm, np.int8)
    why = np.zeros(nm, np.int8)                # 0 end, 1 cubic, 2 margin (the tally)
    fired = np.zeros(nm, np.bool_)
    limit = max(chatter_limit, 1)
    recent = np.zeros((nm, limit))
    recent_n = np.zeros(nm, np.int64)
    recent_pos = np.zeros(nm, np.int64)
    cap = 1024
    T = np.empty(cap)
    X = np.empty((cap, n))
    XD = np.empty((cap, n))
    S = np.empty((cap, nm), np.int8)
    nrec = np.int64(0)
    E = np.empty((64, 5))
    nev = np.int64(0)
    pend = False
    pend_t = 0.0
    pend_x = np.zeros(n)
    pend_xd = np.zeros(n)
    pend_s = np.ones(nm, np.int8)
    status = OK
    fail_t = 0.0
    fail_index = -1
    nsteps = 0
    nfev = 0
    segments = 1
    tally = np.zeros(len(TALLY_NAMES), np.int64)

    cur = 0
    kinematics(F, I, t_start, y, w, kin[cur])
    for j in range(nm):
        if I[I[SWITCHING] + j]:
            state[j] = contact_state(kin[cur, 0, j], kin[cur, 1, j], F[I[HALF] + j],
                                     I[I[TWO_SIDED] + j], I[I[DRIVE_FLANK] + j])
    bad = rhs(F, I, state, t_start, y, f_tmp, w)
    nfev += 1
    tally[T_FEV_START] += 1
    if bad >= 0:                               # integrate.py raises EngineModelError
        return (T, X, XD, S, nrec, E, nev, INITIAL_NON_FINITE, t_start, bad % nv, -1,
                nsteps, nfev, segments, tally)
    T, X, XD, S, nrec = record(T, X, XD, S, nrec, t_start, y, f_tmp, state)
    fail_mesh = -1
    running = t_end > t_start
    t = t_start
    h_abs = 0.0
    if running:                                # new_solver(t_start, x, None)
        bad = rhs(F, I, state, t, y, f, w)
        nfev += 1
        tally[T_FEV_START] += 1
        element_accelerations(F, I, w, acc[cur])
        t_bad = t
        if bad < 0:
            cap_now = step_cap(F, I, state, kin[cur], cap_fraction, max_step)
            h_abs, bad, t_bad = select_initial_step(F, I, state, t, y, f, t_end, cap_now,
                                                    rtol, atol, y_tmp, f_tmp, w)
            nfev += 1
            tally[T_FEV_START] += 1
        if bad >= 0:
            status, fail_t, fail_index = NON_FINITE_RHS, t_bad, bad % nv
            running = False
    while running:
        if chunk > 0 and nrec + 2 >= chunk:    # a step records at most 2 samples
            nrec, nev, failed = hand_out(sink, T, X, XD, S, nrec, E, nev)
            if failed:                         # the sink raised: integrator.py re-raises
                status = ABORTED
                fail_t = t
                break
        if nsteps >= max_steps:
            status = MAX_STEPS
            break
        progress[0] = t
        if abort[0] != 0:
            status = ABORTED
            fail_t = t
            break
        cap_now = step_cap(F, I, state, kin[cur], cap_fraction, max_step)
        t_old = t
        copy(y, y_old)
        code, t_new, h_abs, h, used, bad, t_bad = dop853_step(
            F, I, state, t, y, f, h_abs, cap_now, t_end, rtol, atol, K, y_new, y_tmp, w)
        nfev += used
        tally[T_FEV_STEP] += used
        if code == NON_FINITE_RHS:
            status, fail_t, fail_index = NON_FINITE_RHS, t_bad, bad % nv
            break
        nsteps += 1
        if code == OK:                         # N_STAGES evaluations per attempt
            tally[T_REJECTED] += used // N_STAGES - 1
            if cap_now < max_step and abs(h) >= cap_now * (1 - 1e-9):   # t + h - t rounds
                tally[T_CAPPED] += 1
        if code == STEP_FAILED:
            status = STEP_FAILED
            fail_t = t
            bad = unscalable_derivative(f, y, nv, rtol, atol)
            if bad >= 0:                       # integrate.py principle 6
                status, fail_index = NON_FINITE_RHS, bad % nv
            break
        t = t_new
        copy(y_new, y)
        copy(K[N_STAGES], f)
        if t - t_end >= 0:
            running = False
        bad = -1
        for i in range(n):
            if not np.isfinite(y[i]):
                bad = i
                break
        if bad >= 0:
            status = NON_FINITE
            fail_t = t
            fail_index = bad % nv
            break
        prev = cur
        cur = 1 - cur
        # the step's last rhs was at (t_old + h, y): t, unless t_new - t_old rounded
        if t_old + h == t:
            kinematics_after_rhs(F, I, state, t, y, w, kin[cur])
        else:
            kinematics(F, I, t, y, w, kin[cur])
        element_accelerations(F, I, w, acc[cur])   # W_A: the step's last rhs
        any_suspect = False
        n_extra = np.int64(0)
        for j in range(nm):
            suspect[j] = False
            why[j] = 0
            if not I[I[SWITCHING] + j]:
                continue
            s = state[j]
            g1, g2 = guard_pair(F, I, j, s, kin[cur, 0, j], kin[cur, 1, j], hyst)
            # the guards are compared with the cubic's reach on (t_old, t]: the start is
            # the step before's end; the event search samples at its extremes. A flank that
            # neither guard reads (guard_reads) keeps 0.0 as its reach, which changes no
            # guard, and gets its extremes only if the element is suspect
            first, second = guard_reads(s, I[I[TWO_SIDED] + j], I[I[DRIVE_FLANK] + j])
            on_drive = first and s >= 0
            on_back = second or (first and s < 0)
            suspect_now = max(g1, g2) >= 0     # the guards at the end decide
            bar = -np.inf                      # (-margin where they do not)
            if not suspect_now:
                bar = -graze_margin(
                    F[I[MARGIN] + j],
                    max(hermite_gap(kin[prev, 0, j], kin[cur, 0, j], kin[prev, 2, j],
                                    kin[cur, 2, j], acc[prev, 0, j], acc[cur, 0, j], h),
                        hermite_gap(kin[prev, 1, j], kin[cur, 1, j], kin[prev, 3, j],
                                    kin[cur, 3, j], acc[prev, 1, j], acc[cur, 1, j], h)))
                # the guards are monotone in d: where they stay <= bar on an enclosure of
                # the cubics, they do so on the cubics' reach, and the extremes are not needed
                lo = hi = lob = hib = 0.0
                if on_drive:
                    lo, hi = hermite_enclosure(kin[prev, 0, j], kin[cur, 0, j],
                                               kin[prev, 2, j], kin[cur, 2, j], h)
                if on_back:
                    lob, hib = hermite_enclosure(kin[prev, 1, j], kin[cur, 1, j],
                                                 kin[prev, 3, j], kin[cur, 3, j], h)
                c1, c2 = guard_pair(F, I, j, s, hi, hib, hyst)
                c3, c4 = guard_pair(F, I, j, s, lo, lob, hyst)
                if c1 <= bar and c2 <= bar and c3 <= bar and c4 <= bar:
                    continue
            s_hi = s_lo = s_hib = s_lob = 0.0
            rhi = rlo = rhib = rlob = 0.0
            if on_drive:
                _, _, s_hi, s_lo, rhi, rlo = hermite_extremes(kin[prev, 0, j], kin[cur, 0, j],
                                                              kin[prev, 2, j], kin[cur, 2, j],
                                                              h)
            if on_back:
                _, _, s_hib, s_lob, rhib, rlob = hermite_extremes(
                    kin[prev, 1, j], kin[cur, 1, j], kin[prev, 3, j], kin[cur, 3, j], h)
            a1, a2 = guard_pair(F, I, j, s, rhi, rhib, hyst)
            b1, b2 = guard_pair(F, I, j, s, rlo, rlob, hyst)
            e1 = max(a1, a2)
            e2 = max(b1, b2)
            if suspect_now or max(e1, e2) > bar:
                why[j] = 0 if suspect_now else (1 if max(e1, e2) >= 0 else 2)
                suspect[j] = True
                any_suspect = True
                if not on_drive:
                    _, _, s_hi, s_lo, _, _ = hermite_extremes(kin[prev, 0, j], kin[cur, 0, j],
                                                              kin[prev, 2, j], kin[cur, 2, j],
                                                              h)
                if not on_back:
                    _, _, s_hib, s_lob, _, _ = hermite_extremes(
                        kin[prev, 1, j], kin[cur, 1, j], kin[prev, 3, j], kin[cur, 3, j], h)
                extra[n_extra] = s_hi
                extra[n_extra + 1] = s_lo
                extra[n_extra + 2] = s_hib
                extra[n_extra + 3] = s_lob
                n_extra += 4
        found = False
        t_e = 0.0
        if any_suspect:
            used, bad, t_bad = dense_prepare(F, I, state, t_old, y_old, y, f, h, K, Fd, y_tmp,
                                             w)
            nfev += used
            tally[T_DENSE] += 1
            tally[T_FEV_DENSE] += used
            if bad >= 0:
                status, fail_t, fail_index = NON_FINITE_RHS, t_bad, bad % nv
                break
            found, t_e = locate(F, I, state, Fd, y_old, t_old, t, h, suspect, extra, n_extra,
                                hyst, tally)
        if not found:                          # rec.offer
            if spacing > 0 and nrec > 0 and t - T[nrec - 1] < spacing:
                pend = True
                pend_t = t
                copy(y, pend_x)
                copy(f, pend_xd)
                copy(state, pend_s)
            else:
                pend = False
                T, X, XD, S, nrec = record(T, X, XD, S, nrec, t, y, f, state)
            continue
        # a contact change at t_e
        dense_state(Fd, y_old, t_old, h, t_e, x_e)
        bad = rhs(F, I, state, t_e, x_e, f_tmp, w)
        nfev += 1
        tally[T_FEV_EVENT] += 1
        if bad >= 0:
            status, fail_t, fail_index = NON_FINITE_RHS, t_e, bad % nv
            break
        pend = False
        T, X, XD, S, nrec = record(T, X, XD, S, nrec, t_e, x_e, f_tmp, state)
        kinematics_after_rhs(F, I, state, t_e, x_e, w, kin[cur])
        for j in range(nm):
            g1, g2 = guard_pair(F, I, j, state[j], kin[cur, 0, j], kin[cur, 1, j], hyst)
            fired[j] = g1 >= 0 or g2 >= 0
            new_state[j] = state[j]
            if fired[j]:
                new_state[j] = contact_state(kin[cur, 0, j], kin[cur, 1, j],
                                             F[I[HALF] + j], I[I[TWO_SIDED] + j],
                                             I[I[DRIVE_FLANK] + j])
        for j in range(nm):
            if not fired[j]:
                continue
            flank = new_state[j] if new_state[j] != 0 else state[j]
            rate = kin[cur, 3, j] if flank < 0 else kin[cur, 2, j]
            E, nev = record_event(E, nev, t_e, j, state[j], new_state[j], rate)
            tally[T_EVENTS_END + why[j]] += 1
            if chatter_limit >= 1:
                recent[j, recent_pos[j]] = t_e
                recent_pos[j] = (recent_pos[j] + 1) % limit
                if recent_n[j] < limit:
                    recent_n[j] += 1
                if recent_n[j] == limit and t_e - recent[j, recent_pos[j]] < chatter_window:
                    status = CHATTER
                    fail_t = t_e
                    fail_index = j
                    fail_mesh = j
        copy(new_state, state)
        bad = rhs(F, I, state, t_e, x_e, f_tmp, w)
        nfev += 1
        tally[T_FEV_EVENT] += 1
        if bad >= 0:
            status, fail_t, fail_index = NON_FINITE_RHS, t_e, bad % nv
            break
        T, X, XD, S, nrec = record(T, X, XD, S, nrec, t_e, x_e, f_tmp, state)
        element_accelerations(F, I, w, acc[cur])   # W_A at t_e in the new states
        if status != OK:
            break
        segments += 1
        last_h = max(t_e - t_old, (t - t_old) * 1e-3)
        if t_e < t_end:                        # new_solver(t_e, x_e, last_h)
            t = t_e
            copy(x_e, y)
            # f(t_e, x_e) in the new states is f_tmp, just evaluated (and finite): the same
            # arguments give the same bits, so the restart's own evaluation is skipped
            copy(f_tmp, f)
            span = t_end - t
            h_abs = last_h if last_h < span else span
            running = True
        else:
            running = False
    if pend and (nrec == 0 or pend_t > T[nrec - 1]):   # rec.flush
        T, X, XD, S, nrec = record(T, X, XD, S, nrec, pend_t, pend_x, pend_xd, pend_s)
    progress[0] = t
    touch(owners)
    return (T, X, XD, S, nrec, E, nev, status, fail_t, fail_index, fail_mesh, nsteps, nfev,
            segments, tally)


# --- the cache of these functions follows the physics they inline -------------------------
def physics_digest() -> str:
    """SHA-256 of the physics sources that the kernels inline."""
    digest = hashlib.sha256()
    for path in sorted(PHYSICS_SOURCES.glob("*.py")):
        digest.update(path.name.encode() + b"\0" + path.read_bytes())
    return digest.hexdigest()


def refresh_cache(folder: Path | None = None) -> bool:
    """Remove this file's cache entries if the physics changed since they were written (see
    the module docstring); True when it removed them. The digest file sits beside them in
    ``folder``: numba's cache folder for this file (__pycache__, or the user cache)."""
    folder = Path(integrate.stats.cache_path) if folder is None else Path(folder)
    stamp = folder / "kernels.physics-digest"
    digest = physics_digest()
    try:
        if stamp.read_text() == digest:
            return False
    except OSError:
        pass
    for index in folder.glob(Path(__file__).stem + ".*.nb[ic]"):
        index.unlink(missing_ok=True)
    try:
        folder.mkdir(parents=True, exist_ok=True)
        stamp.write_text(digest)
    except OSError:            # a read-only install: numba then compiles in memory anyway
        pass
    return True


refresh_cache()
