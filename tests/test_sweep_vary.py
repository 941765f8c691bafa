"""Sweeps over any parameter (--vary NAME.ATTR=SPEC), Monte-Carlo builds from a seed, the
per-cycle statistics of every case and the --cycles auto stopping rule (issue 16)."""
from __future__ import annotations

import re

import numpy as np
import pytest
from click.testing import CliRunner

import engine_model as em
from engine_model.cli import main
from engine_model.confidence import MIN_CYCLES, enough_cycles, interval
from engine_model.errors import ModelError
from engine_model.sweep import plan_sweep, sweep
from engine_model.sweep.plan import SweepError, parse_vary_option
from engine_model.sweep.variants import VaryError, vary_model

from conftest import ROOT, URDF
from test_study import engine_pair

PAIR = URDF / "gear_pair_backlash.urdf"
IDLER = URDF / "idler_6dof.urdf"


def identical_runs(a, b) -> None:
    """Bit for bit: same samples, states, forces and contact changes."""
    for name in ("t", "positions", "velocities", "forces", "states", "event_t",
                 "event_mesh", "event_before", "event_after"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)


# --- the description's variants check as the reader does ------------------------------------
@pytest.mark.parametrize("attribute, old, new, call", [
    ("bearing", 'stiffness="5e+06" damping="500"/>', 'stiffness="-1" damping="500"/>',
     lambda m: m.with_bearing("gear1_y", stiffness=-1.0)),
    ("bearing", 'stiffness="5e+06" damping="500"/>', 'stiffness="5e+06" damping="-2"/>',
     lambda m: m.with_bearing("gear1_y", damping=-2.0)),
    ("link", 'izz="0.0009"', 'izz="-0.5"', lambda m: m.with_link("gear1", izz=-0.5)),
    ("link", '<mass value="0.75"/>', '<mass value="0"/>',
     lambda m: m.with_link("gear1", mass=0.0)),
    ("mesh", 'backlash="0.00015"', 'backlash="-1e-05"',
     lambda m: m.with_mesh("mesh", backlash=-1e-5)),
])
def test_variants_refuse_what_the_file_refuses(tree, attribute, old, new, call):
    text = PAIR.read_text()
    assert old in text, old
    bad = tree.write("bad.urdf", text.replace(old, new, 1))
    with pytest.raises(ModelError) as from_file:
        em.load_model(bad)
    with pytest.raises(ModelError) as from_api:
        call(em.load_model(PAIR))
    assert from_api.value.detail == from_file.value.detail


def test_variants_name_lookups():
    model = em.load_model(PAIR)
    with pytest.raises(em.errors.NameLookupError, match="no bearing named 'gear1_rot'; valid "
                       "bearings: gear1_y, gear2_y"):
        model.with_bearing("gear1_rot", stiffness=1e6)
    with pytest.raises(ModelError, match=r"^load 'T1': unknown attribute 'scal'; did you mean "
                                         r"'scale'\?$"):
        model.with_load("T1", scal=2.0)
    with pytest.raises(ModelError, match="^load 'T1': file cannot be changed here"):
        model.with_load("T1", file="x.csv")


# --- a varied attribute gives the run of a file with that value --------------------------
def test_varied_attributes_equal_a_model_file_with_those_values(tree):
    """Mesh backlash, a bearing's stiffness, a load's scale and a link's izz through
    vary_model: the same run as the model file written with those values, bit for bit (the
    same description reaches the same arrays; no tolerance is involved)."""
    text = PAIR.read_text()
    for old in ('backlash="0.00015"', 'izz="0.022"', 'scale="1"'):
        assert old in text, old
    edited = (text.replace('backlash="0.00015"', 'backlash="6e-05"')
              .replace('izz="0.022"', 'izz="0.0187"')
              .replace('scale="1"', 'scale="1.3"'))
    head, tail = edited.split('<joint name="gear2_y"', 1)
    tail = tail.replace('stiffness="5e+06"', 'stiffness="2.5e+06"', 1)
    variant_file = tree.write("variant.urdf", head + '<joint name="gear2_y"' + tail)
    varied = vary_model(em.load_model(PAIR), (("mesh.backlash", 6e-5), ("gear2.izz", 0.0187),
                                              ("T1.scale", 1.3), ("gear2_y.stiffness", 2.5e6)))
    from_file = em.load_model(variant_file)
    assert varied.mesh("mesh").backlash == 6e-5 and varied.bearings[1].stiffness == 2.5e6
    a = em.simulate(varied, 0.02, backend="scipy")
    b = em.simulate(from_file, 0.02, backend="scipy")
    assert a.stats["contact_changes"] > 0       # the variant rattles: events are compared
    identical_runs(a, b)
    base = em.simulate(em.load_model(PAIR), 0.02, backend="scipy")
    assert not np.array_equal(base.velocities[-1], a.velocities[-1])   # the change mattered


