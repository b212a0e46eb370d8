"""One validation layer, one dtype rule (issue 20): every entry point, API and CLI, accepts real
integers and floats (converted to float64), refuses bool, complex, object and strings naming the
argument, and treats a pose array of a given dtype the same whether it comes from a file or
from the API (float32: float32 tolerance; float16: refused)."""

import numpy as np
import pytest
from click.testing import CliRunner

from transpressor import Transpressor
from transpressor import validation as val
from transpressor.cli import main
from transpressor.limits import as_limits
from transpressor.motion import LinearMove, Polyline, path_from_file, plan, track


def _fk_poses(robot, n=3, seed=1):
    q = np.random.default_rng(seed).uniform(-np.pi, np.pi, (n, 6))
    return robot.fk(q)


def _line(robot):
    return robot.fk(np.array([[0.3, 1.0, 1.9, 0.4, 1.0, 0.2], [0.35, 1.05, 1.85, 0.45, 1.0, 0.25]]))


# ----------------------------------------------------------------------------- the pose files
@pytest.mark.parametrize("dtype", [np.float64, np.float32, np.int64, np.float16, np.bool_, np.complex128])
def test_cli_file_and_api_accept_the_same_dtypes(robot, tmp_path, dtype):
    """The same array is accepted (with the same solutions) or refused by both ways in."""
    Ts = _fk_poses(robot)
    if dtype in (np.int64, np.bool_):
        Ts = np.stack([np.eye(4)] * 2)
        Ts[:, :3, 3] = [[1, 1, 1], [2, 0, 1]]
    arr = Ts.astype(dtype)
    f = tmp_path / "p.npy"
    np.save(f, arr)
    try:
        api = robot.ik_batch(arr)
    except ValueError as exc:
        api = exc
    res = CliRunner().invoke(main, ["ik", "--json", "--file", str(f)])
    if isinstance(api, ValueError):
        assert res.exit_code == 2, res.output
        line = res.output.strip()
        assert line.startswith("Error: ") and str(f) in line and len(line.splitlines()) == 1, res.output
        word = {np.float16: "float16", np.bool_: "bool", np.complex128: "complex"}[dtype]
        assert word in line and word in str(api)
    else:
        assert dtype not in (np.float16, np.bool_, np.complex128)
        assert res.exit_code == 0, res.output
        import json

        counts = [p["count"] for p in json.loads(res.output)["poses"]]
        assert counts == [r.count for r in api]
        for k, r in enumerate(api):  # the solutions are IKS of the pose given, to the precision it carries
            if r.count:
                tol = 1e-5 if dtype == np.float32 else 1e-9
                assert np.abs(robot.fk(r.q) - arr[k].astype(float)).max() < tol


def test_float32_file_is_accepted_like_the_api(robot, tmp_path):
    """Reproduction: a float32 .npy was refused by the CLI ('|R^T R - I| = 8e-08') while the API took it."""
    Ts = _fk_poses(robot).astype(np.float32)
    robot.ik_batch(Ts)  # the API accepts it
    f = tmp_path / "f32.npy"
    np.save(f, Ts)
    res = CliRunner().invoke(main, ["ik", "--file", str(f)])
    assert res.exit_code == 0, res.output


def test_float16_file_is_refused_like_the_api(robot, tmp_path):
    """Reproduction: the CLI's loader accepted float16 (cast to float64 first)."""
    f = tmp_path / "f16.npy"
    np.save(f, np.stack([np.eye(4)] * 2).astype(np.float16))
    res = CliRunner().invoke(main, ["ik", "--file", str(f)])
    assert res.exit_code == 2 and "float16" in res.output and str(f) in res.output, res.output


def test_track_file_complex_is_refused(robot, tmp_path):
    """Reproduction: `track --file complex.npy` dropped the imaginary part and tracked."""
    f = tmp_path / "c.npy"
    np.save(f, _line(robot).astype(complex) + 1e-3j)
    res = CliRunner().invoke(main, ["track", "--no-certify", "--file", str(f)])
    assert res.exit_code == 2, res.output
    assert "complex" in res.output and str(f) in res.output and "--file" in res.output, res.output
    with pytest.raises(ValueError, match="complex"):
        path_from_file(f)


def test_track_file_float32_is_read_with_the_float32_tolerance(robot, tmp_path):
    f = tmp_path / "w.npy"
    np.save(f, _line(robot).astype(np.float32))
    P = path_from_file(f)
    assert np.abs(P.poses([0.0])[0] - _line(robot)[0]).max() < 1e-6


def test_track_text_file_with_nan_names_the_file(tmp_path):
    f = tmp_path / "w.txt"
    f.write_text(" ".join(["nan"] * 16) + "\n" + " ".join(["1"] * 16) + "\n")
    res = CliRunner().invoke(main, ["track", "--file", str(f)])
    assert res.exit_code == 2 and str(f) in res.output and "NaN" in res.output, res.output
    assert len(res.output.strip().splitlines()) == 1


