"""Order analysis: spectra over a reference shaft's angle, and order x speed maps of run-ups.

A signal y(t) (a mesh force, a dynamic transmission error, a joint speed) and the angle
theta(t) of a reference joint are resampled at constant angle increments (per_rev samples per
revolution, over a whole number of revolutions), windowed (Hann) and Fourier transformed. The
amplitude is corrected for the window's coherent gain, so a term A cos(k theta + phi) reads A
at order k (one-sided; the mean reads as itself at order 0). Orders are per revolution of the
reference; with N revolutions the resolution is 1/N order, and an integer order falls on a
bin, where the Hann window has no scalloping loss (its neighbours read half the amplitude, and
the first bin reads the mean).

Resampling: a joint speed with its acceleration and a transmission error with its rate are
interpolated as cubic Hermite splines; a mesh force (which jumps at contact changes) linearly.
At a contact change the run holds two samples at one time; the later one is kept.
Sources: Brandt, Noise and Vibration Analysis (Wiley 2011), ch. 12 (order tracking by
resampling) and 9.3 (window amplitude correction).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.interpolate import CubicHermiteSpline

from .errors import EngineModelError

SIGNALS = ("mesh_force", "dte", "speed")
UNITS = {"mesh_force": "N", "dte": "m", "speed": "rad/s"}
DB_REFERENCE = {"mesh_force": (1.0, "1 N"), "dte": (1e-6, "1 um"), "speed": (1.0, "1 rad/s")}
DEFAULT_PER_REV = 512
RUN_UP_VARIATION = 0.05     # (max - min) / mean of the per-revolution speeds: a run-up
DOMINANT_SHARE = 0.1        # a table's dominant harmonics: >= this share of its largest
DOMINANT_COUNT = 3          # ... and at most this many of them, strongest first
TABLE_SAMPLES = 4096        # samples per period for a table's spectrum


class OrderError(EngineModelError, ValueError):
    """A signal or window that cannot give an order spectrum."""


@dataclass(frozen=True)
class OrderSpectrum:
    orders: np.ndarray          # per revolution of the reference
    amplitude: np.ndarray       # unit of the signal
    signal: str
    unit: str
    reference: str
    revolutions: int
    speed_rpm: float            # mean reference speed over the analysed revolutions

    def amplitude_at(self, order: float) -> float:
        return float(self.amplitude[int(np.argmin(np.abs(self.orders - order)))])

    def peak(self, low: float = 0.5) -> tuple[float, float]:
        """(order, amplitude) of the largest component above order ``low``."""
        sel = self.orders >= low
        i = int(np.argmax(np.where(sel, self.amplitude, -np.inf)))
        return float(self.orders[i]), float(self.amplitude[i])

    def __repr__(self) -> str:
        o, a = self.peak()
        return (f"OrderSpectrum({self.signal} in {self.unit} over {self.reference}, "
                f"{self.revolutions} rev at {self.speed_rpm:.0f} rpm, orders 0..{self.orders[-1]:g}, "
                f"peak {a:.4g} at order {o:g})")


@dataclass(frozen=True)
class OrderMap:
    speed_rpm: np.ndarray       # (nblock,) mean reference speed of each block
    orders: np.ndarray          # (norder,)
    amplitude: np.ndarray       # (nblock, norder), unit of the signal
    signal: str
    unit: str
    reference: str
    block_revolutions: int

    def db(self, reference: float) -> np.ndarray:
        return 20 * np.log10(np.maximum(self.amplitude, 1e-300) / reference)


def _unique_times(t: np.ndarray) -> np.ndarray:
    """Indices that keep the later sample of each repeated time."""
    keep = np.ones(len(t), bool)
    keep[:-1] = t[1:] != t[:-1]
    return np.flatnonzero(keep)


def resample(theta: np.ndarray, y: np.ndarray, dy_dtheta: np.ndarray | None,
             per_rev: int, revolutions: int, start: float) -> np.ndarray:
    """y at theta = start + 2 pi i / per_rev, i = 0 .. per_rev revolutions - 1."""
    grid = start + 2 * np.pi * np.arange(per_rev * revolutions) / per_rev
    if dy_dtheta is None:
        return np.interp(grid, theta, y)
    return CubicHermiteSpline(theta, y, dy_dtheta)(grid)


def spectrum_of_samples(samples: np.ndarray, revolutions: int, per_rev: int
                        ) -> tuple[np.ndarray, np.ndarray]:
    """(orders, amplitude) of one block of angle-domain samples, Hann-windowed."""
    n = len(samples)
    window = 0.5 - 0.5 * np.cos(2 * np.pi * np.arange(n) / n)       # periodic Hann
    spectrum = np.fft.rfft(samples * window)
    amplitude = np.abs(spectrum) / window.sum()
    amplitude[1:] *= 2.0
    if n % 2 == 0:
        amplitude[-1] /= 2.0
    orders = np.arange(len(spectrum)) / revolutions
    return orders, amplitude


def signal_arrays(run, kind: str, name: str):
    """(values, time derivative or None, unit) of a run's signal."""
    if kind == "mesh_force":
        return run.mesh_force(name), None, UNITS[kind]
    if kind == "dte":
        return run.mesh_deflection(name), run.mesh_deflection_rate(name), UNITS[kind]
    if kind == "speed":
        return run.v(name), run.a(name), UNITS[kind]
    raise OrderError(f"unknown signal kind '{kind}'; choose one of {', '.join(SIGNALS)}")


