"""Reading one XML element's attributes for the model reader: text, numbers, vectors and
directions checked by the shared attribute rules (engine_model/attributes.py), each failure
a ModelError with the file, the element's line and the element's name."""
from __future__ import annotations

import math
import warnings
import xml.etree.ElementTree as ET

from .attributes import ATTRIBUTES, check_direction, check_law, check_number, unknown_attribute
from .errors import ModelError, ModelWarning
from .xmlsafe import XmlDocument


def local_name(tag: str) -> tuple[str | None, str]:
    if tag.startswith("{"):
        ns, name = tag[1:].split("}", 1)
        return ns, name
    return None, tag


class ElementReader:
    """The attribute readers; ``shown`` is the file as messages name it, ``doc`` the parsed
    document (its element lines)."""
    shown: str
    doc: XmlDocument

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
                raise self.fail(unknown_attribute(what, key, ATTRIBUTES[kind]).detail, element)

    def text(self, element: ET.Element, key: str, what: str, default: str | None = None) -> str:
        value = element.attrib.get(key)
        if value is None:
            if default is not None:
                return default
            raise self.fail(f"{what}: missing attribute '{key}'", element)
        return value.strip()

    def number(self, element: ET.Element, key: str, what: str, unit: str,
               minimum: float | None = None, strictly: bool = False,
               default: float | None = None) -> float:
        raw = element.attrib.get(key)
        if raw is None:
            if default is not None:
                return default
            raise self.fail(f"{what}: missing attribute '{key}'", element)
        try:
            return check_number(what, key, raw, unit, minimum, strictly, raw=raw)
        except ModelError as exc:
            raise self.fail(exc.detail, element) from None

    def vector(self, element: ET.Element, key: str, what: str,
               default: str | None = None) -> tuple[float, float, float]:
        raw = self.text(element, key, what, default)
        try:
            parts = tuple(map(float, raw.split()))
        except ValueError:
            parts = ()
        if len(parts) != 3 or not all(map(math.isfinite, parts)):
            raise self.fail(f"{what}: {key} must be three numbers, got '{raw}'", element)
        return parts  # type: ignore[return-value]

    def fail_for_line(self, message: str, line: int | None) -> ModelError:
        return ModelError(message, self.shown, line)

    def optional(self, element, key, what, unit, positive=True) -> float | None:
        if key not in element.attrib:
            return None
        return self.number(element, key, what, unit, minimum=0.0 if positive else None,
                           strictly=positive)

    def law(self, element, what) -> str:
        try:
            return check_law(what, self.text(element, "law", what, default="thesis"))
        except ModelError as exc:
            raise self.fail(exc.detail, element) from None

    def direction(self, element, key, what, allow_auto=False):
        raw = self.text(element, key, what)
        if allow_auto and raw == "auto":
            return None
        try:
            return check_direction(what, key, raw.split(), raw=raw)
        except ModelError as exc:
            raise self.fail(exc.detail, element) from None
