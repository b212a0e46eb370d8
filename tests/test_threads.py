"""Batch IK on numba's threads (transpressor.ik.threads): same bits as the serial drivers."""

import threading

import numba
import numpy as np
import pytest
from test_ik_batch import ROBOT, _mixed_poses

from transpressor.ik import ik_batch, solve_arrays
from transpressor.ik.exact import solve_batch_exact, solve_batch_exact_parallel
from transpressor.ik.sampling import solve_batch_sampling, solve_batch_sampling_parallel
from transpressor.ik.threads import PARALLEL_MIN, max_threads, resolve_threads
from transpressor.poses import as_pose_batch


@pytest.fixture(scope="module")
def valid():
    return as_pose_batch(_mixed_poses(n_generic=2400, seed=3))[0]


def _same(a, b):
    for x, y in zip(a, b):
        np.testing.assert_array_equal(x, y)


def test_parallel_drivers_are_bit_identical_to_the_serial_ones(valid):
    serial = solve_batch_exact(valid, ROBOT.table)
    assert serial[3].sum() >= 6 and (serial[2] == 0).sum() >= 100 and serial[2].max() >= 12  # every path
    numba.set_num_threads(max_threads())
    _same(solve_batch_exact_parallel(valid, ROBOT.table), serial)
    _same(solve_batch_sampling_parallel(valid[:400], ROBOT.table, 40), solve_batch_sampling(valid[:400], ROBOT.table, 40))


@pytest.mark.parametrize("method", ["auto", "exact", "sampling"])
def test_ik_batch_gives_the_same_bits_on_any_thread_count(valid, method):
    Ts = valid if method != "sampling" else valid[:400]
    one = ik_batch(ROBOT.table, Ts, method, chunk=1000, threads=1)
    for threads in (2, None):
        b = ik_batch(ROBOT.table, Ts, method, chunk=1000, threads=threads)
        _same((b.q, b.residuals, b.labels, b.offsets, b.infinite), (one.q, one.residuals, one.labels, one.offsets, one.infinite))
        assert b._names == one._names
    _same(solve_arrays(ROBOT.table, Ts, "exact", threads=1), solve_arrays(ROBOT.table, Ts, "exact", threads=2))


def test_concurrent_callers_each_get_their_own_results(valid):
    """Several Python threads (a server) launching parallel kernels at once."""
    parts = [valid[i * 500 : (i + 1) * 500] for i in range(4)]
    expected = [solve_batch_exact(p, ROBOT.table) for p in parts]
    got = [None] * 4

    def work(i):
        got[i] = solve_arrays(ROBOT.table, parts[i], "exact", threads=2)

    workers = [threading.Thread(target=work, args=(i,)) for i in range(4)]
    for w in workers:
        w.start()
    for w in workers:
        w.join()
    for (Q, R, cnt, inf), (q, r, c, i) in zip(expected, got):
        np.testing.assert_array_equal(c, cnt)
        np.testing.assert_array_equal(i, inf)
        np.testing.assert_array_equal(q, np.concatenate([Q[k, : cnt[k]] for k in range(len(cnt))]))


def test_thread_counts_are_validated_and_capped():
    assert resolve_threads(None) == max_threads() and resolve_threads(1) == 1
    assert resolve_threads(10_000) == max_threads()
    for bad in (0, -1, 1.5, True, "2"):
        with pytest.raises(ValueError, match="threads"):
            resolve_threads(bad)
    with pytest.raises(ValueError, match="threads"):
        ik_batch(ROBOT.table, ROBOT.fk(np.zeros(6))[None], threads=0)
    assert PARALLEL_MIN >= 1


def test_robot_and_streaming_entry_points_take_threads(valid):
    from transpressor import Transpressor

    robot = Transpressor(a2=ROBOT.a2, d4=ROBOT.d4, a5=ROBOT.a5, d1=ROBOT.d1)
    Ts = valid[:300]
    one = robot.ik_batch(Ts, threads=1)
    two = robot.ik_batch(Ts, threads=2)
    np.testing.assert_array_equal(one.q, two.q)
    streamed = list(robot.ik_iter(Ts, chunk=100, threads=2))
    np.testing.assert_array_equal(np.concatenate([b.q for b in streamed]), one.q)
    with pytest.raises(ValueError, match="threads"):
        robot.ik_iter(Ts, threads=-2)
