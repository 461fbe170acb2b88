"""Checking tensions at the boundary (``vnlkit._tensions``), directly and through the numpy paths.

``vnlkit.solve`` with the compiled kernel checks rows inside the kernel, so the functions here run only
on the numpy paths (``kernel="numpy"``, the recursion, loaded solves, the CLI): a mutation audit found
them reachable by few tests.  Expected messages are the module's own wording; expected codes are
docs/conventions.md's table.
"""

from __future__ import annotations

import numpy as np
import pytest

import vnlkit
from vnlkit import Status
from vnlkit._tensions import STATUS_MESSAGES, check_tensions, describe_row, raise_for_single


@pytest.fixture
def p6():
    return vnlkit.load("paper-6")  # tendons 0, 2, 4, 6 knotted on disk 9; 1, 3, 5, 7 on disk 6


def test_codes_row_by_row(p6):
    T = np.ones((6, 8))
    T[1, 3] = np.nan
    T[2, 5] = -0.5
    T[3, ::2] = 0.0  # the distal set slack: joints 7-9 have no tension
    T[4] = 0.0
    T[5, 0] = np.inf
    T[5, 1] = -1.0  # non-finite wins over negative
    T2, status = check_tensions(p6, T)
    assert status.dtype == np.int8 and status.shape == (6,)
    assert status.tolist() == [Status.OK, Status.NONFINITE_TENSION, Status.NEGATIVE_TENSION, Status.SLACK_JOINT,
                               Status.SLACK_JOINT, Status.NONFINITE_TENSION]
    assert T2.dtype == float
    np.testing.assert_array_equal(T2[0], 1.0)
    assert np.isnan(T2[1:]).all()
    assert np.isfinite(T).sum() == 6 * 8 - 2 and T[3, 1] == 1.0  # the input is not modified


def test_batch_axes_and_integer_input(p6):
    T = np.ones((2, 3, 8), dtype=int)
    T[1, 2, 0] = -1
    T2, status = check_tensions(p6, T)
    assert status.shape == (2, 3) and status[1, 2] == Status.NEGATIVE_TENSION and status.sum() == Status.NEGATIVE_TENSION
    assert T2.dtype == float and np.isnan(T2[1, 2]).all() and (T2[0] == 1.0).all()


def test_a_joint_is_slack_only_at_exactly_zero(p6):
    T = np.zeros((3, 8))
    T[:, 1::2] = 1.0
    T[1, 0] = 1e-12  # the smallest tension vnlkit takes (TENSION_MIN), on the distal set: not slack
    T[2, 0] = 5e-324  # subnormal: below TENSION_MIN, flagged (its sums would underflow to "slack" or 0/0)
    _, status = check_tensions(p6, T)
    assert status.tolist() == [Status.SLACK_JOINT, Status.OK, Status.TENSION_OUT_OF_RANGE]


def test_good_input_is_passed_through(p6):
    T = np.linspace(0.1, 2.0, 8)
    T2, status = check_tensions(p6, T)
    assert status.shape == () and int(status) == 0
    np.testing.assert_array_equal(T2, T)


def test_shape_error_names_the_manipulator(p6):
    with pytest.raises(vnlkit.ShapeError, match=r"Expected `tensions` to have shape \(\.\.\., 8\) \(one per tendon "
                                                r"of paper-6\), got \(3,\)"):
        check_tensions(p6, [1.0, 2.0, 3.0])
    anon = p6.replace(name="")
    with pytest.raises(vnlkit.ShapeError, match=r"one per tendon of the manipulator\), got \(\)"):
        check_tensions(anon, 1.0)
    with pytest.raises(vnlkit.ShapeError, match="`pull`"):
        check_tensions(p6, np.ones(3), name="pull")


def test_describe_row_names_the_first_offender(p6):
    assert describe_row(p6, [1, 1, np.nan, 1, np.inf, 1, 1, 1], Status.NONFINITE_TENSION) == \
        "tensions[2] is nan; tensions must be finite"
    assert describe_row(p6, [0.0, 0.5, -1.5, 1, -2, 1, 1, 1], Status.NEGATIVE_TENSION) == \
        "tensions[2] is -1.5 N; tensions must be >= 0"
    T = np.full(8, 0.5)
    T[::2] = 0.0
    assert describe_row(p6, T, Status.SLACK_JOINT) == (
        "joint 7 is left with no tension: every tendon crossing it ([0, 2, 4, 6]) has zero tension, "
        "so its angle is undefined")


