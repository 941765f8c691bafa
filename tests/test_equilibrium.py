"""The static equilibrium a run can start from (engine_model/equilibrium.py,
``simulate(..., initial="static")``).

Reference: the thesis' 4-DoF pair (urdf/gear_pair_backlash.urdf) with gear 1 driven at a
constant speed and a constant torque T2 on gear 2. Statically (conftest.PAIR numbers, the
deflection d = y1 - y2 + r1 th1 + r2 th2 of model.py, F = k_m (d - b) on the drive flank):
gear 2's torque balance gives F = T2 / r2, the bearings give y1 = -F / k1, y2 = F / k2, so
    th2 = (b + F (1/k_m + 1/k1 + 1/k2)) / r2,
and on the back flank (T2 < 0) the same with -b.

With journals (the journal model and the oil-film engine of tests/test_journal_dynamics.py):
the closed forms of the short bearing (physics/journal.py's docstring) and of a journal on
its bushing.
"""
from __future__ import annotations

from pathlib import Path

import math

import numpy as np
import pytest

import engine_model as em
import engine_model.equilibrium as equilibrium
from engine_model.equilibrium import (RESIDUAL_RTOL, STEP_TOL, _static_system,
                                      journal_film_stiffness, static_equilibrium)
from engine_model.errors import EngineModelError
from engine_model.journal_statics import journal_operating_points
from engine_model.physics.journal import film_coefficients, film_force, static_eccentricity
from engine_model.rhs import RightHandSide
from engine_model.system import build_system

from conftest import PAIR
from test_journal_dynamics import (C, FILM, IDLER_BUSHINGS, K_FILM, OMEGA, journal_model,
                                   load_for, oil_film_engine)

ROOT = Path(__file__).resolve().parents[1]
HALF_BACKLASH = 0.5 * 150e-6


def driven_pair(tree, load='torque="26.72"', name="driven.urdf", mesh=True):
    replacements = [
        ('<em:load name="T1" joint="gear1_rot" file="../torques/generic_t1.csv" scale="1"/>',
         '<em:drive joint="gear1_rot" speed="-125.664"/>'),
        ('<em:load name="T2" joint="gear2_rot" torque="26.72"/>',
         f'<em:load name="T2" joint="gear2_rot" {load}/>')]
    if not mesh:
        replacements.append(('<em:mesh name="mesh"', '<!-- no mesh'))
        replacements.append(('line_of_action="0 1 0"/>', '-->'))
    return em.load_model(tree.variant("gear_pair_backlash.urdf", name, *replacements))


def expected(torque):
    F = torque / PAIR["r2"]
    b = np.sign(torque) * HALF_BACKLASH
    return dict(gear2_rot=(b + F * (1 / PAIR["km"] + 1 / PAIR["k1"] + 1 / PAIR["k2"]))
                / PAIR["r2"], gear1_y=-F / PAIR["k1"], gear2_y=F / PAIR["k2"], gear1_rot=0.0)


@pytest.mark.parametrize("torque", [26.72, -26.72])
def test_static_deflection_of_a_loaded_pair_is_the_analytic_one(tree, torque):
    sys_ = build_system(driven_pair(tree, f'torque="{torque!r}"'))
    phi, state = static_equilibrium(sys_)
    for joint, value in expected(torque).items():
        assert phi[sys_.joint_names.index(joint)] == pytest.approx(value, rel=1e-9, abs=1e-15), joint
    assert state[0] == np.sign(torque)                  # the flank the load presses


def test_a_table_load_counts_with_its_mean(tree):
    model = driven_pair(tree, 'file="../torques/generic_t1.csv" scale="1"')
    mean = model.load("T2").table.mean
    assert abs(mean) > 1.0
    sys_ = build_system(model)
    phi, state = static_equilibrium(sys_)
    assert phi[sys_.joint_names.index("gear2_rot")] == pytest.approx(
        expected(mean)["gear2_rot"], rel=1e-9)


