"""Journal bearings with clearance: the short-bearing (Ocvirk) oil film and the dry contact.

A journal (the gear's centre on its two bearing coordinates x, y) runs in a fixed bushing of
radial clearance c. With the journal displaced by (x, y) from the bushing's centre:
    e = |(x, y)|, eps = e / c, e_r = (x, y) / e, e_t = e_r turned +90 deg
    v_r = v . e_r, v_t = v . e_t, eps' = v_r / c, phi' = v_t / e
    Omega = omega_journal - 2 phi'                          the film's effective speed
The film h(a) = c (1 - eps cos a), a measured from e_r (a = 0: the thinnest film). Short-
bearing Reynolds equation in the frame turning with the line of centres, integrated over the
length (L^3/6 of the parabola (L^2/4 - z^2)):
    P(a) = mu L^3 / (2 c^2) g(a) / (1 - eps cos a)^3,  g(a) = B cos a - A sin a,
    A = eps Omega = (e omega - 2 v_t) / c,  B = 2 eps' = 2 v_r / c
(wedge: pressure where the gap converges along the surface speed; squeeze: where it closes).
The film carries no tension (the pi-film, Gumbel's condition): pressure only where g > 0,
    g = |(A, B)| cos(a - a0),  a0 = atan2(-A, B),  positive on a0 - pi/2 < a < a0 + pi/2,
a half that turns with the squeeze and wedge velocity (the moving pi-film boundary of the
dynamically loaded short bearing, Booker's form: Childs, Turbomachinery Rotordynamics, Wiley
1993, ch. 4; the same start angle as gerritnowald/transient_rotordynamic's
short_bearing_forces), so the force is continuous
in (eps, eps', phi', omega), also where Omega - 2 phi' changes sign. Force on the journal,
F = -R int P(a) (cos a e_r + sin a e_t) da over that half:
    F_r = -(K/2) (B I_cc - A I_sc),  F_t = -(K/2) (B I_sc - A I_ss),  K = mu R L^3 / c^2
with I_ij = int (cos|sin)(cos|sin) / (1 - eps cos a)^3 da. The substitution of Kepler's
orbit (a the eccentric anomaly, n the true anomaly: 1 - eps cos a = (1 - eps^2)/(1 + eps
cos n), da = sqrt(1 - eps^2) dn / (1 + eps cos n)) turns them into trigonometric polynomials:
    I_ss = s^-3/2 [n/2 - sin 2n / 4],  I_sc = s^-2 [sin^2 n / 2 - eps cos n],
    I_cc = s^-5/2 [(eps^2 + 1/2) n + 2 eps sin n + sin 2n / 4],  s = 1 - eps^2,
between n(a0 - pi/2) and n(a0 + pi/2), n(a) = a + 2 atan(beta sin a / (1 - beta cos a)),
beta = eps / (1 + sqrt(s)) (continuous in a, no branch). Statically (v = 0, omega > 0: the
half -pi < a < 0) they give the classical
    F_r = -K omega eps^2 / s^2,  F_t = K omega pi eps / (4 s^3/2),
    W = mu omega R L^3 / (4 c^2) eps / s^2 sqrt(16 eps^2 + pi^2 s),
    tan(attitude) = pi sqrt(s) / (4 eps).
At the static equilibrium the boundary's motion does not change the linearised coefficients
(the pressure is zero on the boundary), so film_coefficients differentiates the fixed half.

Near eps = 1 the film force grows as s^-5/2 (its damping) and makes the equations stiff; the
film is evaluated at min(eps, eps_limit) (``eccentricity_limit``, default 0.95: a minimum
film of 0.05 c, 2.5 um at c = 50 um, about three times the composite roughness of a ground
journal in a bronze bushing, where asperities start to carry load): beyond it the film force
stays that of the limit along the current line of centres, and at e = c the dry contact (a
one-sided contact element, engine_model/physics/contact.py, deflection e) takes over.
Power: the film's translational force on (x', y') enters the train's balance as dissipated
power -F . v; the film's drag torque on the journal (Petroff's, about mu 2 pi R^3 L omega / c)
and the energy the wedge draws from the spin are left out (a loss of the drive, not of the
train's vibration): in a steady orbit the film's net -F . v is what it takes out of the
vibration. Leaves out: film rupture other than the moving pi-film, thermal effects,
misalignment, the finite length (above L/D of about 0.5 the short-bearing force is an
overestimate).
"""
from __future__ import annotations

