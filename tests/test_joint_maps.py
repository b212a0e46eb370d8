"""One joint convention everywhere (issue 25): a URDF whose joints have offsets and flipped axes.

ik, cusp, view's scene data, find_path, track and plan of ``Transpressor.from_urdf`` speak the
file's joint values, number the IKS the same way, and their FK (Pinocchio on the file itself)
is the pose. DH angles appear only as ``q_dh``.
"""

import dataclasses
import json
import xml.etree.ElementTree as ET

import numpy as np
import pytest
from click.testing import CliRunner
from motion_cases import Q_8_TO_4, bisect_count
from scipy.spatial.transform import Rotation
from test_urdf_import import URDF, _add_base, _add_tool, _flip, _get, _joints, _pin_fk, _set

from transpressor import Transpressor
from transpressor.cli import main
from transpressor.motion import LinearMove, plan, track
from transpressor.paths import certify_path, find_path
from transpressor.poses import pose_from_xyz_rpy

TIP = "my_tcp"
TOOL = pose_from_xyz_rpy([0.02, -0.05, 0.2], [0.1, 0.25, -0.3])
BASE = pose_from_xyz_rpy([0.3, 0.2, 0.5], [0.0, 0.1, 0.4])
FLIPS = {2: 0.4, 3: -1.3, 5: 2.0}  # joint -> offset, axis turned to -z: theta = offset - q
TURNS = {1: 0.7, 4: -0.35, 6: 1.1}  # joint -> offset, axis kept: theta = q + offset


def _turn(xml: str, i: int, offset: float) -> str:
    """Joint ``i`` turning from an origin turned by ``Rz(offset)`` (axis kept): ``q_new = q_old - offset``."""
    root = ET.fromstring(xml)
    j = _joints(root)[f"joint{i}"]
    R = np.eye(4)
    R[:3, :3] = Rotation.from_euler("z", offset).as_matrix()
    _set(j, _get(j) @ R)
    return ET.tostring(root, encoding="unicode")


def _pose_error(F: np.ndarray, T: np.ndarray) -> np.ndarray:
    T = np.broadcast_to(T, F.shape)
    return np.linalg.norm(F[:, :3, 3] - T[:, :3, 3], axis=1) + np.linalg.norm(F[:, :3, :3] - T[:, :3, :3], axis=(1, 2))


@pytest.fixture(scope="module")
def urdf(tmp_path_factory):
    xml = URDF.read_text()
    for i, off in FLIPS.items():
        xml = _flip(xml, i, off)
    for i, off in TURNS.items():
        xml = _turn(xml, i, off)
    xml = _add_base(_add_tool(xml, TOOL), BASE)
    path = tmp_path_factory.mktemp("jointmap") / "mapped.urdf"
    path.write_text(xml)
    return path


@pytest.fixture(scope="module")
def robot(urdf):
    r = Transpressor.from_urdf(urdf, tip_link=TIP)
    # the file's convention really differs from the DH one: signs and offsets on every joint
    np.testing.assert_array_equal(r.joint_sign, [1, -1, -1, 1, -1, 1])
    np.testing.assert_allclose(r.joint_offset, [0.7, 0.4, -1.3, -0.35, 2.0, 1.1], atol=1e-9)
    return r


@pytest.fixture(scope="module")
def pose(robot):
    q = robot.from_dh(np.array([0.4, -0.9, 0.6, 1.1, -0.7, 0.3]))
    return robot.fk(q)


def _cli(*args):
    out = CliRunner().invoke(main, [str(a) for a in args])
    assert out.exit_code == 0, out.output
    return out.output


def _matrix(T):
    return ["--matrix", *[repr(float(v)) for v in np.asarray(T).ravel()]]


