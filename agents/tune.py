"""Hyperparameter search of ``hsv-gym train`` on Ray Tune (``hsv-gym sweep train``).

Every Tune trial is one :func:`hsv_gym_agents.train.train` run — the same pipeline, seeds
and budget as ``hsv-gym train`` — with the sampled values merged over the algorithm's
hyperparameter entry (``agents/hyperparams/<algo>.yml`` or ``--hyperparams``). The
trial reports the periodic deterministic evaluation on ``eval_v1`` (SB3's
``EvalCallback``: ``eval_return``, mean undiscounted return over the set's scenarios, and
``timesteps``) after every evaluation, so a scheduler such as ASHA stops weak trials
early; each finished trial's run directory (``model.zip``, ``vecnormalize.pkl``,
``run.json``, ``eval/evaluations.npz``) is sent back to the driver, which writes it into
``<out>/trials/<trial>/`` — no shared filesystem needed — together with ``tune.json``
(every trial: parameters, last and best results, status) and ``report.md``.

Search space YAML
-----------------
::

    metric: eval_return        # the reported metric to optimise (mode: max)
    num_samples: 8             # samples of the space (x every grid combination)
    timesteps: 20000           # env steps per trial (default: the entry's n_timesteps)
    search: random             # random | grid (BasicVariantGenerator) | optuna
    scheduler:                 # asha (default) | fifo; ASHA's rungs count evaluations
      type: asha
      grace_period: 2
      reduction_factor: 2
    seed: 0                    # train() seed of every trial (and of the random search)
    eval_freq: 2000            # env steps between evaluations (default: a tenth)
    space:
      learning_rate: {loguniform: [1.0e-4, 1.0e-3]}
      n_steps: {choice: [128, 256]}
      gamma: {uniform: [0.95, 0.995]}
      n_epochs: {randint: [5, 15]}      # integers, upper bound excluded
      clip_range: {grid: [0.1, 0.2]}    # every value, in every sample
      seed: {grid: [0, 1, 2]}           # "seed" is train()'s seed, not an entry key

The keys of ``space`` are keys of the hyperparameter entry (RL Zoo form; the entry's own
checks refuse unknown ones when the trial starts) or ``seed``. Command-line options
override the YAML's top-level settings.

Intermediate results: :func:`hsv_gym_agents.train.train` takes no callback, so a
reporter thread of the trial follows the ``eval/evaluations.npz`` file its EvalCallback
rewrites after each evaluation and reports every new row to Tune.
"""

from __future__ import annotations

import json
import os
import tempfile
import threading
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["DISTRIBUTIONS", "load_space", "tune_space", "tune_train", "train_trial"]

#: search-space distributions of the YAML → their Tune function
DISTRIBUTIONS = ("uniform", "loguniform", "choice", "randint", "grid")
_TOP_KEYS = ("metric", "mode", "num_samples", "timesteps", "search", "scheduler", "seed",
             "eval_freq", "space")
_RUN_FILES = ("model.zip", "vecnormalize.pkl", "run.json", "eval/evaluations.npz")


def load_space(path: str | os.PathLike) -> dict[str, Any]:
    """Read and check a search-space YAML (module doc)."""
    from hsv_gym.yamlio import load_yaml

    p = Path(path)
    if not p.is_file():
        raise FileNotFoundError(f"search space {p} not found")
    doc = load_yaml(p, what="search space") or {}
    if not isinstance(doc, dict) or not isinstance(doc.get("space"), dict) \
            or not doc["space"]:
        raise ValueError(f"{p}: expected a mapping with a non-empty 'space' mapping")
    unknown = sorted(set(doc) - set(_TOP_KEYS))
    if unknown:
        raise ValueError(f"{p}: unknown key(s) {unknown}; allowed: {list(_TOP_KEYS)}")
    tune_space(doc["space"])  # fails here, naming the key, rather than in a trial
    return doc


