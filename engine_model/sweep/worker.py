"""One case in a worker: read the model as the driver read it, check that every file is the
one the driver hashed, simulate within the case's time limit, rate, and return the sealed
case file as bytes (the driver is the only writer of the sweep folder).

Test hooks (environment variables of the driver, read when a case is submitted and passed to
its worker with the job; documented in docs/rattle.md):
    ENGINE_MODEL_SWEEP_TRACE=FILE      append "start|end <case-id> <pid> <attempt> <time>
                                       <BLAS threads>" lines
    ENGINE_MODEL_SWEEP_TEST_FAIL=SPEC  cases matching SPEC ("T1=40", "speed=1200", several
                                       joined by ";") raise RuntimeError inside the worker
    ENGINE_MODEL_SWEEP_TEST_HANG=SPEC  cases matching SPEC sleep (hold the worker, outside
                                       the solver) for an hour
"""
from __future__ import annotations

import dataclasses
import hashlib
import json
import os
import signal
import sys
import threading
import time
from pathlib import Path

import numpy as np

from ..errors import EngineModelError
from .casefile import seal_written
from .plan import SweepError, case_model, model_files, one_line

TRACE_ENV = "ENGINE_MODEL_SWEEP_TRACE"
FAIL_ENV = "ENGINE_MODEL_SWEEP_TEST_FAIL"
HANG_ENV = "ENGINE_MODEL_SWEEP_TEST_HANG"
HOOKS = (TRACE_ENV, FAIL_ENV, HANG_ENV)
# one thread per worker process for BLAS and OpenMP, unless the user chose otherwise: with
# the default (a thread per core) two workers' BLAS threads fight over the same cores, and
# the matrix products of a case's outputs took 4x longer with two workers running
THREAD_ENV = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")
CHANGED = "changed"     # a record status that is no outcome: the inputs changed under the sweep
# samples of the last measured cycle a case file keeps by default (4 deg of crank angle): with
# the contact events and the impact table of the whole window a 1 + 8 case of the reference
# engine stays below 1 MB down to 600 rpm (docs/results.md, "Case files")
CYCLE_SAMPLES = 180


class InputsChanged(SweepError):
    """A file the case reads is not the one the driver hashed when it planned the sweep."""