def test_a_run_from_the_static_start_stays_there(tree):
    """At the equilibrium with every speed nominal and constant loads nothing moves: no
    contact change, the deflection stays b + F/k_m; from the file's start (mid-backlash) the
    teeth first have to close the gap and hit."""
    model = driven_pair(tree)
    run = em.simulate(model, t_end=0.05, initial="static", rtol=1e-9)
    F = PAIR["T2"] / PAIR["r2"]
    assert run.stats["contact_changes"] == 0 and run.mesh_state("mesh").min() == 1
    np.testing.assert_allclose(run.mesh_deflection("mesh"), HALF_BACKLASH + F / PAIR["km"],
                               rtol=1e-7)
    np.testing.assert_allclose(run.mesh_force("mesh"), F, rtol=1e-6)
    cold = em.simulate(model, t_end=0.05, rtol=1e-9)
    assert cold.stats["contact_changes"] >= 1 and cold.mesh_state("mesh")[0] == 0


@pytest.mark.filterwarnings("ignore:.*is in no mesh")
def test_unknown_initial_and_an_unheld_joint_are_one_line_errors(tree):
    model = driven_pair(tree)
    with pytest.raises(EngineModelError, match="unknown initial 'rest'"):
        em.simulate(model, t_end=0.01, initial="rest")
    loose = driven_pair(tree, name="loose.urdf", mesh=False)
    with pytest.raises(EngineModelError, match="nothing holds joint.*gear2_rot") as info:
        em.simulate(loose, t_end=0.01, initial="static")
    assert "\n" not in str(info.value)


def test_thesis_models_are_unchanged_by_the_option():
    """No drive, no held joint: the option is for engine models; the default start is the
    file's, so the thesis models' runs do not change."""
    model = em.load_model(ROOT / "urdf" / "gear_pair_linear.urdf")
    a = em.simulate(model, t_end=0.002)
    b = em.simulate(model, t_end=0.002, initial="file")
    np.testing.assert_array_equal(a.positions, b.positions)


# --- the reference engine -------------------------------------------------------------
@pytest.mark.parametrize("rpm", [600, 2000])
def test_timing_train_equilibrium_balances_the_mean_loads(rpm):
    model = em.load_model(ROOT / "urdf" / "timing_train_i6.urdf").with_speed(rpm)
    sys_ = build_system(model)
    phi, state = static_equilibrium(sys_)
    st = _static_system(sys_)
    x = sys_.initial_state()
    x[:sys_.nv] = phi
    k, F, Q, *_ = RightHandSide(st, state).forces(0.0, x)
    free = sys_.free_dof
    assert np.abs(Q[free]).max() < 1e-6              # N m, N: against forces of kN
    assert np.abs(F).max() > 1e3
    teeth = np.arange(len(model.meshes))
    assert np.all(state[teeth] != 0)                 # every tooth mesh on a flank ...
    assert np.all(F[teeth] * state[teeth] > 0)       # ... the one its mean load presses
    on = state != 0
    assert np.all(F[on] * state[on] >= 0)            # no contact pulls
    # the file's start (tools/make_timing_train.py: the gears' equilibrium at 1200 rpm
    # without the valvetrain, bearings held) is already within 0.2 mrad of it at the cam
    assert abs(phi[sys_.joint_names.index("cam_rot")]) < 2e-4


