"""Train specifications (issue 15): a TOML file of gear data builds the URDF.

References are written here independently of engine_model.spec: the centre distance of a
zero-backlash pair, a = m (z1 + z2) / 2 for unshifted spur gears, and with profile shifts
a_w = a0 cos(alpha) / cos(alpha_w) with inv(alpha_w) = inv(alpha) + 2 tan(alpha) (x1 + x2) /
(z1 + z2) solved here by bisection (ISO 21771:2007, eqs. for the operating pressure angle);
the solid-blank mass rho pi/4 (d^2 - bore^2) b; speed ratios -z_a / z_b per external mesh.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import engine_model as em
from engine_model.spec import SpecError, build_urdf, read_spec

FOUR = """\
[train]
name = "four_gear"

[defaults]
module = 0.003
pressure_angle = 20
face_width = 0.025
backlash = 100e-6
bearing_stiffness = 2e8
bearing_damping = 2000
damping_ratio = 0.1
bore = 0.02

[[gear]]
name = "crank"
teeth = 36
at = [0, 0]

[[gear]]
name = "idler"
teeth = 60
mesh_with = "crank"
angle = 90

[[gear]]
name = "cam"
teeth = 72
mesh_with = "idler"
angle = 30

[[gear]]
name = "pump"
teeth = 48
mesh_with = "idler"
angle = 150

[drive]
gear = "crank"
speed_rpm = 1500

[[load]]
name = "fip"
gear = "pump"
mean = 20
harmonics = [[3, 30, 0]]

[[load]]
name = "valves"
gear = "cam"
torque = 15
"""


@pytest.fixture
def spec(tree):
    def write(text: str, name: str = "train.toml") -> Path:
        path = tree.root / "urdf" / name
        path.write_text(text)
        return path
    return write


def involute(a):
    return math.tan(a) - a


def operating_angle(alpha, x_sum, z_sum):
    target = involute(alpha) + 2 * math.tan(alpha) * x_sum / z_sum
    lo, hi = 1e-6, 1.5
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if involute(mid) < target else (lo, mid)
    return 0.5 * (lo + hi)


def centres(model):
    """Gear centres (x, y) from Pinocchio's frames at the zero configuration."""
    pm = pin.buildModelFromXML(model.urdf)
    data = pm.createData()
    pin.framesForwardKinematics(pm, data, pin.neutral(pm))
    return {g.link: data.oMf[pm.getFrameId(g.link)].translation[:2].copy() for g in model.gears}


def test_build_gives_a_urdf_that_pinocchio_reads_as_it_is(spec):
    path = spec(FOUR)
    text = build_urdf(path)
    pm = pin.buildModelFromXML(text)
    assert pm.nq == 4 * 3 + 4          # x, y prismatic + continuous (cos, sin) per gear
    assert "built by 'engine-model build' from train.toml" in text
    model = em.load_model(_write(path.with_suffix(".urdf"), text))
    assert [g.link for g in model.gears] == ["crank", "idler", "cam", "pump"]
    assert [m.name for m in model.meshes] == ["crank_idler", "idler_cam", "idler_pump"]


def _write(path: Path, text: str) -> Path:
    path.write_text(text)
    return path


def test_centre_distances_are_m_z1_plus_z2_over_2(spec):
    model = em.load_model(_write(spec(FOUR).with_suffix(".urdf"), build_urdf(spec(FOUR))))
    c = centres(model)
    m = 0.003
    for a, b, za, zb in (("crank", "idler", 36, 60), ("idler", "cam", 60, 72),
                         ("idler", "pump", 60, 48)):
        assert abs(np.linalg.norm(c[a] - c[b]) - m * (za + zb) / 2) <= 1e-9
    # the directions given: idler at 90 deg from the crank, cam at 30 deg from the idler
    np.testing.assert_allclose(c["idler"], [0.0, 0.144], atol=1e-12)
    d = c["cam"] - c["idler"]
    assert abs(math.degrees(math.atan2(d[1], d[0])) - 30.0) <= 1e-9


