#!/usr/bin/env python
"""Benchmarks of issue 7: the project against the thesis method, as ratios measured in one run.

    python tools/bench.py            # every case (several minutes: the scipy references)
    python tools/bench.py --quick    # a small subset in well under a minute
    python tools/bench.py --cases a,b,compile --repeat 5

Cases (each prints the wall times, the ratio peer / project, and every answer's error
against a tight-tolerance reference, so that ratios compare equal accuracy):
  a        4-DoF backlash pair, 0.1 s: peer = ../shared/baseline/thesis_method.py
  b        6-DoF idler, 0.2 s: same peer
  c        the timing train, one engine cycle at 1200 rpm: peer = the project's scipy path
  d        scaling: synthetic chains of 3, 10, 30, 100 gears, cost per simulated second
  e        a sweep's throughput with 1 and 2 workers (parallel efficiency)
  memory   peak RSS of a child process running one idler case
  compile  the compiled backend's first-run compile time and its cache load time
  floor    steps the stiffest mesh mode requires times the cost of one right-hand side
  study    the FIP phasing study on the timing train (15 speeds x 9 phases), 2 workers
  agree    compiled vs scipy final speeds at rtol 1e-6 and 1e-10 (and scipy vs itself)
  profile  one study case stage by stage, and the loop's work tally, in units of P
  targets  issue 18's targets, each as a ratio to P measured beside it

The project is run by ``em.simulate`` with its default settings (rtol 1e-6) on both
backends, the compiled one after a warm-up run (compilation excluded); the peer with its
own defaults (RK45, rtol 1e-9, atol 1e-12, a restart at every contact change). The error
of a run is the largest relative difference of its final joint speeds from the reference's
(|dv| / max(|v|, 1 rad/s)). Times are the best of ``--repeat`` runs: other processes on the
machine slow single runs down, and a ratio is only meaningful between runs of one session.
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
PEER_DIR = ROOT.parent / "shared" / "baseline"
URDF = ROOT / "urdf"

import engine_model as em  # noqa: E402
from engine_model import benchmarks  # noqa: E402
from engine_model.benchmarks import chains  # noqa: E402
from engine_model.benchmarks import best_of, final_speeds, speed_error  # noqa: E402
from engine_model.integrate import integrate  # noqa: E402
from engine_model.system import build_system  # noqa: E402


# --- helpers -----------------------------------------------------------------------------
def row(label: str, wall: float, error: float | None, peer_wall: float | None = None,
        extra: str = "") -> None:
    err = "" if error is None else f"  error {error:8.1e}"
    ratio = "" if peer_wall is None else f"  ratio {peer_wall / wall:8.1f}x"
    print(f"  {label:<44s} wall {wall:9.4f} s{err}{ratio}{extra}", flush=True)


def machine() -> dict:
    cpu = "unknown"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    import numba
    import scipy
    try:
        usable = len(os.sched_getaffinity(0))
    except AttributeError:
        usable = os.cpu_count()
    return dict(nproc=usable, cpu=cpu, python=platform.python_version(),
                numpy=np.__version__, scipy=scipy.__version__, numba=numba.__version__,
                load_average=" ".join(f"{x:.2f}" for x in os.getloadavg()),
                blas_threads={k: os.environ[k] for k in ("OPENBLAS_NUM_THREADS",
                                                         "OMP_NUM_THREADS", "MKL_NUM_THREADS")
                              if k in os.environ} or "unset")


def peer_module():
    return benchmarks.peer_module(PEER_DIR)


def peer_load(peer):
    data = np.loadtxt(ROOT / "torques" / "generic_t1.csv", delimiter=",", skiprows=1)
    return peer.periodic_table(data[:, 0], data[:, 1])


def warm_up(model) -> None:
    em.simulate(model, 1e-4, backend="compiled")


# --- cases a, b: against the thesis method ------------------------------------------------
def thesis_case(tag, title, urdf, peer_builder, joints, t_end, args, results):
    print(f"\n({tag}) {title}, {t_end:g} s", flush=True)
    model = em.load_model(URDF / urdf)
    ref_rtol = 1e-10 if args.quick else 1e-11
    ref_wall, ref = best_of(1, em.simulate, model, t_end, rtol=ref_rtol, backend="scipy")
    v_ref = final_speeds(ref, joints)
    print(f"  reference: the project's scipy path, DOP853 rtol {ref_rtol:g} "
          f"(wall {ref_wall:.1f} s, {ref.stats['contact_changes']} contact changes)")
    peer = peer_module()
    out = dict(t_end=t_end, reference_rtol=ref_rtol)
    peer_wall = None
    if peer is None:
        print(f"  peer: {PEER_DIR / 'thesis_method.py'} not found; no ratios")
    else:
        gears, meshes, torques = peer_builder(peer, peer_load(peer))
        peer_wall, (t, x, restarts) = best_of(args.peer_repeat, peer.simulate_chain, gears,
                                              meshes, torques, t_end)
        err = speed_error(x[-1, 3::4], v_ref)
        row("peer: thesis method (RK45 rtol 1e-9)", peer_wall, err,
            extra=f"  ({len(t)} steps, {restarts} restarts)")
        out.update(peer_wall=peer_wall, peer_error=err)
    warm_up(model)
    for backend in ("scipy", "compiled"):
        repeat = args.repeat if backend == "compiled" else max(1, min(args.repeat, 2))
        wall, run = best_of(repeat, em.simulate, model, t_end, backend=backend)
        err = speed_error(final_speeds(run, joints), v_ref)
        row(f"project {backend} (default settings)", wall, err, peer_wall,
            extra=f"  ({run.stats['nsteps']} steps)")
        out[backend] = dict(wall=wall, error=err, nsteps=run.stats["nsteps"])
        if peer_wall:
            out[backend]["ratio"] = peer_wall / wall
    wall, run = best_of(args.repeat, em.simulate, model, t_end, backend="compiled", rtol=1e-9)
    err = speed_error(final_speeds(run, joints), v_ref)
    row("project compiled at the peer's rtol 1e-9", wall, err, peer_wall,
        extra=f"  ({run.stats['nsteps']} steps)")
    out["compiled_rtol_1e-9"] = dict(wall=wall, error=err, nsteps=run.stats["nsteps"])
    if peer_wall:
        out["compiled_rtol_1e-9"]["ratio"] = peer_wall / wall
    results[tag] = out


def case_a(args, results):
    thesis_case("a", "4-DoF backlash pair", "gear_pair_backlash.urdf",
                lambda peer, load: peer.gear_pair_4dof(load, T2=26.72),
                ["gear1_rot", "gear2_rot"], 0.02 if args.quick else 0.1, args, results)


def case_b(args, results):
    thesis_case("b", "6-DoF idler", "idler_6dof.urdf", lambda peer, load: peer.idler_6dof(load),
                ["gear1_rot", "idler_rot", "gear3_rot"], 0.02 if args.quick else 0.2, args,
                results)


# --- case c: the timing train ---------------------------------------------------------------
def case_c(args, results):
    path = URDF / "timing_train_i6.urdf"
    print("\n(c) the timing train, one engine cycle at 1200 rpm", flush=True)
    if not path.is_file():
        print("  skipped: the model urdf/timing_train_i6.urdf is missing")
        results["c"] = dict(skipped="model missing")
        return
    model = em.load_model(path, speed_rpm=1200)
    sys_ = build_system(model)
    teeth = np.abs(sys_.mesh_jacobian[:len(model.meshes)]).sum(axis=0) > 0
    joints = [n for n, rot, t in zip(sys_.joint_names, sys_.joint_rotational, teeth)
              if rot and t]                   # the gears' rotations
    warm_up(model)
    ref_wall, ref = best_of(1, em.simulate, model, cycles=1, rtol=1e-10, backend="compiled")
    v_ref = final_speeds(ref, joints)
    print(f"  reference: the compiled path at rtol 1e-10 (wall {ref_wall:.1f} s, "
          f"{ref.stats['contact_changes']} contact changes; the scipy path at a tight "
          f"tolerance would take hours, tests/test_compiled.py checks that the two agree)")
    print(f"  error: final speeds of the {len(joints)} gear joints, as a fraction of the "
          f"fastest gear's speed; over a cycle of rattle the impacts make the trajectory "
          f"chaotic, so runs at other tolerances (or on another path) end at other points "
          f"of the same motion")
    scale = np.abs(v_ref).max()

    def error(run):
        return float(np.abs(final_speeds(run, joints) - v_ref).max() / scale)
    peer_wall, peer = best_of(1, em.simulate, model, cycles=1, backend="scipy")
    err = error(peer)
    row("peer: project scipy path (default settings)", peer_wall, err,
        extra=f"  ({peer.stats['nsteps']} steps, {peer.stats['contact_changes']} changes)")
    wall, run = best_of(args.repeat, em.simulate, model, cycles=1, backend="compiled")
    err_c = error(run)
    row("project compiled (default settings)", wall, err_c, peer_wall,
        extra=f"  ({run.stats['nsteps']} steps, {run.stats['contact_changes']} changes)")
    kernel = run.stats["wall_time"]
    print(f"  of which the compiled integrator {kernel:.3f} s, building the system and the "
          f"Run's outputs {wall - kernel:.3f} s")
    results["c"] = dict(peer_wall=peer_wall, peer_error=err, wall=wall, error=err_c,
                        ratio=peer_wall / wall, integrator_wall=kernel)


# --- case d: scaling with the number of gears (engine_model.benchmarks.chains) ---------
def case_d(args, results):
    """Scaling with the number of gears, in two families of the same chains: R rattles (the
    steps per simulated second follow its contact changes, which grow with the length) and L
    stays in contact (the steps are set by the stiffest mode, which saturates with the
    length). The cost per simulated second is steps/s x cost per step; the exponents
    d log / d log(gears) of each factor are printed, and the cost per step (a third row set)
    separates the implementation's scaling from the physics'."""
    sizes = (3, 10) if args.quick else (3, 10, 30, 100)
    t_sim = 0.005 if args.quick else 0.05
    print(f"\n(d) scaling: chains of {', '.join(map(str, sizes))} gears with 150 um backlash, "
          f"{t_sim:g} s each, in two families", flush=True)
    head = (f"  {'gears':>5s} {'dof':>4s} {'backend':>9s} {'s per sim. s':>13s} {'steps/s':>8s} "
            f"{'changes/s':>9s} {'evals/step':>10s} {'us/step':>8s} {'us/step/gear':>12s} "
            f"{'f_max Hz':>8s} {'steps/period':>12s} {'v0 end':>7s} {'max dev':>7s} "
            f"{'min|F|/mean':>11s}")
    out = {family: {} for family in chains.CHAIN_FAMILIES}
    f_max = {}
    from engine_model.analytic import modes
    with tempfile.TemporaryDirectory(prefix="engine-model-bench-") as tmp:
        folder = chains.model_tree(Path(tmp), ROOT / "torques" / "generic_t1.csv")
        for family, description in chains.CHAIN_FAMILIES.items():
            print(f"  family {description}\n{head}", flush=True)
            for n in sizes:
                model = chains.chain_model(folder, n, family, t_sim)
                if n not in f_max:      # the stiffest mode, all meshes engaged (either family)
                    f_max[n] = float(np.max(modes(model).frequencies_hz))
                warm_up(model)
                for backend in ("scipy", "compiled"):
                    repeat, budget = (args.repeat, 1.0) if backend == "compiled" else (1, 1.0)
                    r = chains.chain_row(model, n, t_sim, backend, repeat, f_max[n],
                                  0.0 if args.quick else budget)
                    out[family].setdefault(backend, {})[n] = r
                    print(f"  {n:5d} {2 * n:4d} {backend:>9s} {r['cost_per_s']:13.3f} "
                          f"{r['steps_per_s']:8.0f} {r['changes_per_s']:9.0f} "
                          f"{r['evals_per_step']:10.1f} "
                          f"{r['us_per_step']:8.1f} {r['us_per_step_per_gear']:12.2f} "
                          f"{f_max[n]:8.0f} {r['steps_per_period']:12.2f} "
                          f"{r['speed_end']:+7.1%} {r['speed_deviation']:7.1%} "
                          f"{r['min_force_ratio']:11.3f}", flush=True)
    loaded = [r for by_n in out["loaded"].values() for r in by_n.values()]
    changes = max(r["changes_per_s"] for r in loaded)
    print(f"  L check: at most {changes:.0f} contact changes/s in any run"
          f"{'' if changes == 0 else ' (NOT in contact throughout)'}; speeds within "
          f"{max(r['speed_deviation'] for r in loaded):.1%} of their start, "
          f"{max(abs(r['speed_end']) for r in loaded):.1%} at the end; the mesh force at "
          f"least {min(r['min_force_ratio'] for r in loaded):.2f} of its mean")
    print("  exponents d log(y) / d log(gears) [1 = linear]; cost per sim. s = steps/s x "
          "cost per step")
    labels = dict(cost_per_s="cost per sim. s", steps_per_s="steps/s",
                  us_per_step="cost per step", changes_per_s="changes/s")
    record = dict(t_sim=t_sim, sizes=list(sizes), stiffest_mode_hz={str(n): f for n, f in
                                                                      f_max.items()},
                  families={})
    verdicts = []
    for family, by_backend in out.items():
        fam = record["families"][family] = dict(description=chains.CHAIN_FAMILIES[family],
                                               rows={}, exponents={}, verdict={})
        for backend, by_n in by_backend.items():
            exps = chains.chain_exponents(by_n)
            spans = list(exps["cost_per_s"])
            print(f"  {family[0].upper()} {backend:<8s} {'':16s} "
                  + " ".join(f"{s:>8s}" for s in spans))
            for key, label in labels.items():
                print(f"  {'':11s}{label:>16s} "
                      + " ".join("       -" if exps[key][s] is None else f"{exps[key][s]:8.2f}"
                                 for s in spans))
            fam["rows"][backend] = {str(n): v for n, v in by_n.items()}
            fam["exponents"][backend] = exps
            fam["verdict"][backend] = chains.chain_verdict(exps)
            verdicts.append((f"{family[0].upper()} {backend}, cost per sim. s",
                             fam["verdict"][backend]))
            if family == "rattling":
                key = f"{backend}, cost per step (R normalised by its steps)"
                record.setdefault("rattling_per_step", {})[backend] = dict(
                    us_per_step={str(n): v["us_per_step"] for n, v in by_n.items()},
                    exponents=exps["us_per_step"],
                    verdict=chains.chain_verdict(exps, "us_per_step"))
                verdicts.append((f"R {key}", record["rattling_per_step"][backend]["verdict"]))
    print("  verdicts:")
    for label, verdict in verdicts:
        print(f"    {label}: {verdict}")
    results["d"] = record


# --- case e: sweep throughput ---------------------------------------------------------------
def _busy_times(trace: Path) -> dict:
    """Per worker pid: the summed wall time of its cases (end - start), from the sweep's
    ENGINE_MODEL_SWEEP_TRACE lines "start|end <case-id> <pid> <attempt> <time>"."""
    busy: dict = {}
    for line in trace.read_text().splitlines():
        kind, _, pid, _, stamp = line.split()[:5]
        busy[pid] = busy.get(pid, 0.0) + (float(stamp) if kind == "end" else -float(stamp))
    return busy


def case_e(args, results):
    """Sweeps with 1 and 2 workers: short idler cases (the sweep's own per-case work counts)
    and, when the model is there, study-like timing-train cases (3 speeds x 9 FIP phases,
    one settling and one measured cycle). Besides the wall times, the trace of each sweep
    gives the time its workers spent inside cases: their sum grows when two cases run at
    once if the machine's cores slow each other down (shared caches and memory bandwidth),
    which bounds the efficiency whatever the sweep does; the rest of the loss is the sweep's
    own (starting workers, idle tails)."""
    from engine_model.sweep import TRACE_ENV, sweep
    print("\n(e) sweep throughput with 1 and 2 workers, compiled backend", flush=True)
    grids = [("idler, 0.2 s per case", URDF / "idler_6dof.urdf",
              dict(phases={"T1": [float(p) for p in np.arange(0, 360, 360 / (4 if args.quick
                                                                              else 24))]},
                   t_end=0.05 if args.quick else 0.2))]
    train = URDF / "timing_train_i6.urdf"
    if train.is_file() and not args.quick:
        grids.append(("timing train, study-like cases", train,
                      dict(speeds=[800.0, 1400.0, 2000.0],
                           phases={"fip": [float(p) for p in range(0, 97, 12)]},
                           cycles=1, settle=1)))
    out = {}
    with tempfile.TemporaryDirectory(prefix="engine-model-sweep-") as tmp:
        # imports, the forkserver, the first HDF5 write: not timed
        sweep(URDF / "idler_6dof.urdf", phases={"T1": [0.0]}, t_end=0.01,
              out=Path(tmp) / "out", workers=1, progress=False, solver={"backend": "compiled"})
    saved = os.environ.get(TRACE_ENV)
    try:
        for title, path, grid in grids:
            n = len(next(iter(grid["phases"].values()))) * len(grid.get("speeds", [None]))
            walls, busy = {}, {}
            for workers in (1, 2):
                with tempfile.TemporaryDirectory(prefix="engine-model-sweep-") as tmp:
                    trace = Path(tmp) / "trace"
                    os.environ[TRACE_ENV] = str(trace)
                    t0 = time.perf_counter()
                    sweep(path, out=Path(tmp) / "out", workers=workers, progress=False,
                          solver={"backend": "compiled"}, **grid)
                    walls[workers] = time.perf_counter() - t0
                    busy[workers] = sum(_busy_times(trace).values())
                print(f"  {title}, {n} cases, {workers} worker{'s' if workers > 1 else ' '}: "
                      f"wall {walls[workers]:7.2f} s, {n / walls[workers]:6.2f} cases/s, "
                      f"time inside cases {busy[workers]:7.2f} s", flush=True)
            efficiency = walls[1] / walls[2] / 2
            ceiling = busy[1] / busy[2]           # the cores' own slow-down when both work
            own = efficiency / ceiling
            print(f"  {title}: parallel efficiency 1 -> 2 workers {100 * efficiency:.0f} % = "
                  f"{100 * ceiling:.0f} % (each case's time alone / with two running: the "
                  f"machine) x {100 * own:.0f} % (the sweep's own: start-up, idle tails)")
            out[title] = dict(cases=n, wall_1=walls[1], wall_2=walls[2], busy_1=busy[1],
                              busy_2=busy[2], efficiency=efficiency, machine=ceiling,
                              sweep_own=own)
    finally:
        if saved is None:
            os.environ.pop(TRACE_ENV, None)
        else:
            os.environ[TRACE_ENV] = saved
    print("  (each sweep's time includes starting its workers; workers compute each case's "
          "rattle metrics, the driver stores the files)")
    results["e"] = out


# --- memory, compile time, floor -----------------------------------------------------------
CHILD_RUN = """
import json, resource, sys, time
sys.path.insert(0, {root!r})
import engine_model as em
backend, output_rate, urdf, t_end = {backend!r}, {rate!r}, {urdf!r}, {t_end!r}
if backend == "compiled":
    from engine_model.compiled import integrate_compiled
model = em.load_model(urdf, speed_rpm={rpm!r})
if backend == "compiled":
    em.simulate(model, 1e-4, backend="compiled")        # the cache load
def peak_kb():     # VmHWM: ru_maxrss of a child would include its parent's peak at fork
    for line in open("/proc/self/status"):
        if line.startswith("VmHWM:"):
            return int(line.split()[1])
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
base = peak_kb()
if t_end:
    run = em.simulate(model, t_end, backend=backend, output_rate=output_rate)
    samples = len(run.t)
else:
    samples = 0
peak = peak_kb()
print(json.dumps(dict(base_mb=base / 1024, peak_mb=peak / 1024, samples=samples)))
"""


def child(code: str, env: dict | None = None) -> dict:
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                            env={**os.environ, **(env or {})}, cwd=ROOT)
    if result.returncode:
        raise RuntimeError(result.stderr[-2000:])
    return json.loads(result.stdout.strip().splitlines()[-1])


def case_memory(args, results):
    print("\n(memory) peak RSS (VmHWM) of a child process running one case", flush=True)
    out = {}
    cases = [("idler 0.2 s", "idler_6dof.urdf", 0.2, None, backend, rate)
             for backend in ("scipy", "compiled") for rate in (None, 1000.0)]
    if (URDF / "timing_train_i6.urdf").is_file() and not args.quick:
        cases += [("train 1 cycle", "timing_train_i6.urdf", 0.1, 1200, "compiled", rate)
                  for rate in (None, 1000.0)]
    for title, urdf, t_end, rpm, backend, rate in cases:
        r = child(CHILD_RUN.format(root=str(ROOT), backend=backend, rate=rate,
                                   urdf=str(URDF / urdf), t_end=t_end, rpm=rpm))
        label = f"{title}, {backend}, output_rate {rate if rate else 'every step'}"
        print(f"  {label:<46s} peak {r['peak_mb']:6.1f} MB, before the run "
              f"{r['base_mb']:6.1f} MB, the run {r['peak_mb'] - r['base_mb']:5.1f} MB "
              f"({r['samples']} samples)", flush=True)
        out[label] = r
    print("  (before the run: Python, numpy, scipy, pinocchio and, for the compiled backend, "
          "numba/LLVM with the cached code loaded)")
    results["memory"] = out


CHILD_COMPILE = """
import json, sys, time
t0 = time.perf_counter()
sys.path.insert(0, {root!r})
import engine_model as em
from engine_model.compiled import integrate_compiled
from engine_model.integrate import SolverSettings
from engine_model.system import build_system
sys_ = build_system(em.load_model({urdf!r}))
t1 = time.perf_counter()
integrate_compiled(sys_, 0.0, 1e-3, SolverSettings())
t2 = time.perf_counter()
integrate_compiled(sys_, 0.0, 1e-3, SolverSettings())
t3 = time.perf_counter()
print(json.dumps(dict(imports=t1 - t0, first=t2 - t1, warm=t3 - t2)))
"""


def case_compile(args, results):
    print("\n(compile) the compiled backend's start-up in a fresh process", flush=True)
    code = CHILD_COMPILE.format(root=str(ROOT), urdf=str(URDF / "idler_6dof.urdf"))
    out = {}
    if not args.quick:
        with tempfile.TemporaryDirectory(prefix="engine-model-numba-") as cache:
            cold = child(code, env=dict(NUMBA_CACHE_DIR=cache))
            warm = child(code, env=dict(NUMBA_CACHE_DIR=cache))
        print(f"  first run on a machine (empty cache): first call {cold['first']:.1f} s "
              f"(compilation), then {cold['warm'] * 1e3:.1f} ms")
        print(f"  second process (cache on disk):       first call {warm['first']:.2f} s "
              f"(cache load), then {warm['warm'] * 1e3:.1f} ms")
        out.update(compile_s=cold["first"], cache_load_s=warm["first"])
    else:
        warm = child(code)
        print(f"  this checkout's cache: first call {warm['first']:.2f} s (cache load, or "
              f"compilation if the cache is cold), then {warm['warm'] * 1e3:.1f} ms")
        out.update(first_call_s=warm["first"])
    results["compile"] = out


def floor_row(name: str, t_end: float, rpm, per_period: float, repeat: int) -> dict:
    """One model against its floors, with the loop's work tally and the share of its time
    that the right-hand sides take (evaluations x the cost of one)."""
    model = em.load_model(URDF / f"{name}.urdf", speed_rpm=rpm)
    t_rhs = benchmarks.rhs_cost(build_system(model))
    warm_up(model)
    runs = [em.simulate(model, t_end, backend="compiled") for _ in range(max(1, repeat))]
    run = min(runs, key=lambda r: r.stats["wall_time"])
    s = run.stats
    kernel, changes = s["wall_time"], s["contact_changes"]
    fl = benchmarks.floor(model, t_end, per_period, t_rhs, changes)
    work = dict(s.as_dict().get("work", {}))
    rhs_share = s["nfev"] * t_rhs / kernel
    print(f"  {name}: stiffest mode {fl['f_max_hz']:.0f} Hz -> {fl['steps']:.0f} steps in "
          f"{t_end:g} s x 12 evaluations x {t_rhs * 1e6:.2f} us = {fl['seconds'] * 1e3:.1f} ms;"
          f" measured {kernel * 1e3:.1f} ms ({s['nsteps']} steps, {s['nfev']} evaluations, "
          f"{changes} changes): {kernel / fl['seconds']:.1f} x the floor", flush=True)
    print(f"    with what each contact change requires (+17 evaluations): "
          f"{fl['seconds_with_changes'] * 1e3:.1f} ms, measured / that "
          f"{kernel / fl['seconds_with_changes']:.2f}")
    print(f"    time in right-hand sides {100 * rhs_share:.0f} % (evaluations x "
          f"{t_rhs * 1e6:.2f} us), the rest (stepping arithmetic, guard checks, event "
          f"search, recording) {100 * (1 - rhs_share):.0f} %")
    if work:
        print("    work: " + ", ".join(f"{k.replace('_', ' ')} {v}" for k, v in work.items()))
    return dict(**fl, rhs_us=t_rhs * 1e6, measured_s=kernel, nsteps=s["nsteps"],
                nfev=s["nfev"], changes=changes, rhs_share=rhs_share, work=work)


def case_floor(args, results):
    print("\n(floor) steps the stiffest mesh mode requires x the cost of one compiled "
          "right-hand side", flush=True)
    per_period = benchmarks.steps_per_period(em.load_model(URDF / "gear_pair_linear.urdf"))
    print(f"  DOP853 at rtol 1e-6 on the linear pair (no contact changes): "
          f"{per_period:.2f} steps per period of its stiffest mode")
    out = {}
    for name, t_end, rpm in (("idler_6dof", 0.2, None), ("timing_train_i6", 0.1, 1200)):
        if (URDF / f"{name}.urdf").is_file():
            out[name] = floor_row(name, t_end, rpm, per_period, args.repeat)
    results["floor"] = dict(steps_per_period=per_period, models=out)


def case_study(args, results):
    path = URDF / "timing_train_i6.urdf"
    print("\n(study) the FIP phasing study on the timing train: 15 speeds x 9 phases, one "
          "settling and one measured cycle, compiled backend, 2 workers", flush=True)
    if not path.is_file():
        print("  skipped: the model urdf/timing_train_i6.urdf is missing")
        return
    try:
        from engine_model.study import fip_phasing
    except ImportError:
        print("  skipped: engine_model.study is not importable")
        return
    speeds = list(range(600, 2001, 100))
    phases = list(range(0, 97, 12))
    with tempfile.TemporaryDirectory(prefix="engine-model-study-") as tmp:
        t0 = time.perf_counter()
        fip_phasing(path, speeds, phases, out=Path(tmp) / "study", cycles=1, settle=1,
                    workers=2, solver={"backend": "compiled"}, progress=False)
        wall = time.perf_counter() - t0
    print(f"  {len(speeds) * len(phases)} cases in {wall:.1f} s wall "
          f"({wall / len(speeds) / len(phases):.2f} s per case; target: 120 s)")
    results["study"] = dict(cases=len(speeds) * len(phases), wall=wall)


def case_agree(args, results):
    """The compiled path against the scipy path at matched tolerances, beside the scipy
    path against itself when its right-hand side is summed in another order (its batch
    path: the same formulas): how far round-off alone moves an answer."""
    import engine_model.integrate as scipy_path
    from engine_model.compiled import integrate_compiled
    from engine_model.integrate import SolverSettings
    from engine_model.rhs import RightHandSide

    class BatchOnly(RightHandSide):
        def __init__(self, *a, **k):
            super().__init__(*a, **k)
            self._general = True

    def final_speed_error(sys_, a, b):
        nv = sys_.nv
        va = sys_.omega_nominal + a.x[-1, nv:2 * nv]
        vb = sys_.omega_nominal + b.x[-1, nv:2 * nv]
        return speed_error(vb, va)

    print("\n(agree) final joint speeds: compiled vs scipy, and scipy vs scipy with its "
          "right-hand side summed in another order", flush=True)
    print(f"  {'model':<22s} {'t_end':>6s} {'rtol':>6s} {'changes':>8s} "
          f"{'compiled-scipy':>15s} {'scipy-scipy':>12s}")
    cases = [("gear_pair_backlash", 0.1), ("idler_6dof", 0.2), ("kahraman_singh_pair", 0.05)]
    if (URDF / "timing_train_i6.urdf").is_file():
        cases.append(("timing_train_i6", 0.004))
    out = {}
    for name, t_end in cases[:2] if args.quick else cases:
        model = em.load_model(URDF / f"{name}.urdf",
                              speed_rpm=1200 if name == "timing_train_i6" else None)
        sys_ = build_system(model)
        for rtol in (1e-6, 1e-10):
            st = SolverSettings(rtol=rtol)
            a = integrate(sys_, 0.0, t_end, st)
            b = integrate_compiled(sys_, 0.0, t_end, st)
            plain = scipy_path.RightHandSide
            scipy_path.RightHandSide = BatchOnly
            try:
                c = integrate(sys_, 0.0, t_end, st)
            finally:
                scipy_path.RightHandSide = plain
            e_cs, e_ss = final_speed_error(sys_, a, b), final_speed_error(sys_, a, c)
            same = "" if a.stats["contact_changes"] == b.stats["contact_changes"] else " (!)"
            print(f"  {name:<22s} {t_end:6g} {rtol:6.0e} {a.stats['contact_changes']:8d} "
                  f"{e_cs:15.1e} {e_ss:12.1e}{same}", flush=True)
            out[f"{name}@{rtol:g}"] = dict(compiled_vs_scipy=e_cs, scipy_vs_scipy=e_ss,
                                           changes=a.stats["contact_changes"],
                                           changes_compiled=b.stats["contact_changes"])
    results["agree"] = out


# --- issue 18: every target as a ratio to P, measured in this run --------------------------
STUDY_SPEEDS = list(range(600, 2001, 100))
STUDY_PHASES = list(range(0, 97, 12))


def peer_p(args, results, fresh: bool = False) -> float | None:
    """P (s): the peer on the 6-DoF idler, 0.2 s, best of --repeat. Measured once per run,
    or again with ``fresh`` (right beside what it is compared with: on a shared machine the
    load drifts over minutes); every measurement is kept in results["P_all"]."""
    if "P" not in results or fresh:
        peer = benchmarks.peer_idler(PEER_DIR, ROOT / "torques" / "generic_t1.csv",
                                     repeat=args.repeat)
        if peer is None:
            print(f"  peer {PEER_DIR / 'thesis_method.py'} not found: no P, no ratios")
            results["P"] = None
            return None
        results["P"] = peer.wall
        results.setdefault("P_all", []).append(peer.wall)
        print(f"  P = {peer.wall:.3f} s (the peer on the idler, 0.2 s, best of "
              f"{args.repeat}; {peer.steps} steps, {peer.restarts} restarts)", flush=True)
    return results["P"]


def case_profile(args, results):
    """Where one study case's time goes, stage by stage, in units of P."""
    print("\n(profile) one study case of the timing train at 1200 rpm, stage by stage "
          "(best of --repeat each), in units of P", flush=True)
    P = peer_p(args, results)
    path = URDF / "timing_train_i6.urdf"
    out = {}
    for cycles in ((1,) if args.quick else (1, 8)):
        prof = benchmarks.case_profile(path, 1200, cycles=cycles, settle=1, repeat=args.repeat)
        sec = prof["seconds"]
        total = sum(sec.values())
        print(f"  1 + {cycles} cycles ({prof['samples']} samples kept, case file "
              f"{prof['file_bytes'] / 1e6:.1f} MB, {prof['stats']['contact_changes']} "
              f"contact changes): {total:.3f} s = {total / P:.3f} P" if P else "")
        for stage, value in sec.items():
            print(f"    {stage:<14s} {value:8.4f} s  {100 * value / total:5.1f} %"
                  + (f"  {value / P:.4f} P" if P else ""))
        work = prof["work"]
        steps = prof["stats"]["nsteps"]
        if work and steps:
            print("    per step: " + ", ".join(f"{k.replace('_', ' ')} {v / steps:.2f}"
                                               for k, v in work.items()))
        prof.pop("sys")
        out[f"1+{cycles}"] = prof
    results["profile"] = out


def case_targets(args, results):
    """Issue 18's targets, each as a ratio to P measured in this run."""
    print("\n(targets) issue 18, ratios to P measured in this run", flush=True)
    if benchmarks.peer_module(PEER_DIR) is None:
        print(f"  peer {PEER_DIR / 'thesis_method.py'} not found: no P, no ratios")
        return
    rows = []
    # the idler, 0.2 s, default settings: >= 400 x the peer, within 1e-6 of the reference;
    # the peer and the project alternate, best of --repeat each
    model = em.load_model(URDF / "idler_6dof.urdf")
    ref = em.simulate(model, benchmarks.IDLER_T_END, rtol=1e-10 if args.quick else 1e-11,
                      backend="scipy")
    warm_up(model)
    wall, P_idler = np.inf, np.inf
    for _ in range(max(1, args.repeat)):
        P_idler = min(P_idler, benchmarks.peer_idler(
            PEER_DIR, ROOT / "torques" / "generic_t1.csv", repeat=1).wall)
        w, r = best_of(1, em.simulate, model, benchmarks.IDLER_T_END)
        if w < wall:
            wall, run = w, r
    print(f"  idler: peer {P_idler:.3f} s, project {wall * 1e3:.2f} ms (alternating, best of "
          f"{args.repeat} each)", flush=True)
    P = P_idler
    err = speed_error(final_speeds(run, benchmarks.IDLER_JOINTS),
                      final_speeds(ref, benchmarks.IDLER_JOINTS))
    rows.append(("idler 0.2 s, default settings: P / wall", P / wall, ">= 400",
                 P / wall >= 400 and err <= 1e-6, f"error {err:.1e} (<= 1e-6)"))
    # one train cycle at 1200 rpm against its floor
    per_period = benchmarks.steps_per_period(em.load_model(URDF / "gear_pair_linear.urdf"))
    fl = floor_row("timing_train_i6", 0.1, 1200, per_period, args.repeat)
    ratio = fl["measured_s"] / fl["seconds"]
    rows.append(("train cycle 1200 rpm / floor", ratio, "<= 1.5", ratio <= 1.5,
                 f"/ the floor with its contact changes "
                 f"{fl['measured_s'] / fl['seconds_with_changes']:.2f}"))
    # the full study
    speeds = STUDY_SPEEDS[::args.study_every or (7 if args.quick else 1)]
    n_full = len(STUDY_SPEEDS) * len(STUDY_PHASES)
    n = len(speeds) * len(STUDY_PHASES)
    repeat = args.study_repeat
    walls = {}
    for cycles, bound in ((1, 8.0), (8, 30.0)):
        if args.quick and cycles > 1:
            continue
        P_before = peer_p(args, results, fresh=True)
        wall = benchmarks.study_wall(URDF / "timing_train_i6.urdf", speeds, STUDY_PHASES,
                                     cycles, repeat=repeat)
        P_after = peer_p(args, results, fresh=True)
        P = (P_before + P_after) / 2               # the load drifts while a study runs
        walls[cycles] = wall
        value = wall / P * n_full / n
        label = (f"study 1 + {cycles} cycles, {n} cases, 2 workers: wall / P"
                 + (f" (x {n_full}/{n}: an estimate)" if n != n_full else ""))
        rows.append((label, value, f"<= {bound:g}", value <= bound,
                     f"{wall:.1f} s, best of {repeat}; P {P_before:.2f} s before, "
                     f"{P_after:.2f} s after"))
        print(f"  {label}: {value:.2f}", flush=True)
    if not args.quick:
        # the efficiency where it counts: the study's own sweep (135 cases, its workers'
        # start paid once), 1 worker against 2 (the study adds its ranking and charts after
        # it, about 2 s of the driver's serial work, which is not the sweep's)
        sweep_1, sweep_2 = (benchmarks.sweep_wall(URDF / "timing_train_i6.urdf", speeds,
                                                  STUDY_PHASES, 1, workers=w, repeat=repeat)
                            for w in (1, 2))
        eff = sweep_1 / sweep_2 / 2
        rows.append((f"sweep efficiency 1 -> 2 workers, the study's sweep ({n} cases)",
                     100 * eff, ">= 90 %", eff >= 0.9,
                     f"{sweep_1:.1f} s with 1 worker, {sweep_2:.1f} s with 2"))
        case_e(args, results)
        eff = results["e"].get("timing train, study-like cases")
        if eff:
            rows.append(("sweep efficiency 1 -> 2 workers, 27 train cases", 100 * eff["efficiency"],
                         ">= 90 %", eff["efficiency"] >= 0.9,
                         f"the machine's {100 * eff['machine']:.0f} % x the sweep's own "
                         f"{100 * eff['sweep_own']:.0f} % (start-up included)"))
        case_memory(args, results)
        for label, r in results["memory"].items():
            if label.startswith("train"):
                mb = r["peak_mb"] - r["base_mb"]
                rows.append((f"memory, {label}", mb, "<= 100 MB", mb <= 100, ""))
    print(f"\n  {'target':<66s} {'value':>9s} {'bound':>9s}  met")
    for label, value, bound, met, note in rows:
        print(f"  {label:<66s} {value:9.2f} {bound:>9s}  {'yes' if met else 'NO '}  {note}")
    results["targets"] = [dict(target=r[0], value=r[1], bound=r[2], met=bool(r[3]), note=r[4])
                          for r in rows]


CASES = dict(a=case_a, b=case_b, c=case_c, d=case_d, e=case_e, memory=case_memory,
             compile=case_compile, floor=case_floor, study=case_study, agree=case_agree,
             profile=case_profile, targets=case_targets)
QUICK = ("a", "b", "compile")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="a small subset, fast")
    parser.add_argument("--cases", help=f"comma-separated subset of {','.join(CASES)}")
    parser.add_argument("--repeat", type=int, default=3,
                        help="runs per timing of the compiled backend (best is kept)")
    parser.add_argument("--peer-repeat", type=int, default=1, help="runs per peer timing")
    parser.add_argument("--study-every", type=int, default=0,
                        help="targets: every n-th of the study's 15 speeds (default all; 7 with "
                             "--quick), the wall scaled to the full study")
    parser.add_argument("--study-repeat", type=int, default=1,
                        help="runs per whole-study timing in targets (best is kept)")
    parser.add_argument("--json", help="also write the numbers to this file")
    args = parser.parse_args(argv)
    names = args.cases.split(",") if args.cases else (QUICK if args.quick else tuple(CASES))
    unknown = [n for n in names if n not in CASES]
    if unknown:
        parser.error(f"unknown case(s) {', '.join(unknown)}; choose from {', '.join(CASES)}")
    if args.quick:
        args.repeat = min(args.repeat, 2)
    info = machine()
    print(f"engine_model {em.__version__} benchmarks ({'quick' if args.quick else 'full'}): "
          f"{info['nproc']} CPUs, {info['cpu']}; Python {info['python']}, numpy "
          f"{info['numpy']}, scipy {info['scipy']}, numba {info['numba']}; BLAS threads "
          f"{info['blas_threads']}; load average {info['load_average']}")
    print(f"command: python tools/bench.py {' '.join(argv if argv is not None else sys.argv[1:])}")
    results = dict(machine=info)
    for name in names:
        CASES[name](args, results)
    results["machine"]["load_average_end"] = " ".join(f"{x:.2f}" for x in os.getloadavg())
    print(f"\nload average at the end: {results['machine']['load_average_end']}")
    if args.json:
        Path(args.json).write_text(json.dumps(results, indent=2, default=float))
    return 0


if __name__ == "__main__":
    sys.exit(main())
