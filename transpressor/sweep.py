"""Design sweeps over ``(a2/d4, a5/d4)`` with ``d4 = 1``, in chunks on Dask.

Per design:

- the IKS counts over one fixed sample of poses: the same unit-scale draws for every design
  (positions uniform in the unit ball, orientations uniform in SO(3), from ``seed``), scaled
  by the design's reach ``a2 + d4 + a5`` about the shoulder, so every design is probed at
  the same relative places; reported as the largest count, the histogram, and the fraction of
  *reachable* sample poses (count > 0) that have 16;
- Sect. 4's test: is the linear path ``theta^0 -> theta^1`` of Table 1 at the right-angle
  pose ``p_Ez = sqrt(a2^2 - d4^2)`` certified singularity-free (:func:`.conditions.check`,
  i.e. :func:`.paths.certify_path`)? The pose exists only for ``a2 > d4`` and both of its
  triangles; elsewhere the verdict is "no such pose".
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .chunked import Engine, Field, Layout, run_ranges
from .counts import COUNT_COLOURS, GENERIC_COUNTS, MAX_IKS
from .robot import Transpressor



@dataclass(frozen=True)
class SweepSpec:
    """A grid of designs (``np.linspace`` of each ratio) and the pose sample."""

    a2_over_d4: tuple[float, float, int] = (1.05, 4.0, 20)
    a5_over_d4: tuple[float, float, int] = (0.02, 1.5, 20)
    poses: int = 2000
    seed: int = 0

    def __post_init__(self) -> None:
        for name, (lo, hi, n) in (("a2/d4", self.a2_over_d4), ("a5/d4", self.a5_over_d4)):
            if not (lo > 0 and math.isfinite(hi) and hi >= lo and int(n) >= 1):
                raise ValueError(f"{name} range must be (lo, hi, n) with 0 < lo <= hi finite and n >= 1, got {(lo, hi, n)}")
        if self.poses < 1:
            raise ValueError(f"poses must be >= 1, got {self.poses}")

    def axes(self) -> tuple[np.ndarray, np.ndarray]:
        return np.linspace(*self.a2_over_d4[:2], int(self.a2_over_d4[2])), np.linspace(*self.a5_over_d4[:2], int(self.a5_over_d4[2]))

    def job(self) -> dict[str, Any]:
        return {"what": "design sweep", **asdict(self)}


def unit_sample(n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """``n`` positions uniform in the unit ball and ``n`` uniform rotations, ``(n, 3)``, ``(n, 3, 3)``."""
    from scipy.spatial.transform import Rotation

    rng = np.random.default_rng(seed)
    d = rng.normal(size=(n, 3))
    p = d / np.linalg.norm(d, axis=1, keepdims=True) * rng.uniform(0, 1, (n, 1)) ** (1 / 3)
    quat = rng.normal(size=(n, 4))  # normalised Gaussian quaternions are uniform on SO(3)
    return p, Rotation.from_quat(quat / np.linalg.norm(quat, axis=1, keepdims=True)).as_matrix()


def design_poses(robot: Transpressor, unit: tuple[np.ndarray, np.ndarray]) -> np.ndarray:
    """The unit sample scaled to ``robot``'s reach about its shoulder, ``(n, 4, 4)``."""
    p, R = unit
    T = np.zeros((len(p), 4, 4))
    T[:, :3, :3] = R
    T[:, :3, 3] = p * (robot.a2 + robot.d4 + robot.a5) + [0.0, 0.0, robot.d1]
    T[:, 3, 3] = 1.0
    return T


