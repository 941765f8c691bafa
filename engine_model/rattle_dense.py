"""Dense output of a run's contact elements and its integrals (used by engine_model.rattle).

Between two samples in one contact state, d(t) is the quintic Hermite through d, d' and d''
at both ends (all three are stored per sample), and F = k (d - s b) + c d'(t) with d'(t) its
derivative, so F is a quintic in t on each sample interval (a sextic when the stiffness
varies along the run: k is then the law's k f(theta) at every sample, linear in time between
samples). F is the solver's own law (physics.contact.contact_force) with the parameters the
run carries (Run.parameters), never a refit; it must reproduce every stored force.

Integrals of |F|, F and F^2 are taken by 7-point Gauss-Legendre on every piece between the
interval's ends and the real roots of F (exact for these polynomials); the roots of all
rows come at once from the eigenvalues of their companion matrices. Rows may belong to
several elements (``DenseRows``), so that the impacts of every element of a run are one
batch. Sums over coefficients, nodes and pieces are written out term by term (elementwise
ufuncs, no BLAS): a row's numbers do not depend on which or how many rows are computed with
it (a chunk of a run gives the same numbers as the whole run).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from .errors import EngineModelError
from .physics.contact import ELASTOBACKLASH, contact_force
from .physics.tables import periodic_spline_eval
from .run import Run

GL_NODES, GL_WEIGHTS = np.polynomial.legendre.leggauss(7)   # exact to degree 13: F^2 of a sextic
GL_NODES = 0.5 * (GL_NODES + 1.0)     # on [0, 1]
GL_WEIGHTS = 0.5 * GL_WEIGHTS         # on [0, 1]
LAW_TOLERANCE = 1e-7                  # of the largest |F|: the run's law must reproduce its F


class RattleError(EngineModelError):
    """Bad rattle-metric settings, or a Run whose samples cannot give a dense output."""


# Quintic Hermite basis on s in [0, 1], power coefficients s^0 .. s^5, for the data
# y(0), y'(0), y''(0), y(1), y'(1), y''(1) (derivatives with respect to s).
_QUINTIC = np.array([[1, 0, 0, -10, 15, -6],
                     [0, 1, 0, -6, 8, -3],
                     [0, 0, 0.5, -1.5, 1.5, -0.5],
                     [0, 0, 0, 10, -15, 6],
                     [0, 0, 0, -4, 7, -3],
                     [0, 0, 0, 0.5, -1, 0.5]])


@lru_cache(maxsize=None)
def to_bernstein(n: int) -> np.ndarray:
    """Power -> Bernstein coefficients of a degree-n polynomial on [0, 1]:
    b_i = sum_j C(i, j) / C(n, j) c_j (the polynomial lies within their hull)."""
    return np.array([[math.comb(i, j) / math.comb(n, j) if j <= i else 0.0
                      for j in range(n + 1)] for i in range(n + 1)])


def _combine(terms, matrix: np.ndarray) -> np.ndarray:
    """sum_k terms[k][:, None] * matrix[k], term by term (the same rounding for any row)."""
    out = np.zeros((len(terms[0]), matrix.shape[1]))
    for term, row in zip(terms, matrix):
        out += term[:, None] * row
    return out


def quintic(y0, p0, a0, y1, p1, a1, h):
    """Power coefficients (n, 6), lowest first, in s = (t - t_a) / h, of the quintic through
    y, dy/dt = p and d2y/dt2 = a at both ends of intervals of length h."""
    return _combine((y0, h * p0, h * h * a0, y1, h * p1, h * h * a1), _QUINTIC)


def derivative(c):
    """d/ds of power coefficients (n, m), lowest first."""
    return c[:, 1:] * np.arange(1, c.shape[1])


def polyval(c, s):
    """Evaluate polynomials c (n, m), lowest power first, at s (n,) or (n, k)."""
    s = np.asarray(s, float)
    out = np.zeros(np.broadcast_shapes(s.shape, c.shape[:1] + (1,) * (s.ndim - 1)))
    for m in range(c.shape[1] - 1, -1, -1):
        coef = c[:, m] if s.ndim == 1 else c[:, m, None]
        out = out * s + coef
    return out


# --- the laws --------------------------------------------------------------------------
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


def contact_laws(run: Run, elements: np.ndarray) -> tuple[list[ContactLaw], list[str | None]]:
    """The laws of contact elements ``elements`` (indices) with the parameters the run
    carries, and per element the reason it has none (None: it has one): its stiffness is
    unknown (a format-1 file whose stiffness varied), or the law does not reproduce the
    run's stored forces (to 1e-7 of the largest: both are the same formula). The check runs
    over every sample of every element at once."""
    p, names = run.parameters, run.mesh_names
    k = np.asarray(p.contact_stiffness, float)[elements]
    dofs = np.asarray(p.contact_kvar_joint)[elements]
    varying = np.flatnonzero((dofs >= 0) & np.isfinite(k))
    stiffness = np.broadcast_to(k, (len(run.t), len(elements)))   # read-only: shared
    if varying.size:
        stiffness = stiffness.copy()
    for col in varying:
        j = elements[col]
        stiffness[:, col] = k[col] * periodic_spline_eval(
            p.contact_kvar_knots[j], p.contact_kvar_coefficients[j], run.positions[:, dofs[col]])
    damping = np.asarray(p.contact_damping, float)[elements]
    backlash = np.asarray(p.contact_half_backlash, float)[elements]
    code = np.asarray(p.contact_law)[elements]
    F = run.forces[:, elements]
    model = contact_force(run.states[:, elements], run.deflections[:, elements],
                          run.deflection_rates[:, elements], stiffness, damping, backlash,
                          code)
    scale = np.max(np.abs(F), axis=0, initial=0.0)
    with np.errstate(invalid="ignore"):
        misfit = np.max(np.abs(F - model), axis=0, initial=0.0)
    laws, problems = [], []
    for col, j in enumerate(elements):
        mesh = names[j]
        laws.append(ContactLaw(stiffness[:, col], float(damping[col]), float(backlash[col]),
                               int(code[col]), bool(dofs[col] >= 0)))
        if not np.isfinite(k[col]):
            problems.append(f"contact element '{mesh}': its stiffness varied along the run "
                            f"and the file does not store the variation ({p.derived}); "
                            f"re-run the model for its rattle metrics")
        elif misfit[col] > LAW_TOLERANCE * max(scale[col], 1e-300):
            problems.append(f"contact element '{mesh}': the stored forces do not follow its "
                            f"law F = k (d - s b) + c d' with the run's parameters (largest "
                            f"misfit {misfit[col]:.3g} N of {scale[col]:.3g} N); no dense "
                            f"force output")
        else:
            problems.append(None)
    return laws, problems


def contact_law(run: Run, mesh: str) -> ContactLaw:
    """The law of contact element ``mesh`` with the parameters the run carries; RattleError
    when they are unknown or do not reproduce the run's stored forces (contact_laws)."""
    laws, problems = contact_laws(run, np.array([run.element_index(mesh)]))
    if problems[0]:
        raise RattleError(problems[0])
    return laws[0]


