"""``hsv-gym evaluate``: trained policies and/or baselines on a fixed scenario set.

Plays every scenario of a versioned set (``agents/scenarios.py``; default ``heldout_v1``:
flight conditions, heating and reference schedules never seen in training) with each
controller, deterministic actions, and writes ``metrics.json``, ``report.md``
(controllers as rows, means with 95 % t-intervals) and PNG plots (M_y and δ time
histories of all controllers on the same axes, M_y spectra) into ``--out``. The open-loop
step is always included: the metrics are normalised by, and compared with, it.
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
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

#: ``--baseline all``: the oracle baselines (re-designed per episode on the exact state),
#: the fixed ones (designed once on the training grid) and the clairvoyant headroom
#: reference (see agents/baselines.py; a test checks this is its BASELINES, in order)
DEFAULT_BASELINES = ("open_loop", "zv", "zvd", "zvd2", "notch", "lqr", "zv_fixed",
                     "zvd_fixed", "zvd2_fixed", "lqr_sched", "lqr_preview",
                     "lqr_sched_preview", "lqr_clairvoyant")


def register(subparsers: Any) -> None:
    p = add_command(subparsers, "evaluate", run,
                    help="evaluate policies/baselines on a fixed scenario set, write a report",
                    description=__doc__.split("\n\n")[1].replace("\n", " "))
    p.add_argument("--model", action="append", default=[], metavar="PATH",
                   help="model.zip or run directory, exported torch policy directory "
                        "(policy.npz), RLlib checkpoint directory, or pretrained:NAME (a "
                        "policy shipped with the package, e.g. pretrained:coupled; refused "
                        "on other physics) (repeatable). Nothing in a model file is run: SB3 "
                        "zips and vecnormalize.pkl load without unpickling, shipped policies "
                        "are checked against their sha256 first, RLlib checkpoints (pickles) "
                        "are refused; see --trust-pickle")
    p.add_argument("--trust-pickle", action="store_true",
                   help="load model files with SB3's, pickle's and RLlib's own loaders, "
                        "which run any code the files hold: only for files from a source "
                        "you trust (an RLlib checkpoint, an SB3 model with entries the "
                        "safe loader does not know)")
    p.add_argument("--baseline", action="append", default=[], metavar="NAME",
                   help="baseline controller (repeatable; 'all' = "
                        + ", ".join(DEFAULT_BASELINES) + ")")
    p.add_argument("--env", default=ENV_CHOICES[0], choices=ENV_CHOICES, help="env id")
    p.add_argument("--episodes", type=int, default=None,
                   help="use the first N scenarios of the set (default: all)")
    p.add_argument("--scenario-set", default="heldout_v1", help="versioned scenario set")
    add_config_option(p)
    add_playback_options(p, "override the scenarios' pre-heat (CI runs; not the released set)")
    p.add_argument("--out", required=True, metavar="DIR", help="output directory")
    add_force_option(p)


#: files of a report in an output folder (a previous one is not replaced without --force)
REPORT_FILES = ("report.md", "metrics.json")


def add_playback_options(p: argparse.ArgumentParser, preheat_help: str) -> None:
    """``--preheat-s``, ``--no-replay``, ``--design-grid`` and ``--training`` (``evaluate``,
    ``sweep evaluate`` and ``demo``)."""
    p.add_argument("--preheat-s", type=float, default=None, help=preheat_help)
    p.add_argument("--no-replay", action="store_true",
                   help="skip the 1 kHz replay (faster; plots and peaks at 100 Hz)")
    p.add_argument("--design-grid", default="train", choices=("train", "coarse"),
                   help="training grid the fixed baselines are designed on (coarse: CI runs)")
    add_training_option(p, "training distribution the fixed baselines are designed for "
                           "(train_v2: at its five pre-heats, the schedule over the "
                           "thermal state too)")


def check_preheats(scenarios: Sequence[Any], cfg: Any, preheat_s: float | None) -> None:
    """Every scenario's pre-heat valid for ``cfg`` before the first episode (a
    ``--preheat-s`` override scales the set's explicit pre-heats, which may then miss
    the thermal step): one CliError naming the scenarios and the rule."""
    from hsv_gym.envs.pitch_base import parse_preheat

    bad = []
    for sc in scenarios:
        if sc.preheat_s is None:
            continue
        try:
            parse_preheat("preheat_s", sc.preheat_s, cfg)
        except ValueError:
            bad.append(f"{sc.name} ({sc.preheat_s:g} s)")
    if bad:
        how = (f" (--preheat-s {preheat_s:g} scales the set's explicit pre-heats by "
               f"{preheat_s:g} / 400)" if preheat_s is not None else "")
        raise CliError(f"pre-heat of scenario(s) {', '.join(bad)} not a whole number of "
                       f"the config's time.preheat_dt = {cfg.time.preheat_dt:g} s{how}; "
                       "choose another --preheat-s")


def resolve_baselines(baselines: Sequence[str], with_learned: bool) -> list[str]:
    """The baseline names of a run: ``baselines`` (``all`` expands to
    :data:`DEFAULT_BASELINES`; none given → open loop and ZVD when there are learned
    policies), ``open_loop`` always first when absent (the metrics' reference)."""
    from hsv_gym_agents.baselines import BASELINES

    names = list(baselines) or (["open_loop", "zvd"] if with_learned else [])
    if "all" in names:
        names = [n for n in names if n != "all"] + [n for n in DEFAULT_BASELINES
                                                    if n not in names]
    unknown = [n for n in names if n not in BASELINES]
    if unknown:
        raise CliError(f"unknown baseline(s) {unknown}; available: {sorted(BASELINES)}")
    if "open_loop" not in names:
        names.insert(0, "open_loop")
    return names


def evaluate_to_dir(out: str | Path, env_id: str, *, models: Sequence[str] = (),
                    baselines: Sequence[str] = DEFAULT_BASELINES, scenario_set: str = "heldout_v1",
                    episodes: int | None = None, config: Any = "paper",
                    preheat_s: float | None = None, replay: bool = True,
                    training: Mapping[str, Any] | None = None, verbose: bool = True,
                    policies: Mapping[str, Any] | None = None,
                    design_grid: str = "train",
                    design_training: str = "train_v1",
                    trust_pickle: bool = False) -> dict[str, Path]:
    """Evaluate and write the report (shared by ``evaluate`` and ``demo``); the fixed
    baselines are designed on ``design_grid`` for training distribution
    ``design_training``; ``models`` load without running code from them unless
    ``trust_pickle`` (:func:`hsv_gym_agents.rllib.load_controller`)."""
    from hsv_gym_agents.baselines import make_baseline
    from hsv_gym_agents.evaluate import aggregate, evaluate_controllers
    from hsv_gym_agents.report import write_report
    from hsv_gym_agents.rllib import load_controller
    from hsv_gym_agents.scenarios import get_scenario_set
    from hsv_gym_agents.sweep import model_label
    from hsv_gym_agents.train import config_label, resolve_config

    cfg_label = config_label(config)
    config = resolve_config(config)
    names = resolve_baselines(baselines, bool(models or policies))
    ctrls: dict[str, Any] = {n: make_baseline(n, design_grid=design_grid,
                                              design_preheat_s=preheat_s,
                                              training=design_training) for n in names}
    learned = []
    for i, m in enumerate(models):
        p = Path(m)
        label = str(m) if str(m).startswith("pretrained:") else model_label(p, i)
        try:
            ctrls[label] = load_controller(m if str(m).startswith("pretrained:") else p,
                                           name=label, trust_pickle=trust_pickle)
        except FileNotFoundError as err:
            raise CliError(str(err)) from None
        learned.append(label)
    for label, pol in (policies or {}).items():
        ctrls[label] = pol
        learned.append(label)
    scen = get_scenario_set(scenario_set, env_id, limit=episodes, preheat_s=preheat_s)
    check_preheats(scen, config, preheat_s)
    t0 = time.perf_counter()
    if verbose:
        print(f"evaluating {len(ctrls)} controllers x {len(scen)} scenarios "
              f"({scenario_set}) on {env_id} [{cfg_label['config']}]", flush=True)
    results, m_steps = evaluate_controllers(ctrls, env_id, scen, config=config, replay=replay,
                                            verbose=verbose)
    agg = aggregate(results)
    meta = {"env_id": env_id, **cfg_label, "scenario_set": scenario_set,
            "episodes_per_controller": len(scen), "preheat_override_s": preheat_s,
            "eval_wall_s": round(time.perf_counter() - t0, 2), "training": dict(training or {})}
    return write_report(out, results, agg, m_steps, meta=meta, learned=learned,
                        scenarios=scen, controllers=ctrls)


def run(args: argparse.Namespace) -> int:
    if not args.model and not args.baseline:
        raise CliError("give at least one --model PATH or --baseline NAME (or --baseline all)")
    if args.episodes is not None and args.episodes < 1:
        raise CliError(f"--episodes = {args.episodes} must be >= 1")
    check_out_dir(args.out, force=args.force, holds=REPORT_FILES)
    # --model alone: compare with the open-loop step and ZVD (the report's targets)
    paths = evaluate_to_dir(args.out, args.env, models=args.model, baselines=args.baseline,
                            scenario_set=args.scenario_set, episodes=args.episodes,
                            config=args.config, preheat_s=args.preheat_s,
                            replay=not args.no_replay, design_grid=args.design_grid,
                            design_training=args.training, trust_pickle=args.trust_pickle)
    print(f"report: {paths['report']}")
    print(f"metrics: {paths['metrics']}")
    return 0
