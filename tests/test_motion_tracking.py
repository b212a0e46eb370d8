"""Branch tracking: complete IKS sets at every sample, folds located by bisection, joint limits."""

import json

import numpy as np
import pytest

from motion_cases import Q_8_TO_4, Q_8_TO_12, ROBOT, bisect_count, move, wrapped, zaxis_move
from transpressor.motion import ASPECTS, track
from transpressor.singularity import aspect_class


@pytest.fixture(scope="module")
def t84():
    return track(ROBOT, move(Q_8_TO_4), samples=21, certify=False)


@pytest.fixture(scope="module")
def t812():
    return track(ROBOT, move(Q_8_TO_12), samples=21, certify=False)


def _pose_error(robot, path, s, q):
    T = robot.fk(q)
    X = path.poses(s)
    return np.linalg.norm(T[:, :3, 3] - X[:, :3, 3], axis=1) + np.linalg.norm(T[:, :3, :3] - X[:, :3, :3], axis=(1, 2))


@pytest.mark.parametrize("name", ["t84", "t812"])
def test_samples_reproduce_the_path_and_hold_the_exact_sets(name, request):
    T = request.getfixturevalue(name)
    path = T.path
    for b in T.branches:
        assert _pose_error(ROBOT, path, b.s, b.q).max() <= 1e-10
        assert np.abs(np.diff(b.q, axis=0)).max() <= 0.05 + 1e-12  # small steps (max_step)
        assert np.all(np.diff(b.s) > 0)
    for s in T.s:
        held = np.array([wrapped(b.at(s)) for b in T.branches if (b.s == s).any()]).reshape(-1, 6)
        exact = ROBOT.ik(path.poses(s)[0], method="exact").q
        assert len(held) == len(exact), s
        d = np.abs(wrapped(held[:, None, :] - exact[None, :, :])).max(axis=2)
        assert (d.min(axis=1) < 1e-9).all() and (d.min(axis=0) < 1e-9).all(), s


@pytest.mark.parametrize("name", ["t84", "t812"])
def test_aspect_constant_along_each_branch(name, request):
    T = request.getfixturevalue(name)
    for b in T.branches:
        cls = aspect_class(ROBOT, b.q)
        regular = cls[(cls != 0).all(axis=1)]
        assert len(regular) and (regular == ASPECTS[b.aspect]).all()


def _check_folds(T, kind):
    path = T.path
    counts = T.counts
    changes = np.flatnonzero(counts[1:] != counts[:-1])
    assert len(changes) >= 1
    for k in changes:  # every count change is a fold bracket of width <= 1e-9
        assert T.s[k + 1] - T.s[k] <= 1e-9
        folds = [f for f in T.folds if f.bracket == (T.s[k], T.s[k + 1])]
        assert 2 * len(folds) == abs(int(counts[k + 1]) - int(counts[k]))
        s_ref = bisect_count(ROBOT, path, T.s[k] - 1e-6, T.s[k + 1] + 1e-6)
        for f in folds:
            assert (kind is None or f.kind == kind) and abs(f.s - s_ref) <= 2e-9
            i, j = f.branches
            bi, bj = T.branches[i], T.branches[j]
            qi, qj = (bi.q[-1], bj.q[-1]) if f.kind == "merge" else (bi.q[0], bj.q[0])
            assert np.abs(wrapped(qi - qj)).max() < 1e-3  # the merging branches meet
            for b, q in ((bi, qi), (bj, qj)):
                assert (b.end if f.kind == "merge" else b.start) == "fold"
                det = np.abs(ROBOT.det_jacobian(b.q))
                assert abs(ROBOT.det_jacobian(q)) < 1e-3 * det.max()  # |det J| -> 0 at the fold
            assert bi.aspect != bj.aspect  # a fold is a meeting across the singular set


def test_folds_8_to_4(t84):
    assert T_counts(t84) == {8, 4}
    _check_folds(t84, "merge")
    ends = [b.end for b in t84.branches]
    assert ends.count("fold") == 4 and ends.count("path_end") == 4


def test_folds_8_to_12(t812):
    assert T_counts(t812) == {8, 12}
    _check_folds(t812, "birth")
    assert [b.start for b in t812.branches].count("fold") == 4


def T_counts(T):
    return set(int(c) for c in T.counts)


def test_zaxis_through_the_paper_pose():
    """Paper's z1 axis family from p_Ez = 1.3 through sqrt(5) to 4.7: 8 IKS, 16 from 1.5, 8 from 4.5
    (the Sect. 3.4 borders); 8 branches are born at 1.5 and 8 end at 4.5."""
    path = zaxis_move(1.3, 4.7)
    T = track(ROBOT, path, samples=21, certify=False)
    assert T_counts(T) == {8, 16}
    s_paper = (np.sqrt(5.0) - 1.3) / 3.4
    assert len(T.alive(min(T.s, key=lambda v: abs(v - s_paper)))) == 16
    born = [b for b in T.branches if b.start == "fold"]
    ended = [b for b in T.branches if b.end == "fold"]
    assert len(born) == 8 and len(ended) == 8
    for group, z_border, end in ((born, 1.5, 0), (ended, 4.5, -1)):
        s_ref = bisect_count(ROBOT, path, (z_border - 1.3) / 3.4 - 1e-4, (z_border - 1.3) / 3.4 + 1e-4)
        for b in group:
            s_b = b.s[end]
            assert abs(s_b - s_ref) <= 2e-9
            assert abs(path.poses(s_b)[0][2, 3] - z_border) < 1e-8
            assert abs(ROBOT.det_jacobian(b.q[end])) < 1e-3 * np.abs(ROBOT.det_jacobian(b.q)).max()
    _check_folds(T, None)


