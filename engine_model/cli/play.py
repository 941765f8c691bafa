"""``engine-model play RESULT``: a run in the browser (meshcat), live on 127.0.0.1 or exported
to one self-contained HTML file with ``--export``. Imports meshcat only when it runs, so that
the rest of the command line starts without it.

Registered in engine_model.cli; ``python -m engine_model.cli play RESULT`` runs it.
"""
from __future__ import annotations

import signal
import sys
import time

import click

from ..errors import EngineModelError


@click.command("play", context_settings={"help_option_names": ["-h", "--help"]})
@click.argument("result", type=click.Path(dir_okay=False))
@click.option("--export", "export", type=click.Path(dir_okay=False), default=None,
              help="Write a self-contained HTML page (works offline, from disk) and exit.")
@click.option("--slowdown", type=float, default=None,
              help="Clip time / run time; 1 is real time [default: the smallest 1-2-5 value "
                   "at which no gear turns more than 1/3 tooth per frame].")
@click.option("--window", default=None, help="Time window T0:T1 (s) [default: the whole run].")
@click.option("--exaggerate", type=float, default=1.0, show_default=True,
              help="Factor on each gear's deviation from the train's rigid rotation and on "
                   "bearing motion (e.g. 30 to see rattle inside the backlash).")
@click.option("--fps", type=int, default=30, show_default=True, help="Frames per second of clip.")
@click.option("--model", "model", type=click.Path(dir_okay=False), default=None,
              help="Model file for the gear geometry [default: the run's model file].")
@click.option("--port", type=int, default=None,
              help="Port on 127.0.0.1 [default: the first free one from 7000; 0: any].")
@click.option("--open", "open_browser", is_flag=True, help="Open the page in a web browser.")
@click.option("--once", is_flag=True, help="Play the clip once instead of over and over.")
@click.option("--allow-outside", is_flag=True,
              help="Let the model reference files outside its folder tree.")
@click.pass_context
def play(ctx, result, export, slowdown, window, exaggerate, fps, model, port, open_browser,
         once, allow_outside) -> None:
    """Play RESULT (an HDF5 run) in the browser: involute gears turning, vibration
    exaggerated, impacts flashing in the colour of the flank they hit. Serves the viewer on
    127.0.0.1 only and runs until Ctrl-C; with --export writes one HTML file instead."""
    try:
        _play(result, export, slowdown, window, exaggerate, fps, model, port, open_browser,
              once, allow_outside)
    except EngineModelError as exc:
        if "--debug" in sys.argv:
            raise
        click.echo(f"engine-model: error: {exc}", err=True)
        ctx.exit(exc.exit_code)


def _play(result, export, slowdown, window, exaggerate, fps, model, port, open_browser, once,
          allow_outside) -> None:
    from .. import viewer
    from ..results import load_run
    run = load_run(result)
    options = dict(slowdown=slowdown, window=window, exaggerate=exaggerate, fps=fps,
                   allow_outside=allow_outside)
    if export:
        out = viewer.export_html(run, export, model, loop=not once, **options)
        _describe(out.scene)
        click.echo(f"wrote {out.path} ({out.size / 1e6:.2f} MB; open it in a browser, no "
                   f"server needed)")
        return
    live = viewer.play(run, model, port=port, loop=not once, **options)
    previous = signal.signal(signal.SIGTERM, _interrupt)
    try:
        _describe(live.scene)
        click.echo(f"viewer at {live.url}  (listening on 127.0.0.1 only; Ctrl-C to stop)")
        if open_browser:
            live.open()
        while True:
            time.sleep(0.5)
    except KeyboardInterrupt:
        click.echo("stopped")
    finally:
        signal.signal(signal.SIGTERM, previous)
        live.close()


def _interrupt(signum, frame):
    raise KeyboardInterrupt


def _describe(scene) -> None:
    t0, t1 = scene.window
    click.echo(f"{scene.name}: {t0:.6g} .. {t1:.6g} s in {scene.nframes} frames, "
               f"{scene.duration:.3g} s of clip (slowdown {scene.slowdown:g}x, "
               f"exaggeration {scene.exaggerate:g}x), {scene.impacts} impacts")
    for note in scene.notes:
        click.echo(f"note: {note}")

