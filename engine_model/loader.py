"""Read a model file: URDF for the bodies and joints, our namespace for the gear-train data.

The file is parsed once with defusedxml (line numbers kept for messages) and checked element
by element (engine_model/elements.py reads the attributes); the URDF part becomes a
BodyTree from which engine_model/kinematics.py builds the Pinocchio model (and
engine_model/geometry.py the mesh geometry) (Pinocchio's own
URDF parser is not used: it needs <limit> on every prismatic joint and is quadratic in the
number of links). Every check raises a ModelError that names the file, the line and the
element.
"""
from __future__ import annotations

import difflib
import hashlib
import math
import os
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from .absorber import NUMBERS as ABSORBER_NUMBERS
from .absorber import AbsorberMismatch
from .absorber import from_urdf as absorber_from_urdf
from .attributes import ATTRIBUTES, MESH_NUMBERS, backlash_warning, one_damping
from .elements import local_name
from .errors import ModelError
from .geometry import resolve_meshes, train_geometry, with_nominal_initial
from .model import (Bearing, BodyTree, Cam, Contact, Drive, Gear, GearTrain, Harmonic, Joint,
                    Link, Load, Mesh, Spring)
from .table_sources import (DRIVE_COLUMNS, LOAD_COLUMNS, SpeedTables, harmonic_drive_table,
                            rpm_text)
from .paths import resolve_reference
from .spec_source import spec_document
from .remedy_reader import RemedyReader
from .tables import PeriodicTable, read_periodic_table
from .xmlsafe import XmlDocument, parse_xml

NAMESPACE = "urn:engine-model:gear-train:1"
NAMESPACE_PREFIX = "urn:engine-model:gear-train:"
TOP_LEVEL = ("mesh", "load", "drive", "initial", "gravity", "contact", "spring", "absorber",
             "journal")
IN_LINK = ("gear",)
IN_JOINT = ("bearing",)
IN_LOAD = ("harmonic",)
# Pinocchio 4's Data holds nv x nv x nv tensors (second-order derivatives): measured
# createData 0.17 s / 0.15 GB at 100 joints, 1.1 s / 0.6 GB at 200, 10 s / 4.2 GB at 400
MAX_MOVING_JOINTS = 200
_ZERO = (0.0, 0.0, 0.0)
SUPPORTED_JOINTS = ("revolute", "continuous", "prismatic")
CAM_COLUMNS = ("angle_deg", "lift_m")
VARIATION_COLUMNS = ("angle_deg", "stiffness_factor")


def load_model(path: str | Path, allow_outside: bool = False,
               speed_rpm: float | None = None) -> GearTrain:
    """Read a gear-train model file (URDF with engine_model extension elements, or a train
    spec ``.toml``, built in memory as if its URDF stood beside it: docs/train-spec.md);
    with ``speed_rpm`` the drive runs at that speed and ``{rpm}`` tables are read for it."""
    model = _Reader(Path(path), allow_outside).read()
    return model.with_speed(speed_rpm) if speed_rpm is not None else model