def test_json_shape(t84):
    d = json.loads(json.dumps(t84.to_dict()))
    assert set(d) == {"convention", "s", "branches", "folds"} and "the DH angles theta of this arm" in d["convention"]
    assert d["s"] == sorted(d["s"])
    for b in d["branches"]:
        assert set(b) == {"aspect", "s", "q", "start", "end", "certified"}
        assert b["aspect"] in range(4) and len(b["q"]) == len(b["s"]) and all(len(r) == 6 for r in b["q"])
        inside = [s for s in d["s"] if b["s"][0] <= s <= b["s"][-1]]
        assert b["s"] == inside  # every global sample inside its interval, plus its end points
    for f in d["folds"]:
        assert set(f) == {"s", "branches"} and len(f["branches"]) == 2


def test_joint_limit_ends_a_branch():
    path = move(Q_8_TO_4)
    free = track(ROBOT, path, samples=11, certify=False)
    b = free.branches[0]
    mid = 0.5 * (b.q[0, 0] + b.q[-1, 0])  # a limit on joint 1 that this branch crosses
    lim = np.tile([-2 * np.pi, 2 * np.pi], (6, 1))
    if b.q[-1, 0] > b.q[0, 0]:
        lim[0, 1] = mid
    else:
        lim[0, 0] = mid
    T = track(ROBOT, path, samples=11, certify=False, limits=lim)
    hit = [x for x in T.branches if x.end == "joint_limit"]
    assert hit
    for x in hit:
        assert np.all((x.q >= lim[:, 0]) & (x.q <= lim[:, 1]))
        assert abs(x.q[-1, 0] - mid) < 1e-6  # located at the limit


def test_lifts_are_continuous(t84):
    for b in t84.branches:
        assert np.abs(np.diff(b.q, axis=0)).max() < 0.1  # no 2 pi wrap inside a branch


def test_bad_input():
    path = move(Q_8_TO_4)
    with pytest.raises(ValueError, match="samples"):
        track(ROBOT, path, samples=1)
    with pytest.raises(ValueError, match="limits"):
        track(ROBOT, path, limits=[[1, 0]] * 6)
    with pytest.raises(ValueError, match="path"):
        track(ROBOT, np.eye(4))


@pytest.mark.slow
@pytest.mark.parametrize("qs", [Q_8_TO_4, Q_8_TO_12])
def test_dense_sampling_finds_the_same_folds(qs):
    """1000 initial samples: the same branches and folds as 21 (no spurious merge/birth pairs)."""
    coarse = track(ROBOT, move(qs), samples=21, certify=False)
    dense = track(ROBOT, move(qs), samples=1000, certify=False)
    assert len(dense.branches) == len(coarse.branches) and len(dense.folds) == len(coarse.folds)
    changes = np.flatnonzero(dense.counts[1:] != dense.counts[:-1])
    assert sum(abs(int(dense.counts[k + 1]) - int(dense.counts[k])) for k in changes) == 2 * len(dense.folds)


def test_arc_path_certified():
    """A short arc: every branch is followed and (away from folds) every step is certified."""
    from transpressor.motion import ArcMove

    q = Q_8_TO_4[0]
    T0 = ROBOT.fk(q)
    T1, T2 = T0.copy(), T0.copy()
    T1[:3, 3] += [0.01, 0.006, 0.0]
    T2[:3, 3] += [0.02, 0.0, 0.004]
    path = ArcMove(T0, T1, T2)
    T = track(ROBOT, path, samples=3, certify=True)
    assert len(T.branches) == 8 and all(b.start == "path_start" and b.end == "path_end" for b in T.branches)
    assert all(b.certified and b.certified_fraction == 1.0 for b in T.branches)
    assert T.to_dict()["branches"][0]["certified"] is True


@pytest.mark.slow
def test_random_moves_hold_the_exact_sets():
    """20 random short moves: complete sets at every sample, constant aspects, folds account for every count change."""
    rng = np.random.default_rng(7)
    for _ in range(20):
        q = rng.uniform(-np.pi, np.pi, 6)
        path = move((q, q + rng.normal(scale=0.2, size=6)))
        T = track(ROBOT, path, samples=11, certify=False)
        for b in T.branches:
            assert _pose_error(ROBOT, path, b.s, b.q).max() <= 1e-10
            cls = aspect_class(ROBOT, b.q)
            assert (cls[(cls != 0).all(axis=1)] == ASPECTS[b.aspect]).all()
        for s, c in zip(T.s, T.counts):
            assert len(T.alive(s)) == c == ROBOT.ik(path.poses(s)[0], method="exact").count
        changes = np.flatnonzero(T.counts[1:] != T.counts[:-1])
        assert sum(abs(int(T.counts[k + 1]) - int(T.counts[k])) for k in changes) == 2 * len(T.folds)