def _angle_domain(run, kind, name, reference, window):
    t = np.asarray(run.t, float)
    y, dy, unit = signal_arrays(run, kind, name)
    theta, omega = run.q(reference), run.v(reference)
    if run.joint_units[run.joint_names.index(reference)] != "rad":
        raise OrderError(f"reference joint '{reference}' is not a rotation")
    idx = _unique_times(t)
    series = [a[idx] for a in (t, y, theta, omega)] + ([] if dy is None else [dy[idx]])
    if window is not None:       # the window's own ends, interpolated between the samples
        t_all = series[0]
        t0, t1 = max(window[0], t_all[0]), min(window[1], t_all[-1])
        if not t1 > t0:
            raise OrderError(f"window {window[0]:.6g} .. {window[1]:.6g} s is not inside the "
                             f"run ({t_all[0]:.6g} .. {t_all[-1]:.6g} s)")
        inner = np.flatnonzero((t_all > t0) & (t_all < t1))
        series = [np.concatenate([[np.interp(t0, t_all, a)], a[inner],
                                  [np.interp(t1, t_all, a)]]) for a in series]
    t, y, theta, omega = series[:4]
    dy = series[4] if dy is not None else None
    sense = 1.0 if theta[-1] >= theta[0] else -1.0
    theta = sense * theta
    if np.any(np.diff(theta) <= 0):
        raise OrderError(f"reference joint '{reference}' does not turn one way over the window")
    dydtheta = None if dy is None else dy / (sense * omega)
    return t, theta, y, dydtheta, unit, np.abs(omega)


def order_spectrum(run, kind: str, name: str, reference: str, *,
                   window: tuple[float, float] | None = None,
                   per_rev: int = DEFAULT_PER_REV, multiple: int = 1) -> OrderSpectrum:
    """The order spectrum of a signal over the whole revolutions of ``reference`` in the
    window (the last whole revolutions, counted back from the window's end), a multiple of
    ``multiple`` of them when the window holds that many (2: whole engine cycles, so that
    the half orders of a four-stroke engine fall on bins)."""
    t, theta, y, dydtheta, unit, omega = _angle_domain(run, kind, name, reference, window)
    revs = int(math.floor((theta[-1] - theta[0]) / (2 * np.pi) + 1e-9))
    if revs >= multiple > 1:
        revs -= revs % multiple
    if revs < 1:
        raise OrderError(f"the window holds {(theta[-1] - theta[0]) / (2 * np.pi):.3g} "
                         f"revolutions of '{reference}'; an order spectrum needs at least 1")
    start = theta[-1] - 2 * np.pi * revs
    samples = resample(theta, y, dydtheta, per_rev, revs, start)
    orders, amplitude = spectrum_of_samples(samples, revs, per_rev)
    rpm = float((theta[-1] - start) / (t[-1] - np.interp(start, theta, t)) * 60 / (2 * np.pi))
    return OrderSpectrum(orders, amplitude, f"{kind}:{name}", unit, reference, revs, rpm)


