"""From a spec document to a laid-out train: gear centres, blanks, speeds, meshes, loads.

Placement (each gear exactly one):
  ``at = [x, y]``                       centre in m, plane ``plane`` (default 1);
  ``mesh_with = "B"``, ``angle = deg``  at the operating centre distance of the pair
                                        (profile shifts included) from B's centre, in the
                                        direction ``angle`` counter-clockwise from +x, in B's
                                        plane; a mesh B-this is added;
  ``shaft = "B"``, ``plane = N``        a compound gear on B's shaft (same centre and speed),
                                        in plane N; planes are ``plane_spacing`` m apart in z.
Speeds: the drive gear turns at ``speed_rpm`` (positive: counter-clockwise about +z); every
other gear at the ratio of its tooth counts, external meshes reversing the sense.
"""
from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field

from ..absorber import MAX_COUNT, Absorber
from ..gears import GearPair
from .design import backlash_iso_tr_10064, tube_torsional_stiffness
from .document import InlineTable, Section, SpecDocument, SpecError, did_you_mean
from .remedies import JournalSpec, ScissorSpec, read_remedies

STEEL_DENSITY = 7850.0          # kg/m^3 (solid steel blank)
STEEL_SHEAR_MODULUS = 80e9      # Pa (a hub given as shaft_tube)
ISO_BACKLASH = "iso_tr_10064"   # backlash = ISO/TR 10064-2 minimum from the centre distance
DEFAULT_PLANE_SPACING = 0.04    # m between gear planes in z (drawing and frames only)

GEAR_DEFAULTS = ("module", "pressure_angle", "face_width", "helix_angle", "profile_shift",
                 "bore", "bearing_stiffness", "bearing_damping")
MESH_DEFAULTS = ("backlash", "damping_ratio", "law")
DEFAULT_KEYS = GEAR_DEFAULTS + MESH_DEFAULTS + ("plane_spacing",)
GEAR_KEYS = ("name", "teeth", "mass", "inertia", "added_inertia", "at", "mesh_with", "angle",
             "shaft", "plane", "shaft_stiffness", "shaft_damping", "bearings", "note",
             "absorber", "scissor", "journal") \
    + GEAR_DEFAULTS
MESH_KEYS = ("gears", "name", "backlash", "stiffness", "damping", "damping_ratio", "law")
DRIVE_KEYS = ("gear", "speed_rpm", "file", "scale", "harmonics")
GEAR_KEYS += ("bearing_damping_ratio", "shaft_tube", "shaft_damping_ratio")   # _ratio_damping
LOAD_KEYS = ("name", "gear", "torque", "file", "scale", "phase", "mean", "harmonics", "note")
LAWS = ("thesis", "elastobacklash")
ABSORBER_KEYS = ("count", "mass", "pivot_radius", "length", "inertia", "damping")


@dataclass(frozen=True)
class GearSpec:
    name: str
    teeth: int
    module: float
    pressure_angle: float          # deg
    face_width: float
    helix_angle: float             # deg
    profile_shift: float
    bore: float
    mass: float
    inertia: float                 # kg m^2 about the axis, blank + added
    mass_source: str
    centre: tuple[float, float, float]
    line: int | None
    shaft_of: str | None = None    # compound: carried by this gear's shaft
    shaft_stiffness: float | None = None
    shaft_damping: float = 0.0
    bearings: bool = True
    bearing_stiffness: float = 0.0
    bearing_damping: float = 0.0
    speed: float = 0.0             # rad/s, nominal
    note: str = ""
    absorber: Absorber | None = None   # centrifugal pendulums on this gear
    scissor: ScissorSpec | None = None   # a free, preloaded second half (spec/remedies.py)
    journal: JournalSpec | None = None   # a bushing with clearance in place of the springs

    @property
    def pitch_diameter(self) -> float:
        return self.module * self.teeth / math.cos(math.radians(self.helix_angle))


@dataclass(frozen=True)
class MeshSpec:
    name: str
    gear_a: str
    gear_b: str
    backlash: float
    stiffness: float | None        # None: ISO 6336
    damping: float | None
    damping_ratio: float | None
    law: str
    line: int | None
    centre_distance: float         # operating, from the gear data


