r"""Sweeps: controllers over an envelope grid, on the :mod:`hsv_gym.parallel` backends.

``hsv-gym sweep evaluate`` (:func:`sweep_evaluate`) plays one scenario per point of a
flight-condition grid (``mach=5:8:13,altitude_km=25:45:11``: 13 Mach numbers from 5 to 8
and 11 altitudes from 25 to 45 km, both ends included) with every controller — trained
policies and the baselines — and writes ``sweep.json`` (every episode's metrics, the grid,
the aggregates over the grid), ``report.md`` and ``heatmap.png`` (normalised M_y
oscillation RMS and return of each controller over the grid). One grid point is one
trial (:func:`eval_trial`): the scenario is the *template* (default: the first scenario of
``heldout_v1`` for the env family — the paper's Sec. VI.C step on SurfacePitch, the
Sec. VI.B α pulse on CoupledPitch) flown at that point, and the trial plays it with every
controller exactly as :func:`hsv_gym_agents.evaluate.evaluate_controllers` does for a
scenario set (same M_step normalisation, same metrics).

Trials run in this process (``backend="local"``) or as Ray tasks (``"ray"``); the policy
files and the ROM artifacts are shipped to the workers (:class:`PolicyFiles`,
:func:`hsv_gym.parallel.config_artifacts`), the results come back here and this process
writes every file, so a Ray run writes the same files as a local one and — the envs being
deterministic — the same per-episode numbers, bit for bit (``tests/test_ray.py``). Only
the timing fields (``meta.wall_s``, ``trials[*].worker``) differ.
"""

from __future__ import annotations

import contextlib
import hashlib
import math
import os
import tempfile
import time
from collections.abc import Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["GRID_KEYS", "parse_grid", "grid_points", "grid_scenarios", "sweep_template",
           "PolicyFiles", "EvalJob", "eval_trial", "sweep_evaluate", "write_sweep", "model_label",
           "plot_heatmaps"]

#: flight-condition keys a grid may vary (those of a scenario's ``flight``)
GRID_KEYS = ("mach", "altitude_km", "alpha_deg")


