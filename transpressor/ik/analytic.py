"""Closed-form IK of the paper's two special pose families (Sect. 3.3 and 3.4).

No sampling and no iteration: every solution is a 3R triangle plus the closed-form
wrist of :mod:`.wrist`, checked against the pose. Names use the paper's words. Compiled
(:func:`solve_closed_pose`), so the batch drivers call it per pose like the exact solver.

Vertical ``z_E`` (Sect. 3.3), ``z_E = +-z1``, any position and yaw. With ``rho_E`` the
distance of ``p_E`` from the ``z1`` axis and ``h = p_Ez - d1``:

- *wrist in / wrist out* (``theta4`` in {0, pi}, links aligned in projection):
  ``p5`` on the radial line through ``p_E`` at distance ``rho_E + a5`` (wrist in: the
  last link points back towards the axis) or ``rho_E - a5`` (wrist out); all four
  shoulder/elbow branches, up to 8 IKS.
- *left / right* (``z4`` parallel to ``z1``: ``theta2 + theta3 = pi`` elbow up,
  ``= 0`` elbow down): ``s2 = (h -+ d4) / a2``, so ``p5`` runs on the circle of radius
  ``rho5 = a2 |c2|`` about the axis and must meet ``S``: two points when
  ``|rho5 - a5| < rho_E < rho5 + a5``. The paper states ``|rho5 - rho_E| <= a5``; the
  second half, ``rho_E >= a5 - rho5``, matters when ``rho_E < a5``. Up to 8 more IKS.

Poses on the ``z1`` axis (Sect. 3.4): Eq. 1 (the paper's end-effector pose) rotated about ``z1`` by
``psi`` (``x_E = -z1``, ``z_E = (cos psi, sin psi, 0)``), ``h = p_Ez - d1``:

- *left / right* (wrist extension along ``z1``, ``p5 = p_E + a5 z1`` not flipped,
  ``p_E - a5 z1`` flipped, triangle ``Delta(d4, h +- a5, a2)``), ``theta1 = psi`` (left)
  or ``psi + pi`` (right);
- *back / front* (wrist extension along ``z4``, the arm in the plane of ``S``,
  triangle ``Delta(d4 +- a5, h, a2)``), ``theta1 = psi + pi/2`` (back) or
  ``psi - pi/2`` (front);

each elbow up (``theta2 = pi/2 - alpha``, Table 1) or down: up to 16 IKS.

Continua are decided from the lengths by :mod:`.continua`, as in the other solvers:
vertical ``z_E`` with ``p_E`` on the axis is a continuum exactly on the band of
:func:`.continua.continuum_band` and has no IKS off it; vertical ``z_E`` at ``rho_E = a5``
and the ``z1``-axis family at :func:`.continua.zaxis_continuum_heights` have the arm along
the axis, ``theta1`` free.
"""

from __future__ import annotations

import math

import numpy as np

from .._jit import njit
from ..dh import frames_into
from .continua import REACH_REL_TOL, axis_point_continuum, chain_reaches
from .exact import _wrap
from .polish import RESIDUAL_TOL, pose_residual
from .regional import planar_2r, regional_branch
from .wrist import wrist_angles

FAMILY_TOL = 1e-12
FAMILIES = (None, "vertical", "zaxis")  # names of the codes of :func:`family_codes`


@njit(cache=True)
def family_code(T, tol):
    """Family code of one pose (see :func:`family_codes`)."""
    if abs(abs(T[2, 2]) - 1.0) <= tol and abs(T[0, 2]) <= tol and abs(T[1, 2]) <= tol:
        return 1
    if np.hypot(T[0, 3], T[1, 3]) <= tol and abs(T[0, 0]) <= tol and abs(T[1, 0]) <= tol and abs(T[2, 0] + 1.0) <= tol:
        return 2
    return 0


@njit(cache=True)
def _family_kernel(Ts, tol):
    out = np.zeros(Ts.shape[0], dtype=np.int8)
    for k in range(Ts.shape[0]):
        out[k] = family_code(Ts[k], tol)
    return out


