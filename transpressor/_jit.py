"""numba ``njit`` with an on-disk cache keyed by the package's source.

numba invalidates a cached kernel only when the kernel's own file changes, not when a
kernel it calls (and inlines) changes in another file. Keying the cache directory on a
hash of every source file of the package makes a stale kernel impossible.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

import numba

_PKG = Path(__file__).resolve().parent


# Every module that defines or calls compiled kernels; editing anything else (CLI, viewer,
# analysis on top) keeps the cache.
_KERNEL_SOURCES = ("_jit.py", "dh.py", "determinant.py", "poses.py", "validation.py", "certify.py", "ik")


def _source_hash() -> str:
    h = hashlib.sha1()
    paths = [p for name in _KERNEL_SOURCES for p in ([_PKG / name] if name.endswith(".py") else (_PKG / name).rglob("*.py"))]
    for path in sorted(paths):
        h.update(path.relative_to(_PKG).as_posix().encode())
        h.update(path.read_bytes())
    return h.hexdigest()[:16]


_base = os.environ.get("NUMBA_CACHE_DIR") or os.path.join(
    os.environ.get("XDG_CACHE_HOME", os.path.join(os.path.expanduser("~"), ".cache")), "transpressor"
)
CACHE_DIR = os.path.join(_base, "numba-" + _source_hash())
numba.config.CACHE_DIR = CACHE_DIR

njit = numba.njit
