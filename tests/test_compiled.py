"""The compiled backend (engine_model.compiled, issue 7) against the scipy path.

The scipy path (integrate.py) is the reference. At matched tolerances the two must agree on
every shipped model: the same contact changes (mesh, from, to), and the compiled run as
accurate as the scipy run. Why the margins are what they are (issue 13):

- The two paths compute the same DOP853 steps, but not with the same rounding: numba's
  loop is plain IEEE arithmetic in program order (no FMA contraction, no reassociation:
  NUMBA_CPU_NAME=generic gives bit-for-bit the same runs here), while numpy's stage sums go
  through BLAS kernels chosen by the CPU (OPENBLAS_CORETYPE Haswell, Sandybridge and Prescott
  on one machine give three different scipy runs).
- The controller's decisions come from an error estimate that is a difference of stages of
  size rtol |x|, computed with round-off eps |x|: it is uncertain by eps/rtol (2e-6 at rtol
  1e-10), so the step sizes differ from the first step on and accept/reject decisions flip.
  After that the two runs are two independent error-controlled solutions of one problem,
  each in error by the system's global error at rtol, G rtol, and their difference is of
  that size, not of the round-off. G depends on the system and the span: measured against
  a solution at rtol/10, G = 0.04 .. 4 for the shipped models, 25 .. 51 for the timing
  train and 48 .. 490 for the geared pair below (the 490 with Prescott's BLAS), which is
  why a fixed 1e-8 held on one CPU and failed on another (geared pair: 1.2e-8 with
  Haswell's BLAS, 3.1e-8 with Prescott's).
- So each test measures G on the spot: ``reference`` integrates at rtol/10 on the scipy
  path, the scipy run's error E_a against it is the measured G rtol, and the compiled
  run's error must satisfy E_b <= SPREAD max(E_a, rtol). The floor rtol is one step's
  allowed relative error: below it a run sits at its round-off floor or is lucky (E_a
  3.6e-12 at rtol 1e-10 on the idler with Sandybridge's BLAS, 2.1e-11 with Haswell's).
  SPREAD: the global error of one and the same code scatters between step sequences by up
  to 10x (E_a over the three BLAS kernels: geared pair 4.8e-9 .. 4.9e-8, idler 3.6e-12 ..
  2.1e-11, gear_pair_linear 1.6e-11 .. 1.0e-10), and E_b / max(E_a, rtol) was at most 3.5
  (geared pair, Haswell); SPREAD = 30 is three times the scatter. Event times likewise,
  with the floor rtol x span.
- What this still catches (perturbed compiled paths, checked by hand, issue 13): see
  ``test_compiled_agrees_with_scipy_on_every_shipped_model``.
"""
from __future__ import annotations

import re
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import engine_model as em
from engine_model.integrate import SolverSettings, integrate
from engine_model.rhs import RightHandSide, kinematics
from engine_model.system import build_system
from engine_model.tables import periodic_spline_eval, periodic_spline_slope

numba = pytest.importorskip("numba")
from engine_model.compiled import dynamics, integrate_compiled, kernels  # noqa: E402
from engine_model.compiled.pack import pack  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
NS = 'xmlns:em="urn:engine-model:gear-train:1"'
RTOL = 1e-10
# t_end per shipped model (s): long enough for contact changes, short enough for scipy
T_END = {"gear_pair_linear": 0.05, "gear_pair_backlash": 0.05, "idler_6dof": 0.1,
         "kahraman_singh_pair": 0.02, "timing_train_i6": 0.002}
SHIPPED = sorted(p.stem for p in (ROOT / "urdf").glob("*.urdf"))


def load(path: Path):
    model = em.load_model(path)
    templated = [x for x in model.loads + model.drives if getattr(x, "file_template", None)]
    return model.with_speed(1200) if templated else model


def state_error(a, b) -> float:
    """max |x_a - x_b| at the end over each component's size on the run (at least 1e-6,
    the micrometre the default absolute tolerance is scaled on)."""
    size = np.maximum(np.abs(a.x).max(axis=0), 1e-6)
    return float(np.max(np.abs(a.x[-1] - b.x[-1]) / size))


def speed_error(sys_, a, b) -> float:
    """max relative difference of the final joint speeds (at least 1 rad/s or m/s)."""
    nv = sys_.nv
    va = sys_.omega_nominal + a.x[-1, nv:2 * nv]
    vb = sys_.omega_nominal + b.x[-1, nv:2 * nv]
    return float(np.max(np.abs(va - vb) / np.maximum(np.abs(va), 1.0)))


SPREAD = 30      # module docstring: the scatter of global errors between step sequences


