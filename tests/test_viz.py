import os
import re
import queue
import signal
import socket
import subprocess
import sys
import threading
import time

import numpy as np
import psutil
import pytest
from browser import live_screenshots, screenshot
from click.testing import CliRunner

from transpressor import Transpressor
from transpressor.cli import main
from transpressor.poses import paper_pose
from viz.server import exposure_warning
from viz.record import start_viewer
from viz.scene import CLASS_HEX, show_solutions

ROOT = __import__("pathlib").Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def viewer():
    vis = start_viewer()
    yield vis
    vis.window.server.close()


def _shots(layout, tmp_path):
    """Screenshots (800 x 600) of the page and of the same page (same camera) without the arms."""
    v = show_solutions(Transpressor(), paper_pose(), layout=layout)
    full = tmp_path / f"{layout}.html"
    full.write_text(v.page())
    v.viewer["ik"].delete()
    v.meta = {**v.meta, "solutions": []}  # and no labels
    empty = tmp_path / f"{layout}_empty.html"
    empty.write_text(v.page())
    img = screenshot(full.as_uri(), tmp_path / f"{layout}.png")
    ref = screenshot(empty.as_uri(), tmp_path / f"{layout}_empty.png")
    return v, img, ref


def _hue_deg(img):
    from matplotlib.colors import rgb_to_hsv

    hsv = rgb_to_hsv(np.clip(img, 0, 1))
    return hsv[..., 0] * 360, hsv[..., 1], hsv[..., 2]


def test_static_grid_fills_the_frame_in_four_separated_class_hues(tmp_path):
    v, img, ref = _shots("grid", tmp_path)
    assert len(v.visualizers) == 16 and all(n.startswith("ik/class_") for n in v.nodes)
    text = (tmp_path / "grid.html").read_text()
    # Self-contained, offline: every script inlined, nothing loaded from elsewhere.
    assert "<script>" in text and not re.search(r"<script[^>]*\ssrc=|<link[^>]*href=", text)
    assert "<title>Transpressor: 16 IKS of the paper&#x27;s pose" in text
    changed = np.abs(img - ref).max(axis=2) > 0.05
    assert changed.mean() > 0.06, changed.mean()  # the robots and their labels cover > 6 % of 800 x 600
    rows = np.flatnonzero(changed.any(axis=1))
    cols = np.flatnonzero(changed.any(axis=0))
    assert np.ptp(rows) > 0.6 * img.shape[0] and np.ptp(cols) > 0.6 * img.shape[1]  # spread over the frame
    hue, sat, val = _hue_deg(img)
    coloured = changed & (sat > 0.35) & (val > 0.2)
    centres = []
    for k, hexc in enumerate(CLASS_HEX):
        h0 = _hue_deg(np.array([[_rgb(hexc)]]))[0][0, 0]
        d = (hue - h0 + 180) % 360 - 180
        near = coloured & (np.abs(d) < 15)
        assert near.sum() > 400, (k, int(near.sum()))  # each class is clearly present
        centres.append((h0 + np.degrees(np.angle(np.exp(1j * np.radians(d[near])).mean()))) % 360)
    gaps = [abs((a - b + 180) % 360 - 180) for i, a in enumerate(centres) for b in centres[i + 1:]]
    assert min(gaps) > 50, centres  # the measured class hues are far apart on the hue circle
    if os.environ.get("UPDATE_SCREENSHOT"):
        __import__("shutil").copy(tmp_path / "grid.png", ROOT / "docs" / "solutions_16.png")


def _rgb(hexc):
    return [int(hexc[k:k + 2], 16) / 255 for k in (1, 3, 5)]


def test_overlay_draws_the_markers_over_the_robots():
    """Target frame, circle S and p5 are drawn through the arms (no depth test, drawn last)."""
    v = show_solutions(Transpressor(), paper_pose(), layout="overlay")
    markers = [c for c in v.viewer.window.commands if b"renderOrder" in c]
    assert len(markers) == 4 + 16  # three axes and circle S once, one p5 per IKS
    assert all(b"depthTest" in c for c in markers)


