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


def test_interval_jacobian_encloses_the_pointwise_jacobian():
    """The centred-form dF/dq over a box contains dF/dq at random points of the box and of S,
    computed by the plain cross-product formula (a separate code path) at each point."""
    from transpressor.motion import stepcert as sc

    path = move(Q_8_TO_4)
    rng = np.random.default_rng(3)
    y = Q_8_TO_4[0] + 0.01
    rad = np.full(6, 0.004)
    X = [arb(float(m), float(r)) for m, r in zip(y, rad)]
    yb = [arb(float(v)) for v in y]
    bS = path.ball(0.1, 0.15)
    _, fr_y = sc._error_and_jacobian(ROBOT, yb, bS.p, bS.R, False)
    _, fr_X = sc._error_and_jacobian(ROBOT, X, bS.p, bS.R, False)
    J = sc._centred_jacobian(fr_y, fr_X, bS.R, [x - v for x, v in zip(X, yb)])
    assert max(float(J[i][j].rad()) for i in range(6) for j in range(6)) < 0.1
    for _ in range(50):
        q = y + rng.uniform(-1, 1, 6) * rad
        s = rng.uniform(0.1, 0.15)
        b = path.ball(s, s)
        _, _, Jq = sc._error_and_jacobian(ROBOT, [arb(float(v)) for v in q], b.p, b.R, True)
        assert all(J[i][j].contains(Jq[i][j]) for i in range(6) for j in range(6))


def test_ds_error_is_the_s_derivative():
    """G = dF/ds against a central difference of a float F(q, s)."""
    from transpressor.motion import stepcert as sc

    path = move(Q_8_TO_4)
    q = Q_8_TO_4[0] + 0.01

    def F(s):
        T, X = ROBOT.fk(q), path.poses(s)[0]
        return np.r_[T[:3, 3] - X[:3, 3], 0.5 * sum(np.cross(X[:3, c], T[:3, c]) for c in range(3))]

    for s in (0.2, 0.6):
        b = path.ball(s, s)
        _, fr = sc._error_and_jacobian(ROBOT, [arb(float(v)) for v in q], b.p, b.R, False)
        G = np.array([float(g.mid()) for g in sc._ds_error(fr, b)])
        np.testing.assert_allclose(G, (F(s + 1e-6) - F(s - 1e-6)) / 2e-6, atol=1e-7)


def test_pointwise_jacobian_is_the_q_derivative():
    from transpressor.motion import stepcert as sc

    path = move(Q_8_TO_4)
    q, s = Q_8_TO_4[0] + 0.02, 0.3
    X = path.poses(s)[0]

    def F(qq):
        T = ROBOT.fk(qq)
        return np.r_[T[:3, 3] - X[:3, 3], 0.5 * sum(np.cross(X[:3, c], T[:3, c]) for c in range(3))]

    b = path.ball(s, s)
    _, _, J = sc._error_and_jacobian(ROBOT, [arb(float(v)) for v in q], b.p, b.R, True)
    Jm = np.array([[float(x.mid()) for x in row] for row in J])
    fd = np.column_stack([(F(q + 1e-6 * e) - F(q - 1e-6 * e)) / 2e-6 for e in np.eye(6)])
    np.testing.assert_allclose(Jm, fd, atol=1e-7)
