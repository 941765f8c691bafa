"""A small crank-train model: the crank speed fluctuation of an inline-six at full load.

What it is for: the timing gear train (urdf/timing_train_i6.urdf) is driven by a prescribed
crank speed, mean speed plus a fluctuation table vs crank angle per engine speed
(torques/crank_speed_<rpm>.csv). The thesis took that fluctuation from a separate crank-train
model (AVL EXCITE Designer, measured cylinder pressure); this module is our own, much smaller
one. ``spec.ENGINE`` holds the numbers; ``tables.crank_table`` turns them into the tables.

Model (docs/timing-train.md, section "Crank speed fluctuation"):

* Cylinder pressure p(phi), phi = crank angle after the cylinder's firing TDC, from a
  single-zone closed cycle between intake closing (IVC) and exhaust opening (EVO):
      dp/dphi = (gamma - 1)/V dQ/dphi - gamma p/V dV/dphi
  with a Wiebe heat release Q(phi) = Q_tot (1 - exp(-a ((phi - phi_soc)/dphi)^(m+1))),
  one constant gamma that stands in for the heat losses, p(IVC) = boost pressure. After EVO
  the pressure blows down to the exhaust back pressure (exponentially over ``blowdown_deg``);
  the exhaust stroke is at the back pressure, the intake stroke at the boost pressure (the two
  blended linearly over the valve overlap). Q_tot is found so that the cycle's indicated work
  equals (brake + friction torque) x 4 pi / cylinders (friction mean effective pressure after
  a Chen-Flynn-type law in mean piston speed).
* Slider-crank kinematics: x(phi) = r (1 - cos phi) + l (1 - sqrt(1 - lambda^2 sin^2 phi)),
  V = V_c + A_p x. Gas torque of one cylinder T = p_gauge A_p dx/dphi (virtual work).
* Reciprocating inertia: the oscillating mass m_osc of each cylinder (piston, pin, rings and
  a third of the con-rod) makes the crank train's inertia angle dependent,
      J(theta) = J_0 + sum_c m_osc (dx/dphi(theta - phi_c))^2,
  J_0 the rotating inertia (crankshaft, rotating con-rod shares, damper, flywheel, gear).
  With a constant load torque equal to the mean gas torque (the brake load plus friction), the
  energy equation of the rigid crank train,
      d/dtheta [ J(theta) omega^2 / 2 ] = T_gas(theta) - mean(T_gas),
  gives omega(theta) = sqrt(2 (E_0 + W(theta)) / J(theta)), W the integral of the torque
  surplus; E_0 is set so that the time mean speed (4 pi / integral dtheta / omega) is the
  engine speed. This includes the reciprocating inertia torque exactly
  (-J'(theta) omega^2 / 2 - J(theta) omega'), without writing it out.
* Firing order 1-5-3-6-2-4 at 120 deg intervals: cylinder c fires at crank angle
  phi_c = FIRING_ANGLE[c]; crank angle 0 is cylinder 1's firing TDC.

Left out: crankshaft torsion (the gear train sits at the flywheel end, where the rigid-body
motion dominates), torsional damper dynamics, cylinder-to-cylinder variation (so only the
orders 3, 6, 9, ... per revolution appear), friction that varies with the angle, the
driveline beyond the flywheel. ``python tools/crank_train.py`` prints a table of the
orders per speed.
"""
from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp

FIRING_ORDER = (1, 5, 3, 6, 2, 4)
# crank angle (deg) of each cylinder's firing TDC, cylinder 1 at 0
FIRING_ANGLE = {cyl: 120.0 * k for k, cyl in enumerate(FIRING_ORDER)}


