"""The batched production step: one compiled call per control step.

Two entry points share one member routine (:func:`run_member`):

* :func:`advance_batch` — the simulator's call (:meth:`Simulation.advance`): every
  active member advances ``n_steps`` aeroelastic steps with its held command, doing its
  own Δt_AT refresh when due (E3: in compiled code), optionally recording per-step
  outputs;
* :func:`hsv_gym.envs.kernel.control_step` — the envs' call: zero-order-hold action →
  the same k substeps and refreshes through :func:`run_member`, which sums the substep
  statistics (:data:`~hsv_gym.dynamics.layout.SUBSTEP_STATS`) the reward terms are formed
  from → reward, termination, ``info`` numbers and observation (the env layer's MDP,
  :mod:`hsv_gym.envs.mdp`), all written into preallocated arrays.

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

import numpy as np
from numba import prange

from hsv_gym._jit import guard_cache, njit
from hsv_gym.dynamics import layout as L
from hsv_gym.dynamics.kernels import (
    FM,
    dot,
    factor_member,
    fm,
    friction_member,
    fv,
    heating_member,
    kriging_member,
    refresh_member,
    substep_member,
    thermal_catch_up,
)

guard_cache()  # stale numba caches of the compiled set are dropped first

__all__ = ["advance_batch", "advance_batch_serial", "refresh_batch", "run_member",
           "schedule_value", "tip_elastic", "REC_COLUMNS"]

#: columns of the per-step record of advance_batch (then the m Ritz coordinates)
REC_COLUMNS = ("M_y", "M_qs", "delta", "F_z", "z")


@njit(cache=True, fastmath=FM, inline="always")
def schedule_value(ref_t, ref_v, t):
    """A piecewise-constant schedule at t [s] (δ_ref(t) of the envs [rad]): right-continuous
    steps at the switch times ``ref_t`` (+inf padded) to the levels ``ref_v`` (one more
    than the switches), with the 1e-12 s tolerance of ReferenceSchedule.value."""
    j = 0
    for c in range(ref_t.shape[0]):
        if ref_t[c] <= t + 1e-12:
            j += 1
    return ref_v[j]


@njit(cache=True, fastmath=FM)
def run_member(W, WI, offs, x, xi, cmd, n_steps, zp, rec, i, stats, ref_t, ref_v, scales):
    """Advance one member ``n_steps`` steps (refreshing when due if the operator set
    refreshes in compiled code); record row i of ``rec`` when it has n_steps rows. When
    ``stats`` has :data:`~hsv_gym.dynamics.layout.N_SUBSTEP_STATS` entries, they are set
    to the sums over the substeps of :data:`~hsv_gym.dynamics.layout.SUBSTEP_STATS`: the
    squared moment oscillation ((M_y^{W/B} − M_y^{qs}) / M_ref)² and the squared
    deflection error ((δ − s(t)) / δ_max)² against the schedule s (``ref_t``, ``ref_v``,
    :func:`schedule_value`) at each substep's end time; ``scales`` = (M_ref [N·m],
    δ_max [rad]). Returns STATUS_*; on
    failure the member's substep block and step counters are restored."""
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
    env_on = stats.shape[0] == L.N_SUBSTEP_STATS
    if env_on:
        stats[L.ST_MOMENT] = 0.0
        stats[L.ST_TRACKING] = 0.0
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
            em = (F_wb[1] - M_qs) / scales[0]
            et = (delta - schedule_value(ref_t, ref_v, xi[L.I_STEP] * dt)) / scales[1]
            stats[L.ST_MOMENT] += em * em
            stats[L.ST_TRACKING] += et * et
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
            st = run_member(W, WI, offs, X[i], XI[i], cmd[i], n_steps, zp, rec, i, e, e, e, e)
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
            st = run_member(W, WI, offs, X[i], XI[i], cmd[i], n_steps, zp, rec, i, e, e, e, e)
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
