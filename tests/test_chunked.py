"""Chunked Dask runner: engines agree, stores resume, a store of another job is refused."""

import numpy as np
import pytest

from transpressor.chunked import ChunkStore, Engine, StoreMismatch, run_chunks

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
    store = ChunkStore(tmp_path / "s", {"what": "squares", "n": 12})
    with pytest.raises(Boom):
        run_chunks(square_or_fail, args, store=store, progress=False)
    done = store.done(len(args))
    assert 0 < len(done) < len(args) and 7 not in done  # finished chunks were kept, the failed one not
    CALLS.clear()
    out = run_chunks(square, args, store=ChunkStore(tmp_path / "s", {"what": "squares", "n": 12}), progress=False)
    assert sorted(CALLS) == sorted(set(args) - done)  # only the missing chunks ran again
    ref = run_chunks(square, args, progress=False)
    for a, b in zip(out, ref):
        np.testing.assert_array_equal(a["x"], b["x"])


def test_store_of_another_job_is_refused(tmp_path):
    ChunkStore(tmp_path / "s", {"what": "squares", "n": 12})
    with pytest.raises(StoreMismatch, match="different job"):
        ChunkStore(tmp_path / "s", {"what": "squares", "n": 13})


def test_no_partial_chunk_files(tmp_path):
    store = ChunkStore(tmp_path / "s", {"what": "squares"})
    run_chunks(square, [3, 4], store=store, progress=False)
    names = sorted(p.name for p in (tmp_path / "s").iterdir())
    assert names == ["chunk_00000.npz", "chunk_00001.npz", "job.json"]


def test_engine_validation():
    with pytest.raises(ValueError, match="not both"):
        Engine(workers=2, scheduler="tcp://127.0.0.1:1")
    with pytest.raises(ValueError, match=">= 1"):
        Engine(workers=0)
    assert "in-process" in Engine().describe() and "2 worker" in Engine(workers=2).describe()


def test_remove_store_deletes_only_its_own_files(tmp_path):
    from transpressor.chunked import remove_store

    run_chunks(square, [2, 3], store=ChunkStore(tmp_path, {"what": "squares"}), progress=False)
    (tmp_path / "mine.txt").write_text("keep me")
    remove_store(tmp_path)
    assert [p.name for p in tmp_path.iterdir()] == ["mine.txt"]
    remove_store(tmp_path / "missing")  # no error
