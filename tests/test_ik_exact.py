import math

import numpy as np
import pytest
from conftest import random_designs, random_q
from families import vertical_poses, zaxis_poses
from oracle import match, multistart_solutions

from transpressor import Transpressor
from transpressor.pinocchio_model import frame_placements
from transpressor.poses import paper_pose


def _pin_residuals(robot, q, T):
    P = frame_placements(robot.model(), q).reshape(-1, 4, 4)
    return np.linalg.norm(P[:, :3, 3] - T[:3, 3], axis=1) + np.linalg.norm(P[:, :3, :3] - T[:3, :3], axis=(1, 2))


def _agree(cases, starts=2000):
    """cases: list of (robot, pose). Returns (oracle total, exact missed, oracle missed, exact total)."""
    tot = missed = extra = found = 0
    for k, (robot, T) in enumerate(cases):
        oracle = multistart_solutions(robot, T, starts=starts, seed=k)
        res = robot.ik(T)
        assert not res.infinite
        found += res.count
        if res.count:
            # Independent check that nothing spurious is returned: Pinocchio's FK.
            assert _pin_residuals(robot, res.q, res.pose).max() <= 1e-12
            assert res.residuals.max() <= 1e-12
            assert np.all(res.q > -np.pi) and np.all(res.q <= np.pi)
        missed += int(np.sum(~match(oracle, res.q)))
        extra += int(np.sum(~match(res.q, oracle)))
        tot += len(oracle)
    return tot, missed, extra, found


def _assert_agreement(cases):
    tot, missed, extra, found = _agree(cases)
    assert tot > 0
    assert missed == 0, f"exact solver missed {missed} of {tot} oracle solutions"
    # The oracle can miss a solution with a tiny basin; it must not miss many.
    assert extra <= 0.01 * found, f"oracle did not confirm {extra} of {found} exact solutions"


def _default_cases(n, seed):
    r = Transpressor()
    return [(r, T) for T in r.fk(random_q(n, seed))]


def _design_cases(n, seed):
    return [(r, r.fk(random_q(1, seed + i))[0]) for i, r in enumerate(random_designs(n, seed))]


def _vertical_cases(n, seed):
    r = Transpressor()
    return [(r, T) for T in vertical_poses(n, seed)]


def _zaxis_cases(n, seed):
    r = Transpressor()
    return [(r, T) for T in zaxis_poses(n, seed)]


@pytest.mark.parametrize(
    "make, n", [(_default_cases, 25), (_design_cases, 12), (_vertical_cases, 12), (_zaxis_cases, 10)]
)
def test_exact_agrees_with_multistart_oracle(make, n):
    _assert_agreement(make(n, 100))


@pytest.mark.slow
@pytest.mark.parametrize(
    "make, n", [(_default_cases, 300), (_design_cases, 100), (_vertical_cases, 40), (_zaxis_cases, 30)]
)
def test_exact_agrees_with_multistart_oracle_full_sweep(make, n):
    _assert_agreement(make(n, 200))


def _triangle(a, b, c):
    """Angles opposite sides a, b, c (law of cosines)."""
    A = math.acos((b * b + c * c - a * a) / (2 * b * c))
    B = math.acos((a * a + c * c - b * b) / (2 * a * c))
    return A, B, math.pi - A - B


def test_paper_pose_has_exactly_16_solutions_with_table1_rows():
    r = Transpressor(3, 2, 0.5)
    z = math.sqrt(5.0)
    T = paper_pose(z)
    res = r.ik(T)
    assert res.count == 16 and not res.infinite
    # Table 1 with alpha, beta, gamma opposite d4, (z +- a5), a2 in Delta(d4, z +- a5, a2).
    a0, b0, g0 = _triangle(r.d4, z + r.a5, r.a2)
    a1, b1, g1 = _triangle(r.d4, z - r.a5, r.a2)
    theta0 = np.array([0, math.pi / 2 - a0, math.pi / 2 - b0, 0, -math.pi / 2 - g0, 0])
    theta1 = np.array([math.pi, math.pi / 2 - a1, math.pi / 2 - b1, 0, math.pi / 2 - g1, math.pi])
    for th in (theta0, theta1):
        assert _pin_residuals(r, th, T)[0] < 1e-12
        assert match(th[None], res.q, 1e-9)[0]
    oracle = multistart_solutions(r, T, starts=3000)
    assert len(oracle) == 16 and match(oracle, res.q).all()


