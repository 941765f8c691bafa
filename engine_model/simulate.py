"""``simulate(model, t_end)``: build the flat system, integrate, and compute the outputs."""
from __future__ import annotations

import contextlib
import numbers
import threading

import numpy as np

from .integrate import SolverSettings, integrate
from .model import GearTrain
from .run import Run
from .run_assembly import assemble_run, trim  # noqa: F401  (trim: importable from here)
from .system import build_system


BACKENDS = ("auto", "scipy", "compiled")
RECORDS = ("all", "window")


def resolve_backend(backend: str, method: str = "DOP853") -> str:
    """"auto" is the compiled loop when numba is installed and the method is DOP853 (the
    one it implements), else scipy; "scipy" and "compiled" are taken as given. The compiled
    loop runs models with pendulum absorbers too (their varying mass blocks are planar,
    engine_model/mass_blocks.py) and hands a non-planar varying mass matrix to scipy."""
    from .errors import EngineModelError
    if backend not in BACKENDS:
        raise EngineModelError(f"unknown backend '{backend}'; choose one of "
                               f"{', '.join(BACKENDS)}")
    if backend != "auto":
        return backend
    if method != "DOP853":
        return "scipy"
    import importlib.util
    return "compiled" if importlib.util.find_spec("numba") is not None else "scipy"