class _Reader(RemedyReader):
    def __init__(self, path: Path, allow_outside: bool):
        self.path, self.allow_outside = path, allow_outside
        self.shown = str(path)
        self.files: list[tuple[str, str]] = []

    def table(self, element: ET.Element, what: str, columns: tuple[str, str],
              key: str = "file") -> PeriodicTable:
        reference = self.text(element, key, what)
        if "{rpm}" in reference:
            if self.rpm is None:
                raise self.fail(f"{what}: a table path with {{rpm}} needs an <em:drive>",
                                element)
            reference = reference.replace("{rpm}", rpm_text(self.rpm))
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
        spec = self.path.suffix.lower() == ".toml"       # built in memory, its lines kept
        self.doc: XmlDocument = (spec_document(self.path, self.shown) if spec else
                                 parse_xml(text, self.shown))
        text, root = self.doc.text, self.doc.root
        if local_name(root.tag)[1] != "robot" or local_name(root.tag)[0] is not None:
            raise self.fail(f"the root element must be <robot> (URDF), got <{root.tag}>", root)
        self.check_namespaces(root)
        links, joints = self.read_urdf(root)
        gears = self.read_gears(links)
        bearings = self.read_bearings(joints)
        elements = {kind: [] for kind in TOP_LEVEL}
        for child in root:
            ns, name = local_name(child.tag)
            if ns == NAMESPACE:
                if name not in TOP_LEVEL:
                    place = ("inside <link>" if name in IN_LINK else "inside <joint>"
                             if name in IN_JOINT else "inside <em:load> or <em:drive>")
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
        journals = [self.read_journal(element, joint_by_name, bearings, spring_joints)
                    for element in elements["journal"]]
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
            bodies=self.bodies, speed_tables=SpeedTables(self.shown, self.allow_outside),
            absorbers=tuple(absorbers), journals=tuple(journals))
        train = resolve_meshes(train, self.fail_for_line)
        return with_nominal_initial(train, train_geometry(train, self.fail_for_line))

    def check_namespaces(self, root: ET.Element) -> None:
        for element in root.iter():
            ns, name = local_name(element.tag)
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
        """Links and joints, checked as urdfdom checks them (names, one parent per link,
        one root), except that a prismatic or revolute joint needs no <limit>: limits mean
        nothing to a bearing or a gear."""
        links: dict[str, tuple[ET.Element, float | None, np.ndarray | None]] = {}
        self.links: list[Link] = []
        for element in root.findall("link"):
            name = element.attrib.get("name")
            if not name:
                raise self.fail("<link> without a name", element)
            if name in links:
                raise self.fail(f"duplicate link name '{name}'", element)
            mass, inertia = None, None
            what = f"link '{name}'"
            inertial = element.find("inertial")
            link = Link(name, line=self.doc.line(element))
            if inertial is not None:
                mass_el = inertial.find("mass")
                if mass_el is None:
                    raise self.fail(f"{what}: <inertial> without <mass>", inertial)
                mass = self.number(mass_el, "value", what, "kg", minimum=0.0, strictly=True)
                inertia_el = inertial.find("inertia")
                if inertia_el is None:
                    raise self.fail(f"{what}: <inertial> without <inertia>", inertial)
                diag = [self.number(inertia_el, k, what, "kg m^2", minimum=0.0)
                        for k in ("ixx", "iyy", "izz")]
                off = [self.number(inertia_el, k, what, "kg m^2", default=0.0)
                       for k in ("ixy", "ixz", "iyz")]
                inertia = np.array(diag)
                xyz, rpy = self.origin(inertial, what)
                link = Link(name, mass, xyz, rpy, (diag[0], off[0], off[1], diag[1], off[2],
                                                   diag[2]), self.doc.line(element))
            links[name] = (element, mass, inertia)
            self.links.append(link)
        joints: list[Joint] = []
        every: list[Joint] = []
        seen: set[str] = set()
        parent_of: dict[str, str] = {}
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
            if kind not in SUPPORTED_JOINTS and kind != "fixed":
                raise self.fail(f"joint '{name}': type '{kind}' is not supported "
                                f"(use {', '.join(SUPPORTED_JOINTS)} or fixed)", element)
            child_link = child.attrib["link"]
            if child_link in parent_of:
                raise self.fail(f"joint '{name}': link '{child_link}' already has a parent "
                                f"joint ('{parent_of[child_link]}'); a link has one parent",
                                element)
            parent_of[child_link] = name
            what = f"joint '{name}'"
            xyz, rpy = self.origin(element, what)
            axis = (1.0, 0.0, 0.0)
            axis_el = element.find("axis")
            if axis_el is not None and kind != "fixed":
                axis = self.direction(axis_el, "xyz", what)
            joint = Joint(name, kind, parent.attrib["link"], child_link, self.doc.line(element),
                          xyz, rpy, axis)
            every.append(joint)
            if kind != "fixed":
                joints.append(joint)
        if not joints:
            raise self.fail("the model has no moving joints", root)
        if len(joints) > MAX_MOVING_JOINTS:
            raise self.fail(f"the model has {len(joints)} moving joints; engine_model takes at "
                            f"most {MAX_MOVING_JOINTS}: Pinocchio's workspace grows as the cube "
                            f"of their number (200: 0.6 GB, 400: 4.2 GB). Links on fixed joints "
                            f"have no limit", root)
        roots = [name for name in links if name not in parent_of]
        if len(roots) != 1:
            raise self.fail("the links form no tree: every link but one (the root) needs a "
                            "parent joint, and no chain of joints may close on itself"
                            if not roots else f"more than one root link: "
                            f"{', '.join(repr(r) for r in roots[:4])}: every link but the root "
                            f"needs a parent joint", root)
        self.bodies = BodyTree(roots[0], tuple(self.links), tuple(every))
        self.check_tree()
        self.joint_elements = {e.attrib.get("name"): e for e in root.findall("joint")}
        return links, joints

    def check_tree(self) -> None:
        """Every link reachable from the root (a closed chain is not)."""
        children: dict[str, list[str]] = {}
        for joint in self.bodies.joints:
            children.setdefault(joint.parent, []).append(joint.child)
        reached, stack = {self.bodies.root}, [self.bodies.root]
        while stack:
            for child in children.get(stack.pop(), ()):
                if child not in reached:
                    reached.add(child)
                    stack.append(child)
        lost = [link for link in self.bodies.links if link.name not in reached]
        if lost:
            raise ModelError(f"link '{lost[0].name}' is on a closed chain of joints, not on "
                             f"the tree from the root '{self.bodies.root}'", self.shown,
                             lost[0].line)

    def origin(self, element: ET.Element, what: str):
        """The (xyz, rpy) of an element's <origin> (zeros without one)."""
        origin = element.find("origin")
        if origin is None:
            return _ZERO, _ZERO
        return tuple(self.vector(origin, key, f"{what}: origin") if key in origin.attrib
                     else _ZERO for key in ("xyz", "rpy"))

    def read_gears(self, links) -> list[Gear]:
        gears = []
        for name, (element, mass, inertia) in links.items():
            found = [c for c in element if local_name(c.tag) == (NAMESPACE, "gear")]
            for child in element:
                ns, tag = local_name(child.tag)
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

    def read_bearings(self, joints: list[Joint]) -> list[Bearing]:
        by_name = {j.name: j for j in joints}
        bearings = []
        for name, element in self.joint_elements.items():
            found = [c for c in element if local_name(c.tag) == (NAMESPACE, "bearing")]
            for child in element:
                ns, tag = local_name(child.tag)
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
            backlash = self.number(element, "backlash", what, *MESH_NUMBERS["backlash"])
            if message := backlash_warning(what, backlash):
                self.warn(message, element)
            drive = self.direction(element, "line_of_action", what, allow_auto=True)
            back = (self.direction(element, "line_of_action_back", what)
                    if "line_of_action_back" in element.attrib else None)
            if drive is None and back is not None:
                raise self.fail(f"{what}: line_of_action_back needs an explicit line_of_action",
                                element)
            law = self.law(element, what)
            source = "given"
            if element.attrib.get("stiffness", "").strip() == "iso6336":
                source, stiffness = "iso6336", 0.0
                for link in ends:
                    gear = next(g for g in gears if g.link == link)
                    if not gear.has_geometry:
                        raise self.fail(f"{what}: stiffness=\"iso6336\" needs module, "
                                        f"pressure_angle and face_width on gear '{link}'", element)
            else:
                stiffness = self.number(element, "stiffness", what, *MESH_NUMBERS["stiffness"])
            try:
                one_damping(what, element.attrib)
            except ModelError as exc:
                raise self.fail(exc.detail, element) from None
            ratio = (self.number(element, "damping_ratio", what, *MESH_NUMBERS["damping_ratio"])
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
                self.number(element, "damping", what, *MESH_NUMBERS["damping"], default=0.0),
                backlash, drive, law, self.doc.line(element), back, ratio, source, variation,
                variation_source, **self.mesh_remedies(element, what)))
        return meshes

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
            law = self.law(element, what)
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
            harmonics = self.harmonics(element, what, "N m")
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
                loads.append(Load(name, joint, "harmonic", torque=self.number(
                    element, "mean", what, "N m", default=0.0), harmonics=tuple(harmonics),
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
            terms = self.harmonics(element, what, "rad/s", in_time=False)
            if terms and "file" in element.attrib:
                raise self.fail(f"{what}: give file= or <em:harmonic> terms, not both", element)
            try:
                table = (self.table(element, what, DRIVE_COLUMNS) if "file" in element.attrib
                         else harmonic_drive_table(terms, f"{what}: harmonics") if terms else None)
            except ValueError as exc:
                raise self.fail(f"{what}: {exc}", element) from None
            template = element.attrib.get("file") if "{rpm}" in element.attrib.get("file", "") \
                else None
            drives.append(Drive(joint, speed, table,
                                self.number(element, "scale", what, "", default=1.0),
                                self.doc.line(element), template))
        self.rpm = None
        return drives

    def harmonics(self, element, what: str, unit: str, in_time: bool = True) -> list[Harmonic]:
        """The <em:harmonic> terms inside an <em:load> or <em:drive> (a drive's only per
        revolution of its joint: ``in_time`` False)."""
        terms = []
        for h in element:
            if local_name(h.tag) != (NAMESPACE, "harmonic"):
                raise self.fail(f"{what}: unexpected <{local_name(h.tag)[1]}> inside "
                                f"<em:{local_name(element.tag)[1]}>", h)
            self.check_attributes("harmonic", h, what)
            if ("order" in h.attrib) == ("frequency" in h.attrib) or (
                    not in_time and "order" not in h.attrib):
                raise self.fail(f"{what}: <em:harmonic> needs " + (
                    "one of order= (per revolution of the joint) or frequency= (Hz)" if in_time
                    else "order= (per revolution of the joint)"), h)
            key, hz = ("order", "") if "order" in h.attrib else ("frequency", "Hz")
            terms.append(Harmonic(
                self.number(h, key, what, hz, minimum=0.0, strictly=True),
                self.number(h, "amplitude", what, unit),
                math.radians(self.number(h, "phase", what, "deg", default=0.0)),
                in_time=key == "frequency"))
        return terms

    def read_absorber(self, element, gears, links, taken, done):
        """<em:absorber>, checked against its bodies by engine_model/absorber.py."""
        self.check_attributes("absorber", element, "absorber")
        what = f"absorber on '{element.attrib.get('gear', '')}'"
        values = {k: self.number(element, k, what, unit, default=d, minimum=low, strictly=s)
                  for k, unit, d, low, s in ABSORBER_NUMBERS}
        try:
            return absorber_from_urdf(
                self.text(element, "gear", "absorber"), values, {g.link for g in gears}, done,
                self.joint_elements, links, taken, self.doc.line(element))
        except AbsorberMismatch as exc:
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

