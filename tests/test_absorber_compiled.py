"""The centrifugal pendulum absorber on the compiled path (issue 17): the planar evaluation
of the configuration-dependent mass block (engine_model/physics/planar_block.py) against
Pinocchio's CRBA and non-linear effects, its compiled twin against it, and compiled runs of
absorber models against the scipy path.

Margins of the block against Pinocchio. Both evaluate the same sums of products of the same
geometry, in other orders and through other intermediate quantities (rotation matrices and
spatial inertias in Pinocchio, planar twists here). An entry of M_b sums over the <= 5
bodies of the block terms of <= 4 rounded factors (one a sine or cosine, within 1 ulp), each
term within ~6 eps of itself and each at most max|M_b|, so one evaluation is within
5 x (6 + 1) = 35 eps max|M_b| and the two within 70 eps: asserted at 128 eps max|M_b|
(measured: 0.25 eps over 200 states). b and g likewise, on the scales max|M_b| |v|^2 and
the gravity force's. The accelerations solve M a = r: their error is kappa(M) times that,
asserted with kappa measured on the spot.
Twin against reference: the same IEEE operations in the same order except that the reference
rotates with numpy 2-vectors (the same products and sums) and numba calls the C library's
sin/cos where numpy's math calls the same library: bit-equal expected, asserted to 8 ulp of
the row's largest entry (measured: equal bit for bit).
"""
from __future__ import annotations

import re

import numpy as np
import pytest

from engine_model.absorber import Absorber
from engine_model.loader import load_model
from engine_model.physics.planar_block import block_solve, block_solve_jit, planar_block_jit
from engine_model.spec.writer import absorber_bodies, absorber_element
from engine_model.system import build_system
from test_compiled import gear as compiled_gear

EPS = np.finfo(float).eps
NS = 'xmlns:em="urn:engine-model:gear-train:1"'


def gear(name, x, mass, izz, teeth):
    """test_compiled's gear on x, y bearings, the bearings undamped (the energy balance)."""
    return compiled_gear(name, x, mass, izz, teeth).replace('damping="500"', 'damping="0"')


ABSORBER = Absorber("g2", 3, 0.05, 0.04, 0.01, inertia=1e-6)


SPEEDS = {"g1_rot": -100.0, "g2_rot": 50.0}       # rad/s: the mesh's ratio is 2


def absorbed_pair(tree, *, damping=0.0, drive=None, gravity="0 -9.81 0", absorber=ABSORBER):
    """A geared pair on bearings, the large gear carrying a pendulum absorber, gravity in
    the gear plane; undamped unless ``damping`` (mesh damping ratio); ``drive``: the joint
    held at its speed (g1_rot: outside the varying block, g2_rot: in it), else a harmonic
    load on g1 (also when g2 is driven)."""
    centre = 90 * 0.0035 / 2
    excitation = (f'<em:drive joint="{drive}" speed="{SPEEDS[drive]!r}"/>' if drive else "")
    if drive != "g1_rot":
        excitation += ('<em:load name="T1" joint="g1_rot" mean="2"><em:harmonic order="3" '
                       'amplitude="1.5" phase="0.3"/></em:load>')
    text = (f'<?xml version="1.0"?>\n<robot name="absorbed" {NS}>\n<link name="world"/>'
            + gear("g1", 0.0, 0.75, 0.0009, 30) + gear("g2", centre, 3.5, 0.022, 60)
            + "\n".join("  " + line for line in absorber_bodies(absorber))
            + f"""
  {absorber_element(absorber)}
  <em:gravity xyz="{gravity}"/>
  <em:mesh name="mesh" gear_a="g1" gear_b="g2" stiffness="2e8" damping_ratio="{damping}"
           backlash="100e-6" line_of_action="auto"/>
  {excitation}
  <em:load name="T2" joint="g2_rot" mean="-4"/>
  <em:initial joint="g1_rot" velocity="-100"/>
  <em:initial joint="g2_rot" velocity="50"/>
  <em:initial joint="g2_pendulum1_pivot" position="0.1"/>
</robot>
""")
    return tree.write("absorbed.urdf", text)


def pinocchio_terms(kin, q, v):
    """M, C v and the gravity force (added to Q) of the whole model, Pinocchio's."""
    return kin.mass_matrix(q), kin.velocity_force(q, v), kin.gravity_force(q)


def block_terms(sys_, q, v):
    """rhs.block_terms of one state through the numpy reference (a batch of one; one
    state alone goes through the twin)."""
    from engine_model.rhs import block_terms as batch_terms
    return [(dof, M[0], b[0], g[0]) for dof, M, b, g in batch_terms(sys_, q[None], v[None])]


