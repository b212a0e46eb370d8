"""Near-double solutions and the runtime check of Theorem 3 (docs/aspects.md, section 3 and
"The runtime check").

Theorem 3: a regular pose has ``n = 4k`` IKS, exactly ``k`` in each of the four aspects. A
result that breaks this, or that holds two rows standing for (nearly) one solution, is within
the solver's precision of a fold: its count depends on rounding. Such a result says so
instead of passing for a regular one:

- ``mult[i]`` (int8): how many solutions row ``i`` stands for. 1, or ``>= 2`` when rows were
  merged into it as one solution (:func:`.exact.merge_joined`, closed-form coinciding rows),
  or when it is a *lone* near-double root: Theorem 3 fails, the row has no partner below, and
  it lies within :data:`NEAR_DOUBLE_DET` of ``det J = 0`` (its fold partner coincides with it
  to the solver's precision, or was lost).
- ``partner[i]`` (int8): the row (index within the pose) forming a near-double pair with row
  ``i`` (both closer than :data:`PAIR_RADIUS` in every joint), else -1.
- ``near_singular`` (per pose): Theorem 3 fails (counts per aspect unequal, or a row on the
  singular set), or some row has ``mult >= 2`` or a partner.

Cost on a generic pose: one scan of the sorted rows by ``theta1`` (as the merge step) and a
count per aspect from the labels; ``det J`` is evaluated only when Theorem 3 fails.
"""

from __future__ import annotations

import numpy as np

from .._jit import njit
from ..determinant import bracket
from .exact import _wrap

# Two rows closer than this in every (wrapped) joint are a near-double pair: the window of the
# merge step (exact.MERGE_RADIUS), where rows are tested for being one solution. Two distinct
# solutions d apart next to a fold come from a pose about kappa d^2 / 8 off the fold's image.
PAIR_RADIUS = 1e-3
# A row with min(|c3|, |B| / (a2 + d4 + a5)^2) below this (det J = -a2 c3 B) is on the fold
# side of a near-double pair: a fold pair d apart has both factors ~ d at its rows.
NEAR_DOUBLE_DET = 1e-3


@njit(cache=True)
def check_pose(Q, L, M, P, count, table):
    """Fill ``P`` (partners) and complete ``M`` (multiplicities, set by the solver, 1 by
    default) for the ``count`` sorted rows of one pose; returns ``near_singular``.

    ``Q`` sorted lexicographically (theta1 first, in ``(-pi, pi]``), ``L`` its labels.
    """
    flag = False
    for i in range(count):
        P[i] = -1
        if M[i] > 1:
            flag = True
    # Pairs: a short scan by theta1 (wrapped at +-pi), as exact.merge_joined.
    for i in range(count):
        for j in range(i + 1, count):
            diff = Q[j, 0] - Q[i, 0]
            if PAIR_RADIUS < diff < 2 * np.pi - PAIR_RADIUS:
                if Q[i, 0] > PAIR_RADIUS - np.pi:
                    break
                continue
            near = True
            for k in range(1, 6):
                if abs(_wrap(Q[j, k] - Q[i, k])) > PAIR_RADIUS:
                    near = False
                    break
            if near:
                if P[i] < 0:
                    P[i] = j
                if P[j] < 0:
                    P[j] = i
                flag = True
    # Theorem 3: k rows in each aspect (sign c3, sign B), none on the singular set.
    n_pp = 0
    n_pm = 0
    n_mp = 0
    n_mm = 0
    zero = False
    for i in range(count):
        c3, b = L[i, 2], L[i, 3]
        if c3 == 0 or b == 0:
            zero = True
        elif c3 > 0:
            if b > 0:
                n_pp += 1
            else:
                n_pm += 1
        elif b > 0:
            n_mp += 1
        else:
            n_mm += 1
    if zero or not (n_pp == n_pm and n_pm == n_mp and n_mp == n_mm):
        flag = True
        a2, d4, a5 = table[1, 1], table[3, 0], table[4, 1]
        scale = (a2 + d4 + a5) ** 2
        for i in range(count):
            if P[i] >= 0 or M[i] > 1:
                continue
            c3 = np.cos(Q[i, 2])
            b = bracket(np.cos(Q[i, 1]), np.sin(Q[i, 1]), c3, np.sin(Q[i, 2]), np.cos(Q[i, 3]), np.sin(Q[i, 4]), a2, d4, a5)
            if min(abs(c3), abs(b) / scale) <= NEAR_DOUBLE_DET:
                M[i] = 2
    return flag