# ---------------------------------------------------------------------------- grid
def _number(text: str, what: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise ValueError(f"grid {what}: {text!r} is not a number") from None
    if not math.isfinite(v):
        raise ValueError(f"grid {what}: {text!r} is not finite")
    return v


def parse_grid(spec: str) -> dict[str, tuple[float, ...]]:
    """``"mach=5:8:13,altitude_km=25:45:11"`` → ``{"mach": (5.0, 5.25, ..., 8.0),
    "altitude_km": (25.0, 27.0, ..., 45.0)}``.

    Each comma-separated item is ``key=start:stop:n`` (``n`` ≥ 1 points from ``start`` to
    ``stop``, both included; ``numpy.linspace``) or ``key=value``; ``key`` is one of
    :data:`GRID_KEYS`, each at most once. Values are rounded to 12 significant digits so
    the scenario names are stable."""
    out: dict[str, tuple[float, ...]] = {}
    items = [s.strip() for s in str(spec).split(",") if s.strip()]
    if not items:
        raise ValueError("grid: empty; e.g. mach=5:8:13,altitude_km=25:45:11")
    for item in items:
        key, sep, rng = item.partition("=")
        key = key.strip()
        if not sep or key not in GRID_KEYS:
            raise ValueError(f"grid item {item!r}: expected KEY=START:STOP:N or KEY=VALUE "
                             f"with KEY in {list(GRID_KEYS)}")
        if key in out:
            raise ValueError(f"grid: {key} given twice")
        parts = rng.split(":")
        if len(parts) == 1:
            vals = [_number(parts[0], key)]
        elif len(parts) == 3:
            lo, hi = _number(parts[0], key), _number(parts[1], key)
            try:
                n = int(parts[2])
            except ValueError:
                raise ValueError(f"grid {key}: point count {parts[2]!r} is not an "
                                 "integer") from None
            if n < 1:
                raise ValueError(f"grid {key}: point count {n} must be >= 1")
            vals = list(np.linspace(lo, hi, n)) if n > 1 else [lo]
        else:
            raise ValueError(f"grid {key}={rng!r}: expected START:STOP:N or a single value")
        out[key] = tuple(float(f"{v:.12g}") for v in vals)
    return out


def grid_points(grid: Mapping[str, Sequence[float]]) -> list[dict[str, float]]:
    """Every point of the grid, the first key varying slowest."""
    keys = list(grid)
    return [dict(zip(keys, map(float, combo))) for combo in
            np.array(np.meshgrid(*[list(grid[k]) for k in keys], indexing="ij")
                     ).reshape(len(keys), -1).T]


def sweep_template(env_id: str, scenario_set: str = "heldout_v1", name: str | None = None,
                   preheat_s: float | None = None):
    """The scenario flown at every grid point: ``name`` from ``scenario_set`` (default its
    first scenario), with the set's pre-heat override ``preheat_s``."""
    from .scenarios import get_scenario_set

    scen = get_scenario_set(scenario_set, env_id, preheat_s=preheat_s)
    if name is None:
        return scen[0]
    for s in scen:
        if s.name == name:
            return s
    raise ValueError(f"scenario {name!r} is not in {scenario_set} for {env_id}; available: "
                     f"{[s.name for s in scen]}")


def _point_name(point: Mapping[str, float]) -> str:
    short = {"mach": "M", "altitude_km": "h", "alpha_deg": "a"}
    return "_".join(f"{short[k]}{v:g}" for k, v in point.items())


def grid_scenarios(template, grid: Mapping[str, Sequence[float]]) -> list:
    """The template scenario at every grid point (name ``M5_h25`` ..., tag ``sweep``)."""
    return [replace(template, name=_point_name(p), flight={**template.flight, **p},
                    tags=("sweep",)) for p in grid_points(grid)]


# ---------------------------------------------------------------------------- policies
_SB3_SIDE_FILES = ("vecnormalize.pkl", "run.json")


@dataclass(frozen=True)
class PolicyFiles:
    """A policy on disk as bytes, so that a worker without the driver's filesystem can
    load it: ``files`` maps a path relative to a root to the content; ``entry`` is the
    path :func:`hsv_gym_agents.rllib.load_controller` is given there.

    What is packed (:meth:`pack`; ``pretrained:<name>`` is its shipped folder): an SB3
    run directory → its ``model.zip``, ``vecnormalize.pkl`` and ``run.json``; an SB3
    checkpoint file → it, the ``*.pkl`` and ``run.json`` beside it and the run
    directory's ``vecnormalize.pkl``/``run.json`` one level up; an exported torch policy
    or an RLlib checkpoint directory → the whole directory."""

    label: str
    entry: str
    files: Mapping[str, bytes] = field(repr=False)
    digest: str = ""

    @classmethod
    def pack(cls, path: str | os.PathLike, label: str) -> PolicyFiles:
        from .rllib import policy_format

        if str(path).startswith("pretrained:"):  # a policy shipped with the package
            from .policy_io import pretrained_dir

            path = pretrained_dir(str(path))
        p = Path(path)
        if not p.exists():
            raise FileNotFoundError(f"policy {p} not found")
        fmt = policy_format(p)
        chosen: list[Path]
        if fmt in ("torch", "rllib") and p.is_dir():
            root, chosen = p, [f for f in sorted(p.rglob("*")) if f.is_file()]
        elif p.is_dir():  # SB3 run directory
            if not (p / "model.zip").is_file():
                raise FileNotFoundError(f"model file {p / 'model.zip'} not found (expected a "
                                        "model.zip from `hsv-gym train`)")
            root = p
            chosen = [p / "model.zip"] + [p / n for n in _SB3_SIDE_FILES]
        elif fmt == "torch":  # a lone exported policy file (+ its metadata)
            root, chosen = p.parent, [p, p.with_suffix(".json")]
        else:  # an SB3 checkpoint zip: the files load_policy looks up around it
            root = p.parent.parent
            chosen = ([p] + sorted(p.parent.glob("*.pkl")) + [p.parent / "run.json"]
                      + [root / n for n in _SB3_SIDE_FILES])
        files = {str(f.relative_to(root)): f.read_bytes() for f in dict.fromkeys(chosen)
                 if f.is_file()}
        entry = "." if p == root else str(p.relative_to(root))
        if entry != "." and entry not in files and p.is_file():
            raise FileNotFoundError(f"policy {p} not found")
        h = hashlib.sha256(entry.encode())
        for name in sorted(files):
            h.update(name.encode())
            h.update(hashlib.sha256(files[name]).digest())
        return cls(label, entry, files, h.hexdigest())

    def unpack(self, root: str | os.PathLike | None = None) -> Path:
        """Write the files under ``root`` (default: ``hsv_gym_policy_<digest>`` in the
        temp folder, shared by the processes of a machine; atomic writes, so concurrent
        workers unpacking the same policy do not see half-written files); returns the
        path to load."""
        from hsv_gym.cache import atomic_write_bytes

        base = Path(root) if root is not None else (
            Path(tempfile.gettempdir()) / f"hsv_gym_policy_{self.digest[:16]}")
        for name, data in self.files.items():
            target = (base / name).resolve()
            if base.resolve() not in target.parents:
                raise ValueError(f"policy file name {name!r} leaves its folder")
            if not (target.is_file() and target.read_bytes() == data):
                atomic_write_bytes(target, data)
        return base / self.entry


_LOADED: dict[str, Any] = {}


def _loaded_policy(pf: PolicyFiles) -> Any:
    """The controller of ``pf``, unpacked and loaded once per process."""
    if pf.digest not in _LOADED:
        from .rllib import load_controller

        _LOADED[pf.digest] = load_controller(pf.unpack(), name=pf.label)
    return _LOADED[pf.digest]


@contextmanager
def _threads(n: int, torch_too: bool) -> Iterator[None]:
    """Run the block on ``n`` threads of numba, BLAS/OpenMP (threadpoolctl) and, with
    ``torch_too``, torch: a trial is one env (a batch of one), which gains nothing from
    threads, and two processes each spinning two threads on two cores slow down several
    times over. The same setting in every process also means the same kernels, so the
    local loop and the Ray tasks (whose ``OMP_NUM_THREADS`` Ray sets) agree."""
    import numba
    from threadpoolctl import threadpool_limits  # type: ignore[import-untyped]

    old_numba = numba.get_num_threads()
    numba.set_num_threads(min(n, old_numba))
    old_torch = None
    if torch_too:
        import torch

        old_torch = torch.get_num_threads()
        torch.set_num_threads(n)
    try:
        with threadpool_limits(n):
            yield
    finally:
        numba.set_num_threads(old_numba)
        if old_torch is not None:
            import torch

            torch.set_num_threads(old_torch)


# ---------------------------------------------------------------------------- trials
@dataclass(frozen=True)
class EvalJob:
    """What every trial of an evaluation sweep shares (shipped once per sweep)."""

    env_id: str
    config: Any  # hsv_gym.config.HsvConfig
    baselines: tuple[str, ...]
    models: tuple[PolicyFiles, ...] = ()
    env_kwargs: Mapping[str, Any] = field(default_factory=dict)
    replay: bool = True
    #: numba, BLAS/OpenMP and torch threads while a trial runs (:func:`_threads`)
    threads: int = 1
    #: training grid the fixed baselines are designed on (``hsv-gym evaluate --design-grid``)
    design_grid: str = "train"
    #: training distribution the fixed baselines are designed for (``--training``)
    design_training: str = "train_v1"

    def baseline(self, name: str):
        """A fresh baseline controller of this job."""
        from .baselines import make_baseline

        return make_baseline(name, design_grid=self.design_grid,
                             training=self.design_training)


def eval_trial(job: EvalJob, scenario) -> dict[str, Any]:
    """One grid point: ``scenario`` with every controller of ``job`` → ``{"scenario",
    "flight", "m_step_nm", "episodes": [{"controller", "scenario", metric: value}],
    "wall_s", "cpu_s" (this process's CPU time), "worker"}`` (the baselines first, in
    ``job.baselines`` order, then the models). Baselines are made fresh per trial; a
    policy is loaded once per process."""
    from hsv_gym.parallel import worker_info

    from .evaluate import evaluate_controllers

    t0, c0 = time.perf_counter(), time.process_time()
    ctrls: dict[str, Any] = {n: job.baseline(n) for n in job.baselines}
    with _threads(job.threads, torch_too=bool(job.models)):
        for pf in job.models:
            ctrls[pf.label] = _loaded_policy(pf)
        results, m_steps = evaluate_controllers(ctrls, job.env_id, [scenario],
                                                config=job.config,
                                                env_kwargs=dict(job.env_kwargs),
                                                replay=job.replay)
    return {"scenario": scenario.name, "flight": dict(scenario.flight),
            "m_step_nm": m_steps[scenario.name],
            "episodes": [{"controller": r.controller, "scenario": r.scenario, **r.metrics}
                         for r in results],
            "wall_s": time.perf_counter() - t0, "cpu_s": time.process_time() - c0,
            "worker": worker_info()}


def sweep_evaluate(out: str | os.PathLike, env_id: str, grid: Mapping[str, Sequence[float]],
                   *, models: Sequence[str] = (), labels: Sequence[str] | None = None,
                   baselines: Sequence[str] = ("open_loop",), config: Any = "paper",
                   scenario_set: str = "heldout_v1", scenario: str | None = None,
                   preheat_s: float | None = None, env_kwargs: Mapping[str, Any] | None = None,
                   replay: bool = True, design_grid: str = "train",
                   design_training: str = "train_v1", backend: str = "local",
                   address: str | None = None, num_cpus: int | None = None,
                   verbose: bool = True) -> dict[str, Path]:
    """Run the evaluation sweep (module doc) and write its files into ``out``; returns
    their paths (``sweep``, ``report``, ``heatmap``). ``baselines`` are names of
    :data:`hsv_gym_agents.baselines.BASELINES` (``open_loop`` first: the report's
    reference); ``models`` policy paths (any format of
    :func:`hsv_gym_agents.rllib.load_controller`), labelled ``labels`` (default: the
    folder or file name)."""
    from hsv_gym.parallel import config_artifacts, map_trials, print_progress, ray_session

    from .train import config_label, resolve_config

    label = config_label(config)
    cfg = resolve_config(config)
    tmpl = sweep_template(env_id, scenario_set, scenario, preheat_s)
    scen = grid_scenarios(tmpl, grid)
    names = list(labels) if labels is not None else [model_label(m, i)
                                                    for i, m in enumerate(models)]
    if len(names) != len(models) or len(set(names)) != len(names) \
            or set(names) & set(baselines):
        raise ValueError(f"model labels {names} must be unique and differ from the "
                         f"baseline names {list(baselines)}")
    packed = tuple(PolicyFiles.pack(m, n) for m, n in zip(models, names))
    job = EvalJob(env_id, cfg, tuple(baselines), packed, dict(env_kwargs or {}), replay,
                  design_grid=design_grid, design_training=design_training)
    if verbose:
        print(f"sweep: {len(job.baselines) + len(packed)} controllers x {len(scen)} grid "
              f"points ({tmpl.name} on {env_id}) [{label['config']}], backend {backend}",
              flush=True)
    t0 = time.perf_counter()
    session = (ray_session(address, num_cpus, preload=(__name__,)) if backend == "ray"
               else contextlib.nullcontext())
    with session:  # the workers import this module while the artifacts are collected
        cache = None
        if backend == "ray":  # what a worker without this machine's cache needs
            _design_fixed_baselines(job, tmpl)
            cache = config_artifacts(cfg, [env_id], env_kwargs)
        trials = map_trials(eval_trial, scen, shared=job, backend=backend, cache=cache,
                            progress=print_progress("sweep") if verbose else None)
    meta = {"env_id": env_id, **label, "scenario_set": scenario_set, "template": tmpl.name,
            "preheat_override_s": preheat_s, "env_kwargs": dict(env_kwargs or {}),
            "replay": replay, "backend": backend, "wall_s": round(time.perf_counter() - t0, 3),
            "controllers": list(job.baselines) + names, "learned": names}
    return write_sweep(out, grid, trials, meta=meta, template=tmpl)


def _design_fixed_baselines(job: EvalJob, template) -> None:
    """Design the job's fixed baselines here (cached on disk with the config's hash), so
    that their grid designs travel with the artifacts instead of being redone on every
    worker."""
    from .train import make_env

    fixed = [n for n in job.baselines if getattr(job.baseline(n), "kind", "") == "fixed"]
    if not fixed:
        return
    kw = {**dict(job.env_kwargs), "config": job.config}
    if template.preheat_s is not None:
        kw["preheat_s"] = template.preheat_s
    env = make_env(job.env_id, **kw)
    try:
        for n in fixed:
            job.baseline(n).reset(env)
    finally:
        env.close()


def model_label(path: str | os.PathLike, i: int) -> str:
    """A policy's label: its folder name (a directory) or ``folder/stem`` (a file)."""
    p = Path(path)
    return (p.name if p.is_dir() else p.parent.name + "/" + p.stem) or f"model{i}"


# ---------------------------------------------------------------------------- report
def _episodes(trials: Sequence[Mapping[str, Any]]):
    from .evaluate import EpisodeResult

    return [EpisodeResult(e["controller"], e["scenario"],
                          {k: v for k, v in e.items() if k not in ("controller", "scenario")})
            for t in trials for e in t["episodes"]]


def _grid_field(trials: Sequence[Mapping[str, Any]], grid: Mapping[str, Sequence[float]],
                controller: str, metric: str) -> tuple[np.ndarray, np.ndarray]:
    """(values, terminated) on the grid's first two axes (a single axis: one row)."""
    keys = list(grid)[:2]
    shape = tuple(len(grid[k]) for k in keys) + ((1,) if len(keys) == 1 else ())
    val = np.full(shape, np.nan)
    term = np.zeros(shape, dtype=bool)
    for t in trials:
        idx = tuple(list(grid[k]).index(t["flight"][k]) for k in keys) + (
            (0,) if len(keys) == 1 else ())
        for e in t["episodes"]:
            if e["controller"] == controller:
                v = e.get(metric)
                val[idx] = np.nan if v is None else float(v)
                term[idx] = bool(e.get("terminated"))
    return val, term


def plot_heatmaps(path: str | os.PathLike, trials: Sequence[Mapping[str, Any]],
                  grid: Mapping[str, Sequence[float]], controllers: Sequence[str]) -> Path:
    """One row per controller, two panels: ``rms_moment_norm`` (M_y oscillation RMS /
    M_step) and ``return`` over the grid's first two axes; one colour scale per column
    (controllers compare at a glance); ``×`` marks terminated episodes."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    keys = list(grid)[:2]
    xs = np.asarray(grid[keys[0]], dtype=float)
    ys = np.asarray(grid[keys[1]], dtype=float) if len(keys) > 1 else np.zeros(1)
    metrics = (("rms_moment_norm", "M_y osc. RMS / M_step", "viridis"),
               ("return", "return", "magma"))
    fields = {(c, m): _grid_field(trials, grid, c, m) for c in controllers for m, _, _ in
              metrics}
    n = len(controllers)
    fig, axes = plt.subplots(n, 2, figsize=(10, 2.6 * n + 0.6), squeeze=False)

    def edges(v: np.ndarray) -> np.ndarray:
        if v.size == 1:
            return np.array([v[0] - 0.5, v[0] + 0.5])
        mid = 0.5 * (v[1:] + v[:-1])
        return np.concatenate([[2 * v[0] - mid[0]], mid, [2 * v[-1] - mid[-1]]])

    for j, (m, title, cmap) in enumerate(metrics):
        allv = np.concatenate([fields[(c, m)][0].ravel() for c in controllers])
        finite = allv[np.isfinite(allv)]
        vmin, vmax = (float(finite.min()), float(finite.max())) if finite.size else (0, 1)
        for i, c in enumerate(controllers):
            ax = axes[i, j]
            val, term = fields[(c, m)]
            im = ax.pcolormesh(edges(xs), edges(ys), val.T, cmap=cmap, vmin=vmin, vmax=vmax,
                               shading="flat")
            ti, tj = np.nonzero(term)
            if ti.size:
                ax.plot(xs[ti], ys[tj], "wx", ms=5)
            ax.set_title(f"{c}: {title}", fontsize=9)
            ax.set_xlabel(keys[0])
            if len(keys) > 1:
                ax.set_ylabel(keys[1])
            fig.colorbar(im, ax=ax)
    fig.tight_layout()
    out = Path(path)
    fig.savefig(out, dpi=100)
    plt.close(fig)
    return out


def write_sweep(out_dir: str | os.PathLike, grid: Mapping[str, Sequence[float]],
                trials: Sequence[Mapping[str, Any]], *, meta: Mapping[str, Any],
                template=None) -> dict[str, Path]:
    """Write ``sweep.json``, ``report.md`` and ``heatmap.png`` (module doc)."""
    import json

    from hsv_gym.jsonutil import to_jsonable

    from .evaluate import aggregate
    from .report import markdown_table

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    agg = aggregate(_episodes(trials))
    controllers = list(meta.get("controllers") or agg)
    paths = {"sweep": out / "sweep.json", "report": out / "report.md",
             "heatmap": out / "heatmap.png"}
    doc = {"meta": dict(meta), "grid": {k: list(v) for k, v in grid.items()},
           "template": None if template is None else template.as_dict(),
           "aggregate": agg, "trials": list(trials)}
    paths["sweep"].write_text(json.dumps(to_jsonable(doc), indent=1))
    plot_heatmaps(paths["heatmap"], trials, grid, controllers)
    n_pts = len(trials)
    axes = ", ".join(f"{k} {min(v):g}..{max(v):g} ({len(v)})" for k, v in grid.items())
    lines = [f"# hsv_gym sweep: {meta.get('env_id', '')}", "",
             f"Scenario `{meta.get('template')}` flown at {n_pts} grid points ({axes}), "
             f"config `{meta.get('config', '?')}` (hash `{meta.get('config_hash', '?')}`)"
             + (f", pre-heat override {meta['preheat_override_s']} s"
                if meta.get("preheat_override_s") else "")
             + f". Backend {meta.get('backend')}, {meta.get('wall_s')} s.", "",
             "Mean over the grid points [95 % t-interval]; columns as in `hsv-gym "
             "evaluate`'s report (RMS ratio: paired per point with the open-loop step).",
             "", markdown_table(agg, controllers), "", "## Worst grid point per controller",
             "", "| controller | max M_y osc. RMS / M_step | at | min return | at |",
             "|---|---|---|---|---|"]
    for c in controllers:
        eps = [(t["scenario"], e) for t in trials for e in t["episodes"]
               if e["controller"] == c]
        rms = [(e["rms_moment_norm"], s) for s, e in eps
               if e["rms_moment_norm"] is not None and np.isfinite(e["rms_moment_norm"])]
        ret = [(e["return"], s) for s, e in eps if np.isfinite(e["return"])]
        r_max = max(rms) if rms else (float("nan"), "–")
        r_min = min(ret) if ret else (float("nan"), "–")
        lines.append(f"| {c} | {r_max[0]:.2f} | {r_max[1]} | {r_min[0]:.2f} | {r_min[1]} |")
    lines += ["", "![heat map](heatmap.png)", ""]
    paths["report"].write_text("\n".join(lines))
    return paths
