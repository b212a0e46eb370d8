import numpy as np
import pytest

from transpressor.ik.roots import real_roots, roots_capacity


def _roots(c, noise=None):
    c = np.asarray(c, float)
    out = np.empty(roots_capacity(len(c) - 1))
    n = real_roots(c, out, np.zeros_like(c) if noise is None else np.asarray(noise, float))
    return out[:n]


def _has(found, r, tol):
    return np.any(np.abs(found - r) <= tol * (1 + abs(r)))


@pytest.mark.parametrize("seed", range(200))
def test_random_polynomials_match_numpy_roots(seed):
    rng = np.random.default_rng(seed)
    c = rng.normal(size=11)
    ref = np.roots(c[::-1])
    real = ref[np.abs(ref.imag) < 1e-7].real
    found = _roots(c)
    for r in real:
        # Well-separated simple roots to near machine precision, clustered ones to their conditioning.
        separated = np.sort(np.abs(ref - r))[1] > 1e-2
        assert _has(found, r, 1e-11 if separated else 1e-5)
    # Every reported value is a real root or a near-zero critical point.
    for x in found:
        v = np.polynomial.polynomial.polyval(x, c)
        assert abs(v) <= 1e-6 * np.polynomial.polynomial.polyval(abs(x), np.abs(c))


@pytest.mark.parametrize("seed", range(100))
def test_known_roots_including_double_and_close_pairs(seed):
    rng = np.random.default_rng(1000 + seed)
    r = np.sort(rng.uniform(-3, 3, 4))
    roots = [r[0], r[0], r[1], r[1] + 1e-5, r[2], r[3]]  # a double root and a close pair
    c = np.polynomial.polynomial.polyfromroots(roots)
    c = np.polynomial.polynomial.polymul(c, [1.0, 0.3, 1.0])  # a complex pair
    c = np.polynomial.polynomial.polymul(c, [2.0, 0.0, 1.0])
    found = _roots(c)
    # A double root or a pair 1e-5 apart is only determined to ~sqrt(eps * scale / p'') by
    # floating point evaluation of p; the IK polishes such candidates afterwards.
    for x in set(roots):
        assert _has(found, x, 3e-5), (x, found)


def test_no_real_roots():
    assert len(_roots(np.polynomial.polynomial.polyfromroots([1j, -1j, 2j, -2j]).real)) == 0


# --- Bernstein fast path (transpressor.ik.descartes, roots.bernstein_roots) -----------------

from fractions import Fraction
from math import comb

from families import vertical_poses, zaxis_poses

from transpressor import Transpressor
from transpressor.ik import descartes
from transpressor.ik.circle import N_SAMPLES, SAMPLE_TO_POLY
from transpressor.ik.exact import continuum_status
from transpressor.ik.roots import TOUCH_TOL, bernstein_roots, real_roots_recursive


def _fast(c, noise=None):
    c = np.asarray(c, float)
    out = np.empty(2 * len(c))
    n = bernstein_roots(c, out, np.zeros_like(c) if noise is None else np.asarray(noise, float))
    return None if n < 0 else out[:n]


def _recursive(c, noise=None):
    c = np.asarray(c, float)
    out = np.empty(roots_capacity(len(c) - 1))
    return out[: real_roots_recursive(c, out, np.zeros_like(c) if noise is None else np.asarray(noise, float))]


def _rbinom(n):
    r = np.empty(n + 1)
    descartes.inverse_binomials(n, r)
    return r


def _exact_bernstein(f, lo, hi):
    """Bernstein coefficients of sum f_k x^k on [lo, hi] in exact rational arithmetic."""
    n = len(f) - 1
    f = [Fraction(x) for x in f]
    # Taylor shift to lo, scale by the width: coefficients of f(lo + w t) in t.
    w = hi - lo
    g = [sum(f[k] * comb(k, j) * lo ** (k - j) for k in range(j, n + 1)) * w**j for j in range(n + 1)]
    return [sum(Fraction(comb(i, j), comb(n, j)) * g[j] for j in range(i + 1)) for i in range(n + 1)]


