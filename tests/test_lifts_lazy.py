"""Closed-form 2 pi lifts (transpressor.limits): nothing enumerated, any limits, exact lift values."""

import itertools
import math
import tracemalloc
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest
from flint import arb, ctx

from transpressor import Transpressor
from transpressor import limits as L
from transpressor.poses import pose_from_xyz_rpy

PI = math.pi
LIFT_TOL = 1e-12  # the documented bound (transpressor.limits.LIFT_TOL)
URDF = Path(__file__).resolve().parents[1] / "urdf" / "transpressor.urdf"
POSE = pose_from_xyz_rpy([1.5, 0.0, 0.5], [0.1, 0.2, 0.3])  # 12 IKS


def _urdf_with_limits(bound: str) -> str:
    root = ET.fromstring(URDF.read_text())
    for lim in root.iter("limit"):
        lim.set("lower", f"-{bound}")
        lim.set("upper", bound)
    return ET.tostring(root, encoding="unicode")


def _arb_lift_error(x, k, v):
    """|v - (x + 2 pi k)| as an arb ball, at 1200 bits (independent of the fixed-point 2 pi)."""
    old = ctx.prec
    ctx.prec = 1200
    try:
        return abs(arb(v) - arb(x) - 2 * arb.pi() * k)
    finally:
        ctx.prec = old


def _brute(q, lim, turns=4):
    """Every lift with |k| <= turns, by enumeration: per row, the sorted list of lift vectors inside."""
    out = []
    for x in q:
        per = [[x[j] + 2 * PI * k for k in range(-turns, turns + 1) if lim[j, 0] <= x[j] + 2 * PI * k <= lim[j, 1]] for j in range(6)]
        out.append(sorted(itertools.product(*per)))
    return out


@pytest.mark.parametrize("bound", ["100", "1e16"])
def test_urdf_with_huge_limits_solves_with_bounded_memory(bound):
    """The reproduction: +-100 rad ran out of memory (8 GiB), +-1e16 asked for 22.6 PiB."""
    r = Transpressor.from_urdf(_urdf_with_limits(bound))
    assert r.limits[0].tolist() == [-float(bound), float(bound)]
    plain = Transpressor().ik(POSE)
    r.ik(POSE)  # compile / warm outside the measurement
    tracemalloc.start()
    res = r.ik(POSE)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    assert peak < 5_000_000, peak  # the old enumeration: 32^6 lifts per IKS at +-100 rad
    # every wrapped solution lies inside the limits, so its nearest lift is itself
    assert res.count == plain.count == 12
    np.testing.assert_array_equal(res.q, plain.q)
    counts = L.lift_counts(plain.q, r.limits)
    # independent count: floor((hi - q) / 2 pi) - ceil((lo - q) / 2 pi) + 1 with arb at 200 bits
    ctx.prec = 200
    try:
        for x, row in zip(plain.q, counts):
            for j in range(6):
                lo, hi = float(r.limits[j, 0]), float(r.limits[j, 1])
                two_pi = 2 * arb.pi()
                top = int(((arb(hi) - arb(float(x[j]))) / two_pi).floor().unique_fmpz())
                bottom = -int((-(arb(lo) - arb(float(x[j]))) / two_pi).floor().unique_fmpz())  # ceil
                n = top - bottom + 1
                assert row[j] == n
    finally:
        ctx.prec = 53
    with pytest.raises(ValueError, match=r"max_lifts = .*narrow the limits, or take the nearest lift"):
        r.ik(POSE, lifts=True)


def test_a_seed_far_out_picks_the_nearest_lift_in_closed_form():
    r = Transpressor()
    lim = np.array([[-100.0, 100.0]] * 6)
    plain = r.ik(POSE)
    seed = np.array([95.0, -97.0, 40.0, -3.0, 99.9, -99.9])
    res = r.ik(POSE, limits=lim, seed=seed)
    assert res.count == plain.count
    for v, x in zip(res.q, plain.q[res.solution]):
        for j in range(6):  # brute force over every lift of the joint inside +-100
            cand = [x[j] + 2 * PI * k for k in range(-20, 21) if -100 <= x[j] + 2 * PI * k <= 100]
            best = min(cand, key=lambda c: abs(c - seed[j]))
            assert abs(v[j] - best) <= 1e-12
            k = round((v[j] - x[j]) / (2 * PI))
            assert _arb_lift_error(float(x[j]), k, float(v[j])) <= LIFT_TOL
    assert np.all((res.q >= -100) & (res.q <= 100))