def simulate(model: GearTrain, t_end: float | None = None, *, t_start: float = 0.0,
             rtol: float = 1e-6, atol: float | None = None, method: str = "DOP853",
             max_step: float = np.inf, backend: str = "auto", check: bool = True,
             speed_rpm: float | tuple[float, float] | None = None,
             duration: float | None = None, cycles: float | None = None, settle: float = 0.0,
             window: tuple[float, float] | None = None, record: str = "all",
              initial: str = "file", time_limit: float | None = None, progress=False,
              sink=None, chunk_rows: int = 4096, keep: str = "full",
             keep_rate: float | None = None, keep_from: float | None = None,
             **settings) -> Run:
    """Integrate ``model`` from ``t_start`` to ``t_end`` (s) and return a Run.

    For engine models (one drive): ``speed_rpm`` runs the drive at that speed (its {rpm}
    tables read for it), and ``cycles``/``settle`` give t_end = (settle + cycles) engine
    cycles of two drive revolutions each; ``run.meta["window"]`` is then the measured part
    (after ``settle`` cycles). ``speed_rpm=(n0, n1)`` with ``duration`` S (s) is a run-up
    (a run-down when n0 > n1): the drive's mean speed ramps linearly from n0 to n1 over
    t_start .. t_start + S, its and the loads' {rpm} tables interpolated in speed between
    the speeds they exist for (engine_model/runup.py; ``run.meta["run_up"]`` says which,
    ``run.drive_speed_rpm`` is n(t)). Otherwise ``window`` (t0, t1) in s may name the measured part
    (default: the whole run). ``initial``: "file" (the default) starts from the model's
    ``<em:initial>`` positions and velocities; "static" from the static equilibrium of the
    free joints at t_start under the loads' cycle means, drives held, meshes on the flank
    their load presses, every joint at its nominal speed (engine_model/equilibrium.py);
    a Run of the same model continues it from its final state (t_start = its last time).

    rtol, atol, method (a scipy Runge-Kutta or implicit method name) and max_step (s) go to
    the stepper; further SolverSettings fields (hysteresis, step_cap_fraction, chatter_limit,
    chatter_window, output_rate) may be given by name. ``backend``: "scipy" (the reference:
    scipy's steppers driven from Python), "compiled" (the same method and event semantics
    in a compiled loop) or "auto" (the default: compiled when numba is installed and the
    method is DOP853, else scipy; ``run.stats["backend"]`` says which ran). ``record``:
    "all" keeps every sample; "window" drops the samples and contact changes before the
    measured window (the settling cycles), keeping the last sample before it. With
    ``check`` a failed run raises SolverError; otherwise the partial Run is returned with
    ``status == -1`` and its message. ``time_limit`` (wall seconds of the integration) ends
    it before the next step after that time, on either backend, with the message
    "time limit of T s exceeded at t = ... s". ``progress``: True (stderr) or a text
    stream shows a progress bar of the simulated time (tqdm, read from the loop's clock).

    ``sink`` (a callable, or None): receives the run while it runs, as Runs of up to
    ``chunk_rows`` consecutive samples with their contact changes (in order, each sample
    once); the returned Run is then the rest, after the last piece given. The integration
    does not depend on it (engine_model/streaming.py writes a long run to a file with it).

    ``keep`` (results.KEEPS): "full" (the default) computes every output at every sample;
    "decimated" or "metrics" the energies and the load torques only at the samples a file
    of that keep keeps (results.kept_samples at ``keep_rate``, samples/s, default
    results.DECIMATED_RATE, from ``keep_from`` s on when given; NaN at the others), for a
    caller that writes such a file (save_run or run_image with that keep, rate and start).
    """
    from .errors import EngineModelError, SolverError
    if time_limit is not None and (isinstance(time_limit, bool) or not (
            isinstance(time_limit, numbers.Real) and 0 < time_limit < np.inf)):
        raise EngineModelError(f"time_limit must be a positive finite number of seconds, "
                               f"got {time_limit!r}")
    run_up = None
    if isinstance(speed_rpm, (tuple, list)):
        from .runup import RunUp
        if len(speed_rpm) != 2:
            raise EngineModelError(f"a run-up's speed_rpm is (start, end) in rpm, got "
                                   f"{speed_rpm!r}")
        if cycles is not None or t_end is not None:
            raise EngineModelError("a run-up lasts its duration: give duration (s), not "
                                   "t_end or cycles")
        if duration is None:
            raise EngineModelError("a run-up needs duration (s)")
        run_up = RunUp(*speed_rpm, duration)
        t_end = t_start + run_up.duration
    elif duration is not None:
        raise EngineModelError("duration goes with a run-up, speed_rpm=(start, end); give "
                               "t_end for a run at one speed")
    elif speed_rpm is not None:
        model = model.with_speed(speed_rpm)
    if cycles is not None:
        if t_end is not None:
            raise EngineModelError("give t_end or cycles, not both")
        if window is not None:
            raise EngineModelError("with cycles the window is the last cycles; do not give "
                                   "window")
        if not (cycles > 0 and settle >= 0):
            raise EngineModelError(f"cycles must be > 0 and settle >= 0, got {cycles}, {settle}")
        period = model.cycle_time
        t_end = t_start + (settle + cycles) * period
        window = (t_start + settle * period, t_end)
    if t_end is None:
        raise EngineModelError("give t_end (s) or cycles")
    if not (np.isfinite(t_end) and t_end > t_start):
        raise EngineModelError(f"t_end must be > t_start ({t_start} s), got {t_end}")
    if window is not None:
        window = (float(window[0]), float(window[1]))
        if not (t_start <= window[0] < window[1] <= t_end):
            raise EngineModelError(f"window {window[0]:g} .. {window[1]:g} s must lie inside "
                                   f"the run ({t_start:g} .. {t_end:g} s)")
    options = SolverSettings(method=method, rtol=rtol, atol=atol, max_step=max_step, **settings)
    backend = resolve_backend(backend, method)
    if record not in RECORDS:
        raise EngineModelError(f"unknown record '{record}'; choose one of {', '.join(RECORDS)}")
    if sink is not None and record != "all":
        raise EngineModelError("a sink receives every sample: record must be 'all'")
    from .results import check_keep, check_keep_from
    check_keep(keep, keep_rate, "keep_rate")
    if keep_rate is not None and keep != "decimated":
        raise EngineModelError(f"keep_rate applies to keep 'decimated' only, not '{keep}'")
    keep_from = check_keep_from(keep_from, keep)
    if sink is not None and keep != "full":
        raise EngineModelError("a sink receives every sample: keep must be 'full'")
    if run_up is not None:
        from .runup import ramped, speed_note
        model, sys, grid = ramped(model, run_up, build_system, float(t_start))
    else:
        sys = build_system(model)
    if initial == "static":              # engine_model/equilibrium.py
        from .equilibrium import static_start
        sys = static_start(sys, float(t_start))
    elif isinstance(initial, Run):       # continue a run from its final state
        sys = continued(sys, initial, float(t_start))
    elif initial != "file":
        raise EngineModelError(f"unknown initial '{initial}'; choose 'file' or 'static'")
    if backend == "compiled":
        from .compiled import integrate_compiled as integrator
    else:
        integrator = integrate
    pieces = None if sink is None else (lambda piece: sink(assemble_run(model, sys, piece)))
    with abort_after(time_limit) as abort, progress_bar(progress, t_start, t_end) as clock:
        traj = integrator(sys, float(t_start), float(t_end), options, abort, pieces,
                          chunk_rows, clock)
    traj.stats.setdefault("backend", "scipy")
    if "aborted_at" in traj.stats:
        traj.message = (f"time limit of {time_limit:g} s exceeded at t = "
                        f"{traj.stats['aborted_at']:.9g} s")
    if record == "window" and window is not None:
        traj = trim(traj, window[0])
    run = assemble_run(model, sys, traj, keep, keep_rate, keep_from)
    if keep_from is not None:            # what run_image must be given for these rows
        run.meta["keep_from"] = keep_from
    run.meta["window"] = list(window) if window else [float(t_start), float(t_end)]
    run.meta["speed_rpm"] = model.speed_rpm if run_up is None else None
    if run_up is not None:
        run.meta["run_up"] = dict(start_rpm=float(run_up.start_rpm),
                                  end_rpm=float(run_up.end_rpm),
                                  duration=float(run_up.duration), t_start=float(t_start),
                                  speed_tables_rpm=[int(g) for g in grid],
                                  note=speed_note(grid))
    if check and run.status != 0:
        raise SolverError(traj.message, None, None)
    return run


