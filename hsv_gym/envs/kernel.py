"""The envs' compiled step: one call per control step of the whole batch.

:func:`control_step` (and its serial twin) takes the action of every active member
through the actuator command, the k aeroelastic substeps and their Δt_AT refreshes
(:func:`hsv_gym.dynamics.step.run_member`, which also sums the substep statistics), then
forms the reward terms, the termination reason, the numbers ``info`` reports and the
observation, all into preallocated arrays. The vocabulary — which block goes where in the
observation, which column of the output arena holds what, which reward terms and
termination reasons exist, which env parameters there are — is the MDP table of
:mod:`hsv_gym.envs.mdp`; this module only holds the arithmetic, written once per member
(numba folds the table's integer constants; the observation's block offsets travel in
the env parameter vector ``ep``). The numpy reference of the reward is
:func:`hsv_gym.envs.rewards.reward_terms` (tests/test_mdp.py checks the two agree).
"""

from __future__ import annotations

import math

import numpy as np
from numba import prange

from hsv_gym._jit import guard_cache, njit
from hsv_gym.dynamics import layout as L
from hsv_gym.dynamics.kernels import FM, alpha_net_at, fv, maxima_member
from hsv_gym.dynamics.step import run_member, schedule_value, tip_elastic
from hsv_gym.envs import mdp as M

guard_cache()  # stale numba caches of the compiled set are dropped first

__all__ = ["control_step", "control_step_serial", "env_observe"]


@njit(cache=True, fastmath=FM, inline="always")
def ob(ep, block):
    """Start of observation block ``block`` (an ``OB_*`` index) in the raw vector."""
    return int(ep[M.P_OB0 + block])


@njit(cache=True, fastmath=FM, inline="always")
def ref_at(e, offs, t):
    """δ_ref(t) [rad] of the member whose env row is ``e``."""
    return schedule_value(fv(e, offs, L.SEG_E, M.E_REFT), fv(e, offs, L.SEG_E, M.E_REFV), t)


@njit(cache=True, fastmath=FM)
def info_member(W, WI, offs, x, xi, e, ep, o):
    """The physical numbers ``info`` reports (SI, :data:`hsv_gym.envs.mdp.INFO_FIELDS`)
    into the output row ``o``; the temperature maxima are updated first."""
    dt = W[offs[L.SEG_W + L.W_SCAL] + L.S_DT]
    S = L.SEG_S
    T = np.empty(3)
    maxima_member(W, WI, offs, x, xi, T)
    t = xi[L.I_STEP] * dt
    act = fv(x, offs, S, L.F_ACT)
    F_wb = fv(x, offs, S, L.F_FWB)
    q_n = fv(x, offs, S, L.F_QN)
    q_nm1 = fv(x, offs, S, L.F_QNM1)
    o[M.O_TIME] = t
    o[M.O_DELTA] = act[0]
    o[M.O_DRATE] = act[1]
    o[M.O_DREF] = ref_at(e, offs, t)
    o[M.O_DTARGET] = e[offs[L.SEG_E + M.E_TARGET]]
    o[M.O_MY] = F_wb[1]
    o[M.O_MQS] = x[offs[S + L.F_MQS]]
    o[M.O_FZ] = F_wb[0]
    o[M.O_FUSZ] = q_n[0] - e[offs[L.SEG_E + M.E_ZEQ]]
    o[M.O_FUSZD] = (q_n[0] - q_nm1[0]) / dt
    o[M.O_TIP] = tip_elastic(W, WI, offs, x)
    o[M.O_TMAX] = T[0]
    o[M.O_SKIN] = T[1]
    o[M.O_SHIELD] = T[2]
    o[M.O_MACH] = x[offs[S + L.F_MACH]]
    o[M.O_ALT] = x[offs[S + L.F_ALT]]
    o[M.O_ALPHA] = x[offs[S + L.F_ALPHA]]
    an = alpha_net_at(x, offs, xi[L.I_STEP], dt)
    o[M.O_AN] = an
    o[M.O_AN_IN] = 1.0 if (an >= ep[M.P_AN_LO] - 1e-12 and an <= ep[M.P_AN_HI] + 1e-12) \
        else 0.0
    o[M.O_SECANT] = xi[L.I_SECANT]
    dims = fv(WI, offs, L.SEG_WI, L.J_DIMS)
    lo = fv(W, offs, L.SEG_W, L.W_KRLO)
    hi = fv(W, offs, L.SEG_W, L.W_KRHI)
    a = fv(x, offs, S, L.F_A)
    ext = 0.0
    for j in range(dims[L.D_DK]):
        s = (a[j] - lo[j]) / (hi[j] - lo[j])
        if s < -0.05 or s > 1.05:
            ext = 1.0
    o[M.O_EXTRAP] = ext


