"""Newton polish of one IK solution on the 6D pose error.

Residual (the acceptance measure everywhere in the package):
``|p(q) - p_E| + ||R(q) - R_E||_F``. The step solves ``J dq = e`` with the world-
aligned geometric Jacobian and ``e = (p_E - p, 1/2 sum_i r_i x r_i^E)``, with a tiny
Levenberg-Marquardt damping so that a singular configuration (a solution on a
border between regions of different solution counts) still converges.
"""

from __future__ import annotations

import numpy as np
from .._jit import njit

from ..dh import frames_into, jacobian_into

RESIDUAL_TOL = 1e-12
STOP_TOL = 1e-13  # polish stops here: 10x below the acceptance bar


@njit(cache=True)
def pose_residual(T, TE):
    dp = 0.0
    for r in range(3):
        dp += (T[r, 3] - TE[r, 3]) ** 2
    dr = 0.0
    for r in range(3):
        for c in range(3):
            dr += (T[r, c] - TE[r, c]) ** 2
    return np.sqrt(dp) + np.sqrt(dr)


@njit(cache=True)
def _solve6(A, b):
    """Gaussian elimination with partial pivoting on a 6x6 system (A, b are overwritten)."""
    n = 6
    for k in range(n):
        piv = k
        for r in range(k + 1, n):
            if abs(A[r, k]) > abs(A[piv, k]):
                piv = r
        if piv != k:
            for c in range(n):
                A[k, c], A[piv, c] = A[piv, c], A[k, c]
            b[k], b[piv] = b[piv], b[k]
        if A[k, k] == 0.0:
            return False
        for r in range(k + 1, n):
            f = A[r, k] / A[k, k]
            for c in range(k, n):
                A[r, c] -= f * A[k, c]
            b[r] -= f * b[k]
    for k in range(n - 1, -1, -1):
        s = b[k]
        for c in range(k + 1, n):
            s -= A[k, c] * b[c]
        b[k] = s / A[k, k]
    return True


@njit(cache=True)
def newton_polish(q0, TE, table, max_iter, fr):
    """Polish ``q0`` towards pose ``TE``; returns ``(q, residual)`` (the best iterate).

    ``fr`` is a ``(7, 4, 4)`` work array for the frames.
    """
    frames_into(q0, table, fr)
    best = pose_residual(fr[6], TE)
    if best <= STOP_TOL or max_iter == 0:
        return q0, best  # the common case: the closed form is already exact
    q = q0.copy()
    best_q = q0.copy()
    J = np.empty((6, 6))
    A = np.empty((6, 6))
    e = np.empty(6)
    g = np.empty(6)
    for it in range(max_iter):
        if it > 0:
            frames_into(q, table, fr)
            res = pose_residual(fr[6], TE)
            if res < best:
                best = res
                best_q[:] = q
            elif res > 10 * best:
                break
            if res <= STOP_TOL:
                break
        T = fr[6]
        for r in range(3):
            e[r] = TE[r, 3] - T[r, 3]
        # 1/2 sum_i (col_i(R) x col_i(R_E)) is the rotation vector for small errors.
        w0 = 0.0
        w1 = 0.0
        w2 = 0.0
        for c in range(3):
            a0, a1, a2 = T[0, c], T[1, c], T[2, c]
            b0, b1, b2 = TE[0, c], TE[1, c], TE[2, c]
            w0 += a1 * b2 - a2 * b1
            w1 += a2 * b0 - a0 * b2
            w2 += a0 * b1 - a1 * b0
        e[3] = 0.5 * w0
        e[4] = 0.5 * w1
        e[5] = 0.5 * w2
        jacobian_into(fr, J)
        # Normal equations with tiny damping: exact Newton away from singularities.
        tr = 1.0
        for i in range(6):
            s = 0.0
            for k in range(6):
                s += J[k, i] * e[k]
            g[i] = s
            for j in range(6):
                s = 0.0
                for k in range(6):
                    s += J[k, i] * J[k, j]
                A[i, j] = s
            tr += A[i, i]
        for k in range(6):
            A[k, k] += 1e-14 * tr
        if not _solve6(A, g):
            break
        for k in range(6):
            q[k] += g[k]
    frames_into(q, table, fr)
    res = pose_residual(fr[6], TE)
    if res < best:
        return q, res
    return best_q, best
