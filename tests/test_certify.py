"""The rigorous certifier (transpressor.certify) against independent arb-ball arithmetic.

The path of a segment is the exact real segment between the float waypoints; arb evaluates
``det J`` on it with rigorous error balls, independently of the certifier's float bounds.
"""

import math

import numpy as np
import pytest
from flint import arb, ctx
from scipy.optimize import brentq

from transpressor import Transpressor
from transpressor.certify import TAU, _constants, _reduce, sin_cos_within_tau, _TWO_PI, _TWO_PI_SHIFT, det_and_gradient
from transpressor.paths import certify_path

R = Transpressor()


@pytest.fixture(autouse=True)
def _arb_precision():
    old = ctx.prec
    ctx.prec = 1200  # enough for angles up to 1.8e308 and a 2 pi reduction inside arb
    yield
    ctx.prec = old


def arb_det(robot, q0, q1, lam):
    """``det J`` at ``q0 + lam (q1 - q0)`` of the exact real path, as an arb ball (the closed form)."""
    a2, d4, a5 = arb(robot.a2), arb(robot.d4), arb(robot.a5)
    th = [arb(float(x)) + arb(float(lam)) * (arb(float(y)) - arb(float(x))) for x, y in zip(q0, q1)]
    c2, c3, c4 = th[1].cos(), th[2].cos(), th[3].cos()
    s2, s3, s5 = th[1].sin(), th[2].sin(), th[4].sin()
    b = ((s3 * d4 * d4 - a2 * d4) * s5 + a5 * (a2 * c4 * c4 + d4 * s3 - a2)) * c2 + s2 * d4 * c3 * (s5 * d4 + a5)
    return -a2 * c3 * b


def arb_sign(x):
    """+1 / -1 when the ball excludes 0, else 0."""
    return 1 if x > 0 else (-1 if x < 0 else 0)


def shifted(rng, W, lo, hi):
    """``W`` moved by the same ``2 pi k`` per joint, ``|shift|`` log-uniform in ``[10^lo, 10^hi]`` on random joints."""
    k = np.round(10 ** rng.uniform(lo, hi, 6) / (2 * np.pi)) * rng.choice([-1, 1], 6) * (rng.random(6) < 0.7)
    return W + 2 * np.pi * k


# ------------------------------------------------------------------ error model and reduction
def test_two_pi_constant_is_within_half_an_ulp_of_its_fixed_point():
    ctx.prec = 1600
    err = arb(_TWO_PI) / arb(2) ** _TWO_PI_SHIFT - 2 * arb.pi()
    assert abs(err) <= arb(2) ** -(_TWO_PI_SHIFT + 1)


def test_exact_reduction_bound_holds_for_floats_of_every_magnitude():
    rng = np.random.default_rng(1)
    xs = [5.0, -5.0, 2 * math.pi, 1.7976931348623157e308, -1.7976931348623157e308, 999998.6821790583]
    xs += list(rng.choice([-1, 1], 300) * 10.0 ** rng.uniform(0.7, 308, 300))
    two_pi = 2 * arb.pi()
    for x in xs:
        r_hat, delta = _reduce(float(x))
        assert abs(r_hat) < 4.0 and delta < 1e-15
        diff = arb(float(x)) - arb(r_hat)
        n = (diff / two_pi + arb(0.5)).floor().unique_fmpz()  # the nearest multiple of 2 pi
        assert abs(diff - arb(n) * two_pi) <= arb(delta), x


def test_reduction_of_an_exact_sum_matches_arb():
    """_reduce(x, y) reduces the exact real x + y (a joint value plus a joint map's offset)."""
    rng = np.random.default_rng(7)
    two_pi = 2 * arb.pi()
    xs = rng.choice([-1, 1], 300) * 10.0 ** rng.uniform(-3, 300, 300)
    ys = rng.choice([-1, 1], 300) * 10.0 ** rng.uniform(-20, 2, 300)
    xs[:2], ys[:2] = (1.7976931348623157e308, 3.0), (1.7976931348623157e308, 1e-300)
    for x, y in zip(xs, ys):
        r_hat, delta = _reduce(float(x), float(y))
        diff = arb(float(x)) + arb(float(y)) - arb(r_hat)
        n = (diff / two_pi + arb(0.5)).floor().unique_fmpz()
        assert abs(diff - arb(n) * two_pi) <= arb(delta), (x, y)
        assert abs(r_hat) <= 3.2


