import numpy as np
from conftest import random_q

from transpressor import Transpressor
from transpressor.singularity import aspect_class, class_index, det_scale, near_singular


def test_classes_are_the_signs_of_the_two_factors():
    r = Transpressor()
    q = random_q(500, 91)
    c3, b = r.det_factors(q)
    np.testing.assert_array_equal(aspect_class(r, q), np.column_stack([np.sign(c3), np.sign(b)]))
    assert np.all(np.abs(b) <= det_scale(r))


def test_near_singular_configurations_are_flagged():
    r = Transpressor()
    q = random_q(50, 92)
    q[:25, 2] = np.pi / 2 + 1e-12  # c3 ~ 0
    flags = near_singular(r, q)
    assert flags[:25].all() and not flags[25:].any()


def test_class_index_orders_classes():
    idx, keys = class_index(np.array([[-1, -1], [1, 1], [1, -1], [1, 1]]))
    assert keys == [(1, 1), (1, -1), (-1, -1)]
    assert idx.tolist() == [2, 0, 1, 0]
