"""The compiled kinematics and right-hand side of a packed model (layout.py): tables and
the drive clock, joint and element motion with the cam lifts, journal films, the varying
mass blocks, and ``rhs``, rhs.py's batch path line by line. The force laws are the physics'
compiled twins (``*_jit``), inlined."""
from __future__ import annotations

import numpy as np
from numba import njit

from ..physics.contact import (backlash_damping_force_jit, cam_lift_jit,
                               contact_dissipated_power_jit, contact_force_jit,
                               stiffness_variation_force_jit)
from ..physics.journal import film_force_jit, journal_deflection_jit
from ..physics.loads import (drive_motion_jit, harmonic_value_jit, ramp_clock_jit, speed_blend_jit,
                             speed_weight_jit)
from ..physics.planar_block import block_solve_jit, planar_block_jit
from ..physics.tables import periodic_spline_jit
from .layout import (BLOCK_F, BLOCK_I, CAM_DOF, CAM_PHASE, CAM_SCALE, CAM_TAB, DAMPING,
                     DAMPING_APART, DRIFT, DRIFT_BACK, DRIVE_DOF, DRIVE_NTAB, DRIVE_SCALE,
                     DRIVE_SPEED, DRIVE_TAB, FREE_DOF, G_IDX, G_PTR, G_VAL, GB_IDX, GB_PTR, GB_VAL,
                     GRAVITY, HALF, HARM, HARM_PTR, JOURNAL, JOURNAL_DOF, JOURNAL_FLOATS,
                     JOURNAL_OF, KVAR_DOF, KVAR_TAB, LAW, LOAD_ANGLE_DOF, LOAD_DOF, LOAD_KIND,
                     LOAD_NTAB, LOAD_PHASE, LOAD_SCALE, LOAD_TAB, LOAD_TORQUE, MFP_IDX, MFP_PTR,
                     MFP_VAL, MINV_IDX, MINV_PTR, MINV_VAL, MP_IDX, MP_PTR, MP_VAL, NDRIVE, NFREE,
                     NGRID, NJOURNAL, NLOAD, NMESH, nn, NSPRING, NV, OFFSET, OFFSET_BACK, OMEGA,
                     Q0, RAMP, SPEED_GRID, SPRING_C, SPRING_DOF, SPRING_K, SPRING_P, STIFFNESS,
                     TAB_COEF, TAB_CSTART, TAB_KNOTS, TAB_KSTART, TAB_NINT, TAB_RATE, W_A, W_AP,
                     W_CS, W_D, W_DN, W_DS, W_DT, W_F, W_FG, W_FS, W_GQ, W_KFS, W_Q, W_R, W_RF,
                     W_V)


# --- tables ----------------------------------------------------------------------------
@njit(cache=True, error_model="numpy", inline="always")
def spline(F, I, tab, theta):
    """Value and slope of periodic table ``tab`` at ``theta`` (physics.tables)."""
    n = I[nn(I[TAB_NINT] + tab)]
    ks = I[TAB_KNOTS] + I[nn(I[TAB_KSTART] + tab)]
    cs = I[TAB_COEF] + 4 * I[nn(I[TAB_CSTART] + tab)]
    return periodic_spline_jit(F, ks, n, F, cs, F[nn(I[TAB_RATE] + tab)], theta)


@njit(cache=True, error_model="numpy", inline="always")
def speed_spline(F, I, tab, ntab, g, alpha, theta):
    """Value, slope and dvalue/dalpha of a table given per speed of the run-up's grid
    (``ntab`` tables from ``tab``; g, alpha from speed_weight_jit), or of one table."""
    value, slope = spline(F, I, tab + (g if ntab > 1 else 0), theta)
    if ntab < 2:
        return value, slope, 0.0
    value_next, slope_next = spline(F, I, tab + g + 1, theta)
    blended, blended_slope = speed_blend_jit(value, slope, value_next, slope_next, alpha)
    return blended, blended_slope, value_next - value


@njit(cache=True, error_model="numpy", inline="always")
def clock(F, I, t):
    """The ramp at t (physics.loads): nominal time, speed ratio, its rate, grid interval,
    weight and dweight/dt."""
    o = I[RAMP]
    tau, r, rate = ramp_clock_jit(F[o], F[o + 1], F[o + 2], t)
    g, alpha, per_rpm = speed_weight_jit(F, I[SPEED_GRID], I[NGRID], F[o + 3] * r)
    return tau, r, rate, g, alpha, per_rpm * F[o + 3] * rate