@dataclass(frozen=True)
class DriveSpec:
    gear: str
    speed_rpm: float
    file: str | None
    scale: float
    harmonics: tuple[tuple[float, float, float], ...]
    line: int | None


@dataclass(frozen=True)
class LoadSpec:
    name: str
    gear: str
    kind: str                      # constant, table, harmonic
    drawn: float                   # N m, positive draws power (constant and mean)
    file: str | None
    scale: float
    phase: float                   # deg
    harmonics: tuple[tuple[float, float, float], ...]
    sign: float                    # applied torque = sign * drawn: -sign(omega)
    line: int | None
    note: str = ""


@dataclass(frozen=True)
class TrainSpec:
    name: str
    path: str
    gears: tuple[GearSpec, ...]
    meshes: tuple[MeshSpec, ...]
    drive: DriveSpec | None
    loads: tuple[LoadSpec, ...] = field(default=())
    plane_spacing: float = DEFAULT_PLANE_SPACING

    def gear(self, name: str) -> GearSpec:
        return next(g for g in self.gears if g.name == name)


def blank(module: float, teeth: int, helix_deg: float, face_width: float,
          bore: float) -> tuple[float, float]:
    """(mass kg, polar inertia kg m^2) of a solid steel disc of the pitch diameter d with a
    bore: m = rho pi/4 (d^2 - bore^2) b, J = m (d^2 + bore^2) / 8."""
    d = module * teeth / math.cos(math.radians(helix_deg))
    mass = STEEL_DENSITY * math.pi / 4 * (d * d - bore * bore) * face_width
    return mass, mass * (d * d + bore * bore) / 8


def pair_of(a: GearSpec, b: GearSpec) -> GearPair:
    return GearPair(a.teeth, b.teeth, a.module, a.pressure_angle,
                    min(a.face_width, b.face_width), a.profile_shift, b.profile_shift,
                    a.helix_angle)


def read_train(doc: SpecDocument) -> TrainSpec:
    train = doc.single("train", required=True)
    train.check_keys(("name", "note"))
    name = train.text("name")
    defaults = doc.single("defaults") or Section(doc, "defaults", None, {}, None, {})
    defaults.check_keys(DEFAULT_KEYS)
    spacing = defaults.number("plane_spacing", "m", DEFAULT_PLANE_SPACING, minimum=0.0,
                              strictly=True)
    sections = doc.many("gear")
    if not sections:
        raise SpecError("needs at least one [[gear]]", doc.shown, None)
    by_name: dict[str, Section] = {}
    for s in sections:
        s.check_keys(GEAR_KEYS)
        gname = s.text("name")
        if gname in by_name:
            raise s.fail("duplicate gear name", "name")
        by_name[gname] = s
    gears = _ratio_damping(_place(by_name, defaults, spacing), by_name)
    meshes = _meshes(doc, by_name, gears, defaults)
    drive = _drive(doc, by_name)
    speeds, reached_by = _speeds(gears, meshes, drive, by_name)
    gears = {n: _with(g, speed=speeds.get(n, 0.0)) for n, g in gears.items()}
    gears = {n: _with(g, **read_remedies(by_name[n], g, meshes, reached_by.get(n)))
             for n, g in gears.items()}
    loads = _loads(doc, gears, drive)
    return TrainSpec(name, doc.shown, tuple(gears.values()), tuple(meshes), drive,
                     tuple(loads), spacing)


def _with(g: GearSpec, **changes) -> GearSpec:
    from dataclasses import replace
    return replace(g, **changes)


def _gear_data(s: Section, defaults: Section) -> dict:
    module = s.number("module", "m", minimum=0.0, strictly=True, fallback=defaults)
    if module > 0.1:
        raise (s if s.has("module") else defaults).fail(f"module {module:g} m is implausible; was it given in mm? "
                     f"({module:g} mm = {module * 1e-3:g} m)", "module")
    return dict(
        teeth=s.integer("teeth", 5),
        module=module,
        pressure_angle=s.number("pressure_angle", "deg", 20.0, minimum=0.0, strictly=True,
                                maximum=45.0, fallback=defaults),
        face_width=s.number("face_width", "m", minimum=0.0, strictly=True, fallback=defaults),
        helix_angle=s.number("helix_angle", "deg", 0.0, minimum=-45.0, maximum=45.0,
                             fallback=defaults),
        profile_shift=s.number("profile_shift", "", 0.0, minimum=-1.0, maximum=1.5,
                               fallback=defaults),
        bore=s.number("bore", "m", 0.0, minimum=0.0, fallback=defaults))