def tune_space(space: Mapping[str, Any]) -> dict[str, Any]:
    """The YAML ``space`` → Tune's ``param_space`` (``{dist: args}`` → ``tune.<dist>``;
    a plain value stays constant)."""
    from ray import tune

    out: dict[str, Any] = {}
    for key, spec in space.items():
        if not isinstance(spec, dict):
            out[key] = spec
            continue
        if len(spec) != 1 or next(iter(spec)) not in DISTRIBUTIONS:
            raise ValueError(f"space.{key} = {spec!r}: expected one of "
                             f"{{{', '.join(DISTRIBUTIONS)}: ...}} or a constant")
        ((dist, args),) = spec.items()
        if dist in ("choice", "grid"):
            if not isinstance(args, list) or not args:
                raise ValueError(f"space.{key}.{dist}: expected a non-empty list")
            out[key] = tune.choice(args) if dist == "choice" else tune.grid_search(args)
            continue
        if not isinstance(args, list) or len(args) != 2:
            raise ValueError(f"space.{key}.{dist}: expected [low, high]")
        lo, hi = (float(a) for a in args)
        if not lo < hi or (dist == "loguniform" and lo <= 0):
            raise ValueError(f"space.{key}.{dist}: [{lo}, {hi}] is not a valid range")
        out[key] = {"uniform": tune.uniform, "loguniform": tune.loguniform,
                    "randint": lambda a, b: tune.randint(int(a), int(b))}[dist](lo, hi)
    return out


class _Reporter(threading.Thread):
    """Reports each new row of ``<run>/eval/evaluations.npz`` to Tune (module doc)."""

    def __init__(self, run_dir: Path, poll_s: float = 0.5) -> None:
        super().__init__(daemon=True)
        self.path = run_dir / "eval" / "evaluations.npz"
        self.poll_s = poll_s
        self.sent = 0
        self.best = -np.inf
        self.last = float("nan")
        self._stop_evt = threading.Event()

    def _rows(self) -> tuple[np.ndarray, np.ndarray] | None:
        try:
            with np.load(self.path) as z:
                return np.asarray(z["timesteps"]), np.asarray(z["results"])
        except Exception:  # noqa: BLE001 - not written yet, or being rewritten
            return None

    def flush(self) -> None:
        from ray import tune

        rows = self._rows()
        if rows is None:
            return
        ts, res = rows
        for i in range(self.sent, min(len(ts), len(res))):
            value = float(np.mean(res[i]))
            self.best, self.last = max(self.best, value), value
            tune.report({"eval_return": value, "best_eval_return": self.best,
                         "timesteps": int(ts[i]), "evaluations": i + 1})
            self.sent = i + 1

    def run(self) -> None:
        while not self._stop_evt.wait(self.poll_s):
            self.flush()

    def stop(self) -> None:
        self._stop_evt.set()
        self.join()
        self.flush()


def _entry(algo: str, env_id: str, path: str | None) -> dict[str, Any]:
    """The raw (YAML-valued) hyperparameter entry of ``env_id``."""
    from .train import HYPERPARAMS_DIR

    p = Path(path) if path is not None else HYPERPARAMS_DIR / f"{algo}.yml"
    if not p.is_file():
        raise FileNotFoundError(f"hyperparameter file {p} not found")
    from hsv_gym.yamlio import load_yaml

    data = load_yaml(p, what="hyperparameter file") or {}
    if not isinstance(data, dict):
        raise ValueError(f"{p}: top level must be a mapping of env ids, got "
                         f"{type(data).__name__}")
    if env_id not in data:
        raise ValueError(f"{p} has no entry for {env_id!r}; entries: {sorted(data)}")
    return dict(data[env_id])


def _write_entry(path: Path, env_id: str, entry: Mapping[str, Any]) -> Path:
    import yaml

    path.write_text(yaml.safe_dump({env_id: dict(entry)}, sort_keys=False))
    return path


def _check_space_keys(algo: str, env_id: str, path: str | None,
                      space: Mapping[str, Any]) -> None:
    """Refuse now a space key the hyperparameter entry would refuse in every trial."""
    from .train import load_hyperparams

    entry = _entry(algo, env_id, path)
    probe = {**entry, **{k: entry.get(k, 0) for k in space if k != "seed"}}
    with tempfile.TemporaryDirectory(prefix="hsv_gym_tune_") as tmp:
        load_hyperparams(algo, env_id, _write_entry(Path(tmp) / "hp.yml", env_id, probe))


