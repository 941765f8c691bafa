"""Rattle metrics of a finished Run: impacts, impact impulse (thesis ch. 4.1), mesh statistics.

Definitions (docs/rattle.md gives the reasons for the default values):

* An **impact** on a mesh is a contact change from apart (state 0) to contact (+1 drive flank,
  -1 back flank): the run's contact events with ``before == 0`` and ``after != 0``. Its
  **entry velocity** is |d'(t_i)| (m/s) and its **flank** the state it enters.
* Its **impulse** is the integral of |F| dt (N s) from t_i to t_i + min(ARCT, duration of that
  contact); the contact ends at the mesh's next contact event (or at the end of the run).
* It **counts** when its entry velocity >= ``v_min`` and the peak |F| in that window >= ``f_min``.
* The **impact impulse** of a mesh over an analysis window [t0, t1) is the sum over counted
  impacts starting in the window; the **total** is the sum over meshes.

The integrals come from a dense output, not from the sparse samples: between two samples in
one contact state, d(t) is the quintic Hermite through d, d' and d'' at both ends (all three
are stored per sample), and F = k (d - s b) + c d'(t) with d'(t) its derivative, so F is a
quintic in t on each sample interval. Its integral is taken by 7-point Gauss-Legendre on every
piece between the interval's ends, the ARCT end and the real roots of F (exact for |F| and
F^2 of this quintic). F is the solver's own law (physics.contact.contact_force) with the
parameters the run carries (Run.parameters), never a refit; it must reproduce every stored
force. A stiffness that varies along the run (per-tooth variation) is the law's k f(theta)
at every sample, interpolated linearly in time between samples (F is then of degree 6).
"""
from __future__ import annotations

from collections.abc import Mapping
from dataclasses import asdict, dataclass, field

import numpy as np

from .rattle_dense import (GL_NODES, GL_WEIGHTS, ContactLaw, DenseRows, MeshDense, RattleError,
                           contact_law, contact_laws, dense_rows, integrals, mesh_dense,
                           peaks, polyval, sample_intervals, state_jumps)
from .run import FLANK_NAMES, Run

# ContactLaw, MeshDense, RattleError, contact_law and mesh_dense are part of this module's API

ARCT_DEFAULT = 0.2e-3   # s: the first force half-wave of the thesis meshes (docs/rattle.md)
V_MIN_DEFAULT = 0.01    # m/s: below, the teeth settle onto their load rather than strike
F_MIN_DEFAULT = 10.0    # N: below, the contact is a touch, not a blow


# --- settings --------------------------------------------------------------------------
@dataclass(frozen=True)
class RattleSettings:
    """Impact-impulse parameters: ARCT (s), v_min (m/s), f_min (N), and the analysis window
    (t0, t1) in s (None: the whole run). Every report states them (``describe``)."""
    arct: float = ARCT_DEFAULT
    v_min: float = V_MIN_DEFAULT
    f_min: float = F_MIN_DEFAULT
    window: tuple[float, float] | None = None

    def __post_init__(self):
        for name, low, strict in (("arct", 0.0, True), ("v_min", 0.0, False),
                                  ("f_min", 0.0, False)):
            value = getattr(self, name)
            try:
                value = float(value)
            except (TypeError, ValueError):
                raise RattleError(f"{name} must be a number, got {value!r}") from None
            if not np.isfinite(value) or (value <= low if strict else value < low):
                raise RattleError(f"{name} must be {'>' if strict else '>='} {low:g}, "
                                  f"got {value}")
            object.__setattr__(self, name, value)
        if self.window is not None:
            object.__setattr__(self, "window", check_window(self.window))

    def describe(self) -> str:
        win = ("whole run" if self.window is None
               else f"window {self.window[0]:.6g} .. {self.window[1]:.6g} s")
        return (f"ARCT = {self.arct * 1e3:.6g} ms, v_min = {self.v_min:.6g} m/s, "
                f"f_min = {self.f_min:.6g} N, {win}")

    def as_dict(self) -> dict:
        d = asdict(self)
        d["window"] = None if self.window is None else list(self.window)
        d["units"] = {"arct": "s", "v_min": "m/s", "f_min": "N", "window": "s"}
        return d


