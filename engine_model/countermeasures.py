"""The countermeasure study on the reference engine (issue 17): baseline and four remedies,
each a spec edit of urdf/timing_train_i6.toml, run over engine speeds, rated by the impact
impulse per mesh (95 % intervals over measured cycles), the losses the remedy adds and its
run time. docs/countermeasures.md ("The countermeasure study") derives every parameter.

    baseline   the spec as it is
    scissor    scissor = { preload, stiffness, inertia, damping } on the FIP gear
    absorber   absorber = { count, mass, pivot_radius, length } on the cam gear, tuned 2.5 %
               above the FIP/valve order
    backlash   the FIP mesh's backlash halved
    bushings   journal = { clearance, viscosity, length, diameter, contact_stiffness,
               contact_damping } on the idlers (oil-film bushings)

Each variant's spec is written to OUT/models/<variant>.toml beside its built URDF, with a
copy of the tables the spec reads (so that its relative table paths hold and the study
folder is self-contained: OUT carries a ``.engine-model-root`` marker); each variant's
speeds are one resumable sweep (engine_model.sweep) in OUT/runs/<variant>. A remedy the
spec or the dynamics cannot express yet is ``pending``: named alone, it is a one-line
error; within all variants it is reported as pending and the rest run.
"""
from __future__ import annotations

import glob
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .errors import EngineModelError

DEFAULT_SPEC = Path(__file__).resolve().parents[1] / "urdf" / "timing_train_i6.toml"
VARIANTS = ("baseline", "scissor", "absorber", "backlash", "bushings")
TITLES = {"baseline": "baseline", "scissor": "scissor on the FIP gear",
          "absorber": "pendulum absorber on the cam gear",
          "backlash": "FIP-mesh backlash halved", "bushings": "oil-film idler bushings"}
# the reference engine's elements the remedies go on (urdf/timing_train_i6.toml)
FIP_GEAR, FIP_LOAD, FIP_MESH, CAM_GEAR = "fip", "fip", "idler1_fip", "cam"
IDLERS = ("idler1a", "idler2", "idler3")        # the gears on hydrodynamic journal bearings
TABLE_KEYS = ("file", "lift_table", "gas_table")  # spec keys that name a table file

# choices, each derived in docs/countermeasures.md
PRELOAD_MARGIN = 1.25       # scissor preload / the largest reverse tooth torque
SPRING_SHARE = 0.10         # k_s x (twist that takes up the backlash) / preload
HALF_SHARE = 0.5            # free half's inertia / the FIP gear blank's (half the width)
TWIST_DAMPING_RATIO = 0.05  # of the free half on its spring (friction between the halves)
TUNING = 1.025              # absorber order / excitation order (circular-path softening)
INERTIA_RATIO = 0.10        # count m (R + L)^2 / (cam gear + camshaft)
PENDULUMS = 4
PIVOT_SHARE = 0.8           # pivot radius / the cam gear's root radius
CLEARANCE_RATIO = 1e-3      # radial clearance / bushing diameter
OIL_VISCOSITY = 0.012       # Pa s: SAE 15W-40 at 100 C (SAE J300: 12.5-16.3 mm^2/s, 860 kg/m^3)


class PendingVariant(EngineModelError):
    """A remedy the train spec or the dynamics cannot express yet."""


@dataclass(frozen=True)
class Variant:
    name: str
    spec: Path                  # OUT/models/<name>.toml
    urdf: Path | None           # None when pending
    remedy: dict                # the keys it sets ({key: value}; bushings: per idler)
    pending: str = ""           # why it cannot run yet


def fail_line(doc, message: str) -> EngineModelError:
    return EngineModelError(f"{doc.shown}: countermeasures: {message}")


def section(doc, kind: str, name: str):
    for s in doc.many(kind):
        if s.data.get("name") == name:
            return s
    raise fail_line(doc, f"no [[{kind}]] named '{name}' (the study's remedies go on the "
                         f"reference engine's {FIP_GEAR}, {CAM_GEAR}, {FIP_MESH}, "
                         f"{', '.join(IDLERS)})")


def speed_tables(doc, template: str) -> dict[int, Path]:
    """rpm -> table file of a ``{rpm}`` template, relative to the spec."""
    pattern = str(doc.path.parent / template)
    found = {}
    for path in glob.glob(pattern.replace("{rpm}", "*")):
        middle = Path(path).name
        head, _, tail = Path(pattern).name.partition("{rpm}")
        text = middle[len(head):len(middle) - len(tail)] if tail else middle[len(head):]
        if text.isdigit():
            found[int(text)] = Path(path)
    if not found:
        raise fail_line(doc, f"no table matches '{template}'")
    return dict(sorted(found.items()))


