"""Rattle remedies from the TOML train spec (issue 17): ``scissor = {...}`` and
``journal = {...}`` on a ``[[gear]]``.

The scissor pair built from the spec is checked against the hand-written scissor URDF of
tests/test_remedies.py (the same gears: base radius 0.05 m, 30 teeth, inertias 0.0025 and
0.0005 kg m^2, mesh 1e8 N/m, backlash 2e-4 m, spring 100 N m/rad): the module
m = 2 r_b / (z cos 20 deg) gives the same base radius, and without bearings the auto line of
action gives the hand-written d = r_b (theta_crank + theta_fip) (docs/model-format.md), so the
two models are one model up to round-off. Its statics against the closed form of
test_remedies (equal and opposite tooth forces preload / r_b, corrected by the spring's k_s q),
its rattle against the preload.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

import engine_model as em
from engine_model.equilibrium import static_equilibrium
from engine_model.rhs import RightHandSide
from engine_model.spec import SpecError, build_urdf, read_spec
from engine_model.system import build_system

from test_remedies import HALF_B, K_MESH, K_SCISSOR, R_B, scissor_urdf

MODULE = 2 * R_B / (30 * math.cos(math.radians(20.0)))     # base radius R_B at 30 teeth
SPEED = 50.0                                                 # rad/s of the crank
# a solid steel disc of the pitch diameter, 20 mm wide: rho pi/4 d^2 b d^2 / 8
STEEL_HALF = 7850 * math.pi / 4 * (30 * MODULE) ** 4 * 0.02 / 8
SCISSOR = "{ preload = 20, stiffness = 100, inertia = 0.0005, damping = 0.01 }"

PAIR = f"""\
[train]
name = "scissor_pair"

[defaults]
module = {MODULE!r}
face_width = 0.02

[[gear]]
name = "crank"
teeth = 30
at = [0, 0]
bearings = false
mass = 1
inertia = 0.0025

[[gear]]
name = "fip"
teeth = 30
mesh_with = "crank"
angle = 0
bearings = false
mass = 1
inertia = 0.0025
scissor = {SCISSOR}

[[mesh]]
gears = ["crank", "fip"]
stiffness = {K_MESH!r}
damping = 1000
backlash = {2 * HALF_B!r}

[drive]
gear = "crank"
speed_rpm = {SPEED * 60 / (2 * math.pi)!r}

[[load]]
name = "T"
gear = "fip"
mean = 0
harmonics = [[12, 10, 0]]
"""


def line_of(text: str, needle: str) -> int:
    return next(n for n, t in enumerate(text.splitlines(), 1) if needle in t)


def built(tmp_path, text: str = PAIR, name: str = "pair.toml"):
    path = tmp_path / name
    path.write_text(text)
    out = path.with_suffix(".urdf")
    out.write_text(build_urdf(path, out))
    return em.load_model(out)


def hand_written(tmp_path, preload=20.0, amplitude=0.0):
    path = tmp_path / "hand.urdf"
    path.write_text(scissor_urdf(preload, amplitude))
    return em.load_model(path)


def static_forces(model):
    sys_ = build_system(model)
    phi, state = static_equilibrium(sys_)
    x = sys_.initial_state()
    x[:sys_.nv] = phi
    _, F, *_ = RightHandSide(sys_, state).forces(0.0, x)
    names = list(sys_.mesh_names)
    return sys_, phi, dict(zip(names, state)), dict(zip(names, F))


# --- scissor ---------------------------------------------------------------------------
def test_spec_scissor_writes_the_half_the_spring_and_the_one_flank_mesh(tmp_path):
    """The builder's choice, read back: the half on fip's axis on its own continuous joint,
    the same teeth, inertia as given, mass of a uniform disc of the pitch diameter with that
    inertia, 8 J / d^2 (no bore); the half's mesh on the back flank (fip is driven by the
    crank turning counter-clockwise: the load presses the drive flank), the main mesh on
    both; the spring's preload turning the half towards d < 0 (positive)."""
    model = built(tmp_path)
    joints = {j.name: j for j in model.joints}
    twist = joints["fip_scissor"]
    assert (twist.type, twist.parent, twist.child) == ("continuous", "fip", "fip_half")
    gears = {g.link: g for g in model.gears}
    assert gears["fip_half"].teeth == 30
    assert gears["fip_half"].base_radius == pytest.approx(R_B, rel=1e-15)
    link = next(l for l in model.bodies.links if l.name == "fip_half")
    assert link.inertia[5] == 0.0005
    d = MODULE * 30
    assert link.mass == pytest.approx(8 * 0.0005 / d ** 2, rel=1e-15)
    meshes = {m.name: m for m in model.meshes}
    assert meshes["crank_fip"].flanks == "both"
    assert meshes["crank_fip_half"].flanks == "back"
    assert (meshes["crank_fip_half"].gear_a, meshes["crank_fip_half"].gear_b) == (
        "crank", "fip_half")
    (spring,) = model.springs
    assert (spring.joint, spring.stiffness, spring.damping, spring.preload) == (
        "fip_scissor", 100.0, 0.01, 20.0)


