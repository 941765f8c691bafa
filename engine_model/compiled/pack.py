"""From a `System` to the two flat buffers the compiled kernels read (layout.py).

All the model's arrays go into one float64 buffer F and one int64 buffer I whose header
says where each field starts (layout.FLOAT_FIELDS, layout.INT_FIELDS): a compiled call
then passes two array references instead of a tuple of fifty (whose reference counting
cost more than the physics), and one compiled specialisation serves every model.

Sparse where the physics is sparse: a contact element's Jacobian row touches the few joints
of its two gears, and the mass matrix of a chain of gears on bearings is block-diagonal, so
rows are kept as CSR triples (``*_ptr``, ``*_idx``, ``*_val``) of their non-zero entries
and one right-hand side costs O(non-zeros), not O(nv^2). Exact zeros are the only entries
dropped, so every sum is the dense sum without its ``+ 0`` terms.

Periodic tables (loads, drive speeds, cams, stiffness variation) are concatenated: table
``i`` has ``tab_nint[i]`` intervals, knots from ``tab_kstart[i]`` (within ``tab_knots``) and
coefficients of interval ``c = tab_cstart[i] + k`` at ``tab_coef[4 c: 4 c + 4]``, highest
power first as in tables.py. Harmonics are rows of 4 (order or Hz, amplitude, phase,
in_time) at ``harm[4 r: 4 r + 4]``. In a run-up a drive's or load's {rpm} table is one
table per speed of ``speed_grid``, consecutive from its ``*_tab`` (``*_ntab`` of them).
"""
from __future__ import annotations

import numpy as np

from ..system import System
from . import layout


def _f(a) -> np.ndarray:
    return np.ascontiguousarray(np.asarray(a, dtype=np.float64).reshape(-1))


def _i(a) -> np.ndarray:
    return np.ascontiguousarray(np.asarray(a, dtype=np.int64).reshape(-1))


def _b(a) -> np.ndarray:
    return np.ascontiguousarray(np.asarray(a, dtype=np.bool_).reshape(-1))


