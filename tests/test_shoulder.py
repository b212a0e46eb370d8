"""Equal link lengths a2 = d4 near the elbow singularity c3 = 0: there p5 is at the shoulder
point, and the circle S of a pose made from such a q passes next to it (exact.solve_near_shoulder)."""

import numpy as np
import pytest
from oracle import match, multistart_solutions

from transpressor import Transpressor


def _wrapped_dist(rows, q):
    if len(rows) == 0:
        return np.inf
    return np.abs((rows - q + np.pi) % (2 * np.pi) - np.pi).max(axis=1).min()


def test_pose_of_the_issue_has_all_16_solutions_including_its_own():
    robot = Transpressor(1.0, 1.0, 0.5)
    q = np.random.default_rng(7).uniform(-np.pi, np.pi, (40000, 6))[12927]
    T = robot.fk(q)
    res = robot.ik(T)
    assert not res.infinite
    assert res.residuals.max() <= 1e-12
    assert _wrapped_dist(res.q, q) < 1e-8  # was 0.25 rad from every row
    # Independent checks: the paper's sampling method, densely, and the multi-start Newton oracle.
    sampled = robot.ik(T, method="sampling", n=4000)
    assert sampled.count == 16
    assert np.all(match(sampled.q, res.q))
    oracle = multistart_solutions(robot, T, starts=3000, seed=5)
    assert np.all(match(oracle, res.q)), (oracle, res.q)
    assert res.count == 16 and np.all(res.multiplicity == 1)
    # 16 = 4 in each aspect (Theorem 3), so the result is not flagged as near a fold.
    assert not res.near_singular


DESIGNS = [(1.0, 1.0, 0.5, 0.0), (0.54, 0.54, 0.15, 0.245), (2.0, 2.0, 0.5, 0.0), (1.0, 1.0, 1.5, 0.3)]
# Nearly equal lengths: c3 = 0 is the fold |p5| = |a2 - d4| of the 3R chain, a small sphere about
# the shoulder that S grazes there (the sweep's border steps and its sample at phi*).
NEAR_EQUAL = [(1.0, 0.99, 0.5, 0.0), (1.0, 0.97, 0.5, 0.0)]


@pytest.mark.parametrize("design", DESIGNS + NEAR_EQUAL)
def test_fuzz_near_c3_zero_on_equal_lengths_finds_every_pose_own_q(design):
    # theta3 = +-pi/2 + eps, |eps| log-uniform in 1e-7 .. 1e-1: S passes between ~1e-7 and ~0.1
    # from the shoulder. Before the sweep (exact.solve_near_shoulder) this failed on every design.
    robot = Transpressor(*design)
    rng = np.random.default_rng(11 + (DESIGNS + NEAR_EQUAL).index(design))
    n = 500
    q = rng.uniform(-np.pi, np.pi, (n, 6))
    eps = 10 ** rng.uniform(-7, -1, n) * rng.choice([-1, 1], n)
    q[:, 2] = rng.choice([-1, 1], n) * np.pi / 2 + eps
    q = (q + np.pi) % (2 * np.pi) - np.pi
    T = robot.fk(q)
    batch = robot.ik_batch(T)
    missing = []
    for i in range(n):
        rows = batch.q[batch.offsets[i] : batch.offsets[i + 1]]
        d = _wrapped_dist(rows, q[i])
        # The rows are solutions to 1e-12 and det J ~ a2 c3 B ~ eps: a row is q[i] to ~1e-12 / eps.
        if d > 1e-4:
            missing.append((i, eps[i], d))
    assert missing == []
