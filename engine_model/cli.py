"""The ``engine-model`` command line. Bad input: one line on stderr, non-zero exit, no
traceback (``--debug`` shows it), no output file left behind."""
from __future__ import annotations

import sys
import warnings
from pathlib import Path

import click
import numpy as np

from .errors import EngineModelError, ModelWarning


class _Group(click.Group):
    def invoke(self, ctx):
        debug = bool(ctx.params.get("debug")) or "--debug" in sys.argv
        try:
            return super().invoke(ctx)
        except EngineModelError as exc:
            if debug:
                raise
            click.echo(f"engine-model: error: {exc}", err=True)
            ctx.exit(exc.exit_code)
        except KeyboardInterrupt:
            click.echo("engine-model: interrupted", err=True)
            ctx.exit(130)


def _warning_line(message, category, filename, lineno, file=None, line=None):
    if issubclass(category, ModelWarning):
        click.echo(f"engine-model: warning: {message}", err=True)
    else:
        click.echo(warnings.formatwarning(message, category, filename, lineno, line), err=True,
                   nl=False)


@click.group(cls=_Group, context_settings={"help_option_names": ["-h", "--help"]})
@click.option("--debug", is_flag=True, help="Show tracebacks.")
@click.version_option(package_name="engine-model")
def main(debug: bool) -> None:
    """Timing gear-train rattle simulation (URDF models, Pinocchio dynamics)."""
    warnings.showwarning = _warning_line


def _model(path: str, allow_outside: bool = False):
    from .loader import load_model
    return load_model(path, allow_outside=allow_outside)


_allow = click.option("--allow-outside", is_flag=True,
                      help="Let the model reference files outside its folder tree.")


@main.command()
@click.argument("model", type=click.Path(dir_okay=False))
@_allow
def check(model: str, allow_outside: bool) -> None:
    """Validate MODEL and print its degrees of freedom, gears, meshes and loads."""
    train = _model(model, allow_outside)
    from .system import build_system
    sys_ = build_system(train)
    click.echo(train.describe())
    click.echo(f"  mass matrix {'constant' if sys_.constant_mass else 'configuration-dependent'};"
               f" nominal speeds (rad/s): " + ", ".join(
                   f"{n} {w:.6g}" for n, w, r in zip(sys_.joint_names, sys_.omega_nominal,
                                                    sys_.joint_rotational) if r))


@main.command()
@click.argument("model", type=click.Path(dir_okay=False))
@click.option("--t-end", type=float, default=None,
              help="End time (s) [default: 0.1 unless --cycles is given].")
@click.option("--speed", "speed_rpm", type=float, default=None,
              help="Run the drive at this speed (rpm); its {rpm} tables are read for it.")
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
@_allow
def simulate(model, t_end, speed_rpm, cycles, settle, initial, record, rtol, atol, method,
             max_step, backend, output_rate, output, allow_outside) -> None:
    """Simulate MODEL and write the run to OUTPUT (HDF5)."""
    from .atomic import check_writable
    from .simulate import simulate as run_simulation
    train = _model(model, allow_outside)
    check_writable(Path(output))         # a run that cannot be saved is not computed
    if t_end is None and cycles is None:
        t_end = 0.1
    run = run_simulation(train, t_end=t_end, speed_rpm=speed_rpm, cycles=cycles, settle=settle,
                         initial=initial, record=record, rtol=rtol, atol=atol, method=method,
                         max_step=max_step, backend=backend, output_rate=output_rate)
    run.save(output)
    click.echo(run.summary())
    click.echo(f"wrote {click.format_filename(output)}")   # shown even if not UTF-8


@main.command()
@click.argument("model", type=click.Path(dir_okay=False))
@click.option("--t-end", type=float, default=0.06, show_default=True,
              help="Length of the homogeneous response (s).")
@click.option("--samples", type=int, default=601, show_default=True)
@click.option("-o", "--output", type=click.Path(dir_okay=False), default=None,
              help="Write the homogeneous response as CSV.")
