"""Long runs in bounded memory: ``simulate_to_file`` integrates into a result file in
chunks (simulate's sink), keeps what ``keep`` asks (results.KEEPS), and computes the impact
table, the impact impulse per cycle and the energy balance on the way.

Memory holds one chunk of samples (CHUNK_ROWS), the samples since the last time whose
impacts are all final (an impact's impulse needs the samples up to ARCT after it) and the
impact table, whatever the run's length. The integration is the one ``simulate`` does (the
chunks do not change it), so the file's samples are those of ``simulate`` itself.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .errors import SolverError
from .impact_table import empty_table, impact_table, join_tables, table_metrics
from .rattle import ARCT_DEFAULT, F_MIN_DEFAULT, V_MIN_DEFAULT, RattleSettings
from .results import EVENT_SERIES, StreamedRunFile, sample_fields
from .run import Run
from .simulate import simulate

# samples per chunk: the reference engine's 100 cycles peaked 11 MB lower with 256 than with
# 1024 (a chunk's Run and its temporaries, and the heap they fragment), in the same time
CHUNK_ROWS = 256
JOIN_PARTS = 64       # impact-table pieces joined into one block (a piece's objects: ~1 kB)


def join_runs(a: Run, b: Run) -> Run:
    """The samples and contact changes of ``b`` after those of ``a`` (its consecutive
    piece); the rest is ``b``'s."""
    return dataclasses.replace(b, **{name: np.concatenate([getattr(a, name), getattr(b, name)])
                                     for name in dict.fromkeys(sample_fields(a) + sample_fields(b))}
                               | {name: np.concatenate([getattr(a, name), getattr(b, name)])
                                  for name in EVENT_SERIES})


def tail_from(run: Run, t0: float) -> Run:
    """``run`` from its last sample at or before ``t0`` on (both samples of a contact
    change at that time, and the contact changes from then on: run_assembly.trim)."""
    i = max(int(np.searchsorted(run.t, t0, side="right")) - 1, 0)
    i = int(np.searchsorted(run.t, run.t[i], side="left"))
    keep = run.event_t >= run.t[i]
    # copies: a view would keep the whole of ``run`` alive until the next piece
    return dataclasses.replace(run, **{name: getattr(run, name)[i:].copy()
                                       for name in sample_fields(run)},
                               **{name: getattr(run, name)[keep] for name in EVENT_SERIES})


class OnTheFlyMetrics:
    """The impact table and the energy balance of a run given piece by piece. The impacts
    starting before (end of the samples so far) - ARCT are final: their impulse window and
    the contact's end (if it is shorter) lie in the samples seen. ``tail`` keeps the samples
    from the last sample before that time on. The table's rows are kept as the pieces made
    them, every JOIN_PARTS of those joined into a block, and the blocks joined in ``table``
    (each row is copied twice, not the whole table at every piece)."""

    def __init__(self, arct: float):
        self.arct = float(arct)
        self.blocks = [empty_table(arct)]
        self.parts = []
        self.tail = None
        self.done = -np.inf        # impacts before this time are in the table
        self.first = None          # energy, work and dissipation at the first sample
        self.balance_max = 0.0     # J: largest |energy balance error| so far

    def __repr__(self) -> str:
        impacts = sum(len(part["impact_time"]) for part in self.blocks + self.parts)
        return f"OnTheFlyMetrics({impacts} impacts up to t = {self.done:.6g} s)"

    @property
    def table(self) -> dict:
        """The impact table so far (joined when asked)."""
        self.blocks, self.parts = [join_tables(*self.blocks, *self.parts)], []
        return self.blocks[0]

    def add(self, piece: Run, final: bool = False) -> dict:
        """Take the next piece; returns the rows it made final (an impact table)."""
        if len(piece.t):
            energy = piece.kinetic_energy + piece.potential_energy
            if self.first is None:
                self.first = (energy[0], piece.work_in[0], piece.dissipated[0])
            e0, w0, d0 = self.first
            error = (energy - e0) - (piece.work_in - w0) + (piece.dissipated - d0)
            self.balance_max = max(self.balance_max, float(np.max(np.abs(error))))
        run = piece if self.tail is None else join_runs(self.tail, piece)
        end = float(run.t[-1])
        upto = end if final else end - self.arct
        start = max(self.done, float(run.t[0]))
        rows = empty_table(self.arct)
        if upto > start:
            rows = impact_table(run, self.arct, window=(start, upto))
            self.parts.append(rows)
            if len(self.parts) == JOIN_PARTS:
                self.blocks.append(join_tables(*self.parts))
                self.parts = []
            self.done = upto
        self.tail = tail_from(run, max(self.done, float(run.t[0])))
        return rows

    def energy(self, last: Run) -> dict:
        """The energy balance of the run so far (J), ``last`` its final piece."""
        return dict(balance_error_max=self.balance_max,
                    kinetic_energy=float(last.kinetic_energy[-1]),
                    potential_energy=float(last.potential_energy[-1]),
                    work_in=float(last.work_in[-1]), dissipated=float(last.dissipated[-1]))