# --- kinematics and the right-hand side -------------------------------------------------
@njit(cache=True, error_model="numpy", inline="always")
def joint_motion(F, I, t, x, w):
    """q and v of every joint into the work rows W_Q, W_V (drives follow their tables), and
    each drive's table value, slope in angle and dvalue/dalpha at its angle into W_DT,
    W_DS, W_DN (for its acceleration in rhs); returns the clock at t (`clock`)."""
    nv = I[NV]
    oq0 = I[Q0]
    om = I[OMEGA]
    tau, r, rate, g, alpha, alpha_rate = clock(F, I, t)
    for i in range(nv):
        w[W_Q, nn(i)] = F[nn(oq0 + i)] + F[nn(om + i)] * tau + x[nn(i)]
        w[W_V, nn(i)] = F[nn(om + i)] * r + x[nn(nv + i)]
    odof, otab, ontab = I[DRIVE_DOF], I[DRIVE_TAB], I[DRIVE_NTAB]
    ospeed, oscale = I[DRIVE_SPEED], I[DRIVE_SCALE]
    for p in range(I[NDRIVE]):
        dof = I[odof + p]
        value, slope, step = 0.0, 0.0, 0.0
        tab = I[otab + p]
        if tab >= 0:
            value, slope, step = speed_spline(F, I, tab, I[ontab + p], g, alpha, w[W_Q, dof])
        speed, _ = drive_motion_jit(F[ospeed + p], F[oscale + p], value, 0.0, r, 0.0, 0.0)
        w[W_V, dof] = speed
        w[W_DT, p] = value
        w[W_DS, p] = slope
        w[W_DN, p] = step
    return tau, r, rate, g, alpha, alpha_rate


@njit(cache=True, error_model="numpy", inline="always")
def flank_row(F, I, j, back):
    """Where element j's Jacobian row on one flank lives (the CSR pointer, index and value
    offsets) and its deflection's offset (m) and drift (m/s): d = G_j x + offset + drift t."""
    if back:
        return (I[GB_PTR], I[GB_IDX], I[GB_VAL], F[I[OFFSET_BACK] + j],
                F[I[DRIFT_BACK] + j])
    return I[G_PTR], I[G_IDX], I[G_VAL], F[I[OFFSET] + j], F[I[DRIFT] + j]


@njit(cache=True, error_model="numpy", inline="always")
def mesh_fields(I):
    """The field offsets element_motion reads, read once per pass over the elements (a
    store into w may alias I for the compiler, which then reloads them per element)."""
    return (I[G_PTR], I[G_IDX], I[G_VAL], I[GB_PTR], I[GB_IDX], I[GB_VAL], I[OFFSET],
            I[OFFSET_BACK], I[DRIFT], I[DRIFT_BACK], I[CAM_DOF], I[CAM_TAB], I[CAM_PHASE],
            I[CAM_SCALE], I[JOURNAL_OF], I[JOURNAL_DOF])


@njit(cache=True, error_model="numpy", inline="always")
def element_motion(F, I, o, j, back, t, x, w):
    """Deflection, rate and cam slope of contact element j on one flank at nominal time t
    (joint_motion must have filled W_Q, W_V for the same time and x; o: mesh_fields), and
    the flank's Jacobian row: its CSR index and value offsets and entries start .. stop."""
    if back:
        ptr, idx, val, offset, drift = o[3], o[4], o[5], F[nn(o[7] + j)], F[nn(o[9] + j)]
    else:
        ptr, idx, val, offset, drift = o[0], o[1], o[2], F[nn(o[6] + j)], F[nn(o[8] + j)]
    start = I[nn(ptr + j)]
    stop = I[nn(ptr + j + 1)]
    d = 0.0
    rate = 0.0
    for k in range(start, stop):
        i = nn(I[nn(idx + k)])
        g = F[nn(val + k)]
        d += x[i] * g
        rate += w[W_V, i] * g
    d = d + offset + drift * t
    slope = 0.0
    cam = I[nn(o[10] + j)]
    if cam >= 0:
        value, s = spline(F, I, I[nn(o[11] + j)], w[W_Q, nn(cam)] - F[nn(o[12] + j)])
        lift, slope, extra = cam_lift_jit(F[nn(o[13] + j)], value, s, w[W_V, nn(cam)])
        d += lift
        rate += extra
    journal = I[nn(o[14] + j)]
    if journal >= 0:                           # a journal's dry contact: d = e
        jx = I[o[15] + 3 * journal]
        jy = I[o[15] + 3 * journal + 1]
        e, e_rate, _, _ = journal_deflection_jit(w[W_Q, jx], w[W_Q, jy], w[W_V, jx],
                                                 w[W_V, jy])
        d += e
        rate += e_rate
    return d, rate, slope, idx, val, start, stop


