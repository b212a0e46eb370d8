"""Edges of the exact solver: buffers at their proven worst case (issue 25, "Equal link lengths
crash the exact solver"), flags on near-double and incomplete results."""

import numpy as np
import pytest
from oracle import match, multistart_solutions

from transpressor import Transpressor, dh
from transpressor.ik.circle import N_SAMPLES, SAMPLE_TO_POLY
from transpressor.ik.exact import continuum_status
from transpressor.ik.roots import real_roots, real_roots_recursive, roots_capacity
from transpressor.poses import paper_pose

# Issue 25: design a2 = d4 at the paper's pose family p_Ez = 0.501 turned by 0.3 rad about z
# (the derivative recursion wrote 23 values into a buffer of 2 n + 2 = 22), and a5 >= 14 on
# the default arm (random poses fk(q) that hit the same overflow).
EQUAL_LENGTHS = (Transpressor(2, 2, 0.5), paper_pose(0.501, 0.3))
LONG_WRIST_Q = [
    (14.0, [-1.984215273223664, 2.425315131218672, 2.4940453263882354, 1.687414734904645, 2.4248789914657065, -1.241659654666012]),
    (14.0, [-2.6130293386986336, 0.6663830010558089, 1.0747204630877336, -1.1254551408282207, 2.610383642666955, -2.1706646115733585]),
]


