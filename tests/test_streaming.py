"""Long runs in bounded memory (issue 18): the integrators hand their records out in chunks,
``simulate_to_file`` writes them while the run runs and computes the impact table, the
impact impulse and the energy balance on the way; a run killed or crashed on the way leaves
a readable file with what was written and a status."""
from __future__ import annotations

import os
import signal
import subprocess
import sys

import numpy as np
import pytest

import engine_model as em
from engine_model.impact_table import impact_table
from engine_model.integrate import SolverSettings, integrate
from engine_model.rattle import impact_impulse
from engine_model import streaming
from engine_model.results import IMPACT_COLUMNS, INCOMPLETE, load_impacts
from engine_model.streaming import simulate_to_file
from engine_model.system import build_system

from conftest import ROOT, URDF

IDLER = URDF / "idler_6dof.urdf"
T_END = 0.05          # s: 11 impacts of the idler's start-up, 31 contact changes
# What the integration determines (elementwise from its samples): bit for bit whatever the
# chunks. The outputs assembled with matrix products (deflections, forces, energies) are
# also the same numbers on the same rows, unless BLAS sums a row in another order for
# another row count; they are compared with the pieces of the same chunking.
INTEGRATED = ("t", "positions", "velocities", "accelerations", "states", "work_in",
              "dissipated", "event_t", "event_mesh", "event_before", "event_after",
              "event_velocity")
SERIES = INTEGRATED + ("deflections", "deflection_rates", "deflection_accelerations",
                       "forces", "kinetic_energy", "potential_energy", "load_torques")
# Per impact, the impulse is (b - a) * sum_k w_k |F(x_k)| over 7 Gauss-Legendre nodes
# (rattle_dense.integrals), on pieces cut at the real roots of F (batched companion
# eigenvalues, LAPACK). The streamed table evaluates it on the samples of a chunk, the
# reference on those of the whole run: the same rows. The sums are written out term by
# term (no BLAS), so they are the same numbers; the roots come from LAPACK on another
# batch of matrices, which may split a row at a root differing by a few ulp: each piece's
# 7-node sum errs by at most 6 eps of its (positive) terms, so the two splittings differ
# by at most 12 eps of the impulse; 64 eps leaves room for the sign test taking the other,
# equally exact, branch on a row whose coefficient is 0 to rounding.
IMPULSE_RTOL = 64 * np.finfo(float).eps


@pytest.fixture(scope="module")
def idler():
    return em.load_model(IDLER)


def reference(model, backend):
    return em.simulate(model, T_END, backend=backend)


@pytest.mark.parametrize("backend", ["scipy", "compiled"])
def test_a_chunked_run_is_the_unchunked_run_bit_for_bit(idler, backend):
    """16-sample chunks (about 35 of them): the pieces joined are the run, every sample and
    every contact change, bit for bit, and the statistics count the handed-out part."""
    full = reference(idler, backend)
    pieces = []
    tail = em.simulate(idler, T_END, backend=backend, sink=pieces.append, chunk_rows=16)
    assert len(pieces) > 20 and all(len(p.t) <= 16 for p in pieces)
    for name in INTEGRATED:
        joined = np.concatenate([getattr(p, name) for p in pieces + [tail]])
        assert np.array_equal(joined, getattr(full, name)), name
    for key in ("nsteps", "nfev", "segments", "contact_changes"):
        assert tail.stats[key] == full.stats[key], key


def test_the_decimating_recorder_keeps_the_same_samples_in_chunks(idler):
    """output_rate decimates against the last kept sample: a chunk boundary keeps that sample
    in the loop, so the chunked record keeps exactly the unchunked one's samples."""
    sys_ = build_system(idler)
    settings = SolverSettings(output_rate=2000.0)
    whole = integrate(sys_, 0.0, T_END, settings)
    pieces = []
    tail = integrate(sys_, 0.0, T_END, settings, sink=pieces.append, chunk_rows=16)
    assert np.array_equal(np.concatenate([p.t for p in pieces + [tail]]), whole.t)
    assert np.array_equal(np.concatenate([p.x for p in pieces + [tail]]), whole.x)


def test_a_chunked_compiled_run_compiles_nothing_more(idler):
    """The compiled loop gives its chunks to a C callback whose address is an argument
    (kernels.hand_out): a chunked run uses the loop an unchunked run compiled or loaded
    from the cache. An object-mode block there compiled at its first call in every
    process (numba emits a "numba:compile" event for it): about 19 MB and 0.85 s."""
    from numba.core import event
    em.simulate(idler, 1e-4, backend="compiled")
    pieces = []
    with event.install_recorder("numba:compile") as compiled:
        em.simulate(idler, T_END, backend="compiled", sink=pieces.append, chunk_rows=16)
    assert len(pieces) > 20
    assert compiled.buffer == []


