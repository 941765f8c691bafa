"""Contact-element laws: tooth meshes, cam followers, valve seats and joint-space contacts.

Numpy reference forms work on flat arrays, one entry per element, in any batch shape;
each ``*_jit`` twin is the same formula for one element's scalars, compiled (engine_model/compiled).
Units: deflection d in m, rate d' in m/s, stiffness k in N/m, damping c in N s/m, half
backlash (or clearance) b in m, forces in N, energy in J, power in W.

Contact state s per element: +1 drive flank in contact (d > b), 0 apart (|d| <= b), -1
back flank in contact (d < -b). An element's flanks may have their own lines of action:
then the drive-flank deflection d+ decides drive contact and the back-flank deflection d-
back contact (one line: d+ = d-). A one-sided contact (cam follower, valve seat) has only
the drive flank: contact when d > b, b its clearance. A two-sided element without
backlash (b = 0) is always s = +1 with b = 0, i.e. a linear spring-damper on both flanks.
"""
from __future__ import annotations

import numpy as np

from .jit import compiled

THESIS, ELASTOBACKLASH = 0, 1
LAW_CODES = {"thesis": THESIS, "elastobacklash": ELASTOBACKLASH}
LAW_NAMES = {code: name for name, code in LAW_CODES.items()}


def contact_state(d_drive: np.ndarray, d_back: np.ndarray, half_backlash: np.ndarray,
                  two_sided: np.ndarray | bool = True,
                  drive_flank: np.ndarray | bool = True) -> np.ndarray:
    """The contact state that the position alone implies (plain boundaries at +-b). A
    one-sided element (``two_sided`` False) touches on its drive flank only, or, with
    ``drive_flank`` False, on its back flank only (a one-flank mesh, flanks="back")."""
    two_sided, drive_flank = np.asarray(two_sided, bool), np.asarray(drive_flank, bool)
    drive = (d_drive > half_backlash) & (two_sided | drive_flank)
    back = (d_back < -half_backlash) & (two_sided | ~drive_flank)
    return np.where(drive, 1, np.where(back, -1, 0)).astype(np.int8)


@compiled()
def contact_state_jit(d_drive, d_back, half_backlash, two_sided, drive_flank):
    """contact_state for one element."""
    if d_drive > half_backlash and (two_sided or drive_flank):
        return 1
    if d_back < -half_backlash and (two_sided or not drive_flank):
        return -1
    return 0


def select_flank(state: np.ndarray, drive: np.ndarray, back: np.ndarray) -> np.ndarray:
    """The deflection (or rate) that acts in the current state: the back flank's in s = -1."""
    return np.where(state < 0, back, drive)


def spring_force(state: np.ndarray, d: np.ndarray, k: np.ndarray,
                 half_backlash: np.ndarray) -> np.ndarray:
    """F_s = k (d - s b) in contact (s = +-1), 0 apart.  [N]"""
    return np.where(state != 0, k * (d - state * half_backlash), 0.0)


def contact_force(state: np.ndarray, d: np.ndarray, rate: np.ndarray, k: np.ndarray,
                  c: np.ndarray, half_backlash: np.ndarray, law: np.ndarray) -> np.ndarray:
    """Contact force along the element's line of action.  [N]

    thesis (eq. 3.1):       F = k (d - s b) + c d'          in contact, 0 apart;
                            the damper may pull (F < 0 on the drive flank) just before
                            the teeth separate.
    elastobacklash (Modelica ElastoBacklash): the same, but limited so it never pulls:
                            F = max(., 0) on the drive flank, min(., 0) on the back flank.
    Energy: the spring part stores U = k (d - s b)^2 / 2 (contact_potential_energy), the
    rest, F - F_s, dissipates (F - F_s) d' >= 0 (contact_dissipated_power).
    Leaves out: friction, tooth-profile errors (k may carry a stiffness variation factor).
    """
    raw = np.where(state != 0, k * (d - state * half_backlash) + c * rate, 0.0)
    limits = np.asarray(law) == ELASTOBACKLASH
    if not limits.any():            # the limit of no element: raw, a third of the work
        return raw
    limited = np.where(state > 0, np.maximum(raw, 0.0), np.minimum(raw, 0.0))
    return np.where(limits, limited, raw)


@compiled(inline=True)
def contact_force_jit(state, d, rate, k, c, half_backlash, law):
    """contact_force and spring_force of one element: (F, F_s).  [N]"""
    if state == 0:
        return 0.0, 0.0
    spring = k * (d - state * half_backlash)
    force = spring + c * rate
    if law == ELASTOBACKLASH:
        if state > 0:
            if force < 0.0:
                force = 0.0
        elif force > 0.0:
            force = 0.0
    return force, spring


def backlash_damping_force(state: np.ndarray, rate: np.ndarray,
                           damping_in_backlash: np.ndarray) -> np.ndarray:
    """F_b = c_b d' while the teeth are apart (s = 0), 0 in contact.  [N]

    The oil squeezed between approaching flanks damps the relative motion inside the
    backlash (Kahraman & Singh, J. Sound Vib. 142(1), 1990, carry their mesh damper at all
    times: c_b = c gives their form). d' is the drive flank's rate (the line the apart state
    selects). It is not a tooth force: the outputs' mesh force and the rattle impulse leave it
    out; the right-hand side adds it to the generalized forces and its power c_b d'^2 >= 0
    to the dissipated energy."""
    apart = (state == 0) & (damping_in_backlash != 0.0)   # 0, not 0 x inf, without one
    return np.where(apart, damping_in_backlash * rate, 0.0)