def reverse_fip_torque(doc, spec) -> dict:
    """The largest torque (N m) that turns the FIP mesh onto its back flank, over the speeds
    of its tables: the most negative drawn torque (torques/fip_{rpm}.csv) plus the FIP's
    inertia times its largest angular acceleration (the crank's, from
    torques/crank_speed_{rpm}.csv, times the speed ratio): the two peaks added, a bound."""
    from .table_sources import DRIVE_COLUMNS, LOAD_COLUMNS
    from .tables import read_periodic_table
    load = next((l for l in spec.loads if l.name == FIP_LOAD), None)
    if load is None or load.file is None or spec.drive is None or spec.drive.file is None:
        raise fail_line(doc, f"needs the FIP load '{FIP_LOAD}' and the drive as {{rpm}} "
                             f"tables")
    fip = spec.gear(FIP_GEAR)
    ratio = abs(fip.speed / spec.gear(spec.drive.gear).speed)
    loads, drives = speed_tables(doc, load.file), speed_tables(doc, spec.drive.file)
    worst = dict(torque=0.0, drawn=0.0, inertial=0.0, rpm=0)
    for rpm, path in loads.items():
        table = read_periodic_table(path, LOAD_COLUMNS, str(path))
        reverse = -min(0.0, float(np.min(table.values * load.scale)))
        alpha = 0.0
        if rpm in drives:
            crank = read_periodic_table(drives[rpm], DRIVE_COLUMNS, str(drives[rpm]))
            omega = rpm * math.pi / 30 + spec.drive.scale * crank(crank.angle_rad)
            alpha = float(np.max(np.abs(omega * spec.drive.scale
                                        * crank.derivative(crank.angle_rad))))
        inertial = fip.inertia * ratio * alpha
        if reverse + inertial > worst["torque"]:
            worst = dict(torque=reverse + inertial, drawn=reverse, inertial=inertial, rpm=rpm)
    return dict(worst, strokes_per_rev=2 * math.pi / table.period, ratio=ratio)


def base_radius(g) -> float:
    return g.pitch_diameter / 2 * math.cos(math.radians(g.pressure_angle))


def root_radius(g) -> float:
    """ISO 53 basic rack: dedendum 1.25 m."""
    return g.pitch_diameter / 2 - 1.25 * g.module * (1 - g.profile_shift / 1.25)


def remedies(doc, spec) -> dict:
    """Each remedy's spec keys, derived from the spec and its tables (docs/
    countermeasures.md gives the derivation), with the numbers they came from:
    {variant: (where, {key: value}, {quantity: value})}."""
    from .spec import blank
    from .spec.valvetrain import read_valvetrain
    for name in (FIP_GEAR, CAM_GEAR, *IDLERS):
        section(doc, "gear", name)
    out = {"baseline": (None, {}, {})}
    fip = spec.gear(FIP_GEAR)
    meshes = [m for m in spec.meshes if FIP_GEAR in (m.gear_a, m.gear_b)]
    rev = reverse_fip_torque(doc, spec)
    preload = math.ceil(PRELOAD_MARGIN * rev["torque"])
    twist = max(m.backlash for m in meshes) / base_radius(fip)
    stiffness = SPRING_SHARE * preload / twist
    inertia = HALF_SHARE * blank(fip.module, fip.teeth, fip.helix_angle, fip.face_width,
                                 fip.bore)[1]
    damping = 2 * TWIST_DAMPING_RATIO * math.sqrt(stiffness * inertia)
    out["scissor"] = (("gear", FIP_GEAR), dict(preload=float(preload), stiffness=stiffness,
                                               inertia=inertia, damping=damping),
                      dict(rev, twist=twist))
    cam = spec.gear(CAM_GEAR)
    order = rev["strokes_per_rev"] * abs(fip.speed / cam.speed)   # FIP strokes per cam rev
    camshaft, _ = read_valvetrain(doc, spec)
    rotor = cam.inertia + (camshaft.inertia if camshaft is not None else 0.0)
    tuned = TUNING * order
    radius = PIVOT_SHARE * root_radius(cam)
    length = radius / tuned ** 2
    mass = INERTIA_RATIO * rotor / (PENDULUMS * (radius + length) ** 2)
    out["absorber"] = (("gear", CAM_GEAR), dict(count=PENDULUMS, mass=mass,
                                                pivot_radius=radius, length=length),
                       dict(order=order, tuned=tuned, rotor=rotor))
    mesh = next((m for m in spec.meshes if m.name == FIP_MESH), None)
    if mesh is None:
        raise fail_line(doc, f"no mesh named '{FIP_MESH}'")
    out["backlash"] = (("mesh", FIP_MESH), dict(backlash=mesh.backlash / 2),
                       dict(baseline=mesh.backlash))
    bushings = {}
    for name in IDLERS:
        g = spec.gear(name)
        bushings[name] = dict(clearance=CLEARANCE_RATIO * g.bore, viscosity=OIL_VISCOSITY,
                              length=g.face_width, diameter=g.bore,
                              contact_stiffness=g.bearing_stiffness,
                              contact_damping=g.bearing_damping)
    out["bushings"] = (("gear", IDLERS), bushings, {})
    return out


