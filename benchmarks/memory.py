"""Memory and time of batch IK: before (32-row buffers, one IKResult per pose) and after (chunks, IKBatch).

    .venv/bin/python benchmarks/memory.py [--sizes 100000 1000000] [--seed 0]

Poses are generic: FK of uniformly random joints of the default robot. Every case runs in
a fresh subprocess: the poses are made and the compiled kernels warmed up first, then the
call is measured against that baseline. ``peak`` is the high-water mark of the resident set
during the call (``VmHWM``, reset through ``/proc/self/clear_refs``), ``held`` the resident
set still taken while the result is alive; ``time`` is CPU time per pose (one core, less
sensitive to a loaded machine than wall time). Freed heap is handed back (``malloc_trim``)
before the baseline and before ``held``. tracemalloc cannot see numba's allocations
(the kernel's buffers), so resident memory is the measure.

A second table times the cases again in one process, alternating before and after for
``--rounds`` rounds on the first size, and keeps each case's fastest round: the fairest
before/after comparison of speed on a shared machine.

Cases: ``arrays`` is the raw kernel access (``solve_arrays``; before: one ``solve_batch_exact``
call, the old ``solve_arrays``), ``results`` is ``Transpressor.ik_batch`` (before: a copy of
the old code path below, building one ``IKResult`` per pose), ``stream`` iterates
``Transpressor.ik_iter`` and keeps only the counts.
"""

from __future__ import annotations

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")  # one core, also for numpy's BLAS
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse  # noqa: E402
import ctypes  # noqa: E402
import gc  # noqa: E402
import json  # noqa: E402
import math  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

from transpressor import Transpressor  # noqa: E402
from transpressor.ik import IKResult, solve_arrays  # noqa: E402
from transpressor.ik.analytic import solve_analytic_pose  # noqa: E402
from transpressor.ik.exact import solve_batch_exact  # noqa: E402
from transpressor.ik.labels import configuration_labels  # noqa: E402
from transpressor.poses import as_pose_batch  # noqa: E402

CASES = ("before arrays", "after arrays", "before results", "after results", "after stream")


# ---------------------------------------------------------------- the code path before (commit 06786ea)


def _old_family_of(T, tol=1e-12):
    if abs(abs(T[2, 2]) - 1.0) <= tol and abs(T[0, 2]) <= tol and abs(T[1, 2]) <= tol:
        return "vertical"
    on_axis = math.hypot(T[0, 3], T[1, 3]) <= tol
    if on_axis and np.max(np.abs(T[:3, 0] - [0.0, 0.0, -1.0])) <= tol:
        return "zaxis"
    return None


def _old_ik_batch(table, T):
    """``ik_batch(table, T, "auto")`` as it was: one kernel call on all poses, one IKResult each."""
    Ts, _ = as_pose_batch(T)
    closed = np.array([_old_family_of(T) is not None for T in Ts], dtype=bool)
    out = [None] * len(Ts)
    for i in np.flatnonzero(closed):
        q, r, names, inf = solve_analytic_pose(table, Ts[i])
        out[i] = IKResult(q=q, residuals=r, labels=configuration_labels(q, table), infinite=bool(inf),
                          method="analytic", pose=Ts[i], config_names=tuple(names))
    rest = np.flatnonzero(~closed)
    if len(rest):
        Q, R, cnt, inf = solve_batch_exact(np.ascontiguousarray(Ts[rest]), table)
        keep = np.arange(Q.shape[1])[None, :] < cnt[:, None]
        flat_q, flat_r = Q[keep], R[keep]
        labels = configuration_labels(flat_q, table)
        bounds = np.concatenate([[0], np.cumsum(cnt)])
        for k, i in enumerate(rest):
            sl = slice(bounds[k], bounds[k + 1])
            out[i] = IKResult(q=flat_q[sl], residuals=flat_r[sl], labels=labels[sl], infinite=bool(inf[k]),
                              method="exact", pose=Ts[i])
    return out


# ---------------------------------------------------------------- one case, in its own process


def _status_kb(key: str) -> int:
    with open("/proc/self/status") as f:
        return next(int(line.split()[1]) for line in f if line.startswith(key))


def _trim() -> None:
    """Hand freed heap back to the system, so that ``held`` counts live memory only (glibc)."""
    try:
        ctypes.CDLL("libc.so.6").malloc_trim(0)
    except (OSError, AttributeError):
        pass