def reference(sys_, t_end, rtol):
    """The scipy path at rtol / 10: its own error is 10 times smaller where truncation
    dominates, and at the round-off floor (below about rtol) where it does not. On the
    scipy path, not the faster compiled one: a fault of the compiled path would be in the
    reference too and then largely cancel from E_b (checked: with DOP853's B[0] changed in
    the 6th digit a compiled reference let 5 of 7 models pass)."""
    return integrate(sys_, 0.0, t_end, SolverSettings(rtol=rtol / 10))


def assert_same_run(sys_, a, b, ref, rtol):
    """a (scipy) and b (compiled) at rtol against ref: the same contact changes, and b in
    error by at most SPREAD times a's measured error, or SPREAD rtol (module docstring)."""
    assert a.status == b.status == ref.status == 0, (a.message, b.message, ref.message)
    for run in (b, ref):
        assert run.stats["contact_changes"] == a.stats["contact_changes"]
        np.testing.assert_array_equal(run.event_mesh, a.event_mesh)
        np.testing.assert_array_equal(run.event_from, a.event_from)
        np.testing.assert_array_equal(run.event_to, a.event_to)
    assert b.t[0] == a.t[0] and b.t[-1] == a.t[-1]
    if len(a.event_t):
        dt_a = np.abs(a.event_t - ref.event_t).max()
        dt_b = np.abs(b.event_t - ref.event_t).max()
        assert dt_b <= SPREAD * max(dt_a, rtol * (a.t[-1] - a.t[0])), (dt_b, dt_a)
    e_a, e_b = state_error(a, ref), state_error(b, ref)
    assert e_b <= SPREAD * max(e_a, rtol), (e_b, e_a)


# --- every shipped model -----------------------------------------------------------------
@pytest.mark.parametrize("name", SHIPPED)
def test_compiled_agrees_with_scipy_on_every_shipped_model(name):
    """What the margins still catch, checked by hand in a copy of the tree (issue 13; never
    committed), each a compiled-only change in the 6th digit:
    - DOP853's B[0] 0.0542937341 -> 0.0542938341 in kernels.py (on a copy of the array:
      ``np.ascontiguousarray`` hands back scipy's own B, and changing that moves both paths
      alike, which no comparison can see): this test fails on all 5 shipped models and
      test_feature_models_agree_with_scipy on both, E_b 3.6e-7 against E_a 3.6e-10
      (gear_pair_backlash) and 1.6e-11 (gear_pair_linear), event times 1.5e-10 .. 5.9e-9 s
      off against 5e-14 .. 1e-11 s for the scipy run;
    - the mesh stiffness x 1.000001 in kernels.rhs: the same 7 fail (E_b 1.6e-8 against
      3.6e-10 and 1.6e-11, event times 2.0e-10 .. 1.6e-8 s off), and so does
      test_compiled_right_hand_side_equals_the_batch_path.
    test_default_settings_agree_to_the_integration_error (rtol 1e-6) and
    test_simulate_backend_compiled_gives_the_scipy_run (1e-8) are too coarse to see either."""
    sys_ = build_system(load(ROOT / "urdf" / f"{name}.urdf"))
    settings = SolverSettings(rtol=RTOL)
    t_end = T_END.get(name, 0.01)
    a = integrate(sys_, 0.0, t_end, settings)
    b = integrate_compiled(sys_, 0.0, t_end, settings)
    assert b.stats["backend"] == "compiled"
    assert_same_run(sys_, a, b, reference(sys_, t_end, RTOL), RTOL)
    assert set(b.stats) >= set(a.stats)
    assert b.x.shape[1] == a.x.shape[1] and b.state.shape[1] == a.state.shape[1]


def test_default_settings_agree_to_the_integration_error():
    """At the default rtol 1e-6 the paths agree as at 1e-10 (E_a 1.0 .. 2.2e-7, E_b 1.8e-7
    against rtol 1e-7), and the final speeds within the 1e-6 that issue 7 asks of the
    default settings (measured 4e-9 .. 9e-9 over three BLAS kernels)."""
    sys_ = build_system(load(ROOT / "urdf" / "idler_6dof.urdf"))
    a = integrate(sys_, 0.0, 0.1, SolverSettings())
    b = integrate_compiled(sys_, 0.0, 0.1, SolverSettings())
    assert a.stats["contact_changes"] > 0
    assert_same_run(sys_, a, b, reference(sys_, 0.1, 1e-6), 1e-6)
    assert speed_error(sys_, a, b) <= 1e-6


