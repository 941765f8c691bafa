"""Shared pieces of the validation cases: figures of merit, settings, error measures,
interpolation of a run between its samples, and access to the thesis-method peer.

A figure of merit is one number compared with one tolerance; a case is a list of them plus
the figures that show them. Nothing here knows about a particular case.
"""
from __future__ import annotations

import importlib.util
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

import numpy as np

from engine_model.errors import EngineModelError

# validation/ sits at the top of the checkout, beside urdf/ and torques/ (not in the wheel)
CHECKOUT = Path(__file__).resolve().parents[1]


class ReferenceUnavailable(EngineModelError):
    """A reference the case needs (the peer beside the project) is missing."""


# --- figures of merit ---------------------------------------------------------------------
@dataclass(frozen=True)
class Merit:
    """One figure of merit: ``value`` against ``tolerance``.

    kind ``"max"``: passes when value <= tolerance; ``"min"``: value >= tolerance;
    ``"range"``: tolerance is (low, high) and low <= value <= high; ``"equal"``: value ==
    tolerance (counts, grid positions). ``reference`` says what the value is compared with.
    """
    case: str
    figure: str
    quantity: str
    reference: str
    value: float
    tolerance: float | tuple[float, float]
    kind: Literal["max", "min", "range", "equal"] = "max"
    unit: str = ""
    key: str = ""                 # short name for tests: CaseResult.merit(key)

    @property
    def passed(self) -> bool:
        v = self.value
        if not np.isfinite(v):
            return False
        if self.kind == "max":
            return v <= self.tolerance
        if self.kind == "min":
            return v >= self.tolerance
        if self.kind == "range":
            low, high = self.tolerance
            return low <= v <= high
        return v == self.tolerance

    def tolerance_text(self) -> str:
        if self.kind == "range":
            low, high = self.tolerance
            return f"{fmt(low)} .. {fmt(high)}"
        op = {"max": "<=", "min": ">=", "equal": "=="}[self.kind]
        return f"{op} {fmt(self.tolerance)}"


def fmt(x: float) -> str:
    """Short number text for tables: integers plain, others in 3 significant digits."""
    if isinstance(x, (int, np.integer)) or (np.isfinite(x) and float(x).is_integer()
                                             and abs(x) < 1e6):
        return f"{int(x)}"
    if x != 0 and (abs(x) < 1e-3 or abs(x) >= 1e4):
        return f"{x:.2e}"
    return f"{x:.4g}"


@dataclass
class Figure:
    """A PNG written by a case, with the caption that says what is compared with what."""
    file: str
    caption: str


@dataclass
class CaseResult:
    key: str
    title: str
    summary: str
    merits: list[Merit] = field(default_factory=list)
    figures: list[Figure] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    wall_time: float = 0.0

    @property
    def passed(self) -> bool:
        return all(m.passed for m in self.merits)

    def merit(self, key: str) -> Merit:
        """The merit named ``key`` (for tests)."""
        for m in self.merits:
            if m.key == key:
                return m
        raise KeyError(f"case {self.key} has no merit {key!r}; it has "
                       f"{', '.join(m.key for m in self.merits)}")

    def failures(self) -> list[str]:
        return [f"{m.key} ({m.figure}): {m.quantity}: {fmt(m.value)} (tolerance "
                f"{m.tolerance_text()})" for m in self.merits if not m.passed]


@dataclass(frozen=True)
class Settings:
    """How much to compute. ``full`` is the report; ``light`` the test suite's variant:
    shorter runs and fewer sweep points, the same claims and tolerances."""
    light: bool = False
    root: Path = CHECKOUT
    out_dir: Path | None = None        # where figures go; None: no figures
    jobs: int = 1                      # processes for the Kahraman-Singh sweeps (up, down)

    @property
    def plotting(self) -> bool:
        return self.out_dir is not None

    def urdf(self, name: str) -> Path:
        return self.root / "urdf" / name


# --- error measures -----------------------------------------------------------------------
def relative_max_error(value: np.ndarray, reference: np.ndarray,
                       baseline: np.ndarray | float = 0.0) -> float:
    """max |value - reference| / max |reference - baseline| (the reference's own excursion
    from ``baseline`` is the scale: zero for displacements, the nominal motion for angles)."""
    scale = float(np.max(np.abs(reference - baseline)))
    return float(np.max(np.abs(value - reference))) / scale


# --- a run between its samples: quintic Hermite -------------------------------------------
# Basis on s in [0, 1] (coefficients of s^0..s^5) for p0, h p0', h^2 p0'', p1, h p1', h^2 p1''.
_HERMITE5 = np.array([
    [1, 0, 0, -10, 15, -6],
    [0, 1, 0, -6, 8, -3],
    [0, 0, 0.5, -1.5, 1.5, -0.5],
    [0, 0, 0, 10, -15, 6],
    [0, 0, 0, -4, 7, -3],
    [0, 0, 0, 0.5, -1, 0.5],
])


