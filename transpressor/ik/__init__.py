"""Inverse kinematics: all solutions of a pose.

Methods: ``"auto"`` (default: the closed form of :mod:`.analytic` for poses of the paper's
two special families, the exact solver otherwise), ``"exact"`` (roots of the tangency
polynomial, :mod:`.exact`), ``"analytic"`` (family poses only), ``"sampling"`` (the
paper's baseline, :mod:`.sampling`). Batches (:mod:`.batch`) are solved in chunks into a
compact :class:`IKBatch`; :func:`ik_iter` streams very large inputs chunk by chunk.
"""

from __future__ import annotations

from .batch import CHUNK, METHODS, ik_batch, ik_iter, solve_arrays
from .continua import continuum_band, zaxis_continuum_heights
from .result import IKBatch, IKResult

__all__ = [
    "IKResult", "IKBatch", "ik_batch", "ik_iter", "solve_arrays", "METHODS", "CHUNK",
    "continuum_band", "zaxis_continuum_heights",
]
