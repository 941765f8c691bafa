"""Impact impulse and mesh statistics (engine_model.rattle), each against a reference:
synthetic contact histories whose integrals are worked out by hand here, and a converged
fine-step re-run of a real impact."""
from __future__ import annotations

import math

import numpy as np
import pytest
from click.testing import CliRunner

import engine_model as em
from engine_model.rattle import (ARCT_DEFAULT, F_MIN_DEFAULT, V_MIN_DEFAULT, RattleError,
                                 impact_impulse, impacts, mesh_statistics, rattle_report)
from engine_model.physics.contact import ELASTOBACKLASH, THESIS
from engine_model.run import Run, RunParameters

from conftest import URDF

B = 1e-4      # half backlash (m)
K = 1e8       # mesh stiffness (N/m)
C = 1000.0    # mesh damping (N s/m)


# --- a synthetic Run ------------------------------------------------------------------------
class History:
    """Samples of one mesh built piece by piece: free flight at constant speed, and contacts
    in which d = +-(b + v tau - q tau^2 / 2) (entry speed v, constant deceleration q), so that
    F = +-(k (v tau - q tau^2/2) + c (v - q tau)) exactly."""

    def __init__(self, t0=0.0, d0=0.0, v0=0.0):
        self.t, self.d, self.r, self.a, self.s = [t0], [d0], [v0], [0.0], [0]
        self.events = []

    def _add(self, t, d, r, a, s):
        for lst, val in zip((self.t, self.d, self.r, self.a, self.s), (t, d, r, a, s)):
            lst.append(val)

    def fly(self, duration, n=4):
        """Free flight at the current rate (d'' = 0)."""
        t0, d0, r0 = self.t[-1], self.d[-1], self.r[-1]
        for x in np.linspace(0, duration, n + 1)[1:]:
            self._add(t0 + x, d0 + r0 * x, r0, 0.0, 0)

    def contact(self, flank, v, q, taus, stop=True):
        """An impact now on ``flank`` (+1/-1) at entry speed v (> 0) and deceleration q,
        sampled at offsets ``taus`` (s); with ``stop`` the contact ends at tau = 2 v / q."""
        t0, sg = self.t[-1], flank
        end = 2 * v / q
        taus = [x for x in taus if 0 < x < end] + ([end] if stop else [])
        # the event sample pair: state before (apart, d'' = 0) and after (in contact)
        self.events.append((t0, 0, sg, sg * v))
        self._add(t0, sg * B, sg * v, -sg * q, sg)
        for x in taus:
            self._add(t0 + x, sg * (B + v * x - q * x * x / 2), sg * (v - q * x), -sg * q, sg)
        if stop:
            te = t0 + end
            self.events.append((te, sg, 0, -sg * v))
            self._add(te, sg * B, -sg * v, 0.0, 0)

    def arrays(self):
        t = np.array(self.t)
        d, r, a = (np.array(x)[:, None] for x in (self.d, self.r, self.a))
        s = np.array(self.s, dtype=np.int8)[:, None]
        F = np.where(s != 0, K * (d - s * B) + C * r, 0.0)
        return t, d, r, a, s, F


def parameters(n: int, law: int = THESIS, **replace) -> RunParameters:
    """The parameters of n tooth meshes with this file's K, C, B."""
    values = dict(contact_kind=("tooth",) * n, contact_law=np.full(n, law, np.int8),
                  contact_stiffness=np.full(n, K), contact_damping=np.full(n, C),
                  contact_half_backlash=np.full(n, B), contact_kvar_joint=np.full(n, -1),
                  contact_kvar_knots=(None,) * n, contact_kvar_coefficients=(None,) * n,
                  joint_nominal_speed=np.zeros(1))
    return RunParameters(**{**values, **replace})


