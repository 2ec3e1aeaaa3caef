"""Compiled scalar shock-expansion kernels for the Δt_AT heating refresh.

The same formulas as :mod:`hsv_gym.flow` (the reference implementation, with its input
validation and error messages): the weak oblique shock from the Thompson cubic with two
Newton polish steps (NACA 1135 Eq. 138), the Prandtl–Meyer function (Eq. 171) and its
inverse by Hall's (1975) start plus six Newton steps. Here they are written for scalars
and compiled, because a refresh needs only one solution per facet (four on the double
wedge) and the vectorised reference spends ~0.5 ms in numpy call overhead on them.

Failures (detached shock, expansion to vacuum) come back as NaN; the caller then reruns
the reference, which raises the descriptive error. ``tests/test_flow_kernels.py`` checks
these kernels against :mod:`hsv_gym.flow` to round-off.
"""

from __future__ import annotations

import math

import numpy as np

from hsv_gym._jit import guard_cache, njit

guard_cache()  # stale numba caches of the compiled set are dropped first

__all__ = ["facet_states", "edge_states", "intermittency", "panel_constants",
           "flux_from_constants", "panel_fluxes", "N_HEAT_CONST"]

#: fast-math without the no-NaN/no-Inf assumptions (non-finite values still show)
FM = {"contract", "reassoc", "arcp", "nsz"}


@njit(cache=True)
def _tan_theta(M, beta, g):
    s2 = math.sin(beta) ** 2
    return 2.0 / math.tan(beta) * (M * M * s2 - 1.0) / (M * M * (g + math.cos(2.0 * beta)) + 2.0)


@njit(cache=True)
def _dtan_theta_dbeta(M, beta, g):
    s = math.sin(beta)
    c = math.cos(beta)
    num = 2.0 * c / s * (M * M * s * s - 1.0)
    den = M * M * (g + math.cos(2.0 * beta)) + 2.0
    dnum = -2.0 * (M * M * s * s - 1.0) / (s * s) + 4.0 * M * M * c * c
    dden = -2.0 * M * M * math.sin(2.0 * beta)
    return (dnum * den - num * dden) / (den * den)


@njit(cache=True)
def _oblique(M, theta, g):
    """(M2, p2/p1, T2/T1, rho2/rho1) behind the weak shock; NaNs if detached."""
    M2s = M * M
    t = math.tan(theta)
    a = 1.0 + 0.5 * (g - 1.0) * M2s
    lam2 = (M2s - 1.0) ** 2 - 3.0 * a * (1.0 + 0.5 * (g + 1.0) * M2s) * t * t
    if not lam2 > 0.0:
        return np.nan, np.nan, np.nan, np.nan
    lam = math.sqrt(lam2)
    chi = ((M2s - 1.0) ** 3 - 9.0 * a * (a + 0.25 * (g + 1.0) * M2s * M2s) * t * t) / lam**3
    if abs(chi) > 1.0 + 1e-12:
        return np.nan, np.nan, np.nan, np.nan
    chi = min(max(chi, -1.0), 1.0)
    tan_b = (M2s - 1.0 + 2.0 * lam * math.cos((4.0 * math.pi + math.acos(chi)) / 3.0)) / (
        3.0 * a * t)
    mu = math.asin(1.0 / M)
    beta = math.atan(tan_b)
    for _ in range(2):
        step = (_tan_theta(M, beta, g) - t) / _dtan_theta_dbeta(M, beta, g)
        beta = min(max(beta - step, mu), 0.5 * math.pi)
    Mn1_2 = (M * math.sin(beta)) ** 2
    pr = 1.0 + 2.0 * g / (g + 1.0) * (Mn1_2 - 1.0)
    rr = (g + 1.0) * Mn1_2 / ((g - 1.0) * Mn1_2 + 2.0)
    Mn2_2 = (1.0 + 0.5 * (g - 1.0) * Mn1_2) / (g * Mn1_2 - 0.5 * (g - 1.0))
    M2 = math.sqrt(Mn2_2) / math.sin(beta - theta)
    return M2, pr, pr / rr, rr


@njit(cache=True)
def _nu(M, g):
    k = math.sqrt((g + 1.0) / (g - 1.0))
    m = math.sqrt(max(M * M - 1.0, 0.0))
    return k * math.atan(m / k) - math.atan(m)


