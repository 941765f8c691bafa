"""Centrifugal pendulum vibration absorber: the ``<em:absorber>`` description, its linear
theory, the names of the URDF bodies it stands for (written by spec/writer.py), and the
check that a file's bodies match it.

The absorber is made of real bodies on real joints, so that Pinocchio supplies their full
non-linear dynamics (centrifugal stiffening, amplitude detuning, coupling to the gear); the
element only says that they form an absorber, and with which numbers. Naming (i = 1..count):

    joint  <gear>_pendulum<i>_pivot   revolute, axis the gear's, parent the gear's link,
                                      origin on the pivot circle (radius R), the first on the
                                      gear frame's +x, the others every 360/count deg;
    link   <gear>_pendulum<i>         mass m at L from the pivot, radially outward at rest,
                                      polar inertia ``inertia`` about its centre of mass.

Linear theory (Den Hartog, Mechanical Vibrations, 4th ed., 1956, sec. 5.8; Shaw & Geist):
for a rotor at mean speed Omega and a pendulum angle phi relative to it, with a = m L^2 + I,
b = m R L and c = a + b, the small-amplitude equations are
    a phi'' + c_d phi' + b Omega^2 phi = -c theta''
    (J + count (m (R + L)^2 + I)) theta'' + count c phi'' = torque
so the tuned order is n_a = sqrt(b / a) (sqrt(R / L) for a point mass, I = 0) and, at order
n, the rotor answers a torque as a rigid body of inertia
    J_eff(n) = J + count (m (R + L)^2 + I) + count (c^2 / a) n^2 / (n_a^2 - n^2 + i n c_d / (a Omega))
(for I = 0, c_d = 0: J + count m (R + L)^2 n_a^2 / (n_a^2 - n^2), remedies.md).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

ATTRIBUTES = ("gear", "count", "mass", "pivot_radius", "length", "inertia", "damping")
# (attribute, unit, default (None: required), minimum, strictly above it)
NUMBERS = (("count", "", None, 1.0, False), ("mass", "kg", None, 0.0, True),
           ("pivot_radius", "m", None, 0.0, True), ("length", "m", None, 0.0, True),
           ("inertia", "kg m^2", 0.0, 0.0, False), ("damping", "N m s/rad", 0.0, 0.0, False))
MAX_COUNT = 64
GEOMETRY_RTOL = 1e-6       # pivots and centres of mass, relative to R and L
MASS_RTOL = 1e-9


def pivot_joint(gear: str, i: int) -> str:
    return f"{gear}_pendulum{i}_pivot"


def pendulum_link(gear: str, i: int) -> str:
    return f"{gear}_pendulum{i}"


@dataclass(frozen=True)
class Absorber:
    """``count`` pendulums of ``mass`` (kg) on the gear link ``gear``: pivots on a circle of
    ``pivot_radius`` R (m), centres of mass ``length`` L (m) beyond them, each with the polar
    inertia ``inertia`` (kg m^2, about its centre of mass) and a viscous ``damping``
    (N m s/rad) on its swing; ``gear_inertia`` is the gear link's own polar inertia."""
    gear: str
    count: int
    mass: float
    pivot_radius: float
    length: float
    inertia: float = 0.0
    damping: float = 0.0
    gear_inertia: float = 0.0
    line: int | None = None

    @property
    def joints(self) -> tuple[str, ...]:
        return tuple(pivot_joint(self.gear, i) for i in range(1, self.count + 1))

    @property
    def links(self) -> tuple[str, ...]:
        return tuple(pendulum_link(self.gear, i) for i in range(1, self.count + 1))

    @property
    def swing_inertia(self) -> float:
        """a = m L^2 + I: one pendulum's inertia about its pivot (kg m^2)."""
        return self.mass * self.length ** 2 + self.inertia

    @property
    def tuned_order(self) -> float:
        """n_a = sqrt(m R L / (m L^2 + I)); sqrt(R / L) for a point mass."""
        return math.sqrt(self.mass * self.pivot_radius * self.length / self.swing_inertia)

    @property
    def locked_inertia(self) -> float:
        """What the pendulums add to the gear's polar inertia when they do not swing."""
        return self.count * (self.mass * (self.pivot_radius + self.length) ** 2 + self.inertia)

    def added_inertia(self, order: float, speed: float | None = None) -> complex:
        """J_eff(n) - J of the linear theory at ``order`` n (per revolution of the gear); with
        the pendulums' damping, at the mean ``speed`` (rad/s) of the gear (complex then)."""
        a = self.swing_inertia
        c = a + self.mass * self.pivot_radius * self.length
        detuning = self.tuned_order ** 2 - order ** 2
        if self.damping and speed:
            detuning = detuning + 1j * order * self.damping / (a * abs(speed))
        if detuning == 0:
            return complex(math.inf)
        return self.locked_inertia + self.count * c * c / a * order ** 2 / detuning

    def effective_inertia(self, order: float, speed: float | None = None) -> complex:
        """J_eff(n): the gear's own inertia plus ``added_inertia``."""
        return self.gear_inertia + self.added_inertia(order, speed)

    def describe_lines(self, train) -> list[str]:
        """``check``'s lines: the bodies, the tuned order and J_eff at the loads' orders."""
        lines = [f"  absorber on {self.gear}: {self.count} pendulums of {self.mass:.6g} kg, "
                 f"pivot radius {self.pivot_radius * 1e3:.6g} mm, length "
                 f"{self.length * 1e3:.6g} mm, inertia {self.inertia:.6g} kg m^2, damping "
                 f"{self.damping:.6g} N m s/rad ({self.joints[0]} .. {self.joints[-1]})",
                 f"    tuned order {self.tuned_order:.6g} per revolution of {self.gear}; "
                 f"gear {self.gear_inertia:.6g} kg m^2 + pendulums locked "
                 f"{self.locked_inertia:.6g} kg m^2"]
        for name, order in load_orders(train, self.gear):
            if abs(order - self.tuned_order) <= 1e-9 * self.tuned_order:
                lines.append(f"    load {name}: order {order:.6g} of {self.gear}: exactly tuned "
                             f"(effective inertia infinite in the linear, undamped theory)")
                continue
            value = self.effective_inertia(order).real
            lines.append(f"    load {name}: order {order:.6g} of {self.gear}: effective "
                         f"inertia {value:.6g} kg m^2 (a free gear's order response x "
                         f"J/J_eff = {self.gear_inertia / value:.4g})")
        return lines


