"""A TOML train specification as parsed text: values with the line each came from.

``tomllib`` (stdlib) parses the file but keeps no positions, so the lines of tables and keys
are found by a second, line-based scan of the same text: a table header ``[name]`` or
``[[name]]`` opens a section (array tables counted from 0), and ``key = ...`` at the start of
a line belongs to the section above it. Keys inside inline tables and multi-line arrays get
the line of the key that holds them. Every message names the file, that line and the key.
"""
from __future__ import annotations

import difflib
import math
import re
import tomllib
from dataclasses import dataclass
from pathlib import Path

from ..errors import ModelError

_HEADER = re.compile(r"^\s*(\[\[?)\s*([A-Za-z0-9_.\-]+)\s*\]\]?\s*(#.*)?$")
_KEY = re.compile(r"^\s*([A-Za-z0-9_\-]+)\s*=")


class SpecError(ModelError):
    """A train specification that cannot be built: file, line, the key and what is wrong."""


def did_you_mean(word: str, choices) -> str:
    near = difflib.get_close_matches(word, list(choices), n=1)
    return f"; did you mean '{near[0]}'?" if near else ""


class Section:
    """One table of the spec (``[train]``, one ``[[gear]]``, ...) with its lines."""

    def __init__(self, doc: "SpecDocument", kind: str, index: int | None, data: dict,
                 header_line: int | None, key_lines: dict[str, int]):
        self.doc, self.kind, self.index, self.data = doc, kind, index, data
        self.header_line, self.key_lines = header_line, key_lines

    @property
    def label(self) -> str:
        name = self.data.get("name")
        if isinstance(name, str):
            return f"{self.kind} '{name}'"
        return f"[{self.kind}]" if self.index is None else f"{self.kind} #{self.index + 1}"

    def line(self, key: str | None = None) -> int | None:
        return self.key_lines.get(key, self.header_line) if key else self.header_line

    def fail(self, message: str, key: str | None = None) -> SpecError:
        return SpecError(f"{self.label}: {message}", self.doc.shown, self.line(key))

    def check_keys(self, allowed) -> None:
        for key in self.data:
            if key not in allowed:
                raise self.fail(f"unknown key '{key}'{did_you_mean(key, allowed)}", key)

    def has(self, key: str) -> bool:
        return key in self.data

    def text(self, key: str, default: str | None = None) -> str:
        if key not in self.data:
            if default is None:
                raise self.fail(f"needs '{key}'")
            return default
        value = self.data[key]
        if not isinstance(value, str) or not value.strip():
            raise self.fail(f"'{key}' must be a non-empty string, got {value!r}", key)
        return value

    def number(self, key: str, unit: str, default: float | None = None, *,
               minimum: float | None = None, strictly: bool = False,
               maximum: float | None = None, fallback: dict | None = None) -> float:
        """A finite number (TOML integer or float); from ``fallback`` ([defaults]) when the
        section lacks it, then ``default``; ``minimum``/``maximum`` bound it."""
        owner, value = self, self.data.get(key)
        if value is None and fallback is not None and key in fallback.data:
            owner, value = fallback, fallback.data[key]
        if value is None:
            if default is None:
                hint = " (or in [defaults])" if fallback is not None else ""
                raise self.fail(f"needs '{key}'{hint}")
            return default
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise owner.fail(f"'{key}' must be a number in {unit or '-'}, got {value!r}", key)
        value = float(value)
        shown = f" {unit}" if unit else ""
        if not math.isfinite(value):
            raise owner.fail(f"'{key}' must be finite, got {value!r}", key)
        if minimum is not None and (value < minimum or (strictly and value == minimum)):
            sign = ">" if strictly else ">="
            raise owner.fail(f"'{key}' must be {sign} {minimum:g}{shown}, got {value!r}", key)
        if maximum is not None and value > maximum:
            raise owner.fail(f"'{key}' must be <= {maximum:g}{shown}, got {value!r}", key)
        return value

    def integer(self, key: str, minimum: int) -> int:
        value = self.data.get(key)
        if value is None:
            raise self.fail(f"needs '{key}'")
        if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
            raise self.fail(f"'{key}' must be a whole number >= {minimum}, got {value!r}", key)
        return value

    def rows(self, key: str, width: int, what: str) -> list[tuple[float, ...]]:
        """``[[a, b, c], ...]``: rows of ``width`` finite numbers."""
        value = self.data.get(key)
        if not isinstance(value, list) or not value:
            raise self.fail(f"'{key}' must be a list of [{what}] rows, got {value!r}", key)
        out = []
        for row in value:
            if (not isinstance(row, list) or len(row) != width
                    or any(isinstance(v, bool) or not isinstance(v, (int, float))
                           or not math.isfinite(v) for v in row)):
                raise self.fail(f"'{key}': each row must be [{what}] ({width} numbers), got "
                                f"{row!r}", key)
            out.append(tuple(float(v) for v in row))
        return out


