"""The Pinocchio model of a gear train, built from the parsed body tree, and its wrapper.

The Pinocchio model is built directly from the bodies and joints the reader parsed (the
URDF part of the model file), with the same operations, in the same order, as Pinocchio's
URDF parser performs them (pinocchio/src/parsers/urdf/model.hxx, urdfdom's tree order:
children of a link sorted by joint name), so mass matrices and Jacobians are the parser's to
the last bit. It differs in what a gear train does not need: a frame is added only for the
links asked for (the gears), not for every link and fixed joint. Pinocchio's ``addFrame``
looks every new name up among all frames, which made loading quadratic in the number of
links (16,000 links: 1.9 s in the parser; 150,000: minutes); this build is linear.

Joints are always looked up by name: siblings are ordered by name, and a ``continuous``
joint has two coordinates (cos, sin) but one velocity.
"""
from __future__ import annotations

import functools
import math
from typing import Sequence

import numpy as np
import pinocchio as pin

from .model import BodyTree, GearTrain, Joint

_JOINT_MODELS = {   # (type, aligned axis) -> Pinocchio joint model; None: unaligned
    ("revolute", 0): pin.JointModelRX, ("revolute", 1): pin.JointModelRY,
    ("revolute", 2): pin.JointModelRZ, ("revolute", None): pin.JointModelRevoluteUnaligned,
    ("continuous", 0): pin.JointModelRUBX, ("continuous", 1): pin.JointModelRUBY,
    ("continuous", 2): pin.JointModelRUBZ,
    ("continuous", None): pin.JointModelRevoluteUnboundedUnaligned,
    ("prismatic", 0): pin.JointModelPX, ("prismatic", 1): pin.JointModelPY,
    ("prismatic", 2): pin.JointModelPZ, ("prismatic", None): pin.JointModelPrismaticUnaligned,
}


@functools.lru_cache(maxsize=1024)     # most origins repeat a few orientations
def rotation_from_rpy(rpy: tuple[float, float, float]) -> np.ndarray:
    """urdfdom's Rotation::setFromRPY (a normalised quaternion), as a matrix by Eigen."""
    phi, the, psi = (0.5 * float(a) for a in rpy)
    x = math.sin(phi) * math.cos(the) * math.cos(psi) - math.cos(phi) * math.sin(the) * math.sin(psi)
    y = math.cos(phi) * math.sin(the) * math.cos(psi) + math.sin(phi) * math.cos(the) * math.sin(psi)
    z = math.cos(phi) * math.cos(the) * math.sin(psi) - math.sin(phi) * math.sin(the) * math.cos(psi)
    w = math.cos(phi) * math.cos(the) * math.cos(psi) + math.sin(phi) * math.sin(the) * math.sin(psi)
    s = math.sqrt(x * x + y * y + z * z + w * w)
    matrix = pin.Quaternion(w / s, x / s, y / s, z / s).matrix()
    matrix.setflags(write=False)          # shared by the cache
    return matrix


def _placement(joint: Joint) -> pin.SE3:
    return pin.SE3(rotation_from_rpy(tuple(joint.origin_rpy)), np.array(joint.origin_xyz, float))


def _aligned(axis: np.ndarray) -> int | None:
    """Eigen's isApprox(UnitX/Y/Z) test of Pinocchio's extractCartesianAxis."""
    for k in range(3):
        unit = np.eye(3)[k]
        if np.linalg.norm(axis - unit) <= 1e-12 * min(np.linalg.norm(axis), 1.0):
            return k
    return None


