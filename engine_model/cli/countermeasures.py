"""The ``countermeasures`` command: the countermeasure study on the reference engine."""
from __future__ import annotations

import time
import warnings

import click

from ..errors import EngineModelError


@click.command("countermeasures")
@click.option("--spec", "spec", type=click.Path(dir_okay=False), default=None,
              help="The train spec [default: the reference engine, urdf/timing_train_i6.toml].")
@click.option("--speeds", default="600:2000:100", show_default=True,
              help="Engine speeds START:STOP:STEP or a,b,c (rpm).")
@click.option("--variants", default="all", show_default=True,
              help="Comma list of baseline, scissor, absorber, backlash, bushings (the "
                   "baseline always runs), or all (remedies not expressible yet are reported "
                   "as pending).")
@click.option("--cycles", default="auto", show_default=True, metavar="N|auto",
              help="Measured engine cycles per case, or auto: until the 95 % interval of the "
                   "total impulse is within --ci of its mean.")
@click.option("--ci", type=float, default=None,
              help="With --cycles auto: interval half width / mean [default: 0.05].")
@click.option("--max-cycles", type=int, default=None,
              help="With --cycles auto: measured cycles at most [default: 30].")
@click.option("--settle", type=float, default=1, show_default=True, help="Settling cycles.")
@click.option("-o", "--out", type=click.Path(file_okay=False), required=True,
              help="Output folder (created; re-running resumes it).")
@click.option("--workers", type=int, default=None, help="Local worker processes [default: CPUs].")
@click.option("--scheduler", default=None, help="Dask scheduler address.")
@click.option("--backend", type=click.Choice(["auto", "scipy", "compiled"]), default=None,
              help="Stepping loop [default: auto].")
@click.option("--rtol", type=float, default=None, help="Solver rtol [default: 1e-6].")
@click.option("--p-seconds", type=float, default=None,
              help="This machine's P (s; docs/performance.md) to give run times in P too.")
@click.option("--progress/--no-progress", default=None)
def countermeasures(spec, speeds, variants, cycles, ci, max_cycles, settle, out, workers,
                    scheduler, backend, rtol, p_seconds, progress) -> None:
    """Baseline, scissor on the FIP gear, pendulum absorber on the cam gear, FIP-mesh
    backlash halved and oil-film idler bushings over engine speeds: impact impulse per mesh
    with 95 % intervals, the losses each remedy adds and its run time (OUT/countermeasures
    .parquet, .csv, .md, verdict.txt, plots/). Re-running resumes."""
    from ..countermeasure_study import countermeasure_study
    from ..countermeasures import DEFAULT_SPEC
    from ..sweep import SweepWarning, parse_values
    from ..sweep.plan import parse_cycles
    chosen = None if variants.strip() == "all" else [
        v.strip() for v in variants.split(",") if v.strip()]
    if chosen == []:
        raise EngineModelError("--variants: give names or 'all'")
    if p_seconds is not None and not (p_seconds > 0 and p_seconds < float("inf")):
        raise EngineModelError(f"--p-seconds must be > 0 s, got {p_seconds}")
    solver = {k: v for k, v in dict(backend=backend, rtol=rtol).items() if v is not None}
    started = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SweepWarning)     # the table says which cases failed
        result = countermeasure_study(spec or DEFAULT_SPEC, parse_values(speeds, "--speeds"),
                                      out=out, variants=chosen, cycles=parse_cycles(cycles),
                                      settle=settle, ci=ci, max_cycles=max_cycles,
                                      workers=workers, scheduler=scheduler, solver=solver,
                                      progress=progress, p_seconds=p_seconds)
    click.echo(result.verdict, nl=False)
    click.echo(f"{len(result.table)} cases in {time.perf_counter() - started:.1f} s; wrote "
               + ", ".join(str(p) for p in result.files))


COMMANDS = (countermeasures,)
