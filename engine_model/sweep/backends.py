"""Where cases run: local worker processes, or the workers of a Dask scheduler.

Both give the driver the same events from ``poll``: ("start", job) when a case begins
computing (the count of computations), ("done", job, record), ("crashed", job, message)
when its worker died under it, ("timeout", job, message) when it overran its time limit
and its worker was stopped, and ("requeue", job) for a job that was queued on a worker that
died and never started.
"""
from __future__ import annotations

import os
import time
from collections import deque
from dataclasses import dataclass, field

from .plan import SweepError, one_line
from .worker import THREAD_ENV, run_case, serve, timeout_message


WARM_UP_LIMIT = 300.0   # s a worker may take for its first compiled run (numba compiling)
JOBS_PER_WORKER = 2     # cases given to one worker (thread) at a time: one running, one queued


def kill_grace(case_timeout: float) -> float:
    """s beyond a case's time limit before its worker is stopped from outside: the solver
    stops itself at the limit, then builds the partial run's outputs (a few seconds at
    most); the grace is for what the solver cannot stop (a hang while reading files)."""
    return max(5.0, 0.5 * case_timeout)


def single_threaded_environment(start):
    """Call ``start()`` with THREAD_ENV set to 1 where the user set nothing (child processes
    inherit it), and restore the environment afterwards."""
    missing = [k for k in THREAD_ENV if k not in os.environ]
    os.environ.update({k: "1" for k in missing})
    try:
        return start()
    finally:
        for k in missing:
            os.environ.pop(k, None)


@dataclass
class _Slot:
    process: object
    conn: object
    jobs: deque = field(default_factory=deque)   # the first is running (once started)
    started: float | None = None                 # time.monotonic() of its start
    warming: bool = False                        # inside worker.warm_up
    startup: float = 0.0                         # s its warm_up took (not in the limit)


class LocalBackend:
    """Worker processes started with 'spawn' (never fork a process that holds Pinocchio
    objects or threads), one BLAS thread each, each fed through its own pipe with at most
    JOBS_PER_WORKER cases (one running, one queued: no wait for the driver between cases).
    A worker dies with the driver (worker.die_with_parent), and a worker whose case overruns
    its time limit by kill_grace is killed and replaced."""

    name = "local"

    def __init__(self, workers: int, case_timeout: float | None = None):
        import multiprocessing as mp
        self.ctx = mp.get_context("spawn")
        self.case_timeout = case_timeout
        self.failed_starts = 0      # workers in a row that died before starting a case
        self.slots = [self._start() for _ in range(workers)]

    def keep(self, workers: int) -> "LocalBackend":
        """Stop all but the first ``workers`` workers (before any case, so they hold
        nothing: a sweep with fewer missing cases than workers); returns self."""
        for slot in self.slots[workers:]:
            slot.process.kill()
        for slot in self.slots[workers:]:
            slot.process.join(timeout=10)
            slot.conn.close()
        self.slots = self.slots[:workers]
        return self

    def takes(self, pending: int) -> bool:
        """Whether a worker should get another case now, with ``pending`` cases left to
        give: an idle one always; a busy one (queued behind its running case) only while
        more are left than there are workers, so that at the end no case waits in one
        worker's queue while another worker idles."""
        least = min(len(s.jobs) for s in self.slots)
        return least == 0 or (least < JOBS_PER_WORKER and pending > len(self.slots))

    def _start(self) -> _Slot:
        mine, theirs = self.ctx.Pipe(duplex=True)
        process = self.ctx.Process(target=serve, args=(theirs, os.getpid()), daemon=True,
                                   name="engine-model-sweep-worker")
        single_threaded_environment(process.start)
        theirs.close()
        return _Slot(process, mine)

    def busy(self) -> int:
        return sum(len(s.jobs) for s in self.slots)

    def submit(self, job: dict) -> list:
        slot = min(self.slots, key=lambda s: len(s.jobs))
        slot.jobs.append(job)
        try:
            slot.conn.send(job)
        except OSError:     # the worker died: poll() replaces it and requeues the job
            pass
        return []

    def _replace(self, i: int, events: list, first: tuple[str, str]) -> None:
        """Kill worker i; its first job ends as ``first`` (an event), the others requeue."""
        slot = self.slots[i]
        if slot.process.is_alive():
            slot.process.kill()
        slot.process.join(timeout=10)
        slot.conn.close()
        jobs = list(slot.jobs)
        if jobs and slot.started is not None:
            kind, message = first
            events.append((kind, jobs.pop(0), message))
            self.failed_starts = 0
        else:
            self.failed_starts += 1
            if self.failed_starts > 3:
                raise SweepError(f"local worker processes die as they start (exit code "
                                 f"{slot.process.exitcode})")
        events.extend(("requeue", job) for job in jobs)
        self.slots[i] = self._start()

    def poll(self, timeout: float) -> list:
        from multiprocessing.connection import wait
        events: list = []
        ready = set(wait([s.conn for s in self.slots] + [s.process.sentinel
                                                           for s in self.slots], timeout))
        for i, slot in enumerate(self.slots):
            dead = False
            if slot.conn in ready or slot.process.sentinel in ready:
                try:
                    while slot.conn.poll():
                        message = slot.conn.recv()
                        kind = message[0]
                        if kind == "start":
                            slot.started, slot.startup = time.monotonic(), 0.0
                            self.failed_starts = 0
                            events.append(("start", slot.jobs[0]))
                        elif kind == "warming":
                            slot.warming = True
                        elif kind == "warmed":
                            slot.warming, slot.startup = False, message[1]
                        else:
                            slot.started = None
                            events.append(("done", slot.jobs.popleft(), message[1]))
                except (EOFError, OSError):
                    dead = True
                dead = dead or not slot.process.is_alive()
            if dead:
                code = slot.process.exitcode
                self._replace(i, events, ("crashed", f"the worker process died running this "
                                                     f"case (exit code {code})"))
            elif (self.case_timeout is not None and slot.started is not None
                  and time.monotonic() - slot.started > self.case_timeout
                  + kill_grace(self.case_timeout)
                  + (WARM_UP_LIMIT if slot.warming else slot.startup)):
                took = time.monotonic() - slot.started
                self._replace(i, events, ("timeout", timeout_message(
                    self.case_timeout, f"its worker process was killed after {took:.1f} s")))
        return events

    def close(self) -> None:
        """Let idle workers end, then kill what is left."""
        for slot in self.slots:
            try:
                slot.conn.send(None)
            except OSError:
                pass
        for slot in self.slots:
            slot.process.join(timeout=5 if not slot.jobs else 0)
        self.kill()

    def kill(self) -> None:
        for slot in self.slots:
            if slot.process.is_alive():
                slot.process.kill()
        for slot in self.slots:
            slot.process.join(timeout=10)
            slot.conn.close()
        self.slots = []


