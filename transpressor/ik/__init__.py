"""Inverse kinematics: all solutions of a pose.

Methods: ``"auto"`` (default: the closed form of :mod:`.analytic` for poses of the paper's
two special families, the exact solver otherwise), ``"exact"`` (roots of the tangency
polynomial, :mod:`.exact`), ``"analytic"`` (family poses only), ``"sampling"`` (the
paper's baseline, :mod:`.sampling`).
"""

from __future__ import annotations

import numbers

import numpy as np

from ..validation import pose_batch, real_array
from .analytic import family_of, solve_analytic_pose
from .continua import continuum_band, zaxis_continuum_heights
from .exact import solve_batch_exact
from .labels import configuration_labels
from .result import IKResult
from .sampling import solve_batch_sampling

METHODS = ("auto", "exact", "analytic", "sampling")


def _check_n(n) -> int:
    if isinstance(n, (bool, np.bool_)) or not isinstance(n, numbers.Integral) or int(n) < 3:
        raise ValueError(f"n (circle samples for method 'sampling') must be an integer >= 3, got {n!r}")
    return int(n)


def _check_table(table) -> np.ndarray:
    arr = real_array(table, "table")
    if arr.shape != (6, 5) or not np.all(np.isfinite(arr)):
        raise ValueError(f"table must be a robot's finite (6, 5) DH table (Transpressor.table), got shape {arr.shape}")
    return np.ascontiguousarray(arr)


def _solve_validated(table: np.ndarray, Ts: np.ndarray, method: str, n: int):
    if method == "exact":
        return solve_batch_exact(Ts, table)
    return solve_batch_sampling(Ts, table, n)


def solve_arrays(table: np.ndarray, Ts, method: str = "exact", n: int = 50):
    """Batch solve of ``(N, 4, 4)`` poses into fixed-size arrays (the fast path of maps and sweeps).

    ``table`` is a robot's :attr:`~transpressor.Transpressor.table`; ``Ts`` is validated like
    every pose input (:func:`transpressor.validation.pose_batch`: a ``ValueError`` names
    ``Ts``), rotations projected onto SO(3); ``method`` is ``"exact"`` or ``"sampling"``
    (with ``n >= 3`` circle samples).

    Returns ``(Q, R, count, infinite)``: ``Q`` ``(N, 32, 6)`` with the first ``count[i]``
    rows of pose ``i`` valid, ``R`` their residuals, ``infinite`` ``(N,)`` bool.
    """
    if method not in ("exact", "sampling"):
        raise ValueError(f"unknown batch IK method {method!r}; choose 'exact' or 'sampling'")
    n = _check_n(n) if method == "sampling" else 50
    return _solve_validated(_check_table(table), pose_batch(Ts, "Ts", allow_single=False)[0], method, n)


def _result(Ts, i, q, r, labels, infinite, method, names=None) -> IKResult:
    return IKResult(
        q=q, residuals=r, labels=labels, infinite=bool(infinite), method=method, pose=Ts[i],
        config_names=None if names is None else tuple(names),
    )


def ik_batch(table: np.ndarray, T, method: str = "auto", n: int = 50) -> list[IKResult]:
    """All IK solutions of each pose in ``T`` (``(N, 4, 4)``, or ``(4, 4)`` for one pose)."""
    if method not in METHODS:
        raise ValueError(f"unknown IK method {method!r}; choose one of {METHODS}")
    n = _check_n(n) if method == "sampling" else 50
    table = _check_table(table)
    Ts, _single = pose_batch(T, "T")
    closed = np.zeros(len(Ts), dtype=bool)
    out: list[IKResult | None] = [None] * len(Ts)
    if method in ("auto", "analytic"):
        closed = np.array([family_of(T) is not None for T in Ts], dtype=bool)
        if method == "analytic" and not closed.all():
            solve_analytic_pose(table, Ts[int(np.flatnonzero(~closed)[0])])  # raises the family error
        # p_E beyond the reach a2 + d4 + a5 of the shoulder (0, 0, d1): no solution, and the
        # closed forms would overflow on absurd positions (|p_E| ~ 1e160).
        reach = table[1, 1] + table[3, 0] + table[4, 1]
        with np.errstate(over="ignore"):  # |p_E| ~ 1e160 squares to inf: far, as it should be
            far = np.linalg.norm(Ts[:, :3, 3] - [0.0, 0.0, table[0, 0]], axis=1) > reach * (1 + 1e-9)
        for i in np.flatnonzero(closed & far):
            out[i] = _result(Ts, i, np.zeros((0, 6)), np.zeros(0), np.zeros((0, 4), np.int8), False, "analytic")
        closed &= ~far
    for i in np.flatnonzero(closed):
        q, r, names, inf = solve_analytic_pose(table, Ts[i])
        out[i] = _result(Ts, i, q, r, configuration_labels(q, table), inf, "analytic", names)
    rest = np.array([i for i, r in enumerate(out) if r is None], dtype=np.int64)
    if len(rest):
        numeric = "sampling" if method == "sampling" else "exact"
        Q, R, cnt, inf = _solve_validated(table, np.ascontiguousarray(Ts[rest]), numeric, n)
        keep = np.arange(Q.shape[1])[None, :] < cnt[:, None]
        flat_q, flat_r = Q[keep], R[keep]
        labels = configuration_labels(flat_q, table)
        bounds = np.concatenate([[0], np.cumsum(cnt)])
        for k, i in enumerate(rest):
            sl = slice(bounds[k], bounds[k + 1])
            out[i] = _result(Ts, i, flat_q[sl], flat_r[sl], labels[sl], inf[k], numeric)
    return out  # type: ignore[return-value]


__all__ = ["IKResult", "ik_batch", "solve_arrays", "METHODS", "continuum_band", "zaxis_continuum_heights"]
