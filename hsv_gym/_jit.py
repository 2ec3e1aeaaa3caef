"""Optional numba JIT: ``njit`` is numba's when installed, else a no-op decorator (the
decorated functions then run as plain Python/numpy, only slower)."""

from __future__ import annotations

try:
    from numba import njit

    HAVE_NUMBA = True
except ImportError:  # pragma: no cover - exercised only without numba
    HAVE_NUMBA = False

    def njit(*args, **kwargs):  # type: ignore[no-redef]
        def wrap(f):
            return f

        return wrap if not (args and callable(args[0])) else args[0]

__all__ = ["HAVE_NUMBA", "njit"]
