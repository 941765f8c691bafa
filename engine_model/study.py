"""The thesis' FIP phasing study: engine speeds x FIP assembly phases, rated by the total
impact impulse of all meshes, with its charts and a verdict (thesis ch. 4, Fig. 4.7).

Built on engine_model.sweep (resumable, local workers or a Dask cluster). The ranking sums
each phase's total impact impulse over the speeds, as the thesis' Fig. 4.7 does; the verdict
also says whether ranking each speed on its own (each speed's impulses divided by their
mean) picks the same best and worst phases, since high speeds dominate a plain sum.

Confidence: each case stores its impact impulse per measured engine cycle. A phase's sample
is its per-cycle total summed over the speeds (cycle i of every speed; with ``cycles="auto"``
the speeds' counts differ and the sample has as many cycles as the shortest), ranked with
95 % intervals by engine_model.confidence.rank: a phase "cannot be told apart" from the best
when Welch's interval for the difference of their means contains 0. With ``vary`` given as
distributions (``samples`` builds), the verdict also gives the share of builds in which each
phase is the quietest (confidence.share_best), the answer to "is the best phase still best
across the tolerances?".
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .errors import EngineModelError

THESIS = "thesis (Ford Otosan 12.7 l I6): simulation best 12, 24 deg, worst 96, 84, 72 deg; " \
         "engine test best 12, 24 deg, worst 60, 72 deg"


@dataclass(frozen=True)
class StudyResult:
    summary: object              # pandas DataFrame, one row per case
    by_phase: dict[float, float]     # phase (deg) -> total impulse summed over speeds (N s)
    normalised: dict[float, float]   # phase -> mean over speeds of impulse / speed's mean
    best: list[float]
    worst: list[float]
    spread: float                    # worst / best summed impulse
    verdict: str
    files: list[Path]
    ranking: list = ()               # confidence.Ranked per phase (per-cycle sums), best first
    share_best: dict | None = None   # phase -> share of the sampled builds it is best in


def _ranking(values: dict[float, float], count: int) -> tuple[list[float], list[float]]:
    order = sorted(values, key=lambda p: values[p])
    return order[:count], order[::-1][:count]


def cycle_samples(ok, column: str) -> dict:
    """Phase -> its per-cycle total impulse summed over the speeds (N s per cycle), cycle i
    of every speed added (as many cycles as the speed with the fewest)."""
    out = {}
    for phase, group in ok.groupby(column):
        rows = [np.array([float(v) for v in str(text).split(";") if v], float)
                for text in group["impulse_total_cycles"]]
        n = min(len(r) for r in rows) if rows else 0
        if n:
            out[float(phase)] = np.sum([r[:n] for r in rows], axis=0)
    return out


def confidence_lines(samples: dict, unit: str = "N s per cycle, summed over speeds",
                     count: str = "cycle(s)") -> tuple[list, list[str]]:
    """The ranking of the phases with their 95 % intervals and which of them cannot be told
    apart from the best (confidence.rank), as verdict lines; no ranking below 2 cycles."""
    from .confidence import rank
    n = min((len(v) for v in samples.values()), default=0)
    if n < 2:
        return [], ["confidence: one measured cycle per case gives no interval; measure "
                    "several (--cycles N, N >= 3, or --cycles auto)"]
    ranked = rank(samples)
    lines = [f"ranking with 95 % intervals ({unit}; {n} {count} at least):"]
    for i, r in enumerate(ranked):
        mark = ("best" if i == 0 else "louder than the best" if r.distinct_from_best
                else "cannot be told apart from the best")
        lines.append(f"  {r.label:6g} deg  {r.interval.mean:10.5g} +- "
                     f"{r.interval.half_width:.3g} (n = {r.interval.n})  {mark}")
    tied = [r.label for r in ranked if not r.distinct_from_best]
    apart = [r.label for r in ranked if r.distinct_from_best]
    lines.append(f"at 95 % confidence the phases {', '.join(f'{p:g}' for p in tied)} deg "
                 f"cannot be told apart (Welch's interval of their difference from the best "
                 f"contains 0)" if len(tied) > 1 else
                 f"at 95 % confidence the best phase {tied[0]:g} deg is told apart from every "
                 f"other")
    if apart:
        lines.append(f"told apart from the best (louder): {', '.join(f'{p:g}' for p in apart)}"
                     f" deg")
    return ranked, lines


def build_lines(ok, column: str) -> tuple[dict | None, list[str]]:
    """Over sampled builds: the share of builds in which each phase is the quietest (total
    impulse summed over speeds), as verdict lines."""
    from .confidence import share_best
    if "build" not in ok.columns:
        return None, []
    builds = [group.groupby(column)["rated"].sum().to_dict()
              for _, group in ok.groupby("build")]
    shares = share_best(builds)
    varied = [c.removeprefix("vary_") for c in ok.columns if c.startswith("vary_")]
    lines = [f"tolerance study: {len(builds)} sampled builds ({', '.join(varied)}); share of "
             f"builds in which each phase is the quietest:"]
    lines += [f"  {p:6g} deg  {share:6.1%}" for p, share in shares.items()]
    top = [p for p, share in shares.items() if share == max(shares.values(), default=0)]
    if len(top) == 1 and shares[top[0]] == 1.0:
        lines.append(f"the best phase {top[0]:g} deg is best in every sampled build")
    elif len(top) == 1:
        lines.append(f"phase {top[0]:g} deg is best in {shares[top[0]]:.0%} of the builds; "
                     f"the best phase changes with the scatter")
    elif top:
        lines.append(f"phases {', '.join(f'{p:g}' for p in top)} deg are each best in "
                     f"{shares[top[0]]:.0%} of the builds; the best phase changes with the "
                     f"scatter")
    return shares, lines


def fip_phasing(model, speeds, phases, *, out, load: str = "fip", cycles: float | str = 1,
                settle: float = 1, workers: int | None = None, scheduler: str | None = None,
                solver: dict | None = None, progress: bool | None = None,
                allow_outside: bool = False, vary: dict | None = None,
                samples: int | None = None, seed: int | None = None, ci: float | None = None,
                max_cycles: int | None = None) -> StudyResult:
    """Run (or resume) the study into ``out`` and write its charts and verdict. ``cycles``
    may be "auto" (with ``ci``, ``max_cycles``); ``vary``, ``samples``, ``seed`` as for
    engine_model.sweep (a tolerance study with distributions)."""
    from .loader import load_model
    from .sweep import sweep
    path = Path(model)
    train = load_model(path, allow_outside=allow_outside)
    train.load(load)
    if len(train.drives) != 1:
        raise EngineModelError(f"{path}: the FIP phasing study needs a model with one "
                               f"<em:drive> (the crank)")
    out = Path(out)
    df = sweep(path, phases={load: list(phases)}, speeds=list(speeds), cycles=cycles,
               settle=settle, out=out, workers=workers, scheduler=scheduler, solver=solver,
               progress=progress, allow_outside=allow_outside, vary=vary, samples=samples,
               seed=seed, ci=ci, max_cycles=max_cycles)
    column = f"phase_{load}"
    ok = df[df["status"] == "ok"]
    missing = len(df) - len(ok)
    if ok.empty:
        raise EngineModelError(f"{out}: no case finished ({len(df)} failed)")
    # with cycles="auto" the cases measured different numbers of cycles: rate them per cycle
    metric = "impulse_total_mean" if cycles == "auto" else "impulse_total"
    ok = ok.assign(rated=ok[metric])
    by_phase = ok.groupby(column)["rated"].sum().to_dict()
    means = ok.groupby("speed_rpm")["rated"].transform("mean")
    scaled = ok.assign(rel=np.where(means > 0, ok["rated"] / means.where(means > 0, 1),
                                    0.0))
    normalised = scaled.groupby(column)["rel"].mean().to_dict()
    count = 2 if len(by_phase) >= 4 else 1
    best, worst = _ranking(by_phase, count)
    best_n, worst_n = _ranking(normalised, count)
    low = by_phase[best[0]]
    spread = float(by_phase[worst[0]] / low) if low > 0 else float("inf")
    if "build" in ok.columns:    # per build: the builds' scatter is the sample
        samples_by_phase = {float(p): g.groupby("build")["rated"].sum().to_numpy()
                            for p, g in ok.groupby(column)}
        ranked, conf = confidence_lines(samples_by_phase, "impulse summed over speeds, "
                                        "scattered over the builds", "builds")
    else:
        ranked, conf = confidence_lines(cycle_samples(ok, column))
    shares, tolerance = build_lines(ok, column)
    files = write_charts(ok, column, out / "plots", by_phase, normalised, ranked)
    manifest = df.attrs.get("engine_model.sweep", {})
    metrics = manifest.get("metrics", {})
    lines = [
        f"FIP phasing study of {manifest.get('model_name', path.stem)} ({path})",
        f"speeds {min(speeds):g} .. {max(speeds):g} rpm ({len(set(speeds))}), phases of load "
        f"'{load}' {min(phases):g} .. {max(phases):g} deg ({len(set(phases))}); {settle:g} "
        f"settling + {cycles if cycles == 'auto' else f'{cycles:g}'} measured engine "
        f"cycle(s)" + (f" ({int(ok['cycles'].min())} .. {int(ok['cycles'].max())} taken)"
                       if cycles == "auto" else ""),
        "impact impulse: ARCT {arct} s, v_min {v_min} m/s, f_min {f_min} N".format(**{
            k: metrics.get(k, "?") for k in ("arct", "v_min", "f_min")}),
        f"cases: {len(ok)} ok" + (f", {missing} not ok (see summary.csv)" if missing else ""),
        "",
        "total impact impulse summed over speeds (N s" + (" per measured cycle"
                                                          if cycles == "auto" else "")
        + "), by phase:",
    ]
    for phase in sorted(by_phase):
        mark = " <- best" if phase in best else " <- worst" if phase in worst else ""
        lines.append(f"  {phase:6g} deg  {by_phase[phase]:10.5g}   (per-speed normalised "
                     f"{normalised[phase]:.3f}){mark}")
    agree = set(best) == set(best_n) and set(worst) == set(worst_n)
    lines += [
        "",
        f"best phases: {', '.join(f'{p:g}' for p in best)} deg; worst: "
        f"{', '.join(f'{p:g}' for p in worst)} deg",
        f"spread: the worst phase has {spread:.3g} times the impact impulse of the best "
        f"({20 * np.log10(spread):.1f} dB in impulse)" if np.isfinite(spread) else
        "spread: the best phase has no counted impact",
        ("ranking each speed on its own picks the same best and worst phases" if agree else
         f"ranking each speed on its own picks best {', '.join(f'{p:g}' for p in best_n)}, "
         f"worst {', '.join(f'{p:g}' for p in worst_n)} deg (high speeds dominate the sum)"),
        f"for comparison, {THESIS}",
        "",
    ] + conf + ([""] + tolerance if tolerance else [])
    verdict = "\n".join(lines) + "\n"
    from .atomic import write_text
    write_text(out / "verdict.txt", verdict)
    return StudyResult(df, by_phase, normalised, best, worst, spread, verdict, files, ranked,
                       shares)


def write_charts(ok, column: str, out: Path, by_phase: dict, normalised: dict,
                 ranked=()) -> list[Path]:
    """Per-speed bars (with their 95 % intervals), the sum and the normalised mean over
    speeds, the ranking's per-cycle means with intervals, and the heat map."""
    from .plots import pyplot, save_figure
    from .sweep_plots import speed_phase_map
    plt = pyplot()
    out.mkdir(parents=True, exist_ok=True)
    phases = sorted(by_phase)
    speeds = sorted(ok["speed_rpm"].unique())
    written = []
    cols = min(5, len(speeds))
    rows = int(np.ceil(len(speeds) / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(3.0 * cols, 2.3 * rows + 0.6), squeeze=False,
                             sharex=True)
    # the rated value is the window total (n x the per-cycle mean) or, with auto, the mean
    factor = ok["cycles"] if (ok["rated"] == ok["impulse_total"]).all() else 1
    half = factor * 0.5 * (ok["impulse_total_ci_high"] - ok["impulse_total_ci_low"])
    for ax, speed in zip(axes.flat, speeds):
        here = ok["speed_rpm"] == speed
        part = ok[here].groupby(column)["rated"].mean()     # (over builds)
        err_by = half[here].groupby(ok[here][column]).mean()
        values = [part.get(p, np.nan) for p in phases]
        err = np.array([err_by.get(p, np.nan) for p in phases], float)
        ax.bar(range(len(phases)), values, color="tab:blue",
               yerr=err if np.isfinite(err).any() else None, capsize=2, ecolor="k")
        ax.set_title(f"{speed:g} rpm", fontsize=9)
        ax.set_xticks(range(len(phases)), [f"{p:g}" for p in phases], fontsize=7, rotation=90)
    for ax in list(axes.flat)[len(speeds):]:
        ax.axis("off")
    fig.suptitle("total impact impulse (N s) vs FIP phase (deg), per engine speed", fontsize=10)
    written.append(save_figure(fig, out / "impulse_per_speed.png"))

    fig, (a1, a2) = plt.subplots(1, 2, figsize=(11, 4))
    total = np.array([by_phase[p] for p in phases])
    colors = np.where(total == total.min(), "tab:green",
                      np.where(total == total.max(), "tab:red", "tab:blue"))
    a1.bar(range(len(phases)), total, color=colors)
    a1.set_title(f"summed over {len(speeds)} speeds (thesis Fig. 4.7)", fontsize=10)
    a1.set_ylabel("total impact impulse (N s)")
    rel = np.array([normalised[p] for p in phases])
    if ranked:      # the ranking's means and 95 % intervals instead of plain sums
        by = {r.label: r.interval for r in ranked}
        a1.cla()
        a1.bar(range(len(phases)), [by[p].mean for p in phases], color=colors,
               yerr=[by[p].half_width for p in phases], capsize=3, ecolor="k")
        a1.set_title("summed over speeds: mean and 95 % interval", fontsize=10)
        a1.set_ylabel("total impact impulse (N s)")
    a2.bar(range(len(phases)), rel, color="tab:purple")
    a2.axhline(1.0, color="k", lw=0.8)
    a2.set_title("mean over speeds of impulse / that speed's mean", fontsize=10)
    for ax in (a1, a2):
        ax.set_xticks(range(len(phases)), [f"{p:g}" for p in phases])
        ax.set_xlabel("FIP phase (deg)")
        ax.grid(axis="y", alpha=0.3)
    written.append(save_figure(fig, out / "impulse_vs_phase.png"))

    grid = np.full((len(speeds), len(phases)), np.nan)
    for (speed, phase), value in ok.groupby(["speed_rpm", column])["rated"].mean(
            ).items():
        grid[speeds.index(speed), phases.index(phase)] = value
    written.append(speed_phase_map(grid, speeds, [f"{p:g}" for p in phases], "FIP phase (deg)",
                                   out / "impulse_speed_phase.png", dpi=110))
    return written
