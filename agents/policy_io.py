"""Loading a trained policy: :func:`load_policy` (an SB3 run folder or ``model.zip``, or
``pretrained:<name>``) and the shipped policies' folders (:func:`load_pretrained`,
:class:`PretrainedSpec`, :func:`verify_files`).

The layer below the evaluation harness (:mod:`hsv_gym_agents.evaluate` re-exports
:class:`SB3Policy` and :func:`load_policy`) and below :mod:`hsv_gym_agents.pretrained`
(which re-exports the shipped-policy names and adds the export from a benchmark), so
that the harness, the benchmark and the export import each other in one direction only
(the ``hsv_gym_agents`` layer contract in ``pyproject.toml``).
"""

from __future__ import annotations

import hashlib
import json
import os
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from hsv_gym.config import config_hash
from hsv_gym.envs.env_state import FINGERPRINT_TOL, fingerprint_distance

from .safe_load import UnsafePolicyFile, load_sb3_model, load_vecnormalize

__all__ = ["SB3Policy", "load_policy", "PRETRAINED_DIR", "MAX_BYTES", "PretrainedMismatch",
           "PretrainedSpec", "available", "pretrained_dir", "verify_files", "load_pretrained"]

PRETRAINED_DIR = Path(__file__).resolve().parent / "pretrained"
#: size limit of one shipped policy (all its files)
MAX_BYTES = 1_048_576
_REBUILD = ("re-run the benchmark on the current physics and export again: "
            "hsv-gym benchmark --preset full_v2 --out agents/results && "
            "hsv-gym benchmark export-best --out agents/results")


class PretrainedMismatch(ValueError):
    """A shipped policy played on an env whose physics or family it was not trained on."""


def available(root: str | os.PathLike | None = None) -> dict[str, dict[str, Any]]:
    """name → meta.json of every shipped policy under ``root`` (default: the package's)."""
    base = Path(root) if root is not None else PRETRAINED_DIR
    out: dict[str, dict[str, Any]] = {}
    if base.is_dir():
        for d in sorted(base.iterdir()):
            m = d / "meta.json"
            if m.is_file():
                out[d.name] = json.loads(m.read_text())
    return out


def pretrained_dir(name: str, root: str | os.PathLike | None = None) -> Path:
    """The folder of shipped policy ``name`` (a folder name or an env family)."""
    name = name.removeprefix("pretrained:")
    base = Path(root) if root is not None else PRETRAINED_DIR
    ships = available(base)
    if name in ships:
        return base / name
    family = [n for n, m in ships.items() if m.get("family") == name]
    if len(family) == 1:
        return base / family[0]
    listing = ", ".join(sorted(ships)) or "none (run hsv-gym benchmark export-best)"
    raise ValueError(f"no shipped policy 'pretrained:{name}'; available: {listing}")


