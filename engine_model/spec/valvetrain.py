"""The camshaft and valvetrain of a train spec: ``[camshaft]``, ``[valvetrain]``, ``[[valve]]``.

``[camshaft]`` is a shaft driven by one gear, in torsional segments from the gear outwards,
each carrying the lobes of some cylinders; ``[valvetrain]`` the data every valve group shares
(rocker, springs, stiffnesses), ``[[valve]]`` one kind of valve (its lobe, masses and the lift
table its cam contacts read), any shared key overridden per kind. Every cylinder a segment
carries gets one valve group of each kind. The physics of a group (masses, reduced
stiffnesses, statics) is ``valves``'s. Keys:
docs/train-spec.md, "Camshaft and valvetrain".
"""
from __future__ import annotations

from dataclasses import dataclass

from .design import tube_torsional_stiffness
from .document import Section, SpecDocument, did_you_mean
from .train import TrainSpec
from .valves import Lobe, ValveGroup

CAMSHAFT_KEYS = ("gear", "diameter", "shear_modulus", "mass", "inertia", "damping_ratio",
                 "friction", "segments", "note")
SEGMENT_KEYS = ("name", "length", "cylinders")
# shared by every valve kind ([valvetrain]), each may be overridden in a [[valve]]
GROUP_KEYS = ("rocker_ratio", "ramp_height", "ramp_deg", "ramp_accel_deg", "bridge_mass",
              "spring_mass", "spring_preload", "spring_rate", "rocker_inertia",
              "rocker_valve_arm", "cam_contact_stiffness", "link_stiffness", "seat_stiffness",
              "adjuster_force", "stem_damping")
VALVETRAIN_KEYS = GROUP_KEYS + ("firing_order", "cylinder_pitch", "gas_ramp_deg", "note")
VALVE_KEYS = GROUP_KEYS + ("kind", "valve_lift", "lobe_centre", "duration", "valve_mass",
                           "valve_head", "lift_table", "gas_table", "note")
UNITS = dict(rocker_ratio="", ramp_height="m", ramp_deg="deg", ramp_accel_deg="deg",
             bridge_mass="kg", spring_mass="kg", spring_preload="N", spring_rate="N/m",
             rocker_inertia="kg m^2", rocker_valve_arm="m", cam_contact_stiffness="N/m",
             link_stiffness="N/m", seat_stiffness="N/m", adjuster_force="N",
             stem_damping="N s/m")
CAN_BE_ZERO = ("ramp_height", "spring_mass", "adjuster_force", "stem_damping")


@dataclass(frozen=True)
class SegmentSpec:
    name: str
    length: float                  # m from the previous station (the gear, then a segment)
    cylinders: tuple[int, ...]
    stiffness: float               # N m/rad: G pi d^4 / (32 L)


@dataclass(frozen=True)
class CamshaftSpec:
    gear: str
    diameter: float
    mass: float                    # kg, the whole shaft
    inertia: float                 # kg m^2, the whole shaft (equal shares per segment)
    damping_ratio: float
    friction: float                # N m drawn, spread equally over the segments
    segments: tuple[SegmentSpec, ...]


@dataclass(frozen=True)
class ValvetrainSpec:
    firing_angle: dict             # cylinder -> crank deg of its firing TDC (the first at 0)
    cylinder_pitch: float          # m
    gas_ramp_deg: float            # crank deg
    groups: dict                   # kind -> ValveGroup
    lift_tables: dict              # kind -> table path (relative to the spec)
    gas_tables: dict               # kind -> table path with {rpm}, for the kinds that have one


def read_valvetrain(doc: SpecDocument, train: TrainSpec
                    ) -> tuple[CamshaftSpec | None, ValvetrainSpec | None]:
    """The checked camshaft and valvetrain of ``doc`` (None where the spec has none)."""
    cam = doc.single("camshaft")
    vt = doc.single("valvetrain")
    valves = doc.many("valve")
    if cam is None:
        if vt is not None or valves:
            where = vt if vt is not None else valves[0]
            raise where.fail("valve groups need a [camshaft] to carry their lobes")
        return None, None
    camshaft = _camshaft(cam, train)
    if vt is None:
        if valves:
            raise valves[0].fail("[[valve]] needs a [valvetrain] table")
        return camshaft, None
    if not valves:
        raise vt.fail("needs at least one [[valve]] kind")
    return camshaft, _valvetrain(vt, valves, camshaft)


