"""The six validation cases of docs/validation.md: each a function Workspace -> CaseResult.

1 linear_free        thesis Figs 2.9-2.12: free linear pair vs the Appendix A eigen-solution
2 loaded_pairs       Figs 2.14-2.17, 3.7-3.10: linear and backlash pair under T1 vs the peer
3 idler              Figs 3.13-3.18: the 6-DoF idler system, base and T1 + 20 deg, vs the peer
4 convergence        error vs rtol of the backlash pair; contact-change counts
5 kahraman_singh     Kahraman & Singh (1990) frequency response vs an independent scipy solution
6 energy             input work = dissipated + change of kinetic and potential energy

A case computes its figures of merit and, when ``settings.out_dir`` is set, its figures.
The Workspace shares runs between cases (the backlash pair at rtol 1e-10 serves cases 2, 4
and 6) and loads the peer once.
"""
from __future__ import annotations

import time
from concurrent.futures import ProcessPoolExecutor

import numpy as np

import engine_model as em

from . import kahraman_singh as ks
from .appendix_a import appendix_a
from .common import (CaseResult, Figure, Merit, Settings, load_peer, mesh_force_integrals,
                     relative_max_error, run_peer, t1_table)

PEER_RTOL = 1e-11          # the thesis-method peer for pointwise comparisons (DOP853)
PROJECT_RTOL = 1e-10       # the project where accuracy is the point
IDLER_PEER_MAX_STEP = {0.0: np.inf, 20.0: 1e-5}   # s, by T1 phase: without a step
                           # limit the peer misses a 13 us separation of the shifted case
KS_RTOL = 1e-10


class Workspace:
    """Settings, loaded models, the peer and the runs shared between cases."""

    def __init__(self, settings: Settings):
        self.settings = settings
        self._memo: dict = {}
        self._peer = None

    def memo(self, key, make):
        if key not in self._memo:
            self._memo[key] = make()
        return self._memo[key]

    def model(self, name: str):
        return self.memo(("model", name), lambda: em.load_model(self.settings.urdf(name)))

    def run(self, key, model, t_end: float, rtol: float, **options):
        return self.memo(("run",) + tuple(key) + (t_end, rtol),
                         lambda: em.simulate(model, t_end=t_end, rtol=rtol, **options))

    @property
    def peer(self):
        if self._peer is None:
            self._peer = load_peer(self.settings.root)
        return self._peer

    @property
    def peer_load(self):
        def make():
            angle, torque = t1_table(self.settings.root)
            return self.peer.periodic_table(angle, torque)
        return self.memo(("peer_load",), make)

    def peer_pair(self, half_backlash: float, t_end: float, rtol: float, atol: float = 1e-12):
        return self.memo(("peer_pair", half_backlash, t_end, rtol, atol), lambda: run_peer(
            self.peer, self.peer.gear_pair_4dof(self.peer_load, half_backlash=half_backlash,
                                                T2=26.72), t_end, rtol=rtol, atol=atol))

    def peer_idler(self, phase: float, max_step: float | None = None):
        if max_step is None:
            max_step = IDLER_PEER_MAX_STEP[phase]
        return self.memo(("peer_idler", phase, max_step), lambda: run_peer(
            self.peer, self.peer.idler_6dof(self.peer_load, phase), 0.2, rtol=PEER_RTOL,
            max_step=max_step))

    def pair_run(self, backlash: bool, t_end: float = 0.1, rtol: float = PROJECT_RTOL):
        name = "gear_pair_backlash.urdf" if backlash else "gear_pair_linear.urdf"
        return self.run((name,), self.model(name), t_end, rtol)

    def idler_run(self, phase: float, rtol: float = PROJECT_RTOL):
        model = self.model("idler_6dof.urdf")
        if phase:
            model = model.with_load_phase("T1", phase)
        return self.run(("idler_6dof.urdf", phase), model, 0.2, rtol)

    def figure(self, name: str) -> "Path | None":
        if not self.settings.plotting:
            return None
        self.settings.out_dir.mkdir(parents=True, exist_ok=True)
        return self.settings.out_dir / name


# --- 1. the free linear pair vs Appendix A ------------------------------------------------
def linear_free(ws: Workspace) -> CaseResult:
    t_end, zoom = 0.06, 2e-3
    model = ws.model("gear_pair_linear.urdf").without_loads()
    run = ws.run(("gear_pair_linear.urdf", "without_loads"), model, t_end, PROJECT_RTOL)
    ref = appendix_a(run.t)
    num = dict(y1=run.q("gear1_y"), y2=run.q("gear2_y"), y1_rate=run.v("gear1_y"),
               y2_rate=run.v("gear2_y"), d=run.mesh_deflection("mesh"),
               d_rate=run.mesh_deflection_rate("mesh"))
    early = run.t <= zoom
    errors = {}
    for key in num:
        errors[(key, 0)] = relative_max_error(num[key], ref[key])
        errors[(key, 1)] = relative_max_error(num[key][early], ref[key][early])
    source = "thesis Appendix A eigen-solution (validation/appendix_a.py)"
    tol = 1e-6
    what = "max |engine_model - analytic| / peak"
    merits = [
        Merit("1", "Fig. 2.9", f"bearing displacements y1, y2, 0-60 ms: {what}", source,
              max(errors[("y1", 0)], errors[("y2", 0)]), tol, key="fig2.9"),
        Merit("1", "Fig. 2.10", f"bearing velocities y1', y2', 0-60 ms: {what}", source,
              max(errors[("y1_rate", 0)], errors[("y2_rate", 0)]), tol,
              key="fig2.10"),
        Merit("1", "Fig. 2.11", f"y1, y2 for 0 < t < 2 ms: {what} (peak in the zoom)", source,
              max(errors[("y1", 1)], errors[("y2", 1)]), tol, key="fig2.11"),
        Merit("1", "Fig. 2.12", f"y1', y2' for 0 < t < 2 ms: {what} (peak in the zoom)",
              source, max(errors[("y1_rate", 1)], errors[("y2_rate", 1)]), tol,
              key="fig2.12"),
        Merit("1", "(d)", f"mesh deflection d and d', 0-60 ms: {what}", source,
              max(errors[("d", 0)], errors[("d_rate", 0)]), tol, key="deflection"),
    ]
    result = CaseResult(
        "linear_free", "Linear pair, free response: numerical vs analytic (thesis Figs 2.9-2.12)",
        f"`urdf/gear_pair_linear.urdf` with `.without_loads()`, 0-{t_end * 1e3:g} ms at rtol "
        f"{PROJECT_RTOL:g} (DOP853), against the thesis' Appendix A eigen-solution in the "
        f"reduced coordinates (y1, y2, d), written out independently in "
        f"`validation/appendix_a.py` from the Table 2.1 numbers. Started from "
        f"rest in the bearings with the initial speeds' mesh velocity mismatch "
        f"d'(0) = r1 w1 + r2 w2.", merits)
    path = ws.figure("linear_free.png")
    if path is not None:
        from . import figures
        figures.linear_free(path, run.t, num, ref, errors, zoom)
        result.figures.append(Figure(path.name, "Bearing displacements and velocities, "
                                     "engine_model (dashed) on the Appendix A solution "
                                     "(solid); right: the first 2 ms; bottom: the error."))
    peak = float(np.abs(ref["y1"]).max())
    result.notes.append(f"Peak bearing displacement {peak:.3g} m (the thesis: about 1e-8 m); "
                        f"{len(run.t)} samples.")
    return result


