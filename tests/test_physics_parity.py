"""Each force law, table evaluation and guard of engine_model.physics: the numpy reference
form against its compiled twin (``*_jit``), function by function, on random arguments that
cover every branch (states, laws, flanks, wrapped angles, uneven grids).

Margins. The twins are the same sequence of IEEE-754 double operations (+, -, *, /, sqrt,
comparisons) in the same order as the numpy forms. Each such operation is correctly
rounded on every x86-64 CPU, numpy's ufunc loops (SIMD or not) round each operation
separately, and numba compiles without fast-math, so LLVM contracts nothing into FMA:
the results are equal bit for bit (0 ulp), on any CPU and with NUMBA_CPU_NAME=generic.
The one exception is cos (harmonic loads): numpy may use its own SIMD cos (within 4 ulp
on AVX-512 machines) where numba calls the C library's (within 1 ulp); the margin there is
derived beside the test.
"""
from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("numba")

from engine_model.physics import contact, loads, tables  # noqa: E402
from engine_model.tables import periodic_table_from_arrays  # noqa: E402

EPS = np.finfo(float).eps
N = 400


@pytest.fixture
def rng():
    return np.random.default_rng(14)


def element_samples(rng, n=N):
    """States, deflections around the boundaries, rates, parameters of n elements."""
    b = rng.uniform(0.0, 1e-4, n)
    b[::7] = 0.0                                  # no backlash / no clearance
    d = b * rng.choice([-1, 1], n) + rng.normal(0, 2e-5, n)
    d_back = d + rng.normal(0, 1e-6, n)           # an own back line of action
    d[::11] = b[::11]                             # on the boundary exactly
    return dict(state=rng.integers(-1, 2, n).astype(np.int8), d=d, d_back=d_back,
                rate=rng.normal(0, 0.3, n), k=rng.uniform(1e6, 5e8, n),
                c=rng.uniform(0, 2e3, n), b=b, law=rng.integers(0, 2, n),
                two=rng.random(n) < 0.7, switching=rng.random(n) < 0.9,
                flank=rng.random(n) < 0.5, c_apart=rng.uniform(0, 2e3, n),
                slope=rng.normal(0, 0.5, n))


def test_contact_state(rng):
    e = element_samples(rng)
    ref = contact.contact_state(e["d"], e["d_back"], e["b"], e["two"], e["flank"])
    got = [contact.contact_state_jit(*a) for a in zip(e["d"], e["d_back"], e["b"], e["two"],
                                                      e["flank"])]
    np.testing.assert_array_equal(got, ref)
    # one-flank elements touch on their own flank only: a back-flank element is never +1
    one = ~e["two"]
    assert np.all(ref[one & e["flank"]] >= 0) and np.all(ref[one & ~e["flank"]] <= 0)
    assert np.any(ref[one & ~e["flank"]] == -1) and np.any(ref[one & e["flank"]] == 1)


def test_backlash_damping_force(rng):
    """c_b d' apart, 0 in contact; its power c_b d'^2 is what contact_dissipated_power gives
    for the sum of contact and backlash forces apart (F_s = 0 there)."""
    e = element_samples(rng)
    ref = contact.backlash_damping_force(e["state"], e["rate"], e["c_apart"])
    got = [contact.backlash_damping_force_jit(int(s), r, c)
           for s, r, c in zip(e["state"], e["rate"], e["c_apart"])]
    np.testing.assert_array_equal(got, ref)
    apart = e["state"] == 0
    np.testing.assert_array_equal(ref[apart], e["c_apart"][apart] * e["rate"][apart])
    assert np.all(ref[~apart] == 0.0)
    power = contact.contact_dissipated_power(ref, 0.0, e["rate"])
    assert np.all(power >= 0.0) and np.any(power[apart] > 0.0)


