"""Files in and out: table encodings, long tables (read once, kept small), the umask of
every written file, the simulate command's run options, and model paths that are not UTF-8."""
from __future__ import annotations

import hashlib
import os
import re
import stat
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner
from scipy.interpolate import CubicSpline

import engine_model as em
from engine_model import tables
from engine_model.cli import main
from engine_model.errors import EngineModelError, ModelWarning

from conftest import ROOT, URDF

COLUMNS = ("angle_deg", "torque_Nm")
ROWS = "0,1\n180,2\n360,1\n"


def cli(*args):
    result = CliRunner().invoke(main, [str(a) for a in args])
    return result.exit_code, result.stdout, result.stderr


def table_model(tree, content: bytes) -> tuple[Path, str]:
    """The backlash pair with its T1 table replaced by ``content``; (model, table as shown)."""
    (tree.root / "torques" / "t.csv").write_bytes(content)
    path = tree.variant("gear_pair_backlash.urdf", "bad.urdf", ("generic_t1.csv", "t.csv"))
    return path, os.path.normpath(path.parent / "../torques/t.csv")


# --- encodings ---------------------------------------------------------------------------
@pytest.mark.parametrize("content, message", [
    # a degree sign written by a Latin-1 editor: byte 0xb0, line 3, after "180"
    ("angle_deg,torque_Nm\n0,1\n180\xb0,2\n360,1\n".encode("latin-1"),
     "3: not UTF-8 text: byte 0xb0 (Latin-1 or another 8-bit encoding?) in column 4; save "
     "the table as UTF-8"),
    # UTF-16 without a byte-order mark: 'a' then NUL
    (f"{','.join(COLUMNS)}\n{ROWS}".encode("utf-16-le"),
     "1: not UTF-8 text: a NUL byte (UTF-16 without a byte-order mark?) in column 2; save the "
     "table as UTF-8"),
    # a byte-order mark and then an odd byte count
    (b"\xff\xfe" + f"{','.join(COLUMNS)}\n{ROWS}".encode("utf-16-le")[:-1],
     " not valid UTF-16 text after its byte-order mark (save the table as UTF-8)"),
])
def test_a_table_in_another_encoding_is_one_line_with_its_place(tree, content, message):
    path, shown = table_model(tree, content)
    code, out, err = cli("check", path)
    assert err == f"engine-model: error: {shown}:{message}\n"
    assert code == 2 and "Traceback" not in out + err


@pytest.mark.parametrize("encoding", ["utf-8-sig", "utf-16", "utf-16-be"])
def test_a_table_with_a_byte_order_mark_reads_as_its_utf8_twin(tree, encoding):
    """Excel writes a UTF-8 byte-order mark, Windows tools UTF-16 with one: the mark says
    the encoding unambiguously, so the table is read (the same numbers as in UTF-8)."""
    text = f"{','.join(COLUMNS)}\n{ROWS}"
    data = text.encode(encoding)
    if encoding == "utf-16-be":
        data = b"\xfe\xff" + data
    twin, marked = tree.root / "twin.csv", tree.root / "marked.csv"
    twin.write_text(text)
    marked.write_bytes(data)
    a = tables.read_periodic_table(twin, COLUMNS, "twin.csv")
    b = tables.read_periodic_table(marked, COLUMNS, "marked.csv")
    assert np.array_equal(a.values, b.values) and np.array_equal(a.knots, b.knots)
    assert b.sha256 == hashlib.sha256(data).hexdigest()      # the bytes as they are on disk


