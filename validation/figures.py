"""The report's PNG figures: plain arrays in, one file out (matplotlib, Agg backend).

Each function draws the project's result and its reference in one figure and writes the error
into the panel titles, so that a figure read alone says what it is compared with.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from engine_model.plots import pyplot, save_figure

DPI = 80
PROJECT = dict(color="tab:blue", lw=1.0)
REFERENCE = dict(color="black", lw=0.8, ls="--")
SHIFTED = dict(color="tab:red", lw=1.0)


def _save(fig, path: Path) -> Path:
    save_figure(fig, path, DPI)
    shrink(path)
    return path


def shrink(path: Path) -> None:
    """Rewrite a PNG with a 256-colour palette (line plots lose nothing visible; the files
    the report commits get about three times smaller)."""
    from PIL import Image
    with Image.open(path) as image:
        small = image.convert("RGB").quantize(colors=256, method=Image.Quantize.MEDIANCUT)
    small.save(path, optimize=True)


def linear_free(path: Path, t, num: dict, ana: dict, errors: dict, zoom: float) -> Path:
    """Figs 2.9-2.12: y and y' of both bearings, full run and 0 < t < zoom, and the error."""
    plt = pyplot()
    fig, axes = plt.subplots(3, 2, figsize=(10, 7.5))
    for col, (t_hi, label) in enumerate(((t[-1], "0 - 60 ms"), (zoom, "0 - 2 ms (zoom)"))):
        sel = t <= t_hi
        for row, (keys, unit, scale) in enumerate(((("y1", "y2"), "um", 1e6),
                                                  (("y1_rate", "y2_rate"), "mm/s", 1e3))):
            ax = axes[row, col]
            for key, color in zip(keys, ("tab:blue", "tab:orange")):
                ax.plot(t[sel] * 1e3, ana[key][sel] * scale, color=color, lw=1.2,
                        label=f"{key} Appendix A")
                ax.plot(t[sel] * 1e3, num[key][sel] * scale, color="black", lw=0.7, ls="--",
                        label=f"{key} engine_model")
            err = max(errors[(k, col)] for k in keys)
            fig_no = ("2.9" if row == 0 else "2.10") if col == 0 else ("2.11" if row == 0
                                                                        else "2.12")
            ax.set_title(f"Fig. {fig_no} {label}: max error / peak = {err:.1e}", fontsize=9,
                         loc="left")
            ax.set_ylabel(unit)
            ax.grid(alpha=0.3)
            ax.legend(fontsize=7, ncol=2)
        ax = axes[2, col]
        for key, color in (("y1", "tab:blue"), ("y2", "tab:orange"), ("y1_rate", "tab:green"),
                           ("y2_rate", "tab:red")):
            peak = np.abs(ana[key][sel]).max()
            ax.semilogy(t[sel] * 1e3, np.abs(num[key][sel] - ana[key][sel]) / peak + 1e-18,
                        color=color, lw=0.7, label=key)
        ax.set_title("|engine_model - Appendix A| / peak", fontsize=9, loc="left")
        ax.set_xlabel("time (ms)")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, ncol=4)
    return _save(fig, path)


def pair_vs_peer(path: Path, title: str, t, series: list, figure_numbers: list) -> Path:
    """Thesis Figs 2.14-2.17 / 3.7-3.10: four quantities of both gears, project vs peer.
    ``series``: [(label, unit, scale, [(name, project, peer)], error)]."""
    plt = pyplot()
    fig, axes = plt.subplots(len(series), 1, figsize=(10, 2.1 * len(series) + 0.6),
                             sharex=True)
    for ax, (label, unit, scale, curves, err), number in zip(axes, series, figure_numbers):
        for (name, ours, ref), color in zip(curves, ("tab:blue", "tab:orange")):
            ax.plot(t * 1e3, ours * scale, color=color, lw=1.0, label=f"{name} engine_model")
            ax.plot(t * 1e3, ref * scale, color="black", lw=0.7, ls="--",
                    label=f"{name} thesis method")
        ax.set_title(f"Fig. {number}: {label}; max error / excursion = {err:.1e}",
                     fontsize=9, loc="left")
        ax.set_ylabel(unit)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, ncol=4, loc="best")
    axes[-1].set_xlabel("time (ms)")
    fig.suptitle(title, fontsize=10)
    return _save(fig, path)