# --- the sample intervals ----------------------------------------------------------------
def sample_intervals(run: Run) -> np.ndarray:
    """Indices i of the samples that start an interval [t_i, t_i+1] of positive length."""
    h = np.diff(np.asarray(run.t, float))
    if np.any(h < 0):
        raise RattleError("run samples are not in time order")
    return np.flatnonzero(h > 0)


def state_jumps(run: Run, elements: np.ndarray, starts: np.ndarray) -> list[str | None]:
    """Per element, the reason its samples give no dense output (None: they do): its contact
    state changes inside an interval rather than at an event sample pair."""
    s = run.states[:, elements]
    jump = s[starts] != s[starts + 1]
    out = []
    for col, j in enumerate(elements):
        bad = starts[jump[:, col]]
        out.append(None if not bad.size else
                   f"mesh '{run.mesh_names[j]}': contact state changes between samples at "
                   f"t = {run.t[bad[0]]:.9g} and {run.t[bad[0] + 1]:.9g} s without an event "
                   f"sample pair")
    return out


# --- dense rows ------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class DenseRows:
    """Piecewise-polynomial dense output of contact elements: one row per sample interval
    of one element, polynomials in s = (t - start) / length, power coefficients lowest
    first. The force anywhere is the element's law (contact_force) of the deflection and
    rate polynomials and of k(s) = k0 + (k1 - k0) s; ``force`` holds the raw (unlimited)
    law as a polynomial, for its roots and signs. Damping, half backlash and law code are
    per row (the row's element's)."""
    start: np.ndarray         # s
    length: np.ndarray        # s
    state: np.ndarray         # +1 / 0 / -1
    deflection: np.ndarray    # (n, 6) m
    rate: np.ndarray          # (n, 6) m/s
    k0: np.ndarray            # (n,) N/m at the start of each row
    k1: np.ndarray            # (n,) N/m at its end
    force: np.ndarray         # (n, 6), or (n, 7) with a varying stiffness: N, 0 apart
    damping: np.ndarray       # (n,) N s/m
    half_backlash: np.ndarray  # (n,) m
    law_code: np.ndarray      # (n,) physics.contact.THESIS or ELASTOBACKLASH

    def __repr__(self) -> str:
        return (f"{type(self).__name__}({len(self.start)} rows, force of degree "
                f"{self.force.shape[1] - 1})")

    @property
    def end(self) -> np.ndarray:
        return self.start + self.length

    def force_of_rows(self, rows: np.ndarray, s: np.ndarray) -> np.ndarray:
        """F (N) of rows ``rows`` at s (rows,) or (rows, m) in [0, 1]: the contact law."""
        s = np.asarray(s, float)
        col = (slice(None),) + (None,) * (s.ndim - 1)
        k = self.k0[rows][col] + (self.k1[rows] - self.k0[rows])[col] * s
        return contact_force(self.state[rows][col], polyval(self.deflection[rows], s),
                             polyval(self.rate[rows], s), k, self.damping[rows][col],
                             self.half_backlash[rows][col], self.law_code[rows][col])


