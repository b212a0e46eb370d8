"""Tool paths: linear with slerp, arc through three points, polyline, from file; arb enclosures."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from transpressor.motion import ArcMove, LinearMove, Polyline, path_from_file
from transpressor.poses import pose_from_xyz_rpy

T0 = pose_from_xyz_rpy([1.0, 0.2, 1.0], [0.1, 0.2, 0.3])
T1 = pose_from_xyz_rpy([2.0, 1.0, 1.5], [0.5, -0.2, 1.0])
T2 = pose_from_xyz_rpy([0.5, 2.0, 0.5], [-0.3, 0.4, 0.2])


def _angle(Ra, Rb):
    return np.linalg.norm(Rotation.from_matrix(Ra.T @ Rb).as_rotvec())


def _fd_twist(path, s, h=1e-6):
    Tp, Tm = path.poses(s + h)[0], path.poses(s - h)[0]
    dR = (Tp[:3, :3] - Tm[:3, :3]) / (2 * h)
    W = dR @ path.poses(s)[0][:3, :3].T
    return np.r_[(Tp[:3, 3] - Tm[:3, 3]) / (2 * h), W[2, 1], W[0, 2], W[1, 0]]


def test_linear_move_ends_position_and_slerp():
    L = LinearMove(T0, T1)
    P = L.poses([0.0, 1.0])
    assert np.abs(P[0] - T0).max() < 1e-12 and np.abs(P[1] - T1).max() < 1e-12
    s = np.linspace(0, 1, 11)
    P = L.poses(s)
    np.testing.assert_allclose(P[:, :3, 3], T0[:3, 3] + s[:, None] * (T1[:3, 3] - T0[:3, 3]), atol=1e-14)
    total = _angle(T0[:3, :3], T1[:3, :3])
    for si, Ti in zip(s, P):  # slerp: the rotation angle from the start grows linearly
        assert abs(_angle(T0[:3, :3], Ti[:3, :3]) - si * total) < 1e-12
        assert abs(_angle(Ti[:3, :3], T1[:3, :3]) - (1 - si) * total) < 1e-12


@pytest.mark.parametrize("make", [lambda: LinearMove(T0, T1), lambda: ArcMove(T0, T1, T2), lambda: Polyline(np.stack([T0, T1, T2]))])
def test_twist_is_the_derivative(make):
    path = make()
    for s in (0.2, 0.37, 0.8):
        np.testing.assert_allclose(path.twists(s)[0], _fd_twist(path, s), atol=1e-6)


def test_arc_through_three_points():
    A = ArcMove(T0, T1, T2)
    p0, p1, p2 = T0[:3, 3], T1[:3, 3], T2[:3, 3]
    # circumcentre independently: equidistant from the three points, in their plane
    n = np.cross(p1 - p0, p2 - p0)
    M = np.array([2 * (p1 - p0), 2 * (p2 - p0), n])
    rhs = np.array([p1 @ p1 - p0 @ p0, p2 @ p2 - p0 @ p0, n @ p0])
    c = np.linalg.solve(M, rhs)
    s = np.linspace(0, 1, 2001)
    P = A.poses(s)[:, :3, 3]
    rho = np.linalg.norm(p0 - c)
    np.testing.assert_allclose(np.linalg.norm(P - c, axis=1), rho, atol=1e-12)
    assert np.abs(P[0] - p0).max() < 1e-12 and np.abs(P[-1] - p2).max() < 1e-12
    assert np.linalg.norm(P - p1, axis=1).min() < 2 * rho * np.pi / 2000  # passes the middle point
    np.testing.assert_allclose(A.poses(1.0)[0][:3, :3], T2[:3, :3], atol=1e-12)


def test_polyline_waypoints_and_file(tmp_path):
    Ts = np.stack([T0, T1, T2])
    P = Polyline(Ts)
    np.testing.assert_allclose(P.poses([0, 0.5, 1.0]), Ts, atol=1e-12)
    np.testing.assert_array_equal(P.breakpoints, [0.0, 0.5, 1.0])
    np.save(tmp_path / "p.npy", Ts)
    np.savetxt(tmp_path / "p.txt", Ts.reshape(3, 16))
    for f in ("p.npy", "p.txt"):
        np.testing.assert_allclose(path_from_file(tmp_path / f).poses(np.linspace(0, 1, 7)), P.poses(np.linspace(0, 1, 7)), atol=1e-12)


@pytest.mark.parametrize("make", [lambda: LinearMove(T0, T1), lambda: ArcMove(T0, T1, T2), lambda: Polyline(np.stack([T0, T1, T2]))])
def test_ball_encloses_poses_and_twists(make):
    path = make()
    rng = np.random.default_rng(0)
    for lo, hi in ((0.1, 0.2), (0.45, 0.55), (0.9, 1.0)):
        b = path.ball(lo, hi)
        for s in rng.uniform(lo, hi, 20):
            T = path.poses(s)[0]
            tw = path.twists(s)[0]
            # the float evaluation carries its own rounding (~1e-16): allow that much outside the ball
            near = lambda ball, x: float((ball - float(x)).abs_lower()) <= 1e-14
            assert all(near(b.p[i], T[i, 3]) for i in range(3))
            assert all(near(b.R[i, j], T[i, j]) for i in range(3) for j in range(3))
            assert all(near(b.dp[i], tw[i]) for i in range(3))
            assert all(near(b.w[i], tw[3 + i]) for i in range(3))
            assert max(float(x.rad()) for x in b.p) < 1.0  # and the enclosure is not trivially wide


def test_bad_input():
    with pytest.raises(ValueError, match="collinear"):
        ArcMove(T0, pose_from_xyz_rpy([1.5, 0.6, 1.25]), T1)
    with pytest.raises(ValueError, match="s must"):
        LinearMove(T0, T1).poses(1.5)
    with pytest.raises(ValueError, match="T1"):
        LinearMove(T0, np.eye(3))
    with pytest.raises(ValueError, match="Ts"):
        Polyline(T0[None])
