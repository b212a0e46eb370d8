"""Singular set and aspect classes (paper Sect. 4).

``det J = -a2 c3 B(theta)``: the singular set is ``c3 = 0`` (elbow stretched or folded)
or ``B = 0``. By continuity a path without singularity keeps both signs, so the class
``(sign c3, sign B)`` is an invariant of the aspects; a configuration within
:data:`SINGULAR_TOL` of either factor vanishing is reported as near-singular (class 0).
"""

from __future__ import annotations

import numpy as np

from .ik.labels import ASPECTS, SINGULAR_TOL  # noqa: F401  (one definition: the IK labels use them too)
from .robot import Transpressor



def det_scale(robot: Transpressor) -> float:
    """An upper bound of ``|B|`` over all configurations (each monomial with ``|sin|, |cos| <= 1``)."""
    a2, d4, a5 = robot.a2, robot.d4, robot.a5
    return 2 * d4 * d4 + a2 * d4 + 2 * a5 * a2 + 2 * a5 * d4


def aspect_class(robot: Transpressor, q) -> np.ndarray:
    """``(k, 2)`` int array of ``(sign c3, sign B)``; 0 where the factor is within tolerance of zero."""
    c3, b = robot.det_factors(np.atleast_2d(q))
    scale = (robot.a2 + robot.d4 + robot.a5) ** 2
    sc = np.where(np.abs(c3) <= SINGULAR_TOL, 0, np.sign(c3))
    sb = np.where(np.abs(b) <= SINGULAR_TOL * scale, 0, np.sign(b))
    return np.column_stack([sc, sb]).astype(int)


def near_singular(robot: Transpressor, q) -> np.ndarray:
    """Whether each configuration is within tolerance of the singular set."""
    return (aspect_class(robot, q) == 0).any(axis=1)


def aspect_index(signs) -> np.ndarray:
    """Aspect number ``0..3`` of each ``(sign c3, sign B)`` row in the fixed order of
    :data:`ASPECTS` (the same for every pose and design: the four classes are the four aspects,
    ``docs/aspects.md``); ``-1`` where a sign is 0 (near-singular, in no aspect)."""
    s = np.asarray(signs, dtype=int).reshape(-1, 2)
    out = np.full(len(s), -1)
    for k, (a, b) in enumerate(ASPECTS):
        out[(s[:, 0] == a) & (s[:, 1] == b)] = k
    return out


def class_index(classes: np.ndarray) -> tuple[np.ndarray, list[tuple[int, int]]]:
    """Number the distinct classes in a fixed order: ``(+,+), (+,-), (-,+), (-,-)`` first."""
    order = list(ASPECTS)
    seen = order + sorted({tuple(map(int, c)) for c in classes} - set(order))
    keys = [tuple(map(int, c)) for c in classes]
    present = [k for k in seen if k in keys]
    return np.array([present.index(k) for k in keys]), present
