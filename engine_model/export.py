"""A run for people who post-process elsewhere: CSV tables in a folder, or one MATLAB file.

CSV (one header row, SI units in the column names, values with repr precision so that they read
back to the same doubles):
    joints.csv    t_s, <joint>.q_<unit>, <joint>.v_<unit>/s, <joint>.a_<unit>/s2 per joint
    meshes.csv    t_s, <element>.force_N, .deflection_m, .rate_m/s, .state per contact element
    loads.csv     t_s, <load>.torque (N m, or N on a prismatic joint)
    events.csv    t_s, element, before, after, entry_velocity_m/s
    energy.csv    t_s, kinetic_J, potential_J, work_in_J, dissipated_J
MAT (scipy.io.savemat, MATLAB 5 format): the same arrays as fields of a struct per table
(`joints.t`, `joints.q`, ... with the name lists as cell arrays), readable by MATLAB and Octave.
Files are written whole to a temporary name and renamed (nothing half-written is left).
"""
from __future__ import annotations

import io
from pathlib import Path

import numpy as np

from .atomic import write_bytes, write_text


def _csv(header: list[str], columns: list[np.ndarray]) -> str:
    out = io.StringIO()
    out.write(",".join(header) + "\n")
    rows = np.column_stack(columns) if columns else np.zeros((0, 0))
    for row in rows:
        out.write(",".join(repr(float(v)) for v in row) + "\n")
    return out.getvalue()


def tables(run) -> dict[str, tuple[list[str], list[np.ndarray]]]:
    """The run as named tables of (header, columns)."""
    t = np.asarray(run.t, float)
    joints_h, joints_c = ["t_s"], [t]
    for i, (name, unit) in enumerate(zip(run.joint_names, run.joint_units)):
        joints_h += [f"{name}.q_{unit}", f"{name}.v_{unit}/s", f"{name}.a_{unit}/s2"]
        joints_c += [run.positions[:, i], run.velocities[:, i], run.accelerations[:, i]]
    mesh_h, mesh_c = ["t_s"], [t]
    for j, name in enumerate(run.mesh_names):
        mesh_h += [f"{name}.force_N", f"{name}.deflection_m", f"{name}.rate_m/s",
                   f"{name}.state"]
        mesh_c += [run.forces[:, j], run.deflections[:, j], run.deflection_rates[:, j],
                   run.states[:, j].astype(float)]
    load_h, load_c = ["t_s"], [t]
    for i, name in enumerate(run.load_names):
        load_h.append(f"{name}.torque")
        load_c.append(run.load_torques[:, i])
    events = (["t_s", "element", "before", "after", "entry_velocity_m/s"],
              [np.asarray(run.event_t, float), np.asarray(run.event_mesh, float),
               np.asarray(run.event_before, float), np.asarray(run.event_after, float),
               np.asarray(run.event_velocity, float)])
    energy = (["t_s", "kinetic_J", "potential_J", "work_in_J", "dissipated_J"],
              [t, run.kinetic_energy, run.potential_energy, run.work_in, run.dissipated])
    return {"joints": (joints_h, joints_c), "meshes": (mesh_h, mesh_c),
            "loads": (load_h, load_c), "events": events, "energy": energy}


def export_csv(run, folder: str | Path) -> list[Path]:
    """Write the run's tables as CSV files into ``folder`` (created if needed)."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    written = []
    for name, (header, columns) in tables(run).items():
        path = folder / f"{name}.csv"
        write_text(path, _csv(header, columns))
        written.append(path)
    return written


def export_mat(run, path: str | Path) -> Path:
    """Write the run as one MATLAB 5 file (scipy.io.savemat)."""
    from scipy.io import savemat
    path = Path(path)
    data = {
        "joints": {"t": run.t, "names": np.array(run.joint_names, dtype=object),
                   "units": np.array(run.joint_units, dtype=object), "q": run.positions,
                   "v": run.velocities, "a": run.accelerations},
        "meshes": {"t": run.t, "names": np.array(run.mesh_names, dtype=object),
                   "force": run.forces, "deflection": run.deflections,
                   "rate": run.deflection_rates, "state": run.states.astype(float)},
        "loads": {"t": run.t, "names": np.array(run.load_names, dtype=object),
                  "torque": run.load_torques},
        "events": {"t": run.event_t, "element": np.asarray(run.event_mesh, float),
                   "before": np.asarray(run.event_before, float),
                   "after": np.asarray(run.event_after, float),
                   "entry_velocity": run.event_velocity},
        "energy": {"t": run.t, "kinetic": run.kinetic_energy,
                   "potential": run.potential_energy, "work_in": run.work_in,
                   "dissipated": run.dissipated},
        "status": run.status, "message": run.message,
    }
    buffer = io.BytesIO()
    savemat(buffer, data, do_compression=True, oned_as="column")
    write_bytes(path, buffer.getvalue())
    return path
