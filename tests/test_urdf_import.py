"""Transpressor.from_urdf: round trips through rewritten frame conventions, FK against Pinocchio
of the file itself, refusals of files outside the family."""

import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from conftest import random_q
from oracle import match, multistart_solutions
from scipy.spatial.transform import Rotation

from transpressor import Transpressor

ROOT = Path(__file__).resolve().parents[1]
URDF = ROOT / "urdf" / "transpressor.urdf"


# ----------------------------------------------------------------- rewriting a URDF's conventions
def _get(j):
    o = j.find("origin")
    T = np.eye(4)
    if o is not None:
        T[:3, :3] = Rotation.from_euler("xyz", [float(v) for v in o.get("rpy", "0 0 0").split()]).as_matrix()
        T[:3, 3] = [float(v) for v in o.get("xyz", "0 0 0").split()]
    return T


def _set(j, T):
    o = j.find("origin")
    if o is None:
        o = ET.SubElement(j, "origin")
    o.set("xyz", " ".join(repr(float(v)) for v in T[:3, 3]))
    o.set("rpy", " ".join(repr(float(v)) for v in Rotation.from_matrix(T[:3, :3]).as_euler("xyz")))


def _joints(root):
    return {j.get("name"): j for j in root.findall("joint")}


def _child_joint(root, link):
    return [j for j in root.findall("joint") if j.find("parent").get("link") == link]


def _reframe(xml: str, i: int, M: np.ndarray) -> str:
    """Joint ``i``'s frame replaced by ``origin @ M`` with ``M`` a rigid motion that keeps the axis *line*
    (a rotation, and a shift along the axis): the axis is rewritten in the new frame and the next
    origins are corrected, so the file describes the same robot."""
    root = ET.fromstring(xml)
    j = _joints(root)[f"joint{i}"]
    ax = np.array([float(v) for v in j.find("axis").get("xyz").split()])
    _set(j, _get(j) @ M)
    j.find("axis").set("xyz", " ".join(repr(float(v)) for v in M[:3, :3].T @ ax))
    Minv = np.linalg.inv(M)
    for k in _child_joint(root, j.find("child").get("link")):
        _set(k, Minv @ _get(k))
    return ET.tostring(root, encoding="unicode")


def _flip(xml: str, i: int, offset: float) -> str:
    """Joint ``i`` turning about ``-z`` from an origin turned by ``Rz(offset)``: ``q_new = offset - q_old``."""
    root = ET.fromstring(xml)
    j = _joints(root)[f"joint{i}"]
    R = np.eye(4)
    R[:3, :3] = Rotation.from_euler("z", offset).as_matrix()
    _set(j, _get(j) @ R)
    j.find("axis").set("xyz", "0 0 -1")
    return ET.tostring(root, encoding="unicode")


def _add_tool(xml: str, T: np.ndarray, parent: str = "tool0") -> str:
    root = ET.fromstring(xml)
    j = ET.SubElement(root, "joint", name="tcp_joint", type="fixed")
    ET.SubElement(j, "parent", link=parent)
    ET.SubElement(j, "child", link="my_tcp")
    _set(j, T)
    ET.SubElement(root, "link", name="my_tcp")
    return ET.tostring(root, encoding="unicode")


def _add_base(xml: str, T: np.ndarray) -> str:
    root = ET.fromstring(xml)
    ET.SubElement(root, "link", name="cell_world")
    j = ET.SubElement(root, "joint", name="cell_mount", type="fixed")
    ET.SubElement(j, "parent", link="cell_world")
    ET.SubElement(j, "child", link="base_link")
    _set(j, T)
    return ET.tostring(root, encoding="unicode")


def _tilt(xml: str, i: int, angle: float) -> str:
    root = ET.fromstring(xml)
    _joints(root)[f"joint{i}"].find("axis").set("xyz", f"0 {-float(np.sin(angle))!r} {float(np.cos(angle))!r}")
    return ET.tostring(root, encoding="unicode")


def _T(xyz, rpy):
    T = np.eye(4)
    T[:3, :3] = Rotation.from_euler("xyz", rpy).as_matrix()
    T[:3, 3] = xyz
    return T


def _pin_fk(xml: str, tip: str, q: np.ndarray) -> np.ndarray:
    """Pinocchio's FK of ``tip`` straight from the file (root link = world)."""
    model = pin.buildModelFromXML(xml)
    data, fid = model.createData(), model.getFrameId(tip)
    out = []
    for qn in q:
        pin.framesForwardKinematics(model, data, qn)
        out.append(data.oMf[fid].homogeneous)
    return np.array(out)


def _shift_z(t):
    return _T([0, 0, t], [0, 0, 0])


BASE = _T([0.4, -0.3, 0.8], [0.1, -0.2, 0.7])
TOOL = _T([0.05, 0.1, 0.25], [0.3, 0.0, -0.4])