@njit(cache=True, error_model="numpy")
def kinematics(F, I, t, x, w, out):
    """out[0] d, out[1] d_back, out[2] rate, out[3] rate_back of every element (rhs.py
    `kinematics`)."""
    tau = joint_motion(F, I, t, x, w)[0]
    o = mesh_fields(I)
    for j in range(I[NMESH]):
        for flank in range(2):                 # 0 drive, 1 back
            d, r, _, _, _, _, _ = element_motion(F, I, o, j, flank == 1, tau, x, w)
            out[flank, j] = d
            out[2 + flank, j] = r


@njit(cache=True, error_model="numpy")
def kinematics_after_rhs(F, I, state, t, x, w, out):
    """`kinematics` at (t, x) right after ``rhs(F, I, state, t, x, ., w)``, bit for bit:
    that evaluation left W_Q, W_V (joint_motion at t, x) and each element's acting flank's
    deflection and rate (W_D, W_R, element_motion) in w, from the same arithmetic on the
    same arguments, so only the other flank is computed."""
    tau = clock(F, I, t)[0]
    o = mesh_fields(I)
    for j in range(I[NMESH]):
        back = state[j] < 0                    # the flank rhs evaluated (element_motion)
        acting = 1 if back else 0
        out[acting, j] = w[W_D, j]
        out[2 + acting, j] = w[W_R, j]
        d, r, _, _, _, _, _ = element_motion(F, I, o, j, not back, tau, x, w)
        out[1 - acting, j] = d
        out[3 - acting, j] = r


@njit(cache=True, error_model="numpy")
def element_accelerations(F, I, w, out):
    """out[0] d'', out[1] d''_back of every element from the joint accelerations W_A of the
    last rhs (rhs.py `element_accelerations`); NaN where a cam or journal term makes d
    nonlinear in q."""
    for j in range(I[NMESH]):
        if I[I[CAM_DOF] + j] >= 0 or I[I[JOURNAL_OF] + j] >= 0:
            out[0, j] = np.nan
            out[1, j] = np.nan
            continue
        for flank in range(2):
            ptr, idx, val, _, _ = flank_row(F, I, j, flank == 1)
            acc = 0.0
            for k in range(I[ptr + j], I[ptr + j + 1]):
                acc += w[W_A, I[idx + k]] * F[val + k]
            out[flank, j] = acc


@njit(cache=True, error_model="numpy", inline="always")
def journal_forces(F, I, w):
    """The journals' dry contact (element force W_F along -e_r) and oil film on their x, y
    joints into W_GQ (rhs.py `RightHandSide.forces`); returns the film's power -F . v."""
    p_film = 0.0
    oj, odof = I[JOURNAL], I[JOURNAL_DOF]
    for j in range(I[NMESH]):
        journal = I[I[JOURNAL_OF] + j]
        if journal < 0:
            continue
        jx = I[odof + 3 * journal]
        jy = I[odof + 3 * journal + 1]
        x, y, vx, vy = w[W_Q, jx], w[W_Q, jy], w[W_V, jx], w[W_V, jy]
        _, _, ux, uy = journal_deflection_jit(x, y, vx, vy)
        fx = 0.0
        fy = 0.0
        f = oj + JOURNAL_FLOATS * journal
        if F[f + 1] != 0.0:
            fx, fy = film_force_jit(x, y, vx, vy, w[W_V, I[odof + 3 * journal + 2]], F[f + 1],
                                    F[f + 2], F[f + 3], F[f], F[f + 4])
        w[W_GQ, jx] += fx - w[W_F, j] * ux
        w[W_GQ, jy] += fy - w[W_F, j] * uy
        p_film -= fx * vx + fy * vy
    return p_film