# --- the fast reader and the checking reader agree ---------------------------------------
@pytest.mark.parametrize("body", [
    "0,1.5\n90,-2e-3\n180,7\n360,1.5\n",
    "0,1.5\r\n90,-2e-3\r\n180,7\r\n360,1.5\r\n",          # Windows line ends
    "0 , 1.5\n\n90,  -2e-3\n   \n180,7\n360,1.5",         # spaces, blank lines, no last \n
    '"0","1.5"\n90,-2e-3\n180,7_0\n360,1.5\n',            # quotes, an underscore (float())
])
def test_every_table_form_gives_the_numbers_float_gives(tmp_path, body):
    """numpy's reader takes the plain forms, the row-by-row reader the others; either way
    each value is float() of its text, bit for bit."""
    path = tmp_path / "t.csv"
    path.write_text("angle_deg,torque_Nm\n" + body, newline="")
    table = tables.read_periodic_table(path, COLUMNS, "t.csv")
    cells = [line.replace('"', "").split(",") for line in body.splitlines() if line.strip()]
    expected = np.array([[float(a), float(y)] for a, y in cells])
    assert np.array_equal(table.values, expected[:, 1])
    assert np.array_equal(table.angle_rad, np.radians(expected[:, 0]))


def test_random_decimals_read_bit_for_bit_as_float_reads_them(tmp_path):
    """17-digit decimals (the hardest to round): the C reader must agree with float()."""
    rng = np.random.default_rng(7)
    values = [f"{v:.17g}" for v in rng.normal(0, 1e3, 4000) * 10.0 ** rng.integers(-30, 30, 4000)]
    values[-1] = values[0]
    angles = [f"{a:.17g}" for a in np.linspace(0, 720, len(values))]
    path = tmp_path / "t.csv"
    path.write_text("angle_deg,torque_Nm\n" + "".join(f"{a},{v}\n" for a, v in zip(angles, values)))
    table = tables.read_periodic_table(path, COLUMNS, "t.csv")
    assert np.array_equal(table.values, [float(v) for v in values])


def test_errors_name_the_physical_line_with_blank_lines_above(tree):
    path, shown = table_model(tree, b"angle_deg,torque_Nm\n\n0,1\n\n180,nan\n360,1\n")
    code, out, err = cli("check", path)
    assert err == f"engine-model: error: {shown}:5: non-finite value: '180,nan'\n"


# --- long tables: read once per process, kept small --------------------------------------
def test_a_table_is_read_once_per_content_and_again_when_it_changes(tmp_path):
    path = tmp_path / "t.csv"
    path.write_text("angle_deg,torque_Nm\n" + ROWS)
    first = tables.read_periodic_table(path, COLUMNS, "t.csv")
    again = tables.read_periodic_table(path, COLUMNS, "t.csv")
    assert again.coefficients is first.coefficients         # not parsed a second time
    assert first.sha256 == tables.file_digest(path) == hashlib.sha256(path.read_bytes()).hexdigest()
    # the same size, the same mtime (ns): only the content tells the change
    before = path.stat()
    path.write_text("angle_deg,torque_Nm\n" + ROWS.replace("180,2", "180,3"))
    os.utime(path, ns=(before.st_atime_ns, before.st_mtime_ns))
    assert path.stat().st_size == before.st_size and path.stat().st_mtime_ns == before.st_mtime_ns
    changed = tables.read_periodic_table(path, COLUMNS, "t.csv")
    assert list(changed.values) == [1.0, 3.0, 1.0]
    assert changed.sha256 == tables.file_digest(path) != first.sha256


