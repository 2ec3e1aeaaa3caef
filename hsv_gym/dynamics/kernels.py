"""The compiled sub-kernels of the coupled step, written once.

Every caller of the aerothermoelastic step goes through these functions: the envs and
the native vector env (:func:`hsv_gym.dynamics.step.control_step`), the studies and the
validation through :class:`~hsv_gym.dynamics.simulation.Simulation`. The reference and
production configurations differ only in the operator buffer they pass (all panels or a
hyper-reduced sample, kriged or exact stiffness), never in code.

One member at a time: each function works on one member's rows of the state arena
(:mod:`hsv_gym.dynamics.layout`), with scalar loops whose order is fixed by the code, so
a member's numbers do not depend on the batch size or on how the batch is split over
threads (bitwise). Fast-math contraction and reassociation are allowed (the panel sums
vectorise): the order they fix is a property of the compiled code, identical for every
member.

Pieces (paper equations):

* :func:`actuator_zoh` — Eq. (36), exact zero-order hold, position/rate limits;
* :func:`piston_loads` — third-order piston theory (Sec. II, :mod:`hsv_gym.aero.piston`)
  on the panels of the operator set, generalised forces f and rigid resultants;
* :func:`substep_member` — one Δt_AE: the driven control surface, Eqs. (21)-(23) (or
  the CS-static Eqs. (34)-(35)) and its interface loads F^W, F^{W/B} by force summation
  (:mod:`hsv_gym.rom.structural`), as the response at z⁽ⁿ⁺¹⁾ = 0 plus the response per
  unit z, coupled through :func:`secant_fuselage` — the Table 2 secant iterations on
  the mass-spring fuselage, Eqs. (26)-(29) — or the rigid / prescribed attachment;
* :func:`thermal_catch_up` — the POD thermal ROM steps between refreshes, applied
  lazily (a ← Gʲ a + Sⱼ g);
* :func:`refresh_member` — the Δt_AT refresh: shock-expansion edge states, Eckert
  heating and skin friction at the current wall temperature, thermal increment, kriged
  k*(T) and thermal loads, then :func:`factor_member`;
* :func:`maxima_member` — exact running temperature maxima (anchor + candidate set).
"""

from __future__ import annotations

import math

import numpy as np

from hsv_gym._jit import guard_cache, njit
from hsv_gym.dynamics import layout as L
from hsv_gym.flow_kernels import edge_states, facet_states, panel_fluxes

guard_cache()  # stale numba caches of the compiled set are dropped first

__all__ = ["dot", "actuator_zoh", "piston_loads", "factor_member", "refresh_member",
           "heating_member", "kriging_member", "maxima_member", "invert", "substep_member",
           "thermal_catch_up"]

#: fast-math without the no-NaN/no-Inf assumptions (non-finite values still show)
FM = {"contract", "reassoc", "arcp", "nsz"}


# ------------------------------------------------------------------------ buffer views
@njit(cache=True, inline="always")
def fv(buf, offs, seg, j):
    """Field j of a flat row ``buf`` (1-D view) whose layout segment starts at offs[seg]."""
    return buf[offs[seg + j]:offs[seg + j + 1]]


@njit(cache=True, inline="always")
def fm(buf, offs, seg, j, r, c):
    """Field j of ``buf`` as an (r, c) matrix view."""
    return buf[offs[seg + j]:offs[seg + j + 1]].reshape((r, c))


# ------------------------------------------------------------------------ linear algebra
@njit(cache=True, fastmath=FM)
def dot(x, y, n):
    """x·y over the first n entries (vectorised; the summation order is fixed by the
    compiled code, the same for every member)."""
    acc = 0.0
    for p in range(n):
        acc += x[p] * y[p]
    return acc


@njit(cache=True, fastmath=FM)
def axpy3(y, a, x, b, z, c, w, n):
    """y += a x + b z + c w over the first n entries."""
    for p in range(n):
        y[p] += (a * x[p] + b * z[p]) + c * w[p]


@njit(cache=True, fastmath=FM)
def axpy6(y, a, x, b, z, c, w, a2, x2, b2, z2, c2, w2, n):
    """y += (a x + b z + c w) + (a2 x2 + b2 z2 + c2 w2) over the first n entries."""
    for p in range(n):
        y[p] += ((a * x[p] + b * z[p]) + c * w[p]) + ((a2 * x2[p] + b2 * z2[p]) + c2 * w2[p])


@njit(cache=True, fastmath=FM)
def dot2(x1, x2, y, n):
    """(x1·y, x2·y) over the first n entries in one pass over y."""
    s1 = 0.0
    s2 = 0.0
    for p in range(n):
        s1 += x1[p] * y[p]
        s2 += x2[p] * y[p]
    return s1, s2


