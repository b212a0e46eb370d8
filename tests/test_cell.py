"""Tool and base frames: world/TCP kinematics, the exact IK reduction, oracle agreement."""

import numpy as np
import pinocchio as pin
import pytest
from conftest import random_q
from families import vertical_poses
from oracle import match, multistart_solutions

from transpressor import Transpressor
from transpressor.pinocchio_model import frame_jacobians, frame_placements
from transpressor.poses import pose_from_xyz_rpy

BASE = pose_from_xyz_rpy([0.7, -1.2, 0.4], [0.2, -0.3, 1.1])
TOOL_Z = pose_from_xyz_rpy([0.0, 0.0, 0.35], [0.0, 0.0, 0.4])  # offset along z_E, turned about it
TOOL_OFF = pose_from_xyz_rpy([0.12, -0.2, 0.3], [0.5, 0.25, -0.3])  # off-axis and tilted


def _pose_err(A, B):
    return np.linalg.norm(A[..., :3, 3] - B[..., :3, 3], axis=-1) + np.linalg.norm(A[..., :3, :3] - B[..., :3, :3], axis=(-2, -1))


@pytest.mark.parametrize("tool", [None, TOOL_Z, TOOL_OFF])
@pytest.mark.parametrize("base", [None, BASE])
def test_fk_and_jacobian_in_world_tcp_terms_match_pinocchio(tool, base):
    r = Transpressor(tool=tool, base=base)
    q = random_q(30, 5)
    # Independent: Pinocchio's FK of the generated URDF (world root link, tcp link).
    assert np.abs(r.fk(q) - frame_placements(r.model(), q)).max() <= 1e-12
    expect = Transpressor().fk(q)
    expect = expect if base is None else base @ expect
    expect = expect if tool is None else expect @ tool
    assert np.abs(r.fk(q) - expect).max() <= 1e-12
    J = r.jacobian(q)
    # A finite-difference check of the TCP Jacobian (rows v, omega in world axes).
    h = 1e-6
    for k in range(6):
        dq = np.zeros(6)
        dq[k] = h
        Tp, Tm = r.fk(q + dq), r.fk(q - dq)
        v = (Tp[:, :3, 3] - Tm[:, :3, 3]) / (2 * h)
        Rd = (Tp[:, :3, :3] - Tm[:, :3, :3]) / (2 * h) @ np.swapaxes(r.fk(q)[:, :3, :3], 1, 2)
        w = np.stack([Rd[:, 2, 1], Rd[:, 0, 2], Rd[:, 1, 0]], axis=1)
        assert np.abs(J[:, :3, k] - v).max() < 1e-6 and np.abs(J[:, 3:, k] - w).max() < 1e-6
    assert np.allclose(np.linalg.det(J), r.det_jacobian(q), rtol=1e-9, atol=1e-9)
    assert r.model().model.frames[r.model().tool_frame].name == ("tcp" if tool is not None else "tool0")


def test_cell_fields_are_validated_and_hash_by_value():
    with pytest.raises(ValueError, match="tool"):
        Transpressor(tool=np.eye(3))
    bad = np.eye(4)
    bad[0, 0] = 2.0
    with pytest.raises(ValueError, match="base"):
        Transpressor(base=bad)
    with pytest.raises(ValueError, match="joint_sign"):
        Transpressor(joint_sign=[1, 1, 1, 1, 1, 0.5])
    with pytest.raises(ValueError, match="limits"):
        Transpressor(limits=np.zeros((6, 3)))
    a, b = Transpressor(tool=TOOL_OFF, base=BASE), Transpressor(tool=TOOL_OFF.copy(), base=BASE.copy())
    assert a == b and hash(a) == hash(b) and a.model() is b.model()
    assert a != Transpressor() and a != Transpressor(tool=TOOL_Z, base=BASE)
    assert Transpressor() == Transpressor(3.0, 2.0, 0.5) and hash(Transpressor()) == hash(Transpressor().params)
    assert {a: 1}[b] == 1
    with pytest.raises(ValueError, match="read-only"):
        a.tool[0, 3] = 1.0  # frozen all the way down: the cached model cannot go stale


