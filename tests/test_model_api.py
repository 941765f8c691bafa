"""The description and reader layers as a new user meets them (issue 13): what the file
format accepts the Python API accepts and nothing more, with the same messages; damping
ratios, nominal initial speeds, reprs, the public API; the Pinocchio model built from the
parsed tree (the parser's numbers, linear in the number of links); layers that point down."""
from __future__ import annotations

import ast
import pickle
import time
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from click.testing import CliRunner

import engine_model as em
from engine_model.cli import main
from engine_model.errors import ModelError
from engine_model.kinematics import build_pinocchio_model
from engine_model.system import build_system

from conftest import PAIR, ROOT, URDF

PAIR_FILE = "gear_pair_backlash.urdf"
PACKAGE = ROOT / "engine_model"


def check(path):
    result = CliRunner().invoke(main, ["check", str(path)])
    return result.exit_code, result.stdout, result.stderr


def loader_message(tree, old, new):
    """The message the loader gives for the pair's file with ``old`` replaced by ``new``,
    without the file:line prefix."""
    with pytest.raises(ModelError) as info:
        em.load_model(tree.variant(PAIR_FILE, "bad.urdf", (old, new)))
    return info.value.detail


# --- 1. a bearing joint needs no <limit>; the tree is checked in one line ---------------
def test_prismatic_bearing_without_limit_loads_with_the_same_dynamics(tree):
    """urdfdom refuses a prismatic joint without <limit> (Pinocchio's parser then raises a
    ValueError); limits mean nothing to a bearing, so the model loads and its mass matrix
    is that of the same model with limits, bit for bit."""
    limit = '<limit lower="-0.01" upper="0.01" effort="1e9" velocity="1e3"/>'
    path = tree.variant(PAIR_FILE, "nolimit.urdf", (limit, ""))   # both joints
    with pytest.raises(ValueError, match="does not contain a valid URDF model"):
        pin.buildModelFromXML(path.read_text())       # what the user met before
    code, out, err = check(path)
    assert code == 0, err
    without, with_limits = em.load_model(path), em.load_model(URDF / PAIR_FILE)
    np.testing.assert_array_equal(build_system(without).mass_matrix,
                                  build_system(with_limits).mass_matrix)


@pytest.mark.parametrize("old, new, expected, line", [
    ('<child link="gear2_carrier"/>', '<child link="gear1_carrier"/>',
     "joint 'gear2_y': link 'gear1_carrier' already has a parent joint ('gear1_y'); a link "
     "has one parent", 38),
    ('<joint name="gear2_y" type="prismatic">\n    <parent link="world"/>',
     '<joint name="gear2_y" type="prismatic">\n    <parent link="gear2"/>',
     "link 'gear2_carrier' is on a closed chain of joints, not on the tree from the root "
     "'world'", 29),
    ('<link name="world"/>', '<link name="world"/><link name="spare"/>',
     "more than one root link: 'world', 'spare': every link but the root needs a parent "
     "joint", 4),
    ('<axis xyz="0 1 0"/>', '<axis xyz="0 0 0"/>', "joint 'gear1_y': xyz must not be the "
     "zero vector", 19),
    ('<origin xyz="0.155430 0 0"/>', '<origin xyz="0.155430 0"/>',
     "joint 'gear2_y': origin: xyz must be three numbers, got '0.155430 0'", 41),
])
def test_what_pinocchio_parser_refused_is_one_line_with_file_and_line(tree, old, new,
                                                                      expected, line):
    path = tree.variant(PAIR_FILE, "tree.urdf", (old, new))
    code, out, err = check(path)
    assert (code, err) == (2, f"engine-model: error: {path}:{line}: {expected}\n")
    assert "Traceback" not in out + err


