"""Chunked batch IK (transpressor.ik.batch), the compact IKBatch, and the streaming path."""

from collections.abc import Sequence

import numpy as np
import pytest
from conftest import random_q
from families import vertical_poses, zaxis_poses
from scipy.spatial.transform import Rotation

from transpressor import Transpressor
from transpressor.ik import CHUNK, IKBatch, IKResult, ik_batch, solve_arrays
from transpressor.ik import batch as batch_module
from transpressor.ik.analytic import FAMILY_TOL, family_codes, solve_analytic_pose
from transpressor.ik.exact import solve_batch_exact
from transpressor.ik.labels import configuration_labels
from transpressor.ik.sampling import solve_batch_sampling
from transpressor.poses import as_pose_batch

ROBOT = Transpressor(a2=2.5, d4=1.2, a5=0.4, d1=0.3)


def _mixed_poses(n_generic=2400, seed=0):
    """Generic (FK of random joints), vertical z_E, z1-axis, continuum and unreachable poses, shuffled."""
    r = ROBOT
    rng = np.random.default_rng(seed)
    reach = r.reach
    generic = r.fk(random_q(n_generic, seed))
    vertical = vertical_poses(200, seed + 1, reach)
    vertical[:, 2, 3] += r.d1
    zaxis = zaxis_poses(200, seed + 2, reach, r.d1)
    continuum = np.tile(np.eye(4), (6, 1, 1))  # p_E on z1 with z_E = +-z1: a circle of solutions
    continuum[:, 2, 3] = r.d1 + np.array([-0.6, -0.5, -0.45, 0.45, 0.5, 0.6]) * reach  # reachable heights
    continuum[1::2, :3, :3] = np.diag([1.0, -1.0, -1.0])
    far = np.tile(np.eye(4), (100, 1, 1))
    far[:, :3, :3] = Rotation.random(100, random_state=seed).as_matrix()
    dirs = rng.normal(size=(100, 3))
    far[:, :3, 3] = dirs / np.linalg.norm(dirs, axis=1, keepdims=True) * rng.uniform(1.01, 2.0, (100, 1)) * reach
    far[:, 2, 3] += r.d1
    Ts = np.concatenate([generic, vertical, zaxis, continuum, far])
    return Ts[rng.permutation(len(Ts))]


@pytest.fixture(scope="module")
def mixed():
    Ts = _mixed_poses()
    return Ts, as_pose_batch(Ts)[0]


def _compact_reference(Q, R, cnt):
    """The kernel's 32-row buffers, pose by pose, as the batch should store them."""
    return np.concatenate([Q[i, : cnt[i]] for i in range(len(cnt))]), np.concatenate([R[i, : cnt[i]] for i in range(len(cnt))])


@pytest.mark.parametrize("chunk", [CHUNK, 97], ids=["default chunk", "chunk 97"])
def test_exact_batch_is_bit_identical_to_one_kernel_call(mixed, chunk):
    Ts, valid = mixed
    Q, R, cnt, inf = solve_batch_exact(valid, ROBOT.table)
    q_ref, r_ref = _compact_reference(Q, R, cnt)
    b = ik_batch(ROBOT.table, Ts, "exact", chunk=chunk)
    assert inf.sum() >= 6 and (cnt == 0).sum() >= 100 and cnt.max() >= 12  # the mix reaches every path
    np.testing.assert_array_equal(b.count, cnt)
    np.testing.assert_array_equal(b.infinite, inf)
    np.testing.assert_array_equal(b.q, q_ref)
    np.testing.assert_array_equal(b.residuals, r_ref)
    np.testing.assert_array_equal(b.labels, configuration_labels(q_ref, ROBOT.table))
    np.testing.assert_array_equal(b.poses, valid)
    q, r, c, i = solve_arrays(ROBOT.table, valid, "exact", chunk=chunk)
    np.testing.assert_array_equal(q, q_ref)
    np.testing.assert_array_equal(r, r_ref)
    np.testing.assert_array_equal(c, cnt)
    np.testing.assert_array_equal(i, inf)