def check_window(window) -> tuple[float, float]:
    """``(t0, t1)`` as floats with t0 < t1, or RattleError."""
    try:
        t0, t1 = (float(x) for x in window)
    except (TypeError, ValueError):
        raise RattleError(f"window must be (t0, t1) in s, got {window!r}") from None
    if not (np.isfinite(t0) and np.isfinite(t1) and t1 > t0):
        raise RattleError(f"window must have finite t0 < t1, got ({t0:g}, {t1:g}) s")
    return t0, t1


def _run_window(run: Run, window) -> tuple[float, float]:
    start, end = float(run.t[0]), float(run.t[-1])
    if window is None:
        return start, end
    t0, t1 = check_window(window)
    tol = 1e-12 * max(1.0, abs(end))
    if t0 < start - tol or t1 > end + tol:
        raise RattleError(f"window {t0:.6g} .. {t1:.6g} s is not inside the run "
                          f"({start:.6g} .. {end:.6g} s)")
    return t0, t1


# --- impacts ---------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class Impacts:
    """The impacts of one mesh starting in the analysis window, one entry per impact:
    time t (s), flank (+1 drive, -1 back), entry velocity |d'| (m/s), impulse (N s) of |F|
    over the ARCT window, peak |F| (N) in it, duration (s) of the contact, ``complete`` False
    where the run ended before the window did, and ``counted`` (v >= v_min, peak >= f_min)."""
    mesh: str
    t: np.ndarray
    flank: np.ndarray
    velocity: np.ndarray
    impulse: np.ndarray
    peak_force: np.ndarray
    duration: np.ndarray
    complete: np.ndarray
    counted: np.ndarray
    settings: RattleSettings

    def __len__(self) -> int:
        return len(self.t)

    @property
    def flank_names(self) -> list[str]:
        return [FLANK_NAMES[int(f)] for f in self.flank]

    @property
    def counted_impulse(self) -> float:
        return float(np.sum(self.impulse[self.counted]))

    def rows(self) -> list[dict]:
        return [dict(t=float(t), flank=FLANK_NAMES[int(f)], velocity=float(v), impulse=float(p),
                     peak_force=float(fp), duration=float(du), complete=bool(cp),
                     counted=bool(ct))
                for t, f, v, p, fp, du, cp, ct in zip(self.t, self.flank, self.velocity,
                                                       self.impulse, self.peak_force,
                                                       self.duration, self.complete,
                                                       self.counted)]

    def table(self) -> str:
        lines = [f"{'t (s)':>12} {'flank':<6}{'v (m/s)':>10}{'peak F (N)':>12}"
                 f"{'impulse (N s)':>15}{'contact (ms)':>14}  counted"]
        for row in self.rows():
            lines.append(f"{row['t']:>12.7f} {row['flank']:<6}{row['velocity']:>10.4g}"
                         f"{row['peak_force']:>12.5g}{row['impulse']:>15.5g}"
                         f"{row['duration'] * 1e3:>14.4g}  {'yes' if row['counted'] else 'no'}"
                         f"{'' if row['complete'] else ' (run ended)'}")
        return "\n".join(lines)


def _settings(arct, v_min, f_min, window) -> RattleSettings:
    return RattleSettings(ARCT_DEFAULT if arct is None else arct,
                          V_MIN_DEFAULT if v_min is None else v_min,
                          F_MIN_DEFAULT if f_min is None else f_min, window)


