"""Rattle remedies on a mesh: oil damping inside the backlash and one-flank meshes (the
scissor gear), each against its reference (the Kahraman & Singh ODE as written, the scissor's
static preload), with energy balances, the compiled twin against the scipy path, and the
one-line errors of their attributes."""
from __future__ import annotations

import numpy as np
import pytest

import engine_model as em
from engine_model.errors import ModelError
from engine_model.integrate import SolverSettings
from validation import kahraman_singh as ks

from conftest import URDF

KS_MODEL = URDF / "kahraman_singh_pair.urdf"
ZETA = 0.05
OMEGA = 0.8                  # forcing frequency (of omega_n): single-sided rattle, zeta 0.05
PERIODS = 12
X0 = 1.1                     # the static equilibrium x = 1 + Fm


def ks_pair(damping_in_backlash: float | None):
    """The K&S pair with its damper c = 2 zeta sqrt(km me) on the mesh (no speed damper),
    acting also inside the backlash when ``damping_in_backlash`` is c; and the mapping."""
    model = em.load_model(KS_MODEL)
    mapping = ks.Mapping.from_model(model)
    c = ZETA * mapping.critical
    changes = dict(damping=c) if damping_in_backlash is None else dict(
        damping=c, damping_in_backlash=damping_in_backlash * c)
    pair = model.with_mesh("mesh", **changes).replace(springs=())
    pair = ks.from_state(ks.at_frequency(pair, mapping, OMEGA), mapping, X0, 0.0)
    return pair, mapping


def ks_run(pair, mapping, rtol, backend="auto"):
    t_end = PERIODS * 2 * np.pi / OMEGA / mapping.omega_n
    return em.simulate(pair, t_end=t_end, rtol=rtol, backend=backend)


def model_events(run, mapping):
    ev = run.contact_events("mesh")
    return ev.t * mapping.omega_n, ev.before, ev.after


def ode_events(rtol):
    p = ks.Parameters(Fm=0.1, Fa=0.1, zeta_e=ZETA, zeta_c=0.0)      # their ODE as written
    point = ks.solve_nondimensional(OMEGA, p, X0, 0.0, PERIODS, PERIODS, rtol)
    return np.array([t for t, _, _ in point.events]), point.events


@pytest.fixture(scope="module")
def ks_runs():
    pair, mapping = ks_pair(1.0)
    return mapping, ks_run(pair, mapping, 1e-10), ks_run(pair, mapping, 1e-11)


def test_damping_in_backlash_reproduces_kahraman_singh_as_written(ks_runs):
    """With damping_in_backlash = mesh damping the pair is their ODE (damped at all times):
    the same contact changes, in the same order, at the same times.

    Margin, derived: an event time's error is the state error over the deflection rate,
    dtau = dx / |x'|. Its size is measured, not assumed: the same model at rtol 1e-10 and
    1e-11 (the model's own error) and the ODE at 1e-11 and 1e-12 (the reference's), plus the
    hysteresis bands (the model's 1e-12 m band is 1e-8 of b = 1e-4 m; the ODE's 1e-12 of
    x) divided by the smallest |x'| at an event. The margin is 10 times that sum: a real
    difference in the law (the contact-only damper below) moves the events by orders more."""
    mapping, run, fine = ks_runs
    tau, before, after = model_events(run, mapping)
    tau_fine, *_ = model_events(fine, mapping)
    ode_tau, ode = ode_events(1e-11)
    ode_tau_fine, _ = ode_events(1e-12)
    assert len(ode) >= 10, "the case must rattle"
    n = len(ode)
    assert len(tau) == len(tau_fine) == n == len(ode_tau_fine)
    np.testing.assert_array_equal(before, [a for _, a, _ in ode])
    np.testing.assert_array_equal(after, [b for _, _, b in ode])
    rate = np.abs(run.contact_events("mesh").velocity) / (mapping.half_backlash
                                                          * mapping.omega_n)
    band = (SolverSettings().hysteresis / mapping.half_backlash + 1e-12) / rate.min()
    margin = 10 * (np.abs(tau - tau_fine).max() + np.abs(ode_tau - ode_tau_fine).max() + band)
    assert np.abs(tau - ode_tau).max() <= margin
    assert margin < 1e-3 * (2 * np.pi / OMEGA)          # a meaningful test: < 1e-3 period


