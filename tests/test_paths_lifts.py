"""find_path at huge joint lifts: the end is an exact 2 pi lift of q_to, or the call is refused with the reason.

"Exact" is checked independently of the code under test: arb at 1200 bits gives the real
``end - q_to - 2 pi k``; the path's sign of det J is checked with arb balls on the returned waypoints.
"""

import math
import re

import numpy as np
import pytest
from flint import arb, ctx
from test_certify import arb_det, arb_sign
from test_fibration import HARD_A, HARD_B

from transpressor import Transpressor
from transpressor.paths import certify_path, find_path
from transpressor.poses import paper_pose
from transpressor.singularity import aspect_class

R = Transpressor()
TWO_PI = 2 * math.pi
LIFT_TOL = 1e-12  # the documented bound of find_path's end (transpressor.limits.LIFT_TOL)


def _pairs():
    """Same-class IKS pairs of the paper's pose, and the pair that needs the fibre construction."""
    q = np.asarray(R.ik(paper_pose()).q)
    cls = aspect_class(R, q)
    pairs = [(q[i], q[j]) for i in range(len(q)) for j in range(i + 1, len(q)) if (cls[i] == cls[j]).all()][:3]
    return pairs + [(np.array(HARD_A), np.array(HARD_B))]


def _arb_turns(x: float, e: float):
    """``(k, |e - x - 2 pi k|)`` with ``k`` the nearest integer, in arb at 1200 bits."""
    old = ctx.prec
    ctx.prec = 1200
    try:
        d = arb(e) - arb(x)
        two_pi = 2 * arb.pi()
        k = int((d / two_pi + arb(0.5)).floor().unique_fmpz())
        return k, abs(d - two_pi * k)
    finally:
        ctx.prec = old


def _assert_exact_end(q0, q1, p):
    assert p.status == "certified", p.reason
    W = p.waypoints
    np.testing.assert_array_equal(W[0], q0)  # starts at q_from bit for bit
    for j in range(6):
        k, err = _arb_turns(float(q1[j]), float(W[-1, j]))
        assert err <= LIFT_TOL, (j, k, err)  # a 2 pi lift within the stated bound
        if k == 0:
            assert W[-1, j] == q1[j]  # q_to itself, bit for bit
        assert p.end_turns[j] == k
    # the same pose: FK of the end equals FK of q_to
    reach = R.a2 + R.d4 + R.a5 + abs(R.d1)
    assert np.abs(R.fk(W[-1]) - R.fk(q1)).max() <= max(1e-12, 4 * reach * max(np.abs(W[-1]).max(), 1) * 2.0**-52)
    # the certificate is that of the returned waypoints, and arb agrees on the sign along them
    assert certify_path(R, W).certified
    s = None
    for a, b in zip(W[:-1], W[1:]):
        for lam in (0.0, 0.37, 1.0):
            v = arb_sign(arb_det(R, a, b, lam))
            s = s or v
            assert v == s != 0


@pytest.fixture(autouse=True)
def _prec():
    old = ctx.prec
    ctx.prec = 1200
    yield
    ctx.prec = old


@pytest.mark.parametrize("L", [1e9, 1e12, 1e15])
@pytest.mark.parametrize("case", ["from", "to", "both"])
def test_huge_lifts_end_exactly_or_are_refused_with_the_reason(L, case):
    """The reproduction: FK(end) - FK(q_to) was 2.5e-7, 1.8e-4 and 0.13 at 1e9, 1e12, 1e15."""
    k = round(L / TWO_PI)
    for a, b in _pairs():
        q0 = a + TWO_PI * k if case in ("from", "both") else a.copy()
        q1 = b + TWO_PI * k if case in ("to", "both") else b.copy()
        if case == "to":  # q_from small: the lift of q_to near it is representable, so never refused
            _assert_exact_end(q0, q1, find_path(R, q0, q1))
            continue
        try:
            p = find_path(R, q0, q1)
        except ValueError as e:
            assert re.search(r"q_to\[\d\]: its 2 pi lift nearest q_from\[\d\] = .* is not representable in float64 within 1e-12 rad", str(e)) or (
                case == "both" and re.search(r"q_from: so large that float64 holds few 2 pi lifts of q_to near it within 1e-12 rad "
                                             r"\(only q_to itself beyond .* start from q_from wrapped", str(e))), str(e)
            continue
        _assert_exact_end(q0, q1, p)


@pytest.mark.parametrize("L", [1e3, 1e4])
def test_moderate_lifts_are_never_refused_and_end_exactly(L):
    k = round(L / TWO_PI)
    for a, b in _pairs():
        for q0, q1 in ((a + TWO_PI * k, b), (a, b + TWO_PI * k), (a + TWO_PI * k, b + TWO_PI * k)):
            _assert_exact_end(q0, q1, find_path(R, q0, q1))


