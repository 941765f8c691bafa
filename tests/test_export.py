"""CSV and MAT exports (issue 16) read back to the run's own numbers, bit for bit."""
from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pytest
from scipy.io import loadmat

import engine_model as em
from engine_model.export import export_csv, export_mat
from engine_model.results import save_run

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def run():
    return em.simulate(em.load_model(ROOT / "urdf" / "gear_pair_backlash.urdf"), 0.02)


def read(path):
    with open(path, newline="") as handle:
        rows = list(csv.reader(handle))
    return rows[0], np.array(rows[1:], float)


def test_csv_tables_round_trip(run, tmp_path):
    written = export_csv(run, tmp_path / "out")
    assert sorted(p.name for p in written) == ["energy.csv", "events.csv", "joints.csv",
                                               "loads.csv", "meshes.csv"]
    header, data = read(tmp_path / "out" / "joints.csv")
    assert header[:4] == ["t_s", "gear1_y.q_m", "gear1_y.v_m/s", "gear1_y.a_m/s2"]
    np.testing.assert_array_equal(data[:, 0], run.t)
    i = run.joint_names.index("gear2_rot")
    np.testing.assert_array_equal(data[:, 1 + 3 * i + 1], run.velocities[:, i])
    header, data = read(tmp_path / "out" / "meshes.csv")
    np.testing.assert_array_equal(data[:, header.index("mesh.force_N")], run.mesh_force("mesh"))
    header, data = read(tmp_path / "out" / "events.csv")
    assert len(data) == len(run.event_t) > 0
    np.testing.assert_array_equal(data[:, 0], run.event_t)
    np.testing.assert_array_equal(data[:, 3], run.event_after)


def test_mat_file_round_trips(run, tmp_path):
    path = export_mat(run, tmp_path / "run.mat")
    m = loadmat(path, squeeze_me=True, struct_as_record=False)
    np.testing.assert_array_equal(m["joints"].v, run.velocities)
    assert list(m["joints"].names) == list(run.joint_names)
    np.testing.assert_array_equal(m["meshes"].force, run.forces.reshape(m["meshes"].force.shape))
    np.testing.assert_array_equal(m["events"].t, run.event_t)
    assert m["message"] == run.message


def test_export_command_round_trips_a_result_file(run, tmp_path):
    """``engine-model export RUN.h5 --csv DIR --mat FILE``: the tables read back to the saved
    run's own doubles (repr precision in CSV, IEEE doubles in MAT)."""
    from click.testing import CliRunner
    from engine_model.cli import main
    save_run(run, tmp_path / "run.h5")
    saved = em.load_run(tmp_path / "run.h5")
    r = CliRunner().invoke(main, ["export", str(tmp_path / "run.h5"), "--csv",
                                  str(tmp_path / "csv"), "--mat", str(tmp_path / "run.mat")])
    assert r.exit_code == 0, r.output
    assert r.output.count("wrote ") == 6
    header, data = read(tmp_path / "csv" / "joints.csv")
    for i, name in enumerate(saved.joint_names):
        unit = saved.joint_units[i]
        np.testing.assert_array_equal(data[:, header.index(f"{name}.q_{unit}")],
                                      saved.positions[:, i])
        np.testing.assert_array_equal(data[:, header.index(f"{name}.a_{unit}/s2")],
                                      saved.accelerations[:, i])
    header, data = read(tmp_path / "csv" / "meshes.csv")
    np.testing.assert_array_equal(data[:, header.index("mesh.state")], saved.mesh_state("mesh"))
    np.testing.assert_array_equal(data[:, header.index("mesh.deflection_m")],
                                  saved.mesh_deflection("mesh"))
    header, data = read(tmp_path / "csv" / "energy.csv")
    np.testing.assert_array_equal(data[:, header.index("dissipated_J")], saved.dissipated)
    m = loadmat(tmp_path / "run.mat", squeeze_me=True, struct_as_record=False)
    np.testing.assert_array_equal(m["joints"].q, saved.positions)
    np.testing.assert_array_equal(m["loads"].torque, saved.load_torques)
    np.testing.assert_array_equal(m["events"].entry_velocity, saved.event_velocity)


def test_export_command_needs_a_target_and_a_result(run, tmp_path):
    from click.testing import CliRunner
    from engine_model.cli import main
    save_run(run, tmp_path / "run.h5")
    r = CliRunner().invoke(main, ["export", str(tmp_path / "run.h5")])
    assert r.exit_code == 2
    assert r.output == "engine-model: error: export: give --csv DIR and/or --mat FILE.mat\n"
    r = CliRunner().invoke(main, ["export", str(tmp_path / "none.h5"), "--mat",
                                  str(tmp_path / "x.mat")])
    assert r.exit_code == 2
    assert r.output == f"engine-model: error: {tmp_path / 'none.h5'}: no such file\n"
    assert not (tmp_path / "x.mat").exists()
