"""The viewer plays a motion plan: the offline page of `transpressor plan --html` (headless chromium)."""

import numpy as np
import pytest
from browser import chromium
from click.testing import CliRunner
from test_explore import _reset, browser, page, server  # noqa: F401  (the explorer's fixtures, this module's own instances)

from transpressor import Transpressor
from transpressor.cli import main
from transpressor.motion import LinearMove, plan
from transpressor.poses import pose_from_xyz_rpy
from viz.record import recording_viewer
from viz.scene import plan_scene

# The README's plan case ("Motion along tool paths"): branch 2 ends at a fold, one change of solution.
START = (-0.396, 0.9299, -1.4873, -0.5225, 1.057, 2.3387)
END = (-0.3085, 0.7503, -1.2135, 0.2599, 0.9529, 3.1287)
Q0 = (-0.9313, -2.6228, 1.1781, -2.2809, -2.2466, 0.7072)
OPTIONS = {"samples": 21, "certify": False}  # cheap: sampled steps, the reconfiguration still certified
ROBOT = Transpressor()


def _args(start=START, end=END):
    return ["plan", "--start", *map(str, start), "--end", *map(str, end), "--samples", "21", "--no-certify"]


@pytest.fixture(scope="module")
def readme_plan():
    path = LinearMove(pose_from_xyz_rpy(START[:3], START[3:]), pose_from_xyz_rpy(END[:3], END[3:]))
    return path, plan(ROBOT, path, start=np.array(Q0), start_tol=1e-3, **OPTIONS)


def test_plan_scene_follows_the_tool_path_and_marks_the_segments(readme_plan):
    path, P = readme_plan
    assert P.feasible and [s.kind for s in P.segments] == ["follow", "reconfigure", "follow"]
    data = plan_scene(ROBOT, recording_viewer(), P, frames=200)
    q = np.array(data["q"])
    np.testing.assert_allclose(data["det_j"], ROBOT.det_jacobian(q), atol=1e-12)
    np.testing.assert_allclose(q[0], P.trajectory[0], atol=1e-12)
    np.testing.assert_allclose(q[-1], P.trajectory[-1], atol=1e-12)
    # frames on the path (s given) put the tool on the path's pose at that s (interpolated, so to ~1e-3)
    on = [k for k, s in enumerate(data["s"]) if s is not None]
    assert len(on) > 20
    X = path.poses(np.array([data["s"][k] for k in on]))
    assert np.abs(ROBOT.fk(q[on])[:, :3, 3] - X[:, :3, 3]).max() < 5e-3
    # the segments tile [0, 1] in order; the reconfiguration keeps its certified bound inside its band
    segs = data["segments"]
    assert len(segs) == len(P.segments) and segs[0]["t0"] == 0 and segs[-1]["t1"] == pytest.approx(1)
    assert all(a["t1"] == b["t0"] for a, b in zip(segs, segs[1:]))
    re_ = segs[1]
    inside = [k for k, t in enumerate(data["t"]) if re_["t0"] < t < re_["t1"]]
    assert inside and all(data["s"][k] is None for k in inside)
    assert np.abs(np.array(data["det_j"])[inside]).min() >= re_["bound"] * (1 - 1e-9)
    assert re_["bound"] == pytest.approx(P.segments[1].certificate.lower_bound)


def test_infeasible_plan_writes_no_scene(readme_plan):
    path, _ = readme_plan
    bad = plan(ROBOT, LinearMove(pose_from_xyz_rpy([9, 9, 9], [0, 0, 0]), pose_from_xyz_rpy([9, 9, 9.1], [0, 0, 0])), **OPTIONS)
    assert not bad.feasible
    with pytest.raises(ValueError, match="infeasible"):
        plan_scene(ROBOT, recording_viewer(), bad)


