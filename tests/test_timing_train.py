"""The open reference engine's timing gear train, urdf/timing_train_i6.urdf (issue 5).

One short run of the whole model (one engine cycle at 2000 rpm, the scipy backend, rtol 1e-6)
is shared by the tests of its physical claims; the valve dynamics at 600 rpm and at
over-speed are tested on the same valve groups driven by a camshaft alone
(``engine_model.reference_engine.valve_group_model``), which is many times faster.
"""
from __future__ import annotations

import math
import re
import shutil
from decimal import Decimal
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

import engine_model as em
from engine_model import reference_engine
from engine_model.cli import main
from engine_model.gears import GearPair
from engine_model.reference_engine import spec
from engine_model.reference_engine.crank_train import orders
from engine_model.reference_engine.geometry import segment_of
from engine_model.reference_engine.tables import cam_lift, cam_phase
from engine_model.rhs import load_torques
from engine_model.system import build_system

ROOT = Path(__file__).resolve().parents[1]

MODEL = ROOT / "urdf" / "timing_train_i6.urdf"
RUN_RPM = 2000


@pytest.fixture(scope="module")
def model():
    return em.load_model(MODEL)


@pytest.fixture(scope="module")
def run(model):
    return em.simulate(model, speed_rpm=RUN_RPM, cycles=1)


@pytest.fixture(scope="module")
def model_at_run_speed(model):
    return model.with_speed(RUN_RPM)


# --- the description ---------------------------------------------------------------------
def test_loads_in_plain_pinocchio_with_the_expected_joints(model):
    import pinocchio as pin
    pm = pin.buildModelFromUrdf(str(MODEL))
    # 9 gear shafts with x, y bearings and a rotation, idler 1's hub, 3 camshaft segments,
    # 12 valve groups of 2 prismatic joints: 9 * 3 + 1 + 3 + 24 = 55
    assert pm.njoints == 1 + 55 and pm.nv == 55
    assert pm.nq == 55 + 12             # 12 continuous joints (cos, sin)
    assert {pm.names[i] for i in range(1, pm.njoints)} == set(model.joint_names)
    for g in model.gears:               # idler 1b's link is merged into no joint of its own
        assert pm.existFrame(g.link)


def test_names_scripts_rely_on(model):
    for joint in ("crank_rot", "cam_rot", "fip_rot"):
        model.joint(joint)
    model.load("fip")
    assert len(model.gears) == 10 and all(g.link.endswith("_gear") for g in model.gears)
    assert model.drives[0].joint == "crank_rot" and model.speed_rpm == pytest.approx(1200)
    assert next(g for g in model.gears if g.link == "fip_gear").teeth == 30


def test_gears_sit_at_their_standard_centre_distances_in_two_planes(model):
    import pinocchio as pin
    pm = pin.buildModelFromUrdf(str(MODEL))
    data = pm.createData()
    pin.framesForwardKinematics(pm, data, pin.neutral(pm))
    centre = {g.link: data.oMf[pm.getFrameId(g.link)].translation.copy() for g in model.gears}
    teeth = {g.link: g.teeth for g in model.gears}
    assert len({round(c[2], 9) for c in centre.values()}) == 2
    for mesh in model.meshes:
        a, b = mesh.gear_a, mesh.gear_b
        assert centre[a][2] == pytest.approx(centre[b][2], abs=1e-12)
        assert np.linalg.norm(centre[a][:2] - centre[b][:2]) == pytest.approx(
            spec.MODULE * (teeth[a] + teeth[b]) / 2, abs=1e-9)
        assert mesh.stiffness_source == "iso6336" and mesh.damping_ratio == spec.MESH_DAMPING_RATIO
        assert 100e-6 <= mesh.backlash <= 200e-6          # ISO/TR 10064-2 minimum, m 3.5
    # the compound idler carries the drive from plane 1 to plane 2
    z1 = centre["idler1a_gear"]
    z2 = centre["idler1b_gear"]
    assert np.allclose(z1[:2], z2[:2]) and z1[2] != z2[2]


