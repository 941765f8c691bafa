"""The measurements behind tools/bench.py's speed targets (issue 18), as ratios to P.

P is the wall time of the thesis-method peer (``thesis_method.py`` in the shared baseline
folder, imported from there, never copied) on the 6-DoF idler for 0.2 s with its defaults
(RK45, rtol 1e-9), measured in the same process as what it is compared with: seconds do not
carry from one machine (or one load of a shared machine) to the next, ratios do.

What is here: the peer's time (`peer_idler`), one case's cost split by stage
(`case_profile`: model load, system, pack, integration with its work tally, window trim and
output assembly, rattle metrics, HDF5 writing), the cost of one compiled right-hand side and
the floor it implies (`rhs_cost`, `floor`), and the wall time of a whole study (`study_wall`).
"""
from __future__ import annotations

import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

IDLER_JOINTS = ("gear1_rot", "idler_rot", "gear3_rot")
IDLER_T_END = 0.2          # s, the P case


def best_of(repeat: int, fn, *args, **kwargs):
    """(best wall time in s, the result of that run) of ``repeat`` calls."""
    best, result = np.inf, None
    for _ in range(max(1, repeat)):
        t0 = time.perf_counter()
        value = fn(*args, **kwargs)
        wall = time.perf_counter() - t0
        if wall < best:
            best, result = wall, value
    return best, result


def speed_error(v, v_ref) -> float:
    """Largest relative difference of final joint speeds, |dv| / max(|v_ref|, 1 rad/s)."""
    v, v_ref = np.asarray(v, float), np.asarray(v_ref, float)
    return float(np.max(np.abs(v - v_ref) / np.maximum(np.abs(v_ref), 1.0)))


def peer_module(peer_dir: Path):
    """The peer's module, imported from its own folder (None when it is absent)."""
    if not (Path(peer_dir) / "thesis_method.py").is_file():
        return None
    if str(peer_dir) not in sys.path:
        sys.path.insert(0, str(peer_dir))
    import thesis_method
    return thesis_method


@dataclass(frozen=True)
class PeerTime:
    wall: float                 # s, best of the repeats: P
    speeds: np.ndarray          # final speeds of IDLER_JOINTS (rad/s)
    steps: int
    restarts: int


def peer_idler(peer_dir: Path, torque_csv: Path, repeat: int = 3,
               t_end: float = IDLER_T_END) -> PeerTime | None:
    """P: the peer on the 6-DoF idler with its default load and settings."""
    peer = peer_module(peer_dir)
    if peer is None:
        return None
    data = np.loadtxt(torque_csv, delimiter=",", skiprows=1)
    gears, meshes, torques = peer.idler_6dof(peer.periodic_table(data[:, 0], data[:, 1]))
    wall, (t, x, restarts) = best_of(repeat, peer.simulate_chain, gears, meshes, torques,
                                     t_end)
    return PeerTime(wall, np.asarray(x[-1, 3::4], float), len(t), int(restarts))


def final_speeds(run, joints) -> np.ndarray:
    return np.array([run.v(j)[-1] for j in joints])


def rhs_cost(sys_, evaluations: int = 20000, repeat: int = 5) -> float:
    """Seconds per compiled right-hand side of ``sys_``, called as the loop calls it
    (borrowed views; all contacts on the drive flank)."""
    from ..compiled.pack import pack
    F, I = pack(sys_)
    state = np.ones(sys_.nmesh, np.int8)
    x = np.ascontiguousarray(sys_.initial_state(), dtype=np.float64)
    kernel = _many_rhs()
    kernel(F, I, state, x, 10)
    wall, _ = best_of(repeat, kernel, F, I, state, x, evaluations)
    return wall / evaluations


_MANY_RHS = []


def _many_rhs():
    """The compiled loop of right-hand sides (compiled on first use, not on import)."""
    if not _MANY_RHS:
        from numba import njit

        from ..compiled import kernels

        @njit
        def many_rhs(F_in, I_in, state_in, x_in, n):
            w_in = kernels.work_array(I_in)
            out_in = np.zeros_like(x_in)
            F, I, w = kernels.borrowed(F_in), kernels.borrowed(I_in), kernels.borrowed(w_in)
            state, x, out = (kernels.borrowed(state_in), kernels.borrowed(x_in),
                             kernels.borrowed(out_in))
            for i in range(n):
                kernels.rhs(F, I, state, 1e-9 * i, x, out, w)
            return kernels.touch((w_in, out_in)) + out_in[0]
        _MANY_RHS.append(many_rhs)
    return _MANY_RHS[0]


def steps_per_period(linear_model, t_end: float = 0.05) -> float:
    """DOP853's steps per period of the stiffest mode on a model without contact changes
    (its step there is set by stability, not accuracy)."""
    from ..analytic import modes
    from ..simulate import simulate
    f = float(np.max(modes(linear_model).frequencies_hz))
    run = simulate(linear_model, t_end, backend="compiled")
    return run.stats["nsteps"] / t_end / f


