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


@pytest.mark.parametrize("kernel", ["auto", "numpy"])
def test_a_round_off_valley_above_taut_tendons_keeps_the_joints_they_hold(kernel):
    # paper-4's proximal tendons (0, 2, 4, 6) end on disk 4, the distal ones (1, 3, 5, 7) at the tip.  Pulling 0 and 4
    # in while 1, 2, 3, 6 pay out leaves the distal tendons 5 and 7 at the round-off of their tensions (~1e-16 N,
    # found by solving): the distal joints 5-8 are a flat valley (slack), the proximal joints 1-4 are held by
    # tendons 0 and 4.  The independent path: the same row with 5 and 7 paid out by 2 mm, exactly slack, where no
    # round-off rule is needed (docs/model.md section 7, "Slack": the joints below a slack one are defined).
    m = _m()
    faint = np.array([1, -1, -1, -1, 0.3, 0.0, -0.3, 0.0]) * 1e-3
    exact = np.array([1, -1, -1, -1, 0.3, -2.0, -0.3, -2.0]) * 1e-3
    res = vnlkit.solve_displacements(m, np.stack([faint, exact]), kernel=kernel)
    assert res.status.tolist() == [Status.SLACK_JOINT, Status.SLACK_JOINT]
    taut = np.array([1, 0, 0, 0, 1, 0, 0, 0], dtype=bool)
    assert (res.slack == ~taut).all()
    assert (res.tensions[:, ~taut] == 0).all() and (res.tensions[:, taut] > 1.7).all()
    assert np.isnan(res.joint_angles[:, 4:]).all() and np.isfinite(res.joint_angles[:, :4]).all()
    # (achieved: 2.9e-13 rad and 4.1e-12 N between the faint and the exact row)
    np.testing.assert_allclose(res.joint_angles[0, :4], res.joint_angles[1, :4], rtol=0, atol=2e-12)
    np.testing.assert_allclose(res.tensions[0], res.tensions[1], rtol=0, atol=2e-11)
    # the taut tensions are the constitutive law T0 + k (delta + dl) at the proximal angles (the distal ones do not
    # enter tendons that end below them)
    phi = np.concatenate([res.joint_angles[0, :4], np.zeros(4)])
    np.testing.assert_allclose(res.tensions[0, taut], (0.5 + 2e3 * (faint + vnlkit.tendon_length_changes(m, phi)))[taut],
                               rtol=1e-12)
    msg = ("joint 5 is slack: every tendon crossing it ([1, 3, 5, 7]) went slack (tendons [1, 2, 3, 5, 6, 7] carry "
           "0 N), so its angle is undefined (NaN)")
    assert res.errors() == [((0,), msg), ((1,), msg)]
    one = vnlkit.solve_displacements(m, faint, kernel=kernel)
    assert int(one.status) == Status.SLACK_JOINT and one.errors() == [((), msg)]
    np.testing.assert_array_equal(one.joint_angles, res.joint_angles[0])
    np.testing.assert_array_equal(one.tensions, res.tensions[0])


@pytest.mark.parametrize("kernel", ["auto", "numpy"])
def test_a_round_off_valley_under_a_load_leaves_every_joint_undefined(kernel):
    # the valley above, with a 0.05 N side force on disk 1 (below the slack joints 5-8, so they feel no moment from
    # it and the solve still ends at status 0 with tendons 5 and 7 at ~1e-16 N). Under a load the numpy path's rule
    # is that a floppy joint leaves every joint undefined (docs/model.md section 7, "Slack"). The independent path:
    # the same load with 5 and 7 paid out 2 mm, exactly slack, which the solve flags itself.
    m = _m()
    faint = np.array([1, -1, -1, -1, 0.3, 0.0, -0.3, 0.0]) * 1e-3
    exact = np.array([1, -1, -1, -1, 0.3, -2.0, -0.3, -2.0]) * 1e-3
    load = vnlkit.Loads(point_forces=[vnlkit.PointForce(disk=1, force=[0.05, 0.0, 0.0])])
    res = vnlkit.solve_displacements(m, np.stack([faint, exact]), loads=load, kernel=kernel)
    assert res.status.tolist() == [Status.SLACK_JOINT, Status.SLACK_JOINT]
    taut = np.array([1, 0, 0, 0, 1, 0, 0, 0], dtype=bool)
    assert (res.slack == ~taut).all()
    assert np.isnan(res.joint_angles).all() and np.isnan(res.tensions).all()
    assert np.isnan(res.contact_forces).all() and np.isnan(res.contact_moments).all()
    assert np.isnan(res.tip_pose[..., :3, :]).all() and np.isnan(res.disk_poses[..., 1:, :3, 3]).all()
    msg = ("joint 5 is slack: every tendon crossing it ([1, 3, 5, 7]) went slack (tendons [1, 2, 3, 5, 6, 7] carry "
           "0 N), so its angle is undefined (NaN)")
    assert res.errors() == [((0,), msg), ((1,), msg)]
    assert res.loads is load and res.converged.all()
    one = vnlkit.solve_displacements(m, faint, loads=load, kernel=kernel)
    assert int(one.status) == Status.SLACK_JOINT and one.errors() == [((), msg)]
    assert np.isnan(one.joint_angles).all() and np.isnan(one.tensions).all() and np.isnan(one.contact_forces).all()


@pytest.mark.parametrize("kernel", ["auto", "numpy"])
def test_one_tendon_pulls_itself_slack_and_a_round_off_remainder_is_slack_too(kernel):
    # a single tendon (2 N/mm, 0.5 N pretension) and no load: it bends the joints until it has shortened by
    # T0 / k = 0.25 mm, where it is slack -- a flat valley, every joint undefined. The numpy Newton ends there with
    # ~3e-15 N of round-off (a one-element tension array), the compiled kernel at 0 N: both are SLACK_JOINT
    m = vnlkit.Manipulator.from_segments([dict(joints=3, tendon_sets=[
        dict(count=1, first_angle=np.pi / 2, stiffness=2e3, pretension=0.5)])])
    res = vnlkit.solve_displacements(m, [0.0], kernel=kernel)
    assert int(res.status) == Status.SLACK_JOINT and res.tensions.tolist() == [0.0] and res.slack.tolist() == [True]
    assert np.isnan(res.joint_angles).all()
    assert res.errors() == [((), "joint 1 is slack: every tendon crossing it ([0]) went slack (tendons [0] carry 0 N), "
                                 "so its angle is undefined (NaN)")]
