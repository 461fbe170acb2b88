"""Mutation survivors of ``vnlkit._statics``' solvers (scripts/mutation): the paper's recursion, the closed form's
and the decoupled solver's dispatch, and the scan and safeguarded Newton root of the decoupled (any faces) path.

Expected values come from computations written here, not from the module:

* the closed form ``phi_k = -2 atan2(sum T y, sum T sqrt(r^2 - y^2))`` (docs/model.md, section 2), the offsets
  ``y_jk = d_j sin(tau_j - theta_k)`` built from the manipulator's fields;
* a load-free joint of any faces balances where ``F(phi) = sum_j T_j dg_j/dphi`` rises through zero (a minimum
  of ``V = sum_j T_j g_j``, docs/model.md section 5): found here by scipy's ``brentq`` on the faces' span
  derivatives, and the lowest such minimum by comparing ``V`` (the documented choice);
* symmetry: mirroring the tendons (``tau -> -tau`` about a joint axis at theta = 0) mirrors the joint angle, and
  a mirror-symmetric joint pulled symmetrically balances at exactly ``phi = 0`` (both spans' moment arms cancel);
* Eq. 12 of the recursion is homogeneous in the tensions: ``-T`` gives the same equation, and the root with
  ``cos(phi/2) > 0`` (model.md section 3) is the same angle.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from scipy.optimize import brentq

import vnlkit
from vnlkit import Circle, Ellipse
from vnlkit import _batch_numpy, _kernels, _kernels_faces, _statics
from vnlkit._statics import closed_form_angles, decoupled_angles, recursion

from conftest import random_manipulator
from test_kill_frictionless import _faces_manipulator  # three joints of unequal circles and ellipses, three tendons


def _closed_form_by_hand(m, T):
    y = m.tendon_offsets[:, None] * np.sin(m.tendon_angles[:, None] - m.joint_orientations[None, :])
    cross = np.arange(1, m.n_joints + 1)[None, :] <= m.tendon_end_disks[:, None]
    h = np.sqrt(m.curve_radii[None, :] ** 2 - y**2)
    return -2.0 * np.arctan2(T @ (y * cross), T @ (h * cross))


def _spy(monkeypatch, module, name):
    """Replace ``module.name`` by a wrapper that counts its calls and calls the original -- after checking the
    kernels' contract on the tensions (``T2`` ``(B, m)`` C-contiguous float64, vnlkit._kernels)."""
    calls = []
    orig = getattr(module, name)

    def wrapper(*args, **kw):
        calls.append(1)
        T2 = args[1]
        assert T2.dtype == np.float64 and T2.ndim == 2 and T2.flags.c_contiguous, (T2.dtype, T2.shape)
        return orig(*args, **kw)

    monkeypatch.setattr(module, name, wrapper)
    return calls


def _one_joint(faces, offsets=(0.003, 0.003), angles=(np.pi / 2, -np.pi / 2), c=0.005):
    """One joint (axis at theta = 0) of the given faces, two tendons on the disk's y axis ending on disk 1."""
    m = vnlkit.Manipulator(disk_lengths=np.array([0.03, 0.03]), disk_radii=np.array([c, c]),
                           joint_orientations=np.array([0.0]), curve_radii=np.array([0.006]),
                           tendon_angles=np.array(angles), tendon_offsets=np.array(offsets),
                           tendon_end_disks=np.array([1, 1]))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", vnlkit.GeometryWarning)
        return m.replace(faces=[faces])


def _balances(m, T, k=0, grid=1001):
    """Joint k's balances (F rising through zero) in its contact range by a dense grid and brentq, with their V."""
    js = m.joint_shapes[k]
    sel = np.flatnonzero(m.crossing[:, k])
    y = m.lateral_offsets[sel, k]
    T = np.asarray(T, float)[sel]
    span = float(m.contact_range[k])
    xs = np.linspace(-span, span, grid)
    F = js.spans(y, xs)[1] @ T
    F_at = lambda x: float(js.spans(y, np.array(x))[1] @ T)  # noqa: E731
    V_at = lambda x: float(js.spans(y, np.array(x))[0] @ T)  # noqa: E731
    roots = [brentq(F_at, xs[q], xs[q + 1], xtol=1e-16, rtol=1e-15) for q in np.flatnonzero((F[:-1] < 0) & (F[1:] > 0))]
    return [(x, V_at(x)) for x in roots]


