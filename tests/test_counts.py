import numpy as np
from click.testing import CliRunner
from conftest import random_designs

from transpressor import Transpressor
from transpressor.cli import main
from transpressor.counts import vertical_count, zaxis_borders, zaxis_count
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
    assert seen <= {0, 4, 8, 12, 16} and 16 in seen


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
    assert seen == {0, 4, 8, 12, 16}


def test_paper_claim_only_multiples_of_four_off_the_borders():
    r = Transpressor()
    z = np.linspace(-6, 6, 2001)
    assert {zaxis_count(r, v) for v in z} <= {0, 4, 8, 12, 16}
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