def test_profile_shifted_pair_sits_at_the_operating_distance(spec):
    text = FOUR.replace('name = "idler"\nteeth = 60', 'name = "idler"\nteeth = 60\n'
                        'profile_shift = 0.3').replace('name = "crank"\nteeth = 36',
                                                       'name = "crank"\nteeth = 36\n'
                                                       'profile_shift = 0.2')
    path = spec(text)
    model = em.load_model(_write(path.with_suffix(".urdf"), build_urdf(path)))
    c = centres(model)
    alpha = math.radians(20.0)
    aw = operating_angle(alpha, 0.5, 96)
    expected = 0.003 * 96 / 2 * math.cos(alpha) / math.cos(aw)
    assert expected - 0.144 > 1e-4          # the shift moves the gears apart
    assert abs(np.linalg.norm(c["crank"] - c["idler"]) - expected) <= 1e-9


def test_speed_ratios_are_exact_and_loads_draw_power(spec):
    path = spec(FOUR)
    model = em.load_model(_write(path.with_suffix(".urdf"), build_urdf(path)))
    w = dict(model.initial_velocity)
    w0 = 1500 * 2 * math.pi / 60
    assert w["crank_rot"] == w0
    assert w["idler_rot"] == pytest.approx(-w0 * 36 / 60, rel=1e-15)
    assert w["cam_rot"] == pytest.approx(w0 * 36 / 72, rel=1e-15)
    assert w["pump_rot"] == pytest.approx(w0 * 36 / 48, rel=1e-15)
    loads = {l.name: l for l in model.loads}
    # a drawn torque acts against the rotation: the load's mean power is negative
    assert loads["valves"].torque * loads["valves"].scale * w["cam_rot"] == \
        pytest.approx(-15 * w0 / 2)
    assert loads["fip"].torque * loads["fip"].scale * w["pump_rot"] < 0


def test_blank_mass_and_inertia_from_the_gear_size(spec):
    spec_ = read_spec(spec(FOUR))
    g = spec_.gear("cam")
    d, bore, b = 0.003 * 72, 0.02, 0.025
    mass = 7850 * math.pi / 4 * (d ** 2 - bore ** 2) * b
    assert g.mass == pytest.approx(mass, rel=1e-14)
    assert g.inertia == pytest.approx(mass * (d ** 2 + bore ** 2) / 8, rel=1e-14)


def test_a_compound_gear_turns_with_its_shaft_in_another_plane(spec):
    text = FOUR + """
[[gear]]
name = "cam2"
teeth = 40
shaft = "cam"
plane = 2

[[gear]]
name = "aux"
teeth = 30
mesh_with = "cam2"
angle = 0
"""
    path = spec(text)
    model = em.load_model(_write(path.with_suffix(".urdf"), build_urdf(path)))
    assert ("cam2_hub", "cam", "cam2") in model.fixed_joints
    w = dict(model.initial_velocity)
    assert w["aux_rot"] == pytest.approx(-w["cam_rot"] * 40 / 30, rel=1e-15)
    pm = pin.buildModelFromXML(model.urdf)
    data = pm.createData()
    pin.framesForwardKinematics(pm, data, pin.neutral(pm))
    z = {n: data.oMf[pm.getFrameId(n)].translation[2] for n in ("cam", "cam2", "aux")}
    assert z == {"cam": 0.0, "cam2": 0.04, "aux": 0.04}