def test_certifier_sin_cos_meet_the_error_model():
    """The proof needs |c - cos x|, |s - sin x| <= TAU for the values the certifier uses, for every
    float x: check sin_cos_within_tau against 1200-bit arb, up to 1e300, also when ctx.prec was lowered
    (ctx is global: another thread may have changed it)."""
    rng = np.random.default_rng(2)
    x = rng.choice([-1, 1], 1500) * 10.0 ** rng.uniform(-3, 300, 1500)
    x[:3] = (0.0, np.pi, 1.7976931348623157e308)
    ctx.prec = 12
    c, s = sin_cos_within_tau(x)
    assert ctx.prec == 12  # restored
    ctx.prec = 1200
    worst = max(
        max(float(abs(arb(float(si)) - arb(float(xi)).sin()).mid()), float(abs(arb(float(ci)) - arb(float(xi)).cos()).mid()))
        for xi, si, ci in zip(x, s, c)
    )
    assert worst <= TAU / 4  # one rounding of a tight ball: about u/2


def _numpy_tree(robot, t):
    """The expression trees the proof counts, evaluated by numpy (no fused or reordered operations)."""
    a2, d4, a5 = robot.a2, robot.d4, robot.a5
    c2, c3, c4, c5 = np.cos(t.T)
    s2, s3, s4, s5 = np.sin(t.T)
    b = ((s3 * d4 * d4 - a2 * d4) * s5 + a5 * (a2 * c4 * c4 + d4 * s3 - a2)) * c2 + s2 * d4 * c3 * (s5 * d4 + a5)
    X = (s3 * d4 * d4 - a2 * d4) * s5 + a5 * (a2 * c4 * c4 + d4 * s3 - a2)
    Y = d4 * c3 * (s5 * d4 + a5)
    db2 = -X * s2 + Y * c2
    db3 = (c3 * d4 * d4 * s5 + a5 * d4 * c3) * c2 - d4 * s3 * (s5 * d4 + a5) * s2
    db4 = -2.0 * a5 * a2 * c4 * s4 * c2
    db5 = (s3 * d4 * d4 - a2 * d4) * c5 * c2 + s2 * d4 * d4 * c3 * c5
    return np.stack([-a2 * c3 * b, -a2 * c3 * db2, -a2 * (-s3 * b + c3 * db3), -a2 * c3 * db4, -a2 * c3 * db5])


def test_compiled_evaluation_performs_exactly_the_counted_operations():
    """Bitwise equal to numpy's evaluation of the same trees: no FMA contraction or reordering."""
    rng = np.random.default_rng(7)
    for robot in (R, Transpressor(a2=3.1, d4=1.7, a5=0.45), Transpressor(a2=0.7, d4=2.9, a5=1.3)):
        t = rng.uniform(-4, 4, (5000, 4))
        f, g = det_and_gradient(robot, t)
        ref = _numpy_tree(robot, t)
        assert np.array_equal(f, ref[0]) and np.array_equal(g, ref[1:].T)


def test_evaluation_error_stays_within_the_bound_of_lemma_4():
    """|f_hat - det J(t)| <= E_f and |g_hat_j - d_j det J(t)| <= E_j at the float point t, with arb."""
    ctx.prec = 200
    rng = np.random.default_rng(8)
    for robot in (R, Transpressor(a2=3.1, d4=1.7, a5=0.45)):
        _, _, _, EF, EG = _constants(robot)
        t = rng.uniform(-4, 4, (300, 4))
        t[:100, 1] = np.pi / 2 + rng.normal(scale=1e-9, size=100)  # near c3 = 0: heavy cancellation
        f, g = det_and_gradient(robot, t)
        a2, d4, a5 = arb(robot.a2), arb(robot.d4), arb(robot.a5)
        for i, row in enumerate(t):
            th = [arb(float(x)) for x in row]
            c2, c3, c4, c5 = (x.cos() for x in th)
            s2, s3, s4, s5 = (x.sin() for x in th)
            b = ((s3 * d4 * d4 - a2 * d4) * s5 + a5 * (a2 * c4 * c4 + d4 * s3 - a2)) * c2 + s2 * d4 * c3 * (s5 * d4 + a5)
            X = (s3 * d4 * d4 - a2 * d4) * s5 + a5 * (a2 * c4 * c4 + d4 * s3 - a2)
            Y = d4 * c3 * (s5 * d4 + a5)
            exact = [
                -a2 * c3 * b,
                -a2 * c3 * (-X * s2 + Y * c2),
                -a2 * (-s3 * b + c3 * ((c3 * d4 * d4 * s5 + a5 * d4 * c3) * c2 - d4 * s3 * (s5 * d4 + a5) * s2)),
                -a2 * c3 * (-2 * a5 * a2 * c4 * s4 * c2),
                -a2 * c3 * ((s3 * d4 * d4 - a2 * d4) * c5 * c2 + s2 * d4 * d4 * c3 * c5),
            ]
            for val, ex, bound in zip([f[i], *g[i]], exact, [EF, *EG]):
                assert abs(arb(float(val)) - ex) <= bound


