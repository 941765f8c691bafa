"""Centrifugal pendulum vibration absorber (issue 17): real bodies on revolute joints, so
their dynamics are Pinocchio's, checked against the linear theory of tuned absorbers and the
exact pendulum in a steadily turning frame.

References, written here independently of engine_model.absorber (Den Hartog, Mechanical
Vibrations, 4th ed., 1956, sec. 5.8; Shaw & Geist; ../shared/notes/remedies.md). A rotor of
inertia J turns at the mean speed W; ``count`` pendulums of mass m pivot on a circle of radius
R on it, their masses L beyond the pivots (point masses here unless said, I = 0), phi the
swing relative to the rotor. With a = m L^2 + I, b = m R L, c = a + b and a viscous damper
c_d on each swing, the linearised equations are
    a phi'' + c_d phi' + b W^2 phi = -c theta''
    (J + count (m (R + L)^2 + I)) theta'' + count c phi'' = torque,
solved below for a torque T cos(n W t) as a 2 x 2 complex system; with I = 0 and c_d = 0 the
rotor answers as a rigid body of J_eff(n) = J + count m (R + L)^2 n_a^2 / (n_a^2 - n^2),
n_a = sqrt(R / L). With the rotor held at constant speed W the swing obeys exactly
(m L^2 + I) phi'' + m R L W^2 sin(phi) = 0: a plain pendulum of circular frequency n_a W and
period 4 K(sin^2(A/2)) / (n_a W) at amplitude A (K the complete elliptic integral).

Margins of the 2 % comparison with the linear theory (the issue's tolerance), each small:
- non-linearity: the swing is ~0.05 rad; the neglected terms are O(phi^2) = 2.5e-3 of the
  response (the measured exact-tuning residual, which is nothing but non-linearity, is 1e-3
  of the free rotor's response and quadruples when phi doubles: asserted below);
- the pendulum's own inertia: zero in the point-mass cases, so the formula is exact in that
  respect; the case with I = m L^2 / 2 is compared with the general (a, b, c) solution;
- transients: each run starts on the linear steady state, so only the O(phi^2) mismatch
  starts free oscillations, at the coupled order n_a sqrt(1 + count m (R + L)^2 / J) = 2.24
  and at order 0; over 10 whole revolutions the excitation order sits on a bin of the
  Hann-windowed order spectrum and these >= 1.6 bins away, where the window passes <= 0.1
  of them: < 3e-4 of the response;
- the order analysis resamples over the rotor's own angle, which the response modulates by
  n Theta <= 0.01 rad: a relative error ~ (n Theta)^2 / 4 < 3e-5; integration at rtol 1e-9,
  with steps of at most 1/64 revolution so that the cubic Hermite resampling between the
  samples errs by ~ (2 pi n / 64)^4 / 384 < 1e-5.
"""
from __future__ import annotations

import math
import warnings
from pathlib import Path

import numpy as np
import pytest
from scipy.interpolate import CubicHermiteSpline
from scipy.optimize import brentq
from scipy.special import ellipk

from engine_model.absorber import Absorber
from engine_model.errors import ModelError
from engine_model.loader import load_model
from engine_model.orders import order_spectrum
from engine_model.simulate import simulate
from engine_model.spec.writer import absorber_bodies, absorber_element

J, MASS, R, L, COUNT, W = 0.02, 0.444, 0.06, 0.015, 2, 100.0   # kg m^2, kg, m, m, -, rad/s
N_A = math.sqrt(R / L)                    # 2: the tuned order
REVS = 10                                 # analysed revolutions: orders 1.6, 2, 2.4 on bins
T_END = (REVS + 0.25) * 2 * math.pi / W   # a little more, so that 10 whole revolutions fit
SWING = 0.05                              # rad, the pendulums' amplitude in the steady state
RTOL = 1e-9
MAX_STEP = 2 * math.pi / (64 * W)          # s: >= 64 samples per revolution for the resampling
NS = "urn:engine-model:gear-train:1"


