"""Run-ups and run-downs (engine_model/runup.py, physics/loads.py ramp_clock, speed_weight)
and the progress clock of one long simulation.

The test model: a loaded gear pair whose drive (gear 1) has a speed fluctuation table
crank_{rpm}.csv, a_n cos(3 theta) rad/s, and whose pump load on gear 2 has pump_{rpm}.csv,
5 + b_n cos(4 theta) N m, at 600, 900 and 1200 rpm; tables sampled every 5 deg.

Table margin, used throughout: a table is the periodic cubic spline through the samples of
f = A cos(k theta) every h = 5 deg; it follows f within (5/384) h^4 max|f''''| =
(5/384) h^4 k^4 A (Hall & Meyer 1976, as engine_model/table_sources.py states), which is
6.1e-5 A for k = 3 and 1.9e-4 A for k = 4. SPLINE(k, A) below.
"""
from __future__ import annotations

import io

import numpy as np
import pytest

import engine_model as em
from engine_model.integrate import SolverSettings, integrate
from engine_model.physics import loads
from engine_model.physics.loads import ramp_clock, speed_weight
from engine_model.runup import RunUp, ramped, speed_note
from engine_model.system import build_system

from conftest import PAIR
from test_dynamics import gear_xml, robot

H = np.radians(5.0)
DRIVE = {600: 1.0, 900: 2.0, 1200: 3.0}        # rad/s, cos(3 theta)
PUMP = {600: 1.0, 900: 4.0, 1200: 2.0}         # N m, 5 + b cos(4 theta)
MEAN_LOAD = 5.0


def spline_bound(k: float, amplitude: float) -> float:
    return 5 / 384 * H**4 * k**4 * amplitude


def write_table(path, column, values):
    angle = np.arange(0, 361, 5.0)
    v = values(np.radians(angle))
    v[-1] = v[0]
    path.write_text(f"angle_deg,{column}\n" + "".join(f"{a:g},{float(x)!r}\n"
                                                      for a, x in zip(angle, v)))


def runup_model(tree, drive=DRIVE, pump=PUMP, name="runup.urdf"):
    for rpm, a in drive.items():
        write_table(tree.root / "torques" / f"crank_{rpm}.csv", "speed_rad_s",
                    lambda th, a=a: a * np.cos(3 * th))
    for rpm, b in pump.items():
        write_table(tree.root / "torques" / f"pump_{rpm}.csv", "torque_Nm",
                    lambda th, b=b: MEAN_LOAD + b * np.cos(4 * th))
    p = PAIR
    body = gear_xml("g1", "0 0 0", p["m1"], p["I1"], p["r1"])
    body += gear_xml("g2", f"{p['r1'] + p['r2']} 0 0", p["m2"], p["I2"], p["r2"])
    body += ('<em:mesh name="m" gear_a="g1" gear_b="g2" stiffness="1.24e8" damping="1485" '
             'backlash="100e-6" line_of_action="0 1 0"/>'
             '<em:drive joint="g1_rot" speed_rpm="600" file="../torques/crank_{rpm}.csv"/>'
             '<em:load name="pump" joint="g2_rot" file="../torques/pump_{rpm}.csv"/>'
             '<em:initial joint="g1_rot" velocity="62.83185307179586"/>'
             '<em:initial joint="g2_rot" velocity="-31.41592653589793"/>')
    return em.load_model(tree.write(name, robot(body)))


def interpolated(table: dict, rpm: np.ndarray) -> np.ndarray:
    """The amplitude at speed n, linear between the table's speeds (independent of
    speed_weight: np.interp)."""
    speeds = sorted(table)
    return np.interp(rpm, speeds, [table[s] for s in speeds])


