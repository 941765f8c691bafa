"""Run-ups and run-downs: the drive's mean speed ramps linearly from n0 to n1 (rpm) over a
duration S (s), n(t) = n0 + (n1 - n0)(t - t0)/S, while its and the loads' ``{rpm}`` tables
are interpolated linearly in speed between the speeds they exist for.

The law is physics/loads.py's (ramp_clock, speed_weight); this module reads the tables of
the speed grid and puts them and the ramp into a System. Design: the nominal rotation
follows the ramp (q = q0 + omega_nom tau(t), tau' = n(t)/n0), so the state stays a small
deviation from it as at constant speed and the error control keeps its meaning; a nominal
rotation at n0 would leave a deviation growing as (n1 - n0) t^2 / 2, hundreds of radians
over a run-up, against which rtol = 1e-6 would accept micrometre errors of deflection.

The grid is the speeds every ``{rpm}`` table of the model exists for (a speed where one of
them is missing is left out, with a warning), from the highest at or below the lower end of
the ramp to the lowest at or above its upper end; beyond the tables' range is an error.
"""
from __future__ import annotations

import dataclasses
import numbers
import warnings
from dataclasses import dataclass

import numpy as np

from .errors import EngineModelError, ModelWarning
from .model import GearTrain
from .system import System


@dataclass(frozen=True)
class RunUp:
    """A linear ramp of the drive's mean speed: ``start_rpm`` -> ``end_rpm`` (rev/min)
    over ``duration`` (s); a run-down when the start is the larger."""
    start_rpm: float
    end_rpm: float
    duration: float

    def __post_init__(self):
        for name in ("start_rpm", "end_rpm"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, numbers.Real) or not (
                    0 < value < np.inf):
                raise EngineModelError(f"run-up: speeds must be > 0 rpm and finite, got "
                                       f"{self.start_rpm!r}:{self.end_rpm!r}")
        if isinstance(self.duration, bool) or not isinstance(self.duration, numbers.Real) \
                or not (0 < self.duration < np.inf):
            raise EngineModelError(f"run-up: duration must be a positive finite number of "
                                   f"seconds, got {self.duration!r}")

    @classmethod
    def parse(cls, text: str, duration: float | None) -> "RunUp":
        """From the command line's START:END (rpm) and --duration (s)."""
        parts = str(text).split(":")
        try:
            start, end = (float(p) for p in parts) if len(parts) == 2 else (None, None)
        except ValueError:
            start = None
        if start is None:
            raise EngineModelError(f"--run-up: give START:END in rpm (e.g. 600:2100), got "
                                   f"'{text}'")
        if duration is None:
            raise EngineModelError("--run-up needs --duration (s)")
        return cls(start, end, duration)

    def speed_rpm(self, t: np.ndarray, t0: float = 0.0) -> np.ndarray:
        """n(t) (rpm) of the ramp starting at t0 (s), held at its ends outside it."""
        u = np.clip((np.asarray(t, float) - t0) / self.duration, 0.0, 1.0)
        return self.start_rpm + (self.end_rpm - self.start_rpm) * u


def _templates(model: GearTrain):
    """(kind, template) of every {rpm} table of ``model``: the drive's, then the loads'."""
    found = [("drive", d.file_template) for d in model.drives if d.file_template]
    found += [("load", l.file_template) for l in model.loads
              if l.file_template and l.kind == "table"]
    return found


def speed_grid(model: GearTrain, run_up: RunUp) -> list[int]:
    """The speeds (rpm) whose tables a run-up of ``model`` interpolates between ([] when it
    has no {rpm} tables)."""
    templates = _templates(model)
    if not templates:
        return []
    reader = model.speed_tables
    if reader is None or not hasattr(reader, "speeds"):
        raise EngineModelError(f"model '{model.name}': its {{rpm}} tables can only be read "
                               f"for a run-up by a model from load_model")
    sets = {template: set(reader.speeds(template, kind)) for kind, template in templates}
    common = sorted(set.intersection(*sets.values()))
    lo, hi = sorted((run_up.start_rpm, run_up.end_rpm))
    if not common or lo < common[0] or hi > common[-1]:
        have = f"{common[0]} .. {common[-1]} rpm" if common else "no common speed"
        raise EngineModelError(f"run-up {run_up.start_rpm:g} -> {run_up.end_rpm:g} rpm: "
                               f"outside the speeds the model's {{rpm}} tables exist for "
                               f"({have})")
    partial = sorted(t for t, s in sets.items() if s != set(common))
    if partial:
        warnings.warn(f"run-up: the {{rpm}} tables exist at different speeds; using the "
                      f"speeds all of them have ({', '.join(partial)} have more)", ModelWarning,
                      stacklevel=3)
    first = max(g for g in common if g <= lo)
    last = min(g for g in common if g >= hi)
    return [g for g in common if first <= g <= last]


def speed_note(grid: list[int]) -> str:
    """The line that says what a run-up interpolates."""
    if not grid:
        return "run-up: the model has no {rpm} tables; its tables are the same at every speed"
    return (f"run-up: {{rpm}} tables interpolated linearly in speed between "
            f"{', '.join(str(g) for g in grid)} rpm")


def ramped(model: GearTrain, run_up: RunUp, build, t_start: float
           ) -> tuple[GearTrain, System, list[int]]:
    """``model`` at the ramp's start speed, its System (made by ``build``) with the ramp
    and the grid's tables, and the grid (rpm)."""
    grid = speed_grid(model, run_up)
    # the file's tables at the grid speed nearest the start (what a static start's mean
    # loads and a check read), the drive at the start speed
    nearest = min(grid, key=lambda g: abs(g - run_up.start_rpm)) if grid else None
    start = (model.with_speed(float(nearest)) if nearest is not None else model).with_speed(
        run_up.start_rpm, read_tables=False)
    files = dict(start.referenced_files)

    def tables(template: str | None, kind: str):
        if template is None or len(grid) < 2:
            return None
        out = []
        for g in grid:
            reference, table, digest = model.speed_tables(template, float(g), kind)
            files[reference] = digest
            out.append((table.knots, table.coefficients))
        return tuple(out)
    drive_tables = tuple(tables(d.file_template, "drive") for d in start.drives)
    load_tables = tuple(tables(l.file_template if l.kind == "table" else None, "load")
                        for l in start.loads)
    start = start.replace(referenced_files=tuple(files.items()))
    sys = build(start)
    ramp = np.array([t_start, run_up.duration, run_up.end_rpm / run_up.start_rpm,
                     run_up.start_rpm])
    speeds = np.array(grid, float)
    for a in (ramp, speeds):
        a.setflags(write=False)
    sys = dataclasses.replace(sys, ramp=ramp, speed_grid=speeds,
                              drive_speed_tables=drive_tables, load_speed_tables=load_tables)
    return start, sys, grid
