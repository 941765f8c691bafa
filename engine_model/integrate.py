"""The hybrid integrator: scipy Runge-Kutta steps between located contact changes.

Contract (in the manner of scipy's OdeSolver):
1. Between contact changes every mesh keeps its contact state and the right-hand side is
   smooth; one scipy solver object integrates that segment step by step.
2. After each step the event functions (contact.guards) are checked at the step's end and,
   for grazing, at the extrema of a cubic Hermite fit of each deflection (d and d' at both
   ends are known at no cost); a candidate is confirmed on the solver's dense output and its
   time found by Brent's method. The first change in the step ends the segment.
3. The new contact state is chosen from the position at a time just past the root, never from
   which event fired; boundaries carry a small hysteresis, so a restart never sits on its own
   boundary (the thesis' switching hangs there) and no re-entry is lost.
4. In free flight the step is capped so that no mesh can cross more than a fraction of its
   backlash in one step: contacts cannot hide inside one long step.
5. More than ``chatter_limit`` changes of one mesh within ``chatter_window`` seconds, a step
   size underflow or a non-finite state end the run with status -1 and a message naming the
   time and the mesh.
6. A right-hand side is non-finite when a value is inf or NaN, or when it is so large that
   the error control cannot scale it (|f_i| / (atol + rtol |x_i|) overflows: every step is
   then rejected down to a step-size underflow). Before reporting an underflow the loop looks
   at f, so that both backends name such a run a non-finite acceleration, whichever of the
   two the rounding of the stage sums meets first.
7. ``abort`` (a numpy int8 array of length 1, or None) is read before every step; another
   thread sets it to 1 to end the run with status -1 and the message ``ABORTED``. Beside
   that check the time reached goes into ``progress[0]`` (a float64 array, or None).
"""
from __future__ import annotations

import time as _time
from collections import deque
from dataclasses import asdict, dataclass, field

import numpy as np
from scipy import integrate as _ivp
from scipy.optimize import approx_fprime, brentq

from .physics.contact import contact_state, guards
from .physics.tables import graze_margin, hermite_extremes, hermite_gap
from .rhs import NonFiniteDerivative, RightHandSide, element_accelerations, kinematics
from .system import System

METHODS = {"DOP853": _ivp.DOP853, "RK45": _ivp.RK45, "RK23": _ivp.RK23,
           "Radau": _ivp.Radau, "BDF": _ivp.BDF, "LSODA": _ivp.LSODA}
IMPLICIT = (_ivp.Radau, _ivp.BDF, _ivp.LSODA)
_SAMPLES = np.linspace(0.0, 1.0, 9)[1:]
ABORTED = "aborted at t = {t:.9g} s"   # stats["aborted_at"] holds t


@dataclass(frozen=True)
class SolverSettings:
    """Integration settings; defaults documented in docs/model-format.md#solver."""
    method: str = "DOP853"
    rtol: float = 1e-6
    atol: float | None = None          # None: rtol * 1e-6 (lengths of a micrometre)
    max_step: float = np.inf           # s
    hysteresis: float = 1e-12          # m, on every contact boundary
    step_cap_fraction: float = 0.25    # of the total backlash per free-flight step
    chatter_limit: int = 50            # contact changes of one mesh ...
    chatter_window: float = 1e-6       # ... within this time (s) is chatter
    max_steps: int = 20_000_000
    output_rate: float | None = None   # samples per second kept (None: every step); the
                                       # samples at contact changes are always kept

    def absolute_tolerance(self) -> float:
        return self.rtol * 1e-6 if self.atol is None else self.atol

    def check(self) -> None:
        from .errors import EngineModelError
        if self.method not in METHODS:
            raise EngineModelError(f"unknown method '{self.method}'; choose one of "
                                   f"{', '.join(METHODS)}")
        for name in ("rtol", "max_step", "step_cap_fraction", "chatter_window"):
            if not getattr(self, name) > 0:
                raise EngineModelError(f"{name} must be > 0, got {getattr(self, name)}")
        if not (isinstance(self.chatter_limit, int) and self.chatter_limit >= 1):
            raise EngineModelError(f"chatter_limit must be a whole number >= 1, got "
                                   f"{self.chatter_limit}")
        if self.output_rate is not None and not self.output_rate > 0:
            raise EngineModelError(f"output_rate must be > 0 samples/s, got {self.output_rate}")
        if self.atol is not None and not self.atol > 0:
            raise EngineModelError(f"atol must be > 0, got {self.atol}")
        if not self.hysteresis >= 0:
            raise EngineModelError(f"hysteresis must be >= 0 m, got {self.hysteresis}")


