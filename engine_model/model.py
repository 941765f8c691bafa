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
import warnings
from dataclasses import dataclass, field
from typing import Callable, Literal

import numpy as np

from .attributes import (ATTRIBUTES, MESH_NUMBERS, backlash_warning, check_direction,
                         check_flanks, check_law, check_number, one_damping, unknown_attribute)
from .errors import EngineModelError, ModelError, ModelWarning, NameLookupError
from .gear_fit import MeshFit
from .tables import PeriodicTable

JointType = Literal["revolute", "continuous", "prismatic", "fixed"]
Vector3 = tuple[float, float, float]
ContactLaw = Literal["thesis", "elastobacklash"]
MESH_CHANGES = ("stiffness", "damping", "damping_ratio", "backlash", "damping_in_backlash",
                "flanks", "law", "line_of_action",
                "line_of_action_back")   # what with_mesh may change


def damping_from_ratio(ratio: float, stiffness: float, effective_mass: float) -> float:
    """c = 2 zeta sqrt(k m_eff) (N s/m)."""
    return float(2 * ratio * np.sqrt(stiffness * effective_mass))


def _table_text(table: PeriodicTable | None) -> str:
    return "none" if table is None else f"'{table.path}' ({len(table.values)} points)"


@dataclass(frozen=True)
class Link:
    """A URDF link's inertial: mass (kg; 0 without <inertial>), centre of mass and the
    orientation (rpy, rad) of the inertia's frame in the link frame, and the inertia tensor
    about the centre of mass (kg m^2) as (ixx, ixy, ixz, iyy, iyz, izz)."""
    name: str
    mass: float = 0.0
    center_of_mass: Vector3 = (0.0, 0.0, 0.0)
    inertia_rpy: Vector3 = (0.0, 0.0, 0.0)
    inertia: tuple[float, float, float, float, float, float] = (0.0,) * 6
    line: int | None = None


@dataclass(frozen=True)
class Joint:
    """A URDF joint: its origin in the parent link's frame (xyz m, rpy rad) and its axis."""
    name: str
    type: JointType
    parent: str
    child: str
    line: int | None = None
    origin_xyz: Vector3 = (0.0, 0.0, 0.0)
    origin_rpy: Vector3 = (0.0, 0.0, 0.0)
    axis: Vector3 = (1.0, 0.0, 0.0)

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

    def __repr__(self) -> str:
        cam = f", cam on {self.cam.joint} {_table_text(self.cam.table)}" if self.cam else ""
        return (f"Contact('{self.name}', {len(self.joints)} joints, k = {self.stiffness:.6g}, "
                f"c = {self.damping:.6g}, {'two' if self.two_sided else 'one'}-sided{cam})")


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
    action in world coordinates at the zero configuration, and the contact law.

    ``backlash`` is what the run uses: for gears with gear data the operating backlash at
    the centre distance the frames give (``fit``, engine_model/gear_fit.py), the file's
    value being ``backlash_nominal``; without gear data the two are the same."""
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
    effective_mass: float | None = None     # kg, along the line of action (damping ratio)
    fit: MeshFit | None = None              # centre distance vs gear data (the reader's)
    damping_in_backlash: float = 0.0        # N s/m, while the teeth are apart (oil film)
    flanks: str = "both"                    # the flanks that can touch: both, drive, back

    @property
    def half_backlash(self) -> float:
        return 0.5 * self.backlash

    @property
    def backlash_nominal(self) -> float:
        """The file's backlash (m): at the centre distance the gear data imply."""
        return self.fit.backlash_nominal if self.fit is not None else self.backlash

    @property
    def damping_rule(self) -> str:
        """What a new stiffness does to the damping (``check`` prints it)."""
        if self.damping_ratio is not None:
            return "damping: the ratio is kept when the stiffness or the inertias change"
        return "damping: given, kept when the stiffness changes"

    def __repr__(self) -> str:
        return (f"Mesh('{self.name}', {self.gear_a} - {self.gear_b}, k = {self.stiffness:.6g} "
                f"N/m, c = {self.damping:.6g} N s/m, backlash {self.backlash:.6g} m, "
                f"{self.law})")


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

    def __repr__(self) -> str:
        what = {"constant": f"{self.torque:.6g} N m",
                "table": f"table {_table_text(self.table)}",
                "harmonic": f"mean {self.torque:.6g} N m + {len(self.harmonics)} harmonics"}
        return (f"Load('{self.name}' on {self.joint}, {what[self.kind]}, scale {self.scale:g}, "
                f"phase {self.phase_deg:g} deg)")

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

    def __repr__(self) -> str:
        table = f", {self.scale:g} x table {_table_text(self.table)}" if self.table else ""
        return (f"Drive({self.joint}, {self.speed:.6g} rad/s ({self.speed_rpm:.6g} rpm)"
                f"{table})")


