"""Hardened chunk stores (issue 20, "Data loss and exposure"): no link is followed, no FIFO
blocks, no forged header allocates, a read-only store is reused, an empty or foreign directory
is never used or emptied."""

import errno
import io
import json
import logging
import os
import threading
import zipfile

import numpy as np
import pytest
from click.testing import CliRunner

from transpressor.chunked import ChunkStore, Field, Layout, StoreError, StoreMismatch, remove_store, run_ranges
from transpressor.chunkstore import META, payload_digest
from transpressor.cli import main

CALLS: list[int] = []
SQUARES = Layout({"sq": Field("int64", (), 0, 100), "odd": Field("bool")})
REF = np.arange(10) ** 2


def squares_of(arg):
    _, a, b = arg
    CALLS.append(a)
    x = np.arange(a, b, dtype=np.int64)
    return {"sq": x**2, "odd": x % 2 == 1}


def run_squares(store, **kw):
    return run_ranges(squares_of, None, 10, 3, job={"what": "squares"}, layout=SQUARES, store=store, progress=False, **kw)


def _warnings(caplog):
    return [r.getMessage() for r in caplog.records if r.name == "transpressor.chunkstore"]


# ----------------------------------------------------------------------------- links, FIFOs, sizes
def test_a_lock_that_is_a_symlink_is_not_followed(tmp_path):
    """`mkdir m.chunks; ln -s ~/victim m.chunks/.lock; transpressor map -o m.png` wrote a PID into victim."""
    victim = tmp_path / "victim"
    victim.write_text("precious\n")
    store = tmp_path / "m.chunks"
    store.mkdir()
    (store / ".lock").symlink_to(victim)
    with pytest.raises(StoreError, match=rf"^{store / '.lock'} is a symbolic link; not following it"):
        run_squares(store)
    assert victim.read_text() == "precious\n"
    with pytest.raises(StoreError, match="symbolic link"):
        remove_store(store)
    assert victim.read_text() == "precious\n" and (store / ".lock").is_symlink()


def test_the_cli_names_the_linked_lock(tmp_path):
    victim = tmp_path / "victim"
    victim.write_text("precious\n")
    (tmp_path / "m.chunks").mkdir()
    (tmp_path / "m.chunks" / ".lock").symlink_to(victim)
    r = CliRunner().invoke(main, ["map", "--resolution", "4", "-o", str(tmp_path / "m.png")])
    assert r.exit_code == 1
    assert f"Error: {tmp_path / 'm.chunks' / '.lock'} is a symbolic link" in r.output
    assert victim.read_text() == "precious\n" and not (tmp_path / "m.png").exists()


def test_a_chunk_that_is_a_symlink_is_not_read_and_its_target_is_kept(tmp_path, caplog):
    run_squares(tmp_path / "s")
    other = tmp_path / "elsewhere.npz"
    os.replace(tmp_path / "s" / "chunk_00001.npz", other)
    before = other.read_bytes()
    (tmp_path / "s" / "chunk_00001.npz").symlink_to(other)
    CALLS.clear()
    with caplog.at_level(logging.WARNING, logger="transpressor.chunkstore"):
        out = run_squares(tmp_path / "s")
    assert CALLS == [3] and np.array_equal(out["sq"], REF)
    [w] = _warnings(caplog)
    assert w == f"{tmp_path / 's' / 'chunk_00001.npz'}: is a symbolic link, not followed; recomputing it"
    assert other.read_bytes() == before  # the link was replaced, never written through
    assert not (tmp_path / "s" / "chunk_00001.npz").is_symlink()


def _in_thread(fn, timeout=30.0):
    """Run ``fn`` in a daemon thread; (finished, result or exception)."""
    box = []

    def target():
        try:
            box.append(fn())
        except BaseException as exc:  # noqa: BLE001  (handed back to the test)
            box.append(exc)

    t = threading.Thread(target=target, daemon=True)
    t.start()
    t.join(timeout)
    return (not t.is_alive()), (box[0] if box else None)