@dataclass(frozen=True)
class CrankTrain:
    """The engine's data (SI; angles in crank degrees after the cylinder's firing TDC)."""
    bore: float                    # m
    stroke: float                  # m
    rod_length: float              # m, con-rod centre distance
    compression_ratio: float       # -
    oscillating_mass: float        # kg per cylinder: piston, pin, rings, 1/3 con-rod
    rotating_inertia: float        # kg m^2: crankshaft, 2/3 con-rods, damper, flywheel, gear
    gamma: float                   # -, one polytropic exponent for the closed cycle
    wiebe_a: float                 # -
    wiebe_m: float                 # -
    ivc_deg: float                 # intake closes (deg after firing TDC, e.g. -150)
    evo_deg: float                 # exhaust opens (deg after firing TDC)
    blowdown_deg: float            # blowdown decay constant after EVO (crank deg)
    overlap_deg: tuple[float, float]   # exhaust -> intake pressure blend (deg, around 360)
    crankcase_pressure: float      # Pa (absolute)
    # full-load map: speed (rpm) -> value, linear between the points
    map_rpm: tuple[float, ...]
    brake_torque: tuple[float, ...]        # N m
    boost_pressure: tuple[float, ...]      # Pa absolute, in the intake manifold
    back_pressure: tuple[float, ...]       # Pa absolute, in the exhaust manifold
    soc_deg: tuple[float, ...]             # start of combustion (deg after firing TDC)
    burn_deg: tuple[float, ...]            # Wiebe duration (deg)
    # friction mean effective pressure: fmep = c0 + c1 c_m + c2 c_m^2 (Pa; c_m m/s)
    fmep_coefficients: tuple[float, float, float]

    # --- geometry ------------------------------------------------------------------------
    @property
    def crank_radius(self) -> float:
        return 0.5 * self.stroke

    @property
    def piston_area(self) -> float:
        return 0.25 * np.pi * self.bore ** 2

    @property
    def swept_volume(self) -> float:
        """One cylinder (m^3)."""
        return self.piston_area * self.stroke

    @property
    def clearance_volume(self) -> float:
        return self.swept_volume / (self.compression_ratio - 1.0)

    @property
    def displacement(self) -> float:
        return 6 * self.swept_volume

    def piston_position(self, phi_deg):
        """x (m) from TDC and dx/dphi (m/rad)."""
        phi = np.radians(phi_deg)
        r, lam = self.crank_radius, self.crank_radius / self.rod_length
        root = np.sqrt(1.0 - (lam * np.sin(phi)) ** 2)
        x = r * (1 - np.cos(phi)) + self.rod_length * (1 - root)
        dx = r * (np.sin(phi) + lam * np.sin(phi) * np.cos(phi) / root)
        return x, dx

    def volume(self, phi_deg):
        x, dx = self.piston_position(phi_deg)
        return self.clearance_volume + self.piston_area * x, self.piston_area * dx

    # --- full-load map ---------------------------------------------------------------------
    def at(self, name: str, rpm: float) -> float:
        return float(np.interp(rpm, self.map_rpm, getattr(self, name)))

    def mean_piston_speed(self, rpm: float) -> float:
        return 2 * self.stroke * rpm / 60.0

    def friction_torque(self, rpm: float) -> float:
        c0, c1, c2 = self.fmep_coefficients
        cm = self.mean_piston_speed(rpm)
        fmep = c0 + c1 * cm + c2 * cm ** 2
        return fmep * self.displacement / (4 * np.pi)

    # --- cylinder pressure ---------------------------------------------------------------
    def _closed_cycle(self, rpm: float, q_total: float, phi: np.ndarray) -> np.ndarray:
        """Pressure (Pa) on the closed part IVC..EVO at the angles ``phi`` (deg, sorted)."""
        g = self.gamma
        soc, burn = self.at("soc_deg", rpm), self.at("burn_deg", rpm)
        a, m = self.wiebe_a, self.wiebe_m

        def heat_rate(x):           # dQ/dphi per degree
            u = (x - soc) / burn
            if u <= 0.0 or u >= 3.0:
                return 0.0
            return q_total * a * (m + 1) / burn * u ** m * np.exp(-a * u ** (m + 1))

        def rhs(x, p):
            V, dV = self.volume(x)
            dV = dV * np.pi / 180.0          # per degree
            return [(g - 1) / V * heat_rate(x) - g * p[0] / V * dV]

        sol = solve_ivp(rhs, (self.ivc_deg, self.evo_deg), [self.at("boost_pressure", rpm)],
                        t_eval=phi, rtol=1e-10, atol=1e-3, max_step=0.25, method="DOP853")
        return sol.y[0]

    def cylinder_pressure(self, rpm: float, phi_deg: np.ndarray,
                          q_total: float | None = None) -> np.ndarray:
        """Absolute cylinder pressure (Pa) over one cycle, phi in deg after firing TDC
        (any values; taken modulo 720). At full load (``q_total`` None) it is interpolated
        from the cycle computed once per speed on a 0.05 deg grid."""
        if q_total is None:
            grid, p = self._full_load_cycle(rpm)
            u = self.ivc_deg + np.mod(np.asarray(phi_deg, float) - self.ivc_deg, 720.0)
            return np.interp(u, grid, p)
        return self._pressure(rpm, phi_deg, q_total)

    @functools.lru_cache(maxsize=None)
    def _full_load_cycle(self, rpm: float):
        grid = self.ivc_deg + np.arange(0.0, 720.0 + 1e-9, 0.05)
        return grid, self._pressure(rpm, grid, self.heat_release(rpm))

    def _pressure(self, rpm: float, phi_deg: np.ndarray, q_total: float) -> np.ndarray:
        phi = np.asarray(phi_deg, float)
        u = self.ivc_deg + np.mod(phi - self.ivc_deg, 720.0)
        p = np.empty_like(u)
        closed = u <= self.evo_deg
        grid = np.unique(np.concatenate([[self.ivc_deg], u[closed], [self.evo_deg]]))
        full = self._closed_cycle(rpm, q_total, grid)
        p[closed] = np.interp(u[closed], grid, full)
        p_evo = full[-1]
        back, boost = self.at("back_pressure", rpm), self.at("boost_pressure", rpm)
        open_ = ~closed
        w = u[open_]
        exhaust = back + (p_evo - back) * np.exp(-(w - self.evo_deg) / self.blowdown_deg)
        lo, hi = self.overlap_deg
        blend = np.clip((w - lo) / (hi - lo), 0.0, 1.0)
        p[open_] = (1 - blend) * exhaust + blend * boost
        return p

    def indicated_work(self, rpm: float, q_total: float) -> float:
        """Net indicated work of one cylinder per cycle (J): the integral of p dV."""
        phi = np.linspace(self.ivc_deg, self.ivc_deg + 720.0, 14401)
        p = self._pressure(rpm, phi, q_total)
        _, dV = self.volume(phi)
        return float(np.trapezoid(p * dV, np.radians(phi)))

    @functools.lru_cache(maxsize=None)
    def heat_release(self, rpm: float) -> float:
        """Q_tot (J per cylinder and cycle) for the full-load brake torque at ``rpm``."""
        target = (self.at("brake_torque", rpm) + self.friction_torque(rpm)) * 4 * np.pi / 6
        q0, q1 = 5e3, 1e4
        w0, w1 = self.indicated_work(rpm, q0), self.indicated_work(rpm, q1)
        for _ in range(30):
            q2 = q1 + (target - w1) * (q1 - q0) / (w1 - w0)
            q0, w0, q1 = q1, w1, q2
            w1 = self.indicated_work(rpm, q1)
            if abs(w1 - target) < 1e-9 * target:
                break
        return q1

    # --- the crank train -----------------------------------------------------------------
    def gas_torque(self, rpm: float, theta_deg: np.ndarray) -> np.ndarray:
        """Gas torque of all six cylinders (N m) at crank angles theta (deg)."""
        total = np.zeros_like(np.asarray(theta_deg, float))
        for phi_c in FIRING_ANGLE.values():
            phi = theta_deg - phi_c
            p = self.cylinder_pressure(rpm, phi) - self.crankcase_pressure
            total += p * self.piston_area * self.piston_position(phi)[1]
        return total

    def inertia(self, theta_deg: np.ndarray) -> np.ndarray:
        """J(theta) = J_0 + sum of m_osc (dx/dphi)^2  (kg m^2)."""
        J = np.full_like(np.asarray(theta_deg, float), self.rotating_inertia)
        for phi_c in FIRING_ANGLE.values():
            J += self.oscillating_mass * self.piston_position(theta_deg - phi_c)[1] ** 2
        return J

    def speed(self, rpm: float, theta_deg: np.ndarray | None = None):
        """Crank speed omega(theta) (rad/s) over one cycle at the grid ``theta_deg``
        (default 0..720 in 0.25 deg); returns (theta_deg, omega). The time mean is
        rpm * 2 pi / 60."""
        theta = np.arange(0.0, 720.0 + 1e-9, 0.25) if theta_deg is None else theta_deg
        fine = np.arange(0.0, 720.0 + 1e-9, 0.05)
        T = self.gas_torque(rpm, fine)
        surplus = T - np.trapezoid(T, fine) / 720.0
        W = np.concatenate([[0.0], np.cumsum(0.5 * (surplus[1:] + surplus[:-1])
                                             * np.radians(np.diff(fine)))])
        J = self.inertia(fine)
        target = rpm * 2 * np.pi / 60

        def mean_speed(E0):
            omega = np.sqrt(2 * (E0 + W) / J)
            return 4 * np.pi / np.trapezoid(1.0 / omega, np.radians(fine))

        E0 = 0.5 * J.mean() * target ** 2
        for _ in range(50):                    # Newton-like: mean speed ~ sqrt(E0)
            ratio = target / mean_speed(E0)
            E0 *= ratio ** 2
            if abs(ratio - 1.0) < 1e-14:
                break
        omega = np.sqrt(2 * (E0 + W) / J)
        return theta, np.interp(theta, fine, omega)


def orders(theta_deg: np.ndarray, values: np.ndarray, count: int = 12) -> np.ndarray:
    """Amplitudes of the orders 0.5, 1, ..., count/2 per crank revolution of a table over one
    cycle (0..720 deg, last row = first)."""
    y = values[:-1]
    c = np.fft.rfft(y) / len(y)
    amp = 2 * np.abs(c)
    return amp[1:count + 1]
