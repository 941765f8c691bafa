"""Print the reference engine's FIP model per speed: rail pressure, delivery per stroke and
the drive torque's minimum, maximum and mean.

Run: python tools/fip_pump.py   (the model: engine_model/reference_engine/fip_pump.py)
"""
from __future__ import annotations

import numpy as np

from engine_model.reference_engine.spec import PUMP, SPEEDS
from engine_model.reference_engine.tables import fip_delivery, fip_table


def main() -> None:
    print("rpm  rail(bar)  delivery(mm3/stroke)  T_min  T_max  T_mean (N m)")
    for rpm in SPEEDS:
        angle, T = fip_table(rpm)
        print(f"{rpm:5.0f} {PUMP.rail(rpm) / 1e5:8.0f} {fip_delivery(rpm) * 1e9:14.1f} "
              f"{T.min():12.1f} {T.max():6.1f} {np.trapezoid(T, angle) / 90:7.2f}")


if __name__ == "__main__":
    main()
