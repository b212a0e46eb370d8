"""Exact, complete IK: real roots of the tangency polynomial, then back-substitution.

Per pose (paper Sect. 3.2, made exact): every real root ``phi`` of ``P`` (see
:mod:`.circle`) is tried on all four shoulder/elbow branches of the 3R chain, since at
a multiple root more than one branch can hold; the points where ``S`` meets the
``z1`` axis are added and solved with ``theta1`` fixed by the tangency condition
itself (there ``P`` vanishes but ``p5`` does not determine ``theta1``); where ``S`` passes
next to the shoulder point (equal or nearly equal ``a2``, ``d4`` near ``c3 = 0``), the arc there
is swept on the unsquared condition itself (:func:`solve_near_shoulder`). Each
candidate gets its wrist angles in closed form and is verified by forward kinematics
(Newton-polished only when that misses :data:`~.polish.STOP_TOL`); only those reaching the
pose to :data:`~.polish.RESIDUAL_TOL` are kept, with their configuration labels
(:mod:`.labels`) computed from the verifying frames.

Cost per solution (the kernel's part outside the root isolation): the point of ``S`` at a
root from its half-angle tangent (no trig), one planar 2R solve per root and elbow sign (shared
by both shoulders, which are the same elbow and wrist points), the wrist's ``atan2``s, and one
forward kinematics whose ``cos``/``sin`` of ``theta4, theta5`` come from the wrist: about 6
``sin``/``cos`` pairs per solution (26 before). The secant refinement of a root runs only while
``G`` is above rounding (:data:`ROOT_NOISE`).
"""

from __future__ import annotations

import numpy as np
from numba import prange

from .._jit import njit

from ..dh import frames_cs_into
from .circle import (
    N_SAMPLES,
    SAMPLE_COS,
    SAMPLE_SIN,
    SAMPLE_TO_POLY,
    SAMPLE_TO_POLY_ABS,
    axis_crossings,
    circle_frame,
    circle_frame_cs,
    tangency_branch,
    tangency_parts,
    tangency_terms_cs,
)
from .continua import REACH_REL_TOL, axis_point_continuum, chain_reaches
from .labels import labels_from_frames
from .polish import RESIDUAL_TOL, STOP_TOL, newton_polish, pose_residual
from .regional import planar_2r_z4, regional_branch, shoulder_flip, z4_axis
from .roots import real_roots, roots_capacity
from .wrist import wrist_angles_cs

