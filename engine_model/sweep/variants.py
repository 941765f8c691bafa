"""Varied parameters: ``NAME.ATTR`` of a named element, and the case's description with them.

An element is a mesh (by name), a bearing (by its prismatic joint), a load or a link; each
kind has its numeric attributes (VARIABLE). The description's ``with_*`` variants check the
values as the model file's reader does (engine_model/attributes.py), with the same messages.
A link's new inertia reaches the dynamics through ``bodies`` (the Pinocchio model is built
from it); meshes whose damping follows a damping ratio get it derived again from the new
effective mass, as the reader derives it (engine_model/geometry.py).
"""
from __future__ import annotations

import dataclasses
import difflib

import numpy as np

from ..attributes import unknown_attribute
from ..errors import EngineModelError, ModelError

VARIABLE = {"mesh": ("backlash", "stiffness", "damping", "damping_ratio"),
            "bearing": ("stiffness", "damping"),
            "load": ("scale", "phase"),
            "link": ("mass", "izz")}
KIND_ORDER = ("link", "mesh", "bearing", "load")   # links first: mesh damping follows them


class VaryError(EngineModelError):
    """A ``--vary NAME.ATTR`` that names no element or attribute."""


def element_names(model) -> dict[str, tuple[str, ...]]:
    links = model.bodies.links if model.bodies else ()
    return {"mesh": model.mesh_names, "bearing": tuple(b.joint for b in model.bearings),
            "load": model.load_names, "link": tuple(l.name for l in links)}


def target(model, key: str) -> tuple[str, str, str]:
    """(kind, name, attribute) of ``NAME.ATTR``; VaryError with "did you mean" otherwise."""
    name, dot, attr = key.strip().rpartition(".")
    if not dot or not name or not attr:
        raise VaryError(f"--vary: expected NAME.ATTR=SPEC (e.g. fip_mesh.backlash=60e-6:"
                        f"120e-6:20e-6), got '{key}'")
    names = element_names(model)
    for kind in ("mesh", "bearing", "load", "link"):
        if name in names[kind]:
            break
    else:
        every = [n for kind in names for n in names[kind]]
        near = difflib.get_close_matches(name, every, n=1)
        hint = f"; did you mean '{near[0]}'?" if near else ""
        raise VaryError(f"--vary {key}: no mesh, bearing joint, load or link named "
                        f"'{name}'{hint}")
    if attr not in VARIABLE[kind]:
        what = f"bearing on joint '{name}'" if kind == "bearing" else f"{kind} '{name}'"
        raise VaryError(f"--vary {key}: {unknown_attribute(what, attr, VARIABLE[kind])} "
                        f"(variable: {', '.join(VARIABLE[kind])})")
    return kind, name, attr


def vary_model(model, vary) -> "object":
    """The description with each (``NAME.ATTR``, value) of ``vary`` applied (a new
    GearTrain; ModelError with the reader's message for a value the file would refuse)."""
    if not vary:
        return model
    grouped: dict[tuple[str, str], dict[str, float]] = {}
    for key, value in vary:
        kind, name, attr = target(model, key)
        grouped.setdefault((kind, name), {})[attr] = value
    links = [(k, n) for k, n in grouped if k == "link"]
    for _, name in links:
        model = model.with_link(name, **grouped[("link", name)])
    if links:
        model = damping_from_inertia(model)
    for kind in KIND_ORDER[1:]:
        for (k, name), changes in grouped.items():
            if k == kind:
                model = getattr(model, f"with_{kind}")(name, **changes)
    return model


def damping_from_inertia(model):
    """Meshes whose damping follows a damping ratio, with the effective mass and damping
    derived from the train's (new) inertias as the reader derives them."""
    from ..geometry import train_geometry
    from ..model import damping_from_ratio
    if not any(m.damping_ratio is not None for m in model.meshes):
        return model

    def fail(message, line=None):
        return ModelError(message, model.path, line)
    geo = train_geometry(model, fail)
    driven = {d.joint for d in model.drives}   # held: infinite effective inertia
    rot = np.array([j.is_rotational and j.name not in driven for j in model.joints])
    M = geo.mass_matrix[np.ix_(rot, rot)]
    meshes = []
    for i, mesh in enumerate(model.meshes):
        if mesh.damping_ratio is not None:
            g = geo.jacobian[i][rot]
            m_eff = 1.0 / float(g @ np.linalg.solve(M, g))
            mesh = dataclasses.replace(mesh, effective_mass=m_eff, damping=damping_from_ratio(
                mesh.damping_ratio, mesh.stiffness, m_eff))
        meshes.append(mesh)
    return model.replace(meshes=tuple(meshes))
