"""From a GearTrain description to the flat arrays the right-hand side works on.

Pinocchio supplies the mass matrix (CRBA), the generalized gravity and the line-of-action
Jacobian of every mesh (engine_model/kinematics.py, geometry.py), so that any layout (two planes,
compound idlers, bearings in x and y) is handled by one piece of code and no gear equation
is written by hand.

Contact elements: the tooth meshes (rows from Pinocchio's line-of-action Jacobians, one row
per flank) followed by the joint-space contacts (rows from their coefficients, plus an
optional cam term) and the journals' dry contacts (one-sided, clearance c, deflection the
eccentricity e = |(x, y)| instead of a Jacobian row: ``journal_*`` arrays); they share one
set of ``mesh_*`` arrays. A journal's oil film is a force on its x, y joints beside them.

Coordinates: the state keeps each rotation as its deviation from a nominal rotation
q_nom(t) = q0 + omega_nom t (omega_nom: the initial speeds made kinematically compatible
with every mesh), so micrometre deflections are not lost on angles that grow by radians.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .physics.contact import LAW_CODES
from .errors import ModelError
from .geometry import Fail, train_geometry
from .kinematics import BodyTree, pinocchio_configuration, rotation_joint  # noqa: F401
from .mass_blocks import MassBlocks, varying_blocks
from .model import GearTrain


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
    mesh_damping_in_backlash: np.ndarray   # N s/m, acting while apart (meshes; 0 contacts)
    mesh_half_backlash: np.ndarray    # half backlash; one-sided: the clearance
    mesh_law: np.ndarray              # int codes, contact.LAW_CODES
    mesh_switching: np.ndarray        # bool: contact can change (backlash, or one-sided)
    mesh_two_sided: np.ndarray        # bool: contact on both flanks
    mesh_drive_flank: np.ndarray      # bool: one-sided elements touch on the drive flank
                                      # (else the back flank: a mesh with flanks="back")
    mesh_cam_dof: np.ndarray          # int, -1: no cam term
    mesh_cam_scale: np.ndarray
    mesh_cam_phase: np.ndarray        # rad
    mesh_cam_knots: tuple[np.ndarray | None, ...]
    mesh_cam_coefficients: tuple[np.ndarray | None, ...]
    mesh_kvar_dof: np.ndarray         # int, -1: constant stiffness
    mesh_kvar_knots: tuple[np.ndarray | None, ...]
    mesh_kvar_coefficients: tuple[np.ndarray | None, ...]
    # journal bearings (engine_model/journal_bearing.py): contact element, joints, film
    journal_element: np.ndarray       # int: its dry contact's index among the elements
    journal_x_dof: np.ndarray         # int: the x and y bearing joints and the gear's
    journal_y_dof: np.ndarray         # rotation (the film's speed)
    journal_rotation_dof: np.ndarray
    journal_clearance: np.ndarray     # m, radial
    journal_viscosity: np.ndarray     # Pa s; 0: no film
    journal_length: np.ndarray        # m
    journal_diameter: np.ndarray      # m
    journal_eccentricity_limit: np.ndarray   # the film is held beyond it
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
    bodies: BodyTree                  # what the Pinocchio model is built from
    # a run-up (engine_model/runup.py, physics/loads.py): (t0 s, duration s, n1/n0, n0 rpm),
    # duration 0: none; the {rpm} tables per speed of the grid (rpm), None where constant
    ramp: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.0, 1.0, 0.0]))
    speed_grid: np.ndarray = field(default_factory=lambda: np.zeros(0))
    drive_speed_tables: tuple = ()    # per drive: ((knots, coefficients) per grid speed)
    load_speed_tables: tuple = ()     # per load: the same
    # the varying blocks of M as planar trees (mass_blocks.py), when only they vary; else
    # None, and ``mass_blocks_note`` says why a configuration-dependent M is not them
    mass_blocks: MassBlocks | None = None
    mass_blocks_note: str = ""

    @property
    def nstate(self) -> int:
        return 2 * self.nv + 2

    @property
    def has_cams(self) -> bool:
        return bool(np.any(self.mesh_cam_dof >= 0))

    @property
    def has_journals(self) -> bool:
        return len(self.journal_element) > 0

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
class _JournalContact:
    """A journal's dry contact as a contact element: one-sided, never pulling (the
    elastobacklash law), its clearance in place of a backlash."""
    journal: object

    @property
    def name(self) -> str:
        return self.journal.name

    @property
    def half_backlash(self) -> float:
        return self.journal.clearance

    @property
    def stiffness(self) -> float:
        return self.journal.contact_stiffness

    @property
    def damping(self) -> float:
        return self.journal.contact_damping

    law = "elastobacklash"


_SYSTEMS: list = []          # (train, System) of the last trains built, newest first
_SYSTEM_MEMO_SIZE = 4


def build_system(train: GearTrain, fail: Fail | None = None) -> System:
    """Flat arrays of ``train``; ``fail(message, line)`` makes the error to raise. The
    description and the System are frozen: the same train object (simulated again) gets
    the System built for it before."""
    for kept, built in list(_SYSTEMS):
        if kept is train:
            return built
    built = _build_system(train, fail)
    _SYSTEMS.insert(0, (train, built))   # the train stays referenced: no id is reused
    del _SYSTEMS[_SYSTEM_MEMO_SIZE:]
    return built


def _build_system(train: GearTrain, fail: Fail | None) -> System:
    if fail is None:
        def fail(message, line):
            return ModelError(message, train.path, line)
    geo = train_geometry(train, fail)
    kin, q0, M, Minv = geo.kinematics, geo.q0, geo.mass_matrix, geo.mass_inverse
    G_drive, G_back, cam_dof, gravity = geo.jacobian, geo.jacobian_back, geo.cam_dof, geo.gravity_force
    nv = len(train.joints)
    names = train.joint_names
    index = {n: i for i, n in enumerate(names)}
    rotational = np.array([j.is_rotational for j in train.joints])
    v0 = np.zeros(nv)
    for name, value in train.initial_velocity:
        v0[index[name]] = value
    contacts = train.contacts
    journals = train.journals
    elements = list(train.meshes) + list(contacts) + [_JournalContact(j) for j in journals]
    nm = len(elements)
    nj = len(journals)
    kvar_dof = np.array([index[rotation_joint(train, m.gear_a)]
                         if m.stiffness_variation is not None else -1 for m in train.meshes]
                        + [-1] * (len(contacts) + nj), int)
    if nj:                                # the dry contacts' rows: no Jacobian (e is not linear)
        G_drive = np.vstack([G_drive, np.zeros((nj, nv))])
        G_back = np.vstack([G_back, np.zeros((nj, nv))])
        cam_dof = np.concatenate([cam_dof, np.full(nj, -1, int)])
    plain = [0.0] * len(contacts) + [0.0] * nj      # entries of contacts and journals
    nothing = [None] * (len(contacts) + nj)

    drive_dof = np.array([index[d.joint] for d in train.drives], int)
    drive_speed = np.array([d.speed for d in train.drives], float)
    omega = geo.nominal_speeds(v0)
    free = np.setdiff1d(np.arange(nv), drive_dof)
    Mff_inv = np.linalg.inv(M[np.ix_(free, free)]) if free.size else np.zeros((0, 0))
    Mfp = M[np.ix_(free, drive_dof)]

    half = np.array([e.half_backlash for e in elements], float)
    two_sided = np.array([m.flanks == "both" for m in train.meshes]
                         + [c.two_sided for c in contacts] + [False] * nj, bool)
    drive_flank = np.array([m.flanks != "back" for m in train.meshes]
                           + [True] * (len(contacts) + nj))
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
    blocks, note = None, ""
    if not geo.constant_mass:
        blocks, note = varying_blocks(kin, _mass_samples(q0, rotational), M, _BLOCK_RTOL)

    return System(
        joint_names=names, joint_rotational=frozen(rotational), nv=nv, q0=frozen(q0),
        v0=frozen(v0), omega_nominal=frozen(omega), mass_matrix=frozen(M),
        mass_inverse=frozen(Minv), constant_mass=geo.constant_mass, gravity_force=frozen(gravity),
        mesh_names=tuple(e.name for e in elements), nmesh=nm,
        mesh_jacobian=frozen(G_drive), mesh_jacobian_back=frozen(G_back),
        mesh_constant=frozen([0.0] * len(train.meshes) + [c.offset for c in contacts]
                             + [0.0] * nj),
        mesh_stiffness=frozen([e.stiffness for e in elements]),
        mesh_damping=frozen([e.damping for e in elements]),
        mesh_damping_in_backlash=frozen([m.damping_in_backlash for m in train.meshes] + plain),
        mesh_half_backlash=frozen(half),
        mesh_law=frozen(law), mesh_switching=frozen(switching), mesh_two_sided=frozen(two_sided),
        mesh_drive_flank=frozen(drive_flank),
        mesh_cam_dof=frozen(cam_dof),
        mesh_cam_scale=frozen([0.0] * len(train.meshes) + [c.cam.scale if c.cam else 0.0
                                                          for c in contacts] + [0.0] * nj),
        mesh_cam_phase=frozen([0.0] * len(train.meshes) + [np.radians(c.cam.phase_deg)
                                                          if c.cam else 0.0 for c in contacts]
                              + [0.0] * nj),
        mesh_cam_knots=tuple([None] * len(train.meshes) + [c.cam.table.knots if c.cam else None
                                                           for c in contacts] + [None] * nj),
        mesh_cam_coefficients=tuple([None] * len(train.meshes) + [
            c.cam.table.coefficients if c.cam else None for c in contacts] + [None] * nj),
        mesh_kvar_dof=frozen(kvar_dof),
        mesh_kvar_knots=tuple([m.stiffness_variation.knots if m.stiffness_variation is not None
                               else None for m in train.meshes] + nothing),
        mesh_kvar_coefficients=tuple([m.stiffness_variation.coefficients
                                      if m.stiffness_variation is not None else None
                                      for m in train.meshes] + nothing),
        journal_element=frozen(np.arange(nm - nj, nm, dtype=int)),
        journal_x_dof=frozen(np.array([index[j.joint_x] for j in journals], int)),
        journal_y_dof=frozen(np.array([index[j.joint_y] for j in journals], int)),
        journal_rotation_dof=frozen(np.array([index[j.rotation] for j in journals], int)),
        journal_clearance=frozen([j.clearance for j in journals]),
        journal_viscosity=frozen([j.viscosity if j.has_film else 0.0 for j in journals]),
        journal_length=frozen([j.length for j in journals]),
        journal_diameter=frozen([j.diameter for j in journals]),
        journal_eccentricity_limit=frozen([j.eccentricity_limit for j in journals]),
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
        urdf=train.urdf, gravity=train.gravity, bodies=train.bodies, mass_blocks=blocks,
        mass_blocks_note=note)


_BLOCK_RTOL = 1e-10        # an entry of M varies when it changes by more (relative to max |M|)


def _mass_samples(q0: np.ndarray, rotational: np.ndarray, count: int = 4) -> list[np.ndarray]:
    """q0 and ``count`` configurations about it: every angle anywhere, lengths +-0.1 mm."""
    rng = np.random.default_rng(20261217)
    n = len(q0)
    return [q0] + [q0 + np.where(rotational, rng.uniform(-np.pi, np.pi, n),
                                 rng.uniform(-1e-4, 1e-4, n)) for _ in range(count)]
