"""Count maps: grid geometry, agreement with the closed-form law and with single IK calls,
symmetries of the count, identical counts on every Dask engine, plot and CLI."""

import numpy as np
import pytest
from click.testing import CliRunner
from matplotlib.colors import to_rgb
from matplotlib.image import imread

from transpressor.chunked import Engine
from transpressor.cli import main
from transpressor.counts import COUNT_COLOURS
from transpressor.maps import (
    CountMap,
    MapSpec,
    count_map,
    family_law,
    orientation_spec,
    plot_map,
    slice_poses,
    workspace_spec,
)
from transpressor.poses import pose_from_xyz_rpy

GENERIC_R = pose_from_xyz_rpy((0, 0, 0), (0.3, 0.5, 0.7))[:3, :3]


@pytest.mark.parametrize("plane,normal", [("xz", 1), ("yz", 0), ("xy", 2)])
def test_slice_poses_lie_in_the_plane_with_the_orientation(robot, plane, normal):
    spec = workspace_spec(robot, GENERIC_R, plane, offset=0.7, resolution=9)
    T = slice_poses(spec, slice(2, 5))
    assert T.shape == (27, 4, 4)
    np.testing.assert_allclose(T[:, normal, 3], 0.7)
    np.testing.assert_allclose(T[:, :3, :3], np.broadcast_to(GENERIC_R, (27, 3, 3)))
    u, v = spec.axes()
    iu, iv = [i for i in range(3) if i != normal]
    np.testing.assert_allclose(T[:9, iu, 3], u)  # u fastest
    np.testing.assert_allclose(T[::9, iv, 3], v[2:5])


def test_orientation_slice_z_axis_directions(robot):
    spec = orientation_spec(robot, (1.0, 0.5, 1.5), resolution=7)
    T = slice_poses(spec, slice(None))
    u, v = spec.axes()
    uu, vv = np.meshgrid(u, v)
    ze = np.stack([np.sin(vv) * np.cos(uu), np.sin(vv) * np.sin(uu), np.cos(vv)], -1).reshape(-1, 3)
    np.testing.assert_allclose(T[:, :3, 2], ze, atol=1e-12)
    np.testing.assert_allclose(T[:, :3, 3], np.broadcast_to([1.0, 0.5, 1.5], (len(T), 3)))


def test_map_counts_equal_single_ik_calls(robot):
    spec = workspace_spec(robot, GENERIC_R, "xz", resolution=30)
    m = count_map(spec, progress=False)
    rng = np.random.default_rng(3)
    T = slice_poses(spec, slice(None))
    for k in rng.choice(len(T), 40, replace=False):
        i, j = divmod(int(k), 30)
        assert m.count[i, j] == len(robot.ik(T[k]).q)
    assert set(m.histogram()) <= {0, 4, 8, 12, 16}


def test_vertical_map_equals_the_closed_form_law(robot):
    """Sect. 3.3's law (triangle inequalities) against the exact solver on every grid pose."""
    m = count_map(workspace_spec(robot, np.eye(3), "xz", resolution=120), progress=False)
    name, law = family_law(m)
    assert name == "vertical"
    assert np.mean(law == m.count) > 0.995
    assert family_law(count_map(workspace_spec(robot, GENERIC_R, resolution=4), progress=False)) is None


