"""Every warning and error is one line naming the argument or file (issue 20, Messages).

Each case below leaked numpy / matplotlib / loadtxt / yourdfpy warnings to stderr, or named the
wrong thing, on the code before this test; each must now be exactly one ``Error:`` line (exit 2
for a bad argument) and raise no warning at all.
"""

import warnings

import numpy as np
import pytest
from click.testing import CliRunner

from transpressor import Transpressor
from transpressor.cli import main


@pytest.fixture(scope="module")
def d(tmp_path_factory):
    d = tmp_path_factory.mktemp("messages")
    (d / "empty.txt").write_text("")
    (d / "comment.txt").write_text("# only a comment\n")
    (d / "notxml.urdf").write_text("hello, not xml\n")
    (d / "broken.urdf").write_text('<robot name="x">\n  <link name="a">\n</robot>\n')
    (d / "notrobot.urdf").write_text("<a><b/></a>\n")
    (d / "binary.urdf").write_bytes(b"\x00\x01\xff\xfe")
    r = Transpressor()
    T = r.fk(np.array([[0.3, 1.0, 1.9, 0.4, 1.0, 0.2], [0.35, 1.05, 1.85, 0.45, 1.0, 0.25]]))
    np.save(d / "complex.npy", T.astype(complex) + 1e-3j)
    return d


# (arguments, words the one line must contain)
CASES = [
    (["map", "--extent", "-1e308", "1e308", "-1", "1", "--resolution", "2", "-o", "{d}/m.png"], ["--extent", "wider than the largest float"]),
    (["track", "--no-certify", "--file", "{d}/empty.txt"], ["--file {d}/empty.txt", "holds no poses"]),
    (["track", "--no-certify", "--file", "{d}/comment.txt"], ["--file {d}/comment.txt", "holds no poses"]),
    (["track", "--no-certify", "--file", "{d}/complex.npy"], ["--file {d}/complex.npy", "complex"]),
    (["view", "--xyz", "1e300", "0", "0", "--html", "{d}/v.html", "--no-server"], ["--xyz", "1e+300"]),
    (["view", "--xyz", "1", "1", "1", "--tool", "1e300", "0", "0", "0", "0", "0", "--html", "{d}/v.html", "--no-server"], ["--tool", "1e+300"]),
    (["ik", "--xyz", "1", "1", "1", "--base", "1e300", "0", "0", "0", "0", "0"], ["--base", "1e+300"]),
    (["sweep", "--grid", "2", "--poses", "1", "--a2-range", "1", "1", "-o", "{d}/s.png"], ["--a2-range", "0 < FROM < TO"]),
    (["ik", "--urdf", "{d}/notxml.urdf"], ["--urdf", "notxml.urdf is not valid URDF/XML", "line 1"]),
    (["ik", "--urdf", "{d}/broken.urdf"], ["--urdf", "broken.urdf is not valid URDF/XML", "mismatched tag at line 3"]),
    (["ik", "--urdf", "{d}/notrobot.urdf"], ["--urdf", "root element is <a>"]),
    (["ik", "--urdf", "{d}/binary.urdf"], ["--urdf", "not a text file"]),
    (["ik", "--tool", "nan", "0", "0", "0", "0", "0"], ["'--tool'", "not a finite number"]),
]


@pytest.mark.parametrize("args, words", CASES, ids=[" ".join(c[0][:3]) for c in CASES])
def test_one_line_naming_the_argument_and_no_warning(d, args, words):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        res = CliRunner().invoke(main, [a.format(d=d) for a in args])
    lines = [ln for ln in res.output.splitlines() if ln.strip() and not ln.startswith("engine:")]
    assert res.exit_code == 2, res.output
    assert len(lines) == 1 and lines[0].startswith("Error: "), res.output
    for w in words:
        assert w.format(d=d) in lines[0], res.output
    leaked = [str(w.message) for w in caught if not issubclass(w.category, DeprecationWarning)]
    assert not leaked, leaked


def test_urdf_text_errors_in_the_api():
    with pytest.raises(ValueError, match=r"the URDF text is not valid URDF/XML: mismatched tag at line 3"):
        Transpressor.from_urdf("<robot name='x'>\n<link>\n</robot>")


def test_cell_transforms_are_bounded():
    """A tool 1e300 away made the reduction to the flange cancel every digit of the target."""
    T = np.eye(4)
    T[0, 3] = 1e300
    with pytest.raises(ValueError, match=r"^tool is 1e\+300 from"):
        Transpressor(tool=T)
    T[0, 3] = 0.5
    Transpressor(tool=T)  # a real tool is fine


def test_gimbal_lock_rpy_is_exact_and_silent():
    """scipy's "Gimbal lock detected" leaked from `urdf --tool ... pitch pi/2` and the pose labels."""
    from transpressor.poses import pose_from_xyz_rpy, rpy_from_rotation

    for rpy in ((0.3, np.pi / 2, 0.2), (0.0, -np.pi / 2, 1.0)):
        R = pose_from_xyz_rpy((0, 0, 0), rpy)[:3, :3]
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            back = rpy_from_rotation(R)
        np.testing.assert_allclose(pose_from_xyz_rpy((0, 0, 0), back)[:3, :3], R, atol=1e-12)
    tool = pose_from_xyz_rpy((0, 0, 0.1), (0, np.pi / 2, 0))
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the cell's URDF (view --tool, explore) and the pose label
        text = Transpressor(tool=tool).urdf()
        from transpressor.poses import describe_pose

        label = describe_pose(pose_from_xyz_rpy((1, 1, 1), (0.3, np.pi / 2, 0.2)))
    assert "<robot" in text and "roll-pitch-yaw" in label
