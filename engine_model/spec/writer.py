"""A laid-out train as URDF text that Pinocchio reads as it is, with our extension elements.

Each gear becomes a link with its inertia and ``<em:gear>``; a gear on its own bearings gets
two prismatic joints (x, y) with ``<em:bearing>`` and a continuous joint about z; a compound
gear hangs on its shaft's gear link by a fixed joint (or a revolute one with a torsional
``<em:spring>`` when the shaft has a stiffness). Numbers are written with ``repr`` so the file
reads back to the same doubles; comments say where each number came from.
"""
from __future__ import annotations

import math
import os
from pathlib import Path
from xml.sax.saxutils import quoteattr

from ..absorber import Absorber, pendulum_link, pivot_joint
from .remedies import half_link, half_mesh, scissor_joint
from .train import GearSpec, LoadSpec, MeshSpec, TrainSpec

NS = "urn:engine-model:gear-train:1"
LIMIT = '<limit lower="-0.01" upper="0.01" effort="1e9" velocity="1e3"/>'
SWING_LIMIT = 1.5      # rad, written as a pendulum joint's limits (the run does not enforce them)


def num(x: float) -> str:
    """Shortest text that reads back to the same double."""
    value = float(x)
    return "0" if value == 0 else repr(value)


def comment(text: str) -> str:
    return "<!-- " + text.replace("--", "- -") + " -->"


def rot_joint(g: GearSpec) -> str:
    return f"{g.name}_rot"


def write_urdf(spec: TrainSpec, source: str, tables_from: Path | None = None,
               tables_to: Path | None = None) -> str:
    """The URDF text of ``spec``; table paths written relative to ``tables_to`` (the folder
    the URDF goes to) when they were given relative to ``tables_from`` (the spec's folder)."""
    out = ['<?xml version="1.0"?>',
           comment(f"{spec.name}: built by 'engine-model build' from {source}; edit the spec, "
                   f"not this file. Units SI; angles in the spec in degrees."),
           f'<robot name={quoteattr(spec.name)} xmlns:em="{NS}">',
           '  <link name="world"/>']
    by_name = {g.name: g for g in spec.gears}
    for g in spec.gears:
        out += ["  " + line for line in _gear(g, by_name)]
    for m in spec.meshes:
        a, b = by_name[m.gear_a], by_name[m.gear_b]
        out.append("  " + comment(
            f"mesh {m.name}: operating centre distance {m.centre_distance * 1e3:.6f} mm from "
            f"z {a.teeth}/{b.teeth}, m {a.module * 1e3:g} mm, alpha {a.pressure_angle:g} deg, "
            f"x {a.profile_shift:g}/{b.profile_shift:g}; stiffness "
            f"{'ISO 6336-1 method B' if m.stiffness is None else 'given'}"))
        out.append("  " + _mesh(m, m.name, m.gear_a, m.gear_b))
        for g in (a, b):
            if g.scissor is not None:
                out += ["  " + line for line in _half_mesh(m, g)]
    for g in spec.gears:
        if g.shaft_of and g.shaft_stiffness is not None:
            out.append(f'  <em:spring joint="{g.name}_hub" stiffness="{num(g.shaft_stiffness)}" '
                       f'damping="{num(g.shaft_damping)}"/>')
        if g.scissor is not None:
            out += ["  " + line for line in scissor_spring(g)]
    for load in spec.loads:
        out += ["  " + line for line in _load(load, by_name, tables_from, tables_to)]
    if spec.drive is not None:
        d = spec.drive
        joint = _rot_of(by_name[d.gear], by_name)
        attrs = f'joint="{joint}" speed_rpm="{num(d.speed_rpm)}"'
        if d.file:
            attrs += f' file={quoteattr(_table(d.file, tables_from, tables_to))}'
        if d.scale != 1.0:
            attrs += f' scale="{num(d.scale)}"'
        if d.harmonics:
            terms = "".join(f'<em:harmonic order="{num(o)}" amplitude="{num(a)}" '
                            f'phase="{num(p)}"/>' for o, a, p in d.harmonics)
            out.append(f"  <em:drive {attrs}>{terms}</em:drive>")
        else:
            out.append(f"  <em:drive {attrs}/>")
        out.append("  " + comment("initial speeds: nominal, from the drive speed and the "
                                  "tooth ratios"))
        for g in spec.gears:
            if not g.shaft_of:
                out.append(f'  <em:initial joint="{rot_joint(g)}" velocity="{num(g.speed)}"/>')
    out.append("</robot>")
    return "\n".join(out) + "\n"


