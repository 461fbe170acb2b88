"""Mutation survivors of ``vnlkit._statics`` (scripts/mutation): the numpy reference paths, each checked
against an independent computation.

Expected values come from computations written here, not from the module:

* the closed form ``phi_k = -2 atan2(sum T y, sum T sqrt(r^2 - y^2))`` (docs/model.md, section 2) with the
  offsets ``y_jk = d_j sin(tau_j - theta_k)`` built from the manipulator's fields;
* the load-free joint of any faces sits at the lowest minimum of its potential ``V(phi) = sum_j T_j g_j(phi)``
  (virtual work, docs/model.md): found here by a dense grid over the contact range and a bounded scalar
  minimisation, using only the faces' span lengths;
* the compiled kernels (``_kernels_faces``, a second implementation of the same scan and root) and the
  force balances (the recursions) against the virtual-work paths, which share no code with them.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from scipy.optimize import brentq

import vnlkit
from vnlkit import Circle, Ellipse, Profile
from vnlkit._statics import (closed_form_angles, contact_loads, decoupled_angles, general_recursion,
                             recursion, span_forces)

from conftest import random_manipulator


def _offsets(m):
    """``y_jk`` and ``sqrt(r_k^2 - y_jk^2)`` from the manipulator's fields; zero where tendon j ends below joint k."""
    y = m.tendon_offsets[:, None] * np.sin(m.tendon_angles[:, None] - m.joint_orientations[None, :])
    h = np.sqrt(m.curve_radii[None, :] ** 2 - y**2)
    cross = np.arange(1, m.n_joints + 1)[None, :] <= m.tendon_end_disks[:, None]
    return y * cross, h * cross


def _closed_form_by_hand(m, T):
    y, h = _offsets(m)
    return -2.0 * np.arctan2(T @ y, T @ h)


def test_numpy_closed_form_equals_the_formula_by_hand_for_every_batch_shape():
    rng = np.random.default_rng(11)
    m = random_manipulator(rng, n_joints=5, n_tendons=4)
    for shape in [(4,), (3, 4), (2, 3, 4)]:
        T = rng.uniform(0.1, 3.0, shape)
        got = closed_form_angles(m, T, kernel="numpy")
        assert got.shape == shape[:-1] + (5,)
        np.testing.assert_allclose(got, _closed_form_by_hand(m, T), rtol=0, atol=1e-13)
        np.testing.assert_allclose(closed_form_angles(m, T), got, rtol=0, atol=1e-13)  # the compiled kernel


def test_numpy_closed_form_gives_nan_in_a_row_with_a_slack_joint():
    # the documented contract: no validation, a row with a slack joint is NaN (the compiled kernel agrees)
    m = vnlkit.load("paper-6")  # two segments: tendons 1, 3, 5, 7 end on disk 6
    T = np.ones((2, m.n_tendons))
    T[0, m.tendon_end_disks == 9] = 0.0  # only the proximal segment pulled: joints 7-9 slack
    phi = closed_form_angles(m, T, kernel="numpy")
    assert np.isnan(phi[0]).all() and np.isfinite(phi[1]).all()
    np.testing.assert_allclose(phi[1], _closed_form_by_hand(m, T[1]), rtol=0, atol=1e-13)
    np.testing.assert_array_equal(np.isnan(closed_form_angles(m, T)), np.isnan(phi))


def _mixed():
    """Three joints: unequal circles, an ellipse on a circle, a profile on an ellipse (disks lengthened)."""
    m = random_manipulator(np.random.default_rng(5), n_joints=3, n_tendons=3)
    c = float(m.disk_radii.max())
    pts = tuple((y, 1.2 * c * (1 - np.sqrt(1 - (y / (1.2 * c)) ** 2))) for y in np.linspace(0, 1.03 * c, 9))
    faces = [(Circle(1.1 * c), Circle(1.6 * c)), (Ellipse(1.15 * c, 0.8 * c), Circle(1.3 * c)),
             (Profile(pts), Ellipse(1.1 * c, 1.4 * c))]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", vnlkit.GeometryWarning)
        # every tendon to the tip: each joint crossed by three (one tendon alone nearly closes its span, where
        # V is flat to 1e-16 m over 1e-5 rad and any root finder's answer is that loose)
        return m.replace(faces=faces, disk_lengths=m.disk_lengths + 2 * c, tendon_end_disks=np.full(3, 3))


