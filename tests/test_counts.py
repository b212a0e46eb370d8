import numpy as np
from click.testing import CliRunner
from conftest import random_designs

from transpressor import Transpressor
from transpressor.cli import main
from transpressor.counts import vertical_count, zaxis_borders, zaxis_count, zaxis_subfamilies
from transpressor.ik.analytic import solve_analytic_pose
from transpressor.poses import paper_pose


def _n_analytic(r, T):
    q, _r, _n, inf = solve_analytic_pose(r.table, T)
    assert not inf
    return len(q)


def test_zaxis_count_law_matches_actual_solutions():
    seen = set()
    for r in [Transpressor(), *random_designs(8, 71)]:
        reach = r.a2 + r.d4 + r.a5
        borders = zaxis_borders(r)
        for z in np.linspace(r.d1 - reach - 0.3, r.d1 + reach + 0.3, 301):
            if np.min(np.abs(borders - z)) < 1e-6:
                continue
            T = paper_pose(z, 0.37)
            law = zaxis_count(r, z)
            assert law == _n_analytic(r, T) == r.ik(T, method="exact").count, (r, z)
            seen.add(law)
    # Never 4 or 12: the sub-family borders coincide in pairs (docs/aspects.md), an erratum to
    # Sect. 3.5's "0, 4, 8, 12 or 16 for both analytical approaches".
    assert seen == {0, 8, 16}


def test_zaxis_sub_families_are_valid_in_pairs():
    """The parity behind 0/8/16: the Heron products of the four triangles satisfy
    f_LR(no flip) f_LR(flipped) = f_BF(not flipped) f_BF(flipped) identically in h."""

    def heron(a, b, c):
        return ((a + b) ** 2 - c**2) * (c**2 - (a - b) ** 2)  # > 0 iff a strict triangle with sides a, |b|, |c|

    rng = np.random.default_rng(74)
    for r in [Transpressor(), *random_designs(20, 75)]:
        a2, d4, a5 = r.a2, r.d4, r.a5
        h = rng.uniform(-1.2, 1.2, 500) * r.reach
        lr = heron(a2, d4, h + a5) * heron(a2, d4, h - a5)
        bf = heron(a2, d4 + a5, h) * heron(a2, d4 - a5, h)
        np.testing.assert_allclose(lr, bf, rtol=1e-9, atol=1e-9 * r.reach**8)
        valid = np.array([[v == 1 for v in zaxis_subfamilies(r, z + r.d1).values()] for z in h])
        assert np.all(valid.sum(axis=1) % 2 == 0)


def test_vertical_count_law_matches_actual_solutions():
    seen = set()
    rng = np.random.default_rng(72)
    for r in [Transpressor(), *random_designs(6, 73)]:
        reach = r.a2 + r.d4 + r.a5
        for _ in range(150):
            rho, z = rng.uniform(0.01, reach), r.d1 + rng.uniform(-reach, reach)
            T = np.eye(4)
            ang = rng.uniform(-np.pi, np.pi)
            T[:3, 3] = [rho * np.cos(ang), rho * np.sin(ang), z]
            law = vertical_count(r, rho, z)
            assert law == _n_analytic(r, T) == r.ik(T, method="exact").count, (r, rho, z)
            seen.add(law)
    assert seen == {0, 4, 8, 12, 16}  # the vertical family has every multiple of 4


def test_zaxis_counts_on_the_default_robot():
    r = Transpressor()
    z = np.linspace(-6, 6, 2001)
    assert {zaxis_count(r, v) for v in z} == {0, 8, 16}
    assert zaxis_count(r, np.sqrt(5)) == 16


def _png_ok(path):
    import matplotlib.image as mpimg

    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    img = mpimg.imread(path)
    assert img.shape[0] > 200 and img.shape[1] > 300
    assert img[..., :3].std() > 0.05  # not blank
    assert len(np.unique((img[..., :3] * 255).astype(int).reshape(-1, 3), axis=0)) > 20


def test_count_plots_from_the_cli(tmp_path):
    for fam in ("zaxis", "vertical"):
        out = tmp_path / f"{fam}.png"
        res = CliRunner().invoke(main, ["counts", "--family", fam, "-o", str(out), "--resolution", "60"])
        assert res.exit_code == 0, res.output
        _png_ok(out)
