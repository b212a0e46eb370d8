"""Exact, complete IK: real roots of the tangency polynomial, then back-substitution.

Per pose (paper Sect. 3.2, made exact): every real root ``phi`` of ``P`` (see
:mod:`.circle`) is tried on all four shoulder/elbow branches of the 3R chain, since at
a multiple root more than one branch can hold; the points where ``S`` meets the
``z1`` axis are added and solved with ``theta1`` fixed by the tangency condition
itself (there ``P`` vanishes but ``p5`` does not determine ``theta1``). Each
candidate gets its wrist angles in closed form and is Newton-polished; only those
reaching the pose to :data:`~.polish.RESIDUAL_TOL` are kept.
"""

from __future__ import annotations

import numpy as np
from numba import prange

from .._jit import njit

from ..dh import frames_into
from .circle import (
    N_SAMPLES,
    SAMPLE_COS,
    SAMPLE_SIN,
    SAMPLE_TO_POLY,
    axis_crossings,
    circle_frame,
    circle_frame_cs,
    tangency_branch,
    tangency_terms_cs,
)
from .continua import REACH_REL_TOL, axis_point_continuum, chain_reaches
from .polish import RESIDUAL_TOL, newton_polish
from .regional import planar_2r, regional_branch, z4_axis
from .roots import real_roots
from .wrist import wrist_angles

MAX_SOL = 32  # buffer; a 6R arm has at most 16 isolated solutions
BRANCH_TOL = 1e-4  # |z4 . t| above this: that branch does not hold at this phi
NEWTON_ITERS = 10
SAME_TOL = 1e-7  # two solutions closer than this in every (wrapped) joint are one
POLY_ZERO = 1e-12  # max|P| below this times the size of its terms: P vanishes identically
# max|P| below this times its bound: near the continuum family (p_E on the z1 axis, z_E = +-z1)
# P ~ eps^2 bound for a tilt or offset eps, so this flags eps <~ 1e-12, where a whole circle of
# configurations reaches the pose to within the residual tolerance. Above it, P is accurate.
CONTINUUM_ZERO = 1e-24


@njit(cache=True, inline="always")
def _wrap(x):
    """Wrap to ``(-pi, pi]``; inputs here are within a few turns, so no float modulo."""
    while x > np.pi:
        x -= 2 * np.pi
    while x <= -np.pi:
        x += 2 * np.pi
    return x


@njit(cache=True)
def find_row(q, Q, count, tol):
    """Index of a row among the first ``count`` within ``tol`` of ``q`` (wrapped, every joint), or -1."""
    for j in range(count):
        same = True
        for i in range(6):
            if abs(_wrap(q[i] - Q[j, i])) > tol:
                same = False
                break
        if same:
            return j
    return -1


@njit(cache=True)
def add_solution(q, res, Q, R, count):
    """Wrap, de-duplicate and store a verified solution; returns the new count."""
    for i in range(6):
        q[i] = _wrap(q[i])
    j = find_row(q, Q, count, SAME_TOL)
    if j >= 0:
        if res < R[j]:
            Q[j, :] = q
            R[j] = res
        return count
    if count < Q.shape[0]:
        Q[count, :] = q
        R[count] = res
        count += 1
    return count


@njit(cache=True)
def try_arm(t1, t2, t3, TE, table, Q, R, count, fr):
    """Complete ``(t1, t2, t3)`` with the wrist, polish, and keep it if it reaches ``TE``."""
    q = np.zeros(6)
    q[0] = t1
    q[1] = t2
    q[2] = t3
    frames_into(q, table, fr, 3)
    t4, t5, t6 = wrist_angles(fr[3], TE, table[3, 0], table[4, 1])
    q[3] = t4
    q[4] = t5
    q[5] = t6
    if find_row(q, Q, count, 1e-6) >= 0:
        return count  # already found from another root or branch: skip the polish
    q, res = newton_polish(q, TE, table, NEWTON_ITERS, fr)
    if res <= RESIDUAL_TOL:
        count = add_solution(q, res, Q, R, count)
    return count