def test_auto_batch_uses_closed_forms_on_family_poses_and_the_kernel_elsewhere(mixed):
    Ts, valid = mixed
    fam = family_codes(valid)
    assert (fam == 1).sum() >= 200 and (fam == 2).sum() >= 200  # vertical (and continuum) poses, z1-axis poses
    b = ik_batch(ROBOT.table, Ts, "auto", chunk=300)  # every chunk mixes family and generic poses
    rest = np.flatnonzero(fam == 0)
    Q, R, cnt, inf = solve_batch_exact(valid[rest], ROBOT.table)
    q_ref, r_ref = _compact_reference(Q, R, cnt)
    generic_rows = np.isin(b.pose_index, rest)
    np.testing.assert_array_equal(b.count[rest], cnt)
    np.testing.assert_array_equal(b.infinite[rest], inf)
    np.testing.assert_array_equal(b.q[generic_rows], q_ref)
    np.testing.assert_array_equal(b.residuals[generic_rows], r_ref)
    for i in np.flatnonzero(fam):
        qa, ra, names, infinite = solve_analytic_pose(ROBOT.table, valid[i])
        res = b[int(i)]
        assert res.method == "analytic" and res.config_names == tuple(names) and res.infinite == infinite
        np.testing.assert_array_equal(res.q, qa)
        np.testing.assert_array_equal(res.residuals, ra)
    assert all(b[int(i)].method == "exact" and b[int(i)].config_names is None for i in rest[:50])
    np.testing.assert_array_equal(b.labels, configuration_labels(b.q, ROBOT.table))


def test_sampling_batch_is_bit_identical_to_one_kernel_call(mixed):
    Ts, valid = mixed
    Q, R, cnt, inf = solve_batch_sampling(valid[:300], ROBOT.table, 50)
    q_ref, r_ref = _compact_reference(Q, R, cnt)
    b = ik_batch(ROBOT.table, Ts[:300], "sampling", n=50, chunk=64)  # validated (projected) once, as the reference
    assert b.method == "sampling"
    np.testing.assert_array_equal(b.infinite, inf)  # sampling flags continua too (ik/continua.py)
    np.testing.assert_array_equal(b.count, cnt)
    np.testing.assert_array_equal(b.q, q_ref)
    np.testing.assert_array_equal(b.residuals, r_ref)


def test_kernel_scratch_is_bounded_by_the_chunk(monkeypatch):
    sizes = []

    def spy(kernel):
        def run(Ts, *args):
            sizes.append(len(Ts))
            return kernel(Ts, *args)

        return run

    for name in ("solve_compact", "solve_batch_parallel", "solve_batch_exact", "solve_batch_exact_parallel"):
        monkeypatch.setattr(batch_module, name, spy(getattr(batch_module, name)))
    Ts = ROBOT.fk(random_q(333, 5))
    ik_batch(ROBOT.table, Ts, "exact", chunk=50)
    assert sizes == [50] * 6 + [33]
    sizes.clear()
    ik_batch(ROBOT.table, Ts, "auto", chunk=100)
    assert sizes == [100] * 3 + [33]
    sizes.clear()
    solve_arrays(ROBOT.table, Ts, "exact", chunk=128)
    assert sizes == [128, 128, 77]


def _same_result(a: IKResult, b: IKResult):
    np.testing.assert_array_equal(a.q, b.q)
    np.testing.assert_array_equal(a.residuals, b.residuals)
    np.testing.assert_array_equal(a.labels, b.labels)
    np.testing.assert_array_equal(a.pose, b.pose)
    assert (a.infinite, a.method, a.config_names) == (b.infinite, b.method, b.config_names)


