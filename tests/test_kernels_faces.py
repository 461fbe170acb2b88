"""The compiled general-faces kernel against the numpy reference (angles to 1e-10 rad, tip pose to 1e-12 m,
the same status codes); single calls equal the batch.

The reference (``kernel="numpy"``) is slow (tens of ms a row), so the batches here are small.
"""

from __future__ import annotations

import numpy as np
import pytest

import vnlkit
from vnlkit import _kernels, _kernels_faces
from vnlkit._statics import decoupled_angles

from conftest import random_manipulator
from test_faces import mixed, with_random_faces

pytestmark = pytest.mark.skipif(not _kernels.AVAILABLE, reason="numba not installed")

ANGLE_TOL = 1e-10  # rad
POSE_TOL = 1e-12  # m (and for the rotation entries)


def _random_faces(seed):
    """Random faces; two tendons reach the distal disk, so every joint has two (a joint held by one tendon goes
    to the numpy reference: see ``_kernels_faces.supported``)."""
    rng = np.random.default_rng(seed)
    m = random_manipulator(rng)
    if m.n_tendons < 2:
        m = random_manipulator(rng, n_tendons=3)
    ends = m.tendon_end_disks.copy()
    ends[:2] = m.n_joints
    return with_random_faces(m.replace(tendon_end_disks=ends), rng)


MANIPULATORS = {"mixed": mixed, "random-0": lambda: _random_faces(0), "random-1": lambda: _random_faces(1)}


def _tensions(m, rows, seed):
    """Good rows, then a NaN, a negative, an all-zero (slack) and an infinite row, and one pulling a single
    tendon hard (a large bend)."""
    rng = np.random.default_rng(seed)
    T = rng.uniform(0.2, 3.0, (rows, m.n_tendons))
    T[1, 0] = np.nan
    T[2, -1] = -0.5
    T[3, :] = 0.0
    T[4, 0] = np.inf
    T[5, int(np.argmax(m.tendon_offsets))] *= 20.0
    return T


@pytest.fixture(scope="module", params=sorted(MANIPULATORS))
def case(request):
    m = MANIPULATORS[request.param]()
    assert not m.equal_circles and _kernels_faces.supported(m)
    T = _tensions(m, 12, 7)
    return m, T, vnlkit.solve(m, T, kernel="numpy")


def test_solve_matches_numpy(case):
    m, T, ref = case
    res = vnlkit.solve(m, T)
    assert res.method == ref.method == "decoupled"
    np.testing.assert_array_equal(res.status, ref.status)
    assert set(ref.status.tolist()) >= {0, 1, 2, 3}
    np.testing.assert_allclose(res.joint_angles, ref.joint_angles, rtol=0, atol=ANGLE_TOL)  # NaN where NaN
    np.testing.assert_allclose(res.tip_pose, ref.tip_pose, rtol=0, atol=POSE_TOL)
    assert dict(res.errors()) == dict(ref.errors())
    np.testing.assert_array_equal(np.isnan(res.tensions), np.isnan(ref.tensions))
    # the pose the kernel filled in is the pose of its angles (an independent path: numpy kinematics)
    ok = res.valid
    np.testing.assert_allclose(res.tip_pose[ok], vnlkit.tip_pose(m, res.joint_angles[ok]), rtol=0, atol=POSE_TOL)


def test_single_calls_equal_the_batch(case):
    m, T, _ = case
    batch = vnlkit.solve(m, T)
    for i in np.flatnonzero(batch.status == 0):
        one = vnlkit.solve(m, T[i])
        assert int(one.status) == 0 and one.joint_angles.shape == (m.n_joints,) and one.tip_pose.shape == (4, 4)
        np.testing.assert_array_equal(one.joint_angles, batch.joint_angles[i])
        np.testing.assert_array_equal(one.tip_pose, batch.tip_pose[i])
    for i in (1, 2, 3):  # a bad single row raises, with the numpy path's message
        with pytest.raises(vnlkit.TensionError) as got:
            vnlkit.solve(m, T[i])
        with pytest.raises(vnlkit.TensionError) as want:
            vnlkit.solve(m, T[i], kernel="numpy")
        assert str(got.value) == str(want.value)


