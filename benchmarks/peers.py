"""transpressor against its peers on the same 1,000 poses, side by side in one run (one core).

    ./run peers [--poses 1000] [--newton1000-poses 100]
    # = .venv/bin/pip install -e '.[test,peers]' (ssik, ik-geo: not test dependencies)
    #   && .venv/bin/python benchmarks/peers.py ...

Poses of the default robot (a2=3, d4=2, a5=1/2), five equal groups: generic (FK of random
joints), vertical z_E (Sect. 3.3), on the z1 axis (Sect. 3.4), within 1e-7 of an 8/12 border
(bisected along random segments: two solutions are about to merge), and unreachable (provably:
farther than a2 + d4 + a5 from the shoulder, or so close to it that no point of the circle S is
at distance >= |a2 - d4|).

Oracle: multi-start Newton with 2000 random starts on a product-of-exponentials FK built from
Pinocchio's placements (tests/oracle.py); it shares no code with any solver measured here.
A returned solution is valid when its residual |dp| + ||dR||_F by Pinocchio's FK is <= 1e-8;
spurious = returned but not valid ("invalid"), or a duplicate (within 1e-6 rad) of another valid one.
Completeness = oracle solutions matched by a valid returned one; "beyond" = valid solutions the
oracle missed (true solutions, so the oracle is then the incomplete one).
"""

from __future__ import annotations

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")  # one core, also for numpy's BLAS
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse  # noqa: E402
import datetime  # noqa: E402
import platform  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
import pinocchio as pin  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from families import vertical_poses, zaxis_poses  # noqa: E402
from oracle import match, multistart_solutions, unique_wrapped  # noqa: E402

from transpressor import Transpressor  # noqa: E402
from transpressor.ik import solve_arrays  # noqa: E402
from transpressor.pinocchio_model import frame_placements, models_from_urdf_string  # noqa: E402

VALID = 1e-8
GROUPS = ("generic", "vertical z_E", "z1 axis", "8/12 border", "unreachable")


# ---------------------------------------------------------------- poses


def _count(robot, T):
    return int(solve_arrays(robot.table, T[None], "exact")[2][0])


def border_poses(robot, n, rng, eps=1e-7):
    """Poses within ``eps`` of a place where the count changes between 8 and 12."""
    out = []
    while len(out) < n:
        T0 = robot.fk(rng.uniform(-np.pi, np.pi, 6))
        T1 = T0.copy()
        T1[:3, 3] += rng.normal(size=3) * 0.6
        c0, c1 = _count(robot, T0), _count(robot, T1)
        if {c0, c1} != {8, 12}:
            continue
        lo, hi = T0.copy(), T1.copy()
        for _ in range(80):
            mid = lo.copy()
            mid[:3, 3] = (lo[:3, 3] + hi[:3, 3]) / 2
            if _count(robot, mid) == c0:
                lo = mid
            else:
                hi = mid
            if np.linalg.norm(hi[:3, 3] - lo[:3, 3]) < eps:
                break
        out.append(lo if len(out) % 2 else hi)  # alternate: just inside and just outside
    return np.array(out)


def unreachable_poses(robot, n, rng):
    reach, hole = robot.a2 + robot.d4 + robot.a5, abs(robot.a2 - robot.d4) - robot.a5
    out = np.zeros((n, 4, 4))
    for k in range(n):
        d = rng.normal(size=3)
        d /= np.linalg.norm(d)
        r = rng.uniform(1.01, 1.3) * reach if (k % 2 or hole <= 0) else rng.uniform(0, 0.98) * hole
        q = rng.normal(size=4)
        out[k, :3, :3] = pin.Quaternion(*(q / np.linalg.norm(q))).toRotationMatrix()
        out[k, :3, 3] = r * d + [0, 0, robot.d1]
        out[k, 3, 3] = 1.0
    return out


def pose_set(robot, n_per_group, seed):
    rng = np.random.default_rng(seed)
    groups = [
        robot.fk(rng.uniform(-np.pi, np.pi, (n_per_group, 6))),
        vertical_poses(n_per_group, seed + 1),
        zaxis_poses(n_per_group, seed + 2),
        border_poses(robot, n_per_group, rng),
        unreachable_poses(robot, n_per_group, rng),
    ]
    return np.concatenate(groups), np.repeat(np.arange(len(groups)), n_per_group)