@njit(cache=True, fastmath=FM)
def matvec(A, x, out):
    """out = A x for A (r, c) (row dot products)."""
    for k in range(A.shape[0]):
        out[k] = dot(A[k], x, A.shape[1])


@njit(cache=True, fastmath=FM)
def invert(A, out):
    """out = A⁻¹ for a small dense A (n, n) by Gauss-Jordan elimination with partial
    pivoting. Returns False (out undefined) when a pivot vanishes or is not finite."""
    n = A.shape[0]
    W = np.empty((n, 2 * n))
    for i in range(n):
        for j in range(n):
            W[i, j] = A[i, j]
            W[i, n + j] = 1.0 if i == j else 0.0
    scale = 0.0
    for i in range(n):
        for j in range(n):
            scale = max(scale, abs(A[i, j]))
    if not (scale > 0.0) or not math.isfinite(scale):
        return False
    for c in range(n):
        piv = c
        best = abs(W[c, c])
        for i in range(c + 1, n):
            if abs(W[i, c]) > best:
                best = abs(W[i, c])
                piv = i
        if not (best > 1e-14 * scale):
            return False
        if piv != c:
            for j in range(2 * n):
                t = W[c, j]
                W[c, j] = W[piv, j]
                W[piv, j] = t
        inv_p = 1.0 / W[c, c]
        for j in range(2 * n):
            W[c, j] *= inv_p
        for i in range(n):
            if i != c:
                f = W[i, c]
                if f != 0.0:
                    for j in range(2 * n):
                        W[i, j] -= f * W[c, j]
    for i in range(n):
        for j in range(n):
            out[i, j] = W[i, n + j]
    return True


# ------------------------------------------------------------------------ actuator
@njit(cache=True, fastmath=FM)
def actuator_zoh(act, cmd, sc):
    """One Δt_AE of Eq. (36) with the exact ZOH matrices in the scalars block ``sc``,
    then the position and rate limits; updates ``act`` = (δ, δ̇) in place."""
    d0 = act[0]
    v0 = act[1]
    nd = sc[L.S_AD00] * d0 + sc[L.S_AD01] * v0 + cmd * sc[L.S_BD0]
    nv = sc[L.S_AD10] * d0 + sc[L.S_AD11] * v0 + cmd * sc[L.S_BD1]
    dlim = sc[L.S_DLIM]
    rlim = sc[L.S_RLIM]
    nd = min(max(nd, -dlim), dlim)
    nv = min(max(nv, -rlim), rlim)
    act[0] = nd
    act[1] = nv


@njit(cache=True, inline="always")
def alpha_net_at(x, offs, step, dt):
    """α_net = α + pulse(t) + δ at time level ``step`` (Eq. 37, Sec. VI.B pulse)."""
    pulse = fv(x, offs, L.SEG_S, L.F_PULSE)
    t = step * dt
    an = x[offs[L.SEG_S + L.F_ALPHA]] + x[offs[L.SEG_S + L.F_ACT]]
    if t >= pulse[0] - 1e-12 and t < pulse[0] + pulse[1] - 1e-12:
        an += pulse[2]
    return an