@compiled(inline=True)
def backlash_damping_force_jit(state, rate, damping_in_backlash):
    """backlash_damping_force of one element.  [N]"""
    if state == 0 and damping_in_backlash != 0.0:
        return damping_in_backlash * rate
    return 0.0


def cam_lift(scale, value, slope, speed):
    """A cam's share of a contact element's deflection: lift = scale T(theta - phase) (m),
    its slope scale T'(theta - phase) (m/rad), and the rate it adds, slope * theta' (m/s),
    from the cam table's value and slope at the cam angle and the cam joint's speed."""
    lift = scale * value
    cam_slope = scale * slope
    return lift, cam_slope, cam_slope * speed


@compiled(inline=True)
def cam_lift_jit(scale, value, slope, speed):
    """cam_lift of one element."""
    lift = scale * value
    cam_slope = scale * slope
    return lift, cam_slope, cam_slope * speed


def contact_potential_energy(state: np.ndarray, d: np.ndarray, k: np.ndarray,
                             half_backlash: np.ndarray) -> np.ndarray:
    """U = k (d - s b)^2 / 2 in contact, 0 apart.  [J]"""
    return np.where(state != 0, 0.5 * k * (d - state * half_backlash) ** 2, 0.0)


def contact_dissipated_power(force: np.ndarray, spring: np.ndarray,
                             rate: np.ndarray) -> np.ndarray:
    """Power taken out by the element's damper, (F - F_s) d' >= 0 for both laws.  [W]"""
    return (force - spring) * rate


@compiled(inline=True)
def contact_dissipated_power_jit(force, spring, rate):
    """contact_dissipated_power of one element.  [W]"""
    return (force - spring) * rate


def stiffness_variation_force(state: np.ndarray, d: np.ndarray, k: np.ndarray,
                              factor_slope: np.ndarray, half_backlash: np.ndarray) -> np.ndarray:
    """With k(theta) = k f(theta), the spring energy U = k f (d - s b)^2 / 2 depends on theta
    directly: the generalized force on theta is -dU/dtheta|_d = -k f' (d - s b)^2 / 2. This
    returns k f' (d - s b)^2 / 2 (N m on a rotation), 0 apart."""
    delta = np.where(state != 0, d - state * half_backlash, 0.0)
    return 0.5 * k * factor_slope * delta ** 2


@compiled(inline=True)
def stiffness_variation_force_jit(state, d, k, factor_slope, half_backlash):
    """stiffness_variation_force of one element."""
    delta = d - state * half_backlash if state != 0 else 0.0
    return 0.5 * k * factor_slope * delta ** 2


def guards(state: np.ndarray, d_drive: np.ndarray, d_back: np.ndarray,
           half_backlash: np.ndarray, hysteresis: float, switching: np.ndarray,
           two_sided: np.ndarray, drive_flank: np.ndarray | bool = True
           ) -> tuple[np.ndarray, np.ndarray]:
    """Event functions that end the current contact state when they rise through zero.  [m]

    apart (s = 0):  d+ - (b + h) and -(b + h) - d-  (contact on the drive / back flank;
                                                     each only where that flank can touch)
    s = +1:         (b - h) - d+                     (drive flank separates)
    s = -1:         d- + (b - h)                     (back flank separates)
    The hysteresis h keeps a restart off its own boundary. Elements that cannot switch
    (two-sided without backlash) never do (-inf). A one-sided element touches on its drive
    flank, or with ``drive_flank`` False on its back flank only (flanks="back").
    """
    b = half_backlash
    two_sided, drive_flank = np.asarray(two_sided, bool), np.asarray(drive_flank, bool)
    apart_drive = np.where(two_sided | drive_flank, d_drive - (b + hysteresis), -np.inf)
    first = np.where(state == 0, apart_drive,
                     np.where(state > 0, (b - hysteresis) - d_drive, d_back + (b - hysteresis)))
    second = np.where((state == 0) & (two_sided | ~drive_flank), -(b + hysteresis) - d_back,
                      -np.inf)
    off = ~switching
    return np.where(off, -np.inf, first), np.where(off, -np.inf, second)


@compiled(inline=True)
def guards_jit(state, d_drive, d_back, half_backlash, hysteresis, switching, two_sided,
               drive_flank):
    """guards of one element: (first, second).  [m]"""
    if not switching:
        return -np.inf, -np.inf
    b = half_backlash
    if state == 0:
        if two_sided or drive_flank:
            first = d_drive - (b + hysteresis)
        else:
            first = -np.inf
    elif state > 0:
        first = (b - hysteresis) - d_drive
    else:
        first = d_back + (b - hysteresis)
    if state == 0 and (two_sided or not drive_flank):
        second = -(b + hysteresis) - d_back
    else:
        second = -np.inf
    return first, second