def _variants():
    text = URDF.read_text()
    moved = text
    for i, t in zip(range(1, 7), (0.3, -0.7, 0.45, 1.1, -0.2, 0.6)):
        moved = _reframe(moved, i, _shift_z(t))
    rng = np.random.default_rng(3)
    turned = text
    for i in range(1, 7):  # joint frames turned arbitrarily: axes no longer along z
        R = np.eye(4)
        R[:3, :3] = Rotation.from_rotvec(rng.normal(size=3)).as_matrix()
        turned = _reframe(turned, i, _shift_z(rng.uniform(-0.5, 0.5)) @ R)
    flipped = text
    offsets = (0.0, 0.4, -1.3, 0.0, 2.0, -0.7)
    for i in (2, 3, 5):
        flipped = _flip(flipped, i, offsets[i - 1])
    sign = np.array([1, -1, -1, 1, -1, 1.0])
    off = np.array([0, 0.4, -1.3, 0, 2.0, 0])
    return {
        "as_generated": (text, "tool0", None, None, None, None),
        "origins_moved_along_axes": (moved, "tool0", None, None, None, None),
        "axes_not_along_z": (turned, "tool0", None, None, None, None),
        "axes_flipped_with_offsets": (flipped, "tool0", None, None, sign, off),
        "tool_link": (_add_tool(text, TOOL), "my_tcp", TOOL, None, None, None),
        "base_frame": (_add_base(moved, BASE), "tool0", None, BASE, None, None),
    }


VARIANTS = _variants()


@pytest.mark.parametrize("name", list(VARIANTS))
def test_round_trip_recovers_the_design_and_matches_pinocchio_fk_of_the_file(name, tmp_path):
    xml, tip, tool, base, sign, off = VARIANTS[name]
    path = tmp_path / f"{name}.urdf"
    path.write_text(xml)
    r = Transpressor.from_urdf(path)
    assert r.source.tip_link == tip
    assert np.allclose(r.params, Transpressor().params, atol=1e-12, rtol=0)
    if name == "axes_not_along_z":
        # The file turns its flange link about z_E: that turn is the DH freedom of x_E, so it shows
        # up as a tool turned about z_E and the matching theta6 offset; nothing else may change.
        assert r.base is None and r.joint_sign is None and np.abs(r.joint_offset[:5]).max() == 0
        assert np.abs(r.tool[:3, 2:] - np.eye(4)[:3, 2:]).max() <= 1e-12
        assert abs(np.arctan2(r.tool[1, 0], r.tool[0, 0]) + r.joint_offset[5]) <= 1e-12
    else:
        for got, want in ((r.tool, tool), (r.base, base)):
            assert (got is None) if want is None else np.abs(got - want).max() <= 1e-12
    if name == "axes_not_along_z":
        pass
    elif sign is None:
        assert r.joint_sign is None and r.joint_offset is None
    else:
        assert np.array_equal(r.joint_sign, sign)
        assert np.abs(np.mod(r.joint_offset - off + np.pi, 2 * np.pi) - np.pi).max() <= 1e-12
    q = random_q(40, 8)
    assert np.abs(r.fk(q) - _pin_fk(xml, tip, q)).max() <= 1e-12
    assert np.abs(r.model().model.nq - 6) == 0
    assert np.abs(r.jacobian(q[:5]) - np.array([_pin_jac(xml, tip, qn) for qn in q[:5]])).max() <= 1e-12
    np.testing.assert_array_equal(r.limits, np.full((6, 2), [-2 * np.pi, 2 * np.pi]))
    # text in, the same robot out
    assert Transpressor.from_urdf(xml) == Transpressor.from_urdf(xml) and Transpressor.from_urdf(xml).params == r.params


def _pin_jac(xml, tip, q):
    model = pin.buildModelFromXML(xml)
    data = model.createData()
    return pin.computeFrameJacobian(model, data, q, model.getFrameId(tip), pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)


def test_other_designs_and_d1_round_trip():
    for a2, d4, a5, d1 in ((2.2, 1.3, 0.8, 0.3), (1.5, 2.5, 0.2, -0.4)):
        r = Transpressor.from_urdf(Transpressor(a2=a2, d4=d4, a5=a5, d1=d1).urdf())
        assert np.allclose(r.params, (a2, d4, a5, d1), atol=1e-12, rtol=0) and r.base is None and r.tool is None


