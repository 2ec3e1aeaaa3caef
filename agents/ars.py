r"""Augmented random search of a gain-scheduled linear pitch controller (``algo: ars``).

Method
------
ARS V2-t of Mania, Guy & Recht, *Simple random search of static linear policies is
competitive for reinforcement learning* (NeurIPS 2018): a deterministic linear policy on
the running-normalised observation, improved by finite differences of the episode return
along random parameter directions. Per iteration, with parameters θ, step size α,
exploration σ (``delta_std``), N directions δ_k ~ N(0, I) (``n_delta``) of which the best
b (``n_top``, ranked by max(r_k⁺, r_k⁻)) are kept:

.. math::

    θ \leftarrow θ + \frac{α}{b\,σ_R} \sum_{k \in \text{top } b} (r_k^+ - r_k^-)\,δ_k,
    \qquad r_k^\pm = \text{return of } θ \pm σ δ_k,

σ_R the standard deviation of the 2b returns used. The observation mean and standard
deviation are those of every state the candidates visited so far (V2's state filter);
they are frozen into the saved policy.

The policy (:class:`ScheduledLinearPolicy`) is linear in the normalised observation z
with gains that are themselves affine (``schedule_order: 1``) or quadratic
(``schedule_order: 2``) in the *schedule* entries s of z (by default the flight
condition and the thermal block of the observation), a learned gain schedule:

.. math::

    a = \mathrm{clip}\Big(\frac{δ_{ref}(t_k)}{δ_{max}} + \text{scale}\cdot
        \sum_{a,b} θ_{ab}\, c_a(s)\, [z; 1]_b,\ -1, 1\Big),
    \qquad c(s) = [1, s_1, …, s_p\ (, s_i s_j)],

residual on the reference command as the PPO learner is
(:class:`~hsv_gym_agents.train.ResidualAction`), so θ = 0 (the start) flies the
open-loop command. It sees only the env observation: no per-episode identification, no
model. The optimal controller of a linear plant with a quadratic cost on its full state
is a linear state feedback, and the observation holds the modal state, the actuator and
fuselage states and the flight condition, so this class can represent the per-flight LQR
up to how well its gains vary affinely/quadratically with the flight.

What differs from sb3-contrib's ``ARS`` (which evaluates candidates one after the other
on whatever episodes come next): all 2N candidates of an iteration are played *at once*
in one native batched vector env (:mod:`hsv_gym.envs.vector`, one compiled step for
every member), each on the same ``n_eval_episodes`` scenarios drawn from ``train_v1``
with the same seeds (common random numbers: r⁺ − r⁻ measures the direction, not the
scenario draw). The current θ is played on them too (the training curve).

Budget: an iteration costs ``(2 · n_delta + 1) · n_eval_episodes · episode_steps`` env
steps (fewer where episodes terminate early); ``timesteps`` is rounded up to whole
iterations.
"""

from __future__ import annotations

import json
import math
import os
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict, dataclass, fields
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["ALGO", "ArsSettings", "ScheduledLinearPolicy", "RunningStat", "ars_search",
           "train_ars",
           "load_ars_policy", "POLICY_FILE"]

ALGO = "ars"
POLICY_FILE = "policy.npz"
#: observation blocks that may schedule the gains (entries that vary from flight to
#: flight and slowly within an episode)
SCHEDULE_BLOCKS = ("flight", "thermal", "time")


