"""Cam lobes and valve groups: the lift profile and the statics (the reference engine's
model, docs/timing-train.md; a spec's [valvetrain] and [[valve]] give the numbers).

Lift at the valve; the cam lift is the valve lift divided by the rocker ratio. A lobe is
symmetric about its centre. Over each half (theta from the lift's start to the nose) the
valve's acceleration (per cam angle squared) is, in turn:
  ramp:  a cosine pulse over ``ramp_accel_deg`` that brings the velocity to the ramp velocity,
         then constant velocity up to ``ramp_deg`` (height about ``ramp_height``): the valve
         lands on its seat on this ramp, at the ramp velocity, whatever the chain's elastic
         shortening (a few tens of micrometres);
  main:  a sin^2 pulse of height A1 over the fraction s1 of the rest, then a negative
         quarter sine reaching -A2 at the nose;
A1 and A2 are solved so that the velocity is zero at the nose and the lift there is the
valve lift. The lift is C2 everywhere (zero velocity and acceleration on the base circle).

A valve group is two valves under a bridge with a third of their springs, opened by one
roller rocker arm reduced to the valve side (``rocker_mass``).
"""
from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np


@functools.lru_cache(maxsize=None)
def _half_lobe(L: float, half_deg: float, s1: float, ramp_height: float, ramp_deg: float,
               ramp_accel_deg: float):
    theta = np.linspace(0.0, half_deg, 200001)
    x = np.radians(theta)
    ta, tr = np.radians(ramp_accel_deg), np.radians(ramp_deg)
    v_ramp = ramp_height / (tr - ta / 2)
    ramp = np.where(x < ta, v_ramp / ta * (1 - np.cos(2 * np.pi * x / ta)), 0.0)
    main = (x - tr) / (x[-1] - tr)
    pos = np.where((main >= 0) & (main < s1), np.sin(np.pi * main / s1) ** 2, 0.0)
    neg = np.where(main >= s1, -np.sin(0.5 * np.pi * (main - s1) / (1 - s1)), 0.0)

    def integrate(a):
        v = np.concatenate([[0.0], np.cumsum(0.5 * (a[1:] + a[:-1]) * np.diff(x))])
        y = np.concatenate([[0.0], np.cumsum(0.5 * (v[1:] + v[:-1]) * np.diff(x))])
        return v, y
    v0, y0 = integrate(ramp)
    v1, y1 = integrate(pos)
    v2, y2 = integrate(neg)
    A1, A2 = np.linalg.solve([[v1[-1], v2[-1]], [y1[-1], y2[-1]]], [-v0[-1], L - y0[-1]])
    acc = ramp + A1 * pos + A2 * neg
    v, y = integrate(acc)
    return theta, y, v, acc


@dataclass(frozen=True)
class Lobe:
    valve_lift: float           # m, at the valve
    centre_deg: float           # crank deg after the cylinder's firing TDC
    duration_deg: float         # crank deg, zero lift to zero lift (ramps included)
    ramp_height: float          # m at the valve
    ramp_deg: float             # cam deg, ramp length (acceleration zone included)
    ramp_accel_deg: float       # cam deg
    s1: float = 0.25            # fraction of the main half event with positive acceleration

    def half_profile(self):
        """(theta_deg from the start, lift m, velocity m/rad, acceleration m/rad^2) over the
        half event, theta from 0 (base circle) to the nose (duration / 4 cam deg)."""
        return _half_lobe(self.valve_lift, self.duration_deg / 4.0, self.s1,
                          self.ramp_height, self.ramp_deg, self.ramp_accel_deg)

    def lift(self, crank_deg):
        """Valve lift (m) vs crank angle after firing TDC (any values, period 720)."""
        theta, y, _, _ = self.half_profile()
        half = self.duration_deg / 4.0                       # cam deg
        u = np.mod(np.asarray(crank_deg, float) - self.centre_deg + 360.0, 720.0) - 360.0
        from_start = half - np.abs(u) / 2.0                  # cam deg after the lift's start
        return np.where(from_start > 0.0, np.interp(from_start, theta, y), 0.0)

    def opening_at(self, lift: float, side: str) -> float:
        """Crank angle where the valve lift crosses ``lift`` (m) on the opening or closing
        side of the lobe."""
        theta, y, _, _ = self.half_profile()
        t = float(np.interp(lift, y, theta))
        back = 2 * (self.duration_deg / 4.0 - t)             # crank deg before the nose
        return self.centre_deg + (-back if side == "opening" else back)

    def nose_deceleration(self) -> float:
        """-a at the nose (m/rad^2 of cam angle)."""
        return -float(self.half_profile()[3][-1])


