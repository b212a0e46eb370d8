import logging
import subprocess
import sys
from pathlib import Path

import numpy as np
import pinocchio as pin
import yourdfpy
from conftest import random_designs

from transpressor import Transpressor
from transpressor.urdf import JOINT_LIMIT

ROOT = Path(__file__).resolve().parents[1]


def test_checked_in_urdf_is_reproducible():
    assert (ROOT / "urdf" / "transpressor.urdf").read_text() == Transpressor().urdf()


def test_cli_writes_the_same_urdf(tmp_path):
    out = tmp_path / "t.urdf"
    subprocess.run([sys.executable, "-m", "transpressor.cli", "urdf", "-o", str(out), "--a2", "2.5"], check=True)
    assert out.read_text() == Transpressor(a2=2.5).urdf()


def test_yourdfpy_loads_and_validates_without_warnings(tmp_path, caplog):
    for r in [Transpressor(), *random_designs(3, 31)]:
        f = tmp_path / "t.urdf"
        f.write_text(r.urdf())
        with caplog.at_level(logging.WARNING):
            u = yourdfpy.URDF.load(str(f), build_scene_graph=True, load_meshes=True)
            assert u.validate()
        assert not [rec for rec in caplog.records if rec.levelno >= logging.WARNING]
        assert len(u.actuated_joints) == 6
        assert all(j.type == "revolute" for j in u.actuated_joints)
        for j in u.actuated_joints:
            np.testing.assert_allclose(j.axis, [0, 0, 1])
            assert j.limit.lower == -JOINT_LIMIT and j.limit.upper == JOINT_LIMIT
        # yourdfpy's own FK of tool0 equals the DH FK.
        q = np.random.default_rng(0).uniform(-np.pi, np.pi, 6)
        u.update_cfg(q)
        np.testing.assert_allclose(u.get_transform("tool0", "base_link"), r.fk(q), atol=1e-12)


def test_pinocchio_loads_urdf_with_geometry(tmp_path):
    f = tmp_path / "t.urdf"
    f.write_text(Transpressor().urdf())
    model, collision, visual = pin.buildModelsFromUrdf(str(f))
    assert model.nq == 6 and visual.ngeoms > 0 and collision.ngeoms > 0
    assert model.existFrame("tool0")
    kinds = {type(g.geometry).__name__ for g in visual.geometryObjects}
    assert "Cylinder" in kinds and "Box" in kinds
    # Joint axes carry distinct colours (visible axes, not lines).
    colours = {tuple(np.round(g.meshColor, 3)) for g in visual.geometryObjects}
    assert len(colours) >= 7
