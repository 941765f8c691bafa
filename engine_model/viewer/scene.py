"""What the viewer draws and where, frame by frame: a ``Scene`` built from a Run and its model.

No meshcat here (``draw.py`` sends the scene to meshcat): gear forms and meshes, the pose of
every drawn link at every frame (Pinocchio forward kinematics), the impact flashes, and the
numbers the overlay shows. A Scene is built once and never changed.

Motion shown, for a joint coordinate q(t) with q0 = q(run start):
    rotation:  q_shown = q0 + omega s(t) + X (q - q0 - omega s(t))
    bearing:   q_shown = q0 + X (q - q0)
X is the exaggeration; omega the run's nominal speeds (kinematically compatible with every
mesh: G omega = 0); s(t) the train's rigid progress, the least-squares fit
    s(t) = sum_i w_i omega_i (q_i - q0_i) / sum_i w_i omega_i^2,  w_i = r_b,i^2
(r_b,i the base radius of the gear the joint turns: the fit weighs arc length on the base
circles, the unit of the mesh deflection). The train's own speed changes are thereby not
exaggerated, and the shown mesh deflection is d0 + X (d - d0): rattle inside the backlash is
magnified X times. With X = 1 the true motion is shown.
"""
from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field

import numpy as np

from ..errors import EngineModelError, ModelWarning
from ..model import GearTrain
from ..run import Run
from .geometry import ToothForm, frame_from_axis, gear_mesh

DEFAULT_PRESSURE_ANGLE_DEG = 20.0
DEFAULT_FACE_WIDTH_MODULES = 8.0        # face width b = 8 m when the model gives none
LAYOUT_TOLERANCE = 0.02                 # drawn pitch circles must fit the centre distance
DEFAULT_FPS = 30
MAX_FRAMES = 20000
TEETH_PER_FRAME = 1.0 / 3.0             # automatic slowdown: at most 1/3 tooth per frame
FLASH_DECAY_WALL = 0.15                 # s of screen time for a flash to fall to 1/e
FLASH_FLOOR = 0.2                       # weakest impact still flashes at 20 % intensity
FLASH_CUTOFF = 0.03                     # below this intensity the flash is hidden

GEAR_COLOURS = (0xd9a441, 0x4fa36c, 0x8e6fd1, 0xc0623a, 0x3a9fa6, 0xb0b63c, 0xc45c8e)
FLANK_COLOURS = {"drive": 0xff4a1c, "back": 0x1cd8ff}
SHAFT_COLOUR = 0x9aa0a6
BEARING_COLOUR = 0x4f5358
CAMERA_FOV_DEG = 30.0                   # vertical field of view of the viewer's camera
CAMERA_TILT_DEG = 8.0                   # off the gear axis, so that the faces show width
ASPECT = 1.45                           # width / height the framing assumes


@dataclass(frozen=True, eq=False)
class GearPart:
    """One drawn gear: the link it is on, the joint that turns it, its form and colour, and
    its body as a triangle mesh in the gear frame (axis +z), placed in the link frame by
    ``in_link`` (4x4)."""
    link: str
    joint: str
    form: ToothForm
    colour: int
    in_link: np.ndarray
    vertices: np.ndarray
    faces: np.ndarray
    shaft_radius: float


@dataclass(frozen=True, eq=False)
class BearingPart:
    """The bearing of a gear's shaft, drawn on the link its joint hangs from (its carrier):
    two rings, ``offset`` either side of the gear's mid-plane."""
    link: str
    gear: str
    in_link: np.ndarray       # 4x4: gear axis along +z
    radius: float
    length: float
    offset: float


@dataclass(frozen=True, eq=False)
class MeshPart:
    """A tooth mesh: where its flash is drawn (model world, disc axis +z) and how big."""
    name: str
    gear_a: str
    gear_b: str
    placement: np.ndarray     # 4x4
    radius: float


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

    @property
    def nframes(self) -> int:
        return len(self.t)

    @property
    def duration(self) -> float:
        """Length of the clip on screen (s)."""
        return (self.nframes - 1) / self.fps

    def link_index(self, link: str) -> int:
        return self.links.index(link)


