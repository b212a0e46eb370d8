import numpy as np
from conftest import random_designs, random_q

from transpressor import Transpressor, determinant


def test_closed_form_det_equals_det_of_pinocchio_jacobian():
    for r in [Transpressor(), *random_designs(20, 21)]:
        q = random_q(300, 22)
        det_pin = np.linalg.det(r.jacobian(q))
        det_cf = r.det_jacobian(q)
        scale = np.max(np.abs(det_pin))
        assert np.max(np.abs(det_pin - det_cf)) <= 1e-9 * scale


def test_factors_multiply_to_det():
    r = Transpressor()
    q = random_q(100, 23)
    c3, b = r.det_factors(q)
    np.testing.assert_allclose(-r.a2 * c3 * b, r.det_jacobian(q), rtol=1e-14, atol=1e-14)
    np.testing.assert_allclose(c3, np.cos(q[:, 2]))


def test_corrected_theta4_zero_factorisation_equals_both():
    for r in [Transpressor(), *random_designs(10, 24)]:
        q = random_q(300, 25)
        q[:, 3] = 0.0
        corr = determinant.det_theta4_zero(r.a2, r.d4, r.a5, q)
        np.testing.assert_allclose(corr, r.det_jacobian(q), atol=1e-10)
        np.testing.assert_allclose(corr, np.linalg.det(r.jacobian(q)), atol=1e-9)


def test_erratum_paper_printed_factorisation_is_wrong():
    """Paper Eq. (det-factored) differs from det J at theta4 = 0 (documented erratum)."""
    r = Transpressor()
    q = random_q(300, 26)
    q[:, 3] = 0.0
    printed = determinant.det_theta4_zero_as_printed(r.a2, r.d4, r.a5, q)
    true = np.linalg.det(r.jacobian(q))
    assert np.median(np.abs(printed - true)) > 0.1
    # The printed form replaces the term -a2 c2 s5 by ((s3 + s2 c3) d4 - a2) s5 - d4 s23 s5 ... and
    # the difference is exactly -a2 d4^2 c3 s5 (s3 + s2 c3 - s23) = a2 d4^2 c3 s5 c2 s3 ... (nonzero).
    c2, c3, s2, s3, s5 = np.cos(q[:, 1]), np.cos(q[:, 2]), np.sin(q[:, 1]), np.sin(q[:, 2]), np.sin(q[:, 4])
    s23 = np.sin(q[:, 1] + q[:, 2])
    expected_gap = -r.a2 * r.d4 * c3 * s5 * ((s3 + s2 * c3) * r.d4 - r.a2 - (r.d4 * s23 - r.a2 * c2))
    np.testing.assert_allclose(printed - true, expected_gap, atol=1e-9)


def test_det_vectorised_shapes():
    r = Transpressor()
    assert np.ndim(r.det_jacobian(np.zeros(6))) == 0
    assert r.det_jacobian(np.zeros((4, 6))).shape == (4,)
