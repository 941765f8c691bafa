"""The parameter tables of docs/timing-train.md (derived values), as Markdown."""
from __future__ import annotations

import numpy as np

from .crank_train import orders
from .geometry import bearing_mass, blank, centres, hub_stiffness, plane, speed_ratios
from .build import mesh_order
from .spec import BEARING_KINDS, CAMSHAFT, DOC, ENGINE, EVO, IVC, PUMP, SPEEDS, TRAIN, VALVES
from .tables import crank_table, fip_delivery, fip_table


def markdown() -> str:
    """The parameter tables of docs/timing-train.md (derived values)."""
    pos = centres()
    ratio = speed_ratios()
    lines = ["| gear | plane | z | d (mm) | b (mm) | bore (mm) | blank mass (kg) | blank J "
             "(kg m²) | accessory J (kg m²) | centre x, y (mm) | speed / crank |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for g in TRAIN.gears:
        m, J = blank(g.name)
        x, y, _ = pos[g.name]
        lines.append(f"| {g.name}_gear | {plane(g.name)} | {g.teeth} | "
                     f"{g.pitch_diameter * 1e3:.1f} | {g.face_width * 1e3:.0f} | "
                     f"{g.bore * 1e3:.0f} | {m:.3f} | {J:.4g} | {g.inertia - J:.4g} | "
                     f"{x * 1e3:.2f}, {y * 1e3:.2f} | {ratio[g.name]:+.5g} |")
    lines += ["", "| mesh | gears | centre distance (mm) | backlash j_bn (µm) |", "|---|---|---|---|"]
    for mesh in mesh_order(DOC, TRAIN):
        lines.append(f"| {mesh.name} | {mesh.gear_a} – {mesh.gear_b} | "
                     f"{mesh.centre_distance * 1e3:.3f} | {mesh.backlash * 1e6:.1f} |")
    lines += ["", "| bearing | k (N/m) | ζ | mass on it (kg) | c (N s/m) | kind |",
              "|---|---|---|---|---|---|"]
    for g in TRAIN.gears:
        if not g.bearings:
            continue
        k, c, m = g.bearing_stiffness, g.bearing_damping, bearing_mass(g.name)
        lines.append(f"| {g.name} | {k:.3g} | {c / (2 * np.sqrt(k * m)):.3g} | {m:.3f} | "
                     f"{c:.4g} | {BEARING_KINDS.get(g.name, '')} |")
    lines += ["", "| valve group | m_valve (kg) | m_rocker (kg) | k_cam (N/m) | k_link (N/m) | "
              "k_seat (N/m) | spring P (N), k (N/m) | valve area (mm²) | EVO/IVC @0.5 mm |",
              "|---|---|---|---|---|---|---|---|---|"]
    for kind, g in VALVES.items():
        t = EVO if kind == "ex" else IVC
        lines.append(f"| {kind} | {g.moving_mass:.3f} | {g.rocker_mass:.3f} | "
                     f"{g.reduced_cam_stiffness:.4g} | {g.link_stiffness:.3g} | "
                     f"{g.seat_stiffness:.3g} | {g.preload:g}, {g.rate:g} | "
                     f"{g.valve_area * 1e6:.0f} | {t:.1f} |")
    lines += ["", f"hub stiffness {hub_stiffness():.4g} N m/rad; camshaft pieces " + ", ".join(
        f"{seg.name}: {seg.stiffness:.4g} N m/rad" for seg in CAMSHAFT.segments)]
    lines += ["", "| rpm | FIP delivery (mm³/stroke) | rail (bar) | FIP T min/mean/max (N m) "
              "| crank Δω p-p (rad/s) | order 3 (rad/s) | p_max (bar) |",
              "|---|---|---|---|---|---|---|"]
    for rpm in SPEEDS:
        a, T = fip_table(rpm)
        th, d = crank_table(rpm)
        amp = orders(th, d, 12)
        pmax = ENGINE.cylinder_pressure(rpm, np.linspace(-20, 60, 801)).max()
        lines.append(f"| {rpm} | {fip_delivery(rpm) * 1e9:.1f} | {PUMP.rail(rpm) / 1e5:.0f} | "
                     f"{T.min():.1f} / {np.trapezoid(T, a) / 90:.1f} / {T.max():.1f} | "
                     f"{d.max() - d.min():.3f} | {amp[5]:.3f} | {pmax / 1e5:.0f} |")
    return "\n".join(lines)
