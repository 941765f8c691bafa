"""Rattle remedies on a ``[[gear]]`` of the spec: the scissor (anti-backlash) gear and the
journal bearing with clearance, read and checked (one line naming file, line and key).

``scissor = { preload, stiffness, inertia[, damping] }`` becomes a second gear half on the
gear's axis (its own continuous joint, the same tooth data), a preloaded torsional
``<em:spring>`` between the halves, and for every mesh of the gear a second mesh of the half
with the partner that touches on one flank only. Which flank: the main half carries the flank
the load presses, the half the other one, so the preload closes the backlash from both sides.
With d = r_a theta_a + r_b theta_b (the auto line of action, engine_model/model.py), a mesh
touches on its drive flank (d > 0) when its driving gear turns counter-clockwise, so on the
mesh through which the drive's power reaches the gear (the gear driven) the load presses the
drive flank when the gear turns clockwise; on the meshes it drives (the drive gear, a gear
reached over a shaft) when it turns counter-clockwise. A twist of the half raises d on every
mesh of the gear alike, so the half has one flank on all of them: on a gear that is driven
through one mesh and drives others (an idler), only the input mesh has the main half on its
loaded flank. The main half keeps both flanks: when the load beats the preload its back flank
stops the twist after the backlash (a one-flank main half would let the spring wind up by
(T - preload) / stiffness, the teeth passing through each other).

``journal = { clearance, viscosity, length, diameter, contact_stiffness[, contact_damping,
law] }`` replaces the two ``<em:bearing>`` springs of a gear on its own bearings by
``<em:journal>`` (engine_model/journal_bearing.py).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from ..journal_bearing import LAWS as JOURNAL_LAWS
from .document import InlineTable, Section

STEEL_DENSITY = 7850.0          # kg/m^3, the half's implied thickness (plausibility only)
SCISSOR_KEYS = ("preload", "stiffness", "inertia", "damping")
JOURNAL_KEYS = ("clearance", "viscosity", "length", "diameter", "contact_stiffness",
                "contact_damping", "law")
FILM_KEYS = ("viscosity", "length", "diameter")
BEARING_KEYS = ("bearing_stiffness", "bearing_damping", "bearing_damping_ratio")


@dataclass(frozen=True)
class ScissorSpec:
    """The free half of a scissor gear: preload (N m, > 0, its sign written by the builder),
    spring stiffness (N m/rad) and damping (N m s/rad), polar inertia (kg m^2) and the mass
    Pinocchio gets: that of a uniform disc of the gear's pitch diameter d and bore with this
    inertia, m = 8 J / (d^2 + bore^2). ``half_flank``: the one flank the half's meshes touch
    (drive or back); ``loaded_mesh``: the mesh whose loaded flank the main half carries
    (None: the gear drives all its meshes, each loaded on the same side)."""
    preload: float
    stiffness: float
    inertia: float
    damping: float
    mass: float
    half_flank: str
    loaded_mesh: str | None
    line: int | None

    @property
    def main_flank(self) -> str:
        return "back" if self.half_flank == "drive" else "drive"

    @property
    def signed_preload(self) -> float:
        """The <em:spring> preload: tau = -(preload + k q) on the twist q, and a twist q
        raises every mesh deflection of the half by r_b q; a back-flank half is turned to
        d < 0, so its preload is positive."""
        return self.preload if self.half_flank == "back" else -self.preload


@dataclass(frozen=True)
class JournalSpec:
    """A journal bearing with radial clearance (SI units; film numbers 0 with law none)."""
    clearance: float
    contact_stiffness: float
    contact_damping: float
    law: str
    viscosity: float
    length: float
    diameter: float
    line: int | None


def half_link(gear: str) -> str:
    return f"{gear}_half"


def scissor_joint(gear: str) -> str:
    return f"{gear}_scissor"


def half_mesh(mesh: str) -> str:
    return f"{mesh}_half"


def read_scissor(s: Section, gear, meshes, reached_by: tuple[str, str] | None
                 ) -> ScissorSpec:
    """``scissor = {...}`` of the gear section ``s`` (``gear`` its laid-out GearSpec with its
    nominal speed, ``meshes`` the train's MeshSpecs, ``reached_by`` how the power flow from
    the drive reaches the gear: ("mesh", name), ("shaft", gear) or None for the drive gear)."""
    if not isinstance(s.data["scissor"], dict):
        raise s.fail("'scissor' must be a table { preload = N m, stiffness = N m/rad, "
                     "inertia = kg m^2 }", "scissor")
    t = InlineTable(s, "scissor")
    t.check_keys(SCISSOR_KEYS)
    preload = t.number("preload", "N m", minimum=0.0, strictly=True)
    stiffness = t.number("stiffness", "N m/rad", minimum=0.0, strictly=True)
    inertia = t.number("inertia", "kg m^2", minimum=0.0, strictly=True)
    damping = t.number("damping", "N m s/rad", 0.0, minimum=0.0)
    own = [m for m in meshes if gear.name in (m.gear_a, m.gear_b)]
    if not own:
        raise t.fail("the gear has no mesh for the half to mesh with")
    if gear.speed == 0:
        raise t.fail("needs a [drive]: which flank the load presses follows the power flow "
                     "from the drive gear")
    d, bore = gear.pitch_diameter, gear.bore
    full = STEEL_DENSITY * math.pi / 4 * (d * d - bore * bore) * gear.face_width \
        * (d * d + bore * bore) / 8
    if inertia >= full:
        raise t.fail(f"'inertia' {inertia:g} kg m^2 is that of a steel half at least as wide "
                     f"as the gear ({full:.6g} kg m^2 at the face width "
                     f"{gear.face_width * 1e3:g} mm); the half is the thinner part", "inertia")
    driven = reached_by is not None and reached_by[0] == "mesh"
    # sign of the tooth force the load presses (F > 0: drive flank) on the mesh named
    main = -math.copysign(1.0, gear.speed) if driven else math.copysign(1.0, gear.speed)
    return ScissorSpec(preload, stiffness, inertia, damping,
                       8 * inertia / (d * d + bore * bore), "back" if main > 0 else "drive",
                       reached_by[1] if driven else None, t.line())


def read_journal(s: Section, gear) -> JournalSpec:
    """``journal = {...}`` of the gear section ``s`` (``gear`` its laid-out GearSpec)."""
    if not isinstance(s.data["journal"], dict):
        raise s.fail("'journal' must be a table { clearance = m, viscosity = Pa s, length = m, "
                     "diameter = m, contact_stiffness = N/m }", "journal")
    if gear.shaft_of:
        raise s.fail("journal: a compound gear sits on the bearings of its shaft's gear "
                     f"'{gear.shaft_of}'; put the journal there", "journal")
    if not gear.bearings:
        raise s.fail("journal: needs a gear on its own bearings (free x, y joints); this gear "
                     "has bearings = false", "journal")
    for key in BEARING_KEYS:
        if s.has(key):
            raise s.fail(f"'{key}': the journal replaces the bearing springs; give one of "
                         f"them", key)
    t = InlineTable(s, "journal")
    t.check_keys(JOURNAL_KEYS)
    law = t.text("law", "short_bearing")
    if law not in JOURNAL_LAWS:
        raise t.fail(f"'law' must be one of {', '.join(JOURNAL_LAWS)}, got {law!r}", "law")
    clearance = t.number("clearance", "m", minimum=0.0, strictly=True)
    if clearance > 1e-3:
        raise t.fail(f"'clearance' {clearance:g} m is implausible for a bushing (25-75 um); "
                     f"was it given in um or mm?", "clearance")
    film = {}
    for key, unit in zip(FILM_KEYS, ("Pa s", "m", "m")):
        if law == "short_bearing":
            film[key] = t.number(key, unit, minimum=0.0, strictly=True)
        elif t.has(key):
            raise t.fail(f"'{key}' needs law = \"short_bearing\"", key)
        else:
            film[key] = 0.0
    root = gear.pitch_diameter - 2.5 * gear.module
    if film["diameter"] >= root:
        raise t.fail(f"'diameter' {film['diameter']:g} m does not fit inside the gear (root "
                     f"diameter about {root:.6g} m)", "diameter")
    if law == "short_bearing" and clearance >= film["diameter"] / 2:
        raise t.fail(f"'clearance' {clearance:g} m must be below the journal radius "
                     f"{film['diameter'] / 2:g} m", "clearance")
    return JournalSpec(clearance, t.number("contact_stiffness", "N/m", minimum=0.0,
                                           strictly=True),
                       t.number("contact_damping", "N s/m", 0.0, minimum=0.0), law,
                       line=t.line(), **film)


def read_remedies(s: Section, gear, meshes, reached_by) -> dict:
    """The GearSpec fields ``scissor`` and ``journal`` of gear section ``s``."""
    return dict(scissor=read_scissor(s, gear, meshes, reached_by) if s.has("scissor") else None,
                journal=read_journal(s, gear) if s.has("journal") else None)
