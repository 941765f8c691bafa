"""Valve groups of the reference engine on a camshaft driven alone: a fast test model of the
valve dynamics, written with the model file's own valve-group writer
(``engine_urdf.valve_group``)."""
from __future__ import annotations

import numpy as np

from .engine_urdf import FIRST_CYLINDER_Z, NS, VALVE_OFFSET, inertial_xml, valve_group
from .geometry import centres
from .spec import CAMSHAFT, GAS_TABLE, LIFT_TABLES, VALVES, VALVETRAIN
from .tables import cam_lift, cam_phase


def valve_group_model(groups, rpm: float, gas_rpm: int, start_cam_deg: float = 0.0,
                      preload_scale: float = 1.0) -> str:
    """URDF of some valve groups ((cylinder, "in"/"ex"), ...) on a camshaft driven at
    rpm / 2 (constant) from the cam angle ``start_cam_deg``: the valvetrain of
    urdf/timing_train_i6.urdf without the gear train, for fast tests of the valve dynamics
    (lift following the cam, lift-off at over-speed). The exhaust gas force is read from
    gas_exhaust_<gas_rpm>.csv; the valve springs (preload and rate) are scaled by
    ``preload_scale``."""
    x, y, _ = centres()["cam"]
    omega = rpm * np.pi / 30 / 2
    bodies, elements, initial = [], [], []
    kinds = list(VALVES)
    for cyl, kind in groups:
        phase = cam_phase(kind, cyl)
        b, e, s = valve_group(
            f"cyl{cyl}_{kind}", VALVES[kind], "camshaft_rot", phase, LIFT_TABLES[kind],
            (x + VALVE_OFFSET * (2 * kinds.index(kind) - 1), y - 0.10,
             FIRST_CYLINDER_Z - (6 - cyl) * VALVETRAIN.cylinder_pitch),
            cam_lift(kind, start_cam_deg - phase), omega,
            GAS_TABLE.replace("{rpm}", str(gas_rpm)) if kind == "ex" else None,
            VALVETRAIN.firing_angle[cyl] / 2, preload_scale)
        bodies.append(b)
        elements += e
        initial += s
    lines = ['<?xml version="1.0"?>',
             "<!-- valve groups of timing_train_i6 on a driven camshaft "
             "(engine_model.reference_engine valve_group_model) -->",
             f'<robot name="valve_groups" xmlns:em="{NS}">', '  <link name="world"/>',
             f'  <link name="camshaft">{inertial_xml(5.0, CAMSHAFT.inertia, ixx=0.05)}</link>',
             f'  <joint name="camshaft_rot" type="continuous"><parent link="world"/><child '
             f'link="camshaft"/><origin xyz="{x:.9g} {y:.9g} 0"/><axis xyz="0 0 1"/></joint>']
    lines += bodies + elements
    lines += [f'  <em:drive joint="camshaft_rot" speed="{omega!r}"/>',
              f'  <em:initial joint="camshaft_rot" velocity="{omega!r}" '
              f'position="{float(np.radians(start_cam_deg))!r}"/>']
    lines += initial + ["</robot>"]
    return "\n".join(lines) + "\n"