def family_codes(Ts: np.ndarray, tol: float = FAMILY_TOL) -> np.ndarray:
    """Family of each (validated) pose of ``(N, 4, 4)`` as ``(N,)`` int8 codes into :data:`FAMILIES`.

    ``1`` (vertical): ``z_E = +-z1`` within ``tol``; ``2`` (z1 axis): ``p_E`` on the ``z1``
    axis with ``x_E = -z1`` (Eq. 1 (the paper's end-effector pose) rotated about ``z1``); ``0``: neither.
    One compiled test (:func:`family_code`), so that a single pose (:func:`family_of`), a
    batch and the batch drivers (:mod:`.drivers`) classify by the same floating-point comparisons.
    """
    return _family_kernel(np.ascontiguousarray(Ts, dtype=float), float(tol))


def family_of(T: np.ndarray, tol: float = FAMILY_TOL) -> str | None:
    """``"vertical"``, ``"zaxis"`` or ``None`` for one (validated) pose (see :func:`family_codes`)."""
    return FAMILIES[int(family_codes(np.asarray(T)[None], tol)[0])]


# Configuration names, indexed by the codes the compiled closed forms write per solution.
_ELBOWS = ("elbow up", "elbow down")
_SHOULDERS = ("shoulder front", "shoulder back")
NAMES = (
    tuple(f"{w}, {s}, {e}" for w in ("wrist in", "wrist out") for s in _SHOULDERS for e in _ELBOWS)  # 0-7
    + tuple(f"{lr}, {s}, {e}" for lr in ("left", "right") for s in _SHOULDERS for e in _ELBOWS)  # 8-15
    + tuple(f"{lr}, {e}, {f}" for f in ("no wrist flip", "wrist flipped") for lr in ("left", "right") for e in _ELBOWS)  # 16-23
    + tuple(f"{bf}, {e}, {f}" for f in ("not flipped", "flipped") for bf in ("back", "front") for e in _ELBOWS)  # 24-31
)
# Candidates of one family pose. Worst case, counted from the loops (each iteration adds at most
# one row, _add_arm): _vertical 2 (wrist) x 2 (shoulder) x 2 (elbow) + 2 (elbow) x 2 (theta2) x
# 2 (left/right) = 16; _zaxis 2 x 2 x 2 + 2 x 2 x 2 = 16 (tests/test_edges.py: a pose at the bound).
MAX_CLOSED = 16


@njit(cache=True)
def _add_arm(table, TE, t1, t2, t3, code, cq, cc, m, fr):
    """Complete a 3R solution with the closed-form wrist into candidate row ``m``; returns ``m + 1``."""
    q = cq[m]
    q[0] = t1
    q[1] = t2
    q[2] = t3
    q[3] = 0.0
    q[4] = 0.0
    q[5] = 0.0
    frames_into(q, table, fr, 3)
    t4, t5, t6 = wrist_angles(fr[3], TE, table[3, 0], table[4, 1])
    q[3] = t4
    q[4] = t5
    q[5] = t6
    cc[m] = code
    return m + 1


