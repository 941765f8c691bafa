"""The FIP phasing study (issue 5): speeds x phases through the sweep, charts, verdict."""
from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from click.testing import CliRunner

from engine_model.cli import main

NS = 'xmlns:em="urn:engine-model:gear-train:1"'


def engine_pair(tree):
    """A crank gear driven at speed_rpm with a 3rd-order speed fluctuation, meshing with a
    pump gear whose load 'fip' (period 90 deg of its gear) comes from a table per speed: the
    FIP phase moves the pump's pulses against the crank's fluctuation."""
    for rpm, amplitude in ((1200, 30.0), (1800, 45.0)):
        angle = np.arange(0, 90.5, 1.0)
        torque = 10 + amplitude * np.maximum(np.sin(np.radians(angle) * 4), 0) ** 3 - 5
        torque[-1] = torque[0]
        (tree.root / "torques" / f"fip_{rpm}.csv").write_text(
            "angle_deg,torque_Nm\n" + "".join(f"{a:g},{float(t)!r}\n" for a, t in zip(angle, torque)))
        crank = np.arange(0, 720.5, 2.0)
        speed = 0.02 * rpm * np.pi / 30 * np.sin(3 * np.radians(crank))
        speed[-1] = speed[0]
        (tree.root / "torques" / f"crank_speed_{rpm}.csv").write_text(
            "angle_deg,speed_rad_s\n" + "".join(f"{a:g},{float(v)!r}\n" for a, v in zip(crank, speed)))
    r_crank, r_fip = 0.077715, 0.10362      # the FIP turns at 3/4 crank speed: its four
    gears = ""                              # pulses per turn are the crank's 3rd order
    for name, x, m, izz, rb, z in (("crank_gear", 0.0, 3.0, 0.02, r_crank, 45),
                                   ("fip_gear", r_crank + r_fip, 1.5, 0.004, r_fip, 60)):
        gears += f"""
  <link name="{name}_c"/>
  <link name="{name}"><inertial><mass value="{m}"/>
    <inertia ixx="{izz / 2}" iyy="{izz / 2}" izz="{izz}" ixy="0" ixz="0" iyz="0"/></inertial>
    <em:gear teeth="{z}" base_radius="{rb}"/></link>
  <joint name="{name.split('_')[0]}_y" type="prismatic"><parent link="world"/><child link="{name}_c"/>
    <origin xyz="{x!r} 0 0"/><axis xyz="0 1 0"/><limit lower="-1" upper="1" effort="1" velocity="1"/>
    <em:bearing stiffness="5e6" damping="500"/></joint>
  <joint name="{name.split('_')[0]}_rot" type="continuous"><parent link="{name}_c"/>
    <child link="{name}"/><axis xyz="0 0 1"/></joint>"""
    text = f"""<?xml version="1.0"?>
<robot name="engine_pair" {NS}>
  <link name="world"/>{gears}
  <em:mesh name="crank_fip" gear_a="crank_gear" gear_b="fip_gear" stiffness="1.24e8"
           damping="1485" backlash="150e-6" line_of_action="0 1 0"/>
  <em:drive joint="crank_rot" speed_rpm="1200" file="../torques/crank_speed_{{rpm}}.csv"/>
  <em:load name="fip" joint="fip_rot" file="../torques/fip_{{rpm}}.csv" scale="1"/>
  <em:initial joint="crank_rot" velocity="125.66370614359172"/>
  <em:initial joint="fip_rot" velocity="{-125.66370614359172 * r_crank / r_fip!r}"/>
</robot>
"""
    return tree.write("engine_pair.urdf", text)


@pytest.fixture(scope="module")
def study_dir(tmp_path_factory):
    from conftest import ModelTree
    tree = ModelTree(tmp_path_factory.mktemp("study"))
    model = engine_pair(tree)
    out = tree.root / "study"
    result = CliRunner().invoke(main, ["study", "fip-phasing", str(model), "--speeds",
                                       "1200:1800:600", "--phases", "0:60:30", "-o", str(out),
                                       "--workers", "2", "--no-progress"])
    assert result.exit_code == 0, result.output + (result.stderr or "")
    return out, result.stdout


def test_study_ranks_phases_by_impulse_summed_over_speeds(study_dir):
    out, text = study_dir
    df = pd.read_csv(out / "summary.csv")
    assert len(df) == 6 and (df["status"] == "ok").all()
    assert sorted(df["speed_rpm"].unique()) == [1200, 1800]
    sums = df.groupby("phase_fip")["impulse_total"].sum()
    best, worst = sums.idxmin(), sums.idxmax()
    assert f"best phases: {best:g} deg; worst: {worst:g} deg" in text
    spread = sums.max() / sums.min()
    assert f"the worst phase has {spread:.3g} times the impact impulse of the best" in text
    assert (out / "verdict.txt").read_text() in text + "\n" or text.startswith(
        (out / "verdict.txt").read_text()[:40])


def test_study_phases_change_the_rattle(study_dir):
    out, _ = study_dir
    df = pd.read_csv(out / "summary.csv")
    per_speed = df.pivot(index="speed_rpm", columns="phase_fip", values="impulse_total")
    assert (per_speed.max(axis=1) > 1.2 * per_speed.min(axis=1)).all()
    assert (df["impacts_crank_fip"] > 0).any()


def test_study_writes_its_charts(study_dir):
    out, _ = study_dir
    for name in ("impulse_per_speed.png", "impulse_vs_phase.png", "impulse_speed_phase.png"):
        assert (out / "plots" / name).stat().st_size > 10_000


