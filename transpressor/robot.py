"""The simplified KUKA Transpressor (paper Fig. 1c) as an immutable parameter object."""

from __future__ import annotations

import math
import numbers
from collections.abc import Iterator
from dataclasses import dataclass, field

import numpy as np

from . import determinant, dh
from .ik import CHUNK, IKBatch, IKResult, ik_batch, ik_iter
from .pinocchio_model import PinocchioModels, frame_jacobians, transpressor_models
from .urdf import generate_urdf
from .validation import pose, pose_batch, real_array

# The solvers' tolerances are absolute (pose residual <= 1e-12, RESIDUAL_TOL), made for arms
# of size O(1). Measured on 300 random poses with all lengths scaled by s: complete for
# s in [1e-4, 300] (reach 5.5e-4 .. 1650), 87% complete at s = 1000, lost solutions or
# spurious ones beyond. Designs outside the bounds are refused instead of answered wrongly;
# they also keep every power of a length the solver forms (up to the 10th) finite.
MIN_REACH = 1e-3
MAX_REACH = 1e3


def _check_length(name: str, value, positive: bool) -> float:
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ValueError(f"{name} must be a real number, got {type(value).__name__}")
    v = float(value)
    if not math.isfinite(v):
        raise ValueError(f"{name} must be finite, got {v}")
    if positive and v <= 0:
        raise ValueError(f"{name} must be > 0, got {v}")
    return v


