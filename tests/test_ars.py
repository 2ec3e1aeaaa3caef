"""ARS learner (hsv_gym_agents.ars): statistics, the scheduled linear policy, the search
on a problem with a known optimum, and a CI-sized training run on the test config."""

from __future__ import annotations

import json

import numpy as np
import pytest

from hsv_gym_agents.ars import (
    ArsSettings,
    RunningStat,
    ScheduledLinearPolicy,
    ars_search,
)

COUPLED = "hsv_gym/CoupledPitch-v3"
SURFACE = "hsv_gym/SurfacePitch-v3"


def test_running_stat_matches_numpy_for_any_batching():
    rng = np.random.default_rng(3)
    x = rng.normal(2.0, 3.0, size=(1000, 5)) * np.array([1, 10, 0.1, 1, 0])
    st = RunningStat(5)
    i = 0
    for size in (1, 7, 100, 392, 500):
        st.push(x[i:i + size])
        i += size
    assert st.n == 1000
    np.testing.assert_allclose(st.mean, x.mean(axis=0), rtol=1e-12, atol=1e-12)
    sd = x.std(axis=0, ddof=1)
    np.testing.assert_allclose(st.std[:4], sd[:4], rtol=1e-10)
    assert st.std[4] == 1.0  # an entry that never varied is not scaled


def _policy(order=2, d=6, seed=0):
    rng = np.random.default_rng(seed)
    sidx = [3, 5]
    n_c = 1 + 2 + (3 if order == 2 else 0)
    return ScheduledLinearPolicy(rng.normal(size=(n_c, d + 1)), rng.normal(size=d),
                                 rng.uniform(0.5, 2.0, size=d), sidx, order, ref_index=1,
                                 residual_scale=0.7, obs_clip=2.0)


@pytest.mark.parametrize("order", [1, 2])
def test_policy_action_is_the_documented_formula(order):
    pol = _policy(order)
    rng = np.random.default_rng(1)
    obs = rng.normal(size=(4, 6)) * 3
    got = pol.act(obs)
    for n in range(4):
        z = np.clip((obs[n] - pol.mean) / pol.std, -2.0, 2.0)
        za = np.append(z, 1.0)
        s1, s2 = z[3], z[5]
        c = [1.0, s1, s2] + ([s1 * s1, s1 * s2, s2 * s2] if order == 2 else [])
        y = sum(c[a] * pol.theta[a] @ za for a in range(len(c)))
        assert got[n] == pytest.approx(float(np.clip(obs[n, 1] + 0.7 * y, -1, 1)), abs=1e-12)
    # one parameter set per row: the candidates of an ARS iteration
    th = np.stack([pol.theta, 2 * pol.theta, pol.theta, 0 * pol.theta])
    rows = pol.act(obs, th)
    assert rows[0] == got[0] and rows[2] == got[2]
    assert rows[3] == pytest.approx(float(np.clip(obs[3, 1], -1, 1)))


def test_policy_files_roundtrip_without_pickle(tmp_path):
    pol = _policy()
    pol.meta = {"env_id": COUPLED, "seed": 3}
    p = pol.save(tmp_path)
    assert p.name == "policy.npz"
    with np.load(p, allow_pickle=False) as z:
        assert set(z.files) == {"theta", "mean", "std", "schedule_index", "header"}
    back = ScheduledLinearPolicy.load(tmp_path)
    obs = np.random.default_rng(2).normal(size=(3, 6)).astype(np.float32)
    np.testing.assert_array_equal(back.act(obs), pol.act(obs))
    a, state = back.predict(obs[0])
    assert a.shape == (1,) and a.dtype == np.float32 and state is None
    assert back.predict(obs)[0].shape == (3, 1)
    assert back.meta == {"env_id": COUPLED, "seed": 3}
    bad = tmp_path / "bad"
    bad.mkdir()
    np.savez(bad / "policy.npz", header=np.array(json.dumps({"format": "other"})))
    with pytest.raises(ValueError, match="not an hsv_gym ARS policy"):
        ScheduledLinearPolicy.load(bad)


