"""Plots an engineer reads (issue 16): the Campbell diagram's lines at the orders the model's
tables and teeth contain, mode shapes that say what they leave out, run plots against time
or crank angle with the flanks coloured and the impact counts of ``rattle``.

The Campbell orders are derived here independently of engine_model.orders: each table's
spectrum is the DFT of its CSV rows (evenly spaced, the last row repeating the first), a
table of period P degrees holding orders k 360/P per revolution of its joint; the dominant
harmonics by the documented rule (>= 10 % of the largest, at most 3). The speed ratios are
the model file's own initial speeds (|omega_joint| / |omega_crank|). The rows (1 deg apart)
and the engine's periodic spline agree on harmonics far below the row spacing, and the
nearest competing harmonic is >= 7 points of share away from each threshold (crank speed:
order 9 at 3.6 % against 10 %; FIP: 4th-strongest 23 % against the 3rd 31 %; gas: 76 %
against 89 %), so the rule picks the same harmonics from either.
"""
from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

import engine_model as em
from engine_model.analytic import campbell_figure, mode_figure, mode_plot
from engine_model.cli import main
from engine_model.plots import plot_run
from engine_model.rattle import impacts, rattle_report
from engine_model.results import save_run

ROOT = Path(__file__).resolve().parents[1]
I6 = ROOT / "urdf" / "timing_train_i6.urdf"


