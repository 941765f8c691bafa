"""Synthetic chains of n gears for the scaling benchmark (tools/bench.py case d): the
URDF of a chain in two families (rattling, and loaded at its static equilibrium so that the
teeth stay in contact), one size's numbers, and the exponents of cost against size."""
from __future__ import annotations

import shutil
import time
from pathlib import Path

import numpy as np

GEARS = [dict(m=0.75, I=0.0009, r=0.05181, teeth=30), dict(m=3.5, I=0.022, r=0.10362, teeth=60)]
CHAIN_SPEED = 94.248          # rad/s of gear 0 (900 rpm)
# the loaded family: a constant resisting torque on gear 0 plus the T1 table scaled down,
# so that the mean mesh force (LOADED_TORQUE / r0 = 386 N) stays far above its fluctuation
LOADED_TORQUE = 20.0          # N m
LOADED_T1_SCALE = 0.1


def t1_window_mean(t_sim: float, t1_csv: Path) -> float:
    """Mean of the T1 table (``t1_csv``, the project's torques/generic_t1.csv) over the
    angles gear 0 turns through in t_sim at CHAIN_SPEED (N m): what the driving torque
    balances in the loaded family, so the speeds do not drift over the run (the table's mean
    over a whole turn is 13.39 N m; over the first 270 deg, 14.48 N m)."""
    data = np.loadtxt(t1_csv, delimiter=",", skiprows=1)
    angle = np.linspace(0.0, np.degrees(CHAIN_SPEED * t_sim), 20001)
    return float(np.interp(np.mod(angle, 360.0), data[:, 0], data[:, 1]).mean())


def chain_urdf(n: int, loaded: bool = False, t1_mean: float = 13.3175,
               positions: dict | None = None) -> str:
    """A 1-D chain of n gears like the idler model: alternating radii, each on a bearing
    along the line of action, 150 um backlash.

    loaded=False (the rattling family): the T1 table resisting gear 0 and a constant torque
    of 13.3175 N m x r_last / r0 x 1.006 driving the last gear in its own sense of rotation
    (0.6 % above the mean load, as in the idler). (Until 2026-12 the sign was always +, so
    that for an even n the torque braked the last gear, which turns backwards.)

    loaded=True: gear 0 resisted by LOADED_TORQUE plus LOADED_T1_SCALE x T1, the last gear
    driven in its own sense of rotation by the same pitch-line force ((LOADED_TORQUE +
    LOADED_T1_SCALE x t1_mean) x r_last / r0), so every mesh carries the same mean force and
    the speeds stay steady; ``positions`` (joint -> rad or m) start it at its static
    equilibrium, each mesh on its loaded flank and each bearing deflected."""
    ns = 'xmlns:em="urn:engine-model:gear-train:1"'
    name = f"chain_{n}_loaded" if loaded else f"chain_{n}"
    parts = [f'<?xml version="1.0"?>\n<robot name="{name}" {ns}>\n  <link name="world"/>']
    x, pitch_speed = 0.0, CHAIN_SPEED * GEARS[0]["r"]
    for i in range(n):
        g = GEARS[i % 2]
        if i:
            x += GEARS[(i - 1) % 2]["r"] + g["r"]
        parts.append(f"""  <link name="g{i}_carrier"/>
  <link name="g{i}"><inertial><mass value="{g['m']}"/>
    <inertia ixx="{g['I'] / 2}" iyy="{g['I'] / 2}" izz="{g['I']}"
             ixy="0" ixz="0" iyz="0"/></inertial>
    <em:gear teeth="{g['teeth']}" base_radius="{g['r']}"/></link>
  <joint name="g{i}_y" type="prismatic"><parent link="world"/><child link="g{i}_carrier"/>
    <origin xyz="{x:.6f} 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-0.01" upper="0.01" effort="1e9" velocity="1e3"/>
    <em:bearing stiffness="5e6" damping="500"/></joint>
  <joint name="g{i}_rot" type="continuous"><parent link="g{i}_carrier"/><child link="g{i}"/>
    <axis xyz="0 0 1"/></joint>""")
    for i in range(n - 1):
        parts.append(f'  <em:mesh name="m{i}" gear_a="g{i}" gear_b="g{i + 1}" '
                     f'stiffness="124091320" damping="1485" backlash="150e-6" '
                     f'line_of_action="0 1 0"/>')
    r_last = GEARS[(n - 1) % 2]["r"]
    if loaded:
        parts.append(f'  <em:load name="T1" joint="g0_rot" file="../torques/generic_t1.csv" '
                     f'scale="{-LOADED_T1_SCALE:g}"/>')
        parts.append(f'  <em:load name="T0" joint="g0_rot" torque="{-LOADED_TORQUE:g}"/>')
        drive = (-1) ** (n - 1) * (LOADED_TORQUE + LOADED_T1_SCALE * t1_mean) \
            * r_last / GEARS[0]["r"]
        parts.append(f'  <em:load name="Tn" joint="g{n - 1}_rot" torque="{drive:.9g}"/>')
    else:
        parts.append('  <em:load name="T1" joint="g0_rot" file="../torques/generic_t1.csv" '
                     'scale="-1"/>')
        drive = (-1) ** (n - 1) * 13.3175 * r_last / GEARS[0]["r"] * 1.006
        parts.append(f'  <em:load name="Tn" joint="g{n - 1}_rot" torque="{drive:.6g}"/>')
    positions = positions or {}
    for i in range(n):
        speed = (-1) ** i * pitch_speed / GEARS[i % 2]["r"]
        at = (f' position="{positions[f"g{i}_rot"]:.12g}"' if f"g{i}_rot" in positions else "")
        parts.append(f'  <em:initial joint="g{i}_rot" velocity="{speed:.6g}"{at}/>')
        if f"g{i}_y" in positions:
            parts.append(f'  <em:initial joint="g{i}_y" position="{positions[f"g{i}_y"]:.12g}"/>')
    return "\n".join(parts) + "\n</robot>\n"


