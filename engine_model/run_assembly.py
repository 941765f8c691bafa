"""From an integrated trajectory to a Run: every output computed once, with the numpy
reference forms of the physics (engine_model.physics), and the element parameters the run
carries (RunParameters) so that no analysis needs the model or a refit."""
from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

from .integrate import Trajectory
from .model import GearTrain
from .physics.contact import contact_potential_energy
from .physics.loads import load_torques, ramp_clock
from .results import kept_samples
from .rhs import (RightHandSide, contact_accelerations, element_forces,
                  joint_accelerations, kinematics)
from .run import Run, RunParameters, SolverStatistics
from .system import System
from .version import __version__


def run_parameters(model: GearTrain, sys: System) -> RunParameters:
    """The element parameters of ``sys`` as a run stores them."""
    def frozen(a, dtype):
        a = np.array(a, dtype)
        a.setflags(write=False)
        return a
    return RunParameters(
        contact_kind=("tooth",) * len(model.meshes)
        + ("contact",) * (len(model.contacts) + len(model.journals)),   # journals: dry contact
        contact_law=frozen(sys.mesh_law, np.int8),
        contact_stiffness=frozen(sys.mesh_stiffness, float),
        contact_damping=frozen(sys.mesh_damping, float),
        contact_half_backlash=frozen(sys.mesh_half_backlash, float),
        contact_kvar_joint=frozen(sys.mesh_kvar_dof, np.int64),
        contact_kvar_knots=tuple(sys.mesh_kvar_knots),
        contact_kvar_coefficients=tuple(sys.mesh_kvar_coefficients),
        joint_nominal_speed=frozen(sys.omega_nominal, float))


def trim(traj: Trajectory, t0: float) -> Trajectory:
    """The trajectory from its last sample at or before t0 (s) on: both samples of a contact
    change at that time stay, and so do the contact changes from then on. Work and
    dissipation stay cumulative from the start of the run."""
    i = max(int(np.searchsorted(traj.t, t0, side="right")) - 1, 0)
    i = int(np.searchsorted(traj.t, traj.t[i], side="left"))
    keep = traj.event_t >= traj.t[i]
    return dataclasses.replace(
        traj, t=traj.t[i:], x=traj.x[i:], xdot=traj.xdot[i:], state=traj.state[i:],
        event_t=traj.event_t[keep], event_mesh=traj.event_mesh[keep],
        event_from=traj.event_from[keep], event_to=traj.event_to[keep],
        event_rate=traj.event_rate[keep])


def assemble_run(model: GearTrain, sys: System, traj: Trajectory, keep: str = "full",
                 keep_rate: float | None = None, keep_from: float | None = None) -> Run:
    """The Run of ``traj``. ``keep`` other than "full": the energies and the load torques
    only at the samples a record of that keep (and ``keep_rate``, ``keep_from``) keeps
    (results.kept_samples), NaN at the others, for a caller that keeps no others (a sweep
    case's file; its impact table needs the contact elements' series at every sample).
    Each sample's values are those of "full" (elementwise laws), but for the matrix
    products v M v and q g, which BLAS may round differently for fewer rows: by at most
    (nv + 1) eps of sum |v_i M_ij v_j| and of sum |q_i g_i| (for the timing train on an
    AMD EPYC they were the same bit for bit)."""
    nv = sys.nv
    k = kinematics(sys, traj.t, traj.x)
    F, _, f, _, d, rate = element_forces(sys, traj.state, k)
    ratio = np.broadcast_to(ramp_clock(sys.ramp, traj.t)[1], traj.t.shape)
    a = joint_accelerations(sys, traj.t, k, traj.xdot)
    rows = (slice(None) if keep == "full" else
            kept_samples(traj.t, keep, keep_rate, keep_from))
    q, t = k.q[rows], traj.t[rows]
    kinetic, potential = np.full(traj.t.shape, np.nan), np.full(traj.t.shape, np.nan)
    kinetic[rows] = RightHandSide(sys, traj.state[0]).kinetic_energy(q, k.v[rows])
    b = sys.spring_dof
    potential[rows] = (np.sum(0.5 * sys.spring_stiffness * q[:, b] ** 2
                              + sys.spring_preload * q[:, b], axis=1)
                       + np.sum(contact_potential_energy(traj.state[rows], d[rows],
                                                         sys.mesh_stiffness * f[rows],
                                                         sys.mesh_half_backlash), axis=1)
                       - (q - sys.q0) @ sys.gravity_force)
    torques = np.full(traj.t.shape + (len(sys.load_names),), np.nan)
    torques[rows] = load_torques(sys, q, t)
    mesh_accel = contact_accelerations(sys, traj.state, k, a)
    units = tuple("rad" if r else "m" for r in sys.joint_rotational)
    meta = dict(model_name=model.name, model_path=model.path,
                model_file=str(Path(model.path).resolve()), model_sha256=model.sha256,
                referenced_files=[list(f) for f in model.referenced_files],
                package_version=__version__)
    return Run(
        t=traj.t, joint_names=sys.joint_names, joint_units=units, positions=k.q,
        velocities=k.v, accelerations=a, mesh_names=sys.mesh_names, deflections=d,
        deflection_rates=rate, deflection_accelerations=mesh_accel, forces=F, states=traj.state,
        mesh_half_backlash=np.array(sys.mesh_half_backlash), event_t=traj.event_t,
        event_mesh=traj.event_mesh, event_before=traj.event_from, event_after=traj.event_to,
        event_velocity=traj.event_rate, work_in=traj.x[:, 2 * nv].copy(),
        dissipated=traj.x[:, 2 * nv + 1].copy(), kinetic_energy=kinetic,
        potential_energy=potential, parameters=run_parameters(model, sys),
        load_names=sys.load_names, load_torques=torques,
        status=traj.status, message=traj.message, failed_mesh=traj.failed_mesh,
        stats=SolverStatistics.from_dict(traj.stats), meta=meta,
        drive_speed_rpm=(abs(sys.drive_speed[0]) * 30 / np.pi * ratio
                         if len(sys.drive_dof) == 1 else np.zeros(0)))