@contextlib.contextmanager
def abort_after(seconds: float | None):
    """An abort flag for the integrators (integrate.py principle 7) that a timer thread sets
    after ``seconds`` of wall time (None: never). A flag, because the compiled loop runs
    without the GIL, where no Python exception reaches it."""
    flag = np.zeros(1, np.int8)
    timer = None if seconds is None else threading.Timer(float(seconds), flag.fill, (1,))
    if timer is not None:
        timer.daemon = True
        timer.start()
    try:
        yield flag
    finally:
        if timer is not None:
            timer.cancel()


@contextlib.contextmanager
def progress_bar(show, t_start: float, t_end: float):
    """A float64[1] clock the integrators write the time reached into (integrate.py
    principle 7) and, when ``show`` (True: stderr, or a text stream), a tqdm bar of the
    simulated time that a thread updates from it (the compiled loop runs without the GIL,
    so the loop cannot call the bar)."""
    clock = np.full(1, float(t_start))
    if not show:
        yield clock
        return
    import sys as _sys

    from tqdm import tqdm
    span = float(t_end) - float(t_start)
    bar = tqdm(total=span, file=_sys.stderr if show is True else show, desc="simulate",
               bar_format="{desc}: {percentage:3.0f}%|{bar}| {n:.4g}/{total:.4g} s simulated "
               "[{elapsed}<{remaining}]", mininterval=0.5)
    done = threading.Event()

    def follow():
        while not done.wait(0.25):
            bar.update(min(float(clock[0]) - t_start, span) - bar.n)
    thread = threading.Thread(target=follow, daemon=True)
    thread.start()
    try:
        yield clock
    finally:
        done.set()
        thread.join()
        bar.update(min(float(clock[0]) - t_start, span) - bar.n)
        bar.close()


def continued(sys, run: Run, t_start: float):
    """``sys`` starting at ``t_start`` from ``run``'s final positions and velocities (the run
    of the same model that ended there): the nominal rotation q0 + omega_nom t is moved so
    that it passes through the final positions at t_start."""
    import dataclasses
    from .errors import EngineModelError
    if run.joint_names != sys.joint_names or float(run.t[-1]) != t_start:
        raise EngineModelError(f"initial: a Run continues only the same model from its last "
                               f"time ({float(run.t[-1]):.9g} s), got t_start {t_start:.9g} s")
    q0 = np.asarray(run.positions[-1] - sys.omega_nominal * t_start)
    v0 = np.array(run.velocities[-1])
    q0.setflags(write=False)
    v0.setflags(write=False)
    return dataclasses.replace(sys, q0=q0, v0=v0)