class InlineTable(Section):
    """An inline table of a section (``absorber = { ... }``): its messages name the section,
    the key that holds it and that key's line."""

    def __init__(self, owner: Section, key: str):
        super().__init__(owner.doc, key, None, owner.data[key], owner.line(key), {})
        self.owner, self.key = owner, key

    @property
    def label(self) -> str:
        return f"{self.owner.label}: {self.key}"


@dataclass
class SpecDocument:
    path: Path
    shown: str
    sections: dict[str, list[Section]]

    def single(self, kind: str, required: bool = False) -> Section | None:
        found = self.sections.get(kind, [])
        if not found:
            if required:
                raise SpecError(f"needs a [{kind}] table", self.shown, None)
            return None
        return found[0]

    def many(self, kind: str) -> list[Section]:
        return self.sections.get(kind, [])


SINGLE = ("train", "defaults", "drive", "camshaft", "valvetrain")   # the last two: valvetrain.py
MANY = ("gear", "mesh", "load", "valve")


def read_document(path: Path, shown: str | None = None) -> SpecDocument:
    """Parse a spec file; syntax errors and unknown tables are one-line SpecErrors."""
    shown = shown or str(path)
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise SpecError(f"cannot read the spec: {exc.strerror}", shown) from None
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        line = raw[:exc.start].count(b"\n") + 1
        raise SpecError(f"the spec is not UTF-8 text (byte 0x{raw[exc.start]:02x})", shown,
                        line) from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        match = re.search(r"\(at line (\d+), column \d+\)", str(exc))
        message = re.sub(r"\s*\(at line \d+, column \d+\)", "", str(exc)).strip()
        message = message[0].lower() + message[1:] if message else "invalid TOML"
        raise SpecError(f"invalid TOML: {message}", shown,
                        int(match.group(1)) if match else None) from None
    lines = _positions(text)
    sections: dict[str, list[Section]] = {}
    for kind, value in data.items():
        header = lines.get((kind, None)) or lines.get((kind, 0), (None, {}))
        if kind in SINGLE:
            if not isinstance(value, dict):
                raise SpecError(f"'{kind}' must be a table [{kind}]", shown, header[0])
            sections[kind] = [Section(None, kind, None, value, header[0], header[1])]
        elif kind in MANY:
            if not isinstance(value, list) or not all(isinstance(v, dict) for v in value):
                raise SpecError(f"'{kind}' must be an array of tables [[{kind}]]", shown,
                                header[0])
            sections[kind] = [Section(None, kind, i, v, *lines.get((kind, i), (None, {})))
                              for i, v in enumerate(value)]
        else:
            line = header[0] if header[0] else lines.get(("", None), (None, {}))[1].get(kind)
            raise SpecError(f"unknown table '{kind}'{did_you_mean(kind, SINGLE + MANY)}",
                            shown, line)
    doc = SpecDocument(path, shown, sections)
    for group in sections.values():
        for section in group:
            section.doc = doc
    return doc


def _positions(text: str) -> dict[tuple[str, int | None], tuple[int | None, dict[str, int]]]:
    """(table, array index or None) -> (header line, {key: line}) from a line scan."""
    out: dict[tuple[str, int | None], tuple[int | None, dict[str, int]]] = {("", None): (None, {})}
    counts: dict[str, int] = {}
    current: tuple[str, int | None] = ("", None)
    depth = 0           # open brackets of a multi-line array or inline table
    for number, line in enumerate(text.splitlines(), start=1):
        stripped = _strip_comment(line)
        if depth == 0:
            header = _HEADER.match(line)
            if header:
                name = header.group(2)
                if header.group(1) == "[[":
                    index = counts.get(name, -1) + 1
                    counts[name] = index
                    current = (name, index)
                else:
                    current = (name, None)
                out.setdefault(current, (number, {}))
                continue
            key = _KEY.match(stripped)
            if key:
                out[current][1].setdefault(key.group(1), number)
        depth = max(0, depth + stripped.count("[") + stripped.count("{")
                    - stripped.count("]") - stripped.count("}"))
    return out


def _strip_comment(line: str) -> str:
    """The line without a trailing comment (quotes respected, simple strings only)."""
    quote = None
    for i, ch in enumerate(line):
        if quote:
            if ch == quote:
                quote = None
        elif ch in "\"'":
            quote = ch
        elif ch == "#":
            return line[:i]
    return line