def test_a_table_longer_than_the_spline_resolves_is_resampled_with_its_deviation(tmp_path):
    """f = 40 + 10 sin(200 theta) on 2 * 65536 intervals: resampled to 65536 even intervals.
    The odd rows fall mid-interval, so the deviation is the spline's own interpolation error,
    bounded by (5/384) h^4 max|f''''| (Hall & Meyer 1976) = (5/384) h^4 10 * 200^4 with
    h = 2 pi / 65536 rad: 1.76e-8 N m. The grid values come from the rows by linear
    interpolation; the grid points are even rows up to a rounding of the angle, adding at
    most max|f'| * 1 ulp(360 deg) = 2000 * 1e-15 N m, negligible."""
    n = 2 * tables.MAX_INTERVALS
    angle = np.linspace(0.0, 360.0, n + 1)
    torque = 40 + 10 * np.sin(200 * np.radians(angle))
    torque[-1] = torque[0]
    path = tmp_path / "long.csv"
    path.write_text("angle_deg,torque_Nm\n" + "".join(f"{a!r},{y!r}\n" for a, y in zip(angle.tolist(), torque.tolist())))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        table = tables.read_periodic_table(path, COLUMNS, "long.csv")
    assert table.knots.shape == (tables.MAX_INTERVALS + 1,)
    assert table.coefficients.shape == (4, tables.MAX_INTERVALS)
    # independently: scipy's periodic spline on the same grid, evaluated at every row
    grid = np.linspace(0.0, 360.0, tables.MAX_INTERVALS + 1)
    values = np.interp(grid, angle, torque)
    spline = CubicSpline(np.radians(grid), values, bc_type="periodic")
    deviation = np.max(np.abs(spline(np.radians(angle)) - torque))
    h = 2 * np.pi / tables.MAX_INTERVALS
    assert 0 < deviation <= 5 / 384 * h ** 4 * 10 * 200.0 ** 4
    assert len(caught) == 1 and caught[0].category is ModelWarning
    # the numbers as printed (3 and 2 digits): within half a unit of their last digit, at
    # most 5e-3 and 5e-2 relative; the two evaluations differ by ~1e-15 N m, nothing here
    said = re.fullmatch(
        rf"long\.csv: {n + 1} rows resampled to {tables.MAX_INTERVALS + 1} evenly spaced knots "
        r"\(what the spline resolves, see docs/model-format\.md#tables\); largest deviation "
        r"from the rows (\S+) \((\S+) of the value range\)", str(caught[0].message))
    assert said, str(caught[0].message)
    assert float(said[1]) == pytest.approx(deviation, rel=5e-3)
    assert float(said[2]) == pytest.approx(deviation / np.ptp(values), rel=5e-2)
    # a table within the limit keeps its rows as knots
    short = tmp_path / "short.csv"
    short.write_text("angle_deg,torque_Nm\n" + ROWS)
    assert np.array_equal(tables.read_periodic_table(short, COLUMNS, "s").knots,
                          np.radians([0.0, 180.0, 360.0]))


MEMORY_PROBE = """
import resource, sys, warnings
from pathlib import Path
from engine_model.tables import read_periodic_table
warnings.simplefilter("ignore")
before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
read_periodic_table(Path(sys.argv[1]), ("angle_deg", "torque_Nm"), "t")
print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - before)
"""


def test_reading_a_million_rows_costs_a_few_times_the_file(tmp_path):
    """Peak memory of reading 1e6 rows, in a fresh process (ru_maxrss, kB). What it needs:
    the file's bytes (1x), numpy's parsed (n, 2) float64 (16 B a row, 0.7x of these 23-byte
    rows; its growth may double it), the two columns (0.7x) and 2^16-row slices: under 4x.
    A list of rows as Python floats (the former reader) takes >= 300 B a row, 13x."""
    angle = np.linspace(0.0, 720.0, 1_000_001)
    torque = np.round(37 + 10 * np.sin(np.radians(angle)), 9)
    torque[-1] = torque[0]
    path = tmp_path / "big.csv"
    with open(path, "w") as f:
        f.write("angle_deg,torque_Nm\n")
        np.savetxt(f, np.column_stack([angle, torque]), fmt="%.10g", delimiter=",")
    probe = subprocess.run([sys.executable, "-c", MEMORY_PROBE, str(path)], capture_output=True,
                           text=True, env={**os.environ, "PYTHONPATH": str(ROOT)}, check=True)
    peak = int(probe.stdout) * 1024
    assert peak < 4 * path.stat().st_size, (peak, path.stat().st_size)