# ---------------------------------------------------------------- which implementation serves a call
def test_closed_form_kernel_option_picks_the_compiled_pass_or_the_numpy_one(monkeypatch):
    """``kernel`` as in vnlkit.solve: the compiled kernel by default, the numpy reference for ``"numpy"``."""
    m = random_manipulator(np.random.default_rng(3), n_joints=4, n_tendons=3)
    T = np.array([[1.0, 0.4, 2.0], [0.3, 1.5, 0.2]])
    compiled = _spy(monkeypatch, _kernels, "closed_form_batch")
    numpy = _spy(monkeypatch, _batch_numpy, "closed_form_batch")
    a = closed_form_angles(m, T)
    assert (len(compiled), len(numpy)) == (1, 0)
    b = closed_form_angles(m, T, kernel="numpy")
    assert (len(compiled), len(numpy)) == (1, 1)
    for phi in (a, b):
        np.testing.assert_allclose(phi, _closed_form_by_hand(m, T), rtol=0, atol=1e-13)
    # integer tensions reach either pass as float64 (the compiled kernel is built for float64 only)
    Ti = np.array([[1, 0, 2], [3, 1, 1]])
    for kw in ({}, {"kernel": "numpy"}):
        np.testing.assert_allclose(closed_form_angles(m, Ti, **kw), _closed_form_by_hand(m, Ti), rtol=0, atol=1e-13)
    assert (len(compiled), len(numpy)) == (2, 2)


def test_decoupled_uses_the_compiled_kernel_only_for_the_default_options(monkeypatch):
    """The compiled faces kernel serves the default ``tol`` and ``max_iter`` (its documented contract); ``kernel=
    "numpy"``, any other option, or a manipulator it does not support take the numpy reference."""
    m = _faces_manipulator()
    assert _kernels_faces.supported(m)
    T = np.array([[2.0, 0.7, 0.4], [0.3, 0.2, 1.9]])
    calls = _spy(monkeypatch, _kernels_faces, "faces_batch")
    ref = decoupled_angles(m, T)[0]
    assert len(calls) == 1
    np.testing.assert_allclose(closed_form_angles(m, T), ref, rtol=0, atol=0)  # closed_form_angles dispatches
    assert len(calls) == 2
    for kw in ({"kernel": "numpy"}, {"tol": 1e-14}, {"max_iter": 60},
               {"tol": 1e-15, "max_iter": 100, "kernel": "numpy"}):
        phi = decoupled_angles(m, T, **kw)[0]
        assert len(calls) == 2, kw
        np.testing.assert_allclose(phi, ref, rtol=0, atol=1e-10)  # the kernel's documented agreement
    np.testing.assert_allclose(closed_form_angles(m, T, kernel="numpy"), ref, rtol=0, atol=1e-10)
    assert len(calls) == 2
    # a joint crossed by a single tendon: not supported, the numpy reference serves the default call too
    one = m.replace(tendon_end_disks=np.array([3, 2, 2]))
    assert not _kernels_faces.supported(one)
    decoupled_angles(one, T)
    assert len(calls) == 2


def test_decoupled_compiled_path_keeps_the_batch_shape():
    m = _faces_manipulator()
    rng = np.random.default_rng(2)
    T = rng.uniform(0.2, 2.0, (2, 3, 3))
    phi, ok = decoupled_angles(m, T)
    assert phi.shape == (2, 3, 3) and ok.shape == (2, 3) and ok.all()
    ref, _ = decoupled_angles(m, T, kernel="numpy")
    np.testing.assert_allclose(phi, ref, rtol=0, atol=1e-10)
    one, ok1 = decoupled_angles(m, T[1, 2])
    assert one.shape == (3,) and ok1.shape == () and bool(ok1)
    np.testing.assert_allclose(one, phi[1, 2], rtol=0, atol=0)