# Rows per pose. A 6R arm has at most 16 isolated solutions, but the rows are stored before the
# merge step (merge_joined) and only rows 1e-6 apart are told apart (try_arm), so near a
# continuum or a singular solution of higher order the candidates within the residual tolerance
# are not bounded by any fixed number (up to 4 per root of real_roots, whose own bound is 2^10 - 1).
# No row is dropped silently: a pose that fills the buffer is reported as near_continuum
# (solve_pose_exact returns ratio 0; the sampling driver likewise), i.e. its count depends on
# rounding.
MAX_SOL = 32
BRANCH_TOL = 1e-4  # |z4 . t| above this: that branch does not hold at this phi
NEWTON_ITERS = 10
SAME_TOL = 1e-7  # two solutions closer than this in every (wrapped) joint are one
# Rows closer than this in every joint are tested for being one solution (merge_joined); the
# widest rounding-level cluster measured at a singular solution is 2e-4.
MERGE_RADIUS = 1e-3
POLY_ZERO = 1e-12  # max|P| below this times the size of its terms: P vanishes identically
# max|P| below this times its bound: near the continuum family (p_E on the z1 axis, z_E = +-z1)
# P ~ eps^2 bound for a tilt or offset eps, so this flags eps <~ 1e-12, where a whole circle of
# configurations reaches the pose to within the residual tolerance. Above it, P is accurate.
CONTINUUM_ZERO = 1e-24
# max|P| below this times its bound (and S reachable, not a continuum): ``near_continuum``, a
# warning that the number of isolated IKS depends on rounding (the pose is within rounding
# reach of the continuum family, see .continua.continuum_band). Measured, not a proof: tilt and
# offset sweeps eps = 1e-4..1e-13 (half decades) of p_E = (0, 0, h), z_E = +-z1, h inside the
# band, 6 random rays per kind, designs (3, 2, .5, 0), (2.5, 1, .4, .7), (1.2, 1.5, .8, -.4):
# the ratio is ~ c eps^2 (c in 2e-4..5e-1 along the rays); the count equals the one at
# eps = 1e-4 (8 everywhere) down to ratio 1e-24, differs at some ratio <= 1.9e-22 (worst,
# design 3, offset; eps <= 1e-10, counts 0..16) and is a continuum below CONTINUUM_ZERO.
# 1e-16 keeps a margin of 5e5 over the largest wrong ratio; it flags every ray at eps <= 1e-8
# and none at eps >= 1e-6 (20,000 random poses fk(q): min ratio 9e-6).
NEAR_CONTINUUM = 1e-16
# |G_sigma| below this times its scale is rounding noise (G's terms are bounded by the scale and
# each carries a few ulps): a secant step from there cannot improve the root, so none is taken.
# Above it (a root of the squared P near a double root is only sqrt(eps)-accurate) the refinement
# runs as before.
ROOT_NOISE = 8 * 2.220446049250313e-16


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
def try_arm(t1, t2, t3, TE, table, Q, R, L, count, fr, cs, q):
    """Complete ``(t1, t2, t3)`` with the wrist, verify (polish if needed), and keep it with its
    labels in ``Q``/``R``/``L`` if it reaches ``TE``; returns the new count.

    ``fr`` (7, 4, 4), ``cs`` (6, 2) and ``q`` (6,) are work arrays. The angles are wrapped before
    the forward kinematics, so the residual and the labels belong to the very row stored.
    """
    q[0] = _wrap(t1)
    q[1] = _wrap(t2)
    q[2] = _wrap(t3)
    frames_cs_into(q, table, fr, cs, 3)
    t4, t5, t6, c4, s4, c5, s5 = wrist_angles_cs(fr[3], TE, table[3, 0], table[4, 1])
    q[3] = _wrap(t4)
    q[4] = _wrap(t5)
    q[5] = _wrap(t6)
    if find_row(q, Q, count, 1e-6) >= 0:
        return count  # already found from another root or branch: skip the verification
    # The verifying forward kinematics: the arm's frames are those of the wrist step above, and
    # the wrist's cos/sin are those of q[3], q[4] unless wrapping moved atan2's -pi to pi.
    if q[3] != t4:
        c4, s4 = np.cos(q[3]), np.sin(q[3])
    if q[4] != t5:
        c5, s5 = np.cos(q[4]), np.sin(q[4])
    cs[3, 0], cs[3, 1] = c4, s4
    cs[4, 0], cs[4, 1] = c5, s5
    cs[5, 0], cs[5, 1] = np.cos(q[5]), np.sin(q[5])
    frames_cs_into(q, table, fr, cs, 6, 3, True)
    res = pose_residual(fr[6], TE)
    j = count  # the row to write: a new one (none within 1e-6 of q, checked above)
    if res > STOP_TOL:
        # Rare (a few candidates in 1000 on random poses): Newton, then the frames of the wrapped result.
        qp, res = newton_polish(q, TE, table, NEWTON_ITERS, fr)  # q itself is not changed
        for i in range(6):
            q[i] = _wrap(qp[i])
        frames_cs_into(q, table, fr, cs, 6)
        res = pose_residual(fr[6], TE)
        if not res <= RESIDUAL_TOL:
            return count
        # The polish moved q: it may now coincide with a stored row; keep the better one.
        k = find_row(q, Q, count, SAME_TOL)
        if k >= 0:
            if res >= R[k]:
                return count
            j = k
    if j == count:
        if count == Q.shape[0]:
            return count
        count += 1
    # Store with the labels from the frames and cos/sin of exactly this q (the verifying forward
    # kinematics): the same as labels.labels_into on the stored row.
    Q[j, :] = q
    R[j] = res
    labels_from_frames(fr, cs[0, 0], cs[0, 1], cs[1, 0], cs[1, 1], cs[2, 0], cs[2, 1], cs[3, 0], cs[4, 1], table, L[j])
    return count


@njit(cache=True)
def sort_solutions(Q, R, L, count):
    """Deterministic lexicographic order of the rows, residuals and labels (insertion sort by
    swaps, no allocation; at most 16 rows)."""
    for i in range(1, count):
        j = i
        while j > 0:
            # Row j - 1 after row j lexicographically? (ties within 1e-9 go on to the next joint)
            after = False
            for k in range(6):
                if Q[j - 1, k] > Q[j, k] + 1e-9:
                    after = True
                    break
                if Q[j - 1, k] < Q[j, k] - 1e-9:
                    break
            if not after:
                break
            for k in range(6):
                Q[j - 1, k], Q[j, k] = Q[j, k], Q[j - 1, k]
            R[j - 1], R[j] = R[j], R[j - 1]
            for k in range(4):
                L[j - 1, k], L[j, k] = L[j, k], L[j - 1, k]
            j -= 1


