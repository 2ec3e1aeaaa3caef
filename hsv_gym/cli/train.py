"""``hsv-gym train``: train a PPO, SAC, RecurrentPPO or TQC pitch controller (SB3).

Hyperparameters come from ``agents/hyperparams/<algo>.yml`` (RL Zoo format, one entry
per env id; ``--hyperparams FILE`` for another file). The run directory receives
``model.zip``, ``vecnormalize.pkl`` (VecNormalize statistics, reloaded frozen by
``hsv-gym evaluate``), ``run.json``, TensorBoard logs (``tb/``), checkpoints and the
periodic evaluation on the fixed ``eval_v1`` scenario set (``eval/``).
"""

from __future__ import annotations

import argparse
from typing import Any

from hsv_gym.cli import (
    ENV_CHOICES,
    CliError,
    add_command,
    add_config_option,
    add_force_option,
    add_training_option,
    check_out_dir,
)


def register(subparsers: Any) -> None:
    p = add_command(subparsers, "train", run,
                    help="train a PPO/SAC pitch controller (Stable-Baselines3)",
                    description=__doc__.split("\n\n")[1].replace("\n", " "))
    # hsv_gym_agents.train.ALGOS (not imported here: it loads SB3 and torch)
    p.add_argument("--algo", choices=("ppo", "sac", "ppo_lstm", "tqc"), required=True,
                   help="algorithm (RL Zoo names: ppo_lstm = RecurrentPPO, tqc = TQC, both "
                        "from sb3-contrib)")
    p.add_argument("--env", default=ENV_CHOICES[0], choices=ENV_CHOICES, help="env id")
    p.add_argument("--timesteps", type=int, default=None,
                   help="total env steps (default: n_timesteps of the YAML entry)")
    add_config_option(p)
    p.add_argument("--hyperparams", default=None, metavar="FILE",
                   help="RL-Zoo-style YAML (default: agents/hyperparams/<algo>.yml)")
    p.add_argument("--seed", type=int, default=0, help="random seed")
    p.add_argument("--n-envs", type=int, default=None, help="override n_envs of the YAML")
    p.add_argument("--preheat-s", type=float, default=None,
                   help="pre-heat duration env kwarg (default: the config's)")
    add_training_option(p, "training scenario distribution (train_v2 also draws the "
                           "pre-heat per episode, 200-1000 s)")
    p.add_argument("--eval-set", default="eval_v1",
                   help="scenario set of the periodic EvalCallback ('none' to disable)")
    p.add_argument("--eval-freq", type=int, default=None, help="evaluate every N env steps")
    p.add_argument("--vectorization", choices=("native", "dummy", "subproc"), default=None,
                   help="training VecEnv (default: native)")
    p.add_argument("--imitate", default=None, metavar="TEACHER",
                   help="PPO only: first fit the policy by DAgger to this baseline's actions "
                        "(lqr = the oracle LQR; see agents/imitation.py), default schedule "
                        "of the benchmark's dagger_lqr; --timesteps 0 = imitation only")
    p.add_argument("--critic-warmup", type=int, default=0, metavar="N",
                   help="with --imitate: the first N PPO steps fit the critic only")
    p.add_argument("--clamp-schedule", action="store_true",
                   help="with --imitate: clamp the flight and thermal inputs to the range "
                        "the training episodes covered (the benchmark's dagger_lqr_clamp)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--verbose", type=int, default=0, help="SB3 verbosity (0, 1, 2)")
    p.add_argument("--out", required=True, metavar="DIR", help="run directory")
    add_force_option(p, "run (model.zip)")


def run(args: argparse.Namespace) -> int:
    from hsv_gym_agents.train import train

    imitation = None
    if args.imitate is not None:
        from hsv_gym_agents.benchmark import LEARNERS

        imitation = {**dict(LEARNERS["dagger_lqr"].imitation or {}), "teacher": args.imitate,
                     "clamp_schedule": bool(args.clamp_schedule)}
    elif args.critic_warmup or args.clamp_schedule:
        raise CliError("--critic-warmup and --clamp-schedule need --imitate")
    low = 0 if imitation is not None else 1
    if args.timesteps is not None and args.timesteps < low:
        raise CliError(f"--timesteps = {args.timesteps} must be >= {low}"
                       + (" (0 with --imitate: imitation only)" if low == 0 else ""))
    if args.n_envs is not None and args.n_envs < 1:
        raise CliError(f"--n-envs = {args.n_envs} must be >= 1")
    if args.eval_freq is not None and args.eval_freq < 1:
        raise CliError(f"--eval-freq = {args.eval_freq} must be >= 1")
    from hsv_gym_agents.train import load_hyperparams

    try:  # the hyperparameter file read and parsed before any work (one-line errors)
        load_hyperparams(args.algo, args.env, args.hyperparams)
    except (OSError, ValueError, KeyError, TypeError) as err:
        raise CliError(f"--hyperparams: {err}") from None
    check_out_dir(args.out, force=args.force, holds=("model.zip",))
    env_kwargs = {} if args.preheat_s is None else {"preheat_s": args.preheat_s}
    eval_set = None if str(args.eval_set).lower() == "none" else args.eval_set
    res = train(args.algo, args.env, args.out, timesteps=args.timesteps, seed=args.seed,
                config=args.config, hyperparams_file=args.hyperparams, env_kwargs=env_kwargs,
                n_envs=args.n_envs, eval_set=eval_set, eval_freq=args.eval_freq,
                eval_preheat_s=args.preheat_s, progress_bar=not args.no_progress,
                verbose=args.verbose, vectorization=args.vectorization,
                imitation=imitation, critic_warmup_steps=args.critic_warmup,
                training=args.training)
    if res.imitation is not None:
        r = res.imitation
        print(f"imitated {r['settings']['teacher']!r} by DAgger: {len(r['rounds'])} rounds, "
              f"{r['env_steps']} env steps in {r['wall_s']:.1f} s")
    print(f"trained {args.algo} on {args.env}: {res.timesteps} steps in {res.wall_s:.1f} s "
          f"({res.fps:.0f} steps/s)")
    print(f"model: {res.model_path}")
    if res.vecnormalize_path:
        print(f"VecNormalize statistics: {res.vecnormalize_path}")
    return 0
