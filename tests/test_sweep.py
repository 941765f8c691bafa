"""Sweeps (engine_model.sweep): grids, case ids, resuming after a killed driver, a killed
worker, failing and timed-out cases, local processes against a Dask cluster, speed sweeps
over engine cycles, and the plots."""
from __future__ import annotations

import hashlib
import math
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from click.testing import CliRunner

import engine_model as em
from engine_model.sweep import (FAIL_ENV, TRACE_ENV, SweepError, SweepWarning,
                                parse_phase_option, parse_values, plan_sweep, read_summary,
                                sweep)

from conftest import ROOT, URDF

IDLER = URDF / "idler_6dof.urdf"
PHASES = [0.0, 20.0, 40.0]
SHORT = dict(t_end=0.03, window=(0.005, 0.03))   # impacts of the start-up in the window
FULL = {"keep": "full"}     # case files with every sample: the tests compare them with runs


def impulse_columns(df):
    """The numeric metric columns (the per-cycle statistics are NaN with one cycle; the
    per-cycle values' text column is compared as text)."""
    return [c for c in df.columns if (c.startswith("impulse_") or c.startswith("impacts_"))
            and c != "impulse_total_cycles"]


def sha(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def trace_lines(path: Path) -> list[list[str]]:
    return [line.split() for line in path.read_text().splitlines()] if path.exists() else []


@pytest.fixture(scope="module")
def local_sweep(tmp_path_factory):
    """Three phases of the idler run in two local worker processes."""
    out = tmp_path_factory.mktemp("local") / "sweep"
    df = sweep(IDLER, phases={"T1": PHASES}, out=out, workers=2, solver=FULL, **SHORT)
    return out, df


# --- grid and ids ----------------------------------------------------------------------------
def test_grid_parsing():
    assert parse_values("0:340:20", "x") == [float(v) for v in range(0, 341, 20)]
    assert len(parse_values("0:96:12", "x")) == 9            # the thesis' 9 FIP phases
    assert parse_values("0:1:0.1", "x")[-1] == 1.0           # STOP reached despite round-off
    assert parse_values("0,12, 24", "x") == [0.0, 12.0, 24.0]
    assert parse_phase_option("T1=0:40:20") == ("T1", [0.0, 20.0, 40.0])
    for bad in ("0:10", "10:0:1", "0:10:0", "a,b", "nan"):
        with pytest.raises(SweepError):
            parse_values(bad, "--phase T1")
    with pytest.raises(SweepError, match="LOAD=START:STOP:STEP"):
        parse_phase_option("0:340:20")


def test_case_ids_name_what_determines_a_result():
    a = plan_sweep(IDLER, {"T1": PHASES}, t_end=0.03)
    b = plan_sweep(IDLER, {"T1": PHASES}, t_end=0.03, arct=1e-4, v_min=0.5)
    assert [c.case_id for c in a.cases] == [c.case_id for c in b.cases]   # metrics: not in id
    # the case files keep the window (default record="window"): its start is in the id;
    # keeping everything, another window is a metric setting only
    w = plan_sweep(IDLER, {"T1": PHASES}, t_end=0.03, window=(0, 0.01))
    assert not {x.case_id for x in w.cases} & {x.case_id for x in a.cases}
    full = [plan_sweep(IDLER, {"T1": PHASES}, t_end=0.03, window=win, solver={"record": "all"})
            for win in ((0, 0.01), (0.015, 0.03))]
    assert [c.case_id for c in full[0].cases] == [c.case_id for c in full[1].cases]
    assert len({c.case_id for c in a.cases}) == 3
    c = plan_sweep(IDLER, {"T1": PHASES}, t_end=0.03, solver={"rtol": 1e-7})
    d = plan_sweep(IDLER, {"T1": PHASES}, t_end=0.04)
    e = plan_sweep(IDLER, {"T1": PHASES}, t_end=0.03, solver={"rtol": 1e-6})   # the default
    assert not {x.case_id for x in c.cases} & {x.case_id for x in a.cases}
    assert not {x.case_id for x in d.cases} & {x.case_id for x in a.cases}
    assert [x.case_id for x in e.cases] == [x.case_id for x in a.cases]
    assert a.cases[0].window == (0.015, 0.03)                 # default: second half


def test_bad_sweeps_are_refused(tmp_path):
    with pytest.raises(em.NameLookupError, match="valid loads: T1, T3"):
        plan_sweep(IDLER, {"FIP": [0]}, t_end=0.1)
    with pytest.raises(SweepError, match="exactly one <em:drive>"):
        plan_sweep(IDLER, {"T1": [0]}, speeds=[1000], t_end=0.1)
    with pytest.raises(SweepError, match="cycles need a model with one <em:drive>"):
        plan_sweep(IDLER, {"T1": [0]}, cycles=2)
    with pytest.raises(SweepError, match="either t_end"):
        plan_sweep(IDLER, {"T1": [0]})
    with pytest.raises(SweepError, match="inside the run"):
        plan_sweep(IDLER, {"T1": [0]}, t_end=0.1, window=(0.05, 0.2))
    with pytest.raises(SweepError, match="unknown solver setting"):
        plan_sweep(IDLER, {"T1": [0]}, t_end=0.1, solver={"tol": 1})
    with pytest.raises(SweepError, match="differs from its file"):
        plan_sweep(em.load_model(IDLER).with_mesh("mesh1", backlash=1e-4), {"T1": [0]},
                   t_end=0.1)


# --- the name engine_model.sweep: the package and the call ------------------------------------

@pytest.mark.parametrize("code", [
    "import engine_model.sweep.worker as w; assert w.__name__ == 'engine_model.sweep.worker'",
    "import engine_model.sweep.driver as d; import engine_model as em; "
    "assert em.sweep.sweep is d.sweep and em.sweep.driver is d",
    "from engine_model.sweep import sweep; import engine_model.sweep.driver as d; "
    "assert sweep is d.sweep",
    "from engine_model import sweep; import engine_model as em; import sys; "
    "assert sweep is em.sweep is sys.modules['engine_model.sweep'] and callable(sweep)",
    # the call reaches driver.sweep: its own refusal of an unknown load, before any worker
    f"from engine_model import sweep, NameLookupError\n"
    f"try:\n    sweep({str(IDLER)!r}, phases={{'FIP': [0]}}, t_end=0.1, out='never')\n"
    f"except NameLookupError as e:\n    assert 'valid loads: T1, T3' in str(e), e\n"
    f"else:\n    raise AssertionError('no error')\n"
    f"import os; assert not os.path.exists('never')",
    "import inspect, pydoc, engine_model as em, engine_model.sweep.driver as d; "
    "assert inspect.signature(em.sweep) == inspect.signature(d.sweep); "
    "text = pydoc.render_doc(em.sweep, renderer=pydoc.plaintext); "
    "assert 'sweep(model, phases' in text and d.sweep.__doc__.splitlines()[0] in text",
])
def test_engine_model_sweep_is_the_package_and_calls_the_function(code, tmp_path):
    """Each form in a fresh interpreter (the failure was in the order of first imports:
    engine_model.sweep bound to the function made ``import a.b.c as x`` look for c on it)."""
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(
        [str(ROOT)] + [p for p in [os.environ.get("PYTHONPATH")] if p]))
    done = subprocess.run([sys.executable, "-c", code], env=env, cwd=tmp_path,
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr


# --- scheduling ------------------------------------------------------------------------------

def test_local_workers_get_a_queued_case_only_while_more_are_left_than_workers():
    """The driver's loop (give while backend.takes(pending)) on two workers whose pipes
    accept anything: each holds at most JOBS_PER_WORKER cases, and the last cases wait
    for an idle worker rather than in a busy one's queue."""
    from collections import deque
    from types import SimpleNamespace

    from engine_model.sweep.backends import JOBS_PER_WORKER, LocalBackend

    backend = object.__new__(LocalBackend)      # no processes: only the slots' queues
    backend.slots = [SimpleNamespace(jobs=deque(), conn=SimpleNamespace(send=lambda job: None))
                     for _ in range(2)]
    pending = list(range(6))

    def feed():
        while pending and backend.takes(len(pending)):
            backend.submit(pending.pop(0))
        return [len(s.jobs) for s in backend.slots]

    assert JOBS_PER_WORKER == 2                             # one running, one queued
    assert feed() == [2, 2] and len(pending) == 2           # full: none takes more
    backend.slots[0].jobs.popleft()                         # worker 0 finished a case
    assert feed() == [1, 2] and len(pending) == 2           # 2 left, 2 workers: no queueing
    backend.slots[0].jobs.popleft()                         # worker 0 idle
    assert feed() == [1, 2] and len(pending) == 1           # the idle one takes one case
    backend.slots[1].jobs.popleft()
    assert feed() == [1, 1] and len(pending) == 1           # the last waits for an idle one
    backend.slots[1].jobs.popleft()
    assert feed() == [1, 1] and not pending


# --- results ---------------------------------------------------------------------------------
def test_local_sweep_summary(local_sweep):
    out, df = local_sweep
    assert list(df["phase_T1"]) == PHASES and (df["status"] == "ok").all()
    assert df["case_id"].is_unique and len(list((out / "cases").glob("*.h5"))) == 3
    # each row is the impact impulse of its own case file, with the sweep's settings
    from engine_model.rattle import impact_impulse
    for _, row in df.iterrows():
        run = em.load_run(out / row["file"])
        expected = impact_impulse(run, window=(row["window_start"], row["window_end"]))
        assert row["impulse_total"] == expected["total"]
        assert row["impulse_mesh1"] == expected["mesh1"]
        assert row["impacts_mesh1"] == expected.counts["mesh1"]
        assert run.meta["model_sha256"] == em.load_model(IDLER).sha256
    assert df["impulse_total"].max() > 0
    saved = read_summary(out)
    pd.testing.assert_frame_equal(saved, df, check_like=False)
    meta = saved.attrs["engine_model.sweep"]
    assert meta["metrics"]["arct"] == 0.2e-3 and meta["metrics"]["v_min"] == 0.01
    assert meta["timing"]["window"] == [0.005, 0.03]
    csv = pd.read_csv(out / "summary.csv")
    np.testing.assert_array_equal(csv["impulse_total"].to_numpy(), df["impulse_total"].to_numpy())


def test_case_files_keep_the_window_and_the_same_impulses(local_sweep):
    """Case files drop the samples before the window (record="window"); the impact impulse
    over the window is the same as from a run that kept everything, bit for bit, and the
    energy balance still closes from the first kept sample on."""
    from engine_model.rattle import impact_impulse
    out, df = local_sweep
    row = df.loc[df["impulse_total"].idxmax()]
    kept = em.load_run(out / row["file"])
    model = em.load_model(IDLER).with_load_phase("T1", row["phase_T1"])
    full = em.simulate(model, SHORT["t_end"], backend=row_backend(out))
    t0 = SHORT["window"][0]
    assert kept.t[0] <= t0 < kept.t[1] and full.t[0] == 0.0
    np.testing.assert_array_equal(kept.t, full.t[full.t >= kept.t[0]])
    a = impact_impulse(kept, window=SHORT["window"])
    b = impact_impulse(full, window=SHORT["window"])
    assert a.values == b.values and a.counts == b.counts and b["total"] > 0
    scale = np.max(np.abs(full.work_in))
    assert np.max(np.abs(kept.energy_balance_error())) < 1e-6 * scale


def row_backend(out: Path) -> str:
    return read_summary(out).attrs["engine_model.sweep"]["solver"]["backend"]


def test_resuming_with_other_metric_settings_recomputes_them_from_the_files(local_sweep,
                                                                          tmp_path):
    """Stored metrics are reused only with the settings that made them: a resumed sweep with
    another ARCT and v_min re-rates the stored runs (no new simulation) exactly as
    impact_impulse does."""
    import shutil
    from engine_model.rattle import impact_impulse
    src, first = local_sweep
    out = tmp_path / "copy"
    shutil.copytree(src, out)
    before = {p.name: sha(p) for p in (out / "cases").glob("*.h5")}
    df = sweep(IDLER, phases={"T1": PHASES}, out=out, workers=1, arct=1e-4, v_min=0.05,
               solver=FULL, **SHORT)
    assert {p.name: sha(p) for p in (out / "cases").glob("*.h5")} == before   # no re-run
    assert list(df["case_id"]) == list(first["case_id"])
    for _, row in df.iterrows():
        run = em.load_run(out / row["file"])
        expected = impact_impulse(run, arct=1e-4, v_min=0.05,
                                  window=(row["window_start"], row["window_end"]))
        assert row["impulse_total"] == expected["total"]
        assert row["impacts_mesh1"] == expected.counts["mesh1"]
    assert not np.array_equal(df["impacts_mesh1"], first["impacts_mesh1"]) or \
        not np.array_equal(df["impulse_total"], first["impulse_total"])


def test_dask_cluster_gives_the_same_summary(local_sweep, tmp_path):
    distributed = pytest.importorskip("dask.distributed")
    _, local = local_sweep
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  host="127.0.0.1", dashboard_address=None) as cluster:
        assert cluster.scheduler_address.startswith("tcp://127.0.0.1:")
        df = sweep(IDLER, phases={"T1": PHASES}, out=tmp_path / "dask",
                   scheduler=cluster.scheduler_address, solver=FULL, **SHORT)
    assert list(df["case_id"]) == list(local["case_id"])
    for col in impulse_columns(df):     # bitwise (NaN where a statistic needs 2 cycles)
        assert np.array_equal(df[col].to_numpy(), local[col].to_numpy(), equal_nan=True), col
    assert list(df["impulse_total_cycles"]) == list(local["impulse_total_cycles"])
    local_out = local_sweep[0]
    for name in df["file"]:             # the result arrays themselves, bitwise
        a, b = em.load_run(local_out / name), em.load_run(tmp_path / "dask" / name)
        for field in ("t", "positions", "velocities", "forces", "event_t"):
            assert np.array_equal(getattr(a, field), getattr(b, field)), (name, field)