import math

import numpy as np

from .jit import compiled

ECCENTRICITY_LIMIT = 0.95     # default of eps_limit (module docstring)


def journal_deflection(x: float, y: float, vx: float, vy: float) -> tuple[float, float, float,
                                                                          float]:
    """(e, e', u_x, u_y): the journal's eccentricity (m), its rate (m/s) and the unit vector
    e_r along which the dry contact pushes (-e_r; (1, 0) at the centre)."""
    e = math.hypot(x, y)
    if e == 0.0:
        return 0.0, vx, 1.0, 0.0
    ux, uy = x / e, y / e
    return e, ux * vx + uy * vy, ux, uy


@compiled(inline=True)
def journal_deflection_jit(x, y, vx, vy):
    """journal_deflection, compiled."""
    e = math.hypot(x, y)
    if e == 0.0:
        return 0.0, vx, 1.0, 0.0
    ux, uy = x / e, y / e
    return e, ux * vx + uy * vy, ux, uy


def film_force(x: float, y: float, vx: float, vy: float, omega: float, *, viscosity: float,
               length: float, diameter: float, clearance: float,
               eccentricity_limit: float = ECCENTRICITY_LIMIT) -> tuple[float, float]:
    """(F_x, F_y) of the short-bearing pi-film on the journal (N); ``omega`` the journal's
    angular speed (rad/s, the bushing fixed). Module docstring."""
    c = clearance
    e, v_r, ux, uy = journal_deflection(x, y, vx, vy)
    v_t = ux * vy - uy * vx
    eps = e / c
    if eps > eccentricity_limit:
        eps = eccentricity_limit
        wedge = eps * (omega - 2.0 * v_t / e)
    else:
        wedge = (e * omega - 2.0 * v_t) / c
    squeeze = 2.0 * v_r / c
    if wedge == 0.0 and squeeze == 0.0:
        return 0.0, 0.0
    s = 1.0 - eps * eps
    beta = eps / (1.0 + math.sqrt(s))
    start = math.atan2(-wedge, squeeze) - 0.5 * math.pi
    n1 = start + 2.0 * math.atan(beta * math.sin(start) / (1.0 - beta * math.cos(start)))
    end = start + math.pi
    n2 = end + 2.0 * math.atan(beta * math.sin(end) / (1.0 - beta * math.cos(end)))
    i_ss = (0.5 * (n2 - n1) - 0.25 * (math.sin(2 * n2) - math.sin(2 * n1))) / s ** 1.5
    i_sc = (0.5 * (math.sin(n2) ** 2 - math.sin(n1) ** 2)
            - eps * (math.cos(n2) - math.cos(n1))) / s ** 2
    i_cc = ((eps * eps + 0.5) * (n2 - n1) + 2 * eps * (math.sin(n2) - math.sin(n1))
            + 0.25 * (math.sin(2 * n2) - math.sin(2 * n1))) / s ** 2.5
    half_k = 0.5 * viscosity * 0.5 * diameter * length ** 3 / (c * c)
    fr = -half_k * (squeeze * i_cc - wedge * i_sc)
    ft = -half_k * (squeeze * i_sc - wedge * i_ss)
    return fr * ux - ft * uy, fr * uy + ft * ux


