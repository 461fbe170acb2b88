"""Kinematics against independent constructions: geometry of the rolling joint, finite differences."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given

import vnlkit

from conftest import manipulators_and_tensions


def _rot(axis, angle):
    from scipy.spatial.transform import Rotation

    return Rotation.from_rotvec(np.asarray(axis) * angle).as_matrix()


def _T(R=np.eye(3), p=(0, 0, 0)):
    out = np.eye(4)
    out[:3, :3] = R
    out[:3, 3] = p
    return out


@given(manipulators_and_tensions())
def test_joint_transform_is_the_design_chain(mt):
    """Tz(-r) Q Tz(2r) Q Tz(-r), Q = Rz(theta) Rx(phi/2) Rz(-theta), as written in DESIGN.md."""
    m, T = mt
    phi = vnlkit.solve(m, T).joint_angles
    A = vnlkit.joint_transforms(m, phi)
    for k in range(m.n_joints):
        th, r = m.joint_orientations[k], m.curve_radii[k]
        Q = _T(_rot([0, 0, 1], th) @ _rot([1, 0, 0], phi[k] / 2) @ _rot([0, 0, 1], -th))
        ref = _T(p=(0, 0, -r)) @ Q @ _T(p=(0, 0, 2 * r)) @ Q @ _T(p=(0, 0, -r))
        np.testing.assert_allclose(A[k], ref, rtol=0, atol=1e-14)


@given(manipulators_and_tensions())
def test_rolling_geometry(mt):
    """Cylinder centres stay 2r apart; the contact line lies on both faces; the faces are tangent there."""
    m, T = mt
    phi = vnlkit.solve(m, T).joint_angles
    D = vnlkit.disk_poses(m, phi)
    L = m.disk_lengths
    for k in range(1, m.n_joints + 1):
        r = m.curve_radii[k - 1]
        u = np.array([np.cos(m.joint_orientations[k - 1]), np.sin(m.joint_orientations[k - 1]), 0.0])
        low, up = D[k - 1], D[k]
        c_low = low[:3, 3] + low[:3, 2] * (L[k - 1] / 2 - r)
        c_up = up[:3, 3] - up[:3, 2] * (L[k] / 2 - r)
        # both cylinder axes along the (world) rolling axis, parallel, 2r apart
        ax_low, ax_up = low[:3, :3] @ u, up[:3, :3] @ u
        np.testing.assert_allclose(ax_low, ax_up, atol=1e-14)
        w = c_up - c_low
        w -= ax_low * (w @ ax_low)
        np.testing.assert_allclose(np.linalg.norm(w), 2 * r, rtol=1e-12)
        # the axes lie in the plane that holds both disk axes' origins, no sliding along the rolling axis
        np.testing.assert_allclose((c_up - c_low) @ ax_low, 0.0, atol=1e-15)
        # the upper disk turned by phi about the rolling axis relative to the lower
        R_rel = low[:3, :3].T @ up[:3, :3]
        np.testing.assert_allclose(R_rel, _rot(u, phi[k - 1]), atol=1e-14)
        # no slip: the arc rolled on each face is the same, r*phi/2 from each apex
        contact = (c_low + c_up) / 2
        to_c_low = low[:3, :3].T @ (contact - c_low)
        to_c_up = up[:3, :3].T @ (contact - c_up)
        ang_low = np.arctan2(np.cross([0, 0, 1.0], to_c_low) @ u, to_c_low[2])
        ang_up = np.arctan2(np.cross([0, 0, -1.0], to_c_up) @ u, -to_c_up[2])
        np.testing.assert_allclose(ang_low, phi[k - 1] / 2, atol=1e-12)
        np.testing.assert_allclose(ang_up, -phi[k - 1] / 2, atol=1e-12)


def test_straight_lengths():
    # the paper's Section IV: 10 disks (9 for paper-4/5) of 12 mm between their apexes
    for name, length in [("paper-1", 0.120), ("paper-4", 0.108), ("paper-6", 0.120)]:
        m = vnlkit.load(name)
        tip = vnlkit.tip_pose(m, np.zeros(m.n_joints))
        ref = np.eye(4)
        ref[2, 3] = length
        np.testing.assert_allclose(tip, ref, atol=1e-15)


@given(manipulators_and_tensions(batch=3))
def test_tip_pose_is_last_disk_pose_shifted_and_batch_matches_loop(mt):
    m, T = mt
    phi = vnlkit.solve(m, T).joint_angles
    tip = vnlkit.tip_pose(m, phi)
    D = vnlkit.disk_poses(m, phi)
    shift = np.eye(4)
    shift[2, 3] = m.disk_lengths[-1] / 2
    np.testing.assert_allclose(tip, D[:, -1] @ shift, atol=1e-15)
    for i in range(3):
        np.testing.assert_allclose(vnlkit.tip_pose(m, phi[i]), tip[i], atol=1e-15)
        np.testing.assert_allclose(vnlkit.hole_positions(m, phi[i]), vnlkit.hole_positions(m, phi)[i], atol=1e-15)


@given(manipulators_and_tensions())
def test_tendon_lengths_from_world_holes(mt):
    """Length = inside-disk runs (parallel to the axis) + the straight spans between holes, in world."""
    m, T = mt
    phi = vnlkit.solve(m, T).joint_angles
    P = vnlkit.hole_positions(m, phi)
    lengths = vnlkit.tendon_lengths(m, phi)
    D = vnlkit.disk_poses(m, phi)
    for j in range(m.n_tendons):
        e = m.tendon_end_disks[j]
        total = 0.0
        # inside the base: from the bottom face (z = 0 plane of the world) to its top-face exit
        total += P[j, 0, 0, 2] if True else 0
        for k in range(1, e + 1):
            total += np.linalg.norm(P[j, k - 1, 1] - P[j, k - 1, 0])  # the span at joint k
            # inside disk k: from its bottom-face entry to its top-face exit (or to the knot on a flat top)
            if k < e or (k == e and k < m.n_joints):
                if k < e:
                    top = P[j, k, 0]
                else:  # knotted on a curved top face: the hole's exit on that face
                    r = m.curve_radii[k]
                    y = m.lateral_offsets[j, k]
                    local_top = D[k][:3, :3].T @ (P[j, k - 1, 1] - D[k][:3, 3])
                    local_top[2] = m.disk_lengths[k] / 2 - (r - np.sqrt(r * r - y * y))
                    top = D[k][:3, :3] @ local_top + D[k][:3, 3]
            else:  # the distal disk's flat top
                local_top = D[k][:3, :3].T @ (P[j, k - 1, 1] - D[k][:3, 3])
                local_top[2] = m.disk_lengths[k] / 2
                top = D[k][:3, :3] @ local_top + D[k][:3, 3]
            seg = top - P[j, k - 1, 1]
            np.testing.assert_allclose(np.cross(seg, D[k][:3, 2]), 0.0, atol=1e-15)  # parallel to the axis
            total += np.linalg.norm(seg)
        np.testing.assert_allclose(lengths[j], total, rtol=1e-12)
    straight = vnlkit.straight_tendon_lengths(m)
    np.testing.assert_allclose(vnlkit.tendon_lengths(m, np.zeros(m.n_joints)), straight, rtol=1e-15)
    np.testing.assert_allclose(vnlkit.tendon_length_changes(m, phi), lengths - straight, atol=1e-15)


@given(manipulators_and_tensions())
def test_equilibrium_is_stationary_tendon_work(mt):
    """The closed form's premise, checked on the kinematics: d/dphi sum_j T_j l_j = 0 at the answer."""
    m, T = mt
    phi = vnlkit.solve(m, T).joint_angles
    h = 1e-6
    for k in range(m.n_joints):
        e = np.zeros(m.n_joints)
        e[k] = h
        dV = (T @ vnlkit.tendon_lengths(m, phi + e) - T @ vnlkit.tendon_lengths(m, phi - e)) / (2 * h)
        # truncation (h^2 terms, << 1e-8 of the joint's moment scale) plus the round-off of a central
        # difference of T.l, ~eps |T.l| / h: long disks (the corner strategies) make the second dominate
        V = abs(T @ vnlkit.tendon_lengths(m, phi))
        assert abs(dV) < 1e-8 * T.sum() * m.curve_radii[k] + 8 * np.finfo(float).eps * V / h


