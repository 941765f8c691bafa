"""Sweeps under faults (issue 13): case time limits that hold whatever the backend, inputs
that change or are reached through a symlink, damaged case files, a driver killed by SIGKILL
or SIGTERM, read-only folders, sweeps that fail entirely, and the small records (temporary
files, JSON, attempts). Each test measures what it claims: wall times, process lists,
files and their hashes."""
from __future__ import annotations

import hashlib
import json
import math
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import h5py
import numpy as np
import pytest

import engine_model as em
from engine_model.sweep import (FAIL_ENV, HANG_ENV, TRACE_ENV, SweepError, SweepWarning,
                                kill_grace, plan_sweep, read_summary, sweep)

from conftest import ROOT, URDF

IDLER = URDF / "idler_6dof.urdf"
SHORT = dict(t_end=0.03, window=(0.005, 0.03))
CLI = [sys.executable, "-m", "engine_model.cli"]


def sha(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def trace_lines(path: Path) -> list[list[str]]:
    return [line.split() for line in path.read_text().splitlines()] if path.exists() else []


def case_files(out: Path) -> dict[str, str]:
    return {p.name: sha(p) for p in (out / "cases").glob("*.h5")}


def idler_tree(tree):
    """The idler model in a scratch tree (urdf/idler.urdf, torques/generic_t1.csv)."""
    return tree.variant("idler_6dof.urdf", "idler.urdf")


# --- time limits -------------------------------------------------------------------------
# The time-limit tests sweep one idler case of 2000 s simulated time. Its cost is measured
# in the test (a 1 s run, scaled by 2000): 0.04 s of wall time per simulated second on the
# quiet 2-core machine of docs/performance.md since the compiled loop's second pass (0.2-
# 0.45 s before it, when the case was 400 s long; at 400 s it then took 15 s and the test's
# own precondition failed), so the case would run about 75 s (at least 20 s is asserted:
# the limit stays meaningful on a machine 3x faster). With case_timeout = 2 s the case must end within
# T + 1 s as the worker measures it (the solver checks its flag every step, a step is
# microseconds; what follows the stop is building the partial run's outputs, a few
# simulated seconds at 2000 samples/s: measured 0.05-0.15 s), and the sweep within
# T + 1 s + the start-up of a worker (imports and numba's cache: measured 6-13 s locally
# and on Dask; 25 s allowed on a loaded machine), well below what the case would take.
LONG_T_END = 2000.0
STARTUP = 25.0
LIMIT = 2.0


def _long_case_would_take() -> float:
    model = em.load_model(IDLER)
    em.simulate(model, 0.01)                 # compile or load the compiled loop
    t0 = time.perf_counter()
    em.simulate(model, 1.0, output_rate=2000.0)
    return (time.perf_counter() - t0) * LONG_T_END / 1.0


def _assert_stopped_in_time(df, started: float, backend: str) -> None:
    took = time.perf_counter() - started
    assert df["status"][0] == "timeout", df["message"][0]
    message = df["message"][0]
    assert message.startswith(f"case exceeded its time limit of {LIMIT:g} s (stopped at t = ")
    assert message.endswith(f" s of {LONG_T_END:g} s)")
    assert df["wall_time"][0] < LIMIT + 1.0, (backend, df["wall_time"][0])
    assert took < LIMIT + 1.0 + STARTUP, (backend, took)
    print(f"{backend}: case {df['wall_time'][0]:.2f} s, sweep {took:.2f} s "
          f"(limit {LIMIT:g} s)")


def test_case_time_limit_holds_in_the_compiled_loop_locally(tmp_path):
    would_take = _long_case_would_take()
    assert would_take > 20.0, would_take
    started = time.perf_counter()
    with pytest.warns(SweepWarning):
        df = sweep(IDLER, phases={"T1": [0.0]}, out=tmp_path / "slow", workers=1,
                   t_end=LONG_T_END, case_timeout=LIMIT, solver={"backend": "compiled",
                                                                 "output_rate": 2000.0})
    _assert_stopped_in_time(df, started, "local")
    assert not list((tmp_path / "slow" / "cases").glob("*.h5"))
    record = json.loads(next((tmp_path / "slow" / "cases").glob("*.error.json")).read_text())
    assert record["status"] == "timeout" and record["attempt"] == 1


def test_case_time_limit_holds_on_a_dask_cluster(tmp_path):
    distributed = pytest.importorskip("dask.distributed")
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=True,
                                  host="127.0.0.1", dashboard_address=None) as cluster:
        assert cluster.scheduler_address.startswith("tcp://127.0.0.1:")
        started = time.perf_counter()
        with pytest.warns(SweepWarning):
            df = sweep(IDLER, phases={"T1": [0.0]}, out=tmp_path / "dask", t_end=LONG_T_END,
                       case_timeout=LIMIT, scheduler=cluster.scheduler_address,
                       solver={"backend": "compiled", "output_rate": 2000.0})
    _assert_stopped_in_time(df, started, "dask")