def order_map(run, kind: str, name: str, reference: str, *, block_revolutions: int = 8,
              step_revolutions: int | None = None, per_rev: int = DEFAULT_PER_REV,
              window: tuple[float, float] | None = None) -> OrderMap:
    """Order spectra of successive blocks of ``block_revolutions`` (advancing by
    ``step_revolutions``, default half a block) with each block's mean speed: the order x
    speed map of a run-up."""
    if block_revolutions < 1:
        raise OrderError(f"block_revolutions must be >= 1, got {block_revolutions}")
    step = step_revolutions or max(1, block_revolutions // 2)
    t, theta, y, dydtheta, unit, omega = _angle_domain(run, kind, name, reference, window)
    total = (theta[-1] - theta[0]) / (2 * np.pi)
    nblock = int(math.floor((total - block_revolutions) / step + 1e-9)) + 1
    if nblock < 1:
        raise OrderError(f"the window holds {total:.3g} revolutions of '{reference}', fewer than "
                         f"one block of {block_revolutions}")
    speeds, rows = [], []
    for b in range(nblock):
        start = theta[0] + 2 * np.pi * b * step
        samples = resample(theta, y, dydtheta, per_rev, block_revolutions, start)
        orders, amplitude = spectrum_of_samples(samples, block_revolutions, per_rev)
        end = start + 2 * np.pi * block_revolutions
        dt = np.interp(end, theta, t) - np.interp(start, theta, t)
        speeds.append((end - start) / dt * 60 / (2 * np.pi))
        rows.append(amplitude)
    return OrderMap(np.array(speeds), orders, np.array(rows), f"{kind}:{name}", unit,
                    reference, block_revolutions)


def table_orders(table, share: float = DOMINANT_SHARE, count: int = DOMINANT_COUNT
                 ) -> list[tuple[float, float]]:
    """(order per revolution of the table's angle, amplitude) of a periodic table's dominant
    harmonics: those of at least ``share`` of the largest one (the mean left out), at most
    ``count``, strongest first. A table of period P holds orders k 2 pi / P (k = 1, 2, ..):
    a 90 deg FIP table, four strokes per revolution, holds orders 4, 8, ...; a crank speed
    table over the 720 deg cycle of an inline six holds its firing order 3 and 6, 9, ..."""
    n = TABLE_SAMPLES
    samples = table(table.knots[0] + table.period * np.arange(n) / n)
    amplitude = 2 * np.abs(np.fft.rfft(samples))[1:n // 2] / n
    if not amplitude.size or amplitude.max() <= 0:
        return []
    strongest = np.argsort(-amplitude, kind="stable")[:count]
    per_rev = 2 * np.pi / table.period
    return [(float((k + 1) * per_rev), float(amplitude[k])) for k in strongest
            if amplitude[k] >= share * amplitude.max()]


def revolution_speeds(run, reference: str, window: tuple[float, float] | None = None
                      ) -> np.ndarray:
    """Mean speed (rpm) of ``reference`` over each whole revolution in the window."""
    t, theta, *_ = _angle_domain(run, "speed", reference, reference, window)
    revs = int(math.floor((theta[-1] - theta[0]) / (2 * np.pi) + 1e-9))
    if revs < 1:
        raise OrderError(f"the window holds {(theta[-1] - theta[0]) / (2 * np.pi):.3g} "
                         f"revolutions of '{reference}'; an order spectrum needs at least 1")
    times = np.interp(theta[0] + 2 * np.pi * np.arange(revs + 1), theta, t)
    return 60.0 / np.diff(times)


def is_run_up(speeds_rpm: np.ndarray, threshold: float = RUN_UP_VARIATION) -> bool:
    """True when the per-revolution speeds vary by more than ``threshold`` of their mean."""
    speeds = np.asarray(speeds_rpm, float)
    return bool(np.ptp(speeds) > threshold * speeds.mean())
