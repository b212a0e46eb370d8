"""`transpressor track` / `transpressor plan` on the command line."""

import json

import numpy as np
from click.testing import CliRunner
from scipy.spatial.transform import Rotation

from motion_cases import Q_8_TO_4, ROBOT
from transpressor.cli import main


def _xyzrpy(q):
    T = ROBOT.fk(q)
    return [f"{v:.10f}" for v in np.r_[T[:3, 3], Rotation.from_matrix(T[:3, :3]).as_euler("xyz")]]


ARGS = ["--start", *_xyzrpy(Q_8_TO_4[0]), "--end", *_xyzrpy(Q_8_TO_4[1]), "--samples", "11", "--no-certify"]


def test_track_json_shape(tmp_path):
    out = CliRunner().invoke(main, ["track", *ARGS, "--json", "--plot", str(tmp_path / "t.png")])
    assert out.exit_code == 0, out.output
    d = json.loads(out.stdout)
    assert set(d) == {"convention", "s", "branches", "folds"} and len(d["branches"]) == 8 and len(d["folds"]) == 2
    assert all(set(b) == {"aspect", "s", "q", "start", "end", "certified"} for b in d["branches"])
    assert (tmp_path / "t.png").stat().st_size > 10_000


def test_plan_writes_the_trajectory(tmp_path):
    out = CliRunner().invoke(main, ["plan", *ARGS, "-o", str(tmp_path / "traj.npy")])
    assert out.exit_code == 0, out.output
    assert "feasible" in out.stdout
    Q = np.load(tmp_path / "traj.npy")
    assert Q.ndim == 2 and Q.shape[1] == 6 and len(Q) >= 11


def test_bad_path_options():
    out = CliRunner().invoke(main, ["track", "--start", *_xyzrpy(Q_8_TO_4[0])])
    assert out.exit_code != 0 and "--end" in out.output


def test_track_arc_and_file(tmp_path):
    T0, T1 = ROBOT.fk(Q_8_TO_4[0]), ROBOT.fk(Q_8_TO_4[1])
    np.save(tmp_path / "p.npy", np.stack([T0, T1]))
    a = CliRunner().invoke(main, ["track", "--file", str(tmp_path / "p.npy"), "--samples", "11", "--no-certify", "--json"])
    assert a.exit_code == 0, a.output
    via = _xyzrpy(0.5 * (Q_8_TO_4[0] + Q_8_TO_4[1]))
    b = CliRunner().invoke(main, ["track", "--start", *_xyzrpy(Q_8_TO_4[0]), "--arc", *via, "--end", *_xyzrpy(Q_8_TO_4[1]),
                                  "--samples", "11", "--no-certify", "--json"])
    assert b.exit_code == 0, b.output
    da, db = json.loads(a.stdout), json.loads(b.stdout)
    assert len(da["branches"]) == 8 and len(db["branches"]) >= 4
    c = CliRunner().invoke(main, ["track", "--file", str(tmp_path / "p.npy"), "--start", *_xyzrpy(Q_8_TO_4[0])])
    assert c.exit_code != 0


def test_track_in_a_cell_reproduces_the_world_tcp_poses():
    from transpressor import Transpressor
    from transpressor.poses import pose_from_xyz_rpy

    tool, base = (0.0, 0.0, 0.1, 0.0, 0.0, 0.3), (0.5, 0.2, 0.1, 0.0, 0.0, 0.8)
    cell = Transpressor(tool=pose_from_xyz_rpy(tool[:3], tool[3:]), base=pose_from_xyz_rpy(base[:3], base[3:]))
    T0, T1 = cell.fk(Q_8_TO_4[0]), cell.fk(Q_8_TO_4[1])
    xyzrpy = [[f"{v:.12f}" for v in np.r_[T[:3, 3], Rotation.from_matrix(T[:3, :3]).as_euler("xyz")]] for T in (T0, T1)]
    args = ["track", "--tool", *map(str, tool), "--base", *map(str, base), "--start", *xyzrpy[0], "--end", *xyzrpy[1],
            "--samples", "11", "--no-certify", "--json"]
    out = CliRunner().invoke(main, args)
    assert out.exit_code == 0, out.output
    d = json.loads(out.stdout)
    assert len(d["branches"]) == 8 and len(d["folds"]) == 2
    starts = [np.array(b["q"][0]) for b in d["branches"] if b["s"][0] == 0.0]
    assert len(starts) == 8  # every branch starts at the first pose, which has 8 IKS
    np.testing.assert_allclose(cell.fk(np.array(starts)), np.broadcast_to(T0, (8, 4, 4)), atol=1e-9)


def test_track_refuses_a_bad_plot_suffix_before_tracking():
    out = CliRunner().invoke(main, ["track", *ARGS, "--plot", "x.txt"])
    assert out.exit_code != 0 and "--plot" in out.output and "Traceback" not in out.output
