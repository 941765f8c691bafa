"""The impact flashes the viewer draws: each tooth impact's strength (its impulse from
``engine_model.rattle``, else its entry momentum), the flash's intensity from it, and the
flash of every mesh and flank at every frame, decaying after the impact."""
from __future__ import annotations

import math

import numpy as np

from ..errors import EngineModelError
from ..model import GearTrain
from ..run import Run

FLANK_COLOURS = {"drive": 0xff4a1c, "back": 0x1cd8ff}
FLASH_DECAY_WALL = 0.15                 # s of screen time for a flash to fall to 1/e
FLASH_FLOOR = 0.2                       # weakest impact still flashes at 20 % intensity
FLASH_CUTOFF = 0.03                     # below this intensity the flash is hidden


def effective_masses(train: GearTrain) -> np.ndarray:
    """m_eff = 1 / (G_f M_ff^-1 G_f^T) of each mesh along its line of action (kg), over the
    joints that are free (not driven); inf where no free joint moves the mesh."""
    from ..system import build_system
    sys = build_system(train)
    free = sys.free_dof
    out = np.full(sys.nmesh, np.inf)
    for j in range(sys.nmesh):
        g = sys.mesh_jacobian[j, free]
        inv = float(g @ sys.free_mass_inverse @ g)
        if inv > 0:
            out[j] = 1.0 / inv
    return out


def impact_impulses(run: Run, mesh: str, window: tuple[float, float]):
    """(t, flank +1/-1, impulse N s, "impulse") of the impacts of ``mesh`` in ``window``: the
    integral of |F| over each impact's first contact (``engine_model.rattle.impacts``), or
    None where that module is missing or cannot treat the run."""
    try:
        from .. import rattle
        found = rattle.impacts(run, mesh, window=window)
    except (ImportError, AttributeError, EngineModelError):
        return None
    return (np.asarray(found.t, float), np.asarray(found.flank, int),
            np.asarray(found.impulse, float), "impulse")


def impact_momenta(run: Run, mesh: str, window: tuple[float, float], effective_mass: float):
    """(t, flank, m_eff |d'| N s, "momentum"): the entry momentum of each impact, with m_eff
    the mesh's effective mass along its line of action (1 kg where it has none)."""
    ev = run.contact_events(mesh)
    hit = ev.is_impact & (ev.t >= window[0]) & (ev.t <= window[1])
    m_eff = effective_mass if math.isfinite(effective_mass) else 1.0
    return (ev.t[hit], ev.after[hit].astype(int), np.abs(ev.velocity[hit]) * m_eff,
            "momentum")


def flash_strength(strength: np.ndarray, reference: float) -> np.ndarray:
    """Flash intensity 0.2 .. 1 of impacts of ``strength`` (N s): sqrt(strength /
    reference), so that the flash's size follows the impulse over a wide range, and at least
    0.2 so that every impact shows; ``reference`` is the strongest impact in the window."""
    strength = np.asarray(strength, float)
    if not reference > 0:
        return np.full(strength.shape, FLASH_FLOOR)
    return np.clip(np.sqrt(np.maximum(strength, 0.0) / reference), FLASH_FLOOR, 1.0)


def flash_intensity(t_frames: np.ndarray, t_impacts: np.ndarray, strength: np.ndarray,
                    decay: float) -> np.ndarray:
    """max_k strength_k exp(-(t - t_k) / decay) over the impacts k at or before each frame
    time t (0 where none); strengths 0..1, decay in s of run time."""
    out = np.zeros(len(t_frames))
    for tk, sk in zip(t_impacts, strength):
        after = t_frames >= tk
        value = sk * np.exp(-(t_frames[after] - tk) / decay)
        out[after] = np.maximum(out[after], value)
    return out


def impact_flashes(run: Run, train: GearTrain, t_frames: np.ndarray, slowdown: float
                   ) -> tuple[np.ndarray, float, int, str]:
    """(flash (nframes, nmesh, 2) intensity 0..1 per [drive, back] flank, reference strength
    N s, impacts inside the frames' window, "impulse" or "momentum"): a flash decays to 1/e
    in FLASH_DECAY_WALL s of clip time, so impacts shortly before the window reach into it."""
    t0, t1 = float(t_frames[0]), float(t_frames[-1])
    decay = FLASH_DECAY_WALL / slowdown
    t_lo = max(t0 - 5 * decay, float(run.t[0]))       # flashes that reach into the window
    masses = None
    events, sources = [], set()
    for j, mesh in enumerate(train.meshes):
        if mesh.name not in run.mesh_names:
            continue
        found = impact_impulses(run, mesh.name, (t_lo, t1))
        if found is None:
            if masses is None:
                masses = effective_masses(train)
            found = impact_momenta(run, mesh.name, (t_lo, t1), float(masses[j]))
        t_imp, flank, strength, source = found
        sources.add(source)
        events.append((j, t_imp, flank, strength))
    inside = [s[t >= t0] for _, t, _, s in events]
    reference = max((float(s.max()) for s in inside if len(s)), default=0.0)
    flash = np.zeros((len(t_frames), len(train.meshes), 2))
    for j, t_imp, flank, strength in events:
        rel = flash_strength(strength, reference)
        for f, sign in enumerate((1, -1)):
            pick = flank == sign
            flash[:, j, f] = flash_intensity(t_frames, t_imp[pick], rel[pick], decay)
    flash[flash < FLASH_CUTOFF] = 0.0
    source = "momentum" if "momentum" in sources else "impulse"
    return flash, reference, int(sum(len(s) for s in inside)), source