def test_ikbatch_is_a_sequence_of_lazily_built_results(mixed):
    Ts, valid = mixed
    b = ik_batch(ROBOT.table, Ts[:400], chunk=128)
    results = list(b)
    assert isinstance(b, Sequence) and len(b) == len(results) == 400
    assert all(isinstance(r, IKResult) for r in results)
    for i, res in enumerate(results):  # each result is its pose's block of the arrays
        np.testing.assert_array_equal(res.q, b.q[b.pose_index == i])
        np.testing.assert_array_equal(res.pose, valid[i])
        assert res.count == b.count[i] == b.offsets[i + 1] - b.offsets[i]
    _same_result(b[-1], results[-1])
    _same_result(b[-400], results[0])
    _same_result(b[np.int64(7)], results[7])
    with pytest.raises(IndexError):
        b[400]
    with pytest.raises(IndexError):
        b[-401]
    with pytest.raises(TypeError, match="integers or slices"):
        b[1.0]
    idx = list(range(400))
    for sl in (slice(10, 20), slice(None, None, 3), slice(None, None, -1), slice(350, 10, -7), slice(5, 5), slice(390, 1000)):
        part = b[sl]
        assert isinstance(part, IKBatch) and len(part) == len(idx[sl])
        for res, i in zip(part, idx[sl]):
            _same_result(res, results[i])
    _same_result(next(reversed(b)), results[-1])
    assert b[10:20][-1].to_dict() == results[19].to_dict()
    assert [r.count for r in b] == b.count.tolist()


@pytest.mark.parametrize("method", ["auto", "exact", "sampling", "analytic"])
def test_single_call_is_the_batch_call_of_one_pose(mixed, method):
    """Transpressor.ik (its fast validation, the N = 1 solve, the result built without a
    batch) gives the batch's result for every kind of pose and every input type."""
    Ts, valid = mixed
    fam = family_codes(valid)
    if method == "analytic":
        pick = np.flatnonzero(fam)[:60]
    else:
        b0 = ik_batch(ROBOT.table, Ts, "exact")
        kinds = (fam == 0) & (b0.count > 0), fam == 1, fam == 2, b0.infinite, (b0.count == 0) & ~b0.infinite
        pick = np.concatenate([np.flatnonzero(k)[:30] for k in kinds])
        assert all(k.any() for k in kinds)
    b = ik_batch(ROBOT.table, Ts[pick], method)
    for res, i in zip(b, pick):
        _same_result(ROBOT.ik(Ts[i], method), res)
    for T in (Ts[pick[0]].tolist(), Ts[pick[0]].astype(np.float32), np.asfortranarray(Ts[pick[0]])):  # the full checks
        _same_result(ROBOT.ik(T, method), ik_batch(ROBOT.table, np.asarray(T)[None], method)[0])


def test_empty_batch():
    b = ik_batch(ROBOT.table, np.zeros((0, 4, 4)))
    assert len(b) == 0 and list(b) == [] and b.q.shape == (0, 6) and b.offsets.tolist() == [0]
    q, r, c, i = solve_arrays(ROBOT.table, np.zeros((0, 4, 4)))
    assert q.shape == (0, 6) and r.shape == c.shape == i.shape == (0,)


def test_ikbatch_rejects_inconsistent_arrays():
    ok = dict(q=np.zeros((3, 6)), residuals=np.zeros(3), labels=np.zeros((3, 4), np.int8), offsets=[0, 1, 3],
              infinite=np.zeros(2, bool), poses=np.zeros((2, 3, 4)), method="exact")
    assert len(IKBatch(**ok)) == 2
    for name, bad in (("offsets", [0, 2, 1]), ("q", np.zeros((2, 6))), ("labels", np.zeros((3, 3))),
                      ("infinite", np.zeros(3, bool)), ("poses", np.zeros((2, 2, 4)))):
        with pytest.raises(ValueError, match=name):
            IKBatch(**{**ok, name: bad})


