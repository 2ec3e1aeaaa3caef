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

from hsv_gym._jit import njit

__all__ = ["facet_states"]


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
    stream (Mach ``mach``), an aft facet (``front`` False) turns the state of its front
    facet ``partner[g]`` by ``theta[g] − theta[partner[g]]``. Returns (G, 4): M_e and the
    ratios p_e/p∞, T_e/T∞, ρ_e/ρ∞ (NaN where a shock detaches or the flow expands to
    vacuum).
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
    for i in range(G):
        if not front[i]:
            j = partner[i]
            M2, pr, Tr, rr = _turn(out[j, 0], theta[i] - theta[j], gamma)
            out[i, 0] = M2
            out[i, 1] = out[j, 1] * pr
            out[i, 2] = out[j, 2] * Tr
            out[i, 3] = out[j, 3] * rr
    return out
