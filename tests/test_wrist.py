import numpy as np
from conftest import random_designs, random_q

from transpressor import Transpressor
from transpressor.ik.wrist import wrist_angles


def _check(r, q):
    fr = r.frames(q)
    t = np.array(wrist_angles(fr[3], fr[6], r.d4, r.a5))
    d = np.abs(np.mod(t - q[3:] + np.pi, 2 * np.pi) - np.pi)
    assert d.max() < 1e-9, (q, t)


def test_wrist_recovers_angles_on_random_configurations():
    for r in [Transpressor(), *random_designs(5, 51)]:
        for q in random_q(300, 52):
            _check(r, q)


def test_wrist_at_theta5_zero_and_pi():
    # Axes 4 and 6 are parallel there (offset a5): the extraction must not degrade.
    r = Transpressor()
    for q in random_q(100, 53):
        for t5 in (0.0, np.pi, 1e-12, np.pi - 1e-12):
            qq = q.copy()
            qq[4] = t5
            _check(r, qq)


def test_wrist_cosines_are_those_of_the_returned_angles():
    """The IK kernel reuses them in its verifying forward kinematics: they must be libm's
    cos/sin of the very angles returned (as math's are), not merely close."""
    import math

    from transpressor.ik.wrist import wrist_angles_cs

    r = Transpressor()
    for q in random_q(300, 54):
        fr = r.frames(q)
        t4, t5, t6, c4, s4, c5, s5 = wrist_angles_cs(fr[3], fr[6], r.d4, r.a5)
        assert (t4, t5, t6) == wrist_angles(fr[3], fr[6], r.d4, r.a5)
        assert (c4, s4, c5, s5) == (math.cos(t4), math.sin(t4), math.cos(t5), math.sin(t5))
