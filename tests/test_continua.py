"""Continua of IKS: the same answer from every method, decided from the geometry (issue 12)."""

import math

import numpy as np
import pytest
from oracle import match, multistart_solutions

from transpressor import Transpressor
from transpressor.ik import continuum_band, ik_batch, zaxis_continuum_heights
from transpressor.poses import paper_pose

METHODS = ("auto", "analytic", "exact", "sampling")
# (a2, d4, a5, d1): the paper's robot (two intervals), d1 != 0, a5 >= |a2 - d4| (one interval),
# a2 = d4 (one interval touching the shoulder height).
DESIGNS = [(3.0, 2.0, 0.5, 0.0), (2.5, 1.0, 0.4, 0.7), (1.2, 1.5, 0.8, -0.4), (1.0, 1.0, 0.5, 0.3)]


def _axis_pose(z, down, yaw=0.4, x=0.0, y=0.0):
    """``p_E = (x, y, z)``, ``z_E = -z1`` if ``down`` else ``+z1``, rotated by ``yaw`` about ``z_E``."""
    c, s = math.cos(yaw), math.sin(yaw)
    T = np.eye(4)
    T[:3, :3] = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]]) @ (np.diag([1.0, -1.0, -1.0]) if down else np.eye(3))
    T[:3, 3] = [x, y, z]
    return T


def _band_by_hand(a2, d4, a5, d1):
    """The triangle (a2, d4, L) with L^2 = a5^2 + h^2, solved for h, written out independently."""
    h_max2 = (a2 + d4) ** 2 - a5**2
    h_min2 = (a2 - d4) ** 2 - a5**2
    return lambda z: h_min2 <= (z - d1) ** 2 <= h_max2


def _answers(r, T):
    return {m: r.ik(T, method=m) for m in METHODS}


@pytest.mark.parametrize("params", DESIGNS, ids=lambda p: "a2={},d4={},a5={},d1={}".format(*p))
def test_on_axis_vertical_grid_every_method_agrees_with_the_band(params):
    r = Transpressor(*params)
    inside = _band_by_hand(*params)
    band = continuum_band(r)
    assert len(band) == (1 if params[2] >= abs(params[0] - params[1]) else 2)
    reach = r.a2 + r.d4 + r.a5
    borders = [b for iv in band for b in iv]
    heights = list(r.d1 + np.linspace(-1.15 * reach, 1.15 * reach, 47))
    heights += [b + d for b in borders for d in (-1e-7, 1e-7)]
    for z in heights:
        expect = inside(z)
        assert expect == any(lo <= z <= hi for lo, hi in band)
        for down in (False, True):
            for m, res in _answers(r, _axis_pose(z, down)).items():
                assert res.infinite == expect, (z, down, m)
                assert res.count == 0, (z, down, m)  # off the band nothing reaches S at all


@pytest.mark.parametrize("params", DESIGNS, ids=lambda p: "a2={},d4={},a5={},d1={}".format(*p))
def test_exactly_on_a_border_is_a_continuum_from_every_method(params):
    """On a border the arm is stretched or folded for every theta1: still a whole circle."""
    r = Transpressor(*params)
    for b in (b for iv in continuum_band(r) for b in iv):
        for down in (False, True):
            assert all(res.infinite and res.count == 0 for res in _answers(r, _axis_pose(b, down)).values()), b


def test_unreachable_axis_poses_have_no_solutions_from_every_method():
    r = Transpressor()
    for z in (6.0, 0.0, 100.0, -100.0, 0.5, 5.2):
        for down in (False, True):
            for m, res in _answers(r, _axis_pose(z, down)).items():
                assert res.count == 0 and not res.infinite, (z, down, m)


def test_band_is_a_real_continuum_and_outside_it_the_oracle_finds_nothing():
    """Independent check with the screw-model oracle: many distinct solutions (spread in theta1)
    inside the band, none just outside it."""
    r = Transpressor(2.5, 1.0, 0.4, 0.7)
    (lo1, hi1), (lo2, hi2) = continuum_band(r)
    for z in (0.5 * (lo2 + hi2), lo1 + 1e-3, hi2 - 1e-3):
        sols = multistart_solutions(r, _axis_pose(z, True), starts=300)
        assert len(sols) > 16 and len(np.unique(np.round(sols[:, 0], 3))) > 16, z
    for z in (hi2 + 1e-3, lo2 - 1e-3, r.d1):
        assert len(multistart_solutions(r, _axis_pose(z, False), starts=300)) == 0, z


