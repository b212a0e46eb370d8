"""CLI misuse: every error is one line ``Error: ...`` naming the option or file, exit != 0, no traceback.

Decision (see transpressor/cli_checks.py): click's own usage errors are reformatted to the same
single line (their message, then ``(see '... --help')``), so every case here is checked the
same way.
"""

import json
import os
import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
from click.testing import CliRunner

from transpressor.cli import _check_map, _check_sweep, main
from transpressor.cli_checks import check_size, dumps
from transpressor.poses import paper_pose

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    d = tmp_path_factory.mktemp("misuse")
    (d / "garbage.txt").write_text("garbage here\n")
    (d / "empty.txt").write_text("")
    (d / "short.txt").write_text("1 2 3\n")
    (d / "ragged.txt").write_text(" ".join(["0"] * 16) + "\n" + " ".join(["0"] * 15) + "\n")
    (d / "notrot.txt").write_text(" ".join(["1"] * 12 + ["0", "0", "0", "1"]) + "\n")
    np.save(d / "bad.npy", np.zeros((3, 3)))
    np.save(d / "empty.npy", np.zeros((0, 4, 4)))
    np.save(d / "obj.npy", np.array([1, "x"], dtype=object), allow_pickle=True)
    (d / "fake.npy").write_text("not a numpy file")
    np.save(d / "three.npy", np.stack([paper_pose(), paper_pose(2.0), paper_pose(2.5)]))
    (d / "afile").write_text("x")
    (d / "adir").mkdir()
    return d


NOT_ROTATION = ["1"] * 12 + ["0", "0", "0", "1"]

