"""HDF5 result files: write a Run atomically, read it back, refuse files that are not ours.

Layout (docs/results.md): root attributes say what the file is; datasets on the dimensions
``time``, ``joint``, ``mesh``, ``load`` and ``event`` are attached as HDF5 dimension scales,
so that xarray (engine h5netcdf) opens the file as a Dataset. No pickles: only numbers,
strings and JSON text.
"""
from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np

from .errors import ResultFileError
from .physics.contact import LAW_CODES
from .results_v1 import derive_parameters
from .run import Run, RunParameters, SolverStatistics

FORMAT = "engine_model.run"
FORMAT_VERSION = 2      # 2: the element parameters (RunParameters); 1 is still read
META_KEYS = ("model_name", "model_path", "model_file", "model_sha256", "package_version",
             "referenced_files", "window", "speed_rpm", "run_up")
_JSON_META = ("referenced_files", "window", "run_up")
_V1_PARAMETERS = ("omega_nominal", "mesh_stiffness", "mesh_damping", "mesh_law", "mesh_kind")

_PARAMETERS = {  # name: (RunParameters attribute, dim, units, description)
    "contact_kind": ("contact_kind", "mesh", "1", "tooth (a gear mesh) or contact (joint space)"),
    "contact_law": ("contact_law", "mesh", "1", "force law: thesis or elastobacklash"),
    "contact_stiffness": ("contact_stiffness", "mesh", "N/m", "contact stiffness k"),
    "contact_damping": ("contact_damping", "mesh", "N s/m", "contact damping c"),
    "contact_kvar_joint": ("contact_kvar_joint", "mesh", "1",
                           "joint whose coordinate the stiffness factor follows, or -1"),
    "joint_nominal_speed": ("joint_nominal_speed", "joint", "rad/s or m/s",
                            "nominal speed of each joint"),
}
_VARIATION = "contact_stiffness_variation"     # group: one subgroup per varying element

_SERIES = {  # name: (Run attribute, dims, units, description)
    "q": ("positions", ("time", "joint"), "rad or m (see joint_unit)", "joint coordinates"),
    "v": ("velocities", ("time", "joint"), "rad/s or m/s", "joint velocities"),
    "a": ("accelerations", ("time", "joint"), "rad/s^2 or m/s^2", "joint accelerations"),
    "mesh_deflection": ("deflections", ("time", "mesh"), "m", "deflection along the line of action"),
    "mesh_deflection_rate": ("deflection_rates", ("time", "mesh"), "m/s", "deflection rate"),
    "mesh_deflection_acceleration": ("deflection_accelerations", ("time", "mesh"), "m/s^2",
                                     "deflection acceleration"),
    "mesh_force": ("forces", ("time", "mesh"), "N", "mesh force, > 0 on the drive flank"),
    "mesh_state": ("states", ("time", "mesh"), "1", "+1 drive flank, 0 apart, -1 back flank"),
    "load_torque": ("load_torques", ("time", "load"), "N m (N on prismatic joints)", "external loads"),
    "work_in": ("work_in", ("time",), "J", "work done on the train by loads and drives"),
    "dissipated": ("dissipated", ("time",), "J", "energy taken out by dampers"),
    "kinetic_energy": ("kinetic_energy", ("time",), "J", "kinetic energy"),
    "potential_energy": ("potential_energy", ("time",), "J", "potential energy of springs and gravity"),
    "event_time": ("event_t", ("event",), "s", "time of each contact change"),
    "event_mesh": ("event_mesh", ("event",), "1", "mesh index of each contact change"),
    "event_before": ("event_before", ("event",), "1", "contact state before"),
    "event_after": ("event_after", ("event",), "1", "contact state after"),
    "event_velocity": ("event_velocity", ("event",), "m/s", "deflection rate at the change"),
    "mesh_half_backlash": ("mesh_half_backlash", ("mesh",), "m", "half the total backlash"),
}
# written when the run has them, read when the file has them (older files do not)
_OPTIONAL_SERIES = {
    "drive_speed": ("drive_speed_rpm", ("time",), "rpm",
                    "the drive's mean speed n(t): constant, or a run-up's ramp"),
}


