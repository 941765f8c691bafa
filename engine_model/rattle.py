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

import math
from collections.abc import Mapping
from dataclasses import asdict, dataclass, field

import numpy as np

from .errors import EngineModelError
from .physics.contact import ELASTOBACKLASH, contact_force
from .physics.tables import periodic_spline_eval
from .run import FLANK_NAMES, Run

ARCT_DEFAULT = 0.2e-3   # s: the first force half-wave of the thesis meshes (docs/rattle.md)
V_MIN_DEFAULT = 0.01    # m/s: below, the teeth settle onto their load rather than strike
F_MIN_DEFAULT = 10.0    # N: below, the contact is a touch, not a blow

_GL_X, _GL_W = np.polynomial.legendre.leggauss(7)   # exact to degree 13: F^2 of a sextic
_GL_X = 0.5 * (_GL_X + 1.0)       # nodes on [0, 1]
_GL_W = 0.5 * _GL_W               # weights on [0, 1]
_LAW_TOLERANCE = 1e-7             # of the largest |F|: the run's law must reproduce its F


class RattleError(EngineModelError):
    """Bad rattle-metric settings, or a Run whose samples cannot give a dense output."""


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


# --- dense output ----------------------------------------------------------------------
# Quintic Hermite basis on s in [0, 1], power coefficients s^0 .. s^5, for the data
# y(0), y'(0), y''(0), y(1), y'(1), y''(1) (derivatives with respect to s).
_QUINTIC = np.array([[1, 0, 0, -10, 15, -6],
                     [0, 1, 0, -6, 8, -3],
                     [0, 0, 0.5, -1.5, 1.5, -0.5],
                     [0, 0, 0, 10, -15, 6],
                     [0, 0, 0, -4, 7, -3],
                     [0, 0, 0, 0.5, -1, 0.5]])


def _to_bernstein(n: int) -> np.ndarray:
    """Power -> Bernstein coefficients of a degree-n polynomial on [0, 1]:
    b_i = sum_j C(i, j) / C(n, j) c_j (the polynomial lies within their hull)."""
    return np.array([[math.comb(i, j) / math.comb(n, j) if j <= i else 0.0
                      for j in range(n + 1)] for i in range(n + 1)])


def _quintic(y0, p0, a0, y1, p1, a1, h):
    """Power coefficients (n, 6), lowest first, in s = (t - t_a) / h, of the quintic through
    y, dy/dt = p and d2y/dt2 = a at both ends of intervals of length h."""
    data = np.stack([y0, h * p0, h * h * a0, y1, h * p1, h * h * a1], axis=-1)
    return data @ _QUINTIC


def _derivative(c):
    """d/ds of power coefficients (n, m), lowest first."""
    return c[:, 1:] * np.arange(1, c.shape[1])


def _polyval(c, s):
    """Evaluate polynomials c (n, m), lowest power first, at s (n,) or (n, k)."""
    s = np.asarray(s, float)
    out = np.zeros(np.broadcast_shapes(s.shape, c.shape[:1] + (1,) * (s.ndim - 1)))
    for m in range(c.shape[1] - 1, -1, -1):
        coef = c[:, m] if s.ndim == 1 else c[:, m, None]
        out = out * s + coef
    return out


@dataclass(frozen=True, eq=False)
class ContactLaw:
    """The force law of one contact element as the run carries it (Run.parameters): the
    solver's contact_force with stiffness ``stiffness[i]`` at sample i (constant, or
    k f(theta) with the element's stiffness variation at the sample's joint coordinate),
    damping c, half backlash b and the law code (thesis or elastobacklash)."""
    stiffness: np.ndarray     # (nt,) N/m
    damping: float            # N s/m
    half_backlash: float      # m
    law: int                  # physics.contact.THESIS or ELASTOBACKLASH
    varying: bool             # the stiffness follows a variation table

    @property
    def limited(self) -> bool:
        return self.law == ELASTOBACKLASH