@njit(cache=True)
def sort_solutions(Q, R, count):
    """Deterministic lexicographic order (insertion sort; at most 16 rows)."""
    for i in range(1, count):
        qi = Q[i].copy()
        ri = R[i]
        j = i - 1
        while j >= 0:
            larger = False
            for k in range(6):
                if Q[j, k] > qi[k] + 1e-9:
                    larger = True
                    break
                if Q[j, k] < qi[k] - 1e-9:
                    break
            if not larger:
                break
            Q[j + 1] = Q[j]
            R[j + 1] = R[j]
            j -= 1
        Q[j + 1] = qi
        R[j + 1] = ri


@njit(cache=True)
def solve_on_axis(phi, TE, table, Q, R, count, fr):
    """Candidates with ``p5`` on the ``z1`` axis; returns the new count.

    The continuum at such a point (arm along the axis) is decided before, by
    :func:`axis_continuum`.
    """
    a2, d4, a5, d1 = table[1, 1], table[3, 0], table[4, 1], table[0, 0]
    _px, _py, h, tx, ty, tz = circle_frame(TE, phi, a5, d1)
    for e in (1.0, -1.0):
        ok, t2, t3 = planar_2r(0.0, h, e, a2, d4)
        if not ok:
            continue
        # z4 . t = -s23 (c1 tx + s1 ty) + c23 tz = 0 fixes theta1 (paper Sect. 3.4).
        s23 = np.sin(t2 + t3)
        c23 = np.cos(t2 + t3)
        A = -s23 * tx
        B = -s23 * ty
        C = -c23 * tz
        rr = np.hypot(A, B)
        if rr < 1e-12:
            continue  # arm along the axis with t_z != 0: z4 . t = c23 t_z for every theta1
        ratio = C / rr
        if abs(ratio) > 1.0 + 1e-9:
            continue
        ratio = min(1.0, max(-1.0, ratio))
        base = np.arctan2(B, A)
        off = np.arccos(ratio)
        count = try_arm(base + off, t2, t3, TE, table, Q, R, count, fr)
        count = try_arm(base - off, t2, t3, TE, table, Q, R, count, fr)
    return count


@njit(cache=True)
def axis_continuum(TE, table):
    """``S`` meets the ``z1`` axis at a point where the arm along the axis gives a continuum
    (:func:`.continua.axis_point_continuum`, within :data:`.continua.REACH_REL_TOL`)."""
    a2, d4, a5, d1 = table[1, 1], table[3, 0], table[4, 1], table[0, 0]
    tol = REACH_REL_TOL * (a2 + d4 + a5)
    ncross, crossings = axis_crossings(TE, a5, d1, 1e-7)
    for k in range(ncross):
        px, py, h, _tx, _ty, tz = circle_frame(TE, crossings[k], a5, d1)
        # axis_crossings is loose (1e-7); the continuum needs p5 on the axis to the tolerance.
        if np.hypot(px, py) <= tol and axis_point_continuum(h, tz, a2, d4, tol):
            return True
    return False


@njit(cache=True)
def circle_reachable(TE, table):
    """Some sample point of ``S`` is within the 3R chain's reach (:func:`.continua.chain_reaches`)."""
    a2, d4, a5, d1 = table[1, 1], table[3, 0], table[4, 1], table[0, 0]
    tol = REACH_REL_TOL * (a2 + d4 + a5)
    for j in range(N_SAMPLES):
        px, py, h, _tx, _ty, _tz = circle_frame_cs(TE, SAMPLE_COS[j], SAMPLE_SIN[j], a5, d1)
        if chain_reaches(np.sqrt(px * px + py * py + h * h), a2, d4, tol):
            return True
    return False


