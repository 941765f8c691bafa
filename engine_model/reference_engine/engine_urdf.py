"""The URDF of an engine's timing train from its checked spec: gears on their bearings, the
compound shafts with their hubs, the meshes, a camshaft of torsional segments, its valve
groups and the loads, starting from the quasi-static equilibrium.

It takes the laid-out train (``engine_model.spec``'s TrainSpec, CamshaftSpec, ValvetrainSpec)
and imports nothing of the spec reader. Names: a gear's link is ``NAME_gear``; its joints
``J_x``, ``J_y``, ``J_rot`` with J its name, or for a gear that carries compound gears the
common beginning of their names (idler1a + idler1b: ``idler1``), the hub ``J_hub``; the
camshaft's segments turn on ``SEGMENT_rot``, coupled by ``torsion_PREVIOUS_SUFFIX`` (SUFFIX:
the segment's name after its first "_"); valve group ``cylC_KIND`` (``_valve``,
``_rocker``, ``_cam``, ``_seat``, ``_gas``). Numbers are written to the digits the reference
engine's file always had (docs/timing-train.md).
"""
from __future__ import annotations

import dataclasses
import math
import os
from pathlib import Path
from xml.sax.saxutils import quoteattr

import numpy as np
from scipy.interpolate import CubicSpline

from engine_model.loader import CAM_COLUMNS, LOAD_COLUMNS
from engine_model.paths import resolve_reference
from engine_model.spec.valves import valve_statics
from engine_model.spec.writer import absorber_bodies, absorber_element
from engine_model.tables import read_periodic_table

from .layout import disc_blank
from .statics import static_gear_positions

NS = "urn:engine-model:gear-train:1"
STEEL_DENSITY = 7850.0          # kg/m^3, the blank in a gear's comment
COUNT = {1: "one", 2: "two", 3: "three", 4: "four", 5: "five", 6: "six"}
FIRST_CYLINDER_Z = -0.12        # m, the cylinder nearest the gear train (drawing, frames)
VALVE_OFFSET = 0.035            # m, the valve kinds either side of the camshaft (drawing)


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


def table_lift(angle_rad, lift, cam_deg):
    """Cam lift (m) and slope (m/rad) at ``cam_deg`` from a lift table's periodic spline."""
    spline = CubicSpline(angle_rad, lift, bc_type="periodic")
    th = np.mod(np.radians(cam_deg), 2 * np.pi)
    return spline(th), spline(th, 1)


def shaft_joint(gear, gears) -> str:
    """The joint prefix of a gear on its own bearings (see the module's docstring)."""
    riders = [g.name for g in gears if g.shaft_of == gear.name]
    if not riders:
        return gear.name
    prefix = os.path.commonprefix([gear.name] + riders).rstrip("_")
    return prefix or gear.name


def lobe_phase(firing_deg: float, lobe_centre_deg: float) -> float:
    """cam_phase (deg) of a group: the lift tables have their nose at 180 deg of cam angle;
    a cylinder's lobe nose is at (its firing angle + the lobe centre) / 2 of cam angle."""
    return float(np.mod((firing_deg + lobe_centre_deg) / 2 - 180.0, 360.0))


def engine_text(spec, meshes, camshaft, valvetrain, firing_angle, source: Path,
                note: str = "") -> str:
    """The model file of the checked spec: ``meshes`` in the order to write them,
    ``firing_angle`` {cylinder: crank deg}, tables read relative to the spec file ``source``
    (inside its folder tree, as the loader reads them; the URDF goes beside it), ``note``
    the header comment."""
    parts = Parts(spec, meshes, camshaft, valvetrain, firing_angle, source, note)
    return parts.text(static_gear_positions(parts.text({}, statics=True)))


