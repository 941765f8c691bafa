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


@dataclass(frozen=True)
class Excitation:
    """An excitation order per revolution of a reference joint: a mesh's tooth passing
    (teeth x speed ratio), a harmonic of a load or of the drive's speed table (the table's
    dominant orders, engine_model.orders.table_orders, x the ratio of the joint it follows)."""
    name: str          # e.g. "mesh crank_idler1 (tooth)", "load fip x4", "drive crank_rot x3"
    order: float       # per revolution of the reference
    kind: str          # "mesh", "load" or "drive"
    source: str        # the mesh, load or driven joint


def speed_ratios(model: GearTrain, reference: str | None = None, signed: bool = False
                 ) -> tuple[str, dict]:
    """(reference joint, joint -> |nominal speed| / |reference's|, or signed / |reference's|
    with ``signed``); the default reference is the drive's joint."""
    from .errors import EngineModelError
    sys = build_system(model)
    if reference is None:
        if len(sys.drive_dof) == 0:
            raise EngineModelError(f"model '{model.name}': excitation orders need an "
                                   f"<em:drive> (or a reference joint)")
        reference = sys.joint_names[sys.drive_dof[0]]
    if reference not in sys.joint_names:
        from .errors import NameLookupError
        raise NameLookupError("joint", reference, sys.joint_names)
    ref = abs(sys.omega_nominal[sys.joint_names.index(reference)])
    if not ref > 0:
        raise EngineModelError(f"model '{model.name}': joint '{reference}' has no nominal "
                               f"speed; it cannot be an order reference")
    return reference, {n: (w if signed else abs(w)) / ref
                       for n, w in zip(sys.joint_names, sys.omega_nominal)}


def link_speed_ratio(model: GearTrain, link: str, ratio: dict) -> float:
    """A body's absolute speed ratio: the sum over the rotational joints between it and the
    root (parallel axes, as in a gear train), so that a gear on a hub spring or a compound
    idler's second gear turns with the shaft it sits on."""
    joints = model.bodies.joints if model.bodies is not None else model.joints
    by_child = {j.child: j for j in joints}
    total, current = 0.0, link
    for _ in range(len(by_child) + 1):
        joint = by_child.get(current)
        if joint is None:
            break
        if joint.is_rotational and joint.name in ratio:
            total += ratio[joint.name]
        current = joint.parent
    return abs(total)


def excitations(model: GearTrain, reference: str | None = None) -> list[Excitation]:
    """Every mesh's tooth order, the drive table's and each load's dominant orders, per
    revolution of ``reference`` (default: the drive's joint), from the nominal speed ratios.
    Time harmonics (a frequency, not an order) are left out."""
    from .orders import table_orders
    reference, signed = speed_ratios(model, reference, signed=True)
    ratio = {name: abs(r) for name, r in signed.items()}
    gears = {g.link: g for g in model.gears}
    out = []
    for mesh in model.meshes:
        out.append(Excitation(f"mesh {mesh.name} (tooth)", gears[mesh.gear_a].teeth
                              * link_speed_ratio(model, mesh.gear_a, signed), "mesh", mesh.name))
    for drive in model.drives:
        if drive.table is not None:
            for k, _ in table_orders(drive.table):
                out.append(Excitation(f"drive {drive.joint} x{k:g}", k * ratio[drive.joint],
                                      "drive", drive.joint))
    for load in model.loads:
        joint = load.angle_source
        if load.kind == "table":
            for k, _ in table_orders(load.table):
                out.append(Excitation(f"load {load.name} x{k:g}", k * ratio[joint], "load",
                                      load.name))
        elif load.kind == "harmonic":
            for h in load.harmonics:
                if not h.in_time:
                    out.append(Excitation(f"load {load.name} x{h.order:g}",
                                          h.order * ratio[joint], "load", load.name))
    return out


def excitation_orders(model: GearTrain, reference: str | None = None
                      ) -> list[tuple[str, float]]:
    """(name, order per revolution of ``reference``, default the drive) of each
    excitation (see ``excitations``)."""
    return [(e.name, e.order) for e in excitations(model, reference)]


def order_lines(items: list[Excitation], rtol: float = 1e-9) -> list[tuple[float, str, str]]:
    """One line per distinct order: (order, kind, label naming every excitation on it);
    meshes of one chain share their tooth-passing order, the six cylinders their gas order."""
    lines: list[list] = []
    for e in sorted(items, key=lambda e: (e.order, e.kind)):
        if lines and abs(e.order - lines[-1][0]) <= rtol * e.order and lines[-1][1] == e.kind:
            lines[-1][2].append(e.name.split(" ")[1])
        else:
            lines.append([e.order, e.kind, [e.name.split(" ")[1]]])
    out = []
    for order, kind, names in lines:
        plural = {"mesh": "meshes", "load": "loads", "drive": "drive"}[kind]
        shown = ", ".join(names[:3]) + (f" +{len(names) - 3}" if len(names) > 3 else "")
        out.append((float(order), kind, f"{plural if len(names) > 1 else kind} {shown}"))
    return out


