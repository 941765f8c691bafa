"""Every bad input gets one exact line naming file, line and thing; exit 2; no traceback;
no output file. The cases are the ones listed in docs/model-format.md#errors."""
from __future__ import annotations

import os
import subprocess
import sys
import time

import numpy as np
import pytest
from click.testing import CliRunner

import engine_model as em
from engine_model.cli import main

from conftest import ROOT

SRC = "gear_pair_backlash.urdf"
MESH = '<em:mesh name="mesh" gear_a="gear1" gear_b="gear2" stiffness="124091320" damping="1485"'
LOAD_T1 = '<em:load name="T1" joint="gear1_rot" file="../torques/generic_t1.csv" scale="1"/>'


def cli(*args):
    result = CliRunner().invoke(main, [str(a) for a in args])
    return result.exit_code, result.stdout, result.stderr


def assert_error(path, expected, *, line=None, command=("check",)):
    code, out, err = cli(*command, path)
    where = f"{path}:{line}: " if line else f"{path}: "
    assert err == f"engine-model: error: {where}{expected}\n", err
    assert code == 2
    assert "Traceback" not in out + err


def line_of(path, needle):
    for number, text in enumerate(path.read_text().splitlines(), start=1):
        if needle in text:
            return number
    raise AssertionError(needle)


# --- XML --------------------------------------------------------------------------------
def test_truncated_xml(tree):
    lines = (ROOT / "urdf" / SRC).read_text().splitlines(keepends=True)
    path = tree.write("cut.urdf", "".join(lines[:30]))
    assert_error(path, "malformed XML: no element found", line=31)


def test_mismatched_tag(tree):
    path = tree.variant(SRC, "bad.urdf", ("</link>\n  <joint name=\"gear1_y\"",
                                          "</lnk>\n  <joint name=\"gear1_y\""))
    assert_error(path, "malformed XML: mismatched tag", line=line_of(path, "</lnk>"))


BOMB = """<?xml version="1.0"?>
<!DOCTYPE robot [
 <!ENTITY lol "lol">
 <!ENTITY lol2 "&lol;&lol;&lol;&lol;&lol;&lol;&lol;&lol;&lol;&lol;">
 <!ENTITY lol3 "&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;">
 <!ENTITY lol9 "&lol3;&lol3;&lol3;&lol3;&lol3;&lol3;&lol3;&lol3;&lol3;&lol3;">
]>
<robot name="&lol9;"><link name="world"/></robot>
"""


def test_entity_bomb_is_refused_fast(tree):
    path = tree.write("bomb.urdf", BOMB)
    start = time.perf_counter()
    assert_error(path, "XML entity declarations are not allowed (entity 'lol')", line=3)
    assert time.perf_counter() - start < 1.0


def test_external_entity_is_refused(tree):
    path = tree.write("xxe.urdf", '<?xml version="1.0"?>\n<!DOCTYPE robot [<!ENTITY xxe SYSTEM '
                      '"file:///etc/passwd">]>\n<robot name="&xxe;"><link name="w"/></robot>\n')
    assert_error(path, "XML entity declarations are not allowed (entity 'xxe')", line=2)


def test_external_dtd_is_refused(tree):
    path = tree.write("dtd.urdf", '<?xml version="1.0"?>\n<!DOCTYPE robot SYSTEM '
                      '"http://example.invalid/robot.dtd">\n<robot name="x"/>\n')
    assert_error(path, "external XML references are not allowed "
                       "('http://example.invalid/robot.dtd')", line=2)


def test_unknown_element_names_the_nearest_valid_one(tree):
    path = tree.variant(SRC, "bad.urdf", ("<em:mesh ", "<em:meshh "))
    assert_error(path, "unknown element <em:meshh>; did you mean <em:mesh>?",
                 line=line_of(path, "<em:meshh"))