# ---------------------------------------------------------------------------------------
# kinematics
# ---------------------------------------------------------------------------------------

class _Poses:
    """Pinocchio forward kinematics of a model with our joint order; joints are looked up by
    name (Pinocchio orders sibling joints alphabetically) and a continuous joint's angle is
    written as (cos, sin)."""

    def __init__(self, train: GearTrain, joint_names: tuple[str, ...]):
        import pinocchio as pin
        self.pin = pin
        self.model = pin.buildModelFromXML(train.urdf)
        self.data = self.model.createData()
        self.idx_q = np.zeros(len(joint_names), int)
        self.idx_v = np.zeros(len(joint_names), int)
        self.nq = np.zeros(len(joint_names), int)
        for i, name in enumerate(joint_names):
            if not self.model.existJointName(name):
                raise EngineModelError(f"model '{train.name}' has no joint '{name}' of the run")
            joint = self.model.joints[self.model.getJointId(name)]
            self.idx_q[i], self.idx_v[i], self.nq[i] = joint.idx_q, joint.idx_v, joint.nq

    def configuration(self, q: np.ndarray) -> np.ndarray:
        from ..system import pinocchio_configuration
        return pinocchio_configuration(self.pin.neutral(self.model), self.idx_q, self.nq, q)

    def frame_id(self, link: str) -> int | None:
        body = self.pin.FrameType.BODY
        if not self.model.existFrame(link, body):
            return None
        return self.model.getFrameId(link, body)

    def placements(self, q: np.ndarray, links: tuple[str, ...]) -> np.ndarray:
        """(nlinks, 4, 4) world placements of ``links`` at joint coordinates ``q``."""
        self.pin.framesForwardKinematics(self.model, self.data, self.configuration(q))
        out = np.tile(np.eye(4), (len(links), 1, 1))
        for k, link in enumerate(links):
            fid = self.frame_id(link)
            if fid is not None:
                out[k] = self.data.oMf[fid].homogeneous
        return out

    def local_axis(self, q: np.ndarray, link: str, joint_index: int) -> np.ndarray:
        """Axis of rotation of joint ``joint_index`` (ours) in the frame of ``link``."""
        pin = self.pin
        qp = self.configuration(q)
        pin.computeJointJacobians(self.model, self.data, qp)
        pin.updateFramePlacements(self.model, self.data)
        J = pin.getFrameJacobian(self.model, self.data, self.frame_id(link),
                                 pin.ReferenceFrame.LOCAL)
        axis = np.asarray(J)[3:, self.idx_v[joint_index]]
        return axis / np.linalg.norm(axis)


def _rotation_joint(train: GearTrain, link: str):
    """The nearest revolute or continuous joint between ``link`` and the root."""
    by_child = {j.child: j for j in train.joints}
    current = link
    while current in by_child:
        joint = by_child[current]
        if joint.is_rotational:
            return joint
        current = joint.parent
    return None


# ---------------------------------------------------------------------------------------
# gear forms
# ---------------------------------------------------------------------------------------