def test_contact_force_and_spring(rng):
    e = element_samples(rng)
    args = (e["state"], e["d"], e["rate"], e["k"], e["c"], e["b"])
    force = contact.contact_force(*args, e["law"])
    spring = contact.spring_force(e["state"], e["d"], e["k"], e["b"])
    got = np.array([contact.contact_force_jit(int(s), *a, int(law))
                    for s, *a, law in zip(*args, e["law"])])
    np.testing.assert_array_equal(got[:, 0], force)
    np.testing.assert_array_equal(got[:, 1], spring)
    # the elastobacklash law never pulls: the branch is exercised
    limited = (e["law"] == contact.ELASTOBACKLASH) & (e["state"] != 0)
    assert np.any(limited & (force == 0.0)) and np.all(e["state"][limited] * force[limited] >= 0)


def test_dissipated_power_and_stiffness_variation_force(rng):
    e = element_samples(rng)
    force = contact.contact_force(e["state"], e["d"], e["rate"], e["k"], e["c"], e["b"],
                                  e["law"])
    spring = contact.spring_force(e["state"], e["d"], e["k"], e["b"])
    power = contact.contact_dissipated_power(force, spring, e["rate"])
    np.testing.assert_array_equal(
        [contact.contact_dissipated_power_jit(*a) for a in zip(force, spring, e["rate"])], power)
    ref = contact.stiffness_variation_force(e["state"], e["d"], e["k"], e["slope"], e["b"])
    got = [contact.stiffness_variation_force_jit(int(s), d, k, f, b)
           for s, d, k, f, b in zip(e["state"], e["d"], e["k"], e["slope"], e["b"])]
    np.testing.assert_array_equal(got, ref)


def test_cam_lift(rng):
    scale, value, slope, speed = (rng.normal(0, 1, N), rng.normal(0, 1e-2, N),
                                  rng.normal(0, 5e-2, N), rng.normal(0, 200, N))
    ref = np.array(contact.cam_lift(scale, value, slope, speed)).T
    got = np.array([contact.cam_lift_jit(*a) for a in zip(scale, value, slope, speed)])
    np.testing.assert_array_equal(got, ref)


def test_guards(rng):
    e = element_samples(rng)
    hyst = 1e-12
    first, second = contact.guards(e["state"], e["d"], e["d_back"], e["b"], hyst,
                                   e["switching"], e["two"], e["flank"])
    got = np.array([contact.guards_jit(int(s), d, db, b, hyst, bool(sw), bool(two), bool(fl))
                    for s, d, db, b, sw, two, fl in zip(e["state"], e["d"], e["d_back"],
                                                        e["b"], e["switching"], e["two"],
                                                        e["flank"])])
    np.testing.assert_array_equal(got[:, 0], first)
    np.testing.assert_array_equal(got[:, 1], second)
    assert np.isneginf(first[~e["switching"]]).all()
    # apart, a one-flank element has no guard towards the flank it cannot touch
    apart = e["switching"] & (e["state"] == 0) & ~e["two"]
    assert np.isneginf(second[apart & e["flank"]]).all()
    assert np.isneginf(first[apart & ~e["flank"]]).all()
    assert np.isfinite(first[apart & e["flank"]]).all()
    assert np.isfinite(second[apart & ~e["flank"]]).all()


def flat(table, pad_knots=3, pad_coef=5):
    """The table in pack.py's layout, behind some padding (offsets that are not 0)."""
    n = len(table.knots) - 1
    buffer = np.concatenate([np.full(pad_knots, np.nan), table.knots, np.full(pad_coef, np.nan),
                             np.ascontiguousarray(table.coefficients.T).ravel()])
    return buffer, pad_knots, n, pad_knots + n + 1 + pad_coef


