"""Commands on a run: ``simulate``, ``plot``, ``rattle`` (and, from .analysis, ``orders``,
``export``)."""
from __future__ import annotations

from pathlib import Path

import click
import numpy as np

from .base import allow_outside_option as _allow
from .base import arct_option as _arct
from .base import f_min_option as _f_min
from .base import parse_window
from .base import v_min_option as _v_min
from .base import read_model as _model
from .analysis import drive_joint, export, model_option, orders, run_model


@click.command()
@click.argument("model", type=click.Path(dir_okay=False))
@click.option("--t-end", type=float, default=None,
              help="End time (s) [default: 0.1 unless --cycles is given].")
@click.option("--speed", "speed_rpm", type=float, default=None,
              help="Run the drive at this speed (rpm); its {rpm} tables are read for it.")
@click.option("--run-up", "run_up", default=None, metavar="START:END",
              help="Ramp the drive's mean speed linearly from START to END rpm over "
              "--duration (a run-down when START > END); {rpm} tables interpolated in speed.")
@click.option("--duration", type=float, default=None, help="Length of the --run-up (s).")
@click.option("--cycles", type=float, default=None,
              help="Measured engine cycles (two drive revolutions each), after --settle.")
@click.option("--settle", type=float, default=0.0, show_default=True,
              help="Engine cycles run before the measured ones (with --cycles).")
@click.option("--initial", default="file", show_default=True,
              help="file: the model's <em:initial> state; static: the static equilibrium "
              "under the mean loads at nominal speeds.")
@click.option("--record", default="all", show_default=True,
              help="all: keep every sample; window: drop the settling cycles.")
@click.option("--rtol", type=float, default=1e-6, show_default=True)
@click.option("--atol", type=float, default=None, help="Absolute tolerance [default: rtol*1e-6].")
@click.option("--method", default="DOP853", show_default=True,
              help="scipy method: DOP853, RK45, RK23, Radau, BDF, LSODA.")
@click.option("--max-step", type=float, default=np.inf, help="Largest step (s).")
@click.option("--backend", type=click.Choice(["auto", "scipy", "compiled"]), default="auto",
              show_default=True, help="Stepping loop: scipy (reference), compiled, or auto "
              "(compiled when numba is installed and the method is DOP853).")
@click.option("--output-rate", type=float, default=None,
              help="Keep at most this many samples per second (contact changes always kept).")
@click.option("-o", "--output", type=click.Path(dir_okay=False), required=True,
              help="Result file (HDF5).")
@click.option("--keep", type=click.Choice(["full", "decimated", "metrics"]), default=None,
              help="Write OUTPUT while the run runs, in bounded memory, keeping every sample "
              "(full), --output-rate (default 2000) samples per second (decimated) or the "
              "first and last (metrics); with the contact changes, the impacts and the "
              "metrics in any case [default: the run kept in memory, written at its end].")