def _forms(train: GearTrain, centres: dict[str, np.ndarray], axes: dict[str, np.ndarray]
           ) -> tuple[dict[str, ToothForm], list[str]]:
    """The drawn form of every gear, and notes on what was assumed.

    module: the model's; else from the base radius, r_b = z m cos(alpha) / 2, with alpha the
    model's pressure angle or 20 deg. If the pitch circles drawn that way do not fit a
    mesh's centre distance a (more than 2 % off; e.g. models whose line of action is
    perpendicular to the centre line, so that the base circles touch), the module is taken
    from the layout instead, m = 2 a / (z_a + z_b) (averaged over the gear's meshes), so
    that the drawn pitch circles touch. face width: the model's, else 8 m.
    """
    notes: list[str] = []
    by_link = {g.link: g for g in train.gears}
    alpha = {g.link: g.pressure_angle_deg or DEFAULT_PRESSURE_ANGLE_DEG for g in train.gears}
    module = {}
    for g in train.gears:
        if g.module:
            module[g.link] = g.module
        else:
            module[g.link] = 2 * g.base_radius / (g.teeth * math.cos(math.radians(alpha[g.link])))
    layout: dict[str, list[float]] = {}
    for mesh in train.meshes:
        a_vec = centres[mesh.gear_b] - centres[mesh.gear_a]
        axis = axes[mesh.gear_a]
        a = float(np.linalg.norm(a_vec - axis * (axis @ a_vec)))
        za, zb = by_link[mesh.gear_a].teeth, by_link[mesh.gear_b].teeth
        drawn = 0.5 * (za * module[mesh.gear_a] + zb * module[mesh.gear_b])
        if a > 0 and abs(drawn - a) > LAYOUT_TOLERANCE * a:
            for link in (mesh.gear_a, mesh.gear_b):
                layout.setdefault(link, []).append(2 * a / (za + zb))
    from_layout = []
    for link, values in layout.items():
        gear = by_link[link]
        if gear.module:
            notes.append(f"gear '{link}': its module {gear.module * 1e3:.4g} mm does not fit "
                         f"the centre distance of its mesh; drawn as given")
            continue
        old = module[link]
        module[link] = float(np.mean(values))
        from_layout.append(f"{link} {module[link] * 1e3:.4g} mm (not {old * 1e3:.4g})")
    if from_layout:
        notes.append("module from the centre distances, as the base radii at the pressure "
                     "angle would draw pitch circles that overlap or do not touch: "
                     + ", ".join(from_layout))
    forms = {}
    for g in train.gears:
        m = module[g.link]
        width = g.face_width or DEFAULT_FACE_WIDTH_MODULES * m
        pitch = 0.5 * g.teeth * m
        root = pitch - 1.25 * m
        shaft = min(0.18 * pitch, 0.6 * root)
        forms[g.link] = ToothForm(g.teeth, m, alpha[g.link], width, shaft)
    no_width = [g.link for g in train.gears if not g.face_width]
    if no_width:
        notes.append(f"face width {DEFAULT_FACE_WIDTH_MODULES:g} modules (the model gives "
                     f"none) for: {', '.join(no_width)}")
    no_module = [g.link for g in train.gears if not g.module and g.link not in layout]
    if no_module:
        notes.append(f"module from the base radius, r_b = z m cos(alpha) / 2, for: "
                     f"{', '.join(no_module)}")
    return forms, notes


def tooth_phases(train: GearTrain, forms: dict[str, ToothForm],
                 frames: dict[str, np.ndarray]) -> dict[str, float]:
    """The angle (rad, about the gear axis) by which each drawn gear is turned in its own
    frame so that the teeth of every mesh interleave at the start of the run.

    ``frames``: each gear's frame in the world at the start (3x3: x, y, axis). For a mesh a-b
    with u the direction from a's centre to b's and t = n_a x u, the nearest tooth centre of
    gear g lies phi_g (0 <= phi_g < p_g = 2 pi / z_g) past the line of centres in g's turning
    sense, which is sigma_g t with sigma_g = (n_g x d_g) . t (d_g: from g towards the other
    gear). On the common pitch line the teeth of a and the gaps of b coincide when
        sigma_a phi_a / p_a - sigma_b phi_b / p_b = 1/2  (mod 1).
    Gears are visited breadth-first along the meshes; the first gear of each group keeps 0.
    """
    phase: dict[str, float] = {}
    neighbours: dict[str, list] = {}
    for mesh in train.meshes:
        neighbours.setdefault(mesh.gear_a, []).append(mesh.gear_b)
        neighbours.setdefault(mesh.gear_b, []).append(mesh.gear_a)

    def local_angle(link, direction):
        R = frames[link]
        return math.atan2(direction @ R[:, 1], direction @ R[:, 0])

    for g in train.gears:
        if g.link in phase:
            continue
        phase[g.link] = 0.0
        queue = [g.link]
        while queue:
            a = queue.pop(0)
            for b in neighbours.get(a, []):
                if b in phase:
                    continue
                n_a, n_b = frames[a][:, 2], frames[b][:, 2]
                centres = frames[b][:, 3] - frames[a][:, 3]
                u = centres - n_a * (n_a @ centres)
                u /= np.linalg.norm(u)
                t = np.cross(n_a, u)
                p_a, p_b = 2 * math.pi / forms[a].teeth, 2 * math.pi / forms[b].teeth
                sigma_a = float(np.sign(np.cross(n_a, u) @ t))
                sigma_b = float(np.sign(np.cross(n_b, -u) @ t)) or 1.0
                phi_a = (phase[a] - local_angle(a, u)) % p_a
                frac = (sigma_b * (sigma_a * phi_a / p_a - 0.5)) % 1.0
                phase[b] = local_angle(b, -u) + frac * p_b
                queue.append(b)
    return phase


