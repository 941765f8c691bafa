"""The HTML page of the viewer, the same for the live server and the exported file.

It runs meshcat's own viewer (``meshcat/viewer/dist/main.min.js``: three.js, the orbit
camera, and the Animations panel with play, pause, reset, a time scrubber and a time scale)
and adds an overlay in HTML (meshcat's Python API has no text overlay): model name, run
time, slowdown and exaggeration, each gear's speed, and the flash colours. The overlay reads
the animation time of meshcat's animator on every browser frame, so it follows play, pause
and scrubbing alike.

URL fragment (both pages): ``#t=0.05`` shows the run at t = 0.05 s, paused; ``overlay=0``
hides the overlay; ``controls=0`` hides meshcat's control panel. Join them with '&'.
"""
from __future__ import annotations

import html
import json
from pathlib import Path

from .flashes import FLANK_COLOURS
from .scene import Scene


def viewer_script_path() -> Path:
    from .meshcat_import import import_meshcat
    meshcat = import_meshcat()
    return Path(meshcat.__file__).parent / "viewer" / "dist" / "main.min.js"


def overlay_data(scene: Scene) -> dict:
    """What the overlay shows, per frame where it changes."""
    return {
        "name": scene.name,
        "t0": float(scene.t[0]),
        "dt": float(scene.t[1] - scene.t[0]) if scene.nframes > 1 else 0.0,
        "n": scene.nframes,
        "fps": scene.fps,
        "slowdown": scene.slowdown,
        "exaggerate": scene.exaggerate,
        "gears": [{"name": g.link, "colour": f"#{g.colour:06x}",
                   "rpm": [round(float(x), 1) for x in scene.speeds_rpm[:, k]]}
                  for k, g in enumerate(scene.gears)],
        "flanks": {k: f"#{v:06x}" for k, v in FLANK_COLOURS.items()},
        "impulse_ref": scene.impulse_ref,
        "impacts": scene.impacts,
        "strength": "impulse" if scene.strength == "impulse" else "entry momentum",
    }


_STYLE = """
body { margin: 0; background: linear-gradient(#f5f6f8, #c3c8d0); }
#meshcat-pane { width: 100vw; height: 100vh; overflow: hidden; }
#em-overlay { position: absolute; left: 10px; top: 10px; padding: 8px 11px;
  font: 13px/1.45 ui-monospace, "DejaVu Sans Mono", monospace; color: #1d2126;
  background: rgba(255, 255, 255, 0.82); border-radius: 6px; pointer-events: none;
  box-shadow: 0 1px 4px rgba(0, 0, 0, 0.25); white-space: pre; }
#em-overlay .em-title { font-weight: bold; }
#em-overlay .em-swatch { display: inline-block; width: 0.9em; height: 0.9em;
  vertical-align: -0.1em; margin-right: 0.4em; border-radius: 2px; }
#em-overlay .em-note { color: #b3261e; }
"""