def sweep_designs(arg: tuple[dict[str, Any], int, int]) -> dict[str, np.ndarray]:
    """Chunk task: designs ``start:stop`` of the flattened grid (row = ``a5/d4``, column = ``a2/d4``)."""
    from .conditions import check
    from .ik import solve_arrays

    spec_dict, start, stop = arg
    spec = SweepSpec(**spec_dict)
    a2s, a5s = spec.axes()
    unit = unit_sample(spec.poses, spec.seed)
    n = stop - start
    out = {
        # the generic counts, then "other" (border counts) and "continuum"
        "hist": np.zeros((n, len(GENERIC_COUNTS) + 2), dtype=np.int64),
        "max_count": np.zeros(n, dtype=np.int64),
        "right_angle": np.zeros(n, dtype=bool),
        "certified": np.zeros(n, dtype=bool),
    }
    for k, flat in enumerate(range(start, stop)):
        i, j = divmod(flat, len(a2s))
        robot = Transpressor(a2=float(a2s[j]), d4=1.0, a5=float(a5s[i]))
        _, _, cnt, inf = solve_arrays(robot.table, design_poses(robot, unit), "exact")
        finite = cnt[~inf]
        out["hist"][k, : len(GENERIC_COUNTS)] = [(finite == b).sum() for b in GENERIC_COUNTS]
        out["hist"][k, len(GENERIC_COUNTS)] = (~np.isin(finite, GENERIC_COUNTS)).sum()
        out["hist"][k, -1] = inf.sum()
        out["max_count"][k] = finite.max(initial=0)
        rep = check(robot)
        out["right_angle"][k], out["certified"][k] = rep.triangles, rep.certified
    return out


def sweep_layout(spec: SweepSpec) -> Layout:
    """A valid chunk of :func:`sweep_designs`: per design a histogram of the ``poses`` sample
    poses that sums to ``poses``, a largest count in ``0..MAX_IKS``, and a path certified only
    where the right-angle pose exists."""
    bins = len(GENERIC_COUNTS) + 2

    def rule(chunk: dict[str, np.ndarray]) -> str | None:
        hist, mx = chunk["hist"], chunk["max_count"]
        if np.any(hist.sum(axis=1) != spec.poses):
            return f"has a histogram that does not sum to {spec.poses} poses"
        seen = np.where(hist[:, : len(GENERIC_COUNTS)] > 0, GENERIC_COUNTS, 0).max(axis=1)
        if np.any(mx < seen) or np.any(~np.isin(mx, GENERIC_COUNTS) & (hist[:, -2] == 0)):
            return "has a largest count that its histogram contradicts"
        if np.any(chunk["certified"] & ~chunk["right_angle"]):
            return "has a design certified without its right-angle pose"
        return None

    return Layout(
        {
            "hist": Field("int64", (bins,), 0, spec.poses),
            "max_count": Field("int64", (), 0, MAX_IKS),
            "right_angle": Field("bool"),
            "certified": Field("bool"),
        },
        rule=rule,
    )


@dataclass
class SweepResult:
    """Per-design arrays on the grid, shape ``(n_a5, n_a2)`` (rows ``a5/d4``, columns ``a2/d4``)."""

    spec: SweepSpec
    a2_over_d4: np.ndarray
    a5_over_d4: np.ndarray
    hist: np.ndarray  # (n_a5, n_a2, 7): counts 0, 4, 8, 12, 16, other, continuum
    max_count: np.ndarray
    right_angle: np.ndarray
    certified: np.ndarray

    @property
    def reachable(self) -> np.ndarray:
        return self.hist[..., 1:].sum(axis=-1)

    @property
    def frac16(self) -> np.ndarray:
        """Fraction of the reachable sample poses with 16 IKS (0 where none is reachable)."""
        return self.hist[..., 4] / np.maximum(self.reachable, 1)

    def save(self, path: Path) -> None:
        from .outputs import savez_compressed

        savez_compressed(
            path, a2_over_d4=self.a2_over_d4, a5_over_d4=self.a5_over_d4, hist=self.hist, max_count=self.max_count,
            frac16=self.frac16, right_angle=self.right_angle, certified=self.certified, spec=json.dumps(self.spec.job()),
            hist_bins=np.array(["0", "4", "8", "12", "16", "other", "continuum"]),
        )