def test_spec_scissor_equals_the_hand_written_scissor_to_round_off(tmp_path):
    """The two models as the solver sees them (by joint and mesh name): mass matrix, mesh
    rows on both flanks, stiffness, damping, backlash, flanks, springs. Round-off: the base
    radius z m cos(alpha) / 2 and the auto line of action's cos/sin are a few ulp off the
    hand-written 0.05 and (0, 1, 0); 1e-13 relative is far above, a wrong sign or radius
    (the only ways the builder can go wrong) is order 1."""
    a, b = build_system(built(tmp_path)), build_system(hand_written(tmp_path))
    order = [b.joint_names.index(n) for n in a.joint_names]
    assert sorted(a.joint_names) == sorted(b.joint_names)
    mesh = [list(b.mesh_names).index(n) for n in a.mesh_names]
    assert sorted(a.mesh_names) == sorted(b.mesh_names)
    np.testing.assert_allclose(a.mass_matrix, b.mass_matrix[np.ix_(order, order)], rtol=1e-13)
    for key in ("mesh_jacobian", "mesh_jacobian_back"):
        np.testing.assert_allclose(getattr(a, key)[:len(mesh)],
                                   getattr(b, key)[np.ix_(mesh, order)], rtol=1e-13,
                                   atol=1e-13 * R_B)
    for key in ("mesh_stiffness", "mesh_damping", "mesh_half_backlash"):
        np.testing.assert_allclose(getattr(a, key)[:len(mesh)], getattr(b, key)[mesh],
                                   rtol=1e-13)
    for key in ("mesh_two_sided", "mesh_drive_flank"):
        np.testing.assert_array_equal(getattr(a, key)[:len(mesh)], getattr(b, key)[mesh])
    for key in ("spring_stiffness", "spring_damping", "spring_preload"):
        np.testing.assert_array_equal(getattr(a, key), getattr(b, key))


def test_spec_scissor_static_preload_gives_equal_and_opposite_tooth_forces(tmp_path):
    """Static, no load: F_main = -F_half = (T_p + k_s q) / r_b with the twist
    q = -(2 b + 2 T_p / (k r_b)) / (r_b (1 + 2 k_s / (k r_b^2))) (test_remedies' derivation),
    preload / r_b = 400 N up to k_s q / r_b (2.1 %); 1e-9: far above the Newton steps'
    1e-13 (1 + |x|) of equilibrium.STEP_TOL, far below the 2.1 % correction. The hand-written
    model's static state agrees to the same tolerance."""
    preload = 20.0
    sys_, phi, state, force = static_forces(built(tmp_path))
    assert state == {"crank_fip": 1, "crank_fip_half": -1}
    twist = -(2 * HALF_B + 2 * preload / (K_MESH * R_B)) / (
        R_B * (1 + 2 * K_SCISSOR / (K_MESH * R_B ** 2)))
    expected = (preload + K_SCISSOR * twist) / R_B
    assert force["crank_fip"] == pytest.approx(expected, rel=1e-9)
    assert force["crank_fip_half"] == pytest.approx(-expected, rel=1e-9)
    assert phi[sys_.joint_names.index("fip_scissor")] == pytest.approx(twist, rel=1e-9)
    assert abs(expected - preload / R_B) < 0.025 * preload / R_B
    _, _, hand_state, hand_force = static_forces(hand_written(tmp_path))
    assert hand_state == state
    for name in force:
        assert force[name] == pytest.approx(hand_force[name], rel=1e-9)


def impacts(run, mesh, t0):
    ev = run.contact_events(mesh)
    return int(np.sum(ev.is_impact & (ev.t >= t0)))