@njit(cache=True)
def _expansion(M, theta, g):
    """(M2, p2/p1, T2/T1, rho2/rho1) of a Prandtl–Meyer expansion; NaNs at vacuum."""
    nmax = 0.5 * math.pi * (math.sqrt((g + 1.0) / (g - 1.0)) - 1.0)
    n = _nu(M, g) + theta
    if not n < nmax:
        return np.nan, np.nan, np.nan, np.nan
    if n > 0.0:
        y = (n / nmax) ** (2.0 / 3.0)
        M2 = (1.0 + 1.3604 * y + 0.0962 * y**2 - 0.5127 * y**3) / (
            1.0 - 0.6722 * y - 0.3278 * y**2)
        M2 = max(M2, 1.0 + 1e-12)
        for _ in range(6):
            dnu = math.sqrt(M2 * M2 - 1.0) / (M2 * (1.0 + 0.5 * (g - 1.0) * M2 * M2))
            M2 = max(M2 - (_nu(M2, g) - n) / max(dnu, 1e-300), 1.0 + 1e-12)
    else:
        M2 = 1.0
    Tr = (1.0 + 0.5 * (g - 1.0) * M * M) / (1.0 + 0.5 * (g - 1.0) * M2 * M2)
    return M2, Tr ** (g / (g - 1.0)), Tr, Tr ** (1.0 / (g - 1.0))


@njit(cache=True)
def _turn(M, theta, g):
    if theta > 0.0:
        return _oblique(M, theta, g)
    if theta < 0.0:
        return _expansion(M, -theta, g)
    return M, 1.0, 1.0, 1.0


@njit(cache=True)
def facet_states(theta, partner, front, mach, gamma):
    """Edge states of facets by the shock-expansion method.

    ``theta`` (G,) turning angles [rad] (> 0 compression); a front facet turns the free
    stream (Mach ``mach``), an aft facet (``front`` False) turns the state of its
    upstream facet ``partner[g] < g`` by ``theta[g] − theta[partner[g]]`` (facets in
    chord order, :attr:`hsv_gym.thermal.heating.SurfaceFlow.facets`). Returns (G, 4):
    M_e and the ratios p_e/p∞, T_e/T∞, ρ_e/ρ∞ (NaN where a shock detaches or the flow
    expands to vacuum).
    """
    G = theta.shape[0]
    out = np.empty((G, 4))
    for i in range(G):
        if front[i]:
            M2, pr, Tr, rr = _turn(mach, theta[i], gamma)
            out[i, 0] = M2
            out[i, 1] = pr
            out[i, 2] = Tr
            out[i, 3] = rr
        else:
            j = partner[i]
            M2, pr, Tr, rr = _turn(out[j, 0], theta[i] - theta[j], gamma)
            out[i, 0] = M2
            out[i, 1] = out[j, 1] * pr
            out[i, 2] = out[j, 2] * Tr
            out[i, 3] = out[j, 3] * rr
    return out


@njit(cache=True, fastmath=FM)
def intermittency(Re_x, tr_re, tr_ratio):
    """Turbulent intermittency γ(Re_x) in [0, 1]: smoothstep in log Re_x between the
    onset ``tr_re`` and ``tr_re·tr_ratio`` (abrupt when tr_ratio ≤ 1); same law as
    :meth:`hsv_gym.thermal.heating.SurfaceFlow.intermittency`."""
    if tr_ratio <= 1.0:
        return 1.0 if Re_x >= tr_re else 0.0
    u = math.log(max(Re_x, 1e-300) / tr_re) / math.log(tr_ratio)
    u = min(max(u, 0.0), 1.0)
    return u * u * (3.0 - 2.0 * u)


#: columns of the per-panel heating constants (:func:`panel_constants`)
N_HEAT_CONST = 8


