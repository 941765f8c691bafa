"""Build any train spec, a camshaft and valve groups included: the URDF every command reads.

    engine_model.reference_engine.build_urdf("urdf/timing_train_i6.toml")

A spec without a ``[camshaft]`` is ``engine_model.spec.build_urdf``'s (the train layer). One
with a camshaft is written by ``engine_urdf`` (the reference engine's writer fed the checked
spec), which computes the quasi-static initial state on a draft of the model and so stands
above the system layer, here and not in ``engine_model.spec``. The committed
urdf/timing_train_i6.urdf is this function's output for urdf/timing_train_i6.toml.
"""
from __future__ import annotations

from pathlib import Path

from engine_model import spec as train_spec
from engine_model.spec.document import SpecDocument, read_document
from engine_model.spec.train import MeshSpec, TrainSpec, read_train
from engine_model.spec.valvetrain import read_valvetrain

from .engine_urdf import engine_text


def build_urdf(path: str | Path, out: str | Path | None = None, shown: str | None = None) -> str:
    """URDF text for the spec at ``path`` (written to ``out``, default beside the spec)."""
    path = Path(path)
    doc = read_document(path, shown)
    spec = read_train(doc)
    camshaft, valvetrain = read_valvetrain(doc, spec)
    if camshaft is None:
        return train_spec.build_urdf(path, out, shown)
    cam = doc.single("camshaft")
    if valvetrain is None:
        raise cam.fail("a [camshaft] needs a [valvetrain] and its [[valve]] kinds")
    if spec.drive is None:
        raise cam.fail("a camshaft needs a [drive]: its valves start moving with it")
    target = Path(out).parent if out is not None else path.parent
    if target.resolve() != path.parent.resolve():
        raise cam.fail(f"the valvetrain's table paths are relative to the spec: write the "
                       f"URDF beside it, in {path.parent}")
    note = doc.single("train").data.get("note", "")
    return engine_text(spec, mesh_order(doc, spec), camshaft, valvetrain,
                       valvetrain.firing_angle, path, note if isinstance(note, str) else "")


def mesh_order(doc: SpecDocument, spec: TrainSpec) -> list[MeshSpec]:
    """The meshes of the [[mesh]] tables in their order, then those ``mesh_with`` made."""
    listed = [frozenset(m.data["gears"]) for m in doc.many("mesh")]
    rank = {pair: i for i, pair in enumerate(listed)}
    return sorted(spec.meshes,
                  key=lambda m: rank.get(frozenset((m.gear_a, m.gear_b)), len(listed)))