# --- the right-hand side covers every feature of the batch path ------------------------
def gear(name, x, mass, izz, teeth):
    return f"""
  <link name="{name}_cx"/><link name="{name}_cy"/>
  <link name="{name}"><inertial><mass value="{mass}"/>
    <inertia ixx="{izz / 2}" iyy="{izz / 2}" izz="{izz}" ixy="0" ixz="0" iyz="0"/></inertial>
    <em:gear teeth="{teeth}" module="0.0035" pressure_angle="20" face_width="0.02"/></link>
  <joint name="{name}_x" type="prismatic"><parent link="world"/><child link="{name}_cx"/>
    <origin xyz="{x!r} 0 0"/><axis xyz="1 0 0"/><limit lower="-1" upper="1" effort="1" velocity="1"/>
    <em:bearing stiffness="5e6" damping="500"/></joint>
  <joint name="{name}_y" type="prismatic"><parent link="{name}_cx"/><child link="{name}_cy"/>
    <axis xyz="0 1 0"/><limit lower="-1" upper="1" effort="1" velocity="1"/>
    <em:bearing stiffness="5e6" damping="500"/></joint>
  <joint name="{name}_rot" type="continuous"><parent link="{name}_cy"/><child link="{name}"/>
    <axis xyz="0 0 1"/></joint>"""


def geared_pair(tree, law="elastobacklash"):
    """Gear data: ISO 6336 stiffness varying with the contact ratio, damping ratio, auto
    lines of action (a row per flank), a table load with a phase, harmonics in angle and
    in time."""
    centre = 90 * 0.0035 / 2
    text = (f'<?xml version="1.0"?>\n<robot name="geared" {NS}>\n<link name="world"/>'
            + gear("g1", 0.0, 0.75, 0.0009, 30) + gear("g2", centre, 3.5, 0.022, 60) + f"""
  <em:mesh name="mesh" gear_a="g1" gear_b="g2" stiffness="iso6336" damping_ratio="0.05"
           backlash="100e-6" line_of_action="auto" stiffness_variation="contact_ratio"
           law="{law}"/>
  <em:load name="T1" joint="g1_rot" file="../torques/generic_t1.csv" phase="30" scale="-0.5"/>
  <em:load name="T2" joint="g2_rot" mean="5">
    <em:harmonic order="3" amplitude="20" phase="0.3"/>
    <em:harmonic frequency="400" amplitude="8" phase="1.0"/>
  </em:load>
  <em:initial joint="g1_rot" velocity="-100"/>
  <em:initial joint="g2_rot" velocity="50"/>
</robot>
""")
    return tree.write("geared.urdf", text)


def cam_follower(tree, speed=150.0):
    """A camshaft driven through a speed table, a follower lifted by a one-sided cam
    contact against a preloaded spring, a seat (one-sided, with an offset), a two-sided
    joint-space contact with backlash, a load following the cam's angle."""
    angle = np.linspace(0, 360, 361)
    th = np.radians(angle)
    beta = np.radians(120.0)
    lift = np.where(th <= beta, 0.01 * np.sin(np.pi * th / beta) ** 4, 0.0)
    lift[-1] = lift[0]
    root = tree.root / "torques"
    (root / "lift.csv").write_text("angle_deg,lift_m\n" + "".join(
        f"{a:g},{float(v)!r}\n" for a, v in zip(angle, lift)))
    ripple = 3 * np.cos(2 * th)
    ripple[-1] = ripple[0]
    (root / "speed.csv").write_text("angle_deg,speed_rad_s\n" + "".join(
        f"{a:g},{float(v)!r}\n" for a, v in zip(angle, ripple)))
    text = f"""<?xml version="1.0"?>
<robot name="cam" {NS}>
  <link name="world"/>
  <link name="cam"><inertial><mass value="2"/><inertia ixx="1e-3" iyy="1e-3" izz="2e-3" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="follower"><inertial><mass value="0.4"/><inertia ixx="1e-5" iyy="1e-5" izz="1e-5" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="rocker"><inertial><mass value="0.2"/><inertia ixx="1e-5" iyy="1e-5" izz="1e-4" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="cam_rot" type="continuous"><parent link="world"/><child link="cam"/><axis xyz="0 0 1"/></joint>
  <joint name="follower_y" type="prismatic"><parent link="world"/><child link="follower"/>
    <origin xyz="0.05 0 0"/><axis xyz="0 1 0"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
  <joint name="rocker_rot" type="revolute"><parent link="world"/><child link="rocker"/>
    <origin xyz="0.1 0 0"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="10"/></joint>
  <em:spring joint="follower_y" stiffness="40e3" damping="5" preload="300"/>
  <em:spring joint="rocker_rot" stiffness="50" damping="0.01" preload="0.5"/>
  <em:contact name="lobe" joints="follower_y" coefficients="-1" cam_joint="cam_rot"
              cam_file="../torques/lift.csv" cam_phase="20" cam_scale="1.2"
              stiffness="2e8" damping="20"/>
  <em:contact name="seat" joints="follower_y" coefficients="-1" offset="-2e-4"
              stiffness="3e8" damping="50"/>
  <em:contact name="link" joints="follower_y rocker_rot" coefficients="1 -0.02" sides="two"
              backlash="2e-4" stiffness="1e6" damping="2" law="elastobacklash"/>
  <em:load name="gas" joint="follower_y" angle_joint="cam_rot" file="../torques/generic_t1.csv"
           phase="40" scale="2"/>
  <em:drive joint="cam_rot" speed="{speed!r}" file="../torques/speed.csv" scale="1.5"/>
  <em:initial joint="cam_rot" velocity="{speed!r}"/>
  <em:initial joint="follower_y" position="-1.3e-6"/>
</robot>
"""
    return tree.write("cam.urdf", text)


