"""The batched production step: one compiled call per control step.

Two entry points share one member routine (:func:`run_member`):

* :func:`advance_batch` — the simulator's call (:meth:`Simulation.advance`): every
  active member advances ``n_steps`` aeroelastic steps with its held command, doing its
  own Δt_AT refresh when due (E3: in compiled code), optionally recording per-step
  outputs;
* :func:`control_step` — the envs' call: zero-order-hold action → the same k substeps
  and refreshes → reward terms accumulated per substep → termination flags, the numbers
  ``info`` reports, and the observation, all written into preallocated arrays.

The batch is split over threads (numba ``prange``); members are independent and each
runs the same scalar code, so results do not depend on the batch size or the thread
count (bitwise). Each entry point has a serial twin (``*_serial``) over the same member
routine, for N = 1 and one-thread runs: a thread-pool round trip costs microseconds on
an idle machine and can cost milliseconds on a busy one. Arguments are the flat arenas
of :mod:`hsv_gym.dynamics.layout`, so a call costs a few microseconds of dispatch, not
one per field.

A member whose step fails (non-finite state, secant without convergence, singular
stiffness, failed edge-state solution) is restored to the state it had before the call
(its substep block; the refreshed operators are kept) and reports the STATUS_* code in
its ``status`` int field; the other members are unaffected.
"""

from __future__ import annotations

import math

import numpy as np
from numba import prange

from hsv_gym._jit import guard_cache, njit
from hsv_gym.dynamics import layout as L
from hsv_gym.dynamics.kernels import (
    FM,
    alpha_net_at,
    dot,
    factor_member,
    fm,
    friction_member,
    fv,
    heating_member,
    kriging_member,
    maxima_member,
    refresh_member,
    substep_member,
    thermal_catch_up,
)

guard_cache()  # stale numba caches of the compiled set are dropped first

__all__ = ["advance_batch", "advance_batch_serial", "control_step", "control_step_serial",
           "env_observe", "refresh_batch", "REC_COLUMNS", "REASON_NAMES"]

#: columns of the per-step record of advance_batch (then the m Ritz coordinates)
REC_COLUMNS = ("M_y", "M_qs", "delta", "F_z", "z")
#: termination reason codes (0 = none), first match wins
REASON_NAMES = (None, "numerical_divergence", "thermal_limit", "structural_limit",
                "actuator_limit")


@njit(cache=True, fastmath=FM, inline="always")
def ref_value(e, offs, t):
    """δ_ref(t) [rad] of a member: right-continuous steps (switch times ``ref_t``, +inf
    padded; levels ``ref_v``), with the 1e-12 s tolerance of ReferenceSchedule.value."""
    rt = fv(e, offs, L.SEG_E, L.E_REFT)
    j = 0
    for c in range(rt.shape[0]):
        if rt[c] <= t + 1e-12:
            j += 1
    return fv(e, offs, L.SEG_E, L.E_REFV)[j]