# (arguments, a word the one line must contain: the option or the file at fault)
CASES = [
    # pose files
    (["ik", "--file", "{d}/garbage.txt"], "--file {d}/garbage.txt: cannot read it as a text file"),
    (["ik", "--file", "{d}/empty.txt"], "--file {d}/empty.txt: holds no poses"),
    (["ik", "--file", "{d}/empty.npy"], "--file {d}/empty.npy: holds no poses"),
    (["ik", "--file", "{d}/short.txt"], "--file {d}/short.txt: expected 16 numbers per line"),
    (["ik", "--file", "{d}/ragged.txt"], "--file {d}/ragged.txt: cannot read it as a text file"),
    (["ik", "--file", "{d}/notrot.txt"], "--file {d}/notrot.txt: pose[0] has a rotation part"),
    (["ik", "--file", "{d}/bad.npy"], "--file {d}/bad.npy: expected shape (N, 4, 4), (4, 4), (N, 16) or (16,), got shape (3, 3)"),
    (["ik", "--file", "{d}/obj.npy"], "--file {d}/obj.npy: cannot read it as a .npy file (Object arrays"),
    (["ik", "--file", "{d}/fake.npy"], "--file {d}/fake.npy: cannot read it as a .npy file (no NumPy header"),
    (["ik", "--file", "{d}/adir"], "'--file': File '{d}/adir' is a directory"),
    (["ik", "--file", "{d}/missing.txt"], "'--file': File '{d}/missing.txt' does not exist"),
    (["track", "--file", "{d}/garbage.txt"], "--file {d}/garbage.txt: cannot read it as a text file"),
    (["plan", "--file", "{d}/bad.npy"], "--file {d}/bad.npy: expected shape"),
    (["track", "--file", "{d}/three.npy", "--start", "1", "0", "0", "0", "0", "0"], "either --file or --start"),
    (["track", "--start", "1", "0", "0", "0", "0", "0", "--arc", "2", "0", "0", "0", "0", "0", "--end", "3", "0", "0", "0", "0", "0"],
     "--arc: arc: the three positions are (nearly) collinear"),
    (["view", "--file", "{d}/three.npy", "--index", "5", "--html", "{d}/v.html", "--no-server"], "--index"),
    # non-finite and absurd numbers
    (["ik", "--paper-pose", "nan"], "'--paper-pose': 'nan' is not a finite number"),
    (["ik", "--xyz", "nan", "0", "0"], "'--xyz': 'nan' is not a finite number"),
    (["ik", "--xyz", "1", "1", "1", "--rpy", "inf", "0", "0"], "'--rpy': 'inf' is not a finite number"),
    (["ik", "--matrix", *NOT_ROTATION], "--matrix has a rotation part"),
    (["ik", "--a2", "nan"], "'--a2': 'nan' is not a finite number"),
    (["urdf", "--a2", "1e300"], "a2 + d4 + a5 + |d1| = 1e+300 is outside [1e-100, 1e+100]"),
    (["info", "--d1", "-5000"], "Invalid value for --d1"),
    (["info", "--a5", "20"], "Invalid value for --a5: a5/(a2+d4) = 4 is outside the solver's envelope"),
    (["info", "--d4", "1e-3"], "Invalid value for --a2/--d4: a2/d4 = 3e+03 is outside the solver's envelope"),
    (["info", "--a5", "-1"], "--a5: a5 must be > 0"),
    (["map", "--offset", "nan"], "'--offset': 'nan' is not a finite number"),
    # the option is --paper-pose (a case on '--p-ez' only ever tested "No such option")
    (["cusp", "--paper-pose", "inf"], "'--paper-pose': 'inf' is not a finite number"),
    (["track", "--start", "1", "0", "inf", "0", "0", "0", "--end", "1", "0", "0", "0", "0", "0"], "'--start': 'inf' is not a finite"),
    (["plan", "--start", "1", "0", "0", "0", "0", "0", "--end", "1", "0", "0", "0", "0", "0", "--from", "nan", "0", "0", "0", "0", "0"], "'--from': 'nan'"),
    (["track", "--start", "1", "0", "0", "0", "0", "0", "--end", "1", "0", "0", "0", "0", "0", "--max-step", "nan"], "'--max-step': 'nan'"),
    (["ik", "--tool", "inf", "0", "0", "0", "0", "0"], "'--tool': 'inf' is not a finite number"),
    (["ik", "--method", "sampling", "--n", "2"], "'--n': 2 is not in the range x>=3"),
    # sizes
    (["counts", "--family", "zaxis", "--resolution", "0"], "'--resolution': 0 is not in the range"),
    (["counts", "--family", "vertical", "--resolution", "100000"], "reduce --resolution or pass --yes"),
    (["map", "--resolution", "0"], "'--resolution': 0 is not in the range"),
    (["map", "--resolution", "100000"], "reduce --resolution or pass --yes"),
    (["sweep", "--grid", "0"], "'--grid': 0 is not in the range"),
    (["sweep", "--poses", "-1"], "'--poses': -1 is not in the range"),
    (["sweep", "--grid", "10000"], "reduce --grid or --poses or pass --yes"),
    (["sweep", "--poses", "100000000"], "reduce --grid or --poses or pass --yes"),
    (["conditions", "--grid", "0"], "'--grid': 0 is not in the range"),
    (["compare-ur5", "--poses", "0"], "'--poses': 0 is not in the range"),
    (["compare-ur5", "--starts", "0"], "'--starts': 0 is not in the range"),
    (["map", "--workers", "0"], "'--workers': 0 is not in the range"),
    # ranges and combinations
    (["map", "--extent", "1", "0", "0", "1"], "--extent: need U_LO < U_HI"),
    (["map", "--extent", "-1e308", "1e308", "-1", "1"], "--extent: the window -1e+308 1e+308 -1 1 is wider than the largest float"),
    (["map", "--at", "1", "0", "0", "--rpy", "0", "0", "0"], "--at (an orientation slice) takes no --rpy"),
    (["sweep", "--a2-range", "2", "1"], "--a2-range: need 0 < FROM < TO"),
    (["sweep", "--a5-range", "-1", "1"], "--a5-range: need 0 < FROM < TO"),
    (["ik", "--xyz", "1", "1", "1", "--paper-pose", "2"], "only one of"),
    (["ik", "--rpy", "0", "0", "0"], "--rpy goes with --xyz"),
    (["ik", "--matrix", "1", "2"], "'--matrix' requires 16 arguments"),
    (["view", "--path", "3", "3", "--html", "{d}/v.html", "--no-server"], "--path must name two different solutions"),
    (["view", "--path", "0", "99", "--html", "{d}/v.html", "--no-server"], "--path (0, 99) is out of range"),
    (["view", "--no-server"], "--no-server needs --html"),
    # output paths, refused before computing
    (["map", "-o", "{d}/x.npz"], "unsupported format '.npz'"),
    (["map", "-o", "/proc/x.png"], "'-o' / '--output': cannot write in /proc"),
    (["sweep", "-o", "{d}/afile/x.png"], "'-o' / '--output': cannot create directory {d}/afile: {d}/afile is a file"),
    (["counts", "--family", "zaxis", "-o", "{d}/adir"], "'-o' / '--output': File '{d}/adir' is a directory"),
    (["conditions", "--plot", "{d}/c.txt"], "'--plot': {d}/c.txt: unsupported format '.txt'"),
    (["cusp", "--plot", "/proc/c.png"], "'--plot': cannot write in /proc"),
    (["urdf", "-o", "{d}/afile/sub/x.urdf"], "'-o' / '--output': cannot create directory {d}/afile/sub"),
    (["view", "--html", "{d}/v.png", "--no-server"], "'--html': {d}/v.png: unsupported format '.png'"),
    (["demo", "--out", "{d}/afile"], "'--out': Directory '{d}/afile' is a file"),
    # unknown commands and options
    (["nosuch"], "No such command 'nosuch'"),
    (["ik", "--bogus"], "No such option '--bogus'"),
]