def make_run(histories: list[History], names=None) -> Run:
    """A Run with the given mesh histories (all on one time axis) and zeros elsewhere."""
    parts = [h.arrays() for h in histories]
    t = parts[0][0]
    for p in parts[1:]:
        assert np.array_equal(p[0], t)
    d, r, a, s, F = (np.hstack([p[i] for p in parts]) for i in range(1, 6))
    names = tuple(names or [f"m{i}" for i in range(len(histories))])
    ev = sorted((e[0], j, *e[1:]) for j, h in enumerate(histories) for e in h.events)
    ev = np.array(ev, float).reshape(-1, 5)
    nt = len(t)
    z = np.zeros((nt, 1))
    return Run(t=t, joint_names=("j",), joint_units=("rad",), positions=z, velocities=z,
               accelerations=z, mesh_names=names, deflections=d, deflection_rates=r,
               deflection_accelerations=a, forces=F, states=s,
               mesh_half_backlash=np.full(len(names), B), event_t=ev[:, 0],
               event_mesh=ev[:, 1].astype(int), event_before=ev[:, 2].astype(np.int8),
               event_after=ev[:, 3].astype(np.int8), event_velocity=ev[:, 4],
               work_in=np.zeros(nt), dissipated=np.zeros(nt), kinetic_energy=np.zeros(nt),
               potential_energy=np.zeros(nt), parameters=parameters(len(names)))


def hand_integral_abs(v, q, T):
    """The integral of |F| over [0, T] of F = k (v tau - q tau^2/2) + c (v - q tau), by hand:
    F = A tau^2 + Bq tau + Cc with one root tau* (F > 0 before it)."""
    A, Bq, Cc = -K * q / 2, K * v - C * q, C * v

    def P(x):   # antiderivative
        return A * x ** 3 / 3 + Bq * x ** 2 / 2 + Cc * x
    root = (-Bq - math.sqrt(Bq * Bq - 4 * A * Cc)) / (2 * A)   # the positive root (A < 0)
    if root >= T:
        return P(T)
    return P(root) - (P(T) - P(root))


def hand_peak(v, q, T):
    A, Bq, Cc = -K * q / 2, K * v - C * q, C * v
    vertex = -Bq / (2 * A)
    candidates = [Cc, A * T * T + Bq * T + Cc]
    if 0 < vertex < T:
        candidates.append(Cc - Bq * Bq / (4 * A))
    return max(abs(x) for x in candidates)


V1, Q1 = 0.2, 1000.0          # contact lasts 2 v / q = 0.4 ms
V2, Q2 = 0.1, 400.0           # 0.5 ms
TAUS = [0.03e-3, 0.11e-3, 0.17e-3, 0.26e-3, 0.31e-3, 0.44e-3]   # not on the ARCT ends


def two_impacts() -> History:
    """Drive-flank impact at 1 ms (v1, contact 0.4 ms), 2 ms of flight across the backlash,
    back-flank impact at 3.4 ms (v2, contact 0.5 ms), 1 ms apart."""
    h = History(t0=0.0, d0=B - V1 * 1e-3, v0=V1)
    h.fly(1e-3)
    h.contact(+1, V1, Q1, TAUS)
    h.r[-1] = -V2                       # leaves towards the back flank at v2
    h.fly((2 * B) / V2)                 # crosses the backlash in 2 ms
    h.d[-1] = -B
    h.contact(-1, V2, Q2, TAUS)
    h.r[-1] = V2
    h.fly(1e-3)
    return h


# --- impulse of hand-worked histories -------------------------------------------------------
def test_impulse_cut_by_arct_both_flanks():
    run = make_run([two_impacts()])
    arct = 0.2e-3                       # shorter than both contacts
    imp = impacts(run, "m0", arct=arct)
    assert list(imp.flank) == [1, -1]
    np.testing.assert_allclose(imp.t, [1e-3, 3.4e-3], rtol=0, atol=1e-15)
    np.testing.assert_allclose(imp.velocity, [V1, V2], rtol=1e-14)
    np.testing.assert_allclose(imp.impulse, [hand_integral_abs(V1, Q1, arct),
                                             hand_integral_abs(V2, Q2, arct)], rtol=1e-11)
    np.testing.assert_allclose(imp.peak_force, [hand_peak(V1, Q1, arct),
                                                hand_peak(V2, Q2, arct)], rtol=1e-11)
    np.testing.assert_allclose(imp.duration, [2 * V1 / Q1, 2 * V2 / Q2], rtol=1e-12)
    assert imp.counted.all() and imp.complete.all()