def contact_law(run: Run, mesh: str) -> ContactLaw:
    """The law of contact element ``mesh`` with the parameters the run carries; RattleError
    when they are unknown (a format-1 file whose stiffness varied) or do not reproduce the
    run's stored forces (to 1e-7 of the largest: both are the same formula)."""
    j = run.element_index(mesh)
    p = run.parameters
    k = float(p.contact_stiffness[j])
    if not np.isfinite(k):
        raise RattleError(f"contact element '{mesh}': its stiffness varied along the run and "
                          f"the file does not store the variation ({p.derived}); re-run the "
                          f"model for its rattle metrics")
    dof = int(p.contact_kvar_joint[j])
    stiffness = np.full(len(run.t), k)
    if dof >= 0:
        stiffness = k * periodic_spline_eval(p.contact_kvar_knots[j],
                                             p.contact_kvar_coefficients[j],
                                             run.positions[:, dof])
    law = ContactLaw(stiffness, float(p.contact_damping[j]), float(p.contact_half_backlash[j]),
                     int(p.contact_law[j]), dof >= 0)
    s, F = run.states[:, j], run.forces[:, j]
    model = contact_force(s, run.deflections[:, j], run.deflection_rates[:, j],
                          law.stiffness, law.damping, law.half_backlash, law.law)
    scale = float(np.max(np.abs(F), initial=0.0))
    misfit = float(np.max(np.abs(F - model), initial=0.0))
    if misfit > _LAW_TOLERANCE * max(scale, 1e-300):
        raise RattleError(f"contact element '{mesh}': the stored forces do not follow its "
                          f"law F = k (d - s b) + c d' with the run's parameters (largest "
                          f"misfit {misfit:.3g} N of {scale:.3g} N); no dense force output")
    return law


@dataclass(frozen=True, eq=False)
class MeshDense:
    """Piecewise-polynomial dense output of one contact element: one row per sample
    interval of positive length, polynomials in s = (t - start) / length, power
    coefficients lowest first. The force anywhere is the element's law (contact_force) of
    the deflection and rate polynomials and of k(s) = k0 + (k1 - k0) s; ``force`` holds
    the raw (unlimited) law as a polynomial, for its roots and signs."""
    mesh: str
    start: np.ndarray         # s
    length: np.ndarray        # s
    state: np.ndarray         # +1 / 0 / -1
    deflection: np.ndarray    # (n, 6) m
    rate: np.ndarray          # (n, 6) m/s
    k0: np.ndarray            # (n,) N/m at the start of each row
    k1: np.ndarray            # (n,) N/m at its end
    force: np.ndarray         # (n, 6), or (n, 7) with a varying stiffness: N, 0 apart
    law: ContactLaw

    @property
    def end(self) -> np.ndarray:
        return self.start + self.length

    def force_of_rows(self, rows: np.ndarray, s: np.ndarray) -> np.ndarray:
        """F (N) of rows ``rows`` at s (rows,) or (rows, m) in [0, 1]: the contact law."""
        s = np.asarray(s, float)
        col = (slice(None),) + (None,) * (s.ndim - 1)
        k = self.k0[rows][col] + (self.k1[rows] - self.k0[rows])[col] * s
        return contact_force(self.state[rows][col], _polyval(self.deflection[rows], s),
                             _polyval(self.rate[rows], s), k, self.law.damping,
                             self.law.half_backlash, self.law.law)

    def force_at(self, t: np.ndarray) -> np.ndarray:
        """F at times t (s) from the dense output (right-continuous at contact changes)."""
        t = np.asarray(t, float)
        row = np.clip(np.searchsorted(self.start, t, side="right") - 1, 0, len(self.start) - 1)
        return self.force_of_rows(row, (t - self.start[row]) / self.length[row])