@dataclass(frozen=True)
class PretrainedSpec:
    """What a shipped policy was trained on (from its meta.json). ``rom_fingerprint``
    (``env.unwrapped.rom_fingerprint()``; absent in exports before it existed)
    is what the ROM is checked against: a rebuild of the same ROM on another machine or
    with another thread count differs from the training one by round-off only and is
    accepted; without a fingerprint the bitwise ``rom_id`` must match."""

    name: str
    family: str
    env_id: str
    config: str
    config_hash: str
    rom_id: str
    rom_fingerprint: Mapping[str, Any] | None = None

    @classmethod
    def from_meta(cls, meta: Mapping[str, Any]) -> PretrainedSpec:
        return cls(meta["name"], meta["family"], meta["env_id"], meta["config"],
                   meta["config_hash"], meta["rom_id"], meta.get("rom_fingerprint"))

    def differences(self, env) -> list[str]:
        """What differs between this policy's training env and ``env``."""
        u = env.unwrapped
        fam = u.family
        diffs = []
        if fam != self.family:
            diffs.append(f"env family {self.family} (policy) vs {fam} (this env)")
        h = config_hash(u.settings.cfg)
        if h != self.config_hash:
            diffs.append(f"config hash {self.config_hash} ({self.config!r}, policy) vs {h} "
                         f"({getattr(u.settings.cfg, 'name', '?')!r}, this env)")
        rid = u.rom_identity()
        if self.rom_fingerprint is not None:
            dist = fingerprint_distance(self.rom_fingerprint, u.rom_fingerprint())
            if not dist <= FINGERPRINT_TOL:
                diffs.append(f"ROM operators {self.rom_id} (policy) vs {rid} (this env), "
                             f"fingerprint distance {dist:.3g} > {FINGERPRINT_TOL:g} (more "
                             "than round-off)")
        elif rid != self.rom_id:
            diffs.append(f"ROM operators {self.rom_id} (policy) vs {rid} (this env)")
        return diffs

    def check_env(self, env) -> None:
        """Raise :class:`PretrainedMismatch` unless ``env`` has this policy's physics."""
        diffs = self.differences(env)
        if diffs:
            # another env family: the fix is the right env id, whatever else differs
            # (the other family's ROM operators differ by construction)
            family = any(d.startswith("env family") for d in diffs)
            hint = (f"play it on {self.env_id}" if family
                    else f"the physics changed since it was exported; {_REBUILD}")
            raise PretrainedMismatch(
                f"pretrained policy {self.name!r} (trained on {self.env_id}, config "
                f"{self.config!r}) does not match this env: " + "; ".join(diffs)
                + f". {hint[0].upper()}{hint[1:]}")


#: the files of a policy folder that a load reads: each must be listed in meta.json
_LOADED_FILES = ("model.zip", "vecnormalize.pkl", "run.json")


def verify_files(folder: str | os.PathLike) -> dict[str, Any]:
    """Check a shipped policy folder against the sha256 values of its ``meta.json``
    (``files``) before anything in it is loaded; returns the metadata. Every file a load
    reads (:data:`_LOADED_FILES`, when present) must be listed and match: raises
    :class:`hsv_gym_agents.safe_load.UnsafePolicyFile` naming the file otherwise."""
    d = Path(folder)
    try:
        meta = json.loads((d / "meta.json").read_text())
        listed = dict(meta["files"])
    except (OSError, ValueError, KeyError, TypeError) as err:
        raise UnsafePolicyFile(f"{d / 'meta.json'}: no readable file list "
                               f"({type(err).__name__}: {err})") from None
    for fname in _LOADED_FILES:
        f = d / fname
        if not f.exists():
            continue
        if fname not in listed:
            raise UnsafePolicyFile(f"{f} is not listed in {d / 'meta.json'}: refused")
        got = _sha256(f)
        if got != listed[fname]:
            raise UnsafePolicyFile(f"{f} differs from its sha256 in meta.json ({got[:12]}... "
                                   f"vs {str(listed[fname])[:12]}...): the folder was "
                                   "modified after export; refused")
    if "model.zip" not in listed or not (d / "model.zip").is_file():
        raise UnsafePolicyFile(f"{d}: meta.json lists no model.zip present in the folder")
    return meta


def load_pretrained(name: str, root: str | os.PathLike | None = None,
                    label: str | None = None, *, trust_pickle: bool = False):
    """The shipped policy ``name`` as an :class:`SB3Policy`
    (named ``label``, default ``pretrained:<folder>``) that refuses (``check_env`` / its
    first ``reset(env)``) an env of other physics. Its files are checked against the
    sha256 values of its ``meta.json`` first (:func:`verify_files`)."""
    d = pretrained_dir(name, root)
    meta = verify_files(d)
    pol = load_policy(d, name=label or f"pretrained:{d.name}", trust_pickle=trust_pickle)
    pol.requires = PretrainedSpec.from_meta(meta)
    return pol


def _sha256(p: Path) -> str:
    return hashlib.sha256(p.read_bytes()).hexdigest()


