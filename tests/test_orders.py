"""Order analysis (issue 16) against signals whose orders and amplitudes are known.

1. Synthetic: a reference shaft whose speed itself fluctuates (so time and angle differ) and a
   signal made of two orders, sampled at irregular times: the spectrum reads each amplitude.
   Margin 1e-3 relative: the resampling error of a cubic Hermite spline is O(h^4 y'''') with
   h = one sample's angle step (here <= 2 pi / 2000 rad at order <= 12: (12 h)^4 / 384 ~ 3e-8),
   far below it; the margin is what the issue's 1 % asks, tightened 10x since nothing else
   enters.
2. Physical: a driven linear gear pair loaded by a single order of the driven gear's angle.
   The steady response is the linear frequency response (K - w^2 M + i w C)^-1 f at w = order
   x speed, with M, K, C from engine_model.analytic.linear_matrices; the spectrum of the
   simulated speed and mesh force must read its amplitude to 1 % (the issue's figure): the run
   is integrated at rtol 1e-8 and analysed after the transients (time constants < 5 ms) die out.
"""
from __future__ import annotations

import math
from pathlib import Path
from dataclasses import dataclass

import numpy as np
import pytest

import engine_model as em
from engine_model.analytic import linear_matrices
from engine_model.orders import OrderError, order_map, order_spectrum
from engine_model.results import save_run
from engine_model.system import build_system


@dataclass
class FakeRun:
    t: np.ndarray
    theta: np.ndarray
    omega: np.ndarray
    alpha: np.ndarray
    y: np.ndarray
    joint_names: tuple = ("ref",)
    joint_units: tuple = ("rad",)

    def q(self, name):
        return self.theta

    def v(self, name):
        return self.omega

    def a(self, name):
        return self.alpha

    def mesh_force(self, name):
        return self.y


def synthetic(rng, revs=12.0, w0=100.0, n=60000):
    t = np.sort(rng.uniform(0, revs * 2 * np.pi / w0, n))
    t[0], t[-1] = 0.0, revs * 2 * np.pi / w0
    eps, f = 0.05 * w0, 3.0 * w0 / (2 * np.pi)        # the speed fluctuates by 5 %
    theta = w0 * t + eps / (2 * np.pi * f) * np.sin(2 * np.pi * f * t)
    omega = w0 + eps * np.cos(2 * np.pi * f * t)
    alpha = -eps * 2 * np.pi * f * np.sin(2 * np.pi * f * t)
    return t, theta, omega, alpha


def test_two_orders_read_their_amplitudes_over_a_fluctuating_shaft():
    rng = np.random.default_rng(3)
    t, theta, omega, alpha = synthetic(rng)
    y = 7.0 + 2.5 * np.cos(5 * theta + 0.4) + 0.8 * np.cos(12 * theta - 1.0)
    run = FakeRun(t, theta, omega, alpha, y)
    s = order_spectrum(run, "mesh_force", "m", "ref", per_rev=256)
    assert s.revolutions == 12
    assert s.amplitude_at(0) == pytest.approx(7.0, rel=1e-3)
    assert s.amplitude_at(5) == pytest.approx(2.5, rel=1e-3)
    assert s.amplitude_at(12) == pytest.approx(0.8, rel=1e-3)
    assert s.peak() == (5.0, pytest.approx(2.5, rel=1e-3))
    peaks = {0, 60, 144}                             # orders 0, 5, 12 at 12 revolutions
    neighbours = {1, 59, 61, 143, 145}               # the Hann window's one-bin leakage
    assert np.max(np.delete(s.amplitude, sorted(peaks | neighbours))) < 1e-3
    # next to a peak the Hann window reads half its amplitude (the mean, doubled as one-sided
    # bins are, reads fully at the first bin): 2.5/2 beside order 5
    assert np.max(np.delete(s.amplitude, sorted(peaks | {1}))) <= 1.25 * (1 + 1e-3)
    assert s.amplitude[1] == pytest.approx(7.0, rel=1e-3)


def test_an_order_map_follows_a_run_up():
    """A run-up from 50 to 150 rad/s: each block's speed is its mean speed, and a fixed order
    stays at its order while its frequency sweeps."""
    t = np.linspace(0, 4.0, 200001)
    a = 25.0                                          # rad/s^2
    theta = 50 * t + 0.5 * a * t ** 2
    omega = 50 + a * t
    y = 3.0 * np.cos(4 * theta)
    run = FakeRun(t, theta, omega, np.full_like(t, a), y)
    m = order_map(run, "mesh_force", "m", "ref", block_revolutions=8)
    assert np.all(np.diff(m.speed_rpm) > 0)
    assert m.speed_rpm[0] > 50 * 60 / (2 * np.pi) and m.speed_rpm[-1] < 150 * 60 / (2 * np.pi)
    k = int(np.argmin(np.abs(m.orders - 4)))
    np.testing.assert_allclose(m.amplitude[:, k], 3.0, rtol=1e-3)


