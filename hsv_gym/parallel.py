"""Trial execution backends: the sequential local loop or Ray tasks, behind one call.

:func:`map_trials` runs ``fn`` over a list of independent trials (grid points of an
evaluation sweep, configurations of a ROM sweep, the cells of a benchmark grid) and returns
the results in trial order::

    from hsv_gym.parallel import map_trials

    results = map_trials(fn, trials)                          # in-process loop
    results = map_trials(fn, trials, backend="ray")           # local Ray, all cores
    results = map_trials(fn, trials, backend="ray", address="ray://head:10001")

``fn(trial)`` — or ``fn(shared, trial)`` when ``shared=`` is given — must be a module-level
function (or any object Ray's cloudpickle can ship) and return something picklable. With
``backend="ray"`` every trial is one Ray task of ``cpus_per_trial`` CPUs; ``fn`` and
``shared`` go into the object store once, not once per trial. The results come back to the
calling process (the driver), which writes every file: workers write nothing but the
cache files they receive (below), so no shared filesystem is assumed.

Ray instance
------------
:func:`ray_session` picks the instance: an already connected one (used, never shut
down); else ``address`` or ``$RAY_ADDRESS`` (a running cluster: ``ray start --head`` on
one machine, ``ray start --address=HEAD:6379`` on the others; the driver disconnects at
the end, the cluster keeps running); else a local instance with ``num_cpus`` (default: the
machine's cores) that is started for the call and stopped after it.

What is shipped to the workers
------------------------------
* ``fn`` and ``shared`` (cloudpickle through Ray's object store, once per call).
* The cached artifacts of the configuration (:class:`CacheFiles`): the ROM bundle and the
  envs' hyper-reduced panel and flux samples, as the exact bytes of their checksummed
  ``.npz`` data files and JSON manifests (:mod:`hsv_gym.cache`; no pickle — the ROM is
  arrays through :mod:`hsv_gym.serialize`). The object goes into the object store once;
  each node fetches it once, and each worker process writes it into *its* cache directory
  (``$HSV_GYM_CACHE`` or ``~/.cache/hsv_gym`` of that node) under the artifact's cache lock
  the first time it runs a trial, unless an identical artifact is already there (a
  single-machine run finds its own files). The envs then load them through the usual
  SHA-256-checked path: a worker never builds a ROM the driver has, and every worker uses
  bit-for-bit the driver's operators.
* Nothing else: the code is not shipped. Every node needs the same installation
  (``pip install 'hsv_gym[ray]'`` at the same version; a worker whose ``hsv_gym`` version
  differs from the driver's refuses the trial with a message saying so).

Determinism: a trial's result depends only on ``fn``, ``shared`` and the trial (the envs
are deterministic under their reset seeds, the artifacts are the driver's bytes), so the
Ray backend returns the same numbers as the local loop, bit for bit (``tests/test_ray.py``
checks it for evaluation trials). Threads: Ray runs a 1-CPU task with
``OMP_NUM_THREADS=1`` but leaves numba's and torch's thread counts at the machine's cores;
a trial function should pin them itself (as :func:`hsv_gym_agents.sweep.eval_trial`
does: numba, BLAS/OpenMP and torch on one thread), so that both backends run the same
kernels and concurrent trials do not oversubscribe the cores.
"""

from __future__ import annotations

import hashlib
import json
import os
import socket
import sys
import time
from collections.abc import Callable, Collection, Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

__all__ = ["BACKENDS", "CacheFiles", "map_trials", "ray_session", "require_ray",
           "ray_available", "collect_cache_files", "install_cache_files", "worker_info",
           "config_artifacts", "build_config_artifacts", "install_shipped", "print_progress"]

#: trial execution backends of :func:`map_trials`
BACKENDS = ("local", "ray")
_NO_SHARED = object()
_RAY_HINT = "install the optional dependency: pip install 'hsv_gym[ray]'"