def test_the_absorber_block_is_found_as_one_planar_block(tree):
    import warnings
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        sys_ = build_system(load_model(absorbed_pair(tree)))
    assert not sys_.constant_mass
    blocks = sys_.mass_blocks
    assert blocks is not None and blocks.count == 1, sys_.mass_blocks_note
    names = [sys_.joint_names[i] for i in blocks.dof]
    assert names == ["g2_x", "g2_y", "g2_rot", "g2_pendulum1_pivot", "g2_pendulum2_pivot",
                     "g2_pendulum3_pivot"]
    assert blocks.parent.tolist() == [-1, 0, 1, 2, 2, 2]


def quiet_system(path):
    import warnings
    with warnings.catch_warnings():       # gears in one mesh only: said, and fine here
        warnings.simplefilter("ignore")
        return build_system(load_model(path))


def random_states(sys_, rng, count=20):
    rot = sys_.joint_rotational
    for _ in range(count):
        q = np.where(rot, rng.uniform(-np.pi, np.pi, sys_.nv), rng.uniform(-1e-3, 1e-3, sys_.nv))
        v = np.where(rot, rng.uniform(-300, 300, sys_.nv), rng.uniform(-1, 1, sys_.nv))
        yield q, v


def test_the_block_is_pinocchios_mass_matrix_velocity_and_gravity_terms(tree):
    """At random configurations and velocities: M_b, b, g equal crba, nonLinearEffects -
    gravity and the generalized gravity within 128 eps of each term's scale (module
    docstring), and everything outside the block is the constant M of the system."""
    from engine_model.kinematics import Kinematics
    sys_ = quiet_system(absorbed_pair(tree))
    kin = Kinematics.from_system(sys_)
    rng = np.random.default_rng(7)
    for q, v in random_states(sys_, rng):
        M, Cv, g = pinocchio_terms(kin, q, v)
        rest = np.ones(sys_.nv, bool)
        for dof, Mb, b, gb in block_terms(sys_, q, v):
            rest[dof] = False
            scale = np.abs(M[np.ix_(dof, dof)]).max()
            np.testing.assert_allclose(Mb, M[np.ix_(dof, dof)], rtol=0, atol=128 * EPS * scale)
            assert np.all(M[np.ix_(dof, rest)] == 0.0)
            # b: sum of m |col| |a_c| terms: its scale is max|M| |v|^2 over lengths, bounded
            # by the largest term of Pinocchio's own C v: compare against that magnitude
            b_scale = scale * np.abs(v[dof]).max() ** 2
            np.testing.assert_allclose(b, Cv[dof], rtol=0, atol=128 * EPS * b_scale)
            g_scale = np.sqrt(scale * np.abs(M).max()) * 9.81 + 9.81 * sys_.mass_blocks.mass.sum()
            np.testing.assert_allclose(gb, g[dof], rtol=0, atol=128 * EPS * g_scale)
        np.testing.assert_array_equal(M[np.ix_(rest, rest)], sys_.mass_matrix[np.ix_(rest, rest)])
        # outside: no velocity terms; Pinocchio's C v there is its round-off (spatial
        # products of size max|M| |v|^2 and g, as above)
        outside = np.abs(M).max() * np.abs(v).max() ** 2 + np.abs(g).max()
        assert np.abs(Cv[rest]).max() <= 1e3 * EPS * outside


def twin_terms(blocks, i, q, v):
    s = blocks.block(i)
    n = s.stop - s.start
    M, b, g = np.empty(n * n), np.empty(n), np.empty(n)
    planar_block_jit(n, np.ascontiguousarray(blocks.parent[s]),
                     np.ascontiguousarray(blocks.twist[s]).reshape(-1),
                     np.ascontiguousarray(blocks.mass[s]),
                     np.ascontiguousarray(blocks.com[s]).reshape(-1),
                     np.ascontiguousarray(blocks.inertia[s]), blocks.gravity[i, 0],
                     blocks.gravity[i, 1], q, v, M, b, g, np.empty(12 * n))
    return M.reshape(n, n), b, g