def _camshaft(s: Section, train: TrainSpec) -> CamshaftSpec:
    s.check_keys(CAMSHAFT_KEYS)
    gear = s.text("gear")
    names = [g.name for g in train.gears]
    if gear not in names:
        raise s.fail(f"gear: no gear named '{gear}'{did_you_mean(gear, names)}", "gear")
    diameter = s.number("diameter", "m", minimum=0.0, strictly=True)
    if diameter > 1.0:
        raise s.fail(f"diameter {diameter:g} m is implausible; was it given in mm?", "diameter")
    shear = s.number("shear_modulus", "Pa", minimum=0.0, strictly=True)
    rows = s.data.get("segments")
    if not isinstance(rows, list) or not rows or not all(isinstance(r, dict) for r in rows):
        raise s.fail(f"'segments' must be a list of {{ name, length, cylinders }} tables, got "
                     f"{rows!r}", "segments")
    segments, seen, carried = [], set(), set()
    for i, row in enumerate(rows):
        seg = Section(s.doc, "camshaft segment", i, row, s.line("segments"), {})
        seg.check_keys(SEGMENT_KEYS)
        name = seg.text("name")
        if name in seen or name in names:
            raise seg.fail("name already used by a segment or a gear")
        seen.add(name)
        length = seg.number("length", "m", minimum=0.0, strictly=True)
        cylinders = row.get("cylinders")
        if (not isinstance(cylinders, list) or not cylinders
                or any(isinstance(c, bool) or not isinstance(c, int) or c < 1
                       for c in cylinders)):
            raise seg.fail(f"'cylinders' must be a list of cylinder numbers >= 1, got "
                           f"{cylinders!r}")
        twice = carried.intersection(cylinders)
        if twice:
            raise seg.fail(f"cylinder {min(twice)} is already carried by another segment")
        carried.update(cylinders)
        segments.append(SegmentSpec(name, length, tuple(cylinders),
                                    tube_torsional_stiffness(shear, diameter, 0.0, length)))
    return CamshaftSpec(gear, diameter, s.number("mass", "kg", minimum=0.0, strictly=True),
                        s.number("inertia", "kg m^2", minimum=0.0, strictly=True),
                        s.number("damping_ratio", "", minimum=0.0),
                        s.number("friction", "N m", 0.0), tuple(segments))


def _valvetrain(vt: Section, valves: list[Section], camshaft: CamshaftSpec) -> ValvetrainSpec:
    vt.check_keys(VALVETRAIN_KEYS)
    order = vt.data.get("firing_order")
    carried = sorted(c for seg in camshaft.segments for c in seg.cylinders)
    if (not isinstance(order, list)
            or any(isinstance(c, bool) or not isinstance(c, int) for c in order)
            or sorted(order) != carried):
        raise vt.fail(f"'firing_order' must list each cylinder the camshaft carries "
                      f"({', '.join(map(str, carried))}) once, got {order!r}", "firing_order")
    if order[0] != 1 and 1 in order:
        raise vt.fail("'firing_order' starts with cylinder 1 (crank angle 0 is its firing "
                      "TDC)", "firing_order")
    firing = {c: 720.0 / len(order) * k for k, c in enumerate(order)}
    groups, lifts, gas = {}, {}, {}
    for v in valves:
        v.check_keys(VALVE_KEYS)
        kind = v.text("kind")
        if kind in groups:
            raise v.fail(f"a second [[valve]] of kind '{kind}'", "kind")
        for k in GROUP_KEYS:
            if not v.has(k) and not vt.has(k):
                raise v.fail(f"needs '{k}' (here or in [valvetrain])")
        shared = {k: v.number(k, UNITS[k], minimum=0.0, strictly=k not in CAN_BE_ZERO,
                              fallback=vt) for k in GROUP_KEYS}
        lift = v.number("valve_lift", "m", minimum=0.0, strictly=True)
        if lift > 0.05:
            raise v.fail(f"valve_lift {lift:g} m is implausible; was it given in mm?",
                         "valve_lift")
        if shared["ramp_height"] >= lift:
            raise (v if v.has("ramp_height") else vt).fail(
                f"'ramp_height' {shared['ramp_height']:g} m must be below the valve lift "
                f"{lift:g} m", "ramp_height")
        duration = v.number("duration", "deg", minimum=0.0, strictly=True, maximum=720.0)
        if shared["ramp_deg"] >= duration / 4:
            raise (v if v.has("ramp_deg") else vt).fail(
                f"'ramp_deg' {shared['ramp_deg']:g} cam deg must be shorter than half the "
                f"event ({duration / 4:g} cam deg)", "ramp_deg")
        if shared["ramp_accel_deg"] >= shared["ramp_deg"]:
            raise (v if v.has("ramp_accel_deg") else vt).fail(
                f"'ramp_accel_deg' {shared['ramp_accel_deg']:g} deg must be shorter than "
                f"'ramp_deg' {shared['ramp_deg']:g} deg", "ramp_accel_deg")
        lobe = Lobe(valve_lift=lift, centre_deg=v.number("lobe_centre", "deg"),
                    duration_deg=duration, ramp_height=shared.pop("ramp_height"),
                    ramp_deg=shared.pop("ramp_deg"),
                    ramp_accel_deg=shared.pop("ramp_accel_deg"))
        groups[kind] = ValveGroup(kind, lobe,
                                  valve_mass=v.number("valve_mass", "kg", minimum=0.0,
                                                      strictly=True),
                                  valve_head=v.number("valve_head", "m", minimum=0.0,
                                                      strictly=True), **shared)
        lifts[kind] = v.text("lift_table")
        if v.has("gas_table"):
            gas[kind] = v.text("gas_table")
    return ValvetrainSpec(firing, vt.number("cylinder_pitch", "m", minimum=0.0, strictly=True),
                          vt.number("gas_ramp_deg", "deg", 0.0, minimum=0.0), groups, lifts,
                          gas)