@pytest.mark.parametrize("make", [geared_pair, cam_follower])
def test_compiled_right_hand_side_equals_the_batch_path(tree, make):
    sys_ = build_system(em.load_model(make(tree)))
    F, I = pack(sys_)
    w = kernels.work_array(I)
    rng = np.random.default_rng(7)
    x0 = sys_.initial_state()
    scale = np.r_[np.full(sys_.nv, 1e-4), np.full(sys_.nv, 0.5), 1.0, 1.0]
    for _ in range(12):
        state = rng.integers(-1, 2, sys_.nmesh).astype(np.int8)
        state[~sys_.mesh_two_sided & (state < 0)] = 1
        state[~sys_.mesh_switching] = 1
        x = x0 + rng.normal(size=sys_.nstate) * scale
        t = float(rng.uniform(0, 0.05))
        expected = RightHandSide(sys_, state).batch(t, x)
        got = np.zeros_like(x)
        assert kernels.rhs(F, I, state, t, x, got, w) == -1
        np.testing.assert_allclose(got, expected, rtol=1e-12,
                                   atol=1e-12 * np.abs(expected).max())
        # the loop's shortcut after an rhs at the same (t, x) (the acting flanks are taken
        # from what rhs left in w): the same arithmetic, so bit for bit kinematics'
        reused = np.zeros((4, sys_.nmesh))
        kernels.kinematics_after_rhs(F, I, state, t, x, w, reused)
        k = kinematics(sys_, t, x)
        out = np.zeros((4, sys_.nmesh))
        kernels.kinematics(F, I, t, x, w, out)
        for row, ref in zip(out, (k.d, k.d_back, k.rate, k.rate_back)):
            np.testing.assert_allclose(row, ref, rtol=1e-13, atol=1e-16)
        np.testing.assert_array_equal(reused, out)


def test_guard_reads_names_the_deflections_each_guard_reads():
    """The graze check and the event search skip the deflections that kernels.guard_reads
    says no guard reads: physics.contact.guards must then be -inf whatever they are, and a
    guard said to read one must change with it (the first with the drive flank's, the back
    flank's in state -1; the second with the back flank's)."""
    from engine_model.physics.contact import guards_jit
    rng = np.random.default_rng(11)
    half, hyst = 1e-4, 1e-6
    for s in (-1, 0, 1):
        for two in (False, True):
            for drive_flank in (False, True):
                reads = kernels.guard_reads(s, two, drive_flank)
                d = rng.uniform(-3 * half, 3 * half, (40, 2))
                g = np.array([guards_jit(s, a, b, half, hyst, True, two, drive_flank)
                              for a, b in d])
                for which in (0, 1):
                    flank = 1 if which == 1 or s < 0 else 0
                    if reads[which]:
                        # a guard is +-(its deflection) plus a constant: the differences
                        # agree up to the round-off of 3e-4 m sums (1e-19 m against 1e-4 m)
                        np.testing.assert_allclose(np.abs(np.diff(g[:, which])),
                                                   np.abs(np.diff(d[:, flank])), rtol=1e-9)
                    else:
                        assert np.all(g[:, which] == -np.inf)


