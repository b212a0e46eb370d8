"""The fibration of the aspects over ``(theta3, theta4, theta5)``, and paths built from it.

``det J = -a2 c3 B`` with ``B = X c2 + Y s2``, where

    X = (d4 s3 - a2)(d4 s5 + a5) + a2 a5 c4^2,    Y = d4 c3 (d4 s5 + a5)

depend on the *base* ``b = (theta3, theta4, theta5)`` only. Hence ``B = rho cos(theta2 - psi)``
with ``rho = hypot(X, Y)``, ``psi = atan2(Y, X)``: over every base point with ``rho > 0`` the
sign of ``B`` is ``+`` on the open half-circle ``|theta2 - psi| < pi/2`` and ``-`` on the other
one (``docs/aspects.md``). A singularity-free path of one class ``(sign c3, sign B)`` is then
built in fibre coordinates: the base moves with ``theta3`` inside its half-circle of ``c3``,
avoiding ``rho = 0`` (``s5 = -a5/d4`` and ``c4 = 0``), while ``theta2 = psi(b) + phi`` with
``phi`` inside the half-circle of the class's sign of ``B``. ``theta1`` and ``theta6`` do not
enter ``det J``; they interpolate on the shortest way.

This module only builds the curves (dense samples); :func:`transpressor.paths.find_path`
turns them into polylines and certifies them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .limits import LIFT_TOL, lift_value, nearest_turns
from .robot import Transpressor

TWO_PI = 2.0 * np.pi


def wrap(x):
    """Angles to ``[-pi, pi)``."""
    return np.mod(np.asarray(x, dtype=float) + np.pi, TWO_PI) - np.pi


def fibre_xy(robot: Transpressor, base) -> tuple[np.ndarray, np.ndarray]:
    """``(X, Y)`` of ``B = X c2 + Y s2`` at base points ``(..., 3)`` = ``(theta3, theta4, theta5)``."""
    b = np.asarray(base, dtype=float)
    a2, d4, a5 = robot.a2, robot.d4, robot.a5
    s3, c3, c4, s5 = np.sin(b[..., 0]), np.cos(b[..., 0]), np.cos(b[..., 1]), np.sin(b[..., 2])
    u = d4 * s5 + a5
    return (d4 * s3 - a2) * u + a2 * a5 * c4 * c4, d4 * c3 * u


def fibre_coordinates(robot: Transpressor, q) -> tuple[np.ndarray, np.ndarray]:
    """``(rho, psi)`` with ``B = rho cos(theta2 - psi)`` for joint vectors ``(..., 6)``."""
    X, Y = fibre_xy(robot, np.asarray(q, dtype=float)[..., 2:5])
    return np.hypot(X, Y), np.arctan2(Y, X)


def _c4sq_min(lo: float, hi: float) -> float:
    """Minimum of ``cos^2`` over the interval between ``lo`` and ``hi``."""
    lo, hi = min(lo, hi), max(lo, hi)
    if np.floor((hi - np.pi / 2) / np.pi) >= np.ceil((lo - np.pi / 2) / np.pi):
        return 0.0  # contains an odd multiple of pi/2
    return float(min(np.cos(lo) ** 2, np.cos(hi) ** 2))


def rho_min_theta4_leg(robot: Transpressor, theta3: float, theta5: float, theta4_from: float, theta4_to: float) -> float:
    """Exact minimum of ``rho`` while only ``theta4`` moves (``theta3``, ``theta5`` fixed).

    ``X = K + a2 a5 c4^2`` with ``K = (d4 s3 - a2) u`` and ``Y = d4 c3 u`` constant
    (``u = d4 s5 + a5``), so ``min rho = hypot(min |K + a2 a5 s|, Y)`` over the range of
    ``s = c4^2`` on the leg, an interval ``[s_lo, s_hi]`` of ``[0, 1]``.
    """
    a2, d4, a5 = robot.a2, robot.d4, robot.a5
    u = d4 * np.sin(theta5) + a5
    K, Y = (d4 * np.sin(theta3) - a2) * u, d4 * np.cos(theta3) * u
    s_lo = _c4sq_min(theta4_from, theta4_to)
    s_hi = float(max(np.cos(theta4_from) ** 2, np.cos(theta4_to) ** 2))
    if _contains_multiple_of_pi(theta4_from, theta4_to):
        s_hi = 1.0
    s_star = -K / (a2 * a5)
    xmin = 0.0 if s_lo <= s_star <= s_hi else min(abs(K + a2 * a5 * s_lo), abs(K + a2 * a5 * s_hi))
    return float(np.hypot(xmin, Y))


def _contains_multiple_of_pi(lo: float, hi: float) -> bool:
    lo, hi = min(lo, hi), max(lo, hi)
    return bool(np.floor(hi / np.pi) >= np.ceil(lo / np.pi))


def rho_bound_c4_unit(robot: Transpressor, c3_min: float) -> float:
    """Lower bound of ``rho`` anywhere on ``c4^2 = 1`` with ``|c3| >= c3_min``.

    There ``X = (d4 s3 - a2) u + a2 a5``, ``Y = d4 c3 u``. If ``|u| >= delta`` then
    ``rho >= |Y| >= d4 c3_min delta``; otherwise ``rho >= |X| > a2 a5 - (a2 + d4) delta``.
    ``delta = a2 a5 / (a2 + d4 + d4 c3_min)`` equalises the two.
    """
    a2, d4, a5 = robot.a2, robot.d4, robot.a5
    return float(a2 * a5 * d4 * c3_min / (a2 + d4 + d4 * c3_min))


def _half_circle_rep(theta3: float, sign_c3: int) -> float:
    """``theta3`` in ``(-pi/2, pi/2)`` (``c3 > 0``) or ``(pi/2, 3 pi/2)`` (``c3 < 0``), where
    linear interpolation keeps the sign of ``c3`` (and ``|c3| >= min`` of its ends, ``cos``
    being concave there)."""
    return float(wrap(theta3)) if sign_c3 > 0 else float(np.mod(theta3, TWO_PI))


CENTRAL = np.pi / 3  # a half-circle's central band: |c3| >= 1/2, |cos(theta2 - psi)| >= 1/2 in it


def _towards_centre(a: float, b: float, centre: float) -> float | None:
    """Midpoint of ``a, b`` pulled into the central band of ``centre``, or ``None`` if it is in it.

    When both ends lie near the border of their half-circle, the straight interpolation keeps
    the factor small all the way (and its certificate expensive); a kink through the band
    keeps the factor's sign (the band and both ends lie in the same open half-circle, which
    is convex) and lifts it to at least 1/2 of its largest value in the middle.
    """
    mid = 0.5 * (a + b)
    pulled = float(np.clip(mid, centre - CENTRAL, centre + CENTRAL))
    return None if pulled == mid else pulled


@dataclass(frozen=True)
class BaseRoute:
    """A piecewise-linear path of the base ``(theta3, theta4, theta5)``.

    ``corners``: ``(m, 3)`` lifted corner points, from the base of ``q_from`` to a lift of the
    base of ``q_to``. ``rho_bound``: a proven lower bound of ``rho`` along it (``None`` for
    the straight route, which is only sampled).
    """

    method: str
    corners: np.ndarray
    rho_bound: float | None


def straight_route(robot: Transpressor, q0: np.ndarray, q1: np.ndarray, sign_c3: int) -> BaseRoute:
    """``theta3`` inside its half-circle, ``theta4`` and ``theta5`` on their shortest ways."""
    t3a, t3b = _half_circle_rep(q0[2], sign_c3), _half_circle_rep(q1[2], sign_c3)
    start = np.array([q0[2], q0[3], q0[4]])
    step = np.array([t3b - t3a, wrap(q1[3] - q0[3]), wrap(q1[4] - q0[4])])
    corners = [start, start + step]
    t3m = _towards_centre(t3a, t3b, _centre_c3(sign_c3))
    if t3m is not None:
        corners.insert(1, start + 0.5 * step + [t3m - 0.5 * (t3a + t3b), 0.0, 0.0])
    return BaseRoute("fibration", np.stack(corners), None)


def _centre_c3(sign_c3: int) -> float:
    return 0.0 if sign_c3 > 0 else np.pi


def rho_min_theta3_leg(robot: Transpressor, theta3_from: float, theta3_to: float, theta4: float, theta5: float) -> float:
    """Exact minimum of ``rho`` while only ``theta3`` moves inside its half-circle of ``c3``.

    ``(X, Y) = (K', 0) + d4 u (s3, c3)`` with ``K' = a2 a5 c4^2 - a2 u``, so
    ``rho^2 = K'^2 + d4^2 u^2 + 2 K' d4 u s3`` is monotone in ``s3``, and ``s3`` is monotone
    in ``theta3`` on a half-circle of ``c3``: the minimum is at an end of the leg.
    """
    X, Y = fibre_xy(robot, np.array([[theta3_from, theta4, theta5], [theta3_to, theta4, theta5]]))
    return float(np.hypot(X, Y).min())


def via_c4_routes(robot: Transpressor, q0: np.ndarray, q1: np.ndarray, sign_c3: int) -> list[BaseRoute]:
    """Base routes that provably avoid ``rho = 0`` (``docs/aspects.md``, "Planner"), preferred first.

    Legs: ``theta3`` into the central band ``|c3| >= 1/2`` (exact minimum of ``rho`` at a leg
    end, :func:`rho_min_theta3_leg`); ``theta4`` to a multiple of ``pi`` (exact minimum,
    :func:`rho_min_theta4_leg`); ``theta3`` and ``theta5`` on ``c4^2 = 1``
    (:func:`rho_bound_c4_unit` with ``c3_min = 1/2``); ``theta4`` to its target; ``theta3`` to
    its target. A variant makes the half-turn of ``theta4`` that joins the two multiples of
    ``pi`` nearest the ends (when they differ modulo ``2 pi``) at ``theta5 = pi/2``, where
    ``|Y| = d4 |c3| (d4 + a5)``. Each candidate's bound is the minimum over its legs; the
    shortest within a factor of 2 of the largest bound comes first, then the others (a caller
    with joint limits tries them in turn: they wind ``theta2`` differently).
    """
    off = q0[2] - _half_circle_rep(q0[2], sign_c3)
    t3a, t3b = _half_circle_rep(q0[2], sign_c3), _half_circle_rep(q1[2], sign_c3)
    centre = _centre_c3(sign_c3)
    ca, cb = (float(np.clip(t, centre - CENTRAL, centre + CENTRAL)) for t in (t3a, t3b))
    t4a, t5a = float(q0[3]), float(q0[4])
    unit = rho_bound_c4_unit(robot, 0.5)  # the band is convex: |c3| >= 1/2 on the leg between ca and cb
    start = [rho_min_theta3_leg(robot, t3a, ca, t4a, t5a)]

    def finish(t4, t5):
        """``theta4`` from the multiple ``t4`` of ``pi`` to the target lift nearest it, then ``theta3``."""
        t4b = t4 + float(wrap(q1[3] - t4))
        legs = [rho_min_theta4_leg(robot, cb, t5, t4, t4b), rho_min_theta3_leg(robot, cb, t3b, t4b, t5)]
        return [(cb, t4b, t5), (t3b, t4b, t5)], legs

    cands = []
    short = t5a + float(wrap(q1[4] - t5a))
    # theta5 the short way, or the other way round: the two pass the rho = 0 lines on opposite
    # sides, so theta2 (which tracks psi) winds differently, which joint limits may need
    for t5b in (short, short - TWO_PI if short > t5a else short + TWO_PI):
        for m in (np.pi * np.floor(t4a / np.pi), np.pi * np.floor(t4a / np.pi) + np.pi):
            tail, legs = finish(m, t5b)
            bound = min(*start, rho_min_theta4_leg(robot, ca, t5a, t4a, m), unit, *legs)
            cands.append((bound, [(t3a, t4a, t5a), (ca, t4a, t5a), (ca, m, t5a), (cb, m, t5b), *tail]))
    # The half-turn of theta4 at theta5 = pi/2, where u = d4 + a5 is largest.
    m = np.pi * np.round(t4a / np.pi)
    t5s = np.pi / 2 + TWO_PI * np.round((t5a - np.pi / 2) / TWO_PI)
    t5b = t5s + float(wrap(q1[4] - t5s))
    mb = m + np.pi * np.round(float(wrap(q1[3] - m)) / np.pi)  # the multiple of pi nearest the target
    tail, legs = finish(mb, t5b)
    bound = min(*start, rho_min_theta4_leg(robot, ca, t5a, t4a, m), unit, rho_min_theta4_leg(robot, cb, t5s, m, mb), unit, *legs)
    cands.append((bound, [(t3a, t4a, t5a), (ca, t4a, t5a), (ca, m, t5a), (cb, m, t5s), (cb, mb, t5s), (cb, mb, t5b), *tail]))
    best = max(c[0] for c in cands)
    # preferred first: the shortest of those within a factor of 2 of the best bound, then the rest
    good = sorted((c for c in cands if c[0] >= best / 2), key=lambda c: _length(c[1]))
    rest = sorted((c for c in cands if c[0] < best / 2), key=lambda c: -c[0])
    routes = []
    for bound, corners in good + rest:
        C = np.array(corners, dtype=float) + [off, 0.0, 0.0]
        keep = np.concatenate([[True], np.any(np.abs(np.diff(C, axis=0)) > 0, axis=1)])  # drop empty legs
        routes.append(BaseRoute("fibration-via-c4", C[keep], float(bound)))
    return routes


def via_c4_route(robot: Transpressor, q0: np.ndarray, q1: np.ndarray, sign_c3: int) -> BaseRoute:
    """The preferred route of :func:`via_c4_routes` (which see)."""
    return via_c4_routes(robot, q0, q1, sign_c3)[0]


def _length(corners) -> float:
    return float(np.linalg.norm(np.diff(np.asarray(corners, dtype=float), axis=0), axis=1).sum())


@dataclass(frozen=True)
class FibreCurve:
    """Dense samples ``q`` (``(n, 6)``) of a fibre-coordinate curve at parameters ``t``.

    ``corners``: indices of the samples at the base route's corners (the curve is smooth
    between them). ``q[0]`` is ``q_from``; ``q[-1]`` is, per joint, the float nearest the real lift
    ``q_to + 2 pi k`` (within :data:`~transpressor.limits.LIFT_TOL`; ``q_to`` itself where ``k = 0``).
    """

    t: np.ndarray
    q: np.ndarray
    corners: np.ndarray
    route: BaseRoute
    rho_min_sampled: float


def fibre_curve(robot: Transpressor, q0, q1, route: BaseRoute, sign_b: int, n: int = 2048) -> FibreCurve | None:
    """Sample ``theta2 = psi(b(t)) + phi(t)`` along ``route``.

    ``phi`` runs from ``wrap(theta2 - psi)`` at ``q0`` to that at ``q1`` inside the open
    half-circle of ``sign_b`` (centre 0 or ``pi``): linearly, or through the central band
    at ``t = 1/2`` (:func:`_towards_centre`).

    ``psi`` is unwrapped along the samples; the density is doubled until no step of ``psi``
    exceeds 0.5 rad (``None`` when ``rho`` is too close to 0 for that within ``2^16`` samples).
    """
    q0, q1 = np.asarray(q0, dtype=float), np.asarray(q1, dtype=float)
    C = route.corners
    legs = np.linalg.norm(np.diff(C, axis=0), axis=1)
    tc = np.concatenate([[0.0], np.cumsum(legs)])
    tc = tc / tc[-1] if tc[-1] > 0 else np.linspace(0.0, 1.0, len(C))
    centre = 0.0 if sign_b > 0 else np.pi
    rho_a, psi_a = fibre_coordinates(robot, q0)
    _, psi_b = fibre_coordinates(robot, q1)
    phi_a = centre + float(wrap(q0[1] - psi_a - centre))
    phi_b = centre + float(wrap(q1[1] - psi_b - centre))
    phi_m = _towards_centre(phi_a, phi_b, centre)
    tphi, phis = ([0.0, 1.0], [phi_a, phi_b]) if phi_m is None else ([0.0, 0.5, 1.0], [phi_a, phi_m, phi_b])
    kinks = np.union1d(tc, tphi)
    while n <= 2**16:
        t = np.union1d(np.linspace(0.0, 1.0, n), kinks)
        base = np.column_stack([np.interp(t, tc, C[:, k]) for k in range(3)])
        X, Y = fibre_xy(robot, base)
        psi = np.unwrap(np.arctan2(Y, X))
        if np.abs(np.diff(psi)).max() <= 0.5:
            break
        n *= 2
    else:
        return None
    q = np.empty((len(t), 6))
    q[:, 0] = q0[0] + t * wrap(q1[0] - q0[0])
    q[:, 1] = q0[1] + (psi - psi[0]) + (np.interp(t, tphi, phis) - phi_a)
    q[:, 2:5] = base
    q[:, 5] = q0[5] + t * wrap(q1[5] - q0[5])
    q[0] = q0
    # The end: per joint the float nearest the real lift q1 + 2 pi k (q1 itself where k = 0), not
    # q1 + fl(2 pi) k, which misses the lift by k ulps of 2 pi (0.04 rad at 1e15 rad).
    vals = [lift_value(x, 0 if x == e else nearest_turns(x, e)) for x, e in zip(q1.tolist(), q[-1].tolist())]
    lift = np.array([v for v, _ in vals])
    if max(e for _, e in vals) > LIFT_TOL or np.abs(q[-1] - lift).max() >= 1e-9:  # huge lifts: find_path builds at wrapped ends
        return None
    q[-1] = lift
    return FibreCurve(t, q, np.searchsorted(t, kinks), route, float(np.hypot(X, Y).min()))
