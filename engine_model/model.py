"""The frozen description of a gear train, as read from a model file.

A ``GearTrain`` is never changed by a run; a variant (another load phase, loads removed)
is a new description made with ``train.replace(...)`` or the helpers below.

Sign convention, written once (see docs/model-format.md): a mesh between gear ``a`` and
gear ``b`` with unit line-of-action direction ``n`` has the deflection
    d = n . (u_a(p) - u_b(p))
where u_g(p) is the displacement of gear g's material point at the line of action's tangent
point on g's base circle. d > b (half the total backlash) is contact on the drive flank
(a pushes b along +n), d < -b contact on the back flank. The mesh force F > 0 pushes a along
-n and b along +n. For the thesis' pair this gives d = y1 - y2 + r1 th1 + r2 th2.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from .tables import PeriodicTable

JointType = Literal["revolute", "continuous", "prismatic"]


def _rpm_text(rpm: float) -> str:
    """How a speed appears in a table file name: whole rpm."""
    return str(int(round(rpm)))
ContactLaw = Literal["thesis", "elastobacklash"]
CONTACT_LAWS: tuple[str, ...] = ("thesis", "elastobacklash")


@dataclass(frozen=True)
class Joint:
    name: str
    type: JointType
    parent: str
    child: str
    line: int | None = None

    @property
    def is_rotational(self) -> bool:
        return self.type in ("revolute", "continuous")

    @property
    def unit(self) -> str:
        return "rad" if self.is_rotational else "m"


@dataclass(frozen=True)
class Gear:
    """A gear on a link: teeth, base radius (m); module (normal module, m), pressure angle
    (normal, deg), face width (m), profile shift (-), helix angle (deg) are the geometry that
    ISO 6336 stiffness, derived lines of action and drawing use."""
    link: str
    teeth: int
    base_radius: float
    module: float | None = None
    pressure_angle_deg: float | None = None
    face_width: float | None = None
    line: int | None = None
    profile_shift: float = 0.0
    helix_angle_deg: float = 0.0

    @property
    def has_geometry(self) -> bool:
        return None not in (self.module, self.pressure_angle_deg, self.face_width)


@dataclass(frozen=True)
class Spring:
    """A spring-damper on one joint's coordinate: tau = -(preload + k q + c v)
    (N or N m; k in N/m or N m/rad; c in N s/m or N m s/rad)."""
    joint: str
    stiffness: float
    damping: float = 0.0
    preload: float = 0.0
    line: int | None = None


@dataclass(frozen=True)
class Cam:
    """A cam term of a contact's deflection: scale * lift(theta_cam - phase) (m)."""
    joint: str
    table: PeriodicTable
    phase_deg: float = 0.0
    scale: float = 1.0


@dataclass(frozen=True)
class Contact:
    """A contact in joint space: d = sum_i c_i q_i + offset (+ cam term), with the same
    force laws and contact states as a tooth mesh. ``two_sided``: a gap of total ``backlash``
    with contact on both sides (like a mesh); one-sided: contact when d > clearance
    (``backlash`` holds 2 x clearance), e.g. a cam follower or a valve seat."""
    name: str
    joints: tuple[str, ...]
    coefficients: tuple[float, ...]
    stiffness: float
    damping: float
    backlash: float = 0.0
    two_sided: bool = False
    offset: float = 0.0
    cam: Cam | None = None
    law: ContactLaw = "thesis"
    line: int | None = None

    @property
    def half_backlash(self) -> float:
        return 0.5 * self.backlash


@dataclass(frozen=True)
class Bearing:
    """Linear bearing compliance on a prismatic joint: stiffness N/m, damping N s/m."""
    joint: str
    stiffness: float
    damping: float
    line: int | None = None


@dataclass(frozen=True)
class Mesh:
    """A tooth mesh: stiffness N/m, damping N s/m, total backlash m (2b), unit line of
    action in world coordinates at the zero configuration, and the contact law."""
    name: str
    gear_a: str
    gear_b: str
    stiffness: float
    damping: float
    backlash: float
    line_of_action: tuple[float, float, float] | None   # None: derived ("auto")
    law: ContactLaw = "thesis"
    line: int | None = None
    line_of_action_back: tuple[float, float, float] | None = None   # None: same line
    damping_ratio: float | None = None      # when given, damping is derived from it
    stiffness_source: str = "given"         # or "iso6336"
    stiffness_variation: PeriodicTable | None = None   # factor vs gear a's angle, one tooth
    variation_source: str = "none"          # "contact_ratio" or the table's path
    notes: tuple[str, ...] = ()             # what was derived at load time

    @property
    def half_backlash(self) -> float:
        return 0.5 * self.backlash


@dataclass(frozen=True)
class Harmonic:
    """One term amplitude * cos(order * theta - phase) (N m, -, rad), or, with
    ``in_time``, amplitude * cos(2 pi order t - phase) with ``order`` a frequency in Hz."""
    order: float
    amplitude: float
    phase_rad: float
    in_time: bool = False