# --- 2. linear and backlash pair under T1 vs the peer -------------------------------------
def _pair_series(run, ref: np.ndarray, w0):
    """(label, unit, scale, curves, error) of y, theta - w0 t, y', theta' for both gears."""
    t = run.t
    out = []
    specs = (("bearing displacements y1, y2", "um", 1e6, "q", "y", 0),
             ("rotations th1 - w1(0) t, th2 - w2(0) t", "mrad", 1e3, "q", "rot", 2),
             ("bearing velocities y1', y2'", "mm/s", 1e3, "v", "y", 1),
             ("angular velocities th1', th2'", "rad/s", 1.0, "v", "rot", 3))
    for label, unit, scale, kind, joint_kind, column in specs:
        curves, errs = [], []
        for g in (0, 1):
            joint = f"gear{g + 1}_{joint_kind}"
            ours = run.q(joint) if kind == "q" else run.v(joint)
            theirs = ref[:, 4 * g + column]
            base = 0.0
            if joint_kind == "rot":
                base = w0[g] * t if kind == "q" else w0[g]
            if kind == "q" and joint_kind == "rot":
                ours, theirs, base = ours - base, theirs - base, 0.0
            errs.append(relative_max_error(ours, theirs, base))
            curves.append((joint.replace("_rot", "").replace("_y", " y"), ours, theirs))
        out.append((label, unit, scale, curves, max(errs)))
    return out


def loaded_pairs(ws: Workspace) -> CaseResult:
    t_end, tol = 0.1, 1e-7
    merits, figures_out, notes = [], [], []
    for label, backlash, numbers in (("linear", False, ("2.14", "2.15", "2.16", "2.17")),
                                     ("backlash", True, ("3.7", "3.8", "3.9", "3.10"))):
        run = ws.pair_run(backlash, t_end)
        peer = ws.peer_pair(75e-6 if backlash else 0.0, t_end, PEER_RTOL)
        ref = peer.state(run.t)
        w0 = [g["w0"] for g in peer.gears]
        series = _pair_series(run, ref, w0)
        source = f"thesis method (peer), DOP853 rtol {PEER_RTOL:g}"
        for (what, _, _, _, err), number in zip(series, numbers):
            merits.append(Merit("2", f"Fig. {number}", f"{label} pair, {what}: max |error| / "
                                f"excursion, 0-{t_end:g} s", source, err, tol,
                                key=f"{label}:{number}"))
        path = ws.figure(f"{label}_pair_loaded.png")
        if path is not None:
            from . import figures
            figures.pair_vs_peer(path, f"{label} pair under the fluctuating load T1 "
                                 f"(torques/generic_t1.csv), T2 = 26.72 N m", run.t, series,
                                 numbers)
            figures_out.append(Figure(path.name, f"The {label} pair: engine_model (solid) and "
                                      f"the thesis' method (dashed), 0-{t_end:g} s; the error "
                                      f"in each title."))
        notes.append(f"{label} pair: engine_model {len(run.t)} samples, "
                     f"{run.stats['contact_changes']} contact changes; the peer "
                     f"{len(peer.events)} case changes.")
    notes.append("For the linear pair the peer has a dead band of +-1e-12 m (its hysteresis "
                 "around a zero backlash) and starts with the mesh open: the largest "
                 "difference, about 2e-8 of the bearing velocity's excursion, sits in the "
                 "first 0.1 us.")
    result = CaseResult(
        "loaded_pairs", "Linear and backlash pair under the fluctuating load, engine_model vs "
        "the thesis' method (thesis Figs 2.14-2.17, 3.7-3.10)",
        f"`urdf/gear_pair_linear.urdf` and `urdf/gear_pair_backlash.urdf`, 0-{t_end:g} s at "
        f"rtol {PROJECT_RTOL:g}, against the thesis' method (`../shared/baseline/"
        f"thesis_method.py`, `gear_pair_4dof(load, half_backlash=0 or 75e-6, T2=26.72)`, "
        f"`simulate_chain` with DOP853 at rtol {PEER_RTOL:g}, atol 1e-12) with the same table "
        f"(`peer.periodic_table` of `torques/generic_t1.csv`). The peer's dense output is "
        f"evaluated at engine_model's sample times. Errors are scaled by the reference's "
        f"excursion: its peak for y and y', the peak of th - w(0) t for rotations and of "
        f"|th' - w(0)| for speeds.", merits, figures_out, notes)
    return result


