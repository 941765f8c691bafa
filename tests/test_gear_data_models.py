"""Models written from gear data (issue 4): ISO 6336 stiffness, damping ratios, lines of
action per flank, time-varying stiffness, modes; and joint-space contacts with cams."""
from __future__ import annotations

import numpy as np
import pytest
from click.testing import CliRunner

import engine_model as em
from engine_model.cli import main
from engine_model.gears import GearPair
from engine_model.system import build_system

NS = 'xmlns:em="urn:engine-model:gear-train:1"'
Z1, Z2, MODULE, ALPHA, WIDTH = 30, 60, 3.5e-3, 20.0, 0.02
I1, I2, M1, M2 = 0.0009, 0.022, 0.75, 3.5


def gear(name, x, mass, izz, teeth):
    return f"""
  <link name="{name}_cx"/><link name="{name}_cy"/>
  <link name="{name}"><inertial><mass value="{mass}"/>
    <inertia ixx="{izz / 2}" iyy="{izz / 2}" izz="{izz}" ixy="0" ixz="0" iyz="0"/></inertial>
    <em:gear teeth="{teeth}" module="{MODULE}" pressure_angle="{ALPHA}" face_width="{WIDTH}"/>
  </link>
  <joint name="{name}_x" type="prismatic"><parent link="world"/><child link="{name}_cx"/>
    <origin xyz="{x!r} 0 0"/><axis xyz="1 0 0"/><limit lower="-1" upper="1" effort="1" velocity="1"/>
    <em:bearing stiffness="5e6" damping="500"/></joint>
  <joint name="{name}_y" type="prismatic"><parent link="{name}_cx"/><child link="{name}_cy"/>
    <origin xyz="0 0 0"/><axis xyz="0 1 0"/><limit lower="-1" upper="1" effort="1" velocity="1"/>
    <em:bearing stiffness="5e6" damping="500"/></joint>
  <joint name="{name}_rot" type="continuous"><parent link="{name}_cy"/><child link="{name}"/>
    <origin xyz="0 0 0"/><axis xyz="0 0 1"/></joint>"""


def pair_model(tree, mesh_extra="", loads=""):
    centre = (Z1 + Z2) * MODULE / 2
    text = (f'<?xml version="1.0"?>\n<robot name="geared" {NS}>\n<link name="world"/>'
            + gear("g1", 0.0, M1, I1, Z1) + gear("g2", centre, M2, I2, Z2) +
            f'\n  <em:mesh name="mesh" gear_a="g1" gear_b="g2" stiffness="iso6336" '
            f'damping_ratio="0.05" backlash="100e-6" line_of_action="auto" {mesh_extra}/>\n'
            + loads + "\n</robot>\n")
    return tree.write("geared.urdf", text)


def reference_pair():
    return GearPair(Z1, Z2, MODULE, ALPHA, WIDTH, center_distance=(Z1 + Z2) * MODULE / 2)


def test_iso6336_stiffness_and_damping_ratio_are_derived(tree):
    model = em.load_model(pair_model(tree))
    mesh = model.mesh("mesh")
    k = reference_pair().mesh_stiffness()
    assert mesh.stiffness == pytest.approx(k, rel=1e-12)
    rb1, rb2 = reference_pair().base_radius1, reference_pair().base_radius2
    m_eff = 1.0 / (rb1 ** 2 / I1 + rb2 ** 2 / I2)
    assert mesh.damping == pytest.approx(2 * 0.05 * np.sqrt(k * m_eff), rel=1e-9)
    assert model.gears[0].base_radius == pytest.approx(rb1, rel=1e-12)


def test_check_prints_what_it_derived(tree):
    path = pair_model(tree)
    result = CliRunner().invoke(main, ["check", str(path)])
    assert result.exit_code == 0, result.output
    pair = reference_pair()
    assert f"contact ratio {pair.contact_ratio:.4f}" in result.stdout
    assert f"k = {pair.mesh_stiffness():.6g} N/m" in result.stdout
    assert "damping ratio 0.05 with effective mass" in result.stdout


def test_auto_lines_of_action_are_mirror_images_at_the_operating_pressure_angle(tree):
    mesh = em.load_model(pair_model(tree)).mesh("mesh")
    alpha = np.radians(reference_pair().operating_pressure_angle_deg)
    np.testing.assert_allclose(mesh.line_of_action, [np.sin(alpha), np.cos(alpha), 0], atol=1e-12)
    np.testing.assert_allclose(mesh.line_of_action_back, [-np.sin(alpha), np.cos(alpha), 0],
                               atol=1e-12)