def toml_value(value) -> str:
    """A TOML value: numbers as repr (round-trips the double), tables inline."""
    if isinstance(value, dict):
        return "{ " + ", ".join(f"{k} = {toml_value(v)}" for k, v in value.items()) + " }"
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise TypeError(f"no TOML form for {value!r} here")
    return repr(value) if isinstance(value, int) else repr(float(value))


def edits(variant: str, remedy) -> list[tuple[str, str, str, object]]:
    """The (table kind, name, key, value) spec edits of a variant."""
    where, keys, _ = remedy
    if where is None:
        return []
    kind, names = where
    if variant == "bushings":      # the journal takes the place of the bearing springs
        return [(kind, name, key, value) for name in names for key, value in (
            ("bearing_stiffness", None), ("bearing_damping_ratio", None),
            ("bearing_damping", None), ("journal", keys[name]))]
    if variant == "backlash":
        return [(kind, names, key, value) for key, value in keys.items()]
    return [(kind, names, variant, keys)]


def edited_text(doc, text: str, changes) -> str:
    """The spec text with each (kind, name, key, value) set: the key's line replaced when
    the table has it, else a line added under the table's header; a value None removes the
    key's line (when the table has it)."""
    lines = text.splitlines(keepends=True)
    at = []
    for kind, name, key, value in changes:
        s = section(doc, kind, name)
        line = [] if value is None else [f"{key} = {toml_value(value)}   # countermeasure study\n"]
        if key in s.key_lines:
            at.append((s.key_lines[key] - 1, 1, line))
        elif value is not None:
            at.append((s.header_line, 0, line))
    for index, drop, line in sorted(at, key=lambda a: a[:2], reverse=True):
        lines[index:index + drop] = line
    return "".join(lines)


def copy_tables(doc, folder: Path, root: Path) -> list[Path]:
    """Copy every table file the spec names (``{rpm}`` templates: every speed's) to the
    same relative place from ``folder``, which must stay inside ``root``."""
    copied = []
    for group in doc.sections.values():
        for s in group:
            for key in TABLE_KEYS:
                ref = s.data.get(key)
                if not isinstance(ref, str):
                    continue
                target = (folder / ref).resolve()
                if Path(ref).is_absolute() or root.resolve() not in target.parents:
                    raise s.fail(f"the study copies '{ref}' beside its own models; it must "
                                 f"be a relative path that stays in {root}", key)
                sources = sorted(glob.glob(str(doc.path.parent / ref).replace("{rpm}", "*")))
                if not sources:
                    raise s.fail(f"'{ref}': no such table", key)
                for src in sources:
                    dst = (folder / Path(ref).parent / Path(src).name).resolve()
                    dst.parent.mkdir(parents=True, exist_ok=True)
                    if not dst.is_file() or dst.read_bytes() != Path(src).read_bytes():
                        from .atomic import write_bytes
                        write_bytes(dst, Path(src).read_bytes())
                    copied.append(dst)
    return copied


def pending_reason(variant: str) -> str:
    """Why a remedy cannot be written in the spec yet ("" when it can)."""
    from .spec.train import GEAR_KEYS
    key = {"scissor": "scissor", "bushings": "journal"}.get(variant)
    if key and key not in GEAR_KEYS:
        return (f"pending: the train spec has no '{key}' key on a [[gear]] yet "
                f"(issue 17; engine_model/spec/train.py)")
    return ""


def prepare(spec_path, out, variants=VARIANTS) -> list[Variant]:
    """Write each variant's spec and URDF into OUT/models (tables copied beside them);
    pending variants get their reason instead of a URDF."""
    from .atomic import write_text
    from .loader import load_model
    from .paths import ROOT_MARKER
    from .reference_engine.build import build_urdf
    from .spec.document import read_document
    from .spec.train import read_train
    from .system import build_system
    spec_path, out = Path(spec_path), Path(out)
    doc = read_document(spec_path, str(spec_path))
    spec = read_train(doc)
    found = remedies(doc, spec)
    text = spec_path.read_text(encoding="utf-8")
    folder = out / "models"
    folder.mkdir(parents=True, exist_ok=True)
    if not (out / ROOT_MARKER).is_file():
        write_text(out / ROOT_MARKER, "")
    copy_tables(doc, folder, out)
    result = []
    for name in variants:
        target = folder / f"{name}.toml"
        why = pending_reason(name)
        if why:
            result.append(Variant(name, target, None, found[name][1], why))
            continue
        write_text(target, edited_text(doc, text, edits(name, found[name])))
        urdf = target.with_suffix(".urdf")
        write_text(urdf, build_urdf(target, urdf, shown=str(target)))
        model = load_model(urdf)
        if model.journals:
            try:
                build_system(model)
            except EngineModelError as exc:
                result.append(Variant(name, target, None, found[name][1],
                                      f"pending: {exc}"))
                continue
        result.append(Variant(name, target, urdf, found[name][1]))
    return result
