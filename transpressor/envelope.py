"""The design envelope of the exact IK solver: which link-length ratios it is complete on.

The solver runs on the arm measured in its own length unit (:func:`transpressor.ik.batch.length_unit`),
so the absolute size of the arm does not matter, only the ratios ``a2 : d4 : a5 : |d1|``. Its
completeness was measured over a log grid of those ratios (``benchmarks/envelope.py``, results in
``docs/envelope.json``, explained in ``docs/envelope.md``); designs outside the measured
envelope are refused (:func:`check_design`) rather than answered incompletely.
"""

from __future__ import annotations

import math

# Closed ranges of the ratios the solver is complete on, from the sweep of benchmarks/envelope.py
# (docs/envelope.json; docs/envelope.md gives the reasons) and the edge tests (tests/test_envelope.py).
# Each bound keeps a factor 1.3 at least from the first design with a miss, two decades where the
# first misses were sporadic (1 pose in 200):
# - a5 / (a2 + d4) <= 1.5 and a5 / d4 <= 30: a wrist offset long against the arm leaves only a short
#   arc of the circle S within reach, where the tangency polynomial is small against its values
#   elsewhere; its coefficients (from samples, with rounding relative to the largest) then lose
#   the roots there (first misses at a5 / (a2 + d4) = 5 in the sweep, and at a5 / d4 = 100 with
#   a2 >> d4; with 2000 poses per design, 1 pose at a5 / (a2 + d4) = 2 (3, 2, 10) and 2 in 400 at
#   2.8 (3, 2, 14), each within 3e-3 of the elbow singularity c3 = 0, none at 1.4 (3, 2, 7));
# - a5 / (a2 + d4) >= 1e-6: a wrist offset vanishing against the arm is lost in the rounding of
#   p5 = p_E + a5 r(phi) (first misses at 1e-8 with a2 >> d4);
# - 1e-4 <= a2 / d4 <= 1e3: one arm link vanishing against the other (first misses at 1e-6 and
#   at 3e4);
# - |d1| / (a2 + d4 + a5) <= 100: the base height is a pure translation, but a huge one costs the
#   poses' translations their relative precision (complete up to 1e3 in the sweep).
ENVELOPE = {
    "a2/d4": (1e-4, 1e3),
    "a5/(a2+d4)": (1e-6, 1.5),
    "a5/d4": (0.0, 30.0),
    "|d1|/(a2+d4+a5)": (0.0, 100.0),
}
# Lengths beyond these would overflow or underflow the solver's own unit changes and products
# (every length is first divided by a power of 16 near the arm's size): a guard, not a unit choice.
MIN_SIZE = 1e-100
MAX_SIZE = 1e100
DOC = "docs/envelope.md"


def _ratios(a2: float, d4: float, a5: float, d1: float) -> dict[str, float]:
    return {
        "a2/d4": a2 / d4,
        "a5/(a2+d4)": a5 / (a2 + d4),
        "a5/d4": a5 / d4,
        "|d1|/(a2+d4+a5)": abs(d1) / (a2 + d4 + a5),
    }


def _fmt(x: float) -> str:
    """``1e-4``, ``1e3`` for the bounds' powers of ten, 3 digits otherwise."""
    if x > 0 and math.isfinite(x):
        e = round(math.log10(x))
        if abs(e) >= 3 and x == float(f"1e{e}"):
            return f"1e{e}"
    return f"{x:.3g}"


def envelope_violation(a2: float, d4: float, a5: float, d1: float = 0.0) -> str | None:
    """The one-line reason why design ``(a2, d4, a5, d1)`` is outside the envelope, or ``None``.

    Lengths must be positive (``d1`` any sign) and finite; any length unit works.
    """
    size = a2 + d4 + a5 + abs(d1)
    if not (MIN_SIZE <= size <= MAX_SIZE):
        return (f"a2 + d4 + a5 + |d1| = {size:g} is outside [{MIN_SIZE:g}, {MAX_SIZE:g}] "
                "(any length unit works; this only guards against overflow)")
    for name, value in _ratios(a2, d4, a5, d1).items():
        lo, hi = ENVELOPE[name]
        if not (lo <= value <= hi) or math.isnan(value):
            bounds = f"{name} <= {_fmt(hi)}" if lo == 0.0 else f"{_fmt(lo)} <= {name} <= {_fmt(hi)}"
            return f"{name} = {value:.3g} is outside the solver's envelope {bounds} ({DOC})"
    return None


def check_design(a2: float, d4: float, a5: float, d1: float = 0.0) -> None:
    """Raise ``ValueError`` (one line, stating the envelope) for a design outside it."""
    why = envelope_violation(a2, d4, a5, d1)
    if why is not None:
        raise ValueError(why)  # starts with the ratio at fault (the CLI names its options from it)