def test_a_fifo_named_like_a_chunk_does_not_block(tmp_path, caplog):
    """A FIFO named chunk_00003.npz blocked `map` forever (open waits for a writer)."""
    store = tmp_path / "s"
    run_squares(store)
    (store / "chunk_00003.npz").unlink()
    os.mkfifo(store / "chunk_00003.npz")
    CALLS.clear()
    with caplog.at_level(logging.WARNING, logger="transpressor.chunkstore"):
        finished, out = _in_thread(lambda: run_squares(store))
    if not finished:  # unblock the reader so the thread ends
        fd = os.open(store / "chunk_00003.npz", os.O_WRONLY | os.O_NONBLOCK)
        os.close(fd)
    assert finished, "the run blocked on a FIFO"
    assert not isinstance(out, BaseException), out
    assert CALLS == [9] and np.array_equal(out["sq"], REF)
    [w] = _warnings(caplog)
    assert w == f"{store / 'chunk_00003.npz'}: is a FIFO; recomputing it"


def _forged_huge(f):
    """Chunk file ``f`` rewritten with a valid record and an ``sq`` member whose npy header
    claims shape (25, 1.6e13) int64 (3.2 PB) over a few real bytes."""
    with zipfile.ZipFile(f) as zf:
        members = {n: zf.read(n) for n in zf.namelist()}
    head = io.BytesIO()
    np.lib.format.write_array_header_1_0(head, {"descr": "<i8", "fortran_order": False, "shape": (25, 16_000_000_000_000)})
    members["sq.npy"] = head.getvalue() + b"\0" * 64
    with zipfile.ZipFile(f, "w", zipfile.ZIP_STORED) as zf:
        for n, data in members.items():
            zf.writestr(n, data)


def test_a_forged_huge_header_is_recomputed_with_a_warning(tmp_path, caplog):
    """A header claiming shape (25, 1.6e13) aborted every rerun with "out of memory (364 TiB)"."""
    store = tmp_path / "s"
    run_squares(store)
    _forged_huge(store / "chunk_00002.npz")
    CALLS.clear()
    with caplog.at_level(logging.WARNING, logger="transpressor.chunkstore"):
        out = run_squares(store)
    assert CALLS == [6] and np.array_equal(out["sq"], REF)
    [w] = _warnings(caplog)
    assert w.startswith(f"{store / 'chunk_00002.npz'}: unreadable (ValueError: sq.npy: header claims shape (25, 16000000000000)")
    assert w.endswith("; recomputing it") and "\n" not in w


def test_a_forged_member_size_is_refused_before_reading(tmp_path, caplog):
    # a deflated member may claim any uncompressed size: the store writes none, so none is read
    store = tmp_path / "s"
    run_squares(store)
    f = store / "chunk_00000.npz"
    with zipfile.ZipFile(f) as zf:
        members = {n: zf.read(n) for n in zf.namelist()}
    with zipfile.ZipFile(f, "w", zipfile.ZIP_DEFLATED) as zf:
        for n, data in members.items():
            zf.writestr(n, data)
    CALLS.clear()
    with caplog.at_level(logging.WARNING, logger="transpressor.chunkstore"):
        assert np.array_equal(run_squares(store)["sq"], REF)
    assert CALLS == [0] and "claims" in _warnings(caplog)[0]


# ----------------------------------------------------------------------------- read-only stores
@pytest.fixture
def read_only(monkeypatch):
    """Make directories read-only as far as this process can tell, although tests run as root
    (for whom permission bits do not apply, and read-only mounts need privileges): every
    os-level call that would create, write, rename or remove something below them fails with
    EACCES, as it would for a user without write permission."""
    roots: list[str] = []
    write_flags = os.O_WRONLY | os.O_RDWR | os.O_CREAT | os.O_TRUNC | os.O_APPEND

    def under(p) -> bool:
        p = os.path.abspath(os.fsdecode(p))
        return any(p == r or p.startswith(r + os.sep) for r in roots)

    def deny(p):
        raise PermissionError(errno.EACCES, os.strerror(errno.EACCES), os.fsdecode(p))

    real = {name: getattr(os, name) for name in ("open", "unlink", "replace", "rename", "mkdir", "rmdir")}

    def fake_open(p, flags, *a, **k):
        if flags & write_flags and under(p):
            deny(p)
        return real["open"](p, flags, *a, **k)

    def one_path(name):
        def fake(p, *a, **k):
            if under(p):
                deny(p)
            return real[name](p, *a, **k)
        return fake

    def two_paths(name):
        def fake(src, dst, *a, **k):
            if under(src) or under(dst):
                deny(dst)
            return real[name](src, dst, *a, **k)
        return fake

    monkeypatch.setattr(os, "open", fake_open)
    for name in ("unlink", "mkdir", "rmdir"):
        monkeypatch.setattr(os, name, one_path(name))
    for name in ("replace", "rename"):
        monkeypatch.setattr(os, name, two_paths(name))
    return lambda path: roots.append(os.path.abspath(path))


