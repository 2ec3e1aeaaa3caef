"""numba JIT of the compiled kernels (numba is a hard dependency): ``njit`` is numba's.

numba's on-disk cache (``cache=True``) keys a compiled function on its own source file
only: a change in a module it imports constants or functions from (the arena layout, the
flux kernels) would leave stale machine code, i.e. silently wrong numbers. The compiled
modules of this package therefore call :func:`guard_cache` at import, before any kernel
is compiled: it fingerprints the sources of the whole compiled set and, when the
fingerprint differs from the one stored beside numba's cache files, removes those cache
files so everything recompiles once.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

from numba import njit

__all__ = ["njit", "guard_cache", "COMPILED_SOURCES"]

_ROOT = Path(__file__).resolve().parent
#: every source file whose code or constants end up in a cached kernel (package-relative)
COMPILED_SOURCES = ("_jit.py", "flow_kernels.py", "dynamics/layout.py",
                    "dynamics/kernels.py", "dynamics/step.py", "thermal/pod.py",
                    "envs/mdp.py", "envs/kernel.py", "dynamics/modes.py")
_checked = False


def guard_cache(root: Path | None = None, sources: tuple[str, ...] = COMPILED_SOURCES
                ) -> bool:
    """Drop numba's cached kernels of this package when any of :data:`COMPILED_SOURCES`
    changed since they were written (once per process for the package itself; errors are
    ignored: a read-only install simply keeps numba's own behaviour). ``root``/``sources``
    name another tree (tests). Returns True when cache files were dropped."""
    global _checked
    if root is None:
        if _checked:
            return False
        _checked = True
    base = _ROOT if root is None else Path(root)
    try:
        h = hashlib.sha256()
        for rel in sources:
            h.update(rel.encode())
            h.update((base / rel).read_bytes())
        digest = h.hexdigest()
        stamp = base / "__pycache__" / "hsv_gym_kernels.stamp"
        if stamp.is_file() and stamp.read_text().strip() == digest:
            return False
        stems = {Path(rel).stem for rel in sources}
        for d in {(base / rel).parent / "__pycache__" for rel in sources}:
            if not d.is_dir():
                continue
            for f in d.iterdir():
                if f.suffix in (".nbi", ".nbc") and f.name.split(".", 1)[0] in stems:
                    f.unlink(missing_ok=True)
        stamp.parent.mkdir(exist_ok=True)
        stamp.write_text(digest + "\n")
        return True
    except OSError:
        return False