def test_hermite_enclosure_contains_the_reach_the_graze_check_computes():
    """The graze check skips the exact extremes where the guards stay below the margin on
    kernels.hermite_enclosure: it must contain hermite_extremes' computed reach (on
    (0, h]) for any inputs, including steps whose end values nearly cancel, and its bound
    of the slope terms is the Hermite basis' 4/27: s (1 - s)^2 peaks at s = 1/3."""
    from engine_model.physics.tables import hermite_extremes_jit
    rng = np.random.default_rng(5)
    cases = []
    for _ in range(4000):
        base = rng.choice([0.0, 1e-4, -3e-4, 1.0])
        d0 = base + rng.normal() * 10.0 ** rng.uniform(-14, -3)
        d1 = (d0 if rng.random() < 0.2 else
              base + rng.normal() * 10.0 ** rng.uniform(-14, -3))
        r0, r1 = rng.normal(size=2) * 10.0 ** rng.uniform(-6, 2, 2)
        if rng.random() < 0.2:
            r1 = -r0 if rng.random() < 0.5 else 0.0
        cases.append((d0, d1, r0, r1, 10.0 ** rng.uniform(-8, -2)))
    cases.append((0.0, 0.0, 1.0, 0.0, 1.0))
    for d0, d1, r0, r1, h in cases:
        lo, hi = kernels.hermite_enclosure(d0, d1, r0, r1, h)
        *_, reach_hi, reach_lo = hermite_extremes_jit(d0, d1, r0, r1, h)
        assert lo <= reach_lo and reach_hi <= hi, (d0, d1, r0, r1, h)
    *_, reach_hi, _ = hermite_extremes_jit(0.0, 0.0, 1.0, 0.0, 1.0)
    assert reach_hi == pytest.approx(4 / 27, rel=1e-12)


def test_compiled_tables_equal_the_spline_bit_for_bit():
    """Every table of the timing train (cams, loads, the crank speed) at random angles over
    several periods and at the knots: the compiled lookup's shortcuts for np.mod and for
    the interval search give exactly tables.periodic_spline_eval and _slope."""
    path = ROOT / "urdf" / "timing_train_i6.urdf"
    if not path.is_file():
        pytest.skip("urdf/timing_train_i6.urdf is not there")
    sys_ = build_system(load(path))
    F, I = pack(sys_)
    tables = ([(sys_.mesh_cam_knots[j], sys_.mesh_cam_coefficients[j])
               for j in range(sys_.nmesh) if sys_.mesh_cam_dof[j] >= 0]
              + [(sys_.mesh_kvar_knots[j], sys_.mesh_kvar_coefficients[j])
                 for j in range(sys_.nmesh) if sys_.mesh_kvar_dof[j] >= 0]
              + [(sys_.load_knots[l], sys_.load_coefficients[l])
                 for l in range(len(sys_.load_names)) if sys_.load_kind[l] == 1]
              + [(k, c) for k, c in zip(sys_.drive_knots, sys_.drive_coefficients)
                 if k is not None])
    assert tables
    rng = np.random.default_rng(3)
    for tab, (knots, coef) in enumerate(tables):
        p = knots[-1] - knots[0]
        theta = np.concatenate([rng.uniform(-3 * p, 3 * p, 500), knots, knots + p,
                                knots - p, -knots, np.nextafter(knots, -np.inf),
                                np.nextafter(knots, np.inf), [-2 * p, -p, -0.0, p, 2 * p]])
        got = np.array([dynamics.spline(F, I, tab, th) for th in theta]).T
        np.testing.assert_array_equal(got[0], periodic_spline_eval(knots, coef, theta))
        np.testing.assert_array_equal(got[1], periodic_spline_slope(knots, coef, theta))


@pytest.mark.parametrize("make, t_end, rtol", [(geared_pair, 0.01, RTOL),
                                               (cam_follower, 0.02, 1e-11)])
def test_feature_models_agree_with_scipy(tree, make, t_end, rtol):
    """(The follower's impacts need rtol 1e-11 for a global error below 1e-8.)"""
    sys_ = build_system(em.load_model(make(tree)))
    a = integrate(sys_, 0.0, t_end, SolverSettings(rtol=rtol))
    b = integrate_compiled(sys_, 0.0, t_end, SolverSettings(rtol=rtol))
    assert a.stats["contact_changes"] > 0
    assert_same_run(sys_, a, b, reference(sys_, t_end, rtol), rtol)


def test_simulate_backend_compiled_gives_the_scipy_run():
    model = em.load_model(ROOT / "urdf" / "gear_pair_backlash.urdf")
    a = em.simulate(model, 0.02, rtol=RTOL)
    b = em.simulate(model, 0.02, rtol=RTOL, backend="compiled")
    assert b.stats["backend"] == "compiled"
    np.testing.assert_allclose(b.velocities[-1], a.velocities[-1], rtol=1e-8,
                               atol=1e-8 * np.abs(a.velocities[-1]).max())
    np.testing.assert_array_equal(b.event_after, a.event_after)
    assert np.abs(b.energy_balance_error()).max() <= 1e-6 * np.abs(b.work_in).max()


# --- failures: the same status and message ---------------------------------------------
def both(sys_, t_end, abort=None, **settings):
    st = SolverSettings(**settings)
    return (integrate(sys_, 0.0, t_end, st, abort),
            integrate_compiled(sys_, 0.0, t_end, st, abort))