def test_the_edge_of_exact_lifts():
    """Just below 2^14 rad a lift other than q_to itself is exact to 2^-40; just above, refused."""
    a, b = _pairs()[0]
    below = a + TWO_PI * math.floor((2.0**14 - 8) / TWO_PI)
    _assert_exact_end(below, b, find_path(R, below, b))
    above = a + TWO_PI * math.ceil((2.0**14 + 8) / TWO_PI)
    with pytest.raises(ValueError, match=r"not representable in float64 within 1e-12 rad.*\|q\| < 16384"):
        find_path(R, above, b)
    # q_to given near the huge start itself: k = 0 (within pi), q_to itself bit for bit
    above = np.array(HARD_A) + TWO_PI * math.ceil((2.0**14 + 8) / TWO_PI)
    q1 = above + np.array([0.2, -0.01, 0.02, 0.03, -0.02, -0.3])
    p = find_path(R, above, q1)
    _assert_exact_end(above, q1, p)
    assert p.end_turns == (0,) * 6 and np.array_equal(p.waypoints[-1], q1)


def test_q_to_at_the_largest_floats_reduces_exactly():
    """q_to near 1.8e308: the lift near q_from is found by exact reduction (fl(2 pi) k would miss it by 1e292)."""
    a, b = _pairs()[0]
    q1 = b.copy()
    q1[[0, 5]] = [1.7976931348623157e308, -1.2345e300]  # det J does not depend on joints 1 and 6
    p = find_path(R, a, q1)
    _assert_exact_end(a, q1, p)
    assert abs(p.waypoints[-1, 0] - a[0]) <= math.pi + 1e-12


def test_the_fibre_construction_ends_exactly_after_a_huge_q_to():
    q0, q1 = np.array(HARD_A), np.array(HARD_B) + TWO_PI * round(1e15 / TWO_PI)
    p = find_path(R, q0, q1)
    assert p.method in ("fibration", "fibration-via-c4")
    _assert_exact_end(q0, q1, p)


def test_adversarial_ends_next_to_half_turns():
    """q_to at q_from + pi (+- an ulp): the nearest lift is decided exactly, and the end is exact either way."""
    a, b = _pairs()[0]
    for sgn in (1, -1):
        q1 = b.copy()
        q1[0] = a[0] + sgn * math.pi  # joint 1 only matters for the end, not for det J
        for x in (q1[0], math.nextafter(q1[0], math.inf), math.nextafter(q1[0], -math.inf)):
            q1[0] = x
            p = find_path(R, a, q1)
            _assert_exact_end(a, q1, p)
            assert abs(p.waypoints[-1, 0] - a[0]) <= math.pi + 1e-12


def test_the_bound_is_the_documented_one():
    from transpressor.limits import LIFT_TOL as documented

    assert documented == LIFT_TOL


def test_random_pairs_shifted_by_huge_lifts_end_exactly_or_are_refused():
    """Adversarial, in the style of the certifier's shifted paths: same-class pairs, q_from and/or q_to moved
    by 2 pi k with |2 pi k| log-uniform in [1e2, 1e16] on random joints."""
    from test_certify import shifted
    from test_fibration import _same_class_pairs

    rng = np.random.default_rng(21)
    outcomes = {"certified": 0, "refused": 0}
    for q0, q1 in _same_class_pairs(R, 24, 22):
        which = rng.integers(3)
        a = shifted(rng, q0[None], 2, 16)[0] if which != 1 else q0.copy()
        b = shifted(rng, q1[None], 2, 16)[0] if which != 0 else q1.copy()
        try:
            p = find_path(R, a, b)
        except ValueError as e:
            assert "not representable in float64 within 1e-12 rad" in str(e) or "float64 holds few 2 pi lifts" in str(e), str(e)
            assert which != 1 and np.abs(a).max() >= 2.0**14 - 8 * math.pi  # refused only where floats are too sparse
            outcomes["refused"] += 1
            continue
        if p.status == "certified":
            _assert_exact_end(a, b, p)
            outcomes["certified"] += 1
        else:  # never silently wrong: a reason, and no waypoints
            assert p.certificate is None and p.reason
    assert outcomes["certified"] >= 4 and outcomes["refused"] >= 2, outcomes


def test_find_path_within_limits_ends_exactly_in_joint_values():
    """A robot with a URDF joint map, q1 given as a huge lift: the end in joint values is its exact lift."""
    from transpressor.limits import find_path_within_limits

    flip = Transpressor(joint_sign=[1, -1, -1, 1, -1, 1], joint_offset=[0, 0.4, -1.3, 0, 2.0, 0])
    q = np.asarray(R.ik(paper_pose()).q)
    qf = flip.from_dh(q[[4, 13]])
    q1 = qf[1] + TWO_PI * np.array([1e6, -3e9, 2e12, 0, 5e14, -1e15]).round()
    res, W, _inside = find_path_within_limits(flip, qf[0], q1)
    assert res.status == "certified", res.reason
    np.testing.assert_array_equal(W[0], qf[0])
    for j in range(6):
        k, err = _arb_turns(float(q1[j]), float(W[-1, j]))
        assert err <= LIFT_TOL and res.end_turns[j] == k
    # FK of q1 itself (not of qf[1]: the float q1 is no lift of it), its DH angles s q1 + o reduced exactly
    # (flip.fk(q1) would round s q1 + o at 1e15 first)
    from transpressor.certify import _reduce

    theta = [_reduce(float(s * x), float(o))[0] for s, x, o in zip(flip.joint_sign, q1, flip.joint_offset)]
    assert np.abs(flip.fk(W[-1]) - R.fk(np.array(theta))).max() <= 1e-12
    assert certify_path(flip, W).certified