def test_unknown_attribute_names_the_nearest_valid_one(tree):
    path = tree.variant(SRC, "bad.urdf", ('backlash="0.00015"', 'backlsh="0.00015"'))
    assert_error(path, "mesh 'mesh': unknown attribute 'backlsh'; did you mean 'backlash'?",
                 line=line_of(path, "<em:mesh"))


def test_other_format_version_is_refused(tree):
    path = tree.variant(SRC, "bad.urdf", ('xmlns:em="urn:engine-model:gear-train:1"',
                                          'xmlns:em="urn:engine-model:gear-train:7"'))
    assert_error(path, "unsupported engine_model format version 'urn:engine-model:gear-train:7' "
                       "(this version reads 'urn:engine-model:gear-train:1')",
                 line=line_of(path, "<em:gear"))


# --- references and names ---------------------------------------------------------------
def test_mesh_with_a_link_that_does_not_exist(tree):
    path = tree.variant(SRC, "bad.urdf", ('gear_b="gear2"', 'gear_b="gear9"'))
    assert_error(path, "mesh 'mesh': no link named 'gear9'", line=line_of(path, "<em:mesh"))


def test_load_on_a_joint_that_does_not_exist(tree):
    path = tree.variant(SRC, "bad.urdf", ('joint="gear2_rot" torque', 'joint="gear2_spin" torque'))
    assert_error(path, "load 'T2': no joint named 'gear2_spin'", line=line_of(path, 'name="T2"'))


def test_duplicate_mesh_name(tree):
    text = (ROOT / "urdf" / SRC).read_text()
    start = text.index("<em:mesh")
    end = text.index("/>", start) + 2
    path = tree.write("dup.urdf", text[:end] + "\n  " + text[start:end] + text[end:])
    lines = [n for n, t in enumerate(path.read_text().splitlines(), 1) if "<em:mesh" in t]
    assert_error(path, "duplicate mesh name 'mesh'", line=lines[1])


def test_duplicate_joint_name(tree):
    path = tree.variant(SRC, "bad.urdf", ('<joint name="gear2_y"', '<joint name="gear1_y"'))
    lines = [n for n, t in enumerate(path.read_text().splitlines(), 1)
             if '<joint name="gear1_y"' in t]
    assert_error(path, "duplicate joint name 'gear1_y'", line=lines[1])


def test_mesh_between_links_that_are_not_gears(tree):
    path = tree.variant(SRC, "bad.urdf", ('gear_b="gear2"', 'gear_b="gear2_carrier"'))
    assert_error(path, "mesh 'mesh': link 'gear2_carrier' is not a gear (it has no <em:gear>)",
                 line=line_of(path, "<em:mesh"))


def test_gear_in_no_mesh_is_a_warning(tree):
    text = (ROOT / "urdf" / SRC).read_text()
    start = text.index("<em:mesh")
    end = text.index("/>", start) + 2
    path = tree.write("nomesh.urdf", text[:start] + text[end:])
    code, out, err = cli("check", path)
    assert code == 0
    line = line_of(path, 'name="gear1"')
    assert f"engine-model: warning: {path}:{line}: gear 'gear1' is in no mesh\n" in err


def test_mesh_line_of_action_not_tangent(tree):
    path = tree.variant(SRC, "bad.urdf", ('<origin xyz="0.155430 0 0"/>',
                                          '<origin xyz="0.160000 0 0"/>'))
    assert_error(path, "mesh 'mesh': the line of action must be tangent to both base circles: "
                       "the centres are 0.16 m apart across it, the base radii add up to "
                       "0.15543 m", line=line_of(path, "<em:mesh"))