def train_trial(params: Mapping[str, Any], *, setup: Mapping[str, Any], sink: Any,
                cache: Any = None) -> None:
    """The Tune trainable: one :func:`hsv_gym_agents.train.train` run (module doc);
    ``cache`` (:class:`hsv_gym.parallel.CacheFiles`) is installed first."""
    from ray import tune

    from hsv_gym.parallel import install_shipped

    from .train import train

    if cache is not None:
        install_shipped(cache, cache.digest)
    import numba

    # the native vector env splits its batch over numba's threads: as many as Ray reserved
    numba.set_num_threads(max(1, min(int(setup["cpus_per_trial"]), numba.get_num_threads())))
    params = dict(params)
    seed = int(params.pop("seed", setup["seed"]))
    entry = {**_entry(setup["algo"], setup["env_id"], setup["hyperparams"]), **params}
    with tempfile.TemporaryDirectory(prefix="hsv_gym_tune_") as tmp:
        run_dir = Path(tmp) / "run"
        hp = _write_entry(Path(tmp) / "hyperparams.yml", setup["env_id"], entry)
        reporter = _Reporter(run_dir)
        reporter.start()
        try:
            res = train(setup["algo"], setup["env_id"], run_dir, timesteps=setup["timesteps"],
                        seed=seed, config=setup["config"], hyperparams_file=str(hp),
                        env_kwargs=setup["env_kwargs"], eval_freq=setup["eval_freq"],
                        eval_preheat_s=setup["env_kwargs"].get("preheat_s"),
                        progress_bar=False, tensorboard=False)
        finally:
            reporter.stop()
        files = {n: (run_dir / n).read_bytes() for n in _RUN_FILES if (run_dir / n).is_file()}
        import ray

        ray.get(sink.put.remote(tune.get_context().get_trial_id(), files))
        tune.report({"eval_return": reporter.last,
                     "best_eval_return": reporter.best, "timesteps": res.timesteps,
                     "evaluations": reporter.sent, "train_wall_s": res.wall_s, "done": True})


def _sink_class():
    import ray

    @ray.remote(num_cpus=0)
    class FileSink:
        """Holds the trials' run files until the driver collects them."""

        def __init__(self) -> None:
            self.items: dict[str, dict[str, bytes]] = {}

        def put(self, name: str, files: dict[str, bytes]) -> None:
            self.items[name] = files

        def all(self) -> dict[str, dict[str, bytes]]:
            return self.items

    return FileSink


def tune_train(out: str | os.PathLike, algo: str, env_id: str, space: Mapping[str, Any], *,
               num_samples: int | None = None, timesteps: int | None = None,
               search: str | None = None, scheduler: str | None = None,
               config: Any = "paper", hyperparams_file: str | None = None,
               preheat_s: float | None = None, cpus_per_trial: float = 1.0,
               address: str | None = None, num_cpus: int | None = None) -> dict[str, Any]:
    """Run the search (module doc; ``space`` is :func:`load_space`'s document, the
    keyword arguments override its top-level keys) and write ``tune.json``,
    ``report.md`` and ``trials/<trial>/``. Returns ``{"best", "metric", "trials",
    "paths"}``."""
    from ray import tune

    from hsv_gym.parallel import config_artifacts, ray_session

    from .train import resolve_config

    cfg = resolve_config(config)
    metric = str(space.get("metric", "eval_return"))
    mode = str(space.get("mode", "max"))
    seed = int(space.get("seed", 0))
    search = search or str(space.get("search", "random"))
    sched = dict(space.get("scheduler") or {})
    sched_type = scheduler or str(sched.pop("type", "asha"))
    _check_space_keys(algo, env_id, hyperparams_file, space["space"])
    total = timesteps or space.get("timesteps")
    setup = {"algo": algo, "env_id": env_id, "config": cfg, "hyperparams": hyperparams_file,
             "timesteps": None if total is None else int(total), "seed": seed,
             "eval_freq": space.get("eval_freq"), "cpus_per_trial": cpus_per_trial,
             "env_kwargs": {} if preheat_s is None else {"preheat_s": preheat_s}}
    out_dir = Path(out).resolve()
    out_dir.mkdir(parents=True, exist_ok=True)
    with ray_session(address, num_cpus):
        import ray

        cache = config_artifacts(cfg, [env_id], setup["env_kwargs"])
        sink = _sink_class().remote()
        searcher = _search_alg(search, metric, mode, seed)
        # with_parameters puts setup and the artifacts into the object store once
        trainable = tune.with_parameters(train_trial, setup=setup, sink=sink, cache=cache)
        tuner = tune.Tuner(
            tune.with_resources(trainable, {"cpu": cpus_per_trial}),
            param_space=tune_space(space["space"]),
            tune_config=tune.TuneConfig(
                metric=metric, mode=mode, search_alg=searcher,
                scheduler=_scheduler(sched_type, sched),
                num_samples=int(num_samples or space.get("num_samples", 8))),
            run_config=tune.RunConfig(name="sweep", storage_path=str(out_dir / "tune"),
                                      verbose=1))
        grid = tuner.fit()
        files = ray.get(sink.all.remote())
    return _write_tune(out_dir, grid, files, metric, mode, setup)


