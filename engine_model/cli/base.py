"""What every command shares: one-line errors (no traceback unless --debug), warnings as
one line, the model loader with its --allow-outside option, the window parser."""
from __future__ import annotations

import sys
import warnings

import click

from ..errors import EngineModelError, ModelWarning
from ..loader import load_model


class ErrorLineGroup(click.Group):
    """A click group that turns an EngineModelError into one line on stderr and its exit
    code (2 for bad input), and Ctrl-C into exit 130."""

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


def warning_line(message, category, filename, lineno, file=None, line=None):
    if issubclass(category, ModelWarning):
        click.echo(f"engine-model: warning: {message}", err=True)
    else:
        click.echo(warnings.formatwarning(message, category, filename, lineno, line), err=True,
                   nl=False)


def read_model(path: str, allow_outside: bool = False):
    return load_model(path, allow_outside=allow_outside)


allow_outside_option = click.option("--allow-outside", is_flag=True,
                                    help="Let the model reference files outside its folder tree.")


def parse_window(text: str | None) -> tuple[float, float] | None:
    """'T0:T1' (s) -> (T0, T1); None stays None."""
    if text is None:
        return None
    try:
        a, b = (float(x) for x in text.split(":"))
    except ValueError:
        raise EngineModelError(f"--window must be T0:T1 in seconds, got '{text}'") from None
    if not b > a:
        raise EngineModelError(f"--window: T1 must be > T0, got '{text}'")
    return a, b


arct_option = click.option("--arct", type=float, default=None,
                          help="Acoustically relevant contact time (s) [default: 0.2e-3].")
v_min_option = click.option("--v-min", type=float, default=None,
                            help="Smallest counted entry velocity (m/s) [default: 0.01].")
f_min_option = click.option("--f-min", type=float, default=None,
                            help="Smallest counted peak force (N) [default: 10].")