@dataclass(frozen=True)
class Load:
    """An external torque (or force, on a prismatic joint) on a joint:
        tau = scale * T(theta - phase)
    with T a constant (``torque``), a periodic table, or mean + harmonics; theta is the
    joint's coordinate (rad). ``phase_deg`` moves the curve forward."""
    name: str
    joint: str
    kind: Literal["constant", "table", "harmonic"]
    torque: float = 0.0
    table: PeriodicTable | None = None
    harmonics: tuple[Harmonic, ...] = ()
    phase_deg: float = 0.0
    scale: float = 1.0
    line: int | None = None
    angle_joint: str | None = None       # theta from this joint instead of ``joint``
    file_template: str | None = None     # a table path with {rpm}, re-read per speed

    @property
    def angle_source(self) -> str:
        return self.angle_joint or self.joint

    def with_phase(self, phase_deg: float) -> "Load":
        return dataclasses.replace(self, phase_deg=float(phase_deg))


@dataclass(frozen=True)
class Drive:
    """A joint whose speed is prescribed: omega = speed + scale * table(theta) (rad/s)."""
    joint: str
    speed: float
    table: PeriodicTable | None = None
    scale: float = 1.0
    line: int | None = None
    file_template: str | None = None     # a table path with {rpm}, re-read per speed

    @property
    def speed_rpm(self) -> float:
        return abs(self.speed) * 60.0 / (2.0 * np.pi)