def test_the_compiled_twin_is_the_reference(tree):
    """planar_block_jit and block_solve_jit against their numpy forms at random states,
    with some joints driven (module docstring: 8 ulp of each row's largest entry)."""
    sys_ = quiet_system(absorbed_pair(tree))
    blocks = sys_.mass_blocks
    rng = np.random.default_rng(8)
    for q, v in random_states(sys_, rng):
        for i, (dof, M, b, g) in enumerate(block_terms(sys_, q, v)):
            Mj, bj, gj = twin_terms(blocks, i, q[dof], v[dof])
            for ref, got in ((M, Mj), (b, bj), (g, gj)):
                size = np.abs(ref).max(axis=-1, keepdims=True)
                assert np.all(np.abs(got - ref) <= 8 * EPS * size)
            n = len(dof)
            free = rng.random(n) < 0.7
            free[n - 1] = True
            r = rng.normal(0, 1, n)
            a = block_solve(M, r, free)
            aj = r.copy()
            block_solve_jit(n, np.ascontiguousarray(M).reshape(-1), aj, free, np.empty(n * n))
            # two solutions of M_ff a = r': within kappa(M_ff) eps of each other (x 10)
            kappa = np.linalg.cond(M[np.ix_(free, free)])
            np.testing.assert_allclose(aj, a, rtol=0, atol=10 * kappa * EPS * np.abs(a).max())
            np.testing.assert_array_equal(aj[~free], r[~free])


def pinocchio_derivative(sys_, state, t, x):
    """f(t, x) with the whole model's M(q), C v and gravity from Pinocchio: the
    configuration-dependent right-hand side the blocks replace, written out here."""
    from engine_model.kinematics import Kinematics
    from engine_model.rhs import RightHandSide, drive_motion
    kin = Kinematics.from_system(sys_)
    rhs = RightHandSide(sys_, state)
    k, _, Q, p_load, p_diss = rhs.forces(t, x)
    M = kin.mass_matrix(k.q)
    Q = Q - sys_.gravity_force + kin.gravity_force(k.q) - kin.velocity_force(k.q, k.v)
    nv, p, f = sys_.nv, sys_.drive_dof, sys_.free_dof
    a = np.zeros(nv)
    if len(p):
        a[p] = drive_motion(sys_, k.q)[1]
    a[f] = np.linalg.solve(M[np.ix_(f, f)], Q[f] - M[np.ix_(f, p)] @ a[p])
    tau = a @ M[:, p] - Q[p]
    dx = np.r_[k.v - sys_.omega_nominal, a, p_load + tau @ k.v[p], p_diss]
    dx[nv + p] = 0.0
    return dx, M


def scaled_condition(M):
    """kappa of D^-1/2 M D^-1/2 (D = diag M): the condition that bounds relative errors of
    accelerations of joints of different units (kg and kg m^2 rows)."""
    d = 1 / np.sqrt(np.diag(M))
    return np.linalg.cond(d[:, None] * M * d[None, :])


@pytest.mark.parametrize("drive", [None, "g1_rot", "g2_rot"])
def test_compiled_and_scipy_right_hand_sides_are_pinocchios(tree, drive):
    """At random states: the batch path and the compiled rhs with the planar blocks against
    f from Pinocchio's whole-model M(q), free, with a drive outside the block (g1) and
    in it (g2: its prescribed acceleration enters the block's solve through M_b[f, p]
    and its torque is M_b[p, :] a - Q_p). Margins: the accelerations solve M a = Q; the two M and b differ by <= 128 eps
    (above), so a differs by kappa 128 eps relative to the largest entry, with kappa the
    diagonally scaled condition of M(q) (about 1.3 here), the work rates likewise
    (measured: 19 eps batch against Pinocchio, 3 eps compiled against batch)."""
    from engine_model.compiled import kernels
    from engine_model.compiled.pack import pack
    from engine_model.rhs import RightHandSide
    sys_ = quiet_system(absorbed_pair(tree, damping=0.05, drive=drive))
    F, I = pack(sys_)
    w = kernels.work_array(I)
    rng = np.random.default_rng(9)
    x0 = sys_.initial_state()
    scale = np.r_[np.full(sys_.nv, 1e-4), np.full(sys_.nv, 0.5), 1.0, 1.0]
    scale[sys_.mass_blocks.dof[3:]] = 0.3          # the swings: any angle
    for _ in range(12):
        state = rng.integers(-1, 2, sys_.nmesh).astype(np.int8)
        x = x0 + rng.normal(size=sys_.nstate) * scale
        t = float(rng.uniform(0, 0.05))
        expected, M = pinocchio_derivative(sys_, state, t, x)
        margin = 128 * scaled_condition(M) * EPS * np.abs(expected).max()
        batch = RightHandSide(sys_, state).batch(t, x)
        np.testing.assert_allclose(batch, expected, rtol=0, atol=margin)
        got = np.zeros_like(x)
        assert kernels.rhs(F, I, state, t, x, got, w) == -1
        np.testing.assert_allclose(got, batch, rtol=0, atol=margin)


