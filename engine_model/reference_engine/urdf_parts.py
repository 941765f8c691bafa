"""URDF pieces of the reference engine: inertials, bearing-joint limits, the gears on their
bearings, and the camshaft segments with their torsion elements."""
from __future__ import annotations

import numpy as np

from .geometry import bearing_mass, blank, camshaft_stiffness, pitch_diameter
from .spec import (BEARINGS, CAMSHAFT_DAMPING_RATIO, CAMSHAFT_INERTIA, CAMSHAFT_MASS,
                   CAMSHAFT_SEGMENTS, COMPOUND, GEARS, MODULE, PLANE_Z, PRESSURE_ANGLE)


def inertial_xml(mass, izz, ixx=None):
    """A URDF inertial at the link origin: mass (kg), izz and ixx = iyy (kg m^2; default
    izz / 2)."""
    ixx = izz / 2 if ixx is None else ixx
    return (f'<inertial><origin xyz="0 0 0"/><mass value="{mass:.6g}"/>'
            f'<inertia ixx="{ixx:.6g}" iyy="{ixx:.6g}" izz="{izz:.6g}" ixy="0" ixz="0" '
            f'iyz="0"/></inertial>')


def limit_xml():
    """The limit of a bearing or valve joint (the solver ignores it; URDF requires it)."""
    return '<limit lower="-0.01" upper="0.01" effort="1e9" velocity="1e3"/>'


def gear_xml(name: str, pos) -> str:
    """A gear's link on its x, y bearing joints and its rotation (a compound gear: on its
    host's hub joint), at the centre ``pos[name]``."""
    g = GEARS[name]
    mass, inertia = blank(g)
    izz = inertia + g.accessory_inertia
    link = f"{name}_gear"
    gear = (f'<em:gear teeth="{g.teeth}" module="{MODULE}" pressure_angle="{PRESSURE_ANGLE:g}" '
            f'face_width="{g.face_width:g}"/>')
    lines = [f"  <!-- {name}: z = {g.teeth}, d = {pitch_diameter(g) * 1e3:.1f} mm, b = "
             f"{g.face_width * 1e3:.0f} mm, bore {g.bore * 1e3:.0f} mm: blank {mass:.4g} kg, "
             f"{inertia:.4g} kg m^2; {g.accessory} {g.accessory_inertia:g} kg m^2 -->"]
    if name in COMPOUND:
        host = COMPOUND[name]
        dz = PLANE_Z[g.plane] - PLANE_Z[GEARS[host].plane]
        lines.append(f'  <link name="{link}">{inertial_xml(mass, izz)}\n    {gear}</link>')
        lines.append(f'  <joint name="idler1_hub" type="revolute"><parent link="{host}_gear"/>'
                     f'<child link="{link}"/><origin xyz="0 0 {dz:g}"/><axis xyz="0 0 1"/>'
                     f'<limit lower="-3.2" upper="3.2" effort="1e9" velocity="1e4"/></joint>')
        return "\n".join(lines)
    joint = "idler1" if name == "idler1a" else name
    k, zeta, _ = BEARINGS[name]
    c = 2 * zeta * np.sqrt(k * bearing_mass(name))
    x, y, z = pos[name]
    lines += [
        f'  <link name="{joint}_cx"/><link name="{joint}_cy"/>',
        f'  <link name="{link}">{inertial_xml(mass, izz)}\n    {gear}</link>',
        f'  <joint name="{joint}_x" type="prismatic"><parent link="world"/><child '
        f'link="{joint}_cx"/><origin xyz="{x:.9g} {y:.9g} {z:g}"/><axis xyz="1 0 0"/>'
        f'{limit_xml()}\n    <em:bearing stiffness="{k:g}" damping="{c:.6g}"/></joint>',
        f'  <joint name="{joint}_y" type="prismatic"><parent link="{joint}_cx"/><child '
        f'link="{joint}_cy"/><axis xyz="0 1 0"/>{limit_xml()}\n    <em:bearing stiffness="{k:g}" '
        f'damping="{c:.6g}"/></joint>',
        f'  <joint name="{joint}_rot" type="continuous"><parent link="{joint}_cy"/><child '
        f'link="{link}"/><axis xyz="0 0 1"/></joint>']
    return "\n".join(lines)


def camshaft_xml(pos) -> tuple[str, list[str]]:
    """Camshaft segments (absolute rotations about the cam gear's axis) and the torsion
    elements between the gear and the segments: two-sided linear contacts
    d = theta_a - theta_b (rad), F = k d + c d' (N m)."""
    x, y, _ = pos["cam"]
    n = len(CAMSHAFT_SEGMENTS)
    J = CAMSHAFT_INERTIA / n
    parts, couplings = [], []
    z = 0.0
    previous = "cam_rot"
    J_prev = blank(GEARS["cam"])[1]
    for seg, cylinders, length in CAMSHAFT_SEGMENTS:
        z -= length
        parts.append(f'  <link name="{seg}">{inertial_xml(CAMSHAFT_MASS / n, J, ixx=0.05)}</link>\n'
                     f'  <joint name="{seg}_rot" type="continuous"><parent link="world"/><child '
                     f'link="{seg}"/><origin xyz="{x:.9g} {y:.9g} {z:g}"/><axis xyz="0 0 1"/>'
                     f'</joint>')
        k = camshaft_stiffness(length)
        J_eff = 1.0 / (1.0 / J + 1.0 / J_prev)
        c = 2 * CAMSHAFT_DAMPING_RATIO * np.sqrt(k * J_eff)
        name = f"torsion_{previous.replace('_rot', '')}_{seg.split('_')[1]}"
        couplings.append(
            f'  <em:contact name="{name}" joints="{previous} {seg}_rot" coefficients="1 -1" '
            f'sides="two" backlash="0" stiffness="{k:.6g}" damping="{c:.6g}"/>')
        previous, J_prev = f"{seg}_rot", J
    return "\n".join(parts), couplings
