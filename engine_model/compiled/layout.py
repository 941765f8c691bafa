"""The packed model's layout: the two flat buffers pack.py writes and the kernels read
(counts, where each field starts), the work array's rows, the compiled loop's status codes
and its tally of work, and `borrowed` (a view without reference counting)."""
from __future__ import annotations

import numpy as np
from numba import njit, types
from numba.core import cgutils
from numba.extending import intrinsic


# status codes of `integrate` (messages are written by the Python wrapper)
OK, MAX_STEPS, STEP_FAILED, NON_FINITE, CHATTER, NON_FINITE_RHS, INITIAL_NON_FINITE = range(7)
ABORTED = 7
# the loop's work, by kind (the ``tally`` it returns): rejected step attempts, steps held
# to the free-flight step cap (below max_step), steps whose dense output was built, suspect
# elements sampled, guard evaluations in the event search (samples and Brent), and the
# right-hand-side evaluations of the steps, of the dense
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