def test_contact_only_damper_departs_from_the_ode_as_written(ks_runs):
    """The default mesh damper (only in contact) is another law: its events leave the
    ODE's by far more than the margin above (so the test above can fail)."""
    mapping, run, _ = ks_runs
    pair, _ = ks_pair(None)
    other = ks_run(pair, mapping, 1e-10)
    ode_tau, _ = ode_events(1e-11)
    tau, *_ = model_events(other, mapping)
    n = min(len(tau), len(ode_tau))
    assert len(tau) != len(ode_tau) or np.abs(tau[:n] - ode_tau[:n]).max() > 1e-2


def test_damping_in_backlash_energy_balance(ks_runs):
    """Work in = change of kinetic + potential energy + dissipated energy, to 1e-6 of the
    largest of |work| and dissipated energy (the drive and load nearly cancel, the damper
    turns over the energy: validation case 6's scale); the backlash damper's share is in the
    dissipated energy (without it the balance would miss c_b d'^2 over the free flights)."""
    mapping, run, _ = ks_runs
    err = np.abs(run.energy_balance_error()).max()
    scale = max(np.abs(run.work_in).max(), np.abs(run.dissipated).max())
    assert err / scale <= 1e-6
    apart = run.mesh_state("mesh") == 0
    assert apart.any() and run.dissipated[-1] > 0


def test_damping_in_backlash_compiled_agrees_with_scipy():
    pytest.importorskip("numba")
    pair, mapping = ks_pair(1.0)
    a = ks_run(pair, mapping, 1e-10, backend="scipy")
    b = ks_run(pair, mapping, 1e-10, backend="compiled")
    assert b.stats["backend"] == "compiled"
    ea, eb = model_events(a, mapping), model_events(b, mapping)
    assert len(ea[0]) == len(eb[0]) > 0
    np.testing.assert_array_equal(ea[1], eb[1])
    np.testing.assert_array_equal(ea[2], eb[2])
    # same formulas, same steps: round-off only (1e-9 of a period over a dozen periods)
    assert np.abs(ea[0] - eb[0]).max() <= 1e-9 * 2 * np.pi / OMEGA * PERIODS
    assert abs(a.dissipated[-1] - b.dissipated[-1]) <= 1e-8 * abs(a.dissipated[-1])


# --- bad values ------------------------------------------------------------------------
MESH_TAG = '<em:mesh name="mesh" gear_a="pinion" gear_b="gear"'


@pytest.mark.parametrize("attribute, message", [
    ('damping_in_backlash="-1"', "mesh 'mesh': damping_in_backlash must be >= 0 N s/m, got -1"),
    ('damping_in_backlash="oil"', "mesh 'mesh': damping_in_backlash must be a number, "
                                  "got 'oil'"),
    ('flanks="left"', "mesh 'mesh': flanks must be one of both, drive, back, got 'left'"),
    ('flank="back"', "mesh 'mesh': unknown attribute 'flank'; did you mean 'flanks'?"),
])
def test_bad_mesh_remedy_attributes(tmp_path, attribute, message):
    text = KS_MODEL.read_text().replace(MESH_TAG, f"{MESH_TAG} {attribute}")
    path = tmp_path / "bad.urdf"
    path.write_text(text)
    line = next(n for n, t in enumerate(text.splitlines(), 1) if MESH_TAG in t)
    with pytest.raises(ModelError) as info:
        em.load_model(path)
    assert str(info.value) == f"{path}:{line}: {message}"


@pytest.mark.parametrize("change, message", [
    (dict(damping_in_backlash=-1.0), "mesh 'mesh': damping_in_backlash must be >= 0 N s/m, "
                                     "got -1"),
    (dict(flanks="left"), "mesh 'mesh': flanks must be one of both, drive, back, got 'left'"),
])
def test_python_api_refuses_the_same_values(change, message):
    with pytest.raises(ModelError) as info:
        em.load_model(KS_MODEL).with_mesh("mesh", **change)
    assert str(info.value) == message


def test_check_prints_the_remedies(tmp_path):
    text = KS_MODEL.read_text().replace(
        MESH_TAG, f'{MESH_TAG} damping_in_backlash="250" flanks="drive"')
    path = tmp_path / "oil.urdf"
    path.write_text(text)
    described = em.load_model(path).describe()
    assert "damping in the backlash 250 N s/m (oil film while the teeth are apart)" in described
    assert "one flank: contact on the drive flank only" in described