def test_study_resumes_without_recomputing(study_dir):
    out, _ = study_dir
    before = {p.name: p.read_bytes() for p in (out / "cases").glob("*.h5")}
    model = out.parent / "urdf" / "engine_pair.urdf"
    result = CliRunner().invoke(main, ["study", "fip-phasing", str(model), "--speeds",
                                       "1200:1800:600", "--phases", "0:60:30", "-o", str(out),
                                       "--no-progress"])
    assert result.exit_code == 0
    after = {p.name: p.read_bytes() for p in (out / "cases").glob("*.h5")}
    assert before == after and len(after) == 6


# --- confidence in the verdict (issue 16) ----------------------------------------------------
def test_verdict_says_which_phases_cannot_be_told_apart():
    """Constructed per-cycle samples: phase 12 is 0.2 % louder than phase 0 with 5 % cycle
    scatter (Welch's 95 % interval of the difference, about +-0.07, contains 0: cannot be
    told apart); phase 24 is 50 % louder (told apart). Values from an alternating pattern,
    so no random draw decides the outcome."""
    from engine_model.confidence import difference
    from engine_model.study import confidence_lines
    base = 1.0 + 0.05 * np.array([1, -1, 0.5, -0.5, 0.8, -0.8, 0.2, -0.2])
    samples = {0.0: base, 12.0: base[::-1] * 1.002, 24.0: base * 1.5}
    _, low, high = difference(samples[12.0], samples[0.0])
    assert low < 0 < high
    assert difference(samples[24.0], samples[0.0])[1] > 0
    ranked, lines = confidence_lines(samples)
    assert [r.label for r in ranked] == [0.0, 12.0, 24.0]
    assert [r.distinct_from_best for r in ranked] == [False, False, True]
    assert ("at 95 % confidence the phases 0, 12 deg cannot be told apart (Welch's interval "
            "of their difference from the best contains 0)") in lines
    assert "told apart from the best (louder): 24 deg" in lines
    assert lines[2].split()[:2] == ["12", "deg"] and lines[2].endswith(
        "cannot be told apart from the best")
    _, single = confidence_lines({0.0: np.array([1.0]), 12.0: np.array([2.0])})
    assert single[0].startswith("confidence: one measured cycle per case gives no interval")


def test_study_with_measured_cycles_ranks_with_intervals(tmp_path):
    """Three measured cycles per case: the verdict's ranking is confidence.rank of the
    per-cycle totals summed over the speeds, as the summary stores them."""
    from conftest import ModelTree
    from engine_model.confidence import rank
    from engine_model.study import cycle_samples
    tree = ModelTree(tmp_path)
    model = engine_pair(tree)
    out = tmp_path / "study3"
    result = CliRunner().invoke(main, ["study", "fip-phasing", str(model), "--speeds",
                                       "1200", "--phases", "0:60:30", "--cycles", "3",
                                       "-o", str(out), "--workers", "1", "--no-progress"])
    assert result.exit_code == 0, result.output + (result.stderr or "")
    df = pd.read_csv(out / "summary.csv")
    assert (df["cycles"] == 3).all()
    samples = cycle_samples(df, "phase_fip")
    for r in rank(samples):
        assert (f"  {r.label:6g} deg  {r.interval.mean:10.5g} +- {r.interval.half_width:.3g} "
                f"(n = 3)") in result.stdout
    assert "ranking with 95 % intervals" in result.stdout
    assert (out / "plots" / "impulse_vs_phase.png").stat().st_size > 10_000


def test_tolerance_study_gives_the_share_of_builds_best(tmp_path):
    """Backlash scattered as normal(150 um, 10 um), 3 builds from seed 5: the verdict gives,
    for each phase, the share of builds whose speed-summed impulse is the lowest, as
    confidence.share_best computes it from the summary; the same seed gives the same ids."""
    from conftest import ModelTree
    from engine_model.confidence import share_best
    tree = ModelTree(tmp_path)
    model = engine_pair(tree)
    args = ["study", "fip-phasing", str(model), "--speeds", "1200", "--phases", "0:60:30",
            "--vary", "crank_fip.backlash=normal(150e-6,10e-6)", "--samples", "3", "--seed",
            "5", "--workers", "1", "--no-progress"]
    result = CliRunner().invoke(main, args + ["-o", str(tmp_path / "tol")])
    assert result.exit_code == 0, result.output + (result.stderr or "")
    # the parquet summary keeps the doubles exactly (a CSV reader need not round-trip them:
    # pandas 2.2's default C parser does not)
    df = pd.read_parquet(tmp_path / "tol" / "summary.parquet")
    assert len(df) == 9 and sorted(df["build"].unique()) == [0, 1, 2]
    draws = np.random.default_rng(5).normal(150e-6, 10e-6, 3)
    for build, value in enumerate(draws):
        assert (df[df["build"] == build]["vary_crank_fip.backlash"] == value).all()
    builds = [g.groupby("phase_fip")["impulse_total"].sum().to_dict()
              for _, g in df.groupby("build")]
    shares = share_best(builds)
    assert "tolerance study: 3 sampled builds (crank_fip.backlash)" in result.stdout
    for phase, share in shares.items():
        assert f"  {phase:6g} deg  {share:6.1%}" in result.stdout
    again = CliRunner().invoke(main, args + ["-o", str(tmp_path / "tol2")])
    assert again.exit_code == 0
    assert list(pd.read_parquet(tmp_path / "tol2" / "summary.parquet")["case_id"]) == \
        list(df["case_id"])