def hand_written_urdf() -> str:
    """The four-gear train typed by hand, positions from m (z1 + z2) / 2 and the angles."""
    m, b, bore, rho = 0.003, 0.025, 0.02, 7850.0
    teeth = {"crank": 36, "idler": 60, "cam": 72, "pump": 48}
    pos = {"crank": (0.0, 0.0)}
    pos["idler"] = (0.0, m * 96 / 2)
    for name, angle in (("cam", 30.0), ("pump", 150.0)):
        a = m * (60 + teeth[name]) / 2
        pos[name] = (pos["idler"][0] + a * math.cos(math.radians(angle)),
                     pos["idler"][1] + a * math.sin(math.radians(angle)))
    w0 = 1500 * 2 * math.pi / 60
    speed = {"crank": w0, "idler": -w0 * 36 / 60, "cam": w0 * 36 / 72, "pump": w0 * 36 / 48}
    parts = ['<?xml version="1.0"?>', '<robot name="four_gear" '
             'xmlns:em="urn:engine-model:gear-train:1">', '<link name="world"/>']
    for name, z in teeth.items():
        d = m * z
        mass = rho * math.pi / 4 * (d * d - bore * bore) * b
        j = mass * (d * d + bore * bore) / 8
        x, y = pos[name]
        lim = '<limit lower="-0.01" upper="0.01" effort="1e9" velocity="1e3"/>'
        brg = '<em:bearing stiffness="2e8" damping="2000"/>'
        parts += [
            f'<link name="{name}"><inertial><mass value="{mass!r}"/><inertia ixx="{j / 2!r}" '
            f'iyy="{j / 2!r}" izz="{j!r}" ixy="0" ixz="0" iyz="0"/></inertial>'
            f'<em:gear teeth="{z}" module="0.003" pressure_angle="20" face_width="0.025"/></link>',
            f'<link name="{name}_cx"/><link name="{name}_cy"/>',
            f'<joint name="{name}_x" type="prismatic"><parent link="world"/><child '
            f'link="{name}_cx"/><origin xyz="{x!r} {y!r} 0"/><axis xyz="1 0 0"/>{lim}{brg}</joint>',
            f'<joint name="{name}_y" type="prismatic"><parent link="{name}_cx"/><child '
            f'link="{name}_cy"/><axis xyz="0 1 0"/>{lim}{brg}</joint>',
            f'<joint name="{name}_rot" type="continuous"><parent link="{name}_cy"/><child '
            f'link="{name}"/><axis xyz="0 0 1"/></joint>',
            f'<em:initial joint="{name}_rot" velocity="{speed[name]!r}"/>']
    for a, bb in (("crank", "idler"), ("idler", "cam"), ("idler", "pump")):
        parts.append(f'<em:mesh name="{a}_{bb}" gear_a="{a}" gear_b="{bb}" stiffness="iso6336" '
                     f'damping_ratio="0.1" backlash="100e-6" line_of_action="auto"/>')
    parts += ['<em:load name="fip" joint="pump_rot" mean="20" scale="-1">'
              '<em:harmonic order="3" amplitude="30" phase="0"/></em:load>',
              '<em:load name="valves" joint="cam_rot" torque="-15"/>',
              '<em:drive joint="crank_rot" speed_rpm="1500"/>', '</robot>']
    return "\n".join(parts)


def test_a_spec_and_the_hand_written_urdf_give_the_same_run(spec, tree):
    path = spec(FOUR)
    built = em.load_model(_write(path.with_suffix(".urdf"), build_urdf(path)))
    hand = em.load_model(tree.write("hand.urdf", hand_written_urdf()))
    a = em.simulate(built, 0.01, backend="scipy", rtol=1e-10)
    b = em.simulate(hand, 0.01, backend="scipy", rtol=1e-10)
    assert a.stats["contact_changes"] == b.stats["contact_changes"] > 0
    # the two files differ only in the last bits of positions (cos 30 deg typed by hand vs
    # the builder's) and in attribute text; both runs solve the same equations, so they
    # agree to the integration tolerance times the small sensitivity of a 10 ms run
    np.testing.assert_allclose(a.velocities[-1], b.velocities[-1], rtol=1e-7,
                               atol=1e-7 * np.abs(a.velocities[-1]).max())


def message(path: Path) -> str:
    with pytest.raises(SpecError) as info:
        read_spec(path, shown=path.name)
    return str(info.value)


