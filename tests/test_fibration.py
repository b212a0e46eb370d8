"""The constructive planner: fibre coordinates, the provable base route, and find_path on every same-class pair."""

import numpy as np
import pytest
from conftest import random_designs, random_q

from transpressor import Transpressor
from transpressor.fibration import (
    fibre_coordinates,
    fibre_curve,
    rho_bound_c4_unit,
    rho_min_theta3_leg,
    rho_min_theta4_leg,
    via_c4_route,
)
from transpressor.paths import _certified_polyline, certify_path, find_path
from transpressor.singularity import aspect_class

# Designs of every kind the issue names (a5 < d4, a5 > d4, a5 = d4, a2 < d4, a2 > d4 + a5), and 5 random ones.
DESIGNS = [
    Transpressor(),
    Transpressor(1.0, 2.0, 0.5),
    Transpressor(2.0, 0.5, 1.2),
    Transpressor(1.5, 1.0, 1.0),
    Transpressor(0.7, 3.0, 0.2),
    Transpressor(4.0, 1.0, 2.5),
    *random_designs(5, 601),
]

# Returned not_found by the Nelder-Mead planner this one replaces (default robot).
HARD_A = [-1.981667366871425, 0.7181313105710356, 1.6358402885442316, 2.6076127460334133, 3.106713634236016, -0.8276258837661558]
HARD_B = [0.5222404252491346, 3.013502066445495, 1.8049089812429766, 0.4675879411472771, 2.0743965894150933, 0.43523363656396485]


def _assert_valid_path(robot, q0, q1, W):
    """Independent of the certifier: the ends, and the signs of both factors on 2000 samples per segment."""
    np.testing.assert_array_equal(W[0], q0)
    np.testing.assert_allclose(np.mod(W[-1] - q1 + np.pi, 2 * np.pi) - np.pi, 0, atol=1e-12)
    s0 = np.sign(robot.det_factors(q0))
    lam = np.linspace(0, 1, 2000)[:, None]
    for a, b in zip(W[:-1], W[1:]):
        c3, B = robot.det_factors(a + lam * (b - a))
        assert np.all(np.sign(c3) == s0[0]) and np.all(np.sign(B) == s0[1])