# --- the umask --------------------------------------------------------------------------
@pytest.fixture(params=[0o022, 0o027], ids=["umask022", "umask027"])
def umask(request):
    old = os.umask(request.param)
    try:
        yield request.param
    finally:
        os.umask(old)


def mode(path: Path) -> int:
    return stat.S_IMODE(path.stat().st_mode)


def test_result_files_and_pages_honour_the_umask(tmp_path, umask):
    out = tmp_path / "run.h5"
    code, _, err = cli("simulate", URDF / "gear_pair_backlash.urdf", "--t-end", "0.002",
                       "-o", out)
    assert code == 0, err
    assert mode(out) == 0o666 & ~umask
    run = em.load_run(out)
    csv_out = tmp_path / "response.csv"
    assert cli("analytic", URDF / "gear_pair_linear.urdf", "-o", csv_out)[0] == 0
    assert mode(csv_out) == 0o666 & ~umask
    pytest.importorskip("meshcat")
    page = em.export_html(run, tmp_path / "page.html")
    assert mode(page.path) == 0o666 & ~umask


# --- the simulate command: the API's run options -------------------------------------
def speed_pair(tree) -> Path:
    """The backlash pair driven at 600 rpm (thesis speed ratio 2) with a gear-2 load table
    per speed: 26.72 N m + A cos(4 theta), A = 2 N m at 600 rpm, 5 N m at 1200 rpm."""
    for rpm, amplitude in ((600, 2.0), (1200, 5.0)):
        angle = np.arange(0, 361, 5.0)
        torque = 26.72 + amplitude * np.cos(4 * np.radians(angle))
        torque[-1] = torque[0]
        (tree.root / "torques" / f"t2_{rpm}.csv").write_text(
            "angle_deg,torque_Nm\n" + "".join(f"{a:g},{y!r}\n" for a, y in zip(angle.tolist(), torque.tolist())))
    return tree.variant(
        "gear_pair_backlash.urdf", "speed.urdf",
        ('<em:load name="T1" joint="gear1_rot" file="../torques/generic_t1.csv" scale="1"/>',
         '<em:drive joint="gear1_rot" speed_rpm="-600"/>'),
        ('<em:load name="T2" joint="gear2_rot" torque="26.72"/>',
         '<em:load name="T2" joint="gear2_rot" file="../torques/t2_{rpm}.csv"/>'),
        ('velocity="-125.664"', 'velocity="-62.83185307179586"'),
        ('velocity="62.831"', 'velocity="31.41592653589793"'))


@pytest.mark.parametrize("options, api", [
    (["--speed", "1200", "--t-end", "0.01"], dict(speed_rpm=1200, t_end=0.01)),
    (["--cycles", "0.1"], dict(cycles=0.1)),
    (["--cycles", "0.05", "--settle", "0.05"], dict(cycles=0.05, settle=0.05)),
    (["--initial", "static", "--t-end", "0.01"], dict(initial="static", t_end=0.01)),
    (["--speed", "1200", "--cycles", "0.1", "--settle", "0.1", "--record", "window"],
     dict(speed_rpm=1200, cycles=0.1, settle=0.1, record="window")),
])
def test_simulate_command_runs_what_the_api_runs(tree, tmp_path, options, api):
    model = speed_pair(tree)
    out = tmp_path / "run.h5"
    code, _, err = cli("simulate", model, *options, "-o", out)
    assert code == 0, err
    got, want = em.load_run(out), em.simulate(em.load_model(model), **api)
    assert got.meta["window"] == want.meta["window"]
    assert got.meta["speed_rpm"] == want.meta["speed_rpm"]
    for name in ("t", "positions", "velocities", "forces", "event_t"):
        assert np.array_equal(getattr(got, name), getattr(want, name)), name


