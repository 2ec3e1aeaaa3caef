"""On-disk cache of offline artifacts (ROM bundles, hyper-reduction samples).

Layout and format (cache format :data:`CACHE_FORMAT`)
----------------------------------------------------
* Root: :func:`cache_dir` — ``$HSV_GYM_CACHE`` if set, else ``~/.cache/hsv_gym``.
* An artifact is two files side by side: ``<stem>.npz``, the named numpy arrays written by
  ``numpy.savez``, and ``<stem>.json``, its manifest: ``format`` (:data:`CACHE_FORMAT`),
  ``kind`` (what the artifact is, e.g. ``"rom"``), ``key`` (what it was built from: the
  config hash, the builder's version ...), ``package_version``, ``size_bytes`` and
  ``sha256`` of the ``.npz`` file, the name/dtype/shape of every array and the caller's
  JSON ``metadata``. Objects (e.g. the ROM bundle) become arrays through
  :mod:`hsv_gym.serialize`.
* No pickle anywhere: the ``.npz`` is read with ``allow_pickle=False``, the manifest is
  JSON, and a class named in a serialised object tree must live in the ``hsv_gym``
  package. Loading never imports or executes anything from the cache directory.
* :func:`load_artifact` checks, in this order, before using any byte: manifest present
  and JSON, cache format, kind and key (a foreign file is refused), data file present,
  its size (truncation) and SHA-256 (corruption), then the arrays against the manifest.
  Every failure is an :class:`ArtifactError` with a one-line reason.
* Writes are atomic (temporary file in the destination folder + :func:`os.replace`); the
  data file is written first and the manifest last, so a half-finished artifact is never
  taken for a complete one.
* :func:`cached_build` is the load-or-build entry point: a valid artifact is loaded; else
  an exclusive file lock (``filelock``; ``.<stem>.npz.lock`` beside the artifact) is
  taken, the artifact is looked up again (another process may just have written it) and
  only then built and written. Two processes needing the same missing artifact therefore
  build it once; the other waits and loads it. A truncated, corrupted, foreign or
  undecodable artifact is reported in one line (a :class:`CacheWarning`) and rebuilt.
* :func:`list_artifacts` (and ``hsv-gym info``) report every file under the root,
  whatever its format (hidden files — the locks — and ``*.tmp`` files are skipped).

A new :data:`CACHE_FORMAT` (or a builder's own version, part of its file names) simply
leaves the older files unused; nothing is deleted.

Example
-------
>>> import numpy as np
>>> from hsv_gym.cache import cache_dir, load_artifact, save_artifact
>>> p = save_artifact(cache_dir() / "demo.npz", {"phi": np.eye(3)}, {"units": "m"})
>>> arrays, meta = load_artifact(p)
"""

from __future__ import annotations

import hashlib
import io
import json
import logging
import math
import os
import sys
import tempfile
import time
import warnings
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TypeVar

import numpy as np

__all__ = [
    "CACHE_ENV_VAR",
    "CACHE_FORMAT",
    "ArtifactError",
    "ArtifactMissing",
    "CacheWarning",
    "ArtifactInfo",
    "cache_dir",
    "manifest_path",
    "lock_path",
    "atomic_write_bytes",
    "save_artifact",
    "load_artifact",
    "cached_build",
    "stderr_line",
    "list_artifacts",
    "used_artifacts",
]

#: Environment variable that overrides the cache root.
CACHE_ENV_VAR = "HSV_GYM_CACHE"
#: version of the on-disk layout (npz + JSON manifest); 1 was the pickled ROM bundle
CACHE_FORMAT = 2
_MAX_MANIFEST_BYTES = 16 << 20
_log = logging.getLogger("hsv_gym.cache")
T = TypeVar("T")
#: data files of the artifacts this process loaded or saved (:func:`used_artifacts`)
_USED: set[Path] = set()


class CacheWarning(UserWarning):
    """A cached artifact was unusable (truncated, corrupted, foreign, stale) and is rebuilt,
    or the cache could not be written."""