def _fill(args, d):
    return [a.format(d=d) for a in args]


def _assert_one_error_line(text: str, exit_code: int, word: str) -> None:
    lines = [ln for ln in text.splitlines() if ln.strip()]
    assert exit_code != 0, text
    assert "Traceback" not in text, text
    assert len(lines) == 1, text
    assert lines[0].startswith("Error: "), text
    assert word in lines[0], text


@pytest.mark.parametrize("args, word", CASES, ids=[" ".join(c[0])[:60] for c in CASES])
def test_misuse_is_one_error_line(files, args, word):
    res = CliRunner().invoke(main, _fill(args, files))
    assert isinstance(res.exception, SystemExit), repr(res.exception)  # nothing escaped click
    assert res.exit_code == 2, res.output  # every case is a bad argument, refused before any work
    _assert_one_error_line(res.output, res.exit_code, word.format(d=files))


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into read-only directories")
def test_read_only_directory_refused(tmp_path):
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o555)
    try:
        res = CliRunner().invoke(main, ["map", "-o", str(ro / "x.png")])
        _assert_one_error_line(res.output, res.exit_code, "cannot write in")
    finally:
        ro.chmod(0o755)


def test_nothing_is_written_or_created_by_a_refused_output(files):
    target = files / "new" / "deeper"
    res = CliRunner().invoke(main, ["map", "-o", str(target / "x.npz")])
    _assert_one_error_line(res.output, res.exit_code, "unsupported format '.npz'")
    assert res.exit_code == 2 and not (files / "new").exists()


SUBPROCESS_CASES = [  # a pose file, an overflow (each ~4 s: a fresh interpreter imports numba, pinocchio)
    (["ik", "--file", "{d}/garbage.txt"], "--file {d}/garbage.txt"),
    (["urdf", "--a2", "1e300"], "a2 + d4 + a5 + |d1| = 1e+300 is outside [1e-100, 1e+100]"),
]


@pytest.mark.parametrize("args, word", SUBPROCESS_CASES, ids=[c[0][0] + " " + c[0][1] for c in SUBPROCESS_CASES])
def test_misuse_in_a_real_process_prints_no_traceback(files, args, word):
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    env.pop("TRANSPRESSOR_DEBUG", None)
    p = subprocess.run([sys.executable, "-m", "transpressor.cli", *_fill(args, files)], capture_output=True, text=True, env=env, timeout=120)
    assert p.stdout.strip() == ""
    _assert_one_error_line(p.stderr, p.returncode, word.format(d=files))


