"""Tracking and planning in world/TCP terms for a robot with a tool and a base (issue 15)."""

import numpy as np
import pytest

from motion_cases import Q_8_TO_4, bisect_count
from transpressor import Transpressor
from transpressor.motion import LinearMove, track
from transpressor.motion.toolpath import FlangePath
from transpressor.poses import pose_from_xyz_rpy

CELL = Transpressor(tool=pose_from_xyz_rpy([0.03, -0.02, 0.15], [0.2, -0.1, 0.3]), base=pose_from_xyz_rpy([0.8, -0.4, 0.3], [0.05, 0.1, 1.2]))


@pytest.fixture(scope="module")
def cell_path():
    # the same joint motion as the bare 8 -> 4 case, seen at the cell's TCP in the world
    return LinearMove(CELL.fk(Q_8_TO_4[0]), CELL.fk(Q_8_TO_4[1]))


def test_flange_path_is_the_ik_reduction_and_its_twist_and_ball_are_consistent(cell_path):
    from transpressor import cell

    fp = FlangePath(cell_path, cell.inverse(CELL.base), cell.inverse(CELL.tool))
    s = np.linspace(0, 1, 7)
    np.testing.assert_allclose(fp.poses(s), cell.to_flange(CELL, cell_path.poses(s)), atol=1e-14)
    h = 1e-6  # twist vs central differences of the flange poses
    for si in (0.2, 0.6):
        P0, P1 = fp.poses(si - h)[0], fp.poses(si + h)[0]
        dp = (P1[:3, 3] - P0[:3, 3]) / (2 * h)
        W = (P1[:3, :3] - P0[:3, :3]) / (2 * h) @ fp.poses(si)[0][:3, :3].T
        w = np.array([W[2, 1], W[0, 2], W[1, 0]])
        np.testing.assert_allclose(fp.twists(si)[0], np.concatenate([dp, w]), atol=1e-6)
    b = fp.ball(0.3, 0.35)  # the enclosure contains the flange poses and twists inside the interval
    for si in np.linspace(0.3, 0.35, 5):
        T, tw = fp.poses(si)[0], fp.twists(si)[0]
        assert all(b.p[i].contains(float(T[i, 3])) for i in range(3))
        assert all(b.R[i, j].contains(float(T[i, j])) for i in range(3) for j in range(3))
        assert all(b.dp[i].contains(float(tw[i])) and b.w[i].contains(float(tw[3 + i])) for i in range(3))


def test_cell_tracking_reproduces_the_world_tcp_path_and_finds_the_fold(cell_path):
    tr = track(CELL, cell_path, samples=41, certify=False)
    for br in tr.branches:
        np.testing.assert_allclose(CELL.fk(br.q), cell_path.poses(br.s), atol=1e-10)
    counts = {CELL.ik(cell_path.poses(s)[0], method="exact").count for s in (0.0, 1.0)}
    assert counts == {8, 4}
    assert len(tr.folds) == 2
    s_fold = bisect_count(CELL, cell_path, 0.5, 1.0)
    for f in tr.folds:
        assert abs(f.s - s_fold) < 1e-7