# --- the law -------------------------------------------------------------------------------
def test_ramp_clock_is_the_integral_of_the_speed_ratio():
    """tau(t) = t0 + int r, r = 1 + (ratio - 1)(t - t0)/S on the ramp, held outside: checked
    against the closed form of the integral, r' against the difference quotient (exact for
    a quadratic: the central difference of tau is r at the midpoint)."""
    ramp = np.array([0.1, 0.5, 3.5, 600.0])
    t = np.linspace(0.0, 0.8, 161)
    tau, r, rate = ramp_clock(ramp, t)
    u = np.clip(t - 0.1, 0, 0.5)
    expected_r = 1 + 2.5 * u / 0.5
    expected_tau = np.where(t < 0.1, t, 0.1 + u + 2.5 * u**2 / (2 * 0.5)
                            + 3.5 * np.maximum(t - 0.6, 0))
    np.testing.assert_allclose(r, expected_r, rtol=4 * np.finfo(float).eps)
    np.testing.assert_allclose(tau, expected_tau, rtol=0, atol=8 * np.finfo(float).eps)
    inside = (t > 0.1) & (t < 0.6)
    np.testing.assert_array_equal(rate[inside], 5.0)
    np.testing.assert_array_equal(rate[~inside], 0.0)
    # no ramp: tau = t, r = 1, r' = 0 exactly (the constant-speed arithmetic, bit for bit)
    tau, r, rate = ramp_clock(np.array([0.0, 0.0, 1.0, 0.0]), t)
    assert np.array_equal(tau, t)
    assert np.all(r == 1.0) and np.all(rate == 0.0)


def test_speed_weight_against_an_independent_interpolation():
    """T_i + alpha (T_i+1 - T_i) with speed_weight's alpha equals np.interp of the values
    at the grid speeds, to rounding: alpha (T_i+1 - T_i) has an error of 2 ulp of the step,
    so 4 eps max|T| covers it."""
    grid = np.array([600.0, 700.0, 900.0, 2000.0])
    values = np.array([1.0, -3.0, 2.5, 7.0])
    n = np.concatenate([np.linspace(600, 2000, 1001), grid])
    i, alpha, per_rpm = speed_weight(grid, n)
    got = values[i] + alpha * (values[i + 1] - values[i])
    np.testing.assert_allclose(got, np.interp(n, grid, values), rtol=0,
                               atol=4 * np.finfo(float).eps * 7.0)
    np.testing.assert_array_equal(per_rpm, 1 / np.diff(grid)[i])
    assert np.all((alpha >= 0) & (alpha <= 1))


def test_ramp_twins_equal_the_numpy_forms():
    """The compiled twins do the numpy forms' operations in the same order (see
    test_physics_parity.py's module docstring): equal bit for bit."""
    pytest.importorskip("numba")
    rng = np.random.default_rng(3)
    for ramp in (np.array([0.05, 0.4, 2.0, 600.0]), np.array([0.0, 0.3, 0.25, 2000.0]),
                 np.array([0.0, 0.0, 1.0, 0.0])):
        t = np.concatenate([rng.uniform(-0.1, 0.6, 200), [0.05, 0.45]])
        ref = ramp_clock(ramp, t)
        got = np.array([loads.ramp_clock_jit(*ramp[:3], x) for x in t]).T
        for a, b in zip(ref, got):
            np.testing.assert_array_equal(a, b)
    grid = np.array([600.0, 700.0, 900.0, 2000.0])
    n = np.concatenate([rng.uniform(550, 2100, 300), grid])
    ref = speed_weight(grid, n)
    buffer = np.concatenate([[9.0, 9.0], grid])        # the grid at an offset, as packed
    got = np.array([loads.speed_weight_jit(buffer, 2, 4, x) for x in n]).T
    for a, b in zip(ref, got):
        np.testing.assert_array_equal(a, b)
    v, s, v1, s1, alpha = rng.normal(size=(5, 50))
    blended = [loads.speed_blend_jit(*args) for args in zip(v, s, v1, s1, alpha)]
    np.testing.assert_array_equal(np.array(blended).T, [v + alpha * (v1 - v), s + alpha * (s1 - s)])


