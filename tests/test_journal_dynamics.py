"""Journal bearings with clearance and oil film in a run (issue 17): the moving pi-film, the
dry contact as a located event, the energy balance, both paths, and the reference engine on
oil-film idler bushings.

The journal model: a 0.5 kg gear on x, y bearing joints in a bushing of c = 50 um radial
clearance, turned at OMEGA = 300 rad/s by a drive, loaded by a force on its y joint (a
constant, plus a harmonic one where the journal is to orbit); film mu = 0.01 Pa s, L = 20 mm,
D = 50 mm (K = mu R L^3 / c^2 = 0.8 N s); dry contact 1e9 N/m.
"""
from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import quad

import engine_model as em
from engine_model.integrate import SolverSettings, integrate
from engine_model.physics.journal import film_coefficients, film_force, static_eccentricity
from engine_model.rhs import RightHandSide
from engine_model.system import build_system

ROOT = Path(__file__).resolve().parents[1]
FILM = dict(viscosity=0.01, length=0.02, diameter=0.05, clearance=50e-6)
C = FILM["clearance"]
K_FILM = FILM["viscosity"] * 0.5 * FILM["diameter"] * FILM["length"] ** 3 / C ** 2
OMEGA = 300.0
MASS = 0.5


def journal_urdf(load: float, *, amplitude: float = 0.0, frequency: float = 150.0,
                 contact_damping: float = 0.0, x0: float = 0.0, y0: float = 0.0,
                 film: bool = True, limit: float = 0.95) -> str:
    """The journal model (module docstring): load -``load`` N on y, plus ``amplitude``
    cos(2 pi ``frequency`` t) N on x and on y (a rotating-ish force that drives an orbit)."""
    law = (f'law="short_bearing" viscosity="{FILM["viscosity"]}" length="{FILM["length"]}" '
           f'diameter="{FILM["diameter"]}" eccentricity_limit="{limit}"' if film else "")
    harmonic = (f'<em:harmonic frequency="{frequency}" amplitude="{amplitude}" phase="0"/>'
                if amplitude else "")
    side = (f'<em:load name="Wx" joint="g_x" mean="0"><em:harmonic frequency="{frequency}" '
            f'amplitude="{amplitude}" phase="-1.5707963267948966"/></em:load>'
            if amplitude else "")
    limit = '<limit lower="-1" upper="1" effort="1e9" velocity="1e3"/>'
    return f"""<?xml version="1.0"?>
<robot name="journal" xmlns:em="urn:engine-model:gear-train:1">
  <link name="world"/>
  <link name="g_cx"/>
  <link name="g_cy"/>
  <link name="g"><inertial><origin xyz="0 0 0"/><mass value="{MASS}"/><inertia ixx="1e-4"
    iyy="1e-4" izz="2e-4" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="g_x" type="prismatic"><parent link="world"/><child link="g_cx"/>
    <origin xyz="0 0 0"/><axis xyz="1 0 0"/>{limit}</joint>
  <joint name="g_y" type="prismatic"><parent link="g_cx"/><child link="g_cy"/>
    <origin xyz="0 0 0"/><axis xyz="0 1 0"/>{limit}</joint>
  <joint name="g_rot" type="continuous"><parent link="g_cy"/><child link="g"/>
    <origin xyz="0 0 0"/><axis xyz="0 0 1"/></joint>
  <em:journal joints="g_x g_y" clearance="{C}" {law} contact_stiffness="1e9"
              contact_damping="{contact_damping}"/>
  <em:drive joint="g_rot" speed="{OMEGA}"/>
  <em:load name="W" joint="g_y" mean="{-load}">{harmonic}</em:load>
  {side}
  <em:initial joint="g_x" position="{x0}"/>
  <em:initial joint="g_y" position="{y0}"/>
</robot>
"""


def journal_model(tmp_path, *args, **kwargs):
    path = tmp_path / "journal.urdf"
    path.write_text(journal_urdf(*args, **kwargs))
    return em.load_model(path)


def load_for(eps: float) -> float:
    """The steady load (N) that holds the journal at ``eps``: the closed form W(eps)."""
    scale = FILM["viscosity"] * OMEGA * 0.025 * FILM["length"] ** 3 / (4 * C ** 2)
    return scale * eps / (1 - eps ** 2) ** 2 * math.sqrt(16 * eps ** 2
                                                        + math.pi ** 2 * (1 - eps ** 2))


