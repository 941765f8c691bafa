"""HDF5 result files: write a Run atomically, read it back, refuse files that are not ours.

Layout (docs/results.md): root attributes say what the file is; datasets on the dimensions
``time``, ``joint``, ``mesh``, ``load`` and ``event`` are attached as HDF5 dimension scales,
so that xarray (engine h5netcdf) opens the file as a Dataset. No pickles: only numbers,
strings and JSON text.
"""
from __future__ import annotations

import json
import os
from dataclasses import replace as dataclasses_replace
from pathlib import Path

import numpy as np

from .errors import ResultFileError
from .physics.contact import LAW_CODES
from .results_v1 import derive_parameters
from .run import Run, RunParameters, SolverStatistics

FORMAT = "engine_model.run"
# 3: what is kept (``keep``: full, decimated, metrics), the impact table and the metrics of
# the run, written in chunks while it runs; 2: the element parameters (RunParameters);
# 1 and 2 are still read
FORMAT_VERSION = 3
META_KEYS = ("model_name", "model_path", "model_file", "model_sha256", "package_version",
             "referenced_files", "window", "speed_rpm", "keep", "keep_rate", "keep_from",
             "metrics", "run_up")
_JSON_META = ("referenced_files", "window", "metrics", "run_up")
KEEPS = ("full", "decimated", "metrics")
DECIMATED_RATE = 2000.0     # samples/s a decimated record keeps by default (docs/results.md)
TIME_SERIES = ("t", "positions", "velocities", "accelerations", "deflections",
               "deflection_rates", "deflection_accelerations", "forces", "states", "work_in",
               "dissipated", "kinetic_energy", "potential_energy", "load_torques")
EVENT_SERIES = ("event_t", "event_mesh", "event_before", "event_after", "event_velocity")
IMPACT_COLUMNS = {  # name: (units, description) of the impact table, dimension "impact"
    "impact_time": ("s", "time the teeth meet after being apart"),
    "impact_mesh": ("1", "index of the contact element (dimension mesh)"),
    "impact_flank": ("1", "+1 drive flank, -1 back flank"),
    "impact_velocity": ("m/s", "entry velocity |d'|"),
    "impact_impulse": ("N s", "integral of |F| over min(ARCT, the contact)"),
    "impact_peak_force": ("N", "largest |F| in that interval"),
}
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


def check_keep(keep: str, rate: float | None, name: str = "output_rate") -> float:
    """The sample rate (samples/s) a record keeps: ``keep`` one of KEEPS; ``rate`` for
    "decimated" (None: DECIMATED_RATE), else 0; ``name``: the rate's name in the error."""
    from .errors import EngineModelError
    if keep not in KEEPS:
        raise EngineModelError(f"unknown keep '{keep}'; choose one of {', '.join(KEEPS)}")
    if keep != "decimated":
        return 0.0
    rate = DECIMATED_RATE if rate is None else rate
    if isinstance(rate, bool) or not (isinstance(rate, (int, float)) and 0 < rate < np.inf):
        raise EngineModelError(f"{name} must be > 0 samples/s, got {rate!r}")
    return float(rate)


def kept_rows(t: np.ndarray, t0: float, rate: float, last_bin: float) -> tuple[np.ndarray, float]:
    """Rows of samples ``t`` a decimated record keeps: the first sample in each interval
    [t0 + k/rate, t0 + (k+1)/rate) (so at most rate samples per second; the samples of a
    contact change are not kept for their own sake, the change is in the event table).
    ``last_bin``: the interval of the last kept sample before these (-inf: none); returns
    the rows and the new last_bin."""
    bins = np.floor((np.asarray(t) - t0) * rate)
    prev = np.concatenate([[last_bin], bins[:-1]])
    rows = np.flatnonzero(bins > np.maximum.accumulate(prev))
    return rows, (float(bins[rows[-1]]) if rows.size else last_bin)


def sample_fields(run: Run) -> tuple[str, ...]:
    """The Run attributes with one row per sample: TIME_SERIES and the optional series
    (_OPTIONAL_SERIES, e.g. the drive speed) that ``run`` has."""
    n = len(run.t)
    return TIME_SERIES + tuple(attr for attr, *_ in _OPTIONAL_SERIES.values()
                               if n and np.shape(getattr(run, attr))[:1] == (n,))