# ---------------------------------------------------------------------------------------
# motion
# ---------------------------------------------------------------------------------------

def parse_window(window) -> tuple[float, float] | None:
    """None, (t0, t1) or 'T0:T1' (s) -> (t0, t1) or None."""
    if window is None:
        return None
    if isinstance(window, str):
        try:
            t0, t1 = (float(x) for x in window.split(":"))
        except ValueError:
            raise EngineModelError(f"window must be T0:T1 in seconds, got '{window}'") from None
    else:
        t0, t1 = (float(x) for x in window)
    if not (math.isfinite(t0) and math.isfinite(t1) and t1 > t0):
        raise EngineModelError(f"window: T1 must be > T0, got {t0:g}:{t1:g}")
    return t0, t1


def _unique(t: np.ndarray) -> np.ndarray:
    """Indices of the samples to interpolate between: at a contact change two samples share
    one time (before, after); positions and velocities are continuous, keep the later."""
    return np.flatnonzero(np.r_[np.diff(t) > 0, True])


def hermite(t: np.ndarray, y: np.ndarray, dy: np.ndarray, tq: np.ndarray) -> np.ndarray:
    """Cubic Hermite interpolation of samples y (nt, n) with derivatives dy at times tq."""
    keep = _unique(t)
    t, y, dy = t[keep], y[keep], dy[keep]
    if len(t) == 1:
        return np.repeat(y[:1], len(tq), axis=0)
    i = np.clip(np.searchsorted(t, tq, side="right") - 1, 0, len(t) - 2)
    h = (t[i + 1] - t[i])[:, None]
    s = ((tq - t[i])[:, None]) / h
    s2, s3 = s * s, s * s * s
    return ((2 * s3 - 3 * s2 + 1) * y[i] + (s3 - 2 * s2 + s) * h * dy[i]
            + (-2 * s3 + 3 * s2) * y[i + 1] + (s3 - s2) * h * dy[i + 1])


def shown_coordinates(q: np.ndarray, q0: np.ndarray, omega: np.ndarray,
                      rotational: np.ndarray, weights: np.ndarray, exaggerate: float
                      ) -> np.ndarray:
    """Joint coordinates to draw (nt, nv) for true ones ``q``; see the module docstring."""
    w = np.where(rotational, weights, 0.0)
    norm = float(np.sum(w * omega ** 2))
    dq = q - q0
    s = (dq @ (w * omega)) / norm if norm > 0 else np.zeros(len(q))
    rigid = np.where(rotational, omega, 0.0)[None, :] * s[:, None]
    return q0 + rigid + exaggerate * (dq - rigid)


def auto_slowdown(tooth_rate: float, fps: float) -> float:
    """The smallest of 1, 2, 5, 10, 20, 50 ... at which no gear turns more than 1/3 of a tooth
    per frame (``tooth_rate``: teeth passing per second of the fastest gear)."""
    need = tooth_rate / (fps * TEETH_PER_FRAME)
    if need <= 1.0:
        return 1.0
    decade = 10 ** math.floor(math.log10(need))
    for step in (1, 2, 5, 10):
        if step * decade >= need * (1 - 1e-12):
            return float(step * decade)
    return float(10 * decade)


