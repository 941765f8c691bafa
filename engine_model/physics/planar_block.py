"""The configuration-dependent block of the mass matrix: a planar tree of bodies.

A gear carrying pendulums (engine_model/absorber.py) is the one subtree of a gear train
whose mass matrix changes with the configuration. Its joints (bearing x, y, the gear's
rotation, the pivots) all move in the gear plane, so the block is the planar form of the
product of exponentials (Lynch & Park, Modern Robotics, 2017, sec. 4.1): joint j has the
planar twist xi_j = (omega, v_x, v_y) at q = 0 in world coordinates of the plane (omega:
the rotation rate about the plane's normal, +-1 for a revolute joint, 0 for a prismatic
one; v: the velocity of the point at the plane's origin), and the motion of its subtree is
P_j(q) = P_parent(q) exp(xi_j q_j). A body on joint j of mass m, centre of mass c0 (at
q = 0) and polar inertia I about it has the centre c = P_j(c0) and the Jacobian columns
col_i = v'_i + omega_i perp(c) for the joints i on its path, with the current twists
xi'_i = Ad(P_parent(i)) xi_i. Then (Lagrange, rigid bodies, planar: omega x I omega does
no work)
    M_b = sum m col^T col + I omega^T omega,   b = sum m col^T (J' v),   g = sum m col^T g
where J' v is the centre's acceleration at zero joint acceleration, from the twist's rate
dV_j/dt = dV_parent/dt + [V_parent, xi'_j] v_j (a planar bracket has no rotation part).

Arrays of one block of n joints (topological order, parents first): ``parent`` (n,) int,
the parent's index in the block or -1 (the fixed base); ``twist`` (n, 3); ``mass`` (n,),
``com`` (n, 2), ``inertia`` (n,): the bodies each joint carries (lumped, as Pinocchio
lumps them); ``gravity`` (2,) in the plane (m/s^2). ``planar_block`` is the numpy reference
(one state), ``planar_block_jit`` its compiled twin on flat arrays, ``block_solve`` /
``block_solve_jit`` the accelerations of the block's free joints.
"""
from __future__ import annotations

import math

import numpy as np

from .jit import compiled

__all__ = ["block_solve", "block_solve_jit", "planar_block", "planar_block_jit"]


def _perp(x: np.ndarray) -> np.ndarray:
    return np.stack([-x[..., 1], x[..., 0]], axis=-1)


def _rotate(angle: np.ndarray, x: np.ndarray) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.stack([c * x[..., 0] - s * x[..., 1], s * x[..., 0] + c * x[..., 1]], axis=-1)


def _dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return a[..., 0] * b[..., 0] + a[..., 1] * b[..., 1]


def planar_block(parent, twist, mass, com, inertia, gravity, q, v):
    """(M_b, b, g) of one block at joint coordinates ``q`` and velocities ``v`` (..., n):
    M_b (..., n, n), b and g (..., n); M_b a + b = Q + g is the block's part of the
    equations of motion."""
    q, v = np.asarray(q, float), np.asarray(v, float)
    n = q.shape[-1]
    shape = q.shape[:-1]
    psi = np.zeros(shape + (n,))          # P_j = (rotation psi, translation t)
    t = np.zeros(shape + (n, 2))
    xi = np.zeros(shape + (n, 3))         # current twists
    V = np.zeros(shape + (n, 3))          # twist of the subtree of j
    Vd = np.zeros(shape + (n, 2))         # its rate at zero acceleration (no rotation part)
    for j in range(n):
        p = parent[j]
        psi_p, t_p = (psi[..., p], t[..., p, :]) if p >= 0 else (0.0, np.zeros(2))
        V_p = V[..., p, :] if p >= 0 else np.zeros(3)
        Vd_p = Vd[..., p, :] if p >= 0 else np.zeros(2)
        w0, u = twist[j, 0], twist[j, 1:]
        xi[..., j, 0] = w0
        xi[..., j, 1:] = _rotate(psi_p, u) - w0 * _perp(t_p)
        if w0 != 0.0:                     # exp: a turn by w0 q about o = perp(u) / w0
            phi = w0 * q[..., j]
            o = _perp(u) / w0
            t_e = o - _rotate(phi, o)
        else:
            phi, t_e = 0.0, q[..., j, None] * u
        psi[..., j] = psi_p + phi
        t[..., j, :] = _rotate(psi_p, t_e) + t_p
        V[..., j, :] = V_p + xi[..., j, :] * v[..., j, None]
        bracket = V_p[..., 0, None] * _perp(xi[..., j, 1:]) - w0 * _perp(V_p[..., 1:])
        Vd[..., j, :] = Vd_p + bracket * v[..., j, None]
    M = np.zeros(shape + (n, n))
    b = np.zeros(shape + (n,))
    g = np.zeros(shape + (n,))
    for k in range(n):
        if mass[k] == 0.0 and inertia[k] == 0.0:
            continue
        c = _rotate(psi[..., k], com[k]) + t[..., k, :]
        W = V[..., k, 0, None]
        v_c = V[..., k, 1:] + W * _perp(c)
        a_c = Vd[..., k, :] + W * _perp(v_c)
        path = []
        i = k
        while i >= 0:
            path.append(i)
            i = parent[i]
        cols = {i: xi[..., i, 1:] + xi[..., i, 0, None] * _perp(c) for i in path}
        for i in path:
            for l in path:
                M[..., i, l] += (mass[k] * _dot(cols[i], cols[l])
                                 + inertia[k] * xi[..., i, 0] * xi[..., l, 0])
            b[..., i] += mass[k] * _dot(cols[i], a_c)
            g[..., i] += mass[k] * _dot(cols[i], gravity)
    return M, b, g