def idler_speeds(path: Path, runs: dict, window, errors: dict) -> Path:
    """Figs 3.13-3.15: the three gears' speeds in the window, base and T1 + 20 deg."""
    plt = pyplot()
    joints = (("gear1_rot", "3.13: gear 1"), ("idler_rot", "3.14: idler (gear 2)"),
              ("gear3_rot", "3.15: gear 3"))
    fig, axes = plt.subplots(3, 1, figsize=(10, 7.5), sharex=True)
    for ax, (joint, label) in zip(axes, joints):
        for phase, style in ((0.0, PROJECT), (20.0, SHIFTED)):
            t, ours, ref = runs[(phase, joint)]
            sel = (t >= window[0]) & (t <= window[1])
            ax.plot(t[sel], ours[sel], label=f"engine_model, T1 + {phase:g} deg", **style)
            ax.plot(t[sel], ref[sel], label=f"thesis method, T1 + {phase:g} deg", **REFERENCE)
        ax.set_title(f"Fig. {label} speed (rad/s); max error / fluctuation: base "
                     f"{errors[(0.0, joint)]:.1e}, shifted {errors[(20.0, joint)]:.1e}",
                     fontsize=9, loc="left")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, ncol=4, loc="upper right")
    axes[-1].set_xlabel("time (s)")
    return _save(fig, path)


def idler_forces(path: Path, runs: dict, window, errors: dict) -> Path:
    """Figs 3.17-3.18: mesh forces of both meshes, base and T1 + 20 deg, with impacts."""
    plt = pyplot()
    fig, axes = plt.subplots(2, 1, figsize=(10, 6.5), sharex=True)
    for ax, (mesh, label) in zip(axes, (("mesh1", "3.17: mesh 1 (gear 1 - idler)"),
                                        ("mesh2", "3.18: mesh 2 (idler - gear 3)"))):
        for phase, style in ((0.0, PROJECT), (20.0, SHIFTED)):
            t, ours, ref, impacts = runs[(phase, mesh)]
            sel = (t >= window[0]) & (t <= window[1])
            ax.plot(t[sel], ours[sel], label=f"engine_model, T1 + {phase:g} deg", **style)
            ax.plot(t[sel], ref[sel], label=f"thesis method, T1 + {phase:g} deg", **REFERENCE)
            hits = impacts[(impacts >= window[0]) & (impacts <= window[1])]
            ax.plot(hits, np.zeros_like(hits), "|", color=style["color"], ms=10)
        e0, e1 = errors[(0.0, mesh)], errors[(20.0, mesh)]
        ax.set_title(f"Fig. {label} force (N), | = impacts; mean / RMS force error: base "
                     f"{e0[0]:.1e} / {e0[1]:.1e}, shifted {e1[0]:.1e} / {e1[1]:.1e}",
                     fontsize=9, loc="left")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, ncol=4, loc="upper right")
    axes[-1].set_xlabel("time (s)")
    return _save(fig, path)


def convergence(path: Path, rtols, errors, e_ref, slope, counts, count_ref, event_errors,
                idler_counts: dict) -> Path:
    plt = pyplot()
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(11, 4.5))
    rtols = np.asarray(rtols)
    a1.loglog(rtols, errors, "o-", label="engine_model vs thesis method (rtol 1e-13)")
    a1.axhline(e_ref, color="gray", ls=":",
                label=f"reference accuracy bound {e_ref:.1e} (peer 1e-12 vs 1e-13)")
    guide = errors[0] * rtols / rtols[0]
    a1.loglog(rtols, guide, color="gray", lw=0.6, ls="--", label="slope 1")
    a1.set_xlabel("rtol")
    a1.set_ylabel("max |speed error| / speed fluctuation")
    a1.set_title(f"backlash pair, gear speeds over 0 - 0.1 s: fitted slope {slope:.2f}",
                 fontsize=9, loc="left")
    a1.grid(alpha=0.3, which="both")
    a1.legend(fontsize=7)
    a1.invert_xaxis()
    a2.semilogx(rtols, counts, "o-", label=f"backlash pair (thesis method: {count_ref})")
    for name, (rt, cnt, ref) in idler_counts.items():
        a2.semilogx(rt, cnt, "s-", label=f"{name} (thesis method, step cap: {ref})")
    a2.set_xlabel("rtol")
    a2.set_ylabel("contact changes")
    a2.invert_xaxis()
    a2.grid(alpha=0.3, which="both")
    ax3 = a2.twinx()
    ax3.loglog(rtols, np.maximum(event_errors, 1e-16), "x:", color="tab:red",
               label="pair: max |event time error| (s)")
    ax3.set_ylabel("max |event time error| (s)", color="tab:red")
    lines = a2.get_legend_handles_labels()
    more = ax3.get_legend_handles_labels()
    a2.legend(lines[0] + more[0], lines[1] + more[1], fontsize=7, loc="center left")
    a2.set_title("contact changes and their times vs rtol", fontsize=9, loc="left")
    return _save(fig, path)