@njit(cache=True)
def _joined(TE, table, Q, i, j, fr, q):
    """Rows ``i`` and ``j`` are one solution: Newton from the midpoint of their (wrapped) joint
    segment reaches :data:`~.polish.RESIDUAL_TOL` within a quarter of their distance of it.

    Why this separates a singular solution's cluster from two distinct solutions (see
    :func:`merge_joined`): two distinct solutions ``d`` apart next to a fold have nothing
    within tolerance between them. The pose is about ``kappa d^2 / 8`` (``kappa`` the
    curvature of the residual across the fold) from the fold's image, so every configuration
    near the midpoint has at least about that residual; Newton from there stalls above
    tolerance or runs towards one of the two (moving about ``d / 2``). Only for
    ``d <~ sqrt(8 RESIDUAL_TOL / kappa)`` (about 3e-6 for ``kappa ~ 1``) does it pass, when
    the pose is within the residual tolerance of the fold, i.e. the two are one double
    solution at the pose's own precision. A pose within 1e-7 of a count border has its pair
    about 1e-4 apart, a midpoint residual about 1e-8, and keeps both (tested). At a singular
    solution of higher order (the residual growing like ``dist^3`` along a valley) the
    rounding-level candidates lie along that valley: the midpoint is only ``kappa d^2 / 8``
    off it in a well-conditioned direction, and polishes in place (measured: to 1e-13, moving
    < 1e-2 d, for clusters up to 2e-4 wide).
    """
    dmax = 0.0
    for k in range(6):
        dk = _wrap(Q[j, k] - Q[i, k])
        q[k] = Q[i, k] + 0.5 * dk
        dmax = max(dmax, abs(dk))
    qp, res = newton_polish(q, TE, table, NEWTON_ITERS, fr)
    if not res <= RESIDUAL_TOL:
        return False
    for k in range(6):
        if abs(_wrap(qp[k] - q[k])) > 0.25 * dmax:
            return False
    return True


@njit(cache=True)
def merge_joined(TE, table, Q, R, L, M, count, fr, q):
    """Merge rows that are one solution (:func:`_joined`), keeping the one of least residual;
    returns the new count. ``Q`` must be sorted (:func:`sort_solutions`) and stays so.

    Nothing is merged silently: the kept row's multiplicity ``M`` (int8, 1 per row before) is
    the sum of the merged rows' (a (near-)double solution, see :mod:`.multiplicity`).

    On the singular set a solution can be a multiple root of ``P`` of higher order (e.g.
    ``q = 0`` at ``p_E = (a2 + a5, 0, d1 + d4)``): the root finder then reports several
    candidates around it, and each polishes to a different point of a flat valley of the
    residual (``dist^3``), up to 1e-4 apart and all within :data:`~.polish.RESIDUAL_TOL`, so
    :data:`SAME_TOL` keeps them all. Only pairs closer than :data:`MERGE_RADIUS` in every
    joint are tested; on sorted rows that is a short scan by ``theta1`` (with its wrap at
    ``+-pi``), so a generic pose pays a few comparisons.
    """
    i = 0
    while i < count:
        merged = -1
        j = i + 1
        while j < count:
            diff = Q[j, 0] - Q[i, 0]  # >= -1e-9: sorted by theta1 in (-pi, pi]
            if MERGE_RADIUS < diff < 2 * np.pi - MERGE_RADIUS:
                if Q[i, 0] > MERGE_RADIUS - np.pi:
                    break  # past the window, and no wrapped neighbour near pi
                j += 1
                continue
            near = True
            for k in range(1, 6):
                if abs(_wrap(Q[j, k] - Q[i, k])) > MERGE_RADIUS:
                    near = False
                    break
            if near and _joined(TE, table, Q, i, j, fr, q):
                merged = j
                break
            j += 1
        if merged < 0:
            i += 1
            continue
        drop = merged if R[merged] >= R[i] else i
        keep = i if drop == merged else merged
        M[keep] = min(M[keep] + M[drop], 127)
        for k in range(drop, count - 1):
            Q[k, :] = Q[k + 1]
            R[k] = R[k + 1]
            L[k, :] = L[k + 1]
            M[k] = M[k + 1]
        count -= 1
        # Rows before i were already tested against every later row; retest from i.
    return count


