"""Solution-count maps: the number of IKS on a 2D grid of poses, computed in chunks on Dask.

Two kinds of slice:

- **workspace**: positions on a grid in the plane ``xz``, ``yz`` or ``xy`` (at ``offset``
  along the third axis), one fixed orientation;
- **orientation**: one fixed position, the direction of ``z_E`` on a grid of azimuth
  ``phi`` (columns, ``(-pi, pi]``) and polar angle ``theta`` (rows, ``[0, pi]``), with
  ``R = Rz(phi) Ry(theta) Rz(psi)``.

The orientation slice covers all of orientation space that matters: the number of IKS depends
on the pose only through ``p_E`` and the *line* of ``z_E`` (paper Sect. 3.2: the circle ``S``
and its tangency condition do not see the rotation about ``z_E``, which ``theta6`` absorbs).
Rows ``theta = 0`` and ``pi`` are the vertical-``z_E`` family of Sect. 3.3; for a position on
the ``z1`` axis, the row ``theta = pi/2`` is the ``z1``-axis family of Sect. 3.4.
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

from .chunked import Engine, Field, Layout, run_ranges
from .counts import COUNT_COLOURS, GENERIC_COUNTS, MAX_IKS
from .robot import Transpressor

PLANES = {"xz": (0, 2, 1), "yz": (1, 2, 0), "xy": (0, 1, 2)}  # (u axis, v axis, normal axis)


@dataclass(frozen=True)
class MapSpec:
    """What a count map is of. Everything is plain data so it can key a chunk store.

    ``u`` and ``v`` are ``(lo, hi, n)`` of the columns and rows (``np.linspace``).
    """

    robot: tuple[float, float, float, float]  # a2, d4, a5, d1
    kind: str  # "workspace" | "orientation"
    u: tuple[float, float, int]
    v: tuple[float, float, int]
    plane: str = "xz"
    offset: float = 0.0
    rotation: tuple[float, ...] = (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)
    position: tuple[float, float, float] = (0.0, 0.0, 0.0)
    psi: float = 0.0
    label: str = field(default="", compare=False)
    # The robot's cell (16 floats each, row-major; see transpressor.cell): poses are TCP poses in the world.
    base: tuple[float, ...] | None = None
    tool: tuple[float, ...] | None = None

    def __post_init__(self) -> None:
        if self.kind not in ("workspace", "orientation"):
            raise ValueError(f"kind must be 'workspace' or 'orientation', got {self.kind!r}")
        if self.plane not in PLANES:
            raise ValueError(f"plane must be one of {sorted(PLANES)}, got {self.plane!r}")
        for name, (lo, hi, n) in (("u", self.u), ("v", self.v)):
            if not (int(n) >= 2 and math.isfinite(lo) and math.isfinite(hi) and hi > lo):
                raise ValueError(f"{name} range must be (lo, hi, n) with lo < hi finite and n >= 2, got {(lo, hi, n)}")
        R = np.asarray(self.rotation, dtype=float).reshape(3, 3)
        if not np.allclose(R @ R.T, np.eye(3), atol=1e-9) or np.linalg.det(R) < 0:
            raise ValueError("rotation is not a rotation matrix")
        if not all(math.isfinite(x) for x in (*self.position, self.offset, self.psi)):
            raise ValueError("position, offset and psi must be finite")

    def transpressor(self) -> Transpressor:
        a2, d4, a5, d1 = self.robot
        as44 = lambda t: None if t is None else np.array(t).reshape(4, 4)  # noqa: E731
        return Transpressor(a2=a2, d4=d4, a5=a5, d1=d1, base=as44(self.base), tool=as44(self.tool))

    def axes(self) -> tuple[np.ndarray, np.ndarray]:
        return np.linspace(*self.u[:2], int(self.u[2])), np.linspace(*self.v[:2], int(self.v[2]))

    def job(self) -> dict[str, Any]:
        d = asdict(self)
        d.pop("label")
        for k in ("base", "tool"):  # absent without a cell: stores of earlier runs stay valid
            if d[k] is None:
                d.pop(k)
        return {"what": "count map", **d}


def default_extent(robot: Transpressor, plane: str) -> tuple[float, float, float, float]:
    """``(u_lo, u_hi, v_lo, v_hi)``: a square of half-width ``a2 + d4 + a5`` about the shoulder."""
    r = 1.02 * (robot.a2 + robot.d4 + robot.a5)
    c = _shoulder(robot)
    iu, iv, _ = PLANES[plane]
    return c[iu] - r, c[iu] + r, c[iv] - r, c[iv] + r


def _shoulder(robot: Transpressor) -> np.ndarray:
    """The shoulder ``(0, 0, d1)`` of ``T_1``, in the world."""
    c = np.array([0.0, 0.0, robot.d1])
    return c if robot.base is None else robot.base[:3, :3] @ c + robot.base[:3, 3]


def _cell(robot: Transpressor) -> dict:
    flat = lambda T: None if T is None else tuple(float(x) for x in np.asarray(T).ravel())  # noqa: E731
    return {"base": flat(robot.base), "tool": flat(robot.tool)}


def workspace_spec(
    robot: Transpressor,
    rotation: np.ndarray,
    plane: str = "xz",
    offset: float = 0.0,
    resolution: int = 400,
    extent: tuple[float, float, float, float] | None = None,
    label: str = "",
) -> MapSpec:
    """A ``resolution`` x ``resolution`` workspace slice at a fixed orientation ``rotation``.

    Inputs go through :mod:`transpressor.validation` like every pose: ``rotation`` (3, 3) must be
    a rotation (projected onto SO(3)), ``offset`` and ``extent`` (``u_lo < u_hi``, ``v_lo < v_hi``,
    widths finite) real numbers.
    """
    from .validation import pose, real_array, real_scalar

    if plane not in PLANES:
        raise ValueError(f"plane must be one of {sorted(PLANES)}, got {plane!r}")
    R = real_array(rotation, "rotation")
    if R.shape != (3, 3):
        raise ValueError(f"rotation must have shape (3, 3), got {R.shape}")
    T = np.eye(4)
    T[:3, :3] = R
    R = pose(T, "rotation")[:3, :3]
    offset = real_scalar(offset, "offset")
    if extent is None:
        extent = default_extent(robot, plane)
    ext = real_array(extent, "extent")
    if ext.shape != (4,) or not np.all(np.isfinite(ext)):
        raise ValueError(f"extent must be 4 finite numbers (u_lo, u_hi, v_lo, v_hi), got {extent!r}")
    lo_u, hi_u, lo_v, hi_v = (float(x) for x in ext)
    if not (lo_u < hi_u and lo_v < hi_v) or not (math.isfinite(hi_u - lo_u) and math.isfinite(hi_v - lo_v)):
        raise ValueError(f"extent needs u_lo < u_hi and v_lo < v_hi with finite widths, got {extent!r}")
    return MapSpec(
        robot=(robot.a2, robot.d4, robot.a5, robot.d1), kind="workspace",
        u=(float(lo_u), float(hi_u), int(resolution)), v=(float(lo_v), float(hi_v), int(resolution)),
        plane=plane, offset=offset, rotation=tuple(float(x) for x in R.ravel()),
        label=label, **_cell(robot),
    )


def orientation_spec(robot: Transpressor, position, resolution: int = 200, psi: float = 0.0, label: str = "") -> MapSpec:
    """Directions of ``z_E`` on a ``2 resolution + 1`` (azimuth) x ``resolution`` (polar) grid at ``position``."""
    from .validation import real_array, real_scalar

    pos = real_array(position, "position")
    if pos.shape != (3,) or not np.all(np.isfinite(pos)):
        raise ValueError(f"position must be 3 finite numbers, got {position!r}")
    position, psi = pos, real_scalar(psi, "psi")
    return MapSpec(
        robot=(robot.a2, robot.d4, robot.a5, robot.d1), kind="orientation",
        # An odd number of azimuths puts phi + pi on the grid too (z_E and -z_E give the same count).
        u=(-math.pi, math.pi, 2 * int(resolution) + 1), v=(0.0, math.pi, int(resolution)),
        position=tuple(float(x) for x in position), psi=float(psi), label=label, **_cell(robot),
    )


def slice_poses(spec: MapSpec, rows: slice) -> np.ndarray:
    """Poses of grid rows ``rows``, ``(n_rows * n_u, 4, 4)``, row-major (``u`` fastest)."""
    u, v = spec.axes()
    v = v[rows]
    uu, vv = np.meshgrid(u, v)
    n = uu.size
    T = np.zeros((n, 4, 4))
    T[:, 3, 3] = 1.0
    if spec.kind == "workspace":
        iu, iv, iw = PLANES[spec.plane]
        T[:, :3, :3] = np.asarray(spec.rotation).reshape(3, 3)
        T[:, iu, 3], T[:, iv, 3], T[:, iw, 3] = uu.ravel(), vv.ravel(), spec.offset
    else:
        eul = np.stack([uu.ravel(), vv.ravel(), np.full(n, spec.psi)], axis=1)
        T[:, :3, :3] = Rotation.from_euler("ZYZ", eul).as_matrix()
        T[:, :3, 3] = spec.position
    return T


def count_rows(arg: tuple[dict[str, Any], int, int]) -> dict[str, np.ndarray]:
    """Chunk task: IKS counts of grid rows ``start:stop`` (exact solver), ``int8`` and a continuum flag."""
    from .ik import solve_arrays

    spec_dict, start, stop = arg
    spec = MapSpec(**spec_dict)
    Ts = slice_poses(spec, slice(start, stop))
    robot = spec.transpressor()
    if spec.base is not None or spec.tool is not None:
        from .cell import to_flange

        Ts = np.ascontiguousarray(to_flange(robot, Ts))  # the IKS of a TCP pose are those of its flange pose
    _, _, cnt, inf = solve_arrays(robot.table, Ts, "exact")
    shape = (stop - start, int(spec.u[2]))
    return {"count": cnt.astype(np.int8).reshape(shape), "infinite": inf.reshape(shape)}


def _no_count_on_a_continuum(chunk: dict[str, np.ndarray]) -> str | None:
    # The exact solver reports a continuum as count 0 with the flag set (ik.exact.solve_pose_exact).
    return "has a count != 0 at a continuum" if np.any(chunk["count"][chunk["infinite"]]) else None


def map_layout(spec: MapSpec) -> Layout:
    """A valid chunk of :func:`count_rows`: per grid row, ``n_u`` counts in ``0..MAX_IKS``
    (``int8``) and continuum flags, no count where the flag is set."""
    n_u = int(spec.u[2])
    return Layout(
        {"count": Field("int8", (n_u,), 0, MAX_IKS), "infinite": Field("bool", (n_u,))}, rule=_no_count_on_a_continuum
    )


@dataclass
class CountMap:
    """Counts ``(n_v, n_u)`` on the grid of ``spec`` (``count[i, j]`` at ``v[i]``, ``u[j]``)."""

    spec: MapSpec
    u: np.ndarray
    v: np.ndarray
    count: np.ndarray
    infinite: np.ndarray

    def histogram(self) -> dict[int, int]:
        vals, n = np.unique(self.count[~self.infinite], return_counts=True)
        return {int(a): int(b) for a, b in zip(vals, n)}

    def save(self, path: Path) -> None:
        from .outputs import savez_compressed

        savez_compressed(
            path, count=self.count, infinite=self.infinite, u=self.u, v=self.v,
            spec=json.dumps(self.spec.job()), label=self.spec.label,
        )

    @classmethod
    def load(cls, path: Path) -> "CountMap":
        with np.load(path) as z:
            job = json.loads(str(z["spec"]))
            job.pop("what")
            job = {k: tuple(v) if isinstance(v, list) else v for k, v in job.items()}
            spec = MapSpec(**job, label=str(z["label"]))
            return cls(spec, z["u"], z["v"], z["count"], z["infinite"])


def count_map(
    spec: MapSpec,
    engine: Engine = Engine(),
    store: Path | None = None,
    rows_per_chunk: int | None = None,
    progress: bool = True,
) -> CountMap:
    """Count the IKS of every grid pose of ``spec`` on ``engine``, resuming from ``store``."""
    n_u, n_v = int(spec.u[2]), int(spec.v[2])
    out = run_ranges(
        count_rows, asdict(spec), n_v, rows_per_chunk or max(1, 4096 // n_u), job=spec.job(), layout=map_layout(spec),
        engine=engine, store=store, progress=progress, desc=f"count map {n_v}x{n_u}",
    )
    u, v = spec.axes()
    return CountMap(spec, u, v, out["count"], out["infinite"])


def family_law(cmap: CountMap) -> tuple[str, np.ndarray] | None:
    """The closed-form count law on the grid where one applies: ``("vertical", counts (n_v, n_u))``.

    Applies to a workspace slice whose orientation has ``z_E = +-z1`` (Sect. 3.3); borders of
    the law are where it changes. Returns None otherwise.
    """
    from .counts import vertical_count

    spec = cmap.spec
    if spec.kind != "workspace" or abs(abs(np.asarray(spec.rotation).reshape(3, 3)[2, 2]) - 1) > 1e-12:
        return None
    if spec.base is not None or spec.tool is not None:
        return None  # the laws are stated for flange poses in T_1
    robot = spec.transpressor()
    T = slice_poses(spec, slice(None))
    rho = np.hypot(T[:, 0, 3], T[:, 1, 3])
    law = np.array([vertical_count(robot, r, z) if r > 0 else -1 for r, z in zip(rho, T[:, 2, 3])])
    return "vertical", law.reshape(cmap.count.shape)


def _zaxis_marks(cmap: CountMap) -> tuple[float, np.ndarray] | None:
    """For a workspace plane through the ``z1`` axis with horizontal ``z_E``: the axis position
    ``u`` and the heights where the Sect. 3.4 law changes."""
    from .counts import zaxis_borders

    spec = cmap.spec
    R = np.asarray(spec.rotation).reshape(3, 3)
    if spec.kind != "workspace" or spec.plane == "xy" or abs(spec.offset) > 1e-12 or abs(R[2, 2]) > 1e-12:
        return None
    if spec.base is not None or spec.tool is not None:
        return None
    return 0.0, zaxis_borders(spec.transpressor())


OTHER, CONTINUUM = "#fdae6b", "#d62728"


def plot_map(cmap: CountMap, path) -> None:
    """Draw the map: discrete colours for 0/4/8/12/16, other counts (borders) and continua
    flagged, the base marked, the closed-form family borders overlaid where they apply."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import to_rgb
    from matplotlib.patches import Patch

    spec, c = cmap.spec, cmap.count
    rgb = np.empty(c.shape + (3,))
    rgb[:] = to_rgb(OTHER)
    for k, col in COUNT_COLOURS.items():
        rgb[c == k] = to_rgb(col)
    rgb[cmap.infinite] = to_rgb(CONTINUUM)
    total = c.size
    fig, ax = plt.subplots(figsize=(7.6, 6.4) if spec.kind == "workspace" else (10.5, 5.0), dpi=110)
    ext = [cmap.u[0], cmap.u[-1], cmap.v[0], cmap.v[-1]]
    ax.imshow(rgb, origin="lower", extent=ext, interpolation="nearest", aspect="equal" if spec.kind == "workspace" else "auto")
    handles = [Patch(color=COUNT_COLOURS[k], label=f"{k} IKS ({np.mean(c[~cmap.infinite] == k) * 100:.1f}%)") for k in GENERIC_COUNTS]
    other = (~np.isin(c, GENERIC_COUNTS)) & ~cmap.infinite
    if other.any():
        handles.append(Patch(color=OTHER, label=f"other count, on a border ({other.sum() / total * 100:.2f}%)"))
    if cmap.infinite.any():
        handles.append(Patch(color=CONTINUUM, label=f"continuum ({cmap.infinite.sum()} poses)"))
    robot = spec.transpressor()
    name = f"a2={robot.a2:g}, d4={robot.d4:g}, a5={robot.a5:g}" + (f", d1={robot.d1:g}" if robot.d1 else "")
    if spec.kind == "workspace":
        iu, iv, iw = PLANES[spec.plane]
        axes_names = "xyz"
        base = _shoulder(robot)
        ax.plot([base[iu]], [base[iv]], "k^", ms=9, mec="w", label="base (shoulder)")
        handles.append(ax.lines[-1])
        if spec.plane != "xy" and abs(spec.offset) < 1e-12:
            ax.axvline(0.0, color="k", lw=0.5, alpha=0.5)
        law = family_law(cmap)
        if law is not None:
            ax.contour(cmap.u, cmap.v, law[1], levels=[-0.5, 2, 6, 10, 14], colors="k", linewidths=0.8, linestyles="--")
            handles.append(plt.Line2D([], [], color="k", ls="--", lw=0.8, label="borders of the Sect. 3.3 law (vertical z_E)"))
        marks = _zaxis_marks(cmap)
        if marks is not None:
            u0, heights = marks
            heights = heights[(heights >= ext[2]) & (heights <= ext[3])]
            ax.plot(np.full(len(heights), u0), heights, "_", color="#d62728", ms=14, mew=2)
            handles.append(plt.Line2D([], [], color="#d62728", marker="_", ls="", ms=14, mew=2, label="z1-axis law borders (Sect. 3.4)"))
        ax.set_xlabel(axes_names[iu])
        ax.set_ylabel(axes_names[iv])
        where = f"{spec.plane} plane, {axes_names[iw]} = {spec.offset:g}"
    else:
        from .counts import vertical_count, zaxis_count

        p = np.asarray(spec.position)
        rho = float(np.hypot(p[0], p[1]))
        notes = []
        if rho > 0:
            k = vertical_count(robot, rho, p[2])
            for th in (0.0, math.pi):
                ax.axhline(th, color="k", ls="--", lw=1.5)
            notes.append(f"theta = 0, pi: vertical z_E,\nSect. 3.3 law: {k} IKS")
        else:
            ax.axhline(math.pi / 2, color="k", ls="--", lw=0.8)
            notes.append(f"theta = pi/2: z1-axis family,\nSect. 3.4 law: {zaxis_count(robot, p[2])} IKS")
        handles.append(plt.Line2D([], [], color="k", ls="--", label="; ".join(notes)))
        ax.set_xlabel("azimuth phi of z_E (rad)")
        ax.set_ylabel("polar angle theta of z_E (rad)")
        where = f"p_E = ({p[0]:g}, {p[1]:g}, {p[2]:g}), z_E = (sin t cos p, sin t sin p, cos t)"
    ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, frameon=False)
    title = f"number of IKS, {where}"
    ax.set_title(title + (f"\n{spec.label}" if spec.label else "") + f"; {name}", fontsize=9)
    fig.tight_layout()
    from .outputs import savefig

    try:
        savefig(fig, path, bbox_inches="tight")
    finally:
        plt.close(fig)
