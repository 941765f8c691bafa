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
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import EngineModelError
from .variants import target, vary_model

STATUSES = ("ok", "failed", "error", "timeout", "crashed")
RETRYABLE = ("failed", "error", "timeout", "crashed")
SOLVER_KEYS = ("rtol", "atol", "method", "max_step", "hysteresis", "step_cap_fraction",
               "chatter_limit", "chatter_window", "max_steps", "output_rate")
MANIFEST_FORMAT = "engine_model.sweep"
MANIFEST_VERSION = 2
# version 2: case files carry a checksum of their data and the inputs they were made from;
# the case id covers every referenced file by name and content; version 3: result format 3
# (what the file keeps, solver "keep"; its impact table of the window)
CASE_FORMAT_VERSION = 3
CI_DEFAULT = 0.05        # --cycles auto: interval half width / mean to reach
MAX_CYCLES_DEFAULT = 30  # --cycles auto: measured cycles at most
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


def parse_cycles(text):
    """``--cycles``: a number of engine cycles, or "auto" (None stays None)."""
    if text is None or str(text).strip() == "auto":
        return None if text is None else "auto"
    try:
        return float(text)
    except ValueError:
        raise SweepError(f"--cycles: expected a number of cycles or 'auto', got '{text}'") \
            from None


@dataclass(frozen=True)
class Distribution:
    """A Monte-Carlo spec: ``normal(MEAN,SD)`` or ``uniform(LO,HI)``."""
    kind: str
    a: float
    b: float

    def draw(self, rng, n: int) -> np.ndarray:
        return rng.normal(self.a, self.b, n) if self.kind == "normal" else \
            rng.uniform(self.a, self.b, n)

    def __str__(self) -> str:
        return f"{self.kind}({self.a:g},{self.b:g})"


DISTRIBUTION = re.compile(r"^\s*(normal|uniform)\s*\(\s*([^,()]+?)\s*,\s*([^,()]+?)\s*\)\s*$")


def parse_vary_option(text: str) -> tuple[str, object]:
    """``NAME.ATTR=SPEC`` as (NAME.ATTR, values or Distribution); SPEC is START:STOP:STEP,
    a,b,c, normal(MEAN,SD) or uniform(LO,HI)."""
    if "=" not in text:
        raise SweepError(f"--vary must be NAME.ATTR=SPEC, got '{text}'")
    key, spec = (x.strip() for x in text.split("=", 1))
    return key, parse_spec(spec, f"--vary {key}")


def parse_spec(spec: str, what: str):
    if "(" in spec or ")" in spec:
        match = DISTRIBUTION.match(spec)
        try:
            a, b = (float(match.group(2)), float(match.group(3))) if match else (None, None)
        except ValueError:
            match = None
        if not match or not (math.isfinite(a) and math.isfinite(b)):
            raise SweepError(f"{what}: expected normal(MEAN,SD) or uniform(LO,HI) with "
                             f"finite numbers, got '{spec}'")
        kind = match.group(1)
        if kind == "normal" and not b > 0:
            raise SweepError(f"{what}: normal(MEAN,SD) needs SD > 0, got '{spec}'")
        if kind == "uniform" and not b > a:
            raise SweepError(f"{what}: uniform(LO,HI) needs HI > LO, got '{spec}'")
        return Distribution(kind, a, b)
    try:
        return parse_values(spec, what)
    except SweepError:
        if ":" in spec:
            raise
        raise SweepError(f"{what}: expected START:STOP:STEP, a,b,c, normal(MEAN,SD) or "
                         f"uniform(LO,HI), got '{spec}'") from None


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
    vary: tuple[tuple[str, float], ...] = ()    # (NAME.ATTR, value)
    build: int | None = None                    # the sample's index in a Monte-Carlo study

    def label(self) -> str:
        parts = [f"{load}={deg:g}" for load, deg in self.phases]
        parts += [f"{key}={value:.6g}" for key, value in self.vary]
        if self.speed_rpm is not None:
            parts.append(f"{self.speed_rpm:g} rpm")
        return " ".join(parts) or "base"

    def params(self) -> dict:
        return dict(phases={k: v for k, v in self.phases}, speed_rpm=self.speed_rpm,
                    t_end=self.t_end, window=list(self.window),
                    vary={k: v for k, v in self.vary}, build=self.build)


