"""The plan of a sweep: grids, cases and case ids (no simulation, no files written).

A case id hashes everything that can change a case's result file: the model file and every
file it references (tables, also the {rpm} tables of a speed case), by content (sha256), the
case parameters, the solver settings, the package version and the case-file format. The
driver reads the model through the path it was given (symlinks not resolved, so relative
table paths resolve from where the user sees the model), and each case records the real
path and sha256 of every file read: workers read the same path and check both.
"""
from __future__ import annotations

import dataclasses
import hashlib
import itertools
import json
import math
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import EngineModelError

STATUSES = ("ok", "failed", "error", "timeout", "crashed")
RETRYABLE = ("failed", "error", "timeout", "crashed")
SOLVER_KEYS = ("rtol", "atol", "method", "max_step", "hysteresis", "step_cap_fraction",
               "chatter_limit", "chatter_window", "max_steps", "output_rate")
MANIFEST_FORMAT = "engine_model.sweep"
MANIFEST_VERSION = 2
# version 2: case files carry a checksum of their data and the inputs they were made from;
# the case id covers every referenced file by name and content
CASE_FORMAT_VERSION = 2
ENGINE_CYCLE = 4 * math.pi   # rad of the drive joint: one four-stroke cycle, 2 crank turns


class SweepError(EngineModelError):
    """A sweep that cannot be set up (bad grid, timing, output folder in use)."""


def one_line(exc: BaseException) -> str:
    """An exception as one line: our own messages as they are, others with their type."""
    text = " ".join(str(exc).split()) or "(no message)"
    return text if isinstance(exc, EngineModelError) else f"{type(exc).__name__}: {text}"


# --- grids -------------------------------------------------------------------------------
def parse_values(text: str, what: str) -> list[float]:
    """``START:STOP:STEP`` (STOP included when the steps reach it), ``a,b,c`` or one number."""
    text = text.strip()
    try:
        if ":" in text:
            parts = [float(x) for x in text.split(":")]
            if len(parts) != 3:
                raise ValueError
            start, stop, step = parts
            if not (step > 0 and stop >= start and all(map(math.isfinite, parts))):
                raise SweepError(f"{what}: need STEP > 0 and STOP >= START, got '{text}'")
            n = int(math.floor((stop - start) / step + 1e-9))
            return [round(start + i * step, 12) for i in range(n + 1)]
        values = [float(x) for x in text.split(",") if x.strip()]
    except ValueError:
        raise SweepError(f"{what}: expected START:STOP:STEP or a comma list of numbers, "
                         f"got '{text}'") from None
    if not values or not all(map(math.isfinite, values)):
        raise SweepError(f"{what}: expected finite numbers, got '{text}'")
    return values


def parse_phase_option(text: str) -> tuple[str, list[float]]:
    """``LOAD=START:STOP:STEP`` (degrees) as (load, values)."""
    if "=" not in text:
        raise SweepError(f"--phase must be LOAD=START:STOP:STEP (degrees), got '{text}'")
    load, spec = text.split("=", 1)
    load = load.strip()
    if not load:
        raise SweepError(f"--phase: no load name in '{text}'")
    return load, parse_values(spec, f"--phase {load}")


@dataclass(frozen=True)
class Case:
    """One point of the grid: phases (load, deg), speed (rpm, or None), end time and the
    metric window (s), the files its model reads as (reference, real path, sha256), and the
    id that names its result file."""
    index: int
    phases: tuple[tuple[str, float], ...]
    speed_rpm: float | None
    t_end: float
    window: tuple[float, float]
    files: tuple[tuple[str, str, str], ...]
    case_id: str

    def label(self) -> str:
        parts = [f"{load}={deg:g}" for load, deg in self.phases]
        if self.speed_rpm is not None:
            parts.append(f"{self.speed_rpm:g} rpm")
        return " ".join(parts) or "base"

    def params(self) -> dict:
        return dict(phases={k: v for k, v in self.phases}, speed_rpm=self.speed_rpm,
                    t_end=self.t_end, window=list(self.window))


def case_model(model, phases, speed_rpm):
    """The case's description: a new GearTrain, the shared one is never changed."""
    for load, deg in phases:
        model = model.with_load_phase(load, deg)
    if speed_rpm is not None:
        model = model.with_speed(speed_rpm)
    return model


def model_files(model) -> tuple[tuple[str, str, str], ...]:
    """(reference, real path, sha256) of every file the description was read from besides
    the model file, as the model's folder sees them."""
    from ..paths import resolve_reference
    path = Path(model.path)
    return tuple(sorted(
        (ref, str(resolve_reference(ref, path, None, "table", model.allow_outside)), sha)
        for ref, sha in model.referenced_files))