def test_no_band_when_the_wrist_offset_exceeds_the_arm():
    r = Transpressor(1.0, 0.5, 2.0)
    assert continuum_band(r) == []
    for z in (0.0, 0.5, 1.0):
        assert not r.ik(_axis_pose(z, False)).infinite


@pytest.mark.parametrize("params", DESIGNS[:3], ids=lambda p: "a2={},d4={},a5={},d1={}".format(*p))
def test_zaxis_family_continua_at_their_heights_from_every_method(params):
    """Sect. 3.4: at p5 = p_E +- a5 z1 with the arm along the axis, theta1 is free; off those
    heights by 1e-7 the closed form and the exact solver agree on a finite set."""
    r = Transpressor(*params)
    for z in zaxis_continuum_heights(r):
        T = paper_pose(z, 0.3)
        assert all(res.infinite and res.count == 0 for res in _answers(r, T).values()), z
        for d in (-1e-7, 1e-7):
            a, e = r.ik(paper_pose(z + d, 0.3), method="analytic"), r.ik(paper_pose(z + d, 0.3), method="exact")
            assert not a.infinite and not e.infinite
            assert a.count == e.count and match(a.q, e.q, 1e-6).all(), (z, d)


def test_zaxis_continuum_is_real():
    r = Transpressor()
    z = r.a2 + r.d4 - r.a5  # p5 = p_E + a5 z1 at the top of the reach
    assert z in zaxis_continuum_heights(r)
    sols = multistart_solutions(r, paper_pose(z), starts=400)
    assert len(sols) > 16


def test_vertical_pose_with_s_through_the_axis():
    """rho_E = a5: S passes through the axis. With the arm along it there (|h| = a2 +- d4) a
    continuum; at a generic height the wrist-out solutions with p5 on the axis are all found."""
    r = Transpressor()
    ang = 0.3
    x, y = r.a5 * math.cos(ang), r.a5 * math.sin(ang)
    for z in (5.0, 1.0, -1.0, -5.0):
        for down in (False, True):
            assert all(res.infinite for res in _answers(r, _axis_pose(z, down, x=x, y=y)).values()), z
    T = _axis_pose(3.0, False, x=x, y=y)
    a, e = r.ik(T, method="analytic"), r.ik(T, method="exact")
    oracle = multistart_solutions(r, T, starts=1000)
    assert a.count == e.count == len(oracle) == 8
    assert match(a.q, oracle).all() and match(e.q, oracle).all()


# ---------------------------------------------------------------- near_continuum (the warning)
def _near_pose(r, kind, eps, h, yaw=0.3, down=False):
    """A pose ``eps`` from the continuum family: ``z_E`` tilted by ``eps`` about ``x``, or ``p_E``
    moved by ``eps`` along ``x``, from ``p_E = (0, 0, h)``, ``z_E = +-z1``."""
    T = _axis_pose(h, down, yaw, x=eps if kind == "offset" else 0.0)
    if kind == "tilt":
        c, s = math.cos(eps), math.sin(eps)
        T[:3, :3] = np.array([[1, 0, 0], [0, c, -s], [0, s, c]]) @ T[:3, :3]
    return T


def _mid_band(r):
    lo, hi = continuum_band(r)[-1]
    return 0.5 * (lo + hi)


@pytest.mark.parametrize("params", DESIGNS[:2], ids=lambda p: "a2={},d4={},a5={},d1={}".format(*p))
@pytest.mark.parametrize("kind", ["tilt", "offset"])
def test_near_continuum_flags_tiny_tilts_and_offsets_only(params, kind):
    r = Transpressor(*params)
    h = _mid_band(r)
    for down in (False, True):
        for eps in (1e-3, 1e-5):
            res = r.ik(_near_pose(r, kind, eps, h, down=down))
            assert not res.near_continuum and not res.infinite and res.count > 0
        for eps in (1e-9, 1e-10):
            for method in ("auto", "exact", "sampling"):
                res = r.ik(_near_pose(r, kind, eps, h, down=down), method=method)
                # never a plain count: a warning, or (closer still, within CONTINUUM_ZERO) a continuum
                assert res.near_continuum != res.infinite, (eps, method)
                assert res.near_continuum or eps < 1e-9, (eps, method)
                # what it warns about: nearly singular IKS (sigma_min(J) ~ eps, independent of the flag)
                if res.count:
                    smin = min(np.linalg.svd(r.jacobian(q), compute_uv=False)[-1] for q in res.q)
                    assert smin < 1e-6


