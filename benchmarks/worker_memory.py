"""Resident memory of a ``--workers`` LocalCluster worker, idle and while it solves map chunks.

    .venv/bin/python benchmarks/worker_memory.py [--workers 2] [--resolution 200]

Starts the LocalCluster that ``transpressor map --workers N`` starts (``chunked._client``),
then reads the resident set (psutil RSS) of every worker process (the nannies' children):

- ``idle``: after start-up, before any task;
- ``working``: the peak over a poll every 50 ms while the workers run a ``map`` job of
  ``--resolution`` x ``--resolution`` poses (chunks of about 4,096 poses each, the CLI's
  default), i.e. with the solver imported, its kernels loaded and a chunk's output alive.

The CLI's ``--workers`` memory guard (``cli_checks.WORKER_RSS_BYTES``) uses the ``working``
figure of this script, rounded up. It also says whether the nannies are processes of their own
(in recent ``distributed`` they run inside the client process, so they cost no extra process).
"""

from __future__ import annotations

import argparse
import threading
import time

import numpy as np
import psutil


def _rss(procs) -> list[int]:
    out = []
    for p in procs:
        try:
            out.append(p.memory_info().rss)
        except psutil.Error:
            out.append(0)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--resolution", type=int, default=200)
    args = ap.parse_args()

    from transpressor import Transpressor
    from transpressor.chunked import Engine, _client
    from transpressor.maps import count_rows, workspace_spec
    from dataclasses import asdict

    me = psutil.Process()
    spec = workspace_spec(Transpressor(), np.eye(3), "xz", 0.0, args.resolution, None, "benchmark")
    step = max(1, 4096 // args.resolution)
    todo = [(i, (asdict(spec), a, min(a + step, args.resolution))) for i, a in enumerate(range(0, args.resolution, step))]
    engine = Engine(workers=args.workers)
    with _client(engine) as client:
        worker_pids = set(client.run(lambda: __import__("os").getpid()).values())
        workers = [psutil.Process(p) for p in worker_pids]
        # the nannies that spawn the workers: their parents (in recent distributed, this process itself)
        nannies = [psutil.Process(q) for q in {w.ppid() for w in workers} if q != me.pid]
        time.sleep(2.0)
        idle = _rss(workers)
        idle_nanny = _rss(nannies)
        peak = [0] * len(workers)
        stop = threading.Event()

        def poll():
            while not stop.is_set():
                peak[:] = [max(a, b) for a, b in zip(peak, _rss(workers))]
                time.sleep(0.05)

        t = threading.Thread(target=poll, daemon=True)
        t.start()
        t0 = time.perf_counter()
        # the same run as the CLI's, through the same client: results come back to this process
        from distributed import as_completed

        futures = client.map(count_rows, [a for _, a in todo], pure=False)
        for _ in as_completed(futures):
            pass
        seconds = time.perf_counter() - t0
        stop.set()
        t.join()
    mb = 1e6
    print(f"{args.workers} workers, map of {args.resolution}x{args.resolution} poses in {len(todo)} chunks, {seconds:.1f} s")
    print("idle worker RSS (MB):    " + ", ".join(f"{x / mb:.0f}" for x in idle))
    print("nanny processes: " + (", ".join(f"{x / mb:.0f} MB" for x in idle_nanny) if nannies else "none (the nannies run in this process)"))
    print("working worker peak (MB): " + ", ".join(f"{x / mb:.0f}" for x in peak))


if __name__ == "__main__":
    main()