@pytest.mark.parametrize("grid", ["even", "uneven"])
def test_periodic_spline(rng, grid):
    """Value and slope, at angles inside the period, several periods away, negative, on the
    knots and at the period's ends; an uneven grid takes the compiled form's bisection."""
    if grid == "even":
        angle = np.linspace(0.0, 360.0, 73)
    else:
        angle = np.sort(np.concatenate([[0.0, 360.0], rng.uniform(0, 360, 40)]))
    values = np.sin(np.radians(3 * angle)) + 0.2 * rng.normal(size=angle.size)
    values[-1] = values[0]
    table = periodic_table_from_arrays(angle, values)
    theta = np.concatenate([rng.uniform(-30, 30, N), table.knots, table.knots + 2 * np.pi,
                            [0.0, 2 * np.pi, -2 * np.pi, 1e4, -1e4]])
    ref_y = tables.periodic_spline_eval(table.knots, table.coefficients, theta)
    ref_s = tables.periodic_spline_slope(table.knots, table.coefficients, theta)
    both = tables.periodic_spline_eval_slope(table.knots, table.coefficients, theta)
    np.testing.assert_array_equal(both[0], ref_y)    # one interval search for both
    np.testing.assert_array_equal(both[1], ref_s)
    buffer, ks, n, cs = flat(table)
    rate = n / (table.knots[-1] - table.knots[0])
    for guess in (rate, 0.7 * rate, 0.0):      # the rate only guesses the interval
        got = np.array([tables.periodic_spline_jit(buffer, ks, n, buffer, cs, guess, x)
                        for x in theta])
        np.testing.assert_array_equal(got[:, 0], ref_y)
        np.testing.assert_array_equal(got[:, 1], ref_s)


def test_hermite_extremes(rng):
    d0, d1 = rng.normal(0, 1e-4, N), rng.normal(0, 1e-4, N)
    r0, r1 = rng.normal(0, 0.5, N), rng.normal(0, 0.5, N)
    h = rng.uniform(1e-7, 1e-4, N)
    r0[::9] = r1[::9] = 0.0                      # a = b = 0 branches
    d1[::9] = d0[::9]
    ref = np.array(tables.hermite_extremes(d0, d1, r0, r1, h)).T
    got = np.array([tables.hermite_extremes_jit(*a) for a in zip(d0, d1, r0, r1, h)])
    np.testing.assert_array_equal(got, ref)
    assert np.any((ref[:, 2] > 0) & (ref[:, 2] < 1))   # interior extrema exercised


def test_hermite_reach(rng):
    """The cubic's max and min on (0, h] (the last two of hermite_extremes): never beyond
    its extremes on [0, h], equal to them where the start is not the extreme, and below
    them where it is (the start left out)."""
    d0, d1 = rng.normal(0, 1e-4, N), rng.normal(0, 1e-4, N)
    r0, r1 = rng.normal(0, 0.5, N), rng.normal(0, 0.5, N)
    h = rng.uniform(1e-7, 1e-4, N)
    hi, lo, _, _, reach_hi, reach_lo = tables.hermite_extremes(d0, d1, r0, r1, h)
    assert np.all(reach_hi <= hi) and np.all(reach_lo >= lo)
    start_not_max = hi > d0
    np.testing.assert_array_equal(reach_hi[start_not_max], hi[start_not_max])
    start_not_min = lo < d0
    np.testing.assert_array_equal(reach_lo[start_not_min], lo[start_not_min])
    assert np.any(reach_hi < hi) and np.any(reach_lo > lo)
    assert np.all(reach_hi >= d1) and np.all(reach_lo <= d1)


def test_hermite_gap_and_graze_margin(rng):
    d0, d1 = rng.normal(0, 1e-4, N), rng.normal(0, 1e-4, N)
    r0, r1 = rng.normal(0, 0.5, N), rng.normal(0, 0.5, N)
    a0, a1 = rng.normal(0, 5e3, N), rng.normal(0, 5e3, N)
    h = rng.uniform(1e-7, 1e-4, N)
    ref = tables.hermite_gap(d0, d1, r0, r1, a0, a1, h)
    got = np.array([tables.hermite_gap_jit(*a) for a in zip(d0, d1, r0, r1, a0, a1, h)])
    np.testing.assert_array_equal(got, ref)
    margin = rng.uniform(1e-9, 1e-5, N)
    gap = np.where(rng.uniform(size=N) < 0.2, np.nan, ref)     # NaN: no gap known
    ref_m = tables.graze_margin(margin, gap)
    got_m = np.array([tables.graze_margin_jit(m, g) for m, g in zip(margin, gap)])
    np.testing.assert_array_equal(got_m, ref_m)
    assert np.all(ref_m <= margin) and np.any(ref_m < margin)
    np.testing.assert_array_equal(ref_m[np.isnan(gap)], margin[np.isnan(gap)])