# --- 7. the Pinocchio model: the parser's numbers, linear in the links ----------------
def _compare_with_parser(model, text, tolerance_eps=0.0):
    """Mass matrix, nonlinear effects (gravity on) and every gear's frame placement and
    Jacobian at a few configurations: ours against Pinocchio's URDF parser."""
    ref = pin.buildModelFromXML(text)
    ours = build_pinocchio_model(model.bodies, [g.link for g in model.gears])
    assert list(ours.names) == list(ref.names)            # urdfdom's order, by joint name
    assert ours.nframes == 1 + len(model.gears)           # not one frame per link
    rng = np.random.default_rng(7)
    for m in (ref, ours):
        m.gravity.linear = np.array([0.0, -9.81, 0.0])
    rd, od = ref.createData(), ours.createData()
    for _ in range(4):
        q = pin.integrate(ref, pin.neutral(ref), rng.normal(size=ref.nv))
        v = rng.normal(size=ref.nv)
        pairs = [(pin.crba(ref, rd, q).copy(), pin.crba(ours, od, q).copy()),
                 (pin.nonLinearEffects(ref, rd, q, v).copy(),
                  pin.nonLinearEffects(ours, od, q, v).copy())]
        for m, d in ((ref, rd), (ours, od)):
            pin.computeJointJacobians(m, d, q)
            pin.updateFramePlacements(m, d)
        for gear in model.gears:
            fr, fo = ref.getFrameId(gear.link), ours.getFrameId(gear.link)
            pairs.append((rd.oMf[fr].homogeneous, od.oMf[fo].homogeneous))
            pairs.append((pin.getFrameJacobian(ref, rd, fr, pin.LOCAL_WORLD_ALIGNED),
                          pin.getFrameJacobian(ours, od, fo, pin.LOCAL_WORLD_ALIGNED)))
        for a, b in pairs:
            if tolerance_eps == 0.0:
                np.testing.assert_array_equal(a, b)
            else:
                np.testing.assert_allclose(b, a, rtol=0, atol=tolerance_eps * np.finfo(float).eps
                                           * max(1.0, np.abs(a).max()))


@pytest.mark.parametrize("name", sorted(p.name for p in URDF.glob("*.urdf")))
def test_pinocchio_model_equals_the_parsers_bit_for_bit_on_shipped_models(name):
    """Same operations in the same order as Pinocchio's parser (kinematics.py), so the same
    bits on any machine: both run the same Pinocchio build on the same CPU."""
    model = em.load_model(URDF / name)
    _compare_with_parser(model, model.urdf)


ROTATED = """<?xml version="1.0"?>
<robot name="rotated" xmlns:em="urn:engine-model:gear-train:1">
  <link name="base"/>
  <link name="plate"><inertial><origin xyz="0.01 0.02 -0.03" rpy="0.3 -0.2 0.7"/>
    <mass value="1.3"/><inertia ixx="0.002" iyy="0.003" izz="0.004" ixy="0.0001"
    ixz="-0.0002" iyz="0.00015"/></inertial></link>
  <joint name="plate_fix" type="fixed"><parent link="base"/><child link="plate"/>
    <origin xyz="0.1 0 0.05" rpy="0.1 0.2 0.3"/></joint>
  <link name="carrier"><inertial><mass value="0.7"/>
    <inertia ixx="1e-4" iyy="2e-4" izz="3e-4" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="slide" type="prismatic"><parent link="plate"/><child link="carrier"/>
    <origin xyz="0 0.02 0" rpy="0 0 0.4"/><axis xyz="0.6 0.8 0"/>
    <limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
  <link name="g1"><inertial><origin xyz="0.001 0 0.002" rpy="0.5 0 0"/><mass value="0.9"/>
    <inertia ixx="0.0005" iyy="0.0006" izz="0.001" ixy="2e-5" ixz="0" iyz="-1e-5"/>
    </inertial><em:gear teeth="30" base_radius="0.05"/></link>
  <joint name="g1_rot" type="continuous"><parent link="carrier"/><child link="g1"/>
    <origin xyz="0 0 0.01" rpy="0.2 0 0"/><axis xyz="AXIS"/></joint>
  <link name="hub"><inertial><origin xyz="0.003 0.001 0"/><mass value="0.2"/>
    <inertia ixx="1e-5" iyy="2e-5" izz="3e-5" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="hub_fix" type="fixed"><parent link="g1"/><child link="hub"/>
    <origin xyz="0.01 0.02 0.03" rpy="0.05 0.1 -0.2"/></joint>
  <link name="g2"><inertial><mass value="1.9"/>
    <inertia ixx="0.002" iyy="0.002" izz="0.004" ixy="0" ixz="0" iyz="0"/></inertial>
    <em:gear teeth="60" base_radius="0.1"/></link>
  <joint name="g2_rot" type="revolute"><parent link="hub"/><child link="g2"/>
    <origin xyz="0.2 0 0" rpy="0 0.3 0"/><axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
</robot>
"""


