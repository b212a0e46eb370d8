"""Planning: follow a branch, change solution without a singularity where it ends at a fold."""

import numpy as np
import pytest

from motion_cases import Q_8_TO_4, ROBOT, move, wrapped
from transpressor.motion import LinearMove, plan, track
from transpressor.motion.baselines import branch_switches, nearest_tracker, sampled_graph
from transpressor.paths import certify_path
from transpressor.poses import pose_from_xyz_rpy
from transpressor.singularity import aspect_class


@pytest.fixture(scope="module")
def t84():
    return track(ROBOT, move(Q_8_TO_4), samples=21, certify=False)


def _feasible_fold_start(T):
    for i, b in enumerate(T.branches):
        if b.s_start == 0 and b.end == "fold":
            P = plan(ROBOT, T.path, start=b.q[0], tracking=T)
            if P.feasible:
                return i, P
    pytest.fail("no start branch that ends at a fold could be planned through")


def test_plan_reconfigures_through_a_fold(t84):
    i, P = _feasible_fold_start(t84)
    kinds = [seg.kind for seg in P.segments]
    assert kinds[0] == "follow" and "reconfigure" in kinds and kinds[-1] == "follow"
    assert P.segments[-1].s[-1] == 1.0
    path = t84.path
    for seg in P.segments:
        if seg.kind == "follow":  # the tool is on the path
            T = ROBOT.fk(seg.q)
            X = path.poses(seg.s)
            assert np.abs(T - X).max() < 1e-10
        else:  # same pose at both ends, another IKS of the same aspect, certified independently
            W = seg.q
            X = path.poses(seg.s[0])[0]
            assert np.abs(ROBOT.fk(W[0]) - X).max() < 1e-10 and np.abs(ROBOT.fk(W[-1]) - X).max() < 1e-10
            assert np.abs(wrapped(W[0] - W[-1])).max() > 1e-3
            c0, c1 = aspect_class(ROBOT, W[[0, -1]])
            assert (c0 == c1).all() and (c0 != 0).all()
            assert seg.certified and certify_path(ROBOT, W).certified
    for a, b in zip(P.segments[:-1], P.segments[1:]):  # one chain: each piece starts on the float the last one ended on
        assert np.array_equal(a.q[-1], b.q[0])
    traj = P.trajectory
    assert np.abs(np.diff(traj, axis=0)).max() < np.pi  # continuous lifts, no wrap jumps
    assert np.all(np.abs(traj) <= 2 * np.pi)  # inside the URDF's joint limits throughout
    assert np.isclose(P.cost, np.linalg.norm(np.diff(traj, axis=0), axis=1).sum())
    # the MoveIt-style tracker from the same start either stops or leaves its branch
    base = nearest_tracker(ROBOT, path, t84.branches[i].q[0], samples=100)
    assert not base.success or branch_switches(t84, base.s, base.q)


def test_plan_any_start_prefers_a_branch_that_goes_through(t84):
    P = plan(ROBOT, t84.path, tracking=t84)
    assert P.feasible and P.segments[-1].s[-1] == 1.0
    assert all(seg.kind == "follow" for seg in P.segments)  # 4 branches reach s = 1 without a change


def test_plan_infeasible_when_the_end_is_unreachable():
    q = Q_8_TO_4[0]
    T0 = ROBOT.fk(q)
    far = pose_from_xyz_rpy(T0[:3, 3] / np.linalg.norm(T0[:3, 3]) * (ROBOT.reach + 1.0))
    far[:3, :3] = T0[:3, :3]
    path = LinearMove(T0, far)
    P = plan(ROBOT, path, start=q, samples=11, certify=False)
    assert not P.feasible and "fold" in P.reason
    assert P.segments and P.segments[-1].s[-1] < 1.0


def test_plan_bad_start(t84):
    P = plan(ROBOT, t84.path, start=np.zeros(6), tracking=t84)
    assert not P.feasible and "not an IKS" in P.reason
    with pytest.raises(ValueError, match="start"):
        plan(ROBOT, t84.path, start="first", tracking=t84)
    with pytest.raises(ValueError, match="objective"):
        plan(ROBOT, t84.path, objective="time", tracking=t84)


def test_sampled_graph_reports_success(t84):
    g = sampled_graph(ROBOT, t84.path, t84.branches[0].q[0], samples=50)
    assert g.success and np.abs(ROBOT.fk(g.q) - t84.path.poses(g.s)).max() < 1e-10


def test_robot_methods(t84):
    P = ROBOT.plan(t84.path, tracking=t84)
    assert P.feasible
    T = ROBOT.track(move(Q_8_TO_4), samples=5, certify=False)
    assert len(T.branches) == len(t84.branches)