def block_solve(M, r, free):
    """Accelerations of the block's free joints (bool mask ``free``) from M_b and the
    right-hand side r (whose driven entries are already the driven accelerations): solves
    M_ff a_f = r_f - M_fp a_p and returns the block's accelerations."""
    a = np.array(r, float)
    p = ~free
    a[free] = np.linalg.solve(M[np.ix_(free, free)], r[free] - M[np.ix_(free, p)] @ a[p])
    return a


@compiled(inline=True)
def planar_block_jit(n, parent, twist, mass, com, inertia, gx, gy, q, v, M, b, g, s):
    """planar_block on flat arrays: twist (3n), com (2n), M (n n) out, b, g (n) out;
    ``s`` scratch of 12 n. Same operations in the same order as the reference."""
    # scratch rows: psi, tx, ty, xi (3), V (3), Vd (2), then the path marks
    for j in range(n):
        p = parent[j]
        psi_p = 0.0
        tpx = 0.0
        tpy = 0.0
        V0 = 0.0
        V1 = 0.0
        V2 = 0.0
        D1 = 0.0
        D2 = 0.0
        if p >= 0:
            psi_p = s[p]
            tpx = s[n + p]
            tpy = s[2 * n + p]
            V0 = s[6 * n + p]
            V1 = s[7 * n + p]
            V2 = s[8 * n + p]
            D1 = s[9 * n + p]
            D2 = s[10 * n + p]
        w0 = twist[3 * j]
        ux = twist[3 * j + 1]
        uy = twist[3 * j + 2]
        cp = math.cos(psi_p)
        sp = math.sin(psi_p)
        x1 = (cp * ux - sp * uy) - w0 * (-tpy)
        x2 = (sp * ux + cp * uy) - w0 * tpx
        if w0 != 0.0:
            phi = w0 * q[j]
            ox = -uy / w0
            oy = ux / w0
            cf = math.cos(phi)
            sf = math.sin(phi)
            ex = ox - (cf * ox - sf * oy)
            ey = oy - (sf * ox + cf * oy)
        else:
            phi = 0.0
            ex = q[j] * ux
            ey = q[j] * uy
        s[j] = psi_p + phi
        s[n + j] = (cp * ex - sp * ey) + tpx
        s[2 * n + j] = (sp * ex + cp * ey) + tpy
        s[3 * n + j] = w0
        s[4 * n + j] = x1
        s[5 * n + j] = x2
        s[6 * n + j] = V0 + w0 * v[j]
        s[7 * n + j] = V1 + x1 * v[j]
        s[8 * n + j] = V2 + x2 * v[j]
        s[9 * n + j] = D1 + (V0 * (-x2) - w0 * (-V2)) * v[j]
        s[10 * n + j] = D2 + (V0 * x1 - w0 * V1) * v[j]
    for i in range(n * n):
        M[i] = 0.0
    for i in range(n):
        b[i] = 0.0
        g[i] = 0.0
    for k in range(n):
        m = mass[k]
        inr = inertia[k]
        if m == 0.0 and inr == 0.0:
            continue
        ck = math.cos(s[k])
        sk = math.sin(s[k])
        cx = (ck * com[2 * k] - sk * com[2 * k + 1]) + s[n + k]
        cy = (sk * com[2 * k] + ck * com[2 * k + 1]) + s[2 * n + k]
        W = s[6 * n + k]
        vcx = s[7 * n + k] + W * (-cy)
        vcy = s[8 * n + k] + W * cx
        acx = s[9 * n + k] + W * (-vcy)
        acy = s[10 * n + k] + W * vcx
        i = k
        while i >= 0:
            wi = s[3 * n + i]
            colx = s[4 * n + i] + wi * (-cy)
            coly = s[5 * n + i] + wi * cx
            l = k
            while l >= 0:
                wl = s[3 * n + l]
                clx = s[4 * n + l] + wl * (-cy)
                cly = s[5 * n + l] + wl * cx
                M[i * n + l] += m * (colx * clx + coly * cly) + inr * wi * wl
                l = parent[l]
            b[i] += m * (colx * acx + coly * acy)
            g[i] += m * (colx * gx + coly * gy)
            i = parent[i]
    return 0


@compiled(inline=True)
def block_solve_jit(n, M, r, free, L):
    """block_solve on flat arrays: r (n) in, the accelerations out in r; ``free`` (n) bool;
    ``L`` scratch of n n. Cholesky of M_ff (positive definite: a mass matrix)."""
    for i in range(n):                    # r_f - M_fp a_p
        if free[i]:
            for j in range(n):
                if not free[j]:
                    r[i] -= M[i * n + j] * r[j]
    for i in range(n):
        if not free[i]:
            continue
        for j in range(i + 1):
            if not free[j]:
                continue
            acc = M[i * n + j]
            for k in range(j):
                if free[k]:
                    acc -= L[i * n + k] * L[j * n + k]
            if i == j:
                L[i * n + i] = math.sqrt(acc)
            else:
                L[i * n + j] = acc / L[j * n + j]
    for i in range(n):                    # L y = r_f
        if free[i]:
            acc = r[i]
            for k in range(i):
                if free[k]:
                    acc -= L[i * n + k] * r[k]
            r[i] = acc / L[i * n + i]
    for i in range(n - 1, -1, -1):        # L^T a = y
        if free[i]:
            acc = r[i]
            for k in range(i + 1, n):
                if free[k]:
                    acc -= L[k * n + i] * r[k]
            r[i] = acc / L[i * n + i]
    return 0
