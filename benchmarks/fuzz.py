"""Fuzz the IK solvers at the edges: equal link lengths and every family border (issue 25).

    .venv/bin/python benchmarks/fuzz.py [--poses 1000000] [--seed 0] [--chunk 4096]

Designs with ``a2 = d4`` (also FANUC CRX-like), ``a5 = d4``, ``a2 = a5``, all equal, ``d1 = 0``
exactly; poses on and near the ``z1``-axis family and its count borders, on and near the
vertical ``z_E`` family and its borders (8/12, 12/16, ...), next to folds (FK of a joint vector
on ``det J = 0`` moved off by 1e-15..1e-4) and generic. Every pose runs the exact solver,
every fourth one also ``auto`` (closed forms on the family poses). Counted, per kind:

- ``exceptions``: any exception of the solver (must be 0);
- ``bad_rows``: returned rows whose forward kinematics misses the pose by more than 1e-9
  (position + Frobenius norm of the rotation difference, lengths relative to the reach);
- ``unflagged``: results that break Theorem 3 (not ``k`` rows per aspect, from the labels)
  without ``near_singular`` (must be 0); ``flagged``: results with ``near_singular``;
- the counts seen.

The pose generators are those of the tests (``tests/families.py``), plus the border ones here.
"""

from __future__ import annotations

import argparse
import collections
import sys
import time
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from families import perturbed, singular_q, vertical_poses  # noqa: E402

from transpressor import Transpressor  # noqa: E402
from transpressor.counts import zaxis_borders  # noqa: E402

DESIGNS = {
    "a2=d4 (2,2,.5,0)": (2.0, 2.0, 0.5, 0.0),
    "FANUC-like a2=d4 (.54,.54,.16,.245)": (0.54, 0.54, 0.16, 0.245),
    "a5=d4 (3,2,2,0)": (3.0, 2.0, 2.0, 0.0),
    "a2=a5 (1,2,1,.3)": (1.0, 2.0, 1.0, 0.3),
    "all equal (1,1,1,0)": (1.0, 1.0, 1.0, 0.0),
    "default d1=0 (3,2,.5,0)": (3.0, 2.0, 0.5, 0.0),
}
KINDS = ("zaxis", "zaxis_border", "near_zaxis", "vertical", "vertical_border", "near_vertical", "near_fold", "generic")


def _eps(rng, n, lo=-15.0, hi=-4.0):
    """Offsets 10^U(lo, hi) with random signs, and a share of exact zeros (on the border)."""
    e = 10.0 ** rng.uniform(lo, hi, n) * rng.choice([-1.0, 1.0], n)
    e[rng.random(n) < 0.1] = 0.0
    return e


def _zaxis(robot, rng, n, heights=None):
    reach = robot.a2 + robot.d4 + robot.a5
    h = rng.uniform(-1.05, 1.05, n) * reach + robot.d1 if heights is None else heights
    rot = rng.uniform(-np.pi, np.pi, n)
    c, s = np.cos(rot), np.sin(rot)
    out = np.zeros((n, 4, 4))
    # paper_pose(h, rot) = Rz(rot) @ [[0, 0, 1], [0, 1, 0], [-1, 0, 0]], p = (0, 0, h)
    out[:, 0, 1], out[:, 0, 2] = -s, c
    out[:, 1, 1], out[:, 1, 2] = c, s
    out[:, 2, 0] = -1.0
    out[:, 2, 3] = h
    out[:, 3, 3] = 1.0
    return out


def _vertical_border_rho(robot, h, rng):
    """A distance ``rho_E`` from the axis where a vertical pose at height ``h`` (over ``d1``) is on a
    border of :func:`transpressor.counts.vertical_subfamilies`, or NaN."""
    a2, d4, a5 = robot.a2, robot.d4, robot.a5
    cands = []
    for side in (a2 + d4, abs(a2 - d4)):  # hypot(rho_E +- a5, h) = side
        if side >= abs(h):
            r5 = np.sqrt(side * side - h * h)
            cands += [r5 - a5, r5 + a5, a5 - r5]
    for sign in (1.0, -1.0):  # circles of radius rho5 and a5 tangent
        s2 = (h - sign * d4) / a2
        if abs(s2) <= 1:
            r5 = a2 * np.sqrt(1 - s2 * s2)
            cands += [r5 + a5, abs(r5 - a5)]
    cands = [c for c in cands if c >= 0]
    return rng.choice(cands) if cands else np.nan


def _vertical_border(robot, rng, n):
    reach = robot.a2 + robot.d4 + robot.a5
    out = vertical_poses(n, int(rng.integers(1 << 30)), reach)
    for k in range(n):
        for _ in range(20):
            h = rng.uniform(-1.0, 1.0) * reach
            rho = _vertical_border_rho(robot, h, rng)
            if np.isfinite(rho):
                break
        else:
            rho, h = 0.5 * reach, 0.0
        ang = rng.uniform(-np.pi, np.pi)
        out[k, :3, 3] = [rho * np.cos(ang), rho * np.sin(ang), h + robot.d1]
    return out