def dense_rows(run: Run, elements: np.ndarray, laws: list[ContactLaw], column: np.ndarray,
               sample: np.ndarray) -> dict:
    """The fields of DenseRows for rows on intervals [t_i, t_i+1], i = ``sample``, of the
    elements ``elements[column]`` with laws ``laws[column]``: on each the quintic Hermite
    d(t) through d, d', d'' at both ends, and F = k (d - s b) + c d'(t) from it (a quintic
    in t; with a varying stiffness, k linear in t between the samples' values: a sextic).
    F has degree 6 in every row when any element of the run varies, so that a row's numbers
    do not depend on the elements batched with it."""
    j, nxt = elements[column], sample + 1
    t = np.asarray(run.t, float)
    h = t[nxt] - t[sample]
    st = run.states[sample, j]
    stf = st.astype(float)
    damping = np.array([law.damping for law in laws])[column]
    b = np.array([law.half_backlash for law in laws])[column]
    code = np.array([law.law for law in laws], dtype=int)[column]
    k0 = np.array([law.stiffness[0] for law in laws])[column]
    k1 = k0.copy()
    for c in (c for c, law in enumerate(laws) if law.varying):
        at = column == c
        k0[at], k1[at] = laws[c].stiffness[sample[at]], laws[c].stiffness[nxt[at]]
    d, r, a = run.deflections, run.deflection_rates, run.deflection_accelerations
    d0, r0, a0 = d[sample, j], r[sample, j], a[sample, j]
    d1, r1, a1 = d[nxt, j], r[nxt, j], a[nxt, j]
    D = quintic(d0, r0, a0, d1, r1, a1, h)
    E = quintic(d0 - stf * b, r0, a0, d1 - stf * b, r1, a1, h)
    rate = np.zeros_like(E)
    rate[:, :5] = derivative(D) / h[:, None]
    if not np.any(np.asarray(run.parameters.contact_kvar_joint) >= 0):
        F = k0[:, None] * E + damping[:, None] * rate
    else:   # k(s) = k0 + (k1 - k0) s times E(s): one degree more
        F = np.zeros((len(sample), 7))
        F[:, :6] = k0[:, None] * E + damping[:, None] * rate
        F[:, 1:] += (k1 - k0)[:, None] * E
    F = np.where((st != 0)[:, None], F, 0.0)
    return dict(start=t[sample], length=h, state=st.copy(), deflection=D, rate=rate, k0=k0,
                k1=k1, force=F, damping=damping, half_backlash=b, law_code=code)


@dataclass(frozen=True, eq=False, repr=False)
class MeshDense(DenseRows):
    """The dense output of one contact element over the whole run (every sample interval
    of positive length), with its law."""
    mesh: str = ""
    law: ContactLaw | None = None

    def force_at(self, t: np.ndarray) -> np.ndarray:
        """F at times t (s) from the dense output (right-continuous at contact changes)."""
        t = np.asarray(t, float)
        row = np.clip(np.searchsorted(self.start, t, side="right") - 1, 0, len(self.start) - 1)
        return self.force_of_rows(row, (t - self.start[row]) / self.length[row])


def mesh_dense(run: Run, mesh: str) -> MeshDense:
    """The dense output of ``mesh`` (dense_rows on every sample interval); RattleError when
    its law is unknown or its samples give none."""
    elements = np.array([run.element_index(mesh)])
    laws, problems = contact_laws(run, elements)
    if problems[0]:
        raise RattleError(problems[0])
    starts = sample_intervals(run)
    jump = state_jumps(run, elements, starts)[0]
    if jump:
        raise RattleError(jump)
    rows = dense_rows(run, elements, laws, np.zeros(len(starts), int), starts)
    return MeshDense(**rows, mesh=mesh, law=laws[0])


