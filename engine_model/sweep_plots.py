"""PNG plots of a sweep folder: total impact impulse vs phase (thesis Fig. 4.7), per-mesh
stacked bars, a speed x phase map, and the mesh forces of two cases (thesis Figs 3.17-3.18)."""
from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from .errors import EngineModelError
from .plots import pyplot, save_figure

DPI = 120


def speed_phase_map(grid: np.ndarray, speeds, labels, xlabel: str, path: Path,
                    title: str = "", dpi: int = DPI) -> Path:
    """Heat map of the total impact impulse (N s): one row per engine speed (rpm), one
    column per phase label."""
    fig, ax = pyplot().subplots(figsize=(max(6.0, 0.5 * len(labels) + 2.5),
                                         max(3.5, 0.3 * len(speeds) + 1.5)))
    im = ax.imshow(grid, aspect="auto", origin="lower", cmap="viridis")
    ax.set_xticks(np.arange(len(labels)), labels, rotation=90 if len(labels) > 12 else 0)
    ax.set_yticks(np.arange(len(speeds)), [f"{s:g}" for s in speeds])
    ax.set_xlabel(xlabel)
    ax.set_ylabel("engine speed (rpm)")
    fig.colorbar(im, ax=ax, label="total impact impulse (N s)")
    if title:
        ax.set_title(title, fontsize=9)
    return save_figure(fig, path, dpi)


def _settings_line(manifest: dict, df) -> str:
    m = manifest.get("metrics", {})
    if not m:
        return ""
    w0, w1 = df["window_start"].iloc[0], df["window_end"].iloc[0]
    same = df["window_start"].nunique() == 1 and df["window_end"].nunique() == 1
    win = f"window {w0:g} .. {w1:g} s" if same else "window: last cycles of each run"
    return (f"ARCT {m['arct'] * 1e3:g} ms, v_min {m['v_min']:g} m/s, f_min {m['f_min']:g} N, "
            f"{win}")


def _groups(df, phase_cols):
    """x positions: one per phase combination (summed over speeds when several)."""
    if not phase_cols:
        return None, None
    keys = df[phase_cols].drop_duplicates().sort_values(phase_cols)
    labels = [" / ".join(f"{v:g}" for v in row) for row in keys.itertuples(index=False)]
    return keys, labels


def plot_sweep(directory: str | Path, out_dir: str | Path | None = None,
               cases: list[str] | None = None) -> list[Path]:
    """Write the sweep's plots into ``out_dir`` (default DIRECTORY/plots); returns the paths."""
    from .sweep import read_summary
    directory = Path(directory)
    df = read_summary(directory)
    manifest = df.attrs.get("engine_model.sweep", {})
    meshes = manifest.get("meshes") or [c.removeprefix("impulse_") for c in df.columns
                                        if c.startswith("impulse_") and c != "impulse_total"]
    out = Path(out_dir) if out_dir else directory / "plots"
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise EngineModelError(f"cannot create '{out}': {exc.strerror} (give -o FOLDER "
                               f"for the plots)") from None
    if not os.access(out, os.W_OK | os.X_OK):
        raise EngineModelError(f"cannot write into '{out}': permission denied (give -o "
                               f"FOLDER for the plots)")
    plt = pyplot()
    ok = df[df["status"] == "ok"].copy()
    if ok.empty:
        raise EngineModelError(f"{directory}: no finished case to plot "
                               f"({len(df)} cases, none with status ok)")
    phase_cols = [c for c in df.columns if c.startswith(("vary_", "phase_"))]
    # each case's window total n x mean has the half width n x h of its interval (95 %);
    # sums over speeds add them in quadrature (independent runs)
    per_cycle = manifest.get("timing", {}).get("cycles") == "auto"
    if per_cycle:   # the cases measured different numbers of cycles: plot per-cycle means
        for name in list(meshes) + ["total"]:
            ok[f"impulse_{name}"] = ok[f"impulse_{name}_mean"]
    ok["half2"] = ((1 if per_cycle else ok["cycles"]) * 0.5 * (
        ok["impulse_total_ci_high"] - ok["impulse_total_ci_low"])) ** 2
    speeds = sorted(ok["speed_rpm"].unique()) if "speed_rpm" in ok.columns else []
    note = _settings_line(manifest, df)
    written = []
    keys, labels = _groups(ok, phase_cols)
    if keys is not None:
        xlabel = " / ".join(c.removeprefix("phase_").removeprefix("vary_")
                            for c in phase_cols) + (" phase (deg)" if all(
                                c.startswith("phase_") for c in phase_cols) else "")
        merged = ok.groupby(phase_cols, sort=True)[
            [f"impulse_{m}" for m in meshes] + ["impulse_total", "half2"]].sum(
                min_count=1).reset_index()
        over = f", summed over {len(speeds)} speeds" if len(speeds) > 1 else ""
    else:   # speeds only
        xlabel = "engine speed (rpm)"
        merged = ok.sort_values("speed_rpm")
        labels = [f"{v:g}" for v in merged["speed_rpm"]]
        over = ""
    x = np.arange(len(merged))
    total = merged["impulse_total"].to_numpy()

    fig, ax = plt.subplots(figsize=(max(6.0, 0.45 * len(x) + 2), 4.2))
    colors = np.where(total == total.min(), "tab:green",
                      np.where(total == total.max(), "tab:red", "tab:blue"))
    half = np.sqrt(merged["half2"].to_numpy(float))
    ax.bar(x, total, color=colors, width=0.7,
           yerr=half if np.isfinite(half).any() else None, capsize=3, ecolor="k")
    ax.set_xticks(x, labels, rotation=90 if len(x) > 12 else 0)
    ax.set_xlabel(xlabel)
    ax.set_ylabel("total impact impulse (N s)" + ("; bars: 95 % interval over the measured "
                                                   "cycles" if np.isfinite(half).any() else ""),
                  fontsize=8)
    ax.set_title(f"{manifest.get('model_name', '')}: total impact impulse{over}\n{note}",
                 fontsize=9)
    ax.grid(axis="y", alpha=0.3)
    written.append(save_figure(fig, out / "impulse_total.png", DPI))

    fig, ax = plt.subplots(figsize=(max(6.0, 0.45 * len(x) + 2), 4.2))
    bottom = np.zeros(len(x))
    for mesh in meshes:
        v = merged[f"impulse_{mesh}"].to_numpy()
        ax.bar(x, v, bottom=bottom, width=0.7, label=mesh)
        bottom += v
    ax.set_xticks(x, labels, rotation=90 if len(x) > 12 else 0)
    ax.set_xlabel(xlabel)
    ax.set_ylabel("impact impulse (N s)")
    ax.set_title(f"impact impulse per mesh{over}\n{note}", fontsize=9)
    ax.legend(fontsize=8)
    ax.grid(axis="y", alpha=0.3)
    written.append(save_figure(fig, out / "impulse_by_mesh.png", DPI))

    if len(speeds) > 1 and keys is not None:
        grid = np.full((len(speeds), len(keys)), np.nan)
        index = {tuple(r): i for i, r in enumerate(keys.itertuples(index=False))}
        for _, row in ok.iterrows():
            grid[speeds.index(row["speed_rpm"]), index[tuple(row[c] for c in phase_cols)]] = \
                row["impulse_total"]
        written.append(speed_phase_map(grid, speeds, labels, xlabel,
                                       out / "impulse_speed_phase.png",
                                       f"total impact impulse\n{note}"))

    settings = {k: manifest["metrics"][k] for k in ("arct", "v_min", "f_min")
                if k in manifest.get("metrics", {})}
    written.append(plot_case_forces(directory, ok, meshes, cases, out / "forces_two_cases.png",
                                    note, settings))
    return written


