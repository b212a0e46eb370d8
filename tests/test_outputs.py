"""Atomic outputs (issue 20): a failed write leaves the old file whole, concurrent writers leave
one complete file, errors name the file; `plan` writes no trajectory of an infeasible plan."""

import errno
import os
import stat
import threading

import numpy as np
import pytest
from click.testing import CliRunner

from transpressor import outputs
from transpressor.cli import main

ENOSPC = OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))


def _leftovers(d):
    return sorted(p.name for p in d.iterdir() if p.name.startswith("."))


def test_a_write_failing_midway_leaves_the_old_file(tmp_path):
    f = tmp_path / "m.npz"
    f.write_bytes(b"the good old file")

    def half_then_full_disk(fh):
        fh.write(b"x" * 100_000)
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    with pytest.raises(OSError) as exc:
        outputs.write_with(f, half_then_full_disk)
    assert exc.value.errno == errno.ENOSPC and exc.value.filename == str(f)
    assert f.read_bytes() == b"the good old file" and _leftovers(tmp_path) == []

    with pytest.raises(ZeroDivisionError):  # any exception of the writer: same
        outputs.write_with(f, lambda fh: (fh.write(b"y" * 10), 1 / 0))
    assert f.read_bytes() == b"the good old file" and _leftovers(tmp_path) == []


def test_concurrent_writers_leave_one_complete_file(tmp_path):
    """Two jobs writing the same -o exited 0 with interleaved bytes."""
    f = tmp_path / "out.bin"
    parts = 50
    contents = {name: [bytes([name]) * 10_000] * parts for name in (ord("a"), ord("b"))}
    turn = threading.Barrier(2)

    def writer(name):
        def write(fh):
            for part in contents[name]:
                fh.write(part)
                fh.flush()
                turn.wait()  # both writers advance in lock step: their writes interleave in time
        outputs.write_with(f, write)

    threads = [threading.Thread(target=writer, args=(n,)) for n in contents]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    data = f.read_bytes()
    assert data in {b"".join(c) for c in contents.values()}  # one whole file, not a mix
    assert _leftovers(tmp_path) == []


def test_outputs_get_the_permissions_a_plain_open_gives(tmp_path):
    new = outputs.write_text(tmp_path / "a.txt", "x")
    umask = os.umask(0)
    os.umask(umask)
    assert stat.S_IMODE(new.stat().st_mode) == 0o666 & ~umask
    old = tmp_path / "b.txt"
    old.write_text("old")
    old.chmod(0o640)
    outputs.write_text(old, "new")
    assert stat.S_IMODE(old.stat().st_mode) == 0o640 and old.read_text() == "new"


def test_a_symlink_at_the_output_is_replaced_not_written_through(tmp_path):
    target = tmp_path / "target.txt"
    target.write_text("keep")
    (tmp_path / "out.txt").symlink_to(target)
    outputs.write_text(tmp_path / "out.txt", "new")
    assert target.read_text() == "keep" and (tmp_path / "out.txt").read_text() == "new"
    assert not (tmp_path / "out.txt").is_symlink()


def _failing_savefig(monkeypatch):
    """Figure.savefig writes part of the image, then the disk is full."""
    from matplotlib.figure import Figure

    def savefig(self, fname, *a, **k):
        data = b"\x89PNG partial"
        if hasattr(fname, "write"):
            fname.write(data)
        else:
            with open(fname, "wb") as fh:
                fh.write(data)
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(Figure, "savefig", savefig)


def test_cli_plot_on_a_full_disk_keeps_the_old_plot_and_names_it(tmp_path, monkeypatch):
    out = tmp_path / "counts.png"
    args = ["counts", "--family", "zaxis", "--resolution", "20", "-o", str(out)]
    assert CliRunner().invoke(main, args).exit_code == 0
    good = out.read_bytes()
    _failing_savefig(monkeypatch)
    r = CliRunner().invoke(main, args)
    assert r.exit_code == 1
    assert r.output.strip().splitlines()[-1] == f"Error: No space left on device: {out}"
    assert out.read_bytes() == good and _leftovers(tmp_path) == []


def test_cli_map_on_a_full_disk_keeps_the_old_data(tmp_path, monkeypatch):
    """A rerun that failed on a full disk replaced the good m.npz and left m.png at 0 bytes."""
    out = tmp_path / "m.png"
    args = ["map", "--resolution", "6", "-o", str(out)]
    assert CliRunner().invoke(main, args).exit_code == 0
    good = {p.name: p.read_bytes() for p in (tmp_path / "m.png", tmp_path / "m.npz")}
    real = np.savez_compressed

    def savez_compressed(file, **arrays):
        real(file, **arrays)
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))  # the last block did not fit

    monkeypatch.setattr(np, "savez_compressed", savez_compressed)
    r = CliRunner().invoke(main, args)
    assert r.exit_code == 1 and f"Error: No space left on device: {tmp_path / 'm.npz'}" in r.output
    monkeypatch.undo()
    _failing_savefig(monkeypatch)
    r = CliRunner().invoke(main, args)
    assert r.exit_code == 1 and f"Error: No space left on device: {out}" in r.output
    assert {p.name: p.read_bytes() for p in (tmp_path / "m.png", tmp_path / "m.npz")} == good
    assert _leftovers(tmp_path) == []