@njit(cache=True)
def solve_on_axis(phi, TE, table, Q, R, L, count, fr, cs, q):
    """Candidates with ``p5`` on the ``z1`` axis; returns the new count.

    The continuum at such a point (arm along the axis) is decided before, by
    :func:`axis_continuum`.
    """
    a2, d4, a5, d1 = table[1, 1], table[3, 0], table[4, 1], table[0, 0]
    _px, _py, h, tx, ty, tz = circle_frame(TE, phi, a5, d1)
    for e in (1.0, -1.0):
        ok, t2, t3, _ex, _ez = planar_2r_z4(0.0, h, e, a2, d4)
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
        for sgn in (1.0, -1.0):  # base +- off, through one call site of try_arm (compile time)
            count = try_arm(base + sgn * off, t2, t3, TE, table, Q, R, L, count, fr, cs, q)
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
def tangency_samples(TE, table, samples, mags):
    """``P`` at the :data:`.circle.N_SAMPLES` angles into ``samples``; returns ``(jmax, vanishes, ratio)``.

    ``mags`` gets the size of each sample's two terms, ``|lhs| + |rhs|``: a sample is off by a
    few ulps of it, however small the difference. ``jmax`` is the sample of largest ``|P|``;
    ``vanishes``: ``P == 0`` to rounding, or within rounding of the continuum family (see
    :data:`CONTINUUM_ZERO`). ``ratio`` is ``max|P|`` over its bound (``inf`` for a zero bound), the
    distance to the continuum family that :data:`NEAR_CONTINUUM` flags.
    """
    a2, d4, a5, d1 = table[1, 1], table[3, 0], table[4, 1], table[0, 0]
    pmax = 0.0
    jmax = 0
    mag = 0.0
    bound = 0.0
    for j in range(N_SAMPLES):
        lhs, rhs, _delta, bnd = tangency_terms_cs(TE, SAMPLE_COS[j], SAMPLE_SIN[j], a2, d4, a5, d1)
        samples[j] = lhs - rhs
        mags[j] = abs(lhs) + abs(rhs)
        mag = max(mag, mags[j])
        bound = max(bound, bnd)
        if abs(samples[j]) > pmax:
            pmax = abs(samples[j])
            jmax = j
    ratio = pmax / bound if bound > 0.0 else np.inf
    return jmax, pmax <= POLY_ZERO * mag or pmax <= CONTINUUM_ZERO * bound, ratio


@njit(cache=True)
def continuum_status(TE, table, samples, mags):
    """Decide the continua before any root is sought: ``(jmax, decided, infinite, ratio)``.

    Fills ``samples`` with ``P`` and ``mags`` with the sizes of its terms (see
    :func:`tangency_samples`). If ``P`` vanishes, every
    reachable point of ``S`` satisfies the tangency: a continuum iff some point is reachable
    (for ``p_E`` on the axis and ``z_E = +-z1``, all of ``S`` or none of it, see
    :func:`.continua.continuum_band`), else no IKS; ``decided`` either way. Otherwise the
    one other continuum, at an axis point (:func:`axis_continuum`). ``ratio`` as in
    :func:`tangency_samples`.
    """
    jmax, vanishes, ratio = tangency_samples(TE, table, samples, mags)
    if vanishes:
        return jmax, True, circle_reachable(TE, table), ratio
    if axis_continuum(TE, table):
        return jmax, True, True, ratio
    return jmax, False, False, ratio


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
def refine_root(TE, phi, g0, sigma, a2, d4, a5, d1):
    """Secant steps on ``G_sigma`` from a root ``phi`` of the squared ``P`` (exact to rounding)
    with ``G_sigma(phi) = g0`` above rounding level; at most 5, stopping once ``|G|`` is at
    rounding level (:data:`ROOT_NOISE`). Returns the angle of least ``|G|`` seen."""
    x0 = phi
    x1 = phi + 1e-7
    best, gbest = phi, abs(g0)
    for _ in range(5):
        ok, g1, m1 = tangency_branch(TE, x1, sigma, a2, d4, a5, d1)
        if not ok:
            break
        if abs(g1) < gbest:
            best, gbest = x1, abs(g1)
        if g1 == g0 or abs(g1) <= ROOT_NOISE * m1:
            break
        x0, x1, g0 = x1, x1 - g1 * (x1 - x0) / (g1 - g0), g1
    return best


@njit(cache=True)
def arm_tangency(px, py, h, tx, ty, tz, e, a2, d4):
    """``(ok, z4 . t, t1, t2, t3)`` of branch ``(s = +1, e)`` at a point of ``S`` with tangent ``t``.

    The same test as :func:`branch_tangency`, with ``z_4`` from the planar geometry
    (:func:`.regional.planar_2r_z4`) instead of ``sin``/``cos`` of the angles just found; it
    holds for the shoulder flip of the solution as well (same elbow and wrist points).
    """
    rho = np.sqrt(px * px + py * py)
    t1 = np.arctan2(py, px)
    ok, t2, t3, ex, ez = planar_2r_z4(rho, h, e, a2, d4)
    if not ok:
        return False, 0.0, 0.0, 0.0, 0.0
    # z4 = (ex x2 + ez z1) / |(ex, ez)| with x2 = (cos t1, sin t1, 0) = (px, py, 0) / rho.
    if rho > 0.0:
        horiz = (px * tx + py * ty) / rho
    else:
        horiz = np.cos(t1) * tx + np.sin(t1) * ty
    n = np.sqrt(ex * ex + ez * ez)
    return True, (ex * horiz + ez * tz) / n, t1, t2, t3