def test_ik_cusp_view_give_the_same_joint_values_in_the_same_order(robot, urdf, pose):
    from transpressor.cusp import cusp_report
    from viz.scene import show_solutions

    res = robot.ik(pose)
    assert res.count >= 4
    # FK of the returned joint values, by Pinocchio on the file itself, is the pose
    assert _pose_error(_pin_fk(urdf.read_text(), TIP, res.q), pose).max() <= 1e-12
    rep = cusp_report(robot, pose)
    assert rep["count"] == res.count
    sols = rep["solutions"]
    np.testing.assert_array_equal([s["q"] for s in sols], res.q)  # same values, same numbering
    np.testing.assert_allclose([s["q_dh"] for s in sols], robot.to_dh(res.q), rtol=0, atol=0)
    assert "URDF" in rep["convention"] and rep["robot"]["joint_sign"] == list(robot.joint_sign)
    view = show_solutions(robot, pose)
    np.testing.assert_array_equal([s["q"] for s in view.meta["solutions"]], res.q)
    np.testing.assert_array_equal(view.q, res.q)
    # the aspects and det J are those of the joint values (det J gains prod(sign) = -1)
    assert [s["aspect"] for s in sols] == [int(a) if a >= 0 else None for a in res.aspects]
    np.testing.assert_allclose([s["det_J"] for s in sols], -Transpressor(*robot.params).det_jacobian(robot.to_dh(res.q)))
    # every certified pair: the waypoints are joint values from q_i to a 2 pi lift of q_j, proven as they are
    done = [p for p in rep["pairs"] if p["status"] == "certified"]
    assert done
    for p in done:
        W = np.array(p["waypoints"])
        assert np.array_equal(W[0], res.q[p["i"]])
        k = (W[-1] - res.q[p["j"]]) / (2 * np.pi)
        assert np.abs(k - np.round(k)).max() <= 1e-12
        assert certify_path(robot, W).certified
        assert _pose_error(_pin_fk(urdf.read_text(), TIP, W[[-1]]), pose).max() <= 1e-12


def test_find_path_takes_and_returns_joint_values(robot, urdf, pose):
    res = robot.ik(pose)
    a = res.aspects
    i, j = next((i, j) for i in range(res.count) for j in range(i + 1, res.count) if a[i] == a[j] >= 0)
    p = find_path(robot, res.q[i], res.q[j], limits=robot.joint_limits)
    assert p.status == "certified"
    W = p.waypoints
    assert np.array_equal(W[0], res.q[i])
    assert np.array_equal(W[-1], res.q[j] + 2 * np.pi * np.round((W[-1] - res.q[j]) / (2 * np.pi)))  # an exact lift
    c = certify_path(robot, W)
    assert c.certified and c.sign == p.certificate.sign
    # an independent look along the path: det J (the file's Jacobian through Pinocchio) keeps its sign
    dense = np.concatenate([u + np.linspace(0, 1, 60)[:, None] * (v - u) for u, v in zip(W[:-1], W[1:])])
    d = np.linalg.det(robot.jacobian(dense[::7]))
    assert np.all(np.sign(d) == c.sign)
    # across aspects: impossible, and said in the joint values' own terms
    k = next(k for k in range(res.count) if a[k] != a[i] and a[k] >= 0)
    assert find_path(robot, res.q[i], res.q[k]).status == "impossible"