# ------------------------------------------------------------------ defect 1: large joint values
def test_the_reported_false_certificate_at_1e6_rad_is_a_proven_zero():
    q0 = np.array([0, 0.3, 999998.6821790583, 0.2, 0.4, 0])
    q1 = q0.copy()
    q1[2] = 999998.8284192041
    assert arb_sign(arb_det(R, q0, q1, 0.0)) == -arb_sign(arb_det(R, q0, q1, 1.0)) != 0
    cert = certify_path(R, np.stack([q0, q1]))
    assert not cert.certified and cert.status == "zero"
    lo, hi = cert.bracket
    assert arb_sign(arb_det(R, q0, q1, lo)) == -arb_sign(arb_det(R, q0, q1, hi)) != 0


def test_crossing_paths_shifted_by_large_multiples_of_2pi_are_never_certified():
    """Ends of opposite signs, and elbow paths through c3 = 0 twice (ends of the same sign)."""
    rng = np.random.default_rng(3)
    n = 0
    while n < 300:
        q0 = rng.uniform(-np.pi, np.pi, 6)
        q1 = q0 + rng.uniform(-1, 1, 6)
        twice = n % 3 == 0
        if twice:  # theta3 through pi/2 and 3 pi/2, ending close to the second crossing
            q0[2], q1[2] = np.pi / 2 - rng.uniform(0.01, 0.5), 3 * np.pi / 2 + 10 ** rng.uniform(-3, -1)
        W = shifted(rng, np.stack([q0, q1]), 5, 12)
        s0, s1 = arb_sign(arb_det(R, W[0], W[1], 0.0)), arb_sign(arb_det(R, W[0], W[1], 1.0))
        if twice:
            c3 = [math.cos(math.remainder(float(x), 2 * math.pi)) for x in W[:, 2]]  # |x| < 1e13: cheap and fine
            if not (np.sign(c3[0]) == np.sign(c3[1]) == 1 and W[1, 2] - W[0, 2] > np.pi + 0.02):
                continue
        elif s0 * s1 != -1:
            continue  # ends of the same sign after the shift's rounding: not a crossing case
        n += 1
        cert = certify_path(R, W)
        assert not cert.certified, W.tolist()
        assert cert.status in ("zero", "undecided")


def test_non_crossing_paths_keep_their_certificate_under_moderate_shifts():
    """Shifting by 2 pi k rounds the ends by ulp(shift)/2 (1e-10 rad at 1e6): the bound barely moves."""
    rng = np.random.default_rng(4)
    n = 0
    while n < 60:
        q0 = rng.uniform(-np.pi, np.pi, 6)
        W = np.stack([q0, q0 + 0.3 * rng.uniform(-1, 1, 6)])
        ref = certify_path(R, W)
        if not ref.certified:
            continue
        n += 1
        cert = certify_path(R, shifted(rng, W, 3, 6))
        assert cert.certified
        assert cert.sign == ref.sign
        assert abs(cert.lower_bound - ref.lower_bound) <= 1e-6 * ref.lower_bound + 1e-6


# ------------------------------------------------------------------ independent check with arb
def _random_certified(rng, count, shifts):
    out = []
    while len(out) < count:
        q0 = rng.uniform(-np.pi, np.pi, 6)
        W = np.stack([q0, q0 + rng.uniform(0.1, 0.6) * rng.uniform(-1, 1, 6)])
        lo, hi = shifts[len(out) % len(shifts)]
        if hi > 0:
            W = shifted(rng, W, lo, hi)
        cert = certify_path(R, W)
        if cert.certified:
            out.append((W, cert))
    return out