@njit(cache=True, fastmath=FM)
def panel_constants(edge, eidx, x_run, R, g, tr_re, tr_ratio, C):
    """The wall-temperature-independent part of the Eckert heating of every panel p, from
    its edge state ``edge[eidx[p]]`` (rows M_e, p_e, T_e, ρ_e, U_e, μ_e: one per panel with
    eidx = 0…P−1, or one per planar facet with eidx the facet of each panel, which is
    the same numbers at a fraction of the cost): C (P, 8) = (a, p_e U_e x/R, γ_tr,
    T_aw,lam, T_aw,turb, h_lam factor, h_turb factor, τ factor) with T* = a + 0.58 T_w;
    the formulas of :func:`hsv_gym.flow.eckert_heating` (Pr = 0.71, laminar 0.664 Re*^-1/2
    with recovery Pr^1/2, turbulent 0.0592 Re*^-1/5 with recovery Pr^1/3, blended by the
    intermittency γ_tr(Re_x); x the running length, ≥ 1 mm)."""
    PR = 0.71
    cp = g * R / (g - 1.0)
    for p in range(x_run.shape[0]):
        e = eidx[p]
        M_e = edge[e, 0]
        p_e = edge[e, 1]
        T_e = edge[e, 2]
        U_e = edge[e, 4]
        x = max(x_run[p], 1.0e-3)
        Me2 = M_e * M_e
        Re_x = edge[e, 3] * U_e * x / edge[e, 5]
        gt = intermittency(Re_x, tr_re, tr_ratio)
        rec = 0.5 * (g - 1.0) * Me2
        hfac = (p_e / R) * U_e * cp * 0.5 * PR ** (-2.0 / 3.0)
        C[p, 0] = T_e * (1.0 + 0.032 * Me2 - 0.58)
        C[p, 1] = p_e * U_e * x / R
        C[p, 2] = gt
        C[p, 3] = T_e * (1.0 + PR**0.5 * rec)
        C[p, 4] = T_e * (1.0 + PR ** (1.0 / 3.0) * rec)
        C[p, 5] = (1.0 - gt) * 0.664 * hfac
        C[p, 6] = gt * 0.0592 * hfac
        C[p, 7] = 0.5 * (p_e / R) * U_e * U_e


@njit(cache=True, fastmath=FM)
def flux_from_constants(C, T_wall, eps_sigma, q, tau):
    """Net wall heat flux q [W/m²] (positive into the wall: convection − ε σ T_w⁴) and
    skin-friction shear τ [Pa] of every panel at wall temperatures T_wall [K], from the
    constants of :func:`panel_constants`. This is the one implementation of the Eckert
    flux: :class:`~hsv_gym.thermal.heating.PreparedHeating`, the thermal ROM march and the
    simulator's Δt_AT refresh all run it."""
    for p in range(T_wall.shape[0]):
        T_w = T_wall[p]
        gt = C[p, 2]
        T_ref = C[p, 0] + 0.58 * T_w
        mu = 1.458e-6 * T_ref * math.sqrt(T_ref) / (T_ref + 110.4)
        Re = C[p, 1] / (T_ref * mu)
        r5 = 1.0 / math.sqrt(Re)
        r2 = Re**-0.2
        Tw2 = T_w * T_w
        q[p] = (C[p, 5] * r5 * (C[p, 3] - T_w) + C[p, 6] * r2 * (C[p, 4] - T_w)) / T_ref \
            - eps_sigma * Tw2 * Tw2
        tau[p] = ((1.0 - gt) * 0.664 * r5 + gt * 0.0592 * r2) * C[p, 7] / T_ref


@njit(cache=True, fastmath=FM)
def edge_states(red, inv, fs_T, fs_p, fs_rho, g, R, out):
    """Edge states (n, 6) = M_e, p_e, T_e, ρ_e, U_e, μ_e of rows ``red[inv[i]]`` of the
    facet ratios (G, 4) of :func:`facet_states` (Sutherland μ); inv = 0…G−1 gives one
    row per facet."""
    for p in range(inv.shape[0]):
        j = inv[p]
        M = red[j, 0]
        T = fs_T * red[j, 2]
        out[p, 0] = M
        out[p, 1] = fs_p * red[j, 1]
        out[p, 2] = T
        out[p, 3] = fs_rho * red[j, 3]
        out[p, 4] = M * math.sqrt(g * R * T)
        out[p, 5] = 1.458e-6 * T**1.5 / (T + 110.4)


@njit(cache=True, fastmath=FM)
def panel_fluxes(edge, eidx, x_run, T_wall, R, g, tr_re, tr_ratio, eps_sigma, q, tau):
    """:func:`panel_constants` then :func:`flux_from_constants`: edge states (rows
    ``eidx[p]`` for panel p), wall temperatures T_wall (P,) [K] → q (P,) [W/m²],
    τ (P,) [Pa]."""
    C = np.empty((x_run.shape[0], N_HEAT_CONST))
    panel_constants(edge, eidx, x_run, R, g, tr_re, tr_ratio, C)
    flux_from_constants(C, T_wall, eps_sigma, q, tau)
