"""Read a model file: URDF for the bodies and joints, our namespace for the gear-train data.

The file is parsed once with defusedxml (line numbers kept for messages), checked element by
element, and its URDF part handed to Pinocchio as the same text. Every check raises a
ModelError that names the file, the line and the element.
"""
from __future__ import annotations

import difflib
import os
import hashlib
import math
import warnings
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from . import absorber as absorber_element
from .errors import ModelError, ModelWarning
from .model import (CONTACT_LAWS, Bearing, Cam, Contact, Drive, Gear, GearTrain, Harmonic, Joint,
                    Load, Mesh, Spring)
from .paths import resolve_reference
from .tables import PeriodicTable, read_periodic_table
from .xmlsafe import XmlDocument, parse_xml

NAMESPACE = "urn:engine-model:gear-train:1"
NAMESPACE_PREFIX = "urn:engine-model:gear-train:"
TOP_LEVEL = ("mesh", "load", "drive", "initial", "gravity", "contact", "spring", "absorber")
IN_LINK = ("gear",)
IN_JOINT = ("bearing",)
IN_LOAD = ("harmonic",)
ATTRIBUTES = {
    "gear": ("teeth", "base_radius", "module", "pressure_angle", "face_width", "profile_shift",
             "helix_angle"),
    "bearing": ("stiffness", "damping"),
    "mesh": ("name", "gear_a", "gear_b", "stiffness", "damping", "damping_ratio", "backlash",
             "line_of_action", "line_of_action_back", "law", "stiffness_variation"),
    "contact": ("name", "joints", "coefficients", "stiffness", "damping", "backlash",
                "clearance", "sides", "offset", "law", "cam_joint", "cam_file", "cam_phase",
                "cam_scale"),
    "spring": ("joint", "stiffness", "damping", "preload"),
    "load": ("name", "joint", "torque", "file", "phase", "scale", "mean", "angle_joint"),
    "harmonic": ("order", "frequency", "amplitude", "phase"),
    "drive": ("joint", "speed", "speed_rpm", "file", "scale"),
    "initial": ("joint", "velocity", "position"),
    "gravity": ("xyz",),
    "absorber": absorber_element.ATTRIBUTES,
}
SUPPORTED_JOINTS = ("revolute", "continuous", "prismatic")
LOAD_COLUMNS = ("angle_deg", "torque_Nm")
CAM_COLUMNS = ("angle_deg", "lift_m")
VARIATION_COLUMNS = ("angle_deg", "stiffness_factor")
DRIVE_COLUMNS = ("angle_deg", "speed_rad_s")


def load_model(path: str | Path, allow_outside: bool = False,
               speed_rpm: float | None = None) -> GearTrain:
    """Read a gear-train model file (URDF with engine_model extension elements); with
    ``speed_rpm`` the drive runs at that speed and ``{rpm}`` tables are read for it."""
    model = _Reader(Path(path), allow_outside).read()
    return model.with_speed(speed_rpm) if speed_rpm is not None else model


def speed_table(model: GearTrain, template: str, rpm: float, kind: str):
    """Read the table ``template`` (a path with {rpm}) for ``rpm``; (table, sha256)."""
    from .model import _rpm_text
    path = Path(model.path)
    reference = template.replace("{rpm}", _rpm_text(rpm))
    real = resolve_reference(reference, path, None, f"{kind} table", model.allow_outside)
    if not real.is_file():
        folder = real.parent
        pattern = Path(template).name.replace("{rpm}", "*")
        found = sorted(folder.glob(pattern)) if folder.is_dir() else []
        speeds = []
        head, _, tail = Path(template).name.partition("{rpm}")
        for f in found:
            middle = f.name[len(head):len(f.name) - len(tail)] if tail else f.name[len(head):]
            if middle.isdigit():
                speeds.append(int(middle))
        have = (f" (tables exist for {', '.join(str(x) for x in sorted(speeds))} rpm)"
                if speeds else "")
        raise ModelError(f"no {kind} table for {_rpm_text(rpm)} rpm: '{reference}' not found"
                         f"{have}", model.path)
    columns = DRIVE_COLUMNS if kind == "drive" else LOAD_COLUMNS
    shown = os.path.normpath(path.parent / reference)
    table = read_periodic_table(real, columns, shown)
    return table, table.sha256