# ---------------------------------------------------------------------------- settings
@dataclass(frozen=True)
class ArsSettings:
    """Validated hyperparameters of :func:`train_ars` (one entry of ``ars.yml``; key names
    as RL Zoo's ARS entries where they mean the same).

    ``n_delta``: directions per iteration; ``n_top``: directions kept (≤ n_delta);
    ``learning_rate``: α; ``delta_std``: σ (in units of the normalised observation's
    gain); ``n_eval_episodes``: scenarios per iteration, shared by every candidate;
    ``schedule``: observation blocks whose entries schedule the gains (of
    :data:`SCHEDULE_BLOCKS`; empty: one fixed linear gain); ``schedule_order``: 1 (affine)
    or 2 (quadratic) schedule; ``obs_clip``: clip of the normalised observation;
    ``residual_scale``: scale of the policy output added to the reference command;
    ``n_timesteps``: default budget [env steps]."""

    n_delta: int = 32
    n_top: int = 16
    learning_rate: float = 0.02
    delta_std: float = 0.01
    n_eval_episodes: int = 4
    schedule: tuple[str, ...] = ("flight", "thermal")
    schedule_order: int = 1
    obs_clip: float = 5.0
    residual_scale: float = 1.0
    n_timesteps: int = 10_000_000

    def __post_init__(self) -> None:
        def _int(name: str, lo: int, hi: int) -> None:
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int | np.integer) or not lo <= v <= hi:
                raise ValueError(f"ars: {name} = {v!r} must be an integer in [{lo}, {hi}]")

        def _pos(name: str, hi: float) -> None:
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int | float) or not (
                    math.isfinite(v) and 0 < v <= hi):
                raise ValueError(f"ars: {name} = {v!r} must be a number in (0, {hi:g}]")

        _int("n_delta", 1, 4096)
        _int("n_top", 1, self.n_delta if isinstance(self.n_delta, int) else 4096)
        _int("n_eval_episodes", 1, 256)
        _int("schedule_order", 1, 2)
        _int("n_timesteps", 1, 10**12)
        _pos("learning_rate", 10.0)
        _pos("delta_std", 10.0)
        _pos("obs_clip", 1e3)
        _pos("residual_scale", 10.0)
        bad = [b for b in self.schedule if b not in SCHEDULE_BLOCKS]
        if bad or len(set(self.schedule)) != len(self.schedule):
            raise ValueError(f"ars: schedule = {list(self.schedule)}; allowed: distinct "
                             f"blocks of {list(SCHEDULE_BLOCKS)}")

    @classmethod
    def from_entry(cls, entry: Mapping[str, Any]) -> ArsSettings:
        """From a hyperparameter entry (YAML form). ``policy`` must be
        ``ScheduledLinearPolicy``; ``policy_kwargs`` (a ``dict(...)`` string or a mapping)
        may set ``schedule``, ``schedule_order``, ``obs_clip``, ``residual_scale``. Unknown
        keys are refused by name."""
        from .train import _safe_eval

        e = dict(entry)
        pol = e.pop("policy", "ScheduledLinearPolicy")
        if pol != "ScheduledLinearPolicy":
            raise ValueError(f"ars: policy = {pol!r}; allowed: 'ScheduledLinearPolicy'")
        pk = e.pop("policy_kwargs", None) or {}
        if isinstance(pk, str):
            pk = _safe_eval(pk)
        if not isinstance(pk, Mapping):
            raise ValueError(f"ars: policy_kwargs = {pk!r} must be a dict")
        pk_allowed = ("schedule", "schedule_order", "obs_clip", "residual_scale")
        bad = sorted(set(pk) - set(pk_allowed))
        if bad:
            raise ValueError(f"ars: policy_kwargs key(s) {bad} unknown; allowed: "
                             f"{list(pk_allowed)}")
        names = {f.name for f in fields(cls)} - set(pk_allowed)
        bad = sorted(set(e) - names)
        if bad:
            raise ValueError(f"ars: hyperparameter key(s) {bad} unknown; allowed: "
                             f"{sorted(names | {'policy', 'policy_kwargs'})}")
        kw: dict[str, Any] = {**e, **pk}
        if isinstance(kw.get("n_timesteps"), float | str):
            kw["n_timesteps"] = int(float(kw["n_timesteps"]))
        for k in ("learning_rate", "delta_std", "obs_clip", "residual_scale"):
            if isinstance(kw.get(k), str):
                try:
                    kw[k] = float(kw[k])
                except ValueError:
                    raise ValueError(f"ars: {k} = {kw[k]!r} must be a number") from None
        if "schedule" in kw:
            s = kw["schedule"]
            kw["schedule"] = (s,) if isinstance(s, str) else tuple(s)
        return cls(**kw)

    def steps_per_iteration(self, episode_steps: int) -> int:
        """Env steps of one iteration without early terminations: the 2·n_delta
        candidates and the current θ, each on n_eval_episodes episodes."""
        return (2 * self.n_delta + 1) * self.n_eval_episodes * int(episode_steps)

    def as_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["schedule"] = list(self.schedule)
        return d