def select_rows(run: Run, rows) -> Run:
    """``run`` with only the samples ``rows`` (its contact changes all kept)."""
    import dataclasses
    return dataclasses.replace(run, **{name: getattr(run, name)[rows]
                                       for name in sample_fields(run)})


def kept_samples(t: np.ndarray, keep: str, rate: float | None = None,
                 start: float | None = None) -> np.ndarray:
    """Rows of the samples ``t`` that ``keep`` keeps: every one ("full"), those of kept_rows
    and the last ("decimated", ``rate`` samples/s; from ``start`` s on when given: the
    trajectory of a sweep case's last measured cycle), or the first and the last
    ("metrics")."""
    rate = check_keep(keep, rate)
    n = len(t)
    if keep == "full":
        return np.arange(n)
    if keep == "metrics":
        return np.unique([0, n - 1])
    first = 0 if start is None else min(int(np.searchsorted(t, start, "left")), n - 1)
    t0 = float(t[first]) if start is None else float(start)
    return np.union1d(kept_rows(t[first:], t0, rate, -np.inf)[0] + first, [n - 1])


def check_keep_from(start, keep: str) -> float | None:
    """``start`` (s) of a decimated trajectory as a float, or None; refused unless finite
    and with keep "decimated"."""
    from .errors import EngineModelError
    if start is None:
        return None
    if keep != "decimated":
        raise EngineModelError(f"keep_from applies to keep 'decimated' only, not '{keep}'")
    if isinstance(start, bool) or not (isinstance(start, (int, float)) and np.isfinite(start)):
        raise EngineModelError(f"keep_from must be a time in s, got {start!r}")
    return float(start)


def decimated(run: Run, keep: str, rate: float | None = None,
              start: float | None = None) -> Run:
    """The samples of ``run`` that ``keep`` keeps (kept_samples); meta says which."""
    import dataclasses
    rate = check_keep(keep, rate)
    start = check_keep_from(start, keep)
    if keep == "full":      # (a run read from a decimated file stays what it is)
        return dataclasses.replace(run, meta={"keep": "full", "keep_rate": 0.0, **run.meta})
    meta = {**run.meta, "keep": keep, "keep_rate": rate}
    meta.pop("keep_from", None)         # (simulate notes the start it computed for)
    if start is not None:
        meta["keep_from"] = start
    rows = kept_samples(run.t, keep, rate, start)
    if np.isnan(np.asarray(run.kinetic_energy)[rows]).any():
        from .errors import EngineModelError
        raise EngineModelError(
            f"the run's energies were computed for other samples than keep '{keep}' at "
            f"{rate:g} samples/s{'' if start is None else f' from {start:g} s'} keeps: give "
            f"the keep, keep_rate and keep_from that simulate was given")
    return dataclasses.replace(select_rows(run, rows), meta=meta)


def save_run(run: Run, path: str | Path, keep: str = "full", output_rate: float | None = None,
             impacts: dict | None = None, keep_from: float | None = None) -> None:
    """Write ``run`` to ``path``, with the samples ``keep`` keeps (decimated; contact changes
    always) and the impact table ``impacts`` (columns IMPACT_COLUMNS and "arct", or None).
    The HDF5 image is built in memory and then written through
    a temporary file in the same folder and a rename, so that a crash or a full disk never
    leaves a partial file under the final name (and HDF5 never sees a failing disk)."""
    from .atomic import write_bytes
    write_bytes(Path(path), run_image(run, keep, output_rate, impacts, keep_from=keep_from))


def run_image(run: Run, keep: str = "full", output_rate: float | None = None,
              impacts: dict | None = None, finish=None, keep_from: float | None = None) -> bytes:
    """The bytes of the result file save_run writes (``keep_from``: a decimated trajectory
    from that time on, kept_samples' start). ``finish(f, written)`` is called last
    with the open h5py File and {path: values} of every dataset written, as the file gives
    them back (a sweep's worker seals its case file there, hashing what it wrote rather
    than reading each dataset back through h5py)."""
    import io

    import h5py
    run = decimated(run, keep, output_rate, keep_from)
    buffer = io.BytesIO()
    with h5py.File(buffer, "w") as f:
        log = DatasetLog(f)
        _write(log, run)
        if impacts is not None:
            write_impacts(log, impacts)
        if finish is not None:
            finish(f, log.written)
    return buffer.getvalue()


