"""Journal bearings (issue 17): the short-bearing film against its closed forms.

1. Static eccentricity over Sommerfeld numbers 0.01..3: the equilibrium of the vector film
   force under a steady load, found here by Newton's method on (x, y), against the closed form
   W(eps) = mu w R L^3/(4 c^2) eps/(1 - eps^2)^2 sqrt(16 eps^2 + pi^2 (1 - eps^2)) and
   tan(attitude) = pi sqrt(1 - eps^2)/(4 eps) (Childs 1993, ch. 4). The journal of a
   counter-clockwise shaft under a downward load settles down and to the right: the attitude
   leads the load line in the sense of rotation. Margin 1e-9 on eps and the angle: Newton
   converges quadratically to the double-precision root of smooth functions; the closed form
   is solved by bisection to 1e-15.
2. Linearised stiffness and damping (chain rule on the forms) against central differences of
   the vector force: step h = 1e-6 c gives a truncation error O(h^2 F''') ~ 1e-12 relative and
   round-off ~ 1e-16 / 1e-6 = 1e-10 relative; margin 1e-6 relative to the largest coefficient.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from engine_model.physics.journal import (film_coefficients, film_force, sommerfeld,
                                          static_eccentricity)

FILM = dict(viscosity=0.01, length=0.02, diameter=0.05, clearance=50e-6)


def equilibrium(load, omega):
    """(x, y) where film + (0, -load) = 0, by Newton on the vector force."""
    x = np.array([0.3 * FILM["clearance"], -0.3 * FILM["clearance"]])
    for _ in range(100):
        f = np.array(film_force(x[0], x[1], 0.0, 0.0, omega, **FILM)) + (0.0, -load)
        h = 1e-7 * FILM["clearance"]
        J = np.empty((2, 2))
        for j in range(2):
            d = np.zeros(2)
            d[j] = h
            J[:, j] = (np.array(film_force(*(x + d), 0.0, 0.0, omega, **FILM))
                       - np.array(film_force(*(x - d), 0.0, 0.0, omega, **FILM))) / (2 * h)
        step = np.linalg.solve(J, -f)
        while math.hypot(*(x + step)) >= FILM["clearance"]:
            step *= 0.5
        x = x + step
        if np.linalg.norm(step) < 1e-16 * FILM["clearance"]:
            break
    return x


@pytest.mark.parametrize("S", [0.01, 0.03, 0.1, 0.3, 1.0, 3.0])
def test_static_eccentricity_follows_the_short_bearing_closed_form(S):
    omega = 2 * math.pi * 2000 / 60
    probe = sommerfeld(1.0, omega, **FILM)
    load = probe / S                          # S scales as 1/W
    assert sommerfeld(load, omega, **FILM) == pytest.approx(S, rel=1e-14)
    eps, attitude = static_eccentricity(load, omega, **FILM)
    x, y = equilibrium(load, omega)
    assert math.hypot(x, y) / FILM["clearance"] == pytest.approx(eps, abs=1e-9)
    assert x > 0 and y < 0                    # down and to the right of a CCW journal
    assert math.atan2(x, -y) == pytest.approx(attitude, abs=1e-9)


@pytest.mark.parametrize("eps", [0.2, 0.5, 0.8])
@pytest.mark.parametrize("omega", [150.0, -150.0])
def test_linearised_coefficients_equal_finite_differences(eps, omega):
    c = FILM["clearance"]
    phi = 0.7
    er = np.array([math.cos(phi), math.sin(phi)])
    et = np.array([-math.sin(phi), math.cos(phi)])
    R = np.column_stack([er, et])             # (r, t) -> (x, y)
    x0 = eps * c * er
    K, C = film_coefficients(eps, omega, **FILM)
    h, hv = 1e-6 * c, 1e-6 * c * abs(omega)
    K_fd, C_fd = np.zeros((2, 2)), np.zeros((2, 2))
    for j, u in enumerate((er, et)):
        fp = np.array(film_force(*(x0 + h * u), 0.0, 0.0, omega, **FILM))
        fm = np.array(film_force(*(x0 - h * u), 0.0, 0.0, omega, **FILM))
        K_fd[:, j] = -R.T @ (fp - fm) / (2 * h)
        fp = np.array(film_force(*x0, *(hv * u), omega, **FILM))
        fm = np.array(film_force(*x0, *(-hv * u), omega, **FILM))
        C_fd[:, j] = -R.T @ (fp - fm) / (2 * hv)
    np.testing.assert_allclose(K, K_fd, rtol=0, atol=1e-6 * np.abs(K).max())
    np.testing.assert_allclose(C, C_fd, rtol=0, atol=1e-6 * np.abs(C).max())


def test_a_squeezing_film_resists():
    c = FILM["clearance"]
    fx, fy = film_force(0.5 * c, 0.0, 0.01, 0.0, 0.0, **FILM)   # moving out, no rotation
    assert fx < 0 and fy == pytest.approx(0.0, abs=1e-12 * abs(fx))
    fx, fy = film_force(0.5 * c, 0.0, -0.01, 0.0, 0.0, **FILM)  # moving in: the film closing
    assert fx > 0 and fy == pytest.approx(0.0, abs=1e-12 * abs(fx))   # behind pushes back