# Root windows. The polynomial's coefficients come from samples of P whose rounding errors are
# relative to the *largest* sample (SAMPLE_TO_POLY mixes them all), so where |P| is small
# compared with its largest values (a wrist offset a5 large against the arm: most of S is far
# out of reach, where P is large; two roots of G_+ and G_- close together) a root of the
# polynomial is only known to the width of the window in which |p| stays within that noise.
# G_sigma itself is accurate to the rounding of its own terms, so inside such a window the
# roots are bracketed on G_sigma directly (WINDOW_SAMPLES sign tests) and refined there.
VALUE_NOISE = 16 * 2.220446049250313e-16  # |computed p(u) - P's exact image| <= this * scale(u) (few ulps, x2)
WINDOW_SAFETY = 4.0  # the window's half-width over the estimated uncertainty of the root
WINDOW_MIN = 1e-10  # (rad) narrower: the root is as accurate as the secant step makes it, as before
WINDOW_MAX = 0.2  # (rad) cap: a wider uncertainty is covered by the neighbouring candidates' windows
WINDOW_SAMPLES = 8  # sign tests of G_sigma across a window
BRACKET_ITERS = 60  # Illinois steps on a bracket (each at least halves it every other step)


@njit(cache=True)
def root_window(c, noise, u):
    """Half-width (in the circle angle, rad) of the window around a candidate root ``u`` of the
    coefficients ``c`` (noise ``noise``, see :func:`.roots.real_roots`) within which the exact
    ``P`` may vanish: the ``w`` with ``|p| + |p'| w + |p''| w^2 / 2 = e`` (``e`` the value noise
    :data:`VALUE_NOISE` times the touch scale), times :data:`WINDOW_SAFETY`, mapped from ``u`` to
    the angle (``dphi = 2 du / (1 + u^2)``)."""
    n = c.shape[0] - 1
    p0 = c[n]
    p1 = 0.0
    p2 = 0.0
    scale = abs(c[n]) + noise[n]
    au = abs(u)
    for k in range(n - 1, -1, -1):
        p2 = p2 * u + p1
        p1 = p1 * u + p0
        p0 = p0 * u + c[k]
        scale = scale * au + (abs(c[k]) + noise[k])
    e = VALUE_NOISE * scale + abs(p0)
    a1 = abs(p1)
    a2 = abs(2.0 * p2)
    den = a1 + np.sqrt(a1 * a1 + 2.0 * a2 * e)
    if not den > 0.0:
        return WINDOW_MAX
    w = WINDOW_SAFETY * 2.0 * e / den
    return min(WINDOW_MAX, 2.0 * w / (1.0 + u * u))


@njit(cache=True)
def bracket_root(TE, lo, hi, glo, ghi, sigma, a2, d4, a5, d1):
    """A root of ``G_sigma`` in ``[lo, hi]`` (``glo``, ``ghi`` of opposite signs): Illinois steps
    until ``G`` is at rounding level (:data:`ROOT_NOISE`) or the bracket is a few ulps wide."""
    side = 0
    x = 0.5 * (lo + hi)
    for _ in range(BRACKET_ITERS):
        x = (lo * ghi - hi * glo) / (ghi - glo)
        if not (lo < x < hi):
            x = 0.5 * (lo + hi)
        ok, g, m = tangency_branch(TE, x, sigma, a2, d4, a5, d1)
        if not ok:
            return x
        if abs(g) <= ROOT_NOISE * m or hi - lo <= 4e-16 * (1.0 + abs(x)):
            return x
        if (g < 0.0) == (glo < 0.0):
            lo, glo = x, g
            if side == -1:
                ghi *= 0.5
            side = -1
        else:
            hi, ghi = x, g
            if side == 1:
                glo *= 0.5
            side = 1
    return x


