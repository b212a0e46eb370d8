import math

import numpy as np
import pytest
from conftest import random_designs, random_q
from scipy.spatial.transform import Rotation

from transpressor import Transpressor
from transpressor.dh import wrap_angle


def _dh_step(theta, d, a, alpha):
    """Rz(theta) Tz(d) Tx(a) Rx(alpha) from elementary matrices (independent of dh.py)."""
    Rz = np.eye(4)
    Rz[:3, :3] = Rotation.from_rotvec([0, 0, theta]).as_matrix()
    Tz = np.eye(4)
    Tz[2, 3] = d
    Tx = np.eye(4)
    Tx[0, 3] = a
    Rx = np.eye(4)
    Rx[:3, :3] = Rotation.from_rotvec([alpha, 0, 0]).as_matrix()
    return Rz @ Tz @ Tx @ Rx


def test_fk_matches_elementary_product_of_the_paper_table():
    r = Transpressor(a2=2.5, d4=1.5, a5=0.7, d1=0.4)
    d = [0.4, 0, 0, 1.5, 0, 0]
    a = [0, 2.5, 0, 0, 0.7, 0]
    alpha = [np.pi / 2, 0, -np.pi / 2, np.pi / 2, -np.pi / 2, 0]
    for q in random_q(50, 1):
        T = np.eye(4)
        frames = [T]
        for i in range(6):
            T = T @ _dh_step(q[i], d[i], a[i], alpha[i])
            frames.append(T)
        np.testing.assert_allclose(r.fk(q), T, atol=1e-12)
        np.testing.assert_allclose(r.frames(q), np.array(frames), atol=1e-12)


def test_shapes():
    r = Transpressor()
    assert r.fk(np.zeros(6)).shape == (4, 4)
    assert r.fk(np.zeros((5, 6))).shape == (5, 4, 4)
    assert r.frames(np.zeros(6)).shape == (7, 4, 4)
    assert r.frames(np.zeros((3, 6))).shape == (3, 7, 4, 4)


def test_home_pose_geometry():
    # q = 0: elbow at (a2, 0, d1), wrist point p5 = elbow + d4 z4 with z4 = +z, tool at p5 + a5 x.
    r = Transpressor(a2=3, d4=2, a5=0.5, d1=1)
    fr = r.frames(np.zeros(6))
    np.testing.assert_allclose(fr[2, :3, 3], [3, 0, 1], atol=1e-15)
    np.testing.assert_allclose(fr[4, :3, 3], [3, 0, 3], atol=1e-15)
    np.testing.assert_allclose(fr[6, :3, 3], [3.5, 0, 3], atol=1e-15)


@pytest.mark.parametrize("bad", [np.zeros(5), np.zeros((2, 7)), np.zeros((2, 3, 6)), [np.nan] * 6, [np.inf] * 6])
def test_bad_joint_input(bad):
    with pytest.raises(ValueError):
        Transpressor().fk(bad)


@pytest.mark.parametrize(
    "kw, name",
    [
        ({"a2": 0.0}, "a2"),
        ({"a2": -1.0}, "a2"),
        ({"d4": 0.0}, "d4"),
        ({"a5": -0.1}, "a5"),
        ({"a5": float("nan")}, "a5"),
        ({"d1": float("inf")}, "d1"),
        ({"a2": "3"}, "a2"),
        ({"d4": None}, "d4"),
        ({"a5": True}, "a5"),
    ],
)
def test_bad_parameters_name_the_parameter(kw, name):
    with pytest.raises(ValueError, match=name):
        Transpressor(**kw)


def test_robot_is_immutable_and_hashable():
    r = Transpressor()
    with pytest.raises(AttributeError):
        r.a2 = 1.0  # type: ignore[misc]
    with pytest.raises(ValueError):
        r.table[0, 0] = 1.0
    assert r == Transpressor() and hash(r) == hash(Transpressor())
    assert r != Transpressor(a2=2.0)


def test_remark1_shoulder_flip_reaches_the_same_pose():
    for r in [Transpressor(), *random_designs(5, 7)]:
        q = random_q(500, 3)
        flip = q + np.array([np.pi, 0, 0, np.pi, 0, 0])
        flip[:, 1] = np.pi - q[:, 1]
        flip[:, 2] = np.pi - q[:, 2]
        np.testing.assert_allclose(r.fk(flip), r.fk(q), atol=1e-12)


def test_wrap_angle_range():
    x = np.array([-np.pi, np.pi, 3 * np.pi, -3 * np.pi, 0.1, 7.0])
    w = wrap_angle(x)
    assert np.all(w > -np.pi) and np.all(w <= np.pi)
    np.testing.assert_allclose(np.cos(w), np.cos(x), atol=1e-15)
    np.testing.assert_allclose(np.sin(w), np.sin(x), atol=1e-12)


def test_frames_from_a_start_index_equal_the_full_recomputation():
    """The IK kernel computes the arm's frames once and the wrist's from there: same bits as all six."""
    from transpressor.dh import frames_cs_into, frames_into

    for r in [Transpressor(), *random_designs(3, 5)]:
        for q in random_q(200, 9):
            full = np.empty((7, 4, 4))
            frames_into(q, r.table, full)
            part = np.full((7, 4, 4), np.nan)
            frames_into(q, r.table, part, 3)
            assert np.isnan(part[4:]).all()  # upto: only T_1..T_4 written
            frames_into(q, r.table, part, 6, 3)
            np.testing.assert_array_equal(part, full)
            # frames_cs_into: the same frames, and the cos/sin they were built from (libm's, as math's)
            fcs, cs = np.empty((7, 4, 4)), np.empty((6, 2))
            frames_cs_into(q, r.table, fcs, cs, 2)
            frames_cs_into(q, r.table, fcs, cs, 6, 2)
            np.testing.assert_array_equal(fcs, full)
            np.testing.assert_array_equal(cs, [[math.cos(x), math.sin(x)] for x in q])
        np.testing.assert_allclose(full, r.frames(q), rtol=0, atol=0)
