"""The faster paths of issue 18 give the results of the paths they replace.

- The restart after a contact change takes f(t_e, x_e) in the new contact states from the
  evaluation that recorded the change's second sample instead of evaluating it again. The
  skipped evaluation has the same arguments, so it would give the same bits: checked here
  by evaluating it (the compiled right-hand side, as the loop calls it) at every recorded
  change and comparing bit for bit. No margin: equal arguments, equal bits.
- The loop's work tally (stats["work"]) accounts for every evaluation it reports: each step
  attempt costs 12 evaluations, each dense output 3, each contact change 2 (before and
  after), the start 2 or 3. Exact integer identities, no margin.
- The DOP853 stage sums run stage-major (the inner loop over the components, contiguous and
  vectorisable) instead of component-major. Each component still adds its terms in the same
  order, so the runs are bit for bit those of the component-major sums: checked against an
  independent component-major DOP853 step written here in numpy scalars (same coefficients,
  scipy's), exactly. The whole-run agreement with the scipy path, within the margins derived
  in tests/test_compiled.py, stays in that module.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import engine_model as em
from engine_model.integrate import SolverSettings
from engine_model.system import build_system

numba = pytest.importorskip("numba")
from numba import njit  # noqa: E402

from engine_model.compiled import integrate_compiled, kernels  # noqa: E402
from engine_model.compiled.pack import pack  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
URDF = ROOT / "urdf"


@njit
def rhs_once(F_in, I_in, state, t, x):
    w = kernels.work_array(I_in)
    out = np.zeros_like(x)
    kernels.rhs(F_in, I_in, state, t, x, out, w)
    return out


@njit
def one_step(F, I, state, t, y, f, h_abs, max_step, t_bound, rtol, atol):
    n = y.shape[0]
    K = np.zeros((kernels.N_EXT, n))
    y_new = np.zeros(n)
    y_tmp = np.zeros(n)
    w = kernels.work_array(I)
    code, t_new, h_next, h, nfev, bad, t_bad = kernels.dop853_step(
        F, I, state, t, y, f, h_abs, max_step, t_bound, rtol, atol, K, y_new, y_tmp, w)
    Fd = np.zeros((kernels.N_POW, n))
    kernels.dense_prepare(F, I, state, t, y, y_new, K[kernels.N_STAGES], h, K, Fd, y_tmp, w)
    return code, t_new, h_next, h, nfev, y_new, K, Fd


def idler_run():
    model = em.load_model(URDF / "idler_6dof.urdf")
    sys_ = build_system(model)
    return sys_, integrate_compiled(sys_, 0.0, 0.2, SolverSettings())


def test_the_restart_derivative_is_the_recorded_one_bit_for_bit():
    sys_, traj = idler_run()
    assert traj.status == 0 and len(traj.event_t) == 58     # docs/performance.md: 58 changes
    F, I = pack(sys_)
    # each change is recorded twice at t_e: before it (old states), then after (new states)
    pairs = np.flatnonzero((np.diff(traj.t) == 0)
                           & np.any(traj.state[1:] != traj.state[:-1], axis=1))
    assert len(pairs) == len(traj.event_t)
    for k in pairs + 1:
        f = rhs_once(F, I, traj.state[k].astype(np.int8), float(traj.t[k]),
                     np.ascontiguousarray(traj.x[k]))
        assert np.array_equal(f, traj.xdot[k]), f"change at t = {traj.t[k]:.9g} s"


def test_the_work_tally_accounts_for_every_evaluation():
    for name, t_end, rpm in (("idler_6dof", 0.2, None), ("timing_train_i6", 0.02, 1200)):
        sys_ = build_system(em.load_model(URDF / f"{name}.urdf", speed_rpm=rpm))
        traj = integrate_compiled(sys_, 0.0, t_end, SolverSettings())
        s, w = traj.stats, traj.stats["work"]
        assert set(w) == set(kernels.TALLY_NAMES)
        assert w["fev_steps"] == kernels.N_STAGES * (s["nsteps"] + w["rejected_steps"])
        assert w["fev_dense"] == (kernels.N_EXT - kernels.N_STAGES - 1) * w["dense_outputs"]
        assert w["fev_events"] == 2 * s["contact_changes"]
        assert w["fev_start"] == 3
        assert s["nfev"] == sum(w[k] for k in ("fev_steps", "fev_dense", "fev_events",
                                               "fev_start"))
        assert s["segments"] == s["contact_changes"] + 1
        assert w["dense_outputs"] <= s["nsteps"] and w["suspect_elements"] >= w["dense_outputs"]


def component_major_step(sys_, F, I, state, t, y, f, h):
    """One DOP853 attempt of fixed size h and its dense-output rows, each stage sum formed
    component by component (the order the loop used before issue 18), in numpy scalars."""
    from scipy.integrate._ivp import dop853_coefficients as dop
    n = len(y)
    K = np.zeros((dop.N_STAGES_EXTENDED, n))
    K[0] = f
    for s in range(1, dop.N_STAGES):
        z = np.array([y[i] + sum_in_order(K[:s, i], dop.A[s, :s]) * h for i in range(n)])
        K[s] = rhs_once(F, I, state, t + dop.C[s] * h, z)
    y_new = np.array([y[i] + h * sum_in_order(K[:dop.N_STAGES, i], dop.B)
                      for i in range(n)])
    K[dop.N_STAGES] = rhs_once(F, I, state, t + h, y_new)
    for s in range(dop.N_STAGES + 1, dop.N_STAGES_EXTENDED):
        z = np.array([y[i] + sum_in_order(K[:s, i], dop.A[s, :s]) * h for i in range(n)])
        K[s] = rhs_once(F, I, state, t + dop.C[s] * h, z)
    rows = np.array([[h * sum_in_order(K[:, i], dop.D[r]) for i in range(n)]
                     for r in range(dop.INTERPOLATOR_POWER - 3)])
    return y_new, K, rows


def sum_in_order(values, coef) -> float:
    acc = 0.0
    for v, c in zip(values, coef):
        acc += float(v) * float(c)
    return acc


@pytest.mark.parametrize("name, rpm", [("idler_6dof", None), ("timing_train_i6", 1200)])
def test_the_stage_major_sums_equal_the_component_major_ones_bit_for_bit(name, rpm):
    sys_ = build_system(em.load_model(URDF / f"{name}.urdf", speed_rpm=rpm))
    F, I = pack(sys_)
    state = np.ones(sys_.nmesh, np.int8)
    y = np.ascontiguousarray(sys_.initial_state(), dtype=np.float64)
    f = rhs_once(F, I, state, 0.0, y)
    h = 2e-5                       # about a tenth of a period of the stiffest mode
    code, t_new, _, h_used, _, y_new, K, Fd = one_step(F, I, state, 0.0, y, f, h, np.inf,
                                                        1.0, 1e-3, 1e-6)
    assert code == kernels.OK and h_used == h      # rtol 1e-3: the first attempt is taken
    y_ref, K_ref, rows_ref = component_major_step(sys_, F, I, state, 0.0, y, f, h)
    assert np.array_equal(y_new, y_ref)
    assert np.array_equal(K[:kernels.N_STAGES + 1], K_ref[:kernels.N_STAGES + 1])
    assert np.array_equal(K[kernels.N_STAGES + 1:], K_ref[kernels.N_STAGES + 1:])
    assert np.array_equal(Fd[3:], rows_ref)