# ------------------------------------------------------------------------ aerodynamics
@njit(cache=True, fastmath=FM)
def piston_loads(W, offs, m, Pa, U, an, delta, delta_dot, zdot, d, vel, p_inf, a_inf,
                 c1, c2, c3, v, w, f, res):
    """Third-order piston-theory loads on the panels of the operator set.

    Piston velocity of panel p in the co-rotating frame (see
    :mod:`hsv_gym.aero.reduced`): v = −V·n₀ + U cos α (Qx d) + U sin α (Qz d) + Ψ_d ḋ
    + δ̇ arm + ż (−sin δ n₀ₓ + cos δ n₀_z); Δp = p∞ P(v/a∞) with the exact cubic
    P(s) = c1 s + c2 s² + c3 s³ (coefficients of :func:`hsv_gym.aero.piston.
    piston_coefficients`), clipped at vacuum (P ≥ −1); weighted panel forces
    w = −Δp A (A is the panel area, or area × sampling weight of a hyper-reduced set).
    Writes f = Ψ_dᵀ w (m) and the rigid resultants res = Rᵀ w (2: F_z, M_y about the
    hinge line); v, w are scratch (Pa)."""
    pan = fm(W, offs, L.SEG_W, L.W_PAN, 4, Pa)
    QxT = fm(W, offs, L.SEG_W, L.W_QXT, m, Pa)
    QzT = fm(W, offs, L.SEG_W, L.W_QZT, m, Pa)
    PdT = fm(W, offs, L.SEG_W, L.W_PDT, m, Pa)
    RigT = fm(W, offs, L.SEG_W, L.W_RIGT, 2, Pa)
    n0x = pan[0]
    n0z = pan[1]
    area = pan[2]
    arm = pan[3]
    Uca = U * math.cos(an)
    Usa = U * math.sin(an)
    zs = -zdot * math.sin(delta)
    zc = zdot * math.cos(delta)
    for p in range(Pa):
        v[p] = -(Uca * n0x[p] + Usa * n0z[p]) + delta_dot * arm[p] + zs * n0x[p] + zc * n0z[p]
    k0 = 0
    while k0 + 1 < m:  # two modes per pass over the panels (half the traffic on v)
        axpy6(v, Uca * d[k0], QxT[k0], Usa * d[k0], QzT[k0], vel[k0], PdT[k0],
              Uca * d[k0 + 1], QxT[k0 + 1], Usa * d[k0 + 1], QzT[k0 + 1], vel[k0 + 1],
              PdT[k0 + 1], Pa)
        k0 += 2
    if k0 < m:
        axpy3(v, Uca * d[k0], QxT[k0], Usa * d[k0], QzT[k0], vel[k0], PdT[k0], Pa)
    inv_a = 1.0 / a_inf
    for p in range(Pa):
        s = v[p] * inv_a
        w[p] = -(p_inf * max(s * (c1 + s * (c2 + s * c3)), -1.0)) * area[p]
    k0 = 0
    while k0 + 1 < m:  # two projections per pass over w
        f[k0], f[k0 + 1] = dot2(PdT[k0], PdT[k0 + 1], w, Pa)
        k0 += 2
    if k0 < m:
        f[k0] = dot(PdT[k0], w, Pa)
    res[0], res[1] = dot2(RigT[0], RigT[1], w, Pa)


# ------------------------------------------------------------------------ heating
@njit(cache=True, fastmath=FM)
def heating_member(W, WI, offs, x, step):
    """Surface flux and friction of one member at its current state (the heating part of
    the Δt_AT refresh): writes τ and the held thermal increment g_th = H (B q + f₀).
    Returns False when the shock-expansion solution fails (detached shock, vacuum)."""
    dims = fv(WI, offs, L.SEG_WI, L.J_DIMS)
    r = dims[L.D_R]
    P = dims[L.D_P]
    G = dims[L.D_G]
    sc = fv(W, offs, L.SEG_W, L.W_SCAL)
    an = alpha_net_at(x, offs, step, sc[L.S_DT])
    ca = math.cos(an)
    sa = math.sin(an)
    facn = fm(W, offs, L.SEG_W, L.W_FACN, G, 3)
    theta = np.empty(G)
    for j in range(G):
        c = -(facn[j, 0] * ca + facn[j, 2] * sa)
        theta[j] = math.asin(min(max(c, -1.0), 1.0))
    fst = fv(x, offs, L.SEG_S, L.F_FST)  # T, rho, mach, gamma, R
    fs = fv(x, offs, L.SEG_S, L.F_FS)  # U, p, a
    red = facet_states(theta, fv(WI, offs, L.SEG_WI, L.J_FPART),
                       fv(WI, offs, L.SEG_WI, L.J_FFRONT) != 0, fst[2], fst[3])
    for j in range(G):
        for c in range(4):
            if not math.isfinite(red[j, c]):
                return False
    # one edge state per planar facet, the panels index their facet
    edge = np.empty((G, 6))
    edge_states(red, np.arange(G), fst[0], fs[1], fst[1], fst[3], fst[4], edge)
    a = fv(x, offs, L.SEG_S, L.F_A)
    P_r = fm(W, offs, L.SEG_W, L.W_PR, P, r)
    Twm = fv(W, offs, L.SEG_W, L.W_TWM)
    xr = fv(W, offs, L.SEG_W, L.W_XRUN)
    tau = fv(x, offs, L.SEG_S, L.F_TAU)
    Tw = np.empty(P)
    for p in range(P):
        Tw[p] = Twm[p] + dot(P_r[p], a, r)
    q = np.empty(P)
    panel_fluxes(edge, fv(WI, offs, L.SEG_WI, L.J_FINV), xr, Tw, fst[4], fst[3],
                 sc[L.S_TR_RE], sc[L.S_TR_RATIO], sc[L.S_EPS_SIGMA], q, tau)
    HB = fm(W, offs, L.SEG_W, L.W_HB, r, P)
    Hf = fv(W, offs, L.SEG_W, L.W_HF)
    gth = fv(x, offs, L.SEG_S, L.F_GTH)
    for k in range(r):
        gth[k] = dot(HB[k], q, P) + Hf[k]
    friction_member(W, WI, offs, x)
    return True