# ---------------------------------------------------------------------------- Ray instance
def ray_available() -> bool:
    """Whether Ray can be imported (the ``ray`` extra)."""
    import importlib.util

    return importlib.util.find_spec("ray") is not None


def require_ray() -> Any:
    """The ``ray`` module; ``ImportError`` saying how to install it when it is missing."""
    try:
        import ray
    except ImportError as err:
        raise ImportError(f"the Ray backend needs Ray ({err}); {_RAY_HINT}, or use the "
                          "local backend (--backend local)") from None
    return ray


def _preload(modules: Sequence[str]) -> int:
    """Body of a preload task: import ``modules`` in this worker process."""
    import importlib

    for m in modules:
        importlib.import_module(m)
    return os.getpid()


@contextmanager
def ray_session(address: str | None = None, num_cpus: int | None = None,
                runtime_env: Mapping[str, Any] | None = None,
                preload: Sequence[str] = ()) -> Iterator[dict[str, Any]]:
    """Connect to (or start) the Ray instance of a call; yields ``{"address", "started",
    "num_cpus"}`` (see the module doc for the order of choice). ``num_cpus`` only sizes a
    local instance; ``runtime_env`` is passed to ``ray.init`` (e.g. ``{"env_vars": ...}``).
    ``preload``: modules every worker imports right away (one task per CPU, not waited
    for), so that their import overlaps with what the caller prepares before its trials.
    A local instance started here is stopped on exit; a cluster is only disconnected."""
    ray = require_ray()
    if ray.is_initialized():
        yield {"address": "connected", "started": False,
               "num_cpus": int(ray.cluster_resources().get("CPU", 0))}
        return
    addr = address or os.environ.get("RAY_ADDRESS") or None
    kw: dict[str, Any] = {"include_dashboard": False, "log_to_driver": True,
                          "configure_logging": True, "logging_level": "warning"}
    if runtime_env:
        kw["runtime_env"] = dict(runtime_env)
    if addr and addr != "local":
        ray.init(address=addr, **kw)
        started = False
    else:
        n = int(num_cpus or os.cpu_count() or 1)
        if n < 1:
            raise ValueError(f"num_cpus = {num_cpus} must be >= 1")
        # address="local": a new instance even when $RAY_ADDRESS names a cluster.
        # worker_niceness 0: Ray starts workers at niceness 15 by default, so on a machine
        # shared with other (even niced) jobs the trials would run far slower than the
        # same trials in the local loop; a local instance is this command's own.
        ray.init(address="local", num_cpus=n, _system_config={"worker_niceness": 0}, **kw)
        started = True
    try:
        cpus = int(ray.cluster_resources().get("CPU", 0))
        if preload:
            task = ray.remote(num_cpus=1, max_retries=0)(_preload)
            for _ in range(cpus):
                task.remote(tuple(preload))
        yield {"address": addr or "local", "started": started, "num_cpus": cpus}
    finally:
        ray.shutdown()


# ---------------------------------------------------------------------------- artifacts
@dataclass(frozen=True)
class CacheFiles:
    """The cached artifacts of one configuration as bytes: ``files`` maps a file name in
    the cache root (``rom_<name>_<hash>_v5.npz``, its ``.json`` manifest, ...) to its
    content; ``digest`` identifies the set (SHA-256 over names and manifests)."""

    config_hash: str
    files: Mapping[str, bytes] = field(repr=False)
    digest: str = ""

    @property
    def names(self) -> list[str]:
        return sorted(n for n in self.files if n.endswith(".npz"))

    @property
    def size_bytes(self) -> int:
        return sum(len(b) for b in self.files.values())


def _manifests(root: Path) -> Iterator[tuple[Path, dict[str, Any]]]:
    from hsv_gym.cache import CACHE_FORMAT

    for mpath in sorted(root.glob("*.json")):
        try:
            m = json.loads(mpath.read_bytes())
        except (OSError, ValueError):
            continue
        if isinstance(m, dict) and m.get("format") == CACHE_FORMAT:
            yield mpath, m


