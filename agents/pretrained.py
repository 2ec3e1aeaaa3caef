"""Policies shipped with the package: ``hsv-gym evaluate --model pretrained:<name>``.

A shipped policy is a folder ``agents/pretrained/<family>-<learner>/`` (package data,
installed with ``hsv_gym_agents``) holding the SB3 ``model.zip``, the frozen VecNormalize
statistics ``vecnormalize.pkl``, the training run's ``run.json`` (algorithm, residual
action mode, frame stack) and ``meta.json``: the env id, the physics it was trained on
(configuration name and hash, identity of the ROM operators), the benchmark it came
from and the held-out numbers it reproduces (its own per-scenario returns and its
learner's IQM over seeds). ``hsv-gym benchmark export-best`` writes them (one per env
family; at most :data:`MAX_BYTES` each).

``pretrained:<name>`` accepts the folder name (``coupled-ppo``) or the family alone
(``coupled``, ``surface``). Loading checks the policy against the env it is played on
(:meth:`PretrainedSpec.check_env`, also run by the evaluation harness before any
episode): another env family, configuration hash or ROM operator identity is refused
with :class:`PretrainedMismatch` naming each difference — a policy trained on other
physics would be evaluated on a model it never saw.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import time
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

__all__ = ["PRETRAINED_DIR", "MAX_BYTES", "PretrainedMismatch", "PretrainedSpec",
           "available", "pretrained_dir", "load_pretrained", "export_best"]

PRETRAINED_DIR = Path(__file__).resolve().parent / "pretrained"
#: size limit of one shipped policy (all its files)
MAX_BYTES = 1_048_576
_FILES = ("model.zip", "vecnormalize.pkl", "run.json")
#: benchmark presets whose runs are final (not provisional) at their own budgets
FINAL_PRESETS = ("full", "full_v2")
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
    (:func:`hsv_gym.envs.env_state.rom_fingerprint`; absent in exports before it existed)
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
        from hsv_gym.config import config_hash
        from hsv_gym.envs.env_state import (
            FINGERPRINT_TOL,
            fingerprint_distance,
            rom_fingerprint,
            rom_identity,
        )

        u = env.unwrapped
        fam = "surface" if u.settings.fuselage == "rigid" else "coupled"
        diffs = []
        if fam != self.family:
            diffs.append(f"env family {self.family} (policy) vs {fam} (this env)")
        h = config_hash(u.settings.cfg)
        if h != self.config_hash:
            diffs.append(f"config hash {self.config_hash} ({self.config!r}, policy) vs {h} "
                         f"({getattr(u.settings.cfg, 'name', '?')!r}, this env)")
        rid = rom_identity(u._core)
        if self.rom_fingerprint is not None:
            dist = fingerprint_distance(self.rom_fingerprint, rom_fingerprint(u._core))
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
    from .safe_load import UnsafePolicyFile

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
    """The shipped policy ``name`` as an :class:`~hsv_gym_agents.evaluate.SB3Policy`
    (named ``label``, default ``pretrained:<folder>``) that refuses (``check_env`` / its
    first ``reset(env)``) an env of other physics. Its files are checked against the
    sha256 values of its ``meta.json`` first (:func:`verify_files`)."""
    from .evaluate import load_policy

    d = pretrained_dir(name, root)
    meta = verify_files(d)
    pol = load_policy(d, name=label or f"pretrained:{d.name}", trust_pickle=trust_pickle)
    pol.requires = PretrainedSpec.from_meta(meta)
    return pol


# ---------------------------------------------------------------------------- export
def _sha256(p: Path) -> str:
    return hashlib.sha256(p.read_bytes()).hexdigest()



def _provisional(preset: Mapping, learner: str) -> bool:
    """Whether ``learner``'s run in a benchmark's preset is short of the final one:
    another preset than the final ones (:data:`FINAL_PRESETS`), or one of them with that
    learner's budget or the seeds overridden (``--timesteps``, ``--seeds``)."""
    from hsv_gym_agents.benchmark import get_preset

    name = preset.get("name")
    if name not in FINAL_PRESETS:
        return True
    full = get_preset(str(name))
    return (dict(preset.get("timesteps", {})).get(learner) != full.timesteps.get(learner)
            or int(preset.get("seeds", 0)) < full.seeds)