def rotor_urdf(absorber: Absorber | None, *, order: float, torque: float, phase_deg: float,
               theta0: float = 0.0, omega0: float = W, phi0: float = 0.0,
               driven: bool = False) -> str:
    """A rotor on a continuous joint, loaded by torque cos(order theta - phase), or held at W."""
    bodies = ["  " + line for line in absorber_bodies(absorber) + [absorber_element(absorber)]
              ] if absorber else []
    swing = [f'  <em:initial joint="{j}" position="{phi0!r}"/>'
             for j in (absorber.joints if absorber else ())]
    excitation = (f'  <em:drive joint="rotor_rot" speed="{W!r}"/>' if driven else
                  f'  <em:load name="excitation" joint="rotor_rot" mean="0"><em:harmonic '
                  f'order="{order!r}" amplitude="{torque!r}" phase="{phase_deg!r}"/></em:load>')
    return "\n".join([
        '<?xml version="1.0"?>', f'<robot name="rotor" xmlns:em="{NS}">', '  <link name="world"/>',
        f'  <link name="rotor"><inertial><origin xyz="0 0 0"/><mass value="2.0"/><inertia '
        f'ixx="{J / 2!r}" iyy="{J / 2!r}" izz="{J!r}" ixy="0" ixz="0" iyz="0"/></inertial>',
        '    <em:gear teeth="40" module="0.003" pressure_angle="20" face_width="0.02"/></link>',
        '  <joint name="rotor_rot" type="continuous"><parent link="world"/><child link="rotor"/>'
        '<axis xyz="0 0 1"/></joint>',
        *bodies, excitation,
        f'  <em:initial joint="rotor_rot" velocity="{omega0!r}" position="{theta0!r}"/>',
        *swing, '</robot>']) + "\n"


def load_quietly(path: Path):
    with warnings.catch_warnings():          # a lone gear is in no mesh: said, and fine here
        warnings.simplefilter("ignore")
        return load_model(path)


def linear_response(order: float, torque: float, damping: float = 0.0, inertia: float = 0.0,
                    rotor: float = J) -> tuple[complex, complex]:
    """(Theta, Phi): complex amplitudes of rotor angle and swing for torque e^{i n W t}."""
    a, b = MASS * L * L + inertia, MASS * R * L
    c, w = a + b, order * W
    locked = rotor + COUNT * (MASS * (R + L) ** 2 + inertia)
    A = np.array([[-w * w * locked, -w * w * COUNT * c],
                  [-w * w * c, b * W * W - a * w * w + 1j * w * damping]])
    theta, phi = np.linalg.solve(A, [torque, 0.0])
    return complex(theta), complex(phi)


def steady_run(folder: Path, order: float, damping: float = 0.0, inertia: float = 0.0,
               swing: float = SWING):
    """A run that starts on the linear steady state with the pendulums swinging ``swing``
    rad: the torque's phase makes the swing's phase 0 at t = 0 (at rest at its extreme)."""
    _, phi = linear_response(order, 1.0, damping, inertia)
    torque = swing / abs(phi)
    theta, phi = linear_response(order, torque, damping, inertia)
    psi = float(np.angle(phi))
    theta0 = theta * np.exp(-1j * psi)
    absorber = Absorber("rotor", COUNT, MASS, R, L, inertia, damping)
    path = folder / f"absorbed_{order:g}_{damping:g}_{inertia:g}_{swing:g}.urdf"
    path.write_text(rotor_urdf(absorber, order=order, torque=float(torque),
                               phase_deg=math.degrees(psi), theta0=float(theta0.real),
                               omega0=float(W - order * W * theta0.imag),
                               phi0=float(abs(phi))))
    run = simulate(load_quietly(path), t_end=T_END, rtol=RTOL, max_step=MAX_STEP)
    return run, torque, theta


def order_amplitude(run, order: float) -> float:
    spectrum = order_spectrum(run, "speed", "rotor_rot", "rotor_rot")
    assert spectrum.revolutions == REVS
    return spectrum.amplitude_at(order)


