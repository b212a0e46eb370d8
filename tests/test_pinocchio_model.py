import numpy as np
import pinocchio as pin
from conftest import random_designs, random_q

from transpressor import Transpressor
from transpressor.pinocchio_model import frame_placements


def test_pinocchio_fk_equals_dh_fk_default_and_random_designs():
    worst = 0.0
    for r in [Transpressor(), *random_designs(20, 11)]:
        q = random_q(1000, 5)
        err = np.max(np.abs(frame_placements(r.model(), q) - r.fk(q)))
        worst = max(worst, err)
    assert worst < 1e-12, worst


def _fd_jacobian(r, q, h=1e-6):
    J = np.zeros((6, 6))
    for i in range(6):
        dq = np.zeros(6)
        dq[i] = h
        Tp, Tm = r.fk(q + dq), r.fk(q - dq)
        J[:3, i] = (Tp[:3, 3] - Tm[:3, 3]) / (2 * h)
        W = (Tp[:3, :3] - Tm[:3, :3]) / (2 * h) @ r.fk(q)[:3, :3].T  # skew(omega)
        J[3:, i] = [W[2, 1], W[0, 2], W[1, 0]]
    return J


def test_pinocchio_jacobian_matches_finite_differences_of_dh_fk():
    for r in [Transpressor(), *random_designs(5, 12)]:
        for q in random_q(20, 6):
            np.testing.assert_allclose(r.jacobian(q), _fd_jacobian(r, q), atol=1e-7)


def test_analytic_geometric_jacobian_matches_pinocchio():
    from transpressor.dh import jacobian

    for r in [Transpressor(), *random_designs(5, 13)]:
        q = random_q(200, 7)
        np.testing.assert_allclose(jacobian(q, r.table), r.jacobian(q), atol=1e-12)


def test_model_structure():
    r = Transpressor()
    m = r.model()
    assert m.model.nq == 6 and m.model.nv == 6
    assert [m.model.names[i] for i in range(1, 7)] == [f"joint{i}" for i in range(1, 7)]
    for i in range(1, 7):
        assert m.model.joints[i].shortname() == "JointModelRZ"
    assert m.model.frames[m.tool_frame].name == "tool0"
    assert m.visual.ngeoms >= 10 and m.collision.ngeoms >= 10
    assert r.model() is r.model()  # cached
    # Zero URDF angle = zero DH angle: the home pose agrees.
    data = m.data()
    pin.framesForwardKinematics(m.model, data, np.zeros(6))
    np.testing.assert_allclose(data.oMf[m.tool_frame].homogeneous, r.fk(np.zeros(6)), atol=1e-14)
