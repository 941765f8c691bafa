"""Commands of studies: ``sweep``, ``plot-sweep``, ``study fip-phasing``."""
from __future__ import annotations

import math
import time
import warnings
from pathlib import Path

import click

from ..errors import EngineModelError
from .base import parse_window
from .base import arct_option as _arct
from .base import f_min_option as _f_min
from .base import v_min_option as _v_min

keep_option = click.option(
    "--keep", type=click.Choice(["decimated", "full", "metrics"]), default=None,
    help="Samples case files keep: a trajectory (decimated: the last measured cycle, 180 "
         "samples of it, with --cycles; 2000 per second with --t-end), every one (full), or "
         "the first and last (metrics); always the contact changes, the impacts and the "
         "metrics [default: decimated].")
keep_rate_option = click.option(
    "--keep-rate", type=float, default=None,
    help="Samples per second a decimated case file keeps, over the whole window [default: "
         "180 per engine cycle of the last one with --cycles, 2000 with --t-end].")


@click.command("sweep")
@click.argument("model", type=click.Path(dir_okay=False))
@click.option("--phase", "phases", multiple=True, metavar="LOAD=START:STOP:STEP",
              help="Phases (deg) of a load; STOP included; or LOAD=a,b,c. Repeatable.")
@click.option("--speed", default=None, metavar="START:STOP:STEP",
              help="Engine speeds (rpm) of the model's drive; or a,b,c.")
@click.option("--t-end", type=float, default=None, help="Run length (s).")
@click.option("--vary", "varies", multiple=True, metavar="NAME.ATTR=SPEC",
              help="Any numeric attribute of a mesh (backlash, stiffness, damping, "
                   "damping_ratio), bearing joint (stiffness, damping), load (scale, phase) "
                   "or link (mass, izz); SPEC START:STOP:STEP, a,b,c, normal(MEAN,SD) or "
                   "uniform(LO,HI) (with --samples, --seed). Repeatable.")
@click.option("--samples", type=int, default=None,
              help="Builds drawn from the --vary distributions.")
@click.option("--seed", type=int, default=None,
              help="Seed of the draws (numpy default_rng): same seed, same cases.")
@click.option("--cycles", default=None, metavar="N|auto",
              help="Engine cycles (4 pi rad of the drive joint) analysed per run, or auto: "
                   "until the 95 % interval of the total impulse is within --ci of its mean.")
@click.option("--ci", type=float, default=None,
              help="With --cycles auto: interval half width / mean to reach [default: 0.05].")
@click.option("--max-cycles", type=int, default=None,
              help="With --cycles auto: measured cycles at most [default: 30].")
@click.option("--settle", type=float, default=None,
              help="Engine cycles run before the analysed ones [default: 1].")
@click.option("--window", default=None,
              help="Analysis window T0:T1 (s) with --t-end [default: T_END/2:T_END].")
@click.option("-o", "--out", type=click.Path(file_okay=False), required=True,
              help="Output folder (created; re-running resumes it).")
@click.option("--workers", type=int, default=None, help="Local worker processes [default: CPUs].")
@click.option("--scheduler", default=None, envvar="DASK_SCHEDULER_ADDRESS",
              help="Dask scheduler address (or $DASK_SCHEDULER_ADDRESS) [default: local].")
@click.option("--case-timeout", type=float, default=None, help="Time limit per case (s).")
@click.option("--max-retries", type=int, default=2, show_default=True,
              help="Reruns of a case whose worker process died.")
@click.option("--retry-failed", is_flag=True, help="Recompute failed and timed-out cases.")
@_arct
@_v_min
@_f_min
@click.option("--rtol", type=float, default=None, help="Solver rtol [default: 1e-6].")
@click.option("--atol", type=float, default=None, help="Solver atol [default: rtol*1e-6].")
@click.option("--method", default=None, help="Solver method [default: DOP853].")
@click.option("--max-step", type=float, default=None, help="Largest solver step (s).")
@click.option("--backend", type=click.Choice(["auto", "scipy", "compiled"]), default=None,
              help="Stepping loop [default: auto: compiled when numba is installed].")
@click.option("--record", type=click.Choice(["window", "all"]), default=None,
              help="What case files keep: the measured window, or also the settling part "
                   "[default: window].")
@keep_option
@keep_rate_option
@click.option("--progress/--no-progress", default=None,
              help="Progress bar on stderr [default: when stderr is a terminal].")
@click.option("--allow-outside", is_flag=True,
              help="Let the model reference files outside its folder tree.")