def _csr(matrix: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Row pointers, column indices and values of the non-zero entries of ``matrix``."""
    matrix = np.asarray(matrix, float)
    ptr, idx, val = [0], [], []
    for row in matrix:
        nz = np.flatnonzero(row != 0.0)
        idx.extend(nz.tolist())
        val.extend(row[nz].tolist())
        ptr.append(len(idx))
    return _i(ptr), _i(idx), _f(val)


class _Tables:
    def __init__(self):
        self.nint, self.kstart, self.cstart, self.knots, self.coef = [], [], [], [], []
        self._k = self._c = 0

    def add(self, knots, coefficients) -> int:
        if knots is None:
            return -1
        knots = np.asarray(knots, float)
        coefficients = np.asarray(coefficients, float).reshape(4, -1)
        n = len(knots) - 1
        if coefficients.shape[1] != n:
            raise ValueError("a periodic table needs one coefficient column per interval")
        self.nint.append(n)
        self.kstart.append(self._k)
        self.cstart.append(self._c)
        self.knots.append(knots)
        self.coef.append(coefficients)
        self._k += n + 1
        self._c += n
        return len(self.nint) - 1

    def arrays(self):
        knots = np.concatenate(self.knots) if self.knots else np.zeros(0)
        coef = np.hstack(self.coef) if self.coef else np.zeros((4, 0))
        return (_i(self.nint), _i(self.kstart), _i(self.cstart), _f(knots),
                np.ascontiguousarray(coef, dtype=np.float64))


def pack(sys: System) -> tuple[np.ndarray, np.ndarray]:
    """The arrays of ``sys`` for the compiled kernels (a constant mass matrix, or one whose
    varying blocks are planar trees: ``sys.mass_blocks``)."""
    if not sys.constant_mass and sys.mass_blocks is None:
        raise ValueError(f"the compiled kernels need a constant mass matrix or planar varying "
                         f"blocks: {sys.mass_blocks_note}")
    nv, nm = sys.nv, sys.nmesh
    block_f, block_i, in_block = _blocks(sys)
    tables = _Tables()
    drive_dof = _i(sys.drive_dof)
    if len(drive_dof):
        free = _i(sys.free_dof)
        minv = sys.free_mass_inverse
        mfp = sys.free_drive_mass
        mp = np.asarray(sys.mass_matrix)[:, drive_dof].T           # (ndrive, nv)
    else:
        free = _i(np.arange(nv))
        minv = sys.mass_inverse
        mfp = np.zeros((nv, 0))
        mp = np.zeros((0, nv))
    # the varying blocks' entries (M at q0 is block-diagonal) go: dynamics.mass_blocks
    # solves them per evaluation
    minv = np.where(in_block[free][:, None] | in_block[free][None, :], 0.0,
                    np.asarray(minv).reshape(len(free), len(free)))
    mfp = np.where(in_block[free][:, None] | in_block[drive_dof][None, :], 0.0,
                   np.asarray(mfp).reshape(len(free), len(drive_dof)))
    mp = np.where(in_block[drive_dof][:, None] | in_block[None, :], 0.0,
                  np.asarray(mp).reshape(len(drive_dof), nv))
    minv_ptr, minv_idx, minv_val = _csr(minv)
    mfp_ptr, mfp_idx, mfp_val = _csr(mfp)
    mp_ptr, mp_idx, mp_val = _csr(mp)
    g_ptr, g_idx, g_val = _csr(np.asarray(sys.mesh_jacobian).reshape(nm, nv))
    gb_ptr, gb_idx, gb_val = _csr(np.asarray(sys.mesh_jacobian_back).reshape(nm, nv))
    half = _f(sys.mesh_half_backlash)
    two = _b(sys.mesh_two_sided)
    margin = np.where(two, 0.05 * half, 1e-3 * np.maximum(half, 1e-6))

    cam_tab = [tables.add(sys.mesh_cam_knots[j], sys.mesh_cam_coefficients[j])
               if sys.mesh_cam_dof[j] >= 0 else -1 for j in range(nm)]
    kvar_tab = [tables.add(sys.mesh_kvar_knots[j], sys.mesh_kvar_coefficients[j])
                if sys.mesh_kvar_dof[j] >= 0 else -1 for j in range(nm)]
    nload = len(sys.load_names)
    ngrid = len(sys.speed_grid) if len(sys.speed_grid) > 1 else 0

    def per_speed(tables_by_speed, knots, coefficients):
        """(first table, how many): the grid's tables of a run-up, or the one table."""
        if ngrid and tables_by_speed is not None:
            first = tables.add(*tables_by_speed[0])
            for k, c in tables_by_speed[1:]:
                tables.add(k, c)
            return first, ngrid
        return tables.add(knots, coefficients), 1
    load_speed = sys.load_speed_tables or (None,) * nload
    drive_speed = sys.drive_speed_tables or (None,) * len(drive_dof)
    load_tab, load_ntab = map(list, zip(*[
        per_speed(load_speed[l], sys.load_knots[l], sys.load_coefficients[l])
        if sys.load_kind[l] == 1 else (-1, 1) for l in range(nload)])) if nload else ([], [])
    harm_ptr, harm = [0], []
    for l in range(nload):
        rows = np.asarray(sys.load_harmonics[l], float).reshape(-1, 4) \
            if sys.load_kind[l] == 2 else np.zeros((0, 4))
        harm.extend(rows.tolist())
        harm_ptr.append(len(harm))
    drive_tab, drive_ntab = map(list, zip(*[
        per_speed(drive_speed[p], k, c) if k is not None else (-1, 1)
        for p, (k, c) in enumerate(zip(sys.drive_knots, sys.drive_coefficients))])) \
        if len(drive_dof) else ([], [])
    angle_dof = getattr(sys, "load_angle_dof", None)
    if angle_dof is None:
        angle_dof = sys.load_dof
    tab_nint, tab_kstart, tab_cstart, tab_knots, tab_coef = tables.arrays()
    journal_of = np.full(nm, -1, np.int64)
    journal_of[sys.journal_element] = np.arange(len(sys.journal_element))
    fields = dict(
        q0=_f(sys.q0), omega=_f(sys.omega_nominal),
        gravity=_f(np.where(in_block, 0.0, sys.gravity_force)),
        free_dof=free, minv_ptr=minv_ptr, minv_idx=minv_idx, minv_val=minv_val,
        mfp_ptr=mfp_ptr, mfp_idx=mfp_idx, mfp_val=mfp_val,
        mp_ptr=mp_ptr, mp_idx=mp_idx, mp_val=mp_val,
        g_ptr=g_ptr, g_idx=g_idx, g_val=g_val, gb_ptr=gb_ptr, gb_idx=gb_idx, gb_val=gb_val,
        offset=_f(sys.mesh_offset), offset_back=_f(sys.mesh_offset_back),
        drift=_f(sys.mesh_drift), drift_back=_f(sys.mesh_drift_back),
        stiffness=_f(sys.mesh_stiffness), damping=_f(sys.mesh_damping), half=half,
        law=_i(sys.mesh_law), switching=_b(sys.mesh_switching), two_sided=two,
        margin=_f(margin),
        cam_dof=_i(sys.mesh_cam_dof), cam_scale=_f(sys.mesh_cam_scale),
        cam_phase=_f(sys.mesh_cam_phase), cam_tab=_i(cam_tab),
        kvar_dof=_i(sys.mesh_kvar_dof), kvar_tab=_i(kvar_tab),
        spring_dof=_i(sys.spring_dof), spring_k=_f(sys.spring_stiffness),
        spring_c=_f(sys.spring_damping), spring_p=_f(sys.spring_preload),
        load_dof=_i(sys.load_dof), load_angle_dof=_i(angle_dof), load_kind=_i(sys.load_kind),
        load_torque=_f(sys.load_torque), load_scale=_f(sys.load_scale),
        load_phase=_f(sys.load_phase), load_tab=_i(load_tab), harm_ptr=_i(harm_ptr),
        harm=np.asarray(harm, float).reshape(-1),
        drive_dof=drive_dof, drive_speed=_f(sys.drive_speed), drive_scale=_f(sys.drive_scale),
        drive_tab=_i(drive_tab),
        tab_nint=tab_nint, tab_kstart=tab_kstart, tab_cstart=tab_cstart, tab_knots=tab_knots,
        tab_rate=tab_nint / (tab_knots[tab_kstart + tab_nint] - tab_knots[tab_kstart])
        if len(tab_nint) else np.zeros(0),
        tab_coef=np.ascontiguousarray(tab_coef.T).reshape(-1),
        damping_apart=_f(sys.mesh_damping_in_backlash), drive_flank=_b(sys.mesh_drive_flank),
        journal=_f(np.column_stack([sys.journal_clearance, sys.journal_viscosity,
                                    sys.journal_length, sys.journal_diameter,
                                    sys.journal_eccentricity_limit])),
        journal_dof=_i(np.column_stack([sys.journal_x_dof, sys.journal_y_dof,
                                        sys.journal_rotation_dof])),
        journal_of=_i(journal_of),
        ramp=_f(sys.ramp), speed_grid=_f(sys.speed_grid if ngrid else []),
        drive_ntab=_i(drive_ntab), load_ntab=_i(load_ntab), block_f=block_f, block_i=block_i)
    counts = [nv, nm, len(free), len(drive_dof), len(sys.spring_dof), nload,
              int(np.sum(tab_nint)), ngrid, len(sys.journal_element)]
    return flatten(fields, counts)


def _blocks(sys: System) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """layout.py's block_f and block_i fields of ``sys.mass_blocks``, and a bool per joint:
    in a varying block."""
    in_block = np.zeros(sys.nv, bool)
    blocks = None if sys.constant_mass else sys.mass_blocks
    if blocks is None:
        return np.zeros(0), _i([0]), in_block
    in_block[blocks.dof] = True
    drive_of = np.full(sys.nv, -1)
    drive_of[sys.drive_dof] = np.arange(len(sys.drive_dof))
    block_i = _i(np.concatenate([[blocks.count], blocks.ptr, blocks.dof, blocks.parent,
                                 drive_of[blocks.dof]]))
    block_f = _f(np.concatenate([_f(blocks.twist), _f(blocks.com), blocks.mass,
                                 blocks.inertia, _f(blocks.gravity)]))
    return block_f, block_i, in_block


def flatten(fields: dict, counts: list[int]) -> tuple[np.ndarray, np.ndarray]:
    """The two buffers (F float64, I int64) of layout.py's layout."""
    floats = [np.asarray(fields[name], np.float64).reshape(-1) for name in layout.FLOAT_FIELDS]
    ints = [np.asarray(fields[name]).astype(np.int64).reshape(-1) for name in layout.INT_FIELDS]
    header = np.zeros(layout.N_HEADER, np.int64)
    header[:len(counts)] = counts
    start = 0
    for k, a in enumerate(floats):
        header[layout.HEADER + k] = start
        start += len(a)
    start = layout.N_HEADER
    for k, a in enumerate(ints):
        header[layout.HEADER + len(floats) + k] = start
        start += len(a)
    F = np.ascontiguousarray(np.concatenate(floats + [np.zeros(1)]))
    I = np.ascontiguousarray(np.concatenate([header] + ints))
    return F, I
