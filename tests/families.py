"""Pose generators for the paper's families (shared by the IK tests)."""

import numpy as np
from scipy.spatial.transform import Rotation

from transpressor.poses import paper_pose


def vertical_poses(n: int, seed: int, reach: float = 5.5) -> np.ndarray:
    """``z_E`` parallel (even rows) or antiparallel (odd rows) to ``z1``, random position and yaw."""
    rng = np.random.default_rng(seed)
    out = np.zeros((n, 4, 4))
    for k in range(n):
        R = Rotation.from_euler("z", rng.uniform(-np.pi, np.pi)).as_matrix()
        if k % 2:
            R = R @ np.diag([1.0, -1.0, -1.0])
        rho, ang = rng.uniform(0, 0.8 * reach), rng.uniform(-np.pi, np.pi)
        out[k, :3, :3] = R
        out[k, :3, 3] = [rho * np.cos(ang), rho * np.sin(ang), rng.uniform(-0.6, 0.6) * reach]
        out[k, 3, 3] = 1.0
    return out


def zaxis_poses(n: int, seed: int, reach: float = 5.5, d1: float = 0.0) -> np.ndarray:
    """Paper Eq. (endeffectorpose) at random ``p_Ez``, rotated about ``z1`` by a random angle."""
    rng = np.random.default_rng(seed)
    out = np.array([paper_pose(rng.uniform(-0.2, 0.9) * reach, rng.uniform(-np.pi, np.pi)) for _ in range(n)])
    out[:, 2, 3] += d1
    return out


def singular_q(n: int, seed: int, robot, kind: str = "mixed") -> np.ndarray:
    """Random joint vectors on ``det J = 0``: ``c3 = 0`` (``theta3 = +-pi/2``) or ``B = 0``
    (``theta2`` solved from ``B = X c2 + Y s2 = 0``, :func:`transpressor.determinant.bracket`)."""
    rng = np.random.default_rng(seed)
    q = rng.uniform(-np.pi, np.pi, (n, 6))
    a2, d4, a5 = robot.a2, robot.d4, robot.a5
    for k in range(n):
        if kind == "c3" or (kind == "mixed" and k % 2 == 0):
            q[k, 2] = np.pi / 2 if rng.random() < 0.5 else -np.pi / 2
        else:
            s3, c3, c4, s5 = np.sin(q[k, 2]), np.cos(q[k, 2]), np.cos(q[k, 3]), np.sin(q[k, 4])
            X = (s3 * d4 * d4 - a2 * d4) * s5 + a5 * (a2 * c4 * c4 + d4 * s3 - a2)
            Y = d4 * c3 * (s5 * d4 + a5)
            q[k, 1] = np.arctan2(-X, Y) + (np.pi if rng.random() < 0.5 else 0.0)
    return (q + np.pi) % (2 * np.pi) - np.pi


def perturbed(T: np.ndarray, eps: np.ndarray, seed: int) -> np.ndarray:
    """Poses ``T[k]`` moved by ``eps[k]`` (length units and radians) along a random unit twist."""
    rng = np.random.default_rng(seed)
    out = np.array(T, dtype=float, copy=True)
    for k in range(len(out)):
        w = rng.normal(size=3)
        v = rng.normal(size=3)
        nrm = np.sqrt(w @ w + v @ v)
        w, v = w / nrm * eps[k], v / nrm * eps[k]
        out[k, :3, :3] = Rotation.from_rotvec(w).as_matrix() @ out[k, :3, :3]
        out[k, :3, 3] += v
    return out


def near_fold_poses(n: int, seed: int, robot, lo: float = 1e-13, hi: float = 1e-6) -> np.ndarray:
    """FK of joint vectors on ``det J = 0`` (:func:`singular_q`), moved off by ``10^U(log lo, log hi)``."""
    rng = np.random.default_rng(seed)
    T = robot.fk(singular_q(n, seed, robot))
    return perturbed(T, 10.0 ** rng.uniform(np.log10(lo), np.log10(hi), n), seed + 1)