_SCRIPT = r"""
(function () {
  const EM = JSON.parse(document.getElementById("em-data").textContent);
  const params = new URLSearchParams(location.hash.replace(/^#/, ""));
  const box = document.getElementById("em-overlay");
  function line(parent, cls) {
    const d = document.createElement("div");
    if (cls) d.className = cls;
    parent.appendChild(d);
    return d;
  }
  function swatch(parent, colour) {
    const s = document.createElement("span");
    s.className = "em-swatch";
    s.style.background = colour;
    parent.appendChild(s);
  }
  line(box, "em-title").textContent = EM.name;
  const timeLine = line(box);
  line(box).textContent = "slowdown " + EM.slowdown + "x   exaggeration " + EM.exaggerate + "x";
  const rpm = EM.gears.map(function (g) {
    const d = line(box);
    swatch(d, g.colour);
    const name = document.createElement("span");
    name.textContent = g.name.padEnd(12);
    d.appendChild(name);
    const value = document.createElement("span");
    d.appendChild(value);
    return value;
  });
  const flashes = line(box);
  flashes.appendChild(document.createTextNode("impact: "));
  swatch(flashes, EM.flanks.drive);
  flashes.appendChild(document.createTextNode("drive flank  "));
  swatch(flashes, EM.flanks.back);
  flashes.appendChild(document.createTextNode("back flank"));
  line(box).textContent = EM.impacts + " impacts; flash size ~ " + EM.strength +
      ", full = " + (EM.impulse_ref * 1e3).toPrecision(3) + " mN s";
  const note = line(box, "em-note");
  if (params.get("overlay") === "0") box.style.display = "none";
  if (params.get("controls") === "0") {
    const style = document.createElement("style");
    style.textContent = ".dg.main { display: none !important; }";
    document.head.appendChild(style);
  }

  function frame() {
    const a = viewer.animator;
    const k = Math.round(((a && a.time) || 0) * EM.fps);
    return Math.max(0, Math.min(EM.n - 1, k));
  }
  function show() {
    const k = frame();
    timeLine.textContent = "t = " + (EM.t0 + k * EM.dt).toFixed(5) + " s   frame " +
        (k + 1) + "/" + EM.n;
    EM.gears.forEach(function (g, i) {
      rpm[i].textContent = g.rpm[k].toFixed(0).padStart(7) + " rpm";
    });
    requestAnimationFrame(show);
  }
  function seek() {
    const p = new URLSearchParams(location.hash.replace(/^#/, ""));
    if (!p.has("t") || !viewer.animator || !viewer.animator.actions.length) return;
    const clip = Math.max(0, (parseFloat(p.get("t")) - EM.t0) * EM.slowdown);
    viewer.animator.pause();
    viewer.animator.seek(clip);
    viewer.animator.display_progress(clip);
  }
  const load = viewer.set_animation.bind(viewer);
  viewer.set_animation = function (animations, options) {
    load(animations, options);
    seek();
    window.emReady = true;
  };
  window.addEventListener("hashchange", seek);
  window.emNote = function (text) { note.textContent = text; };
  show();
})();
"""

_EXPORT_BOOT = r"""
(function () {
  const commands = JSON.parse(document.getElementById("em-commands").textContent);
  for (const c of commands) {
    const bin = atob(c);
    const bytes = new Uint8Array(bin.length);
    for (let i = 0; i < bin.length; i++) bytes[i] = bin.charCodeAt(i);
    viewer.handle_command_bytearray(bytes);
  }
})();
"""

_LIVE_BOOT = r"""
(function () {
  viewer.connect("ws://" + location.host + "/ws");
  viewer.connection.addEventListener("close", function () {
    window.emNote("the viewer server has stopped");
  });
})();
"""


def _json(value) -> str:
    """JSON safe inside a <script> element."""
    return json.dumps(value, separators=(",", ":")).replace("</", "<\\/")


def render(scene: Scene, *, commands: list[str] | None = None, inline_viewer: bool = True
           ) -> str:
    """The page: with ``commands`` (base64 meshcat commands) a self-contained file that
    draws the scene by itself; without, a page that gets them from the live server's
    websocket (``/ws``) and loads the viewer from ``/static/main.min.js``."""
    if inline_viewer:
        viewer = "<script>\n" + viewer_script_path().read_text(encoding="utf-8") + "\n</script>"
    else:
        viewer = '<script src="/static/main.min.js"></script>'
    parts = [
        "<!DOCTYPE html>", "<html>", "<head>", '<meta charset="utf-8">',
        f"<title>{html.escape(scene.name)} - engine_model viewer</title>",
        f"<style>{_STYLE}</style>", "</head>", "<body>",
        '<div id="meshcat-pane"></div>', '<div id="em-overlay"></div>',
        f'<script type="application/json" id="em-data">{_json(overlay_data(scene))}</script>',
    ]
    if commands is not None:
        parts.append(f'<script type="application/json" id="em-commands">{_json(commands)}'
                     f"</script>")
    parts += [viewer,
              '<script>var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));'
              "</script>",
              f"<script>{_SCRIPT}</script>",
              f"<script>{_EXPORT_BOOT if commands is not None else _LIVE_BOOT}</script>",
              "</body>", "</html>", ""]
    return "\n".join(parts)