def test_chatter_limit_fails_with_the_same_message():
    sys_ = build_system(em.load_model(ROOT / "urdf" / "idler_6dof.urdf"))
    a, b = both(sys_, 0.01, chatter_limit=2, chatter_window=1.0)
    assert b.status == a.status == -1
    assert b.message == a.message and b.message.startswith("contact chatter at t = ")
    assert b.failed_mesh == a.failed_mesh == "mesh1"
    assert len(b.t) == len(a.t) and b.stats["nsteps"] == a.stats["nsteps"]


def test_step_limit_fails_with_the_same_message():
    sys_ = build_system(em.load_model(ROOT / "urdf" / "idler_6dof.urdf"))
    a, b = both(sys_, 0.01, max_steps=10)
    assert (b.status, b.message, b.stats["nsteps"]) == (a.status, a.message, 10) == \
        (-1, "more than 10 steps", 10)


def slider(tree, name, mass, speed, extra=""):
    """A block of ``mass`` kg on a free prismatic joint slider_x at ``speed`` m/s."""
    return tree.write(name, f"""<?xml version="1.0"?>
<robot name="slider" {NS}>
  <link name="world"/>
  <link name="block"><inertial><mass value="{mass!r}"/><inertia ixx="1" iyy="1" izz="1" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="slider_x" type="prismatic"><parent link="world"/><child link="block"/>
    <axis xyz="1 0 0"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>{extra}
  <em:initial joint="slider_x" velocity="{speed!r}"/>
</robot>
""")


@pytest.mark.filterwarnings("ignore:overflow encountered:RuntimeWarning",
                            "ignore:invalid value encountered:RuntimeWarning")
def test_non_finite_acceleration_fails_with_the_same_message(tree):
    """A 10 g block at 1 m/s reaches a stop with damping 1e308 N s/m at x = 0.01 m: free
    flight is exact (no force), so the contact begins at t = 0.01 s (+1e-12 s of hysteresis
    at 1 m/s, far below the 9 printed digits), and there the damping force 1e308 N over
    0.01 kg is 1e310 m/s^2, beyond every double (1.8e308) whatever the rounding: the
    physics fixes the whole message."""
    path = slider(tree, "stop.urdf", 0.01, 1.0, """
  <em:contact name="stop" joints="slider_x" coefficients="1" offset="-0.01" stiffness="1e6"
              damping="1e308"/>""")
    sys_ = build_system(em.load_model(path))
    a, b = both(sys_, 0.02)
    assert b.status == a.status == -1
    assert a.message == b.message == "non-finite acceleration at t = 0.01 s (joint 'slider_x')"


@pytest.mark.filterwarnings("ignore:overflow encountered:RuntimeWarning",
                            "ignore:invalid value encountered:RuntimeWarning")
def test_a_derivative_beyond_the_float_range_is_a_non_finite_acceleration(tree):
    """A torque of 1e305 N m on the idler's gear3 (0.0179 kg m^2): 5.6e306 rad/s^2 and a
    power of 6.3e306 W, within a factor 30 of the largest double. DOP853's stage sums
    sum_r a_sr K_r (partial sums up to 44 K) then overflow or not depending on the order in
    which the terms are added, which differs between numpy's BLAS kernel (chosen by the
    CPU) and the compiled loop; where a stage does not overflow, the error estimate does
    (f / atol = 5.6e318), every step is rejected and the step size underflows. Both paths
    look at f before they report an underflow (integrate.py principle 6), so both report a
    non-finite acceleration of gear3_rot within the first step of 5e-323 s; whether at the
    step's start (t = 0, the error estimate) or at a stage (e.g. 3.46e-323 s) is rounding,
    so only the form, the joint and t < 1e-300 s are asserted. (Issue 13: this machine's
    scipy path said "step failed at t = 0 s: Required step size ...")."""
    path = tree.variant("idler_6dof.urdf", "huge.urdf",
                        ('torque="20.0894"', 'torque="1e305"'))
    sys_ = build_system(em.load_model(path))
    for run in both(sys_, 0.01):
        assert run.status == -1
        found = re.fullmatch(r"non-finite acceleration at t = (\S+) s \(joint 'gear3_rot'\)",
                             run.message)
        assert found and 0 <= float(found[1]) < 1e-300, run.message


@pytest.mark.filterwarnings("ignore:overflow encountered:RuntimeWarning",
                            "ignore:invalid value encountered:RuntimeWarning")
