"""A finished run: samples of every joint and contact element, contact changes, energy,
the element parameters it ran with, statistics.

A Run does not need its model any more: everything is computed once when the run ends, and
``save``/``load_run`` write and read it as HDF5 (layout in docs/results.md). The contact
elements (tooth meshes, cam followers, valve seats, joint-space contacts) keep the arrays
named ``mesh_*`` of format 1 for the users of Run; the parameters name them ``contact_*``.
"""
from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, fields

import numpy as np

from .errors import NameLookupError
from .physics.contact import LAW_NAMES

FLANK_NAMES = {1: "drive", 0: "apart", -1: "back"}


@dataclass(frozen=True, eq=False)
class ContactEvents:
    """The contact changes of one mesh: time (s), state before and after (+1 drive flank,
    0 apart, -1 back flank), flank touched or left, and the deflection rate d' (m/s)."""
    mesh: str
    t: np.ndarray
    before: np.ndarray
    after: np.ndarray
    velocity: np.ndarray

    def __len__(self) -> int:
        return len(self.t)

    @property
    def flank(self) -> list[str]:
        return [FLANK_NAMES[int(a if a != 0 else b)] for a, b in zip(self.after, self.before)]

    @property
    def is_impact(self) -> np.ndarray:
        """True where the teeth come into contact after being apart."""
        return (self.before == 0) & (self.after != 0)


@dataclass(frozen=True, eq=False)
class RunParameters:
    """The element parameters a run was integrated with: what the force laws of the
    analyses (engine_model.rattle) need, so that they evaluate the solver's own law
    (engine_model.physics.contact.contact_force) instead of refitting it. Flat arrays, one
    entry per contact element (run order) or per joint.

    ``contact_kvar_joint[j]`` >= 0: element j's stiffness is contact_stiffness[j] times the
    periodic spline (knots rad, coefficients (4, n)) of that joint's coordinate, as in
    System.mesh_kvar_*; -1: constant. ``derived`` is empty for parameters stored by the
    solver, else says how they were derived when an older file was read."""
    contact_kind: tuple[str, ...]       # "tooth" (a gear mesh) or "contact" (joint space)
    contact_law: np.ndarray             # (ncontact,) int8: physics.contact.THESIS, ELASTOBACKLASH
    contact_stiffness: np.ndarray       # (ncontact,) N/m (NaN: unknown, see ``derived``)
    contact_damping: np.ndarray         # (ncontact,) N s/m
    contact_half_backlash: np.ndarray   # (ncontact,) m: half backlash, or the clearance
    contact_kvar_joint: np.ndarray      # (ncontact,) int: joint index, or -1
    contact_kvar_knots: tuple           # per element: (n + 1,) rad, or None
    contact_kvar_coefficients: tuple    # per element: (4, n), or None
    joint_nominal_speed: np.ndarray     # (nv,) rad/s or m/s (NaN: not stored)
    derived: str = ""

    def __post_init__(self):
        n = len(self.contact_kind)
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name.startswith("contact_") and len(value) != n:
                raise ValueError(f"RunParameters.{f.name}: {len(value)} entries for {n} "
                                 f"contact elements")

    @property
    def law_names(self) -> tuple[str, ...]:
        return tuple(LAW_NAMES[int(c)] for c in self.contact_law)

    def __repr__(self) -> str:
        laws = ", ".join(sorted(set(self.law_names)))
        return (f"RunParameters({len(self.contact_kind)} contact elements ({laws}), "
                f"{len(self.joint_nominal_speed)} joints"
                + (f"; {self.derived}" if self.derived else "") + ")")


@dataclass(frozen=True)
class SolverStatistics(Mapping):
    """What the integrator reports: which backend ran, accepted steps, right-hand-side
    evaluations, smooth segments, contact changes, wall time (s), the settings and the
    absolute tolerance used. Read-only mapping access (``stats["contact_changes"]``) is kept
    for the callers of the untyped dict of format 1; ``extra`` holds keys of newer solvers."""
    backend: str = ""
    nsteps: int = 0
    nfev: int = 0
    segments: int = 0
    contact_changes: int = 0
    wall_time: float = 0.0
    settings: dict = field(default_factory=dict)
    atol_used: float = float("nan")
    extra: dict = field(default_factory=dict)

    @classmethod
    def from_dict(cls, values: Mapping) -> "SolverStatistics":
        names = {f.name for f in fields(cls)} - {"extra"}
        known = {k: v for k, v in values.items() if k in names}
        extra = {k: v for k, v in values.items() if k not in names}
        return cls(**known, extra=extra)

    def as_dict(self) -> dict:
        out = {f.name: getattr(self, f.name) for f in fields(self) if f.name != "extra"}
        out.update(self.extra)
        return out

    def __getitem__(self, key: str):
        if key == "extra" or key not in self.as_dict():
            raise KeyError(key)
        return self.as_dict()[key]

    def __iter__(self):
        return iter(self.as_dict())

    def __len__(self) -> int:
        return len(self.as_dict())


