"""``integrate_compiled``: integrate.py's contract, run by the compiled loop in kernels.py.

Same arguments, same `Trajectory` (samples, events, status, message, failed_mesh, stats)
and the same semantics (see integrate.py's docstring). What differs:
- method: DOP853 only; another ``settings.method`` raises EngineModelError (a silent
  fallback would make a benchmark or a sweep measure something else than it says);
- a configuration-dependent mass matrix whose varying blocks are not planar trees
  (``sys.mass_blocks`` None, engine_model/mass_blocks.py) runs on the scipy path
  (engine_model.integrate.integrate), and ``stats["backend"]`` says so;
- ``stats["backend"]`` is "compiled" otherwise.
"""
from __future__ import annotations

import ctypes
import time as _time
import warnings
from dataclasses import asdict

import numpy as np

from ..errors import EngineModelError
from ..integrate import ABORTED, SolverSettings, Trajectory, check_chunking, integrate
from ..system import System
from . import kernels
from .pack import pack

TOO_SMALL_STEP = "Required step size is less than spacing between numbers."
FALLBACK_NOTE = ("scipy (the compiled backend's fallback: the mass matrix depends on the "
                 "configuration)")
_EPS = np.finfo(float).eps
# kernels.hand_out's callback: T, X, XD, S, E (row 0 on), samples, contact changes
SINK_CALLBACK = ctypes.CFUNCTYPE(ctypes.c_int32, *[ctypes.c_void_p] * 5, ctypes.c_int64,
                                 ctypes.c_int64)
PACK_MEMO = 4           # Systems whose flat buffers are kept (build_system memoises Systems)
_PACKED: list = []      # (System, F, I), newest last; the System held, so its id stays its


def packed(sys: System) -> tuple[np.ndarray, np.ndarray]:
    """pack(sys), once per System object (a System is frozen; the kernels only read F, I)."""
    for entry in _PACKED:
        if entry[0] is sys:
            return entry[1], entry[2]
    F, I = pack(sys)
    _PACKED.append((sys, F, I))
    del _PACKED[:-PACK_MEMO]
    return F, I


