"""Reading result format 1, which did not store the element parameters: they are derived
here, once, when such a file is read (the only place that fits a force law).

Per contact element, from the stored samples in contact (F is linear in (d - s b, d')
there): the values format 1 kept as attributes (``mesh_stiffness``, ``mesh_damping``,
``mesh_law``) when they reproduce every stored force to 1e-7 of the largest, else a
least-squares fit of the thesis law, else of the elastobacklash law on the samples that
push. A stiffness that varied along the run (a per-tooth variation) is not recoverable as
a table: such an element gets stiffness NaN, and the rattle metrics refuse it by name.
"""
from __future__ import annotations

import numpy as np

from .physics.contact import ELASTOBACKLASH, LAW_CODES, THESIS, contact_force
from .run import RunParameters

FIT_TOLERANCE = 1e-7      # of the largest |F|: the derived law must reproduce F


def _fit(e, r, F):
    A = np.column_stack([e, r])
    norms = np.maximum(np.max(np.abs(A), axis=0), 1e-300)
    sol = np.linalg.lstsq(A / norms, F, rcond=None)[0] / norms
    return float(sol[0]), float(sol[1])


def element_law(state, force, deflection, rate, half_backlash, stored=None):
    """(k, c, law code, how) of one element from its samples; k = NaN when no constant law
    reproduces the forces. ``stored``: (k, c, law code) kept by format 1, or None."""
    s = state.astype(float)
    contact = s != 0
    scale = float(np.max(np.abs(force[contact]), initial=0.0))

    def misfit(k, c, law):
        model = contact_force(state, deflection, rate, k, c, half_backlash, law)
        return float(np.max(np.abs(force - model)[contact], initial=0.0))

    def holds(k, c, law):
        return misfit(k, c, law) <= FIT_TOLERANCE * max(scale, 1e-300)
    if stored is not None and holds(*stored):
        return (*stored, "stored values")
    if not np.any(contact):
        return 0.0, 0.0, THESIS, "never in contact"
    e = deflection - s * half_backlash
    k, c = _fit(e[contact], rate[contact], force[contact])
    if holds(k, c, THESIS):
        return k, c, THESIS, "fit"
    pushing = contact & (force != 0)
    if np.any(pushing):
        k, c = _fit(e[pushing], rate[pushing], force[pushing])
        if holds(k, c, ELASTOBACKLASH):
            return k, c, ELASTOBACKLASH, "fit"
    return float("nan"), float("nan"), THESIS, "stiffness varied along the run"


def derive_parameters(fields: dict, attrs: dict, njoint: int) -> RunParameters:
    """RunParameters of a format-1 file from its series (``fields``: Run attribute name ->
    array) and its attributes (already decoded from JSON)."""
    states, forces = fields["states"], fields["forces"]
    d, r, half = fields["deflections"], fields["deflection_rates"], fields["mesh_half_backlash"]
    n = len(half)
    k_st, c_st, law_st = (attrs.get(key) for key in ("mesh_stiffness", "mesh_damping",
                                                     "mesh_law"))
    laws, stiffness, damping, notes = [], [], [], []
    for j in range(n):
        stored = None
        if k_st is not None and c_st is not None:
            code = LAW_CODES.get(str(law_st[j]), THESIS) if law_st is not None else THESIS
            stored = (float(k_st[j]), float(c_st[j]), code)
        k, c, law, how = element_law(states[:, j], forces[:, j], d[:, j], r[:, j],
                                     float(half[j]), stored)
        stiffness.append(k)
        damping.append(c)
        laws.append(law)
        notes.append(how)
    kinds = attrs.get("mesh_kind") or ["tooth"] * n
    omega = attrs.get("omega_nominal")
    omega = np.full(njoint, np.nan) if omega is None else np.asarray(omega, float)
    summary = ", ".join(f"{how}: {notes.count(how)}" for how in dict.fromkeys(notes))
    return RunParameters(
        contact_kind=tuple(str(k) for k in kinds), contact_law=np.array(laws, np.int8),
        contact_stiffness=np.array(stiffness, float), contact_damping=np.array(damping, float),
        contact_half_backlash=np.array(half, float),
        contact_kvar_joint=np.full(n, -1, np.int64), contact_kvar_knots=(None,) * n,
        contact_kvar_coefficients=(None,) * n, joint_nominal_speed=omega,
        derived=f"derived from the samples when reading result format 1 ({summary})")
