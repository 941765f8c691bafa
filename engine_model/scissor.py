"""Scissor (anti-backlash) gears as a model holds them: a free gear half on its own
rotational joint whose parent is the main gear's link, a torsional ``<em:spring>`` with
preload on that joint, and meshes of the half that touch on one flank only (the pattern the
spec's ``scissor = {...}`` writes, engine_model/spec/remedies.py, and tests/test_remedies.py
writes by hand). Found here for ``check`` and the viewer; the dynamics need nothing of it.

Statically the preload T_p clamps the partner's tooth between the halves: the main half's
tooth force and the half's are equal and opposite, T_p / r_b (r_b the half's base radius),
less the spring's own k_s q for the twist q that closes the backlash (tests/test_remedies.py).
"""
from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Scissor:
    """A scissor gear: ``main`` and ``half`` links, the twist ``joint`` and its spring,
    and (main mesh, half mesh, the half's flank) per partner."""
    main: str
    half: str
    joint: str
    preload: float            # N m, as the spring's file gives it (signed)
    stiffness: float          # N m/rad
    damping: float            # N m s/rad
    base_radius: float        # m, of the half
    meshes: tuple[tuple[str | None, str, str], ...]

    @property
    def tooth_force(self) -> float:
        """The static tooth force on either flank for rigid teeth, |T_p| / r_b (N)."""
        return abs(self.preload) / self.base_radius

    def describe_lines(self) -> list[str]:
        lines = [f"  scissor on {self.main}: half {self.half} on {self.joint}, preload "
                 f"{self.preload:.6g} N m, spring {self.stiffness:.6g} N m/rad, "
                 f"{self.damping:.6g} N m s/rad"]
        for main, half, flank in self.meshes:
            other = "drive" if flank == "back" else "back"
            lines.append(f"    {half} ({self.half}, {flank} flank) against "
                         f"{main or 'no mesh of ' + self.main} ({self.main}, {other} flank): "
                         f"static tooth force {self.tooth_force:.6g} N on each, equal and "
                         f"opposite (preload / r_b, r_b {self.base_radius:.6g} m)")
        return lines


def scissors(train) -> list[Scissor]:
    """The scissor gears of a GearTrain: a spring on a rotational joint from a gear link to
    a gear link, the child with at least one one-flank mesh."""
    gears = {g.link: g for g in train.gears}
    joints = {j.name: j for j in train.joints}
    out = []
    for spring in train.springs:
        j = joints.get(spring.joint)
        if j is None or not j.is_rotational or j.parent not in gears or j.child not in gears:
            continue
        pairs = []
        for m in train.meshes:
            if j.child not in (m.gear_a, m.gear_b) or m.flanks == "both":
                continue
            partner = m.gear_b if m.gear_a == j.child else m.gear_a
            main = next((n.name for n in train.meshes if n.flanks == "both"
                         and {n.gear_a, n.gear_b} == {j.parent, partner}), None)
            pairs.append((main, m.name, m.flanks))
        if pairs:
            out.append(Scissor(j.parent, j.child, j.name, spring.preload, spring.stiffness,
                               spring.damping, gears[j.child].base_radius, tuple(pairs)))
    return out
