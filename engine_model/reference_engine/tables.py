"""The reference engine's tables: cam lift, crank speed fluctuation, FIP, coolant pump and
exhaust gas loads vs angle, each as (angle deg, values) with the last row equal to the first,
and the CSV text they are written as."""
from __future__ import annotations

import numpy as np

from .engine_urdf import lobe_phase, table_lift
from .spec import (BSFC, COOLANT, ENGINE, FIP_RATIO, FUEL_DENSITY, GAS_RAMP_DEG, PUMP,
                   ROCKER_RATIO, VALVES, VALVETRAIN)


def fip_delivery(rpm: float) -> float:
    """Delivery per pump stroke (m^3): full-load fuel per injection (brake torque x BSFC) plus
    the injectors' return flow, two pump strokes per injection."""
    work = ENGINE.at("brake_torque", rpm) * 4 * np.pi / 6          # J per cylinder and cycle
    injected = work * BSFC / FUEL_DENSITY                            # m^3 per injection
    leak = float(np.interp(rpm, PUMP.map_rpm, PUMP.injector_leakage))
    strokes_per_injection = 2 * 2 * FIP_RATIO * 2 / 6                # 4 strokes/rev x 1.5 x 2 rev / 6
    return injected * (1 + leak) / strokes_per_injection


def cam_phase(kind: str, cylinder: int) -> float:
    """cam_phase (deg) of a group: the lift tables have their nose at 180 deg of cam angle;
    cylinder c's lobe nose is at (firing angle + lobe centre) / 2 of cam angle."""
    return lobe_phase(VALVETRAIN.firing_angle[cylinder], VALVES[kind].lobe.centre_deg)


def cam_table(kind: str):
    """(cam angle deg, cam lift m) with the nose at 180 deg, 0.5 deg steps."""
    lobe = VALVES[kind].lobe
    angle = np.arange(0.0, 360.0 + 1e-9, 0.5)
    crank = lobe.centre_deg + 2 * (angle - 180.0)
    lift = lobe.lift(crank) / ROCKER_RATIO
    lift[-1] = lift[0]
    return angle, lift


def cam_lift(kind: str, cam_deg):
    """The cam lift (m) and its slope (m/rad) that the periodic spline of the written table
    gives at the cam angle ``cam_deg`` (what the model sees)."""
    angle, lift = cam_table(kind)
    rounded = np.array([float(f"{v:.9g}") for v in lift])
    return table_lift(np.radians(angle), rounded, cam_deg)


def gas_table(rpm: float):
    """Gas force on an exhaust valve group (N, in the lift direction: negative, it holds the
    valve shut) vs cam angle for cylinder 1 (cam angle = crank angle / 2 after its firing
    TDC), 0.5 deg steps over 360 deg.

    F = -(p_cyl - p_back) A_valves while the exhaust valves open: from ``GAS_RAMP_DEG`` crank
    deg before the lobe leaves the base circle (a smooth ramp while the valves are still
    seated; the force on a shut valve is carried by its seat and left out) until the lobe
    returns to it."""
    group = VALVES["ex"]
    lobe = group.lobe
    angle = np.arange(0.0, 360.0 + 1e-9, 0.5)
    crank = 2 * angle
    p = ENGINE.cylinder_pressure(rpm, crank)
    dp = p - ENGINE.at("back_pressure", rpm)
    start = lobe.centre_deg - lobe.duration_deg / 2
    end = lobe.centre_deg + lobe.duration_deg / 2
    ramp = GAS_RAMP_DEG
    w = np.clip((crank - (start - ramp)) / ramp, 0.0, 1.0)
    w = 0.5 - 0.5 * np.cos(np.pi * w)
    w = np.where(crank > end, 0.0, w)
    force = -dp * group.valve_area * w
    force[-1] = force[0]
    return angle, force


def coolant_table(rpm: float):
    """(coolant pump angle deg, torque N m): T_ref (n / 2000 rpm)^2 with the blade ripple."""
    c = COOLANT
    T = c["torque_at_2000"] * (rpm / 2000.0) ** 2
    angle = np.arange(0.0, 360.0 + 1e-9, 1.0)
    torque = T * (1 + c["ripple"] * np.cos(c["blades"] * np.radians(angle)))
    torque[-1] = torque[0]
    return angle, torque


def crank_table(rpm: float):
    """(crank angle deg, crank speed - nominal speed rad/s) over one cycle, 1 deg steps."""
    theta = np.arange(0.0, 720.0 + 1e-9, 1.0)
    theta, omega = ENGINE.speed(rpm, theta)
    delta = omega - rpm * np.pi / 30
    delta[-1] = delta[0]
    return theta, delta


def fip_table(rpm: float):
    """(FIP angle deg, drive torque N m) over one pump period of 90 deg."""
    return PUMP.table(rpm, fip_delivery(rpm), FIP_RATIO * rpm * np.pi / 30)


def csv_text(columns: str, angle, values, digits: int = 9) -> str:
    """A table as CSV: the header ``columns``, the angle in %g, the values rounded to
    ``digits`` significant digits (the last row repeats the first)."""
    rows = [columns]
    values = [float(f"{v:.{digits}g}") for v in values]
    values[-1] = values[0]
    rows += [f"{a:g},{v!r}" for a, v in zip(angle, values)]
    return "\n".join(rows) + "\n"