def _same_class_pairs(robot, n, seed):
    """``n`` random pairs of one class: random configurations and IKS pairs of random poses."""
    rng = np.random.default_rng(seed)
    q = rng.uniform(-np.pi, np.pi, (4 * n, 6))
    cls = aspect_class(robot, q)
    pairs = []
    for i in range(n // 2):
        same = np.flatnonzero((cls == cls[i]).all(axis=1))
        pairs.append((q[i], q[rng.choice(same[same != i])]))
    for res in robot.ik_batch(robot.fk(q[n : 3 * n]), method="exact"):
        c = aspect_class(robot, res.q)
        for i in range(res.count):
            for j in range(i + 1, res.count):
                if (c[i] == c[j]).all() and (c[i] != 0).all() and len(pairs) < n:
                    pairs.append((res.q[i], res.q[j]))
    assert len(pairs) == n
    return pairs


def test_the_pair_the_old_planner_missed_is_certified():
    r = Transpressor()
    p = find_path(r, HARD_A, HARD_B)
    assert p.status == "certified" and p.method in ("fibration", "fibration-via-c4")
    assert p.certificate.lower_bound > 0
    _assert_valid_path(r, np.array(HARD_A), np.array(HARD_B), p.waypoints)


def _check_pairs(designs, per_design, seed):
    methods = set()
    for k, r in enumerate(designs):
        for q0, q1 in _same_class_pairs(r, per_design, seed + k):
            p = find_path(r, q0, q1)
            assert p.status == "certified", (r, q0.tolist(), q1.tolist(), p.reason)
            assert p.certificate.certified and p.certificate.lower_bound > 0
            _assert_valid_path(r, q0, q1, p.waypoints)
            methods.add(p.method)
    return methods


def test_find_path_joins_every_same_class_pair():
    """330 pairs on 11 designs (half random configurations, half IKS of random poses)."""
    methods = _check_pairs(DESIGNS, 30, 610)
    assert {"linear", "fibration"} <= methods


@pytest.mark.slow
def test_find_path_joins_every_same_class_pair_many():
    _check_pairs(DESIGNS + random_designs(12, 620), 100, 630)


def test_the_provable_route_alone_joins_every_pair_and_its_bound_holds():
    """The construction find_path falls back to, on its own; its proven rho bound against dense sampling."""
    for k, r in enumerate(DESIGNS):
        for q0, q1 in _same_class_pairs(r, 10, 640 + k):
            s = aspect_class(r, q0)[0]
            route = via_c4_route(r, q0, q1, s[0])
            lam = np.linspace(0, 1, 4001)[:, None]
            C = route.corners
            base = np.concatenate([a + lam * (b - a) for a, b in zip(C[:-1], C[1:])])
            rho, _ = fibre_coordinates(r, np.column_stack([np.zeros(len(base)), np.zeros(len(base)), base, np.zeros(len(base))]))
            assert 0 < route.rho_bound <= rho.min() * (1 + 1e-12)
            assert np.all(np.sign(np.cos(base[:, 0])) == s[0])  # theta3 stays in its half-circle
            curve = fibre_curve(r, q0, q1, route, s[1])
            cert = _certified_polyline(r, curve)
            assert cert is not None
            _assert_valid_path(r, q0, q1, cert.waypoints)


def test_fibre_coordinates_give_the_bracket_and_vanish_on_the_codimension_2_set():
    for r in DESIGNS:
        q = random_q(500, 650)
        rho, psi = fibre_coordinates(r, q)
        np.testing.assert_allclose(rho * np.cos(q[:, 1] - psi), r.det_factors(q)[1], atol=1e-12)
        if r.a5 < r.d4:
            q[:, 3] = np.pi / 2 * np.sign(q[:, 3])  # c4 = 0
            q[:, 4] = np.arcsin(-r.a5 / r.d4)  # d4 s5 + a5 = 0
            assert np.abs(fibre_coordinates(r, q)[0]).max() < 1e-12
            assert np.abs(r.det_factors(q)[1]).max() < 1e-12  # B = 0 whatever theta2


def test_leg_minima_match_dense_sampling():
    rng = np.random.default_rng(660)
    for r in DESIGNS:
        for _ in range(30):
            t3, t5, a, b = rng.uniform(-np.pi, np.pi, 4) * [0.5, 1, 2, 2]
            lam = np.linspace(0, 1, 20001)
            q = np.zeros((len(lam), 6))
            q[:, 2], q[:, 3], q[:, 4] = t3, a + lam * (b - a), t5
            sampled = fibre_coordinates(r, q)[0].min()
            exact = rho_min_theta4_leg(r, t3, t5, a, b)
            assert exact <= sampled * (1 + 1e-12) and sampled - exact < 1e-6 * r.a2 * r.d4
            # theta3 legs inside the half-circle c3 > 0: the minimum is at an end
            a3, b3 = rng.uniform(-np.pi / 2, np.pi / 2, 2) * 0.999
            q[:, 2], q[:, 3] = a3 + lam * (b3 - a3), a
            assert abs(rho_min_theta3_leg(r, a3, b3, a, t5) - fibre_coordinates(r, q)[0].min()) < 1e-12 * r.a2 * r.d4


def test_rho_bound_on_the_c4_unit_set():
    rng = np.random.default_rng(670)
    for r in DESIGNS:
        c = rng.uniform(0.01, 1.0)
        q = np.zeros((200000, 6))
        q[:, 2] = rng.uniform(-np.arccos(c), np.arccos(c), len(q))  # |c3| >= c
        q[:, 3] = np.pi * rng.integers(0, 2, len(q))  # c4^2 = 1
        q[:, 4] = rng.uniform(-np.pi, np.pi, len(q))
        assert fibre_coordinates(r, q)[0].min() >= rho_bound_c4_unit(r, c)


def test_near_singular_ends():
    """Ends within 1e-8 .. 1e-4 of c3 = 0, of B = 0 (theta2 - psi near +-pi/2) and near rho = 0."""
    rng = np.random.default_rng(680)
    n = 0
    for r in DESIGNS[:5]:
        for _ in range(20):
            q = rng.uniform(-np.pi, np.pi, (2, 6))
            for i in range(2):
                eps = 10.0 ** rng.uniform(-8, -4)
                kind = rng.integers(3)
                if kind == 0:
                    q[i, 2] = rng.choice([1, -1]) * (np.pi / 2 - eps)
                elif kind == 1:
                    q[i, 1] = fibre_coordinates(r, q[i])[1] + rng.choice([1, -1]) * (np.pi / 2 - eps)
                elif r.a5 < r.d4:
                    q[i, 3] = np.pi / 2 + 1e-3 * rng.normal()
                    q[i, 4] = np.arcsin(-r.a5 / r.d4) + 1e-3 * rng.normal()
            c = aspect_class(r, q)
            if (c[0] != c[1]).any():
                q[1] = [q[1, 0] + np.pi, np.pi - q[1, 1], np.pi - q[1, 2], q[1, 3] + np.pi, q[1, 4], q[1, 5]]
                c = aspect_class(r, q)  # the shoulder flip maps (c3, B) to (-c3, -B)
            if (c[0] != c[1]).any() or (c == 0).any():
                continue
            p = find_path(r, q[0], q[1])
            assert p.status == "certified", (r, q.tolist())
            _assert_valid_path(r, q[0], q[1], p.waypoints)
            n += 1
    assert n >= 35


def test_cross_class_pairs_are_impossible_with_the_factor_that_changes_sign():
    for r in DESIGNS[:4]:
        q = random_q(400, 690)
        c = aspect_class(r, q)
        for i in range(0, 400, 2):
            p = find_path(r, q[i], q[i + 1])
            if (c[i] == c[i + 1]).all():
                assert p.status == "certified"
            elif c[i, 0] != c[i + 1, 0]:
                assert p.status == "impossible" and "c3" in p.reason and p.method is None
            else:
                assert p.status == "impossible" and "factor B" in p.reason


def test_near_singular_end_is_not_decided_never_called_impossible():
    # c3 = 6e-17 is not 0: a path may exist, but the end's aspect is below the resolution, so no
    # verdict; "impossible" is kept for an exact zero of det J at an end
    r = Transpressor()
    q0 = np.array([0.1, 0.5, np.pi / 2, 0.2, 0.4, 0.0])
    p = find_path(r, q0, q0 + 0.1)
    assert p.status == "not_found" and "near-singular" in p.reason and p.certificate is None


@pytest.mark.parametrize(
    "q_from, q_to, name, shape",
    [
        (np.zeros(5), np.zeros(6), "q_from", r"\(5,\)"),
        (np.zeros(6), np.zeros((2, 6)), "q_to", r"\(2, 6\)"),
        (np.zeros(6), [0, 0, 0, 0, 0, np.nan], "q_to", "NaN"),
        ([0, 0, 0, 0, 0, np.inf], np.zeros(6), "q_from", "infinite"),
        ("abcdef", np.zeros(6), "q_from", ""),
    ],
)
def test_find_path_validates_its_input(q_from, q_to, name, shape):
    with pytest.raises(ValueError, match=f"{name}.*{shape}"):
        find_path(Transpressor(), q_from, q_to)


def test_find_path_with_limits_prefers_a_construction_inside_them():
    # the paper's pose: IKS 4 -> 5 is certified linearly only with theta5 the other way round,
    # which leaves +-2 pi; with the limits the search goes on to a fibre path inside them
    from transpressor.cusp import cusp_report
    from transpressor.limits import path_within_limits

    r = Transpressor()
    Q = np.array([s["q"] for s in cusp_report(r)["solutions"]])
    free = find_path(r, Q[4], Q[5])
    assert free.status == "certified" and not path_within_limits(free.certificate.waypoints, r.joint_limits)
    bound = find_path(r, Q[4], Q[5], limits=r.joint_limits)
    assert bound.status == "certified" and path_within_limits(bound.certificate.waypoints, r.joint_limits)
    assert certify_path(r, bound.certificate.waypoints).certified
    assert free.within_limits is None and bound.within_limits is True  # no limits given: not judged
    # limits no construction can stay in (joint 6 pinned away from both ends): certified, and says it leaves them
    tight = np.array(r.joint_limits, dtype=float)
    tight[5] = [Q[4][5] + 0.1, Q[4][5] + 0.2]
    out = find_path(r, Q[4], Q[5], limits=tight)
    assert out.status == "certified" and out.within_limits is False and "leaves the joint limits" in out.reason
    assert not path_within_limits(out.certificate.waypoints, tight)