@dataclass(frozen=True)
class ValveGroup:
    kind: str                    # "in" or "ex"
    lobe: Lobe
    rocker_ratio: float          # valve lift / cam lift
    valve_mass: float            # kg, one valve with retainer and cotters
    valve_head: float            # m, head diameter
    bridge_mass: float           # kg
    spring_mass: float           # kg, one valve spring
    spring_preload: float        # N, one spring at the installed height
    spring_rate: float           # N/m, one spring
    rocker_inertia: float        # kg m^2 about the rocker shaft, roller included
    rocker_valve_arm: float      # m
    cam_contact_stiffness: float # N/m at the cam (roller on lobe, linearised Hertz)
    link_stiffness: float        # N/m at the valve: rocker arm, lash adjuster, bridge, stems
    seat_stiffness: float        # N/m, both valves on their seats
    adjuster_force: float        # N at the valve: hydraulic lash adjuster's plunger force
    stem_damping: float          # N s/m: stem friction of both valves, as viscous damping
    contact_damping_ratio: float = 0.05
    link_damping_ratio: float = 0.05
    seat_damping_ratio: float = 0.20

    @property
    def moving_mass(self) -> float:
        """Valve group: bridge, two valves, a third of both springs (kg)."""
        return self.bridge_mass + 2 * self.valve_mass + 2 * self.spring_mass / 3

    @property
    def rocker_mass(self) -> float:
        """Rocker arm and roller reduced to the valve side: J / l_v^2 (kg)."""
        return self.rocker_inertia / self.rocker_valve_arm ** 2

    @property
    def reduced_cam_stiffness(self) -> float:
        """Cam contact at the valve side: k / i^2 (N/m)."""
        return self.cam_contact_stiffness / self.rocker_ratio ** 2

    @property
    def preload(self) -> float:
        return 2 * self.spring_preload

    @property
    def rate(self) -> float:
        return 2 * self.spring_rate

    @property
    def valve_area(self) -> float:
        return 2 * 0.25 * np.pi * self.valve_head ** 2


def valve_statics(group: ValveGroup, cam_lift_m: float, preload_scale: float = 1.0):
    """Static equilibrium of a group at the cam lift ``cam_lift_m`` (cam side): valve
    position y_v (lift, m) and rocker position relative to the valve r (m, > 0 compresses
    the link). Forces along the lift direction:
        cam on rocker     F_c = k_c (i lift - y_v - r)       (if > 0)
        link              F_l = F_0 + k_l r                  (rocker <- -F_l, valve <- +F_l)
        spring on valve   -(P + k_s y_v)
        seat on valve     k_seat (-y_v)                      (if y_v < 0)"""
    kc, kl, ks = group.reduced_cam_stiffness, group.link_stiffness, group.rate * preload_scale
    P, F0, kseat = group.preload * preload_scale, group.adjuster_force, group.seat_stiffness
    lift = group.rocker_ratio * cam_lift_m
    for seated in (True, False):
        # rocker: k_c (lift - y - r) - F_0 - k_l r = 0  ->  -k_c y - (k_c + k_l) r = F_0 - k_c lift
        # valve:  F_0 + k_l r - P - k_s y [- k_seat y] = 0
        A = np.array([[-kc, -(kc + kl)], [-(ks + (kseat if seated else 0.0)), kl]])
        b = np.array([F0 - kc * lift, P - F0])
        y, r = np.linalg.solve(A, b)
        if (y <= 0.0) == seated:
            return float(y), float(r)
    raise RuntimeError("no static equilibrium")