def test_non_finite_state_fails_with_the_same_message(tree):
    """A free slider at 1e200 m/s: its position overflows in an accepted step (its error
    estimate is 0 against an infinite scale), which the state check reports."""
    path = slider(tree, "slider.urdf", 1.0, 1e200)
    sys_ = build_system(em.load_model(path))
    a, b = both(sys_, 1e120, atol=1e190)
    assert b.status == a.status == -1
    assert b.message == a.message and b.message.startswith("non-finite state at t = ")
    assert b.message.endswith("(joint 'slider_x')")


@pytest.mark.filterwarnings("ignore:overflow encountered:RuntimeWarning",
                            "ignore:invalid value encountered:RuntimeWarning")
def test_non_finite_start_is_the_same_error(tree):
    path = tree.variant("gear_pair_backlash.urdf", "nan.urdf", (
        '<em:load name="T2" joint="gear2_rot" torque="26.72"/>',
        '<em:load name="T2" joint="gear2_rot" mean="0"><em:harmonic frequency="1e308" '
        'amplitude="1"/></em:load>'))
    sys_ = build_system(em.load_model(path))
    messages = []
    for run in (integrate, integrate_compiled):
        with pytest.raises(em.EngineModelError) as info:
            run(sys_, 0.0, 0.01, SolverSettings())
        messages.append(str(info.value))
    assert messages[0] == messages[1] == ("the initial state gives a non-finite acceleration "
                                          "(joint 'gear2_rot')")


def test_other_methods_are_refused_and_a_moving_mass_falls_back(tree):
    sys_ = build_system(em.load_model(ROOT / "urdf" / "gear_pair_linear.urdf"))
    with pytest.raises(em.EngineModelError, match="supports method 'DOP853' only, got 'RK45'"):
        integrate_compiled(sys_, 0.0, 0.01, SolverSettings(method="RK45"))
    path = tree.write("arm.urdf", f"""<?xml version="1.0"?>
<robot name="arm" {NS}>
  <link name="world"/>
  <link name="carrier"><inertial><mass value="1"/><inertia ixx="1e-3" iyy="1e-3" izz="1e-3" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="arm"><inertial><origin xyz="0.1 0 0"/><mass value="1"/><inertia ixx="1e-3" iyy="1e-3" izz="1e-3" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="slide_x" type="prismatic"><parent link="world"/><child link="carrier"/>
    <axis xyz="1 0 0"/><limit lower="-1" upper="1" effort="1" velocity="1"/><em:bearing stiffness="1e4" damping="10"/></joint>
  <joint name="arm_rot" type="continuous"><parent link="carrier"/><child link="arm"/><axis xyz="1 1 0"/></joint>
  <em:initial joint="arm_rot" velocity="10"/>
</robot>
""")
    moving = build_system(em.load_model(path))
    assert not moving.constant_mass and moving.mass_blocks is None   # the slide leaves the arm's plane
    a = integrate(moving, 0.0, 0.05, SolverSettings())
    b = integrate_compiled(moving, 0.0, 0.05, SolverSettings())
    assert b.stats["backend"].startswith("scipy (the compiled backend's fallback")
    np.testing.assert_array_equal(a.x, b.x)


def test_the_default_backend_is_the_compiled_loop_when_numba_is_there(monkeypatch):
    """backend="auto" (the default) runs the compiled loop with numba and DOP853 and gives
    the compiled run; another method, or no numba, runs the scipy path."""
    from engine_model.simulate import resolve_backend
    model = em.load_model(ROOT / "urdf" / "gear_pair_backlash.urdf")
    auto = em.simulate(model, 0.02)
    compiled = em.simulate(model, 0.02, backend="compiled")
    assert auto.stats["backend"] == "compiled"
    np.testing.assert_array_equal(auto.positions, compiled.positions)
    assert em.simulate(model, 0.02, method="RK45").stats["backend"] == "scipy"
    import importlib.util
    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec",
                        lambda name, *a: None if name == "numba" else real(name, *a))
    assert resolve_backend("auto") == "scipy"
    assert em.simulate(model, 0.02).stats["backend"] == "scipy"
    with pytest.raises(em.EngineModelError, match="unknown backend 'fast'; choose one of "
                                                  "auto, scipy, compiled"):
        em.simulate(model, 0.02, backend="fast")


# --- time limits ---------------------------------------------------------------------
def test_a_set_abort_flag_ends_both_paths_before_the_first_step():
    sys_ = build_system(em.load_model(ROOT / "urdf" / "idler_6dof.urdf"))
    flag = np.ones(1, np.int8)
    for run in both(sys_, 0.01, abort=flag):
        assert (run.status, run.message, run.stats["aborted_at"]) == (-1, "aborted at t = 0 s",
                                                                      0.0)
        assert run.stats["nsteps"] == 0 and run.t[-1] == 0.0
    with pytest.raises(em.EngineModelError, match="^abort must be a numpy int8 array of "
                                                  "length 1$"):
        integrate_compiled(sys_, 0.0, 0.01, SolverSettings(), np.ones(1, bool))