def energy_residual(run) -> float:
    """max |W_in - W_diss - (E - E_0)| over the run, relative to the largest energy term."""
    energy = run.kinetic_energy + run.potential_energy
    balance = run.work_in - run.dissipated - (energy - energy[0])
    size = max(np.abs(run.work_in).max(), np.abs(run.dissipated).max(),
               np.abs(energy - energy[0]).max())
    return float(np.abs(balance).max() / size)


def accelerations(sys_, rhs, q, v=(0.0, 0.0)):
    """(a_x, a_y) of the journal at position q, velocity v (the gear turning at OMEGA)."""
    x = sys_.initial_state()
    x[:2] = np.asarray(q) - sys_.q0[:2]
    x[sys_.nv:sys_.nv + 2] = v
    return rhs.batch(0.0, x)[sys_.nv:sys_.nv + 2]


# --- the film law -------------------------------------------------------------------------
def quadrature_force(x, y, vx, vy, omega, limit=0.95):
    """The pi-film force by quadrature of the positive part of the short-bearing pressure
    over the whole circle (no start angle, no substitution: an independent route)."""
    e = math.hypot(x, y)
    er = np.array([x, y]) / e
    et = np.array([-er[1], er[0]])
    v = np.array([vx, vy])
    eps = min(e / C, limit)
    wedge, squeeze = eps * (omega - 2 * (v @ et) / e), 2 * (v @ er) / C

    def pressure(a):                      # P(a) R, N/rad
        return max(0.0, 0.5 * K_FILM * (squeeze * math.cos(a) - wedge * math.sin(a))
                   / (1 - eps * math.cos(a)) ** 3)
    opts = dict(points=[0.0], limit=500, epsabs=0.0, epsrel=1e-12)
    fr = -quad(lambda a: pressure(a) * math.cos(a), -math.pi, math.pi, **opts)[0]
    ft = -quad(lambda a: pressure(a) * math.sin(a), -math.pi, math.pi, **opts)[0]
    return fr * er + ft * et


@pytest.mark.filterwarnings("ignore::scipy.integrate.IntegrationWarning")
def test_the_film_force_equals_the_quadrature_of_its_positive_pressure():
    """The closed form (Booker's moving half, Kepler's substitution) against quadrature at
    random states, in and beyond the eccentricity limit, turning both ways. quad's
    relative error 1e-12 on integrands with a kink where the pressure's sign changes
    (quad bisects onto it): margin 1e-9 of the force's scale K (|A| + |B|) s^-5/2."""
    rng = np.random.default_rng(17)
    for _ in range(40):
        e = C * rng.uniform(0.02, 1.0)
        phi = rng.uniform(-math.pi, math.pi)
        x, y = e * math.cos(phi), e * math.sin(phi)
        vx, vy = rng.normal(0.0, 5e-3, 2)
        omega = rng.normal(0.0, 300.0)
        got = np.array(film_force(x, y, vx, vy, omega, **FILM))
        ref = quadrature_force(x, y, vx, vy, omega)
        eps = min(e / C, 0.95)
        scale = K_FILM * (eps * abs(omega) + 4 * math.hypot(vx, vy) / C
                          * (1 + 1 / eps)) / (1 - eps ** 2) ** 2.5
        np.testing.assert_allclose(got, ref, rtol=0, atol=1e-9 * scale)