def test_impulse_cut_by_contact_end_with_damper_pull():
    """ARCT longer than the contact: the integral stops at the contact's end, and |F| counts
    the end where the thesis law's damper pulls (F < 0 before the teeth part)."""
    run = make_run([two_impacts()])
    imp = impacts(run, "m0", arct=5e-3)
    T1, T2 = 2 * V1 / Q1, 2 * V2 / Q2
    expected = [hand_integral_abs(V1, Q1, T1), hand_integral_abs(V2, Q2, T2)]
    signed = K * (V1 * T1 ** 2 / 2 - Q1 * T1 ** 3 / 6) + C * (V1 * T1 - Q1 * T1 ** 2 / 2)
    assert expected[0] > signed * 1.001           # the pulling end does count
    np.testing.assert_allclose(imp.impulse, expected, rtol=1e-11)


def test_v_min_and_f_min_decide_what_counts():
    run = make_run([two_impacts()])
    arct = 0.2e-3
    p1, p2 = hand_peak(V1, Q1, arct), hand_peak(V2, Q2, arct)
    i1, i2 = hand_integral_abs(V1, Q1, arct), hand_integral_abs(V2, Q2, arct)
    # v_min between the two entry speeds drops the slower one
    r = impact_impulse(run, arct=arct, v_min=0.5 * (V1 + V2), f_min=0.0)
    assert r["m0"] == pytest.approx(i1, rel=1e-11) and r.counts["m0"] == 1
    # f_min between the two peaks drops the weaker one
    lo, hi = sorted([p1, p2])
    r = impact_impulse(run, arct=arct, v_min=0.0, f_min=0.5 * (lo + hi))
    assert r["m0"] == pytest.approx(i1 if p1 > p2 else i2, rel=1e-11)
    # thresholds are inclusive (>=)
    r = impact_impulse(run, arct=arct, v_min=V2, f_min=min(p1, p2) * (1 - 1e-9))
    assert r.counts["m0"] == 2
    r = impact_impulse(run, arct=arct, v_min=V1 * 1.000001)
    assert r["m0"] == 0.0 and r.counts["m0"] == 0


def test_window_takes_impacts_by_their_start():
    run = make_run([two_impacts()])
    arct = 0.2e-3
    i1 = hand_integral_abs(V1, Q1, arct)
    # ends 0.05 ms after the first impact: its whole ARCT window still counts
    r = impact_impulse(run, arct=arct, window=(0.0, 1.05e-3))
    assert r["m0"] == pytest.approx(i1, rel=1e-11) and r.counts["m0"] == 1
    r = impact_impulse(run, arct=arct, window=(1.05e-3, 4.4e-3))
    assert r["m0"] == pytest.approx(hand_integral_abs(V2, Q2, arct), rel=1e-11)
    assert r.settings.window == (1.05e-3, 4.4e-3)
    with pytest.raises(RattleError, match="not inside the run"):
        impact_impulse(run, window=(0.0, 1.0))


def test_total_is_the_sum_over_meshes():
    """A second mesh with the mirror-image history (flanks swapped): same impulse, and the
    total is the sum."""
    mirror = two_impacts()
    mirror.d, mirror.r, mirror.a = ([-x for x in v] for v in (mirror.d, mirror.r, mirror.a))
    mirror.s = [-x for x in mirror.s]
    mirror.events = [(te, -b, -a, -v) for te, b, a, v in mirror.events]
    run = make_run([two_impacts(), mirror], names=("front", "rear"))
    r = impact_impulse(run, arct=0.2e-3)
    assert list(impacts(run, "rear").flank) == [-1, 1]
    assert r["front"] == pytest.approx(r["rear"], rel=1e-13)
    assert r["total"] == pytest.approx(r["front"] + r["rear"], rel=1e-15)
    assert set(r) == {"front", "rear", "total"} and r.counts["total"] == 4


