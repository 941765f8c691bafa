"""A train spec (.toml) read as a model file: its URDF built in memory (engine_model/spec)
as if it stood beside the spec, each element carrying the spec line it came from, so that
every message of the reader names the spec's file and line."""
from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

from .elements import local_name
from .spec import TrainSpec, read_plain_spec
from .spec.writer import write_urdf
from .xmlsafe import XmlDocument, parse_xml


def spec_document(path: Path, shown: str) -> XmlDocument:
    """The URDF of the spec at ``path`` (tables relative to its folder), parsed."""
    spec = read_plain_spec(path, shown)
    folder = path.parent.absolute()
    return spec_lines(parse_xml(write_urdf(spec, path.name, folder, folder), shown), spec)


def spec_lines(doc: XmlDocument, spec: TrainSpec) -> XmlDocument:
    """``doc`` (built from ``spec``) with each element's line the spec line of what it
    came from: a gear's links and joints carry its name (alone, or with a suffix: _x, _rot,
    _pendulum1), meshes and loads their spec names; children take their parent's line."""
    gears = sorted(((g.name, g.line) for g in spec.gears), key=lambda x: -len(x[0]))
    named = {"mesh": {m.name: m.line for m in spec.meshes},
             "load": {l.name: l.line for l in spec.loads},
             "journal": {f"{g.name}_x {g.name}_y": g.journal.line for g in spec.gears
                         if g.journal is not None}}
    named["mesh"].update({f"{m.name}_half": g.scissor.line for g in spec.gears if g.scissor
                          for m in spec.meshes if g.name in (m.gear_a, m.gear_b)})

    def of_gear(name: str) -> int | None:
        return next((line for g, line in gears if name == g or name.startswith(g + "_")),
                    None)
    lines: dict[ET.Element, int] = {}
    for element in doc.root:
        tag, a = local_name(element.tag)[1], element.attrib
        line = (named[tag].get(a.get("name", a.get("joints", ""))) if tag in named else
                spec.drive.line if tag == "drive" and spec.drive is not None else
                of_gear(a.get("name") or a.get("joint") or a.get("gear") or ""))
        if line is not None:
            lines.update((e, line) for e in element.iter())
    return XmlDocument(doc.root, lines, doc.text)
