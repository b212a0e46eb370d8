"""The explorer's server locked down (issue 20): Host and Origin allow-lists (DNS rebinding),
the token, cancelled work of clients that went away, separate bounded lanes, bounded inputs."""

import http.client
import json
import socket
import time
from urllib.parse import urlencode

import numpy as np
import psutil
import pytest

from transpressor.validation import bounded_number
from viz.explore import ExplorerServer, HostCheck, allowed_hosts, default_inputs

POSE = {k: repr(v) for k, v in default_inputs().items()}  # the paper's pose and design
END = {"end_" + k: POSE[k] for k in ("x", "y", "z", "roll", "pitch", "yaw")}
MOVE = {**POSE, **END, "end_z": repr(float(POSE["z"]) + 0.2)}  # the page's default move: up 0.2


@pytest.fixture(scope="module")
def server():
    with ExplorerServer() as s:
        yield s


def request(port, target, headers=None, host=None, timeout=60):
    """GET ``target`` with exactly these headers (``Host`` included): (status, headers, body)."""
    c = http.client.HTTPConnection("127.0.0.1", port, timeout=timeout)
    c.putrequest("GET", target, skip_host=True, skip_accept_encoding=True)
    c.putheader("Host", host if host is not None else f"127.0.0.1:{port}")
    for k, v in (headers or {}).items():
        c.putheader(k, v)
    c.endheaders()
    r = c.getresponse()
    body = r.read().decode("utf-8", "replace")
    c.close()
    return r.status, r.headers, body


def api(server, endpoint, params, headers=None, **kw):
    status, _, body = request(server.port, f"/api/{endpoint}?{urlencode(params)}",
                              {"X-Transpressor-Token": server.token, **(headers or {})}, **kw)
    return status, json.loads(body)


def test_start_url_carries_a_fresh_token():
    with ExplorerServer() as a, ExplorerServer() as b:
        assert a.url == f"http://127.0.0.1:{a.port}/?token={a.token}" and a.base_url + f"?token={a.token}" == a.url
        assert a.token != b.token and len(a.token) >= 40  # secrets.token_urlsafe(32)


def test_cli_refuses_a_bad_allow_host_naming_it():
    from click.testing import CliRunner

    from transpressor.cli import main

    r = CliRunner().invoke(main, ["explore", "--no-browser", "--port", "0", "--allow-host", "http://robot.lan"])
    assert r.exit_code == 2 and "--allow-host" in r.output and "'http://robot.lan' must be a host name" in r.output


def test_wrong_host_gets_403_even_with_the_token(server):
    # DNS rebinding: a page of evil.example whose name now resolves to 127.0.0.1 sends its own name
    for host in (f"evil.example:{server.port}", f"127.0.0.1:{server.port + 1}", "127.0.0.1", ""):
        status, _, body = request(server.port, f"/api/default?token={server.token}", host=host)
        assert status == 403, host
        assert "Host" in json.loads(body)["error"] and "not allowed" in json.loads(body)["error"]
        status, _, body = request(server.port, f"/?token={server.token}", host=host)
        assert status == 403 and "Host" in body
        # meshcat's script and ours are public code, but a rebound name reads nothing either
        assert request(server.port, "/static/explore.js", host=host)[0] == 403
    for host in (f"localhost:{server.port}", f"[::1]:{server.port}", f"LOCALHOST:{server.port}"):
        assert request(server.port, f"/api/default?token={server.token}", host=host)[0] == 200, host
    assert request(server.port, "/static/explore.js")[0] == 200


def test_cross_site_origin_gets_403(server):
    for origin in ("http://evil.example", f"http://evil.example:{server.port}", "null", f"https://127.0.0.1:{server.port}"):
        status, body = api(server, "default", {}, {"Origin": origin})
        assert status == 403 and "Origin" in body["error"], origin
    # a request made by another site's page (an <img src>, a fetch), as the browser labels it
    for site in ("cross-site", "same-site"):  # same-site: a page of localhost:another-port
        status, body = api(server, "default", {}, {"Sec-Fetch-Site": site})
        assert status == 403 and "another site" in body["error"], site
    status, body = api(server, "default", {}, {"Origin": f"http://127.0.0.1:{server.port}", "Sec-Fetch-Site": "same-origin"})
    assert status == 200 and body["a2"] == 3.0