def poses(kind: str, robot: Transpressor, n: int, rng) -> np.ndarray:
    """``n`` poses of one kind (see the module docstring)."""
    reach = robot.a2 + robot.d4 + robot.a5
    seed = int(rng.integers(1 << 30))
    if kind == "zaxis":
        return _zaxis(robot, rng, n)
    if kind == "zaxis_border":
        b = zaxis_borders(robot)
        return _zaxis(robot, rng, n, rng.choice(b, n) + _eps(rng, n) * reach)
    if kind == "near_zaxis":
        return perturbed(_zaxis(robot, rng, n), np.abs(_eps(rng, n)), seed)
    if kind == "vertical":
        return vertical_poses(n, seed, reach)
    if kind == "vertical_border":
        T = _vertical_border(robot, rng, n)
        T[:, :3, 3] += _eps(rng, n)[:, None] * reach * rng.normal(size=(n, 3)) / np.sqrt(3)
        return T
    if kind == "near_vertical":
        return perturbed(vertical_poses(n, seed, reach), np.abs(_eps(rng, n)), seed + 1)
    if kind == "near_fold":
        return perturbed(robot.fk(singular_q(n, seed, robot)), np.abs(_eps(rng, n)), seed + 1)
    if kind == "generic":
        return robot.fk(rng.uniform(-np.pi, np.pi, (n, 6)))
    raise ValueError(kind)


def theorem3_broken(b) -> np.ndarray:
    """``(N,)`` bool: the rows of a pose are not ``k`` per aspect (or one is on the singular set)."""
    n = len(b)
    c3, sb = b.labels[:, 2].astype(int), b.labels[:, 3].astype(int)
    aspect = np.where((c3 == 0) | (sb == 0), 4, (c3 < 0) * 2 + (sb < 0))
    per = np.bincount(b.pose_index * 5 + aspect, minlength=5 * n).reshape(n, 5)
    return (per[:, 4] > 0) | (per[:, :4].min(axis=1) != per[:, :4].max(axis=1))


def bad_rows(robot, b, Ts, tol=1e-9) -> int:
    if len(b.q) == 0:
        return 0
    F = robot.fk(b.q)
    T = Ts[b.pose_index]
    reach = robot.a2 + robot.d4 + robot.a5
    res = np.linalg.norm(F[:, :3, 3] - T[:, :3, 3], axis=1) / reach + np.linalg.norm(F[:, :3, :3] - T[:, :3, :3], axis=(1, 2))
    return int(np.sum(~(res <= tol)))


def run(total: int, seed: int = 0, chunk: int = 4096, verbose: bool = True) -> dict:
    """Fuzz ``total`` poses spread over designs and kinds; returns the counters."""
    rng = np.random.default_rng(seed)
    stats = collections.defaultdict(collections.Counter)
    counts = collections.defaultdict(collections.Counter)
    cells = [(d, k) for d in DESIGNS for k in KINDS]
    per_cell = max(1, total // len(cells))
    done = 0
    t0 = time.perf_counter()
    for dname, kind in cells:
        robot = Transpressor(*DESIGNS[dname])
        left = per_cell
        while left > 0:
            m = min(chunk, left)
            left -= m
            Ts = poses(kind, robot, m, rng)
            done += m
            for method in ("exact", "auto"):
                part = Ts if method == "exact" else Ts[: max(1, m // 4)]
                try:
                    b = robot.ik_batch(part, method=method)
                except Exception:  # count them pose by pose
                    for T in part:
                        try:
                            robot.ik(T, method=method)
                        except Exception:
                            stats[kind]["exceptions"] += 1
                    continue
                stats[kind]["poses " + method] += len(part)
                stats[kind]["bad_rows"] += bad_rows(robot, b, part)
                broken = theorem3_broken(b) & ~b.infinite
                stats[kind]["unflagged"] += int(np.sum(broken & ~b.near_singular))
                stats[kind]["flagged"] += int(np.sum(b.near_singular))
                if method == "exact":
                    counts[kind].update(b.count.tolist())
    elapsed = time.perf_counter() - t0
    if verbose:
        print(f"fuzz: {done} poses ({per_cell} per design and kind), {len(DESIGNS)} designs, {elapsed:.0f} s")
        print(f"{'kind':16s} {'exact':>9s} {'auto':>8s} {'exceptions':>10s} {'bad_rows':>8s} {'unflagged':>9s} {'flagged':>8s}  counts")
        for kind in KINDS:
            s = stats[kind]
            cs = " ".join(f"{c}:{v}" for c, v in sorted(counts[kind].items()))
            print(
                f"{kind:16s} {s['poses exact']:9d} {s['poses auto']:8d} {s['exceptions']:10d} {s['bad_rows']:8d} "
                f"{s['unflagged']:9d} {s['flagged']:8d}  {cs}"
            )
        tot = {k: sum(stats[kind][k] for kind in KINDS) for k in ("exceptions", "bad_rows", "unflagged")}
        print(f"total: exceptions {tot['exceptions']}, bad rows {tot['bad_rows']}, unflagged Theorem-3 breaks {tot['unflagged']}")
    return {"stats": stats, "counts": counts, "poses": done}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--poses", type=int, default=1_000_000)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--chunk", type=int, default=4096)
    args = ap.parse_args()
    run(args.poses, args.seed, args.chunk)


if __name__ == "__main__":
    main()