def _strings(values) -> np.ndarray:
    import h5py
    return np.array(list(values), dtype=h5py.string_dtype("utf-8"))


def save_run(run: Run, path: str | Path) -> None:
    """Write ``run`` to ``path``. The HDF5 image is built in memory and then written through
    a temporary file in the same folder and a rename, so that a crash or a full disk never
    leaves a partial file under the final name (and HDF5 never sees a failing disk)."""
    import io

    import h5py
    from .atomic import write_bytes
    buffer = io.BytesIO()
    with h5py.File(buffer, "w") as f:
        _write(f, run)
    write_bytes(Path(path), buffer.getvalue())


def _write(f, run: Run) -> None:
    f.attrs["format"] = FORMAT
    f.attrs["format_version"] = FORMAT_VERSION
    f.attrs["status"] = run.status
    f.attrs["message"] = run.message
    f.attrs["failed_mesh"] = run.failed_mesh or ""
    for key, value in run.meta.items():
        f.attrs[key] = (json.dumps(value) if isinstance(value, (list, dict)) else
                        "" if value is None else _bytes_if_not_utf8(value))
    f.attrs["solver"] = json.dumps(run.stats.as_dict(), default=float)
    dims = {"time": run.t, "joint": _strings(run.joint_names),
            "mesh": _strings(run.mesh_names), "load": _strings(run.load_names),
            "event": np.arange(len(run.event_t))}
    scales = {}
    for name, values in dims.items():
        ds = f.create_dataset(name, data=values)
        ds.make_scale(name)
        scales[name] = ds
    f["time"].attrs["units"] = "s"
    f.create_dataset("joint_unit", data=_strings(run.joint_units))
    f["joint_unit"].dims[0].attach_scale(scales["joint"])
    optional = {name: spec for name, spec in _OPTIONAL_SERIES.items()
                if np.asarray(getattr(run, spec[0])).size}
    for name, (attr, dim_names, units, text) in {**_SERIES, **optional}.items():
        data = np.asarray(getattr(run, attr))
        if data.ndim != len(dim_names):
            data = data.reshape(tuple(len(dims[d]) for d in dim_names))
        big = data.size > 4096
        # gzip level 1: within 2 % of level 4's size on these float series, 1.5x faster
        ds = f.create_dataset(name, data=data, compression="gzip" if big else None,
                              compression_opts=1 if big else None, shuffle=big)
        ds.attrs["units"] = units
        ds.attrs["long_name"] = text
        for axis, dim in enumerate(dim_names):
            ds.dims[axis].attach_scale(scales[dim])
    _write_parameters(f, run.parameters, scales)


def _write_parameters(f, p: RunParameters, scales: dict) -> None:
    for name, (attr, dim, units, text) in _PARAMETERS.items():
        data = getattr(p, attr)
        data = (_strings(data) if attr == "contact_kind" else
                _strings(p.law_names) if attr == "contact_law" else np.asarray(data))
        ds = f.create_dataset(name, data=data)
        ds.attrs["units"] = units
        ds.attrs["long_name"] = text
        ds.dims[0].attach_scale(scales[dim])
    group = f.create_group(_VARIATION)
    group.attrs["long_name"] = ("stiffness factor f(theta) of element <index>: periodic cubic "
                                "spline, knots (rad) and coefficients (4, n), highest power first")
    for j in np.flatnonzero(np.asarray(p.contact_kvar_joint) >= 0):
        sub = group.create_group(str(j))
        sub.create_dataset("knots", data=p.contact_kvar_knots[j]).attrs["units"] = "rad"
        sub.create_dataset("coefficients", data=p.contact_kvar_coefficients[j])