def model_tree(tmp: Path, t1_csv: Path) -> Path:
    """A model folder tree in ``tmp`` (its urdf/ folder returned) with the T1 table the
    chains read (``t1_csv`` copied to torques/generic_t1.csv)."""
    (tmp / "urdf").mkdir()
    (tmp / "torques").mkdir()
    (tmp / ".engine-model-root").touch()
    shutil.copy(t1_csv, tmp / "torques" / "generic_t1.csv")
    return tmp / "urdf"


def chain_equilibrium(model, t1_mean: float) -> dict:
    """The loaded chain's static equilibrium under its mean loads (joint -> position, rad
    or m): the linear balance K phi = Q with every mesh on the flank its force presses
    (K = G^T k G + the bearings; least squares, since the chain's rigid rotation is free),
    the flanks corrected until the forces agree with them. Written here, not taken from the
    package, so that the benchmark's model does not move when the package does."""
    from ..system import build_system
    sys_ = build_system(model)
    G, k, b = sys_.mesh_jacobian, sys_.mesh_stiffness, sys_.mesh_half_backlash
    c = sys_.mesh_constant + G @ sys_.q0
    Q = np.zeros(sys_.nv)
    for name, dof, kind, torque, scale in zip(sys_.load_names, sys_.load_dof, sys_.load_kind,
                                              sys_.load_torque, sys_.load_scale):
        Q[dof] += scale * (t1_mean if kind == 1 else torque)     # the table at its mean
    Ks = np.zeros((sys_.nv, sys_.nv))
    Ks[sys_.spring_dof, sys_.spring_dof] = sys_.spring_stiffness
    Q[sys_.spring_dof] -= sys_.spring_preload + sys_.spring_stiffness * sys_.q0[sys_.spring_dof]
    K = G.T @ (k[:, None] * G) + Ks
    s = np.ones(len(k))
    for _ in range(20):
        phi = np.linalg.lstsq(K, Q - G.T @ (k * (c - s * b)), rcond=None)[0]
        F = k * (G @ phi + c - s * b)
        if np.all(F * s > 0):
            break
        s = np.where(F * s > 0, s, -s)
    else:
        raise RuntimeError("chain_equilibrium: no flank assignment balances the loads")
    return {name: float(sys_.q0[i] + phi[i]) for i, name in enumerate(sys_.joint_names)}


CHAIN_FAMILIES = {
    "rattling": "R, rattling: T1 resisting gear 0, 13.3 N m x r_last/r0 x 1.006 driving the "
                "last gear; its meshes rattle, the more of them the longer the chain",
    "loaded": f"L, loaded: the same chain, gear 0 resisted by {LOADED_TORQUE:g} N m + "
              f"{LOADED_T1_SCALE:g} x T1, the last gear driven by the balancing pitch-line "
              f"force; started at its static equilibrium, the teeth stay in contact",
}


def chain_model(folder: Path, n: int, family: str, t_sim: float):
    """The chain of ``n`` gears of ``family`` (CHAIN_FAMILIES), written into ``folder`` (the
    urdf/ folder of model_tree) and loaded."""
    from ..loader import load_model
    path = folder / f"chain_{n}_{family}.urdf"
    if family == "rattling":
        path.write_text(chain_urdf(n))
        return load_model(path)
    t1_mean = t1_window_mean(t_sim, folder.parent / "torques" / "generic_t1.csv")
    path.write_text(chain_urdf(n, loaded=True, t1_mean=t1_mean))
    positions = chain_equilibrium(load_model(path), t1_mean)
    path.write_text(chain_urdf(n, loaded=True, t1_mean=t1_mean, positions=positions))
    return load_model(path)


