"""The countermeasure study on the reference engine (issue 17): the variants are the
baseline spec plus exactly their remedy, the remedies' numbers follow from the spec and its
tables as docs/countermeasures.md derives them, the study's table carries impulse per mesh
with the intervals of engine_model.confidence, its losses split the run's dissipated energy,
it resumes, and bad options are one line.

The remedies the train spec cannot write yet (scissor, journal) are asserted as pending
while they are; once their keys exist, the same tests check their built models instead.
"""
from __future__ import annotations

import math
import warnings

import numpy as np
import pandas as pd
import pytest
from click.testing import CliRunner

import engine_model as em
from engine_model import countermeasures as cm
from engine_model.absorber import Absorber
from engine_model.cli import main
from engine_model.confidence import difference, interval
from engine_model.countermeasure_study import countermeasure_study
from engine_model.losses import KINDS, dissipation_by_kind
from engine_model.spec.document import read_document
from engine_model.spec.train import read_train
from engine_model.sweep import read_case_meta

from conftest import ROOT, URDF
from test_absorber import rotor_urdf

SPEC = URDF / "timing_train_i6.toml"
PENDING_SCISSOR = cm.pending_reason("scissor")
PENDING_JOURNAL = cm.pending_reason("bushings")


def load(path):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return em.load_model(path)


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    out = tmp_path_factory.mktemp("variants")
    return out, {v.name: v for v in cm.prepare(SPEC, out)}


@pytest.fixture(scope="module")
def baseline(built):
    return load(built[1]["baseline"].urdf)


def mesh_data(model) -> dict:
    return {m.name: (m.gear_a, m.gear_b, m.stiffness, m.damping, m.backlash, m.flanks)
            for m in model.meshes}


def test_baseline_is_the_committed_reference_engine(built):
    """The spec untouched: its URDF is the committed file byte for byte."""
    assert built[1]["baseline"].urdf.read_bytes() == (URDF / "timing_train_i6.urdf").read_bytes()


def test_backlash_variant_differs_by_the_halved_fip_backlash_alone(built, baseline):
    model = load(built[1]["backlash"].urdf)
    a, b = mesh_data(baseline), mesh_data(model)
    assert a.keys() == b.keys()
    # halving is exact in binary (a power of 2), through the writer's shortest repr too
    assert b["idler1_fip"][4] == a["idler1_fip"][4] / 2
    assert b["idler1_fip"][:4] == a["idler1_fip"][:4]
    assert {k: v for k, v in b.items() if k != "idler1_fip"} == \
        {k: v for k, v in a.items() if k != "idler1_fip"}
    assert model.joint_names == baseline.joint_names
    assert len(model.contacts) == len(baseline.contacts)
    assert [(s.joint, s.stiffness) for s in model.springs] == \
        [(s.joint, s.stiffness) for s in baseline.springs]


def test_absorber_variant_adds_its_pendulums_tuned_to_the_fip_valve_order(built, baseline):
    """Four pendulums on the cam gear: n_a = sqrt(R / L) = 1.025 x 12, the FIP's 4 strokes
    per pump turn x 3 pump turns per cam turn (= the 12 valve lobes per cam turn), with
    count m (R + L)^2 = 0.1 of the cam gear's and camshaft's inertia (numbers written here
    from the spec's teeth: crank 45, idler 1 60 + 40, FIP 30, cam 60 (the idlers 2 and 3
    cancel); camshaft 0.012 kg m^2)."""
    model = load(built[1]["absorber"].urdf)
    (absorber,) = model.absorbers
    assert absorber.gear == "cam_gear"
    assert absorber.count == 4
    fip, cam = 45 / 30, 45 / 60 * 40 / 60     # x crank: crank-idler1a-fip; idler1b ... cam
    assert math.isclose(math.sqrt(absorber.pivot_radius / absorber.length),
                        1.025 * 4 * fip / cam, rel_tol=1e-12)
    spec = read_train(read_document(SPEC))
    rotor = spec.gear("cam").inertia + 0.012
    assert math.isclose(absorber.count * absorber.mass * (absorber.pivot_radius
                                                          + absorber.length) ** 2,
                        0.1 * rotor, rel_tol=1e-12)
    # the pivot circle at 0.8 of the root radius (module 3.5 mm, dedendum 1.25 m)
    assert math.isclose(absorber.pivot_radius, 0.8 * (0.0035 * 60 / 2 - 1.25 * 0.0035),
                        rel_tol=1e-12)
    new = set(model.joint_names) - set(baseline.joint_names)
    assert new == set(absorber.joints) and len(new) == 4
    assert set(baseline.joint_names) <= set(model.joint_names)
    # the meshes' damping follows their effective mass 1 / (g M^-1 g), in which a point mass
    # on a free pivot adds nothing: the Schur complement m (R + L)^2 - (m (L^2 + R L))^2 /
    # (m L^2) is 0; so equal to round-off (measured 1 ulp), all else exactly
    a, b = mesh_data(baseline), mesh_data(model)
    assert a.keys() == b.keys()
    for name in a:
        assert b[name][:3] + b[name][4:] == a[name][:3] + a[name][4:]
        assert b[name][3] == pytest.approx(a[name][3], rel=1e-12)
    assert len(model.contacts) == len(baseline.contacts)