@dataclass(frozen=True)
class BodyTree:
    """The URDF part as read: the root link, every link and every joint (fixed ones too),
    in file order. The Pinocchio model is built from it (engine_model/kinematics.py)."""
    root: str
    links: tuple[Link, ...]
    joints: tuple[Joint, ...]

    def __repr__(self) -> str:
        fixed = sum(j.type == "fixed" for j in self.joints)
        return (f"BodyTree(root '{self.root}', {len(self.links)} links, "
                f"{len(self.joints) - fixed} moving and {fixed} fixed joints)")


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
    absorbers: tuple = ()                # engine_model.absorber.Absorber, one per gear
    journals: tuple = ()                 # engine_model.journal_bearing.Journal
    bodies: BodyTree | None = None
    nominal_initial: tuple[str, ...] = ()   # joints whose initial speed is the nominal one
    # reads the {rpm} tables of another speed: (template, rpm, kind) -> (path, table, sha256)
    speed_tables: Callable[[str, float, str], tuple[str, PeriodicTable, str]] | None = field(
        default=None, compare=False, repr=False)

    @property
    def fixed_joints(self) -> tuple[tuple[str, str, str], ...]:
        """(name, parent, child) of the fixed joints: their bodies move as one."""
        return tuple((j.name, j.parent, j.child) for j in (self.bodies.joints if self.bodies
                                                         else ()) if j.type == "fixed")

    def __repr__(self) -> str:
        rotational = sum(j.is_rotational for j in self.joints)
        drive = (f", driven at {self.speed_rpm:.6g} rpm" if self.speed_rpm is not None else
                 f", {len(self.drives)} drives" if self.drives else "")
        return (f"GearTrain('{self.name}', {len(self.joints)} joints ({rotational} rotational), "
                f"{len(self.gears)} gears, {len(self.meshes)} meshes, {len(self.contacts)} "
                f"contacts, {len(self.loads)} loads{drive}; {self.path})")

    @property
    def speed_rpm(self) -> float | None:
        """The drive's mean speed in rev/min (None without a drive)."""
        return self.drives[0].speed_rpm if len(self.drives) == 1 else None

    @property
    def cycle_time(self) -> float:
        """One four-stroke engine cycle: two revolutions of the (crank) drive.  [s]"""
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
        for j in self.joints:
            if j.name == name:
                return j
        raise NameLookupError("joint", name, self.joint_names)

    def mesh(self, name: str) -> Mesh:
        for m in self.meshes:
            if m.name == name:
                return m
        raise NameLookupError("mesh", name, self.mesh_names)

    def load(self, name: str) -> Load:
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
        """The same train with load ``load``'s curve moved by ``phase_deg`` (checked as the
        file's ``phase`` is)."""
        self.load(load)
        phase_deg = check_number(f"load '{load}'", "phase", phase_deg, "deg")
        return self.replace(loads=tuple(l.with_phase(phase_deg) if l.name == load else l
                                        for l in self.loads))

    def with_speed(self, speed_rpm: float, read_tables: bool = True) -> "GearTrain":
        """The same train with its (single) drive at ``speed_rpm`` (rev/min, the sign of the
        file's drive speed kept) and every initial velocity scaled by the same ratio; the
        ``{rpm}`` tables are read for the new speed by the reader that made this description
        (``speed_tables``), unless ``read_tables`` is False (a run-up reads its own)."""
        if len(self.drives) != 1:
            raise EngineModelError(f"model '{self.name}': a speed needs exactly one "
                                   f"<em:drive>, the model has {len(self.drives)}")
        drive = self.drives[0]
        if drive.speed == 0:
            raise EngineModelError(f"model '{self.name}': the drive's speed is 0 rad/s, so "
                                   f"it cannot be rescaled")
        if not (speed_rpm > 0 and np.isfinite(speed_rpm)):
            raise EngineModelError(f"speed must be > 0 rpm and finite, got {speed_rpm}")
        new = np.sign(drive.speed) * speed_rpm * 2 * np.pi / 60
        ratio = new / drive.speed
        files = dict(self.referenced_files)

        def table(template: str, kind: str) -> PeriodicTable:
            if self.speed_tables is None:
                raise EngineModelError(f"model '{self.name}': its {{rpm}} tables can only be "
                                       f"read for another speed by a model from load_model")
            reference, found, digest = self.speed_tables(template, speed_rpm, kind)
            files[reference] = digest
            return found
        drive = dataclasses.replace(drive, speed=float(new))
        if not read_tables:
            return self.replace(drives=(drive,), initial_velocity=tuple(
                (n, v * ratio) for n, v in self.initial_velocity))
        if drive.file_template:
            drive = dataclasses.replace(drive, table=table(drive.file_template, "drive"))
        loads = tuple(dataclasses.replace(load, table=table(load.file_template, "load"))
                      if load.file_template else load for load in self.loads)
        return self.replace(drives=(drive,), loads=loads, initial_velocity=tuple(
            (n, v * ratio) for n, v in self.initial_velocity),
            referenced_files=tuple(files.items()))

    def with_mesh(self, name: str, **changes) -> "GearTrain":
        """The same train with mesh ``name`` changed: ``stiffness`` (N/m), ``damping``
        (N s/m), ``damping_ratio``, ``backlash`` (m), ``law``, ``line_of_action``,
        ``line_of_action_back``, checked as the file's attributes are. A mesh whose damping
        comes from a damping ratio keeps the ratio when its stiffness changes (the damping
        follows, c = 2 zeta sqrt(k m_eff)); a given damping stays as it is."""
        mesh = self.mesh(name)
        what = f"mesh '{name}'"
        for key in changes:
            if key not in MESH_CHANGES:
                if key in ATTRIBUTES["mesh"]:
                    raise ModelError(f"{what}: {key} cannot be changed here (it changes the "
                                     f"train's layout: edit the model file)")
                raise unknown_attribute(what, key, MESH_CHANGES)
        one_damping(what, changes)
        values = {}
        for key, value in changes.items():
            if key in MESH_NUMBERS:
                values[key] = check_number(what, key, value, *MESH_NUMBERS[key])
            elif key == "law":
                values[key] = check_law(what, value)
            elif key == "flanks":
                values[key] = check_flanks(what, value)
            else:
                values[key] = check_direction(what, key, value)
        if "backlash" in values and (message := backlash_warning(what, values["backlash"])):
            warnings.warn(message, ModelWarning, stacklevel=2)
        if "line_of_action" in values:
            values.setdefault("line_of_action_back", None)
        elif "line_of_action_back" in values and mesh.line_of_action is None:
            raise ModelError(f"{what}: line_of_action_back needs an explicit line_of_action")
        if "damping" in values:
            values["damping_ratio"] = None
        ratio = values.get("damping_ratio", mesh.damping_ratio if "damping" not in values
                           else None)
        if ratio is not None and ("damping_ratio" in values or "stiffness" in values):
            if mesh.effective_mass is None:
                raise ModelError(f"{what}: damping_ratio needs the mesh's effective mass, "
                                 f"which the reader derives: give it in the model file, or "
                                 f"give damping=")
            values["damping"] = damping_from_ratio(ratio, values.get("stiffness",
                                                                     mesh.stiffness),
                                                   mesh.effective_mass)
        if "backlash" in values and mesh.fit is not None:
            fit = dataclasses.replace(mesh.fit, backlash_nominal=values["backlash"],
                                      backlash_operating=values["backlash"] + (
                                          mesh.backlash - mesh.fit.backlash_nominal))
            if (problem := fit.problem()) is not None:
                raise ModelError(f"{what}: backlash {values['backlash']:g} m: {problem}")
            values.update(backlash=fit.backlash_operating, fit=fit)
        changed = dataclasses.replace(mesh, **values)
        note = ", ".join(f"{k} = {getattr(changed, k)!r}" for k in values if k != "fit")
        changed = dataclasses.replace(changed, notes=mesh.notes + (f"with_mesh: {note}",))
        return self.replace(meshes=tuple(changed if m.name == name else m for m in self.meshes))

    def with_bearing(self, joint: str, **changes) -> "GearTrain":
        """The same train with the bearing on prismatic joint ``joint`` changed:
        ``stiffness`` (N/m, > 0), ``damping`` (N s/m, >= 0), checked as the file's are."""
        names = tuple(b.joint for b in self.bearings)
        if joint not in names:
            raise NameLookupError("bearing", joint, names)
        what = f"bearing on joint '{joint}'"
        rules = {"stiffness": ("N/m", 0.0, True), "damping": ("N s/m", 0.0, False)}
        values = {}
        for key, value in changes.items():
            if key not in rules:
                raise unknown_attribute(what, key, rules)
            values[key] = check_number(what, key, value, *rules[key])
        return self.replace(bearings=tuple(dataclasses.replace(b, **values) if b.joint == joint
                                           else b for b in self.bearings))

    def with_load(self, name: str, **changes) -> "GearTrain":
        """The same train with load ``name``'s ``scale`` (-) or ``phase`` (deg) changed,
        checked as the file's are."""
        self.load(name)
        what = f"load '{name}'"
        fields = {"scale": ("scale", ""), "phase": ("phase_deg", "deg")}
        values = {}
        for key, value in changes.items():
            if key not in fields:
                if key in ATTRIBUTES["load"]:
                    raise ModelError(f"{what}: {key} cannot be changed here (edit the model "
                                     f"file)")
                raise unknown_attribute(what, key, fields)
            values[fields[key][0]] = check_number(what, key, value, fields[key][1])
        return self.replace(loads=tuple(dataclasses.replace(l, **values) if l.name == name
                                        else l for l in self.loads))

    def with_link(self, name: str, **changes) -> "GearTrain":
        """The same train with link ``name``'s ``mass`` (kg, > 0) or ``izz`` (kg m^2, >= 0)
        changed, checked as the file's <inertial> is; the Pinocchio model is built from
        ``bodies``, so the dynamics see the new inertia. Mesh damping derived from a damping
        ratio depends on the inertias: ``engine_model.sweep.vary_model`` derives it again
        (the description layer has no Pinocchio)."""
        links = self.bodies.links if self.bodies else ()
        names = tuple(link.name for link in links)
        if name not in names:
            raise NameLookupError("link", name, names)
        what = f"link '{name}'"
        # as the reader names them: <mass value=...>, <inertia izz=...>
        rules = {"mass": ("value", "kg", 0.0, True), "izz": ("izz", "kg m^2", 0.0, False)}
        link = links[names.index(name)]
        values = {}
        for key, value in changes.items():
            if key not in rules:
                raise unknown_attribute(what, key, rules)
            values[key] = check_number(what, *rules[key][:1], value, *rules[key][1:])
        if link.mass == 0.0:
            raise ModelError(f"{what}: has no <inertial> to change")
        inertia = link.inertia[:5] + (values.pop("izz", link.inertia[5]),)
        changed = dataclasses.replace(link, inertia=inertia, **values)
        bodies = dataclasses.replace(self.bodies, links=tuple(
            changed if l.name == name else l for l in links))
        return self.replace(bodies=bodies)

    def at_rest(self) -> "GearTrain":
        """The same train starting with every joint at rest (drives still follow their
        speed): the default is the nominal speeds where the drives fix them."""
        return self.replace(initial_velocity=tuple((j.name, 0.0) for j in self.joints),
                            nominal_initial=())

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
            if m.fit is not None:
                lines.append(f"    {'':<16}   centre distance {m.fit.distance * 1e3:.6f} mm from "
                             f"the frames, {m.fit.implied * 1e3:.6f} mm from the gear data: "
                             f"backlash nominal {m.backlash_nominal * 1e6:.6g} um, operating "
                             f"{m.backlash * 1e6:.6g} um")
            if m.damping_in_backlash:
                lines.append(f"    {'':<16}   damping in the backlash {m.damping_in_backlash:.6g} "
                             f"N s/m (oil film while the teeth are apart)")
            if m.flanks != "both":
                lines.append(f"    {'':<16}   one flank: contact on the {m.flanks} flank only "
                             f"(the teeth pass freely on the other)")
            for note in m.notes + (m.damping_rule,):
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
        for journal in self.journals:
            lines.append(f"    {journal.describe()}")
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
        from .scissor import scissors
        for sc in scissors(self):
            lines += sc.describe_lines()
        if self.initial_velocity:
            lines.append("  initial velocities (rad/s or m/s): " + ", ".join(
                f"{n} {v:.6g}" + (" (nominal)" if n in self.nominal_initial else "")
                for n, v in self.initial_velocity))
        if self.nominal_initial:
            lines.append("  (nominal): not in the file; the speed the drives give through the "
                         "tooth ratios (start at rest: <em:initial ... velocity=\"0\"/> or "
                         "model.at_rest())")
        return "\n".join(lines)
