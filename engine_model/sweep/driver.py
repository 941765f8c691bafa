"""``sweep()``: plan, resume what the folder holds, run the missing cases, write the summary.

The driver keeps up to two cases per worker in flight (one running, one queued), charges a
case with a crash only when its worker died while running it (retried up to max_retries),
counts as attempts the computations that started, and rewrites the summary every few
seconds. Ctrl-C and SIGTERM end the same way: the workers are stopped, the summary of what
finished is written, and SweepInterrupted (a KeyboardInterrupt) is raised.
"""
from __future__ import annotations

import os
import signal
import sys
import threading
import time
import warnings
from collections import deque
from pathlib import Path

from .backends import DaskBackend, LocalBackend
from .plan import SweepError, SweepPlan, plan_sweep
from .store import Store
from .worker import CHANGED, HOOKS

SUMMARY_EVERY = 5.0     # s between summary rewrites while cases finish


class SweepWarning(UserWarning):
    """A sweep that ran to its end without one successful case."""


class AllCasesFailed(SweepError):
    """The command's error when no case of a sweep succeeded (exit code 1: the input was
    fine, the runs were not)."""
    exit_code = 1


class SweepInterrupted(KeyboardInterrupt):
    """Ctrl-C or SIGTERM stopped a sweep; the finished cases and the summary are kept."""

    def __init__(self, how: str, done: int, total: int, out: Path):
        super().__init__(f"{how}: {done} of {total} cases are stored in {out}; the same "
                         f"sweep again resumes it")
        self.how, self.done, self.total, self.out = how, done, total, out


class _Terminated(KeyboardInterrupt):
    """SIGTERM, raised in the main thread by the handler sweep() installs."""


def _default_workers() -> int:
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:
        return max(1, os.cpu_count() or 1)


def sweep(model, phases: dict | None = None, speeds=None, *, t_end: float | None = None,
          cycles: float | str | None = None, settle: float | None = None,
          window: tuple[float, float] | None = None, out, workers: int | None = None,
          scheduler: str | None = None, case_timeout: float | None = None,
          max_retries: int = 2, retry_failed: bool = False, arct: float | None = None,
          v_min: float | None = None, f_min: float | None = None, solver: dict | None = None,
          progress: bool | None = None, allow_outside: bool = False, vary: dict | None = None,
          samples: int | None = None, seed: int | None = None, ci: float | None = None,
          max_cycles: int | None = None):
    """Run (or resume) a sweep and return its summary as a pandas DataFrame.

    model: a model file path (or a GearTrain as read from its file). phases: {load: degrees};
    speeds: rpm (models with one drive). Timing: ``t_end`` (s) with the metric ``window``
    (default: the second half of the run, the thesis' 0.1-0.2 s of a 0.2 s run), or
    ``cycles`` and ``settle`` (engine cycles of 4 pi rad of the drive joint; the window is the
    last ``cycles``). out: the output folder. workers: local processes (default: the usable
    CPUs). scheduler: a Dask scheduler address (default: $DASK_SCHEDULER_ADDRESS; "local"
    forces local processes). case_timeout: s per case (the solver stops at it; a local
    worker that overruns it by backends.kill_grace is killed). max_retries: reruns of a case
    that killed its worker. retry_failed: recompute failed, errored and timed-out cases.
    arct, v_min, f_min: impact-impulse settings (engine_model.rattle). solver: simulate()
    settings. vary: {"NAME.ATTR": values, "START:STOP:STEP" text, or "normal(MEAN,SD)" /
    "uniform(LO,HI)"} for any numeric attribute of a mesh, bearing, load or link (full
    factorial with phases and speeds; distributions give ``samples`` builds drawn from
    ``seed``). Every case stores its impact impulse per measured cycle; ``cycles="auto"``
    adds cycles until the total's 95 % interval is within ``ci`` (default 0.05) of its mean
    or ``max_cycles`` (default 30) is reached (confidence.enough_cycles).

    Returns the summary also when cases failed (each row has its status and message); when
    no case succeeded it warns (SweepWarning), and the command exits non-zero. Ctrl-C or
    SIGTERM raise SweepInterrupted after the summary of the finished cases is written. A file
    of the model changed during the sweep raises SweepError (what was computed before is
    kept; nothing is stored from the changed file).
    """
    if scheduler is None:
        scheduler = os.environ.get("DASK_SCHEDULER_ADDRESS") or None
    if scheduler in ("local", ""):
        scheduler = None
    workers = _default_workers() if workers is None else int(workers)
    if workers < 1:
        raise SweepError(f"workers must be >= 1, got {workers}")
    if case_timeout is not None:
        case_timeout = float(case_timeout)
        if not case_timeout > 0:
            raise SweepError(f"case_timeout must be > 0 s, got {case_timeout}")
    if int(max_retries) < 0:
        raise SweepError(f"max_retries must be >= 0, got {max_retries}")
    # local workers start now: their imports (about a second) overlap the driver's own
    # (pandas) and checking the plan and the folder; the ones the missing cases do not need
    # are stopped before any case
    local = None if scheduler else LocalBackend(workers, case_timeout)
    store = None
    restore = None
    try:
        try:
            import pandas  # noqa: F401
            import pyarrow  # noqa: F401
        except ImportError:
            raise SweepError("sweeps need pandas and pyarrow for their summary: pip install "
                             "'engine-model[tables]'") from None
        plan = plan_sweep(model, phases, speeds, t_end=t_end, cycles=cycles, settle=settle,
                          window=window, arct=arct, v_min=v_min, f_min=f_min, solver=solver,
                          allow_outside=allow_outside, vary=vary, samples=samples, seed=seed,
                          ci=ci, max_cycles=max_cycles)
        store = Store(Path(out), plan)
        restore = _catch_sigterm()
        todo = []
        for case in plan.cases:
            row = store.existing(case, retry_failed)
            if row is None:
                todo.append(case)
            else:
                store.rows[case.case_id] = row
        if todo:
            backend = (local.keep(len(todo)) if local is not None
                       else DaskBackend(scheduler, case_timeout))
            local = None                            # _drive ends it
            _drive(plan, store, todo, backend, case_timeout, int(max_retries), progress)
        df = store.write_summary()
    except KeyboardInterrupt as exc:
        if store is None:
            raise
        how = "terminated (SIGTERM)" if isinstance(exc, _Terminated) else "interrupted"
        raise SweepInterrupted(how, len(store.rows), len(plan.cases), store.out) from None
    finally:
        if local is not None:     # no case was given to it (a bad input, nothing to do)
            local.kill()
        if restore is not None:
            restore()
        if store is not None:
            store.close()
    if len(df) and not (df["status"] == "ok").any():
        first = df.iloc[0]
        warnings.warn(f"all {len(df)} cases of the sweep in {store.out} failed (first: "
                      f"{first['status']}: {first['message']})", SweepWarning, stacklevel=2)
    return df