def hermite_coefficients(t: np.ndarray, p: np.ndarray, v: np.ndarray, a: np.ndarray):
    """Quintic Hermite pieces between consecutive samples with t[i+1] > t[i] (the two
    samples a run keeps at a contact change are skipped over, so each piece uses the
    one-sided values). Returns (t0, h, coefficients (n, 6) in s = (t - t0) / h, index i)."""
    i = np.flatnonzero(np.diff(t) > 0)
    h = t[i + 1] - t[i]
    data = np.stack([p[i], h * v[i], h * h * a[i], p[i + 1], h * v[i + 1],
                     h * h * a[i + 1]], axis=1)
    return t[i], h, data @ _HERMITE5, i


def hermite_extrema(t: np.ndarray, p: np.ndarray, v: np.ndarray, a: np.ndarray,
                    window: tuple[float, float]) -> tuple[float, float]:
    """Max and min of p(t) over ``window`` from samples of p, p', p'' (quintic Hermite
    between samples; interior extrema where p' changes sign, found as polynomial roots)."""
    lo_t, hi_t = window
    t0, h, c, idx = hermite_coefficients(t, p, v, a)
    keep = (t0 + h > lo_t) & (t0 < hi_t)
    t0, h, c, idx = t0[keep], h[keep], c[keep], idx[keep]
    inside = (t >= lo_t) & (t <= hi_t)
    best_hi = float(np.max(p[inside])) if inside.any() else -np.inf
    best_lo = float(np.min(p[inside])) if inside.any() else np.inf
    change = np.flatnonzero(v[idx] * v[idx + 1] <= 0)
    for k in change:
        deriv = np.polynomial.polynomial.polyder(c[k])
        roots = np.polynomial.polynomial.polyroots(deriv)
        roots = roots.real[(np.abs(roots.imag) < 1e-9) & (roots.real > 0) & (roots.real < 1)]
        for s in roots:
            tt = t0[k] + s * h[k]
            if lo_t <= tt <= hi_t:
                val = float(np.polynomial.polynomial.polyval(s, c[k]))
                best_hi, best_lo = max(best_hi, val), min(best_lo, val)
    return best_hi, best_lo


_GAUSS_S, _GAUSS_W = np.polynomial.legendre.leggauss(6)
_GAUSS_S = 0.5 * (_GAUSS_S + 1.0)
_GAUSS_W = 0.5 * _GAUSS_W


def mesh_force_integrals(run, mesh: str, stiffness: float, damping: float,
                         window: tuple[float, float]) -> tuple[float, float]:
    """(integral of F dt, integral of F^2 dt) over ``window`` for a mesh with the thesis
    contact law F = k (d - s b) + c d' (s the contact state, F = 0 apart): 6-point
    Gauss-Legendre on each step of the quintic Hermite of d through the run's samples of
    d, d', d''. Steps crossing the window's ends are clipped."""
    t = run.t
    d, v, a = run.mesh_deflection(mesh), run.mesh_deflection_rate(mesh), \
        run.mesh_deflection_acceleration(mesh)
    state = run.mesh_state(mesh)
    b = float(run.mesh_half_backlash[run.mesh_names.index(mesh)])
    t0, h, c, idx = hermite_coefficients(t, d, v, a)
    s_step = state[idx + 1].astype(float)
    lo = np.clip((window[0] - t0) / h, 0.0, 1.0)
    hi = np.clip((window[1] - t0) / h, 0.0, 1.0)
    span = hi - lo
    keep = span > 0
    c, h, s_step, lo, span = c[keep], h[keep], s_step[keep], lo[keep], span[keep]
    s = lo[:, None] + span[:, None] * _GAUSS_S[None, :]
    powers = s[..., None] ** np.arange(6)
    dd = np.einsum("nkj,nj->nk", powers, c)
    dpow = np.arange(1, 6) * s[..., None] ** np.arange(5)
    rate = np.einsum("nkj,nj->nk", dpow, c[:, 1:]) / h[:, None]
    F = np.where(s_step[:, None] != 0,
                 stiffness * (dd - s_step[:, None] * b) + damping * rate, 0.0)
    weight = (span * h)[:, None] * _GAUSS_W[None, :]
    return float(np.sum(weight * F)), float(np.sum(weight * F * F))


# --- the thesis-method peer ---------------------------------------------------------------
def load_peer(root: Path = CHECKOUT):
    """Import ../shared/baseline/thesis_method.py from beside the checkout ``root`` (never
    copied), from its file: nothing is put on sys.path."""
    path = (root.parent / "shared" / "baseline" / "thesis_method.py").resolve()
    if not path.is_file():
        raise ReferenceUnavailable(f"the thesis-method peer is not at {path}")
    if "thesis_method" in sys.modules:
        return sys.modules["thesis_method"]
    spec = importlib.util.spec_from_file_location("thesis_method", path)
    module = importlib.util.module_from_spec(spec)
    sys.modules["thesis_method"] = module
    spec.loader.exec_module(module)
    return module


