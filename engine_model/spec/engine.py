"""URDF of a spec with a camshaft and valvetrain: the reference engine's writer.

The writer of camshaft segments, valve groups and the static initial state is
``engine_model.reference_engine`` (its gear train in the same file format as the rest), which
reads its numbers from its own spec, urdf/timing_train_i6.toml. So far it builds that spec
only; another spec with a [camshaft] is refused with that reason, not built wrongly.
"""
from __future__ import annotations

from pathlib import Path

from ..reference_engine.spec import SOURCE
from ..reference_engine.urdf import urdf_text
from .document import SpecDocument


def engine_urdf(doc: SpecDocument, target: Path) -> str:
    """The URDF text of the checked spec ``doc``, written to the folder ``target``."""
    cam = doc.single("camshaft")
    if Path(doc.path).resolve() != SOURCE:
        raise cam.fail(f"a [camshaft] with valve groups is built by the reference engine's "
                       f"writer, which builds only its own spec ({SOURCE.name}) so far")
    if Path(target).resolve() != SOURCE.parent:
        raise cam.fail(f"the reference engine's URDF refers to its tables as ../torques/: "
                       f"write it beside the spec, in {SOURCE.parent}")
    return urdf_text()
