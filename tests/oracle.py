"""Independent all-solutions oracle: batched multi-start Newton on a product-of-exponentials FK.

It shares no code with the solver: the screw axes and home pose come from Pinocchio's
placements at q = 0, the FK is a product of matrix exponentials (Rodrigues), and the
Newton step uses the space Jacobian moved to the tool point.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin


def screw_model(robot):
    m = robot.model()
    data = m.model.createData()
    pin.forwardKinematics(m.model, data, np.zeros(6))
    pin.updateFramePlacements(m.model, data)
    # Axis directions from Pinocchio's joint Jacobian (its angular rows), not an assumed local z:
    # a URDF joint may turn about any axis of its frame.
    w = pin.computeJointJacobians(m.model, data, np.zeros(6))[3:].T.copy()
    p = np.array([data.oMi[i].translation for i in range(1, 7)])
    M = data.oMf[m.tool_frame].homogeneous.copy()
    return w, p, M


def _rodrigues(w, theta):
    """(N, 3, 3) rotations about unit axis w by angles theta (N,)."""
    K = np.array([[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]])
    s, c = np.sin(theta)[:, None, None], np.cos(theta)[:, None, None]
    return np.eye(3) + s * K + (1 - c) * (K @ K)


def poe_fk_and_jacobian(screws, q):
    w, p, M = screws
    n = len(q)
    R = np.broadcast_to(np.eye(3), (n, 3, 3)).copy()
    t = np.zeros((n, 3))
    axes = np.zeros((n, 6, 3))
    points = np.zeros((n, 6, 3))
    for i in range(6):
        axes[:, i] = R @ w[i]
        points[:, i] = np.einsum("nij,j->ni", R, p[i]) + t
        Ri = _rodrigues(w[i], q[:, i])
        ti = p[i] - Ri @ p[i]  # rotation about the line through p[i]
        t = np.einsum("nij,nj->ni", R, ti) + t
        R = R @ Ri
    RE = R @ M[:3, :3]
    pE = np.einsum("nij,j->ni", R, M[:3, 3]) + t
    J = np.zeros((n, 6, 6))
    J[:, :3] = np.swapaxes(np.cross(axes, pE[:, None, :] - points), 1, 2)
    J[:, 3:] = np.swapaxes(axes, 1, 2)
    return RE, pE, J


def _newton_step(screws, q, T, damp):
    RE, pE, J = poe_fk_and_jacobian(screws, q)
    e = np.zeros((len(q), 6))
    e[:, :3] = T[:3, 3] - pE
    e[:, 3:] = 0.5 * np.cross(np.swapaxes(RE, 1, 2), T[:3, :3].T).sum(axis=1)
    A = np.swapaxes(J, 1, 2) @ J + damp * np.eye(6)
    return np.linalg.solve(A, np.einsum("nji,nj->ni", J, e)[..., None])[..., 0]


def _residual(screws, q, T):
    RE, pE, _ = poe_fk_and_jacobian(screws, q)
    return np.linalg.norm(pE - T[:3, 3], axis=1) + np.linalg.norm(RE - T[:3, :3], axis=(1, 2))


def multistart_solutions(robot, T, starts=2000, iters=60, seed=0, tol=1e-10):
    """Distinct solutions of pose T found from ``starts`` uniform random starts."""
    screws = screw_model(robot)
    rng = np.random.default_rng(seed)
    q = rng.uniform(-np.pi, np.pi, (starts, 6))
    lam = 1e-3
    for it in range(iters):
        dq = _newton_step(screws, q, T, lam if it < iters - 10 else 1e-12)
        step = np.linalg.norm(dq, axis=1, keepdims=True)
        q = q + dq * np.minimum(1.0, 0.5 / np.maximum(step, 1e-300))
    # Near a singularity (a pose close to a count border) Newton converges slowly and the
    # end points of one solution scatter by ~tol / sigma_min, far more than the 1e-6 used to
    # tell solutions apart: polish the near-converged ones undamped before de-duplicating.
    res = _residual(screws, q, T)
    q = q[res < 1e-6]
    for _ in range(10):
        q = q + _newton_step(screws, q, T, 1e-14)
    good = q[_residual(screws, q, T) < tol]
    return unique_wrapped(good)


def unique_wrapped(Q, tol=1e-6):
    """Rows of ``Q`` wrapped to (-pi, pi], each kept unless within ``tol`` (every joint) of an earlier kept one."""
    Q = np.mod(np.asarray(Q, float).reshape(-1, 6) + np.pi, 2 * np.pi) - np.pi
    kept: list[np.ndarray] = []
    for q in Q:
        if not any(np.max(np.abs(np.mod(q - k + np.pi, 2 * np.pi) - np.pi)) < tol for k in kept):
            kept.append(q)
    return np.array(kept).reshape(-1, 6)


def match(a, b, tol=1e-6):
    """For each row of a: is there a row of b within tol (wrapped, every joint)?"""
    if len(a) == 0:
        return np.zeros(0, bool)
    if len(b) == 0:
        return np.zeros(len(a), bool)
    d = np.abs(np.mod(a[:, None, :] - b[None, :, :] + np.pi, 2 * np.pi) - np.pi).max(axis=2)
    return d.min(axis=1) < tol
