"""Layout checks of the reader (issue 15) and the drive's harmonics, on specs and URDFs.

References written here: the backlash at a centre distance by the tooth-thickness route of
tests/test_gear_fit.py (no formula shared with engine_model.gear_fit), the path of contact
over the base pitch for the contact ratio, distances of the placements by plain
trigonometry, and the drive's angle from an independent ODE solution.
"""
from __future__ import annotations

import math
import re

import numpy as np
import pytest
from click.testing import CliRunner
from scipy.integrate import solve_ivp

import engine_model as em
from engine_model.cli import main
from engine_model.errors import ModelError
from engine_model.gear_fit import ROUNDING_DISTANCE
from engine_model.spec import build_urdf
from engine_model.system import build_system
from test_gear_fit import backlash_by_thickness, thinning_for
from test_spec import FOUR

URDF_DIR = __import__("pathlib").Path(__file__).resolve().parents[1] / "urdf"
M, ALPHA = 0.003, math.radians(20.0)
IDLER = (0.0, M * (36 + 60) / 2)            # 144 mm above the crank
PUMP_DISTANCE = M * (60 + 48) / 2            # 162 mm: the pump's distance from the idler


def train_text(pump: str, mesh: bool = True, drive: str = "") -> str:
    """The four-gear train of tests/test_spec.py with the pump placed by ``pump``."""
    text = FOUR.replace('mesh_with = "idler"\nangle = 150', pump)
    if drive:
        text = text.replace("speed_rpm = 1500", "speed_rpm = 1500\n" + drive)
    return text + ('\n[[mesh]]\ngears = ["idler", "pump"]\n' if mesh else "")


def pump_at(distance: float, angle_deg: float = 150.0) -> str:
    a = math.radians(angle_deg)
    return f"at = [{IDLER[0] + distance * math.cos(a)!r}, {IDLER[1] + distance * math.sin(a)!r}]"


def line_of(text: str, start: str) -> int:
    return next(i for i, line in enumerate(text.splitlines(), 1) if line.startswith(start))


def load_error(path) -> str:
    with pytest.raises(ModelError) as info:
        em.load_model(path)
    return str(info.value)


def contact_ratio(a: float) -> float:
    """eps at centre distance a of the 60/48 pair, tips r + m."""
    rb1, rb2 = 0.09 * math.cos(ALPHA), 0.072 * math.cos(ALPHA)
    aw = math.acos((rb1 + rb2) / a)
    return ((math.sqrt(0.093 ** 2 - rb1 ** 2) + math.sqrt(0.075 ** 2 - rb2 ** 2)
             - a * math.sin(aw)) / (math.pi * M * math.cos(ALPHA)))


def test_a_pump_gear_8_mm_too_far_is_refused_by_check_and_simulate(tree):
    text = train_text(pump_at(PUMP_DISTANCE + 0.008))
    path = tree.write("train.toml", text)
    expected = (f"{path}:{line_of(text, 'gears = [')}: mesh 'idler_pump' (gears 'idler' and "
                f"'pump'): the frames put the centres 170 mm apart, the gear data imply 162 mm: "
                f"the transverse contact ratio would be {contact_ratio(0.170):.4f} (< 1)")
    assert load_error(path) == expected
    for args in (["check", str(path)], ["simulate", str(path), "--t-end", "0.01", "-o",
                                         str(tree.root / "run.h5")]):
        result = CliRunner().invoke(main, args)
        assert result.exit_code == 2
        assert result.stderr == f"engine-model: error: {expected}\n"
        assert not (tree.root / "run.h5").exists()


def test_positions_typed_in_mm_say_so(tree):
    text = build_urdf(tree.write("train.toml", train_text(pump_at(PUMP_DISTANCE))))

    def in_mm(match):
        return 'origin xyz="' + " ".join(repr(float(x) * 1000) for x in match[1].split()) + '"'
    urdf = re.sub(r'origin xyz="([^"]+)"', in_mm, text)
    path = tree.write("mm.urdf", urdf)
    line = line_of(urdf, '  <em:mesh name="crank_idler"')
    assert load_error(path) == (
        f"{path}:{line}: mesh 'crank_idler' (gears 'crank' and 'idler'): the frames put the "
        f"centres 144000 mm apart, the gear data imply 144 mm: the positions look like "
        f"millimetres (URDF lengths are in m)")


