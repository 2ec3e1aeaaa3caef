"""``hsv-gym sweep evaluate|train|rom``: sweeps on Ray (or the local loop).

``evaluate`` plays a scenario at every point of a flight-condition grid with trained
policies and the baselines and writes ``sweep.json``, ``report.md`` and ``heatmap.png``
(M_y oscillation RMS and return over the grid); ``train`` runs a Ray Tune
hyperparameter search of ``hsv-gym train`` (search space in YAML, a Tune search
algorithm, the ASHA scheduler) and writes ``tune.json`` and ``report.md`` with every
trial's run directory; ``rom`` builds the ROM artifacts of several configurations in
parallel and stores them in this machine's cache. Without ``--address`` (or
``$RAY_ADDRESS``) a local Ray instance with the machine's cores is started and stopped;
``--backend local`` runs the trials in this process (evaluate, rom). See
docs/scaling-out.md.
"""

from __future__ import annotations

import argparse
from typing import Any

from hsv_gym.cli import ENV_CHOICES, CliError, add_command, add_config_option, add_json_option, emit
from hsv_gym.cli.evaluate import add_playback_options


def _backend_options(p: argparse.ArgumentParser, local: bool = True) -> None:
    if local:
        p.add_argument("--backend", choices=("ray", "local"), default="ray",
                       help="run the trials as Ray tasks or in this process")
    p.add_argument("--address", default=None, metavar="ADDR",
                   help="Ray cluster to use (default: $RAY_ADDRESS; unset: start a local "
                        "Ray instance for this command)")
    p.add_argument("--num-cpus", type=int, default=None, metavar="N",
                   help="CPUs of the local Ray instance (default: all cores)")


def register(subparsers: Any) -> None:
    p = add_command(subparsers, "sweep", _no_action,
                    help="sweeps on Ray: evaluation grid, hyperparameter search, ROM builds",
                    description=__doc__.split("\n\n")[1].replace("\n", " "))
    sub = p.add_subparsers(dest="sweep_command", metavar="<sweep>", title="sweeps")

    e = add_command(sub, "evaluate", run_evaluate,
                    help="policies and baselines over a flight-condition grid + heat map")
    e.add_argument("--grid", required=True, metavar="SPEC",
                   help="KEY=START:STOP:N or KEY=VALUE items, comma separated; KEY in mach, "
                        "altitude_km, alpha_deg (e.g. mach=5:8:13,altitude_km=25:45:11)")
    e.add_argument("--model", action="append", default=[], metavar="PATH",
                   help="policy (as hsv-gym evaluate --model; repeatable)")
    e.add_argument("--baseline", action="append", default=[], metavar="NAME",
                   help="baseline controller (repeatable; 'all' = every baseline)")
    e.add_argument("--env", default=ENV_CHOICES[0], choices=ENV_CHOICES, help="env id")
    e.add_argument("--scenario-set", default="heldout_v1",
                   help="scenario set of the template scenario")
    e.add_argument("--scenario", default=None, metavar="NAME",
                   help="template scenario flown at every point (default: the set's first)")
    add_config_option(e)
    add_playback_options(e, "override the template's pre-heat (CI runs)")
    e.add_argument("--out", required=True, metavar="DIR", help="output directory")
    _backend_options(e)

    t = add_command(sub, "train", run_train,
                    help="Ray Tune hyperparameter search of hsv-gym train (ASHA)")
    t.add_argument("--algo", choices=("ppo", "sac"), required=True, help="algorithm")
    t.add_argument("--env", default=ENV_CHOICES[0], choices=ENV_CHOICES, help="env id")
    t.add_argument("--space", required=True, metavar="FILE",
                   help="search space YAML (see hsv_gym_agents.tune)")
    t.add_argument("--num-samples", type=int, default=None,
                   help="trials to sample (default: the YAML's num_samples, else 8)")
    t.add_argument("--timesteps", type=int, default=None,
                   help="env steps per trial (default: the YAML's, else the hyperparameter "
                        "entry's n_timesteps)")
    t.add_argument("--search", choices=("random", "grid", "optuna"), default=None,
                   help="Tune search algorithm (default: the YAML's, else random)")
    t.add_argument("--scheduler", choices=("asha", "fifo"), default=None,
                   help="Tune trial scheduler (default: the YAML's, else asha)")
    add_config_option(t)
    t.add_argument("--hyperparams", default=None, metavar="FILE",
                   help="base hyperparameter YAML (default: agents/hyperparams/<algo>.yml)")
    t.add_argument("--preheat-s", type=float, default=None, help="pre-heat env kwarg")
    t.add_argument("--cpus-per-trial", type=float, default=1.0, help="CPUs per trial")
    t.add_argument("--out", required=True, metavar="DIR", help="output directory")
    _backend_options(t, local=False)

    r = add_command(sub, "rom", run_rom, help="build the ROMs of several configs in parallel")
    r.add_argument("--configs", nargs="+", required=True, metavar="FILE",
                   help="YAML config files or preset names")
    r.add_argument("--rom-only", action="store_true",
                   help="build the ROMs only (not the envs' panel and flux samples)")
    r.add_argument("--force", action="store_true", help="rebuild even if cached")
    add_json_option(r)
    _backend_options(r)