# ------------------------------------------------------------------------ stiffness
@njit(cache=True, fastmath=FM)
def kriging_predict(W, WI, offs, a, y):
    """Universal kriging y(a) = y_ref + S a + (ȳ + σ_y Σ_t k(x, X_t) α_t), the RBF
    kernel k = A exp(−½ Σ_j ((x_j − X_tj)/ℓ_j)²) on the first dk coordinates scaled to
    the training box (see :mod:`hsv_gym.rom.surrogate`)."""
    dims = fv(WI, offs, L.SEG_WI, L.J_DIMS)
    r = dims[L.D_R]
    nk = dims[L.D_NK]
    dk = dims[L.D_DK]
    K = dims[L.D_K]
    X = fm(W, offs, L.SEG_W, L.W_KRX, nk, dk)
    alpha = fm(W, offs, L.SEG_W, L.W_KRA, nk, K)
    ls = fv(W, offs, L.SEG_W, L.W_KRLS)
    lo = fv(W, offs, L.SEG_W, L.W_KRLO)
    hi = fv(W, offs, L.SEG_W, L.W_KRHI)
    ym = fv(W, offs, L.SEG_W, L.W_KRYM)
    ys = fv(W, offs, L.SEG_W, L.W_KRYS)
    yr = fv(W, offs, L.SEG_W, L.W_KRYR)
    S = fm(W, offs, L.SEG_W, L.W_KRS, K, r)
    amp = W[offs[L.SEG_W + L.W_SCAL] + L.S_KR_AMP]
    xs = np.empty(dk)
    for j in range(dk):
        xs[j] = (a[j] - lo[j]) / (hi[j] - lo[j])
    kx = np.empty(nk)
    for t in range(nk):
        d2 = 0.0
        for j in range(dk):
            u = (xs[j] - X[t, j]) / ls[j]
            d2 += u * u
        kx[t] = amp * math.exp(-0.5 * d2)
    gp = np.zeros(K)
    for t in range(nk):
        c = kx[t]
        row = alpha[t]
        for o in range(K):
            gp[o] += c * row[o]
    for o in range(K):
        y[o] = (yr[o] + dot(S[o], a, r)) + (ym[o] + ys[o] * gp[o])


@njit(cache=True, fastmath=FM)
def kriging_member(W, WI, offs, x):
    """E3 stiffness state of one member from its thermal coordinates: k*(T), Φᵀ F^H,
    Gᵀ F^H_r (packed-symmetric unpacking of the kriged outputs)."""
    dims = fv(WI, offs, L.SEG_WI, L.J_DIMS)
    m = dims[L.D_M]
    y = np.empty(dims[L.D_K])
    kriging_predict(W, WI, offs, fv(x, offs, L.SEG_S, L.F_A), y)
    idx = fm(WI, offs, L.SEG_WI, L.J_KRIDX, m, m)
    k = fm(x, offs, L.SEG_S, L.F_K, m, m)
    for i in range(m):
        for j in range(m):
            k[i, j] = y[idx[i, j]]
    nt = m * (m + 1) // 2
    fH = fv(x, offs, L.SEG_S, L.F_FH)
    for i in range(m):
        fH[i] = y[nt + i]
    gH = fv(x, offs, L.SEG_S, L.F_GH)
    gH[0] = y[nt + m]
    gH[1] = y[nt + m + 1]