def test_batch_shapes():
    m = mixed()
    T = np.random.default_rng(3).uniform(0.2, 3.0, (2, 150, m.n_tendons))  # more than one block of rows
    res = vnlkit.solve(m, T)
    assert res.joint_angles.shape == (2, 150, m.n_joints) and res.tip_pose.shape == (2, 150, 4, 4)
    flat = vnlkit.solve(m, T.reshape(-1, m.n_tendons))
    np.testing.assert_array_equal(res.tip_pose.reshape(-1, 4, 4), flat.tip_pose)
    ref = vnlkit.solve(m, T[1, 140:144], kernel="numpy")
    np.testing.assert_allclose(res.joint_angles[1, 140:144], ref.joint_angles, rtol=0, atol=ANGLE_TOL)
    np.testing.assert_allclose(res.tip_pose[1, 140:144], ref.tip_pose, rtol=0, atol=POSE_TOL)


def test_decoupled_angles_with_negative_tensions():
    """Unvalidated tensions of both signs: the potential is no longer convex, several balances and the
    reference's full rules (every coarse cell, the finer scan) on the exact formulas."""
    m = mixed()
    T = np.random.default_rng(11).uniform(-1.0, 3.0, (10, m.n_tendons))
    a, ia = decoupled_angles(m, T)
    b, ib = decoupled_angles(m, T, kernel="numpy")
    np.testing.assert_array_equal(ia, ib)
    np.testing.assert_array_equal(np.isnan(a), np.isnan(b))
    np.testing.assert_allclose(a, b, rtol=0, atol=ANGLE_TOL)
    assert np.isfinite(b).sum() > 10  # some balances exist
    np.testing.assert_allclose(vnlkit.closed_form_angles(m, T), a, rtol=0, atol=0)


def test_face_arc_lengths_match_the_reference():
    """The kernel's face records (tables + Gauss-Legendre remainders) against ``Face.eval`` (scipy's ellipeinc)."""
    from test_faces import _ellipse_points

    gx, gw = np.polynomial.legendre.leggauss(_kernels_faces._GL)
    _kernels_faces._compiled()
    fe = _kernels_faces._face_eval
    for face in (vnlkit.Circle(0.006), vnlkit.Ellipse(0.0065, 0.005), vnlkit.Ellipse(0.0066, 0.008),
                 vnlkit.Profile(_ellipse_points(0.007, 0.006, 9, 0.0052))):
        FD = []
        kind, par, off = _kernels_faces._face_record(face, FD)
        FD = np.concatenate(FD) if FD else np.zeros(1)
        y = np.linspace(0.0, face.half_width * (1 - 1e-9), 41)
        want = np.array(face.eval(y)).T
        got = np.array([fe(kind, np.array(par), off, FD, gx, gw, v, True) for v in y])
        np.testing.assert_allclose(got[:, 0], want[:, 0], rtol=0, atol=1e-18)  # depth, m
        np.testing.assert_allclose(got[:, 3], want[:, 3], rtol=0, atol=1e-17)  # arc length, m
        np.testing.assert_allclose(got[:, 1:3], want[:, 1:3], rtol=1e-12)  # slope, second derivative


def test_stiff_profiles_stay_on_numpy():
    pts = [(0.0, 0.0)]
    y = h = 0.0
    for s in (0.02, 0.03, 0.6, 0.62, 1.6):  # nearly polygonal: a very stiff tension spline
        y += 0.0012
        h += s * 0.0012
        pts.append((y, h))
    stiff = vnlkit.Profile(tuple(pts))
    m = mixed()
    m2 = m.replace(faces=[(stiff, stiff)] + list(m.faces[1:]))
    assert _kernels_faces.supported(m) and not _kernels_faces.supported(m2)


def test_a_joint_held_by_one_tendon_goes_to_the_reference():
    """Where one tendon alone crosses a joint, its two near-tied balances are left to the numpy reference."""
    m = mixed()
    ends = m.tendon_end_disks.copy()
    ends[:] = 6
    ends[0] = 9  # joints 7-9: one tendon
    one = m.replace(tendon_end_disks=ends)
    assert _kernels_faces.supported(m) and not _kernels_faces.supported(one)
    T = np.full(8, 1.0)
    np.testing.assert_array_equal(vnlkit.solve(one, T).joint_angles, vnlkit.solve(one, T, kernel="numpy").joint_angles)