@dataclass(frozen=True, eq=False)
class Run:
    """Result of ``simulate``. Arrays are per sample (time axis first); at each contact change
    two samples share one time: the state before and the state after."""
    t: np.ndarray                   # s
    joint_names: tuple[str, ...]
    joint_units: tuple[str, ...]    # 'rad' or 'm'
    positions: np.ndarray           # (nt, nv) rad or m
    velocities: np.ndarray          # (nt, nv) rad/s or m/s
    accelerations: np.ndarray       # (nt, nv)
    mesh_names: tuple[str, ...]
    deflections: np.ndarray         # (nt, nmesh) m
    deflection_rates: np.ndarray    # (nt, nmesh) m/s
    deflection_accelerations: np.ndarray  # (nt, nmesh) m/s^2 (for cubic Hermite dense output)
    forces: np.ndarray              # (nt, nmesh) N
    states: np.ndarray              # (nt, nmesh) int8
    mesh_half_backlash: np.ndarray  # (nmesh,) m
    event_t: np.ndarray
    event_mesh: np.ndarray
    event_before: np.ndarray
    event_after: np.ndarray
    event_velocity: np.ndarray
    work_in: np.ndarray             # (nt,) J done on the train by loads and drives
    dissipated: np.ndarray          # (nt,) J taken out by dampers
    kinetic_energy: np.ndarray      # (nt,) J
    potential_energy: np.ndarray    # (nt,) J
    parameters: RunParameters       # the contact elements' laws and nominal speeds
    load_names: tuple[str, ...] = ()
    load_torques: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    status: int = 0
    message: str = ""
    failed_mesh: str | None = None
    stats: SolverStatistics = field(default_factory=SolverStatistics)
    meta: dict = field(default_factory=dict)    # provenance: model, version, window, speed
    drive_speed_rpm: np.ndarray = field(default_factory=lambda: np.zeros(0))  # (nt,) the
    # drive's mean speed n(t) (rpm): constant, or a run-up's ramp; empty without one drive

    @property
    def success(self) -> bool:
        return self.status == 0

    def raise_for_status(self) -> "Run":
        if self.status != 0:
            from .errors import SolverError
            raise SolverError(self.message)
        return self

    # --- lookups by name ---------------------------------------------------------------
    def _joint(self, name: str) -> int:
        try:
            return self.joint_names.index(name)
        except ValueError:
            raise NameLookupError("joint", name, self.joint_names) from None

    def element_index(self, name: str) -> int:
        """Index of contact element ``name`` in the run's arrays (NameLookupError if none)."""
        return self._mesh(name)

    def _mesh(self, name: str) -> int:
        try:
            return self.mesh_names.index(name)
        except ValueError:
            raise NameLookupError("mesh", name, self.mesh_names) from None

    def q(self, joint: str) -> np.ndarray:
        """Joint coordinate (rad or m), rotations unwrapped."""
        return self.positions[:, self._joint(joint)]

    def v(self, joint: str) -> np.ndarray:
        """Joint velocity (rad/s or m/s)."""
        return self.velocities[:, self._joint(joint)]

    def a(self, joint: str) -> np.ndarray:
        return self.accelerations[:, self._joint(joint)]

    def mesh_deflection(self, mesh: str) -> np.ndarray:
        """d along the line of action (m); |d| <= backlash/2 means the teeth are apart."""
        return self.deflections[:, self._mesh(mesh)]

    def mesh_deflection_rate(self, mesh: str) -> np.ndarray:
        return self.deflection_rates[:, self._mesh(mesh)]

    def mesh_deflection_acceleration(self, mesh: str) -> np.ndarray:
        return self.deflection_accelerations[:, self._mesh(mesh)]

    def mesh_force(self, mesh: str) -> np.ndarray:
        """Mesh force along the line of action (N), > 0 on the drive flank."""
        return self.forces[:, self._mesh(mesh)]

    def mesh_state(self, mesh: str) -> np.ndarray:
        return self.states[:, self._mesh(mesh)]

    def load_torque(self, load: str) -> np.ndarray:
        try:
            i = self.load_names.index(load)
        except ValueError:
            raise NameLookupError("load", load, self.load_names) from None
        return self.load_torques[:, i]

    def contact_events(self, mesh: str) -> ContactEvents:
        j = self._mesh(mesh)
        sel = self.event_mesh == j
        return ContactEvents(mesh, self.event_t[sel], self.event_before[sel],
                             self.event_after[sel], self.event_velocity[sel])

    def energy_balance_error(self) -> np.ndarray:
        """(E(t) - E(t0)) - ((W_in(t) - W_in(t0)) - (W_diss(t) - W_diss(t0))) from the first
        sample t0 on: zero up to the integration error.  [J]"""
        energy = self.kinetic_energy + self.potential_energy
        return ((energy - energy[0]) - (self.work_in - self.work_in[0])
                + (self.dissipated - self.dissipated[0]))

    def summary(self) -> str:
        s = self.stats
        lines = [f"status: {'ok' if self.success else 'FAILED'}: {self.message}",
                 f"simulated {self.t[0]:.6g} .. {self.t[-1]:.6g} s in {s.wall_time:.3f} "
                 f"s wall: {s.nsteps} steps, {s.nfev} evaluations, {s.segments} segments"]
        lines.append(f"{'mesh':<16}{'changes':>9}{'impacts':>9}{'F min (N)':>14}"
                     f"{'F max (N)':>14}")
        for j, name in enumerate(self.mesh_names):
            ev = self.contact_events(name)
            lines.append(f"{name:<16}{len(ev):>9d}{int(ev.is_impact.sum()):>9d}"
                         f"{self.forces[:, j].min():>14.6g}{self.forces[:, j].max():>14.6g}")
        lines.append(f"{'joint':<16}{'final position':>18}{'final velocity':>18}")
        for i, name in enumerate(self.joint_names):
            u = self.joint_units[i]
            lines.append(f"{name:<16}{self.positions[-1, i]:>14.8g} {u:<4}"
                         f"{self.velocities[-1, i]:>14.8g} {u}/s")
        return "\n".join(lines)
