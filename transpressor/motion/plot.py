"""Plot of a :class:`~.tracking.Tracking`: joint angles and ``|det J|`` of every branch against ``s``."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .tracking import ASPECTS

ASPECT_COLOURS = ("#1f77b4", "#ff7f0e", "#2ca02c", "#d62728")  # one per aspect (sign c3, sign B)


def _runs(flags: np.ndarray):
    """``(first_step, last_step + 1, flag)`` for each run of equal flags (sample index ranges)."""
    out = []
    k = 0
    while k < len(flags):
        m = k
        while m + 1 < len(flags) and flags[m + 1] == flags[k]:
            m += 1
        out.append((k, m + 1, bool(flags[k])))
        k = m + 1
    return out


def plot_tracking(tracking, output, plan=None, title: str | None = None) -> Path:
    """Write a PNG: one panel per joint (lifted angle vs ``s``) and one of ``|det J|`` (log scale).

    Branches are coloured by aspect; folds are marked (dotted vertical lines, a dot where the
    branches meet); a ``plan`` (:class:`~.planning.Plan`), if given, is drawn in black, its
    changes of solution as vertical jumps at their ``s``.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    robot = tracking.robot
    fig, axes = plt.subplots(7, 1, figsize=(9, 13), sharex=True)
    for b in tracking.branches:
        col = ASPECT_COLOURS[b.aspect] if b.aspect >= 0 else "grey"
        det = np.abs(robot.det_jacobian(b.q)) + 1e-300
        for lo, hi, ok in _runs(b.step_certified):  # certified steps solid, sampled ones dashed
            sl = slice(lo, hi + 1)
            style = "-" if ok else "--"
            for j in range(6):
                axes[j].plot(b.s[sl], b.q[sl, j], style, color=col, lw=1.2)
            axes[6].semilogy(b.s[sl], det[sl], style, color=col, lw=1.2)
    for f in tracking.folds:
        for ax in axes:
            ax.axvline(f.s, color="k", ls=":", lw=0.8)
        for i in f.branches:
            if i is None:
                continue
            b = tracking.branches[i]
            q = b.q[-1] if f.kind == "merge" else b.q[0]
            for j in range(6):
                axes[j].plot([f.s], [q[j]], "ko", ms=3)
    if plan is not None and plan.segments:
        for seg in plan.segments:
            if seg.kind == "follow":
                for j in range(6):
                    axes[j].plot(seg.s, seg.q[:, j], "k-", lw=2.2, alpha=0.6)
            else:
                for j in range(6):
                    axes[j].plot([seg.s[0], seg.s[0]], [seg.q[0, j], seg.q[-1, j]], "k-", lw=2.2, alpha=0.6)
                    axes[j].plot([seg.s[0]], [seg.q[-1, j]], "k^", ms=5)
    for j in range(6):
        axes[j].set_ylabel(f"q{j + 1} [rad]")  # the robot's joint values (DH angles unless a joint map is set)
    axes[6].set_ylabel("|det J|")
    axes[6].set_xlabel("path parameter s")
    handles = [plt.Line2D([], [], color=c, label=f"aspect {k} (sign c3, sign B) = {ASPECTS[k]}") for k, c in enumerate(ASPECT_COLOURS)]
    handles.append(plt.Line2D([], [], color="k", ls=":", label="fold"))
    handles.append(plt.Line2D([], [], color="grey", ls="--", label="sampled steps (not certified)"))
    if plan is not None:
        handles.append(plt.Line2D([], [], color="k", lw=2.2, alpha=0.6, label="plan (triangle: after a change of solution)"))
    axes[0].legend(handles=handles, fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    fig.suptitle(title or f"{len(tracking.branches)} branches, {len(tracking.folds)} folds, "
                 f"certified fraction {tracking.certified_fraction:.3f}")
    fig.tight_layout()
    out = Path(output)
    from ..outputs import savefig

    try:
        savefig(fig, out, dpi=110)
    finally:
        plt.close(fig)
    return out