@njit(cache=True, fastmath=FM)
def observe_member(W, WI, offs, x, xi, e, ep, o, raw, obs):
    """Observation of one member (:data:`hsv_gym.envs.mdp.OBSERVATION`, block by block at
    the offsets in ``ep``): O(1)-scaled float64 values in ``raw``, then NaN → 0, clipped to
    the bounds and cast in ``obs``."""
    dims = fv(WI, offs, L.SEG_WI, L.J_DIMS)
    m = dims[L.D_M]
    dt = W[offs[L.SEG_W + L.W_SCAL] + L.S_DT]
    S = L.SEG_S
    d_n = fv(x, offs, S, L.F_DN)
    d_nm1 = fv(x, offs, S, L.F_DNM1)
    q_n = fv(x, offs, S, L.F_QN)
    q_nm1 = fv(x, offs, S, L.F_QNM1)
    act = fv(x, offs, S, L.F_ACT)
    F_wb = fv(x, offs, S, L.F_FWB)
    dmax = ep[M.P_DMAX]
    raw[ob(ep, M.OB_FORCE_Z)] = F_wb[0] / ep[M.P_FREF]
    raw[ob(ep, M.OB_MOMENT_Y)] = F_wb[1] / ep[M.P_MREF]
    raw[ob(ep, M.OB_MOMENT_QS)] = x[offs[S + L.F_MQS]] / ep[M.P_MREF]
    c = ob(ep, M.OB_MODAL_D)
    for k in range(m):
        raw[c + k] = d_n[k] / ep[M.P_DREF]
    c = ob(ep, M.OB_MODAL_DDOT)
    for k in range(m):
        raw[c + k] = (d_n[k] - d_nm1[k]) / (dt * ep[M.P_DDREF])
    c = ob(ep, M.OB_FUSELAGE)
    raw[c] = (q_n[0] - e[offs[L.SEG_E + M.E_ZEQ]]) / ep[M.P_ZREF]
    raw[c + 1] = (q_n[0] - q_nm1[0]) / (dt * ep[M.P_ZDREF])
    c = ob(ep, M.OB_ACTUATOR)
    raw[c] = act[0] / dmax
    raw[c + 1] = act[1] / (ep[M.P_OMEGA] * dmax)
    t = xi[L.I_STEP] * dt
    c = ob(ep, M.OB_REFERENCE)
    raw[c] = ref_at(e, offs, t) / dmax
    raw[c + 1] = ref_at(e, offs, t + ep[M.P_CDT]) / dmax
    raw[ob(ep, M.OB_LAST_ACTION)] = e[offs[L.SEG_E + M.E_PREV]]
    c = ob(ep, M.OB_FLIGHT)
    raw[c] = 2.0 * (x[offs[S + L.F_MACH]] - ep[M.P_MACH_LO]) / (
        ep[M.P_MACH_HI] - ep[M.P_MACH_LO]) - 1.0
    raw[c + 1] = 2.0 * (x[offs[S + L.F_ALT]] - ep[M.P_ALT_LO]) / (
        ep[M.P_ALT_HI] - ep[M.P_ALT_LO]) - 1.0
    raw[c + 2] = 2.0 * (x[offs[S + L.F_ALPHA]] - ep[M.P_AN_LO]) / (
        ep[M.P_AN_HI] - ep[M.P_AN_LO]) - 1.0
    c = ob(ep, M.OB_THERMAL)
    raw[c] = o[M.O_SKIN] / ep[M.P_TSKIN]
    raw[c + 1] = o[M.O_SHIELD] / ep[M.P_TSHIELD]
    raw[ob(ep, M.OB_TIME)] = t / ep[M.P_DURATION]
    clip_obs(raw, ep, obs)


@njit(cache=True, fastmath=FM)
def clip_obs(raw, ep, obs):
    """obs = float32(clip(raw with NaN → 0, low, high)); bounds in ep[EP_LOW:]."""
    n = raw.shape[0]
    for k in range(n):
        v = raw[k]
        if not math.isfinite(v):
            v = 0.0
        lo = ep[M.EP_LOW + k]
        hi = ep[M.EP_LOW + n + k]
        obs[k] = np.float32(min(max(v, lo), hi))