# --- journals (tests/test_journal_dynamics.py's journal model and oil-film engine) -------
def test_the_film_stiffness_in_x_y_is_the_difference_quotient_of_the_film_force(tmp_path):
    """equilibrium.journal_film_stiffness (film_coefficients' (r, t) matrix turned to x, y;
    beyond the limit the held force's turning column only; the limit eps -> 0 at the
    centre) against central differences of film_force on x and y, at positions all round,
    inside the limit, beyond it (0.6 here) and next to the centre, turning both ways;
    every point 0.05 c or more from the limit's kink. Step h = 1e-7 c (1e-9 c at the point
    1e-4 c from the centre, to stay on its side): truncation (h / e)^2 / 6 of K, at most
    2e-12 (e = 0.05 c) and 2e-11 (the centre point); round-off 1e-16 |F| / h with
    |F| <= K e, at most 1.3e-9 of K; margin 1e-6 of the matrix's largest entry."""
    sys_ = build_system(journal_model(tmp_path, 200.0, limit=0.6))
    rng = np.random.default_rng(7)
    cases = [(ratio, rng.uniform(-math.pi, math.pi), omega) for ratio in
             (0.05, 0.3, 0.55, 0.7, 0.97, 1.3) for omega in (OMEGA, -OMEGA)]
    cases += [(1e-4, 0.4, OMEGA)]
    for ratio, angle, omega in cases:
        q = np.zeros(sys_.nv)
        q[:2] = ratio * C * math.cos(angle) - sys_.q0[0], ratio * C * math.sin(angle) - sys_.q0[1]
        q = q + sys_.q0
        K = journal_film_stiffness(sys_, q, np.array([omega]))[0]
        h = (1e-9 if ratio < 1e-3 else 1e-7) * C

        def force(p):
            return np.array(film_force(*p, 0.0, 0.0, omega, **FILM, eccentricity_limit=0.6))
        ref = -np.column_stack([(force(q[:2] + h * u) - force(q[:2] - h * u)) / (2 * h)
                                for u in np.eye(2)])
        np.testing.assert_allclose(K, ref, rtol=0, atol=1e-6 * np.abs(ref).max(),
                                   err_msg=f"eps {ratio}, omega {omega}")


def static_margin(eps: float, load: float) -> float:
    """How far (m) the static solution may lie from the exact one: Newton stops when its
    step is below STEP_TOL (1 + |x|) (the quadratic phase leaves an error below the last
    step), and the residual accepted at the end, RESIDUAL_RTOL times the force scale (the
    load here), moves the journal by at most ||K^-1|| times it (K the film's linearised
    stiffness at eps); plus the closed form's bisection, 1e-15 c."""
    K, _ = film_coefficients(eps, OMEGA, **FILM)
    return (STEP_TOL * (1 + C) + np.linalg.norm(np.linalg.inv(K), 2) * RESIDUAL_RTOL * load
            + 1e-15 * C)


@pytest.mark.parametrize("eps", [0.1, 0.3, 0.5, 0.7, 0.9])
def test_the_static_equilibrium_puts_a_loaded_journal_at_the_closed_form(tmp_path, eps):
    """static_equilibrium on the journal model under the load W(eps) (load_for): the
    journal at the closed form's eccentricity and attitude (physics/journal.py: W(eps),
    tan(attitude) = pi sqrt(1 - eps^2) / (4 eps)), its dry contact apart, to the margin
    static_margin derives (about 1e-9 e). From the centre the journal falls by e."""
    load = load_for(eps)
    sys_ = build_system(journal_model(tmp_path, load))
    phi, state = static_equilibrium(sys_)
    x, y = (sys_.q0 + phi)[:2]
    attitude = math.atan2(math.pi * math.sqrt(1 - eps ** 2), 4 * eps)
    margin = static_margin(eps, load)
    assert math.hypot(x, y) == pytest.approx(eps * C, abs=margin)
    assert math.atan2(x, -y) == pytest.approx(attitude, abs=margin / (eps * C))
    assert state.tolist() == [0]