def case_model(model, phases, speed_rpm, vary=()):
    """The case's description: a new GearTrain, the shared one is never changed."""
    model = vary_model(model, vary)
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
    from ..results import KEEPS
    from ..simulate import BACKENDS, RECORDS, resolve_backend
    solver = dict(solver or {})
    backend = solver.pop("backend", "auto")
    record = solver.pop("record", "window")
    keep = solver.pop("keep", "decimated")      # what a case file keeps (results.KEEPS)
    keep_rate = solver.pop("keep_rate", None)   # samples/s of a decimated case file
    unknown = sorted(set(solver) - set(SOLVER_KEYS))
    if unknown:
        raise SweepError(f"unknown solver setting(s) {', '.join(unknown)}; valid: "
                         f"{', '.join(SOLVER_KEYS + ('backend',))}")
    if backend not in BACKENDS:
        raise SweepError(f"unknown backend '{backend}'; choose one of {', '.join(BACKENDS)}")
    if record not in RECORDS:
        raise SweepError(f"unknown record '{record}'; choose one of {', '.join(RECORDS)}")
    if keep not in KEEPS:
        raise SweepError(f"unknown keep '{keep}'; choose one of {', '.join(KEEPS)}")
    if keep_rate is not None:
        if keep != "decimated":
            raise SweepError(f"keep_rate applies to keep 'decimated' only, not '{keep}'")
        if (isinstance(keep_rate, bool) or not isinstance(keep_rate, (int, float))
                or not 0 < keep_rate < np.inf):
            raise SweepError(f"keep_rate must be > 0 samples/s, got {keep_rate!r}")
    settings = SolverSettings(**solver)
    settings.check()
    out = {k: v for k, v in dataclasses.asdict(settings).items() if k in SOLVER_KEYS}
    # "auto" is resolved here, by the driver: every worker runs the same backend, and the
    # case id names the one that ran
    out["backend"] = resolve_backend(backend, settings.method)
    out["record"] = record
    out["keep"] = keep
    if keep_rate is not None:       # only when given: the case ids of other sweeps stay
        out["keep_rate"] = float(keep_rate)
    return out


def case_id(model_sha256: str, files, phases, speed_rpm, t_end, solver: dict, version: str,
            record_from: float | None = None, vary=(), auto: dict | None = None) -> str:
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
    if vary:       # (absent when nothing is varied: the ids of older sweeps stay)
        key["vary"] = sorted([str(k), float(v)] for k, v in vary)
    if auto:
        key["cycles_auto"] = auto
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
    vary: dict = dataclasses.field(default_factory=dict)   # NAME.ATTR -> values or spec text
    samples: int | None = None
    seed: int | None = None

    @property
    def vary_keys(self) -> tuple[str, ...]:
        return tuple(self.vary)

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
                              speeds_rpm=None if self.speeds is None else list(self.speeds),
                              vary={k: v if isinstance(v, str) else list(v)
                                    for k, v in self.vary.items()},
                              samples=self.samples, seed=self.seed),
                    timing=self.timing, solver=self.solver,
                    metrics={k: v for k, v in self.metrics.as_dict().items() if k != "window"},
                    cases=len(self.cases))


def absolute(path: Path) -> Path:
    """``path`` made absolute against the working folder, symlinks and '..' kept as they
    are (os.path.abspath would fold 'link/..' by text, which the OS does not)."""
    return path if path.is_absolute() else Path(os.getcwd()) / path


def _auto(ci, max_cycles) -> dict:
    """The stopping rule of ``cycles="auto"``: relative half width ``ci`` and ``max_cycles``."""
    from ..confidence import MIN_CYCLES
    ci = CI_DEFAULT if ci is None else float(ci)
    max_cycles = MAX_CYCLES_DEFAULT if max_cycles is None else max_cycles
    if not (math.isfinite(ci) and 0 < ci < 1):
        raise SweepError(f"ci must be in (0, 1) (a fraction of the mean), got {ci:g}")
    if int(max_cycles) != max_cycles or max_cycles < MIN_CYCLES:
        raise SweepError(f"max_cycles must be a whole number >= {MIN_CYCLES}, got "
                         f"{max_cycles}")
    return dict(ci=ci, max_cycles=int(max_cycles))


def _timing(model, t_end, cycles, settle, window, auto) -> dict:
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
        settle = 1.0 if settle is None else float(settle)
        if not settle >= 0:
            raise SweepError(f"settle must be >= 0 cycles, got {settle}")
        if cycles == "auto":
            return dict(mode="cycles", cycles="auto", settle=settle, **auto)
        try:
            cycles = float(cycles)
        except (TypeError, ValueError):
            raise SweepError(f"cycles must be a number > 0 or 'auto', got '{cycles}'") from None
        if not cycles > 0:
            raise SweepError(f"cycles must be > 0, got {cycles:g}")
        return dict(mode="cycles", cycles=cycles, settle=settle)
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