def test_a_worker_hung_outside_the_solver_is_killed_and_replaced(tmp_path, monkeypatch):
    """A case that hangs before the solver starts (the HANG hook sleeps for an hour) cannot
    be stopped by the solver's flag: its worker is killed LIMIT + kill_grace after the
    case began, and a fresh worker runs the next case."""
    trace = tmp_path / "trace"
    monkeypatch.setenv(TRACE_ENV, str(trace))
    monkeypatch.setenv(HANG_ENV, "T1=0")
    limit = 1.0
    started = time.perf_counter()
    df = sweep(IDLER, phases={"T1": [0.0, 20.0]}, out=tmp_path / "hang", workers=1,
               case_timeout=limit, **SHORT)
    took = time.perf_counter() - started
    assert list(df["status"]) == ["timeout", "ok"]
    message = df["message"][0]
    prefix = f"case exceeded its time limit of {limit:g} s (its worker process was killed after "
    assert message.startswith(prefix) and message.endswith(" s)")
    killed_after = float(message[len(prefix):-3])
    grace = kill_grace(limit)
    # the driver looks every 0.5 s
    assert limit + grace <= killed_after <= limit + grace + 1.0   # rounded to 0.1 s
    pids = {line[2] for line in trace_lines(trace) if line[0] == "start"}
    assert len(pids) == 2                        # the second case ran in a new worker
    assert took < limit + grace + 30.0
    print(f"hung worker killed after {killed_after:.1f} s; sweep {took:.1f} s")


# --- the same files, and all of them -----------------------------------------------------
def test_a_model_reached_through_a_symlink_reads_its_tables_beside_the_link(tree, tmp_path):
    """urdf/link.urdf -> ../models/sub/idler.urdf: its '../torques/generic_t1.csv' is
    tree/torques/... through the link (what the driver and simulate read) and
    tree/models/torques/... from the real file. The two tables differ (x3), so a sweep that
    read the other one gives another impulse."""
    real = tree.root / "models" / "sub"
    real.mkdir(parents=True)
    (tree.root / "models" / "torques").mkdir()
    shutil.copy(URDF / "idler_6dof.urdf", real / "idler.urdf")
    data = (ROOT / "torques" / "generic_t1.csv").read_text().splitlines()
    scaled = [data[0]] + [f"{a},{3 * float(b)!r}" for a, b in
                          (line.split(",") for line in data[1:] if line.strip())]
    (tree.root / "models" / "torques" / "generic_t1.csv").write_text("\n".join(scaled) + "\n")
    link = tree.root / "urdf" / "link.urdf"
    link.symlink_to(Path("..") / "models" / "sub" / "idler.urdf")
    df = sweep(link, phases={"T1": [0.0]}, out=tmp_path / "link", workers=1, **SHORT)
    from engine_model.rattle import impact_impulse
    through_link = impact_impulse(em.simulate(em.load_model(link), SHORT["t_end"]),
                                  window=SHORT["window"])["total"]
    from_real = impact_impulse(em.simulate(em.load_model(link.resolve()), SHORT["t_end"]),
                               window=SHORT["window"])["total"]
    assert from_real != through_link                 # the test can tell them apart
    assert df["status"][0] == "ok" and df["impulse_total"][0] == through_link
    run = em.load_run(tmp_path / "link" / df["file"][0])
    inputs = json.loads(h5py.File(tmp_path / "link" / df["file"][0])
                        .attrs["sweep_case"])["inputs"]
    assert inputs["model"][0] == str(link) and inputs["model"][1] == str(link.resolve())
    assert inputs["files"] == [["../torques/generic_t1.csv",
                                str(tree.root / "torques" / "generic_t1.csv"),
                                sha(tree.root / "torques" / "generic_t1.csv")]]
    assert run.status == 0