def _place(by_name: dict[str, Section], defaults: Section, spacing: float
           ) -> dict[str, GearSpec]:
    """Centres in dependency order: a gear placed relative to another waits for it."""
    placed: dict[str, GearSpec] = {}
    data = {n: _gear_data(s, defaults) for n, s in by_name.items()}
    pending = list(by_name)
    while pending:
        progress = False
        for gname in list(pending):
            s = by_name[gname]
            ways = [k for k in ("at", "mesh_with", "shaft") if s.has(k)]
            if len(ways) != 1:
                raise s.fail("give exactly one placement: at = [x, y], mesh_with = \"GEAR\" "
                             "with angle, or shaft = \"GEAR\" with plane",
                             ways[1] if len(ways) > 1 else None)
            way = ways[0]
            other = None
            if way != "at":
                other = s.text(way)
                if other not in by_name:
                    raise s.fail(f"{way}: no gear named '{other}'{did_you_mean(other, by_name)}",
                                 way)
                if other == gname:
                    raise s.fail(f"{way}: a gear cannot be placed on itself", way)
                if other not in placed:
                    continue
            placed[gname] = _place_one(s, way, placed.get(other), data[gname], defaults,
                                       spacing)
            pending.remove(gname)
            progress = True
        if not progress:
            s = by_name[pending[0]]
            raise s.fail("placement goes round in a circle: "
                         + " -> ".join(pending), "mesh_with" if s.has("mesh_with") else "shaft")
    return {n: placed[n] for n in by_name}


