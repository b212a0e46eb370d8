"""Chunked Dask runner: engines agree, stores resume, a store of another job is refused,
damaged or foreign chunks are recomputed, a store in use is refused, clusters stay on loopback."""

import json
import logging
import os

import numpy as np
import pytest

from transpressor.chunked import (
    BadResult,
    ChunkStore,
    Engine,
    EngineError,
    Field,
    Layout,
    StoreBusy,
    StoreError,
    StoreMismatch,
    remove_store,
    run_chunks,
    run_ranges,
)

CALLS: list[int] = []


def square(arg):
    CALLS.append(arg)
    return {"x": np.arange(arg, dtype=np.int64) ** 2, "s": np.array(arg * 0.5)}


class Boom(RuntimeError):
    pass


def square_or_fail(arg):
    if arg == 7:
        raise Boom("simulated crash of chunk 7")
    return square(arg)


def test_in_process_results_in_order():
    out = run_chunks(square, list(range(5)), progress=False)
    for a, r in enumerate(out):
        np.testing.assert_array_equal(r["x"], np.arange(a) ** 2)
        assert float(r["s"]) == a * 0.5


def test_interrupted_run_resumes_from_written_chunks(tmp_path):
    args = list(range(12))
    with ChunkStore(tmp_path / "s", {"what": "squares", "n": 12}) as store:
        with pytest.raises(Boom):
            run_chunks(square_or_fail, args, store=store, progress=False)
        done = store.done(len(args))
    assert 0 < len(done) < len(args) and 7 not in done  # finished chunks were kept, the failed one not
    CALLS.clear()
    with ChunkStore(tmp_path / "s", {"what": "squares", "n": 12}) as store:
        out = run_chunks(square, args, store=store, progress=False)
    assert sorted(CALLS) == sorted(set(args) - done)  # only the missing chunks ran again
    ref = run_chunks(square, args, progress=False)
    for a, b in zip(out, ref):
        np.testing.assert_array_equal(a["x"], b["x"])


def test_store_of_another_job_is_refused(tmp_path):
    ChunkStore(tmp_path / "s", {"what": "squares", "n": 12}).close()
    with pytest.raises(StoreMismatch, match="different job"):
        ChunkStore(tmp_path / "s", {"what": "squares", "n": 13})
    ChunkStore(tmp_path / "s", {"what": "squares", "n": 12}).close()  # the refusal released the lock


def test_no_partial_chunk_files(tmp_path):
    (tmp_path / "s").mkdir()
    (tmp_path / "s" / ".chunk_00001.99999.npz").write_bytes(b"half a chunk of a killed run")
    with ChunkStore(tmp_path / "s", {"what": "squares"}) as store:
        run_chunks(square, [3, 4], store=store, progress=False)
    names = sorted(p.name for p in (tmp_path / "s").iterdir())
    assert names == [".lock", "chunk_00000.npz", "chunk_00001.npz", "job.json"]


def test_engine_validation():
    with pytest.raises(ValueError, match="not both"):
        Engine(workers=2, scheduler="tcp://127.0.0.1:1")
    with pytest.raises(ValueError, match=">= 1"):
        Engine(workers=0)
    assert "in-process" in Engine().describe() and "2 worker" in Engine(workers=2).describe()


def test_remove_store_deletes_only_its_own_files(tmp_path):
    with ChunkStore(tmp_path, {"what": "squares"}) as store:
        run_chunks(square, [2, 3], store=store, progress=False)
    (tmp_path / "mine.txt").write_text("keep me")
    remove_store(tmp_path)
    assert [p.name for p in tmp_path.iterdir()] == ["mine.txt"]
    remove_store(tmp_path / "missing")  # no error


# A toy ranged job with a layout: items a..b-1 -> their squares (int64, 0..100) and parities.
SQUARES = Layout({"sq": Field("int64", (), 0, 100), "odd": Field("bool")})


def squares_of(arg):
    _, a, b = arg
    CALLS.append(a)
    x = np.arange(a, b, dtype=np.int64)
    return {"sq": x**2, "odd": x % 2 == 1}


