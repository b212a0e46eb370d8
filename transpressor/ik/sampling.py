"""The paper's numerical method (Sect. 3.2), kept as the baseline.

Discretise ``S`` at ``n`` angles, evaluate ``z_4 . t(p5)`` on each of the four
shoulder/elbow branches of the 3R chain, bracket sign changes between neighbouring
samples, refine each bracket by bisection and polish the result like the exact
solver does. Solutions whose tangency does not change sign between samples (two
roots between neighbours, or a double root) are missed: that is the method's limit.
Continua are decided first, as the exact solver does (:func:`.exact.continuum_status`):
there the sampled tangency is rounding noise and its sign changes mean nothing.
"""

from __future__ import annotations

import numpy as np
from numba import prange

from .._jit import njit

from .circle import N_SAMPLES
from .exact import MAX_SOL, alloc_outputs, branch_tangency, continuum_status, sort_solutions, try_arm


@njit(cache=True)
def solve_pose_sampling(TE, table, n, Q, R, L):
    """IKS of one pose into ``Q``/``R`` and their labels into ``L`` (as :func:`.exact.solve_pose_exact`);
    returns ``(count, infinite)``."""
    a2, d4, a5, d1 = table[1, 1], table[3, 0], table[4, 1], table[0, 0]
    _jmax, decided, infinite, _ratio = continuum_status(TE, table, np.empty(N_SAMPLES), np.empty(N_SAMPLES))
    if decided:
        return 0, infinite
    fr = np.empty((7, 4, 4))
    cs = np.empty((6, 2))
    q = np.empty(6)
    count = 0
    g = np.empty(n)
    okv = np.empty(n, dtype=np.bool_)
    for s in (1.0, -1.0):
        for e in (1.0, -1.0):
            for j in range(n):
                ok, gj, _t1, _t2, _t3 = branch_tangency(TE, 2 * np.pi * j / n, s, e, a2, d4, a5, d1)
                okv[j] = ok
                g[j] = gj
            for j in range(n):
                k = (j + 1) % n
                if not (okv[j] and okv[k]) or (g[j] < 0) == (g[k] < 0):
                    continue
                lo = 2 * np.pi * j / n
                hi = lo + 2 * np.pi / n
                glo = g[j]
                for _ in range(60):
                    mid = 0.5 * (lo + hi)
                    ok, gm, _t1, _t2, _t3 = branch_tangency(TE, mid, s, e, a2, d4, a5, d1)
                    if not ok:
                        break
                    if (gm < 0) == (glo < 0):
                        lo, glo = mid, gm
                    else:
                        hi = mid
                ok, gm, t1, t2, t3 = branch_tangency(TE, 0.5 * (lo + hi), s, e, a2, d4, a5, d1)
                if ok:
                    count = try_arm(t1, t2, t3, TE, table, Q, R, L, count, fr, cs, q)
    sort_solutions(Q, R, L, count)
    return count, False


@njit(cache=True)
def solve_batch_sampling(Ts, table, n):
    """Batch driver with the same outputs as :func:`.exact.solve_batch_exact`."""
    Q, R, cnt, inf = alloc_outputs(Ts.shape[0])
    L = np.empty((MAX_SOL, 4), dtype=np.int8)  # the labels are not part of these outputs
    for k in range(Ts.shape[0]):
        cnt[k], inf[k] = solve_pose_sampling(Ts[k], table, n, Q[k], R[k], L)
    return Q, R, cnt, inf


@njit(cache=True, parallel=True)
def solve_batch_sampling_parallel(Ts, table, n):
    """:func:`solve_batch_sampling` with the poses spread over numba's threads (bit-identical)."""
    Q, R, cnt, inf = alloc_outputs(Ts.shape[0])
    for k in prange(Ts.shape[0]):
        c, i = solve_pose_sampling(Ts[k], table, n, Q[k], R[k], np.empty((MAX_SOL, 4), dtype=np.int8))
        cnt[k] = c
        inf[k] = i
    return Q, R, cnt, inf