def test_decoupled_compiled_path_gets_float64_tensions(monkeypatch):
    m = _faces_manipulator()
    calls = _spy(monkeypatch, _kernels_faces, "faces_batch")
    Ti = np.array([[2, 1, 1], [1, 3, 0]])
    phi = decoupled_angles(m, Ti)[0]
    assert len(calls) == 1
    np.testing.assert_allclose(phi, decoupled_angles(m, Ti.astype(float), kernel="numpy")[0], rtol=0, atol=1e-10)


# ---------------------------------------------------------------- the recursion (Eq. 12)
def test_recursion_solvable_is_boolean_and_true_on_valid_rows():
    m = vnlkit.load("paper-3")
    T = np.array([[2.0, 1.0, 0.5], [0.2, 0.9, 3.0]])
    phi, f, M, solvable = recursion(m, T)
    assert solvable.dtype == bool and solvable.shape == (2, m.n_joints) and solvable.all()
    np.testing.assert_allclose(phi, _closed_form_by_hand(m, T), rtol=0, atol=1e-12)


def test_recursion_keeps_the_root_with_positive_cos_half_angle_for_either_sign():
    """Eq. 12 is homogeneous in the tensions: ``-T`` gives the same two roots, and the rule "keep cos(phi/2) > 0"
    picks the same one (for -T the other branch of the choice, where alpha > 0)."""
    m = vnlkit.load("paper-3")
    T = np.array([[2.0, 1.0, 0.5], [0.2, 0.9, 3.0]])
    expected = _closed_form_by_hand(m, T)
    for s in (1.0, -1.0, -1e-3):
        phi, _, _, solvable = recursion(m, s * T)
        assert solvable.all()
        np.testing.assert_allclose(phi, expected, rtol=0, atol=1e-12)
        assert (np.cos(phi / 2) > 0).all()


def test_recursion_of_a_slack_row_is_nan_without_a_warning():
    """No validation (the recursion assumes valid input): a row whose tensions are all zero gives NaN there, and
    quietly (0/0 in Eq. 12's ratio is expected, not an error); the other rows are those of single calls."""
    m = vnlkit.load("paper-1")
    T = np.array([[2.0, 1.0], [0.0, 0.0]])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        phi, f, M, solvable = recursion(m, T)
    assert np.isnan(phi[1]).all() and not solvable[1].any()
    np.testing.assert_allclose(phi[0], _closed_form_by_hand(m, T[:1])[0], rtol=0, atol=1e-12)
    assert solvable[0].all()


# ---------------------------------------------------------------- the decoupled scan and Newton root
def test_symmetric_pull_on_a_symmetric_joint_balances_at_zero_exactly():
    """Two tendons at +-3 mm with equal tensions on unequal circles: by symmetry ``F(0) = 0`` exactly (the two moment
    arms are +-y), and the scan's middle grid point is 0, so the balance sits on a grid point where ``F = 0``."""
    m = _one_joint((Circle(0.006), Circle(0.009)))
    for T in ([1.0, 1.0], [[1.0, 1.0], [2.5, 2.5]]):
        phi, ok = decoupled_angles(m, T, kernel="numpy")
        assert np.all(ok)
        np.testing.assert_allclose(phi, 0.0, rtol=0, atol=1e-15)


def _tall_ellipses(c0=0.0053, c1=0.00535, mirror=False, second_joint=False):
    """One joint of two tall ellipses, a tendon 0.3 mm inside the 5.3 mm rim (tests/test_kill_frictionless.py's
    beyond-range joint): pulled alone (T = [0, 3] N) it balances at about 97 deg, beyond the 95-deg contact range
    of these disks; wider disks (``c0``, ``c1``) widen the range and leave the balance where it is (the faces, not
    the disks, set the potential).  ``mirror`` mirrors the tendons (tau -> -tau), ``second_joint`` adds a joint of
    unequal circles, its axis at 45 deg, that both tendons cross."""
    s = -1.0 if mirror else 1.0
    L = np.array([0.0085, 0.0137]) + 4 * 0.00535
    faces = [(Ellipse(0.0125, 0.0238), Ellipse(0.0101, 0.0246))]
    kw = dict(disk_lengths=L, disk_radii=np.array([c0, c1]), joint_orientations=np.array([0.0]),
              curve_radii=np.array([0.00645]), tendon_end_disks=np.array([1, 1]))
    if second_joint:
        kw = dict(disk_lengths=np.append(L, 0.02), disk_radii=np.array([c0, c1, c1]),
                  joint_orientations=np.array([0.0, np.pi / 4]), curve_radii=np.array([0.00645, 0.007]),
                  tendon_end_disks=np.array([2, 2]))
        faces.append((Circle(0.007), Circle(0.009)))
    m = vnlkit.Manipulator(tendon_angles=s * np.array([np.pi / 2, -np.pi / 2]),
                           tendon_offsets=np.array([0.0025, 0.005]), **kw)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", vnlkit.GeometryWarning)
        return m.replace(faces=faces)