# ---------------------------------------------------------------- peers


def _time_each(fn, Ts):
    sols, times = [], []
    for T in Ts:
        t = time.perf_counter()
        s = fn(T)
        times.append(time.perf_counter() - t)
        sols.append(s)
    return sols, np.array(times)


def pinocchio_multistart(models, starts, seed=0, iters=100, damp=1e-10):
    """The textbook Pinocchio CLIK (log6 error, LOCAL frame Jacobian, damped least squares) from random starts."""
    model, fid = models.model, models.tool_frame
    data = model.createData()
    rng = np.random.default_rng(seed)

    def solve(T):
        target = pin.SE3(T[:3, :3], T[:3, 3])
        found = []
        for q in rng.uniform(-np.pi, np.pi, (starts, 6)):
            for _ in range(iters):
                pin.framesForwardKinematics(model, data, q)
                err = pin.log6(data.oMf[fid].actInv(target)).vector
                if np.linalg.norm(err) < 1e-12:
                    break
                J = pin.computeFrameJacobian(model, data, q, fid, pin.LOCAL)
                v = J.T @ np.linalg.solve(J @ J.T + damp * np.eye(6), err)
                q = pin.integrate(model, q, v)
            else:
                continue  # did not converge
            found.append(q)
        return unique_wrapped(found)

    return solve


def _wrap(Q):
    return np.mod(np.asarray(Q, float).reshape(-1, 6) + np.pi, 2 * np.pi) - np.pi


def score(robot, Ts, groups, oracle, sols, times, extra=None):
    """Completeness, beyond-oracle, spurious, worst residual, timing for one solver."""
    models = robot.model()
    found = total = beyond = invalid = duplicates = returned = 0
    worst = 0.0
    per_group = np.zeros((len(GROUPS), 2))
    for T, g, o, s in zip(Ts, groups, oracle, sols):
        s = _wrap(s)
        returned += len(s)
        if len(s):
            F = frame_placements(models, s)
            res = np.linalg.norm(F[:, :3, 3] - T[:3, 3], axis=1) + np.linalg.norm(F[:, :3, :3] - T[:3, :3], axis=(1, 2))
            worst = max(worst, float(res.max()))
            ok = res <= VALID
            valid = unique_wrapped(s[ok])
            invalid += int((~ok).sum())
            duplicates += int(ok.sum()) - len(valid)
        else:
            valid = np.zeros((0, 6))
        m = match(o, valid)
        found += int(m.sum())
        total += len(o)
        beyond += int((~match(valid, o)).sum()) if len(valid) else 0
        per_group[g] += [m.sum(), len(o)]
    return {
        "complete": found / max(total, 1), "beyond": beyond, "invalid": invalid, "duplicates": duplicates, "returned": returned,
        "worst": worst, "median": float(np.median(times)), "p99": float(np.percentile(times, 99)),
        "by_group": np.where(per_group[:, 1] > 0, per_group[:, 0] / np.maximum(per_group[:, 1], 1), np.nan), **(extra or {}),
    }


def _load_oracle(path, Ts, starts):
    """The oracle's solutions from ``path`` if it holds them for exactly these poses and starts, else ``None``."""
    if path is None or not path.exists():
        return None
    with np.load(path) as z:
        if int(z["starts"]) != starts or z["poses"].shape != Ts.shape or not np.array_equal(z["poses"], Ts):
            return None
        return np.split(z["q"], z["offsets"][1:-1])


