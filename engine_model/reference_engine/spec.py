"""The open reference engine's frozen parameter set: every number, with its source.

The gear train, camshaft and valvetrain are read from their train specification,
urdf/timing_train_i6.toml (the source of urdf/timing_train_i6.urdf; ``engine_model.spec``
checks it); what only the table generators need (the crank train, the FIP, the coolant pump)
is here.

An inline-six of 12.7 l (bore 130 mm, stroke 160 mm), four-stroke, firing order 1-5-3-6-2-4,
with a rear timing gear train of ten spur gears in two planes (the kind of engine of the
thesis, ch. 4; its data are proprietary, so every number here is our own and derived below
or in docs/timing-train.md, which has the table of all values and their sources).

    plane 1 (z = 0):     crank (45) - idler 1a (60) - FIP (30)
                         crank (45) - air compressor (36)
                         idler 1a (60) - coolant pump (32)
    plane 2 (z = 40 mm): idler 1b (40, on idler 1's hub) - idler 2 (50) - idler 3 (48) - cam (60)
                         idler 2 (50) - power-steering pump (24)

    speed ratios (x crank): idler 1 0.75, FIP 1.5, compressor 1.25, coolant 1.40625,
                            idler 2 0.6, idler 3 0.625, cam 0.5 exactly, steering 1.25

The camshaft (three torsional segments) carries 12 valve groups (intake and exhaust of six
cylinders), each a rocker (roller follower and rocker arm reduced to the valve side) and a
valve group (bridge, two valves, a third of the springs) on a chain of prismatic joints.
"""
from __future__ import annotations

import tomllib
from dataclasses import dataclass
from pathlib import Path

from .crank_train import CrankTrain
from .fip_pump import Pump
from .valvetrain import Lobe, ValveGroup

SOURCE = Path(__file__).resolve().parents[2] / "urdf" / "timing_train_i6.toml"
_SPEC = tomllib.loads(SOURCE.read_text())
_GEARS = {g["name"]: g for g in _SPEC["gear"]}
_VT = _SPEC["valvetrain"]
_VALVES = {v["kind"]: v for v in _SPEC["valve"]}
_LOADS = {load["name"]: load for load in _SPEC["load"]}

NS = "urn:engine-model:gear-train:1"
SPEEDS = tuple(range(600, 2001, 100))     # rpm, the speeds the tables are written for
REFERENCE_RPM = _SPEC["drive"]["speed_rpm"]   # the drive speed written in the file

STEEL_DENSITY = 7850.0          # kg/m^3
SHEAR_MODULUS = _SPEC["camshaft"]["shear_modulus"]   # Pa, steel

# =====================================================================================
# Valve timing and cam lobes (cam angle = crank angle / 2); the profile: valvetrain.Lobe
# =====================================================================================
ROCKER_RATIO = _VT["rocker_ratio"]
RAMP = {k: _VT[k] for k in ("ramp_height", "ramp_deg", "ramp_accel_deg")}


def _lobe(v: dict) -> Lobe:
    return Lobe(valve_lift=v["valve_lift"], centre_deg=v["lobe_centre"],
                duration_deg=v["duration"], **RAMP)


INTAKE = _lobe(_VALVES["in"])
EXHAUST = _lobe(_VALVES["ex"])
# 0.5 mm valve lift defines the gas-exchange timing the crank-train model uses
EVO = EXHAUST.opening_at(0.5e-3, "opening")            # deg after firing TDC
IVC = INTAKE.opening_at(0.5e-3, "closing") - 720.0     # negative: before firing TDC

