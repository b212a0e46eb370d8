"""The theorems of docs/aspects.md: four aspects for every design, n = 4k IKS with k per aspect."""

import numpy as np
import pytest
from conftest import random_designs, random_q

from transpressor import Transpressor
from transpressor.aspects import CLASSES, aspect_grid, bracket_enclosure, shoulder_flip, torus_components
from transpressor.paths import find_path
from transpressor.singularity import aspect_class

DESIGNS = [Transpressor(), Transpressor(1.0, 2.0, 0.5), Transpressor(2.0, 0.5, 1.2), Transpressor(1.5, 1.0, 1.0), *random_designs(3, 701)]


def test_shoulder_flip_keeps_the_pose_and_negates_both_factors():
    for r in DESIGNS:
        q = random_q(2000, 702)
        f = shoulder_flip(q)
        assert np.abs(r.fk(f) - r.fk(q)).max() < 1e-12
        (c3, b), (fc3, fb) = r.det_factors(q), r.det_factors(f)
        np.testing.assert_allclose(fc3, -c3, atol=1e-15)
        np.testing.assert_allclose(fb, -b, atol=1e-12 * r.reach**2)
        np.testing.assert_allclose(shoulder_flip(f) - q, np.array([2 * np.pi, 0, 0, 2 * np.pi, 0, 0]) + 0 * q, atol=1e-12)


def test_det_j_does_not_depend_on_theta1_nor_theta6():
    """Pinocchio's Jacobian, not the closed form: moving a path along theta1 cannot change det J (erratum)."""
    for r in DESIGNS[:3]:
        q = random_q(50, 703)
        moved = q + np.column_stack([random_q(50, 704)[:, 0], np.zeros((50, 4)), random_q(50, 705)[:, 0]])
        d, dm = np.linalg.det(r.jacobian(q)), np.linalg.det(r.jacobian(moved))
        np.testing.assert_allclose(dm, d, atol=1e-9 * np.abs(d).max())


def test_every_regular_pose_has_4k_iks_with_k_per_aspect():
    """Degree 0 (as many IKS with det J > 0 as < 0) and the shoulder flip, over 3000 poses of 6 designs."""
    total, by_count = 0, {}
    rng = np.random.default_rng(706)
    for r in DESIGNS[:6]:
        q = rng.uniform(-np.pi, np.pi, (500, 6))
        for res in r.ik_batch(r.fk(q), method="exact"):
            cls = aspect_class(r, res.q)
            if (cls == 0).any():
                continue  # a singular IKS: the pose is not a regular value
            counts = [int((cls == c).all(axis=1).sum()) for c in CLASSES]
            assert counts == [counts[0]] * 4, (r, counts)
            # the orientation sign of d FK is the sign of det J of Pinocchio's Jacobian
            s = np.sign(np.linalg.det(r.jacobian(res.q)))
            assert (s > 0).sum() == (s < 0).sum() == 2 * counts[0]
            by_count[res.count] = by_count.get(res.count, 0) + 1
            total += 1
    assert total > 2900 and set(by_count) == {4, 8, 12, 16}


def test_cells_of_certain_sign_enclose_the_bracket():
    for r in DESIGNS[:4]:
        n = 16
        lo, hi = bracket_enclosure(r, n)
        rng = np.random.default_rng(707)
        idx = rng.integers(0, n, (50000, 4))
        q = np.zeros((50000, 6))
        q[:, 1:5] = -np.pi + 2 * np.pi / n * (idx + rng.uniform(0, 1, idx.shape))
        q[:5000, 1:5] = -np.pi + 2 * np.pi / n * (idx[:5000] + rng.integers(0, 2, (5000, 4)))  # cell corners
        b = r.det_factors(q)[1]
        i = tuple(idx.T)
        assert np.all((lo[i] <= b) & (b <= hi[i]))


def test_torus_components_wrap_around_and_can_split():
    ring = np.zeros((8, 6, 5, 4), dtype=bool)
    ring[[0, 1, 2, 5, 6, 7], 2, 3, 1] = True  # one run, cut by the box's border only
    assert torus_components(ring)[0] == [6]
    ring[:, 2, 3, 1] = False
    ring[[1, 2, 5, 6], 2, 3, 1] = True  # two runs, apart on the torus too
    assert torus_components(ring)[0] == [2, 2]
    slab = np.ones((6, 6, 6, 6), dtype=bool)
    slab[:, :, 2, :] = slab[:, :, 5, :] = False  # two walls: two slabs
    assert torus_components(slab)[0] == [432, 432]


@pytest.mark.parametrize("r", DESIGNS[:4] + random_designs(3, 708)[1:], ids=lambda r: f"{r.a2:.2f}-{r.d4:.2f}-{r.a5:.2f}")
def test_flood_fill_finds_one_aspect_per_class(r):
    """n = 32: every class's certain cells form exactly one torus component, the four of equal size."""
    g = aspect_grid(r, 32)
    assert g.certain > 0.55
    assert all(len(s) == 1 for s in g.sizes), g.sizes
    assert len({s[0] for s in g.sizes}) == 1  # the shoulder flip maps the grid onto itself


def test_flood_fill_necks_thinner_than_the_grid_are_joined_by_certified_paths():
    """a2 a5 small against the scale of B: across u = d4 s5 + a5 = 0 the regions pass through
    necks with |B| <= a2 a5, below what a cell of width 2 pi / 32 certifies. The grid then sees
    two components per class; a certified path joins them, so each class is still one aspect."""
    r = Transpressor(0.7, 3.0, 0.2)
    g = aspect_grid(r, 32)
    assert all(len(s) == 2 for s in g.sizes), g.sizes
    for c, cells in enumerate(g.cells):
        a, b = g.centre(cells[0]), g.centre(cells[1])
        assert (aspect_class(r, np.stack([a, b])) == CLASSES[c]).all()
        assert find_path(r, a, b).status == "certified"
