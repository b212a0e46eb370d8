"""Rigorous certificate that one tracking step stays on one IKS branch.

For a step of a branch from ``(s_a, q_a)`` to ``(s_b, q_b)`` the pose error

    F(q, s) = ( p(q) - p_E(s),  1/2 sum_i  r_i^E(s) x r_i(q) )

(``r_i`` the columns of the rotations; ``dF/dq = J`` at a solution, the world-aligned
geometric Jacobian) is enclosed in arb balls over a box ``X`` around the step and the whole
interval ``S = [s_a, s_b]``, and the parametric Krawczyk operator

    K = y - C F(y, s_m) - (C G) (S - s_m) + (I - C J_F(X, S)) (X - y),

``y`` the centre of ``X``, ``s_m`` the middle of ``S``, ``C`` a float approximate inverse of
``J_F(y, s_m)``, ``G`` an enclosure of ``dF/ds(y, S)``, is tested for ``K`` inside the interior
of ``X``. When it is, for every ``s`` in ``S`` the pose ``X(s)`` has exactly one IK solution in
``X``, the solutions form one continuous curve through ``X``, and every matrix of the interval
Jacobian is regular, so ``det J != 0`` along that curve (the pose Jacobian equals ``J`` at the
solutions; proof in ``docs/tracking.md``). With ``q_a, q_b`` in ``X`` the two samples are on the same
branch: it cannot have jumped to another one, nor passed a fold. A second test on the
rotation part (``tr(R_E(s)^T R(q)) > -1`` on the box) rules out the spurious zeros of ``F``
at a half-turn. The joint segment is checked separately by
:func:`transpressor.paths.certify_path` (``|det J|`` bounded away from 0), as the issue asks.

Everything is arb ball arithmetic (python-flint, 53-bit), so rounding is accounted for; the
float inputs (``C``, ``y``, the box radii) need no accuracy, only the containment test matters.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from flint import arb, arb_mat

from .. import cell, dh
from ..robot import Transpressor
from .toolpath import ToolPath

ZERO = arb(0)


@dataclass(frozen=True)
class StepCertificate:
    """Outcome of :func:`certify_step`.

    ``certified``: both tests passed. ``krawczyk``: the tube test (unique solution in the
    box for all ``s`` of the step). ``reason``: why not, when not. ``contraction``: the
    largest ratio ``rad(K - y) / rad(X)`` over the joints (``< 1`` needed), ``inf`` when the
    test could not be evaluated.
    """

    certified: bool
    krawczyk: bool
    reason: str
    contraction: float


def _dh_ball(th: arb, d: float, a: float, ca: float, sa: float) -> arb_mat:
    ct, st = th.cos(), th.sin()
    return arb_mat(
        [
            [ct, -st * ca, st * sa, a * ct],
            [st, ct * ca, -ct * sa, a * st],
            [ZERO, arb(sa), arb(ca), arb(d)],
            [ZERO, ZERO, ZERO, arb(1)],
        ]
    )


def _frames_ball(robot: Transpressor, q: list[arb]) -> list[arb_mat]:
    """Enclosures of ``T_1..T_7`` for all joint vectors in the box ``q`` (the DH chain of :mod:`transpressor.dh`)."""
    out = [arb_mat([[arb(1.0 if i == j else 0.0) for j in range(4)] for i in range(4)])]
    for i, (d, a, _al, ca, sa) in enumerate(robot.table.tolist()):
        out.append(out[-1] * _dh_ball(q[i], d, a, ca, sa))
    return out


def _cross(u, v):
    return [u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]]


def _col(M: arb_mat, c: int, n: int = 3) -> list[arb]:
    return [M[r, c] for r in range(n)]


def _error_and_jacobian(robot: Transpressor, q: list[arb], pose_p, pose_R: arb_mat, with_jacobian: bool):
    """``F(q, s)`` (6 arb) and, if asked, ``dF/dq`` (6x6 nested lists) over the balls given."""
    fr = _frames_ball(robot, q)
    T = fr[6]
    p = _col(T, 3)
    rq = [_col(T, c) for c in range(3)]
    rE = [_col(pose_R, c) for c in range(3)]
    half = arb(0.5)
    Frot = [ZERO, ZERO, ZERO]
    for c in range(3):
        x = _cross(rE[c], rq[c])
        Frot = [Frot[k] + half * x[k] for k in range(3)]
    F = [p[k] - pose_p[k] for k in range(3)] + Frot
    if not with_jacobian:
        return F, fr
    Jcols = []
    for j in range(6):
        z = _col(fr[j], 2)
        o = _col(fr[j], 3)
        jv = _cross(z, [p[k] - o[k] for k in range(3)])
        # d r_c / dq_j = z_j x r_c, so dF_rot/dq_j = 1/2 sum_c r_c^E x (z_j x r_c)
        jw = [ZERO, ZERO, ZERO]
        for c in range(3):
            x = _cross(rE[c], _cross(z, rq[c]))
            jw = [jw[k] + half * x[k] for k in range(3)]
        Jcols.append(jv + jw)
    J = [[Jcols[j][i] for j in range(6)] for i in range(6)]
    return F, fr, J


def _skew(v) -> arb_mat:
    return arb_mat([[ZERO, -v[2], v[1]], [v[2], ZERO, -v[0]], [-v[1], v[0], ZERO]])


def _vec(v) -> arb_mat:
    return arb_mat([[x] for x in v])


def _rot_part(M: arb_mat, P: arb_mat) -> list[arb]:
    """``1/2 sum_c r^E_c x (M r_c)`` for ``P = R R_E^T``: ``sum_c a_c x b_c = vee(B A^T - A B^T)``."""
    N = M * P
    half = arb(0.5)
    return [half * (N[2, 1] - N[1, 2]), half * (N[0, 2] - N[2, 0]), half * (N[1, 0] - N[0, 1])]


def _centred_jacobian(fr_y, fr_X, RE: arb_mat, delta: list[arb]) -> list[list[arb]]:
    """``dF/dq`` over the box, in centred form: ``J(y) + sum_k dJ/dq_k(X) (X_k - y_k)``.

    Column ``j`` of ``dF/dq`` is ``(z_j x (p - o_j), 1/2 sum_c r^E_c x (z_j x r_c))``. With
    ``dz_j/dq_k = z_k x z_j``, ``do_j/dq_k = z_k x (o_j - o_k)`` (``k < j``, else 0),
    ``dp/dq_k = z_k x (p - o_k)`` and ``dr_c/dq_k = z_k x r_c`` its derivative is
    ``(M (p - o_max(j,k)), 1/2 sum_c r^E_c x (M r_c))`` with ``M = [z_j][z_k] + [z_k x z_j]``
    for ``k < j`` and ``M = [z_j][z_k]`` otherwise, i.e. ``M = [z_min(j,k)][z_max(j,k)]``. Evaluated on the crude enclosures ``fr_X`` these only
    enter multiplied by ``X_k - y_k``, which keeps the wrapping of the interval DH chain out
    of the first-order width.
    """
    RT = RE.transpose()

    def parts(fr):
        z = [_col(fr[j], 2) for j in range(6)]
        o = [_vec(_col(fr[j], 3)) for j in range(7)]
        R = arb_mat([[fr[6][r, c] for c in range(3)] for r in range(3)])
        return z, o, R * RT

    zy, oy, Py = parts(fr_y)
    z, o, P = parts(fr_X)
    Zy = [_skew(v) for v in zy]
    Z = [_skew(v) for v in z]
    # [z_j][z_k] + [z_k x z_j] = [z_k][z_j] (as [a x b] = [a][b] - [b][a]): M depends on the pair only
    MM = {(a, b): Z[a] * Z[b] for a in range(6) for b in range(a, 6)}
    cols = []
    for j in range(6):
        v = Zy[j] * (oy[6] - oy[j])
        col = [v[0, 0], v[1, 0], v[2, 0]] + _rot_part(Zy[j], Py)
        for k in range(6):
            M = MM[(min(j, k), max(j, k))]
            dv = M * (o[6] - o[max(j, k)])
            d = [dv[0, 0], dv[1, 0], dv[2, 0]] + _rot_part(M, P)
            col = [col[i] + d[i] * delta[k] for i in range(6)]
        cols.append(col)
    return [[cols[j][i] for j in range(6)] for i in range(6)]


def _ds_error(fr, ball) -> list[arb]:
    """``dF/ds`` at fixed ``q``: ``(-dp/ds, 1/2 sum_c (omega x r_c^E) x r_c(q))``."""
    T = fr[6]
    rq = [_col(T, c) for c in range(3)]
    rE = [_col(ball.R, c) for c in range(3)]
    half = arb(0.5)
    g = [ZERO, ZERO, ZERO]
    for c in range(3):
        x = _cross(_cross(ball.w, rE[c]), rq[c])
        g = [g[k] + half * x[k] for k in range(3)]
    return [-x for x in ball.dp] + g


def box_test(robot: Transpressor, path: ToolPath, s_a: float, s_b: float, y: np.ndarray, rad: np.ndarray, qs=()) -> StepCertificate:
    """Krawczyk test on the box ``y +- rad`` (floats, radians) over ``[s_a, s_b]``; the points ``qs`` must lie in it.

    The box is in the robot's joint values. With a URDF joint map the test is on
    ``G(q, s) = F(joint_sign * q + joint_offset, s)``: the DH angles are arb balls of the exact
    affine image (``sign * x`` is exact, the offset's sum is enclosed) and ``dG/dq = dF/dtheta
    diag(joint_sign)``, so no rounded conversion enters the proof.
    """
    X = [arb(float(m), float(r)) for m, r in zip(y, rad)]
    for q in qs:  # the sample points must lie in the box (arb may round the radius up only)
        if not all(x.contains(arb(float(v))) for x, v in zip(X, q)):
            return StepCertificate(False, False, "a sample lies outside the box", np.inf)
    s_m = 0.5 * (s_a + s_b)
    ball_S = path.ball(s_a, s_b)
    ball_m = path.ball(s_m, s_m)
    yb = [arb(float(v)) for v in y]
    mapped = cell.has_joint_map(robot)
    sign, offset = cell.joint_map(robot)
    if mapped:
        to_theta = lambda balls: [arb(float(g)) * x + arb(float(o)) for g, x, o in zip(sign, balls, offset)]  # noqa: E731
    else:
        to_theta = lambda balls: balls  # noqa: E731
    Fy, fr_y = _error_and_jacobian(robot, to_theta(yb), ball_m.p, ball_m.R, False)
    G = _ds_error(fr_y, ball_S)
    _FX, frX = _error_and_jacobian(robot, to_theta(X), ball_S.p, ball_S.R, False)
    delta = [x - v for x, v in zip(X, yb)]
    # theta - theta(y) = sign * (q - y) exactly; the centred form is in theta, dG/dq scales its columns
    JX = _centred_jacobian(fr_y, frX, ball_S.R, [arb(float(g)) * d for g, d in zip(sign, delta)] if mapped else delta)
    if mapped:
        JX = [[JX[i][j] * arb(float(sign[j])) for j in range(6)] for i in range(6)]
    # a zero of F is an IK solution unless R(q) and R_E(s) differ by a half-turn: exclude it
    RX = arb_mat([[frX[6][i, j] for j in range(3)] for i in range(3)])
    tr = (ball_S.R.transpose() * RX).trace()
    if not tr > -1:
        return StepCertificate(False, False, "the rotation error could reach a half-turn on the box", np.inf)
    # C ~ (dF/dq)^-1; dF/dq equals the geometric Jacobian at a solution, and C needs no accuracy
    Jf = dh.jacobian(cell.to_dh(robot, y), robot.table) * sign if mapped else dh.jacobian(y, robot.table)
    try:
        Cf = np.linalg.inv(Jf)
    except np.linalg.LinAlgError:
        return StepCertificate(False, False, "singular Jacobian at the box centre", np.inf)
    if not np.all(np.isfinite(Cf)):
        return StepCertificate(False, False, "singular Jacobian at the box centre", np.inf)
    C = arb_mat(Cf.tolist())
    I = arb_mat([[arb(1.0 if i == j else 0.0) for j in range(6)] for i in range(6)])
    M = I - C * arb_mat(JX)
    t = arb(s_a).union(arb(s_b)) - arb(s_m)
    CF = C * arb_mat([[v] for v in Fy])
    CG = C * arb_mat([[v] for v in G])
    D = arb_mat([[x - arb(float(m))] for x, m in zip(X, y)])
    MD = M * D
    ratio = 0.0
    ok = True
    for i in range(6):
        Ki = yb[i] - CF[i, 0] - CG[i, 0] * t + MD[i, 0]
        if not X[i].contains_interior(Ki):
            ok = False
        dev = (Ki - yb[i]).abs_upper()
        ratio = max(ratio, float(dev) / float(X[i].rad()))
    if not ok:
        return StepCertificate(False, False, "Krawczyk test failed: K(X) is not inside X", ratio)
    return StepCertificate(True, True, "", ratio)


SUB_STEP = 0.006  # rad: joint motion per box; the interval Jacobian's overestimation allows about this much
POINT_RADIUS = 1e-7  # rad: the box proving that a float sample is this close to a true solution
MAX_BOXES = 256


def _contains(y_out, r_out, y_in, r_in) -> bool:
    """Box ``y_in +- r_in`` inside ``y_out +- r_out``, with slack for everything the arb balls of
    :func:`box_test` may add: their radii are rounded up to a 30-bit mantissa (relative
    ``2^-30 < 1e-8``; the midpoints are the floats themselves), and this float test rounds too
    (a few ulps of the coordinates)."""
    y_in, y_out = np.asarray(y_in, dtype=float), np.asarray(y_out, dtype=float)
    slack = 1e-8 * (r_in + r_out) + 8 * np.finfo(float).eps * (1.0 + np.abs(y_in) + np.abs(y_out))
    return bool(np.all(np.abs(y_in - y_out) + r_in + slack < r_out))


def certify_step(
    robot: Transpressor,
    path: ToolPath,
    s_a: float,
    s_b: float,
    q_a: np.ndarray,
    q_b: np.ndarray,
    sub_step: float = SUB_STEP,
    max_boxes: int = MAX_BOXES,
) -> StepCertificate:
    """Prove that ``q_a`` at ``s_a`` and ``q_b`` at ``s_b`` lie on one IKS branch, with no fold between.

    A chain of boxes: ``[s_a, s_b]`` is cut into pieces of at most ``sub_step`` joint motion
    (halved where a box fails, up to ``max_boxes``), interior branch points are found by
    Newton, and every piece passes :func:`box_test`. At every node (including both ends) a
    point test proves a true solution within :data:`POINT_RADIUS` of the node, and that small
    box lies in both neighbouring boxes, so consecutive boxes carry the same solution curve.
    ``q_a, q_b`` are lifted joint vectors (``q_b`` the lift reached along the branch), in the
    robot's joint values (a URDF joint map taken exactly, see :func:`box_test`); ``path`` is the
    flange path of an arm without tool and base (:func:`~.toolpath.reduce_to_flange`).
    """
    from ..ik.polish import newton_polish

    q_a = np.asarray(q_a, dtype=float)
    q_b = np.asarray(q_b, dtype=float)
    if not (0.0 <= s_a < s_b <= 1.0):
        raise ValueError(f"need 0 <= s_a < s_b <= 1, got {s_a}, {s_b}")
    fr = np.empty((7, 4, 4))

    def point_on_branch(q_guess, s):
        if cell.has_joint_map(robot):  # Newton on the DH angles; any float point will do, the boxes prove it
            th, res = newton_polish(np.ascontiguousarray(cell.to_dh(robot, q_guess)), path.poses(s)[0], robot.table, 30, fr)
            q = cell.from_dh_lifted(robot, th)
        else:
            q, res = newton_polish(np.ascontiguousarray(q_guess, dtype=float), path.poses(s)[0], robot.table, 30, fr)
        return q if res <= 1e-11 else None

    k = max(1, int(np.ceil(np.max(np.abs(q_b - q_a)) / sub_step)))
    nodes = [(s_a, q_a), (s_b, q_b)]
    if k > 1:
        inner = []
        for j in range(1, k):
            lam = j / k
            q = point_on_branch(q_a + lam * (q_b - q_a), s_a + lam * (s_b - s_a))
            if q is None:
                return StepCertificate(False, False, "Newton found no branch point inside the step", np.inf)
            inner.append((s_a + lam * (s_b - s_a), q))
        nodes = [nodes[0], *inner, nodes[1]]
    boxes = []  # (y, rad) per piece
    worst = 0.0
    i = 0
    while i < len(nodes) - 1:
        (sa, qa), (sb, qb) = nodes[i], nodes[i + 1]
        sm = 0.5 * (sa + sb)
        qm = point_on_branch(0.5 * (qa + qb), sm)
        pts = np.array([qa, qb] if qm is None else [qa, qm, qb])
        lo, hi = pts.min(axis=0), pts.max(axis=0)
        y = 0.5 * (lo + hi)
        half = 0.5 * (hi - lo)
        # a box thin in some joint fails: the other joints feed its Krawczyk image, so widen evenly too
        rad = 1.5 * half + 0.5 * half.max() + 4 * POINT_RADIUS
        cert = box_test(robot, path, sa, sb, y, rad, pts)
        if cert.certified:
            boxes.append((y, rad))
            worst = max(worst, cert.contraction)
            i += 1
            continue
        # halving a box roughly halves its excess contraction: give up on hopeless boxes at once
        hopeless = cert.contraction > 8 or np.max(np.abs(qb - qa)) < sub_step / 512
        if qm is None or len(nodes) >= max_boxes + 1 or hopeless:
            return StepCertificate(False, False, f"no box chain: {cert.reason}", cert.contraction)
        nodes.insert(i + 1, (sm, qm))
    rp = np.full(6, POINT_RADIUS)
    for j, (s, q) in enumerate(nodes):
        pc = box_test(robot, path, s, s, q, rp, [q])
        if not pc.certified:
            return StepCertificate(False, False, f"no true solution proven near the node at s = {s:.12g}", pc.contraction)
        near = [boxes[j - 1]] if j > 0 else []
        near += [boxes[j]] if j < len(boxes) else []
        if not all(_contains(yb, rb, q, rp) for yb, rb in near):
            return StepCertificate(False, False, "a node's solution box is not inside its neighbouring boxes", np.inf)
    return StepCertificate(True, True, f"{len(boxes)} box(es)", worst)
