"""Faults and invariants (issue 8): solver failures report time, mesh and reason; output
files are never half-written, also on a full or read-only disk; runs are deterministic and
invariant under a common scaling of masses, stiffnesses and loads; no pickles in results."""
from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import h5py
import numpy as np
import pytest
from click.testing import CliRunner

import engine_model as em
from engine_model.cli import main

from conftest import URDF

PAIR = URDF / "gear_pair_backlash.urdf"


def test_chatter_past_the_limit_names_time_and_mesh():
    model = em.load_model(PAIR)
    run = em.simulate(model, t_end=0.1, chatter_limit=3, chatter_window=1.0, check=False)
    assert run.status == -1 and run.failed_mesh == "mesh"
    assert re.fullmatch(r"contact chatter at t = [0-9.e-]+ s on mesh 'mesh': 3 contact changes "
                        r"within 1 s", run.message), run.message
    t_fail = float(run.message.split("t = ")[1].split(" s")[0])
    assert run.t[-1] == pytest.approx(t_fail)                 # the partial run ends there
    with pytest.raises(em.SolverError) as info:
        em.simulate(model, t_end=0.1, chatter_limit=3, chatter_window=1.0)
    assert str(info.value) == "solver failed: " + run.message


def test_step_size_underflow_is_reported_with_its_time():
    """At t = 1e12 s the spacing of floats (1.2e-4 s) exceeds the mesh's period."""
    run = em.simulate(em.load_model(PAIR), t_start=1e12, t_end=1e12 + 0.01, check=False)
    assert run.status == -1
    assert run.message.startswith("step failed at t = 1e+12 s: Required step size is less than "
                                  "spacing between numbers."), run.message


def test_non_finite_acceleration_mid_run_is_reported(monkeypatch):
    """Inject a NaN into gear 2's acceleration after 1 ms (as an overflow would): the run
    stops there with the time and the joint, instead of a stepper looping on NaN steps."""
    from engine_model import rhs
    original = rhs.RightHandSide.batch

    def faulty(self, t, x):
        dx = original(self, t, x)
        if t > 1e-3:
            dx[self.sys.nv + 3] = np.nan
        return dx
    monkeypatch.setattr(rhs.RightHandSide, "batch", faulty)
    # the fault is injected into the Python right-hand side: the scipy path
    run = em.simulate(em.load_model(PAIR), t_end=0.01, check=False, backend="scipy")
    assert run.status == -1
    assert re.fullmatch(r"non-finite acceleration at t = [0-9.e-]+ s \(joint 'gear2_rot'\)",
                        run.message), run.message
    t_fail = float(run.message.split("t = ")[1].split(" s")[0])
    # reported at the first evaluation after 1 ms, inside the step that crossed it: a step
    # is at most 10 times the one before (scipy's MAX_FACTOR)
    assert run.t[-1] < 1e-3 < t_fail < run.t[-1] + 10 * (run.t[-1] - run.t[-2])


@pytest.mark.filterwarnings("ignore:overflow encountered:RuntimeWarning",
                            "ignore:invalid value encountered:RuntimeWarning")
def test_non_finite_load_at_the_start_is_an_error(tree):
    path = tree.variant("gear_pair_backlash.urdf", "nan.urdf", (
        '<em:load name="T2" joint="gear2_rot" torque="26.72"/>',
        '<em:load name="T2" joint="gear2_rot" mean="0"><em:harmonic frequency="1e308" '
        'amplitude="1"/></em:load>'))
    with pytest.raises(em.EngineModelError) as info:
        em.simulate(em.load_model(path), t_end=0.01)
    assert str(info.value) == ("the initial state gives a non-finite acceleration "
                               "(joint 'gear2_rot')")


def test_cli_solver_failure_exits_3_and_writes_nothing(tmp_path):
    out = tmp_path / "run.h5"
    result = CliRunner().invoke(main, ["simulate", str(PAIR), "--t-end", "0.01", "--rtol",
                                       "1e-6", "-o", str(out)], catch_exceptions=False,
                                env={})
    assert result.exit_code == 0 and out.exists()
    out.unlink()
    code = subprocess.run([sys.executable, "-c", (
        "import sys; from engine_model.cli import main; sys.argv=['engine-model', 'simulate', "
        f"'{PAIR}', '--t-end', '0.01', '-o', '{out}']; s = sys.modules['engine_model.simulate']; "
        "orig = s.simulate; s.simulate = lambda *a, **k: orig(*a, chatter_limit=2, "
        "chatter_window=1.0, **k); main()")], capture_output=True, text=True)
    assert code.returncode == 3, code.stderr
    assert code.stderr.startswith("engine-model: error: solver failed: contact chatter at t = ")
    assert "Traceback" not in code.stderr and not out.exists()
    assert list(tmp_path.iterdir()) == []


