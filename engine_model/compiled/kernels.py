"""The compiled hybrid integrator (numba): the loop, its recording and hand-out.

What the loop calls lives in the modules below it: layout.py (the packed model's buffers,
status codes, tally), dynamics.py (kinematics and the right-hand side), dop853.py (the
stepper and its dense output) and events.py (guards, graze check, event location). The
force laws, table evaluations and guards are not written there either: they are the
compiled twins (``*_jit``) of engine_model/physics, imported and inlined. numba's on-disk
cache (``cache=True``) keys each function's entry on its own file's time stamp and bytecode
only, so an edit of a physics twin or of one of those modules would leave the entries of
the functions that inline it stale: `refresh_cache` (run on import) keeps a digest of
engine_model/physics/*.py and of those modules beside the cache entries and removes the
entries of every compiled module when it differs (tests/test_physics_parity.py checks it).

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
from numba.extending import intrinsic

from ..physics.contact import contact_state_jit as contact_state
from ..physics.tables import graze_margin_jit as graze_margin
from ..physics.tables import hermite_extremes_jit as hermite_extremes
from ..physics.tables import hermite_gap_jit as hermite_gap
from .dop853 import (dense_prepare, dense_state, dop853_step, N_EXT, N_POW, N_STAGES,
                     select_initial_step)
from .dynamics import element_accelerations, kinematics, kinematics_after_rhs, rhs
from .events import guard_pair, guard_reads, hermite_enclosure, locate, step_cap
from .layout import (ABORTED, borrowed, CHATTER, DRIVE_FLANK, HALF, INITIAL_NON_FINITE, MARGIN,
                     MAX_STEPS, NMESH, NON_FINITE, NON_FINITE_RHS, NV, OK, STEP_FAILED, SWITCHING,
                     T_CAPPED, T_DENSE, T_EVENTS_END, T_FEV_DENSE, T_FEV_EVENT, T_FEV_START,
                     T_FEV_STEP, T_REJECTED, TALLY_NAMES, touch, TWO_SIDED, work_array)


PHYSICS_SOURCES = Path(__file__).resolve().parents[1] / "physics"
HERE = Path(__file__).resolve().parent
INLINED = ("layout", "dynamics", "dop853", "events")    # modules whose code the loop inlines
CACHED = INLINED + ("kernels",)                           # modules with cache entries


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


# --- the cache of these functions follows the physics and the modules they inline ---------
def physics_digest() -> str:
    """SHA-256 of the sources that the kernels inline: the physics and INLINED."""
    digest = hashlib.sha256()
    sources = sorted(PHYSICS_SOURCES.glob("*.py")) + [HERE / f"{m}.py" for m in INLINED]
    for path in sources:
        digest.update(path.parent.name.encode() + b"/" + path.name.encode() + b"\0"
                      + path.read_bytes())
    return digest.hexdigest()


def refresh_cache(folder: Path | None = None) -> bool:
    """Remove the cache entries of every CACHED module if what they inline changed since
    they were written (see the module docstring); True when it removed them. The digest file
    sits beside them in ``folder``: numba's cache folder for these files (__pycache__, or
    the user cache)."""
    folder = Path(integrate.stats.cache_path) if folder is None else Path(folder)
    stamp = folder / "kernels.physics-digest"
    digest = physics_digest()
    try:
        if stamp.read_text() == digest:
            return False
    except OSError:
        pass
    for stem in CACHED:
        for index in folder.glob(stem + ".*.nb[ic]"):
            index.unlink(missing_ok=True)
    try:
        folder.mkdir(parents=True, exist_ok=True)
        stamp.write_text(digest)
    except OSError:            # a read-only install: numba then compiles in memory anyway
        pass
    return True


refresh_cache()
