"""The episode length is the env's own (no registered TimeLimit trap)."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import hsv_gym.envs  # noqa: F401
from hsv_gym.envs import ENV_IDS

#: 0.5 s at 2 ms per step = 250 steps: past the 200 steps the ids used to register
KW = dict(config="test", preheat_s=5.0, control_period=2, episode_duration_s=0.5)
STEPS = 250


def _wrappers(env) -> list[str]:
    names = []
    while isinstance(env, gym.Wrapper):
        names.append(type(env).__name__)
        env = env.env
    return names


def _episode_length(env) -> tuple[int, float]:
    env.reset(seed=0)
    n = 0
    while True:
        _, _, term, trunc, info = env.step(np.zeros(1, dtype=np.float32))
        n += 1
        if term or trunc:
            assert trunc and not term
            return n, info["time_s"]


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_episode_duration_kwarg_through_make(env_id, test_bundle):
    env = gym.make(env_id, **KW)
    assert "TimeLimit" not in _wrappers(env)
    assert env.spec.max_episode_steps == STEPS
    assert env.spec.kwargs["episode_duration_s"] == 0.5
    assert env.unwrapped.spec.max_episode_steps == STEPS
    n, t = _episode_length(env)
    assert n == STEPS and t == pytest.approx(0.5)
    # the spec rebuilds the same episode length
    env2 = gym.make(env.spec)
    assert env2.spec.max_episode_steps == STEPS
    assert _episode_length(env2)[0] == STEPS
    env.close()
    env2.close()


def test_registry_has_no_time_limit():
    for env_id in ENV_IDS:
        assert gym.spec(env_id).max_episode_steps is None


def test_explicit_max_episode_steps_still_shortens(test_bundle):
    env = gym.make(ENV_IDS[1], max_episode_steps=7, **KW)
    assert env.spec.max_episode_steps == 7
    assert _episode_length(env)[0] == 7
    env.close()


@pytest.mark.parametrize("mode", ["vector_entry_point", "sync"])
def test_episode_duration_kwarg_through_make_vec(mode, test_bundle):
    venv = gym.make_vec(ENV_IDS[1], num_envs=2, vectorization_mode=mode, **KW)
    if mode == "vector_entry_point":
        assert venv.spec.max_episode_steps == STEPS
        assert venv.max_episode_steps == STEPS
    venv.reset(seed=0)
    for k in range(1, STEPS + 1):
        _, _, term, trunc, info = venv.step(np.zeros((2, 1), dtype=np.float32))
        assert not term.any()
        assert trunc.all() == (k == STEPS), k
    venv.close()


def test_make_env_builds_the_env_once(monkeypatch, test_bundle):
    import hsv_gym_agents.train as train

    calls = []
    real = gym.make

    def counting_make(*a, **k):
        calls.append(a)
        return real(*a, **k)

    monkeypatch.setattr(train.gym, "make", counting_make)
    env = train.make_env(ENV_IDS[1], **KW)
    assert len(calls) == 1
    assert env.spec.max_episode_steps == STEPS
    env.close()


def test_vector_spec_limit_above_the_episode_reports_the_true_length(test_bundle):
    """Review regression: an explicit max_episode_steps above the env's own episode
    length cannot lengthen episodes, so the spec reports the length they really have."""
    from hsv_gym.envs.vector import SurfacePitchVectorEnv

    venv = SurfacePitchVectorEnv(num_envs=2, max_episode_steps=10_000, **KW)
    steps = venv.settings.episode_steps
    assert venv.max_episode_steps == steps
    assert venv.spec is None or venv.spec.max_episode_steps in (None, steps)
    venv.close()
