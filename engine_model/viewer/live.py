"""``play``: a run in the live viewer (LiveServer on 127.0.0.1), drawn and set playing."""
from __future__ import annotations

from .scene import Scene


class LiveViewer:
    """A run playing in the live viewer. ``url`` to open; ``vis`` is the meshcat Visualizer
    on it (draw more, or step frames with ``draw_frame(vis, scene, i)``); ``close()`` stops
    the server (so does leaving a ``with`` block)."""

    def __init__(self, scene: Scene, *, port: int | None = None, loop: bool = True):
        from .meshcat_import import import_meshcat
        meshcat = import_meshcat()

        from .draw import draw_scene, record
        from .page import render
        from .server import LiveServer, LiveWindow
        self.scene = scene
        self.server = LiveServer(render(scene, inline_viewer=False), port=port)
        try:
            self.vis = meshcat.Visualizer(window=LiveWindow(self.server))
            draw_scene(self.vis, scene)
            self.vis.set_animation(record(self.vis, scene), play=True,
                                   repetitions=float("inf") if loop else 1)
        except BaseException:
            self.server.close()
            raise

    @property
    def url(self) -> str:
        return self.server.url

    def addresses(self) -> list[tuple]:
        return self.server.addresses()

    def wait_for_browser(self, timeout: float | None = None) -> bool:
        return self.server.wait_for_browser(timeout)

    def open(self) -> "LiveViewer":
        import webbrowser
        webbrowser.open(self.url, new=2)
        return self

    def close(self) -> None:
        self.server.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def __repr__(self) -> str:
        return (f"<LiveViewer {self.scene.name} at {self.url}: {self.scene.nframes} frames, "
                f"slowdown {self.scene.slowdown:g}x, exaggeration {self.scene.exaggerate:g}x>")