@njit(cache=True, fastmath=FM)
def factor_member(W, WI, offs, x):
    """Step matrices of one member from k*: H1⁻¹ = (I/Δt² + C + k/3)⁻¹ (Eq. 22a, C the
    optional modal damping 2ζ√k_ii/(2Δt), zero in the paper), k⁻¹, the response of the
    driven surface per unit z⁽ⁿ⁺¹⁾, ∂d⁽ⁿ⁺¹⁾/∂z = H1⁻¹ C_q,z/Δt² (0 for CS static), and of
    the force-summation interface loads F^W (``Fz``) and F^{W/B} (``Fwz``) per unit
    z⁽ⁿ⁺¹⁾: −(A_·q,z + A_·d ∂d/∂z)/Δt² (0 for CS static). Returns False when k or H1
    is singular."""
    dims = fv(WI, offs, L.SEG_WI, L.J_DIMS)
    m = dims[L.D_M]
    static = dims[L.D_STATIC] != 0
    sc = fv(W, offs, L.SEG_W, L.W_SCAL)
    dt = sc[L.S_DT]
    dt2 = dt * dt
    zeta = sc[L.S_ZETA]
    k = fm(x, offs, L.SEG_S, L.F_K, m, m)
    H1 = np.empty((m, m))
    for i in range(m):
        for j in range(m):
            H1[i, j] = k[i, j] / 3.0
        H1[i, i] += 1.0 / dt2 + 2.0 * zeta * math.sqrt(max(k[i, i], 0.0)) / (2.0 * dt)
    H1inv = fm(x, offs, L.SEG_S, L.F_H1INV, m, m)
    kinv = fm(x, offs, L.SEG_S, L.F_KINV, m, m)
    if not invert(H1, H1inv) or not invert(k, kinv):
        return False
    C_q = fm(W, offs, L.SEG_W, L.W_CQ, m, 2)
    A_qq = fm(W, offs, L.SEG_W, L.W_AQQ, 2, 2)
    A_qd = fm(W, offs, L.SEG_W, L.W_AQD, 2, m)
    A_wq = fm(W, offs, L.SEG_W, L.W_AWQ, 2, 2)
    A_wd = fm(W, offs, L.SEG_W, L.W_AWD, 2, m)
    dz = fv(x, offs, L.SEG_S, L.F_DZ)
    Fz = fv(x, offs, L.SEG_S, L.F_FZ)
    Fwz = fv(x, offs, L.SEG_S, L.F_FWZ)
    if static:
        for i in range(m):
            dz[i] = 0.0
        for c in range(2):
            Fz[c] = 0.0
            Fwz[c] = 0.0
    else:
        for i in range(m):
            acc = 0.0
            for j in range(m):
                acc += H1inv[i, j] * C_q[j, 0]
            dz[i] = acc / dt2
        for c in range(2):
            Fz[c] = -(A_qq[c, 0] + dot(A_qd[c], dz, m)) / dt2
            Fwz[c] = -(A_wq[c, 0] + dot(A_wd[c], dz, m)) / dt2
    return True


@njit(cache=True, fastmath=FM)
def refresh_member(W, WI, offs, x, step):
    """The whole E3 Δt_AT refresh of one member at time level ``step``: heating and
    friction, kriged stiffness, factorisation. Returns a layout STATUS_* code."""
    if not heating_member(W, WI, offs, x, step):
        return L.STATUS_REFRESH
    kriging_member(W, WI, offs, x)
    if not factor_member(W, WI, offs, x):
        return L.STATUS_SINGULAR
    return L.STATUS_OK


# ------------------------------------------------------------------------ the substep
@njit(cache=True, fastmath=FM)
def friction_member(W, WI, offs, x):
    """Projections of the held skin-friction shear, f_τ = P_τᵀ τ and the rigid
    resultants R_τᵀ τ, into the state (they change only when τ does: at the Δt_AT
    refresh)."""
    dims = fv(WI, offs, L.SEG_WI, L.J_DIMS)
    m = dims[L.D_M]
    P = dims[L.D_P]
    tau = fv(x, offs, L.SEG_S, L.F_TAU)
    PtauT = fm(W, offs, L.SEG_W, L.W_PTAUT, m, P)
    RtauT = fm(W, offs, L.SEG_W, L.W_RTAUT, 2, P)
    ftau = fv(x, offs, L.SEG_S, L.F_FTAU)
    rtau = fv(x, offs, L.SEG_S, L.F_RTAU)
    for k in range(m):
        ftau[k] = dot(PtauT[k], tau, P)
    for k in range(2):
        rtau[k] = dot(RtauT[k], tau, P)


@njit(cache=True, fastmath=FM)
def secant_fuselage(F00, Fz0, zn, znm1, Mf, Kf, gravity, dt, tol, max_iter):
    """Table 2: secant iterations on z⁽ⁿ⁺¹⁾ of the mass-spring fuselage (Eqs. 26-29,
    three-level load average, weight F_r = −M_f g) driven by the control surface, whose
    interface load is *evaluated* at trial positions (F⁽ⁿ⁺¹⁾_w(z) = F00 + Fz0 z). Returns
    (z, updates); updates = −1 when |R| stayed above ``tol`` for ``max_iter`` updates."""
    dt2 = dt * dt
    I1 = Mf / dt2 + Kf / 3.0
    I3 = 2.0 * Mf / dt2 - Kf / 3.0
    I4 = -Mf / dt2 - Kf / 3.0
    F_ext = -Mf * gravity
    scale = max(Mf * max(gravity, 1.0), 1.0)
    x0 = 2.0 * zn - znm1
    x1 = x0 + 1e-6 * (1.0 + abs(x0))
    R0 = I1 * x0 - (F_ext + (F00 + Fz0 * x0)) - I3 * zn - I4 * znm1
    R1 = I1 * x1 - (F_ext + (F00 + Fz0 * x1)) - I3 * zn - I4 * znm1
    n_upd = 0
    while not (abs(R1) / scale <= tol):
        if n_upd >= max_iter:
            return x1, -1
        denom = R1 - R0 if R1 != R0 else 1.0
        x2 = x1 - R1 * (x1 - x0) / denom
        R2 = I1 * x2 - (F_ext + (F00 + Fz0 * x2)) - I3 * zn - I4 * znm1
        x0 = x1
        R0 = R1
        x1 = x2
        R1 = R2
        n_upd += 1
    return x1, n_upd


