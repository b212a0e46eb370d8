import numpy as np
from conftest import random_designs, random_q

from transpressor import Transpressor
from transpressor.ik.circle import SAMPLE_TO_POLY, tangency_branch, tangency_poly, tangency_terms


def _true_phi(r, q):
    fr = r.frames(q)
    TE = fr[6]
    v = fr[4, :3, 3] - TE[:3, 3]
    return TE, np.arctan2(v @ TE[:3, 1], v @ TE[:3, 0])


def test_p_vanishes_at_the_circle_angle_of_every_solution():
    for r in [Transpressor(), *random_designs(10, 61)]:
        for q in random_q(30, 62):
            TE, phi = _true_phi(r, q)
            grid = tangency_poly(TE, np.linspace(0, 2 * np.pi, 64), r.a2, r.d4, r.a5, r.d1)
            assert abs(tangency_poly(TE, phi, r.a2, r.d4, r.a5, r.d1)[0]) <= 1e-11 * np.abs(grid).max()


def test_p_has_degree_five():
    r = Transpressor()
    for q in random_q(20, 63):
        TE, _ = _true_phi(r, q)
        vals = tangency_poly(TE, 2 * np.pi * np.arange(32) / 32, r.a2, r.d4, r.a5, r.d1)
        coef = np.abs(np.fft.rfft(vals)) / 32
        assert coef[6:].max() <= 1e-12 * coef.max()
        assert coef[5] > 1e-9 * coef.max()


def test_sample_map_gives_the_half_angle_polynomial():
    r = Transpressor(a2=2.2, d4=1.3, a5=0.8, d1=0.3)
    for q in random_q(10, 64):
        TE, _ = _true_phi(r, q)
        phi0 = 0.7
        samples = tangency_poly(TE, phi0 + 2 * np.pi * np.arange(16) / 16, r.a2, r.d4, r.a5, r.d1)
        c = SAMPLE_TO_POLY @ samples
        for u in np.linspace(-3, 3, 13):
            expect = (1 + u * u) ** 5 * tangency_poly(TE, phi0 + 2 * np.arctan(u), r.a2, r.d4, r.a5, r.d1)[0]
            assert abs(np.polynomial.polynomial.polyval(u, c) - expect) <= 1e-9 * np.abs(c).sum() * (1 + u * u) ** 5


def test_unsquared_branches_multiply_to_p():
    r = Transpressor()
    for q in random_q(20, 65):
        TE, _ = _true_phi(r, q)
        for phi in np.linspace(-3, 3, 11):
            okp, gp, _ = tangency_branch(TE, phi, 1.0, r.a2, r.d4, r.a5, r.d1)
            okm, gm, _ = tangency_branch(TE, phi, -1.0, r.a2, r.d4, r.a5, r.d1)
            lhs, rhs, delta, _bound = tangency_terms(TE, phi, r.a2, r.d4, r.a5, r.d1)
            if delta > 0:
                assert okp and okm
                np.testing.assert_allclose(gp * gm * 4 * r.d4**2, lhs - rhs, rtol=1e-9, atol=1e-9 * (abs(lhs) + 1))


def test_bound_dominates_both_products_for_any_tangent():
    """``bound`` replaces tc and tz by their largest possible sizes: it is >= each product."""
    from scipy.spatial.transform import Rotation

    for r in [Transpressor(), *random_designs(5, 68)]:
        rng = np.random.default_rng(69)
        for _ in range(200):
            TE = np.eye(4)
            TE[:3, :3] = Rotation.from_rotvec(rng.normal(size=3)).as_matrix()
            TE[:3, 3] = rng.normal(size=3) * 2
            lhs, rhs, delta, bound = tangency_terms(TE, rng.uniform(-np.pi, np.pi), r.a2, r.d4, r.a5, r.d1)
            assert abs(lhs) <= bound * (1 + 1e-12) and abs(rhs) <= bound * (1 + 1e-12)


def test_unsquared_sign_selects_the_branches_with_s_times_e_equal_minus_sigma():
    """At the circle angle of a solution, G_sigma = 0 exactly on the branches s * e = -sigma."""
    from transpressor.ik.exact import branch_tangency

    for r in [Transpressor(), *random_designs(5, 66)]:
        for q in random_q(100, 67):
            TE, phi = _true_phi(r, q)
            for sigma in (1.0, -1.0):
                _ok, g, mag = tangency_branch(TE, phi, sigma, r.a2, r.d4, r.a5, r.d1)
                if abs(g) > 1e-9 * mag:
                    continue
                for s in (1.0, -1.0):
                    ok, gb, *_ = branch_tangency(TE, phi, s, -sigma * s, r.a2, r.d4, r.a5, r.d1)
                    assert ok and abs(gb) < 1e-8
