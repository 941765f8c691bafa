"""The mesh geometry of a gear train, read from its Pinocchio model (engine_model/
kinematics.py): line-of-action Jacobian rows, what the reader derives from gear data
(lines of action, ISO 6336 stiffness, damping from a damping ratio, the contact-ratio
stiffness variation), the load-time checks only the mass matrix can make, and the nominal
speeds the drives give through the meshes.
"""
from __future__ import annotations

import dataclasses
import threading
from dataclasses import dataclass
from typing import Callable

import numpy as np
import scipy.linalg

from .gear_fit import GearDisc, MeshFit, mesh_fit, tip_overlaps
from .gears import GearPair
from .kinematics import Kinematics, rotation_joint
from .model import GearTrain, Mesh, damping_from_ratio
from .tables import PeriodicTable, periodic_table_from_arrays

Fail = Callable[[str, "int | None"], Exception]
_CHECK_SAMPLES = 3
_CONSTANT_RTOL = 1e-10


@dataclass(frozen=True)
class _GearEnd:
    origin: np.ndarray
    jacobian: np.ndarray
    axis: np.ndarray
    base_radius: float
    joint: str


def _gear_end(train, kin, q, mesh, link, fail) -> _GearEnd:
    gears = {g.link: g for g in train.gears}
    joint = rotation_joint(train, link)
    if joint is None:
        raise fail(f"mesh '{mesh.name}': gear '{link}' has no revolute or continuous joint to "
                   f"turn on", mesh.line)
    origin, J = kin.frame_jacobian(q, link)
    axis = J[3:, kin.names.index(joint)]
    return _GearEnd(origin, J, axis / np.linalg.norm(axis), gears[link].base_radius, joint)


def _centre_line(a: _GearEnd, b: _GearEnd) -> tuple[np.ndarray, float]:
    """Unit vector from a's centre to b's in the gears' plane, and the centre distance."""
    across = b.origin - a.origin
    across = across - a.axis * (a.axis @ across)
    distance = float(np.linalg.norm(across))
    return across / distance, distance


def _flank_row(mesh: Mesh, a: _GearEnd, b: _GearEnd, n: np.ndarray, fail,
               check: bool) -> np.ndarray:
    """n . (v_a(p_a) - v_b(p_b)) = row . v, at the line's tangent points p_a, p_b."""
    for end, link in ((a, mesh.gear_a), (b, mesh.gear_b)):
        if abs(end.axis @ n) > 1e-9:
            raise fail(f"mesh '{mesh.name}': line_of_action must be perpendicular to the axis "
                       f"of gear '{link}'", mesh.line)
    across = b.origin - a.origin
    across = across - n * (n @ across) - a.axis * (a.axis @ across)
    distance = float(np.linalg.norm(across))
    ra, rb = a.base_radius, b.base_radius
    if check and abs(distance - (ra + rb)) > 1e-6 * (ra + rb):
        raise fail(f"mesh '{mesh.name}': the line of action must be tangent to both base "
                   f"circles: the centres are {distance:.6g} m apart across it, the base radii "
                   f"add up to {ra + rb:.6g} m", mesh.line)
    t = across / distance
    pa, pb = a.origin + ra * t, b.origin - rb * t
    row_a = n @ a.jacobian[:3] + np.cross(pa - a.origin, n) @ a.jacobian[3:]
    row_b = n @ b.jacobian[:3] + np.cross(pb - b.origin, n) @ b.jacobian[3:]
    return row_a - row_b


def mesh_rows(train: GearTrain, kin: Kinematics, q: np.ndarray,
               fail: Fail, check: bool = True
               ) -> tuple[np.ndarray, np.ndarray]:
    """Line-of-action Jacobian rows of the meshes, drive and back flank. The lines are fixed
    in space where they lie at ``q`` (tangent to both base circles there, when ``check``)."""
    nv = len(kin.names)
    drive = np.zeros((len(train.meshes), nv))
    back = np.zeros((len(train.meshes), nv))
    for m, mesh in enumerate(train.meshes):
        a = _gear_end(train, kin, q, mesh, mesh.gear_a, fail)
        b = _gear_end(train, kin, q, mesh, mesh.gear_b, fail)
        drive[m] = _flank_row(mesh, a, b, np.array(mesh.line_of_action), fail, check)
        back[m] = (drive[m] if mesh.line_of_action_back is None else
                   _flank_row(mesh, a, b, np.array(mesh.line_of_action_back), fail, check))
    return drive, back