def _place_one(s: Section, way: str, other: GearSpec | None, data: dict, defaults: Section,
               spacing: float) -> GearSpec:
    if way == "at":
        xy = s.data["at"]
        if (not isinstance(xy, list) or len(xy) != 2
                or any(isinstance(v, bool) or not isinstance(v, (int, float)) for v in xy)):
            raise s.fail(f"'at' must be [x, y] in m, got {xy!r}", "at")
        plane = s.integer("plane", 1) if s.has("plane") else 1
        centre = (float(xy[0]), float(xy[1]), (plane - 1) * spacing)
        if max(abs(centre[0]), abs(centre[1])) > 10.0:
            raise s.fail(f"'at' {xy!r} m is implausible for a timing train; was it given in "
                         f"mm?", "at")
    elif way == "mesh_with":
        if s.has("plane"):
            raise s.fail("'plane' goes with shaft = ...; a meshing gear is in its partner's "
                         "plane", "plane")
        angle = math.radians(s.number("angle", "deg"))
        probe = GearSpec(s.data["name"], line=None, mass=0.0, inertia=0.0, mass_source="",
                         centre=(0.0, 0.0, 0.0), **data)
        for key in ("module", "pressure_angle", "helix_angle"):
            if abs(getattr(probe, key) - getattr(other, key)) > 1e-12 * max(1.0, abs(getattr(other, key))):
                raise s.fail(f"{key} {getattr(probe, key):g} differs from that of '{other.name}' "
                             f"({getattr(other, key):g}): meshing gears need the same {key}",
                             key)
        a = pair_of(other, probe).operating_center_distance
        # exact on the axes: cos(pi/2) is 6e-17, not 0, and would show as a stray offset
        c, si = (0.0 if abs(v) < 1e-15 else v for v in (math.cos(angle), math.sin(angle)))
        centre = (other.centre[0] + a * c, other.centre[1] + a * si, other.centre[2])
    else:
        if s.has("angle"):
            raise s.fail("'angle' goes with mesh_with = ...", "angle")
        plane = s.integer("plane", 1)
        centre = (other.centre[0], other.centre[1], (plane - 1) * spacing)
        if abs(centre[2] - other.centre[2]) < 1e-12:
            raise s.fail(f"plane {plane} is the plane of '{other.name}' itself; a compound gear "
                         f"needs another plane", "plane")
    mass_given = s.has("mass")
    mass, inertia = blank(data["module"], data["teeth"], data["helix_angle"],
                          data["face_width"], data["bore"])
    if data["bore"] >= data["module"] * data["teeth"] - 2.5 * data["module"]:
        raise s.fail(f"bore {data['bore']:g} m reaches the tooth roots (root diameter about "
                     f"{data['module'] * (data['teeth'] - 2.5):g} m)", "bore")
    source = f"solid steel blank ({STEEL_DENSITY:g} kg/m^3, bore {data['bore']:g} m)"
    if mass_given:
        mass = s.number("mass", "kg", minimum=0.0, strictly=True)
        source = "given"
    if s.has("inertia"):
        if s.has("added_inertia"):
            raise s.fail("give inertia or added_inertia, not both", "added_inertia")
        inertia = s.number("inertia", "kg m^2", minimum=0.0, strictly=True)
        source += ", inertia given"
    added = s.number("added_inertia", "kg m^2", 0.0, minimum=0.0)
    if added:
        source += f", + {added:g} kg m^2 on the shaft"
    bearings = s.data.get("bearings", True)
    if not isinstance(bearings, bool):
        raise s.fail(f"'bearings' must be true or false, got {bearings!r}", "bearings")
    compound = way == "shaft"
    for key in ("bearing_stiffness", "bearing_damping"):
        if compound and s.has(key):
            raise s.fail(f"'{key}': a compound gear sits on its shaft's bearings", key)
    stiff = damp = 0.0
    if bearings and not compound and not s.has("journal"):
        stiff = s.number("bearing_stiffness", "N/m", minimum=0.0, strictly=True,
                         fallback=defaults)
        damp = s.number("bearing_damping", "N s/m", 0.0, minimum=0.0, fallback=defaults)
    if not compound and (s.has("shaft_stiffness") or s.has("shaft_damping")):
        raise s.fail("'shaft_stiffness' goes with shaft = ...",
                     "shaft_stiffness" if s.has("shaft_stiffness") else "shaft_damping")
    shaft_k = (_tube_stiffness(s, compound) if s.has("shaft_tube")
               else s.number("shaft_stiffness", "N m/rad", minimum=0.0, strictly=True)
               if s.has("shaft_stiffness") else None)
    note = s.data.get("note", "")
    absorber = _absorber(s, data, inertia + added, compound and shaft_k is None) \
        if s.has("absorber") else None
    return GearSpec(s.data["name"], mass=mass, inertia=inertia + added, mass_source=source,
                    centre=centre, line=s.line(), shaft_of=other.name if compound else None,
                    shaft_stiffness=shaft_k,
                    shaft_damping=s.number("shaft_damping", "N m s/rad", 0.0, minimum=0.0),
                    bearings=bearings and not compound, bearing_stiffness=stiff,
                    bearing_damping=damp, note=str(note), absorber=absorber, **data)


def _absorber(s: Section, data: dict, gear_inertia: float, rigid_compound: bool) -> Absorber:
    """``absorber = { count, mass, pivot_radius, length[, inertia, damping] }`` of a gear."""
    if not isinstance(s.data["absorber"], dict):
        raise s.fail("'absorber' must be a table { count = N, mass = kg, pivot_radius = m, "
                     "length = m }", "absorber")
    if rigid_compound:
        raise s.fail("absorber: a compound gear on a rigid shaft has no joint of its own; put "
                     "the absorber on the gear whose shaft carries it", "absorber")
    a = InlineTable(s, "absorber")
    a.check_keys(ABSORBER_KEYS)
    count = a.integer("count", 1)
    if count > MAX_COUNT:
        raise a.fail(f"'count' must be <= {MAX_COUNT}, got {count}", "count")
    radius = a.number("pivot_radius", "m", minimum=0.0, strictly=True)
    length = a.number("length", "m", minimum=0.0, strictly=True)
    for key, value in (("pivot_radius", radius), ("length", length)):
        if value > 1.0:
            raise a.fail(f"'{key}' {value:g} m is implausible; was it given in mm?", key)
    root = 0.5 * data["module"] * (data["teeth"] / math.cos(math.radians(data["helix_angle"]))
                                   - 2.5)
    if radius + length >= root:
        raise a.fail(f"the pendulum masses at pivot_radius + length = "
                     f"{(radius + length) * 1e3:.6g} mm reach the gear's root circle "
                     f"({root * 1e3:.6g} mm)", "length")
    return Absorber(s.data["name"], count, a.number("mass", "kg", minimum=0.0, strictly=True),
                    radius, length, a.number("inertia", "kg m^2", 0.0, minimum=0.0),
                    a.number("damping", "N m s/rad", 0.0, minimum=0.0), gear_inertia)


