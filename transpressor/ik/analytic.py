"""Closed-form IK of the paper's two special pose families (Sect. 3.3 and 3.4).

No sampling and no iteration: every solution is a 3R triangle plus the closed-form
wrist of :mod:`.wrist`, checked against the pose. Names use the paper's words.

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
from ..dh import fk, frames, wrap_angle
from .continua import axis_point_continuum, chain_reaches, reach_tol
from .polish import RESIDUAL_TOL
from .regional import planar_2r, regional_branch
from .wrist import wrist_angles

FAMILY_TOL = 1e-12
FAMILIES = (None, "vertical", "zaxis")  # names of the codes of :func:`family_codes`


@njit(cache=True)
def _family_kernel(Ts, tol):
    out = np.zeros(Ts.shape[0], dtype=np.int8)
    for k in range(Ts.shape[0]):
        T = Ts[k]
        if abs(abs(T[2, 2]) - 1.0) <= tol and abs(T[0, 2]) <= tol and abs(T[1, 2]) <= tol:
            out[k] = 1
        elif np.hypot(T[0, 3], T[1, 3]) <= tol and abs(T[0, 0]) <= tol and abs(T[1, 0]) <= tol and abs(T[2, 0] + 1.0) <= tol:
            out[k] = 2
    return out


def family_codes(Ts: np.ndarray, tol: float = FAMILY_TOL) -> np.ndarray:
    """Family of each (validated) pose of ``(N, 4, 4)`` as ``(N,)`` int8 codes into :data:`FAMILIES`.

    ``1`` (vertical): ``z_E = +-z1`` within ``tol``; ``2`` (z1 axis): ``p_E`` on the ``z1``
    axis with ``x_E = -z1`` (Eq. 1 (the paper's end-effector pose) rotated about ``z1``); ``0``: neither.
    One compiled loop, so that a single pose (:func:`family_of`) and a batch are classified
    by the same floating-point comparisons.
    """
    return _family_kernel(np.ascontiguousarray(Ts, dtype=float), float(tol))


def family_of(T: np.ndarray, tol: float = FAMILY_TOL) -> str | None:
    """``"vertical"``, ``"zaxis"`` or ``None`` for one (validated) pose (see :func:`family_codes`)."""
    return FAMILIES[int(family_codes(np.asarray(T)[None], tol)[0])]


def _t4(table, t1, t2, t3):
    return frames(np.array([t1, t2, t3, 0.0, 0.0, 0.0]), table)[3]


def _arm(table, TE, t1, t2, t3):
    """Complete a 3R solution with the closed-form wrist."""
    t4, t5, t6 = wrist_angles(_t4(table, t1, t2, t3), TE, table[3, 0], table[4, 1])
    return np.array([t1, t2, t3, t4, t5, t6])


def _planar_dir(rho_s, h, e, a2, length):
    """Planar chain of links ``a2`` and ``length`` reaching ``(rho_s, h)``: ``(ok, t2, t23)``.

    ``t23`` is the direction of the second link, ``(-sin t23, cos t23)`` in the plane.
    """
    ok, t2, t3 = planar_2r(rho_s, h, e, a2, length)
    return ok, t2, t2 + t3


def _vertical(table, TE):
    a2, d4, a5, d1 = table[1, 1], table[3, 0], table[4, 1], table[0, 0]
    px, py, h = TE[0, 3], TE[1, 3], TE[2, 3] - d1
    rho_e = math.hypot(px, py)
    out: list[tuple[np.ndarray, str]] = []
    tol = reach_tol(a2, d4, a5)
    if rho_e <= FAMILY_TOL * (a2 + d4 + a5):
        # Rotating the whole arm about z1 keeps the pose: a continuum iff the chain reaches S
        # (continua.continuum_band), else nothing reaches it.
        return out, bool(chain_reaches(math.hypot(a5, h), a2, d4, tol))
    if abs(rho_e - a5) <= tol and axis_point_continuum(h, 0.0, a2, d4, tol):
        return out, True  # S through the axis, the arm along it there (continua, mechanism 2)
    ux, uy = px / rho_e, py / rho_e
    psi_e = math.atan2(py, px)
    for rho5, wname in ((rho_e + a5, "wrist in"), (rho_e - a5, "wrist out")):
        for s, sname in ((1.0, "shoulder front"), (-1.0, "shoulder back")):
            for e, ename in ((1.0, "elbow up"), (-1.0, "elbow down")):
                ok, t1, t2, t3 = regional_branch(rho5 * ux, rho5 * uy, h, s, s * e, a2, d4)
                if ok and rho5 == 0.0:
                    # p5 on the axis: regional_branch measures theta1 from x1 (atan2(0, 0) = 0),
                    # but the wrist-out link is radial, so the arm plane is the one through p_E.
                    t1 += psi_e
                if ok:
                    out.append((_arm(table, TE, t1, t2, t3), f"{wname}, {sname}, {ename}"))
    for z4s, t23, ename in ((1.0, 0.0, "elbow down"), (-1.0, math.pi, "elbow up")):
        s2 = (h - z4s * d4) / a2
        if abs(s2) > 1.0:
            continue
        for t2, sname in ((math.asin(s2), "shoulder front"), (math.pi - math.asin(s2), "shoulder back")):
            rho5 = a2 * math.cos(t2)  # signed: negative when the arm reaches over the axis
            r5 = abs(rho5)
            if not (abs(r5 - a5) <= rho_e <= r5 + a5) or r5 == 0.0:
                continue
            # Angle at the axis between p_E and p5 in the triangle (rho_E, rho5, a5).
            cos_d = (rho_e * rho_e + r5 * r5 - a5 * a5) / (2 * rho_e * r5)
            delta = math.acos(max(-1.0, min(1.0, cos_d)))
            for side, lname in ((1.0, "left"), (-1.0, "right")):
                ang = psi_e + side * delta  # direction of p5 about z1
                t1 = ang if rho5 > 0 else ang + math.pi
                out.append((_arm(table, TE, t1, t2, t23 - t2), f"{lname}, {sname}, {ename}"))
    return out, False


def _zaxis(table, TE):
    a2, d4, a5, d1 = table[1, 1], table[3, 0], table[4, 1], table[0, 0]
    h = TE[2, 3] - d1
    psi = math.atan2(TE[1, 2], TE[0, 2])
    out: list[tuple[np.ndarray, str]] = []
    tol = reach_tol(a2, d4, a5)
    # S meets the axis at p5 = p_E -+ a5 z1 with a horizontal tangent there: with the arm along
    # the axis theta1 is free (continua.zaxis_continuum_heights). Decided from the lengths, not
    # from sin(theta2 + theta3) of planar_2r, which near a stretched arm is only sqrt(eps) exact.
    if any(axis_point_continuum(h5, 0.0, a2, d4, tol) for h5 in (h + a5, h - a5)):
        return out, True
    elbows = ((-1.0, "elbow up"), (1.0, "elbow down"))  # Table 1: elbow up is theta2 = pi/2 - alpha
    # Left / right: p5 on the axis, triangle Delta(d4, h5, a2).
    for h5, fname in ((h + a5, "no wrist flip"), (h - a5, "wrist flipped")):
        for t1, lname in ((psi, "left"), (psi + math.pi, "right")):
            for e, ename in elbows:
                ok, t2, t3 = planar_2r(0.0, h5, e, a2, d4)
                if not ok:
                    continue
                out.append((_arm(table, TE, t1, t2, t3), f"{lname}, {ename}, {fname}"))
    # Back / front: the arm in the plane of S, forearm plus wrist link along z4, Delta(d4 +- a5, h, a2).
    for length, fname in ((d4 + a5, "not flipped"), (d4 - a5, "flipped")):
        if length == 0.0:
            continue
        for t1, bname in ((psi + math.pi / 2, "back"), (psi - math.pi / 2, "front")):
            for e, ename in elbows:
                ok, t2, t23 = _planar_dir(0.0, h, e, a2, abs(length))
                if not ok:
                    continue
                if length < 0:
                    t23 += math.pi  # z4 points away from p_E when a5 > d4
                out.append((_arm(table, TE, t1, t2, t23 - t2), f"{bname}, {ename}, {fname}"))
    return out, False


def solve_analytic_pose(table: np.ndarray, TE: np.ndarray) -> tuple[np.ndarray, np.ndarray, list[str], bool]:
    """All IKS of one family pose: ``(q (k, 6), residuals (k,), names, infinite)``.

    Raises ``ValueError`` when ``TE`` is in neither family (tolerance :data:`FAMILY_TOL`).
    """
    fam = family_of(TE)
    if fam is None:
        raise ValueError(
            "pose is in neither closed-form family (vertical z_E, or the paper's pose (Eq. 1) on the z1 axis "
            f"rotated about z1, within {FAMILY_TOL:g}); use method='exact' or 'auto'"
        )
    cands, infinite = _vertical(table, TE) if fam == "vertical" else _zaxis(table, TE)
    if infinite or not cands:
        return np.zeros((0, 6)), np.zeros(0), [], infinite
    q = wrap_angle(np.array([c[0] for c in cands]))
    names = [c[1] for c in cands]
    T = fk(q, table)
    res = np.linalg.norm(T[:, :3, 3] - TE[:3, 3], axis=1) + np.linalg.norm(T[:, :3, :3] - TE[:3, :3], axis=(1, 2))
    keep: list[int] = []
    for i in np.flatnonzero(res <= RESIDUAL_TOL):
        d = [np.max(np.abs(wrap_angle(q[i] - q[j]))) for j in keep]
        if not d or min(d) > 1e-9:
            keep.append(int(i))  # coinciding solutions (on a count border) are kept once
    order = sorted(keep, key=lambda i: tuple(np.round(q[i], 9)))
    return q[order], res[order], [names[i] for i in order], False
