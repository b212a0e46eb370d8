"""Certified singularity-free joint paths (paper Sect. 4).

A path is piecewise linear in joint space, ``theta(lambda) = q_k + lambda (q_{k+1} - q_k)``
on each segment. The certifier (:func:`certify_path`, :class:`PathCertificate`,
:func:`lipschitz_bound`) lives in :mod:`transpressor.certify` and is re-exported here;
this module searches for paths that it certifies.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from .fibration import FibreCurve, fibre_curve, straight_route, via_c4_routes
from .certify import JOINT_MAP_REFUSAL, MIN_WIDTH, PathCertificate, _det_along, _monomials, certify_path, lipschitz_bound  # noqa: F401
from .limits import EXACT_LIFT, LIFT_TOL, _TWO_PI, _TWO_PI_SHIFT, _fixed, as_limits, lift_value, nearest_turns, path_within_limits
from .robot import Transpressor
from .singularity import aspect_class, det_scale
from .validation import joint_vector
from .dh import wrap_angle


@dataclass(frozen=True)
class PathResult:
    """Outcome of :func:`find_path`.

    ``status``: ``"certified"``, ``"impossible"`` (the ends differ in the sign of a factor of
    ``det J``, or an end is singular) or ``"not_found"`` (no construction was certified; not
    expected within a class, see ``docs/aspects.md``). ``method``: the construction of the
    certified path, ``"linear"`` (a straight joint path over a ``2 pi`` lift), ``"fibration"``
    (fibre coordinates over the straight base path) or ``"fibration-via-c4"`` (over the base
    route through ``c4^2 = 1``); ``None`` otherwise. ``within_limits``: for a certified path
    found with joint limits, whether the whole path stays inside them (exact, piecewise linear:
    :func:`transpressor.limits.path_within_limits`); ``None`` when no limits were given.
    ``end_turns``: for a certified path, the integers ``k`` with ``end = q_to + 2 pi k`` per
    joint to within :data:`~transpressor.limits.LIFT_TOL` (proven, exact arithmetic; Python
    ints, exact for any lift); ``None`` otherwise.
    """

    status: str
    reason: str
    certificate: PathCertificate | None = None
    method: str | None = None
    within_limits: bool | None = None
    end_turns: tuple[int, ...] | None = None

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


def _turns_to(q_to: np.ndarray, near: np.ndarray) -> list[int]:
    """Per joint, the integer ``k`` that puts ``q_to + 2 pi k`` nearest ``near`` (exact arithmetic)."""
    return [0 if a == b else nearest_turns(float(a), float(b)) for a, b in zip(q_to, near)]


def _lift(q_to: np.ndarray, turns) -> tuple[np.ndarray, float]:
    """``(v, err)``: per joint the float nearest ``q_to + 2 pi turns`` and the largest error bound."""
    vals = [lift_value(float(x), k) for x, k in zip(q_to, turns)]
    return np.array([v for v, _ in vals]), max(e for _, e in vals)


def shortest_lift(q_from: np.ndarray, q_to: np.ndarray) -> np.ndarray:
    """``q_to + 2 pi k`` with each joint moving by at most ``pi`` from ``q_from``: per joint the float
    nearest the real lift (:func:`transpressor.limits.lift_value`; ``q_to`` itself where ``k = 0``)."""
    q_from, q_to = np.asarray(q_from, dtype=float), np.asarray(q_to, dtype=float)
    return _lift(q_to, _turns_to(q_to, q_from))[0]


def joint_lifts(q_from, q_to):
    """The shortest lift first, then each joint taken the other way round (floats nearest the real lifts)."""
    q_from, q_to = np.asarray(q_from, dtype=float), np.asarray(q_to, dtype=float)
    for turns in _lift_turns(q_from, q_to):
        yield _lift(q_to, turns)[0]


def _lift_turns(q_from: np.ndarray, q_to: np.ndarray) -> list[list[int]]:
    """The turns of :func:`joint_lifts`: the shortest, then one joint the other way round."""
    base = _turns_to(q_to, q_from)
    out = [base]
    for i in range(6):
        alt = list(base)
        v, _ = lift_value(float(q_to[i]), base[i])
        alt[i] += -1 if v > q_from[i] else 1
        out.append(alt)
    return out


def end_turns(q_to, end) -> tuple[tuple[int, ...], float]:
    """``(k, err)``: the integers ``k`` and a proven bound ``err >= max_j |end_j - q_to_j - 2 pi k_j|``.

    Exact integer arithmetic on the floats (``2 pi`` to 1400 fractional bits, which adds at most
    ``|k| 2^-1401``), rounded up: the check that a path ends at a ``2 pi`` lift of ``q_to``.
    """
    q_to, end = np.asarray(q_to, dtype=float), np.asarray(end, dtype=float)
    turns = tuple(_turns_to(q_to, end))
    worst = 0.0
    for x, e, k in zip(q_to.tolist(), end.tolist(), turns):
        D = abs(_fixed(e) - _fixed(x) - k * _TWO_PI)  # |end - q_to - k P| 2^1400, exact
        bound = D / (1 << _TWO_PI_SHIFT)  # correctly rounded: within a factor 1 + u
        tail = math.ldexp(float(abs(k)), -1401) + 2.0**-1074
        worst = max(worst, math.nextafter(bound * (1 + 2.0**-52) + tail, math.inf))
    return turns, worst


def _snap_end(W: np.ndarray, q_to: np.ndarray) -> np.ndarray | None:
    """``W`` with its last waypoint replaced by the float lift of ``q_to`` nearest it, or ``None`` when
    that lift is not representable within :data:`~transpressor.limits.LIFT_TOL` (huge joint values)."""
    end, err = _lift(q_to, _turns_to(q_to, W[-1]))
    if err > LIFT_TOL:
        return None
    W = np.array(W, dtype=float)
    W[-1] = end
    return W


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


BIG_LIFT = 64 * np.pi  # beyond this |q_from| the constructions run at the wrapped start


def _from_wrapped_start(robot: Transpressor, q0: np.ndarray, q1: np.ndarray, limits) -> PathResult:
    """:func:`find_path` for a start with huge lifts: built from ``wrap(q0)`` (det J is 2 pi-periodic),
    shifted back by the same whole turns, its end replaced by the float lift of ``q1`` nearest it,
    and certified again as it is returned (rounding at ``|q| ~ 1e15`` can defeat that
    certificate: then ``"not_found"``, saying so)."""
    shift = q0 - wrap_angle(q0)
    box = None if limits is None else as_limits(limits) - shift[:, None]
    # q1 lies within pi of q0 (find_path's target), so at large |q0| q1 - shift is exact (within a
    # factor 2 of the shift: Sterbenz) and so is adding the shift back (elsewhere the end is snapped).
    # Where float64 holds no other lift near q0, a construction must end at q1 itself: those that
    # end at another lift there are passed over.
    def holds(end: np.ndarray) -> bool:
        return _lift(q1, _turns_to(q1, end + shift))[1] <= LIFT_TOL

    inner = _find_path(robot, q0 - shift, q1 - shift, box, holds)
    if inner.status != "certified":
        return inner
    W = np.asarray(inner.certificate.waypoints) + shift
    W[0] = q0
    W = _snap_end(W, q1)
    if W is None:
        return PathResult("not_found", f"the path built at the wrapped start ends at a 2 pi lift of q_to that float64 cannot hold "
                                       f"within {LIFT_TOL:g} rad at |q| ~ {np.max(np.abs(q0)):.1e}")
    cert = certify_path(robot, W)
    if not cert.certified:
        return PathResult("not_found", f"a path built at the wrapped start lost its certificate to rounding at |q| ~ {np.max(np.abs(q0)):.1e}")
    return dataclasses.replace(inner, certificate=cert, reason=inner.reason + " (built at the wrapped start, shifted back by whole turns)")


def _representable_target(q0: np.ndarray, q1: np.ndarray) -> np.ndarray:
    """The lift of ``q1`` nearest ``q0`` per joint, as floats within ``LIFT_TOL``; ``ValueError`` if float64 cannot hold it."""
    turns = _turns_to(q1, q0)
    out = np.empty(6)
    for j, (x, k) in enumerate(zip(q1.tolist(), turns)):
        v, err = lift_value(x, k)
        if err > LIFT_TOL:
            raise ValueError(
                f"q_to[{j}]: its 2 pi lift nearest q_from[{j}] = {q0[j]:.17g} is not representable in float64 within "
                f"{LIFT_TOL:g} rad (floats are {math.ulp(v):.3g} apart there, exact lifts need |q| < {EXACT_LIFT:g}): "
                f"give q_to[{j}] as the lift you mean (within pi of q_from[{j}]), or start from q_from wrapped to (-pi, pi]"
            )
        out[j] = v
    return out


def _find_path_mapped(robot: Transpressor, q0: np.ndarray, q1: np.ndarray, limits) -> PathResult:
    """:func:`find_path` for a robot with a URDF joint map ``theta = joint_sign * q + joint_offset``.

    The constructions run in DH angles on the bare arm (the map is affine: straight joint paths
    stay straight, and ``det J`` only gains the factor ``prod(joint_sign)``); the waypoints are
    mapped back to joint values on the lift of ``q0``, the end set to the lift ``q1 + 2 pi k``
    itself, and that float polyline is certified again with the map taken exactly
    (:func:`certify_path`), so the certificate is about the very waypoints returned.
    """
    sign = np.ones(6) if robot.joint_sign is None else np.asarray(robot.joint_sign, dtype=float)
    offset = np.zeros(6) if robot.joint_offset is None else np.asarray(robot.joint_offset, dtype=float)
    box = None
    if limits is not None:
        with np.errstate(invalid="ignore"):  # infinite bounds stay infinite
            box = np.sort(as_limits(limits) * sign[:, None] + offset[:, None], axis=1)  # a flipped joint swaps its bounds
    inner = _find_path(Transpressor(*robot.params), robot.to_dh(q0), robot.to_dh(q1), box)
    if inner.status != "certified":
        return inner
    W = (np.asarray(inner.certificate.waypoints, dtype=float) - offset) * sign
    W += q0 - W[0]  # rounding only (W[0] maps q0 there and back): the same shift for every waypoint
    W[0] = q0
    W[-1] = q1 + 2 * np.pi * np.round((W[-1] - q1) / (2 * np.pi))  # end on a lift of q_to, not near one
    cert = certify_path(robot, W)
    if not cert.certified:  # rounding of the map moved a waypoint onto a singularity: never hidden
        return PathResult("not_found", f"the path found in DH angles, mapped to the joint values, is not certified: {cert.reason}")
    return dataclasses.replace(inner, certificate=cert)


def find_path(robot: Transpressor, q_from, q_to, limits=None) -> PathResult:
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
    q_from, q_to : ``(6,)`` joint vectors: the robot's joint values (radians, any lift; with a
        URDF joint map the file's, ``theta = joint_sign * q + joint_offset`` in DH angles).
    limits : optional ``(6, 2)`` joint limits (in joint values): constructions whose certified path leaves them
        are passed over for the next (every via-``c4`` route is then tried); if all leave them,
        the first certified path is returned with ``within_limits=False`` and ``reason`` saying so.

    Returns
    -------
    PathResult
        With the certificate (its ``waypoints``, joint values like ``q_from``, start at
        ``q_from`` exactly and end at a ``2 pi`` lift of ``q_to``: ``end = q_to + 2 pi end_turns``
        per joint to within :data:`~transpressor.limits.LIFT_TOL` (``1e-12`` rad), proven by exact
        arithmetic, and ``q_to`` itself, bit for bit, on a joint with ``end_turns = 0``) and the
        ``method`` used. The certificate is that of the returned waypoints (with a joint map, the
        map taken exactly).

    Raises
    ------
    ValueError
        Bad arguments, or joint values so large that the lift of ``q_to`` nearest ``q_from``
        cannot be held by a float within ``LIFT_TOL`` (a lift other than ``q_to`` itself needs
        ``|q| < 16384`` rad): the message names the joint.
    """
    q0, q1 = joint_vector(q_from, "q_from"), joint_vector(q_to, "q_to")
    near = _representable_target(q0, q1)  # equal to q1 where it is already within pi of q0
    result = _find_path(robot, q0, near, limits)
    if result.status != "certified":
        return result
    W = np.asarray(result.certificate.waypoints)
    S = _snap_end(W, q1)  # constructions end at lifts of `near`: one rounding from q1's own lift
    if S is None:
        return PathResult("not_found", f"the certified path ends at a 2 pi lift of q_to that float64 cannot hold within {LIFT_TOL:g} rad")
    if not np.array_equal(S[-1], W[-1]):
        cert = certify_path(robot, S)
        if not cert.certified:
            return PathResult("not_found", f"the path's end, moved by {np.abs(S[-1] - W[-1]).max():.2g} rad onto the exact lift of q_to, "
                                           f"lost its certificate: {cert.reason}")
        result = dataclasses.replace(result, certificate=cert)
    turns, err = end_turns(q1, result.certificate.waypoints[-1])
    if err > LIFT_TOL or not np.array_equal(result.certificate.waypoints[0], q0):  # an internal invariant, never a user error
        raise RuntimeError(f"internal error: find_path's end is {err:.3g} rad from a lift of q_to, or its start moved")
    result = dataclasses.replace(result, end_turns=turns)
    if limits is None:
        return result
    return dataclasses.replace(result, within_limits=path_within_limits(result.certificate.waypoints, as_limits(limits)))


