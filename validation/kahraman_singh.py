"""Kahraman & Singh (1990): the non-dimensional gear pair with backlash, two ways.

    x'' + 2 (zeta_e + zeta_c g(x)) x' + f(x) = Fm + Fa cos(Omega tau),
    f(x) = x - 1 (x > 1),  0 (|x| <= 1),  x + 1 (x < -1),  g = 1 in contact, 0 apart.

The paper's equation has zeta_e = zeta, zeta_c = 0 (viscous damping also inside the
backlash); the project's mesh damper gives zeta_e = 0, zeta_c = zeta (damping only while
the teeth touch). Here: (1) an independent scipy solution of that ODE with a terminal event
at each boundary x = +-1 and a restart in the new case; (2) the project's model
``urdf/kahraman_singh_pair.urdf`` (one free gear rotation, the pinion driven at constant
speed) read through the mapping of docs/validation.md: x = d / b, tau = omega_n t.

A frequency-response point: run a whole number of forcing periods (at least ``settle_tau``
of non-dimensional time, plus ``measure_periods``) from the given state and take
x_a = (max x - min x) / 2 over the last ``measure_periods`` periods. Sweeps start each point
from the last state of the previous one (the forcing phase is continuous: every run is a
whole number of periods and starts at phase 0). The regime comes from the contact changes in
the measuring window: none: no impact (0); contact lost, back flank never touched:
single-sided impacts (1); back flank (x < -1, mesh state -1) reached: double-sided (2).
"""
from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp

from .common import hermite_extrema

NO_IMPACT, SINGLE_SIDED, DOUBLE_SIDED = 0, 1, 2
SENSITIVE = 1e-7     # relative change of x_a between rtol 1e-10 and 1e-11 that marks a point
                     # as sensitive (chaotic or unsettled)
REGIME_NAMES = {NO_IMPACT: "no impact", SINGLE_SIDED: "single-sided impacts",
                DOUBLE_SIDED: "double-sided impacts"}


@dataclass(frozen=True)
class Parameters:
    """The non-dimensional parameters (zeta_e: damping everywhere, zeta_c: in contact)."""
    Fm: float = 0.1
    Fa: float = 0.1
    zeta_e: float = 0.05
    zeta_c: float = 0.0


@dataclass(frozen=True)
class Protocol:
    settle_tau: float = 400.0     # before measuring: exp(-0.05 * 400) = 2e-9 of a transient
    measure_periods: int = 5

    def periods(self, omega: float) -> int:
        return int(math.ceil(self.settle_tau * omega / (2 * np.pi))) + self.measure_periods


@dataclass(frozen=True)
class Point:
    """One frequency-response point: amplitude x_a, mean, regime, final state (x, x')."""
    omega: float
    amplitude: float
    mean: float
    regime: int
    final: tuple[float, float]
    changes: int = 0              # contact changes in the measuring window
    wall_time: float = 0.0
    spread: float = float("nan")  # |x_a - x_a at a 10x looser rtol, same start| / x_a
    start: tuple[float, float] = (float("nan"), float("nan"))   # (x, x') the run started at
    events: tuple = ()            # (tau, case before, case after) of every contact change

    @property
    def sensitive(self) -> bool:
        """The amplitude depends on the integration error (a chaotic or unsettled response):
        the same start at rtol and 10 rtol gives x_a differing by more than 1e-7."""
        return bool(self.spread > SENSITIVE)