@njit(cache=True, fastmath=FM)
def substep_member(W, WI, offs, x, xi, cmd, z_pres, scr_v, scr_w, scr):
    """One Δt_AE of one member (Fig. 3): actuator → α_net → thermal ROM (every Δt_HT)
    → piston-theory loads at the new rigid kinematics and the previous elastic state →
    driven surface (Eqs. 21-24 or 34-35) → coupling (secant on the spring fuselage, or
    the rigid / prescribed attachment ``z_pres``) → new level, F^W, F^{W/B}, M_y^{qs}.
    ``scr`` is (8, max(m, 2)) scratch. Returns a STATUS_* code."""
    dims = fv(WI, offs, L.SEG_WI, L.J_DIMS)
    m = dims[L.D_M]
    sc = fv(W, offs, L.SEG_W, L.W_SCAL)
    dt = sc[L.S_DT]
    dt2 = dt * dt
    S = L.SEG_S
    act = fv(x, offs, S, L.F_ACT)
    actuator_zoh(act, cmd, sc)
    x[offs[S + L.F_CMD]] = cmd
    nd = act[0]
    nv = act[1]
    xi[L.I_STEP] += 1
    step = xi[L.I_STEP]
    an = alpha_net_at(x, offs, step, dt)
    # the thermal ROM step of this level (every Δt_HT) is applied lazily by the caller
    # (thermal_catch_up): nothing in the aeroelastic step reads a between refreshes
    d_n = fv(x, offs, S, L.F_DN)
    d_nm1 = fv(x, offs, S, L.F_DNM1)
    q_n = fv(x, offs, S, L.F_QN)
    q_nm1 = fv(x, offs, S, L.F_QNM1)
    fA = scr[0]
    vel = scr[1]
    d10 = scr[2]
    rhs = scr[3]
    f1 = scr[4]
    tmp = scr[5]
    res0 = res1 = 0.0
    if dims[L.D_AERO] != 0:
        fs = fv(x, offs, S, L.F_FS)
        ftau = fv(x, offs, S, L.F_FTAU)
        rtau = fv(x, offs, S, L.F_RTAU)
        zdot = (q_n[0] - q_nm1[0]) / dt
        for k in range(m):
            vel[k] = (d_n[k] - d_nm1[k]) / dt
        rs = scr[7]
        piston_loads(W, offs, m, dims[L.D_PA], fs[0], an, nd, nv, zdot, d_n, vel, fs[1],
                     fs[2], sc[L.S_GAMMA], sc[L.S_PC2], sc[L.S_PC3], scr_v, scr_w, fA, rs)
        for k in range(m):
            fA[k] += ftau[k]
        res0 = rs[0] + rtau[0]
        res1 = rs[1] + rtau[1]
    else:
        for k in range(m):
            fA[k] = 0.0
    fH = fv(x, offs, S, L.F_FH)
    for k in range(m):
        f1[k] = fH[k] + fA[k]
    delta = nd
    Fz = fv(x, offs, S, L.F_FZ)
    # --- driven control surface at z⁽ⁿ⁺¹⁾ = 0 (its response per unit z is dz, Fz, Fwz)
    # and the interface loads by force summation (rom.structural): F = R̄ᵀF̄ − A q̈ − A d̈
    if dims[L.D_STATIC] != 0:
        matvec(fm(x, offs, S, L.F_KINV, m, m), f1, d10)
        rb0 = F00 = W00 = res0
        rb1 = F01 = W01 = res1
    else:
        C_q = fm(W, offs, L.SEG_W, L.W_CQ, m, 2)
        A_qq = fm(W, offs, L.SEG_W, L.W_AQQ, 2, 2)
        A_qd = fm(W, offs, L.SEG_W, L.W_AQD, 2, m)
        A_wq = fm(W, offs, L.SEG_W, L.W_AWQ, 2, 2)
        A_wd = fm(W, offs, L.SEG_W, L.W_AWD, 2, m)
        k_ = fm(x, offs, S, L.F_K, m, m)
        f_n = fv(x, offs, S, L.F_FN)
        f_nm1 = fv(x, offs, S, L.F_FNM1)
        qdd0 = (-2.0 * q_n[0] + q_nm1[0]) / dt2
        qdd1 = (delta - 2.0 * q_n[1] + q_nm1[1]) / dt2
        # H3 d_n + H4 d_nm1 = (2 d_n − d_nm1)/Δt² + C d_nm1 − k (d_n + d_nm1)/3 (Eq. 22)
        zeta = sc[L.S_ZETA]
        for k in range(m):
            tmp[k] = d_n[k] + d_nm1[k]
        for k in range(m):
            c_k = 0.0
            if dims[L.D_DAMPED] != 0:
                c_k = 2.0 * zeta * math.sqrt(max(k_[k, k], 0.0)) / (2.0 * dt)
            rhs[k] = ((f1[k] + f_n[k] + f_nm1[k]) / 3.0 + (C_q[k, 0] * qdd0 + C_q[k, 1] * qdd1)
                      + ((2.0 * d_n[k] - d_nm1[k]) / dt2 + c_k * d_nm1[k])
                      - dot(k_[k], tmp, m) / 3.0)
        matvec(fm(x, offs, S, L.F_H1INV, m, m), rhs, d10)
        # external loads averaged over the three levels, as the Eq. (21) right-hand side
        r_n = fv(x, offs, S, L.F_RN)
        r_nm1 = fv(x, offs, S, L.F_RNM1)
        rb0 = (res0 + r_n[0] + r_nm1[0]) / 3.0
        rb1 = (res1 + r_n[1] + r_nm1[1]) / 3.0
        F00 = rb0 - (A_qq[0, 0] * qdd0 + A_qq[0, 1] * qdd1)
        F01 = rb1 - (A_qq[1, 0] * qdd0 + A_qq[1, 1] * qdd1)
        W00 = rb0 - (A_wq[0, 0] * qdd0 + A_wq[0, 1] * qdd1)
        W01 = rb1 - (A_wq[1, 0] * qdd0 + A_wq[1, 1] * qdd1)
        for k in range(m):
            ddd = (d10[k] - 2.0 * d_n[k] + d_nm1[k]) / dt2
            F00 -= A_qd[0, k] * ddd
            F01 -= A_qd[1, k] * ddd
            W00 -= A_wd[0, k] * ddd
            W01 -= A_wd[1, k] * ddd
    # --- coupling (Table 2): 0 spring fuselage (secant), 1 rigid mount, 2 prescribed z(t)
    mode = dims[L.D_FUS]
    z1 = 0.0
    n_upd = 0
    if mode == 2:
        z1 = z_pres
    elif mode == 0:
        z1, n_upd = secant_fuselage(F00, Fz[0], q_n[0], q_nm1[0],
                                    x[offs[S + L.F_MF]], x[offs[S + L.F_KF]],
                                    sc[L.S_GRAVITY], dt, sc[L.S_TOL], dims[L.D_MAXIT])
        if n_upd < 0:
            return L.STATUS_SECANT
    xi[L.I_SECANT] = n_upd
    # --- commit the new level and the outputs
    f_n = fv(x, offs, S, L.F_FN)
    f_nm1 = fv(x, offs, S, L.F_FNM1)
    r_n = fv(x, offs, S, L.F_RN)
    r_nm1 = fv(x, offs, S, L.F_RNM1)
    dz = fv(x, offs, S, L.F_DZ)
    for k in range(m):
        tmp[k] = d10[k] + dz[k] * z1
    for k in range(m):
        d_nm1[k] = d_n[k]
        d_n[k] = tmp[k]
        f_nm1[k] = f_n[k]
        f_n[k] = f1[k]
    q_nm1[0] = q_n[0]
    q_nm1[1] = q_n[1]
    q_n[0] = z1
    q_n[1] = delta
    # the quasi-static moment: the CS-static reaction to the same (averaged) loads
    x[offs[S + L.F_MQS]] = rb1
    r_nm1[0] = r_n[0]
    r_nm1[1] = r_n[1]
    r_n[0] = res0
    r_n[1] = res1
    Fwz = fv(x, offs, S, L.F_FWZ)
    F_w = fv(x, offs, S, L.F_FW)
    F_w[0] = F00 + Fz[0] * z1
    F_w[1] = F01 + Fz[1] * z1
    F_wb = fv(x, offs, S, L.F_FWB)
    wb0 = W00 + Fwz[0] * z1
    wb1 = W01 + Fwz[1] * z1
    F_wb[0] = wb0
    F_wb[1] = wb1
    rs_ = fv(x, offs, S, L.F_RES)
    rs_[0] = res0
    rs_[1] = res1
    ok = math.isfinite(z1) and math.isfinite(wb0) and math.isfinite(wb1)
    for k in range(m):
        ok = ok and math.isfinite(tmp[k])
    return L.STATUS_OK if ok else L.STATUS_NONFINITE


