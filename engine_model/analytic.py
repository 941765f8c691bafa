"""Linear analysis with every mesh engaged: modes, and the thesis' Appendix A response.

With loads removed and each contact element acting as a linear spring-damper on the chosen
flank, the deviations x = [phi, w] from the nominal motion obey
    M phi'' + C phi' + K phi = 0,   K = sum_j k_j G_j^T G_j + springs,  C likewise,
i.e. x' = A x with A = [[0, I], [-M^-1 K, -M^-1 C]] (driven joints held at their speed).
Its eigenvalues give natural frequencies |lambda|/2pi (Hz), damped frequencies
|Im lambda|/2pi and damping ratios -Re(lambda)/|lambda|; a zero eigenvalue is the train's
rigid rotation. The homogeneous response from the initial speeds' mesh mismatch is
x(t) = expm(A t) x(0), which also handles that rigid mode (a double zero eigenvalue, a
Jordan block that an eigen-expansion cannot represent).
Meshes with backlash are taken as engaged on the chosen flank (the spring acts on d -+ b);
one-sided contacts as closed; varying stiffness at its mean.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
from scipy.linalg import expm

from .model import GearTrain
from .rhs import kinematics
from .system import System, build_system

Flank = Literal["drive", "back"]


@dataclass(frozen=True)
class Modes:
    """Eigen-analysis of the linearized train. Arrays are per eigenvalue, sorted by |lambda|;
    conjugate pairs both appear (``oscillating`` picks one of each)."""
    joint_names: tuple[str, ...]
    eigenvalues: np.ndarray           # 1/s, complex
    eigenvectors: np.ndarray          # columns over [phi, w] of the free joints
    stiffness: np.ndarray             # (n, n) N/m, N m/rad ...
    damping: np.ndarray
    mass: np.ndarray
    state_matrix: np.ndarray
    flank: str

    @property
    def frequencies_hz(self) -> np.ndarray:
        """Natural frequencies |lambda| / 2 pi."""
        return np.abs(self.eigenvalues) / (2 * np.pi)

    natural_frequencies_hz = frequencies_hz

    @property
    def damped_frequencies_hz(self) -> np.ndarray:
        return np.abs(self.eigenvalues.imag) / (2 * np.pi)

    @property
    def is_rigid(self) -> np.ndarray:
        scale = max(1.0, float(np.abs(self.eigenvalues).max()))
        return np.abs(self.eigenvalues) < 1e-6 * scale

    @property
    def damping_ratios(self) -> np.ndarray:
        lam = self.eigenvalues
        mag = np.abs(lam)
        return np.where(mag > 0, -lam.real / np.where(mag > 0, mag, 1), 0.0)

    @property
    def oscillating(self) -> np.ndarray:
        """Indices of the elastic modes, one per conjugate pair (Im > 0) or real root."""
        lam = self.eigenvalues
        keep = ~self.is_rigid & ((lam.imag > 0) | (np.abs(lam.imag) <= 1e-12 * np.abs(lam)))
        return np.flatnonzero(keep)

    @property
    def shapes(self) -> list[dict[str, float]]:
        """Mode shape of each elastic mode: joint -> displacement, the largest scaled to 1
        (rotations and translations in their own units: see ``shape_energy`` to compare)."""
        n = len(self.joint_names)
        out = []
        for i in self.oscillating:
            vec = self.eigenvectors[:n, i]
            big = vec[np.argmax(np.abs(vec))]
            real = np.real(vec / big)
            out.append(dict(zip(self.joint_names, real)))
        return out

    def shape_energy(self, i: int) -> dict[str, float]:
        """Share of each joint in the kinetic energy of mode i (sums to 1)."""
        n = len(self.joint_names)
        vec = self.eigenvectors[:n, i]
        e = np.real(np.conj(vec) * (self.mass @ vec))
        e = np.abs(e) / np.sum(np.abs(e))
        return dict(zip(self.joint_names, e))

    def table(self) -> str:
        lines = [f"linearized with every mesh engaged on the {self.flank} flank",
                 f"{'#':>3} {'f_n (Hz)':>12} {'f_d (Hz)':>12} {'zeta':>9} {'Re(lambda) 1/s':>16}"
                 f"  mode shape (kinetic-energy share)"]
        if np.any(self.is_rigid):
            lines.append(f"{'-':>3} {'0':>12} {'0':>12} {'-':>9} {'0':>16}  rigid-body "
                         f"rotation of the train ({int(self.is_rigid.sum())} zero eigenvalues)")
        for rank, i in enumerate(self.oscillating, start=1):
            share = sorted(self.shape_energy(i).items(), key=lambda kv: -kv[1])
            text = ", ".join(f"{name} {value:.0%}" for name, value in share[:3] if value >= 0.05)
            lines.append(f"{rank:>3} {self.frequencies_hz[i]:>12.6g} "
                         f"{self.damped_frequencies_hz[i]:>12.6g} {self.damping_ratios[i]:>9.4g}"
                         f" {self.eigenvalues[i].real:>16.6g}  {text}")
        return "\n".join(lines)


LinearAnalysis = Modes


def linear_matrices(sys: System, flank: Flank = "drive") -> tuple[np.ndarray, np.ndarray,
                                                                   np.ndarray]:
    """M, K, C of the train linearized about q0 with every element engaged on ``flank``."""
    G = (sys.mesh_jacobian if flank == "drive" else sys.mesh_jacobian_back).copy()
    if sys.has_cams:
        k = kinematics(sys, 0.0, sys.initial_state())
        for j in np.flatnonzero(sys.mesh_cam_dof >= 0):
            G[j, sys.mesh_cam_dof[j]] += k.cam_slope[j]
    K = G.T @ (sys.mesh_stiffness[:, None] * G)
    C = G.T @ (sys.mesh_damping[:, None] * G)
    for dof, k, c in zip(sys.spring_dof, sys.spring_stiffness, sys.spring_damping):
        K[dof, dof] += k
        C[dof, dof] += c
    return sys.mass_matrix.copy(), K, C


def modes(model: GearTrain, flank: Flank = "drive") -> Modes:
    """Natural frequencies, damping ratios and mode shapes (driven joints held)."""
    if flank not in ("drive", "back"):
        from .errors import EngineModelError
        raise EngineModelError(f"flank must be 'drive' or 'back', got '{flank}'")
    sys = build_system(model)
    M, K, C = linear_matrices(sys, flank)
    keep = sys.free_dof
    M, K, C = (X[np.ix_(keep, keep)] for X in (M, K, C))
    n = len(keep)
    Minv = np.linalg.inv(M)
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-Minv @ K, -Minv @ C]])
    lam, vec = np.linalg.eig(A)
    order = np.lexsort((lam.imag, np.abs(lam)))
    return Modes(tuple(sys.joint_names[i] for i in keep), lam[order], vec[:, order], K, C, M,
                 A, flank)


analyse = modes


def homogeneous_response(model: GearTrain, t: np.ndarray) -> dict[str, np.ndarray]:
    """Free response of the linear train from the initial speeds (loads ignored): the
    deviations phi (rad or m) and w of each joint at times t (s), and mesh deflections."""
    sys = build_system(model)
    analysis = modes(model)
    keep = sys.free_dof
    x0 = sys.initial_state()
    z0 = np.concatenate([x0[:sys.nv][keep], x0[sys.nv:2 * sys.nv][keep]])
    A = analysis.state_matrix
    t = np.asarray(t, float)
    if t.size > 1 and np.allclose(np.diff(t), t[1] - t[0], rtol=1e-9, atol=0):
        step = expm(A * (t[1] - t[0]))
        z = np.empty((t.size, z0.size))
        z[0] = expm(A * t[0]) @ z0
        for i in range(1, t.size):
            z[i] = step @ z[i - 1]
    else:
        z = np.array([expm(A * ti) @ z0 for ti in t])
    n = len(keep)
    phi = np.zeros((t.size, sys.nv))
    phi[:, keep] = z[:, :n]
    w = np.zeros((t.size, sys.nv))
    w[:, keep] = z[:, n:]
    out = {"t": t}
    for i, name in enumerate(sys.joint_names):
        out[f"{name}.deviation"] = phi[:, i]
        out[f"{name}.velocity_deviation"] = w[:, i]
    d = phi @ sys.mesh_jacobian.T + sys.mesh_offset
    for j, name in enumerate(sys.mesh_names):
        out[f"{name}.deflection"] = d[:, j]
    return out


def excitation_orders(model: GearTrain) -> list[tuple[str, float]]:
    """(name, order per revolution of the drive) of each mesh's tooth passing and each
    periodic load, from the nominal speed ratios. Needs a drive."""
    sys = build_system(model)
    if len(sys.drive_dof) == 0:
        from .errors import EngineModelError
        raise EngineModelError(f"model '{model.name}': a Campbell diagram needs an <em:drive>")
    ref = abs(sys.omega_nominal[sys.drive_dof[0]])
    ratio = {name: abs(w) / ref for name, w in zip(sys.joint_names, sys.omega_nominal)}
    from .kinematics import rotation_joint
    gears = {g.link: g for g in model.gears}
    orders = []
    for mesh in model.meshes:
        joint = rotation_joint(model, mesh.gear_a)
        orders.append((f"mesh {mesh.name} (tooth)", gears[mesh.gear_a].teeth * ratio[joint]))
    for load in model.loads:
        if load.kind == "table":
            per_rev = 2 * np.pi / load.table.period
            orders.append((f"load {load.name}", per_rev * ratio[load.joint]))
        elif load.kind == "harmonic":
            for h in load.harmonics:
                if not h.in_time:
                    orders.append((f"load {load.name} x{h.order:g}", h.order * ratio[load.joint]))
    return orders


def campbell_plot(model: GearTrain, path, speeds_rpm: np.ndarray, flank: Flank = "drive"):
    """Natural frequencies against the excitation orders over drive speed (PNG)."""
    from .plots import pyplot, save_figure
    plt = pyplot()
    result = modes(model, flank)
    orders = excitation_orders(model)
    speeds = np.asarray(speeds_rpm, float)
    fig, ax = plt.subplots(figsize=(8, 5.5))
    top = 0.0
    for name, order in orders:
        f = order * speeds / 60.0
        ax.plot(speeds, f, lw=1, label=f"{name}: order {order:.4g}")
        top = max(top, f.max())
    freqs = [result.frequencies_hz[i] for i in result.oscillating]
    for f in freqs:
        ax.axhline(f, color="k", lw=0.8, ls="--")
    ax.set_ylim(0, max(top, max(freqs, default=1.0)) * 1.05)
    ax.set_xlabel("drive speed (rpm)")
    ax.set_ylabel("frequency (Hz)")
    ax.set_title(f"{model.name}: Campbell diagram (dashed: natural frequencies, {flank} flank)",
                 fontsize=10)
    ax.legend(fontsize=7, loc="upper left")
    ax.grid(alpha=0.3)
    return save_figure(fig, path)


def mode_plot(result: Modes, path, count: int = 6):
    """Bar charts of the first ``count`` elastic mode shapes (kinetic-energy shares)."""
    from .plots import pyplot, save_figure
    plt = pyplot()
    idx = result.oscillating[:count]
    fig, axes = plt.subplots(len(idx), 1, figsize=(8, 1.8 * max(len(idx), 1) + 0.5),
                             squeeze=False, sharex=True)
    names = list(result.joint_names)
    for ax, i in zip(axes[:, 0], idx):
        share = result.shape_energy(i)
        ax.bar(range(len(names)), [share[n] for n in names], color="tab:blue")
        ax.set_title(f"{result.frequencies_hz[i]:.5g} Hz, zeta {result.damping_ratios[i]:.3g}",
                     fontsize=9, loc="left")
        ax.set_ylim(0, 1)
    axes[-1, 0].set_xticks(range(len(names)), names, rotation=45, ha="right", fontsize=8)
    return save_figure(fig, path)