@pytest.mark.filterwarnings("ignore::scipy.integrate.IntegrationWarning")
@pytest.mark.parametrize("squeeze", [0.0, 2e-3, -2e-3])
def test_the_film_force_is_continuous_where_the_film_speed_changes_sign(squeeze):
    """Across Omega = omega - 2 phi' = 0 (a whirl at half the speed) the old fixed-half film
    jumped by 2 F_t of its squeeze term; the moving half is continuous. Along the path
    v_t = e (omega - Omega) / 2, Omega from -1 to +1 rad/s through 0, the force must change
    by no more than its Lipschitz bound: |dF/dOmega| <= K eps (|I_sc| + |I_ss|) <= K eps
    (2 / s^2 + pi / s^1.5) / 2 per rad/s (the integrals' sizes at their largest,
    s = 1 - eps^2), times the step."""
    eps = 0.6
    e = eps * C
    s = 1 - eps ** 2
    lipschitz = 0.5 * K_FILM * eps * (2 / s ** 2 + math.pi / s ** 1.5)
    film_speeds = np.concatenate([np.linspace(-1.0, 1.0, 201), [-1e-12, 0.0, 1e-12]])
    forces = np.array([film_force(e, 0.0, squeeze, e * (OMEGA - big) / 2, OMEGA, **FILM)
                       for big in film_speeds])
    steps = np.abs(np.diff(forces[:201], axis=0)).max(axis=1)
    assert steps.max() <= lipschitz * 0.01 * (1 + 1e-9)
    around_zero = forces[201:]
    assert np.abs(around_zero - around_zero[1]).max() <= lipschitz * 1e-12 + 1e-15 * abs(
        forces).max()
    if squeeze:                            # a squeeze film alone: symmetric, no F_t
        np.testing.assert_allclose(around_zero[1], quadrature_force(e, 0.0, squeeze,
                                                                    e * OMEGA / 2, OMEGA),
                                   rtol=0, atol=1e-9 * abs(around_zero[1]).max())
        assert abs(around_zero[1][1]) <= 1e-12 * abs(around_zero[1][0])


# --- the static eccentricity of a loaded journal ----------------------------------------
@pytest.mark.parametrize("eps", [0.1, 0.3, 0.5, 0.7, 0.8, 0.9])
def test_static_eccentricity_of_a_loaded_journal_in_the_system(tmp_path, eps):
    """The right-hand side's static equilibrium (Newton on its accelerations, the gear
    turning at OMEGA, the load W(eps) of the closed form) against the closed form: the
    same eccentricity ratio and attitude angle to 1e-9 (Newton to round-off of the force,
    bisection to 1e-15; the film's conditioning at eps 0.9, s^-5/2 ~ 63, leaves 1e-12).
    The Sommerfeld numbers span 0.0036 (eps 0.9) .. 6.2 (eps 0.1). Then the linearised stiffness and damping of
    the running system (central differences of its accelerations, times the mass) against
    film_coefficients: step 1e-7 c and 1e-7 c OMEGA, truncation O(h^2) ~ 1e-13 relative,
    round-off 1e-16 / 1e-7; margin 1e-6 of the largest coefficient."""
    load = load_for(eps)
    sys_ = build_system(journal_model(tmp_path, load))
    rhs = RightHandSide(sys_, np.ones(sys_.nmesh, np.int8) * 0)
    q = np.array([0.3 * C, -0.3 * C])
    h = 1e-7 * C
    for _ in range(60):
        a = accelerations(sys_, rhs, q)
        J = np.column_stack([(accelerations(sys_, rhs, q + h * u)
                              - accelerations(sys_, rhs, q - h * u)) / (2 * h)
                             for u in np.eye(2)])
        step = np.linalg.solve(J, -a)
        while np.hypot(*(q + step)) >= 0.99 * C:
            step *= 0.5
        q = q + step
        if np.abs(step).max() < 1e-15 * C:
            break
    ratio, attitude = static_eccentricity(load, OMEGA, **FILM)
    assert ratio == pytest.approx(eps, abs=1e-12)
    assert np.hypot(*q) / C == pytest.approx(eps, abs=1e-9)
    assert math.atan2(q[0], -q[1]) == pytest.approx(attitude, abs=1e-9)
    # linearised coefficients in the (r, t) frame of the line of centres
    er = q / np.hypot(*q)
    R = np.column_stack([er, [-er[1], er[0]]])
    hv = 1e-7 * C * OMEGA
    K_sys = np.column_stack([-MASS * R.T @ (accelerations(sys_, rhs, q + h * u)
                                            - accelerations(sys_, rhs, q - h * u)) / (2 * h)
                             for u in R.T])
    C_sys = np.column_stack([-MASS * R.T @ (accelerations(sys_, rhs, q, hv * u)
                                            - accelerations(sys_, rhs, q, -hv * u)) / (2 * hv)
                             for u in R.T])
    K_ref, C_ref = film_coefficients(eps, OMEGA, **FILM)
    np.testing.assert_allclose(K_sys, K_ref, rtol=0, atol=1e-6 * np.abs(K_ref).max())
    np.testing.assert_allclose(C_sys, C_ref, rtol=0, atol=1e-6 * np.abs(C_ref).max())


