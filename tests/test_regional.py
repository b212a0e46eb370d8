import numpy as np
from conftest import random_designs

from transpressor import Transpressor
from transpressor.ik.regional import BRANCHES, solve_regional


def _p5(robot, t123):
    q = np.zeros((len(t123), 6))
    q[:, :3] = t123
    return robot.frames(q)[:, 4, :3, 3]


def test_four_branches_reach_p5_and_contain_the_original():
    for r in [Transpressor(), *random_designs(10, 41)]:
        t = np.random.default_rng(1).uniform(-np.pi, np.pi, (300, 3))
        p5 = _p5(r, t)
        theta, ok, axis = solve_regional(p5, r.a2, r.d4, r.d1)
        assert ok.all() and not axis.any()
        for b in range(4):
            np.testing.assert_allclose(_p5(r, theta[:, b]), p5, atol=1e-12)
        d = np.abs(np.mod(theta - t[:, None, :] + np.pi, 2 * np.pi) - np.pi).max(axis=2)
        assert (d.min(axis=1) < 1e-9).all()
        # Four distinct solutions (away from the elbow singularity).
        pair = np.abs(np.mod(theta[:, :, None] - theta[:, None, :] + np.pi, 2 * np.pi) - np.pi).max(axis=3)
        assert (pair + np.eye(4) * 9 > 1e-6).all()


def test_shoulder_flip_pairs():
    r = Transpressor()
    t = np.random.default_rng(2).uniform(-np.pi, np.pi, (100, 3))
    theta, ok, _ = solve_regional(_p5(r, t), r.a2, r.d4)
    # The flip of branch (s=+1, e) is branch (s=-1, -e).
    for i, j in [(0, 3), (1, 2)]:
        assert BRANCHES[i][0] == 1 and BRANCHES[j] == (-1, -BRANCHES[i][1])
        flip = theta[:, i] + [np.pi, 0, 0]
        flip[:, 1:] = np.pi - theta[:, i, 1:]
        d = np.abs(np.mod(flip - theta[:, j] + np.pi, 2 * np.pi) - np.pi)
        assert d.max() < 1e-9


def test_unreachable_p5_gives_no_solution():
    r = Transpressor(a2=3, d4=2)
    far = np.array([[6.0, 0, 0], [0, 0, 5.01], [0.5, 0.0, 0.0]])  # beyond a2 + d4, and inside |a2 - d4|
    theta, ok, _ = solve_regional(far, r.a2, r.d4)
    assert not ok.any() and np.isnan(theta).all()


def test_p5_on_the_axis_is_flagged_as_a_free_theta1_family():
    r = Transpressor()
    theta, ok, axis = solve_regional([[0.0, 0.0, 3.0]], r.a2, r.d4)
    assert axis[0] and ok[0].all()
    # Any theta1 with the same (theta2, theta3) reaches p5.
    for t1 in np.linspace(-3, 3, 7):
        t = theta[0, 0].copy()
        t[0] = t1
        np.testing.assert_allclose(_p5(r, t[None])[0], [0, 0, 3.0], atol=1e-12)


def test_bad_input():
    import pytest

    with pytest.raises(ValueError):
        solve_regional(np.zeros((2, 2)), 3, 2)
    with pytest.raises(ValueError):
        solve_regional([np.nan, 0, 0], 3, 2)
