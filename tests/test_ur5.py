import numpy as np

from transpressor.pinocchio_model import frame_placements
from transpressor.ur5 import all_ik, det_j, sign_preserving_path, ur5_models, ur5_test_poses


def test_ur5_loads_through_the_same_pinocchio_layer():
    m = ur5_models()
    assert m.model.nq == 6 and m.model.frames[m.tool_frame].name == "tool0"
    assert m.visual.ngeoms > 0


def test_ur5_all_iks_and_no_sign_preserving_change_of_solution():
    m = ur5_models()
    T = ur5_test_poses(2, seed=5)[1]  # a pose with all 8 UR5 solutions
    q = all_ik(m, T, starts=200)
    assert len(q) == 8
    P = frame_placements(m, q)
    assert np.max(np.abs(P - T)) < 1e-9
    signs = np.sign(det_j(m, q))
    assert (signs > 0).sum() == (signs < 0).sum()  # half the IKS in each sign
    pos = np.flatnonzero(signs > 0)
    # The UR5 is non-cuspidal: IKS of one sign sit in different aspects.
    assert sign_preserving_path(m, q[pos[0]], q[pos[1]]) is None
