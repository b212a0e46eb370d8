"""The explorer (``transpressor explore``) driven in real headless Chromium through Playwright."""

import json
import os
import queue
import shutil
import subprocess
import sys
import threading
import time
import urllib.error
import urllib.request
from pathlib import Path

import numpy as np
import psutil
import pytest
from browser import chromium

from transpressor import Transpressor
from transpressor.poses import pose_from_xyz_rpy

ROOT = Path(__file__).resolve().parents[1]
GENERIC = {"x": 1.5, "y": 0.7, "z": 1.2, "roll": 0.3, "pitch": 0.5, "yaw": 0.7}
FLAGS = ["--no-sandbox", "--use-angle=swiftshader", "--enable-unsafe-swiftshader"]


@pytest.fixture(scope="module")
def server():
    """``transpressor explore --port 0 --no-browser`` as a subprocess; yields (process, url)."""
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    proc = subprocess.Popen(
        [sys.executable, "-m", "transpressor.cli", "explore", "--port", "0", "--no-browser"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env,
    )
    lines: queue.Queue = queue.Queue()
    threading.Thread(target=lambda: [lines.put(x) for x in proc.stdout], daemon=True).start()
    try:
        line = lines.get(timeout=60)
    except queue.Empty:
        proc.kill()
        pytest.fail("the explorer printed no URL within 60 s")
    assert line.startswith("explorer at http://127.0.0.1:") and "/?token=" in line, line
    yield proc, line.split()[2]  # the page's URL, with its token
    proc.terminate()
    proc.wait(10)


@pytest.fixture(scope="module")
def browser():
    exe = chromium()  # Debian's chromium: skip (locally) or fail (CI) without it; never a download
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=exe, args=FLAGS)
        yield b
        b.close()


@pytest.fixture(scope="module")
def page(browser, server):
    """One page on the explorer for the module (loading is the slow part); collects page and
    console errors. Each test leaves it at the paper's pose (:func:`_reset`)."""
    pg = browser.new_page(viewport={"width": 1280, "height": 720})
    errors = []
    pg.on("pageerror", lambda e: errors.append(f"pageerror: {e}"))
    pg.on("console", lambda m: errors.append(f"console: {m.text}") if m.type == "error" else None)
    pg.goto(server[1])
    pg.wait_for_function("document.querySelectorAll('#solutions tr[data-ik]').length > 0", timeout=30000)
    pg.errors = errors
    yield pg
    pg.close()


def _reset(pg):
    pg.click("#reset")
    pg.wait_for_function("document.querySelectorAll('#solutions tr[data-ik]').length == 16 && !document.getElementById('message').textContent", timeout=30000)


def _rows(pg):
    return pg.locator("#solutions tbody tr[data-ik]")


def _scene_shot(pg):
    import matplotlib.image as mpimg
    from io import BytesIO

    pg.wait_for_timeout(400)  # two frames of the render loop
    return mpimg.imread(BytesIO(pg.locator("#scene canvas").screenshot()), format="png")[..., :3]


def test_opens_at_the_papers_pose_with_16_rows_4_classes_and_no_errors(page):
    assert _rows(page).count() == 16
    assert page.locator("#legend [data-class]").count() == 4
    assert "paper's pose" in page.locator("#summary").text_content()
    for field in ("pose-x", "pose-y", "pose-z", "pose-roll", "pose-pitch", "pose-yaw", "a2", "d4", "a5", "d1"):
        assert page.locator(f"#{field}").count() == 1
    assert page.locator("#pairs td[data-status]").count() == 16 * 15
    assert page.title().startswith("Transpressor explorer")
    assert page.errors == []


def test_a_generic_pose_gives_the_exact_solvers_solutions(page):
    T = pose_from_xyz_rpy([GENERIC[k] for k in ("x", "y", "z")], [GENERIC[k] for k in ("roll", "pitch", "yaw")])
    exact = Transpressor().ik(T, method="exact")
    assert exact.count not in (0, 16)  # a pose that tells the new table from the old one
    for k, v in GENERIC.items():
        page.fill(f"#pose-{k}", str(v))  # an input event each: the page recomputes live
    # Wall time is not asserted (a loaded 2-core machine varies 10x); the wait only bounds a hang.
    # On an idle machine the table updates in well under a second.
    page.wait_for_function("document.getElementById('summary').textContent.includes('p_E = (1.5, 0.7, 1.2)')", timeout=60000)
    assert _rows(page).count() == exact.count
    shown = np.array([[float(td.text_content()) for td in _rows(page).nth(r).locator("td").all()[1:7]] for r in range(exact.count)])
    assert np.allclose(np.sort(shown, axis=0), np.sort(exact.q, axis=0), atol=1.5e-3)  # the table prints 3 decimals
    assert page.errors == []
    _reset(page)