def test_vnl_model_of_reference_14_with_equal_angles():
    m = vnlkit.load("paper-1")
    for bend in np.radians([-200, -90, -10, 0, 30, 120]):
        dl = vnlkit.tendon_length_changes(m, np.full(9, bend / 9))
        y = m.lateral_offsets[:, 0]
        np.testing.assert_allclose(dl, vnlkit.vnl_length_change(0.006, y, 9, bend), rtol=1e-13, atol=1e-18)
    # the pulled tendon (+y) shortens by less than the other lengthens: the neutral line moves to the
    # closing side (the VNL effect), so antagonistic tendons cannot be driven by one pulley
    dl = vnlkit.tendon_length_changes(m, np.full(9, np.radians(-10)))
    assert dl[0] < 0 < dl[1] and abs(dl[0]) < abs(dl[1])


@given(manipulators_and_tensions())
def test_tip_jacobian_against_finite_differences(mt):
    from scipy.spatial.transform import Rotation

    m, T = mt
    phi = vnlkit.solve(m, T).joint_angles
    J = vnlkit.tip_jacobian(m, phi)
    h = 1e-6
    for k in range(m.n_joints):
        e = np.zeros(m.n_joints)
        e[k] = h
        Tp, Tm = vnlkit.tip_pose(m, phi + e), vnlkit.tip_pose(m, phi - e)
        v = (Tp[:3, 3] - Tm[:3, 3]) / (2 * h)
        w = Rotation.from_matrix(Tp[:3, :3] @ Tm[:3, :3].T).as_rotvec() / (2 * h)
        np.testing.assert_allclose(J[:3, k], v, atol=1e-8)
        np.testing.assert_allclose(J[3:, k], w, atol=1e-8)


def test_hole_positions_mark_uncrossed_joints():
    m = vnlkit.load("paper-4")
    P = vnlkit.hole_positions(m, np.zeros(8))
    assert P.shape == (8, 8, 2, 3)
    assert np.isnan(P[0, 4:]).all() and np.isfinite(P[0, :4]).all() and np.isfinite(P[1]).all()
    # straight: holes of tendon 0 (tau = 0) at x = d, on the apex plane of the joint (y = 0 there)
    np.testing.assert_allclose(P[0, 0, :, 0], 0.0035)  # the paper's d = 3.5 mm and L = 12 mm (Section IV)
    np.testing.assert_allclose(P[0, 0, :, 2], 0.012)


def test_shape_errors():
    m = vnlkit.load("paper-1")
    with pytest.raises(vnlkit.ShapeError, match=r"\(\.\.\., 9\), got \(8,\)"):
        vnlkit.tip_pose(m, np.zeros(8))
