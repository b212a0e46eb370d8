"""Compile every cached numba kernel ahead of time, so that a user's first call loads it.

The kernels are cached on disk (:mod:`._jit`: one directory per version of their sources),
so each compiles once per source version; without this step the first ``ik()`` of a fresh
cache compiles for about half a minute. :func:`warm` runs every public entry point that
reaches a kernel once, on a few poses, with the argument types the API passes (so the
cached signatures are exactly the ones a later call looks up), including the ``prange``
twins and every IK method. ``./run`` runs it at set-up (``transpressor warm``); when the
cache is already warm it only checks a marker file and returns.

:func:`cached_kernels` lists every cached dispatcher of the package; after a warm step on
an empty cache each has been compiled (``tests/test_warm.py`` checks it), so the steps
cannot silently fall behind a kernel added later.
"""

from __future__ import annotations

import importlib
import json
import os
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numba
import numpy as np
from numba.core.caching import NullCache
from numba.core.dispatcher import Dispatcher

from . import _jit

MARKER = "warm.json"  # in the cache directory: written once every kernel is compiled


def _steps() -> list[tuple[str, Callable[[], object]]]:
    """``(label, call)`` per group of kernels; each call reaches them through the public API."""
    from . import dh
    from .certify import certify_path, det_and_gradient
    from .ik import solve_arrays
    from .ik.analytic import family_codes, solve_analytic_pose
    from .ik.circle import tangency_poly
    from .ik.labels import configuration_labels
    from .ik.regional import solve_regional
    from .ik.threads import PARALLEL_MIN, max_threads
    from .poses import paper_pose
    from .validation import pose_batch
    from .robot import Transpressor

    robot = Transpressor()
    q = np.random.default_rng(0).uniform(-np.pi, np.pi, (PARALLEL_MIN, 6))
    Ts = pose_batch(robot.fk(q))[0]  # generic poses, as validated (C-contiguous); enough for the prange drivers
    family = paper_pose()  # on the z1 axis: the closed form of Sect. 3.4
    # On a one-thread pool the API never takes the prange twins; they are compiled all the same
    # (by running them on one thread), so a later run with more threads loads them too.
    threads = max(2, max_threads())
    parallel = max_threads() > 1

    def batch(**kw):
        if parallel:
            return robot.ik_batch(Ts, threads=threads, **kw)
        from .ik import drivers

        sampling = kw.get("method") == "sampling"  # as batch._solve_chunk calls them
        out = drivers.solve_batch_parallel(Ts, robot.table, not sampling, sampling, 50)
        return drivers.compact_all(*out[:5], out[8], out[9])

    def arrays(method):
        if parallel:
            return solve_arrays(robot.table, Ts, method, threads=threads)
        from .ik import exact, sampling

        return exact.solve_batch_exact_parallel(Ts, robot.table) if method == "exact" else sampling.solve_batch_sampling_parallel(Ts, robot.table, 50)

    return [
        ("pose validation, forward kinematics, Jacobian", lambda: (robot.fk(q[0]), robot.frames(q), dh.jacobian(q, robot.table))),
        ("determinant", lambda: (robot.det_jacobian(q), robot.det_factors(q))),
        ("ik(), every method", lambda: [robot.ik(T, method=m) for T, m in ((Ts[0], "auto"), (family, "auto"), (Ts[0], "exact"), (Ts[0], "sampling"), (family, "analytic"))]),
        ("ik_batch on threads", lambda: (batch(), batch(method="sampling"))),
        ("solve_arrays, serial", lambda: (solve_arrays(robot.table, Ts, "exact", threads=1), solve_arrays(robot.table, Ts, "sampling", threads=1))),
        ("solve_arrays on threads", lambda: (arrays("exact"), arrays("sampling"))),
        ("closed forms, labels, 3R, tangency", lambda: (family_codes(Ts), solve_analytic_pose(robot.table, family), configuration_labels(q, robot.table), solve_regional(Ts[:, :3, 3], robot.a2, robot.d4), tangency_poly(Ts[0], [0.0, 1.0], robot.a2, robot.d4, robot.a5))),
        ("path certificate", lambda: (det_and_gradient(robot, q[:, 1:5]), certify_path(robot, q[:2]))),
    ]


def cached_kernels() -> list[Dispatcher]:
    """Every disk-cached numba dispatcher of the package (all its modules imported), except
    ``inline="always"`` helpers, which are inlined into their callers and never compiled alone."""
    # The modules that define kernels are those whose source keys the cache (_jit).
    pkg = Path(_jit.__file__).parent
    paths = [p for name in _jit._KERNEL_SOURCES for p in ([pkg / name] if name.endswith(".py") else sorted((pkg / name).rglob("*.py")))]
    found = {}
    for path in paths:
        mod = importlib.import_module(".".join(("transpressor", *path.relative_to(pkg).with_suffix("").parts)).removesuffix(".__init__"))
        for obj in vars(mod).values():
            if isinstance(obj, Dispatcher) and not isinstance(obj._cache, NullCache) and obj.targetoptions.get("inline") != "always":
                found[id(obj)] = obj
    return sorted(found.values(), key=lambda d: (d.py_func.__module__, d.__name__))


def _stamp() -> dict:
    return {"cache_dir": _jit.CACHE_DIR, "numba": numba.__version__, "python": sys.version.split()[0], "numpy": np.__version__}


def is_warm() -> bool:
    """Whether :func:`warm` completed for this cache directory, numba, numpy and Python."""
    try:
        return json.loads((Path(_jit.CACHE_DIR) / MARKER).read_text())["stamp"] == _stamp()
    except (OSError, ValueError, KeyError):
        return False


def warm(progress: Callable[[str], None] | None = None, force: bool = False) -> dict:
    """Compile (or load) every cached kernel and write the marker.

    Returns ``{"skipped", "seconds", "compiled", "loaded"}``: whether a warm cache
    (:func:`is_warm`) was left alone (without ``force``), and how many dispatchers compiled
    or loaded from the cache in this process (a load brings the callees along without
    touching their dispatchers). ``progress`` receives one line per step.
    """
    say = progress or (lambda line: None)
    if not force and is_warm():
        return {"skipped": True, "seconds": 0.0, "compiled": 0, "loaded": 0}
    t0 = time.perf_counter()
    steps = _steps()
    for i, (label, call) in enumerate(steps, 1):
        t = time.perf_counter()
        call()
        say(f"[{i}/{len(steps)}] {label}: {time.perf_counter() - t:.1f} s")
    kernels = cached_kernels()
    seconds = time.perf_counter() - t0
    os.makedirs(_jit.CACHE_DIR, exist_ok=True)
    from .outputs import write_text  # atomic: two warm runs at once, or a full disk, never leave half a marker

    write_text(Path(_jit.CACHE_DIR) / MARKER, json.dumps({"stamp": _stamp(), "seconds": round(seconds, 1)}))
    return {
        "skipped": False,
        "seconds": seconds,
        "compiled": sum(sum(d.stats.cache_misses.values()) > 0 for d in kernels),
        "loaded": sum(sum(d.stats.cache_hits.values()) > 0 for d in kernels),
    }