def collect_cache_files(config_hash: str, root: str | Path | None = None,
                        used: Collection[str] | None = None) -> CacheFiles:
    """The artifacts in the cache root whose manifest key names ``config_hash`` (the ROM
    and what is built from it), data file and manifest, as :class:`CacheFiles`.

    ``used``: data file names known to be current (those this process used); an artifact
    of a *kind* (``rom``, ``ecsw``, ...) one of them has is shipped only if it is among
    them, so stale versions a format change left in the cache stay behind, while kinds
    this process did not touch (e.g. baseline designs made in an earlier run) go along."""
    from hsv_gym.cache import cache_dir

    base = cache_dir() if root is None else Path(root)
    found = []
    for mpath, m in _manifests(base) if base.is_dir() else ():
        key = m.get("key")
        data = base / str(m.get("data_file", ""))
        if isinstance(key, dict) and key.get("config_hash") == config_hash \
                and data.parent == base and data.is_file():
            found.append((mpath, data, m.get("kind")))
    if used is not None:
        kinds = {kind for _, data, kind in found if data.name in used}
        found = [f for f in found if f[2] not in kinds or f[1].name in used]
    files: dict[str, bytes] = {}
    h = hashlib.sha256()
    for mpath, data, _ in found:
        manifest = mpath.read_bytes()
        files[data.name] = data.read_bytes()
        files[mpath.name] = manifest
        h.update(mpath.name.encode())
        h.update(manifest)
    return CacheFiles(config_hash, files, h.hexdigest())


def _check_name(name: str) -> None:
    if not name or Path(name).name != name or name.startswith(".") \
            or not name.endswith((".npz", ".json")):
        raise ValueError(f"shipped cache file name {name!r}: expected a plain "
                         "<stem>.npz / <stem>.json name")


def _same_file(mpath: Path, manifest: bytes, data: Path, size: int) -> bool:
    """The artifact is there: the same manifest bytes (its SHA-256 of the data file
    included) and a data file of the manifest's size."""
    try:
        return mpath.read_bytes() == manifest and data.stat().st_size == size
    except OSError:
        return False


def install_cache_files(cache: CacheFiles, root: str | Path | None = None
                        ) -> dict[str, list[str]]:
    """Write ``cache`` into the cache root (default :func:`hsv_gym.cache.cache_dir`).

    An artifact whose manifest is already there byte for byte is left alone
    (``"present"``); otherwise its data file and then its manifest are written atomically
    under the artifact's cache lock (``"written"``), as :func:`hsv_gym.cache.save_artifact`
    orders them, so a concurrent reader never takes a half-written artifact for a whole
    one. Returns ``{"written": [...], "present": [...]}`` (data file names)."""
    from filelock import FileLock

    from hsv_gym.cache import atomic_write_bytes, cache_dir, lock_path, manifest_path

    base = cache_dir(create=True) if root is None else Path(root)
    base.mkdir(parents=True, exist_ok=True)
    out: dict[str, list[str]] = {"written": [], "present": []}
    for name in cache.names:
        mname = manifest_path(name).name
        for n in (name, mname):
            _check_name(n)
        if mname not in cache.files:
            raise ValueError(f"shipped cache file {name!r} comes without its manifest")
        data, mpath = base / name, base / mname
        if _same_file(mpath, cache.files[mname], data, len(cache.files[name])):
            out["present"].append(name)
            continue
        with FileLock(str(lock_path(data))):
            if _same_file(mpath, cache.files[mname], data, len(cache.files[name])):
                out["present"].append(name)
                continue
            atomic_write_bytes(data, cache.files[name])
            atomic_write_bytes(mpath, cache.files[mname])
        out["written"].append(name)
    return out


