import math

import numpy as np
from conftest import random_designs

from transpressor import Transpressor
from transpressor.conditions import _angles, check, default_height, grid, table1
from transpressor.poses import paper_pose


def test_paper_example_violates_the_papers_conditions_but_meets_the_corrected_one():
    rep = check(Transpressor(3, 2, 0.5))
    assert rep.triangles and rep.corrected and rep.certified
    assert not rep.paper  # a2 = 3 < 2 d4 = 4


def test_paper_example_fails_only_a2_greater_than_2_d4():
    """Sect. 4 says the example 'slightly violates sin(theta5) < 0'; on the path it is <= -0.227."""
    r = Transpressor(3, 2, 0.5)
    th0, th1 = table1(r, default_height(r))
    lam = np.linspace(0, 1, 100001)[:, None]
    path = th0 + lam * (th1 - th0)
    assert np.sin(path[:, 4]).max() < -0.227
    beta = np.pi / 2 - np.array([th0[2], th1[2]])  # theta3 = pi/2 - beta
    assert np.all((0 < beta) & (beta < np.pi / 2))  # acute
    assert not r.a2 > 2 * r.d4


def test_table1_rows_reach_the_pose_for_random_designs():
    for r in random_designs(30, 101):
        z = default_height(r)
        rows = None if z is None else table1(r, z)
        if rows is None:
            continue
        T = paper_pose(z + r.d1)
        for th in rows:
            P = r.fk(th)
            assert np.abs(P - T).max() < 1e-12


def test_corrected_condition_is_sufficient():
    """Wherever it holds, det J keeps its sign on the whole linear path (certified and densely sampled)."""
    n = 0
    rng = np.random.default_rng(102)
    for _ in range(150):
        r = Transpressor(a2=rng.uniform(1.05, 4), d4=1.0, a5=rng.uniform(0.02, 1.2))
        rep = check(r)
        if not rep.corrected:
            continue
        n += 1
        assert rep.certified
        th0, th1 = table1(r, default_height(r))
        vals = r.det_jacobian(th0 + np.linspace(0, 1, 20001)[:, None] * (th1 - th0))
        assert np.all(np.sign(vals) == np.sign(vals[0]))
    assert n > 30


def test_bound_on_the_law_of_sines_defect():
    """|d4 sin(gamma) - a2 sin(alpha)| <= (d4 dgamma^2 + a2 dalpha^2) / 8 along the path."""
    for r in random_designs(40, 103):
        z = default_height(r)
        if z is None:
            continue
        t0, t1 = _angles(r.d4, z + r.a5, r.a2), _angles(r.d4, z - r.a5, r.a2)
        if t0 is None or t1 is None:
            continue
        lam = np.linspace(0, 1, 2001)
        alpha = t0[0] + lam * (t1[0] - t0[0])
        gamma = t0[2] + lam * (t1[2] - t0[2])
        g = r.d4 * np.sin(gamma) - r.a2 * np.sin(alpha)
        assert abs(g[0]) < 1e-12 and abs(g[-1]) < 1e-12
        assert np.abs(g).max() <= (r.d4 * (t1[2] - t0[2]) ** 2 + r.a2 * (t1[0] - t0[0]) ** 2) / 8 + 1e-12


def test_grid_regions_are_nested():
    v = grid(np.linspace(1.1, 4, 6), np.linspace(0.05, 1.2, 6))
    assert not (v["corrected"] & ~v["certified"]).any()
    assert not (v["paper"] & ~v["certified"]).any()
    assert v["corrected"].sum() >= v["paper"].sum()


def test_no_right_angle_height_when_a2_le_d4():
    assert default_height(Transpressor(a2=1.0, d4=2.0)) is None
    rep = check(Transpressor(a2=1.0, d4=2.0))
    assert not (rep.corrected or rep.paper or rep.certified)
    assert math.isinf(rep.corrected_margin)