def _mesh(m: MeshSpec, name: str, gear_a: str, gear_b: str, flanks: str = "both") -> str:
    stiff = "iso6336" if m.stiffness is None else num(m.stiffness)
    damp = (f'damping="{num(m.damping)}"' if m.damping is not None
            else f'damping_ratio="{num(m.damping_ratio)}"')
    law = f' law="{m.law}"' if m.law != "thesis" else ""
    side = f' flanks="{flanks}"' if flanks != "both" else ""
    return (f'<em:mesh name={quoteattr(name)} gear_a="{gear_a}" gear_b="{gear_b}" '
            f'stiffness="{stiff}" {damp} backlash="{num(m.backlash)}" '
            f'line_of_action="auto"{law}{side}/>')


def _half_mesh(m: MeshSpec, g: GearSpec) -> list[str]:
    """The scissor half of gear g with m's partner: m's numbers, one flank only."""
    half = half_link(g.name)
    ends = (half, m.gear_b) if m.gear_a == g.name else (m.gear_a, half)
    return [half_mesh_comment(m, g), _mesh(m, half_mesh(m.name), *ends,
                                           flanks=g.scissor.half_flank)]


def half_mesh_comment(m: MeshSpec, g: GearSpec) -> str:
    sc = g.scissor
    loaded = ("the load presses it on this mesh" if sc.loaded_mesh in (None, m.name)
              else f"the load presses it on {sc.loaded_mesh}; here the half takes the load "
                   f"side")
    return comment(f"scissor half of {g.name} with the partner of {m.name}: touches on the "
                   f"{sc.half_flank} flank only; the main half's flank is {sc.main_flank} "
                   f"({loaded})")


def scissor_spring(g: GearSpec) -> list[str]:
    """The preloaded <em:spring> between g and its scissor half."""
    sc = g.scissor
    return [comment(f"scissor spring of {g.name}: preload {sc.preload:g} N m given, written "
                    f"with the sign that turns the half onto its {sc.half_flank} flank (tau = "
                    f"-(preload + k q)); static tooth force preload / r_b on either flank"),
            f'<em:spring joint="{scissor_joint(g.name)}" stiffness="{num(sc.stiffness)}" '
            f'damping="{num(sc.damping)}" preload="{num(sc.signed_preload)}"/>']


def scissor_half(g: GearSpec, parent: str, gear_el: str) -> list[str]:
    """The free half: a link on a continuous joint on the axis of g's link ``parent`` (in
    g's plane: the model is planar, the axial offset would change nothing), with g's tooth
    data ``gear_el``."""
    sc, half = g.scissor, half_link(g.name)
    d = g.pitch_diameter
    return [comment(f"scissor half of {g.name}: inertia {sc.inertia:g} kg m^2 given; mass "
                    f"{sc.mass:.6g} kg of a uniform disc of d = {d * 1e3:.4f} mm, bore "
                    f"{g.bore * 1e3:g} mm with that inertia (m = 8 J / (d^2 + bore^2))"),
            f'<link name="{half}"><inertial><origin xyz="0 0 0"/><mass value="{num(sc.mass)}"/>'
            f'<inertia ixx="{num(sc.inertia / 2)}" iyy="{num(sc.inertia / 2)}" '
            f'izz="{num(sc.inertia)}" ixy="0" ixz="0" iyz="0"/></inertial>',
            f"  {gear_el}</link>",
            f'<joint name="{scissor_joint(g.name)}" type="continuous"><parent link="{parent}"/>'
            f'<child link="{half}"/><origin xyz="0 0 0"/><axis xyz="0 0 1"/></joint>']


def journal_element(g: GearSpec, joint_x: str, joint_y: str) -> str:
    """<em:journal> of g's bearing joints (engine_model/journal_bearing.py)."""
    j = g.journal
    film = (f' viscosity="{num(j.viscosity)}" length="{num(j.length)}" '
            f'diameter="{num(j.diameter)}"' if j.law == "short_bearing" else "")
    return (f'<em:journal joints="{joint_x} {joint_y}" clearance="{num(j.clearance)}" '
            f'law="{j.law}"{film} contact_stiffness="{num(j.contact_stiffness)}" '
            f'contact_damping="{num(j.contact_damping)}"/>')