def _find_path(robot: Transpressor, q0: np.ndarray, q1: np.ndarray, limits, holds=None) -> PathResult:
    """:func:`find_path` on validated ends, each construction ending at the float lift of ``q1``
    nearest it (:func:`_snap_end`), without the final end and limits checks. ``holds(end)``: can
    the caller hold that end at its own scale (huge starts, :func:`_from_wrapped_start`)? A
    construction whose end it cannot hold is passed over."""
    c0, c1 = aspect_class(robot, np.stack([q0, q1]))
    if (c0 == 0).any() or (c1 == 0).any():
        c3, b = robot.det_factors(np.stack([q0, q1]))
        if np.any(c3 == 0) or np.any(b == 0):  # det J = 0 at an end, exactly: no path avoids it
            return PathResult("impossible", "an end point is singular (det J = 0 there)")
        return PathResult("not_found", "an end point is near-singular (a factor of det J within SINGULAR_TOL of 0): "
                                       "not decided (its aspect is not resolved at this precision)")
    if np.max(np.abs(q0)) > BIG_LIFT:
        return _from_wrapped_start(robot, q0, q1, limits)
    if robot.joint_offset is not None or robot.joint_sign is not None:  # after the wrap: the map is applied to small values
        return _find_path_mapped(robot, q0, q1, limits)
    if c0[0] != c1[0]:
        return PathResult("impossible", "c3 = cos(theta3) has opposite signs at the ends")
    if c0[1] != c1[1]:
        return PathResult("impossible", "the factor B has opposite signs at the ends")
    box = None if limits is None else as_limits(limits)
    outside: PathResult | None = None  # the first certified path that leaves the limits
    passed_over = 0  # constructions ending at a lift float64 cannot hold (at the caller's scale)

    def accept(result: PathResult) -> bool:
        nonlocal outside
        if box is None or path_within_limits(result.certificate.waypoints, box):
            return True
        outside = outside or result
        return False

    for k, turns in enumerate(_lift_turns(q0, q1)):
        lift, err = _lift(q1, turns)
        if err > LIFT_TOL or (holds is not None and not holds(lift)):
            passed_over += 1  # float64 cannot hold that lift (here, or at the caller's scale)
            continue
        if not _worth_certifying(robot, q0, lift):
            continue
        cert = certify_path(robot, np.stack([q0, lift]))
        if cert.certified:
            which = "shortest lift" if k == 0 else f"joint {k} the other way round"
            result = PathResult("certified", f"linear path ({which})", cert, "linear")
            if accept(result):
                return result
    # the straight base path, then every via-c4 route, preferred first (they wind theta2 differently)
    routes = [straight_route(robot, q0, q1, c0[0]), *via_c4_routes(robot, q0, q1, c0[0])]
    # A fibre path with a small margin (it passes near rho = 0) is kept only if no other route
    # certifies a larger one: a path to execute should stay clear of the singular set.
    clear = 0.01 * robot.a2 * det_scale(robot)
    found: list[PathResult] = []
    for route in routes:
        curve = fibre_curve(robot, q0, q1, route, c0[1])  # ends at the float lift of q1 nearest its end
        if curve is not None and holds is not None and not holds(curve.q[-1]):
            curve, passed_over = None, passed_over + 1
        cert = None if curve is None else _certified_polyline(robot, curve)
        if cert is not None:
            bound = "sampled" if route.rho_bound is None else f">= {route.rho_bound:.3g} (the route's bound, in floating point)"
            reason = (
                f"fibre coordinates over a {len(route.corners) - 1}-leg base path, "
                f"{len(cert.waypoints) - 1} segments; rho {bound}, sampled min {curve.rho_min_sampled:.3g}"
            )
            result = PathResult("certified", reason, cert, route.method)
            if accept(result):
                if cert.lower_bound >= clear:
                    return result
                found.append(result)
    if found:
        return max(found, key=lambda r: r.certificate.lower_bound)
    if outside is not None:
        return dataclasses.replace(outside, reason=outside.reason + "; it leaves the joint limits (no construction stayed inside)")
    if passed_over:
        raise ValueError(
            f"q_from: so large that float64 holds few 2 pi lifts of q_to near it within {LIFT_TOL:g} rad "
            f"(only q_to itself beyond |q| = {EXACT_LIFT:g}), and no path ending at one of those was certified "
            f"({passed_over} constructions end at lifts float64 cannot hold): start from q_from wrapped to (-pi, pi]"
        )
    return PathResult("not_found", "no construction was certified (not expected within a class: please report)")
