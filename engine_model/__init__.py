"""engine_model: timing gear-train rattle simulation from URDF models with Pinocchio.

    import engine_model as em
    model = em.load_model("urdf/gear_pair_backlash.urdf")
    run = em.simulate(model, t_end=0.1)
    run.v("gear1_rot"), run.mesh_force("mesh")

The public API is what ``__all__`` lists (docs/model-format.md, "Python API").
"""
from __future__ import annotations

from . import gears
from .analytic import excitation_orders, homogeneous_response, modes
from .errors import (EngineModelError, ModelError, ModelWarning, NameLookupError,
                     ResultFileError, SolverError, TableError, UnsafePathError)
from .gears import GearPair
from .loader import load_model
from .model import GearTrain
from .rattle import impact_impulse, impacts, mesh_statistics, rattle_report
from .rattle_speed import impact_impulse_by_speed
from .results import load_run, save_run
from .run import ContactEvents, Run
from .simulate import simulate
from . import sweep     # the package, callable as sweep.sweep (engine_model/sweep/__init__.py)
from .sweep import read_summary
from .tables import PeriodicTable
from .version import __version__


def play(run, *args, **kwargs):
    """Show a run (Run or result file) in the live meshcat viewer on 127.0.0.1; see
    engine_model.viewer.play. (The viewer stays out of the core import path.)"""
    from .viewer import play as _play
    return _play(run, *args, **kwargs)


def export_html(run, path, *args, **kwargs):
    """Write a self-contained HTML page of a run; see engine_model.viewer.export_html."""
    from .viewer import export_html as _export
    return _export(run, path, *args, **kwargs)


__all__ = [
    # read and vary a model
    "load_model", "GearTrain", "PeriodicTable",
    # simulate, keep, study
    "simulate", "Run", "ContactEvents", "load_run", "save_run", "sweep", "read_summary",
    # analysis
    "modes", "homogeneous_response", "excitation_orders",
    "impact_impulse", "impacts", "mesh_statistics", "rattle_report", "impact_impulse_by_speed",
    # gear geometry (ISO 21771 / ISO 6336)
    "gears", "GearPair",
    # viewer
    "play", "export_html",
    # errors
    "EngineModelError", "ModelError", "ModelWarning", "NameLookupError",
    "ResultFileError", "SolverError", "TableError", "UnsafePathError",
    "__version__",
]
