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

The loading half (:func:`load_pretrained`, :class:`PretrainedSpec`, :func:`verify_files`,
...) lives in :mod:`hsv_gym_agents.policy_io`, below the evaluation harness, and is
re-exported here; this module adds the export from a benchmark (:func:`export_best`),
which reads the benchmark presets.
"""

from __future__ import annotations

import json
import os
import shutil
import time
from collections.abc import Mapping
from pathlib import Path

from hsv_gym.envs.variants import variant

from .benchmark import get_preset
from .policy_io import (
    MAX_BYTES,
    PRETRAINED_DIR,
    PretrainedMismatch,
    PretrainedSpec,
    _sha256,
    available,
    load_pretrained,
    pretrained_dir,
    verify_files,
)

__all__ = ["PRETRAINED_DIR", "MAX_BYTES", "PretrainedMismatch", "PretrainedSpec",
           "available", "pretrained_dir", "load_pretrained", "verify_files", "export_best"]

_FILES = ("model.zip", "vecnormalize.pkl", "run.json")
#: benchmark presets whose runs are final (not provisional) at their own budgets
FINAL_PRESETS = ("full", "full_v2")


# ---------------------------------------------------------------------------- export
def _provisional(preset: Mapping, learner: str) -> bool:
    """Whether ``learner``'s run in a benchmark's preset is short of the final one:
    another preset than the final ones (:data:`FINAL_PRESETS`), or one of them with that
    learner's budget or the seeds overridden (``--timesteps``, ``--seeds``)."""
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
        family = variant(env_id).family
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