def test_missing_or_wrong_token_gets_403_and_no_work(server):
    port = server.port
    status, _, body = request(port, "/")
    assert status == 403 and "no token" in body and "?token=" in body
    status, _, body = request(port, "/?token=wrong")
    assert status == 403 and "wrong token" in body
    for headers, target in (({}, "/api/solve?" + urlencode(POSE)),
                            ({"X-Transpressor-Token": "wrong"}, "/api/solve?" + urlencode(POSE)),
                            ({}, "/api/plan?" + urlencode({**MOVE, "certify": "1", "token": server.token[:-1]})),
                            # the page's cookie is an ambient credential: an <img src> of the same site carries it
                            ({"Cookie": f"transpressor-explore-{port}={server.token}"}, "/api/solve?" + urlencode(POSE))):
        status, _, body = request(port, target, headers)
        assert status == 403 and "token" in json.loads(body)["error"], (headers, target)
    assert server.lanes["plan"].running == 0 and server.lanes["plan"].waiting == 0  # nothing was queued


def test_right_token_gets_200_and_the_page_keeps_it(server):
    port = server.port
    status, headers, body = request(port, f"/?token={server.token}")
    assert status == 200 and f'<meta name="transpressor-token" content="{server.token}">' in body
    cookie = headers["Set-Cookie"]
    assert cookie.startswith(f"transpressor-explore-{port}={server.token};")
    assert "HttpOnly" in cookie and "SameSite=Strict" in cookie and "Path=/" in cookie
    assert headers["X-Frame-Options"] == "DENY"  # no other page frames it
    # a reload of / without the token gets in with the cookie
    assert request(port, "/", {"Cookie": f"transpressor-explore-{port}={server.token}"})[0] == 200
    # but not a navigation started by another page of the site (localhost:another-port)
    status, _, body = request(port, "/", {"Cookie": f"transpressor-explore-{port}={server.token}", "Sec-Fetch-Site": "same-site"})
    assert status == 403 and "no token" in body
    assert request(port, f"/?token={server.token}", {"Sec-Fetch-Site": "cross-site"})[0] == 200  # a link with the token
    status, body = api(server, "solve", POSE)
    assert status == 200 and body["meta"]["count"] == 16
    status, _, body = request(port, "/api/solve?" + urlencode({**POSE, "token": server.token}))
    assert status == 200 and json.loads(body)["meta"]["count"] == 16


def test_allow_host_adds_a_name():
    with ExplorerServer(allow_hosts=("robot.lan", "Alias:8000")) as s:
        assert request(s.port, f"/api/default?token={s.token}", host=f"robot.lan:{s.port}")[0] == 200
        assert request(s.port, f"/api/default?token={s.token}", host="alias:8000")[0] == 200
        assert request(s.port, f"/api/default?token={s.token}", host="alias:8001")[0] == 403
    assert allowed_hosts(8765) == {"127.0.0.1:8765", "localhost:8765", "[::1]:8765"}
    # listening on every interface (after its warning): other machines may use an address, never a name
    wide, local = HostCheck(allowed_hosts(8765, "0.0.0.0"), 8765, "0.0.0.0"), HostCheck(allowed_hosts(8765), 8765, "127.0.0.1")
    assert "10.1.2.3:8765" in wide and "10.1.2.3:8765" not in local and "[fe80::1]:8765" in wide
    assert "evil.example:8765" not in wide and "10.1.2.3:8766" not in wide and "localhost:8765" in local
    for bad, msg in (("http://robot.lan", "host name or address"), ("::1", "in brackets"), ("robot.lan:http", "the port must be a number")):
        with pytest.raises(ValueError, match=msg):
            ExplorerServer(allow_hosts=(bad,))