class DatasetLog:
    """An h5py Group that notes the values of each dataset created through it (or through
    the groups it creates) in ``written``: path -> array of the dataset's dtype and shape
    (strings stay str: h5py reads them back as their UTF-8 bytes)."""

    def __init__(self, group, prefix: str = "", written: dict | None = None):
        self._group, self._prefix = group, prefix
        self.written = {} if written is None else written

    def __getattr__(self, name):
        return getattr(self._group, name)

    def __getitem__(self, name):
        return self._group[name]

    def create_dataset(self, name, data, **options):
        ds = self._group.create_dataset(name, data=data, **options)
        values = np.asarray(data)
        if ds.dtype.kind != "O":
            values = values.astype(ds.dtype, copy=False)
        self.written[self._prefix + name] = values.reshape(ds.shape)
        return ds

    def create_group(self, name):
        return DatasetLog(self._group.create_group(name), f"{self._prefix}{name}/",
                          self.written)


def write_impacts(f, impacts: dict, resizable: bool = False) -> None:
    """The impact table's columns as datasets on the dimension "impact" (``resizable``:
    the streamed file appends to them)."""
    n = len(impacts["impact_time"])
    shape = dict(maxshape=(None,), chunks=True) if resizable else {}
    index = f.create_dataset("impact", data=np.arange(n), **(shape or compression(
        np.arange(n))))
    index.make_scale("impact")
    for name, (units, text) in IMPACT_COLUMNS.items():
        data = np.asarray(impacts[name])
        ds = f.create_dataset(name, data=data, **(shape or compression(data)))
        ds.attrs["units"] = units
        ds.attrs["long_name"] = text
        ds.dims[0].attach_scale(index)
    f["impact_impulse"].attrs["arct"] = float(impacts["arct"])


def load_impacts(path: str | Path) -> dict | None:
    """The impact table of a result file (IMPACT_COLUMNS as arrays and "arct"), or None
    when it has none (formats 1 and 2, or a run saved without one)."""
    with _open(Path(path)) as f:
        if "impact_time" not in f:
            return None
        out = {name: np.asarray(f[name][()]) for name in IMPACT_COLUMNS}
        out["arct"] = float(f["impact_impulse"].attrs["arct"])
        return out


def _open(path: Path):
    """The HDF5 file at ``path`` for reading; a streamed file whose writer was killed is
    still marked open for writing (SWMR), and opens as a SWMR reader."""
    import h5py
    try:
        return h5py.File(path, "r")
    except OSError as exc:
        if "already open for write" not in str(exc):
            raise
        return h5py.File(path, "r", swmr=True)


def _write_attributes(f, run: Run) -> None:
    f.attrs["format"] = FORMAT
    f.attrs["format_version"] = FORMAT_VERSION
    f.attrs["status"] = run.status
    f.attrs["message"] = run.message
    f.attrs["failed_mesh"] = run.failed_mesh or ""
    _write_meta(f, run.meta)
    f.attrs["solver"] = json.dumps(run.stats.as_dict(), default=float)


def _write_meta(f, meta: dict) -> None:
    for key, value in meta.items():
        f.attrs[key] = (json.dumps(value) if isinstance(value, (list, dict)) else
                        "" if value is None else _bytes_if_not_utf8(value))


STREAM_CHUNK = 512      # rows of an HDF5 chunk of a streamed file's series
# a series is written compressed when a sample of it shrinks below COMPRESSED_SIZE of its
# bytes: a decimated case's velocities, accelerations and deflection rates (the mantissas
# are noise) shrink to only 93-95 % while their gzip took half of the file's writing time
COMPRESSED_SIZE = 0.9
COMPRESSION_SAMPLE = 2048   # values of a series tried


def compresses(data: np.ndarray) -> bool:
    """Whether gzip level 1 of ``data``'s bytes (shuffled, as the file's filter does) shrinks
    its first COMPRESSION_SAMPLE values below COMPRESSED_SIZE."""
    import zlib
    sample = np.ascontiguousarray(data.reshape(-1)[:COMPRESSION_SAMPLE])
    shuffled = sample.view(np.uint8).reshape(-1, sample.itemsize).T.tobytes()
    return len(zlib.compress(shuffled, 1)) < COMPRESSED_SIZE * len(shuffled)


SMALL_SERIES = 512          # values below which a series is stored as it is


