"""Count maps: grid geometry, agreement with the closed-form law and with single IK calls,
symmetries of the count, identical counts on every Dask engine, plot and CLI."""

import numpy as np
import pytest
from click.testing import CliRunner
from matplotlib.colors import to_rgb
from matplotlib.image import imread

from transpressor.chunked import Engine
from transpressor.cli import main
from transpressor.counts import COUNT_COLOURS
from transpressor.maps import (
    CountMap,
    MapSpec,
    count_map,
    family_law,
    orientation_spec,
    plot_map,
    slice_poses,
    workspace_spec,
)
from transpressor.poses import pose_from_xyz_rpy

GENERIC_R = pose_from_xyz_rpy((0, 0, 0), (0.3, 0.5, 0.7))[:3, :3]


@pytest.mark.parametrize("plane,normal", [("xz", 1), ("yz", 0), ("xy", 2)])
def test_slice_poses_lie_in_the_plane_with_the_orientation(robot, plane, normal):
    spec = workspace_spec(robot, GENERIC_R, plane, offset=0.7, resolution=9)
    T = slice_poses(spec, slice(2, 5))
    assert T.shape == (27, 4, 4)
    np.testing.assert_allclose(T[:, normal, 3], 0.7)
    np.testing.assert_allclose(T[:, :3, :3], np.broadcast_to(GENERIC_R, (27, 3, 3)))
    u, v = spec.axes()
    iu, iv = [i for i in range(3) if i != normal]
    np.testing.assert_allclose(T[:9, iu, 3], u)  # u fastest
    np.testing.assert_allclose(T[::9, iv, 3], v[2:5])


def test_orientation_slice_z_axis_directions(robot):
    spec = orientation_spec(robot, (1.0, 0.5, 1.5), resolution=7)
    T = slice_poses(spec, slice(None))
    u, v = spec.axes()
    uu, vv = np.meshgrid(u, v)
    ze = np.stack([np.sin(vv) * np.cos(uu), np.sin(vv) * np.sin(uu), np.cos(vv)], -1).reshape(-1, 3)
    np.testing.assert_allclose(T[:, :3, 2], ze, atol=1e-12)
    np.testing.assert_allclose(T[:, :3, 3], np.broadcast_to([1.0, 0.5, 1.5], (len(T), 3)))


def test_map_counts_equal_single_ik_calls(robot):
    spec = workspace_spec(robot, GENERIC_R, "xz", resolution=30)
    m = count_map(spec, progress=False)
    rng = np.random.default_rng(3)
    T = slice_poses(spec, slice(None))
    for k in rng.choice(len(T), 40, replace=False):
        i, j = divmod(int(k), 30)
        assert m.count[i, j] == len(robot.ik(T[k]).q)
    assert set(m.histogram()) <= {0, 4, 8, 12, 16}


def test_vertical_map_equals_the_closed_form_law(robot):
    """Sect. 3.3's law (triangle inequalities) against the exact solver on every grid pose."""
    m = count_map(workspace_spec(robot, np.eye(3), "xz", resolution=120), progress=False)
    name, law = family_law(m)
    assert name == "vertical"
    assert np.mean(law == m.count) > 0.995
    assert family_law(count_map(workspace_spec(robot, GENERIC_R, resolution=4), progress=False)) is None