@njit(cache=True, error_model="numpy")
def mass_blocks(F, I, w):
    """The varying mass blocks (rhs.py `RightHandSide.accelerations`): Q_b += g_b - b
    (their constant gravity is packed as 0), a_f from M_b a = Q_b with the drives' a_p,
    into w; returns sum M_b[p, :] a_b v_p over the blocks' drives (pack.py zeroes their
    constant rows)."""
    ob = I[BLOCK_I]
    nblock = I[ob]
    if nblock == 0:
        return 0.0
    total = I[ob + 1 + nblock]
    odof = ob + 2 + nblock
    opar = odof + total
    odrv = opar + total
    of = I[BLOCK_F]
    power = 0.0
    for blk in range(nblock):
        start = I[ob + 1 + blk]
        n = I[ob + 2 + blk] - start
        q = np.empty(n)
        v = np.empty(n)
        free = np.empty(n, np.bool_)
        for k in range(n):
            dof = I[odof + start + k]
            q[k] = w[W_Q, dof]
            v[k] = w[W_V, dof]
            free[k] = I[odrv + start + k] < 0
        M = np.empty(n * n)
        b = np.empty(n)
        g = np.empty(n)
        planar_block_jit(n, I[opar + start: opar + start + n],
                         F[of + 3 * start: of + 3 * (start + n)],
                         F[of + 5 * total + start: of + 5 * total + start + n],
                         F[of + 3 * total + 2 * start: of + 3 * total + 2 * (start + n)],
                         F[of + 6 * total + start: of + 6 * total + start + n],
                         F[of + 7 * total + 2 * blk], F[of + 7 * total + 2 * blk + 1],
                         q, v, M, b, g, np.empty(12 * n))
        r = np.empty(n)
        for k in range(n):
            dof = I[odof + start + k]
            w[W_GQ, dof] += g[k] - b[k]
            r[k] = w[W_GQ, dof] if free[k] else w[W_A, dof]
        block_solve_jit(n, M, r, free, np.empty(n * n))
        for k in range(n):
            if free[k]:
                w[W_A, I[odof + start + k]] = r[k]
            else:
                acc = 0.0
                for l in range(n):
                    acc += M[k * n + l] * r[l]
                power += acc * v[k]
    return power


