"""Solution-count laws of the paper's two closed-form families, and their plots.

Every sub-family of :mod:`transpressor.ik.analytic` contributes 4 IKS when its triangle
(or circle intersection) inequality holds strictly, so the count is 4 times the number
of valid sub-families. On a border (an equality) two solutions of a sub-family coincide,
or a left/right pair coincides with a wrist-out/in solution.

Vertical ``z_E`` (Sect. 3.3): 0, 4, 8, 12 or 16. On the ``z1`` axis (Sect. 3.4) only 0, 8
or 16: the Heron products of the four triangles satisfy
``f_LR(h + a5) f_LR(h - a5) = f_BF(d4 + a5) f_BF(d4 - a5)`` identically in ``h``, so an even
number of them is negative and the sub-families' borders coincide in pairs
(``docs/aspects.md``; an erratum to Sect. 3.5, which claims 0/4/8/12/16 for both families).
"""

from __future__ import annotations

import numpy as np

from .robot import Transpressor

GENERIC_COUNTS = (0, 4, 8, 12, 16)  # the counts off the borders (4 per valid sub-family; z1 axis: 0, 8, 16)
MAX_IKS = 16  # a 6R arm has at most 16 isolated IKS: the largest count a map or sweep can hold
# One colour per count, shared by every count plot (these, the maps, the design sweeps).
COUNT_COLOURS = dict(zip(GENERIC_COUNTS, ("#f2f2f2", "#c6dbef", "#6baed6", "#2171b5", "#08306b")))


def _triangle(a: float, b: float, c: float, tol: float) -> int:
    """+1 strict triangle, 0 on the border (degenerate), -1 impossible (sides a, b, c >= 0)."""
    lo, hi = abs(a - b), a + b
    if c < lo - tol or c > hi + tol:
        return -1
    if abs(c - lo) <= tol or abs(c - hi) <= tol:
        return 0
    return 1


def zaxis_subfamilies(robot: Transpressor, p_ez: float, tol: float = 1e-12) -> dict[str, int]:
    """Triangle status (+1 / 0 border / -1) of the four sub-families at ``p_E = (0, 0, p_ez)``."""
    h = p_ez - robot.d1
    return {
        "left/right, no wrist flip": _triangle(robot.a2, robot.d4, abs(h + robot.a5), tol),
        "left/right, wrist flipped": _triangle(robot.a2, robot.d4, abs(h - robot.a5), tol),
        "back/front, not flipped": _triangle(robot.a2, robot.d4 + robot.a5, abs(h), tol),
        "back/front, flipped": _triangle(robot.a2, abs(robot.d4 - robot.a5), abs(h), tol),
    }


def vertical_subfamilies(robot: Transpressor, rho_e: float, p_ez: float, tol: float = 1e-12) -> dict[str, int]:
    """Status of the four sub-families of a vertical-``z_E`` pose at distance ``rho_e`` from the axis."""
    a2, d4, a5 = robot.a2, robot.d4, robot.a5
    h = p_ez - robot.d1
    out = {}
    for rho5, name in ((rho_e + a5, "wrist in"), (abs(rho_e - a5), "wrist out")):
        out[name] = _triangle(a2, d4, float(np.hypot(rho5, h)), tol)
    for sign, name in ((1.0, "left/right, elbow down"), (-1.0, "left/right, elbow up")):
        s2 = (h - sign * d4) / a2
        if abs(s2) > 1 + tol:
            out[name] = -1
            continue
        rho5 = a2 * np.sqrt(max(0.0, 1 - s2 * s2))
        # Circles of radius rho5 (about the axis) and a5 (about p_E) meet iff this holds.
        out[name] = min(_triangle(rho5, a5, rho_e, tol), 1 if abs(s2) < 1 - tol else 0)
    return out


def _count(status: dict[str, int]) -> int:
    return 4 * sum(1 for v in status.values() if v == 1)