# --- what the loader derives from gear data -------------------------------------------
DOUBLE_TO_SINGLE_STIFFNESS = 1.75   # see docs/gears.md: makes the mean 0.75 eps + 0.25 c'
TRANSITION_WIDTH = 0.05             # of a base pitch, cosine ramps between contact zones


def contact_ratio_variation(contact_ratio: float, teeth: int) -> PeriodicTable:
    """Stiffness factor vs gear a's angle over one tooth (mean 1): double tooth contact for
    the fraction eps - 1 of each base pitch, single contact for the rest, the double zone
    DOUBLE_TO_SINGLE_STIFFNESS times stiffer, joined by cosine ramps."""
    eps = contact_ratio
    if not 1.0 < eps < 2.0:
        raise ValueError(f"contact ratio {eps:.4g} is outside (1, 2)")
    s = np.linspace(0.0, 1.0, 241)
    w = TRANSITION_WIDTH

    def ramp(x):  # 0 -> 1 around x = 0 over the width w
        return np.where(x <= -w / 2, 0.0, np.where(x >= w / 2, 1.0,
                        0.5 - 0.5 * np.cos(np.pi * (x + w / 2) / w)))
    end = eps - 1.0
    double = ramp(s) * (1 - ramp(s - end)) + ramp(s - 1.0)
    double = np.maximum(double, 1 - ramp(s))  # wrap-around at s = 0
    factor = 1.0 + (DOUBLE_TO_SINGLE_STIFFNESS - 1.0) * double
    factor /= np.trapezoid(factor, s)
    factor[-1] = factor[0]
    return periodic_table_from_arrays(s * 360.0 / teeth, factor, "contact_ratio",
                                      ("angle_deg", "stiffness_factor"))


def _pair(ga, gb, mesh: Mesh, fail, centre: float | None = None) -> GearPair:
    if abs(ga.helix_angle_deg) != abs(gb.helix_angle_deg) or \
            ga.module != gb.module or ga.pressure_angle_deg != gb.pressure_angle_deg:
        raise fail(f"mesh '{mesh.name}': gears '{ga.link}' and '{gb.link}' need the "
                   f"same module, pressure angle and helix angle", mesh.line)
    try:
        return GearPair(ga.teeth, gb.teeth, ga.module, ga.pressure_angle_deg,
                        min(ga.face_width, gb.face_width), ga.profile_shift,
                        gb.profile_shift, abs(ga.helix_angle_deg), centre)
    except ValueError as exc:
        raise fail(f"mesh '{mesh.name}': {exc}", mesh.line) from None