def mesh_dense(run: Run, mesh: str) -> MeshDense:
    """The dense output of ``mesh``: on each sample interval the quintic Hermite d(t) through
    d, d', d'' at both ends, and F = k (d - s b) + c d'(t) from it (a quintic in t; with a
    varying stiffness, k linear in t between the samples' values: a sextic)."""
    j = run.element_index(mesh)
    law = contact_law(run, mesh)
    t = np.asarray(run.t, float)
    h = np.diff(t)
    if np.any(h < 0):
        raise RattleError("run samples are not in time order")
    i = np.flatnonzero(h > 0)
    s = run.states[:, j]
    bad = i[s[i] != s[i + 1]]
    if bad.size:
        raise RattleError(f"mesh '{mesh}': contact state changes between samples at "
                          f"t = {t[bad[0]]:.9g} and {t[bad[0] + 1]:.9g} s without an event "
                          f"sample pair")
    d, r, a = (run.deflections[:, j], run.deflection_rates[:, j],
               run.deflection_accelerations[:, j])
    hi, st = h[i], s[i].astype(float)
    b = law.half_backlash
    D = _quintic(d[i], r[i], a[i], d[i + 1], r[i + 1], a[i + 1], hi)
    E = _quintic(d[i] - st * b, r[i], a[i], d[i + 1] - st * b, r[i + 1], a[i + 1], hi)
    rate = np.zeros_like(E)
    rate[:, :5] = _derivative(D) / hi[:, None]
    contact = (st != 0)[:, None]
    k0, k1 = law.stiffness[i], law.stiffness[i + 1]
    if not law.varying:
        F = k0[:, None] * E + law.damping * rate
    else:   # k(s) = k0 + (k1 - k0) s times E(s): one degree more
        F = np.zeros((len(i), 7))
        F[:, :6] = k0[:, None] * E + law.damping * rate
        F[:, 1:] += (k1 - k0)[:, None] * E
    F = np.where(contact, F, 0.0)
    return MeshDense(mesh, t[i], hi, s[i].copy(), D, rate, k0, k1, F, law)


def _real_roots(c: np.ndarray, lo: float, hi: float) -> list[float]:
    """Real roots of one polynomial (power coefficients, lowest first) in (lo, hi), sorted."""
    coef = np.trim_zeros(c[::-1], "f")
    if coef.size <= 1:
        return []
    roots = np.roots(coef)
    real = roots[np.abs(roots.imag) <= 1e-9 * np.maximum(1.0, np.abs(roots))].real
    return sorted(float(x) for x in real if lo < x < hi)


def _integrals(dense: MeshDense, rows: np.ndarray, ua: np.ndarray, ub: np.ndarray,
               what: str) -> np.ndarray:
    """Integral over t of g(F) on the rows' sub-intervals [ua, ub] (in s units): g = |F|
    ('abs'), F ('signed') or F^2 ('square'); the limited law's F is 0 where it would pull.
    Rows where F may change sign (Bernstein coefficients of both signs) are split at the
    real roots of F, so that 7-point Gauss-Legendre is exact on every piece."""
    c = dense.force[rows]
    bern = c @ _to_bernstein(c.shape[1] - 1).T
    one_sign = np.all(bern >= 0, axis=1) | np.all(bern <= 0, axis=1)

    def g(f):
        return f * f if what == "square" else (np.abs(f) if what == "abs" else f)

    out = np.zeros(rows.size)
    if np.any(one_sign):
        a, b = ua[one_sign], ub[one_sign]
        x = a[:, None] + (b - a)[:, None] * _GL_X[None, :]
        f = dense.force_of_rows(rows[one_sign], x)
        out[one_sign] = (b - a) * (g(f) @ _GL_W)
    for n in np.flatnonzero(~one_sign):
        cuts = np.array([ua[n], *_real_roots(c[n], ua[n], ub[n]), ub[n]])
        a, b = cuts[:-1], cuts[1:]
        x = a[:, None] + (b - a)[:, None] * _GL_X[None, :]
        f = dense.force_of_rows(np.full(len(a), rows[n]), x)
        out[n] = float(np.sum((b - a) * (g(f) @ _GL_W)))
    return out * dense.length[rows]


