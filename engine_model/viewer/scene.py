"""What the viewer draws and where, frame by frame: a ``Scene`` built from a Run and its model.

No meshcat here (``draw.py`` sends the scene to meshcat). ``build_scene`` assembles the
roles: ``layout`` (gear places, forms, tooth phases, the parts and the view), ``motion``
(frame times, the shown coordinates; their formula is in its docstring), Pinocchio's forward
kinematics (``engine_model.kinematics``) for the pose of every drawn link at every frame, and
``flashes`` (the impact flashes). A Scene is built once and never changed.
"""
from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import EngineModelError, ModelWarning
from ..kinematics import Kinematics
from ..loader import load_model
from ..model import GearTrain
from ..run import Run
from .flashes import impact_flashes
from .layout import (BearingPart, GearPart, MeshPart, PendulumPart, camera_view, drawn_parts,
                     gear_forms, pendulum_parts, start_layout)
from .remedies import JournalPart, journal_parts, scissor_halves
from .motion import (DEFAULT_FPS, frame_times, hermite, linear_interpolation, nominal_speeds,
                     parse_window, shown_coordinates)


@dataclass(frozen=True, eq=False)
class Scene:
    """Everything one viewing of a run draws. Times in s; ``t`` are the frame times of the
    run (the clip plays them ``slowdown`` times slower at ``fps`` frames per second)."""
    name: str
    links: tuple[str, ...]            # drawn links, scene paths train/<link>
    gears: tuple[GearPart, ...]
    bearings: tuple[BearingPart, ...]
    meshes: tuple[MeshPart, ...]
    root: np.ndarray                  # 4x4: model world -> viewer (train centred, axis +z)
    camera_position: tuple[float, float, float]   # in meshcat's rotated camera frame
    fps: int
    slowdown: float
    exaggerate: float
    window: tuple[float, float]
    t: np.ndarray                     # (nframes,)
    poses: np.ndarray                 # (nframes, nlinks, 4, 4) link -> model world
    flash: np.ndarray                 # (nframes, nmesh, 2) intensity 0..1, [drive, back]
    speeds_rpm: np.ndarray            # (nframes, ngears)
    impulse_ref: float                # N s of an impact flashing at full size
    impacts: int                      # impacts inside the window
    strength: str = "impulse"         # what impulse_ref measures: "impulse" or "momentum"
    notes: tuple[str, ...] = field(default=())
    pendulums: tuple[PendulumPart, ...] = ()   # absorber pendulums, links after ``links``
    journals: tuple[JournalPart, ...] = ()     # journal bearings: clearance circle, path

    @property
    def nframes(self) -> int:
        return len(self.t)

    @property
    def duration(self) -> float:
        """Length of the clip on screen (s)."""
        return (self.nframes - 1) / self.fps

    def link_index(self, link: str) -> int:
        return self.links.index(link)


def _model_of(run: Run, model, allow_outside: bool) -> GearTrain:
    if isinstance(model, GearTrain):
        return model
    path = model or run.meta.get("model_file") or run.meta.get("model_path")
    if not path:
        raise EngineModelError("the run does not say which model file it came from; "
                               "pass the model")
    if not Path(path).is_file():
        raise EngineModelError(f"the run's model file '{path}' is not there; pass the model "
                               f"(--model)")
    train = load_model(path, allow_outside=allow_outside)
    sha = run.meta.get("model_sha256")
    if model is None and sha and sha != train.sha256:
        warnings.warn(f"{path}: the model file has changed since the run was made; the "
                      f"drawing uses the file as it is now", ModelWarning, stacklevel=3)
    return train


