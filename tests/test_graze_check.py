"""The graze check's margin on a step (physics.tables.hermite_gap, graze_margin).

Every step, the event location looks at each contact element's cubic Hermite through
(d, d') at both ends; a step is sampled on its dense output (3 more right-hand sides for
DOP853) when an end's guard is crossed or when the cubic comes within a margin of a guard.
The margin covers what the cubic cannot see: its own interpolation error. A fixed margin
(5 % of the half backlash) made almost every step of a loaded mesh suspect (tooth
deflections are a few um, the margin 4 um), so the train built a dense output on 4167 of
4182 steps. The quintic through (d, d', d'') at both ends estimates the cubic's error; the
margin is now min(fixed, 2 gap + 1e-3 fixed).
"""
from __future__ import annotations

import numpy as np
import pytest

import engine_model as em
from engine_model import integrate as integrate_module
from engine_model.integrate import SolverSettings, integrate
from engine_model.physics import tables
from engine_model.system import build_system

from conftest import URDF


def _cubic(d0, d1, p0, p1, s):
    """Cubic Hermite in s in [0, 1], slopes p = h d'."""
    h00, h10 = 2 * s ** 3 - 3 * s ** 2 + 1, s ** 3 - 2 * s ** 2 + s
    h01, h11 = -2 * s ** 3 + 3 * s ** 2, s ** 3 - s ** 2
    return d0 * h00 + p0 * h10 + d1 * h01 + p1 * h11


def test_the_gap_is_the_cubics_error_on_a_quintic():
    """For y a quintic, the quintic Hermite through (y, y', y'') at both ends is y itself, so
    hermite_gap bounds max |y - cubic| on the step: it is >= that maximum (and within the
    factor of the bound's proof: max s^2 (1-s)^2 |alpha + beta s| >= |alpha|/16 at s = 1/2
    only when beta is small, so the test checks gap >= error and gap <= 16 error + round-off
    where the error is not tiny)."""
    rng = np.random.default_rng(7)
    s = np.linspace(0.0, 1.0, 20001)
    for _ in range(200):
        c = rng.normal(size=6) * np.array([1e-5, 1e-5, 1e-5, 1e-5, 1e-5, 1e-5])
        h = rng.uniform(1e-6, 1e-4)
        y = np.polynomial.Polynomial(c)                      # in s
        dy, ddy = y.deriv(), y.deriv(2)
        d0, d1 = y(0.0), y(1.0)
        r0, r1 = dy(0.0) / h, dy(1.0) / h                     # m/s
        a0, a1 = ddy(0.0) / h ** 2, ddy(1.0) / h ** 2         # m/s^2
        gap = tables.hermite_gap(d0, d1, r0, r1, a0, a1, h)
        error = np.max(np.abs(y(s) - _cubic(d0, d1, h * r0, h * r1, s)))
        scale = 1e-12 * np.max(np.abs(c))                    # the sums' round-off (m)
        assert gap >= error - scale
        assert gap <= 16 * error + scale


def _runs(model, t_end, margin_rule):
    sys_ = build_system(model)
    saved = integrate_module.graze_margin
    integrate_module.graze_margin = margin_rule
    try:
        return integrate(sys_, 0.0, t_end, SolverSettings())
    finally:
        integrate_module.graze_margin = saved


@pytest.mark.parametrize("name, t_end", [("idler_6dof.urdf", 0.2),
                                         ("gear_pair_backlash.urdf", 0.1),
                                         ("kahraman_singh_pair.urdf", 0.05)])
def test_the_adaptive_margin_changes_no_event_and_no_state(name, t_end):
    """On these models the fixed margin found no event the adaptive one misses: the runs
    are the same bit for bit (the dense output of a step without an event is never used),
    with fewer dense outputs."""
    model = em.load_model(URDF / name)
    fixed = _runs(model, t_end, lambda margin, gap: margin)
    adaptive = _runs(model, t_end, tables.graze_margin)
    assert len(fixed.event_t) > 0
    np.testing.assert_array_equal(adaptive.event_t, fixed.event_t)
    np.testing.assert_array_equal(adaptive.event_mesh, fixed.event_mesh)
    np.testing.assert_array_equal(adaptive.event_to, fixed.event_to)
    np.testing.assert_array_equal(adaptive.x[-1], fixed.x[-1])
    assert adaptive.stats["nfev"] <= fixed.stats["nfev"]