# --- 3. the 6-DoF idler system ------------------------------------------------------------
def idler(ws: Workspace) -> CaseResult:
    window = (0.1, 0.2)
    span = window[1] - window[0]
    merits, notes = [], []
    speed_runs, force_runs, speed_err, force_err = {}, {}, {}, {}
    model = ws.model("idler_6dof.urdf")
    stiffness = {m.name: m.stiffness for m in model.meshes}
    damping = {m.name: m.damping for m in model.meshes}
    summary_rows = []
    for phase in (0.0, 20.0):
        label = "base load" if phase == 0 else "T1 + 20 deg"
        run = ws.idler_run(phase)
        peer = ws.peer_idler(phase)
        ref = peer.state(run.t)
        sel = (run.t >= window[0]) & (run.t <= window[1])
        errs = []
        for joint, column in (("gear1_rot", 3), ("idler_rot", 7), ("gear3_rot", 11)):
            ours, theirs = run.v(joint)[sel], ref[sel, column]
            e = relative_max_error(ours, theirs, theirs.mean())
            errs.append(e)
            speed_err[(phase, joint)] = e
            speed_runs[(phase, joint)] = (run.t, run.v(joint), ref[:, column])
        source = (f"thesis method (peer) `idler_6dof(load, {phase:g})`, rtol {PEER_RTOL:g}"
                  + (f", max_step {IDLER_PEER_MAX_STEP[phase]:g} s"
                     if np.isfinite(IDLER_PEER_MAX_STEP[phase]) else ""))
        merits.append(Merit("3", "Figs 3.13-3.15", f"{label}: speeds of the three gears, "
                            f"0.1-0.2 s, pointwise: max |error| / fluctuation", source,
                            max(errs), 1e-6, key=f"{phase:g}:speeds"))
        F_ref = ws.peer.mesh_forces(ref, peer.gears, peer.meshes)
        off_events = sel & ~np.isin(run.t, run.event_t)
        point_errs, mean_errs, rms_errs = [], [], []
        for j, mesh in enumerate(("mesh1", "mesh2")):
            F = run.mesh_force(mesh)
            scale = float(np.abs(F_ref[sel, j]).max())
            point_errs.append(float(np.abs(F[off_events] - F_ref[off_events, j]).max()) / scale)
            i1, i2 = mesh_force_integrals(run, mesh, stiffness[mesh], damping[mesh], window)
            r1, r2 = peer.force_integrals(j, window)
            mean, mean_ref = i1 / span, r1 / span
            rms, rms_ref = np.sqrt(i2 / span), np.sqrt(r2 / span)
            mean_errs.append(abs(mean - mean_ref) / abs(mean_ref))
            rms_errs.append(abs(rms - rms_ref) / rms_ref)
            force_err[(phase, mesh)] = (mean_errs[-1], rms_errs[-1])
            ev = run.contact_events(mesh)
            force_runs[(phase, mesh)] = (run.t, F, F_ref[:, j], ev.t[ev.is_impact])
            in_win = ev.is_impact & (ev.t >= window[0]) & (ev.t <= window[1])
            summary_rows.append((label, mesh, mean, rms, float(F[sel].min()),
                                 float(F[sel].max()), int(in_win.sum())))
        merits.append(Merit("3", "Figs 3.17-3.18", f"{label}: mesh forces, 0.1-0.2 s, "
                            f"integral: mean force, max over both meshes of the relative error",
                            source, max(mean_errs), 1e-6, key=f"{phase:g}:mean_force"))
        merits.append(Merit("3", "Figs 3.17-3.18", f"{label}: mesh forces, 0.1-0.2 s, "
                            f"integral: RMS force, relative error (max over meshes)", source,
                            max(rms_errs), 1e-6, key=f"{phase:g}:rms_force"))
        merits.append(Merit("3", "Figs 3.17-3.18", f"{label}: mesh forces, 0.1-0.2 s, "
                            f"pointwise off the contact instants: max |error| / peak |F|",
                            source, max(point_errs), 1e-6, key=f"{phase:g}:pointwise_force"))
        ours_t = [run.contact_events(m).t for m in ("mesh1", "mesh2")]
        theirs_t = [peer.event_times(j) for j in (0, 1)]
        count_diff = sum(abs(len(a) - len(b)) for a, b in zip(ours_t, theirs_t))
        merits.append(Merit("3", "Figs 3.17-3.18", f"{label}: contact changes 0-0.2 s "
                            f"(engine_model {sum(map(len, ours_t))}), count difference",
                            source, count_diff, 0, "equal", key=f"{phase:g}:contact_count"))
        if count_diff == 0:
            dt = max(float(np.abs(a - b).max()) if len(a) else 0.0
                     for a, b in zip(ours_t, theirs_t))
        else:
            dt = np.inf
        merits.append(Merit("3", "Figs 3.17-3.18", f"{label}: contact change times, max "
                            f"|difference|", source, dt, 1e-9, unit="s",
                            key=f"{phase:g}:contact_times"))
    notes.append("Comparison measures: the speeds are compared pointwise over 0.1-0.2 s (the "
                 "system is sensitive but does not diverge over 0.2 s: see the perturbation "
                 "growth below); the mesh forces by the integral measures mean force and RMS force "
                 "over 0.1-0.2 s (6-point Gauss-Legendre on each step: engine_model through "
                 "the quintic Hermite of d, d', d'' of its samples, the peer on its own dense "
                 "output with the force law of the case it integrated), and pointwise at every "
                 "sample except the contact instants themselves (there the force jumps by "
                 "c d': the sample before the change has F = 0, the peer's state at the same "
                 "instant is already in contact).")
    table = ["| load | mesh | mean F (N) | RMS F (N) | min F (N) | max F (N) | impacts in "
             "0.1-0.2 s |", "|---|---|---|---|---|---|---|"]
    for label, mesh, mean, rms, lo, hi, n in summary_rows:
        table.append(f"| {label} | {mesh} | {mean:.2f} | {rms:.2f} | {lo:.1f} | {hi:.1f} | "
                     f"{n} |")
    notes.append("The thesis' observation (Figs 3.17-3.18: the 20 deg shift changes the "
                 "sharp peaks, the trend stays), in numbers from engine_model:\n\n"
                 + "\n".join(table))
    if not ws.settings.light:
        base = ws.idler_run(0.0)
        delta = 1e-6
        w1 = dict(model.initial_velocity)["gear1_rot"]
        bumped = model.replace(initial_velocity=tuple(
            (n, v + delta if n == "gear1_rot" else v) for n, v in model.initial_velocity))
        other = em.simulate(bumped, t_end=0.2, rtol=PROJECT_RTOL)
        grid = np.linspace(*window, 2001)
        growth, relative = 0.0, 0.0
        for j in ("gear1_rot", "idler_rot", "gear3_rot"):
            ref_v = np.interp(grid, base.t, base.v(j))
            change = float(np.max(np.abs(np.interp(grid, other.t, other.v(j)) - ref_v)))
            growth = max(growth, change / delta)
            relative = max(relative, change / float(np.max(np.abs(ref_v - ref_v.mean()))))
        notes.append(f"Perturbation growth: gear 1 started {delta:g} rad/s faster "
                     f"({delta / w1:.1e} relative) changes the speeds in 0.1-0.2 s by at most "
                     f"{growth:.3g} times that ({relative:.1e} of the speed fluctuation). The "
                     f"system amplifies a disturbance by some thousands over 0.2 s (impacts), "
                     f"but does not diverge: the two solvers' speeds agree pointwise to the "
                     f"level in the table, so pointwise comparison is meaningful over this "
                     f"horizon; the force integrals are the measures that would survive a "
                     f"longer, chaotic run.")
        uncapped = ws.peer_idler(20.0, np.inf)
        notes.append(f"Without a step limit the thesis' method finds "
                     f"{len(uncapped.events)} of the {len(ws.peer_idler(20.0).events)} "
                     f"contact changes of the shifted case: it steps over a separation of "
                     f"mesh 1 lasting about 13 us near t = 64.25 ms (a contact change hidden "
                     f"inside one step, the digest's third trap): for those 13 us its teeth "
                     f"are apart while it keeps the back-flank law on, a spring that pulls. "
                     f"With "
                     f"max_step = {IDLER_PEER_MAX_STEP[20.0]:g} s it finds all of them at the "
                     f"times engine_model gives; that capped run is the reference for the "
                     f"shifted case. For the base load the thesis' method as it is finds "
                     f"every change (same count, times within the tolerance).")
    result = CaseResult(
        "idler", "6-DoF idler system, base load and T1 shifted by 20 deg, engine_model vs the "
        "thesis' method (thesis Figs 3.13-3.18)",
        f"`urdf/idler_6dof.urdf` (and `model.with_load_phase(\"T1\", 20.0)`), 0-0.2 s at rtol "
        f"{PROJECT_RTOL:g}, against the peer's `idler_6dof(load, phase_deg)` with "
        f"`simulate_chain`, DOP853, rtol {PEER_RTOL:g} (for the shifted load with max_step "
        f"{IDLER_PEER_MAX_STEP[20.0]:g} s, see below). Results in 0.1-0.2 s, as the thesis "
        f"shows them.", merits, notes=notes)
    path = ws.figure("idler_speeds.png")
    if path is not None:
        from . import figures
        figures.idler_speeds(path, speed_runs, window, speed_err)
        result.figures.append(Figure(path.name, "Speeds of gear 1, the idler and gear 3 in "
                                     "0.1-0.2 s: engine_model (blue: base load, red: T1 + 20 "
                                     "deg) and the thesis' method (dashed)."))
        path = ws.figure("idler_mesh_forces.png")
        figures.idler_forces(path, force_runs, window, force_err)
        result.figures.append(Figure(path.name, "Mesh forces of both meshes in 0.1-0.2 s, "
                                     "base load (blue) and T1 + 20 deg (red), with the thesis' "
                                     "method dashed; ticks mark impacts."))
    return result


