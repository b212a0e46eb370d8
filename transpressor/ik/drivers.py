"""The compiled batch driver of :func:`.batch.ik_batch`: every method, per pose, in one loop.

With ``closed`` (methods ``"auto"`` and ``"analytic"``) each pose is classified in compiled
code (:func:`.analytic.family_code`); poses of the paper's two families within reach get the
closed form (:func:`.analytic.solve_closed_pose`, with the paper's configuration names as
codes), every other pose the exact solver (or the sampling baseline). The closed forms stay
the solver of the family poses because the tangency polynomial degenerates there (double
roots for vertical ``z_E``, ``S`` through the axis at ``rho_E = a5``, continua), where the
closed form is complete by construction and gives the names; compiled, it costs less than
the exact solver. Serial and parallel (``prange``) drivers run the same per-pose code, so
their results are the same bits.
"""

from __future__ import annotations

import numpy as np
from numba import prange

from .._jit import njit
from .analytic import FAMILY_TOL, family_code, solve_closed_pose
from .circle import N_SAMPLES
from .exact import MAX_SOL, NEAR_CONTINUUM, circle_reachable, solve_pose_exact, tangency_samples
from .labels import labels_into
from .multiplicity import check_pose
from .sampling import solve_pose_sampling


@njit(cache=True)
def solve_pose(TE, table, closed, sampling, n, labels, Q, R, C, L, M, P, fr):
    """One pose into ``Q``/``R``/``C`` (name codes, -1: none) and its labels into ``L`` (if
    ``labels``), multiplicities ``M`` and near-double partners ``P`` (:mod:`.multiplicity`);
    returns ``(count, infinite, family, near_continuum, near_singular)``. ``fr`` is a (7, 4, 4)
    work array.

    ``near_singular``: the runtime check of Theorem 3 (:func:`.multiplicity.check_pose`, needs
    the labels) on every method's rows.

    ``near_continuum`` (a warning, measured, not a proof): the tangency polynomial is within
    :data:`.exact.NEAR_CONTINUUM` of vanishing, i.e. the pose is within rounding reach of the
    continuum family (``p_E`` on the ``z1`` axis, ``z_E = +-z1``,
    :func:`.continua.continuum_band`), and is not itself a continuum: the number of isolated
    IKS here depends on rounding; treat the pose as singular. Every method computes it from
    the same samples (:func:`.exact.tangency_samples`; the exact kernel returns its own).

    The exact and sampling kernels write the labels as they store each solution (always), from
    the frames of its verifying forward kinematics: the same bits as :func:`.labels.labels_into`
    on the stored row, without a second forward kinematics.
    """
    fam = 0
    for i in range(M.shape[0]):
        M[i] = 1
    if closed:
        fam = family_code(TE, FAMILY_TOL)
        if fam != 0:
            # p_E beyond the reach a2 + d4 + a5 of the shoulder (0, 0, d1) has no solution;
            # the closed forms would overflow on absurd positions (|p_E| ~ 1e160).
            reach = table[1, 1] + table[3, 0] + table[4, 1]
            dist = np.sqrt(TE[0, 3] ** 2 + TE[1, 3] ** 2 + (TE[2, 3] - table[0, 0]) ** 2)
            if dist > reach * (1 + 1e-9):
                fam = 0
    if fam != 0:
        count, infinite = solve_closed_pose(TE, table, fam, Q, R, C, M)
        if labels:
            for i in range(count):
                labels_into(Q[i], table, L[i], fr)
        ratio = tangency_samples(TE, table, np.empty(N_SAMPLES), np.empty(N_SAMPLES))[2]
    elif sampling:
        count, infinite = solve_pose_sampling(TE, table, n, Q, R, L)
        ratio = tangency_samples(TE, table, np.empty(N_SAMPLES), np.empty(N_SAMPLES))[2]
        if count == Q.shape[0]:
            ratio = 0.0  # the buffer is full, candidates may have been dropped (see exact.MAX_SOL)
    else:
        count, infinite, ratio = solve_pose_exact(TE, table, Q, R, L, M)
    # S out of the 3R chain's reach: no IKS near the pose whatever P does (the family's
    # poses beyond the band have none).
    near = not infinite and ratio <= NEAR_CONTINUUM and circle_reachable(TE, table)
    singular = labels and check_pose(Q, L, M, P, count, table)
    return count, infinite, fam, near, singular