def design_sweep(
    spec: SweepSpec,
    engine: Engine = Engine(),
    store: Path | None = None,
    designs_per_chunk: int | None = None,
    progress: bool = True,
) -> SweepResult:
    """Run the sweep on ``engine`` (chunks of designs), resuming from ``store``."""
    a2s, a5s = spec.axes()
    out = run_ranges(
        sweep_designs, asdict(spec), len(a2s) * len(a5s), designs_per_chunk or max(1, min(len(a2s), 40_000 // spec.poses)),
        job=spec.job(), layout=sweep_layout(spec), engine=engine, store=store, progress=progress, desc=f"sweep {len(a5s)}x{len(a2s)} designs",
    )
    shape = (len(a5s), len(a2s))
    return SweepResult(
        spec, a2s, a5s, out["hist"].reshape(shape + (-1,)), out["max_count"].reshape(shape),
        out["right_angle"].reshape(shape), out["certified"].reshape(shape),
    )


def plot_sweep(res: SweepResult, path) -> None:
    """Three heat maps: largest count found, fraction with 16, Sect. 4 path verdict."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import BoundaryNorm, ListedColormap
    from matplotlib.patches import Patch

    da2 = (res.a2_over_d4[-1] - res.a2_over_d4[0]) / max(len(res.a2_over_d4) - 1, 1) / 2
    da5 = (res.a5_over_d4[-1] - res.a5_over_d4[0]) / max(len(res.a5_over_d4) - 1, 1) / 2
    ext = [res.a2_over_d4[0] - da2, res.a2_over_d4[-1] + da2, res.a5_over_d4[0] - da5, res.a5_over_d4[-1] + da5]
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.4), dpi=110, sharey=True)
    cmap = ListedColormap([COUNT_COLOURS[k] for k in GENERIC_COUNTS])
    im = axes[0].imshow(res.max_count, origin="lower", extent=ext, aspect="auto", cmap=cmap,
                        norm=BoundaryNorm([-2, 2, 6, 10, 14, 18], cmap.N))
    fig.colorbar(im, ax=axes[0], ticks=list(GENERIC_COUNTS), label="largest count found")
    axes[0].set_title(f"largest number of IKS over {res.spec.poses} sample poses", fontsize=9)
    im = axes[1].imshow(res.frac16 * 100, origin="lower", extent=ext, aspect="auto", cmap="viridis")
    fig.colorbar(im, ax=axes[1], label="% of reachable sample poses")
    axes[1].set_title("poses with 16 IKS (% of reachable)", fontsize=9)
    verdict = np.where(~res.right_angle, 0, np.where(res.certified, 2, 1))
    vc = ListedColormap(["#dddddd", "#fc8d59", "#1a9850"])
    axes[2].imshow(verdict, origin="lower", extent=ext, aspect="auto", cmap=vc, vmin=-0.5, vmax=2.5)
    axes[2].legend(
        handles=[Patch(color="#1a9850", label=f"certified ({res.certified.mean() * 100:.1f}%)"),
                 Patch(color="#fc8d59", label="not certified"),
                 Patch(color="#dddddd", label="no right-angle pose")],
        fontsize=8, loc="upper left",
    )
    axes[2].set_title("Table 1 linear path theta^0 -> theta^1 at p_Ez = sqrt(a2^2 - d4^2)", fontsize=9)
    for ax in axes:
        ax.plot([1.5], [0.25], "r*", ms=11)
        ax.set_xlabel("a2 / d4")
    axes[0].set_ylabel("a5 / d4")
    fig.suptitle("designs with d4 = 1 (red star: the paper's a2=3, d4=2, a5=1/2)", fontsize=10)
    fig.tight_layout()
    from .outputs import savefig

    try:
        savefig(fig, path)
    finally:
        plt.close(fig)