@pytest.mark.parametrize("tool", [TOOL_Z, TOOL_OFF], ids=["tool_along_zE", "tool_off_axis"])
def test_ik_with_base_and_tool_matches_the_oracle(tool):
    r = Transpressor(tool=tool, base=BASE)
    found = 0
    for k, T in enumerate(r.fk(random_q(3, 40 + int(tool[0, 3] != 0)))):
        res = r.ik(T)
        oracle = multistart_solutions(r, T, starts=1500, seed=k)  # Newton on Pinocchio's world/TCP placements
        assert res.count > 0 and not res.infinite
        pin_err = _pose_err(frame_placements(r.model(), res.q), T)
        assert pin_err.max() <= 1e-12 and res.residuals.max() <= 1e-12
        assert np.abs(res.pose - T).max() <= 1e-9
        assert match(oracle, res.q).all(), "exact solver missed an oracle solution"
        assert match(res.q, oracle).sum() >= res.count - 1
        found += res.count
    assert found >= 12


def test_closed_form_used_only_when_the_reduced_flange_pose_is_in_a_family():
    tool = pose_from_xyz_rpy([0.1, 0.0, 0.3], [0.3, 0.0, 0.0])  # tilted: vertical TCP != vertical flange
    r, bare = Transpressor(tool=tool, base=BASE), Transpressor()
    flange = vertical_poses(4, 3)
    tcp_family = BASE @ flange @ tool  # reduced pose in the Sect. 3.3 family
    tcp_plain = BASE @ vertical_poses(4, 4)  # vertical in T_1 terms, but the tool tilts the flange
    for T, TE in zip(tcp_family, flange):
        res, ref = r.ik(T), bare.ik(TE)
        assert res.method == "analytic" and ref.method == "analytic"
        assert res.count == ref.count and res.residuals.max(initial=0) <= 1e-12
        assert np.abs(np.sort(res.q, axis=0) - np.sort(ref.q, axis=0)).max(initial=0) <= 1e-12
    for T in tcp_plain:
        res = r.ik(T)
        assert res.method == "exact"
        assert res.residuals.max(initial=0) <= 1e-12
    # Same on the batch path, and only the closed-form rows report "analytic".
    methods = [x.method for x in r.ik_batch(np.concatenate([tcp_family, tcp_plain]))]
    assert methods == ["analytic"] * 4 + ["exact"] * 4


def test_default_robot_unchanged():
    r = Transpressor()
    assert r.tool is None and r.base is None and r.limits is None and not r.has_cell
    q = random_q(5, 9)
    from transpressor import dh

    assert np.array_equal(r.fk(q), dh.fk(q, r.table))
    assert r.model().model.nq == 6 and r.model().model.frames[r.model().tool_frame].name == "tool0"


def test_frames_are_in_world_terms_with_a_base():
    r = Transpressor(base=BASE, tool=TOOL_OFF)
    q = random_q(4, 2)
    F = r.frames(q)
    assert np.abs(F - BASE @ Transpressor().frames(q)).max() <= 1e-12
    assert np.abs(F[:, 6] @ TOOL_OFF - r.fk(q)).max() <= 1e-12
    # Pinocchio's joint placements are the DH frames T_i Rz(theta_i): same origins.
    m = r.model()
    d = m.model.createData()
    pin.forwardKinematics(m.model, d, q[0])
    for i in range(6):
        assert np.abs(d.oMi[i + 1].translation - F[0, i, :3, 3]).max() <= 1e-12
    assert np.abs(frame_jacobians(m, q) - r.jacobian(q)).max() == 0.0


def test_ik_iter_of_a_cell_streams_the_world_tcp_solutions():
    robot = Transpressor(tool=pose_from_xyz_rpy([0.05, 0.02, 0.2], [0.1, 0, 0]), base=pose_from_xyz_rpy([1, 0.5, 0], [0, 0, 0.7]))
    Ts = robot.fk(random_q(12, 5))
    whole = robot.ik_batch(Ts)
    streamed = [r for b in robot.ik_iter(Ts, chunk=5) for r in b]
    assert len(streamed) == len(whole) == 12
    for a, b, T in zip(whole, streamed, Ts):
        np.testing.assert_array_equal(a.q, b.q)
        assert b.count >= 1 and np.all(b.residuals <= 1e-12)
        np.testing.assert_allclose(robot.fk(b.q), np.broadcast_to(T, (b.count, 4, 4)), atol=1e-10)