@pytest.mark.filterwarnings("ignore::engine_model.ModelWarning")   # gears in no mesh
def test_rotated_origins_offset_inertias_and_fixed_links_match_the_parser(tree):
    """Origins and inertia frames turned by rpy, products of inertia, fixed links in the
    middle of the tree, an unaligned prismatic axis: bit for bit as well."""
    path = tree.write("rotated.urdf", ROTATED.replace("AXIS", "0 0 1"))
    _compare_with_parser(em.load_model(path), path.read_text())


@pytest.mark.filterwarnings("ignore::engine_model.ModelWarning")
def test_unaligned_continuous_axis_matches_the_parser_to_round_off(tree):
    """Pinocchio's Python API cannot give an unbounded joint an unaligned axis, so that
    joint's frame is turned to put z on the axis (kinematics.py): the same physics, rounded
    differently. Margin: the turn adds one 3 x 3 rotation product per placement and inertia
    (about 3 roundings each) along a chain of four joints; 64 eps of the largest entry
    covers that with room, and a wrong axis or sign would differ by O(1)."""
    path = tree.write("rotated.urdf", ROTATED.replace("AXIS", "0 -1 0"))
    _compare_with_parser(em.load_model(path), path.read_text(), tolerance_eps=64)


def _bolted_pair(tree, name, bolts):
    text = (URDF / PAIR_FILE).read_text()
    extra = "".join(
        f'<link name="bolt{i}"><inertial><origin xyz="0 0 0"/><mass value="0.001"/><inertia '
        f'ixx="1e-8" iyy="1e-8" izz="1e-8" ixy="0" ixz="0" iyz="0"/></inertial></link>'
        f'<joint name="bolt{i}_fix" type="fixed"><parent link="gear1"/><child link="bolt{i}"/>'
        f'<origin xyz="0.01 0 0"/></joint>\n' for i in range(bolts))
    return tree.write(name, text.replace("  <em:mesh", extra + "  <em:mesh", 1))


def test_loading_is_linear_in_the_number_of_links(tree):
    """Four times the links take about four times as long (Pinocchio's parser: about 16
    times, its addFrame searches all frames by name). Bound 8: halfway (in log) between
    linear and quadratic; the best of three timings each keeps other processes' noise out."""
    small, large = _bolted_pair(tree, "small.urdf", 1500), _bolted_pair(tree, "large.urdf", 6000)

    def best(path):
        times = []
        for _ in range(3):
            start = time.perf_counter()
            em.load_model(path)
            times.append(time.perf_counter() - start)
        return min(times)
    em.load_model(small)                                    # imports, caches
    ratio = best(large) / best(small)
    assert ratio < 8.0, f"4 x the links took {ratio:.1f} x as long"


def test_too_many_moving_joints_is_refused_with_the_measured_limit(tree):
    """Pinocchio's Data grows as nv^3 (measured in loader.py): past 200 moving joints the
    model is refused in one line before Pinocchio allocates anything."""
    links = "".join(f'<link name="s{i}"><inertial><mass value="1"/><inertia ixx="1e-3" '
                    f'iyy="1e-3" izz="1e-3"/></inertial></link><joint name="j{i}" '
                    f'type="continuous"><parent link="{"world" if i == 0 else f"s{i - 1}"}"/>'
                    f'<child link="s{i}"/><axis xyz="0 0 1"/></joint>\n' for i in range(201))
    path = tree.write("shafts.urdf", '<?xml version="1.0"?>\n<robot name="shafts">\n'
                      f'<link name="world"/>\n{links}</robot>\n')
    code, out, err = check(path)
    assert (code, err) == (2, f"engine-model: error: {path}:2: the model has 201 moving "
                              "joints; engine_model takes at most 200: Pinocchio's workspace "
                              "grows as the cube of their number (200: 0.6 GB, 400: 4.2 GB). "
                              "Links on fixed joints have no limit\n")


