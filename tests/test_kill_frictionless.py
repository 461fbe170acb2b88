"""Mutation survivors of ``vnlkit._frictionless`` (scripts/mutation): which solver serves a call, and the
flagged-row rule on what each returns.

Expected values: the paths are compared with each other (the compiled kernel, the numpy pass, the paper's
recursion, the decoupled general-face solver and the general recursion are separate implementations); the
status codes and NaN/False rules are those of docs/conventions.md; messages are the module's own wording.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest

import vnlkit
from vnlkit import Circle, Ellipse, Loads, Status
from vnlkit._frictionless import solve_frictionless

from conftest import random_manipulator


def _bad_batch(m):
    """A (2, 3, n_tendons) batch: good rows, a negative, a NaN, a slack row and one out of vnlkit's range."""
    T = np.random.default_rng(1).uniform(0.2, 3.0, (2, 3, m.n_tendons))
    T[0, 1, 0] = -1.0
    T[1, 0, 1] = np.nan
    T[1, 2] = 0.0
    T[0, 2, 0] = 2e12
    return T


EXPECTED = [[0, Status.NEGATIVE_TENSION, Status.TENSION_OUT_OF_RANGE],
            [Status.NONFINITE_TENSION, 0, Status.SLACK_JOINT]]


@pytest.mark.parametrize("kw", [{}, {"kernel": "numpy"}, {"method": "recursion"},
                                {"method": "closed_form", "kernel": "numpy"}])
def test_every_load_free_circle_path_flags_the_same_rows_the_same_way(kw):
    m = vnlkit.load("paper-6")
    T = _bad_batch(m)
    res = solve_frictionless(m, T, **kw)
    ref = vnlkit.solve(m, T, method="recursion")  # the paper's recursion: a separate implementation
    assert res.status.tolist() == EXPECTED and res.status.dtype == np.int8
    bad = res.status != 0
    assert res.joint_angles.shape == (2, 3, 9) and res.tip_pose.shape == (2, 3, 4, 4)
    assert np.isnan(res.joint_angles[bad]).all() and np.isnan(res.tip_pose[bad]).all()
    assert np.isnan(res.tensions[bad]).all() and np.isnan(res.contact_forces[bad]).all()
    np.testing.assert_array_equal(res.tensions[~bad], T[~bad])
    np.testing.assert_array_equal(res.input_tensions, T)  # the given tensions, bad rows included
    np.testing.assert_allclose(res.joint_angles[~bad], ref.joint_angles[~bad], rtol=0, atol=1e-12)
    np.testing.assert_allclose(res.tip_pose[~bad], ref.tip_pose[~bad], rtol=0, atol=1e-13)
    np.testing.assert_allclose(res.contact_forces[~bad], ref.contact_forces[~bad], rtol=0, atol=1e-11)
    assert res.method == kw.get("method", "closed_form").replace("auto", "closed_form")
    assert res.loads is None  # paper-6 has no [loads]: none given, none stored


def test_a_good_batch_keeps_no_input_tensions_and_the_given_zero_loads():
    m = vnlkit.load("paper-6")
    T = np.random.default_rng(2).uniform(0.2, 3.0, (4, 8))
    for kw in ({}, {"kernel": "numpy"}, {"method": "recursion"}):
        res = solve_frictionless(m, T, loads=Loads(), **kw)
        assert res.status.tolist() == [0] * 4 and res.valid.all()
        assert getattr(res, "input_tensions", None) is None
        assert res.loads == Loads()
        np.testing.assert_array_equal(res.tensions, T)


@pytest.mark.parametrize("kw", [{}, {"kernel": "numpy"}, {"method": "recursion"}])
def test_single_bad_rows_raise_the_rows_description(kw):
    m = vnlkit.load("paper-1")
    for T, start in [([-1.0, 1.0], "tensions[0] is -1 N; tensions must be >= 0"),
                     ([np.nan, 1.0], "tensions[0] is nan; tensions must be finite"),
                     ([0.0, 0.0], "joint 1 is left with no tension"), ([1.0, 2e12], "tensions[1] is 2e+12 N")]:
        with pytest.raises(vnlkit.TensionError) as info:
            solve_frictionless(m, T, **kw)
        assert str(info.value).startswith(start)


def test_a_wrong_tension_shape_is_named_on_the_kernel_paths():
    m = vnlkit.load("paper-1")
    for kw in ({}, {"kernel": "numpy"}):
        for bad in ([1.0, 2.0, 3.0], 1.0):
            with pytest.raises(vnlkit.ShapeError, match=r"tensions"):
                solve_frictionless(m, bad, **kw)


def test_bad_options_are_named():
    m = vnlkit.load("paper-1")
    with pytest.raises(ValueError, match=r"^Expected `kernel` to be one of 'auto', 'numba', 'numpy', got 'fast'$"):
        solve_frictionless(m, [1.0, 1.0], kernel="fast")
    with pytest.raises(ValueError, match=r"^Expected `method` to be one of 'auto', 'closed_form', 'recursion', "
                                         r"'loaded', got 'newton'$"):
        solve_frictionless(m, [1.0, 1.0], method="newton")
    with pytest.raises(ValueError, match=r"^method='recursion' is load-free \(the paper's model\); with loads use "
                                         r"'auto' or 'loaded', or pass loads=vnlkit.Loads\(\) to solve without them$"):
        solve_frictionless(m, [1.0, 1.0], method="recursion", loads=Loads(tip_force=(0, 0.01, 0)))
    with pytest.raises(TypeError, match=r"^options \['tol'\] apply only to loaded solves$"):
        solve_frictionless(m, [1.0, 1.0], tol=1e-9)