def test_a_map_and_its_data_are_replaced_together_or_not_at_all(tmp_path, monkeypatch):
    out = tmp_path / "m.png"
    assert CliRunner().invoke(main, ["map", "--resolution", "6", "-o", str(out)]).exit_code == 0
    good = {p.name: p.read_bytes() for p in (tmp_path / "m.png", tmp_path / "m.npz")}
    _failing_savefig(monkeypatch)
    r = CliRunner().invoke(main, ["map", "--resolution", "8", "-o", str(out)])  # other data, then the plot fails
    assert r.exit_code == 1 and r.output.strip().splitlines()[-1] == f"Error: No space left on device: {out}"
    assert {p.name: p.read_bytes() for p in (tmp_path / "m.png", tmp_path / "m.npz")} == good
    assert _leftovers(tmp_path) == []


def test_cli_urdf_output_is_atomic(tmp_path, monkeypatch):
    out = tmp_path / "r.urdf"
    assert CliRunner().invoke(main, ["urdf", "-o", str(out)]).exit_code == 0
    good = out.read_text()
    assert good.startswith("<?xml") or "<robot" in good
    real_fsync = os.fsync

    def fsync(fd):
        raise OSError(errno.EIO, os.strerror(errno.EIO))

    monkeypatch.setattr(os, "fsync", fsync)
    r = CliRunner().invoke(main, ["urdf", "--a2", "4", "-o", str(out)])
    monkeypatch.setattr(os, "fsync", real_fsync)
    assert r.exit_code == 1 and f"Error: Input/output error: {out}" in r.output
    assert out.read_text() == good


# ----------------------------------------------------------------------------- plan -o
ISSUE_PLAN = ["plan", "--start", "1.5", "0", "0.5", "0.1", "0.2", "0.3", "--end", "8", "0", "0.5", "0.1", "0.2", "0.3",
              "--samples", "21", "--no-certify"]  # the issue's command, cheaper: still infeasible at s = 0.61


def test_an_infeasible_plan_writes_no_trajectory(tmp_path):
    """`plan -o p.npy --html p.html` on an infeasible plan exited 1 with no Error: line and wrote a
    309-row trajectory covering 61% of the path."""
    npy, html, plot = tmp_path / "p.npy", tmp_path / "p.html", tmp_path / "p.png"
    np.save(npy, np.full((3, 6), 7.0))  # an earlier, good trajectory
    r = CliRunner().invoke(main, [*ISSUE_PLAN, "-o", str(npy), "--html", str(html), "--plot", str(plot)])
    assert r.exit_code == 1
    last = r.output.strip().splitlines()[-1]
    assert last.startswith("Error: the plan is infeasible: infeasible from every start: from branch 0: ")
    assert last.endswith(f"; not written: {npy}, {html}")
    assert "ends at a fold at s = 0.6" in last
    np.testing.assert_array_equal(np.load(npy), np.full((3, 6), 7.0))  # untouched
    assert not html.exists()
    assert plot.exists()  # the diagnostic plot is drawn, titled INFEASIBLE


def test_a_bad_from_leaves_the_old_trajectory(tmp_path):
    """A bad --from overwrote p.npy with a (0, 6) array."""
    npy = tmp_path / "p.npy"
    np.save(npy, np.full((3, 6), 7.0))
    r = CliRunner().invoke(main, [*ISSUE_PLAN, "--from", "0", "0", "0", "0", "0", "0", "-o", str(npy)])
    assert r.exit_code == 1
    last = r.output.strip().splitlines()[-1]
    assert last.startswith("Error: the plan is infeasible: start is not an IKS of the start pose") and last.endswith(f"; not written: {npy}")
    np.testing.assert_array_equal(np.load(npy), np.full((3, 6), 7.0))


def test_two_maps_saved_at_once_to_one_file_leave_one_whole_file(tmp_path, monkeypatch):
    """Two jobs writing the same -o both exited 0 with interleaved bytes. Here two maps save their
    .npz to one path at the same time, their writes forced to alternate (lock step)."""
    import io

    from transpressor import Transpressor
    from transpressor.maps import CountMap, count_map, workspace_spec

    maps = [count_map(workspace_spec(Transpressor(), np.eye(3), "xz", off, 4, None, "t"), progress=False) for off in (0.0, 0.5)]
    assert not np.array_equal(maps[0].count, maps[1].count) or maps[0].spec != maps[1].spec
    real = np.savez_compressed
    parts = 20
    turn = threading.Barrier(2, timeout=30)

    def savez_compressed(file, **arrays):  # the real bytes, written in `parts` writes, in turn with the other writer
        buf = io.BytesIO()
        real(buf, **arrays)
        data = buf.getvalue()
        cuts = np.linspace(0, len(data), parts + 1).astype(int)
        fh = file if hasattr(file, "write") else open(file, "wb")
        try:
            for a, b in zip(cuts[:-1], cuts[1:]):
                fh.write(data[a:b])
                fh.flush()
                turn.wait()
        finally:
            if fh is not file:
                fh.close()

    monkeypatch.setattr(np, "savez_compressed", savez_compressed)
    f = tmp_path / "m.npz"
    errors = []

    def save(m):
        try:
            m.save(f)
        except BaseException as exc:  # noqa: BLE001  (checked below)
            errors.append(exc)

    threads = [threading.Thread(target=save, args=(m,)) for m in maps]
    for t in threads:
        t.start()
    for t in threads:
        t.join(60)
    monkeypatch.undo()
    assert errors == []
    loaded = CountMap.load(f)  # one whole, readable file ...
    assert any(np.array_equal(loaded.count, m.count) and loaded.spec == m.spec for m in maps)  # ... of one of the two maps
    assert _leftovers(tmp_path) == []
