"""Size guards of track / plan (issue 20): bounds with a reason in the API and the CLI, a work
estimate up front (refused without --yes), progress on a terminal only."""

import numpy as np
import pytest
from click.testing import CliRunner

from transpressor import Transpressor
from transpressor.cli import _track_progress, estimate_track, main
from transpressor.motion import LinearMove, track
from transpressor.motion.tracking import MAX_SAMPLES, MIN_MAX_STEP
from transpressor.poses import pose_from_xyz_rpy

LINE = ["--start", "1.5", "0", "0.5", "0.1", "0.2", "0.3", "--end", "2", "0.5", "0.8", "0.1", "0.2", "0.3"]


def _line(length=0.6):
    d = np.array([0.5, 0.5, 0.3]) / np.linalg.norm([0.5, 0.5, 0.3]) * length
    return LinearMove(pose_from_xyz_rpy((1.5, 0, 0.5), (0.1, 0.2, 0.3)), pose_from_xyz_rpy(np.array([1.5, 0, 0.5]) + d, (0.1, 0.2, 0.3)))


def _one_error_line(res, *words):
    lines = [ln for ln in res.output.splitlines() if ln.strip()]
    assert res.exit_code == 2, res.output
    assert len(lines) == 1 and lines[0].startswith("Error: "), res.output
    for w in words:
        assert w in lines[0], res.output


def test_api_refuses_a_max_step_below_the_bound_with_the_reason(robot):
    """Reproduction: max_step = 1e-320 ran past 90 s (until max_samples) instead of being refused."""
    with pytest.raises(ValueError, match=r"^max_step = 1e-320 rad is below 0.0001 rad"):
        track(robot, _line(), max_step=1e-320, certify=False)
    with pytest.raises(ValueError, match=r"^max_step "):
        track(robot, _line(), max_step=MIN_MAX_STEP / 2, certify=False)


def test_api_refuses_more_initial_samples_than_max_samples(robot):
    """Reproduction: samples = 200000 ran past 90 s: more initial samples than the tracker ever refines to."""
    with pytest.raises(ValueError, match=r"^samples = 200000 is more than max_samples = 20000"):
        track(robot, _line(), samples=200000, certify=False)


@pytest.mark.parametrize("cmd", ["track", "plan"])
def test_cli_bounds_name_the_option(cmd):
    _one_error_line(CliRunner().invoke(main, [cmd, *LINE, "--max-step", "1e-320"]), "--max-step", "below 0.0001 rad")
    _one_error_line(CliRunner().invoke(main, [cmd, *LINE, "--samples", "200000"]), "--samples", str(MAX_SAMPLES))
    _one_error_line(CliRunner().invoke(main, [cmd, *LINE, "--max-step", "-1"]), "--max-step", "not a positive")


@pytest.mark.parametrize("cmd", ["track", "plan"])
def test_cli_refuses_a_long_track_without_yes_stating_the_estimate(cmd):
    # a 1e-3 rad step on a 0.6-long line: ~3,000 samples, ~30,000 steps to certify (~15 min)
    res = CliRunner().invoke(main, [cmd, *LINE, "--max-step", "1e-3"])
    _one_error_line(res, "estimated", "min on one core", "--yes", "--max-step", "--no-certify")


def test_estimate_follows_the_tracker(robot):
    """The estimate against the tracker's own count of samples and steps (no certification)."""
    for length, step in ((0.3, 0.05), (0.3, 0.02)):
        P = _line(length)
        n_est, steps_est = estimate_track(robot, P, 101, step)
        T = track(robot, P, max_step=step, certify=False)
        steps = sum(len(b.s) - 1 for b in T.branches)
        assert 0.5 * len(T.s) <= n_est <= 2 * len(T.s), (n_est, len(T.s))
        assert 0.5 * steps <= steps_est <= 2 * steps, (steps_est, steps)


def test_progress_reports_s_and_the_certified_steps(robot):
    calls = []
    T = track(robot, _line(0.05), progress=lambda *a: calls.append(a))
    s = [done for stage, done, _ in calls if stage == "tracking"]
    assert s == sorted(s) and s[-1] == 1.0
    cert = [(done, total) for stage, done, total in calls if stage == "certifying"]
    steps = sum(len(b.s) - 1 for b in T.branches)
    assert cert[-1] == (steps, steps) and [c[0] for c in cert] == list(range(1, steps + 1))


def test_progress_only_on_a_terminal_and_never_with_json(monkeypatch):
    import sys

    assert _track_progress(True) is None  # pytest's stderr is no terminal
    monkeypatch.setattr(sys.stderr, "isatty", lambda: True, raising=False)
    assert _track_progress(False) is None  # --json
    assert callable(_track_progress(True))
    res = CliRunner().invoke(main, ["track", "--no-certify", "--samples", "5", "--json", *LINE[:7], "--end", "1.52", "0", "0.5", "0.1", "0.2", "0.3"])
    assert res.exit_code == 0 and "tracking" not in res.output.split("{", 1)[0]
