"""Stable-Baselines3 training of PPO / SAC pitch controllers on the hsv_gym envs.

Pipeline (:func:`train`)::

    hyperparameters (agents/hyperparams/<algo>.yml, RL Zoo format: the same file trains
      with ``python -m rl_zoo3.train ... -conf agents/hyperparams/<algo>.yml``)
      → vectorised env (native batched vector env → :class:`Sb3VectorAdapter`)
      → VecMonitor → VecNormalize (obs + reward; stats saved as vecnormalize.pkl)
      → PPO/SAC (TensorBoard log, EvalCallback on a fixed scenario set, checkpoints,
        progress bar) → model.zip + vecnormalize.pkl + run.json in ``out_dir``.

Vectorisation choice
--------------------
The env package ships a native batched vector env (one batched ``Simulation`` of N
members, ``gymnasium.make_vec(..., vectorization_mode="vector_entry_point")``). SB3 has
no adapter from Gymnasium's ``VectorEnv`` to its own ``VecEnv`` API, so
:class:`Sb3VectorAdapter` is one, a thin translation: the native env runs in
``autoreset_mode=SAME_STEP`` (SB3's own convention: a finished member is reset within the
step), drawing each member's next scenario from the training distribution through its
``episode_options`` hook; the adapter only turns the dict-of-arrays ``info`` into SB3's
list of dicts (``final_obs`` → ``terminal_observation``, ``final_info`` for the finished
members, ``TimeLimit.truncated``). Measured on the paper config (2-core CPU), one batched step of
N = 8 members costs ~1.05 ms per member against ~3.1 ms for a single env, so the native
env is ~3× faster per sample than ``DummyVecEnv`` over single envs; ``SubprocVecEnv`` on
2 cores only reaches ~2× and its pipes add latency. ``vectorization="dummy"`` or
``"subproc"`` (SB3's ``make_vec_env`` over single envs with the same scenario sampler as
a wrapper) remain available for comparison.

Seeding: member i of the training env is seeded ``seed + i`` (the env's own convention),
its scenario generator ``seed + 1000 + i``; the algorithm is seeded with ``seed``;
torch is set to deterministic single-process settings by SB3's ``set_random_seed``.
"""

from __future__ import annotations

import ast
import importlib.util
import json
import math
import os
import time
import warnings
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, cast

import gymnasium as gym
import numpy as np
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.vec_env import VecEnv, VecNormalize

if TYPE_CHECKING:
    from hsv_gym.envs.pitch_base import PitchEnv
    from hsv_gym.envs.vector import PitchVectorEnv

__all__ = ["ALGOS", "RECURRENT_ALGOS", "hyperparams_entry", "load_hyperparams",
           "ScheduleClampVecNormalize", "CriticWarmup",
           "parse_env_wrappers", "residual_scale_of",
           "Sb3VectorAdapter", "ScenarioCycleWrapper",
           "ScenarioSampleWrapper", "ResidualAction", "ResidualActionWrapper", "make_env",
           "make_train_env", "make_eval_env", "train", "TrainResult", "progress_bar_available",
           "HYPERPARAMS_DIR"]

HYPERPARAMS_DIR = Path(__file__).resolve().parent / "hyperparams"
#: algorithm names as RL Zoo spells them (``ppo_lstm`` = sb3-contrib's RecurrentPPO)
ALGOS = ("ppo", "sac", "ppo_lstm", "tqc")
#: algorithms whose policy keeps a recurrent state between steps
RECURRENT_ALGOS = ("ppo_lstm",)

#: keys of an RL Zoo hyperparameter entry that are not algorithm kwargs and that both
#: ``hsv-gym train`` and ``python -m rl_zoo3.train`` understand
_NON_ALGO_KEYS = ("n_envs", "n_timesteps", "policy", "normalize", "env_kwargs", "env_wrapper",
                  "frame_stack")
#: RL Zoo keys ``hsv-gym train`` does not implement (refused by name, not ignored)
_ZOO_ONLY_KEYS = ("vec_env_wrapper", "callback", "monitor_kwargs", "noise_type", "noise_std")
#: former hsv_gym-only keys (RL Zoo passed them to the algorithm: a TypeError) → how to
#: say it now
_LEGACY_KEYS = {
    "action_mode": "env_wrapper: hsv_gym_agents.train.ResidualActionWrapper",
    "residual_scale": "env_wrapper: [{hsv_gym_agents.train.ResidualActionWrapper: "
                      "{scale: ...}}]",
    "vectorization": "hsv-gym train --vectorization (or train(vectorization=...))",
    "eval_freq": "hsv-gym train --eval-freq (or train(eval_freq=...))",
    "checkpoint_freq": "train(checkpoint_freq=...)",
}
#: RL Zoo's linear schedules ("lin_3e-4") for these algorithm kwargs
_SCHEDULE_KEYS = ("learning_rate", "clip_range", "clip_range_vf")


# ---------------------------------------------------------------------------- hyperparams
def _safe_eval(text: str) -> Any:
    """Evaluate an RL-Zoo ``policy_kwargs``/``normalize`` string such as
    ``"dict(net_arch=[64, 64], log_std_init=-1.0)"`` without ``eval``'s globals: only
    ``dict(...)`` calls, literals and ``nn.<Activation>`` names are allowed."""
    import torch.nn as nn

    tree = ast.parse(text, mode="eval")

    def ev(node):
        if isinstance(node, ast.Expression):
            return ev(node.body)
        if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) \
                and node.func.id == "dict" and not node.args:
            return {kw.arg: ev(kw.value) for kw in node.keywords}
        if isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name) \
                and node.value.id == "nn":
            return getattr(nn, node.attr)
        if isinstance(node, ast.Dict):
            return {ev(k): ev(v) for k, v in zip(node.keys, node.values)}
        if isinstance(node, ast.List | ast.Tuple):
            return [ev(e) for e in node.elts]
        if isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.USub):
            return -ev(node.operand)
        if isinstance(node, ast.Constant):
            return node.value
        raise ValueError(f"unsupported expression {ast.unparse(node)!r} in {text!r}: use "
                         "dict(...), literals and nn.<Activation> only")

    return ev(tree)