@njit(cache=True)
def solve_generic(phi0, c0, s0, u, window, TE, table, Q, R, L, count, fr, cs, q, cand):
    """Back-substitute the circle angle ``phi0 + 2 atan(u)`` (a root ``u`` of the tangency
    polynomial; ``c0, s0`` the cos and sin of ``phi0``) into every shoulder/elbow branch that
    holds there.

    ``window`` (rad, :func:`root_window`): how far the exact root may be from ``u``. Above
    :data:`WINDOW_MIN` the roots of each ``G_sigma`` within it are also bracketed and refined
    on ``G_sigma`` itself. ``cand`` is a work array of ``WINDOW_SAMPLES + 1`` angles."""
    a2, d4, a5, d1 = table[1, 1], table[3, 0], table[4, 1], table[0, 0]
    # cos and sin of phi = phi0 + psi from the half-angle tangent u = tan(psi / 2): no trig.
    w = 1.0 / (1.0 + u * u)
    cp = (1.0 - u * u) * w
    sp = 2.0 * u * w
    px, py, h, tx, ty, tz = circle_frame_cs(TE, c0 * cp - s0 * sp, s0 * cp + c0 * sp, a5, d1)
    ok, gu, gv, mag = tangency_parts(px, py, h, tx, ty, tz, a2, d4)
    phic = phi0 + 2.0 * np.arctan(u)
    for sigma in (1.0, -1.0):
        ncand = 0
        g = gu + sigma * gv
        # The candidate itself (the usual case: G_sigma at rounding level there, or a secant
        # step away); a near-double root of G_sigma (no sign change near it) is taken here.
        if ok and abs(g) <= BRANCH_TOL * mag:
            cand[0] = np.nan if abs(g) <= ROOT_NOISE * mag else refine_root(TE, phic, g, sigma, a2, d4, a5, d1)
            ncand = 1
        if window > WINDOW_MIN:
            okp, gp, _m = tangency_branch(TE, phic - window, sigma, a2, d4, a5, d1)
            xp = phic - window
            for j in range(1, WINDOW_SAMPLES + 1):
                x = phic - window + 2.0 * window * j / WINDOW_SAMPLES
                okx, gx, _m = tangency_branch(TE, x, sigma, a2, d4, a5, d1)
                if okp and okx and gp != 0.0 and (gp < 0.0) != (gx < 0.0):
                    cand[ncand] = bracket_root(TE, xp, x, gp, gx, sigma, a2, d4, a5, d1)
                    ncand += 1
                okp, gp, xp = okx, gx, x
        for k in range(ncand):
            if np.isnan(cand[k]):
                bx, by, bh, btx, bty, btz = px, py, h, tx, ty, tz  # G_sigma at rounding level at u
            else:
                bx, by, bh, btx, bty, btz = circle_frame(TE, cand[k], a5, d1)
            # G_sigma = 0 holds on the two branches with s * e = -sigma (the other sign of the
            # square root in the 3R chain); tests check this pairing against all four branches.
            # Both are one planar solve: (s, e) = (1, -sigma) and its shoulder flip (-1, sigma).
            okb, gb, t1, t2, t3 = arm_tangency(bx, by, bh, btx, bty, btz, -sigma, a2, d4)
            if not (okb and abs(gb) <= BRANCH_TOL):
                continue
            for flip in range(2):  # one call site of try_arm: every call site costs compile time
                if flip:
                    t1, t2, t3 = shoulder_flip(t1, t2, t3)
                count = try_arm(t1, t2, t3, TE, table, Q, R, L, count, fr, cs, q)
    return count


# The shoulder point. Where S passes a distance delta from the shoulder (0, 0, d1) and the 3R
# chain reaches that close (a2 = d4, or nearly: its inner radius is |a2 - d4|), the direction
# of p5 from the shoulder turns by about pi over a circle arc of about delta / a5, and with it
# theta1 and theta2: G_sigma has several roots on that arc (on a2 = d4, c3 = 0 puts p5 at the
# shoulder; 12 of the 16 IKS of the pose of tests/test_shoulder.py are there), and P, which
# carries the factor L2^3 there, has a cluster of up to 12 roots that its coefficients (noise
# relative to the largest sample) cannot resolve. G_sigma itself is accurate relative to its
# own scale (~ L^3, L = |p5 - shoulder|), and its features are of the size of L, so the arc is
# swept on G_sigma directly with steps proportional to L, phi = phi* + k sinh(s) (k = delta /
# a5, s uniform: the direction of p5 from the shoulder turns by about SHOULDER_STEP per step),
# and every sign change is bracketed (bracket_root).
SHOULDER_NEAR = 0.05  # delta below this times a2 + d4 + a5: sweep the arc
SHOULDER_ARC = 0.2  # the arc reaches L ~ this times a2 + d4 + a5 on either side (phi capped at pi)
SHOULDER_STEP = 0.02  # the step in s
SHOULDER_K_MIN = 1e-15  # k below this is rounding (delta at the ulp level of p5)