def test_cli_plan_html_plays_the_plan_in_chromium(tmp_path, readme_plan):
    from playwright.sync_api import sync_playwright

    _, P = readme_plan
    out = tmp_path / "plan.html"
    r = CliRunner().invoke(main, [*_args(), "--from", *map(str, Q0), "--html", str(out)])
    assert r.exit_code == 0, r.output
    errors = []
    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=chromium(), args=["--no-sandbox", "--use-angle=swiftshader", "--enable-unsafe-swiftshader"])
        pg = b.new_page(viewport={"width": 900, "height": 650})
        pg.on("pageerror", lambda e: errors.append(str(e)))
        pg.route("**/*", lambda route: route.abort() if not route.request.url.startswith("file:") else route.continue_())
        pg.goto(out.as_uri())
        pg.wait_for_selector("#plan-segments li", timeout=20000)
        items = pg.locator("#plan-segments li")
        assert items.count() == len(P.segments)
        assert [items.nth(k).get_attribute("data-kind") for k in range(items.count())] == [s.kind for s in P.segments]
        # the reconfiguration is announced as such while it plays
        pg.wait_for_function("document.getElementById('path-title').dataset.kind === 'reconfigure'", timeout=15000)
        assert "reconfigure: certified change of solution" in pg.inner_text("#path-title")
        assert "|det J| \u2265" in pg.inner_text("#path-title")
        r1 = pg.inner_text("#detj-readout")
        shot1 = pg.screenshot()
        pg.wait_for_timeout(1500)
        r2 = pg.inner_text("#detj-readout")
        shot2 = pg.screenshot()
        b.close()
    assert not errors, errors
    assert r1 != r2 and "det J = " in r1 and "segment " in r1
    assert shot1 != shot2


def test_cli_plan_html_refuses_an_infeasible_plan(tmp_path):
    out = tmp_path / "bad.html"
    r = CliRunner().invoke(main, [*_args((9, 9, 9, 0, 0, 0), (9, 9, 9.1, 0, 0, 0)), "--html", str(out)])
    assert r.exit_code == 1
    assert "INFEASIBLE" in r.output and r.output.strip().splitlines()[-1].endswith(f"; not written: {out}")
    assert not out.exists()


# ----------------------------------------------------------------- the explorer's tool path box

def _fill(pg, prefix, values):
    for name, v in zip(("x", "y", "z", "roll", "pitch", "yaw"), values):
        pg.fill(f"#{prefix}-{name}", str(v))


def test_explorer_plans_from_the_selected_row_and_plays_the_plan(page, server, readme_plan):
    from viz.explore import PLAN_SAMPLES

    path, _ = readme_plan
    _fill(page, "pose", START)
    done = "&".join(f"{k}={v}" for k, v in zip(("x", "y", "z", "roll", "pitch", "yaw"), START))
    # the last solve is the one of the whole start pose (each filled field asks for one)
    page.wait_for_function(f"explorer.query && explorer.query.indexOf({done!r}) === 0 && "
                           "document.querySelectorAll('#solutions tr[data-ik]').length == 8", timeout=30000)
    qs = np.array(page.evaluate("explorer.meta.solutions.map(function (s) { return s.q; })"))
    i = int(np.argmin(np.abs(np.angle(np.exp(1j * (qs - np.array(Q0))))).max(axis=1)))
    page.click(f'#solutions tr[data-ik="{i}"]')
    assert page.inner_text("#plan-start") == f"from IKS {i}"
    _fill(page, "end", END)
    page.click("#plan")
    page.wait_for_function("document.querySelectorAll('#plan-segments li').length > 0", timeout=60000)
    expected = plan(ROBOT, path, start=qs[i], samples=PLAN_SAMPLES, certify=False)  # independent run, same options
    kinds = page.evaluate("Array.prototype.map.call(document.querySelectorAll('#plan-segments li'), function (li) { return li.dataset.kind; })")
    assert kinds == [s.kind for s in expected.segments] and "reconfigure" in kinds
    assert "sampled" in page.inner_text("#plan-info")
    assert page.is_visible("#plan-segments") and page.is_visible("#detj-plot")
    r1, shot1 = page.inner_text("#detj-readout"), page.screenshot()
    page.wait_for_timeout(1200)
    r2, shot2 = page.inner_text("#detj-readout"), page.screenshot()
    assert r1 != r2 and shot1 != shot2
    assert not page.errors, page.errors
    # bad input and an unreachable end: a message, the server still answers
    page.fill("#end-x", "")
    page.click("#plan")
    page.wait_for_function("document.getElementById('plan-info').textContent.indexOf('end_x is missing') >= 0", timeout=30000)
    _fill(page, "end", (9, 9, 9, 0, 0, 0))
    page.click("#plan")
    page.wait_for_function("document.getElementById('plan-info').textContent.indexOf('no plan:') === 0", timeout=60000)
    assert page.is_visible("#plan-info.bad")
    assert server[0].poll() is None
    assert [e for e in page.errors if "status of 400" not in e] == []  # the 400 above is logged by Chromium, on purpose
    page.errors.clear()
    _reset(page)