class Parts:
    """The pieces of one model file, written as the draft for the statics or in full."""

    def __init__(self, spec, meshes, camshaft, valvetrain, firing_angle, source, note):
        self.spec, self.meshes, self.cam, self.vt = spec, meshes, camshaft, valvetrain
        self.note = note or f"{spec.name}: built from its train spec {spec.path}"
        self.firing, self.source = firing_angle, Path(source)
        self.by = {g.name: g for g in spec.gears}
        self.joint = {g.name: shaft_joint(g, spec.gears) for g in spec.gears
                      if not g.shaft_of}
        self.rpm = spec.drive.speed_rpm

    def table(self, file: str, columns):
        reference = file.replace("{rpm}", f"{self.rpm:g}")
        path = resolve_reference(reference, self.source, None, "table")
        return read_periodic_table(path, columns, os.path.normpath(self.source.parent / reference))

    def rot(self, name: str) -> str:
        g = self.by[name]
        return f"{self.joint[g.shaft_of or name]}_rot"

    def text(self, positions: dict[str, float], statics: bool = False) -> str:
        s = self.spec
        out = ['<?xml version="1.0"?>', "<!-- " + self.note.replace("--", "- -") + " -->",
               f'<robot name="{s.name}" xmlns:em="{NS}">', '  <link name="world"/>']
        out += [self.gear(g) + ("" if statics else self.absorber(g)) for g in s.gears]
        bodies, couplings = self.camshaft()
        n = len(self.cam.segments)
        out.append(f"  <!-- camshaft: {COUNT.get(n, n)} segments on absolute rotations, coupled "
                   f"in torsion -->")
        out.append(bodies)
        start = {f"{seg.name}_rot": float(np.degrees(positions.get(f"{seg.name}_rot", 0.0)))
                 for seg in self.cam.segments}
        vbodies, elements, initial = ([], [], []) if statics else self.valves(start)
        out.append("  <!-- valvetrain: per group a valve (bridge, 2 valves, 1/3 springs) on the "
                   "world and a rocker\n       (reduced to the valve side) on the valve; "
                   "coordinates are valve lift -->")
        out += vbodies
        out.append("  <!-- meshes: ISO 6336-1 stiffness, damping ratio, ISO/TR 10064-2 minimum "
                   "backlash -->")
        for m in self.meshes:
            stiff = "iso6336" if m.stiffness is None else f"{m.stiffness:.6g}"
            damp = (f'damping="{m.damping:.6g}"' if m.damping is not None
                    else f'damping_ratio="{m.damping_ratio:g}"')
            law = f' law="{m.law}"' if m.law != "thesis" else ""
            out.append(f'  <em:mesh name={quoteattr(m.name)} gear_a="{m.gear_a}_gear" '
                       f'gear_b="{m.gear_b}_gear" stiffness="{stiff}" {damp} '
                       f'backlash="{m.backlash:.6g}" line_of_action="auto"{law}/>')
        for g in s.gears:
            if g.shaft_of and g.shaft_stiffness is not None:
                out.append(f'  <em:spring joint="{self.joint[g.shaft_of]}_hub" '
                           f'stiffness="{g.shaft_stiffness:.6g}" '
                           f'damping="{g.shaft_damping:.6g}"/>')
        out += couplings
        out += elements
        out.append("  <!-- loads; a load's sign along its joint is its scale: loads oppose the "
                   "rotation -->")
        out += [self.load(load, statics) for load in s.loads]
        sense = -math.copysign(1.0, self.by[self.cam.gear].speed)
        for seg in self.cam.segments:
            out.append(f'  <em:load name="{seg.name}_friction" joint="{seg.name}_rot" '
                       f'torque="{sense * self.cam.friction / len(self.cam.segments):.9g}"/>')
        d = s.drive
        drive_file = "" if statics or not d.file else f' file="{d.file}"'
        out.append(f'  <em:drive joint="{self.rot(d.gear)}" speed_rpm="{d.speed_rpm:g}"'
                   f'{drive_file}/>')
        velocity = {self.rot(g.name): g.speed for g in s.gears if not g.shaft_of}
        cam_speed = self.by[self.cam.gear].speed
        velocity.update({f"{seg.name}_rot": cam_speed for seg in self.cam.segments})
        out.append("  <!-- initial state: nominal speeds; the gear train at its quasi-static "
                   "equilibrium at t = 0 (static_gear_positions), the valves at theirs -->")
        for joint in list(positions) + [j for j in velocity if j not in positions]:
            attrs = []
            if joint in positions:
                attrs.append(f'position="{positions[joint]:.9g}"')
            if joint in velocity:
                attrs.append(f'velocity="{velocity[joint]:.12g}"')
            out.append(f'  <em:initial joint="{joint}" {" ".join(attrs)}/>')
        out += initial
        out.append("</robot>")
        return "\n".join(out) + "\n"

    def gear(self, g) -> str:
        """A gear's link on its x, y bearing joints and its rotation (a compound gear: on its
        carrier's hub joint)."""
        mass, inertia = disc_blank(STEEL_DENSITY, g.pitch_diameter, g.bore, g.face_width)
        link = f"{g.name}_gear"
        added = g.inertia - inertia
        gear = (f'<em:gear teeth="{g.teeth}" module="{g.module}" '
                f'pressure_angle="{g.pressure_angle:g}" face_width="{g.face_width:g}"/>')
        lines = [f"  <!-- {g.name}: z = {g.teeth}, d = {g.pitch_diameter * 1e3:.1f} mm, b = "
                 f"{g.face_width * 1e3:.0f} mm, bore {g.bore * 1e3:.0f} mm: blank {mass:.4g} kg, "
                 f"{inertia:.4g} kg m^2; {g.note} {added:g} kg m^2 -->"]
        body = f'  <link name="{link}">{inertial_xml(g.mass, g.inertia)}\n    {gear}</link>'
        if g.shaft_of:
            dz = g.centre[2] - self.by[g.shaft_of].centre[2]
            lines.append(body)
            lines.append(f'  <joint name="{self.joint[g.shaft_of]}_hub" type="revolute"><parent '
                         f'link="{g.shaft_of}_gear"/><child link="{link}"/><origin xyz="0 0 '
                         f'{dz:g}"/><axis xyz="0 0 1"/><limit lower="-3.2" upper="3.2" '
                         f'effort="1e9" velocity="1e4"/></joint>')
            return "\n".join(lines)
        j = self.joint[g.name]
        k, c = g.bearing_stiffness, g.bearing_damping
        x, y, z = g.centre
        bearing = f'<em:bearing stiffness="{k:g}" damping="{c:.6g}"/>'
        lines += [
            f'  <link name="{j}_cx"/><link name="{j}_cy"/>', body,
            f'  <joint name="{j}_x" type="prismatic"><parent link="world"/><child '
            f'link="{j}_cx"/><origin xyz="{x:.9g} {y:.9g} {z:g}"/><axis xyz="1 0 0"/>'
            f'{limit_xml()}\n    {bearing}</joint>',
            f'  <joint name="{j}_y" type="prismatic"><parent link="{j}_cx"/><child '
            f'link="{j}_cy"/><axis xyz="0 1 0"/>{limit_xml()}\n    {bearing}</joint>',
            f'  <joint name="{j}_rot" type="continuous"><parent link="{j}_cy"/><child '
            f'link="{link}"/><axis xyz="0 0 1"/></joint>']
        return "\n".join(lines)

    def absorber(self, g) -> str:
        """The pendulum bodies and <em:absorber> of a gear's ``absorber`` key (the spec
        writer's, on this writer's gear link), or ""."""
        if g.absorber is None:
            return ""
        a = dataclasses.replace(g.absorber, gear=f"{g.name}_gear")
        return "".join(f"\n  {line}" for line in [
            f"<!-- absorber on {g.name}: tuned order {a.tuned_order:.6g} -->",
            *absorber_bodies(a), absorber_element(a)])

    def camshaft(self) -> tuple[str, list[str]]:
        """Segments on absolute rotations about the cam gear's axis, from z = 0 backwards,
        and the torsion elements between the gear and the segments: two-sided linear
        contacts d = theta_a - theta_b (rad), F = k d + c d' (N m)."""
        cam = self.cam
        x, y, _ = self.by[cam.gear].centre
        n = len(cam.segments)
        J = cam.inertia / n
        parts, couplings = [], []
        z = 0.0
        previous, J_prev = self.rot(cam.gear), self.by[cam.gear].inertia
        for seg in cam.segments:
            z -= seg.length
            parts.append(f'  <link name="{seg.name}">{inertial_xml(cam.mass / n, J, ixx=0.05)}'
                         f'</link>\n  <joint name="{seg.name}_rot" type="continuous"><parent '
                         f'link="world"/><child link="{seg.name}"/><origin xyz="{x:.9g} {y:.9g} '
                         f'{z:g}"/><axis xyz="0 0 1"/></joint>')
            c = 2 * cam.damping_ratio * np.sqrt(seg.stiffness * (1.0 / (1.0 / J + 1.0 / J_prev)))
            suffix = seg.name.split("_", 1)[-1]
            couplings.append(
                f'  <em:contact name="torsion_{previous.replace("_rot", "")}_{suffix}" '
                f'joints="{previous} {seg.name}_rot" coefficients="1 -1" sides="two" '
                f'backlash="0" stiffness="{seg.stiffness:.6g}" damping="{c:.6g}"/>')
            previous, J_prev = f"{seg.name}_rot", J
        return "\n".join(parts), couplings

    def valves(self, cam_angle_deg: dict[str, float]):
        """Links, joints, springs, contacts, loads and static initial states of the valve
        groups: every cylinder a segment carries, every valve kind."""
        segment = {cyl: f"{seg.name}_rot" for seg in self.cam.segments for cyl in seg.cylinders}
        lifts = {kind: self.table(f, CAM_COLUMNS) for kind, f in self.vt.lift_tables.items()}
        x0, y0, _ = self.by[self.cam.gear].centre
        last = max(segment)
        omega_cam = self.by[self.cam.gear].speed
        bodies, elements, initial = [], [], []
        for cyl in sorted(segment):
            for i, (kind, g) in enumerate(self.vt.groups.items()):
                phase = lobe_phase(self.firing[cyl], g.lobe.centre_deg)
                lift = table_lift(lifts[kind].angle_rad, lifts[kind].values,
                                  cam_angle_deg[segment[cyl]] - phase)
                b, e, s = valve_group(f"cyl{cyl}_{kind}", g, segment[cyl], phase,
                                      self.vt.lift_tables[kind],
                                      (x0 + VALVE_OFFSET * (2 * i - 1), y0 - 0.10,
                                       FIRST_CYLINDER_Z - (last - cyl) * self.vt.cylinder_pitch),
                                      lift, omega_cam, self.vt.gas_tables.get(kind),
                                      self.firing[cyl] / 2)
                bodies.append(b)
                elements += e
                initial += s
        return bodies, elements, initial

    def load(self, load, statics: bool) -> str:
        joint, sign, name = self.rot(load.gear), load.sign, quoteattr(load.name)
        if load.kind == "constant" or (statics and load.kind == "table"):
            drawn = (self.table(load.file, LOAD_COLUMNS).mean * load.scale
                     if load.kind == "table" else load.drawn)
            return f'  <em:load name={name} joint="{joint}" torque="{sign * drawn:.9g}"/>'
        phase = f' phase="{load.phase:g}"' if load.phase else ""
        if load.kind == "table":
            return (f'  <em:load name={name} joint="{joint}" file="{load.file}" '
                    f'scale="{sign * load.scale:g}"{phase}/>')
        if statics:
            return (f'  <em:load name={name} joint="{joint}" '
                    f'torque="{sign * load.scale * load.drawn:.9g}"/>')
        terms = "".join(f'<em:harmonic order="{o:g}" amplitude="{a:g}" phase="{p:g}"/>'
                        for o, a, p in load.harmonics)
        return (f'  <em:load name={name} joint="{joint}" mean="{load.drawn:g}" '
                f'scale="{sign * load.scale:g}"{phase}>{terms}</em:load>')