@pytest.mark.parametrize("options, api", [
    (["--record", "last"], dict(t_end=0.01, record="last")),
    (["--initial", "rest"], dict(t_end=0.01, initial="rest")),
    (["--cycles", "1", "--t-end", "0.1"], dict(cycles=1, t_end=0.1)),
    (["--cycles", "1", "--settle", "-1"], dict(cycles=1.0, settle=-1.0)),
    (["--speed", "900"], dict(t_end=0.1, speed_rpm=900)),
    (["--speed", "-5"], dict(t_end=0.1, speed_rpm=-5.0)),
])
def test_simulate_command_refuses_what_the_api_refuses_in_its_words(tree, tmp_path, options,
                                                                    api):
    model = speed_pair(tree)
    with pytest.raises(EngineModelError) as info:
        em.simulate(em.load_model(model), **api)
    out = tmp_path / "run.h5"
    code, out_text, err = cli("simulate", model, *options, "-o", out)
    assert err == f"engine-model: error: {info.value}\n"
    assert code == 2 and not out.exists() and "Traceback" not in out_text + err


def test_an_output_that_cannot_be_written_is_refused_before_computing(tmp_path, monkeypatch):
    monkeypatch.setattr(sys.modules["engine_model.simulate"], "simulate",
                        lambda *a, **k: pytest.fail("computed a run it cannot save"))
    out = tmp_path / "missing" / "run.h5"
    code, _, err = cli("simulate", URDF / "gear_pair_backlash.urdf", "-o", out)
    assert err == f"engine-model: error: cannot write '{out}': No such file or directory\n"
    assert code == 2


# --- model paths that are not UTF-8 ------------------------------------------------------
def test_a_model_path_with_a_non_utf8_byte_runs_saves_and_reads_back(tree, tmp_path):
    """b'\\xff' in the folder and file name (a Latin-1 name on a UTF-8 system): the run is
    saved, the result file gives the same path back, and the model loads from it (as the
    viewer does); the output file name may hold the byte too."""
    folder = os.fsdecode(bytes(tree.root) + b"/urdf/t\xffree")
    os.mkdir(folder)
    model = Path(folder) / os.fsdecode(b"p\xffair.urdf")
    text = (URDF / "gear_pair_backlash.urdf").read_text()
    model.write_text(text.replace("../torques/", "../../torques/"))
    out = tmp_path / os.fsdecode(b"r\xffun.h5")
    code, stdout, err = cli("simulate", model, "--t-end", "0.002", "-o", out)
    assert code == 0, err
    run = em.load_run(out)
    assert os.fsencode(run.meta["model_path"]) == os.fsencode(str(model))
    assert os.fsencode(run.meta["model_file"]) == os.fsencode(str(model.resolve()))
    again = em.simulate(em.load_model(run.meta["model_file"]), t_end=0.002)
    assert np.array_equal(again.positions, run.positions)


def test_a_sweep_of_a_non_utf8_model_path_writes_files_under_the_umask(tree, tmp_path):
    """The sweep's case files, summary and manifest go through the same atomic writer: under
    umask 027 every file is 0640; the cases of a model path holding b'\\xff' are all 'ok'
    (they were all 'error' when the save could not encode the path)."""
    pytest.importorskip("pyarrow")
    model = Path(os.fsdecode(bytes(tree.root) + b"/urdf/p\xffair.urdf"))
    model.write_text((URDF / "gear_pair_backlash.urdf").read_text())
    out = tmp_path / os.fsdecode(b"sw\xffeep")
    old = os.umask(0o027)
    try:
        summary = em.sweep(model, phases={"T1": [0.0, 90.0]}, t_end=0.002, out=out, workers=1,
                           progress=False)
    finally:
        os.umask(old)
    assert list(summary["status"]) == ["ok", "ok"]
    files = [p for p in out.rglob("*") if p.is_file()]
    assert len(files) >= 5                  # 2 cases, summary.parquet/.csv, sweep.json
    assert {p.name: mode(p) for p in files} == {p.name: 0o640 for p in files}