# --- the mapping to SI numbers ------------------------------------------------------------
@dataclass(frozen=True)
class Mapping:
    """The model's SI numbers and the non-dimensional ones they give (docs/validation.md).

    The free gear's equation along the line of action (d' = G w for the pinion at constant
    speed, G the gear's entry of the mesh Jacobian, i.e. its base radius):
        me d'' + [c_s / G^2] d' + F(d, d') = T / G - (p + c_s w_nom) / G
    with me = I / G^2, F = km (d - s b) + cm d' in contact, a spring-damper tau = -(p + c_s w)
    on the gear. So zeta_e = c_s / G^2 / (2 sqrt(km me)), zeta_c = cm / (2 sqrt(km me)),
    Fm = (T_mean - p - c_s w_nom) / (G km b), Fa = T_amp / (G km b)."""
    half_backlash: float   # b, m
    stiffness: float       # km, N/m
    mesh_damping: float    # cm, N s/m (acts in contact only)
    joint_damping: float   # c_s, N m s/rad on the gear's joint (acts always)
    joint_torque_nominal: float   # -(p + c_s w_nom): the spring's torque at nominal speed
    effective_mass: float  # me = I / G^2, kg
    lever: float           # G, m/rad
    mean_torque: float     # N m on the gear (load mean, with its scale)
    amplitude_torque: float
    frequency_hz: float
    free_joint: str
    drive_joint: str
    mesh: str
    load: str
    free_speed_nominal: float = 0.0   # rad/s: the gear's nominal speed (d' = 0)

    @property
    def omega_n(self) -> float:
        return math.sqrt(self.stiffness / self.effective_mass)

    @property
    def critical(self) -> float:
        return 2 * math.sqrt(self.stiffness * self.effective_mass)

    @property
    def force_scale(self) -> float:
        return self.stiffness * self.half_backlash

    @property
    def parameters(self) -> Parameters:
        scale = self.lever * self.force_scale
        return Parameters(Fm=(self.mean_torque + self.joint_torque_nominal) / scale,
                          Fa=self.amplitude_torque / scale,
                          zeta_e=self.joint_damping / self.lever ** 2 / self.critical,
                          zeta_c=self.mesh_damping / self.critical)

    @property
    def Omega(self) -> float:
        return 2 * np.pi * self.frequency_hz / self.omega_n

    def frequency(self, omega: float) -> float:
        """Hz of the load harmonic for the non-dimensional forcing frequency ``omega``."""
        return omega * self.omega_n / (2 * np.pi)

    @classmethod
    def from_model(cls, model) -> "Mapping":
        from engine_model.system import build_system
        sys = build_system(model)
        if len(sys.free_dof) != 1 or len(model.meshes) != 1 or len(model.loads) != 1:
            raise ValueError("the Kahraman-Singh model has one free joint, one mesh, one load")
        free = int(sys.free_dof[0])
        lever = float(sys.mesh_jacobian[0, free])
        load = model.loads[0]
        if load.kind != "harmonic" or len(load.harmonics) != 1 or not load.harmonics[0].in_time:
            raise ValueError("the Kahraman-Singh load is a mean with one time harmonic")
        mesh = model.meshes[0]
        name = sys.joint_names[free]
        springs = [s for s in getattr(model, "springs", ()) if s.joint == name]
        c_s = sum(s.damping for s in springs)
        if any(s.stiffness != 0 for s in springs):
            raise ValueError("a spring on the gear must have stiffness 0 (its angle grows)")
        spring_nominal = -sum(s.preload for s in springs) - c_s * float(sys.omega_nominal[free])
        return cls(mesh.half_backlash, mesh.stiffness, mesh.damping, c_s, spring_nominal,
                   float(sys.mass_matrix[free, free]) / lever ** 2, lever,
                   load.scale * load.torque, load.scale * load.harmonics[0].amplitude,
                   load.harmonics[0].order, name, sys.joint_names[int(sys.drive_dof[0])],
                   mesh.name, load.name, float(sys.omega_nominal[free]))


# --- (1) the independent scipy solution ---------------------------------------------------
def solve_nondimensional(omega: float, p: Parameters, x0: float, v0: float, periods: int,
                         measure_periods: int, rtol: float = 1e-11) -> Point:
    """Integrate the ODE above for ``periods`` forcing periods from (x0, x0'); extrema are the
    x' = 0 events in the last ``measure_periods`` periods."""
    start = time.perf_counter()
    period = 2 * np.pi / omega
    tau_end = periods * period
    tau_measure = (periods - measure_periods) * period
    h = 1e-12                                  # hysteresis on the boundaries x = +-1

    def rhs(case):
        c = 2 * (p.zeta_e + (p.zeta_c if case != 0 else 0.0))

        def f(tau, y):
            restoring = 0.0 if case == 0 else y[0] - case
            return [y[1], p.Fm + p.Fa * math.cos(omega * tau) - c * y[1] - restoring]
        return f

    def boundary(level, direction):
        def e(tau, y):
            return y[0] - level
        e.terminal, e.direction = True, direction
        return e

    def turning(tau, y):
        return y[1]
    turning.terminal = False

    leave = {1: [boundary(1 - h, -1)], 0: [boundary(1 + h, +1), boundary(-1 - h, -1)],
             -1: [boundary(-1 + h, +1)]}
    case = 1 if x0 > 1 else (-1 if x0 < -1 else 0)
    tau, y = 0.0, np.array([x0, v0], float)
    extrema: list[float] = []
    changes: list[tuple[float, int, int]] = []
    while tau < tau_end:
        sol = solve_ivp(rhs(case), (tau, tau_end), y, method="DOP853", rtol=rtol,
                        atol=rtol * 1e-2, events=[turning] + leave[case])
        if sol.status < 0:
            raise RuntimeError(sol.message)
        extrema += [float(ye[0]) for te, ye in zip(sol.t_events[0], sol.y_events[0])
                    if te >= tau_measure]
        tau, y = float(sol.t[-1]), sol.y[:, -1].copy()
        if sol.status == 1:
            new = 1 if y[0] > 1 else (-1 if y[0] < -1 else 0)
            changes.append((tau, case, new))
            case = new
    in_window = [(t, a, b) for t, a, b in changes if t >= tau_measure]
    regime = (DOUBLE_SIDED if any(-1 in (a, b) for _, a, b in in_window)
              else SINGLE_SIDED if in_window else NO_IMPACT)
    hi, lo = max(extrema + [y[0]]), min(extrema + [y[0]])
    return Point(omega, 0.5 * (hi - lo), 0.5 * (hi + lo), regime, (float(y[0]), float(y[1])),
                 len(in_window), time.perf_counter() - start, start=(float(x0), float(v0)),
                 events=tuple(changes))