@compiled(inline=True)
def film_force_jit(x, y, vx, vy, omega, viscosity, length, diameter, clearance,
                   eccentricity_limit):
    """film_force, compiled (the same operations in the same order)."""
    c = clearance
    e, v_r, ux, uy = journal_deflection_jit(x, y, vx, vy)
    v_t = ux * vy - uy * vx
    eps = e / c
    if eps > eccentricity_limit:
        eps = eccentricity_limit
        wedge = eps * (omega - 2.0 * v_t / e)
    else:
        wedge = (e * omega - 2.0 * v_t) / c
    squeeze = 2.0 * v_r / c
    if wedge == 0.0 and squeeze == 0.0:
        return 0.0, 0.0
    s = 1.0 - eps * eps
    beta = eps / (1.0 + math.sqrt(s))
    start = math.atan2(-wedge, squeeze) - 0.5 * math.pi
    n1 = start + 2.0 * math.atan(beta * math.sin(start) / (1.0 - beta * math.cos(start)))
    end = start + math.pi
    n2 = end + 2.0 * math.atan(beta * math.sin(end) / (1.0 - beta * math.cos(end)))
    i_ss = (0.5 * (n2 - n1) - 0.25 * (math.sin(2 * n2) - math.sin(2 * n1))) / s ** 1.5
    i_sc = (0.5 * (math.sin(n2) ** 2 - math.sin(n1) ** 2)
            - eps * (math.cos(n2) - math.cos(n1))) / s ** 2
    i_cc = ((eps * eps + 0.5) * (n2 - n1) + 2 * eps * (math.sin(n2) - math.sin(n1))
            + 0.25 * (math.sin(2 * n2) - math.sin(2 * n1))) / s ** 2.5
    half_k = 0.5 * viscosity * 0.5 * diameter * length ** 3 / (c * c)
    fr = -half_k * (squeeze * i_cc - wedge * i_sc)
    ft = -half_k * (squeeze * i_sc - wedge * i_ss)
    return fr * ux - ft * uy, fr * uy + ft * ux


def static_eccentricity(load: float, omega: float, *, viscosity: float, length: float,
                        diameter: float, clearance: float) -> tuple[float, float]:
    """(eps, attitude rad) of the journal under a steady load W (N) at film speed omega:
    the closed form W(eps) solved by bisection (W grows monotonically from 0 to infinity)."""
    scale = viscosity * abs(omega) * 0.5 * diameter * length ** 3 / (4 * clearance ** 2)

    def w(eps):
        return scale * eps / (1 - eps ** 2) ** 2 * math.sqrt(16 * eps ** 2
                                                            + math.pi ** 2 * (1 - eps ** 2))
    lo, hi = 0.0, 1.0
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if w(mid) < load else (lo, mid)
    eps = 0.5 * (lo + hi)
    return eps, math.atan2(math.pi * math.sqrt(1 - eps ** 2), 4 * eps)


def sommerfeld(load: float, omega: float, *, viscosity: float, length: float, diameter: float,
               clearance: float) -> float:
    """S = mu N L D / W (R / c)^2, N in rev/s."""
    return (viscosity * abs(omega) / (2 * math.pi) * length * diameter / load
            * (0.5 * diameter / clearance) ** 2)


def film_coefficients(eps: float, omega: float, *, viscosity: float, length: float,
                      diameter: float, clearance: float) -> tuple[np.ndarray, np.ndarray]:
    """Linearised film stiffness and damping at the static equilibrium eps (eps' = phi' = 0),
    K_ij = -dF_i/dx_j and C_ij = -dF_i/dv_j in the (r, t) frame of the line of centres (N/m,
    N s/m), by the chain rule on the forms above: a radial step changes eps, a tangential
    step s = e dphi turns the force with the line of centres (dF/dphi = F_r e_t - F_t e_r), and
    a tangential speed v_t = e phi' lowers Omega by 2 v_t / e."""
    c = clearance
    K0 = viscosity * 0.5 * diameter * length ** 3 / c ** 2
    w = abs(omega)
    sg = math.copysign(1.0, omega)
    s = 1.0 - eps * eps
    e = eps * c
    fr = -K0 * w * eps ** 2 / s ** 2
    ft = sg * K0 * w * math.pi * eps / (4 * s ** 1.5)
    dfr_de = -K0 * w * (2 * eps / s ** 2 + 4 * eps ** 3 / s ** 3) / c
    dft_de = sg * K0 * w * math.pi / 4 * (1 / s ** 1.5 + 3 * eps ** 2 / s ** 2.5) / c
    stiffness = -np.array([[dfr_de, -ft / e], [dft_de, fr / e]])
    dfr_dvr = -K0 * math.pi * (1 + 2 * eps ** 2) / (2 * c * s ** 2.5)
    dft_dvr = sg * K0 * 2 * eps / (c * s ** 2)
    dfr_dvt = -K0 * eps ** 2 / s ** 2 * (-2 * sg / e)
    dft_dvt = sg * K0 * math.pi * eps / (4 * s ** 1.5) * (-2 * sg / e)
    damping = -np.array([[dfr_dvr, dfr_dvt], [dft_dvr, dft_dvt]])
    return stiffness, damping
