"""PNG plots of a run: gear speeds (rpm), bearing displacements and mesh forces with their
flanks and impacts (thesis Figs 3.7-3.10, 3.13-3.18), against time or crank angle."""
from __future__ import annotations

import io
from pathlib import Path

import numpy as np

from .atomic import write_bytes
from .errors import EngineModelError
from .run import Run

X_AXES = ("time", "crank-angle")
CYCLE_DEG = 720.0                   # a four-stroke engine cycle: two crank revolutions
RPM = 60.0 / (2.0 * np.pi)          # rad/s -> rpm
LINE_STYLES = {"mesh": "-", "load": "--", "drive": "-."}    # of marked excitation orders
FLANK_COLOURS = {1: ("drive flank", "tab:red"), -1: ("back flank", "tab:blue"),
                 0: ("apart", "0.6")}


def pyplot():
    """matplotlib.pyplot on the Agg backend (files only, no display needed)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def line_colours() -> list:
    """60 distinct colours (tab20, tab20b, tab20c): one per marked order."""
    import matplotlib
    strong_first = [c for name in ("tab20", "tab20b", "tab20c")
                    for c in matplotlib.colormaps[name].colors[0::2]]
    return strong_first + [c for name in ("tab20", "tab20b", "tab20c")
                           for c in matplotlib.colormaps[name].colors[1::2]]


def save_figure(fig, path: str | Path, dpi: int = 110) -> Path:
    """Lay out ``fig``, write it to ``path`` (PNG, whole or not at all) and close it."""
    if fig.get_layout_engine() is None:
        fig.tight_layout()
    buffer = io.BytesIO()
    fig.savefig(buffer, dpi=dpi, format="png", bbox_inches="tight")
    pyplot().close(fig)
    write_bytes(Path(path), buffer.getvalue())
    return Path(path)


def crank_angle_deg(run: Run, drive_joint: str, times: np.ndarray | None = None) -> np.ndarray:
    """The drive joint's angle (deg) in its engine cycle, 0 .. 720, at the run's samples (or
    at ``times``), counted in its sense of rotation."""
    theta = run.q(drive_joint)
    if run.joint_units[run.joint_names.index(drive_joint)] != "rad":
        raise EngineModelError(f"--x crank-angle: joint '{drive_joint}' is not a rotation")
    if times is not None:
        theta = np.interp(times, run.t, theta)
    sense = 1.0 if run.q(drive_joint)[-1] >= run.q(drive_joint)[0] else -1.0
    return np.mod(np.degrees(sense * theta), CYCLE_DEG)


def _broken(x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(x, y) with NaN where x wraps around (a new cycle), so lines do not cross the plot."""
    cut = np.flatnonzero(np.diff(x) < 0) + 1
    return np.insert(x.astype(float), cut, np.nan), np.insert(y.astype(float), cut, np.nan)


def plot_run(run: Run, out_dir: str | Path, window: tuple[float, float] | None = None,
             stem: str = "run", x: str = "time", drive_joint: str | None = None) -> list[Path]:
    """Write ``<stem>_speeds.png`` (rpm), ``<stem>_bearings.png`` (um) and
    ``<stem>_mesh_forces.png`` (N, coloured by flank, with the impacts of
    engine_model.rattle.impacts: the same counts as ``engine-model rattle``) into
    ``out_dir``. ``x``: "time" (s) or "crank-angle" (``drive_joint``'s angle in its engine
    cycle, 0 .. 720 deg, cycles overlaid). Returns the paths written."""
    from .rattle import impacts as mesh_impacts
    if x not in X_AXES:
        raise EngineModelError(f"unknown x axis '{x}'; choose one of {', '.join(X_AXES)}")
    if x == "crank-angle" and drive_joint is None:
        raise EngineModelError("--x crank-angle needs the drive joint (a model with a drive)")
    plt = pyplot()
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    t = run.t
    sel = np.ones(t.size, bool) if window is None else (t >= window[0]) & (t <= window[1])
    if not sel.any():
        raise EngineModelError(f"the window {window[0]:g} .. {window[1]:g} s holds no sample "
                               f"of the run ({t[0]:g} .. {t[-1]:g} s)")

    def abscissa(times):
        return times if x == "time" else crank_angle_deg(run, drive_joint, times)

    def draw(ax, times, y, **style):
        xs = abscissa(times)
        if x == "crank-angle":
            xs, y = _broken(xs, y)
        ax.plot(xs, y, **style)

    xlabel = "time (s)" if x == "time" else f"{drive_joint} angle in the engine cycle (deg)"
    title = run.meta.get("model_name", "")
    written = []
    rot = [i for i, u in enumerate(run.joint_units) if u == "rad"]
    lin = [i for i, u in enumerate(run.joint_units) if u == "m"]
    for what, idx, unit, name in (("speeds", rot, "rpm", "speeds"),
                                  ("bearing displacements", lin, "um", "bearings")):
        if not idx:
            continue
        fig, axes = plt.subplots(len(idx), 1, figsize=(9, 2.2 * len(idx) + 0.6), sharex=True,
                                 squeeze=False, layout="constrained")
        for ax, i in zip(axes[:, 0], idx):
            y = run.velocities[sel, i] * RPM if name == "speeds" else run.positions[sel, i] * 1e6
            draw(ax, t[sel], y, lw=0.8)
            ax.set_ylabel(unit)
            ax.set_title(run.joint_names[i], fontsize=9, loc="left")
            ax.grid(alpha=0.3)
        axes[-1, 0].set_xlabel(xlabel)
        fig.suptitle(f"{title}: {what} ({unit})", fontsize=10)
        written.append(save_figure(fig, out_dir / f"{stem}_{name}.png"))
    if run.mesh_names:
        n = len(run.mesh_names)
        fig, axes = plt.subplots(n, 1, figsize=(9, 2.4 * n + 0.6), sharex=True, squeeze=False)
        for j, (ax, name) in enumerate(zip(axes[:, 0], run.mesh_names)):
            force, state = run.forces[sel, j], run.states[sel, j]
            for flank, (label, colour) in FLANK_COLOURS.items():
                draw(ax, t[sel], np.where(state == flank, force, np.nan), lw=0.8,
                     color=colour, label=label)
            imp = mesh_impacts(run, name, window=window)   # rattle's own window rule
            for flank, (label, colour) in FLANK_COLOURS.items():
                hit = imp.flank == flank
                if flank and hit.any():
                    ax.plot(abscissa(imp.t[hit]), np.zeros(int(hit.sum())), "|", color=colour,
                            ms=9, mew=1.2)
            ax.set_title(f"{name}: mesh force (N); {len(imp)} impacts "
                         f"({int((imp.flank > 0).sum())} drive, {int((imp.flank < 0).sum())} "
                         f"back), {int(imp.counted.sum())} counted (as engine-model rattle)",
                         fontsize=9, loc="left")
            ax.grid(alpha=0.3)
            ax.set_ylabel("N")
        axes[0, 0].legend(fontsize=7, loc="upper right", ncol=3)
        axes[-1, 0].set_xlabel(xlabel)
        written.append(save_figure(fig, out_dir / f"{stem}_mesh_forces.png"))
    if "run_up" in run.meta and np.asarray(run.drive_speed_rpm).size:
        from .rattle_speed import impact_impulse_by_speed
        written.append(plot_rattle_by_speed(impact_impulse_by_speed(run, window=window),
                                            out_dir / f"{stem}_rattle_by_speed.png", title))
    return written


