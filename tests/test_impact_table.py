"""The impact table (engine_model.impact_table) of a real run, batched over every row and
every mesh (issue 18), against the algorithm it replaced: mesh by mesh, the real roots of
each sign-changing row one by one (np.roots), the sums as matrix products. The same impacts
bit for bit; impulse and peak force within the round-off derived below; one impulse
against adaptive quadrature of the dense force."""
from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import quad

import engine_model as em
from engine_model.impact_table import impact_table
from engine_model.physics.contact import contact_force
from engine_model.rattle import contact_law, every_impact, impacts, mesh_dense

from conftest import URDF

EPS = np.finfo(float).eps
ARCT = 0.2e-3
WINDOW = (0.1, 0.2)          # s: the second cycle at 1200 rpm (1 settling + 1 measured)


@pytest.fixture(scope="module")
def run():
    """The timing train at 1200 rpm, two cycles: about 700 impacts on 20 meshes."""
    model = em.load_model(URDF / "timing_train_i6.urdf")
    return em.simulate(model, speed_rpm=1200, cycles=2, backend="compiled", check=False)


# --- the reference: the algorithm before issue 18 -----------------------------------------
def hermite_basis() -> np.ndarray:
    """Power coefficients (rows: y0, y0', y0'', y1, y1', y1''; columns s^0..s^5) of the
    quintic Hermite basis on [0, 1], from its 36 conditions (the entries are multiples of
    1/2: rounding the inverse to them makes it exact)."""
    s = np.arange(6)
    at0 = np.array([[float(j == 0) for j in s], [float(j == 1) for j in s],
                    [2.0 * (j == 2) for j in s]])
    at1 = np.array([np.ones(6), s, s * (s - 1)], dtype=float)
    return np.round(2 * np.linalg.inv(np.vstack([at0, at1])).T) / 2


GL_X, GL_W = np.polynomial.legendre.leggauss(7)
GL_X, GL_W = 0.5 * (GL_X + 1), 0.5 * GL_W


def values(c, x):
    """Polynomials c (n, m), lowest power first, at x (n, k)."""
    return np.stack([np.polynomial.polynomial.polyval(x[i], c[i]) for i in range(len(c))])


def roots_in(c, lo, hi, imag):
    coef = np.trim_zeros(c[::-1], "f")
    if coef.size <= 1:
        return []
    r = np.roots(coef)
    r = r[np.abs(r.imag) <= imag * np.maximum(1.0, np.abs(r))].real
    return sorted(x for x in r if lo < x < hi)


def reference_rows(run, mesh):
    """The mesh's dense rows on every sample interval: D, rate, F coefficients and the
    per-row round-off scales S_D = sum_jk |y_k Q_kj|, S_R = sum_jk j |y_k Q_kj| / h."""
    j = run.element_index(mesh)
    law = contact_law(run, mesh)
    assert not law.varying        # (the timing train's meshes have a constant stiffness)
    t = run.t
    i = np.flatnonzero(np.diff(t) > 0)
    h = t[i + 1] - t[i]
    d, r, a = (run.deflections[:, j], run.deflection_rates[:, j],
               run.deflection_accelerations[:, j])
    st = run.states[i, j].astype(float)
    Q = hermite_basis()
    y = np.stack([d[i], h * r[i], h * h * a[i], d[i + 1], h * r[i + 1], h * h * a[i + 1]], 1)
    shift = np.zeros_like(y)
    shift[:, [0, 3]] = (st * law.half_backlash)[:, None]
    D, E = y @ Q, (y - shift) @ Q
    rate = np.zeros_like(D)
    rate[:, :5] = D[:, 1:] * np.arange(1, 6) / h[:, None]
    k0 = law.stiffness[i]
    F = np.where((st != 0)[:, None], k0[:, None] * E + law.damping * rate, 0.0)
    terms = np.abs(y) @ np.abs(Q)
    S_D, S_R = terms.sum(1), (terms * np.arange(6)).sum(1) / h
    return dict(i=i, start=t[i], h=h, D=D, rate=rate, F=F, k=k0, law=law,
                state=run.states[i, j], scale=(S_D, S_R))


def reference_impacts(run, mesh, arct, window):
    """Impulse, peak and the round-off bounds of each impact of ``mesh`` in ``window``,
    row by row."""
    rows = reference_rows(run, mesh)
    law = rows["law"]
    ev = run.contact_events(mesh)
    hit = np.flatnonzero(ev.is_impact & (ev.t >= window[0]) & (ev.t < window[1]))
    out = []
    for e in hit:
        t_next = ev.t[e + 1] if e + 1 < len(ev) else run.t[-1]
        t_w = ev.t[e] + min(arct, t_next - ev.t[e])
        first, last = np.searchsorted(rows["start"], [ev.t[e], t_w])
        impulse, peak, bound_i, bound_p, split = 0.0, 0.0, 0.0, 0.0, False
        for n in range(first, last):
            ub = min(1.0, (t_w - rows["start"][n]) / rows["h"][n])
            if ub <= 0:
                continue

            def force(x):
                k = rows["k"][n]
                return contact_force(rows["state"][n], values(rows["D"][n:n + 1], x),
                                     values(rows["rate"][n:n + 1], x), k, law.damping,
                                     law.half_backlash, law.law)
            cuts = [0.0, *roots_in(rows["F"][n], 0.0, ub, 1e-9), ub]
            split |= len(cuts) > 2
            for a, b in zip(cuts[:-1], cuts[1:]):
                x = np.array([a + (b - a) * GL_X])
                impulse += (b - a) * float((np.abs(force(x)) @ GL_W)[0]) * rows["h"][n]
            dF = rows["F"][n][1:] * np.arange(1, rows["F"].shape[1])
            x = np.array([[0.0, ub, *roots_in(dF, 0.0, ub, 1e-7)]])
            peak = max(peak, float(np.max(np.abs(force(x)))))
            S_D, S_R = rows["scale"][0][n], rows["scale"][1][n]
            row_bound = 42 * EPS * (rows["k"][n] * S_D + law.damping * S_R)
            bound_i += ub * rows["h"][n] * row_bound
            bound_p = max(bound_p, row_bound)
        out.append((ev.t[e], impulse, peak, bound_i + 20 * EPS * impulse,
                    bound_p + 4 * EPS * peak, split, t_w))
    return out