def test_arb_confirms_sign_and_lower_bound_of_certified_paths():
    rng = np.random.default_rng(5)
    ctx.prec = 200  # |q| <= 1e12 here: 200 bits leave > 150 bits for the angles
    lam = np.linspace(0, 1, 1001)
    for W, cert in _random_certified(rng, 24, [(0, 0), (3, 6), (6, 9), (9, 12)]):
        for x in lam:
            v = arb_det(R, W[0], W[1], x)
            assert arb_sign(v) == cert.sign
            assert abs(v) + arb(v.rad()) >= cert.lower_bound  # |det J| >= bound up to the ball radius
        assert cert.lower_bound <= cert.min_abs_det


def test_arb_confirms_the_sign_change_of_paths_reported_zero():
    rng = np.random.default_rng(6)
    n = 0
    while n < 30:
        q0 = rng.uniform(-np.pi, np.pi, 6)
        W = np.stack([q0, q0 + 2 * rng.uniform(-1, 1, 6)])
        if n % 2:
            W = shifted(rng, W, 5, 12)
        cert = certify_path(R, W)
        if cert.status != "zero":
            continue
        n += 1
        lo, hi = cert.bracket
        assert lo < hi and cert.zero_at <= hi  # the first zero lies in [zero_at, hi]
        s_lo, s_hi = arb_sign(arb_det(R, W[0], W[1], lo)), arb_sign(arb_det(R, W[0], W[1], hi))
        assert s_lo * s_hi == -1


def test_multi_segment_sign_change_is_found_in_the_right_segment():
    q0 = np.array([0.3, 0.4, 0.0, 0.2, -0.5, 0.1])
    W = np.stack([q0, q0 + [0, 0, 0.5, 0, 0, 0], q0 + [0, 0, 2.0, 0, 0, 0]])  # c3 = 0 at theta3 = pi/2: segment 2
    cert = certify_path(R, W)
    assert cert.status == "zero"
    lam = (math.pi / 2 - 0.5) / 1.5
    assert abs(cert.zero_at - (1 + lam) / 2) < 1e-9
    lo, hi = cert.bracket
    assert 0.5 <= lo <= hi and hi - lo < 1e-9


def test_elbow_zero_is_located_to_the_first_zero():
    q0 = np.array([0.3, 0.4, 0.0, 0.2, -0.5, 0.1])
    q1 = q0 + np.array([0, 0, 2.0, 0, 0, 0])
    f = lambda x: float(R.det_jacobian(q0 + x * (q1 - q0)))  # noqa: E731
    ref = brentq(f, 0.7, 0.8, xtol=1e-15)
    cert = certify_path(R, np.stack([q0, q1]))
    assert cert.status == "zero" and cert.zero_at <= ref + 1e-15 and cert.bracket[1] - cert.zero_at < 1e-11


# ------------------------------------------------------------------ defect 2: bounded work
def _tangent_touch():
    """theta5 only, through theta5 = pi/2 where B = P s5 + Q has its extreme value 0 (P + Q = 0)."""
    q = np.array([0.1, 0.5, 0.3, 0.2, np.pi / 2, 0.0])

    def b_at(t2):
        x = q.copy()
        x[1] = t2
        return float(R.det_factors(x)[1])

    q[1] = brentq(b_at, -np.pi, 0.0) if b_at(-np.pi) * b_at(0.0) < 0 else brentq(b_at, 0.0, np.pi)
    return np.stack([q - [0, 0, 0, 0, 0.5, 0], q + [0, 0, 0, 0, 0.5, 0]])


