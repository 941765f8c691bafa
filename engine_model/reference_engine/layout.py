"""General pieces for laying out a gear train: gear placement from the gear data, the
ISO/TR 10064-2 minimum backlash, steel blanks and shafts. Nothing here knows the reference
engine; ``geometry`` applies them to it.
"""
from __future__ import annotations

import math

import numpy as np

from engine_model.gears import GearPair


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


def backlash_iso_tr_10064(centre_distance: float, module: float) -> float:
    """Minimum normal backlash for ferrous gears in a ferrous housing, ISO/TR 10064-2:
    j_bn,min = 2/3 (0.06 + 0.0005 a + 0.03 m_n) mm, a and m_n in mm. Returns m."""
    a, m = centre_distance * 1e3, module * 1e3
    return 2.0 / 3.0 * (0.06 + 0.0005 * a + 0.03 * m) * 1e-3


def disc_blank(density: float, diameter: float, bore: float,
               width: float) -> tuple[float, float]:
    """Mass (kg) and polar inertia (kg m^2) of a solid disc of ``diameter`` and ``width``
    minus its ``bore``: m = rho pi/4 (d^2 - d_b^2) b, J = m (d^2 + d_b^2) / 8."""
    mass = density * 0.25 * np.pi * (diameter ** 2 - bore ** 2) * width
    return mass, mass * (diameter ** 2 + bore ** 2) / 8


def tube_torsional_stiffness(shear_modulus: float, outer: float, inner: float,
                             length: float) -> float:
    """Torsional stiffness of a round tube: G pi (D^4 - d^4) / 32 / L (N m/rad; inner 0:
    a solid shaft)."""
    return shear_modulus * np.pi * (outer ** 4 - inner ** 4) / 32 / length