def config_artifacts(cfg: Any, env_ids: Sequence[str] = (),
                     env_kwargs: Mapping[str, Any] | None = None) -> CacheFiles:
    """The :class:`CacheFiles` a worker needs to run ``env_ids`` on ``cfg``: the ROM (built
    here once if it is not cached) and whatever the envs build from it on first use (one
    env of each id is made and closed here, so their samples are cached too); of a kind
    this process has used (:func:`hsv_gym.cache.used_artifacts`), only the files it used,
    not stale versions left in the cache (:func:`collect_cache_files`)."""
    from hsv_gym.config import HsvConfig, config_hash, load_config
    from hsv_gym.rom.bundle import load_or_build

    cfg = cfg if isinstance(cfg, HsvConfig) else load_config(cfg)
    load_or_build(cfg)
    if env_ids:
        import gymnasium as gym

        import hsv_gym.envs  # noqa: F401  (registers the ids)

        for env_id in env_ids:
            gym.make(env_id, config=cfg, **dict(env_kwargs or {})).close()
    return collect_cache_files(config_hash(cfg), used=_used_names(cfg))


def _used_names(cfg: Any) -> set[str]:
    """Data file names of the artifacts this process used, and of ``cfg``'s ROM."""
    from hsv_gym.cache import used_artifacts
    from hsv_gym.rom.bundle import artifact_path

    return {p.name for p in used_artifacts()} | {artifact_path(cfg).name}


def build_config_artifacts(cfg: Any, *, env_samples: bool = True, force: bool = False
                           ) -> dict[str, Any]:
    """One trial of a ROM sweep (``hsv-gym sweep rom``): build (or load) the ROM of
    ``cfg`` in this process's cache and, with ``env_samples``, the envs' hyper-reduced
    panel sample and DEIM flux sample; returns ``{"config", "config_hash", "build_s",
    "info", "artifacts": CacheFiles, "worker"}`` so that the driver can install the files
    in its own cache."""
    from hsv_gym.config import HsvConfig, config_hash, load_config
    from hsv_gym.hyperreduction import load_or_build as load_hr
    from hsv_gym.hyperreduction import load_or_build_flux_sample
    from hsv_gym.rom.bundle import load_or_build

    cfg = cfg if isinstance(cfg, HsvConfig) else load_config(cfg)
    t0 = time.perf_counter()
    bundle = load_or_build(cfg, force=force, progress=False)
    if env_samples:
        load_hr(bundle, rebuild=force)
        load_or_build_flux_sample(bundle, rebuild=force)
    key = config_hash(cfg)
    info = {k: bundle.info.get(k) for k in ("build_time_s", "kriging")}
    return {"config": cfg.name, "config_hash": key, "build_s": time.perf_counter() - t0,
            "n_modes": bundle.n_modes, "info": info,
            "artifacts": collect_cache_files(key, used=_used_names(cfg)),
            "worker": worker_info()}


# ---------------------------------------------------------------------------- workers
_INSTALLED: dict[str, dict[str, list[str]]] = {}


def worker_info() -> dict[str, Any]:
    """Where this code runs: host, pid, cache root and what :func:`map_trials` installed
    into it in this process (digest → ``{"written", "present"}``)."""
    from hsv_gym._version import __version__
    from hsv_gym.cache import cache_dir

    return {"host": socket.gethostname(), "pid": os.getpid(), "cache_dir": str(cache_dir()),
            "hsv_gym_version": __version__, "installed": dict(_INSTALLED)}


def install_shipped(ref: Any, digest: str | None) -> None:
    """Install shipped artifacts (an object ref of :class:`CacheFiles`, or the object)
    once per process: a process that already installed ``digest`` does not fetch the
    object again. Used by :func:`map_trials`'s tasks and by RLlib env runners
    (:func:`hsv_gym_agents.rllib.make_rllib_env`)."""
    if digest is None or digest in _INSTALLED:
        return
    if isinstance(ref, CacheFiles):
        cache = ref
    else:
        import ray

        cache = ray.get(ref)
    _INSTALLED[digest] = install_cache_files(cache)