@pytest.mark.parametrize("backend", ["compiled", "scipy"])
def test_time_limit_ends_a_long_run_in_time(backend):
    """The timing train over 1000 (compiled) or 20 (scipy) engine cycles at 2000 rpm would
    take minutes; with time_limit=2 its integration ends 2 s after it began (the timer sets
    the flag that the loop reads before each step; the compiled loop holds no GIL, which is
    why a flag and not an exception). Measured (issue 13, a loaded 2-core machine): the
    integration's own clock 2.00 s on both backends (it starts a few microseconds after the
    timer), the whole call 2.03 s (scipy) to 2.4 s (compiled: building the system and the
    Run), at t = 0.44 s of 24 s (compiled) and 0.0069 s of 1.2 s (scipy)."""
    path = ROOT / "urdf" / "timing_train_i6.urdf"
    model = em.load_model(path).with_speed(2000)
    # long enough that 2 s cannot finish it on a machine several times faster than this one
    # (the compiled loop ran 0.77 s of it in 2 s here after its second pass: 60 s at 1000)
    cycles = 1000 if backend == "compiled" else 20
    start = time.perf_counter()
    run = em.simulate(model, cycles=cycles, backend=backend, time_limit=2, check=False,
                      output_rate=2e4)
    wall = time.perf_counter() - start
    assert run.status == -1
    found = re.fullmatch(r"time limit of 2 s exceeded at t = (\S+) s", run.message)
    assert found, run.message
    t_reached = run.stats["aborted_at"]
    assert found[1] == f"{t_reached:.9g}" and t_reached == run.t[-1]
    assert 0 < t_reached < run.meta["window"][1] / 10        # the run would take >= 20 s
    assert 1.9 <= run.stats["wall_time"] <= 2.5      # the integrator's own clock
    assert 2.0 <= wall <= 2.0 + 3.0, wall
    with pytest.raises(em.SolverError, match="time limit of 0.5 s exceeded at t = "):
        em.simulate(model, cycles=cycles, backend=backend, time_limit=0.5, output_rate=2e4)


@pytest.mark.parametrize("value", [0, -1.0, float("inf"), float("nan"), "2", True])
def test_time_limit_must_be_a_positive_finite_number(value):
    model = em.load_model(ROOT / "urdf" / "gear_pair_linear.urdf")
    with pytest.raises(em.EngineModelError) as info:
        em.simulate(model, 0.01, time_limit=value)
    assert str(info.value) == (f"time_limit must be a positive finite number of seconds, "
                               f"got {value!r}")


# --- decimated output ------------------------------------------------------------------
def test_output_rate_keeps_one_sample_per_interval_and_every_contact_change():
    sys_ = build_system(em.load_model(ROOT / "urdf" / "idler_6dof.urdf"))
    full = integrate_compiled(sys_, 0.0, 0.05, SolverSettings())
    rate = 2000.0
    b = integrate_compiled(sys_, 0.0, 0.05, SolverSettings(output_rate=rate))
    a = integrate(sys_, 0.0, 0.05, SolverSettings(output_rate=rate))
    assert len(b.t) < len(full.t) / 3
    assert abs(len(b.t) - len(a.t)) <= 3
    np.testing.assert_array_equal(b.event_t, full.event_t)
    assert set(b.event_t) <= set(b.t)                # both samples of each change kept
    assert np.count_nonzero(np.isin(b.t, b.event_t)) == 2 * len(b.event_t)
    plain = ~np.isin(b.t, b.event_t)
    kept = b.t[plain]
    assert kept[0] == 0.0 and b.t[-1] == 0.05
    # a plain sample follows the previous kept sample by at least 1/rate, but the last
    gaps = np.diff(b.t)[plain[1:]][:-1]
    assert gaps.min() >= 1.0 / rate * (1 - 1e-12)
    np.testing.assert_allclose(b.x[-1], full.x[-1], rtol=0, atol=1e-12)


# --- the benchmark runs ----------------------------------------------------------------
def test_bench_quick_prints_a_ratio(peer):
    """(Skipped without ../shared/baseline/thesis_method.py: the ratios are against it.)"""
    result = subprocess.run([sys.executable, str(ROOT / "tools" / "bench.py"), "--quick"],
                            capture_output=True, text=True, cwd=ROOT, timeout=600)
    assert result.returncode == 0, result.stderr[-2000:]
    assert re.search(r"ratio\s+[0-9.]+x", result.stdout), result.stdout