def check_layout(train: GearTrain, kin: Kinematics, q0: np.ndarray, fail: Fail
                 ) -> dict[str, MeshFit]:
    """The fit of every mesh whose gears have gear data (engine_model/gear_fit.py: centre
    distance from the frames at q0 against the one the gear data imply); a layout that
    cannot work raises, naming the mesh and both gears: base circles that overlap (for
    gears with only a base radius, the one check), a contact ratio below 1, positions in
    mm, a backlash that changes by more than half or goes negative, and tip circles of
    gears in one plane that do not mesh but overlap (the link frame's origin taken as the
    middle of the face width)."""
    gears = {g.link: g for g in train.gears}
    fits = {}
    for mesh in train.meshes:
        a = _gear_end(train, kin, q0, mesh, mesh.gear_a, fail)
        b = _gear_end(train, kin, q0, mesh, mesh.gear_b, fail)
        _, centre = _centre_line(a, b)
        ga, gb = gears[mesh.gear_a], gears[mesh.gear_b]
        what = f"mesh '{mesh.name}' (gears '{ga.link}' and '{gb.link}')"
        if not (ga.has_geometry and gb.has_geometry):
            rb = a.base_radius + b.base_radius
            if centre < rb * (1.0 - 1e-9):     # touching base circles: the thesis' lines
                raise fail(f"{what}: the frames put the centres {centre * 1e3:.6g} mm apart, "
                           f"inside the sum of the base radii ({rb * 1e3:.6g} mm): the teeth "
                           f"cannot mesh", mesh.line)
            continue
        fit = mesh_fit(_pair(ga, gb, mesh, fail), centre, mesh.backlash)
        if (problem := fit.problem()) is not None:
            raise fail(f"{what}: {problem}", mesh.line)
        fits[mesh.name] = fit
    discs = []
    for g in train.gears:
        if not g.has_geometry:
            continue
        joint = rotation_joint(train, g.link)
        if joint is None:
            continue
        placement = kin.placements(q0, [g.link])[0]
        axis = placement[:3, :3] @ kin.joint_axis_in_link(q0, g.link, joint)
        tip = GearPair(g.teeth, g.teeth, g.module, g.pressure_angle_deg, g.face_width,
                       g.profile_shift, g.profile_shift, abs(g.helix_angle_deg)).tip_radius1
        discs.append((axis / np.linalg.norm(axis), placement[:3, 3], g, tip))
    meshing = {frozenset((m.gear_a, m.gear_b)) for m in train.meshes}
    while discs:                    # gears on parallel axes, in that axis' frame
        axis = discs[0][0]
        group = [d for d in discs if abs(d[0] @ axis) > 1.0 - 1e-9]
        discs = [d for d in discs if abs(d[0] @ axis) <= 1.0 - 1e-9]
        u = np.cross(axis, [1.0, 0.0, 0.0] if abs(axis[0]) < 0.9 else [0.0, 1.0, 0.0])
        u /= np.linalg.norm(u)
        v = np.cross(axis, u)
        found = tip_overlaps([GearDisc(g.link, (float(p @ u), float(p @ v)),
                                       float(p @ axis) - g.face_width / 2,
                                       float(p @ axis) + g.face_width / 2, tip)
                              for _, p, g, tip in group], meshing)
        if found:
            first, second, overlap = found[0]
            raise fail(f"gears '{first}' and '{second}' are in one plane and do not mesh, "
                       f"but their tip circles overlap by {overlap * 1e3:.6g} mm",
                       gears[second].line)
    return fits