def export_best(out: str | os.PathLike, dest: str | os.PathLike | None = None, *,
                pick: str = "representative") -> list[Path]:
    """Copy, per env of the benchmark in ``out``, the best learned controller's policy
    (by IQM return) into ``dest`` (default: the package's ``pretrained/``) as
    ``<family>-<learner>/``, replacing an earlier export of that family.

    ``pick="representative"``: the seed whose mean held-out return is closest to the
    mean over the seeds (what a user should expect from the learner); ``"best"``: the
    seed with the highest mean return. Refuses a policy above :data:`MAX_BYTES`."""
    from .scenarios import env_family

    if pick not in ("representative", "best"):
        raise ValueError(f"pick = {pick!r}; allowed: representative, best")
    src = Path(out)
    bj = src / "benchmark.json"
    if not bj.is_file():
        raise FileNotFoundError(f"{bj} not found: run `hsv-gym benchmark --out {src}` first")
    doc = json.loads(bj.read_text())
    base = Path(dest) if dest is not None else PRETRAINED_DIR
    written = []
    for env_id, e in doc["envs"].items():
        best = e.get("targets", {}).get("best_learned")
        if not best:
            continue
        c = e["controllers"][best]
        rets = c["seed_mean_return"]
        if pick == "best":
            k = max(range(len(rets)), key=lambda i: rets[i])
        else:
            k = min(range(len(rets)), key=lambda i: abs(rets[i] - c["mean_return"]["point"]))
        trial = json.loads((src / "trials" / c["trial_ids"][k] / "trial.json").read_text())
        model = src / "trials" / c["trial_ids"][k] / trial.get("model_dir", "model")
        files = [model / f for f in _FILES if (model / f).is_file()]
        size = sum(f.stat().st_size for f in files)
        if size > MAX_BYTES:
            raise ValueError(f"{env_id}: the policy of {c['trial_ids'][k]} is {size:,} bytes "
                             f"> {MAX_BYTES:,}: not shipped")
        family = env_family(env_id)
        name = f"{family}-{best}"
        if base.is_dir():
            for old, m in available(base).items():
                if m.get("family") == family:
                    shutil.rmtree(base / old)
        target = base / name
        target.mkdir(parents=True, exist_ok=True)
        for f in files:
            shutil.copy2(f, target / f.name)
        phys = e["physics"]
        meta = {"name": name, "family": family, "env_id": env_id, "learner": best,
                "algo": trial["spec"]["algo"], "seed": trial["spec"]["seed"],
                "training_signal": c.get("training_signal", "reward"),
                "training_distribution": trial["spec"].get("training", "train_v1"),
                "timesteps": trial["train"]["timesteps"], "config": phys["config"],
                "config_hash": phys["config_hash"], "rom_id": phys["rom_id"],
                "rom_fingerprint": phys.get("rom_fingerprint"),
                "scenario_set": trial["spec"]["scenario_set"],
                "eval_limit": trial["spec"]["eval_limit"],
                "preheat_s": trial["spec"]["preheat_s"],
                "env_kwargs": trial["spec"]["env_kwargs"],
                "provisional": _provisional(doc["meta"]["preset"], best),
                "benchmark": {"preset": doc["meta"]["preset"]["name"],
                              "command": doc["meta"].get("command"), "pick": pick,
                              "learner_iqm_score": c["iqm_score"],
                              "learner_iqm_return": c["iqm_return"],
                              "seed_mean_return": c["seed_mean_return"][k],
                              "seed_mean_score": c["seed_mean_score"][k],
                              "heldout_return": {s: ep["return"]
                                                 for s, ep in trial["heldout"].items()}},
                "files": {f.name: _sha256(f) for f in files}, "size_bytes": size,
                "exported": time.strftime("%Y-%m-%dT%H:%M:%S%z")}
        (target / "meta.json").write_text(json.dumps(meta, indent=1))
        written.append(target)
    if not written:
        raise ValueError(f"{bj} has no learned controller to export")
    return written
