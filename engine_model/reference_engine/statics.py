"""The gear train's quasi-static equilibrium under the mean loads: the initial gear
positions written into urdf/timing_train_i6.urdf."""
from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np

from engine_model.physics.contact import contact_state
from engine_model.loader import load_model
from engine_model.rhs import RightHandSide, kinematics
from engine_model.system import build_system


def load_model_text(text: str, tables: dict[str, str]):
    """Load a model text with the given tables (name -> CSV text) from a scratch tree."""
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        (root / ".engine-model-root").touch()
        (root / "urdf").mkdir()
        (root / "torques").mkdir()
        for name, csv in tables.items():
            (root / "torques" / name).write_text(csv)
        path = root / "urdf" / "model.urdf"
        path.write_text(text)
        return load_model(path)


def static_gear_positions(draft: str) -> dict[str, float]:
    """The gear train's quasi-static equilibrium under the mean loads, the crank and the
    bearings held: the rotations (each mesh on the flank that carries its mean load) and
    camshaft twists that the model text ``draft`` (no valvetrain, loads at their means:
    ``engine_urdf.Parts.text(..., statics=True)``) gives. Starting there instead of from
    mid-backlash spares a run the transient of the teeth taking up their backlash. The
    bearings start at zero, so the gear centres, and the lines of action and stiffness
    derived from them, stay nominal.
    Returns joint -> angle (rad)."""
    model = load_model_text(draft, {})
    s = build_system(model)
    # absorber pendulums held radial: their centring is centrifugal, absent from statics
    swing = [s.joint_names.index(j) for a in model.absorbers for j in a.joints]
    free = np.setdiff1d(np.flatnonzero(s.joint_rotational), np.r_[s.drive_dof, swing])
    x0 = s.initial_state()

    def residual(phi, state):
        x = x0.copy()
        x[free] = phi
        return RightHandSide(s, state).forces(0.0, x)[2][free]

    # every mesh on its drive flank to start with, a one-flank mesh on its own flank
    state = np.where(s.mesh_two_sided | s.mesh_drive_flank, 1, -1).astype(np.int8)
    phi = np.zeros(len(free))
    for _ in range(10):
        r0 = residual(phi, state)
        J = np.empty((len(free), len(free)))
        for j in range(len(free)):                # the residual is linear in phi
            step = phi.copy()
            step[j] += 1e-6
            J[:, j] = (residual(step, state) - r0) / 1e-6
        phi = phi - np.linalg.solve(J, r0)
        x = x0.copy()
        x[free] = phi
        k = kinematics(s, 0.0, x)
        new = np.where(s.mesh_switching, contact_state(k.d, k.d_back, s.mesh_half_backlash,
                                                       s.mesh_two_sided,
                                                       s.mesh_drive_flank), 1).astype(np.int8)
        if np.array_equal(new, state):
            break
        state = np.where((new == 0) & s.mesh_two_sided, -state, new).astype(np.int8)
    else:
        raise RuntimeError("no static equilibrium of the gear train")
    return {s.joint_names[i]: float(v) for i, v in zip(free, phi)}