PULL = np.array([0.0, 3.0])  # the outer tendon alone


def _pull_balances():
    """The one-sided pull's two balances, brentq on wide disks (range 134 deg): about 90.85 deg and, 5e-8 N m
    lower in V, 97.33 deg (the span nearly shuts near the first; the disks only bound the range)."""
    (x0, V0), (x1, V1) = _balances(_tall_ellipses(0.009, 0.009), PULL)
    assert 90.8 < np.degrees(x0) < 90.9 and 97.3 < np.degrees(x1) < 97.4 and V1 < V0  # measured
    return x0, x1


def _disks_for_range(target):
    """Tall-ellipse disks whose contact range is ``target`` rad (brentq on the disk radius)."""
    c = brentq(lambda c: float(_tall_ellipses(c, c).contact_range[0]) - target, 0.0051, 0.009, xtol=1e-18, rtol=1e-15)
    return c


def test_the_lowest_balance_in_range_is_kept_when_a_lower_one_lies_just_beyond_the_rim():
    """The range ends 5e-10 (relative) before the lower balance (97.33 deg): it is beyond the range, and the solver
    keeps the one in range (90.85 deg), on both sides (mirrored tendons)."""
    x0, x1 = _pull_balances()
    c = _disks_for_range(x1 / (1 + 5e-10))
    for mirror, s in ((False, 1.0), (True, -1.0)):
        m = _tall_ellipses(c, c, mirror=mirror)
        assert x1 / m.contact_range[0] - 1 == pytest.approx(5e-10, rel=0.1)
        for kw in ({"kernel": "numpy"}, {}):
            phi, ok = decoupled_angles(m, PULL, **kw)
            assert ok, (mirror, kw)
            np.testing.assert_allclose(phi, [s * x0], rtol=0, atol=1e-12)


def test_a_balance_in_the_scan_s_last_cell_is_found():
    """Range 102 deg: the lower balance (97.33 deg) lies in the last of the scan's 32 cells (95.6-102 deg) and is
    kept over the other (90.85 deg)."""
    x0, x1 = _pull_balances()
    m = _tall_ellipses(*[_disks_for_range(np.radians(102.0))] * 2)
    span = m.contact_range[0]
    assert span * 15 / 16 < x1 < span  # (the last cell starts at span - 2 span / 32)
    for kw in ({"kernel": "numpy"}, {}):
        phi, ok = decoupled_angles(m, PULL, **kw)
        assert ok, kw
        np.testing.assert_allclose(phi, [x1], rtol=0, atol=1e-12)