def test_too_short_or_wrong_references_are_refused():
    t = np.linspace(0, 0.01, 100)
    run = FakeRun(t, 10 * t, np.full_like(t, 10.0), np.zeros_like(t), t)
    with pytest.raises(OrderError, match=r"holds 0.0159 revolutions of 'ref'; an order "
                                         r"spectrum needs at least 1"):
        order_spectrum(run, "mesh_force", "m", "ref")
    with pytest.raises(OrderError, match="unknown signal kind 'force'; choose one of "
                                         "mesh_force, dte, speed"):
        order_spectrum(run, "force", "m", "ref")


NS = 'xmlns:em="urn:engine-model:gear-train:1"'


def driven_pair(tree, order=3.0, amplitude=5.0):
    lim = '<limit lower="-1" upper="1" effort="1" velocity="1"/>'
    parts = [f'<?xml version="1.0"?>\n<robot name="pair" {NS}>', '<link name="world"/>']
    for name, y, m, j, r in (("g1", 0.0, 0.75, 0.0009, 0.05181),
                             ("g2", 0.15543, 3.5, 0.022, 0.10362)):
        parts += [
            f'<link name="{name}_c"/><link name="{name}"><inertial><mass value="{m}"/>'
            f'<inertia ixx="{j / 2}" iyy="{j / 2}" izz="{j}" ixy="0" ixz="0" iyz="0"/>'
            f'</inertial><em:gear teeth="30" base_radius="{r}"/></link>',
            f'<joint name="{name}_y" type="prismatic"><parent link="world"/><child '
            f'link="{name}_c"/><origin xyz="{y} 0 0"/><axis xyz="0 1 0"/>{lim}'
            f'<em:bearing stiffness="5e6" damping="500"/></joint>',
            f'<joint name="{name}_rot" type="continuous"><parent link="{name}_c"/><child '
            f'link="{name}"/><axis xyz="0 0 1"/></joint>']
    parts += ['<em:mesh name="mesh" gear_a="g1" gear_b="g2" stiffness="124091320" '
              'damping="1485" backlash="0" line_of_action="0 1 0"/>',
              f'<em:load name="T2" joint="g2_rot" mean="26.72"><em:harmonic order="{order}" '
              f'amplitude="{amplitude}" phase="0"/></em:load>',
              '<em:drive joint="g1_rot" speed="-125.664"/>',
              '<em:initial joint="g1_rot" velocity="-125.664"/>',
              '<em:initial joint="g2_rot" velocity="62.832"/>', '</robot>']
    return tree.write("pair.urdf", "\n".join(parts))


def linear_response(model, order, amplitude):
    """Amplitudes of g2's speed (rad/s) and of the mesh force (N) in the steady linear
    response (K - w^2 M + i w C) x = f to the load's order on g2 (at its 62.832 rad/s)."""
    sys_ = build_system(model)
    M, K, C = linear_matrices(sys_)
    keep = sys_.free_dof
    M, K, C = (X[np.ix_(keep, keep)] for X in (M, K, C))
    names = [sys_.joint_names[i] for i in keep]
    f = np.zeros(len(keep))
    f[names.index("g2_rot")] = amplitude
    w = order * 62.832
    x = np.linalg.solve(K - w ** 2 * M + 1j * w * C, f)
    G = sys_.mesh_jacobian[0][keep]
    return (abs(1j * w * x[names.index("g2_rot")]),
            abs((sys_.mesh_stiffness[0] + 1j * w * sys_.mesh_damping[0]) * (G @ x)))


def test_a_single_order_load_reads_the_linear_frequency_response(tree):
    order, amplitude = 3.0, 5.0
    model = em.load_model(driven_pair(tree, order, amplitude))
    run = em.simulate(model, 0.6, rtol=1e-8)
    assert run.status == 0, run.message
    speed, force = linear_response(model, order, amplitude)
    window = (0.2, 0.6)
    s = order_spectrum(run, "speed", "g2_rot", "g2_rot", window=window)
    assert s.amplitude_at(order) == pytest.approx(speed, rel=0.01)
    fm = order_spectrum(run, "mesh_force", "mesh", "g2_rot", window=window)
    assert fm.amplitude_at(order) == pytest.approx(force, rel=0.01)
    assert fm.amplitude_at(0) == pytest.approx(26.72 / 0.10362, rel=0.01)


# --- the command line ---------------------------------------------------------------------
def cli(*args):
    from click.testing import CliRunner
    from engine_model.cli import main
    return CliRunner().invoke(main, [str(a) for a in args])