@njit(cache=True, fastmath=FM)
def run_member(W, WI, offs, x, xi, cmd, n_steps, zp, rec, i, e, ep, env_on):
    """Advance one member ``n_steps`` steps (refreshing when due if the operator set
    refreshes in compiled code); record row i of ``rec`` when it has n_steps rows;
    accumulate the reward errors in the env row ``e`` when ``env_on``. Returns STATUS_*;
    on failure the member's substep block and step counters are restored."""
    dims = fv(WI, offs, L.SEG_WI, L.J_DIMS)
    m = dims[L.D_M]
    Pa = dims[L.D_PA]
    r = dims[L.D_R]
    n_at = dims[L.D_NAT]
    n_ht = dims[L.D_NHT]
    thermal = dims[L.D_THERMAL] != 0
    refresh = dims[L.D_REFRESH]
    pending = 0  # thermal ROM steps not yet applied (thermal_catch_up)
    dyn_end = offs[L.SEG_S + L.F_DYN_LAST + 1]
    save = x[:dyn_end].copy()
    step0 = xi[L.I_STEP]
    upd0 = xi[L.I_SECANT]
    nv = max(Pa, r)
    scr_v = np.empty(nv)
    scr_w = np.empty(Pa)
    scr = np.empty((8, max(m, 2)))
    dt = W[offs[L.SEG_W + L.W_SCAL] + L.S_DT]
    do_rec = rec.shape[0] == n_steps and n_steps > 0
    status = L.STATUS_OK
    if env_on:
        e[offs[L.SEG_E + L.E_ACCM]] = 0.0
        e[offs[L.SEG_E + L.E_ACCT]] = 0.0
    for j in range(n_steps):
        step = xi[L.I_STEP]
        if refresh == 1 and step > 0 and step % n_at == 0:
            if not thermal_catch_up(W, WI, offs, x, pending):
                status = L.STATUS_NONFINITE
                break
            pending = 0
            status = refresh_member(W, WI, offs, x, step)
            if status != L.STATUS_OK:
                break
        status = substep_member(W, WI, offs, x, xi, cmd, zp[j], scr_v, scr_w, scr)
        if status != L.STATUS_OK:
            break
        if thermal and xi[L.I_STEP] % n_ht == 0:
            pending += 1
        F_wb = fv(x, offs, L.SEG_S, L.F_FWB)
        M_qs = x[offs[L.SEG_S + L.F_MQS]]
        delta = x[offs[L.SEG_S + L.F_ACT]]
        if do_rec:
            row = rec[j, i]
            row[0] = F_wb[1]
            row[1] = M_qs
            row[2] = delta
            row[3] = F_wb[0]
            row[4] = x[offs[L.SEG_S + L.F_QN]]
            d_n = fv(x, offs, L.SEG_S, L.F_DN)
            for k in range(m):
                row[5 + k] = d_n[k]
        if env_on:
            em = (F_wb[1] - M_qs) / ep[L.P_MREF]
            et = (delta - ref_value(e, offs, xi[L.I_STEP] * dt)) / ep[L.P_DMAX]
            e[offs[L.SEG_E + L.E_ACCM]] += em * em
            e[offs[L.SEG_E + L.E_ACCT]] += et * et
    if status == L.STATUS_OK and not thermal_catch_up(W, WI, offs, x, pending):
        status = L.STATUS_NONFINITE
    if status != L.STATUS_OK:
        x[:dyn_end] = save
        xi[L.I_STEP] = step0
        xi[L.I_SECANT] = upd0
    xi[L.I_STATUS] = status
    return status


@njit(cache=True, fastmath=FM, parallel=True)
def advance_batch(W, WI, offs, X, XI, cmd, active, n_steps, zp, rec):
    """:func:`run_member` for every active member, split over threads (simulator call).
    ``rec`` (n_steps, N, 5 + m) or an empty (0, N, 5 + m) array; ``zp`` (n_steps,)
    prescribed attachment z [m] (fuselage mode 2). Returns the number of failed members
    (their ``status`` says why)."""
    N = X.shape[0]
    e = np.empty(0)
    fails = np.zeros(N, dtype=np.int64)
    for i in prange(N):
        if active[i]:
            st = run_member(W, WI, offs, X[i], XI[i], cmd[i], n_steps, zp, rec, i, e, e,
                            False)
            fails[i] = 1 if st != L.STATUS_OK else 0
    return int(fails.sum())


@njit(cache=True, fastmath=FM)
def advance_batch_serial(W, WI, offs, X, XI, cmd, active, n_steps, zp, rec):
    """:func:`advance_batch` on the calling thread (N = 1, or one thread): no thread-pool
    round trip, which on a loaded machine can cost milliseconds."""
    N = X.shape[0]
    e = np.empty(0)
    fails = 0
    for i in range(N):
        if active[i]:
            st = run_member(W, WI, offs, X[i], XI[i], cmd[i], n_steps, zp, rec, i, e, e,
                            False)
            fails += 1 if st != L.STATUS_OK else 0
    return fails


