"""Configuration labels of IK solutions (vectorised over ``(k, 6)`` joint arrays).

- ``shoulder``: ``+1`` when ``x_2`` points towards the wrist point ``p5`` (horizontally),
  ``-1`` for the shoulder flip of Remark 1, ``0`` with ``p5`` on the ``z1`` axis.
- ``elbow``: ``+1`` (up) when the elbow lies above the line from the shoulder to ``p5``
  in the arm plane, ``-1`` (down) below it, ``0`` when stretched or folded.
- ``sign_c3``, ``sign_b``: signs of the two factors of ``det J = -a2 c3 B``
  (``0`` within :data:`SINGULAR_TOL` of zero); they define the aspect class.
"""

from __future__ import annotations

import numpy as np

from .. import determinant
from ..dh import frames

SINGULAR_TOL = 1e-9  # |c3| and |B| / (a2 + d4 + a5)^2 below this: on the singular set


def _sign(x: np.ndarray, tol: float) -> np.ndarray:
    return np.where(np.abs(x) <= tol, 0, np.sign(x)).astype(np.int8)


def configuration_labels(q: np.ndarray, table: np.ndarray) -> dict[str, np.ndarray]:
    """Labels for ``(k, 6)`` solutions, each an ``int8`` array of length ``k``."""
    q = np.asarray(q, dtype=float).reshape(-1, 6)
    a2, d4, a5 = table[1, 1], table[3, 0], table[4, 1]
    scale = a2 + d4 + a5
    if len(q) == 0:
        empty = np.zeros(0, dtype=np.int8)
        return {"shoulder": empty, "elbow": empty, "sign_c3": empty, "sign_b": empty}
    fr = frames(q, table)
    p3 = fr[:, 2, :3, 3] - fr[:, 0, :3, 3] - np.array([0.0, 0.0, table[0, 0]])
    p5 = fr[:, 4, :3, 3] - np.array([0.0, 0.0, table[0, 0]])
    x2 = np.column_stack([np.cos(q[:, 0]), np.sin(q[:, 0])])
    rho5 = np.hypot(p5[:, 0], p5[:, 1])
    on_axis = rho5 <= 1e-9 * scale
    shoulder = np.where(on_axis, 0, np.sign(np.einsum("ij,ij->i", x2, p5[:, :2]))).astype(np.int8)
    # Horizontal direction of the arm plane: towards p5, or x2 when p5 is on the axis.
    hdir = np.where(on_axis[:, None], x2, p5[:, :2] / np.maximum(rho5, 1e-300)[:, None])
    r3 = np.einsum("ij,ij->i", hdir, p3[:, :2])
    r5 = np.einsum("ij,ij->i", hdir, p5[:, :2])
    cross = r5 * p3[:, 2] - p5[:, 2] * r3
    elbow = _sign(cross, 1e-9 * scale * scale)
    c3 = determinant.det_factor_c3(q)
    b = determinant.det_factor_bracket(a2, d4, a5, q)
    return {
        "shoulder": shoulder,
        "elbow": elbow,
        "sign_c3": _sign(c3, SINGULAR_TOL),
        "sign_b": _sign(b, SINGULAR_TOL * scale * scale),
    }


def generic_names(labels: dict[str, np.ndarray]) -> list[str]:
    """Readable names such as ``"shoulder front, elbow up, c3+ B-"``."""
    sh = {1: "shoulder front", -1: "shoulder back", 0: "shoulder on axis"}
    el = {1: "elbow up", -1: "elbow down", 0: "elbow stretched"}
    sg = {1: "+", -1: "-", 0: "0"}
    return [
        f"{sh[int(s)]}, {el[int(e)]}, c3{sg[int(c)]} B{sg[int(b)]}"
        for s, e, c, b in zip(labels["shoulder"], labels["elbow"], labels["sign_c3"], labels["sign_b"])
    ]