# --- one-flank meshes and the scissor gear ---------------------------------------------
R_B = 0.05                   # base radius of every gear here, m
K_MESH = 1e8                 # N/m
HALF_B = 1e-4                # half backlash, m
K_SCISSOR = 100.0            # N m/rad, the torsional spring between the halves


def scissor_urdf(preload: float, amplitude: float, *, half_flanks: str = "back",
                 frequency: float = 100.0) -> str:
    """A driven crank gear meshing with a scissor gear: the main half 'fip' on its own
    continuous joint, the free half 'fip_half' on a continuous joint on fip's axis (the
    twist between the halves), a preloaded spring on that joint twisting the half onto the
    crank's back flank, and a load T = amplitude cos(2 pi f t) on fip. Lines of action
    "0 1 0": d = r_b (theta_crank + theta_fip) on the main mesh, r_b (theta_crank +
    theta_fip + twist) on the half's, so a positive preload turns the half towards d < 0."""
    def gear(name, izz, teeth=30):
        return f"""
  <link name="{name}">
    <inertial><origin xyz="0 0 0"/><mass value="1"/>
      <inertia ixx="{izz / 2}" iyy="{izz / 2}" izz="{izz}" ixy="0" ixz="0" iyz="0"/></inertial>
    <em:gear teeth="{teeth}" base_radius="{R_B}"/>
  </link>"""
    return f"""<?xml version="1.0"?>
<robot name="scissor_pair" xmlns:em="urn:engine-model:gear-train:1">
  <link name="world"/>{gear("crank", 0.0025)}{gear("fip", 0.0025)}{gear("fip_half", 0.0005)}
  <joint name="crank_rot" type="continuous">
    <parent link="world"/><child link="crank"/><origin xyz="0 0 0"/><axis xyz="0 0 1"/>
  </joint>
  <joint name="fip_rot" type="continuous">
    <parent link="world"/><child link="fip"/><origin xyz="0.1 0 0"/><axis xyz="0 0 1"/>
  </joint>
  <joint name="fip_scissor" type="continuous">
    <parent link="fip"/><child link="fip_half"/><origin xyz="0 0 0.01"/><axis xyz="0 0 1"/>
  </joint>
  <em:mesh name="crank_fip" gear_a="crank" gear_b="fip" stiffness="{K_MESH}" damping="1000"
           backlash="{2 * HALF_B}" line_of_action="0 1 0"/>
  <em:mesh name="crank_fip_half" gear_a="crank" gear_b="fip_half" stiffness="{K_MESH}"
           damping="1000" backlash="{2 * HALF_B}" line_of_action="0 1 0" flanks="{half_flanks}"/>
  <em:spring joint="fip_scissor" stiffness="{K_SCISSOR}" damping="0.01" preload="{preload}"/>
  <em:drive joint="crank_rot" speed="50"/>
  <em:load name="T" joint="fip_rot" mean="0">
    <em:harmonic frequency="{frequency}" amplitude="{amplitude}" phase="0"/>
  </em:load>
  <em:initial joint="fip_rot" velocity="-50"/>
</robot>
"""


def scissor_model(tmp_path, *args, **kwargs):
    path = tmp_path / "scissor.urdf"
    path.write_text(scissor_urdf(*args, **kwargs))
    return em.load_model(path)


def test_scissor_static_preload_gives_equal_and_opposite_tooth_forces(tmp_path):
    """Statically, with no load: fip's balance gives F_main = -F_half, the twist's
    -F_half r_b = T_p + k_s q; the twist closes the backlash and both deflections,
    r_b q = -(2 b + 2 F_main / k). So F_main = (T_p + k_s q) / r_b with
    q = -(2 b + 2 T_p / (k r_b)) / (r_b (1 + 2 k_s / (k r_b^2))): preload / r_b up to the
    spring's k_s q (here k_s 2 b / r_b = 0.4 N m, 2.1 % of T_p). The static solver's
    Newton steps stop below 1e-13 (1 + |x|) (equilibrium.STEP_TOL): 1e-9 is far above."""
    from engine_model.equilibrium import static_equilibrium
    from engine_model.rhs import RightHandSide
    from engine_model.system import build_system
    preload = 20.0
    sys_ = build_system(scissor_model(tmp_path, preload, 0.0))
    phi, state = static_equilibrium(sys_)
    names = list(sys_.mesh_names)
    assert state[names.index("crank_fip")] == 1 and state[names.index("crank_fip_half")] == -1
    x = sys_.initial_state()
    x[:sys_.nv] = phi
    _, F, *_ = RightHandSide(sys_, state).forces(0.0, x)
    f_main, f_half = F[names.index("crank_fip")], F[names.index("crank_fip_half")]
    twist = -(2 * HALF_B + 2 * preload / (K_MESH * R_B)) / (
        R_B * (1 + 2 * K_SCISSOR / (K_MESH * R_B ** 2)))
    expected = (preload + K_SCISSOR * twist) / R_B
    assert f_main == pytest.approx(expected, rel=1e-9)
    assert f_half == pytest.approx(-expected, rel=1e-9)
    assert phi[sys_.joint_names.index("fip_scissor")] == pytest.approx(twist, rel=1e-9)
    assert abs(expected - preload / R_B) == pytest.approx(K_SCISSOR * abs(twist) / R_B)
    assert abs(expected - preload / R_B) < 0.025 * preload / R_B


