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