# --- runs ----------------------------------------------------------------------------------
@pytest.fixture
def model(tree):
    return runup_model(tree)


def ramp_speed(t, n0=600.0, n1=1200.0, duration=0.4):
    return n0 + (n1 - n0) * np.clip(t / duration, 0, 1)


def test_drive_speed_follows_the_ramp_and_its_interpolated_table(model):
    """At every sample the drive turns at 2 pi n(t)/60 + a(n(t)) cos(3 theta), n(t) the
    ramp and a(n) the amplitude interpolated between 600, 900 and 1200 rpm; within the
    table margin SPLINE(3, 3 rad/s) plus rounding. And over each revolution the mean speed
    2 pi / T_rev is n at the revolution's middle: with v = n_m + n' (t - t_m) + f(theta),
    2 pi = n_m T + int f dt, and int f dtheta = 0 (a cosine over whole periods, to the
    table margin) gives int f dt = -int f (v - n_m) / (v n_m) dtheta, so
    |mean - n_m| <= a (a + |n'| T/2) / (v_min n_m) (n_m + a) + SPLINE."""
    run = em.simulate(model, speed_rpm=(600, 1200), duration=0.4, rtol=1e-8)
    assert run.status == 0
    assert run.meta["run_up"]["speed_tables_rpm"] == [600, 900, 1200]
    assert run.meta["speed_rpm"] is None
    n = ramp_speed(run.t)
    np.testing.assert_allclose(run.drive_speed_rpm, n, rtol=4 * np.finfo(float).eps)
    theta, v = run.q("g1_rot"), run.v("g1_rot")
    expected = 2 * np.pi * n / 60 + interpolated(DRIVE, n) * np.cos(3 * theta)
    margin = spline_bound(3, max(DRIVE.values())) + 1e-12 * v.max()
    assert np.abs(v - expected).max() <= margin
    assert np.abs(v - expected).max() > 0.01 * margin      # the margin is not slack
    # mean over each whole revolution
    keep = np.concatenate([[True], np.diff(run.t) > 0])
    from scipy.interpolate import CubicHermiteSpline
    angle = CubicHermiteSpline(run.t[keep], theta[keep] - theta[0], v[keep])
    revs = np.arange(1, int((theta[-1] - theta[0]) / (2 * np.pi)) + 1)
    times = np.array([angle.solve(2 * np.pi * k, extrapolate=False)[0] for k in revs])
    times = np.concatenate([[run.t[0]], times])
    mean = 2 * np.pi / np.diff(times)
    n_mid = 2 * np.pi / 60 * ramp_speed(0.5 * (times[1:] + times[:-1]))
    a = interpolated(DRIVE, ramp_speed(times[1:]))
    slope = 2 * np.pi / 60 * 600 / 0.4
    T = np.diff(times)
    bound = a * (a + slope * T / 2) / ((n_mid - slope * T / 2 - a) * n_mid) * (n_mid + a) \
        + spline_bound(3, 3.0)
    assert len(mean) >= 5
    assert np.all(np.abs(mean - n_mid) <= bound), (mean - n_mid, bound)


def test_equal_tables_give_the_loads_of_the_constant_table(tree):
    """A ramp between speeds whose tables are equal: T_i + alpha (T_i+1 - T_i) = T_i bit
    for bit, so the loads and the drive's fluctuation are those of the one table."""
    model = runup_model(tree, drive={600: 2.0, 1200: 2.0}, pump={600: 3.0, 1200: 3.0})
    run = em.simulate(model, speed_rpm=(600, 1200), duration=0.1, backend="scipy")
    constant = build_system(model)          # its tables: the 600 rpm ones
    np.testing.assert_array_equal(run.load_torques,
                                  loads.load_torques(constant, run.positions, run.t))
    n = ramp_speed(run.t, duration=0.1)
    fluctuation = run.v("g1_rot") - constant.drive_speed[0] * (n / 600)
    table = model.drives[0].table
    np.testing.assert_allclose(fluctuation, table(run.q("g1_rot")), rtol=0,
                               atol=4 * np.finfo(float).eps * run.v("g1_rot").max())


