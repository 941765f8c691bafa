"""validation/report.md from the cases' results: a table of every figure of merit (value,
tolerance, pass/fail), then one section per case with its figures and notes."""
from __future__ import annotations

import platform
import subprocess
from pathlib import Path

from .common import CaseResult, fmt


def _commit(root: Path) -> str:
    try:
        out = subprocess.run(["git", "-C", str(root), "rev-parse", "--short", "HEAD"],
                             capture_output=True, text=True, timeout=10)
        dirty = subprocess.run(["git", "-C", str(root), "status", "--porcelain"],
                               capture_output=True, text=True, timeout=10)
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    if out.returncode != 0:
        return "unknown"
    return out.stdout.strip() + (" (with uncommitted changes)" if dirty.stdout.strip() else "")


def _cell(text: str) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")


def write_report(results: list[CaseResult], out_dir: Path, command: str, wall_time: float,
                 root: Path, light: bool = False) -> Path:
    import numpy
    import scipy

    import engine_model
    out_dir.mkdir(parents=True, exist_ok=True)
    merits = [m for r in results for m in r.merits]
    passed = sum(m.passed for m in merits)
    lines = [
        "# engine_model validation report",
        "",
        "The thesis' figures (a master's thesis on a 12.7 l diesel's timing gear train, "
        "digest in `../shared/notes/thesis-digest.md`) and the Kahraman & Singh (1990) "
        "benchmark, reproduced by engine_model and compared with independent references. "
        "What each case compares and why each tolerance is what it is: "
        "[docs/validation.md](../docs/validation.md).",
        "",
        f"Regenerate: `{command}` (this run: {wall_time / 60:.1f} min"
        + (", the light variant of the tests" if light else "") + ").",
        "",
        f"engine_model {engine_model.__version__}, commit {_commit(root)}; Python "
        f"{platform.python_version()}, numpy {numpy.__version__}, scipy {scipy.__version__}.",
        "",
        f"**{passed} of {len(merits)} figures of merit pass"
        + (".**" if passed == len(merits) else f"; {len(merits) - passed} FAIL.**"),
        "",
        "## Figures of merit",
        "",
        "| case | figure | quantity | compared with | value | tolerance | result |",
        "|---|---|---|---|---|---|---|",
    ]
    for m in merits:
        unit = f" {m.unit}" if m.unit else ""
        lines.append(f"| {m.case} | {_cell(m.figure)} | {_cell(m.quantity)} | "
                     f"{_cell(m.reference)} | {fmt(m.value)}{unit} | "
                     f"{_cell(m.tolerance_text())}{unit} | "
                     f"{'pass' if m.passed else '**FAIL**'} |")
    for number, r in enumerate(results, 1):
        lines += ["", f"## {number}. {r.title}", "", r.summary, ""]
        for f in r.figures:
            lines += [f"![{f.caption}]({f.file})", "", f"*{f.caption}*", ""]
        for note in r.notes:
            lines += [note, ""]
        lines.append(f"Case wall time: {r.wall_time:.1f} s.")
    path = out_dir / "report.md"
    path.write_text("\n".join(lines).rstrip() + "\n")
    return path
