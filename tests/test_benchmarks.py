"""engine_model.benchmarks: the stage-by-stage profile of a study case (tools/bench.py
--cases profile) runs the stages a sweep worker runs, on the same case."""
from __future__ import annotations

import engine_model as em
from engine_model import benchmarks

from conftest import URDF


def test_the_case_profile_runs_every_stage_of_a_study_case():
    prof = benchmarks.case_profile(URDF / "timing_train_i6.urdf", 2000, cycles=1, settle=0,
                                   repeat=1)
    assert set(prof["seconds"]) == {"load_model", "build_system", "pack", "integrate",
                                    "trim_assemble", "metrics", "write_hdf5"}
    assert all(s > 0 for s in prof["seconds"].values())
    assert prof["file_bytes"] <= 1_000_000          # issue 18: a case file by default
    model = em.load_model(URDF / "timing_train_i6.urdf", speed_rpm=2000)
    model.load("fip")
    run = em.simulate(model, prof["t_end"])
    assert prof["stats"]["nsteps"] == run.stats["nsteps"]
    assert prof["stats"]["contact_changes"] == run.stats["contact_changes"]
    assert sum(prof["work"][k] for k in prof["work"] if k.startswith("fev_")) == \
        prof["stats"]["nfev"]
