"""scipy's DOP853 compiled (scipy/integrate/_ivp/rk.py, common.py): the coefficients read
from scipy, ``select_initial_step``, the stage sums, one step with its error control and
rejections, and the 7th order dense output with its 3 extra stages."""
from __future__ import annotations

import numpy as np
from numba import njit
from scipy.integrate._ivp import dop853_coefficients as _dop

from .dynamics import rhs
from .layout import NON_FINITE_RHS, OK, STEP_FAILED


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