def test_load_interpolation_weight_against_an_independent_evaluation(model):
    """The pump torque at each sample is 5 + b(n(t)) cos(4 theta_2), b interpolated in n by
    np.interp, within the table margin SPLINE(4, 4 N m)."""
    run = em.simulate(model, speed_rpm=(1200, 600), duration=0.2)   # a run-down
    n = ramp_speed(run.t, 1200, 600, 0.2)
    np.testing.assert_allclose(run.drive_speed_rpm, n, rtol=4 * np.finfo(float).eps)
    expected = MEAN_LOAD + interpolated(PUMP, n) * np.cos(4 * run.q("g2_rot"))
    error = np.abs(run.load_torque("pump") - expected).max()
    assert error <= spline_bound(4, 4.0) + 4 * np.finfo(float).eps * 9
    # the weight matters: the amplitude at the ends of the run alone would be far off
    wrong = MEAN_LOAD + PUMP[1200] * np.cos(4 * run.q("g2_rot"))
    assert np.abs(run.load_torque("pump") - wrong).max() > 100 * spline_bound(4, 4.0)


def test_energy_balance_of_a_run_up(model):
    """The drive's power includes the ramp's inertia and the table's speed change: the
    balance E - E0 = W_in - W_diss closes to the integration error. At rtol 1e-9 the
    work integral's own error is of order rtol |W_in| per unit of run; 1e3 rtol
    max(|W_in|, |Delta E|) is test_dynamics' margin for constant-speed runs. A drive power
    without the ramp term would miss I omega omega' dt, the whole kinetic energy rise."""
    run = em.simulate(model, speed_rpm=(600, 1200), duration=0.2, rtol=1e-9)
    rise = run.kinetic_energy[-1] - run.kinetic_energy[0]
    assert rise > 0.5 * 0.5 * (PAIR["I1"] + PAIR["I2"] / 4) * (
        (2 * np.pi * 20) ** 2 - (2 * np.pi * 10) ** 2)       # (1/2) I (w1^2 - w0^2), halved
    scale = max(np.abs(run.work_in).max(), abs(rise))
    assert np.abs(run.energy_balance_error()).max() <= 1e3 * 1e-9 * scale


def test_compiled_run_up_agrees_with_scipy(model):
    """The compiled loop on a run-up against the scipy path, with test_compiled.py's
    margins (SPREAD times the scipy run's own error against a run at rtol / 10, the same
    contact changes)."""
    pytest.importorskip("numba")
    from engine_model.compiled import integrate_compiled
    from test_compiled import assert_same_run, reference
    start, sys_, grid = ramped(model, RunUp(600, 1200, 0.05), build_system, 0.0)
    assert grid == [600, 900, 1200]
    rtol = 1e-8
    a = integrate(sys_, 0.0, 0.05, SolverSettings(rtol=rtol))
    b = integrate_compiled(sys_, 0.0, 0.05, SolverSettings(rtol=rtol))
    assert b.stats["backend"] == "compiled"
    assert_same_run(sys_, a, b, reference(sys_, 0.05, rtol), rtol)