def test_impact_still_in_contact_at_run_end():
    h = History(t0=0.0, d0=B - V1 * 1e-3, v0=V1)
    h.fly(1e-3)
    h.contact(+1, V1, Q1, [0.05e-3, 0.1e-3, 0.15e-3], stop=False)   # run ends at +0.15 ms
    run = make_run([h])
    imp = impacts(run, "m0", arct=0.2e-3)
    assert not imp.complete[0]
    assert imp.impulse[0] == pytest.approx(hand_integral_abs(V1, Q1, 0.15e-3), rel=1e-11)


def test_statistics_of_the_synthetic_history():
    run = make_run([two_impacts()])
    T = run.t[-1]
    st = mesh_statistics(run)["m0"]
    T1, T2 = 2 * V1 / Q1, 2 * V2 / Q2
    assert (st.impacts, st.drive_impacts, st.back_impacts, st.separations) == (2, 1, 1, 2)
    assert st.contact_fraction == pytest.approx((T1 + T2) / T, rel=1e-12)
    # mean F^2 by hand: the square of each contact's quadratic, integrated exactly
    def square_integral(v, q, Tc):
        p = np.polynomial.Polynomial([C * v, K * v - C * q, -K * q / 2]) ** 2
        return p.integ()(Tc)
    rms = math.sqrt((square_integral(V1, Q1, T1) + square_integral(V2, Q2, T2)) / T)
    assert st.rms_force == pytest.approx(rms, rel=1e-11)
    assert st.peak_force == pytest.approx(max(hand_peak(V1, Q1, T1), hand_peak(V2, Q2, T2)),
                                          rel=1e-11)
    # the deflection is piecewise quadratic: its time mean and the RMS of d - mean by hand
    t, d, r, a = (np.array(x) for x in (run.t, run.deflections[:, 0],
                                       run.deflection_rates[:, 0],
                                       run.deflection_accelerations[:, 0]))
    m1 = m2 = 0.0
    for i in range(len(t) - 1):
        h = t[i + 1] - t[i]
        if h <= 0:
            continue
        p = np.polynomial.Polynomial([d[i], r[i], a[i] / 2])     # exact within a piece
        P1, P2 = p.integ(), (p * p).integ()
        m1 += P1(h)
        m2 += P2(h)
    mean = m1 / T
    assert st.mean_deflection == pytest.approx(mean, rel=1e-11)
    assert st.rms_dte == pytest.approx(math.sqrt(m2 / T - mean ** 2), rel=1e-8)


def test_limited_law_counts_only_the_push():
    """The elastobacklash law: F = 0 where the raw law would pull; the impulse is then the
    integral of the positive part only."""
    h = two_impacts()
    run = make_run([h])
    s = run.states
    raw = run.forces
    limited = np.where(s > 0, np.maximum(raw, 0), np.minimum(raw, 0))
    run = Run(**{**run.__dict__, "forces": limited,
                 "parameters": parameters(1, ELASTOBACKLASH)})
    imp = impacts(run, "m0", arct=5e-3)
    A, Bq, Cc = -K * Q1 / 2, K * V1 - C * Q1, C * V1
    root = (-Bq - math.sqrt(Bq * Bq - 4 * A * Cc)) / (2 * A)
    push = A * root ** 3 / 3 + Bq * root ** 2 / 2 + Cc * root
    assert imp.impulse[0] == pytest.approx(push, rel=1e-10)