def load_orders(train, gear: str) -> list[tuple[str, float]]:
    """(load, order per revolution of ``gear``) of every harmonic term of the loads, and of
    the fundamental of every table load, converted by the ratio of the initial speeds of
    the load's angle joint and of the gear's joint (orders of loads on other shafts)."""
    speeds = dict(train.initial_velocity)
    by_child = {j.child: j.name for j in train.joints}
    own = speeds.get(by_child.get(gear), 0.0)
    if own == 0:
        return []
    out = []
    for load in train.loads:
        ratio = abs(speeds.get(load.angle_source, 0.0) / own)
        if ratio == 0:
            continue
        if load.kind == "harmonic":
            out += [(load.name, h.order * ratio) for h in load.harmonics if not h.in_time]
        elif load.kind == "table":
            out.append((load.name, 2 * math.pi / load.table.period * ratio))
    return out


# --- the check of a file's bodies against the element --------------------------------------
class AbsorberMismatch(ValueError):
    """What is wrong, and the XML element it is about (None: the <em:absorber> itself)."""

    def __init__(self, message: str, element=None):
        super().__init__(message)
        self.element = element


def from_urdf(gear: str, values: dict, gear_links: set[str], done: set[str], joints: dict,
              links: dict, taken: set[str], line: int | None) -> Absorber:
    """The Absorber of an element's numbers ``values``, checked against the file's bodies.

    ``gear_links``: links with an <em:gear>; ``done``: gears that have an absorber already;
    ``joints``: joint name -> <joint>; ``links``: link name -> (<link>, mass, inertia
    diagonal or None) as the loader reads them; ``taken``: joints with a spring or bearing."""
    if gear not in gear_links:
        raise AbsorberMismatch(f"no gear link named '{gear}' (a link with an <em:gear>)")
    if gear in done:
        raise AbsorberMismatch("a second absorber on this gear")
    count = values.pop("count")
    if count != int(count) or count > MAX_COUNT:
        raise AbsorberMismatch(f"count must be a whole number 1 .. {MAX_COUNT}, got {count:g}")
    turning = next((e for e in joints.values()
                    if e.find("child") is not None and e.find("child").attrib.get("link") == gear),
                   None)
    if turning is None or turning.attrib.get("type") not in ("revolute", "continuous"):
        raise AbsorberMismatch("the gear needs its own revolute or continuous joint")
    result = Absorber(gear, int(count), gear_inertia=float(links[gear][2][2]), line=line,
                      **values)
    check_bodies(result, joints, {n: v[0] for n, v in links.items()},
                 _vector(turning.find("axis"), "xyz", "1 0 0"), taken)
    return result