def _cases(robot):
    return {
        "before arrays": lambda T: solve_batch_exact(T, robot.table),
        "after arrays": lambda T: solve_arrays(robot.table, T),
        "before results": lambda T: _old_ik_batch(robot.table, T),
        "after results": lambda T: robot.ik_batch(T),
        "after stream": lambda T: np.concatenate([b.count for b in robot.ik_iter(T)]),
    }


def _poses(robot, n, seed):
    return robot.fk(np.random.default_rng(seed).uniform(-np.pi, np.pi, (n, 6)))


def _run_case(case: str, n: int, seed: int) -> dict:
    robot = Transpressor()
    Ts = _poses(robot, n, seed)
    fn = _cases(robot)[case]
    fn(Ts[:64])  # load or compile the kernels outside the measurement
    gc.collect()
    _trim()
    base = _status_kb("VmRSS")
    with open("/proc/self/clear_refs", "w") as f:
        f.write("5")  # reset the high-water mark to the current resident set
    t = time.process_time()
    out = fn(Ts)
    dt = time.process_time() - t
    peak = _status_kb("VmHWM") - base
    gc.collect()
    _trim()
    held = _status_kb("VmRSS") - base
    if case.endswith("arrays"):
        cnt = out[2]
        nbytes = sum(a.nbytes for a in out)
    elif case == "after results":
        cnt = out.count
        nbytes = sum(a.nbytes for a in (out.q, out.residuals, out.labels, out.offsets, out.infinite, out._poses))
    elif case == "after stream":
        cnt, nbytes = out, out.nbytes
    else:
        cnt, nbytes = np.array([r.count for r in out]), None  # arrays plus Python objects: see "held"
    return {"peak": peak * 1024, "held": held * 1024, "nbytes": nbytes, "sec": dt, "solutions": int(cnt.sum())}


def _run_timing(n: int, seed: int, rounds: int) -> dict:
    robot = Transpressor()
    Ts = _poses(robot, n, seed)
    cases = _cases(robot)
    for fn in cases.values():
        fn(Ts[:64])
    best = dict.fromkeys(cases, math.inf)
    for _ in range(rounds):
        for name, fn in cases.items():
            t = time.process_time()
            out = fn(Ts)
            best[name] = min(best[name], time.process_time() - t)
            del out
    return {name: sec / n for name, sec in best.items()}


# ---------------------------------------------------------------- the tables


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sizes", type=int, nargs="+", default=[100_000, 1_000_000])
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--rounds", type=int, default=3, help="rounds of the timing table (0: no timing table)")
    ap.add_argument("--case", choices=CASES + ("timing",), help=argparse.SUPPRESS)  # internal: one case as JSON
    args = ap.parse_args()
    if args.case == "timing":
        print(json.dumps(_run_timing(args.sizes[0], args.seed, args.rounds)))
        return
    if args.case:
        print(json.dumps(_run_case(args.case, args.sizes[0], args.seed)))
        return
    print(f"# batch IK memory, generic poses (FK of random joints), default robot; command: "
          f"benchmarks/memory.py {' '.join(sys.argv[1:])}")
    print(f"{'poses':>9s}  {'case':15s} {'peak MB':>9s} {'held MB':>9s} {'B/pose':>7s} {'arrays MB':>9s} "
          f"{'us/pose':>8s} {'IKS/pose':>8s}")
    for n in args.sizes:
        for case in CASES:
            cmd = [sys.executable, __file__, "--case", case, "--sizes", str(n), "--seed", str(args.seed)]
            res = json.loads(subprocess.run(cmd, check=True, capture_output=True, text=True).stdout)
            arr = "-" if res["nbytes"] is None else f"{res['nbytes'] / 1e6:9.1f}"
            print(f"{n:9d}  {case:15s} {res['peak'] / 1e6:9.1f} {res['held'] / 1e6:9.1f} {res['held'] / n:7.0f} "
                  f"{arr:>9s} {res['sec'] / n * 1e6:8.2f} {res['solutions'] / n:8.2f}", flush=True)
    if args.rounds > 0:
        n = args.sizes[0]
        cmd = [sys.executable, __file__, "--case", "timing", "--sizes", str(n), "--seed", str(args.seed),
               "--rounds", str(args.rounds)]
        per = json.loads(subprocess.run(cmd, check=True, capture_output=True, text=True).stdout)
        print(f"\n# CPU time per pose, {n} poses, fastest of {args.rounds} alternating rounds in one process")
        print(f"{'case':15s} {'us/pose':>8s} {'after/before':>12s}")
        for case in CASES:
            before = per.get(case.replace("after", "before").replace("before stream", "before results"))
            print(f"{case:15s} {per[case] * 1e6:8.2f} {per[case] / before:12.3f}")


if __name__ == "__main__":
    main()