def _rot_of(g: GearSpec, by_name: dict[str, GearSpec]) -> str:
    """The joint that turns gear g: its own, or that of the gear whose shaft carries it."""
    while g.shaft_of:
        g = by_name[g.shaft_of]
    return rot_joint(g)


def _gear(g: GearSpec, by_name: dict[str, GearSpec]) -> list[str]:
    return _gear_bodies(g, by_name) + (_absorber(g) if g.absorber is not None else [])


def _absorber(g: GearSpec) -> list[str]:
    a = g.absorber
    return [comment(f"absorber on {g.name}: {a.count} centrifugal pendulums of {a.mass:g} kg, "
                    f"pivots on R = {a.pivot_radius * 1e3:g} mm, length L = "
                    f"{a.length * 1e3:g} mm: tuned order sqrt(m R L / (m L^2 + I)) = "
                    f"{a.tuned_order:.6g}; the bodies below, described by <em:absorber>"),
            *absorber_bodies(a), absorber_element(a)]


def absorber_bodies(a: Absorber) -> list[str]:
    """The pendulum links and revolute joints of an absorber on a gear link turning about
    its own +z axis (names: engine_model/absorber.py): pivot i at R (cos, sin)(2 pi (i-1)/n),
    its joint frame turned to point radially, the mass L out along that frame's x."""
    out = []
    for i in range(1, a.count + 1):
        angle = 2 * math.pi * (i - 1) / a.count
        c, s = (0.0 if abs(v) < 1e-15 else v for v in (math.cos(angle), math.sin(angle)))
        link = pendulum_link(a.gear, i)
        out += [f'<link name="{link}"><inertial><origin xyz="{num(a.length)} 0 0"/>'
                f'<mass value="{num(a.mass)}"/><inertia ixx="{num(a.inertia)}" '
                f'iyy="{num(a.inertia)}" izz="{num(a.inertia)}" ixy="0" ixz="0" iyz="0"/>'
                f'</inertial></link>',
                f'<joint name="{pivot_joint(a.gear, i)}" type="revolute"><parent '
                f'link="{a.gear}"/><child link="{link}"/><origin xyz="{num(a.pivot_radius * c)} '
                f'{num(a.pivot_radius * s)} 0" rpy="0 0 {num(angle)}"/><axis xyz="0 0 1"/>'
                f'<limit lower="{-SWING_LIMIT}" upper="{SWING_LIMIT}" effort="1e9" '
                f'velocity="1e4"/></joint>']
    return out


def absorber_element(a: Absorber) -> str:
    extra = "".join(f' {k}="{num(getattr(a, k))}"' for k in ("inertia", "damping")
                    if getattr(a, k))
    return (f'<em:absorber gear="{a.gear}" count="{a.count}" mass="{num(a.mass)}" '
            f'pivot_radius="{num(a.pivot_radius)}" length="{num(a.length)}"{extra}/>')