def _run_remote(fn: Callable[..., Any], has_shared: bool, shared: Any, trial: Any,
                cache_ref: list[Any], digest: str | None, driver_version: str) -> Any:
    """Body of one Ray task (see :func:`map_trials`)."""
    from hsv_gym._version import __version__

    if __version__ != driver_version:
        raise RuntimeError(f"hsv_gym {__version__} on worker {socket.gethostname()} but "
                           f"{driver_version} on the driver: install the same version on "
                           "every node")
    install_shipped(cache_ref[0], digest)  # in a list: Ray leaves the ref unresolved
    return fn(shared, trial) if has_shared else fn(trial)


def map_trials(fn: Callable[..., Any], trials: Sequence[Any], *, shared: Any = _NO_SHARED,
               backend: str = "local", address: str | None = None,
               num_cpus: int | None = None, cpus_per_trial: float = 1.0,
               cache: CacheFiles | None = None,
               runtime_env: Mapping[str, Any] | None = None,
               progress: Callable[[int, int], None] | None = None) -> list[Any]:
    """``[fn(t) for t in trials]`` (``fn(shared, t)`` with ``shared``) on ``backend``.

    Parameters
    ----------
    fn : module-level function of one trial (two arguments with ``shared``)
    trials : the trials (picklable for Ray; each is sent with its own task)
    shared : an object every trial needs (put into the object store once)
    backend : ``"local"`` (this process, in order) or ``"ray"`` (one task per trial)
    address, num_cpus, runtime_env : the Ray instance (:func:`ray_session`)
    cpus_per_trial : CPUs Ray reserves per task (1: as many concurrent trials as CPUs)
    cache : artifacts installed in each worker's cache before its first trial
        (:func:`config_artifacts`); ignored by the local backend (the files are here)
    progress : ``progress(done, total)`` after each finished trial

    Returns the results in the order of ``trials``. The first trial that raises stops the
    call: the other tasks are cancelled and its exception is re-raised here (Ray's
    ``RayTaskError`` is also an instance of the original exception class).
    """
    if backend not in BACKENDS:
        raise ValueError(f"backend = {backend!r}; allowed: {list(BACKENDS)}")
    trials = list(trials)
    total = len(trials)
    if backend == "local":
        out = []
        for i, t in enumerate(trials):
            out.append(fn(t) if shared is _NO_SHARED else fn(shared, t))
            if progress is not None:
                progress(i + 1, total)
        return out
    if not total:
        return []
    from hsv_gym._version import __version__

    ray = require_ray()
    with ray_session(address, num_cpus, runtime_env):
        task = ray.remote(num_cpus=cpus_per_trial, max_retries=0)(_run_remote)
        fn_ref = ray.put(fn)
        has_shared = shared is not _NO_SHARED
        shared_ref = ray.put(shared) if has_shared else None
        cache_ref = [ray.put(cache)] if cache is not None and cache.files else [None]
        digest = cache.digest if cache is not None and cache.files else None
        refs = [task.remote(fn_ref, has_shared, shared_ref, t, cache_ref, digest,
                            __version__)
                for t in trials]
        index = {r: i for i, r in enumerate(refs)}
        results: list[Any] = [None] * total
        pending = list(refs)
        try:
            while pending:
                done, pending = ray.wait(pending, num_returns=1)
                for r in done:
                    results[index[r]] = ray.get(r)
                if progress is not None:
                    progress(total - len(pending), total)
        except BaseException:
            for r in pending:
                ray.cancel(r, force=True)
            raise
        return results


def print_progress(label: str, every_s: float = 2.0) -> Callable[[int, int], None]:
    """A ``progress`` callback of :func:`map_trials` printing ``label: done/total trials``
    lines to stderr (at most one per ``every_s`` seconds, and the last)."""
    t0 = time.perf_counter()
    last = [-every_s]

    def report(done: int, total: int) -> None:
        now = time.perf_counter() - t0
        if done == total or now - last[0] >= every_s:
            last[0] = now
            print(f"{label}: {done}/{total} trials ({now:.1f} s)", file=sys.stderr,
                  flush=True)

    return report
