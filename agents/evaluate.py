r"""Evaluation harness: controllers × a fixed, versioned scenario set → metrics.

:func:`evaluate_controllers` plays every scenario of a set (``agents/scenarios.py``, e.g.
``heldout_v1``) with every controller (trained SB3 policies loaded by :func:`load_policy`,
baselines from :mod:`hsv_gym_agents.baselines`), deterministic actions, and returns per-episode
metrics, their aggregates with 95 % confidence intervals and the time histories for the
plots. Everything is deterministic for deterministic controllers: the scenarios fix the
reset seed and options, the env is deterministic under ``reset(seed=...)``.

Per-episode metrics
-------------------
Let :math:`\Delta M = M_y^{W/B} - M_y^{qs}` (the oscillation the reward penalises) and
:math:`M_{step}` the *static moment step* of the scenario: the largest excursion
:math:`\max_t |M_y^{qs}(t) - M_y^{qs}(0)|` of the quasi-static moment when the scenario is
flown with the open-loop reference command (for the Eq. 38 step: the quasi-static moment
change of the 3.9° deflection; for a disturbance-only scenario: that of the α pulse). It
is a property of the scenario, not of the controller, so ratios between controllers are
unaffected by it.

* ``rms_moment_norm`` — RMS of ΔM over all aeroelastic sub-steps (Δt_AE = 1 ms) divided
  by :math:`M_{step}`; ``rms_moment_nm`` the same in N·m. Exact: taken from the env's
  ``reward_moment`` (the sub-step mean of (ΔM/M_ref)²) when ``moment_weight`` > 0.
* ``peak_moment_norm`` / ``peak_moment_nm`` — max |ΔM| over the sub-steps.
* ``tracking_rmse_deg`` — RMS over the sub-steps of δ − δ_ref (from ``reward_tracking``).
* ``settling_time_s`` — mean over the reference changes of the time after which δ stays
  within 5 % of the change (or 0.05° if larger) of δ_ref until the next change; NaN if it
  never settles.
* ``cmd_rate_rms_deg_s`` — RMS of the commanded-deflection rate Δδ_target/T_s;
  ``delta_rate_max_deg_s`` — max |δ̇| of the actuator; ``effort_rms_deg`` — RMS of
  δ_target − δ_ref (how far the command departs from the reference).
* ``max_temperature_k``, ``return`` (undiscounted env return), its reward terms, and
  ``terminated`` / ``termination_reason``.

Sub-step time histories come from a replay of the episode's actions from a copy of the
start state (``Simulation.get_state``/``advance``) — the env reports only the control
instants; the replay reproduces those to round-off (``replay_max_abs_err_nm`` is kept).

Aggregates: mean, sample std and the 95 % t-interval
:math:`\bar x \pm t_{0.975,\,n-1}\, s/\sqrt n` over the scenarios; and, paired with the
open-loop baseline on the same scenarios, the mean ratio of ``rms_moment_norm`` and of
``tracking_rmse_deg`` (with their t-intervals).
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from hsv_gym.envs.mdp import REWARD_KEYS, REWARD_TERMS

from .policy_io import SB3Policy, load_policy

__all__ = ["SB3Policy", "load_policy", "EpisodeResult", "run_episode",
           "evaluate_controllers", "aggregate", "t_interval", "METRIC_KEYS"]

METRIC_KEYS = ("rms_moment_norm", "peak_moment_norm", "rms_moment_nm", "peak_moment_nm",
               "tracking_rmse_deg", "settling_time_s", "cmd_rate_rms_deg_s",
               "delta_rate_max_deg_s", "effort_rms_deg", "max_temperature_k", "return")


# ---------------------------------------------------------------------------- episodes
@dataclass
class EpisodeResult:
    controller: str
    scenario: str
    metrics: dict[str, Any]
    # time histories: control instants (t, delta, delta_ref, target, action) and
    # sub-steps (t_sub, dM_sub, delta_sub)
    traces: dict[str, np.ndarray] = field(repr=False, default_factory=dict)


def _settling_time(t: np.ndarray, delta: np.ndarray, ref: np.ndarray,
                   ref0: float = 0.0) -> float:
    """Mean settling time over the reference changes (see the module doc)."""
    r_full = np.concatenate([[ref0], ref])
    changes = np.flatnonzero(np.abs(np.diff(r_full)) > 1e-12)
    if changes.size == 0:
        return 0.0
    out = []
    bounds = list(changes) + [len(ref)]
    for j, c in enumerate(changes):
        seg = slice(c, bounds[j + 1])
        step = abs(r_full[c + 1] - r_full[c])
        band = max(0.05 * step, math.radians(0.05))
        err = np.abs(delta[seg] - ref[seg])
        outside = np.flatnonzero(err > band)
        if outside.size == 0:
            out.append(0.0)
        elif outside[-1] == err.size - 1:
            return float("nan")
        else:
            t_ch = t[c] - (t[1] - t[0]) if c > 0 else 0.0
            out.append(float(t[seg][outside[-1] + 1] - t_ch))
    return float(np.mean(out))


def _replay(sim, snapshot, settings, actions: np.ndarray):
    """Sub-step ΔM and δ of the action sequence from the start snapshot."""
    rs = sim.with_batch(1)
    rs.set_state(snapshot)
    k = settings.control_period
    gain = settings.cfg.actuator.omega * settings.delta_max
    dM, dl = [], []
    for a in actions:
        rec = rs.advance(np.array([gain * float(np.clip(a, -1, 1))]), k)
        dM.append(rec["M_y"][:, 0] - rec["M_qs"][:, 0])
        dl.append(rec["delta"][:, 0])
    return np.concatenate(dM) if dM else np.zeros(0), np.concatenate(dl) if dl else np.zeros(0)


def run_episode(env, controller, scenario, *, m_step: float | None = None,
                name: str | None = None, deterministic: bool = True,
                replay: bool = True) -> EpisodeResult:
    """Play one scenario with one controller; ``m_step`` = the scenario's static moment
    step [N·m] (None → metrics in N·m only, the ``*_norm`` keys are NaN)."""
    u = env.unwrapped
    s = u.settings
    obs, info = env.reset(seed=scenario.seed, options=scenario.options())
    snapshot = u.simulation.get_state()
    if hasattr(controller, "reset"):
        controller.reset(env)
    rec: dict[str, list] = {k: [] for k in ("t", "delta", "delta_ref", "target", "action",
                                            "dM", "M_qs", "delta_rate", "T_max", "reward",
                                            *REWARD_KEYS)}
    m_qs0 = info["moment_qs_nm"]
    T0 = info["temperature_max_k"]
    done = False
    term_reason = None
    terminated = False
    episode_start = np.ones(1, dtype=bool)
    while not done:
        a, _ = controller.predict(obs, episode_start=episode_start, deterministic=deterministic)
        episode_start = np.zeros(1, dtype=bool)
        a = np.asarray(a, dtype=np.float32).reshape(u.action_space.shape)
        obs, r, terminated, truncated, info = env.step(a)
        done = terminated or truncated
        rec["t"].append(info["time_s"])
        rec["delta"].append(info["delta_rad"])
        rec["delta_ref"].append(info["delta_ref_rad"])
        rec["target"].append(info["delta_target_rad"])
        rec["action"].append(float(np.clip(a.reshape(-1)[0], -1, 1)))
        rec["dM"].append(info["moment_y_nm"] - info["moment_qs_nm"])
        rec["M_qs"].append(info["moment_qs_nm"])
        rec["delta_rate"].append(info["delta_rate_rad_s"])
        rec["T_max"].append(info["temperature_max_k"])
        rec["reward"].append(r)
        for key in REWARD_KEYS:
            rec[key].append(info[key])
        term_reason = info.get("termination_reason")
    tr = {k: np.asarray(v, dtype=float) for k, v in rec.items()}
    w = s.weights
    Ts = s.control_dt
    # exact sub-step RMS from the reward terms (sub-step means of the squared errors)
    if w.moment > 0:
        rms_m = s.moment_ref_nm * math.sqrt(max(np.mean(-tr["reward_moment"]) / w.moment, 0.0))
    else:
        rms_m = float(np.sqrt(np.mean(tr["dM"] ** 2)))
    if w.tracking > 0:
        rmse_t = s.delta_max * math.sqrt(max(np.mean(-tr["reward_tracking"]) / w.tracking, 0))
    else:
        rmse_t = float(np.sqrt(np.mean((tr["delta"] - tr["delta_ref"]) ** 2)))
    peak = float(np.max(np.abs(tr["dM"]))) if tr["dM"].size else 0.0
    replay_err = float("nan")
    if replay:
        dM_sub, d_sub = _replay(u.simulation, snapshot, s, tr["action"])
        k = s.control_period
        n = min(len(tr["dM"]), dM_sub.size // k)
        if n:
            replay_err = float(np.max(np.abs(dM_sub[k - 1::k][:n] - tr["dM"][:n])))
            peak = max(peak, float(np.max(np.abs(dM_sub))))
        tr["t_sub"] = (np.arange(dM_sub.size) + 1) * s.dt
        tr["dM_sub"], tr["delta_sub"] = dM_sub, d_sub
    prev = np.concatenate([[0.0], tr["target"][:-1]])
    metrics = {
        "rms_moment_nm": rms_m,
        "peak_moment_nm": peak,
        "rms_moment_norm": rms_m / m_step if m_step else float("nan"),
        "peak_moment_norm": peak / m_step if m_step else float("nan"),
        "m_step_nm": m_step if m_step else float("nan"),
        "tracking_rmse_deg": math.degrees(rmse_t),
        "settling_time_s": _settling_time(tr["t"], tr["delta"], tr["delta_ref"]),
        "cmd_rate_rms_deg_s": math.degrees(float(np.sqrt(np.mean(((tr["target"] - prev)
                                                                  / Ts) ** 2)))),
        "delta_rate_max_deg_s": math.degrees(float(np.max(np.abs(tr["delta_rate"])))),
        "effort_rms_deg": math.degrees(float(np.sqrt(np.mean((tr["target"]
                                                              - tr["delta_ref"]) ** 2)))),
        "max_temperature_k": float(max(T0, np.max(tr["T_max"]))),
        "return": float(np.sum(tr["reward"])),
        # the return of every reward term of the MDP table: return_moment, ...
        **{f"return_{t.name}": float(np.sum(tr[t.key])) for t in REWARD_TERMS},
        "steps": int(tr["t"].size),
        "terminated": bool(terminated),
        "termination_reason": term_reason,
        "replay_max_abs_err_nm": replay_err,
        "m_qs0_nm": m_qs0,
    }
    cname = str(name or getattr(controller, "name", type(controller).__name__))
    return EpisodeResult(cname, scenario.name, metrics, tr)


def static_moment_step(env, scenario) -> float:
    """M_step of a scenario (module doc): max |M_qs(t) − M_qs(0)| under the open-loop
    reference command; falls back to 1 N·m if the scenario moves nothing."""
    from .baselines import OpenLoopStep

    res = run_episode(env, OpenLoopStep(), scenario, m_step=None, replay=False)
    mqs = res.traces["M_qs"]
    step = float(np.max(np.abs(mqs - res.metrics["m_qs0_nm"]))) if mqs.size else 0.0
    return step if step > 1.0 else 1.0


# ---------------------------------------------------------------------------- statistics
def t_interval(x: Sequence[float], level: float = 0.95) -> tuple[float, float, float]:
    """(mean, lower, upper) of the two-sided t-interval; NaNs are dropped."""
    from scipy import stats

    a = np.asarray([v for v in x if v is not None and np.isfinite(v)], dtype=float)
    if a.size == 0:
        return (float("nan"),) * 3
    m = float(a.mean())
    if a.size == 1:
        return m, float("nan"), float("nan")
    h = float(stats.t.ppf(0.5 + level / 2, a.size - 1) * a.std(ddof=1) / math.sqrt(a.size))
    return m, m - h, m + h


def aggregate(results: Sequence[EpisodeResult], reference: str = "open_loop"
              ) -> dict[str, dict[str, Any]]:
    """controller → {metric: {mean, ci_low, ci_high, std, n}} plus paired ratios to
    ``reference`` (``rms_ratio_vs_<ref>``, ``tracking_ratio_vs_<ref>``)."""
    by_ctrl: dict[str, list[EpisodeResult]] = {}
    for r in results:
        by_ctrl.setdefault(r.controller, []).append(r)
    ref = {r.scenario: r for r in by_ctrl.get(reference, [])}
    out: dict[str, dict[str, Any]] = {}
    for name, rs in by_ctrl.items():
        agg: dict[str, Any] = {}
        for key in METRIC_KEYS:
            vals = [r.metrics[key] for r in rs]
            m, lo, hi = t_interval(vals)
            finite = [v for v in vals if v is not None and np.isfinite(v)]
            agg[key] = {"mean": m, "ci_low": lo, "ci_high": hi,
                        "std": float(np.std(finite, ddof=1)) if len(finite) > 1 else 0.0,
                        "n": len(finite)}
        for key, label in (("rms_moment_norm", "rms_ratio"),
                           ("tracking_rmse_deg", "tracking_ratio")):
            ratios = [r.metrics[key] / ref[r.scenario].metrics[key] for r in rs
                      if r.scenario in ref and ref[r.scenario].metrics[key] > 0]
            m, lo, hi = t_interval(ratios)
            agg[f"{label}_vs_{reference}"] = {"mean": m, "ci_low": lo, "ci_high": hi,
                                              "n": len(ratios)}
        agg["terminations"] = sum(bool(r.metrics["terminated"]) for r in rs)
        agg["episodes"] = len(rs)
        out[name] = agg
    return out


# ---------------------------------------------------------------------------- harness
def _make_env(env_id: str, config: Any, preheat_s: float | None,
              env_kwargs: Mapping[str, Any] | None):
    from .train import make_env

    kw = {"config": config, **(env_kwargs or {})}
    if preheat_s is not None:
        kw["preheat_s"] = preheat_s
    return make_env(env_id, **kw)


def evaluate_controllers(controllers: Mapping[str, Any], env_id: str, scenarios: Sequence, *,
                         config: Any = "paper", env_kwargs: Mapping[str, Any] | None = None,
                         replay: bool = True, verbose: bool = False
                         ) -> tuple[list[EpisodeResult], dict[str, float]]:
    """Play every scenario with every controller. Returns the episode results (scenario
    major, controller minor — a fixed order) and the static moment step per scenario.

    ``controllers``: name → controller (``predict``/``reset(env)``); a baseline name
    string as value is instantiated with :func:`hsv_gym_agents.baselines.make_baseline`.
    Controllers with a ``check_env(env)`` method (the baselines) are checked against the
    env before any episode is played: one that cannot run on it raises
    :class:`hsv_gym_agents.baselines.BaselineUnsupported` naming the controller and why.
    """
    from .baselines import make_baseline
    from .train import resolve_config

    config = resolve_config(config)  # one physics for the whole evaluation
    ctrls = {n: (make_baseline(c) if isinstance(c, str) else c) for n, c in controllers.items()}
    envs: dict[Any, Any] = {}
    results: list[EpisodeResult] = []
    m_steps: dict[str, float] = {}
    for sc in scenarios[:1]:  # refuse unsupported controllers up front
        envs[sc.preheat_s] = _make_env(env_id, config, sc.preheat_s, env_kwargs)
        try:
            for c in ctrls.values():
                if hasattr(c, "check_env"):
                    c.check_env(envs[sc.preheat_s])
        except Exception:
            envs[sc.preheat_s].close()
            raise
    for sc in scenarios:
        if sc.preheat_s not in envs:
            envs[sc.preheat_s] = _make_env(env_id, config, sc.preheat_s, env_kwargs)
        env = envs[sc.preheat_s]
        t0 = time.perf_counter()
        m_steps[sc.name] = static_moment_step(env, sc)
        for name, c in ctrls.items():
            results.append(run_episode(env, c, sc, m_step=m_steps[sc.name], name=name,
                                       replay=replay))
        if verbose:
            print(f"  {sc.name:24s} {time.perf_counter() - t0:6.2f} s", flush=True)
    for env in envs.values():
        env.close()
    return results, m_steps
