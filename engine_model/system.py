"""From a GearTrain description to the flat arrays the right-hand side works on.

Pinocchio supplies the mass matrix (CRBA), the generalized gravity and the line-of-action
Jacobian of every mesh, so that any layout (two planes, compound idlers, bearings in x and
y) is handled by one piece of code and no gear equation is written by hand. Joints are always
looked up by name: Pinocchio's URDF parser orders sibling joints alphabetically, and a
``continuous`` joint has two coordinates (cos, sin) but one velocity.

Contact elements: the tooth meshes (rows from Pinocchio's line-of-action Jacobians, one row
per flank) followed by the joint-space contacts (rows from their coefficients, plus an
optional cam term); they share one set of ``mesh_*`` arrays.

Coordinates: the state keeps each rotation as its deviation from a nominal rotation
q_nom(t) = q0 + omega_nom t (omega_nom: the initial speeds made kinematically compatible
with every mesh), so micrometre deflections are not lost on angles that grow by radians.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from .contact import LAW_CODES
from .kinematics import Kinematics, rotation_joint
from .model import GearTrain, Mesh
from .tables import PeriodicTable, periodic_table_from_arrays

_CHECK_SAMPLES = 3
_CONSTANT_RTOL = 1e-10


@dataclass(frozen=True, eq=False)
class System:
    """Flat arrays for one run (names ``<element>_<attr>``; counts ``n<element>``)."""
    joint_names: tuple[str, ...]
    joint_rotational: np.ndarray      # bool (nv,)
    nv: int
    q0: np.ndarray                    # initial joint coordinates (rad or m)
    v0: np.ndarray                    # initial joint velocities
    omega_nominal: np.ndarray         # nominal speeds (rad/s; 0 for prismatic joints)
    mass_matrix: np.ndarray           # (nv, nv), at q0
    mass_inverse: np.ndarray
    constant_mass: bool
    gravity_force: np.ndarray         # generalized gravity force (nv,), sign: added to Q
    # contact elements: meshes, then joint-space contacts
    mesh_names: tuple[str, ...]
    nmesh: int
    mesh_jacobian: np.ndarray         # (nmesh, nv) drive flank: d = G q + mesh_constant
    mesh_jacobian_back: np.ndarray    # (nmesh, nv) back flank (= drive for one line)
    mesh_constant: np.ndarray         # (nmesh,) offsets of joint-space contacts (m)
    mesh_stiffness: np.ndarray
    mesh_damping: np.ndarray
    mesh_half_backlash: np.ndarray    # half backlash; one-sided: the clearance
    mesh_law: np.ndarray              # int codes, contact.LAW_CODES
    mesh_switching: np.ndarray        # bool: contact can change (backlash, or one-sided)
    mesh_two_sided: np.ndarray        # bool: contact on both flanks
    mesh_cam_dof: np.ndarray          # int, -1: no cam term
    mesh_cam_scale: np.ndarray
    mesh_cam_phase: np.ndarray        # rad
    mesh_cam_knots: tuple[np.ndarray | None, ...]
    mesh_cam_coefficients: tuple[np.ndarray | None, ...]
    mesh_kvar_dof: np.ndarray         # int, -1: constant stiffness
    mesh_kvar_knots: tuple[np.ndarray | None, ...]
    mesh_kvar_coefficients: tuple[np.ndarray | None, ...]
    # springs on joints (bearings included): tau = -(preload + k q + c v)
    spring_dof: np.ndarray
    spring_stiffness: np.ndarray
    spring_damping: np.ndarray
    spring_preload: np.ndarray
    # loads
    load_names: tuple[str, ...]
    load_dof: np.ndarray
    load_angle_dof: np.ndarray        # the joint whose angle theta the load follows
    load_kind: np.ndarray             # 0 constant, 1 table, 2 harmonic
    load_torque: np.ndarray           # constant torque, or the harmonic mean
    load_scale: np.ndarray
    load_phase: np.ndarray            # rad
    load_knots: tuple[np.ndarray, ...]
    load_coefficients: tuple[np.ndarray, ...]
    load_harmonics: tuple[np.ndarray, ...]   # (n, 4): order or Hz, amplitude, phase, in_time
    # drives (prescribed speed)
    drive_dof: np.ndarray
    drive_speed: np.ndarray
    drive_scale: np.ndarray
    drive_knots: tuple[np.ndarray | None, ...]
    drive_coefficients: tuple[np.ndarray | None, ...]
    free_dof: np.ndarray
    free_mass_inverse: np.ndarray     # (M_ff)^-1
    free_drive_mass: np.ndarray       # M_fp
    # pinocchio for configuration-dependent models
    pin_index_q: np.ndarray
    pin_nq: np.ndarray
    pin_perm: np.ndarray              # our dof i -> pinocchio velocity index
    urdf: str
    gravity: tuple[float, float, float]

    @property
    def nstate(self) -> int:
        return 2 * self.nv + 2

    @property
    def has_cams(self) -> bool:
        return bool(np.any(self.mesh_cam_dof >= 0))

    @property
    def has_varying_stiffness(self) -> bool:
        return bool(np.any(self.mesh_kvar_dof >= 0))

    @property
    def mesh_drift(self) -> np.ndarray:
        return self.mesh_jacobian @ self.omega_nominal

    @property
    def mesh_drift_back(self) -> np.ndarray:
        return self.mesh_jacobian_back @ self.omega_nominal

    @property
    def mesh_offset(self) -> np.ndarray:
        return self.mesh_jacobian @ self.q0 + self.mesh_constant

    @property
    def mesh_offset_back(self) -> np.ndarray:
        return self.mesh_jacobian_back @ self.q0 + self.mesh_constant

    def initial_state(self) -> np.ndarray:
        x = np.zeros(self.nstate)
        w = self.v0 - self.omega_nominal
        w[self.drive_dof] = 0.0
        x[self.nv:2 * self.nv] = w
        return x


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


def _mesh_rows(train: GearTrain, kin: Kinematics, q: np.ndarray,
               fail: Callable[[str, int | None], Exception], check: bool = True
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


def resolve_meshes(train: GearTrain, fail: Callable[[str, int | None], Exception]) -> GearTrain:
    """Fill in what the file leaves to be derived: lines of action (`auto`), ISO 6336
    stiffness, damping from a damping ratio, the contact-ratio stiffness variation."""
    import dataclasses
    pending = [m for m in train.meshes if m.line_of_action is None or m.damping_ratio is not None
               or m.stiffness_source == "iso6336" or m.variation_source == "contact_ratio"]
    if not pending:
        return train
    from .gears import GearPair
    kin = Kinematics(train)
    nv = len(kin.names)
    q0 = np.zeros(nv)
    for name, value in train.initial_position:
        q0[kin.names.index(name)] = value
    gears = {g.link: g for g in train.gears}
    meshes = []
    for mesh in train.meshes:
        if mesh not in pending:
            meshes.append(mesh)
            continue
        a = _gear_end(train, kin, q0, mesh, mesh.gear_a, fail)
        b = _gear_end(train, kin, q0, mesh, mesh.gear_b, fail)
        e, centre = _centre_line(a, b)
        notes, changes = list(mesh.notes), {}
        ga, gb = gears[mesh.gear_a], gears[mesh.gear_b]
        pair = None
        if ga.has_geometry and gb.has_geometry:
            if abs(ga.helix_angle_deg) != abs(gb.helix_angle_deg) or \
                    ga.module != gb.module or ga.pressure_angle_deg != gb.pressure_angle_deg:
                raise fail(f"mesh '{mesh.name}': gears '{ga.link}' and '{gb.link}' need the "
                           f"same module, pressure angle and helix angle", mesh.line)
            try:
                pair = GearPair(ga.teeth, gb.teeth, ga.module, ga.pressure_angle_deg,
                                min(ga.face_width, gb.face_width), ga.profile_shift,
                                gb.profile_shift, abs(ga.helix_angle_deg), centre)
            except ValueError as exc:
                raise fail(f"mesh '{mesh.name}': {exc}", mesh.line) from None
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
            row, _ = _mesh_rows(train.replace(meshes=(draft,)), kin, q0, fail)
            g = row[0][rot]
            m_eff = 1.0 / float(g @ np.linalg.solve(M[np.ix_(rot, rot)], g))
            damping = 2 * mesh.damping_ratio * np.sqrt(stiffness * m_eff)
            changes["damping"] = float(damping)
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


def check_with_pinocchio(train: GearTrain, fail: Callable[[str, int | None], Exception]) -> None:
    """Load-time checks that need Pinocchio (called by the loader)."""
    try:
        build_system(train, fail)
    except RuntimeError as exc:
        raise fail(f"Pinocchio could not build the model: {exc}", None) from None


def _nominal_speeds(G: np.ndarray, v0: np.ndarray, rotational: np.ndarray,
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


def build_system(train: GearTrain, fail: Callable[[str, int | None], Exception] | None = None
                 ) -> System:
    """Flat arrays of ``train``; ``fail(message, line)`` makes the error to raise."""
    if fail is None:
        from .errors import ModelError

        def fail(message, line):
            return ModelError(message, train.path, line)
    kin = Kinematics(train)
    nv = len(train.joints)
    names = tuple(j.name for j in train.joints)
    index = {n: i for i, n in enumerate(names)}
    rotational = np.array([j.is_rotational for j in train.joints])
    q0 = np.zeros(nv)
    for name, value in train.initial_position:
        q0[index[name]] = value
    v0 = np.zeros(nv)
    for name, value in train.initial_velocity:
        v0[index[name]] = value

    M = kin.mass_matrix(q0)
    Gd, Gb = _mesh_rows(train, kin, q0, fail)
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
            Gq, _ = _mesh_rows(train, kin, turned, fail, check=False)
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

    # joint-space contacts
    contacts = train.contacts
    Gc = np.zeros((len(contacts), nv))
    for i, c in enumerate(contacts):
        for joint, coefficient in zip(c.joints, c.coefficients):
            Gc[i, index[joint]] += coefficient
    G_drive = np.vstack([Gd.reshape(-1, nv), Gc])
    G_back = np.vstack([Gb.reshape(-1, nv), Gc])
    elements = list(train.meshes) + list(contacts)
    nm = len(elements)
    cam_dof = np.array([index[c.cam.joint] if c.cam else -1 for c in contacts], int)
    cam_dof = np.concatenate([np.full(len(train.meshes), -1, int), cam_dof])
    kvar_dof = np.array([index[rotation_joint(train, m.gear_a)]
                         if m.stiffness_variation is not None else -1 for m in train.meshes]
                        + [-1] * len(contacts), int)

    drive_dof = np.array([index[d.joint] for d in train.drives], int)
    drive_speed = np.array([d.speed for d in train.drives], float)
    non_cam = G_drive[cam_dof < 0]
    omega = _nominal_speeds(np.vstack([non_cam, G_back[cam_dof < 0]]), v0, rotational,
                            drive_dof, drive_speed)
    free = np.setdiff1d(np.arange(nv), drive_dof)
    Mff_inv = np.linalg.inv(M[np.ix_(free, free)]) if free.size else np.zeros((0, 0))
    Mfp = M[np.ix_(free, drive_dof)]

    half = np.array([e.half_backlash for e in elements], float)
    two_sided = np.array([True] * len(train.meshes) + [c.two_sided for c in contacts], bool)
    switching = (half > 0) | ~two_sided
    law = np.array([LAW_CODES[e.law] if sw else 0 for e, sw in zip(elements, switching)], np.int8)
    loads = train.loads
    kinds = {"constant": 0, "table": 1, "harmonic": 2}
    empty = np.zeros((0, 4))
    springs = [(b.joint, b.stiffness, b.damping, 0.0) for b in train.bearings] + \
              [(s.joint, s.stiffness, s.damping, s.preload) for s in train.springs]

    def frozen(a):
        a = np.ascontiguousarray(a)
        a.setflags(write=False)
        return a

    return System(
        joint_names=names, joint_rotational=frozen(rotational), nv=nv, q0=frozen(q0),
        v0=frozen(v0), omega_nominal=frozen(omega), mass_matrix=frozen(M),
        mass_inverse=frozen(Minv), constant_mass=constant, gravity_force=frozen(gravity),
        mesh_names=tuple(e.name for e in elements), nmesh=nm,
        mesh_jacobian=frozen(G_drive), mesh_jacobian_back=frozen(G_back),
        mesh_constant=frozen([0.0] * len(train.meshes) + [c.offset for c in contacts]),
        mesh_stiffness=frozen([e.stiffness for e in elements]),
        mesh_damping=frozen([e.damping for e in elements]), mesh_half_backlash=frozen(half),
        mesh_law=frozen(law), mesh_switching=frozen(switching), mesh_two_sided=frozen(two_sided),
        mesh_cam_dof=frozen(cam_dof),
        mesh_cam_scale=frozen([0.0] * len(train.meshes) + [c.cam.scale if c.cam else 0.0
                                                          for c in contacts]),
        mesh_cam_phase=frozen([0.0] * len(train.meshes) + [np.radians(c.cam.phase_deg)
                                                          if c.cam else 0.0 for c in contacts]),
        mesh_cam_knots=tuple([None] * len(train.meshes) + [c.cam.table.knots if c.cam else None
                                                           for c in contacts]),
        mesh_cam_coefficients=tuple([None] * len(train.meshes) + [
            c.cam.table.coefficients if c.cam else None for c in contacts]),
        mesh_kvar_dof=frozen(kvar_dof),
        mesh_kvar_knots=tuple([m.stiffness_variation.knots if m.stiffness_variation is not None
                               else None for m in train.meshes] + [None] * len(contacts)),
        mesh_kvar_coefficients=tuple([m.stiffness_variation.coefficients
                                      if m.stiffness_variation is not None else None
                                      for m in train.meshes] + [None] * len(contacts)),
        spring_dof=frozen(np.array([index[j] for j, *_ in springs], int)),
        spring_stiffness=frozen([k for _, k, _, _ in springs]),
        spring_damping=frozen([c for _, _, c, _ in springs]),
        spring_preload=frozen([p for *_, p in springs]),
        load_names=tuple(l.name for l in loads),
        load_dof=frozen(np.array([index[l.joint] for l in loads], int)),
        load_angle_dof=frozen(np.array([index[l.angle_source] for l in loads], int)),
        load_kind=frozen(np.array([kinds[l.kind] for l in loads], int)),
        load_torque=frozen([l.torque for l in loads]), load_scale=frozen([l.scale for l in loads]),
        load_phase=frozen(np.radians([l.phase_deg for l in loads])),
        load_knots=tuple(l.table.knots if l.table is not None else np.zeros(2) for l in loads),
        load_coefficients=tuple(l.table.coefficients if l.table is not None else np.zeros((4, 1))
                                for l in loads),
        load_harmonics=tuple(frozen([[h.order, h.amplitude, h.phase_rad, float(h.in_time)]
                                     for h in l.harmonics])
                             if l.harmonics else empty for l in loads),
        drive_dof=frozen(drive_dof), drive_speed=frozen(drive_speed),
        drive_scale=frozen([d.scale for d in train.drives]),
        drive_knots=tuple(d.table.knots if d.table is not None else None for d in train.drives),
        drive_coefficients=tuple(d.table.coefficients if d.table is not None else None
                                 for d in train.drives),
        free_dof=frozen(free), free_mass_inverse=frozen(Mff_inv), free_drive_mass=frozen(Mfp),
        pin_index_q=frozen(kin.idx_q), pin_nq=frozen(kin.nq), pin_perm=frozen(kin.perm),
        urdf=train.urdf, gravity=train.gravity)