def test_errors_from_deep_inside_are_one_line_unless_debugging():
    args = ["ik", "--method", "analytic", "--xyz", "1", "1", "1", "--rpy", "0.1", "0.2", "0.3"]  # not a closed-form pose: ValueError in the solver
    res = CliRunner().invoke(main, args)
    _assert_one_error_line(res.output, res.exit_code, "neither closed-form family")
    assert isinstance(CliRunner().invoke(main, args, env={"TRANSPRESSOR_DEBUG": "1"}).exception, ValueError)
    assert isinstance(CliRunner().invoke(main, ["--debug", *args]).exception, ValueError)


def _assert_internal_error_line(text: str, exit_code: int, word: str) -> None:
    lines = [ln for ln in text.splitlines() if ln.strip()]
    assert exit_code == 1, text
    assert "Traceback" not in text, text
    assert len(lines) == 1, text
    assert lines[0].startswith("internal error: "), text  # never formatted like a user's error
    assert "please report" in lines[0] and "--debug" in lines[0] and word in lines[0], text


def test_unexpected_exceptions_are_internal_errors(monkeypatch):
    import transpressor.robot as robot_mod

    def boom(self):
        raise TypeError("a bug")

    monkeypatch.setattr(robot_mod.Transpressor, "urdf", boom)
    res = CliRunner().invoke(main, ["urdf"])
    _assert_internal_error_line(res.output, res.exit_code, "TypeError: a bug")
    res = CliRunner().invoke(main, ["--debug", "urdf"])
    assert isinstance(res.exception, TypeError)  # --debug lets it through with its traceback


def test_a_value_error_from_inside_numpy_is_an_internal_error(monkeypatch):
    """Reproduction (issue 20): "cannot assign slice" (a kernel's buffer bug) came out as "Error: cannot assign slice".

    A ValueError that none of our checks raised (numpy's own, a compiled kernel's) is a bug."""
    import transpressor.robot as robot_mod

    def broken(self, *a, **k):
        buf = np.empty(23)
        buf[:] = np.ones(22)  # numpy raises "could not broadcast": not one of our checks

    monkeypatch.setattr(robot_mod.Transpressor, "ik_batch", broken)
    res = CliRunner().invoke(main, ["ik", "--xyz", "1", "1", "1"])
    _assert_internal_error_line(res.output, res.exit_code, "ValueError: could not broadcast")
    res = CliRunner().invoke(main, ["--debug", "ik", "--xyz", "1", "1", "1"])
    assert isinstance(res.exception, ValueError)


def test_a_bug_wrapped_by_a_command_is_still_an_internal_error(monkeypatch):
    """track wraps ValueError/RuntimeError as its own errors: a LinAlgError from numpy stays a bug."""
    import transpressor.motion as motion

    def broken(*a, **k):
        np.linalg.inv(np.zeros((2, 2)))

    monkeypatch.setattr(motion, "track", broken)
    res = CliRunner().invoke(main, ["track", "--start", "1.5", "0", "0.5", "0", "0", "0", "--end", "1.6", "0", "0.5", "0", "0", "0"])
    _assert_internal_error_line(res.output, res.exit_code, "LinAlgError: Singular matrix")


def test_our_own_checks_stay_user_errors():
    # raised by a check of ours deep inside (the analytic solver refuses the pose): "Error: ...", exit 1
    res = CliRunner().invoke(main, ["ik", "--method", "analytic", "--xyz", "1", "1", "1", "--rpy", "0.1", "0.2", "0.3"])
    assert res.exit_code == 1
    _assert_one_error_line(res.output, res.exit_code, "neither closed-form family")


# ----------------------------------------------------------------------------- size guards
def test_documented_sizes_run_without_yes(robot):
    _check_map(robot=robot, at_xyz=None, rpy=None, family=None, extent=None, resolution=400, workers=None, yes=False)
    _check_map(robot=robot, at_xyz=(1, 0.5, 1.5), rpy=None, family=None, extent=None, resolution=400, workers=2, yes=False)
    _check_sweep(grid_n=40, a2_range=(1.05, 4.0), a5_range=(0.02, 1.5), poses=5000, workers=2, yes=False)