def _mount(target: Path, options: str) -> bool:
    target.mkdir()
    result = subprocess.run(["mount", "-t", "tmpfs", "-o", options, "tmpfs", str(target)],
                            capture_output=True)
    return result.returncode == 0


@pytest.fixture
def small_disk(tmp_path):
    disk = tmp_path / "disk"
    if os.geteuid() != 0 or not _mount(disk, "size=64k"):
        pytest.skip("needs root to mount a 64 kB tmpfs")
    yield disk
    subprocess.run(["umount", str(disk)])


@pytest.fixture
def read_only_disk(tmp_path):
    disk = tmp_path / "ro"
    if os.geteuid() != 0 or not _mount(disk, "size=64k,ro"):
        pytest.skip("needs root to mount a read-only tmpfs")
    yield disk
    subprocess.run(["umount", str(disk)])


def test_full_disk_fails_cleanly(small_disk):
    out = small_disk / "run.h5"
    result = CliRunner().invoke(main, ["simulate", str(PAIR), "--t-end", "0.05", "-o", str(out)])
    assert result.exit_code == 2
    assert result.stderr == f"engine-model: error: cannot write '{out}': No space left on device\n"
    assert list(small_disk.iterdir()) == []          # no partial file, no temporary file


def test_read_only_output_folder_fails_cleanly(read_only_disk):
    out = read_only_disk / "run.h5"
    result = CliRunner().invoke(main, ["simulate", str(PAIR), "--t-end", "0.001", "-o", str(out)])
    assert result.exit_code == 2
    assert result.stderr == f"engine-model: error: cannot write '{out}': Read-only file system\n"
    assert list(read_only_disk.iterdir()) == []


def test_two_runs_are_bitwise_identical():
    model = em.load_model(URDF / "idler_6dof.urdf")
    a = em.simulate(model, t_end=0.05)
    b = em.simulate(model, t_end=0.05)
    for name in ("t", "positions", "velocities", "forces", "event_t"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name


def scaled_text(text: str, factor: float) -> str:
    """Every mass, inertia, stiffness, damping and load of a thesis model times factor."""
    def times(match):
        return f'{match.group(1)}="{float(match.group(2)) * factor!r}"'
    keys = r"(value|ixx|iyy|izz|stiffness|damping|torque)"
    text = re.sub(keys + r'="([-0-9.e+]+)"', times, text)
    return text.replace('scale="-1"', f'scale="{-factor!r}"').replace(
        'scale="1"', f'scale="{factor!r}"')


def test_common_scaling_of_masses_stiffnesses_and_loads_leaves_the_motion(tree):
    base = em.load_model(URDF / "idler_6dof.urdf")
    scaled = em.load_model(tree.write("scaled.urdf", scaled_text(base.urdf, 1000.0)))
    assert scaled.mesh("mesh2").stiffness == pytest.approx(1000 * base.mesh("mesh2").stiffness)
    a = em.simulate(base, t_end=0.1, rtol=1e-9)
    b = em.simulate(scaled, t_end=0.1, rtol=1e-9)
    assert a.stats["contact_changes"] == b.stats["contact_changes"]
    np.testing.assert_allclose(b.velocities[-1], a.velocities[-1], rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(b.event_t, a.event_t, rtol=0, atol=1e-9)
    # forces x 1000, compared through the dense output (sampled peaks depend on where the
    # steps fall, and the scaled run's error norm sees its energies 1000 times larger)
    ia, ib = em.impact_impulse(a), em.impact_impulse(b)
    for mesh in base.mesh_names:
        assert ib[mesh] == pytest.approx(1000 * ia[mesh], rel=1e-5)



def test_result_files_hold_no_pickles(tmp_path):
    run = em.simulate(em.load_model(PAIR), t_end=0.01)
    path = tmp_path / "run.h5"
    em.save_run(run, path)
    kinds = set()

    def visit(name, obj):
        if isinstance(obj, h5py.Dataset):
            kinds.add(obj.dtype.kind)
            assert obj.dtype.kind in "fiuSO" and (obj.dtype.kind != "O" or
                                                  h5py.check_string_dtype(obj.dtype))
        for key, value in obj.attrs.items():
            if key in ("DIMENSION_LIST", "REFERENCE_LIST"):   # HDF5 dimension-scale links
                continue
            assert isinstance(value, (str, bytes, int, float, np.integer, np.floating)), key
            assert not (isinstance(value, bytes) and value.startswith(b"\x80"))
    with h5py.File(path) as f:
        visit("/", f)
        f.visititems(visit)
    assert "f" in kinds
