"""Commands on a model: ``build``, ``check``, ``analytic``, ``modes``."""
from __future__ import annotations

from pathlib import Path

import click
import numpy as np

from ..errors import EngineModelError
from .base import allow_outside_option as _allow
from .base import read_model as _model


@click.command()
@click.argument("spec", type=click.Path(dir_okay=False))
@click.option("-o", "--output", type=click.Path(dir_okay=False), required=True,
              help="The URDF to write (table paths rewritten relative to its folder).")
@_allow
def build(spec: str, output: str, allow_outside: bool) -> None:
    """Build the URDF of the train spec SPEC (.toml; docs/train-spec.md), checked as every
    command checks a model (layout included) before it is kept."""
    from ..atomic import write_text
    from ..reference_engine.build import build_urdf   # any spec; a [camshaft] one too
    if Path(spec).suffix.lower() != ".toml":
        raise EngineModelError(f"{spec}: a train spec is a .toml file")
    from ..spec.document import read_document
    if read_document(Path(spec), spec).single("camshaft") is None:
        _model(spec, allow_outside)             # layout errors name the spec's lines
    text = build_urdf(spec, output, shown=spec)
    out = Path(output)
    write_text(out, text)
    try:
        train = _model(str(out), allow_outside)  # the file as written (its table paths)
    except EngineModelError:
        out.unlink(missing_ok=True)
        raise
    click.echo(f"wrote {output}: {len(train.gears)} gears, {len(train.meshes)} meshes, "
               f"{len(train.loads)} loads ({len(text.splitlines())} lines)")


@click.command()
@click.argument("model", type=click.Path(dir_okay=False))
@_allow
def check(model: str, allow_outside: bool) -> None:
    """Validate MODEL and print its degrees of freedom, gears, meshes and loads."""
    train = _model(model, allow_outside)
    from ..system import build_system
    sys_ = build_system(train)
    click.echo(train.describe())
    click.echo(f"  {mass_matrix_line(sys_)}")
    click.echo("  nominal speeds (rad/s): " + ", ".join(
                   f"{n} {w:.6g}" for n, w, r in zip(sys_.joint_names, sys_.omega_nominal,
                                                    sys_.joint_rotational) if r))
    from ..journal_statics import journal_operating_points
    for point in journal_operating_points(sys_):       # at the nominal speed and mean loads
        click.echo(f"  {point.describe()}")


def mass_matrix_line(sys_) -> str:
    """Whether M depends on the configuration and, if so, which loop runs the model: the
    compiled one solves varying planar blocks (pendulum absorbers) per right-hand side;
    any other varying M goes to scipy (compiled/integrator.py)."""
    if sys_.constant_mass:
        return "mass matrix constant"
    blocks = sys_.mass_blocks
    if blocks is None:
        return (f"mass matrix configuration-dependent, not in planar blocks "
                f"({sys_.mass_blocks_note}): the compiled backend hands the run to scipy")
    joints = "; ".join(", ".join(sys_.joint_names[i] for i in blocks.dof[blocks.block(b)])
                       for b in range(blocks.count))
    return (f"mass matrix configuration-dependent in {blocks.count} planar "
            f"block{'s' if blocks.count > 1 else ''} ({joints}): the compiled backend runs "
            f"the model, solving {'each block' if blocks.count > 1 else 'the block'} per "
            f"right-hand side")


@click.command()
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
    from ..analytic import homogeneous_response
    from ..analytic import modes as analyse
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
        from ..atomic import write_text
        header = ",".join(["t"] + names)
        rows = np.column_stack([response["t"]] + [response[n] for n in names])
        lines = [header] + [",".join(f"{v:.12g}" for v in row) for row in rows]
        write_text(Path(output), "\n".join(lines) + "\n")
        click.echo(f"wrote {output}")


@click.command()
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
    from ..analytic import campbell_plot, mode_plot
    from ..analytic import modes as compute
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


COMMANDS = (build, check, analytic, modes)
