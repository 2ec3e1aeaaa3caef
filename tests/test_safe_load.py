"""No code runs from a policy file a user is handed.

Each input kind of ``hsv-gym evaluate --model`` gets a file that writes a marker when it
is unpickled: an SB3 zip with a pickled ``data`` entry, a ``vecnormalize.pkl``, an RLlib
checkpoint and a tampered shipped policy. The safe loaders must leave no marker; the
trusted loaders (``trust_pickle``) do write it, which proves each payload is live. The
safe loaders must also play every algorithm exactly as SB3's own loader does.
"""

from __future__ import annotations

import base64
import json
import pickle
import shutil
import zipfile
from pathlib import Path

import numpy as np
import pytest

from hsv_gym_agents.pretrained import PRETRAINED_DIR
from hsv_gym_agents.safe_load import UnsafePolicyFile, load_sb3_model, load_vecnormalize

SHIPPED = sorted(p for p in PRETRAINED_DIR.iterdir() if (p / "meta.json").is_file())


class _Payload:
    """Unpickling it creates ``marker``."""

    def __init__(self, marker: Path) -> None:
        self.marker = str(marker)

    def __reduce__(self):
        return (Path.touch, (Path(self.marker),))


def _rewrite_zip(src: Path, dst: Path, edit) -> None:
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w") as zout:
        for item in zin.infolist():
            data = zin.read(item.filename)
            if item.filename == "data":
                doc = json.loads(data)
                edit(doc)
                data = json.dumps(doc).encode()
            zout.writestr(item, data)


def _obs(dim: int, n: int = 64) -> np.ndarray:
    return np.random.default_rng(0).uniform(-2, 2, (n, dim)).astype(np.float32)


@pytest.mark.parametrize("folder", SHIPPED, ids=[p.name for p in SHIPPED])
def test_safe_load_plays_the_shipped_policies_as_sb3_does(folder):
    """The safe path (no unpickling) and SB3's own loader give the same model: the same
    weights and bitwise the same deterministic actions, VecNormalize statistics included."""
    from stable_baselines3 import PPO

    safe = load_sb3_model(folder / "model.zip", PPO)
    trusted = load_sb3_model(folder / "model.zip", PPO, trust_pickle=True)
    assert safe.observation_space == trusted.observation_space
    assert safe.action_space == trusted.action_space
    sd_s, sd_t = safe.policy.state_dict(), trusted.policy.state_dict()
    assert sd_s.keys() == sd_t.keys()
    assert all(bool((sd_s[k] == sd_t[k]).all()) for k in sd_s)
    vs = load_vecnormalize(folder / "vecnormalize.pkl")
    vt = load_vecnormalize(folder / "vecnormalize.pkl", trust_pickle=True)
    obs = _obs(safe.observation_space.shape[0])
    np.testing.assert_array_equal(vs.obs_rms.mean, vt.obs_rms.mean)
    np.testing.assert_array_equal(vs.obs_rms.var, vt.obs_rms.var)
    a_s = safe.predict(vs.normalize_obs(obs), deterministic=True)[0]
    a_t = trusted.predict(vt.normalize_obs(obs), deterministic=True)[0]
    np.testing.assert_array_equal(a_s, a_t)


@pytest.mark.parametrize("algo", ["PPO", "SAC", "TQC", "RecurrentPPO"])
def test_safe_load_of_every_algorithm_equals_sb3s(algo, tmp_path):
    """Every algorithm ``hsv-gym train`` writes (run.json's ``algo``), trained a few steps
    on a Box env with a non-default activation (so the zip holds the training state too:
    last observations, episode buffers), loads through the safe path to the same actions
    as through SB3's loader."""
    import gymnasium as gym
    import torch

    from hsv_gym_agents.train import _algo_class

    cls = _algo_class(algo.lower() if algo != "RecurrentPPO" else "ppo_lstm")
    env = gym.make("Pendulum-v1")
    policy = "MlpLstmPolicy" if algo == "RecurrentPPO" else "MlpPolicy"
    kw = {"n_steps": 16, "batch_size": 16} if "PPO" in algo else {"learning_starts": 10}
    model = cls(policy, env, seed=0, device="cpu",
                policy_kwargs={"net_arch": [16], "activation_fn": torch.nn.ELU}, **kw)
    model.learn(32)
    model.save(tmp_path / "m.zip")
    safe = load_sb3_model(tmp_path / "m.zip", cls)
    trusted = load_sb3_model(tmp_path / "m.zip", cls, trust_pickle=True)
    obs = _obs(3, 16)
    a_s, _ = safe.predict(obs, deterministic=True)
    a_t, _ = trusted.predict(obs, deterministic=True)
    np.testing.assert_array_equal(a_s, a_t)
    assert type(safe.policy) is type(trusted.policy)


