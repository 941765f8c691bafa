"""Speed of models with a centrifugal pendulum absorber, in units of P (the thesis-method
peer's wall time for the 6-DoF idler, 0.2 s, generic T1 load, RK45 rtol 1e-9), all measured
in one run (docs/countermeasures.md). An absorber makes the mass matrix depend on the
configuration, in the planar block of the gear that carries it only: the compiled loop solves
that block per right-hand side (engine_model/mass_blocks.py, physics/planar_block.py), the
scipy path evaluates it for one state at a time. Each row prints the backend that ran
(run.stats["backend"]).

    python tools/bench_absorber.py [--duration 0.02]
"""
from __future__ import annotations

import argparse
import math
import sys
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
PEER_DIR = ROOT.parent / "shared" / "baseline"
sys.path.insert(0, str(ROOT))

import engine_model as em                                     # noqa: E402
from engine_model.spec import build_urdf                      # noqa: E402

# tuned 2.5 % above the valvetrain's 4th order of the cam (R / L = 4.1^2)
ABSORBER = 'absorber = { count = 4, mass = 0.15, pivot_radius = 0.064, length = 0.0038072576 }'


def timed(fn, *args, **kwargs):
    start = time.perf_counter()
    out = fn(*args, **kwargs)
    return time.perf_counter() - start, out


def peer_wall() -> float:
    sys.path.insert(0, str(PEER_DIR))
    import thesis_method as peer
    data = np.loadtxt(ROOT / "torques" / "generic_t1.csv", delimiter=",", skiprows=1)
    gears, meshes, torques = peer.idler_6dof(peer.periodic_table(data[:, 0], data[:, 1]))
    wall, _ = timed(peer.simulate_chain, gears, meshes, torques, 0.2)
    return wall


def medium_duty(folder: Path, absorber: bool):
    text = (ROOT / "urdf" / "medium_duty_i4.toml").read_text()
    if absorber:
        text = text.replace("added_inertia = 0.012        # camshaft, 4 cylinders x 2 lobes",
                            "added_inertia = 0.012\n" + ABSORBER, 1)
    spec = folder / f"md_{'absorber' if absorber else 'plain'}.toml"
    spec.write_text(text)
    out = spec.with_suffix(".urdf")
    out.write_text(build_urdf(spec, out))
    return em.load_model(out)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=0.02, help="simulated s per run")
    args = parser.parse_args()
    P = peer_wall()
    print(f"P (peer, 6-DoF idler, 0.2 s): {P:.2f} s")
    with tempfile.TemporaryDirectory() as tmp, warnings.catch_warnings():
        warnings.simplefilter("ignore")
        folder = Path(tmp)
        plain, damped = medium_duty(folder, False), medium_duty(folder, True)
        em.simulate(plain, 1e-4, backend="compiled")             # compile outside the clock
        em.simulate(damped, 1e-4, backend="compiled")            # its block kernels too
        rows = [("medium-duty i4", plain, "compiled"), ("medium-duty i4", plain, "scipy"),
                ("medium-duty i4 + cam absorber", damped, "compiled"),
                ("medium-duty i4 + cam absorber", damped, "scipy")]
        for label, model, backend in rows:
            wall, run = timed(em.simulate, model, args.duration, backend=backend)
            nfev = run.stats.get("nfev", 0)
            label = f"{label}, {run.stats['backend']}"
            print(f"{label:<48} {args.duration:g} s simulated: {wall:7.2f} s = {wall / P:6.3f} P"
                  f" ({wall / args.duration * (4 * math.pi / abs(model.drives[0].speed)) / P:.2f}"
                  f" P per engine cycle), {nfev} rhs, {1e6 * wall / max(nfev, 1):.0f} us/rhs,"
                  f" {run.stats.get('contact_changes', 0)} contact changes")


if __name__ == "__main__":
    main()
