"""Reading a file a user hands us: only a regular file, and never past a size bound.

A FIFO would block the read, a link to ``/dev/zero`` would fill the memory, a file that
grows while it is read would be read without end. :func:`read_bounded` refuses the first
two before opening anything and reads at most ``max_bytes`` + 1 bytes. YAML
(:mod:`hsv_gym.yamlio`) and policy files (:mod:`hsv_gym_agents.safe_load`) read through
it; the cache has its own checks against its manifests (:mod:`hsv_gym.cache`).
"""

from __future__ import annotations

import os
import stat
from pathlib import Path

__all__ = ["read_bounded"]


def read_bounded(path: str | os.PathLike[str], *, what: str, max_bytes: int,
                 error: type[Exception] = ValueError) -> bytes:
    """The bytes of the regular file ``path`` (symlinks followed), at most ``max_bytes``;
    ``error`` (naming ``what`` and the path) for a missing or unreadable file, one that is
    not a regular file, or one larger than ``max_bytes``."""
    p = Path(path)
    try:
        st = p.stat()
        if not stat.S_ISREG(st.st_mode):
            raise error(f"{what} {str(p)!r} is not a regular file")
        if st.st_size > max_bytes:
            raise error(f"{what} {p}: {st.st_size:,} bytes, more than the {max_bytes:,} "
                        "allowed")
        with open(p, "rb") as fh:
            data = fh.read(max_bytes + 1)
    except OSError as err:
        raise error(f"{what} {str(p)!r}: cannot be read ({err.strerror or err})") from None
    if len(data) > max_bytes:
        raise error(f"{what} {p}: more than the {max_bytes:,} bytes allowed")
    return data