def test_scissor_preload_exceeds_the_reverse_fip_torque():
    """The preload is 1.25 x the largest reverse torque on the FIP mesh, computed here from
    the tables with numpy alone: the most negative FIP torque plus J_fip x 1.5 x the largest
    crank acceleration omega d(omega)/d(theta) by central differences on the 1 deg table
    (its error for a harmonic of order k, (k h)^2 / 6, is below 1 % up to k = 13; the
    spline derivative the library uses is exact to its interpolation error)."""
    doc = read_document(SPEC)
    spec = read_train(doc)
    found = cm.reverse_fip_torque(doc, spec)
    bounds = {}
    for rpm in range(600, 2001, 100):
        fip = np.loadtxt(ROOT / "torques" / f"fip_{rpm}.csv", delimiter=",", skiprows=1)
        crank = np.loadtxt(ROOT / "torques" / f"crank_speed_{rpm}.csv", delimiter=",",
                           skiprows=1)
        h = np.radians(crank[1, 0] - crank[0, 0])
        w = crank[:-1, 1]                      # one period, the last row repeats the first
        slope = (np.roll(w, -1) - np.roll(w, 1)) / (2 * h)
        alpha = np.max(np.abs((rpm * np.pi / 30 + w) * slope))
        bounds[rpm] = (-min(fip[:, 1].min(), 0.0), spec.gear("fip").inertia * 1.5 * alpha)
    rpm = max(bounds, key=lambda r: sum(bounds[r]))
    drawn, inertial = bounds[rpm]
    assert found["rpm"] == rpm
    assert found["drawn"] == drawn                          # the same table numbers
    assert math.isclose(found["inertial"], inertial, rel_tol=0.01)
    assert found["strokes_per_rev"] == 4.0
    keys = cm.remedies(doc, spec)["scissor"][1]
    assert keys["preload"] == math.ceil(1.25 * found["torque"])
    assert keys["preload"] > drawn + inertial


def test_no_variant_is_pending(built):
    """Every remedy of the study is expressed by the spec and runs: none is pending."""
    assert not PENDING_SCISSOR and not PENDING_JOURNAL
    assert {name: v.pending for name, v in built[1].items() if v.pending} == {}


def test_scissor_variant_adds_the_half_its_spring_and_one_flank_mesh(built, baseline):
    model = load(built[1]["scissor"].urdf)
    keys = built[1]["scissor"].remedy
    # the FIP's one mesh gets a twin for the free half, on one flank (the main half keeps
    # both: docs/countermeasures.md); every other mesh as it was
    (half,) = [m for m in model.meshes if m.flanks != "both"]
    a, b = mesh_data(baseline), mesh_data(model)
    assert {k: v for k, v in b.items() if k != half.name} == a
    assert {half.gear_a, half.gear_b} & {"idler1a_gear"}
    (twist,) = set(model.joint_names) - set(baseline.joint_names)
    (spring,) = [s for s in model.springs if s.joint == twist]
    assert (abs(spring.preload), spring.stiffness, spring.damping) == (
        keys["preload"], keys["stiffness"], keys["damping"])
    assert len(model.joint_names) == len(baseline.joint_names) + 1


