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


@pytest.mark.parametrize("kernel", ["auto", "numpy"])
def test_a_round_off_slack_row_is_undefined_in_every_output(kernel):
    # the same valley as one row (0-d status), and beside a taut row under a zero loads object (no loads) and under
    # a 1e-13 N tip force (loads above the floppy joints: the whole row undefined, its tensions too); what is read
    # from the angles (every disk pose, contact loads) is undefined with them, and the taut row is its
    # own solve under the same loads
    m = _m()
    D = np.array([1, -1, -1, -1, -2, -2, -2, -2]) * 1e-3
    ok = np.array([0.5, -0.5, 0.0, 0.0, 0.2, 0.0, -0.5, 0.0]) * 1e-3
    one = vnlkit.solve_displacements(m, D, kernel=kernel)
    assert one.status.shape == () and int(one.status) == Status.SLACK_JOINT
    assert one.joint_angles.shape == (8,) and one.tensions.shape == one.slack.shape == (8,)
    assert (one.tensions == 0).all() and one.slack.all() and np.isnan(one.joint_angles).all()
    every = "[0, 1, 2, 3, 4, 5, 6, 7]"
    assert one.errors() == [((), f"joint 1 is slack: every tendon crossing it ({every}) went slack (tendons {every} "
                                 f"carry 0 N), so its angle is undefined (NaN)")]
    assert vnlkit.solve_displacements(m, np.stack([D, D * 0]), kernel=kernel).errors()[0][0] == (0,)
    assert np.isnan(one.contact_forces).all() and np.isnan(one.tip_pose).all()
    assert np.isnan(one.disk_poses).all()  # (an undefined row's poses are all NaN, the base's too)
    for loads in (vnlkit.Loads(), vnlkit.Loads(tip_force=(0.0, 1e-13, 0.0))):
        res = vnlkit.solve_displacements(m, np.stack([D, ok]), loads=loads, kernel=kernel)
        assert res.loads is loads and res.status.tolist() == [Status.SLACK_JOINT, Status.OK]
        # (under the tip force tendon 0 holds it with ~1e-13 N, flagged taut by the solve: slack are the others)
        assert res.slack[0, 1:].all() and np.isnan(res.joint_angles[0]).all() and np.isnan(res.contact_forces[0]).all()
        assert np.isnan(res.disk_poses[0]).all() and np.isfinite(res.disk_poses[1]).all()
        if loads.tip_force[1]:
            assert np.isnan(res.tensions[0]).all()
        else:
            assert (res.tensions[0] == 0).all()
        alone = vnlkit.solve_displacements(m, ok, loads=loads, kernel=kernel)
        np.testing.assert_allclose(res.joint_angles[1], alone.joint_angles, rtol=0, atol=1e-13)
        np.testing.assert_allclose(res.contact_forces[1], alone.contact_forces, rtol=0, atol=1e-11)
        np.testing.assert_allclose(res.tensions[1], alone.tensions, rtol=1e-12, atol=1e-15)