# --- runs: compiled against scipy, energy ---------------------------------------------------
RTOL = 1e-8
SPREAD = 30          # tests/test_compiled.py's module docstring: the scatter of global errors


def state_error(a, b) -> float:
    size = np.maximum(np.abs(a.x).max(axis=0), 1e-6)
    return float(np.max(np.abs(a.x[-1] - b.x[-1]) / size))


@pytest.mark.parametrize("drive", [None, "g1_rot", "g2_rot"])
def test_compiled_absorber_runs_are_the_scipy_runs(tree, drive):
    """tests/test_compiled.py's margins: the scipy path at rtol/10 as reference, the same
    contact changes (mesh, from, to) on both paths, event times and the final state of the
    compiled run within SPREAD times the scipy run's own error (or SPREAD rtol)."""
    from engine_model.compiled import integrate_compiled
    from engine_model.integrate import SolverSettings, integrate
    sys_ = quiet_system(absorbed_pair(tree, damping=0.05, drive=drive))
    a = integrate(sys_, 0.0, 0.02, SolverSettings(rtol=RTOL))
    b = integrate_compiled(sys_, 0.0, 0.02, SolverSettings(rtol=RTOL))
    ref = integrate(sys_, 0.0, 0.02, SolverSettings(rtol=RTOL / 10))
    assert b.stats["backend"] == "compiled"
    assert a.status == b.status == ref.status == 0
    assert a.stats["contact_changes"] > 0
    for run in (b, ref):
        np.testing.assert_array_equal(run.event_mesh, a.event_mesh)
        np.testing.assert_array_equal(run.event_from, a.event_from)
        np.testing.assert_array_equal(run.event_to, a.event_to)
    dt_a = np.abs(a.event_t - ref.event_t).max()
    dt_b = np.abs(b.event_t - ref.event_t).max()
    assert dt_b <= SPREAD * max(dt_a, RTOL * 0.02), (dt_b, dt_a)
    e_a, e_b = state_error(a, ref), state_error(b, ref)
    assert e_b <= SPREAD * max(e_a, RTOL), (e_b, e_a)


@pytest.mark.parametrize("drive", [None, "g1_rot", "g2_rot"])
def test_undamped_absorber_balances_energy_on_the_compiled_path(tree, drive):
    """No damper anywhere (mesh, bearings, swings) and no gravity: kinetic + potential energy
    changes by the loads' and the drive's work, to 1e-6 of the work (issue 17), with the
    teeth separating and meeting again (the contact changes exercise every state)."""
    from engine_model.simulate import simulate
    from engine_model.loader import load_model
    import warnings
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        model = load_model(absorbed_pair(tree, drive=drive, gravity="0 0 0"))
    run = simulate(model, t_end=0.05, rtol=1e-10, backend="compiled")
    assert run.stats.backend == "compiled"
    scale = max(np.abs(run.work_in).max(), np.abs(run.kinetic_energy - run.kinetic_energy[0]).max())
    assert scale > 0 and run.dissipated[-1] == 0.0
    assert len(run.event_t) > 0
    assert np.abs(run.energy_balance_error()).max() <= 1e-6 * scale


def test_a_varying_block_that_is_not_planar_stays_on_scipy_and_says_why(tree):
    """A pendulum body whose pivot axis is tilted out of the gear plane: the block is
    refused in one line naming the joint, the compiled backend hands the run to scipy and says so."""
    from engine_model.compiled import integrate_compiled
    from engine_model.integrate import SolverSettings
    path = absorbed_pair(tree)
    text = path.read_text()
    old = ('<joint name="g2_pendulum2_pivot" type="revolute"><parent link="g2"/><child '
           'link="g2_pendulum2"/>')
    assert old in text
    start = text.index(old)
    end = text.index("</joint>", start)
    tilted = text[start:end].replace('<axis xyz="0 0 1"/>', '<axis xyz="0 0.6 0.8"/>')
    # without the <em:absorber> element, which would refuse the tilted pivot itself
    path.write_text(re.sub(r"<em:absorber[^>]*/>", "", text[:start] + tilted + text[end:]))
    sys_ = quiet_system(path)
    assert sys_.mass_blocks is None
    assert sys_.mass_blocks_note == ("joint 'g2_pendulum2_pivot': its axis is not normal to "
                                     "the plane of the rotations of its varying mass block "
                                     "(not planar)")
    run = integrate_compiled(sys_, 0.0, 1e-4, SolverSettings())
    assert run.stats["backend"].endswith(f": {sys_.mass_blocks_note})")