def test_bushings_variant_puts_a_journal_on_each_idler(built, baseline):
    variant = built[1]["bushings"]
    model = load(variant.urdf)
    assert len(model.journals) == 3
    assert sorted(j.clearance for j in model.journals) == [5e-5] * 3
    assert len(model.bearings) == len(baseline.bearings) - 6
    assert mesh_data(model) == mesh_data(baseline)


# --- the loss split -----------------------------------------------------------------------
def damped_rotor(tmp_path, rtol):
    """A rotor with two damped pendulums (c_d = 5e-4 N m s/rad), loaded at order 1.6: the
    pendulums' dampers are its only ones."""
    absorber = Absorber("rotor", 2, 0.444, 0.06, 0.015, 0.0, 5e-4)
    path = tmp_path / "rotor.urdf"
    path.write_text(rotor_urdf(absorber, order=1.6, torque=0.5, phase_deg=0.0, phi0=0.05))
    model = load(path)
    return model, em.simulate(model, 0.5, rtol=rtol)


def test_losses_split_the_run_dissipation_by_element(tmp_path):
    """All of the rotor's dissipation is its absorber's; what the split leaves (``rest``) is
    the quadrature's error. The cubic Hermite rule errs by h^5 p''''/720 per step; the swing
    holds no frequency above the coupled mode's omega = 2.24 W = 224 rad/s, and the damper's
    power p = c v^2 then has |p''''| <= 16 omega^4 mean(p), so |rest| <= (16/720) (omega
    h_max)^4 total over the run (h_max its longest step). At rtol 1e-10 the steps are short
    enough for the bound to be below 1e-3."""
    for rtol in (1e-6, 1e-10):
        model, run = damped_rotor(tmp_path, rtol)
        p = dissipation_by_kind(model, run)
        assert p["total"] > 0
        assert all(p[k] == 0.0 for k in KINDS if k != "absorber_damping")
        assert p["absorber_damping"] + p["rest"] == pytest.approx(p["total"], rel=1e-14)
        bound = 16 / 720 * (224.0 * np.diff(run.t).max()) ** 4
        assert abs(p["rest"]) <= bound * p["total"]
    assert bound < 1e-3


# --- the study on a cheap subset ------------------------------------------------------------
@pytest.fixture(scope="module")
def study(tmp_path_factory):
    out = tmp_path_factory.mktemp("study")
    result = countermeasure_study(SPEC, [1800, 2000], out=out, variants=["backlash"],
                                  cycles=2, settle=1, workers=2, progress=False)
    return out, result


def test_study_table_has_impulse_per_mesh_with_intervals_losses_and_run_time(study):
    out, result = study
    table = result.table
    assert sorted(set(table["variant"])) == ["backlash", "baseline"]
    assert (table["status"] == "ok").all() and len(table) == 4
    meshes = [m.name for m in load(URDF / "timing_train_i6.urdf").meshes]
    for m in meshes + ["total"]:
        for suffix in ("mean", "ci_low", "ci_high"):
            assert f"impulse_{m}_{suffix}" in table
    for kind in KINDS + ("rest", "total"):
        assert f"loss_{kind}" in table
    assert (table["wall_time"] > 0).all()
    for path in ("countermeasures.parquet", "countermeasures.csv", "countermeasures.md",
                 "verdict.txt", "plots/impulse_vs_speed.png", "plots/impulse_per_mesh.png",
                 "plots/losses.png"):
        assert (out / path).is_file()
    pd.testing.assert_frame_equal(pd.read_parquet(out / "countermeasures.parquet"), table)
    # the losses: the parts and the rest add up to each case's dissipated power
    parts = table[[f"loss_{k}" for k in KINDS + ("rest",)]].sum(axis=1)
    np.testing.assert_allclose(parts, table["loss_total"], rtol=1e-12)
    assert (table["loss_mesh_damping"] > 0).all()
    # the split integrates over the samples between the steps: the case files keep them all
    # (a decimated record leaves the quadrature between 2000 samples/s, watts to "rest")
    for file in sorted((out / "runs").glob("*/cases/*.h5")):
        assert em.load_run(file).meta["keep"] == "full"