def test_clicking_a_row_solos_that_robot_and_changes_the_view(page):
    before = _scene_shot(page)
    _rows(page).nth(5).click()
    after = _scene_shot(page)
    changed = (np.abs(after - before).max(axis=2) > 0.05).mean()
    assert changed > 0.01, changed
    assert page.locator("#solutions tr.selected").get_attribute("data-ik") == "5"
    visible = page.evaluate("explorer.meta.solutions.map(s => TV.shown(viewer, s.node))")
    assert visible == [i == 5 for i in range(16)]
    # The keys step on; clicking the selected row again shows them all.
    page.keyboard.press("ArrowDown")
    assert page.locator("#solutions tr.selected").get_attribute("data-ik") == "6"
    page.keyboard.press("p")
    page.keyboard.press("p")
    assert page.locator("#solutions tr.selected").get_attribute("data-ik") == "4"
    _rows(page).nth(4).click()
    assert all(page.evaluate("explorer.meta.solutions.map(s => TV.shown(viewer, s.node))"))
    assert page.errors == []


def test_legend_toggles_a_class(page):
    entry = page.locator('#legend [data-class="2"]')
    members = page.evaluate("explorer.meta.classes.find(c => c.k == 2).members")
    entry.click()
    visible = page.evaluate("explorer.meta.solutions.map(s => TV.shown(viewer, s.node))")
    assert [not v for v in visible] == [i in members for i in range(16)]
    entry.click()
    assert all(page.evaluate("explorer.meta.solutions.map(s => TV.shown(viewer, s.node))"))


def test_pair_matrix_plays_a_certified_path_and_explains_an_impossible_one(page):
    page.locator('#pairs td[data-i="0"][data-j="4"]').click()
    info = page.locator("#pair-info").text_content()
    assert "impossible" in info and "opposite signs" in info
    page.wait_for_selector('#pairs td[data-status="certified"]', timeout=30000)
    cell = page.locator('#pairs td[data-status="certified"]').first
    i, j = int(cell.get_attribute("data-i")), int(cell.get_attribute("data-j"))
    cell.click()
    page.wait_for_selector("#path-box:not([hidden])", timeout=30000)
    first = page.locator("#detj-readout").text_content()
    # The playback runs and the readout follows it (software WebGL: allow slow frames).
    page.wait_for_function(f"document.getElementById('detj-readout').textContent != {json.dumps(first)}", timeout=30000)
    assert f"IKS {i} \u2192 {j}" in page.locator("#path-title").text_content()
    # Its det J never comes nearer to 0 than the certified bound (an independent recomputation).
    path = page.evaluate("explorer.player.path")
    det = Transpressor().det_jacobian(np.array(path["q"]))
    assert np.all(np.abs(det) >= path["bound"]) and np.allclose(det, path["det_j"])
    page.click("#stop-path")
    assert page.locator("#path-box").is_hidden()
    assert page.errors == []


def test_bad_input_shows_a_message_and_the_server_keeps_running(page, server):
    page.fill("#a2", "-1")
    page.wait_for_function("document.getElementById('message').textContent.includes('a2 must be > 0')", timeout=30000)
    page.fill("#a2", "3")
    page.fill("#pose-x", "20")
    page.wait_for_function("document.getElementById('message').textContent.includes('unreachable')", timeout=30000)
    assert _rows(page).count() == 0
    base, token = server[1].split("?token=")
    auth = {"X-Transpressor-Token": token}
    with pytest.raises(urllib.error.HTTPError) as err:
        urllib.request.urlopen(urllib.request.Request(base + "api/solve?x=abc&y=0&z=1&roll=0&pitch=0&yaw=0&a2=3&d4=2&a5=0.5&d1=0", headers=auth))
    assert err.value.code == 400 and "x must be a number" in json.load(err.value)["error"]
    assert server[0].poll() is None
    assert json.load(urllib.request.urlopen(urllib.request.Request(base + "api/default", headers=auth)))["a2"] == 3.0
    page.errors.clear()  # the 400s above are logged by Chromium as failed loads, on purpose
    _reset(page)


