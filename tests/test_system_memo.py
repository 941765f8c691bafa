"""build_system reuses what it built (issue 18): the same train object gets its System
again, and a train that shares the geometry's fields with one built before (a sweep case:
another speed or load phase) gets its Pinocchio geometry again. Either way the System is,
array for array and bit for bit, the one a build from nothing gives (a deep copy of the
train shares no object with it, so it is built from nothing)."""
from __future__ import annotations

import copy
import dataclasses
import pickle

import numpy as np
import pytest

import engine_model as em
from engine_model.geometry import train_geometry
from engine_model.kinematics import rotation_joint
from engine_model.sweep.plan import case_model
from engine_model.system import build_system

from conftest import URDF


def same_bits(a, b) -> bool:
    """Every field of two Systems equal bit for bit (arrays: dtype, shape and bytes)."""
    for name in (f.name for f in dataclasses.fields(a)):
        x, y = getattr(a, name), getattr(b, name)
        if name == "mass_blocks":       # a dataclass of arrays, or None
            x, y = (None if x is None else dataclasses.asdict(x),
                    None if y is None else dataclasses.asdict(y))
        if pickle.dumps(x) != pickle.dumps(y):
            return False
    return True


@pytest.fixture(scope="module")
def train():
    return em.load_model(URDF / "timing_train_i6.urdf")


def test_the_same_train_gets_the_same_system(train):
    first = build_system(train)
    assert build_system(train) is first
    assert same_bits(first, build_system(copy.deepcopy(train)))


def test_sweep_cases_share_the_geometry_and_build_what_a_fresh_build_gives(train):
    fail = (lambda message, line: ValueError(message))
    cases = [case_model(train, (("fip", deg),), rpm) for deg, rpm in ((0.0, 600.0),
                                                                       (40.0, 2000.0))]
    geometries = [train_geometry(c, fail) for c in cases]
    assert geometries[0].kinematics is geometries[1].kinematics       # built once
    assert [g.train for g in geometries] == cases                      # each its own train
    for g in geometries:
        assert not g.mass_matrix.flags.writeable and not g.jacobian.flags.writeable
    for case in cases:
        assert same_bits(build_system(case), build_system(copy.deepcopy(case)))
    # the speed reaches the System although the geometry is shared
    speeds = [build_system(c).drive_speed[0] for c in cases]
    assert speeds[1] / speeds[0] == pytest.approx(2000.0 / 600.0, rel=1e-12)


def test_a_train_with_another_geometry_field_is_built_again(train):
    joint = rotation_joint(train, train.meshes[0].gear_a)      # a gear turned: q0 moves
    moved = train.replace(initial_position=train.initial_position + ((joint, 0.3),))
    built, fresh = build_system(moved), build_system(copy.deepcopy(moved))
    assert same_bits(built, fresh)
    index = built.joint_names.index(joint)
    assert built.q0[index] == 0.3 and build_system(train).q0[index] != 0.3
    assert np.array_equal(built.mass_matrix, fresh.mass_matrix)


def test_the_flat_buffers_are_packed_once_per_system_and_equal_a_fresh_pack(train):
    from engine_model.compiled.integrator import packed
    from engine_model.compiled.pack import pack
    sys_ = build_system(train)
    F, I = packed(sys_)
    again = packed(sys_)
    assert again[0] is F and again[1] is I
    fresh_F, fresh_I = pack(build_system(copy.deepcopy(train)))
    np.testing.assert_array_equal(F, fresh_F)
    np.testing.assert_array_equal(I, fresh_I)
    other = dataclasses.replace(sys_, v0=sys_.v0 + 1.0)      # a new System: packed anew
    assert packed(other)[0] is not F