@pytest.mark.parametrize("eps", [0.3, 0.9])
def test_a_loaded_journal_settles_at_the_static_eccentricity(tmp_path, eps):
    """A run (compiled path) started 0.05 c beside the equilibrium, the load W(eps) on the
    carrier and the shaft turning, ends at the closed form's eccentricity and attitude. The
    run lasts 25 / sigma, sigma the slowest decay rate of the linearised film (eigenvalues
    of M, K, C from film_coefficients: 89 /s at eps 0.3, 575 /s at 0.9), so the transient
    has decayed to e^-25 ~ 1e-11 of its start (times the eigenvector conditioning, below
    10 here); what remains is the integration's error at rtol 1e-9 (G rtol, G < 100:
    test_compiled.py): margin 1e-6 on eps and on the angle, and 1e-6 c from the static
    start's position (static_margin's 1e-9 e beside it)."""
    K, Cm = film_coefficients(eps, OMEGA, **FILM)
    A = np.block([[np.zeros((2, 2)), np.eye(2)], [-K / MASS, -Cm / MASS]])
    sigma = -np.linalg.eigvals(A).real.max()
    ratio, attitude = static_eccentricity(load_for(eps), OMEGA, **FILM)
    x0, y0 = ratio * C * math.sin(attitude), -ratio * C * math.cos(attitude)
    model = journal_model(tmp_path, load_for(eps), x0=x0 + 0.05 * C, y0=y0)
    run = em.simulate(model, 25 / sigma, rtol=1e-9, backend="compiled")
    x, y = run.positions[-1, 0], run.positions[-1, 1]
    assert math.hypot(x, y) / C == pytest.approx(ratio, abs=1e-6)
    assert math.atan2(x, -y) == pytest.approx(attitude, abs=1e-6)
    assert len(run.event_t) == 0                  # the film carries it: no dry contact
    static = em.simulate(model, 1e-4, initial="static").positions[0, :2]   # where it settles
    np.testing.assert_allclose(static, [x, y], rtol=0, atol=1e-6 * C)


def test_dry_contacts_are_located_and_the_energy_balances(tmp_path):
    """A journal driven round by a rotating 3 kN force at 150 Hz with the film held beyond
    eps 0.6 (eccentricity_limit) so that it reaches the bushing: its dry contact (undamped
    here, 1e9 N/m) changes state at located events, each at e = c -+ h (the hysteresis
    1e-12 m; Brent's xtol 1e-15 s at |e'| < 1 m/s adds 1e-15 m): margin 2e-12 m. Energy
    (kinetic + the contact's k (e - c)^2 / 2) balances the loads' work less the film's
    dissipation -F . v to 1e-6 of the energy turned over: the work and dissipation are
    integrated in the state at rtol 1e-9, their error G rtol with G < 100."""
    model = journal_model(tmp_path, 200.0, amplitude=3000.0, limit=0.6, y0=-0.5 * C)
    run = em.simulate(model, 0.02, rtol=1e-9, backend="compiled")
    journal = run.mesh_names.index("journal on g_x g_y")
    assert run.parameters.contact_kind[journal] == "contact"
    events = np.flatnonzero(run.event_mesh == journal)
    assert len(events) >= 6
    np.testing.assert_array_equal(np.abs(run.event_before[events] - run.event_after[events]),
                                  1)
    for t_event in run.event_t[events]:
        rows = np.flatnonzero(run.t == t_event)
        assert len(rows) == 2                     # the samples before and after the change
        e = np.hypot(run.positions[rows, 0], run.positions[rows, 1])
        assert np.abs(e - C).max() <= 2e-12
    e = np.hypot(run.positions[:, 0], run.positions[:, 1])
    touching = run.states[:, journal] == 1
    assert np.all(e[touching] >= C - 2e-12) and np.all(e[~touching] <= C + 2e-12)
    assert e.max() > C + 1e-8                     # it did press into the bushing
    assert energy_residual(run) <= 1e-6
    assert run.dissipated[-1] > 0                 # over its orbits the film takes energy out