def _tangency(robot, T):
    """The exact solver's polynomial and its noise (as exact.solve_pose_exact builds them)."""
    m = N_SAMPLES
    samples, mags = np.empty(m), np.empty(m)
    jmax, decided, _inf, _ratio = continuum_status(np.ascontiguousarray(T), robot.table, samples, mags)
    assert not decided
    shift = (jmax - m // 2 + np.arange(m)) % m
    return SAMPLE_TO_POLY @ samples[shift], np.abs(SAMPLE_TO_POLY) @ mags[shift]


def test_recursion_writes_more_than_2n_plus_2_values_at_equal_lengths():
    # The reproduction at the level of the root finder: the recursion's answer on this
    # polynomial has more than the 2 n + 2 = 22 values of the old buffer (each a root or a
    # critical point at rounding level), within the proven bound.
    c, noise = _tangency(*EQUAL_LENGTHS)
    out = np.empty(roots_capacity(len(c) - 1))
    nr = real_roots_recursive(c, out, noise)
    assert 2 * len(c) < nr <= roots_capacity(len(c) - 1)
    x = out[:nr]
    assert np.all(np.diff(x) > 0)
    v = np.abs(np.polynomial.polynomial.polyval(x, c))
    scale = np.polynomial.polynomial.polyval(np.abs(x), np.abs(c) + noise)
    assert np.all(v <= 1e-6 * scale)
    nf = real_roots(c, out, noise)
    assert nf >= 1


def test_a_too_small_roots_buffer_is_an_internal_error_not_a_memory_overwrite():
    c = np.polynomial.polynomial.polyfromroots([1.0, 2.0, 3.0])
    with pytest.raises(ValueError, match="internal"):
        real_roots(c, np.empty(2 * len(c) - 1), np.zeros_like(c))
    with pytest.raises(ValueError, match="internal"):
        real_roots_recursive(c, np.empty(6), np.zeros_like(c))


def _check_solutions(robot, T, res):
    assert res.count > 0 and not res.infinite
    assert res.residuals.max() <= 1e-12
    for q in res.q:
        assert np.abs(robot.fk(q) - T).max() <= 1e-9
    # Complete: the independent multi-start Newton oracle finds nothing the solver misses.
    oracle = multistart_solutions(robot, T, starts=1500, seed=3)
    assert np.all(match(oracle, res.q)), (oracle, res.q)


def test_equal_lengths_pose_of_the_issue_is_solved_single_and_batch():
    robot, T = EQUAL_LENGTHS
    res = robot.ik(T, method="exact")
    _check_solutions(robot, T, res)
    batch = robot.ik_batch(np.stack([T, T]), method="exact")
    assert list(batch.count) == [res.count, res.count]
    assert np.array_equal(batch[0].q, res.q)


@pytest.mark.parametrize("a5,q", LONG_WRIST_Q)
def test_long_wrist_poses_are_solved(a5, q):
    # a5 = 14 (a5/(a2+d4) = 2.8) is outside the solver's measured envelope (docs/envelope.md):
    # refused there; the poses are still solved on the bare DH table (the buffer bound at stake).
    with pytest.raises(ValueError, match="outside the solver's envelope"):
        Transpressor(a5=a5)
    robot = Transpressor(a5=1.0)
    object.__setattr__(robot, "a5", a5)
    table = dh.dh_table(robot.a2, robot.d4, a5, robot.d1)
    table.flags.writeable = False  # as Transpressor's own table: a writable one makes numba compile new kernel versions
    object.__setattr__(robot, "table", table)
    T = robot.fk(np.array(q))
    res = robot.ik(T, method="exact")
    _check_solutions(robot, T, res)
    assert match(np.array([q]), res.q).all()


# --- Counts near folds: the runtime check of Theorem 3 (transpressor.ik.multiplicity) -------

import collections
import json

from click.testing import CliRunner
from families import near_fold_poses

from transpressor.cli import main
from transpressor.determinant import det_jacobian
from transpressor.ik import batch as ik_batch_module


def _theorem3_holds(res) -> bool:
    """k rows in each of the four aspects, none near-singular (independent of the solver's flag)."""
    per = collections.Counter(res.aspects.tolist())
    return -1 not in per and len({per.get(k, 0) for k in range(4)}) == 1


def _named_rows(res):
    return sorted({i for p in res.near_double_pairs for i in p} | set(np.flatnonzero(res.multiplicity > 1).tolist()))


def _det_scale(robot):
    return robot.a2 * (robot.a2 + robot.d4 + robot.a5) ** 2


# Issue 25's examples: near-fold poses (FK of a joint vector on det J = 0, moved off by
# 1e-13..1e-6) where the solver returns 7 IKS on design (3, 2, .5, 0) and 7 / 6 on (3, 2, .5, 2).
NEAR_FOLD_CASES = [((3, 2, 0.5, 0), 230, 7), ((3, 2, 0.5, 0), 2, 6), ((3, 2, 0.5, 2), 3974, 7), ((3, 2, 0.5, 2), 36, 6)]


@pytest.mark.parametrize("design,index,count", NEAR_FOLD_CASES)
def test_counts_not_4k_near_folds_are_flagged_with_the_rows_named(design, index, count):
    robot = Transpressor(*design)
    T = near_fold_poses(index + 1, 1, robot)[index]
    res = robot.ik(T, method="exact")
    assert res.count == count and not _theorem3_holds(res)
    assert res.near_singular
    named = _named_rows(res)
    assert named
    # Independent check: the rows named are the ones next to det J = 0 (closed form det J), the
    # others are regular; a near-double pair is two rows within 1e-3.
    det = np.abs(det_jacobian(robot.a2, robot.d4, robot.a5, res.q)) / _det_scale(robot)
    assert det[named].max() <= 1e-3 and np.delete(det, named).min() > 1e-3
    for i, j in res.near_double_pairs:
        assert np.abs(np.angle(np.exp(1j * (res.q[i] - res.q[j])))).max() <= 1e-3
    # The same through the batch (single = batch with N = 1) and in the JSON and the table.
    b = robot.ik_batch(T[None], method="exact")
    assert b.near_singular.tolist() == [True]
    assert np.array_equal(b.multiplicity, res.multiplicity) and np.array_equal(b.partner, res.partner)
    rec = res.to_dict()
    assert rec["near_singular"] is True
    assert [s["multiplicity"] for s in rec["solutions"]] == res.multiplicity.tolist()
    assert [s["partner"] for s in rec["solutions"]] == [None if p < 0 else int(p) for p in res.partner]
    table = res.table()
    assert "warning: near a fold" in table and "<- " in table


def test_every_count_not_4k_near_folds_is_flagged():
    # 10^4 near-fold poses of 3 designs (incl. a2 = d4): every result that breaks Theorem 3
    # (checked here from the labels) is flagged. On (3, 2, .5, d1) the rows are named too; on
    # a2 = d4, c3 = 0 puts p4 on the z1 axis, next to an axis continuum (the oracle finds
    # hundreds of solutions there): flagged, with no near-double row to name.
    for design, seed, min_named in (((3, 2, 0.5, 0), 11, 0.99), ((3, 2, 0.5, 2), 12, 0.99), ((2, 2, 0.5, 0), 13, 0.5)):
        robot = Transpressor(*design)
        b = robot.ik_batch(near_fold_poses(3400, seed, robot), method="exact")
        broken = named = 0
        for res in b:
            if not _theorem3_holds(res):
                broken += 1
                assert res.near_singular
                named += bool(_named_rows(res))
        assert broken > 300  # the poses do reach the folds
        assert named >= min_named * broken, (design, named, broken)


def test_generic_poses_are_rarely_flagged_and_regular_ones_never_named_wrongly():
    robot = Transpressor()
    rng = np.random.default_rng(21)
    b = robot.ik_batch(robot.fk(rng.uniform(-np.pi, np.pi, (5000, 6))))
    assert b.near_singular.sum() <= 10
    assert np.all(b.multiplicity[~np.repeat(b.near_singular, b.count)] == 1)


def test_the_merge_step_marks_the_merged_row_as_a_multiple_solution():
    # q = 0 at p_E = (a2 + a5, 0, d1 + d4) is a singular solution of higher order: the root
    # finder reports a cluster around it that the merge step makes one row; that row says so.
    robot = Transpressor()
    T = robot.fk(np.zeros(6))
    res = robot.ik(T, method="exact")
    i = int(np.argmin(np.abs(np.angle(np.exp(1j * res.q))).max(axis=1)))
    assert np.abs(res.q[i]).max() <= 1e-3
    assert res.multiplicity[i] >= 2 and res.near_singular
    assert abs(det_jacobian(robot.a2, robot.d4, robot.a5, res.q[i])) <= 1e-6


# --- Silent degradation: complete=False on the sampling method ------------------------------


def test_sampling_says_it_is_not_complete():
    robot = Transpressor()
    T = paper_pose(2.236)
    samp, exact = robot.ik(T, method="sampling"), robot.ik(T, method="exact")
    assert samp.count < exact.count == 16  # the issue's reproduction: 8 of the 16
    assert samp.complete is False and exact.complete is True and robot.ik(T).complete is True
    assert robot.ik_batch(T[None], method="sampling").complete is False
    assert robot.ik_batch(T[None]).complete is True
    assert samp.to_dict()["complete"] is False and exact.to_dict()["complete"] is True
    assert "not complete" in samp.table() and "not complete" not in exact.table()


def test_cli_ik_sampling_warns_and_json_says_incomplete():
    runner = CliRunner()
    out = runner.invoke(main, ["ik", "--paper-pose", "2.236", "--method", "sampling"])
    assert out.exit_code == 0, out.output
    assert "warning: method sampling is not complete" in out.output
    out = runner.invoke(main, ["ik", "--paper-pose", "2.236", "--method", "sampling", "--json"])
    data = json.loads(out.output)
    assert data["poses"][0]["complete"] is False
    assert all("multiplicity" in s and "partner" in s for s in data["poses"][0]["solutions"])
    out = runner.invoke(main, ["ik", "--paper-pose", "2.236", "--json"])
    rec = json.loads(out.output)["poses"][0]
    assert rec["complete"] is True and rec["near_singular"] is False
    assert [s["multiplicity"] for s in rec["solutions"]] == [1] * 16


# --- Internal errors are never user errors -------------------------------------------------


def test_a_kernel_failure_is_an_internal_error_in_the_api_and_the_cli(monkeypatch):
    def broken(*args):
        raise ValueError("cannot assign slice of shape (23,) from input of shape (22,)")

    monkeypatch.setattr(ik_batch_module, "_chunk_kernel", broken)
    with pytest.raises(ik_batch_module.IKInternalError, match="internal error in the IK solver"):
        Transpressor().ik(paper_pose())
    out = CliRunner().invoke(main, ["ik", "--paper-pose", "2.236"])
    assert out.exit_code == 1
    assert "internal error in the IK solver" in out.output and "internal error: IKInternalError" in out.output
    assert not out.output.startswith("Error:")  # a bug is never dressed as a user error


# --- Buffers at their bound, and the fuzz (benchmarks/fuzz.py) -----------------------------

import importlib.util
from pathlib import Path

from transpressor.ik.analytic import MAX_CLOSED


def test_closed_forms_fill_max_closed_exactly_and_agree_with_the_exact_solver():
    # The paper's pose (z1 axis) and a vertical pose with 16 IKS: every candidate slot is used.
    robot = Transpressor()
    for T in (paper_pose(), _vertical16(robot)):
        auto, exact = robot.ik(T), robot.ik(T, method="exact")
        assert auto.method == "analytic" and auto.count == MAX_CLOSED == 16
        assert match(auto.q, exact.q).all() and match(exact.q, auto.q).all()


def _vertical16(robot):
    # z_E = z1 at rho_E = 1.8, p_Ez = 0 of the default arm: 16 IKS (counts.vertical_count).
    from transpressor.counts import vertical_count

    T = np.eye(4)
    T[:3, 3] = [1.8, 0.0, 0.0]
    assert vertical_count(robot, 1.8, 0.0) == 16
    return T


def _fuzz():
    path = Path(__file__).resolve().parents[1] / "benchmarks" / "fuzz.py"
    spec = importlib.util.spec_from_file_location("fuzz", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _assert_clean(out):
    stats = out["stats"]
    for kind, s in stats.items():
        assert s["exceptions"] == 0, kind
        assert s["bad_rows"] == 0, kind
        assert s["unflagged"] == 0, kind


def test_fuzz_equal_lengths_and_family_borders():
    # A few thousand poses: 6 designs (a2 = d4, FANUC-like, a5 = d4, a2 = a5, all equal, d1 = 0)
    # x 8 kinds (z1 axis, its borders, near it, vertical, its borders, near it, near folds,
    # generic); exact on all, auto on a quarter; FK of every row checked.
    _assert_clean(_fuzz().run(4800, seed=1, chunk=100, verbose=False))


@pytest.mark.slow
def test_fuzz_large():
    _assert_clean(_fuzz().run(200_000, seed=2, chunk=4096, verbose=False))


def test_issue_26_ten_iks_at_the_tracked_fold_are_flagged():
    # ISSUE_26: track(LinearMove(fk(qa), fk(qb))) met 10 IKS at s = 0.3380142212 (Theorem 3 rules
    # it out). At s = 0.33801422119 the solver returns 10; in a window of 1e-10 around the fold
    # many non-4k counts come back: every one is flagged, with its near-double rows named.
    from transpressor.motion import LinearMove

    robot = Transpressor()
    qa, qb = np.array((0, -0.8, 1.1, 0.4, -1, 0.2)), np.array((1.2, -0.7, 1, 0.6, -0.9, 0.5))
    path = LinearMove(robot.fk(qa), robot.fk(qb))
    res = robot.ik(path.poses(np.array([0.33801422119]))[0])
    if res.count % 4:
        assert res.near_singular and _named_rows(res)
    b = robot.ik_batch(path.poses(0.3380142212 + np.linspace(-1e-10, 1e-10, 401)))
    bad = np.array([not _theorem3_holds(r) for r in b])
    assert bad.sum() > 0
    assert b.near_singular[bad].all()
    assert all(_named_rows(b[int(i)]) for i in np.flatnonzero(bad))
    det = np.abs(det_jacobian(robot.a2, robot.d4, robot.a5, b.q)) / _det_scale(robot)
    named = np.zeros(len(b.q), dtype=bool)
    for i in np.flatnonzero(bad):
        lo = b.offsets[i]
        named[[lo + k for k in _named_rows(b[int(i)])]] = True
    assert det[named].max() <= 1e-3


def test_closed_form_coinciding_rows_on_a_border_say_so():
    # On a vertical-family count border (a triangle equality of counts.vertical_subfamilies) the
    # closed form finds coinciding candidates and keeps them once: those rows say how many they
    # stand for (then the multiplicities add up to 4k, as Theorem 3 counts them in the limit), the
    # rows are singular (det J), and the pose is flagged; 1e-3 off the border nothing is merged.
    robot = Transpressor()
    a2, d4, a5 = robot.a2, robot.d4, robot.a5
    h = 0.3
    borders = (
        np.sqrt((a2 + d4) ** 2 - h * h) - a5,
        np.sqrt((a2 - d4) ** 2 - h * h) + a5,
        a2 * np.sqrt(1 - ((h - d4) / a2) ** 2) + a5,
        abs(a2 * np.sqrt(1 - ((h + d4) / a2) ** 2) - a5),
    )
    for rho in borders:
        T = np.eye(4)
        T[:3, 3] = [rho, 0.0, h]
        res = robot.ik(T)
        assert res.method == "analytic" and res.count > 0
        i = np.flatnonzero(res.multiplicity > 1)
        assert len(i) and res.near_singular
        assert int(res.multiplicity.sum()) % 4 == 0
        assert np.abs(det_jacobian(a2, d4, a5, res.q[i])).max() <= 1e-6
        T[0, 3] = rho + 1e-3
        off = robot.ik(T)
        assert (off.multiplicity == 1).all() and off.count % 4 == 0