def test_a_read_only_store_with_all_chunks_valid_is_reused(tmp_path, read_only, caplog):
    store = tmp_path / "s"
    run_squares(store)
    before = {p.name: p.read_bytes() for p in store.iterdir()}
    read_only(store)
    with pytest.raises(PermissionError):  # the fixture works: nothing can be written there
        os.open(store / "probe", os.O_WRONLY | os.O_CREAT)
    CALLS.clear()
    with caplog.at_level(logging.WARNING, logger="transpressor.chunkstore"):
        out = run_squares(store)
    assert CALLS == [] and np.array_equal(out["sq"], REF) and _warnings(caplog) == []
    assert {p.name: p.read_bytes() for p in store.iterdir()} == before
    with pytest.raises(StoreError, match=f"^store {store} is read-only: not removed$"):
        remove_store(store)


def test_a_read_only_store_computes_what_it_lacks_without_storing(tmp_path, read_only, caplog):
    store = tmp_path / "s"
    run_squares(store)
    (store / "chunk_00001.npz").unlink()
    names = sorted(p.name for p in store.iterdir())
    read_only(store)
    CALLS.clear()
    with caplog.at_level(logging.WARNING, logger="transpressor.chunkstore"):
        out = run_squares(store)
    assert CALLS == [3] and np.array_equal(out["sq"], REF)
    assert _warnings(caplog) == [f"store {store} is read-only: chunks computed now are not stored"]
    assert sorted(p.name for p in store.iterdir()) == names


def test_the_cli_reuses_a_read_only_store_and_leaves_it(tmp_path, read_only):
    out = tmp_path / "m.png"
    args = ["map", "--resolution", "8", "-o", str(out)]
    r = CliRunner().invoke(main, [*args, "--keep-chunks"])
    assert r.exit_code == 0, r.output
    ref = np.load(tmp_path / "m.npz")["count"]
    read_only(tmp_path / "m.chunks")
    r = CliRunner().invoke(main, args)
    assert r.exit_code == 0, r.output
    assert f"warning: store {tmp_path / 'm.chunks'} is read-only: not removed; not removing it" in r.output
    assert np.array_equal(np.load(tmp_path / "m.npz")["count"], ref)


# ----------------------------------------------------------------------------- foreign directories
def _users_files(d):
    """A directory holding the user's own job.json and chunk_00000.npz (no store wrote them)."""
    d.mkdir(exist_ok=True)
    (d / "job.json").write_text('{"my": "job"}')
    np.savez(d / "chunk_00000.npz", data=np.arange(3))
    return {p.name: p.read_bytes() for p in d.iterdir()}


def test_fresh_never_removes_files_no_store_wrote(tmp_path):
    """`--store ""` was the current directory, and the mismatch error suggested --fresh, which
    deleted the user's ./job.json and ./chunk_00000.npz."""
    before = _users_files(tmp_path / "cwd")
    with pytest.raises(StoreError, match=r"job.json was not written by a transpressor chunk store .* nothing in it is used or removed"):
        ChunkStore(tmp_path / "cwd", {"what": "squares"})
    with pytest.raises(StoreError, match="not written by a transpressor chunk store"):
        remove_store(tmp_path / "cwd")
    assert {p.name: p.read_bytes() for p in (tmp_path / "cwd").iterdir()} == before


def test_a_directory_without_job_json_is_not_taken_over(tmp_path):
    d = tmp_path / "d"
    before = _users_files(d)
    (d / "job.json").unlink()
    del before["job.json"]
    with pytest.raises(StoreError, match=rf"^{d / 'chunk_00000.npz'} is not a chunk written by a transpressor chunk store"):
        run_squares(d)
    assert {p.name: p.read_bytes() for p in d.iterdir()} == before  # nothing added: no job.json, no .lock
    remove_store(d)  # removes no file of the user's
    assert {p.name: p.read_bytes() for p in d.iterdir()} == before