def dominant_row_orders(csv: Path, share=0.1, count=3) -> list[float]:
    data = np.loadtxt(csv, delimiter=",", skiprows=1)
    period = data[-1, 0] - data[0, 0]                    # degrees
    values = data[:-1, 1]
    amplitude = 2 * np.abs(np.fft.rfft(values))[1:len(values) // 2] / len(values)
    strongest = np.argsort(-amplitude)[:count]
    return sorted((k + 1) * 360.0 / period for k in strongest
                  if amplitude[k] >= share * amplitude.max())


def png_pixels(path: Path) -> np.ndarray:
    from matplotlib.image import imread
    return imread(path)[..., :3]


def assert_real_png(path: Path, min_size=(400, 300)):
    """A PNG of at least min_size pixels whose content is not blank: more than 1 % of its
    pixels are not background white, and it holds more than two colours."""
    assert path.is_file() and path.stat().st_size > 5_000
    pixels = png_pixels(path)
    assert pixels.shape[1] >= min_size[0] and pixels.shape[0] >= min_size[1]
    ink = np.any(pixels < 0.95, axis=-1).mean()
    assert ink > 0.01
    assert len(np.unique(pixels.reshape(-1, 3), axis=0)) > 2


def test_campbell_lines_sit_at_the_orders_of_the_tables_and_teeth(tmp_path):
    model = em.load_model(I6)
    v0 = dict(model.initial_velocity)
    crank = abs(v0["crank_rot"])
    ratio = {name: abs(w) / crank for name, w in v0.items()}
    torques = ROOT / "torques"
    expected = {}                                          # order -> names on the line
    drive = dominant_row_orders(torques / "crank_speed_1200.csv")
    assert drive == [3.0, 6.0]                             # the inline six's firing orders
    for k in drive:
        expected.setdefault(round(k, 9), set()).add("crank_rot")
    teeth = {g.link: g.teeth for g in model.gears}
    parent = {j.child: j for j in model.bodies.joints}

    def gear_ratio(link):        # the rotations up to the root add (a gear on a hub spring)
        total = 0.0
        while link in parent:
            j = parent[link]
            total += np.sign(v0.get(j.name, 0.0)) * ratio.get(j.name, 0.0)
            link = j.parent
        return abs(total)
    for mesh in model.meshes:
        order = teeth[mesh.gear_a] * gear_ratio(mesh.gear_a)
        expected.setdefault(round(order, 9), set()).add(mesh.name)
    for load in model.loads:
        joint = load.angle_source
        if load.kind == "table":
            csv = torques / Path(load.table.path).name
            orders = dominant_row_orders(csv)
        elif load.kind == "harmonic":
            orders = [h.order for h in load.harmonics]
        else:
            continue
        for k in orders:
            expected.setdefault(round(k * ratio[joint], 9), set()).add(load.name)
    assert 1.5 * 4 in expected and "fip" in expected[6.0]   # 4 FIP strokes per rev at 1.5x
    fig = campbell_figure(model, np.linspace(600, 2100, 50))
    ax = fig.axes[0]
    drawn = [line for line in ax.get_lines() if line.get_label().startswith("order ")]
    found = {}
    for line in drawn:
        x, y = np.asarray(line.get_xdata(), float), np.asarray(line.get_ydata(), float)
        slope = y / x * 60.0                               # f = order x rpm / 60
        assert np.ptp(slope) <= 1e-12 * slope.max()
        found.setdefault(round(slope[0], 9), []).append(line)
    assert set(found) == set(expected)
    for order, lines in found.items():
        label = " ".join(line.get_label() for line in lines)
        shown = [n for n in expected[order] if n in label]
        more = sum(int(m) for m in re.findall(r"\+(\d+)", label))
        assert len(shown) + more == len(expected[order]), (order, label)
    styles = [(line.get_color(), line.get_linestyle()) for line in drawn]
    assert len(set(styles)) == len(styles)                 # one distinct line per order
    path = tmp_path / "campbell.png"
    from engine_model.plots import save_figure
    save_figure(fig, path)
    assert_real_png(path)


def test_mode_plot_says_how_many_modes_it_left_out(tmp_path):
    model = em.load_model(I6)
    result = em.modes(model)
    total = len(result.oscillating)
    fig = mode_figure(result, count=12)
    title = fig._suptitle.get_text()
    assert f"the lowest 12 of {total} elastic modes ({total - 12} above" in title
    assert len(fig.axes) == 12
    small = em.modes(em.load_model(ROOT / "urdf" / "idler_6dof.urdf"))
    fig = mode_figure(small, count=None)
    assert f"all {len(small.oscillating)} elastic modes" in fig._suptitle.get_text()
    assert len(fig.axes) == len(small.oscillating)
    assert_real_png(mode_plot(small, tmp_path / "modes.png"))


@pytest.fixture(scope="module")
def rattling_run():
    """The thesis' 6-DoF idler system rattles on both flanks of both meshes in 0.2 s."""
    return em.simulate(em.load_model(ROOT / "urdf" / "idler_6dof.urdf"), 0.2)


def captured_titles(monkeypatch):
    """Patch plots.save_figure to record each figure's axes titles before writing it."""
    import engine_model.plots as plots
    titles, original = {}, plots.save_figure

    def save(fig, path, dpi=110):
        titles[Path(path).name] = [ax.get_title(loc="left") for ax in fig.axes]
        titles[Path(path).name + ":lines"] = [ax.get_lines() for ax in fig.axes]
        return original(fig, path, dpi)
    monkeypatch.setattr(plots, "save_figure", save)
    return titles


def test_mesh_force_plot_counts_the_impacts_rattle_counts(rattling_run, tmp_path, monkeypatch):
    titles = captured_titles(monkeypatch)
    window = (0.001, 0.2)
    paths = plot_run(rattling_run, tmp_path, window, stem="idler")
    assert sorted(p.name for p in paths) == ["idler_bearings.png", "idler_mesh_forces.png",
                                             "idler_speeds.png"]
    for p in paths:
        assert_real_png(p)
    report = rattle_report(rattling_run, window=window).splitlines()
    sel = (rattling_run.t >= window[0]) & (rattling_run.t <= window[1])
    flanks = set()
    for j, mesh in enumerate(rattling_run.mesh_names):
        imp = impacts(rattling_run, mesh, window=window)
        assert len(imp) > 5
        flanks.update(imp.flank.tolist())
        # the rattle table's row: mesh, impacts, counted, back, ...
        row = next(line.split() for line in report if line.startswith(mesh + " "))
        title = titles["idler_mesh_forces.png"][j]
        assert f"{row[1]} impacts ({int((imp.flank > 0).sum())} drive, {row[3]} back), " \
               f"{row[2]} counted" in title
        # the force curve is drawn in three colours, one per contact state, never mixed
        by_label = {line.get_label(): line for line in titles["idler_mesh_forces.png:lines"][j]}
        state = rattling_run.states[sel, j]
        for label, flank in (("drive flank", 1), ("back flank", -1), ("apart", 0)):
            y = np.asarray(by_label[label].get_ydata(), float)
            np.testing.assert_array_equal(np.isfinite(y), state == flank)
    assert flanks == {1, -1}          # impacts on both flanks (mostly back on mesh1, drive on 2)
    pixels = png_pixels(tmp_path / "idler_mesh_forces.png")
    red = (pixels[..., 0] > 0.7) & (pixels[..., 1] < 0.3) & (pixels[..., 2] < 0.3)
    blue = (pixels[..., 2] > 0.6) & (pixels[..., 0] < 0.3)
    assert red.sum() > 50 and blue.sum() > 50


def test_speeds_in_rpm_against_crank_angle(tmp_path, monkeypatch, tree):
    from test_orders import driven_pair
    path = driven_pair(tree)
    run = em.simulate(em.load_model(path), 0.2)
    titles = captured_titles(monkeypatch)
    plot_run(run, tmp_path, x="crank-angle", drive_joint="g1_rot", stem="pair")
    g1, g2 = titles["pair_speeds.png:lines"]
    x, y = (np.asarray(a, float) for a in (g2[0].get_xdata(), g2[0].get_ydata()))
    keep = np.isfinite(x)
    # g1 turns negatively: its angle counts in its own sense, 0 .. 720 deg per cycle
    expected_x = np.mod(np.degrees(-run.q("g1_rot")), 720.0)
    np.testing.assert_allclose(x[keep], expected_x, rtol=0, atol=1e-9)
    np.testing.assert_allclose(y[keep], run.v("g2_rot") * 60 / (2 * np.pi), rtol=1e-15)
    cycles = 0.2 * 125.664 / (4 * np.pi)                   # 2 drive revolutions per cycle
    assert np.sum(~keep) == int(cycles)                    # one break per new cycle
    assert_real_png(tmp_path / "pair_speeds.png")


def test_plot_cli_reads_the_drive_from_the_model_and_refuses_a_model_without(
        rattling_run, tmp_path):
    out = tmp_path / "run.h5"
    save_run(rattling_run, out)
    r = CliRunner().invoke(main, ["plot", str(out), "--x", "crank-angle"])
    assert r.exit_code == 2
    assert r.output.strip().splitlines()[-1] == (
        f"engine-model: error: {rattling_run.meta['model_path']}: --x crank-angle needs a "
        f"model with an <em:drive>")
    r = CliRunner().invoke(main, ["plot", str(out), "--model", str(tmp_path / "none.urdf"),
                                  "--x", "crank-angle"])
    assert r.exit_code == 2 and "none.urdf" in r.output