# Round-off bound of the comparison (both sides compute the same formula; only the order
# of the sums differs). A row's data y_k (d, h d', h^2 d'' at both ends) are formed by the
# same operations on both sides. Its coefficients sum_k y_k Q_kj (6 terms) are rounded
# within gamma_6 sum_k |y_k Q_kj| on each side (Higham, Accuracy and Stability, 3.1), and the
# polynomial at s in [0, 1] by Horner within gamma_12 sum_j |coef_j| more; so d(s) differs by
# at most 2 (6 + 12) eps S_D and d'(s) by 2 (18) eps S_R, and F = k (d - s b) + c d' by
# 36 eps (k S_D + c S_R) plus the rounding of its three operations on each side, within 6 eps
# (k |d - s b| + c |d'|) <= 6 eps (k S_D + c S_R): 42 eps (k S_D + c S_R) per row (the
# row_bound above). The impulse adds the rows' h (b - a) row_bound and the 7-term
# Gauss-Legendre sums (7 eps of the sum of positive terms on each side), the piece and
# row sums and the scaling by h and b - a: 20 eps of the impulse. Cutting at roots that
# differ by delta changes the integral of |F| by O(|F'| delta^2) (Gauss-Legendre is exact
# on either side of the true root up to the kink): delta ~ 1e-15 for simple roots, far below.
# The peak is F at the ends or at a root of F' (first order insensitive to its position):
# row_bound and 4 eps of the peak.
def test_the_batched_table_equals_the_row_by_row_algorithm(run):
    table = impact_table(run, ARCT, window=WINDOW)
    n = len(table["impact_time"])
    assert n > 300 and len(set(table["impact_mesh"].tolist())) > 10
    at = 0
    for j, mesh in enumerate(run.mesh_names):
        mine = table["impact_mesh"] == j
        ref = reference_impacts(run, mesh, ARCT, WINDOW)
        assert np.count_nonzero(mine) == len(ref)
        if not ref:
            continue
        t, impulse, peak, bound_i, bound_p, _, _ = map(np.array, zip(*ref))
        assert np.array_equal(table["impact_time"][mine], t)
        ev = run.contact_events(mesh)
        hit = ev.is_impact & (ev.t >= WINDOW[0]) & (ev.t < WINDOW[1])
        assert np.array_equal(table["impact_flank"][mine], ev.after[hit])
        assert np.array_equal(table["impact_velocity"][mine], np.abs(ev.velocity[hit]))
        assert np.all(np.abs(table["impact_impulse"][mine] - impulse) <= bound_i), mesh
        assert np.all(np.abs(table["impact_peak_force"][mine] - peak) <= bound_p), mesh
        at += len(ref)
    assert at == n
    assert np.all(np.diff(table["impact_time"]) >= 0)


def test_one_mesh_alone_gives_the_numbers_of_the_batch_bit_for_bit(run):
    """A row's numbers do not depend on the rows computed with it (elementwise sums)."""
    every = every_impact(run, arct=ARCT, window=WINDOW)
    for mesh in run.mesh_names[::3]:
        alone = impacts(run, mesh, arct=ARCT, window=WINDOW)
        for name in ("t", "flank", "velocity", "impulse", "peak_force", "duration",
                     "complete", "counted"):
            assert np.array_equal(getattr(alone, name), getattr(every[mesh], name)), name


def test_impulses_against_adaptive_quadrature_of_the_dense_force(run):
    """The largest impulse, and one whose window holds a sign change of F (cut at its root),
    against scipy's quad of |F| from the dense output with breaks at the samples. Both
    integrate the same computed F, whose evaluation (Horner, then the law's three
    operations) errs by at most 15 eps (k S_D + c S_R) at any point: at 7 nodes here, at
    quad's own nodes there, so they differ by twice its integral over the window, below the
    impact's bound of the comparison above (42 eps per row and 20 eps of the impulse), and
    by quad's own error estimate."""
    table = impact_table(run, ARCT, window=WINDOW)
    top = int(np.argmax(table["impact_impulse"]))
    mesh = run.mesh_names[table["impact_mesh"][top]]
    chosen = [(mesh, r) for r in reference_impacts(run, mesh, ARCT, WINDOW)
              if r[0] == table["impact_time"][top]]
    for mesh in run.mesh_names:
        split = [r for r in reference_impacts(run, mesh, ARCT, WINDOW) if r[5]]
        if split:
            chosen.append((mesh, split[0]))
            break
    assert len(chosen) == 2
    for mesh, (t_i, _, _, bound, _, _, t_w) in chosen:
        hit = impacts(run, mesh, arct=ARCT, window=WINDOW)
        k = int(np.flatnonzero(hit.t == t_i)[0])
        dense = mesh_dense(run, mesh)
        breaks = dense.start[(dense.start > t_i) & (dense.start < t_w)]
        value, error = quad(lambda x: abs(float(dense.force_at(np.array([x]))[0])), t_i, t_w,
                            points=breaks, epsabs=0, epsrel=1e-12, limit=500)
        assert abs(hit.impulse[k] - value) <= error + bound, (mesh, t_i)