def _impact_windows(run: Run, names, settings: RattleSettings):
    """Per mesh: its events, the indices of its impacts in the window, their times, the
    contact durations and whether each contact ended before the run did."""
    t0, t1 = _run_window(run, settings.window)
    t_end = float(run.t[-1])
    out = []
    for name in names:
        ev = run.contact_events(name)
        hit = np.flatnonzero(ev.is_impact)
        hit = hit[(ev.t[hit] >= t0) & (ev.t[hit] < t1)]
        t_i = ev.t[hit].astype(float)
        closed = hit + 1 < len(ev)
        t_next = np.where(closed, ev.t[np.minimum(hit + 1, max(len(ev) - 1, 0))], t_end)
        out.append((ev, hit, t_i, t_next - t_i, closed))
    return out


def _impulses_and_peaks(run: Run, names, found, arct: float):
    """Impulse and peak |F| of every impact of ``found`` (_impact_windows), the impacts of
    all meshes in one batch of dense rows: those on the intervals from each impact to
    min(ARCT, its contact) after it. Problems are reported for the first mesh that has one,
    in the order a mesh-by-mesh computation meets them."""
    counts = np.array([len(f[1]) for f in found], dtype=int)
    total = int(counts.sum())
    impulse, peak = np.zeros(total), np.zeros(total)
    cols = np.flatnonzero(counts)
    if not total:
        return impulse, peak
    elements = np.array([run.element_index(names[c]) for c in cols])
    laws, problems = contact_laws(run, elements)
    try:
        starts = sample_intervals(run)
    except RattleError as exc:
        raise RattleError(problems[0] or str(exc)) from None
    jumps = state_jumps(run, elements, starts)
    column = np.repeat(np.arange(len(cols)), counts[cols])
    t_i = np.concatenate([found[c][2] for c in cols])
    t_w = t_i + np.minimum(arct, np.concatenate([found[c][3] for c in cols]))
    flank = np.concatenate([found[c][0].after[found[c][1]] for c in cols]).astype(int)
    start = np.asarray(run.t, float)[starts]
    first = np.searchsorted(start, t_i, side="left")
    n_rows = np.maximum(np.searchsorted(start, t_w, side="left") - first, 0)
    owner = np.repeat(np.arange(total), n_rows)
    rows = np.arange(owner.size) - np.repeat(np.cumsum(n_rows) - n_rows - first, n_rows)
    sample, col = starts[rows], column[owner]
    wrong = run.states[sample, elements[col]] != flank[owner]
    for c, mesh_col in enumerate(cols):
        bad = np.flatnonzero(wrong & (col == c))
        problem = problems[c] or jumps[c] or (bad.size and (
            f"mesh '{names[mesh_col]}': samples at t = {start[rows[bad[0]]]:.9g} s are not "
            f"in the contact state of the impact before them"))
        if problem:
            raise RattleError(problem)
    ub = np.minimum(1.0, (t_w[owner] - start[rows]) / (run.t[sample + 1] - start[rows]))
    keep = ub > 0
    owner, ub = owner[keep], ub[keep]
    dense = DenseRows(**dense_rows(run, elements, laws, col[keep], sample[keep]))
    every, ua = np.arange(owner.size), np.zeros(owner.size)
    impulse = np.bincount(owner, integrals(dense, every, ua, ub, "abs"), minlength=total)
    np.maximum.at(peak, owner, peaks(dense, every, ua, ub))
    return impulse, peak


def _impacts_of(run: Run, names, settings: RattleSettings) -> list[Impacts]:
    found = _impact_windows(run, names, settings)
    impulse, peak = _impulses_and_peaks(run, names, found, settings.arct)
    out, at = [], 0
    for name, (ev, hit, t_i, duration, closed) in zip(names, found):
        n = hit.size
        velocity = np.abs(ev.velocity[hit]).astype(float)
        p = peak[at:at + n]
        counted = (velocity >= settings.v_min) & (p >= settings.f_min)
        out.append(Impacts(name, t_i, ev.after[hit].astype(np.int8), velocity,
                           impulse[at:at + n], p, duration,
                           closed | (settings.arct <= duration), counted, settings))
        at += n
    return out