def impacts_per_mesh(run, t0):
    return {m: int(np.sum(run.contact_events(m).is_impact & (run.contact_events(m).t >= t0)))
            for m in run.mesh_names}


@pytest.mark.parametrize("amplitude, rattles", [(10.0, False), (40.0, True)])
def test_scissor_preload_above_the_load_fluctuation_stops_the_rattle(tmp_path, amplitude,
                                                                      rattles):
    """T_p = 20 N m. A load fluctuating by 10 N m (below T_p) leaves both flanks loaded:
    no contact change after the start; 40 N m (above T_p) reverses the main half's
    tooth force, F_main r_b = T_p + T(t) < 0, and the pair rattles. Quasi-static reading:
    the load's 100 Hz is 1/16 of the mesh's natural frequency sqrt(k / m_e) / 2 pi =
    1.6 kHz, so the dynamic amplification 1 / (1 - (1/16)^2) is 0.4 %."""
    model = scissor_model(tmp_path, 20.0, amplitude)
    run = em.simulate(model, initial="static", t_end=0.05, rtol=1e-9)
    counts = impacts_per_mesh(run, 0.01)
    if rattles:
        assert sum(counts.values()) > 0
    else:
        assert counts == {"crank_fip": 0, "crank_fip_half": 0}
        assert np.all(run.mesh_state("crank_fip_half") == -1)
        assert np.all(run.mesh_state("crank_fip") == 1)


def test_one_flank_mesh_passes_freely_on_the_other_flank(tmp_path):
    """Without preload, a back-flank-only half turned onto the drive side never touches:
    its mesh stays apart (state 0) at d > b where a both-flank mesh would be in contact."""
    from engine_model.system import build_system
    model = scissor_model(tmp_path, -20.0, 0.0)          # the spring turns it the other way
    run = em.simulate(model, t_end=0.01, rtol=1e-9)
    d = run.mesh_deflection("crank_fip_half")
    assert d.max() > 10 * HALF_B
    assert np.all(run.mesh_state("crank_fip_half") == 0)
    sys_ = build_system(model)
    j = list(sys_.mesh_names).index("crank_fip_half")
    assert not sys_.mesh_two_sided[j] and not sys_.mesh_drive_flank[j]


def test_scissor_energy_balance_and_compiled_agrees_with_scipy(tmp_path):
    """Undamped (mesh, spring dampers 0): work = kinetic + potential to 1e-6 of the largest
    work; the compiled loop and the scipy path give the same contact changes."""
    text = scissor_urdf(20.0, 40.0).replace('damping="1000"', 'damping="0"').replace(
        'damping="0.01"', 'damping="0"')
    path = tmp_path / "undamped.urdf"
    path.write_text(text)
    model = em.load_model(path)
    a = em.simulate(model, initial="static", t_end=0.02, rtol=1e-10, backend="scipy")
    err = np.abs(a.energy_balance_error()).max() / np.abs(a.work_in).max()
    assert err <= 1e-6
    assert np.abs(a.dissipated).max() == 0.0
    pytest.importorskip("numba")
    b = em.simulate(model, initial="static", t_end=0.02, rtol=1e-10, backend="compiled")
    assert len(a.event_t) == len(b.event_t) > 0
    np.testing.assert_array_equal(a.event_mesh, b.event_mesh)
    np.testing.assert_array_equal(a.event_after, b.event_after)
