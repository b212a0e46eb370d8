"""Joint limits and 2 pi lifts of the IKS."""

import itertools
import math
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

from transpressor import Transpressor
from transpressor.limits import as_limits, lifts, path_within_limits, within
from transpressor.poses import paper_pose, pose_from_xyz_rpy

PI = math.pi
URDF = Path(__file__).resolve().parents[1] / "urdf" / "transpressor.urdf"
POSE = pose_from_xyz_rpy([1.5, 0.0, 0.5], [0.1, 0.2, 0.3])  # 12 IKS, none with a joint at 0 or pi


def _fk_err(robot, q, T):
    F = robot.fk(q)
    return np.linalg.norm(F[:, :3, 3] - T[:3, 3], axis=1) + np.linalg.norm(F[:, :3, :3] - T[:3, :3], axis=(1, 2))


def _same_mod_2pi(a, b):
    return np.abs(np.mod(a - b + PI, 2 * PI) - PI).max() <= 1e-12


def test_limits_cut_some_iks():
    r = Transpressor()
    full = r.ik(paper_pose())
    lim = np.array([[-PI, PI]] * 6)
    lim[1] = [-0.5, 2.0]  # a shoulder range that keeps some of the 16
    res = r.ik(paper_pose(), limits=lim)
    inside = (full.q[:, 1] >= -0.5) & (full.q[:, 1] <= 2.0)
    assert full.count == 16 and 0 < res.count == inside.sum() < 16
    assert np.array_equal(res.q, full.q[inside]) and np.array_equal(res.solution, np.flatnonzero(inside))
    assert res.labels.tolist() == full.labels[inside].tolist() and res.names == [full.names[i] for i in np.flatnonzero(inside)]
    # The robot's own limits are the default.
    assert Transpressor(limits=lim).ik(paper_pose()).count == res.count


def test_a_range_off_zero_is_reached_by_a_lift_not_dropped():
    r = Transpressor()
    full = r.ik(POSE)
    lim = np.array([[-PI, PI]] * 6)
    lim[0] = [0.0, 2 * PI]  # joint 1 in [0, 2 pi): every IKS has exactly one lift there
    res = r.ik(POSE, limits=lim)
    assert res.count == full.count
    assert np.all((res.q[:, 0] >= 0) & (res.q[:, 0] <= 2 * PI)) and _same_mod_2pi(res.q, full.q[res.solution])
    assert _fk_err(r, res.q, POSE).max() <= 1e-12


def test_lifts_under_2pi_limits_on_axes_4_and_6():
    r = Transpressor()
    full = r.ik(POSE)
    lim = np.array([[-PI, PI]] * 6)
    lim[[3, 5]] = [-2 * PI, 2 * PI]
    res = r.ik(POSE, limits=lim, lifts=True)
    # Independent count: try every k in {-2..2}^6 by brute force.
    K = 2 * PI * np.array(list(itertools.product(range(-2, 3), repeat=6)))
    brute = sum(int(np.all(((q + K) >= lim[:, 0]) & ((q + K) <= lim[:, 1]), axis=1).sum()) for q in full.q)
    assert full.count == 12 and res.count == brute == 4 * full.count
    d = np.abs(res.q[:, None, :] - res.q[None, :, :]).max(axis=2) + 10 * np.eye(res.count)
    assert d.min() > 1e-6, "duplicate lifts"
    assert np.all(within(res.q, lim)) and _fk_err(r, res.q, POSE).max() <= 1e-12
    assert _same_mod_2pi(res.q, full.q[res.solution]) and np.array_equal(np.bincount(res.solution), [4] * 12)
    # The default limits are the URDF's +-2 pi on every joint: 2 lifts per joint, 64 per IKS.
    assert r.ik(POSE, lifts=True).count == 64 * full.count


def test_seed_marks_the_nearest_lift():
    r = Transpressor()
    lim = np.array([[-PI, PI]] * 6)
    lim[[3, 5]] = [-2 * PI, 2 * PI]
    res = r.ik(POSE, limits=lim, lifts=True)
    for m in (0, 7, 30):
        seed = res.q[m] + 0.01
        got = r.ik(POSE, limits=lim, lifts=True, seed=seed)
        assert got.nearest == m == int(np.argmin(np.linalg.norm(res.q - seed, axis=1)))
        # Without lifts the seed picks, per IKS, its nearest lift.
        one = r.ik(POSE, limits=lim, seed=seed)
        assert one.count == 12 and np.allclose(one.q[one.nearest], res.q[m], atol=0)
    assert res.nearest is None


def test_file_limits_are_the_default():
    root = ET.fromstring(URDF.read_text())
    lim = root.find("joint[@name='joint2']/limit")
    lim.set("lower", "-0.5")
    lim.set("upper", "2.0")
    r = Transpressor.from_urdf(ET.tostring(root, encoding="unicode"))
    assert r.limits[1].tolist() == [-0.5, 2.0] and r.limits[0].tolist() == [-2 * PI, 2 * PI]
    full = Transpressor().ik(paper_pose())
    assert r.ik(paper_pose()).count == int(np.sum((full.q[:, 1] >= -0.5) & (full.q[:, 1] <= 2.0)))


def test_continuous_joint_is_not_lifted():
    root = ET.fromstring(URDF.read_text())
    root.find("joint[@name='joint6']").set("type", "continuous")
    r = Transpressor.from_urdf(ET.tostring(root, encoding="unicode"))
    assert np.isinf(r.limits[5]).all()
    Q, row = lifts(np.array([[0.1, -0.2, 0.3, 1.0, -1.0, 2.0]]), r.limits)
    assert len(Q) == 32 and np.all(Q[:, 5] == 2.0)