def test_stiffness_varying_along_the_run():
    """A per-tooth stiffness variation k = K f(theta), f(theta) = 1 + 0.3 sin(theta), with the
    joint turning at 2 pi per 2 ms, so k(t) = K (1 + 0.3 sin(2 pi t / 2 ms)): the dense output
    takes k at every sample from the run's own variation table (as the solver does) and the
    impulse agrees with adaptive quadrature of the exact force to the accuracy of k
    interpolated linearly between samples (samples 0.02 ms apart: (h w)^2 / 8 * 0.3 ~ 5e-5;
    the 1-degree spline of f is exact to ~1e-11, far below)."""
    from scipy.integrate import quad
    from engine_model.rattle import contact_law
    from engine_model.tables import periodic_table_from_arrays

    def kappa(t):
        return K * (1 + 0.3 * np.sin(2 * np.pi * t / 2e-3))
    h = History(t0=0.0, d0=B - V1 * 1e-3, v0=V1)
    h.fly(1e-3)
    taus = list(np.arange(1, 20) * 0.02e-3)
    h.contact(+1, V1, Q1, taus)
    h.fly(1e-3)
    run = make_run([h])
    t, e = run.t, run.deflections[:, 0] - run.states[:, 0] * B
    F = np.where(run.states[:, 0] != 0, kappa(t) * e + C * run.deflection_rates[:, 0], 0.0)
    angle = np.arange(361.0)
    values = 1 + 0.3 * np.sin(np.radians(angle))
    values[-1] = values[0]
    table = periodic_table_from_arrays(angle, values)
    theta = (2 * np.pi * t / 2e-3)[:, None]
    run = Run(**{**run.__dict__, "forces": F[:, None], "positions": theta,
                 "parameters": parameters(1, contact_kvar_joint=np.zeros(1, int),
                                          contact_kvar_knots=(table.knots,),
                                          contact_kvar_coefficients=(table.coefficients,))})
    law = contact_law(run, "m0")
    np.testing.assert_allclose(law.stiffness, kappa(t), rtol=1e-10)
    arct = 0.2e-3

    def force(tau):
        x = 1e-3 + tau
        return abs(kappa(x) * (V1 * tau - Q1 * tau ** 2 / 2) + C * (V1 - Q1 * tau))
    reference = quad(force, 0.0, arct, epsabs=0, epsrel=1e-12, limit=200)[0]
    assert impacts(run, "m0", arct=arct).impulse[0] == pytest.approx(reference, rel=2e-4)


def test_settings_are_checked_and_reported():
    run = make_run([two_impacts()])
    with pytest.raises(RattleError, match="arct must be > 0"):
        impact_impulse(run, arct=0.0)
    with pytest.raises(RattleError, match="v_min must be >= 0"):
        impact_impulse(run, v_min=-1)
    with pytest.raises(RattleError, match="window must have finite t0 < t1"):
        impact_impulse(run, window=(2e-3, 1e-3))
    r = impact_impulse(run)
    assert (r.settings.arct, r.settings.v_min, r.settings.f_min) == (
        ARCT_DEFAULT, V_MIN_DEFAULT, F_MIN_DEFAULT)
    text = rattle_report(run)
    assert "ARCT = 0.2 ms, v_min = 0.01 m/s, f_min = 10 N" in text
    with pytest.raises(em.NameLookupError):
        impacts(run, "nope")


def test_format_1_laws_are_derived_once_on_reading():
    """A format-1 file stored no parameters: its values kept as attributes are used when they
    reproduce the forces, otherwise the thesis law is fitted, and the elastobacklash law on
    the pushing samples when the forces never pull."""
    from engine_model.results_v1 import element_law
    run = make_run([two_impacts()])
    s, F, d, r = run.states[:, 0], run.forces[:, 0], run.deflections[:, 0], \
        run.deflection_rates[:, 0]
    assert element_law(s, F, d, r, B, (K, C, THESIS)) == (K, C, THESIS, "stored values")
    k, c, law, how = element_law(s, F, d, r, B, (2 * K, C, THESIS))
    assert (how, law) == ("fit", THESIS)
    assert (k, c) == (pytest.approx(K, rel=1e-9), pytest.approx(C, rel=1e-9))
    limited = np.where(s > 0, np.maximum(F, 0), np.minimum(F, 0))
    k, c, law, how = element_law(s, limited, d, r, B)
    assert (how, law) == ("fit", ELASTOBACKLASH) and k == pytest.approx(K, rel=1e-9)