# ---------------------------------------------------------------------------- statistics
class RunningStat:
    """Mean and variance of observations, merged batch by batch (Chan et al.'s pairwise
    update; exact for any batching)."""

    def __init__(self, dim: int) -> None:
        self.n = 0
        self.mean = np.zeros(dim)
        self.m2 = np.zeros(dim)

    def push(self, x: np.ndarray) -> None:
        x = np.asarray(x, dtype=float).reshape(-1, self.mean.size)
        nb = x.shape[0]
        if nb == 0:
            return
        mb = x.mean(axis=0)
        m2b = ((x - mb) ** 2).sum(axis=0)
        n = self.n + nb
        d = mb - self.mean
        self.mean = self.mean + d * (nb / n)
        self.m2 = self.m2 + m2b + d * d * (self.n * nb / n)
        self.n = n

    @property
    def std(self) -> np.ndarray:
        """Standard deviation; 1 where an entry has (numerically) not varied."""
        if self.n < 2:
            return np.ones_like(self.mean)
        sd = np.sqrt(self.m2 / (self.n - 1))
        return np.where(sd > 1e-6, sd, 1.0)


# ---------------------------------------------------------------------------- policy
def _monomial_pairs(p: int, order: int) -> list[tuple[int, int]]:
    """Schedule monomials beyond [1, s_1..s_p]: (i, j), i <= j, for order 2."""
    return [(i, j) for i in range(p) for j in range(i, p)] if order == 2 else []


