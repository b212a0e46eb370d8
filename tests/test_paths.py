import math

import numpy as np
import pytest
from conftest import random_designs, random_q
from scipy.optimize import brentq

from transpressor import Transpressor
from transpressor.paths import _det_along, certify_path, find_path, lipschitz_bound


def test_segment_det_and_derivative_match_the_closed_form_and_finite_differences():
    for r in [Transpressor(), *random_designs(5, 81)]:
        for q0, dq in zip(random_q(20, 82), random_q(20, 83)):
            lam = np.linspace(0, 1, 50)
            f, df = _det_along(r, q0, dq, lam, derivative=True)
            np.testing.assert_allclose(f, r.det_jacobian(q0 + lam[:, None] * dq), atol=1e-12)
            h = 1e-6
            fd = (_det_along(r, q0, dq, lam + h) - _det_along(r, q0, dq, lam - h)) / (2 * h)
            np.testing.assert_allclose(df, fd, atol=1e-6 * (1 + np.abs(fd).max()))


def test_lipschitz_bounds_dominate_sampled_derivatives():
    for r in [Transpressor(), *random_designs(5, 84)]:
        for q0, dq in zip(random_q(30, 85), 3 * random_q(30, 86)):
            lam = np.linspace(0, 1, 4001)
            f, df = _det_along(r, q0, dq, lam, derivative=True)
            ddf = np.gradient(df, lam)
            assert np.abs(df).max() <= lipschitz_bound(r, dq, 1) * (1 + 1e-9)
            assert np.abs(ddf[5:-5]).max() <= lipschitz_bound(r, dq, 2) * 1.001


def test_certifier_finds_the_elbow_singularity_at_its_parameter():
    r = Transpressor()
    q0 = np.array([0.3, 0.4, 0.0, 0.2, -0.5, 0.1])
    q1 = q0 + np.array([0, 0, 2.0, 0, 0, 0])  # theta3: 0 -> 2 crosses c3 = 0 at lambda = pi/4
    def f(lam):
        return r.det_jacobian(q0 + np.atleast_1d(lam)[:, None] * (q1 - q0))

    grid = np.linspace(0, 1, 20001)
    vals = f(grid)
    first = np.flatnonzero(np.sign(vals[:-1]) != np.sign(vals[1:]))[0]
    ref = brentq(lambda x: float(f(x)[0]), grid[first], grid[first + 1], xtol=1e-14)
    cert = certify_path(r, np.stack([q0, q1]))
    assert not cert.certified and cert.lower_bound == 0
    assert abs(cert.zero_at - ref) < 1e-8
    assert ref <= math.pi / 4 + 1e-12


def test_certifier_is_not_fooled_by_a_zero_between_coarse_samples():
    """theta5 turns 256 times: every one of the 257 pre-samples sees the same theta5."""
    r = Transpressor()
    q0 = np.array([0.3, 0.4, 0.5, 0.2, 0.0, 0.1])
    c3, b = r.det_factors(q0 + np.array([0, 0, 0, 0, 1, 0]) * np.linspace(0, 2 * np.pi, 400)[:, None])
    assert (np.sign(b) != np.sign(b[0])).any()  # B does vanish somewhere on the circle of theta5
    q1 = q0 + np.array([0, 0, 0, 0, 2 * np.pi * 256, 0])
    samples = r.det_jacobian(q0 + np.linspace(0, 1, 257)[:, None] * (q1 - q0))
    assert np.all(np.sign(samples) == np.sign(samples[0]))  # plain sampling sees no sign change
    cert = certify_path(r, np.stack([q0, q1]))
    assert not cert.certified
    t = cert.zero_at
    assert abs(r.det_jacobian(q0 + t * (q1 - q0))) < 1e-6


def test_certified_paths_really_keep_the_sign():
    r = Transpressor()
    for q0, q1 in zip(random_q(40, 87), random_q(40, 88)):
        q1 = q0 + 0.3 * (q1 - q0)
        cert = certify_path(r, np.stack([q0, q1]))
        vals = r.det_jacobian(q0 + np.linspace(0, 1, 20001)[:, None] * (q1 - q0))
        if cert.certified:
            assert np.all(np.sign(vals) == np.sign(vals[0]))
            assert np.abs(vals).min() >= cert.lower_bound * (1 - 1e-9)
            assert cert.lower_bound <= cert.min_abs_det
        else:
            assert np.abs(vals).min() < 1e-6 or (np.sign(vals) != np.sign(vals[0])).any()


def test_find_path_rejects_cross_class_pairs_with_the_factor():
    r = Transpressor()
    q0 = np.array([0.1, 0.5, 0.3, 0.2, 0.4, 0.0])
    q1 = q0.copy()
    q1[2] = np.pi - 0.3  # c3 changes sign
    p = find_path(r, q0, q1)
    assert p.status == "impossible" and "c3" in p.reason


def test_bad_waypoints():
    r = Transpressor()
    with pytest.raises(ValueError):
        certify_path(r, np.zeros((1, 6)))
    with pytest.raises(ValueError):
        certify_path(r, np.full((2, 6), np.nan))


def test_sample_polyline_hits_the_waypoints_and_stays_on_the_segments():
    from transpressor.paths import sample_polyline

    W = random_q(3, 89)
    pts = sample_polyline(W, 9)  # t = 0, 1/8, ..., 1: waypoints at t = 0, 1/2, 1
    np.testing.assert_allclose(pts[[0, 4, 8]], W)
    np.testing.assert_allclose(pts[2], (W[0] + W[1]) / 2)
    np.testing.assert_allclose(pts[6], (W[1] + W[2]) / 2)