@pytest.mark.parametrize("eps", [0.7, 0.9])
def test_beyond_the_eccentricity_limit_the_journal_sits_on_its_bushing(tmp_path, eps):
    """With the film held beyond eps 0.6 (eccentricity_limit) and the load W(eps) above the
    film's capacity there, the journal rests on its dry contact (1e9 N/m): the held film
    (the closed form's F_r = -K omega l^2 / s^2 along e_r, F_t = K omega pi l / (4 s^3/2)
    along e_t at l = 0.6, s = 1 - l^2) balances the load's tangential part, so the load
    line lies at asin(F_t / W) from the line of centres, and the contact the rest of its
    radial part: e = c + (W cos(attitude) - |F_r|) / k. Margin as static_margin's, the
    stiffness there at least the tangential (W cos(attitude) + ...) / e >= |F_r| / e."""
    load, limit, k = load_for(eps), 0.6, 1e9
    s = 1 - limit ** 2
    fr = K_FILM * OMEGA * limit ** 2 / s ** 2
    ft = K_FILM * OMEGA * math.pi * limit / (4 * s ** 1.5)
    attitude = math.asin(ft / load)
    e = C + (load * math.cos(attitude) - fr) / k
    sys_ = build_system(journal_model(tmp_path, load, limit=limit))
    phi, state = static_equilibrium(sys_)
    x, y = (sys_.q0 + phi)[:2]
    margin = STEP_TOL * (1 + C) + RESIDUAL_RTOL * load * e / fr
    assert state.tolist() == [1]
    assert math.hypot(x, y) == pytest.approx(e, abs=margin)
    assert math.atan2(x, -y) == pytest.approx(attitude, abs=margin / e)


def test_a_dry_journal_sits_on_its_bushing_and_an_unloaded_one_stays(tmp_path):
    """Without a film a loaded journal rests on its dry contact along the load, at
    e = c + W / k (STEP_TOL's margin; the contact is linear, so Newton is exact in one
    step); without a load it stays where the file puts it (0.2 c here)."""
    sys_ = build_system(journal_model(tmp_path, 500.0, film=False, y0=0.2 * C))
    phi, state = static_equilibrium(sys_)
    x, y = (sys_.q0 + phi)[:2]
    assert state.tolist() == [1]
    assert x == 0.0 and y == pytest.approx(-(C + 500.0 / 1e9), abs=STEP_TOL * (1 + C))
    free = build_system(journal_model(tmp_path, 0.0, film=False, y0=0.2 * C))
    phi, state = static_equilibrium(free)
    assert state.tolist() == [0] and (free.q0 + phi)[:2].tolist() == [0.0, 0.2 * C]


@pytest.mark.parametrize("start", [1e-3, 10.0, 100.0])
def test_newton_keeps_the_journal_on_its_film_from_a_poor_start(tmp_path, monkeypatch,
                                                                start):
    """Started as if the load were ``start`` times what it is, towards eps 0.59 just inside
    the limit 0.6: from a thousandth (eps 0.002, the attitude near 90 deg) Newton's steps
    overshoot beyond the limit, where the held film has no radial stiffness, and are
    halved; from ten and a hundred times (on the bushing, beyond the film's capacity)
    Newton takes the journal off the bushing, where the contact has no force, and it is
    placed back on its film. Each time the solution is the closed form's (static_margin).
    With too few iterations for the halved steps, the error names the journal and what
    held it (one line)."""
    load = load_for(0.59)
    sys_ = build_system(journal_model(tmp_path, load, limit=0.6))
    centred = equilibrium.held_journal_loads
    monkeypatch.setattr(equilibrium, "held_journal_loads",
                        lambda s, t=0.0: start * centred(s, t))
    phi, state = equilibrium.static_equilibrium(sys_)
    x, y = (sys_.q0 + phi)[:2]
    margin = static_margin(0.59, load)
    assert state.tolist() == [0]
    assert math.hypot(x, y) == pytest.approx(0.59 * C, abs=margin)
    assert math.atan2(x, -y) == pytest.approx(math.atan2(math.pi * math.sqrt(1 - 0.59 ** 2),
                                                         4 * 0.59), abs=margin / (0.59 * C))
    if start < 1:
        monkeypatch.setattr(equilibrium, "MAX_NEWTON", 2)
        with pytest.raises(EngineModelError) as info:
            equilibrium.static_equilibrium(sys_)
        assert str(info.value) == ("static equilibrium: journal 'journal on g_x g_y' is held "
                                   "at its eccentricity limit 0.6: Newton's method did not "
                                   "converge in 2 iterations")