def test_flank_change_mirrors_the_bearing_force(tree):
    """Reconstruct the mesh force on gear 1 from its bearings' dynamics,
    m a + c v + k q = F_mesh, and compare its direction on each flank with the flank's line:
    the x component changes sign with the flank, the y component does not."""
    loads = ('<em:load name="T1" joint="g1_rot" mean="0"><em:harmonic order="2" amplitude="30"/>'
             '</em:load><em:initial joint="g1_rot" velocity="-100"/>'
             '<em:initial joint="g2_rot" velocity="50"/>')
    model = em.load_model(pair_model(tree, loads=loads))
    run = em.simulate(model, t_end=0.05, rtol=1e-9)
    s = run.mesh_state("mesh")
    assert (s == 1).any() and (s == -1).any()
    fx = M1 * run.a("g1_x") + 500 * run.v("g1_x") + 5e6 * run.q("g1_x")
    fy = M1 * run.a("g1_y") + 500 * run.v("g1_y") + 5e6 * run.q("g1_y")
    F = run.mesh_force("mesh")
    mesh = model.mesh("mesh")
    for state, n in ((1, mesh.line_of_action), (-1, mesh.line_of_action_back)):
        sel = (s == state) & (np.abs(F) > 50)
        np.testing.assert_allclose(fx[sel], -F[sel] * n[0], rtol=1e-5, atol=1e-3)
        np.testing.assert_allclose(fy[sel], -F[sel] * n[1], rtol=1e-5, atol=1e-3)
    drive = np.abs(F) > 50
    assert np.sign(fx[drive & (s == 1)] / F[drive & (s == 1)]).max() == \
        -np.sign(fx[drive & (s == -1)] / F[drive & (s == -1)]).max()


def test_contact_ratio_stiffness_variation(tree):
    mesh = em.load_model(pair_model(tree, 'stiffness_variation="contact_ratio"')).mesh("mesh")
    table = mesh.stiffness_variation
    eps = reference_pair().contact_ratio
    assert table.period == pytest.approx(2 * np.pi / Z1, rel=1e-12)
    theta = np.linspace(0, table.period, 20001)
    f = table(theta)
    assert f.mean() == pytest.approx(1.0, abs=2e-3)
    assert f.max() / f.min() == pytest.approx(1.75, rel=1e-3)
    double = (f > 0.5 * (f.max() + f.min())).mean()
    assert double == pytest.approx(eps - 1, abs=0.01)


def test_varying_stiffness_run_balances_energy(tree):
    loads = ('<em:load name="T2" joint="g2_rot" torque="20"/><em:load name="T1" joint="g1_rot" '
             'torque="10"/><em:initial joint="g1_rot" velocity="-100"/>'
             '<em:initial joint="g2_rot" velocity="50"/>')
    model = em.load_model(pair_model(tree, 'stiffness_variation="contact_ratio"', loads))
    run = em.simulate(model, t_end=0.02, rtol=1e-10)
    assert np.abs(run.energy_balance_error()).max() <= 1e-6 * np.abs(run.work_in).max()


def test_iso6336_needs_gear_geometry(tree):
    path = pair_model(tree)
    text = path.read_text().replace(f' face_width="{WIDTH}"', "", 1)
    path.write_text(text)
    with pytest.raises(em.ModelError) as info:
        em.load_model(path)
    assert str(info.value).endswith("mesh 'mesh': stiffness=\"iso6336\" needs module, "
                                    "pressure_angle and face_width on gear 'g1'")


def test_modes_api_and_cli(tree):
    result = em_modes = None
    from engine_model.analytic import modes
    em_modes = modes(em.load_model(pair_model(tree)))
    assert em_modes.is_rigid.sum() == 2
    assert len(em_modes.shapes) == len(em_modes.oscillating) == 5
    assert all(set(shape) == set(em_modes.joint_names) for shape in em_modes.shapes)
    out = CliRunner().invoke(main, ["modes", str(pair_model(tree)), "--flank", "back"])
    assert out.exit_code == 0 and "back flank" in out.stdout


# --- cams and one-sided contacts ------------------------------------------------------
L, BETA, MASS, KS, PRELOAD, KC = 0.012, np.radians(120.0), 0.4, 40e3, 300.0, 2e8