def compression(data: np.ndarray) -> dict:
    """create_dataset's options for ``data``: gzip level 1 with the shuffle filter when it
    is numeric, has SMALL_SERIES values or more and compresses (gzip level 1: within 2 % of
    level 4's size on these float series, 1.5x faster); else none."""
    if data.dtype.kind not in "biuf" or data.size < SMALL_SERIES or not compresses(data):
        return {}
    return dict(compression="gzip", compression_opts=1, shuffle=True)


def _write(f, run: Run, resizable: bool = False, optional: tuple[str, ...] = ()) -> None:
    """``run`` into the open file ``f``; ``resizable``: the series on the time and event
    dimensions can grow (chunked, compressed), for a file written while the run runs."""
    _write_attributes(f, run)
    dims = {"time": run.t, "joint": _strings(run.joint_names),
            "mesh": _strings(run.mesh_names), "load": _strings(run.load_names),
            "event": np.arange(len(run.event_t))}
    growing = ("time", "event") if resizable else ()
    scales = {}
    for name, values in dims.items():
        extra = (dict(maxshape=(None,), chunks=(STREAM_CHUNK,)) if name in growing else
                 compression(values))
        ds = f.create_dataset(name, data=values, **extra)
        ds.make_scale(name)
        scales[name] = ds
    f["time"].attrs["units"] = "s"
    f.create_dataset("joint_unit", data=_strings(run.joint_units))
    f["joint_unit"].dims[0].attach_scale(scales["joint"])
    optional = {name: spec for name, spec in _OPTIONAL_SERIES.items()
                if np.asarray(getattr(run, spec[0])).size or name in optional}
    for name, (attr, dim_names, units, text) in {**_SERIES, **optional}.items():
        data = np.asarray(getattr(run, attr))
        if data.ndim != len(dim_names):
            data = data.reshape(tuple(len(dims[d]) for d in dim_names))
        if dim_names[0] in growing:
            extra = dict(maxshape=(None,) + data.shape[1:],
                         chunks=(STREAM_CHUNK,) + tuple(max(n, 1) for n in data.shape[1:]),
                         compression="gzip", compression_opts=1, shuffle=True)
        else:
            extra = compression(data)
        ds = f.create_dataset(name, data=data, **extra)
        ds.attrs["units"] = units
        ds.attrs["long_name"] = text
        for axis, dim in enumerate(dim_names):
            ds.dims[axis].attach_scale(scales[dim])
    _write_parameters(f, run.parameters, scales)


def _append(f, dim: str, columns: dict) -> None:
    """Append ``columns`` (dataset name: rows) to the resizable datasets of dimension ``dim``
    and to its scale (its values in ``columns[dim]``, or the row numbers)."""
    k = len(next(iter(columns.values())))
    if not k:
        return
    start = f[dim].shape[0]
    columns.setdefault(dim, np.arange(start, start + k))
    for name, values in columns.items():
        ds = f[name]
        ds.resize((start + k,) + ds.shape[1:])
        ds[start:] = np.asarray(values).reshape((k,) + ds.shape[1:])


def _columns(run: Run, dim: str, rows=slice(None)) -> dict:
    """The datasets of dimension ``dim`` ("time" or "event") of ``run``'s rows ``rows``."""
    present = sample_fields(run) if dim == "time" else ()
    series = {**_SERIES, **{name: spec for name, spec in _OPTIONAL_SERIES.items()
                            if spec[0] in present}}
    return {name: np.asarray(getattr(run, attr))[rows]
            for name, (attr, dims, _, _) in series.items() if dims[0] == dim} | (
        {"time": np.asarray(run.t)[rows]} if dim == "time" else {})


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
        f = _open(path)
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
                    if key in ("speed_rpm", "keep_rate", "keep_from"):
                        meta[key] = None if value == "" else float(value)
            meta.setdefault("keep", "full")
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


INCOMPLETE = ("incomplete: the run stopped before it finished (killed?); the file holds "
              "what was written until then")


