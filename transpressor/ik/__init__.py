"""Inverse kinematics: all solutions of a pose.

Methods: ``"exact"`` (default; roots of the tangency polynomial, :mod:`.exact`),
``"sampling"`` (the paper's baseline, :mod:`.sampling`).
"""

from __future__ import annotations

import numpy as np

from ..poses import as_pose_batch
from .exact import solve_batch_exact
from .labels import configuration_labels, generic_names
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
    flat_q = np.concatenate([Q[i, : cnt[i]] for i in range(len(Ts))]) if len(Ts) else np.zeros((0, 6))
    labels = configuration_labels(flat_q, table)
    names = generic_names(labels)
    out = []
    start = 0
    for i in range(len(Ts)):
        sl = slice(start, start + int(cnt[i]))
        start = sl.stop
        out.append(
            IKResult(
                q=flat_q[sl],
                residuals=R[i, : cnt[i]].copy(),
                shoulder=labels["shoulder"][sl],
                elbow=labels["elbow"][sl],
                sign_c3=labels["sign_c3"][sl],
                sign_b=labels["sign_b"][sl],
                names=names[sl],
                infinite=bool(inf[i]),
                method=method,
                pose=Ts[i],
            )
        )
    return out


__all__ = ["IKResult", "ik_batch", "solve_arrays", "METHODS"]
