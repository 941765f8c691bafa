"""Design formulas the spec builder derives numbers with: the ISO/TR 10064-2 minimum backlash
and the torsional stiffness of a round tube."""
from __future__ import annotations

import math


def backlash_iso_tr_10064(centre_distance: float, module: float) -> float:
    """Minimum normal backlash for ferrous gears in a ferrous housing, ISO/TR 10064-2:
    j_bn,min = 2/3 (0.06 + 0.0005 a + 0.03 m_n) mm, a and m_n in mm. Returns m."""
    a, m = centre_distance * 1e3, module * 1e3
    return 2.0 / 3.0 * (0.06 + 0.0005 * a + 0.03 * m) * 1e-3


def tube_torsional_stiffness(shear_modulus: float, outer: float, inner: float,
                             length: float) -> float:
    """Torsional stiffness of a round tube: G pi (D^4 - d^4) / 32 / L (N m/rad; inner 0:
    a solid shaft)."""
    return shear_modulus * math.pi * (outer ** 4 - inner ** 4) / 32 / length
