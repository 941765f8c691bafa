"""URDF of a spec with a camshaft and valvetrain.

The writer is ``engine_model.reference_engine.engine_urdf`` (the reference engine's, fed the
checked spec: the committed urdf/timing_train_i6.urdf is its output for
urdf/timing_train_i6.toml). It computes the quasi-static initial state on a draft of the
model, so it stands above the system layer: imported on use, it imports nothing of the spec
package, and the train spec's readers load without it.
"""
from __future__ import annotations

from pathlib import Path

from .document import SpecDocument
from .train import MeshSpec, TrainSpec


def engine_urdf(doc: SpecDocument, spec: TrainSpec, camshaft, valvetrain, target: Path) -> str:
    """The URDF text of the checked spec ``doc`` (laid out as ``spec``, ``camshaft``,
    ``valvetrain``), to be written into the folder ``target``."""
    from ..reference_engine.engine_urdf import engine_text
    cam = doc.single("camshaft")
    if valvetrain is None:
        raise cam.fail("a [camshaft] needs a [valvetrain] and its [[valve]] kinds")
    if spec.drive is None:
        raise cam.fail("a camshaft needs a [drive]: its valves start moving with it")
    folder = Path(doc.path).parent
    if Path(target).resolve() != folder.resolve():
        raise cam.fail(f"the valvetrain's table paths are relative to the spec: write the "
                       f"URDF beside it, in {folder}")
    note = doc.single("train").data.get("note", "")
    return engine_text(spec, mesh_order(doc, spec), camshaft, valvetrain,
                       valvetrain.firing_angle, Path(doc.path),
                       note if isinstance(note, str) else "")


def mesh_order(doc: SpecDocument, spec: TrainSpec) -> list[MeshSpec]:
    """The meshes of the [[mesh]] tables in their order, then those ``mesh_with`` made."""
    listed = [frozenset(m.data["gears"]) for m in doc.many("mesh")]
    rank = {pair: i for i, pair in enumerate(listed)}
    return sorted(spec.meshes,
                  key=lambda m: rank.get(frozenset((m.gear_a, m.gear_b)), len(listed)))