# --- 4. convergence -----------------------------------------------------------------------
CONVERGENCE_RTOLS = (1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9, 1e-10, 1e-11)


def _speed_error(t, v: np.ndarray, ref: np.ndarray, w0) -> float:
    return max(relative_max_error(v[:, g], ref[:, 4 * g + 3], w0[g]) for g in (0, 1))


def convergence(ws: Workspace) -> CaseResult:
    t_end = 0.02 if ws.settings.light else 0.1
    reference = ws.peer_pair(75e-6, t_end, 1e-13, atol=1e-14)
    coarser = ws.peer_pair(75e-6, t_end, 1e-12, atol=1e-13)
    w0 = [g["w0"] for g in reference.gears]
    ref_events = reference.event_times()
    errors, counts, event_errors = [], [], []
    finest = None
    for rtol in CONVERGENCE_RTOLS:
        run = ws.pair_run(True, t_end, rtol)
        v = np.c_[run.v("gear1_rot"), run.v("gear2_rot")]
        errors.append(_speed_error(run.t, v, reference.state(run.t), w0))
        counts.append(run.stats["contact_changes"])
        event_errors.append(float(np.abs(run.event_t - ref_events).max())
                            if len(run.event_t) == len(ref_events) else np.inf)
        finest = run
    errors = np.array(errors)
    e_ref = _speed_error(finest.t, coarser.state(finest.t)[:, [3, 7]], reference.state(
        finest.t), w0)
    above = errors > 10 * e_ref
    rt = np.log10(np.array(CONVERGENCE_RTOLS))
    slope = float(np.polyfit(rt[above], np.log10(errors[above]), 1)[0]) if above.sum() >= 2 \
        else np.nan
    factors = [errors[i] / errors[i + 1] for i in range(len(errors) - 1)
               if errors[i + 1] > e_ref]
    source = "thesis method (peer), DOP853 rtol 1e-13, atol 1e-14"
    merits = [
        Merit("4", "(3.10)", f"backlash pair, gear speeds 0-{t_end:g} s: slope of log(error) "
              f"vs log(rtol) where the error exceeds 10x the reference's accuracy", source,
              slope, (0.8, 1.2), "range", key="slope"),
        Merit("4", "(3.10)", "error falls with every tenfold tighter rtol (until it reaches the "
              "reference's accuracy): smallest factor", source, float(min(factors)), 2.0,
              "min", key="factor"),
        Merit("4", "(3.10)", f"smallest error / reference accuracy ({e_ref:.1e}: peer at rtol "
              f"1e-12 vs 1e-13)", source, float(errors.min() / e_ref), 3.0, key="plateau"),
        Merit("4", "(3.10)", f"backlash pair: rtols {CONVERGENCE_RTOLS[0]:g}..."
              f"{CONVERGENCE_RTOLS[-1]:g} whose contact-change count differs from the "
              f"reference's ({len(ref_events)})", source,
              int(sum(c != len(ref_events) for c in counts)), 0, "equal", key="pair_counts"),
        Merit("4", "(3.10)", "backlash pair: contact change times at rtol <= 1e-8, max "
              "|difference|", source,
              max(e for r, e in zip(CONVERGENCE_RTOLS, event_errors) if r <= 1e-8), 1e-10,
              unit="s", key="event_times"),
    ]
    idler_counts, mismatches = {}, 0
    idler_rtols = (1e-6, 1e-8, 1e-10)
    for phase in (0.0, 20.0):
        ref_n = len(ws.peer_idler(phase).events)
        n = [ws.idler_run(phase, r).stats["contact_changes"] for r in idler_rtols]
        mismatches += sum(c != ref_n for c in n)
        idler_counts[f"idler, T1 + {phase:g} deg"] = (idler_rtols, n, ref_n)
    merits.append(Merit("4", "(3.17-3.18)", "idler system, base and T1 + 20 deg: runs at rtol "
                        "1e-6, 1e-8, 1e-10 whose contact-change count differs from the peer's",
                        f"thesis method (peer), rtol {PEER_RTOL:g} (shifted: max_step "
                        f"{IDLER_PEER_MAX_STEP[20.0]:g} s)", mismatches, 0, "equal",
                        key="idler_counts"))
    table = ["| rtol | speed error | contact changes | max event time error (s) |",
             "|---|---|---|---|"]
    for r, e, c, de in zip(CONVERGENCE_RTOLS, errors, counts, event_errors):
        table.append(f"| {r:.0e} | {e:.2e} | {c} | {de:.1e} |")
    result = CaseResult(
        "convergence", "Convergence: error vs rtol of the backlash pair, contact changes",
        f"`urdf/gear_pair_backlash.urdf`, 0-{t_end:g} s, at rtol {CONVERGENCE_RTOLS[0]:g} to "
        f"{CONVERGENCE_RTOLS[-1]:g} (DOP853, atol = rtol x 1e-6), against the peer at rtol "
        f"1e-13, atol 1e-14. Error: the largest pointwise difference of the two gear speeds, "
        f"scaled by the reference's largest |th' - w(0)|. The reference's accuracy is "
        f"estimated by the same measure between the peer at rtol 1e-12 (atol 1e-13) and at "
        f"1e-13.", merits, notes=["\n".join(table)])
    path = ws.figure("convergence.png")
    if path is not None:
        from . import figures
        figures.convergence(path, CONVERGENCE_RTOLS, errors, e_ref, slope, counts,
                            len(ref_events), np.array(event_errors), idler_counts)
        result.figures.append(Figure(path.name, "Left: speed error against the peer at rtol "
                                     "1e-13 vs rtol, with the reference's accuracy (dotted); "
                                     "right: contact-change counts (pair and idler) and the "
                                     "pair's event-time error."))
    return result