def build_pinocchio_model(bodies: BodyTree, frame_links=()) -> pin.Model:
    """The Pinocchio model of ``bodies``, with a body frame for each of ``frame_links``.

    Each inertia update of the parser is repeated, zero ones included (Pinocchio's
    ``addFrame`` adds the frame's inertia, zero for joint and body frames, and that sum
    rounds the centre of mass), so the joint inertias are the parser's bit for bit."""
    model = pin.Model()
    zero, identity = pin.Inertia.Zero(), pin.SE3.Identity()
    inertias = {link.name: _inertia(link) for link in bodies.links}
    children: dict[str, list[Joint]] = {}
    for joint in bodies.joints:
        children.setdefault(joint.parent, []).append(joint)
    for group in children.values():
        group.sort(key=lambda j: j.name)           # urdfdom keeps its joints in a std::map
    wanted = set(frame_links)
    frame = {bodies.root: (0, identity)}   # link -> (joint it moves with, placement on it)
    stack = list(reversed(children.get(bodies.root, ())))
    while stack:                           # depth first, pre-order, as parseTree recurses
        joint = stack.pop()
        parent_joint, placement = frame[joint.parent]
        offset = placement * _placement(joint)
        body = inertias[joint.child]
        if joint.type == "fixed":
            model.appendBodyToJoint(parent_joint, body, offset)      # the FIXED_JOINT frame
            model.appendBodyToJoint(parent_joint, zero, offset)      # its body frame
            frame[joint.child] = (parent_joint, offset)
        else:
            axis = np.array(joint.axis, float)
            aligned = _aligned(axis)
            body_placement = identity
            if aligned is None and joint.type == "continuous":
                # Pinocchio's Python API cannot give an unbounded revolute joint an axis: turn
                # the joint frame so that its z is the axis, and the child's frame back
                turn = pin.SE3(pin.Quaternion.FromTwoVectors(np.array([0.0, 0.0, 1.0]),
                                                             axis).matrix(), np.zeros(3))
                offset, body_placement, aligned = offset * turn, turn.inverse(), 2
            kind = _JOINT_MODELS[(joint.type, aligned)]
            jmodel = kind() if aligned is not None else kind(axis / np.linalg.norm(axis))
            jid = model.addJoint(parent_joint, jmodel, offset, joint.name)
            model.appendBodyToJoint(jid, zero, identity)             # the joint frame
            if not _is_zero(body):
                model.appendBodyToJoint(jid, body, body_placement)
            model.appendBodyToJoint(jid, zero, body_placement)       # the body frame
            frame[joint.child] = (jid, body_placement)
        if joint.child in wanted:
            jid, where = frame[joint.child]
            model.addFrame(pin.Frame(joint.child, jid, 0, where, pin.FrameType.BODY), False)
        stack.extend(reversed(children.get(joint.child, ())))
    return model


def _inertia(link) -> pin.Inertia:
    """Pinocchio's convertFromUrdf: the tensor turned into the link frame."""
    ixx, ixy, ixz, iyy, iyz, izz = link.inertia
    tensor = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]], float)
    if any(link.inertia_rpy):     # (turning by the identity is exact, so skip it)
        rotation = rotation_from_rpy(tuple(link.inertia_rpy))
        tensor = _product(_product(rotation, tensor), rotation.T)
    return pin.Inertia(float(link.mass), np.array(link.center_of_mass, float), tensor)