@njit(cache=True)
def _vertical(table, TE, cq, cc, fr):
    """Candidates of a vertical-z_E pose into ``cq``/``cc``: ``(m, infinite)``."""
    a2, d4, a5, d1 = table[1, 1], table[3, 0], table[4, 1], table[0, 0]
    px, py, h = TE[0, 3], TE[1, 3], TE[2, 3] - d1
    rho_e = math.hypot(px, py)
    tol = REACH_REL_TOL * (a2 + d4 + a5)
    m = 0
    if rho_e <= FAMILY_TOL * (a2 + d4 + a5):
        # Rotating the whole arm about z1 keeps the pose: a continuum iff the chain reaches S
        # (continua.continuum_band), else nothing reaches it.
        return 0, chain_reaches(math.hypot(a5, h), a2, d4, tol)
    if abs(rho_e - a5) <= tol and axis_point_continuum(h, 0.0, a2, d4, tol):
        return 0, True  # S through the axis, the arm along it there (continua, mechanism 2)
    ux, uy = px / rho_e, py / rho_e
    psi_e = math.atan2(py, px)
    for w in range(2):  # wrist in: rho5 = rho_E + a5; wrist out: rho_E - a5
        rho5 = rho_e + a5 if w == 0 else rho_e - a5
        for si in range(2):  # shoulder front, back
            s = 1.0 if si == 0 else -1.0
            for ei in range(2):  # elbow up, down
                e = 1.0 if ei == 0 else -1.0
                ok, t1, t2, t3 = regional_branch(rho5 * ux, rho5 * uy, h, s, s * e, a2, d4)
                if ok and rho5 == 0.0:
                    # p5 on the axis: regional_branch measures theta1 from x1 (atan2(0, 0) = 0),
                    # but the wrist-out link is radial, so the arm plane is the one through p_E.
                    t1 += psi_e
                if ok:
                    m = _add_arm(table, TE, t1, t2, t3, 4 * w + 2 * si + ei, cq, cc, m, fr)
    for ei in (1, 0):  # elbow down (z4 = +z1, theta2 + theta3 = 0), then elbow up (= pi)
        z4s = 1.0 if ei == 1 else -1.0
        t23 = 0.0 if ei == 1 else math.pi
        s2 = (h - z4s * d4) / a2
        if abs(s2) > 1.0:
            continue
        for si in range(2):
            t2 = math.asin(s2) if si == 0 else math.pi - math.asin(s2)
            rho5 = a2 * math.cos(t2)  # signed: negative when the arm reaches over the axis
            r5 = abs(rho5)
            if not (abs(r5 - a5) <= rho_e <= r5 + a5) or r5 == 0.0:
                continue
            # Angle at the axis between p_E and p5 in the triangle (rho_E, rho5, a5).
            cos_d = (rho_e * rho_e + r5 * r5 - a5 * a5) / (2 * rho_e * r5)
            delta = math.acos(max(-1.0, min(1.0, cos_d)))
            for li in range(2):  # left, right
                ang = psi_e + delta if li == 0 else psi_e - delta  # direction of p5 about z1
                t1 = ang if rho5 > 0 else ang + math.pi
                m = _add_arm(table, TE, t1, t2, t23 - t2, 8 + 4 * li + 2 * si + ei, cq, cc, m, fr)
    return m, False


@njit(cache=True)
def _zaxis(table, TE, cq, cc, fr):
    """Candidates of a z1-axis pose into ``cq``/``cc``: ``(m, infinite)``."""
    a2, d4, a5, d1 = table[1, 1], table[3, 0], table[4, 1], table[0, 0]
    h = TE[2, 3] - d1
    psi = math.atan2(TE[1, 2], TE[0, 2])
    tol = REACH_REL_TOL * (a2 + d4 + a5)
    # S meets the axis at p5 = p_E -+ a5 z1 with a horizontal tangent there: with the arm along
    # the axis theta1 is free (continua.zaxis_continuum_heights). Decided from the lengths, not
    # from sin(theta2 + theta3) of planar_2r, which near a stretched arm is only sqrt(eps) exact.
    if axis_point_continuum(h + a5, 0.0, a2, d4, tol) or axis_point_continuum(h - a5, 0.0, a2, d4, tol):
        return 0, True
    m = 0
    # Elbow up is theta2 = pi/2 - alpha (Table 1): e = -1 in planar_2r.
    # Left / right: p5 on the axis, triangle Delta(d4, h5, a2).
    for fi in range(2):  # no wrist flip (h5 = h + a5), wrist flipped (h - a5)
        h5 = h + a5 if fi == 0 else h - a5
        for li in range(2):
            t1 = psi if li == 0 else psi + math.pi
            for ei in range(2):
                ok, t2, t3 = planar_2r(0.0, h5, -1.0 if ei == 0 else 1.0, a2, d4)
                if ok:
                    m = _add_arm(table, TE, t1, t2, t3, 16 + 4 * fi + 2 * li + ei, cq, cc, m, fr)
    # Back / front: the arm in the plane of S, forearm plus wrist link along z4, Delta(d4 +- a5, h, a2).
    for fi in range(2):  # not flipped (d4 + a5), flipped (d4 - a5)
        length = d4 + a5 if fi == 0 else d4 - a5
        if length == 0.0:
            continue
        for bi in range(2):
            t1 = psi + math.pi / 2 if bi == 0 else psi - math.pi / 2
            for ei in range(2):
                ok, t2, t3 = planar_2r(0.0, h, -1.0 if ei == 0 else 1.0, a2, abs(length))
                if not ok:
                    continue
                t23 = t2 + t3
                if length < 0:
                    t23 += math.pi  # z4 points away from p_E when a5 > d4
                m = _add_arm(table, TE, t1, t2, t23 - t2, 24 + 4 * fi + 2 * bi + ei, cq, cc, m, fr)
    return m, False