def test_live_server_shows_the_scene(viewer, tmp_path):
    v = show_solutions(Transpressor(), paper_pose(), layout="overlay", viewer=viewer)
    live, empty = live_screenshots(v.viewer.url(), tmp_path, [lambda: None, lambda: viewer["ik"].delete()])
    assert (np.abs(live - empty).max(axis=2) > 0.05).mean() > 0.005


def test_path_animation_loops_with_a_det_j_readout(tmp_path):
    v = show_solutions(Transpressor(), paper_pose(), layout="overlay", path=(4, 13))
    assert any("certified" in m for m in v.messages)
    html = tmp_path / "path.html"
    html.write_text(v.page())
    # After the first 4 s pass the robot still moves (a loop, not a one-shot animation that stops).
    a, b = (screenshot(html.as_uri(), tmp_path / f"{t}.png", budget_ms=t) for t in (5000, 6000))
    moved = (np.abs(a - b).max(axis=2) > 0.05).sum()
    assert moved > 200, moved
    path = v.meta["path"]
    det = Transpressor().det_jacobian(np.array(path["q"]))
    assert np.all(np.abs(det) >= path["bound"] - 1e-12)


def test_path_between_classes_is_refused_with_a_message(viewer):
    v = show_solutions(Transpressor(), paper_pose(), viewer=viewer, path=(0, 5))
    assert any("no certified path" in m for m in v.messages)


def test_cli_view_bad_input_gives_messages(tmp_path):
    r = CliRunner().invoke(main, ["view", "--path", "0", "99", "--html", str(tmp_path / "x.html"), "--no-server"])
    assert r.exit_code != 0 and "solution indices" in r.output and "Traceback" not in r.output
    r = CliRunner().invoke(main, ["view", "--path", "0", "4", "--html", str(tmp_path / "z.html"), "--no-server"])
    assert r.exit_code != 0 and "no certified path between solutions 0 and 4: impossible" in r.output
    assert not (tmp_path / "z.html").exists()  # never a page that looks like an animation
    r = CliRunner().invoke(main, ["view", "--xyz", "20", "0", "0", "--html", str(tmp_path / "y.html"), "--no-server"])
    assert r.exit_code == 0 and "0 solutions" in r.output and (tmp_path / "y.html").exists()
    r = CliRunner().invoke(main, ["view", "--no-server"])
    assert r.exit_code != 0 and "--html" in r.output


# ----------------------------------------------------------------- exposure and child processes (issue 12)
def _start_view(tmp_path, *extra):
    """``transpressor view`` serving, as a subprocess; returns it, its stdout lines so far and a stderr reader."""
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    cmd = [sys.executable, "-m", "transpressor.cli", "view", "--xyz", "1", "1", "1", "--html", str(tmp_path / "v.html"), *extra]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    lines: queue.Queue = queue.Queue()
    threading.Thread(target=lambda: [lines.put(line) for line in proc.stdout], daemon=True).start()
    out = []
    deadline = time.monotonic() + 120
    while not any("live meshcat viewer at" in line for line in out):
        assert proc.poll() is None, (out, proc.stderr.read())
        try:
            out.append(lines.get(timeout=max(0.1, deadline - time.monotonic())))
        except queue.Empty:
            proc.kill()
            pytest.fail(f"no live viewer within 120 s: {out}")
    return proc, out


def _listening(pids):
    socks = []
    for pid in pids:
        try:
            socks += [c for c in psutil.Process(pid).net_connections("inet") if c.status == psutil.CONN_LISTEN]
        except psutil.NoSuchProcess:
            pass
    return socks