def _lowest_minimum_by_grid(m, T):
    """Per joint, the balance ``F = sum_j T_j dg_j/dphi = 0`` (a minimum of ``V = sum_j T_j g_j``: F rising through
    zero) of lowest ``V`` in the contact range: a grid of 2001 points, then Brent's root in each cell."""
    y = m.tendon_offsets[:, None] * np.sin(m.tendon_angles[:, None] - m.joint_orientations[None, :])
    out = np.empty(m.n_joints)
    for k, js in enumerate(m.joint_shapes):
        sel = np.flatnonzero(m.tendon_end_disks >= k + 1)
        span = float(m.contact_range[k]) * (1 - 1e-9)
        xs = np.linspace(-span, span, 2001)
        g, g1, _ = js.spans(y[sel, k], xs[None, :])
        F = (g1 @ T[sel])[0]
        F_at = lambda x: float(js.spans(y[sel, k], np.array([[x]]))[1][0, 0] @ T[sel])  # noqa: E731
        best = (np.inf, np.nan)
        for q in np.flatnonzero((F[:-1] <= 0) & (F[1:] > 0)):
            x = brentq(F_at, xs[q], xs[q + 1], xtol=1e-15) if F[q] < 0 else xs[q]
            V = float(js.spans(y[sel, k], np.array([[x]]))[0][0, 0] @ T[sel])
            best = min(best, (V, x))
        out[k] = best[1]
    return out


def test_numpy_decoupled_faces_sit_at_the_lowest_minimum_of_the_potential():
    m = _mixed()
    assert not m.equal_circles
    T = np.array([[2.0, 0.7, 0.4], [0.3, 0.2, 1.9], [1.0, 1.0, 1.0]])
    phi, in_range = decoupled_angles(m, T, kernel="numpy")
    assert phi.shape == (3, 3) and in_range.all()
    for row in range(3):
        np.testing.assert_allclose(phi[row], _lowest_minimum_by_grid(m, T[row]), rtol=0, atol=1e-10)
    # the compiled kernel: an independent implementation of the same scan and Newton root
    np.testing.assert_allclose(decoupled_angles(m, T)[0], phi, rtol=0, atol=1e-10)
    # 1-D input and the closed_form_angles dispatch for general faces
    one, ok = decoupled_angles(m, T[0], kernel="numpy")
    assert one.shape == (3,) and ok.shape == () and bool(ok)
    np.testing.assert_allclose(one, phi[0], rtol=0, atol=1e-14)
    np.testing.assert_allclose(closed_form_angles(m, T, kernel="numpy"), phi, rtol=0, atol=1e-14)


def test_numpy_decoupled_faces_flag_slack_and_bad_rows_with_nan():
    m = _mixed()
    T = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 0.0], [np.nan, 1.0, 1.0]])
    phi, in_range = decoupled_angles(m, T, kernel="numpy")
    crossed = m.tendon_end_disks[0] >= np.arange(1, 4)
    assert np.isfinite(phi[0][crossed]).all()
    assert np.isnan(phi[1]).all() and np.isnan(phi[2]).all()
    assert in_range.all()  # a slack or non-finite joint is not "beyond the range"