def test_the_command_lines_cell_reaches_the_worker_processes():
    # path and plan run in child processes: the cell (tool, base) travels with each job
    from transpressor import Transpressor
    from transpressor.poses import pose_from_xyz_rpy

    cell = Transpressor(tool=pose_from_xyz_rpy([0, 0, 0.2], [0, 0, 0.4]), base=pose_from_xyz_rpy([0.5, -0.3, 0.1], [0, 0, 0.6]))
    with ExplorerServer(cell=cell) as s:
        args = {k: repr(v) for k, v in default_inputs(cell).items()}
        status, body = api(s, "solve", args)
        assert status == 200 and body["meta"]["count"] == 16
        classes = [x["class"] for x in body["meta"]["solutions"]]
        j = next(k for k in range(16) if classes[k] != classes[0])
        status, body = api(s, "path", {**args, "i": "0", "j": str(j)})
        assert status == 200 and body["status"] == "impossible" and "opposite signs" in body["reason"]
        assert body["reason"] == api(s, "solve", args)[1]["pairs"][0][j]["reason"]  # the same verdict in-process
        status, body = api(s, "path", {**args, "i": "0", "j": "0"})
        assert status == 400 and body["error"] == "i and j must name two different solutions, got 0 twice"


def test_end_x_1e308_is_a_400_naming_it_not_nan_geometry(server):
    status, body = api(server, "plan", {**MOVE, "end_x": "1e308"})
    assert status == 400
    assert body["error"] == "end_x must be finite and within [-1e+06, 1e+06] m, got 1e+308"
    for name, value, msg in (("x", "1e308", "x must be finite and within"), ("end_yaw", "inf", "end_yaw must be finite"),
                             ("end_roll", "1e4", "end_roll must be finite and within [-1000, 1000] rad"),
                             ("y", "nan", "y must be finite"), ("a5", "1e300", "a5 must be finite"),
                             ("end_y", "", "end_y is missing"), ("end_z", "abc", "end_z must be a number, got 'abc'"),
                             ("certify", "yes", "certify must be 0 or 1, got 'yes'"),
                             ("end_xx", "1", "unknown parameter 'end_xx'")):
        status, body = api(server, "plan", {**MOVE, name: value})
        assert status == 400 and body["error"].startswith(msg), (name, body)
        assert "\n" not in body["error"]
    status, body = api(server, "solve", {**POSE, "z": "-1e308"})
    assert status == 400 and body["error"].startswith("z must be finite and within")


def test_poses_out_of_reach_give_an_empty_result_not_nan(server):
    status, body = api(server, "plan", {**MOVE, "end_x": "1e6"})  # the largest accepted: far out of reach
    assert status == 200 and body["feasible"] is False and body["reason"] == "the end pose is out of reach: it has no IKS"
    status, body = api(server, "solve", {**POSE, "x": "-1e6"})
    assert status == 200 and body["meta"]["count"] == 0
    assert np.all(np.isfinite(body["meta"]["camera"]["lo"] + body["meta"]["camera"]["hi"]))
    assert _float32_arrays(body["commands"]) and all(np.all(np.isfinite(a)) for a in _float32_arrays(body["commands"]))


def _float32_arrays(commands):
    """Every Float32Array (msgpack extension 23) in meshcat's commands: the scene's geometry."""
    import base64

    import msgpack

    found = []

    def hook(code, data):
        if code == 23:
            found.append(np.frombuffer(data, dtype="<f4"))
        return None

    for c in commands:
        msgpack.unpackb(base64.b64decode(c), ext_hook=hook, strict_map_key=False)
    return found