@pytest.mark.parametrize("amplitude, rattles", [(10.0, False), (40.0, True)])
def test_spec_scissor_preload_above_the_load_fluctuation_stops_the_rattle(tmp_path, amplitude,
                                                                          rattles):
    """T_p = 20 N m against a load of order 12 of fip (95.5 Hz at 50 rad/s, 1/17 of the
    mesh's 1.6 kHz: quasi-static, test_remedies). 10 N m: both flanks stay loaded, no
    contact change after the start. 40 N m: F_main r_b = T_p + T(t) goes negative, the main
    half leaves its loaded flank and strikes back and forth across its backlash (impacts on
    the main half's mesh, on both flanks), while the free half stays pressed on its flank:
    its tooth force (T_p + k_s q) / r_b stays positive, as k_s |q| <= k_s 2 b / r_b = 0.4 N m
    is far below T_p (its inertia is too small to lift it at 95 Hz)."""
    text = PAIR.replace("harmonics = [[12, 10, 0]]", f"harmonics = [[12, {amplitude!r}, 0]]")
    run = em.simulate(built(tmp_path, text), initial="static", t_end=0.05, rtol=1e-9)
    if rattles:
        main = run.contact_events("crank_fip")
        late = main.is_impact & (main.t >= 0.01)
        assert late.sum() > 0 and set(main.after[late]) == {-1, 1}
        assert np.all(run.mesh_state("crank_fip_half") == -1)
    else:
        assert impacts(run, "crank_fip", 0.0) == impacts(run, "crank_fip_half", 0.0) == 0
        assert np.all(run.mesh_state("crank_fip_half") == -1)
        assert np.all(run.mesh_state("crank_fip") == 1)


@pytest.mark.parametrize("value, key, message", [
    ("{ preload = -20, stiffness = 100, inertia = 0.0005 }", "scissor",
     "scissor: 'preload' must be > 0 N m, got -20.0"),
    ("{ preload = 20, stiffnes = 100, inertia = 0.0005 }", "scissor",
     "scissor: unknown key 'stiffnes'; did you mean 'stiffness'?"),
    ("{ preload = 20, stiffness = 100 }", "scissor", "scissor: needs 'inertia'"),
    ("{ preload = 20, stiffness = 100, inertia = 0.0005, damping = -1 }", "scissor",
     "scissor: 'damping' must be >= 0 N m s/rad, got -1.0"),
    ("{ preload = 20, stiffness = 100, inertia = 5 }", "scissor",
     "scissor: 'inertia' 5 kg m^2 is that of a steel half at least as wide as the gear "
     f"({STEEL_HALF:.6g} kg m^2 at the face width 20 mm); the half is the thinner part"),
    ("20", "scissor", "'scissor' must be a table { preload = N m, stiffness = N m/rad, "
                      "inertia = kg m^2 }"),
])
def test_bad_scissor_values_name_file_line_and_key(tmp_path, value, key, message):
    text = PAIR.replace(SCISSOR, value)
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(SpecError) as info:
        read_spec(path, shown="bad.toml")
    assert str(info.value) == f"bad.toml:{line_of(text, 'scissor = ')}: gear 'fip': {message}"


def test_scissor_without_a_drive_is_refused_in_one_line(tmp_path):
    text = PAIR[:PAIR.index("[drive]")]
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(SpecError) as info:
        read_spec(path, shown="bad.toml")
    assert str(info.value) == (f"bad.toml:{line_of(text, 'scissor = ')}: gear 'fip': scissor: "
                               f"needs a [drive]: which flank the load presses follows the "
                               f"power flow from the drive gear")


IDLER = """\
[train]
name = "journal_pair"

[defaults]
module = 0.003
face_width = 0.025
backlash = 100e-6
bearing_stiffness = 2e8
damping_ratio = 0.1

[[gear]]
name = "crank"
teeth = 36
at = [0, 0]

[[gear]]
name = "idler"
teeth = 48
bore = 0.04
mesh_with = "crank"
angle = 90
journal = JOURNAL

[drive]
gear = "crank"
speed_rpm = 1200

[[load]]
name = "drag"
gear = "idler"
torque = 5
"""
JOURNAL = ("{ clearance = 50e-6, viscosity = 0.01, length = 0.02, diameter = 0.04, "
           "contact_stiffness = 1e9, contact_damping = 200 }")


def test_spec_journal_replaces_the_bearing_springs_by_the_journal_element(tmp_path):
    """Built and loaded: one <em:journal> on idler_x idler_y with the given numbers (film
    speed of idler_rot), no <em:bearing> left on those joints, the crank's kept."""
    model = built(tmp_path, IDLER.replace("JOURNAL", JOURNAL), "journal.toml")
    (journal,) = model.journals
    assert (journal.joint_x, journal.joint_y, journal.rotation) == ("idler_x", "idler_y",
                                                                    "idler_rot")
    assert (journal.clearance, journal.viscosity, journal.length, journal.diameter,
            journal.contact_stiffness, journal.contact_damping, journal.law) == (
        50e-6, 0.01, 0.02, 0.04, 1e9, 200.0, "short_bearing")
    assert sorted(b.joint for b in model.bearings) == ["crank_x", "crank_y"]
    assert "journal idler_x idler_y: clearance 50 um" in model.describe()
    dry = built(tmp_path, IDLER.replace("JOURNAL", "{ clearance = 50e-6, law = \"none\", "
                                        "contact_stiffness = 1e9 }"), "dry.toml")
    assert (dry.journals[0].law, dry.journals[0].contact_damping) == ("none", 0.0)


