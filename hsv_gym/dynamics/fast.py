"""Compiled (numba) kernel for runs of aeroelastic steps between Δt_AT refreshes.

It performs, for every batch member and every step, exactly the operations of
:meth:`hsv_gym.dynamics.simulation.Simulation._step` after its refresh check (actuator,
α_net with the disturbance pulse, thermal ROM step, piston-theory loads with skin
friction, the driven control surface of Eqs. 21-24 or the static model of Eqs. 34-35,
the Table 2 secant iterations on the fuselage, the outputs F^{W/B}, M_y^{W/B} and its
quasi-static value). The Δt_AT refreshes (heating, friction, stiffness) stay in numpy:
the caller does them at the start of a member's due step and stops a run before the next
member is due. The numpy path is the reference implementation: ``tests/test_fast.py`` checks
the kernel against it to round-off, and ``benchmarks/bench_sim_step.py`` shows what it
buys (the per-step cost is otherwise dominated by Python/numpy call overhead).

Every member is processed by the same scalar loops, so a member's result does not depend
on the batch size (vector env ≡ single envs, bitwise).
"""

from __future__ import annotations

import numpy as np

from hsv_gym._jit import HAVE_NUMBA, njit

__all__ = ["HAVE_NUMBA", "panel_arrays", "run_substeps"]


@njit(cache=True, fastmath={"contract", "reassoc", "arcp", "nsz"}, inline="always")
def _dot(x, y, n):
    acc = 0.0
    for p in range(n):
        acc += x[p] * y[p]
    return acc


@njit(cache=True, fastmath={"contract", "reassoc", "arcp", "nsz"})
def _axpy3(y, a, x, b, z, c, w, n):
    """y += a x + b z + c w over the first n entries."""
    for p in range(n):
        y[p] += a * x[p] + b * z[p] + c * w[p]


@njit(cache=True, fastmath={"contract", "reassoc", "arcp", "nsz"})
def _axpy6(y, a, x, b, z, c, w, a2, x2, b2, z2, c2, w2, n):
    """y += a x + b z + c w + a2 x2 + b2 z2 + c2 w2 over the first n entries."""
    for p in range(n):
        y[p] += (a * x[p] + b * z[p] + c * w[p]) + (a2 * x2[p] + b2 * z2[p] + c2 * w2[p])


@njit(cache=True, fastmath={"contract", "reassoc", "arcp", "nsz"})
def _dot2(x1, x2, y, n):
    """(x1·y, x2·y) over the first n entries, one pass over y."""
    s1 = 0.0
    s2 = 0.0
    for p in range(n):
        s1 += x1[p] * y[p]
        s2 += x2[p] * y[p]
    return s1, s2


def panel_arrays(aero) -> tuple[np.ndarray, ...]:
    """The kernel's layout of a :class:`~hsv_gym.aero.reduced.BatchedPiston`: ``pan``
    (4, P) = rows n₀ₓ, n₀_z, area, arm; the slope maps combined with the tangents,
    Qxᵀ = (tₓ Ψ_rot + bₓ Ψ_b)ᵀ and Qzᵀ = (t_z Ψ_rot + b_z Ψ_b)ᵀ (m, P), so that
    (V·t) Ψ_rot d + (V·b) Ψ_b d = U cos α Qx d + U sin α Qz d for the wind
    V = U (cos α, 0, sin α); then Ψ_dᵀ (m, P), Γᵀ, Rᵀ (2, P), P_τᵀ (m, P), Γ_τᵀ, R_τᵀ
    (2, P). All C-contiguous float64."""
    c = lambda x: np.ascontiguousarray(x, dtype=float)  # noqa: E731
    a = aero
    pan = c(np.vstack([a.n0[:, 0], a.n0[:, 2], a.area, a.arm]))
    Qx = a.t[:, 0:1] * a.Psi_rot + a.b[:, 0:1] * a.Psi_b
    Qz = a.t[:, 2:3] * a.Psi_rot + a.b[:, 2:3] * a.Psi_b
    return (pan, c(Qx.T), c(Qz.T), c(a.Psi_d.T), c(a.Gam.T), c(a.Rig.T), c(a.P_tau.T),
            c(a.G_tau.T), c(a.R_tau.T))


