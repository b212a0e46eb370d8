"""numba ``njit`` with an on-disk cache keyed by the package's source, and one compile per callee.

numba invalidates a cached kernel only when the kernel's own file changes, not when a
kernel it calls (and inlines) changes in another file. Keying the cache directory on a
hash of every source file of the package makes a stale kernel impossible.

A kernel called from another kernel is compiled for the argument types of the call, and
numba types a constant argument as a literal: ``count = 0`` then ``count = f(..., count)``
in a loop compiles ``f`` twice, for ``Literal[int](0)`` and for ``int64`` (and ``f`` with
``upto=3`` and ``upto=4`` twice more). Those copies are the same machine code after LLVM's
constant propagation, but each costs a full compile: they were a fifth of the cold start of
``ik()``. :func:`njit` compiles callees for the non-literal types only. (No kernel of the
package needs a literal argument: none calls ``numba.literally``.)
"""

from __future__ import annotations

import hashlib
import inspect
import os
from pathlib import Path

import numba
from numba.core import types
from numba.core.registry import CPUDispatcher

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


class _Kernel(CPUDispatcher):
    """numba's CPU dispatcher, compiling calls from other kernels for non-literal argument types."""

    def get_call_template(self, args, kws):
        args = tuple(types.unliteral(a) for a in args)
        kws = {k: types.unliteral(v) for k, v in kws.items()}
        return super().get_call_template(args, kws)


def njit(*args, **options):
    """``numba.njit`` (same arguments), returning a :class:`_Kernel` dispatcher."""
    if args and inspect.isfunction(args[0]):  # bare @njit
        return njit(*args[1:], **options)(args[0])

    def wrap(func):
        disp = numba.njit(*args, **options)(func)
        disp.__class__ = _Kernel  # numba built it (options, signatures, cache); only the call typing differs
        return disp

    return wrap