def test_path_within_limits_is_exact_for_polylines():
    lim = as_limits([[-1, 1]] * 6)
    wp = np.array([[0.0] * 6, [0.9] * 6, [-0.9, 0.9, 0.0, 0.5, -1.0, 1.0]])
    assert path_within_limits(wp, lim)
    s = np.linspace(0, 1, 101)[:, None]
    dense = np.concatenate([a + s * (b - a) for a, b in zip(wp[:-1], wp[1:])])
    assert np.all(within(dense, lim))
    wp[1, 2] = 1.01
    assert not path_within_limits(wp, lim)


def test_bad_limits_and_seeds():
    r = Transpressor()
    with pytest.raises(ValueError, match="shape"):
        r.ik(POSE, limits=[[-1, 1]] * 5)
    with pytest.raises(ValueError, match=r"limits\[2\]: lower"):
        r.ik(POSE, limits=[[-1, 1], [-1, 1], [1, -1], [-1, 1], [-1, 1], [-1, 1]])
    with pytest.raises(ValueError, match="seed"):
        r.ik(POSE, seed=[0.0] * 5)


def test_certified_paths_in_joint_values_and_limits():
    from transpressor.limits import find_path_within_limits
    from transpressor.paths import find_path

    r = Transpressor()
    q = r.ik(paper_pose()).q
    res, W, inside = find_path_within_limits(r, q[4], q[13])
    assert res.status == "certified" and np.array_equal(W, find_path(r, q[4], q[13]).certificate.waypoints)
    s = np.linspace(0, 1, 201)[:, None]
    dense = np.concatenate([a + s * (b - a) for a, b in zip(W[:-1], W[1:])])
    cut = np.full((6, 2), [-PI, PI])
    cut[0, 1] = W[:, 0].max() - 0.01  # joint 1 stops short of the path's far end
    seen = set()
    for lim in (np.full((6, 2), [-2 * PI, 2 * PI]), np.full((6, 2), [-PI, PI]), cut):
        got = find_path_within_limits(Transpressor(limits=lim), q[4], q[13])[2]
        assert got == bool(np.all(within(dense, lim)))  # against a dense sample of the path
        seen.add(got)
    assert inside and seen == {True, False}
    # A robot with a URDF joint map: the same change of solution, in the file's joint values.
    flip = Transpressor(joint_sign=[1, -1, -1, 1, -1, 1], joint_offset=[0, 0.4, -1.3, 0, 2.0, 0])
    qf = flip.from_dh(q[[4, 13]])
    res, Wf, inside = find_path_within_limits(flip, qf[0], qf[1])
    assert res.status == "certified" and np.abs(Wf[0] - qf[0]).max() == 0
    assert np.abs(np.mod(flip.to_dh(Wf) - W + PI, 2 * PI) - PI).max() <= 1e-12
    densef = np.concatenate([a + s * (b - a) for a, b in zip(Wf[:-1], Wf[1:])])
    d = flip.det_jacobian(densef)
    assert np.all(np.sign(d) == np.sign(d[0])) and np.abs(flip.fk(Wf[-1]) - flip.fk(qf[1])).max() <= 1e-12


def test_certifier_takes_a_joint_map_exactly_and_the_path_finder_works_in_joint_values():
    import dataclasses

    from transpressor import Transpressor
    from transpressor.limits import find_path_within_limits
    from transpressor.paths import certify_path, find_path

    sign = np.array([1, -1, 1, 1, 1, 1.0])
    offset = np.array([0, 0.5, 0, 0, 0.25, 0.0])  # dyadic: to_dh is exact here, the same exact path
    mapped = dataclasses.replace(Transpressor(), joint_sign=sign, joint_offset=offset)
    q0 = np.array([0.1, 0.3, 0.2, 0.4, -0.5, 0.0])
    q1 = q0 + np.array([0.2, 0.1, 0.05, 0.1, 0.1, 0.3])
    fp = find_path(mapped, q0, q1)  # in the robot's joint values, certified about the returned floats
    assert fp.status == "certified" and np.array_equal(fp.waypoints[0], q0)
    assert np.array_equal(fp.waypoints[-1], q1) and certify_path(mapped, fp.waypoints).certified
    W = np.stack([q0, q1])
    got, dh = certify_path(mapped, W), certify_path(Transpressor(), mapped.to_dh(W))
    assert got.status == dh.status == "certified" and got.min_abs_det == dh.min_abs_det
    assert dh.lower_bound * (1 - 1e-12) <= got.lower_bound <= dh.lower_bound  # the offset's exact sum costs half an ulp
    assert got.sign == -dh.sign == int(np.sign(mapped.det_jacobian(q0)))  # prod(sign) = -1
    # A crossing path stays a proven zero through the map (the sign change is a property of the motion).
    cross = np.stack([mapped.from_dh(np.array([0.1, 0.3, np.pi / 2 - 0.2, 0.4, -0.5, 0])),
                      mapped.from_dh(np.array([0.1, 0.3, np.pi / 2 + 0.2, 0.4, -0.5, 0]))])
    assert certify_path(mapped, cross).status == "zero"
    result, W, _inside = find_path_within_limits(mapped, q0, q1)
    assert result.status == "certified" and np.array_equal(W[0], q0)
    assert np.array_equal(result.certificate.waypoints, W)  # the certificate is about the returned path
    d = mapped.det_jacobian(np.concatenate([a + np.linspace(0, 1, 200)[:, None] * (b - a) for a, b in zip(W[:-1], W[1:])]))
    assert np.all(np.sign(d) == result.certificate.sign)
