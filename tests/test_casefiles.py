"""Small case files (issue 18): a sweep's case file keeps by default a decimated trajectory,
every contact change, the impact table of its window and its metrics; the summary is
recomputed from those files bit for bit, and ``keep="full"`` still keeps every sample."""
from __future__ import annotations

import hashlib
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

import engine_model as em
from engine_model.impact_table import table_metrics
from engine_model.rattle import impact_impulse
from engine_model.results import DECIMATED_RATE, load_impacts, save_run
from engine_model.sweep import SweepError, read_summary, sweep

from conftest import URDF

IDLER = URDF / "idler_6dof.urdf"
SHORT = dict(t_end=0.03, window=(0.005, 0.03))   # impacts of the start-up in the window
PHASES = {"T1": [0.0, 20.0]}
METRIC_COLUMNS = ("impulse_mesh1", "impulse_mesh2", "impulse_total", "impacts_mesh1",
                  "impacts_mesh2", "impulse_total_cycles", "impulse_total_mean", "cycles")


def sha(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def settings_of(df) -> dict:
    m = df.attrs["engine_model.sweep"]["metrics"]
    return {k: m[k] for k in ("arct", "v_min", "f_min")}


def recomputed_row(out: Path, row, settings: dict, cycles=None) -> dict:
    """The summary's metric columns of one case from its (small) file alone."""
    from engine_model.sweep.store import cycle_statistics
    run = em.load_run(out / row["file"])
    table = load_impacts(out / row["file"])
    m = table_metrics(table, run.mesh_names, run.parameters.contact_kind, settings,
                      (row["window_start"], row["window_end"]), cycles)
    values = {f"impulse_{k}": v for k, v in m["impulse"].items()}
    values.update({f"impacts_{k}": v for k, v in m["counts"].items() if k != "total"})
    values.update(cycle_statistics(m["per_cycle"], run.mesh_names))
    return values


@pytest.fixture(scope="module")
def small(tmp_path_factory):
    out = tmp_path_factory.mktemp("small") / "sweep"
    return out, sweep(IDLER, phases=PHASES, out=out, workers=1, **SHORT)


def test_case_files_are_decimated_and_reproduce_the_summary_bit_for_bit(small):
    out, df = small
    assert (df["status"] == "ok").all() and df["impulse_total"].max() > 0
    for _, row in df.iterrows():
        run = em.load_run(out / row["file"])
        assert run.meta["keep"] == "decimated" and run.meta["keep_rate"] == DECIMATED_RATE
        # at most one sample per 1/rate from the first kept one, and the last
        assert len(run.t) <= DECIMATED_RATE * (run.t[-1] - run.t[0]) + 2
        again = recomputed_row(out, row, settings_of(df))
        for column, value in again.items():
            expected = row[column]
            assert value == expected or (value != value and expected != expected), column


def test_the_summary_equals_the_rating_of_every_sample(small):
    """The stored impulses are impact_impulse's on a run that kept every sample (the same
    impacts, the same samples: equal bit for bit)."""
    out, df = small
    for _, row in df.iterrows():
        model = em.load_model(IDLER).with_load_phase("T1", row["phase_T1"])
        full = em.simulate(model, SHORT["t_end"])
        expected = impact_impulse(full, window=SHORT["window"])
        assert row["impulse_total"] == expected["total"]
        assert row["impacts_mesh2"] == expected.counts["mesh2"]


def test_other_v_min_and_f_min_are_rated_from_the_impact_table(small, tmp_path):
    """A resumed sweep with other v_min and f_min (same ARCT) re-rates the decimated files
    from their impact tables: no case runs again, and the values are impact_impulse's on a
    run with every sample."""
    import shutil
    src, first = small
    out = tmp_path / "copy"
    shutil.copytree(src, out)
    before = {p.name: sha(p) for p in (out / "cases").glob("*.h5")}
    df = sweep(IDLER, phases=PHASES, out=out, workers=1, v_min=0.3, f_min=200.0, **SHORT)
    assert {p.name: sha(p) for p in (out / "cases").glob("*.h5")} == before
    changed = False
    for _, row in df.iterrows():
        model = em.load_model(IDLER).with_load_phase("T1", row["phase_T1"])
        expected = impact_impulse(em.simulate(model, SHORT["t_end"]), v_min=0.3, f_min=200.0,
                                  window=SHORT["window"])
        assert row["impulse_total"] == expected["total"]
        assert row["impacts_mesh1"] == expected.counts["mesh1"]
        changed |= row["impulse_total"] != first.set_index("case_id").loc[
            row["case_id"], "impulse_total"]
    assert changed                 # the test can tell the settings apart


def test_another_arct_runs_the_decimated_cases_again(small, tmp_path):
    """ARCT shapes every impulse: a decimated file cannot give another, so the case runs again
    (its file is replaced) and is rated as impact_impulse rates a full run."""
    import shutil
    src, _ = small
    out = tmp_path / "copy"
    shutil.copytree(src, out)
    before = {p.name: sha(p) for p in (out / "cases").glob("*.h5")}
    df = sweep(IDLER, phases=PHASES, out=out, workers=1, arct=1e-4, **SHORT)
    after = {p.name: sha(p) for p in (out / "cases").glob("*.h5")}
    assert set(after) == set(before) and all(after[k] != before[k] for k in before)
    for _, row in df.iterrows():
        model = em.load_model(IDLER).with_load_phase("T1", row["phase_T1"])
        expected = impact_impulse(em.simulate(model, SHORT["t_end"]), arct=1e-4,
                                  window=SHORT["window"])
        assert row["impulse_total"] == expected["total"]
        assert load_impacts(out / row["file"])["arct"] == 1e-4


def test_keep_full_keeps_every_sample_and_the_same_summary(small, tmp_path):
    out_small, small_df = small
    out = tmp_path / "full"
    df = sweep(IDLER, phases=PHASES, out=out, workers=1, solver={"keep": "full"}, **SHORT)
    assert not set(df["case_id"]) & set(small_df["case_id"])     # other files, other ids
    for column in METRIC_COLUMNS:
        assert list(df[column]) == list(small_df[column]), column
    for _, row in df.iterrows():
        kept = em.load_run(out / row["file"])
        model = em.load_model(IDLER).with_load_phase("T1", row["phase_T1"])
        full = em.simulate(model, SHORT["t_end"])
        assert kept.meta["keep"] == "full"
        np.testing.assert_array_equal(kept.t, full.t[full.t >= kept.t[0]])
        assert impact_impulse(kept, window=SHORT["window"])["total"] == row["impulse_total"]
        small_file = out_small / small_df.set_index("case_id").iloc[0]["file"]
        assert (out / row["file"]).stat().st_size > small_file.stat().st_size


def test_per_cycle_impulses_come_back_from_the_small_files(tree, tmp_path):
    """Two measured engine cycles: the per-cycle values and their statistics recomputed from
    the files equal the summary's bit for bit, and each cycle's value is impact_impulse's over
    that cycle within 64 eps (the cycle's impacts are integrated with the window's rows;
    BLAS may order a row's 7-term Gauss sum otherwise for another row count, 12 eps of
    the impulse at most, see tests/test_streaming.py)."""
    model = tree.variant(
        "gear_pair_backlash.urdf", "pair_drive.urdf",
        ('<em:load name="T2" joint="gear2_rot" torque="26.72"/>',
         '<em:drive joint="gear2_rot" speed="62.831"/>'))
    out = tmp_path / "cycles"
    df = sweep(model, phases={"T1": [0.0, 90.0]}, speeds=[1200.0], cycles=2, settle=0.1,
               out=out, workers=1)
    assert (df["cycles"] == 2).all()
    rated = False
    for _, row in df.iterrows():
        again = recomputed_row(out, row, settings_of(df), cycles=2.0)
        for column, value in again.items():
            expected = row[column]
            assert value == expected or (value != value and expected != expected), column
        full = em.simulate(em.load_model(model).with_load_phase("T1", row["phase_T1"]),
                           speed_rpm=1200.0, cycles=2, settle=0.1)
        t0, t1 = row["window_start"], row["window_end"]
        edges = np.linspace(t0, t1, 3)
        for k, value in enumerate(row["impulse_total_cycles"].split(";")):
            direct = impact_impulse(full, window=(edges[k], edges[k + 1]))["total"]
            assert float(value) == pytest.approx(direct, rel=64 * np.finfo(float).eps, abs=0)
            rated |= direct > 0
    assert rated


def test_a_case_in_cycles_keeps_its_last_cycle_every_event_and_the_same_summary(tree,
                                                                             tmp_path):
    """A case measured in engine cycles keeps by default the trajectory of its last measured
    cycle, CYCLE_SAMPLES samples of it (its file's size then grows with the cycles only by
    their contact events and impacts), every contact change and impact of the whole window,
    and the summary recomputed from the file is the sweep's bit for bit. The kept rows are
    kept_samples' of the full run from the last cycle's start, with the energies computed
    at each of them; a keep_rate keeps the whole window at that rate instead."""
    from engine_model.results import kept_samples
    from engine_model.sweep.worker import CYCLE_SAMPLES
    model = tree.variant(
        "gear_pair_backlash.urdf", "pair_drive.urdf",
        ('<em:load name="T2" joint="gear2_rot" torque="26.72"/>',
         '<em:drive joint="gear2_rot" speed="62.831"/>'))
    timing = dict(phases={"T1": [0.0]}, speeds=[1200.0], cycles=3, settle=0.1, workers=1)
    out = tmp_path / "last"
    df = sweep(model, out=out, **timing)
    row = df.iloc[0]
    assert row["status"] == "ok" and row["impulse_total"] > 0
    t0, t1 = row["window_start"], row["window_end"]
    cycle = (t1 - t0) / 3
    kept = em.load_run(out / row["file"])
    rate = CYCLE_SAMPLES / cycle
    assert kept.meta["keep"] == "decimated" and kept.meta["keep_rate"] == rate
    assert kept.meta["keep_from"] == t1 - cycle
    full = em.simulate(em.load_model(model).with_load_phase("T1", 0.0), speed_rpm=1200.0,
                       cycles=3, settle=0.1, record="window")
    rows = kept_samples(full.t, "decimated", rate, t1 - cycle)
    assert full.t[rows[0]] >= t1 - cycle and rows[-1] == len(full.t) - 1
    # one sample per bin of 1 / rate from the cycle's start to its end (both bins included)
    # and the last sample
    assert len(rows) <= CYCLE_SAMPLES + 2
    for name in ("t", "positions", "velocities", "forces", "states"):
        np.testing.assert_array_equal(getattr(kept, name), getattr(full, name)[rows],
                                      err_msg=name)
    assert np.isfinite(kept.kinetic_energy).all() and np.isfinite(kept.load_torques).all()
    in_window = full.event_t >= t0
    np.testing.assert_array_equal(kept.event_t, full.event_t[in_window])
    assert kept.event_t[0] < t1 - cycle          # changes of every cycle, not only the last
    again = recomputed_row(out, row, settings_of(df), cycles=3.0)
    for column, value in again.items():
        expected = row[column]
        assert value == expected or (value != value and expected != expected), column
    whole = tmp_path / "whole"
    df = sweep(model, out=whole, solver={"keep_rate": 400.0}, **timing)
    kept = em.load_run(whole / df.iloc[0]["file"])
    assert "keep_from" not in kept.meta and kept.meta["keep_rate"] == 400.0
    np.testing.assert_array_equal(kept.t, full.t[kept_samples(full.t, "decimated", 400.0)])
    assert kept.t[0] < t1 - cycle


def test_a_bad_keep_is_refused(tmp_path):
    from engine_model.cli import main
    with pytest.raises(SweepError, match=r"^unknown keep 'some'; choose one of full, "
                                         r"decimated, metrics$"):
        sweep(IDLER, phases=PHASES, out=tmp_path / "x", solver={"keep": "some"}, **SHORT)
    result = CliRunner().invoke(main, ["sweep", str(IDLER), "--phase", "T1=0", "--t-end",
                                       "0.03", "--keep", "some", "-o", str(tmp_path / "y")])
    assert result.exit_code == 2 and "'some' is not one of 'decimated', 'full', 'metrics'" \
        in result.output
    assert not (tmp_path / "x" / "cases").exists() or not any((tmp_path / "x" / "cases")
                                                              .iterdir())


def test_a_lower_keep_rate_keeps_fewer_samples_and_the_same_summary(small, tmp_path):
    """keep_rate (samples/s) bounds the trajectory of a decimated case (its size grows with
    the measured cycles at the default 2000/s); the summary comes from the impact table,
    made from every sample, so it is the default rate's bit for bit."""
    from engine_model.cli import main
    from engine_model.results import kept_samples
    out_small, small_df = small
    out = tmp_path / "slow"
    rate = 400.0
    df = sweep(IDLER, phases=PHASES, out=out, workers=1, solver={"keep_rate": rate}, **SHORT)
    assert not set(df["case_id"]) & set(small_df["case_id"])     # other files, other ids
    for column in METRIC_COLUMNS:
        assert list(df[column]) == list(small_df[column]), column
    for _, row in df.iterrows():
        kept = em.load_run(out / row["file"])
        assert kept.meta["keep"] == "decimated" and kept.meta["keep_rate"] == rate
        model = em.load_model(IDLER).with_load_phase("T1", row["phase_T1"])
        full = em.simulate(model, SHORT["t_end"], window=SHORT["window"], record="window")
        rows = kept_samples(full.t, "decimated", rate)
        np.testing.assert_array_equal(kept.t, full.t[rows])
        np.testing.assert_array_equal(kept.velocities, full.velocities[rows])
        assert len(kept.t) <= rate * (kept.t[-1] - kept.t[0]) + 2
    cli = tmp_path / "cli"
    result = CliRunner().invoke(main, ["sweep", str(IDLER), "--phase", "T1=0", "--t-end",
                                       "0.03", "--keep-rate", "400", "--workers", "1", "-o",
                                       str(cli)])
    assert result.exit_code == 0, result.output
    files = list((cli / "cases").glob("*.h5"))
    assert len(files) == 1 and em.load_run(files[0]).meta["keep_rate"] == rate


@pytest.mark.parametrize("solver, message", [
    ({"keep_rate": 0.0}, "keep_rate must be > 0 samples/s, got 0.0"),
    ({"keep_rate": "fast"}, "keep_rate must be > 0 samples/s, got 'fast'"),
    ({"keep": "full", "keep_rate": 100.0}, "keep_rate applies to keep 'decimated' only, not "
                                           "'full'")])
def test_a_bad_keep_rate_is_refused(solver, message, tmp_path):
    with pytest.raises(SweepError, match="^" + message.replace("(", r"\(") + "$"):
        sweep(IDLER, phases=PHASES, out=tmp_path / "x", solver=solver, **SHORT)
    assert not (tmp_path / "x" / "cases").exists() or not any((tmp_path / "x" / "cases")
                                                              .iterdir())


@pytest.mark.parametrize("keep", ["decimated", "metrics"])
def test_a_run_for_a_small_file_has_the_energies_and_loads_of_its_kept_samples(keep):
    """simulate(keep=...) computes the energies and load torques only at the samples a file
    of that keep keeps (NaN elsewhere): what the file keeps is that of the full run, every
    series bit for bit but the energies' matrix products v M v and (q - q0) g, which BLAS
    may sum in another order for fewer rows: at most (nv + 1) eps of the sums of their
    terms' magnitudes (each of the nv + 1 roundings of a sum of nv products is within eps
    of the partial sum, itself within that sum of magnitudes)."""
    from engine_model.results import decimated, kept_samples
    from engine_model.system import build_system
    model = em.load_model(IDLER)
    full = em.simulate(model, SHORT["t_end"])
    small = em.simulate(model, SHORT["t_end"], keep=keep)
    rows = kept_samples(full.t, keep)
    assert 0 < len(rows) < len(full.t) and np.isfinite(small.kinetic_energy[rows]).all()
    others = np.setdiff1d(np.arange(len(full.t)), rows)
    for name in ("kinetic_energy", "potential_energy", "load_torques"):
        assert np.isnan(getattr(small, name)[others]).all(), name
    a, b = decimated(full, keep), decimated(small, keep)
    for name in ("t", "positions", "velocities", "accelerations", "deflections",
                 "deflection_rates", "deflection_accelerations", "forces", "states",
                 "work_in", "dissipated", "load_torques", "event_t", "event_velocity"):
        np.testing.assert_array_equal(getattr(b, name), getattr(a, name), err_msg=name)
    sys_ = build_system(model)
    eps = (sys_.nv + 1) * np.finfo(float).eps
    v, q = a.velocities, a.positions
    kinetic = eps * 0.5 * np.einsum("ni,ij,nj->n", np.abs(v), np.abs(sys_.mass_matrix), np.abs(v))
    gravity = eps * (np.abs(q - sys_.q0) @ np.abs(sys_.gravity_force))
    assert np.all(np.abs(b.kinetic_energy - a.kinetic_energy) <= kinetic)
    assert np.all(np.abs(b.potential_energy - a.potential_energy) <= gravity + eps * np.abs(
        a.potential_energy))


def test_a_bad_keep_of_simulate_is_refused():
    model = em.load_model(IDLER)
    with pytest.raises(em.EngineModelError, match=r"^unknown keep 'some'; choose one of "
                                                  r"full, decimated, metrics$"):
        em.simulate(model, SHORT["t_end"], keep="some")
    with pytest.raises(em.EngineModelError, match=r"^keep_rate must be > 0 samples/s, got "
                                                  r"0\.0$"):
        em.simulate(model, SHORT["t_end"], keep="decimated", keep_rate=0.0)
    with pytest.raises(em.EngineModelError, match=r"^keep_rate applies to keep 'decimated' "
                                                  r"only, not 'full'$"):
        em.simulate(model, SHORT["t_end"], keep_rate=100.0)
    with pytest.raises(em.EngineModelError, match=r"^a sink receives every sample: keep "
                                                  r"must be 'full'$"):
        em.simulate(model, SHORT["t_end"], keep="decimated", sink=lambda piece: None)
    with pytest.raises(em.EngineModelError, match=r"^keep_from applies to keep 'decimated' "
                                                  r"only, not 'metrics'$"):
        em.simulate(model, SHORT["t_end"], keep="metrics", keep_from=0.01)
    with pytest.raises(em.EngineModelError, match=r"^keep_from must be a time in s, got "
                                                  r"nan$"):
        em.simulate(model, SHORT["t_end"], keep="decimated", keep_from=float("nan"))


def test_keep_from_keeps_the_samples_from_its_start_and_the_file_says_so(tmp_path):
    """simulate(keep="decimated", keep_from=S) computes the energies at kept_samples' rows
    from S on and notes S; a file written with that S keeps those rows (and says keep_from
    S), one written for other rows is refused in one line (it would hold the NaN of the
    samples whose energies were not computed), nothing written."""
    from engine_model.results import kept_samples
    model = em.load_model(IDLER)
    start = 0.02
    run = em.simulate(model, SHORT["t_end"], keep="decimated", keep_from=start)
    rows = kept_samples(run.t, "decimated", None, start)
    assert run.meta["keep_from"] == start and run.t[rows[0]] >= start
    assert np.isfinite(run.kinetic_energy[rows]).all()
    assert np.isnan(run.kinetic_energy[run.t < start]).all()
    save_run(run, tmp_path / "tail.h5", keep="decimated", keep_from=start)
    back = em.load_run(tmp_path / "tail.h5")
    assert back.meta["keep_from"] == start
    np.testing.assert_array_equal(back.t, run.t[rows])
    np.testing.assert_array_equal(back.kinetic_energy, run.kinetic_energy[rows])
    with pytest.raises(em.EngineModelError, match=r"^the run's energies were computed for "
                                                  r"other samples than keep 'decimated' at "
                                                  r"2000 samples/s keeps: give the keep, "
                                                  r"keep_rate and keep_from that simulate "
                                                  r"was given$"):
        save_run(run, tmp_path / "all.h5", keep="decimated")
    assert [p.name for p in tmp_path.iterdir()] == ["tail.h5"]
    # the file's run written again from its own first sample: no start of its own to note
    save_run(back, tmp_path / "again.h5", keep="decimated")
    again = em.load_run(tmp_path / "again.h5")
    assert "keep_from" not in again.meta
    np.testing.assert_array_equal(again.t, back.t[kept_samples(back.t, "decimated")])


def test_a_metrics_only_record_keeps_the_ends_the_changes_and_the_impacts(tmp_path):
    run = em.simulate(em.load_model(IDLER), SHORT["t_end"])
    from engine_model.impact_table import impact_table
    table = impact_table(run, 0.2e-3)
    save_run(run, tmp_path / "m.h5", keep="metrics", impacts=table)
    back = em.load_run(tmp_path / "m.h5")
    assert back.meta["keep"] == "metrics"
    np.testing.assert_array_equal(back.t, run.t[[0, -1]])
    np.testing.assert_array_equal(back.velocities, run.velocities[[0, -1]])
    np.testing.assert_array_equal(back.event_velocity, run.event_velocity)
    again = load_impacts(tmp_path / "m.h5")
    for name, values in table.items():
        np.testing.assert_array_equal(again[name], values)


def sealed_both_ways(run, table, tmp_path):
    """The worker's case image sealed from what it wrote, and the same run written by
    save_run and sealed by reading every dataset back (how case files were sealed before)."""
    from engine_model.results import run_image
    from engine_model.sweep.casefile import seal, seal_written
    new = tmp_path / "new.h5"
    new.write_bytes(run_image(run, keep="decimated", impacts=table, finish=seal_written))
    old = tmp_path / "old.h5"
    save_run(run, old, keep="decimated", impacts=table)
    seal(old)
    return new, old


@pytest.mark.parametrize("which", ["idler", "contact-ratio pair"])
def test_a_case_sealed_in_memory_has_the_checksum_of_one_read_back(which, tree, tmp_path):
    """The checksum's definition (every dataset as h5py reads it back, in path order, and
    the record) is unchanged: the in-memory seal gives the file's data_sha256 exactly, files
    sealed the old way verify, and a changed value in the image is found. The pair has a
    stiffness variation (datasets in sub-groups), the idler strings, loads and impacts."""
    import dataclasses

    import h5py
    from test_gear_data_models import pair_model

    from engine_model.impact_table import impact_table
    from engine_model.sweep.casefile import CHECKSUM_ATTR, data_sha256, read_case_meta
    if which == "idler":
        run = em.simulate(em.load_model(IDLER), 0.02)
    else:
        run = em.simulate(em.load_model(pair_model(tree, 'stiffness_variation="contact_ratio"')),
                          2e-3)
        assert (run.parameters.contact_kvar_joint >= 0).any()
    table = impact_table(run, 1e-4, window=(0.0, float(run.t[-1])))
    if which == "idler":
        assert len(table["impact_time"]) > 0
    record = dict(case_id="c1", phases={"T1": 0.0}, note="ü")     # a non-ASCII string too
    run = dataclasses.replace(run, meta={**run.meta, "sweep_case": record})
    new, old = sealed_both_ways(run, table, tmp_path)
    with h5py.File(new, "r") as f, h5py.File(old, "r") as g:
        assert f.attrs[CHECKSUM_ATTR] == data_sha256(f) == data_sha256(g) == g.attrs[CHECKSUM_ATTR]
    for path in (new, old):
        assert read_case_meta(path, verify=True)["case_id"] == "c1"
    with h5py.File(new, "r+") as f:      # one value changed: no longer as sealed
        f["mesh_half_backlash"][0] += 1e-6
    with pytest.raises(em.errors.ResultFileError, match="damaged"):
        read_case_meta(new, verify=True)


def test_only_series_that_shrink_are_compressed(tmp_path):
    """A series is gzip'd exactly when a sample of it shrinks below COMPRESSED_SIZE (zeros
    do, random bytes do not), what is gzip'd is smaller than its bytes, and every series
    reads back bit for bit."""
    import h5py
    from engine_model.results import compresses
    rng = np.random.default_rng(7)
    assert compresses(np.zeros(5000, np.int8))
    assert not compresses(rng.integers(0, 2**63, 5000))     # random bytes do not shrink
    run = em.simulate(em.load_model(IDLER), 0.3)       # series of more than 4096 values
    save_run(run, tmp_path / "r.h5")
    back = em.load_run(tmp_path / "r.h5")
    with h5py.File(tmp_path / "r.h5") as f:
        assert f["mesh_state"].compression == "gzip"
        for name, attr in (("mesh_state", "states"), ("v", "velocities"), ("a", "accelerations")):
            ds, values = f[name], getattr(run, attr)
            assert values.size > 4096
            assert (ds.compression == "gzip") == compresses(values), name
            if ds.compression:
                assert ds.id.get_storage_size() < values.nbytes, name
            np.testing.assert_array_equal(getattr(back, attr), values)