@pytest.mark.parametrize("change, expected", [
    (('teeth = 60', 'teth = 60'),
     "train.toml:21: gear 'idler': unknown key 'teth'; did you mean 'teeth'?"),
    (('mesh_with = "idler"\nangle = 30', 'mesh_with = "idlr"\nangle = 30'),
     "train.toml:28: gear 'cam': mesh_with: no gear named 'idlr'; did you mean 'idler'?"),
    (('module = 0.003', 'module = 3'),
     "train.toml:5: [defaults]: module 3 m is implausible; was it given in mm? (3 mm = 0.003 m)"),
    (('at = [0, 0]', 'at = [0, 0]\nmesh_with = "idler"'),
     "train.toml:18: gear 'crank': give exactly one placement: at = [x, y], mesh_with = "
     "\"GEAR\" with angle, or shaft = \"GEAR\" with plane"),
    (('backlash = 100e-6\n', 'backlash = -1e-6\n'),
     "train.toml:8: [defaults]: 'backlash' must be >= 0 m, got -1e-06"),
    (('[drive]\ngear = "crank"', '[drive]\ngear = "crank_gear"'),
     "train.toml:38: [drive]: gear: no gear named 'crank_gear'; did you mean 'crank'?"),
    (('torque = 15', 'torque = "15"'),
     "train.toml:50: load 'valves': 'torque' must be a number in N m, got '15'"),
    (('[[load]]\nname = "valves"', '[[lod]]\nname = "valves"'),
     "train.toml:47: unknown table 'lod'; did you mean 'load'?"),
])
def test_each_bad_key_value_or_reference_names_file_line_and_key(spec, change, expected):
    old, new = change
    assert old in FOUR
    assert message(spec(FOUR.replace(old, new, 1))) == expected


def test_a_toml_syntax_error_names_its_line(spec):
    """(tomllib's own wording differs between Python versions; the place does not.)"""
    text = message(spec(FOUR.replace("speed_rpm = 1500", "speed_rpm = 1500 rpm")))
    assert text.startswith("train.toml:39: invalid TOML: ") and "\n" not in text


def test_layout_errors_name_the_gear(spec):
    circle = FOUR.replace('at = [0, 0]', 'mesh_with = "idler"\nangle = 0')
    assert message(spec(circle)) == ("train.toml:17: gear 'crank': placement goes round in a "
                                     "circle: crank -> idler -> cam -> pump")
    loose = FOUR + '\n[[gear]]\nname = "spare"\nteeth = 30\nat = [0.5, 0]\n'
    assert message(spec(loose)) == ("train.toml:52: gear 'spare': is not connected to the drive "
                                    "gear 'crank' by meshes or shafts")
    loop = FOUR + '\n[[mesh]]\ngears = ["cam", "pump"]\n'
    assert message(spec(loop)).startswith("train.toml:31: gear 'pump': the meshes give this gear "
                                          "two speeds")


# --- the reference engine's spec: urdf/timing_train_i6.toml ------------------------------
from engine_model.reference_engine.build import build_urdf as engine_build_urdf  # noqa: E402

REFERENCE = Path(__file__).resolve().parents[1] / "urdf" / "timing_train_i6.toml"


def test_reference_spec_derives_the_train_from_its_design_inputs():
    """Centre distances m (z1 + z2) / 2, ISO/TR 10064-2 backlash j = 2/3 (0.06 + 0.0005 a +
    0.03 m) mm (a, m in mm), bearing damping 2 zeta sqrt(k m) with m the blank masses on the
    bearing, the hub G pi (D^4 - d^4) / (32 L): computed here from the TOML's raw numbers and
    compared with what the spec reader derives (a few roundings apart: 1e-12)."""
    import tomllib
    raw = tomllib.loads(REFERENCE.read_text())
    gears = {g["name"]: g for g in raw["gear"]}
    m = raw["defaults"]["module"]
    t = read_spec(REFERENCE)
    by = {g.name: g for g in t.gears}
    for mesh in t.meshes:
        a = m * (gears[mesh.gear_a]["teeth"] + gears[mesh.gear_b]["teeth"]) / 2
        ca, cb = by[mesh.gear_a].centre, by[mesh.gear_b].centre
        assert math.hypot(ca[0] - cb[0], ca[1] - cb[1]) == pytest.approx(a, abs=1e-12)
        j = 2 / 3 * (0.06 + 0.0005 * a * 1e3 + 0.03 * m * 1e3) * 1e-3
        assert mesh.backlash == pytest.approx(j, rel=1e-12)

    def blank_mass(g):
        d = m * g["teeth"]
        return 7850 * math.pi / 4 * (d * d - g["bore"] ** 2) * g["face_width"]
    hub = gears["idler1b"]
    for name, g in gears.items():
        if "shaft" in g:
            continue
        on_bearing = blank_mass(g) + sum(blank_mass(r) for r in gears.values()
                                         if r.get("shaft") == name)
        c = 2 * g["bearing_damping_ratio"] * math.sqrt(g["bearing_stiffness"] * on_bearing)
        assert by[name].bearing_damping == pytest.approx(c, rel=1e-12)
    D, d, L = hub["shaft_tube"]
    assert by["idler1b"].shaft_stiffness == pytest.approx(
        80e9 * math.pi * (D ** 4 - d ** 4) / 32 / L, rel=1e-12)