def test_a_slow_ramp_agrees_with_the_constant_speed_run(tree):
    """Tables equal at both speeds and a ramp of delta = 1e-4 of the speed over 0.1 s
    against the constant-speed run, in integral measures: the energy dissipated (damper
    power c v^2 with every speed at most (1 + delta) times the constant run's: within
    (1 + delta)^2 - 1 = 2 delta) and the work done on the loads and dampers, W_in - Delta E
    (load power tau v, the same torques at angles 3e-4 rad apart: within delta), each plus
    the integration error, 1e2 rtol at rtol 1e-9. Measured: 0.69 delta and 0.43 delta; a
    ramp that did nothing would give 0, hence the lower bound of 0.1 delta."""
    delta = 1e-4
    model = runup_model(tree, drive={600: 2.0, 1200: 2.0}, pump={600: 3.0, 1200: 3.0})
    ramp = em.simulate(model, speed_rpm=(600, 600 * (1 + delta)), duration=0.1, rtol=1e-9)
    flat = em.simulate(model, speed_rpm=600, t_end=0.1, rtol=1e-9)
    def energy(r):
        return r.kinetic_energy + r.potential_energy
    for measure, bound in ((lambda r: r.dissipated[-1], 2 * delta),
                           (lambda r: r.work_in[-1] - (energy(r)[-1] - energy(r)[0]), delta)):
        a, b = measure(ramp), measure(flat)
        assert 0.1 * delta * abs(b) <= abs(a - b) <= (bound + 1e2 * 1e-9) * abs(b), (a, b)


# --- bad input -----------------------------------------------------------------------------
@pytest.mark.parametrize("kwargs, message", [
    (dict(speed_rpm=(600, 1200)), "a run-up needs duration (s)"),
    (dict(speed_rpm=(600, 1200), duration=0.0),
     "run-up: duration must be a positive finite number of seconds, got 0.0"),
    (dict(speed_rpm=(600, 1200), duration=-1.0),
     "run-up: duration must be a positive finite number of seconds, got -1.0"),
    (dict(speed_rpm=(0, 100), duration=0.1),
     "run-up: speeds must be > 0 rpm and finite, got 0:100"),
    (dict(speed_rpm=(600, 1200), duration=0.1, cycles=2),
     "a run-up lasts its duration: give duration (s), not t_end or cycles"),
    (dict(speed_rpm=(600,), duration=0.1), "a run-up's speed_rpm is (start, end) in rpm"),
    (dict(speed_rpm=600, duration=0.1), "duration goes with a run-up"),
    (dict(speed_rpm=(600, 2100), duration=0.1),
     "run-up 600 -> 2100 rpm: outside the speeds the model's {rpm} tables exist for "
     "(600 .. 1200 rpm)"),
    (dict(speed_rpm=(500, 900), duration=0.1),
     "run-up 500 -> 900 rpm: outside the speeds the model's {rpm} tables exist for "
     "(600 .. 1200 rpm)"),
])
def test_bad_run_ups_are_refused_in_one_line(model, kwargs, message):
    with pytest.raises(em.EngineModelError) as info:
        em.simulate(model, **kwargs)
    assert message in str(info.value) and "\n" not in str(info.value)


@pytest.mark.parametrize("args, message", [
    (["--run-up", "600"], "--run-up: give START:END in rpm (e.g. 600:2100), got '600'"),
    (["--run-up", "600:1200"], "--run-up needs --duration (s)"),
    (["--run-up", "0:100", "--duration", "0.1"], "run-up: speeds must be > 0 rpm"),
    (["--run-up", "600:1200", "--duration", "0"], "run-up: duration must be a positive"),
    (["--run-up", "600:1200", "--duration", "0.1", "--cycles", "2"],
     "--run-up lasts its --duration: do not give --cycles"),
    (["--run-up", "600:2100", "--duration", "0.1"],
     "outside the speeds the model's {rpm} tables exist for (600 .. 1200 rpm)"),
    (["--duration", "0.1"], "--duration goes with --run-up START:END"),
])
def test_bad_run_ups_on_the_command_line(model, tmp_path, args, message):
    from click.testing import CliRunner
    from engine_model.cli import main
    out = tmp_path / "out.h5"
    result = CliRunner().invoke(main, ["simulate", model.path, "-o", str(out)] + args)
    assert result.exit_code != 0
    lines = [line for line in result.output.splitlines() if line.strip()]
    assert len(lines) == 1 and message in lines[0], result.output
    assert "Traceback" not in result.output and not out.exists()