# --- 5. Kahraman & Singh (1990) -------------------------------------------------------------
KS_FULL_GRID = np.round(np.arange(0.3, 1.5 + 1e-9, 0.03), 4)
KS_LIGHT_UP = (0.30, 0.35, 0.40, 0.45, 0.50, 0.55)
KS_LIGHT_DOWN = (1.45, 1.0, 0.8, 0.6, 0.5, 0.45)
KS_PROTOCOL = ks.Protocol(settle_tau=400.0, measure_periods=5)
KS_PAPER = ks.Parameters(Fm=0.1, Fa=0.1, zeta_e=0.05, zeta_c=0.0)


def _band(up: list, down: list) -> set:
    """Omegas (on both grids) where the down-sweep's amplitude differs from the up-sweep's by
    more than 10 %: the hysteresis band."""
    d = {round(p.omega, 6): p.amplitude for p in down}
    return {round(p.omega, 6) for p in up if round(p.omega, 6) in d
            and abs(d[round(p.omega, 6)] - p.amplitude) > 0.1 * p.amplitude}


PRIMARY_ABOVE = 0.5    # the primary resonance's jump: above the 2:1 superharmonic (Omega 1/2)


def _jump_up(points: list) -> float:
    """The Omega at the largest rise of the up-sweep's amplitude between neighbours above
    Omega = 0.5: the jump onto the primary resonance's upper branch (below 0.5 the 2:1
    superharmonic resonance has jumps of its own)."""
    best, where = 0.0, np.nan
    for a, b in zip(points[:-1], points[1:]):
        if a.omega >= PRIMARY_ABOVE and b.amplitude / a.amplitude > best:
            best, where = b.amplitude / a.amplitude, b.omega
    return float(where)


