import functools
import itertools
import json
import math

import numpy as np
import pytest
from click.testing import CliRunner
from PIL import Image
from scipy.spatial.transform import Rotation

from transpressor import Transpressor
from transpressor.cli import main
from transpressor.cusp import cusp_report, format_report
from transpressor.paths import certify_path
from transpressor.poses import paper_pose

R = Transpressor()
FACTOR_NAMES = ("c3", "B")


@functools.lru_cache
def _generic_pose(count: int) -> np.ndarray:
    """FK of seeded random joints: the first pose whose exact IKS count is ``count``."""
    Q = np.random.default_rng(0).uniform(-np.pi, np.pi, (40, 6))
    for T, res in zip(R.fk(Q), R.ik_batch(R.fk(Q), method="exact")):
        if res.count == count and not res.infinite:
            return T
    raise AssertionError(f"no pose with {count} IKS in the sample")


@pytest.fixture(scope="module")
def generic():
    """Reports of two generic poses, computed once: ``{n: (T, report)}``."""
    out = {}
    for n in (8, 12):
        T = _generic_pose(n)
        out[n] = (T, cusp_report(R, T))
    return out


def _wrapped(d):
    return np.mod(np.asarray(d) + np.pi, 2 * np.pi) - np.pi


def _check_path_independently(W, sign):
    """Dense sampling (not the certifier): det J keeps its sign along every segment."""
    t = np.linspace(0, 1, 2001)[:, None]
    for a, b in zip(W[:-1], W[1:]):
        assert np.all(np.sign(R.det_jacobian(a + t * (b - a))) == sign)


