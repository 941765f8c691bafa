"""Rattle over drive speed: the impacts of a run (a run-up above all) binned by the drive's
mean speed at their time (``Run.drive_speed_rpm``), with the time and the drive revolutions
each bin holds, so that bins of unequal length compare per revolution."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .rattle import RattleError, check_window, impacts
from .run import Run

BIN_RPM_DEFAULT = 100.0     # rpm: the reference engine's table step (docs/analysis.md)


@dataclass(frozen=True, eq=False)
class SpeedBins:
    """Counted impact impulse (N s) and counted impacts per speed bin and mesh (rows: bins
    ``edges[i] .. edges[i + 1]`` rpm; columns: ``meshes``, then the total over the tooth
    meshes), the seconds and drive revolutions spent in each bin."""
    edges: np.ndarray
    meshes: tuple[str, ...]
    impulse: np.ndarray
    counts: np.ndarray
    seconds: np.ndarray
    revolutions: np.ndarray

    @property
    def centres(self) -> np.ndarray:
        return 0.5 * (self.edges[1:] + self.edges[:-1])

    def per_revolution(self) -> np.ndarray:
        """Impulse per drive revolution in each bin (N s), NaN in a bin the run never met."""
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.where(self.revolutions[:, None] > 0,
                            self.impulse / self.revolutions[:, None], np.nan)

    def table(self) -> str:
        lines = [f"{'speed (rpm)':<15}{'s':>8}{'rev':>8}{'counted':>9}{'impulse (N s)':>15}"
                 f"{'N s / rev':>12}"]
        per_rev = self.per_revolution()[:, -1]
        for i in range(len(self.seconds)):
            lines.append(f"{self.edges[i]:>6.0f} .. {self.edges[i + 1]:<6.0f}"
                         f"{self.seconds[i]:>8.4g}{self.revolutions[i]:>8.4g}"
                         f"{int(self.counts[i, -1]):>9d}{self.impulse[i, -1]:>15.6g}"
                         f"{per_rev[i]:>12.4g}")
        return "\n".join(lines)


def drive_speed_at(run: Run, t: np.ndarray) -> np.ndarray:
    """The drive's mean speed (rpm) at times t (s), from the run's samples."""
    if np.asarray(run.drive_speed_rpm).size != len(run.t):
        raise RattleError("the run carries no drive speed (a model without exactly one "
                          "drive, or a result file written before run-ups)")
    return np.interp(t, run.t, run.drive_speed_rpm)


def impact_impulse_by_speed(run: Run, bin_rpm: float = BIN_RPM_DEFAULT, *,
                            arct: float | None = None, v_min: float | None = None,
                            f_min: float | None = None,
                            window: tuple[float, float] | None = None) -> SpeedBins:
    """The counted impacts of every mesh (engine_model.rattle.impacts, same settings) binned
    by the drive's speed at their time in bins of ``bin_rpm`` (rpm, edges at its multiples)."""
    if isinstance(bin_rpm, bool) or not (np.isfinite(bin_rpm) and bin_rpm > 0):
        raise RattleError(f"speed bin must be > 0 rpm, got {bin_rpm!r}")
    t0, t1 = (float(run.t[0]), float(run.t[-1])) if window is None else check_window(window)
    inside = (run.t >= t0) & (run.t <= t1)
    t, speed = run.t[inside], drive_speed_at(run, run.t[inside])
    # edges at multiples of bin_rpm; a speed within rounding of one (n0 (1 - eps)) is on it
    lo = np.floor(speed.min() / bin_rpm + 1e-9) * bin_rpm
    hi = max(np.ceil(speed.max() / bin_rpm - 1e-9) * bin_rpm, lo + bin_rpm)
    edges = np.arange(lo, hi + 0.5 * bin_rpm, bin_rpm)
    nbin = len(edges) - 1

    def bin_of(n):
        return np.clip(np.searchsorted(edges, n, side="right") - 1, 0, nbin - 1)
    # time and revolutions per bin: each sample interval goes to the bin of its mid speed
    # (n(t) is linear between samples of a ramp, so that is exact but for the intervals
    # that straddle an edge, each shorter than one step)
    dt = np.diff(t)
    mid = 0.5 * (speed[1:] + speed[:-1])
    owner = bin_of(mid)
    seconds = np.bincount(owner, dt, minlength=nbin)
    revolutions = np.bincount(owner, dt * mid / 60.0, minlength=nbin)
    teeth = [k == "tooth" for k in run.parameters.contact_kind]
    impulse = np.zeros((nbin, len(run.mesh_names) + 1))
    counts = np.zeros((nbin, len(run.mesh_names) + 1), int)
    for j, name in enumerate(run.mesh_names):
        imp = impacts(run, name, arct=arct, v_min=v_min, f_min=f_min, window=(t0, t1))
        where = bin_of(drive_speed_at(run, imp.t[imp.counted]))
        impulse[:, j] = np.bincount(where, imp.impulse[imp.counted], minlength=nbin)
        counts[:, j] = np.bincount(where, minlength=nbin)
    impulse[:, -1] = impulse[:, :-1][:, teeth].sum(axis=1)
    counts[:, -1] = counts[:, :-1][:, teeth].sum(axis=1)
    return SpeedBins(edges, tuple(run.mesh_names) + ("total",), impulse, counts, seconds,
                     revolutions)