@pytest.mark.parametrize("seed_case", [None, "seed"])
def test_answers_equal_a_brute_force_enumeration_on_small_limits(seed_case):
    rng = np.random.default_rng(11)
    r = Transpressor()
    res0 = r.ik(POSE)
    for _ in range(25):
        lo = rng.uniform(-3 * PI, PI, 6)
        lim = np.stack([lo, lo + rng.uniform(0.5, 3.5 * PI, 6)], axis=1)
        seed = rng.uniform(-4 * PI, 4 * PI, 6) if seed_case else None
        brute = _brute(res0.q, lim)
        # every lift
        all_ = L.apply_limits(res0, lim, lifts_=True, seed=seed)
        got = [sorted(map(tuple, all_.q[all_.solution == i])) for i in range(res0.count)]
        for g, b in zip(got, brute):
            assert len(g) == len(b)
            if b:
                np.testing.assert_allclose(np.array(g), np.array(b), atol=1e-12, rtol=0)
        # the nearest lift per IKS
        one = L.apply_limits(res0, lim, lifts_=False, seed=seed)
        has = [i for i, b in enumerate(brute) if b]
        assert one.solution.tolist() == has
        for v, i in zip(one.q, one.solution):
            ref = seed if seed is not None else res0.q[i]
            b = np.array(brute[i])
            d = np.linalg.norm(b - ref, axis=1)
            np.testing.assert_allclose(v, b[np.argmin(d)], atol=1e-12, rtol=0)
        if seed is not None and len(one.q):
            assert one.nearest == int(np.argmin(np.linalg.norm(one.q - seed, axis=1)))


def test_lift_values_are_the_nearest_floats_to_the_real_lifts():
    rng = np.random.default_rng(12)
    for _ in range(300):
        x = float(rng.uniform(-PI, PI)) * (10.0 ** rng.integers(0, 3))
        k = int(rng.integers(-2600, 2600))
        v, err = L.lift_value(x, k)
        e = _arb_lift_error(x, k, v)
        assert e <= err
        if abs(v) < 2.0**14:
            assert err <= LIFT_TOL
        # nearest float: its neighbours are farther (up to the arb ball's radius)
        for w in (math.nextafter(v, math.inf), math.nextafter(v, -math.inf)):
            assert _arb_lift_error(x, k, w) + arb(2.0**-300) >= e
    assert L.lift_value(0.3, 0) == (0.3, 0.0)


def test_lifts_that_float64_cannot_hold_are_refused_with_the_reason():
    r = Transpressor()
    lim = np.array([[-PI, PI]] * 6)
    lim[0] = [1e15, 1e15 + 10]  # lifts there exist, but floats are 0.125 apart
    with pytest.raises(ValueError, match=r"limits\[0\]: the 2 pi lift .* not representable in float64 within 1e-12 rad"):
        r.ik(POSE, limits=lim)
    with pytest.raises(ValueError, match=r"seed\[0\]: .* not representable"):
        r.ik(POSE, limits=[[-1e16, 1e16]] * 6, seed=[1e12, 0, 0, 0, 0, 0])


def test_lifts_materialise_at_most_max_lifts():
    q = np.zeros((1, 6))
    lim = np.array([[-40.0, 40.0]] * 6)  # 13 lifts per joint: 13^6 = 4.8e6 > 2^20
    with pytest.raises(ValueError, match=r"limits: 4\.83e\+06 2 pi lifts .* max_lifts = 1048576"):
        L.lifts(q, lim)
    assert L.MAX_LIFTS == 2**20 and L.LIFT_TOL == LIFT_TOL
    Q, row = L.lifts(q, lim, max_lifts=13**6)
    assert len(Q) == 13**6 and np.all(row == 0)
    Q, row = L.nearest_lifts(q, lim, ref=np.full(6, 39.0))
    np.testing.assert_allclose(Q, np.full((1, 6), 12 * PI), atol=1e-12)