def test_numpy_decoupled_faces_tolerance_is_honoured():
    m = _mixed()
    T = np.array([2.0, 0.7, 0.4])
    tight = decoupled_angles(m, T, kernel="numpy")[0]
    loose = decoupled_angles(m, T, kernel="numpy", tol=1e-3, max_iter=100)[0]
    few = decoupled_angles(m, T, kernel="numpy", max_iter=1)[0]
    assert np.abs(loose - tight).max() < 1e-2
    assert np.abs(few - tight).max() > 1e-12  # one Newton/bisection step cannot reach round-off


def test_general_recursion_equals_virtual_work_and_the_contact_balance():
    m = _mixed()
    T = np.array([[2.0, 0.7, 0.4], [0.3, 0.2, 1.9]])
    phi, f, M, solvable = general_recursion(m, T)
    assert solvable.all() and phi.shape == (2, 3) and f.shape == M.shape == (2, 3, 3)
    np.testing.assert_allclose(phi, decoupled_angles(m, T, kernel="numpy")[0], rtol=0, atol=1e-10)
    f2, M2 = contact_loads(m, T, phi)
    np.testing.assert_allclose(f, f2, rtol=0, atol=1e-10 * T.max())
    np.testing.assert_allclose(M, M2, rtol=0, atol=1e-12 * T.max())
    assert (M[..., 0] == 0).all()


def test_general_recursion_on_equal_circles_is_the_papers_recursion():
    m = random_manipulator(np.random.default_rng(8), n_joints=4, n_tendons=3)
    T = np.random.default_rng(9).uniform(0.2, 2.0, (2, 3))
    a = general_recursion(m, T)
    b = recursion(m, T)
    for x, y in zip(a[:3], b[:3]):
        np.testing.assert_allclose(x, y, rtol=0, atol=1e-10)
    assert a[3].all() and b[3].all()


def test_contact_loads_general_path_equals_the_circle_path_for_nearly_equal_circles():
    m = random_manipulator(np.random.default_rng(21), n_joints=4, n_tendons=4)
    g = m.replace(faces=[(Circle(r), Circle(r * (1 + 1e-12))) for r in m.curve_radii])
    assert m.equal_circles and not g.equal_circles
    T = np.random.default_rng(22).uniform(0.2, 3.0, (3, 4))
    phi = closed_form_angles(m, T)
    fa, Ma = contact_loads(m, T, phi)
    fb, Mb = contact_loads(g, T, phi)
    np.testing.assert_allclose(fb, fa, rtol=0, atol=1e-9)
    np.testing.assert_allclose(Mb, Ma, rtol=0, atol=1e-11)
    # the circle path by hand at one joint: the spans pull along Eq. (1)'s direction, so the contact force is
    # sum T (0, sin(phi/2), cos(phi/2)) over the tendons crossing the joint
    k = 2
    cross = m.tendon_end_disks >= k + 1
    Tb = T[:, cross].sum(axis=-1)
    np.testing.assert_allclose(fa[:, k], Tb[:, None] * np.stack(
        [0 * Tb, np.sin(phi[:, k] / 2), np.cos(phi[:, k] / 2)], axis=-1), rtol=0, atol=1e-13)


def test_span_forces_are_unit_forces_on_the_crossing_tendons_only():
    m = _mixed()
    phi = decoupled_angles(m, [2.0, 0.7, 0.4], kernel="numpy")[0]
    f, r_tb, r_cb = span_forces(m, phi)
    assert f.shape == (3, 3, 3) and r_tb.shape == (3, 3, 3) and r_cb.shape == (3, 3)
    cross = m.tendon_end_disks[:, None] >= np.arange(1, 4)[None, :]
    np.testing.assert_allclose(np.linalg.norm(f, axis=-1)[cross], 1.0, rtol=0, atol=1e-14)
    assert (f[~cross] == 0).all() and (r_tb[~cross] == 0).all()
    assert (f[..., 0] == 0).all()  # in the joint's plane: along y, z of the paper frame
    # the contact point lies on disk k's bottom face, in the joint's plane: x = 0 and z = -L_k / 2 + (the face's
    # drop at the contact's y, between 0 and |y| near the apex of a convex face)
    L = m.disk_lengths[1:]
    assert (r_cb[:, 0] == 0).all()
    drop = r_cb[:, 2] + L / 2
    assert (drop >= 0).all() and (drop <= np.abs(r_cb[:, 1])).all() and (np.abs(r_cb[:, 1]) > 1e-5).all()