def _catch_sigterm():
    """SIGTERM as a KeyboardInterrupt of its own while the sweep runs (main thread only);
    returns the function that puts the previous handler back."""
    if threading.current_thread() is not threading.main_thread():
        return lambda: None

    def handler(signum, frame):
        raise _Terminated()
    previous = signal.signal(signal.SIGTERM, handler)
    return lambda: signal.signal(signal.SIGTERM,
                                 signal.SIG_DFL if previous is None else previous)


def _job(plan: SweepPlan, case, attempt: int, timeout) -> dict:
    return dict(case_id=case.case_id, model_file=plan.model_file, model_real=plan.model_real,
                model_sha256=plan.model_sha256, files=[list(f) for f in case.files],
                allow_outside=plan.allow_outside,
                phases=[list(p) for p in case.phases], speed_rpm=case.speed_rpm,
                t_end=case.t_end, window=list(case.window), solver=plan.solver,
                metrics=plan.metric_settings(), attempt=attempt, version=plan.version,
                vary=[list(v) for v in case.vary], build=case.build, cycles=_cycles(plan),
                auto=({k: plan.timing[k] for k in ("ci", "max_cycles")}
                      if plan.timing.get("cycles") == "auto" else None),
                timeout=timeout, hooks={k: os.environ[k] for k in HOOKS if os.environ.get(k)})


def _cycles(plan: SweepPlan):
    """Measured engine cycles of each case (None for t_end sweeps: the window is one)."""
    cycles = plan.timing.get("cycles")
    return cycles if isinstance(cycles, float) else None


def _progress_bar(total: int, initial: int, enabled: bool | None):
    try:
        from tqdm import tqdm
    except ImportError:
        return None
    disable = (not sys.stderr.isatty()) if enabled is None else not enabled
    return tqdm(total=total, initial=initial, unit="case", desc="sweep", file=sys.stderr,
                disable=disable, dynamic_ncols=True, smoothing=0.1)


def _drive(plan, store, todo, backend, case_timeout, max_retries, progress):
    """Run the missing cases through ``backend`` until each is stored; the backend is
    ended here."""
    bar = _progress_bar(len(plan.cases), len(plan.cases) - len(todo), progress)
    by_id = {c.case_id: c for c in todo}
    # longest runs first (cost grows with the simulated time): the last cases to finish
    # are short ones, so no worker idles long at the end
    pending = deque(sorted(todo, key=lambda c: -c.t_end))
    computed: dict[str, int] = {}      # computations started, per case
    crashes: dict[str, int] = {}
    failures = 0

    def finish(case, record):
        nonlocal failures
        record["attempt"] = computed.get(case.case_id, 0)
        row = store.finish(case, record)
        failures += row["status"] != "ok"
        if bar is not None:
            bar.update(1)
            if failures:
                bar.set_postfix(failed=failures, refresh=False)
        if time.monotonic() - store.last_write > SUMMARY_EVERY:
            store.write_summary()

    def handle(event):
        kind, job = event[0], event[1]
        case = by_id[job["case_id"]]
        if kind == "start":
            computed[case.case_id] = computed.get(case.case_id, 0) + 1
        elif kind == "requeue":
            pending.appendleft(case)
        elif kind == "done":
            record = event[2]
            if record["status"] == CHANGED:
                raise SweepError(f"{record['message']}; the sweep stopped (nothing was "
                                 f"stored from the changed file): restore it to resume, or "
                                 f"run the sweep again to start over with the new file")
            finish(case, record)
        elif kind == "crashed" and crashes.get(case.case_id, 0) < max_retries:
            crashes[case.case_id] = crashes.get(case.case_id, 0) + 1
            pending.appendleft(case)
        else:               # crashed too often, timed out, or an error of the backend
            if kind == "crashed":
                message = (f"the worker process died {crashes.get(case.case_id, 0) + 1} "
                           f"times running this case ({event[2]})")
            else:
                message = event[2]
            finish(case, dict(case_id=case.case_id, status=kind, message=message,
                              wall_time=None))

    try:
        while pending or backend.busy():
            while pending and backend.takes(len(pending)):
                case = pending.popleft()
                job = _job(plan, case, computed.get(case.case_id, 0) + 1, case_timeout)
                for event in backend.submit(job):
                    handle(event)
            for event in backend.poll(0.5):
                handle(event)
        backend.close()     # idle workers end on their own
    finally:
        if bar is not None:
            bar.close()
        backend.kill()
        store.write_summary()