def _local(tag: str) -> tuple[str | None, str]:
    if tag.startswith("{"):
        ns, name = tag[1:].split("}", 1)
        return ns, name
    return None, tag


class _Reader:
    def __init__(self, path: Path, allow_outside: bool):
        self.path, self.allow_outside = path, allow_outside
        self.shown = str(path)
        self.files: list[tuple[str, str]] = []

    # --- helpers -----------------------------------------------------------------------
    def fail(self, message: str, element: ET.Element | None = None) -> ModelError:
        return ModelError(message, self.shown, self.doc.line(element) if element is not None
                          else None)

    def warn(self, message: str, element: ET.Element | None = None) -> None:
        line = self.doc.line(element) if element is not None else None
        where = f"{self.shown}:{line}: " if line else f"{self.shown}: "
        warnings.warn(where + message, ModelWarning, stacklevel=3)

    def label(self, kind: str, element: ET.Element) -> str:
        for key in ("name", "joint", "link"):
            if key in element.attrib:
                return f"{kind} '{element.attrib[key]}'"
        return kind

    def check_attributes(self, kind: str, element: ET.Element, what: str) -> None:
        if what == kind:
            what = self.label(kind, element)
        for key in element.attrib:
            if key not in ATTRIBUTES[kind]:
                near = difflib.get_close_matches(key, ATTRIBUTES[kind], n=1)
                hint = f"; did you mean '{near[0]}'?" if near else ""
                raise self.fail(f"{what}: unknown attribute '{key}'{hint}", element)

    def text(self, element: ET.Element, key: str, what: str, default: str | None = None) -> str:
        value = element.attrib.get(key)
        if value is None:
            if default is not None:
                return default
            raise self.fail(f"{what}: missing attribute '{key}'", element)
        return value.strip()

    def number(self, element: ET.Element, key: str, what: str, unit: str,
               default: float | None = None, minimum: float | None = None,
               strictly: bool = False) -> float:
        raw = element.attrib.get(key)
        if raw is None:
            if default is not None:
                return default
            raise self.fail(f"{what}: missing attribute '{key}'", element)
        try:
            value = float(raw)
        except ValueError:
            raise self.fail(f"{what}: {key} must be a number, got '{raw}'", element) from None
        if not math.isfinite(value):
            raise self.fail(f"{what}: {key} must be finite, got '{raw}'", element)
        if minimum is not None and (value < minimum or (strictly and value == minimum)):
            op = ">" if strictly else ">="
            raise self.fail(f"{what}: {key} must be {op} {minimum:g} {unit}, got {value:g}",
                            element)
        return value

    def vector(self, element: ET.Element, key: str, what: str) -> tuple[float, float, float]:
        raw = self.text(element, key, what)
        try:
            parts = tuple(float(p) for p in raw.split())
        except ValueError:
            parts = ()
        if len(parts) != 3 or not all(math.isfinite(p) for p in parts):
            raise self.fail(f"{what}: {key} must be three numbers, got '{raw}'", element)
        return parts  # type: ignore[return-value]

    def table(self, element: ET.Element, what: str, columns: tuple[str, str],
              key: str = "file") -> PeriodicTable:
        reference = self.text(element, key, what)
        if "{rpm}" in reference:
            if self.rpm is None:
                raise self.fail(f"{what}: a table path with {{rpm}} needs an <em:drive>",
                                element)
            from .model import _rpm_text
            reference = reference.replace("{rpm}", _rpm_text(self.rpm))
        line = self.doc.line(element)
        real = resolve_reference(reference, self.path, line, what, self.allow_outside)
        shown = os.path.normpath(self.path.parent / reference) if not Path(reference).is_absolute() else reference
        if not real.is_file():
            raise self.fail(f"{what}: table file not found: '{reference}'", element)
        table = read_periodic_table(real, columns, shown)
        self.files.append((reference, table.sha256))  # of the bytes it was read from
        return table

    # --- the file ------------------------------------------------------------------------
    def read(self) -> GearTrain:
        if not self.path.is_file():
            raise ModelError("model file not found", self.shown)
        raw = self.path.read_bytes()
        try:
            text = raw.decode("utf-8")
        except UnicodeDecodeError:
            raise ModelError("model file is not UTF-8 text", self.shown) from None
        self.doc: XmlDocument = parse_xml(text, self.shown)
        root = self.doc.root
        if _local(root.tag)[1] != "robot" or _local(root.tag)[0] is not None:
            raise self.fail(f"the root element must be <robot> (URDF), got <{root.tag}>", root)
        self.check_namespaces(root)
        links, joints = self.read_urdf(root)
        gears = self.read_gears(links)
        bearings = self.read_bearings(joints)
        elements = {kind: [] for kind in TOP_LEVEL}
        for child in root:
            ns, name = _local(child.tag)
            if ns == NAMESPACE:
                if name not in TOP_LEVEL:
                    place = ("inside <link>" if name in IN_LINK else "inside <joint>"
                             if name in IN_JOINT else "inside <em:load>")
                    raise self.fail(f"<em:{name}> belongs {place}, not at the top level", child)
                elements[name].append(child)
        joint_by_name = {j.name: j for j in joints}
        meshes = self.read_meshes(elements["mesh"], gears, links)
        contacts = self.read_contacts(elements["contact"], joint_by_name,
                                      {m.name for m in meshes})
        springs = self.read_springs(elements["spring"], joint_by_name)
        spring_joints = {s.joint for s in springs}
        for bearing in bearings:
            if bearing.joint in spring_joints:
                raise ModelError(f"joint '{bearing.joint}' has both an <em:bearing> and an "
                                 f"<em:spring>", self.shown, bearing.line)
        absorbers = []
        for element in elements["absorber"]:
            absorbers.append(self.read_absorber(element, gears, links, spring_joints | {
                b.joint for b in bearings}, {a.gear for a in absorbers}))
            a = absorbers[-1]       # its dampers, on the pendulum joints
            springs += [Spring(j, 0.0, a.damping, 0.0, a.line) for j in a.joints if a.damping]
        self.rpm = None
        drives = self.read_drives(elements["drive"], joint_by_name)
        if len(drives) == 1:
            self.rpm = drives[0].speed_rpm
        loads = self.read_loads(elements["load"], joint_by_name)
        velocity, position = self.read_initial(elements["initial"], joint_by_name)
        gravity = (0.0, 0.0, 0.0)
        if len(elements["gravity"]) > 1:
            raise self.fail("duplicate <em:gravity>", elements["gravity"][1])
        for element in elements["gravity"]:
            self.check_attributes("gravity", element, "gravity")
            gravity = self.vector(element, "xyz", "gravity")
        in_mesh = {m.gear_a for m in meshes} | {m.gear_b for m in meshes}
        for gear in gears:
            if gear.link not in in_mesh:
                self.warn(f"gear '{gear.link}' is in no mesh", links[gear.link][0])
        train = GearTrain(
            name=root.attrib.get("name", self.path.stem), path=self.shown,
            sha256=hashlib.sha256(raw).hexdigest(), urdf=text, joints=tuple(joints),
            gears=tuple(gears), bearings=tuple(bearings), meshes=tuple(meshes),
            loads=tuple(loads), contacts=tuple(contacts), springs=tuple(springs),
            drives=tuple(drives), initial_velocity=tuple(velocity),
            initial_position=tuple(position), gravity=gravity,
            referenced_files=tuple(self.files), allow_outside=self.allow_outside,
            fixed_joints=tuple(self.fixed), absorbers=tuple(absorbers))
        from .system import check_with_pinocchio, resolve_meshes
        try:
            train = resolve_meshes(train, self.fail_for_line)
        except RuntimeError as exc:
            raise self.fail(f"Pinocchio could not build the model: {exc}") from None
        check_with_pinocchio(train, self.fail_for_line)
        return train

    def fail_for_line(self, message: str, line: int | None) -> ModelError:
        return ModelError(message, self.shown, line)

    def check_namespaces(self, root: ET.Element) -> None:
        for element in root.iter():
            ns, name = _local(element.tag)
            if ns is None or ns == NAMESPACE:
                if ns == NAMESPACE and name not in ATTRIBUTES:
                    near = difflib.get_close_matches(name, list(ATTRIBUTES), n=1)
                    hint = f"; did you mean <em:{near[0]}>?" if near else ""
                    raise self.fail(f"unknown element <em:{name}>{hint}", element)
                continue
            if ns.startswith(NAMESPACE_PREFIX):
                raise self.fail(f"unsupported engine_model format version '{ns}' "
                                f"(this version reads '{NAMESPACE}')", element)

    # --- URDF --------------------------------------------------------------------------
    def read_urdf(self, root: ET.Element):
        links: dict[str, tuple[ET.Element, float | None, np.ndarray | None]] = {}
        for element in root.findall("link"):
            name = element.attrib.get("name")
            if not name:
                raise self.fail("<link> without a name", element)
            if name in links:
                raise self.fail(f"duplicate link name '{name}'", element)
            mass, inertia = None, None
            inertial = element.find("inertial")
            if inertial is not None:
                mass_el = inertial.find("mass")
                if mass_el is None:
                    raise self.fail(f"link '{name}': <inertial> without <mass>", inertial)
                mass = self.number(mass_el, "value", f"link '{name}'", "kg", minimum=0.0,
                                   strictly=True)
                inertia_el = inertial.find("inertia")
                if inertia_el is None:
                    raise self.fail(f"link '{name}': <inertial> without <inertia>", inertial)
                diag = [self.number(inertia_el, k, f"link '{name}'", "kg m^2", minimum=0.0)
                        for k in ("ixx", "iyy", "izz")]
                inertia = np.array(diag)
            links[name] = (element, mass, inertia)
        joints: list[Joint] = []
        self.fixed: list[tuple[str, str, str]] = []
        seen: set[str] = set()
        for element in root.findall("joint"):
            name = element.attrib.get("name")
            if not name:
                raise self.fail("<joint> without a name", element)
            if name in seen:
                raise self.fail(f"duplicate joint name '{name}'", element)
            seen.add(name)
            kind = element.attrib.get("type", "")
            parent, child = element.find("parent"), element.find("child")
            if parent is None or child is None:
                raise self.fail(f"joint '{name}': needs <parent> and <child>", element)
            for end in (parent, child):
                link = end.attrib.get("link")
                if link not in links:
                    raise self.fail(f"joint '{name}': no link named '{link}'", end)
            if kind == "fixed":
                self.fixed.append((name, parent.attrib["link"], child.attrib["link"]))
                continue
            if kind not in SUPPORTED_JOINTS:
                raise self.fail(f"joint '{name}': type '{kind}' is not supported "
                                f"(use {', '.join(SUPPORTED_JOINTS)} or fixed)", element)
            joints.append(Joint(name, kind, parent.attrib["link"], child.attrib["link"],
                                self.doc.line(element)))
        if not joints:
            raise self.fail("the model has no moving joints", root)
        self.joint_elements = {e.attrib.get("name"): e for e in root.findall("joint")}
        return links, joints

    def read_gears(self, links) -> list[Gear]:
        gears = []
        for name, (element, mass, inertia) in links.items():
            found = [c for c in element if _local(c.tag) == (NAMESPACE, "gear")]
            for child in element:
                ns, tag = _local(child.tag)
                if ns == NAMESPACE and tag != "gear":
                    raise self.fail(f"<em:{tag}> does not belong inside <link>", child)
            if len(found) > 1:
                raise self.fail(f"link '{name}': more than one <em:gear>", found[1])
            if not found:
                continue
            g = found[0]
            what = f"gear '{name}'"
            self.check_attributes("gear", g, what)
            if mass is None:
                raise self.fail(f"{what}: the link needs an <inertial> with mass and inertia", g)
            teeth = self.number(g, "teeth", what, "", minimum=1.0)
            if teeth != int(teeth):
                raise self.fail(f"{what}: teeth must be a whole number, got {teeth:g}", g)
            module = self.optional(g, "module", what, "m")
            pressure = self.optional(g, "pressure_angle", what, "deg")
            helix = self.number(g, "helix_angle", what, "deg", default=0.0)
            derived = None
            if module is not None and pressure is not None:
                alpha_t = math.atan(math.tan(math.radians(pressure)) / math.cos(math.radians(helix)))
                derived = 0.5 * teeth * module / math.cos(math.radians(helix)) * math.cos(alpha_t)
            if "base_radius" in g.attrib:
                base = self.number(g, "base_radius", what, "m", minimum=0.0, strictly=True)
                if derived is not None and abs(base - derived) > 1e-6 * derived:
                    raise self.fail(f"{what}: base_radius {base:g} m does not match teeth, "
                                    f"module and pressure angle ({derived:.9g} m)", g)
            elif derived is not None:
                base = derived
            else:
                raise self.fail(f"{what}: give base_radius, or module and pressure_angle", g)
            gears.append(Gear(
                name, int(teeth), base, module, pressure,
                self.optional(g, "face_width", what, "m"), self.doc.line(g),
                self.number(g, "profile_shift", what, "", default=0.0), helix))
        return gears

    def optional(self, element, key, what, unit, positive=True) -> float | None:
        if key not in element.attrib:
            return None
        return self.number(element, key, what, unit, minimum=0.0 if positive else None,
                           strictly=positive)

    def read_bearings(self, joints: list[Joint]) -> list[Bearing]:
        by_name = {j.name: j for j in joints}
        bearings = []
        for name, element in self.joint_elements.items():
            found = [c for c in element if _local(c.tag) == (NAMESPACE, "bearing")]
            for child in element:
                ns, tag = _local(child.tag)
                if ns == NAMESPACE and tag != "bearing":
                    raise self.fail(f"<em:{tag}> does not belong inside <joint>", child)
            if len(found) > 1:
                raise self.fail(f"joint '{name}': more than one <em:bearing>", found[1])
            if not found:
                continue
            b = found[0]
            what = f"bearing on joint '{name}'"
            self.check_attributes("bearing", b, what)
            if name not in by_name or by_name[name].type != "prismatic":
                raise self.fail(f"{what}: a bearing must sit on a prismatic joint", b)
            bearings.append(Bearing(
                name, self.number(b, "stiffness", what, "N/m", minimum=0.0, strictly=True),
                self.number(b, "damping", what, "N s/m", default=0.0, minimum=0.0),
                self.doc.line(b)))
        return bearings

    def read_meshes(self, elements, gears: list[Gear], links) -> list[Mesh]:
        gear_links = {g.link for g in gears}
        meshes, names = [], set()
        for element in elements:
            self.check_attributes("mesh", element, "mesh")
            name = self.text(element, "name", "mesh")
            what = f"mesh '{name}'"
            if name in names:
                raise self.fail(f"duplicate mesh name '{name}'", element)
            names.add(name)
            ends = []
            for key in ("gear_a", "gear_b"):
                link = self.text(element, key, what)
                if link not in links:
                    raise self.fail(f"{what}: no link named '{link}'", element)
                if link not in gear_links:
                    raise self.fail(f"{what}: link '{link}' is not a gear (it has no "
                                    f"<em:gear>)", element)
                ends.append(link)
            if ends[0] == ends[1]:
                raise self.fail(f"{what}: a gear cannot mesh with itself", element)
            backlash = self.number(element, "backlash", what, "m", minimum=0.0)
            if backlash >= 5e-3:
                guess = backlash * 1e-6 if backlash >= 1.0 else backlash * 1e-3
                unit = "um" if backlash >= 1.0 else "mm"
                self.warn(f"{what}: backlash {backlash:g} m is implausible for a gear mesh; "
                          f"was it given in {unit}? ({backlash:g} {unit} = {guess:g} m)", element)
            drive = self.direction(element, "line_of_action", what, allow_auto=True)
            back = (self.direction(element, "line_of_action_back", what)
                    if "line_of_action_back" in element.attrib else None)
            if drive is None and back is not None:
                raise self.fail(f"{what}: line_of_action_back needs an explicit line_of_action",
                                element)
            law = self.text(element, "law", what, default="thesis")
            if law not in CONTACT_LAWS:
                raise self.fail(f"{what}: law must be one of {', '.join(CONTACT_LAWS)}, got "
                                f"'{law}'", element)
            source = "given"
            if element.attrib.get("stiffness", "").strip() == "iso6336":
                source, stiffness = "iso6336", 0.0
                for link in ends:
                    gear = next(g for g in gears if g.link == link)
                    if not gear.has_geometry:
                        raise self.fail(f"{what}: stiffness=\"iso6336\" needs module, "
                                        f"pressure_angle and face_width on gear '{link}'", element)
            else:
                stiffness = self.number(element, "stiffness", what, "N/m", minimum=0.0,
                                        strictly=True)
            if "damping" in element.attrib and "damping_ratio" in element.attrib:
                raise self.fail(f"{what}: give damping or damping_ratio, not both", element)
            ratio = (self.number(element, "damping_ratio", what, "", minimum=0.0)
                     if "damping_ratio" in element.attrib else None)
            variation, variation_source = None, "none"
            spec = element.attrib.get("stiffness_variation")
            if spec is not None:
                if spec.strip() == "contact_ratio":
                    variation_source = "contact_ratio"
                    for link in ends:
                        gear = next(g for g in gears if g.link == link)
                        if not gear.has_geometry:
                            raise self.fail(f"{what}: stiffness_variation=\"contact_ratio\" "
                                            f"needs module, pressure_angle and face_width on "
                                            f"gear '{link}'", element)
                else:
                    variation = self.table(element, what, VARIATION_COLUMNS,
                                           key="stiffness_variation")
                    variation_source = spec.strip()
            meshes.append(Mesh(
                name, ends[0], ends[1], stiffness,
                self.number(element, "damping", what, "N s/m", default=0.0, minimum=0.0),
                backlash, drive, law, self.doc.line(element), back, ratio, source, variation,
                variation_source))
        return meshes

    def direction(self, element, key, what, allow_auto=False):
        if allow_auto and element.attrib.get(key, "").strip() == "auto":
            return None
        vector = np.array(self.vector(element, key, what))
        norm = float(np.linalg.norm(vector))
        if norm == 0.0:
            raise self.fail(f"{what}: {key} must not be the zero vector", element)
        return tuple(float(x) for x in vector / norm)

    def read_contacts(self, elements, joints: dict[str, Joint], taken: set[str]):
        contacts = []
        for element in elements:
            self.check_attributes("contact", element, "contact")
            name = self.text(element, "name", "contact")
            what = f"contact '{name}'"
            if name in taken:
                raise self.fail(f"duplicate contact name '{name}' (meshes and contacts share "
                                f"one name space)", element)
            taken.add(name)
            names = self.text(element, "joints", what).split()
            try:
                coefficients = tuple(float(c) for c in self.text(element, "coefficients",
                                                                 what).split())
            except ValueError:
                raise self.fail(f"{what}: coefficients must be numbers", element) from None
            if len(names) != len(coefficients) or not names:
                raise self.fail(f"{what}: joints and coefficients must have the same, non-zero "
                                f"length", element)
            for joint in names:
                if joint not in joints:
                    raise self.fail(f"{what}: no joint named '{joint}'", element)
            sides = self.text(element, "sides", what, default="one")
            if sides not in ("one", "two"):
                raise self.fail(f"{what}: sides must be 'one' or 'two', got '{sides}'", element)
            if sides == "two":
                backlash = self.number(element, "backlash", what, "m", default=0.0, minimum=0.0)
            else:
                if "backlash" in element.attrib:
                    raise self.fail(f"{what}: a one-sided contact takes clearance=, not "
                                    f"backlash=", element)
                backlash = 2 * self.number(element, "clearance", what, "m", default=0.0,
                                           minimum=0.0)
            cam = None
            if "cam_joint" in element.attrib or "cam_file" in element.attrib:
                joint = self.text(element, "cam_joint", what)
                if joint not in joints or not joints[joint].is_rotational:
                    raise self.fail(f"{what}: cam_joint '{joint}' is not a revolute or "
                                    f"continuous joint", element)
                cam = Cam(joint, self.table(element, what, CAM_COLUMNS, key="cam_file"),
                          self.number(element, "cam_phase", what, "deg", default=0.0),
                          self.number(element, "cam_scale", what, "", default=1.0))
            law = self.text(element, "law", what, default="thesis")
            if law not in CONTACT_LAWS:
                raise self.fail(f"{what}: law must be one of {', '.join(CONTACT_LAWS)}, got "
                                f"'{law}'", element)
            contacts.append(Contact(
                name, tuple(names), coefficients,
                self.number(element, "stiffness", what, "N/m", minimum=0.0, strictly=True),
                self.number(element, "damping", what, "N s/m", default=0.0, minimum=0.0),
                backlash, sides == "two", self.number(element, "offset", what, "m", default=0.0),
                cam, law, self.doc.line(element)))
        return contacts

    def read_springs(self, elements, joints: dict[str, Joint]):
        springs, seen = [], set()
        for element in elements:
            self.check_attributes("spring", element, "spring")
            joint = self.text(element, "joint", "spring")
            what = f"spring on joint '{joint}'"
            if joint not in joints:
                raise self.fail(f"spring: no joint named '{joint}'", element)
            if joint in seen:
                raise self.fail(f"duplicate spring on joint '{joint}'", element)
            seen.add(joint)
            unit = "N/m" if joints[joint].type == "prismatic" else "N m/rad"
            springs.append(Spring(
                joint, self.number(element, "stiffness", what, unit, minimum=0.0),
                self.number(element, "damping", what, unit.replace("/", " s/"), default=0.0,
                            minimum=0.0),
                self.number(element, "preload", what, "N", default=0.0), self.doc.line(element)))
        return springs

    def read_loads(self, elements, joints: dict[str, Joint]) -> list[Load]:
        loads, names = [], set()
        for element in elements:
            self.check_attributes("load", element, "load")
            name = self.text(element, "name", "load")
            what = f"load '{name}'"
            if name in names:
                raise self.fail(f"duplicate load name '{name}'", element)
            names.add(name)
            joint = self.text(element, "joint", what)
            if joint not in joints:
                raise self.fail(f"{what}: no joint named '{joint}'", element)
            harmonics = [c for c in element if _local(c.tag) == (NAMESPACE, "harmonic")]
            for child in element:
                if _local(child.tag) != (NAMESPACE, "harmonic"):
                    raise self.fail(f"{what}: unexpected <{_local(child.tag)[1]}> inside "
                                    f"<em:load>", child)
            given = [k for k in ("torque", "file", "mean") if k in element.attrib]
            if harmonics and "mean" not in given:
                given.append("mean")
            if len(given) != 1:
                raise self.fail(f"{what}: give exactly one of torque=, file= or mean= with "
                                f"<em:harmonic> terms", element)
            phase = self.number(element, "phase", what, "deg", default=0.0)
            scale = self.number(element, "scale", what, "", default=1.0)
            line = self.doc.line(element)
            kind = given[0]
            angle_joint = element.attrib.get("angle_joint")
            if angle_joint is not None:
                if angle_joint not in joints or not joints[angle_joint].is_rotational:
                    raise self.fail(f"{what}: angle_joint '{angle_joint}' is not a revolute or "
                                    f"continuous joint", element)
            template = element.attrib.get("file") if "{rpm}" in element.attrib.get("file", "") \
                else None
            extra = dict(angle_joint=angle_joint, file_template=template)
            if kind == "torque":
                loads.append(Load(name, joint, "constant", torque=self.number(
                    element, "torque", what, "N m"), scale=scale, phase_deg=phase, line=line,
                    **extra))
            elif kind == "file":
                if not joints[joint].is_rotational and angle_joint is None:
                    raise self.fail(f"{what}: a table load needs a revolute or continuous "
                                    f"joint, or an angle_joint", element)
                loads.append(Load(name, joint, "table", table=self.table(
                    element, what, LOAD_COLUMNS), phase_deg=phase, scale=scale, line=line,
                    **extra))
            else:
                terms = []
                for h in harmonics:
                    self.check_attributes("harmonic", h, what)
                    if ("order" in h.attrib) == ("frequency" in h.attrib):
                        raise self.fail(f"{what}: <em:harmonic> needs one of order= (per "
                                        f"revolution of the joint) or frequency= (Hz)", h)
                    key, unit = ("order", "") if "order" in h.attrib else ("frequency", "Hz")
                    terms.append(Harmonic(
                        self.number(h, key, what, unit, minimum=0.0, strictly=True),
                        self.number(h, "amplitude", what, "N m"),
                        math.radians(self.number(h, "phase", what, "deg", default=0.0)),
                        in_time=key == "frequency"))
                loads.append(Load(name, joint, "harmonic", torque=self.number(
                    element, "mean", what, "N m", default=0.0), harmonics=tuple(terms),
                    phase_deg=phase, scale=scale, line=line, **extra))
        return loads

    def read_drives(self, elements, joints: dict[str, Joint]) -> list[Drive]:
        drives, seen = [], set()
        for element in elements:
            self.check_attributes("drive", element, "drive")
            joint = self.text(element, "joint", "drive")
            what = f"drive on joint '{joint}'"
            if joint not in joints:
                raise self.fail(f"drive: no joint named '{joint}'", element)
            if joint in seen:
                raise self.fail(f"duplicate drive on joint '{joint}'", element)
            if not joints[joint].is_rotational:
                raise self.fail(f"{what}: a drive needs a revolute or continuous joint", element)
            seen.add(joint)
            if ("speed" in element.attrib) == ("speed_rpm" in element.attrib):
                raise self.fail(f"{what}: give one of speed= (rad/s) or speed_rpm=", element)
            if "speed" in element.attrib:
                speed = self.number(element, "speed", what, "rad/s")
            else:
                speed = self.number(element, "speed_rpm", what, "rpm") * 2 * math.pi / 60
            self.rpm = abs(speed) * 60 / (2 * math.pi)
            table = self.table(element, what, DRIVE_COLUMNS) if "file" in element.attrib else None
            template = element.attrib.get("file") if "{rpm}" in element.attrib.get("file", "") \
                else None
            drives.append(Drive(joint, speed, table,
                                self.number(element, "scale", what, "", default=1.0),
                                self.doc.line(element), template))
        self.rpm = None
        return drives

    def read_absorber(self, element, gears, links, taken, done):
        """<em:absorber>, checked against its bodies by engine_model/absorber.py."""
        self.check_attributes("absorber", element, "absorber")
        what = f"absorber on '{element.attrib.get('gear', '')}'"
        values = {k: self.number(element, k, what, unit, default=d, minimum=low, strictly=s)
                  for k, unit, d, low, s in absorber_element.NUMBERS}
        try:
            return absorber_element.from_urdf(
                self.text(element, "gear", "absorber"), values, {g.link for g in gears}, done,
                self.joint_elements, links, taken, self.doc.line(element))
        except absorber_element.AbsorberMismatch as exc:
            raise self.fail(f"{what}: {exc}", element if exc.element is None else exc.element
                            ) from None

    def read_initial(self, elements, joints: dict[str, Joint]):
        velocity, position, seen = [], [], set()
        for element in elements:
            self.check_attributes("initial", element, "initial")
            joint = self.text(element, "joint", "initial")
            if joint not in joints:
                raise self.fail(f"initial: no joint named '{joint}'", element)
            if joint in seen:
                raise self.fail(f"duplicate <em:initial> for joint '{joint}'", element)
            seen.add(joint)
            unit = joints[joint].unit
            what = f"initial state of joint '{joint}'"
            if "velocity" in element.attrib:
                velocity.append((joint, self.number(element, "velocity", what, unit + "/s")))
            if "position" in element.attrib:
                position.append((joint, self.number(element, "position", what, unit)))
        return velocity, position
