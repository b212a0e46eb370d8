"""Step certificates cannot be fooled: across a fold or swapping two close branches is never certified."""

import numpy as np
import pytest
from flint import arb

from motion_cases import Q_8_TO_4, ROBOT, move, wrapped
from transpressor.ik.polish import newton_polish
from transpressor.motion import track
from transpressor.motion.stepcert import box_test, certify_step


@pytest.fixture(scope="module")
def t84():
    return track(ROBOT, move(Q_8_TO_4), samples=21, certify=False)


def _merging_pair(T):
    f = T.folds[0]
    i, j = f.branches
    return f, T.branches[i], T.branches[j]


def test_true_steps_are_certified_and_swaps_are_not(t84):
    f, bi, bj = _merging_pair(t84)
    assert np.array_equal(bi.s, bj.s)
    # steps approaching the fold, where the two merging branches come within 0.2 .. 0.006 rad
    for k in range(len(bi.s) - 12, len(bi.s) - 5):
        gap = np.abs(bi.q[k + 1] - bj.q[k + 1]).max()
        assert gap < 0.2
        good = certify_step(ROBOT, t84.path, bi.s[k], bi.s[k + 1], bi.q[k], bi.q[k + 1])
        swap = certify_step(ROBOT, t84.path, bi.s[k], bi.s[k + 1], bi.q[k], bj.q[k + 1])
        assert not swap.certified
        if gap > 0.01:
            assert good.certified, (k, good.reason)


def test_step_across_a_fold_is_never_certified(t84):
    f, bi, bj = _merging_pair(t84)
    after = [s for s in t84.s if s > f.bracket[1]][:6]
    for b in (bi, bj):
        for k in (len(b.s) - 1, len(b.s) - 4, len(b.s) - 8):
            for s_b in after[::2]:
                # the IKS at s_b nearest to this branch: what a nearest-neighbour tracker would take
                E = ROBOT.ik(t84.path.poses(s_b)[0], method="exact").q
                d = np.abs(wrapped(E - b.q[k])).max(axis=1)
                q_b = b.q[k] + wrapped(E[np.argmin(d)] - b.q[k])
                c = certify_step(ROBOT, t84.path, b.s[k], s_b, b.q[k], q_b)
                assert not c.certified


def test_certified_step_is_one_branch_by_dense_continuation(t84):
    """Independent check: continuation in 200 tiny Newton steps from q_a ends at q_b."""
    b = t84.branches[0]
    fr = np.empty((7, 4, 4))
    for k in (0, 5, 10):
        c = certify_step(ROBOT, t84.path, b.s[k], b.s[k + 1], b.q[k], b.q[k + 1])
        assert c.certified
        q = b.q[k].copy()
        for s in np.linspace(b.s[k], b.s[k + 1], 201)[1:]:
            q, res = newton_polish(q, t84.path.poses(s)[0], ROBOT.table, 20, fr)
            assert res < 1e-11
        assert np.abs(q - b.q[k + 1]).max() < 1e-8


def test_box_with_two_solutions_fails():
    """A box holding two IKS of one pose cannot pass (uniqueness), however it is centred."""
    path = move(Q_8_TO_4)
    f_s = 0.9076077  # just before the 8 -> 4 fold: the merging pair is close
    E = ROBOT.ik(path.poses(f_s)[0], method="exact").q
    d = np.abs(wrapped(E[:, None] - E[None])).max(axis=2) + np.eye(len(E)) * 9
    i, j = np.unravel_index(np.argmin(d), d.shape)
    qj = E[i] + wrapped(E[j] - E[i])
    y = 0.5 * (E[i] + qj)
    for grow in (1.0, 1.5, 3.0):
        rad = 0.5 * np.abs(qj - E[i]) * grow + 1e-6
        assert not box_test(ROBOT, path, f_s, f_s, y, rad, [E[i], qj]).certified


def test_point_box_proves_a_solution():
    q = Q_8_TO_4[0]
    path = move(Q_8_TO_4)
    assert box_test(ROBOT, path, 0.0, 0.0, q, np.full(6, 1e-7), [q]).certified
    assert not box_test(ROBOT, path, 0.0, 0.0, q + 1e-5, np.full(6, 1e-7), [q + 1e-5]).certified