def test_generic_counts_are_multiples_of_four():
    r = Transpressor()
    counts = np.array([res.count for res in r.ik_batch(r.fk(random_q(3000, 7)))])
    hist = {int(k): int(v) for k, v in zip(*np.unique(counts, return_counts=True))}
    print("histogram of IKS counts over 3000 random poses:", hist)
    assert set(hist) <= {4, 8, 12, 16}  # poses from random q are reachable: never 0
    assert hist.get(8, 0) > hist.get(4, 0) > 0 and 16 in hist


def test_sampling_n50_misses_solutions_the_exact_solver_finds():
    r = Transpressor()
    T = paper_pose()
    exact = r.ik(T)
    sampled = r.ik(T, method="sampling", n=50)
    oracle = multistart_solutions(r, T, starts=2000, seed=3)
    assert sampled.count < exact.count == 16
    assert match(sampled.q, exact.q).all()  # what it does find is right
    missing = exact.q[~match(exact.q, sampled.q)]
    assert match(missing, oracle).all()  # and the oracle confirms the ones it missed


def test_sampling_finds_generic_solutions():
    r = Transpressor()
    Ts = r.fk(random_q(50, 8))
    for T, res_s, res_e in zip(Ts, r.ik_batch(Ts, method="sampling", n=500), r.ik_batch(Ts)):
        assert match(res_s.q, res_e.q).all()
        assert res_s.count >= res_e.count - 4


def test_unreachable_poses_give_zero_solutions():
    r = Transpressor()
    far = np.tile(np.eye(4), (50, 1, 1))
    dirs = np.random.default_rng(3).normal(size=(50, 3))
    far[:, :3, 3] = dirs / np.linalg.norm(dirs, axis=1, keepdims=True) * (r.a2 + r.d4 + r.a5 + 0.01)
    assert all(res.count == 0 and not res.infinite for res in r.ik_batch(far))
    inner = np.eye(4)  # p_E at the shoulder: |p5| = a5 < a2 - d4, unreachable too
    assert r.ik(inner).count == 0


def _config_with(q, **fixed):
    q = q.copy()
    for k, v in fixed.items():
        q[int(k[1]) - 1] = v
    return q


@pytest.mark.parametrize(
    "fix",
    [{"t3": np.pi / 2}, {"t3": -np.pi / 2}, {"t5": 0.0}, {"t5": np.pi}, {"t4": 0.0}, {"t4": np.pi}],
)
def test_degenerate_configurations_are_found(fix):
    """Elbow stretched (Delta = 0, c3 = 0) and wrist theta5 = 0, pi; theta4 = 0, pi (elbow branches meet)."""
    r = Transpressor()
    for q in random_q(30, 9):
        qq = _config_with(q, **fix)
        res = r.ik(r.fk(qq))
        assert match(qq[None], res.q, 1e-5)[0], (qq, res.q)


def test_singular_b_zero_configurations_on_the_count_border_are_found():
    """Poses of configurations with B = 0: two solutions merge (a double root of P)."""
    r = Transpressor()
    n = 0
    for q in random_q(200, 10):
        c2, c3, c4, s2, s3 = np.cos(q[1]), np.cos(q[2]), np.cos(q[3]), np.sin(q[1]), np.sin(q[2])
        k5 = (s3 * r.d4**2 - r.a2 * r.d4) * c2 + s2 * r.d4**2 * c3
        k0 = r.a5 * ((r.a2 * c4**2 + r.d4 * s3 - r.a2) * c2 + s2 * r.d4 * c3)
        if abs(k0 / k5) > 1:
            continue
        q[4] = math.asin(-k0 / k5)
        assert abs(r.det_jacobian(q)) < 1e-12
        res = r.ik(r.fk(q))
        assert match(q[None], res.q, 1e-5)[0]
        n += 1
    assert n > 50


def test_pose_with_a_continuum_of_solutions_is_flagged():
    r = Transpressor()
    T = np.eye(4)
    T[2, 3] = 3.0  # p_E on the z1 axis, z_E vertical: rotating about z1 keeps the pose
    res = r.ik(T)
    assert res.infinite and res.count == 0
    assert len(multistart_solutions(r, T, starts=500)) > 16  # the oracle sees many distinct ones


