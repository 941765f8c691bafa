"""Where the viewer draws what, at the start of a run: each gear's turning joint, place and
axis, its drawn tooth form and tooth phase, the parts (gears, bearings, mesh flash discs)
in their links, and the view (root transform and camera). No meshcat, no motion here."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import EngineModelError
from ..kinematics import Kinematics, rotation_joint
from ..model import GearTrain, Joint
from .geometry import ToothForm, frame_from_axis, gear_mesh

DEFAULT_PRESSURE_ANGLE_DEG = 20.0
DEFAULT_FACE_WIDTH_MODULES = 8.0        # face width b = 8 m when the model gives none
LAYOUT_TOLERANCE = 0.02                 # drawn pitch circles must fit the centre distance

GEAR_COLOURS = (0xd9a441, 0x4fa36c, 0x8e6fd1, 0xc0623a, 0x3a9fa6, 0xb0b63c, 0xc45c8e)
SHAFT_COLOUR = 0x9aa0a6
BEARING_COLOUR = 0x4f5358
SCISSOR_COLOUR = 0x3f6fd8               # the free half of a scissor gear (a hue no gear has)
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
class PendulumPart:
    """A pendulum of a centrifugal absorber, drawn schematically as a small disc at its
    centre of mass (``in_link``: 4x4 in its own link, axis +z) in front of its gear."""
    link: str
    joint: str
    in_link: np.ndarray
    radius: float
    thickness: float


def pendulum_parts(train: GearTrain, forms: dict[str, ToothForm]) -> list[PendulumPart]:
    """One disc per pendulum of every ``<em:absorber>``: radius 0.6 L (at most a third of the
    pivot spacing), half the gear's face width thick, just in front of the gear's face."""
    parts = []
    for a in train.absorbers:
        spacing = 2 * a.pivot_radius * math.sin(math.pi / max(a.count, 2))
        radius = min(0.6 * a.length, spacing / 3)
        thickness = 0.5 * forms[a.gear].face_width
        place = np.eye(4)
        place[:3, 3] = (a.length, 0.0, 0.5 * forms[a.gear].face_width + 0.5 * thickness + 1e-4)
        parts += [PendulumPart(link, joint, place, radius, thickness)
                  for link, joint in zip(a.links, a.joints)]
    return parts


@dataclass(frozen=True, eq=False)
class MeshPart:
    """A tooth mesh: where its flash is drawn (model world, disc axis +z) and how big."""
    name: str
    gear_a: str
    gear_b: str
    placement: np.ndarray     # 4x4
    radius: float


@dataclass(frozen=True, eq=False)
class Layout:
    """The drawn links at the start of the run: each gear's turning joint (through fixed
    joints: a compound gear turns with its shaft), its axis in its own link frame, and the
    placements (4x4, model world) of all drawn links (the gears, then their carriers)."""
    gear_links: tuple[str, ...]
    links: tuple[str, ...]
    joints: dict[str, Joint]
    start: np.ndarray
    local_axis: dict[str, np.ndarray]
    centres: dict[str, np.ndarray]
    axes: dict[str, np.ndarray]


def start_layout(train: GearTrain, kin: Kinematics, q_start: np.ndarray) -> Layout:
    """The Layout of ``train`` at joint coordinates ``q_start`` (``kin``'s joint order)."""
    by_name = {j.name: j for j in train.joints}
    joints = {}
    for g in train.gears:
        name = rotation_joint(train, g.link)
        if name is None:
            raise EngineModelError(f"gear '{g.link}' has no revolute or continuous joint")
        joints[g.link] = by_name[name]
    gear_links = tuple(g.link for g in train.gears)
    carriers = tuple(dict.fromkeys(joints[l].parent for l in gear_links
                                   if joints[l].parent not in gear_links))
    links = gear_links + carriers
    start = kin.placements(q_start, links)
    local_axis = {l: kin.joint_axis_in_link(q_start, l, joints[l].name) for l in gear_links}
    centres = {l: start[k, :3, 3] for k, l in enumerate(gear_links)}
    axes = {l: start[k, :3, :3] @ local_axis[l] for k, l in enumerate(gear_links)}
    return Layout(gear_links, links, joints, start, local_axis, centres, axes)


def gear_forms(train: GearTrain, centres: dict[str, np.ndarray], axes: dict[str, np.ndarray]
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


def camera_view(lay: Layout, forms: dict[str, ToothForm]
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


def drawn_parts(train: GearTrain, lay: Layout, forms: dict[str, ToothForm],
                mean_axis: np.ndarray, offsets: dict[str, float] | None = None
                ) -> tuple[list[GearPart], list[BearingPart], list[MeshPart]]:
    """The gears (teeth turned by ``tooth_phases``), their bearings and the meshes' flash
    discs, each placed in the link it moves with. ``offsets``: gears drawn shifted along
    their axis by so much (m; the halves of scissor gears, viewer/remedies.py), with the
    colour SCISSOR_COLOUR and no bearing of their own."""
    offsets = offsets or {}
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
        place[:3, 3] = offsets.get(link, 0.0) * place[:3, 2]
        vertices, faces = gear_mesh(form)
        colour = SCISSOR_COLOUR if link in offsets else GEAR_COLOURS[k % len(GEAR_COLOURS)]
        gears.append(GearPart(link, lay.joints[link].name, form, colour, place, vertices, faces,
                              form.bore_radius))
        if link in offsets:
            continue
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
        shift = max(offsets.get(mesh.gear_a, 0.0), offsets.get(mesh.gear_b, 0.0), key=abs)
        point = point + axis * (0.5 * max(fa.face_width, fb.face_width) + 0.4e-3 + shift)
        place = np.eye(4)
        place[:3, :3] = frame_from_axis(axis)
        place[:3, 3] = point
        meshes.append(MeshPart(mesh.name, mesh.gear_a, mesh.gear_b, place,
                               2.6 * max(fa.module, fb.module)))
    return gears, bearings, meshes
