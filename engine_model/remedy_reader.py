"""The model reader's part for the rattle remedies: a mesh's oil damping inside the backlash
and its flanks, and the journal bearing (engine_model/journal_bearing.py). Kept apart from
loader.py so that each module keeps to one job."""
from __future__ import annotations

from .attributes import MESH_NUMBERS, check_flanks
from .elements import ElementReader
from .errors import ModelError
from .journal_bearing import Journal, journal_from_element
from .model import Joint


class RemedyReader(ElementReader):
    """ElementReader with the remedies' attribute readers."""

    def mesh_remedies(self, element, what) -> dict:
        """A mesh's rattle remedies: damping_in_backlash (N s/m) and flanks."""
        try:
            flanks = check_flanks(what, self.text(element, "flanks", what, default="both"))
        except ModelError as exc:
            raise self.fail(exc.detail, element) from None
        return dict(damping_in_backlash=self.number(
            element, "damping_in_backlash", what, *MESH_NUMBERS["damping_in_backlash"],
            default=0.0), flanks=flanks)

    def read_journal(self, element, joints: dict[str, Joint], bearings, taken) -> Journal:
        """<em:journal>, read and checked by engine_model/journal_bearing.py."""
        what = f"journal on '{element.attrib.get('joints', '')}'"
        self.check_attributes("journal", element, what)
        try:
            return journal_from_element(self, element, what, joints,
                                        {b.joint for b in bearings} | set(taken))
        except ModelError as exc:
            raise self.fail(exc.detail, element) from None
