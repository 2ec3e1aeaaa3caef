"""Native batched vector env ≡ N single envs (Gymnasium SyncVectorEnv), bitwise."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

from hsv_gym.dynamics.simulation import SimulationError
from hsv_gym.envs import ENV_IDS
from hsv_gym.envs.vector import PitchVectorEnv

KW = dict(config="test", preheat_s=20.0, episode_duration_s=0.3, max_episode_steps=30,
          flight_sampling="uniform", reference="random_steps", obs_noise_std=0.01,
          disturbance="random_pulse")
N = 3


@pytest.fixture(scope="module", params=ENV_IDS)
def env_id(request):
    return request.param


def make_pair(env_id, **kw):
    kw = {**KW, **kw}
    native = gym.make_vec(env_id, num_envs=N, vectorization_mode="vector_entry_point", **kw)
    sync = gym.make_vec(env_id, num_envs=N, vectorization_mode="sync", **kw)
    return native, sync


def assert_same(a, b):
    for x, y in zip(a[:-1], b[:-1]):
        np.testing.assert_array_equal(x, y)
    ia, ib = a[-1], b[-1]
    assert set(ia) >= {k for k in ib}, set(ib) - set(ia)
    for k in ib:
        if ib[k].dtype == object:
            assert list(ia[k]) == list(ib[k]), k
        else:
            np.testing.assert_array_equal(ia[k], ib[k], err_msg=k)


def test_make_vec_uses_native_env(env_id):
    venv = gym.make_vec(env_id, num_envs=N, **KW)
    assert isinstance(venv.unwrapped, PitchVectorEnv)
    assert venv.metadata["autoreset_mode"] is AutoresetMode.NEXT_STEP
    assert venv.simulation.n == N
    assert venv.observation_space.shape == (N,) + venv.single_observation_space.shape
    assert venv.action_space.shape == (N, 1)
    assert venv.max_episode_steps == 30
    obs, info = venv.reset(seed=0)
    assert venv.observation_space.contains(obs)
    assert info["moment_y_nm"].shape == (N,) and info["_moment_y_nm"].all()


def test_native_equals_single_envs_with_autoreset(env_id):
    native, sync = make_pair(env_id)
    assert_same(native.reset(seed=11), sync.reset(seed=11))
    rng = np.random.default_rng(0)
    ended = 0
    for _ in range(100):  # 30-step episodes: three autoresets per member
        a = rng.uniform(-1, 1, (N, 1)).astype(np.float32)
        rn, rs = native.step(a), sync.step(a)
        assert_same(rn, rs)
        ended += int(np.sum(rn[2] | rn[3]))
    assert ended >= N * 3


def test_reset_seed_list_and_mask(env_id):
    native, sync = make_pair(env_id)
    seeds = [5, 9, 2]
    assert_same(native.reset(seed=seeds), sync.reset(seed=seeds))
    o_all, _ = native.reset(seed=[1, 2, 3])
    o_mask, _ = native.reset(seed=[1, 7, 3], options={"reset_mask": [False, True, False]})
    np.testing.assert_array_equal(o_all[[0, 2]], o_mask[[0, 2]])
    assert not np.array_equal(o_all[1], o_mask[1])


def test_batched_failure_falls_back_member_by_member(monkeypatch):
    """A SimulationError in the batched step is retried per member: members that do not
    diverge carry on with exactly the numbers of an undisturbed run."""
    ref, _ = make_pair("hsv_gym/CoupledPitch-v3")
    venv, _ = make_pair("hsv_gym/CoupledPitch-v3")
    ref.reset(seed=0)
    venv.reset(seed=0)
    sim = venv.unwrapped.simulation
    real, calls = sim.step, {"n": 0}

    def failing(cmd):
        calls["n"] += 1
        if calls["n"] == 3:
            raise SimulationError("injected")
        real(cmd)

    monkeypatch.setattr(sim, "step", failing)
    a = np.full((N, 1), 0.5, np.float32)
    out, expect = venv.step(a), ref.step(a)
    assert_same(out, expect)
    assert not out[2].any()


def test_bad_vector_kwargs():
    with pytest.raises(TypeError, match=r"unknown env kwarg\(s\) \['speed'\]"):
        gym.make_vec("hsv_gym/SurfacePitch-v3", num_envs=2, speed=3, **KW)
    with pytest.raises(ValueError, match="num_envs = 0"):
        gym.make_vec("hsv_gym/SurfacePitch-v3", num_envs=0, **KW)


def test_thread_count_does_not_change_a_rollout(env_id):
    """num_threads=1 and the default split of the batch give the same rollout bitwise."""
    numba = pytest.importorskip("numba")
    kw = {k: v for k, v in KW.items() if k != "max_episode_steps"}
    outs = []
    for threads in (1, int(numba.config.NUMBA_NUM_THREADS)):
        v = gym.make_vec(env_id, num_envs=5, vectorization_mode="vector_entry_point",
                         num_threads=threads, **kw)
        rng = np.random.default_rng(3)
        obs, _ = v.reset(seed=11)
        rows = [obs]
        for _ in range(40):
            obs, r, te, tr, _ = v.step(rng.uniform(-1, 1, (5, 1)))
            rows += [obs, r, te, tr]
        outs.append(rows)
        v.close()
    for a, b in zip(*outs):
        np.testing.assert_array_equal(a, b)


def test_num_threads_is_validated():
    with pytest.raises(ValueError, match=r"num_threads = 0 must be an integer in \[1, "):
        gym.make_vec(ENV_IDS[0], num_envs=2, vectorization_mode="vector_entry_point",
                     num_threads=0, config="test")
