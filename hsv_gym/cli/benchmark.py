"""``hsv-gym benchmark``: the multi-seed benchmark of learned controllers vs baselines.

Trains every learner of a preset for N seeds on its training distribution (``train_v1``
or ``train_v2``), evaluates each run and every baseline (oracle and fixed) on the
held-out set, and writes ``benchmark.json``,
``benchmark.md`` and figures (IQM with stratified-bootstrap intervals, per-scenario
tables, learning curves, probability of improvement) into ``--out``. Resumable: every
finished trial is stored under ``<out>/trials`` and a rerun skips the trials whose spec
(hyperparameters, budget, physics hash ...) is unchanged. ``export-best`` copies the best
policy per env into the package (``pretrained:<name>`` for ``hsv-gym evaluate``);
``retest --set NAME`` plays the finished trials on another scenario set.
"""

from __future__ import annotations

import argparse
import shlex
import sys
from typing import Any

from hsv_gym.cli import ENV_CHOICES, CliError, add_command, add_training_option


def register(subparsers: Any) -> None:
    p = add_command(subparsers, "benchmark", run,
                    help="multi-seed benchmark of learned controllers vs baselines",
                    description=__doc__.split("\n\n")[1].replace("\n", " "))
    p.add_argument("action", nargs="?", default="run",
                   choices=("run", "plan", "export-best", "retest"),
                   help="run (or resume) the benchmark; plan: list the trials and their "
                        "state; export-best: ship the best policy per env; retest: evaluate "
                        "the finished trials on another scenario set (--set) without "
                        "retraining, report in OUT/<set>/")
    p.add_argument("--set", default=None, metavar="NAME", dest="retest_set",
                   help="retest: the scenario set (e.g. heldout_v2)")
    p.add_argument("--preset", default=None,
                   help="smoke, quick, full (train_v1) or full_v2 (train_v2; the default)")
    p.add_argument("--smoke", action="store_true",
                   help="the CI preset (test config, tiny budget, 2 seeds): --preset smoke")
    p.add_argument("--config", default=None, metavar="FILE",
                   help="physics config (default: the preset's: paper, or test for smoke)")
    p.add_argument("--out", default=None, metavar="DIR",
                   help="output directory (default: benchmark_<preset>)")
    p.add_argument("--env", action="append", choices=ENV_CHOICES, default=None,
                   help="restrict to these env ids (repeatable)")
    p.add_argument("--learner", action="append", default=None,
                   help="restrict to these learners (repeatable; see agents/benchmark.py)")
    p.add_argument("--seeds", type=int, default=None, help="seeds per learner")
    add_training_option(p, "training scenario distribution (default: the preset's; "
                           "train_v2 draws the pre-heat per episode too)", default=None)
    p.add_argument("--timesteps", action="append", default=None, metavar="[LEARNER=]N",
                   help="training budget (env steps) of every learner, or LEARNER=N for "
                        "one (repeatable)")
    p.add_argument("--backend", default="local", choices=("local", "ray"),
                   help="trial executor (ray: the trials spread over a Ray cluster)")
    p.add_argument("--address", default=None, help="Ray cluster address (--backend ray)")
    p.add_argument("--force", action="store_true", help="re-run finished trials too")
    p.add_argument("--no-progress", action="store_true", help="no progress bars")
    p.add_argument("--dest", default=None, metavar="DIR",
                   help="export-best: destination (default: the package's pretrained/)")
    p.add_argument("--pick", default="representative", choices=("representative", "best"),
                   help="export-best: the seed closest to the learner's IQM, or the best")


def _preset(args: argparse.Namespace):
    from hsv_gym_agents.benchmark import get_preset

    if args.smoke and args.preset not in (None, "smoke"):
        raise CliError(f"--smoke and --preset {args.preset} contradict each other")
    name = "smoke" if args.smoke else (args.preset or "full_v2")
    p = get_preset(name)
    changes: dict[str, Any] = {"config": args.config, "seeds": args.seeds,
                               "training": args.training}
    if args.env:
        changes["env_ids"] = tuple(args.env)
    if args.learner:
        changes["learners"] = tuple(args.learner)
    budgets = _budgets(args.timesteps, args.learner or p.learners)
    if budgets:
        changes["timesteps"] = {**p.timesteps, **budgets}
    if args.learner:
        missing = [n for n in args.learner if n not in {**p.timesteps, **budgets}]
        if missing:
            raise CliError(f"preset {name!r} has no budget for learner(s) {missing}: give "
                           "--timesteps")
    if args.seeds is not None and args.seeds < 1:
        raise CliError(f"--seeds = {args.seeds} must be >= 1")
    return p.with_options(**changes)