@njit(cache=True, fastmath=FM)
def tip_elastic(W, WI, offs, x):
    """max |elastic z| over the three probe nodes (37, 247, 475) [m]."""
    m = fv(WI, offs, L.SEG_WI, L.J_DIMS)[L.D_M]
    phi = fm(W, offs, L.SEG_W, L.W_PROBE, 3, m)
    d_n = fv(x, offs, L.SEG_S, L.F_DN)
    tip = 0.0
    for p in range(3):
        z = abs(dot(phi[p], d_n, m))
        if not (z <= tip):  # NaN propagates
            tip = z
    return tip


@njit(cache=True, fastmath=FM)
def info_member(W, WI, offs, x, xi, e, ep, o):
    """The physical numbers ``info`` reports (SI) into the output row ``o``; the
    temperature maxima are updated first."""
    dt = W[offs[L.SEG_W + L.W_SCAL] + L.S_DT]
    S = L.SEG_S
    T = np.empty(3)
    maxima_member(W, WI, offs, x, xi, T)
    t = xi[L.I_STEP] * dt
    act = fv(x, offs, S, L.F_ACT)
    F_wb = fv(x, offs, S, L.F_FWB)
    q_n = fv(x, offs, S, L.F_QN)
    q_nm1 = fv(x, offs, S, L.F_QNM1)
    o[L.O_TIME] = t
    o[L.O_DELTA] = act[0]
    o[L.O_DRATE] = act[1]
    o[L.O_DREF] = ref_value(e, offs, t)
    o[L.O_DTARGET] = e[offs[L.SEG_E + L.E_TARGET]]
    o[L.O_MY] = F_wb[1]
    o[L.O_MQS] = x[offs[S + L.F_MQS]]
    o[L.O_FZ] = F_wb[0]
    o[L.O_FUSZ] = q_n[0] - e[offs[L.SEG_E + L.E_ZEQ]]
    o[L.O_FUSZD] = (q_n[0] - q_nm1[0]) / dt
    o[L.O_TIP] = tip_elastic(W, WI, offs, x)
    o[L.O_TMAX] = T[0]
    o[L.O_SKIN] = T[1]
    o[L.O_SHIELD] = T[2]
    o[L.O_MACH] = x[offs[S + L.F_MACH]]
    o[L.O_ALT] = x[offs[S + L.F_ALT]]
    o[L.O_ALPHA] = x[offs[S + L.F_ALPHA]]
    an = alpha_net_at(x, offs, xi[L.I_STEP], dt)
    o[L.O_AN] = an
    o[L.O_AN_IN] = 1.0 if (an >= ep[L.P_AN_LO] - 1e-12 and an <= ep[L.P_AN_HI] + 1e-12) \
        else 0.0
    o[L.O_SECANT] = xi[L.I_SECANT]
    dims = fv(WI, offs, L.SEG_WI, L.J_DIMS)
    lo = fv(W, offs, L.SEG_W, L.W_KRLO)
    hi = fv(W, offs, L.SEG_W, L.W_KRHI)
    a = fv(x, offs, S, L.F_A)
    ext = 0.0
    for j in range(dims[L.D_DK]):
        s = (a[j] - lo[j]) / (hi[j] - lo[j])
        if s < -0.05 or s > 1.05:
            ext = 1.0
    o[L.O_EXTRAP] = ext


