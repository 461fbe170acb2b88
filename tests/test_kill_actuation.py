"""Mutation survivors of ``vnlkit._actuation`` (scripts/mutation), each killed by a small check.

Expected values: the constitutive law of docs/model.md section 7, ``T_j = max(0, T0_j + k_j (delta_j +
dl_j(phi)))`` and its inverse ``delta_j = (T_j - T0_j)/k_j - dl_j(phi)``, evaluated by hand here with
``vnlkit.tendon_length_changes`` (the world path, not the module's spans); the slack rule of the same section
(a joint every crossing tendon leaves slack is NaN and named); messages are the module's own wording.
"""

from __future__ import annotations

import numpy as np
import pytest

import vnlkit
from vnlkit import Status
from vnlkit._tensions import STATUS_MESSAGES


def planar(joints=2, k=2e3, T0=1.0):
    """``joints`` joints in one plane, an antagonistic pair (tendon 0 at +y, tendon 1 at -y)."""
    return vnlkit.Manipulator.from_segments([
        dict(joints=joints, tendon_sets=[dict(count=2, first_angle=np.pi / 2, stiffness=k, pretension=T0)])])


def two_segments():
    """Joints 1-2 crossed by tendons 0, 2 (ending on disk 2); joints 1-4 by 1, 3 (ending on disk 4)."""
    return vnlkit.Manipulator.from_segments([
        dict(joints=2, tendon_sets=[dict(count=2, first_angle=np.pi / 2, stiffness=2e3, pretension=1.0)]),
        dict(joints=2, tendon_sets=[dict(count=2, first_angle=np.pi / 2 + 0.3, stiffness=1e3, pretension=0.5)])])


def law(k, T0, delta, m, phi):
    """docs/model.md section 7: ``max(0, T0 + k (delta + dl(phi)))`` with the world path's length change."""
    return np.maximum(0.0, T0 + k * (delta + vnlkit.tendon_length_changes(m, phi)))


# ------------------------------------------------------------------------------------ the constitutive law
def test_elastic_tensions_take_the_given_stiffnesses_and_pretensions_and_zero_where_slack():
    m = planar()  # the file's k = 2 N/mm, T0 = 1 N
    k, T0 = np.array([5e3, 700.0]), np.array([0.4, 2.5])
    phi = np.array([0.2, -0.1])
    delta = np.array([1e-4, -9e-3])  # tendon 1 paid out far past its stretch: slack
    T = vnlkit.elastic_tensions(m, delta, phi, stiffnesses=k, pretensions=T0)
    np.testing.assert_allclose(T, law(k, T0, delta, m, phi), rtol=1e-12)
    assert T[1] == 0.0 and T[0] > 0
    # only one of them given: the other is the file's
    np.testing.assert_allclose(vnlkit.elastic_tensions(m, delta[:1].repeat(2), phi, stiffnesses=k),
                               law(k, np.ones(2), delta[:1].repeat(2), m, phi), rtol=1e-12)
    np.testing.assert_allclose(vnlkit.elastic_tensions(m, delta[:1].repeat(2), phi, pretensions=T0),
                               law(np.full(2, 2e3), T0, delta[:1].repeat(2), m, phi), rtol=1e-12)


# ------------------------------------------------------------------------------------------------ inverse
def test_displacements_for_angles_are_the_inverse_law_with_the_given_parameters():
    m = planar(3)
    phi = np.full(3, -0.1)  # (one antagonistic pair holds equal angles only)
    k, T0 = np.array([3e3, 1.5e3]), np.array([0.7, 1.3])
    sol = vnlkit.displacements_for_angles(m, phi, stiffnesses=k, pretensions=T0)  # default min_tension 0.1 N
    T = vnlkit.tensions_for_angles(m, phi, min_tension=0.1)
    np.testing.assert_allclose(sol.tensions, T, rtol=1e-12)
    assert sol.tensions.min() == pytest.approx(0.1, abs=1e-12)
    np.testing.assert_allclose(sol.displacements, (T - T0) / k - vnlkit.tendon_length_changes(m, phi), rtol=1e-12)
    np.testing.assert_array_equal(sol.joint_angles, phi)
    np.testing.assert_allclose(sol.tip_pose, vnlkit.tip_pose(m, phi), rtol=0, atol=1e-15)
    assert (sol.position_error, sol.orientation_error, sol.reachable) == (0.0, 0.0, True)


def test_displacements_for_angles_loads_none_means_none_not_the_files():
    bare = planar(1)  # (one joint: the pair holds any angle, under a tip force too)
    heavy = bare.replace(loads=vnlkit.Loads(tip_force=(0.0, 0.05, 0.0)))
    phi = np.array([-0.1])
    free = vnlkit.displacements_for_angles(bare, phi, min_tension=0.2)
    # the file's tip force by default; `Loads()` switches it off
    off = vnlkit.displacements_for_angles(heavy, phi, min_tension=0.2, loads=vnlkit.Loads())
    np.testing.assert_allclose(off.displacements, free.displacements, rtol=1e-12)
    on = vnlkit.displacements_for_angles(heavy, phi, min_tension=0.2)
    T = vnlkit.tensions_for_angles(heavy, phi, min_tension=0.2)
    np.testing.assert_allclose(on.tensions, T, rtol=1e-12)
    assert np.abs(on.tensions - free.tensions).max() > 1e-3