class ScheduledLinearPolicy:
    """The ARS policy (module doc): ``theta`` (n_c, d + 1) on the normalised observation
    (``mean``, ``std``, clip ``obs_clip``), schedule entries ``schedule_index`` of the
    observation, residual on entry ``ref_index`` with ``residual_scale``. Implements the
    controller interface of :mod:`hsv_gym_agents.evaluate` (``predict``, ``reset``,
    ``check_env``, ``describe``); deterministic, memoryless."""

    def __init__(self, theta: np.ndarray, mean: np.ndarray, std: np.ndarray,
                 schedule_index: Sequence[int], schedule_order: int, ref_index: int,
                 residual_scale: float = 1.0, obs_clip: float = 5.0, name: str = "ars",
                 meta: Mapping[str, Any] | None = None) -> None:
        self.mean = np.asarray(mean, dtype=float).copy()
        self.std = np.asarray(std, dtype=float).copy()
        d = self.mean.size
        if self.std.shape != (d,) or not (np.all(np.isfinite(self.std))
                                          and np.all(self.std > 0)):
            raise ValueError(f"ScheduledLinearPolicy: std must be ({d},), finite and > 0")
        self.schedule_index = np.asarray(schedule_index, dtype=np.int64)
        if self.schedule_index.size and (self.schedule_index.min() < 0
                                         or self.schedule_index.max() >= d):
            raise ValueError(f"ScheduledLinearPolicy: schedule_index outside [0, {d})")
        self.schedule_order = int(schedule_order)
        self.pairs = _monomial_pairs(self.schedule_index.size, self.schedule_order)
        self.n_c = 1 + self.schedule_index.size + len(self.pairs)
        self.theta = np.asarray(theta, dtype=float).reshape(self.n_c, d + 1).copy()
        if not np.all(np.isfinite(self.theta)):
            raise ValueError("ScheduledLinearPolicy: theta must be finite")
        self.ref_index = int(ref_index)
        self.residual_scale = float(residual_scale)
        self.obs_clip = float(obs_clip)
        self.name = name
        self.meta = dict(meta or {})
        #: what the env must be (a shipped policy's physics, :mod:`hsv_gym_agents.pretrained`)
        self.requires: Any = None
        self._checked: set[int] = set()

    # ------------------------------------------------------------------ features
    @property
    def n_params(self) -> int:
        return int(self.theta.size)

    def features(self, obs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(z_aug (n, d + 1), c (n, n_c)) of a batch of raw observations (n, d)."""
        obs = np.asarray(obs, dtype=float)
        z = np.clip((obs - self.mean) / self.std, -self.obs_clip, self.obs_clip)
        n = z.shape[0]
        za = np.empty((n, z.shape[1] + 1))
        za[:, :-1] = z
        za[:, -1] = 1.0
        s = z[:, self.schedule_index]
        cols = [np.ones((n, 1)), s] + [s[:, i:i + 1] * s[:, j:j + 1] for i, j in self.pairs]
        return za, np.concatenate(cols, axis=1)

    def act(self, obs: np.ndarray, theta: np.ndarray | None = None) -> np.ndarray:
        """Actions (n,) of a batch of raw observations (n, d); ``theta`` (n, n_c, d + 1)
        plays one parameter set per row (the ARS candidates), default this policy's."""
        obs = np.asarray(obs, dtype=float)
        za, c = self.features(obs)
        if theta is None:
            y = np.einsum("na,nb,ab->n", c, za, self.theta)
        else:
            y = np.einsum("na,nb,nab->n", c, za, theta)
        return np.clip(obs[:, self.ref_index] + self.residual_scale * y, -1.0, 1.0)

    # ------------------------------------------------------------------ controller API
    def check_env(self, env) -> None:
        d = env.unwrapped.observation_space.shape[0]
        if d != self.mean.size:
            raise ValueError(f"{self.name}: policy for a {self.mean.size}-entry observation "
                             f"played on an env with {d}")
        if self.requires is not None and id(env.unwrapped) not in self._checked:
            self.requires.check_env(env)
            self._checked.add(id(env.unwrapped))

    def reset(self, env=None) -> None:
        if env is not None:
            self.check_env(env)

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        obs = np.asarray(observation, dtype=np.float32)
        single = obs.ndim == 1
        a = self.act(obs[None] if single else obs).astype(np.float32)[:, None]
        return (a[0] if single else a), state

    def describe(self) -> dict[str, Any]:
        return {"name": self.name, "algo": ALGO, "n_params": self.n_params,
                "schedule_index": self.schedule_index.tolist(),
                "schedule_order": self.schedule_order,
                "theta_norm": float(np.linalg.norm(self.theta))}

    # ------------------------------------------------------------------ files
    def save(self, path: str | os.PathLike) -> Path:
        """``policy.npz``: arrays only (no pickle), the scalars in a JSON string."""
        p = Path(path)
        if p.is_dir() or p.suffix != ".npz":
            p = p / POLICY_FILE
        p.parent.mkdir(parents=True, exist_ok=True)
        header = {"format": "hsv_gym.ars.ScheduledLinearPolicy/1",
                  "schedule_order": self.schedule_order, "ref_index": self.ref_index,
                  "residual_scale": self.residual_scale, "obs_clip": self.obs_clip,
                  "meta": self.meta}
        tmp = p.with_name(p.name + ".tmp.npz")
        np.savez(tmp, theta=self.theta, mean=self.mean, std=self.std,
                 schedule_index=self.schedule_index, header=np.array(json.dumps(header)))
        os.replace(tmp, p)
        return p

    @classmethod
    def load(cls, path: str | os.PathLike, name: str = "ars") -> ScheduledLinearPolicy:
        p = Path(path)
        if p.is_dir():
            p = p / POLICY_FILE
        if not p.is_file():
            raise FileNotFoundError(f"ARS policy file {p} not found")
        with np.load(p, allow_pickle=False) as z:
            header = json.loads(str(z["header"]))
            if header.get("format") != "hsv_gym.ars.ScheduledLinearPolicy/1":
                raise ValueError(f"{p}: not an hsv_gym ARS policy (format "
                                 f"{header.get('format')!r})")
            return cls(z["theta"], z["mean"], z["std"], z["schedule_index"],
                       header["schedule_order"], header["ref_index"],
                       header["residual_scale"], header["obs_clip"], name=name,
                       meta=header.get("meta"))


def load_ars_policy(path: str | os.PathLike, name: str | None = None
                    ) -> ScheduledLinearPolicy:
    """The ARS policy saved by :func:`train_ars` in ``path`` (a run folder or the
    ``policy.npz``)."""
    return ScheduledLinearPolicy.load(path, name=name or ALGO)


def schedule_index(structure: Mapping[str, slice], blocks: Sequence[str]) -> list[int]:
    """Observation indices of the schedule ``blocks``, in order."""
    out: list[int] = []
    for b in blocks:
        sl = structure[b]
        out += list(range(sl.start, sl.stop))
    return out


# ---------------------------------------------------------------------------- rollouts
def _rollout(venv, policy: ScheduledLinearPolicy, theta: np.ndarray,
             options: Sequence[Mapping[str, Any]], seeds: Sequence[int],
             stat: RunningStat | None) -> tuple[np.ndarray, int]:
    """Play member i with parameters ``theta[i]`` on ``options[i]`` seeded ``seeds[i]``
    for one episode; returns the returns (n,) and the env steps taken. The visited
    observations go into ``stat``. A member that terminates early keeps its return up to
    (and including) the terminating step."""
    base = venv.unwrapped
    opts = [dict(o) for o in options]
    base.episode_options = lambda i: opts[i]
    try:
        obs, _ = venv.reset(seed=[int(s) for s in seeds])
    finally:
        base.episode_options = None
    n = len(opts)
    ret = np.zeros(n)
    alive = np.ones(n, dtype=bool)
    steps = 0
    while alive.any():
        if stat is not None:
            stat.push(obs[alive])
        a = policy.act(obs, theta)
        a[~alive] = 0.0  # finished members: the step resets them, the action is ignored
        obs, r, term, trunc, _ = venv.step(a[:, None].astype(np.float32))
        if not np.all(np.isfinite(r[alive])):
            raise FloatingPointError("ars: non-finite reward from the env (it reports "
                                     "divergence as termination, so this is a bug)")
        ret[alive] += r[alive]
        steps += int(alive.sum())
        alive &= ~(np.asarray(term) | np.asarray(trunc))
    return ret, steps


# ---------------------------------------------------------------------------- training
def ars_search(venv, policy: ScheduledLinearPolicy, sample_options: Callable[
                   [np.random.Generator], Mapping[str, Any]], s: ArsSettings,
               rng: np.random.Generator, n_iter: int, stat: RunningStat,
               after: Callable[[int, int, float, float], None] | None = None
               ) -> list[tuple[int, float]]:
    """``n_iter`` ARS V2-t iterations (module doc) on ``policy`` in place, in ``venv``
    (``2 * s.n_delta * s.n_eval_episodes + s.n_eval_episodes`` members: the candidates,
    then the current θ on the same scenarios); ``sample_options(rng)`` draws one
    scenario's reset options. After each iteration ``after(it, env_steps, return of θ,
    σ_R)``. Returns [(env steps so far, mean return of θ)] per iteration."""
    m = s.n_eval_episodes
    n_cand = 2 * s.n_delta * m
    if venv.num_envs != n_cand + m:
        raise ValueError(f"ars_search: the vector env has {venv.num_envs} members; the "
                         f"settings need 2 * n_delta * n_eval_episodes + n_eval_episodes = "
                         f"{n_cand + m}")
    curve: list[tuple[int, float]] = []
    done_steps = 0
    for it in range(n_iter):
        opts = [sample_options(rng) for _ in range(m)]
        sseeds = rng.integers(0, 2**31 - 1, size=m)
        delta = rng.standard_normal((s.n_delta,) + policy.theta.shape)
        cand = np.concatenate([policy.theta + s.delta_std * delta,
                               policy.theta - s.delta_std * delta])  # (2N, n_c, d+1)
        theta_b = np.concatenate([np.repeat(cand, m, axis=0),
                                  np.broadcast_to(policy.theta, (m,) + policy.theta.shape)])
        member_opts = [opts[j] for _ in range(2 * s.n_delta) for j in range(m)] + opts
        member_seeds = [int(sseeds[j]) for _ in range(2 * s.n_delta) for j in range(m)] \
            + [int(x) for x in sseeds]
        ret, steps = _rollout(venv, policy, theta_b, member_opts, member_seeds, stat)
        r = ret[:n_cand].reshape(2 * s.n_delta, m).mean(axis=1)
        rp, rm = r[:s.n_delta], r[s.n_delta:]
        top = np.argsort(-np.maximum(rp, rm), kind="stable")[:s.n_top]
        sig = float(np.std(np.concatenate([rp[top], rm[top]])))
        if sig > 0 and math.isfinite(sig):
            step = np.tensordot(rp[top] - rm[top], delta[top], axes=1)
            policy.theta = policy.theta + s.learning_rate / (s.n_top * sig) * step
        # V2: the state filter of every state visited so far (frozen into the policy)
        policy.mean, policy.std = stat.mean.copy(), stat.std.copy()
        done_steps += steps
        curve.append((done_steps, float(ret[n_cand:].mean())))
        if after is not None:
            after(it, done_steps, curve[-1][1], sig)
    return curve


def train_ars(env_id: str, out_dir: str | os.PathLike, *, settings: ArsSettings,
              timesteps: int | None = None, seed: int = 0, config: Any = "paper",
              env_kwargs: Mapping[str, Any] | None = None, eval_set: str | None = "eval_v1",
              eval_freq: int | None = None, eval_preheat_s: float | None = None,
              progress_bar: bool = True, log: Callable[[str], None] | None = None,
              hyperparams: Mapping[str, Any] | None = None):
    """Train the ARS policy (module doc) on ``train_v1`` and save ``policy.npz``,
    ``run.json`` and ``eval/evaluations.npz`` (SB3 EvalCallback layout: ``timesteps``,
    ``results`` (evaluations, scenarios), ``ep_lengths``) in ``out_dir``. Returns a
    :class:`~hsv_gym_agents.train.TrainResult`."""
    import gymnasium as gym

    import hsv_gym.envs  # noqa: F401  (registers the ids)

    from .evaluate import evaluate_controllers
    from .scenarios import TrainingDistribution, get_scenario_set
    from .train import TrainResult, config_label, resolve_config

    s = settings
    cfg_label = config_label(config)
    config = resolve_config(config)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    kw = dict(env_kwargs or {})
    kw.pop("config", None)
    m = s.n_eval_episodes
    n_cand = 2 * s.n_delta * m
    venv: Any = gym.make_vec(env_id, num_envs=n_cand + m,
                             vectorization_mode="vector_entry_point",
                             autoreset_mode="NextStep", config=config, **kw)
    try:
        T = int(venv.settings.episode_steps)
        total = int(timesteps if timesteps is not None else s.n_timesteps)
        if total < 1:
            raise ValueError(f"timesteps = {total} must be >= 1")
        per_iter = s.steps_per_iteration(T)
        n_iter = max(1, math.ceil(total / per_iter))
        dist = TrainingDistribution(env_id)
        if n_iter * m >= len(dist.flights()):  # every start state once, now (see train)
            venv.prime_thermal_cache(dist.flights(), progress=progress_bar)
        struct = venv.observation_structure
        d = int(venv.single_observation_space.shape[0])
        sidx = schedule_index(struct, s.schedule)
        stat = RunningStat(d)
        policy = ScheduledLinearPolicy(
            np.zeros((1 + len(sidx) + len(_monomial_pairs(len(sidx), s.schedule_order)),
                      d + 1)), np.zeros(d), np.ones(d), sidx, s.schedule_order,
            struct["reference"].start, s.residual_scale, s.obs_clip)
        rng = np.random.default_rng(seed)
        scen_eval = None
        if eval_set:
            scen_eval = get_scenario_set(eval_set, env_id, preheat_s=eval_preheat_s)
        ef = int(eval_freq or max(total // 10, per_iter))
        ev_t: list[int] = []
        ev_r: list[list[float]] = []
        ev_l: list[list[int]] = []
        next_eval = [ef]
        bar = None
        if progress_bar:
            from tqdm.auto import tqdm

            bar = tqdm(total=n_iter * per_iter, unit="step", desc="ars", dynamic_ncols=True,
                       mininterval=1.0)

        def after(it: int, done_steps: int, ret: float, sig: float) -> None:
            if bar is not None:
                bar.update(done_steps - bar.n)
                bar.set_postfix(ret=f"{ret:.2f}")
            if log is not None:
                log(f"ars it {it + 1}/{n_iter}: steps {done_steps:,}, return of θ "
                    f"{ret:.3f}, σ_R {sig:.3g}")
            if scen_eval is not None and (done_steps >= next_eval[0] or it == n_iter - 1):
                res, _ = evaluate_controllers({"ars": policy}, env_id, scen_eval,
                                              config=config, env_kwargs=kw, replay=False)
                ev_t.append(done_steps)
                ev_r.append([r.metrics["return"] for r in res])
                ev_l.append([int(r.metrics["steps"]) for r in res])
                next_eval[0] += ef

        t0 = time.perf_counter()
        curve = ars_search(venv, policy, dist.sample, s, rng, n_iter, stat, after)
        done_steps = curve[-1][0]
        wall = time.perf_counter() - t0
        if bar is not None:
            bar.close()
    finally:
        venv.close()
    policy.meta = {"env_id": env_id, **cfg_label, "seed": seed, "timesteps": done_steps,
                   "settings": s.as_dict()}
    policy.save(out / POLICY_FILE)
    if ev_t:
        (out / "eval").mkdir(exist_ok=True)
        np.savez(out / "eval" / "evaluations.npz", timesteps=np.array(ev_t),
                 results=np.array(ev_r), ep_lengths=np.array(ev_l))
    fps = done_steps / max(wall, 1e-9)
    run = {"algo": ALGO, "env_id": env_id, **cfg_label, "seed": seed,
           "timesteps": done_steps, "wall_s": wall, "fps": fps, "n_envs": n_cand + m,
           "vectorization": "native", "iterations": n_iter,
           "env_kwargs": {k: v for k, v in kw.items()},
           "hyperparams": dict(hyperparams or s.as_dict()), "ars": s.as_dict(),
           "eval_set": eval_set, "training_distribution": "train_v1",
           "action_mode": "residual", "residual_scale": s.residual_scale,
           "ref_index": policy.ref_index, "frame_stack": 1, "recurrent": False,
           "n_params": policy.n_params,
           "train_curve": {"timesteps": [c[0] for c in curve],
                           "returns": [c[1] for c in curve]}}
    (out / "run.json").write_text(json.dumps(run, indent=2, default=str))
    return TrainResult(out / POLICY_FILE, None, out, done_steps, wall,
                       fps if math.isfinite(fps) else 0.0, dict(hyperparams or s.as_dict()))