@dataclass
class Trajectory:
    """What the integrator produced: samples (two at each contact change, before and after),
    the contact changes, statistics, and a status (0 reached t_end, -1 failed)."""
    t: np.ndarray
    x: np.ndarray
    xdot: np.ndarray
    state: np.ndarray
    event_t: np.ndarray
    event_mesh: np.ndarray
    event_from: np.ndarray
    event_to: np.ndarray
    event_rate: np.ndarray
    status: int
    message: str
    failed_mesh: str | None
    stats: dict = field(default_factory=dict)


MIN_CHUNK_ROWS = 16


def check_chunking(sink, chunk_rows: int) -> None:
    """``sink`` (a callable taking a Trajectory piece) needs ``chunk_rows`` >= MIN_CHUNK_ROWS."""
    from .errors import EngineModelError
    if sink is not None and not (isinstance(chunk_rows, int) and chunk_rows >= MIN_CHUNK_ROWS):
        raise EngineModelError(f"chunk_rows must be a whole number >= {MIN_CHUNK_ROWS}, got "
                               f"{chunk_rows!r}")


class _Recorder:
    """Keeps samples; with ``output_rate`` only one per 1/output_rate seconds, except the
    pairs at contact changes and the last sample. With a ``sink``, every ``chunk_rows``
    samples the kept ones but the last, and the contact changes so far (``events``), go to
    it as a Trajectory piece; the last stays, for the spacing test."""

    def __init__(self, output_rate: float | None = None, sink=None, chunk_rows: int = 0,
                 events: list | None = None, nmesh: int = 0):
        self.t, self.x, self.xdot, self.state = [], [], [], []
        self.spacing = 0.0 if not output_rate else 1.0 / output_rate
        self.pending = None
        self.sink, self.chunk_rows, self.nmesh = sink, chunk_rows, nmesh
        self.events = [] if events is None else events
        self.handed_events = 0

    def piece(self) -> Trajectory:
        """What is recorded, as a Trajectory (status 0, no statistics)."""
        ev = np.array(self.events, dtype=float).reshape(-1, 5)
        return Trajectory(
            t=np.array(self.t), x=np.array(self.x), xdot=np.array(self.xdot),
            state=np.array(self.state, np.int8).reshape(len(self.t), self.nmesh),
            event_t=ev[:, 0], event_mesh=ev[:, 1].astype(int),
            event_from=ev[:, 2].astype(np.int8), event_to=ev[:, 3].astype(np.int8),
            event_rate=ev[:, 4], status=0, message="", failed_mesh=None)

    def hand_out(self):
        last = (self.t.pop(), self.x.pop(), self.xdot.pop(), self.state.pop())
        self.sink(self.piece())
        self.handed_events += len(self.events)
        del self.events[:]
        self.t, self.x, self.xdot, self.state = ([v] for v in last)

    def offer(self, t, x, xdot, state):
        """A plain step end: kept if far enough from the last kept sample."""
        if self.spacing and self.t and t - self.t[-1] < self.spacing:
            self.pending = (t, np.array(x, float), np.array(xdot, float), np.array(state))
            return
        self.add(t, x, xdot, state)

    def flush(self):
        if self.pending is not None and (not self.t or self.pending[0] > self.t[-1]):
            self.add(*self.pending)

    def add(self, t, x, xdot, state):
        self.pending = None
        if self.sink is not None and len(self.t) >= self.chunk_rows - 1:
            self.hand_out()
        self.t.append(t)
        self.x.append(np.array(x, float))
        self.xdot.append(np.array(xdot, float))
        self.state.append(np.array(state, np.int8))