def test_continua_and_vertical_poses_off_the_axis_are_not_flagged():
    r = Transpressor()
    h = _mid_band(r)
    on = r.ik(_axis_pose(h, False))
    assert on.infinite and not on.near_continuum  # decided, not a warning
    for x in (0.3, 1.1):
        for method in ("auto", "exact"):
            res = r.ik(_axis_pose(h, True, x=x), method=method)
            assert res.count > 0 and not res.near_continuum


def test_generic_poses_are_never_flagged():
    r = Transpressor()
    Ts = r.fk(np.random.default_rng(11).uniform(-np.pi, np.pi, (1000, 6)))
    res = r.ik_batch(Ts)
    assert res.near_continuum.shape == (1000,) and res.near_continuum.dtype == bool
    assert not res.near_continuum.any()


def _mixed_poses(r, n_random=70):
    h = _mid_band(r)
    near = [_near_pose(r, k, e, h, yaw=0.1 * i) for i, (k, e) in enumerate(
        [(k, e) for k in ("tilt", "offset") for e in (1e-3, 1e-6, 1e-8, 1e-9, 1e-10)])]
    Ts = np.concatenate([np.array(near), r.fk(np.random.default_rng(2).uniform(-np.pi, np.pi, (n_random, 6)))])
    return Ts[np.random.default_rng(4).permutation(len(Ts))]


def test_near_continuum_is_the_same_serial_threaded_single_batch_chunked_and_sliced():
    r = Transpressor()
    Ts = _mixed_poses(r)
    one = r.ik_batch(Ts, threads=1)
    flags = one.near_continuum
    assert 3 <= flags.sum() <= 10  # some near poses flagged, the far ones not
    assert np.array_equal(r.ik_batch(Ts, threads=2).near_continuum, flags)
    assert np.array_equal(ik_batch(r.table, Ts, chunk=16).near_continuum, flags)
    assert np.array_equal(np.concatenate([b.near_continuum for b in r.ik_iter(Ts, chunk=32)]), flags)
    assert [r.ik(T).near_continuum for T in Ts] == flags.tolist()
    assert [res.near_continuum for res in one] == flags.tolist()
    assert np.array_equal(one[1::3].near_continuum, flags[1::3])
    assert np.array_equal(one[5:40].near_continuum, flags[5:40])


def test_near_continuum_through_a_cell_and_limits():
    base = np.eye(4)
    base[:3, 3] = [0.4, -0.2, 0.1]
    tool = np.eye(4)
    tool[2, 3] = 0.15
    bare = Transpressor()
    flange = _mixed_poses(bare, 10)
    world = base @ flange @ tool
    want = bare.ik_batch(flange).near_continuum
    assert want.any()
    cell = Transpressor(tool=tool, base=base)
    assert [res.near_continuum for res in cell.ik_batch(world)] == want.tolist()
    assert [cell.ik(T).near_continuum for T in world] == want.tolist()
    limited = Transpressor(limits=np.tile([-3.0, 3.0], (6, 1)))
    assert [limited.ik(T).near_continuum for T in flange] == want.tolist()


def test_near_continuum_in_json_table_and_cli():
    import json

    from click.testing import CliRunner

    from transpressor.cli import main
    from transpressor.ik.result import NEAR_CONTINUUM_WARNING

    r = Transpressor()
    T = _near_pose(r, "tilt", 1e-9, _mid_band(r))
    res = r.ik(T)
    assert res.to_dict()["near_continuum"] is True
    lines = res.table().splitlines()
    assert lines[1] == NEAR_CONTINUUM_WARNING and "rounding" in lines[1]
    far = r.ik(_near_pose(r, "tilt", 1e-3, _mid_band(r)))
    assert far.to_dict()["near_continuum"] is False and NEAR_CONTINUUM_WARNING not in far.table()
    run = CliRunner().invoke(main, ["ik", "--json", "--matrix", *(repr(float(v)) for v in T.ravel())])
    assert run.exit_code == 0, run.output
    assert json.loads(run.output)["poses"][0]["near_continuum"] is True
    run = CliRunner().invoke(main, ["ik", "--matrix", *(repr(float(v)) for v in T.ravel())])
    assert run.exit_code == 0 and NEAR_CONTINUUM_WARNING in run.output.splitlines()
