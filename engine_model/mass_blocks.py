"""Which blocks of the mass matrix vary with the configuration, as planar trees of bodies.

The mass matrix of a gear train is block-diagonal by moving subtree (a gear on its bearing
joints, with whatever rides on it); only a subtree carrying pendulums (absorber.py) makes
its block depend on the configuration. ``varying_blocks`` finds the connected blocks of M
whose entries change over sampled configurations and describes each as the planar tree
that engine_model/physics/planar_block.py evaluates (twists at q = 0 in the plane's
coordinates, lumped bodies), read from Pinocchio's model; a block that is not planar (an
axis not normal to the plane of the others, a prismatic axis out of it, a parent joint
outside the block) leaves the whole model on the configuration-dependent path, with the
reason in one line.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from scipy.sparse.csgraph import connected_components

from .kinematics import Kinematics

PLANAR_RTOL = 1e-9        # axes off the plane, relative to their length


@dataclass(frozen=True, eq=False)
class MassBlocks:
    """Flat arrays of the varying blocks (planar_block.py's, concatenated): block i holds
    our joints ``dof[ptr[i]:ptr[i + 1]]`` in topological order; ``parent`` is the index
    within its block (-1: the fixed base); ``gravity`` the gravity in each block's plane."""
    dof: np.ndarray
    ptr: np.ndarray
    parent: np.ndarray
    twist: np.ndarray       # (n, 3): omega, v_x, v_y at q = 0
    mass: np.ndarray
    com: np.ndarray         # (n, 2) at q = 0
    inertia: np.ndarray     # polar, about the centre of mass
    gravity: np.ndarray     # (nblock, 2)

    @property
    def count(self) -> int:
        return len(self.ptr) - 1

    def block(self, i: int) -> slice:
        return slice(int(self.ptr[i]), int(self.ptr[i + 1]))

    def __repr__(self) -> str:
        sizes = np.diff(self.ptr).tolist()
        return f"MassBlocks({self.count} planar blocks of {sizes} joints)"


def varying_blocks(kin: Kinematics, samples: list[np.ndarray], M0: np.ndarray,
                   rtol: float) -> tuple[MassBlocks | None, str]:
    """The varying blocks of M over the configurations ``samples`` (M0 at the first
    reference), or (None, why not) where a varying block is not a planar tree."""
    nv = len(M0)
    scale = np.abs(M0).max()
    pattern = M0 != 0.0
    varying = np.zeros(nv, bool)
    gravity0 = kin.gravity_force(samples[0])
    gvary = np.zeros(nv, bool)
    for q in samples[1:]:
        M = kin.mass_matrix(q)
        pattern |= M != 0.0
        varying |= np.any(np.abs(M - M0) > rtol * scale, axis=1)
        gvary |= np.abs(kin.gravity_force(q) - gravity0) > rtol * max(1.0, np.abs(gravity0).max())
    _, label = connected_components(pattern, directed=False)
    groups = np.unique(label[varying | gvary])
    model = kin.model
    jid = {name: i for i, name in enumerate(model.names)}
    data = model.createData()
    neutral = pin.neutral(model)
    pin.forwardKinematics(model, data, neutral)
    J = pin.computeJointJacobians(model, data, neutral)        # WORLD: (v, omega) per column
    dofs, ptr, parents, twists, masses, coms, inertias, gravities = [], [0], [], [], [], [], [], []
    for group in groups:
        members = sorted(np.flatnonzero(label == group), key=lambda i: jid[kin.names[i]])
        ids = [jid[kin.names[i]] for i in members]
        local = {j: k for k, j in enumerate(ids)}
        columns = [J[:, model.joints[j].idx_v] for j in ids]
        turning = [c for c in columns if np.linalg.norm(c[3:]) > 0]
        if not turning:
            return None, f"joints {kin.names[members[0]]}..: a varying mass block without a rotation"
        n = turning[0][3:] / np.linalg.norm(turning[0][3:])
        helper = np.eye(3)[int(np.argmin(np.abs(n)))]
        e1 = helper - n * (n @ helper)
        e1 /= np.linalg.norm(e1)
        e2 = np.cross(n, e1)
        for k, (i, j, c) in enumerate(zip(members, ids, columns)):
            name = kin.names[i]
            if model.joints[j].nv != 1:
                return None, f"joint '{name}': more than one velocity in a varying mass block"
            w, v = c[3:], c[:3]
            size = max(np.linalg.norm(w), np.linalg.norm(v))
            if np.linalg.norm(w - n * (n @ w)) > PLANAR_RTOL * size or abs(v @ n) > PLANAR_RTOL * size:
                what = ("its axis is not normal to" if np.linalg.norm(w) > 0
                        else "its axis is not in")
                return None, (f"joint '{name}': {what} the plane of the rotations of its "
                              f"varying mass block (not planar)")
            up = model.parents[j]
            if up != 0 and up not in local:
                return None, (f"joint '{name}': its parent joint '{model.names[up]}' is "
                              f"outside its varying mass block")
            body = model.inertias[j]
            place = data.oMi[j]
            centre = place.rotation @ body.lever + place.translation
            tensor = place.rotation @ body.inertia @ place.rotation.T
            dofs.append(i)
            parents.append(local[up] if up != 0 else -1)
            twists.append([w @ n, v @ e1, v @ e2])
            masses.append(body.mass)
            coms.append([centre @ e1, centre @ e2])
            inertias.append(float(n @ tensor @ n))
        ptr.append(len(dofs))
        g = np.asarray(model.gravity.linear, float)
        gravities.append([g @ e1, g @ e2])

    def frozen(a, dtype=float):
        a = np.ascontiguousarray(np.asarray(a, dtype))
        a.setflags(write=False)
        return a
    return MassBlocks(frozen(dofs, int), frozen(ptr, int), frozen(parents, int),
                      frozen(np.reshape(twists, (-1, 3))), frozen(masses),
                      frozen(np.reshape(coms, (-1, 2))), frozen(inertias),
                      frozen(np.reshape(gravities, (-1, 2)))), ""