# =====================================================================================
# The crank train (crank_train.py): full load, rigid crank + flywheel
# =====================================================================================
ENGINE = CrankTrain(
    bore=0.130, stroke=0.160, rod_length=0.255, compression_ratio=17.0,
    oscillating_mass=5.7,            # piston 3.6 + pin 0.9 + rings 0.1 + 1/3 of a 3.3 kg rod
    rotating_inertia=3.6,            # flywheel 2.9 + crankshaft 0.45 + rods 0.1 + damper 0.15
    gamma=1.33, wiebe_a=6.9, wiebe_m=0.8,
    ivc_deg=IVC, evo_deg=EVO, blowdown_deg=18.0, overlap_deg=(345.0, 375.0),
    crankcase_pressure=1.0e5,
    map_rpm=(600, 800, 1000, 1200, 1400, 1600, 1800, 2000),
    brake_torque=(1300, 2000, 2500, 2500, 2500, 2250, 2000, 1700),
    boost_pressure=tuple(b * 1e5 for b in (1.3, 1.8, 2.5, 2.9, 3.1, 3.1, 3.0, 2.9)),
    back_pressure=tuple(b * 1e5 for b in (1.2, 1.6, 2.2, 2.6, 2.8, 2.9, 2.9, 2.9)),
    soc_deg=(-2, -2.5, -3, -3.5, -4, -4.5, -5, -5.5),
    burn_deg=(50, 52, 55, 58, 61, 64, 67, 70),
    fmep_coefficients=(0.5e5, 0.05e5, 0.01e5),
)

# =====================================================================================
# The FIP (fip_pump.py): two radial plungers on a two-lobe cam, 4 strokes/rev
# =====================================================================================
FIP_TEETH = _GEARS["fip"]["teeth"]
CRANK_TEETH = _GEARS["crank"]["teeth"]
FIP_RATIO = CRANK_TEETH / FIP_TEETH      # 1.5: 12 pump strokes per engine cycle, 2 per firing
PUMP = Pump(
    plunger_diameter=13.0e-3, stroke=9.0e-3, dead_volume=550e-9,
    bulk_modulus=1.5e9, bulk_modulus_slope=5.0, feed_pressure=5e5,
    spring_preload=250.0, spring_rate=30e3, tappet_mass=0.15, drag_torque=1.5,
    smoothing_deg=0.6,
    map_rpm=(600, 800, 1000, 1200, 2000),
    rail_pressure=tuple(p * 1e5 for p in (1400, 1800, 2100, 2200, 2200)),
    injector_leakage=(0.35, 0.30, 0.27, 0.25, 0.25),
)
BSFC = 195.0 / 3.6e9             # kg/J (195 g/kWh at full load)
FUEL_DENSITY = 835.0             # kg/m^3

# =====================================================================================
# Gears: spur, no profile shift; blanks of steel (the spec's [defaults] and [[gear]])
# =====================================================================================
MODULE = _SPEC["defaults"]["module"]
PRESSURE_ANGLE = _SPEC["defaults"]["pressure_angle"]
PLANE_Z = {1: 0.0, 2: _SPEC["defaults"]["plane_spacing"]}   # m, planes along the crank axis


@dataclass(frozen=True)
class GearSpec:
    name: str                 # the link is f"{name}_gear"
    plane: int
    teeth: int
    face_width: float         # m
    bore: float               # m
    accessory_inertia: float  # kg m^2 about the axis, added to the blank's
    accessory: str            # what it is
    profile_shift: float = 0.0   # x, the profile shift coefficient


def _plane(g: dict) -> int:
    """A meshing gear is in its partner's plane; the others say theirs (default 1)."""
    return _plane(_GEARS[g["mesh_with"]]) if "mesh_with" in g else g.get("plane", 1)


GEARS = {g["name"]: GearSpec(g["name"], _plane(g), g["teeth"], g["face_width"], g["bore"],
                             g.get("added_inertia", 0.0), g["note"])
         for g in _SPEC["gear"]}

# The layout: each gear after the first is placed at the operating centre distance of its
# pair (no profile shift: the standard a = m (z1 + z2) / 2) from the gear it meshes with,
# at the given direction (deg from +x, seen from +z, the rear).
# (mesh name, gear a, gear b, direction of b from a), in the order of the spec's [[mesh]]
LAYOUT = tuple((m["name"], a, b, _GEARS[b]["angle"])
               for m in _SPEC["mesh"] for a, b in [m["gears"]])
COMPOUND = {n: g["shaft"] for n, g in _GEARS.items() if "shaft" in g}   # rider: host
_RIDER = _GEARS[next(iter(COMPOUND))]
IDLER1_HUB = dict(zip(("outer", "inner", "length"), _RIDER["shaft_tube"]))   # m