def resolve_meshes(train: GearTrain, fail: Fail) -> GearTrain:
    """Check the layout (``check_layout``: a mesh with gear data then runs with its
    operating backlash, the file's value kept as ``backlash_nominal``) and fill in what
    the file leaves to be derived: lines of action (`auto`), ISO 6336 stiffness, damping
    from a damping ratio, the contact-ratio stiffness variation."""
    if not train.meshes:
        return train
    kin = _kinematics(train, fail)
    nv = len(kin.names)
    q0 = np.zeros(nv)
    for name, value in train.initial_position:
        q0[kin.names.index(name)] = value
    fits = check_layout(train, kin, q0, fail)
    gears = {g.link: g for g in train.gears}
    meshes = []
    for mesh in train.meshes:
        if mesh.name in fits:
            fit = fits[mesh.name]
            mesh = dataclasses.replace(mesh, backlash=fit.backlash_operating, fit=fit)
        if not (mesh.line_of_action is None or mesh.damping_ratio is not None
                or mesh.stiffness_source == "iso6336" or mesh.variation_source == "contact_ratio"):
            meshes.append(mesh)
            continue
        a = _gear_end(train, kin, q0, mesh, mesh.gear_a, fail)
        b = _gear_end(train, kin, q0, mesh, mesh.gear_b, fail)
        e, centre = _centre_line(a, b)
        notes, changes = list(mesh.notes), {}
        ga, gb = gears[mesh.gear_a], gears[mesh.gear_b]
        pair = None
        if ga.has_geometry and gb.has_geometry:
            pair = _pair(ga, gb, mesh, fail, centre)
            notes.append(f"centre distance {centre:.6g} m, operating pressure angle "
                         f"{pair.operating_pressure_angle_deg:.4f} deg, contact ratio "
                         f"{pair.contact_ratio:.4f}")
        if mesh.line_of_action is None:
            ra, rb = a.base_radius, b.base_radius
            if ra + rb >= centre:
                raise fail(f"mesh '{mesh.name}': the base circles overlap (radii add up to "
                           f"{ra + rb:.6g} m, centres {centre:.6g} m apart)", mesh.line)
            alpha = np.arccos((ra + rb) / centre)
            u = np.cross(a.axis, e)
            drive = np.cos(alpha) * u + np.sin(alpha) * e
            back = np.cos(alpha) * u - np.sin(alpha) * e
            changes["line_of_action"] = tuple(float(x) for x in drive)
            changes["line_of_action_back"] = tuple(float(x) for x in back)
            notes.append(f"lines of action at {np.degrees(alpha):.4f} deg: drive "
                         f"({drive[0]:.4f}, {drive[1]:.4f}, {drive[2]:.4f}), back "
                         f"({back[0]:.4f}, {back[1]:.4f}, {back[2]:.4f})")
        stiffness = mesh.stiffness
        if mesh.stiffness_source == "iso6336":
            stiffness = float(pair.mesh_stiffness())
            changes["stiffness"] = stiffness
            notes.append(f"ISO 6336-1 method B: c' = {pair.single_stiffness():.4f} N/(mm um), "
                         f"c_gamma_alpha = {pair.mesh_stiffness_per_width():.4f} N/(mm um), "
                         f"k = {stiffness:.6g} N/m")
        if mesh.damping_ratio is not None:
            M = kin.mass_matrix(q0)
            driven = {d.joint for d in train.drives}   # held: infinite effective inertia
            rot = np.array([j.is_rotational and j.name not in driven for j in train.joints])
            draft = dataclasses.replace(mesh, **{k: v for k, v in changes.items()
                                                 if k.startswith("line")})
            row, _ = mesh_rows(train.replace(meshes=(draft,)), kin, q0, fail)
            g = row[0][rot]
            m_eff = 1.0 / float(g @ np.linalg.solve(M[np.ix_(rot, rot)], g))
            damping = damping_from_ratio(mesh.damping_ratio, stiffness, m_eff)
            changes["damping"] = damping
            changes["effective_mass"] = m_eff
            notes.append(f"damping ratio {mesh.damping_ratio:g} with effective mass "
                         f"{m_eff:.6g} kg: c = {damping:.6g} N s/m")
        if mesh.variation_source == "contact_ratio":
            try:
                changes["stiffness_variation"] = contact_ratio_variation(pair.contact_ratio,
                                                                          ga.teeth)
            except ValueError as exc:
                raise fail(f"mesh '{mesh.name}': stiffness_variation: {exc}", mesh.line) from None
            notes.append(f"stiffness varies with the contact ratio {pair.contact_ratio:.4f} "
                         f"(double-tooth zones {DOUBLE_TO_SINGLE_STIFFNESS:g} x single)")
        meshes.append(dataclasses.replace(mesh, notes=tuple(notes), **changes))
    return train.replace(meshes=tuple(meshes))




def nominal_speeds(G: np.ndarray, v0: np.ndarray, rotational: np.ndarray,
                    drive_dof: np.ndarray, drive_speed: np.ndarray) -> np.ndarray:
    """Initial speeds, minimally corrected so that every mesh is kinematically compatible
    (G omega = 0) with the drives at their mean speed; zero for prismatic joints."""
    omega = np.where(rotational, v0, 0.0)
    omega[drive_dof] = drive_speed
    free = np.flatnonzero(rotational & ~np.isin(np.arange(len(v0)), drive_dof))
    G = G[np.any(G[:, rotational] != 0, axis=1)] if G.size else G
    if G.shape[0] == 0 or free.size == 0:
        return omega
    residual = G @ omega
    correction, *_ = np.linalg.lstsq(G[:, free], residual, rcond=None)
    omega[free] -= correction
    return omega




