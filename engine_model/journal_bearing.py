"""Journal bearing with clearance: the ``<em:journal>`` description and its checks.

A gear's centre on its two prismatic bearing joints (x, y, in the gear's plane, orthogonal)
runs in a bushing of radial clearance c: inside the clearance only the oil film acts
(``law="short_bearing"``: the short-bearing (Ocvirk) film of engine_model/physics/journal.py,
with viscosity, length and diameter), beyond it a dry radial contact spring-damper
(contact_stiffness, contact_damping). The film's speed is the gear's rotation joint's (the
bushing is fixed): the continuous or revolute joint whose parent is the carrier the y joint
moves. The element replaces the two joints' <em:bearing> springs. The film is evaluated up
to ``eccentricity_limit`` (default 0.95) of the clearance and held there beyond (the stiff
film near eps = 1 and the reason for the default: engine_model/physics/journal.py).

    <em:journal joints="idler_x idler_y" clearance="5e-5" law="short_bearing"
                viscosity="0.01" length="0.02" diameter="0.05"
                contact_stiffness="1e9" contact_damping="200"/>
"""
from __future__ import annotations

from dataclasses import dataclass

from .errors import ModelError
from .physics.journal import ECCENTRICITY_LIMIT

ATTRIBUTES = ("joints", "clearance", "law", "viscosity", "length", "diameter",
              "contact_stiffness", "contact_damping", "eccentricity_limit")
LAWS = ("none", "short_bearing")
# (attribute, unit, default (None: required), minimum, strictly above it); the film's three
# only with the film law
NUMBERS = (("clearance", "m", None, 0.0, True), ("contact_stiffness", "N/m", None, 0.0, True),
           ("contact_damping", "N s/m", 0.0, 0.0, False))
FILM_NUMBERS = (("viscosity", "Pa s", None, 0.0, True), ("length", "m", None, 0.0, True),
                ("diameter", "m", None, 0.0, True),
                ("eccentricity_limit", "", ECCENTRICITY_LIMIT, None, False))


@dataclass(frozen=True)
class Journal:
    """One journal bearing (SI units; film numbers 0 without the film law)."""
    joint_x: str
    joint_y: str
    rotation: str              # the gear's rotation joint: the film's speed
    clearance: float           # m, radial
    contact_stiffness: float   # N/m
    contact_damping: float     # N s/m
    law: str = "none"          # or "short_bearing"
    viscosity: float = 0.0     # Pa s
    length: float = 0.0        # m
    diameter: float = 0.0      # m
    eccentricity_limit: float = ECCENTRICITY_LIMIT   # of c: the film is held beyond it
    line: int | None = None

    @property
    def name(self) -> str:
        return f"journal on {self.joint_x} {self.joint_y}"

    @property
    def has_film(self) -> bool:
        return self.law == "short_bearing"

    def describe(self) -> str:
        film = (f", short-bearing film mu = {self.viscosity:g} Pa s, L = {self.length:g} m, "
                f"D = {self.diameter:g} m, held beyond eps {self.eccentricity_limit:g}, speed of "
                f"{self.rotation}" if self.has_film
                else ", no oil film")
        return (f"journal {self.joint_x} {self.joint_y}: clearance {self.clearance * 1e6:.6g} "
                f"um, contact k = {self.contact_stiffness:.6g} N/m, c = "
                f"{self.contact_damping:.6g} N s/m{film}")


def journal_joints(what: str, names: list[str], joints: dict) -> tuple[str, str, str]:
    """(x, y, rotation) joint names of a journal, checked: two prismatic joints, y a child of
    x's carrier, and a rotational joint on y's carrier. ``joints``: name -> model.Joint."""
    if len(names) != 2:
        raise ModelError(f"{what}: joints must name two prismatic joints (x y), got "
                         f"{len(names)}")
    for name in names:
        if name not in joints:
            raise ModelError(f"{what}: no joint named '{name}'")
        if joints[name].type != "prismatic":
            raise ModelError(f"{what}: joint '{name}' is {joints[name].type}, not prismatic")
    x, y = (joints[n] for n in names)
    if y.parent != x.child:
        raise ModelError(f"{what}: joint '{y.name}' must move the carrier of joint '{x.name}'")
    rotation = [j for j in joints.values() if j.parent == y.child and j.is_rotational]
    if len(rotation) != 1:
        raise ModelError(f"{what}: the carrier of joint '{y.name}' needs one rotation joint "
                         f"(the gear's), found {len(rotation)}")
    return x.name, y.name, rotation[0].name


def journal_from_element(reader, element, what: str, joints: dict, taken: set) -> Journal:
    """The Journal of an <em:journal> element; ``reader`` the loader's ElementReader (its
    text and number readers, which add the file and line), ``taken`` the joints that have
    an <em:bearing> or <em:spring>. Raises ModelError with the message alone otherwise."""
    x, y, rotation = journal_joints(what, reader.text(element, "joints", what).split(), joints)
    law = reader.text(element, "law", what, default="none")
    if law not in LAWS:
        raise ModelError(f"{what}: law must be one of {', '.join(LAWS)}, got '{law}'")
    for joint in (x, y):
        if joint in taken:
            raise ModelError(f"{what}: joint '{joint}' also has an <em:bearing> or "
                             f"<em:spring>; the journal replaces them")
    numbers = NUMBERS + (FILM_NUMBERS if law == "short_bearing" else ())
    values = {k: reader.number(element, k, what, unit, default=d, minimum=low, strictly=s)
              for k, unit, d, low, s in numbers}
    if not 0.0 < values.get("eccentricity_limit", 0.5) < 1.0:
        raise ModelError(f"{what}: eccentricity_limit must be > 0 and < 1 (the film is "
                         f"singular at e = c), got {values['eccentricity_limit']:g}")
    if law != "short_bearing":
        for key, *_ in FILM_NUMBERS:
            if key in element.attrib:
                raise ModelError(f"{what}: {key} needs law=\"short_bearing\"")
    return Journal(x, y, rotation, law=law, line=reader.doc.line(element), **values)
