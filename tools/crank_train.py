"""Print the reference engine's crank-train model per speed: peak cylinder pressure, brake
and friction torque, the crank speed fluctuation and its main orders.

Run: python tools/crank_train.py   (the model: engine_model/reference_engine/crank_train.py)
"""
from __future__ import annotations

import numpy as np

from engine_model.reference_engine.crank_train import orders
from engine_model.reference_engine.spec import ENGINE, SPEEDS


def main() -> None:
    print("rpm   p_max(bar)  T_brake  T_fric  dOmega_pp(rad/s)  order amplitudes (rad/s): "
          "1.5  3  4.5  6  9")
    for rpm in SPEEDS:
        theta, omega = ENGINE.speed(rpm)
        phi = np.linspace(-30, 60, 901)
        p = ENGINE.cylinder_pressure(rpm, phi)
        amp = orders(theta, omega, 18)
        print(f"{rpm:5.0f} {p.max() / 1e5:9.1f} {ENGINE.at('brake_torque', rpm):8.0f} "
              f"{ENGINE.friction_torque(rpm):7.0f} {omega.max() - omega.min():12.3f}      "
              + "  ".join(f"{amp[i]:.3f}" for i in (2, 5, 8, 11, 17)))


if __name__ == "__main__":
    main()