@pytest.mark.parametrize("seed", range(10))
def test_bernstein_error_bounds_hold_against_exact_arithmetic(seed):
    rng = np.random.default_rng(50 + seed)
    f = rng.normal(size=11) * 10.0 ** rng.uniform(-3, 3, 11)
    b = np.empty(11)
    err = descartes.to_bernstein(f, _rbinom(10), b)
    exact = _exact_bernstein(f, Fraction(0), Fraction(1))
    assert max(abs(Fraction(x) - e) for x, e in zip(b, exact)) <= err
    # Three levels of random halves: every computed child stays within its bound.
    lo, w = Fraction(0), Fraction(1)
    for _ in range(3):
        left, right = np.empty(11), np.empty(11)
        err = descartes.split_half(b, err, left, right)
        w /= 2
        if rng.uniform() < 0.5:
            b = left
        else:
            b, lo = right, lo + w
        exact = _exact_bernstein(f, lo, lo + w)
        assert max(abs(Fraction(x) - e) for x, e in zip(b, exact)) <= err


def test_split_in_place_matches_split_into_copies():
    rng = np.random.default_rng(3)
    b = rng.normal(size=11)
    left, right = np.empty(11), np.empty(11)
    e1 = descartes.split_half(b, 1e-15, left, right)
    b2, left2 = b.copy(), np.empty(11)
    e2 = descartes.split_half(b2, 1e-15, left2, b2)
    assert e1 == e2 and np.array_equal(left, left2) and np.array_equal(right, b2)


def test_classify_decisions():
    b = np.empty(6)
    descartes.to_bernstein(np.array([1.0, 0.0, 1.0, 0.0, 0.0, 0.0]), _rbinom(5), b)  # 1 + x^2 >= 1 on [0, 1]
    assert descartes.classify(b, 1e-15, 0.5) == descartes.DISCARD
    assert descartes.classify(b, 1e-15, 1.5) != descartes.DISCARD  # |f| > 1.5 is not proven
    descartes.to_bernstein(np.array([-0.5, 1.0, 0.0, 0.0, 0.0, 0.0]), _rbinom(5), b)  # x - 1/2: one root
    assert descartes.classify(b, 1e-15, 1e-9) == descartes.ROOT
    descartes.to_bernstein(np.array([0.0, 1.0, 0.0, 0.0, 0.0, 0.0]), _rbinom(5), b)  # root at an end: signs unknown
    assert descartes.classify(b, 1e-15, 1e-9) == descartes.UNDECIDED
    descartes.to_bernstein(np.array([0.01, -1.0, 1.0, 0.0, 0.0, 0.0]), _rbinom(5), b)  # two roots near 0.01, 0.99
    assert descartes.classify(b, 1e-15, 1e-9) == descartes.SPLIT


def _poly(roots, extra=()):
    c = np.polynomial.polynomial.polyfromroots(roots)
    for q in extra:
        c = np.polynomial.polynomial.polymul(c, q)
    return c


@pytest.mark.parametrize("seed", range(100))
def test_fast_path_equals_recursion_where_it_decides(seed):
    rng = np.random.default_rng(2000 + seed)
    c = rng.normal(size=11) * 10.0 ** rng.uniform(-2, 2, 11)
    fast = _fast(c)
    if fast is None:
        return  # undecided: real_roots uses the recursion itself
    rec = _recursive(c)
    assert len(fast) == len(rec)
    assert np.allclose(fast, rec, rtol=1e-9, atol=1e-9)


@pytest.mark.parametrize("seed", range(40))
def test_large_roots_and_clusters(seed):
    rng = np.random.default_rng(3000 + seed)
    big = rng.choice([-1, 1], 3) * 10.0 ** rng.uniform(1, 4, 3)  # |u| up to 1e4 (phi near pi)
    cluster = rng.uniform(-2, 2) + np.array([0.0, 2e-3, 5e-3])
    roots = np.concatenate([big, cluster, [rng.uniform(-0.5, 0.5)]])
    found = _roots(_poly(roots, [[1.0, 0.2, 1.0]]))
    # Roots of 1e4 inflate the coefficients: the cluster is determined to ~1e-8 only.
    for r in roots:
        assert _has(found, r, 1e-9 if abs(r) > 5 else 1e-7), (r, found)