def unscalable_derivative(f: np.ndarray, x: np.ndarray, nv: int, rtol: float,
                          atol: float) -> int:
    """The first component whose derivative the error control cannot scale (f_i over
    atol + rtol |x_i| not finite), accelerations first, then speeds, then the energies;
    -1 if none (principle 6)."""
    with np.errstate(all="ignore"):
        scaled = f / (atol + rtol * np.abs(x))
    order = np.r_[nv:2 * nv, 0:nv, 2 * nv:len(f)]
    bad = order[~np.isfinite(scaled[order])]
    return int(bad[0]) if bad.size else -1


def difference_jacobian(rhs, scale: float):
    """df/dx for the implicit methods by forward differences with a fixed step per
    component, sqrt(eps) max(|x_i|, scale) (scale = atol / rtol: the size the tolerances
    treat as small). scipy's own num_jac adapts each column's step and grows it tenfold
    per call where the column changes nothing (the energy accumulators, a driven joint's
    unused slot) until it overflows and the Jacobian turns NaN (seen with the journal
    bearings' stiff film, docs/countermeasures.md)."""
    root_eps = np.sqrt(np.finfo(float).eps)

    def jacobian(t, x):
        return approx_fprime(x, lambda z: rhs(t, z), root_eps * np.maximum(np.abs(x), scale))
    return jacobian