@njit(cache=True)
def solve_near_shoulder(TE, table, Q, R, L, count, fr, cs, q):
    """Roots of ``G_sigma`` on the arc of ``S`` next to the shoulder point (see
    :data:`SHOULDER_NEAR`), back-substituted as in :func:`solve_generic`; returns the new count."""
    a2, d4, a5, d1 = table[1, 1], table[3, 0], table[4, 1], table[0, 0]
    scale = a2 + d4 + a5
    cx, cy, cz = TE[0, 3], TE[1, 3], TE[2, 3] - d1
    cxe = cx * TE[0, 0] + cy * TE[1, 0] + cz * TE[2, 0]
    cye = cx * TE[0, 1] + cy * TE[1, 1] + cz * TE[2, 1]
    cze = cx * TE[0, 2] + cy * TE[1, 2] + cz * TE[2, 2]
    rin = np.hypot(cxe, cye)
    delta = np.hypot(rin - a5, cze)  # the distance of S from the shoulder
    if not (delta < SHOULDER_NEAR * scale) or abs(a2 - d4) > delta + SHOULDER_NEAR * scale:
        return count
    phis = np.arctan2(-cye, -cxe) if rin > 0.0 else 0.0  # the point of S nearest the shoulder
    k = max(delta / a5, SHOULDER_K_MIN)
    arc = min(np.pi, SHOULDER_ARC * scale / a5)
    smax = np.arcsinh(arc / k)
    # n even: sample n / 2 is phi* itself, the point of S nearest the shoulder, hence the
    # nearest to the inner sphere |p5| = |a2 - d4| of the chain's reach; where S dips into it
    # (an arc too short for the step there), phi* is unreachable and its steps cross the border.
    n = 2 * int(np.ceil(smax / SHOULDER_STEP))
    for sigma in (1.0, -1.0):
        okp, gp, xp = False, 0.0, 0.0
        for j in range(n + 1):
            x = phis + k * np.sinh(-smax + 2.0 * smax * j / n)
            okx, gx, _m = tangency_branch(TE, x, sigma, a2, d4, a5, d1)
            lo, hi, glo, ghi = xp, x, gp, gx
            piece = okp and okx
            if j > 0 and okp != okx:
                # The step crosses the chain's reach (|p5| = |a2 - d4| or a2 + d4): a root between
                # the reachable sample and the border (where G_+ = G_-, a fold of the 3R chain) has
                # no sign change between samples; bisect the border and test that piece.
                a, b = xp, x
                for _ in range(60):
                    mid = 0.5 * (a + b)
                    okm, gm, _m = tangency_branch(TE, mid, sigma, a2, d4, a5, d1)
                    if okm == okp:
                        a = mid
                    else:
                        b = mid
                xb = a if okp else b
                okb, gb, _m = tangency_branch(TE, xb, sigma, a2, d4, a5, d1)
                if okp:
                    hi, ghi = xb, gb
                else:
                    lo, glo = xb, gb
                piece = okb  # the piece [lo, hi] is reachable iff its border point is
            if piece and glo != 0.0 and ghi != 0.0 and (glo < 0.0) != (ghi < 0.0):
                root = bracket_root(TE, lo, hi, glo, ghi, sigma, a2, d4, a5, d1)
                bx, by, bh, btx, bty, btz = circle_frame(TE, root, a5, d1)
                okb, gb, t1, t2, t3 = arm_tangency(bx, by, bh, btx, bty, btz, -sigma, a2, d4)
                if okb and abs(gb) <= BRANCH_TOL:
                    for flip in range(2):
                        if flip:
                            t1, t2, t3 = shoulder_flip(t1, t2, t3)
                        count = try_arm(t1, t2, t3, TE, table, Q, R, L, count, fr, cs, q)
            okp, gp, xp = okx, gx, x
    return count

# Layout of the one float work array of solve_pose_exact (one allocation per pose, not seven).
_W_SAMPLES = 0
_W_MAGS = _W_SAMPLES + N_SAMPLES
_W_COEFFS = _W_MAGS + N_SAMPLES
_W_NOISE = _W_COEFFS + SAMPLE_TO_POLY.shape[0]
_W_ROOTS = _W_NOISE + SAMPLE_TO_POLY.shape[0]
# The roots' room: the proven worst case of real_roots at degree 10 (2^10 - 1, see
# roots.roots_capacity; 2 * 11 was exceeded at a2 = d4). np.empty does not touch it.
_N_ROOTS = roots_capacity.py_func(SAMPLE_TO_POLY.shape[0] - 1)  # plain Python: no compile at import
_W_FRAMES = _W_ROOTS + _N_ROOTS
_W_CS = _W_FRAMES + 7 * 4 * 4
_W_Q = _W_CS + 6 * 2
_W_CAND = _W_Q + 6
_W_SIZE = _W_CAND + WINDOW_SAMPLES + 1