# ---------------------------------------------------------------------------- SB3 policies
class SB3Policy:
    """A trained SB3 model plus its frozen VecNormalize observation statistics
    (``training=False``, ``norm_reward=False``) behind the controller interface.

    The policy keeps what the training VecEnv stack kept between steps, so that the
    harness (which passes only ``episode_start``) plays it exactly as it was trained:
    ``n_stack`` > 1 — the last ``n_stack`` normalised observations, zero-filled at an
    episode start (SB3's ``VecFrameStack``, the RL Zoo key ``frame_stack``); a recurrent
    model (RecurrentPPO) — its LSTM state, used whenever ``predict`` is called with
    ``state=None`` and cleared at an episode start. Both are per-controller memory of a
    single env (or of a fixed batch), reset by :meth:`reset` and by ``episode_start``.
    """

    def __init__(self, model, vecnormalize=None, name: str = "policy",
                 action_transform=None, n_stack: int = 1) -> None:
        self.model = model
        self.action_transform = action_transform
        self.vecnormalize = vecnormalize
        self.name = name
        self.n_stack = int(n_stack)
        if self.n_stack < 1:
            raise ValueError(f"n_stack = {n_stack} must be >= 1")
        self._stack: np.ndarray | None = None
        self._state: Any = None
        #: what the env must be (a shipped policy's physics, :mod:`hsv_gym_agents.pretrained`)
        self.requires: Any = None
        self._checked: set[int] = set()
        if vecnormalize is not None:
            vecnormalize.training = False
            vecnormalize.norm_reward = False

    @property
    def recurrent(self) -> bool:
        return hasattr(self.model.policy, "lstm_actor")

    def check_env(self, env) -> None:
        """Refuse an env this policy must not be played on (a shipped policy on other
        physics: :class:`~hsv_gym_agents.pretrained.PretrainedMismatch`); the evaluation
        harness calls it before any episode."""
        if self.requires is not None and id(env.unwrapped) not in self._checked:
            self.requires.check_env(env)
            self._checked.add(id(env.unwrapped))

    def reset(self, env=None) -> None:
        """Clear the frame stack and the recurrent state; bind a residual transform."""
        self._stack = None
        self._state = None
        if env is not None:
            self.check_env(env)
            if hasattr(self.action_transform, "bind"):
                self.action_transform.bind(env)

    def _stacked(self, batch: np.ndarray, start: np.ndarray) -> np.ndarray:
        if self.n_stack == 1:
            return batch
        n, d = batch.shape
        if self._stack is None or self._stack.shape[0] != n:
            self._stack = np.zeros((n, d * self.n_stack), dtype=batch.dtype)
            start = np.ones(n, dtype=bool)
        self._stack = np.roll(self._stack, -d, axis=1)
        self._stack[start] = 0.0
        self._stack[:, -d:] = batch
        return self._stack.copy()

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        obs = np.asarray(observation, dtype=np.float32)
        single = obs.ndim == 1
        batch = obs[None] if single else obs
        start = (np.zeros(batch.shape[0], dtype=bool) if episode_start is None
                 else np.broadcast_to(np.asarray(episode_start, dtype=bool).ravel(),
                                      (batch.shape[0],)).copy())
        if self.vecnormalize is not None:
            batch = self.vecnormalize.normalize_obs(batch)
        batch = self._stacked(batch, start)
        own_state = state is None and self.recurrent
        act, new_state = self.model.predict(batch, state=self._state if own_state else state,
                                            episode_start=start, deterministic=deterministic)
        if own_state:
            self._state, new_state = new_state, None
        if self.action_transform is not None:  # residual policies: act on the raw obs
            act = self.action_transform(obs[None] if single else obs, act)
        return (act[0] if single else act), new_state

    def describe(self) -> dict[str, Any]:
        return {"name": self.name, "algo": type(self.model).__name__,
                "frame_stack": self.n_stack}


