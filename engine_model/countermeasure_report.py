"""The countermeasure study's outputs: the table (parquet, CSV, markdown), the verdict and the
plots (impact impulse vs speed per variant with its 95 % band, per mesh and in total; the
losses by kind per variant)."""
from __future__ import annotations

import io
import math
from pathlib import Path

import numpy as np

from .countermeasures import TITLES
from .losses import LABELS, PARTS

# the loss a remedy brings in itself (the oil film: what the split has no law for, "rest")
OWN_LOSS = {"scissor": "spring_hysteresis", "absorber": "absorber_damping", "bushings": "rest"}


def table_bytes(df, kind: str) -> bytes:
    buffer = io.BytesIO()
    if kind == "parquet":
        df.to_parquet(buffer, index=False)
    else:
        buffer.write(df.to_csv(index=False).encode("utf-8"))
    return buffer.getvalue()


def number(value, digits: int = 4) -> str:
    return "-" if value is None or not math.isfinite(value) else f"{value:.{digits}g}"


def with_band(mean, low, high) -> str:
    if not math.isfinite(mean):
        return "-"
    if not (math.isfinite(low) and math.isfinite(high)):
        return f"{mean:.4g}"
    return f"{mean:.4g} +- {0.5 * (high - low):.2g}"


def markdown(table, summary: dict, pending: dict, meshes) -> str:
    """The summary per variant, then the per-speed table (impulse per cycle, N s, with the
    half width of the 95 % interval; losses in W)."""
    lines = ["| variant | total impulse, sum over speeds (N s per cycle) | vs baseline "
             "(95 %) | losses (W, mean over speeds) | its own loss (W) | run time (s) |",
             "|---|---|---|---|---|---|"]
    for name, s in summary.items():
        change = "-"
        if "change" in s:
            mean_base = s["total"] - (s["diff_low"] + s["diff_high"]) / 2
            change = (f"{100 * s['change']:+.1f} % [{100 * s['diff_low'] / mean_base:+.1f}, "
                      f"{100 * s['diff_high'] / mean_base:+.1f}]"
                      + ("" if s["told_apart"] else ", not told apart"))
        own = OWN_LOSS.get(name)
        wall = number(s["wall_time"]) + (f" ({s['wall_time_P']:.3g} P)" if "wall_time_P" in s
                                         else "")
        lines.append(f"| {s['title']} | {with_band(s.get('total', math.nan), s.get('total_low', math.nan), s.get('total_high', math.nan))} "
                     f"| {change} | {number(s['loss_total'])} | "
                     f"{number(s[f'loss_{own}']) if own else '-'} | {wall} |")
    for name, why in pending.items():
        lines.append(f"| {TITLES[name]} | {why} | | | | |")
    head = ["variant", "rpm", "cycles"] + meshes + ["total", "losses (W)", "wall (s)"]
    lines += ["", "| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for _, r in table.iterrows():
        cells = [r["variant"], f"{r['speed_rpm']:g}", str(r["cycles"])]
        cells += [with_band(r[f"impulse_{m}_mean"], r[f"impulse_{m}_ci_low"],
                            r[f"impulse_{m}_ci_high"]) for m in meshes + ["total"]]
        cells += [number(r["loss_total"]), number(r["wall_time"], 3)]
        if r["status"] != "ok":
            cells[-1] += f" ({r['status']})"
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def remedy_text(keys: dict) -> str:
    if keys and all(isinstance(v, dict) for v in keys.values()):
        return "; ".join(f"{name}: {remedy_text(v)}" for name, v in keys.items())
    return ", ".join(f"{k} = {v:.6g}" for k, v in keys.items())


def verdict_text(summary: dict, pending: dict, speeds, cycles, built=()) -> str:
    lines = [f"countermeasure study: {len(set(speeds))} speeds {min(speeds):g} .. "
             f"{max(speeds):g} rpm, measured cycles "
             f"{cycles if cycles == 'auto' else f'{cycles:g}'}"]
    lines += [f"  {TITLES[v.name]}: {remedy_text(v.remedy)}" for v in built if v.remedy]
    lines += [
             "total impact impulse of the tooth meshes, per engine cycle summed over the "
             "speeds, 95 % interval:"]
    for name, s in summary.items():
        tail = ""
        if "change" in s:
            tail = (f"; {100 * s['change']:+.1f} % against the baseline, "
                    + ("told apart" if s["told_apart"] else "cannot be told apart")
                    + " at 95 %")
        lines.append(f"  {s['title']:<36} {with_band(s.get('total', math.nan), s.get('total_low', math.nan), s.get('total_high', math.nan)):>20} N s{tail}")
    lines.append("losses, mean over speeds (W):")
    for name, s in summary.items():
        parts = ", ".join(f"{LABELS[k].split(' (')[0]} {s[f'loss_{k}']:.4g}"
                          for k in PARTS if math.isfinite(s[f"loss_{k}"])
                          and abs(s[f"loss_{k}"]) > 0)
        lines.append(f"  {s['title']:<36} total {number(s['loss_total'])}: {parts}")
    lines.append("run time:")
    for name, s in summary.items():
        p = f" = {s['wall_time_P']:.3g} P" if "wall_time_P" in s else ""
        lines.append(f"  {s['title']:<36} {s['wall_time']:.1f} s{p} for {s['simulated']:.3g} "
                     f"s simulated ({number(s['wall_per_simulated_s'])} s per simulated s)")
    for name, why in pending.items():
        lines.append(f"{TITLES[name]}: {why}")
    return "\n".join(lines) + "\n"


def plots(out: Path, table, meshes) -> list[Path]:
    from .plots import pyplot, save_figure
    plt = pyplot()
    written = []
    ok = table[table["status"] == "ok"]
    names = list(dict.fromkeys(ok["variant"]))

    def band(ax, name, column):
        part = ok[ok["variant"] == name].sort_values("speed_rpm")
        x = part["speed_rpm"].to_numpy()
        line, = ax.plot(x, part[f"{column}_mean"], marker="o", ms=3, label=TITLES[name])
        low, high = part[f"{column}_ci_low"].to_numpy(), part[f"{column}_ci_high"].to_numpy()
        if np.isfinite(low).any():
            ax.fill_between(x, low, high, color=line.get_color(), alpha=0.2, lw=0)

    fig, ax = plt.subplots(figsize=(8, 4.5))
    for name in names:
        band(ax, name, "impulse_total")
    ax.set_xlabel("engine speed (rpm)")
    ax.set_ylabel("total impact impulse per cycle (N s)")
    ax.set_title("tooth meshes' total impact impulse per engine cycle, 95 % bands", fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    written.append(save_figure(fig, out / "impulse_vs_speed.png"))

    cols = min(4, len(meshes))
    rows = int(np.ceil(len(meshes) / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(3.4 * cols, 2.6 * rows + 0.8),
                             squeeze=False, sharex=True)
    for ax, mesh in zip(axes.flat, meshes):
        for name in names:
            band(ax, name, f"impulse_{mesh}")
        ax.set_title(mesh, fontsize=9)
        ax.grid(alpha=0.3)
    for ax in list(axes.flat)[len(meshes):]:
        ax.axis("off")
    axes.flat[0].legend(fontsize=6)
    fig.suptitle("impact impulse per engine cycle (N s) vs engine speed (rpm), per mesh, "
                 "95 % bands", fontsize=10)
    written.append(save_figure(fig, out / "impulse_per_mesh.png"))

    fig, ax = plt.subplots(figsize=(8, 4.5))
    means = ok.groupby("variant")[[f"loss_{k}" for k in PARTS]].mean()
    bottom = np.zeros(len(names))
    for kind in PARTS:
        values = np.array([means.loc[n, f"loss_{kind}"] for n in names])
        if np.nanmax(np.abs(values)) > 0:
            ax.bar(range(len(names)), values, bottom=bottom, label=LABELS[kind])
            bottom += np.nan_to_num(values)
    ax.set_xticks(range(len(names)), [TITLES[n] for n in names], rotation=15, fontsize=8)
    ax.set_ylabel("dissipated power, mean over speeds (W)")
    ax.legend(fontsize=7)
    written.append(save_figure(fig, out / "losses.png"))
    return written


def write_outputs(out: Path, table, summary: dict, pending: dict, meshes, built, speeds,
                  cycles) -> tuple[str, list[Path]]:
    from .atomic import write_bytes, write_text
    files = []
    for kind in ("parquet", "csv"):
        path = out / f"countermeasures.{kind}"
        write_bytes(path, table_bytes(table, kind))
        files.append(path)
    path = out / "countermeasures.md"
    write_text(path, markdown(table, summary, pending, meshes))
    files.append(path)
    verdict = verdict_text(summary, pending, speeds, cycles, built)
    write_text(out / "verdict.txt", verdict)
    files.append(out / "verdict.txt")
    if len(table) and (table["status"] == "ok").any():
        (out / "plots").mkdir(exist_ok=True)
        files += plots(out / "plots", table, meshes)
    return verdict, files