@njit(cache=True)
def tangency_samples(TE, table, samples):
    """``P`` at the :data:`.circle.N_SAMPLES` angles into ``samples``; returns ``(jmax, vanishes)``.

    ``jmax`` is the sample of largest ``|P|``; ``vanishes``: ``P == 0`` to rounding, or within
    rounding of the continuum family (see :data:`CONTINUUM_ZERO`).
    """
    a2, d4, a5, d1 = table[1, 1], table[3, 0], table[4, 1], table[0, 0]
    pmax = 0.0
    jmax = 0
    mag = 0.0
    bound = 0.0
    for j in range(N_SAMPLES):
        lhs, rhs, _delta, bnd = tangency_terms_cs(TE, SAMPLE_COS[j], SAMPLE_SIN[j], a2, d4, a5, d1)
        samples[j] = lhs - rhs
        mag = max(mag, abs(lhs) + abs(rhs))
        bound = max(bound, bnd)
        if abs(samples[j]) > pmax:
            pmax = abs(samples[j])
            jmax = j
    return jmax, pmax <= POLY_ZERO * mag or pmax <= CONTINUUM_ZERO * bound


@njit(cache=True)
def continuum_status(TE, table, samples):
    """Decide the continua before any root is sought: ``(jmax, decided, infinite)``.

    Fills ``samples`` with ``P`` (see :func:`tangency_samples`). If ``P`` vanishes, every
    reachable point of ``S`` satisfies the tangency: a continuum iff some point is reachable
    (for ``p_E`` on the axis and ``z_E = +-z1``, all of ``S`` or none of it, see
    :func:`.continua.continuum_band`), else no IKS; ``decided`` either way. Otherwise the
    one other continuum, at an axis point (:func:`axis_continuum`).
    """
    jmax, vanishes = tangency_samples(TE, table, samples)
    if vanishes:
        return jmax, True, circle_reachable(TE, table)
    if axis_continuum(TE, table):
        return jmax, True, True
    return jmax, False, False


@njit(cache=True)
def branch_tangency(TE, phi, s, e, a2, d4, a5, d1):
    """``(ok, z4 . t, t1, t2, t3)`` of branch ``(s, e)`` at circle angle ``phi``."""
    px, py, pz, tx, ty, tz = circle_frame(TE, phi, a5, d1)
    ok, t1, t2, t3 = regional_branch(px, py, pz, s, e, a2, d4)
    if not ok:
        return False, 0.0, 0.0, 0.0, 0.0
    zx, zy, zz = z4_axis(t1, t2, t3)
    return True, zx * tx + zy * ty + zz * tz, t1, t2, t3


@njit(cache=True)
def refine_root(TE, phi, sigma, a2, d4, a5, d1):
    """A few secant steps on ``G_sigma`` from a root of the squared ``P`` (exact to rounding)."""
    ok, g0, _m = tangency_branch(TE, phi, sigma, a2, d4, a5, d1)
    x0 = phi
    x1 = phi + 1e-7
    best, gbest = phi, abs(g0)
    for _ in range(5):
        ok, g1, _m = tangency_branch(TE, x1, sigma, a2, d4, a5, d1)
        if not ok:
            break
        if abs(g1) < gbest:
            best, gbest = x1, abs(g1)
        if g1 == g0 or g1 == 0.0:
            break
        x0, x1, g0 = x1, x1 - g1 * (x1 - x0) / (g1 - g0), g1
    return best


@njit(cache=True)
def solve_generic(phi, TE, table, Q, R, count, fr):
    """Back-substitute one circle angle into every shoulder/elbow branch that holds there."""
    a2, d4, a5, d1 = table[1, 1], table[3, 0], table[4, 1], table[0, 0]
    for sigma in (1.0, -1.0):
        ok, g, mag = tangency_branch(TE, phi, sigma, a2, d4, a5, d1)
        if not ok or abs(g) > BRANCH_TOL * mag:
            continue
        x = refine_root(TE, phi, sigma, a2, d4, a5, d1)
        # G_sigma = 0 holds on the two branches with s * e = -sigma (the other sign of the
        # square root in the 3R chain); tests check this pairing against all four branches.
        for s in (1.0, -1.0):
            ok, g, t1, t2, t3 = branch_tangency(TE, x, s, -sigma * s, a2, d4, a5, d1)
            if ok and abs(g) <= BRANCH_TOL:
                count = try_arm(t1, t2, t3, TE, table, Q, R, count, fr)
    return count