# --- 2. with_mesh checks as the loader checks, with its messages ----------------------
@pytest.mark.parametrize("changes, old, new", [
    (dict(backlash=-1e-4), 'backlash="0.00015"', 'backlash="-0.0001"'),
    (dict(stiffness=0.0), 'stiffness="124091320"', 'stiffness="0"'),
    (dict(damping=-1.0), 'damping="1485"', 'damping="-1"'),
    (dict(law="hertz"), 'line_of_action="0 1 0"', 'line_of_action="0 1 0" law="hertz"'),
    (dict(backlsh=1e-4), 'backlash="0.00015"', 'backlsh="0.0001"'),
    (dict(damping=1.0, damping_ratio=0.1), 'damping="1485"',
     'damping="1" damping_ratio="0.1"'),
    (dict(line_of_action=(0, 0, 0)), 'line_of_action="0 1 0"', 'line_of_action="0 0 0"'),
    (dict(backlash=float("nan")), 'backlash="0.00015"', 'backlash="nan"'),
])
def test_with_mesh_refuses_what_the_file_refuses_with_the_same_message(tree, changes, old,
                                                                        new):
    model = em.load_model(URDF / PAIR_FILE)
    with pytest.raises(ModelError) as info:
        model.with_mesh("mesh", **changes)
    expected = loader_message(tree, old, new)
    if "nan" in new:   # the file shows its text, the API the value's repr
        expected = expected.replace("'nan'", "nan")
    assert info.value.detail == expected
    assert str(info.value) == expected            # no file: the value came from Python


def test_other_variants_check_their_values_as_the_file_does(tree):
    model = em.load_model(URDF / PAIR_FILE)
    with pytest.raises(ModelError) as info:
        model.with_load_phase("T1", float("inf"))
    assert info.value.detail == loader_message(
        tree, 'scale="1"/>', 'scale="1" phase="inf"/>').replace("'inf'", "inf")
    driven = em.load_model(URDF / "kahraman_singh_pair.urdf")
    for bad in (0.0, -100.0, float("inf"), float("nan")):
        with pytest.raises(em.EngineModelError, match="speed must be > 0 rpm and finite"):
            driven.with_speed(bad)


def test_with_mesh_misspelling_gets_did_you_mean():
    model = em.load_model(URDF / PAIR_FILE)
    with pytest.raises(ModelError, match=r"^mesh 'mesh': unknown attribute 'backlsh'; did you "
                                         r"mean 'backlash'\?$"):
        model.with_mesh("mesh", backlsh=1e-4)
    with pytest.raises(ModelError, match="gear_a cannot be changed here"):
        model.with_mesh("mesh", gear_a="gear2")


def test_with_mesh_warns_as_the_loader_does_on_a_unit_slip():
    model = em.load_model(URDF / PAIR_FILE)
    with pytest.warns(em.ModelWarning, match="backlash 150 m is implausible for a gear mesh; "
                                             r"was it given in um\? \(150 um = 0.00015 m\)"):
        model.with_mesh("mesh", backlash=150.0)


# --- 3. a damping ratio stays a ratio, a given damping stays -------------------------
def ratio_pair(tree, damping='damping_ratio="0.1"', stiffness="124091320"):
    """The thesis pair, gear 1 held by a drive, so the mesh's effective mass is gear 2's
    I2 / r2^2 (its bearing does not move along the rotation's row)."""
    return tree.variant(PAIR_FILE, f"ratio_{stiffness}.urdf",
                        ('stiffness="124091320" damping="1485"',
                         f'stiffness="{stiffness}" {damping}'),
                        ('<em:initial joint="gear1_rot" velocity="-125.664"/>',
                         '<em:drive joint="gear1_rot" speed="-125.664"/>'))