@_allow
def analytic(model, t_end, samples, output, allow_outside) -> None:
    """Eigenvalues, damped natural frequencies and the homogeneous response of a linear
    MODEL (thesis Appendix A)."""
    from .analytic import homogeneous_response
    from .analytic import modes as analyse
    train = _model(model, allow_outside)
    switching = [m.name for m in train.meshes if m.backlash > 0]
    if switching:
        click.echo(f"note: meshes with backlash ({', '.join(switching)}) are taken as engaged "
                   f"on the drive flank")
    result = analyse(train)
    click.echo(result.table())
    response = homogeneous_response(train, np.linspace(0.0, t_end, samples))
    names = [k for k in response if k != "t"]
    click.echo(f"homogeneous response over 0 .. {t_end:g} s (loads removed):")
    for name in names:
        if name.endswith(".deviation") or name.endswith(".deflection"):
            click.echo(f"  peak |{name}| = {np.abs(response[name]).max():.6g}")
    if output:
        from .atomic import write_text
        header = ",".join(["t"] + names)
        rows = np.column_stack([response["t"]] + [response[n] for n in names])
        lines = [header] + [",".join(f"{v:.12g}" for v in row) for row in rows]
        write_text(Path(output), "\n".join(lines) + "\n")
        click.echo(f"wrote {output}")


@main.command()
@click.argument("model", type=click.Path(dir_okay=False))
@click.option("--flank", type=click.Choice(["drive", "back"]), default="drive",
              show_default=True, help="The flank every mesh is engaged on.")
@click.option("--plot", "plot_path", type=click.Path(dir_okay=False), default=None,
              help="PNG of the mode shapes.")
@click.option("--campbell", type=click.Path(dir_okay=False), default=None,
              help="PNG Campbell diagram (models with a drive).")
@click.option("--speeds", default="500:2500", show_default=True,
              help="Drive speed range START:STOP (rpm) of the Campbell diagram.")
@_allow
def modes(model, flank, plot_path, campbell, speeds, allow_outside) -> None:
    """Natural frequencies, damping ratios and mode shapes of MODEL linearized with every
    mesh in contact on one flank."""
    from .analytic import campbell_plot, mode_plot
    from .analytic import modes as compute
    train = _model(model, allow_outside)
    result = compute(train, flank)
    click.echo(result.table())
    if plot_path:
        mode_plot(result, plot_path)
        click.echo(f"wrote {plot_path}")
    if campbell:
        try:
            lo, hi = (float(x) for x in speeds.split(":"))
        except ValueError:
            raise EngineModelError(f"--speeds must be START:STOP in rpm, got '{speeds}'") from None
        campbell_plot(train, campbell, np.linspace(lo, hi, 200), flank)
        click.echo(f"wrote {campbell}")


@main.command()
@click.argument("result", type=click.Path(dir_okay=False))
@click.option("-o", "--out-dir", type=click.Path(file_okay=False), default=None,
              help="Folder for the PNG files [default: beside RESULT].")
@click.option("--window", default=None, help="Time window T0:T1 (s).")
def plot(result, out_dir, window) -> None:
    """PNG plots of speeds, bearing displacements and mesh forces of a RESULT file."""
    from .plots import plot_run
    from .results import load_run
    run = load_run(result)
    from .cli_rattle import parse_window
    win = parse_window(window)
    out = Path(out_dir) if out_dir else Path(result).parent
    for path in plot_run(run, out, win, stem=Path(result).stem):
        click.echo(f"wrote {path}")


from .cli_rattle import COMMANDS as _RATTLE_COMMANDS  # noqa: E402
from .cli_viewer import play as _play  # noqa: E402  (imports meshcat only when it runs)

for _command in (*_RATTLE_COMMANDS, _play):
    main.add_command(_command)

if __name__ == "__main__":
    main()