# ----------------------------------------------------------------------------- API entry points
BAD = [
    (lambda a: a.astype(bool), "bool"),
    (lambda a: a.astype(complex), "complex"),
    (lambda a: a.astype(str), "dtype <U"),
    (lambda a: a.astype(object), "object"),
]


@pytest.mark.parametrize("make, word", BAD, ids=["bool", "complex", "str", "object"])
def test_polyline_refuses_non_real_dtypes(make, word):
    """Reproduction: Polyline converted bool, complex (dropping the imaginary part) and strings with float()."""
    Ts = np.stack([np.eye(4)] * 3)
    Ts[1, 0, 3] = 1.0
    with pytest.raises(ValueError, match=r"^Ts ") as e:
        Polyline(make(Ts))
    assert word in str(e.value)


def test_polyline_accepts_float32_like_pose_batch(robot):
    """Reproduction: Polyline cast float32 to float64 before validating, so the float64 tolerance refused it."""
    Ts = _line(robot).astype(np.float32)
    val.pose_batch(Ts)  # the validation layer accepts it
    P = Polyline(Ts)
    R = P.poses([0.5])[0][:3, :3]
    assert np.abs(R.T @ R - np.eye(3)).max() < 1e-14  # projected onto SO(3) like every pose


@pytest.mark.parametrize("make, word", BAD, ids=["bool", "complex", "str", "object"])
def test_limits_refuse_non_real_dtypes(robot, make, word):
    """Reproduction: ik(limits=...) took bool, complex and strings."""
    lim = np.array([[-3.0, 3.0]] * 6)
    with pytest.raises(ValueError, match=r"^limits ") as e:
        robot.ik(robot.fk(np.zeros(6)), limits=make(lim))
    assert word in str(e.value)
    with pytest.raises(ValueError, match=r"^limits "):
        as_limits(make(lim))
    with pytest.raises(ValueError, match=r"^limits "):
        Transpressor(limits=make(lim))


def test_limits_accept_integers_as_float64(robot):
    lim = as_limits(np.array([[-3, 3]] * 6, dtype=np.int32))
    assert lim.dtype == np.float64 and lim[0, 1] == 3.0


def test_path_parameters_refuse_bool_and_strings(robot):
    P = LinearMove(*_line(robot))
    for bad in (True, "0.5", np.array([0.5 + 0j])):
        with pytest.raises(ValueError, match=r"^s "):
            P.poses(bad)
    np.testing.assert_array_equal(P.poses(np.array([0, 1])), P.poses([0.0, 1.0]))  # integers are fine


@pytest.mark.parametrize("make, word", BAD[:3], ids=["bool", "complex", "str"])
def test_linear_move_refuses_non_real_dtypes(robot, make, word):
    T0, T1 = _line(robot)
    with pytest.raises(ValueError, match=r"^T0 ") as e:
        LinearMove(make(T0), T1)
    assert word in str(e.value)


def test_track_and_plan_refuse_non_real_limits_start_and_step(robot):
    P = LinearMove(*_line(robot))
    with pytest.raises(ValueError, match=r"^limits .*complex"):
        track(robot, P, limits=np.array([[-3.0, 3.0]] * 6, dtype=complex), certify=False)
    with pytest.raises(ValueError, match=r"^max_step .*bool"):
        track(robot, P, max_step=np.bool_(True), certify=False)
    T = track(robot, P, certify=False)
    with pytest.raises(ValueError, match=r"^start .*dtype <U"):
        plan(robot, P, start=np.array(["0"] * 6), tracking=T)


def test_joint_map_refuses_bool(robot):
    with pytest.raises(ValueError, match=r"^joint_sign .*bool"):
        Transpressor(joint_sign=np.ones(6, dtype=bool))


def test_map_specs_validate_their_inputs(robot):
    """Reproduction: workspace_spec took a complex rotation (imaginary part dropped), any 3x3 as a
    'rotation' (the poses then reached the solver unvalidated), bool offsets and an extent whose
    width overflows (NaN poses)."""
    from transpressor.maps import orientation_spec, workspace_spec

    with pytest.raises(ValueError, match=r"^rotation .*complex"):
        workspace_spec(robot, np.eye(3).astype(complex), resolution=3)
    with pytest.raises(ValueError, match=r"^rotation has a rotation part that is not a rotation matrix"):
        workspace_spec(robot, 2 * np.eye(3), resolution=3)
    with pytest.raises(ValueError, match=r"^offset .*bool"):
        workspace_spec(robot, np.eye(3), offset=True, resolution=3)
    with pytest.raises(ValueError, match=r"^extent needs .*finite widths"):
        workspace_spec(robot, np.eye(3), extent=(-1e308, 1e308, -1, 1), resolution=3)
    with pytest.raises(ValueError, match=r"^position .*dtype <U"):
        orientation_spec(robot, np.array(["1", "0", "0"]), resolution=3)
    spec = workspace_spec(robot, np.eye(3, dtype=np.float32), extent=(0, 1, 0, 1), resolution=3)  # float32 is fine
    assert spec.rotation == tuple(np.eye(3).ravel())
