"""URDF of the valvetrain: per valve group a valve (bridge, two valves, a third of the
springs) on the world and a rocker (reduced to the valve side) on the valve, with the cam and
seat contacts, the springs, the exhaust gas load and the static initial state."""
from __future__ import annotations

import numpy as np

from .crank_train import FIRING_ANGLE
from .geometry import centres, segment_of
from .spec import (ALL_GROUPS, CAMSHAFT_INERTIA, CYLINDER_PITCH, GAS_TABLE, LIFT_TABLES, NS,
                   REFERENCE_RPM, ROCKER_RATIO, VALVES)
from .tables import cam_lift, cam_phase
from .urdf_parts import inertial_xml, limit_xml
from .valvetrain import valve_statics


def valvetrain_xml(pos, preload_scale: float = 1.0, groups=ALL_GROUPS,
                   camshaft: str | None = None, gas_file: str = GAS_TABLE,
                   rpm: float = REFERENCE_RPM, cam_angle_deg: float | dict = 0.0):
    """Links, joints, springs, contacts, loads and initial states of the valve ``groups``
    ((cylinder, "in" or "ex"), ...). ``camshaft`` replaces the camshaft segment joints (a
    test model drives one camshaft joint); the initial state is the static equilibrium at
    the cam angle ``cam_angle_deg`` (deg; or per camshaft joint), moving with the cam at
    ``rpm``. Table paths are the spec's (relative to urdf/)."""
    x0, y0, _ = pos["cam"]
    bodies, elements, initial = [], [], []
    for cyl, kind in groups:
        zc = -0.12 - (6 - cyl) * CYLINDER_PITCH
        dx = -0.035 if kind == "in" else 0.035
        g = VALVES[kind]
        name = f"cyl{cyl}_{kind}"
        phase = cam_phase(kind, cyl)
        mv, mr = g.moving_mass, g.rocker_mass
        bodies.append(
            f'  <link name="{name}_valve">{inertial_xml(mv, 1e-4, ixx=1e-4)}</link>\n'
            f'  <link name="{name}_rocker">{inertial_xml(mr, 1e-4, ixx=1e-4)}</link>\n'
            f'  <joint name="{name}_valve" type="prismatic"><parent link="world"/><child '
            f'link="{name}_valve"/><origin xyz="{x0 + dx:.6g} {y0 - 0.10:.6g} {zc:.6g}"/>'
            f'<axis xyz="0 -1 0"/>{limit_xml()}</joint>\n'
            f'  <joint name="{name}_rocker" type="prismatic"><parent link="{name}_valve"/>'
            f'<child link="{name}_rocker"/><origin xyz="0 0.05 0"/><axis xyz="0 -1 0"/>'
            f'{limit_xml()}</joint>')
        kc, kl, kseat = g.reduced_cam_stiffness, g.link_stiffness, g.seat_stiffness
        c_cam = 2 * g.contact_damping_ratio * np.sqrt(kc * mr)
        m_link = mr * mv / (mr + mv)
        c_link = 2 * g.link_damping_ratio * np.sqrt(kl * m_link)
        c_seat = 2 * g.seat_damping_ratio * np.sqrt(kseat * mv)
        seg = camshaft or segment_of(cyl)
        elements += [
            f'  <em:spring joint="{name}_valve" stiffness="{g.rate * preload_scale:.6g}" '
            f'damping="{g.stem_damping:g}" preload="{g.preload * preload_scale:.6g}"/>',
            f'  <em:spring joint="{name}_rocker" stiffness="{kl:.6g}" damping="{c_link:.6g}" '
            f'preload="{g.adjuster_force:g}"/>',
            f'  <em:contact name="{name}_cam" joints="{name}_valve {name}_rocker" '
            f'coefficients="-1 -1" cam_joint="{seg}" cam_file="{LIFT_TABLES[kind]}" '
            f'cam_phase="{phase:g}" cam_scale="{ROCKER_RATIO:g}" stiffness="{kc:.6g}" '
            f'damping="{c_cam:.6g}"/>',
            f'  <em:contact name="{name}_seat" joints="{name}_valve" coefficients="-1" '
            f'stiffness="{kseat:.6g}" damping="{c_seat:.6g}"/>']
        if kind == "ex":
            elements.append(
                f'  <em:load name="{name}_gas" joint="{name}_valve" angle_joint="{seg}" '
                f'file="{gas_file}" phase="{FIRING_ANGLE[cyl] / 2:g}"/>')
        theta0 = cam_angle_deg[seg] if isinstance(cam_angle_deg, dict) else cam_angle_deg
        lift, slope = cam_lift(kind, theta0 - phase)   # the table at theta - phase
        y, r = valve_statics(g, float(lift), preload_scale)
        omega_cam = rpm * np.pi / 30 / 2
        v = ROCKER_RATIO * float(slope) * omega_cam
        v = 0.0 if abs(v) < 1e-9 else v
        initial.append(f'  <em:initial joint="{name}_valve" position="{y:.9g}" '
                       f'velocity="{v:.9g}"/>')
        initial.append(f'  <em:initial joint="{name}_rocker" position="{r:.9g}"/>')
    return bodies, elements, initial


def valve_group_model(groups, rpm: float, gas_rpm: int, start_cam_deg: float = 0.0,
                      preload_scale: float = 1.0) -> str:
    """URDF of some valve groups ((cylinder, "in"/"ex"), ...) on a camshaft driven at
    rpm / 2 (constant) from the cam angle ``start_cam_deg``: the valvetrain of
    urdf/timing_train_i6.urdf without the gear train, for fast tests of the valve dynamics
    (lift following the cam, lift-off at over-speed). The exhaust gas force is read from
    gas_exhaust_<gas_rpm>.csv; the valve springs (preload and rate) are scaled by
    ``preload_scale``."""
    pos = centres()
    bodies, elements, initial = valvetrain_xml(
        pos, preload_scale, groups=groups, camshaft="camshaft_rot",
        gas_file=GAS_TABLE.replace("{rpm}", str(gas_rpm)), rpm=rpm, cam_angle_deg=start_cam_deg)
    omega = rpm * np.pi / 30 / 2
    x, y, _ = pos["cam"]
    lines = ['<?xml version="1.0"?>',
             "<!-- valve groups of timing_train_i6 on a driven camshaft "
             "(engine_model.reference_engine valve_group_model) -->",
             f'<robot name="valve_groups" xmlns:em="{NS}">', '  <link name="world"/>',
             f'  <link name="camshaft">{inertial_xml(5.0, CAMSHAFT_INERTIA, ixx=0.05)}</link>',
             f'  <joint name="camshaft_rot" type="continuous"><parent link="world"/><child '
             f'link="camshaft"/><origin xyz="{x:.9g} {y:.9g} 0"/><axis xyz="0 0 1"/></joint>']
    lines += bodies + elements
    lines += [f'  <em:drive joint="camshaft_rot" speed="{omega!r}"/>',
              f'  <em:initial joint="camshaft_rot" velocity="{omega!r}" '
              f'position="{float(np.radians(start_cam_deg))!r}"/>']
    lines += initial + ["</robot>"]
    return "\n".join(lines) + "\n"
