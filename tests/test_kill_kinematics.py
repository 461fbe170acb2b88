"""Mutation survivors of ``vnlkit._kinematics`` (scripts/mutation), each killed by a small check.

Expected values are independent computations in the tests: the contact centre's rate ``dc/dphi_k``
against central differences of the contact centre itself, the tip Jacobian against central
differences of ``tip_pose`` (position and rotation), a batch against its rows one by one.  The
general-face manipulator has unequal circles (the general-face code path, not the closed form).
"""

from __future__ import annotations

import numpy as np
import pytest

import vnlkit
from vnlkit import _kinematics as kin
from vnlkit._faces import Circle

H = 1e-6  # central differences: truncation ~ H^2 r, round-off ~ 1e-16 * 0.1 m / H = 1e-11 m


def _three(faces=None):
    """Three joints at 0, 90 and 45 deg (every component of the rolling axes non-zero somewhere); with
    ``faces``, two unequal-circle pairs and an equal one: the general-face path, not the closed form."""
    return vnlkit.Manipulator(
        disk_lengths=[0.014] * 4, disk_radii=[0.005] * 4, curve_radii=None if faces else [0.006, 0.007, 0.0065],
        joint_orientations=[0.0, np.pi / 2, np.pi / 4], faces=faces,
        tendon_angles=[0.0, np.pi / 2, np.pi, 3 * np.pi / 2], tendon_offsets=[0.003] * 4,
        tendon_end_disks=[3, 3, 3, 3])


def _general():
    return _three([(Circle(0.006), Circle(0.009)), (Circle(0.0065), Circle(0.007)), (Circle(0.006), Circle(0.006))])


def _angles(n, rows=3, seed=7):
    return np.random.default_rng(seed).uniform(-0.4, 0.4, (rows, n))


def test_a_non_number_is_named_joint_angles():
    m = vnlkit.load("paper-1")
    with pytest.raises(vnlkit.ShapeError, match=r"^Expected `joint_angles` to be real numbers, got str 'abc'$"):
        vnlkit.tip_pose(m, "abc")


@pytest.mark.parametrize("which", ["equal circles", "general faces"])
def test_contact_centre_rate_is_its_derivative(which):
    m = _three() if which == "equal circles" else _general()
    assert m.equal_circles == (which == "equal circles")
    phi = _angles(m.n_joints)
    *_, c, dc = kin._contact_frames(m, phi)  # a batch of 3 rows
    assert c.shape == dc.shape == (3, m.n_joints, 3)
    for b in range(3):  # the batch equals its rows one by one
        *_, c1, dc1 = kin._contact_frames(m, phi[b])
        np.testing.assert_allclose(c1, c[b], rtol=0, atol=1e-15)
        np.testing.assert_allclose(dc1, dc[b], rtol=0, atol=1e-15)
    # joint k's centre moves with phi_k only through its own rolling: every +-H step in one batch
    E = H * np.eye(m.n_joints)
    cp = kin._contact_frames(m, phi[:, None, :] + E)[5]  # (3, n steps, n joints, 3)
    cm = kin._contact_frames(m, phi[:, None, :] - E)[5]
    k = np.arange(m.n_joints)
    fd = (cp[:, k, k] - cm[:, k, k]) / (2 * H)
    np.testing.assert_allclose(dc, fd, rtol=0, atol=1e-9)  # |dc| ~ r / 2 = 3e-3 m/rad


def test_general_face_tip_jacobian_is_the_pose_derivative():
    m = _general()
    phi = _angles(m.n_joints, rows=2, seed=3)
    J = vnlkit.tip_jacobian(m, phi)
    for b in range(2):
        for k in range(m.n_joints):
            e = np.zeros(m.n_joints)
            e[k] = H
            Tp, Tm = vnlkit.tip_pose(m, phi[b] + e), vnlkit.tip_pose(m, phi[b] - e)
            np.testing.assert_allclose(J[b, :3, k], (Tp[:3, 3] - Tm[:3, 3]) / (2 * H), rtol=0, atol=1e-8)
            W = (Tp[:3, :3] - Tm[:3, :3]) / (2 * H) @ vnlkit.tip_pose(m, phi[b])[:3, :3].T  # [w]x
            np.testing.assert_allclose(J[b, 3:, k], [W[2, 1], W[0, 2], W[1, 0]], rtol=0, atol=1e-8)


def _three_short_tendons(faces):
    """``_three`` with tendons knotted on disks 1, 2, 3, 3: knots on curved tops (face depth) and on the flat top."""
    return _three(faces).replace(tendon_end_disks=[1, 2, 3, 3])


@pytest.mark.parametrize("which", ["equal circles", "general faces"])
def test_length_changes_are_the_spans_between_the_holes(which):
    """Inside a disk a tendon runs parallel to the axis, so its length changes only in the gaps: the change is
    the sum over crossed joints of |upper hole - lower hole| at phi less the same at phi = 0 (hole_positions)."""
    faces = None if which == "equal circles" else _general().faces
    m = _three_short_tendons(faces)
    phi = _angles(m.n_joints, rows=4, seed=11)
    dl = vnlkit.tendon_length_changes(m, phi)  # (4, 4): a batch axis and tendon axis of the same length as joints+1
    assert dl.shape == (4, m.n_tendons)

    def spans(p):
        H_ = vnlkit.hole_positions(m, p)  # (..., m, n, 2, 3)
        return np.nan_to_num(np.linalg.norm(H_[..., 1, :] - H_[..., 0, :], axis=-1))  # 0 where not crossed

    ref = (spans(phi) - spans(np.zeros(m.n_joints))).sum(axis=-1)
    np.testing.assert_allclose(dl, ref, rtol=0, atol=1e-15)
    # at phi = 0 the span at a crossed joint is the two faces' drops at the hole (the apexes touch)
    np.testing.assert_allclose(spans(np.zeros(m.n_joints)), np.where(m.crossing, m.face_depths.sum(-1), 0.0),
                               rtol=0, atol=1e-16)
    np.testing.assert_allclose(vnlkit.tendon_lengths(m, phi) - vnlkit.straight_tendon_lengths(m), dl, rtol=0, atol=1e-15)


def test_straight_length_stops_at_the_curved_top_of_the_knot_disk():
    """Tendon j knotted on disk e < n: the disk lengths 0..e less the drop of joint e+1's LOWER face at its hole,
    r - sqrt(r^2 - y^2) with y = d sin(tau - theta) (a circle of radius r); on the distal disk no drop."""
    m = _three_short_tendons(_general().faces)
    d, tau, th = 0.003, m.tendon_angles, m.joint_orientations
    lower = [0.006, 0.0065, 0.006]  # lower faces of joints 1-3: circles of 6, 6.5, 6 mm (uppers 9, 7, 6 mm)
    expect = []
    for j, e in enumerate([1, 2, 3, 3]):
        length = 0.014 * (e + 1)
        if e < 3:
            y = d * np.sin(tau[j] - th[e])
            length -= lower[e] - np.sqrt(lower[e] ** 2 - y * y)
        expect.append(length)
    np.testing.assert_allclose(vnlkit.straight_tendon_lengths(m), expect, rtol=1e-15, atol=0)
    assert expect[0] < 0.028 and expect[1] < 0.042  # tendons 0 and 1 end on curved tops at y = -3 mm, 2.1 mm