def test_count_depends_on_the_line_of_z_E_only(robot):
    """Rotating about z_E (psi) or flipping z_E changes nothing (Sect. 3.2: only S matters)."""
    p = (1.0, 0.5, 1.5)
    a = count_map(orientation_spec(robot, p, 40), progress=False).count
    b = count_map(orientation_spec(robot, p, 40, psi=1.0), progress=False).count
    assert np.mean(a == b) > 0.995
    c = a[:, :-1]  # drop phi = pi, the same directions as phi = -pi
    antipode = np.roll(c[::-1], -(c.shape[1] // 2), axis=1)  # (phi, theta) -> (phi + pi, pi - theta)
    assert np.mean(antipode == c) > 0.995
    assert len(np.unique(c)) > 1  # the slice is not trivially constant


def test_on_the_z1_axis_both_vertical_rows_are_continua(robot):
    """theta = 0 is exactly vertical, theta = pi only to rounding (sin(pi) = 1.2e-16): both rows
    are the continuum of Sect. 3.3 on the axis, and the z_E <-> -z_E symmetry holds on every row."""
    m = count_map(orientation_spec(robot, (0.0, 0.0, 2.236), 12), progress=False)
    assert m.infinite[0].all() and m.infinite[-1].all() and not m.infinite[1:-1].any()
    assert np.array_equal(m.count, m.count[::-1])


def test_map_bit_identical_on_two_local_workers_and_an_existing_cluster(robot, dask_scheduler):
    spec = workspace_spec(robot, GENERIC_R, "xz", resolution=48)
    local = count_map(spec, progress=False, rows_per_chunk=5)
    two = count_map(spec, engine=Engine(workers=2), progress=False, rows_per_chunk=5)
    existing = count_map(spec, engine=Engine(scheduler=dask_scheduler), progress=False, rows_per_chunk=7)
    for other in (two, existing):
        assert other.count.dtype == local.count.dtype
        assert np.array_equal(other.count, local.count) and np.array_equal(other.infinite, local.infinite)
    assert len(local.histogram()) >= 4


def test_map_resumes_and_round_trips(robot, tmp_path):
    spec = workspace_spec(robot, GENERIC_R, "yz", resolution=20, label="generic")
    full = count_map(spec, store=tmp_path / "s", rows_per_chunk=4, progress=False)
    chunks = sorted((tmp_path / "s").glob("chunk_*.npz"))
    assert len(chunks) == 5
    chunks[2].unlink()
    again = count_map(spec, store=tmp_path / "s", rows_per_chunk=4, progress=False)
    assert np.array_equal(full.count, again.count)
    full.save(tmp_path / "m.npz")
    back = CountMap.load(tmp_path / "m.npz")
    assert back.spec == spec and back.spec.label == "generic" and np.array_equal(back.count, full.count)


def test_plot_shows_the_present_counts(robot, tmp_path):
    m = count_map(workspace_spec(robot, np.eye(3), "xz", resolution=60), progress=False)
    plot_map(m, tmp_path / "m.png")
    img = imread(tmp_path / "m.png")[..., :3]
    for k in m.histogram():
        assert np.any(np.all(np.abs(img - to_rgb(COUNT_COLOURS[k])) < 0.02, axis=-1)), k
    o = count_map(orientation_spec(robot, (0.0, 0.0, 1.5), 20), progress=False)
    plot_map(o, tmp_path / "o.png")
    assert imread(tmp_path / "o.png").shape[1] > imread(tmp_path / "o.png").shape[0]


def test_spec_validation(robot):
    with pytest.raises(ValueError, match="plane"):
        workspace_spec(robot, np.eye(3), "xw")
    with pytest.raises(ValueError, match="rotation"):
        workspace_spec(robot, np.diag([1.0, 1.0, -1.0]))
    with pytest.raises(ValueError, match="range"):
        MapSpec(robot=(3, 2, 0.5, 0), kind="workspace", u=(1.0, 0.0, 10), v=(0.0, 1.0, 10))
    with pytest.raises(ValueError, match="finite"):
        orientation_spec(robot, (np.nan, 0, 0))


def _run(*args):
    return CliRunner().invoke(main, list(args))


def test_cli_default_map_is_400_by_400(tmp_path):
    """The README command (default robot, generic orientation, 400 x 400)."""
    out = _run("map", "-o", str(tmp_path / "map.png"))
    assert out.exit_code == 0, out.output
    assert "160000 poses" in out.output
    with np.load(tmp_path / "map.npz") as z:
        assert z["count"].shape == (400, 400)
    assert not (tmp_path / "map.chunks").exists()  # removed after success


def test_cli_map_errors(tmp_path):
    o = str(tmp_path / "m.png")
    assert "not both" in _run("map", "--rpy", "0", "0", "0", "--family", "vertical", "-o", o).output
    assert "--at" in _run("map", "--at", "1", "0", "1", "--rpy", "0", "0", "0", "-o", o).output
    assert _run("map", "--workers", "0", "-o", o).exit_code != 0
    bad = _run("map", "--workers", "2", "--scheduler", "tcp://127.0.0.1:1", "-o", o)
    assert bad.exit_code != 0 and "not both" in bad.output
    assert "a5" in _run("map", "--a5", "-1", "-o", o).output
    assert "Traceback" not in _run("map", "--extent", "1", "0", "0", "1", "-o", o).output