def _meshes(doc: SpecDocument, by_name, gears: dict[str, GearSpec], defaults: Section
            ) -> list[MeshSpec]:
    pairs: dict[frozenset, dict] = {}
    for gname, s in by_name.items():
        if s.has("mesh_with"):
            other = s.data["mesh_with"]
            pairs[frozenset((other, gname))] = dict(a=other, b=gname, section=s, override=None)
    for m in doc.many("mesh"):
        m.check_keys(MESH_KEYS)
        ends = m.data.get("gears")
        if (not isinstance(ends, list) or len(ends) != 2
                or not all(isinstance(e, str) for e in ends)):
            raise m.fail(f"'gears' must be [\"A\", \"B\"], got {ends!r}", "gears")
        for e in ends:
            if e not in gears:
                raise m.fail(f"gears: no gear named '{e}'{did_you_mean(e, gears)}", "gears")
        if ends[0] == ends[1]:
            raise m.fail("a gear cannot mesh with itself", "gears")
        key = frozenset(ends)
        entry = pairs.get(key)
        if entry is not None and entry["override"] is not None:
            raise m.fail(f"a second [[mesh]] for {ends[0]} and {ends[1]}", "gears")
        if entry is None:
            pairs[key] = dict(a=ends[0], b=ends[1], section=m, override=m)
        else:
            entry["override"] = m
    out, names = [], set()
    for entry in pairs.values():
        a, b = gears[entry["a"]], gears[entry["b"]]
        m = entry["override"]
        where = m or entry["section"]
        if abs(a.centre[2] - b.centre[2]) > 1e-9:
            raise where.fail(f"gears '{a.name}' and '{b.name}' are in different planes "
                             f"(z {a.centre[2]:g} and {b.centre[2]:g} m)",
                             "gears" if m else "mesh_with")
        mesh_name = (m.data.get("name") if m is not None and "name" in m.data
                     else f"{a.name}_{b.name}")
        if mesh_name in names:
            raise where.fail(f"duplicate mesh name '{mesh_name}'", "name")
        names.add(mesh_name)
        src = m if m is not None else Section(doc, "mesh", None, {}, None, {})

        def value(key, unit, **bounds):
            if m is not None and m.has(key):
                return m.number(key, unit, **bounds)
            return src.number(key, unit, None, fallback=defaults, **bounds) \
                if defaults.has(key) else None

        if (m.data if m is not None and m.has("backlash") else defaults.data).get(
                "backlash") == ISO_BACKLASH:
            backlash = backlash_iso_tr_10064(pair_of(a, b).operating_center_distance,
                                             a.module)
        else:
            backlash = value("backlash", "m", minimum=0.0)
        if backlash is None:
            raise where.fail(f"mesh {a.name}-{b.name} needs 'backlash' (here or in [defaults])")
        if backlash >= 5e-3:
            raise (m or defaults).fail(f"backlash {backlash:g} m is implausible; was it given "
                                       f"in mm or um?", "backlash")
        stiffness = None
        if m is not None and m.has("stiffness") and m.data["stiffness"] != "iso6336":
            stiffness = m.number("stiffness", "N/m", minimum=0.0, strictly=True)
        damping = (m.number("damping", "N s/m", minimum=0.0)
                   if m is not None and m.has("damping") else None)
        ratio = None if damping is not None else value("damping_ratio", "", minimum=0.0)
        if m is not None and m.has("damping") and m.has("damping_ratio"):
            raise m.fail("give damping or damping_ratio, not both", "damping_ratio")
        if damping is None and ratio is None:
            raise where.fail(f"mesh {a.name}-{b.name} needs 'damping_ratio' or 'damping' "
                             "(here or in [defaults])")
        law = (m.data.get("law") if m is not None and "law" in m.data
               else defaults.data.get("law", "thesis"))
        if law not in LAWS:
            raise (m if m is not None and "law" in m.data else defaults).fail(
                f"'law' must be one of {', '.join(LAWS)}, got {law!r}", "law")
        out.append(MeshSpec(mesh_name, a.name, b.name, backlash, stiffness, damping, ratio,
                            law, where.line("gears" if m else "mesh_with"),
                            pair_of(a, b).operating_center_distance))
    return out