def kahraman_singh(ws: Workspace) -> CaseResult:
    light = ws.settings.light
    model = ws.model("kahraman_singh_pair.urdf")
    mapping = ks.Mapping.from_model(model)
    P = mapping.parameters
    up_grid = KS_LIGHT_UP if light else tuple(KS_FULL_GRID)
    down_grid = KS_LIGHT_DOWN if light else tuple(KS_FULL_GRID[::-1])
    start = time.perf_counter()
    grids = (("up", up_grid), ("down", down_grid))
    if ws.settings.jobs > 1:
        with ProcessPoolExecutor(max_workers=2) as pool:
            futures = {d: pool.submit(ks.sweep_model, model, g, KS_PROTOCOL, KS_RTOL)
                       for d, g in grids}
            own = {d: ks.sweep_nondimensional(g, P, KS_PROTOCOL) for d, g in grids}
            sweeps = {d: f.result() for d, f in futures.items()}
    else:
        sweeps = {d: ks.sweep_model(model, g, KS_PROTOCOL, KS_RTOL) for d, g in grids}
        own = {d: ks.sweep_nondimensional(g, P, KS_PROTOCOL) for d, g in grids}
    sweep_time = time.perf_counter() - start
    # scipy from the state each of the model's points started from, and again at 10x rtol
    reference = {d: ks.along(sweeps[d], P, KS_PROTOCOL) for d, _ in grids}
    # the project's own mesh damper: damping only while the teeth touch
    contact_model = model.with_mesh(mapping.mesh, damping=mapping.joint_damping
                                    / mapping.lever ** 2).replace(springs=())
    contact_map = ks.Mapping.from_model(contact_model)
    Pc = contact_map.parameters
    contact_omegas = (0.8,) if light else (0.5, 0.8, 1.2)
    contact_pairs = []
    for omega in contact_omegas:
        ours, _ = ks.model_point(ks.at_frequency(contact_model, contact_map, omega),
                                 contact_map, omega, KS_PROTOCOL, KS_RTOL)
        theirs = ks.solve_nondimensional(omega, Pc, 1 + Pc.Fm, 0.0,
                                         KS_PROTOCOL.periods(omega), KS_PROTOCOL.measure_periods)
        contact_pairs.append((omega, ours, theirs))
    contact_reference = None
    if not light:
        contact_reference = {d: ks.sweep_nondimensional(g, Pc, KS_PROTOCOL) for d, g in grids}

    pairs = [(d, a, b) for d in ("up", "down") for a, b in zip(sweeps[d], reference[d])]
    steady = [(a, b) for _, a, b in pairs if not b.sensitive]
    chaotic = [(a, b) for _, a, b in pairs if b.sensitive]
    amp_err = max((abs(a.amplitude - b.amplitude) / b.amplitude for a, b in steady),
                  default=np.inf)
    chaotic_err = max((abs(a.amplitude - b.amplitude) / b.amplitude for a, b in chaotic),
                      default=0.0)
    regime_diff = sum(a.regime != b.regime for _, a, b in pairs)
    quiet = [(a, b) for _, a, b in pairs if a.regime == ks.NO_IMPACT]
    lin_err = max((abs(a.amplitude - float(ks.linear_amplitude(a.omega, P))) /
                   float(ks.linear_amplitude(a.omega, P)) for a, _ in quiet), default=np.inf)
    band, band_ref = _band(sweeps["up"], sweeps["down"]), _band(reference["up"],
                                                               reference["down"])
    own_pairs = [(d, a, b) for d in ("up", "down") for a, b in zip(sweeps[d], own[d])]
    own_same = [(d, a) for d, a, b in own_pairs
                if abs(a.amplitude - b.amplitude) <= 1e-6 * b.amplitude]
    own_apart = [(d, a, b) for d, a, b in own_pairs
                 if abs(a.amplitude - b.amplitude) > 1e-6 * b.amplitude]
    jump, jump_ref = _jump_up(sweeps["up"]), _jump_up(reference["up"])
    regimes = {p.regime for d in sweeps for p in sweeps[d]}
    paper = ("paper's ODE (damping everywhere) solved by scipy: "
             "validation/kahraman_singh.py")
    mapping_err = max(abs(P.zeta_e - KS_PAPER.zeta_e) / KS_PAPER.zeta_e,
                      abs(P.Fm - KS_PAPER.Fm) / KS_PAPER.Fm,
                      abs(P.Fa - KS_PAPER.Fa) / KS_PAPER.Fa, abs(P.zeta_c),
                      abs(mapping.Omega - 1.0))
    contact_err = max(abs(a.amplitude - b.amplitude) / b.amplitude
                      for _, a, b in contact_pairs)
    contact_regime = sum(a.regime != b.regime for _, a, b in contact_pairs)
    n_points = len(pairs)
    merits = [
        Merit("5", "K&S", "model file's SI numbers -> zeta 0.05, Fm 0.1, Fa 0.1, Omega 1 "
              "(largest relative deviation)", "docs/validation.md mapping", mapping_err,
              1e-12, key="mapping"),
        Merit("5", "K&S", f"sweeps up and down, the {len(steady)} of {n_points} points whose "
              f"x_a is insensitive (scipy at rtol 1e-10 and 1e-11 within 1e-7): amplitude "
              f"x_a, engine_model vs scipy, max relative difference", paper, amp_err, 1e-6,
              key="amplitude"),
        Merit("5", "K&S", f"the {len(chaotic)} sensitive points (chaotic or unsettled): x_a "
              f"over the 5 measured periods, engine_model vs scipy (the attractor's "
              f"window-to-window spread)", paper, chaotic_err, 0.1, key="sensitive_amplitude"),
        Merit("5", "K&S", "regime (no / single-sided / double-sided impacts) at each sweep "
              "point: points where engine_model and scipy differ", paper, regime_diff, 0,
              "equal", key="regimes_agree"),
        Merit("5", "K&S", f"no-impact points ({len(quiet)}): x_a vs the linear response "
              "Fa / |1 - Omega^2 + 2i zeta Omega|, max relative error",
              "exact linear solution", lin_err, 1e-6, key="linear"),
        Merit("5", "K&S", "regimes seen in the model's sweeps (no, single-, double-sided)",
              paper, len(regimes), 3, "equal", key="three_regimes"),
        Merit("5", "K&S", f"hysteresis band: points where up- and down-sweep differ by > 10 % "
              f"(engine_model: {len(band)})", paper, len(band ^ band_ref), 0, "equal",
              key="band_agrees"),
        Merit("5", "K&S", "hysteresis band exists (points, engine_model)", paper, len(band),
              1, "min", key="band_exists"),
        Merit("5", "K&S", f"up-sweep's jump onto the primary resonance (largest rise above "
              f"Omega = 0.5) at Omega = {jump:g}: difference from scipy's", paper,
              abs(jump - jump_ref), 0, "equal", key="jump_agrees"),
        Merit("5", "K&S", "softening: that jump lies below Omega = 1 (the linear resonance)",
              paper, jump, 1.0, key="softening"),
        Merit("5", "K&S", f"project's contact-only mesh damper (no spring), Omega = "
              f"{', '.join(f'{w:g}' for w, *_ in contact_pairs)} from equilibrium: x_a, "
              f"engine_model vs scipy", "the same ODE with zeta in contact only, scipy",
              contact_err, 1e-6, key="contact_only"),
        Merit("5", "K&S", "contact-only variant: regime differences", "scipy", contact_regime,
              0, "equal", key="contact_only_regime"),
    ]
    rows = ["| sweep | Omega | x_a engine_model | x_a scipy | relative difference | regime "
            "| scipy's sensitivity |", "|---|---|---|---|---|---|---|"]
    show = (0.39, 0.45, 0.6, 0.81, 0.99, 1.2, 1.44, 0.4, 0.8, 1.0, 1.45)
    for d, a, b in pairs:
        if round(a.omega, 6) in show:
            rows.append(f"| {d} | {a.omega:g} | {a.amplitude:.8f} | {b.amplitude:.8f} | "
                        f"{abs(a.amplitude - b.amplitude) / b.amplitude:.1e} | "
                        f"{ks.REGIME_NAMES[a.regime]} | {b.spread:.0e}"
                        f"{' (sensitive)' if b.sensitive else ''} |")
    for w, a, b in contact_pairs:
        rows.append(f"| contact-only, from equilibrium | {w:g} | {a.amplitude:.8f} | "
                    f"{b.amplitude:.8f} | {abs(a.amplitude - b.amplitude) / b.amplitude:.1e} "
                    f"| {ks.REGIME_NAMES[a.regime]} | |")
    if chaotic:
        rows.append("")
        rows.append("Sensitive points (x_a moves by more than 1e-7 when scipy's rtol goes from "
                    "1e-11 to 1e-10 from the same start): " + ", ".join(
                        f"{a.omega:g} ({d}, {b.spread:.0e})" for d, a, b in pairs
                        if b.sensitive) + ". Their motion is not periodic over the measured "
                    "periods (chaotic near Omega = 0.4, grazing where impacts begin near "
                    "1.41, or a transient still growing out of a jump), so a window's x_a is "
                    "one sample of the attractor's extent: compared within 10 %, and by the "
                    "regime.")
    wall_model = sum(p.wall_time for d in sweeps for p in sweeps[d])
    notes = [
        "Amplitudes at a few Omega (the full lists are in the figure):\n\n" + "\n".join(rows),
        f"Parameters: zeta = 0.05, Fm = 0.1 (the values the digest quotes for Kahraman & "
        f"Singh's 1991 set; the 1990 paper's own figures are not digitised here), Fa = 0.1, "
        f"chosen so that one sweep shows all three regimes. Protocol: "
        f"each point runs a whole number of forcing periods, at least tau = "
        f"{KS_PROTOCOL.settle_tau:g} of settling plus {KS_PROTOCOL.measure_periods} measured "
        f"periods; engine_model at rtol {KS_RTOL:g}, scipy at rtol 1e-11. Both sweeps start "
        f"from static equilibrium x = 1 + Fm (the up-sweep at Omega = {up_grid[0]:g}, the "
        f"down-sweep at {down_grid[0]:g}); each later point starts from the previous one's "
        f"last state.",
        f"Sweep wall time {sweep_time:.0f} s ({wall_model:.0f} s of engine_model runs, "
        f"{ws.settings.jobs} process(es)).",
        f"The reference at each point is scipy started from the state engine_model's run of "
        f"that point started from (and again at 10x its rtol, for the sensitivity), so both "
        f"follow the same branch. scipy's own sweep (its own continuation, the lines in the "
        f"figure) agrees with engine_model's within 1e-6 at {len(own_same)} of "
        f"{len(own_pairs)} points"
        + (": the others, " + ", ".join(
            f"{a.omega:g} ({d}, {abs(a.amplitude - b.amplitude) / b.amplitude:.0e})"
            for d, a, b in own_apart)
           + ", lie in or just after the sensitive region, where two continuations that "
           "differ by 1e-10 leave a chaotic point in different states and settle on "
           "different coexisting responses (or have not settled yet)."
           if own_apart else "."),
        f"Softening: the up-sweep jumps onto the primary resonance's upper branch at Omega "
        f"= {jump:g}, far below the linear resonance at 1; the down-sweep stays on that branch "
        f"down to the double-sided region near 0.4. The band where up and down differ by more "
        f"than 10 % is Omega in {{{', '.join(f'{w:g}' for w in sorted(band))}}}.",
    ]
    if contact_reference is not None:
        band_c = _band(contact_reference["up"], contact_reference["down"])
        notes.append(
            f"With the project's own mesh damper (damping only while the teeth touch, no "
            f"damping in free flight) the same Fm, Fa and zeta give larger impact responses: "
            f"the up-sweep jumps onto the primary branch at Omega = "
            f"{_jump_up(contact_reference['up']):g} and the band "
            f"is {{{', '.join(f'{w:g}' for w in sorted(band_c))}}} (scipy, dashed gray in the "
            f"figure). The two agree wherever the teeth never separate.")
    result = CaseResult(
        "kahraman_singh", "Kahraman & Singh (1990): non-dimensional gear pair with backlash, "
        "forced response over Omega",
        "x'' + 2 zeta x' + f(x) = Fm + Fa cos(Omega tau) as the model file "
        "`urdf/kahraman_singh_pair.urdf` (pinion driven at constant speed, the gear's rotation "
        "the only free coordinate, a mesh with 2b = 200 um, a load with a time harmonic; the "
        "paper's damping, which also acts inside the backlash, as a damper on the gear's "
        "speed deviation): swept up and down in Omega, each point a new description "
        "(`model.replace(loads=...)`) started from the last state of the previous run, "
        "against an independent event-based scipy solution of the same non-dimensional ODE. "
        "Mapping and choices: docs/validation.md.", merits, notes=notes)
    if ws.settings.plotting:
        from . import figures
        path = ws.figure("kahraman_singh_sweep.png")
        grid = np.linspace(min(up_grid + down_grid), max(up_grid + down_grid), 400)
        other = {}
        if contact_reference is not None:
            other["scipy, contact-only damping (project's mesh damper)"] = contact_reference
        figures.ks_sweep(path, sweeps, own, other, (grid, ks.linear_amplitude(grid, P)),
                         f"Kahraman & Singh: zeta = 0.05, Fm = 0.1, Fa = 0.1; x_a error vs "
                         f"scipy {amp_err:.1e}; band (up != down) "
                         f"{min(band):g}-{max(band):g}" if band else "", ks.REGIME_NAMES)
        result.figures.append(Figure(path.name, "Amplitude x_a vs Omega: engine_model "
                                     "(markers: circle no impact, square single-sided, "
                                     "triangle double-sided), scipy's own sweeps (lines), "
                                     "up-sweep blue, down-sweep red; the linear response "
                                     "(green)."))
        panels = []
        down = list(zip(sweeps["down"], reference["down"]))
        for regime, target in ((ks.NO_IMPACT, 1.45), (ks.SINGLE_SIDED, 1.0),
                               (ks.DOUBLE_SIDED, 0.45)):
            found = [(a, b) for a, b in down if a.regime == regime and not b.sensitive]
            if not found:
                continue
            a, _ = min(found, key=lambda ab: abs(ab[0].omega - target))
            omega = a.omega
            m = ks.from_state(ks.at_frequency(model, mapping, omega), mapping, *a.start)
            periods = KS_PROTOCOL.periods(omega)
            period_s = 2 * np.pi / omega / mapping.omega_n
            run = em.simulate(m, t_end=periods * period_s, rtol=KS_RTOL)
            tau = run.t * mapping.omega_n
            keep = tau >= tau[-1] - 3 * 2 * np.pi / omega
            tau_r, x_r = ks.trajectory_nondimensional(omega, P, *a.start, periods,
                                                      samples=20000)
            keep_r = tau_r >= tau_r[-1] - 3 * 2 * np.pi / omega
            panels.append((f"Omega = {omega:g} (down): {ks.REGIME_NAMES[regime]}",
                           tau[keep], run.mesh_deflection(mapping.mesh)[keep]
                           / mapping.half_backlash, tau_r[keep_r], x_r[keep_r]))
        if panels:
            path = ws.figure("kahraman_singh_time.png")
            figures.ks_time(path, panels)
            result.figures.append(Figure(path.name, "The last three forcing periods at three "
                                         "Omega of the down-sweep, one per regime: engine_model "
                                         "and scipy; the lines x = +-1 bound the backlash."))
    return result


