"""The open reference engine's frozen parameter set: every number, with its source.

The gear train, camshaft and valvetrain are their train specification,
urdf/timing_train_i6.toml (the source of urdf/timing_train_i6.urdf), read and laid out by
``engine_model.spec`` (TRAIN, CAMSHAFT, VALVETRAIN); what only the table generators need (the
crank train, the FIP, the coolant pump) is here.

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

from pathlib import Path

from engine_model.spec.document import read_document
from engine_model.spec.train import read_train
from engine_model.spec.valvetrain import read_valvetrain

from .crank_train import CrankTrain
from .fip_pump import Pump

SOURCE = Path(__file__).resolve().parents[2] / "urdf" / "timing_train_i6.toml"
DOC = read_document(SOURCE, "urdf/timing_train_i6.toml")
TRAIN = read_train(DOC)                               # gears, meshes, drive, loads laid out
CAMSHAFT, VALVETRAIN = read_valvetrain(DOC, TRAIN)    # segments, valve groups

SPEEDS = tuple(range(600, 2001, 100))     # rpm, the speeds the tables are written for
MODULE = TRAIN.gears[0].module            # m, every gear's
MESH_DAMPING_RATIO = TRAIN.meshes[0].damping_ratio

# =====================================================================================
# Valve timing and cam lobes (cam angle = crank angle / 2); the profile: valvetrain.Lobe
# =====================================================================================
VALVES = VALVETRAIN.groups                # "in", "ex": valvetrain.ValveGroup
ROCKER_RATIO = VALVES["in"].rocker_ratio
INTAKE, EXHAUST = VALVES["in"].lobe, VALVES["ex"].lobe
ALL_GROUPS = tuple((cyl, kind) for cyl in sorted(VALVETRAIN.firing_angle) for kind in VALVES)
LIFT_TABLES = VALVETRAIN.lift_tables      # kind -> table path, from urdf/
GAS_TABLE = VALVETRAIN.gas_tables["ex"]
# The exhaust gas force acts while the valves open from this many crank deg before the lobe
# leaves the base circle (a smooth ramp while the valves are still seated)
GAS_RAMP_DEG = VALVETRAIN.gas_ramp_deg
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
FIP_TEETH = TRAIN.gear("fip").teeth
CRANK_TEETH = TRAIN.gear("crank").teeth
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
# Coolant pump, centrifugal: T = T_ref (n / n_ref)^2, 12 N m at 2000 rpm engine speed, with a
# 7-blade ripple of 3 % of the mean.
# =====================================================================================
COOLANT = dict(torque_at_2000=12.0, blades=7, ripple=0.03)
# Bearings, for the parameter tables of docs/timing-train.md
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
