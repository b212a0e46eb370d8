"""The solver's design envelope (docs/envelope.md): complete just inside every edge, refused with
the envelope stated just outside, and the issue's a5 = 7 reproduction."""

import importlib.util
import json
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner
from conftest import random_q
from oracle import match

from transpressor import Transpressor
from transpressor.cli import main
from transpressor.envelope import ENVELOPE, envelope_violation
from transpressor.urdf import generate_urdf

ROOT = Path(__file__).resolve().parents[1]

# issue 20: ik --a5 7 --matrix fk(q) printed 6 solutions; sampling with n = 2000 finds 8
Q_A5_7 = np.array([-0.95951, 1.69562, 1.63686, 2.55205, 1.28075, 2.52277])


def test_issue_a5_7_pose_has_all_8_iks():
    robot = Transpressor(a5=7.0)
    T = robot.fk(Q_A5_7)
    exact = robot.ik(T, method="exact")
    sampled = robot.ik(T, method="sampling", n=2000)
    assert sampled.count == 8  # the independent count (FK error 1e-14 each)
    assert exact.count == 8
    assert match(Q_A5_7[None], exact.q, 1e-9).all()
    assert match(sampled.q, exact.q, 1e-7).all() and match(exact.q, sampled.q, 1e-7).all()
    F = robot.fk(exact.q)
    assert np.max(np.abs(F - T)) < 1e-12


def test_issue_a5_7_on_the_command_line():
    T = Transpressor(a5=7.0).fk(Q_A5_7)
    out = CliRunner().invoke(main, ["ik", "--a5", "7", "--method", "exact", "--matrix", *[repr(float(v)) for v in T.ravel()]])
    assert out.exit_code == 0, out.output
    assert "8 solution(s)" in out.output


def _design(name, value, base=(1.5, 1.0, 0.3, 0.0)):
    """A design with ratio ``name`` set to ``value`` (d4 = 1), the other ratios inside (a2 != d4:
    equal link lengths are a separate defect, see docs/envelope.md)."""
    a2, d4, a5, d1 = base
    if name == "a2/d4":
        a2, a5 = value, 0.3
    elif name == "a5/(a2+d4)":
        a5 = value * (a2 + d4)
    elif name == "a5/d4":
        a2, a5 = 100.0, value  # a5/(a2+d4) stays small: the a5/d4 bound decides
    elif name == "|d1|/(a2+d4+a5)":
        d1 = -value * (a2 + d4 + a5)
    return a2, d4, a5, d1


EDGES = [(name, bound) for name, (lo, hi) in ENVELOPE.items() for bound in ((lo, hi) if lo > 0 else (hi,))]


@pytest.mark.parametrize("name, bound", EDGES, ids=[f"{n}={b:g}" for n, b in EDGES])
def test_just_inside_every_edge_the_solver_is_complete(name, bound):
    lo, hi = ENVELOPE[name]
    value = bound * (1.02 if bound == lo else 0.98)
    design = _design(name, value)
    assert envelope_violation(*design) is None
    robot = Transpressor(*design)
    q = random_q(150, 3)
    Ts = robot.fk(q)
    res = robot.ik_batch(Ts, method="exact")
    # Poses whose own q is within 1e-3 of a singularity (a fold: a near-double root, the other
    # issue's flags) are left out; they are rare (about 1 in 100 here) and not a matter of the design.
    c3, B = robot.det_factors(q)
    regular = (np.abs(c3) > 1e-3) & (np.abs(B) > 1e-3 * (design[0] + design[1] + design[2]))
    assert regular.sum() >= 140
    missing = [i for i in np.flatnonzero(regular) if not match(q[i : i + 1], res[i].q, 1e-6).all()]
    assert missing == [], (design, missing)
    for i in range(6):  # against the sampling baseline with a fine circle: nothing it finds is missing
        sampled = robot.ik(Ts[i], method="sampling", n=3000)
        assert match(sampled.q, res[i].q, 1e-6).all(), (design, i)


@pytest.mark.parametrize("name, bound", EDGES, ids=[f"{n}={b:g}" for n, b in EDGES])
def test_just_outside_every_edge_the_design_is_refused(name, bound, tmp_path):
    lo, hi = ENVELOPE[name]
    value = bound * (0.95 if bound == lo else 1.05)
    a2, d4, a5, d1 = _design(name, value)
    with pytest.raises(ValueError, match=rf"^{name.replace('|', '[|]').replace('(', '[(]').replace(')', '[)]').replace('+', '[+]')} = \S+ is outside the solver's envelope .*\(docs/envelope.md\)$"):
        Transpressor(a2, d4, a5, d1)
    out = CliRunner().invoke(main, ["info", "--a2", repr(a2), "--d4", repr(d4), "--a5", repr(a5), "--d1", repr(d1)])
    assert out.exit_code == 2
    line = [ln for ln in out.output.splitlines() if "Error" in ln]
    assert len(line) == 1 and "outside the solver's envelope" in line[0] and "--" in line[0], out.output
    urdf = tmp_path / "outside.urdf"
    urdf.write_text(generate_urdf(a2, d4, a5, d1))
    with pytest.raises(ValueError, match="outside the solver's envelope"):
        Transpressor.from_urdf(str(urdf))


@pytest.mark.parametrize("a2", [1e-320, 1e-12, 0.5e-6])
def test_vanishing_links_are_refused(a2):
    with pytest.raises(ValueError, match="a2/d4 = .* is outside the solver's envelope"):
        Transpressor(a2=a2)


def test_the_issue_table_designs_inside_are_complete_and_outside_refused():
    for a2, d4, a5 in [(3, 2, 14.0), (3, 2, 20.0), (3, 2, 50.0), (3, 2, 100.0), (3, 1e-5, 0.5), (3, 1e-6, 0.5), (3, 2, 1e-20), (1e-12, 2, 0.5)]:
        why = envelope_violation(a2, d4, a5)
        if why is not None:
            with pytest.raises(ValueError, match="outside the solver's envelope"):
                Transpressor(a2, d4, a5)
            continue
        robot = Transpressor(a2, d4, a5)
        q = random_q(100, 1)
        res = robot.ik_batch(robot.fk(q), method="exact")
        assert all(match(q[i : i + 1], res[i].q, 1e-6).all() for i in range(len(q))), (a2, d4, a5)


def test_the_measured_sweep_is_complete_inside_and_the_docs_are_generated_from_it():
    summary = json.loads((ROOT / "docs" / "envelope.json").read_text())
    assert {k: tuple(v) for k, v in summary["envelope"].items()} == ENVELOPE  # the refusals use what was measured
    # a2 = d4 exactly is the equal-length defect of issue 25 (a few poses in 2000), counted apart
    inside = [r for r in summary["rows"] if r["inside"] and r["a2"] != r["d4"]]
    assert len(inside) >= 100 and all(r["missing"] == 0 and r["errors"] == 0 for r in inside)
    assert summary["missing_inside"] == summary["errors_inside"] == 0
    assert all((envelope_violation(r["a2"], r["d4"], r["a5"], r["d1"]) is None) == r["inside"] for r in summary["rows"])
    spec = importlib.util.spec_from_file_location("envelope_bench", ROOT / "benchmarks" / "envelope.py")
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)
    doc = (ROOT / "docs" / "envelope.md").read_text()
    assert bench.BEGIN + "\n" + bench.render(summary) + "\n" + bench.END in doc
