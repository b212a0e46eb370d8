import json

import numpy as np
from click.testing import CliRunner

from transpressor import Transpressor
from transpressor.cli import main
from transpressor.cusp import cusp_report


def _check_path_independently(robot, W, sign):
    t = np.linspace(0, 1, 5001)[:, None]
    for a, b in zip(W[:-1], W[1:]):
        assert np.all(np.sign(robot.det_jacobian(a + t * (b - a))) == sign)


def test_section4_reproduced():
    r = Transpressor()
    rep = cusp_report(r)
    sols = rep["solutions"]
    assert len(sols) == 16
    assert sorted(len(m) for m in rep["classes"].values()) == [4, 4, 4, 4]
    assert rep["table1"]["certified"] and rep["table1"]["lower_bound"] > 0
    pairs = rep["pairs"]
    assert len(pairs) == 120
    same = [p for p in pairs if sols[p["i"]]["class"] == sols[p["j"]]["class"]]
    cross = [p for p in pairs if sols[p["i"]]["class"] != sols[p["j"]]["class"]]
    assert len(same) == 24 and len(cross) == 96
    assert all(p["status"] == "certified" and p["min_abs_det"] > 0 for p in same)
    assert all(p["status"] == "impossible" for p in cross)
    for p in same:
        W = np.array(p["waypoints"])
        qi, qj = np.array(sols[p["i"]]["q"]), np.array(sols[p["j"]]["q"])
        # ends are the two IKS (up to 2 pi lifts), and the path keeps the sign of det J
        np.testing.assert_allclose(W[0], qi)
        np.testing.assert_allclose(np.mod(W[-1] - qj + np.pi, 2 * np.pi) - np.pi, 0, atol=1e-12)
        _check_path_independently(r, W, np.sign(r.det_jacobian(qi)))


def test_cusp_cli_json_and_plot(tmp_path):
    png = tmp_path / "paths.png"
    out = CliRunner().invoke(main, ["cusp", "--json", "--plot", str(png)])
    assert out.exit_code == 0, out.output
    data = json.loads(out.output[out.output.index("{") :].rsplit("}", 1)[0] + "}")
    assert len(data["solutions"]) == 16 and len(data["pairs"]) == 120
    assert {"q", "name", "class"} <= set(data["solutions"][0])
    assert {"i", "j", "status", "min_abs_det", "waypoints"} <= set(data["pairs"][0])
    assert png.read_bytes()[:4] == b"\x89PNG"