def test_fast_path_decides_large_roots_to_full_precision():
    decided = 0
    for seed in range(40):
        rng = np.random.default_rng(3100 + seed)
        roots = np.concatenate([rng.choice([-1, 1], 3) * 10.0 ** rng.uniform(1, 4, 3), rng.uniform(-2, 2, 3)])
        fast = _fast(_poly(roots, [[1.0, 0.2, 1.0], [3.0, 0.0, 1.0]]))
        if fast is None:
            continue
        decided += 1
        assert len(fast) == len(roots)
        for r in roots:
            assert _has(fast, r, 1e-12), (r, fast)
    assert decided >= 30  # the v = 1/u pieces resolve large roots without the recursion


def _near_double_case(seed):
    """A polynomial with a (near-)double root ``r``, three simple roots and two complex pairs."""
    rng = np.random.default_rng(4000 + seed)
    r = rng.uniform(-4, 4)
    if seed % 3 == 0:
        extra = [[r * r, -2 * r, 1.0]]  # exact double root (as rounded)
    elif seed % 3 == 1:
        extra = [[r * r + 1e-12, -2 * r, 1.0]]  # complex pair 1e-6 off the axis: a touch
    else:
        extra = [[r * r - 1e-12, -2 * r, 1.0]]  # real pair 2e-6 apart
    others = rng.uniform(-3, 3, 3)
    return _poly(others, extra + [[1.0, 0.0, 1.0], [2.0, 1.0, 1.0]]), r, others


@pytest.mark.parametrize("seed", range(60))
def test_fast_path_never_drops_a_double_or_near_double_root(seed):
    c, r, others = _near_double_case(seed)
    for found in (_roots(c), _recursive(c)):
        assert _has(found, r, 1e-5), (r, found)
        for x in others:
            assert _has(found, x, 1e-9)
    fast = _fast(c)
    # The fast path leaves such a point to the recursion, or reports it itself.
    assert fast is None or _has(fast, r, 1e-5)


def test_fast_path_itself_resolves_most_near_double_roots():
    # One proven critical point per piece: the touch test runs there, without the recursion.
    decided = sum(_fast(_near_double_case(seed)[0]) is not None for seed in range(60))
    assert decided >= 50


def test_roots_at_piece_ends_and_zero():
    # Roots exactly at u = 0, 1, -1 and 1/2 (a double one at 1): at the ends of the fast path's pieces.
    for roots in ([0.0, 1.0, -1.0, 0.5, 3.0], [0.0, 2.0, 1.0, 1.0], [1.0, -0.25, -7.0]):
        found = _roots(_poly(roots, [[1.0, 0.0, 1.0]]))
        for r in roots:
            assert _has(found, r, 1e-6), (r, found)


def test_non_finite_coefficients_leave_the_fast_path():
    c = np.ones(11)
    c[3] = np.nan
    assert _fast(c) is None


def _near_each_other(a, b, tol):
    """Every point of ``a`` within ``tol (1 + |x|)`` of one of ``b`` and vice versa."""
    return all(_has(b, x, tol) for x in a) and all(_has(a, x, tol) for x in b)


