"""A self-contained HTML page of a run: no server, no network, opens from disk.

The scene is drawn into a recording meshcat window (no server is started), the clip is
recorded with ``Animation.at_frame`` by the same drawing code as the live view, and the
page inlines meshcat's viewer script and the packed commands (base64 msgpack, replayed in
order by the page itself).
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from .scene import Scene


@dataclass(frozen=True)
class ExportResult:
    """What ``export_html`` wrote: the file, its size (bytes), frames and clip length (s)."""
    path: Path
    size: int
    frames: int
    duration: float
    scene: Scene


def scene_page(scene: Scene, *, loop: bool = True) -> str:
    """The self-contained page of ``scene`` as text."""
    from .meshcat_import import import_meshcat
    from .commands import RecordingWindow
    from .draw import draw_scene, record
    from .page import render
    meshcat = import_meshcat()
    window = RecordingWindow()
    vis = meshcat.Visualizer(window=window)
    draw_scene(vis, scene)
    vis.set_animation(record(vis, scene), play=True,
                      repetitions=float("inf") if loop else 1)
    return render(scene, commands=window.encoded(), inline_viewer=True)


def write_page(scene: Scene, path, *, loop: bool = True) -> ExportResult:
    from ..atomic import write_text
    path = Path(path)
    text = scene_page(scene, loop=loop)
    write_text(path, text)
    return ExportResult(path, len(text.encode("utf-8")), scene.nframes, scene.duration, scene)