def test_forces_that_break_the_law_are_refused():
    run = make_run([two_impacts()])
    F = run.forces.copy()
    F[F != 0] *= 1 + 1e-3 * np.sin(np.arange(np.count_nonzero(F)))   # not k e + c d'
    run = Run(**{**run.__dict__, "forces": F})
    with pytest.raises(RattleError, match="do not follow its law F = k"):
        impact_impulse(run)


def with_states(run: Run, states: np.ndarray) -> Run:
    """``run`` with other contact states and the forces its law gives for them."""
    e = run.deflections - states * B
    F = np.where(states != 0, K * e + C * run.deflection_rates, 0.0)
    return Run(**{**run.__dict__, "states": states, "forces": F})


def without_event(run: Run, k: int) -> Run:
    keep = np.arange(len(run.event_t)) != k
    return Run(**{**run.__dict__, **{name: getattr(run, name)[keep] for name in (
        "event_t", "event_mesh", "event_before", "event_after", "event_velocity")}})


def test_samples_that_give_no_dense_output_are_refused_naming_the_first_mesh():
    """All meshes are computed in one batch, but the error is the one a mesh-by-mesh
    computation meets first: the first mesh (in the run's order) with a problem, and for
    it the law, then the time order, the state between samples, the state of the impact."""
    run = make_run([two_impacts(), two_impacts()], names=("a", "b"))
    flight = int(np.flatnonzero((run.t > 2e-3) & (run.t < 3e-3))[1])   # a sample in flight
    jump = run.states.copy()
    jump[flight, 1] = 1
    jumped = with_states(run, jump)
    message = (f"mesh 'b': contact state changes between samples at t = "
               f"{run.t[flight - 1]:.9g} and {run.t[flight]:.9g} s without an event sample "
               f"pair")
    for call in (lambda r: impact_impulse(r), lambda r: impacts(r, "b"),
                 lambda r: mesh_statistics(r)):
        with pytest.raises(RattleError) as err:
            call(jumped)
        assert str(err.value) == message
    # mesh b's first contact without its end: its ARCT window runs into the flight after it
    separation = int(np.flatnonzero((run.event_mesh == 1) & (run.event_after == 0))[0])
    lost = without_event(run, separation)
    start = run.event_t[separation]     # the first flight row starts at the lost event
    with pytest.raises(RattleError) as err:
        impact_impulse(lost, arct=1e-3)
    assert str(err.value) == (f"mesh 'b': samples at t = {start:.9g} s are not in the "
                              f"contact state of the impact before them")
    # mesh a's forces off its law come first, whatever b has
    F = lost.forces.copy()
    F[:, 0] *= 1.001
    with pytest.raises(RattleError, match="^contact element 'a': the stored forces do not"):
        impact_impulse(Run(**{**lost.__dict__, "forces": F}), arct=1e-3)
    swapped = run.t.copy()
    swapped[[flight, flight + 1]] = swapped[[flight + 1, flight]]
    backwards = Run(**{**run.__dict__, "t": swapped})
    with pytest.raises(RattleError, match="^run samples are not in time order$"):
        impact_impulse(backwards)

# --- a real impact: dense output against a converged fine-step trapezoid -------------------
def trapezoid_impulses(run: Run, mesh: str, arct: float) -> np.ndarray:
    """|F| by the trapezoid rule on the run's own samples over each impact's ARCT window
    (the force interpolated linearly at the window's end)."""
    ev = run.contact_events(mesh)
    j = run.mesh_names.index(mesh)
    t, F, s = run.t, np.abs(run.forces[:, j]), run.states[:, j]
    out = []
    for i in np.flatnonzero(ev.is_impact):
        t_next = ev.t[i + 1] if i + 1 < len(ev) else t[-1]
        t_w = ev.t[i] + min(arct, t_next - ev.t[i])
        sel = (t >= ev.t[i]) & (t <= t_w) & (s == ev.after[i])
        tt, ff = t[sel], F[sel]
        if tt[-1] < t_w:
            k = np.searchsorted(t, t_w)
            tt, ff = np.append(tt, t_w), np.append(ff, np.interp(t_w, t[k - 1:k + 1],
                                                                 F[k - 1:k + 1]))
        out.append(np.trapezoid(ff, tt))
    return np.array(out)


