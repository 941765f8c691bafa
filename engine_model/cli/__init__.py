"""The ``engine-model`` command line. Bad input: one line on stderr, non-zero exit, no
traceback (``--debug`` shows it), no output file left behind.

One module per kind of command: ``model`` (check, analytic, modes), ``run`` (simulate, plot,
rattle), ``sweep`` (sweep, plot-sweep, study), ``play`` (the browser viewer; imports meshcat
only when it runs). ``python -m engine_model.cli COMMAND ...`` runs it too.
"""
from __future__ import annotations

import warnings

import click

from .base import ErrorLineGroup, warning_line
from .countermeasures import COMMANDS as STUDY_COMMANDS
from .model import COMMANDS as MODEL_COMMANDS
from .play import play
from .run import COMMANDS as RUN_COMMANDS
from .sweep import COMMANDS as SWEEP_COMMANDS


@click.group(cls=ErrorLineGroup, context_settings={"help_option_names": ["-h", "--help"]})
@click.option("--debug", is_flag=True, help="Show tracebacks.")
@click.version_option(package_name="engine-model")
def main(debug: bool) -> None:
    """Timing gear-train rattle simulation (URDF models, Pinocchio dynamics)."""
    warnings.showwarning = warning_line


for _command in (*MODEL_COMMANDS, *RUN_COMMANDS, *SWEEP_COMMANDS, *STUDY_COMMANDS, play):
    main.add_command(_command)

__all__ = ["main"]
