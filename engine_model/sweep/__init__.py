"""Phasing and speed sweeps: many runs of one model, resumable, locally or on a Dask cluster.

A sweep is a grid over the phases (deg) of named loads, over engine speed (rpm, for models
with one drive) and over any numeric attribute of a named element (``vary``: lists, or
distributions sampled from a seed), and stores each case's impact impulse per measured cycle. Each case is a new description (``GearTrain.with_load_phase``,
``with_speed``), simulated in a worker process that reads the model from the same path as
the driver and checks that every file it reads is the one the driver hashed; the worker
sends the sealed result back as HDF5 bytes and the driver, the only writer of the output
folder, stores it atomically as ``DIR/cases/<case-id>.h5``. The case id hashes the model file
and every file it references (by content), the case parameters, the solver settings and the
package version, so a re-run finds its finished cases (trusting only files whose checksum
verifies) and computes only the missing ones.

Modules, each with one job (each imports only those above it):
    variants  varied parameters (NAME.ATTR) and the case's description with them
    plan      grids, builds drawn from a seed, cases, case ids (no simulation, no files)
    casefile  the case file's record and checksum
    worker    one case: read, check the inputs, simulate within the time limit, rate
    store     the sweep folder: lock, resume, case files, failure records, summary
    backends  local worker processes (killed at their time limit, dying with the driver)
              and Dask
    driver    sweep(): the loop that feeds a backend and stores what comes back

The package is callable: ``engine_model.sweep(...)`` (the documented call, also after
``from engine_model import sweep``) is ``engine_model.sweep.sweep(...)``, the function of
driver, whose signature it shows. So the name ``sweep`` on engine_model stays this package
and ``import engine_model.sweep.worker as w`` works.
"""
from __future__ import annotations

import inspect
import sys
import types

from .backends import DaskBackend, LocalBackend, kill_grace, single_threaded_environment
from .casefile import read_case_meta
from .driver import AllCasesFailed, SweepInterrupted, SweepWarning, sweep
from .plan import (CASE_FORMAT_VERSION, ENGINE_CYCLE, MANIFEST_FORMAT, MANIFEST_VERSION,
                   RETRYABLE, SOLVER_KEYS, STATUSES, Case, Distribution, SweepError, SweepPlan,
                   case_id, case_model, parse_cycles, parse_phase_option, parse_values,
                   parse_vary_option, plan_sweep)
from .store import SUMMARY_METADATA_KEY, Store, read_summary
from .variants import VARIABLE, VaryError, vary_model
from .worker import (FAIL_ENV, HANG_ENV, THREAD_ENV, TRACE_ENV, InputsChanged, case_metrics,
                     run_case)

__all__ = ["sweep", "plan_sweep", "read_summary", "read_case_meta", "parse_values",
           "parse_phase_option", "parse_vary_option", "parse_cycles", "vary_model", "VaryError",
           "VARIABLE", "Distribution", "run_case", "case_metrics", "case_id", "case_model", "Case",
           "SweepPlan", "Store", "LocalBackend", "DaskBackend", "SweepError",
           "SweepInterrupted", "SweepWarning", "AllCasesFailed", "InputsChanged", "kill_grace",
           "single_threaded_environment", "FAIL_ENV", "HANG_ENV", "TRACE_ENV", "THREAD_ENV",
           "STATUSES", "RETRYABLE", "SOLVER_KEYS", "MANIFEST_FORMAT", "MANIFEST_VERSION",
           "CASE_FORMAT_VERSION", "ENGINE_CYCLE", "SUMMARY_METADATA_KEY"]

__signature__ = inspect.signature(sweep)    # what inspect.signature / help show for a call


class _CallablePackage(types.ModuleType):
    def __call__(self, *args, **kwargs):
        return self.sweep(*args, **kwargs)


sys.modules[__name__].__class__ = _CallablePackage