def vary_grid(model, vary, samples, seed, phase_loads) -> tuple[dict, list]:
    """The varied parameters' values and builds: ({NAME.ATTR: values or spec text},
    [(build index or None, ((NAME.ATTR, value), ...)), ...]). Lists combine as a full
    factorial; distributions give ``samples`` builds drawn with numpy's default_rng(seed)
    in the order the parameters are given (same seed, same builds, bit for bit)."""
    lists, dists, shown = {}, {}, {}
    for key, spec in dict(vary or {}).items():
        kind, name, attr = target(model, key)
        if kind == "load" and attr == "phase" and name in phase_loads:
            raise SweepError(f"--vary {key}: the phase of load '{name}' is also given by "
                             f"--phase; give it once")
        if isinstance(spec, str):
            spec = parse_spec(spec, f"--vary {key}")
        if isinstance(spec, Distribution):
            dists[key], shown[key] = spec, str(spec)
        else:
            vals = [float(v) for v in np.atleast_1d(np.asarray(spec, float))]
            if not vals or not all(map(math.isfinite, vals)):
                raise SweepError(f"--vary {key}: expected finite numbers, got {spec!r}")
            lists[key] = shown[key] = tuple(vals)
    if dists and samples is None:
        raise SweepError(f"--vary {next(iter(dists))}={dists[next(iter(dists))]}: a "
                         f"distribution needs --samples N (and --seed S)")
    if not dists and (samples is not None or seed is not None):
        raise SweepError("--samples and --seed go with a distribution in --vary "
                         "(normal(MEAN,SD) or uniform(LO,HI))")
    builds: list = [(None, ())]
    if dists:
        if int(samples) != samples or samples < 1:
            raise SweepError(f"--samples must be a whole number >= 1, got {samples}")
        if seed is None:
            raise SweepError("--samples needs --seed S: the builds are drawn from it, so the "
                             "same seed gives the same cases")
        rng = np.random.default_rng(int(seed))
        draws = {key: dist.draw(rng, int(samples)) for key, dist in dists.items()}
        builds = [(i, tuple((key, float(draws[key][i])) for key in dists))
                  for i in range(int(samples))]
    combos = [tuple(zip(lists, values)) for values in itertools.product(*lists.values())]
    return shown, [(b, drawn + combo) for b, drawn in builds for combo in combos]


def plan_sweep(model, phases=None, speeds=None, *, t_end=None, cycles=None, settle=None,
               window=None, arct=None, v_min=None, f_min=None, solver=None,
               allow_outside=False, vary=None, samples=None, seed=None, ci=None,
               max_cycles=None) -> SweepPlan:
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
    shown, builds = vary_grid(model, vary, samples, seed, phase_values)
    auto = _auto(ci, max_cycles) if cycles == "auto" else None
    if cycles != "auto" and (ci is not None or max_cycles is not None):
        raise SweepError("ci and max_cycles go with cycles='auto' (--cycles auto)")
    timing = _timing(model, t_end, cycles, settle, window, auto)
    metrics = RattleSettings(ARCT_DEFAULT if arct is None else arct,
                             V_MIN_DEFAULT if v_min is None else v_min,
                             F_MIN_DEFAULT if f_min is None else f_min)
    solver_full = solver_settings(solver)
    loads = tuple(phase_values)
    grid = list(itertools.product(builds, speed_list or (None,),
                                  *[phase_values[k] for k in loads]))
    cases = []
    variants: dict = {}
    for index, ((build, varied), speed, *degs) in enumerate(grid):
        pairs = tuple(zip(loads, (float(d) for d in degs)))
        if varied not in variants:   # checked once per build, as the reader checks a file
            try:
                variants[varied] = vary_model(model, varied)
            except EngineModelError as exc:
                which = "" if build is None else f" (build {build} of --samples {samples})"
                raise SweepError(f"{path}: {getattr(exc, 'detail', exc)}: refused in --vary "
                                 f"{', '.join(f'{k}={v:.6g}' for k, v in varied)}"
                                 f"{which}") from None
        variant = case_model(variants[varied], pairs, speed)
        if timing["mode"] == "cycles":
            cycle = ENGINE_CYCLE / abs(variant.drives[0].speed)
            measured = timing["max_cycles"] if auto else timing["cycles"]
            c_end = (timing["settle"] + measured) * cycle
            c_win = (timing["settle"] * cycle, c_end)
        else:
            c_end, c_win = timing["t_end"], tuple(timing["window"])
        files = model_files(variant)
        cid = case_id(model.sha256, files, pairs, speed, c_end, solver_full, __version__,
                      c_win[0] if solver_full["record"] == "window" else None, varied, auto)
        cases.append(Case(index, pairs, speed, float(c_end), (float(c_win[0]), float(c_win[1])),
                          files, cid, varied, build))
    ids = [c.case_id for c in cases]
    if len(set(ids)) != len(ids):
        raise SweepError("the grid repeats a case (same parameters twice)")
    return SweepPlan(str(absolute(path)), os.path.realpath(path), model.name, model.sha256,
                     model.referenced_files, model.mesh_names, loads, phase_values, speed_list,
                     timing, solver_full, metrics, bool(allow_outside), tuple(cases),
                     __version__, shown, None if samples is None else int(samples),
                     None if seed is None else int(seed))