def test_pickled_entry_in_an_sb3_zip_never_runs(tmp_path):
    """A model.zip whose ``data`` carries a live payload, in a known entry
    (``policy_kwargs``: rebuilt from its readable fields, the payload ignored) and in an
    unknown one (refused, naming it)."""
    from stable_baselines3 import PPO

    src = SHIPPED[0] / "model.zip"
    marker = tmp_path / "marker"
    payload = base64.b64encode(pickle.dumps(_Payload(marker))).decode()

    def in_known(doc):
        doc["policy_kwargs"][":serialized:"] = payload

    def in_unknown(doc):
        doc["evil"] = {":type:": "<class 'object'>", ":serialized:": payload}

    known, unknown = tmp_path / "known.zip", tmp_path / "unknown.zip"
    _rewrite_zip(src, known, in_known)
    _rewrite_zip(src, unknown, in_unknown)
    model = load_sb3_model(known, PPO)
    assert not marker.exists() and model.policy is not None
    with pytest.raises(UnsafePolicyFile, match=r"entry 'evil' .* refused \(nothing in it "
                                                r"was run\).*--trust-pickle"):
        load_sb3_model(unknown, PPO)
    assert not marker.exists()
    with pytest.raises(TypeError):  # SB3's own loader runs it (policy_kwargs = its None)
        load_sb3_model(known, PPO, trust_pickle=True)
    assert marker.exists()


def test_pickled_vecnormalize_payload_never_runs(tmp_path):
    marker = tmp_path / "marker"
    bad = tmp_path / "vecnormalize.pkl"
    bad.write_bytes(pickle.dumps(_Payload(marker)))
    with pytest.raises(UnsafePolicyFile, match=r"refers to pathlib.*refused \(nothing in it "
                                                r"was run\)"):
        load_vecnormalize(bad)
    assert not marker.exists()
    import os

    os_call = tmp_path / "os.pkl"  # the classic: os.system through a REDUCE
    os_call.write_bytes(b"cos\nsystem\n(S'touch " + str(marker).encode() + b"'\ntR.")
    with pytest.raises(UnsafePolicyFile, match=r"refers to (os|posix)\.system"):
        load_vecnormalize(os_call)
    assert not marker.exists() and os.name == "posix"
    with pytest.raises(Exception):  # noqa: B017 - pickle's own loader runs the payload
        load_vecnormalize(bad, trust_pickle=True)
    assert marker.exists()


def test_rllib_checkpoint_is_refused_without_trust(tmp_path):
    """An RLlib checkpoint is a pickle: refused before any of its files is read."""
    from hsv_gym_agents.rllib import load_controller

    marker = tmp_path / "marker"
    ckpt = tmp_path / "checkpoint"
    ckpt.mkdir()
    (ckpt / "rllib_checkpoint.json").write_text("{}")
    (ckpt / "class_and_ctor_args.pkl").write_bytes(pickle.dumps(_Payload(marker)))
    with pytest.raises(UnsafePolicyFile, match=r"is an RLlib checkpoint, which is a pickle"
                                                r".*export_torch_policy.*--trust-pickle"):
        load_controller(ckpt)
    assert not marker.exists()


def test_tampered_shipped_policy_is_refused(tmp_path, capsys):
    """A shipped policy whose files no longer match its meta.json is refused before
    anything is loaded; with the hashes forged to match, the restricted unpickler still
    refuses the payload."""
    import hashlib

    from hsv_gym.cli import main
    from hsv_gym_agents.pretrained import load_pretrained

    marker = tmp_path / "marker"
    root = tmp_path / "pretrained"
    d = root / SHIPPED[0].name
    shutil.copytree(SHIPPED[0], d)
    (d / "vecnormalize.pkl").write_bytes(pickle.dumps(_Payload(marker)))
    with pytest.raises(UnsafePolicyFile, match=r"vecnormalize\.pkl differs from its sha256 "
                                                r"in meta\.json"):
        load_pretrained(d.name, root)
    rc = main(["evaluate", "--config", "test", "--model", str(d), "--out",
               str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert rc == 2 and "differs from its sha256" in err and err.count("\n") == 1, err
    meta = json.loads((d / "meta.json").read_text())
    meta["files"]["vecnormalize.pkl"] = hashlib.sha256(
        (d / "vecnormalize.pkl").read_bytes()).hexdigest()
    (d / "meta.json").write_text(json.dumps(meta))
    with pytest.raises(UnsafePolicyFile, match=r"refers to pathlib"):
        load_pretrained(d.name, root)
    assert not marker.exists() and not (tmp_path / "out" / "metrics.json").exists()
    (d / "extra").write_text("x")  # a file no load reads: not a refusal
    (d / "run.json").write_text("{}")  # one it reads, changed: refused
    with pytest.raises(UnsafePolicyFile, match=r"run\.json differs"):
        load_pretrained(d.name, root)