@pytest.mark.parametrize("change, key, message", [
    ((JOURNAL, JOURNAL.replace("clearance = 50e-6", "clearance = 50")), "journal",
     "journal: 'clearance' 50 m is implausible for a bushing (25-75 um); was it given in um "
     "or mm?"),
    ((JOURNAL, JOURNAL.replace("viscosity", "viscosty")), "journal",
     "journal: unknown key 'viscosty'; did you mean 'viscosity'?"),
    ((JOURNAL, JOURNAL.replace("contact_damping = 200", "law = \"none\"")), "journal",
     "journal: 'viscosity' needs law = \"short_bearing\""),
    ((JOURNAL, JOURNAL.replace("contact_damping = 200", "law = \"petroff\"")), "journal",
     "journal: 'law' must be one of none, short_bearing, got 'petroff'"),
    ((JOURNAL, JOURNAL.replace("diameter = 0.04", "diameter = 0.2")), "journal",
     "journal: 'diameter' 0.2 m does not fit inside the gear (root diameter about 0.1365 m)"),
    ((JOURNAL, JOURNAL.replace("contact_stiffness = 1e9", "contact_stiffness = 0")), "journal",
     "journal: 'contact_stiffness' must be > 0 N/m, got 0.0"),
    (("journal = {", "bearings = false\njournal = {"), "journal",
     "journal: needs a gear on its own bearings (free x, y joints); this gear has "
     "bearings = false"),
    (("journal = {", "bearing_stiffness = 1e8\njournal = {"), "bearing_stiffness = 1e8",
     "'bearing_stiffness': the journal replaces the bearing springs; give one of them"),
])
def test_bad_journal_values_name_file_line_and_key(tmp_path, change, key, message):
    text = IDLER.replace("JOURNAL", JOURNAL).replace(*change)
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(SpecError) as info:
        read_spec(path, shown="bad.toml")
    needle = key if "=" in key else key + " = "
    assert str(info.value) == f"bad.toml:{line_of(text, needle)}: gear 'idler': {message}"


def test_journal_on_a_compound_gear_is_refused_in_one_line(tmp_path):
    text = IDLER.replace("JOURNAL", JOURNAL).replace('[drive]', '''[[gear]]
name = "idler_b"
teeth = 30
shaft = "idler"
plane = 2
journal = { clearance = 50e-6, law = "none", contact_stiffness = 1e9 }

[drive]''')
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(SpecError) as info:
        read_spec(path, shown="bad.toml")
    line = line_of(text, 'journal = { clearance = 50e-6, law')
    assert str(info.value) == (f"bad.toml:{line}: gear 'idler_b': journal: a compound gear "
                               f"sits on the bearings of its shaft's gear 'idler'; put the "
                               f"journal there")


def test_check_lists_the_scissor_with_its_static_tooth_forces(tmp_path):
    """``check`` of the spec itself: the half, the spring and, per partner, the flanks and
    the static tooth force preload / r_b = 20 / 0.05 = 400 N on each."""
    from click.testing import CliRunner
    from engine_model.cli import main
    path = tmp_path / "pair.toml"
    path.write_text(PAIR)
    out = CliRunner().invoke(main, ["check", str(path)])
    assert out.exit_code == 0, out.output
    assert ("scissor on fip: half fip_half on fip_scissor, preload 20 N m, spring 100 N m/rad, "
            "0.01 N m s/rad") in out.stdout
    assert (f"crank_fip_half (fip_half, back flank) against crank_fip (fip, drive flank): static "
            f"tooth force {20 / R_B:.6g} N on each, equal and opposite") in out.stdout


# --- the reference engine (a camshaft spec: engine_model.reference_engine's writer) -------
REMEDIES = {
    'note = "FIP shaft, two-lobe cam, coupling"':
        "scissor = { preload = 30, stiffness = 200, inertia = 5e-4, damping = 0.02 }",
    'note = "idler 3"':
        "journal = { clearance = 50e-6, viscosity = 0.01, length = 0.02, diameter = 0.045, "
        "contact_stiffness = 1e9, contact_damping = 200 }",
    'note = "camshaft gear (camshaft: own bodies)"':
        "absorber = { count = 4, mass = 0.1, pivot_radius = 0.06, length = 0.015 }",
}