@dataclass(frozen=True)
class StreamedRun:
    """What ``simulate_to_file`` wrote: the file, the run's status and message, its solver
    statistics and its metrics (as the file's ``metrics`` attribute holds them)."""
    path: Path
    status: int
    message: str
    stats: dict = field(repr=False)
    metrics: dict = field(repr=False)

    def summary(self) -> str:
        m, s = self.metrics, self.stats
        w0, w1 = m["window"]
        lines = [f"status: {'ok' if self.status == 0 else 'FAILED'}: {self.message}",
                 f"{s['nsteps']} steps, {s['contact_changes']} contact changes in "
                 f"{s['wall_time']:.3f} s wall",
                 f"impact impulse over {w0:.6g} .. {w1:.6g} s (ARCT = "
                 f"{m['settings']['arct'] * 1e3:g} ms, v_min = {m['settings']['v_min']:g} m/s, "
                 f"f_min = {m['settings']['f_min']:g} N):",
                 f"{'mesh':<16}{'impulse (N s)':>16}{'impacts':>9}"]
        for name, value in m["impulse"].items():
            lines.append(f"{name:<16}{value:>16.6g}{m['counts'][name]:>9d}")
        lines.append(f"energy balance error: {m['energy']['balance_error_max']:.3g} J at most")
        return "\n".join(lines)

    def __repr__(self) -> str:
        total = self.metrics.get("impulse", {}).get("total", float("nan"))
        return (f"StreamedRun({self.path}, status {self.status}: {self.message}; total impact "
                f"impulse {total:.6g} N s)")


def simulate_to_file(model, output: str | Path, *, keep: str = "full",
                     output_rate: float | None = None, arct: float = ARCT_DEFAULT,
                     v_min: float = V_MIN_DEFAULT, f_min: float = F_MIN_DEFAULT,
                     chunk_rows: int = CHUNK_ROWS, check: bool = True,
                     **simulate_args) -> StreamedRun:
    """``simulate(model, **simulate_args)`` written to ``output`` (HDF5, format 3) while it
    runs, in memory bounded by ``chunk_rows``. ``keep``: "full" (every sample), "decimated"
    (at most ``output_rate`` samples/s, default results.DECIMATED_RATE; the contact
    changes all), "metrics" (the first and last samples). Always written: every contact
    change, the impact table (ARCT ``arct``), and ``metrics``: the impact impulse and counts
    (v_min, f_min) over the run's window and per engine cycle (with ``cycles``), and the
    energy balance. ``output_rate`` is the file's: the integration records every step, for
    the metrics. A failed run is written too (status -1); with ``check`` it then raises
    SolverError after the file is closed."""
    from .atomic import check_writable
    from .results import check_keep
    output = Path(output)
    settings = RattleSettings(arct, v_min, f_min)
    check_keep(keep, output_rate)
    check_writable(output)
    writer = StreamedRunFile(output, keep, output_rate, settings.arct)
    metrics = OnTheFlyMetrics(settings.arct)

    def take(piece: Run) -> None:
        writer.append(piece)
        writer.append_impacts(metrics.add(piece))
    try:
        final = simulate(model, check=False, sink=take, chunk_rows=chunk_rows,
                         **simulate_args)
        writer.append_impacts(metrics.add(final, final=True))
        window = final.meta["window"]
        cycles = simulate_args.get("cycles")
        result = table_metrics(metrics.table, final.mesh_names, final.parameters.contact_kind,
                               {k: v for k, v in settings.as_dict().items() if k != "window"},
                               window, cycles)
        result["energy"] = metrics.energy(final)
        result["window"] = list(window)
        final = dataclasses.replace(final, meta={**final.meta, "metrics": result})
        writer.finish(final)
    except BaseException as exc:
        writer.crashed(exc)
        raise
    if check and final.status != 0:
        raise SolverError(final.message, None, None)
    return StreamedRun(output, final.status, final.message, final.stats.as_dict(), result)