def _gear_bodies(g: GearSpec, by_name: dict[str, GearSpec]) -> list[str]:
    d = g.pitch_diameter
    rpm = g.speed * 60 / (2 * math.pi)
    where = (f"on the shaft of {g.shaft_of}" if g.shaft_of
             else f"centre ({g.centre[0]:.9g}, {g.centre[1]:.9g}) m")
    lines = [comment(f"{g.name}: z = {g.teeth}, m = {g.module * 1e3:g} mm, d = {d * 1e3:.4f} mm, "
                     f"b = {g.face_width * 1e3:g} mm; {where}, plane z = {g.centre[2]:g} m; "
                     f"{g.mass:.6g} kg, {g.inertia:.6g} kg m^2 ({g.mass_source}); "
                     f"nominal {rpm:.6g} rpm" + (f"; {g.note}" if g.note else ""))]
    gear_el = (f'<em:gear teeth="{g.teeth}" module="{num(g.module)}" '
               f'pressure_angle="{num(g.pressure_angle)}" face_width="{num(g.face_width)}"'
               + (f' helix_angle="{num(g.helix_angle)}"' if g.helix_angle else "")
               + (f' profile_shift="{num(g.profile_shift)}"' if g.profile_shift else "") + "/>")
    j = g.inertia
    lines.append(f'<link name="{g.name}"><inertial><origin xyz="0 0 0"/>'
                 f'<mass value="{num(g.mass)}"/><inertia ixx="{num(j / 2)}" iyy="{num(j / 2)}" '
                 f'izz="{num(j)}" ixy="0" ixz="0" iyz="0"/></inertial>')
    lines.append(f"  {gear_el}</link>")
    if g.scissor is not None:
        lines += scissor_half(g, g.name, gear_el)
    x, y, z = (num(c) for c in g.centre)
    if g.shaft_of:
        carrier = by_name[g.shaft_of]
        dz = num(g.centre[2] - carrier.centre[2])
        if g.shaft_stiffness is None:
            lines.append(f'<joint name="{g.name}_hub" type="fixed"><parent link="{carrier.name}"/>'
                         f'<child link="{g.name}"/><origin xyz="0 0 {dz}"/></joint>')
        else:
            lines.append(f'<joint name="{g.name}_hub" type="revolute"><parent '
                         f'link="{carrier.name}"/><child link="{g.name}"/><origin xyz="0 0 {dz}"/>'
                         f'<axis xyz="0 0 1"/><limit lower="-3.2" upper="3.2" effort="1e9" '
                         f'velocity="1e4"/></joint>')
        return lines
    if not g.bearings:
        lines.append(f'<joint name="{rot_joint(g)}" type="continuous"><parent link="world"/>'
                     f'<child link="{g.name}"/><origin xyz="{x} {y} {z}"/><axis xyz="0 0 1"/>'
                     f'</joint>')
        return lines
    bearing = (f'<em:bearing stiffness="{num(g.bearing_stiffness)}" '
               f'damping="{num(g.bearing_damping)}"/>' if g.journal is None else
               comment("in the journal below"))
    lines += [f'<link name="{g.name}_cx"/><link name="{g.name}_cy"/>',
              f'<joint name="{g.name}_x" type="prismatic"><parent link="world"/><child '
              f'link="{g.name}_cx"/><origin xyz="{x} {y} {z}"/><axis xyz="1 0 0"/>{LIMIT}',
              f"  {bearing}</joint>",
              f'<joint name="{g.name}_y" type="prismatic"><parent link="{g.name}_cx"/><child '
              f'link="{g.name}_cy"/><axis xyz="0 1 0"/>{LIMIT}',
              f"  {bearing}</joint>",
              f'<joint name="{rot_joint(g)}" type="continuous"><parent link="{g.name}_cy"/>'
              f'<child link="{g.name}"/><axis xyz="0 0 1"/></joint>']
    if g.journal is not None:
        j = g.journal
        lines += [comment(f"journal bearing of {g.name}: radial clearance {j.clearance * 1e6:g} "
                          f"um, {j.law} film, dry contact beyond it; all numbers given"),
                  journal_element(g, f"{g.name}_x", f"{g.name}_y")]
    return lines


def _table(file: str, tables_from: Path | None, tables_to: Path | None) -> str:
    if tables_from is None or tables_to is None or os.path.isabs(file):
        return file
    return Path(os.path.relpath(tables_from / file, tables_to)).as_posix()


def _load(load: LoadSpec, by_name, tables_from, tables_to) -> list[str]:
    joint = _rot_of(by_name[load.gear], by_name)
    sense = "against" if load.sign < 0 else "with"
    lines = [comment(f"load {load.name}: drawn torque {'positive' if load.drawn >= 0 else 'negative'}"
                     f" in the spec; applied {sense} the gear's positive rotation sense "
                     f"(sign {load.sign:+g})" + (f"; {load.note}" if load.note else ""))]
    name = quoteattr(load.name)
    if load.kind == "constant":
        lines.append(f'<em:load name={name} joint="{joint}" torque="{num(load.sign * load.drawn)}"/>')
    elif load.kind == "table":
        phase = f' phase="{num(load.phase)}"' if load.phase else ""
        lines.append(f'<em:load name={name} joint="{joint}" '
                     f'file={quoteattr(_table(load.file, tables_from, tables_to))}'
                     f' scale="{num(load.sign * load.scale)}"{phase}/>')
    else:
        terms = "".join(f'<em:harmonic order="{num(o)}" amplitude="{num(a)}" phase="{num(p)}"/>'
                        for o, a, p in load.harmonics)
        phase = f' phase="{num(load.phase)}"' if load.phase else ""
        lines.append(f'<em:load name={name} joint="{joint}" mean="{num(load.drawn)}" '
                     f'scale="{num(load.sign * load.scale)}"{phase}>{terms}</em:load>')
    return lines