def test_speed_ratios_cam_exactly_half_fip_one_and_a_half(model):
    sys_ = build_system(model)
    w = dict(zip(sys_.joint_names, sys_.omega_nominal))
    assert w["cam_rot"] / w["crank_rot"] == pytest.approx(0.5, rel=1e-12)
    assert w["fip_rot"] / w["crank_rot"] == pytest.approx(spec.FIP_RATIO, rel=1e-12)
    for seg in ("camshaft_56_rot", "camshaft_34_rot", "camshaft_12_rot"):
        assert w[seg] == pytest.approx(w["cam_rot"], rel=1e-12)


def test_check_prints_what_it_derived():
    result = CliRunner().invoke(main, ["check", str(MODEL)])
    assert result.exit_code == 0, result.output
    out = result.stdout
    assert "55 degrees of freedom" in out and "10 gears" in out and "8 meshes" in out
    assert out.count("ISO 6336-1 method B") == 8 and out.count("damping ratio 0.1") == 8
    assert "fip              on fip_rot: table" in out and "torques/fip_1200.csv" in out


# --- the tables -------------------------------------------------------------------------
@pytest.mark.parametrize("rpm", spec.SPEEDS)
def test_speed_tables_exist_and_have_the_right_shape(model, rpm):
    m = model.with_speed(rpm)
    drive = m.drives[0]
    assert np.degrees(drive.table.period) == pytest.approx(720.0)
    # the time mean speed is the nominal speed: 4 pi / integral of dtheta / omega
    theta = np.linspace(0, 4 * np.pi, 72001)
    omega = drive.speed + drive.table(theta)
    mean = 4 * np.pi / np.trapezoid(1 / omega, theta)
    assert mean == pytest.approx(rpm * np.pi / 30, rel=1e-6)
    # an inline-six: the 3rd order per crank revolution dominates the fluctuation
    amp = orders(np.degrees(drive.table.angle_rad), drive.table.values, 18)
    assert np.argmax(amp) == 5                          # orders 0.5, 1, ..., 3 is index 5
    fip = m.load("fip").table
    assert np.degrees(fip.period) == pytest.approx(90.0)
    assert fip.values.max() <= 210.0 and -45.0 <= fip.values.min() <= -15.0
    assert fip.mean > 0


def test_fip_peaks_near_200_n_m_at_full_load(model):
    peaks = [model.with_speed(r).load("fip").table.values.max() for r in spec.SPEEDS]
    assert 185.0 <= max(peaks) <= 210.0


def test_fip_phase_moves_the_curve_forward(model):
    shifted = model.with_load_phase("fip", 12.0)
    s0, s1 = build_system(model), build_system(shifted)
    i = s0.joint_names.index("fip_rot")
    q = np.zeros((200, s0.nv))
    q[:, i] = np.linspace(0, 2 * np.pi, 200)
    q1 = q.copy()
    q1[:, i] += np.radians(12.0)
    l = s0.load_names.index("fip")
    np.testing.assert_allclose(load_torques(s1, q1)[:, l], load_torques(s0, q)[:, l],
                               rtol=1e-12, atol=1e-9)


