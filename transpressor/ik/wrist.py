"""Wrist angles ``theta4, theta5, theta6`` from ``T_4`` and ``T_E``.

With ``p5 = p4 + d4 z4`` on the circle ``S`` (paper Sect. 3.2) the last link gives
``x_6 = (p_E - p5) / a5`` and, from ``Rx(-pi/2)`` in the DH step of joint 5,
``z_5 = x_6 x z_E``. Each angle is then read off as an ``atan2`` of projections,
which has no degenerate case at ``theta5 = 0, pi`` (axes 4 and 6 parallel but
offset by ``a5``): the extraction never divides by ``sin(theta5)``.
"""

from __future__ import annotations

import numpy as np
from .._jit import njit


@njit(cache=True)
def wrist_angles_cs(T4, TE, d4, a5):
    """:func:`wrist_angles` and the ``cos, sin`` of ``theta4, theta5`` it computed on the way:
    ``(t4, t5, t6, c4, s4, c5, s5)``, the very values ``np.cos``/``np.sin`` give, so that the
    verifying forward kinematics can reuse them (:func:`.exact.try_arm`)."""
    # x6 = (p_E - p5) / |p_E - p5|, with p5 = p4 + d4 z4
    x6x = TE[0, 3] - T4[0, 3] - d4 * T4[0, 2]
    x6y = TE[1, 3] - T4[1, 3] - d4 * T4[1, 2]
    x6z = TE[2, 3] - T4[2, 3] - d4 * T4[2, 2]
    nx = np.sqrt(x6x * x6x + x6y * x6y + x6z * x6z)
    if nx > 0:
        x6x /= nx
        x6y /= nx
        x6z /= nx
    # z5 = x6 x z_E
    zex, zey, zez = TE[0, 2], TE[1, 2], TE[2, 2]
    z5x = x6y * zez - x6z * zey
    z5y = x6z * zex - x6x * zez
    z5z = x6x * zey - x6y * zex
    t4 = np.arctan2(
        z5x * T4[0, 0] + z5y * T4[1, 0] + z5z * T4[2, 0], -(z5x * T4[0, 1] + z5y * T4[1, 1] + z5z * T4[2, 1])
    )
    c4 = np.cos(t4)
    s4 = np.sin(t4)
    # x5 = c4 x4 + s4 y4, y5 = z4, z5 = s4 x4 - c4 y4 (DH step of joint 4)
    x5x = c4 * T4[0, 0] + s4 * T4[0, 1]
    x5y = c4 * T4[1, 0] + s4 * T4[1, 1]
    x5z = c4 * T4[2, 0] + s4 * T4[2, 1]
    y5x, y5y, y5z = T4[0, 2], T4[1, 2], T4[2, 2]
    t5 = np.arctan2(x6x * y5x + x6y * y5y + x6z * y5z, x6x * x5x + x6y * x5y + x6z * x5z)
    c5 = np.cos(t5)
    s5 = np.sin(t5)
    # x6 = c5 x5 + s5 y5 and y6 = -z5 (DH step of joint 5); x_E = c6 x6 + s6 y6
    ax = c5 * x5x + s5 * y5x
    ay = c5 * x5y + s5 * y5y
    az = c5 * x5z + s5 * y5z
    bx = -(s4 * T4[0, 0] - c4 * T4[0, 1])
    by = -(s4 * T4[1, 0] - c4 * T4[1, 1])
    bz = -(s4 * T4[2, 0] - c4 * T4[2, 1])
    xex, xey, xez = TE[0, 0], TE[1, 0], TE[2, 0]
    t6 = np.arctan2(xex * bx + xey * by + xez * bz, xex * ax + xey * ay + xez * az)
    return t4, t5, t6, c4, s4, c5, s5


@njit(cache=True)
def wrist_angles(T4, TE, d4, a5):
    """``(theta4, theta5, theta6)`` placing joints 4-6 so that ``T_7`` is as close to ``T_E`` as ``T_4`` allows."""
    t4, t5, t6, _c4, _s4, _c5, _s5 = wrist_angles_cs(T4, TE, d4, a5)
    return t4, t5, t6
