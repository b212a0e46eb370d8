"""The planners in common use, for comparison (``benchmarks/track.py``); nothing here is certified.

- :func:`nearest_tracker`: MoveIt-style Cartesian interpolation, ``computeCartesianPath``:
  at each waypoint the IK solution nearest to the previous one (an IK plugin seeded with the
  last joint state), stopped when a step exceeds ``jump_threshold`` times the mean step so
  far (MoveIt's relative jump test) or an absolute bound.
- :func:`sampled_graph`: the planner of Elias & Wen (arXiv 2501.18505) from its description:
  a graph over all IKS at the sampled waypoints, edges between IKS of consecutive waypoints
  closer than a joint-distance threshold, weighted by that distance, and the shortest path
  from the start to any IKS of the last waypoint.

Both use the exact IK of this package at the samples, so any failure is theirs, not the IK's.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from ..robot import Transpressor
from .toolpath import ToolPath


@dataclass(frozen=True)
class BaselineResult:
    """``success``: the method reports reaching ``s = 1``; ``fraction``: the share of the path
    it reports done; ``s``, ``q``: its waypoints (lifted); ``reason``: why it stopped."""

    success: bool
    fraction: float
    s: np.ndarray
    q: np.ndarray
    reason: str


def _wrapdiff(a, b):
    return np.mod(a - b + np.pi, 2 * np.pi) - np.pi


def _solutions(robot: Transpressor, path: ToolPath, s: np.ndarray) -> list[np.ndarray]:
    return [r.q for r in robot.ik_batch(path.poses(s), method="exact")]


def nearest_tracker(
    robot: Transpressor, path: ToolPath, q0, samples: int = 100, jump_threshold: float = 10.0, max_jump: float = np.pi
) -> BaselineResult:
    """Nearest-IKS tracking from ``q0`` over ``samples`` equal steps (MoveIt-style)."""
    s = np.linspace(0.0, 1.0, int(samples))
    sols = _solutions(robot, path, s)
    q = [np.asarray(q0, dtype=float)]
    steps: list[float] = []
    for k in range(1, len(s)):
        E = sols[k]
        if not len(E):
            return BaselineResult(False, float(s[k - 1]), s[:k], np.array(q), f"no IK solution at s = {s[k]:.4f}")
        d = _wrapdiff(E, q[-1])
        n = int(np.argmin(np.abs(d).max(axis=1)))
        step = float(np.abs(d[n]).max())
        mean = np.mean(steps) if steps else None
        if step > max_jump or (mean is not None and mean > 0 and step > jump_threshold * mean):
            return BaselineResult(False, float(s[k - 1]), s[:k], np.array(q), f"joint-space jump of {step:.3f} rad at s = {s[k]:.4f}")
        steps.append(step)
        q.append(q[-1] + d[n])
    return BaselineResult(True, 1.0, s, np.array(q), "reached s = 1")


def sampled_graph(robot: Transpressor, path: ToolPath, q0=None, samples: int = 100, threshold: float = 0.5) -> BaselineResult:
    """Shortest path through the graph of all IKS at ``samples`` waypoints (Elias & Wen style).

    ``q0``: start IKS (nearest IKS of the first waypoint), or ``None`` for any start.
    ``threshold``: largest joint distance (max over joints, wrapped) of an edge.
    """
    s = np.linspace(0.0, 1.0, int(samples))
    sols = _solutions(robot, path, s)
    sizes = [len(E) for E in sols]
    offset = np.concatenate([[0], np.cumsum(sizes)])
    n = int(offset[-1]) + 1  # plus a virtual source
    src = n - 1
    rows, cols, w = [], [], []
    if q0 is None:
        starts = range(sizes[0])
    else:
        starts = [int(np.argmin(np.abs(_wrapdiff(sols[0], np.asarray(q0))).max(axis=1)))] if sizes[0] else []
    for a in starts:
        rows.append(src), cols.append(offset[0] + a), w.append(1e-12)
    for k in range(len(s) - 1):
        A, B = sols[k], sols[k + 1]
        if not len(A) or not len(B):
            continue
        d = np.abs(_wrapdiff(A[:, None, :], B[None, :, :])).max(axis=2)
        ia, ib = np.nonzero(d <= threshold)
        rows.extend(offset[k] + ia), cols.extend(offset[k + 1] + ib), w.extend(np.maximum(d[ia, ib], 1e-12))
    G = csr_matrix((w, (rows, cols)), shape=(n, n))
    dist, pred = dijkstra(G, directed=True, indices=src, return_predecessors=True)
    last = np.arange(offset[-2], offset[-1])
    if not len(last) or not np.isfinite(dist[last]).any():
        reach = [k for k in range(len(s)) if np.isfinite(dist[offset[k]:offset[k + 1]]).any()]
        f = float(s[max(reach)]) if reach else 0.0
        return BaselineResult(False, f, s[: len(reach)], np.zeros((0, 6)), f"no path in the graph beyond s = {f:.4f}")
    node = int(last[np.argmin(dist[last])])
    chain = []
    while node != src:
        chain.append(node)
        node = int(pred[node])
    chain = chain[::-1]
    flat = np.concatenate([E for E in sols if len(E)])
    q = [flat[chain[0]]]
    for c in chain[1:]:
        q.append(q[-1] + _wrapdiff(flat[c], q[-1]))
    return BaselineResult(True, 1.0, s, np.array(q), "shortest path found")


def branch_switches(tracking, s: np.ndarray, q: np.ndarray, tol: float = 1e-6) -> list[tuple[float, int, int]]:
    """Where a baseline's waypoints change branch of ``tracking`` (nearest-sample comparison):
    ``(s, from_branch, to_branch)``. Off the tracking's samples the branch is found by
    interpolating each branch linearly between its samples, so ``tol`` must allow for that."""
    out = []
    prev = None
    for si, qi in zip(s, q):
        best, arg = np.inf, None
        for i, b in enumerate(tracking.branches):
            if not (b.s[0] <= si <= b.s[-1]):
                continue
            qb = np.array([np.interp(si, b.s, b.q[:, j]) for j in range(6)])
            d = float(np.abs(_wrapdiff(qb, qi)).max())
            if d < best:
                best, arg = d, i
        if arg is None or best > tol:
            arg = -1
        if prev is not None and arg != prev:
            out.append((float(si), prev, arg))
        prev = arg
    return out