def _product(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """A 3 x 3 product summed as Eigen's fixed-size product sums it, ((a0 b0 + a1 b1) +
    a2 b2) without fused multiply-adds (numpy's BLAS may fuse or reorder them)."""
    a, b = a.tolist(), b.tolist()
    return np.array([[(a[i][0] * b[0][j] + a[i][1] * b[1][j]) + a[i][2] * b[2][j]
                      for j in range(3)] for i in range(3)])


def _is_zero(inertia: pin.Inertia) -> bool:
    return inertia.mass == 0.0 and not np.any(inertia.lever) and not np.any(inertia.inertia)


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


class Kinematics:
    """A Pinocchio model and data with our joint order (``names``) and the q <-> Pinocchio q
    mapping: ``perm[i]`` is Pinocchio's velocity index of our joint i, ``idx_q[i]``, ``nq[i]``
    its configuration index and size. The one wrapper that the system layer (mass matrix,
    gravity, line-of-action Jacobians), the configuration-dependent right-hand side and the
    viewer (link placements) use."""

    def __init__(self, train: GearTrain, joint_names: Sequence[str] | None = None,
                 frame_links: Sequence[str] | None = None):
        """The joints of ``train`` in its order, or in the order of ``joint_names`` (a name
        the model lacks raises KeyError(name)); a BODY frame for each of ``frame_links``
        (default: every link, as the viewer draws them; the system asks for the gears only,
        which keeps a model of many links linear to build)."""
        links = ([link.name for link in train.bodies.links] if frame_links is None
                 else frame_links)
        self._build(train.bodies, train.gravity, links)
        names = list(train.joint_names) if joint_names is None else list(joint_names)
        # each access to model.joints, idx_vs, ... copies the whole vector: read them once
        ids = {name: i for i, name in enumerate(self.model.names)}
        idx_v, idx_q, nq = (list(self.model.idx_vs), list(self.model.idx_qs),
                            list(self.model.nqs))
        self.perm = np.zeros(len(names), int)
        self.idx_q = np.zeros(len(names), int)
        self.nq = np.zeros(len(names), int)
        for i, name in enumerate(names):
            jid = ids[name]
            self.perm[i], self.idx_q[i], self.nq[i] = idx_v[jid], idx_q[jid], nq[jid]
        self.names = names

    @classmethod
    def from_system(cls, sys) -> "Kinematics":
        """Rebuild the Pinocchio model of an ``engine_model.system.System`` (its body tree,
        gravity and stored index arrays), for configuration-dependent systems."""
        self = cls.__new__(cls)
        self._build(sys.bodies, sys.gravity, ())
        self.perm, self.idx_q, self.nq = sys.pin_perm, sys.pin_index_q, sys.pin_nq
        self.names = list(sys.joint_names)
        return self

    def _build(self, bodies: BodyTree, gravity, frame_links) -> None:
        self.pin = pin
        self.model = build_pinocchio_model(bodies, tuple(frame_links))
        self.model.gravity.linear = np.array(gravity, float)
        self.data = self.model.createData()
        self.neutral = pin.neutral(self.model)

    # --- kinematics ---------------------------------------------------------------------

    def frame_id(self, link: str) -> int | None:
        """Pinocchio's frame of ``link`` (its BODY frame), None where the model has none."""
        body = pin.FrameType.BODY
        if not self.model.existFrame(link, body):
            return None
        return self.model.getFrameId(link, body)

    def placements(self, q: np.ndarray, links: Sequence[str]) -> np.ndarray:
        """(nlinks, 4, 4) world placements of ``links`` at joint coordinates ``q`` (identity
        for a link without a frame: the root)."""
        pin.framesForwardKinematics(self.model, self.data, self.configuration(q))
        out = np.tile(np.eye(4), (len(links), 1, 1))
        for k, link in enumerate(links):
            fid = self.frame_id(link)
            if fid is not None:
                out[k] = self.data.oMf[fid].homogeneous
        return out

    def _frame_jacobian(self, q: np.ndarray, fid: int, reference) -> np.ndarray:
        pin.computeJointJacobians(self.model, self.data, self.configuration(q))
        pin.updateFramePlacements(self.model, self.data)
        return np.asarray(pin.getFrameJacobian(self.model, self.data, fid, reference))

    def frame_jacobian(self, q: np.ndarray, link: str) -> tuple[np.ndarray, np.ndarray]:
        """(origin in world, 6 x nv world-aligned Jacobian in our dof order) of a link."""
        fid = self.frame_id(link)
        J = self._frame_jacobian(q, fid, pin.LOCAL_WORLD_ALIGNED)
        return self.data.oMf[fid].translation.copy(), J[:, self.perm]

    def joint_axis_in_link(self, q: np.ndarray, link: str, joint: str) -> np.ndarray:
        """Unit axis of rotation of ``joint`` in the frame of ``link`` (which it turns)."""
        J = self._frame_jacobian(q, self.frame_id(link), pin.ReferenceFrame.LOCAL)
        axis = J[3:, self.perm[self.names.index(joint)]]
        return axis / np.linalg.norm(axis)

    def configuration(self, q: np.ndarray) -> np.ndarray:
        """Pinocchio configuration for our joint coordinates (angles unwrapped)."""
        return pinocchio_configuration(self.neutral, self.idx_q, self.nq, q)

    # --- joint-space dynamics -----------------------------------------------------------

    def velocity_force(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Coriolis and centrifugal generalized forces C(q, v) v (gravity excluded)."""
        pin = self.pin
        vp = np.zeros(self.model.nv)
        vp[self.perm] = v
        g = pin.computeGeneralizedGravity(self.model, self.data, self.configuration(q))
        nle = pin.nonLinearEffects(self.model, self.data, self.configuration(q), vp)
        return (np.asarray(nle) - np.asarray(g))[self.perm]

    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        upper = np.triu(self.pin.crba(self.model, self.data, self.configuration(q)))
        full = upper + np.triu(upper, 1).T
        return full[np.ix_(self.perm, self.perm)]

    def gravity_force(self, q: np.ndarray) -> np.ndarray:
        g = self.pin.computeGeneralizedGravity(self.model, self.data, self.configuration(q))
        return -np.asarray(g)[self.perm]


def rotation_joint(train: GearTrain, link: str) -> str | None:
    """The nearest rotational joint between ``link`` and the root (through fixed joints:
    a compound idler's second gear turns with the first)."""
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