def _no_action(args: argparse.Namespace) -> int:
    raise CliError("give a sweep: hsv-gym sweep {evaluate,train,rom} ... (see --help)")


def _check_backend(args: argparse.Namespace) -> None:
    from hsv_gym.parallel import ray_available

    if getattr(args, "backend", "ray") == "ray" and not ray_available():
        raise CliError("Ray is not installed: pip install 'hsv_gym[ray]' (or --backend "
                       "local)", exit_code=1)
    if args.num_cpus is not None and args.num_cpus < 1:
        raise CliError(f"--num-cpus = {args.num_cpus} must be >= 1")


def run_evaluate(args: argparse.Namespace) -> int:
    from hsv_gym.cli.evaluate import resolve_baselines
    from hsv_gym_agents.sweep import parse_grid, sweep_evaluate

    _check_backend(args)
    if not args.model and not args.baseline:
        raise CliError("give at least one --model PATH or --baseline NAME (or --baseline all)")
    grid = parse_grid(args.grid)
    try:
        paths = sweep_evaluate(args.out, args.env, grid, models=args.model,
                               baselines=resolve_baselines(args.baseline, bool(args.model)),
                               config=args.config, scenario_set=args.scenario_set,
                               scenario=args.scenario, preheat_s=args.preheat_s,
                               replay=not args.no_replay, design_grid=args.design_grid,
                               design_training=args.training,
                               backend=args.backend,
                               address=args.address, num_cpus=args.num_cpus)
    except FileNotFoundError as err:
        raise CliError(str(err)) from None
    for k in ("report", "sweep", "heatmap"):
        print(f"{k}: {paths[k]}")
    return 0


def run_train(args: argparse.Namespace) -> int:
    from hsv_gym_agents.tune import load_space, tune_train

    _check_backend(args)
    for name in ("num_samples", "timesteps"):
        v = getattr(args, name)
        if v is not None and v < 1:
            raise CliError(f"--{name.replace('_', '-')} = {v} must be >= 1")
    space = load_space(args.space)
    res = tune_train(args.out, args.algo, args.env, space, num_samples=args.num_samples,
                     timesteps=args.timesteps, search=args.search, scheduler=args.scheduler,
                     config=args.config, hyperparams_file=args.hyperparams,
                     preheat_s=args.preheat_s, cpus_per_trial=args.cpus_per_trial,
                     address=args.address, num_cpus=args.num_cpus)
    print(f"best trial: {res['best']['trial']} ({res['metric']} = "
          f"{res['best']['value']:.4g}) {res['best']['params']}")
    print(f"report: {res['paths']['report']}")
    return 0


def run_rom(args: argparse.Namespace) -> int:
    from hsv_gym.config import load_config
    from hsv_gym.parallel import install_cache_files, map_trials
    from hsv_gym.parallel import print_progress as progress

    _check_backend(args)
    cfgs = [load_config(c) for c in args.configs]
    trials = map_trials(_rom_trial, cfgs, shared=(not args.rom_only, args.force),
                        backend=args.backend, address=args.address, num_cpus=args.num_cpus,
                        progress=None if args.json else progress("rom"))
    rows = []
    for src, t in zip(args.configs, trials):
        inst = install_cache_files(t.pop("artifacts"))  # into this machine's cache
        rows.append({"source": src, **{k: t[k] for k in ("config", "config_hash",
                                                         "n_modes", "build_s")},
                     "artifacts": sorted(inst["written"] + inst["present"]),
                     "built_on": t["worker"]["host"]})
    if args.json:
        emit({"configs": rows}, True)
    else:
        for row in rows:
            print(f"{row['source']}: config {row['config']} ({row['config_hash']}), "
                  f"{row['n_modes']} modes, {row['build_s']:.1f} s on {row['built_on']}: "
                  + ", ".join(row["artifacts"]))
    return 0


def _rom_trial(options: tuple[bool, bool], cfg: Any) -> dict[str, Any]:
    from hsv_gym.parallel import build_config_artifacts

    env_samples, force = options
    return build_config_artifacts(cfg, env_samples=env_samples, force=force)