def test_failing_cases_are_recorded_and_the_rest_go_on(tmp_path, monkeypatch):
    out = tmp_path / "fail"
    monkeypatch.setenv(FAIL_ENV, "T1=20")
    df = sweep(IDLER, phases={"T1": PHASES}, out=out, workers=2, **SHORT)
    assert list(df["status"]) == ["ok", "error", "ok"]
    assert df["message"][1] == f"RuntimeError: injected failure for T1=20 ({FAIL_ENV})"
    assert math.isnan(df["impulse_total"][1]) and df["file"][1] == ""
    monkeypatch.delenv(FAIL_ENV)
    again = sweep(IDLER, phases={"T1": PHASES}, out=out, workers=2, **SHORT)
    assert list(again["status"]) == ["ok", "error", "ok"]           # failures are kept ...
    fixed = sweep(IDLER, phases={"T1": PHASES}, out=out, workers=2, retry_failed=True, **SHORT)
    assert list(fixed["status"]) == ["ok", "ok", "ok"]              # ... until retried
    assert not list((out / "cases").glob("*.error.json"))
    # a solver failure (status -1) keeps its partial run and its message
    with pytest.warns(SweepWarning, match="all 1 cases of the sweep"):
        df = sweep(IDLER, phases={"T1": [0.0]}, out=tmp_path / "chatter", workers=1,
                   t_end=0.03, solver={"chatter_limit": 2, "chatter_window": 1.0})
    assert df["status"][0] == "failed" and "contact chatter" in df["message"][0]
    assert em.load_run(tmp_path / "chatter" / df["file"][0]).status == -1