def _search_alg(name: str, metric: str, mode: str, seed: int):
    from ray.tune.search import BasicVariantGenerator

    if name in ("random", "grid"):
        return BasicVariantGenerator(random_state=seed)
    if name == "optuna":
        from ray.tune.search.optuna import OptunaSearch

        return OptunaSearch(metric=metric, mode=mode, seed=seed)
    raise ValueError(f"search = {name!r}; allowed: random, grid, optuna")


def _scheduler(name: str, kwargs: Mapping[str, Any]):
    from ray.tune.schedulers import ASHAScheduler, FIFOScheduler

    if name == "asha":
        kw = {"grace_period": 2, "reduction_factor": 2, "max_t": 100, **kwargs}
        return ASHAScheduler(time_attr="evaluations", **kw)
    if name == "fifo":
        return FIFOScheduler()
    raise ValueError(f"scheduler = {name!r}; allowed: asha, fifo")


def _write_tune(out: Path, grid, files: Mapping[str, Mapping[str, bytes]], metric: str,
                mode: str, setup: Mapping[str, Any]) -> dict[str, Any]:
    from hsv_gym.jsonutil import to_jsonable

    rows: list[dict[str, Any]] = []
    for r in grid:
        name = str((r.metrics or {}).get("trial_id") or (Path(r.path).name if r.path else "?"))
        df = r.metrics_dataframe
        top = None
        if df is not None and metric in df and len(df):
            col = df[metric].astype(float)
            top = float(col.max() if mode == "max" else col.min())
        rows.append({"trial": name, "params": dict(r.config or {}),
                     "last": {k: (r.metrics or {}).get(k) for k in
                              ("eval_return", "timesteps", "evaluations", "done")},
                     "best": top, "error": None if r.error is None else str(r.error)})
    for name, fs in files.items():
        d = out / "trials" / name
        for rel, data in fs.items():
            (d / rel).parent.mkdir(parents=True, exist_ok=True)
            (d / rel).write_bytes(data)
    for row in rows:
        row["run_dir"] = (str(out / "trials" / row["trial"]) if row["trial"] in files
                          else None)
    ok = [r for r in rows if r["best"] is not None and np.isfinite(r["best"])]
    pick = (max if mode == "max" else min)(ok, key=lambda r: r["best"]) if ok else None
    best = {"trial": pick["trial"] if pick else None,
            "value": pick["best"] if pick else float("nan"),
            "params": pick["params"] if pick else {}, "run_dir": pick["run_dir"] if pick
            else None}
    doc = {"setup": {k: v for k, v in setup.items() if k != "config"},
           "config": getattr(setup["config"], "name", None), "metric": metric, "mode": mode,
           "best": best, "trials": rows}
    paths = {"tune": out / "tune.json", "report": out / "report.md"}
    paths["tune"].write_text(json.dumps(to_jsonable(doc), indent=1))
    lines = [f"# hsv_gym hyperparameter sweep: {setup['algo']} on {setup['env_id']}", "",
             f"{len(rows)} trials, metric `{metric}` ({mode}) = mean return of the periodic "
             f"deterministic evaluation on eval_v1; {setup['timesteps'] or 'entry'} env "
             "steps per trial.", "", "| trial | best | last | timesteps | params | run |",
             "|---|---|---|---|---|---|"]
    for r in sorted(rows, key=lambda r: -(r["best"] if r in ok else -np.inf)
                    * (1 if mode == "max" else -1)):
        b = "–" if r["best"] is None else f"{r['best']:.3f}"
        last = r["last"].get("eval_return")
        lv = "–" if last is None else f"{float(last):.3f}"
        lines.append(f"| {r['trial']} | {b} | {lv} | {r['last'].get('timesteps')} | "
                     f"{json.dumps(to_jsonable(r['params']))} | "
                     f"{'trials/' + r['trial'] if r['run_dir'] else 'stopped early'} |")
    paths["report"].write_text("\n".join(lines) + "\n")
    return {"best": best, "metric": metric, "trials": rows, "paths": paths}
