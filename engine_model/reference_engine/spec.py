"""The open reference engine's frozen parameter set: every number, with its source.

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

from dataclasses import dataclass

from .crank_train import CrankTrain
from .fip_pump import Pump
from .valvetrain import Lobe, ValveGroup

NS = "urn:engine-model:gear-train:1"
SPEEDS = tuple(range(600, 2001, 100))     # rpm, the speeds the tables are written for
REFERENCE_RPM = 1200            # the drive speed written in the file

STEEL_DENSITY = 7850.0          # kg/m^3
SHEAR_MODULUS = 80e9            # Pa, steel

# =====================================================================================
# Valve timing and cam lobes (cam angle = crank angle / 2); the profile: valvetrain.Lobe
# =====================================================================================
ROCKER_RATIO = 1.5              # valve lift / cam lift (rocker arms 48 / 32 mm)
RAMP = dict(ramp_height=0.20e-3,     # m at the valve
            ramp_deg=12.0,           # cam deg, ramp length (acceleration zone included)
            ramp_accel_deg=3.0)      # cam deg

INTAKE = Lobe(valve_lift=14.0e-3, centre_deg=470.0, duration_deg=300.0, **RAMP)
EXHAUST = Lobe(valve_lift=13.0e-3, centre_deg=250.0, duration_deg=310.0, **RAMP)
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
FIP_TEETH = 30
CRANK_TEETH = 45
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
# Gears: spur, 20 deg, module 3.5 mm, no profile shift; blanks of steel
# =====================================================================================
MODULE = 3.5e-3
PRESSURE_ANGLE = 20.0
PLANE_Z = {1: 0.0, 2: 0.040}            # m, gear planes along the crank axis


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


GEARS = {g.name: g for g in (
    GearSpec("crank", 1, CRANK_TEETH, 0.030, 0.110, 0.0, "crankshaft (prescribed speed)"),
    GearSpec("idler1a", 1, 60, 0.030, 0.050, 0.0, "compound idler 1, plane 1"),
    GearSpec("idler1b", 2, 40, 0.025, 0.050, 0.0, "compound idler 1, plane 2"),
    GearSpec("fip", 1, FIP_TEETH, 0.030, 0.025, 1.6e-3, "FIP shaft, two-lobe cam, coupling"),
    GearSpec("compressor", 1, 36, 0.025, 0.030, 6.0e-3, "air compressor crankshaft + rods"),
    GearSpec("coolant", 1, 32, 0.025, 0.025, 1.2e-3, "coolant pump shaft + impeller"),
    GearSpec("idler2", 2, 50, 0.025, 0.050, 0.0, "idler 2"),
    GearSpec("idler3", 2, 48, 0.025, 0.050, 0.0, "idler 3"),
    GearSpec("cam", 2, 60, 0.025, 0.060, 0.0, "camshaft gear (camshaft: own bodies)"),
    GearSpec("steering", 2, 24, 0.020, 0.020, 3.0e-4, "power-steering pump rotor + shaft"),
)}

# The layout: each gear after the first is placed at the operating centre distance of its
# pair (no profile shift: the standard a = m (z1 + z2) / 2) from the gear it meshes with,
# at the given direction (deg from +x, seen from +z, the rear).
# (mesh name, gear a, gear b, direction of b from a)
LAYOUT = (
    ("crank_idler1", "crank", "idler1a", 120.0),
    ("crank_compressor", "crank", "compressor", 10.0),
    ("idler1_fip", "idler1a", "fip", 200.0),
    ("idler1_coolant", "idler1a", "coolant", 60.0),
    ("idler1_idler2", "idler1b", "idler2", 70.0),
    ("idler2_idler3", "idler2", "idler3", 110.0),
    ("idler3_cam", "idler3", "cam", 60.0),
    ("idler2_steering", "idler2", "steering", -20.0),
)
COMPOUND = {"idler1b": "idler1a"}     # idler 1b sits on idler 1a's hub (same centre)
IDLER1_HUB = dict(outer=0.080, inner=0.050, length=0.040)   # m: the hub between 1a and 1b

MESH_DAMPING_RATIO = 0.10             # of the mesh's effective mass (thesis pair: 0.124)

# Bearings: linearised stiffness (N/m) per direction and damping ratio of the gear's mass
BEARINGS = {
    "crank": (1.0e9, 0.20, "rear main bearing + flywheel flange"),
    "idler1a": (3.0e8, 0.20, "hydrodynamic journal bearing on a stub shaft"),
    "fip": (1.5e8, 0.05, "pump shaft ball bearings"),
    "compressor": (1.5e8, 0.10, "compressor crank main bearings"),
    "coolant": (1.0e8, 0.05, "pump shaft ball bearings"),
    "idler2": (2.5e8, 0.20, "hydrodynamic journal bearing"),
    "idler3": (2.5e8, 0.20, "hydrodynamic journal bearing"),
    "cam": (3.0e8, 0.20, "camshaft rear bearing"),
    "steering": (8.0e7, 0.05, "pump shaft ball bearings"),
}

# =====================================================================================
# Camshaft: three torsional segments (cylinders 5-6 next to the gear, 3-4, 1-2)
# =====================================================================================
CYLINDER_PITCH = 0.160          # m
CAMSHAFT_DIAMETER = 0.050       # m, between the lobes
CAMSHAFT_MASS = 15.4            # kg, the 1.0 m shaft
CAMSHAFT_INERTIA = 0.012        # kg m^2: 1.0 m shaft (15.4 kg: 4.8e-3) + 12 lobes, journals
CAMSHAFT_SEGMENTS = (("camshaft_56", (5, 6), 0.22), ("camshaft_34", (3, 4), 0.32),
                     ("camshaft_12", (1, 2), 0.32))   # name, cylinders, length from previous (m)
CAMSHAFT_DAMPING_RATIO = 0.02
# Friction of the camshaft's 7 journals and the 12 rocker arms on their shafts, as a constant
# torque spread over the segments: about 5 % of the engine's friction torque (125 N m at
# 1200 rpm from the crank-train model's FMEP), referred to the camshaft (x 2).
CAMSHAFT_FRICTION = 12.0        # N m
HUB_DAMPING_RATIO = 0.02        # idler 1's hub, of the two gears' effective inertia

# =====================================================================================
# Valvetrain: per valve group (two valves under a bridge, one roller rocker arm)
# =====================================================================================
COMMON = dict(rocker_ratio=ROCKER_RATIO, bridge_mass=0.12, spring_mass=0.10,
              spring_preload=450.0, spring_rate=45e3, rocker_inertia=6.0e-4,
              rocker_valve_arm=0.048, cam_contact_stiffness=4.0e8, link_stiffness=3.0e7,
              seat_stiffness=3.0e8, adjuster_force=60.0, stem_damping=30.0)
VALVES = {
    "in": ValveGroup("in", INTAKE, valve_mass=0.17, valve_head=0.044, **COMMON),
    "ex": ValveGroup("ex", EXHAUST, valve_mass=0.16, valve_head=0.040, **COMMON),
}
ALL_GROUPS = tuple((cyl, kind) for cyl in range(1, 7) for kind in ("in", "ex"))
# The exhaust gas force acts while the valves open from this many crank deg before the lobe
# leaves the base circle (a smooth ramp while the valves are still seated)
GAS_RAMP_DEG = 12.0

# =====================================================================================
# Accessory loads
# =====================================================================================
# Air compressor, twin cylinder at 180 deg, in its compressing phase: a positive-displacement
# machine against a constant cut-out pressure, so its torque vs angle does not depend on
# speed: mean 18 N m, 2nd order 25 N m, 4th order 7 N m (per compressor revolution).
COMPRESSOR = dict(mean=18.0, harmonics=((2, 25.0, 0.0), (4, 7.0, 30.0)))
# Power-steering vane pump at stand-by pressure: 4 N m with a 10-vane ripple of 0.3 N m.
STEERING = dict(mean=4.0, harmonics=((10, 0.3, 0.0),))
# Coolant pump, centrifugal: T = T_ref (n / n_ref)^2, 12 N m at 2000 rpm engine speed, with a
# 7-blade ripple of 3 % of the mean.
COOLANT = dict(torque_at_2000=12.0, blades=7, ripple=0.03)