def _save_oracle(path, Ts, starts, oracle):
    if path is not None:
        offsets = np.concatenate([[0], np.cumsum([len(o) for o in oracle])])
        q = np.concatenate([np.reshape(o, (-1, 6)) for o in oracle]) if oracle else np.zeros((0, 6))
        np.savez(path, poses=Ts, starts=starts, q=q, offsets=offsets)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--poses", type=int, default=1000, help="total, split into the five groups")
    ap.add_argument("--oracle-starts", type=int, default=2000)
    ap.add_argument("--newton1000-poses", type=int, default=100, help="poses (an equal share of each group) for the 1000-start Newton")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--oracle-cache", type=Path, default=None, metavar="FILE.npz",
                    help="reuse the oracle's solutions from FILE when it holds them for these very poses and starts "
                         "(the oracle shares no code with the solvers, so a rerun after a solver change may reuse it); "
                         "else compute and write them there")
    args = ap.parse_args()

    robot = Transpressor()
    n_group = args.poses // len(GROUPS)
    Ts, groups = pose_set(robot, n_group, args.seed)
    for m in ("exact", "sampling"):  # warm up compiled kernels outside the timings
        solve_arrays(robot.table, Ts, m, threads=1)  # the batch row's very call, so no cache load is timed
    for g in range(3):  # generic, vertical and z1-axis poses take different code paths in "auto"
        T = Ts[np.flatnonzero(groups == g)[0]]
        for m in ("auto", "exact", "sampling"):
            robot.ik(T, method=m)

    cpu = next((ln.split(":", 1)[1].strip() for ln in open("/proc/cpuinfo") if ln.startswith("model name")), platform.machine())
    print(f"# transpressor vs peers, {len(Ts)} poses ({n_group} per group: {', '.join(GROUPS)})")
    print(f"# {datetime.date.today()}, {cpu}, {os.cpu_count()} cores (one used), python {platform.python_version()}")
    print(f"# command: .venv/bin/python benchmarks/{Path(__file__).name} " + " ".join(sys.argv[1:]))

    t = time.perf_counter()
    oracle = _load_oracle(args.oracle_cache, Ts, args.oracle_starts)
    if oracle is None:
        oracle = [multistart_solutions(robot, T, starts=args.oracle_starts, seed=k) for k, T in enumerate(Ts)]
        _save_oracle(args.oracle_cache, Ts, args.oracle_starts, oracle)
        how = f"{time.perf_counter() - t:.0f} s"
    else:
        how = f"reused from {args.oracle_cache} (same poses, bit for bit, and starts)"
    print(f"# oracle: {args.oracle_starts}-start POE Newton, {sum(map(len, oracle))} solutions, {how}", flush=True)

    rows: dict[str, dict] = {}

    def add(name, sols, times, setup, note="", subset=None):
        idx = np.arange(len(Ts)) if subset is None else subset
        rows[name] = score(robot, Ts[idx], groups[idx], [oracle[i] for i in idx], sols, times,
                           {"setup": setup, "note": note, "n": len(idx)})
        print(f"#   done: {name}", flush=True)

    # ours
    t = time.perf_counter()
    r2 = Transpressor(a2=3.0, d4=2.0, a5=0.5)  # per-design set-up: the DH table, nothing else
    setup_ours = time.perf_counter() - t
    reps = 5
    t = time.perf_counter()
    for _ in range(reps):
        Q, R, cnt, _ = solve_arrays(r2.table, Ts, "exact", threads=1)  # one core, like every peer here
    per = (time.perf_counter() - t) / reps / len(Ts)
    add("transpressor exact, batch", np.split(Q, np.cumsum(cnt)[:-1]), np.full(len(Ts), per), setup_ours,
        "amortised over the batch")
    sols, times = _time_each(lambda T: r2.ik(T, method="exact").q, Ts)
    add("transpressor exact, single call", sols, times, setup_ours)
    sols, times = _time_each(lambda T: r2.ik(T).q, Ts)
    add("transpressor auto (closed forms), single call", sols, times, setup_ours)
    sols, times = _time_each(lambda T: r2.ik(T, method="sampling", n=50).q, Ts)
    add("paper's sampling n=50 (ours)", sols, times, setup_ours)

    # ssik: Raghavan-Roth derivation per design; measured with an empty preparation cache
    try:
        import ssik

        with tempfile.TemporaryDirectory() as cache:
            os.environ["SSIK_DERIVATION_CACHE"] = cache
            t = time.perf_counter()
            tab = robot.table
            arm = ssik.Manipulator.from_dh(tab[:, 2], tab[:, 1], tab[:, 0])
            arm.prepare()
            setup = time.perf_counter() - t
            arm.solve(Ts[0], respect_limits=False)
            sols, times = _time_each(lambda T: np.array([s.q for s in arm.solve(T, respect_limits=False)]), Ts)
        add(f"ssik {ssik.__version__}, from_dh", sols, times, setup, "dispatched to " + repr(arm).split("dispatched to ")[-1].rstrip(">"))
    except ImportError:
        print("# ssik not installed: pip install -e '.[peers]'")

    # ik-geo: POE (H, P) at q = 0; its rotation argument is the transpose (column lists) of ours
    try:
        import ik_geo

        F = robot.frames(np.zeros(6))
        H, pts = F[:6, :3, 2], F[:6, :3, 3]
        P = np.vstack([pts[0], np.diff(pts, axis=0), F[6, :3, 3] - pts[5]])
        R0 = F[6, :3, :3]
        for ctor in ("two_parallel", "gen_six_dof"):
            t = time.perf_counter()
            bot = getattr(ik_geo.Robot, ctor)(H.tolist(), P.tolist())
            setup = time.perf_counter() - t
            panics, ls = [0], [0]

            def solve(T, bot=bot, panics=panics, ls=ls):
                try:
                    out = bot.get_ik((T[:3, :3] @ R0.T).T.tolist(), T[:3, 3].tolist())
                except BaseException as exc:  # pyo3 PanicException derives from BaseException
                    if isinstance(exc, KeyboardInterrupt):
                        raise
                    panics[0] += 1
                    return np.zeros((0, 6))
                ls[0] += sum(bool(x[1]) for x in out)
                return np.array([x[0] for x in out]).reshape(-1, 6)

            sols, times = _time_each(solve, Ts)
            add(f"ik-geo 1.0.3 {ctor}", sols, times, setup, f"{panics[0]} panics, {ls[0]} least-squares returns")
    except ImportError:
        print("# ik-geo not installed: pip install -e '.[peers]'")

    # multi-start Newton on Pinocchio
    t = time.perf_counter()
    models = models_from_urdf_string(robot.urdf())  # per design: URDF text -> Pinocchio Model
    setup = time.perf_counter() - t
    sols, times = _time_each(pinocchio_multistart(models, 100), Ts)
    add("Pinocchio multi-start Newton, 100 starts", sols, times, setup)
    sub = np.concatenate([np.flatnonzero(groups == g)[: args.newton1000_poses // len(GROUPS)] for g in range(len(GROUPS))])
    sols, times = _time_each(pinocchio_multistart(models, 1000), Ts[sub])
    add("Pinocchio multi-start Newton, 1000 starts", sols, times, setup, f"on {len(sub)} of the poses", subset=sub)

    print()
    print("| solver | poses | complete | beyond oracle | spurious: invalid + duplicate | worst residual | median / pose | p99 / pose | set-up per design | notes |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for name, r in rows.items():
        print(
            f"| {name} | {r['n']} | {r['complete'] * 100:.2f}% | {r['beyond']} | {r['invalid']} + {r['duplicates']} | {r['worst']:.1e} | "
            f"{_fmt(r['median'])} | {_fmt(r['p99'])} | {_fmt(r['setup'])} | {r['note']} |"
        )
    print()
    print("| solver | " + " | ".join(GROUPS[:-1]) + " |")
    print("|---|" + "---|" * (len(GROUPS) - 1))
    for name, r in rows.items():
        print(f"| {name} | " + " | ".join("-" if np.isnan(x) else f"{x * 100:.1f}%" for x in r["by_group"][:-1]) + " |")
    print("\n(completeness by group; the unreachable group has no solutions to find: see 'spurious')")


def _fmt(seconds: float) -> str:
    if seconds >= 1:
        return f"{seconds:.1f} s"
    if seconds >= 1e-3:
        return f"{seconds * 1e3:.2f} ms"
    return f"{seconds * 1e6:.1f} µs"


if __name__ == "__main__":
    main()