def hyperparams_entry(algo: str, env_id: str, path: str | os.PathLike | None = None,
                      overrides: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """The raw (unparsed, YAML-valued) entry of ``env_id`` in ``agents/hyperparams/
    <algo>.yml`` (or ``path``), with ``overrides`` (same YAML form) merged over it."""
    algo = _check_algo(algo)
    p = Path(path) if path is not None else HYPERPARAMS_DIR / f"{algo}.yml"
    if not p.is_file():
        raise FileNotFoundError(f"hyperparameter file {p} not found")
    from hsv_gym.yamlio import load_yaml

    data = load_yaml(p, what="hyperparameter file") or {}
    if not isinstance(data, dict):
        raise ValueError(f"{p}: top level must be a mapping of env ids, got "
                         f"{type(data).__name__}")
    if env_id not in data:
        raise ValueError(f"{p} has no entry for {env_id!r}; entries: {sorted(data)}")
    hp = dict(data[env_id])
    hp.update(overrides or {})
    return hp


def load_hyperparams(algo: str, env_id: str, path: str | os.PathLike | None = None,
                     overrides: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """The hyperparameter entry of ``env_id`` in ``agents/hyperparams/<algo>.yml`` (or
    ``path``), ``overrides`` merged over it (:func:`hyperparams_entry`), with
    ``policy_kwargs`` and string ``normalize`` parsed."""
    algo = _check_algo(algo)
    p = Path(path) if path is not None else HYPERPARAMS_DIR / f"{algo}.yml"
    hp = hyperparams_entry(algo, env_id, path, overrides)
    _check_keys(algo, hp, p)
    if isinstance(hp.get("policy_kwargs"), str):
        hp["policy_kwargs"] = _safe_eval(hp["policy_kwargs"])
    if isinstance(hp.get("normalize"), str):
        hp["normalize"] = _safe_eval(hp["normalize"])
    for key in ("n_timesteps", "learning_rate", "buffer_size", "learning_starts"):
        if isinstance(hp.get(key), str):
            try:
                hp[key] = float(hp[key])
            except ValueError:
                pass
    for key in ("n_timesteps", "buffer_size", "learning_starts", "batch_size", "n_steps",
                "n_envs", "frame_stack"):
        if key in hp and isinstance(hp[key], float):
            hp[key] = int(hp[key])
    for key in _SCHEDULE_KEYS:
        v = hp.get(key)
        if isinstance(v, str) and v.startswith("lin_"):
            from rl_zoo3.utils import linear_schedule

            hp[key] = linear_schedule(float(v[len("lin_"):]))
    hp["env_wrapper"] = parse_env_wrappers(hp.get("env_wrapper"))
    return hp


def _check_keys(algo: str, hp: Mapping[str, Any], path: Path) -> None:
    """Every key of an entry is an RL Zoo key or a kwarg of the algorithm class, so that
    ``rl_zoo3.train`` loads the same entry; anything else is refused by name."""
    import inspect

    for key in hp:
        if key in _LEGACY_KEYS:
            raise ValueError(f"{path}: key {key!r} is not an RL Zoo key (rl_zoo3 would pass "
                             f"it to the algorithm); use {_LEGACY_KEYS[key]}")
        if key in _ZOO_ONLY_KEYS:
            raise ValueError(f"{path}: RL Zoo key {key!r} is not supported by hsv-gym "
                             f"train; supported non-algorithm keys: {list(_NON_ALGO_KEYS)}")
    allowed = set(inspect.signature(_algo_class(algo).__init__).parameters) - {
        "self", "env", "policy", "kwargs"}
    unknown = sorted(set(hp) - allowed - set(_NON_ALGO_KEYS))
    if unknown:
        raise ValueError(f"{path}: unknown key(s) {unknown} for {algo.upper()}; allowed: "
                         f"{sorted(_NON_ALGO_KEYS)} and the {algo.upper()} kwargs "
                         f"{sorted(allowed)}")


def parse_env_wrappers(spec: Any) -> list[tuple[type, dict[str, Any]]]:
    """RL Zoo's ``env_wrapper`` value → ``[(wrapper class, kwargs), ...]`` in order.

    Accepted forms (as ``rl_zoo3.utils.get_wrapper_class``): ``None``; ``"module.Class"``;
    ``{"module.Class": {kwarg: value}}``; a list of those. The class is imported."""
    import importlib

    if spec is None:
        return []
    if isinstance(spec, list) and all(isinstance(e, tuple) for e in spec):
        return spec  # already parsed
    items = spec if isinstance(spec, list) else [spec]
    out: list[tuple[type, dict[str, Any]]] = []
    for item in items:
        kwargs: dict[str, Any]
        if isinstance(item, str):
            name, kwargs = item, {}
        elif isinstance(item, dict) and len(item) == 1:
            ((name, kwargs),) = item.items()
            kwargs = dict(kwargs or {})
        else:
            raise ValueError(f"env_wrapper entry {item!r}: use 'module.Class' or "
                             "{'module.Class': {kwargs}}")
        module, _, cls_name = str(name).rpartition(".")
        if not module:
            raise ValueError(f"env_wrapper {name!r}: give the importable 'module.Class'")
        try:
            cls = getattr(importlib.import_module(module), cls_name)
        except (ImportError, AttributeError) as err:
            raise ValueError(f"env_wrapper {name!r} cannot be imported: {err}") from None
        out.append((cls, kwargs))
    return out


def residual_scale_of(wrappers: Sequence[tuple[type, Mapping[str, Any]]]) -> float | None:
    """The ``scale`` of a :class:`ResidualActionWrapper` among ``wrappers`` (``None``:
    absolute actions)."""
    scales = [float(kw.get("scale", 1.0)) for cls, kw in wrappers
              if isinstance(cls, type) and issubclass(cls, ResidualActionWrapper)]
    if len(scales) > 1:
        raise ValueError("env_wrapper lists ResidualActionWrapper more than once")
    return scales[0] if scales else None


def _check_algo(algo: str) -> str:
    a = algo.lower()
    if a not in ALGOS:
        raise ValueError(f"algo = {algo!r}; allowed: {list(ALGOS)}")
    return a


def _algo_class(algo: str):
    """The SB3 / sb3-contrib class of an RL Zoo algorithm name."""
    a = _check_algo(algo)
    if a in ("ppo", "sac"):
        from stable_baselines3 import PPO, SAC

        return {"ppo": PPO, "sac": SAC}[a]
    try:
        from sb3_contrib import TQC, RecurrentPPO
    except ImportError as err:
        raise ImportError(f"algo {algo!r} needs sb3-contrib (pip install 'hsv_gym[train]')"
                          ) from err
    return {"ppo_lstm": RecurrentPPO, "tqc": TQC}[a]


# ---------------------------------------------------------------------------- actions
class ResidualAction:
    """Residual actions (``env_wrapper: hsv_gym_agents.train.ResidualActionWrapper`` in the
    hyperparameter YAML, an RL Zoo key): the policy outputs a
    correction to the open-loop reference command, env action
    ``a = clip(δ_ref(t_k)/δ_max + scale · a_policy, -1, 1)`` with δ_ref/δ_max read from the
    raw observation's ``reference`` block. The untrained policy (a_policy ≈ 0) then flies
    the paper's open-loop command instead of holding δ = 0, so learning starts from a
    tracking controller and only has to learn the shaping. Applied inside the training
    VecEnv (SB3 stores the policy's own action) and by :class:`hsv_gym_agents.evaluate.SB3Policy`.
    """

    def __init__(self, ref_index: int, scale: float = 1.0) -> None:
        self.ref_index = int(ref_index)
        self.scale = float(scale)

    @classmethod
    def for_env(cls, observation_structure: Mapping[str, slice], scale: float = 1.0
                ) -> ResidualAction:
        return cls(observation_structure["reference"].start, scale)

    def __call__(self, raw_obs: np.ndarray, policy_action: np.ndarray) -> np.ndarray:
        raw_obs = np.asarray(raw_obs)
        ref = raw_obs[..., self.ref_index:self.ref_index + 1]
        return np.clip(ref + self.scale * np.asarray(policy_action), -1.0, 1.0
                       ).astype(np.float32)

    def as_dict(self) -> dict[str, Any]:
        return {"action_mode": "residual", "ref_index": self.ref_index, "scale": self.scale}


class ResidualActionWrapper(gym.Wrapper):
    """Single-env form of :class:`ResidualAction`: ``env_wrapper`` of the hyperparameter
    YAML (RL Zoo wraps every env with it; ``hsv-gym train`` applies the same transform
    inside the native vector env, or this wrapper with ``--vectorization dummy``)."""

    def __init__(self, env: gym.Env, scale: float = 1.0) -> None:
        scale = float(scale)
        if not (math.isfinite(scale) and scale > 0):
            raise ValueError(f"ResidualActionWrapper scale = {scale!r} must be finite and > 0")
        super().__init__(env)
        structure = cast("PitchEnv", env.unwrapped).observation_structure
        self.transform = ResidualAction.for_env(structure, scale)
        self._obs: np.ndarray | None = None

    def reset(self, **kwargs):
        self._obs, info = self.env.reset(**kwargs)
        return self._obs, info

    def step(self, action):
        if self._obs is None:
            raise RuntimeError("ResidualActionWrapper: reset() before step()")
        out = self.env.step(self.transform(self._obs, action))
        self._obs = out[0]
        return out


class ScheduleClampVecNormalize(VecNormalize):
    """SB3 ``VecNormalize`` that first clamps chosen raw observation entries to
    ``[clamp_lo, clamp_hi]`` (raw units; ±inf = not clamped), so that a policy is not
    asked to extrapolate in them. Used for the scheduling inputs (flight condition,
    temperatures) of an imitation student, clamped to the range its training episodes
    covered (:class:`~hsv_gym_agents.imitation.ImitationSettings` ``clamp_schedule``).
    Pickled with the bounds in ``vecnormalize.pkl``, so a loaded policy clamps too;
    without bounds it is a plain VecNormalize."""

    clamp_lo: np.ndarray | None = None
    clamp_hi: np.ndarray | None = None

    def set_clamp(self, lo: np.ndarray, hi: np.ndarray) -> None:
        lo = np.asarray(lo, dtype=np.float64)
        hi = np.asarray(hi, dtype=np.float64)
        shape = self.observation_space.shape
        if lo.shape != shape or hi.shape != shape:
            raise ValueError(f"clamp bounds of shape {lo.shape}/{hi.shape}; the "
                             f"observation has shape {shape}")
        if np.isnan(lo).any() or np.isnan(hi).any() or (lo > hi).any():
            raise ValueError("clamp bounds must be non-NaN with lo <= hi")
        self.clamp_lo, self.clamp_hi = lo, hi

    def _normalize_obs(self, obs: np.ndarray, obs_rms) -> np.ndarray:
        if self.clamp_lo is not None:
            obs = np.clip(obs, self.clamp_lo, self.clamp_hi)
        return super()._normalize_obs(obs, obs_rms)


# ---------------------------------------------------------------------------- adapters
class Sb3VectorAdapter(VecEnv):
    """SB3 ``VecEnv`` over the hsv_gym native vector env in
    ``autoreset_mode=AutoresetMode.SAME_STEP`` (refused otherwise): the env resets
    finished members within the step, as SB3 expects, and the adapter translates
    ``info["final_obs"]`` into ``terminal_observation``, the finished members'
    ``info["final_info"]`` into their info dicts and the flags into
    ``TimeLimit.truncated``; it never resets a member itself.

    ``options_fn(i, rng) -> dict`` supplies the reset options of member i's next episode
    (the training scenario distribution), installed as the env's ``episode_options``;
    ``None`` uses the env kwargs. Only the ``info_keys`` listed are copied into SB3's
    per-env info dicts (converting every physical value each step would cost more than
    the learning needs).
    """

    def __init__(self, venv, options_fn: Callable[[int, np.random.Generator], dict] | None
                 = None, *, seed: int | None = None,
                 info_keys: Sequence[str] = ("termination_reason",),
                 action_transform: Callable[[np.ndarray, np.ndarray], np.ndarray] | None = None
                 ) -> None:
        from gymnasium.vector import AutoresetMode

        mode = getattr(venv, "metadata", {}).get("autoreset_mode")
        if mode is not AutoresetMode.SAME_STEP:
            raise ValueError(f"Sb3VectorAdapter needs a vector env with autoreset_mode="
                             f"SAME_STEP (SB3 resets within the step), got {mode!r}; make "
                             "it with gymnasium.make_vec(..., autoreset_mode='SameStep')")
        base = getattr(venv, "unwrapped", venv)
        if not hasattr(base, "episode_options"):
            raise TypeError(f"Sb3VectorAdapter needs the hsv_gym native vector env (per-"
                            f"member episode_options), got {type(base).__name__}")
        self.venv = venv
        self.action_transform = action_transform
        self._last_obs: np.ndarray | None = None
        n = int(venv.num_envs)
        super().__init__(n, venv.single_observation_space, venv.single_action_space)
        self.options_fn = options_fn
        self.info_keys = tuple(info_keys)
        self._actions: np.ndarray | None = None
        self._base_seed = seed
        self._rngs = [np.random.default_rng(None if seed is None else seed + 1000 + i)
                      for i in range(n)]
        self.metadata = getattr(venv, "metadata", {})
        self.render_mode = None
        base.episode_options = (None if options_fn is None else self._member_options)

    @property
    def unwrapped_vector_env(self):
        return self.venv

    def _member_options(self, i: int) -> dict:
        """Reset options of member i's next episode (the env's ``episode_options``)."""
        return {} if self.options_fn is None else dict(self.options_fn(i, self._rngs[i]))

    def reset(self):
        seeds = [s if s is not None else (None if self._base_seed is None
                                          else self._base_seed + i)
                 for i, s in enumerate(self._seeds)]
        if any(s is not None for s in self._seeds):  # SB3's env.seed(): re-seed samplers
            self._rngs = [np.random.default_rng(None if s is None else s + 1000)
                          for s in seeds]
        obs, _ = self.venv.reset(seed=seeds)  # scenarios from episode_options
        self._base_seed = None  # seeds are used once, like SB3's VecEnvs
        self._reset_seeds()
        self._reset_options()
        self._last_obs = np.array(obs, copy=True)
        return np.array(obs, copy=True)

    def step_async(self, actions: np.ndarray) -> None:
        actions = np.asarray(actions)
        if self.action_transform is not None:
            if self._last_obs is None:
                raise RuntimeError("Sb3VectorAdapter: reset() before step()")
            actions = self.action_transform(self._last_obs, actions)
        self._actions = actions

    def step_wait(self):
        obs, rew, term, trunc, info = self.venv.step(self._actions)
        obs = np.array(obs, copy=True)
        done = np.logical_or(term, trunc)
        final = info.get("final_info", {})
        infos: list[dict[str, Any]] = [{} for _ in range(self.num_envs)]
        for k in self.info_keys:
            if k in info:  # a finished member reports its last step, not its reset
                v, fv = info[k], final.get(k)
                for i in range(self.num_envs):
                    infos[i][k] = fv[i] if done[i] and fv is not None else v[i]
        for j in np.flatnonzero(done):
            infos[j]["TimeLimit.truncated"] = bool(trunc[j] and not term[j])
            infos[j]["terminal_observation"] = info["final_obs"][j]
        self._last_obs = obs.copy()
        return obs, np.asarray(rew, dtype=np.float32), done, infos

    def close(self) -> None:
        self.venv.close()

    # attribute access: one shared underlying env
    def get_attr(self, attr_name, indices=None):
        return [getattr(self.venv, attr_name)] * len(list(self._get_indices(indices)))

    def set_attr(self, attr_name, value, indices=None):
        setattr(self.venv, attr_name, value)

    def env_method(self, method_name, *method_args, indices=None, **method_kwargs):
        return [getattr(self.venv, method_name)(*method_args, **method_kwargs)
                for _ in self._get_indices(indices)]

    def env_is_wrapped(self, wrapper_class, indices=None):
        return [False] * len(list(self._get_indices(indices)))

    def get_images(self):  # pragma: no cover - rendering not used in training
        return []


class ScenarioSampleWrapper(gym.Wrapper):
    """Single-env wrapper: each ``reset()`` without options draws the episode's scenario
    from ``sampler(rng)`` (used with SB3's Dummy/SubprocVecEnv)."""

    def __init__(self, env: gym.Env, sampler: Callable[[np.random.Generator], dict],
                 seed: int | None = None) -> None:
        super().__init__(env)
        self.sampler = sampler
        self._rng = np.random.default_rng(seed)

    def reset(self, *, seed=None, options=None):
        if seed is not None:
            self._rng = np.random.default_rng(seed + 1000)
        if options is None:
            options = self.sampler(self._rng)
        return self.env.reset(seed=seed, options=options)


class ScenarioCycleWrapper(gym.Wrapper):
    """Single-env wrapper that plays a fixed scenario list in order, one per ``reset``
    (the eval env of :class:`FixedScenarioEvalCallback`); ``rewind()`` restarts it."""

    def __init__(self, env: gym.Env, scenarios: Sequence) -> None:
        super().__init__(env)
        self.scenarios = list(scenarios)
        if not self.scenarios:
            raise ValueError("ScenarioCycleWrapper needs at least one scenario")
        self._next = 0

    def rewind(self) -> None:
        self._next = 0

    def reset(self, *, seed=None, options=None):
        sc = self.scenarios[self._next % len(self.scenarios)]
        self._next += 1
        return self.env.reset(seed=sc.seed, options=sc.options())


# ---------------------------------------------------------------------------- env factories
def make_env(env_id: str, **kwargs: Any) -> gym.Env:
    """``gymnasium.make(env_id, **kwargs)``, built once: the ids register no TimeLimit, the
    env truncates at its own ``episode_duration_s`` (see :mod:`hsv_gym.envs`)."""
    import hsv_gym.envs  # noqa: F401

    return gym.make(env_id, **kwargs)


def resolve_config(config):
    """A loaded :class:`~hsv_gym.config.HsvConfig` for a preset name / YAML path (passed
    through if already loaded). Training and evaluation pass the *object* to every env so
    one run uses one physics even if the YAML file changes while it runs."""
    from hsv_gym.config import HsvConfig, load_config

    return config if isinstance(config, HsvConfig) else load_config(config)


def config_label(config) -> dict[str, str]:
    from hsv_gym.config import config_hash

    cfg = resolve_config(config)
    return {"config": str(getattr(cfg, "name", config)), "config_hash": config_hash(cfg)}


def _env_kwargs(config, env_kwargs: Mapping[str, Any] | None) -> dict[str, Any]:
    kw = {"config": config}
    kw.update(env_kwargs or {})
    return kw


def training_distribution(env_id: str, training: str = "train_v1",
                          env_kwargs: Mapping[str, Any] | None = None):
    """The :class:`~hsv_gym_agents.scenarios.TrainingDistribution` ``training`` of
    ``env_id``; a ``preheat_s`` env kwarg scales ``train_v2``'s pre-heat grid (by
    ``preheat_s / 400``, the held-out sets' rule)."""
    from .scenarios import TrainingDistribution

    return TrainingDistribution(env_id, training,
                                preheat_s=(env_kwargs or {}).get("preheat_s"))


def prime_training_starts(env, dist, progress: bool = False) -> None:
    """Pre-heat every (flight, pre-heat) start of ``dist`` into ``env``'s reset cache
    (an hsv_gym env, vector env or SB3 VecEnv of them)."""
    for p in dist.preheats():
        if hasattr(env, "env_method"):  # SB3 VecEnv: one reset cache per env
            env.env_method("prime_thermal_cache", dist.flights(), preheat_s=p)
        else:
            env.prime_thermal_cache(dist.flights(), progress=progress, preheat_s=p)


def make_train_env(env_id: str, n_envs: int, *, seed: int = 0, config: str = "paper",
                   env_kwargs: Mapping[str, Any] | None = None,
                   vectorization: str = "native", sample_scenarios: bool = True,
                   residual_scale: float | None = None, prime: bool = True,
                   prime_budget: int | None = None, progress: bool = False,
                   wrappers: Sequence[tuple[type, Mapping[str, Any]]] = (),
                   training: str = "train_v1") -> VecEnv:
    """Training VecEnv (not yet Monitor/Normalize-wrapped); see the module doc.

    ``training``: the per-episode scenario distribution
    (:data:`~hsv_gym_agents.scenarios.TRAINING_DISTRIBUTIONS`; ``train_v2`` draws the
    pre-heat too).

    ``wrappers``: further single-env wrappers ``(class, kwargs)`` applied in order after
    the residual action (the YAML's ``env_wrapper`` besides ResidualActionWrapper); only
    with ``vectorization`` dummy or subproc (the native vector env has no single envs).

    ``prime``: compute the episode-start pre-heats of the whole training grid now
    (:meth:`~hsv_gym.envs.core.PitchCore.prime_thermal_cache`, a few seconds), so
    that no reset during training pays a pre-heat march; with ``prime_budget`` (total
    training steps) only when that budget has at least as many episodes as the grid has
    flights (a short run would pre-heat flights it never visits)."""
    import hsv_gym.envs  # noqa: F401  (registers the ids)

    kw = _env_kwargs(config, env_kwargs)
    dist = training_distribution(env_id, training, env_kwargs) if sample_scenarios else None
    if vectorization == "native" and wrappers:
        raise ValueError(f"env_wrapper {[c.__name__ for c, _ in wrappers]}: the native vector "
                         "env runs no single envs to wrap (only ResidualActionWrapper is "
                         "applied natively); use vectorization 'dummy' or 'subproc'")
    if vectorization == "native":
        native = cast("PitchVectorEnv", gym.make_vec(
            env_id, num_envs=n_envs, vectorization_mode="vector_entry_point",
            autoreset_mode="SameStep", **kw))
        if dist is not None and _should_prime(prime, _episodes(prime_budget,
                                                               native.settings.episode_steps),
                                              dist):
            prime_training_starts(native, dist, progress)
        fn = None if dist is None else (lambda i, rng: dist.sample(rng))
        tf = (None if residual_scale is None
              else ResidualAction.for_env(native.observation_structure, residual_scale))
        return Sb3VectorAdapter(native, fn, seed=seed, action_transform=tf)
    if vectorization not in ("dummy", "subproc"):
        raise ValueError(f"vectorization = {vectorization!r}; allowed: native, dummy, subproc")
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    def wrap(env):
        if residual_scale is not None:
            env = ResidualActionWrapper(env, residual_scale)
        for cls, wkw in wrappers:
            env = cls(env, **wkw)
        return env if dist is None else ScenarioSampleWrapper(env, dist.sample)

    venv = make_vec_env(env_id, n_envs=n_envs, seed=seed, env_kwargs=kw, wrapper_class=wrap,
                        vec_env_cls=SubprocVecEnv if vectorization == "subproc"
                        else DummyVecEnv)
    steps = venv.get_attr("settings")[0].episode_steps
    if dist is not None and _should_prime(prime, _episodes(prime_budget, steps), dist):
        prime_training_starts(venv, dist)
    return venv


def _episodes(budget: int | None, episode_steps: int) -> float | None:
    """Episodes in a budget of env steps (None: unbounded)."""
    return None if budget is None else budget / episode_steps


def _should_prime(prime: bool, episodes: float | None, dist) -> bool:
    """Prime unless disabled, or unless the budget has fewer ``episodes`` than the
    distribution has (flight, pre-heat) starts (a short run would pre-heat starts it
    never visits)."""
    return prime and (episodes is None or episodes >= len(dist.starts()))


def make_eval_env(env_id: str, scenarios: Sequence, *, config: str = "paper",
                  env_kwargs: Mapping[str, Any] | None = None,
                  residual_scale: float | None = None,
                  wrappers: Sequence[tuple[type, Mapping[str, Any]]] = ()) -> VecEnv:
    """One-env DummyVecEnv that cycles through ``scenarios`` (VecMonitor-wrapped), with
    the training env's wrappers (residual action, then ``wrappers``)."""
    from stable_baselines3.common.vec_env import DummyVecEnv, VecMonitor

    kw = _env_kwargs(config, env_kwargs)
    pre = {s.preheat_s for s in scenarios}
    if len(pre) > 1:
        raise ValueError("an eval env serves one pre-heat; split the scenario set by preheat_s")
    (p,) = pre
    if p is not None:
        kw["preheat_s"] = p
    def make():
        env = make_env(env_id, **kw)
        if residual_scale is not None:
            env = ResidualActionWrapper(env, residual_scale)
        for cls, wkw in wrappers:
            env = cls(env, **wkw)
        return ScenarioCycleWrapper(env, scenarios)

    return VecMonitor(DummyVecEnv([make]))


# ---------------------------------------------------------------------------- callbacks
def progress_bar_available() -> bool:
    """SB3's ``progress_bar=True`` needs tqdm and rich."""
    return all(importlib.util.find_spec(m) is not None for m in ("tqdm", "rich"))


class TqdmProgressCallback(BaseCallback):
    """Plain-tqdm progress bar: the fallback when ``rich`` is not installed."""

    def __init__(self, total: int) -> None:
        super().__init__()
        self.total = int(total)
        self.bar: Any = None  # a tqdm bar from the training start on

    def _on_training_start(self) -> None:
        from tqdm import tqdm

        self.bar = tqdm(total=self.total, unit="step", desc="training", dynamic_ncols=True,
                        mininterval=1.0)

    def _on_step(self) -> bool:
        if self.bar is not None:
            self.bar.update(self.training_env.num_envs)
        return True

    def _on_training_end(self) -> None:
        if self.bar is not None:
            self.bar.close()


def _fixed_scenario_eval_callback(eval_env: VecEnv, n_episodes: int, **kwargs):
    from stable_baselines3.common.callbacks import EvalCallback

    class FixedScenarioEvalCallback(EvalCallback):
        """EvalCallback whose every evaluation plays the same scenarios in the same order
        (the cycling eval env is rewound before each evaluation)."""

        def _on_step(self) -> bool:
            if self.eval_freq > 0 and self.n_calls % self.eval_freq == 0:
                self.eval_env.env_method("rewind")
            return super()._on_step()

    return FixedScenarioEvalCallback(eval_env, n_eval_episodes=n_episodes, **kwargs)


class CriticWarmup(BaseCallback):
    """Freeze the actor (:func:`~hsv_gym_agents.imitation.actor_parameters`) for the
    first ``steps`` env steps of a PPO run, so that the value function is fitted to the
    (imitated) policy's returns before the policy follows its advantages; then unfreeze
    it."""

    def __init__(self, steps: int) -> None:
        super().__init__()
        if steps < 0:
            raise ValueError(f"critic warm-up steps = {steps}; allowed: >= 0")
        self.steps = int(steps)
        self.frozen = False

    def _set(self, frozen: bool) -> None:
        from .imitation import actor_parameters

        for p in actor_parameters(self.model.policy):
            p.requires_grad_(not frozen)
        self.frozen = frozen

    def _on_training_start(self) -> None:
        if self.steps > 0:
            self._set(True)

    def _on_rollout_end(self) -> None:
        if self.frozen and self.num_timesteps >= self.steps:
            self._set(False)

    def _on_step(self) -> bool:
        return True

    def _on_training_end(self) -> None:
        if self.frozen:
            self._set(False)


# ---------------------------------------------------------------------------- train
@dataclass
class TrainResult:
    model_path: Path
    vecnormalize_path: Path | None
    out_dir: Path
    timesteps: int
    wall_s: float
    fps: float
    hyperparams: dict[str, Any]
    imitation: dict[str, Any] | None = None


def train(algo: str, env_id: str, out_dir: str | os.PathLike, *, timesteps: int | None = None,
          seed: int = 0, config: str = "paper", hyperparams_file: str | None = None,
          env_kwargs: Mapping[str, Any] | None = None, n_envs: int | None = None,
          eval_set: str | None = "eval_v1", eval_freq: int | None = None,
          eval_preheat_s: float | None = None, checkpoint_freq: int | None = None,
          progress_bar: bool = True, tensorboard: bool = True, verbose: int = 0,
          vectorization: str | None = None,
          hyperparams_overrides: Mapping[str, Any] | None = None,
          imitation: Any = None, critic_warmup_steps: int = 0,
          training: str = "train_v1") -> TrainResult:
    """Train ``algo`` on ``env_id`` and save the model and its VecNormalize statistics.

    ``timesteps`` overrides the YAML ``n_timesteps``; ``eval_freq``/``checkpoint_freq``
    are in total env steps (divided by ``n_envs`` for SB3's per-call counters); ``None``
    → a tenth of the budget, at least one PPO rollout (a quarter for checkpoints), ``0``
    → no checkpoints. ``eval_set=None`` disables the EvalCallback. ``hyperparams_overrides``
    (YAML-form values, e.g. ``{"n_envs": 2, "policy_kwargs": "dict(net_arch=[16])"}``) are
    merged over the YAML entry. The RL Zoo key ``frame_stack: k`` stacks the last k
    observations (SB3's ``VecFrameStack``, applied after VecNormalize, as RL Zoo does:
    the statistics are those of one observation, the policy sees k normalised frames,
    zero-filled at an episode start).
    ``imitation`` (an :class:`~hsv_gym_agents.imitation.ImitationSettings` or its mapping;
    PPO without frame stacking only): before any PPO step, fit the policy to a teacher
    controller by DAgger (:func:`~hsv_gym_agents.imitation.imitate`, on the training
    distribution and physics; its observation statistics become the VecNormalize ones);
    the PPO stage that follows (``timesteps`` may then be 0: imitation only) starts with
    ``critic_warmup_steps`` env steps of value-function fitting with the actor frozen
    (:class:`CriticWarmup`). The report is in run.json's
    ``imitation`` (its env steps are not counted in ``timesteps``).
    ``training``: the training scenario distribution (``train_v1``, or ``train_v2``, which
    draws the pre-heat per episode too; :mod:`hsv_gym_agents.scenarios`).
    Writes ``model.zip``, ``vecnormalize.pkl``, ``run.json``, ``tb/``, ``checkpoints/``,
    ``eval/`` (``evaluations.npz``, ``best_model.zip``) in ``out_dir``.
    """
    import torch
    from stable_baselines3.common.callbacks import CallbackList, CheckpointCallback
    from stable_baselines3.common.vec_env import VecFrameStack, VecMonitor

    from .scenarios import TRAINING_DISTRIBUTIONS, get_scenario_set

    algo = _check_algo(algo)
    if training not in TRAINING_DISTRIBUTIONS:
        raise ValueError(f"training = {training!r}; allowed: {list(TRAINING_DISTRIBUTIONS)}")
    hp = load_hyperparams(algo, env_id, hyperparams_file, hyperparams_overrides)
    cfg_label = config_label(config)
    config = resolve_config(config)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    n_envs = int(n_envs or hp.get("n_envs", 1))
    total = int(timesteps if timesteps is not None else hp.get("n_timesteps", 100_000))
    settings = None
    if imitation is not None:
        from .imitation import ImitationSettings

        settings = (imitation if isinstance(imitation, ImitationSettings)
                    else ImitationSettings.from_mapping(imitation))
        if algo != "ppo" or int(hp.get("frame_stack") or 1) > 1:
            raise ValueError(f"imitation: PPO on single observations only (algo {algo!r}, "
                             f"frame_stack {hp.get('frame_stack') or 1})")
    if total < (0 if settings is not None else 1):
        raise ValueError(f"timesteps = {total} must be >= 1 (>= 0 with imitation)")
    if int(critic_warmup_steps) < 0:
        raise ValueError(f"critic_warmup_steps = {critic_warmup_steps}; allowed: >= 0")
    kw = dict(hp.get("env_kwargs") or {})
    kw.update(env_kwargs or {})
    kw.pop("config", None)  # one physics: the ``config`` argument (resolved above)
    vec_mode = vectorization or "native"
    # One torch thread: with 2+ OpenMP threads, tiny MLP kernels interleaved with numpy's
    # BLAS calls in the env spin-wait against each other (measured: torch.tanh on a (8, 64)
    # tensor 0.01 ms with 1 thread vs 0.18-5 ms with 2 threads on a 2-core machine).
    torch.set_num_threads(1)

    wrappers = list(hp.get("env_wrapper") or [])
    res_scale = residual_scale_of(wrappers)
    mode = "absolute" if res_scale is None else "residual"
    others = [(c, w) for c, w in wrappers if not issubclass(c, ResidualActionWrapper)]
    if settings is not None and others:
        raise ValueError(f"imitation: env_wrapper {[c.__name__ for c, _ in others]} is not "
                         "supported (the student is fitted on the env's own observation)")
    venv: VecEnv = VecMonitor(make_train_env(
        env_id, n_envs, seed=seed, config=config, env_kwargs=kw, vectorization=vec_mode,
        residual_scale=res_scale, prime_budget=total, progress=progress_bar, wrappers=others,
        training=training))
    ref_index = None
    if res_scale is not None:
        ref_index = int(venv.get_attr("observation_structure")[0]["reference"].start)
    vn_cls: type[VecNormalize] = (ScheduleClampVecNormalize if settings is not None
                                  and settings.clamp_schedule else VecNormalize)
    norm = hp.get("normalize", False)
    norm_kwargs = norm if isinstance(norm, dict) else ({} if norm else None)
    vecnorm = None
    if norm_kwargs is not None:
        norm_kwargs = {"gamma": hp.get("gamma", 0.99), **norm_kwargs}
        venv = vecnorm = vn_cls(venv, **norm_kwargs)
    n_stack = int(hp.get("frame_stack") or 1)
    if n_stack < 1:
        raise ValueError(f"frame_stack = {n_stack} must be >= 1")
    if n_stack > 1:
        venv = VecFrameStack(venv, n_stack)

    algo_kwargs = {k: v for k, v in hp.items() if k not in _NON_ALGO_KEYS}
    if algo in ("ppo", "ppo_lstm"):
        n_steps = int(algo_kwargs.get("n_steps", 2048))
        bs = int(algo_kwargs.get("batch_size", 64))
        if (n_steps * n_envs) % bs:
            warnings.warn(f"PPO: n_steps * n_envs = {n_steps * n_envs} is not a multiple of "
                          f"batch_size = {bs}; the last minibatch is truncated", stacklevel=2)
    model_cls = _algo_class(algo)
    if tensorboard and importlib.util.find_spec("tensorboard") is None:
        warnings.warn("tensorboard is not installed (pip install 'hsv_gym[train]'): "
                      "training without TensorBoard logs", stacklevel=2)
        tensorboard = False
    model = model_cls(hp.get("policy", "MlpPolicy"), venv, seed=seed, verbose=verbose,
                      tensorboard_log=str(out / "tb") if tensorboard else None,
                      device="cpu", **algo_kwargs)

    callbacks: list[BaseCallback] = []
    eval_env = None
    if eval_set:
        scen = get_scenario_set(eval_set, env_id, preheat_s=eval_preheat_s)
        pre = scen[0].preheat_s
        scen = [s for s in scen if s.preheat_s == pre]
        eval_env = make_eval_env(env_id, scen, config=config, env_kwargs=kw,
                                 residual_scale=res_scale, wrappers=others)
        if norm_kwargs is not None:
            eval_env = vn_cls(eval_env, training=False, norm_reward=False,
                              **{k: v for k, v in norm_kwargs.items()
                                 if k not in ("norm_reward", "training")})
        if n_stack > 1:
            eval_env = VecFrameStack(eval_env, n_stack)
        # default: ten evaluations, but not more often than once per rollout (PPO)
        rollout = n_envs * int(algo_kwargs.get("n_steps", 1)) if algo in ("ppo", "ppo_lstm") \
            else n_envs
        ef = int(eval_freq or max(total // 10, rollout))
        callbacks.append(_fixed_scenario_eval_callback(
            eval_env, len(scen), eval_freq=max(ef // n_envs, 1),
            best_model_save_path=str(out / "eval"), log_path=str(out / "eval"),
            deterministic=True, verbose=verbose))
    cf = int(max(total // 4, n_envs) if checkpoint_freq is None else checkpoint_freq)
    if cf > 0:
        callbacks.append(CheckpointCallback(save_freq=max(cf // n_envs, 1),
                                            save_path=str(out / "checkpoints"),
                                            name_prefix=algo, save_vecnormalize=True))
    use_sb3_bar = progress_bar and progress_bar_available()
    if progress_bar and not use_sb3_bar:
        callbacks.append(TqdmProgressCallback(total))

    imitation_report = None
    if settings is not None:
        imitation_report = _imitation_stage(model, vecnorm, venv, eval_env, len(scen) if
                                            eval_set else 0, env_id, config, kw, res_scale,
                                            ref_index, settings, seed, progress_bar, training)
    t0 = time.perf_counter()
    if total > 0:
        if settings is not None and critic_warmup_steps > 0:
            callbacks.insert(0, CriticWarmup(int(critic_warmup_steps)))
        model.learn(total_timesteps=total, callback=CallbackList(callbacks),
                    progress_bar=use_sb3_bar, tb_log_name=algo)
    wall = time.perf_counter() - t0
    model_path = out / "model.zip"
    model.save(model_path)
    vn_path = None
    if vecnorm is not None:
        vn_path = out / "vecnormalize.pkl"
        vecnorm.save(str(vn_path))
    fps = model.num_timesteps / max(wall, 1e-9)
    run = {"algo": algo, "env_id": env_id, **cfg_label, "seed": seed,
           "timesteps": int(model.num_timesteps), "wall_s": wall, "fps": fps,
           "n_envs": n_envs, "vectorization": vec_mode,
           "env_kwargs": {k: v for k, v in kw.items() if k != "config"},
           "hyperparams": {k: (v if isinstance(v, int | float | str | bool | type(None))
                               else repr(v)) for k, v in hp.items()},
           "eval_set": eval_set, "training_distribution": training,
           "action_mode": mode, "residual_scale": res_scale, "ref_index": ref_index,
           "frame_stack": n_stack, "recurrent": algo in RECURRENT_ALGOS,
           "imitation": imitation_report, "critic_warmup_steps": int(critic_warmup_steps)
           if settings is not None else 0}
    (out / "run.json").write_text(json.dumps(run, indent=2, default=str))
    venv.close()
    if eval_env is not None:
        eval_env.close()
    return TrainResult(model_path, vn_path, out, int(model.num_timesteps), wall,
                       fps if math.isfinite(fps) else 0.0, hp, imitation_report)


def _imitation_stage(model, vecnorm, venv, eval_env, n_eval: int, env_id: str, config,
                     env_kwargs: Mapping[str, Any], res_scale: float | None,
                     ref_index: int | None, settings, seed: int, progress: bool,
                     training: str = "train_v1") -> dict[str, Any]:
    """The DAgger stage of :func:`train` (see there); returns the report as a dict."""
    from stable_baselines3.common.evaluation import evaluate_policy
    from stable_baselines3.common.vec_env import sync_envs_normalization

    from .imitation import imitate

    dist = training_distribution(env_id, training, env_kwargs)
    episodes = sum(int(n) for n, _ in settings.rounds)

    def env_factory() -> gym.Env:
        env = make_env(env_id, **_env_kwargs(config, env_kwargs))
        if _should_prime(True, episodes, dist):
            prime_training_starts(env.unwrapped, dist)
        return env

    evaluate = None
    if eval_env is not None and n_eval > 0:
        def evaluate() -> float:
            if vecnorm is not None:
                sync_envs_normalization(venv, eval_env)
                if getattr(vecnorm, "clamp_lo", None) is not None:
                    eval_env.set_clamp(vecnorm.clamp_lo, vecnorm.clamp_hi)
            eval_env.env_method("rewind")
            rets, _ = evaluate_policy(model, eval_env, n_eval_episodes=n_eval,
                                      deterministic=True, return_episode_rewards=True)
            return float(np.mean(rets))

    transform = (None if res_scale is None or ref_index is None
                 else ResidualAction(ref_index, res_scale))
    report = imitate(model.policy, vecnorm, env_factory, dist.sample, settings, seed=seed,
                     transform=transform, design_preheat_s=env_kwargs.get("preheat_s"),
                     training=training,
                     evaluate=evaluate, progress=progress)
    return report.as_dict()