def test_a_sink_that_raises_ends_the_compiled_loop_with_its_error(idler):
    """A C callback cannot raise: the loop stops at the chunk the sink failed on, and
    the error comes out of simulate as the sink raised it."""
    pieces = []

    def fail_third(piece):
        pieces.append(piece)
        if len(pieces) == 3:
            raise KeyError("the third piece")
    with pytest.raises(KeyError, match="the third piece"):
        em.simulate(idler, T_END, backend="compiled", sink=fail_third, chunk_rows=16)
    assert len(pieces) == 3


@pytest.mark.parametrize("backend", ["scipy", "compiled"])
def test_the_streamed_file_holds_the_run(idler, tmp_path, backend):
    """The file holds every series of the pieces the run gave (bit for bit) and the run's
    samples and contact changes (those of the unchunked run)."""
    full = reference(idler, backend)
    pieces = []
    tail = em.simulate(idler, T_END, backend=backend, sink=pieces.append, chunk_rows=16)
    out = simulate_to_file(idler, tmp_path / "run.h5", keep="full", chunk_rows=16,
                           t_end=T_END, backend=backend)
    run = em.load_run(out.path)
    assert (run.status, run.message, run.meta["keep"]) == (0, "reached t_end", "full")
    for name in SERIES:
        joined = np.concatenate([getattr(p, name) for p in pieces + [tail]])
        assert np.array_equal(getattr(run, name), joined), name
    for name in INTEGRATED:
        assert np.array_equal(getattr(run, name), getattr(full, name)), name
    assert run.stats.contact_changes == full.stats["contact_changes"]


def test_metrics_on_the_fly_equal_those_of_the_whole_run(idler, tmp_path):
    """The impact table made chunk by chunk equals the one of the whole trajectory (the
    full file's: event columns exactly, impulses within IMPULSE_RTOL), and so do the
    impulse, the counts and the energy balance; the decimated and metrics-only files carry
    the same table."""
    simulate_to_file(idler, tmp_path / "whole.h5", keep="full", chunk_rows=16, t_end=T_END,
                     backend="compiled")
    full = em.load_run(tmp_path / "whole.h5")
    expected = impact_table(full, 0.2e-3)
    whole = impact_impulse(full)
    balance = float(np.max(np.abs(full.energy_balance_error())))
    for keep in ("full", "decimated", "metrics"):
        out = simulate_to_file(idler, tmp_path / f"{keep}.h5", keep=keep, chunk_rows=16,
                               t_end=T_END, backend="compiled")
        table = load_impacts(out.path)
        assert len(table["impact_time"]) == len(expected["impact_time"]) > 5
        for name in ("impact_time", "impact_mesh", "impact_flank", "impact_velocity"):
            assert np.array_equal(table[name], expected[name]), name
        for name in ("impact_impulse", "impact_peak_force"):
            np.testing.assert_allclose(table[name], expected[name], rtol=IMPULSE_RTOL, atol=0)
        assert out.metrics["counts"] == whole.counts
        for mesh, value in whole.values.items():
            assert out.metrics["impulse"][mesh] == pytest.approx(value, rel=IMPULSE_RTOL,
                                                                 abs=0)
        # the same formula on the same samples, piece by piece
        assert out.metrics["energy"]["balance_error_max"] == balance
        assert em.load_run(out.path).meta["metrics"] == out.metrics


def test_the_impact_table_joined_in_blocks_holds_every_row_in_order(idler, monkeypatch):
    """OnTheFlyMetrics joins the rows of every JOIN_PARTS pieces into a block (3 here: the
    run's 35 pieces make blocks): its table, asked for once in the middle of the run (with
    blocks and rows not yet in one) and at the end, is the rows the pieces made, all of
    them, in order, and so in time order."""
    monkeypatch.setattr(streaming, "JOIN_PARTS", 3)
    metrics = streaming.OnTheFlyMetrics(0.2e-3)
    made, middle = [], []

    def take(piece):
        made.append(metrics.add(piece))
        if not middle and len(metrics.blocks) > 2 and any(
                len(rows["impact_time"]) for rows in metrics.parts):
            middle.append((metrics.table, len(made)))
    final = em.simulate(idler, T_END, backend="compiled", chunk_rows=16, sink=take)
    made.append(metrics.add(final, final=True))
    assert middle and len(metrics.blocks) > 3
    for table, n in (middle[0], (metrics.table, len(made))):
        for name in IMPACT_COLUMNS:
            assert np.array_equal(table[name], np.concatenate([r[name] for r in made[:n]]))
    assert len(table["impact_time"]) > 5 and np.all(np.diff(table["impact_time"]) >= 0)