def cam_model(tree, speed):
    """A camshaft driven at ``speed`` with a lobe lifting a follower (spring with preload):
    lift = L sin^4(pi th / beta) for 0 <= th <= beta (acceleration continuous)."""
    angle = np.linspace(0, 360, 721)
    th = np.radians(angle)
    lift = np.where(th <= BETA, L * np.sin(np.pi * th / BETA) ** 4, 0.0)
    lift[-1] = lift[0]
    (tree.root / "torques" / "lift.csv").write_text(
        "angle_deg,lift_m\n" + "".join(f"{a:g},{float(v)!r}\n" for a, v in zip(angle, lift)))
    y0 = -PRELOAD / (KC + KS)
    text = f"""<?xml version="1.0"?>
<robot name="cam" {NS}>
  <link name="world"/>
  <link name="cam"><inertial><mass value="2"/><inertia ixx="1e-3" iyy="1e-3" izz="2e-3" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="follower"><inertial><mass value="{MASS}"/><inertia ixx="1e-5" iyy="1e-5" izz="1e-5" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="cam_rot" type="continuous"><parent link="world"/><child link="cam"/><axis xyz="0 0 1"/></joint>
  <joint name="follower_y" type="prismatic"><parent link="world"/><child link="follower"/>
    <origin xyz="0.05 0 0"/><axis xyz="0 1 0"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
  <em:spring joint="follower_y" stiffness="{KS}" damping="5" preload="{PRELOAD}"/>
  <em:contact name="lobe" joints="follower_y" coefficients="-1" cam_joint="cam_rot"
              cam_file="../torques/lift.csv" stiffness="{KC}" damping="20"/>
  <em:drive joint="cam_rot" speed="{float(speed)!r}"/>
  <em:initial joint="cam_rot" velocity="{float(speed)!r}"/>
  <em:initial joint="follower_y" position="{float(y0)!r}"/>
</robot>
"""
    return tree.write("cam.urdf", text)


def critical_speed():
    """Lift-off at the nose, where the lift's acceleration is -4 L (pi/beta)^2 omega^2, when
    m 4 L (pi / beta)^2 omega^2 > preload + k_s L (rigid follower, quasi-static)."""
    return np.sqrt((PRELOAD + KS * L) / (MASS * 4 * L * (np.pi / BETA) ** 2))


def test_follower_stays_on_the_cam_below_the_lift_off_speed(tree):
    omega = 0.8 * critical_speed()
    model = em.load_model(cam_model(tree, omega))
    run = em.simulate(model, t_end=2 * 2 * np.pi / omega, rtol=1e-9)
    assert run.stats["contact_changes"] == 0
    assert run.mesh_state("lobe").min() == 1
    lift_seen = run.q("follower_y").max()
    assert lift_seen == pytest.approx(L, abs=2e-4)
    assert np.abs(run.energy_balance_error()).max() <= 1e-6 * np.abs(run.work_in).max() + 1e-9


def test_follower_lifts_off_above_the_lift_off_speed(tree):
    omega = 1.3 * critical_speed()
    model = em.load_model(cam_model(tree, omega))
    run = em.simulate(model, t_end=2 * 2 * np.pi / omega, rtol=1e-9)
    ev = run.contact_events("lobe")
    assert len(ev) >= 2 and ev.after[0] == 0                  # leaves the cam first
    theta = np.mod(run.q("cam_rot")[np.searchsorted(run.t, ev.t[0])], 2 * np.pi)
    assert 0.2 * BETA < theta < 0.8 * BETA                     # around the nose
    rattle = em.impact_impulse(run, v_min=0.0, f_min=0.0)
    assert rattle["lobe"] > 0 and rattle["total"] == 0.0       # contacts are not gear rattle
    assert np.abs(run.energy_balance_error()).max() <= 1e-6 * np.abs(run.work_in).max() + 1e-9


def test_damping_ratio_holds_driven_joints(tree):
    """With gear 1 driven (infinite effective inertia), the mesh's effective mass is gear 2's
    alone: m_e = I2 / r_b2^2."""
    path = pair_model(tree, loads='<em:drive joint="g1_rot" speed="-100"/>'
                      '<em:initial joint="g1_rot" velocity="-100"/>'
                      '<em:initial joint="g2_rot" velocity="50"/>')
    mesh = em.load_model(path).mesh("mesh")
    rb2 = reference_pair().base_radius2
    assert mesh.damping == pytest.approx(2 * 0.05 * np.sqrt(mesh.stiffness * I2 / rb2 ** 2),
                                         rel=1e-9)


def test_campbell_orders_and_plot(tree, tmp_path):
    """Gear 1 driven: the mesh's tooth order is z1 per drive revolution, a 2nd-order
    harmonic load on gear 2 (turning at z1/z2 of the drive) is order 2 z1/z2."""
    from engine_model.analytic import campbell_plot, excitation_orders
    path = pair_model(tree, loads='<em:drive joint="g1_rot" speed="-100"/>'
                      '<em:load name="L" joint="g2_rot" mean="1"><em:harmonic order="2" '
                      'amplitude="1"/></em:load>'
                      '<em:initial joint="g1_rot" velocity="-100"/>'
                      '<em:initial joint="g2_rot" velocity="50"/>')
    model = em.load_model(path)
    orders = dict(excitation_orders(model))
    assert orders["mesh mesh (tooth)"] == pytest.approx(Z1)
    assert orders["load L x2"] == pytest.approx(2 * Z1 / Z2)
    png = campbell_plot(model, tmp_path / "campbell.png", np.linspace(500, 3000, 50))
    assert png.stat().st_size > 10_000