def test_describe_row_finds_the_first_slack_joint():
    """The first joint with no tension, even when the joints below carry less than 1 N; and its tendons."""
    m = vnlkit.load("paper-6")
    T = np.full(8, 0.2)  # joints 1-6 carry 4 x 0.2 = 0.8 N
    T[::2] = 0.0
    assert describe_row(m, T, Status.SLACK_JOINT).startswith("joint 7 is left with no tension: every tendon "
                                                             "crossing it ([0, 2, 4, 6])")
    two = vnlkit.Manipulator(disk_lengths=[0.01] * 3, disk_radii=[0.005] * 3, joint_orientations=[0.0, 0.0],
                             curve_radii=[0.006] * 2, tendon_angles=[0.0, np.pi], tendon_offsets=[0.003] * 2,
                             tendon_end_disks=[1, 2])
    assert describe_row(two, [1.0, 0.0], Status.SLACK_JOINT).startswith(
        "joint 2 is left with no tension: every tendon crossing it ([1])")


def test_describe_row_other_codes(p6):
    T = np.ones(8)
    for code in (Status.OUT_OF_CONTACT_RANGE, Status.NOT_SOLVABLE, Status.NOT_CONVERGED):
        assert describe_row(p6, T, code) == STATUS_MESSAGES[code]
    assert describe_row(p6, T, np.int8(Status.NOT_SOLVABLE)) == STATUS_MESSAGES[Status.NOT_SOLVABLE]
    assert describe_row(p6, T, 42) == "status 42"


def test_raise_for_single(p6):
    bad = np.full(8, 1.0)
    bad[3] = -2.0
    T, status = check_tensions(p6, bad)
    with pytest.raises(vnlkit.TensionError) as info:
        raise_for_single(p6, bad, T, status)
    assert str(info.value) == "tensions[3] is -2 N; tensions must be >= 0"
    raise_for_single(p6, np.ones(8), *check_tensions(p6, np.ones(8)))  # a good row: nothing
    Tb, sb = check_tensions(p6, bad[None, :])
    raise_for_single(p6, bad[None, :], Tb, sb)  # a batch never raises
    for code in (Status.OUT_OF_CONTACT_RANGE, Status.NOT_SOLVABLE, Status.NOT_CONVERGED):
        raise_for_single(p6, np.ones(8), np.ones(8), np.int8(code))  # a solver's code: not an input error


@pytest.mark.parametrize("kw", [dict(kernel="numpy"), dict(method="recursion"),
                                dict(loads=vnlkit.Loads(gravity=(0, 0, -9.81)))], ids=["numpy", "recursion", "loaded"])
def test_single_bad_rows_raise_on_every_numpy_path(p6, kw):
    T = np.ones(8)
    T[::2] = 0.0
    with pytest.raises(vnlkit.TensionError, match=r"^joint 7 is left with no tension: every tendon crossing it "
                                                 r"\(\[0, 2, 4, 6\]\)"):
        vnlkit.solve(p6, T, **kw)
    with pytest.raises(vnlkit.TensionError, match=r"^tensions\[1\] is nan; tensions must be finite$"):
        vnlkit.solve(p6, [1, np.nan, 1, 1, 1, 1, 1, 1], **kw)
    with pytest.raises(vnlkit.TensionError, match=r"^tensions\[5\] is -0.25 N; tensions must be >= 0$"):
        vnlkit.solve(p6, [1, 1, 1, 1, 1, -0.25, 1, 1], **kw)


def test_batch_errors_on_the_numpy_path(p6):
    T = np.ones((3, 8))
    T[1, 6] = -3.0
    T[2, ::2] = 0.0
    res = vnlkit.solve(p6, T, kernel="numpy")
    assert res.status.tolist() == [0, Status.NEGATIVE_TENSION, Status.SLACK_JOINT]
    errs = dict(res.errors())
    assert errs[(1,)] == "tensions[6] is -3 N; tensions must be >= 0"
    assert errs[(2,)].startswith("joint 7 is left with no tension")