def test_a_half_millimetre_misfit_changes_the_backlash_too_much(tree):
    text = train_text(pump_at(PUMP_DISTANCE + 0.0005))
    path = tree.write("train.toml", text)
    thin = thinning_for(100e-6, 60, 48, M, 20.0, 0.0, 0.0, PUMP_DISTANCE)
    j = backlash_by_thickness(60, 48, M, 20.0, 0.0, 0.0, thin, PUMP_DISTANCE + 0.0005)
    # dj/da = 2 sin(alpha_w) (the "about 0.36 mm"); the exact relation adds the
    # second-order term da cos^2(alpha) / (2 a sin^2(alpha)) = 1.2 % of it at da = 0.5 mm
    assert j - 100e-6 == pytest.approx(2 * math.sin(ALPHA) * 0.0005, rel=0.02)
    assert load_error(path) == (
        f"{path}:{line_of(text, 'gears = [')}: mesh 'idler_pump' (gears 'idler' and 'pump'): "
        f"the frames put the centres 162.5 mm apart, the gear data imply 162 mm: the backlash "
        f"would change from 100 to {j * 1e6:.4g} um (more than half its value)")


@pytest.mark.parametrize("misfit", [20e-6, -30e-6])
def test_a_small_misfit_runs_with_the_operating_backlash(tree, misfit):
    path = tree.write("train.toml", train_text(pump_at(PUMP_DISTANCE + misfit)))
    model = em.load_model(path)
    mesh = model.mesh("idler_pump")
    thin = thinning_for(100e-6, 60, 48, M, 20.0, 0.0, 0.0, PUMP_DISTANCE)
    j = backlash_by_thickness(60, 48, M, 20.0, 0.0, 0.0, thin, PUMP_DISTANCE + misfit)
    # both routes are exact; they differ by the round-off of O(0.1 m) differences
    assert mesh.backlash == pytest.approx(j, abs=1e-13)
    assert mesh.backlash_nominal == 100e-6
    assert model.mesh("crank_idler").backlash == 100e-6    # placed by mesh_with: exact
    index = model.mesh_names.index("idler_pump")
    assert build_system(model).mesh_half_backlash[index] == 0.5 * mesh.backlash
    result = CliRunner().invoke(main, ["check", str(path)])
    assert result.exit_code == 0
    assert (f"centre distance {(PUMP_DISTANCE + misfit) * 1e3:.6f} mm from the frames, "
            f"162.000000 mm from the gear data: backlash nominal 100 um, operating "
            f"{mesh.backlash * 1e6:.6g} um") in result.output
    # a new nominal backlash keeps the layout's change (what the file would give)
    changed = model.with_mesh("idler_pump", backlash=80e-6).mesh("idler_pump")
    assert changed.backlash == 80e-6 + (mesh.backlash - 100e-6)
    assert changed.backlash_nominal == 80e-6


def test_a_tip_circle_cutting_51_mm_into_a_gear_it_does_not_mesh_with(tree):
    # pump meshing the idler, turned towards the crank until the centres are 81 mm apart:
    # tips 57 + 75 mm - 81 mm = 51 mm of overlap
    d, a, y = 0.081, PUMP_DISTANCE, IDLER[1]
    angle = math.degrees(math.asin((d * d - a * a - y * y) / (2 * a * y)))
    text = train_text(f'mesh_with = "idler"\nangle = {angle!r}', mesh=False)
    path = tree.write("train.toml", text)
    pump_line = line_of(text, 'name = "pump"') - 1
    assert load_error(path) == (f"{path}:{pump_line}: gears 'crank' and 'pump' are in one "
                                f"plane and do not mesh, but their tip circles overlap by "
                                f"51 mm")