def every_impact(run: Run, *, arct: float | None = None, v_min: float | None = None,
                 f_min: float | None = None, window: tuple[float, float] | None = None
                 ) -> dict[str, Impacts]:
    """``impacts`` of every contact element of the run (by name, in the run's order),
    computed in one batch."""
    names = list(run.mesh_names)
    return dict(zip(names, _impacts_of(run, names, _settings(arct, v_min, f_min, window))))


def impacts(run: Run, mesh: str, *, arct: float | None = None, v_min: float | None = None,
            f_min: float | None = None, window: tuple[float, float] | None = None) -> Impacts:
    """Every impact of ``mesh`` starting in ``window`` (default: the whole run), with its
    flank, entry velocity, impulse, peak force and whether it counts."""
    return _impacts_of(run, [mesh], _settings(arct, v_min, f_min, window))[0]


@dataclass(frozen=True, eq=False)
class ImpactImpulse(Mapping):
    """Impact impulse (N s) per mesh and ``"total"``; ``result["mesh1"]``, ``.counts`` (counted
    impacts per mesh), ``.settings`` (the values used)."""
    values: dict = field(default_factory=dict)
    counts: dict = field(default_factory=dict)
    settings: RattleSettings = field(default_factory=RattleSettings)

    def __getitem__(self, key: str) -> float:
        try:
            return self.values[key]
        except KeyError:
            from .errors import NameLookupError
            raise NameLookupError("mesh", key, tuple(self.values)) from None

    def __iter__(self):
        return iter(self.values)

    def __len__(self) -> int:
        return len(self.values)

    def __repr__(self) -> str:
        inner = ", ".join(f"{k}={v:.6g}" for k, v in self.values.items())
        return f"ImpactImpulse({inner} N s; {self.settings.describe()})"


def impact_impulse(run: Run, *, arct: float | None = None, v_min: float | None = None,
                   f_min: float | None = None,
                   window: tuple[float, float] | None = None) -> ImpactImpulse:
    """Impact impulse of every mesh over ``window`` (default: the whole run), and the total
    over the tooth meshes (joint-space contacts such as valve seats are reported by name but
    not added to the total: rattle is the gear train's)."""
    settings = _settings(arct, v_min, f_min, window)
    kinds = run.parameters.contact_kind
    values, counts = {}, {}
    for name, imp in zip(run.mesh_names, _impacts_of(run, run.mesh_names, settings)):
        values[name] = imp.counted_impulse
        counts[name] = int(np.sum(imp.counted))
    teeth = [n for n, kind in zip(run.mesh_names, kinds) if kind == "tooth"]
    values["total"] = float(sum(values[n] for n in teeth))
    counts["total"] = int(sum(counts[n] for n in teeth))
    return ImpactImpulse(values, counts, settings)


# --- statistics --------------------------------------------------------------------------
@dataclass(frozen=True)
class MeshStatistics:
    """Per-mesh statistics over a window. Time averages are integrals of the dense output
    over time, never sample means. DTE (dynamic transmission error) is the mesh deflection
    minus its time mean over the window, DTE(t) = d(t) - mean(d), along the line of action."""
    mesh: str
    window: tuple[float, float]
    separations: int           # contact -> apart changes
    impacts: int               # apart -> contact changes (both flanks, none filtered)
    drive_impacts: int
    back_impacts: int
    contact_fraction: float    # of the window's time with the teeth in contact
    peak_force: float          # N, max |F|
    mean_force: float          # N, time mean of F
    rms_force: float           # N, sqrt(mean F^2)
    mean_deflection: float     # m
    rms_dte: float             # m, sqrt(mean (d - mean d)^2)


def _clip_rows(dense: MeshDense, t0: float, t1: float):
    rows = np.flatnonzero((dense.end > t0) & (dense.start < t1))
    ua = np.maximum(0.0, (t0 - dense.start[rows]) / dense.length[rows])
    ub = np.minimum(1.0, (t1 - dense.start[rows]) / dense.length[rows])
    keep = ub > ua
    return rows[keep], ua[keep], ub[keep]


