"""The reference engine's laid-out gear train and camshaft (``spec.TRAIN``, ``spec.CAMSHAFT``,
laid out by ``engine_model.spec``) in the forms the parameter tables of docs/timing-train.md
and the valve-group test model use."""
from __future__ import annotations

import numpy as np

from engine_model.spec.train import blank as steel_blank

from .spec import CAMSHAFT, TRAIN


def centres() -> dict[str, np.ndarray]:
    """Gear centres (x, y, z) in m."""
    return {g.name: np.array(g.centre) for g in TRAIN.gears}


def speed_ratios() -> dict[str, float]:
    """Speed of each gear / crank speed, signed (the crank turns +z)."""
    crank = TRAIN.gear(TRAIN.drive.gear).speed
    return {g.name: g.speed / crank for g in TRAIN.gears}


def blank(name: str) -> tuple[float, float]:
    """Mass (kg) and polar inertia (kg m^2) of the gear's steel blank."""
    g = TRAIN.gear(name)
    return steel_blank(g.module, g.teeth, g.helix_angle, g.face_width, g.bore)


def bearing_mass(name: str) -> float:
    """Mass on a gear's bearing joints: its own, plus that of the gears on its shaft."""
    return TRAIN.gear(name).mass + sum(g.mass for g in TRAIN.gears if g.shaft_of == name)


def plane(name: str) -> int:
    return round(TRAIN.gear(name).centre[2] / TRAIN.plane_spacing) + 1


def hub_stiffness() -> float:
    """Torsional stiffness of idler 1's hub between its two gears (N m/rad)."""
    return next(g.shaft_stiffness for g in TRAIN.gears if g.shaft_of)


def segment_of(cylinder: int) -> str:
    """The rotation joint of the camshaft segment that carries the cylinder's lobes."""
    for seg in CAMSHAFT.segments:
        if cylinder in seg.cylinders:
            return f"{seg.name}_rot"
    raise KeyError(cylinder)