def too_big(arg):
    out = squares_of(arg)
    out["sq"] = out["sq"] + 1000
    return out


def run_squares(store, job=None, func=squares_of, **kw):
    return run_ranges(func, None, 10, 3, job=job or {"what": "squares"}, layout=SQUARES, store=store, progress=False, **kw)


def test_layout_names_the_problem():
    good = {"sq": np.array([0, 1, 4]), "odd": np.array([False, True, False])}
    assert SQUARES.problem(good, 3) is None
    assert "shape" in SQUARES.problem(good, 4)
    assert "dtype" in SQUARES.problem({**good, "sq": good["sq"].astype(np.int32)}, 3)
    assert "outside" in SQUARES.problem({**good, "sq": np.array([0, 1, 101])}, 3)
    assert "arrays" in SQUARES.problem({"sq": good["sq"]}, 3)


def test_own_chunks_are_reused_without_job_json(tmp_path):
    """job.json is only advice: chunks that carry this job's identity are still this job's."""
    ref = run_squares(tmp_path / "s")
    (tmp_path / "s" / "job.json").unlink()
    CALLS.clear()
    again = run_squares(tmp_path / "s")
    assert CALLS == [] and all(np.array_equal(ref[k], again[k]) for k in ref)
    np.testing.assert_array_equal(again["sq"], np.arange(10) ** 2)


