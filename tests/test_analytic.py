import math

import numpy as np
import pytest
from conftest import random_designs
from families import vertical_poses, zaxis_poses
from oracle import match, multistart_solutions

from transpressor import Transpressor
from transpressor.ik.analytic import family_of, solve_analytic_pose
from transpressor.poses import as_pose_batch, paper_pose


def _family_cases(kind, n, seed):
    designs = random_designs(n, seed)
    cases = []
    for k, r in enumerate(designs):
        reach = r.a2 + r.d4 + r.a5
        T = (vertical_poses(1, seed + k, reach) if kind == "vertical" else zaxis_poses(1, seed + k, reach))[0]
        T[2, 3] += r.d1
        cases.append((r, as_pose_batch(T)[0][0]))
    return cases


@pytest.mark.parametrize("kind", ["vertical", "zaxis"])
def test_closed_form_equals_exact_solver_on_random_family_poses(kind):
    nonzero, counts = 0, set()
    for r, T in _family_cases(kind, 200, 300):
        assert family_of(T) == kind
        qa, ra, names, inf = solve_analytic_pose(r.table, T)
        e = r.ik(T, method="exact")
        assert inf == e.infinite
        assert len(qa) == e.count and match(qa, e.q, 1e-9).all()
        assert (ra <= 1e-12).all() and len(names) == len(qa) == len(set(map(tuple, np.round(qa, 9))))
        nonzero += len(qa) > 0
        counts.add(e.count)
    assert nonzero > 100
    # Sect. 3.5 says 0/4/8/12/16 for both families; on the z1 axis 4 and 12 never occur (docs/aspects.md).
    assert counts == ({0, 4, 8, 12, 16} if kind == "vertical" else {0, 8, 16}), counts


def _assert_equals_oracle(kind, n, seed):
    for k, (r, T) in enumerate(_family_cases(kind, n, seed)):
        qa, *_ = solve_analytic_pose(r.table, T)
        o = multistart_solutions(r, T, starts=2000, seed=k)
        assert match(o, qa).all() and match(qa, o).all()


@pytest.mark.parametrize("kind", ["vertical", "zaxis"])
def test_closed_form_equals_oracle(kind):
    _assert_equals_oracle(kind, 8, 400)


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["vertical", "zaxis"])
def test_closed_form_equals_oracle_full(kind):
    _assert_equals_oracle(kind, 200, 500)


def _triangle(a, b, c):
    A = math.acos((b * b + c * c - a * a) / (2 * b * c))
    B = math.acos((a * a + c * c - b * b) / (2 * a * c))
    return A, B, math.pi - A - B


def test_paper_pose_names_and_table1():
    r = Transpressor()
    res = r.ik(paper_pose(), method="analytic")
    assert res.count == 16 and len(set(res.config_names)) == 16
    z = math.sqrt(5)
    a0, b0, g0 = _triangle(r.d4, z + r.a5, r.a2)
    a1, b1, g1 = _triangle(r.d4, z - r.a5, r.a2)
    table1 = {
        "left, elbow up, no wrist flip": [0, math.pi / 2 - a0, math.pi / 2 - b0, 0, -math.pi / 2 - g0, 0],
        "right, elbow up, wrist flipped": [math.pi, math.pi / 2 - a1, math.pi / 2 - b1, 0, math.pi / 2 - g1, math.pi],
    }
    for name, th in table1.items():
        i = res.config_names.index(name)
        assert match(np.array(th)[None], res.q[i : i + 1], 1e-12)[0]
        assert res.residuals[i] <= 1e-12
    # Shoulder flip (Remark 1) swaps left/right and back/front. With Table 1's convention
    # (elbow up: theta2 = pi/2 - alpha), theta2 -> pi - theta2 also swaps elbow up/down.
    for i, name in enumerate(res.config_names):
        q = res.q[i]
        flip = np.array([q[0] + np.pi, np.pi - q[1], np.pi - q[2], q[3] + np.pi, q[4], q[5]])
        j = int(np.flatnonzero(match(res.q, flip[None], 1e-9))[0])
        swap = {"left": "right", "right": "left", "back": "front", "front": "back", "elbow up": "elbow down", "elbow down": "elbow up"}
        head, elbow, flip_name = name.split(", ")
        assert res.config_names[j] == f"{swap[head]}, {swap[elbow]}, {flip_name}"


def test_dispatch():
    r = Transpressor()
    generic = r.fk(np.array([0.1, 0.5, 0.9, 0.3, 0.7, 0.2]))
    with pytest.raises(ValueError, match="neither"):
        r.ik(generic, method="analytic")
    assert r.ik(generic).method == "exact"  # auto
    for T in [paper_pose(), *vertical_poses(5, 1), *zaxis_poses(5, 2)]:
        auto, exact = r.ik(T), r.ik(T, method="exact")
        assert auto.method == "analytic"
        assert auto.count == exact.count and match(auto.q, exact.q, 1e-9).all()
        assert len(auto.names) == auto.count


def test_vertical_pose_on_the_axis_is_a_continuum():
    r = Transpressor()
    T = np.eye(4)
    T[2, 3] = 3.0
    res = r.ik(T, method="analytic")
    assert res.infinite and res.count == 0 and r.ik(T, method="exact").infinite


def test_vertical_names_match_the_geometry_of_each_solution():
    """Sect. 3.3: wrist in/out has theta4 in {0, pi}; left/right has z4 = +-z1 (theta2 + theta3 = 0
    elbow down, pi elbow up); names are distinct within a pose."""
    seen = set()
    for r, T in _family_cases("vertical", 120, 700):
        qa, _ra, names, _inf = solve_analytic_pose(r.table, T)
        assert len(set(names)) == len(names)
        for q, name in zip(qa, names):
            head, shoulder, elbow = name.split(", ")
            seen.add(head)
            assert shoulder in ("shoulder front", "shoulder back") and elbow in ("elbow up", "elbow down")
            if head in ("wrist in", "wrist out"):
                assert min(abs(math.remainder(q[3], math.pi)), abs(math.remainder(q[3] - math.pi, math.pi))) < 1e-7
            else:
                assert head in ("left", "right")
                t23 = math.pi if elbow == "elbow up" else 0.0
                assert abs(math.remainder(q[1] + q[2] - t23, 2 * math.pi)) < 1e-7
    assert seen == {"wrist in", "wrist out", "left", "right"}