def test_dense_impulse_matches_converged_fine_steps():
    """The first three impacts of the backlash pair (thesis ch. 3.1): the dense-output impulse
    of a default run (rtol 1e-6, about 6 samples per contact) agrees with the trapezoid rule
    on a re-run with max_step 0.5 us (about 300 samples per contact) to 5e-5 relative, while
    the trapezoid rule on the default run's own samples is off by more than 1e-3."""
    model = em.load_model(URDF / "gear_pair_backlash.urdf")
    arct = ARCT_DEFAULT
    coarse = em.simulate(model, 1.1e-3)
    fine = em.simulate(model, 1.1e-3, rtol=1e-9, max_step=5e-7)
    dense = impacts(coarse, "mesh", arct=arct).impulse
    reference = trapezoid_impulses(fine, "mesh", arct)
    assert len(dense) == len(reference) == 3
    np.testing.assert_allclose(dense, reference, rtol=5e-5)
    sparse = trapezoid_impulses(coarse, "mesh", arct)
    assert np.max(np.abs(sparse / reference - 1)) > 1e-3
    # and the fine run's own dense output agrees with its trapezoid rule
    np.testing.assert_allclose(impacts(fine, "mesh", arct=arct).impulse, reference, rtol=1e-5)


def test_statistics_of_a_real_run_agree_with_fine_sampling():
    """Peak and RMS force and contact fraction of the idler's meshes from the dense output,
    against 1e6 samples of the same dense output and the events' own times."""
    run = em.simulate(em.load_model(URDF / "idler_6dof.urdf"), 0.06)
    from engine_model.rattle import mesh_dense
    st = mesh_statistics(run, window=(0.01, 0.06))
    t = np.linspace(0.01, 0.06, 1_000_001)
    for name in run.mesh_names:
        f = mesh_dense(run, name).force_at(t)
        assert st[name].peak_force == pytest.approx(np.max(np.abs(f)), rel=1e-6)
        assert st[name].rms_force == pytest.approx(np.sqrt(np.mean(f ** 2)), rel=1e-4)
        ev = run.contact_events(name)
        times = np.concatenate([[0.01], ev.t[(ev.t > 0.01) & (ev.t < 0.06)], [0.06]])
        state = [run.mesh_state(name)[np.searchsorted(run.t, x, side="right") - 1]
                 for x in times[:-1]]
        contact = sum(b - a for a, b, s in zip(times[:-1], times[1:], state) if s != 0)
        assert st[name].contact_fraction == pytest.approx(contact / 0.05, rel=1e-9)
        assert st[name].mean_force == pytest.approx(np.mean(f), rel=1e-4)


# --- the command --------------------------------------------------------------------------
def test_rattle_command(tmp_path):
    from engine_model.cli import main
    run = em.simulate(em.load_model(URDF / "gear_pair_backlash.urdf"), 0.01)
    path = tmp_path / "pair.h5"
    em.save_run(run, path)
    result = CliRunner().invoke(main, ["rattle", str(path), "--arct", "1e-4", "--window",
                                           "0:0.005", "--impacts"])
    assert result.exit_code == 0, result.output
    assert "ARCT = 0.1 ms, v_min = 0.01 m/s, f_min = 10 N, window 0 .. 0.005 s" in result.output
    expected = impact_impulse(run, arct=1e-4, window=(0, 0.005))["mesh"]
    row = next(line for line in result.output.splitlines()
               if line.startswith("mesh ") and line.split()[1].isdigit())
    assert float(row.split()[4]) == pytest.approx(expected, rel=1e-5)
    bad = CliRunner().invoke(main, ["rattle", str(tmp_path / "missing.h5")])
    assert bad.exit_code == 2
    assert bad.output.strip().startswith("engine-model: error:") and "no such file" in bad.output
    bad = CliRunner().invoke(main, ["rattle", str(path), "--window", "0:1"])
    assert bad.exit_code == 2 and "not inside the run" in bad.output


