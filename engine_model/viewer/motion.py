"""When the viewer draws a frame and with which joint coordinates: frame times and the
automatic slowdown, cubic Hermite interpolation of the run's samples, and the shown
(exaggerated) coordinates.

Motion shown, for a joint coordinate q(t) with q0 = q(run start):
    rotation:  q_shown = q0 + omega s(t) + X (q - q0 - omega s(t))
    bearing:   q_shown = q0 + X (q - q0)
X is the exaggeration; omega the run's nominal speeds (kinematically compatible with every
mesh: G omega = 0); s(t) the train's rigid progress, the least-squares fit
    s(t) = sum_i w_i omega_i (q_i - q0_i) / sum_i w_i omega_i^2,  w_i = sum r_b^2
over the gears that joint i turns (r_b their base radii; a compound shaft turns two): the
fit weighs arc length on the base circles, the unit of the mesh deflection. The train's own
speed changes are thereby not exaggerated, and the shown mesh deflection is d0 + X (d - d0):
rattle inside the backlash is magnified X times. With X = 1 the true motion is shown.
"""
from __future__ import annotations

import math

import numpy as np

from ..errors import EngineModelError
from ..model import GearTrain
from ..run import Run

DEFAULT_FPS = 30
MAX_FRAMES = 20000
TEETH_PER_FRAME = 1.0 / 3.0             # automatic slowdown: at most 1/3 tooth per frame


def parse_window(window) -> tuple[float, float] | None:
    """None, (t0, t1) or 'T0:T1' (s) -> (t0, t1) or None."""
    if window is None:
        return None
    if isinstance(window, str):
        try:
            t0, t1 = (float(x) for x in window.split(":"))
        except ValueError:
            raise EngineModelError(f"window must be T0:T1 in seconds, got '{window}'") from None
    else:
        t0, t1 = (float(x) for x in window)
    if not (math.isfinite(t0) and math.isfinite(t1) and t1 > t0):
        raise EngineModelError(f"window: T1 must be > T0, got {t0:g}:{t1:g}")
    return t0, t1


def _unique(t: np.ndarray) -> np.ndarray:
    """Indices of the samples to interpolate between: at a contact change two samples share
    one time (before, after); positions and velocities are continuous, keep the later."""
    return np.flatnonzero(np.r_[np.diff(t) > 0, True])


def hermite(t: np.ndarray, y: np.ndarray, dy: np.ndarray, tq: np.ndarray) -> np.ndarray:
    """Cubic Hermite interpolation of samples y (nt, n) with derivatives dy at times tq."""
    keep = _unique(t)
    t, y, dy = t[keep], y[keep], dy[keep]
    if len(t) == 1:
        return np.repeat(y[:1], len(tq), axis=0)
    i = np.clip(np.searchsorted(t, tq, side="right") - 1, 0, len(t) - 2)
    h = (t[i + 1] - t[i])[:, None]
    s = ((tq - t[i])[:, None]) / h
    s2, s3 = s * s, s * s * s
    return ((2 * s3 - 3 * s2 + 1) * y[i] + (s3 - 2 * s2 + s) * h * dy[i]
            + (-2 * s3 + 3 * s2) * y[i + 1] + (s3 - s2) * h * dy[i + 1])


def linear_interpolation(t: np.ndarray, y: np.ndarray, tq: np.ndarray) -> np.ndarray:
    """Linear interpolation of samples y (nt,) at times tq (for the speeds the overlay
    shows; a repeated sample time keeps the later sample)."""
    keep = _unique(t)
    return np.interp(tq, t[keep], y[keep])


def shown_coordinates(q: np.ndarray, q0: np.ndarray, omega: np.ndarray,
                      rotational: np.ndarray, weights: np.ndarray, exaggerate: float
                      ) -> np.ndarray:
    """Joint coordinates to draw (nt, nv) for true ones ``q``; see the module docstring."""
    w = np.where(rotational, weights, 0.0)
    norm = float(np.sum(w * omega ** 2))
    dq = q - q0
    s = (dq @ (w * omega)) / norm if norm > 0 else np.zeros(len(q))
    rigid = np.where(rotational, omega, 0.0)[None, :] * s[:, None]
    return q0 + rigid + exaggerate * (dq - rigid)


def auto_slowdown(tooth_rate: float, fps: float) -> float:
    """The smallest of 1, 2, 5, 10, 20, 50 ... at which no gear turns more than 1/3 of a tooth
    per frame (``tooth_rate``: teeth passing per second of the fastest gear)."""
    need = tooth_rate / (fps * TEETH_PER_FRAME)
    if need <= 1.0:
        return 1.0
    decade = 10 ** math.floor(math.log10(need))
    for step in (1, 2, 5, 10):
        if step * decade >= need * (1 - 1e-12):
            return float(step * decade)
    return float(10 * decade)


def nominal_speeds(run: Run, train: GearTrain) -> np.ndarray:
    """The run's nominal speeds (rad/s, run joint order): ``run.parameters``, or, for
    format-1 files that did not store them, the model's (``System.omega_nominal``)."""
    stored = run.parameters.joint_nominal_speed
    if len(stored) == len(run.joint_names) and np.all(np.isfinite(stored)):
        return np.asarray(stored, float)
    from ..system import build_system
    sys = build_system(train)
    return np.array([sys.omega_nominal[sys.joint_names.index(n)] for n in run.joint_names])


def frame_times(run: Run, gear_columns: list[tuple[int, int]],
                window: tuple[float, float], slowdown: float | None, fps: int
                ) -> tuple[np.ndarray, float]:
    """(frame times in s of run time, slowdown): a frame every 1 / (fps slowdown) s in
    ``window``; ``slowdown`` None is ``auto_slowdown`` of the fastest tooth passing there.
    ``gear_columns``: (teeth, run column of the joint turning it) of every gear."""
    t0, t1 = window
    t_run = np.asarray(run.t, float)
    sel = (t_run >= t0) & (t_run <= t1)
    tooth_rate = 0.0
    for teeth, column in gear_columns:
        speed = np.abs(run.velocities[sel, column]).max(initial=0.0)
        tooth_rate = max(tooth_rate, speed * teeth / (2 * math.pi))
    if slowdown is None:
        slowdown = auto_slowdown(tooth_rate, fps)
    step = 1.0 / (fps * slowdown)
    nframes = int(math.floor((t1 - t0) / step + 1e-9)) + 1
    if nframes > MAX_FRAMES:
        raise EngineModelError(f"{nframes} frames ({t1 - t0:g} s at slowdown {slowdown:g}, "
                               f"{fps} fps) is more than {MAX_FRAMES}; choose a shorter "
                               f"window or a smaller slowdown")
    if nframes < 2:
        raise EngineModelError(f"window {t0:g}:{t1:g} s is shorter than one frame at slowdown "
                               f"{slowdown:g}")
    return t0 + step * np.arange(nframes), float(slowdown)
