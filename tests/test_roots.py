import numpy as np
import pytest

from transpressor.ik.roots import real_roots


def _roots(c):
    out = np.empty(2 * len(c))
    n = real_roots(np.asarray(c, float), out)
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