def test_in_range_is_over_every_joint():
    """The row's ``in_range`` is the AND of its joints': a two-joint manipulator (each joint solved on its own, the
    load-free joints decouple) against each of its joints alone, with the pull that the scan does not place in the
    tall ellipses' 95-deg range (``beyond_range_manipulator`` of tests/test_kill_frictionless.py) and one it does.

    (That pull does have a balance in range, at 90.85 deg, which the 33-point scan misses: it shares the last coarse
    cell with the maximum after it, so F < 0 at both of the cell's ends.  A scan that finds it leaves this test
    without a flagged joint; the assertion below says so.)"""
    two = _tall_ellipses(second_joint=True)
    first = _tall_ellipses()
    second = vnlkit.Manipulator(disk_lengths=np.array([0.0137 + 4 * 0.00535, 0.02]), disk_radii=np.array([0.00535] * 2),
                                joint_orientations=np.array([np.pi / 4]), curve_radii=np.array([0.007]),
                                tendon_angles=np.array([np.pi / 2, -np.pi / 2]),
                                tendon_offsets=np.array([0.0025, 0.005]), tendon_end_disks=np.array([1, 1]))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", vnlkit.GeometryWarning)
        second = second.replace(faces=[(Circle(0.007), Circle(0.009))])
    T = np.stack([PULL, [0.5, 3.0]])
    phi, ok = decoupled_angles(two, T, kernel="numpy")
    phi0, ok0 = decoupled_angles(first, T, kernel="numpy")
    phi1, ok1 = decoupled_angles(second, T, kernel="numpy")
    assert ok1.all() and not ok0.all(), "the case this checks: the first joint flags a row, the last does not"
    np.testing.assert_array_equal(ok, ok0 & ok1)
    np.testing.assert_array_equal(phi, np.concatenate([phi0, phi1], axis=1))


def _wavy(offset=0.0045):
    """Two tall equal ellipses (6 mm across, 12 mm deep) and tendons at +-4.5 mm: each tendon's span nearly
    shuts on its own side, so ``V`` has a maximum at 0 and two minima near +-94 deg (range 143 deg)."""
    return _one_joint((Ellipse(0.006, 0.012), Ellipse(0.006, 0.012)), offsets=(offset, offset))


def test_two_balances_keep_the_lowest_and_a_tie_keeps_the_first():
    m = _wavy()
    # unequal tensions: the lower of the two minima, on either side
    for T in ([1.0, 1.02], [1.02, 1.0], [1.0, 1.3]):
        b = _balances(m, T)
        x, V = min(b, key=lambda xv: xv[1])
        assert len(b) == 2 or T == [1.0, 1.3]
        for kw in ({"kernel": "numpy"}, {}):
            np.testing.assert_allclose(decoupled_angles(m, T, **kw)[0], [x], rtol=0, atol=1e-12)
    # equal tensions: the two minima are mirror images with the same V to the last bit; the rule (both paths)
    # keeps the first found, the scan running from -range up: the negative angle
    (xa, Va), (xb, Vb) = _balances(m, [1.0, 1.0])
    assert xa < 0 < xb and Va == Vb
    for kw in ({"kernel": "numpy"}, {}):
        np.testing.assert_allclose(decoupled_angles(m, [1.0, 1.0], **kw)[0], [xa], rtol=0, atol=1e-12)


def test_newton_stops_once_converged(monkeypatch):
    """The safeguarded Newton stops when its step falls to ``tol (1 + |phi|)`` (or the bracket to round-off): a
    refine takes a handful of moment evaluations, far fewer than ``max_iter`` = 100 (measured: at most 21 here,
    where bisection takes over near a bracket end; angles below and above 1 rad, the wavy joint's being 1.66 rad).
    Counted by wrapping the joint moment."""
    per_call = []
    moment, newton = _statics._joint_moment, _statics._newton_in

    def counted_moment(*args):
        per_call[-1] += 1
        return moment(*args)

    def counted_newton(*args):
        per_call.append(0)
        return newton(*args)

    monkeypatch.setattr(_statics, "_joint_moment", counted_moment)
    monkeypatch.setattr(_statics, "_newton_in", counted_newton)
    # (the third: the symmetric pull, its root exactly at the end of its bracket, where F = 0)
    for m, T in [(_wavy(), [1.0, 1.02]), (_faces_manipulator(), [[2.0, 0.7, 0.4], [0.3, 0.2, 1.9]]),
                 (_one_joint((Circle(0.006), Circle(0.009))), [1.0, 1.0])]:
        ref = decoupled_angles(m, T)[0]  # (the compiled kernel: its own Newton, not counted)
        per_call.clear()
        phi = decoupled_angles(m, T, kernel="numpy")[0]
        np.testing.assert_allclose(phi, ref, rtol=0, atol=1e-10)
        assert per_call and max(per_call) <= 40, per_call
