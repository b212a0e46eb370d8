"""Tool paths shared by the motion tests: generic moves across count borders and the z1 axis."""

import numpy as np

from transpressor import Transpressor
from transpressor.motion import LinearMove
from transpressor.poses import paper_pose

ROBOT = Transpressor()
# FK of two joint vectors 0.15 rad apart (seeded draws, rounded): 8 IKS -> 4 IKS near s = 0.91
Q_8_TO_4 = (np.array([-1.4197, -3.097, 0.9156, 1.3817, 2.1084, -1.3705]),
            np.array([-1.4897, -3.0617, 1.0295, 1.1344, 2.1466, -1.1868]))
# 8 IKS -> 12 IKS near s = 0.12
Q_8_TO_12 = (np.array([-1.6845, 2.144, -0.6907, 2.9826, 0.787, 1.2166]),
             np.array([-1.72, 2.0496, -0.656, 3.0876, 0.8866, 1.5124]))


def move(qs) -> LinearMove:
    return LinearMove(ROBOT.fk(qs[0]), ROBOT.fk(qs[1]))


def zaxis_move(z0: float = 4.3, z1: float = 4.7) -> LinearMove:
    """Along the z1 axis with the orientation of Eq. (endeffectorpose): 16 IKS -> 8 at p_Ez = a2 + d4 - a5 = 4.5."""
    return LinearMove(paper_pose(z0), paper_pose(z1))


def count(robot, path, s: float) -> int:
    return robot.ik(path.poses(s)[0], method="exact").count


def bisect_count(robot, path, lo: float, hi: float, tol: float = 1e-10) -> float:
    """Independent bisection on the exact IK count between two parameters of different counts."""
    c_lo = count(robot, path, lo)
    assert count(robot, path, hi) != c_lo
    while hi - lo > tol:
        mid = 0.5 * (lo + hi)
        if count(robot, path, mid) == c_lo:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def wrapped(q):
    return np.mod(np.asarray(q) + np.pi, 2 * np.pi) - np.pi
