"""A joint whose every tendon ends at the round-off of its own tension is slack (not a defined angle).

Found by the MuJoCo cross-check: paper-4, k = 2 N/mm, T0 = 0.5 N, displacements (1, -1, -1, -1, -2, -2, -2, -2)
mm: the distal tendons pay out, tendon 0 pulls in until it too goes slack, and the minimum is the flat valley
of a manipulator with no taut tendon. The solve used to return status 0 with tendon 3 at 1.6e-16 N (a
tension made of round-off, 8 ulps of its 2.5 N terms) and angles "defined" by it.
"""

import numpy as np
import pytest

import vnlkit
from vnlkit import Status


def _m():
    m = vnlkit.load("paper-4")
    return m.replace(tendon_stiffnesses=np.full(m.n_tendons, 2e3), tendon_pretensions=np.full(m.n_tendons, 0.5))


@pytest.mark.parametrize("kernel", ["auto", "numpy"])
def test_a_round_off_tension_is_slack(kernel):
    m = _m()
    D = np.array([1, -1, -1, -1, -2, -2, -2, -2]) * 1e-3
    ok = np.array([0.5, -0.5, 0.0, 0.0, 0.2, 0.0, -0.5, 0.0]) * 1e-3  # a taut row beside it, computed as before
    res = vnlkit.solve_displacements(m, np.stack([D, ok]), kernel=kernel)
    assert res.status.tolist() == [Status.SLACK_JOINT, Status.OK]
    assert (res.tensions[0] == 0).all() and res.slack[0].all()
    assert np.isnan(res.joint_angles[0]).all() and np.isnan(res.tip_pose[0]).all()
    ref = vnlkit.solve_displacements(m, ok, kernel=kernel)
    np.testing.assert_array_equal(res.joint_angles[1], ref.joint_angles)
    # the floor is far below any tension a user means: 64 eps (T0 + k (|delta| + L)) ~ 4e-12 N here
    T = vnlkit.solve_displacements(m, ok).tensions
    assert (T[T > 0] > 1e-3).all()
