"""The reference engine's gear train derived from its specification: gear centres, speed
ratios, blanks, bearing masses, shaft stiffnesses and the meshes' backlash."""
from __future__ import annotations

import numpy as np

from engine_model.gears import GearPair

from .layout import backlash_iso_tr_10064, disc_blank, place_gear, tube_torsional_stiffness
from .spec import (CAMSHAFT_DIAMETER, CAMSHAFT_SEGMENTS, COMPOUND, GEARS, IDLER1_HUB, LAYOUT,
                   MODULE, PLANE_Z, PRESSURE_ANGLE, SHEAR_MODULUS, STEEL_DENSITY, GearSpec)


def pitch_diameter(g: GearSpec) -> float:
    return g.teeth * MODULE


def blank(g: GearSpec) -> tuple[float, float]:
    """Mass (kg) and polar inertia (kg m^2) of the gear's steel blank: a solid disc of the
    pitch diameter and the face width, minus the bore."""
    return disc_blank(STEEL_DENSITY, pitch_diameter(g), g.bore, g.face_width)


def gear_pair(a: str, b: str) -> GearPair:
    """The pair of the gears ``a`` and ``b`` (common face width: the narrower one)."""
    ga, gb = GEARS[a], GEARS[b]
    return GearPair(z1=ga.teeth, z2=gb.teeth, module=MODULE, pressure_angle_deg=PRESSURE_ANGLE,
                    face_width=min(ga.face_width, gb.face_width), x1=ga.profile_shift,
                    x2=gb.profile_shift)


def centres() -> dict[str, np.ndarray]:
    """Gear centres (x, y, z) in m: the crank at the origin, then ``LAYOUT`` in order."""
    pos = {"crank": np.array([0.0, 0.0, PLANE_Z[1]])}
    for _, a, b, direction in LAYOUT:
        if a not in pos:
            pos[a] = pos[COMPOUND[a]].copy()
            pos[a][2] = PLANE_Z[GEARS[a].plane]
        pos[b] = place_gear(pos[a], gear_pair(a, b), direction, z=PLANE_Z[GEARS[b].plane])
    return pos


def speed_ratios() -> dict[str, float]:
    """Speed of each gear / crank speed, signed (the crank turns +z)."""
    ratio = {"crank": 1.0}
    for _, a, b, _ in LAYOUT:
        if a not in ratio:
            ratio[a] = ratio[COMPOUND[a]]
        ratio[b] = -ratio[a] * GEARS[a].teeth / GEARS[b].teeth
    return ratio


def mesh_records(pos) -> list[tuple[str, str, str, float, float]]:
    """(mesh name, gear a, gear b, centre distance m, ISO/TR 10064-2 backlash m) per mesh."""
    out = []
    for name, a, b, _ in LAYOUT:
        dist = float(np.linalg.norm(pos[a][:2] - pos[b][:2]))
        out.append((name, a, b, dist, backlash_iso_tr_10064(dist, MODULE)))
    return out


def bearing_mass(name: str) -> float:
    """Mass on a gear's bearing joints: its blank, plus the blank of a gear on its hub."""
    mass = blank(GEARS[name])[0]
    for rider, host in COMPOUND.items():
        if host == name:
            mass += blank(GEARS[rider])[0]
    return mass


def hub_stiffness() -> float:
    """Torsional stiffness of idler 1's hub between its two gears (N m/rad)."""
    h = IDLER1_HUB
    return tube_torsional_stiffness(SHEAR_MODULUS, h["outer"], h["inner"], h["length"])


def camshaft_stiffness(length: float) -> float:
    """Torsional stiffness of a camshaft piece of ``length`` (m), N m/rad."""
    return tube_torsional_stiffness(SHEAR_MODULUS, CAMSHAFT_DIAMETER, 0.0, length)


def segment_of(cylinder: int) -> str:
    """The rotation joint of the camshaft segment that carries the cylinder's lobes."""
    for seg, cylinders, _ in CAMSHAFT_SEGMENTS:
        if cylinder in cylinders:
            return f"{seg}_rot"
    raise KeyError(cylinder)
