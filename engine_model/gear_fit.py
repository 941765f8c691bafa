"""Does a gear layout fit together? Centre distances against the gear data, and tip circles.

For a mesh, the gear data imply the operating centre distance a_0 at which the teeth (with the
backlash the file gives) were designed to run: the zero-backlash distance of the profile
shifts. The frames of the model put the gears at a distance a. Then (ISO 21771:2007, involute
geometry; the exact relation, not its linearisation 2 sin(alpha_w) da):
    cos(alpha_w(a)) = (r_b1 + r_b2) / a                       operating pressure angle
    j(a) = j_0 + 2 (r_b1 + r_b2) (inv alpha_w(a) - inv alpha_w(a_0))
is the backlash along the line of action (the transverse normal backlash), j_0 the nominal
one, and the contact ratio at a follows from the tip circles. A layout is refused when the
base circles overlap (a <= r_b1 + r_b2), the contact ratio falls below 1, the backlash changes
by more than half its nominal value or becomes negative (interference), or when a is about a
thousand times a_0 (positions typed in millimetres). Gears in one plane that do not mesh must
keep their tip circles apart.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from .gears import GearPair, involute

MM_RATIO_BAND = (500.0, 2000.0)     # a / a_0 that says "millimetres" (nominally 1000)
MAX_BACKLASH_CHANGE = 0.5           # of the nominal backlash
# A deviation this small is the rounding of the positions, not a misfit: a coordinate
# written with 9 significant digits (tools that print %.9g) is off by <= 5e-10 of its value,
# four coordinates of a train up to 1 m across put a centre distance <= 2e-9 m off; 1e-8 m
# leaves a factor 5. The backlash change it would give, 2 sin(alpha_w) 1e-8 < 1e-8 m, is
# below 1e-4 of any timing gear's backlash (tens of um), so such a mesh keeps its nominal
# backlash bit for bit.
ROUNDING_DISTANCE = 1e-8            # m


@dataclass(frozen=True)
class MeshFit:
    """A mesh's fit: distances in m, angles in rad, backlash along the line of action in m."""
    distance: float                 # from the frames
    implied: float                  # from the gear data
    base_radii: float               # r_b1 + r_b2
    backlash_nominal: float
    backlash_operating: float | None    # None when the base circles overlap
    operating_pressure_angle: float | None
    contact_ratio: float | None

    @property
    def deviation(self) -> float:
        return self.distance - self.implied

    def problem(self) -> str | None:
        """What makes this layout impossible, in words with mm, or None."""
        mm = (f"the frames put the centres {self.distance * 1e3:.6g} mm apart, the gear data "
              f"imply {self.implied * 1e3:.6g} mm")
        ratio = self.distance / self.implied
        if MM_RATIO_BAND[0] <= ratio <= MM_RATIO_BAND[1]:
            return f"{mm}: the positions look like millimetres (URDF lengths are in m)"
        if self.operating_pressure_angle is None:
            return (f"{mm}, inside the sum of the base radii ({self.base_radii * 1e3:.6g} mm): "
                    f"the teeth cannot mesh")
        if self.contact_ratio is not None and self.contact_ratio < 1.0:
            return f"{mm}: the transverse contact ratio would be {self.contact_ratio:.4f} (< 1)"
        change = self.backlash_operating - self.backlash_nominal
        if self.backlash_operating < 0.0:
            return (f"{mm}: the teeth interfere (backlash {self.backlash_nominal * 1e6:.4g} um "
                    f"becomes {self.backlash_operating * 1e6:.4g} um)")
        if abs(change) > MAX_BACKLASH_CHANGE * self.backlash_nominal:
            return (f"{mm}: the backlash would change from {self.backlash_nominal * 1e6:.4g} to "
                    f"{self.backlash_operating * 1e6:.4g} um (more than half its value)")
        return None


def mesh_fit(pair: GearPair, distance: float, backlash: float) -> MeshFit:
    """The fit of ``pair`` (its own centre distance ignored: the implied one is the
    zero-backlash distance of its shifts) placed ``distance`` apart with nominal ``backlash``."""
    nominal = GearPair(pair.z1, pair.z2, pair.module, pair.pressure_angle_deg, pair.face_width,
                       pair.x1, pair.x2, pair.helix_angle_deg,
                       tip_diameter1=pair.tip_diameter1, tip_diameter2=pair.tip_diameter2)
    implied = nominal.operating_center_distance
    rb = nominal.base_radius1 + nominal.base_radius2
    if not distance > rb:
        return MeshFit(distance, implied, rb, backlash, None, None, None)
    alpha_w = math.acos(rb / distance)
    alpha_0 = nominal.operating_pressure_angle
    operating = backlash + 2.0 * rb * (involute(alpha_w) - involute(alpha_0))
    if abs(distance - implied) <= ROUNDING_DISTANCE:
        operating = backlash
    placed = GearPair(pair.z1, pair.z2, pair.module, pair.pressure_angle_deg, pair.face_width,
                      pair.x1, pair.x2, pair.helix_angle_deg, center_distance=distance,
                      tip_diameter1=pair.tip_diameter1, tip_diameter2=pair.tip_diameter2)
    reach = (math.sqrt(max(placed.tip_radius1 ** 2 - placed.base_radius1 ** 2, 0.0))
             + math.sqrt(max(placed.tip_radius2 ** 2 - placed.base_radius2 ** 2, 0.0)))
    path = reach - distance * math.sin(alpha_w)
    return MeshFit(distance, implied, rb, backlash, operating, alpha_w,
                   path / placed.transverse_base_pitch)


@dataclass(frozen=True)
class GearDisc:
    """Where a gear's teeth are: centre (m, world), axial extent along z (m), tip radius."""
    name: str
    centre: tuple[float, float]
    z_low: float
    z_high: float
    tip_radius: float


def tip_overlaps(discs: list[GearDisc], meshing: set[frozenset[str]]
                 ) -> list[tuple[str, str, float]]:
    """(gear, gear, overlap m) for gears that share a plane, do not mesh, and whose tip
    circles overlap; gears on one shaft (same centre) are compound, not overlapping."""
    out = []
    for i, a in enumerate(discs):
        for b in discs[i + 1:]:
            if frozenset((a.name, b.name)) in meshing:
                continue
            if min(a.z_high, b.z_high) <= max(a.z_low, b.z_low):
                continue            # different planes
            d = math.dist(a.centre, b.centre)
            if d < 1e-9:
                continue            # one shaft
            overlap = a.tip_radius + b.tip_radius - d
            if overlap > 0:
                out.append((a.name, b.name, overlap))
    return out
