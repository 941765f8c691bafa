"""Pinocchio's kinematics and joint-space dynamics of a gear train, in our joint order: the one
wrapper that the system layer (mass matrix, gravity, line-of-action Jacobians), the
configuration-dependent right-hand side and the viewer (link placements) all use.

Joints are always looked up by name: Pinocchio's URDF parser orders sibling joints
alphabetically, and a ``continuous`` joint has two coordinates (cos, sin) but one velocity.
Links are looked up as BODY frames (a joint may carry its child link's name). Links joined
by fixed joints are merged into one body by Pinocchio; ``rotation_joint`` follows them.
"""
from __future__ import annotations

from typing import Sequence

import numpy as np

from .model import GearTrain


def pinocchio_configuration(neutral: np.ndarray, idx_q: np.ndarray, nq: np.ndarray,
                            q: np.ndarray) -> np.ndarray:
    """Pinocchio's q from our joint coordinates: one coordinate per revolute or prismatic
    joint, (cos, sin) for a continuous one."""
    qp = np.array(neutral, float)
    one = nq == 1
    qp[idx_q[one]] = q[one]
    two = ~one
    qp[idx_q[two]] = np.cos(q[two])
    qp[idx_q[two] + 1] = np.sin(q[two])
    return qp


def rotation_joint(train: GearTrain, link: str) -> str | None:
    """Name of the nearest rotational joint between ``link`` and the root, through fixed
    joints (a compound idler's second gear turns with the first); None where there is none."""
    by_child = {j.child: j for j in train.joints}
    fixed = {child: parent for _, parent, child in train.fixed_joints}
    current = link
    for _ in range(len(by_child) + len(fixed) + 1):
        if current in by_child:
            joint = by_child[current]
            if joint.is_rotational:
                return joint.name
            current = joint.parent
        elif current in fixed:
            current = fixed[current]
        else:
            return None
    return None


class Kinematics:
    """A Pinocchio model and data with our joint order (``names``) and the q <-> Pinocchio q
    mapping: ``perm[i]`` is Pinocchio's velocity index of our joint i, ``idx_q[i]``, ``nq[i]``
    its configuration index and size."""

    def __init__(self, train: GearTrain, joint_names: Sequence[str] | None = None):
        """The joints of ``train`` in its order, or in the order of ``joint_names``; a name
        that the model lacks raises KeyError(name)."""
        self._build(train.urdf, train.gravity)
        names = [j.name for j in train.joints] if joint_names is None else list(joint_names)
        self.perm = np.zeros(len(names), int)
        self.idx_q = np.zeros(len(names), int)
        self.nq = np.zeros(len(names), int)
        for i, name in enumerate(names):
            if not self.model.existJointName(name):
                raise KeyError(name)
            joint = self.model.joints[self.model.getJointId(name)]
            self.perm[i], self.idx_q[i], self.nq[i] = joint.idx_v, joint.idx_q, joint.nq
        self.names = names

    @classmethod
    def from_system(cls, sys) -> "Kinematics":
        """Rebuild the Pinocchio model of an ``engine_model.system.System`` (its urdf,
        gravity and stored index arrays), for configuration-dependent systems."""
        self = cls.__new__(cls)
        self._build(sys.urdf, sys.gravity)
        self.perm, self.idx_q, self.nq = sys.pin_perm, sys.pin_index_q, sys.pin_nq
        self.names = list(sys.joint_names)
        return self

    def _build(self, urdf: str, gravity) -> None:
        import pinocchio
        self.pin = pinocchio
        self.model = pinocchio.buildModelFromXML(urdf)
        self.model.gravity.linear = np.array(gravity, float)
        self.data = self.model.createData()

    def configuration(self, q: np.ndarray) -> np.ndarray:
        """Pinocchio configuration for our joint coordinates (angles unwrapped)."""
        return pinocchio_configuration(self.pin.neutral(self.model), self.idx_q, self.nq, q)

    # --- kinematics ---------------------------------------------------------------------

    def frame_id(self, link: str) -> int | None:
        """Pinocchio's frame of ``link`` (its BODY frame), None where the model has none."""
        body = self.pin.FrameType.BODY
        if not self.model.existFrame(link, body):
            return None
        return self.model.getFrameId(link, body)

    def placements(self, q: np.ndarray, links: Sequence[str]) -> np.ndarray:
        """(nlinks, 4, 4) world placements of ``links`` at joint coordinates ``q`` (identity
        for a link without a frame)."""
        self.pin.framesForwardKinematics(self.model, self.data, self.configuration(q))
        out = np.tile(np.eye(4), (len(links), 1, 1))
        for k, link in enumerate(links):
            fid = self.frame_id(link)
            if fid is not None:
                out[k] = self.data.oMf[fid].homogeneous
        return out

    def _frame_jacobian(self, q: np.ndarray, fid: int, reference) -> np.ndarray:
        pin = self.pin
        pin.computeJointJacobians(self.model, self.data, self.configuration(q))
        pin.updateFramePlacements(self.model, self.data)
        return np.asarray(pin.getFrameJacobian(self.model, self.data, fid, reference))

    def frame_jacobian(self, q: np.ndarray, link: str) -> tuple[np.ndarray, np.ndarray]:
        """(origin in world, 6 x nv world-aligned Jacobian in our dof order) of a link."""
        fid = self.frame_id(link)
        J = self._frame_jacobian(q, fid, self.pin.LOCAL_WORLD_ALIGNED)
        return self.data.oMf[fid].translation.copy(), J[:, self.perm]

    def joint_axis_in_link(self, q: np.ndarray, link: str, joint: str) -> np.ndarray:
        """Unit axis of rotation of ``joint`` in the frame of ``link`` (which it turns)."""
        J = self._frame_jacobian(q, self.frame_id(link), self.pin.ReferenceFrame.LOCAL)
        axis = J[3:, self.perm[self.names.index(joint)]]
        return axis / np.linalg.norm(axis)

    # --- joint-space dynamics -----------------------------------------------------------

    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        upper = np.triu(self.pin.crba(self.model, self.data, self.configuration(q)))
        full = upper + np.triu(upper, 1).T
        return full[np.ix_(self.perm, self.perm)]

    def gravity_force(self, q: np.ndarray) -> np.ndarray:
        g = self.pin.computeGeneralizedGravity(self.model, self.data, self.configuration(q))
        return -np.asarray(g)[self.perm]

    def velocity_force(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Coriolis and centrifugal generalized forces C(q, v) v (gravity excluded)."""
        pin = self.pin
        vp = np.zeros(self.model.nv)
        vp[self.perm] = v
        g = pin.computeGeneralizedGravity(self.model, self.data, self.configuration(q))
        nle = pin.nonLinearEffects(self.model, self.data, self.configuration(q), vp)
        return (np.asarray(nle) - np.asarray(g))[self.perm]