# --- 6. energy balance ------------------------------------------------------------------------
def energy(ws: Workspace) -> CaseResult:
    merits, plot_cases = [], []
    items = [("backlash pair, 0-0.1 s, rtol 1e-10", ws.pair_run(True, 0.1, PROJECT_RTOL),
              "input work"),
             ("idler system, base load, 0-0.2 s, rtol 1e-10", ws.idler_run(0.0), "input work")]
    model = ws.model("kahraman_singh_pair.urdf")
    mapping = ks.Mapping.from_model(model)
    omega = 0.8
    t_end = 30 * 2 * np.pi / omega / mapping.omega_n
    items.append((f"K&S pair, Omega = {omega:g}, 30 periods, rtol 1e-10",
                  ws.run(("kahraman_singh_pair.urdf", omega), ks.at_frequency(
                      model, mapping, omega), t_end, 1e-10), "dissipated energy"))
    for (label, run, scale_name), key in zip(items, ("pair", "idler", "kahraman_singh")):
        err = run.energy_balance_error()
        scale = float(np.abs(run.work_in).max())
        if scale_name == "dissipated energy":
            scale = max(scale, float(np.abs(run.dissipated).max()))
        rel = float(np.abs(err).max()) / scale
        merits.append(Merit("6", "energy", f"{label}: max |(E - E0) - (W_in - W_diss)| / max "
                            f"|{scale_name}|", "the power balance itself", rel, 1e-6, key=key))
        energy_total = run.kinetic_energy + run.potential_energy
        plot_cases.append((label.rsplit(", rtol", 1)[0], run.t, run.work_in, run.dissipated,
                           energy_total - energy_total[0], err, rel))
    result = CaseResult(
        "energy", "Energy balance of damped runs",
        "Work done by the loads and drives (`run.work_in`) equals the energy the dampers took "
        "out (`run.dissipated`) plus the change of kinetic and potential energy "
        "(`run.kinetic_energy`, `run.potential_energy`): `run.energy_balance_error()`. "
        "Scaled by the largest |input work| (the thesis models) or, for the Kahraman-Singh "
        "pair, whose drive and load nearly cancel while its speed damper turns over 100 times "
        "more energy, by the largest of |input work| and dissipated energy.", merits)
    path = ws.figure("energy.png")
    if path is not None:
        from . import figures
        figures.energy(path, plot_cases)
        result.figures.append(Figure(path.name, "Input work, dissipated energy, change of "
                                     "stored energy (top) and the balance error (bottom)."))
    return result


CASES = {"linear_free": linear_free, "loaded_pairs": loaded_pairs, "idler": idler,
         "convergence": convergence, "kahraman_singh": kahraman_singh, "energy": energy}


def run_cases(settings: Settings, only=None, progress=None) -> list[CaseResult]:
    """Run the cases (all, or the names in ``only``) with one shared Workspace."""
    ws = Workspace(settings)
    results = []
    for name, case in CASES.items():
        if only and name not in only:
            continue
        start = time.perf_counter()
        result = case(ws)
        result.wall_time = time.perf_counter() - start
        results.append(result)
        if progress:
            progress(result)
    return results