def checked_point(omega: float, p: Parameters, x0: float, v0: float, protocol: Protocol,
                  rtol: float = 1e-11) -> Point:
    """A point from (x0, x0'), run a second time from the same start at 10 rtol (the
    model's rtol): ``Point.spread`` says how much x_a moved. Chaotic and unsettled points
    move, so their x_a is not a number to compare pointwise."""
    periods = protocol.periods(omega)
    point = solve_nondimensional(float(omega), p, x0, v0, periods, protocol.measure_periods,
                                 rtol)
    other = solve_nondimensional(float(omega), p, x0, v0, periods, protocol.measure_periods,
                                 rtol * 10)
    return dataclasses.replace(point, spread=abs(other.amplitude - point.amplitude)
                               / other.amplitude)


def along(points: list, p: Parameters, protocol: Protocol, rtol: float = 1e-11) -> list:
    """The scipy solution at each of a sweep's points, started from the state that point
    started from: the two then follow the same branch, and a chaotic point does not carry
    its differences into the next one."""
    return [checked_point(q.omega, p, *q.start, protocol, rtol) for q in points]


def sweep_nondimensional(grid, p: Parameters, protocol: Protocol, rtol: float = 1e-11,
                         start: tuple[float, float] | None = None) -> list[Point]:
    """scipy's own sweep over ``grid`` (in its order), each point started from the previous
    one's last state; the first from ``start`` (default: static equilibrium x = 1 + Fm)."""
    x, v = start if start is not None else (1.0 + p.Fm, 0.0)
    out = []
    for omega in grid:
        point = solve_nondimensional(float(omega), p, x, v, protocol.periods(omega),
                                     protocol.measure_periods, rtol)
        out.append(point)
        x, v = point.final
    return out


def linear_amplitude(omega, p: Parameters) -> np.ndarray:
    """Steady amplitude of x'' + 2 zeta x' + x = Fa cos(Omega tau) (zeta = zeta_e + zeta_c):
    the exact response while the teeth never separate (x > 1 throughout)."""
    omega = np.asarray(omega, float)
    zeta = p.zeta_e + p.zeta_c
    return p.Fa / np.sqrt((1 - omega ** 2) ** 2 + (2 * zeta * omega) ** 2)


# --- (2) the project's model --------------------------------------------------------------
def at_frequency(model, mapping: Mapping, omega: float):
    """A new description with the load's harmonic at the forcing frequency ``omega``."""
    load = model.load(mapping.load)
    harmonic = dataclasses.replace(load.harmonics[0], order=mapping.frequency(omega))
    new = dataclasses.replace(load, harmonics=(harmonic,))
    return model.replace(loads=tuple(new if l.name == load.name else l for l in model.loads))


def continued(model, mapping: Mapping, run):
    """A new description starting where ``run`` ended (absolute joint coordinates)."""
    return model.replace(
        initial_position=((mapping.drive_joint, float(run.q(mapping.drive_joint)[-1])),
                          (mapping.free_joint, float(run.q(mapping.free_joint)[-1]))),
        initial_velocity=((mapping.free_joint, float(run.v(mapping.free_joint)[-1])),))