class StreamedRunFile:
    """A result file (format 3) written while the run runs: ``append`` the Run pieces of
    simulate's sink in order (the samples ``keep`` keeps, every contact change) and rows of
    the impact table, then ``finish`` with the last piece (status, message, statistics,
    meta). Written under its final name as a SWMR file and flushed whenever a series has
    STREAM_CHUNK new rows (whole HDF5 chunks: a SWMR writer never frees the space of a
    chunk it rewrites), so a run killed on the way leaves a readable file (load_run opens
    it) with status -1 and the message INCOMPLETE, holding all but the last < STREAM_CHUNK
    rows of each series; a run that raised, with "crashed at t = ...: <error>"."""

    def __init__(self, path: str | Path, keep: str = "full", output_rate: float | None = None,
                 arct: float = float("nan")):
        self.path, self.keep, self.arct = Path(path), keep, float(arct)
        self.rate = check_keep(keep, output_rate)
        self.f = None
        self.last_bin = -np.inf
        self.last = None        # the last sample seen and not kept (a 1-sample Run)
        self.t0 = self.t_last = None
        self.pending = {"time": [], "event": [], "impact": []}   # column dicts not written

    def __repr__(self) -> str:
        return f"StreamedRunFile({self.path}, keep={self.keep}, t = {self.t_last})"

    def _start(self, piece: Run) -> None:
        import h5py
        empty = dataclasses_replace(select_rows(piece, slice(0, 0)), status=-1,
                                    message=INCOMPLETE,
                                    meta={**piece.meta, "keep": self.keep,
                                          "keep_rate": self.rate},
                                    **{n: getattr(piece, n)[:0] for n in EVENT_SERIES})
        self.f = h5py.File(self.path, "w", libver="latest")
        present = sample_fields(piece)
        _write(self.f, empty, resizable=True, optional=tuple(
            name for name, (attr, *_) in _OPTIONAL_SERIES.items() if attr in present))
        write_impacts(self.f, {**{n: np.zeros(0) for n in IMPACT_COLUMNS}, "arct": self.arct},
                      resizable=True)
        self.f.swmr_mode = True
        self.t0 = float(piece.t[0])

    def _queue(self, dim: str, columns: dict, final: bool = False) -> None:
        """Write the whole STREAM_CHUNKs of the rows of ``dim`` queued so far (all with
        ``final``)."""
        queue = self.pending[dim]
        if columns and len(next(iter(columns.values()))):
            queue.append(columns)
        n = sum(len(next(iter(c.values()))) for c in queue)
        take = n if final else n - n % STREAM_CHUNK
        if not take:
            return
        joined = {name: np.concatenate([c[name] for c in queue]) for name in queue[0]}
        _append(self.f, dim, {name: v[:take] for name, v in joined.items()})
        self.pending[dim] = [{name: v[take:] for name, v in joined.items()}] if take < n else []
        self.f.flush()

    def append(self, piece: Run) -> None:
        if self.f is None:
            self._start(piece)
        n = len(piece.t)
        if self.keep == "full":
            rows = np.arange(n)
        elif self.keep == "metrics":
            rows = np.arange(min(n, 1) if self.t_last is None else 0)
        else:
            rows, self.last_bin = kept_rows(piece.t, self.t0, self.rate, self.last_bin)
        self._queue("time", _columns(piece, "time", rows))
        self._queue("event", _columns(piece, "event"))
        if n:
            self.t_last = float(piece.t[-1])
            self.last = None if rows.size and rows[-1] == n - 1 else select_rows(
                piece, slice(n - 1, n))

    def append_impacts(self, columns: dict) -> None:
        """Rows of the impact table (IMPACT_COLUMNS; made with the file's ARCT)."""
        self._queue("impact", {name: np.asarray(columns[name]) for name in IMPACT_COLUMNS})

    def finish(self, final: Run) -> None:
        """The last piece (simulate's returned Run): its samples, the last sample of the run
        in any case, and its status, message, statistics and meta as the file's."""
        self.append(final)
        if self.last is not None:
            self._queue("time", _columns(self.last, "time"))
        for dim in self.pending:
            self._queue(dim, {}, final=True)
        self._close(final)

    def crashed(self, error: BaseException) -> None:
        """Close after ``error`` ended the run: status -1, what was written kept (and the
        rows still queued)."""
        if self.f is None:
            return
        try:
            for dim in self.pending:
                self._queue(dim, {}, final=True)
        finally:
            message = f"crashed at t = {self.t_last:.9g} s: {type(error).__name__}: {error}"
            self._close(None, message)

    def _close(self, final: Run | None, message: str = "") -> None:
        import h5py
        self.f.close()
        self.f = None
        with h5py.File(self.path, "r+") as f:
            if final is None:
                f.attrs["message"] = message
            else:
                _write_attributes(f, dataclasses_replace(
                    final, meta={**final.meta, "keep": self.keep, "keep_rate": self.rate}))