@njit(cache=True)
def _before(a, b):
    """Row ``a`` sorts before row ``b``: lexicographic on the angles rounded to 1e-9."""
    for k in range(6):
        x = round(a[k], 9)
        y = round(b[k], 9)
        if x < y:
            return True
        if x > y:
            return False
    return False


@njit(cache=True)
def solve_closed_pose(TE, table, fam, Q, R, C, M):
    """All IKS of one family pose (``fam`` 1 vertical, 2 z1 axis) into ``Q``, ``R`` and name
    codes ``C`` (into :data:`NAMES`); returns ``(count, infinite)``.

    Candidates reaching ``TE`` to :data:`~.polish.RESIDUAL_TOL` are kept, coinciding ones
    (on a count border) once, in lexicographic order; ``M`` (int8) gets each row's
    multiplicity, the number of candidates that coincide in it (not merged silently, see
    :mod:`.multiplicity`).
    """
    cq = np.empty((MAX_CLOSED, 6))
    cc = np.empty(MAX_CLOSED, dtype=np.int8)
    fr = np.empty((7, 4, 4))
    if fam == 1:
        m, infinite = _vertical(table, TE, cq, cc, fr)
    else:
        m, infinite = _zaxis(table, TE, cq, cc, fr)
    if infinite:
        return 0, True
    count = 0
    for i in range(m):
        q = cq[i]
        for k in range(6):
            q[k] = _wrap(q[k])
        frames_into(q, table, fr)
        res = pose_residual(fr[6], TE)
        if not res <= RESIDUAL_TOL:
            continue
        dup = False
        for j in range(count):
            d = 0.0
            for k in range(6):
                d = max(d, abs(_wrap(q[k] - Q[j, k])))
            if d <= 1e-9:
                dup = True
                M[j] = min(M[j] + 1, 127)
                break
        if dup:
            continue  # coinciding solutions (on a count border) are kept once
        # Insertion keeps equal keys in candidate order (a stable sort).
        j = count
        while j > 0 and _before(q, Q[j - 1]):
            Q[j] = Q[j - 1]
            R[j] = R[j - 1]
            C[j] = C[j - 1]
            M[j] = M[j - 1]
            j -= 1
        Q[j] = q
        R[j] = res
        C[j] = cc[i]
        M[j] = 1
        count += 1
    return count, False


def solve_analytic_pose(table: np.ndarray, TE: np.ndarray) -> tuple[np.ndarray, np.ndarray, list[str], bool]:
    """All IKS of one family pose: ``(q (k, 6), residuals (k,), names, infinite)``.

    Raises ``ValueError`` when ``TE`` is in neither family (tolerance :data:`FAMILY_TOL`).
    """
    fam = int(family_codes(np.asarray(TE)[None])[0])
    if fam == 0:
        raise ValueError(
            "pose is in neither closed-form family (vertical z_E, or the paper's pose (Eq. 1) on the z1 axis "
            f"rotated about z1, within {FAMILY_TOL:g}); use method='exact' or 'auto'"
        )
    from .batch import normalised  # the solver's length unit (residuals in it); batch imports this module

    table, TE = normalised(np.asarray(table, dtype=float), np.asarray(TE, dtype=float))
    Q, R, C = np.empty((MAX_CLOSED, 6)), np.empty(MAX_CLOSED), np.empty(MAX_CLOSED, dtype=np.int8)
    M = np.ones(MAX_CLOSED, dtype=np.int8)
    count, infinite = solve_closed_pose(np.ascontiguousarray(TE, dtype=float), np.ascontiguousarray(table, dtype=float), fam, Q, R, C, M)
    return Q[:count].copy(), R[:count].copy(), [NAMES[c] for c in C[:count]], bool(infinite)
