"""The impact table of a run: every impact of every contact element with what the metrics
need (time, element, flank, entry velocity, impulse over ARCT, peak force), and the metrics
of any window made from it alone.

The impulse and peak force of an impact depend on ARCT and on the run's samples from the
impact to min(ARCT, its contact) after it, not on the analysis window, v_min or f_min (see
engine_model.rattle): so the table, computed once from every sample, gives the impact
impulse of every window, cycle, v_min and f_min without the trajectory, exactly as
rattle.impact_impulse sums it (the same impacts, in time order, by np.sum). Rows are in
time order, ties by element index. Its columns are results.IMPACT_COLUMNS.
"""
from __future__ import annotations

import numpy as np

from .rattle import F_MIN_DEFAULT, V_MIN_DEFAULT, every_impact
from .results import IMPACT_COLUMNS
from .run import Run


def empty_table(arct: float) -> dict:
    return {**{name: np.zeros(0) for name in IMPACT_COLUMNS}, "arct": float(arct)}


def impact_table(run: Run, arct: float, window: tuple[float, float] | None = None) -> dict:
    """The impacts of every element of ``run`` starting in ``window`` ([t0, t1), default:
    the whole run), for ARCT ``arct`` (s)."""
    parts = []
    found = every_impact(run, arct=arct, v_min=0.0, f_min=0.0, window=window)
    for j, hit in enumerate(found.values()):
        parts.append((hit.t, np.full(len(hit), j), hit.flank, hit.velocity, hit.impulse,
                      hit.peak_force))
    columns = [np.concatenate(c) for c in zip(*parts)] if parts else [np.zeros(0)] * 6
    order = np.lexsort((columns[1], columns[0]))
    table = {name: np.asarray(values)[order] for name, values in zip(IMPACT_COLUMNS, columns)}
    table["impact_mesh"] = table["impact_mesh"].astype(np.int64)
    table["impact_flank"] = table["impact_flank"].astype(np.int8)
    table["arct"] = float(arct)
    return table


def join_tables(first: dict, *rest: dict) -> dict:
    """The rows of the tables one after another (later impacts: time order is kept)."""
    tables = (first, *rest)
    return {**{name: np.concatenate([t[name] for t in tables]) for name in IMPACT_COLUMNS},
            "arct": tables[-1]["arct"]}


def cycle_windows(window, cycles) -> list[tuple[float, float]]:
    """The measured window cut into ``cycles`` equal engine cycles (one when None: a t_end
    sweep's window counts as one cycle)."""
    t0, t1 = float(window[0]), float(window[1])
    n = max(int(round(cycles)), 1) if cycles else 1
    edges = np.linspace(t0, t1, n + 1)
    edges[-1] = t1
    return list(zip(edges[:-1].tolist(), edges[1:].tolist()))


def counted(table: dict, window, v_min: float, f_min: float) -> np.ndarray:
    """Mask of the table's impacts in ``window`` [t0, t1) that count (v >= v_min, peak >=
    f_min)."""
    t = table["impact_time"]
    return ((t >= window[0]) & (t < window[1]) & (table["impact_velocity"] >= v_min)
            & (table["impact_peak_force"] >= f_min))


def counted_impacts(table: dict, element: int, window, settings: dict) -> np.ndarray:
    """Times (s) of the counted impacts of element index ``element`` in ``window``
    (settings v_min, f_min; rattle's defaults where absent)."""
    sel = counted(table, window, settings.get("v_min", V_MIN_DEFAULT),
                  settings.get("f_min", F_MIN_DEFAULT)) & (table["impact_mesh"] == element)
    return table["impact_time"][sel]


def window_impulse(table: dict, mesh_names, kinds, window, v_min: float,
                   f_min: float) -> tuple[dict, dict]:
    """Impact impulse (N s) and counted impacts per element and "total" (over the tooth
    meshes, ``kinds`` == "tooth") over ``window`` [t0, t1), as rattle.impact_impulse gives
    them from the run the table was made of."""
    mask = counted(table, window, v_min, f_min)
    values, counts = {}, {}
    for j, name in enumerate(mesh_names):
        sel = mask & (table["impact_mesh"] == j)
        values[name] = float(np.sum(table["impact_impulse"][sel]))
        counts[name] = int(np.sum(sel))
    teeth = [n for n, kind in zip(mesh_names, kinds) if kind == "tooth"]
    values["total"] = float(sum(values[n] for n in teeth))
    counts["total"] = int(sum(counts[n] for n in teeth))
    return values, counts


def table_metrics(table: dict, mesh_names, kinds, settings: dict, window,
                  cycles=None) -> dict:
    """The metrics a sweep case records: ``settings`` (arct, v_min, f_min; arct must be the
    table's), the impulse and counts over ``window`` and the impulse of every element and
    the total per cycle of the window (``per_cycle``)."""
    v_min, f_min = float(settings["v_min"]), float(settings["f_min"])
    if float(settings["arct"]) != table["arct"]:
        raise ValueError(f"the impact table was made with ARCT {table['arct']:g} s, not "
                         f"{float(settings['arct']):g} s")
    impulse, counts = window_impulse(table, mesh_names, kinds, window, v_min, f_min)
    parts = [window_impulse(table, mesh_names, kinds, w, v_min, f_min)[0]
             for w in cycle_windows(window, cycles)]
    return dict(settings=dict(settings), impulse=impulse, counts=counts,
                per_cycle={k: [float(p[k]) for p in parts] for k in impulse})