@njit(cache=True)
def _alloc(m):
    return (
        np.full((m, MAX_SOL, 6), np.nan),
        np.full((m, MAX_SOL), np.nan),
        np.full((m, MAX_SOL), -1, dtype=np.int8),
        np.zeros((m, MAX_SOL, 4), dtype=np.int8),
        np.zeros(m, dtype=np.int64),
        np.zeros(m, dtype=np.bool_),
        np.zeros(m, dtype=np.int8),
        np.zeros(m, dtype=np.bool_),
        np.ones((m, MAX_SOL), dtype=np.int8),
        np.full((m, MAX_SOL), -1, dtype=np.int8),
        np.zeros(m, dtype=np.bool_),
    )


@njit(cache=True)
def compact_all(Q, R, C, L, cnt, M, P):
    """The rows found in a chunk's 32-row buffers, pose after pose, as exact-size arrays
    ``(q, r, c, lab, offsets, mult, partner)``."""
    m = cnt.shape[0]
    offsets = np.zeros(m + 1, dtype=np.int64)
    for k in range(m):
        offsets[k + 1] = offsets[k] + cnt[k]
    total = offsets[m]
    q = np.empty((total, 6))
    r = np.empty(total)
    c = np.empty(total, dtype=np.int8)
    lab = np.empty((total, 4), dtype=np.int8)
    mult = np.empty(total, dtype=np.int8)
    partner = np.empty(total, dtype=np.int8)
    j = 0
    for k in range(m):
        for i in range(cnt[k]):
            q[j, :] = Q[k, i]
            r[j] = R[k, i]
            c[j] = C[k, i]
            lab[j, :] = L[k, i]
            mult[j] = M[k, i]
            partner[j] = P[k, i]
            j += 1
    return q, r, c, lab, offsets, mult, partner


@njit(cache=True)
def solve_compact(Ts, table, closed, sampling, n):
    """``(m, 4, 4)`` poses -> ``(q, r, c, lab, offsets, infinite, family, near)``, compact.

    ``q`` ``(total, 6)``, ``r`` residuals, ``c`` name codes (into
    :data:`.analytic.NAMES`, -1: none), ``lab`` labels (:mod:`.labels`), pose ``k``'s rows
    ``offsets[k]:offsets[k + 1]``; ``family`` is the family code of the poses solved in
    closed form, 0 for the others; ``near`` the ``near_continuum`` flags (:func:`solve_pose`). One compiled call, with as few nested kernels as possible:
    numba re-optimises everything a kernel calls once per level, so levels cost cold start.
    """
    Q, R, C, L, cnt, inf, fam, near, M, P, sing = _alloc(Ts.shape[0])
    fr = np.empty((7, 4, 4))
    for k in range(Ts.shape[0]):
        cnt[k], inf[k], fam[k], near[k], sing[k] = solve_pose(
            Ts[k], table, closed, sampling, n, True, Q[k], R[k], C[k], L[k], M[k], P[k], fr
        )
    q, r, c, lab, offsets, mult, partner = compact_all(Q, R, C, L, cnt, M, P)
    return q, r, c, lab, offsets, inf, fam, near, mult, partner, sing


@njit(cache=True, parallel=True)
def solve_batch_parallel(Ts, table, closed, sampling, n):
    """The buffers of :func:`solve_compact` before compaction, ``(Q (m, 32, 6), R (m, 32),
    C (m, 32), L (m, 32, 4), count, infinite, family, near)``, the poses spread over numba's
    threads (bit-identical: each pose runs the same serial code into its own rows)."""
    Q, R, C, L, cnt, inf, fam, near, M, P, sing = _alloc(Ts.shape[0])
    for k in prange(Ts.shape[0]):
        fr = np.empty((7, 4, 4))
        c, i, f, nc, sg = solve_pose(Ts[k], table, closed, sampling, n, True, Q[k], R[k], C[k], L[k], M[k], P[k], fr)
        cnt[k] = c
        inf[k] = i
        fam[k] = f
        near[k] = nc
        sing[k] = sg
    return Q, R, C, L, cnt, inf, fam, near, M, P, sing
