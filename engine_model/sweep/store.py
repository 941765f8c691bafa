"""The sweep folder: case files, failure records, summary and manifest; one writer at a time.

Layout of DIR (docs/rattle.md#sweeps):
    cases/<id>.h5          one Run per finished case (solver failures too, status -1)
    cases/<id>.error.json  a case that raised, timed out or kept killing its worker
    summary.parquet/.csv   one row per case: parameters, impact impulse, status, wall time
    sweep.json             the manifest: model, grid, solver and metric settings
Every file is written atomically (a temporary file and a rename); temporary files left by a
killed driver are removed by the next one, which holds DIR/.sweep.lock.
"""
from __future__ import annotations

import json
import math
import os
import time
from pathlib import Path

import numpy as np

from ..errors import EngineModelError
from .casefile import read_case_meta
from .plan import RETRYABLE, STATUSES, Case, SweepError, SweepPlan, one_line
from .worker import case_metrics

SUMMARY_METADATA_KEY = b"engine_model.sweep"
SUMMARY_FILES = ("summary.parquet", "summary.csv", "sweep.json")


def _json_ready(value):
    """NaN and infinities as null: JSON has no such numbers."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: _json_ready(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_json_ready(v) for v in value]
    return value


def _number(value) -> float:
    return float("nan") if value is None else float(value)


def cycle_statistics(per_cycle: dict | None, meshes) -> dict:
    """Summary columns of the per-cycle impulses: ``cycles`` (how many were measured), and
    for each mesh and the total the mean, standard deviation and 95 % interval (N s;
    engine_model.confidence.interval; NaN with fewer than 2 cycles), and the total's
    values per cycle (``impulse_total_cycles``, ';'-joined, as the case file stores them)."""
    from ..confidence import interval
    row = {"cycles": 0 if per_cycle is None else len(per_cycle["total"])}
    for name in list(meshes) + ["total"]:
        values = None if per_cycle is None else per_cycle[name]
        stats = (np.nan,) * 4
        if values is not None and len(values) >= 2:
            iv = interval(values)
            stats = (iv.mean, iv.sd, iv.low, iv.high)
        elif values:
            stats = (values[0], np.nan, np.nan, np.nan)
        for suffix, value in zip(("mean", "sd", "ci_low", "ci_high"), stats):
            row[f"impulse_{name}_{suffix}"] = float(value)
    row["impulse_total_cycles"] = ("" if per_cycle is None else
                                   ";".join(repr(float(v)) for v in per_cycle["total"]))
    return row


def file_metrics(path: Path, run, settings: dict, window, cycles) -> dict | None:
    """The case metrics with ``settings`` from the case file at ``path`` (``run``, loaded):
    from its impact table if made with settings' ARCT, from every sample if it keeps them,
    else None."""
    from ..impact_table import table_metrics
    from ..results import load_impacts
    table = load_impacts(path)
    if table is not None and table["arct"] == float(settings["arct"]):
        return table_metrics(table, run.mesh_names, run.parameters.contact_kind, settings,
                             window, cycles)
    if run.meta.get("keep", "full") != "full":
        return None
    return case_metrics(run, settings, window, cycles)


class Store:
    """DIR of one sweep plan, locked for this process while it is open."""

    def __init__(self, out: Path, plan: SweepPlan):
        self.out = Path(out)
        self.cases_dir = self.out / "cases"
        self.plan = plan
        try:
            self.cases_dir.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise SweepError(f"cannot create '{self.cases_dir}': {exc.strerror}") from None
        for folder in (self.out, self.cases_dir):
            if not os.access(folder, os.W_OK | os.X_OK):
                raise SweepError(f"'{folder}' is not writable: a sweep folder must be, also "
                                 f"to resume it")
        self._lock_file = None
        self._lock()
        # left by a killed driver; ours alone (we hold the lock)
        stale = list(self.cases_dir.glob(".*.tmp"))
        for name in SUMMARY_FILES:
            stale += self.out.glob(f".{name}.*.tmp")
        for path in stale:
            path.unlink(missing_ok=True)
        self.rows: dict[str, dict] = {}
        self.last_write = 0.0

    def _lock(self):
        try:
            import fcntl
        except ImportError:
            return
        path = self.out / ".sweep.lock"
        try:
            handle = open(path, "a+")
        except OSError as exc:
            raise SweepError(f"cannot open '{path}': {exc.strerror} (a sweep folder must be "
                             f"writable, also to resume it)") from None
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            handle.close()
            raise SweepError(f"'{self.out}' is in use by another running sweep") from None
        self._lock_file = handle

    def close(self):
        if self._lock_file is not None:
            self._lock_file.close()
            self._lock_file = None

    def h5_path(self, case: Case) -> Path:
        return self.cases_dir / f"{case.case_id}.h5"

    def error_path(self, case: Case) -> Path:
        return self.cases_dir / f"{case.case_id}.error.json"

    # -- reading back ------------------------------------------------------------------
    def existing(self, case: Case, retry_failed: bool) -> dict | None:
        """The summary row of a finished case, or None when it must be computed. A case file
        is finished when it verifies (its data hash as sealed), its sweep_case record names
        this case and its metrics are there (or can be computed again from the Run it
        holds); otherwise it is recomputed (and replaced atomically)."""
        path = self.h5_path(case)
        if path.is_file():
            try:
                meta = read_case_meta(path, verify=True)
                row = (self.row_from_file(case, path, meta)
                       if meta.get("case_id") == case.case_id else None)
            except EngineModelError:
                row = None
            if row is not None and not (retry_failed and row["status"] in RETRYABLE):
                return row
        epath = self.error_path(case)
        if epath.is_file() and not retry_failed:
            try:
                record = json.loads(epath.read_text())
            except (OSError, ValueError):
                return None
            if record.get("case_id") == case.case_id and record.get("status") in STATUSES:
                return self.row_from_record(case, record)
        return None

    def row_from_file(self, case: Case, path: Path, meta: dict) -> dict:
        """The row of a stored case: its stored metrics when they were made with this sweep's
        settings, else computed again from what the file keeps (which also checks that it
        loads): its impact table when it was made with this ARCT (other v_min, f_min), else
        its Run if it keeps every sample; None (computed again) otherwise."""
        from ..results import load_run
        row = self._base_row(case)
        row.update(attempts=int(meta.get("attempt", 1)),
                   wall_time=_number(meta.get("wall_time")),
                   file=str(path.relative_to(self.out)))
        stored = meta.get("metrics")
        settings = self.plan.metric_settings()
        if stored is None or stored.get("settings") != settings or "per_cycle" not in stored:
            run = load_run(path)
            if run.status != 0:
                row.update(status="failed", message=" ".join(run.message.split()))
                return row
            if self.plan.timing.get("cycles") == "auto":
                return None     # its file keeps the last cycle only: computed again
            cycles = self.plan.timing.get("cycles")
            stored = file_metrics(path, run, settings, case.window,
                                  cycles if isinstance(cycles, float) else None)
            if stored is None:
                return None
        if "error" in stored:
            row.update(status="error", message=stored["error"])
            return row
        for mesh in self.plan.mesh_names:
            row[f"impulse_{mesh}"] = stored["impulse"][mesh]
            row[f"impacts_{mesh}"] = stored["counts"][mesh]
        row["impulse_total"] = stored["impulse"]["total"]
        row.update(cycle_statistics(stored["per_cycle"], self.plan.mesh_names))
        if "window" in stored:      # cycles="auto": the cycles it took
            row.update(t_end=stored["window"][1], window_end=stored["window"][1])
        row.update(status="ok", message="")
        return row

    def row_from_record(self, case: Case, record: dict) -> dict:
        row = self._base_row(case)
        row.update(status=record["status"], message=record.get("message", ""),
                   wall_time=_number(record.get("wall_time")),
                   attempts=int(record.get("attempt", 1)), file="")
        return row

    def _base_row(self, case: Case) -> dict:
        row = dict(case_id=case.case_id)
        if self.plan.samples is not None:
            row["build"] = case.build
        for key, value in case.vary:
            row[f"vary_{key}"] = value
        for load, deg in case.phases:
            row[f"phase_{load}"] = deg
        if case.speed_rpm is not None:
            row["speed_rpm"] = case.speed_rpm
        row.update(t_end=case.t_end, window_start=case.window[0], window_end=case.window[1])
        for mesh in self.plan.mesh_names:
            row[f"impulse_{mesh}"] = np.nan
        row["impulse_total"] = np.nan
        for mesh in self.plan.mesh_names:
            row[f"impacts_{mesh}"] = -1
        row.update(cycle_statistics(None, self.plan.mesh_names))
        row.update(status="", message="", wall_time=np.nan, attempts=0, file="")
        return row

    # -- writing -----------------------------------------------------------------------
    def finish(self, case: Case, record: dict) -> dict:
        """Store a case's record: its case file, or its failure record (JSON, no NaN)."""
        from ..atomic import write_bytes, write_text
        data = record.pop("h5", None)
        if data is not None:
            path = self.h5_path(case)
            write_bytes(path, data)
            self.error_path(case).unlink(missing_ok=True)
            if record["status"] == "failed":
                row = self.row_from_record(case, record)
                row.update(file=str(path.relative_to(self.out)),
                           message=" ".join(row["message"].split()))
            else:
                meta = record.get("case_meta") or read_case_meta(path)
                row = self.row_from_file(case, path, meta)
            row["wall_time"] = float(record.get("wall_time", row["wall_time"]))
        else:
            record = {k: v for k, v in record.items() if k not in ("pid", "case_meta")}
            record.update(params=case.params())
            write_text(self.error_path(case),
                       json.dumps(_json_ready(record), indent=1, allow_nan=False) + "\n")
            row = self.row_from_record(case, record)
        self.rows[case.case_id] = row
        return row

    def frame(self):
        import pandas as pd
        rows = [self.rows[c.case_id] for c in self.plan.cases if c.case_id in self.rows]
        columns = list(self._base_row(self.plan.cases[0]).keys()) if self.plan.cases else []
        df = pd.DataFrame(rows, columns=columns)
        for mesh in self.plan.mesh_names:
            df[f"impacts_{mesh}"] = df[f"impacts_{mesh}"].astype("int64")
        df["cycles"] = df["cycles"].astype("int64")
        if "build" in df:
            df["build"] = df["build"].astype("int64")
        df["attempts"] = df["attempts"].astype("int64")
        df.attrs["engine_model.sweep"] = self.manifest()
        return df

    def manifest(self) -> dict:
        m = self.plan.manifest()
        m["summary_rows"] = len(self.rows)
        return m

    def write_summary(self):
        import pyarrow as pa
        import pyarrow.parquet as pq
        from ..atomic import write_bytes, write_text
        df = self.frame()
        manifest = self.manifest()
        # pandas deep-copies attrs (the manifest) into every column it hands out: without
        # them, writing the summary took the driver 0.1-0.3 s of CPU more each time
        attrs, df.attrs = df.attrs, {}
        table = pa.Table.from_pandas(df, preserve_index=False)
        meta = dict(table.schema.metadata or {})
        meta[SUMMARY_METADATA_KEY] = json.dumps(manifest).encode()
        table = table.replace_schema_metadata(meta)
        sink = pa.BufferOutputStream()
        pq.write_table(table, sink)
        write_bytes(self.out / "summary.parquet", sink.getvalue().to_pybytes())
        write_text(self.out / "summary.csv", df.to_csv(index=False, float_format="%.17g"))
        df.attrs = attrs
        write_text(self.out / "sweep.json", json.dumps(manifest, indent=1) + "\n")
        self.last_write = time.monotonic()
        return df


def read_summary(out: str | Path):
    """The summary DataFrame of a sweep folder and its manifest (``df.attrs``)."""
    import pyarrow.parquet as pq
    path = Path(out) / "summary.parquet"
    if not path.is_file():
        raise SweepError(f"{out}: no summary.parquet (not a sweep folder, or not run yet)")
    try:
        table = pq.read_table(path)
    except Exception as exc:
        raise SweepError(f"{path}: cannot read ({one_line(exc)})") from None
    df = table.to_pandas()
    meta = (table.schema.metadata or {}).get(SUMMARY_METADATA_KEY)
    df.attrs["engine_model.sweep"] = json.loads(meta) if meta else {}
    return df