def test_compiled_and_scipy_paths_agree_on_film_and_contact(tmp_path):
    """The two paths on the orbiting journal with film and dry contact (6 kN at 150 Hz,
    3.5 ms: the journal reaches the bushing twice and leaves it), with tests/test_compiled.py's derived margins: the
    same contact changes, the compiled run's error against a scipy run at rtol/10 within
    SPREAD times the scipy run's own (or SPREAD rtol), event times likewise."""
    from test_compiled import assert_same_run, reference
    from engine_model.compiled import integrate_compiled
    sys_ = build_system(journal_model(tmp_path, 200.0, amplitude=6000.0, limit=0.6,
                                      y0=-0.9 * C, contact_damping=300.0))
    rtol, t_end = 1e-10, 3.5e-3
    a = integrate(sys_, 0.0, t_end, SolverSettings(rtol=rtol))
    b = integrate_compiled(sys_, 0.0, t_end, SolverSettings(rtol=rtol))
    assert b.stats["backend"] == "compiled" and a.stats["contact_changes"] >= 2
    assert_same_run(sys_, a, b, reference(sys_, t_end, rtol), rtol)


# --- the reference engine on oil-film idler bushings ------------------------------------
# Idler bushings (docs/countermeasures.md, "Journal bearings"): radial clearance 50 um (the
# middle of the 25-75 um); SAE 15W-40 in the film at about 100 C, 0.012 Pa s (SAE
# J300 grade 40: 12.5-16.3 mm^2/s at 100 C, a 15W-40 about 15 mm^2/s, density 0.82); the
# bushing as long as the gear's face (idler 1: 30 mm, idlers 2, 3: 25 mm) on the idlers'
# 50 mm bore (urdf/timing_train_i6.toml); dry contact 1e9 N/m, 2.3e4 N s/m (damping ratio
# 0.2 on idler 1's 3.4 kg).
IDLER_BUSHINGS = {"idler1": 0.030, "idler2": 0.025, "idler3": 0.025}


def oil_film_engine(folder: Path) -> Path:
    """urdf/timing_train_i6.urdf with the three idlers' <em:bearing> springs replaced by
    oil-film journals, written into ``folder`` beside a copy of its tables."""
    import shutil
    shutil.copytree(ROOT / "torques", folder / "torques")
    (folder / "urdf").mkdir()
    text = (ROOT / "urdf" / "timing_train_i6.urdf").read_text()
    for gear, length in IDLER_BUSHINGS.items():
        for axis in "xy":
            text, count = re.subn(rf'(<joint name="{gear}_{axis}"[^\n]*\n)\s*<em:bearing[^>]*/>',
                                  r"\1", text)
            assert count == 1
        text = text.replace("</robot>", f"""  <em:journal joints="{gear}_x {gear}_y" clearance="50e-6"
    law="short_bearing" viscosity="0.012" length="{length}" diameter="0.05"
    contact_stiffness="1e9" contact_damping="2.3e4"/>
</robot>""")
    path = folder / "urdf" / "timing_train_i6_oil_film.urdf"
    path.write_text(text)
    return path


def test_the_reference_engine_runs_on_oil_film_idler_bushings(tmp_path):
    """One engine cycle at 1200 rpm (compiled path) with the idlers on oil films: it runs,
    the energy balances (1e-6 of the energy turned over, as above), each idler's journal
    orbits inside its clearance (the film carries the tooth forces: no dry contact), and
    each film takes energy out of the vibration over the cycle (its -F . v, by the
    trapezoidal rule on the recorded steps)."""
    from engine_model.rhs import journal_film_forces
    model = em.load_model(oil_film_engine(tmp_path), allow_outside=True)
    run = em.simulate(model, speed_rpm=1200, cycles=1)
    assert run.status == 0
    assert energy_residual(run) <= 1e-6
    sys_ = build_system(model)
    fx, fy = journal_film_forces(sys_, run.positions, run.velocities)
    power = -(fx * run.velocities[:, sys_.journal_x_dof]
              + fy * run.velocities[:, sys_.journal_y_dof])
    for i, gear in enumerate(IDLER_BUSHINGS):
        x, y = run.positions[:, sys_.journal_x_dof[i]], run.positions[:, sys_.journal_y_dof[i]]
        eps = np.hypot(x, y) / 50e-6
        assert eps.max() < 0.95, gear
        assert np.trapezoid(power[:, i], run.t) > 0, gear
        journal = run.mesh_names.index(f"journal on {gear}_x {gear}_y")
        assert not np.any(run.event_mesh == journal)