def integrate(sys: System, t_start: float, t_end: float, settings: SolverSettings,
              abort: np.ndarray | None = None, sink=None, chunk_rows: int = 0,
              progress: np.ndarray | None = None) -> Trajectory:
    """The hybrid integration (the module's contract). ``sink`` (a callable, or None):
    receives the run in Trajectory pieces of up to ``chunk_rows`` samples and their contact
    changes, in order, while it runs; the returned Trajectory then holds the rest. The
    integration does not depend on it. ``progress``: see the module's contract."""
    settings.check()
    check_chunking(sink, chunk_rows)
    wall = _time.perf_counter()
    method = METHODS[settings.method]
    h_hyst = settings.hysteresis
    half = sys.mesh_half_backlash
    switching = sys.mesh_switching
    two, drive_flank = sys.mesh_two_sided, sys.mesh_drive_flank
    if np.any(switching & two & (half <= 2 * h_hyst)):
        from .errors import EngineModelError
        j = int(np.flatnonzero(switching & two & (half <= 2 * h_hyst))[0])
        raise EngineModelError(f"mesh '{sys.mesh_names[j]}': backlash must exceed four times "
                               f"the hysteresis ({4 * h_hyst:g} m)")
    margin = np.where(two, 0.05 * half, 1e-3 * np.maximum(half, 1e-6))
    atol = settings.absolute_tolerance()

    x = sys.initial_state()
    k = kinematics(sys, t_start, x)
    state = np.where(switching, contact_state(k.d, k.d_back, half, two, drive_flank),
                     1).astype(np.int8)
    rhs = RightHandSide(sys, state)
    events: list[tuple[float, int, int, int, float]] = []
    rec = _Recorder(settings.output_rate, sink, chunk_rows, events, sys.nmesh)
    try:
        f_start = rhs(t_start, x)
        rec.add(t_start, x, f_start, state)
        acc = element_accelerations(sys, t_start, k, f_start)
    except NonFiniteDerivative as exc:
        from .errors import EngineModelError
        raise EngineModelError(f"the initial state gives a non-finite acceleration "
                               f"(joint '{sys.joint_names[exc.index % sys.nv]}')") from None
    recent = [deque(maxlen=settings.chatter_limit) for _ in range(sys.nmesh)]
    status, message, failed_mesh = 0, "reached t_end", None
    nsteps, segments, aborted_at = 0, 1, None

    def step_cap(k):
        free = switching & two & (rhs.state == 0)
        if not np.any(free):
            return settings.max_step
        speed = np.maximum(np.maximum(np.abs(k.rate[free]), np.abs(k.rate_back[free])), 1e-300)
        return min(settings.max_step, float(np.min(settings.step_cap_fraction * 2 * half[free]
                                                   / speed)))

    implicit = dict(jac=difference_jacobian(rhs, atol / settings.rtol)) \
        if method in IMPLICIT else {}

    def new_solver(t0, x0, first):
        span = t_end - t0
        return method(rhs, t0, x0, t_end, rtol=settings.rtol, atol=atol,
                      max_step=step_cap(k), first_step=None if first is None
                      else min(first, span), **implicit)

    try:
        solver = new_solver(t_start, x, None) if t_end > t_start else None
        while solver is not None and solver.status == "running":
            if nsteps >= settings.max_steps:
                status, message = -1, f"more than {settings.max_steps} steps"
                break
            if progress is not None:
                progress[0] = solver.t
            if abort is not None and abort[0]:
                status, message = -1, ABORTED.format(t=solver.t)
                aborted_at = float(solver.t)
                break
            solver.max_step = step_cap(k)
            t_old, k_old, acc_old = solver.t, k, acc
            step_message = solver.step()
            nsteps += 1
            if solver.status == "failed":
                f_now = solver.f if hasattr(solver, "f") else rhs(solver.t, solver.y)
                bad = unscalable_derivative(f_now, solver.y, sys.nv, settings.rtol, atol)
                if bad >= 0:
                    raise NonFiniteDerivative(float(solver.t), bad)
                status, message = -1, f"step failed at t = {solver.t:.9g} s: {step_message}"
                break
            t_new, x_new = solver.t, solver.y
            if not np.all(np.isfinite(x_new)):
                bad = int(np.flatnonzero(~np.isfinite(x_new))[0]) % sys.nv
                status = -1
                message = (f"non-finite state at t = {t_new:.9g} s (joint "
                           f"'{sys.joint_names[bad]}')")
                break
            k = kinematics(sys, t_new, x_new)
            f_new = solver.f if hasattr(solver, "f") else None
            acc = (element_accelerations(sys, t_new, k, f_new) if f_new is not None
                   else (np.full(sys.nmesh, np.nan),) * 2)
            g1, g2 = guards(rhs.state, k.d, k.d_back, half, h_hyst, switching, two,
                            drive_flank)
            h = t_new - t_old
            gap = np.maximum(hermite_gap(k_old.d, k.d, k_old.rate, k.rate, acc_old[0], acc[0], h),
                             hermite_gap(k_old.d_back, k.d_back, k_old.rate_back, k.rate_back,
                                         acc_old[1], acc[1], h))
            # the guards are compared with the cubic's reach on (t_old, t_new]: the start
            # is the step before's end; the event search samples at its extremes
            _, _, s_hi, s_lo, hi, lo = hermite_extremes(k_old.d, k.d, k_old.rate, k.rate, h)
            _, _, s_hib, s_lob, hib, lob = hermite_extremes(k_old.d_back, k.d_back,
                                                            k_old.rate_back, k.rate_back, h)
            e1 = np.maximum(*guards(rhs.state, hi, hib, half, h_hyst, switching, two,
                                    drive_flank))
            e2 = np.maximum(*guards(rhs.state, lo, lob, half, h_hyst, switching, two,
                                    drive_flank))
            suspect = (np.maximum(g1, g2) >= 0) | (np.maximum(e1, e2) > -graze_margin(margin, gap))
            found = None
            if np.any(suspect):
                extra = np.concatenate([s_hi[suspect], s_lo[suspect], s_hib[suspect],
                                        s_lob[suspect]])
                found = _locate(sys, rhs, solver, t_old, t_new, suspect, h_hyst, extra)
            if found is None:
                rec.offer(t_new, x_new, f_new if f_new is not None else rhs(t_new, x_new),
                          rhs.state)
                continue
            t_e, x_e = found
            old = rhs.state.copy()
            rec.add(t_e, x_e, rhs(t_e, x_e), old)
            k = kinematics(sys, t_e, x_e)
            g1, g2 = guards(old, k.d, k.d_back, half, h_hyst, switching, two, drive_flank)
            fired = np.flatnonzero((g1 >= 0) | (g2 >= 0))
            new = old.copy()
            new[fired] = contact_state(k.d[fired], k.d_back[fired], half[fired], two[fired],
                                       drive_flank[fired])
            for j in fired:
                flank = new[j] if new[j] != 0 else old[j]
                rate = k.rate_back[j] if flank < 0 else k.rate[j]
                events.append((t_e, int(j), int(old[j]), int(new[j]), float(rate)))
                recent[j].append(t_e)
                if (len(recent[j]) == settings.chatter_limit
                        and t_e - recent[j][0] < settings.chatter_window):
                    status, failed_mesh = -1, sys.mesh_names[j]
                    message = (f"contact chatter at t = {t_e:.9g} s on mesh '{failed_mesh}': "
                               f"{settings.chatter_limit} contact changes within "
                               f"{settings.chatter_window:g} s")
            rhs.state = new
            f_e = rhs(t_e, x_e)
            rec.add(t_e, x_e, f_e, new)
            acc = element_accelerations(sys, t_e, k, f_e)
            if status:
                break
            segments += 1
            last_h = max(t_e - t_old, (t_new - t_old) * 1e-3)
            solver = new_solver(t_e, x_e, last_h) if t_e < t_end else None

    except NonFiniteDerivative as exc:   # inf or NaN: a stepper would loop on it
        status = -1
        message = (f"non-finite acceleration at t = {exc.t:.9g} s (joint "
                   f"'{sys.joint_names[exc.index % sys.nv]}')")
    rec.flush()
    if progress is not None and rec.t:
        progress[0] = rec.t[-1]
    stats = dict(nsteps=nsteps, nfev=rhs.nfev, segments=segments,
                 contact_changes=len(events) + rec.handed_events,
                 wall_time=_time.perf_counter() - wall, settings=asdict(settings),
                 atol_used=atol)
    if aborted_at is not None:
        stats["aborted_at"] = aborted_at
    traj = rec.piece()
    traj.status, traj.message, traj.failed_mesh, traj.stats = status, message, failed_mesh, stats
    return traj


