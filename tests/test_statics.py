"""Statics: the paper's tables, the two independent implementations, and the model's invariants."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given

import vnlkit
from vnlkit import Status

from conftest import manipulators_and_tensions, random_manipulator


# ---------------------------------------------------------------- the paper
@pytest.mark.parametrize("name", ["paper-1", "paper-2", "paper-3"])
@pytest.mark.parametrize("method", ["closed_form", "recursion"])
def test_table_ii_rows_1_to_3(name, method):
    """Table II prints angles to 0.01 deg, so a value that rounds to it is within 0.005 deg of it.

    Measured: max deviation 0.0041 (paper-1), 0.0033 (paper-2), 0.0011 (paper-3) deg, both methods.
    The rounding bound 0.005 is the tolerance (it already holds the measured values with a margin)."""
    case = vnlkit.paper_cases(name)[-1]
    res = vnlkit.solve(name, case.tensions, method=method)
    np.testing.assert_allclose(np.degrees(res.joint_angles), vnlkit.TABLE_II[name], rtol=0, atol=0.005)


def test_every_table_i_case_recursion_matches_closed_form(paper):
    T = np.array([c.tensions for c in vnlkit.paper_cases(paper.name)])
    a = vnlkit.solve(paper, T)
    b = vnlkit.solve(paper, T, method="recursion")
    np.testing.assert_allclose(a.joint_angles, b.joint_angles, rtol=0, atol=1e-12)
    np.testing.assert_allclose(a.contact_forces, b.contact_forces, rtol=0, atol=1e-12)
    np.testing.assert_allclose(a.contact_moments, b.contact_moments, rtol=0, atol=1e-14)
    assert a.valid.all() and b.valid.all()


def test_paper_1_by_hand():
    """tan(phi/2) = -(2 - 1) d / ((2 + 1) sqrt(r^2 - d^2)) with d = 3.5 mm, r = 6 mm."""
    expected = -2 * np.arctan(3.5 / (3 * np.sqrt(36 - 3.5**2)))
    res = vnlkit.solve("paper-1", [2.0, 1.0])
    np.testing.assert_allclose(res.joint_angles, expected, rtol=0, atol=1e-15)


# ---------------------------------------------------------------- two implementations
@given(manipulators_and_tensions(batch=5))
def test_recursion_matches_closed_form_random(mt):
    m, T = mt
    a = vnlkit.solve(m, T)
    b = vnlkit.solve(m, T, method="recursion")
    assert (b.status != Status.NOT_SOLVABLE).all()
    np.testing.assert_allclose(a.joint_angles, b.joint_angles, rtol=0, atol=1e-12)
    scale = T.sum(axis=-1)[:, None, None]
    np.testing.assert_allclose(a.contact_forces / scale, b.contact_forces / scale, rtol=0, atol=1e-12)
    np.testing.assert_allclose(a.contact_moments / scale, b.contact_moments / scale, rtol=0, atol=1e-13)


@given(manipulators_and_tensions(batch=4))
def test_batch_equals_loop_of_single_calls(mt):
    m, T = mt
    batch = vnlkit.solve(m, T, method="recursion")
    for i in range(T.shape[0]):
        one = vnlkit.solve(m, T[i], method="recursion")
        np.testing.assert_allclose(one.joint_angles, batch.joint_angles[i], rtol=0, atol=1e-13)
        # (forces scale with the tensions, which the strategy draws over six decades)
        np.testing.assert_allclose(one.contact_forces, batch.contact_forces[i], rtol=0, atol=1e-14 * T[i].sum())
        np.testing.assert_allclose(one.tip_pose, batch.tip_pose[i], rtol=0, atol=1e-12)
        np.testing.assert_allclose(one.disk_poses, batch.disk_poses[i], rtol=0, atol=1e-12)


def test_batch_shape_is_preserved():
    m = vnlkit.load("paper-6")
    T = np.random.default_rng(0).uniform(0.5, 2, (2, 3, 8))
    res = vnlkit.solve(m, T)
    assert res.joint_angles.shape == (2, 3, 9)
    assert res.tip_pose.shape == (2, 3, 4, 4)
    assert res.disk_poses.shape == (2, 3, 10, 4, 4)
    assert res.contact_forces.shape == (2, 3, 9, 3)
    assert res.contact_moments.shape == (2, 3, 9, 3)
    assert res.status.shape == (2, 3)


# ---------------------------------------------------------------- balance of every disk, in world
def _rz(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])


def disk_balance(m, T, res):
    """Net force (N) and moment about the origin (N m) on every moving disk, assembled in world."""
    P = vnlkit.hole_positions(m, res.joint_angles)  # (m, n, 2, 3)
    D = res.disk_poses
    L = m.disk_lengths
    n = m.n_joints
    # contact line centres from the two cylinders' axes (midpoint of the two axes, equal radii)
    centres = []
    for k in range(1, n + 1):
        low, up = D[k - 1], D[k]
        c_low = low[:3, 3] + low[:3, 2] * (L[k - 1] / 2 - m.curve_radii[k - 1])
        c_up = up[:3, 3] - up[:3, 2] * (L[k] / 2 - m.curve_radii[k - 1])
        centres.append((c_low + c_up) / 2)
    F = np.zeros((n + 1, 3))
    M = np.zeros((n + 1, 3))

    def add(body, f, p):
        F[body] += f
        M[body] += np.cross(p, f)

    for j in range(m.n_tendons):
        for k in range(1, m.tendon_end_disks[j] + 1):
            lo, up = P[j, k - 1]
            gap = np.linalg.norm(up - lo)
            if gap > 1e-6:
                u = (up - lo) / gap
            else:  # a hole at the contact line: the span's limit direction bisects the two disk axes
                u = D[k - 1][:3, 2] + D[k][:3, 2]
                u /= np.linalg.norm(u)
            add(k - 1, T[j] * u, lo)
            add(k, -T[j] * u, up)
    for k in range(1, n + 1):
        R = D[k][:3, :3] @ _rz(m.joint_orientations[k - 1])  # paper frame of disk k
        f = R @ res.contact_forces[k - 1]
        mo = R @ res.contact_moments[k - 1]
        add(k, f, centres[k - 1])
        M[k] += mo
        add(k - 1, -f, centres[k - 1])
        M[k - 1] -= mo
    return F[1:], M[1:]


@pytest.mark.parametrize("method", ["closed_form", "recursion"])
def test_force_and_moment_balance_paper(paper, method):
    for case in vnlkit.paper_cases(paper.name):
        T = np.array(case.tensions)
        res = vnlkit.solve(paper, T, method=method)
        F, M = disk_balance(paper, T, res)
        assert np.abs(F).max() <= 1e-9 * T.sum()
        assert np.abs(M).max() <= 1e-9 * T.sum() * paper.straight_length


@given(manipulators_and_tensions())
def test_force_and_moment_balance_random(mt):
    m, T = mt
    res = vnlkit.solve(m, T, method="recursion")
    F, M = disk_balance(m, T, res)
    assert np.abs(F).max() <= 1e-9 * T.sum()
    assert np.abs(M).max() <= 1e-9 * T.sum() * m.straight_length


# ---------------------------------------------------------------- invariants
@given(manipulators_and_tensions())
def test_angles_independent_of_disk_lengths(mt):
    m, T = mt
    rng = np.random.default_rng(1)
    other = m.replace(disk_lengths=m.disk_lengths + rng.uniform(0.0, 30e-3, m.n_disks))
    a = vnlkit.solve(m, T, method="recursion").joint_angles
    b = vnlkit.solve(other, T, method="recursion").joint_angles
    np.testing.assert_allclose(a, b, rtol=0, atol=1e-12)


@given(manipulators_and_tensions())
def test_rotating_the_whole_manipulator_changes_no_angle(mt):
    m, T = mt
    for angle in (0.3, -2.0, np.pi):
        rot = m.replace(joint_orientations=m.joint_orientations + angle, tendon_angles=m.tendon_angles + angle)
        for method in ("closed_form", "recursion"):
            np.testing.assert_allclose(vnlkit.solve(rot, T, method=method).joint_angles,
                                       vnlkit.solve(m, T, method=method).joint_angles, rtol=0, atol=1e-12)


@given(manipulators_and_tensions())
def test_scaling_tensions_changes_no_angle(mt):
    m, T = mt
    a = vnlkit.solve(m, T, method="recursion").joint_angles
    for s in (1e-3, 0.5, 7.0, 1e4):
        np.testing.assert_allclose(vnlkit.solve(m, s * T, method="recursion").joint_angles, a, rtol=0, atol=1e-12)


@given(manipulators_and_tensions())
def test_mirror_symmetry(mt):
    """Reflecting in the world xz plane (theta, tau -> -theta, -tau) negates every joint angle."""
    m, T = mt
    mirror = m.replace(joint_orientations=-m.joint_orientations, tendon_angles=-m.tendon_angles)
    for method in ("closed_form", "recursion"):
        np.testing.assert_allclose(vnlkit.solve(mirror, T, method=method).joint_angles,
                                   -vnlkit.solve(m, T, method=method).joint_angles, rtol=0, atol=1e-12)
    # and the tip mirrors: y -> -y
    a = vnlkit.solve(m, T).tip_pose
    b = vnlkit.solve(mirror, T).tip_pose
    S = np.diag([1.0, -1.0, 1.0, 1.0])
    np.testing.assert_allclose(S @ a @ S, b, rtol=0, atol=1e-12)


@pytest.mark.parametrize("name", ["paper-1", "paper-2", "paper-6"])
def test_equal_antagonistic_tensions_give_a_straight_manipulator(name):
    m = vnlkit.load(name)
    for t in (0.1, 1.0, 30.0):
        res = vnlkit.solve(m, np.full(m.n_tendons, t), method="recursion")
        np.testing.assert_allclose(res.joint_angles, 0.0, atol=1e-14)
        np.testing.assert_allclose(res.tip_pose[:3, 3], [0, 0, m.straight_length], atol=1e-15)


def test_equal_angles_within_a_segment_of_identical_disks():
    """The equal-angle hypothesis of [14]: a 1-DoF segment shares one angle."""
    res = vnlkit.solve("paper-1", [[3.0, 1.0], [0.2, 5.0]])
    assert np.ptp(res.joint_angles, axis=-1).max() < 1e-14


def test_the_two_roots_of_eq_12_and_stability():
    """The recursion keeps the root with cos(phi/2) > 0: the stable one (positive joint stiffness)."""
    m = random_manipulator(np.random.default_rng(5))
    T = np.random.default_rng(6).uniform(0.1, 3, m.n_tendons)
    res = vnlkit.solve(m, T, method="recursion")
    assert np.all(np.cos(res.joint_angles / 2) > 0)
    assert bool(res.stable) and float(res.min_eigenvalue) > 0


# ---------------------------------------------------------------- contact range and bad rows
def test_contact_range_bound_is_where_the_contact_leaves_the_disk():
    r, c = 0.006, 0.005
    bound = vnlkit.contact_range_bound(r, c)
    # the contact centre is r sin(phi/2) from the axis: at the bound it is on the disk's rim
    np.testing.assert_allclose(r * np.sin(bound / 2), c, rtol=1e-15)
    assert vnlkit.contact_range_bound(0.004, 0.005) == pytest.approx(np.pi)


@given(manipulators_and_tensions(batch=6))
def test_without_loads_the_contact_never_leaves_the_faces(mt):
    """tan(phi/2) is the direction of sum_j T_j (sin psi_j, cos psi_j), inside the cone of the psi_j, so
    the contact centre r |sin(phi/2)| stays within the largest crossing |y| < d < c: always in range."""
    m, T = mt
    res = vnlkit.solve(m, T)
    y = np.where(m.crossing, np.abs(m.lateral_offsets), 0).max(axis=0)
    assert np.all(m.curve_radii * np.abs(np.sin(res.joint_angles / 2)) <= y + 1e-15)
    assert res.in_contact_range.all() and res.valid.all()


def test_bad_rows_in_a_batch_are_flagged_and_the_others_computed():
    m = vnlkit.load("paper-2")
    T = np.array([[1, 2, 1, 1], [np.nan, 1, 1, 1], [1, -1, 1, 1], [0, 0, 0, 0], [2, 2, 2, 1.0]])
    res = vnlkit.solve(m, T)
    assert res.status.tolist() == [0, Status.NONFINITE_TENSION, Status.NEGATIVE_TENSION, Status.SLACK_JOINT, 0]
    assert res.valid.tolist() == [True, False, False, False, True]
    assert np.isnan(res.joint_angles[1:4]).all()
    assert np.isfinite(res.joint_angles[[0, 4]]).all()
    np.testing.assert_allclose(res.joint_angles[4], vnlkit.solve(m, T[4]).joint_angles)
    msgs = dict(res.errors())
    assert msgs[(1,)] == "tensions[0] is nan; tensions must be finite"
    assert msgs[(2,)] == "tensions[1] is -1 N; tensions must be >= 0"
    assert "joint 1 is left with no tension" in msgs[(3,)]


def test_single_bad_row_raises():
    m = vnlkit.load("paper-1")
    with pytest.raises(vnlkit.TensionError, match=r"tensions\[1\] is -2 N"):
        vnlkit.solve(m, [1.0, -2.0])
    with pytest.raises(vnlkit.TensionError, match="joint 1 is left with no tension"):
        vnlkit.solve(m, [0.0, 0.0])
    with pytest.raises(vnlkit.ShapeError, match=r"Expected `tensions` to have shape \(\.\.\., 2\).*got \(3,\)"):
        vnlkit.solve(m, [1.0, 2.0, 3.0])
    with pytest.raises(ValueError):
        vnlkit.solve(m, [1.0, 1.0], method="bisection")
    with pytest.raises(ValueError, match="load-free"):
        vnlkit.solve(m, [1.0, 1.0], method="recursion", loads=vnlkit.Loads(gravity=(0, 0, -9.81)))


def test_a_slack_joint_above_a_knot():
    """paper-6's proximal set only spans joints 1-6: with the distal set slack, joints 7-9 are undefined."""
    m = vnlkit.load("paper-6")
    T = np.zeros(8)
    T[1::2] = 1.0  # the 45-deg set, knotted on disk 6
    with pytest.raises(vnlkit.TensionError, match="joint 7"):
        vnlkit.solve(m, T)


def test_knot_beyond_the_curved_part_of_a_top_face():
    """Only the joints a tendon crosses need its hole on their curved faces; its knot may sit on a shoulder."""
    import warnings

    m = vnlkit.Manipulator(disk_lengths=[0.01] * 3, disk_radii=[0.005] * 3, joint_orientations=[0, 0],
                           curve_radii=[0.006, 0.002], tendon_angles=[np.pi / 2, -np.pi / 2, 0.0],
                           tendon_offsets=[0.0015, 0.003, 0.001], tendon_end_disks=[2, 1, 2])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        a = vnlkit.solve(m, [1, 2, 1])
        b = vnlkit.solve(m, [1, 2, 1], method="recursion")
        np.testing.assert_allclose(a.joint_angles, b.joint_angles, atol=1e-12)
        np.testing.assert_allclose(a.contact_forces, b.contact_forces, atol=1e-12)
        # the knot of tendon 1 sits on disk 1's top shoulder: its straight length drops by the full r
        np.testing.assert_allclose(vnlkit.straight_tendon_lengths(m)[1], 0.02 - 0.002, rtol=1e-14)
        assert np.isfinite(a.tendon_lengths).all()