# --- numbers ----------------------------------------------------------------------------
@pytest.mark.parametrize("old, new, needle, message", [
    ('stiffness="124091320"', 'stiffness="-5"', "<em:mesh",
     "mesh 'mesh': stiffness must be > 0 N/m, got -5"),
    ('stiffness="124091320"', 'stiffness="0"', "<em:mesh",
     "mesh 'mesh': stiffness must be > 0 N/m, got 0"),
    ('backlash="0.00015"', 'backlash="-1e-05"', "<em:mesh",
     "mesh 'mesh': backlash must be >= 0 m, got -1e-05"),
    ('<em:bearing stiffness="5e+06"', '<em:bearing stiffness="0"', "<em:bearing stiffness=\"0\"",
     "bearing on joint 'gear1_y': stiffness must be > 0 N/m, got 0"),
    ('<mass value="0.75"/>', '<mass value="0"/>', '<mass value="0"/>',
     "link 'gear1': value must be > 0 kg, got 0"),
    ('izz="0.0009"', 'izz="-0.0009"', 'izz="-0.0009"',
     "link 'gear1': izz must be >= 0 kg m^2, got -0.0009"),
    ('damping="1485"', 'damping="abc"', "<em:mesh",
     "mesh 'mesh': damping must be a number, got 'abc'"),
    ('damping="1485"', 'damping="nan"', "<em:mesh", "mesh 'mesh': damping must be finite, got 'nan'"),
])
def test_bad_numbers(tree, old, new, needle, message):
    path = tree.variant(SRC, "bad.urdf", (old, new))
    assert_error(path, message, line=line_of(path, needle))


def test_zero_inertia_about_the_axis(tree):
    path = tree.variant(SRC, "bad.urdf", ('izz="0.0009"', 'izz="0"'))
    assert_error(path, "joint 'gear1_rot': the bodies it moves have zero inertia about its axis",
                 line=line_of(path, '<joint name="gear1_rot"'))


def test_backlash_given_in_micrometres_warns_of_the_unit_slip(tree):
    path = tree.variant(SRC, "bad.urdf", ('backlash="0.00015"', 'backlash="150"'))
    code, out, err = cli("check", path)
    line = line_of(path, "<em:mesh")
    assert code == 0
    assert (f"engine-model: warning: {path}:{line}: mesh 'mesh': backlash 150 m is implausible "
            f"for a gear mesh; was it given in um? (150 um = 0.00015 m)\n") in err


# --- torque tables ----------------------------------------------------------------------
def table_case(tree, content):
    (tree.root / "torques" / "t.csv").write_text(content)
    return tree.variant(SRC, "bad.urdf", ("generic_t1.csv", "t.csv"))


@pytest.mark.parametrize("content, message", [
    ("", "table is empty"),
    ("angle,torque\n0,1\n180,2\n360,1\n",
     "1: wrong header: expected 'angle_deg,torque_Nm', got 'angle,torque'"),
    ("angle_deg,torque_Nm\n0,1\n180,nan\n360,1\n", "3: non-finite value: '180,nan'"),
    ("angle_deg,torque_Nm\n0,1\n180,inf\n360,1\n", "3: non-finite value: '180,inf'"),
    ("angle_deg,torque_Nm\n0,1\n180,2\n90,3\n360,1\n",
     "4: angles must increase: 90 deg after 180 deg"),
    ("angle_deg,torque_Nm\n0,1\n180,2\n360,1.5\n",
     "4: first and last rows must hold the same value (one closed period): 1 vs 1.5"),
    ("angle_deg,torque_Nm\n0,1\n180,x\n360,1\n", "3: not a number: '180,x'"),
])
def test_bad_torque_tables(tree, content, message):
    path = table_case(tree, content)
    shown = os.path.normpath(path.parent / "../torques/t.csv")
    code, out, err = cli("check", path)
    assert err == f"engine-model: error: {shown}:{message}\n" if message[0].isdigit() else \
        err == f"engine-model: error: {shown}: {message}\n", err
    assert code == 2


def test_missing_torque_table(tree):
    path = tree.variant(SRC, "bad.urdf", ("generic_t1.csv", "missing.csv"))
    assert_error(path, "load 'T1': table file not found: '../torques/missing.csv'",
                 line=line_of(path, 'name="T1"'))