@pytest.mark.parametrize("n", [8, 12])
def test_generic_pose_classes_paths_and_impossibility(generic, n):
    T, rep = generic[n]
    sols = rep["solutions"]
    assert rep["count"] == len(sols) == n and not rep["infinite"] and rep["singular"] == []
    Q = np.array([s["q"] for s in sols])
    np.testing.assert_allclose(R.fk(Q), np.broadcast_to(T, (n, 4, 4)), atol=1e-9)  # they solve the pose
    c3, b = R.det_factors(Q)
    signs = np.sign(np.column_stack([c3, b])).astype(int)
    # n/4 IKS in each of the 4 classes, a class being one sign pair of (c3, B)
    assert sorted(len(m) for m in rep["aspects"].values()) == [n // 4] * 4
    for k, members in rep["aspects"].items():
        assert {tuple(signs[i]) for i in members} == {tuple(rep["aspect_signs"][k])}
    assert sorted(itertools.chain(*rep["aspects"].values())) == list(range(n))
    pairs = rep["pairs"]
    assert [(p["i"], p["j"]) for p in pairs] == list(itertools.combinations(range(n), 2))
    for p in pairs:
        differ = [f for f, si, sj in zip(FACTOR_NAMES, signs[p["i"]], signs[p["j"]]) if si != sj]
        if differ:
            assert p["kind"] == "cross_class" and p["status"] == "impossible" and p["factors"] == differ
            continue
        assert p["kind"] == "same_class" and p["factors"] == []
        assert p["status"] == "certified", p  # today's find_path joins these; not_found would be reported as such
        W = np.array(p["waypoints"])
        np.testing.assert_allclose(W[0], Q[p["i"]])
        np.testing.assert_allclose(_wrapped(W[-1] - Q[p["j"]]), 0, atol=1e-12)
        cert = certify_path(R, W)
        assert cert.certified and cert.lower_bound == pytest.approx(p["min_abs_det"]) and p["min_abs_det"] > 0
        _check_path_independently(W, np.sign(R.det_jacobian(Q[p["i"]])))
    s = rep["summary"]
    assert s["same_class"] == s["certified"] == 4 * math.comb(n // 4, 2)
    assert s["cross_class"] == s["impossible"] == math.comb(n, 2) - s["same_class"]
    assert rep["table1"] is None  # the paper's names exist only for its pose family
    text = format_report(rep)
    assert f"{n} IKS of the pose" in text and f"{s['certified']} of {s['same_class']} joined" in text
    assert all(p["reason"] in text for p in pairs if p["kind"] == "same_class")
    json.dumps(rep, allow_nan=False)


def test_paper_pose_still_16_in_4_classes_of_4():
    rep = cusp_report(R)  # default: the paper's pose at sqrt(5)
    np.testing.assert_allclose(rep["pose"], paper_pose(math.sqrt(5.0)))
    assert rep["count"] == 16 and "paper's pose (Eq. 1)" in rep["pose_label"]
    assert sorted(len(m) for m in rep["aspects"].values()) == [4, 4, 4, 4]
    assert rep["table1"]["certified"] and rep["table1"]["lower_bound"] > 0
    s = rep["summary"]
    assert (s["same_class"], s["certified"], s["cross_class"], s["impossible"]) == (24, 24, 96, 96)


def test_pairs_the_search_does_not_join_are_reported_as_not_found(monkeypatch, tmp_path):
    import transpressor.cusp as cusp_mod
    from transpressor.paths import PathResult, find_path

    def give_up_on_same_class(robot, qa, qb, limits=None):
        sa, sb = np.sign(np.column_stack(robot.det_factors(np.stack([qa, qb]))))
        if np.array_equal(sa, sb) and sa[1] > 0:  # the same class, one with B > 0
            # a failed attempt: a linear path through a singularity, with its (uncertified) certificate
            return PathResult("not_found", "search gave up", certify_path(robot, np.stack([qa, qa + np.pi])))
        return find_path(robot, qa, qb, limits=limits)

    monkeypatch.setattr(cusp_mod, "find_path", give_up_on_same_class)
    rep = cusp_report(R, _generic_pose(8))
    lost = [p for p in rep["pairs"] if p["status"] == "not_found"]
    assert lost and all(p["kind"] == "same_class" and p["min_abs_det"] is None for p in lost)
    assert rep["summary"]["not_found"] == len(lost)
    assert rep["summary"]["certified"] == rep["summary"]["same_class"] - len(lost)
    assert f"{len(lost)} not found" in format_report(rep)
    json.dumps(rep, allow_nan=False)
    cusp_mod.plot_paths(R, rep, tmp_path / "p.png")
    assert _is_png(tmp_path / "p.png")


def test_near_singular_iks_are_reported_and_never_joined():
    # theta3 = pi/2: elbow stretched, c3 = 0 at the IKS of this pose. The pose is rounded,
    # and at a fold the IKS are only determined to ~sqrt(rounding) (about 1e-9 in theta3), so
    # take the first of a few such poses whose IKS all fall within SINGULAR_TOL of c3 = 0.
    from transpressor.singularity import SINGULAR_TOL

    rng = np.random.default_rng(3)
    for _ in range(40):
        q = rng.uniform(-np.pi, np.pi, 6)
        q[2] = np.pi / 2
        T = R.fk(q)
        Q = R.ik(T).q
        if len(Q) and np.all(np.abs(np.cos(Q[:, 2])) <= SINGULAR_TOL):
            break
    else:
        pytest.fail("no theta3 = pi/2 pose with all IKS within SINGULAR_TOL of c3 = 0")
    rep = cusp_report(R, T)
    Q = np.array([s["q"] for s in rep["solutions"]]).reshape(-1, 6)
    assert len(Q) >= 1 and np.all(np.abs(np.cos(Q[:, 2])) <= SINGULAR_TOL)
    assert rep["singular"] == list(range(len(Q))) and rep["aspects"] == {}
    assert all(s["aspect"] is None and s["signs"][0] == 0 for s in rep["solutions"])
    for p in rep["pairs"]:
        assert p["kind"] == "singular_end" and p["status"] == "not_found" and "near-singular" in p["reason"]
    assert "near-singular" in format_report(rep)


def test_unreachable_and_continuum_poses():
    far = np.eye(4)
    far[:3, 3] = (10, 0, 0)
    rep = cusp_report(R, far)
    assert rep["count"] == 0 and rep["pairs"] == [] and rep["aspects"] == {} and not rep["infinite"]
    assert "unreachable" in format_report(rep)
    axis = np.eye(4)
    axis[2, 3] = 1.0  # vertical z_E on the z1 axis: theta1 and theta6 trade off freely
    rep = cusp_report(R, axis)
    assert rep["infinite"] and rep["count"] == 0 and rep["pairs"] == []
    assert "continuum" in format_report(rep)


def test_bad_pose_is_a_value_error():
    with pytest.raises(ValueError, match="paper_pose"):
        cusp_report(R, 2.1)
    with pytest.raises(ValueError, match="rotation"):
        bad = np.eye(4)
        bad[0, 1] = 0.5
        cusp_report(R, bad)


# ----------------------------------------------------------------------------- CLI


def _cli(*args):
    return CliRunner().invoke(main, ["cusp", *map(str, args)])


def _is_png(path):
    with Image.open(path) as im:
        im.verify()
        return im.format == "PNG" and im.size[0] > 0


def test_cli_matrix_json_and_plot_match_the_python_report(generic, tmp_path):
    T, rep = generic[8]
    png = tmp_path / "paths.png"
    out = _cli("--matrix", *T.ravel(), "--json", "--plot", png)
    assert out.exit_code == 0, out.output
    assert "NaN" not in out.stdout and "Infinity" not in out.stdout
    assert json.loads(out.stdout) == json.loads(json.dumps(rep))
    assert _is_png(png)


def test_cli_xyz_rpy():
    T = _generic_pose(4)
    rpy = Rotation.from_matrix(T[:3, :3]).as_euler("xyz")
    out = _cli("--xyz", *(f"{v:.17g}" for v in T[:3, 3]), "--rpy", *(f"{v:.17g}" for v in rpy))
    assert out.exit_code == 0, out.output
    assert "4 IKS of the pose" in out.stdout and "cross-class pairs: 6 of 6 certified impossible" in out.stdout
    assert f"p_E = ({T[0, 3]:.6g}, {T[1, 3]:.6g}, {T[2, 3]:.6g})" in out.stdout  # the report states the pose
    for text in (out.output, _cli("--help").output):
        assert "endeffectorpose" not in text and "paper pose" not in text  # plain words, no LaTeX labels


def test_cli_file_with_index(tmp_path):
    far = np.eye(4)
    far[:3, 3] = (10, 0, 0)
    f = tmp_path / "poses.npy"
    np.save(f, np.stack([far, _generic_pose(4)]))
    out = _cli("--file", f, "--index", 1)
    assert out.exit_code == 0, out.output
    assert "pose 1 of 2" in out.stdout and "4 IKS of the pose" in out.stdout
    out = _cli("--file", f)  # default --index 0: the unreachable one
    assert out.exit_code == 0 and "pose 0 of 2" in out.stdout and "0 IKS" in out.stdout
    out = _cli("--file", f, "--index", 2)
    assert out.exit_code != 0 and "--index" in out.output and "Traceback" not in out.output


def test_cli_unreachable_pose_plot_and_json(tmp_path):
    png = tmp_path / "none.png"
    out = _cli("--xyz", 10, 0, 0, "--plot", png)
    assert out.exit_code == 0, out.output
    assert "0 IKS of the pose: it is unreachable" in out.stdout and _is_png(png)
    data = json.loads(_cli("--xyz", 10, 0, 0, "--json").stdout)
    assert data["count"] == 0 and data["solutions"] == [] and data["pairs"] == []


def test_pairs_report_whether_the_certified_path_stays_inside_the_joint_limits():
    import dataclasses

    from transpressor.limits import path_within_limits

    # every IKS is wrapped to (-pi, pi], so all stay; a path whose joint crosses +-pi leaves
    tight = np.array([[-np.pi - 1e-9, np.pi + 1e-9]] * 6)
    robot = dataclasses.replace(R, limits=tight)
    T = _generic_pose(8)
    rep = cusp_report(robot, T)
    certified = [p for p in rep["pairs"] if p["status"] == "certified"]
    assert certified
    for p in certified:
        assert p["within_limits"] == path_within_limits(np.array(p["waypoints"]), tight)
    assert rep["summary"]["outside_limits"] == sum(not p["within_limits"] for p in certified)
    free = cusp_report(R, T)
    assert all(p["within_limits"] for p in free["pairs"] if p["status"] == "certified")