def solver_settings(solver: dict | None) -> dict:
    """Every SolverSettings field with its value (defaults filled in), JSON-ready."""
    from ..integrate import SolverSettings
    from ..simulate import BACKENDS, RECORDS, resolve_backend
    solver = dict(solver or {})
    backend = solver.pop("backend", "auto")
    record = solver.pop("record", "window")
    unknown = sorted(set(solver) - set(SOLVER_KEYS))
    if unknown:
        raise SweepError(f"unknown solver setting(s) {', '.join(unknown)}; valid: "
                         f"{', '.join(SOLVER_KEYS + ('backend',))}")
    if backend not in BACKENDS:
        raise SweepError(f"unknown backend '{backend}'; choose one of {', '.join(BACKENDS)}")
    if record not in RECORDS:
        raise SweepError(f"unknown record '{record}'; choose one of {', '.join(RECORDS)}")
    settings = SolverSettings(**solver)
    settings.check()
    out = {k: v for k, v in dataclasses.asdict(settings).items() if k in SOLVER_KEYS}
    # "auto" is resolved here, by the driver: every worker runs the same backend, and the
    # case id names the one that ran
    out["backend"] = resolve_backend(backend, settings.method)
    out["record"] = record
    return out


def case_id(model_sha256: str, files, phases, speed_rpm, t_end, solver: dict, version: str,
            record_from: float | None = None) -> str:
    """Hash of what determines the result file: the model file and each referenced file
    (name and sha256; ``files`` as model_files gives them), case parameters, solver
    settings, package version, case-file format, and where the file starts (record_from, s:
    the window's start when only the window is kept). The metric settings are not in it."""
    key = dict(model_sha256=model_sha256,
               referenced=sorted([ref, sha] for ref, _, sha in files),
               phases=sorted([str(k), float(v)] for k, v in phases),
               speed_rpm=None if speed_rpm is None else float(speed_rpm),
               t_end=float(t_end), solver=solver, version=version,
               case_format=CASE_FORMAT_VERSION)
    if record_from is not None:
        key["record_from"] = float(record_from)
    text = json.dumps(key, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()[:20]


def same_description(a, b) -> bool:
    """Structural equality of two descriptions (tables compared by their values)."""
    from ..tables import PeriodicTable
    if isinstance(a, PeriodicTable) or isinstance(b, PeriodicTable):
        return (type(a) is type(b) and a.path == b.path
                and np.array_equal(a.values, b.values)
                and np.array_equal(a.angle_rad, b.angle_rad))
    if dataclasses.is_dataclass(a) and not isinstance(a, type):
        return (type(a) is type(b) and all(same_description(getattr(a, f.name),
                                                            getattr(b, f.name))
                                          for f in dataclasses.fields(a)))
    if isinstance(a, (tuple, list)):
        return (isinstance(b, (tuple, list)) and len(a) == len(b)
                and all(same_description(x, y) for x, y in zip(a, b)))
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        return np.array_equal(a, b)
    return a == b


@dataclass(frozen=True)
class SweepPlan:
    """The checked inputs of a sweep and its cases. ``model_file`` is the absolute path
    the driver read (symlinks kept: workers read the same one), ``model_real`` where it
    leads."""
    model_file: str
    model_real: str
    model_name: str
    model_sha256: str
    referenced_files: tuple
    mesh_names: tuple[str, ...]
    phase_loads: tuple[str, ...]
    phase_values: dict
    speeds: tuple[float, ...] | None
    timing: dict
    solver: dict
    metrics: object            # RattleSettings without window
    allow_outside: bool
    cases: tuple[Case, ...]
    version: str

    def metric_settings(self) -> dict:
        """arct (s), v_min (m/s), f_min (N): what the case metrics are computed with."""
        return dict(arct=self.metrics.arct, v_min=self.metrics.v_min, f_min=self.metrics.f_min)

    def manifest(self) -> dict:
        return dict(format=MANIFEST_FORMAT, format_version=MANIFEST_VERSION,
                    package_version=self.version, model=self.model_file,
                    model_real=self.model_real, model_name=self.model_name,
                    model_sha256=self.model_sha256,
                    referenced_files=[list(f) for f in self.referenced_files],
                    meshes=list(self.mesh_names),
                    grid=dict(phases={k: list(v) for k, v in self.phase_values.items()},
                              speeds_rpm=None if self.speeds is None else list(self.speeds)),
                    timing=self.timing, solver=self.solver,
                    metrics={k: v for k, v in self.metrics.as_dict().items() if k != "window"},
                    cases=len(self.cases))


def absolute(path: Path) -> Path:
    """``path`` made absolute against the working folder, symlinks and '..' kept as they
    are (os.path.abspath would fold 'link/..' by text, which the OS does not)."""
    return path if path.is_absolute() else Path(os.getcwd()) / path


def _timing(model, t_end, cycles, settle, window) -> dict:
    from ..rattle import check_window
    if (t_end is None) == (cycles is None):
        raise SweepError("give either t_end (s) or cycles (with settle) for the sweep's runs")
    if cycles is not None:
        if len(model.drives) != 1:
            raise SweepError(f"cycles need a model with one <em:drive> (one cycle = 4 pi rad "
                             f"of the drive joint); model '{model.name}' has "
                             f"{len(model.drives)}: give t_end instead")
        if window is not None:
            raise SweepError("with cycles the window is the last cycles; do not give window")
        if not (float(cycles) > 0):
            raise SweepError(f"cycles must be > 0, got {cycles}")
        settle = 1.0 if settle is None else float(settle)
        if not settle >= 0:
            raise SweepError(f"settle must be >= 0 cycles, got {settle}")
        return dict(mode="cycles", cycles=float(cycles), settle=settle)
    if settle is not None:
        raise SweepError("settle goes with cycles, not with t_end")
    t_end = float(t_end)
    if not (math.isfinite(t_end) and t_end > 0):
        raise SweepError(f"t_end must be > 0 s, got {t_end}")
    win = (0.5 * t_end, t_end) if window is None else check_window(window)
    if not (0 <= win[0] < win[1] <= t_end):
        raise SweepError(f"window {win[0]:g} .. {win[1]:g} s must lie inside the run "
                         f"(0 .. {t_end:g} s)")
    return dict(mode="t_end", t_end=t_end, window=list(win), window_default=window is None)


def plan_sweep(model, phases=None, speeds=None, *, t_end=None, cycles=None, settle=None,
               window=None, arct=None, v_min=None, f_min=None, solver=None,
               allow_outside=False) -> SweepPlan:
    """Check the inputs and list the cases (no simulation)."""
    from ..version import __version__
    from ..loader import load_model
    from ..model import GearTrain
    from ..rattle import ARCT_DEFAULT, F_MIN_DEFAULT, V_MIN_DEFAULT, RattleSettings
    given = model
    path = Path(model.path if isinstance(model, GearTrain) else model)
    model = load_model(path, allow_outside=allow_outside)
    if isinstance(given, GearTrain) and not same_description(model, given):
        raise SweepError(f"model '{given.name}' differs from its file {given.path}: workers "
                         f"rebuild each case from the file, so sweep a model as read from "
                         f"its file (write variants to a file of their own)")
    phase_values = {}
    for load, values in dict(phases or {}).items():
        model.load(load)   # NameLookupError lists the valid loads
        vals = [float(v) for v in np.atleast_1d(np.asarray(values, float))]
        if not vals or not all(map(math.isfinite, vals)):
            raise SweepError(f"phases of load '{load}' must be finite numbers (deg), got "
                             f"{list(values)!r}")
        phase_values[load] = tuple(vals)
    speed_list = None
    if speeds is not None:
        speed_list = tuple(float(v) for v in np.atleast_1d(np.asarray(speeds, float)))
        if len(model.drives) != 1:
            raise SweepError(f"model '{model.name}' has {len(model.drives)} drives; a speed "
                             f"sweep needs exactly one <em:drive>")
        if not speed_list or not all(math.isfinite(v) and v > 0 for v in speed_list):
            raise SweepError(f"speeds must be > 0 rpm, got {list(speed_list)}")
    timing = _timing(model, t_end, cycles, settle, window)
    metrics = RattleSettings(ARCT_DEFAULT if arct is None else arct,
                             V_MIN_DEFAULT if v_min is None else v_min,
                             F_MIN_DEFAULT if f_min is None else f_min)
    solver_full = solver_settings(solver)
    loads = tuple(phase_values)
    grid = list(itertools.product(speed_list or (None,),
                                  *[phase_values[k] for k in loads]))
    cases = []
    for index, (speed, *degs) in enumerate(grid):
        pairs = tuple(zip(loads, (float(d) for d in degs)))
        variant = case_model(model, pairs, speed)
        if timing["mode"] == "cycles":
            cycle = ENGINE_CYCLE / abs(variant.drives[0].speed)
            c_end = (timing["settle"] + timing["cycles"]) * cycle
            c_win = (timing["settle"] * cycle, c_end)
        else:
            c_end, c_win = timing["t_end"], tuple(timing["window"])
        files = model_files(variant)
        cid = case_id(model.sha256, files, pairs, speed, c_end, solver_full, __version__,
                      c_win[0] if solver_full["record"] == "window" else None)
        cases.append(Case(index, pairs, speed, float(c_end), (float(c_win[0]), float(c_win[1])),
                          files, cid))
    ids = [c.case_id for c in cases]
    if len(set(ids)) != len(ids):
        raise SweepError("the grid repeats a case (same phases and speed twice)")
    return SweepPlan(str(absolute(path)), os.path.realpath(path), model.name, model.sha256,
                     model.referenced_files, model.mesh_names, loads, phase_values, speed_list,
                     timing, solver_full, metrics, bool(allow_outside), tuple(cases),
                     __version__)
