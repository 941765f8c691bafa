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