@pytest.fixture(scope="module")
def folder(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("absorber")


@pytest.fixture(scope="module")
def runs(folder):
    """Runs made once per module, by (order, damping, inertia, swing)."""
    cache = {}

    def get(order, damping=0.0, inertia=0.0, swing=SWING):
        key = (order, damping, inertia, swing)
        if key not in cache:
            cache[key] = steady_run(folder, order, damping, inertia, swing)
        return cache[key]
    return get


def free_rotor_amplitude(folder: Path, order: float, torque: float) -> float:
    """The rotor without the absorber, same torque: its simulated order-n speed amplitude."""
    path = folder / f"bare_{order:g}.urdf"
    path.write_text(rotor_urdf(None, order=order, torque=torque, phase_deg=0.0))
    run = simulate(load_quietly(path), t_end=T_END, rtol=RTOL, max_step=MAX_STEP,
                   backend="scipy")
    return order_amplitude(run, order)


def bare_rotor_amplitude(order: float, torque: float) -> float:
    """The bare rotor's exact order-n speed amplitude over its own angle: from its energy,
    v(theta) = W sqrt(1 + eps sin(n theta)), eps = 2 T / (n J W^2), whose first Fourier
    coefficient is T / (J n W) (1 + O(eps^2)) (eps is up to 0.04 here)."""
    eps = 2 * torque / (order * J * W * W)
    u = 2 * math.pi * np.arange(4096) / 4096    # periodic and smooth: the mean is exact
    return float(2 * np.mean(W * np.sqrt(1 + eps * np.sin(u)) * np.sin(u)))


@pytest.mark.parametrize("detuning, inertia", [(0.8, 0.0), (1.2, 0.0), (0.6, 0.5)])
def test_rotor_order_response_follows_the_linear_absorber_theory(runs, folder, detuning,
                                                                 inertia):
    """Rotor speed at order n = detuning x n_a with and without the absorber: the ratio is
    J / J_eff(n) (remedies.md) for point masses; with I = inertia m L^2 the general
    solution. The bare rotor's own answer is T / (J n W) (to its own non-linearity, which
    ``bare_rotor_amplitude`` takes exactly)."""
    order = detuning * N_A
    run, torque, theta = runs(order, inertia=inertia * MASS * L * L)
    with_absorber = order_amplitude(run, order)
    without = free_rotor_amplitude(folder, order, torque)
    assert without == pytest.approx(bare_rotor_amplitude(order, torque), rel=2e-5)
    if inertia == 0.0:
        j_eff = J + COUNT * MASS * (R + L) ** 2 * N_A ** 2 / (N_A ** 2 - order ** 2)
        expected = J / j_eff
        # the two forms of the theory agree
        assert abs(theta) * order * W == pytest.approx(torque / (abs(j_eff) * order * W),
                                                       rel=1e-12)
    else:
        expected = abs(theta) * order * W / (torque / (J * order * W))
    assert with_absorber / without == pytest.approx(abs(expected), rel=0.02)
    swing = np.abs(run.q("rotor_pendulum1_pivot"))
    assert swing.max() == pytest.approx(SWING, rel=0.05)   # the small amplitude it claims


def test_exactly_tuned_absorber_cancels_the_rotor_order_response(runs, folder):
    """n = n_a: J_eff is infinite in the undamped linear theory, so what is left is set by
    the non-linearity: the swing's frequency falls with amplitude (A^2/16 for a pendulum),
    which detunes the absorber by ~A^2/8 in n^2 and leaves J / |J_eff| ~ J A^2 / (8 count m
    (R + L)^2) = 1.3e-3 at A = 0.05. Asserted: below 2 % of the free rotor's response (the
    issue), and an A^2 law (doubling A multiplies it by 4, within 25 %)."""
    run, torque, _ = runs(N_A)
    residual = order_amplitude(run, N_A) / free_rotor_amplitude(folder, N_A, torque)
    assert residual < 0.02
    assert residual == pytest.approx(J * SWING ** 2 / (8 * COUNT * MASS * (R + L) ** 2),
                                     rel=0.5)
    run2, torque2, _ = runs(N_A, swing=2 * SWING)
    residual2 = order_amplitude(run2, N_A) / free_rotor_amplitude(folder, N_A, torque2)
    assert residual2 / residual == pytest.approx(4.0, rel=0.25)


def test_damping_sets_the_residual_at_exact_tuning(runs, folder):
    """With a damper c_d on each swing the tuned absorber's J_eff stays finite,
    J_eff = J + count m (R+L)^2 - i count c^2 n W / c_d, and the rotor keeps J / |J_eff| of
    its response (about J c_d / (count c^2 n W), linear in c_d): 0.0994 here."""
    damping = 5e-4
    run, torque, theta = runs(N_A, damping=damping)
    residual = order_amplitude(run, N_A) / free_rotor_amplitude(folder, N_A, torque)
    expected = abs(theta) * N_A * W / (torque / (J * N_A * W))
    assert expected == pytest.approx(0.0994, abs=5e-4)
    assert residual == pytest.approx(expected, rel=0.02)
    assert run.dissipated[-1] > 0


def test_undamped_absorber_balances_energy(runs):
    """No damper anywhere: kinetic + potential energy changes by the loads' work (1e-6)."""
    run, *_ = runs(0.8 * N_A)
    scale = np.abs(run.work_in).max()
    assert scale > 0 and run.dissipated[-1] == 0.0
    assert np.abs(run.energy_balance_error()).max() <= 1e-6 * scale


@pytest.mark.parametrize("amplitude", [0.05, 1.0])
def test_free_swing_on_a_steadily_turning_rotor_is_the_exact_pendulum(folder, amplitude):
    """Rotor held at W: the swing has the period 4 K(sin^2(A/2)) / (n_a W) of the exact
    pendulum (to 1e-6), the small one swings at order n_a of the rotor (the order spectrum's
    peak; the period within A^2/16 + 1e-4 of the linear one), the large one 6.6 % slower
    (amplitude detuning, from Pinocchio's non-linear dynamics)."""
    absorber = Absorber("rotor", COUNT, MASS, R, L)
    path = folder / f"swing_{amplitude:g}.urdf"
    path.write_text(rotor_urdf(absorber, order=1.0, torque=0.0, phase_deg=0.0, phi0=amplitude,
                               driven=True))
    run = simulate(load_quietly(path), t_end=T_END, rtol=1e-10)
    t, phi, rate = run.t, run.q(absorber.joints[0]), run.v(absorber.joints[0])
    keep = np.r_[True, np.diff(t) > 0]
    t, phi, rate = t[keep], phi[keep], rate[keep]
    curve = CubicHermiteSpline(t, phi, rate)
    ups = np.flatnonzero((phi[:-1] < 0) & (phi[1:] >= 0))
    crossings = np.array([brentq(curve, t[i], t[i + 1], xtol=1e-15) for i in ups])
    period = (crossings[-1] - crossings[0]) / (len(crossings) - 1)
    exact = 4 * ellipk(math.sin(amplitude / 2) ** 2) / (N_A * W)
    assert period == pytest.approx(exact, rel=1e-6)
    linear = 2 * math.pi / (N_A * W)
    if amplitude < 0.1:
        assert abs(period / linear - 1) < amplitude ** 2 / 16 + 1e-4
        spectrum = order_spectrum(run, "speed", absorber.joints[0], "rotor_rot")
        assert spectrum.peak()[0] == pytest.approx(N_A, abs=0.5 / REVS)
    else:
        assert period / linear - 1 == pytest.approx(0.0663, abs=5e-4)
    assert np.abs(run.energy_balance_error()).max() <= 1e-6 * np.abs(run.work_in).max()
    assert run.stats["backend"] == "compiled"     # the planar mass block (mass_blocks.py)


# --- the element and its bodies: one-line errors naming file, line and thing -----------------
def bad_file(folder: Path, old: str, new: str, extra: str = "") -> tuple[Path, str]:
    text = rotor_urdf(Absorber("rotor", COUNT, MASS, R, L), order=1.6, torque=1.0,
                      phase_deg=0.0)
    assert old in text
    text = text.replace(old, new, 1).replace("</robot>", extra + "</robot>")
    path = folder / "bad.urdf"
    path.write_text(text)
    return path, text


def line_of(text: str, fragment: str) -> int:
    return text[:text.index(fragment)].count("\n") + 1


ELEMENT = '<em:absorber gear="rotor" count="2" mass="0.444" pivot_radius="0.06" length="0.015"/>'


@pytest.mark.parametrize("old, new, extra, at, expected", [
    ('mass="0.444" pivot', 'mass="-1" pivot', "", "<em:absorber",
     "absorber on 'rotor': mass must be > 0 kg, got -1"),
    ('count="2"', 'count="2.5"', "", "<em:absorber",
     "absorber on 'rotor': count must be a whole number 1 .. 64, got 2.5"),
    ('length="0.015"/>', 'lenght="0.015"/>', "", "<em:absorber",
     "absorber: unknown attribute 'lenght'; did you mean 'length'?"),
    ('gear="rotor" count', 'gear="rotr" count', "", "<em:absorber",
     "absorber on 'rotr': no gear link named 'rotr' (a link with an <em:gear>)"),
    ('mass="0.444" pivot', 'mass="0.5" pivot', "", '<origin xyz="0.015 0 0"/>',
     "absorber on 'rotor': pendulum link 'rotor_pendulum1': mass 0.444 kg, the absorber's "
     "mass is 0.5 kg"),
    ('pivot_radius="0.06"', 'pivot_radius="0.05"', "", '<joint name="rotor_pendulum1_pivot"',
     "absorber on 'rotor': pendulum joint 'rotor_pendulum1_pivot': pivot at radius 0.06 m, "
     "the absorber's pivot_radius is 0.05 m"),
    ('length="0.015"/>', 'length="0.02"/>', "", '<origin xyz="0.015 0 0"/>',
     "absorber on 'rotor': pendulum link 'rotor_pendulum1': centre of mass 0.015 m from the "
     "pivot at 0 deg off the radius; the absorber puts it 0.02 m radially outward"),
    ('count="2"', 'count="3"', "", "<em:absorber",
     "absorber on 'rotor': no joint 'rotor_pendulum3_pivot' (count 3 needs "
     "rotor_pendulum1_pivot .. rotor_pendulum3_pivot)"),
    ('count="2"', 'count="1"', "", '<joint name="rotor_pendulum2_pivot"',
     "absorber on 'rotor': joint 'rotor_pendulum2_pivot' follows the absorber's naming, but "
     "its count is 1"),
    ('<origin xyz="-0.06 0 0" rpy="0 0 3.141592653589793"/>',
     '<origin xyz="0 0.06 0" rpy="0 0 1.5707963267948966"/>', "",
     '<joint name="rotor_pendulum2_pivot"',
     "absorber on 'rotor': pendulum joint 'rotor_pendulum2_pivot': pivot at 90 deg from the "
     "first, equal spacing puts it at 180 deg"),
    ('<axis xyz="0 0 1"/><limit', '<axis xyz="1 0 0"/><limit', "",
     '<joint name="rotor_pendulum1_pivot"',
     "absorber on 'rotor': pendulum joint 'rotor_pendulum1_pivot': axis [1.0, 0.0, 0.0] is not "
     "the gear's axis [0.0, 0.0, 1.0]"),
    ("", "", '  <em:spring joint="rotor_pendulum1_pivot" stiffness="0" damping="1"/>\n',
     '<joint name="rotor_pendulum1_pivot"',
     "absorber on 'rotor': pendulum joint 'rotor_pendulum1_pivot' carries another element; "
     "the pendulums' damping is the absorber's damping="),
    ("", "", "  " + ELEMENT + "\n", "__second__",
     "absorber on 'rotor': a second absorber on this gear"),
])
def test_a_bad_absorber_element_or_body_is_one_line_naming_file_and_line(folder, old, new,
                                                                         extra, at, expected):
    path, text = bad_file(folder, old, new, extra)
    line = (text.rindex("<em:absorber") if at == "__second__" else None)
    line = (text[:line].count("\n") + 1) if line is not None else line_of(text, at)
    with pytest.raises(ModelError) as info:
        load_quietly(path)
    assert str(info.value) == f"{path}:{line}: {expected}"


def test_damping_puts_a_damper_on_every_pendulum_joint(folder):
    path, _ = bad_file(folder, ELEMENT, ELEMENT.replace("/>", ' damping="0.002"/>'))
    train = load_quietly(path)
    dampers = {s.joint: (s.stiffness, s.damping) for s in train.springs}
    assert dampers == {"rotor_pendulum1_pivot": (0.0, 0.002), "rotor_pendulum2_pivot": (0.0, 0.002)}
    assert train.absorbers[0].damping == 0.002


# --- the train spec ------------------------------------------------------------------------
SPEC = """\
[train]
name = "absorbed"

[defaults]
module = 0.003
face_width = 0.025
backlash = 100e-6
bearing_stiffness = 2e8
damping_ratio = 0.1

[[gear]]
name = "crank"
teeth = 36
at = [0, 0]

[[gear]]
name = "cam"
teeth = 72
mesh_with = "crank"
angle = 90
absorber = { count = 4, mass = 0.1, pivot_radius = 0.06, length = 0.015 }

[drive]
gear = "crank"
speed_rpm = 1200

[[load]]
name = "injector"
gear = "cam"
mean = 20
harmonics = [[2, 30, 0], [3, 20, 0]]
"""


def build(tree, text: str) -> Path:
    from engine_model.spec import build_urdf
    spec = tree.root / "urdf" / "absorbed.toml"
    spec.write_text(text)
    out = spec.with_suffix(".urdf")
    out.write_text(build_urdf(spec, out, shown=spec.name))
    return out


def test_spec_absorber_builds_pendulum_bodies_that_pinocchio_places_on_the_gear(tree):
    """Pinocchio's frames (not our writer's numbers): pivots at R from the cam's centre every
    90 deg, centres of mass at R + L on the same radii; check names the tuned order and
    J_eff at the load's orders: infinite at 2, J + 4 m (R + L)^2 n_a^2/(n_a^2 - 9) at 3."""
    import pinocchio as pin
    train = load_model(build(tree, SPEC))
    (absorber,) = train.absorbers
    assert (absorber.gear, absorber.count, absorber.mass) == ("cam", 4, 0.1)
    model = pin.buildModelFromXML(train.urdf)
    data = model.createData()
    pin.forwardKinematics(model, data, pin.neutral(model))
    centre = data.oMi[model.getJointId("cam_rot")].translation
    for i in range(1, 5):
        pivot = data.oMi[model.getJointId(f"cam_pendulum{i}_pivot")]
        radial = pivot.translation - centre
        assert np.linalg.norm(radial) == pytest.approx(R, rel=1e-12)
        assert math.degrees(math.atan2(radial[1], radial[0])) % 360 == pytest.approx(
            90 * (i - 1), abs=1e-9)
        com = pivot.act(model.inertias[model.getJointId(f"cam_pendulum{i}_pivot")].lever)
        assert com - centre == pytest.approx(radial * (R + L) / R, abs=1e-15)
    text = train.describe()
    assert "tuned order 2 per revolution of cam" in text
    assert "load injector: order 2 of cam: exactly tuned" in text
    j_cam = train.absorbers[0].gear_inertia
    j_eff = j_cam + 4 * 0.1 * (R + L) ** 2 * 4 / (4 - 9)
    assert f"order 3 of cam: effective inertia {j_eff:.6g} kg m^2" in text


@pytest.mark.parametrize("value, key, expected", [
    ("{ count = 0, mass = 0.1, pivot_radius = 0.06, length = 0.015 }", "count",
     "'count' must be a whole number >= 1, got 0"),
    ("{ count = 4, mass = -0.1, pivot_radius = 0.06, length = 0.015 }", "mass",
     "'mass' must be > 0 kg, got -0.1"),
    ("{ count = 4, mass = 0.1, pivot_radius = 0.06, lenght = 0.015 }", "lenght",
     "unknown key 'lenght'; did you mean 'length'?"),
    ("{ count = 4, mass = 0.1, pivot_radius = 60, length = 0.015 }", "pivot_radius",
     "'pivot_radius' 60 m is implausible; was it given in mm?"),
    ("{ count = 4, mass = 0.1, pivot_radius = 0.09, length = 0.015 }", "length",
     "the pendulum masses at pivot_radius + length = 105 mm reach the gear's root circle "
     "(104.25 mm)"),
    ("{ count = 4, mass = 0.1, pivot_radius = 0.06, length = 0.015, damping = -1 }", "damping",
     "'damping' must be >= 0 N m s/rad, got -1.0"),
    ("3", "absorber", None),
])
def test_bad_spec_absorber_values_name_file_line_and_key(tree, value, key, expected):
    from engine_model.spec import SpecError
    text = SPEC.replace("{ count = 4, mass = 0.1, pivot_radius = 0.06, length = 0.015 }", value)
    line = line_of(text, "absorber = ")
    with pytest.raises(SpecError) as info:
        build(tree, text)
    if expected is None:
        assert str(info.value) == (f"absorbed.toml:{line}: gear 'cam': 'absorber' must be a "
                                   f"table {{ count = N, mass = kg, pivot_radius = m, length "
                                   f"= m }}")
    else:
        assert str(info.value) == f"absorbed.toml:{line}: gear 'cam': absorber: {expected}"


def test_viewer_draws_each_pendulum_as_a_disc_at_its_mass(folder):
    """The disc of pendulum i sits where the mass is: pivot R (cos, sin)(theta + psi_i) plus
    L (cos, sin)(theta + psi_i + phi_i), theta and phi from the run (the swing drawn as it is,
    not magnified)."""
    from engine_model.viewer.scene import build_scene
    absorber = Absorber("rotor", 3, MASS, R, L)
    path = folder / "drawn.urdf"
    path.write_text(rotor_urdf(absorber, order=1.0, torque=0.0, phase_deg=0.0, phi0=0.4,
                               driven=True))
    train = load_quietly(path)
    run = simulate(train, t_end=0.02, rtol=1e-9)
    scene = build_scene(run, train, exaggerate=10.0, slowdown=1.0, fps=240)
    assert [p.link for p in scene.pendulums] == list(absorber.links)
    keep = np.r_[True, np.diff(run.t) > 0]

    def at(joint, t):          # the run's samples joined by cubic Hermite pieces
        return float(CubicHermiteSpline(run.t[keep], run.q(joint)[keep],
                                        run.v(joint)[keep])(t))
    for k in (0, scene.nframes // 2, scene.nframes - 1):
        t = scene.t[k]
        theta = at("rotor_rot", t)
        for i, part in enumerate(scene.pendulums):
            phi = at(part.joint, t)
            psi = theta + 2 * math.pi * i / 3
            mass = (R * np.array([math.cos(psi), math.sin(psi)])
                    + L * np.array([math.cos(psi + phi), math.sin(psi + phi)]))
            drawn = scene.poses[k, scene.link_index(part.link)] @ part.in_link
            assert drawn[:2, 3] == pytest.approx(mass, abs=1e-9)


def test_check_prints_the_absorber_and_refuses_a_bad_one_in_one_line(folder):
    from click.testing import CliRunner
    from engine_model.cli import main
    path, _ = bad_file(folder, "", "")
    good = CliRunner().invoke(main, ["check", str(path)])
    assert good.exit_code == 0
    assert "absorber on rotor: 2 pendulums of 0.444 kg, pivot radius 60 mm" in good.stdout
    assert "tuned order 2 per revolution of rotor" in good.stdout
    path, text = bad_file(folder, 'mass="0.444" pivot', 'mass="0.5" pivot')
    bad = CliRunner().invoke(main, ["check", str(path)])
    assert bad.exit_code != 0 and bad.stdout == ""
    line = line_of(text, '<origin xyz="0.015 0 0"/>')
    assert bad.stderr.strip().splitlines() == [
        f"engine-model: error: {path}:{line}: absorber on "
        f"'rotor': pendulum link 'rotor_pendulum1': mass 0.444 kg, the absorber's mass is 0.5 kg"]
