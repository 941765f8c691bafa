"""Running the countermeasure study (engine_model/countermeasures.py builds its variants):
one resumable sweep over the speeds per variant, its losses from the case files, the table
(parquet, CSV, markdown), the verdict and the plots.

Confidence: each case measures its impact impulse per engine cycle (``cycles="auto"``: until
the total's 95 % interval is within ``ci`` of its mean); the table gives each mesh's mean per
cycle with its interval (engine_model.confidence.interval, as the sweep summary computes it).
A variant's sample over the speeds is its per-cycle total summed over the speeds (cycle i of
every speed, as many cycles as the shortest case: engine_model.study.cycle_samples), and a
remedy is quieter than the baseline when Welch's interval of the difference excludes 0.
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .countermeasure_report import write_outputs
from .countermeasures import TITLES, VARIANTS, PendingVariant, pending_reason, prepare
from .errors import EngineModelError
from .losses import PARTS, dissipation_by_kind



@dataclass(frozen=True)
class CountermeasureResult:
    table: object                 # pandas DataFrame: one row per variant and speed
    variants: dict                # name -> per-variant summary (dict)
    pending: dict                 # name -> why it did not run
    verdict: str
    files: list


def case_losses(folder: Path, row, model) -> dict:
    """The case's dissipated power by kind (W, over the window its file keeps), cached in
    ``folder/losses/<case id>.json`` beside the case files."""
    from .atomic import write_text
    from .results import load_run
    cache = folder / "losses" / f"{row['case_id']}.json"
    if cache.is_file():
        try:
            return json.loads(cache.read_text())
        except ValueError:
            pass
    run = load_run(folder / row["file"])
    energy = dissipation_by_kind(model.with_speed(float(row["speed_rpm"])), run)
    out = {k: energy[k] / energy["duration"] for k in PARTS + ("total",)}
    out["duration"] = energy["duration"]
    cache.parent.mkdir(exist_ok=True)
    write_text(cache, json.dumps(out, allow_nan=False) + "\n")
    return out


def variant_rows(variant, df, folder: Path, meshes) -> list[dict]:
    from .loader import load_model
    from .sweep import read_case_meta
    model = load_model(variant.urdf)
    rows = []
    for _, r in df.iterrows():
        # the case file's wall time (reading the model and simulating; not the worker's
        # start-up, the rating and storing): the same whether computed now or resumed
        wall = (float(read_case_meta(folder / r["file"])["wall_time"]) if r["status"] == "ok"
                else float(r["wall_time"]))
        row = dict(variant=variant.name, speed_rpm=float(r["speed_rpm"]), status=r["status"],
                   cycles=int(r["cycles"]), wall_time=wall,
                   simulated=float(r["t_end"]), impulse_total_cycles=r["impulse_total_cycles"])
        for m in meshes + ["total"]:
            for suffix in ("mean", "ci_low", "ci_high"):
                key = f"impulse_{m}_{suffix}"
                row[key] = float(r[key]) if key in r else np.nan
        losses = case_losses(folder, r, model) if r["status"] == "ok" else {}
        for kind in PARTS + ("total",):
            row[f"loss_{kind}"] = float(losses.get(kind, np.nan))
        rows.append(row)
    return rows


def summarise(table, name: str, p_seconds: float | None) -> dict:
    """A variant over its speeds: the per-cycle total summed over speeds with its interval,
    its difference from the baseline's, mean losses, run time."""
    from .confidence import difference, interval
    from .study import cycle_samples
    ok = table[(table["status"] == "ok")]
    mine = ok[ok["variant"] == name]
    both = ok[ok["variant"].isin([name, "baseline"])].assign(
        which=lambda d: (d["variant"] == name).astype(float))
    common = set(mine["speed_rpm"]) & set(ok[ok["variant"] == "baseline"]["speed_rpm"])
    samples = cycle_samples(both[both["speed_rpm"].isin(common)], "which")
    out = dict(title=TITLES[name], speeds=len(mine), cases=int((table["variant"] == name).sum()),
               wall_time=float(table[table["variant"] == name]["wall_time"].sum()),
               simulated=float(mine["simulated"].sum()))
    out["wall_per_simulated_s"] = out["wall_time"] / out["simulated"] if out["simulated"] else math.nan
    if p_seconds:
        out["wall_time_P"] = out["wall_time"] / p_seconds
    for kind in PARTS + ("total",):
        out[f"loss_{kind}"] = float(mine[f"loss_{kind}"].mean()) if len(mine) else math.nan
    mine_sample = samples.get(1.0)
    if mine_sample is not None and len(mine_sample) >= 2:
        iv = interval(mine_sample)
        out.update(total=iv.mean, total_low=iv.low, total_high=iv.high, n=iv.n)
        base = samples.get(0.0)
        if name != "baseline" and base is not None and len(base) >= 2:
            d, low, high = difference(mine_sample, base)
            out.update(change=d / float(np.mean(base)), diff_low=low, diff_high=high,
                       told_apart=bool(low > 0 or high < 0))
    elif mine_sample is not None and len(mine_sample):
        out.update(total=float(mine_sample[0]), n=1)
    return out