def test_the_page_needs_its_token_and_keeps_it_out_of_the_address_bar(page, browser, server):
    base = server[1].split("?")[0]
    # the page opened with the printed URL: the address bar drops the token, the API calls
    # carry it (the table above filled), and a reload gets in with the page's cookie
    assert page.url == base
    page.reload()
    page.wait_for_function("document.querySelectorAll('#solutions tr[data-ik]').length == 16", timeout=30000)
    assert page.errors == []
    # another browser context (no cookie) without the token gets nothing
    other = browser.new_page()
    try:
        response = other.goto(base)
        assert response.status == 403 and "no token" in other.content()
        assert other.evaluate("fetch('/api/default').then(r => r.status)") == 403
    finally:
        other.close()


def test_a_plan_the_page_gives_up_is_stopped_on_the_server(page, server):
    # A certified plan takes minutes here; a new input makes its answer moot: the page aborts
    # the request, and the server kills the process that was computing it.
    workers = {c.pid for c in psutil.Process(server[0].pid).children()}
    assert len(workers) == 2
    page.check("#plan-certify")
    page.click("#plan")
    page.wait_for_function("document.getElementById('plan-info').textContent.startsWith('planning')", timeout=10000)
    page.wait_for_timeout(1500)  # the request reaches the plan lane's process
    page.fill("#pose-z", "2.3")
    page.wait_for_function("document.getElementById('summary').textContent.includes('2.3')", timeout=60000)
    end = time.monotonic() + 30
    while time.monotonic() < end and workers <= {c.pid for c in psutil.Process(server[0].pid).children()}:
        time.sleep(0.1)
    now = {c.pid for c in psutil.Process(server[0].pid).children()}
    assert len(workers - now) == 1 and len(now) == 2, (workers, now)  # one killed, a spare started
    assert page.locator("#plan-info").text_content() == ""
    page.uncheck("#plan-certify")
    assert page.errors == []
    _reset(page)


def test_listens_on_loopback_only(server):
    proc, url = server
    port = int(url.split("?")[0].rsplit(":", 1)[1].strip("/"))
    socks = [c for c in psutil.Process(proc.pid).net_connections("inet") if c.status == psutil.CONN_LISTEN]
    assert socks and {c.laddr.port for c in socks} == {port}, socks
    assert all(c.laddr.ip == "127.0.0.1" for c in socks), socks


def test_worker_processes_end_with_the_explorer():
    # the path and plan lanes' processes (killed to cancel work) die with a parent killed -9
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    proc = subprocess.Popen([sys.executable, "-m", "transpressor.cli", "explore", "--port", "0", "--no-browser"],
                            stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True, env=env)
    try:
        assert proc.stdout.readline().startswith("explorer at ")
        workers = psutil.Process(proc.pid).children()
        assert len(workers) == 2 and all("viz.explore" in " ".join(w.cmdline()) for w in workers)
    finally:
        proc.kill()
        proc.wait(10)
    _gone, alive = psutil.wait_procs(workers, timeout=10)
    assert not alive, alive


def test_screenshot_for_the_readme(page, tmp_path):
    page.locator('#pairs td[data-status="certified"]').first.click()  # a certified path playing
    page.wait_for_selector("#path-box:not([hidden])", timeout=30000)
    page.wait_for_timeout(1500)
    page.screenshot(path=tmp_path / "explorer.png")
    if os.environ.get("UPDATE_SCREENSHOT"):
        shutil.copy(tmp_path / "explorer.png", ROOT / "docs" / "explorer.png")
    assert (tmp_path / "explorer.png").stat().st_size > 10000


def test_explorer_api_keeps_the_command_lines_cell():
    # the robot of `explore --tool ... --base ...`: the page starts at the TCP pose whose flange
    # pose is the paper's, and solves it in world/TCP terms with the cell's tool and base
    from transpressor import Transpressor
    from transpressor.poses import pose_from_xyz_rpy
    from viz.explore import default_inputs, make_robot, solve

    cell = Transpressor(tool=pose_from_xyz_rpy([0, 0, 0.2], [0, 0, 0.4]), base=pose_from_xyz_rpy([0.5, -0.3, 0.1], [0, 0, 0.6]))
    args = {k: str(v) for k, v in default_inputs(cell).items()}
    assert make_robot(args, cell) == cell
    out = solve(args, cell)
    sols = out["meta"]["solutions"]
    assert len(sols) == 16
    T = cell.fk(np.array([s["q"] for s in sols]))
    np.testing.assert_allclose(T, np.broadcast_to(T[0], T.shape), atol=1e-9)  # one TCP pose for all
    args["a2"] = "3.2"  # the page changes a length: tool and base stay
    changed = make_robot(args, cell)
    assert changed.a2 == 3.2 and changed.tool is not None and changed.base is not None