def test_tables_at_different_speeds_interpolate_between_the_common_ones_and_say_so(tree):
    model = runup_model(tree)
    (tree.root / "torques" / "pump_900.csv").unlink()
    with pytest.warns(em.ModelWarning, match=r"tables exist at different speeds; using the "
                      r"speeds all of them have \(../torques/crank_\{rpm\}.csv have more\)"):
        start, sys_, grid = ramped(model, RunUp(700, 1100, 0.1), build_system, 0.0)
    assert grid == [600, 1200]
    assert speed_note(grid) == ("run-up: {rpm} tables interpolated linearly in speed "
                                "between 600, 1200 rpm")


# --- results, rattle by speed, orders ------------------------------------------------------
def test_run_up_results_round_trip_and_rattle_by_speed(model, tmp_path):
    from click.testing import CliRunner
    from engine_model.cli import main
    from engine_model.rattle_speed import impact_impulse_by_speed
    out = tmp_path / "up.h5"
    result = CliRunner().invoke(main, ["simulate", model.path, "--run-up", "600:1200",
                                       "--duration", "0.3", "-o", str(out)])
    assert result.exit_code == 0, result.output
    assert "note: run-up: {rpm} tables interpolated linearly in speed between 600, 900, " \
           "1200 rpm" in result.output
    run = em.load_run(out)
    np.testing.assert_allclose(run.drive_speed_rpm, ramp_speed(run.t, duration=0.3),
                               rtol=4 * np.finfo(float).eps)
    assert run.meta["run_up"]["start_rpm"] == 600 and run.meta["run_up"]["duration"] == 0.3
    bins = impact_impulse_by_speed(run, 200)
    np.testing.assert_array_equal(bins.edges, [600, 800, 1000, 1200])
    # the bins share out the run: its time, its revolutions, every counted impact
    assert bins.seconds.sum() == pytest.approx(0.3, rel=1e-12)
    turns = (run.q("g1_rot")[-1] - run.q("g1_rot")[0]) / (2 * np.pi)
    mean_turns = np.trapezoid(run.drive_speed_rpm / 60, run.t)
    assert bins.revolutions.sum() == pytest.approx(mean_turns, rel=1e-9)
    assert abs(turns - mean_turns) < 0.01        # the fluctuation's share of a turn
    total = em.impact_impulse(run)
    assert bins.impulse[:, -1].sum() == pytest.approx(total["total"], rel=1e-12)
    assert bins.counts[:, -1].sum() == total.counts["total"]
    # equal-time bins of a linear ramp: 0.1 s each
    np.testing.assert_allclose(bins.seconds, 0.1, rtol=1e-3)
    shown = CliRunner().invoke(main, ["rattle", str(out), "--by-speed", "200"])
    assert shown.exit_code == 0, shown.output
    assert "by drive speed" in shown.output and "  600 .. 800" in shown.output
    drawn = CliRunner().invoke(main, ["plot", str(out), "-o", str(tmp_path / "png")])
    assert drawn.exit_code == 0, drawn.output
    assert (tmp_path / "png" / "up_rattle_by_speed.png").stat().st_size > 0