def ks_sweep(path: Path, model_sweeps: dict, reference_sweeps: dict, other: dict,
             linear: tuple, title: str, regime_names: dict) -> Path:
    """Amplitude vs Omega, up and down, model (markers by regime) and scipy (lines)."""
    plt = pyplot()
    fig, ax = plt.subplots(1, 1, figsize=(10, 5.5))
    markers = {0: "o", 1: "s", 2: "^"}
    for direction, color in (("up", "tab:blue"), ("down", "tab:red")):
        ref = reference_sweeps[direction]
        ax.plot([p.omega for p in ref], [p.amplitude for p in ref], color=color, lw=1.0,
                label=f"scipy's own sweep {direction} (same ODE)")
        pts = model_sweeps[direction]
        for regime, marker in markers.items():
            sel = [p for p in pts if p.regime == regime]
            if sel:
                ax.plot([p.omega for p in sel], [p.amplitude for p in sel], marker,
                        color=color, ms=5, mfc="none",
                        label=f"engine_model {direction}: {regime_names[regime]}")
    for label, sweeps in other.items():
        for direction, ls in (("up", ":"), ("down", "-.")):
            pts = sweeps[direction]
            ax.plot([p.omega for p in pts], [p.amplitude for p in pts], color="gray", lw=0.8,
                    ls=ls, label=f"{label}, {direction}")
    omega, amp = linear
    ax.plot(omega, amp, color="green", lw=0.6, label="linear (no backlash) response")
    ax.set_ylim(0, max(p.amplitude for s in model_sweeps.values() for p in s) * 1.15)
    ax.set_xlabel("Omega (forcing frequency / omega_n)")
    ax.set_ylabel("x_a = (max x - min x) / 2")
    ax.set_title(title, fontsize=9, loc="left")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, ncol=2)
    return _save(fig, path)


def ks_time(path: Path, panels: list) -> Path:
    """Steady responses x(tau) at a few Omega: one panel per regime."""
    plt = pyplot()
    fig, axes = plt.subplots(1, len(panels), figsize=(11, 3.6), squeeze=False)
    for ax, (label, tau, x, tau_ref, x_ref) in zip(axes[0], panels):
        ax.plot(tau, x, **PROJECT, label="engine_model")
        ax.plot(tau_ref, x_ref, **REFERENCE, label="scipy")
        for level in (1, -1):
            ax.axhline(level, color="gray", lw=0.6)
        ax.set_title(label, fontsize=9, loc="left")
        ax.set_xlabel("tau")
        ax.grid(alpha=0.3)
    axes[0, 0].set_ylabel("x = d / b")
    axes[0, 0].legend(fontsize=7)
    return _save(fig, path)


def energy(path: Path, cases: list) -> Path:
    """Work in, dissipated, change of stored energy and the balance error, per case."""
    plt = pyplot()
    fig, axes = plt.subplots(2, len(cases), figsize=(4 * len(cases), 6), squeeze=False)
    for col, (label, t, w_in, w_diss, d_e, err, rel) in enumerate(cases):
        ax = axes[0, col]
        ax.plot(t, w_in, label="work in")
        ax.plot(t, w_diss, label="dissipated")
        ax.plot(t, d_e, ls="--", label="E(t) - E(0)")
        ax.set_title(label, fontsize=9, loc="left")
        ax.set_ylabel("J")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
        ax = axes[1, col]
        ax.plot(t, err, color="tab:red", lw=0.8)
        ax.set_title(f"balance error (J): max / scale = {rel:.1e}", fontsize=9, loc="left")
        ax.set_xlabel("time (s)")
        ax.grid(alpha=0.3)
    return _save(fig, path)
