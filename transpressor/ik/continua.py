"""Poses with a continuum of IKS, decided from the geometry (not from the polynomial).

Two mechanisms give a whole circle of configurations reaching one pose. Every solver
(:mod:`.analytic`, :mod:`.exact`, :mod:`.sampling`) decides both with the functions here,
so that ``infinite`` is the same from every method, and with one length tolerance,
:func:`reach_tol`, well above rounding: a pose within it of a continuum is reached by a
whole circle of configurations to within the residual tolerance, like an isolated
solution on a border is kept when its residual is below it.

1. ``p_E`` on the ``z1`` axis, ``z_E = +-z1`` (Sect. 3.3 on the axis): rotating the whole
   arm about ``z1`` keeps the pose, see :func:`continuum_band`.
2. ``p5`` on the ``z1`` axis with the arm stretched or folded along it (the elbow on the
   axis too, ``z4 = +-z1``) and the tangent of ``S`` there horizontal: rotating ``theta1``
   and counter-rotating ``theta4`` about the same line keeps the pose, see
   :func:`axis_point_continuum`. In the ``z1``-axis family (Sect. 3.4, ``p5 = p_E +- a5 z1``)
   this happens at the isolated heights of :func:`zaxis_continuum_heights`; for vertical
   ``z_E`` at ``rho_E = a5``.
"""

from __future__ import annotations

import math

from .._jit import njit

REACH_REL_TOL = 1e-12  # times the arm's scale a2 + d4 + a5: the length tolerance of every test here
AXIS_TZ_TOL = 1e-12  # |t_z| below this: the tangent of S at an axis point counts as horizontal


def reach_tol(a2: float, d4: float, a5: float) -> float:
    """Length tolerance of the continuum tests, :data:`REACH_REL_TOL` times ``a2 + d4 + a5``."""
    return REACH_REL_TOL * (a2 + d4 + a5)


@njit(cache=True)
def chain_reaches(L, a2, d4, tol):
    """The 3R chain (links ``a2``, ``d4``) puts ``p5`` at distance ``L`` from the shoulder:
    the triangle inequality ``|a2 - d4| <= L <= a2 + d4``, widened by ``tol``."""
    return abs(a2 - d4) - tol <= L <= a2 + d4 + tol


@njit(cache=True)
def chain_aligned(L, a2, d4, tol):
    """The chain is stretched (``L = a2 + d4``) or folded (``L = |a2 - d4|``), within ``tol``:
    elbow, shoulder and ``p5`` on one line."""
    return abs(L - (a2 + d4)) <= tol or abs(L - abs(a2 - d4)) <= tol


@njit(cache=True)
def axis_point_continuum(h5, tz, a2, d4, tol):
    """Mechanism 2 at a point ``p5`` of ``S`` on the ``z1`` axis, ``h5`` above the shoulder.

    With ``p5`` on the axis, ``z4 . t = -s23 (c1 t_x + s1 t_y) + c23 t_z`` (Sect. 3.4). The
    arm reaches ``p5`` with ``s23 = 0`` only with the elbow on the axis, ``|h5| = a2 + d4`` or
    ``|a2 - d4|``; then ``z4 = +-z1`` and the tangency ``c23 t_z = 0`` holds for every
    ``theta1`` iff ``t_z = 0``. If ``a2 = d4`` and ``p5`` is the shoulder itself, the folded
    arm points anywhere and the directions ``z4`` with ``z4 . t = 0`` form a great circle.
    """
    if abs(h5) <= tol and abs(a2 - d4) <= tol:
        return True
    return chain_aligned(abs(h5), a2, d4, tol) and abs(tz) <= AXIS_TZ_TOL


def _params(robot) -> tuple[float, float, float, float]:
    try:
        return float(robot.a2), float(robot.d4), float(robot.a5), float(robot.d1)
    except AttributeError:
        raise ValueError(f"robot must have a2, d4, a5, d1 (a Transpressor), got {type(robot).__name__}") from None


def continuum_band(robot) -> list[tuple[float, float]]:
    """Heights ``p_Ez`` where ``p_E = (0, 0, p_Ez)`` with ``z_E = +z1`` or ``-z1`` has a continuum of IKS.

    Derivation. ``S`` (radius ``a5`` about ``p_E``, in the ``x_E y_E`` plane) is then the
    horizontal circle of radius ``a5`` centred on the ``z1`` axis at height ``p_Ez``; the sign of
    ``z_E`` does not change it. The arm plane of any ``theta1`` contains ``z1`` and, through
    ``p5`` on ``S``, the radial direction of ``p5``; ``z4`` (the forearm) lies in that plane and
    the tangent ``t`` of ``S`` at ``p5`` is normal to it, so the tangency ``z4 . t = 0`` holds at
    every point of ``S`` the 3R chain can reach, and the closed-form wrist completes each one.
    Every point of ``S`` is at the same distance ``L = sqrt(a5^2 + h^2)``, ``h = p_Ez - d1``, from
    the shoulder ``(0, 0, d1)``, so either the whole circle is reached (a continuum: one
    configuration per ``theta1``) or none of it (0 IKS). The chain reaches distance ``L`` iff
    the triangle ``(a2, d4, L)`` exists, ``|a2 - d4| <= L <= a2 + d4``, in the ``(rho, z)`` plane
    of the arm; the borders are the arm stretched or folded, still a whole circle of
    (singular) configurations. Hence::

        max(0, (a2 - d4)^2 - a5^2)  <=  h^2  <=  (a2 + d4)^2 - a5^2.

    Returns
    -------
    Closed intervals ``(lo, hi)`` of ``p_Ez``, sorted: none if ``a5 > a2 + d4``, one about
    ``d1`` if ``a5 >= |a2 - d4|``, else two, symmetric about ``d1``. The solvers use them
    widened by :func:`reach_tol` (in ``L``).
    """
    a2, d4, a5, d1 = _params(robot)
    top = (a2 + d4) ** 2 - a5 * a5
    if top < 0.0:
        return []
    hi = math.sqrt(top)
    low = (a2 - d4) ** 2 - a5 * a5
    if low <= 0.0:
        return [(d1 - hi, d1 + hi)]
    lo = math.sqrt(low)
    return [(d1 - hi, d1 - lo), (d1 + lo, d1 + hi)]


def zaxis_continuum_heights(robot) -> list[float]:
    """Heights ``p_Ez`` of the ``z1``-axis family (Sect. 3.4) with a continuum of IKS, sorted.

    ``S`` lies in the vertical plane spanned by ``z1`` and ``y_E`` and meets the axis at
    ``p5 = p_E +- a5 z1``, where its tangent is horizontal; by :func:`axis_point_continuum`
    the pose is a continuum iff ``|h +- a5| = a2 + d4`` or ``|a2 - d4|`` (``h = p_Ez - d1``).
    """
    a2, d4, a5, d1 = _params(robot)
    vals = {d1 + sign * side + shift for side in (a2 + d4, abs(a2 - d4)) for sign in (1.0, -1.0) for shift in (a5, -a5)}
    return sorted(vals)
