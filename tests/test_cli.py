import json

import numpy as np
from click.testing import CliRunner

from transpressor import Transpressor
from transpressor.cli import main
from transpressor.poses import paper_pose


def _run(*args):
    return CliRunner().invoke(main, list(args))


def test_help_lists_commands():
    out = _run("--help")
    assert out.exit_code == 0
    for cmd in ("ik", "urdf", "info", "demo"):
        assert cmd in out.output


def test_help_summaries_are_whole_sentences_at_80_columns():
    out = CliRunner().invoke(main, ["--help"], terminal_width=80)
    listing = out.output.split("Commands:")[1]
    assert "..." not in listing  # no summary cut mid-phrase
    for name, cmd in main.commands.items():
        first = cmd.get_short_help_str(limit=10_000)
        assert first.endswith((".", ")")) and not first.endswith(("Sect.", "e.g.", "i.e.")), (name, first)  # a whole sentence
        words = " ".join(listing.split())
        assert f"{name} {first}" in words, name


def test_ik_json_paper_pose_matches_python_api():
    out = _run("ik", "--json")  # default pose: the paper's, p_Ez = sqrt(5)
    assert out.exit_code == 0, out.output
    data = json.loads(out.output)
    assert set(data) == {"robot", "poses"} and len(data["poses"]) == 1  # one shape for one pose and many
    rec = data["poses"][0]
    assert rec["count"] == 16
    robot = Transpressor()
    ref = robot.ik(paper_pose())
    np.testing.assert_allclose([s["q"] for s in rec["solutions"]], ref.q)
    assert [s["paper_name"] for s in rec["solutions"]] == ref.paper_names
    # det J from Pinocchio's Jacobian (independent of the closed form behind det_J)
    np.testing.assert_allclose([s["det_J"] for s in rec["solutions"]], [np.linalg.det(robot.jacobian(q)) for q in ref.q], atol=1e-9)
    for s in rec["solutions"]:
        # the general labels and the paper's name are separate fields; the labels never use the
        # paper's words, so one record cannot say "elbow up" and "elbow down" at once
        assert not any(w in s["labels"] for w in ("elbow up", "elbow down", "front", "back", "left", "right"))
        assert s["aspect"] in (0, 1, 2, 3) and s["labels"].endswith(f"aspect {s['aspect']} (c3{'+' if s['signs'][0] > 0 else '-'} B{'+' if s['signs'][1] > 0 else '-'})")
    # ik --json and cusp --json share the per-solution record
    cusp = json.loads(_run("cusp", "--json").output)
    shared = ("q", "residual", "det_J", "aspect", "signs", "shoulder", "elbow", "labels", "paper_name")
    assert [{k: s[k] for k in shared} for s in cusp["solutions"]] == [{k: s[k] for k in shared} for s in rec["solutions"]]


def test_ik_json_of_several_poses_has_the_same_shape(tmp_path):
    f = tmp_path / "two.npy"
    np.save(f, np.stack([paper_pose(), paper_pose(2.0)]))
    data = json.loads(_run("ik", "--json", "--file", str(f)).output)
    assert set(data) == {"robot", "poses"} and len(data["poses"]) == 2 and data["poses"][0]["count"] == 16


def test_ik_xyz_rpy_and_matrix_agree():
    r = Transpressor()
    T = r.fk(np.array([0.3, 0.5, 0.7, -0.4, 1.1, 0.2]))
    out_m = json.loads(_run("ik", "--json", "--matrix", *map(str, T.ravel())).output)
    assert out_m["poses"][0]["count"] >= 4
    out_x = _run("ik", "--xyz", "1", "1", "1", "--rpy", "0.1", "0.2", "0.3")
    assert out_x.exit_code == 0 and "solution(s)" in out_x.output


def test_ik_from_file(tmp_path):
    r = Transpressor()
    Ts = r.fk(np.random.default_rng(0).uniform(-3, 3, (3, 6)))
    f = tmp_path / "poses.npy"
    np.save(f, Ts)
    data = json.loads(_run("ik", "--json", "--file", str(f)).output)
    assert len(data["poses"]) == 3 and all(d["count"] == r.ik(T).count for d, T in zip(data["poses"], Ts))


def test_unreachable_pose_prints_zero_solutions():
    out = _run("ik", "--xyz", "10", "0", "0")
    assert out.exit_code == 0 and "0 solution(s)" in out.output


def test_vertical_pose_on_the_axis_out_of_reach_is_zero_not_a_continuum():
    """Issue 12: z_E = z1 on the axis above the reach (and at the base) has no IKS."""
    for z in ("6", "0"):
        out = _run("ik", "--xyz", "0", "0", z)
        assert out.exit_code == 0 and "0 solution(s)" in out.output and "infinitely" not in out.output, out.output
    out = _run("ik", "--xyz", "0", "0", "3")
    assert out.exit_code == 0 and "infinitely many" in out.output


def test_bad_input_gives_a_message_not_a_traceback():
    out = _run("ik", "--matrix", *(["1"] * 12 + ["0", "0", "0", "1"]))
    assert out.exit_code != 0 and "rotation" in out.output and "Traceback" not in out.output
    out = _run("info", "--a5", "-1")
    assert out.exit_code != 0 and "a5" in out.output
    out = _run("ik", "--xyz", "1", "1", "1", "--paper-pose", "2")
    assert out.exit_code != 0 and "only one" in out.output


def test_demo_writes_urdf_and_solves_the_paper_pose(tmp_path):
    out = _run("demo", "--out", str(tmp_path))
    assert out.exit_code == 0, out.output
    assert "16 solution(s)" in out.output
    assert "http" not in out.output  # no live URL without --serve: the server ends with the command
    assert (tmp_path / "transpressor.urdf").read_text() == Transpressor().urdf()
