"""``hsv-gym demo``: the main job — train a small PPO agent, evaluate it against the
classical baselines on the held-out scenario set, write the report.

Default env: ``hsv_gym/SurfacePitch-v1`` (Sec. VI.C). That is where the learning problem
is meaningful: the agent must follow a commanded deflection schedule while keeping the
inertially excited pitching-moment oscillation small — a real trade-off that the open-loop
step, input shapers, a notch and an LQR all address, so they are fair baselines. On
``CoupledPitch-v1`` the default task is to reject an α_net pulse with δ_ref = 0: the
command-shaping baselines degenerate to "do nothing" there, so the comparison says little
(``--env hsv_gym/CoupledPitch-v1`` runs it anyway).

Steps: (1) load or build the ROM of the config (a one-time 1-2 min build on a fresh
machine, with progress bars; cached in ~/.cache/hsv_gym), (2) PPO with
``agents/hyperparams/ppo.yml`` for ``--timesteps`` steps (default sized for ≤ 10 min on 2
CPU cores), (3) ``heldout_v1`` evaluation of the agent and the baselines, (4)
``report.md``, ``metrics.json`` and figures in ``--out``.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path
from typing import Any

from hsv_gym.cli import CliError, add_command, add_config_option

#: PPO budget of the demo: ~1000 steps/s on the paper config on 2 cores → ~5-6 min.
DEFAULT_TIMESTEPS = 300_000
ENV_IDS = ("hsv_gym/SurfacePitch-v1", "hsv_gym/CoupledPitch-v1")


def register(subparsers: Any) -> None:
    p = add_command(subparsers, "demo", run,
                    help="train a small PPO agent, evaluate vs baselines, write a report",
                    description=__doc__.split("\n\n")[0].replace("\n", " "))
    p.add_argument("--out", default="demo_out", metavar="DIR", help="output directory")
    add_config_option(p)
    p.add_argument("--timesteps", type=int, default=DEFAULT_TIMESTEPS,
                   help="PPO training budget in env steps")
    p.add_argument("--env", default=ENV_IDS[0], choices=ENV_IDS, help="env id")
    p.add_argument("--seed", type=int, default=0, help="random seed")
    p.add_argument("--episodes", type=int, default=None,
                   help="evaluate on the first N held-out scenarios (default: all)")
    p.add_argument("--preheat-s", type=float, default=None,
                   help="pre-heat override for training and evaluation (quick runs)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")


def run(args: argparse.Namespace) -> int:
    from hsv_gym.cli.evaluate import DEFAULT_BASELINES, evaluate_to_dir
    from hsv_gym.config import load_config
    from hsv_gym.rom.bundle import load_or_build
    from hsv_gym_agents.train import train

    if args.timesteps < 1:
        raise CliError(f"--timesteps = {args.timesteps} must be >= 1")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    t_all = time.perf_counter()
    print(f"[1/4] ROM for config {args.config!r} (cached after the first build)", flush=True)
    t0 = time.perf_counter()
    cfg = load_config(args.config)  # loaded once: training and evaluation share it
    bundle = load_or_build(cfg, progress=True)
    t_rom = time.perf_counter() - t0
    print(f"      {bundle.n_modes} structural modes, ready in {t_rom:.1f} s", flush=True)
    print(f"[2/4] PPO on {args.env}: {args.timesteps} steps", flush=True)
    env_kwargs = {} if args.preheat_s is None else {"preheat_s": args.preheat_s}
    res = train("ppo", args.env, out / "ppo", timesteps=args.timesteps, seed=args.seed,
                config=cfg, env_kwargs=env_kwargs, eval_preheat_s=args.preheat_s,
                progress_bar=not args.no_progress)
    print(f"      {res.timesteps} steps in {res.wall_s:.1f} s ({res.fps:.0f} steps/s)",
          flush=True)
    print("[3/4] evaluation on heldout_v1", flush=True)
    training = {"algo": "PPO", "timesteps": res.timesteps, "train_wall_s": round(res.wall_s, 1),
                "steps_per_s": round(res.fps), "seed": args.seed,
                "n_envs": res.hyperparams.get("n_envs"), "scenario_distribution": "train_v1"}
    paths = evaluate_to_dir(out, args.env, models=[str(out / "ppo")],
                            baselines=DEFAULT_BASELINES, episodes=args.episodes,
                            config=cfg, preheat_s=args.preheat_s, training=training)
    print(f"[4/4] done in {time.perf_counter() - t_all:.0f} s", flush=True)
    print(f"report: {paths['report'].resolve()}")
    print(f"metrics: {paths['metrics'].resolve()}")
    return 0