def test_ik_of_a_converted_file_in_its_own_joint_values():
    """A flipped-axis file with a base and a tool: IKS in the file's q, checked on the file's FK and the oracle."""
    xml = _add_base(_add_tool(VARIANTS["axes_flipped_with_offsets"][0], TOOL), BASE)
    r = Transpressor.from_urdf(xml)
    T = r.fk(random_q(1, 77)[0])
    res = r.ik(T)
    assert res.count > 0
    F = _pin_fk(xml, "my_tcp", res.q)
    err = np.linalg.norm(F[:, :3, 3] - T[:3, 3], axis=1) + np.linalg.norm(F[:, :3, :3] - T[:3, :3], axis=(1, 2))
    assert err.max() <= 1e-12
    oracle = multistart_solutions(r, T, starts=1500, seed=1)
    assert match(oracle, res.q).all()


def test_tilted_axis_is_refused_with_the_pair_and_the_amount():
    with pytest.raises(ValueError, match=r"axes 2 and 3 make an angle of 0\.001 rad, expected 0 \(parallel\)"):
        Transpressor.from_urdf(_tilt(URDF.read_text(), 3, 1e-3))
    with pytest.raises(ValueError, match=r"axes 4 and 5 make an angle of 1\.5698 rad, expected pi/2 \(off by 0\.001 rad\)"):
        Transpressor.from_urdf(_tilt(URDF.read_text(), 5, 1e-3))


def test_shifted_axis_is_refused():
    root = ET.fromstring(URDF.read_text())
    j = _joints(root)["joint4"]
    _set(j, _get(j) @ _T([0.01, 0, 0], [0, 0, 0]))  # axis 4 moved sideways: 3-4 no longer intersect
    with pytest.raises(ValueError, match=r"axes 3 and 4 do not intersect: distance 0\.01"):
        Transpressor.from_urdf(ET.tostring(root, encoding="unicode"))


def test_ur5_is_refused():
    from transpressor.ur5 import example_robot_data_share

    share = example_robot_data_share()
    path = share / "example-robot-data" / "robots" / "ur_description" / "urdf" / "ur5_robot.urdf"
    with pytest.raises(ValueError, match=r"not a Transpressor: axes 3 and 4 make an angle of 0 rad, expected pi/2"):
        Transpressor.from_urdf(path, tip_link="tool0")


def test_bad_chains_are_refused():
    text = URDF.read_text()
    with pytest.raises(ValueError, match="not a link"):
        Transpressor.from_urdf(text, tip_link="nope")
    with pytest.raises(ValueError, match="3 movable joints"):
        Transpressor.from_urdf(text, tip_link="link3")
    root = ET.fromstring(text)
    _joints(root)["joint2"].set("type", "prismatic")
    with pytest.raises(ValueError, match="joint2.*prismatic"):
        Transpressor.from_urdf(ET.tostring(root, encoding="unicode"))
    with pytest.raises(ValueError, match="URDF text or the path"):
        Transpressor.from_urdf("/no/such/file.urdf")


def test_a_changed_robot_leaves_the_file_model():
    import dataclasses

    from transpressor.pinocchio_model import frame_placements

    r = Transpressor.from_urdf(VARIANTS["axes_flipped_with_offsets"][0])
    q = random_q(10, 4)
    moved = dataclasses.replace(r, tool=TOOL)  # no longer what the file says: the generated URDF stands in
    assert r.model() is r.source.models() and moved.model() is not r.source.models()
    for robot in (r, moved):
        assert np.abs(frame_placements(robot.model(), q) - robot.fk(q)).max() <= 1e-12


def test_limits_and_continuous_joints_round_trip_through_the_generated_urdf():
    lim = np.array([[-1.0, 2.0], [-3.0, 3.0], [-np.inf, np.inf], [-6.0, 6.0], [-2.0, 0.5], [-4.0, 4.0]])
    r = Transpressor(a2=2.0, d4=1.5, a5=0.3, limits=lim, base=BASE)
    back = Transpressor.from_urdf(r.urdf())
    np.testing.assert_array_equal(back.limits, lim)
    assert np.abs(back.base - BASE).max() <= 1e-12 and np.allclose(back.params, r.params, atol=1e-12, rtol=0)


def test_chain_ends_other_than_root_and_leaf():
    from transpressor.pinocchio_model import frame_placements

    xml = _add_base(_add_tool(URDF.read_text(), TOOL), BASE)
    inner = Transpressor.from_urdf(xml, base_link="base_link", tip_link="tool0")  # the bare arm inside the cell
    assert inner.base is None and inner.tool is None and np.allclose(inner.params, Transpressor().params, atol=1e-12)
    q = random_q(10, 6)
    assert np.abs(frame_placements(inner.model(), q) - Transpressor().fk(q)).max() <= 1e-12
    outer = Transpressor.from_urdf(xml)
    assert outer.source.tip_link == "my_tcp" and np.abs(outer.fk(q) - BASE @ Transpressor().fk(q) @ TOOL).max() <= 1e-12
    with pytest.raises(ValueError, match="is not below"):
        Transpressor.from_urdf(xml, base_link="link3", tip_link="link1")