@pytest.mark.parametrize("backend", ["scipy", "compiled"])
def test_a_run_from_the_static_start_stays_at_the_journals_equilibrium(tmp_path, backend):
    """initial="static" on the journal model (constant load 500 N, eps 0.47): nothing
    excites it, so over 10 ms (about one decay time 1 / sigma of the film) the journal stays
    where it started, within the start's residual force's static deflection (twice
    static_margin: the damped response to a step force overshoots its static value by
    less than that) plus the integrator's error at rtol 1e-9 (G rtol |x|, G < 100,
    tests/test_compiled.py). From the file's start (the centre) it falls by e."""
    model = journal_model(tmp_path, 500.0)
    eps, attitude = static_eccentricity(500.0, OMEGA, **FILM)
    run = em.simulate(model, t_end=0.01, initial="static", rtol=1e-9, backend=backend)
    start = run.positions[0, :2]
    assert np.hypot(*start) == pytest.approx(eps * C, abs=static_margin(eps, 500.0))
    bound = 2 * static_margin(eps, 500.0) + 100 * 1e-9 * C
    assert np.hypot(*(run.positions[:, :2] - start).T).max() <= bound
    assert len(run.event_t) == 0
    cold = em.simulate(model, t_end=0.01, rtol=1e-9, backend=backend)
    assert np.hypot(*(cold.positions[:, :2] - cold.positions[0, :2]).T).max() > 0.5 * eps * C


def test_the_oil_film_engine_starts_static_without_a_transient_on_its_journals(tmp_path):
    """The reference engine on oil-film idler bushings, its crank at a steady 1200 rpm (the
    speed table's fluctuation at t = 0 is what a static balance leaves out, as is the
    loads' deviation from their means, which act on other joints): initial="static" runs;
    each journal starts inside its film at the eccentricity `check` reports (the closed
    form of the load its film carries there, static_margin's bound on the tooth forces'
    scale), and its acceleration at t = 0 times its mass is the start's residual, at most
    RESIDUAL_RTOL of the largest force (measured 3e-11 N against 900 N). From the file's
    start (centred journals, the film carrying nothing) it is of the order of the bearing
    load (of the instantaneous loads at t = 0, not the means: 1.1 to 2 times it here)."""
    path = oil_film_engine(tmp_path)
    text = path.read_text()
    steady = text.replace('<em:drive joint="crank_rot" speed_rpm="1200" '
                          'file="../torques/crank_speed_{rpm}.csv"/>',
                          '<em:drive joint="crank_rot" speed_rpm="1200"/>')
    assert steady != text
    path.write_text(steady)
    model = em.load_model(path, allow_outside=True)
    sys_ = build_system(model)
    points = journal_operating_points(sys_)
    run = em.simulate(model, t_end=1e-3, initial="static")
    cold = em.simulate(model, t_end=1e-4)
    assert run.status == cold.status == 0
    scale = np.abs(run.forces[0]).max()
    mass = np.diag(sys_.mass_matrix)
    for i, point in enumerate(points):
        jx, jy = sys_.journal_x_dof[i], sys_.journal_y_dof[i]
        gear = sys_.joint_names[jx][:-2]
        film = dict(FILM, viscosity=0.012, length=IDLER_BUSHINGS[gear])
        speed = run.velocities[0, sys_.journal_rotation_dof[i]]
        K, _ = film_coefficients(point.eccentricity_ratio, speed, **film)
        margin = (STEP_TOL * (1 + C)
                  + np.linalg.norm(np.linalg.inv(K), 2) * RESIDUAL_RTOL * scale)
        e = np.hypot(run.positions[0, jx], run.positions[0, jy])
        assert e == pytest.approx(point.eccentricity_ratio * C, abs=margin), point.name
        force = mass[jx] * np.hypot(run.accelerations[0, jx], run.accelerations[0, jy])
        assert force <= RESIDUAL_RTOL * scale, point.name
        falling = mass[jx] * np.hypot(cold.accelerations[0, jx], cold.accelerations[0, jy])
        assert falling > 0.5 * point.load, point.name