def sweep(model, phases, speed, t_end, varies, samples, seed, cycles, ci, max_cycles, settle,
          window, out, workers, scheduler, case_timeout, max_retries, retry_failed, arct,
          v_min, f_min, rtol, atol, method, max_step, backend, record, keep, keep_rate,
          progress, allow_outside) -> None:
    """Simulate MODEL over a grid of load phases (and engine speeds) into OUT, and summarise
    the impact impulse of each case (OUT/summary.parquet, .csv). Re-running resumes."""
    from ..sweep import (AllCasesFailed, SweepInterrupted, SweepWarning, parse_phase_option,
                        parse_values)
    from ..sweep.plan import parse_cycles
    from ..sweep import sweep as run_sweep
    grid = repeated_option(phases, parse_phase_option, "--phase")
    speeds = parse_values(speed, "--speed") if speed is not None else None
    vary = vary_option(varies)
    solver = {k: v for k, v in dict(rtol=rtol, atol=atol, method=method,
                                   max_step=max_step, backend=backend,
                                   record=record, keep=keep,
                                   keep_rate=keep_rate).items() if v is not None}
    started = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SweepWarning)     # said below, as an error
        try:
            df = run_sweep(model, grid, speeds, t_end=t_end, cycles=parse_cycles(cycles),
                           settle=settle, vary=vary, samples=samples, seed=seed, ci=ci,
                           max_cycles=max_cycles,
                           window=parse_window(window), out=out, workers=workers,
                           scheduler=scheduler, case_timeout=case_timeout,
                           max_retries=max_retries, retry_failed=retry_failed, arct=arct,
                           v_min=v_min, f_min=f_min, solver=solver, progress=progress,
                           allow_outside=allow_outside)
        except SweepInterrupted as exc:
            click.echo(f"engine-model: {exc}", err=True)
            raise SystemExit(143 if exc.how.startswith("terminated") else 130) from None
    click.echo(summary_table(df))
    click.echo(f"{len(df)} cases in {time.perf_counter() - started:.1f} s; wrote "
               f"{Path(out) / 'summary.parquet'} and summary.csv")
    if len(df) and not (df["status"] == "ok").any():
        first = df.iloc[0]
        raise AllCasesFailed(f"all {len(df)} cases failed (first: {first['status']}: "
                         f"{first['message']}); see {Path(out) / 'summary.csv'}")


def repeated_option(texts, parse, flag: str) -> dict:
    """A repeated ``KEY=SPEC`` option as {KEY: parse(text)[1]}, each key once."""
    out = {}
    for text in texts:
        key, spec = parse(text)
        if key in out:
            raise EngineModelError(f"{flag} {key} given twice")
        out[key] = spec
    return out


def vary_option(texts) -> dict:
    """Repeated ``--vary NAME.ATTR=SPEC`` as {NAME.ATTR: values or Distribution}."""
    from ..sweep.plan import parse_vary_option
    return repeated_option(texts, parse_vary_option, "--vary")


def summary_table(df) -> str:
    """A plain-text table of a sweep summary: parameters, impulse per mesh, status."""
    manifest = df.attrs.get("engine_model.sweep", {})
    metrics = manifest.get("metrics", {})
    meshes = manifest.get("meshes", [])
    params = [c for c in df.columns if c.startswith(("vary_", "phase_"))] + (
        ["speed_rpm"] if "speed_rpm" in df.columns else [])
    lines = []
    if metrics:
        lines.append(f"impact impulse (N s): ARCT = {metrics['arct'] * 1e3:g} ms, v_min = "
                     f"{metrics['v_min']:g} m/s, f_min = {metrics['f_min']:g} N, window "
                     f"{df['window_start'].iloc[0]:g} .. {df['window_end'].iloc[0]:g} s"
                     + ("" if df["window_start"].nunique() == 1 else " (first case)"))
    head = "".join(f"{p.removeprefix('phase_').removeprefix('vary_'):>10} " for p in params)
    head += "".join(f"{m:>12}" for m in meshes) + f"{'total':>12}{'per cycle':>12}{'+-95%':>10}{'cycles':>7}  status"
    lines.append(head)
    for _, row in df.iterrows():
        line = "".join(f"{row[p]:>10.4g} " for p in params)
        for m in meshes + ["total"]:
            v = row[f"impulse_{m}"]
            line += f"{'-':>12}" if (isinstance(v, float) and math.isnan(v)) else f"{v:>12.5g}"
        mean = row["impulse_total_mean"]
        half = 0.5 * (row["impulse_total_ci_high"] - row["impulse_total_ci_low"])
        line += f"{'-':>12}" if math.isnan(mean) else f"{mean:>12.5g}"
        line += f"{'-':>10}" if math.isnan(half) else f"{half:>10.3g}"
        line += f"{row['cycles']:>7d}  {row['status']}"
        if row["status"] != "ok" and row["message"]:
            line += f": {row['message']}"
        lines.append(line)
    ok = df[df["status"] == "ok"]
    if len(ok) > 1:
        best, worst = ok.loc[ok["impulse_total"].idxmin()], ok.loc[ok["impulse_total"].idxmax()]

        def name(r):
            text = ", ".join(f"{p.removeprefix('phase_')} {r[p]:g}" for p in params)
            return text or r["case_id"]
        lines.append(f"lowest total: {name(best)} ({best['impulse_total']:.5g} N s); highest: "
                     f"{name(worst)} ({worst['impulse_total']:.5g} N s)")
    return "\n".join(lines)