def floor(model, t_end: float, per_period: float, t_rhs: float, changes: int = 0) -> dict:
    """The floor of docs/performance.md: the steps the stiffest mode requires x 12
    evaluations x one right-hand side (``seconds``); and with ``changes`` contact changes
    the floor under the one-time-axis contract (``seconds_with_changes``): each change also
    ends a step (12 more evaluations), needs that step's dense output (3) and the two
    evaluations at the located instant (before and after the change)."""
    from ..analytic import modes
    f_max = float(np.max(modes(model).frequencies_hz))
    steps = f_max * per_period * t_end
    evaluations = 12 * steps
    with_changes = evaluations + changes * (12 + 3 + 2)
    return dict(f_max_hz=f_max, steps=steps, evaluations=evaluations,
                seconds=evaluations * t_rhs, evaluations_with_changes=with_changes,
                seconds_with_changes=with_changes * t_rhs)


def case_profile(path, speed_rpm: float, cycles: int = 1, settle: int = 1,
                 repeat: int = 3, load: str | None = "fip", metrics: bool = True,
                 keep: str = "decimated") -> dict:
    """One study-like case, stage by stage, best of ``repeat`` per stage (s), with the
    integrator's work tally (stats["work"]) and the case file's size (bytes; ``keep`` as a
    sweep's case file keeps its samples)."""
    from ..compiled import integrate_compiled
    from ..integrate import SolverSettings
    from ..loader import load_model
    from ..results import save_run
    from ..run_assembly import assemble_run, trim
    from ..sweep.worker import case_metrics
    from ..system import build_system

    def loaded():
        model = load_model(path, speed_rpm=speed_rpm)
        if load:
            model.load(load)
        return model
    out = {}
    out["load_model"], model = best_of(repeat, loaded)
    out["build_system"], sys_ = best_of(repeat, build_system, model)
    from ..compiled.pack import pack
    out["pack"], _ = best_of(repeat, pack, sys_)
    period = 2 * 2 * np.pi / abs(model.drives[0].speed) if model.drives else 0.1
    t_end = (cycles + settle) * period
    window = (settle * period, t_end)
    integrate_compiled(sys_, 0.0, 1e-5, SolverSettings())        # the cache load
    out["integrate"], traj = best_of(repeat, integrate_compiled, sys_, 0.0, t_end,
                                     SolverSettings())
    out["trim_assemble"], run = best_of(repeat, lambda: assemble_run(     # as a worker:
        model, sys_, trim(traj, window[0]), keep))    # energies, loads at the kept rows
    run.meta["window"] = list(window)
    if metrics:
        from ..rattle import ARCT_DEFAULT, F_MIN_DEFAULT, V_MIN_DEFAULT
        settings = dict(arct=ARCT_DEFAULT, v_min=V_MIN_DEFAULT, f_min=F_MIN_DEFAULT)
        out["metrics"], (table, _) = best_of(repeat, case_metrics, run, settings, window,
                                             cycles, with_table=True)
    else:
        table = None
    with tempfile.TemporaryDirectory(prefix="engine-model-bench-") as tmp:
        target = Path(tmp) / "case.h5"     # as a sweep's case file: decimated, impact table
        out["write_hdf5"], _ = best_of(repeat, save_run, run, target, keep=keep,
                                       impacts=table)
        size = target.stat().st_size
    return dict(seconds=out, t_end=t_end, samples=len(run.t), file_bytes=size,
                stats={k: traj.stats[k] for k in ("nsteps", "nfev", "segments",
                                                  "contact_changes")},
                work=dict(traj.stats.get("work", {})), sys=sys_)


def sweep_wall(path, speeds, phases, cycles: int, settle: int = 1, workers: int = 2,
               repeat: int = 1, load: str = "fip") -> float:
    """Best wall time (s) of the FIP phasing study's sweep alone (sweep(): its cases, case
    files and summary; not the study's ranking and charts), each run into a fresh folder."""
    from ..sweep import sweep

    def once():
        with tempfile.TemporaryDirectory(prefix="engine-model-sweep-") as tmp:
            sweep(path, phases={load: [float(p) for p in phases]},
                  speeds=[float(s) for s in speeds], cycles=cycles, settle=settle,
                  out=Path(tmp) / "sweep", workers=workers, solver={"backend": "compiled"},
                  progress=False)
    wall, _ = best_of(repeat, once)
    return wall


def study_wall(path, speeds, phases, cycles: int, settle: int = 1, workers: int = 2,
               repeat: int = 1) -> float:
    """Best wall time (s) of the FIP phasing study, each run into a fresh folder."""
    from ..study import fip_phasing

    def once():
        with tempfile.TemporaryDirectory(prefix="engine-model-study-") as tmp:
            fip_phasing(path, speeds, phases, out=Path(tmp) / "study", cycles=cycles,
                        settle=settle, workers=workers, solver={"backend": "compiled"},
                        progress=False)
    wall, _ = best_of(repeat, once)
    return wall