def test_link_inertia_rederives_ratio_damping(tmp_path):
    """The reference engine's meshes take their damping from a damping ratio and the
    effective mass: a varied izz derives both again as the reader does (bit for bit)."""
    import shutil
    text = (URDF / "timing_train_i6.urdf").read_text()
    links = re.findall(r'<link name="([^"]+)">\s*<inertial>.*?izz="([^"]+)"', text, re.S)
    name, izz = next((n, v) for n, v in links if "idler" in n)
    new = float(izz) * 0.8
    root = tmp_path / "tree"
    shutil.copytree(ROOT / "urdf", root / "urdf")
    shutil.copytree(ROOT / "torques", root / "torques")
    (root / ".engine-model-root").touch()
    block = re.search(rf'<link name="{name}">.*?</link>', text, re.S).group(0)
    (root / "urdf" / "variant.urdf").write_text(text.replace(
        block, block.replace(f'izz="{izz}"', f'izz="{new!r}"')))
    varied = vary_model(em.load_model(URDF / "timing_train_i6.urdf"), ((f"{name}.izz", new),))
    from_file = em.load_model(root / "urdf" / "variant.urdf")
    base = em.load_model(URDF / "timing_train_i6.urdf")
    changed = 0
    for m_var, m_file, m_base in zip(varied.meshes, from_file.meshes, base.meshes):
        assert m_var.damping == m_file.damping and m_var.effective_mass == m_file.effective_mass
        changed += m_var.damping != m_base.damping
    assert changed >= 1     # the idler's meshes feel its inertia


# --- grids, builds and ids ---------------------------------------------------------------
def test_samples_are_reproducible_from_their_seed():
    spec = {"mesh1.backlash": "normal(120e-6,10e-6)", "T3.scale": "uniform(0.9,1.1)",
            "mesh2.stiffness": [3e8, 3.5e8]}
    a = plan_sweep(IDLER, t_end=0.01, vary=spec, samples=4, seed=11)
    b = plan_sweep(IDLER, t_end=0.01, vary=spec, samples=4, seed=11)
    c = plan_sweep(IDLER, t_end=0.01, vary=spec, samples=4, seed=12)
    assert [x.case_id for x in a.cases] == [x.case_id for x in b.cases]
    assert [x.vary for x in a.cases] == [x.vary for x in b.cases]
    assert not set(x.case_id for x in a.cases) & set(x.case_id for x in c.cases)
    rng = np.random.default_rng(11)     # the draws, in the order the parameters are given
    backlash, scale = rng.normal(120e-6, 10e-6, 4), rng.uniform(0.9, 1.1, 4)
    assert len(a.cases) == 8            # 4 builds x 2 stiffnesses (full factorial)
    for case in a.cases:
        values = dict(case.vary)
        assert values["mesh1.backlash"] == backlash[case.build]
        assert values["T3.scale"] == scale[case.build]
    assert a.manifest()["grid"]["vary"]["mesh1.backlash"] == "normal(0.00012,1e-05)"


def test_case_ids_of_unvaried_sweeps_are_unchanged():
    """No vary key in the id without --vary: the ids of sweeps made before stay, so they
    resume."""
    plain = plan_sweep(IDLER, phases={"T1": [0.0]}, t_end=0.01).cases[0]
    varied = plan_sweep(IDLER, phases={"T1": [0.0]}, t_end=0.01,
                        vary={"mesh1.backlash": [1e-4]}).cases[0]
    assert plain.case_id != varied.case_id
    from engine_model.sweep import case_id
    from engine_model.sweep.plan import solver_settings
    from engine_model import __version__
    assert plain.case_id == case_id(em.load_model(IDLER).sha256, plain.files, plain.phases,
                                    None, 0.01, solver_settings(None), __version__, 0.005)