def test_yes_overrides_the_guard_and_the_message_states_the_estimate():
    with pytest.raises(Exception) as e:
        check_size("job", 7200.0, 1e6, False, "--grid")
    assert "estimated 2 h on one core and 1 MB" in str(e.value.format_message())
    check_size("job", 7200.0, 1e6, True, "--grid")


# ----------------------------------------------------------------------------- output hygiene
def _strict_json(text):
    def refuse(token):
        raise AssertionError(f"non-standard JSON token {token}")

    return json.loads(text, parse_constant=refuse)


def test_json_never_holds_nan_or_infinity():
    text = dumps({"a": float("nan"), "b": [np.inf, -np.inf, np.float32(1.5)], "c": np.array([1.0, np.nan]), "d": np.int64(3)})
    assert _strict_json(text) == {"a": None, "b": [None, None, 1.5], "c": [1.0, None], "d": 3}
    res = CliRunner().invoke(main, ["ik", "--json", "--xyz", "1", "1", "1"])
    assert res.exit_code == 0
    assert _strict_json(res.output)["poses"][0]["count"] > 0


def test_help_summaries_and_output_have_no_cut_sentences_or_latex_labels():
    for name, cmd in main.commands.items():
        summary = cmd.get_short_help_str(limit=45)  # what `transpressor --help` lists
        assert not summary.rstrip(".").endswith("Sect") and "Sect...." not in summary, (name, summary)
    for cmd in main.commands:
        text = CliRunner().invoke(main, [cmd, "--help"]).output
        assert "endeffectorpose" not in text and "Eq. (" not in text, cmd
    info = CliRunner().invoke(main, ["info"]).output
    assert "-0." not in info and "-0 " not in info and "= -0" not in info
    # The home pose is exact in the DH table: FK at q = 0 has no negative zero to print.
    assert "[[1.  0.  0.  3.5]" in info


def test_view_of_several_poses_says_which_it_shows(files, monkeypatch):
    import viz.scene

    shown = []

    def fake_show(robot, T, layout="overlay", path=None, viewer=None):
        shown.append(T)
        return SimpleNamespace(messages=[], nodes=[], page=lambda: "<html></html>", viewer=viewer, meta={"path": None})

    monkeypatch.setattr(viz.scene, "show_solutions", fake_show)
    html = files / "v.html"
    res = CliRunner().invoke(main, ["view", "--file", str(files / "three.npy"), "--index", "2", "--html", str(html), "--no-server"])
    assert res.exit_code == 0, res.output
    assert "showing pose 2 of 3" in res.output
    np.testing.assert_allclose(shown[0], paper_pose(2.5))


def test_no_latex_labels_in_error_messages():
    res = CliRunner().invoke(main, ["ik", "--method", "analytic", "--xyz", "1", "1", "1", "--rpy", "0.1", "0.2", "0.3"])
    _assert_one_error_line(res.output, res.exit_code, "neither closed-form family")
    assert "endeffectorpose" not in res.output


def test_internal_or_user_error_classification():
    """Raised by a check of ours (a `raise` line in the package): the user's; anything else: a bug."""
    from transpressor.cli_checks import is_internal
    from transpressor.validation import pose_batch

    def caught(f):
        try:
            f()
        except Exception as exc:  # noqa: BLE001
            return exc
        raise AssertionError("no exception")

    assert not is_internal(caught(lambda: pose_batch(np.zeros((4, 4)), "T")))  # our check
    assert is_internal(caught(lambda: np.linalg.inv(np.zeros((2, 2)))))  # numpy's
    assert is_internal(caught(lambda: 1 / 0))  # a division by zero is a bug
    assert not is_internal(caught(lambda: open("/nonexistent/x")))  # files: the user's
    assert not is_internal(OverflowError("too large"))