def from_state(model, mapping: Mapping, x: float, xdot: float):
    """A new description starting at the non-dimensional state (x, x'): the pinion at angle 0,
    the gear turned so that d = x b, its speed off the nominal one by x' b omega_n / G."""
    return model.replace(
        initial_position=((mapping.drive_joint, 0.0),
                          (mapping.free_joint, x * mapping.half_backlash / mapping.lever)),
        initial_velocity=((mapping.free_joint, mapping.free_speed_nominal + xdot
                           * mapping.half_backlash * mapping.omega_n / mapping.lever),))


def trajectory_nondimensional(omega: float, p: Parameters, x0: float, v0: float,
                              periods: int, samples: int = 2000, rtol: float = 1e-11):
    """(tau, x) of the ODE above on a uniform grid over ``periods`` periods (for figures)."""
    period = 2 * np.pi / omega
    tau_end = periods * period
    grid = np.linspace(0.0, tau_end, samples)
    x = np.empty_like(grid)
    h = 1e-12
    case = 1 if x0 > 1 else (-1 if x0 < -1 else 0)
    tau, y = 0.0, np.array([x0, v0], float)
    while tau < tau_end:
        c = 2 * (p.zeta_e + (p.zeta_c if case != 0 else 0.0))

        def f(t, z, case=case, c=c):
            restoring = 0.0 if case == 0 else z[0] - case
            return [z[1], p.Fm + p.Fa * math.cos(omega * t) - c * z[1] - restoring]
        levels = {1: [(1 - h, -1)], 0: [(1 + h, 1), (-1 - h, -1)], -1: [(-1 + h, 1)]}[case]
        events = []
        for level, direction in levels:
            def e(t, z, level=level):
                return z[0] - level
            e.terminal, e.direction = True, direction
            events.append(e)
        sol = solve_ivp(f, (tau, tau_end), y, method="DOP853", rtol=rtol, atol=rtol * 1e-2,
                        events=events, dense_output=True)
        sel = (grid >= tau) & (grid <= sol.t[-1])
        x[sel] = sol.sol(grid[sel])[0]
        tau, y = float(sol.t[-1]), sol.y[:, -1].copy()
        if sol.status == 1:
            case = 1 if y[0] > 1 else (-1 if y[0] < -1 else 0)
    return grid, x


def model_point(model, mapping: Mapping, omega: float, protocol: Protocol,
                rtol: float = 1e-9):
    """Simulate ``model`` (already at ``omega``, in its own start state) for the protocol's
    number of periods; returns (Point, run)."""
    import engine_model as em
    start = time.perf_counter()
    period_s = 2 * np.pi / omega / mapping.omega_n
    t_end = protocol.periods(omega) * period_s
    run = em.simulate(model, t_end=t_end, rtol=rtol)
    window = (t_end - protocol.measure_periods * period_s, t_end)
    b = mapping.half_backlash
    hi, lo = hermite_extrema(run.t, run.mesh_deflection(mapping.mesh),
                             run.mesh_deflection_rate(mapping.mesh),
                             run.mesh_deflection_acceleration(mapping.mesh), window)
    ev = run.contact_events(mapping.mesh)
    late = ev.t >= window[0]
    states = run.mesh_state(mapping.mesh)[run.t >= window[0]]
    regime = (DOUBLE_SIDED if np.any(states == -1) or np.any(ev.after[late] == -1)
              else SINGLE_SIDED if np.any(late) else NO_IMPACT)
    x = run.mesh_deflection(mapping.mesh) / b
    xdot = run.mesh_deflection_rate(mapping.mesh) / (b * mapping.omega_n)
    point = Point(omega, 0.5 * (hi - lo) / b, 0.5 * (hi + lo) / b, regime,
                  (float(x[-1]), float(xdot[-1])), int(np.sum(late)),
                  time.perf_counter() - start, start=(float(x[0]), float(xdot[0])))
    return point, run


def sweep_model(model, grid, protocol: Protocol, rtol: float = 1e-9) -> list[Point]:
    """The model's sweep over ``grid``: each point a new description (the harmonic's
    frequency replaced) started from the last state of the previous run; the first point
    from the model file's own initial state."""
    mapping = Mapping.from_model(model)
    points, run = [], None
    for omega in grid:
        case = at_frequency(model, mapping, float(omega))
        if run is not None:
            case = continued(case, mapping, run)
        point, run = model_point(case, mapping, float(omega), protocol, rtol)
        points.append(point)
    return points