def effective_masses(train: GearTrain) -> np.ndarray:
    """m_eff = 1 / (G_f M_ff^-1 G_f^T) of each mesh along its line of action (kg), over the
    joints that are free (not driven); inf where no free joint moves the mesh."""
    from ..system import build_system
    sys = build_system(train)
    free = sys.free_dof
    out = np.full(sys.nmesh, np.inf)
    for j in range(sys.nmesh):
        g = sys.mesh_jacobian[j, free]
        inv = float(g @ sys.free_mass_inverse @ g)
        if inv > 0:
            out[j] = 1.0 / inv
    return out


def impact_impulses(run: Run, mesh: str, window: tuple[float, float]):
    """(t, flank +1/-1, impulse N s, "impulse") of the impacts of ``mesh`` in ``window``: the
    integral of |F| over each impact's first contact (``engine_model.rattle.impacts``), or
    None where that module is missing or cannot treat the run."""
    try:
        from .. import rattle
        found = rattle.impacts(run, mesh, window=window)
    except (ImportError, AttributeError, EngineModelError):
        return None
    return (np.asarray(found.t, float), np.asarray(found.flank, int),
            np.asarray(found.impulse, float), "impulse")


def impact_momenta(run: Run, mesh: str, window: tuple[float, float], effective_mass: float):
    """(t, flank, m_eff |d'| N s, "momentum"): the entry momentum of each impact, with m_eff
    the mesh's effective mass along its line of action (1 kg where it has none)."""
    ev = run.contact_events(mesh)
    hit = ev.is_impact & (ev.t >= window[0]) & (ev.t <= window[1])
    m_eff = effective_mass if math.isfinite(effective_mass) else 1.0
    return (ev.t[hit], ev.after[hit].astype(int), np.abs(ev.velocity[hit]) * m_eff,
            "momentum")


def flash_strength(strength: np.ndarray, reference: float) -> np.ndarray:
    """Flash intensity 0.2 .. 1 of impacts of ``strength`` (N s): sqrt(strength /
    reference), so that the flash's size follows the impulse over a wide range, and at least
    0.2 so that every impact shows; ``reference`` is the strongest impact in the window."""
    strength = np.asarray(strength, float)
    if not reference > 0:
        return np.full(strength.shape, FLASH_FLOOR)
    return np.clip(np.sqrt(np.maximum(strength, 0.0) / reference), FLASH_FLOOR, 1.0)


def flash_intensity(t_frames: np.ndarray, t_impacts: np.ndarray, strength: np.ndarray,
                    decay: float) -> np.ndarray:
    """max_k strength_k exp(-(t - t_k) / decay) over the impacts k at or before each frame
    time t (0 where none); strengths 0..1, decay in s of run time."""
    out = np.zeros(len(t_frames))
    for tk, sk in zip(t_impacts, strength):
        after = t_frames >= tk
        value = sk * np.exp(-(t_frames[after] - tk) / decay)
        out[after] = np.maximum(out[after], value)
    return out


# ---------------------------------------------------------------------------------------
# the scene
# ---------------------------------------------------------------------------------------

def _model_of(run: Run, model, allow_outside: bool) -> GearTrain:
    if isinstance(model, GearTrain):
        return model
    from ..loader import load_model
    path = model or run.meta.get("model_file") or run.meta.get("model_path")
    if not path:
        raise EngineModelError("the run does not say which model file it came from; "
                               "pass the model")
    from pathlib import Path
    if not Path(path).is_file():
        raise EngineModelError(f"the run's model file '{path}' is not there; pass the model "
                               f"(--model)")
    train = load_model(path, allow_outside=allow_outside)
    sha = run.meta.get("model_sha256")
    if model is None and sha and sha != train.sha256:
        warnings.warn(f"{path}: the model file has changed since the run was made; the "
                      f"drawing uses the file as it is now", ModelWarning, stacklevel=3)
    return train