def test_orders_of_a_run_up_give_the_order_speed_map(model, tmp_path):
    """engine-model orders on a real run-up file: an order x speed map whose blocks' speeds
    rise with the ramp, and the drive's speed fluctuation a(n) cos(3 theta) at order 3 in
    every block. The amplitude a(n) changes across a block (by |da/dn| dn per block, n
    rising about 80 rpm in 4 revolutions), so a block reads it between the values at its
    ends, within the window's leakage, 1 %: bounds a(n_start) .. a(n_end) +- 1 %."""
    import json

    from click.testing import CliRunner
    from engine_model.cli import main
    out = tmp_path / "up.h5"
    assert CliRunner().invoke(main, ["simulate", model.path, "--run-up", "600:1200",
                                     "--duration", "1.2", "-o", str(out)]).exit_code == 0
    result = CliRunner().invoke(main, ["orders", str(out), "--signal", "speed:g1_rot",
                                       "--block-revolutions", "4", "--json",
                                       str(tmp_path / "o.json")])
    assert result.exit_code == 0, result.output
    assert "order x speed map" in result.output
    data = json.loads((tmp_path / "o.json").read_text())
    speeds, amplitude = np.array(data["speed_rpm"]), np.array(data["amplitude"])
    orders = np.array(data["orders"])
    assert data["kind"] == "map" and len(speeds) >= 5
    assert np.all(np.diff(speeds) > 0) and 600 <= speeds[0] and speeds[-1] <= 1200
    three = np.argmin(np.abs(orders - 3))
    low = orders > 0.5
    assert np.all(np.argmax(np.where(low, amplitude, 0), axis=1) == three)
    step = 2 * (speeds[1] - speeds[0])          # the rise over a block (blocks advance by half)
    ends = np.sort([interpolated(DRIVE, speeds - step / 2), interpolated(DRIVE, speeds + step / 2)],
                   axis=0)
    assert np.all((amplitude[:, three] >= 0.99 * ends[0]) & (amplitude[:, three] <= 1.01 * ends[1]))


# --- progress ------------------------------------------------------------------------------
@pytest.mark.parametrize("backend", ["scipy", "compiled"])
def test_progress_clock_reaches_t_end(backend):
    if backend == "compiled":
        pytest.importorskip("numba")
    from conftest import URDF
    from engine_model.compiled import integrate_compiled
    sys_ = build_system(em.load_model(URDF / "gear_pair_backlash.urdf"))
    clock = np.zeros(1)
    run = (integrate if backend == "scipy" else integrate_compiled)(
        sys_, 0.0, 0.02, SolverSettings(), None, progress=clock)
    assert run.status == 0 and clock[0] == run.t[-1] == 0.02


def test_progress_bar_is_shown_when_asked(capfd):
    from conftest import URDF
    model = em.load_model(URDF / "gear_pair_backlash.urdf")
    stream = io.StringIO()
    run = em.simulate(model, t_end=0.02, progress=stream)
    text = stream.getvalue()
    assert run.status == 0
    assert "simulate: 100%" in text and "0.02/0.02 s simulated" in text
    capfd.readouterr()
    em.simulate(model, t_end=0.02)                  # the default: no bar
    assert capfd.readouterr().err == ""


@pytest.mark.parametrize("keep", ["full", "decimated"])
def test_a_streamed_run_up_keeps_the_drive_speed_of_its_samples(model, tmp_path, keep):
    """Written while it runs (engine_model.streaming, 16-sample chunks), a run-up's file
    holds the drive speed of exactly the samples it keeps: the in-memory run's values at
    those times, bit for bit (the chunked run is the unchunked one), and the ramp there."""
    from engine_model.streaming import simulate_to_file
    args = dict(speed_rpm=(600, 1200), duration=0.05)
    whole = em.simulate(model, **args)
    out = tmp_path / f"up_{keep}.h5"
    simulate_to_file(model, out, keep=keep, output_rate=2000.0, chunk_rows=16, **args)
    run = em.load_run(out)
    assert run.drive_speed_rpm.shape == run.t.shape and len(run.t) > 2
    rows = np.searchsorted(whole.t, run.t)
    np.testing.assert_array_equal(whole.t[rows], run.t)
    np.testing.assert_array_equal(run.drive_speed_rpm, whole.drive_speed_rpm[rows])
    np.testing.assert_allclose(run.drive_speed_rpm, ramp_speed(run.t, duration=0.05),
                               rtol=4 * np.finfo(float).eps)
    if keep == "full":
        assert len(run.t) == len(whole.t)