def integrate_compiled(sys: System, t_start: float, t_end: float, settings: SolverSettings,
                        abort: np.ndarray | None = None, sink=None,
                        chunk_rows: int = 0,
                        progress: np.ndarray | None = None) -> Trajectory:
    """Integrate ``sys`` from ``t_start`` to ``t_end`` (s) as integrate.integrate does;
    ``abort`` as there (a numpy int8 array of length 1 that another thread may set to 1:
    the compiled loop runs without the GIL, so only such a flag can stop it); ``sink`` and
    ``chunk_rows`` as there (the compiled loop hands its buffers out, kernels.hand_out);
    ``progress`` as there (a float64 array of length 1 the loop writes the time reached
    into)."""
    settings.check()
    check_chunking(sink, chunk_rows)
    if abort is None:
        abort = np.zeros(1, np.int8)
    elif not (isinstance(abort, np.ndarray) and abort.dtype == np.int8 and abort.shape == (1,)):
        raise EngineModelError("abort must be a numpy int8 array of length 1")
    if progress is None:
        progress = np.zeros(1)
    elif not (isinstance(progress, np.ndarray) and progress.dtype == np.float64
              and progress.shape == (1,)):
        raise EngineModelError("progress must be a numpy float64 array of length 1")
    if settings.method != "DOP853":
        raise EngineModelError(f"the compiled backend supports method 'DOP853' only, got "
                               f"'{settings.method}'; use backend 'scipy' for other methods")
    if not sys.constant_mass and sys.mass_blocks is None:
        traj = integrate(sys, t_start, t_end, settings, abort, sink, chunk_rows, progress)
        traj.stats["backend"] = f"{FALLBACK_NOTE[:-1]}: {sys.mass_blocks_note})"
        return traj
    wall = _time.perf_counter()
    h_hyst = settings.hysteresis
    half, switching, two = sys.mesh_half_backlash, sys.mesh_switching, sys.mesh_two_sided
    narrow = switching & two & (half <= 2 * h_hyst)
    if np.any(narrow):
        j = int(np.flatnonzero(narrow)[0])
        raise EngineModelError(f"mesh '{sys.mesh_names[j]}': backlash must exceed four times "
                               f"the hysteresis ({4 * h_hyst:g} m)")
    atol = settings.absolute_tolerance()
    rtol = settings.rtol
    if rtol < 100 * _EPS:                       # scipy validate_tol
        warnings.warn(f"At least one element of `rtol` is too small. Setting "
                      f"`rtol = np.maximum(rtol, {100 * _EPS})`.", stacklevel=2)
        rtol = 100 * _EPS
    spacing = 0.0 if not settings.output_rate else 1.0 / settings.output_rate
    F, I = packed(sys)
    handed = [0]            # events handed out to the sink
    failure = []            # what the sink raised (the loop then stops)
    x0 = np.ascontiguousarray(sys.initial_state(), dtype=np.float64)

    def take(T, X, XD, S, E, rows, nev):
        try:
            handed[0] += nev
            sink(trajectory_piece(sys, rows_at(T, (rows,), ctypes.c_double),
                                  rows_at(X, (rows, len(x0)), ctypes.c_double),
                                  rows_at(XD, (rows, len(x0)), ctypes.c_double),
                                  rows_at(S, (rows, sys.nmesh), ctypes.c_int8),
                                  rows_at(E, (nev, 5), ctypes.c_double)))
        except BaseException as exc:           # a C callback cannot raise
            failure.append(exc)
            return 1
        return 0
    callback = SINK_CALLBACK(take)             # kept alive until the loop returns
    (T, X, XD, S, nrec, E, nev, status, fail_t, fail_index, fail_mesh, nsteps, nfev,
     segments, tally) = kernels.integrate(
        F, I, x0, float(t_start), float(t_end), float(rtol), float(atol),
        float(settings.max_step), float(h_hyst), float(settings.step_cap_fraction),
        int(settings.chatter_limit), float(settings.chatter_window), int(settings.max_steps),
        float(spacing), abort, progress, int(chunk_rows) if sink is not None else 0,
        ctypes.cast(callback, ctypes.c_void_p).value)
    if failure:
        raise failure[0]
    if status == kernels.INITIAL_NON_FINITE:
        raise EngineModelError(f"the initial state gives a non-finite acceleration "
                               f"(joint '{sys.joint_names[fail_index]}')")
    # copies: the buffers may be up to twice as long as what was recorded
    piece = trajectory_piece(sys, T[:nrec], X[:nrec], XD[:nrec], S[:nrec], E[:nev])
    del T, X, XD, S, E
    message, failed_mesh = "reached t_end", None
    if status == kernels.MAX_STEPS:
        message = f"more than {settings.max_steps} steps"
    elif status == kernels.STEP_FAILED:
        message = f"step failed at t = {fail_t:.9g} s: {TOO_SMALL_STEP}"
    elif status == kernels.NON_FINITE:
        message = (f"non-finite state at t = {fail_t:.9g} s (joint "
                   f"'{sys.joint_names[fail_index]}')")
    elif status == kernels.NON_FINITE_RHS:
        message = (f"non-finite acceleration at t = {fail_t:.9g} s (joint "
                   f"'{sys.joint_names[fail_index]}')")
    elif status == kernels.ABORTED:
        message = ABORTED.format(t=fail_t)
    elif status == kernels.CHATTER:
        message = (f"contact chatter at t = {fail_t:.9g} s on mesh "
                   f"'{sys.mesh_names[fail_index]}': {settings.chatter_limit} contact "
                   f"changes within {settings.chatter_window:g} s")
    if fail_mesh >= 0:
        failed_mesh = sys.mesh_names[fail_mesh]
    stats = dict(nsteps=int(nsteps), nfev=int(nfev), segments=int(segments),
                 contact_changes=len(piece.event_t) + handed[0],
                 wall_time=_time.perf_counter() - wall,
                 settings=asdict(settings), atol_used=atol, backend="compiled",
                 work={name: int(v) for name, v in zip(kernels.TALLY_NAMES, tally)})
    if status == kernels.ABORTED:
        stats["aborted_at"] = float(fail_t)
    piece.status = 0 if status == kernels.OK else -1
    piece.message, piece.failed_mesh, piece.stats = message, failed_mesh, stats
    return piece


def rows_at(address: int | None, shape: tuple, ctype) -> np.ndarray:
    """A C-ordered array of ``shape`` and ``ctype`` viewing memory at ``address`` (one of
    the loop's buffers: valid during the callback only)."""
    size = int(np.prod(shape))
    if size == 0:
        return np.zeros(shape, np.dtype(ctype))
    return np.ctypeslib.as_array((ctype * size).from_address(address)).reshape(shape)


def trajectory_piece(sys: System, T, X, XD, S, E) -> Trajectory:
    """Copies of recorded rows (samples T, X, XD, S; events E of 5 columns) as a
    Trajectory (status 0, no statistics)."""
    return Trajectory(
        t=T.copy(), x=X.copy(), xdot=XD.copy(), state=S.reshape(len(T), sys.nmesh).copy(),
        event_t=E[:, 0].copy(), event_mesh=E[:, 1].astype(int),
        event_from=E[:, 2].astype(np.int8), event_to=E[:, 3].astype(np.int8),
        event_rate=E[:, 4].copy(), status=0, message="", failed_mesh=None)