@njit(cache=True)
def solve_pose_exact(TE, table, Q, R):
    """All IKS of one pose into ``Q`` (rows) and ``R`` (residuals); returns ``(count, infinite)``."""
    a2, d4, a5, d1 = table[1, 1], table[3, 0], table[4, 1], table[0, 0]
    fr = np.empty((7, 4, 4))
    dist = np.sqrt(TE[0, 3] ** 2 + TE[1, 3] ** 2 + (TE[2, 3] - d1) ** 2)
    if dist > (a2 + d4 + a5) * (1.0 + 1e-12):
        return 0, False
    m = N_SAMPLES
    samples = np.empty(m)
    jmax, decided, infinite = continuum_status(TE, table, samples)
    if decided:
        return 0, infinite
    # Put u = infinity (psi = pi) at the largest sample, so no root sits near it.
    phi0 = 2 * np.pi * jmax / m - np.pi
    shifted = np.empty(m)
    for k in range(m):
        shifted[k] = samples[(jmax - m // 2 + k) % m]
    coeffs = np.zeros(SAMPLE_TO_POLY.shape[0])
    for i in range(SAMPLE_TO_POLY.shape[0]):
        for k in range(m):
            coeffs[i] += SAMPLE_TO_POLY[i, k] * shifted[k]
    roots = np.empty(2 * coeffs.shape[0])
    nroots = real_roots(coeffs, roots)
    count = 0
    for k in range(nroots):
        phi = phi0 + 2.0 * np.arctan(roots[k])
        count = solve_generic(phi, TE, table, Q, R, count, fr)
    ncross, crossings = axis_crossings(TE, a5, d1, 1e-7)
    for k in range(ncross):
        count = solve_on_axis(crossings[k], TE, table, Q, R, count, fr)
    sort_solutions(Q, R, count)
    return count, False


@njit(cache=True)
def alloc_outputs(n):
    """Batch outputs ``(Q (n, 32, 6), R (n, 32), count (n,), infinite (n,))``, rows unset as NaN."""
    return (
        np.full((n, MAX_SOL, 6), np.nan),
        np.full((n, MAX_SOL), np.nan),
        np.zeros(n, dtype=np.int64),
        np.zeros(n, dtype=np.bool_),
    )


@njit(cache=True)
def solve_batch_exact(Ts, table):
    """Batch driver: ``(N, 4, 4)`` poses -> ``(Q (N, 32, 6), R (N, 32), count (N,), infinite (N,))``."""
    Q, R, cnt, inf = alloc_outputs(Ts.shape[0])
    for k in range(Ts.shape[0]):
        cnt[k], inf[k] = solve_pose_exact(Ts[k], table, Q[k], R[k])
    return Q, R, cnt, inf


@njit(cache=True, parallel=True)
def solve_batch_exact_parallel(Ts, table):
    """:func:`solve_batch_exact` with the poses spread over numba's threads (bit-identical:
    every pose is solved by the same serial code into its own rows)."""
    Q, R, cnt, inf = alloc_outputs(Ts.shape[0])
    for k in prange(Ts.shape[0]):
        c, i = solve_pose_exact(Ts[k], table, Q[k], R[k])
        cnt[k] = c
        inf[k] = i
    return Q, R, cnt, inf


@njit(cache=True)
def compact_into(Q, R, cnt, q, r, start):
    """Copy the first ``cnt[k]`` rows of each pose's buffer, pose after pose, into ``q[start:]``, ``r[start:]``.

    Returns the row after the last one written; ``q`` and ``r`` must have room for ``cnt.sum()`` rows.
    """
    j = start
    for k in range(cnt.shape[0]):
        for i in range(cnt[k]):
            q[j, :] = Q[k, i]
            r[j] = R[k, i]
            j += 1
    return j
