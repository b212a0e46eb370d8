"""The cell on the command line (--urdf/--tip/--tool/--base) and in the viewer (the user's meshes)."""

import json
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from transpressor import Transpressor
from transpressor.cli import main
from transpressor.poses import paper_pose, pose_from_xyz_rpy

ROOT = Path(__file__).resolve().parents[1]
URDF = ROOT / "urdf" / "transpressor.urdf"


def _run(*args):
    return CliRunner().invoke(main, [str(a) for a in args])


def test_ik_cli_with_tool_and_base_matches_the_python_api():
    tool, base = (0.0, 0.1, 0.3, 0.2, 0.0, 0.4), (1.0, -0.5, 0.2, 0.0, 0.1, 0.5)
    r = Transpressor(tool=pose_from_xyz_rpy(tool[:3], tool[3:]), base=pose_from_xyz_rpy(base[:3], base[3:]))
    T = r.fk(np.array([0.3, 0.5, -0.4, 1.0, 0.7, -0.2]))
    out = _run("ik", "--json", "--matrix", *T.ravel(), "--tool", *tool, "--base", *base)
    assert out.exit_code == 0, out.output
    data = json.loads(out.output)["poses"][0]
    np.testing.assert_allclose([s["q"] for s in data["solutions"]], r.ik(T).q)
    assert max(s["residual"] for s in data["solutions"]) <= 1e-12


def test_ik_cli_with_a_urdf_and_its_refusals(tmp_path):
    root = ET.fromstring(URDF.read_text())
    ET.SubElement(root, "link", name="pen")
    j = ET.SubElement(root, "joint", name="pen_joint", type="fixed")
    ET.SubElement(j, "parent", link="tool0")
    ET.SubElement(j, "child", link="pen")
    ET.SubElement(j, "origin", xyz="0 0 0.25", rpy="0 0 0")
    path = tmp_path / "pen.urdf"
    path.write_text(ET.tostring(root, encoding="unicode"))
    T = paper_pose() @ pose_from_xyz_rpy([0, 0, 0.25])  # the pen tip 0.25 beyond the paper's flange pose
    out = _run("ik", "--json", "--urdf", path, "--tip", "pen", "--matrix", *T.ravel())
    assert out.exit_code == 0, out.output
    data = json.loads(out.output)["poses"][0]
    assert data["count"] == 16 and data["method"] == "analytic"  # reduced to the paper's pose
    out = _run("ik", "--urdf", path, "--a2", "2")
    assert out.exit_code != 0 and "--urdf gives the design" in out.output
    tilted = ET.fromstring(URDF.read_text())
    tilted.find("joint[@name='joint3']/axis").set("xyz", "0 -0.001 0.9999995")
    bad = tmp_path / "tilted.urdf"
    bad.write_text(ET.tostring(tilted, encoding="unicode"))
    out = _run("ik", "--urdf", bad)
    assert out.exit_code == 2 and "axes 2 and 3 make an angle of 0.001 rad" in out.output
    assert _run("ik", "--tip", "pen").exit_code == 2


@pytest.mark.parametrize("cmd", ["view", "cusp", "map"])
def test_cell_options_on_the_other_commands(cmd):
    out = _run(cmd, "--help")
    assert out.exit_code == 0
    for opt in ("--urdf", "--tip", "--tool", "--base"):
        assert opt in out.output


def test_map_with_a_base_counts_the_reduced_poses(tmp_path):
    from transpressor.maps import count_map, workspace_spec

    base = pose_from_xyz_rpy([0.5, 0.0, 1.0], [0.0, 0.0, 0.3])
    r, bare = Transpressor(base=base), Transpressor()
    R = pose_from_xyz_rpy([0, 0, 0], [0.3, 0.5, 0.7])[:3, :3]
    cm = count_map(workspace_spec(r, R, resolution=6), progress=False)
    spec = cm.spec
    from transpressor.maps import slice_poses

    Ts = slice_poses(spec, slice(None))
    want = [bare.ik(np.linalg.inv(base) @ T).count for T in Ts]
    assert cm.count.ravel().tolist() == want and max(want) > 0


def _mesh_urdf(tmp_path) -> Path:
    """The generated URDF with link3's visual replaced by a user's STL mesh (written by trimesh)."""
    import trimesh

    pkg = tmp_path / "my_robot" / "meshes"
    pkg.mkdir(parents=True)
    trimesh.creation.box(extents=(0.4, 0.3, 0.2)).export(pkg / "forearm.stl")
    root = ET.fromstring(URDF.read_text())
    vis = root.find("link[@name='link3']/visual")
    geom = vis.find("geometry")
    for g in list(geom):
        geom.remove(g)
    ET.SubElement(geom, "mesh", filename="package://my_robot/meshes/forearm.stl")
    path = tmp_path / "my_robot" / "robot.urdf"
    path.write_text(ET.tostring(root, encoding="unicode"))
    return path


def test_viewer_shows_the_users_mesh(tmp_path):
    from viz.scene import show_solutions

    r = Transpressor.from_urdf(_mesh_urdf(tmp_path), base=pose_from_xyz_rpy([0.3, 0, 0]))
    meshes = [g.meshPath for g in r.model().visual.geometryObjects if g.meshPath.endswith(".stl")]
    assert meshes and Path(meshes[0]).resolve() == (tmp_path / "my_robot" / "meshes" / "forearm.stl").resolve()
    T = pose_from_xyz_rpy([0.3, 0, 0]) @ paper_pose()
    v = show_solutions(r, T)  # a recording viewer: no server
    assert len(v.visualizers) == 16
    # the drawn arms are the user's model: each visualizer holds the STL geometry
    assert all(any(g.meshPath.endswith("forearm.stl") for g in vz.visual_model.geometryObjects) for vz in v.visualizers)