BAD = [
    ("mesh.backlash=1e-4", "engine-model: error: --vary mesh.backlash: no mesh, bearing joint, "
     "load or link named 'mesh'; did you mean 'mesh2'?"),
    ("mesh1.backlas=1e-4", "engine-model: error: --vary mesh1.backlas: mesh 'mesh1': unknown "
     "attribute 'backlas'; did you mean 'backlash'? (variable: backlash, stiffness, damping, "
     "damping_ratio)"),
    ("gear1_y.mass=1", "engine-model: error: --vary gear1_y.mass: bearing on joint 'gear1_y': "
     "unknown attribute 'mass' (variable: stiffness, damping)"),
    ("mesh1.backlash=normal(1e-4)", "engine-model: error: --vary mesh1.backlash: expected "
     "normal(MEAN,SD) or uniform(LO,HI) with finite numbers, got 'normal(1e-4)'"),
    ("mesh1.backlash=uniform(2,1)", "engine-model: error: --vary mesh1.backlash: "
     "uniform(LO,HI) needs HI > LO, got 'uniform(2,1)'"),
    ("mesh1.backlash=1e-4;2e-4", "engine-model: error: --vary mesh1.backlash: expected "
     "START:STOP:STEP, a,b,c, normal(MEAN,SD) or uniform(LO,HI), got '1e-4;2e-4'"),
    ("mesh1.backlash=-1e-5,1e-4", f"engine-model: error: {IDLER}: mesh 'mesh1': backlash must "
     f"be >= 0 m, got -1e-05: refused in --vary mesh1.backlash=-1e-05"),
]


@pytest.mark.parametrize("spec, message", BAD)
def test_bad_vary_gets_one_line(tmp_path, spec, message):
    result = CliRunner().invoke(main, ["sweep", str(IDLER), "--vary", spec, "--t-end", "0.01",
                                       "-o", str(tmp_path / "out")])
    assert result.exit_code == 2, result.output
    assert result.stderr.strip() == message
    assert not (tmp_path / "out").exists()       # refused before anything was written


def test_negative_sample_refused_with_the_loaders_message(tmp_path):
    """A normal distribution of backlash 10 +- 10 um draws negative backlash in about 16 %
    of builds; the first one (build and value from default_rng(3)) is refused."""
    draws = np.random.default_rng(3).normal(10e-6, 10e-6, 20)
    first = int(np.flatnonzero(draws < 0)[0])
    result = CliRunner().invoke(main, ["sweep", str(IDLER), "--vary",
                                       "mesh1.backlash=normal(10e-6,10e-6)", "--samples", "20",
                                       "--seed", "3", "--t-end", "0.01", "-o",
                                       str(tmp_path / "out")])
    assert result.exit_code == 2
    assert result.stderr.strip() == (
        f"engine-model: error: {IDLER}: mesh 'mesh1': backlash must be >= 0 m, got "
        f"{draws[first]:g}: refused in --vary mesh1.backlash={draws[first]:.6g} (build "
        f"{first} of --samples 20)")
    with pytest.raises(SweepError, match="a distribution needs --samples N"):
        plan_sweep(IDLER, t_end=0.01, vary={"mesh1.backlash": "normal(1e-4,1e-5)"})
    with pytest.raises(SweepError, match="--samples needs --seed S"):
        plan_sweep(IDLER, t_end=0.01, vary={"mesh1.backlash": "normal(1e-4,1e-5)"}, samples=2)
    with pytest.raises(SweepError, match="also given by --phase"):
        plan_sweep(IDLER, {"T1": [0]}, t_end=0.01, vary={"T1.phase": [10.0]})


# --- per-cycle statistics and --cycles auto -----------------------------------------------
def test_sweep_stores_the_varied_columns_and_cycle_statistics(tmp_path):
    """One column per varied parameter; a t_end sweep's window is one cycle (mean = the
    window's impulse, no interval); the case equals the model file with that value."""
    df = sweep(PAIR, vary={"mesh.backlash": [6e-5]}, t_end=0.02, window=(0.0, 0.02),
               out=tmp_path / "s", workers=1, solver=dict(backend="scipy"))
    row = df.iloc[0]
    assert row["status"] == "ok" and row["vary_mesh.backlash"] == 6e-5
    assert row["cycles"] == 1 and row["impulse_total_mean"] == row["impulse_total"]
    assert np.isnan(row["impulse_total_ci_low"])
    direct = em.simulate(em.load_model(PAIR).with_mesh("mesh", backlash=6e-5), 0.02,
                         backend="scipy")
    assert direct.stats["contact_changes"] > 0
    assert row["impulse_total"] == em.impact_impulse(direct, window=(0.0, 0.02)).values["total"]


