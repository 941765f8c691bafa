"""A small common-rail pump model: the FIP's drive torque vs its gear's angle, per speed.

What it is for: the fuel injection pump (FIP) loads its gear with a strongly fluctuating
torque (thesis Fig. 4.6: peaks near 200 N m, dips to -20..-40 N m, repeating every 90 deg
of the pump). The thesis had the supplier's measured curves; we make our own from this
model and write torques/fip_<rpm>.csv (``spec.PUMP`` holds the numbers,
``tables.fip_table`` the table).

The pump (docs/timing-train.md, section "FIP torque"): two radial plungers 90 deg apart on
a two-lobe cam, so each plunger makes two strokes per pump revolution and the pump four,
one every 90 deg. Plunger lift over its stroke (phi = pump angle from that plunger's bottom
dead centre): h(phi) = H (1 - cos 2 phi) / 2 (a harmonic two-lobe cam).

Per stroke, for the rail pressure p_r and the delivery per stroke Q (both from the
full-load map):
1. Inlet metering: the chamber (dead volume V_0 plus the plunger's displacement) is filled
   with V_0 + V_fill of fuel at the feed pressure, V_fill chosen so that the stroke delivers
   Q at rail pressure (below). Until the plunger has closed the unfilled space the chamber
   pressure stays at the feed pressure.
2. Compression: the liquid then compresses with a bulk modulus that grows with pressure,
   K(p) = K_0 + kappa p (Tait-like), i.e. (K_0 + kappa p) V^kappa = const, until p = p_r.
3. Delivery at p_r until the top dead centre (pressure losses of the outlet valve left out).
4. Decompression: the dead volume V_0 re-expands from p_r along the same law while the
   plunger descends, pushing the plunger (and so the cam) forward: the negative torque.
5. Suction at the feed pressure.
The torque on the pump shaft from one plunger is
    T = [(p - p_case) A + F_spring(h) + m_t h'' omega^2] h'(phi)
(virtual work; h' = dh/dphi, F_spring = preload + rate h of the roller-tappet spring, m_t the
oscillating tappet, roller and plunger), plus a constant drag torque of bearings and seals.
The sum over the two plungers repeats every 90 deg. The curve is smoothed by a Gaussian of
``smoothing_deg`` (the outlet and inlet valves open over a degree or so, not at once).

Left out: valve dynamics and throttling losses, cavitation, fuel temperature, leakage past
the plungers, the metering unit's own dynamics, cam-roller friction.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Pump:
    """The pump's data (SI; angles in pump degrees)."""
    plunger_diameter: float        # m
    stroke: float                  # m, H
    dead_volume: float             # m^3, V_0 (chamber at TDC incl. passages to the valve)
    bulk_modulus: float            # Pa, K_0 at zero gauge pressure
    bulk_modulus_slope: float      # -, kappa = dK/dp
    feed_pressure: float           # Pa gauge, after the metering unit
    spring_preload: float          # N, roller-tappet spring at BDC
    spring_rate: float             # N/m
    tappet_mass: float             # kg, oscillating mass per plunger
    drag_torque: float             # N m, bearings and seals
    smoothing_deg: float           # deg, Gaussian sigma
    plungers: int = 2              # on a two-lobe cam, 90 deg apart: period 90 deg
    # full-load map over engine speed (rpm), linear between the points
    map_rpm: tuple[float, ...] = ()
    rail_pressure: tuple[float, ...] = ()       # Pa gauge
    injector_leakage: tuple[float, ...] = ()    # fraction of the injected fuel returned

    @property
    def area(self) -> float:
        return 0.25 * np.pi * self.plunger_diameter ** 2

    @property
    def period_deg(self) -> float:
        return 360.0 / (2 * self.plungers)

    def lift(self, phi_deg):
        """h (m), dh/dphi (m/rad), d2h/dphi2 (m/rad^2) of one plunger."""
        phi = np.radians(phi_deg)
        H = self.stroke
        return (0.5 * H * (1 - np.cos(2 * phi)), H * np.sin(2 * phi),
                2 * H * np.cos(2 * phi))

    def rail(self, rpm: float) -> float:
        return float(np.interp(rpm, self.map_rpm, self.rail_pressure))

    # --- liquid -------------------------------------------------------------------------
    def volume_ratio(self, p_from: float, p_to: float) -> float:
        """V(p_to) / V(p_from) along (K_0 + kappa p) V^kappa = const."""
        K0, k = self.bulk_modulus, self.bulk_modulus_slope
        return ((K0 + k * p_from) / (K0 + k * p_to)) ** (1.0 / k)

    def pressure(self, p_from: float, ratio: np.ndarray) -> np.ndarray:
        """Pressure after compressing from p_from by V/V_from = ratio."""
        K0, k = self.bulk_modulus, self.bulk_modulus_slope
        return ((K0 + k * p_from) * ratio ** (-k) - K0) / k

    def stroke_events(self, rpm: float, delivery: float) -> dict:
        """Plunger positions (m) where compression starts and delivery starts, and where
        the decompression ends (m below TDC), for a delivery ``delivery`` (m^3 per stroke,
        counted at rail pressure)."""
        p_r, p_f = self.rail(rpm), self.feed_pressure
        V0, A, H = self.dead_volume, self.area, self.stroke
        shrink = self.volume_ratio(p_f, p_r)                 # < 1
        fill = (delivery + V0) / shrink - V0                 # V_fill at feed pressure
        if fill > A * H:
            raise ValueError(f"delivery {delivery * 1e9:.0f} mm^3 needs more than the "
                             f"plunger's displacement {A * H * 1e9:.0f} mm^3")
        h_compress = H - fill / A
        h_deliver = H - delivery / A
        h_decompressed = V0 * (1 / shrink - 1) / A           # travel below TDC
        return dict(h_compress=h_compress, h_deliver=h_deliver,
                    h_decompressed=h_decompressed, fill=fill)

    def chamber_pressure(self, rpm: float, delivery: float, phi_deg: np.ndarray) -> np.ndarray:
        """Gauge pressure (Pa) in one plunger's chamber over its 180 deg stroke cycle."""
        ev = self.stroke_events(rpm, delivery)
        p_r, p_f = self.rail(rpm), self.feed_pressure
        V0, A, H = self.dead_volume, self.area, self.stroke
        phi = np.mod(phi_deg, 180.0)
        h = self.lift(phi)[0]
        p = np.full(phi.shape, p_f)
        rising = phi < 90.0
        # compression of V0 + fill from h_compress to h_deliver, then delivery at p_r
        V_liquid = V0 + ev["fill"]
        V = V0 + A * (H - h)
        comp = rising & (h > ev["h_compress"])
        p[comp] = np.minimum(self.pressure(p_f, V[comp] / V_liquid), p_r)
        # decompression of V0 after TDC
        falling = ~rising
        dec = falling & (H - h < ev["h_decompressed"])
        p[dec] = np.maximum(self.pressure(p_r, V[dec] / V0), p_f)
        return p

    def torque(self, rpm: float, delivery: float, phi_deg: np.ndarray,
               pump_speed: float) -> np.ndarray:
        """Drive torque (N m, > 0 loads the gear) at pump angles phi (deg) for the pump
        speed ``pump_speed`` (rad/s); angle 0 = plunger 1 at its bottom dead centre."""
        phi = np.asarray(phi_deg, float)
        T = np.full(phi.shape, self.drag_torque)
        for k in range(self.plungers):
            local = phi - k * self.period_deg
            h, dh, ddh = self.lift(local)
            p = self.chamber_pressure(rpm, delivery, local)
            force = (p * self.area + self.spring_preload + self.spring_rate * h
                     + self.tappet_mass * ddh * pump_speed ** 2)
            T += force * dh
        return T

    def table(self, rpm: float, delivery: float, pump_speed: float, step_deg: float = 0.25):
        """(angle_deg, torque) over one period (0..90 deg, last row = first), smoothed."""
        fine = np.arange(-self.period_deg, 2 * self.period_deg, 0.01)
        T = self.torque(rpm, delivery, fine, pump_speed)
        if self.smoothing_deg > 0:
            x = np.arange(-5 * self.smoothing_deg, 5 * self.smoothing_deg + 1e-12, 0.01)
            kernel = np.exp(-0.5 * (x / self.smoothing_deg) ** 2)
            T = np.convolve(T, kernel / kernel.sum(), mode="same")
        angle = np.arange(0.0, self.period_deg + 1e-9, step_deg)
        values = np.interp(angle, fine, T)
        values[-1] = values[0]
        return angle, values