def _trace(event: str, job: dict) -> None:
    path = job["hooks"].get(TRACE_ENV)
    if not path:
        return
    threads = ",".join(f"{k}={os.environ.get(k, '')}" for k in THREAD_ENV)
    line = (f"{event} {job['case_id']} {os.getpid()} {job['attempt']} {time.time():.6f} "
            f"{threads}\n")
    fd = os.open(path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
    try:
        os.write(fd, line.encode())
    finally:
        os.close(fd)


def _matches(job: dict, env: str) -> str | None:
    """The item of the hook ``env`` that names this case, if any."""
    spec = job["hooks"].get(env)
    if not spec:
        return None
    phases = dict(job["phases"])
    for item in spec.split(";"):
        if "=" not in item:
            continue
        key, value = (x.strip() for x in item.split("=", 1))
        want = float(value)
        got = job["speed_rpm"] if key == "speed" else phases.get(key)
        if got is not None and abs(float(got) - want) <= 1e-9 * max(1.0, abs(want)):
            return f"{key}={value}"
    return None


def _injected_faults(job: dict) -> None:
    item = _matches(job, FAIL_ENV)
    if item:
        raise RuntimeError(f"injected failure for {item} ({FAIL_ENV})")
    if _matches(job, HANG_ENV):
        time.sleep(3600.0)


_MODELS: dict = {}


def _sha256(path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def base_model(model_file: str, allow_outside: bool):
    """The model as read from its file, kept by the worker between cases (reading the timing
    train takes 0.1-0.2 s): reused only while the file and every file it references hash as
    they did when it was read."""
    from ..loader import load_model
    key = (model_file, bool(allow_outside))
    model = _MODELS.get(key)
    if model is not None:
        try:
            same = _sha256(model_file) == model.sha256 and all(
                _sha256(real) == sha for _, real, sha in model_files(model))
        except (OSError, EngineModelError):
            same = False
        if same:
            return model
    model = load_model(model_file, allow_outside=allow_outside)
    _MODELS.clear()
    _MODELS[key] = model
    return model


def check_inputs(model, job: dict) -> None:
    """Raise InputsChanged unless the case's model was read from the very files (real path
    and sha256) the driver planned the case with."""
    real = os.path.realpath(job["model_file"])
    if real != job["model_real"]:
        raise InputsChanged(f"{job['model_file']}: now leads to {real}, the sweep was planned "
                            f"with {job['model_real']}")
    if model.sha256 != job["model_sha256"]:
        raise InputsChanged(f"{job['model_file']}: the model file changed since the sweep "
                            f"started (sha256 differs)")
    got = {ref: (path, sha) for ref, path, sha in model_files(model)}
    for ref, path, sha in job["files"]:
        if ref not in got:
            raise InputsChanged(f"{job['model_file']}: no longer reads '{ref}'")
        if got[ref][0] != path:
            raise InputsChanged(f"'{ref}' of {job['model_file']} now leads to {got[ref][0]}, "
                                f"the sweep was planned with {path}")
        if got[ref][1] != sha:
            raise InputsChanged(f"{path}: the file changed since the sweep started (sha256 "
                                f"{got[ref][1][:12]}..., planned with {sha[:12]}...)")
    if len(got) != len(job["files"]):
        raise InputsChanged(f"{job['model_file']}: reads other files than when the sweep "
                            f"started")


_WARM = False          # the compiled loop has run in this process
WARM_UP_T_END = 1e-6   # s simulated by the warm-up: a few steps, the kernels' types are set


def warm_up(model, solver: dict, notify) -> float:
    """Run the compiled loop once in this process before its first case (numba loads its
    cache, or compiles, in the first call: 2-5 s, up to a minute without a cache), so that a
    case's time limit measures the case, not the start-up of its worker; returns the s it
    took. ``notify("warming")`` and ``notify("warmed", s)`` tell a local driver."""
    global _WARM
    if _WARM or solver.get("backend") != "compiled":
        return 0.0
    from ..simulate import simulate
    notify("warming")
    started = time.perf_counter()
    simulate(model, WARM_UP_T_END, check=False, backend="compiled", method=solver["method"])
    _WARM = True
    took = time.perf_counter() - started
    notify("warmed", took)
    return took


def timeout_message(limit: float, detail: str) -> str:
    return f"case exceeded its time limit of {limit:g} s ({detail})"


def run_case(job: dict, notify=lambda *message: None) -> dict:
    """Simulate one case (in a worker process or a Dask worker) and return its record:
    status ('ok', 'failed', 'error', 'timeout', or CHANGED when its inputs are not the
    planned ones), message, wall time (s; the worker's warm_up excluded, given apart as
    startup_time), and the sealed HDF5 bytes of the Run for 'ok' and 'failed' (a solver
    failure keeps its partial run)."""
    wall = time.perf_counter()
    _trace("start", job)
    record = dict(case_id=job["case_id"], attempt=job["attempt"], pid=os.getpid())
    limit = job["timeout"]
    try:
        from ..results import run_image
        from ..simulate import simulate
        from ..version import __version__
        if job["version"] != __version__:
            raise SweepError(f"worker runs engine_model {__version__}, the sweep "
                             f"{job['version']}")
        model = case_model(base_model(job["model_file"], job["allow_outside"]),
                           tuple(map(tuple, job["phases"])), job["speed_rpm"],
                           tuple(map(tuple, job.get("vary", ()))))
        check_inputs(model, job)
        _injected_faults(job)
        startup = warm_up(model, job["solver"], notify)
        if startup:
            wall += startup
            record["startup_time"] = startup
        options = dict(job["solver"])
        keep = options["keep"] = options.get("keep", "full")
        cycle = measured_cycle(job)
        last_cycle = keep == "decimated" and "keep_rate" not in options and cycle is not None
        if last_cycle:      # the trajectory of the last measured cycle (CYCLE_SAMPLES)
            options["keep_rate"] = CYCLE_SAMPLES / cycle
        if limit is not None:   # what is left of the case's time after reading the model
            options["time_limit"] = max(limit - (time.perf_counter() - wall), 1e-3)
        auto = job.get("auto")
        if auto:
            run, per_cycle = simulate_auto(model, job, options, simulate, last_cycle)
        else:
            tail = {"keep_from": job["window"][1] - cycle} if last_cycle else {}
            run = simulate(model, job["t_end"], window=tuple(job["window"]), check=False,
                           **options, **tail)
            per_cycle = None
        if limit is not None and run.status != 0 and run.message.startswith("time limit of"):
            record.update(status="timeout", message=timeout_message(
                limit, f"stopped at t = {float(run.t[-1]):.6g} s of {job['t_end']:g} s"))
            return record
        case_meta = dict(case_id=job["case_id"], phases=dict(job["phases"]),
                         vary=dict(map(tuple, job.get("vary", ()))), build=job.get("build"),
                         speed_rpm=job["speed_rpm"], t_end=float(run.t[-1]),
                         window=list(job["window"]), attempt=job["attempt"],
                         wall_time=time.perf_counter() - wall, solver=job["solver"],
                         inputs=dict(model=[job["model_file"], job["model_real"],
                                            job["model_sha256"]],
                                     files=[list(f) for f in job["files"]]))
        table = None
        if run.status == 0 and job.get("metrics") is not None:
            window = (case_window(run, job["window"]) if per_cycle is not None
                      else job["window"])
            table, metrics = case_metrics(run, job["metrics"], window, job.get("cycles"),
                                          with_table=True)
            case_meta["metrics"] = per_cycle if per_cycle is not None else metrics
        run = dataclasses.replace(run, meta={**run.meta, "sweep_case": case_meta})
        # as the file stores it (JSON): the driver need not open the file to read it back
        record["case_meta"] = json.loads(json.dumps(case_meta))
        data = run_image(run, keep=keep, output_rate=options.get("keep_rate"), impacts=table,
                         finish=seal_written, keep_from=run.meta.get("keep_from"))
        record.update(status="ok" if run.status == 0 else "failed",
                      message="" if run.status == 0 else run.message, h5=data)
    except InputsChanged as exc:
        record.update(status=CHANGED, message=one_line(exc))
    except Exception as exc:  # a case that raises is recorded, the sweep goes on
        record.update(status="error", message=one_line(exc))
    finally:
        _trace("end", job)
        record["wall_time"] = time.perf_counter() - wall
    return record


def measured_cycle(job: dict) -> float | None:
    """One engine cycle of a case (s) when its window is measured in cycles, else None."""
    start, end = (float(t) for t in job["window"])
    if job.get("auto"):
        return (end - start) / job["auto"]["max_cycles"]
    return (end - start) / job["cycles"] if job.get("cycles") else None


def case_window(run, window) -> tuple[float, float]:
    """The part of ``window`` (s) that ``run`` covers (the last block of a cycles="auto"
    case)."""
    return max(float(window[0]), float(run.t[0])), min(float(window[1]), float(run.t[-1]))


def case_metrics(run, settings: dict, window, cycles=None, with_table: bool = False):
    """The impact impulse (N s) and counted impacts of every mesh over the case's window, and
    the impulse of every mesh (and the total) per measured cycle (``per_cycle``), with the
    settings (arct, v_min, f_min) that made them; or the error that stopped them. All from
    the impact table of the window (engine_model.impact_table), which ``with_table``
    returns too (None after an error), as (table, metrics)."""
    from ..impact_table import impact_table, table_metrics
    table = None
    try:
        table = impact_table(run, float(settings["arct"]), window=tuple(window))
        metrics = table_metrics(table, run.mesh_names, run.parameters.contact_kind, settings,
                                window, cycles)
    except EngineModelError as exc:
        table, metrics = None, dict(settings=dict(settings), error="metrics: " + one_line(exc))
    return (table, metrics) if with_table else metrics


def simulate_auto(model, job: dict, options: dict, simulate, last_cycle: bool = False):
    """``cycles="auto"``: the settling and MIN_CYCLES cycles, then one cycle at a time,
    each continued from the final state of the one before (nothing recomputed), until
    confidence.enough_cycles says the total's interval is narrow enough (or max_cycles).
    Returns the last block's Run (what the case file keeps; ``last_cycle``: its samples for
    the file from its last cycle on) and the metrics of every measured cycle (``cycles_run``:
    how many it took)."""
    from ..confidence import MIN_CYCLES, enough_cycles
    auto, settings = job["auto"], job["metrics"]
    started, limit = time.perf_counter(), options.get("time_limit")
    t_first, t_last = (float(t) for t in job["window"])
    cycle = (t_last - t_first) / auto["max_cycles"]
    n = min(MIN_CYCLES, auto["max_cycles"])
    def tail(end):
        return {"keep_from": end - cycle} if last_cycle else {}
    run = simulate(model, t_first + n * cycle, window=(t_first, t_first + n * cycle),
                   check=False, **options, **tail(t_first + n * cycle))
    if run.status != 0:
        return run, None
    metrics = case_metrics(run, settings, (t_first, t_first + n * cycle), n)
    while "error" not in metrics and not enough_cycles(
            metrics["per_cycle"]["total"], auto["ci"], auto["max_cycles"]):
        if limit is not None:      # the case's time limit covers all its blocks
            options = {**options, "time_limit": max(limit - (time.perf_counter() - started),
                                                    1e-3)}
        start, end = float(run.t[-1]), t_first + (n + 1) * cycle
        run = simulate(model, end, t_start=start, initial=run, window=(start, end),
                       check=False, **options, **tail(end))
        if run.status != 0:
            return run, None
        block = case_metrics(run, settings, (start, end), 1)
        if "error" in block:
            return run, block
        n += 1
        for key in ("impulse", "counts"):
            metrics[key] = {k: metrics[key][k] + block[key][k] for k in metrics[key]}
        for k, values in metrics["per_cycle"].items():
            values.extend(block["per_cycle"][k])
    metrics["cycles_run"] = n
    metrics["window"] = [t_first, t_first + n * cycle]
    return run, metrics


# --- the local worker process --------------------------------------------------------------
PR_SET_PDEATHSIG = 1    # linux/prctl.h


def die_with_parent(parent_pid: int) -> None:
    """End this process when the driver ends, however it ends (SIGKILL too): on Linux the
    kernel sends SIGKILL when the parent dies (prctl PR_SET_PDEATHSIG; no GIL needed, so
    it also stops a case inside the compiled loop); elsewhere a thread polls the parent id
    (it runs only when the solver releases the GIL)."""
    if sys.platform.startswith("linux"):
        import ctypes
        libc = ctypes.CDLL(None, use_errno=True)
        if libc.prctl(PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0) == 0:
            if os.getppid() != parent_pid:       # it died before prctl took effect
                os._exit(1)
            return

    def watch():
        while os.getppid() == parent_pid:
            time.sleep(1.0)
        os._exit(1)
    threading.Thread(target=watch, daemon=True, name="engine-model-parent-watch").start()


def leave() -> None:
    """End this worker without the interpreter's teardown: it holds no file and nothing
    unsent (every record went to the driver before), and tearing down numba, LLVM and
    Pinocchio took 0.3-1.3 s, which the driver's sweep waited for."""
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (AttributeError, OSError, ValueError):
            pass
    os._exit(0)


def serve(conn, parent_pid: int) -> None:
    """A local worker process: run the jobs sent on ``conn`` until None or the end of the
    pipe; "start" is sent as a case begins (the driver's clock for its time limit), then
    "warming" and "warmed" around warm_up (not counted in the limit), and "done" with its
    record. Ctrl-C and SIGTERM are left to the driver, which stops the
    workers. At the end the process leaves at once (``leave``)."""
    die_with_parent(parent_pid)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    while True:
        try:
            job = conn.recv()
        except (EOFError, OSError):
            leave()
        if job is None:
            leave()
        conn.send(("start", job["case_id"]))
        record = run_case(job, lambda *message: conn.send(message))
        conn.send(("done", record))
