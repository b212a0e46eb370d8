"""Inverse kinematics: all solutions of a pose.

Methods: ``"exact"`` (default; roots of the tangency polynomial, :mod:`.exact`),
``"sampling"`` (the paper's baseline, :mod:`.sampling`).
"""

from __future__ import annotations

import numpy as np

from ..poses import as_pose_batch
from .exact import solve_batch_exact
from .labels import configuration_labels
from .result import IKResult
from .sampling import solve_batch_sampling

METHODS = ("exact", "sampling")


def solve_arrays(table: np.ndarray, Ts: np.ndarray, method: str = "exact", n: int = 50):
    """Raw batch solve of validated ``(N, 4, 4)`` poses.

    Returns ``(Q, R, count, infinite)``: ``Q`` ``(N, 32, 6)`` with the first ``count[i]``
    rows of pose ``i`` valid, ``R`` their residuals, ``infinite`` ``(N,)`` bool.
    """
    if method == "exact":
        return solve_batch_exact(Ts, table)
    if method == "sampling":
        if int(n) < 3:
            raise ValueError(f"sampling needs n >= 3 circle samples, got {n}")
        return solve_batch_sampling(Ts, table, int(n))
    raise ValueError(f"unknown IK method {method!r}; choose one of {METHODS}")


def ik_batch(table: np.ndarray, T, method: str = "exact", n: int = 50) -> list[IKResult]:
    """All IK solutions of each pose in ``T`` (``(N, 4, 4)``, or ``(4, 4)`` for one pose)."""
    Ts, _single = as_pose_batch(T)
    Q, R, cnt, inf = solve_arrays(table, Ts, method, n)
    keep = np.arange(Q.shape[1])[None, :] < cnt[:, None]
    flat_q = Q[keep]
    flat_r = R[keep]
    labels = configuration_labels(flat_q, table)
    bounds = np.concatenate([[0], np.cumsum(cnt)])
    return [
        IKResult(
            q=flat_q[bounds[i] : bounds[i + 1]],
            residuals=flat_r[bounds[i] : bounds[i + 1]],
            labels=labels[bounds[i] : bounds[i + 1]],
            infinite=bool(inf[i]),
            method=method,
            pose=Ts[i],
        )
        for i in range(len(Ts))
    ]


__all__ = ["IKResult", "ik_batch", "solve_arrays", "METHODS"]
