"""How the reader turns table references into tables: ``{rpm}`` templates read for another
speed (``SpeedTables``, stored in each description so that ``with_speed`` needs no reader),
and a drive's harmonics sampled into the periodic table a drive reads."""
from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .errors import ModelError
from .paths import resolve_reference
from .tables import MAX_INTERVALS, PeriodicTable, periodic_table_from_arrays, read_periodic_table

LOAD_COLUMNS = ("angle_deg", "torque_Nm")
DRIVE_COLUMNS = ("angle_deg", "speed_rad_s")


# Drive harmonics become a periodic table sampled on N even intervals of the period P: a
# periodic cubic spline follows f within (5/384) h^4 max|f^(4)| (Hall & Meyer 1976, the
# bound of the complete spline; a periodic grid has no ends), h = P/N, and for
# sum a_r cos(k_r theta - phi_r) max|f^(4)| <= k_max^4 sum|a_r|; so the error relative to
# sum|a_r| is (5/384) (k_max P / N)^4 <= 1e-9 for N >= k_max P (5/384 / 1e-9)^(1/4)
# = 60.07 k_max P (377 k_max per revolution). The slope (the drive's acceleration) is then
# within (1/24) h^3 max|f^(4)|, 2e-7 of sum a_r k_r.
DRIVE_HARMONIC_ERROR = 1e-9
MAX_SUBDIVISION = 8          # orders are multiples of 1/8 revolution (half orders: 4-stroke)


def harmonic_drive_table(terms, shown: str) -> PeriodicTable:
    """The drive's speed fluctuation sum a cos(k theta - phi) (rad/s; orders k per
    revolution of the drive joint) as the periodic table a drive reads."""
    orders = np.array([h.order for h in terms], float)
    turns = next((n for n in range(1, MAX_SUBDIVISION + 1)
                  if np.all(np.abs(orders * n - np.round(orders * n)) <= 1e-9 * n)), None)
    if turns is None:
        raise ValueError(f"harmonic orders must be multiples of 1/{MAX_SUBDIVISION} per "
                         f"revolution, got {', '.join(f'{k:g}' for k in orders)}")
    period = 2 * np.pi * turns
    n = int(np.ceil(orders.max() * period * (5 / 384 / DRIVE_HARMONIC_ERROR) ** 0.25))
    if n > MAX_INTERVALS:
        raise ValueError(f"order {orders.max():g} needs {n} table intervals (at most "
                         f"{MAX_INTERVALS})")
    theta = np.linspace(0.0, period, n + 1)
    speed = sum(h.amplitude * np.cos(h.order * theta - h.phase_rad) for h in terms)
    speed[-1] = speed[0]
    return periodic_table_from_arrays(np.degrees(theta), speed, shown, DRIVE_COLUMNS)


def rpm_text(rpm: float) -> str:
    """How a speed appears in a table file name: whole rpm."""
    return str(int(round(rpm)))


@dataclass(frozen=True)
class SpeedTables:
    """Reads a model's ``{rpm}`` tables for another speed; the reader stores one in each
    description it makes (``GearTrain.speed_tables``), so ``with_speed`` needs no reader."""
    model_path: str
    allow_outside: bool

    def __call__(self, template: str, rpm: float, kind: str) -> tuple[str, PeriodicTable, str]:
        """(the path as the file gives it, the table, its sha256) for ``rpm``."""
        path = Path(self.model_path)
        reference = template.replace("{rpm}", rpm_text(rpm))
        real = resolve_reference(reference, path, None, f"{kind} table", self.allow_outside)
        if not real.is_file():
            speeds = self.speeds(template, kind)
            have = (f" (tables exist for {', '.join(str(x) for x in speeds)} rpm)"
                    if speeds else "")
            raise ModelError(f"no {kind} table for {rpm_text(rpm)} rpm: '{reference}' not "
                             f"found{have}", self.model_path)
        columns = DRIVE_COLUMNS if kind == "drive" else LOAD_COLUMNS
        table = read_periodic_table(real, columns, os.path.normpath(path.parent / reference))
        return reference, table, table.sha256

    def speeds(self, template: str, kind: str) -> list[int]:
        """The speeds (rpm, ascending) that ``template``'s files exist for."""
        real = resolve_reference(template.replace("{rpm}", "0"), Path(self.model_path), None,
                                 f"{kind} table", self.allow_outside)
        head, _, tail = Path(template).name.partition("{rpm}")
        found = sorted(real.parent.glob(head + "*" + tail)) if real.parent.is_dir() else []
        return sorted(int(m) for f in found
                      if (m := f.name[len(head):len(f.name) - len(tail)]).isdigit())