def _near_continuum(eps, flip, offset=0.0):
    """p_E on (or ``offset`` off) the z1 axis, z_E = +-z1 tilted by ``eps`` about a horizontal axis."""
    from scipy.spatial.transform import Rotation

    T = np.eye(4)
    T[:3, :3] = Rotation.from_rotvec([eps * 0.6, eps * 0.8, 0.0]).as_matrix() @ (np.diag([1.0, -1.0, -1.0]) if flip else np.eye(3))
    T[:3, 3] = [offset, 0.0, 2.236]
    return T


@pytest.mark.parametrize("flip", [False, True], ids=["z_E up", "z_E down"])
@pytest.mark.parametrize("eps,offset", [(1.2e-16, 0.0), (1e-14, 0.0), (0.0, 1e-15), (1e-15, 1e-15)])
def test_within_rounding_of_a_continuum_is_a_continuum(flip, eps, offset):
    """Within rounding of the continuum family every point of a whole circle of configurations
    reaches the pose to 1e-15: not a finite set (the polynomial is pure rounding noise there)."""
    r = Transpressor()
    res = r.ik(_near_continuum(eps, flip, offset), method="exact")
    assert res.infinite and res.count == 0


@pytest.mark.parametrize("flip", [False, True], ids=["z_E up", "z_E down"])
def test_a_clear_tilt_from_the_continuum_is_finite_and_complete(flip):
    r = Transpressor()
    T = _near_continuum(1e-3, flip)
    res = r.ik(T, method="exact")
    assert not res.infinite and res.count > 0
    oracle = multistart_solutions(r, T, starts=2000)
    assert match(oracle, res.q).all() and match(res.q, oracle).all()


def test_batch_equals_single_calls_and_is_deterministic():
    r = Transpressor(a2=2.5, d4=1.2, a5=0.4, d1=0.3)
    Ts = r.fk(random_q(30, 11))
    batch = r.ik_batch(Ts)
    for T, b in zip(Ts, batch):
        s = r.ik(T)
        np.testing.assert_array_equal(s.q, b.q)
        assert s.names == b.names
    again = r.ik_batch(Ts)
    assert all(np.array_equal(a.q, b.q) for a, b in zip(batch, again))
    # Sorted lexicographically.
    for b in batch:
        assert all(tuple(b.q[i]) <= tuple(b.q[i + 1]) for i in range(b.count - 1))


def test_labels_classes_and_names():
    r = Transpressor()
    res = r.ik(paper_pose())
    classes = res.classes
    assert len(set(classes)) == 4 and all(classes.count(c) == 4 for c in set(classes))
    c3, b = r.det_factors(res.q)
    assert [(int(np.sign(x)), int(np.sign(y))) for x, y in zip(c3, b)] == classes
    assert len(res.names) == 16 and all(isinstance(n, str) for n in res.names)


@pytest.mark.parametrize(
    "bad",
    [
        np.zeros((3, 4)),
        np.full((4, 4), np.nan),
        np.diag([1.0, 1.0, 2.0, 1.0]),  # not orthonormal
        np.diag([1.0, 1.0, -1.0, 1.0]),  # a reflection
        np.array([[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 1, 1.0]]),  # not homogeneous
    ],
)
def test_bad_pose_input_raises(bad):
    with pytest.raises(ValueError):
        Transpressor().ik(bad)


def test_nearly_orthonormal_input_is_accepted_and_projected():
    r = Transpressor()
    T = r.fk(random_q(1, 12)[0])
    T[:3, :3] += 1e-11
    res = r.ik(T)
    assert res.count > 0 and res.residuals.max() <= 1e-12


def test_bad_method_and_shape():
    r = Transpressor()
    with pytest.raises(ValueError, match="method"):
        r.ik(np.eye(4), method="magic")
    with pytest.raises(ValueError):
        r.ik_batch(np.eye(4))
    with pytest.raises(ValueError):
        r.ik(np.eye(4), method="sampling", n=1)


@pytest.mark.parametrize("method", ["exact", "sampling"])
def test_kernel_labels_equal_configuration_labels_of_the_stored_rows(method):
    """The kernels label each solution from the frames of its verifying forward kinematics;
    the labels must be those :func:`configuration_labels` computes from the returned ``q``."""
    from transpressor.ik.labels import configuration_labels

    for k, r in enumerate([Transpressor(), *random_designs(2, 21)]):
        Ts = np.concatenate([r.fk(random_q(300, 30 + k)), vertical_poses(100, 40 + k, r.reach), zaxis_poses(100, 50 + k, r.reach)])
        Ts[-200:, 2, 3] += r.d1
        b = r.ik_batch(Ts, method=method)
        assert len(b.q) > 1000
        np.testing.assert_array_equal(b.labels, configuration_labels(b.q, r.table))