def test_case_ids_cover_each_referenced_file_by_content(tmp_path):
    """The timing train reads fip_{rpm}.csv for each speed: changing fip_1400.csv changes
    the ids of the 1400 rpm cases only; changing the file back restores them. (Every case
    also names the 1200 rpm tables: the model's own speed, read when it loads.)"""
    for name in ("urdf", "torques"):
        shutil.copytree(ROOT / name, tmp_path / name)
    (tmp_path / ".engine-model-root").touch()
    model = tmp_path / "urdf" / "timing_train_i6.urdf"

    def ids():
        plan = plan_sweep(model, speeds=[1000.0, 1400.0], cycles=1, settle=0)
        return [c.case_id for c in plan.cases], plan
    before, plan = ids()
    refs = [{ref for ref, _, _ in c.files} for c in plan.cases]
    assert "../torques/fip_1000.csv" in refs[0] and "../torques/fip_1400.csv" in refs[1]
    assert "../torques/fip_1400.csv" not in refs[0]
    table = tmp_path / "torques" / "fip_1400.csv"
    original = table.read_bytes()
    table.write_bytes(original.replace(b"\n", b"\n", 1) + b"\n")   # same values, new bytes
    after, _ = ids()
    assert after[0] == before[0] and after[1] != before[1]
    table.write_bytes(original)
    assert ids()[0] == before


def test_a_table_replaced_during_a_sweep_stops_it_and_nothing_wrong_is_stored(
        tree, tmp_path, monkeypatch):
    """The torque table is replaced (torque x3) once the first case has ended: the next
    case's worker finds its sha256 changed and the sweep stops with one line; every stored
    case equals a fresh sweep with the original table, bit for bit. After the table is put
    back the same sweep completes, computing only the missing cases."""
    model = idler_tree(tree)
    phases = {"T1": [0.0, 20.0, 40.0, 60.0]}
    timing = dict(t_end=1.0, window=(0.5, 1.0))      # about 0.5 s of wall time per case
    reference = sweep(model, phases=phases, out=tmp_path / "reference", workers=1, **timing)
    table = tree.root / "torques" / "generic_t1.csv"
    original = table.read_text()
    trace = tmp_path / "trace"
    monkeypatch.setenv(TRACE_ENV, str(trace))
    import threading
    out = tmp_path / "changed"

    def replace_after_first_start():
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline:
            if any(x[0] == "end" for x in trace_lines(trace)):
                lines = original.splitlines()
                table.write_text("\n".join([lines[0]] + [
                    f"{a},{3 * float(b)!r}" for a, b in (x.split(",") for x in lines[1:]
                                                         if x.strip())]) + "\n")
                return
            time.sleep(0.001)
    thread = threading.Thread(target=replace_after_first_start, daemon=True)
    thread.start()
    with pytest.raises(SweepError) as caught:
        sweep(model, phases=phases, out=out, workers=1, **timing)
    thread.join(timeout=5)
    assert str(caught.value).startswith(
        f"{table}: the file changed since the sweep started (sha256 ")
    assert str(caught.value).endswith(
        "; the sweep stopped (nothing was stored from the changed file): restore it to "
        "resume, or run the sweep again to start over with the new file")
    stored = read_summary(out)
    assert 1 <= len(stored) < 4
    ref = reference.set_index("case_id")
    for _, row in stored.iterrows():
        assert row["impulse_total"] == ref.loc[row["case_id"], "impulse_total"]
    table.write_text(original)
    trace.unlink()
    done = sweep(model, phases=phases, out=out, workers=1, **timing)
    assert list(done["case_id"]) == list(reference["case_id"])
    np.testing.assert_array_equal(done["impulse_total"], reference["impulse_total"])
    starts = [x[1] for x in trace_lines(trace) if x[0] == "start"]
    assert sorted(starts) == sorted(set(reference["case_id"]) - set(stored["case_id"]))


