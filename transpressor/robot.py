"""The simplified KUKA Transpressor (paper Fig. 1c) as an immutable parameter object."""

from __future__ import annotations

import math
import numbers
from collections.abc import Iterator
from dataclasses import dataclass, field

import numpy as np

from . import cell, determinant, dh
from .ik import CHUNK, IKBatch, IKResult, ik_batch, ik_iter
from .ik.batch import solve_one
from .pinocchio_model import PinocchioModels, frame_jacobians, transpressor_models
from .limits import DEFAULT_LIMITS, apply_limits, as_limits
from .envelope import check_design
from .urdf import generate_urdf
from .validation import pose, pose_batch, pose_fast, real_array

# Any length unit works (the solver runs on the arm in its own unit, transpressor.ik.batch.
# length_unit); only the ratios of the lengths are bounded, by the measured envelope.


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
    tool : 4x4 array, optional
        ``T_flange_tcp``, the TCP in the flange frame ``T_E``. Default: the TCP is the flange.
    base : 4x4 array, optional
        ``T_world_base``, the DH base frame ``T_1`` in the world. Default: the world is ``T_1``.
    limits : (6, 2) array, optional
        Joint limits ``[lower, upper]`` used by ``ik(..., limits=...)`` by default; ``None``
        means the generated URDF's ``+-2 pi``.
    joint_offset, joint_sign : (6,) arrays, optional
        A URDF's own joint convention: DH ``theta = joint_sign * q + joint_offset``
        (set by :meth:`from_urdf`; default the identity).
    source : optional
        The URDF file the robot came from (:class:`transpressor.urdf_import.UrdfSource`);
        :meth:`model` and :meth:`urdf` then use the user's file and meshes.

    Any length unit works (millimetres, metres, ...): every solve runs on the arm measured in
    the solver's own unit (:func:`transpressor.ik.batch.length_unit`), and residuals are
    reported in that unit. The *ratios* of the lengths must lie in the solver's measured
    envelope (:data:`transpressor.envelope.ENVELOPE`, ``docs/envelope.md``); a design outside
    it raises ``ValueError`` stating the envelope.

    Joint vectors are the robot's joint values in radians (DH angles unless a joint map is
    set), ``(6,)`` or ``(N, 6)``, in and out of every method (``ik``, ``track``, ``plan``,
    :func:`transpressor.paths.find_path`, ``cusp``); DH angles appear only where named so
    (:meth:`to_dh`, ``q_dh`` fields); poses are 4x4 homogeneous matrices of the TCP in the world
    (``base @ T_E @ tool``, which is ``T_E = T_7`` in ``T_1`` without a tool and base; see
    :mod:`transpressor.cell`). Every method validates its input with
    :mod:`transpressor.validation` (``ValueError`` naming the argument and its shape; integer
    arrays converted, bool/complex/masked refused; float32 poses tested at float32 precision).
    """

    a2: float = 3.0
    d4: float = 2.0
    a5: float = 0.5
    d1: float = 0.0
    tool: np.ndarray | None = field(default=None, repr=False)
    base: np.ndarray | None = field(default=None, repr=False)
    limits: np.ndarray | None = field(default=None, repr=False)
    joint_offset: np.ndarray | None = field(default=None, repr=False)
    joint_sign: np.ndarray | None = field(default=None, repr=False)
    source: object | None = field(default=None, repr=False)
    table: np.ndarray = field(init=False, repr=False, compare=False)
    # ik() without a cell or limits goes straight to the solver: decided once, not per call
    _plain_ik: bool = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        for name, positive in (("a2", True), ("d4", True), ("a5", True), ("d1", False)):
            object.__setattr__(self, name, _check_length(name, getattr(self, name), positive))
        check_design(self.a2, self.d4, self.a5, self.d1)
        table = dh.dh_table(self.a2, self.d4, self.a5, self.d1)
        table.flags.writeable = False
        object.__setattr__(self, "table", table)
        size = self.a2 + self.d4 + self.a5 + abs(self.d1)
        object.__setattr__(self, "tool", cell.as_transform(self.tool, "tool", size))
        object.__setattr__(self, "base", cell.as_transform(self.base, "base", size))
        object.__setattr__(self, "limits", None if self.limits is None else as_limits(self.limits))
        for name, v in zip(("joint_offset", "joint_sign"), cell.as_joint_map(self.joint_offset, self.joint_sign)):
            object.__setattr__(self, name, v)
        object.__setattr__(self, "_plain_ik", not cell.is_cell(self) and self.limits is None)

    def __hash__(self) -> int:
        return hash(self.params) if not self.has_cell else hash(cell.hash_key(self))

    def __eq__(self, other) -> bool:
        # Value equality over the arrays too (the dataclass default would compare arrays elementwise).
        return isinstance(other, Transpressor) and cell.hash_key(self) == cell.hash_key(other)

    @property
    def has_cell(self) -> bool:
        """Whether a tool, base, limits, joint map or source file is set (else: the bare DH arm)."""
        return cell.is_cell(self) or self.limits is not None or self.source is not None

    @property
    def joint_limits(self) -> np.ndarray:
        """``(6, 2)`` joint limits: :attr:`limits`, or the generated URDF's ``+-2 pi``."""
        return DEFAULT_LIMITS if self.limits is None else self.limits

    @classmethod
    def from_urdf(cls, urdf, base_link: str | None = None, tip_link: str | None = None, **kw) -> "Transpressor":
        """A Transpressor from any URDF of this family; see :func:`transpressor.urdf_import.from_urdf`."""
        from .urdf_import import from_urdf

        return from_urdf(urdf, base_link=base_link, tip_link=tip_link, **kw)

    def to_dh(self, q) -> np.ndarray:
        """DH angles ``theta = joint_sign * q + joint_offset`` of joint values ``q``."""
        return cell.to_dh(self, q)

    def from_dh(self, theta) -> np.ndarray:
        """Joint values of DH angles, wrapped to ``(-pi, pi]``."""
        return cell.from_dh(self, theta)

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
        """End-effector pose ``T_E``: ``(4, 4)`` for ``q`` of shape ``(6,)``, ``(N, 4, 4)`` for ``(N, 6)``
        (the TCP in the world, ``base @ T_E @ tool``, when a cell is set)."""
        if cell.is_cell(self):
            return cell.fk(self, q)
        return dh.fk(q, self.table)

    def frames(self, q) -> np.ndarray:
        """Frames ``T_1..T_7``: ``(7, 4, 4)`` or ``(N, 7, 4, 4)`` (in the world with a base; ``T_7`` is the flange)."""
        if cell.is_cell(self):
            return cell.frames(self, q)
        return dh.frames(q, self.table)

    def jacobian(self, q) -> np.ndarray:
        """Geometric Jacobian of ``tool0`` from Pinocchio, ``(6, 6)`` or ``(N, 6, 6)``.

        Reference frame ``LOCAL_WORLD_ALIGNED``: rows ``(v, omega)`` are the linear
        velocity of the tool origin and the angular velocity, in world axes.
        """
        return frame_jacobians(self.model(), q)

    def det_jacobian(self, q) -> np.ndarray:
        """Closed-form ``det J`` (paper Eq. (determinant)), vectorised over ``(N, 6)``
        (times ``prod(joint_sign)`` with a joint map; tool and base do not change it)."""
        if cell.is_cell(self):
            return cell.det_sign(self) * determinant.det_jacobian(self.a2, self.d4, self.a5, self.to_dh(q))
        return determinant.det_jacobian(self.a2, self.d4, self.a5, q)

    def det_factors(self, q) -> tuple[np.ndarray, np.ndarray]:
        """The two factors ``(c3, B)`` with ``det J = -a2 * c3 * B``; aspects are classified by their signs.

        With a joint map they are the factors at the DH angles (``det J`` gains ``prod(joint_sign)``)."""
        q = self.to_dh(q) if cell.is_cell(self) else q
        return determinant.det_factor_c3(q), determinant.det_factor_bracket(self.a2, self.d4, self.a5, q)

    # ----------------------------------------------------------------- inverse kinematics
    def ik(self, T, method: str = "auto", n: int = 50, limits=None, lifts: bool = False, seed=None) -> "IKResult":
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

        With a tool or base, ``T`` is the TCP pose in the world and the solver runs on the
        reduced flange pose (:mod:`transpressor.cell`). ``limits`` (``(6, 2)``; default
        :attr:`limits` when set) keeps the solutions inside the limits; ``lifts=True`` returns
        every ``2 pi`` lift inside them (default limits ``+-2 pi``), and ``seed`` marks the row
        nearest to it: a :class:`~transpressor.limits.LimitedIKResult`.
        """
        plain = self._plain_ik and limits is None and not lifts and seed is None
        # The common input (float64 C-contiguous (4, 4), a valid pose) validated in one
        # compiled call; anything else, or a pose it refuses, takes the full checks below.
        Ts = pose_fast(T) if plain else None
        if Ts is None:
            shape = real_array(T, "T").shape
            if shape != (4, 4):
                raise ValueError(f"T must have shape (4, 4), got {shape}; use ik_batch for (N, 4, 4)")
            if not plain:
                return self.ik_batch(pose(T, "T")[None], method, n, limits, lifts, seed)[0]
            Ts = pose_batch(T, "T")[0]
        # The batch solve with N = 1 on the pose validated once (the table is the robot's own).
        return solve_one(self.table, Ts, method, n)

    def ik_batch(
        self, Ts, method: str = "auto", n: int = 50, limits=None, lifts: bool = False, seed=None, threads=None
    ) -> "IKBatch | list[IKResult]":
        """All IK solutions of each pose in ``Ts`` (``(N, 4, 4)``), computed in one batch call
        (validation, precision and options as in :meth:`ik`).

        Returns an :class:`~transpressor.ik.IKBatch`: a sequence of one
        :class:`~transpressor.ik.IKResult` per pose (built on access) over compact arrays
        (``.q``, ``.residuals``, ``.offsets``, ``.count``, ``.infinite``, ``.near_continuum``,
        ``.near_singular``, ``.multiplicity``, ``.partner``, ``.complete``, ``.pose_index``), about
        62 bytes per solution plus 107 per pose; a list of results for a cell (tool,
        base or joint map) or with limits. For inputs too large to hold all results at once,
        stream them with :meth:`ik_iter`. ``threads`` (default ``None``: all cores) spreads
        the poses over numba's threads; the results are the same bits for any count.
        """
        if real_array(Ts, "Ts").shape == (4, 4):
            raise ValueError("Ts must have shape (N, 4, 4), got (4, 4); use ik for one pose")
        if cell.is_cell(self):
            res = cell.ik_batch(self, pose_batch(Ts, "Ts", allow_single=False)[0], method, n, threads)
        else:
            res = ik_batch(self.table, Ts, method, n, name="Ts", threads=threads)
        if limits is None and self.limits is None and not lifts and seed is None:
            return res
        lim = self.joint_limits if limits is None else limits
        return [apply_limits(r, lim, lifts, seed) for r in res]

    def ik_iter(self, Ts, method: str = "auto", n: int = 50, chunk: int = CHUNK, threads=None) -> "Iterator[IKBatch]":
        """Stream the IK solutions of many poses: one :class:`~transpressor.ik.IKBatch` per chunk.

        ``Ts`` is an ``(N, 4, 4)`` array (a ``np.memmap`` works), yielded ``chunk`` poses at
        a time, or an iterable of ``(m, 4, 4)`` pose arrays, one batch per item; only the
        current chunk is in memory. Bad arguments raise ``ValueError`` at once, a bad pose
        when its chunk is reached (see :func:`transpressor.ik.ik_iter`). A cell or a robot with
        limits streams :meth:`ik_batch`'s results chunk by chunk the same way. ``threads`` as
        in :meth:`ik_batch`.
        """
        if cell.is_cell(self) or self.limits is not None:
            solve = lambda part, name: self.ik_batch(part, method, n, threads=threads)  # noqa: E731
            return ik_iter(self.table, Ts, method, n, chunk, solve=solve, threads=threads)
        return ik_iter(self.table, Ts, method, n, chunk, threads=threads)

    # ----------------------------------------------------------------- models
    def urdf(self) -> str:
        """URDF text of this design (revolute joints, ``tool0`` at ``T_E``, primitive geometry; with a
        base the root link ``world``, with a tool a fixed link ``tcp``), or the user's file (:attr:`source`)."""
        if cell.uses_source(self):
            return self.source.xml
        if self.has_cell:
            return cell.cell_urdf(self.params, self.base, self.tool, self.joint_offset, self.joint_sign, self.limits)
        return generate_urdf(self.a2, self.d4, self.a5, self.d1)

    def model(self) -> PinocchioModels:
        """Cached Pinocchio ``Model`` with visual and collision ``GeometryModel``s (frame of the TCP)."""
        if self.has_cell:
            return cell.models(self)
        return transpressor_models(*self.params)

    def record(self) -> dict:
        """JSON-ready design: ``{"a2", "d4", "a5", "d1", "tool", "base", "joint_sign",
        "joint_offset"}`` (4x4 lists, 6-lists or ``None``); the ``robot`` entry of every
        ``--json`` output. Every ``"q"`` there is in joint values, DH ``theta = joint_sign * q +
        joint_offset`` (``None``: the identity)."""
        return {
            "a2": self.a2, "d4": self.d4, "a5": self.a5, "d1": self.d1,
            "tool": None if self.tool is None else np.asarray(self.tool, dtype=float).tolist(),
            "base": None if self.base is None else np.asarray(self.base, dtype=float).tolist(),
            "joint_sign": None if self.joint_sign is None else [float(v) for v in self.joint_sign],
            "joint_offset": None if self.joint_offset is None else [float(v) for v in self.joint_offset],
        }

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