@pytest.mark.parametrize("family", ["vertical", "zaxis"])
def test_exact_kernel_finds_every_closed_form_solution_of_the_family_poses(family):
    """Double roots of the tangency polynomial (vertical z_E) and S through the axis (z1-axis
    poses): the exact kernel, which refines a root only above rounding, against the closed forms."""
    r = Transpressor()
    Ts = vertical_poses(400, 61, r.reach) if family == "vertical" else zaxis_poses(400, 62, r.reach)
    exact = r.ik_batch(Ts, method="exact")
    closed = r.ik_batch(Ts, method="analytic")
    np.testing.assert_array_equal(exact.infinite, closed.infinite)
    np.testing.assert_array_equal(exact.count, closed.count)
    assert exact.count.sum() > 2000
    for e, c in zip(exact, closed):
        assert match(c.q, e.q).all() and match(e.q, c.q).all()


@pytest.mark.parametrize("tilt", [1e-7, 1e-5])
def test_near_double_roots_are_complete(tilt):
    """A slightly tilted vertical pose splits the double roots into close pairs, where the roots of
    the squared polynomial are only about sqrt(eps) exact (the kernel refines them on ``G``,
    then verifies and polishes): every solution the independent oracle finds, nothing else."""
    from scipy.spatial.transform import Rotation

    r = Transpressor()
    for k, T in enumerate(vertical_poses(4, 71)):
        T = T.copy()
        T[:3, :3] = Rotation.from_rotvec(tilt * np.array([0.6, -0.8, 0.0])).as_matrix() @ T[:3, :3]
        res = r.ik(T, method="exact")
        oracle = multistart_solutions(r, T, starts=2000, seed=k)
        assert len(oracle) > 0 and match(oracle, res.q).all() and match(res.q, oracle).all()


# --- symmetric ("nice") poses: double roots at sample angles, singular solutions ------------

from oracle import _newton_step, _residual, screw_model

from transpressor.poses import pose_from_xyz_rpy


def _wrapped_dist(A, B):
    return np.abs(np.mod(A[:, None, :] - B[None, :, :] + np.pi, 2 * np.pi) - np.pi).max(axis=2)


def _same_sets(a, b, tol=1e-6):
    if len(a) != len(b):
        return False
    if len(a) == 0:
        return True
    d = _wrapped_dist(a, b)
    return d.min(axis=0).max() < tol and d.min(axis=1).max() < tol


def test_symmetric_vertical_grid_exact_equals_closed_form():
    # Yaw in multiples of pi/4, positions on a small grid: P's double roots sit at sample angles
    # (u = 0, a lost touch before) and some poses are on the singular set (q = 0 at
    # (a2 + a5, 0, d4) is a solution of higher order: clusters of rounding-level rows before).
    robot = Transpressor()
    poses = [
        pose_from_xyz_rpy(p, [math.pi * flip, 0.0, yaw])
        for yaw in (0.0, math.pi / 4, math.pi / 2)
        for p in ([2.0, 1.5, 0.0], [3.5, 0.0, 2.0], [-2.5, 0.0, 2.0], [2.0, 1.5, 2.0], [1.0, 0.0, 1.0])
        for flip in (0, 1)
    ]
    exact = robot.ik_batch(np.array(poses), method="exact")
    closed = robot.ik_batch(np.array(poses), method="analytic")
    for k in range(len(poses)):
        assert exact[k].infinite == closed[k].infinite
        assert _same_sets(exact[k].q, closed[k].q), (k, exact[k].count, closed[k].count)


def _joined_independently(robot, T, qa, qb):
    """The midpoint of the segment qa-qb polishes (the oracle's own Newton, screw model) to a
    residual <= 1e-12 without moving a quarter of |qa - qb|: qa, qb are one solution."""
    d = np.mod(qb - qa + np.pi, 2 * np.pi) - np.pi
    m = qa + 0.5 * d
    q = m[None].copy()
    screws = screw_model(robot)
    for _ in range(20):
        q = q + _newton_step(screws, q, T, 1e-14)
    return _residual(screws, q, T)[0] <= 1e-12 and np.abs(q[0] - m).max() <= 0.25 * np.abs(d).max()