# --- resume trusts only verified files ---------------------------------------------------
def test_damaged_or_overwritten_case_files_are_computed_again(tmp_path, monkeypatch):
    """Three finished cases: one file gets 64 kB zeroed in its middle (same size), one
    an overwritten dataset (mesh_force scaled by 2, written in place by h5py), one stays.
    The resumed sweep recomputes exactly the two, and its summary equals the first one."""
    out = tmp_path / "sweep"
    timing = dict(t_end=0.3, window=(0.15, 0.3),      # case files of about 1 MB
                  solver={"keep": "full"})
    first = sweep(IDLER, phases={"T1": [0.0, 20.0, 40.0]}, out=out, workers=1, **timing)
    files = [out / f for f in first["file"]]
    damaged, overwritten, intact = files
    size = damaged.stat().st_size
    assert size > 3 * 65536
    with open(damaged, "r+b") as f:
        f.seek(size // 2 - 32768)
        f.write(bytes(65536))
    assert damaged.stat().st_size == size
    with h5py.File(overwritten, "r+") as f:
        f["mesh_force"][...] = 2 * f["mesh_force"][...]
    before_intact = sha(intact)
    trace = tmp_path / "trace"
    monkeypatch.setenv(TRACE_ENV, str(trace))
    again = sweep(IDLER, phases={"T1": [0.0, 20.0, 40.0]}, out=out, workers=1, **timing)
    starts = sorted(x[1] for x in trace_lines(trace) if x[0] == "start")
    assert starts == sorted([damaged.stem, overwritten.stem])
    assert sha(intact) == before_intact
    for column in ("impulse_total", "impulse_mesh1", "impacts_mesh1", "status", "case_id"):
        assert list(again[column]) == list(first[column]), column
    from engine_model.sweep import read_case_meta
    for path in files:
        read_case_meta(path, verify=True)       # all three verify again


# --- a driver that dies takes its workers with it ------------------------------------------
def _process_table() -> dict[int, tuple[int, str]]:
    """pid -> (parent pid, state) of every process, from /proc."""
    table = {}
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                stat = (entry / "stat").read_text()
            except OSError:
                continue
            fields = stat[stat.rindex(")") + 2:].split()
            table[int(entry.name)] = (int(fields[1]), fields[0])
    return table


def _descendants(pid: int) -> set[int]:
    table = _process_table()
    found, frontier = set(), {pid}
    while frontier:
        children = {p for p, (ppid, _) in table.items() if ppid in frontier} - found
        found |= children
        frontier = children
    return found


def _alive(pids: set[int]) -> set[int]:
    table = _process_table()
    return {p for p in pids if p in table and table[p][1] != "Z"}


def _start_driver(out: Path, trace: Path, *extra: str, env_extra: dict | None = None):
    cmd = CLI + ["sweep", str(IDLER), "-o", str(out), "--workers", "2", *extra]
    env = dict(os.environ, **{TRACE_ENV: str(trace)}, **(env_extra or {}))
    return subprocess.Popen(cmd, env=env, cwd=ROOT, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, start_new_session=True)


def _wait_for(condition, proc, seconds=120.0):
    deadline = time.monotonic() + seconds
    while not condition():
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() < deadline
        time.sleep(0.05)


def _gone_within(pids: set[int], seconds: float) -> float:
    t0 = time.monotonic()
    while _alive(pids) and time.monotonic() - t0 < seconds:
        time.sleep(0.05)
    return time.monotonic() - t0


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_sigkill_of_the_driver_ends_every_worker(tmp_path):
    """Two workers inside long compiled runs (60 s simulated, about 26 s each); SIGKILL
    of the driver: its workers and the resource tracker (every process it started) are
    gone within 2 s (the kernel kills them: PR_SET_PDEATHSIG)."""
    trace = tmp_path / "trace"
    proc = _start_driver(tmp_path / "out", trace, "--phase", "T1=0:60:20", "--t-end", "60")
    try:
        _wait_for(lambda: sum(x[0] == "start" for x in trace_lines(trace)) >= 2, proc)
        time.sleep(3.0)                          # into the compiled loop
        children = _descendants(proc.pid)
        workers = {int(x[2]) for x in trace_lines(trace) if x[0] == "start"}
        assert workers <= children and len(children) >= 3   # 2 workers + resource tracker
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(timeout=10)
        took = _gone_within(children, 10.0)
        assert not _alive(children), _alive(children)
        assert took < 2.0
        print(f"SIGKILL: {len(children)} processes before, 0 after {took:.2f} s")
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
@pytest.mark.parametrize("signum, code, how", [
    (signal.SIGTERM, 143, "terminated (SIGTERM)"), (signal.SIGINT, 130, "interrupted")])
def test_sigterm_ends_the_sweep_as_ctrl_c_does(tmp_path, signum, code, how):
    """Six cases, the last hangs its worker (HANG hook); SIGTERM (or Ctrl-C's SIGINT) once
    the five others are stored: exit code 143 (130) with one line, the summary lists the
    five, no process left; the same command then computes only the sixth."""
    out, trace = tmp_path / "out", tmp_path / "trace"
    args = ("--phase", "T1=0:100:20", "--t-end", "0.03", "--window", "0.005:0.03")
    proc = _start_driver(out, trace, *args, env_extra={HANG_ENV: "T1=100"})
    try:
        _wait_for(lambda: len(list((out / "cases").glob("*.h5"))) >= 5, proc)
        children = _descendants(proc.pid)
        finished = case_files(out)
        os.kill(proc.pid, signum)
        stdout, stderr = proc.communicate(timeout=30)
        assert proc.returncode == code, stderr
        lines = stderr.strip().splitlines()
        assert lines == [f"engine-model: {how}: 5 of 6 cases are stored in {out}; the same "
                         f"sweep again resumes it"]
        took = _gone_within(children, 10.0)
        assert not _alive(children)
        print(f"{how}: {len(children)} processes before, 0 after {took:.2f} s")
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    df = read_summary(out)
    assert len(df) == 5 and (df["status"] == "ok").all()
    assert case_files(out) == finished
    trace.unlink()
    done = subprocess.run(CLI + ["sweep", str(IDLER), "-o", str(out), "--workers", "2", *args],
                          env=dict(os.environ, **{TRACE_ENV: str(trace)}), cwd=ROOT,
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    starts = [x[1] for x in trace_lines(trace) if x[0] == "start"]
    assert len(starts) == 1 and starts[0] not in {Path(n).stem for n in finished}
    assert len(read_summary(out)) == 6


# --- one line instead of a traceback -------------------------------------------------------
def _without_write_access(args: list[str], folder: Path):
    """The command with ``folder`` and its subfolders read-only (mode 0555); when the tests
    run as root (who writes anywhere) the command runs without the capabilities that
    override file modes (setpriv)."""
    for path in [folder, *folder.rglob("*")]:
        if path.is_dir():
            path.chmod(0o555)
    prefix = []
    if os.geteuid() == 0:
        if shutil.which("setpriv") is None:
            pytest.skip("running as root without setpriv: cannot drop CAP_DAC_OVERRIDE")
        caps = "-dac_override,-dac_read_search"
        prefix = ["setpriv", f"--inh-caps={caps}", f"--bounding-set={caps}", "--"]
    try:
        return subprocess.run(prefix + CLI + args, cwd=ROOT, capture_output=True, text=True,
                              timeout=120)
    finally:
        for path in [folder, *folder.rglob("*")]:
            if path.is_dir():
                path.chmod(0o755)


def test_a_read_only_sweep_folder_is_one_line(tmp_path):
    out = tmp_path / "sweep"
    sweep(IDLER, phases={"T1": [0.0]}, out=out, workers=1, **SHORT)
    before = case_files(out)
    done = _without_write_access(["sweep", str(IDLER), "--phase", "T1=0", "--t-end", "0.03",
                                  "--window", "0.005:0.03", "-o", str(out)], out)
    assert done.returncode == 2, done.stderr
    assert done.stderr.splitlines() == [
        f"engine-model: error: '{out}' is not writable: a sweep folder must be, also to "
        f"resume it"], done.stderr
    done = _without_write_access(["plot-sweep", str(out)], out)
    assert done.returncode == 2, done.stderr
    assert done.stderr.splitlines() == [
        f"engine-model: error: cannot create '{out / 'plots'}': Permission denied (give -o "
        f"FOLDER for the plots)"], done.stderr
    assert case_files(out) == before


def test_a_sweep_whose_cases_all_fail_exits_non_zero(tmp_path, monkeypatch):
    out = tmp_path / "failed"
    monkeypatch.setenv(FAIL_ENV, "T1=0;T1=20")
    message = f"RuntimeError: injected failure for T1=0 ({FAIL_ENV})"
    with pytest.warns(SweepWarning, match=r"^all 2 cases of the sweep in .* failed \(first: "
                                          r"error: RuntimeError: injected failure for T1=0"):
        df = sweep(IDLER, phases={"T1": [0.0, 20.0]}, out=out, workers=1, **SHORT)
    assert list(df["status"]) == ["error", "error"] and df["message"][0] == message
    done = subprocess.run(CLI + ["sweep", str(IDLER), "--phase", "T1=0,20", "--t-end", "0.03",
                                 "--window", "0.005:0.03", "-o", str(out)], cwd=ROOT,
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 1
    assert done.stderr.splitlines() == [
        f"engine-model: error: all 2 cases failed (first: error: {message}); see "
        f"{out / 'summary.csv'}"]
    assert "error: RuntimeError: injected failure for T1=20" in done.stdout   # the table


# --- small records ------------------------------------------------------------------------
def test_stale_temporary_files_are_removed_and_records_are_valid_json(tmp_path, monkeypatch):
    out = tmp_path / "sweep"
    monkeypatch.setenv(FAIL_ENV, "T1=20")
    sweep(IDLER, phases={"T1": [0.0, 20.0]}, out=out, workers=1, **SHORT)
    stale = [out / ".summary.parquet.abc123.tmp", out / ".summary.csv.x.tmp",
             out / ".sweep.json.y.tmp", out / "cases" / ".0123.h5.z.tmp"]
    for path in stale:
        path.write_bytes(b"partial")
    keep = out / ".notes.tmp"                    # not a name the sweep writes
    keep.write_text("mine")
    sweep(IDLER, phases={"T1": [0.0, 20.0]}, out=out, workers=1, **SHORT)
    assert not any(p.exists() for p in stale) and keep.read_text() == "mine"
    (record_path,) = (out / "cases").glob("*.error.json")

    def no_constants(name):
        raise ValueError(f"not JSON: {name}")
    text = record_path.read_text()
    record = json.loads(text, parse_constant=no_constants)
    assert record["status"] == "error" and math.isfinite(record["wall_time"])
    # a record without a wall time (a crashed case) writes null, and reads back as NaN
    from engine_model.sweep import Store
    plan = plan_sweep(IDLER, {"T1": [0.0, 20.0]}, **SHORT)
    store = Store(tmp_path / "other", plan)
    try:
        row = store.finish(plan.cases[0], dict(case_id=plan.cases[0].case_id,
                                               status="crashed", message="died",
                                               wall_time=float("nan"), attempt=3))
    finally:
        store.close()
    text = store.error_path(plan.cases[0]).read_text()
    assert json.loads(text, parse_constant=no_constants)["wall_time"] is None
    assert math.isnan(row["wall_time"]) and row["attempts"] == 3