def _locate(sys, rhs, solver, t_old, t_new, suspect, h_hyst, extra):
    """Earliest guard crossing in (t_old, t_new] on the dense output, or None. Each suspect
    element's guards are sampled at fixed fractions of the step and at that element's own
    Hermite extrema (``extra``: four blocks, one entry per suspect element each), where a
    grazing contact peaks; its first crossing is bracketed there and found by Brent's
    method, and the earliest over the elements wins."""
    dense = solver.dense_output()
    half, switching = sys.mesh_half_backlash, sys.mesh_switching
    elements = np.flatnonzero(suspect)
    own = extra.reshape(4, elements.size).T       # (suspect elements, 4) fractions
    inside = own[(own > 0) & (own < 1)]
    fractions = np.unique(np.concatenate([_SAMPLES, inside]))
    times = t_old + (t_new - t_old) * fractions
    xs = dense(times).T                       # (n, nstate)
    two, drive_flank = sys.mesh_two_sided, sys.mesh_drive_flank
    kin = kinematics(sys, times, xs)          # (n, nmesh)
    g1, g2 = guards(rhs.state[None, :], kin.d, kin.d_back, half, h_hyst, switching, two,
                    drive_flank)
    best = None
    for k, j in enumerate(elements):
        mine = own[k][(own[k] > 0) & (own[k] < 1)]
        rows = np.searchsorted(fractions, np.unique(np.concatenate([_SAMPLES, mine])))
        hit = (g1[rows, j] >= 0) | (g2[rows, j] >= 0)
        if not hit.any():
            continue
        r = int(np.argmax(hit))
        a = t_old if r == 0 else times[rows[r - 1]]
        if best is not None and a >= best:    # no earlier root in this element
            continue
        b = times[rows[r]]
        which = 0 if g1[rows[r], j] >= 0 else 1

        def g(t, j=j, which=which):
            kj = kinematics(sys, t, dense(t))
            pair = guards(rhs.state[j:j + 1], kj.d[j:j + 1], kj.d_back[j:j + 1], half[j:j + 1],
                          h_hyst, switching[j:j + 1], two[j:j + 1],
                          drive_flank[j:j + 1])
            return float(pair[which][0])
        ga = g(a)
        if ga >= 0:       # only possible at a = t_old through round-off
            root = a
        else:
            root = brentq(g, a, b, xtol=1e-15, rtol=4 * np.finfo(float).eps)
            step = max(abs(root), 1.0) * 4 * np.finfo(float).eps
            while g(root) < 0 and root < b:
                root = min(b, root + step)
                step *= 2
        best = root if best is None else min(best, root)
    return None if best is None else (best, dense(best))
