"""Any length unit: the solver runs on the arm in its own unit (ik.batch.length_unit), so one design
at scales 1e-3, 1, 1e3, 1e4 gives the same IKS, and FK(IK(T)) = T relative to the arm's size."""

import numpy as np
import pytest
from click.testing import CliRunner
from conftest import random_q
from oracle import match

from transpressor import Transpressor
from transpressor.cli import main
from transpressor.dh import dh_table
from transpressor.ik import solve_arrays
from transpressor.ik.batch import length_unit
from transpressor.poses import paper_pose

SCALES = (1e-3, 1.0, 1e3, 1e4)
DESIGN = (3.0, 2.0, 0.5, 0.7)


def _scaled(T, s):
    T = np.array(T, dtype=float)
    T[..., :3, 3] *= s
    return T


def _same_sets(a, b, tol=1e-12):
    """Same rows up to wrapping (the order may differ where two rows tie)."""
    return len(a) == len(b) and match(a, b, tol).all() and match(b, a, tol).all()


def test_length_unit_is_a_power_of_16_near_the_size():
    for s in (1e-300, 1e-3, 1.0, 5.5, 16.0, 1e3, 1e300):
        ell = length_unit(dh_table(*[s * v for v in DESIGN]))
        size = s * sum(DESIGN)
        assert 1.0 <= size / ell < 16.0 and np.log2(ell) % 4 == 0
    assert length_unit(Transpressor(*DESIGN).table) == 1.0  # arms of size 1..16: solved as given


@pytest.mark.parametrize("method", ["exact", "sampling", "auto"])
def test_one_design_at_four_scales_gives_the_same_iks(method):
    q = random_q(40, 7)
    ref = None
    for s in SCALES:
        r = Transpressor(*[s * v for v in DESIGN])
        Ts = r.fk(q)
        assert np.allclose(Ts[:, :3, :3], Transpressor(*DESIGN).fk(q)[:, :3, :3])
        batch = r.ik_batch(Ts, method=method)
        sols = [batch[i].q for i in range(len(q))]
        for i, Q in enumerate(sols):
            assert match(q[i : i + 1], Q, 1e-9).all(), (s, i)  # the pose's own q is among them
            F = r.fk(Q)
            size = s * sum(DESIGN)
            assert np.max(np.linalg.norm(F[:, :3, 3] - Ts[i, :3, 3], axis=1)) / size < 1e-12
            assert np.max(np.abs(F[:, :3, :3] - Ts[i, :3, :3])) < 1e-12
            assert np.all(batch[i].residuals <= 1e-12)
        # the single call is the batch call with N = 1, at every scale
        one = r.ik(Ts[3], method=method)
        assert np.array_equal(one.q, batch[3].q) and np.array_equal(one.residuals, batch[3].residuals)
        if ref is None:
            ref = sols
        else:
            assert all(_same_sets(a, b) for a, b in zip(ref, sols)), s


def test_closed_forms_solve_arrays_ik_iter_and_limits_at_every_scale():
    ref = None
    for s in SCALES:
        r = Transpressor(*[s * v for v in DESIGN[:3]])  # d1 = 0: the paper's z1-axis family
        T = _scaled(paper_pose(np.sqrt(5.0)), s)
        closed = r.ik(T, method="analytic")
        assert closed.count == 16 and closed.config_names is not None
        exact = r.ik(T, method="exact")
        assert _same_sets(closed.q, exact.q, 1e-9)
        Ts = r.fk(random_q(20, 3))
        qa, ra, cnt, _ = solve_arrays(r.table, Ts, "exact")
        streamed = np.concatenate([b.count for b in r.ik_iter(Ts, chunk=7)])
        assert np.array_equal(cnt, streamed) and np.all(ra <= 1e-12)
        lim = np.array([[-np.pi, np.pi]] * 6)
        lim[[3, 5]] = [-2 * np.pi, 2 * np.pi]
        limited = r.ik(T, limits=lim, lifts=True)
        got = (closed.q, qa, cnt, limited.q)
        if ref is None:
            ref = got
        else:
            assert _same_sets(ref[0], got[0]) and _same_sets(ref[1], got[1]) and np.array_equal(ref[2], got[2])
            assert _same_sets(ref[3], got[3])


def test_a_cell_with_tool_and_base_in_millimetres():
    from transpressor.poses import pose_from_xyz_rpy

    q = random_q(15, 11)
    ref = None
    for s in (1.0, 1e3):
        tool = _scaled(pose_from_xyz_rpy([0.05, 0.01, 0.2], [0.1, 0.2, 0.3]), s)
        base = _scaled(pose_from_xyz_rpy([1.0, 0.5, 0.3], [0, 0, np.pi / 2]), s)
        r = Transpressor(*[s * v for v in DESIGN], tool=tool, base=base)
        Ts = r.fk(q)
        res = r.ik_batch(Ts)
        for i in range(len(q)):
            assert match(q[i : i + 1], res[i].q, 1e-9).all()
            assert np.all(res[i].residuals <= 1e-12), (s, res[i].residuals)  # in the solver's unit
        if ref is None:
            ref = [x.q for x in res]
        else:
            assert all(_same_sets(a, x.q) for a, x in zip(ref, res))


@pytest.fixture(scope="module")
def mm_urdf(tmp_path_factory):
    path = tmp_path_factory.mktemp("mm") / "arm_mm.urdf"
    path.write_text(Transpressor(3000.0, 2000.0, 500.0, 700.0).urdf())
    return path


def test_a_millimetre_urdf_through_from_urdf(mm_urdf):
    r = Transpressor.from_urdf(str(mm_urdf))
    assert np.allclose(r.params, (3000.0, 2000.0, 500.0, 700.0), rtol=1e-12, atol=1e-9)
    m = Transpressor(*DESIGN)
    q = random_q(20, 5)
    Ts = r.fk(q)
    for i, res in enumerate(r.ik_batch(Ts)):
        assert match(q[i : i + 1], res.q, 1e-9).all()
        assert _same_sets(res.q, m.ik(_scaled(Ts[i], 1e-3)).q, 1e-9)


def test_a_millimetre_urdf_on_the_command_line(mm_urdf):
    out = CliRunner().invoke(main, ["ik", "--urdf", str(mm_urdf), "--paper-pose", str(1000 * np.sqrt(5.0) + 700)])
    assert out.exit_code == 0, out.output
    assert "16 solution(s)" in out.output and "Error" not in out.output