@njit(cache=True, error_model="numpy")
def rhs(F, I, state, t, x, out, w):
    """f(t, x) for the contact states ``state`` (rhs.py `RightHandSide.batch`) into out.
    Returns -1, or where f is not finite as RightHandSide.__call__ names it: the first
    non-finite generalized force, else the first non-finite entry of f."""
    nv = I[NV]
    nm = I[NMESH]
    t_nom, ratio, ratio_rate, g, alpha, alpha_rate = joint_motion(F, I, t, x, w)
    # element forces, and Q's share F G_active scattered in the same pass (field offsets
    # read once: stores into w may alias I for the compiler)
    for i in range(nv):
        w[W_FG, nn(i)] = 0.0
    o = mesh_fields(I)
    ohalf = I[HALF]
    ostiff = I[STIFFNESS]
    odamp = I[DAMPING]
    olaw = I[LAW]
    okvar = I[KVAR_DOF]
    okvar_tab = I[KVAR_TAB]
    oapart = I[DAMPING_APART]
    for j in range(nm):
        s = state[j]
        d, rate, slope, idx, val, start, stop = element_motion(F, I, o, j, s < 0, t_nom, x, w)
        f = 1.0
        f_slope = 0.0
        kvar = I[nn(okvar + j)]
        if kvar >= 0:
            f, f_slope = spline(F, I, I[nn(okvar_tab + j)], w[W_Q, nn(kvar)])
        k = F[nn(ostiff + j)] * f
        force, spring = contact_force_jit(s, d, rate, k, F[nn(odamp + j)], F[nn(ohalf + j)],
                                          I[nn(olaw + j)])
        force = force + backlash_damping_force_jit(s, rate, F[nn(oapart + j)])
        w[W_F, j] = force
        w[W_FS, j] = spring
        w[W_D, j] = d
        w[W_R, j] = rate
        w[W_CS, j] = slope
        w[W_KFS, j] = f_slope
        for e in range(start, stop):
            w[W_FG, nn(I[nn(idx + e)])] += force * F[nn(val + e)]
    og = I[GRAVITY]
    for i in range(nv):
        w[W_GQ, nn(i)] = F[nn(og + i)] - w[W_FG, nn(i)]
    ocam = I[CAM_DOF]
    for j in range(nm):
        cam = I[nn(ocam + j)]
        if cam >= 0:
            w[W_GQ, nn(cam)] -= w[W_F, j] * w[W_CS, j]
    p_film = journal_forces(F, I, w) if I[NJOURNAL] else 0.0
    for j in range(nm):
        kvar = I[nn(okvar + j)]
        if kvar >= 0:
            w[W_GQ, nn(kvar)] -= stiffness_variation_force_jit(state[j], w[W_D, j], F[ostiff + j],
                                                           w[W_KFS, j], F[ohalf + j])
    p_diss = 0.0
    osdof, osk, osc, osp = I[SPRING_DOF], I[SPRING_K], I[SPRING_C], I[SPRING_P]
    for i in range(I[NSPRING]):
        dof = nn(I[nn(osdof + i)])
        vb = w[W_V, dof]
        c = F[nn(osc + i)]
        w[W_GQ, dof] -= (F[nn(osp + i)] + F[nn(osk + i)] * w[W_Q, dof] + c * vb)
        p_diss += c * vb * vb
    for j in range(nm):
        p_diss += contact_dissipated_power_jit(w[W_F, nn(j)], w[W_FS, nn(j)], w[W_R, nn(j)])
    p_diss += p_film
    p_load = 0.0
    oangle, ophase, okind, otab = I[LOAD_ANGLE_DOF], I[LOAD_PHASE], I[LOAD_KIND], I[LOAD_TAB]
    otorque, oscale, odof = I[LOAD_TORQUE], I[LOAD_SCALE], I[LOAD_DOF]
    ontab, oharm = I[LOAD_NTAB], I[HARM_PTR]
    for l in range(I[NLOAD]):
        theta = w[W_Q, nn(I[nn(oangle + l)])] - F[nn(ophase + l)]
        kind = I[nn(okind + l)]
        if kind == 1:
            value, _, _ = speed_spline(F, I, I[nn(otab + l)], I[nn(ontab + l)], g, alpha,
                                       theta)
        elif kind == 2:
            value = harmonic_value_jit(F[nn(otorque + l)], F, I[HARM], I[nn(oharm + l)],
                                       I[nn(oharm + l + 1)], theta, t)
        else:
            value = F[nn(otorque + l)]
        tau = F[nn(oscale + l)] * value
        dof = nn(I[nn(odof + l)])
        w[W_GQ, dof] += tau
        p_load += tau * w[W_V, dof]
    # accelerations: a_p from the drive tables, a_f = M_ff^-1 (Q_f - M_fp a_p)
    nd = I[NDRIVE]
    for p in range(nd):
        dof = I[I[DRIVE_DOF] + p]
        _, a_p = drive_motion_jit(F[I[DRIVE_SPEED] + p], F[I[DRIVE_SCALE] + p], w[W_DT, p],
                                  w[W_DS, p], ratio, ratio_rate, w[W_DN, p] * alpha_rate)
        w[W_AP, p] = a_p
        w[W_A, dof] = a_p
    nf = I[NFREE]
    ofree = I[FREE_DOF]
    if nd:
        optr, oidx, oval = I[MFP_PTR], I[MFP_IDX], I[MFP_VAL]
        for r in range(nf):
            acc = 0.0
            for k in range(I[nn(optr + r)], I[nn(optr + r + 1)]):
                acc += w[W_AP, nn(I[nn(oidx + k)])] * F[nn(oval + k)]
            w[W_RF, nn(r)] = w[W_GQ, nn(I[nn(ofree + r)])] - acc
    else:
        for r in range(nf):
            w[W_RF, nn(r)] = w[W_GQ, nn(I[nn(ofree + r)])]
    optr, oidx, oval = I[MINV_PTR], I[MINV_IDX], I[MINV_VAL]
    for r in range(nf):
        acc = 0.0
        for k in range(I[nn(optr + r)], I[nn(optr + r + 1)]):
            acc += w[W_RF, nn(I[nn(oidx + k)])] * F[nn(oval + k)]
        w[W_A, nn(I[nn(ofree + r)])] = acc
    p_drive = 0.0                         # the varying blocks' a, their drives' M_p a v_p
    if I[I[BLOCK_I]]:
        p_drive = mass_blocks(F, I, w)
    optr, oidx, oval = I[MP_PTR], I[MP_IDX], I[MP_VAL]
    for p in range(nd):
        acc = 0.0
        for k in range(I[nn(optr + p)], I[nn(optr + p + 1)]):
            acc += w[W_A, nn(I[nn(oidx + k)])] * F[nn(oval + k)]
        dof = I[I[DRIVE_DOF] + p]
        p_drive += (acc - w[W_GQ, dof]) * w[W_V, dof]
    om = I[OMEGA]
    for i in range(nv):
        out[nn(i)] = w[W_V, nn(i)] - F[nn(om + i)] * ratio
        out[nn(nv + i)] = w[W_A, nn(i)] - F[nn(om + i)] * ratio_rate
    for p in range(nd):
        out[nv + I[I[DRIVE_DOF] + p]] = 0.0
    out[2 * nv] = p_load + p_drive
    out[2 * nv + 1] = p_diss
    finite = True
    for i in range(2 * nv + 2):
        finite &= np.isfinite(out[nn(i)])
    if finite:
        return -1
    for i in range(2 * nv + 2):
        if not np.isfinite(out[i]):
            for k in range(nv):
                if not np.isfinite(w[W_GQ, k]):
                    return k
            return i
    return -1
