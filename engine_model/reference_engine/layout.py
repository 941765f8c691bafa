"""General pieces for laying out a gear train: gear placement from the gear data and steel
blanks (the ISO/TR 10064-2 backlash and shaft torsion: ``engine_model.spec.design``). Nothing
here knows the reference engine.
"""
from __future__ import annotations

import math

import numpy as np

from engine_model.gears import GearPair
from engine_model.spec.design import backlash_iso_tr_10064, tube_torsional_stiffness

__all__ = ["place_gear", "disc_blank", "backlash_iso_tr_10064", "tube_torsional_stiffness"]


def place_gear(centre: np.ndarray, pair: GearPair, direction_deg: float,
               z: float | None = None) -> np.ndarray:
    """Centre (x, y, z) in m of gear 2 of ``pair`` meshing with gear 1 centred at ``centre``:
    at the pair's operating centre distance (``GearPair.operating_center_distance``: the
    zero-backlash distance of its profile shifts, or the distance it is given) in the
    direction ``direction_deg`` (deg from +x about +z) in gear 1's plane, or at the axial
    position ``z`` (m) when given."""
    phi = math.radians(direction_deg)
    dist = pair.operating_center_distance
    out = np.asarray(centre, float) + dist * np.array([math.cos(phi), math.sin(phi), 0.0])
    if z is not None:
        out[2] = z
    return out


def disc_blank(density: float, diameter: float, bore: float,
               width: float) -> tuple[float, float]:
    """Mass (kg) and polar inertia (kg m^2) of a solid disc of ``diameter`` and ``width``
    minus its ``bore``: m = rho pi/4 (d^2 - d_b^2) b, J = m (d^2 + d_b^2) / 8."""
    mass = density * 0.25 * np.pi * (diameter ** 2 - bore ** 2) * width
    return mass, mass * (diameter ** 2 + bore ** 2) / 8