def test_a_decimated_file_keeps_one_sample_per_interval_and_every_contact_change(idler,
                                                                               tmp_path):
    rate = 2000.0
    full = reference(idler, "compiled")
    simulate_to_file(idler, tmp_path / "d.h5", keep="decimated", output_rate=rate,
                     chunk_rows=16, t_end=T_END, backend="compiled")
    run = em.load_run(tmp_path / "d.h5")
    assert run.meta["keep"] == "decimated" and run.meta["keep_rate"] == rate
    bins = np.floor(run.t[:-1] * rate)
    assert np.all(np.diff(bins) >= 1)        # at most one sample per 1/rate interval
    # the first sample of each interval that has one, and the last sample of the run
    first = np.flatnonzero(np.diff(np.floor(full.t * rate), prepend=-1) >= 1)
    assert np.array_equal(run.t, np.union1d(full.t[first], full.t[-1:]))
    assert np.array_equal(run.velocities, full.velocities[np.searchsorted(full.t, run.t)])
    assert len(run.t) <= rate * T_END + 2
    assert np.array_equal(run.event_t, full.event_t)


CRASH = """
import os, signal, sys
import engine_model as em
from engine_model.results import StreamedRunFile
from engine_model.streaming import simulate_to_file
how, path = sys.argv[1], sys.argv[2]
append, count = StreamedRunFile.append, [0]
def stop_after_ten(self, piece):     # a crash in the middle of the run, after 10 pieces
    append(self, piece)
    count[0] += 1
    if count[0] == 10:
        if how == "kill":
            os.kill(os.getpid(), signal.SIGKILL)
        raise MemoryError("no memory left")
StreamedRunFile.append = stop_after_ten
simulate_to_file(em.load_model(sys.argv[3]), path, keep="full", chunk_rows=64, t_end=0.2,
                 backend="compiled")
"""


@pytest.mark.parametrize("how", ["kill", "raise"])
def test_a_crash_mid_run_leaves_a_readable_file_with_what_was_written(idler, tmp_path, how):
    """SIGKILL (no Python left to close anything) or an exception after 10 chunks of 63
    samples: the file opens, says the run did not finish, and holds the first samples and
    contact changes of the run, bit for bit (whole HDF5 chunks of 512 rows were flushed)."""
    path = tmp_path / "crash.h5"
    result = subprocess.run([sys.executable, "-c", CRASH, how, str(path), str(IDLER)],
                            capture_output=True, text=True, cwd=ROOT, timeout=600,
                            env={**os.environ, "PYTHONPATH": str(ROOT)})
    if how == "kill":
        assert result.returncode == -signal.SIGKILL
    else:
        assert result.returncode == 1 and "MemoryError: no memory left" in result.stderr
    run = em.load_run(path)
    assert run.status == -1
    if how == "kill":
        assert run.message == INCOMPLETE
    else:
        assert run.message.startswith("crashed at t = ") and run.message.endswith(
            ": MemoryError: no memory left")
    full = em.simulate(idler, 0.2, backend="compiled")
    assert 512 <= len(run.t) <= 10 * 63 < len(full.t)
    for name in ("t", "positions", "forces", "states"):
        assert np.array_equal(getattr(run, name), getattr(full, name)[:len(run.t)]), name
    assert np.array_equal(run.event_t, full.event_t[:len(run.event_t)])


def test_bad_streaming_input_is_refused_before_any_file(idler, tmp_path):
    path = tmp_path / "x.h5"
    with pytest.raises(em.EngineModelError, match=r"^unknown keep 'some'; choose one of "
                                                  r"full, decimated, metrics$"):
        simulate_to_file(idler, path, keep="some", t_end=0.01)
    with pytest.raises(em.EngineModelError, match=r"^output_rate must be > 0 samples/s, "
                                                  r"got -5$"):
        simulate_to_file(idler, path, keep="decimated", output_rate=-5, t_end=0.01)
    with pytest.raises(em.EngineModelError, match=r"^chunk_rows must be a whole number >= "
                                                  r"16, got 3$"):
        simulate_to_file(idler, path, chunk_rows=3, t_end=0.01)
    with pytest.raises(em.EngineModelError, match=r"^a sink receives every sample: record "
                                                  r"must be 'all'$"):
        simulate_to_file(idler, path, t_end=0.01, record="window", window=(0.005, 0.01))
    assert not path.exists() and not list(tmp_path.iterdir())


def test_the_simulate_command_streams_with_keep(tmp_path):
    from click.testing import CliRunner
    from engine_model.cli import main
    out = tmp_path / "run.h5"
    result = CliRunner().invoke(main, ["simulate", str(IDLER), "--t-end", str(T_END),
                                       "--keep", "decimated", "--output-rate", "1000",
                                       "-o", str(out)])
    assert result.exit_code == 0, result.output
    run = em.load_run(out)
    assert (run.meta["keep"], run.meta["keep_rate"], run.status) == ("decimated", 1000.0, 0)
    assert len(run.t) <= 1000 * T_END + 2
    total = impact_impulse(reference(em.load_model(IDLER), "auto"))["total"]
    assert f"{'total':<16}{total:>16.6g}" in result.output
    assert result.output.endswith(f"wrote {out}\n")