class DaskBackend:
    """An existing Dask distributed scheduler: tasks run ``run_case`` on its workers (which
    need engine_model installed and the model files at the same paths); results come back
    to this process, which writes them. A case's time limit is kept by the solver itself
    (simulate's time_limit); a case that does not answer within twice its limit plus
    2 kill_grace + WARM_UP_LIMIT + 30 s (it may wait behind one case on its worker) is
    given up as a timeout, but Dask cannot stop the thread that runs it."""

    name = "dask"

    def __init__(self, address: str, case_timeout: float | None = None):
        try:
            from dask.distributed import Client
        except ImportError:
            raise SweepError("a Dask scheduler needs dask[distributed] (pip install "
                             "'engine-model[distributed]')") from None
        try:
            self.client = Client(address, timeout="20s", set_as_default=False)
        except Exception as exc:
            raise SweepError(f"cannot connect to the Dask scheduler at {address}: "
                             f"{one_line(exc)}") from None
        threads = sum(self.client.nthreads().values()) or 1
        self.capacity = JOBS_PER_WORKER * threads
        self.case_timeout = case_timeout
        self.futures: dict = {}         # future -> (job, submitted at)

    def busy(self) -> int:
        return len(self.futures)

    def takes(self, pending: int) -> bool:
        return self.busy() < self.capacity      # Dask balances its own workers

    def submit(self, job: dict) -> list:
        key = f"engine-model-case-{job['case_id']}-{job['attempt']}-{os.getpid()}"
        future = self.client.submit(run_case, job, key=key, pure=False, retries=0)
        self.futures[future] = (job, time.monotonic())
        return [("start", job)]

    def poll(self, timeout: float) -> list:
        from dask.distributed import wait
        events: list = []
        try:
            done = wait(list(self.futures), timeout=timeout, return_when="FIRST_COMPLETED").done
        except Exception:       # the timeout, or a connection error: see what is done
            done = [f for f in self.futures if f.done()]
        for future in done:
            job, _ = self.futures.pop(future)
            try:
                events.append(("done", job, future.result()))
            except Exception as exc:
                kind = "crashed" if "KilledWorker" in type(exc).__name__ else "error"
                events.append((kind, job, one_line(exc)))
        if self.case_timeout is not None:
            limit = (2 * (self.case_timeout + kill_grace(self.case_timeout)) + WARM_UP_LIMIT
                     + 30.0)
            now = time.monotonic()
            for future, (job, t0) in list(self.futures.items()):
                if now - t0 > limit:
                    self.futures.pop(future)
                    future.cancel()
                    events.append(("timeout", job, timeout_message(
                        self.case_timeout, f"no answer from the Dask worker within "
                                           f"{limit:g} s")))
        return events

    def close(self) -> None:
        self.kill()

    def kill(self) -> None:
        for future in self.futures:
            future.cancel()
        self.futures.clear()
        self.client.close()