def valve_group(name, g, cam_joint, phase, lift_file, origin, lift, omega_cam,
                gas_file=None, gas_phase=0.0, preload_scale=1.0):
    """One valve group: (bodies text, elements, initial states). The valve on the world at
    ``origin``, the rocker on the valve; cam contact on ``cam_joint`` reading ``lift_file``
    at ``phase`` (deg); the static state at the cam ``lift`` = (m, m/rad) where the run
    starts, moving with the cam at ``omega_cam`` (rad/s); the valve springs (preload, rate)
    scaled by ``preload_scale``. The exhaust gas force (``gas_file``) at ``gas_phase``."""
    mv, mr = g.moving_mass, g.rocker_mass
    x, y, z = origin
    bodies = (
        f'  <link name="{name}_valve">{inertial_xml(mv, 1e-4, ixx=1e-4)}</link>\n'
        f'  <link name="{name}_rocker">{inertial_xml(mr, 1e-4, ixx=1e-4)}</link>\n'
        f'  <joint name="{name}_valve" type="prismatic"><parent link="world"/><child '
        f'link="{name}_valve"/><origin xyz="{x:.6g} {y:.6g} {z:.6g}"/>'
        f'<axis xyz="0 -1 0"/>{limit_xml()}</joint>\n'
        f'  <joint name="{name}_rocker" type="prismatic"><parent link="{name}_valve"/>'
        f'<child link="{name}_rocker"/><origin xyz="0 0.05 0"/><axis xyz="0 -1 0"/>'
        f'{limit_xml()}</joint>')
    kc, kl, kseat = g.reduced_cam_stiffness, g.link_stiffness, g.seat_stiffness
    c_cam = 2 * g.contact_damping_ratio * np.sqrt(kc * mr)
    c_link = 2 * g.link_damping_ratio * np.sqrt(kl * mr * mv / (mr + mv))
    c_seat = 2 * g.seat_damping_ratio * np.sqrt(kseat * mv)
    elements = [
        f'  <em:spring joint="{name}_valve" stiffness="{g.rate * preload_scale:.6g}" '
        f'damping="{g.stem_damping:g}" preload="{g.preload * preload_scale:.6g}"/>',
        f'  <em:spring joint="{name}_rocker" stiffness="{kl:.6g}" damping="{c_link:.6g}" '
        f'preload="{g.adjuster_force:g}"/>',
        f'  <em:contact name="{name}_cam" joints="{name}_valve {name}_rocker" '
        f'coefficients="-1 -1" cam_joint="{cam_joint}" cam_file="{lift_file}" '
        f'cam_phase="{phase:g}" cam_scale="{g.rocker_ratio:g}" stiffness="{kc:.6g}" '
        f'damping="{c_cam:.6g}"/>',
        f'  <em:contact name="{name}_seat" joints="{name}_valve" coefficients="-1" '
        f'stiffness="{kseat:.6g}" damping="{c_seat:.6g}"/>']
    if gas_file:
        elements.append(f'  <em:load name="{name}_gas" joint="{name}_valve" '
                        f'angle_joint="{cam_joint}" file="{gas_file}" phase="{gas_phase:g}"/>')
    cam_lift, slope = lift
    y, r = valve_statics(g, float(cam_lift), preload_scale)
    v = g.rocker_ratio * float(slope) * omega_cam
    v = 0.0 if abs(v) < 1e-9 else v
    initial = [f'  <em:initial joint="{name}_valve" position="{y:.9g}" velocity="{v:.9g}"/>',
               f'  <em:initial joint="{name}_rocker" position="{r:.9g}"/>']
    return bodies, elements, initial
