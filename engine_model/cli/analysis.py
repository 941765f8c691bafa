"""Commands that analyse or convert a run: ``orders`` (order spectrum or order x speed map),
``export`` (CSV folder, MATLAB file); and the run's model, which ``orders`` and
``plot --x crank-angle`` read for the drive joint, the teeth and the loads."""
from __future__ import annotations

import json
from pathlib import Path

import click
import numpy as np

from ..errors import EngineModelError
from .base import allow_outside_option as _allow
from .base import parse_window
from .base import read_model as _model

def run_model(run, result: str, model: str | None, allow_outside: bool = False,
              required: bool = True):
    """The model a run was computed from: ``model`` if given, else the run's own
    ``model_path`` (as given to simulate: tried from here, then beside RESULT). A model whose
    bytes differ from the run's model_sha256 gives a warning. None when not found and not
    ``required``."""
    import warnings

    from ..errors import EngineModelError, ModelWarning
    if model is None:
        stored = run.meta.get("model_path") or ""
        candidates = [Path(stored), Path(result).parent / stored] if stored else []
        found = [c for c in candidates if c.is_file()]
        if not found:
            if not required:
                return None
            raise EngineModelError(f"{result}: the run's model '{stored}' is not found; give "
                                   f"--model PATH")
        model = str(found[0])
    train = _model(model, allow_outside)
    stored_sha = run.meta.get("model_sha256")
    if stored_sha and train.sha256 != stored_sha:
        warnings.warn(f"{model}: differs from the model the run {result} was computed from "
                      f"(sha256 {stored_sha[:12]}..)", ModelWarning, stacklevel=2)
    return train


def drive_joint(train, what: str) -> str:
    from ..errors import EngineModelError
    if not train.drives:
        raise EngineModelError(f"{train.path}: {what} needs a model with an <em:drive>")
    return train.drives[0].joint


model_option = click.option("--model", "model_path", type=click.Path(dir_okay=False),
                            default=None, help="The run's model [default: the run's own "
                            "model_path].")


def parse_signal(text: str) -> tuple[str, str]:
    from ..orders import SIGNALS
    kind, sep, name = text.partition(":")
    if not sep or kind not in SIGNALS or not name:
        raise EngineModelError(f"--signal must be KIND:NAME with KIND one of "
                               f"{', '.join(SIGNALS)}, got '{text}'")
    return kind, name


@click.command()
@click.argument("result", type=click.Path(dir_okay=False))
@click.option("--signal", required=True, help="KIND:NAME, KIND one of mesh_force (N), dte "
              "(m, a mesh's deflection), speed (rad/s of a joint).")
@click.option("--reference", default=None, help="Joint whose revolutions the orders count "
              "[default: the model's drive joint].")
@click.option("--window", default=None, help="Time window T0:T1 (s) [default: the run's "
              "measured window].")
@click.option("--block-revolutions", type=int, default=8, show_default=True,
              help="Revolutions per spectrum of a run-up's order x speed map.")
@click.option("--json", "json_path", type=click.Path(dir_okay=False), default=None,
              help="Write orders, amplitude (and speed_rpm of a map) as JSON.")
@click.option("--plot", "plot_path", type=click.Path(dir_okay=False), default=None,
              help="PNG of the spectrum (or of the map, in dB).")
