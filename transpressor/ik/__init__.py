"""Inverse kinematics: all solutions of a pose.

Methods: ``"auto"`` (default: the closed form of :mod:`.analytic` for poses of the paper's
two special families, the exact solver otherwise), ``"exact"`` (roots of the tangency
polynomial, :mod:`.exact`), ``"analytic"`` (family poses only), ``"sampling"`` (the
paper's baseline, :mod:`.sampling`).
"""

from __future__ import annotations

import numpy as np

from ..poses import as_pose_batch
from .analytic import family_of, solve_analytic_pose
from .continua import continuum_band, zaxis_continuum_heights
from .exact import solve_batch_exact
from .labels import configuration_labels
from .result import IKResult
from .sampling import solve_batch_sampling

METHODS = ("auto", "exact", "analytic", "sampling")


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
    raise ValueError(f"unknown batch IK method {method!r}; choose 'exact' or 'sampling'")


def _result(Ts, i, q, r, labels, infinite, method, names=None) -> IKResult:
    return IKResult(
        q=q, residuals=r, labels=labels, infinite=bool(infinite), method=method, pose=Ts[i],
        config_names=None if names is None else tuple(names),
    )


def ik_batch(table: np.ndarray, T, method: str = "auto", n: int = 50) -> list[IKResult]:
    """All IK solutions of each pose in ``T`` (``(N, 4, 4)``, or ``(4, 4)`` for one pose)."""
    if method not in METHODS:
        raise ValueError(f"unknown IK method {method!r}; choose one of {METHODS}")
    Ts, _single = as_pose_batch(T)
    closed = np.zeros(len(Ts), dtype=bool)
    if method in ("auto", "analytic"):
        closed = np.array([family_of(T) is not None for T in Ts], dtype=bool)
        if method == "analytic" and not closed.all():
            solve_analytic_pose(table, Ts[int(np.flatnonzero(~closed)[0])])  # raises the family error
    out: list[IKResult | None] = [None] * len(Ts)
    for i in np.flatnonzero(closed):
        q, r, names, inf = solve_analytic_pose(table, Ts[i])
        out[i] = _result(Ts, i, q, r, configuration_labels(q, table), inf, "analytic", names)
    rest = np.flatnonzero(~closed)
    if len(rest):
        numeric = "sampling" if method == "sampling" else "exact"
        Q, R, cnt, inf = solve_arrays(table, np.ascontiguousarray(Ts[rest]), numeric, n)
        keep = np.arange(Q.shape[1])[None, :] < cnt[:, None]
        flat_q, flat_r = Q[keep], R[keep]
        labels = configuration_labels(flat_q, table)
        bounds = np.concatenate([[0], np.cumsum(cnt)])
        for k, i in enumerate(rest):
            sl = slice(bounds[k], bounds[k + 1])
            out[i] = _result(Ts, i, flat_q[sl], flat_r[sl], labels[sl], inf[k], numeric)
    return out  # type: ignore[return-value]


__all__ = ["IKResult", "ik_batch", "solve_arrays", "METHODS", "continuum_band", "zaxis_continuum_heights"]