# --- paths ------------------------------------------------------------------------------
@pytest.mark.parametrize("reference, message", [
    ("/etc/passwd", "load 'T1': absolute paths are not allowed, got '/etc/passwd'"),
    ("file:///etc/passwd", "load 'T1': URLs are not allowed as file paths, got "
                           "'file:///etc/passwd'"),
    ("../../outside.csv", "load 'T1': path '../../outside.csv' leaves the model's folder tree"),
])
def test_paths_that_leave_the_model_tree(tree, reference, message):
    path = tree.variant(SRC, "bad.urdf", ("../torques/generic_t1.csv", reference))
    code, out, err = cli("check", path)
    line = line_of(path, 'name="T1"')
    assert err.startswith(f"engine-model: error: {path}:{line}: {message}"), err
    assert code == 2


def test_symlink_out_of_the_tree(tree, tmp_path_factory):
    outside = tmp_path_factory.mktemp("outside") / "t.csv"
    outside.write_text((ROOT / "torques" / "generic_t1.csv").read_text())
    (tree.root / "torques" / "link.csv").symlink_to(outside)
    path = tree.variant(SRC, "bad.urdf", ("generic_t1.csv", "link.csv"))
    code, out, err = cli("check", path)
    assert "load 'T1': path '../torques/link.csv' leaves the model's folder tree" in err
    assert code == 2
    assert cli("check", "--allow-outside", path)[0] == 0


# --- runs and result files --------------------------------------------------------------
def test_unknown_joint_and_mesh_names_list_the_valid_ones():
    run = em.simulate(em.load_model(ROOT / "urdf" / SRC), t_end=1e-3)
    with pytest.raises(em.NameLookupError) as info:
        run.q("gear3_rot")
    assert str(info.value) == ("no joint named 'gear3_rot'; valid joints: gear1_y, gear1_rot, "
                               "gear2_y, gear2_rot")
    with pytest.raises(em.NameLookupError) as info:
        run.mesh_force("mesh2")
    assert str(info.value) == "no mesh named 'mesh2'; valid meshes: mesh"


def test_hdf5_that_is_not_ours(tmp_path):
    import h5py
    path = tmp_path / "other.h5"
    with h5py.File(path, "w") as f:
        f["x"] = np.arange(3)
    code, out, err = cli("plot", path)
    assert err == f"engine-model: error: {path}: not an engine_model result file (no 'format = " \
                  f"engine_model.run' attribute)\n"
    assert code == 2


def test_truncated_hdf5(tmp_path):
    run = em.simulate(em.load_model(ROOT / "urdf" / SRC), t_end=1e-3)
    path = tmp_path / "run.h5"
    em.save_run(run, path)
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])
    code, out, err = cli("plot", path)
    assert err == f"engine-model: error: {path}: not an HDF5 file, or truncated\n"
    assert code == 2


def test_bad_model_leaves_no_output_file(tree):
    path = tree.variant(SRC, "bad.urdf", ('backlash="0.00015"', 'backlash="-1"'))
    out = tree.root / "out.h5"
    code, _, err = cli("simulate", path, "--t-end", "0.001", "-o", out)
    assert code == 2 and not out.exists() and list(tree.root.glob("*.tmp")) == []


def test_real_process_prints_one_line_and_no_traceback(tree):
    path = tree.variant(SRC, "bad.urdf", ('backlash="0.00015"', 'backlash="-1"'))
    exe = os.path.join(os.path.dirname(sys.executable), "engine-model")
    result = subprocess.run([exe, "check", str(path)], capture_output=True, text=True)
    assert result.returncode == 2
    assert result.stderr.count("\n") == 1 and "Traceback" not in result.stderr
    debug = subprocess.run([exe, "--debug", "check", str(path)], capture_output=True, text=True)
    assert "Traceback" in debug.stderr