def test_continuing_a_run_starts_from_its_final_state(tree):
    """simulate(..., t_start=t1, initial=run) starts where the run ended: positions to the
    round-off of q0 + omega t (rad, |q| ~ 10 rad: 1e-14 relative), velocities exactly."""
    model = em.load_model(PAIR)
    first = em.simulate(model, 0.01, backend="scipy")
    t1 = float(first.t[-1])
    second = em.simulate(model, 0.02, t_start=t1, initial=first, backend="scipy")
    assert second.t[0] == t1
    np.testing.assert_allclose(second.positions[0], first.positions[-1], rtol=0,
                               atol=1e-13 * max(1.0, np.abs(first.positions[-1]).max()))
    np.testing.assert_array_equal(second.velocities[0], first.velocities[-1])
    with pytest.raises(em.errors.EngineModelError, match="a Run continues only the same model"):
        em.simulate(model, 0.03, t_start=0.015, initial=first)


def test_cycles_auto_stops_by_its_rule(tree, tmp_path):
    """The two-gear engine at 1800 rpm without settling: its start-up transient decays over
    the first cycles, so the interval narrows cycle by cycle (measured: relative half width
    0.030 after 3 cycles, 0.016 after 4; periodic from then on). With --ci 0.02 the rule
    stops at a count where enough_cycles holds and did not hold one cycle before. Phase 30
    (0.25 relative at 3 cycles, still above 0.02 at 8) runs to --max-cycles. The summary's
    interval is confidence.interval of the stored cycles; the first MIN_CYCLES cycles are a
    fixed 3-cycle run's, bit for bit (the same single simulation), and the cycle added by
    continuing from the final state is the 4-cycle run's 4th to 1e-3 (the restart begins a
    new step-size sequence: states differ by about rtol = 1e-6, the periodic cycle's
    impulse by far less than 0.1 %)."""
    model = engine_pair(tree)
    args = dict(phases={"fip": [0.0, 30.0]}, speeds=[1800.0], settle=0, workers=1)
    auto = sweep(model, cycles="auto", ci=0.02, max_cycles=8, out=tmp_path / "auto", **args)
    fixed3 = sweep(model, cycles=3, out=tmp_path / "fixed3", **args)
    fixed4 = sweep(model, cycles=4, out=tmp_path / "fixed4", **args)
    assert (auto["status"] == "ok").all()
    stopped = []
    for i, row in auto.iterrows():
        values = [float(v) for v in row["impulse_total_cycles"].split(";")]
        n = row["cycles"]
        assert n == len(values) and MIN_CYCLES <= n <= 8
        assert enough_cycles(values, 0.02, 8)
        if n > MIN_CYCLES:
            assert n == 8 or not enough_cycles(values[:-1], 0.02, 8)
        stopped.append(n)
        iv = interval(values)
        assert (row["impulse_total_mean"], row["impulse_total_ci_low"],
                row["impulse_total_ci_high"]) == (iv.mean, iv.low, iv.high)
        assert values[:3] == [float(v) for v in fixed3.loc[i, "impulse_total_cycles"].split(";")]
        fourth = float(fixed4.loc[i, "impulse_total_cycles"].split(";")[3])
        assert values[3] == pytest.approx(fourth, rel=1e-3)
        cycle = 4 * np.pi / (1800 * np.pi / 30)
        assert row["window_end"] == pytest.approx(n * cycle, rel=1e-12)
    assert MIN_CYCLES < stopped[0] < 8 and stopped[1] == 8   # both branches of the rule


def test_vary_option_parsing():
    assert parse_vary_option("fip_mesh.backlash=60e-6:120e-6:30e-6") == (
        "fip_mesh.backlash", [6e-5, 9e-5, 1.2e-4])
    key, dist = parse_vary_option("idler_x.stiffness = normal(5e6, 5e5)")
    assert key == "idler_x.stiffness" and (dist.kind, dist.a, dist.b) == ("normal", 5e6, 5e5)
    with pytest.raises(VaryError, match="expected NAME.ATTR=SPEC"):
        vary_model(em.load_model(IDLER), (("backlash", 1e-4),))