def t1_table(root: Path = CHECKOUT) -> tuple[np.ndarray, np.ndarray]:
    """The generic T1 table as (angle deg, torque N m), read from torques/generic_t1.csv."""
    data = np.loadtxt(root / "torques" / "generic_t1.csv", delimiter=",", skiprows=1)
    return data[:, 0], data[:, 1]


@dataclass
class PeerRun:
    """A run of the peer's ``simulate_chain`` with its dense output and contact changes.

    ``state(t)`` evaluates the peer's own dense output (columns y, y', th, th' per gear);
    ``events`` is [(t, mesh, new case 1/2/3, d')], ``cases(t)`` the case each mesh was
    integrated with at t (1 drive flank, 2 apart, 3 back flank)."""
    t: np.ndarray
    x: np.ndarray
    segments: list
    events: list
    initial_cases: np.ndarray
    gears: list
    meshes: list
    wall_time: float

    def state(self, times: np.ndarray) -> np.ndarray:
        times = np.asarray(times, float)
        out = np.full((times.size, self.x.shape[1]), np.nan)
        for t0, t1, sol in self.segments:
            sel = (times >= t0) & (times <= t1)
            if sel.any():
                out[sel] = np.atleast_2d(sol(times[sel]).T)
        return out

    def segment_cases(self) -> list[np.ndarray]:
        """The cases of each segment, rebuilt from the event log."""
        cases, out = self.initial_cases.copy(), []
        by_time: dict[float, list] = {}
        for t, j, new, _ in self.events:
            by_time.setdefault(t, []).append((j, new))
        for t0, t1, _ in self.segments:
            out.append(cases.copy())
            for j, new in by_time.get(t1, []):
                cases[j] = new
        return out

    def event_times(self, mesh: int | None = None) -> np.ndarray:
        return np.array([e[0] for e in self.events if mesh is None or e[1] == mesh])

    def force_integrals(self, mesh: int, window: tuple[float, float]) -> tuple[float, float]:
        """(integral of F dt, of F^2 dt) over ``window`` with the force law of the case the
        peer integrated each segment with: 6-point Gauss-Legendre on each of its steps."""
        me = self.meshes[mesh]
        a, b = me["a"], me["b"]
        ra, rb = self.gears[a]["r"], self.gears[b]["r"]
        h = me["half_backlash"]
        total = [0.0, 0.0]
        for (t0, t1, sol), cases in zip(self.segments, self.segment_cases()):
            case = cases[mesh]
            if case == 2 or t1 <= window[0] or t0 >= window[1]:
                continue
            knots = np.asarray(sol.ts)
            knots = np.unique(np.clip(knots, max(t0, window[0]), min(t1, window[1])))
            lo, step = knots[:-1], np.diff(knots)
            if not step.size:
                continue
            times = (lo[:, None] + step[:, None] * _GAUSS_S[None, :]).ravel()
            x = sol(times).T
            d = x[:, 4 * a] - x[:, 4 * b] + ra * x[:, 4 * a + 2] + rb * x[:, 4 * b + 2]
            dd = x[:, 4 * a + 1] - x[:, 4 * b + 1] + ra * x[:, 4 * a + 3] + rb * x[:, 4 * b + 3]
            F = me["km"] * (d - h if case == 1 else d + h) + me["cm"] * dd
            w = (step[:, None] * _GAUSS_W[None, :]).ravel()
            total[0] += float(np.sum(w * F))
            total[1] += float(np.sum(w * F * F))
        return total[0], total[1]


def run_peer(peer, system: tuple, t_end: float, rtol: float, atol: float = 1e-12,
             max_step: float = np.inf) -> PeerRun:
    """``peer.simulate_chain`` (DOP853) with its dense output and contact log kept."""
    import time
    gears, meshes, torques = system
    log: list = []
    start = time.perf_counter()
    t, x, _ = peer.simulate_chain(gears, meshes, torques, t_end, rtol=rtol, atol=atol,
                                  method="DOP853", max_step=max_step, log=log)
    wall = time.perf_counter() - start
    segments = [(e[1], e[2], e[3]) for e in log if e[0] == "segment"]
    events = [e for e in log if e[0] != "segment"]
    x0 = x[0]
    cases = []
    for me in meshes:
        a, b = me["a"], me["b"]
        d = (x0[4 * a] - x0[4 * b] + gears[a]["r"] * x0[4 * a + 2]
             + gears[b]["r"] * x0[4 * b + 2])
        h = me["half_backlash"]
        cases.append(1 if d > h else (3 if d < -h else 2))
    return PeerRun(t, x, segments, events, np.array(cases), gears, meshes, wall)