@dataclass(frozen=True)
class GearTrain:
    """Everything a run needs, read from one model file (plus its tables)."""
    name: str
    path: str
    sha256: str
    urdf: str
    joints: tuple[Joint, ...]
    gears: tuple[Gear, ...]
    bearings: tuple[Bearing, ...]
    meshes: tuple[Mesh, ...]
    loads: tuple[Load, ...] = ()
    contacts: tuple[Contact, ...] = ()
    springs: tuple[Spring, ...] = ()
    drives: tuple[Drive, ...] = ()
    initial_velocity: tuple[tuple[str, float], ...] = ()
    initial_position: tuple[tuple[str, float], ...] = ()
    gravity: tuple[float, float, float] = (0.0, 0.0, 0.0)
    referenced_files: tuple[tuple[str, str], ...] = field(default=())  # (path, sha256)
    allow_outside: bool = False          # as loaded: may tables leave the model's tree?
    fixed_joints: tuple[tuple[str, str, str], ...] = ()   # (name, parent, child): merged bodies
    absorbers: tuple = ()                # engine_model.absorber.Absorber, one per gear

    @property
    def speed_rpm(self) -> float | None:
        """The drive's mean speed in rev/min (None without a drive)."""
        return self.drives[0].speed_rpm if len(self.drives) == 1 else None

    @property
    def cycle_time(self) -> float:
        """One four-stroke engine cycle: two revolutions of the (crank) drive.  [s]"""
        from .errors import EngineModelError
        if len(self.drives) != 1 or self.drives[0].speed == 0:
            raise EngineModelError(f"model '{self.name}': engine cycles need exactly one "
                                   f"<em:drive> with a non-zero speed")
        return 4 * np.pi / abs(self.drives[0].speed)

    # --- lookups -------------------------------------------------------------------------
    @property
    def joint_names(self) -> tuple[str, ...]:
        return tuple(j.name for j in self.joints)

    @property
    def mesh_names(self) -> tuple[str, ...]:
        return tuple(m.name for m in self.meshes)

    @property
    def contact_element_names(self) -> tuple[str, ...]:
        """Meshes, then joint-space contacts: the order of a Run's mesh arrays."""
        return self.mesh_names + tuple(c.name for c in self.contacts)

    @property
    def load_names(self) -> tuple[str, ...]:
        return tuple(l.name for l in self.loads)

    def joint(self, name: str) -> Joint:
        from .errors import NameLookupError
        for j in self.joints:
            if j.name == name:
                return j
        raise NameLookupError("joint", name, self.joint_names)

    def mesh(self, name: str) -> Mesh:
        from .errors import NameLookupError
        for m in self.meshes:
            if m.name == name:
                return m
        raise NameLookupError("mesh", name, self.mesh_names)

    def load(self, name: str) -> Load:
        from .errors import NameLookupError
        for l in self.loads:
            if l.name == name:
                return l
        raise NameLookupError("load", name, self.load_names)

    # --- variants (new descriptions, never edits) ----------------------------------------
    def replace(self, **changes) -> "GearTrain":
        return dataclasses.replace(self, **changes)

    def without_loads(self) -> "GearTrain":
        return self.replace(loads=())

    def with_load_phase(self, load: str, phase_deg: float) -> "GearTrain":
        self.load(load)
        return self.replace(loads=tuple(l.with_phase(phase_deg) if l.name == load else l
                                        for l in self.loads))

    def with_speed(self, speed_rpm: float) -> "GearTrain":
        """The same train with its (single) drive at ``speed_rpm`` (rev/min, the sign of the
        file's drive speed kept) and every initial velocity scaled by the same ratio."""
        from .errors import EngineModelError
        if len(self.drives) != 1:
            raise EngineModelError(f"model '{self.name}': a speed needs exactly one "
                                   f"<em:drive>, the model has {len(self.drives)}")
        drive = self.drives[0]
        if drive.speed == 0:
            raise EngineModelError(f"model '{self.name}': the drive's speed is 0 rad/s, so "
                                   f"it cannot be rescaled")
        if not speed_rpm > 0:
            raise EngineModelError(f"speed must be > 0 rpm, got {speed_rpm}")
        new = np.sign(drive.speed) * speed_rpm * 2 * np.pi / 60
        ratio = new / drive.speed
        from .loader import speed_table
        files = dict(self.referenced_files)
        changes = {}
        drive = dataclasses.replace(drive, speed=float(new))
        if drive.file_template:
            table, digest = speed_table(self, drive.file_template, speed_rpm, "drive")
            drive = dataclasses.replace(drive, table=table)
            files[drive.file_template.replace("{rpm}", _rpm_text(speed_rpm))] = digest
        loads = []
        for load in self.loads:
            if load.file_template:
                table, digest = speed_table(self, load.file_template, speed_rpm, "load")
                files[load.file_template.replace("{rpm}", _rpm_text(speed_rpm))] = digest
                load = dataclasses.replace(load, table=table)
            loads.append(load)
        changes["loads"] = tuple(loads)
        return self.replace(drives=(drive,), initial_velocity=tuple(
            (n, v * ratio) for n, v in self.initial_velocity),
            referenced_files=tuple(files.items()), **changes)

    def with_mesh(self, name: str, **changes) -> "GearTrain":
        self.mesh(name)
        return self.replace(meshes=tuple(dataclasses.replace(m, **changes) if m.name == name
                                         else m for m in self.meshes))

    def describe(self) -> str:
        """A human summary (used by ``engine-model check``)."""
        lines = [f"model '{self.name}' ({self.path})",
                 f"  {len(self.joints)} degrees of freedom:"]
        for j in self.joints:
            lines.append(f"    {j.name:<16} {j.type:<10} {j.parent} -> {j.child}")
        lines.append(f"  {len(self.gears)} gears:")
        for g in self.gears:
            lines.append(f"    {g.link:<16} z = {g.teeth:<4d} base radius {g.base_radius:.6g} m")
        lines.append(f"  {len(self.meshes)} meshes:")
        for m in self.meshes:
            lines.append(f"    {m.name:<16} {m.gear_a} - {m.gear_b}: k = {m.stiffness:.6g} N/m, "
                         f"c = {m.damping:.6g} N s/m, backlash {m.backlash * 1e6:.6g} um ({m.law})")
            for note in m.notes:
                lines.append(f"    {'':<16}   {note}")
        if self.contacts:
            lines.append(f"  {len(self.contacts)} contacts:")
        for c in self.contacts:
            terms = " + ".join(f"{k:g} {j}" for j, k in zip(c.joints, c.coefficients))
            cam = f" + {c.cam.scale:g} lift({c.cam.joint})" if c.cam else ""
            kind = f"two-sided, backlash {c.backlash:g} m" if c.two_sided else \
                f"one-sided, clearance {c.half_backlash:g} m"
            lines.append(f"    {c.name:<16} d = {terms}{cam}: k = {c.stiffness:.6g}, "
                         f"c = {c.damping:.6g}, {kind}")
        for sp in self.springs:
            lines.append(f"  spring on {sp.joint}: k = {sp.stiffness:.6g}, c = {sp.damping:.6g}, "
                         f"preload {sp.preload:.6g}")
        lines.append(f"  {len(self.bearings)} bearings:")
        for b in self.bearings:
            lines.append(f"    {b.joint:<16} k = {b.stiffness:.6g} N/m, c = {b.damping:.6g} N s/m")
        lines.append(f"  {len(self.loads)} loads:")
        for l in self.loads:
            if l.kind == "constant":
                what = f"constant {l.scale * l.torque:.6g} N m"
            elif l.kind == "table":
                what = (f"table {l.table.path} (mean {l.table.mean:.6g} N m, period "
                        f"{np.degrees(l.table.period):.6g} deg), scale {l.scale:g}, "
                        f"phase {l.phase_deg:g} deg")
            else:
                what = (f"mean {l.torque:g} N m + {len(l.harmonics)} harmonics, scale "
                        f"{l.scale:g}, phase {l.phase_deg:g} deg")
            lines.append(f"    {l.name:<16} on {l.joint}: {what}")
        for d in self.drives:
            extra = f" + {d.scale:g} x table {d.table.path}" if d.table is not None else ""
            lines.append(f"  drive on {d.joint}: {d.speed:.6g} rad/s{extra}")
        for a in self.absorbers:
            lines += a.describe_lines(self)
        if self.initial_velocity:
            lines.append("  initial velocities: " + ", ".join(
                f"{n} {v:.6g}" for n, v in self.initial_velocity))
        return "\n".join(lines)