def test_displacements_for_tip_are_the_inverse_law_at_the_tip_solution():
    m = planar(2)
    phi = np.full(2, -0.1)
    pose = vnlkit.tip_pose(m, phi)
    k, T0 = np.array([3e3, 1.5e3]), np.array([0.7, 1.3])
    for R in (None, pose[:3, :3]):
        sol = vnlkit.displacements_for_tip(m, pose[:3, 3], R, 0.25, stiffnesses=k, pretensions=T0)
        ref = vnlkit.tensions_for_tip(m, pose[:3, 3], R, min_tension=0.25)
        np.testing.assert_allclose(sol.tensions, ref.tensions, rtol=1e-12)
        assert sol.tensions.min() == pytest.approx(0.25, abs=1e-12)
        np.testing.assert_allclose(sol.joint_angles, ref.joint_angles, rtol=0, atol=1e-15)
        np.testing.assert_allclose(sol.displacements, (ref.tensions - T0) / k
                                   - vnlkit.tendon_length_changes(m, ref.joint_angles), rtol=1e-12)
        np.testing.assert_allclose(sol.tip_pose, ref.tip_pose, rtol=0, atol=1e-15)
        assert (sol.position_error, sol.orientation_error, sol.reachable) == (
            ref.position_error, ref.orientation_error, ref.reachable)
        assert sol.reachable and sol.position_error < 1e-9
    # the options go to tensions_for_tip: a cap below the tensions the pose needs
    capped = vnlkit.displacements_for_tip(m, pose[:3, 3], None, 0.25, max_tension=0.26)
    ref = vnlkit.tensions_for_tip(m, pose[:3, 3], None, 0.25, max_tension=0.26)
    np.testing.assert_allclose(capped.tensions, ref.tensions, rtol=1e-12)
    assert capped.tensions.max() <= 0.26 + 1e-12 and sol.tensions.max() > 0.26
    # the file's parameters by default; its loads too, `Loads()` for none (one joint: any angle is held)
    m = planar(1)
    pose = vnlkit.tip_pose(m, [-0.1])
    heavy = m.replace(loads=vnlkit.Loads(tip_force=(0.0, 0.05, 0.0)))
    a = vnlkit.displacements_for_tip(heavy, pose[:3, 3], min_tension=0.2, loads=vnlkit.Loads())
    b = vnlkit.displacements_for_tip(m, pose[:3, 3], min_tension=0.2)
    np.testing.assert_allclose(a.displacements, b.displacements, rtol=1e-9)
    np.testing.assert_allclose(b.displacements, (b.tensions - 1.0) / 2e3
                               - vnlkit.tendon_length_changes(m, b.joint_angles), rtol=1e-12)
    c = vnlkit.displacements_for_tip(heavy, pose[:3, 3], min_tension=0.2)
    assert np.abs(c.tensions - b.tensions).max() > 1e-3


# ------------------------------------------------------------------------------------------------- errors
def test_errors_name_the_slack_joint_its_tendons_and_other_codes_by_their_message():
    m = two_segments()
    distal = m.tendon_end_disks == 4
    d = np.where(distal, -2e-3, 0.0)  # the distal pair paid out past its stretch: joints 3-4 slack
    one = vnlkit.solve_displacements(m, d)
    msg = ("joint 3 is slack: every tendon crossing it ([1, 3]) went slack (tendons [1, 3] carry 0 N), "
           "so its angle is undefined (NaN)")
    assert one.errors() == [((), msg)]
    assert vnlkit.solve_displacements(m, np.zeros(4)).errors() == []  # a single good row: nothing
    # a batch: a slack row, a good one, a non-converged one (one Newton step allowed), each with its own message
    D = np.stack([d, np.zeros(4), np.array([1.5e-3, -1e-3, 0.0, 0.0])])
    res = vnlkit.solve_displacements(m, D, kernel="numpy", max_iter=1)
    assert res.status.tolist() == [Status.SLACK_JOINT, Status.OK, Status.NOT_CONVERGED]
    assert res.errors() == [((0,), msg), ((2,), STATUS_MESSAGES[Status.NOT_CONVERGED])]


def test_round_off_slack_under_zero_loads_is_the_load_free_rule():
    # tests/test_actuation_roundoff.py's case (paper-4, k = 2 N/mm, T0 = 0.5 N, the MuJoCo cross-check): every
    # tendon ends at its round-off floor. `Loads()` applies nothing, so the load-free rule holds (docs/model.md
    # section 7, "Slack"): the slack tensions are 0 N, not NaN as under real loads
    m = vnlkit.load("paper-4")
    m = m.replace(tendon_stiffnesses=np.full(8, 2e3), tendon_pretensions=np.full(8, 0.5))
    D = np.array([1, -1, -1, -1, -2, -2, -2, -2]) * 1e-3
    for kernel in ("auto", "numpy"):
        res = vnlkit.solve_displacements(m, D[None], loads=vnlkit.Loads(), kernel=kernel)
        assert res.status.tolist() == [Status.SLACK_JOINT]
        assert (res.tensions[0] == 0).all() and res.slack[0].all()