@pytest.mark.parametrize("n_rows", [1, 3])
def test_recursion_equals_closed_form_and_contact_loads(n_rows):
    rng = np.random.default_rng(30 + n_rows)
    m = random_manipulator(rng, n_joints=5, n_tendons=4)
    T = rng.uniform(0.2, 3.0, (n_rows, 4))
    phi, f, M, solvable = recursion(m, T)
    assert solvable.all()
    np.testing.assert_allclose(phi, _closed_form_by_hand(m, T), rtol=0, atol=1e-11)
    f2, M2 = contact_loads(m, T, phi)
    np.testing.assert_allclose(f, f2, rtol=0, atol=1e-11)
    np.testing.assert_allclose(M, M2, rtol=0, atol=1e-13)


def test_closed_form_names_a_wrong_tension_shape():
    m = vnlkit.load("paper-1")  # two tendons
    for bad, shape in [([1.0, 2.0, 3.0], "(3,)"), (1.0, "()"), (np.ones((4, 1)), "(4, 1)")]:
        with pytest.raises(vnlkit.ShapeError, match=r"^Expected `tensions` to have shape \(\.\.\., 2\), got "
                           + shape.replace("(", r"\(").replace(")", r"\)") + "$"):
            closed_form_angles(m, bad, kernel="numpy")


def test_span_forces_are_the_world_spans_seen_from_disk_k():
    """The points and directions of ``span_forces`` (disk k's paper frame: the disk frame turned by theta_k
    about its axis) mapped to the world equal the hole exits of the kinematics and the unit vector from the
    upper hole to the lower one; the contact point is the contact line's centre of ``_contact_frames``."""
    from vnlkit._kinematics import _contact_frames

    for m in (_mixed(), random_manipulator(np.random.default_rng(12), n_joints=4, n_tendons=3)):
        phi = np.random.default_rng(13).uniform(-0.4, 0.4, m.n_joints)
        f, r_tb, r_cb = span_forces(m, phi)
        D = vnlkit.disk_poses(m, phi)[1:]  # disk k = 1..n
        th = m.joint_orientations
        Rz = np.zeros((m.n_joints, 3, 3))
        Rz[:, 0, 0], Rz[:, 0, 1], Rz[:, 1, 0], Rz[:, 1, 1], Rz[:, 2, 2] = (np.cos(th), -np.sin(th), np.sin(th),
                                                                            np.cos(th), 1.0)
        R = D[:, :3, :3] @ Rz
        holes = vnlkit.hole_positions(m, phi)  # (m, n, 2, 3): [.., 0] on disk k-1's top, [.., 1] on disk k
        for j, k in zip(*np.nonzero(m.crossing)):
            np.testing.assert_allclose(R[k] @ r_tb[j, k] + D[k, :3, 3], holes[j, k, 1], rtol=0, atol=1e-15)
            span = holes[j, k, 0] - holes[j, k, 1]
            g = np.linalg.norm(span)  # a short span: its direction from two points each known to ~1e-15 m
            np.testing.assert_allclose(R[k] @ f[j, k], span / g, rtol=0, atol=1e-12 + 1e-14 / g)
        c = _contact_frames(m, phi)[5]
        np.testing.assert_allclose(np.einsum("kab,kb->ka", R, r_cb) + D[:, :3, 3], c, rtol=0, atol=1e-15)


