"""Configuration labels of IK solutions (vectorised over ``(k, 6)`` joint arrays).

- ``shoulder``: ``+1`` ("shoulder toward p5") when ``x_2`` points towards the wrist point
  ``p5`` (horizontally), ``-1`` ("shoulder flipped", the shoulder flip of Remark 1), ``0``
  with ``p5`` on the ``z1`` axis.
- ``elbow``: ``+1`` ("elbow above") when the elbow lies above the line from the shoulder to
  ``p5`` in the arm plane, ``-1`` ("elbow below") below it, ``0`` when stretched or folded.
- ``sign_c3``, ``sign_b``: signs of the two factors of ``det J = -a2 c3 B``
  (``0`` within :data:`SINGULAR_TOL` of zero); they define the aspect class.
"""

from __future__ import annotations

import numpy as np

from .._jit import njit
from ..determinant import bracket
from ..dh import frames_into

SINGULAR_TOL = 1e-9  # |c3| and |B| / (a2 + d4 + a5)^2 below this: on the singular set
ASPECTS = ((1, 1), (1, -1), (-1, 1), (-1, -1))  # aspect number -> (sign c3, sign B), everywhere
LABELS = ("shoulder", "elbow", "sign_c3", "sign_b")


@njit(cache=True, inline="always")
def _sign(x, tol):
    return 0 if abs(x) <= tol else (1 if x > 0 else -1)


@njit(cache=True)
def labels_from_frames(fr, c1, s1, c2, s2, c3, s3, c4, s5, table, out):
    """Labels into ``out`` (4,) int8 from the frames ``fr[0..4]`` of a solution and the
    cosines and sines of its joint angles the frames were built from.

    The IK kernel calls this with the frames of its verifying forward kinematics, so the labels
    cost no trigonometry; :func:`labels_into` computes the same inputs from ``q`` the same way
    (:func:`.dh.frames_into`), so both give the same labels for the same ``q``, bit for bit.
    """
    a2, d4, a5, d1 = table[1, 1], table[3, 0], table[4, 1], table[0, 0]
    scale = a2 + d4 + a5
    p3x, p3y, p3z = fr[2, 0, 3], fr[2, 1, 3], fr[2, 2, 3] - d1
    p5x, p5y, p5z = fr[4, 0, 3], fr[4, 1, 3], fr[4, 2, 3] - d1
    rho5 = np.sqrt(p5x * p5x + p5y * p5y)
    if rho5 <= 1e-9 * scale:
        out[0] = 0
        hx, hy = c1, s1  # arm plane direction when p5 is on the axis
    else:
        out[0] = 1 if c1 * p5x + s1 * p5y > 0 else -1
        hx, hy = p5x / rho5, p5y / rho5
    r3 = hx * p3x + hy * p3y
    r5 = hx * p5x + hy * p5y
    out[1] = _sign(r5 * p3z - p5z * r3, 1e-9 * scale * scale)
    b = bracket(c2, s2, c3, s3, c4, s5, a2, d4, a5)
    out[2] = _sign(c3, SINGULAR_TOL)
    out[3] = _sign(b, SINGULAR_TOL * scale * scale)


@njit(cache=True)
def labels_into(q, table, out, fr):
    """Labels of one solution ``q`` (6,) into ``out`` (4,) int8; ``fr`` is a (7, 4, 4) work array."""
    frames_into(q, table, fr, 4)
    labels_from_frames(
        fr, np.cos(q[0]), np.sin(q[0]), np.cos(q[1]), np.sin(q[1]), np.cos(q[2]), np.sin(q[2]), np.cos(q[3]), np.sin(q[4]), table, out
    )


@njit(cache=True)
def _labels_kernel(q, table):
    out = np.zeros((q.shape[0], 4), dtype=np.int8)
    fr = np.empty((7, 4, 4))
    for n in range(q.shape[0]):
        labels_into(q[n], table, out[n], fr)
    return out


def configuration_labels(q: np.ndarray, table: np.ndarray) -> np.ndarray:
    """Labels of ``(k, 6)`` solutions as a ``(k, 4)`` int8 array, columns :data:`LABELS`."""
    q = np.ascontiguousarray(np.asarray(q, dtype=float).reshape(-1, 6))
    return _labels_kernel(q, table)


# The general labels use words of their own: the paper's family names (Sect. 3.3-3.4: left/right,
# back/front, elbow up/down as a triangle orientation, wrist flip) mean other things, and one
# row must never say "elbow up" and "elbow down" at once.
_SHOULDER = {1: "shoulder toward p5", -1: "shoulder flipped", 0: "shoulder on axis"}
_ELBOW = {1: "elbow above", -1: "elbow below", 0: "elbow straight"}
_SIGN = {1: "+", -1: "-", 0: "0"}


def aspect_number(sign_c3: int, sign_b: int) -> int:
    """Index into :data:`ASPECTS`, ``-1`` when a sign is 0 (near-singular)."""
    try:
        return ASPECTS.index((int(sign_c3), int(sign_b)))
    except ValueError:
        return -1


def generic_name(shoulder: int, elbow: int, sign_c3: int, sign_b: int) -> str:
    """General labels such as ``"shoulder toward p5, elbow above, aspect 1 (c3+ B-)"``."""
    k = aspect_number(sign_c3, sign_b)
    aspect = f"aspect {k}" if k >= 0 else "near-singular"
    return f"{_SHOULDER[shoulder]}, {_ELBOW[elbow]}, {aspect} (c3{_SIGN[sign_c3]} B{_SIGN[sign_b]})"
