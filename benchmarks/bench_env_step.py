"""Env step rate of the pitch envs, single and native vector, vs Gymnasium Pendulum-v1.

Not a test: prints steps/s and ratios to a baseline measured in the same run (so the
numbers compare across machines). A "step" is one control step (``control_period`` = 10
aeroelastic steps of 1 ms by default, i.e. 10 ms of simulated time); the vector rate counts
env-steps (num_envs per batched step).

    python benchmarks/bench_env_step.py                 # paper config (builds the ROM once)
    python benchmarks/bench_env_step.py --config test --num-envs 8 --steps 300
"""

from __future__ import annotations

import argparse

import gymnasium as gym

import hsv_gym.envs  # noqa: F401  (registers the ids)
from hsv_gym.bench import rate_single, rate_vector


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--config", default="paper")
    ap.add_argument("--num-envs", type=int, default=8)
    ap.add_argument("--steps", type=int, default=400)
    ap.add_argument("--control-period", type=int, default=10)
    args = ap.parse_args()

    base = rate_single(gym.make("Pendulum-v1"), 20000)
    print(f"baseline Pendulum-v1: {base:,.0f} steps/s")
    kw = dict(config=args.config, control_period=args.control_period)
    for env_id in hsv_gym.envs.ENV_IDS:
        env = gym.make(env_id, **kw)
        rate_single(env, 5)  # warm-up: ROM load, thermal cache
        single = rate_single(env, args.steps)
        venv = gym.make_vec(env_id, num_envs=args.num_envs,
                            vectorization_mode="vector_entry_point", **kw)
        rate_vector(venv, 3)
        vec = rate_vector(venv, max(args.steps // args.num_envs, 20))
        print(f"{env_id} [{args.config}, control_period {args.control_period}]: "
              f"single {single:,.0f} steps/s ({single / base:.4f} x Pendulum), "
              f"vector N={args.num_envs} {vec:,.0f} env-steps/s ({vec / base:.4f} x Pendulum, "
              f"{vec / single:.2f} x single); simulated time "
              f"{single * args.control_period * 1e-3:.2f} s/s single")


if __name__ == "__main__":
    main()