def _model_class(p: Path, run: Mapping[str, Any] | None):
    """The SB3 class to load ``p`` with: run.json's ``algo``, else tried in turn."""
    from .train import ALGOS, _algo_class

    if run and run.get("algo") in ALGOS:
        return [_algo_class(run["algo"])]
    out = []
    for a in ALGOS:
        try:
            out.append(_algo_class(a))
        except ImportError:  # sb3-contrib absent: only its algorithms are skipped
            continue
    return out


def load_policy(path: str | os.PathLike, name: str | None = None, *,
                trust_pickle: bool = False) -> SB3Policy:
    """Load ``model.zip`` (PPO, SAC, RecurrentPPO or TQC: run.json's ``algo``, else
    read from the archive) and, if present, ``vecnormalize.pkl`` beside it (frozen).
    ``path`` may be the run directory; ``pretrained:<name>`` loads a policy shipped with
    the package (:func:`load_pretrained`: it refuses an env of
    other physics). Nothing in the files is run: both load through
    :mod:`hsv_gym_agents.safe_load` (``trust_pickle``: SB3's and pickle's own loaders),
    and a folder with a ``meta.json`` listing file hashes (a shipped policy) is checked
    against them first."""
    if str(path).startswith("pretrained:"):
        return load_pretrained(str(path), label=name, trust_pickle=trust_pickle)
    p = Path(path)
    if p.is_dir():
        p = p / "model.zip"
    if not p.is_file():
        raise FileNotFoundError(f"model file {p} not found (expected a model.zip from "
                                "`hsv-gym train`)")
    if (p.parent / "meta.json").is_file():
        verify_files(p.parent)
    run = None
    for cand in (p.parent / "run.json", p.parent.parent / "run.json"):
        if cand.is_file():
            run = json.loads(cand.read_text())
            break
    model = None
    errors: list[str] = []
    unsafe: list[str] = []
    for cls in _model_class(p, run):
        try:
            model = load_sb3_model(p, cls, trust_pickle=trust_pickle)
            break
        except UnsafePolicyFile as err:
            unsafe.append(f"{cls.__name__}: {err}")
        except (ValueError, KeyError, TypeError, AssertionError) as err:
            errors.append(f"{cls.__name__}: {err}")
    if model is None:
        if unsafe and not errors:  # refused by the safe loader for every class tried
            raise UnsafePolicyFile("; ".join(unsafe))
        raise ValueError(f"{p} could not be loaded as an SB3 model: "
                         f"{'; '.join(unsafe + errors)}")
    vn = None
    vpath = p.parent / "vecnormalize.pkl"
    if p.name != "model.zip":  # checkpoints: <prefix>_<n>_steps.zip + vecnormalize_<n>...
        stem = p.stem.replace("_steps", "")
        prefix, _, n = stem.rpartition("_")
        cand = p.parent / f"{prefix}_vecnormalize_{n}_steps.pkl"
        vpath = cand if cand.is_file() else p.parent.parent / "vecnormalize.pkl"
    if vpath.is_file():
        vn = load_vecnormalize(vpath, trust_pickle=trust_pickle)
    tf = None
    if run is not None and run.get("action_mode") == "residual":
        from .train import ResidualAction

        tf = _LazyResidual(float(run.get("residual_scale") or 1.0), run.get("ref_index"),
                           ResidualAction)
    n_stack = int((run or {}).get("frame_stack") or 1)
    return SB3Policy(model, vn, name or f"{type(model).__name__.lower()}", tf, n_stack)


class _LazyResidual:
    """Residual action transform whose reference index is taken from the env at the
    first ``reset(env)`` when run.json does not record it."""

    def __init__(self, scale, ref_index, cls):
        self.scale, self.ref_index, self.cls = scale, ref_index, cls
        self._tf = None if ref_index is None else cls(ref_index, scale)

    def bind(self, env) -> None:
        if self._tf is None:
            self._tf = self.cls.for_env(env.unwrapped.observation_structure, self.scale)

    def __call__(self, obs, act):
        if self._tf is None:
            raise RuntimeError("residual policy: call reset(env) before predict")
        return self._tf(obs, act)