@njit(cache=True, fastmath=FM)
def finish_member(W, WI, offs, x, xi, e, ep, action, n_steps, status, o):
    """Termination (the first matching reason of :data:`hsv_gym.envs.mdp.TERMINATIONS`),
    the reward terms (:data:`hsv_gym.envs.mdp.REWARD_TERMS`; numpy reference
    :func:`hsv_gym.envs.rewards.reward_terms`), their sum and the truncation flag of one
    member after its control period."""
    S = L.SEG_S
    m = fv(WI, offs, L.SEG_WI, L.J_DIMS)[L.D_M]
    diverged = status != L.STATUS_OK
    act = fv(x, offs, S, L.F_ACT)
    F_wb = fv(x, offs, S, L.F_FWB)
    d_n = fv(x, offs, S, L.F_DN)
    finite = math.isfinite(F_wb[0]) and math.isfinite(F_wb[1]) and math.isfinite(o[M.O_TMAX])
    for k in range(m):
        finite = finite and math.isfinite(d_n[k])
    reason = M.R_NONE
    if diverged or not finite:
        reason = M.R_DIVERGENCE
    elif o[M.O_SKIN] > ep[M.P_TSKIN] or o[M.O_SHIELD] > ep[M.P_TSHIELD]:
        reason = M.R_THERMAL
    elif abs(F_wb[1]) > ep[M.P_MLIM] or o[M.O_TIP] > ep[M.P_TIPLIM]:
        reason = M.R_STRUCTURAL
    elif (abs(act[0]) >= ep[M.P_ADLIM] * (1 - 1e-9)
          or abs(act[1]) >= ep[M.P_ARLIM] * (1 - 1e-9)):
        reason = M.R_ACTUATOR
    terminated = reason != M.R_NONE
    bad = diverged or not finite
    k = max(n_steps, 1)
    prev = e[offs[L.SEG_E + M.E_PREV]]
    rate = action - prev
    st = offs[L.SEG_E + M.E_STATS]
    w = M.P_W0
    # the terms (table order of mdp.REWARD_TERMS): one line each, then in the sum below
    rm = -ep[w + M.RT_MOMENT] * e[st + L.ST_MOMENT] / k
    rt = -ep[w + M.RT_TRACKING] * e[st + L.ST_TRACKING] / k
    re = -ep[w + M.RT_EFFORT] * rate * rate
    rterm = -ep[w + M.RT_TERMINATION] if terminated else 0.0
    if bad:  # a diverged step keeps only the termination penalty
        rm = 0.0
        rt = 0.0
        re = 0.0
    r = o[M.O_TERM0:M.O_TERM0 + M.N_TERMS]
    r[M.RT_MOMENT] = rm
    r[M.RT_TRACKING] = rt
    r[M.RT_EFFORT] = re
    r[M.RT_TERMINATION] = rterm
    o[M.O_REWARD] = ((rm + rt) + re) + rterm
    o[M.O_TERM] = 1.0 if terminated else 0.0
    t = xi[L.I_STEP] * W[offs[L.SEG_W + L.W_SCAL] + L.S_DT]
    o[M.O_TRUNC] = 1.0 if (t >= ep[M.P_DURATION] - 1e-9 and not terminated) else 0.0
    o[M.O_DIV] = 1.0 if bad else 0.0
    o[M.O_REASON] = reason
    e[offs[L.SEG_E + M.E_PREV]] = action
    return bad


@njit(cache=True, fastmath=FM)
def control_member(W, WI, offs, X, XI, E, ep, actions, n_steps, zp, O, raw, obs, i):
    """One control step of member i (see :func:`control_step`)."""
    a = min(max(actions[i], -1.0), 1.0)
    target = a * ep[M.P_DMAX]
    cmd = ep[M.P_OMEGA] * target
    rec = np.empty((0, 1, 1))
    e = E[i]
    st = run_member(W, WI, offs, X[i], XI[i], cmd, n_steps, zp, rec, i,
                    fv(e, offs, L.SEG_E, M.E_STATS), fv(e, offs, L.SEG_E, M.E_REFT),
                    fv(e, offs, L.SEG_E, M.E_REFV), ep[M.P_MREF:M.P_MREF + 2])
    e[offs[L.SEG_E + M.E_TARGET]] = target
    info_member(W, WI, offs, X[i], XI[i], e, ep, O[i])
    bad = finish_member(W, WI, offs, X[i], XI[i], e, ep, a, n_steps, st, O[i])
    if not bad:
        observe_member(W, WI, offs, X[i], XI[i], e, ep, O[i], raw[i], obs[i])


@njit(cache=True, fastmath=FM, parallel=True)
def control_step(W, WI, offs, X, XI, E, ep, actions, active, n_steps, zp, O, raw, obs):
    """One control step of every active member, split over threads: action a ∈ [−1, 1]
    (clipped) → target δ = a δ_max → Eq. (36) command ω δ held for ``n_steps`` substeps
    → reward terms, flags and info numbers in ``O`` (N, len(OUT_NAMES)) → observation in
    ``raw`` (float64) and ``obs`` (float32), not rewritten for a diverged member.
    Inactive members are not touched."""
    for i in prange(X.shape[0]):
        if active[i]:
            control_member(W, WI, offs, X, XI, E, ep, actions, n_steps, zp, O, raw, obs, i)


@njit(cache=True, fastmath=FM)
def control_step_serial(W, WI, offs, X, XI, E, ep, actions, active, n_steps, zp, O, raw,
                        obs):
    """:func:`control_step` on the calling thread (the single env; a vector env with one
    thread): the same member code, no thread-pool round trip."""
    for i in range(X.shape[0]):
        if active[i]:
            control_member(W, WI, offs, X, XI, E, ep, actions, n_steps, zp, O, raw, obs, i)


@njit(cache=True, fastmath=FM)
def env_observe(W, WI, offs, X, XI, E, ep, idx, O, raw, obs):
    """Info numbers and observation of the members ``idx`` at their current state (after a
    reset): reward terms and flags zero."""
    for c in range(idx.shape[0]):
        i = idx[c]
        for k in range(M.O_INFO):
            O[i, k] = 0.0
        info_member(W, WI, offs, X[i], XI[i], E[i], ep, O[i])
        observe_member(W, WI, offs, X[i], XI[i], E[i], ep, O[i], raw[i], obs[i])
