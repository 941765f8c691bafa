"""The reference engine's model file, urdf/timing_train_i6.urdf, as text."""
from __future__ import annotations

import numpy as np

from .geometry import blank, centres, check_layout, hub_stiffness, mesh_records, speed_ratios
from .spec import (CAMSHAFT_FRICTION, CAMSHAFT_SEGMENTS, COMPOUND, COMPRESSOR, DRIVE_TABLE,
                   GEARS, HUB_DAMPING_RATIO, LOAD_TABLES, MESH_DAMPING_RATIO, NS,
                   REFERENCE_RPM, STEERING)
from .statics import static_gear_positions
from .tables import coolant_table, fip_table
from .urdf_parts import camshaft_xml, gear_xml
from .valvetrain_urdf import valvetrain_xml


def urdf_text(preload_scale: float = 1.0) -> str:
    """The model file. The gear joints start at their quasi-static equilibrium under the
    mean loads, computed on a draft of the file (``static_gear_positions``)."""
    positions = static_gear_positions(model_text(preload_scale, {}, statics=True))
    return model_text(preload_scale, positions)


def model_text(preload_scale: float, positions: dict[str, float],
               statics: bool = False) -> str:
    """The model text; ``statics``: the draft for the quasi-static equilibrium, without the
    valvetrain and with every load at its mean (constant torques)."""
    pos = centres()
    problems = check_layout(pos)
    if problems:
        raise ValueError("layout: " + "; ".join(problems))
    ratio = speed_ratios()
    omega = REFERENCE_RPM * np.pi / 30
    out = ['<?xml version="1.0"?>',
           "<!-- The open reference engine's timing gear train: a 12.7 l inline-six, firing "
           "order 1-5-3-6-2-4,\n     ten spur gears in two planes, camshaft with 12 valve groups,"
           " FIP, air compressor, coolant and\n     power-steering pumps. Written by "
           "tools/make_timing_train.py; every number: docs/timing-train.md. -->",
           f'<robot name="timing_train_i6" xmlns:em="{NS}">', '  <link name="world"/>']
    for name in GEARS:
        out.append(gear_xml(name, pos))
    cam_bodies, couplings = camshaft_xml(pos)
    out.append("  <!-- camshaft: three segments on absolute rotations, coupled in torsion -->")
    out.append(cam_bodies)
    start = {f"{seg}_rot": float(np.degrees(positions.get(f"{seg}_rot", 0.0)))
             for seg, _, _ in CAMSHAFT_SEGMENTS}
    bodies, elements, initial = valvetrain_xml(pos, preload_scale, cam_angle_deg=start)
    if statics:
        bodies, elements, initial = [], [], []
    out.append("  <!-- valvetrain: per group a valve (bridge, 2 valves, 1/3 springs) on the "
               "world and a rocker\n       (reduced to the valve side) on the valve; "
               "coordinates are valve lift -->")
    out += bodies
    out.append("  <!-- meshes: ISO 6336-1 stiffness, damping ratio, ISO/TR 10064-2 minimum "
               "backlash -->")
    for name, a, b, dist, backlash in mesh_records(pos):
        out.append(f'  <em:mesh name="{name}" gear_a="{a}_gear" gear_b="{b}_gear" '
                   f'stiffness="iso6336" damping_ratio="{MESH_DAMPING_RATIO:g}" '
                   f'backlash="{backlash:.6g}" line_of_action="auto"/>')
    k_hub = hub_stiffness()
    J1b = blank(GEARS["idler1b"])[1]
    J1a = blank(GEARS["idler1a"])[1]
    c_hub = 2 * HUB_DAMPING_RATIO * np.sqrt(k_hub / (1 / J1a + 1 / J1b))
    out.append(f'  <em:spring joint="idler1_hub" stiffness="{k_hub:.6g}" damping="{c_hub:.6g}"/>')
    out += couplings
    out += elements
    out.append("  <!-- loads; a load's sign along its joint is its scale: loads oppose the "
               "rotation -->")
    sign = {n: (-1 if r > 0 else 1) for n, r in ratio.items()}
    if statics:
        a, T = fip_table(REFERENCE_RPM)
        _, Tc = coolant_table(REFERENCE_RPM)
        means = dict(fip=np.trapezoid(T, a) / 90.0, coolant=Tc[:-1].mean(),
                     compressor=COMPRESSOR["mean"], steering=STEERING["mean"])
        for name, mean in means.items():
            out.append(f'  <em:load name="{name}" joint="{name}_rot" '
                       f'torque="{sign[name] * mean:.9g}"/>')
    else:
        for name in ("fip", "coolant"):
            out.append(f'  <em:load name="{name}" joint="{name}_rot" file="{LOAD_TABLES[name]}" '
                       f'scale="{sign[name]}"/>')
        for name, data in (("compressor", COMPRESSOR), ("steering", STEERING)):
            terms = "".join(f'<em:harmonic order="{o}" amplitude="{a:g}" phase="{p:g}"/>'
                            for o, a, p in data["harmonics"])
            out.append(f'  <em:load name="{name}" joint="{name}_rot" mean="{data["mean"]:g}" '
                       f'scale="{sign[name]}">{terms}</em:load>')
    for seg, _, _ in CAMSHAFT_SEGMENTS:
        out.append(f'  <em:load name="{seg}_friction" joint="{seg}_rot" '
                   f'torque="{-CAMSHAFT_FRICTION / len(CAMSHAFT_SEGMENTS):.9g}"/>')
    drive_file = "" if statics else f' file="{DRIVE_TABLE}"'
    out.append(f'  <em:drive joint="crank_rot" speed_rpm="{REFERENCE_RPM}"{drive_file}/>')
    velocity = {f"{'idler1' if n == 'idler1a' else n}_rot": ratio[n] * omega
                for n in GEARS if n not in COMPOUND}
    velocity.update({f"{seg}_rot": ratio["cam"] * omega for seg, _, _ in CAMSHAFT_SEGMENTS})
    out.append("  <!-- initial state: nominal speeds; the gear train at its quasi-static "
               "equilibrium at t = 0 (static_gear_positions), the valves at theirs -->")
    for joint in list(positions) + [j for j in velocity if j not in positions]:
        parts = []
        if joint in positions:
            parts.append(f'position="{positions[joint]:.9g}"')
        if joint in velocity:
            parts.append(f'velocity="{velocity[joint]:.12g}"')
        out.append(f'  <em:initial joint="{joint}" {" ".join(parts)}/>')
    out += initial
    out.append("</robot>")
    return "\n".join(out) + "\n"