@njit(cache=True)
def solve_pose_exact(TE, table, Q, R, L, M):
    """All IKS of one pose into ``Q`` (rows), ``R`` (residuals) and ``L`` (labels, (32, 4) int8,
    :mod:`.labels`), ``M`` (32,) int8 the rows' multiplicities (:func:`merge_joined`); returns ``(count, infinite, ratio)``, ``ratio`` the distance to the
    continuum family of :func:`tangency_samples` (``inf`` for a pose beyond reach, not sampled)."""
    a2, d4, a5, d1 = table[1, 1], table[3, 0], table[4, 1], table[0, 0]
    dist = np.sqrt(TE[0, 3] ** 2 + TE[1, 3] ** 2 + (TE[2, 3] - d1) ** 2)
    if dist > (a2 + d4 + a5) * (1.0 + 1e-12):
        return 0, False, np.inf
    m = N_SAMPLES
    nc = SAMPLE_TO_POLY.shape[0]
    work = np.empty(_W_SIZE)
    samples = work[_W_SAMPLES : _W_SAMPLES + m]
    mags = work[_W_MAGS : _W_MAGS + m]
    jmax, decided, infinite, ratio = continuum_status(TE, table, samples, mags)
    if decided:
        return 0, infinite, ratio
    # Put u = infinity (psi = pi) at the largest sample, so no root sits near it.
    phi0 = 2 * np.pi * jmax / m - np.pi
    coeffs = work[_W_COEFFS : _W_COEFFS + nc]
    # Each coefficient is a combination of all samples: it carries their rounding errors
    # (sizes ``mags``) through |SAMPLE_TO_POLY| even where it is itself a rounding residue, as at
    # a double root of P at phi0 (u = 0), which symmetric poses put there (phi0 is a sample).
    noise = work[_W_NOISE : _W_NOISE + nc]
    coeffs[:] = 0.0
    noise[:] = 0.0
    for k in range(m):
        j = (jmax + m // 2 + k) % m  # = jmax - m // 2 + k mod m, with a nonnegative operand
        sj = samples[j]
        mj = mags[j]
        for i in range(nc):
            coeffs[i] += SAMPLE_TO_POLY[i, k] * sj
            noise[i] += SAMPLE_TO_POLY_ABS[i, k] * mj
    roots = work[_W_ROOTS : _W_ROOTS + _N_ROOTS]
    nroots = real_roots(coeffs, roots, noise)
    fr = work[_W_FRAMES : _W_FRAMES + 7 * 4 * 4].reshape((7, 4, 4))
    cs = work[_W_CS : _W_CS + 6 * 2].reshape((6, 2))
    q = work[_W_Q : _W_Q + 6]
    # phi0 = 2 pi jmax / m - pi: its cos and sin are minus those of sample jmax.
    c0, s0 = -SAMPLE_COS[jmax], -SAMPLE_SIN[jmax]
    count = 0
    cand = work[_W_CAND : _W_CAND + WINDOW_SAMPLES + 1]
    for k in range(M.shape[0]):
        M[k] = 1
    for k in range(nroots):
        window = root_window(coeffs, noise, roots[k])
        count = solve_generic(phi0, c0, s0, roots[k], window, TE, table, Q, R, L, count, fr, cs, q, cand)
    count = solve_near_shoulder(TE, table, Q, R, L, count, fr, cs, q)
    ncross, crossings = axis_crossings(TE, a5, d1, 1e-7)
    for k in range(ncross):
        count = solve_on_axis(crossings[k], TE, table, Q, R, L, count, fr, cs, q)
    if count == Q.shape[0]:
        ratio = 0.0  # the buffer is full, candidates may have been dropped: flag it (see MAX_SOL)
    sort_solutions(Q, R, L, count)
    count = merge_joined(TE, table, Q, R, L, M, count, fr, q)
    return count, False, ratio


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
    L = np.empty((MAX_SOL, 4), dtype=np.int8)  # the labels are not part of these outputs
    M = np.empty(MAX_SOL, dtype=np.int8)  # nor the multiplicities
    for k in range(Ts.shape[0]):
        cnt[k], inf[k], _ratio = solve_pose_exact(Ts[k], table, Q[k], R[k], L, M)
    return Q, R, cnt, inf


@njit(cache=True, parallel=True)
def solve_batch_exact_parallel(Ts, table):
    """:func:`solve_batch_exact` with the poses spread over numba's threads (bit-identical:
    every pose is solved by the same serial code into its own rows)."""
    Q, R, cnt, inf = alloc_outputs(Ts.shape[0])
    for k in prange(Ts.shape[0]):
        c, i, _ratio = solve_pose_exact(
            Ts[k], table, Q[k], R[k], np.empty((MAX_SOL, 4), dtype=np.int8), np.empty(MAX_SOL, dtype=np.int8)
        )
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