def plot_rattle_by_speed(bins, path: str | Path, title: str = "") -> Path:
    """PNG of a run-up's rattle over drive speed (engine_model.rattle_speed.SpeedBins):
    impact impulse per drive revolution (N s) in each speed bin, per mesh and in total."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(10, 5))
    per_rev = bins.per_revolution()
    width = np.diff(bins.edges)
    for j, name in enumerate(bins.meshes):
        style = dict(color="k", lw=2.0) if name == "total" else dict(lw=1.0)
        ax.step(bins.edges, np.append(per_rev[:, j], per_rev[-1, j]), where="post",
                label=name, **style)
    ax.set_xlabel(f"drive speed (rpm), bins of {width[0]:g} rpm")
    ax.set_ylabel("counted impact impulse per drive revolution (N s)")
    ax.set_title(f"{title}: rattle over speed", fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="upper left", ncol=2)
    return save_figure(fig, path)


def plot_orders(result, path: str | Path, marks: list[tuple[float, str, str]],
                db_value: float, db_text: str) -> Path:
    """PNG of an OrderSpectrum (amplitude over order, log scale) or an OrderMap (order x
    speed, colour in dB re ``db_text``), with ``marks`` (order, kind, label) as vertical
    lines (meshes solid, loads dashed, drive dash-dotted)."""
    plt = pyplot()
    top = min(float(result.orders[-1]), 1.3 * max((m[0] for m in marks), default=np.inf))
    fig, ax = plt.subplots(figsize=(10, 5.5))
    from .orders import OrderMap
    is_map = isinstance(result, OrderMap)
    if is_map:
        level = result.db(db_value)
        mesh = ax.pcolormesh(result.orders, result.speed_rpm, level, shading="nearest",
                             cmap="viridis", vmin=level.max() - 60, vmax=level.max())
        fig.colorbar(mesh, ax=ax, label=f"{result.unit}: dB re {db_text}", pad=0.01)
        ax.set_ylabel(f"{result.reference} speed (rpm)")
        what = f"order x speed map, blocks of {result.block_revolutions} rev"
    else:
        amplitude = np.maximum(result.amplitude, result.amplitude.max() * 1e-7)
        ax.semilogy(result.orders, amplitude, color="k", lw=0.9)
        ax.set_ylabel(f"amplitude ({result.unit})")
        what = (f"order spectrum, {result.revolutions} rev at {result.speed_rpm:.0f} rpm "
                f"(Hann, amplitude-correct)")
    colours = line_colours()
    for n, (order, kind, label) in enumerate(marks):
        ax.axvline(order, ls=LINE_STYLES[kind], color=colours[n % len(colours)], lw=1.0,
                   alpha=0.9, label=f"{order:.4g}: {label}")
    ax.set_xlim(0, top)
    ax.set_xlabel(f"order (per revolution of {result.reference})")
    ax.set_title(f"{result.signal}: {what}", fontsize=10)
    if marks:
        ax.legend(fontsize=7, loc="center left", bbox_to_anchor=(1.12 if is_map else 1.01, 0.5))
    ax.grid(alpha=0.3)
    return save_figure(fig, path)