def test_loads_from_the_file_are_used_unless_others_are_given():
    m0 = vnlkit.load("paper-1")
    load = Loads(tip_force=(0.0, 0.01, 0.0))
    m = m0.replace(loads=load)
    T = [1.0, 1.0]
    a = solve_frictionless(m, T)  # the manipulator's loads
    b = solve_frictionless(m0, T, loads=load)
    c = solve_frictionless(m, T, loads=Loads())  # forced load-free
    assert a.method == b.method == "loaded" and c.method == "closed_form"
    np.testing.assert_allclose(a.joint_angles, b.joint_angles, rtol=0, atol=1e-13)
    np.testing.assert_allclose(c.joint_angles, solve_frictionless(m0, T).joint_angles, rtol=0, atol=0)
    assert np.abs(a.joint_angles - c.joint_angles).max() > 1e-3
    # the numpy loaded path and the compiled one agree (two implementations of the Newton solve)
    d = solve_frictionless(m0, T, loads=load, kernel="numpy")
    np.testing.assert_allclose(d.joint_angles, b.joint_angles, rtol=0, atol=1e-10)


def _faces_manipulator():
    m = random_manipulator(np.random.default_rng(5), n_joints=3, n_tendons=3)
    c = float(m.disk_radii.max())
    faces = [(Circle(1.1 * c), Circle(1.6 * c)), (Ellipse(1.15 * c, 0.8 * c), Circle(1.3 * c)),
             (Ellipse(1.2 * c, 1.1 * c), Ellipse(1.1 * c, 1.4 * c))]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", vnlkit.GeometryWarning)
        return m.replace(faces=faces, disk_lengths=m.disk_lengths + 2 * c, tendon_end_disks=np.full(3, 3))


@pytest.mark.parametrize("kw, method", [({}, "decoupled"), ({"kernel": "numpy"}, "decoupled"),
                                        ({"method": "recursion"}, "recursion")])
def test_general_faces_paths_agree_and_flag_rows(kw, method):
    m = _faces_manipulator()
    T = np.array([[2.0, 0.7, 0.4], [-1.0, 1.0, 1.0], [0.3, 0.2, 1.9], [0.0, 0.0, 0.0]])
    res = solve_frictionless(m, T, **kw)
    ref = solve_frictionless(m, T, method="recursion")  # force balances, not virtual work
    assert res.method == method
    assert res.status.tolist() == [0, Status.NEGATIVE_TENSION, 0, Status.SLACK_JOINT]
    np.testing.assert_array_equal(res.input_tensions, T)
    assert np.isnan(res.joint_angles[[1, 3]]).all() and np.isnan(res.tip_pose[[1, 3]]).all()
    np.testing.assert_allclose(res.joint_angles[[0, 2]], ref.joint_angles[[0, 2]], rtol=0, atol=1e-10)
    np.testing.assert_allclose(res.tip_pose[[0, 2]], vnlkit.tip_pose(m, ref.joint_angles[[0, 2]]), rtol=0, atol=1e-12)


def beyond_range_manipulator():
    """One joint of two tall ellipses with a tendon 0.3 mm inside the 5.3 mm rim: pulled alone, its potential has
    no minimum inside the 95-deg contact range (found by a search over random ellipse pairs)."""
    c = 0.00535
    m = vnlkit.Manipulator(disk_lengths=np.array([0.0085, 0.0137]) + 4 * c, disk_radii=np.array([0.0053, c]),
                           joint_orientations=np.array([0.0]), curve_radii=np.array([0.00645]),
                           tendon_angles=np.array([np.pi / 2, -np.pi / 2]), tendon_offsets=np.array([0.0025, 0.005]),
                           tendon_end_disks=np.array([1, 1]))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", vnlkit.GeometryWarning)
        return m.replace(faces=[(Ellipse(0.0125, 0.0238), Ellipse(0.0101, 0.0246))])


def test_general_faces_beyond_the_contact_range_are_flagged_on_every_path():
    """The three solvers (virtual work compiled and in numpy, the force balance) flag the one-sided pull of
    :func:`beyond_range_manipulator` and agree on the other rows."""
    m = beyond_range_manipulator()
    T = np.array([[3.0, 0.0], [0.0, 3.0], [1.0, 1.0]])
    ref = None
    for kw in ({}, {"kernel": "numpy"}, {"method": "recursion"}):
        res = solve_frictionless(m, T, **kw)
        assert res.status.tolist() == [0, Status.OUT_OF_CONTACT_RANGE, 0], kw
        assert np.isnan(res.joint_angles[1]).all() and np.isnan(res.tip_pose[1]).all()
        np.testing.assert_array_equal(res.input_tensions, T)
        assert (np.abs(res.joint_angles[[0, 2]]) < m.contact_range).all()
        ref = res.joint_angles if ref is None else ref
        np.testing.assert_allclose(res.joint_angles, ref, rtol=0, atol=1e-10)
    one = solve_frictionless(m, T[1])  # a single row is flagged too (only bad tensions raise)
    assert int(one.status) == Status.OUT_OF_CONTACT_RANGE and np.isnan(one.joint_angles).all()


def test_text_for_tensions_is_named_on_every_path():
    for m in (vnlkit.load("paper-1"), _faces_manipulator()):
        for kw in ({}, {"kernel": "numpy"}, {"method": "recursion"}):
            with pytest.raises(vnlkit.ShapeError, match=r"^Expected `tensions` to be real numbers, got str 'abc'$"):
                solve_frictionless(m, "abc", **kw)