def test_base_circles_of_gears_without_gear_data_must_not_overlap(tree):
    """The thesis pair (base radii only) with gear 2 moved 1 mm towards gear 1."""
    path = tree.variant("gear_pair_backlash.urdf", "close.urdf",
                        ('<origin xyz="0.155430 0 0"/>', '<origin xyz="0.154430 0 0"/>'))
    line = line_of(path.read_text(), '  <em:mesh name="mesh"')
    assert load_error(path) == (f"{path}:{line}: mesh 'mesh' (gears 'gear1' and 'gear2'): the "
                                f"frames put the centres 154.43 mm apart, inside the sum of "
                                f"the base radii (155.43 mm): the teeth cannot mesh")


@pytest.mark.parametrize("name", sorted(p.name for p in URDF_DIR.glob("*.urdf"))
                         + ["medium_duty_i4.toml"])
def test_committed_models_fit_and_keep_their_backlash_bit_for_bit(name):
    """Their positions are exact up to the rounding of the printed numbers (9 digits in
    timing_train_i6.urdf: <= 4.3e-10 m measured), which must not change a backlash."""
    model = em.load_model(URDF_DIR / name)
    for mesh in model.meshes:
        if mesh.fit is not None:
            assert abs(mesh.fit.deviation) <= ROUNDING_DISTANCE
            assert mesh.backlash == mesh.backlash_nominal


def test_a_drive_with_one_harmonic_turns_its_joint_with_exactly_that_fluctuation(tree):
    omega, amp, order, phase = 1500 * math.pi / 30, 4.0, 3, 40.0
    path = tree.write("train.toml", train_text(
        pump_at(PUMP_DISTANCE), drive=f"harmonics = [[{order}, {amp}, {phase}]]"))
    model = em.load_model(path)
    table = model.drives[0].table
    # the derived sampling: 377 intervals per order and revolution (model.py)
    assert len(table.values) - 1 == math.ceil(order * 2 * math.pi * (5 / 384 / 1e-9) ** 0.25)
    run = em.simulate(model, 0.02, backend="scipy", rtol=1e-10)
    assert run.success
    theta, v = run.q("crank_rot"), run.v("crank_rot")
    expected = omega + amp * np.cos(order * theta - math.radians(phase))
    # the spline's error bound (5/384) (k h)^4 amp <= 1e-9 amp, plus round-off of omega
    assert np.abs(v - expected).max() <= 1e-9 * amp + 8 * np.spacing(omega)
    # and the angle follows theta' = omega + amp cos(k theta - phi), solved independently;
    # the run's angle is an integrated state (rtol 1e-10 on |theta| <= 3.2 rad per step,
    # a few thousand steps): 1e-6 rad is 1e-4 of the fluctuation's amplitude amp/(k omega)
    ref = solve_ivp(lambda t, y: omega + amp * np.cos(order * y - math.radians(phase)),
                    (0.0, 0.02), [0.0], method="DOP853", rtol=1e-13, atol=1e-13,
                    dense_output=True)
    assert np.abs(theta - ref.sol(run.t)[0]).max() <= 1e-6


def test_drive_harmonics_refuse_what_no_table_can_hold(tree):
    text = train_text(pump_at(PUMP_DISTANCE), drive="harmonics = [[0.3, 1, 0]]")
    path = tree.write("train.toml", text)
    assert load_error(path) == (f"{path}:{line_of(text, '[drive]')}: drive on joint "
                                f"'crank_rot': harmonic orders must be multiples of 1/8 per "
                                f"revolution, got 0.3")


@pytest.mark.parametrize("terms, expected", [
    ('<em:harmonic frequency="30" amplitude="1"/>',
     "drive on joint 'pinion_rot': <em:harmonic> needs order= (per revolution of the joint)"),
    ('<em:harmonic order="2" amplitude="one"/>',
     "drive on joint 'pinion_rot': amplitude must be a number, got 'one'"),
    ('<em:initial joint="pinion_rot"/>',
     "drive on joint 'pinion_rot': unexpected <initial> inside <em:drive>"),
])
def test_bad_drive_harmonics_in_a_urdf_are_one_line(tree, terms, expected):
    old = '<em:drive joint="pinion_rot" speed="50"/>'
    path = tree.variant("kahraman_singh_pair.urdf", "drive.urdf",
                        (old, f'<em:drive joint="pinion_rot" speed="50">{terms}</em:drive>'))
    line = line_of(path.read_text(), '  <em:drive')
    assert load_error(path) == f"{path}:{line}: {expected}"