def _peaks(dense: MeshDense, rows: np.ndarray, ua: np.ndarray, ub: np.ndarray) -> np.ndarray:
    """Largest |F| of each row's polynomial on [ua, ub]: at the ends and at the real roots of
    dF/ds inside (eigenvalues of the companion matrices, all rows at once)."""
    c = dense.force[rows]
    cand = [ua, ub]
    if rows.size:
        dc = _derivative(c)                      # degree m = n - 1, lowest first
        m = dc.shape[1] - 1
        scale = np.maximum(np.max(np.abs(dc), axis=1), 1e-300)
        lead = dc[:, -1]
        tiny = np.abs(lead) < 1e-13 * scale
        lead = np.where(tiny, 1e-13 * scale, lead)
        comp = np.zeros((rows.size, m, m))
        comp[:, 1:, :-1] = np.eye(m - 1)
        comp[:, :, -1] = -dc[:, :m] / lead[:, None]
        roots = np.linalg.eigvals(comp)
        real = np.abs(roots.imag) <= 1e-7 * np.maximum(1.0, np.abs(roots))
        x = np.where(real, roots.real, np.nan)
        inside = (x > ua[:, None]) & (x < ub[:, None])
        cand.extend(np.where(inside, x, ua[:, None]).T)
    x = np.stack(cand, axis=1)
    f = dense.force_of_rows(rows, x)
    return np.max(np.abs(f), axis=1) if rows.size else np.zeros(0)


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


def _impacts(run: Run, mesh: str, settings: RattleSettings,
             dense: MeshDense | None = None) -> Impacts:
    t0, t1 = _run_window(run, settings.window)
    ev = run.contact_events(mesh)
    t_end = float(run.t[-1])
    hit = np.flatnonzero(ev.is_impact)
    hit = hit[(ev.t[hit] >= t0) & (ev.t[hit] < t1)]
    n = hit.size
    t_i = ev.t[hit].astype(float)
    closed = hit + 1 < len(ev)
    t_next = np.where(closed, ev.t[np.minimum(hit + 1, max(len(ev) - 1, 0))], t_end)
    duration = t_next - t_i
    length = np.minimum(settings.arct, duration)
    complete = closed | (settings.arct <= duration)
    impulse, peak = np.zeros(n), np.zeros(n)
    if n:
        dense = mesh_dense(run, mesh) if dense is None else dense
        t_w = t_i + length
        first = np.searchsorted(dense.start, t_i, side="left")
        last = np.searchsorted(dense.start, t_w, side="left")
        counts = np.maximum(last - first, 0)
        owner = np.repeat(np.arange(n), counts)
        rows = (np.concatenate([np.arange(a, b) for a, b in zip(first, last)])
                if owner.size else np.zeros(0, int))
        if rows.size:
            flank = ev.after[hit].astype(int)
            wrong = dense.state[rows] != flank[owner]
            if np.any(wrong):
                k = rows[np.flatnonzero(wrong)[0]]
                raise RattleError(f"mesh '{mesh}': samples at t = {dense.start[k]:.9g} s are "
                                  f"not in the contact state of the impact before them")
            ua = np.zeros(rows.size)
            ub = np.minimum(1.0, (t_w[owner] - dense.start[rows]) / dense.length[rows])
            keep = ub > 0
            rows, owner, ua, ub = rows[keep], owner[keep], ua[keep], ub[keep]
            impulse = np.bincount(owner, _integrals(dense, rows, ua, ub, "abs"), minlength=n)
            np.maximum.at(peak, owner, _peaks(dense, rows, ua, ub))
    velocity = np.abs(ev.velocity[hit]).astype(float)
    counted = (velocity >= settings.v_min) & (peak >= settings.f_min)
    return Impacts(mesh, t_i, ev.after[hit].astype(np.int8), velocity, impulse, peak,
                   duration, complete, counted, settings)


def impacts(run: Run, mesh: str, *, arct: float | None = None, v_min: float | None = None,
            f_min: float | None = None, window: tuple[float, float] | None = None) -> Impacts:
    """Every impact of ``mesh`` starting in ``window`` (default: the whole run), with its
    flank, entry velocity, impulse, peak force and whether it counts."""
    return _impacts(run, mesh, _settings(arct, v_min, f_min, window))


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
    for name in run.mesh_names:
        imp = _impacts(run, name, settings)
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
    F2 = float(np.sum(_integrals(dense, rows, ua, ub, "square")))
    F1 = float(np.sum(_integrals(dense, rows, ua, ub, "signed")))
    peak = float(np.max(_peaks(dense, rows, ua, ub), initial=0.0))
    x = ua[:, None] + (ub - ua)[:, None] * _GL_X[None, :]
    dvals = _polyval(dense.deflection[rows], x)
    w = dt[:, None] * _GL_W[None, :]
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
    for name in run.mesh_names:
        imp = _impacts(run, name, settings)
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