@click.command("plot-sweep")
@click.argument("directory", type=click.Path(file_okay=False))
@click.option("-o", "--out-dir", type=click.Path(file_okay=False), default=None,
              help="Folder for the PNG files [default: DIRECTORY/plots].")
@click.option("--cases", default=None, metavar="ID1,ID2",
              help="The two cases whose mesh forces are overlaid [default: lowest and "
                   "highest total impact impulse].")
def plot_sweep(directory, out_dir, cases) -> None:
    """PNG plots of a sweep: total impact impulse vs phase, per-mesh stacked bars, a speed x
    phase map when speeds vary, and the mesh forces of two cases overlaid."""
    from ..sweep_plots import plot_sweep as make_plots
    chosen = None
    if cases:
        chosen = [c.strip() for c in cases.split(",") if c.strip()]
        if len(chosen) != 2:
            raise EngineModelError(f"--cases needs two case ids, got '{cases}'")
    for path in make_plots(directory, out_dir, chosen):
        click.echo(f"wrote {path}")


@click.group()
def study() -> None:
    """Studies built on sweeps (the thesis' FIP phasing study)."""


@study.command("fip-phasing")
@click.argument("model", type=click.Path(dir_okay=False))
@click.option("--speeds", default="600:2000:100", show_default=True,
              help="Engine speeds START:STOP:STEP (rpm).")
@click.option("--phases", default="0:96:12", show_default=True,
              help="FIP phases START:STOP:STEP (deg).")
@click.option("--load", default="fip", show_default=True, help="The FIP load's name.")
@click.option("--cycles", default="1", show_default=True, metavar="N|auto",
              help="Measured cycles, or auto (until the interval is within --ci).")
@click.option("--ci", type=float, default=None,
              help="With --cycles auto: interval half width / mean [default: 0.05].")
@click.option("--max-cycles", type=int, default=None,
              help="With --cycles auto: measured cycles at most [default: 30].")
@click.option("--vary", "varies", multiple=True, metavar="NAME.ATTR=SPEC",
              help="Varied attributes as for sweep; distributions (normal(MEAN,SD), "
                   "uniform(LO,HI)) with --samples and --seed make a tolerance study.")
@click.option("--samples", type=int, default=None, help="Sampled builds.")
@click.option("--seed", type=int, default=None, help="Seed of the draws.")
@click.option("--settle", type=float, default=1, show_default=True, help="Settling cycles.")
@click.option("-o", "--out", type=click.Path(file_okay=False), required=True)
@click.option("--workers", type=int, default=None, help="Local worker processes.")
@click.option("--scheduler", default=None, help="Dask scheduler address.")
@click.option("--backend", type=click.Choice(["auto", "scipy", "compiled"]), default=None,
              help="Stepping loop [default: auto: compiled when numba is installed].")
@click.option("--record", type=click.Choice(["window", "all"]), default=None,
              help="What case files keep [default: window: the measured cycles].")
@keep_option
@keep_rate_option
@click.option("--rtol", type=float, default=None)
@click.option("--progress/--no-progress", default=None)
@click.option("--allow-outside", is_flag=True)
def fip_phasing(model, speeds, phases, load, cycles, ci, max_cycles, varies, samples, seed,
                settle, out, workers, scheduler, backend, record, keep, keep_rate, rtol,
                progress, allow_outside) -> None:
    """Speeds x FIP phases of MODEL, rated by total impact impulse: summary, charts
    (per speed, summed and normalised over speeds, heat map) and a verdict with the 95 %
    intervals (which phases cannot be told apart) and, with --vary distributions, the
    share of sampled builds in which each phase is best."""
    from ..study import fip_phasing as run_study
    from ..sweep import parse_values
    from ..sweep.plan import parse_cycles
    solver = {k: v for k, v in dict(backend=backend, record=record, keep=keep,
                                    keep_rate=keep_rate, rtol=rtol).items() if v is not None}
    started = time.perf_counter()
    result = run_study(model, parse_values(speeds, "--speeds"), parse_values(phases, "--phases"),
                       out=out, load=load, cycles=parse_cycles(cycles), settle=settle,
                       workers=workers, scheduler=scheduler, solver=solver, progress=progress,
                       allow_outside=allow_outside, vary=vary_option(varies),
                       samples=samples, seed=seed, ci=ci, max_cycles=max_cycles)
    click.echo(result.verdict, nl=False)
    click.echo(f"{len(result.summary)} cases in {time.perf_counter() - started:.1f} s; wrote "
               f"{Path(out) / 'verdict.txt'}, summary.parquet and "
               + ", ".join(str(p) for p in result.files))


COMMANDS = (sweep, plot_sweep, study)
