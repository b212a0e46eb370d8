"""The shared validation layer (transpressor.validation) and the entry points that use it."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from transpressor import Transpressor
from transpressor import validation as val
from transpressor.ik import solve_arrays
from transpressor.poses import paper_pose


def _q(n=3, seed=0):
    return np.random.default_rng(seed).uniform(-np.pi, np.pi, (n, 6))


JOINT_METHODS = ["fk", "frames", "jacobian", "det_jacobian", "det_factors"]


@pytest.mark.parametrize("method", JOINT_METHODS)
@pytest.mark.parametrize("shape", [(5,), (7,), (2, 5), (2, 3, 6), ()])
def test_joint_shape_errors_name_the_argument_and_the_shape(robot, method, shape):
    with pytest.raises(ValueError) as e:
        getattr(robot, method)(np.zeros(shape))
    assert str(e.value).startswith("q ") and str(shape) in str(e.value)


@pytest.mark.parametrize("method", JOINT_METHODS)
@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_joint_nonfinite_refused(robot, method, bad):
    q = _q(2)
    q[1, 3] = bad
    with pytest.raises(ValueError, match=r"q contains NaN or infinite values \(first at index \(1, 3\)\)"):
        getattr(robot, method)(q)


@pytest.mark.parametrize(
    "bad, words",
    [
        (np.zeros(6, dtype=complex), "complex"),
        (np.zeros(6, dtype=bool), "bool"),
        (np.ma.masked_array(np.zeros(6), mask=[0, 1, 0, 0, 0, 0]), "masked"),
        (np.array([0, 1, 2, 3, 4, "x"], dtype=object), "object"),
        ([[0.0] * 6, [0.0] * 5], "rectangular"),
        (np.array(["0"] * 6), "non-numeric"),
    ],
)
def test_non_real_joint_input_refused_by_name(robot, bad, words):
    for method in JOINT_METHODS:
        with pytest.raises(ValueError, match=words) as e:
            getattr(robot, method)(bad)
        assert str(e.value).startswith("q ")


def test_integer_joints_are_converted(robot):
    qi = np.array([[0, 1, -1, 2, 0, 3], [1, 1, 1, 1, 1, 1]], dtype=np.int32)
    np.testing.assert_array_equal(robot.fk(qi), robot.fk(qi.astype(float)))
    np.testing.assert_array_equal(robot.det_jacobian(qi), robot.det_jacobian(qi.astype(float)))
    qs, single = val.joint_batch(qi)
    assert qs.dtype == np.float64 and not single and qs.flags.c_contiguous


def test_single_and_batch_joint_shapes(robot):
    q = _q(4)
    T = robot.fk(q)
    assert T.shape == (4, 4, 4) and robot.fk(q[0]).shape == (4, 4)
    np.testing.assert_allclose(robot.fk(q[2]), T[2])
    with pytest.raises(ValueError, match=r"q must have shape \(N, 6\), got \(6,\)"):
        val.joint_batch(q[0], allow_single=False)
    with pytest.raises(ValueError, match=r"theta must have shape \(6,\), got \(4, 6\)"):
        val.joint_vector(q, "theta")


# ----------------------------------------------------------------------------- poses
@pytest.mark.parametrize("shape", [(4,), (3, 4), (4, 3), (2, 3, 3), (1, 2, 4, 4)])
def test_pose_shape_errors_name_the_argument_and_the_shape(robot, shape):
    with pytest.raises(ValueError) as e:
        robot.ik(np.zeros(shape))
    assert str(e.value).startswith("T ") and str(shape) in str(e.value)
    with pytest.raises(ValueError) as e:
        robot.ik_batch(np.zeros(shape))
    assert str(e.value).startswith("Ts ") and str(shape) in str(e.value)


def test_ik_batch_of_one_pose_points_to_ik(robot):
    with pytest.raises(ValueError, match=r"Ts must have shape \(N, 4, 4\), got \(4, 4\); use ik"):
        robot.ik_batch(paper_pose())


@pytest.mark.parametrize("bad", [np.nan, np.inf])
def test_pose_nonfinite_refused_with_its_index(robot, bad):
    Ts = np.stack([paper_pose(), paper_pose(2.0), paper_pose(2.5)])
    Ts[2, 1, 3] = bad
    with pytest.raises(ValueError, match=r"Ts\[2\] contains NaN or infinite values"):
        robot.ik_batch(Ts)
    with pytest.raises(ValueError, match=r"Ts\[2\] contains NaN"):
        solve_arrays(robot.table, Ts)
    with pytest.raises(ValueError, match=r"^T contains NaN"):
        robot.ik(Ts[2])


@pytest.mark.parametrize(
    "bad, words",
    [
        (paper_pose().astype(complex), "complex"),
        (paper_pose().astype(bool), "bool"),
        (np.ma.masked_array(paper_pose(), mask=np.eye(4, dtype=bool)), "masked"),
        (paper_pose().astype(np.float16), "float16"),
    ],
)
def test_non_real_poses_refused(robot, bad, words):
    with pytest.raises(ValueError, match=words):
        robot.ik(bad)
    with pytest.raises(ValueError, match=words):
        robot.ik_batch(bad[None])


def test_integer_pose_is_converted(robot):
    T = np.array([[0, 0, 1, 0], [0, 1, 0, 0], [-1, 0, 0, 2], [0, 0, 0, 1]], dtype=np.int64)
    assert robot.ik(T).count == robot.ik(T.astype(float)).count > 0


def test_not_a_rotation_and_not_homogeneous(robot):
    T = paper_pose()
    T[:3, :3] *= 1.001
    with pytest.raises(ValueError, match="T has a rotation part that is not a rotation matrix"):
        robot.ik(T)
    T = paper_pose()
    T[:3, :3] = -T[:3, :3]  # orthogonal, det -1
    with pytest.raises(ValueError, match="det must be"):
        robot.ik(T)
    T = paper_pose()
    T[3, 0] = 0.5
    with pytest.raises(ValueError, match="last row"):
        robot.ik(T)


def _float32_poses(robot, n, seed):
    """FK poses of random joints, rounded to float32 (orthonormal only to float32 precision)."""
    q = np.random.default_rng(seed).uniform(-3, 3, (n, 6))
    return robot.fk(q).astype(np.float32)


def test_float32_poses_accepted_and_solved(robot):
    T32 = _float32_poses(robot, 20, 1)
    err = np.linalg.norm(np.einsum("nji,njk->nik", T32[:, :3, :3].astype(float), T32[:, :3, :3].astype(float)) - np.eye(3), axis=(1, 2))
    assert err.max() > val.ORTHO_TOL  # the float64 test alone would refuse them
    results = robot.ik_batch(T32)
    for T, res in zip(T32, results):
        assert res.count >= 4 and not res.infinite  # FK of random joints is reachable
        # Exact for the projected pose; the float32 numbers themselves are only float32-accurate.
        fk = robot.fk(res.q)
        assert np.max(np.abs(fk - T.astype(float))) < 1e-6
        assert np.max(np.abs(fk - res.pose)) < 1e-11
        R = res.pose[:3, :3]
        assert np.linalg.norm(R.T @ R - np.eye(3)) < 1e-14 and np.linalg.det(R) > 0
    single = robot.ik(T32[0])
    np.testing.assert_allclose(single.q, results[0].q)
    assert solve_arrays(robot.table, T32)[2].tolist() == [r.count for r in results]


def test_float32_non_rotation_refused(robot):
    T = paper_pose().astype(np.float32)
    T[0, 0] += np.float32(1e-3)  # far above float32 rounding
    with pytest.raises(ValueError, match="not a rotation matrix"):
        robot.ik(T)
    assert val.pose_tolerance(np.float32) == pytest.approx(val.FLOAT32_TOL_ULPS * np.finfo(np.float32).eps)
    assert val.pose_tolerance(np.float64) == val.ORTHO_TOL == val.pose_tolerance(np.int64)


def test_float64_pose_keeps_the_strict_tolerance(robot):
    T = Rotation.from_rotvec([0.3, -0.2, 0.5]).as_matrix()
    P = np.eye(4)
    P[:3, :3] = T * (1 + 1e-7)  # accepted in float32, not in float64
    with pytest.raises(ValueError, match="not a rotation"):
        robot.ik(P)
    robot.ik(P.astype(np.float32))


def test_pose_fast_is_pose_batch_or_declines(robot):
    """The single call's fast path returns pose_batch's own result, or leaves the input to it."""
    poses = list(robot.fk(_q(20, 3)))
    off = poses[0].copy()
    off[:3, :3] *= 1 + 1e-11  # inside the tolerance, projected (not kept bit for bit)
    for T in poses + [off]:
        fast = val.pose_fast(T)
        assert fast is not None and fast.shape == (1, 4, 4) and fast.flags.c_contiguous
        ref = val.pose_batch(T, "T")[0]
        np.testing.assert_array_equal(fast, ref)
        assert (np.signbit(fast) == np.signbit(ref)).all()
    R = val.pose_fast(off)[0, :3, :3]
    assert 0 < np.linalg.norm(R - off[:3, :3]) and np.linalg.norm(R.T @ R - np.eye(3)) < 1e-14
    T = poses[1]
    big = np.zeros((8, 8))
    big[::2, ::2] = T
    nan, last, flip, scaled = T.copy(), T.copy(), T.copy(), T.copy()
    nan[0, 3] = np.nan
    last[3, 1] = 1e-6
    flip[:3, :3] = -flip[:3, :3]
    scaled[:3, :3] *= 1.001
    declined = [
        T.tolist(), T.astype(np.float32), np.round(T).astype(int), np.asfortranarray(T), big[::2, ::2],
        np.ma.masked_array(T), T.astype(">f8"), T[None], nan, last, flip, scaled,
    ]
    for D in declined:
        assert val.pose_fast(D) is None
    for D in (nan, last, flip, scaled):  # refused by the full checks, with their messages
        with pytest.raises(ValueError, match="^T "):
            val.pose_batch(D, "T")


# ----------------------------------------------------------------------------- solve_arrays, ik arguments
def test_solve_arrays_validates_its_arguments(robot):
    Ts = np.stack([paper_pose(), paper_pose(2.0)])
    with pytest.raises(ValueError, match=r"Ts must have shape \(N, 4, 4\), got \(4, 4\)"):
        solve_arrays(robot.table, Ts[0])
    with pytest.raises(ValueError, match="table must be"):
        solve_arrays(np.zeros((6, 4)), Ts)
    with pytest.raises(ValueError, match="n >= 3 circle samples"):
        solve_arrays(robot.table, Ts, "sampling", 2)
    with pytest.raises(ValueError, match="n >= 3 circle samples"):
        robot.ik(Ts[0], method="sampling", n=10.5)
    with pytest.raises(ValueError, match="unknown IK method .auto."):
        solve_arrays(robot.table, Ts, "auto")
    # A pose with a rounding-level rotation error is projected before solving.
    noisy = Ts.copy()
    noisy[:, 0, 0] += 1e-12
    assert solve_arrays(robot.table, noisy)[2].tolist() == [r.count for r in robot.ik_batch(Ts, method="exact")]


def test_absurd_positions_give_no_solution_instead_of_overflow(robot):
    for z in (1e10, 1e160, 1e300):
        for method in ("auto", "analytic", "exact", "sampling"):
            assert robot.ik(paper_pose(z), method=method).count == 0


# ----------------------------------------------------------------------------- lengths
@pytest.mark.parametrize(
    "kw, words",
    [
        ({"a2": 1e300}, "a2 \\+ d4 \\+ a5 \\+ \\|d1\\| = 1e\\+300 is outside \\[1e-100, 1e\\+100\\] \\(any length unit works"),
        ({"a2": 1e4}, "a2/d4 = 5e\\+03 is outside the solver's envelope 1e-4 <= a2/d4 <= 1e3 \\(docs/envelope.md\\)"),
        ({"d1": -2000.0}, "\\|d1\\|/\\(a2\\+d4\\+a5\\) = 364 is outside the solver's envelope"),
        ({"a2": 1e-320}, "a2/d4 = 5e-321 is outside the solver's envelope"),
        ({"a2": 1e-12}, "a2/d4 = 5e-13 is outside the solver's envelope"),
        ({"a5": 1e-20}, "a5/\\(a2\\+d4\\) = 2e-21 is outside the solver's envelope"),
        ({"a5": float("nan")}, "a5 must be finite"),
        ({"d4": 0.0}, "d4 must be > 0"),
        ({"a2": True}, "a2 must be a real number"),
    ],
)
def test_lengths_bounded(kw, words):
    with pytest.raises(ValueError, match=words):
        Transpressor(**kw)


def test_any_length_unit_solves():
    """No size bound any more (the solver runs in its own length unit): the scaled paper pose
    has its 16 IKS at every scale, down to 1e-90 and up to 1e90."""
    for s in (1e-90, 1e-6, 1e-3 / 5.5 * 0.99, 1e3 / 5.5 * 1.01, 1e6, 1e90):
        r = Transpressor(3 * s, 2 * s, 0.5 * s)
        T = paper_pose(np.sqrt(5.0) * s)
        assert r.ik(T, method="exact").count == 16
        assert r.ik(T).count == 16


# ----------------------------------------------------------------------------- index pairs
def test_index_pair():
    assert val.index_pair((np.int64(1), 3), 16) == (1, 3)
    for bad, words in [((2, 2), "different"), ((0, 16), "out of range"), ((-1, 2), "out of range"),
                       ((1.0, 2), "two integers"), ((True, 2), "two integers"), ((1,), "pair"), (3, "pair")]:
        with pytest.raises(ValueError, match=words):
            val.index_pair(bad, 16)
    with pytest.raises(ValueError, match="needs two solutions"):
        val.index_pair((0, 1), 0)


def test_show_solutions_validates_before_starting_a_viewer(robot, monkeypatch):
    import viz.scene as viz

    monkeypatch.setattr(viz, "recording_viewer", lambda *a, **k: pytest.fail("a viewer was started"))
    with pytest.raises(ValueError, match=r"path \(0, 99\) is out of range: solution indices are 0..15"):
        viz.show_solutions(robot, paper_pose(), path=(0, 99))
    with pytest.raises(ValueError, match="path must name two different solutions"):
        viz.show_solutions(robot, paper_pose(), path=(4, 4))
    with pytest.raises(ValueError, match=r"^T must have shape \(4, 4\), got \(3, 3\)"):
        viz.show_solutions(robot, np.eye(3))
    with pytest.raises(ValueError, match="^T contains NaN"):
        viz.show_solutions(robot, np.full((4, 4), np.nan))