def test_study_intervals_are_those_of_engine_model_confidence(study):
    """Each row's interval is confidence.interval of the case's per-cycle impulses (read
    back from the case file); a variant's summed total and its difference from the
    baseline are confidence.interval and confidence.difference of the per-cycle totals
    summed over the speeds."""
    out, result = study
    table = result.table
    sums = {}
    for _, row in table.iterrows():
        folder = out / "runs" / row["variant"]
        case = pd.read_parquet(folder / "summary.parquet").set_index("speed_rpm").loc[
            row["speed_rpm"]]
        per_cycle = read_case_meta(folder / case["file"])["metrics"]["per_cycle"]
        for mesh in ("idler1_fip", "total"):
            iv = interval(per_cycle[mesh])
            assert (row[f"impulse_{mesh}_ci_low"], row[f"impulse_{mesh}_ci_high"]) == (
                iv.low, iv.high)
        sums[row["variant"]] = sums.get(row["variant"], 0) + np.array(per_cycle["total"])
    s = result.variants["backlash"]
    iv = interval(sums["backlash"])
    assert (s["total_low"], s["total_high"]) == pytest.approx((iv.low, iv.high), rel=1e-12)
    d, low, high = difference(sums["backlash"], sums["baseline"])
    assert (s["diff_low"], s["diff_high"]) == pytest.approx((low, high), rel=1e-12)


def test_study_resumes_without_computing_again(study, monkeypatch, tmp_path):
    out, result = study
    trace = tmp_path / "trace"
    monkeypatch.setenv("ENGINE_MODEL_SWEEP_TRACE", str(trace))
    again = countermeasure_study(SPEC, [1800, 2000], out=out, variants=["backlash"], cycles=2,
                                 settle=1, workers=2, progress=False)
    assert not trace.exists() or "start" not in trace.read_text()
    pd.testing.assert_frame_equal(again.table, result.table)


@pytest.mark.parametrize("args, message", [
    (["--variants", "scisor"], "unknown variant 'scisor'; choose from baseline, scissor, "
                               "absorber, backlash, bushings"),
    (["--variants", ","], "--variants: give names or 'all'"),
    (["--speeds", "600:abc:100"], "--speeds: expected START:STOP:STEP or a comma list of "
                                  "numbers, got '600:abc:100'"),
    (["--p-seconds", "-1"], "--p-seconds must be > 0 s, got -1.0"),
    (["--cycles", "many"], "--cycles: expected a number of cycles or 'auto', got 'many'"),
    (["--spec", str(URDF / "medium_duty_i4.toml")],
     f"{URDF / 'medium_duty_i4.toml'}: countermeasures: no [[gear]] named 'idler1a' (the "
     f"study's remedies go on the reference engine's fip, cam, idler1_fip, idler1a, idler2, "
     f"idler3)"),
])
def test_bad_options_are_one_line(tmp_path, args, message):
    result = CliRunner().invoke(main, ["countermeasures", *args, "-o", str(tmp_path / "o")])
    assert result.exit_code == 2, result.output
    assert result.stderr == f"engine-model: error: {message}\n"
    assert not (tmp_path / "o").exists()


def test_spec_edits_set_exactly_the_remedy_keys():
    """Each variant's spec, parsed back: the remedy's keys set on its tables, the bushings'
    journal in place of the idlers' bearing keys, every other table as it was."""
    import tomllib
    doc = read_document(SPEC)
    found = cm.remedies(doc, read_train(doc))
    original = tomllib.loads(SPEC.read_text())
    for variant in cm.VARIANTS:
        text = cm.edited_text(doc, SPEC.read_text(), cm.edits(variant, found[variant]))
        data = tomllib.loads(text)
        assert data.keys() == original.keys()
        for kind in ("gear", "mesh"):
            for new, old in zip(data[kind], original[kind], strict=True):
                expected = dict(old)
                if variant == "bushings" and old.get("name") in cm.IDLERS:
                    for key in ("bearing_stiffness", "bearing_damping_ratio"):
                        del expected[key]
                    expected["journal"] = found["bushings"][1][old["name"]]
                elif variant in ("scissor", "absorber") and old.get("name") == found[variant][0][1]:
                    expected[variant] = found[variant][1]
                elif variant == "backlash" and old.get("name") == cm.FIP_MESH:
                    expected["backlash"] = found["backlash"][1]["backlash"]
                assert new == expected
        assert {k: v for k, v in data.items() if k not in ("gear", "mesh")} == \
            {k: v for k, v in original.items() if k not in ("gear", "mesh")}
