"""Edges of the exact solver: buffers at their proven worst case (issue 25, "Equal link lengths
crash the exact solver"), flags on near-double and incomplete results."""

import numpy as np
import pytest
from oracle import match, multistart_solutions

from transpressor import Transpressor
from transpressor.ik.circle import N_SAMPLES, SAMPLE_TO_POLY
from transpressor.ik.exact import continuum_status
from transpressor.ik.roots import real_roots, real_roots_recursive, roots_capacity
from transpressor.poses import paper_pose

# Issue 25: design a2 = d4 at the paper's pose family p_Ez = 0.501 turned by 0.3 rad about z
# (the derivative recursion wrote 23 values into a buffer of 2 n + 2 = 22), and a5 >= 14 on
# the default arm (random poses fk(q) that hit the same overflow).
EQUAL_LENGTHS = (Transpressor(2, 2, 0.5), paper_pose(0.501, 0.3))
LONG_WRIST_Q = [
    (14.0, [-1.984215273223664, 2.425315131218672, 2.4940453263882354, 1.687414734904645, 2.4248789914657065, -1.241659654666012]),
    (14.0, [-2.6130293386986336, 0.6663830010558089, 1.0747204630877336, -1.1254551408282207, 2.610383642666955, -2.1706646115733585]),
]


def _tangency(robot, T):
    """The exact solver's polynomial and its noise (as exact.solve_pose_exact builds them)."""
    m = N_SAMPLES
    samples, mags = np.empty(m), np.empty(m)
    jmax, decided, _inf, _ratio = continuum_status(np.ascontiguousarray(T), robot.table, samples, mags)
    assert not decided
    shift = (jmax - m // 2 + np.arange(m)) % m
    return SAMPLE_TO_POLY @ samples[shift], np.abs(SAMPLE_TO_POLY) @ mags[shift]


def test_recursion_writes_more_than_2n_plus_2_values_at_equal_lengths():
    # The reproduction at the level of the root finder: the recursion's answer on this
    # polynomial has more than the 2 n + 2 = 22 values of the old buffer (each a root or a
    # critical point at rounding level), within the proven bound.
    c, noise = _tangency(*EQUAL_LENGTHS)
    out = np.empty(roots_capacity(len(c) - 1))
    nr = real_roots_recursive(c, out, noise)
    assert 2 * len(c) < nr <= roots_capacity(len(c) - 1)
    x = out[:nr]
    assert np.all(np.diff(x) > 0)
    v = np.abs(np.polynomial.polynomial.polyval(x, c))
    scale = np.polynomial.polynomial.polyval(np.abs(x), np.abs(c) + noise)
    assert np.all(v <= 1e-6 * scale)
    nf = real_roots(c, out, noise)
    assert nf >= 1


def test_a_too_small_roots_buffer_is_an_internal_error_not_a_memory_overwrite():
    c = np.polynomial.polynomial.polyfromroots([1.0, 2.0, 3.0])
    with pytest.raises(ValueError, match="internal"):
        real_roots(c, np.empty(2 * len(c) - 1), np.zeros_like(c))
    with pytest.raises(ValueError, match="internal"):
        real_roots_recursive(c, np.empty(6), np.zeros_like(c))


def _check_solutions(robot, T, res):
    assert res.count > 0 and not res.infinite
    assert res.residuals.max() <= 1e-12
    for q in res.q:
        assert np.abs(robot.fk(q) - T).max() <= 1e-9
    # Complete: the independent multi-start Newton oracle finds nothing the solver misses.
    oracle = multistart_solutions(robot, T, starts=1500, seed=3)
    assert np.all(match(oracle, res.q)), (oracle, res.q)


def test_equal_lengths_pose_of_the_issue_is_solved_single_and_batch():
    robot, T = EQUAL_LENGTHS
    res = robot.ik(T, method="exact")
    _check_solutions(robot, T, res)
    batch = robot.ik_batch(np.stack([T, T]), method="exact")
    assert list(batch.count) == [res.count, res.count]
    assert np.array_equal(batch[0].q, res.q)


@pytest.mark.parametrize("a5,q", LONG_WRIST_Q)
def test_long_wrist_poses_are_solved(a5, q):
    robot = Transpressor(a5=a5)
    T = robot.fk(np.array(q))
    res = robot.ik(T, method="exact")
    _check_solutions(robot, T, res)
    assert match(np.array([q]), res.q).all()
