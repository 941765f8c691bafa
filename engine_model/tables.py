"""Periodic tables (torque or speed vs angle) read from CSV and their spline coefficients.

A table holds one period: the first row's angle starts it, the last row's angle ends it and
the last row repeats the first row's value. It is interpolated by a periodic cubic spline
(C2 across the period's end, as the thesis' ``interp1(.., mod(th, 2 pi), 'spline')`` meant to
be) whose piecewise coefficients are kept as flat arrays, so that a compiled loop can
evaluate it without Python objects.
"""
from __future__ import annotations

import codecs
import csv
import dataclasses
import hashlib
import io
import math
import warnings
from array import array
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.interpolate import CubicSpline

from .errors import ModelWarning, TableError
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
    sha256: str = ""                 # of the file's bytes, as read ("" if not from a file)

    @property
    def period(self) -> float:
        return float(self.knots[-1] - self.knots[0])

    @property
    def mean(self) -> float:
        """Mean of the spline over one period (exact integral of the cubic pieces)."""
        return periodic_spline_mean(self.knots, self.coefficients)

    def __repr__(self) -> str:   # numpy-style: what it is and its size, not its data
        return (f"PeriodicTable('{self.path}', {len(self.values)} points over "
                f"{np.degrees(self.period):.6g} deg, {self.columns[1]} from "
                f"{self.values.min():.6g} to {self.values.max():.6g}, mean {self.mean:.6g})")

    def __call__(self, angle: np.ndarray | float) -> np.ndarray:
        return periodic_spline_eval(self.knots, self.coefficients, np.asarray(angle, float))

    def derivative(self, angle: np.ndarray | float) -> np.ndarray:
        return periodic_spline_slope(self.knots, self.coefficients, np.asarray(angle, float))


def file_digest(path: str | Path) -> str:
    """sha256 (hex) of a file's bytes: the content key of a table, as case ids hash it."""
    with open(path, "rb") as handle:
        return hashlib.file_digest(handle, "sha256").hexdigest()


MAX_INTERVALS = 65536
"""Spline intervals per period kept from a table (docs/model-format.md#tables): a cubic
spline on h = period/65536 follows a harmonic of order k within (5/384) (2 pi k h/period)^4
of its amplitude, 1.1e-6 at k = 1000. A longer table is resampled to this many, with a
warning giving the largest deviation from its rows."""

_CACHE: dict[tuple[str, tuple[str, str]], tuple[PeriodicTable, int, float]] = {}
_CACHE_SIZE = 16                     # tables of at most MAX_INTERVALS knots: < 3 MB each


def read_periodic_table(path: Path, columns: tuple[str, str], shown: str,
                        line: int | None = None) -> PeriodicTable:
    """Read and check a CSV table with the header ``columns``; errors name ``shown``:row.

    The file is read once into memory, hashed (``table.sha256``) and parsed from those very
    bytes; a process keeps the tables it read by content, so that a sweep worker or a second
    load reads a long table once (and a changed file, whatever its mtime, is read again)."""
    if not path.is_file():
        raise TableError(f"table file not found: '{shown}'", None, None)
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise TableError(f"cannot read the table: {exc.strerror or exc}", shown, None) from None
    sha256 = hashlib.sha256(raw).hexdigest()
    key = (sha256, columns)
    cached = _CACHE.get(key)
    if cached is None:
        text = _utf8(raw, shown)
        del raw
        angle_deg, values = _rows(text, columns, shown)
        del text
        table, deviation = _fitted(angle_deg, values, shown, columns, sha256)
        cached = table, len(angle_deg), deviation
        if len(_CACHE) >= _CACHE_SIZE:
            _CACHE.pop(next(iter(_CACHE)))
        _CACHE[key] = cached
    table, rows, deviation = cached
    if rows > MAX_INTERVALS + 1:
        span = float(np.ptp(table.values)) or 1.0
        warnings.warn(f"{shown}: {rows} rows resampled to {MAX_INTERVALS + 1} evenly spaced "
                      f"knots (what the spline resolves, see docs/model-format.md#tables); "
                      f"largest deviation from the rows {deviation:.3g} "
                      f"({deviation / span:.2g} of the value range)", ModelWarning,
                      stacklevel=2)
    return table if table.path == shown else dataclasses.replace(table, path=shown)


def _utf8(raw: bytes, shown: str) -> bytes:
    """The table as UTF-8 bytes: a UTF-8 byte-order mark is dropped, UTF-16 with a byte-order
    mark is converted; anything else that is not UTF-8 is refused naming line and column."""
    if raw.startswith(codecs.BOM_UTF8):
        raw = raw[len(codecs.BOM_UTF8):]
    elif raw.startswith((codecs.BOM_UTF16_LE, codecs.BOM_UTF16_BE)):
        try:
            return raw.decode("utf-16").encode("utf-8")
        except UnicodeDecodeError:
            raise TableError("not valid UTF-16 text after its byte-order mark (save the "
                             "table as UTF-8)", shown, None) from None
    if raw.isascii() and b"\0" not in raw:
        return raw
    try:
        raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        bad, what = exc.start, f"byte 0x{raw[exc.start]:02x} (Latin-1 or another 8-bit encoding?)"
    else:
        bad = raw.find(b"\0")       # valid UTF-8, but NUL bytes: UTF-16 without a mark
        if bad < 0:
            return raw
        what = "a NUL byte (UTF-16 without a byte-order mark?)"
    start = raw.rfind(b"\n", 0, bad) + 1
    raise TableError(f"not UTF-8 text: {what} in column {bad - start + 1}; save the table as "
                     f"UTF-8", shown, raw.count(b"\n", 0, bad) + 1)