def test_damping_ratio_is_kept_when_the_stiffness_changes(tree):
    model = em.load_model(ratio_pair(tree))
    k = PAIR["km"]
    softer = model.with_mesh("mesh", stiffness=0.5 * k).mesh("mesh")
    m_eff = model.mesh("mesh").effective_mass
    assert softer.damping_ratio == 0.1
    assert softer.damping == pytest.approx(2 * 0.1 * np.sqrt(0.5 * k * m_eff), rel=1e-15)
    # the same as reading a file with that stiffness
    reread = em.load_model(ratio_pair(tree, stiffness=repr(0.5 * k))).mesh("mesh")
    assert softer.damping == reread.damping
    code, out, _ = check(ratio_pair(tree))
    assert code == 0
    assert "damping: the ratio is kept when the stiffness or the inertias change" in out


def test_given_damping_is_kept_when_the_stiffness_changes():
    model = em.load_model(URDF / PAIR_FILE)
    softer = model.with_mesh("mesh", stiffness=0.5 * PAIR["km"]).mesh("mesh")
    assert (softer.damping, softer.damping_ratio) == (PAIR["cm"], None)
    code, out, _ = check(URDF / PAIR_FILE)
    assert "damping: given, kept when the stiffness changes" in out


def test_with_mesh_damping_ratio_replaces_a_given_damping(tree):
    model = em.load_model(ratio_pair(tree))
    m_eff = model.mesh("mesh").effective_mass
    mesh = model.with_mesh("mesh", damping=10.0).with_mesh("mesh", damping_ratio=0.1)
    assert mesh.mesh("mesh").damping == model.mesh("mesh").damping
    assert m_eff == pytest.approx(PAIR["I2"] / PAIR["r2"] ** 2, rel=1e-12)


# --- 4. a drive fixes the speeds: the default start is nominal ------------------------
def driven_pair_without_initials(tree):
    return tree.variant(PAIR_FILE, "driven.urdf",
                        ('<em:initial joint="gear1_rot" velocity="-125.664"/>',
                         '<em:drive joint="gear1_rot" speed="-125.664"/>'),
                        ('<em:initial joint="gear2_rot" velocity="62.831"/>', ''))


def test_without_initial_speeds_a_driven_train_starts_at_its_nominal_speeds(tree):
    """d = y1 - y2 + r1 th1 + r2 th2 (model.py) is steady when r1 w1 + r2 w2 = 0: gear 2
    starts at -w1 r1 / r2 = 62.832 rad/s, so the initial mesh deflection rate is 0 and no
    impact starts the run (at rest it would hit at 125.664 x 0.05181 = 6.5 m/s)."""
    path = driven_pair_without_initials(tree)
    model = em.load_model(path)
    expected = 125.664 * PAIR["r1"] / PAIR["r2"]
    assert dict(model.initial_velocity)["gear2_rot"] == pytest.approx(expected, rel=1e-14)
    assert model.nominal_initial == ("gear2_rot",)
    sys_ = build_system(model)      # the state is the deviation from the nominal motion
    assert np.abs(sys_.initial_state()).max() <= 1e-12 * expected
    code, out, _ = check(path)
    assert f"gear2_rot {expected:.6g} (nominal)" in out
    assert "start at rest" in out


def test_rest_must_be_asked_for(tree):
    model = em.load_model(driven_pair_without_initials(tree))
    rest = model.at_rest()
    assert dict(rest.initial_velocity)["gear2_rot"] == 0.0 and rest.nominal_initial == ()
    explicit = em.load_model(tree.variant(
        PAIR_FILE, "rest.urdf",
        ('<em:initial joint="gear1_rot" velocity="-125.664"/>',
         '<em:drive joint="gear1_rot" speed="-125.664"/>'),
        ('<em:initial joint="gear2_rot" velocity="62.831"/>',
         '<em:initial joint="gear2_rot" velocity="0"/>')))
    assert dict(explicit.initial_velocity)["gear2_rot"] == 0.0
    assert explicit.nominal_initial == ()


def test_nominal_start_scales_with_the_speed(tree):
    model = em.load_model(driven_pair_without_initials(tree)).with_speed(600)
    w1 = 600 * 2 * np.pi / 60
    assert dict(model.initial_velocity)["gear2_rot"] == pytest.approx(
        w1 * PAIR["r1"] / PAIR["r2"], rel=1e-14)