def campbell_figure(model: GearTrain, speeds_rpm: np.ndarray, flank: Flank = "drive"):
    """The Campbell diagram's figure: one line f = order x speed / 60 per distinct order
    (meshes solid, loads dashed, drive dash-dotted, each its own colour and label) and the
    natural frequencies as horizontal dotted lines."""
    from .plots import LINE_STYLES, line_colours, pyplot
    plt = pyplot()
    result = modes(model, flank)
    lines = order_lines(excitations(model))
    speeds = np.asarray(speeds_rpm, float)
    fig, ax = plt.subplots(figsize=(12, 6.5))
    colours = line_colours()
    freqs = [result.frequencies_hz[i] for i in result.oscillating]
    lines_top = max([order * speeds.max() / 60.0 for order, *_ in lines], default=0.0)
    top = 1.15 * lines_top if lines_top > 0 else 1.05 * max(freqs + [1.0])
    for n, (order, kind, label) in enumerate(lines):
        ax.plot(speeds, order * speeds / 60.0, LINE_STYLES[kind], color=colours[n % len(colours)],
                lw=1.6 if kind == "drive" else 1.1, label=f"order {order:.4g}: {label}")
    for f in freqs:
        ax.axhline(f, color="0.4", lw=0.6, ls=":")
    above = sum(f > top for f in freqs)
    ax.set_ylim(0, top)
    ax.set_xlim(speeds.min(), speeds.max())
    ax.set_xlabel("drive speed (rpm)")
    ax.set_ylabel("frequency (Hz)")
    ax.set_title(f"{model.name}: Campbell diagram, {flank} flank; natural frequencies dotted "
                 f"({len(freqs) - above} shown, {above} above {top:.4g} Hz)", fontsize=10)
    ax.legend(fontsize=7, loc="center left", bbox_to_anchor=(1.01, 0.5))
    ax.grid(alpha=0.3)
    return fig


def campbell_plot(model: GearTrain, path, speeds_rpm: np.ndarray, flank: Flank = "drive"):
    """Natural frequencies against the excitation orders over drive speed (PNG)."""
    from .plots import save_figure
    return save_figure(campbell_figure(model, speeds_rpm, flank), path)


MODE_PANELS = 12


def mode_figure(result: Modes, count: int | None = MODE_PANELS):
    """Bar charts of the elastic mode shapes (kinetic-energy shares), the lowest ``count``
    (None: every one); the title says how many were left out."""
    from .plots import pyplot
    plt = pyplot()
    total = len(result.oscillating)
    idx = result.oscillating if count is None else result.oscillating[:count]
    names = list(result.joint_names)
    if not len(idx):
        fig, ax = plt.subplots(figsize=(8, 2), layout="constrained")
        ax.text(0.5, 0.5, "no elastic modes (the train moves only rigidly)", ha="center")
        ax.set_axis_off()
        return fig
    fig, axes = plt.subplots(len(idx), 1, figsize=(max(8, 0.18 * len(names) + 2),
                                                   1.6 * max(len(idx), 1) + 1.2),
                             squeeze=False, sharex=True, layout="constrained")
    for rank, (ax, i) in enumerate(zip(axes[:, 0], idx), start=1):
        share = result.shape_energy(i)
        ax.bar(range(len(names)), [share[n] for n in names], color="tab:blue")
        ax.set_title(f"mode {rank}: {result.frequencies_hz[i]:.5g} Hz, "
                     f"zeta {result.damping_ratios[i]:.3g}", fontsize=9, loc="left")
        ax.set_ylim(0, 1)
    axes[-1, 0].set_xticks(range(len(names)), names, rotation=90, fontsize=7)
    left = total - len(idx)
    shown = (f"all {total} elastic modes" if not left else
             f"the lowest {len(idx)} of {total} elastic modes ({left} above "
             f"{result.frequencies_hz[idx[-1]]:.4g} Hz left out)")
    fig.suptitle(f"mode shapes (kinetic-energy share per joint): {shown}", fontsize=10)
    return fig


def mode_plot(result: Modes, path, count: int | None = MODE_PANELS):
    """The mode shapes of ``mode_figure`` as a PNG."""
    from .plots import save_figure
    return save_figure(mode_figure(result, count), path)
