"""Certified singularity-free joint paths (paper Sect. 4).

A path is piecewise linear in joint space, ``theta(lambda) = q_k + lambda (q_{k+1} - q_k)``
on each segment. Along a segment ``det J`` is a trigonometric expression in ``lambda``;
:func:`lipschitz_bound` bounds ``|d det J / d lambda|`` rigorously from the monomials of the
closed form (each ``sin``/``cos`` factor at most 1, its derivative at most the joint's
rate). :func:`certify_path` then subdivides: an interval is certified when
``|det J(mid)| - L * half_width`` stays above a rounding margin, which bounds ``|det J|``
from below on the whole interval, so no sign change can hide between samples.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .determinant import bracket
from .fibration import FibreCurve, fibre_curve, straight_route, via_c4_route
from .robot import Transpressor
from .singularity import aspect_class, det_scale

MIN_WIDTH = 1e-10  # an interval this short that cannot be certified locates a zero


def _monomials(robot: Transpressor):
    """``det J = -a2 c3 B`` as monomials ``(|coefficient|, joints of its trig factors)``.

    ``B = d4^2 s3 s5 c2 - a2 d4 s5 c2 + a5 a2 c4^2 c2 + a5 d4 s3 c2 - a5 a2 c2
    + d4^2 s2 c3 s5 + a5 d4 s2 c3``; every monomial also carries the ``c3`` in front.
    Joint numbers are 1-based as in the paper (``c4^2`` counts joint 4 twice).
    """
    a2, d4, a5 = robot.a2, robot.d4, robot.a5
    terms = [
        (d4 * d4, (3, 5, 2)),
        (a2 * d4, (5, 2)),
        (a5 * a2, (4, 4, 2)),
        (a5 * d4, (3, 2)),
        (a5 * a2, (2,)),
        (d4 * d4, (2, 3, 5)),
        (a5 * d4, (2, 3)),
    ]
    return [(a2 * c, (3, *j)) for c, j in terms]


def lipschitz_bound(robot: Transpressor, dq: np.ndarray, order: int = 1) -> float:
    """Bound on ``|d^order/dlambda^order det J(q + lambda dq)|`` valid for every ``q``.

    A product of unit-bounded ``sin``/``cos`` factors with rates ``r_j`` has its
    ``n``-th derivative bounded by ``(sum_j r_j)^n``.
    """
    rate = np.abs(np.asarray(dq, dtype=float))
    return float(sum(c * sum(rate[j - 1] for j in joints) ** order for c, joints in _monomials(robot)))


@dataclass(frozen=True)
class PathCertificate:
    """Outcome of :func:`certify_path`.

    ``certified``: ``det J`` has no zero on the whole path, and ``|det J| >= lower_bound``.
    Otherwise ``zero_at`` is the first path parameter (``t`` in ``[0, 1]``, segments of
    equal parameter length) where ``|det J|`` could not be separated from 0.
    ``min_abs_det`` / ``t_min``: smallest ``|det J|`` met and where (an upper bound of the
    true minimum, which lies in ``[lower_bound, min_abs_det]`` when certified).
    """

    certified: bool
    lower_bound: float
    zero_at: float | None
    min_abs_det: float
    t_min: float
    waypoints: np.ndarray = field(repr=False)
    evaluations: int = 0


def _det_along(robot: Transpressor, q0: np.ndarray, dq: np.ndarray, lam: np.ndarray, derivative: bool = False):
    """``det J(q0 + lam dq)`` for many ``lam`` (the closed form), and its ``lam``-derivative if asked."""
    a2, d4, a5 = robot.a2, robot.d4, robot.a5
    t = q0[None, 1:5] + lam[:, None] * dq[None, 1:5]
    c2, c3, c4, c5 = np.cos(t[:, 0]), np.cos(t[:, 1]), np.cos(t[:, 2]), np.cos(t[:, 3])
    s2, s3, s4, s5 = np.sin(t[:, 0]), np.sin(t[:, 1]), np.sin(t[:, 2]), np.sin(t[:, 3])
    b = bracket(c2, s2, c3, s3, c4, s5, a2, d4, a5)
    det = -a2 * c3 * b
    if not derivative:
        return det
    # B = X c2 + Y s2: the partial derivatives of the same expression.
    X = (s3 * d4 * d4 - a2 * d4) * s5 + a5 * (a2 * c4 * c4 + d4 * s3 - a2)
    Y = d4 * c3 * (s5 * d4 + a5)
    db2 = -X * s2 + Y * c2
    db3 = (c3 * d4 * d4 * s5 + a5 * d4 * c3) * c2 - d4 * s3 * (s5 * d4 + a5) * s2
    db4 = -2.0 * a5 * a2 * c4 * s4 * c2
    db5 = (s3 * d4 * d4 - a2 * d4) * c5 * c2 + s2 * d4 * d4 * c3 * c5
    dB = db2 * dq[1] + db3 * dq[2] + db4 * dq[3] + db5 * dq[4]
    return det, -a2 * (-s3 * dq[2] * b + c3 * dB)


def _certify_segment(robot, q0, dq, margin, initial):
    """``(lower, first_zero, (min |det|, where), evaluations)`` on ``lambda`` in ``[0, 1]``."""
    L1 = lipschitz_bound(robot, dq, 1)
    L2 = lipschitz_bound(robot, dq, 2)
    grid = np.linspace(0.0, 1.0, 4 * initial + 1)
    vals = _det_along(robot, q0, dq, grid)
    evals = len(grid)
    i = int(np.argmin(np.abs(vals)))
    best = (float(abs(vals[i])), float(grid[i]))
    hi = 1.0
    change = np.flatnonzero((np.sign(vals[:-1]) != np.sign(vals[1:])) | (vals[:-1] == 0))
    if change.size:
        hi = float(grid[change[0] + 1])  # a zero lies before hi by continuity: look no further
    a = np.linspace(0.0, hi, initial + 1)[:-1]
    w = np.full(initial, hi / initial)
    lower = np.inf
    first_zero = None
    while len(a):
        f, df = _det_along(robot, q0, dq, a + w / 2, derivative=True)
        f = np.abs(f)
        evals += len(a)
        j = int(np.argmin(f))
        if f[j] < best[0]:
            best = (float(f[j]), float(a[j] + w[j] / 2))
        h = w / 2
        # |f(x)| >= |f(m)| - min(L1 h, |f'(m)| h + L2 h^2 / 2) on [m - h, m + h].
        slack = f - np.minimum(L1 * h, np.abs(df) * h + 0.5 * L2 * h * h)
        ok = slack > margin
        if ok.any():
            lower = min(lower, float(slack[ok].min()))
        stuck = ~ok & (w <= MIN_WIDTH)
        if stuck.any():
            z = float(a[stuck].min())
            first_zero = z if first_zero is None else min(first_zero, z)
        keep = ~ok & ~stuck
        if first_zero is not None:
            keep &= a < first_zero  # only an earlier zero can still matter
        a, w = a[keep], w[keep] / 2
        a, w = np.concatenate([a, a + w]), np.concatenate([w, w])
    return lower, first_zero, best, evals


def certify_path(robot: Transpressor, waypoints, initial: int = 64) -> PathCertificate:
    """Certify that ``det J`` has no zero on the piecewise-linear path through ``waypoints``.

    Parameters
    ----------
    waypoints : ``(m, 6)`` joint vectors (DH, radians, not wrapped: a segment moves by
        exactly the difference of its ends, so pick the ``2 pi`` lifts you mean).
    """
    W = np.asarray(waypoints, dtype=float)
    if W.ndim != 2 or W.shape[1] != 6 or len(W) < 2:
        raise ValueError(f"waypoints must have shape (m >= 2, 6), got {np.shape(waypoints)}")
    if not np.all(np.isfinite(W)):
        raise ValueError("waypoints contain NaN or infinite values")
    nseg = len(W) - 1
    margin = 1e-12 * robot.a2 * det_scale(robot)
    lower, best, evals, first_zero = np.inf, (np.inf, 0.0), 0, None
    for k in range(nseg):
        lo_k, zero_k, best_k, ev = _certify_segment(robot, W[k], W[k + 1] - W[k], margin, initial)
        evals += ev
        lower = min(lower, lo_k)
        if best_k[0] < best[0]:
            best = (best_k[0], (k + best_k[1]) / nseg)
        if zero_k is not None:
            first_zero = (k + zero_k) / nseg
            break
    certified = first_zero is None
    return PathCertificate(
        certified=certified,
        lower_bound=float(lower) if certified else 0.0,
        zero_at=first_zero,
        min_abs_det=best[0],
        t_min=best[1],
        waypoints=W,
        evaluations=evals,
    )


@dataclass(frozen=True)
class PathResult:
    """Outcome of :func:`find_path`.

    ``status``: ``"certified"``, ``"impossible"`` (the ends differ in the sign of a factor of
    ``det J``, or an end is singular) or ``"not_found"`` (no construction was certified; not
    expected within a class, see ``docs/aspects.md``). ``method``: the construction of the
    certified path, ``"linear"`` (a straight joint path over a ``2 pi`` lift), ``"fibration"``
    (fibre coordinates over the straight base path) or ``"fibration-via-c4"`` (over the base
    route through ``c4^2 = 1``); ``None`` otherwise.
    """

    status: str
    reason: str
    certificate: PathCertificate | None = None
    method: str | None = None

    @property
    def waypoints(self) -> np.ndarray | None:
        return None if self.certificate is None else self.certificate.waypoints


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


def joint_lifts(q_from, q_to):
    """The shortest lift first, then each joint taken the other way round."""
    base = shortest_lift(q_from, q_to)
    yield base
    for i in range(6):
        alt = base.copy()
        alt[i] += -2 * np.pi if base[i] > q_from[i] else 2 * np.pi
        yield alt


def _joint_vector(name: str, q) -> np.ndarray:
    try:
        v = np.asarray(q, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a joint vector of shape (6,), got {type(q).__name__}") from None
    if v.shape != (6,):
        raise ValueError(f"{name} must have shape (6,), got {np.shape(q)}")
    if not np.all(np.isfinite(v)):
        raise ValueError(f"{name} contains NaN or infinite values")
    return v


MAX_SEGMENTS = 2048  # a polyline of a fibre curve needing more is given up (the next route is tried)


def _certified_polyline(robot: Transpressor, curve: FibreCurve) -> PathCertificate | None:
    """The coarsest sub-polyline of ``curve``'s samples, refined where certification fails.

    Starts from the route's corners and 8 equal pieces; a segment that :func:`certify_path`
    does not certify is split at its middle sample, until every segment is certified (then
    the polyline is shortened by :func:`_shortcut` and certified once more, for the
    returned certificate), a failing segment joins neighbouring samples, or
    :data:`MAX_SEGMENTS` is reached (``None``).
    """
    Q, n = curve.q, len(curve.q)
    todo = sorted(set(np.linspace(0, n - 1, 9).astype(int)) | set(curve.corners.tolist()))
    stack = list(zip(todo[:-1], todo[1:]))[::-1]
    done: list[int] = [0]
    while stack:
        i, j = stack.pop()
        if certify_path(robot, Q[[i, j]]).certified:
            done.append(j)
            continue
        if j - i <= 1 or len(done) + len(stack) >= MAX_SEGMENTS:
            return None
        k = (i + j) // 2
        stack += [(k, j), (i, k)]
    cert = certify_path(robot, _shortcut(robot, Q[done]))
    return cert if cert.certified else None


def _shortcut(robot: Transpressor, W: np.ndarray) -> np.ndarray:
    """Greedy shortening of a polyline whose segments are all certified: from each kept
    waypoint, jump to the farthest later one that a certified straight segment reaches."""
    keep, i, m = [0], 0, len(W) - 1
    while i < m:
        j = next(
            (j for j in range(m, i + 1, -1) if _worth_certifying(robot, W[i], W[j]) and certify_path(robot, W[[i, j]]).certified),
            i + 1,
        )
        keep.append(j)
        i = j
    return W[keep]


def _worth_certifying(robot: Transpressor, q0: np.ndarray, q1: np.ndarray) -> bool:
    """Screen of a straight path on 257 samples: no sign change of ``det J``, and ``|det J|``
    below ``1e-4`` of its scale on at most 2% of it. A path that creeps along the singular set
    (both ends near it, e.g. ``c3 ~ 1e-8`` at both) costs the certifier millions of
    evaluations; the fibre construction, which moves into the middle of the aspect, is then
    certified much faster. The screen only chooses what to try: every returned path is certified.
    """
    d = robot.det_jacobian(q0 + np.linspace(0.0, 1.0, 257)[:, None] * (q1 - q0))
    if (np.sign(d) != np.sign(d[0])).any():
        return False
    return bool(np.mean(np.abs(d) < 1e-4 * robot.a2 * det_scale(robot)) <= 0.02)


def find_path(robot: Transpressor, q_from, q_to) -> PathResult:
    """A certified singularity-free path from ``q_from`` to (a ``2 pi`` lift of) ``q_to``.

    Tries, in order: the straight joint path over each of the 7 lifts of :func:`joint_lifts`
    (often certified, and the shortest); the fibre-coordinate curve over the straight base
    path; the fibre-coordinate curve over the base route through ``c4^2 = 1``, which provably
    avoids ``rho = 0`` (:mod:`transpressor.fibration`, ``docs/aspects.md``). A curve is
    sampled into a polyline refined until :func:`certify_path` certifies it. Within a class
    ``(sign c3, sign B)`` the last construction always exists (each class is one aspect);
    across classes no path can exist (a factor must change sign on the way): ``"impossible"``,
    with the factor named.

    Parameters
    ----------
    q_from, q_to : ``(6,)`` joint vectors (DH, radians, any lift).

    Returns
    -------
    PathResult
        With the certificate (its ``waypoints`` start at ``q_from`` and end at a ``2 pi``
        lift of ``q_to``) and the ``method`` used.
    """
    q0, q1 = _joint_vector("q_from", q_from), _joint_vector("q_to", q_to)
    c0, c1 = aspect_class(robot, np.stack([q0, q1]))
    if (c0 == 0).any() or (c1 == 0).any():
        return PathResult("impossible", "an end point is singular (a factor of det J is within tolerance of 0)")
    if c0[0] != c1[0]:
        return PathResult("impossible", "c3 = cos(theta3) has opposite signs at the ends")
    if c0[1] != c1[1]:
        return PathResult("impossible", "the factor B has opposite signs at the ends")
    for k, lift in enumerate(joint_lifts(q0, q1)):
        if not _worth_certifying(robot, q0, lift):
            continue
        cert = certify_path(robot, np.stack([q0, lift]))
        if cert.certified:
            which = "shortest lift" if k == 0 else f"theta{k} the other way round"
            return PathResult("certified", f"linear path ({which})", cert, "linear")
    for route in (straight_route(robot, q0, q1, c0[0]), via_c4_route(robot, q0, q1, c0[0])):
        curve = fibre_curve(robot, q0, q1, route, c0[1])
        cert = None if curve is None else _certified_polyline(robot, curve)
        if cert is not None:
            bound = "sampled" if route.rho_bound is None else f"proven >= {route.rho_bound:.3g}"
            reason = (
                f"fibre coordinates over a {len(route.corners) - 1}-leg base path, "
                f"{len(cert.waypoints) - 1} segments; rho {bound}, sampled min {curve.rho_min_sampled:.3g}"
            )
            return PathResult("certified", reason, cert, route.method)
    return PathResult("not_found", "no construction was certified (not expected within a class: please report)")