def _tangency_coeffs(poses, table):
    """The exact solver's polynomials in u and their coefficient noise, as ``(c, noise)`` pairs
    (same construction as exact.solve_pose_exact)."""
    m = N_SAMPLES
    samples, mags = np.empty(m), np.empty(m)
    out = []
    for T in poses:
        jmax, decided, _inf, _ratio = continuum_status(np.ascontiguousarray(T), table, samples, mags)
        if not decided:
            shift = (jmax - m // 2 + np.arange(m)) % m
            out.append((SAMPLE_TO_POLY @ samples[shift], np.abs(SAMPLE_TO_POLY) @ mags[shift]))
    return out


def test_generic_poses_fast_path_equals_recursion_and_fallback_rate():
    robot = Transpressor()
    rng = np.random.default_rng(7)
    polys = _tangency_coeffs(robot.fk(rng.uniform(-np.pi, np.pi, (2000, 6))), robot.table)
    fallbacks = 0
    for c, noise in polys:
        fast, rec = _fast(c, noise), _recursive(c, noise)
        if fast is None:
            fallbacks += 1
            continue
        # Near a touch the two may name the critical point of p (recursion) or of x^n p(1/x)
        # (fast path, |u| > 1), and merge a touch with a root next to it; otherwise they agree.
        assert _near_each_other(fast, rec, 1e-6), (fast, rec)
    print(f"fast path undecided on {fallbacks} of {len(polys)} generic poses")
    assert fallbacks < len(polys)  # informative; the fast path must at least do the bulk


@pytest.mark.parametrize("family", [vertical_poses, zaxis_poses])
def test_family_poses_keep_every_touch_point(family):
    # z_E vertical (and on the z1-axis family): P has exact double roots, kept by the touch test. real_roots must report
    # every point the recursion reports (in particular the near-double ones), up to where
    # the critical point is taken (see above); the IK polishes from there.
    robot = Transpressor()
    touches = 0
    for c, noise in _tangency_coeffs(family(200, 11), robot.table):
        found, rec = _roots(c, noise), _recursive(c, noise)
        # Beside a double root the recursion also reports near-critical points of p', whose
        # distance to it grows with the square root of the touch scale (measured <= 3e-5 with
        # the coefficient noise, 6e-6 without, over 600 poses of each family).
        assert _near_each_other(found, rec, 1e-4), (found, rec)
        scale = np.polynomial.polynomial.polyval(np.abs(rec), np.abs(c) + noise)
        touches += int(np.sum(np.abs(np.polynomial.polynomial.polyval(rec, c)) <= TOUCH_TOL * scale))
    assert touches > 100  # the family does exercise near-double roots


def test_double_root_at_zero_with_noise_level_coefficients_is_a_touch():
    # The tangency polynomial of the symmetric pose (2, 1.5, 0), z_E up, has a double root at
    # u = 0 (phi0 is a sample angle): c0, c1 are rounding residues of terms of size ~1e2. With
    # the terms' size as their noise the critical point at 0 is a touch; without, the scale
    # sum |c_k| |u|^k vanishes with c0 there and it is not (the lost IKS of that pose).
    rest = np.polynomial.polynomial.polyfromroots([-4.0 / 3.0, -0.5, 2.0, 2.0, 3.0, -3.0])
    c = np.polynomial.polynomial.polymul([0.0, 0.0, 1.0], np.polynomial.polynomial.polymul(rest, [1.0, 0.0, 1.0]))
    c[0], c[1] = -2.8e-14, -2.3e-13  # rounding residues of the exact zeros (c0 of the sign of c2: no root)
    noise = np.full_like(c, 1e2)
    for solve in (_roots, _fast, _recursive):
        found = solve(c, noise)
        if found is None:
            continue  # the fast path may leave it to the recursion (real_roots does)
        assert _has(found, 0.0, 1e-9), (solve.__name__, found)
    assert not _has(_roots(c), 0.0, 1e-6)  # zero noise: the old scale, no touch at 0
    # Zero noise given is the old behaviour; the other roots are found either way.
    for x in (-4.0 / 3.0, -0.5, 2.0, 3.0, -3.0):
        assert _has(_roots(c), x, 1e-6) and _has(_roots(c, noise), x, 1e-6)


def test_exact_ik_touch_at_a_sample_angle_finds_every_solution():
    # The pose behind the test above, end to end: 16 IKS (z_E vertical: closed form), 4 of them
    # with p5 at the solver's first sample angle phi0 = -pi/2 (theta6 = -pi/2).
    from transpressor.poses import pose_from_xyz_rpy

    robot = Transpressor()
    T = pose_from_xyz_rpy([2.0, 1.5, 0.0], [0.0, 0.0, 0.0])
    exact, closed = robot.ik(T, method="exact"), robot.ik(T, method="analytic")
    assert exact.count == closed.count == 16
    d = np.abs(np.mod(exact.q[:, None, :] - closed.q[None, :, :] + np.pi, 2 * np.pi) - np.pi).max(axis=2)
    assert d.min(axis=0).max() < 1e-6 and d.min(axis=1).max() < 1e-6
