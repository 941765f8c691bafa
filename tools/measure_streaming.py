"""The measurements of docs/performance.md (issue 18): long runs in bounded memory, bytes per
case file, and the scheduler overhead per case on a local Dask cluster of 2 workers.

    python tools/measure_streaming.py memory 100 [--keep decimated] [--chunk-rows 256]
    python tools/measure_streaming.py casefile [--keep decimated]
    python tools/measure_streaming.py dask [--cases 24]

Each prints one line; run one at a time on a quiet machine (they time themselves).
"""
from __future__ import annotations

import argparse
import os
import resource
import shutil
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
ENGINE = ROOT / "urdf" / "timing_train_i6.urdf"
IDLER = ROOT / "urdf" / "idler_6dof.urdf"


def peak_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def memory(cycles: float, keep: str, chunk_rows: int | None, folder: Path) -> str:
    import engine_model as em
    from engine_model.streaming import CHUNK_ROWS, simulate_to_file
    chunk_rows = CHUNK_ROWS if chunk_rows is None else chunk_rows
    model = em.load_model(ENGINE)
    em.simulate(model, 1e-6, speed_rpm=1200, check=False)      # the compiled loop loaded
    before = peak_mb()
    started = time.perf_counter()
    out = simulate_to_file(model, folder / "run.h5", keep=keep, speed_rpm=1200, cycles=cycles,
                           chunk_rows=chunk_rows, check=False)
    wall = time.perf_counter() - started
    return (f"{cycles:g} cycles, keep {keep}, chunks of {chunk_rows}: {wall:.1f} s, "
            f"{out.stats['nsteps']} steps, {out.stats['contact_changes']} contact changes, "
            f"file {os.path.getsize(out.path)} B, before {before:.1f} MB, peak {peak_mb():.1f} "
            f"MB, the run {peak_mb() - before:.1f} MB")


def casefile(keep: str, folder: Path) -> str:
    import engine_model as em
    from engine_model.sweep import sweep
    df = sweep(ENGINE, phases={"fip": [0.0]}, speeds=[1200.0], cycles=1, settle=1,
               out=folder / "sweep", workers=1, solver={"keep": keep}, progress=False)
    path = folder / "sweep" / df["file"][0]
    run = em.load_run(path)
    return (f"keep {keep}: {os.path.getsize(path)} B, {len(run.t)} samples, "
            f"{len(run.event_t)} contact changes, total {df['impulse_total'][0]!r} N s")


def dask(cases: int, folder: Path) -> str:
    from dask.distributed import LocalCluster
    from engine_model.sweep import sweep
    short = dict(t_end=0.03, window=(0.005, 0.03), progress=False)
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                      dashboard_address=None) as cluster:
        run = dict(scheduler=cluster.scheduler_address, **short)
        sweep(IDLER, phases={"T1": [1.0, 2.0, 3.0, 4.0]}, out=folder / "warm", **run)
        started = time.perf_counter()
        df = sweep(IDLER, phases={"T1": list(np.linspace(0, 350, cases))},
                   out=folder / "run", **run)
        wall = time.perf_counter() - started
    busy = float(df["wall_time"].sum())
    return (f"{cases} cases on 2 Dask workers: {wall:.2f} s wall, {busy:.2f} s of case "
            f"compute, overhead {(2 * wall - busy) / cases * 1e3:.0f} ms per case")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("what", choices=["memory", "casefile", "dask"])
    parser.add_argument("cycles", nargs="?", type=float, default=10.0)
    parser.add_argument("--keep", default="decimated")
    parser.add_argument("--chunk-rows", type=int, default=None,
                        help="samples per chunk (default: streaming.CHUNK_ROWS)")
    parser.add_argument("--cases", type=int, default=24)
    args = parser.parse_args()
    folder = Path(tempfile.mkdtemp(prefix="engine-model-measure-"))
    try:
        if args.what == "memory":
            print(memory(args.cycles, args.keep, args.chunk_rows, folder))
        elif args.what == "casefile":
            print(casefile(args.keep, folder))
        else:
            print(dask(args.cases, folder))
    finally:
        shutil.rmtree(folder, ignore_errors=True)


if __name__ == "__main__":
    main()