def _budgets(values: list[str] | None, learners) -> dict[str, int]:
    """``--timesteps`` values → budget per learner (``N``: every one of ``learners``)."""
    out: dict[str, int] = {}
    for v in values or ():
        name, sep, num = v.rpartition("=")
        try:
            n = int(num)
        except ValueError:
            raise CliError(f"--timesteps {v!r}: give N or LEARNER=N (N an integer)") from None
        names = [name] if sep else list(learners)
        if sep and not name:
            raise CliError(f"--timesteps {v!r}: empty learner name")
        if n < (0 if sep else 1):
            raise CliError(f"--timesteps {v!r}: the budget must be >= 1 (LEARNER=0 allowed "
                           "for a learner that trains without env steps of its own)")
        out.update(dict.fromkeys(names, n))
    return out


def _command_line(args: argparse.Namespace, preset: str, out: str) -> str:
    """The command that reproduces this run (for the report)."""
    parts = ["hsv-gym", "benchmark", "--preset", preset, "--out", out]
    for flag, val in (("--config", args.config), ("--seeds", args.seeds),
                      ("--training", args.training)):
        if val is not None:
            parts += [flag, str(val)]
    for flag, vals in (("--env", args.env), ("--learner", args.learner),
                       ("--timesteps", args.timesteps)):
        for v in vals or ():
            parts += [flag, v]
    return " ".join(shlex.quote(p) for p in parts)


def run(args: argparse.Namespace) -> int:
    from hsv_gym_agents import benchmark as bm

    preset = _preset(args)
    out = args.out or f"benchmark_{preset.name}"
    if (args.retest_set is not None) != (args.action == "retest"):
        raise CliError("retest needs --set NAME, and --set is for retest only")
    if args.action == "retest":
        from hsv_gym_agents.scenarios import SCENARIO_SETS

        if args.retest_set.lower() not in SCENARIO_SETS:
            raise CliError(f"--set {args.retest_set!r} is unknown; available: "
                           f"{sorted(SCENARIO_SETS)}")
        bm.retest(preset, out, args.retest_set,
                  command=_command_line(args, preset.name, out).replace(
                      "benchmark --preset", f"benchmark retest --set {args.retest_set} "
                      "--preset", 1))
        return 0
    if args.action == "export-best":
        from hsv_gym_agents.pretrained import export_best

        for path in export_best(out, dest=args.dest, pick=args.pick):
            print(f"exported: {path}")
        return 0
    if args.action == "plan":
        from hsv_gym_agents.train import resolve_config

        cfg = resolve_config(preset.config)
        phys = {e: bm.physics_identity(cfg, e, preset.env_kwargs) for e in preset.env_ids}
        specs = bm.make_trials(preset, phys, out)
        store = bm.TrialStore(f"{out}/trials")
        for s in specs:
            what = s.get("learner", "baselines")
            budget = f"{s['timesteps']:>9,} steps" if "timesteps" in s else " " * 15
            print(f"{store.status(s):8s} {s['trial_id']:32s} {what:10s} {budget}")
        todo = [s for s in specs if store.status(s) != "done"]
        print(f"{len(todo)} of {len(specs)} trials to run, ~"
              f"{bm.estimate_wall_s(todo) / 3600:.1f} h on 2 cores (estimate)")
        return 0
    command = _command_line(args, preset.name, out)
    try:
        doc = bm.run_benchmark(preset, out, backend=args.backend, address=args.address,
                               force=args.force, progress=not args.no_progress,
                               command=command)
    except RuntimeError as err:  # another run holds the folder
        raise CliError(str(err), exit_code=1) from None
    failed = doc["meta"]["failures"]
    if failed:
        print(f"{len(failed)} trial(s) failed: " + ", ".join(f["trial_id"] for f in failed),
              file=sys.stderr)
        return 1
    return 0