def test_harmonic_value(rng):
    """cos is the one function that is not correctly rounded: within 4 ulp in numpy's SIMD
    form, 1 ulp in the C library's, so each term a cos(.) may differ by 5 eps |a| (|cos| <= 1)
    and the sum passes those differences on, plus at most one rounding of half an ulp of
    the partial sum per term: |delta| <= sum_r (5 eps |a_r| + eps/2 S), S = |mean| + sum |a_r|.
    The margin is 8 eps S (rows <= 3)."""
    rows = np.array([[3.0, 20.0, 0.3, 0.0], [400.0, 8.0, 1.0, 1.0], [0.5, 2.0, -1.0, 0.0]])
    harmonics = [tuple(r) for r in rows]
    flat_rows = np.concatenate([np.full(8, np.nan), rows.ravel()])
    theta, t = rng.uniform(-50, 50, N), rng.uniform(0, 0.2, N)
    mean = 5.0
    ref = loads.harmonic_value(mean, harmonics, theta, t)
    got = np.array([loads.harmonic_value_jit(mean, flat_rows, 8, 0, 3, a, b)
                    for a, b in zip(theta, t)])
    scale = abs(mean) + np.abs(rows[:, 1]).sum()
    np.testing.assert_allclose(got, ref, rtol=0, atol=8 * EPS * scale)


def test_drive_motion(rng):
    speed, scale = 150.0, 1.5
    value, slope = rng.normal(0, 3, N), rng.normal(0, 6, N)
    got = np.array([loads.drive_motion_jit(speed, scale, a, b, 1.0, 0.0, 0.0)
                    for a, b in zip(value, slope)])
    v = speed + scale * value                    # drive_motion's formula, written out
    np.testing.assert_array_equal(got[:, 0], v)
    np.testing.assert_array_equal(got[:, 1], scale * slope * v)
    # in a run-up: the ramp's speed ratio r, its rate and the table's rate in time
    ratio, rate, value_rate = rng.uniform(0.5, 3, N), rng.normal(0, 20, N), rng.normal(0, 9, N)
    got = np.array([loads.drive_motion_jit(speed, scale, *a)
                    for a in zip(value, slope, ratio, rate, value_rate)])
    v = speed * ratio + scale * value
    np.testing.assert_array_equal(got[:, 0], v)
    np.testing.assert_array_equal(got[:, 1], speed * rate + (scale * slope * v
                                                             + scale * value_rate))


def test_kernels_cache_follows_the_physics(tmp_path):
    """numba keys a cache entry on its own file only: the entries of every compiled module
    (the loop inlines the others) are removed when the physics sources or the inlined
    modules change (a stale digest), and kept while they do not."""
    from engine_model.compiled import kernels
    entries = [tmp_path / "kernels.integrate-1100.py311.nbi",
               tmp_path / "kernels.integrate-1100.py311.1.nbc",
               tmp_path / "dynamics.rhs-190.py311.nbi", tmp_path / "events.locate-80.py311.nbi",
               tmp_path / "dop853.dop853_step-90.py311.1.nbc",
               tmp_path / "layout.work_array-30.py311.nbi"]
    other = tmp_path / "contact.guards_jit-120.py311.nbi"
    for path in (*entries, other):
        path.write_text("x")
    assert kernels.refresh_cache(tmp_path) is True            # no digest yet
    assert not any(p.exists() for p in entries) and other.exists()
    assert (tmp_path / "kernels.physics-digest").read_text() == kernels.physics_digest()
    for path in entries:
        path.write_text("x")
    assert kernels.refresh_cache(tmp_path) is False           # physics unchanged: kept
    assert all(p.exists() for p in entries)
    (tmp_path / "kernels.physics-digest").write_text("an older physics")
    assert kernels.refresh_cache(tmp_path) is True
    assert not any(p.exists() for p in entries)