def test_bounded_number_uses_the_validation_layers_dtype_rules():
    assert bounded_number(np.float32(1.5), "x", 10) == 1.5 and bounded_number(-10, "x", 10) == -10.0
    for bad, msg in ((True, "x has dtype bool"), (1 + 2j, "x has complex dtype"), ("1", "x has non-numeric dtype"),
                     ([1.0], r"x must be one number, got shape \(1,\)"), (10.5, r"x must be finite and within \[-10, 10\] m, got 10.5"),
                     (float("nan"), "x must be finite")):
        with pytest.raises(ValueError, match=msg):
            bounded_number(bad, "x", 10, " m")


def _wait(cond, timeout=30.0):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if cond():
            return True
        time.sleep(0.05)
    return False


def _client(server, endpoint, params):
    c = socket.create_connection(("127.0.0.1", server.port))
    c.sendall(f"GET /api/{endpoint}?{urlencode(params)} HTTP/1.1\r\nHost: 127.0.0.1:{server.port}\r\n"
              f"X-Transpressor-Token: {server.token}\r\n\r\n".encode())
    return c


def test_disconnecting_clients_cancel_their_plans_and_a_solve_answers_within_2_s():
    # The audit's case: 10 certified plans from clients that went away blocked the next solve for
    # 478 s (one worker thread, no cancellation). A certified plan of this move takes minutes here.
    with ExplorerServer() as s:
        lane = s.lanes["plan"]
        assert api(s, "solve", POSE)[0] == 200  # the kernels loaded
        # The baseline: a solve of a new pose (no cache) with no plan running. A shared machine's
        # load varies 10x: 2 s is the bound on an idle machine, 3 baselines on a loaded one.
        t = time.monotonic()
        assert api(s, "solve", {**POSE, "x": "0.2"})[0] == 200
        baseline = time.monotonic() - t
        plan = {**MOVE, "certify": "1"}
        running = _client(s, "plan", plan)
        assert _wait(lambda: lane.running == 1), (lane.running, lane.waiting)
        worker = lane.pids[0] if lane.pids else None
        gone = [_client(s, "plan", {**plan, "end_y": f"{0.01 * k}"}) for k in range(1, 4)]
        assert _wait(lambda: lane.waiting == 3), (lane.running, lane.waiting)
        for c in gone:  # these go away while waiting: they leave the queue
            c.close()
        assert _wait(lambda: lane.waiting == 0, 10), (lane.running, lane.waiting)
        # a full queue answers 503 at once rather than piling work up
        queued = [_client(s, "plan", {**plan, "end_y": f"{0.02 * k}"}) for k in range(1, 5)]
        assert _wait(lambda: lane.waiting == 4), (lane.running, lane.waiting)
        status, body = api(s, "plan", plan, timeout=10)
        assert status == 503 and body["error"].startswith("busy: 4 /api/plan requests are already waiting")
        # while a plan runs and four wait, a solve of another pose answers within 2 s
        t = time.monotonic()
        status, body = api(s, "solve", {**POSE, "x": "0.3"}, timeout=30)
        elapsed = time.monotonic() - t
        assert status == 200 and body["meta"]["count"] > 0
        # the running plan's client goes away: its process is killed, the next (waiting) one
        # starts, and goes the same way with its client
        killed_before = lane.cancelled
        running.close()
        assert _wait(lambda: lane.cancelled == killed_before + 1, 10), (lane.cancelled, killed_before)
        # killed, then reaped by the lane's thread: allow it a moment (the pid is gone, not a zombie)
        assert worker is not None and _wait(lambda: not psutil.pid_exists(worker), 10), worker
        for c in queued:
            c.close()
        assert _wait(lambda: lane.running == 0 and lane.waiting == 0, 20), (lane.running, lane.waiting)
        assert _wait(lambda: all(not psutil.pid_exists(p) for p in lane.killed_pids), 10), lane.killed_pids
        assert _wait(lambda: len(lane.pids) == 1 and psutil.pid_exists(lane.pids[0]), 10)  # a spare, ready
        # the solve's time against a solve with no plan, before and after (the load of a shared
        # machine drifts): in the audit, it waited 478 s
        t = time.monotonic()
        assert api(s, "solve", {**POSE, "x": "0.25"})[0] == 200
        after = time.monotonic() - t
        print(f"solve while plans run: {elapsed:.3f} s (alone: {baseline:.3f} s before, {after:.3f} s after)")
        assert elapsed < max(2.0, 3 * max(baseline, after)), (elapsed, baseline, after)


