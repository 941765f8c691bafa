"""Each journal bearing's operating point at the nominal speed and the mean loads: what
``check`` prints (static eccentricity, attitude, Sommerfeld number, film stiffness).

The bearing load W is the force the rest of the train puts on the journal in the static
equilibrium of the mean loads, the one its film and dry contact carry there
(engine_model/equilibrium.py, journal_loads). The film's speed is the gear's nominal
speed. Then the closed forms of engine_model/physics/journal.py: eps and the attitude from
W(eps), the Sommerfeld number S = mu N L D / W (R / c)^2 and the linearised stiffness K_ij
(N/m) in the frame of the line of centres (r, t).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .equilibrium import journal_film, journal_loads
from .physics.journal import film_coefficients, sommerfeld, static_eccentricity
from .system import System


@dataclass(frozen=True)
class JournalOperatingPoint:
    """One journal at the nominal speed and the mean loads (SI units)."""
    name: str
    speed: float                  # rad/s, the film's (the gear's nominal speed)
    load: float                   # N, |W|
    eccentricity_ratio: float     # eps = e / c of the closed form (NaN: no film or no load)
    attitude: float               # rad, from the load line, in the sense of rotation
    sommerfeld: float
    stiffness: np.ndarray         # (2, 2) N/m, (r, t) frame

    def describe(self) -> str:
        if not np.isfinite(self.eccentricity_ratio):
            return (f"{self.name}: load {self.load:.6g} N at {self.speed:.6g} rad/s; no film "
                    f"operating point (no film, no load or no speed)")
        k = self.stiffness
        return (f"{self.name}: load {self.load:.6g} N at {self.speed:.6g} rad/s: static "
                f"eccentricity ratio {self.eccentricity_ratio:.4f}, attitude "
                f"{np.degrees(self.attitude):.2f} deg, Sommerfeld number {self.sommerfeld:.4g}, "
                f"film stiffness K_rr {k[0, 0]:.4g}, K_rt {k[0, 1]:.4g}, K_tr {k[1, 0]:.4g}, "
                f"K_tt {k[1, 1]:.4g} N/m")


def journal_operating_points(sys: System) -> list[JournalOperatingPoint]:
    """The operating point of every journal of ``sys`` (module docstring)."""
    if not sys.has_journals:
        return []
    loads = np.hypot(*journal_loads(sys).T)
    out = []
    for i, element in enumerate(sys.journal_element):
        load = float(loads[i])
        speed = float(sys.omega_nominal[sys.journal_rotation_dof[i]])
        film = journal_film(sys, i)
        name = sys.mesh_names[element]
        if film["viscosity"] == 0.0 or load == 0.0 or speed == 0.0:
            out.append(JournalOperatingPoint(name, speed, load, np.nan, np.nan, np.nan,
                                             np.full((2, 2), np.nan)))
            continue
        eps, attitude = static_eccentricity(load, speed, **film)
        stiffness, _ = film_coefficients(eps, speed, **film)
        out.append(JournalOperatingPoint(name, speed, load, eps, attitude,
                                         sommerfeld(load, speed, **film), stiffness))
    return out