@model_option
@_allow
def orders(result, signal, reference, window, block_revolutions, json_path, plot_path,
           model_path, allow_outside) -> None:
    """Order spectrum of a signal of RESULT over the reference joint's angle, with the mesh
    and load orders marked; an order x speed map when the reference speed varies by more
    than 5 % over the window (a run-up)."""
    from ..analytic import excitations, order_lines
    from ..atomic import check_writable, write_text
    from ..orders import (DB_REFERENCE, RUN_UP_VARIATION, is_run_up, order_map,
                          order_spectrum, revolution_speeds)
    from ..results import load_run
    kind, name = parse_signal(signal)
    run = load_run(result)
    train = run_model(run, result, model_path, allow_outside, required=reference is None)
    if reference is None:
        reference = drive_joint(train, "the default --reference")
    for path in (json_path, plot_path):
        if path:
            check_writable(Path(path))
    win = parse_window(window)
    if win is None and run.meta.get("window"):
        win = tuple(float(v) for v in run.meta["window"])
    marks = order_lines(excitations(train, reference)) if train is not None else []
    speeds = revolution_speeds(run, reference, win)
    db_value, db_text = DB_REFERENCE[kind]
    if is_run_up(speeds):
        result_ = order_map(run, kind, name, reference, block_revolutions=block_revolutions,
                            window=win)
        click.echo(f"{result_.signal} over {reference}: order x speed map, "
                   f"{len(result_.speed_rpm)} blocks of {block_revolutions} rev, "
                   f"{speeds.min():.0f} .. {speeds.max():.0f} rpm (speed varies by more than "
                   f"{RUN_UP_VARIATION:.0%}); dB re {db_text}")
        data = {"kind": "map", "speed_rpm": result_.speed_rpm.tolist(),
                "amplitude": result_.amplitude.tolist(),
                "block_revolutions": block_revolutions}
        peak = result_.amplitude.max(axis=0)
    else:
        engine = train is not None and train.drives and train.drives[0].joint == reference
        result_ = order_spectrum(run, kind, name, reference, window=win,
                                 multiple=2 if engine else 1)    # whole engine cycles
        o, a = result_.peak()
        click.echo(f"{result_.signal} over {reference}: order spectrum of "
                   f"{result_.revolutions} rev at {result_.speed_rpm:.1f} rpm; peak "
                   f"{a:.6g} {result_.unit} at order {o:g}")
        data = {"kind": "spectrum", "amplitude": result_.amplitude.tolist(),
                "mean_speed_rpm": result_.speed_rpm, "revolutions": result_.revolutions}
        peak = result_.amplitude
    nyquist = result_.orders[-1]
    marks = [m for m in marks if m[0] <= nyquist]
    if marks:
        head = "largest amplitude" if data["kind"] == "map" else "amplitude"
        click.echo(f"{'order':>10} {head + ' (' + result_.unit + ')':>24}  excitation")
        for order, _, label in marks:
            k = int(np.argmin(np.abs(result_.orders - order)))
            click.echo(f"{order:>10.4g} {peak[k]:>24.6g}  {label}")
    elif train is None:
        click.echo("note: the run's model is not found; no orders marked (give --model)",
                   err=True)
    data.update(signal=result_.signal, unit=result_.unit, reference=reference,
                db_reference=db_text, orders=result_.orders.tolist(),
                marked=[{"order": o, "kind": k, "label": text} for o, k, text in marks])
    if json_path:
        write_text(Path(json_path), json.dumps(data, indent=1) + "\n")
        click.echo(f"wrote {json_path}")
    if plot_path:
        from ..plots import plot_orders
        plot_orders(result_, plot_path, marks, db_value, db_text)
        click.echo(f"wrote {plot_path}")


@click.command("export")
@click.argument("result", type=click.Path(dir_okay=False))
@click.option("--csv", "csv_dir", type=click.Path(file_okay=False), default=None,
              help="Folder for joints.csv, meshes.csv, loads.csv, events.csv, energy.csv.")
@click.option("--mat", "mat_path", type=click.Path(dir_okay=False), default=None,
              help="MATLAB 5 file (scipy.io.savemat) of the same tables.")
def export(result, csv_dir, mat_path) -> None:
    """Write a RESULT file as CSV tables and/or one MATLAB file (SI units)."""
    from ..export import export_csv, export_mat
    from ..results import load_run
    if csv_dir is None and mat_path is None:
        raise EngineModelError("export: give --csv DIR and/or --mat FILE.mat")
    run = load_run(result)
    if csv_dir is not None:
        for path in export_csv(run, csv_dir):
            click.echo(f"wrote {path}")
    if mat_path is not None:
        click.echo(f"wrote {export_mat(run, mat_path)}")