@pytest.mark.parametrize(
    "name",
    ["c3 = 0, theta1 only", "tangent touch"] + [f"1e12 rad in theta{j + 1}" for j in range(6)] + ["huge initial"],
)
def test_hard_paths_return_with_bounded_work(name):
    base = np.array([0.1, 0.5, 0.3, 0.2, 0.4, 0.0])
    kw = {}
    if name.startswith("c3"):
        q0 = np.array([0, 0.3, np.pi / 2, 0.2, 0.4, 0])
        W = np.stack([q0, q0 + [1, 0, 0, 0, 0, 0]])
    elif name == "tangent touch":
        W = _tangent_touch()
        b = R.det_factors(W[0] + np.linspace(0, 1, 2001)[:, None] * (W[1] - W[0]))[1]
        assert np.abs(b).min() < 1e-12 and (np.all(b >= -1e-12) or np.all(b <= 1e-12))  # a touch, not a crossing
    elif name == "huge initial":
        W, kw = np.stack([base, base + [0.5, 0.1, 0.1, 0.1, 0.1, 0.5]]), {"initial": 10**12}
    else:
        j = int(name[-1]) - 1
        W = np.stack([base, base + 1e12 * np.eye(6)[j]])
    budget = 20_000
    cert = certify_path(R, W, max_evaluations=budget, **kw)
    assert cert.evaluations <= budget
    if name.startswith("c3") or name == "tangent touch":
        assert cert.status == "undecided"  # |det J| ~ 1e-16 cannot be separated from 0 in floats
    elif name.endswith(("theta1", "theta6")) or name == "huge initial":
        assert cert.certified  # det J does not depend on theta1, theta6
    else:
        assert not cert.certified
    if cert.status == "zero":
        lo, hi = cert.bracket
        assert arb_sign(arb_det(R, W[0], W[1], lo)) * arb_sign(arb_det(R, W[0], W[1], hi)) == -1


def test_budget_is_respected_and_reported():
    base = np.array([0.1, 0.5, 0.3, 0.2, 0.4, 0.0])
    W = np.stack([base, base + [0, 0, 0, 1e12, 0, 0]])  # B keeps its sign over theta4: needs ~1e13 intervals
    cert = certify_path(R, W, max_evaluations=5000)
    assert cert.status == "undecided" and "budget" in cert.reason and cert.evaluations == 5000


# ------------------------------------------------------------------ validation
@pytest.mark.parametrize(
    "bad, match",
    [
        (np.zeros(6), r"waypoints.*\(6,\)"),
        (np.zeros((2, 5)), r"waypoints.*\(2, 5\)"),
        (np.zeros((1, 6)), r"waypoints.*\(1, 6\)"),
        (np.zeros((2, 6, 1)), r"waypoints.*\(2, 6, 1\)"),
        (np.zeros((2, 6), dtype=complex), "waypoints.*complex"),
        (np.ma.masked_array(np.zeros((2, 6))), "waypoints.*masked"),
        (np.zeros((2, 6), dtype=bool), "waypoints.*dtype"),
        (np.full((2, 6), "1.0"), "waypoints.*dtype"),
        (np.full((2, 6), np.nan), "waypoints.*NaN"),
        (np.array([[-1e308] * 6, [1e308] * 6]), "waypoints.*overflow"),
    ],
)
def test_bad_waypoints_name_the_argument(bad, match):
    with pytest.raises(ValueError, match=match):
        certify_path(R, bad)


def test_integer_waypoints_are_accepted():
    W = np.array([[0, 1, 0, 0, 1, 0], [0, 1, 0, 0, 2, 0]])
    assert certify_path(R, W).certified == certify_path(R, W.astype(float)).certified


@pytest.mark.parametrize("kw", [{"initial": 0}, {"initial": -3}, {"initial": 2.5}, {"initial": True}, {"max_evaluations": 0}])
def test_bad_counts(kw):
    with pytest.raises(ValueError, match=next(iter(kw))):
        certify_path(R, np.zeros((2, 6)), **kw)


def test_robot_must_be_a_transpressor():
    with pytest.raises(ValueError, match="robot"):
        certify_path("robot", np.zeros((2, 6)))


# ------------------------------------------------------------------ the default budget grows with the path
def test_a_long_easy_path_is_certified_with_the_default_budget():
    """1600 waypoints: 1599 segments of 64 initial intervals already exceed the old fixed 100 000."""
    q0 = np.array([0.1, 0.5, 0.3, 0.2, 0.4, 0.0])
    W = q0 + np.linspace(0, 1, 1600)[:, None] * np.array([0.3, 0.05, 0.05, 0.05, 0.05, 0.3])
    old = certify_path(R, W, max_evaluations=100_000)  # the old default
    assert old.status == "undecided" and "budget (100000)" in old.reason
    cert = certify_path(R, W)
    assert cert.certified and cert.evaluations > 100_000
    for x in np.linspace(0, 1, 41):  # arb: the sign holds on the path (a check, the proof is the certificate's)
        k = min(int(x * 1599), 1598)
        assert arb_sign(arb_det(R, W[k], W[k + 1], x * 1599 - k)) == cert.sign