# --- integrals and peaks --------------------------------------------------------------
def real_roots(c: np.ndarray, lo: np.ndarray, hi: np.ndarray, imag: float) -> np.ndarray:
    """Real roots in (lo, hi) of polynomials c (n, m + 1), lowest power first, as (n, m),
    sorted, NaN where none: the eigenvalues of their companion matrices, all at once, real
    where |imaginary part| <= ``imag`` max(1, |x|). A leading coefficient below 1e-13 of the
    largest is raised to that (np.roots would drop it): on [0, 1] this moves the polynomial
    by at most 1e-13 of its largest coefficient, so a root it adds there sits next to a
    true root. An extra cut or peak candidate changes nothing (both are exact wherever
    they fall); a root lost as a near-double pair turns complex leaves |F| < 1e-13 of its
    scale on the piece."""
    n, m = c.shape[0], c.shape[1] - 1
    if n == 0 or m < 1:
        return np.full((n, max(m, 0)), np.nan)
    scale = np.maximum(np.max(np.abs(c), axis=1), 1e-300)
    lead = c[:, -1]
    lead = np.where(np.abs(lead) < 1e-13 * scale, np.copysign(1e-13 * scale, lead), lead)
    comp = np.zeros((n, m, m))
    comp[:, 1:, :-1] = np.eye(m - 1)
    comp[:, :, -1] = -c[:, :m] / lead[:, None]
    roots = np.linalg.eigvals(comp)
    real = np.abs(roots.imag) <= imag * np.maximum(1.0, np.abs(roots))
    x = np.where(real, roots.real, np.nan)
    x = np.where((x > lo[:, None]) & (x < hi[:, None]), x, np.nan)
    return np.sort(x, axis=1)


def _apply(what: str, f: np.ndarray) -> np.ndarray:
    return f * f if what == "square" else (np.abs(f) if what == "abs" else f)


def _quadrature(dense: DenseRows, rows: np.ndarray, a: np.ndarray, b: np.ndarray,
                what: str) -> np.ndarray:
    """7-point Gauss-Legendre of g(F) over [a, b] (s units) of each row, summed node by
    node."""
    f = _apply(what, dense.force_of_rows(rows, a[:, None] + (b - a)[:, None] * GL_NODES))
    total = np.zeros(len(rows))
    for k, w in enumerate(GL_WEIGHTS):
        total += w * f[:, k]
    return (b - a) * total


def integrals(dense: DenseRows, rows: np.ndarray, ua: np.ndarray, ub: np.ndarray,
              what: str) -> np.ndarray:
    """Integral over t of g(F) on the rows' sub-intervals [ua, ub] (in s units): g = |F|
    ('abs'), F ('signed') or F^2 ('square'); the limited law's F is 0 where it would pull.
    Rows where F may change sign (Bernstein coefficients of both signs) are split at the
    real roots of F, so that 7-point Gauss-Legendre is exact on every piece."""
    c = dense.force[rows]
    one_sign = _one_sign(c)
    out = np.zeros(rows.size)
    if np.any(one_sign):
        out[one_sign] = _quadrature(dense, rows[one_sign], ua[one_sign], ub[one_sign], what)
    split = np.flatnonzero(~one_sign)
    if split.size:
        lo, hi = ua[split], ub[split]
        roots = real_roots(c[split], lo, hi, 1e-9)
        cuts = np.column_stack([lo, np.where(np.isnan(roots), hi[:, None], roots), hi])
        cuts = np.sort(cuts, axis=1)    # unused roots sit at hi: empty pieces add 0
        total = np.zeros(split.size)
        for p in range(cuts.shape[1] - 1):
            total += _quadrature(dense, rows[split], cuts[:, p], cuts[:, p + 1], what)
        out[split] = total
    return out * dense.length[rows]


def _one_sign(c: np.ndarray) -> np.ndarray:
    """Rows of polynomials c (n, m) that do not change sign on [0, 1]: their Bernstein
    coefficients all have one sign (the polynomial lies within their hull)."""
    bern = _combine(c.T, to_bernstein(c.shape[1] - 1).T)
    return np.all(bern >= 0, axis=1) | np.all(bern <= 0, axis=1)


def peaks(dense: DenseRows, rows: np.ndarray, ua: np.ndarray, ub: np.ndarray) -> np.ndarray:
    """Largest |F| of each row's polynomial on [ua, ub]: at the ends and at the real roots of
    dF/ds inside (real_roots, all rows at once), sought only on rows where dF/ds may
    change sign (on the others F is monotone: its extremes are at the ends)."""
    if not rows.size:
        return np.zeros(0)
    dc = derivative(dense.force[rows])
    out = np.max(np.abs(dense.force_of_rows(rows, np.column_stack([ua, ub]))), axis=1)
    turn = np.flatnonzero(~_one_sign(dc))
    if turn.size:
        x = real_roots(dc[turn], ua[turn], ub[turn], 1e-7)
        x = np.where(np.isnan(x), ua[turn, None], x)
        inner = np.max(np.abs(dense.force_of_rows(rows[turn], x)), axis=1)
        out[turn] = np.maximum(out[turn], inner)
    return out