def _line(text: str, needle: str) -> int:
    return text[:text.index(needle)].count("\n") + 1


REF_TEXT = REFERENCE.read_text() if REFERENCE.exists() else ""


@pytest.mark.parametrize("old, new, key_line, expected", [
    ('gear = "cam"\ndiameter', 'gear = "cams"\ndiameter', 'gear = "cams"',
     "[camshaft]: gear: no gear named 'cams'; did you mean 'cam'?"),
    ("cylinders = [3, 4]", "cylinders = [3, 5]", "segments = [",
     "camshaft segment 'camshaft_34': cylinder 5 is already carried by another segment"),
    ("valve_lift = 14.0e-3", "valve_lift = 14.0", "valve_lift = 14.0",
     "valve #1: valve_lift 14 m is implausible; was it given in mm?"),
    ("valve_mass = 0.16", "valve_mas = 0.16", "valve_mas = 0.16",
     "valve #2: unknown key 'valve_mas'; did you mean 'valve_mass'?"),
    ("spring_rate = 45e3", "spring_rate = -45e3", "spring_rate = -45e3",
     "[valvetrain]: 'spring_rate' must be > 0 N/m, got -45000.0"),
    ("spring_rate = 45e3", "spring_rte = 45e3", "spring_rte = 45e3",
     "[valvetrain]: unknown key 'spring_rte'; did you mean 'spring_rate'?"),
    ("[[valve]]\nkind = \"in\"", "[[valve]]\nkind = \"in\"\nspring_rate = 0",
     "spring_rate = 0",
     "valve #1: 'spring_rate' must be > 0 N/m, got 0.0"),
    ("firing_order = [1, 5, 3, 6, 2, 4]", "firing_order = [1, 5, 3, 6, 2]", "firing_order",
     "[valvetrain]: 'firing_order' must list each cylinder the camshaft carries (1, 2, 3, 4, "
     "5, 6) once, got [1, 5, 3, 6, 2]"),
    ("seat_stiffness = 3.0e8", "# seat_stiffness = 3.0e8", "[[valve]]",
     "valve #1: needs 'seat_stiffness' (here or in [valvetrain])"),
    ("shaft_tube = [0.080, 0.050, 0.040]", "shaft_tube = [0.050, 0.080, 0.040]", "shaft_tube",
     "gear 'idler1b': 'shaft_tube' must be [outer, inner, length] in m with outer > inner "
     ">= 0 and length > 0, got [0.05, 0.08, 0.04]"),
    ("bearing_damping_ratio = 0.20   # of the mass", "bearing_damping_ratio = 0.2\n"
     "bearing_damping = 100 # of the mass", "bearing_damping_ratio = 0.2\n",
     "gear 'idler1a': give bearing_damping or bearing_damping_ratio, not both"),
])
def test_bad_values_in_the_valvetrain_sections_name_file_line_and_key(tmp_path, old, new,
                                                                       key_line, expected):
    assert old in REF_TEXT
    text = REF_TEXT.replace(old, new, 1)
    path = tmp_path / "engine.toml"
    path.write_text(text)
    assert message(path) == f"engine.toml:{_line(text, key_line)}: {expected}"


I4_SEGMENTS = """segments = [{ name = "camshaft_34", length = 0.22, cylinders = [3, 4] },
            { name = "camshaft_12", length = 0.32, cylinders = [1, 2] }]"""


