"""Send a Scene to meshcat: the static parts once (``draw_scene``), then frame by frame.

``draw_frame(vis, scene, i)`` takes either a meshcat ``Visualizer`` (live: frame i is shown
now) or ``Animation.at_frame(vis, i)`` (recording: frame i becomes keyframe i of the clip),
so the live view and the exported page are drawn by the same code. ``record`` makes the
whole clip.

Scene paths (under the visualizer's root, ``/meshcat``):
    train/<link>                 one node per drawn link, posed in the model's world;
        gear, shaft              on a gear link (the node turns with it)
        bearing_<gear>/front|back  on the link the gear's joint hangs from (its carrier)
        pendulum                 on an absorber's pendulum link: a disc at its mass
    journals/<gear>/ring|path|centre   a journal bearing: clearance circle, the path of the
                                 journal's centre, the centre now (viewer/remedies.py)
    impacts/<mesh>/drive|back    the flash discs of each tooth mesh, at its pitch point
The root node carries ``scene.root`` (the train centred, its gears' axis towards the camera).
"""
from __future__ import annotations

import numpy as np

from .flashes import FLANK_COLOURS
from .layout import BEARING_COLOUR, CAMERA_FOV_DEG, SHAFT_COLOUR

JOURNAL_COLOUR = 0x202428               # the clearance circle
JOURNAL_PATH_COLOUR = 0x7cb342          # the journal centre's path and dot
from .scene import Scene

FLANKS = ("drive", "back")
_Y_TO_Z = np.array([[1.0, 0, 0, 0], [0, 0, -1, 0], [0, 1, 0, 0], [0, 0, 0, 1]])


def _meshcat():
    from .meshcat_import import import_meshcat
    return import_meshcat()


def _translation(z: float) -> np.ndarray:
    T = np.eye(4)
    T[2, 3] = z
    return T


def _set_property(vis, key: str, jstype: str, value) -> None:
    """Visualizer.set_property(key, value) and AnimationFrameVisualizer.set_property(key,
    jstype, value) differ only in the three.js type name of the keyframe track."""
    if isinstance(vis, _meshcat().animation.AnimationFrameVisualizer):
        vis.set_property(key, jstype, value)
    else:
        vis.set_property(key, value)


def flash_scale(intensity: float) -> float:
    """Size of a flash disc (x its full size) for an intensity 0..1: 0.35 .. 1."""
    return 0.35 + 0.65 * float(intensity) if intensity > 0 else 1e-3


def draw_scene(vis, scene: Scene) -> None:
    """Put the static scene (gears, shafts, bearings, flash discs, camera, background) into
    ``vis`` and show frame 0."""
    mc = _meshcat()
    g = mc.geometry
    vis["train"].delete()
    vis["impacts"].delete()
    vis["journals"].delete()
    vis.set_transform(scene.root)
    # the page's own background shows through (meshcat's gradient texture renders black in
    # some WebGL implementations)
    vis["/Background"].set_property("visible", False)
    vis["/Grid"].set_property("visible", False)
    vis["/Axes"].set_property("visible", False)
    vis["/Cameras/default/rotated"].set_object(
        g.PerspectiveCamera(fov=CAMERA_FOV_DEG, aspect=1.0, near=0.005, far=50.0))
    vis["/Cameras/default/rotated/<object>"].set_property("position", list(scene.camera_position))

    train = vis["train"]
    for gear in scene.gears:
        node = train[gear.link]
        node["gear"].set_object(g.TriangularMeshGeometry(gear.vertices, gear.faces),
                                g.MeshPhongMaterial(color=gear.colour, shininess=40,
                                                    specular=0x2a2a2a))
        node["gear"].set_transform(gear.in_link)
        length = 2.6 * gear.form.face_width
        node["shaft"].set_object(g.Cylinder(length, gear.shaft_radius),
                                 g.MeshPhongMaterial(color=SHAFT_COLOUR, shininess=60))
        node["shaft"].set_transform(gear.in_link @ _Y_TO_Z)
    for bearing in scene.bearings:
        node = train[bearing.link][f"bearing_{bearing.gear}"]
        for side, sign in (("front", 1.0), ("back", -1.0)):
            node[side].set_object(g.Cylinder(bearing.length, bearing.radius),
                                  g.MeshPhongMaterial(color=BEARING_COLOUR, shininess=20))
            node[side].set_transform(bearing.in_link @ _translation(sign * bearing.offset)
                                     @ _Y_TO_Z)
    for p in scene.pendulums:
        train[p.link]["pendulum"].set_object(g.Cylinder(p.thickness, p.radius),
                                             g.MeshPhongMaterial(color=BEARING_COLOUR))
        train[p.link]["pendulum"].set_transform(p.in_link @ _Y_TO_Z)
    for j in scene.journals:
        node = vis["journals"][j.gear]
        node["ring"].set_object(g.LineLoop(g.PointsGeometry(j.ring().T.astype(np.float32)),
                                           g.LineBasicMaterial(color=JOURNAL_COLOUR)))
        node["path"].set_object(g.Line(g.PointsGeometry(j.path.T.astype(np.float32)),
                                       g.LineBasicMaterial(color=JOURNAL_PATH_COLOUR)))
        node["centre"].set_object(g.Sphere(0.08 * j.ring_radius),
                                  g.MeshBasicMaterial(color=JOURNAL_PATH_COLOUR))
    for mesh in scene.meshes:
        node = vis["impacts"][mesh.name]
        node.set_transform(mesh.placement)
        for flank in FLANKS:
            colour = FLANK_COLOURS[flank]
            disc = node[flank]
            disc["core"].set_object(
                g.Cylinder(0.3e-3, mesh.radius),
                g.MeshBasicMaterial(color=colour, transparent=True, opacity=0.92))
            disc["core"].set_transform(_translation(0.2e-3) @ _Y_TO_Z)
            disc["halo"].set_object(
                g.Cylinder(0.2e-3, 2.0 * mesh.radius),
                g.MeshBasicMaterial(color=colour, transparent=True, opacity=0.35))
            disc["halo"].set_transform(_Y_TO_Z)
    draw_frame(vis, scene, 0)


def draw_frame(vis, scene: Scene, i: int) -> None:
    """Pose every link and size every flash as at frame ``i``; ``vis`` is a Visualizer or an
    ``Animation.at_frame(vis, i)``."""
    train = vis["train"]
    poses = scene.poses[i]
    for k, link in enumerate(scene.links):
        train[link].set_transform(poses[k])
    for j in scene.journals:
        T = np.eye(4)
        T[:3, 3] = j.path[i]
        vis["journals"][j.gear]["centre"].set_transform(T)
    for j, mesh in enumerate(scene.meshes):
        node = vis["impacts"][mesh.name]
        for f, flank in enumerate(FLANKS):
            intensity = float(scene.flash[i, j, f])
            s = flash_scale(intensity)
            _set_property(node[flank], "visible", "boolean", bool(intensity > 0))
            _set_property(node[flank], "scale", "vector3", [s, s, s])


def record(vis, scene: Scene):
    """The whole clip as a meshcat Animation (keyframe i = frame i, at ``scene.fps``)."""
    mc = _meshcat()
    animation = mc.animation.Animation(default_framerate=scene.fps)
    for i in range(scene.nframes):
        draw_frame(animation.at_frame(vis, i), scene, i)
    return animation