@dataclass(frozen=True)
class Transpressor:
    """Cuspidal 6R arm with DH table ``d=(d1,0,0,d4,0,0)``, ``a=(0,a2,0,0,a5,0)``,
    ``alpha=(pi/2, 0, -pi/2, pi/2, -pi/2, 0)`` (paper Fig. 1c).

    Parameters
    ----------
    a2, d4, a5 : float
        Upper arm, forearm and wrist offset lengths, all ``> 0``.
        Defaults are the paper's example ``a2=3, d4=2, a5=1/2``.
    d1 : float
        Base height (the paper uses ``d1 = 0`` for computations).

    The lengths must satisfy ``MIN_REACH <= a2 + d4 + a5 + |d1| <= MAX_REACH`` (``1e-3`` to
    ``1e3``): the solvers' tolerances are absolute, so pick the length unit that makes the arm
    of size O(1) (metres for an industrial arm).

    Joint vectors are DH angles in radians, ``(6,)`` or ``(N, 6)``; poses are 4x4 homogeneous
    matrices of ``T_E = T_7`` in the base frame ``T_1``. Every method validates its input with
    :mod:`transpressor.validation` (``ValueError`` naming the argument and its shape; integer
    arrays converted, bool/complex/masked refused; float32 poses tested at float32 precision).
    """

    a2: float = 3.0
    d4: float = 2.0
    a5: float = 0.5
    d1: float = 0.0
    table: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        for name, positive in (("a2", True), ("d4", True), ("a5", True), ("d1", False)):
            object.__setattr__(self, name, _check_length(name, getattr(self, name), positive))
        size = {"a2": self.a2, "d4": self.d4, "a5": self.a5, "d1": abs(self.d1)}
        total = sum(size.values())
        if not MIN_REACH <= total <= MAX_REACH:
            big = max(size, key=size.get)
            which = f"{big} = {getattr(self, big):g} is too large" if total > MAX_REACH else "the lengths are too small"
            raise ValueError(
                f"{which}: a2 + d4 + a5 + |d1| = {total:g} must lie in [{MIN_REACH:g}, {MAX_REACH:g}] "
                "(the solver's tolerances are absolute: pick a length unit that makes the arm of size O(1))"
            )
        table = dh.dh_table(self.a2, self.d4, self.a5, self.d1)
        table.flags.writeable = False
        object.__setattr__(self, "table", table)

    def __hash__(self) -> int:
        return hash(self.params)

    @property
    def params(self) -> tuple[float, float, float, float]:
        """``(a2, d4, a5, d1)``."""
        return (self.a2, self.d4, self.a5, self.d1)

    @property
    def reach(self) -> float:
        """Largest distance of ``p_E`` from the shoulder ``(0, 0, d1)``: ``a2 + d4 + a5``."""
        return self.a2 + self.d4 + self.a5

    # ----------------------------------------------------------------- kinematics
    def fk(self, q) -> np.ndarray:
        """End-effector pose ``T_E``: ``(4, 4)`` for ``q`` of shape ``(6,)``, ``(N, 4, 4)`` for ``(N, 6)``."""
        return dh.fk(q, self.table)

    def frames(self, q) -> np.ndarray:
        """Frames ``T_1..T_7``: ``(7, 4, 4)`` or ``(N, 7, 4, 4)``."""
        return dh.frames(q, self.table)

    def jacobian(self, q) -> np.ndarray:
        """Geometric Jacobian of ``tool0`` from Pinocchio, ``(6, 6)`` or ``(N, 6, 6)``.

        Reference frame ``LOCAL_WORLD_ALIGNED``: rows ``(v, omega)`` are the linear
        velocity of the tool origin and the angular velocity, in world axes.
        """
        return frame_jacobians(self.model(), q)

    def det_jacobian(self, q) -> np.ndarray:
        """Closed-form ``det J`` (paper Eq. (determinant)), vectorised over ``(N, 6)``."""
        return determinant.det_jacobian(self.a2, self.d4, self.a5, q)

    def det_factors(self, q) -> tuple[np.ndarray, np.ndarray]:
        """The two factors ``(c3, B)`` with ``det J = -a2 * c3 * B``; aspects are classified by their signs."""
        return determinant.det_factor_c3(q), determinant.det_factor_bracket(self.a2, self.d4, self.a5, q)

    # ----------------------------------------------------------------- inverse kinematics
    def ik(self, T, method: str = "auto", n: int = 50) -> "IKResult":
        """All IK solutions of one pose ``T`` (4x4); see :class:`~transpressor.ik.IKResult`.

        ``method="exact"`` finds every solution from the real roots of the circle-tangency
        polynomial; ``"analytic"`` uses the closed forms of the paper's two pose families
        (and raises ``ValueError`` for other poses); ``"auto"`` (default) picks the closed
        form when the pose is in a family and ``"exact"`` otherwise; ``"sampling"`` is the
        paper's baseline with ``n`` circle samples. Unreachable poses give 0 solutions;
        bad input raises ``ValueError``.

        The solutions meet the residual bound against ``T`` with its rotation projected onto
        SO(3) in float64 (``IKResult.pose``). A float32 ``T`` is accepted at float32
        precision, so the FK of the solutions matches the float32 numbers only to about
        ``1e-6``, as closely as those numbers describe a pose at all.
        """
        if real_array(T, "T").shape != (4, 4):
            raise ValueError(f"T must have shape (4, 4), got {real_array(T, 'T').shape}; use ik_batch for (N, 4, 4)")
        return ik_batch(self.table, pose(T, "T")[None], method, n)[0]

    def ik_batch(self, Ts, method: str = "auto", n: int = 50) -> "IKBatch":
        """All IK solutions of each pose in ``Ts`` (``(N, 4, 4)``), computed in one batch call
        (validation and precision as in :meth:`ik`).

        Returns an :class:`~transpressor.ik.IKBatch`: a sequence of one
        :class:`~transpressor.ik.IKResult` per pose (built on access) over compact arrays
        (``.q``, ``.residuals``, ``.offsets``, ``.count``, ``.infinite``, ``.pose_index``),
        about 60 bytes per solution plus 105 per pose. For inputs too large to hold all
        results at once, stream them with :meth:`ik_iter`.
        """
        if real_array(Ts, "Ts").shape == (4, 4):
            raise ValueError("Ts must have shape (N, 4, 4), got (4, 4); use ik for one pose")
        return ik_batch(self.table, Ts, method, n, name="Ts")

    def ik_iter(self, Ts, method: str = "auto", n: int = 50, chunk: int = CHUNK) -> "Iterator[IKBatch]":
        """Stream the IK solutions of many poses: one :class:`~transpressor.ik.IKBatch` per chunk.

        ``Ts`` is an ``(N, 4, 4)`` array (a ``np.memmap`` works), yielded ``chunk`` poses at
        a time, or an iterable of ``(m, 4, 4)`` pose arrays, one batch per item; only the
        current chunk is in memory. Bad arguments raise ``ValueError`` at once, a bad pose
        when its chunk is reached (see :func:`transpressor.ik.ik_iter`).
        """
        return ik_iter(self.table, Ts, method, n, chunk)

    # ----------------------------------------------------------------- models
    def urdf(self) -> str:
        """URDF text of this design (revolute joints, ``tool0`` at ``T_E``, primitive geometry)."""
        return generate_urdf(self.a2, self.d4, self.a5, self.d1)

    def model(self) -> PinocchioModels:
        """Cached Pinocchio ``Model`` with visual and collision ``GeometryModel``s."""
        return transpressor_models(*self.params)

    def describe(self) -> str:
        """The DH table as text."""
        rows = ["  i |      d_i |      a_i |  alpha_i", " ---+----------+----------+---------"]
        for i, (d, a, al) in enumerate(self.table[:, :3], start=1):
            rows.append(f"  {i} | {d:8.4f} | {a:8.4f} | {al:+8.4f}")
        return "\n".join(rows)

    # ----------------------------------------------------------------- motion along tool paths
    def track(self, path, **options):
        """Every IKS branch along a tool path; see :func:`transpressor.motion.track`."""
        from .motion import track

        return track(self, path, **options)

    def plan(self, path, start="any", **options):
        """A joint trajectory along a tool path, with certified changes of solution where a
        branch ends; see :func:`transpressor.motion.plan`."""
        from .motion import plan

        return plan(self, path, start=start, **options)