def test_truncated_chunk_is_recomputed_with_a_warning(tmp_path, caplog):
    run_squares(tmp_path / "s")
    f = tmp_path / "s" / "chunk_00002.npz"
    f.write_bytes(f.read_bytes()[: f.stat().st_size // 2])
    CALLS.clear()
    with caplog.at_level(logging.WARNING, logger="transpressor.chunkstore"):
        out = run_squares(tmp_path / "s")
    assert CALLS == [6]  # only chunk 2 (items 6..8) ran again
    np.testing.assert_array_equal(out["sq"], np.arange(10) ** 2)
    [rec] = caplog.records
    assert str(f) in rec.getMessage() and "unreadable" in rec.getMessage() and "\n" not in rec.getMessage()


def test_chunk_without_a_record_is_not_trusted(tmp_path):
    run_squares(tmp_path / "s")
    np.savez(tmp_path / "s" / "chunk_00001.npz", sq=np.array([9, 9, 9]), odd=np.array([True, False, True]))
    np.testing.assert_array_equal(run_squares(tmp_path / "s")["sq"], np.arange(10) ** 2)


def test_unremovable_bad_chunk_stops_the_run_naming_it(tmp_path):
    run_squares(tmp_path / "s")
    f = tmp_path / "s" / "chunk_00001.npz"
    f.unlink()
    f.mkdir()  # cannot be read, nor removed by unlink
    (f / "x").write_text("")
    with pytest.raises(StoreError, match=f"^{f}: is a directory, and it cannot be removed"):
        run_squares(tmp_path / "s")


def test_invalid_computed_chunk_stops_the_run_and_is_not_stored(tmp_path):
    with pytest.raises(BadResult, match=r"^chunk \d as computed by in-process .*: sq has values in .*outside \[0, 100\]; not stored$"):
        run_squares(tmp_path / "s", func=too_big)
    assert not list((tmp_path / "s").glob("chunk_*.npz"))


def test_a_store_in_use_is_refused_and_released_after(tmp_path):
    job = {"what": "squares"}
    with ChunkStore(tmp_path / "s", job):
        with pytest.raises(StoreBusy, match=f"^store {tmp_path / 's'} is in use by another run \\(pid {os.getpid()}\\)$"):
            ChunkStore(tmp_path / "s", job)
        with pytest.raises(StoreBusy):
            remove_store(tmp_path / "s")  # not pulled away from under the run
        assert (tmp_path / "s" / "job.json").exists()
    assert (tmp_path / "s" / ".lock").read_text().strip() == str(os.getpid())
    remove_store(tmp_path / "s")
    assert not (tmp_path / "s").exists()
    ChunkStore(tmp_path / "s", job).close()  # a removed store can be made again


def test_job_identity_is_canonical():
    from transpressor.chunkstore import job_id

    assert job_id({"a": (1, 2), "b": 0.5}) == job_id(json.loads('{"b": 0.5, "a": [1, 2]}'))
    assert job_id({"a": (1, 2), "b": 0.5}) != job_id({"a": (1, 2), "b": 0.25})


def _listeners(pids):
    import psutil

    return {(c.laddr.ip, c.laddr.port) for c in psutil.net_connections("inet") if c.status == psutil.CONN_LISTEN and c.pid in pids}


def test_local_cluster_listens_on_loopback_only():
    """Every listening socket of this process and its children while Engine(workers=2) is up
    (scheduler, 2 nannies, 2 workers, dashboard): on 127.0.0.1, none on 0.0.0.0 or ::."""
    import psutil

    from transpressor.chunked import _client

    me = psutil.Process()
    before = _listeners({me.pid})
    with _client(Engine(workers=2)) as client:
        assert len(client.scheduler_info()["workers"]) == 2
        pids = {me.pid, *(c.pid for c in me.children(recursive=True))}
        assert len(pids) >= 3
        up = _listeners(pids) - before
    assert len(up) >= 5, up  # the scheduler, its HTTP server, and each worker and nanny
    assert {ip for ip, _ in up} == {"127.0.0.1"}, up


def test_unreachable_scheduler_fails_fast():
    import time

    t = time.monotonic()
    with pytest.raises(EngineError, match="^cannot reach scheduler tcp://127.0.0.1:1: "):
        run_chunks(square, [1, 2], engine=Engine(scheduler="tcp://127.0.0.1:1", connect_timeout=1), progress=False)
    assert time.monotonic() - t < 8


def test_engine_connect_timeout_validation():
    with pytest.raises(ValueError, match="connect_timeout"):
        Engine(scheduler="tcp://127.0.0.1:1", connect_timeout=0)


def test_a_store_from_other_solver_code_is_refused(tmp_path, monkeypatch):
    # the package version stays put while the solver changes: the kernels' source hash is part of
    # the job, so chunks computed by other code are never mixed in
    import transpressor.chunked as chunked

    run_squares(tmp_path / "s")
    monkeypatch.setattr(chunked, "_source_hash", lambda: "0123456789abcdef")
    with pytest.raises(StoreMismatch, match="different job"):
        run_squares(tmp_path / "s")
    monkeypatch.undo()
    CALLS.clear()
    out = run_squares(tmp_path / "s")  # the same code again: every chunk is reused
    assert CALLS == [] and list(out["sq"]) == [i * i for i in range(10)]


# A second local process tries to join the LocalCluster and run code there (client.run): it has
# the address, not the run's TLS key. It tries plain tcp, and TLS with credentials of its own.
INTRUDER = r"""
import sys
from distributed import Client
from distributed.security import Security

host_port = sys.argv[1].split("://", 1)[1]
for address, security in ((f"tcp://{host_port}", None), (f"tls://{host_port}", Security.temporary())):
    try:
        with Client(address, timeout=3, security=security) as c:
            c.run(lambda: open("/tmp/transpressor-intruder-ran", "w").write("x"))
        print("JOINED", address)
    except Exception as exc:
        print("REFUSED", address, type(exc).__name__)
"""


def test_a_second_process_cannot_join_the_local_cluster(tmp_path):
    import subprocess
    import sys

    from transpressor.chunked import _client

    with _client(Engine(workers=1)) as client:
        address = client.scheduler.address
        r = subprocess.run([sys.executable, "-c", INTRUDER, address], capture_output=True, text=True, timeout=120)
        lines = r.stdout.split("\n")
        assert [ln.split()[0] for ln in lines if ln] == ["REFUSED", "REFUSED"], r.stdout + r.stderr
        assert address.startswith("tls://127.0.0.1:")
        assert client.run(os.getpid)  # the cluster still serves its own client
    # and a job still runs on it
    out = run_chunks(square, [3, 4], engine=Engine(workers=1), progress=False)
    assert [list(o["x"]) for o in out] == [[0, 1, 4], [0, 1, 4, 9]]