# --- the committed model and tables are the library's output --------------------------
NUMBER = re.compile(r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?")


def _rounding_step(x: str, y: str) -> float:
    """How far two written numbers can be apart when one value, rounded by its format, falls
    either side of a rounding boundary: one unit in the last digit, if the format cut any.
    Every format the files use keeps 6 or more significant digits (%g, .6g, .9g, .12g,
    repr), and of two neighbours at least one ends in a non-zero digit, so a pair in which
    neither has 6 digits was written exactly (0.1 and 0.2 are a change, not a rounding)."""
    dx, dy = Decimal(x).as_tuple(), Decimal(y).as_tuple()
    if max(len(dx.digits), len(dy.digits)) < 6:
        return 0.0
    return 10.0 ** max(dx.exponent, dy.exponent)


def _column_scales(text: str) -> dict[int, float]:
    """A CSV table's largest |value| per column."""
    rows = np.array([[float(v) for v in line.split(",")] for line in text.splitlines()[1:]])
    return dict(enumerate(np.abs(rows).max(axis=0)))


def _differences(committed: str, generated: str, csv: bool) -> list[str]:
    """Where the generated text differs from the committed one beyond what another CPU's
    round-off can change: the text between the numbers must be equal, each number equal up
    to one unit of its last written digit (``_rounding_step``: a value that round-off moves
    across a rounding boundary of the written digits flips that digit) plus the
    computation's own spread:

    * tables: 3e-9 of the column's largest |value|. The crank-train chain stops the
      heat-release secant at 1e-9 of the indicated work, so two machines whose round-off
      takes different iterates each land within 1e-9 of the root (2e-9 apart), and the
      pressure ODE (DOP853, rtol 1e-10) adds at most 1e-9 if its step sequence differs;
      the pressure, gas torque, speed fluctuation and gas force scale with the heat release.
      The FIP, coolant and cam tables are round-off only (< 1e-12 of their scale).
    * the model file: 1e-10 in its SI units. The only numbers not computed by a few
      correctly rounded operations from the specification are the static gear rotations
      (and the valve states that follow them). They solve J phi = -r with cond(J) = 660,
      J by forward differences of step 1e-6 rad, whose entries (k r^2 ~ 1e7 N m/rad) carry
      round-off below 4e-12 of their size: |d phi| <= 660 x 4e-12 x max|phi| (5.5e-3 rad)
      = 1.5e-11 rad; the valves' lift moves by the cam slope (< 0.03 m/rad) times that."""
    if NUMBER.sub("#", committed) != NUMBER.sub("#", generated):
        return ["the text between the numbers differs"]
    scales = _column_scales(committed) if csv else {}
    bad = []
    for line_no, (a, b) in enumerate(zip(committed.splitlines(), generated.splitlines()), 1):
        for column, (x, y) in enumerate(zip(NUMBER.findall(a), NUMBER.findall(b))):
            spread = 3e-9 * scales[column] if csv and line_no > 1 else 1e-10
            tolerance = _rounding_step(x, y) + spread
            if abs(float(x) - float(y)) > tolerance:
                bad.append(f"line {line_no}: {x} != {y}")
    return bad


def test_committed_model_and_tables_are_the_reference_engines_output(tmp_path):
    """Every file the library writes (urdf/timing_train_i6.urdf and the 62 tables) matches
    the committed one. ``tools/make_timing_train.py --check`` compares byte for byte (equal
    on the AVX2 machine that wrote them, also with NPY_DISABLE_CPU_FEATURES=X86_V3 and
    OPENBLAS_CORETYPE=Nehalem); the test allows what another CPU's libm/SIMD/BLAS round-off
    can change (numpy's AVX-512 exp/sin/cos are not correctly rounded), see
    ``_differences``."""
    written = reference_engine.write_outputs(tmp_path)
    assert len(written) == 1 + 2 + 4 * len(spec.SPEEDS)
    assert not list(tmp_path.rglob("*.tmp"))                     # nothing half-written left
    for path in written:
        rel = path.relative_to(tmp_path)
        committed = (ROOT / rel).read_text()
        bad = _differences(committed, path.read_text(), csv=rel.suffix == ".csv")
        assert not bad, f"{rel}: " + "; ".join(bad[:5])
    assert reference_engine.out_of_date(tmp_path) == []


def test_committed_model_is_its_specs_build_output():
    """urdf/timing_train_i6.toml is the model's source: ``build_urdf`` of it (which checks the
    spec and builds it with the writer of any spec with a camshaft, the path
    ``tools/make_timing_train.py`` takes) gives the committed file, within what another CPU's
    round-off can change (``_differences``; byte for byte on the machine that wrote it)."""
    built = reference_engine.build_urdf(ROOT / "urdf" / "timing_train_i6.toml")
    bad = _differences(MODEL.read_text(), built, csv=False)
    assert not bad, "; ".join(bad[:5])


def test_the_valvetrain_fires_in_the_crank_trains_order():
    """The spec's firing order (valve timing) and the crank-train model's (the gas torques of
    the speed tables) are one engine's: 720/6 deg apart, 1-5-3-6-2-4."""
    from engine_model.reference_engine.crank_train import FIRING_ANGLE
    assert spec.VALVETRAIN.firing_angle == FIRING_ANGLE


def test_committed_file_differences_are_found():
    """The comparison above catches a changed digit beyond the tolerance and changed text."""
    text = (ROOT / "torques" / "fip_1200.csv").read_text()
    lines = text.splitlines()
    angle, value = lines[40].split(",")
    changed = "\n".join(lines[:40] + [f"{angle},{float(value) * (1 + 1e-7)!r}"]
                        + lines[41:]) + "\n"
    assert _differences(text, changed, csv=True) == [f"line 41: {value} != "
                                                      f"{float(value) * (1 + 1e-7)!r}"]
    model = MODEL.read_text()
    assert _differences(model, model.replace('damping_ratio="0.1"', 'damping_ratio="0.2"'),
                        csv=False)
    assert _differences(model, model.replace("crank_idler1", "crank_idler9"), csv=False)


def test_place_gear_at_the_operating_centre_distance_of_shifted_gears():
    """place_gear puts gear 2 at the zero-backlash centre distance of the pair's profile
    shifts, computed here independently: inv(a_w) = inv(a) + 2 (x1 + x2) tan(a) / (z1 + z2)
    solved by bisection, a_w = m (z1 + z2) / 2 cos(a) / cos(a_w) (ISO 21771)."""
    m, z1, z2, x1, x2, alpha = 3.5e-3, 45, 60, 0.3, 0.15, math.radians(20.0)
    target = math.tan(alpha) - alpha + 2 * (x1 + x2) * math.tan(alpha) / (z1 + z2)
    lo, hi = alpha, math.radians(40.0)
    for _ in range(100):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if math.tan(mid) - mid < target else (lo, mid)
    a_w = m * (z1 + z2) / 2 * math.cos(alpha) / math.cos(lo)
    assert a_w > m * (z1 + z2) / 2                                 # positive shifts: wider
    pair = GearPair(z1=z1, z2=z2, module=m, pressure_angle_deg=20.0, face_width=0.02,
                    x1=x1, x2=x2)
    centre = np.array([0.1, -0.2, 0.04])
    placed = reference_engine.place_gear(centre, pair, 120.0)
    expected = centre + a_w * np.array([math.cos(math.radians(120)),
                                        math.sin(math.radians(120)), 0.0])
    np.testing.assert_allclose(placed, expected, rtol=0, atol=1e-15)
    assert reference_engine.place_gear(centre, pair, 120.0, z=0.0)[2] == 0.0
    unshifted = GearPair(z1=z1, z2=z2, module=m, pressure_angle_deg=20.0, face_width=0.02)
    assert np.linalg.norm(reference_engine.place_gear(centre, unshifted, -20.0) - centre) \
        == pytest.approx(m * (z1 + z2) / 2, rel=1e-14)


# --- the run ------------------------------------------------------------------------------
def _window(run):
    t0, t1 = run.meta["window"]
    return (run.t >= t0) & (run.t <= t1)


def _lost_motion_at_the_cam(model):
    """The cam gear's angular play against the crank (rad): each mesh's backlash on the
    chain crank - idler 1 - idler 2 - idler 3 - cam, turned into the angle of the mesh's
    driven gear (backlash / base radius) and referred to the cam by the speed ratio."""
    w = dict(zip(build_system(model).joint_names, build_system(model).omega_nominal))
    rotation = {"crank_gear": "crank_rot", "idler1a_gear": "idler1_rot",
                "idler1b_gear": "idler1_rot", "idler2_gear": "idler2_rot",
                "idler3_gear": "idler3_rot", "cam_gear": "cam_rot"}
    base = {g.link: g.base_radius for g in model.gears}
    play = 0.0
    for name in ("crank_idler1", "idler1_idler2", "idler2_idler3", "idler3_cam"):
        mesh = model.mesh(name)
        out = mesh.gear_b
        play += mesh.backlash / base[out] * abs(w["cam_rot"] / w[rotation[out]])
    return play


def test_cam_gear_stays_within_the_lost_motion_over_the_first_cycle(run, model):
    """Over the first cycle from the start the cam gear turns by half the crank's angle up
    to the chain's lost motion: the cam gear hammers across the backlash of four meshes with
    the alternating cam torque, and from the static start it first moves about half the
    lost motion (3-4 mrad) to where the rattle keeps it at crank angle 0, so this cycle's
    mean speed differs from half the crank's by 2-9e-4 (below (lost motion) / crank angle).
    The 1e-4 claim is tested on settled cycles below."""
    sel = _window(run)
    t = run.t[sel]
    crank = run.q("crank_rot")[sel]
    cam = run.q("cam_rot")[sel]
    assert t[-1] - t[0] == pytest.approx(60 / RUN_RPM * 2, rel=1e-12)
    assert crank[-1] - crank[0] == pytest.approx(4 * np.pi, rel=1e-6)     # one engine cycle
    play = _lost_motion_at_the_cam(model)
    assert 5e-3 < play < 8e-3
    relative = cam - 0.5 * crank
    assert np.ptp(relative) < 2 * play                 # no tooth jumps: within the play
    ratio = (cam[-1] - cam[0]) / (crank[-1] - crank[0])
    assert abs(ratio - 0.5) < 2 * play / (crank[-1] - crank[0])


SETTLED_CYCLES = 8


@pytest.fixture(scope="module", params=[1200, 2000])
def settled(request, model):
    return em.simulate(model, speed_rpm=request.param, cycles=SETTLED_CYCLES, settle=1,
                       backend="compiled")


def test_cam_gear_mean_speed_is_half_the_cranks(settled, model):
    """Issue 5: the cam gear's mean speed is half the crank's to 1e-4, measured over the
    run's window of 8 engine cycles after one settling cycle (compiled backend).

    Why not over one cycle: the error over a window is (r(end) - r(start)) / (2 pi x
    cycles), r = cam angle - crank angle / 2, and r rattles across the chain's lost motion
    (6.3 mrad at the cam) without repeating: at crank angle 0 of settled cycles it scatters
    by 0.45 mrad rms (1.7 mrad peak-peak over 29 cycles at 1200 rpm), the same with
    rtol 1e-8 or a static start, and it does not decay over 30 cycles (a non-periodic
    rattle, not a transient). Single settled cycles therefore agree only to 1-2.5e-4
    (at 600/1200/2000 rpm, worst of 29 cycles: 2.3, 2.5, 1.1e-4). The first cycle adds the
    start transient, 2-9e-4, which one settling cycle removes (from either start: the
    model file's positions or ``initial="static"``). Over 8 settled cycles the error is
    bounded by the scatter of r / (16 pi), 3-4e-5; measured: 2e-6 (600 rpm), 1.7e-5
    (1200), 2.8e-5 (2000), and -2.9e-5 (1200), -1.3e-5 (2000) since the stiffness of five
    meshes was corrected (2026-12)."""
    t0, t1 = settled.meta["window"]
    rpm = settled.meta["speed_rpm"]
    assert t1 - t0 == pytest.approx(SETTLED_CYCLES * 120 / rpm, rel=1e-12)
    # the cycle starts (crank angle 0); the window's start is between two samples
    starts = t0 + np.arange(SETTLED_CYCLES + 1) * (t1 - t0) / SETTLED_CYCLES
    keep = np.concatenate([[True], np.diff(settled.t) > 0])      # drop the event duplicates
    crank = np.interp(starts, settled.t[keep], settled.q("crank_rot")[keep])
    cam = np.interp(starts, settled.t[keep], settled.q("cam_rot")[keep])
    assert np.diff(crank) == pytest.approx(4 * np.pi, rel=1e-6)   # engine cycles
    # at each cycle's start the cam gear is back in the same stretch of its lost motion
    assert np.ptp(cam - 0.5 * crank) < 0.5 * _lost_motion_at_the_cam(model)
    ratio = (cam[-1] - cam[0]) / (crank[-1] - crank[0])
    assert abs(ratio / 0.5 - 1) < 1e-4


def test_mean_power_balance(run, model_at_run_speed):
    """Drive power two ways: from the crank gear's mesh forces and inertia (tau = (M a)_crank
    + sum F G_crank), and from the balance drive = -loads + dissipation + d(energy)/dt; over
    the cycle they agree within 1 %."""
    sys_ = build_system(model_at_run_speed)
    p = sys_.joint_names.index("crank_rot")
    sel = _window(run)
    t = run.t[sel]
    G = np.where((run.states[sel] < 0)[..., None], sys_.mesh_jacobian_back,
                 sys_.mesh_jacobian)                              # (nt, nmesh, nv)
    tau = run.accelerations[sel] @ sys_.mass_matrix[p] + np.einsum(
        "tm,tm->t", run.forces[sel], G[:, :, p])
    W_drive = np.trapezoid(tau * run.v("crank_rot")[sel], t)
    v_loads = run.velocities[sel][:, sys_.load_dof]
    W_loads = np.trapezoid(np.sum(run.load_torques[sel] * v_loads, axis=1), t)
    W_diss = run.dissipated[sel][-1] - run.dissipated[sel][0]
    E = run.kinetic_energy[sel] + run.potential_energy[sel]
    T = t[-1] - t[0]
    P_drive = W_drive / T
    assert P_drive > 5e3                                          # several kW at full load
    balance = (-W_loads + W_diss + (E[-1] - E[0])) / T
    assert balance == pytest.approx(P_drive, rel=1e-2)
    # the integrator's own account of the drive's work agrees too
    W_in = run.work_in[sel][-1] - run.work_in[sel][0]
    assert (W_in - W_loads) / T == pytest.approx(P_drive, rel=1e-2)


def test_fip_load_mean_torque_over_a_period_matches_its_table(run, model_at_run_speed):
    load = model_at_run_speed.load("fip")
    theta = run.q("fip_rot")
    torque = run.load_torque("fip")
    start = theta[_window(run)][0]
    grid = np.linspace(start, start + np.pi / 2, 4001)
    keep = np.concatenate([[True], np.diff(run.t) > 0])          # drop the event duplicates
    T = np.interp(grid, theta[keep], torque[keep])
    mean = np.trapezoid(T, grid) / (np.pi / 2)
    assert mean == pytest.approx(load.scale * load.table.mean, rel=1e-3)
    assert load.scale == -1 and load.table.mean > 0               # a load on a + turning gear


def _valve_errors(run, groups):
    """Per group: (max lift, max |valve lift - rocker ratio x cam lift|, min cam state)."""
    out = {}
    for cyl, kind in groups:
        name = f"cyl{cyl}_{kind}"
        camshaft = "camshaft_rot" if "camshaft_rot" in run.joint_names else segment_of(cyl)
        lift, _ = cam_lift(kind, np.degrees(run.q(camshaft)) - cam_phase(kind, cyl))
        y = run.q(f"{name}_valve")
        out[name] = (y.max(), np.abs(y - spec.ROCKER_RATIO * lift).max(),
                     run.mesh_state(f"{name}_cam").min())
    return out


def test_valves_follow_their_cams_in_the_run(run):
    for name, (top, error, state) in _valve_errors(run, spec.ALL_GROUPS).items():
        assert state == 1, name                                   # never leaves its lobe
        assert top == pytest.approx(spec.VALVES[name[-2:]].lobe.valve_lift, abs=0.3e-3), name
        assert error < 0.4e-3, name                               # elastic shortening only


def _valve_group_run(tree, rpm, gas_rpm, start_deg, end_deg):
    for name in ("cam_intake.csv", "cam_exhaust.csv", f"gas_exhaust_{gas_rpm}.csv"):
        shutil.copy(ROOT / "torques" / name, tree.root / "torques")
    groups = ((1, "in"), (3, "ex"))      # cylinder 1's intake and 3's exhaust open together
    path = tree.write("valves.urdf", reference_engine.valve_group_model(groups, rpm, gas_rpm, start_deg))
    omega_cam = rpm * np.pi / 60
    run = em.simulate(em.load_model(path), t_end=np.radians(end_deg - start_deg) / omega_cam)
    return run, groups


def test_valve_lift_follows_the_cam_without_lift_off_at_600_rpm(tree):
    run, groups = _valve_group_run(tree, 600, 600, 155.0, 330.0)
    for name, (top, error, state) in _valve_errors(run, groups).items():
        assert state == 1 and len(run.contact_events(f"{name}_cam")) == 0, name
        assert top == pytest.approx(spec.VALVES[name[-2:]].lobe.valve_lift, abs=0.1e-3), name
        assert error < 0.3e-3, name
        seat = run.contact_events(f"{name}_seat")
        assert (seat.after == 0).sum() >= 1 and (seat.after == 1).sum() >= 1   # opens, closes


def test_follower_lifts_off_its_lobe_at_over_speed(tree):
    """3500 rpm (1.75 x rated) with the tables of the highest speed, 2000 rpm: the rocker
    leaves the intake lobe while the valve is open (at the end of the opening acceleration),
    which it never does at or below the rated speed."""
    run, _ = _valve_group_run(tree, 3500, 2000, 155.0, 330.0)
    ev = run.contact_events("cyl1_in_cam")
    lift = run.q("cyl1_in_valve")[np.searchsorted(run.t, ev.t)]
    off = (ev.before == 1) & (ev.after == 0) & (lift > 1e-3)
    assert off.sum() >= 1