@dataclass(frozen=True, eq=False)
class TrainGeometry:
    """What the Pinocchio model says about a train at its initial configuration q0: mass
    matrix, gravity, the contact elements' rows (meshes from their lines of action, then
    joint-space contacts from their coefficients: d = G q + constant)."""
    train: GearTrain
    kinematics: Kinematics
    q0: np.ndarray
    mass_matrix: np.ndarray
    mass_inverse: np.ndarray
    constant_mass: bool
    gravity_force: np.ndarray
    jacobian: np.ndarray          # (nmesh + ncontact, nv), drive flank
    jacobian_back: np.ndarray
    cam_dof: np.ndarray           # int, -1: no cam term

    def nominal_speeds(self, v0: np.ndarray) -> np.ndarray:
        """``v0`` minimally corrected so that every mesh and cam-free contact is kinematically
        compatible with the drives at their mean speed (prismatic joints 0)."""
        plain = self.cam_dof < 0
        train = self.train
        index = {n: i for i, n in enumerate(train.joint_names)}
        return nominal_speeds(np.vstack([self.jacobian[plain], self.jacobian_back[plain]]), v0,
                              np.array([j.is_rotational for j in train.joints]),
                              np.array([index[d.joint] for d in train.drives], int),
                              np.array([d.speed for d in train.drives], float))

    def speeds_fixed_by_drives(self) -> np.ndarray:
        """Bool per joint: a rotational joint whose speed the drives fix through the meshes
        (no kinematically compatible motion leaves the drives still and moves it)."""
        train = self.train
        rotational = np.array([j.is_rotational for j in train.joints])
        driven = np.isin(train.joint_names, [d.joint for d in train.drives])
        free = rotational & ~driven
        if not train.drives or not free.any():
            return np.zeros(len(rotational), bool)
        plain = self.cam_dof < 0
        G = np.vstack([self.jacobian[plain], self.jacobian_back[plain]])[:, free]
        # the null space of G over the free rotations: the motions the meshes allow
        null = scipy.linalg.null_space(G) if G.shape[0] else np.eye(int(free.sum()))
        null = null.T
        fixed = np.zeros(len(rotational), bool)
        fixed[free] = np.all(np.abs(null) <= 1e-9, axis=0)
        return fixed


def _kinematics(train: GearTrain, fail: Fail) -> Kinematics:
    try:
        return Kinematics(train, frame_links=[g.link for g in train.gears])
    except (RuntimeError, ValueError) as exc:   # what Pinocchio refuses, in one line
        raise fail(f"Pinocchio could not build the model: {exc}", None) from None


# the fields of a GearTrain that train_geometry reads (drives and initial velocities only
# through TrainGeometry.train, which is the caller's): with_speed, with_load_phase, ...
# make new trains that share these very objects, so a sweep's cases build the geometry once
GEOMETRY_FIELDS = ("bodies", "joints", "gravity", "initial_position", "meshes", "gears",
                   "contacts")
_GEOMETRIES = threading.local()      # per thread: Kinematics holds Pinocchio's workspace
_GEOMETRY_MEMO_SIZE = 4


def train_geometry(train: GearTrain, fail: Fail) -> TrainGeometry:
    """Build the Pinocchio model of ``train`` and check what only it can tell: mesh lines
    tangent to their base circles and fixed in space, no joint without inertia, a regular
    mass matrix; whether the mass matrix and gravity are constant. A train whose
    GEOMETRY_FIELDS are the very objects of one built before (the description is frozen)
    gets that geometry again, with ``train`` as its train; its arrays are read-only."""
    parts = tuple(getattr(train, name) for name in GEOMETRY_FIELDS)
    memo = _GEOMETRIES.__dict__.setdefault("memo", [])
    for kept, geometry in memo:           # identity: equal objects may still be other ones
        if all(a is b for a, b in zip(kept, parts)):
            return dataclasses.replace(geometry, train=train)
    geometry = _train_geometry(train, fail)
    for value in vars(geometry).values():
        if isinstance(value, np.ndarray):
            value.setflags(write=False)
    memo.insert(0, (parts, geometry))     # the parts stay referenced: no id is reused
    del memo[_GEOMETRY_MEMO_SIZE:]
    return geometry