def test_orders_command_over_the_drive_marks_the_mesh_and_load_orders(tree, tmp_path):
    """Default reference: the drive g1 (30 teeth). The load's order 3 on g2, which turns at
    62.832/125.664 = 1/2 of g1, is order 1.5 of g1; the mesh passes 30 teeth per g1 turn. The
    speed of g2 at order 1.5 reads the linear frequency response (as above) to 1 %, and the
    command's numbers are the API's."""
    import json
    model = em.load_model(driven_pair(tree, 3.0, 5.0))
    run = em.simulate(model, 0.6, rtol=1e-8)
    save_run(run, tmp_path / "run.h5")
    r = cli("orders", tmp_path / "run.h5", "--signal", "speed:g2_rot", "--window", "0.2:0.6",
            "--json", tmp_path / "o.json", "--plot", tmp_path / "o.png")
    assert r.exit_code == 0, r.output
    data = json.loads((tmp_path / "o.json").read_text())
    assert data["reference"] == "g1_rot" and data["kind"] == "spectrum"
    assert data["unit"] == "rad/s"
    ratio = 62.832 / 125.664
    assert [(m["kind"], m["order"]) for m in data["marked"]] == [
        ("load", pytest.approx(3.0 * ratio, rel=1e-12)), ("mesh", pytest.approx(30.0, rel=1e-12))]
    again = order_spectrum(em.load_run(tmp_path / "run.h5"), "speed", "g2_rot", "g1_rot",
                           window=(0.2, 0.6), multiple=2)
    assert data["revolutions"] == again.revolutions and again.revolutions % 2 == 0
    np.testing.assert_array_equal(data["orders"], again.orders)
    np.testing.assert_array_equal(data["amplitude"], again.amplitude)
    speed, _ = linear_response(model, 3.0, 5.0)
    assert again.amplitude_at(1.5) == pytest.approx(speed, rel=0.01)
    assert (tmp_path / "o.png").stat().st_size > 10_000


def test_orders_command_draws_an_order_map_for_a_run_up(tree, tmp_path):
    """No drive: a constant torque of -2 N m on g1 (turning negatively) speeds the pair up
    from 125.7 rad/s by about 2 / (I1 + I2 (r1/r2)^2) = 312 rad/s^2, far more than 5 % over
    the run: the command draws the order x speed map, the API's own numbers."""
    import json
    path = driven_pair(tree)
    text = path.read_text().replace('<em:drive joint="g1_rot" speed="-125.664"/>',
                                    '<em:load name="T1" joint="g1_rot" torque="-2"/>')
    path.write_text(text)
    run = em.simulate(em.load_model(path), 0.6)
    save_run(run, tmp_path / "up.h5")
    r = cli("orders", tmp_path / "up.h5", "--signal", "mesh_force:mesh")
    assert r.exit_code == 2
    assert r.output.strip() == (f"engine-model: error: {path}: the default --reference needs a "
                                f"model with an <em:drive>")
    r = cli("orders", tmp_path / "up.h5", "--signal", "mesh_force:mesh", "--reference",
            "g1_rot", "--json", tmp_path / "m.json", "--plot", tmp_path / "m.png")
    assert r.exit_code == 0, r.output
    data = json.loads((tmp_path / "m.json").read_text())
    assert data["kind"] == "map" and data["db_reference"] == "1 N"
    m = order_map(em.load_run(tmp_path / "up.h5"), "mesh_force", "mesh", "g1_rot",
                  block_revolutions=8)
    np.testing.assert_array_equal(data["speed_rpm"], m.speed_rpm)
    np.testing.assert_array_equal(data["amplitude"], m.amplitude)
    assert np.all(np.diff(m.speed_rpm) > 0) and m.speed_rpm[-1] > 1.5 * m.speed_rpm[0]
    assert (tmp_path / "m.png").stat().st_size > 10_000


def test_orders_command_errors_are_one_line(tree, tmp_path):
    run = em.simulate(em.load_model(driven_pair(tree)), 0.1)
    save_run(run, tmp_path / "run.h5")
    r = cli("orders", tmp_path / "run.h5", "--signal", "force:mesh")
    assert r.exit_code == 2 and r.output == ("engine-model: error: --signal must be KIND:NAME "
                                             "with KIND one of mesh_force, dte, speed, got "
                                             "'force:mesh'\n")
    r = cli("orders", tmp_path / "run.h5", "--signal", "dte:nomesh")
    assert r.exit_code == 2 and r.output == ("engine-model: error: no mesh named 'nomesh'; "
                                             "valid meshes: mesh\n")
    r = cli("orders", tmp_path / "run.h5", "--signal", "dte:mesh", "--window", "0.5:0.7")
    assert r.exit_code == 2 and r.output == ("engine-model: error: window 0.5 .. 0.7 s is not "
                                             "inside the run (0 .. 0.1 s)\n")
    moved = tmp_path / "moved.h5"
    (tmp_path / "run.h5").rename(moved)
    Path(run.meta["model_path"]).unlink()
    r = cli("orders", moved, "--signal", "dte:mesh")
    assert r.exit_code == 2 and r.output == (f"engine-model: error: {moved}: the run's model "
                                             f"'{run.meta['model_path']}' is not found; give "
                                             f"--model PATH\n")