def _mesh_statistics(run: Run, mesh: str, t0: float, t1: float) -> MeshStatistics:
    dense = mesh_dense(run, mesh)
    rows, ua, ub = _clip_rows(dense, t0, t1)
    T = t1 - t0
    ev = run.contact_events(mesh)
    inside = (ev.t >= t0) & (ev.t < t1)
    hit = ev.is_impact & inside
    sep = (ev.before != 0) & (ev.after == 0) & inside
    dt = (ub - ua) * dense.length[rows]
    contact = float(np.sum(dt[dense.state[rows] != 0]))
    F2 = float(np.sum(integrals(dense, rows, ua, ub, "square")))
    F1 = float(np.sum(integrals(dense, rows, ua, ub, "signed")))
    peak = float(np.max(peaks(dense, rows, ua, ub), initial=0.0))
    x = ua[:, None] + (ub - ua)[:, None] * GL_NODES[None, :]
    dvals = polyval(dense.deflection[rows], x)
    w = dt[:, None] * GL_WEIGHTS[None, :]
    mean_d = float(np.sum(w * dvals) / T)
    dte2 = float(np.sum(w * (dvals - mean_d) ** 2) / T)
    return MeshStatistics(mesh, (t0, t1), int(sep.sum()), int(hit.sum()),
                          int((hit & (ev.after > 0)).sum()), int((hit & (ev.after < 0)).sum()),
                          contact / T, peak, F1 / T, float(np.sqrt(max(F2 / T, 0.0))), mean_d,
                          float(np.sqrt(max(dte2, 0.0))))


def mesh_statistics(run: Run, window: tuple[float, float] | None = None
                    ) -> dict[str, MeshStatistics]:
    """Separations, impacts (drive / back flank), contact time fraction, peak, mean and RMS
    mesh force, mean deflection and RMS DTE of every mesh over ``window`` (default: the run)."""
    t0, t1 = _run_window(run, window)
    return {name: _mesh_statistics(run, name, t0, t1) for name in run.mesh_names}


# --- report ----------------------------------------------------------------------------
def rattle_report(run: Run, *, arct: float | None = None, v_min: float | None = None,
                  f_min: float | None = None, window: tuple[float, float] | None = None,
                  list_impacts: bool = False) -> str:
    """The table printed by ``engine-model rattle``: one row per mesh and the total."""
    settings = _settings(arct, v_min, f_min, window)
    t0, t1 = _run_window(run, settings.window)
    lines = [f"impact impulse: {settings.describe()}"
             + (f" ({t0:.6g} .. {t1:.6g} s)" if settings.window is None else "")]
    head = (f"{'mesh':<14}{'impacts':>8}{'counted':>8}{'back':>6}{'impulse (N s)':>15}"
            f"{'separations':>12}{'contact %':>10}{'peak F (N)':>12}{'RMS F (N)':>11}"
            f"{'RMS DTE (um)':>13}")
    lines.append(head)
    total, counted_total = 0.0, 0
    listed = []
    for name, imp in zip(run.mesh_names, _impacts_of(run, run.mesh_names, settings)):
        st = _mesh_statistics(run, name, t0, t1)
        total += imp.counted_impulse
        counted_total += int(imp.counted.sum())
        lines.append(f"{name:<14}{len(imp):>8d}{int(imp.counted.sum()):>8d}"
                     f"{st.back_impacts:>6d}{imp.counted_impulse:>15.6g}{st.separations:>12d}"
                     f"{100 * st.contact_fraction:>10.2f}{st.peak_force:>12.5g}"
                     f"{st.rms_force:>11.5g}{st.rms_dte * 1e6:>13.4g}")
        if list_impacts:
            listed.append(f"\nimpacts on mesh '{name}':\n" + imp.table())
    lines.append(f"{'total':<14}{'':>8}{counted_total:>8d}{'':>6}{total:>15.6g}")
    return "\n".join(lines + listed)