def test_undriven_models_start_as_their_file_says():
    """No drive, nothing fixed: the thesis models keep their explicit initials."""
    for name in ("gear_pair_backlash.urdf", "gear_pair_linear.urdf", "idler_6dof.urdf"):
        assert em.load_model(URDF / name).nominal_initial == ()


def test_shipped_driven_models_give_every_initial_speed():
    """The validation models' results stay as they were: nothing is defaulted in them."""
    for name in ("kahraman_singh_pair.urdf", "timing_train_i6.urdf"):
        assert em.load_model(URDF / name).nominal_initial == ()


# --- 5. reprs summarise --------------------------------------------------------------
def test_reprs_summarise():
    model = em.load_model(URDF / "timing_train_i6.urdf")
    assert repr(model) == ("GearTrain('timing_train_i6', 55 joints (13 rotational), 10 gears, "
                           f"8 meshes, 27 contacts, 13 loads, driven at 1200 rpm; {model.path})")
    assert repr(model.drives) == ("(Drive(crank_rot, 125.664 rad/s (1200 rpm), 1 x table "
                                  f"'{model.drives[0].table.path}' (721 points)),)")
    for thing in (model.loads, model.meshes, model.contacts, model.bodies,
                  model.loads[0].table):
        text = repr(thing)
        assert "\n" not in text and "array" not in text
        assert len(text) < 200 * max(1, len(thing) if isinstance(thing, tuple) else 1)


# --- 6. the public API ---------------------------------------------------------------
def test_public_api_is_reachable_from_the_package():
    for name in em.__all__:
        assert hasattr(em, name), name
    assert em.gears.GearPair is em.GearPair
    result = em.modes(em.load_model(URDF / "gear_pair_linear.urdf"))
    assert len(result.eigenvalues) > 0
    docs = (ROOT / "docs" / "model-format.md").read_text()
    section = docs[docs.index("## Python API"):]
    for name in em.__all__:
        assert f"`{name}" in section or f"em.{name}" in section, name


# --- 8. layers: the description imports no reader ------------------------------------
def _imports(path: Path):
    """(module, names, inside a function) of each relative import."""
    tree = ast.parse(path.read_text())
    inner = {id(node) for function in ast.walk(tree)
             if isinstance(function, (ast.FunctionDef, ast.AsyncFunctionDef))
             for node in ast.walk(function) if isinstance(node, ast.ImportFrom)}
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.level:
            yield node.module or "", [a.name for a in node.names], id(node) in inner


LAYERS = {"errors": -1, "absorber": -1, "journal_bearing": -1, "remedy_reader": 2, "attributes": 0, "tables": 0, "gears": 0, "paths": 0, "xmlsafe": 0,
          "contact": 0, "elements": 1, "model": 1, "kinematics": 2, "geometry": 3, "loader": 4,
          "system": 5}


@pytest.mark.parametrize("module", ["model", "attributes", "elements", "kinematics", "geometry",
                                    "loader", "system"])
def test_description_and_reader_import_only_downward_at_module_level(module):
    for target, names, inner in _imports(PACKAGE / f"{module}.py"):
        assert not inner, f"{module} imports .{target} inside a function"
        assert LAYERS[target] < LAYERS[module], f"{module} imports .{target} (up)"
        private = [n for n in names if n.startswith("_")]
        assert not private, f"{module} imports private {private} from .{target}"


def test_with_speed_reads_tables_through_the_reader_it_came_from(tree):
    model = em.load_model(URDF / "timing_train_i6.urdf")
    again = pickle.loads(pickle.dumps(model))           # a sweep worker's copy
    fast = again.with_speed(1500)
    assert fast.drives[0].table.path.endswith("crank_speed_1500.csv")
    assert "../torques/crank_speed_1500.csv" in dict(fast.referenced_files)
    orphan = model.replace(speed_tables=None)
    with pytest.raises(em.EngineModelError, match="its {rpm} tables can only be read for "
                                                  "another speed by a model from load_model"):
        orphan.with_speed(1500)