@dataclass(frozen=True, eq=False)
class _Layout:
    """The drawn links at the start of the run: each gear's joint, its axis in its own link
    frame, and the placements (4x4, model world) of all drawn links."""
    gear_links: tuple[str, ...]
    links: tuple[str, ...]
    joints: dict
    start: np.ndarray
    local_axis: dict
    centres: dict
    axes: dict


def _layout(train: GearTrain, kin: _Poses, q_start: np.ndarray, index: dict) -> _Layout:
    joints = {}
    for g in train.gears:
        joint = _rotation_joint(train, g.link)
        if joint is None:
            raise EngineModelError(f"gear '{g.link}' has no revolute or continuous joint")
        joints[g.link] = joint
    gear_links = tuple(g.link for g in train.gears)
    carriers = tuple(dict.fromkeys(joints[l].parent for l in gear_links
                                   if joints[l].parent not in gear_links))
    links = gear_links + carriers
    start = kin.placements(q_start, links)
    local_axis = {l: kin.local_axis(q_start, l, index[joints[l].name]) for l in gear_links}
    centres = {l: start[k, :3, 3] for k, l in enumerate(gear_links)}
    axes = {l: start[k, :3, :3] @ local_axis[l] for k, l in enumerate(gear_links)}
    return _Layout(gear_links, links, joints, start, local_axis, centres, axes)


def _view(lay: _Layout, forms: dict[str, ToothForm]
          ) -> tuple[np.ndarray, tuple[float, float, float], np.ndarray]:
    """(root 4x4, camera position, mean gear axis): the mean gear axis turned to +z, the
    longest spread of the gear centres to +x (first gear on the left), the train centred on
    the origin, the camera at a distance that shows all tip circles."""
    ref = lay.axes[lay.gear_links[0]]
    mean_axis = sum(a if a @ ref >= 0 else -a for a in lay.axes.values())
    mean_axis = mean_axis / np.linalg.norm(mean_axis)
    pts = np.array([lay.centres[l] for l in lay.gear_links])
    flat = pts - np.outer(pts @ mean_axis, mean_axis)
    spread = flat - flat.mean(axis=0)
    if len(pts) > 1 and np.linalg.norm(spread) > 0:
        u = np.linalg.svd(spread, full_matrices=False)[2][0]
        u = u - mean_axis * (u @ mean_axis)
        if u @ (flat[-1] - flat[0]) < 0:
            u = -u
    else:
        u = frame_from_axis(mean_axis)[:, 0]
    u /= np.linalg.norm(u)
    R = np.vstack([u, np.cross(mean_axis, u), mean_axis])     # rows: viewer axes in world
    view = (R @ pts.T).T
    tips = np.array([forms[l].tip_radius for l in lay.gear_links])
    lo, hi = (view[:, :2] - tips[:, None]).min(0), (view[:, :2] + tips[:, None]).max(0)
    root = np.eye(4)
    root[:3, :3] = R
    root[:3, 3] = -np.r_[0.5 * (lo + hi), view[:, 2].mean()]
    half_w, half_h = 0.5 * (hi - lo)
    tan_half_fov = math.tan(math.radians(CAMERA_FOV_DEG) / 2)
    distance = 1.2 * max(half_h / tan_half_fov, half_w / (ASPECT * tan_half_fov))
    distance += 0.5 * max(f.face_width for f in forms.values())
    # meshcat's camera frame is turned +90 deg about x: (x, y, z) there is (x, -z, y) here;
    # look down the gear axis, tilted a little so the faces show their width
    tilt = math.radians(CAMERA_TILT_DEG)
    return root, (0.0, distance * math.cos(tilt), distance * math.sin(tilt)), mean_axis