@_allow
def simulate(model, t_end, speed_rpm, run_up, duration, cycles, settle, initial, record, rtol,
             atol, method, max_step, backend, output_rate, output, keep, allow_outside) -> None:
    """Simulate MODEL and write the run to OUTPUT (HDF5); a progress bar on a terminal."""
    import sys

    from ..atomic import check_writable
    from ..errors import EngineModelError
    from ..results import save_run
    from ..runup import RunUp
    from ..simulate import simulate as run_simulation
    if run_up is not None:
        ramp = RunUp.parse(run_up, duration)
        for name, value in (("--speed", speed_rpm), ("--t-end", t_end), ("--cycles", cycles)):
            if value is not None:
                raise EngineModelError(f"--run-up lasts its --duration: do not give {name}")
        speed_rpm = (ramp.start_rpm, ramp.end_rpm)
    elif duration is not None:
        raise EngineModelError("--duration goes with --run-up START:END; give --t-end for a "
                               "run at one speed")
    train = _model(model, allow_outside)
    check_writable(Path(output))         # a run that cannot be saved is not computed
    if t_end is None and cycles is None and run_up is None:
        t_end = 0.1
    if keep is not None:
        from ..streaming import simulate_to_file
        streamed = simulate_to_file(train, output, keep=keep, output_rate=output_rate,
                                    t_end=t_end, speed_rpm=speed_rpm, duration=duration,
                                    cycles=cycles, settle=settle, initial=initial,
                                    record=record, rtol=rtol, atol=atol, method=method,
                                    max_step=max_step, backend=backend,
                                    progress=sys.stderr.isatty())
        click.echo(streamed.summary())
        click.echo(f"wrote {click.format_filename(output)}")
        return
    run = run_simulation(train, t_end=t_end, speed_rpm=speed_rpm, duration=duration,
                         cycles=cycles, settle=settle, initial=initial, record=record,
                         rtol=rtol, atol=atol, method=method, max_step=max_step,
                         backend=backend, output_rate=output_rate,
                         progress=sys.stderr.isatty())
    if "run_up" in run.meta:
        click.echo(f"note: {run.meta['run_up']['note']}", err=True)
    save_run(run, output)
    click.echo(run.summary())
    click.echo(f"wrote {click.format_filename(output)}")   # shown even if not UTF-8


@click.command()
@click.argument("result", type=click.Path(dir_okay=False))
@click.option("-o", "--out-dir", type=click.Path(file_okay=False), default=None,
              help="Folder for the PNG files [default: beside RESULT].")
@click.option("--window", default=None, help="Time window T0:T1 (s).")
@click.option("--x", "x_axis", type=click.Choice(["time", "crank-angle"]), default="time",
              show_default=True, help="Abscissa: time (s), or the drive joint's angle in its "
              "engine cycle (0..720 deg, cycles overlaid; reads the model).")
@model_option
@_allow
def plot(result, out_dir, window, x_axis, model_path, allow_outside) -> None:
    """PNG plots of speeds (rpm), bearing displacements and mesh forces (coloured by flank,
    impacts as counted by rattle) of a RESULT file."""
    from ..plots import plot_run
    from ..results import load_run
    run = load_run(result)
    win = parse_window(window)
    drive = None
    if x_axis == "crank-angle":
        drive = drive_joint(run_model(run, result, model_path, allow_outside), "--x crank-angle")
    out = Path(out_dir) if out_dir else Path(result).parent
    for path in plot_run(run, out, win, stem=Path(result).stem, x=x_axis, drive_joint=drive):
        click.echo(f"wrote {path}")


@click.command("rattle")
@click.argument("result", type=click.Path(dir_okay=False))
@_arct
@_v_min
@_f_min
@click.option("--window", default=None, help="Analysis window T0:T1 (s) [default: the run].")
@click.option("--impacts", "list_impacts", is_flag=True, help="List every impact too.")
@click.option("--by-speed", "by_speed", type=float, is_flag=False, flag_value=100.0,
              default=None, metavar="[BIN_RPM]",
              help="Also bin the counted impacts by the drive's speed (bins of BIN_RPM, "
              "default 100 rpm): rattle over speed of a run-up.")
def rattle(result, arct, v_min, f_min, window, list_impacts, by_speed) -> None:
    """Impact impulse and contact statistics of each mesh of a RESULT file (HDF5)."""
    from ..rattle import rattle_report
    from ..rattle_speed import impact_impulse_by_speed
    from ..results import load_run
    run = load_run(result)
    if not run.success:
        click.echo(f"note: the run failed ({run.message}); metrics cover its samples only",
                   err=True)
    win = parse_window(window)
    report = rattle_report(run, arct=arct, v_min=v_min, f_min=f_min, window=win,
                           list_impacts=list_impacts)
    if by_speed is not None:
        bins = impact_impulse_by_speed(run, by_speed, arct=arct, v_min=v_min, f_min=f_min,
                                       window=win)
        report += f"\n\nby drive speed (total over the tooth meshes):\n{bins.table()}"
    click.echo(report)


COMMANDS = (simulate, plot, rattle, orders, export)