def test_cli_ik_and_cusp_tables_and_json_agree(robot, urdf, pose):
    res = robot.ik(pose)
    ik_json = json.loads(_cli("ik", "--urdf", urdf, "--tip", TIP, *_matrix(pose), "--json"))
    cusp_json = json.loads(_cli("cusp", "--urdf", urdf, "--tip", TIP, *_matrix(pose), "--json"))
    ik_sols, cusp_sols = ik_json["poses"][0]["solutions"], cusp_json["solutions"]
    assert len(ik_sols) == len(cusp_sols) == res.count
    for a, b, q in zip(ik_sols, cusp_sols, res.q):
        np.testing.assert_allclose(a["q"], q, rtol=0, atol=1e-15)  # JSON round trip of floats is exact
        assert a["q"] == b["q"] and a["q_dh"] == b["q_dh"] and a["aspect"] == b["aspect"]
        np.testing.assert_allclose(a["q_dh"], robot.to_dh(q), rtol=0, atol=0)
    assert ik_json["robot"] == cusp_json["robot"] and ik_json["robot"]["joint_offset"] is not None
    # the tables: headed by the convention, q1..q6 columns, rows numbered alike
    for cmd, skip in (("ik", 1), ("cusp", 2)):  # cusp's rows: "#  aspect  q1..q6"
        out = _cli(cmd, "--urdf", urdf, "--tip", TIP, *_matrix(pose))
        assert "joint values q1..q6 (rad) of the URDF" in out and "theta1" not in out and "DH angles" not in out.split("URDF")[0]
        lines = out.splitlines()
        head = next(k for k, line in enumerate(lines) if line.split()[:1] == ["#"])
        assert lines[head].split()[skip : skip + 6] == ["q1", "q2", "q3", "q4", "q5", "q6"]
        assert lines[head - 1].startswith("joint values q1..q6 (rad) of the URDF")  # the convention heads the table
        rows = {}
        for line in lines[head + 1 : head + 1 + res.count]:
            parts = line.split()
            rows[int(parts[0])] = [float(v) for v in parts[skip : skip + 6]]
        assert sorted(rows) == list(range(res.count))
        np.testing.assert_allclose([rows[k] for k in range(res.count)], res.q, atol=6e-5)
    assert "note:" not in CliRunner().invoke(main, ["cusp", "--urdf", str(urdf), "--tip", TIP, *_matrix(pose)]).output


@pytest.fixture(scope="module")
def move(robot):
    # the 8 -> 4 IKS move of the motion tests, now as the file's joint values
    qa, qb = robot.from_dh(np.array(Q_8_TO_4))
    return LinearMove(robot.fk(qa), robot.fk(qb))


@pytest.fixture(scope="module")
def tracking(robot, move):
    return track(robot, move, samples=41, certify=False)


def test_track_runs_in_the_files_joint_values(robot, urdf, move, tracking):
    counts = [robot.ik(move.poses(s)[0], method="exact").count for s in (0.0, 1.0)]
    assert counts == [8, 4]
    xml = urdf.read_text()
    for br in tracking.branches:
        assert _pose_error(_pin_fk(xml, TIP, br.q[::5]), move.poses(br.s[::5])).max() <= 1e-10
    # the start branches are ik's solutions at s = 0, in ik's order
    starts = [b.q[0] for b in tracking.branches if b.s_start == 0.0]
    np.testing.assert_array_equal(starts, robot.ik(move.poses(0.0)[0], method="exact").q)
    assert len(tracking.folds) == 2
    s_fold = bisect_count(robot, move, 0.5, 1.0)
    assert all(abs(f.s - s_fold) < 1e-7 for f in tracking.folds)
    out = tracking.to_dict()
    np.testing.assert_array_equal(out["branches"][0]["q"], tracking.branches[0].q)


def test_track_matches_the_dh_tracking_of_the_same_cell(robot, move, tracking):
    """The same cell without its joint map (DH joint values, the tracker as it ran before): the
    same curves, mapped by theta = sign q + offset."""
    bare = dataclasses.replace(robot, joint_sign=None, joint_offset=None, source=None, limits=None)
    dh = track(bare, move, samples=41, certify=False)
    assert len(dh.branches) == len(tracking.branches) and [f.s for f in dh.folds] == [f.s for f in tracking.folds]
    for br in tracking.branches:
        th = robot.to_dh(br.q)
        hits = [b for b in dh.branches if np.array_equal(b.s, br.s)
                and np.abs(np.mod(b.q - th + np.pi, 2 * np.pi) - np.pi).max() <= 1e-9]
        assert len(hits) == 1


def test_step_certificates_take_the_map_exactly(robot, tracking):
    from transpressor.motion.stepcert import certify_step

    arm, path = tracking.robot, tracking.path  # the file's joint map, without tool and base
    assert arm.joint_sign is not None and arm.tool is None
    br = tracking.branches[0]
    for k in (0, 7):
        assert certify_step(arm, path, br.s[k], br.s[k + 1], br.q[k], br.q[k + 1]).certified
    # the same joint values read as DH angles are no branch of this path: refused, not certified
    bare = dataclasses.replace(arm, joint_sign=None, joint_offset=None, source=None, limits=None)
    assert not certify_step(bare, path, br.s[0], br.s[1], br.q[0], br.q[1]).certified
    # two different IKS are not one branch
    other = tracking.branches[1]
    assert not certify_step(arm, path, br.s[0], br.s[1], br.q[0], other.q[1]).certified


