"""Contact changes in the compiled loop (integrate.py's event handling): the guards and
which deflections they read, the graze check's enclosure of a step's cubic, the free-flight
step cap, deflections and guards on the dense output, Brent's method as scipy's brentq.c,
and ``locate``, the first change in a step."""
from __future__ import annotations

import numpy as np
from numba import njit

from ..physics.contact import cam_lift_jit, guards_jit
from ..physics.journal import journal_deflection_jit
from .dop853 import dense_component, EPS
from .dynamics import clock, flank_row, spline
from .layout import (CAM_DOF, CAM_PHASE, CAM_SCALE, CAM_TAB, DRIVE_FLANK, HALF, JOURNAL_DOF,
                     JOURNAL_OF, NMESH, OMEGA, Q0, SWITCHING, T_GUARD, T_SUSPECT, TWO_SIDED)


BRENT_XTOL = 1e-15
BRENT_RTOL = 4 * EPS
BRENT_MAXITER = 100
SAMPLES = np.linspace(0.0, 1.0, 9)[1:]        # integrate._SAMPLES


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