def test_settings_refuse_bad_values_by_name():
    with pytest.raises(ValueError, match="n_top"):
        ArsSettings(n_delta=4, n_top=5)
    with pytest.raises(ValueError, match="delta_std"):
        ArsSettings(delta_std=0.0)
    with pytest.raises(ValueError, match="schedule"):
        ArsSettings(schedule=("flight", "modal_d"))
    with pytest.raises(ValueError, match=r"\['n_envs'\] unknown"):
        ArsSettings.from_entry({"n_envs": 8})
    with pytest.raises(ValueError, match="policy_kwargs key"):
        ArsSettings.from_entry({"policy_kwargs": "dict(net_arch=[64])"})
    with pytest.raises(ValueError, match="policy"):
        ArsSettings.from_entry({"policy": "MlpPolicy"})


@pytest.mark.parametrize("env_id", [SURFACE, COUPLED])
def test_shipped_yaml_entries_load(env_id):
    from hsv_gym_agents.train import HYPERPARAMS_DIR, hyperparams_entry

    s = ArsSettings.from_entry(hyperparams_entry("ars", env_id, HYPERPARAMS_DIR / "ars.yml"))
    assert s.n_top <= s.n_delta and s.steps_per_iteration(200) > 0


# ---------------------------------------------------------------------------- search
class _ScalarLQ:
    """A vector env of the scalar plant x' = a x + b u, reward −(x² + ρ u²), T steps,
    x(0) from the reset options, observation [x, 0] (entry 1: a zero 'reference'); the
    API subset :func:`ars_search` uses."""

    a, b, rho, T = 0.95, 0.5, 0.1, 40

    def __init__(self, n):
        self.num_envs = n
        self.unwrapped = self
        self.episode_options = None

    def reset(self, seed=None):
        self.x = np.array([float(self.episode_options(i)["x0"]) for i in range(self.num_envs)])
        self.t = 0
        return self._obs(), {}

    def _obs(self):
        return np.stack([self.x, np.zeros_like(self.x)], axis=1).astype(np.float32)

    def step(self, u):
        u = np.asarray(u, dtype=float)[:, 0]
        r = -(self.x ** 2 + self.rho * u ** 2)
        self.x = self.a * self.x + self.b * u
        self.t += 1
        done = np.full(self.num_envs, self.t >= self.T)
        return self._obs(), r, np.zeros(self.num_envs, bool), done, {}

    def close(self):
        pass


def _lq_return(k, x0s):
    env = _ScalarLQ(len(x0s))
    x = np.asarray(x0s, float)
    ret = np.zeros_like(x)
    for _ in range(env.T):
        u = np.clip(-k * x, -1, 1)
        ret += -(x ** 2 + env.rho * u ** 2)
        x = env.a * x + env.b * u
    return ret


def test_ars_search_finds_the_lqr_gain_of_a_scalar_plant():
    """Against the discrete Riccati solution (scipy), which ARS never sees: the learned
    gain's return on fresh initial states is within 1 % of the LQR gain's."""
    from scipy.linalg import solve_discrete_are

    env = _ScalarLQ(0)
    A, B = np.array([[env.a]]), np.array([[env.b]])
    P = solve_discrete_are(A, B, np.eye(1), env.rho * np.eye(1))
    k_lqr = float(np.linalg.solve(env.rho + B.T @ P @ B, B.T @ P @ A)[0, 0])
    s = ArsSettings(n_delta=8, n_top=4, learning_rate=0.05, delta_std=0.05,
                    n_eval_episodes=4, schedule=(), obs_clip=10.0)
    venv = _ScalarLQ(2 * 8 * 4 + 4)
    pol = ScheduledLinearPolicy(np.zeros((1, 3)), np.zeros(2), np.ones(2), [], 1, ref_index=1,
                                obs_clip=10.0)
    rng = np.random.default_rng(0)
    stat = RunningStat(2)
    curve = ars_search(venv, pol, lambda r: {"x0": r.uniform(-1.5, 1.5)}, s, rng, 150, stat)
    assert curve[-1][0] == 150 * venv.num_envs * env.T
    assert curve[-1][1] > curve[0][1]
    x0 = np.random.default_rng(9).uniform(-1.5, 1.5, size=64)
    # the learned policy is linear in x (below saturation): its gain from two probes
    k_ars = -(pol.act(np.array([[0.05, 0.0]]))[0]
              - pol.act(np.array([[-0.05, 0.0]]))[0]) / 0.1
    r_ars = _lq_return(k_ars, x0).mean()
    r_lqr = _lq_return(k_lqr, x0).mean()
    r_open = _lq_return(0.0, x0).mean()
    assert r_open < 1.5 * r_lqr  # the problem is not trivial
    assert r_ars >= r_lqr * 1.01, (k_ars, k_lqr, r_ars, r_lqr)
    # the return is flat at the optimum (quadratic): a 15 % gain error costs < 1 %
    assert k_ars == pytest.approx(k_lqr, rel=0.2), (k_ars, k_lqr)