def countermeasure_study(spec, speeds, *, out, variants=None, cycles="auto", settle=1.0,
                         ci: float | None = None, max_cycles: int | None = None,
                         workers: int | None = None, scheduler: str | None = None,
                         solver: dict | None = None, progress: bool | None = None,
                         p_seconds: float | None = None) -> CountermeasureResult:
    """Run (or resume) the study of ``spec`` (urdf/timing_train_i6.toml) at ``speeds`` (rpm)
    into ``out``. ``variants``: names from VARIANTS (default: all, pending ones reported);
    a pending variant named here is a PendingVariant error. ``p_seconds``: the machine's P
    (docs/performance.md) to give run times in P too. The case files keep every sample
    (solver "keep": "full" unless given): the losses are integrated over them, and a
    decimated record (2000 samples/s) would leave several watts to the "rest"."""
    import pandas as pd
    from .sweep import sweep
    named = variants is not None
    chosen = list(VARIANTS if variants is None else variants)
    bad = [v for v in chosen if v not in VARIANTS]
    if bad:
        raise EngineModelError(f"unknown variant '{bad[0]}'; choose from {', '.join(VARIANTS)}")
    if "baseline" not in chosen:
        chosen.insert(0, "baseline")         # every remedy is rated against it
    early = {v: pending_reason(v) for v in chosen if named and pending_reason(v)}
    if early:                       # before anything is written
        name = next(iter(early))
        raise PendingVariant(f"variant '{name}': {early[name]}")
    out = Path(out)
    built = prepare(spec, out, chosen)
    pending = {v.name: v.pending for v in built if v.pending}
    if named and pending:
        name = next(n for n in chosen if n in pending)
        raise PendingVariant(f"variant '{name}': {pending[name]}")
    rows, meshes = [], []
    frames = {}
    for variant in (v for v in built if not v.pending):
        folder = out / "runs" / variant.name
        df = sweep(variant.urdf, speeds=list(speeds), cycles=cycles, settle=settle, out=folder,
                   workers=workers, scheduler=scheduler,
                   solver={"keep": "full", **(solver or {})}, progress=progress,
                   ci=ci, max_cycles=max_cycles)
        frames[variant.name] = (variant, df, folder)
        for m in df.attrs.get("engine_model.sweep", {}).get("meshes", []):
            if m not in meshes:
                meshes.append(m)
    for variant, df, folder in frames.values():
        rows += variant_rows(variant, df, folder, meshes)
    table = pd.DataFrame(rows)
    summary = {name: summarise(table, name, p_seconds) for name in frames}
    verdict, files = write_outputs(out, table, summary, pending, meshes, built, speeds, cycles)
    return CountermeasureResult(table, summary, pending, verdict, files)