def _vector(element, key: str, default: str) -> np.ndarray:
    raw = (element.attrib.get(key, default) if element is not None else default)
    try:
        values = np.array([float(p) for p in raw.split()])
    except ValueError:
        values = np.zeros(0)
    if values.shape != (3,) or not np.all(np.isfinite(values)):
        raise AbsorberMismatch(f"{key} must be three numbers, got '{raw}'", element)
    return values


def _rotation(rpy: np.ndarray) -> np.ndarray:
    """URDF's fixed-axis roll, pitch, yaw: R = Rz(yaw) Ry(pitch) Rx(roll)."""
    (cr, cp, cy), (sr, sp, sy) = np.cos(rpy), np.sin(rpy)
    return np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                     [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                     [-sp, cp * sr, cp * cr]])


def _frame(element) -> tuple[np.ndarray, np.ndarray]:
    origin = element.find("origin") if element is not None else None
    return _vector(origin, "xyz", "0 0 0"), _rotation(_vector(origin, "rpy", "0 0 0"))


def check_bodies(absorber: Absorber, joints: dict, links: dict, gear_axis: np.ndarray,
                 taken: set[str]) -> None:
    """Raise AbsorberMismatch unless the file holds the bodies ``absorber`` describes.

    ``joints``: joint name -> <joint> element; ``links``: link name -> <link> element;
    ``gear_axis``: the gear's axis of rotation in its link frame; ``taken``: joints that
    carry another element (a spring or bearing), which a pendulum joint may not."""
    a = absorber
    axis = gear_axis / np.linalg.norm(gear_axis)
    first = None
    missing = [name for name in a.joints if name not in joints]
    if missing:
        raise AbsorberMismatch(f"no joint '{missing[0]}' (count {a.count} needs "
                               f"{a.joints[0]} .. {a.joints[-1]})")
    for i in range(1, a.count + 1):
        name, link = pivot_joint(a.gear, i), pendulum_link(a.gear, i)
        joint = joints[name]
        what = f"pendulum joint '{name}'"
        if joint.attrib.get("type") not in ("revolute", "continuous"):
            raise AbsorberMismatch(f"{what} must be revolute, got "
                                   f"'{joint.attrib.get('type')}'", joint)
        parent, child = joint.find("parent"), joint.find("child")
        if parent.attrib.get("link") != a.gear or child.attrib.get("link") != link:
            raise AbsorberMismatch(f"{what} must join '{a.gear}' (parent) to '{link}' (child), "
                                   f"got '{parent.attrib.get('link')}' to "
                                   f"'{child.attrib.get('link')}'", joint)
        if name in taken:
            raise AbsorberMismatch(f"{what} carries another element; the pendulums' damping "
                                   f"is the absorber's damping=", joint)
        pivot, turn = _frame(joint)
        swing = turn @ _vector(joint.find("axis"), "xyz", "1 0 0")
        if np.linalg.norm(np.cross(swing, axis)) > 1e-9 * np.linalg.norm(swing):
            raise AbsorberMismatch(f"{what}: axis {np.round(swing, 9).tolist()} is not the "
                                   f"gear's axis {np.round(axis, 9).tolist()}", joint)
        radial = pivot - axis * (axis @ pivot)
        radius = float(np.linalg.norm(radial))
        if abs(radius - a.pivot_radius) > GEOMETRY_RTOL * a.pivot_radius:
            raise AbsorberMismatch(f"{what}: pivot at radius {radius:.9g} m, the absorber's "
                                   f"pivot_radius is {a.pivot_radius:.9g} m", joint)
        if first is None:
            first = radial / radius
        angle = math.atan2(float(np.cross(first, radial) @ axis), float(first @ radial))
        want = 2 * math.pi * (i - 1) / a.count
        gap = (angle - want + math.pi) % (2 * math.pi) - math.pi
        if abs(gap) * a.pivot_radius > GEOMETRY_RTOL * a.pivot_radius:
            raise AbsorberMismatch(f"{what}: pivot at {math.degrees(angle) % 360:.6g} deg "
                                   f"from the first, equal spacing puts it at "
                                   f"{math.degrees(want):.6g} deg", joint)
        element = links.get(link)
        inertial = element.find("inertial") if element is not None else None
        if inertial is None:
            raise AbsorberMismatch(f"pendulum link '{link}' needs an <inertial>",
                                   element if element is not None else joint)
        mass = float(inertial.find("mass").attrib["value"])
        if abs(mass - a.mass) > MASS_RTOL * a.mass:
            raise AbsorberMismatch(f"pendulum link '{link}': mass {mass:.9g} kg, the "
                                   f"absorber's mass is {a.mass:.9g} kg", inertial)
        com_local, spin = _frame(inertial)
        arm = turn @ com_local
        arm = arm - axis * (axis @ arm)
        want_arm = a.length * radial / radius
        if np.linalg.norm(arm - want_arm) > GEOMETRY_RTOL * a.length:
            raise AbsorberMismatch(f"pendulum link '{link}': centre of mass "
                                   f"{np.linalg.norm(arm):.9g} m from the pivot at "
                                   f"{math.degrees(math.atan2(*_in_plane(arm, radial, axis))):.6g}"
                                   f" deg off the radius; the absorber puts it {a.length:.9g} m "
                                   f"radially outward", inertial)
        tensor = _inertia_tensor(inertial.find("inertia"))
        polar = float(axis @ (turn @ spin @ tensor @ spin.T @ turn.T) @ axis)
        if abs(polar - a.inertia) > MASS_RTOL * a.mass * a.length ** 2 + 1e-12 * a.inertia:
            raise AbsorberMismatch(f"pendulum link '{link}': polar inertia {polar:.9g} kg m^2 "
                                   f"about its centre of mass, the absorber's inertia is "
                                   f"{a.inertia:.9g} kg m^2", inertial)
    extra = pivot_joint(a.gear, a.count + 1)
    if extra in joints:
        raise AbsorberMismatch(f"joint '{extra}' follows the absorber's naming, but its count "
                               f"is {a.count}", joints[extra])


def _in_plane(arm: np.ndarray, radial: np.ndarray, axis: np.ndarray) -> tuple[float, float]:
    """(sin, cos)-like pair of the angle from ``radial`` to ``arm`` about ``axis``."""
    return float(np.cross(radial, arm) @ axis), float(radial @ arm)


def _inertia_tensor(element) -> np.ndarray:
    get = {k: float(element.attrib.get(k, 0.0)) for k in ("ixx", "iyy", "izz", "ixy", "ixz",
                                                           "iyz")}
    return np.array([[get["ixx"], get["ixy"], get["ixz"]], [get["ixy"], get["iyy"], get["iyz"]],
                     [get["ixz"], get["iyz"], get["izz"]]])