def test_ars_search_refuses_a_wrong_batch():
    s = ArsSettings(n_delta=2, n_top=1, n_eval_episodes=1, schedule=())
    pol = ScheduledLinearPolicy(np.zeros((1, 3)), np.zeros(2), np.ones(2), [], 1, 1)
    with pytest.raises(ValueError, match="members"):
        ars_search(_ScalarLQ(4), pol, lambda r: {"x0": 0.0}, s, np.random.default_rng(0), 1,
                   RunningStat(2))


# ---------------------------------------------------------------------------- training
_TINY = {"n_delta": 2, "n_top": 2, "n_eval_episodes": 1, "delta_std": 0.02,
         "learning_rate": 0.02}


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory, test_bundle):
    from hsv_gym_agents.train import train

    out = tmp_path_factory.mktemp("ars")
    runs = []
    for k in range(2):
        runs.append(train("ars", COUPLED, out / f"r{k}", timesteps=600, seed=4, config="test",
                          env_kwargs={"episode_duration_s": 0.3, "preheat_s": 4.0},
                          eval_set="eval_v1", eval_preheat_s=4.0, progress_bar=False,
                          hyperparams_overrides=_TINY))
    return runs


def test_train_ars_writes_a_loadable_reproducible_policy(tiny_run):
    from hsv_gym_agents.evaluate import load_policy

    r0, r1 = tiny_run
    assert r0.timesteps == 5 * 30 * 4  # 4 iterations of 2*2*1 + 1 members x 30 steps
    run = json.loads((r0.out_dir / "run.json").read_text())
    assert run["algo"] == "ars" and run["config"] == "test" and run["iterations"] == 4
    ev = np.load(r0.out_dir / "eval" / "evaluations.npz")
    assert ev["results"].shape[1] == 3 and np.all(np.isfinite(ev["results"]))
    p0, p1 = load_policy(r0.out_dir), load_policy(r1.out_dir)
    assert isinstance(p0, ScheduledLinearPolicy)
    np.testing.assert_array_equal(p0.theta, p1.theta)  # same seed → same policy
    assert np.any(p0.theta != 0.0)


def test_ars_policy_plays_in_the_evaluation_harness(tiny_run):
    from hsv_gym_agents.evaluate import evaluate_controllers, load_policy
    from hsv_gym_agents.scenarios import get_scenario_set

    pol = load_policy(tiny_run[0].out_dir, name="ars")
    scen = get_scenario_set("heldout_v1", COUPLED, limit=1, preheat_s=4.0)
    res, _ = evaluate_controllers({"ars": pol}, COUPLED, scen, config="test",
                                  env_kwargs={"episode_duration_s": 0.3}, replay=True)
    m = res[0].metrics
    assert np.isfinite(m["return"]) and m["steps"] == 30
    assert m["replay_max_abs_err_nm"] < 1e-6


def test_train_ars_refuses_n_envs(tmp_path):
    from hsv_gym_agents.train import train

    with pytest.raises(ValueError, match="n_envs"):
        train("ars", COUPLED, tmp_path, timesteps=10, config="test", n_envs=4)
