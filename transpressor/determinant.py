"""Closed-form Jacobian determinant (paper Eq. (determinant), Sect. 4).

``det J = -a2 c3 B(theta)`` with
``B = ((s3 d4^2 - a2 d4) s5 + a5 (a2 c4^2 + d4 s3 - a2)) c2 + s2 d4 c3 (s5 d4 + a5)``.
The sign convention is that of the geometric Jacobian with rows ``(v, omega)``
(Pinocchio's ordering); checked against ``det`` of Pinocchio's Jacobian in the tests.

Erratum: the paper's simplification for ``theta4 = 0`` (Eq. (det-factored)) drops a
term. The correct form, implemented in :func:`det_theta4_zero`, is
``-a2 d4 c3 ((d4 sin(theta2+theta3) - a2 c2) s5 + a5 sin(theta2+theta3))``.
"""

from __future__ import annotations

import numpy as np

from ._jit import njit
from .dh import as_joint_batch


@njit(cache=True)
def bracket(c2, s2, c3, s3, c4, s5, a2, d4, a5):
    """``B`` from the sines and cosines of the joint angles; scalars or arrays alike.

    The one implementation of the bracket: used by :func:`det_factor_bracket`, the label
    kernel of the IK and the path certifier.
    """
    return ((s3 * d4 * d4 - a2 * d4) * s5 + a5 * (a2 * c4 * c4 + d4 * s3 - a2)) * c2 + s2 * d4 * c3 * (s5 * d4 + a5)


def _trig(q):
    qs, single = as_joint_batch(q)
    return np.cos(qs), np.sin(qs), qs, single


def _out(x, single):
    return x[0] if single else x


def det_factor_c3(q) -> np.ndarray:
    """First factor of ``det J``: ``cos(theta3)`` (zero at the elbow singularity)."""
    c, _, _, single = _trig(q)
    return _out(c[:, 2], single)


def det_factor_bracket(a2: float, d4: float, a5: float, q) -> np.ndarray:
    """Second factor ``B(theta)`` of ``det J = -a2 c3 B``."""
    c, s, _, single = _trig(q)
    b = bracket(c[:, 1], s[:, 1], c[:, 2], s[:, 2], c[:, 3], s[:, 4], float(a2), float(d4), float(a5))
    return _out(b, single)


def det_jacobian(a2: float, d4: float, a5: float, q) -> np.ndarray:
    """Closed-form ``det J`` of the Transpressor, vectorised over ``(N, 6)``."""
    return -a2 * det_factor_c3(q) * det_factor_bracket(a2, d4, a5, q)


def det_theta4_zero(a2: float, d4: float, a5: float, q) -> np.ndarray:
    """Corrected factorisation of ``det J`` valid when ``theta4 = 0`` (see module erratum)."""
    c, s, qs, single = _trig(q)
    s23 = np.sin(qs[:, 1] + qs[:, 2])
    d = -a2 * d4 * c[:, 2] * ((d4 * s23 - a2 * c[:, 1]) * s[:, 4] + a5 * s23)
    return _out(d, single)


def det_theta4_zero_as_printed(a2: float, d4: float, a5: float, q) -> np.ndarray:
    """The paper's printed Eq. (det-factored); kept only to document that it is wrong."""
    c, s, qs, single = _trig(q)
    s23 = np.sin(qs[:, 1] + qs[:, 2])
    d = -a2 * d4 * c[:, 2] * (((s[:, 2] + s[:, 1] * c[:, 2]) * d4 - a2) * s[:, 4] + a5 * s23)
    return _out(d, single)
