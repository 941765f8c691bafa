"""The rules of the model format's attributes, written once: the reader checks a file's
values with them, and the description's ``with_*`` variants check the Python API's values
with the same functions, so both refuse the same things with the same message.

Each check raises ModelError with the message alone (``mesh 'm': backlash must be >= 0 m,
got -0.0001``); the reader adds the file and line.
"""
from __future__ import annotations

import difflib
import math

import numpy as np

from .absorber import ATTRIBUTES as ABSORBER_ATTRIBUTES
from .journal_bearing import ATTRIBUTES as JOURNAL_ATTRIBUTES
from .errors import ModelError

CONTACT_LAWS: tuple[str, ...] = ("thesis", "elastobacklash")
ATTRIBUTES = {
    "gear": ("teeth", "base_radius", "module", "pressure_angle", "face_width", "profile_shift",
             "helix_angle"),
    "bearing": ("stiffness", "damping"),
    "mesh": ("name", "gear_a", "gear_b", "stiffness", "damping", "damping_ratio", "backlash",
             "line_of_action", "line_of_action_back", "law", "stiffness_variation",
             "damping_in_backlash", "flanks"),
    "contact": ("name", "joints", "coefficients", "stiffness", "damping", "backlash",
                "clearance", "sides", "offset", "law", "cam_joint", "cam_file", "cam_phase",
                "cam_scale"),
    "spring": ("joint", "stiffness", "damping", "preload"),
    "load": ("name", "joint", "torque", "file", "phase", "scale", "mean", "angle_joint"),
    "harmonic": ("order", "frequency", "amplitude", "phase"),
    "drive": ("joint", "speed", "speed_rpm", "file", "scale"),
    "initial": ("joint", "velocity", "position"),
    "gravity": ("xyz",),
    "absorber": ABSORBER_ATTRIBUTES,
    "journal": JOURNAL_ATTRIBUTES,
}
# number attributes of a mesh: unit, lower bound, bound excluded
MESH_NUMBERS = {"stiffness": ("N/m", 0.0, True), "damping": ("N s/m", 0.0, False),
                "damping_ratio": ("", 0.0, False), "backlash": ("m", 0.0, False),
                "damping_in_backlash": ("N s/m", 0.0, False)}
MESH_FLANKS: tuple[str, ...] = ("both", "drive", "back")
IMPLAUSIBLE_BACKLASH = 5e-3   # m; a timing gear's backlash is tens to hundreds of um


def unknown_attribute(what: str, key: str, valid) -> ModelError:
    near = difflib.get_close_matches(key, list(valid), n=1)
    hint = f"; did you mean '{near[0]}'?" if near else ""
    return ModelError(f"{what}: unknown attribute '{key}'{hint}")


def check_number(what: str, key: str, value, unit: str, minimum: float | None = None,
                 strictly: bool = False, raw: str | None = None) -> float:
    """``value`` as a float, finite and at least (above, with ``strictly``) ``minimum``."""
    shown = raw if raw is not None else repr(value)
    try:
        if isinstance(value, (bool, str)) and raw is None:
            raise TypeError
        number = float(value)
    except (TypeError, ValueError):
        raise ModelError(f"{what}: {key} must be a number, got {shown}" if raw is None else
                         f"{what}: {key} must be a number, got '{shown}'") from None
    if not math.isfinite(number):
        raise ModelError(f"{what}: {key} must be finite, got " +
                         (f"'{shown}'" if raw is not None else shown))
    if minimum is not None and (number < minimum or (strictly and number == minimum)):
        op = ">" if strictly else ">="
        raise ModelError(f"{what}: {key} must be {op} {minimum:g} {unit}, got {number:g}")
    return number


def check_law(what: str, law) -> str:
    if law not in CONTACT_LAWS:
        raise ModelError(f"{what}: law must be one of {', '.join(CONTACT_LAWS)}, got '{law}'")
    return law


def check_flanks(what: str, flanks) -> str:
    """A mesh's flanks: both (default), drive or back (a one-flank mesh, e.g. a scissor
    gear's halves: the teeth pass freely on the other flank)."""
    if flanks not in MESH_FLANKS:
        raise ModelError(f"{what}: flanks must be one of {', '.join(MESH_FLANKS)}, "
                         f"got '{flanks}'")
    return flanks


def check_direction(what: str, key: str, vector, raw: str | None = None
                    ) -> tuple[float, float, float]:
    """Three finite numbers, not all zero, as a unit vector."""
    shown = raw if raw is not None else repr(vector)
    try:
        parts = tuple(float(p) for p in vector)
    except (TypeError, ValueError):
        parts = ()
    if len(parts) != 3 or not all(math.isfinite(p) for p in parts):
        raise ModelError(f"{what}: {key} must be three numbers, got '{shown}'")
    norm = float(np.linalg.norm(parts))
    if norm == 0.0:
        raise ModelError(f"{what}: {key} must not be the zero vector")
    return tuple(float(x) for x in np.array(parts) / norm)  # type: ignore[return-value]


def one_damping(what: str, given) -> None:
    if "damping" in given and "damping_ratio" in given:
        raise ModelError(f"{what}: give damping or damping_ratio, not both")


def backlash_warning(what: str, backlash: float) -> str | None:
    """A unit slip (um or mm given as m), or None."""
    if backlash < IMPLAUSIBLE_BACKLASH:
        return None
    guess = backlash * 1e-6 if backlash >= 1.0 else backlash * 1e-3
    unit = "um" if backlash >= 1.0 else "mm"
    return (f"{what}: backlash {backlash:g} m is implausible for a gear mesh; was it given in "
            f"{unit}? ({backlash:g} {unit} = {guess:g} m)")