def _upgrade(port, target, host=None, headers=None):
    """A websocket handshake (status 101 if accepted)."""
    return request(port, target, {"Upgrade": "websocket", "Connection": "Upgrade", "Sec-WebSocket-Version": "13",
                                  "Sec-WebSocket-Key": "dGhlIHNhbXBsZSBub25jZQ==", **(headers or {})}, host=host)[0]


def test_live_meshcat_server_checks_host_origin_and_token():
    from urllib.parse import urlsplit

    from viz.server import ViewerServer, host_allowed

    with ViewerServer() as v:
        url = urlsplit(v.web_url)
        port, token = url.port, url.query.removeprefix("token=")
        assert url.path == "/static/" and len(token) >= 40
        me = f"127.0.0.1:{port}"
        # the scene (websocket at /) needs the token: as the page's cookie or as ?token=
        assert _upgrade(port, "/") == 403
        assert _upgrade(port, "/?token=wrong") == 403
        assert _upgrade(port, f"/?token={token}", headers={"Origin": f"http://{me}"}) == 101
        status, headers, _ = request(port, f"/static/?token={token}")
        cookie = headers["Set-Cookie"].split(";")[0]
        assert status == 200 and "HttpOnly" in headers["Set-Cookie"] and "SameSite=Strict" in headers["Set-Cookie"]
        # the page's websocket carries the page's ?token= too (no cookie in another site's iframe)
        assert 'viewer.connect("ws://" + location.host + "/" + location.search)' in request(port, f"/static/?token={token}")[2]
        assert _upgrade(port, "/", headers={"Cookie": cookie, "Origin": f"http://{me}"}) == 101
        # another site's page: refused even with the cookie its browser would attach
        assert _upgrade(port, "/", headers={"Cookie": cookie, "Origin": "http://evil.example"}) == 403
        # DNS rebinding: a wrong Host, even with the token
        assert _upgrade(port, f"/?token={token}", host=f"evil.example:{port}") == 403
        assert request(port, "/static/", host=f"evil.example:{port}")[0] == 403
    assert host_allowed("localhost:7000", 7000, "127.0.0.1") and not host_allowed("localhost:7001", 7000, "127.0.0.1")
    assert not host_allowed("10.0.0.5:7000", 7000, "127.0.0.1") and host_allowed("10.0.0.5:7000", 7000, "0.0.0.0")
    assert not host_allowed("evil.example:7000", 7000, "0.0.0.0")


def test_a_worker_that_dies_is_an_internal_error_and_is_replaced():
    import os
    import signal

    with ExplorerServer() as s:
        lane = s.lanes["plan"]
        c = _client(s, "plan", {**MOVE, "certify": "1"})
        assert _wait(lambda: lane.running == 1), (lane.running, lane.waiting)
        os.kill(lane.pids[0], signal.SIGKILL)  # e.g. the kernel's OOM killer
        c.settimeout(30)
        answer = b""
        while b"}" not in answer:
            answer += c.recv(65536)
        c.close()
        head, body = answer.split(b"\r\n\r\n", 1)
        assert head.startswith(b"HTTP/1.1 500")
        assert json.loads(body) == {"error": "internal error: the worker process ended (exit code -9)"}
        assert _wait(lambda: len(lane.pids) == 1 and psutil.pid_exists(lane.pids[0]), 10)  # a new one
        assert lane.cancelled == 0 and lane.running == 0
        status, body = api(s, "plan", {**MOVE, "end_x": "1e6"})  # and it works
        assert status == 200 and body["reason"] == "the end pose is out of reach: it has no IKS"