def _rows(text: bytes, columns: tuple[str, str], shown: str) -> tuple[np.ndarray, np.ndarray]:
    """(angle deg, value) of a table's rows: numpy's C reader for a well-formed table, and
    for anything it does not take or that fails a check the row-by-row reader below, which
    alone words the errors (so that both accept and refuse the same tables)."""
    body = 0
    while body < len(text):          # the header is the first line that is not blank
        end = text.find(b"\n", body)
        end = len(text) if end < 0 else end + 1
        if text[body:end].strip():
            break
        body = end
    else:
        raise TableError("table is empty", shown, None)
    header = next(csv.reader([text[body:end].decode("utf-8")]), [])
    if tuple(cell.strip() for cell in header) == columns:
        stream = io.BytesIO(text)    # shares the bytes
        stream.seek(end)
        try:
            with warnings.catch_warnings():      # "input contained no data": checked below
                warnings.simplefilter("ignore")
                data = np.loadtxt(stream, delimiter=",", comments=None, dtype=float, ndmin=2)
        except ValueError:
            data = None
        if (data is not None and data.shape[1] == 2 and len(data) >= 3
                and np.isfinite(data).all() and (np.diff(data[:, 0]) > 0).all()
                and data[-1, 1] == data[0, 1]):
            return np.ascontiguousarray(data[:, 0]), np.ascontiguousarray(data[:, 1])
    return _checked_rows(text, columns, shown)


def _checked_rows(text: bytes, columns: tuple[str, str],
                  shown: str) -> tuple[np.ndarray, np.ndarray]:
    """The table read row by row, streaming; the first bad row raises with its line."""
    reader = csv.reader(io.TextIOWrapper(io.BytesIO(text), encoding="utf-8", newline=""))
    header = None
    angle, value = array("d"), array("d")
    last_line = None
    for row in reader:
        if not row or (len(row) == 1 and not row[0].strip()):
            continue
        number = reader.line_num
        if header is None:
            header = tuple(cell.strip() for cell in row)
            if header != columns:
                raise TableError(f"wrong header: expected '{','.join(columns)}', got "
                                 f"'{','.join(header)}'", shown, number)
            continue
        if len(row) != 2:
            raise TableError(f"expected 2 columns, got {len(row)}", shown, number)
        try:
            a, y = float(row[0]), float(row[1])
        except ValueError:
            raise TableError(f"not a number: '{','.join(row)}'", shown, number) from None
        if not (math.isfinite(a) and math.isfinite(y)):
            raise TableError(f"non-finite value: '{','.join(row)}'", shown, number)
        if angle and a <= angle[-1]:
            raise TableError(f"angles must increase: {a:g} deg after {angle[-1]:g} deg",
                             shown, number)
        angle.append(a)
        value.append(y)
        last_line = number
    if header is None:
        raise TableError("table is empty", shown, None)
    if len(angle) < 3:
        raise TableError(f"a periodic table needs at least 3 rows, got {len(angle)}", shown,
                         None)
    if value[-1] != value[0]:
        raise TableError(f"first and last rows must hold the same value (one closed period): "
                         f"{value[0]:g} vs {value[-1]:g}", shown, last_line)
    return np.frombuffer(angle, float).copy(), np.frombuffer(value, float).copy()


def _fitted(angle_deg: np.ndarray, values: np.ndarray, shown: str, columns: tuple[str, str],
            sha256: str) -> tuple[PeriodicTable, float]:
    """The table's spline and its largest deviation from the rows (0 when every row is a
    knot): a table longer than MAX_INTERVALS is sampled, by linear interpolation between its
    rows, on MAX_INTERVALS even intervals of its period and splined there."""
    if len(angle_deg) <= MAX_INTERVALS + 1:
        return periodic_table_from_arrays(angle_deg, values, shown, columns, sha256), 0.0
    grid = np.linspace(angle_deg[0], angle_deg[-1], MAX_INTERVALS + 1)
    table = periodic_table_from_arrays(grid, np.interp(grid, angle_deg, values), shown,
                                       columns, sha256)
    deviation = 0.0
    for i in range(0, len(angle_deg), 1 << 16):   # in slices: no row-long temporaries
        rows = slice(i, i + (1 << 16))
        fit = table(np.radians(angle_deg[rows]))
        deviation = max(deviation, float(np.max(np.abs(fit - values[rows]))))
    return table, deviation


def periodic_table_from_arrays(angle_deg: np.ndarray, values: np.ndarray, shown: str = "<array>",
                               columns: tuple[str, str] = ("angle_deg", "value"),
                               sha256: str = "") -> PeriodicTable:
    angle = np.radians(np.asarray(angle_deg, float))
    values = np.asarray(values, float)
    spline = CubicSpline(angle, values, bc_type="periodic")
    coefficients = np.ascontiguousarray(spline.c)
    for array in (angle, values, coefficients):
        array.setflags(write=False)
    return PeriodicTable(shown, columns, angle, values, angle, coefficients, sha256)
