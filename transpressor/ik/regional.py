"""Inverse kinematics of the regional 3R chain (paper Sect. 3.1).

The first three joints place the wrist point ``p5`` (the origin of ``T_5``).
In the arm plane spanned by ``x_2`` and ``z_1``, with ``p5`` relative to the
shoulder at ``(s*rho, h)`` (``s = +1``: ``theta1`` points at ``p5``, ``s = -1``:
shoulder flip), the elbow is at ``a2 (c2, s2)`` and ``z_4 = (-s23, c23)``
points from the elbow to ``p5`` (``p5 = p3 + d4 z_4``). ``e = +-1`` picks the
elbow branch. On the ``z1`` axis (``rho = 0``) ``theta1`` is free.
"""

from __future__ import annotations

import numpy as np
from .._jit import njit

AXIS_TOL = 1e-9  # |rho| below this (times the arm's scale) counts as "on the z1 axis"


@njit(cache=True)
def planar_2r_z4(rho_s, h, e, a2, d4):
    """:func:`planar_2r` and ``p5 - p3`` in the arm plane: ``(ok, theta2, theta3, ex, ez)``.

    ``(ex, ez) / d4`` is ``z_4 = (-s23, c23)`` without the rounding of ``sin``/``cos`` of
    ``theta2 + theta3`` (the exact solver's tangency test, :func:`.exact.arm_tangency`).
    """
    L2 = rho_s * rho_s + h * h
    L = np.sqrt(L2)
    if L < 1e-300:
        return False, 0.0, 0.0, 0.0, 0.0
    cb = (a2 * a2 + L2 - d4 * d4) / (2.0 * a2 * L)
    if cb > 1.0:
        if cb > 1.0 + 1e-12:
            return False, 0.0, 0.0, 0.0, 0.0
        cb = 1.0
    elif cb < -1.0:
        if cb < -1.0 - 1e-12:
            return False, 0.0, 0.0, 0.0, 0.0
        cb = -1.0
    # The elbow direction (c2, s2) is the unit vector to p5 turned by e * beta, cos(beta) = cb
    # (law of cosines): theta2 = atan2(h, rho_s) + e * acos(cb), by a rotation instead of trig.
    sb = np.sqrt((1.0 - cb) * (1.0 + cb))
    ux = rho_s / L
    uz = h / L
    c2 = cb * ux - e * sb * uz
    s2 = cb * uz + e * sb * ux
    t2 = np.arctan2(s2, c2)
    ex = rho_s - a2 * c2
    ez = h - a2 * s2
    t23 = np.arctan2(-ex, ez)  # z4 = (-s23, c23) = (p5 - p3) / d4
    return True, t2, t23 - t2, ex, ez


@njit(cache=True)
def planar_2r(rho_s, h, e, a2, d4):
    """Solve the planar chain for ``(theta2, theta3)``; returns ``(ok, theta2, theta3)``.

    ``rho_s`` is the signed horizontal coordinate of ``p5`` along ``x_2``.
    """
    ok, t2, t3, _ex, _ez = planar_2r_z4(rho_s, h, e, a2, d4)
    return ok, t2, t3


@njit(cache=True)
def shoulder_flip(t1, t2, t3):
    """The shoulder flip ``(t1 + pi, pi - t2, pi - t3)`` of a 3R solution (Remark 1), ``t1`` kept
    in ``(-pi, pi]``: the same elbow and wrist points, hence the same ``z_4``."""
    return (t1 + np.pi if t1 <= 0.0 else t1 - np.pi), np.pi - t2, np.pi - t3


@njit(cache=True)
def regional_branch(px, py, h, s, e, a2, d4):
    """One branch ``(s, e)`` for ``p5 - d1 e_z = (px, py, h)``; returns ``(ok, t1, t2, t3)``."""
    rho = np.sqrt(px * px + py * py)
    t1 = np.arctan2(py, px)
    if s > 0:
        ok, t2, t3, _ex, _ez = planar_2r_z4(rho, h, e, a2, d4)
        return ok, t1, t2, t3
    ok, t2, t3, _ex, _ez = planar_2r_z4(rho, h, -e, a2, d4)
    if ok:
        t1, t2, t3 = shoulder_flip(t1, t2, t3)
    else:
        t1 = t1 + np.pi if t1 <= 0.0 else t1 - np.pi
    return ok, t1, t2, t3


@njit(cache=True, inline="always")
def z4_axis(t1, t2, t3):
    """Direction of axis 4 in world coordinates, ``-s23 x_2 + c23 z_1``, as 3 floats."""
    s23 = np.sin(t2 + t3)
    return -s23 * np.cos(t1), -s23 * np.sin(t1), np.cos(t2 + t3)


@njit(cache=True)
def _regional_batch(p5, a2, d4, d1, scale):
    n = p5.shape[0]
    out = np.full((n, 4, 3), np.nan)
    ok = np.zeros((n, 4), dtype=np.bool_)
    axis = np.zeros(n, dtype=np.bool_)
    for k in range(n):
        px, py, h = p5[k, 0], p5[k, 1], p5[k, 2] - d1
        axis[k] = np.sqrt(px * px + py * py) <= AXIS_TOL * scale
        b = 0
        for s in (1.0, -1.0):
            for e in (1.0, -1.0):
                good, t1, t2, t3 = regional_branch(px, py, h, s, e, a2, d4)
                if good:
                    ok[k, b] = True
                    out[k, b, 0] = t1
                    out[k, b, 1] = t2
                    out[k, b, 2] = t3
                b += 1
    return out, ok, axis


BRANCHES = ((1, 1), (1, -1), (-1, 1), (-1, -1))  # (shoulder s, elbow e) in output order


def solve_regional(p5, a2: float, d4: float, d1: float = 0.0):
    """All 3R solutions reaching the wrist point(s) ``p5``.

    Parameters
    ----------
    p5 : array ``(3,)`` or ``(N, 3)``
        Wrist point(s) in the base frame.

    Returns
    -------
    theta : ``(N, 4, 3)`` angles ``(theta1, theta2, theta3)`` per branch of :data:`BRANCHES`
        (NaN where that branch cannot reach ``p5``).
    ok : ``(N, 4)`` bool, branch reaches ``p5``.
    on_axis : ``(N,)`` bool. Where true, ``p5`` is on the ``z1`` axis and ``theta1`` is
        free: every ``theta1`` with the same ``(theta2, theta3)`` reaches ``p5``.
    """
    arr = np.atleast_2d(np.asarray(p5, dtype=float))
    if arr.ndim != 2 or arr.shape[1] != 3:
        raise ValueError(f"p5 must have shape (3,) or (N, 3), got {np.shape(p5)}")
    if not np.all(np.isfinite(arr)):
        raise ValueError("p5 contains NaN or infinite values")
    return _regional_batch(np.ascontiguousarray(arr), float(a2), float(d4), float(d1), float(a2 + d4))