def test_another_engine_with_a_camshaft_builds_from_its_spec(tmp_path):
    """A four-cylinder variant of the reference spec (two camshaft segments, firing order
    1-3-4-2) builds with the same writer: 8 valve groups, each cam phased by its firing angle
    (cam_phase = (720/4 k + lobe centre)/2 - 180 mod 360, the lift tables' nose at 180 deg),
    a valve on its base circle at the seated statics solved here (rocker: -k_c y - (k_c +
    k_l) r = F_0; valve: -(k_s + k_seat) y + k_l r = P - F_0), the camshaft at half the
    crank's speed."""
    import re
    import shutil
    import tomllib
    (tmp_path / ".engine-model-root").touch()
    (tmp_path / "urdf").mkdir()
    (tmp_path / "torques").mkdir()
    committed = REFERENCE.parents[1] / "torques"
    for name in ("cam_intake.csv", "cam_exhaust.csv", "fip_1200.csv", "coolant_1200.csv",
                 "crank_speed_1200.csv", "gas_exhaust_1200.csv"):
        shutil.copy(committed / name, tmp_path / "torques" / name)
    start = REF_TEXT.index("segments = [")
    end = REF_TEXT.index("}]", start) + 2
    text = (REF_TEXT[:start] + I4_SEGMENTS + REF_TEXT[end:]).replace(
        "firing_order = [1, 5, 3, 6, 2, 4]", "firing_order = [1, 3, 4, 2]")
    spec = tmp_path / "urdf" / "i4.toml"
    spec.write_text(text)
    urdf = engine_build_urdf(spec)
    model = em.load_model(_write(tmp_path / "urdf" / "i4.urdf", urdf))
    assert pin.buildModelFromXML(urdf).nv == 9 * 3 + 1 + 2 + 8 * 2 == len(model.joint_names)
    raw = tomllib.loads(text)
    centre = {v["kind"]: v["lobe_centre"] for v in raw["valve"]}
    firing = {1: 0.0, 3: 180.0, 4: 360.0, 2: 540.0}
    phases = dict(re.findall(r'name="(cyl\d_\w+)_cam".*?cam_phase="([^"]+)"', urdf))
    assert len(phases) == 8
    for name, phase in phases.items():
        cyl, kind = int(name[3]), name.split("_")[1]
        assert float(phase) == pytest.approx(((firing[cyl] + centre[kind]) / 2 - 180) % 360,
                                             abs=1e-9)
    vt = raw["valvetrain"]
    kc = vt["cam_contact_stiffness"] / vt["rocker_ratio"] ** 2
    kl, kseat, F0 = vt["link_stiffness"], vt["seat_stiffness"], vt["adjuster_force"]
    ks, P = 2 * vt["spring_rate"], 2 * vt["spring_preload"]
    y, _ = np.linalg.solve([[-kc, -(kc + kl)], [-(ks + kseat), kl]], [F0, P - F0])
    seated = [float(v) for v in re.findall(r'_valve" position="([^"]+)" velocity="0"', urdf)]
    assert seated and all(v == pytest.approx(y, rel=1e-8) for v in seated)   # 9 digits written
    w = dict(re.findall(r'joint="(\w+_rot)"[^>]*velocity="([^"]+)"', urdf))
    assert float(w["camshaft_12_rot"]) == pytest.approx(float(w["crank_rot"]) / 2, rel=1e-11)


def test_the_train_layer_refuses_a_camshaft_and_says_who_builds_it(tmp_path):
    """A camshaft spec is never loaded without its valvetrain: the reader (and its
    build_urdf) refuse it in one line that says how to build it; the build command builds
    it with the reference engine's builder, and the URDF then loads."""
    path = tmp_path / "engine.toml"
    path.write_text(REF_TEXT)
    expected = (f"engine.toml:{_line(REF_TEXT, '[camshaft]')}: [camshaft]: a spec with a "
                "camshaft is built, then its URDF loaded: engine-model build engine.toml -o "
                "engine.urdf (the valves' static initial state needs "
                "engine_model.reference_engine.build_urdf)")
    with pytest.raises(SpecError) as info:
        build_urdf(path, shown=path.name)
    assert str(info.value) == expected
    with pytest.raises(SpecError) as info:
        em.load_model(REFERENCE)
    assert "a spec with a camshaft is built, then its URDF loaded" in str(info.value)