def test_plan_in_joint_values_with_a_certified_change_of_solution(robot, urdf, move, tracking):
    xml = urdf.read_text()
    ik0 = robot.ik(move.poses(0.0)[0], method="exact")
    ended = [i for i, b in enumerate(tracking.branches) if b.s_start == 0.0 and b.end == "fold"]
    assert len(ended) == 4
    plans = {i: plan(robot, move, start=tracking.branches[i].q[0], tracking=tracking) for i in ended}
    # one of them has its only change inside the +-2 pi limits blocked (so has the DH arm: the limits, not the map)
    good = [i for i, P in plans.items() if P.feasible]
    assert len(good) >= 3, [P.reason for P in plans.values()]
    start = tracking.branches[good[0]].q[0]
    assert any(np.array_equal(start, q) for q in ik0.q)
    P = plans[good[0]]
    re = [seg for seg in P.segments if seg.kind == "reconfigure"]
    assert re
    for seg in P.segments:
        if seg.kind == "follow":
            assert _pose_error(_pin_fk(xml, TIP, seg.q[::4]), move.poses(seg.s[::4])).max() <= 1e-10
        else:
            assert certify_path(robot, seg.q).certified  # proven about the returned joint values
            F = _pin_fk(xml, TIP, seg.q[[0, -1]])
            assert _pose_error(F, move.poses(seg.s[0])[0]).max() <= 1e-10
    np.testing.assert_array_equal(P.trajectory[0], start)


def test_cli_track_and_plan_accept_the_urdf(robot, urdf):
    qa, qb = robot.from_dh(np.array(Q_8_TO_4))
    ends = []
    for q in (qa, qb):
        T = robot.fk(q)
        ends.append([*T[:3, 3], *Rotation.from_matrix(T[:3, :3]).as_euler("xyz")])
    args = ["--urdf", urdf, "--tip", TIP, "--start", *ends[0], "--end", *ends[1], "--samples", 21, "--no-certify"]
    tr = json.loads(_cli("track", *args, "--json"))
    assert tr["convention"].startswith("joint values q1..q6 (rad) of the URDF")
    start = pose_from_xyz_rpy(ends[0][:3], ends[0][3:])
    ik_json = json.loads(_cli("ik", "--urdf", urdf, "--tip", TIP, *_matrix(start), "--method", "exact", "--json"))
    first = [b["q"][0] for b in tr["branches"] if b["s"][0] == 0.0]
    assert first == [s["q"] for s in ik_json["poses"][0]["solutions"]]
    out = CliRunner().invoke(main, ["plan", *[str(a) for a in args], "--json"])
    assert "not supported" not in out.output and out.exit_code in (0, 1), out.output
    P = json.loads(out.output)
    assert P["convention"] == tr["convention"]
    assert P["segments"] and P["segments"][0]["q"][0] in first


@pytest.mark.slow
def test_certified_tracking_in_joint_values(robot, move):
    """The step certificates with the map taken exactly prove what the DH tracking of the same
    cell proves: the same steps, all but the few next to the folds (about 2 min of CPU)."""
    tr = track(robot, move, samples=41, certify=True)
    bare = dataclasses.replace(robot, joint_sign=None, joint_offset=None, source=None, limits=None)
    dh = track(bare, move, samples=41, certify=True)
    assert tr.certified_fraction == dh.certified_fraction > 0.999
    for br in tr.branches:
        th = robot.to_dh(br.q)
        twin = next(b for b in dh.branches if np.array_equal(b.s, br.s)
                    and np.abs(np.mod(b.q - th + np.pi, 2 * np.pi) - np.pi).max() <= 1e-9)
        np.testing.assert_array_equal(br.step_certified, twin.step_certified)
        assert br.step_certified[: len(br.step_certified) // 2].all()  # far from the folds: every step
