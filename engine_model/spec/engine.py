"""URDF of a spec with a camshaft and valvetrain: the reference engine's writer.

The writer of camshaft segments, valve groups and the static initial state is
``engine_model.reference_engine`` (its gear train in the same file format as the rest), which
reads its numbers from its own spec, urdf/timing_train_i6.toml. So far it builds that spec
only; another spec with a [camshaft] is refused with that reason, not built wrongly. Before
writing, the numbers the writer derived are compared with the checked spec's (centres,
blanks, bearings, backlash, speeds), so that an edit of the TOML in a form the writer does
not read the same way is an error, not a silently different model.

The reference engine is imported on use: it reads its spec when it loads, and the general
train spec must not depend on that file being there or valid.
"""
from __future__ import annotations

import math
from pathlib import Path

from .document import SpecDocument, SpecError
from .train import TrainSpec

# the writer and the spec compute the same numbers by different sequences of a few
# correctly rounded operations: they agree to a few units in the last place
AGREE = 1e-12


def engine_urdf(doc: SpecDocument, spec: TrainSpec, target: Path) -> str:
    """The URDF text of the checked spec ``doc`` (laid out as ``spec``), to be written into
    the folder ``target``."""
    cam = doc.single("camshaft")
    try:
        from ..reference_engine import geometry
        from ..reference_engine.spec import BEARINGS, GEARS, SOURCE
        from ..reference_engine.urdf import urdf_text
    except KeyError as exc:          # a key the spec may leave out, the writer reads
        raise cam.fail(f"the reference engine's writer needs '{exc.args[0]}': it reads only "
                       f"the forms urdf/timing_train_i6.toml uses") from None
    if Path(doc.path).resolve() != SOURCE:
        raise cam.fail(f"a [camshaft] with valve groups is built by the reference engine's "
                       f"writer, which builds only its own spec ({SOURCE.name}) so far")
    if Path(target).resolve() != SOURCE.parent:
        raise cam.fail(f"the reference engine's URDF refers to its tables as ../torques/: "
                       f"write it beside the spec, in {SOURCE.parent}")
    centres, ratios = geometry.centres(), geometry.speed_ratios()
    drive = spec.gear(spec.drive.gear).speed
    for g in spec.gears:
        mass, inertia = geometry.blank(GEARS[g.name])
        derived = dict(centre=tuple(centres[g.name]), mass=mass,
                       inertia=inertia + GEARS[g.name].accessory_inertia,
                       speed=ratios[g.name] * drive)
        if g.name in BEARINGS:
            derived["bearing_damping"] = 2 * BEARINGS[g.name][1] * math.sqrt(
                BEARINGS[g.name][0] * geometry.bearing_mass(g.name))
        for key, value in derived.items():
            _agree(doc, f"gear '{g.name}'", key, getattr(g, key), value, g.line)
    records = geometry.mesh_records(centres)
    if {r[0] for r in records} != {m.name for m in spec.meshes}:
        raise cam.fail("the reference engine's writer lists other meshes than the spec")
    for name, _, _, _, backlash in records:
        mesh = next(m for m in spec.meshes if m.name == name)
        _agree(doc, f"mesh '{name}'", "backlash", mesh.backlash, backlash, mesh.line)
    return urdf_text()


def _agree(doc: SpecDocument, what: str, key: str, ours, theirs, line) -> None:
    a, b = (ours, theirs) if isinstance(ours, tuple) else ((ours,), (theirs,))
    scale = max(1.0, *(abs(v) for v in a)) if key == "centre" else max(abs(v) for v in a)
    if any(abs(x - y) > AGREE * max(scale, 1e-300) for x, y in zip(a, b)):
        raise SpecError(f"{what}: the reference engine's writer derives {key} {theirs!r}, the "
                        f"spec {ours!r}: it reads only the forms urdf/timing_train_i6.toml "
                        f"uses", doc.shown, line)