def _case_label(row, phase_cols) -> str:
    parts = [f"{c.removeprefix('phase_')} = {row[c]:g} deg" for c in phase_cols]
    if "speed_rpm" in row.index:
        parts.append(f"{row['speed_rpm']:g} rpm")
    return ", ".join(parts) or row["case_id"]


def plot_case_forces(directory: Path, ok, meshes, cases, path: Path, note: str = "",
                     settings: dict | None = None) -> Path:
    """Mesh forces of two cases overlaid over their analysis windows, from the dense output
    (default: the lowest and the highest total impact impulse)."""
    from .impact_table import counted_impacts
    from .rattle import impacts, mesh_dense
    from .results import load_impacts, load_run
    plt = pyplot()
    if cases is None:
        chosen = [ok.loc[ok["impulse_total"].idxmin()], ok.loc[ok["impulse_total"].idxmax()]]
        tags = ["lowest", "highest"]
    else:
        chosen = []
        for cid in cases:
            match = ok[ok["case_id"].str.startswith(cid)]
            if len(match) != 1:
                raise EngineModelError(f"case '{cid}': {len(match)} finished cases have that id")
            chosen.append(match.iloc[0])
        tags = ["case 1", "case 2"]
    phase_cols = [c for c in ok.columns if c.startswith("phase_")]
    fig, axes = plt.subplots(len(meshes), 1, figsize=(10, 2.6 * len(meshes) + 0.8),
                             sharex=True, squeeze=False)
    metrics = dict(settings or {})
    for row, tag, color in zip(chosen, tags, ("tab:green", "tab:red")):
        run = load_run(directory / row["file"])
        # (a --cycles auto case file keeps its last measured cycle only)
        w0, w1 = max(float(row["window_start"]), float(run.t[0])), float(row["window_end"])
        t = np.linspace(w0, w1, 20001)
        label = f"{tag}: {_case_label(row, phase_cols)} ({row['impulse_total']:.4g} N s)"
        full = run.meta.get("keep", "full") == "full"
        table = None if full else load_impacts(directory / row["file"])
        for ax, mesh in zip(axes[:, 0], meshes):
            if full:
                f = mesh_dense(run, mesh).force_at(t)
                hits = impacts(run, mesh, window=(w0, w1), **metrics)
                ticks = hits.t[hits.counted]
            else:   # a decimated case file: its force samples, the impacts of its table
                inside = (run.t >= w0) & (run.t <= w1)
                t, f = run.t[inside], run.mesh_force(mesh)[inside]
                ticks = counted_impacts(table, run.element_index(mesh), (w0, w1), metrics)
            ax.plot(t, f, lw=0.8, color=color, label=label, alpha=0.85)
            ax.plot(ticks, np.zeros(len(ticks)), "|", color=color, ms=10)
    for ax, mesh in zip(axes[:, 0], meshes):
        ax.set_ylabel(f"{mesh} force (N)")
        ax.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=8, loc="upper right")
    axes[0, 0].set_title(f"mesh forces of two cases (ticks: counted impacts)\n{note}",
                         fontsize=9)
    axes[-1, 0].set_xlabel("time (s)")
    return save_figure(fig, path, DPI)