def test_numpy_face_roots_converge_like_newton():
    """From the scan's cell (about range/128 wide), Newton converges quadratically: 6 iterations reach the
    root to round-off, where bisection alone would still be 1e-4 rad off."""
    m = _mixed()
    T = np.array([[2.0, 0.7, 0.4], [0.3, 0.2, 1.9]])
    full = decoupled_angles(m, T, kernel="numpy")[0]
    six = decoupled_angles(m, T, kernel="numpy", max_iter=6)[0]
    np.testing.assert_allclose(six, full, rtol=0, atol=1e-13)



def _short(faces, tau, d, mirror=False):
    """Two joints of paper-1's disks (lengthened for the faces' drops, the second joint turned by 0.6 rad) on the
    given faces, every tendon to the tip: a cheap general-face case for the root finder.  ``mirror`` reflects the
    tendons and joint axes (tau -> -tau, theta -> -theta: every lateral offset d sin(tau - theta) changes sign), which
    mirrors each joint's moment curve: phi -> -phi, and the end of a cell that regula falsi keeps changes sides."""
    p = vnlkit.load("paper-1")
    s = -1.0 if mirror else 1.0
    return vnlkit.Manipulator(disk_lengths=p.disk_lengths[:3] + 2 * p.disk_radii[:3], disk_radii=p.disk_radii[:3],
                              joint_orientations=[0.0, s * 0.6], curve_radii=None, faces=faces, tendon_angles=s * np.asarray(tau), tendon_offsets=d,
                              tendon_end_disks=[2] * len(tau), name="short")


_R = 0.006  # paper-1's curve radius, m
# a symmetric pair: tendons at +-90 deg from joint 1's rolling axis, the same offset (joint 2 is turned, so there
# only tendon 1 + tendon 2 together are symmetric about phi = 0 when their tensions are equal)
_PAIR = dict(faces=[(Circle(_R), Circle(1.5 * _R)), (Ellipse(1.2 * _R, 0.9 * _R), Circle(_R))],
             tau=[np.pi / 2, -np.pi / 2], d=[0.0035, 0.0035])
# three tendons at unrelated angles and offsets on unequal circles and an ellipse on a circle
_THREE = dict(faces=[(Circle(_R), Circle(1.5 * _R)), (Ellipse(1.2 * _R, 0.9 * _R), Circle(1.3 * _R))],
              tau=[0.3, 2.2, -2.0], d=[0.0035, 0.003, 0.002])
_T3 = np.array([[2.0, 0.7, 0.4], [0.3, 0.2, 1.9]])


def test_general_recursion_holds_a_symmetric_pair_exactly_straight():
    """Mirror symmetry (docs/model.md, section 2): equal tensions on two tendons at +-d across the joint's plane
    make no moment at phi = 0, so every joint stays straight.  The scan's middle point is phi = 0, where the
    moment is zero to the bit: the root finder must return that end of the cell (it once returned the cell's
    midpoint, -0.0058 rad, as converged)."""
    m = _short(**_PAIR)
    assert not m.equal_circles
    T = np.array([[1.0, 1.0], [3.0, 3.0], [2.0, 1.0]])
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)  # and no numpy warning from the exact zero on the way
        phi, f, M, solvable = general_recursion(m, T)
    assert solvable.all()
    np.testing.assert_allclose(phi[:2], 0.0, rtol=0, atol=1e-15)
    # the pulled row against virtual work (decoupled roots of sum T g' = 0, no force balance)
    np.testing.assert_allclose(phi[2], decoupled_angles(m, T[2], kernel="numpy")[0], rtol=0, atol=1e-10)
    # straight: every span is parallel to the axis, so the contact pushes disk k up with the whole tension
    # (Eq. 1 at phi = 0: f = (0, 0, T1 + T2)); the moments are those of contact_loads (the balance above the joint)
    up = np.broadcast_to(T[:2].sum(-1)[:, None, None] * np.array([0.0, 0.0, 1.0]), f[:2].shape)
    np.testing.assert_allclose(f[:2], up, rtol=0, atol=1e-13)
    np.testing.assert_allclose(M, contact_loads(m, T, phi)[1], rtol=0, atol=1e-13)