def test_case_time_limit(tmp_path):
    """A 600 s run (40-90 s of wall time even on the compiled loop, which runs the idler at
    about 200x the thesis method's 3-6 s per 0.2 s) under a 0.3 s limit stops in its solver;
    the long-run, Dask and hung-worker limits are in test_sweep_faults.py."""
    t0 = time.perf_counter()
    with pytest.warns(SweepWarning, match="all 1 cases of the sweep"):
        df = sweep(IDLER, phases={"T1": [0.0]}, out=tmp_path / "slow", workers=1, t_end=600.0,
                   case_timeout=0.3)
    assert df["status"][0] == "timeout"
    assert df["message"][0].startswith("case exceeded its time limit of 0.3 s (stopped at t = ")
    assert time.perf_counter() - t0 < 20


def test_killed_driver_resumes(tmp_path):
    """SIGKILL of a running `python -m engine_model.cli sweep` after some cases are
    written; the same command again: the finished files are untouched, each missing case is
    computed once, and the summary lists every case once."""
    out = tmp_path / "killed"
    phases = "T1=0:140:20"    # 8 cases
    cmd = [sys.executable, "-m", "engine_model.cli", "sweep", str(IDLER), "--phase",
           phases, "--t-end", "0.03", "-o", str(out), "--workers", "2"]
    first_trace, second_trace = tmp_path / "trace1", tmp_path / "trace2"
    env = dict(os.environ, **{TRACE_ENV: str(first_trace)})
    proc = subprocess.Popen(cmd, env=env, cwd=ROOT, stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, start_new_session=True)
    deadline = time.monotonic() + 120
    while len(list((out / "cases").glob("*.h5"))) < 2:
        assert proc.poll() is None, proc.stderr.read()
        assert time.monotonic() < deadline
        time.sleep(0.01)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    finished = {p.name: sha(p) for p in (out / "cases").glob("*.h5")}
    assert 2 <= len(finished) < 8
    env = dict(os.environ, **{TRACE_ENV: str(second_trace)})
    done = subprocess.run(cmd, env=env, cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    for name, digest in finished.items():
        assert sha(out / "cases" / name) == digest
    df = read_summary(out)
    plan = plan_sweep(IDLER, {"T1": parse_values("0:140:20", "")}, t_end=0.03)
    assert list(df["case_id"]) == [c.case_id for c in plan.cases]
    assert (df["status"] == "ok").all() and df["case_id"].is_unique
    assert len(list((out / "cases").glob("*.h5"))) == 8
    assert not list((out / "cases").glob(".*.tmp"))
    starts = [line[1] for line in trace_lines(second_trace) if line[0] == "start"]
    assert sorted(starts) == sorted(c.case_id for c in plan.cases
                                    if f"{c.case_id}.h5" not in finished)


def test_killed_worker_is_retried_once(tmp_path, monkeypatch):
    """os.kill of a pool process in the middle of a case: the pool is rebuilt, that case is
    rerun (alone) and every case is in the summary once."""
    trace = tmp_path / "trace"
    monkeypatch.setenv(TRACE_ENV, str(trace))
    killed = {}

    def killer():
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and not killed:
            lines = trace_lines(trace)
            started = {(x[1], x[2]) for x in lines if x[0] == "start"}
            ended = {(x[1], x[2]) for x in lines if x[0] == "end"}
            running = sorted(started - ended)
            if ended and running:
                case, pid = running[0]
                os.kill(int(pid), signal.SIGKILL)
                killed["case"] = case
            time.sleep(0.005)

    thread = threading.Thread(target=killer, daemon=True)
    thread.start()
    df = sweep(IDLER, phases={"T1": [0.0, 20.0, 40.0, 60.0, 80.0]}, out=tmp_path / "w",
               workers=2, t_end=0.05)
    thread.join(timeout=5)
    assert killed, "no case was seen running"
    assert (df["status"] == "ok").all() and df["case_id"].is_unique and len(df) == 5
    starts = [x[1] for x in trace_lines(trace) if x[0] == "start"]
    assert starts.count(killed["case"]) == 2
    rows = df.set_index("case_id")
    assert rows.loc[killed["case"], "attempts"] == 2
    # attempts count computations: a case queued behind the killed one did not start
    assert (rows.drop(killed["case"])["attempts"] == 1).all()
    # cases in flight when the pool broke may rerun, but none is stored twice
    assert all(starts.count(c) <= 2 for c in df["case_id"])
    assert len(list((tmp_path / "w" / "cases").glob("*.h5"))) == 5


# --- speed sweeps over engine cycles ---------------------------------------------------------
def test_speed_sweep_over_engine_cycles(tree, tmp_path):
    model = tree.variant(
        "gear_pair_backlash.urdf", "pair_drive.urdf",
        ('<em:load name="T2" joint="gear2_rot" torque="26.72"/>',
         '<em:drive joint="gear2_rot" speed="62.831"/>'))
    df = sweep(model, phases={"T1": [0.0, 90.0]}, speeds=[1200.0, 2400.0], cycles=0.1,
               settle=0.1, out=tmp_path / "speed", workers=2)
    assert list(df["speed_rpm"]) == [1200.0, 1200.0, 2400.0, 2400.0]
    assert (df["status"] == "ok").all()
    for _, row in df.iterrows():
        cycle = 4 * math.pi / (row["speed_rpm"] * 2 * math.pi / 60)    # 2 crank revolutions
        assert row["t_end"] == pytest.approx(0.2 * cycle, rel=1e-12)
        assert (row["window_start"], row["window_end"]) == pytest.approx(
            (0.1 * cycle, 0.2 * cycle), rel=1e-12)
        run = em.load_run(tmp_path / "speed" / row["file"])
        omega = run.v("gear2_rot")
        np.testing.assert_allclose(omega, row["speed_rpm"] * math.pi / 30, rtol=1e-12)
        assert run.t[-1] == pytest.approx(row["t_end"], rel=1e-12)
    from engine_model.sweep_plots import plot_sweep
    names = [p.name for p in plot_sweep(tmp_path / "speed")]
    assert "impulse_speed_phase.png" in names and len(names) == 4


def test_local_workers_run_one_blas_thread_unless_the_user_chose(tmp_path, monkeypatch):
    """Two workers with a BLAS thread per core each fight over the cores (a case's output
    assembly ran 4x slower): local workers get OPENBLAS/OMP/MKL_NUM_THREADS=1 where the user
    set nothing (the trace hook writes what the worker saw), and the driver's own
    environment is left as it was."""
    from engine_model.sweep import THREAD_ENV
    monkeypatch.delenv("OMP_NUM_THREADS", raising=False)
    monkeypatch.setenv("MKL_NUM_THREADS", "3")          # the user's choice is kept
    before = {k: os.environ.get(k) for k in THREAD_ENV}
    trace = tmp_path / "trace"
    monkeypatch.setenv(TRACE_ENV, str(trace))
    sweep(IDLER, phases={"T1": [0.0]}, out=tmp_path / "blas", workers=1, t_end=0.002)
    seen = dict(item.split("=") for item in trace_lines(trace)[0][5].split(","))
    assert seen == {k: before[k] or "1" for k in THREAD_ENV}
    assert seen["MKL_NUM_THREADS"] == "3" and seen["OMP_NUM_THREADS"] == "1"
    assert {k: os.environ.get(k) for k in THREAD_ENV} == before


# --- commands and plots ------------------------------------------------------------------
def test_sweep_command_resumes_and_plots(local_sweep, tmp_path):
    from engine_model.cli import main
    out, df = local_sweep
    before = {p.name: sha(p) for p in (out / "cases").glob("*.h5")}
    result = CliRunner().invoke(main, ["sweep", str(IDLER), "--phase", "T1=0:40:20",
                                           "--t-end", "0.03", "--window", "0.005:0.03",
                                           "--keep", "full", "-o", str(out), "--workers",
                                           "2"])
    assert result.exit_code == 0, result.output
    assert "ARCT = 0.2 ms, v_min = 0.01 m/s, f_min = 10 N, window 0.005 .. 0.03 s" in result.output
    assert {p.name: sha(p) for p in (out / "cases").glob("*.h5")} == before
    plots = tmp_path / "plots"
    result = CliRunner().invoke(main, ["plot-sweep", str(out), "-o", str(plots)])
    assert result.exit_code == 0, result.output
    for name in ("impulse_total.png", "impulse_by_mesh.png", "forces_two_cases.png"):
        data = (plots / name).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 10_000
    bad = CliRunner().invoke(main, ["sweep", str(IDLER), "--phase", "T9=0:40:20",
                                        "--t-end", "0.03", "-o", str(tmp_path / "x")])
    assert bad.exit_code == 2 and bad.output.startswith("engine-model: error: no load named")


def test_record_all_keeps_the_settling_part_with_the_same_impulses(local_sweep, tmp_path):
    """--record all: the case files start at t = 0 (other case ids, since the files
    differ), and the summary is the same as with the window-only files."""
    from engine_model.cli import main
    _, window_only = local_sweep
    out = tmp_path / "all"
    result = CliRunner().invoke(main, ["sweep", str(IDLER), "--phase", "T1=0:40:20",
                                           "--t-end", "0.03", "--window", "0.005:0.03",
                                           "--record", "all", "-o", str(out), "--workers",
                                           "1"])
    assert result.exit_code == 0, result.output
    df = read_summary(out)
    assert not set(df["case_id"]) & set(window_only["case_id"])
    for _, row in df.iterrows():
        assert em.load_run(out / row["file"]).t[0] == 0.0
    for column in impulse_columns(df):
        np.testing.assert_array_equal(df[column].to_numpy(), window_only[column].to_numpy())
    with pytest.raises(em.EngineModelError, match=r"^window 0.01 .. 0.05 s must lie inside "
                                                  r"the run \(0 .. 0.03 s\)$"):
        em.simulate(em.load_model(IDLER), 0.03, window=(0.01, 0.05))
    with pytest.raises(em.EngineModelError, match="^unknown record 'some'; choose one of "
                                                  "all, window$"):
        em.simulate(em.load_model(IDLER), 0.03, record="some")
