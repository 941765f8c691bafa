"""Periodic tables (torque or speed vs angle) read from CSV and their spline coefficients.

A table holds one period: the first row's angle starts it, the last row's angle ends it and
the last row repeats the first row's value. It is interpolated by a periodic cubic spline
(C2 across the period's end, as the thesis' ``interp1(.., mod(th, 2 pi), 'spline')`` meant to
be) whose piecewise coefficients are kept as flat arrays, so that a compiled loop can
evaluate it without Python objects.
"""
from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.interpolate import CubicSpline

from .errors import TableError
from .physics.tables import (periodic_spline_eval, periodic_spline_mean,  # noqa: F401
                             periodic_spline_slope)


@dataclass(frozen=True, eq=False)
class PeriodicTable:
    """One period of y(angle). ``knots`` in rad (n+1), ``coefficients`` (4, n) per interval,
    highest power first: y = c0 dx^3 + c1 dx^2 + c2 dx + c3, dx = angle - knots[i]."""

    path: str
    columns: tuple[str, str]
    angle_rad: np.ndarray
    values: np.ndarray
    knots: np.ndarray
    coefficients: np.ndarray

    @property
    def period(self) -> float:
        return float(self.knots[-1] - self.knots[0])

    @property
    def mean(self) -> float:
        """Mean of the spline over one period (exact integral of the cubic pieces)."""
        return periodic_spline_mean(self.knots, self.coefficients)

    def __call__(self, angle: np.ndarray | float) -> np.ndarray:
        return periodic_spline_eval(self.knots, self.coefficients, np.asarray(angle, float))

    def derivative(self, angle: np.ndarray | float) -> np.ndarray:
        return periodic_spline_slope(self.knots, self.coefficients, np.asarray(angle, float))


def read_periodic_table(path: Path, columns: tuple[str, str], shown: str,
                        line: int | None = None) -> PeriodicTable:
    """Read and check a CSV table with the header ``columns``; errors name ``shown``:row."""
    if not path.is_file():
        raise TableError(f"table file not found: '{shown}'", None, None)
    with open(path, newline="", encoding="utf-8") as handle:
        rows = [row for row in csv.reader(handle)]
    rows = [r for r in rows if r and not (len(r) == 1 and not r[0].strip())]
    if not rows:
        raise TableError("table is empty", shown, None)
    header = tuple(cell.strip() for cell in rows[0])
    if header != columns:
        raise TableError(f"wrong header: expected '{','.join(columns)}', got '{','.join(header)}'",
                         shown, 1)
    data: list[tuple[float, float]] = []
    for number, row in enumerate(rows[1:], start=2):
        if len(row) != 2:
            raise TableError(f"expected 2 columns, got {len(row)}", shown, number)
        try:
            a, y = float(row[0]), float(row[1])
        except ValueError:
            raise TableError(f"not a number: '{','.join(row)}'", shown, number) from None
        if not (math.isfinite(a) and math.isfinite(y)):
            raise TableError(f"non-finite value: '{','.join(row)}'", shown, number)
        if data and a <= data[-1][0]:
            raise TableError(f"angles must increase: {a:g} deg after {data[-1][0]:g} deg",
                             shown, number)
        data.append((a, y))
    if len(data) < 3:
        raise TableError(f"a periodic table needs at least 3 rows, got {len(data)}", shown, None)
    if data[-1][1] != data[0][1]:
        raise TableError(f"first and last rows must hold the same value (one closed period): "
                         f"{data[0][1]:g} vs {data[-1][1]:g}", shown, len(data) + 1)
    angle_deg = np.array([a for a, _ in data])
    values = np.array([y for _, y in data])
    return periodic_table_from_arrays(angle_deg, values, shown, columns)


def periodic_table_from_arrays(angle_deg: np.ndarray, values: np.ndarray, shown: str = "<array>",
                               columns: tuple[str, str] = ("angle_deg", "value")) -> PeriodicTable:
    angle = np.radians(np.asarray(angle_deg, float))
    values = np.asarray(values, float)
    spline = CubicSpline(angle, values, bc_type="periodic")
    coefficients = np.ascontiguousarray(spline.c)
    for array in (angle, values, coefficients):
        array.setflags(write=False)
    return PeriodicTable(shown, columns, angle, values, angle, coefficients)
