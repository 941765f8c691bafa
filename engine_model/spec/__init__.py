"""Train specifications: a short TOML file of gear data that builds the URDF model.

    engine-model build train.toml -o train.urdf      # or em.load_model("train.toml")

``read_spec`` checks every key (one line naming file, line and key, with "did you mean") and
lays the train out (gear centres from the operating centre distances, blanks, nominal speeds,
load signs); ``build_urdf`` writes it as the URDF text every other command reads (a spec with
a [camshaft] and valve groups: ``engine_model.reference_engine.build_urdf``, whose static
initial state needs the system layer). The keys: docs/train-spec.md.
"""
from __future__ import annotations

from pathlib import Path

from .document import SpecError, read_document
from .train import TrainSpec, blank, read_train
from .valvetrain import read_valvetrain
from .writer import write_urdf

__all__ = ["SpecError", "TrainSpec", "read_spec", "read_plain_spec", "build_urdf", "blank"]


def read_spec(path: str | Path, shown: str | None = None) -> TrainSpec:
    """The laid-out train of a spec file (its camshaft and valvetrain checked too)."""
    doc = read_document(Path(path), shown)
    spec = read_train(doc)
    read_valvetrain(doc, spec)
    return spec


def read_plain_spec(path: str | Path, shown: str | None = None) -> TrainSpec:
    """The laid-out train of a spec without a [camshaft] (what the reader can turn into a
    model by itself); a camshaft spec is refused in one line that says how to build it."""
    path = Path(path)
    doc = read_document(path, shown)
    spec = read_train(doc)
    camshaft, _ = read_valvetrain(doc, spec)
    if camshaft is not None:
        raise doc.single("camshaft").fail(
            f"a spec with a camshaft is built, then its URDF loaded: engine-model build "
            f"{doc.shown} -o {Path(doc.shown).with_suffix('.urdf')} (the valves' static "
            f"initial state needs engine_model.reference_engine.build_urdf)")
    return spec


def build_urdf(path: str | Path, out: str | Path | None = None, shown: str | None = None) -> str:
    """URDF text for the spec at ``path``; table paths are rewritten relative to the folder
    of ``out`` (default: the spec's own folder, where the URDF would stand beside it)."""
    path = Path(path)
    spec = read_plain_spec(path, shown)
    target = Path(out).parent if out is not None else path.parent
    return write_urdf(spec, path.name, path.parent.absolute(), target.absolute())