def _train_geometry(train: GearTrain, fail: Fail) -> TrainGeometry:
    kin = _kinematics(train, fail)
    nv = len(train.joints)
    index = {n: i for i, n in enumerate(train.joint_names)}
    rotational = np.array([j.is_rotational for j in train.joints])
    q0 = np.zeros(nv)
    for name, value in train.initial_position:
        q0[index[name]] = value
    M = kin.mass_matrix(q0)
    Gd, Gb = mesh_rows(train, kin, q0, fail)
    gravity = kin.gravity_force(q0)
    constant = True
    rng = np.random.default_rng(12345)
    for _ in range(_CHECK_SAMPLES):
        q = q0 + np.where(rotational, rng.uniform(-np.pi, np.pi, nv), rng.uniform(-1e-4, 1e-4, nv))
        scale = np.abs(M).max()
        if np.abs(kin.mass_matrix(q) - M).max() > _CONSTANT_RTOL * scale:
            constant = False
        if np.abs(kin.gravity_force(q) - gravity).max() > _CONSTANT_RTOL * max(1.0, np.abs(gravity).max()):
            constant = False
        if train.meshes:
            turned = np.where(rotational, q, q0)      # rotations only: bearings stay put
            Gq, _ = mesh_rows(train, kin, turned, fail, check=False)
            if np.abs(Gq - Gd).max() > 1e-6 * np.abs(Gd).max():
                bad = int(np.argmax(np.abs(Gq - Gd).max(axis=1)))
                raise fail(f"mesh '{train.meshes[bad].name}': its line of action moves with the "
                           f"configuration (a gear on a moving carrier), which is not supported",
                           train.meshes[bad].line)
    diag = np.diag(M)
    for i, joint in enumerate(train.joints):
        if diag[i] <= 0.0:
            what = "mass" if not joint.is_rotational else "inertia about its axis"
            raise fail(f"joint '{joint.name}': the bodies it moves have zero {what}", joint.line)
    try:
        Minv = np.linalg.inv(M)
    except np.linalg.LinAlgError:
        raise fail("the mass matrix is singular", None) from None
    contacts = train.contacts
    Gc = np.zeros((len(contacts), nv))
    for i, c in enumerate(contacts):
        for joint, coefficient in zip(c.joints, c.coefficients):
            Gc[i, index[joint]] += coefficient
    cam_dof = np.array([-1] * len(train.meshes) + [index[c.cam.joint] if c.cam else -1
                                                   for c in contacts], int)
    return TrainGeometry(train, kin, q0, M, Minv, constant, gravity,
                         np.vstack([Gd.reshape(-1, nv), Gc]), np.vstack([Gb.reshape(-1, nv), Gc]),
                         cam_dof)


def with_nominal_initial(train: GearTrain, geometry: TrainGeometry) -> GearTrain:
    """``train`` with the joints whose speed the drives fix (through the meshes) and that
    the file gives no initial velocity starting at that nominal speed, not at rest."""
    fixed = geometry.speeds_fixed_by_drives()
    given = {name for name, _ in train.initial_velocity}
    missing = [i for i, j in enumerate(train.joints) if fixed[i] and j.name not in given]
    if not missing:
        return train
    index = {n: i for i, n in enumerate(train.joint_names)}
    v0 = np.zeros(len(train.joints))
    for name, value in train.initial_velocity:
        v0[index[name]] = value
    omega = geometry.nominal_speeds(v0)
    names = tuple(train.joints[i].name for i in missing)
    return train.replace(initial_velocity=train.initial_velocity + tuple(
        (train.joints[i].name, float(omega[i])) for i in missing), nominal_initial=names)