def _read_parameters(f, half_backlash: np.ndarray) -> RunParameters:
    def text(name):
        return tuple(s.decode() if isinstance(s, bytes) else str(s) for s in f[name][()])
    kvar = np.asarray(f["contact_kvar_joint"][()], np.int64)
    knots, coefficients = [None] * len(kvar), [None] * len(kvar)
    for j in np.flatnonzero(kvar >= 0):
        sub = f[_VARIATION][str(j)]
        knots[j] = np.asarray(sub["knots"][()], float)
        coefficients[j] = np.asarray(sub["coefficients"][()], float)
    laws = text("contact_law")
    unknown = sorted(set(laws) - set(LAW_CODES))
    if unknown:
        raise ValueError(f"unknown contact law '{unknown[0]}'")
    return RunParameters(
        contact_kind=text("contact_kind"),
        contact_law=np.array([LAW_CODES[name] for name in laws], np.int8),
        contact_stiffness=np.asarray(f["contact_stiffness"][()], float),
        contact_damping=np.asarray(f["contact_damping"][()], float),
        contact_half_backlash=np.asarray(half_backlash, float), contact_kvar_joint=kvar,
        contact_kvar_knots=tuple(knots), contact_kvar_coefficients=tuple(coefficients),
        joint_nominal_speed=np.asarray(f["joint_nominal_speed"][()], float))


def _bytes_if_not_utf8(value):
    """A path with bytes that are not UTF-8 (os.fsdecode made them surrogates) is kept as
    those bytes; load_run gives it back with os.fsdecode, the same str."""
    if isinstance(value, str):
        try:
            value.encode("utf-8")
        except UnicodeEncodeError:
            return np.bytes_(os.fsencode(value))
    return value


def _remove(tmp: str) -> None:
    try:
        os.unlink(tmp)
    except FileNotFoundError:
        pass


def load_run(path: str | Path) -> Run:
    import h5py
    path = Path(path)
    if not path.is_file():
        raise ResultFileError(f"{path}: no such file")
    try:
        f = h5py.File(path, "r")
    except OSError:
        raise ResultFileError(f"{path}: not an HDF5 file, or truncated") from None
    try:
        with f:
            if f.attrs.get("format") != FORMAT:
                raise ResultFileError(f"{path}: not an engine_model result file (no "
                                      f"'format = {FORMAT}' attribute)")
            version = int(f.attrs.get("format_version", 0))
            if version > FORMAT_VERSION:
                raise ResultFileError(f"{path}: result format version {version} is newer than "
                                      f"this engine_model reads ({FORMAT_VERSION})")
            def text(name):
                return tuple(s.decode() if isinstance(s, bytes) else str(s) for s in f[name][()])
            fields = {attr: np.asarray(f[name][()]) for name, (attr, *_ ) in _SERIES.items()}
            fields.update({attr: np.asarray(f[name][()], float) for name, (attr, *_)
                           in _OPTIONAL_SERIES.items() if name in f})
            meta = {}
            for key in META_KEYS:
                if key in f.attrs:
                    value = f.attrs[key]
                    value = os.fsdecode(value) if isinstance(value, bytes) else value
                    meta[key] = (json.loads(value) if key in _JSON_META else value)
                    if key == "speed_rpm":
                        meta[key] = None if value == "" else float(value)
            joints = text("joint")
            if version >= 2:
                parameters = _read_parameters(f, fields["mesh_half_backlash"])
            else:       # format 1: derived once, here (engine_model/results_v1.py)
                stored = {key: json.loads(f.attrs[key]) for key in _V1_PARAMETERS
                          if key in f.attrs}
                parameters = derive_parameters(fields, stored, len(joints))
            return Run(t=np.asarray(f["time"][()]), joint_names=joints,
                       joint_units=text("joint_unit"), mesh_names=text("mesh"),
                       load_names=text("load"), status=int(f.attrs["status"]),
                       message=str(f.attrs["message"]),
                       failed_mesh=str(f.attrs["failed_mesh"]) or None,
                       parameters=parameters,
                       stats=SolverStatistics.from_dict(json.loads(f.attrs["solver"])),
                       meta=meta, **fields)
    except ResultFileError:
        raise
    except (KeyError, OSError, ValueError) as exc:
        raise ResultFileError(f"{path}: damaged engine_model result file ({exc})") from None
