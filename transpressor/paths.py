"""Certified singularity-free joint paths (paper Sect. 4).

A path is piecewise linear in joint space, ``theta(lambda) = q_k + lambda (q_{k+1} - q_k)``
on each segment. The certifier (:func:`certify_path`, :class:`PathCertificate`,
:func:`lipschitz_bound`) lives in :mod:`transpressor.certify` and is re-exported here;
this module searches for paths that it certifies.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .certify import MIN_WIDTH, PathCertificate, _det_along, _monomials, certify_path, lipschitz_bound  # noqa: F401
from .robot import Transpressor
from .singularity import aspect_class, det_scale


@dataclass(frozen=True)
class PathResult:
    """Outcome of :func:`find_path`: ``status`` is ``"certified"``, ``"impossible"`` or ``"not_found"``."""

    status: str
    reason: str
    certificate: PathCertificate | None = None

    @property
    def waypoints(self) -> np.ndarray | None:
        return None if self.certificate is None else self.certificate.waypoints


class _Found(Exception):
    def __init__(self, x):
        super().__init__()
        self.x = np.array(x)


def sample_polyline(waypoints: np.ndarray, n: int) -> np.ndarray:
    """``n`` joint vectors at equally spaced path parameters ``t`` in ``[0, 1]`` (segments of equal length in ``t``)."""
    W = np.asarray(waypoints, dtype=float)
    t = np.linspace(0, 1, n)
    seg = np.minimum((t * (len(W) - 1)).astype(int), len(W) - 2)
    lam = t * (len(W) - 1) - seg
    return W[seg] + lam[:, None] * (W[seg + 1] - W[seg])


def shortest_lift(q_from: np.ndarray, q_to: np.ndarray) -> np.ndarray:
    """``q_to + 2 pi k`` with each joint moving by at most ``pi`` from ``q_from``."""
    d = np.mod(np.asarray(q_to) - q_from + np.pi, 2 * np.pi) - np.pi
    return q_from + d


def _lifts(q_from, q_to):
    """The shortest lift first, then each joint taken the other way round."""
    base = shortest_lift(q_from, q_to)
    yield base
    for i in range(6):
        alt = base.copy()
        alt[i] += -2 * np.pi if base[i] > q_from[i] else 2 * np.pi
        yield alt


def _margin_along(det_along, W, sign, n=160):
    """Sampled ``min(sign * det J)`` along a polyline, the objective of the waypoint search."""
    t = np.linspace(0, 1, n)
    return min(float(np.min(sign * det_along(W[k], W[k + 1] - W[k], t))) for k in range(len(W) - 1))


def search_waypoints(det_along, accept, q0, lifts, sign, enough, max_waypoints=2, restarts=6, seed=0):
    """Place 1 to ``max_waypoints`` intermediate waypoints by Nelder-Mead on the sampled margin.

    ``det_along(q, dq, lam)`` evaluates ``det J`` on a segment; ``accept(W)`` returns a
    verdict object for a candidate polyline or ``None``. Returns ``(verdict, m)`` or ``(None, 0)``.
    """
    from scipy.optimize import minimize

    rng = np.random.default_rng(seed)
    for m in range(1, max_waypoints + 1):
        lam = np.linspace(0, 1, m + 2)[1:-1, None]
        for lift in lifts:
            straight = q0 + lam * (lift - q0)
            for r in range(restarts):
                x0 = (straight + (rng.normal(scale=0.5, size=straight.shape) if r else 0.0)).ravel()

                def objective(x, lift=lift):
                    margin = _margin_along(det_along, np.vstack([q0, x.reshape(m, 6), lift]), sign)
                    if margin > enough:
                        raise _Found(x)  # clearly positive: stop optimising, go check
                    return -margin

                try:
                    sol = minimize(objective, x0, method="Nelder-Mead", options={"maxfev": 1500, "xatol": 1e-4, "fatol": 1e-6})
                    x, margin = sol.x, -sol.fun
                except _Found as found:
                    x, margin = found.x, enough
                if margin > 0:
                    verdict = accept(np.vstack([q0, x.reshape(m, 6), lift]))
                    if verdict is not None:
                        return verdict, m
    return None, 0


def find_path(
    robot: Transpressor, q_from, q_to, max_waypoints: int = 2, restarts: int = 6, seed: int = 0
) -> PathResult:
    """A certified singularity-free path from ``q_from`` to (a ``2 pi`` lift of) ``q_to``.

    Tries, in order: linear paths over the joint lifts; the paper's adjustment (one
    intermediate waypoint shifted along ``theta1``); then 1 to ``max_waypoints`` free
    intermediate waypoints placed by Nelder-Mead to maximise the sampled margin of
    ``sign(det J)``. Every returned path is certified by :func:`certify_path`. When the
    two ends lie in different classes ``(sign c3, sign B)`` no path can exist (a factor
    must change sign on the way): ``"impossible"``, with the factor named.
    """
    q0 = np.asarray(q_from, dtype=float)
    q1 = np.asarray(q_to, dtype=float)
    c0, c1 = aspect_class(robot, np.stack([q0, q1]))
    if (c0 == 0).any() or (c1 == 0).any():
        return PathResult("impossible", "an end point is singular (det J = 0)")
    if c0[0] != c1[0]:
        return PathResult("impossible", "c3 = cos(theta3) has opposite signs at the ends")
    if c0[1] != c1[1]:
        return PathResult("impossible", "the factor B has opposite signs at the ends")
    lifts = list(_lifts(q0, q1))
    for lift in lifts:
        cert = certify_path(robot, np.stack([q0, lift]))
        if cert.certified:
            return PathResult("certified", "linear path", cert)
    base = lifts[0]
    mid = (q0 + base) / 2
    for shift in (0.1, -0.1, 0.25, -0.25, 0.5, -0.5, 1.0, -1.0):
        cert = certify_path(robot, np.stack([q0, mid + [shift, 0, 0, 0, 0, 0], base]))
        if cert.certified:
            return PathResult("certified", f"paper's adjustment: midpoint shifted by {shift:+g} rad in theta1", cert)

    def accept(W):
        cert = certify_path(robot, W)
        return cert if cert.certified else None

    cert, m = search_waypoints(
        lambda q, dq, lam: _det_along(robot, q, dq, lam),
        accept,
        q0,
        lifts[:3],
        float(np.sign(robot.det_jacobian(q0))),
        0.02 * robot.a2 * det_scale(robot),
        max_waypoints,
        restarts,
        seed,
    )
    if cert is not None:
        return PathResult("certified", f"{m} optimised waypoint(s)", cert)
    return PathResult("not_found", "no certified path found by the search (none is proven impossible)")