def test_bad_arguments_are_rejected():
    Ts = ROBOT.fk(random_q(3, 1))
    for kw, word in ((dict(chunk=0), "chunk"), (dict(chunk=2.5), "chunk"), (dict(method="newton"), "method"),
                     (dict(method="sampling", n=2), "n >= 3")):
        with pytest.raises(ValueError, match=word):
            ik_batch(ROBOT.table, Ts, **kw)
        with pytest.raises(ValueError, match=word):
            ROBOT.ik_iter(Ts, **kw)  # at the call, not at the first next()
    with pytest.raises(ValueError, match="method"):
        solve_arrays(ROBOT.table, Ts, "auto")
    with pytest.raises(ValueError, match=r"Ts must have shape"):
        ROBOT.ik_iter(np.zeros((3, 4, 3)))
    with pytest.raises(ValueError, match="neither"):
        ik_batch(ROBOT.table, Ts, "analytic")


def _concat(batches):
    return (np.concatenate([b.q for b in batches]), np.concatenate([b.count for b in batches]),
            np.concatenate([b.infinite for b in batches]), [r.method for b in batches for r in b])


def test_ik_iter_streams_arrays_and_iterables_of_chunks(mixed, tmp_path):
    Ts = mixed[0][:500]
    whole = ROBOT.ik_batch(Ts)
    ref = _concat([whole])
    batches = list(ROBOT.ik_iter(Ts, chunk=64))
    assert [len(b) for b in batches] == [64] * 7 + [52]
    for got, want in zip(_concat(batches), ref):
        np.testing.assert_array_equal(got, want)
    # an iterable of chunks of any size (a generator here), and single (4, 4) poses
    parts = (Ts[s:e] for s, e in ((0, 1), (1, 250), (250, 251), (251, 500)))
    batches = list(ROBOT.ik_iter(parts, chunk=100))
    assert [len(b) for b in batches] == [1, 249, 1, 249]
    for got, want in zip(_concat(batches), ref):
        np.testing.assert_array_equal(got, want)
    single = list(ROBOT.ik_iter(Ts[3]))
    assert len(single) == 1 and len(single[0]) == 1
    np.testing.assert_array_equal(single[0][0].q, whole[3].q)
    # from disk: a memmap is read one chunk at a time
    mm = np.lib.format.open_memmap(tmp_path / "poses.npy", mode="w+", dtype=float, shape=Ts.shape)
    mm[:] = Ts
    mm.flush()
    batches = list(ROBOT.ik_iter(np.load(tmp_path / "poses.npy", mmap_mode="r"), chunk=200))
    for got, want in zip(_concat(batches), ref):
        np.testing.assert_array_equal(got, want)


def test_ik_iter_names_a_bad_pose_when_its_chunk_is_reached():
    Ts = ROBOT.fk(random_q(300, 2))
    Ts[133, 0, 0] = np.nan
    stream = ROBOT.ik_iter(Ts, chunk=64)
    assert len(next(stream)) == 64 and len(next(stream)) == 64
    with pytest.raises(ValueError, match=r"Ts\[128:192\]\[5\] contains NaN"):
        next(stream)
    stream = ROBOT.ik_iter([Ts[:10], Ts[130:140]])
    next(stream)
    with pytest.raises(ValueError, match=r"Ts chunk 1\[3\]"):
        next(stream)


def test_family_codes_follow_the_tolerance():
    v = vertical_poses(4, 9)
    z = zaxis_poses(4, 9)
    assert family_codes(v).tolist() == [1] * 4 and family_codes(z).tolist() == [2] * 4
    assert family_codes(ROBOT.fk(random_q(50, 3))).tolist() == [0] * 50
    tilt = Rotation.from_rotvec([[3 * FAMILY_TOL, 0.0, 0.0]]).as_matrix()[0]
    off = np.array([0.0, 3 * FAMILY_TOL, 0.0])
    for T, code in ((v[0], 1), (z[0], 2)):
        inside = T.copy()
        inside[:3, :3] = Rotation.from_rotvec([[0.3 * FAMILY_TOL, 0, 0]]).as_matrix()[0] @ T[:3, :3]
        tilted = T.copy()
        tilted[:3, :3] = tilt @ T[:3, :3]
        assert family_codes(np.stack([inside, tilted])).tolist() == [code, 0]
    moved = z[0].copy()
    moved[:3, 3] += off
    assert family_codes(moved[None]).tolist() == [0]