def test_general_recursion_batch_shapes_and_types():
    """One row, a 2-D batch and a 3-D batch give the same rows; ``solvable`` is bool (as :func:`recursion`)."""
    m = _short(**_THREE)
    ref = general_recursion(m, _T3)
    assert [a.shape for a in ref] == [(2, 2), (2, 2, 3), (2, 2, 3), (2, 2)] and ref[3].dtype == bool
    one = general_recursion(m, _T3[1])
    assert [a.shape for a in one] == [(2,), (2, 3), (2, 3), (2,)] and one[3].dtype == bool
    for a, b in zip(one, ref):
        np.testing.assert_allclose(a, b[1], rtol=0, atol=1e-14)
    three = general_recursion(m, _T3[None, ::-1])  # (1, 2, 3)
    assert [a.shape for a in three] == [(1, 2, 2), (1, 2, 2, 3), (1, 2, 2, 3), (1, 2, 2)] and three[3].dtype == bool
    for a, b in zip(three, ref):
        np.testing.assert_allclose(a[0], b[::-1], rtol=0, atol=1e-14)


@pytest.mark.parametrize("mirror", [False, True])
def test_general_recursion_root_converges_superlinearly_and_honours_tol_and_max_iter(mirror):
    """Regula falsi with the Illinois step (halve the value kept at an end that stays twice) converges
    superlinearly: from the scan's cell 6 steps reach round-off (measured 3e-14 rad), where plain regula falsi on a
    convex moment keeps one end and converges linearly (1e-10 rad after 6 steps).  The mirror image keeps the other
    end, so both halvings are needed.  The reference is virtual work (decoupled roots, docs/model.md section 5),
    which shares no code with the force balance."""
    m = _short(**_THREE, mirror=mirror)
    ref = decoupled_angles(m, _T3, kernel="numpy")[0]
    for steps in (6, 8):
        np.testing.assert_allclose(general_recursion(m, _T3, max_iter=steps)[0], ref, rtol=0, atol=1e-13)
    two = general_recursion(m, _T3, max_iter=2)[0]  # max_iter is honoured: two steps are not yet there
    assert 1e-6 < np.abs(two - ref).max() < 1e-2
    loose = general_recursion(m, _T3, tol=1e-3)[0]  # and so is tol: a loose one stops early
    assert 1e-9 < np.abs(loose - ref).max() < 1e-2


def test_general_recursion_flags_a_slack_joint_and_a_balance_beyond_the_contact_range():
    from test_kill_frictionless import beyond_range_manipulator

    # no tension: the moment is zero at every angle, which is no balance to find: NaN, not solvable
    phi, f, M, solvable = general_recursion(_short(**_THREE), np.zeros((1, 3)))
    assert np.isnan(phi).all() and not solvable.any()
    # pulled by its outer tendon alone, the joint of beyond_range_manipulator (test_kill_frictionless) has no
    # minimum of its potential inside the contact range (virtual work agrees: decoupled_angles flags the row)
    m = beyond_range_manipulator()
    T = np.array([[3.0, 0.0], [0.0, 3.0], [0.2, 3.0]])
    phi, f, M, solvable = general_recursion(m, T)
    assert solvable[:, 0].tolist() == [True, False, True] and np.isnan(phi[1]).all()
    vw, in_range = decoupled_angles(m, T, kernel="numpy")
    assert in_range.tolist() == [True, False, True]
    np.testing.assert_allclose(phi[[0, 2]], vw[[0, 2]], rtol=0, atol=1e-10)
    # row 2 bends past 1 rad (1.376): the step test is relative, tol (1 + |x|), and a loose tol still stops early
    assert phi[2, 0] > 1.0
    loose = general_recursion(m, T[2], tol=1e-3)[0]
    assert 1e-9 < abs(loose[0] - phi[2, 0]) < 1e-2