MESH_DAMPING_RATIO = _SPEC["defaults"]["damping_ratio"]   # of the mesh's effective mass

# Bearings: linearised stiffness (N/m) per direction and damping ratio of the gear's mass
BEARING_KINDS = {
    "crank": "rear main bearing + flywheel flange",
    "idler1a": "hydrodynamic journal bearing on a stub shaft",
    "fip": "pump shaft ball bearings",
    "compressor": "compressor crank main bearings",
    "coolant": "pump shaft ball bearings",
    "idler2": "hydrodynamic journal bearing",
    "idler3": "hydrodynamic journal bearing",
    "cam": "camshaft rear bearing",
    "steering": "pump shaft ball bearings",
}
BEARINGS = {n: (g["bearing_stiffness"], g["bearing_damping_ratio"], BEARING_KINDS.get(n, ""))
            for n, g in _GEARS.items() if n not in COMPOUND}

# =====================================================================================
# Camshaft: torsional segments (cylinders 5-6 next to the gear, 3-4, 1-2): [camshaft]
# =====================================================================================
_CAM = _SPEC["camshaft"]
CYLINDER_PITCH = _VT["cylinder_pitch"]     # m
CAMSHAFT_DIAMETER = _CAM["diameter"]       # m, between the lobes
CAMSHAFT_MASS = _CAM["mass"]               # kg
CAMSHAFT_INERTIA = _CAM["inertia"]         # kg m^2
CAMSHAFT_SEGMENTS = tuple((s["name"], tuple(s["cylinders"]), s["length"])
                          for s in _CAM["segments"])   # name, cylinders, length from previous
CAMSHAFT_DAMPING_RATIO = _CAM["damping_ratio"]
CAMSHAFT_FRICTION = _CAM["friction"]       # N m drawn, spread over the segments
HUB_DAMPING_RATIO = _RIDER["shaft_damping_ratio"]   # idler 1's hub

# =====================================================================================
# Valvetrain: per valve group (two valves under a bridge, one roller rocker arm)
# =====================================================================================
COMMON = dict(rocker_ratio=ROCKER_RATIO,
              **{k: _VT[k] for k in ("bridge_mass", "spring_mass", "spring_preload",
                                     "spring_rate", "rocker_inertia", "rocker_valve_arm",
                                     "cam_contact_stiffness", "link_stiffness",
                                     "seat_stiffness", "adjuster_force", "stem_damping")})
VALVES = {kind: ValveGroup(kind, lobe, valve_mass=_VALVES[kind]["valve_mass"],
                           valve_head=_VALVES[kind]["valve_head"], **COMMON)
          for kind, lobe in (("in", INTAKE), ("ex", EXHAUST))}
LIFT_TABLES = {kind: v["lift_table"] for kind, v in _VALVES.items()}   # from urdf/
GAS_TABLE = _VALVES["ex"]["gas_table"]
ALL_GROUPS = tuple((cyl, kind) for cyl in range(1, 7) for kind in ("in", "ex"))
# The exhaust gas force acts while the valves open from this many crank deg before the lobe
# leaves the base circle (a smooth ramp while the valves are still seated)
GAS_RAMP_DEG = _VT["gas_ramp_deg"]

# =====================================================================================
# Accessory loads
# =====================================================================================
# Air compressor and power-steering pump: the spec's [[load]] mean and harmonics
COMPRESSOR = dict(mean=_LOADS["compressor"]["mean"],
                  harmonics=tuple(tuple(h) for h in _LOADS["compressor"]["harmonics"]))
STEERING = dict(mean=_LOADS["steering"]["mean"],
                harmonics=tuple(tuple(h) for h in _LOADS["steering"]["harmonics"]))
# FIP and coolant pump: tables (from urdf/, {rpm} for the speed); the crank speed likewise
LOAD_TABLES = {name: load["file"] for name, load in _LOADS.items() if "file" in load}
DRIVE_TABLE = _SPEC["drive"]["file"]
# Coolant pump, centrifugal: T = T_ref (n / n_ref)^2, 12 N m at 2000 rpm engine speed, with a
# 7-blade ripple of 3 % of the mean.
COOLANT = dict(torque_at_2000=12.0, blades=7, ripple=0.03)