def chain_row(model, n: int, t_sim: float, backend: str, repeat: int, f_max: float,
              budget: float) -> dict:
    """One size's numbers: the integrator's best time of at least ``repeat`` runs, and more
    while they take less than ``budget`` s in all (at most 10 x repeat), so that the short
    runs of the small chains are not one scheduler slice's noise on a shared machine."""
    from ..simulate import simulate
    run, kernel, spent, count = None, np.inf, 0.0, 0
    while count < max(1, repeat) or (spent < budget and count < 10 * max(1, repeat)):
        t0 = time.perf_counter()
        r = simulate(model, t_sim, backend=backend)
        spent, count = spent + time.perf_counter() - t0, count + 1
        if r.stats["wall_time"] < kernel:
            run, kernel = r, r.stats["wall_time"]
    steps = run.stats["nsteps"]
    ends = [run.v("g0_rot"), run.v(f"g{n - 1}_rot")]
    F = np.abs(run.forces)
    return dict(cost_per_s=kernel / t_sim, steps_per_s=steps / t_sim,
                changes_per_s=run.stats["contact_changes"] / t_sim,
                us_per_step=kernel / steps * 1e6, us_per_step_per_gear=kernel / steps / n * 1e6,
                evals_per_step=run.stats["nfev"] / steps,
                steps_per_period=steps / t_sim / f_max,
                speed_end=float(ends[0][-1] / ends[0][0] - 1),
                speed_deviation=float(max(np.max(np.abs(v / v[0] - 1)) for v in ends)),
                min_force_ratio=float(F.min() / F.mean()))


def chain_exponents(by_n: dict) -> dict:
    """d log(metric) / d log(gears) between consecutive sizes and first -> last (None where
    a metric is 0, e.g. no contact changes)."""
    ns = sorted(by_n)
    pairs = list(zip(ns, ns[1:])) + ([(ns[0], ns[-1])] if len(ns) > 2 else [])
    out = {}
    for key in ("cost_per_s", "steps_per_s", "us_per_step", "changes_per_s"):
        out[key] = {}
        for a, b in pairs:
            ya, yb = by_n[a][key], by_n[b][key]
            out[key][f"{a}->{b}"] = (float(np.log(yb / ya) / np.log(b / a))
                                     if ya > 0 and yb > 0 else None)
    return out


def chain_verdict(exps: dict, key: str = "cost_per_s") -> str:
    """'linear within X' (X: how far the first -> last exponent is from 1) when neither that
    exponent exceeds 1.15 nor any between consecutive sizes 1.3; else 'superlinear', with
    the factor that grows where it is worst: the steps per simulated second (and the contact
    changes they follow) or the cost of one step."""
    spans = list(exps[key])
    overall, worst_span = exps[key][spans[-1]], max(exps[key], key=exps[key].get)
    worst = exps[key][worst_span]
    what = f"exponent {overall:.2f} over {spans[-1]}, {worst:.2f} at most ({worst_span})"

    def factors(span):
        steps, per_step = exps["steps_per_s"][span], exps["us_per_step"][span]
        changes = exps["changes_per_s"][span]
        why = []
        if key == "cost_per_s" and steps > 0.1:
            why.append(f"the steps per simulated second grow as gears^{steps:.2f}"
                       + (f", following the contact changes per second (gears^{changes:.2f})"
                          if changes is not None else ""))
        if per_step > 1.1:
            why.append(f"the cost of one step grows as gears^{per_step:.2f} (no more steps: "
                       f"timing noise or cache effects)")
        return "; ".join(why) or f"the cost of one step grows as gears^{per_step:.2f}"

    if overall <= 1.15 and worst <= 1.3:
        if overall < 0.85:
            return (f"at most linear (sublinear: {what}): the cost per step grows as "
                    f"gears^{exps['us_per_step'][spans[-1]]:.2f}, a fixed cost per step "
                    f"dominating at these sizes"
                    + ("" if key != "cost_per_s"
                       else f"; the steps/s as gears^{exps['steps_per_s'][spans[-1]]:.2f}"))
        return f"linear within {abs(overall - 1):.2f} ({what})"
    span = spans[-1] if overall > 1.15 else worst_span
    return f"superlinear ({what}): because over {span} " + factors(span)
