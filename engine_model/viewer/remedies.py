"""How the viewer draws the rattle remedies, schematically (docs/viewer.md, "Remedies").

* The free half of a scissor gear (engine_model/scissor.py): a second gear, HALF_WIDTH of the
  main gear's face width thick, in front of the main gear's face (shifted along the axis
  towards the camera by half of both widths and a gap), blue (layout.SCISSOR_COLOUR). In the
  model both halves lie in one plane; the shift is the drawing's only.
* A centrifugal absorber's pendulums: discs at their masses (layout.pendulum_parts).
* A journal bearing (``<em:journal>``): the circle of its radial clearance c about the
  bushing's centre (the journal at x = y = 0) and the path of the journal's centre over the
  shown window, both magnified by the same factor S = max(X, JOURNAL_RING_SHAFT r_s / c)
  (X the exaggeration, r_s the drawn shaft radius): a 50 um clearance at X = 1 would be
  invisible next to a 100 mm gear. A dot marks the centre at the frame shown; touching the
  circle is touching the bushing (contact beyond the clearance).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..kinematics import Kinematics
from ..model import GearTrain
from ..scissor import scissors
from .geometry import ToothForm, frame_from_axis
from .layout import Layout

HALF_WIDTH = 0.4            # the scissor half's drawn face width, of the main gear's
HALF_GAP = 0.5e-3           # m between the main gear's face and the half
JOURNAL_RING_SHAFT = 0.6    # smallest drawn clearance circle, of the drawn shaft radius
RING_POINTS = 96


def scissor_halves(train: GearTrain, forms: dict[str, ToothForm], lay: Layout,
                   mean_axis: np.ndarray) -> tuple[dict[str, ToothForm], dict[str, float]]:
    """(forms with the halves thinner, axial shift of each half in its frame (m))."""
    forms = dict(forms)
    shifts = {}
    for sc in scissors(train):
        main = forms[sc.main]
        half = forms[sc.half]
        thin = ToothForm(half.teeth, half.module, half.pressure_angle_deg,
                         HALF_WIDTH * main.face_width, half.bore_radius)
        forms[sc.half] = thin
        towards = 1.0 if lay.axes[sc.half] @ mean_axis >= 0 else -1.0
        shifts[sc.half] = towards * (0.5 * main.face_width + 0.5 * thin.face_width + HALF_GAP)
    return forms, shifts


@dataclass(frozen=True, eq=False)
class JournalPart:
    """A journal bearing as drawn (model world, m): ``centre`` the bushing's centre on the
    gear's front face, ``axis`` the gear axis, ``ring_radius`` = S c, and ``path`` (nframes,
    3) the journal centre's drawn position at each frame, centre + S (true offset)."""
    gear: str
    centre: np.ndarray
    axis: np.ndarray
    clearance: float
    scale: float
    ring_radius: float
    path: np.ndarray

    def ring(self) -> np.ndarray:
        """(RING_POINTS, 3) points of the clearance circle."""
        R = frame_from_axis(self.axis)
        a = np.linspace(0.0, 2 * math.pi, RING_POINTS, endpoint=False)
        return self.centre + self.ring_radius * (np.outer(np.cos(a), R[:, 0])
                                                 + np.outer(np.sin(a), R[:, 1]))


def journal_parts(train: GearTrain, kin: Kinematics, lay: Layout,
                  forms: dict[str, ToothForm], q: np.ndarray, names: tuple[str, ...],
                  exaggerate: float, mean_axis: np.ndarray) -> list[JournalPart]:
    """One JournalPart per ``<em:journal>``; ``q`` (nframes, nv) the true joint coordinates
    at the frames, in ``names`` order."""
    parts = []
    gear_of = {lay.joints[link].name: link for link in lay.gear_links}
    for journal in train.journals:
        gear = gear_of.get(journal.rotation)
        if gear is None:
            continue
        ix, iy = names.index(journal.joint_x), names.index(journal.joint_y)
        rest = q[0].copy()
        rest[[ix, iy]] = 0.0
        axis = lay.axes[gear] if lay.axes[gear] @ mean_axis >= 0 else -lay.axes[gear]
        front = axis * (0.5 * forms[gear].face_width + 0.3e-3)
        centre = kin.placements(rest, [gear])[0][:3, 3] + front
        true = np.array([kin.placements(row, [gear])[0][:3, 3] for row in q]) + front
        scale = max(float(exaggerate),
                    JOURNAL_RING_SHAFT * forms[gear].bore_radius / journal.clearance)
        parts.append(JournalPart(gear, centre, axis, journal.clearance, scale,
                                 scale * journal.clearance, centre + scale * (true - centre)))
    return parts