def test_a_store_of_another_job_is_removed_by_fresh_but_nothing_else(tmp_path):
    store = tmp_path / "s"
    run_squares(store)
    (store / "notes.txt").write_text("mine")
    with pytest.raises(StoreMismatch, match="pass --fresh"):
        run_ranges(squares_of, None, 10, 3, job={"what": "other"}, layout=SQUARES, store=store, progress=False)
    remove_store(store)
    assert [p.name for p in store.iterdir()] == ["notes.txt"]


def test_cli_refuses_an_empty_store_path(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    before = _users_files(tmp_path)
    for fresh in ([], ["--fresh"]):
        r = CliRunner().invoke(main, ["map", "--resolution", "4", "--store", "", "-o", "m.png", *fresh])
        assert r.exit_code == 2
        assert r.output.startswith("Error: Invalid value for '--store': is empty; give the directory for the chunk store")
    assert {p.name: p.read_bytes() for p in tmp_path.iterdir()} == before
    with pytest.raises(StoreError, match="path is empty"):
        ChunkStore("", {"what": "squares"})


def test_job_json_names_the_store_format_and_the_job(tmp_path):
    run_squares(tmp_path / "s")
    rec = json.loads((tmp_path / "s" / "job.json").read_text())
    assert rec["format"] == "transpressor chunk store 1" and rec["job"]["what"] == "squares" and len(rec["id"]) == 64
    record = {"job": rec["id"], "index": 0, "sha256": payload_digest(squares_of((None, 0, 3)))}
    with np.load(tmp_path / "s" / "chunk_00000.npz") as z:
        assert json.loads(str(z[META])) == record


# ----------------------------------------------------------------------------- the --workers guard
@pytest.mark.parametrize("cmd", [["map", "--resolution", "4"], ["sweep", "--grid", "2", "--poses", "10"]])
def test_the_workers_guard_counts_a_workers_real_memory(tmp_path, monkeypatch, cmd):
    """The guard assumed 8.6 MB per worker; an idle worker measured 70 MB and a working one ~300 MB
    (benchmarks/worker_memory.py: 74 MB idle, 308 MB peak)."""
    import re

    import transpressor.cli_checks as checks

    monkeypatch.setattr(checks, "memory_limit", lambda: 1e9)
    r = CliRunner().invoke(main, [*cmd, "--workers", "4", "-o", str(tmp_path / "m.png")])
    assert r.exit_code == 2, r.output
    m = re.search(r"and ([\d.]+) GB of memory, over the limits without --yes", r.output)
    assert m and float(m.group(1)) >= 4 * 0.3, r.output  # 4 workers x ~300 MB each, at least
    assert not (tmp_path / "m.png").exists()


def test_a_store_of_an_older_version_is_named_and_left_alone(tmp_path):
    d = tmp_path / "m.chunks"
    d.mkdir()
    (d / "job.json").write_text(json.dumps({"code": "transpressor 0.1 (kernels 0123)", "what": "map"}))
    np.savez(d / "chunk_00000.npz", count=np.zeros(3))
    before = {p.name: p.read_bytes() for p in d.iterdir()}
    for attempt in (lambda: run_squares(d), lambda: remove_store(d)):
        with pytest.raises(StoreError, match=rf"^{d} looks like a chunk store of an older transpressor .* delete it by hand"):
            attempt()
    assert {p.name: p.read_bytes() for p in d.iterdir()} == before


@pytest.mark.parametrize("name", [".lock", "job.json"])
def test_a_fifo_or_link_among_the_store_files_neither_blocks_nor_is_followed(tmp_path, name):
    store = tmp_path / "s"
    store.mkdir()
    os.mkfifo(store / name)
    finished, out = _in_thread(lambda: run_squares(store))
    if not finished:
        os.close(os.open(store / name, os.O_WRONLY | os.O_NONBLOCK))
    assert finished, f"blocked on a FIFO named {name}"
    assert isinstance(out, StoreError) and f"{store / name}" in str(out) and "FIFO" in str(out), out
    (store / name).unlink()
    target = tmp_path / "target"
    target.write_text("precious")
    (store / name).symlink_to(target)
    with pytest.raises(StoreError, match="symbolic link"):
        run_squares(store)
    assert target.read_text() == "precious"