def test_reference_engine_builds_the_remedies_of_its_spec(tmp_path):
    """urdf/timing_train_i6.toml with a scissor on the FIP gear, a journal on idler 3 (its
    bearing springs dropped) and an absorber on the cam gear, built by the reference
    engine's writer: each is in the model, and its quasi-static initial state puts the
    scissor half on its flank. Reference for the flanks: fip is gear_b of idler1_fip and
    turns counter-clockwise (omega > 0), driven, so the mesh's torque on it, -r_b F, is > 0:
    F < 0, the back flank for the main half, the drive flank (+1) for the half."""
    import shutil
    from engine_model.reference_engine import build_urdf as build_engine
    from engine_model.rhs import kinematics
    from engine_model.physics.contact import contact_state
    from conftest import ROOT
    shutil.copytree(ROOT / "torques", tmp_path / "torques")
    (tmp_path / "urdf").mkdir()
    (tmp_path / ".engine-model-root").touch()
    text = (ROOT / "urdf" / "timing_train_i6.toml").read_text()
    for anchor, key in REMEDIES.items():
        assert anchor in text
        text = text.replace(anchor, f"{key}\n{anchor}")
    text = text.replace("bearing_stiffness = 2.5e8      # hydrodynamic journal bearing\n"
                        "bearing_damping_ratio = 0.20\njournal", "journal")
    spec = tmp_path / "urdf" / "remedies.toml"
    spec.write_text(text)
    out = spec.with_suffix(".urdf")
    out.write_text(build_engine(spec, out))
    model = em.load_model(out)
    meshes = {m.name: m for m in model.meshes}
    assert meshes["idler1_fip_half"].flanks == "drive"
    assert (meshes["idler1_fip_half"].gear_a, meshes["idler1_fip_half"].gear_b) == (
        "idler1a_gear", "fip_half")
    assert {j.name: j.parent for j in model.joints}["fip_scissor"] == "fip_gear"
    assert [(s.joint, s.preload) for s in model.springs if s.joint == "fip_scissor"] == [
        ("fip_scissor", -30.0)]
    (journal,) = model.journals
    assert (journal.joint_x, journal.joint_y, journal.clearance) == ("idler3_x", "idler3_y",
                                                                     50e-6)
    assert not {"idler3_x", "idler3_y"} & {b.joint for b in model.bearings}
    (absorber,) = model.absorbers
    assert (absorber.gear, absorber.count) == ("cam_gear", 4)
    free = model.replace(journals=())          # the journal's dynamics do not run yet
    sys_ = build_system(free)
    k = kinematics(sys_, 0.0, sys_.initial_state())
    state = dict(zip(sys_.mesh_names, contact_state(
        k.d, k.d_back, sys_.mesh_half_backlash, sys_.mesh_two_sided, sys_.mesh_drive_flank)))
    assert (state["idler1_fip"], state["idler1_fip_half"]) == (-1, 1)


def test_scissor_on_the_drive_gear_takes_the_same_flanks_of_the_mesh(tmp_path):
    """The loaded flank is the mesh's, whoever carries the scissor: on the crank (the drive
    gear, turning counter-clockwise, driving fip) the load presses the drive flank
    (F > 0: the mesh torque -r_a F on the crank opposes its rotation), so the crank's half
    also takes the back flank, with the same static tooth forces as fip's half (the pair
    is symmetric: equal radii and mesh; the crank is held by its drive)."""
    text = PAIR.replace(f"scissor = {SCISSOR}\n", "").replace(
        "bearings = false\nmass = 1\ninertia = 0.0025\n\n[[gear]]\nname = \"fip\"",
        f"bearings = false\nmass = 1\ninertia = 0.0025\nscissor = {SCISSOR}\n\n[[gear]]\n"
        f"name = \"fip\"")
    model = built(tmp_path, text, "crank.toml")
    assert {m.name: m.flanks for m in model.meshes} == {"crank_fip": "both",
                                                        "crank_fip_half": "back"}
    assert {m.name: (m.gear_a, m.gear_b) for m in model.meshes}["crank_fip_half"] == (
        "crank_half", "fip")
    _, _, state, force = static_forces(model)
    _, _, fip_state, fip_force = static_forces(built(tmp_path))
    assert state == fip_state == {"crank_fip": 1, "crank_fip_half": -1}
    for name in force:
        assert force[name] == pytest.approx(fip_force[name], rel=1e-9)
