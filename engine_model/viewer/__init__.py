"""Playback of a run in the browser with meshcat: involute gears turning, vibration
exaggerated, impacts flashing. Never imported by the core (``import engine_model`` does not
import meshcat); needs the ``viewer`` extra (meshcat).

    import engine_model as em
    run = em.load_run("out.h5")
    viewer = em.play(run, exaggerate=30)          # live, on 127.0.0.1 only; viewer.url
    em.export_html(run, "page.html", window=(0.05, 0.1))   # one file, works offline

Modules: geometry (involute outlines, meshes), layout (gear places, forms, tooth phases,
parts, view), motion (frame times, shown coordinates), flashes (impact flashes), scene (the
Scene they make: what is drawn where at each frame), meshcat_import, draw (the meshcat
calls, shared by live view and recorded clip), commands (the scene as meshcat commands),
page (the HTML page and overlay), export, server (the loopback server), live. See
docs/viewer.md.
"""
from __future__ import annotations

from pathlib import Path

from .meshcat_import import import_meshcat


def _run(run):
    if isinstance(run, (str, Path)):
        from ..results import load_run
        return load_run(run)
    return run


def build_scene(run, model=None, **options):
    """The Scene of ``run`` (a Run or a result file); options as ``play``."""
    from .scene import build_scene as _build
    return _build(_run(run), model, **options)


def play(run, model=None, *, slowdown: float | None = None, window=None,
         exaggerate: float = 1.0, fps: int = 30, port: int | None = None,
         loop: bool = True, open_browser: bool = False, allow_outside: bool = False):
    """Show ``run`` (a Run, or the path of a result file) in the live viewer and return the
    LiveViewer (``.url``, ``.close()``). The server listens on 127.0.0.1 only (port: the
    first free from 7000, or ``port``; 0 for any).

    model: a GearTrain or model file for the gear geometry [default: the run's model file].
    slowdown: clip time / run time [default: at most 1/3 tooth of turn per frame; 1 is real
    time]. window: (t0, t1) or "T0:T1" in s of the run [default: all]. exaggerate: factor on
    each gear's deviation from the train's rigid rotation and on bearing motion.
    fps: keyframes per second of clip. loop: play the clip over and over.
    """
    import_meshcat()
    from .live import LiveViewer
    scene = build_scene(run, model, slowdown=slowdown, window=window, exaggerate=exaggerate,
                        fps=fps, allow_outside=allow_outside)
    viewer = LiveViewer(scene, port=port, loop=loop)
    if open_browser:
        viewer.open()
    return viewer


def export_html(run, path, model=None, *, slowdown: float | None = None, window=None,
                exaggerate: float = 1.0, fps: int = 30, loop: bool = True,
                allow_outside: bool = False):
    """Write a self-contained page of ``run`` to ``path`` (no server needed, works offline
    from disk); options as ``play``. Returns an ExportResult (path, size, frames, duration,
    scene)."""
    import_meshcat()
    from .export import write_page
    scene = build_scene(run, model, slowdown=slowdown, window=window, exaggerate=exaggerate,
                        fps=fps, allow_outside=allow_outside)
    return write_page(scene, path, loop=loop)


__all__ = ["play", "export_html", "build_scene", "import_meshcat"]