def test_count_depends_on_the_line_of_z_E_only(robot):
    """Rotating about z_E (psi) or flipping z_E changes nothing (Sect. 3.2: only S matters)."""
    p = (1.0, 0.5, 1.5)
    a = count_map(orientation_spec(robot, p, 40), progress=False).count
    b = count_map(orientation_spec(robot, p, 40, psi=1.0), progress=False).count
    assert np.mean(a == b) > 0.995
    c = a[:, :-1]  # drop phi = pi, the same directions as phi = -pi
    antipode = np.roll(c[::-1], -(c.shape[1] // 2), axis=1)  # (phi, theta) -> (phi + pi, pi - theta)
    assert np.mean(antipode == c) > 0.995
    assert len(np.unique(c)) > 1  # the slice is not trivially constant


def test_on_the_z1_axis_both_vertical_rows_are_continua(robot):
    """theta = 0 is exactly vertical, theta = pi only to rounding (sin(pi) = 1.2e-16): both rows
    are the continuum of Sect. 3.3 on the axis, and the z_E <-> -z_E symmetry holds on every row."""
    m = count_map(orientation_spec(robot, (0.0, 0.0, 2.236), 12), progress=False)
    assert m.infinite[0].all() and m.infinite[-1].all() and not m.infinite[1:-1].any()
    assert np.array_equal(m.count, m.count[::-1])


def test_map_bit_identical_on_two_local_workers_and_an_existing_cluster(robot, dask_scheduler):
    spec = workspace_spec(robot, GENERIC_R, "xz", resolution=48)
    local = count_map(spec, progress=False, rows_per_chunk=5)
    two = count_map(spec, engine=Engine(workers=2), progress=False, rows_per_chunk=5)
    existing = count_map(spec, engine=Engine(scheduler=dask_scheduler), progress=False, rows_per_chunk=7)
    for other in (two, existing):
        assert other.count.dtype == local.count.dtype
        assert np.array_equal(other.count, local.count) and np.array_equal(other.infinite, local.infinite)
    assert len(local.histogram()) >= 4


def test_map_resumes_and_round_trips(robot, tmp_path):
    spec = workspace_spec(robot, GENERIC_R, "yz", resolution=20, label="generic")
    full = count_map(spec, store=tmp_path / "s", rows_per_chunk=4, progress=False)
    chunks = sorted((tmp_path / "s").glob("chunk_*.npz"))
    assert len(chunks) == 5
    chunks[2].unlink()
    again = count_map(spec, store=tmp_path / "s", rows_per_chunk=4, progress=False)
    assert np.array_equal(full.count, again.count)
    full.save(tmp_path / "m.npz")
    back = CountMap.load(tmp_path / "m.npz")
    assert back.spec == spec and back.spec.label == "generic" and np.array_equal(back.count, full.count)


def test_plot_shows_the_present_counts(robot, tmp_path):
    m = count_map(workspace_spec(robot, np.eye(3), "xz", resolution=60), progress=False)
    plot_map(m, tmp_path / "m.png")
    img = imread(tmp_path / "m.png")[..., :3]
    for k in m.histogram():
        assert np.any(np.all(np.abs(img - to_rgb(COUNT_COLOURS[k])) < 0.02, axis=-1)), k
    o = count_map(orientation_spec(robot, (0.0, 0.0, 1.5), 20), progress=False)
    plot_map(o, tmp_path / "o.png")
    assert imread(tmp_path / "o.png").shape[1] > imread(tmp_path / "o.png").shape[0]


def test_spec_validation(robot):
    with pytest.raises(ValueError, match="plane"):
        workspace_spec(robot, np.eye(3), "xw")
    with pytest.raises(ValueError, match="rotation"):
        workspace_spec(robot, np.diag([1.0, 1.0, -1.0]))
    with pytest.raises(ValueError, match="range"):
        MapSpec(robot=(3, 2, 0.5, 0), kind="workspace", u=(1.0, 0.0, 10), v=(0.0, 1.0, 10))
    with pytest.raises(ValueError, match="finite"):
        orientation_spec(robot, (np.nan, 0, 0))


def _run(*args):
    return CliRunner().invoke(main, list(args))


def test_cli_default_map_is_400_by_400(tmp_path):
    """The README command (default robot, generic orientation, 400 x 400)."""
    out = _run("map", "-o", str(tmp_path / "map.png"))
    assert out.exit_code == 0, out.output
    assert "160000 poses" in out.output
    with np.load(tmp_path / "map.npz") as z:
        assert z["count"].shape == (400, 400)
    assert not (tmp_path / "map.chunks").exists()  # removed after success


def test_cli_map_errors(tmp_path):
    o = str(tmp_path / "m.png")
    assert "not both" in _run("map", "--rpy", "0", "0", "0", "--family", "vertical", "-o", o).output
    assert "--at" in _run("map", "--at", "1", "0", "1", "--rpy", "0", "0", "0", "-o", o).output
    assert _run("map", "--workers", "0", "-o", o).exit_code != 0
    bad = _run("map", "--workers", "2", "--scheduler", "tcp://127.0.0.1:1", "-o", o)
    assert bad.exit_code != 0 and "not both" in bad.output
    assert "a5" in _run("map", "--a5", "-1", "-o", o).output
    assert "Traceback" not in _run("map", "--extent", "1", "0", "0", "1", "-o", o).output


# Fault injection on a map's chunk store: every damaged, foreign or implausible chunk is
# recomputed with a warning naming it, so the map is always the undamaged one.

FAULT_SPEC_ARGS = dict(plane="xz", resolution=24)  # 24 rows in 6 chunks of 4 rows (chunk_00000..chunk_00005)


def _forge(f, edit):
    """Rewrite chunk ``f`` with ``edit(payload)`` applied and a *valid* record (job, index and a
    checksum of the edited payload), so only the layout check can catch it."""
    import json

    from transpressor.chunkstore import META, payload_digest

    with np.load(f) as z:
        data = {k: z[k] for k in z.files}
    rec = json.loads(str(data.pop(META)))
    data = edit(data)
    rec["sha256"] = payload_digest(data)
    np.savez(f, **data, **{META: np.array(json.dumps(rec))})


def _truncate(store, robot):
    f = store / "chunk_00002.npz"
    f.write_bytes(f.read_bytes()[:-200])
    return f


def _swap(store, robot):
    import shutil

    shutil.copy(store / "chunk_00003.npz", store / "chunk_00005.npz")
    return store / "chunk_00005.npz"


def _foreign(store, robot):
    import shutil

    other = store.parent / "other"
    count_map(workspace_spec(robot, GENERIC_R, offset=0.5, **FAULT_SPEC_ARGS), store=other, rows_per_chunk=4, progress=False)
    shutil.copy(other / "chunk_00002.npz", store / "chunk_00002.npz")
    return store / "chunk_00002.npz"


def _forged(edit, index=1):
    def damage(store, robot):
        _forge(store / f"chunk_{index:05d}.npz", edit)
        return store / f"chunk_{index:05d}.npz"

    return damage


def _set(d, name, where, value):
    d[name] = d[name].copy()
    d[name][where] = value
    return d


FAULTS = {
    "truncated": _truncate,
    "swapped 3 over 5": _swap,
    "foreign job": _foreign,
    "count 17": _forged(lambda d: _set(d, "count", (0, 0), 17)),
    "negative count": _forged(lambda d: _set(d, "count", (2, 5), -4)),
    "fewer rows": _forged(lambda d: {k: v[:3] for k, v in d.items()}),
    "int16 counts": _forged(lambda d: {**d, "count": d["count"].astype(np.int16)}),
    "count at a continuum": _forged(lambda d: _set(_set(d, "count", (1, 1), 4), "infinite", (1, 1), True)),
    "missing array": _forged(lambda d: {"count": d["count"]}),
}


@pytest.fixture(scope="module")
def fault_reference(robot):
    return count_map(workspace_spec(robot, GENERIC_R, **FAULT_SPEC_ARGS), progress=False)


@pytest.mark.parametrize("fault", list(FAULTS))
def test_damaged_chunk_is_recomputed_not_mixed_in(robot, tmp_path, caplog, fault, fault_reference):
    spec = workspace_spec(robot, GENERIC_R, **FAULT_SPEC_ARGS)
    store = tmp_path / "s"
    count_map(spec, store=store, rows_per_chunk=4, progress=False)
    assert len(list(store.glob("chunk_*.npz"))) == 6
    bad = FAULTS[fault](store, robot)
    caplog.clear()
    with caplog.at_level("WARNING", logger="transpressor.chunkstore"):
        again = count_map(spec, store=store, rows_per_chunk=4, progress=False)
    assert np.array_equal(again.count, fault_reference.count) and np.array_equal(again.infinite, fault_reference.infinite)
    [warning] = [r.getMessage() for r in caplog.records]
    assert warning.startswith(f"{bad}: ") and warning.endswith("; recomputing it") and "\n" not in warning


def test_missing_job_json_with_changed_parameters_gives_the_new_map(robot, tmp_path, caplog):
    """The review's case: job.json lost, rerun with other parameters into the same store."""
    store = tmp_path / "s"
    count_map(workspace_spec(robot, GENERIC_R, **FAULT_SPEC_ARGS), store=store, rows_per_chunk=4, progress=False)
    (store / "job.json").unlink()
    moved = workspace_spec(robot, GENERIC_R, offset=0.5, **FAULT_SPEC_ARGS)
    with caplog.at_level("WARNING", logger="transpressor.chunkstore"):
        m = count_map(moved, store=store, rows_per_chunk=4, progress=False)
    ref = count_map(moved, progress=False)
    assert np.array_equal(m.count, ref.count)
    assert not np.array_equal(ref.count, count_map(workspace_spec(robot, GENERIC_R, **FAULT_SPEC_ARGS), progress=False).count)
    assert sum("belongs to another job" in r.getMessage() for r in caplog.records) == 6


def _py(*args, **kw):
    import subprocess
    import sys

    return subprocess.Popen([sys.executable, "-m", "transpressor.cli", *args], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, **kw)


def _last_line(text: str) -> str:
    return [s for s in text.replace("\r", "\n").splitlines() if s.strip()][-1]


@pytest.fixture(scope="module")
def map400(tmp_path_factory):
    """The counts of `transpressor map --resolution 400`, run uninterrupted in-process."""
    out = tmp_path_factory.mktemp("ref") / "ref.png"
    assert _run("map", "-o", str(out)).exit_code == 0
    with np.load(out.with_suffix(".npz")) as z:
        return z["count"], z["infinite"]


def _wait_for_chunks(store, n, proc, timeout=120):
    import time

    deadline = time.time() + timeout
    while len(list(store.glob("chunk_*.npz"))) < n and time.time() < deadline and proc.poll() is None:
        time.sleep(0.01)


def test_kill_9_then_resume_gives_the_uninterrupted_map(tmp_path, map400):
    import signal

    out = tmp_path / "m.png"
    store = tmp_path / "m.chunks"
    proc = _py("map", "-o", str(out))  # 400 x 400: 40 chunks of 10 rows
    _wait_for_chunks(store, 3, proc)
    proc.send_signal(signal.SIGKILL)
    proc.communicate(timeout=30)
    assert proc.returncode == -signal.SIGKILL
    kept = len(list(store.glob("chunk_*.npz")))
    assert 3 <= kept < 40
    again = _py("map", "-o", str(out))  # the OS released the dead run's lock
    _, err = again.communicate(timeout=300)
    assert again.returncode == 0, err
    assert "recomputing" not in err and "in use" not in err  # the kept chunks were whole and reused
    with np.load(out.with_suffix(".npz")) as z:
        assert np.array_equal(z["count"], map400[0]) and np.array_equal(z["infinite"], map400[1])
    assert not store.exists()


def test_two_runs_on_one_store(tmp_path, map400):
    """A second run while the first holds the store is refused at once with one line; the
    first finishes with the right map (and if it finished first, the second one is right too)."""
    a, b = tmp_path / "a.png", tmp_path / "b.png"
    store = tmp_path / "shared"
    proc = _py("map", "-o", str(a), "--store", str(store))
    _wait_for_chunks(store, 1, proc)
    second = _run("map", "-o", str(b), "--store", str(store))
    _, err = proc.communicate(timeout=300)
    assert proc.returncode == 0, err
    if second.exit_code != 0:
        assert second.output.splitlines()[-1] == f"Error: store {store} is in use by another run (pid {proc.pid})"
        assert not b.with_suffix(".npz").exists()
    else:  # the first run was already done and gone
        with np.load(b.with_suffix(".npz")) as z:
            assert np.array_equal(z["count"], map400[0])
    with np.load(a.with_suffix(".npz")) as z:
        assert np.array_equal(z["count"], map400[0]) and np.array_equal(z["infinite"], map400[1])


def test_cli_refuses_a_store_held_by_another_run(tmp_path, robot):
    from transpressor.chunked import ChunkStore

    import os

    store = tmp_path / "held"
    with ChunkStore(store, {"what": "someone else's job"}):
        r = _run("map", "--resolution", "16", "-o", str(tmp_path / "m.png"), "--store", str(store))
        assert r.exit_code != 0 and "Traceback" not in r.output
        assert r.output.splitlines()[-1] == f"Error: store {store} is in use by another run (pid {os.getpid()})"
        r = _run("map", "--resolution", "16", "-o", str(tmp_path / "m.png"), "--store", str(store), "--fresh")
        assert r.exit_code != 0 and "in use" in r.output  # --fresh does not pull a store away from its run
        assert (store / "job.json").exists()


def test_cli_unreachable_scheduler_fails_fast_with_one_line(tmp_path):
    import time

    t = time.monotonic()
    proc = _py("map", "--resolution", "16", "--scheduler", "tcp://127.0.0.1:1", "--connect-timeout", "1",
               "-o", str(tmp_path / "m.png"))
    _, err = proc.communicate(timeout=60)
    assert proc.returncode != 0 and time.monotonic() - t < 15
    assert "Traceback" not in err
    assert _last_line(err).startswith("Error: cannot reach scheduler tcp://127.0.0.1:1: ")
    assert not (tmp_path / "m.npz").exists()


def test_cli_help_warns_about_trusting_the_scheduler():
    out = " ".join(_run("map", "--help").output.split())
    assert "runs code from that cluster in this process" in out and "use only clusters you trust" in out
    assert "--connect-timeout SECONDS" in out and "default: 10.0" in out