def _gone(pids, timeout=5.0):
    """Every pid has ended (a zombie of a re-parented child counts: it holds no socket)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        alive = []
        for pid in pids:
            try:
                if psutil.Process(pid).status() != psutil.STATUS_ZOMBIE:
                    alive.append(pid)
            except psutil.NoSuchProcess:
                pass
        if not alive:
            return True
        time.sleep(0.1)
    return False


def _port_free(port):
    """Nothing listens on ``port`` (SO_REUSEADDR: the closed connections' TIME_WAIT does not count)."""
    with socket.socket() as s:
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            s.bind(("127.0.0.1", port))
        except OSError:
            return False
    return True


def test_view_serves_on_loopback_only_and_sigterm_ends_the_server(tmp_path):
    proc, out = _start_view(tmp_path)
    try:
        children = [c.pid for c in psutil.Process(proc.pid).children(recursive=True)]
        assert children, "the meshcat server should be a child process"
        socks = _listening([proc.pid, *children])
        ports = {c.laddr.port for c in socks}
        url = next(line for line in out if "live meshcat viewer at" in line)
        assert len(socks) >= 2 and any(f":{p}/" in url for p in ports), (socks, url)  # zmq and http
        assert all(c.laddr.ip == "127.0.0.1" for c in socks), socks
    finally:
        proc.send_signal(signal.SIGTERM)
    proc.wait(10)
    assert _gone(children), "a child outlived SIGTERM to the viewer"
    assert all(_port_free(p) for p in ports)
    assert proc.stderr.read().count("warning") == 0


def test_view_on_all_interfaces_warns_and_its_server_dies_with_a_sigkilled_parent(tmp_path):
    proc, out = _start_view(tmp_path, "--host", "0.0.0.0")
    try:
        children = [c.pid for c in psutil.Process(proc.pid).children(recursive=True)]
        socks = _listening(children)
        # The browser side on every interface as asked; the ZeroMQ command socket stays on loopback.
        assert {c.laddr.ip for c in socks} == {"0.0.0.0", "127.0.0.1"}, socks
    finally:
        proc.kill()
    proc.wait(10)
    assert _gone(children), "the meshcat server outlived its SIGKILLed parent"
    err = proc.stderr.read()
    assert "reachable from other machines" in err and len([x for x in err.splitlines() if "warning" in x]) == 1


def test_view_without_server_prints_no_url(tmp_path):
    r = CliRunner().invoke(main, ["view", "--xyz", "1", "1", "1", "--html", str(tmp_path / "n.html"), "--no-server"])
    assert r.exit_code == 0 and (tmp_path / "n.html").exists(), r.output
    assert "http" not in r.output and "offline viewer written to" in r.output
    r = CliRunner().invoke(main, ["view", "--no-server", "--html", str(tmp_path / "m.html"), "--host", "0.0.0.0"])
    assert r.exit_code != 0 and "--host" in r.output


def test_python_viewer_is_loopback_and_close_frees_it():
    vis = start_viewer()
    server = vis.window.server
    socks = _listening([server.pid])
    assert len(socks) == 2 and all(c.laddr.ip == "127.0.0.1" for c in socks), socks
    server.close()
    assert server.proc.returncode is not None and all(_port_free(c.laddr.port) for c in socks)


def test_exposure_warning_only_off_loopback():
    for host in ("127.0.0.1", "127.0.0.2", "::1", "localhost"):
        assert exposure_warning(host) is None
    for host in ("0.0.0.0", "::", "192.168.1.5", "myhost.example"):
        assert "reachable from other machines" in exposure_warning(host)


def test_view_on_a_host_that_is_not_this_machine_is_a_clear_error():
    r = CliRunner().invoke(main, ["view", "--host", "192.0.2.1"])  # TEST-NET-1: never a local address
    assert r.exit_code != 0 and "192.0.2.1" in r.output and "Traceback" not in r.output


def test_colours_one_hue_per_sign_pair_members_by_lightness():
    import colorsys

    from viz.scene import solution_colours

    ids = np.array([0, 1, 2, 3, 0, 1, 2, 3, 0, 0, 4])  # 4: near-singular
    hls = np.array([colorsys.rgb_to_hls(*c) for c in solution_colours(ids)])
    for k in range(4):
        members = hls[ids == k]
        assert np.ptp(members[:, 0]) < 1e-9  # one hue per class
        assert len(np.unique(np.round(members[:, 1], 6))) == len(members)  # told apart by lightness
    hues = [hls[ids == k][0, 0] * 360 for k in range(4)]
    assert min(abs((a - b + 180) % 360 - 180) for i, a in enumerate(hues) for b in hues[i + 1:]) > 60
    assert hls[-1, 2] < 0.05  # the near-singular IKS is grey