# fastmath without the no-NaN/no-Inf assumptions: vectorised reductions are allowed (the
# result is still the same for a member whatever the batch), non-finite values still show
@njit(cache=True, fastmath={"contract", "reassoc", "arcp", "nsz"})
def run_substeps(n_steps, cmd, dt, Ad, Bd, dlim, rlim,  # noqa: C901 - one kernel on purpose
                 act, step, alpha, pulse, fs,
                 a, g_th, G_th, thermal_on,
                 tau, pan, QxT, QzT, PdT, GamT, RigT, PtauT, GtauT, RtauT, gamma, aero_on,
                 d_n, d_nm1, q_n, q_nm1, f_n, f_nm1, g_n, g_nm1,
                 fH, dT, H1inv, H3, H4, kinv,
                 C_q, A_qq, A_qd, B_qq, B_qd, static,
                 fus_mode, z_prescribed, fus_mass, fus_stiffness, gravity, tol, max_iter,
                 F_wb, F_w, M_qs, aero_res, secant_updates,
                 rec_My, rec_Mqs, rec_delta, rec_Fz, rec_d, rec_z):
    """Advance all members ``n_steps`` steps in place. Returns 0, or −(member+1) when a
    secant iteration failed to converge; the state is then partly advanced (steps run
    member by member within each step), so the caller raises and the state must be
    restored from a snapshot.

    The panel maps come transposed (modes × panels, see :func:`panel_arrays`) so that the
    per-panel work runs as contiguous, vectorisable loops over the panels; the skin-friction
    loads, constant between refreshes, are projected once per member and call."""
    N = act.shape[0]
    m = d_n.shape[1]
    P = pan.shape[1]
    r = a.shape[1]
    dt2 = dt * dt
    c2 = gamma * (gamma + 1.0) / 4.0
    c3 = gamma * (gamma + 1.0) / 12.0
    fAb = np.zeros((N, m))
    gAb = np.zeros((N, 2))
    resb = np.zeros((N, 2))
    f1 = np.empty(m)
    rhs = np.empty(m)
    d10 = np.empty(m)
    dz = np.empty(m)
    tmp = np.empty(m)
    a_new = np.empty(r)
    vel = np.empty((N, m))
    ftau = np.empty((N, m))
    gtau = np.empty((N, 2))
    rtau = np.empty((N, 2))
    v = np.empty((N, P))
    wv = np.empty((N, P))
    d_act = np.empty(N)
    dd_act = np.empty(N)
    Ucab = np.empty(N)
    Usab = np.empty(N)
    n0x = pan[0]
    n0z = pan[1]
    area = pan[2]
    arm = pan[3]
    # friction loads of every member (τ is held between refreshes)
    for i in range(N):
        for k in range(m):
            ftau[i, k] = _dot(PtauT[k], tau[i], P)
        for k in range(2):
            gtau[i, k] = _dot(GtauT[k], tau[i], P)
            rtau[i, k] = _dot(RtauT[k], tau[i], P)
    # step-major: every member advances step j, the panel work blocked over the members so
    # that each map row is read once per step (the per-member arithmetic is unchanged)
    for j in range(n_steps):
        for i in range(N):
            # --- actuator (exact ZOH), position/rate limits
            d0 = act[i, 0]
            v0 = act[i, 1]
            nd = Ad[0, 0] * d0 + Ad[0, 1] * v0 + cmd[i] * Bd[0]
            nv = Ad[1, 0] * d0 + Ad[1, 1] * v0 + cmd[i] * Bd[1]
            if nd > dlim:
                nd = dlim
            elif nd < -dlim:
                nd = -dlim
            if nv > rlim:
                nv = rlim
            elif nv < -rlim:
                nv = -rlim
            act[i, 0] = nd
            act[i, 1] = nv
            d_act[i] = nd
            dd_act[i] = nv
            step[i] += 1
            t = step[i] * dt
            an = alpha[i] + nd
            if t >= pulse[i, 0] - 1e-12 and t < pulse[i, 0] + pulse[i, 1] - 1e-12:
                an += pulse[i, 2]
            # --- thermal ROM
            if thermal_on:
                for k in range(r):
                    acc = 0.0
                    for l in range(r):
                        acc += G_th[k, l] * a[i, l]
                    a_new[k] = acc + g_th[i, k]
                for k in range(r):
                    a[i, k] = a_new[k]
            # --- aero inputs (previous elastic state, new rigid kinematics)
            for k in range(m):
                fAb[i, k] = 0.0
            gAb[i, 0] = 0.0
            gAb[i, 1] = 0.0
            resb[i, 0] = 0.0
            resb[i, 1] = 0.0
            if aero_on:
                U = fs[i, 0]
                Uca = U * np.cos(an)
                Usa = U * np.sin(an)
                Ucab[i] = Uca
                Usab[i] = Usa
                zdot = (q_n[i, 0] - q_nm1[i, 0]) / dt
                zs = -zdot * np.sin(nd)
                zc = zdot * np.cos(nd)
                for k in range(m):
                    vel[i, k] = (d_n[i, k] - d_nm1[i, k]) / dt
                vi = v[i]
                for p in range(P):
                    vi[p] = (-(Uca * n0x[p] + Usa * n0z[p]) + nv * arm[p]
                             + zs * n0x[p] + zc * n0z[p])
        # --- piston-theory loads of all members (see aero.reduced.BatchedPiston); the
        # slope terms (V·t) Ψ_rot d + (V·b) Ψ_b d = U cos α Qx d + U sin α Qz d
        if aero_on:
            for k in range(0, m - 1, 2):  # two modes per pass over the panels
                for i in range(N):
                    _axpy6(v[i], Ucab[i] * d_n[i, k], QxT[k], Usab[i] * d_n[i, k], QzT[k],
                           vel[i, k], PdT[k], Ucab[i] * d_n[i, k + 1], QxT[k + 1],
                           Usab[i] * d_n[i, k + 1], QzT[k + 1], vel[i, k + 1], PdT[k + 1], P)
            if m % 2:
                k = m - 1
                for i in range(N):
                    _axpy3(v[i], Ucab[i] * d_n[i, k], QxT[k], Usab[i] * d_n[i, k], QzT[k],
                           vel[i, k], PdT[k], P)
            for i in range(N):
                inv_a = 1.0 / fs[i, 2]
                p_inf = fs[i, 1]
                vi = v[i]
                wi = wv[i]
                for p in range(P):
                    s = vi[p] * inv_a
                    poly = s * (gamma + s * (c2 + s * c3))
                    poly = max(poly, -1.0)
                    wi[p] = -(p_inf * poly) * area[p]
            for k in range(0, m - 1, 2):  # two projections per pass
                for i in range(N):
                    s0, s1 = _dot2(PdT[k], PdT[k + 1], wv[i], P)
                    fAb[i, k] = s0 + ftau[i, k]
                    fAb[i, k + 1] = s1 + ftau[i, k + 1]
            if m % 2:
                for i in range(N):
                    fAb[i, m - 1] = _dot(PdT[m - 1], wv[i], P) + ftau[i, m - 1]
            for k in range(2):
                for i in range(N):
                    gAb[i, k] = _dot(GamT[k], wv[i], P) + gtau[i, k]
                    resb[i, k] = _dot(RigT[k], wv[i], P) + rtau[i, k]
        for i in range(N):
            delta = d_act[i]
            for k in range(m):
                f1[k] = fH[i, k] + fAb[i, k]
            # --- driven control surface: response at z1 = 0 and per unit z1
            q00 = 0.0
            q01 = delta
            if static:
                for k in range(m):
                    acc = 0.0
                    for l in range(m):
                        acc += kinv[i, k, l] * f1[l]
                    d10[k] = acc
                    dz[k] = 0.0
                F00 = gAb[i, 0] - (B_qq[0, 0] * q00 + B_qq[0, 1] * q01)
                F01 = gAb[i, 1] - (B_qq[1, 0] * q00 + B_qq[1, 1] * q01)
                for k in range(m):
                    F00 -= B_qd[0, k] * (d10[k] - dT[i, k])
                    F01 -= B_qd[1, k] * (d10[k] - dT[i, k])
                Fz0 = -B_qq[0, 0]
                Fz1 = -B_qq[1, 0]
            else:
                qdd0 = (q00 - 2 * q_n[i, 0] + q_nm1[i, 0]) / dt2
                qdd1 = (q01 - 2 * q_n[i, 1] + q_nm1[i, 1]) / dt2
                for k in range(m):
                    acc = (f1[k] + f_n[i, k] + f_nm1[i, k]) / 3.0
                    acc += C_q[k, 0] * qdd0 + C_q[k, 1] * qdd1
                    for l in range(m):
                        acc += H3[i, k, l] * d_n[i, l] + H4[i, k, l] * d_nm1[i, l]
                    rhs[k] = acc
                for k in range(m):
                    acc = 0.0
                    acz = 0.0
                    for l in range(m):
                        acc += H1inv[i, k, l] * rhs[l]
                        acz += H1inv[i, k, l] * C_q[l, 0]
                    d10[k] = acc
                    dz[k] = acz / dt2
                qb0 = (q00 + q_n[i, 0] + q_nm1[i, 0]) / 3.0
                qb1 = (q01 + q_n[i, 1] + q_nm1[i, 1]) / 3.0
                gb0 = (gAb[i, 0] + g_n[i, 0] + g_nm1[i, 0]) / 3.0
                gb1 = (gAb[i, 1] + g_n[i, 1] + g_nm1[i, 1]) / 3.0
                F00 = gb0 - (A_qq[0, 0] * qdd0 + A_qq[0, 1] * qdd1
                             + B_qq[0, 0] * qb0 + B_qq[0, 1] * qb1)
                F01 = gb1 - (A_qq[1, 0] * qdd0 + A_qq[1, 1] * qdd1
                             + B_qq[1, 0] * qb0 + B_qq[1, 1] * qb1)
                Fz0 = -(A_qq[0, 0] / dt2 + B_qq[0, 0] / 3.0)
                Fz1 = -(A_qq[1, 0] / dt2 + B_qq[1, 0] / 3.0)
                for k in range(m):
                    ddd = (d10[k] - 2 * d_n[i, k] + d_nm1[i, k]) / dt2
                    db = (d10[k] + d_n[i, k] + d_nm1[i, k]) / 3.0 - dT[i, k]
                    F00 -= A_qd[0, k] * ddd + B_qd[0, k] * db
                    F01 -= A_qd[1, k] * ddd + B_qd[1, k] * db
                    Fz0 -= A_qd[0, k] * dz[k] / dt2 + B_qd[0, k] * dz[k] / 3.0
                    Fz1 -= A_qd[1, k] * dz[k] / dt2 + B_qd[1, k] * dz[k] / 3.0
            # --- coupling (Table 2): fus_mode 0 spring (secant), 1 rigid, 2 prescribed z(t)
            z1 = 0.0
            n_upd = 0
            if fus_mode == 2:
                z1 = z_prescribed[j]
            elif fus_mode == 0:
                Mf = fus_mass[i]
                Kf = fus_stiffness[i]
                I1 = Mf / dt2 + Kf / 3.0
                I3 = 2.0 * Mf / dt2 - Kf / 3.0
                I4 = -Mf / dt2 - Kf / 3.0
                F_ext = -Mf * gravity
                zn = q_n[i, 0]
                znm1 = q_nm1[i, 0]
                scale = Mf * max(gravity, 1.0)
                if scale < 1.0:
                    scale = 1.0
                x0 = 2.0 * zn - znm1
                x1 = x0 + 1e-6 * (1.0 + abs(x0))
                R0 = I1 * x0 - (F_ext + (F00 + Fz0 * x0)) - I3 * zn - I4 * znm1
                R1 = I1 * x1 - (F_ext + (F00 + Fz0 * x1)) - I3 * zn - I4 * znm1
                while abs(R1) / scale > tol:
                    if n_upd >= max_iter:
                        return -(i + 1)
                    denom = R1 - R0 if R1 != R0 else 1.0
                    x2 = x1 - R1 * (x1 - x0) / denom
                    R2 = I1 * x2 - (F_ext + (F00 + Fz0 * x2)) - I3 * zn - I4 * znm1
                    x0 = x1
                    R0 = R1
                    x1 = x2
                    R1 = R2
                    n_upd += 1
                z1 = x1
            secant_updates[i] = n_upd
            # --- commit the new level
            for k in range(m):
                tmp[k] = d10[k] + dz[k] * z1
            for k in range(m):
                d_nm1[i, k] = d_n[i, k]
                d_n[i, k] = tmp[k]
                f_nm1[i, k] = f_n[i, k]
                f_n[i, k] = f1[k]
            q_nm1[i, 0] = q_n[i, 0]
            q_nm1[i, 1] = q_n[i, 1]
            q_n[i, 0] = z1
            q_n[i, 1] = delta
            g_nm1[i, 0] = g_n[i, 0]
            g_nm1[i, 1] = g_n[i, 1]
            g_n[i, 0] = gAb[i, 0]
            g_n[i, 1] = gAb[i, 1]
            F_w[i, 0] = F00 + Fz0 * z1
            F_w[i, 1] = F01 + Fz1 * z1
            wb0 = gAb[i, 0]
            wb1 = gAb[i, 1]
            mq = gAb[i, 1]
            for k in range(m):
                wb0 -= B_qd[0, k] * (tmp[k] - dT[i, k])
                wb1 -= B_qd[1, k] * (tmp[k] - dT[i, k])
                acc = 0.0
                for l in range(m):
                    acc += kinv[i, k, l] * f1[l]
                mq -= B_qd[1, k] * (acc - dT[i, k])
            F_wb[i, 0] = wb0
            F_wb[i, 1] = wb1
            M_qs[i] = mq
            aero_res[i, 0] = resb[i, 0]
            aero_res[i, 1] = resb[i, 1]
            rec_My[j, i] = wb1
            rec_Mqs[j, i] = mq
            rec_delta[j, i] = delta
            rec_Fz[j, i] = wb0
            rec_z[j, i] = z1
            for k in range(m):
                rec_d[j, i, k] = tmp[k]
    return 0
