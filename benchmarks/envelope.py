"""The exact IK solver's design envelope, measured over the link-length ratios.

After normalisation (:func:`transpressor.ik.batch.length_unit`) only the ratios of
``a2 : d4 : a5 : |d1|`` matter. For each design of a log grid over ``(a2/d4, a5/d4)`` (``d4 = 1``,
``d1 = 0``) and a line over ``|d1| / (a2 + d4 + a5)`` (paper ratios), the script makes poses
``T = fk(q)`` from random joint vectors ``q`` and counts

- *missing*: poses whose own ``q`` is not among the exact solver's solutions (within 1e-6 rad
  in every wrapped joint), i.e. the solver is not complete there;
- *errors*: poses on which the solver raised (counted apart).

Designs are built as bare DH tables (not ``Transpressor(...)``, which refuses those outside
the accepted envelope), so that the designs outside are measured too. It prints the table with the machine and date and writes ``docs/envelope.json``
(the numbers docs/envelope.md quotes) and ``docs/envelope.png``.

    .venv/bin/python benchmarks/envelope.py                  # full grid (a few minutes)
    .venv/bin/python benchmarks/envelope.py --poses 50 --step 1 -o /tmp/env.json   # quick look
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import platform
import sys
import time

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))

from transpressor.dh import dh_table, fk  # noqa: E402
from transpressor.envelope import ENVELOPE, envelope_violation  # noqa: E402
from transpressor.ik import solve_arrays  # noqa: E402


# The issue's table (issue 20): the paper's design with one length changed.
ISSUE_DESIGNS = [(3.0, 2.0, 7.0), (3.0, 2.0, 14.0), (3.0, 2.0, 20.0), (3.0, 2.0, 50.0), (3.0, 2.0, 100.0),
                 (3.0, 1e-5, 0.5), (3.0, 1e-6, 0.5), (3.0, 2.0, 1e-20), (1e-12, 2.0, 0.5)]
# More poses per design near the long-wrist edge, and on the equal-length line a2 = d4:
# (a2, d4, a5, poses, seed); seed 1 is the pose sample that first showed the rare near-c3 = 0 misses.
DEEP_DESIGNS = [(3.0, 2.0, 7.0, 2000, 1), (3.0, 2.0, 10.0, 2000, 1), (3.0, 2.0, 14.0, 2000, 1),
                (3.0, 2.0, 7.0, 2000, 500), (3.0, 2.0, 10.0, 2000, 501), (3.0, 2.0, 14.0, 2000, 502),
                (1.0, 1.0, 0.5, 2000, 503), (1.0, 1.0, 1.0, 2000, 504), (1.0, 1.0, 2.0, 2000, 505),
                (1.5, 1.0, 3.75, 2000, 506)]
BEGIN = "<!-- envelope.py: begin (generated from docs/envelope.json; do not edit) -->"
END = "<!-- envelope.py: end -->"


def _wrap(a):
    return (a + np.pi) % (2 * np.pi) - np.pi


def measure(a2: float, d4: float, a5: float, d1: float, poses: int, seed: int, tol: float = 1e-6) -> dict:
    """``{"missing", "errors", "poses", "mean_count"}`` of one design on ``poses`` FK-made poses."""
    table = dh_table(a2, d4, a5, d1)  # not Transpressor(...): designs outside the envelope are refused there
    q = np.random.default_rng(seed).uniform(-np.pi, np.pi, (poses, 6))
    Ts = fk(q, table)
    missing = errors = total = 0
    for i in range(poses):  # one pose per call: an exception costs only its own pose
        try:
            qs, _r, cnt, _inf = solve_arrays(table, Ts[i : i + 1], "exact", threads=1)
        except Exception:  # noqa: BLE001 - counted, not hidden: the point of the sweep
            errors += 1
            continue
        total += int(cnt[0])
        if len(qs) == 0 or np.min(np.max(np.abs(_wrap(qs - q[i])), axis=1)) > tol:
            missing += 1
    return {"missing": missing, "errors": errors, "poses": poses, "mean_count": total / max(poses - errors, 1)}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--poses", type=int, default=200, help="FK-made poses per design")
    ap.add_argument("--step", type=float, default=0.5, help="grid step in decades")
    ap.add_argument("--a2", type=float, nargs=2, default=(-8.0, 5.0), help="log10 range of a2/d4")
    ap.add_argument("--a5", type=float, nargs=2, default=(-12.0, 3.0), help="log10 range of a5/d4")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("-o", "--output", default=os.path.join(os.path.dirname(__file__), "..", "docs", "envelope.json"))
    ap.add_argument("--no-plot", action="store_true")
    ap.add_argument("--relabel", metavar="JSON", help="no new measurement: mark the rows of an earlier result "
                    "inside/outside the current envelope and rewrite the outputs")
    ap.add_argument("--add-deep", metavar="JSON", help="measure only the deep designs (more poses each) and "
                    "add them to an earlier result")
    args = ap.parse_args(argv)
    if args.relabel or args.add_deep:
        with open(args.relabel or args.add_deep) as fh:
            old = json.load(fh)
        meta = {k: old[k] for k in ("machine", "date", "seconds", "poses_per_design")}
        rows = old["rows"]
        if args.add_deep:
            rows = [r for r in rows if not r.get("deep")] + deep_rows(args.seed)
        return write(summarise(rows, meta), args)
    a2s = 10.0 ** np.arange(args.a2[0], args.a2[1] + 1e-9, args.step)
    a5s = 10.0 ** np.arange(args.a5[0], args.a5[1] + 1e-9, args.step)
    started = time.time()
    rows = []
    print(f"# envelope sweep, {platform.node()} ({platform.machine()}, {os.cpu_count()} cores, "
          f"Python {platform.python_version()}), {datetime.datetime.now(datetime.timezone.utc):%Y-%m-%d %H:%M} UTC")
    print(f"# {args.poses} FK-made poses per design, seed {args.seed}; d4 = 1, d1 = 0 on the grid")
    print(f"# {'a2/d4':>9} {'a5/d4':>9} {'d1/reach':>9} {'inside':>6} {'missing':>8} {'errors':>6} {'mean IKS':>8}")

    def run(a2, d4, a5, d1, seed):
        m = measure(a2, d4, a5, d1, args.poses, seed)
        inside = envelope_violation(a2, d4, a5, d1) is None
        row = {"a2": a2, "d4": d4, "a5": a5, "d1": d1, "inside": inside, **m}
        rows.append(row)
        print(f"  {a2 / d4:9.3g} {a5 / d4:9.3g} {abs(d1) / (a2 + d4 + a5):9.3g} {'yes' if inside else 'no':>6} "
              f"{m['missing']:>8} {m['errors']:>6} {m['mean_count']:>8.2f}", flush=True)

    for i, ra in enumerate(a2s):
        for j, r5 in enumerate(a5s):
            run(float(ra), 1.0, float(r5), 0.0, args.seed + 1000 * i + j)
    for k, rd in enumerate(np.logspace(-3, 3, 7)):  # the base height, at the paper's ratios
        run(3.0, 2.0, 0.5, float(rd * 5.5), args.seed + 7 + k)
    for k, (a2, d4, a5) in enumerate(ISSUE_DESIGNS):  # the designs of the issue's table
        run(a2, d4, a5, 0.0, args.seed + 77 + k)
    rows += deep_rows(args.seed)
    meta = {
        "machine": f"{platform.node()} ({platform.machine()}, {os.cpu_count()} cores)",
        "date": f"{datetime.datetime.now(datetime.timezone.utc):%Y-%m-%d %H:%M} UTC",
        "seconds": round(time.time() - started, 1),
        "poses_per_design": args.poses,
    }
    return write(summarise(rows, meta), args)


def deep_rows(seed: int) -> list:
    """:data:`DEEP_DESIGNS`, each with its own pose count and seed (``seed`` is added)."""
    out = []
    for a2, d4, a5, poses, s in DEEP_DESIGNS:
        m = measure(a2, d4, a5, 0.0, poses, seed + s)
        out.append({"a2": a2, "d4": d4, "a5": a5, "d1": 0.0, "deep": True, "seed": seed + s, **m})
        print(f"  deep {a2:g} {d4:g} {a5:g} (seed {seed + s}): {m['missing']} missing, {m['errors']} errors of {poses}", flush=True)
    return out


def summarise(rows: list, meta: dict) -> dict:
    """The result file's content: the measured rows, each marked inside or outside the current
    :data:`~transpressor.envelope.ENVELOPE`, and the totals."""
    for r in rows:
        r["inside"] = envelope_violation(r["a2"], r["d4"], r["a5"], r["d1"]) is None
    inside = [r for r in rows if r["inside"] and r["a2"] != r["d4"]]
    equal = [r for r in rows if r["inside"] and r["a2"] == r["d4"]]
    return {
        **meta,
        "envelope": ENVELOPE,
        # a2 = d4 exactly: the equal-length defect of issue 25 (not a matter of the ratios), apart
        "equal_lengths_inside": {"designs": len(equal), "poses": sum(r["poses"] for r in equal),
                                 "missing": sum(r["missing"] for r in equal), "errors": sum(r["errors"] for r in equal)},
        "designs": len(rows),
        "designs_inside": len(inside),
        "missing_inside": sum(r["missing"] for r in inside),
        "errors_inside": sum(r["errors"] for r in inside),
        "poses_inside": sum(r["poses"] for r in inside),
        "designs_outside_with_missing": sum(1 for r in rows if not r["inside"] and (r["missing"] or r["errors"])),
        "designs_outside": len(rows) - len(inside) - len(equal),
        "rows": rows,
    }


def write(summary: dict, args) -> int:
    print(f"# inside the envelope, a2 != d4: {summary['designs_inside']} designs, {summary['poses_inside']} poses, "
          f"{summary['missing_inside']} missing, {summary['errors_inside']} errors; outside: "
          f"{summary['designs_outside_with_missing']} of {summary['designs_outside']} designs miss or fail; "
          f"{summary['seconds']} s")
    out = os.path.abspath(args.output)
    with open(out, "w") as fh:
        json.dump(summary, fh, indent=1)
    print(f"# wrote {out}")
    if not args.no_plot:
        plot(summary, os.path.splitext(out)[0] + ".png")
    doc = os.path.join(os.path.dirname(out), "envelope.md")
    if os.path.exists(doc):
        update_doc(doc, summary)
        print(f"# updated the generated block of {doc}")
    return 0


def render(summary: dict) -> str:
    """The generated block of docs/envelope.md: every number in it comes from ``summary``."""
    env = summary["envelope"]
    lines = [
        f"Measured on {summary['machine']}, {summary['date']}, {summary['poses_per_design']} FK-made poses per "
        f"design ({summary['seconds']} s).",
        "",
        "The accepted envelope (`transpressor.envelope.ENVELOPE`):",
        "",
        *[f"- `{lo:g} <= {k} <= {hi:g}`" if lo > 0 else f"- `{k} <= {hi:g}`" for k, (lo, hi) in env.items()],
        "",
        f"Inside it (designs with `a2 != d4`): {summary['designs_inside']} designs, {summary['poses_inside']} poses, "
        f"**{summary['missing_inside']} missing**, **{summary['errors_inside']} exceptions**. On the line `a2 = d4` "
        f"inside it (the equal-length defect, issue 25): {summary['equal_lengths_inside']['designs']} designs, "
        f"{summary['equal_lengths_inside']['poses']} poses, {summary['equal_lengths_inside']['missing']} missing, "
        f"{summary['equal_lengths_inside']['errors']} exceptions. "
        f"Outside it, {summary['designs_outside_with_missing']} of the {summary['designs_outside']} designs "
        "miss solutions or raise on some pose.",
        "",
    ]
    grid = [r for r in summary["rows"] if r["d1"] == 0.0 and r["d4"] == 1.0 and not r.get("deep")]
    a2s = sorted({r["a2"] for r in grid})
    a5s = sorted({r["a5"] for r in grid})
    cell = {(r["a2"], r["a5"]): r for r in grid}
    lines += ["Missing (`m`) and raising (`e`) poses per design; `.` is none; brackets: outside the envelope.", ""]
    lines.append("| a5/d4 \\ a2/d4 | " + " | ".join(f"{a:.2g}" for a in a2s) + " |")
    lines.append("|---" * (len(a2s) + 1) + "|")
    for a5 in reversed(a5s):
        row = []
        for a2 in a2s:
            r = cell.get((a2, a5))
            if r is None:
                row.append("")
                continue
            v = "." if not (r["missing"] or r["errors"]) else " ".join(
                x for x in (f"{r['missing']}m" if r["missing"] else "", f"{r['errors']}e" if r["errors"] else "") if x)
            row.append(v if r["inside"] else f"[{v}]")
        lines.append(f"| {a5:.2g} | " + " | ".join(row) + " |")
    lines += ["", "Other designs (`d1` at the paper's ratios, the issue's table, and the deep rows with more poses):", "",
              "| a2 | d4 | a5 | d1 | seed | inside | missing | exceptions | mean IKS |", "|---|---|---|---|---|---|---|---|---|"]
    for r in summary["rows"]:
        if r in grid and (r["a2"], r["d4"], r["a5"]) not in ISSUE_DESIGNS:
            continue
        lines.append(f"| {r['a2']:g} | {r['d4']:g} | {r['a5']:g} | {r['d1']:g} | {r.get('seed', '')} | {'yes' if r['inside'] else 'no'} | "
                     f"{r['missing']}/{r['poses']} | {r['errors']}/{r['poses']} | {r['mean_count']:.2f} |")
    return "\n".join(lines)


def update_doc(path: str, summary: dict) -> None:
    with open(path) as fh:
        text = fh.read()
    if BEGIN not in text or END not in text:
        return
    head, rest = text.split(BEGIN, 1)
    _old, tail = rest.split(END, 1)
    with open(path, "w") as fh:
        fh.write(head + BEGIN + "\n" + render(summary) + "\n" + END + tail)


def plot(summary: dict, path: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    grid = [r for r in summary["rows"] if r["d1"] == 0.0 and r["d4"] == 1.0 and not r.get("deep")]
    a2s = sorted({r["a2"] for r in grid})
    a5s = sorted({r["a5"] for r in grid})
    share = np.full((len(a5s), len(a2s)), np.nan)
    inside = np.zeros((len(a5s), len(a2s)))
    for r in grid:
        i, j = a5s.index(r["a5"]), a2s.index(r["a2"])
        share[i, j] = (r["missing"] + r["errors"]) / r["poses"]
        inside[i, j] = r["inside"]
    x, y = np.log10(a2s), np.log10(a5s)
    fig, ax = plt.subplots(figsize=(7.0, 6.0))
    hx, hy = 0.5 * (x[1] - x[0]), 0.5 * (y[1] - y[0])
    im = ax.imshow(share, origin="lower", extent=(x[0] - hx, x[-1] + hx, y[0] - hy, y[-1] + hy),
                   cmap="magma_r", vmin=0, vmax=1, aspect="auto")
    ax.contour(x, y, inside, levels=[0.5], colors="tab:cyan", linewidths=2)
    jj, ii = np.nonzero(share > 0)  # mark every design with a miss, however rare (1 pose in 200 is pale)
    ax.plot(x[ii], y[jj], "x", color="tab:blue", ms=3, label="some pose missing or raising")
    ax.plot([], [], color="tab:cyan", lw=2, label="accepted envelope (its grid cells)")
    ax.set_xlabel("log10 a2/d4")
    ax.set_ylabel("log10 a5/d4")
    ax.set_title("share of FK-made poses whose own q is missing (or that raise)", fontsize=10)
    fig.colorbar(im, ax=ax)
    ax.legend(loc="lower left", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    print(f"# wrote {path}")


if __name__ == "__main__":
    raise SystemExit(main())