def _drive(doc: SpecDocument, by_name) -> DriveSpec | None:
    d = doc.single("drive")
    if d is None:
        return None
    d.check_keys(DRIVE_KEYS)
    gear = d.text("gear")
    if gear not in by_name:
        raise d.fail(f"gear: no gear named '{gear}'{did_you_mean(gear, by_name)}", "gear")
    rpm = d.number("speed_rpm", "rpm")
    if rpm == 0:
        raise d.fail("'speed_rpm' must not be 0", "speed_rpm")
    if d.has("file") and d.has("harmonics"):
        raise d.fail("give file or harmonics, not both", "harmonics")
    harmonics = tuple(d.rows("harmonics", 3, "order, amplitude_rad_s, phase_deg")) \
        if d.has("harmonics") else ()
    for order, _, _ in harmonics:
        if not order > 0:
            raise d.fail(f"harmonics: order must be > 0, got {order:g}", "harmonics")
    return DriveSpec(gear, rpm, d.text("file") if d.has("file") else None,
                     d.number("scale", "", 1.0), harmonics, d.line())


def _speeds(gears, meshes, drive, by_name
            ) -> tuple[dict[str, float], dict[str, tuple[str, str]]]:
    """Nominal speeds from the tooth ratios, out from the drive gear (rad/s), and how the
    search first reached each gear: ("mesh", mesh name) or ("shaft", gear)."""
    if drive is None:
        return {}, {}
    links: dict[str, list[tuple[str, float, tuple[str, str]]]] = {n: [] for n in gears}
    for m in meshes:
        za, zb = gears[m.gear_a].teeth, gears[m.gear_b].teeth
        links[m.gear_a].append((m.gear_b, -za / zb, ("mesh", m.name)))
        links[m.gear_b].append((m.gear_a, -zb / za, ("mesh", m.name)))
    for g in gears.values():
        if g.shaft_of:
            links[g.name].append((g.shaft_of, 1.0, ("shaft", g.name)))
            links[g.shaft_of].append((g.name, 1.0, ("shaft", g.shaft_of)))
    speed = {drive.gear: drive.speed_rpm * 2 * math.pi / 60}
    reached_by: dict[str, tuple[str, str]] = {}
    queue = deque([drive.gear])
    while queue:
        here = queue.popleft()
        for other, ratio, link in links[here]:
            value = speed[here] * ratio
            if other not in speed:
                speed[other] = value
                reached_by[other] = link
                queue.append(other)
            elif abs(speed[other] - value) > 1e-9 * abs(value):
                s = by_name[other]
                raise s.fail(f"the meshes give this gear two speeds ({speed[other]:.6g} and "
                             f"{value:.6g} rad/s): a loop of meshes whose tooth ratios do not "
                             f"close")
    for n in gears:
        if n not in speed:
            raise by_name[n].fail(f"is not connected to the drive gear '{drive.gear}' by "
                                  f"meshes or shafts")
    return speed, reached_by