# --- a spec read directly, and the build command (issue 15) --------------------------------
def test_a_spec_loads_directly_as_its_built_urdf(spec):
    """load_model(SPEC.toml) reads the URDF the build writes, as if it stood beside the
    spec: the same description but for the file's name and hash, and the same run."""
    from click.testing import CliRunner
    from engine_model.cli import main
    path = spec(FOUR)
    out = path.with_name("four.urdf")
    result = CliRunner().invoke(main, ["build", str(path), "-o", str(out)])
    assert result.exit_code == 0, result.output
    assert result.output == f"wrote {out}: 4 gears, 3 meshes, 2 loads " \
        f"({len(out.read_text().splitlines())} lines)\n"
    pm = pin.buildModelFromXML(out.read_text())          # Pinocchio reads it as it is
    assert pm.nq == 16
    direct, built = em.load_model(path), em.load_model(out)
    assert direct.path == str(path) and direct.urdf == out.read_text()
    import hashlib
    assert direct.sha256 == hashlib.sha256(path.read_bytes()).hexdigest() != built.sha256
    a = em.simulate(direct, 0.005, backend="scipy", rtol=1e-10)
    b = em.simulate(built, 0.005, backend="scipy", rtol=1e-10)
    # one URDF text read twice: the same equations, the same arithmetic
    assert np.array_equal(a.t, b.t) and np.array_equal(a.positions, b.positions)
    assert a.stats["contact_changes"] == b.stats["contact_changes"]


def test_spec_tables_are_read_from_the_spec_folder_and_rewritten_for_the_output(spec, tree):
    text = FOUR.replace('torque = 15', 'file = "../torques/generic_t1.csv"\nscale = 0.2')
    path = spec(text)
    model = em.load_model(path)
    assert [ref for ref, _ in model.referenced_files] == ["../torques/generic_t1.csv"]
    (tree.root / "out").mkdir()
    from click.testing import CliRunner
    from engine_model.cli import main
    out = tree.root / "out" / "deep.urdf"
    assert CliRunner().invoke(main, ["build", str(path), "-o", str(out)]).exit_code == 0
    assert 'file="../torques/generic_t1.csv"' in out.read_text()
    assert em.load_model(out).referenced_files == model.referenced_files


def test_spec_errors_and_a_bad_layout_stop_the_build_and_leave_no_file(spec):
    from click.testing import CliRunner
    from engine_model.cli import main
    path = spec(FOUR.replace('teeth = 60', 'teth = 60'))
    out = path.with_name("bad.urdf")
    result = CliRunner().invoke(main, ["build", str(path), "-o", str(out)])
    assert result.exit_code == 2 and not out.exists()
    assert result.stderr == (f"engine-model: error: {path}:21: gear 'idler': unknown key "
                             f"'teth'; did you mean 'teeth'?\n")
    # a pump placed by hand inside the idler's base circle: the layout check names the spec
    path = spec(FOUR.replace('mesh_with = "idler"\nangle = 150', 'at = [0, 0.26]')
                + '\n[[mesh]]\ngears = ["idler", "pump"]\n')
    result = CliRunner().invoke(main, ["build", str(path), "-o", str(out)])
    assert result.exit_code == 2 and not out.exists()
    line = next(i for i, t in enumerate(path.read_text().splitlines(), 1) if t.startswith("gears"))
    assert result.stderr == (f"engine-model: error: {path}:{line}: mesh 'idler_pump' (gears "
                             f"'idler' and 'pump'): the frames put the centres 116 mm apart, "
                             f"the gear data imply 162 mm, inside the sum of the base radii "
                             f"({0.162 * math.cos(math.radians(20)) * 1e3:.6g} mm): the teeth "
                             f"cannot mesh\n")


def test_the_medium_duty_example_loads_and_runs():
    root = Path(__file__).resolve().parents[1]
    model = em.load_model(root / "urdf" / "medium_duty_i4.toml")
    assert [g.link for g in model.gears] == ["crank", "idler", "cam", "fip", "compressor",
                                             "oil_pump"]
    assert model.speed_rpm == 1800
    run = em.simulate(model, 0.005, backend="scipy")
    assert run.success
    # the crank follows the spec's firing harmonics [[2, 2.4, 0], [4, 0.5, 30]] (rad/s);
    # the table's spline error is below 1e-9 of 2.9 rad/s (engine_model/model.py)
    theta = run.q("crank_rot")
    expected = 1800 * math.pi / 30 + 2.4 * np.cos(2 * theta) + 0.5 * np.cos(
        4 * theta - math.radians(30))
    assert np.abs(run.v("crank_rot") - expected).max() <= 2.9e-9 + 1e-13