def test_every_compiled_module_is_in_the_cache_refresh():
    """A module of engine_model/compiled with numba functions that refresh_cache does not
    know would keep stale entries when what it inlines changes."""
    import re
    from engine_model.compiled import kernels
    compiled = {p.stem for p in kernels.HERE.glob("*.py")
                if re.search(r"^@(njit|intrinsic)", p.read_text(), re.M)}
    assert compiled == set(kernels.CACHED)
    assert set(kernels.CACHED) - set(kernels.INLINED) == {"kernels"}


def test_journal_film_and_deflection(rng):
    """physics.journal: the short-bearing pi-film and the journal's deflection e, e' against
    their twins, inside the clearance, beyond the film's eccentricity limit, beyond the
    clearance, centred, turning both ways and not at all. The same operations in the same
    order, except e = hypot(x, y) (CPython's own math.hypot in the reference, the C
    library's in the twin, each within 1 ulp) and the libm functions numba may call through
    LLVM (sin, cos, atan, atan2, sqrt: within 1 ulp each). The force is K/2 times sums of
    B, A times the integrals I_ij, each a difference of O(1) trigonometric terms times
    s^-5/2 at most: a 2-ulp change of e moves eps, s = 1 - eps^2 (relative 2 eps^2 / s per
    ulp of eps, raised to the 5/2) and the angles by O(1) ulp each, so the error is at most
    a few tens of EPS of scale = K/2 (|A| + |B|) (pi + 4) s^-5/2 (1 + 5 eps^2 / s); the
    margin is 64 EPS of it."""
    from engine_model.physics import journal
    c = 50e-6
    n = 300
    ang = rng.uniform(-np.pi, np.pi, n)
    e = c * rng.uniform(0.0, 1.3, n)
    e[::13] = c                                    # on the clearance
    x, y = e * np.cos(ang), e * np.sin(ang)
    x[::17] = y[::17] = 0.0                        # centred
    vx, vy = rng.normal(0, 1e-3, n), rng.normal(0, 1e-3, n)
    omega = rng.normal(0, 300, n)
    omega[::5] = 0.0
    film = dict(viscosity=0.01, length=0.02, diameter=0.05, clearance=c)
    for i in range(n):
        limit = 0.95 if i % 2 else 0.999
        ratio = min(e[i] / c, limit)
        s = 1 - ratio ** 2
        speed = abs(omega[i]) * ratio + 4 * np.hypot(vx[i], vy[i]) / c * (1 + 1 / max(
            e[i] / c, 1e-300) * (e[i] > limit * c))
        scale = (0.5 * 0.01 * 0.025 * 0.02 ** 3 / c ** 2 * speed * (np.pi + 4) / s ** 2.5
                 * (1 + 5 * ratio ** 2 / s))
        ref = np.array(journal.film_force(x[i], y[i], vx[i], vy[i], omega[i], **film,
                                          eccentricity_limit=limit))
        got = journal.film_force_jit(x[i], y[i], vx[i], vy[i], omega[i], 0.01, 0.02, 0.05, c,
                                     limit)
        np.testing.assert_allclose(got, ref, rtol=0, atol=64 * EPS * scale)
        ref = np.array(journal.journal_deflection(x[i], y[i], vx[i], vy[i]))
        got = np.array(journal.journal_deflection_jit(x[i], y[i], vx[i], vy[i]))
        bound = 4 * EPS * np.array([e[i], np.hypot(vx[i], vy[i]), 1, 1])
        assert np.all(np.abs(got - ref) <= bound), (i, got - ref, bound)