def _loads(doc: SpecDocument, gears: dict[str, GearSpec], drive) -> list[LoadSpec]:
    out, names = [], set()
    for s in doc.many("load"):
        s.check_keys(LOAD_KEYS)
        lname = s.text("name")
        if lname in names:
            raise s.fail("duplicate load name", "name")
        names.add(lname)
        gear = s.text("gear")
        if gear not in gears:
            raise s.fail(f"gear: no gear named '{gear}'{did_you_mean(gear, gears)}", "gear")
        given = [k for k in ("torque", "file", "mean") if s.has(k)]
        if s.has("harmonics") and "mean" not in given:
            given.append("mean")
        if len(given) != 1:
            raise s.fail("give exactly one of torque = N m, file = \"TABLE\" or mean = N m "
                         "with harmonics", given[1] if len(given) > 1 else None)
        kind = {"torque": "constant", "file": "table", "mean": "harmonic"}[given[0]]
        carrier = gears[gear]
        if carrier.shaft_of and carrier.shaft_stiffness is not None:
            raise s.fail(f"gear '{gear}' sits on a compliant shaft (shaft_stiffness): put the "
                         f"load on the gear '{carrier.shaft_of}' that carries it", "gear")
        speed = carrier.speed
        if speed == 0:
            raise s.fail("needs a [drive]: a drawn torque's sign follows the gear's sense "
                         "of rotation")
        for key in ("scale", "phase"):
            if s.has(key) and kind == "constant":
                raise s.fail(f"'{key}' goes with file = or mean =", key)
        harmonics = tuple(s.rows("harmonics", 3, "order, amplitude_Nm, phase_deg")) \
            if s.has("harmonics") else ()
        out.append(LoadSpec(
            lname, gear, kind,
            s.number("torque", "N m") if kind == "constant"
            else s.number("mean", "N m", 0.0) if kind == "harmonic" else 0.0,
            s.text("file") if kind == "table" else None,
            s.number("scale", "", 1.0), s.number("phase", "deg", 0.0), harmonics,
            -math.copysign(1.0, speed), s.line(), str(s.data.get("note", ""))))
    return out


def _tube_stiffness(s: Section, compound: bool) -> float:
    """``shaft_tube = [outer, inner, length]`` (m): a steel hub G pi (D^4 - d^4) / 32 / L."""
    tube = s.data["shaft_tube"]
    if not compound:
        raise s.fail("'shaft_tube' goes with shaft = ...", "shaft_tube")
    if s.has("shaft_stiffness"):
        raise s.fail("give shaft_stiffness or shaft_tube, not both", "shaft_tube")
    if (not isinstance(tube, list) or len(tube) != 3
            or any(isinstance(v, bool) or not isinstance(v, (int, float)) for v in tube)
            or not tube[0] > tube[1] >= 0 or not tube[2] > 0):
        raise s.fail(f"'shaft_tube' must be [outer, inner, length] in m with outer > inner "
                     f">= 0 and length > 0, got {tube!r}", "shaft_tube")
    return tube_torsional_stiffness(STEEL_SHEAR_MODULUS, *(float(v) for v in tube))


def _ratio_damping(gears: dict[str, GearSpec], by_name) -> dict[str, GearSpec]:
    """Damping given as a ratio: a bearing's c = 2 zeta sqrt(k m), m the mass on it (the
    gear and the gears on its shaft); a compound gear's shaft c = 2 zeta sqrt(k J_eff),
    1/J_eff = 1/J_carrier + 1/J."""
    out = dict(gears)
    for gname, s in by_name.items():
        g = gears[gname]
        if s.has("bearing_damping_ratio"):
            if s.has("bearing_damping"):
                raise s.fail("give bearing_damping or bearing_damping_ratio, not both",
                             "bearing_damping_ratio")
            if not g.bearings:
                raise s.fail("'bearing_damping_ratio': this gear has no bearings of its own",
                             "bearing_damping_ratio")
            zeta = s.number("bearing_damping_ratio", "", minimum=0.0)
            mass = g.mass + sum(r.mass for r in gears.values() if r.shaft_of == gname)
            out[gname] = _with(out[gname], bearing_damping=2 * zeta * math.sqrt(
                g.bearing_stiffness * mass))
        if s.has("shaft_damping_ratio"):
            if g.shaft_stiffness is None:
                raise s.fail("'shaft_damping_ratio' needs a compliant shaft (shaft_stiffness "
                             "or shaft_tube)", "shaft_damping_ratio")
            if s.has("shaft_damping"):
                raise s.fail("give shaft_damping or shaft_damping_ratio, not both",
                             "shaft_damping_ratio")
            zeta = s.number("shaft_damping_ratio", "", minimum=0.0)
            j_eff = 1.0 / (1.0 / gears[g.shaft_of].inertia + 1.0 / g.inertia)
            out[gname] = _with(out[gname], shaft_damping=2 * zeta * math.sqrt(
                g.shaft_stiffness * j_eff))
    return out