def zaxis_count(robot: Transpressor, p_ez: float) -> int:
    """Number of IKS of the ``z1``-axis family at height ``p_ez`` (off the measure-zero borders)."""
    return _count(zaxis_subfamilies(robot, p_ez))


def vertical_count(robot: Transpressor, rho_e: float, p_ez: float) -> int:
    """Number of IKS of a vertical-``z_E`` pose (``rho_e > 0``, off the borders)."""
    return _count(vertical_subfamilies(robot, rho_e, p_ez))


def zaxis_borders(robot: Transpressor) -> np.ndarray:
    """Heights ``p_Ez`` where the ``z1``-axis count changes (triangle equalities), sorted."""
    a2, d4, a5, d1 = robot.a2, robot.d4, robot.a5, robot.d1
    vals = []
    for side in (abs(a2 - d4), a2 + d4):
        vals += [side - a5, -side - a5, side + a5, -side + a5]  # |h + a5| = side, |h - a5| = side
    for L in (d4 + a5, abs(d4 - a5)):
        for side in (abs(a2 - L), a2 + L):
            vals += [side, -side]
    return np.unique(np.round(np.array(vals) + d1, 14))


def plot_counts(robot: Transpressor, family: str, path, resolution: int = 400) -> None:
    """Count of IKS against ``p_Ez`` (``zaxis``) or over ``(rho_E, p_Ez)`` (``vertical``), as a PNG."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import BoundaryNorm, ListedColormap

    reach = robot.a2 + robot.d4 + robot.a5
    fig, ax = plt.subplots(figsize=(7, 4.2), dpi=120)
    if family == "zaxis":
        z = np.linspace(robot.d1 - reach, robot.d1 + reach, 20 * resolution)
        c = np.array([zaxis_count(robot, v) for v in z])
        ax.step(z, c, where="mid", color="#08306b")
        for b in zaxis_borders(robot):
            ax.axvline(b, color="#bbbbbb", lw=0.6, zorder=0)
        paper = np.sqrt(max(robot.a2**2 - robot.d4**2, 0.0))
        ax.axvline(robot.d1 + paper, color="#d62728", ls="--", lw=1, label=f"p_Ez = sqrt(a2^2 - d4^2) = {paper:.3f}")
        ax.set_xlabel("p_Ez")
        ax.set_ylabel("number of IKS")
        ax.set_yticks([0, 4, 8, 12, 16])
        ax.legend(loc="upper right", fontsize=8)
        ax.set_title(f"poses on the z1 axis, the paper's pose (Eq. 1); a2={robot.a2:g}, d4={robot.d4:g}, a5={robot.a5:g}")
    elif family == "vertical":
        rho = np.linspace(1e-3, reach, resolution)
        z = np.linspace(robot.d1 - reach, robot.d1 + reach, 2 * resolution)
        C = np.array([[vertical_count(robot, r, v) for r in rho] for v in z])
        cmap = ListedColormap(list(COUNT_COLOURS.values()))
        norm = BoundaryNorm([-2, 2, 6, 10, 14, 18], cmap.N)
        im = ax.imshow(C, origin="lower", extent=[rho[0], rho[-1], z[0], z[-1]], cmap=cmap, norm=norm, aspect="auto")
        cb = fig.colorbar(im, ticks=[0, 4, 8, 12, 16])
        cb.set_label("number of IKS")
        ax.plot([0], [robot.d1], "k^", ms=8, label="base (shoulder)")
        ax.legend(loc="upper right", fontsize=8)
        ax.set_xlabel("rho_E (distance of p_E from the z1 axis)")
        ax.set_ylabel("p_Ez")
        ax.set_title(f"vertical z_E; a2={robot.a2:g}, d4={robot.d4:g}, a5={robot.a5:g}")
    else:
        raise ValueError(f"family must be 'zaxis' or 'vertical', got {family!r}")
    fig.tight_layout()
    from .outputs import savefig

    try:
        savefig(fig, path)
    finally:
        plt.close(fig)