# --- the result file carries the parameters; format 1 still reads ---------------------------
def as_format_1(src, dst, keep_attributes: bool) -> None:
    """Rewrite a format-2 file as format 1 wrote it: no parameter datasets; with
    ``keep_attributes`` the JSON attributes of the later format-1 writers (stiffness,
    damping, law, kind, nominal speeds), without them the earliest files."""
    import json
    import shutil

    import h5py
    shutil.copy(src, dst)
    with h5py.File(dst, "r+") as f:
        p = {name: f[name][()] for name in ("contact_stiffness", "contact_damping",
                                            "joint_nominal_speed")}
        law = [x.decode() for x in f["contact_law"][()]]
        kind = [x.decode() for x in f["contact_kind"][()]]
        for name in ("contact_kind", "contact_law", "contact_stiffness", "contact_damping",
                     "contact_kvar_joint", "joint_nominal_speed", "contact_stiffness_variation"):
            del f[name]
        f.attrs["format_version"] = 1
        if keep_attributes:
            f.attrs["mesh_stiffness"] = json.dumps(p["contact_stiffness"].tolist())
            f.attrs["mesh_damping"] = json.dumps(p["contact_damping"].tolist())
            f.attrs["mesh_law"] = json.dumps(law)
            f.attrs["mesh_kind"] = json.dumps(kind)
            f.attrs["omega_nominal"] = json.dumps(p["joint_nominal_speed"].tolist())


def test_result_file_keeps_the_parameters_and_format_1_still_reads(tmp_path):
    """The saved run carries the element parameters and statistics (typed), and its rattle
    metrics are those of the run in memory exactly. A format-1 file of the same run reads
    with parameters derived once on reading: the stored attributes (they reproduce the
    forces), or, in the earliest files, a least-squares fit. The stored forces are the law
    itself (F = k e + c d' to round-off), so the fit returns k and c to a few ulps times the
    condition number of the column-scaled system (< 1e3 here): 1e-12 is a margin of 10x over
    that bound (measured: 2e-16), and the impulse, linear in k and c, moves as little."""
    run = em.simulate(em.load_model(URDF / "gear_pair_backlash.urdf"), 0.01)
    path = tmp_path / "run.h5"
    em.save_run(run, path)
    back = em.load_run(path)
    p, q = run.parameters, back.parameters
    for name in ("contact_law", "contact_stiffness", "contact_damping", "contact_half_backlash",
                 "contact_kvar_joint", "joint_nominal_speed"):
        np.testing.assert_array_equal(getattr(q, name), getattr(p, name))
    assert q.contact_kind == p.contact_kind == ("tooth",) and q.derived == ""
    assert back.stats.contact_changes == back.stats["contact_changes"] == \
        run.stats.contact_changes > 0
    expected = impact_impulse(run)["mesh"]
    assert impact_impulse(back)["mesh"] == expected
    for keep, how in ((True, "stored values: 1"), (False, "fit: 1")):
        old = tmp_path / f"v1_{keep}.h5"
        as_format_1(path, old, keep)
        v1 = em.load_run(old)
        assert how in v1.parameters.derived
        assert v1.parameters.contact_stiffness[0] == pytest.approx(p.contact_stiffness[0],
                                                                   rel=0 if keep else 1e-12)
        assert v1.parameters.contact_damping[0] == pytest.approx(p.contact_damping[0],
                                                                 rel=0 if keep else 1e-12)
        assert impact_impulse(v1)["mesh"] == pytest.approx(expected, rel=0 if keep else 1e-12)
        assert np.all(np.isnan(v1.parameters.joint_nominal_speed)) != keep