class ArtifactError(Exception):
    """An artifact cannot be used; ``reason`` is a one-line explanation."""

    def __init__(self, path: str | Path, reason: str) -> None:
        self.path = Path(path)
        self.reason = " ".join(str(reason).split())
        super().__init__(f"{self.path}: {self.reason}")


class ArtifactMissing(ArtifactError):
    """Neither the data file nor the manifest of an artifact exists (a plain cache miss)."""


def cache_dir(create: bool = False) -> Path:
    """Cache root: ``$HSV_GYM_CACHE`` if set (and non-empty), else ``~/.cache/hsv_gym``.

    The folder is created only when ``create=True`` (looking up the path has no side
    effect, so ``hsv-gym info`` can report it without writing anything).
    """
    env = os.environ.get(CACHE_ENV_VAR, "").strip()
    root = Path(env).expanduser() if env else Path.home() / ".cache" / "hsv_gym"
    if root.exists() and not root.is_dir():
        what = f"${CACHE_ENV_VAR} = {env!r}" if env else f"the cache folder {root}"
        raise ValueError(f"{what} is not a directory; point ${CACHE_ENV_VAR} at a folder "
                         "(it is created when missing)")
    if create:
        root.mkdir(parents=True, exist_ok=True)
    return root


def atomic_write_bytes(path: str | Path, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically (temp file in the same folder + os.replace).

    Parent folders are created. On any error the temporary file is removed and the
    previous content of ``path`` (if any) is left untouched.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise
    return path


def manifest_path(path: str | Path) -> Path:
    """The JSON manifest beside an artifact's data file (``x.npz`` -> ``x.json``)."""
    return Path(path).with_suffix(".json")


def lock_path(path: str | Path) -> Path:
    """The lock file of an artifact (hidden, beside it: ``.x.npz.lock``)."""
    path = Path(path)
    return path.parent / f".{path.name}.lock"


def _jsonable_key(key: Mapping[str, Any] | None) -> dict[str, Any]:
    return json.loads(json.dumps(dict(key or {}), sort_keys=True))


def save_artifact(path: str | Path, arrays: Mapping[str, Any],
                  metadata: Mapping[str, Any] | None = None, *, kind: str = "artifact",
                  key: Mapping[str, Any] | None = None) -> Path:
    """Save numpy arrays as ``path`` (``.npz``) plus its JSON manifest, atomically.

    Parameters
    ----------
    path : data file, conventionally ``<stem>.npz``; the manifest is
        :func:`manifest_path` (``<stem>.json``)
    arrays : name -> array-like of a numeric, boolean or string dtype (object arrays are
        rejected because they would need pickle to load)
    metadata : JSON-serialisable dict stored in the manifest (units, build report ...)
    kind : what the artifact is (checked on load)
    key : JSON-serialisable dict of what it was built from (config hash, versions ...;
        checked on load: an artifact with another key is foreign)

    Returns ``path``. The data file is written before the manifest.
    """
    from hsv_gym._version import __version__

    path = Path(path)
    if path.suffix != ".npz":
        raise ValueError(f"artifact data file {path.name!r} must end in .npz")
    out: dict[str, np.ndarray] = {}
    for name, val in arrays.items():
        arr = np.asarray(val)
        if arr.dtype.hasobject:
            raise TypeError(f"artifact array {name!r} has dtype object; store numeric or "
                            "string arrays only (no pickle in the cache)")
        out[name] = arr
    try:
        meta_json = json.loads(json.dumps(dict(metadata or {}), sort_keys=True,
                                          allow_nan=True))
        key_json = _jsonable_key(key)
    except TypeError as err:
        raise TypeError(f"artifact metadata and key must be JSON-serialisable: {err}") \
            from None
    buf = io.BytesIO()
    np.savez(buf, **out)  # type: ignore[arg-type]  # numpy's stub: **kwds vs allow_pickle
    data = buf.getvalue()
    manifest = {
        "format": CACHE_FORMAT, "kind": str(kind), "key": key_json,
        "package_version": __version__, "data_file": path.name, "size_bytes": len(data),
        "sha256": hashlib.sha256(data).hexdigest(),
        "arrays": {n: {"dtype": a.dtype.str, "shape": list(a.shape)} for n, a in out.items()},
        "metadata": meta_json, "created_unix": time.time(),
    }
    atomic_write_bytes(path, data)
    atomic_write_bytes(manifest_path(path),
                       json.dumps(manifest, sort_keys=True, indent=1, allow_nan=True).encode())
    _USED.add(path.resolve())
    return path


def _read_bounded(path: Path, size: int) -> bytes:
    """The bytes of the regular file ``path`` (``size`` from its stat), read no further
    than ``size`` + 1 bytes: a file that grows while read is not read without end."""
    with open(path, "rb") as fh:
        return fh.read(size + 1)


def _regular(path: Path, artifact: Path, what: str) -> os.stat_result:
    """``path``'s stat (symlinks followed) when it is a regular file; ArtifactError for a
    FIFO, a device (a link to /dev/zero), a socket or a folder, which are never opened."""
    import stat

    st = path.stat()
    if not stat.S_ISREG(st.st_mode):
        raise ArtifactError(artifact, f"{what} {path.name} is not a regular file (a FIFO, "
                            "device, socket or folder): not read")
    return st


def _read_manifest(path: Path) -> dict[str, Any]:
    mpath = manifest_path(path)
    try:
        size = _regular(mpath, path, "manifest").st_size
    except FileNotFoundError:
        if path.exists():
            raise ArtifactError(path, f"has no manifest ({mpath.name}): incomplete write or "
                                "not written by this cache") from None
        raise ArtifactMissing(path, "not cached") from None
    if size > _MAX_MANIFEST_BYTES:
        raise ArtifactError(path, f"manifest {mpath.name} is {size} bytes (not a manifest)")
    try:
        manifest = json.loads(_read_bounded(mpath, size))
    except (OSError, ValueError) as err:
        raise ArtifactError(path, f"manifest {mpath.name} unreadable "
                            f"({type(err).__name__})") from None
    if not isinstance(manifest, dict):
        raise ArtifactError(path, f"manifest {mpath.name} is not a JSON object")
    return manifest


def load_artifact(path: str | Path, *, kind: str | None = None,
                  key: Mapping[str, Any] | None = None
                  ) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    """Load an artifact written by :func:`save_artifact` → ``(arrays, metadata)``.

    ``kind``/``key`` (when given) must equal the manifest's. The data file is read whole,
    its size and SHA-256 checked against the manifest before it is parsed, and parsed with
    ``allow_pickle=False``; the arrays must match the manifest's names, dtypes and shapes.
    Raises :class:`ArtifactMissing` (nothing cached) or :class:`ArtifactError` (one-line
    ``reason``: truncated, corrupted, foreign, other format ...).
    """
    path = Path(path)
    m = _read_manifest(path)
    if m.get("format") != CACHE_FORMAT:
        raise ArtifactError(path, f"is in cache format {m.get('format')!r}, expected "
                            f"{CACHE_FORMAT}")
    if kind is not None and m.get("kind") != kind:
        raise ArtifactError(path, f"is a foreign file: kind {m.get('kind')!r}, expected "
                            f"{kind!r}")
    if key is not None and m.get("key") != _jsonable_key(key):
        raise ArtifactError(path, f"is a foreign file: built for {m.get('key')!r}, "
                            f"expected {_jsonable_key(key)!r}")
    if m.get("data_file") != path.name:
        raise ArtifactError(path, f"is a foreign file: manifest describes "
                            f"{m.get('data_file')!r}")
    try:
        size = _regular(path, path, "data file").st_size
        if size != m.get("size_bytes"):
            raise ArtifactError(path, f"is truncated or resized: {size} bytes, manifest "
                                f"says {m.get('size_bytes')}")
        data = _read_bounded(path, size)
    except FileNotFoundError:
        raise ArtifactError(path, "data file missing (manifest present)") from None
    except OSError as err:
        raise ArtifactError(path, f"unreadable ({type(err).__name__}: {err})") from None
    if len(data) != m.get("size_bytes"):
        raise ArtifactError(path, f"is truncated or resized: {len(data)} bytes, manifest "
                            f"says {m.get('size_bytes')}")
    digest = hashlib.sha256(data).hexdigest()
    if digest != m.get("sha256"):
        raise ArtifactError(path, f"is corrupted: sha256 {digest[:12]}... differs from the "
                            f"manifest's {str(m.get('sha256'))[:12]}...")
    try:
        with np.load(io.BytesIO(data), allow_pickle=False) as npz:
            arrays = {k: npz[k] for k in npz.files}
    except Exception as err:  # noqa: BLE001 - any parse failure means "unusable"
        raise ArtifactError(path, f"unreadable npz ({type(err).__name__}: {err})") from None
    spec = m.get("arrays")
    got = {n: {"dtype": a.dtype.str, "shape": list(a.shape)} for n, a in arrays.items()}
    if got != spec:
        raise ArtifactError(path, "arrays differ from the manifest (names, dtypes or shapes)")
    meta = m.get("metadata", {})
    _USED.add(path.resolve())
    return arrays, meta if isinstance(meta, dict) else {}


def used_artifacts() -> list[Path]:
    """Data files of the artifacts this process has loaded or saved so far (resolved
    paths, sorted): what a worker elsewhere needs to repeat this process's work
    (:func:`hsv_gym.parallel.config_artifacts` ships them)."""
    return sorted(_USED)


def _one_line(err: BaseException) -> str:
    return " ".join(f"{type(err).__name__}: {err}".split())[:300]


def cached_build(path: str | Path, *, kind: str, key: Mapping[str, Any],
                 build: Callable[[], T],
                 encode: Callable[[T], tuple[Mapping[str, Any], Mapping[str, Any]]],
                 decode: Callable[[dict[str, np.ndarray], dict[str, Any]], T],
                 rebuild: bool = False, timeout: float = -1.0,
                 announce: Callable[[str], None] | None = None,
                 heartbeat_s: float = 60.0) -> T:
    """Load the artifact at ``path`` or build it once, across processes.

    1. Unless ``rebuild``: :func:`load_artifact` (``kind``, ``key``) + ``decode(arrays,
       metadata)``; returned when both succeed.
    2. Otherwise take the artifact's exclusive lock (:func:`lock_path`; waits up to
       ``timeout`` s, negative = indefinitely; ``announce`` gets one line when another
       process holds it, then one every ``heartbeat_s`` s of waiting with the time
       waited, so a long wait never looks like a hang), look the artifact up again (the
       other process may have just written it: loaded, not rebuilt), else ``build()``,
       ``encode(obj) -> (arrays, metadata)``, :func:`save_artifact` and return the built
       object.

    An artifact that exists but cannot be used (truncated, corrupted, foreign, other
    format, ``decode`` failing) is reported as one :class:`CacheWarning` line before it is
    rebuilt; a plain miss is silent. When the cache folder cannot be written the object is
    built, returned and not cached (one :class:`CacheWarning`).
    """
    from filelock import FileLock, Timeout

    if not heartbeat_s > 0:
        raise ValueError(f"heartbeat_s = {heartbeat_s!r} must be > 0")
    path = Path(path)

    def attempt() -> tuple[list[T], str | None]:
        """([decoded object] or [], reason it is unusable or None for a plain miss)."""
        try:
            arrays, meta = load_artifact(path, kind=kind, key=key)
        except ArtifactMissing:
            return [], None
        except ArtifactError as err:
            return [], err.reason
        try:
            return [decode(arrays, meta)], None
        except Exception as err:  # noqa: BLE001 - any decode failure means "rebuild"
            return [], f"could not be decoded ({_one_line(err)})"

    if not rebuild:
        found, _ = attempt()
        if found:
            return found[0]
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        lock = FileLock(str(lock_path(path)), timeout=timeout)
        try:
            lock.acquire(timeout=0)
        except Timeout:
            say = announce or _log.info
            say(f"hsv_gym cache: waiting for another process building {path.name}")
            _wait_for(lock, path, timeout, heartbeat_s, say)
    except TimeoutError:
        raise
    except OSError as err:
        warnings.warn(f"hsv_gym cache: cannot lock {path} ({_one_line(err)}); building "
                      "without caching", CacheWarning, stacklevel=2)
        return build()
    try:
        if not rebuild:
            found, why = attempt()
            if found:
                return found[0]
            if why is not None:
                warnings.warn(f"hsv_gym cache: {path} {why}; rebuilding", CacheWarning,
                              stacklevel=2)
        obj = build()
        release_heap()  # a build's temporaries (snapshots, factorisations) go back to the OS
        arrays, meta = encode(obj)
        try:
            save_artifact(path, arrays, meta, kind=kind, key=key)
        except OSError as err:
            warnings.warn(f"hsv_gym cache: cannot write {path} ({_one_line(err)}); not "
                          "cached", CacheWarning, stacklevel=2)
        return obj
    finally:
        lock.release()


def _wait_for(lock: Any, path: Path, timeout: float, heartbeat_s: float,
              say: Callable[[str], None]) -> None:
    """Acquire ``lock`` (held by another process), announcing the time waited every
    ``heartbeat_s`` s; TimeoutError after ``timeout`` s (negative: wait indefinitely)."""
    from filelock import Timeout

    t0 = time.monotonic()
    while True:
        waited = time.monotonic() - t0
        left = math.inf if timeout < 0 else timeout - waited
        if left <= 0:
            raise TimeoutError(f"hsv_gym cache: another process still holds "
                               f"{lock_path(path)} after timeout = {timeout} s; retry, or "
                               "remove the lock file if no build is running")
        try:
            lock.acquire(timeout=min(heartbeat_s, left))
            return
        except Timeout:
            waited = time.monotonic() - t0
            if timeout < 0 or waited < timeout:
                say(f"hsv_gym cache: still waiting for another process building "
                    f"{path.name} ({waited / 60:.1f} min so far; its lock: "
                    f"{lock_path(path).name})")


def release_heap() -> None:
    """Collect garbage and hand the freed heap back to the operating system (glibc's
    ``malloc_trim``; elsewhere only the collection). A build frees its temporaries, but
    glibc keeps the pages: measured on the paper config, the hyper-reduction build left
    the process at 428 MB after ``gc.collect()`` and 257 MB after the trim (185 MB before
    the build), and a whole first demo held 5.4 GB through its training."""
    import gc

    gc.collect()
    if sys.platform.startswith("linux"):
        try:
            import ctypes

            ctypes.CDLL("libc.so.6").malloc_trim(0)
        except (OSError, AttributeError):
            pass


def stderr_line(msg: str) -> None:
    """Print one message line to stderr (an ``announce`` callback for :func:`cached_build`)."""
    print(msg, file=sys.stderr, flush=True)


@dataclass(frozen=True)
class ArtifactInfo:
    """One cached file: path relative to the cache root, size [bytes], mtime [s]."""

    name: str
    path: Path
    size_bytes: int
    mtime: float


def list_artifacts(root: str | Path | None = None) -> list[ArtifactInfo]:
    """Every cached file under the cache root (recursive), sorted by name.

    All regular files count (``.npz`` artifacts of :func:`save_artifact` and any other
    format a component keeps there); hidden files and ``*.tmp`` files of in-progress
    atomic writes are skipped. A missing root gives ``[]``.
    """
    root = cache_dir() if root is None else Path(root)
    if not root.is_dir():
        return []
    out = []
    for p in sorted(root.rglob("*")):
        if p.name.startswith(".") or p.name.endswith(".tmp") or not p.is_file():
            continue
        st = p.stat()
        out.append(ArtifactInfo(name=str(p.relative_to(root)), path=p, size_bytes=st.st_size,
                                mtime=st.st_mtime))
    return out
