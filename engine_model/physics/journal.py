"""Journal bearings with clearance: the short-bearing (Ocvirk) oil film and the dry contact.

A journal (the gear's centre on its two bearing coordinates x, y) runs in a bushing of radial
clearance c. With the journal displaced by (x, y) from the bushing's centre:
    e = |(x, y)|, eps = e / c, phi = atan2(y, x)           eccentricity, its ratio and angle
    eps' = (x x' + y y') / (e c), phi' = (x y' - y x') / e^2
    Omega = omega_journal + omega_bushing - 2 phi'          the film's effective speed
Short-bearing theory (L/D < ~0.5), pi-film (the half of the film in which the pressure is
positive), force on the journal along the line of centres (r) and across it (t, in the sense
of positive Omega):
    F_r = -K [eps^2 |Omega| / (1 - eps^2)^2 + pi eps' (1 + 2 eps^2) / (2 (1 - eps^2)^(5/2))]
    F_t = sgn(Omega) K [pi eps |Omega| / (4 (1 - eps^2)^(3/2)) + 2 eps eps' / (1 - eps^2)^2]
    K = mu R L^3 / c^2                                       (N s/m, with R = D/2)
from integrating the short-bearing pressure p = 3 mu (L^2/4 - z^2) [eps Omega sin(theta) -
2 eps' cos(theta)] / (c^2 (1 + eps cos(theta))^3) over 0 < theta < pi (Childs, Turbomachinery
Rotordynamics, Wiley 1993, ch. 4; San Andres, Modern Lubrication Theory, notes 5). Statically
(eps' = phi' = 0) the load capacity is
    W = mu Omega R L^3 / (4 c^2) eps / (1 - eps^2)^2 sqrt(16 eps^2 + pi^2 (1 - eps^2)),
    tan(attitude) = pi sqrt(1 - eps^2) / (4 eps).
The pi-film with its fixed half 0 < theta < pi is the rotation-dominated film (|Omega| eps
much larger than 2 |eps'|), which is what a timing idler's bushing runs in; a film that does
not turn (Omega = 0) gets no tangential force, as its squeeze film is symmetric about the line
of centres.
Power: the film dissipates P = -(F . v_rel) - (torque on the journal) x (omega): here only the
translational part F . (x', y') enters the train's balance, with the film's drag torque left
out (it is a loss of the drive, not of the train's vibration; documented in docs).
Leaves out: film rupture other than the pi-film, thermal effects, misalignment.

Beyond the clearance (e > c) the journal touches the bushing: a radial spring-damper
F = -(k (e - c) + c_d e') e_r, the same dry contact with or without oil.
"""
from __future__ import annotations

import math

import numpy as np

from .jit import compiled

EPS_MAX = 1.0 - 1e-9        # the film force is singular at eps = 1; contact takes over at e = c


def film_force(x: float, y: float, vx: float, vy: float, omega: float, *, viscosity: float,
               length: float, diameter: float, clearance: float) -> tuple[float, float]:
    """(F_x, F_y) of the short-bearing film on the journal (N); ``omega`` = journal +
    bushing angular speed (rad/s)."""
    e = math.hypot(x, y)
    if e == 0.0:
        return 0.0, 0.0
    c = clearance
    K = viscosity * 0.5 * diameter * length ** 3 / c ** 2
    eps = min(e / c, EPS_MAX)
    eps_dot = (x * vx + y * vy) / (e * c)
    phi_dot = (x * vy - y * vx) / (e * e)
    big = omega - 2.0 * phi_dot
    s = 1.0 - eps * eps
    fr = -K * (eps * eps * abs(big) / s ** 2
               + math.pi * eps_dot * (1 + 2 * eps * eps) / (2 * s ** 2.5))
    sense = float(np.sign(big))             # 0 for a film that does not turn
    ft = sense * K * (math.pi * eps * abs(big) / (4 * s ** 1.5) + 2 * eps * eps_dot / s ** 2)
    cr, sr = x / e, y / e
    return fr * cr - ft * sr, fr * sr + ft * cr


def contact_force(x: float, y: float, vx: float, vy: float, *, clearance: float,
                  stiffness: float, damping: float) -> tuple[float, float]:
    """(F_x, F_y) of the dry contact beyond the clearance (N); zero inside it. The damper
    never pulls: the radial force is min(0, -(k (e - c) + c_d e'))."""
    e = math.hypot(x, y)
    if e <= clearance:
        return 0.0, 0.0
    rate = (x * vx + y * vy) / e
    f = min(0.0, -(stiffness * (e - clearance) + damping * rate))
    return f * x / e, f * y / e


@compiled(inline=True)
def film_force_jit(x, y, vx, vy, omega, viscosity, length, diameter, clearance):
    """film_force, compiled (the same operations in the same order)."""
    e = math.hypot(x, y)
    if e == 0.0:
        return 0.0, 0.0
    c = clearance
    K = viscosity * 0.5 * diameter * length ** 3 / c ** 2
    eps = min(e / c, EPS_MAX)
    eps_dot = (x * vx + y * vy) / (e * c)
    phi_dot = (x * vy - y * vx) / (e * e)
    big = omega - 2.0 * phi_dot
    s = 1.0 - eps * eps
    fr = -K * (eps * eps * abs(big) / s ** 2
               + math.pi * eps_dot * (1 + 2 * eps * eps) / (2 * s ** 2.5))
    sense = 1.0 if big > 0.0 else (-1.0 if big < 0.0 else 0.0)
    ft = sense * K * (math.pi * eps * abs(big) / (4 * s ** 1.5) + 2 * eps * eps_dot / s ** 2)
    cr, sr = x / e, y / e
    return fr * cr - ft * sr, fr * sr + ft * cr


@compiled(inline=True)
def contact_force_jit(x, y, vx, vy, clearance, stiffness, damping):
    """contact_force, compiled."""
    e = math.hypot(x, y)
    if e <= clearance:
        return 0.0, 0.0
    rate = (x * vx + y * vy) / e
    f = min(0.0, -(stiffness * (e - clearance) + damping * rate))
    return f * x / e, f * y / e


def contact_guard(x, y, clearance, touching: bool, hysteresis: float) -> float:
    """The event function of the dry contact, rising through zero at a change: apart,
    e - (c + h) (the journal reaches the bushing); touching, (c - h) - e (it leaves).  [m]"""
    e = math.hypot(x, y)
    return (clearance - hysteresis) - e if touching else e - (clearance + hysteresis)


@compiled(inline=True)
def contact_guard_jit(x, y, clearance, touching, hysteresis):
    """contact_guard, compiled."""
    e = math.hypot(x, y)
    if touching:
        return (clearance - hysteresis) - e
    return e - (clearance + hysteresis)


def contact_potential_energy(x, y, *, clearance: float, stiffness: float) -> float:
    """U = k (e - c)^2 / 2 beyond the clearance, 0 inside.  [J]"""
    e = math.hypot(x, y)
    return 0.5 * stiffness * (e - clearance) ** 2 if e > clearance else 0.0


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