def test_check_prints_each_journals_operating_point(tmp_path):
    """`check`: the journal's load (the mean load on its carrier, 200 N here, what its film
    carries at the static equilibrium: to 1e-9, RESIDUAL_RTOL), the closed form's
    eccentricity, attitude, Sommerfeld number and film stiffness at the nominal speed, as
    printed (4 to 6 digits)."""
    from click.testing import CliRunner
    from engine_model.cli import main
    path = tmp_path / "journal.urdf"
    path.write_text(journal_urdf(200.0))
    result = CliRunner().invoke(main, ["check", str(path)])
    assert result.exit_code == 0, result.output
    eps, attitude = static_eccentricity(200.0, OMEGA, **FILM)
    K, _ = film_coefficients(eps, OMEGA, **FILM)
    S = FILM["viscosity"] * OMEGA / (2 * math.pi) * 0.02 * 0.05 / 200.0 * (0.025 / C) ** 2
    line = next(t for t in result.output.splitlines() if "static eccentricity" in t)
    assert line == (f"  journal on g_x g_y: load 200 N at 300 rad/s: static eccentricity "
                    f"ratio {eps:.4f}, attitude {math.degrees(attitude):.2f} deg, Sommerfeld "
                    f"number {S:.4g}, film stiffness K_rr {K[0, 0]:.4g}, K_rt {K[0, 1]:.4g}, "
                    f"K_tr {K[1, 0]:.4g}, K_tt {K[1, 1]:.4g} N/m")


def test_an_implicit_method_on_the_scipy_path_runs_the_stiff_film(tmp_path):
    """A journal pressed towards the wall by a 20 kN force at 30 Hz (eps to 0.95, where the
    film's squeeze damping K pi (1 + 2 eps^2) / (2 c s^5/2) = 2.4e7 N s/m on 0.5 kg makes
    DOP853's steps 1e-7 s): Radau (scipy path, its Jacobian by fixed-step differences,
    integrate.difference_jacobian) takes a fiftieth of DOP853's steps and ends where the
    compiled DOP853 run does: its error against a compiled run at rtol/100 within SPREAD
    (30, tests/test_compiled.py) times the compiled run's own at the same rtol."""
    from test_compiled import SPREAD, state_error
    from engine_model.compiled import integrate_compiled
    sys_ = build_system(journal_model(tmp_path, 200.0, amplitude=20000.0, frequency=30.0,
                                      y0=-0.5 * C))
    rtol, t_end = 1e-8, 4e-3
    ref = integrate_compiled(sys_, 0.0, t_end, SolverSettings(rtol=rtol / 100))
    a = integrate_compiled(sys_, 0.0, t_end, SolverSettings(rtol=rtol))
    b = integrate(sys_, 0.0, t_end, SolverSettings(rtol=rtol, method="Radau"))
    assert a.status == b.status == ref.status == 0
    assert b.stats["nsteps"] * 20 < a.stats["nsteps"]
    assert state_error(b, ref) <= SPREAD * max(state_error(a, ref), rtol)


def test_in_a_steady_orbit_the_film_takes_out_what_the_load_puts_in(tmp_path):
    """A rotating 600 N force at 150 Hz on the journal (200 N steady beside it): once the
    start has decayed (25 / sigma at eps 0.5, sigma 164 /s: e^-25 of it left) the orbit is
    periodic, so over its last period the kinetic energy returns (no potential: the journal
    never touches) and the loads' work equals the film's dissipation -int F . v, which is
    positive: the film does no net work but dissipation, though its wedge pushes the journal
    round. Margins: the period's change of the journal's kinetic energy against the work
    and of its position against c, 1e-6 (the remaining transient e^-25 ~ 1e-11, the
    integration's error at rtol 1e-9)."""
    model = journal_model(tmp_path, 200.0, amplitude=600.0, y0=-0.5 * C)
    period = 1 / 150.0
    settled = period * math.ceil(25 / 164 / period)
    first = em.simulate(model, settled, rtol=1e-9, backend="compiled")
    run = em.simulate(model, settled + period, t_start=settled, rtol=1e-9, backend="compiled",
                      initial=first)
    assert run.t[0] == settled
    work = run.work_in[-1] - run.work_in[0]
    film = run.dissipated[-1] - run.dissipated[0]
    v = run.velocities[[0, -1], :2]
    change = 0.5 * MASS * np.diff((v ** 2).sum(axis=1))[0]    # the gear's spin is fixed
    assert work > 0 and film > 0
    assert abs(change) <= 1e-6 * work
    np.testing.assert_allclose(run.positions[-1, :2], run.positions[0, :2], rtol=0,
                               atol=1e-6 * C)
    assert film == pytest.approx(work, rel=2e-6)
    assert len(run.event_t) == 0