@pytest.mark.parametrize(
    "xyz, rpy", [([3.5, 0.0, 2.0], [0.0, 0.0, 0.0]), ([-2.5, 0.0, 2.0], [math.pi, 0.0, 0.0])], ids=["q=0", "flipped"]
)
def test_singular_pose_returns_one_row_per_solution(xyz, rpy):
    robot = Transpressor()
    T = pose_from_xyz_rpy(xyz, rpy)
    res = robot.ik(T, method="exact")
    assert res.count == robot.ik(T, method="analytic").count == 8
    d = _wrapped_dist(res.q, res.q) + 9.0 * np.eye(res.count)
    for i, j in zip(*np.nonzero(np.triu(d < 1e-2))):
        assert not _joined_independently(robot, T, res.q[i], res.q[j]), (res.q[i], res.q[j])


def _vertical_border(robot, rng, tol=1e-7):
    """Two vertical z_E poses within ``tol`` of each other whose closed-form counts differ
    (bisection on the position: a fold of the vertical family)."""
    while True:
        T0 = vertical_poses(1, int(rng.integers(1 << 30)))[0]
        T1 = T0.copy()
        T1[:3, 3] += rng.normal(size=3) * 0.5
        c0, c1 = (robot.ik(T, method="analytic").count for T in (T0, T1))
        if c0 == c1 or robot.ik(T0, method="analytic").infinite or robot.ik(T1, method="analytic").infinite:
            continue
        lo, hi = T0, T1
        while np.linalg.norm(hi[:3, 3] - lo[:3, 3]) > tol:
            mid = lo.copy()
            mid[:3, 3] = 0.5 * (lo[:3, 3] + hi[:3, 3])
            if robot.ik(mid, method="analytic").count == c0:
                lo = mid
            else:
                hi = mid
        return lo, hi


def test_fold_near_vertical_poses_keep_their_closed_form_counts():
    # Within 1e-7 of a count border the two solutions about to merge are ~5e-4 apart with a
    # residual barrier ~1e-8 between them: distinct, and both must stay.
    robot = Transpressor()
    rng = np.random.default_rng(21)
    for _ in range(4):
        for T in _vertical_border(robot, rng):
            exact, closed = robot.ik(T, method="exact"), robot.ik(T, method="analytic")
            assert exact.count == closed.count
            # At a fold the solutions are sqrt-conditioned (both solvers agree to ~1e-5 there).
            assert _same_sets(exact.q, closed.q, 1e-4)


def test_generic_fold_near_poses_keep_both_close_solutions():
    # Generic poses within 1e-7 of an 8/12 border (bisected as benchmarks/peers.py does): on
    # the 12 side the pair about to merge is ~1e-4 apart, and not one solution (independent
    # test); the merge must keep both.
    robot = Transpressor()
    rng = np.random.default_rng(8)
    kept = 0
    while kept < 3:
        T0 = robot.fk(rng.uniform(-np.pi, np.pi, 6))
        T1 = T0.copy()
        T1[:3, 3] += rng.normal(size=3) * 0.6
        c0, c1 = robot.ik(T0, method="exact").count, robot.ik(T1, method="exact").count
        if {c0, c1} != {8, 12}:
            continue
        lo, hi = (T0, T1) if c0 == 12 else (T1, T0)  # lo: the 12 side
        while np.linalg.norm(hi[:3, 3] - lo[:3, 3]) > 1e-7:
            mid = lo.copy()
            mid[:3, 3] = 0.5 * (lo[:3, 3] + hi[:3, 3])
            if robot.ik(mid, method="exact").count == 12:
                lo = mid
            else:
                hi = mid
        if robot.ik(hi, method="exact").count != 8:
            continue  # the count changed otherwise along the segment: not an 8/12 fold
        res = robot.ik(lo, method="exact")
        assert res.count == 12
        d = _wrapped_dist(res.q, res.q) + 9.0 * np.eye(12)
        i, j = np.unravel_index(np.argmin(d), d.shape)
        assert 1e-6 < d[i, j] < 1e-2  # the pair about to merge is there
        assert not _joined_independently(robot, lo, res.q[i], res.q[j])
        kept += 1