def build_scene(run: Run, model: GearTrain | str | None = None, *,
                slowdown: float | None = None, window=None, exaggerate: float = 1.0,
                fps: int = DEFAULT_FPS, allow_outside: bool = False) -> Scene:
    """The Scene of ``run``: gears of ``model`` (default: reloaded from the run's model
    file), frames every 1/(fps slowdown) s of run time inside ``window`` (T0, T1) (default:
    the whole run), vibration magnified ``exaggerate`` times (see ``motion``).
    ``slowdown`` None picks the smallest 1-2-5 value that shows at most 1/3 tooth of turn per
    frame; 1 is real time."""
    if not (isinstance(fps, (int, np.integer)) and 1 <= fps <= 240):
        raise EngineModelError(f"fps must be a whole number in 1 .. 240, got {fps!r}")
    if not (math.isfinite(exaggerate) and exaggerate > 0):
        raise EngineModelError(f"exaggerate must be > 0, got {exaggerate!r}")
    if slowdown is not None and not (math.isfinite(slowdown) and slowdown > 0):
        raise EngineModelError(f"slowdown must be > 0, got {slowdown!r}")
    train = _model_of(run, model, allow_outside)
    if set(train.joint_names) != set(run.joint_names):
        raise EngineModelError(f"model '{train.name}' has joints {', '.join(train.joint_names)}"
                               f"; the run has {', '.join(run.joint_names)}")
    if not train.gears:
        raise EngineModelError(f"model '{train.name}' has no gears to draw")
    t_run = np.asarray(run.t, float)
    if len(t_run) < 2:
        raise EngineModelError("the run has fewer than two samples")
    win = parse_window(window) or (float(t_run[0]), float(t_run[-1]))
    t0, t1 = max(win[0], float(t_run[0])), min(win[1], float(t_run[-1]))
    if not t1 > t0:
        raise EngineModelError(f"window {win[0]:g}:{win[1]:g} s is outside the run "
                               f"({t_run[0]:g} .. {t_run[-1]:g} s)")

    names = tuple(run.joint_names)
    index = {n: i for i, n in enumerate(names)}
    kin = Kinematics(train, names)
    q_start = np.asarray(run.positions[0], float)
    lay = start_layout(train, kin, q_start)
    forms, notes = gear_forms(train, lay.centres, lay.axes)
    root, camera, mean_axis = camera_view(lay, forms)
    forms, offsets = scissor_halves(train, forms, lay, mean_axis)
    gears, bearings, meshes = drawn_parts(train, lay, forms, mean_axis, offsets)

    column = {g.link: index[lay.joints[g.link].name] for g in train.gears}
    t_frames, slowdown = frame_times(run, [(g.teeth, column[g.link]) for g in train.gears],
                                     (t0, t1), slowdown, fps)
    q = hermite(t_run, run.positions, run.velocities, t_frames)
    omega = nominal_speeds(run, train)
    weights = np.zeros(len(names))
    for g in train.gears:                       # a compound shaft turns two gears
        weights[column[g.link]] += g.base_radius ** 2
    rotational = np.array([u == "rad" for u in run.joint_units])
    shown = shown_coordinates(q, q_start, omega, rotational, weights, exaggerate)
    pendulums = pendulum_parts(train, forms)
    journals = journal_parts(train, kin, lay, forms, q, names, exaggerate, mean_axis)
    for p in pendulums:                         # swings are shown as they are, not magnified
        shown[:, index[p.joint]] = q[:, index[p.joint]]
    links = lay.links + tuple(p.link for p in pendulums)
    poses = np.stack([kin.placements(row, links) for row in shown])
    speeds = np.column_stack([
        linear_interpolation(t_run, run.velocities[:, column[l]], t_frames) * 60 / (2 * math.pi)
        for l in lay.gear_links])
    flash, reference, impacts, source = impact_flashes(run, train, t_frames, slowdown)
    if source == "momentum":
        notes.append("impact strength: entry momentum m_eff |d'| (engine_model.rattle's "
                     "impulse was not available)")
    return Scene(name=train.name, links=links, gears=tuple(gears),
                 bearings=tuple(bearings), meshes=tuple(meshes), root=root,
                 camera_position=camera, fps=int(fps), slowdown=slowdown,
                 exaggerate=float(exaggerate), window=(t0, t1), t=t_frames, poses=poses,
                 flash=flash, speeds_rpm=speeds, impulse_ref=reference, impacts=impacts,
                 strength=source, notes=tuple(notes), pendulums=tuple(pendulums),
                 journals=tuple(journals))