def _parts(train: GearTrain, lay: _Layout, forms: dict[str, ToothForm], mean_axis: np.ndarray
           ) -> tuple[list[GearPart], list[BearingPart], list[MeshPart]]:
    world_frames = {}
    for k, link in enumerate(lay.gear_links):
        F = np.zeros((3, 4))
        F[:, :3] = lay.start[k, :3, :3] @ frame_from_axis(lay.local_axis[link])
        F[:, 3] = lay.start[k, :3, 3]
        world_frames[link] = F
    phases = tooth_phases(train, forms, world_frames)
    gears, bearings = [], []
    for k, link in enumerate(lay.gear_links):
        form = forms[link]
        c, s = math.cos(phases[link]), math.sin(phases[link])
        place = np.eye(4)
        place[:3, :3] = frame_from_axis(lay.local_axis[link]) @ np.array(
            [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        vertices, faces = gear_mesh(form)
        gears.append(GearPart(link, lay.joints[link].name, form,
                              GEAR_COLOURS[k % len(GEAR_COLOURS)], place, vertices, faces,
                              form.bore_radius))
        carrier = lay.joints[link].parent
        in_carrier = np.linalg.inv(lay.start[lay.links.index(carrier)]) @ lay.start[k] @ place
        length = 0.35 * form.face_width
        bearings.append(BearingPart(carrier, link, in_carrier, 1.8 * form.bore_radius, length,
                                    0.5 * form.face_width + 0.6 * length))
    meshes = []
    for mesh in train.meshes:
        fa, fb = forms[mesh.gear_a], forms[mesh.gear_b]
        ca, cb = lay.centres[mesh.gear_a], lay.centres[mesh.gear_b]
        axis = lay.axes[mesh.gear_a]
        if axis @ mean_axis < 0:
            axis = -axis
        across = cb - ca
        across = across - axis * (axis @ across)
        point = ca + across * fa.pitch_radius / (fa.pitch_radius + fb.pitch_radius)
        point = point + axis * (0.5 * max(fa.face_width, fb.face_width) + 0.4e-3)
        place = np.eye(4)
        place[:3, :3] = frame_from_axis(axis)
        place[:3, 3] = point
        meshes.append(MeshPart(mesh.name, mesh.gear_a, mesh.gear_b, place,
                               2.6 * max(fa.module, fb.module)))
    return gears, bearings, meshes


def nominal_speeds(run: Run, train: GearTrain) -> np.ndarray:
    """The run's nominal speeds (rad/s, run joint order): ``run.parameters``, or, for
    format-1 files that did not store them, the model's (``System.omega_nominal``)."""
    stored = run.parameters.joint_nominal_speed
    if len(stored) == len(run.joint_names) and np.all(np.isfinite(stored)):
        return np.asarray(stored, float)
    from ..system import build_system
    sys = build_system(train)
    return np.array([sys.omega_nominal[sys.joint_names.index(n)] for n in run.joint_names])


def _frame_times(run: Run, train: GearTrain, lay: _Layout, index: dict,
                 window: tuple[float, float], slowdown: float | None, fps: int
                 ) -> tuple[np.ndarray, float]:
    t0, t1 = window
    t_run = np.asarray(run.t, float)
    sel = (t_run >= t0) & (t_run <= t1)
    tooth_rate = 0.0
    for g in train.gears:
        speed = np.abs(run.velocities[sel, index[lay.joints[g.link].name]]).max(initial=0.0)
        tooth_rate = max(tooth_rate, speed * g.teeth / (2 * math.pi))
    if slowdown is None:
        slowdown = auto_slowdown(tooth_rate, fps)
    step = 1.0 / (fps * slowdown)
    nframes = int(math.floor((t1 - t0) / step + 1e-9)) + 1
    if nframes > MAX_FRAMES:
        raise EngineModelError(f"{nframes} frames ({t1 - t0:g} s at slowdown {slowdown:g}, "
                               f"{fps} fps) is more than {MAX_FRAMES}; choose a shorter "
                               f"window or a smaller slowdown")
    if nframes < 2:
        raise EngineModelError(f"window {t0:g}:{t1:g} s is shorter than one frame at slowdown "
                               f"{slowdown:g}")
    return t0 + step * np.arange(nframes), float(slowdown)


def _flashes(run: Run, train: GearTrain, t_frames: np.ndarray, slowdown: float
             ) -> tuple[np.ndarray, float, int, str]:
    """(flash (nframes, nmesh, 2), reference strength N s, impacts in the window, source)."""
    t0, t1 = float(t_frames[0]), float(t_frames[-1])
    decay = FLASH_DECAY_WALL / slowdown
    t_lo = max(t0 - 5 * decay, float(run.t[0]))       # flashes that reach into the window
    masses = None
    events, sources = [], set()
    for j, mesh in enumerate(train.meshes):
        if mesh.name not in run.mesh_names:
            continue
        found = impact_impulses(run, mesh.name, (t_lo, t1))
        if found is None:
            if masses is None:
                masses = effective_masses(train)
            found = impact_momenta(run, mesh.name, (t_lo, t1), float(masses[j]))
        t_imp, flank, strength, source = found
        sources.add(source)
        events.append((j, t_imp, flank, strength))
    inside = [s[t >= t0] for _, t, _, s in events]
    reference = max((float(s.max()) for s in inside if len(s)), default=0.0)
    flash = np.zeros((len(t_frames), len(train.meshes), 2))
    for j, t_imp, flank, strength in events:
        rel = flash_strength(strength, reference)
        for f, sign in enumerate((1, -1)):
            pick = flank == sign
            flash[:, j, f] = flash_intensity(t_frames, t_imp[pick], rel[pick], decay)
    flash[flash < FLASH_CUTOFF] = 0.0
    source = "momentum" if "momentum" in sources else "impulse"
    return flash, reference, int(sum(len(s) for s in inside)), source


def build_scene(run: Run, model: GearTrain | str | None = None, *,
                slowdown: float | None = None, window=None, exaggerate: float = 1.0,
                fps: int = DEFAULT_FPS, allow_outside: bool = False) -> Scene:
    """The Scene of ``run``: gears of ``model`` (default: reloaded from the run's model
    file), frames every 1/(fps slowdown) s of run time inside ``window`` (T0, T1) (default:
    the whole run), vibration magnified ``exaggerate`` times (see the module docstring).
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
    kin = _Poses(train, names)
    q_start = np.asarray(run.positions[0], float)
    lay = _layout(train, kin, q_start, index)
    forms, notes = _forms(train, lay.centres, lay.axes)
    root, camera, mean_axis = _view(lay, forms)
    gears, bearings, meshes = _parts(train, lay, forms, mean_axis)

    t_frames, slowdown = _frame_times(run, train, lay, index, (t0, t1), slowdown, fps)
    q = hermite(t_run, run.positions, run.velocities, t_frames)
    omega = nominal_speeds(run, train)
    weights = np.zeros(len(names))
    for g in train.gears:
        weights[index[lay.joints[g.link].name]] = g.base_radius ** 2
    rotational = np.array([u == "rad" for u in run.joint_units])
    shown = shown_coordinates(q, q_start, omega, rotational, weights, exaggerate)
    poses = np.stack([kin.placements(row, lay.links) for row in shown])
    keep = _unique(t_run)
    speeds = np.column_stack([
        np.interp(t_frames, t_run[keep], run.velocities[keep, index[lay.joints[l].name]])
        * 60 / (2 * math.pi) for l in lay.gear_links])
    flash, reference, impacts, source = _flashes(run, train, t_frames, slowdown)
    if source == "momentum":
        notes.append("impact strength: entry momentum m_eff |d'| (engine_model.rattle's "
                     "impulse was not available)")
    return Scene(name=train.name, links=lay.links, gears=tuple(gears),
                 bearings=tuple(bearings), meshes=tuple(meshes), root=root,
                 camera_position=camera, fps=int(fps), slowdown=slowdown,
                 exaggerate=float(exaggerate), window=(t0, t1), t=t_frames, poses=poses,
                 flash=flash, speeds_rpm=speeds, impulse_ref=reference, impacts=impacts,
                 strength=source, notes=tuple(notes))
