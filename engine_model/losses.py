"""Where a run's dissipated energy went: the dampers' energy by element kind over a window.

A run integrates one number for its dampers, the dissipated energy W_diss (the right-hand
side's p_diss, exact to the integration error). This splits it after the run, from the
recorded samples, with the right-hand side's own force laws (engine_model.rhs): at every
sample the power of each damper,

    tooth mesh and joint-space contact   (F - F_s) d'      (contact_dissipated_power)
    oil inside the backlash              F_b d'            (backlash_damping_force)
    joint spring or bearing              c v^2

integrated over the samples (the integrator's steps; both samples of a contact change are
kept, so no step straddles one) by the cubic Hermite rule h (p0 + p1) / 2 + h^2 (p0' - p1') / 12,
with p' = 2 (c u) u' from the run's accelerations (every damper's power is c u^2 of its rate). The springs are told apart by their
joint: a bearing's, an absorber pendulum's pivot (its damping), a scissor half's twist joint
(the spring's hysteresis) or another joint spring (a compound hub). What the parts leave of
W_diss is ``rest``: the elements this split has no law for (a journal's oil film and
contact: engine_model/journal_bearing.py) plus the quadrature's error, which a model without
them measures (``rest`` is then that error alone).
"""
from __future__ import annotations

import numpy as np

from .physics.contact import backlash_damping_force, contact_dissipated_power
from .rhs import element_forces, kinematics
from .system import build_system

KINDS = ("mesh_damping", "backlash_oil", "contact_damping", "bearing_damping",
         "absorber_damping", "spring_hysteresis", "joint_spring_damping")
PARTS = KINDS + ("rest",)        # what the total splits into
LABELS = {"mesh_damping": "mesh damping (teeth in contact)",
          "backlash_oil": "oil inside the backlash",
          "contact_damping": "joint-space contacts (valvetrain, camshaft)",
          "bearing_damping": "bearing damping",
          "absorber_damping": "absorber pendulum damping",
          "spring_hysteresis": "scissor spring hysteresis",
          "joint_spring_damping": "other joint springs (hubs)",
          "rest": "rest (oil film of journals; else the split's sampling error)"}


def scissor_joints(model) -> set[str]:
    """The twist joints of scissor gears: the joint that carries a gear half meshing on one
    flank only, from another gear's link (the main half)."""
    link_of = {g.link for g in model.gears}
    halves = {g for m in model.meshes if m.flanks != "both" for g in (m.gear_a, m.gear_b)}
    return {j.name for j in model.joints if j.child in halves and j.parent in link_of}


def spring_kinds(model) -> list[str]:
    """The kind of each joint spring in build_system's order: the bearings, then the
    model's springs (an absorber's pendulum dampers among them)."""
    pendulums = {j for a in model.absorbers for j in a.joints}
    twists = scissor_joints(model)
    return ["bearing_damping"] * len(model.bearings) + [
        "absorber_damping" if s.joint in pendulums else
        "spring_hysteresis" if s.joint in twists else "joint_spring_damping"
        for s in model.springs]


def dissipation_by_kind(model, run, window: tuple[float, float] | None = None) -> dict:
    """Energy (J) taken out by each kind of damper over the samples of ``run`` inside
    ``window`` (default: the run's measured window, ``run.meta["window"]``), with the
    run's exact ``total`` over the same samples, ``rest`` = total - the parts, and the
    ``duration`` (s) they cover. ``model`` is the model the run was made with (at its
    speed: ``model.with_speed(rpm)`` for a sweep case)."""
    sys = build_system(model)
    if run.joint_names != sys.joint_names or run.mesh_names != sys.mesh_names:
        raise ValueError(f"run of '{run.meta.get('model_name', '?')}' does not belong to "
                         f"model '{model.name}' (other joints or contact elements)")
    t0, t1 = window if window is not None else run.meta.get("window", (run.t[0], run.t[-1]))
    keep = (run.t >= t0) & (run.t <= t1)
    if keep.sum() < 2:
        raise ValueError(f"window {t0:g} .. {t1:g} s holds fewer than 2 samples of the run")
    t = run.t[keep]
    q, v, state = run.positions[keep], run.velocities[keep], run.states[keep]
    x = np.concatenate([q - sys.q0 - sys.omega_nominal * t[:, None], v - sys.omega_nominal,
                        np.zeros((len(t), 2))], axis=1)
    k = kinematics(sys, t, x)
    F, Fs, _, _, _, rate = element_forces(sys, state, k)
    contact = contact_dissipated_power(F, Fs, rate)
    oil = backlash_damping_force(state, rate, sys.mesh_damping_in_backlash)
    # each damper's power is c u^2 of its rate u, so its slope is 2 (c u) u': from the
    # run's accelerations, for the cubic (Hermite) rule
    accel = run.deflection_accelerations[keep]
    teeth = len(model.meshes)
    zero = np.zeros((2, len(t)))
    power = {kind: zero for kind in KINDS}
    power["mesh_damping"] = np.array([contact[:, :teeth].sum(axis=1),
                                      2 * (contact / np.where(rate != 0, rate, 1.0)
                                           * accel)[:, :teeth].sum(axis=1)])
    power["contact_damping"] = np.array([contact[:, teeth:].sum(axis=1),
                                         2 * (contact / np.where(rate != 0, rate, 1.0)
                                              * accel)[:, teeth:].sum(axis=1)])
    power["backlash_oil"] = np.array([(oil * rate).sum(axis=1), 2 * (oil * accel).sum(axis=1)])
    c, vs = sys.spring_damping, k.v[:, sys.spring_dof]
    a = run.accelerations[keep][:, sys.spring_dof]
    for i, kind in enumerate(spring_kinds(model)):
        power[kind] = power[kind] + np.array([c[i] * vs[:, i] ** 2, 2 * c[i] * vs[:, i] * a[:, i]])
    h = np.diff(t)
    out = {kind: float(np.sum(h / 2 * (p[:-1] + p[1:]) + h ** 2 / 12 * (dp[:-1] - dp[1:])))
           for kind, (p, dp) in power.items()}
    dissipated = run.dissipated[keep]
    out["total"] = float(dissipated[-1] - dissipated[0])
    out["rest"] = out["total"] - sum(out[kind] for kind in KINDS)
    out["duration"] = float(t[-1] - t[0])
    return out