@njit(cache=True, fastmath=FM)
def observe_member(W, WI, offs, x, xi, e, ep, o, raw, obs):
    """Observation of one member (see envs.pitch_base.observation_layout): O(1)-scaled
    float64 values in ``raw``, then NaN → 0, clipped to the bounds and cast in ``obs``."""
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
    dmax = ep[L.P_DMAX]
    raw[0] = F_wb[0] / ep[L.P_FREF]
    raw[1] = F_wb[1] / ep[L.P_MREF]
    raw[2] = x[offs[S + L.F_MQS]] / ep[L.P_MREF]
    c = 3
    for k in range(m):
        raw[c + k] = d_n[k] / ep[L.P_DREF]
    c += m
    for k in range(m):
        raw[c + k] = (d_n[k] - d_nm1[k]) / (dt * ep[L.P_DDREF])
    c += m
    raw[c] = (q_n[0] - e[offs[L.SEG_E + L.E_ZEQ]]) / ep[L.P_ZREF]
    raw[c + 1] = (q_n[0] - q_nm1[0]) / (dt * ep[L.P_ZDREF])
    raw[c + 2] = act[0] / dmax
    raw[c + 3] = act[1] / (ep[L.P_OMEGA] * dmax)
    t = xi[L.I_STEP] * dt
    raw[c + 4] = ref_value(e, offs, t) / dmax
    raw[c + 5] = ref_value(e, offs, t + ep[L.P_CDT]) / dmax
    raw[c + 6] = e[offs[L.SEG_E + L.E_PREV]]
    raw[c + 7] = 2.0 * (x[offs[S + L.F_MACH]] - ep[L.P_MACH_LO]) / (
        ep[L.P_MACH_HI] - ep[L.P_MACH_LO]) - 1.0
    raw[c + 8] = 2.0 * (x[offs[S + L.F_ALT]] - ep[L.P_ALT_LO]) / (
        ep[L.P_ALT_HI] - ep[L.P_ALT_LO]) - 1.0
    raw[c + 9] = 2.0 * (x[offs[S + L.F_ALPHA]] - ep[L.P_AN_LO]) / (
        ep[L.P_AN_HI] - ep[L.P_AN_LO]) - 1.0
    raw[c + 10] = o[L.O_SKIN] / ep[L.P_TSKIN]
    raw[c + 11] = o[L.O_SHIELD] / ep[L.P_TSHIELD]
    raw[c + 12] = t / ep[L.P_DURATION]
    clip_obs(raw, ep, obs)


@njit(cache=True, fastmath=FM)
def clip_obs(raw, ep, obs):
    """obs = float32(clip(raw with NaN → 0, low, high)); bounds in ep[EP_LOW:]."""
    n = raw.shape[0]
    for k in range(n):
        v = raw[k]
        if not math.isfinite(v):
            v = 0.0
        lo = ep[L.EP_LOW + k]
        hi = ep[L.EP_LOW + n + k]
        obs[k] = np.float32(min(max(v, lo), hi))


