"""Autoreset modes of the native vector env ≡ Gymnasium's SyncVectorEnv over the single
env, bitwise, for rollouts with episode ends (terminations and truncations); the SB3
adapter ≡ SB3's DummyVecEnv over single envs."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

from hsv_gym.envs import ENV_IDS

#: 8-step episodes (the env's own truncation: no TimeLimit wrapper, whose info keys
#: rl_zoo3's import patches globally), bang-bang at the full actuator range against a
#: low moment limit (structural-limit terminations), every randomness on
KW = dict(config="test", preheat_s=20.0, episode_duration_s=0.08,
          flight_sampling="uniform", obs_noise_std=0.01, disturbance="random_pulse",
          reference={"type": "random_steps", "hold_min_s": 0.02, "hold_max_s": 0.05},
          delta_limit_deg=10.0, moment_limit_nm=5.0e5)
N = 3


def make_pair(env_id, mode, **kw):
    kw = {**KW, **kw}
    native = gym.make_vec(env_id, num_envs=N, vectorization_mode="vector_entry_point",
                          autoreset_mode=mode, **kw)
    sync = gym.make_vec(env_id, num_envs=N, vectorization_mode="sync",
                        vector_kwargs={"autoreset_mode": mode}, **kw)
    return native, sync


def assert_same(a, b, where=""):
    """Bitwise equality of nested step outputs; ``a`` (native) may hold extra info keys
    where ``b`` (sync) has none (its info masks are per-key, ours shared)."""
    if isinstance(b, dict):
        assert set(a) >= set(b), f"{where}: missing {sorted(set(b) - set(a))}"
        for k in b:
            assert_same(a[k], b[k], f"{where}/{k}")
    elif isinstance(b, tuple):
        assert len(a) == len(b)
        for j, (x, y) in enumerate(zip(a, b)):
            assert_same(x, y, f"{where}[{j}]")
    elif isinstance(b, np.ndarray) and b.dtype == object:
        assert isinstance(a, np.ndarray) and a.dtype == object and a.shape == b.shape, where
        for j, (x, y) in enumerate(zip(a, b)):
            assert_same(x, y, f"{where}[{j}]")
    elif isinstance(b, np.ndarray):
        assert isinstance(a, np.ndarray), where
        assert a.dtype == b.dtype and a.shape == b.shape, (where, a.dtype, b.dtype)
        assert a.tobytes() == b.tobytes(), f"{where}: {a} vs {b}"
    else:
        assert type(a) is type(b) and a == b, f"{where}: {a!r} vs {b!r}"


@pytest.mark.parametrize("mode", [AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP])
@pytest.mark.parametrize("env_id", ENV_IDS)
def test_autoreset_mode_matches_sync_vector_env(env_id, mode):
    native, sync = make_pair(env_id, mode)
    assert native.metadata["autoreset_mode"] is mode
    assert native.metadata["autoreset_mode"] is sync.metadata["autoreset_mode"]
    assert_same(native.reset(seed=5), sync.reset(seed=5))
    rng = np.random.default_rng(2)
    terms = truncs = finals = 0
    for _ in range(40):
        a = rng.choice([-1.0, 1.0], (N, 1)).astype(np.float32)
        out, expect = native.step(a), sync.step(a)
        assert_same(out, expect)
        terms += int(out[2].sum())
        truncs += int(out[3].sum())
        info = out[4]
        if mode is AutoresetMode.SAME_STEP:
            done = out[2] | out[3]
            assert ("final_obs" in info) == bool(done.any())
            if done.any():
                finals += 1
                np.testing.assert_array_equal(info["_final_obs"], done)
                # the returned info is the new episode's, final_info the ended one's
                assert (info["time_s"][done] == 0.0).all()
                assert (info["final_info"]["time_s"][done] > 0.0).all()
                assert (info["final_info"]["time_s"][~done] == 0.0).all()
                assert set(info["final_info"]["termination_reason"][out[2]]) \
                    <= {"structural_limit", "actuator_limit", "thermal_limit",
                        "numerical_divergence"}
        else:
            assert "final_obs" not in info
    assert terms >= 1 and truncs >= 1, (terms, truncs)
    assert finals >= 1 or mode is AutoresetMode.NEXT_STEP


@pytest.mark.parametrize("mode", [AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP])
def test_step_limit_truncates_like_time_limit(mode):
    """``max_episode_steps`` shorter than the episode: truncation as Gymnasium's TimeLimit
    (also on a step that terminates). Info is not compared: importing rl_zoo3 patches
    TimeLimit to add its own info key."""
    # Gymnasium's own TimeLimit (rl_zoo3's import replaces gymnasium's with a subclass
    # that does not truncate a terminating step)
    time_limit = next(c for c in gym.wrappers.TimeLimit.__mro__
                      if c.__module__.startswith("gymnasium.") and c.__name__ == "TimeLimit")
    kw = {**KW, "episode_duration_s": 0.12}
    native = gym.make_vec(ENV_IDS[0], num_envs=N, vectorization_mode="vector_entry_point",
                          autoreset_mode=mode, max_episode_steps=5, **kw)
    sync = gym.vector.SyncVectorEnv(
        [lambda: time_limit(gym.make(ENV_IDS[0], **kw), 5) for _ in range(N)],
        autoreset_mode=mode)
    native.reset(seed=5)
    sync.reset(seed=5)
    rng = np.random.default_rng(2)
    truncs = both = 0
    for _ in range(40):
        a = rng.choice([-1.0, 1.0], (N, 1)).astype(np.float32)
        out, expect = native.step(a), sync.step(a)
        for x, y in zip(out[:4], expect[:4]):
            assert x.tobytes() == y.tobytes()
        truncs += int(out[3].sum())
        both += int((out[2] & out[3]).sum())
    assert native.unwrapped.max_episode_steps == 5
    assert truncs >= N and both >= 1  # the case where the two used to disagree


def test_disabled_mode_requires_explicit_resets():
    venv = gym.make_vec(ENV_IDS[0], num_envs=2, vectorization_mode="vector_entry_point",
                        autoreset_mode="Disabled", **KW)
    assert venv.metadata["autoreset_mode"] is AutoresetMode.DISABLED
    venv.reset(seed=0)
    a = np.zeros((2, 1), np.float32)
    for _ in range(8):  # 8-step episodes
        *_, te, tr, info = venv.step(a)
    assert (te | tr).all() and "final_obs" not in info
    with pytest.raises(ValueError, match=r"members \[0, 1\] ended and were not reset"):
        venv.step(a)
    obs, _ = venv.reset(options={"reset_mask": np.array([True, False])})
    with pytest.raises(ValueError, match=r"members \[1\] ended"):
        venv.step(a)
    venv.reset(options={"reset_mask": np.array([False, True])})
    venv.step(a)


def test_bad_autoreset_mode():
    with pytest.raises(ValueError, match=r"autoreset_mode = 'later'; allowed: \['NextStep', "
                                         r"'SameStep', 'Disabled'\]"):
        gym.make_vec(ENV_IDS[0], num_envs=2, vectorization_mode="vector_entry_point",
                     autoreset_mode="later", **KW)


def test_sb3_adapter_equals_dummy_vec_env_over_single_envs():
    """The thin SB3 adapter over the SAME_STEP native env gives SB3's DummyVecEnv over
    single envs (each with the same per-episode scenario sampler) bitwise: observations,
    rewards, dones, terminal observations, TimeLimit.truncated, termination reasons."""
    pytest.importorskip("stable_baselines3")
    from stable_baselines3.common.vec_env import DummyVecEnv

    from hsv_gym_agents.train import Sb3VectorAdapter, ScenarioSampleWrapper

    kw = dict(KW)

    def sampler(rng):  # a per-episode scenario: flight and reference from the sampler
        return {"flight": {"mach": float(rng.uniform(6.0, 7.0)), "altitude_km": 30.0,
                           "alpha_deg": float(rng.uniform(0.0, 2.0))},
                "reference": {"type": "step", "amplitude_deg": float(rng.uniform(-3, 3)),
                              "t_step_s": 0.03}}

    seed = 4
    native = gym.make_vec(ENV_IDS[0], num_envs=N, vectorization_mode="vector_entry_point",
                          autoreset_mode=AutoresetMode.SAME_STEP, **kw)
    ours = Sb3VectorAdapter(native, lambda i, rng: sampler(rng), seed=seed)
    ref = DummyVecEnv([
        (lambda: ScenarioSampleWrapper(gym.make(ENV_IDS[0], **kw), sampler))
        for _ in range(N)])
    ref.seed(seed)
    np.testing.assert_array_equal(ours.reset(), ref.reset())
    rng = np.random.default_rng(0)
    ended = 0
    for _ in range(30):
        a = rng.choice([-1.0, 0.5, 1.0], (N, 1)).astype(np.float32)
        o1, r1, d1, i1 = ours.step(a)
        o2, r2, d2, i2 = ref.step(a)
        assert o1.tobytes() == o2.tobytes() and r1.tobytes() == r2.tobytes()
        np.testing.assert_array_equal(d1, d2)
        for i in np.flatnonzero(d2):
            ended += 1
            assert i1[i]["terminal_observation"].tobytes() \
                == i2[i]["terminal_observation"].tobytes()
            assert i1[i]["TimeLimit.truncated"] == i2[i]["TimeLimit.truncated"]
            assert i1[i]["termination_reason"] == i2[i]["termination_reason"]
    assert ended >= N * 2


def test_sb3_adapter_refuses_next_step_env():
    pytest.importorskip("stable_baselines3")
    from hsv_gym_agents.train import Sb3VectorAdapter

    venv = gym.make_vec(ENV_IDS[0], num_envs=2, vectorization_mode="vector_entry_point",
                        **KW)
    with pytest.raises(ValueError, match="needs a vector env with autoreset_mode=SAME_STEP"):
        Sb3VectorAdapter(venv)