@njit(cache=True, fastmath=FM)
def thermal_catch_up(W, WI, offs, x, j):
    """Apply j pending thermal ROM steps at once: a ← G^j a + (Σ_{i<j} G^i) g_th (the
    flux is held between refreshes, so this equals j single steps up to round-off).
    Returns False when the result is not finite."""
    if j == 0:
        return True
    dims = fv(WI, offs, L.SEG_WI, L.J_DIMS)
    r = dims[L.D_R]
    J = dims[L.D_J]
    Gp = fm(W, offs, L.SEG_W, L.W_GPOW, J * r, r)
    Sp = fm(W, offs, L.SEG_W, L.W_SPOW, J * r, r)
    a = fv(x, offs, L.SEG_S, L.F_A)
    g = fv(x, offs, L.SEG_S, L.F_GTH)
    a_new = np.empty(r)
    ok = True
    for k in range(r):
        v = dot(Gp[j * r + k], a, r) + dot(Sp[j * r + k], g, r)
        a_new[k] = v
        ok = ok and math.isfinite(v)
    for k in range(r):
        a[k] = a_new[k]
    return ok


# ------------------------------------------------------------------------ temperatures
@njit(cache=True, fastmath=FM)
def maxima_member(W, WI, offs, x, xi, out):
    """Exact maxima of the three affine fields T = mean + R a (all thermal nodes, skin,
    shield) of one member, in ``out`` (3,) [K].

    The member keeps an anchor a⁰ and, per field, the candidate nodes within 2ρ c_max of
    the anchor maximum (c_max the largest row norm of R, ρ = margin / (2 c_max)): while
    ‖a − a⁰‖ ≤ ρ no other node can hold the maximum (Cauchy–Schwarz), so the maximum is
    taken over the candidates only. Farther away (or before the first call) the member
    is re-anchored by one full reconstruction; more candidates than the capacity Wc
    mean a full scan until the next anchor. NaN where the state is not finite."""
    dims = fv(WI, offs, L.SEG_WI, L.J_DIMS)
    r = dims[L.D_R]
    nt = dims[L.D_NT]
    Wc = dims[L.D_WC]
    sc = fv(W, offs, L.SEG_W, L.W_SCAL)
    a = fv(x, offs, L.SEG_S, L.F_A)
    for k in range(r):
        if not math.isfinite(a[k]):
            out[0] = out[1] = out[2] = np.nan
            return
    mean = fv(W, offs, L.SEG_W, L.W_MAXM)
    R = fm(W, offs, L.SEG_W, L.W_MAXR, nt, r)
    bnd = fv(WI, offs, L.SEG_WI, L.J_MAXB)
    a0 = fv(x, offs, L.SEG_S, L.F_MAXA0)
    cnt = fv(xi, offs, L.SEG_SI, L.I_MAXCNT)
    cand = fv(xi, offs, L.SEG_SI, L.I_MAXCAND).reshape((3, Wc))
    dist = 0.0
    for k in range(r):
        u = a[k] - a0[k]
        dist += u * u
    far = not (math.sqrt(dist) <= sc[L.S_MAX_RHO])
    for f in range(3):
        if cnt[f] == 0:
            far = True
    if far:
        margin = sc[L.S_MAX_MARGIN]
        for k in range(r):
            a0[k] = a[k]
        T0 = np.empty(nt)
        for p in range(nt):
            T0[p] = mean[p] + dot(R[p], a, r)
        for f in range(3):
            top = -np.inf
            for p in range(bnd[f], bnd[f + 1]):
                top = max(top, T0[p])
            c = 0
            for p in range(bnd[f], bnd[f + 1]):
                if T0[p] >= top - margin:
                    if c < Wc:
                        cand[f, c] = p
                    c += 1
            cnt[f] = c if c <= Wc else -1
    for f in range(3):
        best = -np.inf
        if cnt[f] < 0:
            for p in range(bnd[f], bnd[f + 1]):
                best = max(best, mean[p] + dot(R[p], a, r))
        else:
            for c in range(cnt[f]):
                p = cand[f, c]
                best = max(best, mean[p] + dot(R[p], a, r))
        out[f] = best