@njit(cache=True, fastmath=FM)
def finish_member(W, WI, offs, x, xi, e, ep, action, n_steps, status, o):
    """Reward terms, termination (first matching reason) and truncation of one member
    after its control period (see :mod:`hsv_gym.envs.rewards`)."""
    S = L.SEG_S
    m = fv(WI, offs, L.SEG_WI, L.J_DIMS)[L.D_M]
    diverged = status != L.STATUS_OK
    act = fv(x, offs, S, L.F_ACT)
    F_wb = fv(x, offs, S, L.F_FWB)
    d_n = fv(x, offs, S, L.F_DN)
    finite = math.isfinite(F_wb[0]) and math.isfinite(F_wb[1]) and math.isfinite(o[L.O_TMAX])
    for k in range(m):
        finite = finite and math.isfinite(d_n[k])
    reason = 0
    if diverged or not finite:
        reason = 1
    elif o[L.O_SKIN] > ep[L.P_TSKIN] or o[L.O_SHIELD] > ep[L.P_TSHIELD]:
        reason = 2
    elif abs(F_wb[1]) > ep[L.P_MLIM] or o[L.O_TIP] > ep[L.P_TIPLIM]:
        reason = 3
    elif (abs(act[0]) >= ep[L.P_ADLIM] * (1 - 1e-9)
          or abs(act[1]) >= ep[L.P_ARLIM] * (1 - 1e-9)):
        reason = 4
    terminated = reason != 0
    bad = diverged or not finite
    k = max(n_steps, 1)
    prev = e[offs[L.SEG_E + L.E_PREV]]
    rate = action - prev
    rm = -ep[L.P_WM] * e[offs[L.SEG_E + L.E_ACCM]] / k
    rt = -ep[L.P_WT] * e[offs[L.SEG_E + L.E_ACCT]] / k
    re = -ep[L.P_WE] * rate * rate
    rterm = -ep[L.P_WTERM] if terminated else 0.0
    if bad:
        rm = 0.0
        rt = 0.0
        re = 0.0
    o[L.O_RM] = rm
    o[L.O_RT] = rt
    o[L.O_RE] = re
    o[L.O_RTERM] = rterm
    o[L.O_REWARD] = ((rm + rt) + re) + rterm
    o[L.O_TERM] = 1.0 if terminated else 0.0
    t = xi[L.I_STEP] * W[offs[L.SEG_W + L.W_SCAL] + L.S_DT]
    o[L.O_TRUNC] = 1.0 if (t >= ep[L.P_DURATION] - 1e-9 and not terminated) else 0.0
    o[L.O_DIV] = 1.0 if bad else 0.0
    o[L.O_REASON] = reason
    e[offs[L.SEG_E + L.E_PREV]] = action
    return bad


@njit(cache=True, fastmath=FM)
def control_member(W, WI, offs, X, XI, E, ep, actions, n_steps, zp, O, raw, obs, i):
    """One control step of member i (see :func:`control_step`)."""
    a = min(max(actions[i], -1.0), 1.0)
    target = a * ep[L.P_DMAX]
    cmd = ep[L.P_OMEGA] * target
    rec = np.empty((0, 1, 1))
    st = run_member(W, WI, offs, X[i], XI[i], cmd, n_steps, zp, rec, i, E[i], ep, True)
    E[i, offs[L.SEG_E + L.E_TARGET]] = target
    info_member(W, WI, offs, X[i], XI[i], E[i], ep, O[i])
    bad = finish_member(W, WI, offs, X[i], XI[i], E[i], ep, a, n_steps, st, O[i])
    if not bad:
        observe_member(W, WI, offs, X[i], XI[i], E[i], ep, O[i], raw[i], obs[i])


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
        for k in range(L.O_TIME):
            O[i, k] = 0.0
        info_member(W, WI, offs, X[i], XI[i], E[i], ep, O[i])
        observe_member(W, WI, offs, X[i], XI[i], E[i], ep, O[i], raw[i], obs[i])


@njit(cache=True, fastmath=FM)
def refresh_batch(W, WI, offs, X, XI, idx, heating, stiffness, factor):
    """The pieces of the Δt_AT refresh for members ``idx`` at their current step (reset,
    external E2 refresh, set_state): heating/friction, kriged stiffness, factorisation.
    Returns the number of failed members (``status`` says why)."""
    fails = np.zeros(idx.shape[0], dtype=np.int64)
    for c in range(idx.shape[0]):
        i = idx[c]
        x = X[i]
        xi = XI[i]
        st = L.STATUS_OK
        if heating and not heating_member(W, WI, offs, x, xi[L.I_STEP]):
            st = L.STATUS_REFRESH
        if st == L.STATUS_OK and stiffness:
            kriging_member(W, WI, offs, x)
        if st == L.STATUS_OK and factor:
            friction_member(W, WI, offs, x)  # τ's projections (τ may have been set)
            if not factor_member(W, WI, offs, x):
                st = L.STATUS_SINGULAR
        xi[L.I_STATUS] = st
        fails[c] = 1 if st != L.STATUS_OK else 0
    return int(fails.sum())
